"""The planner base: one loop for every planner, plain, constrained or manipulation.

:class:`Planner` runs the loop (check the queries; roadmap with the initial configuration
and the goals; a direct connection first, as HPP does; iterations until the initial
configuration's component holds a goal or the budget is spent; statistics) and leaves
to subclasses one iteration (:meth:`Planner.iterate`) and, where they differ, how query
nodes are added and connected and what the result carries.
"""

from __future__ import annotations

import abc
import logging
from collections.abc import Callable

import numpy as np

from foliation.paths.path import PathVector
from foliation.planners.problem import PlanningProblem, Problem, QueryError
from foliation.planners.result import (
    Budget,
    PlannerOptions,
    PlanningResult,
    PlanningStats,
    Progress,
    Status,
)
from foliation.planners.roadmap import Roadmap

__all__ = ["Planner", "MIN_EXTENSION", "GOAL_SAMPLING", "FIRST_GOAL_ATTEMPTS", "MAX_SAMPLED_GOALS"]

log = logging.getLogger(__name__)

MIN_EXTENSION = 1e-6
"""Extensions shorter than this (path parameter) add no node."""

GOAL_SAMPLING = 0.05
"""Probability, at each iteration, of drawing one more goal configuration from a goal
set (:class:`~foliation.goals.GoalSet`)."""

FIRST_GOAL_ATTEMPTS = 50
"""Attempts at drawing a first configuration of each goal set before planning; a goal
set with none is refused (:class:`~foliation.planners.problem.QueryError`) when no other
goal is left."""

MAX_SAMPLED_GOALS = 20
"""Most configurations drawn from one goal set in a run."""


