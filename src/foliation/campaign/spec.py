"""Campaign files: problems x planner settings x validation settings x seeds.

A campaign file is strict YAML (:class:`~foliation.inputs.Section`: no coercion, unknown
keys refused with close matches, every error at once, each naming the file and the key)::

    schema: 1
    name: motion-and-grasp
    problems:
      - ur5-obstacles                        # a bundled example or a problem file
      - problem: grasp-ball-factory
        name: grasp-ball-random              # label in the database (default: the problem)
        randomize:                           # randomized queries, sampled from the seed
          initial: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
          goal: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
          attempts: 20
    planners:
      - {name: default, time_limit: 5}       # the problem's planner
      - {name: birrt-cpu, planner: birrt, time_limit: 5, clock: cpu}
    validations:
      - {method: discretized, step: 0.05}
    seeds: {start: 0, count: 3}              # or a list: [0, 1, 2]
    budget: {setup_s: 30, grace_s: 5}

Problem files resolve relative to the campaign file, as bundled names otherwise. A run's
budget: ``time_limit + setup_s`` seconds of CPU and of wall time (``wall_s`` overrides
the wall budget); past it plus ``grace_s`` the run is killed and recorded as a timeout.

A problem entry may restrict the planners and validations it runs with and set its own
time limit (OMPL's time limit per experiment)::

      - problem: ur5-obstacles
        planners: [birrt, hpp-birrt]         # labels of planner settings (default: all)
        validations: [{method: certified}]   # default: the campaign's
        time_limit: 5                        # overrides every planner's time_limit

A planner setting with an ``external`` section is a solver outside foliation, run in its
own Python environment, each run a fresh process (:mod:`foliation.campaign.external`)::

      - name: hpp
        time_limit: 10
        external:
          script: ../hpp/hpp_solve.py        # relative to the campaign file
          solves: {ur5-obstacles: [birrt, diffusing], grasp-ball: [manipulation]}
          setup: bash benchmarks/hpp/setup_hpp.sh

Planner names and the other settings that depend on the problem (the planners a problem
can take, the Manipulation RRT's probabilities, randomized joints, what an external
solver solves, its interpreter) are checked for every problem before any run starts
(:func:`foliation.campaign.checks.check_runs`).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field, field_validator

from foliation.errors import CampaignFileError
from foliation.fileio import load_yaml, read_text
from foliation.inputs import (
    Name,
    NonNegativeFinite,
    NonNegativeInt,
    PositiveFinite,
    PositiveInt,
    Probability,
    Section,
    check_document,
    either,
    fixed_length,
)

__all__ = ["CAMPAIGN_SCHEMA", "CampaignFile", "ProblemEntry", "PlannerEntry", "ValidationEntry",
           "ExternalSolver", "Randomize", "SeedRange", "Budget", "Campaign", "load_campaign",
           "parse_campaign", "CLOCKS", "COORDINATES", "HPP_VENV_VARIABLE", "DEFAULT_HPP_VENV"]

CAMPAIGN_SCHEMA = 1
"""Version of the campaign file format."""
CLOCKS = ("cpu", "wall")
COORDINATES = {"x": 0, "y": 1, "z": 2, "q": 0}
"""Randomized coordinates of a joint: ``x``, ``y``, ``z`` its first three configuration
coordinates (a free-flyer's or planar joint's translation), ``q`` the coordinate of a
one-dof joint (revolute, prismatic)."""

if TYPE_CHECKING:  # what the validators below return
    Range = list[float]
else:
    Range = fixed_length(list[float], 2, "a range [low, high]")
JointRanges = dict[Name, dict[Literal["x", "y", "z", "q"], Range]]
HPP_VENV_VARIABLE = "FOLIATION_HPP_VENV"
"""Environment variable naming the virtual environment of an external solver that names
no ``python`` (the one ``benchmarks/hpp/setup_hpp.sh`` creates)."""
DEFAULT_HPP_VENV = "~/.cache/foliation/hpp-venv"
"""The virtual environment used when neither ``python`` nor ``$FOLIATION_HPP_VENV`` is given."""


def _sorted_range(v: dict) -> dict:
    for joint, coords in v.items():
        for c, (lo, hi) in coords.items():
            if not lo <= hi:
                raise ValueError(f"{joint}.{c}: expected low <= high, got [{lo}, {hi}]")
    return v


class Randomize(Section):
    """Randomized queries: ranges of joint coordinates of the initial configuration and of
    the goal configurations, drawn uniformly from the run's seed."""

    initial: JointRanges = {}
    """Joint name -> coordinate (``x``, ``y``, ``z``, ``q``) -> ``[low, high]``."""
    goal: JointRanges = {}
    """The same for every goal configuration of the problem."""
    attempts: PositiveInt = 20
    """Queries drawn at most until one is valid; otherwise the run is ``invalid_query``."""

    _check_initial = field_validator("initial", "goal")(_sorted_range)


