"""The typed sections of a problem file.

Each section of a problem file (``models``, ``planner``, ``validation``, ``constraints``,
``graph``, ``factory``, ...) is a frozen pydantic model in strict mode: no coercion
(``"false"`` is not a boolean, ``1.0`` is not an integer, ``"5"`` is not a number), unknown
keys refused, NaN refused wherever a number is expected. :class:`ProblemFile` is the whole
document; :func:`validate_document` checks one and reports every error of the file at once
(up to :data:`MAX_ERRORS`) as a :class:`~foliation.errors.ProblemFileError` whose
``errors`` carry the key path of each as data. The JSON Schema of problem files
(:func:`problem_json_schema`, ``foliation schema``) is generated from these types.

A key given as ``null`` (or left empty in YAML, ``planner:``) takes its default, as if it
were absent, except where ``null`` has a meaning of its own (``max_iterations: null``: no
limit; ``preplacement_distance: null``: no preplacement; ``factory:``: a factory with
every default).
"""

from __future__ import annotations

import math
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Discriminator, Field, Tag, WithJsonSchema, model_validator
from pydantic.json_schema import GenerateJsonSchema
from pydantic_core import PydanticCustomError

from foliation.errors import ProblemFileError, close_matches
from foliation.inputs import (
    MAX_ERRORS,
    Bit,
    Finite,
    Name,
    NonNegativeFinite,
    NonNegativeInt,
    Number,
    PositiveFinite,
    PositiveInt,
    PositiveNumber,
    Probability,
    Section,
    check_document,
    either,
    fail,
    fixed_length,
    show,
)

__all__ = [
    "MAX_ERRORS", "MAX_GOALS", "SCHEMA_VERSION", "ConstraintSection", "ConstraintsGoal", "ContactEntry",
    "FactorySection", "GoalEntry", "ObjectGoal", "PoseGoal",
    "GraphSection", "GripperEntry", "HandleEntry", "MarginEntry", "ModelSection", "ObstacleSection",
    "OptimizationSection",
    "PlacementSection", "PlannerSection", "ProblemFile", "ProjectionLimitsSection", "ProjectorSection",
    "RuleSection", "SecurityMarginsSection",
    "Section", "SemanticsSection", "SolverSection", "StateSection", "TransitionSection",
    "SurfaceEntry", "ValidationSection", "problem_json_schema", "validate_document",
]

SCHEMA_VERSION = 1
"""The version of the problem-file format this library reads and writes."""

# Kept in step with the library's own tables (a test checks the agreement) so that this
# module, loaded by `import foliation`, does not import pinocchio.
PlannerName = Literal["birrt", "diffusing", "prm", "manipulation-rrt", "states-path-finder"]
ProjectorName = Literal["progressive", "dichotomy", "global"]
RootJoint = Literal["anchor", "freeflyer", "planar"]
ModelKind = Literal["robot", "object", "environment"]
LineSearchName = Literal["constant", "increasing", "armijo"]
ConstraintType = Literal["transformation", "position", "orientation", "locked_joint"]
Comparison = Literal["=", "==", ">=", "<="]
PLANNER_NAMES = typing.get_args(PlannerName)
MANIPULATION_PLANNERS = ("manipulation-rrt", "states-path-finder")
"""The planners of a problem with a constraint graph (the first is the default)."""
PROJECTOR_NAMES = typing.get_args(ProjectorName)
ROOT_JOINT_NAMES = typing.get_args(RootJoint)
MODEL_KIND_NAMES = typing.get_args(ModelKind)
LINE_SEARCH_NAMES = typing.get_args(LineSearchName)
CONSTRAINT_TYPES = typing.get_args(ConstraintType)
MAX_SHORTCUT_ITERATIONS = 100_000
"""Most random (and partial) shortcut attempts a problem file may ask for."""
DEFAULT_OPTIMIZATION_TIME = 2.0
"""Default CPU budget of path optimization (s); the same as
:data:`foliation.optimization.solution.DEFAULT_OPTIMIZATION_TIME` (a test compares)."""
MAX_NEWTON_ITERATIONS = 10_000
"""Most Newton steps per projection a problem file may allow."""
MAX_PATH_CHARACTERS = 4096
"""Longest file name (path or URI) in a problem file."""
FileName = Annotated[str, Field(min_length=1, max_length=MAX_PATH_CHARACTERS)]
MIN_VALIDATION_STEP = 1e-4
"""Finest discretized validation step (path parameter)."""
MAX_GOALS = 1000
"""Most goal configurations a problem file may give."""
QUATERNION_TOLERANCE = 1e-6
"""How far from 1 the norm of a quaternion in a problem file may be."""


