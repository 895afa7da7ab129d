"""From a planner's result to the path a robot executes and a path file stores.

:func:`solution` shortens a solved run with the optimizers that suit its problem and
returns a :class:`Solution`: straight pieces, grouped in segments. A motion planning
path (plain or constrained) is shortened by the random and partial shortcuts of
:mod:`foliation.optimization.shortcut`, and a constrained one is then re-projected into
certified straight pieces; a manipulation path is shortened run by run along its
transitions (:mod:`foliation.optimization.transition_shortcut`), and each of its roadmap
edges becomes a labelled segment. Which of the two happens depends on the problem's class,
so that callers such as the command line never ask.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from foliation.optimization.shortcut import (
    PartialShortcutOptions,
    ShortcutOptions,
    partial_shortcut,
    random_shortcut,
)
from foliation.paths.metrics import PathMetrics, path_configurations, path_metrics
from foliation.paths.path import PathVector
from foliation.planners.problem import PlanningProblem, Problem
from foliation.planners.result import PlanningResult

__all__ = ["OptimizationOptions", "Solution", "solution", "DEFAULT_OPTIMIZATION_TIME", "ROUND"]


DEFAULT_OPTIMIZATION_TIME = 1.0
"""Default CPU budget of the optimization (s), ``OptimizationOptions.time_limit``."""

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
    time_limit: float = DEFAULT_OPTIMIZATION_TIME
    """CPU seconds for the whole optimization: the shortcuts run in rounds of
    :data:`ROUND` attempts and stop at the first round that ends past it (0: no
    optimization)."""

    def __post_init__(self):
        for name in ("shortcut_iterations", "partial_shortcut_iterations"):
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

    def rounds(self, kind: str, iterations: int):
        """The sizes of the rounds of ``iterations`` attempts, while time remains."""
        done = 0
        while done < iterations:
            if time.process_time() - self.t0 >= self.limit:
                self.spent = True
                return
            k = min(ROUND, iterations - done)
            yield k
            done += k
            self.attempts[kind] += k

    def stats(self) -> dict:
        return {"cpu_time_s": time.process_time() - self.t0, "time_limit_s": self.limit,
                "budget_spent": self.spent, "attempts": dict(self.attempts)}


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
        budget = _Budget(options)
        for k in budget.rounds("shortcut", options.shortcut_iterations):
            path = random_shortcut(problem, path, rng, ShortcutOptions(k))
        for k in budget.rounds("partial_shortcut", options.partial_shortcut_iterations):
            path = partial_shortcut(problem, path, rng, PartialShortcutOptions(k))
        stats = budget.stats()
        cpu = stats["cpu_time_s"]
    return Solution(problem.straighten(path), None, None, before, cpu, stats)


def _manipulation_solution(problem, result, rng: np.random.Generator,
                           options: OptimizationOptions | None) -> Solution:
    from foliation.manipulation.planner import solution_segments
    from foliation.optimization.transition_shortcut import (
        partial_shortcut_along_transitions,
        shortcut_along_transitions,
    )

    edges = result.edges
    before = sum(e.path.length for e in edges)
    cpu, stats = None, {}
    if options is not None and options.enabled:
        budget = _Budget(options)
        for k in budget.rounds("shortcut", options.shortcut_iterations):
            edges = shortcut_along_transitions(problem.motions, edges, rng, ShortcutOptions(k))
        for k in budget.rounds("partial_shortcut", options.partial_shortcut_iterations):
            edges = partial_shortcut_along_transitions(problem.motions, edges, rng, PartialShortcutOptions(k))
        stats = budget.stats()
        cpu = stats["cpu_time_s"]
    segs = solution_segments(problem.motions, result, edges=edges)
    seg_paths = [s.path for s in segs]
    labels = [s.as_label() for s in segs]
    return Solution(PathVector(problem.space, seg_paths), seg_paths, labels, before, cpu, stats)