class ExternalSolver(Section):
    """A planner outside foliation (:mod:`foliation.campaign.external`): a Python script
    run by its own interpreter, one fresh process per run, that takes the command line of
    ``benchmarks/hpp/hpp_solve.py`` and prints its one JSON line."""

    script: Name
    """The solver script, relative to the campaign file."""
    python: Name | None = None
    """Its interpreter: a Python executable, or a virtual environment (its
    ``bin/python``); default: the virtual environment ``$FOLIATION_HPP_VENV``, else
    ``~/.cache/foliation/hpp-venv`` (both made by ``benchmarks/hpp/setup_hpp.sh``)."""
    solves: Annotated[dict[Name, Annotated[list[Name], Field(min_length=1)]], Field(min_length=1)]
    """The problems it solves (bundled example names, or problem file names without their
    suffix) -> its planners on each, the first its default (``--planner``)."""
    validations: dict[Literal["certified", "discretized"], Name] = {"certified": "dichotomy",
                                                                      "discretized": "discretized"}
    """Its validation for each of ours (``--validation``); ``discretized`` also passes the
    step (``--step``)."""
    args: list[str] = []
    """More arguments, for every run."""
    problem_args: dict[Name, list[str]] = {}
    """More arguments for the runs of one problem (a key of ``solves``)."""
    setup: str = ""
    """How to make its environment: said when the interpreter is missing."""


class PlannerEntry(Section):
    """A planner setting: a planner and its options."""

    name: Name
    """Label of the setting in the database (``plannerConfigs.name``)."""
    planner: Name | None = None
    """Planner name (``birrt``, ``diffusing``, ``prm``, ``manipulation-rrt``,
    ``states-path-finder``); default: the
    problem's. With ``external``: one of the external solver's planners on each problem
    (default: the first it lists)."""
    time_limit: PositiveFinite = 10.0
    """Seconds of planning, counted on ``clock``."""
    clock: Literal["cpu", "wall"] = "cpu"
    """What the time limit counts."""
    max_iterations: PositiveInt | None = None
    """Iterations at most (default: none)."""
    leaf_sampling: Probability | None = None
    """Manipulation RRT: probability of taking a new leaf from another component."""
    local_targets: Probability | None = None
    """Manipulation RRT: probability of state-changing targets from the near node."""
    optimize: bool = True
    """Shorten solutions as ``foliation solve`` does (the problem's optimization); an
    external solver runs its own optimizer unless ``false`` (``--no-optimize``)."""
    external: ExternalSolver | None = None
    """A solver outside foliation (``planner`` then names one of its planners)."""


class ValidationEntry(Section):
    """A path validation setting."""

    method: Literal["certified", "discretized"] = "certified"
    """Certified (continuous) or discretized validation."""
    step: PositiveFinite = 0.05
    """Discretization step of ``discretized`` (path parameter)."""

    @property
    def label(self) -> str:
        return "certified" if self.method == "certified" else f"discretized-{self.step:g}"


class ProblemEntry(Section):
    """A problem of the campaign."""

    problem: Name
    """A problem file (relative to the campaign file) or a bundled example name."""
    name: Name | None = None
    """Label of the problem in the database (default: ``problem``)."""
    randomize: Randomize | None = None
    """Randomized queries (default: the problem's own query)."""
    planners: Annotated[list[Name], Field(min_length=1)] | None = None
    """Labels of the planner settings this problem runs with (default: every one)."""
    validations: Annotated[list[ValidationEntry], Field(min_length=1)] | None = None
    """Validation settings of this problem (default: the campaign's)."""
    time_limit: PositiveFinite | None = None
    """Seconds of planning of every planner on this problem, replacing the planners'
    ``time_limit`` (OMPL's time limit of an experiment)."""

    @property
    def label(self) -> str:
        return self.name or self.problem