def _unit_pose(v: list[float]) -> list[float]:
    if abs(math.sqrt(sum(x * x for x in v[3:])) - 1.0) > QUATERNION_TOLERANCE:
        raise PydanticCustomError(
            "pose", "expected [x, y, z, qx, qy, qz, qw] with a unit quaternion, got {value}",
            {"value": show(v)})
    return v


if typing.TYPE_CHECKING:  # what the validators below return
    Pose = list[float]
    Mask6 = list[bool]
    Vector3 = list[float]
    JointValue = float | list[float]
    Configuration = list[float] | dict[str, JointValue]
    Comparisons = Comparison | list[Comparison]
else:
    Pose = Annotated[fixed_length(list[Finite], 7, "[x, y, z, qx, qy, qz, qw]"), AfterValidator(_unit_pose)]
    """``[x, y, z, qx, qy, qz, qw]``, the quaternion of norm 1."""
    Mask6 = fixed_length(list[Bit], 6, "six booleans (0/1: x y z rx ry rz)")
    Vector3 = fixed_length(list[Finite], 3, "3 numbers [x, y, z]")
    JointValue = either("a number or a list of numbers", number=Finite, list=list[Finite])
    Configuration = either("a list of numbers or a mapping joint -> value",
                            list=list[Finite], mapping=dict[str, JointValue])
    """A configuration: a vector in the layout order, or joint name -> value (a list for
    joints of several coordinates; unnamed joints take their neutral value)."""
    Comparisons = either("one of = >= <= or a list of them, one per row",
                          string=Comparison, list=list[Comparison])



def _object_position(v: list[float]) -> list[float]:
    if len(v) not in (2, 3):
        raise PydanticCustomError("length", "expected [x, y] or [x, y, z], got {value}", {"value": show(v)})
    return v


if typing.TYPE_CHECKING:
    ObjectPosition = list[float]
    GoalStates = str | list[str]
    RobotGoal = str | dict[str, JointValue]
else:
    ObjectPosition = Annotated[list[Finite], AfterValidator(_object_position),
                               Field(json_schema_extra={"minItems": 2, "maxItems": 3})]
    GoalStates = either("a state name or a list of state names", string=Name,
                        list=Annotated[list[Name], Field(min_length=1)])
    RobotGoal = either("free, start or a mapping joint -> value of the robots' joints",
                       string=Literal["free", "start"], mapping=dict[str, JointValue])


class PoseGoal(Section):
    """A goal: a frame at a pose, ``{frame: ur5/tool0, pose: [x, y, z, qx, qy, qz, qw]}``."""

    frame: Name
    """The frame to place."""
    pose: Pose
    """Target pose ``[x, y, z, qx, qy, qz, qw]`` of the frame in ``reference``."""
    mask: Mask6 | None = None
    """Rows that must hold, ``[x, y, z, rx, ry, rz]`` as 0/1 in the target frame (absent: all)."""
    reference: Name | None = None
    """Frame the pose is expressed in (absent or ``world``: the world)."""
    state: GoalStates | None = None
    """The state(s) the goal configurations lie in (absent: any state)."""


class ObjectGoal(Section):
    """A goal: objects at positions, ``{object: pokeball, position: [x, y]}``."""

    object: Name | None = None
    """The object (a model of kind ``object``)."""
    position: ObjectPosition | None = None
    """World position ``[x, y]`` or ``[x, y, z]`` of the object's root."""
    objects: dict[str, ObjectPosition] = {}
    """Several objects at once: name -> position."""
    robot: RobotGoal = "free"
    """``free`` (any configuration), ``start`` (the initial one) or joint -> value."""
    state: GoalStates | None = None
    """The state(s) the goal configurations lie in (absent: the states in which no goal
    object is held)."""


class ConstraintsGoal(Section):
    """A goal: named constraints of the file, all satisfied, ``{constraints: [a, b]}``."""

    constraints: Annotated[list[Name], Field(min_length=1)]
    """Names of the file's ``constraints`` (constant right-hand sides)."""
    state: GoalStates | None = None
    """The state(s) the goal configurations lie in (absent: any state)."""


def _goal_tag(v: Any) -> str | None:
    if isinstance(v, list):
        return "<list>"
    if isinstance(v, Mapping):
        for key, tag in (("frame", "<pose>"), ("object", "<object>"), ("objects", "<object>"),
                         ("constraints", "<constraints>"), ("pose", "<pose>"), ("position", "<object>")):
            if key in v:
                return tag  # a goal with `pose` and no `frame` says that `frame` is missing
        return "<mapping>"
    return None


