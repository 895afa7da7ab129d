"""The ``goals`` entries of problem files that are not configurations: goal sets.

A goal is a configuration (a vector, or a mapping joint -> value), or one of::

    goals:
      - {frame: ur5/tool0, pose: [0.4, 0.2, 0.5, 0, 1, 0, 0], mask: [1, 1, 1, 1, 1, 0]}
      - {object: pokeball, position: [0.3, 0.2]}               # robot free
      - {object: pokeball, position: [0.3, 0.2], robot: start}  # robot back at its start
      - {constraints: [tool_height, tool_down]}                 # named constraints of the file

* ``frame``: the frame at the ``pose`` ``[x, y, z, qx, qy, qz, qw]`` (in the world, or in
  the frame ``reference``) on the rows of ``mask`` (x y z rx ry rz, in the target frame;
  default all six);
* ``object``: the object (a model of kind ``object``) with its root at ``position``
  (``[x, y]`` or ``[x, y, z]``, world coordinates); ``robot`` is ``free`` (default: any
  configuration), ``start`` (the initial configuration's) or a configuration of the
  robots' joints (mapping joint -> value). Several objects at once:
  ``objects: {pokeball: [0.3, 0.2], cube: [0, 0.4]}``;
* ``constraints``: names of the file's ``constraints``, all to hold.

Each takes ``state``: a state name or a list of them (problems with a graph): the goal
configurations lie in one of these states. By default, any state, except for object goals:
the states in which no goal object is held (no constraint of the state relates the object
to a robot). Several goals mean any of them. A motion problem's path constraints hold at
its goals too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from foliation.constraints import ComparisonType, ImplicitConstraint, LockedJoint
from foliation.constraints.functions import Position
from foliation.errors import UnknownNameError, format_key_path
from foliation.goals import ConstraintGoal, GoalSet
from foliation.ik import PoseTarget
from foliation.problems.schema import Errors, Where
from foliation.problems.sections import ConstraintsGoal, ObjectGoal, PoseGoal

__all__ = ["GoalContext", "build_goal_sets"]


# -- building ---------------------------------------------------------------------------
def _robot_joints(robot, space) -> list:
    """The joints of the models of kind ``robot``."""
    kinds = {s.name: s.kind for s in robot.specs}
    return [ji for ji in space.joints if kinds.get(robot.model_of_joint(robot.joint_id(ji.name))) == "robot"]


def _object_root(robot, space, name: str, where: Where):
    """The root joint of object ``name``."""
    kinds = {s.name: s.kind for s in robot.specs}
    if name not in kinds:
        raise where.error(str(UnknownNameError("model", name, kinds)))
    if kinds[name] != "object":
        raise where.error(f"model {name!r} is of kind {kinds[name]}, not object")
    for ji in space.joints:
        if robot.model_of_joint(robot.joint_id(ji.name)) == name:
            return ji
    raise where.error(f"object {name!r} has no moving root joint (root_joint freeflyer or planar)")


def _states(graph, names, where: Where) -> list | None:
    if names is None:
        return None
    if graph is None:
        raise where.error("only a problem with a `graph` or a `factory` has states")
    items = [names] if isinstance(names, str) else list(names)
    out = []
    errors = Errors()
    for i, n in enumerate(items):
        with errors.at(where if isinstance(names, str) else where / i):
            out.append(graph.state(n))
    errors.raise_any()
    return out


def _holds(state, graph, robot_mask: np.ndarray, object_masks: Sequence[np.ndarray]) -> bool:
    """Whether a constraint of ``state`` relates one of the objects to a robot (a grasp)."""
    for c in list(state.constraints) + list(graph.global_constraints):
        v = c.variables if not isinstance(c, ImplicitConstraint) else c.function.variables
        if (v & robot_mask).any() and any((v & m).any() for m in object_masks):
            return True
    return False


class GoalContext:
    """What goal sets are built from: the problem's space, validity test, graph."""

    def __init__(self, robot, space, q_init, constraints: Mapping, validate=None, graph=None, motions=None,
                 path_constraints: Sequence = ()):
        self.robot, self.space, self.q_init = robot, space, q_init
        self.constraints = constraints
        self.validate = validate
        self.graph, self.motions = graph, motions
        self.path_constraints = list(path_constraints)
        self.robot_mask = np.zeros(space.nq, dtype=bool)
        self.robot_joints = _robot_joints(robot, space)
        for ji in self.robot_joints:
            self.robot_mask[ji.q_slice] = True

    def goal_set(self, cons: list, states: list | None, randomized: np.ndarray | None, name: str) -> GoalSet:
        space = self.space
        if self.graph is None:
            return ConstraintGoal(space, cons + self.path_constraints, self.validate, self.q_init, randomized,
                                  name=name)
        if states is None:
            states = [s for s in self.graph.states if not s.waypoint]
        return ConstraintGoal(space, cons, None, self.q_init, randomized, self.motions, states, name=name)


