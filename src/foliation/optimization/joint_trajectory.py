"""Joint trajectories: a timed trajectory as a robot controller takes it, and its formats.

A :class:`~foliation.optimization.trajectory.Trajectory` holds configurations of the whole
configuration space: every robot joint, and the free-flyer of every object, in the
coordinates of the space (a continuous joint as (cos, sin), a free-flyer as x, y, z and a
quaternion). A controller takes one position, velocity and acceleration per joint, as a
ROS 2 ``trajectory_msgs/msg/JointTrajectory`` does. :func:`joint_trajectory` keeps the
joints of one degree of freedom, with their names as in the composite robot
(``ur5/shoulder_pan_joint``):

* revolute and prismatic joints: their coordinate (rad, m), velocity and acceleration;
* continuous joints (``nq = 2``, ``nv = 1``): the angle ``atan2(sin, cos)``, unwrapped
  over time (no jump of 2 pi where the joint passes pi), and its velocity and acceleration;
* joints of several degrees of freedom (free-flyer, planar, spherical) are left out and
  listed in :attr:`JointTrajectory.skipped`: the root joints of objects, which no
  controller drives (their motion follows from the grasps), and the floating or planar
  base of a mobile robot, which a JointTrajectory cannot carry either. The trajectory
  file (JSON) and the ``npz`` export keep every coordinate.

A trajectory file does not record which model a joint belongs to: a one-degree-of-freedom
joint of an articulated object would be exported with the robot's.

Formats (:data:`JOINT_TRAJECTORY_FORMATS`), each written atomically
(:func:`foliation.fileio.write_bytes_atomic`) by :func:`export_trajectory`:

* ``ros2-yaml``: the JointTrajectory message as YAML, as ``ros2 topic pub TOPIC
  trajectory_msgs/msg/JointTrajectory "$(cat FILE)"`` and rosbag tools read it
  (:func:`ros2_message`; ``header.stamp`` zero: start on receipt);
* ``mcap``: an MCAP file (package ``mcap``, extra ``export``) with the JointTrajectory on
  :data:`DEFAULT_TOPIC` (log time 0) and one ``sensor_msgs/msg/JointState`` per sample on
  ``/joint_states`` (log time ``t``), JSON encoded with JSON Schemas, as Foxglove reads
  them;
* ``csv``: header ``t`` and the joint names, one row per sample (positions only; the
  trajectory CSV of ``solve --trajectory x.csv`` has every coordinate and velocity);
  :func:`read_joint_csv` reads it back for ``foliation check``;
* ``npz``: numpy arrays ``t`` (n,), ``q``, ``v``, ``a`` (n, J), ``joint_names`` (J,), and
  the whole configuration: ``configuration`` (n, nq), ``velocity`` and ``acceleration``
  (n, nv), ``q_names`` and ``v_names`` (coordinate names), ``skipped_joints``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from foliation.errors import MissingExtraError, PathFileError, close_matches
from foliation.fileio import write_bytes_atomic
from foliation.optimization.trajectory import MAX_TRAJECTORY_SAMPLES, Trajectory, coordinate_names

__all__ = [
    "JOINT_TRAJECTORY_FORMATS", "FORMAT_SUFFIXES", "DEFAULT_TOPIC", "JOINT_STATES_TOPIC",
    "JointTrajectory", "JointCsv", "JointCsvError", "joint_trajectory", "ros2_message",
    "ros2_yaml", "mcap_bytes", "joint_csv", "npz_bytes", "export_trajectory", "format_of",
    "read_joint_csv", "JOINT_TRAJECTORY_SCHEMA", "JOINT_STATE_SCHEMA",
]

JOINT_TRAJECTORY_FORMATS = ("ros2-yaml", "mcap", "csv", "npz")
"""Formats of :func:`export_trajectory`."""
FORMAT_SUFFIXES = {"ros2-yaml": ".yaml", "mcap": ".mcap", "csv": ".csv", "npz": ".npz"}
"""The file name suffix of each format (``.yml`` is also read as ``ros2-yaml``)."""
DEFAULT_TOPIC = "/joint_trajectory"
"""Topic of the JointTrajectory message in MCAP files."""
JOINT_STATES_TOPIC = "/joint_states"
"""Topic of the per-sample JointState messages in MCAP files."""

_ONE_DOF = ("revolute", "prismatic", None)  # None: a 1-coordinate joint read from a CSV


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """The joint-level view of a trajectory (see the module docstring).

    Attributes:
        joint_names: names of the joints kept, ``J`` of them, in configuration order.
        t: sample times (s), shape ``(n,)``.
        positions: shape ``(n, J)`` (rad, m; continuous joints unwrapped).
        velocities: shape ``(n, J)`` (rad/s, m/s).
        accelerations: shape ``(n, J)`` (rad/s^2, m/s^2).
        skipped: names of the joints left out (several degrees of freedom).
    """

    joint_names: tuple[str, ...]
    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    skipped: tuple[str, ...] = ()


def _columns(layout: Sequence[dict]) -> tuple[list[tuple[str, str | None, int, int]], list[dict]]:
    """``(name, type, q_offset, v_offset)`` of each 1-dof joint, and the joints left out."""
    kept, skipped, v_off = [], [], 0
    for j in layout:
        kind, nq, nv = j.get("type"), j["nq"], j["nv"]
        if (nq, nv) == (1, 1) and kind in _ONE_DOF:
            kept.append((j["name"], kind, j["q_offset"], v_off))
        elif (nq, nv) == (2, 1) and kind in ("continuous", None):
            kept.append((j["name"], "continuous", j["q_offset"], v_off))
        else:
            skipped.append(j)
        v_off += nv
    return kept, skipped


def joint_trajectory(traj: Trajectory) -> JointTrajectory:
    """The joints of one degree of freedom of ``traj`` (module docstring).

    Raises:
        PathFileError: the trajectory has no joint of one degree of freedom (a robot on a
            free-flyer base alone, objects alone): there is nothing to export.
    """
    kept, skipped = _columns(traj.layout)
    if not kept:
        names = ", ".join(f"{j['name']} ({j.get('type') or 'nq=' + str(j['nq'])})" for j in skipped)
        raise PathFileError(f"the trajectory has no joint of one degree of freedom to export (a joint "
                            f"trajectory holds revolute, prismatic and continuous joints; left out: "
                            f"{names})")
    n = len(traj.t)
    pos = np.empty((n, len(kept)))
    for c, (_, kind, qo, _) in enumerate(kept):
        if kind == "continuous":
            pos[:, c] = np.unwrap(np.arctan2(traj.q[:, qo + 1], traj.q[:, qo])) if n else []
        else:
            pos[:, c] = traj.q[:, qo]
    vi = [vo for *_, vo in kept]
    return JointTrajectory(tuple(k[0] for k in kept), np.array(traj.t, dtype=float), pos,
                           np.array(traj.v[:, vi], dtype=float), np.array(traj.a[:, vi], dtype=float),
                           tuple(j["name"] for j in skipped))


# -- ROS 2 messages -----------------------------------------------------------------------

def _duration(t: float) -> dict[str, int]:
    """``builtin_interfaces/msg/Duration`` of ``t`` seconds (``t >= 0``), to the nanosecond."""
    ns = round(float(t) * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _floats(a) -> list[float]:
    return [float(x) + 0.0 for x in a]  # + 0.0: -0.0 (a velocity at rest) written as 0.0


def ros2_message(jt: JointTrajectory, frame_id: str = "world") -> dict[str, Any]:
    """The ``trajectory_msgs/msg/JointTrajectory`` message of ``jt`` as a dict of its fields.

    ``header.stamp`` is zero (the message's convention for "start when received"), each
    point's ``time_from_start`` is its sample time, ``effort`` is empty.
    """
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id},
        "joint_names": list(jt.joint_names),
        "points": [{"positions": _floats(jt.positions[k]), "velocities": _floats(jt.velocities[k]),
                    "accelerations": _floats(jt.accelerations[k]), "effort": [],
                    "time_from_start": _duration(jt.t[k])} for k in range(len(jt.t))],
    }


def ros2_yaml(jt: JointTrajectory, frame_id: str = "world") -> str:
    """:func:`ros2_message` as YAML (lists of numbers in flow style; floats as YAML 1.1
    reads them, ``1.0e-05`` rather than ``1e-05``, so that PyYAML, which ROS 2 tools use,
    reads numbers back as numbers)."""
    import yaml

    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    return yaml.dump(ros2_message(jt, frame_id), Dumper=dumper, default_flow_style=None,
                     sort_keys=False, width=1 << 16)


_DURATION = {"type": "object", "properties": {"sec": {"type": "integer"}, "nanosec": {"type": "integer"}}}
_TIME = _DURATION
_HEADER = {"type": "object", "properties": {"stamp": _TIME, "frame_id": {"type": "string"}}}
_NUMBERS = {"type": "array", "items": {"type": "number"}}

JOINT_TRAJECTORY_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "trajectory_msgs/msg/JointTrajectory", "type": "object",
    "properties": {
        "header": _HEADER,
        "joint_names": {"type": "array", "items": {"type": "string"}},
        "points": {"type": "array", "items": {
            "type": "object",
            "properties": {"positions": _NUMBERS, "velocities": _NUMBERS, "accelerations": _NUMBERS,
                           "effort": _NUMBERS, "time_from_start": _DURATION}}},
    },
}
"""JSON Schema of the JointTrajectory messages of MCAP files."""

JOINT_STATE_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "sensor_msgs/msg/JointState", "type": "object",
    "properties": {"header": _HEADER, "name": {"type": "array", "items": {"type": "string"}},
                   "position": _NUMBERS, "velocity": _NUMBERS, "effort": _NUMBERS},
}
"""JSON Schema of the JointState messages of MCAP files."""


def mcap_bytes(jt: JointTrajectory, topic: str = DEFAULT_TOPIC, frame_id: str = "world") -> bytes:
    """An MCAP file: the JointTrajectory message on ``topic`` (log time 0) and one
    ``sensor_msgs/msg/JointState`` per sample on :data:`JOINT_STATES_TOPIC` (log and
    header time ``t``), JSON encoded, with JSON Schemas named after the ROS 2 types.

    Raises:
        MissingExtraError: the ``mcap`` package is not installed (extra ``export``).
    """
    try:
        from mcap.writer import Writer
    except ImportError:
        raise MissingExtraError("mcap", "export") from None
    buf = io.BytesIO()
    w = Writer(buf)
    w.start(profile="", library="foliation")
    sid = w.register_schema("trajectory_msgs/msg/JointTrajectory", "jsonschema",
                            json.dumps(JOINT_TRAJECTORY_SCHEMA).encode())
    cid = w.register_channel(topic, "json", sid)
    w.add_message(cid, log_time=0, publish_time=0, sequence=0,
                  data=json.dumps(ros2_message(jt, frame_id), allow_nan=False).encode())
    sid = w.register_schema("sensor_msgs/msg/JointState", "jsonschema",
                            json.dumps(JOINT_STATE_SCHEMA).encode())
    cid = w.register_channel(JOINT_STATES_TOPIC, "json", sid)
    names = list(jt.joint_names)
    for k in range(len(jt.t)):
        d = _duration(jt.t[k])
        ns = d["sec"] * 1_000_000_000 + d["nanosec"]
        msg = {"header": {"stamp": d, "frame_id": frame_id}, "name": names,
               "position": _floats(jt.positions[k]), "velocity": _floats(jt.velocities[k]), "effort": []}
        w.add_message(cid, log_time=ns, publish_time=ns, sequence=k,
                      data=json.dumps(msg, allow_nan=False).encode())
    w.finish()
    return buf.getvalue()


# -- CSV and npz --------------------------------------------------------------------------

def joint_csv(jt: JointTrajectory) -> str:
    """CSV text: header ``t`` and the joint names, one row of positions per sample
    (floats written with ``repr``: reading gives the same numbers back)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["t", *jt.joint_names])
    for k in range(len(jt.t)):
        w.writerow([repr(float(jt.t[k])), *(repr(float(x)) for x in jt.positions[k])])
    return out.getvalue()


