"""``foliation export``: a trajectory file as a joint trajectory for other tools
(:mod:`foliation.optimization.joint_trajectory`): ROS 2 YAML, MCAP, CSV or npz.

The format is ``--format``, or the suffix of ``--output`` (``.yaml``/``.yml``, ``.mcap``,
``.csv``, ``.npz``); without ``--output``, the file is the trajectory's name with the
format's suffix. Outputs are written as ``solve --output`` writes (atomically; a regular
file is replaced, anything else refused unless ``--force``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from foliation.cli.common import EXIT_OK, check_output, write_output
from foliation.errors import FoliationError

__all__ = ["add_parser", "run"]

_FORMATS = ("ros2-yaml", "mcap", "csv", "npz")  # JOINT_TRAJECTORY_FORMATS, without importing numpy


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("export", help="export a trajectory file as a joint trajectory (ROS 2 YAML, "
                                      "MCAP, CSV, npz)")
    p.add_argument("trajectory", help="trajectory file (.json or .csv) from `solve --trajectory`")
    p.add_argument("--format", "-f", choices=_FORMATS,
                   help="ros2-yaml: a trajectory_msgs/msg/JointTrajectory message; mcap: that message "
                        "and sensor_msgs/msg/JointState samples, JSON encoded (extra export); csv: t "
                        "and one column of positions per joint; npz: numpy arrays (default: from the "
                        "suffix of --output)")
    p.add_argument("--output", "-o", help="file to write (default: the trajectory's name with the "
                                          "format's suffix)")
    p.add_argument("--force", action="store_true",
                   help="write through a symbolic link (to its target), into a FIFO or a device")
    p.add_argument("--frame-id", default="world", help="header.frame_id of the messages (default world)")
    p.add_argument("--topic", default="/joint_trajectory",
                   help="MCAP topic of the JointTrajectory message (default /joint_trajectory)")
    return p


def _target(args) -> tuple[str, str]:
    """(format, output file) from the arguments."""
    from foliation.optimization.joint_trajectory import FORMAT_SUFFIXES, format_of

    fmt = args.format or (format_of(args.output) if args.output else None)
    if fmt is None:
        given = f"the suffix of {args.output!r} names none" if args.output else "no --output"
        raise FoliationError(f"give --format ({', '.join(_FORMATS)}): {given}")
    out = args.output or str(Path(args.trajectory).with_suffix(FORMAT_SUFFIXES[fmt]))
    if Path(out).resolve() == Path(args.trajectory).resolve():
        raise FoliationError(f"the output {out!r} is the trajectory file itself; give --output")
    return fmt, out


def run(args) -> int:
    fmt, out = _target(args)
    check_output(out, "output file", args.force)
    from foliation.optimization.joint_trajectory import export_trajectory
    from foliation.optimization.trajectory import read_trajectory

    traj = read_trajectory(args.trajectory)
    written = []
    write_output(out, "output file", args.force,
                 lambda p: written.append(export_trajectory(traj, p, fmt, frame_id=args.frame_id,
                                                            topic=args.topic)))
    jt = written[0]
    left = f"; left out (several degrees of freedom): {', '.join(jt.skipped)}" if jt.skipped else ""
    print(f"{out}: {fmt}, {len(jt.joint_names)} joints, {len(jt.t)} samples, "
          f"{traj.duration:.3f} s{left}")
    return EXIT_OK
