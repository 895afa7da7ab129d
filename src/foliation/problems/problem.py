"""Problem files: a strict, versioned YAML description of a planning problem.

A problem file (``schema: 1``) names the models, bounds, initial and goal
configurations, the planner and the validation settings::

    schema: 1
    name: ur5-obstacles
    models:
      - name: ur5
        urdf: package://example-robot-data/robots/ur_description/urdf/ur5_joint_limited_robot.urdf
        srdf: package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf
      - {name: wall, urdf: scenes/wall.urdf, kind: environment}
    initial: [0.2, -1.57, -1.8, 0, 0.8, 0]
    goals: [[1.57, -1.57, -1.8, 0, 0.8, 0]]
    planner: {name: birrt, time_limit: 10}
    validation: {method: certified}

Relative file paths are relative to the problem file. Configurations are vectors in the
layout order, or mappings from joint name to value (a list for joints with several
coordinates; unnamed joints take their neutral value). Quaternions are x, y, z, w.
Unknown keys are errors. :func:`load_problem` and :func:`dump_problem` round-trip.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from foliation.collision.checker import CollisionChecker
from foliation.configuration.space import ConfigurationSpace, reach_weights
from foliation.errors import FoliationError, ModelError, ProblemFileError
from foliation.fileio import read_text
from foliation.model.composite import MODEL_KINDS, ROOT_JOINTS, CompositeRobot, ModelSpec
from foliation.model.reach import geometry_reach
from foliation.planners.problem import PlanningProblem
from foliation.planners.result import PlannerOptions
from foliation.planners.rrt import PLANNERS
from foliation.problems.schema import Where, check_keys, expect
from foliation.validation.validators import CertifiedValidator, DiscretizedValidator

__all__ = [
    "SCHEMA_VERSION", "ValidationSettings", "PlannerSettings", "ProblemSpec", "load_problem",
    "dump_problem", "bundled_examples", "resolve_problem",
]

SCHEMA_VERSION = 1

_TOP_KEYS = ("schema", "name", "description", "models", "bounds", "weights", "initial", "goals",
             "planner", "validation", "optimization", "package_dirs", "constraints",
             "path_constraints", "graph", "project_initial", "project_goals", "goal_state",
             "solver", "factory")
_SOLVER_KEYS = ("error_threshold", "max_iterations", "line_search")
_MODEL_KEYS = ("name", "urdf", "srdf", "root_joint", "placement", "kind")
_PLANNER_KEYS = ("name", "time_limit", "clock", "max_iterations", "max_extension",
                 "connect_neighbours", "leaf_sampling", "local_targets")
_VALIDATION_KEYS = ("method", "step", "min_clearance")
_OPTIMIZATION_KEYS = ("shortcut_iterations", "partial_shortcut_iterations")
VALIDATION_METHODS = ("certified", "discretized")


@dataclass(frozen=True)
class ValidationSettings:
    """Path validation of a problem.

    Attributes:
        method: ``certified`` (continuous, proven collision free on straight paths) or
            ``discretized`` (configurations every ``step``).
        step: discretization step (path parameter) for ``discretized``.
        min_clearance: distance (m) under which certified validation refuses a path.
    """

    method: str = "certified"
    step: float = 0.05
    min_clearance: float = 1e-4

    def __post_init__(self):
        if self.method not in VALIDATION_METHODS:
            raise ValueError(f"validation method must be one of {', '.join(VALIDATION_METHODS)}, "
                             f"got {self.method!r}")
        if not self.step > 0:
            raise ValueError(f"validation step must be positive, got {self.step}")
        if not self.min_clearance > 0:
            raise ValueError(f"min_clearance must be positive, got {self.min_clearance}")


@dataclass(frozen=True)
class PlannerSettings:
    """Planner of a problem: its name and :class:`PlannerOptions`; for the Manipulation
    RRT, its ``leaf_sampling`` and ``local_targets`` probabilities (see
    :class:`~foliation.manipulation.ManipulationRRT`)."""

    name: str | None = None
    """Planner name; ``None``: the problem's default (bi-RRT, or the Manipulation RRT for
    a problem with a graph or a factory)."""
    options: PlannerOptions = field(default_factory=PlannerOptions)
    """Budget and extension options."""
    leaf_sampling: float | None = None
    """Manipulation RRT: probability of taking a chain's new leaf from another component
    (``None``: the planner's default, 0.9)."""
    local_targets: float | None = None
    """Manipulation RRT: probability of generating state-changing targets from the near
    node (``None``: the planner's default, 0.5)."""

    @property
    def settings(self) -> dict:
        """The planner-specific settings the file gives, as keyword arguments of the
        planner (:meth:`~foliation.planners.problem.Problem.make_planner`)."""
        return {k: v for k, v in (("leaf_sampling", self.leaf_sampling),
                                  ("local_targets", self.local_targets)) if v is not None}

    @property
    def manipulation_kwargs(self) -> dict:
        """Keyword arguments of :class:`~foliation.manipulation.ManipulationRRT`, the
        defaults filled in."""
        return {"leaf_sampling": 0.9 if self.leaf_sampling is None else self.leaf_sampling,
                "local_targets": 0.5 if self.local_targets is None else self.local_targets}


@dataclass(frozen=True)
class ProblemSpec:
    """A problem as written in a problem file.

    Attributes:
        name: problem name.
        models: the models, in configuration order.
        bounds: joint name -> interleaved ``[min, max, ...]`` bounds.
        weights: joint name -> distance weights of its tangent coordinates (override).
        initial: initial configuration (vector or joint name -> value mapping).
        goals: goal configurations.
        planner: planner settings.
        validation: validation settings.
        shortcut_iterations: random shortcut attempts after solving (0: none).
        partial_shortcut_iterations: partial shortcut attempts (one joint moved straight)
            after the random shortcut (0: none).
        description: free text.
        source: the file it was read from (``None`` if built in Python).
        package_dirs: extra folders for ``package://`` URIs (relative to the file).
    """

    name: str
    models: tuple[ModelSpec, ...]
    initial: Any
    goals: tuple[Any, ...]
    bounds: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    weights: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    validation: ValidationSettings = field(default_factory=ValidationSettings)
    shortcut_iterations: int = 50
    partial_shortcut_iterations: int = 30
    description: str = ""
    source: Path | None = None
    package_dirs: tuple[str, ...] = ()
    constraints: Mapping[str, dict] = field(default_factory=dict)
    path_constraints: tuple[str, ...] = ()
    graph: dict | None = None
    project_initial: str | None = None
    project_goals: str | None = None
    goal_state: str | None = None
    solver: Mapping[str, Any] = field(default_factory=dict)
    factory: dict | None = None  # `factory` section (see problems/factory_spec.py)

    @property
    def is_manipulation(self) -> bool:
        """Whether the problem has a constraint graph (solved by the Manipulation RRT)."""
        return self.graph is not None or self.factory is not None

    @property
    def base(self) -> Path:
        """Folder against which relative paths resolve."""
        return self.source.parent if self.source is not None else Path.cwd()

    # -- building -----------------------------------------------------------------------
    def build_robot(self) -> CompositeRobot:
        """Load the models (errors name the problem file and the model)."""
        dirs = [str(self.base / d) for d in self.package_dirs]
        try:
            return CompositeRobot.build(self.models, package_dirs=dirs)
        except FoliationError as exc:
            where = Where(self.source) / "models"
            for i, m in enumerate(self.models):
                if f"'{m.name}'" in str(exc):
                    where = where / i
                    break
            raise where.error(str(exc)) from None

    def build_space(self):
        """Load the models; return ``(robot, space)`` with bounds and weights set."""
        where = Where(self.source)
        robot = self.build_robot()
        space = ConfigurationSpace(robot.model)
        space.set_weights(reach_weights(space, geometry_reach(robot.model, robot.collision_model)))
        for joint, b in self.bounds.items():
            try:
                space.set_bounds(joint, b)
            except FoliationError as exc:
                raise (where / "bounds" / joint).error(str(exc)) from None
        if self.weights:
            w = space.weights
            for joint, ws in self.weights.items():
                try:
                    ji = space.joint(joint)
                except FoliationError as exc:
                    raise (where / "weights" / joint).error(str(exc)) from None
                ws = np.asarray(ws, dtype=float).reshape(-1)
                if ws.shape != (ji.nv,) or np.any(ws <= 0):
                    raise (where / "weights" / joint).error(
                        f"expected {ji.nv} positive weights, got {list(ws)}")
                w[ji.v_slice] = ws
            space.set_weights(w)
        return robot, space

    def solver_options(self):
        from foliation.solver import LineSearch, SolverOptions

        kw = dict(self.solver)
        if "line_search" in kw:
            kw["line_search"] = LineSearch(kw["line_search"])
        try:
            return SolverOptions(**kw)
        except (ValueError, TypeError) as exc:
            raise (Where(self.source) / "solver").error(str(exc)) from None

    def build(self, validation: ValidationSettings | None = None):
        """Load the models and make the problem: a :class:`PlanningProblem`, or a
        :class:`~foliation.manipulation.ManipulationProblem` when the file has a graph.

        Raises:
            FoliationError: a model file is missing, a joint name or a configuration is
                wrong; messages name the file and the key.
        """
        from foliation.problems.constraints_spec import build_constraints, build_graph

        where = Where(self.source)
        robot, space = self.build_space()
        v = validation or self.validation
        constraints = build_constraints(space, self.constraints, where / "constraints")
        q_init = configuration_from(space, self.initial, where / "initial")
        q_goals = [configuration_from(space, g, where / "goals" / i) for i, g in enumerate(self.goals)]
        if self.graph is not None or self.factory is not None:
            from foliation.manipulation.motions import GraphMotions
            from foliation.manipulation.planner import ManipulationProblem

            if self.factory is not None:  # generated graph (problems/factory_spec.py)
                from foliation.problems.factory_spec import build_factory_graph

                graph, _ = build_factory_graph(
                    robot, space, constraints, self.factory, where / "factory", v,
                    self.solver_options(), [str(self.base / d) for d in self.package_dirs])
            else:
                graph = build_graph(robot, space, constraints, self.graph, where / "graph", v,
                                    self.solver_options())
            try:
                motions = GraphMotions(graph)
            except FoliationError as exc:
                raise where.error(str(exc)) from None
            q_init = _project(motions, q_init, self.project_initial, where / "project_initial")
            q_goals = [_project(motions, g, self.project_goals, where / "project_goals") for g in q_goals]
            try:
                return ManipulationProblem(graph, q_init, q_goals, self.goal_state, name=self.name,
                                           motions=motions)
            except FoliationError as exc:
                raise where.error(str(exc)) from None
        checker = CollisionChecker(robot)
        if v.method == "certified":
            validator = CertifiedValidator(robot, space, checker, min_clearance=v.min_clearance)
        else:
            validator = DiscretizedValidator(space, checker, v.step)
        if self.path_constraints:
            from foliation.planners.constrained import constrained_problem

            cs = []
            for i, n in enumerate(self.path_constraints):
                if n not in constraints:
                    from foliation.errors import UnknownNameError
                    raise (where / "path_constraints" / i).error(
                        str(UnknownNameError("constraint", n, constraints)))
                cs.append(constraints[n])
            try:
                return constrained_problem(robot, space, checker, validator, q_init, q_goals, cs,
                                           self.solver_options(), name=self.name)
            except FoliationError as exc:
                raise where.error(str(exc)) from None
        try:
            return PlanningProblem(robot, space, checker, validator, q_init, q_goals, name=self.name)
        except FoliationError as exc:
            raise where.error(str(exc)) from None


def _project(motions, q, state, where: Where):
    if state is None:
        return q
    try:
        res = motions.project_onto_state(q, state)
    except FoliationError as exc:
        raise where.error(str(exc)) from None
    if not res.success:
        raise where.error(f"could not project the configuration onto state {state!r} "
                          f"({res.status.value}, residual {res.residual:.3g})")
    return res.q


def configuration_from(space: ConfigurationSpace, value: Any, where: Where) -> np.ndarray:
    """A configuration from a vector or a joint-name mapping, checked."""
    if isinstance(value, Mapping):
        q = space.neutral()
        for joint, v in value.items():
            try:
                ji = space.joint(str(joint))
            except FoliationError as exc:
                raise (where / str(joint)).error(str(exc)) from None
            arr = np.atleast_1d(np.asarray(v, dtype=float))
            if arr.shape != (ji.nq,):
                raise (where / str(joint)).error(
                    f"joint {joint} ({ji.type}) takes {ji.nq} number(s), got {list(arr)}")
            q[ji.q_slice] = arr
        value = q
    try:
        return space.check(value, "configuration")
    except FoliationError as exc:
        raise where.error(str(exc)) from None


# -- reading ------------------------------------------------------------------------------
def _number(v, where: Where, what="a number") -> float:
    if isinstance(v, str) and v.strip().lower() in (".inf", "inf", "infinity"):
        return math.inf
    expect(v, (int, float), where, what)
    return float(v)


def _parse_model(d, where: Where, base: Path) -> ModelSpec:
    check_keys(d, where, _MODEL_KEYS, required=("name", "urdf"))
    name = expect(d["name"], str, where / "name", "a model name")
    urdf = expect(d["urdf"], str, where / "urdf", "a URDF path or package:// URI")
    srdf = d.get("srdf")
    if srdf is not None:
        expect(srdf, str, where / "srdf", "an SRDF path or package:// URI")
    root = d.get("root_joint", "anchor")
    if root not in ROOT_JOINTS:
        raise (where / "root_joint").error(f"expected one of {', '.join(ROOT_JOINTS)}, got {root!r}")
    kind = d.get("kind", "robot")
    if kind not in MODEL_KINDS:
        raise (where / "kind").error(f"expected one of {', '.join(MODEL_KINDS)}, got {kind!r}")
    placement = d.get("placement", [0, 0, 0, 0, 0, 0, 1])
    if not isinstance(placement, list) or len(placement) != 7:
        raise (where / "placement").error(f"expected [x, y, z, qx, qy, qz, qw], got {placement!r}")
    try:
        return ModelSpec(name=name, urdf=urdf, srdf=srdf, root_joint=root,
                         placement=tuple(_number(x, where / "placement") for x in placement),
                         kind=kind, base=base)
    except ModelError as exc:
        raise where.error(str(exc)) from None


def _parse_configuration(v, where: Where):
    if isinstance(v, Mapping):
        out = {}
        for k, x in v.items():
            if isinstance(x, list):
                out[str(k)] = [_number(y, where / str(k)) for y in x]
            else:
                out[str(k)] = _number(x, where / str(k))
        return out
    if isinstance(v, list):
        return [_number(x, where / i) for i, x in enumerate(v)]
    raise where.error(f"expected a list of numbers or a mapping joint -> value, got {v!r}")


def _parse_joint_lists(d, where: Where) -> dict[str, tuple[float, ...]]:
    if not isinstance(d, Mapping):
        raise where.error("expected a mapping from joint name to a list of numbers")
    out = {}
    for k, v in d.items():
        if not isinstance(v, list):
            raise (where / str(k)).error(f"expected a list of numbers, got {v!r}")
        out[str(k)] = tuple(_number(x, where / str(k)) for x in v)
    return out


def parse_problem(doc: Any, source: Path | None = None) -> ProblemSpec:
    """Build a :class:`ProblemSpec` from a parsed YAML document."""
    where = Where(source)
    check_keys(doc, where, _TOP_KEYS, required=("schema", "models", "initial", "goals"))
    schema = doc["schema"]
    if schema != SCHEMA_VERSION:
        raise (where / "schema").error(f"unsupported schema version {schema!r}; "
                                       f"this version of foliation reads schema {SCHEMA_VERSION}")
    base = source.parent if source is not None else Path.cwd()
    models_doc = doc["models"]
    if not isinstance(models_doc, list) or not models_doc:
        raise (where / "models").error("expected a non-empty list of models")
    models = tuple(_parse_model(m, where / "models" / i, base) for i, m in enumerate(models_doc))
    initial, goals = _parse_queries(doc, where)
    planner = _parse_planner(doc.get("planner", {}) or {}, where / "planner")
    validation = _parse_validation(doc.get("validation", {}) or {}, where / "validation")
    shortcut, partial = _parse_optimization(doc.get("optimization", {}) or {}, where / "optimization")
    name = doc.get("name") or (source.stem if source is not None else "problem")
    pdirs = doc.get("package_dirs", []) or []
    if not isinstance(pdirs, list) or not all(isinstance(x, str) for x in pdirs):
        raise (where / "package_dirs").error("expected a list of folder paths")
    constraints, pc, graph, factory = _parse_constraint_sections(doc, where)
    if planner.settings and graph is None and factory is None:
        key = next(iter(planner.settings))
        raise (where / "planner" / key).error("is a setting of the Manipulation RRT: the problem "
                                              "needs a graph or a factory section")
    solver = doc.get("solver", {}) or {}
    check_keys(solver, where / "solver", _SOLVER_KEYS)
    return ProblemSpec(
        constraints=constraints, path_constraints=tuple(pc), graph=graph,
        project_initial=doc.get("project_initial"), project_goals=doc.get("project_goals"),
        goal_state=doc.get("goal_state"), solver=dict(solver), factory=factory,
        name=str(name), models=models, initial=initial, goals=goals,
        bounds=_parse_joint_lists(doc.get("bounds", {}) or {}, where / "bounds"),
        weights=_parse_joint_lists(doc.get("weights", {}) or {}, where / "weights"),
        planner=planner, validation=validation, shortcut_iterations=shortcut,
        partial_shortcut_iterations=partial,
        description=str(doc.get("description", "") or ""), source=source,
        package_dirs=tuple(pdirs))


def _parse_queries(doc, where: Where):
    """``(initial, goals)`` as written (vectors or joint-name mappings)."""
    goals_doc = doc["goals"]
    if goals_doc == [] and doc.get("goal_state"):
        pass
    elif not isinstance(goals_doc, list) or not goals_doc:
        raise (where / "goals").error("expected a non-empty list of goal configurations")
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in goals_doc):
        raise (where / "goals").error("expected a list of configurations (a list of lists); "
                                      "wrap a single goal in brackets")
    goals = tuple(_parse_configuration(g, where / "goals" / i) for i, g in enumerate(goals_doc))
    return _parse_configuration(doc["initial"], where / "initial"), goals