def npz_bytes(traj: Trajectory, jt: JointTrajectory | None = None) -> bytes:
    """A numpy ``.npz`` archive (module docstring; no pickled objects: names are unicode
    arrays, ``np.load`` reads them without ``allow_pickle``)."""
    jt = joint_trajectory(traj) if jt is None else jt
    qn, vn = traj.names
    buf = io.BytesIO()
    np.savez(buf, t=jt.t, q=jt.positions, v=jt.velocities, a=jt.accelerations,
             joint_names=np.array(jt.joint_names, dtype=str),
             configuration=np.asarray(traj.q, dtype=float), velocity=np.asarray(traj.v, dtype=float),
             acceleration=np.asarray(traj.a, dtype=float), q_names=np.array(qn, dtype=str),
             v_names=np.array(vn, dtype=str), skipped_joints=np.array(jt.skipped, dtype=str))
    return buf.getvalue()


def format_of(path: str | os.PathLike) -> str | None:
    """The format a file name's suffix names (:data:`FORMAT_SUFFIXES`), or ``None``."""
    suffix = Path(path).suffix.lower()
    if suffix == ".yml":
        return "ros2-yaml"
    return next((f for f, s in FORMAT_SUFFIXES.items() if s == suffix), None)


def export_trajectory(traj: Trajectory, path: str | os.PathLike, fmt: str, *, frame_id: str = "world",
                      topic: str = DEFAULT_TOPIC) -> JointTrajectory:
    """Write ``traj`` to ``path`` in format ``fmt`` (one of :data:`JOINT_TRAJECTORY_FORMATS`)
    atomically: the file is the old one or the complete new one. Returns what was written.

    Raises:
        ValueError: unknown format.
        PathFileError: no joint of one degree of freedom to export.
        MissingExtraError: ``mcap`` without the package ``mcap`` (extra ``export``).
        OSError: the file cannot be written (:class:`foliation.fileio.OutputError`).
    """
    if fmt not in JOINT_TRAJECTORY_FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; formats: {', '.join(JOINT_TRAJECTORY_FORMATS)}")
    jt = joint_trajectory(traj)
    if fmt == "ros2-yaml":
        data = ros2_yaml(jt, frame_id).encode()
    elif fmt == "mcap":
        data = mcap_bytes(jt, topic, frame_id)
    elif fmt == "csv":
        data = joint_csv(jt).encode()
    else:
        data = npz_bytes(traj, jt)
    write_bytes_atomic(Path(path), data)
    return jt


