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

Obstacles can be declared without a URDF (:mod:`foliation.problems.obstacles_spec`)::

    obstacles:
      - {name: table, box: [1.0, 0.6, 0.05], pose: [0.5, 0, 0.3, 0, 0, 0, 1],
         contact_surfaces: [top]}
      - {name: scan, point_cloud: scans/room.ply, resolution: 0.02}

with exactly one shape key each: ``box`` (full side lengths), ``sphere`` (radius),
``cylinder`` or ``capsule`` (``[radius, length]``, along z), ``mesh`` (a file, optional
``scale``) or ``point_cloud`` (``.ply``, ``.pcd``, ``.npy``; an octree of cells of side
``resolution``); ``pose``, ``collision``, ``visual``, ``color`` and ``contact_surfaces``
(``top`` or ``{name, points}``, supports named ``NAME/SURFACE`` for the factory) are
optional.

Relative file paths are relative to the problem file. Configurations are vectors in the
layout order, or mappings from joint name to value (a list for joints with several
coordinates; unnamed joints take their neutral value). Quaternions are x, y, z, w. A goal
is a configuration or a goal set: a frame pose, object positions or named constraints
(:mod:`foliation.problems.goals_spec`).
Unknown keys are errors. :func:`load_problem` and :func:`dump_problem` round-trip.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from foliation.collision.checker import CollisionChecker
from foliation.configuration.space import ConfigurationSpace, reach_weights
from foliation.errors import FoliationError, ProblemFileError
from foliation.fileio import load_yaml, read_text, write_text_atomic
from foliation.model.composite import CompositeRobot, ModelSpec
from foliation.model.reach import geometry_reach
from foliation.optimization.solution import OptimizationOptions
from foliation.planners.problem import PlanningProblem, Problem
from foliation.planners.result import PlannerOptions
from foliation.problems.schema import Errors, Where
from foliation.problems.sections import (
    SCHEMA_VERSION,
    ConstraintSection,
    FactorySection,
    GraphSection,
    ProblemFile,
    Section,
    SolverSection,
    validate_document,
)
from foliation.solver.newton import LineSearch, SolverOptions
from foliation.validation.settings import ValidationSettings
from foliation.validation.validators import validate_configuration

if TYPE_CHECKING:
    from foliation.model.obstacles import ObstacleSpec

__all__ = [
    "SCHEMA_VERSION", "PlannerSettings", "ProblemSpec", "ValidationSettings", "bundled_examples",
    "dump_problem", "load_problem", "parse_problem", "resolve_problem", "spec_from_file",
]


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