if typing.TYPE_CHECKING:
    GoalEntry = list[float] | dict[str, JointValue] | PoseGoal | ObjectGoal | ConstraintsGoal
else:
    GoalEntry = Annotated[
        typing.Union[  # noqa: UP007 - tagged members
            Annotated[list[Finite], Tag("<list>")], Annotated[dict[str, JointValue], Tag("<mapping>")],
            Annotated[PoseGoal, Tag("<pose>")], Annotated[ObjectGoal, Tag("<object>")],
            Annotated[ConstraintsGoal, Tag("<constraints>")]],
        Discriminator(_goal_tag, custom_error_type="shape",
                      custom_error_message="expected a configuration (a list of numbers or a mapping "
                                           "joint -> value) or a goal with frame, object, objects or "
                                           "constraints")]
    """A goal: a configuration, or a goal set (:class:`PoseGoal`, :class:`ObjectGoal`,
    :class:`ConstraintsGoal`)."""


def _explicit(v: Any) -> bool | str:
    if isinstance(v, bool) or v == "auto":
        return v
    raise PydanticCustomError("explicit", "expected true, false or auto, got {value}",
                              {"value": show(v)})


class ModelSection(Section):
    """A model of the composite robot (URDF, optional SRDF)."""

    name: Annotated[Name, Field(pattern=r"^[^/]+$")]
    """Prefix of the model's joint, frame and geometry names (no ``/``)."""
    urdf: FileName
    """URDF file: a path relative to the problem file, or a ``package://`` URI."""
    srdf: FileName | None = None
    """SRDF file (its ``disable_collisions`` apply; grippers, handles, contacts)."""
    root_joint: RootJoint = "anchor"
    """How the model's root moves: ``anchor``, ``freeflyer`` or ``planar``."""
    placement: Pose = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    """Pose of the model's root in the world, ``[x, y, z, qx, qy, qz, qw]``."""
    kind: ModelKind = "robot"
    """``robot``, ``object`` (a free body that is moved by being held) or
    ``environment`` (obstacles, anchored)."""

    @model_validator(mode="after")
    def _environment_anchored(self) -> ModelSection:
        if self.kind == "environment" and self.root_joint != "anchor":
            raise PydanticCustomError("environment", "an environment model is fixed (root_joint anchor)")
        return self


class PlannerSection(Section):
    """The planner and its budget."""

    name: PlannerName | None = None
    """Planner; absent: bi-RRT, or the Manipulation RRT for a problem with a graph."""
    time_limit: PositiveNumber = 10.0
    """Seconds before giving up (``.inf``: no limit)."""
    clock: Literal["cpu", "wall"] = "cpu"
    """Clock of the time limit: process CPU time or wall time."""
    max_iterations: PositiveInt | None = None
    """Iterations before giving up (``null``: no limit)."""
    max_extension: PositiveNumber = math.inf
    """Longest extension towards a random sample (path parameter; ``.inf``: the whole
    valid prefix)."""
    connect_neighbours: PositiveInt = 1
    """Nodes of each other component tried when connecting a new node (diffusing RRT, PRM)."""
    leaf_sampling: Probability | None = None
    """Manipulation RRT: probability of taking a chain's new leaf from another component
    (absent: 0.9)."""
    local_targets: Probability | None = None
    """Manipulation RRT: probability of generating state-changing targets from the near
    node (absent: 0.5)."""


class ValidationSection(Section):
    """How paths are checked for collisions."""

    method: Literal["certified", "discretized"] = "certified"
    """``certified``: continuous, proven collision free; ``discretized``: configurations
    every ``step``."""
    step: Annotated[Finite, Field(ge=MIN_VALIDATION_STEP)] = 0.05
    """Discretization step (path parameter) of ``discretized``, at least 1e-4 (a finer step
    can make one validation outlast any time limit)."""
    min_clearance: PositiveFinite = 1e-4
    """Distance (m) under which certified validation refuses a path."""


