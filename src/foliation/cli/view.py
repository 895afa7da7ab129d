"""``foliation view``: serve the web viewer for a problem, optionally playing a path.

``foliation view PROBLEM [--path FILE] [--config Q] [--port N] [--frame NAME] [--collision]
[--allow-origin ORIGIN]...`` starts a viser server on 127.0.0.1, prints its address on
stdout and runs until Ctrl-C or SIGTERM (exit 0). Only the viewer's own page may connect to
it: a WebSocket client of another web origin is refused at the handshake (HTTP 403), unless
``--allow-origin`` names that origin (``http://HOST:PORT``; ``*``: any).
``--path`` takes a path file (``foliation solve -o``; its roadmap is shown when it was
written with ``--roadmap``) or a trajectory file (``foliation solve --trajectory``,
``.json`` or ``.csv``), played in real time. ``--config`` shows one configuration (nq
numbers, separated by commas or spaces, or a JSON list) with the bodies of its colliding
pairs in red and the pairs listed in the panel; a configuration of the wrong size is
refused (exit 2) with the expected size and the joints. A problem with a constraint graph
also shows the graph around the current state (with the per-transition statistics of the
path file, when it has them).

The signal handlers are in place before anything is announced, and once the address is
printed a signal only asks the waiting loop to stop: wherever it arrives, the viewer
closes and the command exits 0.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from foliation.errors import FoliationError, PathFileError

__all__ = ["add_parser", "run", "parse_configuration"]


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("view", help="web viewer of a problem and a path (needs the viewer extra)")
    p.add_argument("problem", help="problem file (YAML) or bundled example name")
    p.add_argument("--path", help="path file or trajectory file to play")
    p.add_argument("--config", metavar="Q",
                   help="show this configuration (nq numbers, comma or space separated, or a "
                   "JSON list), its colliding pairs highlighted in red and listed")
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


def parse_configuration(text: str, space) -> np.ndarray:
    """The configuration ``text`` gives: numbers separated by commas and/or spaces, or a
    JSON list; checked against ``space`` (shape ``(nq,)``).

    Raises:
        FoliationError: not numbers, or not ``space.nq`` of them (the message names the
            expected size and the joints with their number of coordinates).
    """
    s = text.strip()
    try:
        if s.startswith("["):
            values = json.loads(s)
            if not isinstance(values, list):
                raise ValueError
            values = [float(v) for v in values]
        else:
            values = [float(v) for v in re.split(r"[\s,]+", s) if v]
    except (ValueError, TypeError):
        raise FoliationError(f"--config: expected numbers separated by commas or spaces, or a "
                             f"JSON list of numbers, got {text!r}") from None
    if len(values) != space.nq:
        joints = ", ".join(f"{j.name} ({j.nq})" if j.nq != 1 else j.name for j in space.joints)
        raise FoliationError(f"--config: expected nq = {space.nq} numbers (joints: {joints}), "
                             f"got {len(values)}")
    try:
        return space.check(np.array(values, dtype=float), "--config")
    except FoliationError as exc:
        raise FoliationError(str(exc)) from None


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


class _Stop:
    """SIGINT and SIGTERM while the viewer runs.

    Until :meth:`serving`, a signal raises KeyboardInterrupt (nothing has been announced:
    the command stops as any other is interrupted). From :meth:`serving` on, a signal only
    sets :attr:`requested`, which the waiting loop polls: no exception is raised at an
    arbitrary point, so a signal that arrives right after the address is printed stops
    the viewer as cleanly as one that arrives later.
    """

    def __init__(self):
        self.requested = False
        self._serving = False

    def handler(self, signum, frame) -> None:
        if not self._serving:
            raise KeyboardInterrupt
        self.requested = True

    def serving(self) -> None:
        self._serving = True

    @contextlib.contextmanager
    def installed(self) -> Iterator[_Stop]:
        """The handlers in place (SIGINT even when the process started with it ignored, as
        a background job of a script does); the previous ones back on leaving. Outside the
        main thread nothing changes."""
        old = {}
        try:
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous = signal.getsignal(sig)
                signal.signal(sig, self.handler)
                old[sig] = previous
        except ValueError:  # not the main thread (main() called from a thread)
            pass
        try:
            yield self
        finally:
            for sig, previous in old.items():
                signal.signal(sig, previous if previous is not None else signal.SIG_DFL)

    def wait(self, viewer, poll: float = 0.1) -> None:
        """Until a signal or the viewer closes (``time.sleep`` resumes after a handler
        ran, so the flag is seen within ``poll`` seconds)."""
        while not self.requested and not viewer.closed:
            time.sleep(poll)


def _quiet_logs(verbose: bool) -> None:
    import logging

    if not verbose:  # the server's chatter (and benign handshake failures) stay quiet
        logging.getLogger("viser").setLevel(logging.WARNING)
        logging.getLogger("websockets").setLevel(logging.CRITICAL)
        logging.getLogger("foliation.viewer.server").setLevel(logging.WARNING)


def run(args) -> int:
    from foliation.viewer.guard import OriginPolicy

    if not 0 < args.port < 65536:
        raise FoliationError(f"--port must be in 1..65535, got {args.port}")
    try:
        OriginPolicy.make(args.allow_origin)
    except FoliationError as exc:
        raise FoliationError(f"--allow-origin: {exc}") from None
    _quiet_logs(args.verbose)
    stop = _Stop()
    with stop.installed():
        _serve(args, stop)
    print("foliation: viewer stopped", file=sys.stderr)
    return 0


def _serve(args, stop: _Stop) -> None:
    from foliation.problems.problem import load_problem, resolve_problem
    from foliation.viewer import Viewer

    spec = load_problem(resolve_problem(args.problem))
    problem = spec.build()
    q = None if args.config is None else parse_configuration(args.config, problem.space)
    item, roadmap = (None, None) if args.path is None else _read_item(problem, args.path)
    viewer = Viewer(problem.robot, problem.space, port=args.port, show_collision=args.collision,
                    frame=args.frame, allow_origins=args.allow_origin)
    try:
        graph = problem.graph
        if graph is not None:
            stats = item.get("stats", {}).get("transitions") if isinstance(item, dict) else None
            viewer.show_graph(graph, stats)
        if item is not None:
            viewer.play(item, start=not args.paused and q is None)
        if roadmap is not None:
            viewer.show_roadmap(roadmap[0], roadmap[1], visible=False)
        if q is not None:
            viewer.show(q)
            pairs = viewer.show_collisions()
            print(f"foliation: {len(pairs)} colliding pair(s) in --config"
                  + "".join(f"\n  {r.pair.first} / {r.pair.second}" for r in pairs), file=sys.stderr)
        elif item is None:
            viewer.show(problem.q_init)
        stop.serving()  # from here on a signal only asks the loop below to stop
        print(f"foliation: viewer of {spec.name} at {viewer.url} (Ctrl-C to stop)", flush=True)
        stop.wait(viewer)
    finally:
        viewer.close()