@dataclass(frozen=True)
class ProblemSpec:
    """A problem as written in a problem file, its sections typed.

    Attributes:
        name: problem name.
        models: the models, in configuration order.
        initial: initial configuration (vector or joint name -> value mapping).
        goals: goals: configurations (vectors or mappings) and goal sections
            (:class:`~foliation.problems.sections.PoseGoal`, ``ObjectGoal``,
            ``ConstraintsGoal``).
        bounds: joint name -> interleaved ``[min, max, ...]`` bounds.
        weights: joint name -> distance weights of its tangent coordinates (override).
        planner: planner settings.
        validation: validation settings.
        optimization: how solutions are shortened.
        solver: Newton options of the projections.
        description: free text.
        source: the file it was read from (``None`` if built in Python).
        package_dirs: extra folders for ``package://`` URIs (relative to the file).
        constraints: constraint name -> its section.
        path_constraints: constraints every configuration of a path satisfies.
        graph: a constraint graph written by hand.
        factory: a constraint graph generated from the models' semantics.
        project_initial, project_goals: states onto which the initial and goal
            configurations are projected.
        projection_limits: ``(translation, rotation)``, how far (m, rad) those
            projections may move a joint.
        goal_state: state to reach.
        obstacles: obstacles declared without a URDF (primitives, meshes, point clouds).
    """

    name: str
    models: tuple[ModelSpec, ...]
    initial: Any
    goals: tuple[Any, ...]
    bounds: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    weights: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    validation: ValidationSettings = field(default_factory=ValidationSettings)
    optimization: OptimizationOptions = field(default_factory=OptimizationOptions)
    solver: SolverOptions = field(default_factory=SolverOptions)
    description: str = ""
    source: Path | None = None
    package_dirs: tuple[str, ...] = ()
    constraints: Mapping[str, ConstraintSection] = field(default_factory=dict)
    path_constraints: tuple[str, ...] = ()
    graph: GraphSection | None = None
    project_initial: str | None = None
    project_goals: str | None = None
    projection_limits: tuple[float, float] = (0.01, 0.1)
    goal_state: str | None = None
    factory: FactorySection | None = None
    obstacles: tuple[ObstacleSpec, ...] = ()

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
            return CompositeRobot.build(self.models, package_dirs=dirs, obstacles=self.obstacles)
        except FoliationError as exc:
            where = Where(self.source) / "models"
            for i, m in enumerate(self.models):
                if getattr(exc, "model", None) == m.name:
                    where = where / i
                    break
            else:
                for i, o in enumerate(self.obstacles):
                    if getattr(exc, "model", None) == o.name:
                        where = Where(self.source) / "obstacles" / i / o.shape
                        break
            raise where.located(exc) from None

    def build_space(self) -> tuple[CompositeRobot, ConfigurationSpace]:
        """Load the models; return ``(robot, space)`` with bounds and weights set."""
        where = Where(self.source)
        robot = self.build_robot()
        space = ConfigurationSpace(robot.model)
        space.set_weights(reach_weights(space, geometry_reach(robot.model, robot.collision_model)))
        errors = Errors()
        for joint, b in self.bounds.items():
            with errors.at(where / "bounds" / joint):
                space.set_bounds(joint, b)
        if self.weights:
            w = space.weights
            for joint, ws in self.weights.items():
                with errors.at(where / "weights" / joint):
                    ji = space.joint(joint)
                    if len(ws) != ji.nv:
                        raise (where / "weights" / joint).error(
                            f"joint {joint} ({ji.type}) has {ji.nv} tangent coordinate(s): expected "
                            f"{ji.nv} weights, got {len(ws)}")
                    w[ji.v_slice] = np.asarray(ws, dtype=float)
            space.set_weights(w)
        for joint in space.unbounded_joints():
            errors.found.append((where / "bounds" / joint).error(
                f"joint {joint} has infinite bounds, and planning samples it: give its bounds here"))
        errors.raise_any()
        return robot, space

    def build(self, validation: ValidationSettings | None = None) -> Problem:
        """Load the models and make the problem: a :class:`PlanningProblem`, or a
        :class:`~foliation.manipulation.ManipulationProblem` when the file has a graph.

        Raises:
            ProblemFileError: a model file is missing, a joint, frame, constraint or
                state name or a configuration is wrong; every error found, each naming
                the file and the key.
        """
        from foliation.problems.constraints_spec import build_constraints, constraint_refs

        where = Where(self.source)
        robot, space = self.build_space()
        v = validation or self.validation
        errors = Errors()
        constraints = {}
        with errors.at(where / "constraints"):
            constraints = build_constraints(space, self.constraints, where / "constraints")
        q_init, q_goals = None, []
        with errors.at(where / "initial"):
            q_init = configuration_from(space, self.initial, where / "initial")
        for i, g in self.goal_configurations:
            with errors.at(where / "goals" / i):
                q_goals.append(configuration_from(space, g, where / "goals" / i))
        errors.raise_any()
        assert q_init is not None
        if self.is_manipulation:
            return self._manipulation_problem(robot, space, constraints, v, q_init, q_goals)
        checker = CollisionChecker(robot)
        validator = v.validator(robot, space, checker)
        cs = constraint_refs(constraints, self.path_constraints, where / "path_constraints")
        goal_sets = self._goal_sets(
            robot, space, q_init, constraints, lambda q: validate_configuration(space, checker, q),
            path_constraints=cs)
        try:
            if self.path_constraints:
                from foliation.planners.constrained import constrained_problem

                return constrained_problem(robot, space, checker, validator, q_init, q_goals, cs,
                                           self.solver, name=self.name, goal_sets=goal_sets)
            return PlanningProblem(robot, space, checker, validator, q_init, q_goals, name=self.name,
                                   goal_sets=goal_sets)
        except FoliationError as exc:
            raise where.located(exc) from None

    @property
    def goal_configurations(self) -> list[tuple[int, Any]]:
        """The goals that are configurations, with their index in ``goals``."""
        return [(i, g) for i, g in enumerate(self.goals) if not isinstance(g, Section)]

    def _goal_sets(self, *context, **kw) -> list:
        """The goal sets of the goals that are sections (``context``: the arguments of
        their :class:`~foliation.problems.goals_spec.GoalContext`)."""
        sections = [(i, g) for i, g in enumerate(self.goals) if isinstance(g, Section)]
        if not sections:
            return []
        from foliation.problems.goals_spec import GoalContext, build_goal_sets

        return build_goal_sets(GoalContext(*context, **kw), sections, Where(self.source) / "goals")

    def _manipulation_problem(self, robot, space, constraints, validation, q_init, q_goals) -> Problem:
        from foliation.manipulation.motions import GraphMotions
        from foliation.manipulation.planner import ManipulationProblem
        from foliation.problems.constraints_spec import build_graph

        where = Where(self.source)
        if self.factory is not None:  # generated graph (problems/factory_spec.py)
            from foliation.problems.factory_spec import build_factory_graph

            graph, _ = build_factory_graph(robot, space, constraints, self.factory, where / "factory",
                                           validation, self.solver,
                                           [str(self.base / d) for d in self.package_dirs])
        else:
            assert self.graph is not None
            graph = build_graph(robot, space, constraints, self.graph, where / "graph", validation,
                                self.solver)
        try:
            motions = GraphMotions(graph)
        except FoliationError as exc:
            raise where.located(exc) from None
        errors = Errors()
        if self.goal_state is not None:
            with errors.at(where / "goal_state"):
                graph.state(self.goal_state)
        with errors.at(where / "initial"):
            q_init = _project(motions, q_init, self.project_initial, where / "initial",
                              self.projection_limits)
        projected = []
        for (i, _), g in zip(self.goal_configurations, q_goals, strict=True):
            with errors.at(where / "goals" / i):
                projected.append(_project(motions, g, self.project_goals, where / "goals" / i,
                                          self.projection_limits))
        errors.raise_any()
        goal_sets = self._goal_sets(robot, space, q_init, constraints, graph=graph, motions=motions)
        try:
            return ManipulationProblem(graph, q_init, projected, self.goal_state, name=self.name,
                                       motions=motions, goal_sets=goal_sets)
        except FoliationError as exc:
            raise where.located(exc) from None


