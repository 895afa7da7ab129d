"""Random motion planners: bi-RRT (RRT-Connect), diffusing RRT and PRM.

All share one loop shape (:class:`Planner`): the roadmap starts with the initial
configuration and the goals, each iteration grows it, and the run stops when the initial
configuration's component contains a goal, or when the budget is spent.
"""

from __future__ import annotations

import abc
import logging
from collections.abc import Callable

import numpy as np

from foliation.planners.problem import PlanningProblem
from foliation.planners.result import (
    Budget,
    PlannerOptions,
    PlanningResult,
    PlanningStats,
    Progress,
    Status,
)
from foliation.planners.roadmap import Roadmap

__all__ = ["Planner", "BiRRT", "DiffusingRRT", "PRM", "PLANNERS", "make_planner"]

log = logging.getLogger(__name__)

_MIN_EXTENSION = 1e-6


class Planner(abc.ABC):
    """Base of the roadmap planners.

    Args:
        problem: the planning problem.
        options: time and iteration limits, extension length.
        progress: called with a :class:`Progress` every ``options.progress_every``
            iterations.
    """

    name = "planner"

    def __init__(self, problem: PlanningProblem, options: PlannerOptions | None = None,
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
            PlanningError: the start or a goal is in collision or out of bounds.
        """
        pb = self.problem
        pb.check_queries()
        calls0 = pb.checker.calls
        budget = Budget(self.options)
        rm = self.roadmap
        self.init_node = rm.add_node(pb.q_init)
        self.goal_nodes = [rm.add_node(g) for g in pb.q_goals]
        status = None
        goal = self._reached()
        if goal is None:
            # a direct path first, as HPP does
            for gn in self.goal_nodes:
                self._connect(self.init_node, gn)
            goal = self._reached()
        while goal is None:
            status = budget.exhausted()
            if status is not None:
                break
            budget.iterations += 1
            self.iterate(rng)
            goal = self._reached()
            if self.progress is not None and budget.iterations % self.options.progress_every == 0:
                self.progress(Progress(budget.iterations, len(rm), rm.n_components, budget.elapsed()))
        wall, cpu = budget.times()
        stats = PlanningStats(wall, cpu, budget.iterations, len(rm),
                              pb.checker.calls - calls0, rm.n_components)
        if goal is None:
            return PlanningResult(status, None, None, rm, stats)
        edges = rm.path_edges(self.init_node, self.goal_nodes[goal])
        path = rm.path(self.init_node, self.goal_nodes[goal])
        return PlanningResult(Status.SOLVED, path, edges, rm, stats, goal)

    def _reached(self) -> int | None:
        for i, gn in enumerate(self.goal_nodes):
            if self.roadmap.connected(self.init_node, gn):
                return i
        return None

    @abc.abstractmethod
    def iterate(self, rng: np.random.Generator) -> None:
        """One iteration: grow the roadmap."""

    # -- shared steps -------------------------------------------------------------------
    def _extend(self, near: int, q_target: np.ndarray, max_length: float) -> int | None:
        """Extend from node ``near`` towards ``q_target``; add the valid prefix's end."""
        rm = self.roadmap
        res = self.problem.direct_path(rm.configuration(near), q_target, max_length)
        if res.prefix.length <= _MIN_EXTENSION:
            return None
        new = rm.add_node(res.prefix.end)
        rm.add_edge(near, new, res.prefix)
        return new

    def _connect(self, a: int, b: int) -> bool:
        """Add an edge from node ``a`` to node ``b`` if the direct path is valid."""
        rm = self.roadmap
        res = self.problem.direct_path(rm.configuration(a), rm.configuration(b))
        if res.valid:
            rm.add_edge(a, b, res.path)
            return True
        return False


class BiRRT(Planner):
    """RRT-Connect: two trees, one grown from the start and one from the goals.

    Each iteration extends one tree towards a random sample (keeping the valid prefix,
    at most ``max_extension``), then extends the other tree greedily towards the new
    node: if that path is valid the trees are connected. The trees swap roles every
    iteration. With several goals, the goal side takes each goal's component in turn.
    """

    name = "birrt"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._turn = 0

    def _tree_nodes(self, start_side: bool) -> int:
        return self.init_node if start_side else self.goal_nodes[self._turn // 2 % len(self.goal_nodes)]

    def iterate(self, rng):
        rm = self.roadmap
        q_rand = self.problem.sample(rng)
        self._turn += 1
        if q_rand is None:
            return
        a_side = self._turn % 2 == 1
        a, b = self._tree_nodes(a_side), self._tree_nodes(not a_side)
        near = rm.nearest(q_rand, component=a)[0]
        new = self._extend(near, q_rand, self.options.max_extension)
        if new is None:
            return
        q_new = rm.configuration(new)
        near_b = rm.nearest(q_new, component=b)[0]
        res = self.problem.direct_path(rm.configuration(near_b), q_new)
        if res.valid:
            rm.add_edge(near_b, new, res.path)
        elif res.prefix.length > _MIN_EXTENSION:
            n2 = rm.add_node(res.prefix.end)
            rm.add_edge(near_b, n2, res.prefix)


class DiffusingRRT(Planner):
    """HPP's diffusing planner: every connected component grows towards each sample.

    Each iteration extends the nearest node of every component towards a random sample,
    then tries to join the new nodes to each other and to the nearest nodes of the other
    components found in this iteration; a join that fails still keeps its valid prefix
    (a greedy step towards the other component).
    """

    name = "diffusing"

    def iterate(self, rng):
        rm = self.roadmap
        q_rand = self.problem.sample(rng)
        if q_rand is None:
            return
        new_nodes, nears = [], []
        for cc in rm.components():
            near = rm.nearest(q_rand, component=cc[0])[0]
            nears.append(near)
            new = self._extend(near, q_rand, self.options.max_extension)
            if new is not None:
                new_nodes.append(new)
        for i, a in enumerate(new_nodes):
            for b in new_nodes[i + 1:] + nears:
                if not rm.connected(a, b):
                    self._join(a, b)

    def _join(self, a: int, b: int) -> None:
        """Direct path from node ``a`` to node ``b``: an edge if valid, else its prefix."""
        rm = self.roadmap
        res = self.problem.direct_path(rm.configuration(a), rm.configuration(b))
        if res.valid:
            rm.add_edge(a, b, res.path)
        elif res.prefix.length > _MIN_EXTENSION:
            n = rm.add_node(res.prefix.end)
            rm.add_edge(a, n, res.prefix)


class PRM(Planner):
    """Probabilistic roadmap: valid samples joined to their nearest neighbours.

    Each iteration adds one valid sample and tries direct paths to the
    ``connect_neighbours`` nearest nodes of each other component (at least 3).
    """

    name = "prm"

    def iterate(self, rng):
        rm = self.roadmap
        q = self.problem.sample(rng)
        if q is None or self.problem.validate_configuration(q) is not None:
            return
        new = rm.add_node(q)
        k = max(self.options.connect_neighbours, 3)
        for cc in rm.components():
            if rm.connected(cc[0], new):
                continue
            for other in rm.nearest(q, component=cc[0], k=k):
                if self._connect(other, new):
                    break


PLANNERS: dict[str, type[Planner]] = {"birrt": BiRRT, "diffusing": DiffusingRRT, "prm": PRM}


def make_planner(name: str, problem: PlanningProblem, options: PlannerOptions | None = None,
                 progress=None) -> Planner:
    """Planner by name (``birrt``, ``diffusing``, ``prm``)."""
    from foliation.errors import UnknownNameError

    try:
        cls = PLANNERS[name]
    except KeyError:
        raise UnknownNameError("planner", name, PLANNERS) from None
    return cls(problem, options, progress)