class SeedRange(Section):
    """Seeds ``start, start + 1, ..., start + count - 1``."""

    count: PositiveInt
    start: NonNegativeInt = 0


class Budget(Section):
    """What a run may use beyond its planner's time limit."""

    setup_s: PositiveFinite = 30.0
    """Seconds (CPU and wall) for starting, loading the problem and shortening the path,
    added to the time limit."""
    grace_s: NonNegativeFinite = 5.0
    """Seconds past the budget before the run is killed."""
    wall_s: PositiveFinite | None = None
    """Wall budget of every run, overriding ``time_limit + setup_s``."""


def _schema(v: int) -> int:
    if v != CAMPAIGN_SCHEMA:
        raise ValueError(f"unsupported campaign schema {v}; this version reads schema {CAMPAIGN_SCHEMA}")
    return v


if TYPE_CHECKING:
    ProblemItem = str | ProblemEntry
    Seeds = list[int] | SeedRange
else:
    ProblemItem = either("a problem name or a mapping with keys among problem, name, randomize",
                         string=Name, mapping=ProblemEntry)
    Seeds = either("a list of seeds or a mapping with keys count, start",
                   list=Annotated[list[NonNegativeInt], Field(min_length=1)], mapping=SeedRange)


class CampaignFile(Section):
    """A campaign file (module docstring)."""

    schema_: Annotated[int, Field(alias="schema")]
    """Campaign file format version (1)."""
    name: Name
    """Campaign name (the experiments are named ``name/problem/validation``)."""
    problems: Annotated[list[ProblemItem], Field(min_length=1)]
    """Problems: bundled names, files, or :class:`ProblemEntry` mappings."""
    planners: Annotated[list[PlannerEntry], Field(min_length=1)]
    """Planner settings."""
    validations: Annotated[list[ValidationEntry], Field(min_length=1)] = [ValidationEntry()]
    """Validation settings (default: certified)."""
    seeds: Seeds
    """Seeds of the runs: every problem x planner x validation runs once per seed."""
    budget: Budget = Budget()
    """Per-run budget."""
    store_paths: bool = False
    """Write each solution's path file (gzip) beside the database."""
    check_paths: bool = False
    """Re-check each solution's path file against its problem (and drawn query) as
    ``foliation check`` does: certified collision-free, constraints satisfied."""
    description: str = ""

    _check_schema = field_validator("schema_")(lambda v: _schema(v))


# -- the campaign --------------------------------------------------------------------------
class Campaign:
    """A checked campaign: its file's sections, problem references resolved.

    Attributes:
        file: the sections.
        source: the campaign file (``None``: built in Python).
        problems: one :class:`ProblemEntry` per problem, ``problem`` an absolute file path
            or a bundled name.
        planners: the planner settings, an external solver's ``script`` an absolute path.
        seeds: the seeds, in order.
    """

    def __init__(self, file: CampaignFile, source: Path | None = None):
        self.file = file
        self.source = source
        base = source.parent if source is not None else Path.cwd()
        entries = [ProblemEntry(problem=p) if isinstance(p, str) else p for p in file.problems]
        self.problems = [_resolved(e, base, source, i) for i, e in enumerate(entries)]
        self.planners = [_resolved_script(pl, base, source, i) for i, pl in enumerate(file.planners)]
        seeds = file.seeds
        self.seeds = (list(seeds) if isinstance(seeds, list)
                      else list(range(seeds.start, seeds.start + seeds.count)))
        _check_unique(source, "problems", [p.label for p in self.problems])
        _check_unique(source, "planners", [p.name for p in file.planners])
        _check_unique(source, "validations", [v.label for v in file.validations])
        _check_unique(source, "seeds", [str(s) for s in self.seeds])
        labels = [pl.name for pl in file.planners]
        for i, p in enumerate(self.problems):
            if p.validations is not None:
                _check_unique(source, ("problems", i, "validations"), [v.label for v in p.validations])
            if p.planners is not None:
                _check_unique(source, ("problems", i, "planners"), p.planners)
                for j, name in enumerate(p.planners):
                    if name not in labels:
                        raise CampaignFileError(_unknown("planner setting", name, labels),
                                                file=_file(source), key_path=("problems", i, "planners", j))

    @property
    def name(self) -> str:
        return self.file.name

    def planners_of(self, problem: ProblemEntry) -> list[PlannerEntry]:
        """The planner settings ``problem`` runs with, in the file's order."""
        if problem.planners is None:
            return list(self.planners)
        return [pl for pl in self.planners if pl.name in problem.planners]

    def validations_of(self, problem: ProblemEntry) -> list[ValidationEntry]:
        """The validation settings of ``problem``: its own, or the campaign's."""
        return list(problem.validations if problem.validations is not None else self.file.validations)

    @property
    def run_count(self) -> int:
        return sum(len(self.planners_of(p)) * len(self.validations_of(p)) for p in self.problems) \
            * len(self.seeds)

    def digest(self) -> str:
        """A hash of what decides the runs (to refuse resuming another campaign)."""
        doc = self.file.model_dump(mode="json", by_alias=True,
                                   exclude={"description", "problems", "seeds", "store_paths"})
        new_keys = ("planners", "validations", "time_limit")
        doc["problems"] = [_without_unset(p.model_dump(mode="json"), new_keys) for p in self.problems]
        doc["planners"] = [_without_unset(pl, ("external",)) for pl in doc["planners"]]
        doc["seeds"] = self.seeds
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def _without_unset(doc: dict, keys: tuple[str, ...]) -> dict:
    """``doc`` without the ``keys`` that are ``None`` (so that the digest of a campaign
    that does not use them is the one it had before they existed)."""
    return {k: v for k, v in doc.items() if not (k in keys and v is None)}