# -- reading a joint CSV ------------------------------------------------------------------

class JointCsvError(PathFileError):
    """A joint CSV that cannot be read as configurations.

    Attributes:
        line_number: line of the file (1: the header), ``None`` for the whole file.
        column: the column's header (or its number, from 1, when it has none), ``None``
            for a whole line.
    """

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 column: str | int | None = None):
        self.line_number = line
        self.column = column
        super().__init__(message, file=file)

    @property
    def where(self) -> str:
        """``line 3, column 'ur5/elbow_joint'`` (empty for the whole file)."""
        out = []
        if self.line_number is not None:
            out.append(f"line {self.line_number}")
        if self.column is not None:
            out.append(f"column {self.column!r}" if isinstance(self.column, str) else f"column {self.column}")
        return ", ".join(out)

    def line(self) -> str:
        """``file: line 3, column 't': message``."""
        return ": ".join(x for x in (self.file, self.where, self.message) if x)


@dataclass(frozen=True, eq=False)
class JointCsv:
    """Configurations read from a joint CSV.

    Attributes:
        t: times (s), shape ``(n,)``, strictly increasing.
        q: configurations, shape ``(n, nq)``, in the layout's order.
        lines: the line of the file of each row, shape ``(n,)``.
    """

    t: np.ndarray
    q: np.ndarray
    lines: np.ndarray


