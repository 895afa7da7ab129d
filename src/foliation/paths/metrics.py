"""A common metric of paths: what the robots and the objects travel, in their own units.

A path's own length (:attr:`~foliation.paths.path.Path.length`) is the weighted distance
of its configuration space; it depends on the weights, and another library's paths are
measured in its own. :func:`path_metrics` measures a path by what a user sees, the same
way whoever planned it:

* **robot joint-space length**, per model of kind ``robot``: the summed absolute
  tangent motion of the model's joints between consecutive configurations, unweighted
  (radians for revolute joints, metres for prismatic ones and translations);
* **object travel**, per model of kind ``object``: the distance travelled by the root
  joint of the object (the sum of the translations of its world pose between
  consecutive configurations, metres) and its rotation (the sum of the angles of the
  relative rotations, radians);
* **changes of state**: the number of consecutive configurations (or segments) whose
  states differ (a grasp made, an object put down), when states are given.

Given the waypoints of a path of straight pieces (the form path files store), the robot
length is exact: along a straight piece every tangent coordinate moves monotonically.
The object travel sums chords between the configurations given, which is exact when the
object moves in straight lines and, on the chords of a projected curve, short of the
curve by a second-order term. Given dense samples (4001 evenly spaced parameters in the
benchmarks), both converge to the length of the curve.

Example:
    >>> m = path_metrics(robot, space, [q0, q1])  # doctest: +SKIP
    >>> m.robot_length["ur5"], m.object_translation["pokeball"]  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace
from foliation.model.composite import CompositeRobot

__all__ = ["PathMetrics", "path_metrics", "state_changes", "path_configurations", "coordinate_order",
           "sample_states"]


@dataclass(frozen=True)
class PathMetrics:
    """The common metric of one path (module docstring).

    Attributes:
        robot_length: per robot model name, its joint-space length (rad, m; unweighted).
        object_translation: per object model name, the distance its root travels (m).
        object_rotation: per object model name, the angle its root turns through (rad).
        state_changes: changes of state along the path (``None`` when no states were given).
    """

    robot_length: dict[str, float]
    object_translation: dict[str, float]
    object_rotation: dict[str, float]
    state_changes: int | None = None

    @property
    def robot_length_total(self) -> float:
        """The joint-space length of every robot, summed (rad, m)."""
        return float(sum(self.robot_length.values()))

    def as_dict(self) -> dict:
        """The figures as a JSON-ready dict (the ``stats.metrics`` of a path file)."""
        out: dict = {"robot_joint_length": dict(self.robot_length),
                     "robot_joint_length_total": self.robot_length_total,
                     "object_translation_m": dict(self.object_translation),
                     "object_rotation_rad": dict(self.object_rotation)}
        if self.state_changes is not None:
            out["state_changes"] = self.state_changes
        return out


def state_changes(states: Sequence[str | None]) -> int:
    """How many times consecutive entries of ``states`` differ (``None`` entries, no
    state, are skipped).

    >>> state_changes(["placement", "placement", "grasp", "grasp", "placement"])
    2
    """
    known = [s for s in states if s is not None]
    return sum(a != b for a, b in pairwise(known))


def _model_joints(robot: CompositeRobot, space: ConfigurationSpace, kind: str) -> dict[str, list]:
    """Per model of ``kind``, its joints (:class:`JointInfo`), in configuration order."""
    kinds = {s.name: s.kind for s in robot.specs}
    out: dict[str, list] = {s.name: [] for s in robot.specs if s.kind == kind}
    for ji in space.joints:
        owner = robot.model_of_joint(ji.id)
        if kinds.get(owner) == kind:
            out[owner].append(ji)
    return out


def path_metrics(robot: CompositeRobot, space: ConfigurationSpace, configurations,
                 states: Sequence[str | None] | None = None) -> PathMetrics:
    """The common metric of the path through ``configurations`` (module docstring).

    Args:
        robot: the composite robot (which models are robots and objects).
        space: its configuration space.
        configurations: the path's configurations in order, shape ``(n, nq)`` (the
            waypoints of a path of straight pieces, or dense samples of any path).
        states: optional state of each configuration or of each segment of the path,
            in order; their changes are counted.

    Returns:
        the figures, per robot and per object model.
    """
    qs = np.asarray(configurations, dtype=float).reshape(-1, space.nq)
    robots = _model_joints(robot, space, "robot")
    objects = _model_joints(robot, space, "object")
    n_robot = {name: 0.0 for name in robots}
    for a, b in pairwise(qs):
        d = np.abs(space.difference(a, b))
        for name, joints in robots.items():
            n_robot[name] += float(sum(d[ji.v_slice].sum() for ji in joints))
    trans = {name: 0.0 for name in objects}
    rot = {name: 0.0 for name in objects}
    roots = {name: joints[0].id for name, joints in objects.items() if joints}
    if roots and len(qs) > 1:
        model = space.model
        data = model.createData()
        prev: dict[str, pin.SE3] = {}
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            for name, jid in roots.items():
                T = pin.SE3(data.oMi[jid])  # a copy: the next call overwrites data
                if k > 0:
                    P = prev[name]
                    trans[name] += float(np.linalg.norm(T.translation - P.translation))
                    rot[name] += float(np.linalg.norm(pin.log3(P.rotation.T @ T.rotation)))
                prev[name] = T
    return PathMetrics(n_robot, trans, rot, None if states is None else state_changes(states))


def path_configurations(path) -> np.ndarray:
    """The waypoints of a path of straight pieces, shape ``(n, nq)``: the start of the
    first piece and the end of each (a single path: its two ends)."""
    pieces = path.paths if hasattr(path, "paths") else [path]
    flat: list = []
    stack = list(pieces)
    while stack:  # nested path vectors (segments of pieces) flattened in order
        p = stack.pop(0)
        if hasattr(p, "paths"):
            stack[:0] = list(p.paths)
        else:
            flat.append(p)
    if not flat:
        return np.empty((0, 0))
    return np.array([flat[0].initial] + [p.end for p in flat])


def coordinate_order(space: ConfigurationSpace, names: Sequence[str]) -> list[int]:
    """Indices into ``names`` (``joint`` or ``joint[i]`` per coordinate, as sample files
    name them) of the space's configuration coordinates, in the space's order.

    Raises:
        KeyError: a coordinate of the space is not among ``names``.
    """
    where = {n: i for i, n in enumerate(names)}
    order = []
    for j in space.joints:
        for i in range(j.nq):
            key = j.name if j.nq == 1 else f"{j.name}[{i}]"
            if key not in where:
                raise KeyError(f"coordinate {key!r} not among the samples' coordinates "
                               f"({', '.join(list(names)[:3])}, ...)")
            order.append(where[key])
    return order


def sample_states(graph, qs) -> list[str | None]:
    """The name of the state of each configuration of ``qs`` in a constraint graph
    (``None`` where no state holds)."""
    from foliation.errors import FoliationError

    states: list[str | None] = []
    for q in qs:
        try:
            states.append(graph.state_of(q).name)
        except FoliationError:
            states.append(None)
    return states