def _parse_planner(pd, w: Where) -> PlannerSettings:
    check_keys(pd, w, _PLANNER_KEYS)
    pname = pd.get("name")
    if pname is not None and pname not in PLANNERS and pname != "manipulation-rrt":
        raise (w / "name").error(f"unknown planner {pname!r}; expected one of "
                                 f"{', '.join([*PLANNERS, 'manipulation-rrt'])}")
    kw = {}
    for key in ("time_limit", "max_extension"):
        if key in pd:
            kw[key] = _number(pd[key], w / key)
    if "clock" in pd:
        kw["clock"] = expect(pd["clock"], str, w / "clock", "cpu or wall")
    if pd.get("max_iterations") is not None:
        kw["max_iterations"] = int(expect(pd["max_iterations"], int, w / "max_iterations", "an integer"))
    if "connect_neighbours" in pd:
        kw["connect_neighbours"] = int(expect(pd["connect_neighbours"], int, w / "connect_neighbours",
                                              "an integer"))
    probabilities = {}
    for key in ("leaf_sampling", "local_targets"):
        if key in pd:
            x = _number(pd[key], w / key, "a probability in [0, 1]")
            if not 0.0 <= x <= 1.0:
                raise (w / key).error(f"expected a probability in [0, 1], got {x:g}")
            probabilities[key] = x
    try:
        return PlannerSettings(pname, PlannerOptions(**kw), **probabilities)
    except ValueError as exc:
        raise w.error(str(exc)) from None