def _csv_targets(layout: Sequence[dict]) -> dict[str, tuple[str, int]]:
    """Accepted column -> (kind, q index): ``value`` (revolute, prismatic), ``angle`` (a
    continuous joint: its angle), ``coordinate`` (one coordinate of a joint of several
    degrees of freedom, named as in trajectory files: ``base/root_joint.qx``)."""
    kept, skipped = _columns(layout)
    out = {name: ("angle" if kind == "continuous" else "value", qo) for name, kind, qo, _ in kept}
    qn, _ = coordinate_names(skipped)
    offsets = [j["q_offset"] + i for j in skipped for i in range(j["nq"])]
    out.update({name: ("coordinate", o) for name, o in zip(qn, offsets, strict=True)})
    return out


def read_joint_csv(text: str, layout: Sequence[dict], source: str = "joint CSV") -> JointCsv:
    """Configurations of ``layout`` (as in path files) from a CSV written by :func:`joint_csv`.

    The header is ``t`` and one column per joint of one degree of freedom (a continuous
    joint's column is its angle), in any order; joints of several degrees of freedom take
    one column per coordinate, named as in trajectory files (``base/root_joint.x``, ...,
    ``.qw``). Every joint of the layout needs its columns. Blank lines are skipped.

    Raises:
        JointCsvError: naming the file, the line and the column: an unknown or repeated
            column (with close matches), a missing joint, a row of the wrong length, a
            value that is not a finite number, times that do not increase, fewer than 2 rows.
    """
    rows = csv.reader(io.StringIO(text))
    head = next(rows, None)
    if not head or not any(h.strip() for h in head):
        raise JointCsvError("empty file: expected a header `t,JOINT,...`", source, 1)
    head = [h.strip() for h in head]
    if head[0] != "t":
        raise JointCsvError(f"the first column must be the time 't', got {head[0]!r}", source, 1, 1)
    targets = _csv_targets(layout)
    seen: set[str] = set()
    for c, name in enumerate(head[1:], start=2):
        if name in seen:
            raise JointCsvError("column repeated", source, 1, name)
        if name not in targets:
            near = close_matches(name, targets)
            hint = f"; did you mean {', '.join(repr(x) for x in near)}?" if near else ""
            raise JointCsvError(f"unknown column (not a joint of the problem){hint}", source, 1,
                                name or c)
        seen.add(name)
    missing = [x for x in targets if x not in seen]
    if missing:
        raise JointCsvError(f"no column for {', '.join(missing)} (every joint of the problem needs "
                            f"one)", source, 1)
    nq = sum(j["nq"] for j in layout)
    ts: list[float] = []
    qs: list[np.ndarray] = []
    lines: list[int] = []
    for row in rows:
        line = rows.line_num
        if not any(x.strip() for x in row):
            continue
        if len(row) != len(head):
            raise JointCsvError(f"{len(row)} values, expected {len(head)} (one per column of the "
                                f"header)", source, line)
        vals = []
        for name, x in zip(head, row, strict=True):
            try:
                v = float(x)
            except ValueError:
                raise JointCsvError(f"not a number: {x.strip()!r}", source, line, name) from None
            if not math.isfinite(v):
                raise JointCsvError(f"{x.strip()!r} is not a finite number", source, line, name)
            vals.append(v)
        if ts and not vals[0] > ts[-1]:
            raise JointCsvError(f"time {vals[0]!r} does not increase (previous row: {ts[-1]!r})",
                                source, line, "t")
        q = np.zeros(nq)
        for name, v in zip(head[1:], vals[1:], strict=True):
            kind, o = targets[name]
            if kind == "angle":
                q[o], q[o + 1] = math.cos(v), math.sin(v)
            else:
                q[o] = v
        ts.append(vals[0])
        qs.append(q)
        if len(ts) > MAX_TRAJECTORY_SAMPLES:
            raise JointCsvError(f"more than {MAX_TRAJECTORY_SAMPLES} rows", source, line)
        lines.append(line)
    if len(ts) < 2:
        raise JointCsvError(f"{len(ts)} rows: a path needs at least 2", source)
    return JointCsv(np.array(ts), np.array(qs), np.array(lines, dtype=int))
