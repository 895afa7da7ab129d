"""From a planner's result to the path a robot executes and a path file stores.

:func:`solution` shortens a solved run with the optimizers that suit its problem and
returns a :class:`Solution`: straight pieces, grouped in segments. A motion planning
path (plain or constrained) is shortened by the random and partial shortcuts of
:mod:`foliation.optimization.shortcut`, and a constrained one is then re-projected into
certified straight pieces; a manipulation path is shortened run by run along its
transitions (:mod:`foliation.optimization.transition_shortcut`), after its detours through
other states that come back to a leaf are removed, and each of its roadmap
edges becomes a labelled segment. Which of the two happens depends on the problem's class,
so that callers such as the command line never ask.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from foliation.paths.metrics import PathMetrics, path_configurations, path_metrics
from foliation.paths.path import PathVector
from foliation.planners.problem import PlanningProblem, Problem
from foliation.planners.result import PlanningResult

__all__ = ["OptimizationOptions", "Solution", "solution", "DEFAULT_OPTIMIZATION_TIME", "ROUND",
           "SHORTCUT_SHARE", "LEAF_SHARE"]


DEFAULT_OPTIMIZATION_TIME = 2.0
"""Default CPU budget of the optimization (s), ``OptimizationOptions.time_limit``."""

SHORTCUT_SHARE = 0.7
"""Fraction of ``OptimizationOptions.time_limit`` the shortcuts may use; the leaf
straightening may go on to :data:`LEAF_SHARE`, the corner rounding has the rest (and what
the others left)."""

LEAF_SHARE = 0.85
"""Fraction of ``OptimizationOptions.time_limit`` at which the leaf straightening stops."""

ROUND = 5
"""Attempts per round: the budget is checked between rounds of this many attempts (per
run of a manipulation path), so a round may overrun it by one round's CPU."""


