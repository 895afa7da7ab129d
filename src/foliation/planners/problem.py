"""A motion planning problem and the step-by-step primitives a planner is made of.

The primitives are public so that a student writes RRT in a page of Python:

>>> q_rand = problem.sample(rng)                       # doctest: +SKIP
>>> near = roadmap.nearest(q_rand, component=0)[0]     # doctest: +SKIP
>>> res = problem.direct_path(roadmap.configuration(near), q_rand)  # doctest: +SKIP
>>> res.valid, res.prefix.length, res.failure          # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from foliation.collision.checker import CollisionChecker
from foliation.configuration.space import ConfigurationSpace
from foliation.errors import PlanningError
from foliation.model.composite import CompositeRobot
from foliation.paths.path import Path, StraightPath
from foliation.validation.result import PathValidationResult, ValidationFailure
from foliation.validation.validators import PathValidator, validate_configuration

__all__ = ["PlanningProblem", "DirectPathResult"]


@dataclass(frozen=True)
class DirectPathResult:
    """Result of :meth:`PlanningProblem.direct_path`.

    Attributes:
        valid: whether the whole path is valid.
        path: the full path (steered, and projected when the problem has constraints).
        prefix: its valid part (the whole path when ``valid``).
        failure: first failure along the path, or ``None``.
    """

    valid: bool
    path: Path
    prefix: Path
    failure: ValidationFailure | None


class PlanningProblem:
    """Everything a planner needs: space, collision checking, path validation, queries.

    Args:
        robot: the composite robot.
        space: its configuration space (bounds and weights).
        checker: collision checker (owned by this problem; not thread-safe).
        validator: path validator using ``checker``.
        q_init: initial configuration.
        q_goals: goal configurations (at least one).
        steer: function making the path between two configurations (default: straight).
        sampler: function drawing a configuration from an ``np.random.Generator``
            (default: uniform in bounds); a constrained problem projects the samples.
        name: for reports.
    """

    def __init__(self, robot: CompositeRobot, space: ConfigurationSpace,
                 checker: CollisionChecker, validator: PathValidator,
                 q_init: np.ndarray, q_goals: Sequence[np.ndarray],
                 steer: Callable[[np.ndarray, np.ndarray], Path] | None = None,
                 sampler: Callable[[np.random.Generator], np.ndarray | None] | None = None,
                 name: str = "problem"):
        self.robot = robot
        self.space = space
        self.checker = checker
        self.validator = validator
        self.name = name
        self.q_init = space.check(q_init, "initial configuration")
        goals = [space.check(g, f"goal configuration {i}") for i, g in enumerate(q_goals)]
        if not goals:
            raise PlanningError("a planning problem needs at least one goal configuration")
        self.q_goals = goals
        self._steer = steer or (lambda a, b: StraightPath(space, a, b))
        self._sampler = sampler or space.random

    # -- primitives ---------------------------------------------------------------------
    def sample(self, rng: np.random.Generator) -> np.ndarray | None:
        """A random configuration (``None`` when a constrained sample failed to project)."""
        return self._sampler(rng)

    def steer(self, q0: np.ndarray, q1: np.ndarray) -> Path:
        """The path the planner would take from ``q0`` to ``q1``, not validated."""
        return self._steer(q0, q1)

    def validate_configuration(self, q: np.ndarray) -> ValidationFailure | None:
        """``None`` if ``q`` is within bounds and collision free, else the failure."""
        return validate_configuration(self.space, self.checker, q)

    def validate(self, path: Path) -> PathValidationResult:
        """Validate a path; the result carries its valid prefix."""
        return self.validator.validate(path)

    def direct_path(self, q0: np.ndarray, q1: np.ndarray, max_length: float = float("inf")
                    ) -> DirectPathResult:
        """Steer from ``q0`` towards ``q1`` (at most ``max_length``) and validate.

        Returns the path, its valid prefix and the first failure.
        """
        path = self._steer(q0, q1)
        if path.length > max_length:
            path = path.extract(0.0, max_length)
        res = self.validator.validate(path)
        return DirectPathResult(res.valid, path, res.prefix, res.failure)

    def check_queries(self) -> None:
        """Raise :class:`PlanningError` if the start or a goal is invalid."""
        f = self.validate_configuration(self.q_init)
        if f is not None:
            raise PlanningError(f"initial configuration is invalid: {f.message}")
        for i, g in enumerate(self.q_goals):
            f = self.validate_configuration(g)
            if f is not None:
                raise PlanningError(f"goal configuration {i} is invalid: {f.message}")
