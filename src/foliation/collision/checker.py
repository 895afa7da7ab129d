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

BOUNDS_CACHE_SIZE = 256
"""Collision-free configurations whose distance lower bounds a checker keeps."""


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
        self._bounds_cache: dict[bytes, np.ndarray] = {}
        if active is not None:
            self.set_active(active)
        self.calls = 0
        self._hull_gmodel: pin.GeometryModel | None = None
        self._hull_gdata: pin.GeometryData | None = None
        self._hull_stale = True  # hull placements behind the last configuration
        # broadphase: a dynamic AABB tree per joint subtree; the narrow phase runs only on
        # active pairs whose boxes overlap, with the same collision requests
        self._manager = pin.TreeBroadPhaseManager_DynamicAABBTreeCollisionManager(
            self._model, self._gmodel, self._gdata)
        self._callback = pin.CollisionCallBackDefault(self._gmodel, self._gdata, True)
        self._callback_all = pin.CollisionCallBackDefault(self._gmodel, self._gdata, False)
        self._hit = False  # the last check went through the broadphase and found a collision
        self._margins = np.zeros(len(self.pairs))
        self._any_margin = False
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
        self._bounds_cache.clear()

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
        self._any_margin = bool((m > 0).any())
        for k, req in enumerate(self._gdata.collisionRequests):
            req.security_margin = float(m[k])
        self._bounds_cache.clear()

    def in_collision(self, q: np.ndarray) -> bool:
        """Whether ``q`` is in collision (stops at the first colliding pair).

        Goes through the broadphase: only pairs whose axis-aligned boxes overlap reach
        coal's narrow phase (the per-pair results of the others are left from earlier
        checks; :meth:`first_report` runs it again over every overlapping pair to name the
        first colliding one). With security margins, every active pair is checked (the
        boxes do not hold the margins).
        """
        self.calls += 1
        self._hull_stale = True
        if self._any_margin:  # the broadphase's boxes are not grown by the margins
            self._hit = False
            return bool(pin.computeCollisions(self._model, self._data, self._gmodel, self._gdata, q, True))
        if pin.computeCollisions(self._model, self._data, self._manager, self._callback, q):
            self._hit = True
            return True
        return False

    def check(self, q: np.ndarray) -> CollisionReport | None:
        """``None`` if ``q`` is collision free, else a report naming the first colliding pair."""
        if not self.in_collision(q):
            return None
        return self.first_report()

    def first_report(self) -> CollisionReport:
        """The report of the first (lowest-index) active colliding pair of the last check
        made by :meth:`in_collision`, :meth:`check` or :meth:`distance_lower_bounds` (call
        it right after one that found a collision)."""
        if self._hit:
            # the broadphase stops at a pair that depends on the state of its trees: run
            # it again over every overlapping pair, the others' results cleared, and name
            # the lowest-index colliding pair (what the plain loop finds)
            self._hit = False
            for r in self._active_results:
                r.clear()
            pin.computeCollisions(self._manager, self._callback_all)
        for k in self._active_idx.tolist():
            r = self._results[k]
            if r.isCollision():
                return CollisionReport(self.pairs[k], float(r.distance_lower_bound))
        raise AssertionError("pinocchio reported a collision in no active pair")  # pragma: no cover

    def all_collisions(self, q: np.ndarray) -> list[CollisionReport]:
        """Every active colliding pair in ``q`` (checks all pairs)."""
        self.calls += 1
        self._hull_stale = True
        self._hit = False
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
            are lower bounds of the exact distances of the pairs (read-only). On
            collision ``bounds`` is empty. The bounds of the last
            :data:`BOUNDS_CACHE_SIZE` free configurations are kept: checking one again
            only places the geometries (they are a function of ``q`` and the active pairs).
        """
        key = q.tobytes()
        bounds = self._bounds_cache.get(key)
        if bounds is not None:  # a configuration checked again (a roadmap node): place only
            self.place(q)
            return None, bounds
        self.calls += 1
        self._hull_stale = True
        self._hit = False
        if pin.computeCollisions(self._model, self._data, self._gmodel, self._gdata, q, True):
            return self.first_report(), np.empty(0)
        # map over the kept wrappers: about twice as fast as indexing with numpy integers
        bounds = np.array(list(map(_LOWER_BOUND, self._active_results)))
        bounds.flags.writeable = False
        if len(self._bounds_cache) >= BOUNDS_CACHE_SIZE:
            del self._bounds_cache[next(iter(self._bounds_cache))]
        self._bounds_cache[key] = bounds
        return None, bounds

    def place(self, q: np.ndarray) -> None:
        """Place the geometries at ``q`` (forward kinematics) for per-pair queries."""
        self.calls += 1
        self._hull_stale = True
        self._hit = False
        pin.updateGeometryPlacements(self._model, self._data, self._gmodel, self._gdata, q)

    def pair_lower_bound(self, pair: int) -> float:
        """Collision check of one pair in the configuration of the last :meth:`place`:
        coal's distance lower bound (m), ``<= 0`` when the pair collides (closer than
        its security margin)."""
        k = int(pair)
        if pin.computeCollision(self._gmodel, self._gdata, k):
            return min(float(self._results[k].distance_lower_bound), 0.0)
        return float(self._results[k].distance_lower_bound)

    def hull_distance(self, pair: int) -> float:
        """Distance (m) between the convex hulls of pair ``pair``'s geometries, in the
        configuration of the last check, minus the pair's security margin.

        A lower bound of the exact distance (each hull contains its mesh; primitive shapes
        are their own hull), minus coal's GJK tolerance, and cheap (~3 us): GJK on
        convex shapes instead of a traversal of two meshes. The hulls live in a second
        geometry model on the same joints, built on first use.
        """
        if self._hull_stale:
            if self._hull_gdata is None:
                self.prepare_hulls()
            pin.updateGeometryPlacements(self._model, self._data, self._hull_gmodel, self._hull_gdata)
            self._hull_stale = False
        k = int(pair)
        return float(pin.computeDistance(self._hull_gmodel, self._hull_gdata, k).min_distance) - 1e-6 \
            - self._margins[k]

    def _hull(self, g: int):
        geom = self._gmodel.geometryObjects[g].geometry
        if isinstance(geom, coal.BVHModelBase):
            if geom.convex is None:  # kept by the mesh: shared by every checker of the robot
                geom.buildConvexHull(False, "Qt")
            return geom.convex
        return geom

    def prepare_hulls(self) -> None:
        """Build the convex hulls :meth:`hull_distance` uses now (qhull, ~0.5 ms per
        mesh, once per mesh) rather than on first use."""
        if self._hull_gdata is not None:
            return
        hm = self._gmodel.copy()
        for g in range(hm.ngeoms):
            hm.geometryObjects[g].geometry = self._hull(g)
        hd = pin.GeometryData(hm)
        with warnings.catch_warnings():  # as for the collision requests: no warm start
            warnings.simplefilter("ignore", DeprecationWarning)
            for req in hd.distanceRequests:
                req.enable_cached_gjk_guess = False
                req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
        self._hull_gmodel, self._hull_gdata = hm, hd
        self._hull_stale = True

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