class Planner(abc.ABC):
    """Base of every planner.

    Args:
        problem: the problem (a :class:`~foliation.planners.problem.Problem`).
        options: time and iteration limits, extension length.
        progress: called with a :class:`Progress` every ``options.progress_every``
            iterations.
    """

    name = "planner"

    def __init__(self, problem: Problem, options: PlannerOptions | None = None,
                 progress: Callable[[Progress], None] | None = None):
        self.problem = problem
        self.options = options or PlannerOptions()
        self.progress = progress
        self.roadmap = Roadmap(problem.space)

    def solve(self, rng: np.random.Generator) -> PlanningResult:
        """Run until solved or out of budget.

        Args:
            rng: the only source of randomness of the run.

        Raises:
            QueryError: the start or a goal is invalid (in collision, out of bounds, off
                the constraints, in no state), or no goal configuration could be drawn
                from any goal set (the reason says why).
        """
        pb = self.problem
        budget = Budget(self.options)  # the queries' checks and first connections count too
        self.budget = budget
        """The run's budget (:class:`~foliation.planners.result.Budget`), for subclasses that
        hand part of it to inner planners."""
        self._prepare()
        pb.check_queries()
        calls0 = self._collision_calls()
        rm = self.roadmap
        self.init_node = self._add_query(pb.q_init)
        self.goal_nodes = [self._add_query(g) for g in pb.q_goals]
        self._first_goals(rng, budget)
        goal = self._reached()
        status = None
        if goal is None:
            for gn in self.goal_nodes:
                status = budget.exhausted()
                if status is not None:
                    break
                self._connect(self.init_node, gn)
            goal = self._reached()
        while goal is None and status is None:
            status = budget.exhausted()
            if status is not None:
                break
            budget.iterations += 1
            if pb.goal_sets and rng.random() < GOAL_SAMPLING:
                self._sample_goal(rng)
            self.iterate(rng)
            goal = self._reached()
            if self.progress is not None and budget.iterations % self.options.progress_every == 0:
                self.progress(Progress(budget.iterations, len(rm), rm.n_components, budget.elapsed()))
        wall, cpu = budget.times()
        stats = PlanningStats(wall, cpu, budget.iterations, len(rm),
                              self._collision_calls() - calls0, rm.n_components,
                              sum(self._sampled_goals))
        if goal is None:
            assert status is not None  # the loop stops unsolved only when the budget is spent
            return self._result(status, None, None, stats, None)
        edges = rm.path_edges(self.init_node, self.goal_nodes[goal])
        return self._result(Status.SOLVED, self._solution_path(goal, edges), edges, stats, goal)

    def _first_goals(self, rng: np.random.Generator, budget: Budget) -> None:
        """A first configuration of each goal set (:data:`FIRST_GOAL_ATTEMPTS` attempts
        each); raise :class:`QueryError` when there is no goal at all."""
        pb = self.problem
        self._sampled_goals = [0] * len(pb.goal_sets)
        self._goal_turn = 0
        reasons = []
        for i, gs in enumerate(pb.goal_sets):
            if budget.exhausted() is not None:
                break
            res = gs.find(rng, FIRST_GOAL_ATTEMPTS)
            if res.success:
                self._add_goal(i, res.solutions[0])
            else:
                reasons.append(f"{gs.name}: {res.reason}")
        if not self.goal_nodes:
            raise QueryError("no goal configuration: " + "; ".join(reasons or ["no time left"]), "goals")

    def _sample_goal(self, rng: np.random.Generator) -> None:
        """One more goal configuration from the goal sets, in turn (at most
        :data:`MAX_SAMPLED_GOALS` each)."""
        sets = self.problem.goal_sets
        i = self._goal_turn % len(sets)
        self._goal_turn += 1
        if self._sampled_goals[i] >= MAX_SAMPLED_GOALS:
            return
        q = sets[i].sample(rng)
        if q is not None:
            self._add_goal(i, q)

    def _add_goal(self, index: int, q: np.ndarray) -> None:
        self._sampled_goals[index] += 1
        self.goal_nodes.append(self._add_query(q))

    def _reached(self) -> int | None:
        for i, gn in enumerate(self.goal_nodes):
            if self.roadmap.connected(self.init_node, gn):
                return i
        return None

    @abc.abstractmethod
    def iterate(self, rng: np.random.Generator) -> None:
        """One iteration: grow the roadmap."""

    # -- hooks ---------------------------------------------------------------------------
    def _prepare(self) -> None:  # noqa: B027 - an optional hook, empty by default
        """Before the queries are checked (a new run)."""

    def _collision_calls(self) -> int:
        """Collision calls made so far by the problem's checkers."""
        pb = self.problem
        assert isinstance(pb, PlanningProblem)  # other problems' planners override this hook
        return pb.checker.calls

    def _add_query(self, q: np.ndarray) -> int:
        """Add the initial configuration or a goal to the roadmap."""
        return self.roadmap.add_node(q)

    def _solution_path(self, goal: int, edges) -> PathVector:
        """The path of a solution through ``edges`` (oriented roadmap edges)."""
        path = self.roadmap.path(self.init_node, self.goal_nodes[goal])
        assert path is not None  # the goal is in the initial configuration's component
        return path

    def _result(self, status: Status, path, edges, stats: PlanningStats, goal: int | None) -> PlanningResult:
        """The result of the run."""
        return PlanningResult(status, path, edges, self.roadmap, stats, goal)

    # -- shared steps -------------------------------------------------------------------
    def _add_prefix(self, near: int, prefix, label: str | None = None, tag: str | None = None) -> int | None:
        """Add the end of a valid prefix from node ``near`` as a new node, with its edge;
        None if the prefix is too short to make a node."""
        if prefix.length <= MIN_EXTENSION:
            return None
        new = self.roadmap.add_node(prefix.end, tag=tag)
        self.roadmap.add_edge(near, new, prefix, label)
        return new

    def _extend(self, near: int, q_target: np.ndarray, max_length: float) -> int | None:
        """Extend from node ``near`` towards ``q_target``; add the valid prefix's end."""
        pb = self.problem
        assert isinstance(pb, PlanningProblem)  # the motion planners' step
        res = pb.direct_path(self.roadmap.configuration(near), q_target, max_length)
        return self._add_prefix(near, res.prefix)

    def _connect(self, a: int, b: int) -> bool:
        """Add an edge from node ``a`` to node ``b`` if the direct path is valid."""
        rm, pb = self.roadmap, self.problem
        assert isinstance(pb, PlanningProblem)  # other problems' planners override this step
        res = pb.direct_path(rm.configuration(a), rm.configuration(b))
        if res.valid:
            rm.add_edge(a, b, res.path)
            return True
        return False