def _parse_validation(vd, w: Where) -> ValidationSettings:
    check_keys(vd, w, _VALIDATION_KEYS)
    vkw = {}
    if "method" in vd:
        vkw["method"] = expect(vd["method"], str, w / "method", "certified or discretized")
    for key in ("step", "min_clearance"):
        if key in vd:
            vkw[key] = _number(vd[key], w / key)
    try:
        return ValidationSettings(**vkw)
    except ValueError as exc:
        raise w.error(str(exc)) from None


def _parse_optimization(od, w: Where) -> tuple[int, int]:
    check_keys(od, w, _OPTIMIZATION_KEYS)
    shortcut = int(expect(od.get("shortcut_iterations", 50), int, w / "shortcut_iterations", "an integer"))
    partial = int(expect(od.get("partial_shortcut_iterations", 30), int,
                         w / "partial_shortcut_iterations", "an integer"))
    for key, n in (("shortcut_iterations", shortcut), ("partial_shortcut_iterations", partial)):
        if n < 0:
            raise (w / key).error(f"expected an integer >= 0, got {n}")
    return shortcut, partial


def _parse_constraint_sections(doc, where: Where):
    """``(constraints, path_constraints, graph, factory)`` and the keys that need states."""
    from foliation.problems.constraints_spec import parse_constraints_doc, parse_graph_doc

    constraints = parse_constraints_doc(doc.get("constraints", {}) or {}, where / "constraints")
    pc = doc.get("path_constraints", []) or []
    if not isinstance(pc, list) or not all(isinstance(x, str) for x in pc):
        raise (where / "path_constraints").error("expected a list of constraint names")
    graph = parse_graph_doc(doc["graph"], where / "graph") if doc.get("graph") is not None else None
    factory = None
    if "factory" in doc:  # a generated graph instead of `graph`
        from foliation.problems.factory_spec import parse_factory_doc

        if graph is not None:
            raise (where / "factory").error("a problem has either `graph` or `factory`, not both")
        factory = parse_factory_doc(doc["factory"], where / "factory")
    if (graph is not None or factory is not None) and pc:
        raise (where / "path_constraints").error("a problem with a graph puts its constraints in "
                                                 "the graph (graph.constraints)")
    for key in ("project_initial", "project_goals", "goal_state"):
        if doc.get(key) is not None:
            if graph is None and factory is None:
                raise (where / key).error("only a problem with a `graph` or a `factory` has states")
            expect(doc[key], str, where / key, "a state name")
    return constraints, pc, graph, factory


