"""Planner options, progress events and results."""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass

from foliation.paths.path import PathVector
from foliation.planners.roadmap import Edge, Roadmap

__all__ = ["Status", "PlannerOptions", "Progress", "PlanningStats", "PlanningResult", "Budget"]


class Status(enum.Enum):
    """How a planner run ended."""

    SOLVED = "solved"
    TIME_LIMIT = "time_limit"
    ITERATION_LIMIT = "iteration_limit"


CLOCKS = ("cpu", "wall")


@dataclass(frozen=True)
class PlannerOptions:
    """Options shared by the planners.

    Attributes:
        time_limit: seconds before giving up (``inf``: no limit).
        clock: ``cpu`` (process CPU time, robust on a shared machine) or ``wall``.
        max_iterations: iterations before giving up (``None``: no limit).
        max_extension: longest extension towards a random sample, in path parameter
            (weighted distance); ``inf`` keeps the whole valid prefix.
        connect_neighbours: nodes of each other component tried when connecting a new
            node (diffusing planner and PRM).
        progress_every: iterations between two progress callbacks.
    """

    time_limit: float = 10.0
    clock: str = "cpu"
    max_iterations: int | None = None
    max_extension: float = math.inf
    connect_neighbours: int = 1
    progress_every: int = 50

    def __post_init__(self):
        if not self.time_limit > 0:
            raise ValueError(f"time_limit must be positive, got {self.time_limit}")
        if self.clock not in CLOCKS:
            raise ValueError(f"clock must be one of {', '.join(CLOCKS)}, got {self.clock!r}")
        if self.max_iterations is not None and self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if not self.max_extension > 0:
            raise ValueError(f"max_extension must be positive, got {self.max_extension}")
        if self.connect_neighbours < 1:
            raise ValueError(f"connect_neighbours must be >= 1, got {self.connect_neighbours}")
        if self.progress_every < 1:
            raise ValueError(f"progress_every must be >= 1, got {self.progress_every}")


@dataclass(frozen=True)
class Progress:
    """A progress event passed to the callback."""

    iterations: int
    nodes: int
    components: int
    elapsed_s: float


@dataclass(frozen=True)
class PlanningStats:
    """Statistics of a planner run."""

    wall_time_s: float
    cpu_time_s: float
    iterations: int
    nodes: int
    collision_checks: int
    components: int
    goals_sampled: int = 0
    """Goal configurations drawn from goal sets."""


@dataclass(frozen=True)
class PlanningResult:
    """Outcome of a planner run.

    Attributes:
        status: how the run ended.
        path: the solution from the initial configuration to a goal (``None`` unless solved).
        edges: the roadmap edges the solution travels (oriented), for labels.
        roadmap: the roadmap built.
        stats: times and counts.
        goal_index: index of the goal reached: a goal configuration below
            ``len(problem.q_goals)``, else a configuration drawn from a goal set.
    """

    status: Status
    path: PathVector | None
    edges: list[Edge] | None
    roadmap: Roadmap
    stats: PlanningStats
    goal_index: int | None = None

    @property
    def solved(self) -> bool:
        return self.status is Status.SOLVED

    @property
    def details(self) -> dict:
        """Statistics beyond :attr:`stats`, by name, for reports and path files (none
        here; a manipulation result adds its per-transition statistics)."""
        return {}


class Budget:
    """Time and iteration budget of a run."""

    def __init__(self, options: PlannerOptions):
        self.options = options
        self.wall0 = time.perf_counter()
        self.cpu0 = time.process_time()
        self.iterations = 0

    def elapsed(self) -> float:
        if self.options.clock == "cpu":
            return time.process_time() - self.cpu0
        return time.perf_counter() - self.wall0

    def exhausted(self) -> Status | None:
        o = self.options
        if o.max_iterations is not None and self.iterations >= o.max_iterations:
            return Status.ITERATION_LIMIT
        if self.elapsed() >= o.time_limit:
            return Status.TIME_LIMIT
        return None

    def times(self) -> tuple[float, float]:
        return time.perf_counter() - self.wall0, time.process_time() - self.cpu0
