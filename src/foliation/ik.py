"""Inverse kinematics: configurations that put frames at target poses, valid ones only.

A :class:`PoseTarget` names a frame, a pose and a mask; :func:`solve_ik` returns
configurations of a problem whose frames reach the targets, within the bounds and
collision free, from the current configuration first and then from random restarts::

    >>> target = PoseTarget("ur5/tool0", [0.4, 0.2, 0.5, 0, 1, 0, 0])      # doctest: +SKIP
    >>> res = solve_ik(problem, [target], np.random.default_rng(0))      # doctest: +SKIP
    >>> res.solutions[0] if res.success else res.reason                  # doctest: +SKIP

Underneath, :class:`ConstraintSampler` does the same for any set of numerical
constraints (the goal sets of :mod:`foliation.goals` sample their configurations
with it): Newton projection (:class:`~foliation.solver.Solver`) of a start whose
constrained coordinates are drawn uniformly in the bounds, then the problem's
configuration validity test.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace
from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.functions import RelativeTransformation
from foliation.constraints.implicit import ComparisonType, ImplicitConstraint
from foliation.errors import ConstraintError, PlanningError, UnknownNameError, show_numbers
from foliation.solver.newton import ProjectionResult, ProjectionStatus, Solver, SolverOptions
from foliation.validation.result import FailureReason, ValidationFailure

__all__ = ["PoseTarget", "IKResult", "ConstraintSampler", "solve_ik", "FULL_MASK",
           "DEFAULT_RESTARTS", "DEFAULT_IK_OPTIONS", "DEFAULT_START_CANDIDATES", "POLISH_OPTIONS",
           "POLISH_RESIDUAL"]

FULL_MASK = (True,) * 6
"""Every row of a pose: translation x, y, z and rotation rx, ry, rz."""

DEFAULT_RESTARTS = 20
"""Random restarts :func:`solve_ik` tries after the current configuration."""

DEFAULT_START_CANDIDATES = 4
"""Random configurations drawn per restart; the start is the one with the smallest
constraint error (a cheap first stage: an evaluation costs a few percent of a projection)."""

DEFAULT_IK_OPTIONS = SolverOptions(max_iterations=30, min_predicted_decrease=0.0, damping=1e-3,
                                   stall_iterations=8, stall_ratio=0.9)
"""Newton options of :func:`solve_ik` and :class:`ConstraintSampler`. A random restart is
far from the target: damping 1e-3 keeps the steps short near the singularities it crosses,
no start is abandoned for a small predicted decrease, and a start that has not divided its
error by 1.1 in 8 iterations (stuck near a singular configuration) is given up."""

POLISH_OPTIONS = SolverOptions(max_iterations=10, min_predicted_decrease=0.0, damping=1e-8)
"""Newton options of the second stage: a projection that ends within
:data:`POLISH_RESIDUAL` of the constraints without converging (damping slows the last
steps near a singular solution) continues from where it stopped with almost no damping."""

POLISH_RESIDUAL = 2e-2
"""Largest residual (inf norm, metres and radians) of a failed projection that the second
stage (:data:`POLISH_OPTIONS`) continues."""

Validate = Callable[[np.ndarray], "ValidationFailure | None"]
Constraint = ImplicitConstraint | ExplicitPose


@dataclass(frozen=True)
class PoseTarget:
    """A frame to bring to a pose.

    Attributes:
        frame: name of the moving frame (``ur5/tool0``).
        pose: target pose ``[x, y, z, qx, qy, qz, qw]`` of ``frame`` in ``reference``
            (a :class:`pinocchio.SE3` is accepted too).
        mask: the rows that must hold, translation x, y, z then rotation rx, ry, rz,
            expressed in the target frame (``[1, 1, 1, 0, 0, 0]``: a position only;
            ``[1, 1, 1, 1, 1, 0]``: free about the target's z axis).
        reference: the frame the pose is expressed in; ``None``: the world.
    """

    frame: str
    pose: tuple[float, ...]
    mask: tuple[bool, ...] = FULL_MASK
    reference: str | None = None

    def __post_init__(self):
        pose = pin.SE3ToXYZQUAT(self.pose) if isinstance(self.pose, pin.SE3) else self.pose
        p = np.asarray(pose, dtype=float).reshape(-1)
        if p.shape != (7,) or not np.all(np.isfinite(p)):
            raise ConstraintError(f"target pose of {self.frame}: expected [x, y, z, qx, qy, qz, qw] "
                                  f"(7 finite numbers), got {show_numbers(p)}")
        n = float(np.linalg.norm(p[3:]))
        if abs(n - 1.0) > 1e-6:
            raise ConstraintError(f"target pose of {self.frame}: the quaternion {show_numbers(p[3:])} "
                                  f"is not normalized (norm {n:.6g})")
        p[3:] /= n
        mask = tuple(bool(m) for m in self.mask)
        if len(mask) != 6 or not any(mask):
            raise ConstraintError(f"target pose of {self.frame}: a mask is 6 booleans (x y z rx ry rz), "
                                  f"at least one true; got {list(self.mask)}")
        object.__setattr__(self, "pose", tuple(float(x) for x in p))
        object.__setattr__(self, "mask", mask)

    @property
    def se3(self) -> pin.SE3:
        """The target pose as a :class:`pinocchio.SE3`."""
        return pin.XYZQUATToSE3(np.array(self.pose))

    def constraint(self, space: ConfigurationSpace, name: str | None = None) -> ImplicitConstraint:
        """The constraint ``pose of frame in reference == target`` on the masked rows.

        Raises:
            UnknownNameError: the frame or the reference is not a frame of the model.
        """
        for frame in (self.frame, self.reference):
            if frame is not None and frame != "world" and not space.model.existFrame(frame):
                raise UnknownNameError("frame", frame, [fr.name for fr in space.model.frames])
        f = RelativeTransformation(space, self.reference, self.frame, offset1=self.se3, mask=self.mask,
                                   name=name or f"pose of {self.frame}")
        return ImplicitConstraint(f, ComparisonType.EQUAL_TO_ZERO, name=name or f"pose of {self.frame}")


@dataclass(frozen=True)
class IKResult:
    """What :func:`solve_ik` (or :meth:`ConstraintSampler.solve`) found.

    Attributes:
        solutions: valid configurations satisfying the constraints, distinct, in the
            order found (the current configuration's first when it led to one).
        attempts: projections tried.
        failures: why the other attempts failed, counted by cause: ``projection:
            <status>`` (Newton did not converge, see
            :class:`~foliation.solver.ProjectionStatus`), ``bounds``, ``collision``,
            ``rejected`` (a caller's test, e.g. state membership), ``duplicate``.
        collisions: the colliding pairs of the ``collision`` failures, counted.
    """

    solutions: list[np.ndarray]
    attempts: int
    failures: dict[str, int] = field(default_factory=dict)
    collisions: dict[str, int] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return bool(self.solutions)

    @property
    def reason(self) -> str | None:
        """Why no solution was found, in one sentence (``None`` when one was)."""
        if self.solutions:
            return None
        parts = [f"{n} {cause}" for cause, n in sorted(self.failures.items(), key=lambda x: -x[1])]
        msg = f"no valid configuration in {self.attempts} attempt(s)"
        if parts:
            msg += ": " + ", ".join(parts)
        if self.collisions:
            top = sorted(self.collisions.items(), key=lambda x: -x[1])[:3]
            msg += "; colliding pairs: " + ", ".join(f"{p} ({n})" for p, n in top)
        return msg


class ConstraintSampler:
    """Valid configurations satisfying numerical constraints.

    Each attempt projects a start onto the constraints (Newton) and tests the result:
    within the bounds (the solver's own check), then ``validate`` (bounds and
    collisions), then ``accept`` (any further test, returning a reason to reject).

    How an attempt projects, beyond the plain :class:`~foliation.solver.Solver`:

    * **Full-circle joints** (a revolute joint whose bounds span at least 2 pi, like the
      [-pi, pi] of a UR5) are iterated without their bounds, then each angle is brought
      back into its bounds by a multiple of 2 pi (the representative nearest to the
      start's angle): the pose of every frame is the same. A solver that clamps them
      stops at +-pi where the solution lies just beyond, across the seam of the circle.
    * **Two stages**: a projection that stops within :data:`POLISH_RESIDUAL` of the
      constraints without converging continues with :data:`POLISH_OPTIONS` (almost no
      damping: quadratic convergence near a singular solution).
    * **Starts** (:meth:`solve`, :meth:`sample`): the best of ``start_candidates``
      uniform draws (:meth:`random_start`), by constraint error.

    Every configuration returned satisfies the constraints within the solver's
    ``error_threshold``, checked on the original bounds.

    Args:
        space: configuration space.
        constraints: implicit and explicit constraints (right-hand sides as given).
        validate: ``q -> None`` or the :class:`ValidationFailure` of an invalid
            configuration (a problem's ``validate_configuration``).
        base: the configuration whose coordinates random starts keep where the
            constraints do not depend on them (the other robots, the objects, the
            fingers); default the neutral configuration.
        options: Newton options (default :data:`DEFAULT_IK_OPTIONS`).
        accept: optional ``q -> None`` or a reason (a string) to reject ``q``.
        randomized: bool ``(nq,)``: coordinates random starts draw in the bounds besides
            those the constraints depend on (a robot free to end anywhere).
        start_candidates: uniform draws per random start, >= 1 (1: plain uniform starts).
        polish: run the second stage (:data:`POLISH_OPTIONS`).

    Attributes:
        solver: the Newton solver holding the constraints, on ``space`` and its bounds (the
            attempts iterate with a copy that leaves full-circle joints unbounded).
    """

    def __init__(self, space: ConfigurationSpace, constraints: Sequence[Constraint], validate: Validate,
                 base: np.ndarray | None = None, options: SolverOptions | None = None,
                 accept: Callable[[np.ndarray], str | None] | None = None,
                 randomized: np.ndarray | None = None, *,
                 start_candidates: int = DEFAULT_START_CANDIDATES, polish: bool = True):
        if not (isinstance(start_candidates, int) and start_candidates >= 1):
            raise ConstraintError(f"start_candidates must be an integer >= 1, got {start_candidates!r}")
        self.space = space
        imp = [c for c in constraints if isinstance(c, ImplicitConstraint)]
        exp = [c for c in constraints if isinstance(c, ExplicitPose)]
        opts = options or DEFAULT_IK_OPTIONS
        self.solver = Solver(space, imp, explicit=exp, options=opts)
        self.validate = validate
        self.accept = accept
        self.start_candidates = start_candidates
        self.base = space.check(base, "base configuration") if base is not None else space.neutral()
        self._random = self.solver.variables.copy()
        self._redundant = self.solver.m < int(self._random.sum())
        circle_space, self._circles = _unbounded_circles(space, self._random)
        self._newton = (self.solver if circle_space is space else
                        Solver(circle_space, imp, explicit=exp, options=opts))
        self._polish = None
        if polish:
            popts = replace(POLISH_OPTIONS, error_threshold=opts.error_threshold)
            self._polish = Solver(circle_space, imp, explicit=exp, options=popts)
        if randomized is not None:  # drawn at random, never moved by Newton
            self._random |= np.asarray(randomized, dtype=bool)

    def random_start(self, rng: np.random.Generator) -> np.ndarray:
        """A start: the coordinates the constraints depend on drawn uniformly in the
        bounds, the others those of :attr:`base`."""
        q = self.base.copy()
        r = self.space.random(rng)
        q[self._random] = r[self._random]
        return q

    def best_start(self, rng: np.random.Generator) -> np.ndarray:
        """The :meth:`random_start` of smallest constraint error (inf norm) among
        ``start_candidates`` draws; when the constraints leave freedom (fewer rows than
        the coordinates they depend on: a position-only target), the valid draws
        (``validate``) come first: the projection of a redundant target moves little, so
        a colliding start tends to give a colliding solution."""
        cands = [self.random_start(rng) for _ in range(self.start_candidates)]
        if len(cands) == 1:
            return cands[0]
        if self._redundant:
            valid = [c for c in cands if self.validate(c) is None]
            cands = valid or cands
        errs = [self._newton.error(c, checked=False) for c in cands]
        return cands[int(np.argmin(errs))]

    def project(self, q_start: np.ndarray) -> ProjectionResult:
        """Project ``q_start`` (both stages); a successful result's configuration has its
        full-circle angles back in their bounds and satisfies the constraints."""
        res = self._newton.solve(q_start)
        if not res.success and self._polish is not None and res.residual <= POLISH_RESIDUAL:
            res = self._polish.solve(res.q, checked=False)
        if not res.success or not self._circles:
            return res
        q = _wrap_angles(res.q, q_start, self._circles)
        if not self.solver.is_satisfied(q):  # the same poses up to rounding: never expected
            return replace(res, status=ProjectionStatus.INFEASIBLE, q=q)
        return replace(res, q=q)

    def attempt(self, q_start: np.ndarray) -> tuple[np.ndarray | None, str, ValidationFailure | None]:
        """Project ``q_start`` and test the result: ``(q, "ok", None)``, or ``(None,
        cause, failure)`` with the cause as counted by :class:`IKResult`."""
        res = self.project(q_start)
        if not res.success:
            return None, f"projection: {res.status.value}", None
        f = self.validate(res.q)
        if f is not None:
            return None, "bounds" if f.reason is FailureReason.BOUNDS else "collision", f
        if self.accept is not None:
            why = self.accept(res.q)
            if why is not None:
                return None, "rejected", None
        return res.q, "ok", None

    def sample(self, rng: np.random.Generator) -> np.ndarray | None:
        """One attempt from a random start (:meth:`best_start`): a valid configuration or
        ``None``."""
        return self.attempt(self.best_start(rng))[0]

    def solve(self, rng: np.random.Generator, n_solutions: int = 1, restarts: int = DEFAULT_RESTARTS,
              q_start: np.ndarray | None = None, min_distance: float = 1e-3) -> IKResult:
        """Up to ``n_solutions`` distinct valid configurations: from ``q_start`` first
        (when given), then from ``restarts`` random starts (:meth:`best_start`),
        stopping as soon as enough are found.

        Solutions closer than ``min_distance`` (the space's distance) to an earlier one
        count as ``duplicate``.
        """
        if n_solutions < 1:
            raise PlanningError(f"n_solutions must be >= 1, got {n_solutions}")
        if restarts < 0:
            raise PlanningError(f"restarts must be >= 0, got {restarts}")
        starts: list[np.ndarray | None] = [] if q_start is None else [self.space.check(q_start, "start")]
        starts += [None] * restarts
        sols: list[np.ndarray] = []
        failures: Counter[str] = Counter()
        pairs: Counter[str] = Counter()
        attempts = 0
        for s in starts:
            attempts += 1
            q, cause, f = self.attempt(s if s is not None else self.best_start(rng))
            if q is not None and any(self.space.distance(q, p) < min_distance for p in sols):
                q, cause = None, "duplicate"
            if q is None:
                failures[cause] += 1
                if f is not None and f.collision is not None:
                    pairs[str(f.collision.pair)] += 1
                continue
            sols.append(q)
            if len(sols) >= n_solutions:
                break
        return IKResult(sols, attempts, dict(failures), dict(pairs))


_TWO_PI = 2.0 * np.pi


def _unbounded_circles(space: ConfigurationSpace, variables: np.ndarray
                       ) -> tuple[ConfigurationSpace, list[tuple[int, float, float]]]:
    """A copy of ``space`` whose full-circle angles among ``variables`` are unbounded, and
    those angles ``(q index, lower, upper)``; ``space`` itself when there are none.

    A full-circle angle is the one coordinate of a joint that rotates without translating
    and whose bounds span at least 2 pi (a revolute joint; a continuous joint's (cos, sin)
    pair has no bounds to lift)."""
    lo, hi = space.lower, space.upper
    circles = []
    for ji in space.joints:
        s = ji.q_vector
        if (ji.rotates and not ji.translates and s.stop - s.start == 1 and variables[s.start]
                and hi[s.start] - lo[s.start] >= _TWO_PI - 1e-9):
            circles.append((s.start, float(lo[s.start]), float(hi[s.start])))
    if not circles:
        return space, []
    twin = ConfigurationSpace(space.model, space.weights)
    for ji in space.joints:
        b = np.empty(2 * ji.nq)
        b[0::2], b[1::2] = lo[ji.q_slice], hi[ji.q_slice]
        if any(k == ji.q_offset for k, _, _ in circles):
            b[:] = (-np.inf, np.inf)
        twin.set_bounds(ji.name, b.tolist())
    return twin, circles


def _wrap_angles(q: np.ndarray, ref: np.ndarray, circles) -> np.ndarray:
    """``q`` with each full-circle angle moved by a multiple of 2 pi into its bounds: the
    representative nearest to the angle of ``ref`` (a copy)."""
    q = q.copy()
    for k, lo, hi in circles:
        x = q[k] - _TWO_PI * round((q[k] - ref[k]) / _TWO_PI)
        if x < lo:
            x += _TWO_PI * np.ceil((lo - x) / _TWO_PI)
        elif x > hi:
            x -= _TWO_PI * np.ceil((x - hi) / _TWO_PI)
        q[k] = min(max(x, lo), hi)
    return q


def _problem_validate(problem, state) -> Validate:
    """The configuration test of a problem (with a state's collision semantics for a
    manipulation problem)."""
    from foliation.validation.validators import validate_configuration

    if problem.graph is None:
        return problem.validate_configuration
    checker = problem.state_checker(state) if state is not None else None
    if checker is None:
        from foliation.collision.checker import CollisionChecker

        checker = CollisionChecker(problem.robot)
    return lambda q: validate_configuration(problem.space, checker, q)


def solve_ik(problem, targets: Sequence[PoseTarget | Constraint], rng: np.random.Generator,
             n_solutions: int = 1, restarts: int = DEFAULT_RESTARTS, q_start: np.ndarray | None = None,
             state: str | None = None, options: SolverOptions | None = None) -> IKResult:
    """Configurations of ``problem`` that reach ``targets``, within bounds and collision free.

    Args:
        problem: a :class:`~foliation.planners.Problem` (its space, its validity test;
            the path constraints of a constrained problem hold too).
        targets: :class:`PoseTarget` s and/or constraints, all to satisfy at once.
        rng: the source of the random restarts.
        n_solutions: how many distinct configurations to return at most.
        restarts: random starts tried after ``q_start``.
        q_start: the current configuration, tried first (``None``: random starts
            only); the coordinates the targets do not depend on are taken from it (else
            from the problem's initial configuration).
        state: for a manipulation problem, the state the configurations lie in: its
            constraints hold and its collision semantics apply (``None``: every
            collision pair, no state constraint).
        options: Newton options (default :data:`DEFAULT_IK_OPTIONS`).

    Returns:
        An :class:`IKResult`: the solutions, or the reason there are none. Each solution
        satisfies every target within the Newton ``error_threshold`` (1e-4 by default, inf
        norm of the rows: metres and radians), is within the joint bounds and collision
        free.

    Example:
        >>> import numpy as np, pinocchio as pin, foliation as fo
        >>> problem = fo.load_problem(fo.resolve_problem("ur5-obstacles")).build()
        >>> model = problem.space.model
        >>> data = model.createData()  # the tool pose of the problem's goal: reachable
        >>> pin.framesForwardKinematics(model, data, problem.q_goals[0])
        >>> T_world_tool = data.oMf[model.getFrameId("ur5/tool0")]
        >>> target = fo.PoseTarget("ur5/tool0", T_world_tool)  # or [x, y, z, qx, qy, qz, qw]
        >>> res = fo.solve_ik(problem, [target], np.random.default_rng(0), n_solutions=2)
        >>> len(res.solutions), res.solutions[0].shape
        (2, (6,))
        >>> position_only = fo.PoseTarget("ur5/tool0", target.pose, mask=[1, 1, 1, 0, 0, 0])
        >>> fo.solve_ik(problem, [position_only], np.random.default_rng(0)).success
        True
        >>> far = fo.PoseTarget("ur5/tool0", [3, 0, 0.5, 0, 0, 0, 1])
        >>> fo.solve_ik(problem, [far], np.random.default_rng(0), restarts=2).reason
        'no valid configuration in 2 attempt(s): 2 projection: infeasible'
    """
    space = problem.space
    cons: list[Constraint] = [t.constraint(space) if isinstance(t, PoseTarget) else t for t in targets]
    if not cons:
        raise PlanningError("solve_ik needs at least one target")
    solver = getattr(getattr(problem, "motion", None), "solver", None)
    if solver is not None:  # a constrained problem: its path constraints hold too
        cons += list(solver.constraints) + list(solver.explicit)
    st = None
    if state is not None:
        if problem.graph is None:
            raise PlanningError(f"problem {problem.name!r} has no states (state {state!r} given)")
        st = problem.graph.state(state)
        cons += list(st.constraints) + list(problem.graph.global_constraints)
    base = q_start if q_start is not None else problem.q_init
    accept = None
    if st is not None:
        graph = problem.graph

        def accept(q):
            return None if graph.in_state(q, st) else f"not in state {st.name!r}"
    sampler = ConstraintSampler(space, cons, _problem_validate(problem, st), base, options, accept)
    return sampler.solve(rng, n_solutions, restarts, q_start)
