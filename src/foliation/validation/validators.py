"""Path validation: discretized and certified continuous.

Both validators return the valid prefix of a path and a report of the first failure
(:class:`~foliation.validation.result.PathValidationResult`). A path vector is validated
piece by piece, in order.

**Discretized** validation checks configurations every ``step`` of path parameter
(first and last included). It can miss an obstacle thinner than what a body sweeps in one
step.

**Certified** validation proves straight paths collision free. For each collision pair
(bodies A and B) coal returns, with every collision call, a lower bound ``d`` of their
distance. Along a straight path ``q(u) = interpolate(q0, q1, u)``, ``u`` in [0, 1], every
point of A moves relative to B at most at speed

    V_AB = sum over joints j between A and B (not shared by both chains) of
           |rotation speed of j| * reach(j, body) + |translation speed of j|

per unit of ``u``, where ``reach(j, body)`` bounds the distance from joint ``j`` to any
point of the body, whatever the configuration (:mod:`foliation.model.reach`), and joint
speeds are the norms of the constant tangent vector ``difference(q0, q1)`` restricted to
the joint (angular speed of a slerp, speed of a translation). The distance of the pair
therefore stays positive for ``|u' - u| < d / V_AB``. The validator checks ``q(0)``, jumps
to ``u + min_pairs d / V_AB``, and repeats until it passes ``u = 1`` or finds a collision.

Coal's lower bounds can be far below the true distance (GJK stops as soon as it has
proven separation): when the pair that limits the step has a bound under ``refine_below``,
the distance between the convex hulls of its two geometries (a lower bound of their
distance, since each hull contains its geometry, and cheap: GJK on two convex shapes) is
computed instead, for at most ``max_refine`` pairs per check. A bound known at ``u`` stays
valid at ``u'`` minus ``V_AB |u' - u|``, so refined distances keep helping in the
following checks. At each new configuration only the pairs whose carried bound would limit
a step of twice the previous one are checked again (one coal call per pair); the others
keep their carried bounds.

Before certifying, configurations are checked every ``probe_step`` of path parameter
(a plain collision check through the broadphase). A path found colliding there is refused
with that collision, and its prefix is certified only until a pair that comes closer is
within ``backoff``: a path that ends in an obstacle costs about what a discretized check
costs, instead of advancing in ever smaller steps towards the contact. When a pair comes
within ``backoff`` between two probes, a few configurations just ahead of it are checked
too. At re-checks the pair's convex-hull distance is tried first (exact for the hulls, and
cheaper than coal's mesh traversal); coal's own bound is used when the hulls overlap.

**Guarantee.** For a straight path on which it returns ``valid``, no pair of checked
bodies touches at any parameter, however thin the obstacles: exact for the collision
geometry that coal sees (meshes as given, primitives exact, point clouds as the occupied
cells of their octree), relying only on coal's lower bounds and convex-hull distances
being below the true distances (to :data:`LOWER_BOUND_TOLERANCE` and coal's GJK tolerance,
taken off each). The valid prefix of a refused path is certified the same way; probes only
ever refuse. A pair closer than ``min_clearance`` is reported as ``CLEARANCE`` (the path is
refused, conservatively). Paths that are not
straight (constrained paths) are certified piecewise between their interpolation
points, which certifies the piecewise-straight path through those points.
"""

from __future__ import annotations

import abc
import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from foliation.collision.checker import CollisionChecker, CollisionReport
from foliation.configuration.space import ConfigurationSpace
from foliation.model.composite import CompositeRobot
from foliation.model.reach import ancestors, geometry_reach
from foliation.paths.path import Path, PathVector, StraightPath
from foliation.validation.result import FailureReason, PathValidationResult, ValidationFailure

if TYPE_CHECKING:  # the constrained paths load with the solver, for constrained problems only
    from foliation.paths.constrained import ConstrainedPath

__all__ = ["PathValidator", "DiscretizedValidator", "CertifiedValidator", "validate_configuration"]

LOWER_BOUND_TOLERANCE = 1e-6
"""Metres taken off every distance lower bound coal returns: GJK stops within this of the
distance on curved primitives (a cylinder against a box was measured 4e-7 m above the
exact distance), as :meth:`~foliation.collision.CollisionChecker.hull_distance` does."""


def validate_configuration(space: ConfigurationSpace, checker: CollisionChecker, q: np.ndarray,
                           t: float = 0.0) -> ValidationFailure | None:
    """``None`` if ``q`` is within bounds and collision free, else the failure."""
    msg = space.bounds_violation(q)
    if msg is not None:
        return ValidationFailure(FailureReason.BOUNDS, t, q, None, msg)
    rep = checker.check(q)
    if rep is not None:
        return ValidationFailure(FailureReason.COLLISION, t, q, rep, str(rep))
    return None