class OptimizationSection(Section):
    """How a solution is shortened."""

    shortcut_iterations: Annotated[int, Field(ge=0, le=MAX_SHORTCUT_ITERATIONS)] = 50
    """Random shortcut attempts (0: none)."""
    partial_shortcut_iterations: Annotated[int, Field(ge=0, le=MAX_SHORTCUT_ITERATIONS)] = 30
    """Partial shortcut attempts, one joint group moved straight at a time (0: none)."""
    leaf_iterations: Annotated[int, Field(ge=0, le=100)] = 2
    """Sweeps of the elastic band that pulls each run taut on its leaf after the
    shortcuts, constraints kept (0: none)."""
    round_corners: bool = True
    """Round the sharp corners of the shortened path on its leaves (validated and
    certified like every piece), so that a timed trajectory runs through them."""
    time_limit: NonNegativeFinite = DEFAULT_OPTIMIZATION_TIME
    """CPU seconds for the whole optimization (0: none); the shortcuts stop when it is
    spent, checked every few attempts."""


class ProjectionLimitsSection(Section):
    """How far ``project_initial`` and ``project_goals`` may move a configuration: a
    projection that moves a joint further is refused (the configuration given is not
    where the user thinks it is)."""

    translation: PositiveFinite = 0.01
    """Largest move of a joint's translation (m): a prismatic joint, the position of a
    free-flyer or planar joint."""
    rotation: PositiveFinite = 0.1
    """Largest rotation of a joint (rad): a revolute joint, the orientation of a
    free-flyer or planar joint."""


class SolverSection(Section):
    """Newton projection onto the constraints."""

    error_threshold: PositiveFinite = 1e-4
    """Success when every residual row is at most this (metres, radians)."""
    max_iterations: Annotated[int, Field(ge=1, le=MAX_NEWTON_ITERATIONS)] = 40
    """Newton steps allowed."""
    line_search: LineSearchName = "armijo"
    """Step schedule: ``armijo``, ``constant`` or ``increasing``."""


class ConstraintSection(Section):
    """A numerical constraint, declared by name in ``constraints``."""

    type: ConstraintType
    """``transformation``, ``position``, ``orientation`` (of ``frame2`` in
    ``frame1 * target``) or ``locked_joint``."""
    frame1: Name | None = None
    """Reference frame (absent or ``world``: the world)."""
    frame2: Name | None = None
    """Constrained frame (the relative kinds need it)."""
    target: Pose | None = None
    """Offset of the reference frame, ``[x, y, z, qx, qy, qz, qw]``."""
    mask: list[Bit] | None = None
    """Rows kept, 0/1: x y z rx ry rz for a transformation, 3 for position and
    orientation."""
    comparison: Comparisons | None = None
    """``=``, ``>=``, ``<=``, or a list of them, one per row."""
    rhs: list[Finite] | None = None
    """Right-hand side, one number per row."""
    constant_rhs: bool = True
    """``false``: a parameterizable right-hand side (the constraint foliates)."""
    explicit: Annotated[Any, AfterValidator(_explicit),
                        WithJsonSchema({"anyOf": [{"type": "boolean"}, {"const": "auto"}]})] = "auto"
    """``auto``: a full constant transformation of an object's free-flyer root is solved
    explicitly (the object's pose computed); ``true`` insists, ``false`` never."""
    joint: Name | None = None
    """``locked_joint``: the joint."""
    value: JointValue | None = None
    """``locked_joint``: its value (default: the joint's neutral value)."""

    @model_validator(mode="after")
    def _keys_of_type(self) -> ConstraintSection:
        if self.type == "locked_joint":
            if self.joint is None:
                raise PydanticCustomError("needs", "a locked_joint needs `joint`")
            return self
        if self.frame2 is None:
            raise PydanticCustomError(
                "needs", "a {kind} constraint needs `frame2` (and optionally `frame1`)", {"kind": self.type})
        n = 6 if self.type == "transformation" else 3
        if self.mask is not None and len(self.mask) != n:
            raise fail("mask", "expected {n} booleans (0/1), got {value}", ("mask",),
                        n=n, value=show(self.mask))
        return self

    @property
    def rows(self) -> int:
        """Rows of the relative kinds before the mask (6 or 3)."""
        return 6 if self.type == "transformation" else 3


class ProjectorSection(Section):
    """The path projector of a graph's transitions."""

    name: ProjectorName = "progressive"
    """``progressive``, ``dichotomy`` or ``global``."""
    step: PositiveFinite = 0.1
    """Step (path parameter)."""


class StateSection(Section):
    """A state of a constraint graph."""

    name: Name
    constraints: list[Name] = []
    """Constraint names (of ``constraints``) that hold in the state."""
    waypoint: bool = False
    """A waypoint state (of a chain), not sampled on its own."""