def _project(motions, q, state: str | None, where: Where, limits: tuple[float, float]):
    """``q`` (the configuration at ``where``) projected onto ``state``: refused out of
    bounds (a projection would clamp it), when the projection fails, or when it moves a
    joint further than ``limits`` (translation, rotation)."""
    if state is None:
        return q
    space = motions.space
    key = "project_initial" if where.key_path[:1] == ("initial",) else "project_goals"
    msg = space.bounds_violation(q)
    if msg is not None:
        raise where.error(f"the configuration is out of bounds: {msg}")
    solver = motions.state_solver(state)
    res = solver.solve(q)
    moves = _moves(space, q, res.q, limits) if res.success else []
    if res.success and not moves:
        return res.q
    unsatisfied = ", ".join(f"{n!r} (residual {r:.3g})" for n, r in solver.unsatisfied(q)) or "none"
    if not res.success:
        raise where.error(f"{key}: could not project the configuration onto state {state!r} "
                          f"({res.status.value}, residual {res.residual:.3g}); constraints "
                          f"not satisfied where it starts: {unsatisfied}")
    raise where.error(f"{key}: projecting onto state {state!r} would move {'; '.join(moves)} "
                      f"(projection_limits: {limits[0]:g} m, {limits[1]:g} rad), to satisfy "
                      f"{unsatisfied}: give a configuration closer to the state")


