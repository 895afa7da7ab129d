"""Random motion planners: bi-RRT (RRT-Connect), diffusing RRT and PRM.

All share the loop of :class:`~foliation.planners.planner.Planner`: the roadmap starts
with the initial configuration and the goals, each iteration grows it, and the run stops
when the initial configuration's component contains a goal, or when the budget is spent.
"""

from __future__ import annotations

import logging

from foliation.planners.planner import Planner
from foliation.planners.problem import PlanningProblem
from foliation.planners.result import PlannerOptions

__all__ = ["Planner", "BiRRT", "DiffusingRRT", "PRM", "PLANNERS", "make_planner"]

log = logging.getLogger(__name__)


class BiRRT(Planner):
    """RRT-Connect: two trees, one grown from the start and one from the goals.

    Each iteration extends one tree towards a random sample (keeping the valid prefix,
    at most ``max_extension``), then extends the other tree greedily towards the new
    node: if that path is valid the trees are connected. The trees swap roles every
    iteration. With several goals, the goal side takes each goal's component in turn.
    """

    name = "birrt"
    problem: PlanningProblem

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
        else:
            self._add_prefix(near_b, res.prefix)


class DiffusingRRT(Planner):
    """HPP's diffusing planner: every connected component grows towards each sample.

    Each iteration extends the nearest node of every component towards a random sample,
    then tries to join the new nodes to each other and to the nearest nodes of the other
    components found in this iteration; a join that fails still keeps its valid prefix
    (a greedy step towards the other component).
    """

    name = "diffusing"
    problem: PlanningProblem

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
        else:
            self._add_prefix(a, res.prefix)


class PRM(Planner):
    """Probabilistic roadmap: valid samples joined to their nearest neighbours.

    Each iteration adds one valid sample and tries direct paths to the
    ``connect_neighbours`` nearest nodes of each other component (at least 3).
    """

    name = "prm"
    problem: PlanningProblem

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


def make_planner(name: str, problem, options: PlannerOptions | None = None, progress=None,
                 **settings) -> Planner:
    """Planner by name for a problem (``birrt``, ``diffusing``, ``prm`` for motion
    planning; ``manipulation-rrt`` for a manipulation problem): the problem's
    :meth:`~foliation.planners.problem.Problem.make_planner`."""
    return problem.make_planner(name, options, progress, **settings)