class TransitionSection(Section):
    """A transition of a constraint graph."""

    name: Name
    from_: Name = Field(alias="from")
    """Source state."""
    to: Name
    """Target state."""
    containing: Name | None = None
    """State the transition's paths lie in (default: the source)."""
    weight: NonNegativeFinite = 1.0
    """Relative probability of choosing the transition."""
    constraints: list[Name] = []
    """Constraints of the transition itself (the complements fixing its leaf)."""


class GraphSection(Section):
    """A constraint graph written state by state."""

    projector: ProjectorSection = ProjectorSection()
    constraints: list[Name] = []
    """Graph-wide constraints."""
    states: Annotated[list[StateSection], Field(min_length=1)]
    """States, membership tested in this order."""
    transitions: Annotated[list[TransitionSection], Field(min_length=1)]
    """Transitions (at least one)."""
    membership_tolerance: PositiveFinite = 1e-3
    """A configuration is in a state when its worst residual row is at most this."""

    @model_validator(mode="after")
    def _state_names(self) -> GraphSection:
        names = [s.name for s in self.states]
        for i, t in enumerate(self.transitions):
            for key in ("from_", "to", "containing"):
                v = getattr(t, key)
                if v is not None and v not in names:
                    hint = close_matches(v, names)
                    raise fail("state", "unknown state {name}{hint}", ("transitions", i, key.rstrip("_")),
                                name=repr(v), hint=f"; did you mean {hint[0]!r}?" if hint
                                else f"; states: {', '.join(names)}")
        return self


class GripperEntry(Section):
    """A gripper declared in the file, or the fields changed of an SRDF's."""

    name: Name
    link: Name | None = None
    """Link it is attached to (needed for a gripper that no SRDF declares)."""
    position: Pose | None = None
    """``T_link_gripper``."""
    clearance: NonNegativeFinite | None = None
    """Distance (m) the gripper needs in front of it."""


class HandleEntry(GripperEntry):
    """A handle declared in the file, or the fields changed of an SRDF's."""

    mask: Mask6 | None = None
    """Rows of the grasp (x y z rx ry rz, in the gripper frame)."""
    mask_complement: Mask6 | None = None
    """Rows kept constant along transfers (default: ``not mask``)."""
    approaching_direction: Vector3 | None = None
    """Unit vector of the handle frame along which the gripper approaches."""


class ContactEntry(Section):
    """A contact surface: convex polygons on a link."""

    name: Name
    link: Name
    points: list[Vector3]
    """Vertices in the link frame (m)."""
    polygons: list[list[NonNegativeInt]]
    """Each polygon as vertex indices."""


class SemanticsSection(Section):
    """Grippers, handles and contacts declared in the file (or overriding the SRDFs')."""

    grippers: list[GripperEntry] = []
    handles: list[HandleEntry] = []
    contacts: list[ContactEntry] = []


class RuleSection(Section):
    """Which grasps may hold together (regular expressions)."""

    grippers: list[str]
    handles: list[str]
    link: bool = True
    """``true``: the states matching the rule are allowed."""


class PlacementSection(Section):
    """The placement of an object given by constraint names."""

    placement: list[Name] | None = None
    complement: list[Name] | None = None
    preplacement: list[Name] | None = None
    support: list[Name] = []
    """Models the object rests on: their security margins with it are dropped while it
    rests (as a contact placement's support)."""


class MarginEntry(Section):
    """The security margin between the bodies of two models."""

    models: Annotated[list[Name], Field(min_length=2, max_length=2)]
    """Two model names (the same name twice: between the bodies of one model)."""
    margin: NonNegativeFinite
    """Distance (m) kept between their bodies."""


class SecurityMarginsSection(Section):
    """Minimum distances kept between the bodies of models (HPP's security margins),
    dropped between a gripper and the object it grasps and between a resting object and
    its support."""

    default: NonNegativeFinite = 0.0
    """Margin (m) between the bodies of any two different models."""
    between: list[MarginEntry] = []
    """Margins of given pairs of models, overriding ``default``."""


