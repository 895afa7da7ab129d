"""``foliation ik``: configurations of a problem that put a frame at a pose.

Valid configurations only (within the bounds, collision free, in ``--state`` for a
manipulation problem), found by :func:`foliation.ik.solve_ik` from the problem's initial
configuration (``--no-from-initial``: random restarts only) and ``--restarts`` random
starts. Prints the configurations (joint names and values) and their frame error; ``-o``
also writes them to a YAML or JSON file (by extension) whose ``goals`` entries can be
pasted into a problem file. Exit 0 when at least one is found, 1 when none (with the
reason), 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from foliation.cli.common import EXIT_FAILED, EXIT_OK, check_output, interrupts, number, write_output
from foliation.errors import FoliationError, UnknownNameError

if TYPE_CHECKING:
    import numpy as np

__all__ = ["add_parser", "run", "QUATERNION_TOLERANCE"]

log = logging.getLogger("foliation")

QUATERNION_TOLERANCE = 1e-3
"""A ``--pose`` quaternion whose norm is within this of 1 is normalized (numbers rounded
to 4 digits); further from 1 it is refused."""

MAX_SEED = 2 ** 63


def add_parser(sub) -> argparse.ArgumentParser:
    s = sub.add_parser("ik", help="configurations that put a frame at a pose (inverse kinematics)")
    s.add_argument("problem", help="problem file (YAML) or bundled example name")
    s.add_argument("--frame", required=True, help="the frame to place, e.g. ur5/tool0")
    s.add_argument("--pose", required=True, nargs=7, type=number(float),
                   metavar=("X", "Y", "Z", "QX", "QY", "QZ", "QW"),
                   help="target pose of the frame in the reference: position (m) and unit quaternion")
    s.add_argument("--mask", nargs=6, type=_bit, metavar=("X", "Y", "Z", "RX", "RY", "RZ"),
                   default=[True] * 6,
                   help="rows that must hold, 0 or 1 each, in the target frame (default 1 1 1 1 1 1; "
                   "1 1 1 0 0 0: position only)")
    s.add_argument("--reference", help="frame the pose is expressed in (default: the world)")
    s.add_argument("--solutions", type=number(int, at_least=1, at_most=1000), default=1,
                   help="distinct configurations wanted, at most (default 1)")
    s.add_argument("--restarts", type=number(int, at_least=0, at_most=100000), default=None,
                   help="random starts after the initial configuration (default 20)")
    s.add_argument("--seed", type=number(int, at_least=0, below=MAX_SEED), default=0,
                   help="random seed, an integer in [0, 2**63) (default 0)")
    s.add_argument("--state", help="manipulation problem: the state the configurations lie in")
    s.add_argument("--from-initial", action=argparse.BooleanOptionalAction, default=True,
                   help="try the problem's initial configuration first and keep its other "
                   "coordinates (objects, other robots) (default: yes)")
    s.add_argument("--output", "-o", help="also write the solutions to this file (.yaml, .yml or .json)")
    s.add_argument("--force", action="store_true",
                   help="write through a symbolic link (to its target), into a FIFO or a device")
    s.add_argument("--json", action="store_true", help="print the result as JSON instead of text")
    return s


def _bit(s: str) -> bool:
    if s in ("0", "1"):
        return s == "1"
    raise argparse.ArgumentTypeError(f"expected 0 or 1, got {s!r}")


def run(args) -> int:
    with interrupts():
        return _run(args)


def _target(args, space):
    """The :class:`~foliation.ik.PoseTarget` of the flags; bad input raises
    :class:`FoliationError` naming the flag."""
    from foliation.ik import PoseTarget

    for flag, name in (("--frame", args.frame), ("--reference", args.reference)):
        if name is not None and name != "world" and not space.model.existFrame(name):
            exc = UnknownNameError("frame", name, [f.name for f in space.model.frames])
            raise FoliationError(f"{flag}: {exc}")
    import numpy as np

    pose = np.array(args.pose, dtype=float)
    n = float(np.linalg.norm(pose[3:]))
    if not abs(n - 1.0) <= QUATERNION_TOLERANCE:
        raise FoliationError(f"--pose: the quaternion (qx qy qz qw) {' '.join(f'{v:g}' for v in pose[3:])} "
                             f"has norm {n:.6g}; expected a unit quaternion (norm 1 within "
                             f"{QUATERNION_TOLERANCE:g})")
    pose[3:] /= n
    if not any(args.mask):
        raise FoliationError("--mask: at least one row must be 1")
    return PoseTarget(args.frame, tuple(pose), tuple(args.mask), args.reference)


def _run(args) -> int:
    import numpy as np

    from foliation.ik import DEFAULT_RESTARTS, solve_ik
    from foliation.problems.problem import load_problem, resolve_problem

    check_output(args.output, "output file", args.force)
    if args.output and Path(args.output).suffix.lower() not in (".yaml", ".yml", ".json"):
        raise FoliationError(f"--output {args.output!r}: expected a .yaml, .yml or .json file")
    spec = load_problem(resolve_problem(args.problem))
    problem = spec.build()
    target = _target(args, problem.space)
    if args.state is not None and getattr(problem, "graph", None) is None:
        raise FoliationError(f"--state {args.state!r}: problem {spec.name!r} has no states "
                             "(not a manipulation problem)")
    if args.state is not None:
        try:
            problem.graph.state(args.state)
        except UnknownNameError as exc:
            raise FoliationError(f"--state: {exc}") from None
    restarts = DEFAULT_RESTARTS if args.restarts is None else args.restarts
    t0, w0 = time.process_time(), time.perf_counter()
    res = solve_ik(problem, [target], np.random.default_rng(args.seed), n_solutions=args.solutions,
                   restarts=restarts, q_start=problem.q_init if args.from_initial else None,
                   state=args.state)
    cpu, wall = time.process_time() - t0, time.perf_counter() - w0
    doc = _document(args, spec, problem, target, res, cpu, wall, restarts)
    if args.output:
        _write(args, doc)
    if args.json:
        sys.stdout.write(json.dumps(doc) + "\n")
    else:
        sys.stdout.write(_text(doc))
    sys.stdout.flush()
    if not res.success:
        print(f"foliation: {spec.name}: no configuration found: {res.reason}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def frame_error(space, target, q: np.ndarray) -> dict:
    """How far the frame of ``target`` is from its pose at ``q``: the position error (m)
    and rotation angle (rad) of the whole pose, and the worst masked row (the constraint's
    residual, inf norm)."""
    import numpy as np
    import pinocchio as pin

    model = space.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    T = data.oMf[model.getFrameId(target.frame)]
    if target.reference not in (None, "world"):
        T = data.oMf[model.getFrameId(target.reference)].actInv(T)
    E = target.se3.actInv(T)
    rows = np.concatenate([E.translation, pin.log3(E.rotation)])[list(target.mask)]
    return {"position_m": float(np.linalg.norm(E.translation)),
            "rotation_rad": float(np.linalg.norm(pin.log3(E.rotation))),
            "worst_row": float(np.abs(rows).max())}


def _goal(space, q: np.ndarray) -> dict:
    """A configuration as a problem file's joint-name mapping."""
    out: dict = {}
    for ji in space.joints:
        v = [float(x) for x in q[ji.q_slice]]
        out[ji.name] = v[0] if len(v) == 1 else v
    return out