def _path_bounds_failure(space: ConfigurationSpace, path: StraightPath) -> ValidationFailure | None:
    """The bounds failure of a straight path anywhere along it
    (:meth:`ConfigurationSpace.path_bounds_violation`), or ``None``."""
    found = space.path_bounds_violation(path.q0, path.q1)
    if found is None:
        return None
    u, msg = found
    q = path.q0 if u == 0.0 else path.q1 if u == 1.0 else space.interpolate(path.q0, path.q1, u)
    return ValidationFailure(FailureReason.BOUNDS, u * path.length, q, None, msg)


@dataclass(frozen=True)
class _SpeedTables:
    """What the speed bounds of :class:`CertifiedValidator` need of a robot and a space
    (read-only, shared by every validator of the pair)."""

    rot_sel: np.ndarray
    trans_sel: np.ndarray
    A_rot: np.ndarray
    A_trans: np.ndarray
    nested: list
    pairs: tuple


_TABLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _speed_tables(robot: CompositeRobot, space: ConfigurationSpace) -> _SpeedTables:
    """The speed tables of ``robot`` on ``space``, computed once per pair (every
    transition of a manipulation problem validates with the same ones)."""
    per_space = _TABLES.setdefault(robot, weakref.WeakKeyDictionary())
    tables = per_space.get(space)
    if tables is None or tables.pairs is not robot.collision_pairs:
        tables = per_space[space] = _compute_speed_tables(robot, space)
    return tables


def _compute_speed_tables(robot: CompositeRobot, space: ConfigurationSpace) -> _SpeedTables:
    model = robot.model
    # reach without the travel of translating joints: that part is bounded per path
    reach = geometry_reach(model, robot.collision_model, travel=False)
    nj = model.njoints
    rot = np.zeros((nj, space.nv))
    trans = np.zeros((nj, space.nv))
    by_id = {ji.id: ji for ji in space.joints}
    for ji in space.joints:
        rot[ji.id, ji.v_rotation] = 1
        trans[ji.id, ji.v_translation] = 1
    pairs = robot.collision_pairs
    A_rot = np.zeros((len(pairs), nj))
    A_trans = np.zeros((len(pairs), nj))
    # nested[i][k, j] = 1: joint i translates the body of pair k whose reach from the
    # rotating joint j (an ancestor of i) therefore grows by |translation of i|
    nested: dict[int, np.ndarray] = {}
    for k, p in enumerate(pairs):
        ga = robot.collision_model.getGeometryId(p.first)
        gb = robot.collision_model.getGeometryId(p.second)
        anc_a, anc_b = ancestors(model, p.first_joint), ancestors(model, p.second_joint)
        common = set(anc_a) & set(anc_b)
        for anc, g in ((anc_a, ga), (anc_b, gb)):
            chain = [j for j in anc if j not in common]   # child first
            for pos, j in enumerate(chain):
                A_rot[k, j] = reach[j, g]
                A_trans[k, j] = 1.0
                joint = by_id.get(j)
                if joint is None or not joint.translates:
                    continue
                above = [a for a in chain[pos + 1:] if a in by_id and by_id[a].rotates]
                if above:
                    B = nested.setdefault(j, np.zeros((len(pairs), nj)))
                    B[k, above] = 1.0
    for a in (rot, trans, A_rot, A_trans, *nested.values()):
        a.flags.writeable = False
    return _SpeedTables(rot, trans, A_rot, A_trans,
                        [(by_id[i].q_translation, B) for i, B in sorted(nested.items())], pairs)


class PathValidator(abc.ABC):
    """Validates paths; subclasses implement :meth:`_validate_piece` for non-vector paths."""

    def __init__(self, space: ConfigurationSpace, checker: CollisionChecker):
        self.space = space
        self.checker = checker

    def validate(self, path: Path) -> PathValidationResult:
        """Validate ``path`` from its start; return the valid prefix and the first failure."""
        calls0 = self.checker.calls
        pieces = path.paths if isinstance(path, PathVector) else [path]
        offset = 0.0
        for piece in pieces:
            # an exact constrained path is its inner path
            checked = cast("ConstrainedPath", piece).inner if getattr(piece, "exact", False) else piece
            ok_until, failure = self._validate_piece(checked)
            if failure is not None:
                t = offset + ok_until
                failure = ValidationFailure(failure.reason, offset + failure.t, failure.q,
                                            failure.collision, failure.message)
                return PathValidationResult(False, t, path.extract(0.0, t), failure,
                                            self.checker.calls - calls0)
            offset += piece.length
        return PathValidationResult(True, path.length, path, None, self.checker.calls - calls0)

    @abc.abstractmethod
    def _validate_piece(self, path: Path) -> tuple[float, ValidationFailure | None]:
        """``(valid_until, failure)`` for one piece (parameters local to the piece)."""