class FactorySection(Section):
    """A constraint graph generated from grippers, handles and contact surfaces."""

    grippers: list[Name] | None = None
    """Grippers used, in order (absent: all)."""
    handles: list[Name] | None = None
    """Handles used (absent: the handles of the objects)."""
    environment_contacts: list[Name] | None = None
    """Supports (absent: the environment's contacts)."""
    semantics: SemanticsSection = SemanticsSection()
    rules: list[RuleSection] = []
    possible_grasps: dict[str, list[str]] | None = None
    """Gripper -> handles it may hold (regular expressions)."""
    placements: dict[str, PlacementSection] = {}
    """Object -> its placement given as constraints."""
    preplacement_distance: NonNegativeFinite | None = 0.05
    """Distance (m) of the preplacement above the support (``null``: no preplacement)."""
    contact_gap: NonNegativeFinite = 5e-4
    """Height (m) at which a resting object lies above its support polygon: a polygon on
    the support's collision surface never touches it; collision geometry rising more than
    this above the polygon collides."""
    security_margins: SecurityMarginsSection = SecurityMarginsSection()
    """Minimum distances between the bodies of models (absent: none)."""
    pregrasp: bool = True
    """Whether grasps go through a pregrasp."""
    constraints: list[Name] = []
    """Graph-wide constraints."""
    projector: ProjectorSection = ProjectorSection()
    membership_tolerance: PositiveFinite = 1e-3
    """A configuration is in a state when its worst residual row is at most this."""
    weights: dict[str, NonNegativeFinite] = {}
    """Transition or chain name -> weight."""


# -- obstacles (built in problems/obstacles_spec.py) -------------------------------------
MAX_POLYGON_POINTS = 1000
"""Most vertices of one declared contact polygon."""
OBSTACLE_SHAPE_NAMES = ("box", "sphere", "cylinder", "capsule", "mesh", "point_cloud")
"""Shape keys of an obstacle (as :data:`foliation.model.obstacles.OBSTACLE_SHAPES`)."""
IMPLICIT_SURFACES = ("top",)
"""Surfaces a box or a cylinder has without giving points."""


def _positive_list(n: int, what: str) -> Any:
    """``n`` positive finite numbers; else one error "expected ``what``" on the whole list."""
    def check(v: list[float]) -> list[float]:
        if len(v) != n or not all(x > 0 for x in v):
            raise PydanticCustomError("size", "expected {what}, got {value}",
                                      {"what": what, "value": show(v)})
        return v
    return Annotated[list[Finite], AfterValidator(check),
                     Field(json_schema_extra={"minItems": n, "maxItems": n,
                                              "items": {"type": "number", "exclusiveMinimum": 0}})]


if typing.TYPE_CHECKING:
    Box3 = list[float]
    Size2 = list[float]
    Scale3 = list[float]
    Color = list[float]
    Point3 = list[float]
else:
    Box3 = _positive_list(3, "3 positive numbers [sx, sy, sz] (full side lengths, m)")
    Size2 = _positive_list(2, "2 positive numbers [radius, length] (m)")
    Scale3 = _positive_list(3, "3 positive numbers [sx, sy, sz]")
    Color = fixed_length(list[Probability], 4, "[r, g, b, a] in [0, 1]")
    Point3 = fixed_length(list[Finite], 3, "3 numbers [x, y, z]")


class SurfaceEntry(Section):
    """A contact surface of an obstacle given by its polygon."""

    name: Annotated[Name, Field(pattern=r"^[^/]+$")]
    """Surface name (no ``/``); the factory knows it as ``OBSTACLE/NAME``."""
    points: Annotated[list[Point3], Field(min_length=3, max_length=MAX_POLYGON_POINTS)]
    """Vertices of a convex polygon in the obstacle frame (m), in the order that gives the
    outward normal (right-hand rule)."""


if typing.TYPE_CHECKING:
    SurfaceRef = str | SurfaceEntry
else:
    SurfaceRef = either("`top` or a mapping {name, points}", string=Name, mapping=SurfaceEntry)