@dataclass(frozen=True)
class OptimizationOptions:
    """How a solution is shortened."""

    shortcut_iterations: int = 50
    """Random shortcut attempts (per run of one transition on one leaf for a manipulation
    path); 0 skips the random shortcut."""
    partial_shortcut_iterations: int = 30
    """Partial shortcut attempts (one joint group moved straight at a time); 0 skips it."""
    leaf_iterations: int = 2
    """Sweeps of the elastic band that pulls each constrained run taut on its leaf after
    the shortcuts (:func:`~foliation.optimization.leaf.straighten_on_leaf`); 0 skips it."""
    round_corners: bool = True
    """Round the sharp corners of the shortened path on its leaves
    (:func:`~foliation.optimization.corners.round_corners`), so that a retimed trajectory
    does not stop there."""
    time_limit: float = DEFAULT_OPTIMIZATION_TIME
    """CPU seconds for the whole optimization: the shortcuts run in rounds of
    :data:`ROUND` attempts and stop at the first round that ends past
    :data:`SHORTCUT_SHARE` of it, the corner rounding at the first corner past it (0: no
    optimization)."""

    def __post_init__(self):
        for name in ("shortcut_iterations", "partial_shortcut_iterations", "leaf_iterations"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        t = self.time_limit
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (math.isfinite(t) and t >= 0):
            raise ValueError(f"time_limit must be a finite number of CPU seconds >= 0, got {t!r}")

    @property
    def enabled(self) -> bool:
        return bool(self.shortcut_iterations or self.partial_shortcut_iterations) and self.time_limit > 0


class _Budget:
    """The CPU clock of one optimization: rounds of attempts until the iterations or
    the time are spent."""

    def __init__(self, options: OptimizationOptions):
        self.limit = options.time_limit
        self.t0 = time.process_time()
        self.spent = False
        self.attempts = {"shortcut": 0, "partial_shortcut": 0}
        self.corners = 0
        self.detours = 0
        self.leaf_gain = 0.0

    def rounds(self, kind: str, iterations: int):
        """The sizes of the rounds of ``iterations`` attempts, while the shortcuts' share
        of the time remains."""
        done = 0
        while done < iterations:
            if time.process_time() - self.t0 >= SHORTCUT_SHARE * self.limit:
                self.spent = True
                return
            k = min(ROUND, iterations - done)
            yield k
            done += k
            self.attempts[kind] += k

    def leaf_deadline(self) -> bool:
        """Whether the leaf straightening's share of the time is spent."""
        out = time.process_time() - self.t0 >= LEAF_SHARE * self.limit
        self.spent = self.spent or out
        return out

    def out_of_time(self) -> bool:
        """Whether the budget is spent (and remember it)."""
        out = time.process_time() - self.t0 >= self.limit
        self.spent = self.spent or out
        return out

    def stats(self) -> dict:
        return {"cpu_time_s": time.process_time() - self.t0, "time_limit_s": self.limit,
                "budget_spent": self.spent, "attempts": dict(self.attempts),
                "corners_rounded": self.corners, "edges_removed_with_detours": self.detours,
                "leaf_straightening_gain": self.leaf_gain}


@dataclass(frozen=True)
class Solution:
    """A solved path as straight pieces.

    Attributes:
        path: the straight pieces, from the initial configuration to a goal.
        segment_paths: the path of each labelled segment (its pieces), or ``None`` when
            each piece is its own unlabelled segment (motion planning).
        labels: one dict per labelled segment (``transition``, ``state``, ``reversed``),
            or ``None``.
        length_before_optimization: the planner's path length.
        optimization_cpu_s: CPU time of the shortcuts (``None`` when none ran).
        optimization_stats: ``cpu_time_s``, ``time_limit_s``, ``budget_spent`` (whether
            the budget stopped the shortcuts) and ``attempts`` per shortcut kind (empty
            when none ran).
    """

    path: PathVector
    segment_paths: list[PathVector] | None
    labels: list[dict] | None
    length_before_optimization: float
    optimization_cpu_s: float | None
    optimization_stats: dict = field(default_factory=dict)

    def metrics(self, robot, space) -> PathMetrics:
        """The common metric of the path (:func:`~foliation.paths.metrics.path_metrics`)
        from its waypoints, its changes of state counted from the segments' states."""
        states = [lab.get("state") for lab in self.labels] if self.labels is not None else None
        return path_metrics(robot, space, path_configurations(self.path), states)

    def piece_transitions(self) -> list[str | None] | None:
        """The transition of each straight piece (``None`` without labels)."""
        if self.labels is None:
            return None
        assert self.segment_paths is not None  # labelled segments have their paths
        return self._per_piece("transition")

    def piece_states(self) -> list[str | None] | None:
        """The state of each straight piece (its segment's; ``None`` without labels)."""
        if self.labels is None:
            return None
        return self._per_piece("state")

    def _per_piece(self, key: str) -> list[str | None]:
        assert self.segment_paths is not None and self.labels is not None
        return [lab.get(key) for sp, lab in zip(self.segment_paths, self.labels, strict=True)
                for _ in (sp.paths if isinstance(sp, PathVector) else [sp])]


def solution(problem: Problem, result: PlanningResult, rng: np.random.Generator,
             options: OptimizationOptions | None = None) -> Solution:
    """The solution of a solved ``result`` of ``problem``, shortened with ``options``
    (``None``: not shortened), drawing from ``rng``: the motion planning or the
    manipulation builder, by the problem's class (the manipulation one is loaded only for
    manipulation problems)."""
    if isinstance(problem, PlanningProblem):
        return _planning_solution(problem, result, rng, options)
    from foliation.manipulation.planner import ManipulationProblem

    if isinstance(problem, ManipulationProblem):
        return _manipulation_solution(problem, result, rng, options)
    raise TypeError(f"no solution builder for problems of type {type(problem).__name__}")


def _planning_solution(problem: PlanningProblem, result: PlanningResult, rng: np.random.Generator,
                       options: OptimizationOptions | None) -> Solution:
    path = result.path
    assert path is not None  # a solved result
    before = path.length
    cpu, stats = None, {}
    if options is not None and options.enabled:
        from foliation.optimization.corners import round_corners
        from foliation.optimization.shortcut import (
            PartialShortcutOptions,
            ShortcutOptions,
            partial_shortcut,
            random_shortcut,
        )

        budget = _Budget(options)
        for k in budget.rounds("shortcut", options.shortcut_iterations):
            path = random_shortcut(problem, path, rng, ShortcutOptions(k))
        for k in budget.rounds("partial_shortcut", options.partial_shortcut_iterations):
            path = partial_shortcut(problem, path, rng, PartialShortcutOptions(k))
        motion = problem.motion_of(None)
        if options.leaf_iterations and motion.solver is not None and not budget.leaf_deadline():
            from foliation.optimization.leaf import straighten_on_leaf

            shorter = straighten_on_leaf(motion, path, options.leaf_iterations, deadline=budget.leaf_deadline)
            budget.leaf_gain = path.length - shorter.length
            path = shorter if isinstance(shorter, PathVector) else PathVector(problem.space, [shorter])
        path = problem.straighten(path)
        if options.round_corners and not budget.out_of_time():
            path, n = round_corners(problem.motion_of(None), path, deadline=budget.out_of_time)
            budget.corners = n
        stats = budget.stats()
        cpu = stats["cpu_time_s"]
        return Solution(path, None, None, before, cpu, stats)
    return Solution(problem.straighten(path), None, None, before, cpu, stats)


def _manipulation_solution(problem, result, rng: np.random.Generator,
                           options: OptimizationOptions | None) -> Solution:
    from foliation.manipulation.planner import solution_segments

    edges = result.edges
    before = sum(e.path.length for e in edges)
    cpu, stats = None, {}
    budget = _Budget(options) if options is not None and options.enabled else None
    if budget is not None:
        from foliation.optimization.shortcut import PartialShortcutOptions, ShortcutOptions
        from foliation.optimization.transition_shortcut import (
            partial_shortcut_along_transitions,
            remove_detours,
            shortcut_along_transitions,
            straighten_along_transitions,
        )

        assert options is not None
        n_edges = len(edges)
        edges = remove_detours(problem.motions, list(edges),
                               deadline=budget.t0 + SHORTCUT_SHARE * budget.limit)
        budget.detours = n_edges - len(edges)
        for k in budget.rounds("shortcut", options.shortcut_iterations):
            edges = shortcut_along_transitions(problem.motions, edges, rng, ShortcutOptions(k))
        for k in budget.rounds("partial_shortcut", options.partial_shortcut_iterations):
            edges = partial_shortcut_along_transitions(problem.motions, edges, rng, PartialShortcutOptions(k))
        if options.leaf_iterations and not budget.leaf_deadline():
            length = sum(e.path.length for e in edges)
            edges = straighten_along_transitions(problem.motions, edges, options.leaf_iterations,
                                                 budget.leaf_deadline)
            budget.leaf_gain = length - sum(e.path.length for e in edges)
    segs = solution_segments(problem.motions, result, edges=edges)
    seg_paths = [s.path for s in segs]
    labels = [s.as_label() for s in segs]
    if budget is not None:
        assert options is not None
        if options.round_corners and not budget.out_of_time():
            seg_paths, budget.corners = _round_segment_corners(problem.motions, seg_paths, labels,
                                                               budget.out_of_time)
        stats = budget.stats()
        cpu = stats["cpu_time_s"]
    return Solution(PathVector(problem.space, seg_paths), seg_paths, labels, before, cpu, stats)


def _round_segment_corners(motions, seg_paths: list[PathVector], labels: list[dict], deadline
                           ) -> tuple[list[PathVector], int]:
    """Round the corners of a manipulation path (:func:`~foliation.optimization.corners.
    round_corners`) over each block of consecutive segments whose transitions certify the
    same paths (the same path constraints and collision pairs, on the same leaf: a transit
    then a grasp approach in one state), split back at the knots nearest the blocks'
    former segment boundaries; segments keep their labels."""
    from foliation.optimization.corners import round_corners

    space = motions.space
    out: list[PathVector] = []
    total = 0
    i = 0
    while i < len(seg_paths):
        j = i + 1
        key = motions.motion_key(labels[i]["transition"])
        state = _state_of(motions.graph, seg_paths[i].initial)
        while (j < len(seg_paths) and labels[j]["state"] == labels[i]["state"]
               and motions.motion_key(labels[j]["transition"]) == key
               # the boundary is not a configuration the path must pass: the previous
               # segment's transition ends in the state it lies in (not in a waypoint
               # state, a pregrasp, or another state)
               and _reaches(motions.graph, labels[j - 1]).name == labels[i]["state"]
               and _state_of(motions.graph, seg_paths[j].initial) is state
               and motions.same_leaf(labels[i]["transition"], seg_paths[i].initial, seg_paths[j].end)):
            j += 1
        block = [p for sp in seg_paths[i:j] for p in sp.paths]
        rounded, n = round_corners(motions.motion(labels[i]["transition"]), PathVector(space, block),
                                   deadline=deadline)
        total += n
        out.extend(_split(space, rounded, [sp.length for sp in seg_paths[i:j]]) if n else seg_paths[i:j])
        i = j
    return out, total


def _reaches(graph, label: dict):
    """The state a segment's transition goes to (its source when travelled backwards)."""
    t = graph.transition(label["transition"])
    return t.source if label.get("reversed") else t.target


def _state_of(graph, q: np.ndarray):
    from foliation.manipulation.graph import StateMembershipError

    try:
        return graph.state_of(q)
    except StateMembershipError:
        return None


def _split(space, path: PathVector, lengths: list[float]) -> list[PathVector]:
    """``path`` cut into ``len(lengths)`` parts at the knots nearest the cumulative
    ``lengths`` (each part at least one piece)."""
    pieces = list(path.paths)
    ends = np.cumsum([p.length for p in pieces])
    cuts: list[int] = []
    lo = 0
    for x in np.cumsum(lengths)[:-1]:
        k = int(np.argmin(np.abs(ends - x))) + 1
        k = min(max(k, lo + 1), len(pieces) - (len(lengths) - 1 - len(cuts)))
        cuts.append(k)
        lo = k
    bounds = [0, *cuts, len(pieces)]
    return [PathVector(space, pieces[a:b]) for a, b in pairwise(bounds)]
