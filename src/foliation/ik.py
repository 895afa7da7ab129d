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
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace
from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.functions import RelativeTransformation
from foliation.constraints.implicit import ComparisonType, ImplicitConstraint
from foliation.errors import ConstraintError, PlanningError, UnknownNameError, show_numbers
from foliation.solver.newton import Solver, SolverOptions
from foliation.validation.result import FailureReason, ValidationFailure

__all__ = ["PoseTarget", "IKResult", "ConstraintSampler", "solve_ik", "FULL_MASK",
           "DEFAULT_RESTARTS"]

FULL_MASK = (True,) * 6
"""Every row of a pose: translation x, y, z and rotation rx, ry, rz."""

DEFAULT_RESTARTS = 20
"""Random restarts :func:`solve_ik` tries after the current configuration."""

DEFAULT_IK_OPTIONS = SolverOptions(max_iterations=100, min_predicted_decrease=0.0, damping=1e-3)
"""Newton options of :func:`solve_ik`: a restart far from the target needs more steps
than a projection from a nearby configuration, and a slow start is not abandoned."""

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

    Attributes:
        solver: the Newton solver holding the constraints.
    """

    def __init__(self, space: ConfigurationSpace, constraints: Sequence[Constraint], validate: Validate,
                 base: np.ndarray | None = None, options: SolverOptions | None = None,
                 accept: Callable[[np.ndarray], str | None] | None = None,
                 randomized: np.ndarray | None = None):
        self.space = space
        imp = [c for c in constraints if isinstance(c, ImplicitConstraint)]
        exp = [c for c in constraints if isinstance(c, ExplicitPose)]
        self.solver = Solver(space, imp, explicit=exp, options=options or DEFAULT_IK_OPTIONS)
        self.validate = validate
        self.accept = accept
        self.base = space.check(base, "base configuration") if base is not None else space.neutral()
        self._random = self.solver.variables.copy()
        if randomized is not None:
            self._random |= np.asarray(randomized, dtype=bool)

    def random_start(self, rng: np.random.Generator) -> np.ndarray:
        """A start: the coordinates the constraints depend on drawn uniformly in the
        bounds, the others those of :attr:`base`."""
        q = self.base.copy()
        r = self.space.random(rng)
        q[self._random] = r[self._random]
        return q

    def attempt(self, q_start: np.ndarray) -> tuple[np.ndarray | None, str, ValidationFailure | None]:
        """Project ``q_start`` and test the result: ``(q, "ok", None)``, or ``(None,
        cause, failure)`` with the cause as counted by :class:`IKResult`."""
        res = self.solver.solve(q_start)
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
        """One attempt from a random start: a valid configuration or ``None``."""
        return self.attempt(self.random_start(rng))[0]

    def solve(self, rng: np.random.Generator, n_solutions: int = 1, restarts: int = DEFAULT_RESTARTS,
              q_start: np.ndarray | None = None, min_distance: float = 1e-3) -> IKResult:
        """Up to ``n_solutions`` distinct valid configurations: from ``q_start`` first
        (when given), then from ``restarts`` random starts (:meth:`random_start`),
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
            q, cause, f = self.attempt(s if s is not None else self.random_start(rng))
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
        An :class:`IKResult`: the solutions, or the reason there are none.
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