class ObstacleSection(Section):
    """An obstacle declared in the problem file: one shape at a pose in the world."""

    name: Annotated[Name, Field(pattern=r"^[^/]+$")]
    """Obstacle name, unique among models and obstacles (no ``/``)."""
    box: Box3 | None = None
    """Box: full side lengths ``[sx, sy, sz]`` (m)."""
    sphere: PositiveFinite | None = None
    """Sphere: its radius (m)."""
    cylinder: Size2 | None = None
    """Cylinder: ``[radius, length]`` (m), length along the local z axis."""
    capsule: Size2 | None = None
    """Capsule: ``[radius, length]`` (m) of its cylinder part, along the local z axis."""
    mesh: FileName | None = None
    """Mesh file (STL, OBJ, DAE, ...): relative to the problem file, or ``package://``."""
    scale: Scale3 | None = None
    """Scale of the mesh along x, y, z (default: 1, 1, 1)."""
    point_cloud: FileName | None = None
    """Point cloud file (``.ply``, ``.pcd``, ``.npy``) made into an octree."""
    resolution: PositiveFinite | None = None
    """Side (m) of the octree cells of a point cloud (required with ``point_cloud``)."""
    pose: Pose = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    """``T_world_obstacle``, ``[x, y, z, qx, qy, qz, qw]``."""
    collision: bool = True
    """Whether the obstacle is checked for collisions."""
    visual: bool = True
    """Whether the obstacle is shown."""
    color: Color | None = None
    """``[r, g, b, a]`` in [0, 1]."""
    contact_surfaces: list[SurfaceRef] = []
    """Supports for the factory: ``top`` (box, cylinder) or ``{name, points}``."""

    @model_validator(mode="after")
    def _one_shape(self) -> ObstacleSection:
        given = [k for k in OBSTACLE_SHAPE_NAMES if getattr(self, k) is not None]
        if not given:
            raise PydanticCustomError(
                "one_shape", "expected exactly one shape key among {keys}",
                {"keys": ", ".join(OBSTACLE_SHAPE_NAMES)})
        if len(given) > 1:
            raise fail("one_shape", "expected exactly one shape key, got {both}", (given[1],),
                       both=" and ".join(given))
        shape = given[0]
        if shape == "point_cloud" and self.resolution is None:
            raise PydanticCustomError("needs", "a point_cloud needs `resolution` (m, the side of "
                                      "its octree cells)")
        if shape != "point_cloud" and self.resolution is not None:
            raise fail("needs", "resolution is a setting of a point_cloud, not of a {shape}",
                       ("resolution",), shape=shape)
        if shape != "mesh" and self.scale is not None:
            raise fail("needs", "scale is a setting of a mesh, not of a {shape}", ("scale",), shape=shape)
        if not (self.collision or self.visual):
            raise fail("flags", "collision and visual are both false: the obstacle would not exist",
                       ("visual",))
        names: list[str] = []
        for k, s in enumerate(self.contact_surfaces):
            name = s if isinstance(s, str) else s.name
            at: tuple[str | int, ...] = ("contact_surfaces", k) if isinstance(s, str) else \
                ("contact_surfaces", k, "name")
            if isinstance(s, str):
                if s not in IMPLICIT_SURFACES:
                    hint = close_matches(s, IMPLICIT_SURFACES)
                    raise fail("surface", "unknown contact surface {name}{hint}; give other surfaces "
                               "as {{name, points}}", at, name=repr(s),
                               hint=f" (did you mean {hint[0]!r}?)" if hint else
                               f"; a box or a cylinder has {', '.join(IMPLICIT_SURFACES)}")
                if shape not in ("box", "cylinder"):
                    raise fail("surface", "a {shape} has no {name} surface (only a box or a cylinder "
                           "has one); give its polygon as {{name, points}}", at, shape=shape,
                           name=repr(s))
            if name in names:
                raise fail("surface", "contact surface {name} declared twice", at, name=repr(name))
            names.append(name)
        return self

    @property
    def shape(self) -> str:
        """The shape key given."""
        return next(k for k in OBSTACLE_SHAPE_NAMES if getattr(self, k) is not None)


def _schema_version(v: int) -> int:
    if v != SCHEMA_VERSION:
        raise PydanticCustomError(
            "schema", "unsupported schema version {value}; this version of foliation reads schema {version}",
            {"value": v, "version": SCHEMA_VERSION})
    return v