def _moves(space: ConfigurationSpace, q0: np.ndarray, q1: np.ndarray, limits: tuple[float, float]
           ) -> list[str]:
    """The joints that move from ``q0`` to ``q1`` further than ``limits``, as text."""
    v = space.difference(q0, q1)
    out = []
    for ji in space.joints:
        t = float(np.linalg.norm(v[ji.v_translation]))
        r = float(np.linalg.norm(v[ji.v_rotation]))
        if t > limits[0]:
            out.append(f"joint {ji.name} by {t:.3g} m")
        if r > limits[1]:
            out.append(f"joint {ji.name} by {r:.3g} rad")
    return out


def configuration_from(space: ConfigurationSpace, value: Any, where: Where) -> np.ndarray:
    """A configuration from a vector or a joint-name mapping, checked."""
    if isinstance(value, Mapping):
        q = space.neutral()
        errors = Errors()
        for joint, v in value.items():
            with errors.at(where / joint):
                ji = space.joint(joint)
                arr = np.atleast_1d(np.asarray(v, dtype=float))
                if arr.shape != (ji.nq,):
                    raise (where / joint).error(
                        f"joint {joint} ({ji.type}) takes {ji.nq} number(s), got {len(arr)}")
                q[ji.q_slice] = arr
        errors.raise_any()
        value = q
    try:
        return space.check(value, "configuration")
    except FoliationError as exc:
        raise where.located(exc) from None


# -- reading ------------------------------------------------------------------------------
def spec_from_file(doc: ProblemFile, source: Path | None = None) -> ProblemSpec:
    """The :class:`ProblemSpec` of a checked problem-file document."""
    where = Where(source)
    base = source.parent if source is not None else Path.cwd()
    errors = Errors()
    models = []
    for i, m in enumerate(doc.models):
        with errors.at(where / "models" / i):
            models.append(ModelSpec(name=m.name, urdf=m.urdf, srdf=m.srdf, root_joint=m.root_joint,
                                    placement=tuple(m.placement), kind=m.kind, base=base))
    obstacles: tuple[ObstacleSpec, ...] = ()
    if doc.obstacles:
        from foliation.problems.obstacles_spec import obstacle_specs

        with errors.at(where / "obstacles"):
            obstacles = obstacle_specs(doc.obstacles, [m.name for m in doc.models], where / "obstacles", base)
    errors.raise_any()
    p = doc.planner
    options = p.given()
    name = options.pop("name", None)
    probabilities = {k: options.pop(k) for k in ("leaf_sampling", "local_targets") if k in options}
    solver = doc.solver.given()
    if "line_search" in solver:
        solver["line_search"] = LineSearch(solver["line_search"])
    return ProblemSpec(
        name=doc.name or (source.stem if source is not None else "problem"),
        models=tuple(models), initial=doc.initial, goals=tuple(doc.goals),
        bounds={k: tuple(v) for k, v in doc.bounds.items()},
        weights={k: tuple(v) for k, v in doc.weights.items()},
        planner=PlannerSettings(name, PlannerOptions(**options), **probabilities),
        validation=ValidationSettings(**doc.validation.given()),
        optimization=OptimizationOptions(**doc.optimization.given()),
        solver=SolverOptions(**solver), description=doc.description, source=source,
        package_dirs=tuple(doc.package_dirs), constraints=dict(doc.constraints),
        path_constraints=tuple(doc.path_constraints), graph=doc.graph, factory=doc.factory,
        project_initial=doc.project_initial, project_goals=doc.project_goals, goal_state=doc.goal_state,
        projection_limits=(doc.projection_limits.translation, doc.projection_limits.rotation),
        obstacles=obstacles)