def _file(source: Path | None) -> str | None:
    return str(source) if source is not None else None


def _unknown(kind: str, name: str, valid: list[str]) -> str:
    from foliation.errors import close_matches

    hint = close_matches(name, valid)
    msg = f"no {kind} {name!r}"
    return msg + (f"; did you mean {hint[0]!r}?" if hint else f"; expected one of {', '.join(valid)}")


def _resolved_script(pl: PlannerEntry, base: Path, source: Path | None, i: int) -> PlannerEntry:
    """The planner setting with its external solver's ``script`` an absolute path."""
    ext = pl.external
    if ext is None:
        return pl
    p = Path(ext.script).expanduser()
    candidate = p if p.is_absolute() else base / p
    if not candidate.is_file():
        raise CampaignFileError(f"{ext.script}: no such solver script (relative to the campaign file: "
                                f"{candidate})", file=_file(source),
                                key_path=("planners", i, "external", "script"))
    return pl.model_copy(update={"external": ext.model_copy(update={"script": str(candidate.resolve())})})


def _resolved(entry: ProblemEntry, base: Path, source: Path | None, i: int) -> ProblemEntry:
    """The entry with ``problem`` an absolute file path or a bundled example name."""
    from foliation.problems.problem import bundled_examples

    p = Path(entry.problem)
    candidate = p if p.is_absolute() else base / p
    if candidate.is_file():
        return entry.model_copy(update={"problem": str(candidate.resolve()),
                                        "name": entry.name or p.stem})
    examples = bundled_examples()
    if entry.problem in examples:
        return entry
    from foliation.errors import close_matches

    hint = close_matches(entry.problem, examples)
    msg = f"{entry.problem}: no such problem file (relative to the campaign file) or bundled example"
    msg += f"; did you mean {hint[0]!r}?" if hint else f"; bundled examples: {', '.join(examples)}"
    raise CampaignFileError(msg, file=str(source) if source else None, key_path=("problems", i))


def _check_unique(source: Path | None, key: str | tuple, labels: list[str]) -> None:
    seen: set[str] = set()
    where = key if isinstance(key, tuple) else (key,)
    for i, label in enumerate(labels):
        if label in seen:
            raise CampaignFileError(f"{label!r} appears twice; give each a distinct name",
                                    file=str(source) if source else None, key_path=(*where, i))
        seen.add(label)


def parse_campaign(doc: Any, source: Path | None = None) -> Campaign:
    """A campaign from a parsed YAML document.

    Raises:
        CampaignFileError: every error of the document, each naming the file and the key.
    """
    source = Path(source) if source is not None else None
    return Campaign(check_document(CampaignFile, doc, source, CampaignFileError), source)


def load_campaign(path: str | Path) -> Campaign:
    """Read a campaign file (module docstring).

    Raises:
        CampaignFileError: missing file, invalid YAML, unknown key, wrong type, unknown
            problem; each error naming the file and the key.
    """
    p = Path(path)
    text = read_text(p, "campaign file", CampaignFileError)
    doc = load_yaml(text, p, CampaignFileError)
    return parse_campaign(doc, p.resolve())