def load_problem(path: str | Path) -> ProblemSpec:
    """Read a problem file.

    Raises:
        ProblemFileError: missing file, invalid YAML, unknown key, wrong type; the
            message names the file and the key.
    """
    p = Path(path)
    text = read_text(p, "problem file", ProblemFileError)
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ProblemFileError(f"{p}: invalid YAML: {exc}") from None
    return parse_problem(doc, p.resolve())


# -- writing ------------------------------------------------------------------------------
def _rel(location: str | Path, old_base: Path, new_base: Path) -> str:
    loc = str(location)
    if "://" in loc or os.path.isabs(loc):
        return loc
    return os.path.relpath(os.path.normpath(old_base / loc), new_base)


def _num_out(x: float):
    return ".inf" if x == math.inf else "-.inf" if x == -math.inf else x


def problem_document(spec: ProblemSpec, base: Path | None = None) -> dict:
    """The YAML document of a problem, file paths relative to ``base``."""
    base = base if base is not None else spec.base
    models = []
    for m in spec.models:
        d: dict[str, Any] = {"name": m.name, "urdf": _rel(m.urdf, spec.base, base)}
        if m.srdf is not None:
            d["srdf"] = _rel(m.srdf, spec.base, base)
        if m.root_joint != "anchor":
            d["root_joint"] = m.root_joint
        if tuple(m.placement) != (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0):
            d["placement"] = list(m.placement)
        if m.kind != "robot":
            d["kind"] = m.kind
        models.append(d)
    doc: dict[str, Any] = {"schema": SCHEMA_VERSION, "name": spec.name}
    if spec.description:
        doc["description"] = spec.description
    if spec.package_dirs:
        doc["package_dirs"] = [_rel(d, spec.base, base) for d in spec.package_dirs]
    doc["models"] = models
    if spec.bounds:
        doc["bounds"] = {k: [_num_out(x) for x in v] for k, v in spec.bounds.items()}
    if spec.weights:
        doc["weights"] = {k: list(v) for k, v in spec.weights.items()}

    def conf(c):
        return dict(c) if isinstance(c, Mapping) else list(c)

    doc["initial"] = conf(spec.initial)
    doc["goals"] = [conf(g) for g in spec.goals]
    o = spec.planner.options
    doc["planner"] = {"name": spec.planner.name, "time_limit": _num_out(o.time_limit),
                      "clock": o.clock, "max_iterations": o.max_iterations,
                      "max_extension": _num_out(o.max_extension),
                      "connect_neighbours": o.connect_neighbours}
    if spec.planner.name is None:
        del doc["planner"]["name"]
    doc["planner"].update(spec.planner.settings)
    v = spec.validation
    doc["validation"] = {"method": v.method, "step": v.step, "min_clearance": v.min_clearance}
    doc["optimization"] = {"shortcut_iterations": spec.shortcut_iterations,
                           "partial_shortcut_iterations": spec.partial_shortcut_iterations}
    if spec.solver:
        doc["solver"] = dict(spec.solver)
    if spec.constraints:
        doc["constraints"] = {k: dict(v) for k, v in spec.constraints.items()}
    if spec.path_constraints:
        doc["path_constraints"] = list(spec.path_constraints)
    if spec.graph is not None:
        doc["graph"] = spec.graph
    if spec.factory is not None:
        doc["factory"] = spec.factory
    for key in ("project_initial", "project_goals", "goal_state"):
        if getattr(spec, key) is not None:
            doc[key] = getattr(spec, key)
    return doc


def dump_problem(spec: ProblemSpec, path: str | Path) -> None:
    """Write a problem file atomically; relative file paths are rewritten for its folder."""
    from foliation.problems.atomic import write_text_atomic

    p = Path(path).resolve()
    doc = problem_document(spec, p.parent)
    write_text_atomic(p, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))


# -- bundled examples ---------------------------------------------------------------------
def _data_dir() -> Path:
    return Path(str(resources.files("foliation.problems") / "data"))


def bundled_examples() -> dict[str, Path]:
    """Bundled example problems: name -> file."""
    return {p.stem: p for p in sorted(_data_dir().glob("*.yaml"))}


def resolve_problem(name_or_path: str | Path) -> Path:
    """A problem file path from a path or a bundled example name.

    Raises:
        ProblemFileError: neither a file nor a bundled example; lists the examples.
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    ex = bundled_examples()
    if str(name_or_path) in ex:
        return ex[str(name_or_path)]
    from foliation.errors import close_matches

    hint = close_matches(str(name_or_path), ex)
    msg = f"{name_or_path}: no such problem file or bundled example"
    msg += f"; did you mean {hint[0]!r}?" if hint else f"; bundled examples: {', '.join(ex)}"
    raise ProblemFileError(msg)
