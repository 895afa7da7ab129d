"""Static collision checking of configurations.

A :class:`CollisionChecker` owns one pinocchio ``Data`` and one ``GeometryData``; it is
not thread-safe (make one per thread). Checks go straight to
:func:`pinocchio.computeCollisions`, with coal's cached GJK guess disabled so that a
check's result never depends on the checks made before it (determinism); the only Python
work per configuration is the call itself, plus, for certified validation, reading the
distance lower bounds that coal computes with every collision call.
"""

from __future__ import annotations

import operator
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from foliation.model.composite import CollisionPair, CompositeRobot

__all__ = ["CollisionChecker", "CollisionReport"]

_LOWER_BOUND = operator.attrgetter("distance_lower_bound")


@dataclass(frozen=True)
class CollisionReport:
    """A collision found in a configuration.

    Attributes:
        pair: the colliding pair (geometry and link names).
        penetration: coal's distance lower bound for the pair (<= 0 in contact), metres.
    """

    pair: CollisionPair
    penetration: float

    def __str__(self) -> str:
        return f"collision between {self.pair.first} and {self.pair.second}"


class CollisionChecker:
    """Collision checks of configurations of a composite robot.

    Args:
        robot: the composite robot.
        active: optional boolean mask over ``robot.collision_pairs``; only active pairs
            are checked (default: all).
        margins: optional security margin (m, >= 0) of each pair of
            ``robot.collision_pairs`` (default: none); see :meth:`set_margins`.

    Attributes:
        calls: number of collision calls made so far (one per configuration).
    """

    def __init__(self, robot: CompositeRobot, active: Sequence[bool] | np.ndarray | None = None,
                 margins: Sequence[float] | np.ndarray | None = None):
        self.robot = robot
        self._model = robot.model
        self._gmodel = robot.collision_model
        self._data = robot.model.createData()
        self._gdata = pin.GeometryData(robot.collision_model)
        # no GJK warm start from the previous call: results must not depend on call order
        with warnings.catch_warnings():  # the flag is deprecated in coal 3 but still read
            warnings.simplefilter("ignore", DeprecationWarning)
            for req in self._gdata.collisionRequests:
                req.enable_cached_gjk_guess = False
                req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
        # wrappers kept once: reading an attribute through them is ~0.1 us
        self._results = list(self._gdata.collisionResults)
        self.pairs = robot.collision_pairs
        self._active = np.ones(len(self.pairs), dtype=bool)
        self._active_idx = np.arange(len(self.pairs))
        self._active_idx.flags.writeable = False
        self._active_results = list(self._results)
        if active is not None:
            self.set_active(active)
        self.calls = 0
        self._hulls: dict[int, object] = {}
        self._pair_hulls: dict[int, tuple] = {}  # pair -> (geometry a, b, hull a, hull b)
        self._dreq = coal.DistanceRequest()
        self._dres = coal.DistanceResult()
        self._margins = np.zeros(len(self.pairs))
        if margins is not None:
            self.set_margins(margins)

    @property
    def active(self) -> np.ndarray:
        """Boolean mask of checked pairs (a copy)."""
        return self._active.copy()

    def set_active(self, active: Sequence[bool] | np.ndarray) -> None:
        """Choose which pairs are checked (boolean mask over ``collision_pairs``)."""
        a = np.asarray(active, dtype=bool).reshape(-1)
        if a.shape != (len(self.pairs),):
            raise ValueError(f"active mask must have {len(self.pairs)} entries, got {a.shape}")
        self._active = a.copy()
        for k, on in enumerate(a):
            if on:
                self._gdata.activateCollisionPair(k)
            else:
                self._gdata.deactivateCollisionPair(k)
        self._active_idx = np.nonzero(a)[0]
        self._active_idx.flags.writeable = False
        self._active_results = [self._results[k] for k in self._active_idx]

    # -- security margins -------------------------------------------------------------
    @property
    def margins(self) -> np.ndarray:
        """Security margin (m) of each pair of ``collision_pairs`` (a copy)."""
        return self._margins.copy()

    def set_margins(self, margins: Sequence[float] | np.ndarray) -> None:
        """Keep the bodies of each pair ``margins[k]`` metres apart (HPP's security
        margins): a pair closer than its margin is in collision, and every distance the
        checker returns (:meth:`distance_lower_bounds`, :meth:`pair_lower_bound`,
        :meth:`hull_distance`, :meth:`exact_distance`) is the distance minus the margin,
        so that path validation keeps the margin without knowing of it.

        The collision calls pass the margin to coal (``CollisionRequest.security_margin``),
        whose distance lower bound is then one of the distance minus the margin (checked
        against exact distances in the tests); the distance calls subtract it.
        """
        m = np.asarray(margins, dtype=float).reshape(-1)
        if m.shape != (len(self.pairs),):
            raise ValueError(f"margins must have {len(self.pairs)} entries, got {m.shape}")
        if not (np.isfinite(m).all() and (m >= 0).all()):
            raise ValueError("security margins must be finite and >= 0")
        self._margins = m.copy()
        for k, req in enumerate(self._gdata.collisionRequests):
            req.security_margin = float(m[k])

    def in_collision(self, q: np.ndarray) -> bool:
        """Whether ``q`` is in collision (stops at the first colliding pair)."""
        self.calls += 1
        return bool(pin.computeCollisions(self._model, self._data, self._gmodel, self._gdata, q, True))

    def check(self, q: np.ndarray) -> CollisionReport | None:
        """``None`` if ``q`` is collision free, else a report naming the first colliding pair."""
        if not self.in_collision(q):
            return None
        return self.first_report()

    def first_report(self) -> CollisionReport:
        """The report of the first active colliding pair of the last check made by
        :meth:`in_collision`, :meth:`check` or :meth:`distance_lower_bounds` (call it only
        after one that found a collision)."""
        for k in np.nonzero(self._active)[0]:
            r = self._results[k]
            if r.isCollision():
                return CollisionReport(self.pairs[k], float(r.distance_lower_bound))
        raise AssertionError("pinocchio reported a collision in no active pair")  # pragma: no cover

    def all_collisions(self, q: np.ndarray) -> list[CollisionReport]:
        """Every active colliding pair in ``q`` (checks all pairs)."""
        self.calls += 1
        pin.computeCollisions(self._model, self._data, self._gmodel, self._gdata, q, False)
        out = []
        for k in np.nonzero(self._active)[0]:
            r = self._results[k]
            if r.isCollision():
                out.append(CollisionReport(self.pairs[k], float(r.distance_lower_bound)))
        return out

    def distance_lower_bounds(self, q: np.ndarray) -> tuple[CollisionReport | None, np.ndarray]:
        """Check ``q`` and return coal's distance lower bound of every active pair.

        Returns:
            ``(report, bounds)``: ``report`` is ``None`` when collision free, and then
            ``bounds`` (shape ``(n_active,)``, metres, in the order of the active pairs)
            are lower bounds of the exact distances of the pairs. On collision ``bounds``
            is empty.
        """
        self.calls += 1
        if pin.computeCollisions(self._model, self._data, self._gmodel, self._gdata, q, True):
            return self.first_report(), np.empty(0)
        # map over the kept wrappers: about twice as fast as indexing with numpy integers
        return None, np.array(list(map(_LOWER_BOUND, self._active_results)))

    def place(self, q: np.ndarray) -> None:
        """Place the geometries at ``q`` (forward kinematics) for per-pair queries."""
        self.calls += 1
        pin.updateGeometryPlacements(self._model, self._data, self._gmodel, self._gdata, q)

    def pair_lower_bound(self, pair: int) -> float:
        """Collision check of one pair in the configuration of the last :meth:`place`:
        coal's distance lower bound (m), ``<= 0`` when the pair collides (closer than
        its security margin; a pair with a margin returns its hulls' distance instead
        when that is positive)."""
        k = int(pair)
        if self._margins[k] > 0.0:
            # with a margin coal's call costs several times more (its traversal stops at
            # the margin, not at contact): the hulls' distance, a lower bound, first
            h = self.hull_distance(k)
            if h > 0.0:
                return h
        if pin.computeCollision(self._gmodel, self._gdata, k):
            return min(float(self._results[k].distance_lower_bound), 0.0)
        return float(self._results[k].distance_lower_bound)

    def hull_distance(self, pair: int) -> float:
        """Distance (m) between the convex hulls of pair ``pair``'s geometries, in the
        configuration of the last check, minus the pair's security margin.

        A lower bound of the exact distance (each hull contains its mesh; primitive shapes
        are their own hull), minus coal's GJK tolerance, and cheap (~5-10 us): GJK on
        convex shapes instead of a traversal of two meshes. Hulls are built on first use.
        """
        k = int(pair)
        entry = self._pair_hulls.get(k)
        if entry is None:
            cp = self._gmodel.collisionPairs[k]
            entry = self._pair_hulls[k] = (cp.first, cp.second, self._hull(cp.first), self._hull(cp.second))
        a, b, ha, hb = entry
        oMg = self._gdata.oMg
        self._dres.clear()
        d = coal.distance(ha, coal.Transform3s(oMg[a]), hb, coal.Transform3s(oMg[b]), self._dreq, self._dres)
        return float(d) - 1e-6 - self._margins[k]

    def _hull(self, g: int):
        h = self._hulls.get(g)
        if h is None:
            geom = self._gmodel.geometryObjects[g].geometry
            if isinstance(geom, coal.BVHModelBase):
                if geom.convex is None:  # kept by the mesh: shared by every checker of the robot
                    geom.buildConvexHull(False, "Qt")
                h = geom.convex
            else:
                h = geom
            self._hulls[g] = h
        return h

    def prepare_hulls(self) -> None:
        """Build the convex hulls :meth:`hull_distance` uses for every active pair now
        (qhull, ~0.5 ms per mesh) rather than on first use."""
        for k in self._active_idx:
            cp = self._gmodel.collisionPairs[int(k)]
            self._hull(cp.first)
            self._hull(cp.second)

    def exact_distance(self, pair: int) -> float:
        """Exact distance (m) of pair ``pair`` in the configuration of the last check,
        minus the pair's security margin.

        Costs from ~1 us (primitive shapes) to a few ms (two meshes); call it after
        :meth:`distance_lower_bounds` or :meth:`in_collision`, which place the geometries.
        """
        k = int(pair)
        return float(pin.computeDistance(self._gmodel, self._gdata, k).min_distance) - self._margins[k]

    def active_indices(self, copy: bool = True) -> np.ndarray:
        """Indices (into ``collision_pairs``) of the active pairs, in order.

        ``copy=False`` returns the checker's own read-only array, replaced (not modified)
        when the active pairs change: hot loops may key caches on its identity.
        """
        return self._active_idx.copy() if copy else self._active_idx