class ProblemFile(Section):
    """A problem file (``schema: 1``)."""

    schema_: Annotated[int, AfterValidator(_schema_version)] = Field(
        alias="schema", json_schema_extra={"const": SCHEMA_VERSION})
    """Version of the file format: 1."""
    name: str | None = None
    """Problem name (absent: the file's stem)."""
    description: str = ""
    """Free text; its first line is a one-line summary (``foliation examples`` lists it)."""
    models: Annotated[list[ModelSection], Field(min_length=1)]
    """The models, in configuration order."""
    package_dirs: list[FileName] = []
    """Extra folders for ``package://`` URIs (relative to the file)."""
    obstacles: list[ObstacleSection] = []
    """Obstacles declared without a URDF: primitives, meshes, point clouds."""
    bounds: dict[str, list[Number]] = {}
    """Joint name -> interleaved ``[min, max, ...]`` bounds."""
    weights: dict[str, list[PositiveFinite]] = {}
    """Joint name -> distance weights of its tangent coordinates."""
    initial: Configuration
    """Initial configuration."""
    goals: Annotated[list[GoalEntry], Field(max_length=MAX_GOALS)] = []
    """Goals, any of which is to be reached (at most :data:`MAX_GOALS`): configurations,
    or goal sets (a frame pose, object positions, named constraints)."""
    planner: PlannerSection = PlannerSection()
    validation: ValidationSection = ValidationSection()
    optimization: OptimizationSection = OptimizationSection()
    solver: SolverSection = SolverSection()
    constraints: dict[str, ConstraintSection] = {}
    """Constraint name -> constraint."""
    path_constraints: list[Name] = []
    """Constraints every configuration of the path satisfies (a problem without a graph)."""
    graph: GraphSection | None = None
    """A constraint graph written by hand."""
    factory: FactorySection | None = None
    """A constraint graph generated from the models' semantics."""
    project_initial: Name | None = None
    """State onto which the initial configuration is projected."""
    project_goals: Name | None = None
    """State onto which the goal configurations are projected."""
    projection_limits: ProjectionLimitsSection = ProjectionLimitsSection()
    """How far the projections of ``project_initial`` and ``project_goals`` may move."""
    goal_state: Name | None = None
    """State to reach (any configuration of it is a goal)."""

    @model_validator(mode="before")
    @classmethod
    def _empty_factory(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and "factory" in data and data["factory"] is None:
            data = {**data, "factory": {}}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> ProblemFile:
        manipulation = self.graph is not None or self.factory is not None
        if self.graph is not None and self.factory is not None:
            raise PydanticCustomError("both", "a problem has either `graph` or `factory`, not both")
        if not self.goals and self.goal_state is None:
            raise fail("goals", "expected a non-empty list of goals (or a goal_state)", ("goals",))
        if manipulation and self.path_constraints:
            raise fail("graph", "a problem with a graph puts its constraints in the graph "
                        "(graph.constraints)", ("path_constraints",))
        for key in ("project_initial", "project_goals", "goal_state"):
            if getattr(self, key) is not None and not manipulation:
                raise fail("states", "only a problem with a `graph` or a `factory` has states", (key,))
        name = self.planner.name
        if name is not None and manipulation != (name in MANIPULATION_PLANNERS):
            raise fail("planner", "a problem {which} is solved by {valid}, not {name}", ("planner", "name"),
                       which="with a graph" if manipulation else "without a graph",
                       valid=(" or ".join(MANIPULATION_PLANNERS) if manipulation
                              else "birrt, diffusing or prm"),
                       name=repr(name))
        given = [k for k in ("leaf_sampling", "local_targets") if getattr(self.planner, k) is not None]
        if given and not manipulation:
            raise fail("planner", "is a setting of the Manipulation RRT: the problem needs a graph "
                        "or a factory section", ("planner", given[0]))
        if given and name == "states-path-finder":
            raise fail("planner", "is a setting of the Manipulation RRT, not of states-path-finder",
                       ("planner", given[0]))
        return self

    @model_validator(mode="before")
    @classmethod
    def _single_goal(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            goals = data.get("goals")
            if (isinstance(goals, list) and goals
                    and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in goals)):
                raise fail("single_goal", "expected a list of configurations (a list of lists); "
                            "wrap a single goal in brackets", ("goals",))
        return data


def validate_document(doc: Any, source: str | Path | None = None) -> ProblemFile:
    """Check a parsed problem-file document; every error at once.

    Raises:
        ProblemFileError: with one entry in ``errors`` per problem (up to
            :data:`~foliation.inputs.MAX_ERRORS`), each naming the file and the key path.
    """
    return check_document(ProblemFile, doc, source, ProblemFileError)


class _FileSchema(GenerateJsonSchema):
    """JSON Schema as the loader reads files: a key with a default also accepts ``null``
    (it takes its default); defaults that JSON cannot write (``.inf``) are left out."""

    def default_schema(self, schema: Any) -> dict[str, Any]:
        out = super().default_schema(schema)
        default = out.pop("default", None)
        finite = _json_finite(default)
        if not any(x.get("type") == "null" for x in out.get("anyOf", [])):
            inner = {k: v for k, v in out.items() if k not in ("title", "description")}
            out = {**{k: out[k] for k in ("title", "description") if k in out},
                   "anyOf": [inner, {"type": "null"}]}
        if finite:
            out["default"] = default
        return out


def _json_finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, Mapping):
        return all(_json_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_json_finite(v) for v in value)
    return True


def problem_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of problem files."""
    schema = ProblemFile.model_json_schema(by_alias=True, mode="validation", schema_generator=_FileSchema)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": "https://foliation.dev/schema/problem-1.json",
            **schema, "title": "foliation problem file (schema 1)"}
