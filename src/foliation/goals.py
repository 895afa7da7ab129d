"""Goals as constraints: sets of goal configurations the planners sample.

A query's goal is a configuration, or a *goal set*: every valid configuration that
satisfies some constraints (HPP's goal constraints) and, in a manipulation problem, lies
in one of some states. A problem holds its goal configurations (``q_goals``) and its goal
sets (``goal_sets``); reaching any of them solves it. The planners draw configurations
from the goal sets as they grow their roadmaps (:class:`~foliation.planners.Planner`),
and :func:`foliation.problems.check.check_path` accepts a path whose end lies in a goal set.

* :class:`ConstraintGoal`: the configurations satisfying constraints (a frame pose with a
  mask, an object placed at a position, any named constraints), valid, optionally in one
  of some states of a constraint graph.

The constraint goals of problem files (``goals:`` entries with ``frame``, ``object`` or
``constraints``) are made by :mod:`foliation.problems.goals_spec`.
"""

from __future__ import annotations

import abc
from collections import Counter
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.implicit import ImplicitConstraint
from foliation.errors import PlanningError
from foliation.ik import DEFAULT_IK_OPTIONS, ConstraintSampler, IKResult
from foliation.solver.newton import Solver, SolverOptions
from foliation.validation.result import ValidationFailure

__all__ = ["GoalSet", "ConstraintGoal", "GOAL_TOLERANCE"]

Constraint = ImplicitConstraint | ExplicitPose

GOAL_TOLERANCE = 1e-3
"""Largest residual (metres, radians) of a goal constraint at a configuration that is
accepted as reaching the goal (the path check's constraint tolerance)."""


class GoalSet(abc.ABC):
    """Base of goal sets: what the planners and the path check use.

    Attributes:
        name: for messages (``goals[1]``).
    """

    name: str = "goal"

    @abc.abstractmethod
    def sample(self, rng: np.random.Generator) -> np.ndarray | None:
        """A valid goal configuration drawn at random, or ``None`` if this attempt failed."""

    @abc.abstractmethod
    def find(self, rng: np.random.Generator, attempts: int) -> IKResult:
        """Up to ``attempts`` samples, stopping at the first goal configuration; the
        result says why none was found."""

    @abc.abstractmethod
    def contains(self, q: np.ndarray, tolerance: float = GOAL_TOLERANCE) -> bool:
        """Whether ``q`` reaches the goal (constraints within ``tolerance``, and the state)."""


class ConstraintGoal(GoalSet):
    """The valid configurations satisfying constraints, optionally in some states.

    Args:
        space: configuration space.
        constraints: the goal constraints (constant right-hand sides).
        validate: without states, ``q -> None`` or the failure (bounds, collisions) of
            an invalid configuration.
        base: coordinates kept by the random starts where not drawn (the initial
            configuration).
        randomized: bool ``(nq,)``, coordinates the random starts draw in the bounds
            besides those the constraints depend on (a free robot); default none.
        motions, states: the motions of a constraint graph
            (:class:`~foliation.manipulation.motions.GraphMotions`) and the states the
            goal configurations lie in: their constraints hold too, and a configuration
            is valid with the state's collision checker
            (:meth:`~foliation.manipulation.motions.GraphMotions.state_checker`).
        options: Newton options.
        name: for messages.
    """

    def __init__(self, space, constraints: Sequence[Constraint],
                 validate: Callable[[np.ndarray], ValidationFailure | None] | None,
                 base: np.ndarray, randomized: np.ndarray | None = None, motions=None,
                 states: Sequence | None = None, options: SolverOptions | None = None, name: str = "goal"):
        self.space = space
        self.name = name
        self.constraints = tuple(constraints)
        self.graph: Any = motions.graph if motions is not None else None
        self.states = tuple(states) if states is not None else None
        options = options or DEFAULT_IK_OPTIONS
        if self.states is not None:
            if not self.states:
                raise PlanningError(f"{name}: no state can hold this goal")
            from foliation.validation.validators import validate_configuration

            self._samplers = []
            for st in self.states:
                cons = list(self.constraints) + list(st.constraints) + list(motions.graph.global_constraints)
                self._samplers.append(ConstraintSampler(
                    space, cons, partial(validate_configuration, space, motions.state_checker(st)), base,
                    options, accept=self._in_state(st), randomized=randomized))
        else:
            if validate is None:
                raise PlanningError(f"{name}: a goal set without states needs a validity test")
            self._samplers = [ConstraintSampler(space, self.constraints, validate, base, options,
                                                randomized=randomized)]
        self._goal_solver = Solver(space, [c for c in self.constraints if isinstance(c, ImplicitConstraint)],
                                   explicit=[c for c in self.constraints if isinstance(c, ExplicitPose)],
                                   options=options) if self.constraints else None
        self._turn = 0

    def _in_state(self, st):
        graph = self.graph

        def accept(q: np.ndarray) -> str | None:
            from foliation.manipulation.graph import StateMembershipError

            try:
                return None if graph.state_of(q) is st else f"not in state {st.name!r}"
            except StateMembershipError:
                return f"not in state {st.name!r}"
        return accept

    def _next_sampler(self) -> ConstraintSampler:
        s = self._samplers[self._turn % len(self._samplers)]
        self._turn += 1
        return s

    def sample(self, rng: np.random.Generator) -> np.ndarray | None:
        return self._next_sampler().sample(rng)

    def find(self, rng: np.random.Generator, attempts: int) -> IKResult:
        failures: Counter[str] = Counter()
        pairs: Counter[str] = Counter()
        for k in range(attempts):
            s = self._next_sampler()
            q, cause, f = s.attempt(s.best_start(rng))
            if q is not None:
                return IKResult([q], k + 1, dict(failures), dict(pairs))
            failures[cause] += 1
            if f is not None and f.collision is not None:
                pairs[str(f.collision.pair)] += 1
        return IKResult([], attempts, dict(failures), dict(pairs))

    def contains(self, q: np.ndarray, tolerance: float = GOAL_TOLERANCE) -> bool:
        if self._goal_solver is not None and not self._goal_solver.error(q) <= tolerance:
            return False
        if self.states is None:
            return True
        from foliation.manipulation.graph import StateMembershipError

        try:
            return self.graph.state_of(q) in self.states
        except StateMembershipError:
            return False

    def __repr__(self) -> str:
        states = f", states={[s.name for s in self.states]}" if self.states is not None else ""
        return f"ConstraintGoal({self.name!r}, constraints={[c.name for c in self.constraints]}{states})"