def _pose_goal(ctx: GoalContext, g: PoseGoal, w: Where) -> GoalSet:
    space = ctx.space
    for key, f in (("frame", g.frame), ("reference", g.reference)):
        if f is not None and f != "world" and not space.model.existFrame(f):
            raise (w / key).error(str(UnknownNameError("frame", f, [fr.name for fr in space.model.frames])))
    mask = tuple(g.mask) if g.mask is not None else (True,) * 6
    if not any(mask):
        raise (w / "mask").error("expected at least one row (1) in the mask")
    target = PoseTarget(g.frame, tuple(g.pose), mask, None if g.reference == "world" else g.reference)
    c = target.constraint(space, name=f"{_name(w)} pose of {g.frame}")
    return ctx.goal_set([c], _states(ctx.graph, g.state, w / "state"), None, _name(w))


def _object_goal(ctx: GoalContext, g: ObjectGoal, w: Where) -> GoalSet:
    space, robot = ctx.space, ctx.robot
    items: list[tuple[str, list[float], Where]] = []
    if g.object is not None:
        if g.position is None:
            raise (w / "position").error("expected the object's position [x, y] or [x, y, z]")
        items.append((g.object, list(g.position), w / "object"))
    elif g.position is not None:
        raise (w / "position").error("a position needs `object` (or use `objects: {name: position}`)")
    items += [(name, list(p), w / "objects" / name) for name, p in g.objects.items()]
    if not items:
        raise w.error("expected `object` and `position`, or `objects`")
    cons: list = []
    object_masks = []
    errors = Errors()
    for name, p, wi in items:
        with errors.at(wi):
            ji = _object_root(robot, space, name, wi)
            mask = np.zeros(space.nq, dtype=bool)
            mask[ji.q_slice] = True
            object_masks.append(mask)
            xyz = np.array(p + [0.0] * (3 - len(p)))
            f = Position(space, ji.name, offset1=pin.SE3(np.eye(3), xyz), mask=[True, True, len(p) == 3],
                         name=f"position of {name}")
            cons.append(ImplicitConstraint(f, ComparisonType.EQUAL_TO_ZERO, name=f"position of {name}"))
    errors.raise_any()
    randomized = None
    if g.robot == "free":
        randomized = ctx.robot_mask.copy()
    else:
        values = ctx.q_init if isinstance(g.robot, str) else _robot_configuration(ctx, g.robot, w / "robot")
        for ji in ctx.robot_joints:
            lock = LockedJoint(space, ji.name, values[ji.q_slice])
            cons.append(ImplicitConstraint(lock, ComparisonType.EQUAL_TO_ZERO, name=f"{ji.name} at goal"))
    states = _states(ctx.graph, g.state, w / "state")
    if states is None and ctx.graph is not None:
        states = [s for s in ctx.graph.states
                  if not s.waypoint and not _holds(s, ctx.graph, ctx.robot_mask, object_masks)]
        if not states:
            raise w.error("every state of the graph holds the goal's object(s): give `state`")
    return ctx.goal_set(cons, states, randomized, _name(w))


def _robot_configuration(ctx: GoalContext, value: Mapping, w: Where) -> np.ndarray:
    q = ctx.q_init.copy()
    robot_names = {ji.name for ji in ctx.robot_joints}
    errors = Errors()
    for joint, v in value.items():
        with errors.at(w / joint):
            if joint not in robot_names:
                raise (w / joint).error(str(UnknownNameError("robot joint", joint, sorted(robot_names))))
            ji = ctx.space.joint(joint)
            arr = np.atleast_1d(np.asarray(v, dtype=float))
            if arr.shape != (ji.nq,):
                raise (w / joint).error(f"joint {joint} ({ji.type}) takes {ji.nq} number(s), got {len(arr)}")
            q[ji.q_slice] = arr
    errors.raise_any()
    msg = ctx.space.bounds_violation(q)
    if msg is not None:
        raise w.error(f"the robot configuration is out of bounds: {msg}")
    return q


def _constraints_goal(ctx: GoalContext, g: ConstraintsGoal, w: Where) -> GoalSet:
    from foliation.problems.constraints_spec import constraint_refs

    cons = constraint_refs(ctx.constraints, g.constraints, w / "constraints")
    for c in cons:
        if not getattr(c, "constant_rhs", True):
            raise (w / "constraints").error(f"constraint {c.name!r} has a parameterizable right-hand side "
                                            "(constant_rhs: false): a goal needs constant ones")
    return ctx.goal_set(cons, _states(ctx.graph, g.state, w / "state"), None, _name(w))


def _name(w: Where) -> str:
    return format_key_path(w.key_path)


def build_goal_sets(ctx: GoalContext, goals: Sequence[tuple[int, Any]], where: Where) -> list[GoalSet]:
    """The goal sets of the ``goals`` entries that are sections (``(index, section)``;
    ``where``: the ``goals`` key); every error at once."""
    out: list[GoalSet] = []
    errors = Errors()
    for i, g in goals:
        w = where / i
        with errors.at(w):
            if isinstance(g, PoseGoal):
                out.append(_pose_goal(ctx, g, w))
            elif isinstance(g, ObjectGoal):
                out.append(_object_goal(ctx, g, w))
            else:
                out.append(_constraints_goal(ctx, g, w))
    errors.raise_any()
    return out