class DiscretizedValidator(PathValidator):
    """Checks configurations every ``step`` of path parameter, ends included.

    Args:
        step: parameter step (weighted distance, roughly metres of body travel).
    """

    def __init__(self, space: ConfigurationSpace, checker: CollisionChecker, step: float = 0.05):
        super().__init__(space, checker)
        if not step > 0:
            raise ValueError(f"discretization step must be positive, got {step}")
        self.step = float(step)

    def _validate_piece(self, path: Path):
        L = path.length
        n = max(int(np.ceil(L / self.step - 1e-12)), 1)
        if isinstance(path, StraightPath):
            return self._validate_straight(path, n)
        last_ok = 0.0
        for i in range(n + 1):
            t = L * i / n
            q = path(t)
            f = validate_configuration(self.space, self.checker, q, t)
            if f is not None:
                return last_ok, f
            last_ok = t
        return L, None

    def _validate_straight(self, path: StraightPath, n: int):
        L, q0, q1 = path.length, path.q0, path.q1
        failure = _path_bounds_failure(self.space, path)
        if failure is not None:
            return 0.0, failure
        interpolate, collides = self.space.group.interpolate, self.checker.in_collision
        for i in range(n + 1):
            q = q0 if i == 0 else interpolate(q0, q1, i / n)
            if collides(q):
                rep = self.checker.first_report()
                t = L * i / n
                return (L * (i - 1) / n if i > 0 else 0.0), ValidationFailure(
                    FailureReason.COLLISION, t, q, rep, str(rep))
        return L, None


