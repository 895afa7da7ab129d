"""The schema of path files (:mod:`foliation.problems.pathfile`): the strict sections a
path file is checked against when it is read (:func:`~foliation.problems.pathfile.read_path_file`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

from pydantic import AfterValidator, ConfigDict, Field, model_validator
from pydantic_core import PydanticCustomError

from foliation.inputs import (
    Finite,
    LayoutEntry,
    NonNegativeInt,
    PositiveFinite,
    Section,
    fail,
    fixed_length,
)
from foliation.problems.pathfile import MAX_SAMPLES, PATH_SCHEMA

__all__ = ["PathFile", "SegmentEntry", "Samples", "RoadmapEntry", "TransitionStatsEntry", "StatsEntry"]


if TYPE_CHECKING:
    Pair = list[int]
else:
    Pair = fixed_length(list[NonNegativeInt], 2, "[first, last] indices")


class SegmentEntry(Section):
    """A segment of the path: its parameter range; for a manipulation path its
    transition, containing state and waypoint range."""

    t0: Finite
    t1: Finite
    transition: str | None = None
    state: str | None = None
    reversed: bool | None = None
    partial: bool | None = None
    """A prefix of an extension that stopped before the transition's target state
    (written only when true, and only when the graph names no transition it traversed)."""
    waypoints: Pair | None = None
    """``[first, last]`` waypoint indices."""


Configurations = Annotated[list[list[Finite]], Field(max_length=MAX_SAMPLES)]


class Samples(Section):
    """Points of the path, every ``step`` in path parameter (claims, checked)."""

    step: PositiveFinite | None = None
    t: Annotated[list[Finite], Field(max_length=MAX_SAMPLES)] = []
    q: Configurations = []
    states: Annotated[list[str | None], Field(max_length=MAX_SAMPLES)] | None = None


class RoadmapEntry(Section):
    """The planner's roadmap (written with ``--roadmap``)."""

    nodes: Configurations
    edges: Annotated[list[Pair], Field(max_length=MAX_SAMPLES)]


class TransitionStatsEntry(Section):
    """What the planner did with one transition (``stats.transitions``)."""

    model_config = ConfigDict(extra="ignore")

    chosen: NonNegativeInt = 0
    success: NonNegativeInt = 0
    leaf_sampled: NonNegativeInt = 0
    failures: dict[str, NonNegativeInt] = {}
    colliding_pairs: dict[str, NonNegativeInt] = {}
    """Pair (``first / second``) -> collision failures it caused."""


class StatsEntry(Section):
    """The run's statistics; keys it does not name are kept unchecked."""

    model_config = ConfigDict(extra="allow")

    transitions: dict[str, TransitionStatsEntry] | None = None


def _path_schema(v: int) -> int:
    if v != PATH_SCHEMA:
        raise PydanticCustomError("schema", "unsupported path file schema {value}; this version of "
                                  "foliation reads schema {version}", {"value": v, "version": PATH_SCHEMA})
    return v


class PathFile(Section):
    """A path file (``schema: 1``; module docstring). Keys it does not name are ignored
    (other tools may add theirs)."""

    model_config = ConfigDict(extra="ignore")

    schema_: Annotated[int, AfterValidator(_path_schema)] = Field(alias="schema")
    problem: str | None = None
    problem_file: str | None = None
    solved: bool
    seed: int | None = None
    layout: list[LayoutEntry]
    q_init: list[Finite]
    q_goals: Annotated[list[list[Finite]], Field(max_length=MAX_SAMPLES)]
    waypoints: Configurations
    segments: Annotated[list[SegmentEntry], Field(max_length=MAX_SAMPLES)]
    length: Finite | None = None
    samples: Samples
    stats: StatsEntry = StatsEntry()
    roadmap: RoadmapEntry | None = None

    @model_validator(mode="after")
    def _solved_has_samples(self) -> PathFile:
        if self.solved and self.samples.step is None:
            raise fail("samples", "a solved path's samples need their step", ("samples", "step"))
        if self.solved and (not self.samples.t or len(self.samples.q) != len(self.samples.t)):
            raise fail("samples", "a solved path's samples need t and one configuration q per t "
                       "(got {nt} t and {nq} q)", ("samples",), nt=len(self.samples.t),
                       nq=len(self.samples.q))
        return self