def _document(args, spec, problem, target, res, cpu: float, wall: float, restarts: int) -> dict:
    space = problem.space
    return {"problem": spec.name, "source": str(spec.source) if spec.source else None,
            "frame": target.frame, "reference": target.reference, "pose": list(target.pose),
            "mask": [int(m) for m in target.mask], "state": args.state, "seed": args.seed,
            "restarts": restarts, "from_initial": bool(args.from_initial),
            "status": "solved" if res.success else "not_solved", "reason": res.reason,
            "attempts": res.attempts, "failures": dict(res.failures), "collisions": dict(res.collisions),
            "cpu_time_s": cpu, "wall_time_s": wall,
            "errors": [frame_error(space, target, q) for q in res.solutions],
            "goals": [_goal(space, q) for q in res.solutions]}


def _text(doc: dict) -> str:
    pose = " ".join(f"{v:.6g}" for v in doc["pose"])
    ref = f" in {doc['reference']}" if doc["reference"] not in (None, "world") else ""
    n = len(doc["goals"])
    lines = [f"{doc['problem']}: {n} configuration{'s' if n != 1 else ''} putting {doc['frame']} at "
             f"[{pose}]{ref} ({doc['attempts']} attempt(s), {1e3 * doc['cpu_time_s']:.1f} ms CPU)"]
    for k, (goal, err) in enumerate(zip(doc["goals"], doc["errors"], strict=True), 1):
        lines.append(f"solution {k}: position error {err['position_m']:.2e} m, rotation error "
                     f"{err['rotation_rad']:.2e} rad, worst masked row {err['worst_row']:.2e}")
        width = max(len(j) for j in goal)
        for j, v in goal.items():
            vals = v if isinstance(v, list) else [v]
            lines.append(f"  {j:<{width}}  " + "  ".join(f"{x: .6f}" for x in vals))
    if not doc["goals"]:
        lines.append(f"none: {doc['reason']}")
    return "\n".join(lines) + "\n"


def _write(args, doc: dict) -> None:
    from foliation.fileio import write_text_atomic

    if Path(args.output).suffix.lower() == ".json":
        text = json.dumps(doc, indent=1) + "\n"
    else:
        import yaml

        text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    write_output(args.output, "output file", args.force, lambda p: write_text_atomic(p, text))
    log.info("%d configuration(s) written to %s", len(doc["goals"]), args.output)
