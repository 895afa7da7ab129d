"""``foliation view``: serve the web viewer for a problem, optionally playing a path.

``foliation view PROBLEM [--path FILE] [--port N] [--frame NAME] [--collision]
[--allow-origin ORIGIN]...`` starts a viser server on 127.0.0.1, prints its address on
stdout and runs until Ctrl-C (exit 0). Only the viewer's own page may connect to it: a
WebSocket client of another web origin is refused at the handshake (HTTP 403), unless
``--allow-origin`` names that origin (``http://HOST:PORT``; ``*``: any).
``--path`` takes a path file (``foliation solve -o``; its roadmap is shown when it was
written with ``--roadmap``) or a trajectory file (``foliation solve --trajectory``,
``.json`` or ``.csv``), played in real time. A problem with a constraint graph also shows
the graph, the current state highlighted (with the per-transition statistics of the path
file, when it has them).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from foliation.errors import FoliationError, PathFileError

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("view", help="web viewer of a problem and a path (needs the viewer extra)")
    p.add_argument("problem", help="problem file (YAML) or bundled example name")
    p.add_argument("--path", help="path file or trajectory file to play")
    p.add_argument("--port", type=int, default=8080, help="port on 127.0.0.1 (default 8080; "
                   "the next free one if taken)")
    p.add_argument("--frame", help="frame shown by the path trace and the roadmap "
                   "(default: the last frame of the first robot)")
    p.add_argument("--collision", action="store_true", help="start with collision geometry shown")
    p.add_argument("--paused", action="store_true", help="do not start playing the path")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="also accept the WebSocket clients of the web pages of ORIGIN "
                   "(http://HOST:PORT; '*' for any, which lets every web page open in the "
                   "browser read and drive the viewer); repeatable. By default only the "
                   "viewer's own page may connect")
    return p


def _read_item(problem, file: str):
    """A path-file document or a Trajectory, and the roadmap (nodes, edges) if any."""
    from foliation.optimization.trajectory import TRAJECTORY_FORMAT, read_trajectory
    from foliation.problems.pathfile import read_path_file

    p = Path(file)
    if p.suffix.lower() == ".csv":
        return read_trajectory(p), None
    try:
        head = json.loads(p.read_text())
    except FileNotFoundError:
        raise PathFileError(f"{p}: file not found") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise PathFileError(f"{p}: not a readable JSON file: {exc}") from None
    if isinstance(head, dict) and head.get("format") == TRAJECTORY_FORMAT:
        return read_trajectory(p), None
    doc = read_path_file(p)
    if not doc.get("solved") or not doc["samples"].get("t"):
        raise PathFileError(f"{p}: the path file holds no solution to play")
    rm = doc.get("roadmap")
    return doc, (rm["nodes"], rm.get("edges", [])) if rm else None


def run(args) -> int:
    from foliation.problems.problem import load_problem, resolve_problem
    from foliation.viewer import Viewer
    from foliation.viewer.guard import OriginPolicy

    if not 0 < args.port < 65536:
        raise FoliationError(f"--port must be in 1..65535, got {args.port}")
    try:
        OriginPolicy.make(args.allow_origin)
    except FoliationError as exc:
        raise FoliationError(f"--allow-origin: {exc}") from None
    import logging
    import signal
    if not args.verbose:  # the server's chatter (and benign handshake failures) stay quiet
        logging.getLogger("viser").setLevel(logging.WARNING)
        logging.getLogger("websockets").setLevel(logging.CRITICAL)
        logging.getLogger("foliation.viewer.server").setLevel(logging.WARNING)

    def stop(signum, frame):
        raise KeyboardInterrupt
    try:
        signal.signal(signal.SIGTERM, stop)  # `kill` stops the viewer as Ctrl-C does
        # Ctrl-C / SIGINT too, even when started from a shell that made background jobs
        # ignore it (Python then installs no handler of its own)
        signal.signal(signal.SIGINT, stop)
    except ValueError:  # not in the main thread (main() called from a thread)
        pass
    spec = load_problem(resolve_problem(args.problem))
    problem = spec.build()
    item, roadmap = (None, None) if args.path is None else _read_item(problem, args.path)
    viewer = Viewer(problem.robot, problem.space, port=args.port, show_collision=args.collision,
                    frame=args.frame, allow_origins=args.allow_origin)
    try:
        graph = problem.graph
        if graph is not None:
            stats = item.get("stats", {}).get("transitions") if isinstance(item, dict) else None
            viewer.show_graph(graph, stats)
        viewer.show(problem.q_init)
        if item is not None:
            viewer.play(item, start=not args.paused)
        if roadmap is not None:
            viewer.show_roadmap(roadmap[0], roadmap[1], visible=False)
        try:  # a Ctrl-C right after the address is printed also stops cleanly
            print(f"foliation: viewer of {spec.name} at {viewer.url} (Ctrl-C to stop)", flush=True)
            viewer.wait()
        except KeyboardInterrupt:
            pass
    finally:
        viewer.close()
    print("foliation: viewer stopped", file=sys.stderr)
    return 0