class CertifiedValidator(PathValidator):
    """Continuous validation that certifies straight paths collision free.

    Args:
        robot: the composite robot (for the reach bounds).
        min_clearance: distance (m) under which a pair is treated as touching.
        refine_below: lower bound (m) under which the limiting pair's convex-hull
            distance is computed (0 disables refinement).
        max_refine: hull distances computed per check at most.
        backoff: on failure, the valid prefix ends where the failing pair is about
            ``backoff`` metres of relative travel before the failure (but never before the
            path's start), so that planners do not leave nodes touching obstacles.
        max_checks: collision calls allowed per straight piece before giving up
            (reported as ``CLEARANCE``).
        probe_step: before certifying a straight path, configurations are checked every
            ``probe_step`` of path parameter (the end always): a path found colliding
            there is refused at once, its prefix certified only up to where it comes
            within ``backoff`` of the collision (0 disables probing).
    """

    def __init__(self, robot: CompositeRobot, space: ConfigurationSpace, checker: CollisionChecker,
                 min_clearance: float = 1e-4, backoff: float = 0.01, max_checks: int = 100_000,
                 refine_below: float = 0.05, max_refine: int = 4, probe_step: float = 0.05):
        super().__init__(space, checker)
        if not probe_step >= 0:
            raise ValueError(f"probe_step must be >= 0, got {probe_step}")
        self.probe_step = float(probe_step)
        if not refine_below >= 0 or max_refine < 0:
            raise ValueError("refine_below must be >= 0 and max_refine >= 0")
        self.refine_below = float(refine_below)
        self.max_refine = int(max_refine)
        if not backoff >= 0:
            raise ValueError(f"backoff must be >= 0, got {backoff}")
        self.backoff = float(backoff)
        if not min_clearance > 0:
            raise ValueError(f"min_clearance must be positive, got {min_clearance}")
        self.min_clearance = float(min_clearance)
        self.max_checks = int(max_checks)
        tables = _speed_tables(robot, space)
        self._rot_sel, self._trans_sel = tables.rot_sel, tables.trans_sel
        self._A_rot_all, self._A_trans_all = tables.A_rot, tables.A_trans
        self._nested_all = tables.nested
        self._rows_key: np.ndarray | None = None
        if self.refine_below > 0 and self.max_refine > 0:
            checker.prepare_hulls()

    def velocity_bounds(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """Upper bounds of each active pair's relative speed per unit of ``u`` (m).

        A translating joint (prismatic, or the translation of a planar joint or of a
        free-flyer) below a rotating one lengthens the lever of the rotating joint by its
        translation, which moves on a straight line along the path: its norm is at most
        its larger value at the two ends. The bound is therefore finite for every joint
        type wherever it sits in the tree, and does not depend on any joint limits.
        """
        dq = self.space.difference(q0, q1)
        d2 = dq * dq
        w_rot = np.sqrt(self._rot_sel @ d2)
        w_trans = np.sqrt(self._trans_sel @ d2)
        A_rot, A_trans, nested = self._active_rows()
        V = A_rot @ w_rot + A_trans @ w_trans
        for sl, B in nested:
            travel = max(float(np.linalg.norm(q0[sl])), float(np.linalg.norm(q1[sl])))
            if travel > 0.0:
                V += travel * (B @ w_rot)
        return V

    def _active_rows(self) -> tuple[np.ndarray, np.ndarray, list]:
        """The speed-bound rows of the active pairs (cached while the active set stays)."""
        idx = self.checker.active_indices(copy=False)
        if self._rows_key is not idx:
            self._rows = (self._A_rot_all[idx], self._A_trans_all[idx],
                          [(sl, B[idx]) for sl, B in self._nested_all])
            self._rows_key = idx
        return self._rows

    def _validate_piece(self, path: Path):
        if isinstance(path, StraightPath):
            return self._validate_straight(path)
        # a non-straight piece: certify the straight segments between its samples
        knots = getattr(path, "knots", None)
        if knots is None:
            raise TypeError(f"certified validation needs straight pieces, got {type(path).__name__}")
        t_knots, q_knots = knots()
        for i in range(len(t_knots) - 1):
            seg = StraightPath(self.space, q_knots[i], q_knots[i + 1])
            ok, f = self._validate_straight(seg)
            if f is not None:
                scale = (t_knots[i + 1] - t_knots[i]) / seg.length if seg.length > 0 else 0.0
                return t_knots[i] + ok * scale, ValidationFailure(
                    f.reason, t_knots[i] + f.t * scale, f.q, f.collision, f.message)
        return path.length, None

    def _back(self, u: float, speed: float, distance: float | None = None) -> float:
        """``u`` moved back by ``distance`` (default ``backoff``) metres of travel at
        ``speed`` (never before the path's start)."""
        if speed <= 0 or u <= 0:
            return u
        return max(0.0, u - (self.backoff if distance is None else distance) / speed)

    def _probe(self, path: StraightPath) -> ValidationFailure | None:
        """The first collision among configurations every ``probe_step`` of ``path``
        (its end included, its start excluded), or ``None``."""
        L, q0, q1 = path.length, path.q0, path.q1
        n = max(int(np.ceil(L / self.probe_step - 1e-12)), 1) if self.probe_step > 0 else 1
        interpolate, collides = self.space.group.interpolate, self.checker.in_collision
        for i in range(1, n + 1):
            q = q1 if i == n else interpolate(q0, q1, i / n)
            if collides(q):
                rep = self.checker.first_report()
                return ValidationFailure(FailureReason.COLLISION, L * i / n, q, rep, str(rep))
        return None

    def _validate_straight(self, path: StraightPath):
        failure = _path_bounds_failure(self.space, path)
        if failure is not None:
            return 0.0, failure
        return self._advance(path, self._probe(path) if self.probe_step > 0 else None)

    def _local_probe(self, path: StraightPath, u: float, du: float, limit: float
                     ) -> ValidationFailure | None:
        """The first collision at ``u + du * 2**j`` (``j = 1, 2, ...``, below ``limit``)."""
        q0, q1, L = path.q0, path.q1, path.length
        du = max(du, 1e-9)
        v = u + 2.0 * du
        while v < limit:
            q = self.space.group.interpolate(q0, q1, v)
            if self.checker.in_collision(q):
                rep = self.checker.first_report()
                return ValidationFailure(FailureReason.COLLISION, v * L, q, rep, str(rep))
            du *= 2.0
            v = u + 2.0 * du
        return None

    def _advance(self, path: StraightPath, hit: ValidationFailure | None
                 ) -> tuple[float, ValidationFailure | None]:
        """Conservative advancement along ``path`` from ``u = 0``.

        Without ``hit`` it certifies the whole path or reports the first failure. With
        ``hit`` (a collision found further on, by the probes or by a local probe ahead of
        a pair coming within ``backoff``), it certifies the prefix up to where a pair
        that comes closer falls within ``backoff``, and reports ``hit``.
        """
        q0, q1, L = path.q0, path.q1, path.length
        end = hit.t / L if hit is not None and L > 0 else 1.0
        probe_du = self.probe_step / L if self.probe_step > 0 and L > 0 else 1.0
        local_probes = 2  # rounds of local probes left on this path
        refine = self.refine_below > 0 and self.max_refine > 0
        V = self.velocity_bounds(q0, q1)
        moving = V > 0
        Vm = V[moving]
        pair_ids = self.checker.active_indices(copy=False)[moving].tolist()
        ck = self.checker
        hull_distance, interpolate = ck.hull_distance, self.space.group.interpolate
        u = 0.0
        last_ok = 0.0
        # u = 0: check every pair (also the static ones: the start must be free)
        rep, lb = ck.distance_lower_bounds(q0)
        if rep is not None:
            return 0.0, ValidationFailure(FailureReason.COLLISION, 0.0, q0, rep, str(rep))
        if Vm.size == 0:
            return (L, None) if hit is None else (0.0, hit)
        floor = lb[moving] - LOWER_BOUND_TOLERANCE  # lower bounds valid at the current u
        floor0 = floor.copy()
        hulled: set[int] = set()
        du_prev = 0.0
        for _ in range(self.max_checks):
            if u > 0.0:
                # carry the bounds from the previous check, re-check only the pairs that
                # would limit a step of twice the previous one
                step = Vm * du_prev
                floor -= step
                need = np.flatnonzero(floor < step + step)
                q = interpolate(q0, q1, u)
                ck.place(q)
                hulled = set()  # pairs whose hull distance at u is known
                for i in need.tolist():
                    # the convex hulls' distance first: cheap and tight when positive
                    b = hull_distance(pair_ids[i]) if refine else 0.0
                    if b > 0.0:
                        hulled.add(i)
                        if b > floor[i]:
                            floor[i] = b
                        continue
                    b = ck.pair_lower_bound(pair_ids[i])
                    if b <= 0.0:
                        pair = ck.pairs[pair_ids[i]]
                        rep = CollisionReport(pair, b)
                        back = self._back(last_ok, Vm[i])
                        return back * L, ValidationFailure(FailureReason.COLLISION, u * L, q, rep, str(rep))
                    if b - LOWER_BOUND_TOLERANCE > floor[i]:
                        floor[i] = b - LOWER_BOUND_TOLERANCE
                last_ok = u
            ratio = floor / Vm
            k = int(ratio.argmin())
            for _r in range(self.max_refine):
                if floor[k] >= self.refine_below or k in hulled:
                    break
                hulled.add(k)
                exact = hull_distance(pair_ids[k])
                if exact <= floor[k]:
                    break
                floor[k] = exact
                ratio[k] = exact / Vm[k]
                k = int(ratio.argmin())
            if floor[k] < self.backoff and floor[k] < 0.5 * floor0[k]:
                if hit is None and local_probes > 0:
                    # a pair comes close between two probes: look just ahead of it
                    local_probes -= 1
                    limit = min(end, (math.floor(u / probe_du) + 1.0) * probe_du)
                    hit = self._local_probe(path, u, max(float(floor[k]), 0.0) / Vm[k], limit)
                    if hit is not None:
                        end = hit.t / L
                if hit is not None:
                    # the path collides further on and this pair comes closer: the
                    # prefix ends about ``backoff`` away
                    return self._back(u, Vm[k], self.backoff - max(float(floor[k]), 0.0)) * L, hit
            if floor[k] < self.min_clearance:
                # last resort before refusing: the exact distance of that pair
                exact = ck.exact_distance(pair_ids[k]) - 1e-6
                if exact > floor[k]:
                    floor[k] = exact
                    ratio[k] = exact / Vm[k]
                    k = int(np.argmin(ratio))
            if floor[k] < self.min_clearance:
                pair = ck.pairs[pair_ids[k]]
                rep = CollisionReport(pair, float(floor[k]))
                q = q0 if u == 0.0 else self.space.interpolate(q0, q1, u)
                return self._back(last_ok, Vm[k]) * L, ValidationFailure(
                    FailureReason.CLEARANCE, u * L, q, rep,
                    f"{pair.first} and {pair.second} closer than {self.min_clearance:g} m "
                    f"({floor[k]:.3g} m)")
            du_prev = ratio[k]
            u += du_prev
            if u >= end:  # with a hit, only if the bounds were wrong: refuse anyway
                return (L, None) if hit is None else (end * L, hit)
        return last_ok * L, ValidationFailure(
            FailureReason.CLEARANCE, last_ok * L, path(last_ok * L), None,
            f"gave up after {self.max_checks} collision checks on one straight path")