def parse_problem(doc: Any, source: Path | None = None) -> ProblemSpec:
    """Build a :class:`ProblemSpec` from a parsed YAML document.

    Raises:
        ProblemFileError: every error of the document (up to
            :data:`~foliation.problems.sections.MAX_ERRORS`), each naming the file and the
            key path.
    """
    return spec_from_file(validate_document(doc, source), source)


def load_problem(path: str | Path) -> ProblemSpec:
    """Read a problem file.

    Raises:
        ProblemFileError: missing file, invalid YAML, unknown key, wrong type; every
            error of the file, each naming the file and the key.
    """
    p = Path(path)
    text = read_text(p, "problem file", ProblemFileError)
    doc = load_yaml(text, p, ProblemFileError)
    return parse_problem(doc, p.resolve())


# -- writing ------------------------------------------------------------------------------
def _rel(location: str | Path, old_base: Path, new_base: Path) -> str:
    loc = str(location)
    if "://" in loc or os.path.isabs(loc):
        return loc
    return os.path.relpath(os.path.normpath(old_base / loc), new_base)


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
    if spec.obstacles:
        from foliation.problems.obstacles_spec import obstacle_document

        doc["obstacles"] = [obstacle_document(o, lambda f: _rel(f, spec.base, base)) for o in spec.obstacles]
    if spec.bounds:
        doc["bounds"] = {k: list(v) for k, v in spec.bounds.items()}
    if spec.weights:
        doc["weights"] = {k: list(v) for k, v in spec.weights.items()}

    def conf(c):
        return dict(c) if isinstance(c, Mapping) else list(c)

    doc["initial"] = conf(spec.initial)
    doc["goals"] = [_section_document(g) if isinstance(g, Section) else conf(g) for g in spec.goals]
    o = spec.planner.options
    doc["planner"] = {"name": spec.planner.name, "time_limit": o.time_limit,
                      "clock": o.clock, "max_iterations": o.max_iterations,
                      "max_extension": o.max_extension, "connect_neighbours": o.connect_neighbours}
    if spec.planner.name is None:
        del doc["planner"]["name"]
    doc["planner"].update(spec.planner.settings)
    v = spec.validation
    doc["validation"] = {"method": v.method, "step": v.step, "min_clearance": v.min_clearance}
    doc["optimization"] = {"shortcut_iterations": spec.optimization.shortcut_iterations,
                           "partial_shortcut_iterations": spec.optimization.partial_shortcut_iterations,
                           "leaf_iterations": spec.optimization.leaf_iterations,
                           "round_corners": spec.optimization.round_corners,
                           "time_limit": spec.optimization.time_limit}
    solver = _solver_document(spec.solver)
    if solver:
        doc["solver"] = solver
    if spec.constraints:
        doc["constraints"] = {k: _section_document(v) for k, v in spec.constraints.items()}
    if spec.path_constraints:
        doc["path_constraints"] = list(spec.path_constraints)
    if spec.graph is not None:
        doc["graph"] = _section_document(spec.graph)
    if spec.factory is not None:
        doc["factory"] = _section_document(spec.factory)
    for key in ("project_initial", "project_goals", "goal_state"):
        if getattr(spec, key) is not None:
            doc[key] = getattr(spec, key)
    if spec.projection_limits != (0.01, 0.1):
        doc["projection_limits"] = dict(zip(("translation", "rotation"), spec.projection_limits, strict=True))
    return doc


def _section_document(section: Section) -> dict:
    """The keys a section was given, as written in files."""
    return section.model_dump(by_alias=True, exclude_unset=True)


def _solver_document(options: SolverOptions) -> dict:
    """The ``solver`` keys of options that differ from the defaults."""
    default = SolverOptions()
    out: dict[str, Any] = {}
    for key in SolverSection.file_keys():
        value = getattr(options, key)
        if value != getattr(default, key):
            out[key] = value.value if isinstance(value, LineSearch) else value
    return out


def dump_problem(spec: ProblemSpec, path: str | Path) -> None:
    """Write a problem file atomically; relative file paths are rewritten for its folder."""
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
