"""``foliation solve``: plan, shorten, write the path file (and a timed trajectory).

The same steps for every problem, plain, constrained or manipulation: the problem makes
its planner (:meth:`~foliation.planners.problem.Problem.make_planner`) and the solution
is shortened and cut into segments by :func:`foliation.optimization.solution.solution`.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import replace

import numpy as np

from foliation.cli.common import EXIT_FAILED, EXIT_OK, check_writable, positive, progress_printer
from foliation.errors import FoliationError

__all__ = ["add_parser", "run"]

log = logging.getLogger("foliation")


def add_parser(sub) -> argparse.ArgumentParser:
    s = sub.add_parser("solve", help="solve a problem file or bundled example")
    s.add_argument("problem", help="problem file (YAML) or bundled example name")
    s.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    s.add_argument("--time-limit", type=positive(float), help="seconds (overrides the file)")
    s.add_argument("--clock", choices=("cpu", "wall"), help="what the time limit counts")
    s.add_argument("--planner", help="planner name (overrides the file): birrt, diffusing, prm")
    s.add_argument("--validation", choices=("certified", "discretized"),
                   help="path validation method (overrides the file)")
    s.add_argument("--step", type=positive(float), help="discretized validation step")
    s.add_argument("--output", "-o", help="path file to write (default: stdout)")
    s.add_argument("--sample-step", type=positive(float), default=0.01,
                   help="path parameter step of the samples in the path file (default 0.01)")
    s.add_argument("--no-shortcut", action="store_true", help="skip path optimization")
    s.add_argument("--roadmap", action="store_true", help="include the roadmap in the path file")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    s.add_argument("--trajectory", metavar="FILE",
                   help="also write the retimed trajectory (.json, or .csv by extension)")
    s.add_argument("--dt", type=positive(float), default=0.01,
                   help="sampling period of the trajectory in seconds (default 0.01)")
    s.add_argument("--velocity-scale", type=positive(float), default=1.0, metavar="F",
                   help="fraction in (0, 1] of the URDF velocity limits to use (default 1)")
    s.add_argument("--acceleration", metavar="A[,A...]",
                   help="acceleration limits (rad/s^2, m/s^2): one number for every tangent "
                   "coordinate or one per coordinate (default: 2 x the velocity limits per second)")
    return s


def _settings(args, spec):
    """The planner options and validation settings: the file's, overridden by the flags."""
    opts = spec.planner.options
    kw = {k: v for k, v in (("time_limit", args.time_limit), ("clock", args.clock)) if v is not None}
    if kw:
        opts = replace(opts, **kw)
    validation = spec.validation
    if args.validation is not None:
        validation = replace(validation, method=args.validation)
    if args.step is not None:
        validation = replace(validation, step=args.step)
    return opts, validation


def _build(args, spec, validation):
    """The problem, its queries checked (an invalid start or goal names the file and the
    key), and the retiming options (checked before planning)."""
    from foliation.planners.problem import QueryError

    problem = spec.build(validation)
    retiming = _retiming_options(args, problem.space.nv) if args.trajectory else None
    try:
        problem.check_queries()
    except QueryError as exc:
        raise FoliationError(f"{spec.source or spec.name}: {exc.key}: {exc}") from None
    return problem, retiming


def run(args) -> int:
    from foliation.optimization.solution import solution
    from foliation.problems.pathfile import path_document
    from foliation.problems.problem import load_problem, resolve_problem

    spec = load_problem(resolve_problem(args.problem))
    check_writable(args.output, "output file")
    check_writable(args.trajectory, "trajectory file")
    opts, validation = _settings(args, spec)
    problem, retiming = _build(args, spec, validation)
    rng = np.random.default_rng(args.seed)
    progress = progress_printer(args.quiet)
    planner = problem.make_planner(args.planner or spec.planner.name, opts, progress, **spec.planner.settings)
    result = planner.solve(rng)
    if progress:
        sys.stderr.write("\n")
    sol, extra = None, {}
    if result.solved:
        optimization = None if args.no_shortcut else spec.optimization
        sol = solution(problem, result, rng, optimization)
        extra["length_before_optimization"] = sol.length_before_optimization
        if sol.optimization_cpu_s is not None:
            extra["optimization_cpu_time_s"] = sol.optimization_cpu_s
        extra["length"] = sol.path.length
    extra.update(result.details)
    doc = path_document(problem.space, spec.name, result, sol.path if sol else None, problem.q_init,
                        problem.q_goals, args.sample_step, args.seed,
                        str(spec.source) if spec.source else None, extra, args.roadmap,
                        sol.labels if sol else None, sol.segment_paths if sol else None)
    s = result.stats
    log.info("%s: %s in %.3f s CPU (%.3f s wall), %d iterations, %d nodes%s", spec.name,
             result.status.value, s.cpu_time_s, s.wall_time_s, s.iterations, s.nodes,
             f", length {sol.path.length:.4g}" if sol is not None else "")
    _write(doc, args.output)
    if args.trajectory:
        _write_trajectory(args, spec, problem, sol, retiming)
    return EXIT_OK if result.solved else EXIT_FAILED


def _write(doc: dict, output: str | None) -> None:
    from foliation.problems.pathfile import write_path_file

    if output:
        try:
            write_path_file(doc, output)
        except OSError as exc:
            raise FoliationError(f"cannot write the path file {output!r}: {exc}") from None
    else:
        json.dump(doc, sys.stdout)
        sys.stdout.write("\n")


def _write_trajectory(args, spec, problem, sol, retiming) -> None:
    """Retime the solution's validated path itself and write it (``--trajectory``)."""
    if sol is None:
        log.info("no trajectory written: %s is not solved", spec.name)
        return
    from foliation.optimization.trajectory import retime, write_trajectory

    logging.getLogger("toppra").setLevel(logging.DEBUG if args.verbose else logging.WARNING)
    traj = retime(sol.path, problem.space, retiming, sol.piece_transitions(), problem=spec.name)
    try:
        write_trajectory(traj, args.trajectory)
    except OSError as exc:
        raise FoliationError(f"cannot write the trajectory file {args.trajectory!r}: {exc}") from None
    log.info("trajectory: %.3f s (%s, %d samples, %.3f s CPU) written to %s", traj.duration,
             traj.method, len(traj.t), traj.stats["cpu_time_s"], args.trajectory)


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
