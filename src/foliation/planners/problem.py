"""A motion planning problem and the step-by-step primitives a planner is made of.

The primitives are public so that a student writes RRT in a page of Python:

>>> q_rand = problem.sample(rng)                       # doctest: +SKIP
>>> near = roadmap.nearest(q_rand, component=0)[0]     # doctest: +SKIP
>>> res = problem.direct_path(roadmap.configuration(near), q_rand)  # doctest: +SKIP
>>> res.valid, res.prefix.length, res.failure          # doctest: +SKIP
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from foliation.collision.checker import CollisionChecker
from foliation.configuration.space import ConfigurationSpace
from foliation.errors import PlanningError, UnknownNameError
from foliation.model.composite import CompositeRobot
from foliation.paths.path import Path, PathVector
from foliation.planners.motion import DirectPathResult, Motion
from foliation.validation.result import PathValidationResult, ValidationFailure
from foliation.validation.validators import PathValidator

__all__ = ["Problem", "PlanningProblem", "DirectPathResult", "QueryError", "ALL_PLANNERS"]

ALL_PLANNERS = ("birrt", "diffusing", "prm", "manipulation-rrt", "states-path-finder")
"""Every planner name, whatever the problem (the CLI's ``--planner`` choices)."""


class QueryError(PlanningError):
    """The initial configuration or a goal is invalid.

    Attributes:
        key: ``"initial"`` or ``"goals"`` (the problem file's key).
        index: the goal's index (``None`` for the initial configuration).
    """

    def __init__(self, message: str, key: str, index: int | None = None):
        super().__init__(message)
        self.key = key
        self.index = index


class Problem(abc.ABC):
    """What every planning problem offers: plain, constrained and manipulation.

    Attributes:
        robot: the composite robot.
        space: its configuration space.
        q_init: the initial configuration, shape ``(nq,)``.
        q_goals: goal configurations.
        goal_sets: goal sets (:class:`~foliation.goals.GoalSet`): every valid
            configuration satisfying some constraints is a goal; the planners sample them.
        name: for reports.
        planners: names of the planners that solve it (:meth:`make_planner`), the
            default first.
        graph: the constraint graph of a manipulation problem; ``None`` for motion
            planning.
    """

    robot: CompositeRobot
    space: ConfigurationSpace
    q_init: np.ndarray
    q_goals: list[np.ndarray]
    goal_sets: tuple = ()
    name: str
    planners: tuple[str, ...] = ()
    graph: Any = None  # a ConstraintGraph: manipulation is a higher layer, not imported here

    @abc.abstractmethod
    def check_queries(self) -> None:
        """Raise :class:`QueryError` if the initial configuration or a goal is invalid."""

    @abc.abstractmethod
    def make_planner(self, name: str | None = None, options=None, progress=None, **settings):
        """A planner of this problem (:class:`foliation.planners.Planner`) by name (default
        the first of :attr:`planners`); raises :class:`PlanningError` naming the valid ones."""

    @abc.abstractmethod
    def motion_of(self, transition: str | None) -> Motion:
        """The motion a path segment moves by: the problem's one motion, or the motion of
        the segment's transition (``transition`` names it in a manipulation path)."""

    def is_goal(self, q: np.ndarray, tolerance: float = 1e-6) -> bool:
        """Whether ``q`` reaches a goal: within ``tolerance`` (the space's distance) of a
        goal configuration, or in a goal set (its constraints within the goal set's
        tolerance)."""
        if any(self.space.distance(q, g) <= tolerance for g in self.q_goals):
            return True
        return any(gs.contains(q) for gs in self.goal_sets)

    def _planner_name(self, name: str | None) -> str:
        if name is None:
            return self.planners[0]
        if name not in self.planners:
            if name in ALL_PLANNERS:
                raise PlanningError(f"problem {self.name!r} is solved by {', '.join(self.planners)}, "
                                    f"not {name!r}")
            raise UnknownNameError("planner", name, self.planners)
        return name

    def _check_query(self, validate: Callable[[str, np.ndarray], None]) -> None:
        """Run ``validate(what, q)`` on the initial configuration and every goal, turning
        its :class:`PlanningError` into a :class:`QueryError` that names the key."""
        queries = [("initial configuration", "initial", None, self.q_init)] + [
            (f"goal configuration {i}", "goals", i, g) for i, g in enumerate(self.q_goals)]
        for what, key, index, q in queries:
            try:
                validate(what, q)
            except QueryError:
                raise
            except PlanningError as exc:
                raise QueryError(str(exc), key, index) from None


class PlanningProblem(Problem):
    """Everything a motion planner needs: space, one :class:`Motion`, queries.

    Args:
        robot: the composite robot.
        space: its configuration space (bounds and weights).
        checker: collision checker (owned by this problem's motion; not thread-safe).
        validator: path validator using ``checker``.
        q_init: initial configuration.
        q_goals: goal configurations (at least one, unless there are goal sets).
        goal_sets: goal sets (:class:`~foliation.goals.GoalSet`), sampled by the planners.
        steer: function making the path between two configurations (default: straight).
        sampler: function drawing a configuration from an ``np.random.Generator``
            (default: uniform in bounds); a constrained problem projects the samples.
        name: for reports.
    """

    planners = ("birrt", "diffusing", "prm")

    def __init__(self, robot: CompositeRobot, space: ConfigurationSpace,
                 checker: CollisionChecker, validator: PathValidator,
                 q_init: np.ndarray, q_goals: Sequence[np.ndarray],
                 steer: Callable[[np.ndarray, np.ndarray], Path] | None = None,
                 sampler: Callable[[np.random.Generator], np.ndarray | None] | None = None,
                 name: str = "problem", motion: Motion | None = None, goal_sets: Sequence = ()):
        self.robot = robot
        self.space = space
        self.name = name
        self.q_init = space.check(q_init, "initial configuration")
        goals = [space.check(g, f"goal configuration {i}") for i, g in enumerate(q_goals)]
        self.goal_sets = tuple(goal_sets)
        if not goals and not self.goal_sets:
            raise PlanningError("a planning problem needs at least one goal configuration or goal set")
        self.q_goals = goals
        self.motion = motion if motion is not None else Motion(space, checker, validator, steer=steer,
                                                               name=name)
        self._sampler = sampler or space.random

    def motion_of(self, transition: str | None = None) -> Motion:
        if transition is not None:
            raise PlanningError(f"problem {self.name!r} has no transitions (a segment names {transition!r})")
        return self.motion

    @property
    def checker(self) -> CollisionChecker:
        """The collision checker of the problem's motion."""
        return self.motion.checker

    @property
    def validator(self) -> PathValidator:
        """The path validator of the problem's motion."""
        return self.motion.validator

    def make_planner(self, name: str | None = None, options=None, progress=None, **settings):
        from foliation.planners.rrt import PLANNERS

        if settings:
            raise PlanningError(f"planner {name!r} takes no settings {sorted(settings)}")
        return PLANNERS[self._planner_name(name)](self, options, progress)

    # -- primitives ---------------------------------------------------------------------
    def sample(self, rng: np.random.Generator) -> np.ndarray | None:
        """A random configuration (``None`` when a constrained sample failed to project)."""
        return self._sampler(rng)

    def steer(self, q0: np.ndarray, q1: np.ndarray) -> Path | None:
        """The path the planner would take from ``q0`` to ``q1``, not validated (``None``
        when constrained and ``q0`` does not satisfy the constraints)."""
        return self.motion.steer(q0, q1)

    def validate_configuration(self, q: np.ndarray) -> ValidationFailure | None:
        """``None`` if ``q`` is within bounds and collision free, else the failure."""
        return self.motion.validate_configuration(q)

    def validate(self, path: Path) -> PathValidationResult:
        """Validate a path; the result carries its valid prefix."""
        return self.motion.validate(path)

    def direct_path(self, q0: np.ndarray, q1: np.ndarray, max_length: float = float("inf")
                    ) -> DirectPathResult:
        """Steer from ``q0`` towards ``q1`` (at most ``max_length``) and validate.

        Returns the path, its valid prefix and the first failure.
        """
        return self.motion.direct_path(q0, q1, max_length)

    def straighten(self, path: PathVector) -> PathVector:
        """``path`` in the form path files store and ``foliation check`` certifies:
        straight pieces (a plain problem's paths already are)."""
        return path

    def check_queries(self) -> None:
        """Raise :class:`QueryError` if the start or a goal is invalid."""
        def valid(what, q):
            f = self.validate_configuration(q)
            if f is not None:
                raise PlanningError(f"{what} is invalid: {f.message}")
        self._check_query(valid)
