"""The ``foliation`` command.

Subcommands: ``solve``, ``check``, ``examples``, ``view`` (web viewer, extra ``viewer``),
``plot`` (trajectory plots, extra ``plot``). Exit codes: 0 solved (or valid), 1 not
solved within the budget (or invalid path), 2 bad input. Results go to stdout or to the
``--output`` file, logs and progress to stderr.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import replace

import numpy as np

from foliation.errors import FoliationError

__all__ = ["main", "entry_point"]

log = logging.getLogger("foliation")

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # exit 2 with usage, as argparse does, but never a traceback
        self.print_usage(sys.stderr)
        raise _BadInput(f"{self.prog}: error: {message}")


class _BadInput(Exception):
    pass


def _positive(kind):
    def conv(s):
        try:
            v = kind(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {s!r}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"expected a positive number, got {s!r}")
        return v
    return conv


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="foliation", description="Manipulation and motion planning.")
    p.add_argument("-v", "--verbose", action="store_true", help="debug logs on stderr")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("solve", help="solve a problem file or bundled example")
    s.add_argument("problem", help="problem file (YAML) or bundled example name")
    s.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    s.add_argument("--time-limit", type=_positive(float), help="seconds (overrides the file)")
    s.add_argument("--clock", choices=("cpu", "wall"), help="what the time limit counts")
    s.add_argument("--planner", help="planner name (overrides the file): birrt, diffusing, prm")
    s.add_argument("--validation", choices=("certified", "discretized"),
                   help="path validation method (overrides the file)")
    s.add_argument("--step", type=_positive(float), help="discretized validation step")
    s.add_argument("--output", "-o", help="path file to write (default: stdout)")
    s.add_argument("--sample-step", type=_positive(float), default=0.01,
                   help="path parameter step of the samples in the path file (default 0.01)")
    s.add_argument("--no-shortcut", action="store_true", help="skip path optimization")
    s.add_argument("--roadmap", action="store_true", help="include the roadmap in the path file")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    # -- timed trajectory (foliation.optimization.trajectory) --
    s.add_argument("--trajectory", metavar="FILE",
                   help="also write the retimed trajectory (.json, or .csv by extension)")
    s.add_argument("--dt", type=_positive(float), default=0.01,
                   help="sampling period of the trajectory in seconds (default 0.01)")
    s.add_argument("--velocity-scale", type=_positive(float), default=1.0, metavar="F",
                   help="fraction in (0, 1] of the URDF velocity limits to use (default 1)")
    s.add_argument("--acceleration", metavar="A[,A...]",
                   help="acceleration limits (rad/s^2, m/s^2): one number for every tangent "
                   "coordinate or one per coordinate (default: 2 x the velocity limits per second)")
    # -- end timed trajectory --
    c = sub.add_parser("check", help="re-validate a path file against its problem")
    c.add_argument("problem", help="problem file or bundled example name")
    c.add_argument("pathfile", help="path file written by `foliation solve`")
    sub.add_parser("examples", help="list the bundled examples")
    g = sub.add_parser("graph", help="picture of a problem's constraint graph (DOT, SVG or HTML)")
    g.add_argument("problem", help="problem file or bundled example name (with a graph)")
    g.add_argument("-o", "--output", required=True, help="FILE.dot, FILE.svg or FILE.html")
    g.add_argument("--stats", help="path file whose per-transition statistics to show")
    g.add_argument("--highlight", help="state to highlight")
    g.add_argument("--no-dot", action="store_true", help="never use Graphviz's dot (pure Python layout)")
    # -- viewer and plot subcommands (foliation.cli.view, foliation.cli.plot) --
    from foliation.cli import plot, view
    view.add_parser(sub)
    plot.add_parser(sub)
    # -- end viewer and plot --
    return p


def _progress_printer(quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None

    def show(ev):
        sys.stderr.write(f"\r{ev.elapsed_s:7.2f} s  {ev.iterations:7d} it  {ev.nodes:6d} nodes  "
                         f"{ev.components:4d} cc")
        sys.stderr.flush()
    return show


def _cmd_examples(args) -> int:
    from foliation.problems.problem import bundled_examples, load_problem

    for name, path in bundled_examples().items():
        desc = load_problem(path).description
        print(f"{name}\t{desc.splitlines()[0] if desc else ''}")
    return EXIT_OK


def _check_writable(path: str | None, what: str) -> None:
    """Fail before planning if an output file cannot be written."""
    if path is None:
        return
    import os
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        raise FoliationError(f"{what} {path!r} is a folder; give a file name")
    parent = p.parent if str(p.parent) else Path(".")
    probe = parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise FoliationError(f"{what} {path!r} cannot be written (folder {str(probe)!r} is not writable)")


def _cmd_solve(args) -> int:
    from foliation.optimization.shortcut import (
        PartialShortcutOptions,
        ShortcutOptions,
        partial_shortcut,
        random_shortcut,
    )
    from foliation.planners.rrt import make_planner
    from foliation.problems.pathfile import path_document, write_path_file
    from foliation.problems.problem import load_problem, resolve_problem

    spec = load_problem(resolve_problem(args.problem))
    _check_writable(args.output, "output file")
    _check_writable(getattr(args, "trajectory", None), "trajectory file")
    opts = spec.planner.options
    kw = {}
    if args.time_limit is not None:
        kw["time_limit"] = args.time_limit
    if args.clock is not None:
        kw["clock"] = args.clock
    if kw:
        opts = replace(opts, **kw)
    validation = spec.validation
    if args.validation is not None:
        validation = replace(validation, method=args.validation)
    if args.step is not None:
        validation = replace(validation, step=args.step)
    problem = spec.build(validation)
    retiming = _retiming_options(args, problem.space.nv) if args.trajectory else None  # fail early
    if hasattr(problem, "check_queries"):  # an invalid start or goal names the file and the key
        try:
            problem.check_queries()
        except FoliationError as exc:
            key = "initial" if str(exc).startswith("initial") else "goals"
            raise FoliationError(f"{spec.source or spec.name}: {key}: {exc}") from None
    rng = np.random.default_rng(args.seed)
    progress = _progress_printer(args.quiet)
    extra = {}
    labels = None
    if spec.is_manipulation:
        from foliation.manipulation.planner import ManipulationRRT, solution_segments
        from foliation.paths.path import PathVector

        if args.planner not in (None, "manipulation-rrt"):
            raise FoliationError(f"problem {spec.name!r} has a constraint graph: its planner is "
                                 f"manipulation-rrt, not {args.planner!r}")
        result = ManipulationRRT(problem, opts, progress, **spec.planner.manipulation_kwargs).solve(rng)
        path = None
        seg_paths = None
        if result.solved:
            edges = result.edges
            extra["length_before_optimization"] = sum(e.path.length for e in edges)
            if not args.no_shortcut and (spec.shortcut_iterations or spec.partial_shortcut_iterations):
                import time

                from foliation.optimization.transition_shortcut import (
                    TransitionShortcutOptions,
                    partial_shortcut_along_transitions,
                    shortcut_along_transitions,
                )
                t0 = time.process_time()
                if spec.shortcut_iterations:
                    edges = shortcut_along_transitions(problem.graph, edges, rng,
                                                       TransitionShortcutOptions(spec.shortcut_iterations))
                if spec.partial_shortcut_iterations:
                    edges = partial_shortcut_along_transitions(
                        problem.graph, edges, rng, PartialShortcutOptions(spec.partial_shortcut_iterations))
                extra["optimization_cpu_time_s"] = time.process_time() - t0
            segs = solution_segments(problem.graph, result, edges=edges)
            seg_paths = [s.path for s in segs]
            path = PathVector(problem.space, seg_paths)
            labels = [{"transition": s.transition, "state": s.state, "reversed": s.reversed}
                      for s in segs]
            extra["length"] = path.length
        extra["transitions"] = result.transition_stats
    else:
        seg_paths = None
        planner = make_planner(args.planner or spec.planner.name, problem, opts, progress)
        result = planner.solve(rng)
        path = result.path
        if path is not None:
            extra["length_before_optimization"] = path.length
            if not args.no_shortcut and (spec.shortcut_iterations or spec.partial_shortcut_iterations):
                import time
                t0 = time.process_time()
                if spec.shortcut_iterations:
                    path = random_shortcut(problem, path, rng, ShortcutOptions(spec.shortcut_iterations))
                if spec.partial_shortcut_iterations:
                    path = partial_shortcut(problem, path, rng,
                                            PartialShortcutOptions(spec.partial_shortcut_iterations))
                extra["optimization_cpu_time_s"] = time.process_time() - t0
            if hasattr(problem, "straighten"):  # constrained: the straight pieces certified
                path = problem.straighten(path)
            extra["length"] = path.length
    if progress:
        sys.stderr.write("\n")
    doc = path_document(problem.space, spec.name, result, path, problem.q_init, problem.q_goals,
                        args.sample_step, args.seed,
                        str(spec.source) if spec.source else None, extra, args.roadmap, labels,
                        seg_paths)
    s = result.stats
    log.info("%s: %s in %.3f s CPU (%.3f s wall), %d iterations, %d nodes%s", spec.name,
             result.status.value, s.cpu_time_s, s.wall_time_s, s.iterations, s.nodes,
             f", length {path.length:.4g}" if path is not None else "")
    if args.output:
        try:
            write_path_file(doc, args.output)
        except OSError as exc:
            raise FoliationError(f"cannot write the path file {args.output!r}: {exc}") from None
    else:
        json.dump(doc, sys.stdout)
        sys.stdout.write("\n")
    # -- timed trajectory --
    if args.trajectory:
        if path is None:
            log.info("no trajectory written: %s is not solved", spec.name)
        else:
            from foliation.optimization.trajectory import retime, write_trajectory
            logging.getLogger("toppra").setLevel(logging.DEBUG if args.verbose else logging.WARNING)
            from foliation.paths.path import PathVector as _PV
            transitions = None
            if labels is not None and seg_paths is not None:  # one label per straight piece
                transitions = [lab.get("transition") for sp, lab in zip(seg_paths, labels)
                               for _ in (sp.paths if isinstance(sp, _PV) else [sp])]
            traj = retime(path, problem.space, retiming, transitions,
                          problem=spec.name)
            try:
                write_trajectory(traj, args.trajectory)
            except OSError as exc:
                raise FoliationError(f"cannot write the trajectory file {args.trajectory!r}: {exc}") from None
            log.info("trajectory: %.3f s (%s, %d samples, %.3f s CPU) written to %s", traj.duration,
                     traj.method, len(traj.t), traj.stats["cpu_time_s"], args.trajectory)
    # -- end timed trajectory --
    return EXIT_OK if result.solved else EXIT_FAILED


def _retiming_options(args, nv: int):
    """RetimingOptions from ``--dt``, ``--velocity-scale`` and ``--acceleration``."""
    from foliation.optimization.trajectory import RetimingOptions

    acc = None
    if args.acceleration is not None:
        try:
            acc = [float(x) for x in args.acceleration.split(",")]
        except ValueError:
            raise FoliationError(f"--acceleration: expected numbers separated by commas, "
                                 f"got {args.acceleration!r}") from None
        if len(acc) == 1:
            acc = acc * nv
        if len(acc) != nv:
            raise FoliationError(f"--acceleration: expected 1 or {nv} numbers (one per tangent "
                                 f"coordinate), got {len(acc)}")
    try:
        return RetimingOptions(dt=args.dt, velocity_scale=args.velocity_scale,
                               acceleration_limits=None if acc is None else tuple(acc))
    except ValueError as exc:
        raise FoliationError(f"trajectory options: {exc}") from None


def _cmd_check(args) -> int:
    from foliation.problems.check import check_path
    from foliation.problems.pathfile import read_path_file
    from foliation.problems.problem import load_problem, resolve_problem

    spec = load_problem(resolve_problem(args.problem))
    doc = read_path_file(args.pathfile)
    problem = spec.build()
    res = check_path(problem, doc, args.pathfile)
    print(f"{args.pathfile}: {res.message}")
    return EXIT_OK if res.valid else EXIT_FAILED


def _cmd_graph(args) -> int:
    from foliation.fileio import write_text_atomic
    from foliation.manipulation.export import to_dot, to_html, to_svg
    from foliation.problems.pathfile import read_path_file
    from foliation.problems.problem import load_problem, resolve_problem

    spec = load_problem(resolve_problem(args.problem))
    if not spec.is_manipulation:
        raise FoliationError(f"problem {spec.name!r} has no constraint graph")
    problem = spec.build()
    graph = problem.graph
    if args.highlight is not None:
        graph.state(args.highlight)  # raises with close matches
    stats = None
    if args.stats:
        stats = read_path_file(args.stats).get("stats", {}).get("transitions")
    out = args.output
    if out.endswith(".dot"):
        text = to_dot(graph, stats, args.highlight)
    elif out.endswith(".svg"):
        text = to_svg(graph, stats, args.highlight, use_dot=not args.no_dot)
    elif out.endswith(".html"):
        text = to_html(graph, stats, args.highlight, title=f"{spec.name}: constraint graph",
                       use_dot=not args.no_dot)
    else:
        raise FoliationError(f"{out}: the output must end with .dot, .svg or .html")
    _check_writable(out, "output file")
    try:
        write_text_atomic(out, text)
    except OSError as exc:
        raise FoliationError(f"cannot write {out!r}: {exc}") from None
    log.info("%s: %d states, %d transitions, %d chains -> %s", spec.name, len(graph.states),
             len(graph.transitions), len(graph.chains), out)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code (never raises on bad input)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except _BadInput as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="foliation: %(message)s", stream=sys.stderr)
    try:
        from foliation.cli import plot, view  # viewer and plot subcommands
        commands = {"solve": _cmd_solve, "check": _cmd_check, "examples": _cmd_examples,
                    "view": view.run, "plot": plot.run, "graph": _cmd_graph}
        return commands[args.command](args)
    except FoliationError as exc:
        print(f"foliation: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # a file that cannot be read or written
        print(f"foliation: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("foliation: interrupted", file=sys.stderr)
        return 130


def entry_point() -> None:
    sys.exit(main())
