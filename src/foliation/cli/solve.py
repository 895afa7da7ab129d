"""``foliation solve``: plan, shorten, write the path file (and a timed trajectory).

The same steps for every problem, plain, constrained or manipulation: the problem makes
its planner (:meth:`~foliation.planners.problem.Problem.make_planner`) and the solution
is shortened and cut into segments by :func:`foliation.optimization.solution.solution`.

Limits, so that no request exhausts the machine: setup (loading and building the problem,
checking its queries) counts against the time limit, with the planner's clock, and the
planner gets what remains; the outputs are sized before they are built (samples of the
path file at most :data:`foliation.problems.pathfile.MAX_SAMPLES`, of the trajectory at
most :data:`foliation.optimization.trajectory.MAX_TRAJECTORY_SAMPLES`), a request beyond
is bad input (exit 2) and nothing is written. SIGINT (even inherited ignored) and
SIGTERM stop the command cleanly (exit 130, 143), nothing half-written.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import logging
import math
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import TYPE_CHECKING

from foliation.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    check_output,
    interrupts,
    number,
    positive,
    progress_printer,
    write_output,
)
from foliation.errors import FoliationError

if TYPE_CHECKING:
    import numpy as np

__all__ = ["add_parser", "run", "MIN_VALIDATION_STEP", "MAX_SEED"]

log = logging.getLogger("foliation")

MIN_VALIDATION_STEP = 1e-4
"""Smallest ``--step`` (path parameter, roughly metres of body travel): finer, one
extension would take longer to validate than any time limit."""
MAX_SEED = 2 ** 63
"""Seeds are integers in ``[0, MAX_SEED)``."""

_CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}
"""The clocks of :class:`~foliation.planners.result.PlannerOptions` (as its Budget reads them)."""


def add_parser(sub) -> argparse.ArgumentParser:
    s = sub.add_parser("solve", help="solve a problem file or bundled example")
    s.add_argument("problem", help="problem file (YAML) or bundled example name")
    s.add_argument("--seed", type=number(int, at_least=0, below=MAX_SEED), default=0,
                   help="random seed, an integer in [0, 2**63) (default 0)")
    s.add_argument("--time-limit", type=positive(float),
                   help="seconds for setup and planning (overrides the file)")
    s.add_argument("--clock", choices=("cpu", "wall"), help="what the time limit counts")
    s.add_argument("--planner", help="planner name (overrides the file): birrt, diffusing, prm; "
                   "manipulation-rrt or states-path-finder for a problem with a graph")
    s.add_argument("--validation", choices=("certified", "discretized"),
                   help="path validation method (overrides the file)")
    s.add_argument("--step", type=number(float, at_least=MIN_VALIDATION_STEP),
                   help=f"discretized validation step (at least {MIN_VALIDATION_STEP:g})")
    s.add_argument("--output", "-o", help="path file to write (default: stdout)")
    s.add_argument("--force", action="store_true",
                   help="write through a symbolic link (to its target), into a FIFO or a device")
    s.add_argument("--sample-step", type=positive(float), default=0.01,
                   help="path parameter step of the samples in the path file (default 0.01)")
    s.add_argument("--no-shortcut", action="store_true", help="skip path optimization")
    s.add_argument("--optimize-time", type=number(float, at_least=0.0), metavar="S",
                   help="CPU seconds for path optimization (overrides the file's "
                   "optimization.time_limit; 0: none)")
    s.add_argument("--roadmap", action="store_true", help="include the roadmap in the path file")
    s.add_argument("--trajectory", metavar="FILE",
                   help="also write the retimed trajectory (.json, or .csv by extension)")
    s.add_argument("--dt", type=positive(float), default=0.01,
                   help="sampling period of the trajectory in seconds (default 0.01)")
    s.add_argument("--velocity-scale", type=positive(float), default=1.0, metavar="F",
                   help="fraction in (0, 1] of the URDF velocity limits to use (default 1)")
    s.add_argument("--acceleration", type=_numbers, metavar="A[,A...]",
                   help="acceleration limits (rad/s^2, m/s^2): one number for every tangent "
                   "coordinate or one per coordinate (default: 2 x the velocity limits per second)")
    return s


def _numbers(s: str) -> list[float]:
    """An argparse type: finite numbers > 0 separated by commas."""
    try:
        values = [float(x) for x in s.split(",")]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers > 0 separated by commas, got {s!r}")
    return values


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
    start = {name: clock() for name, clock in _CLOCKS.items()}
    with interrupts(), _collector_off_during_setup() as setup_done:  # Ctrl-C stops planning
        return _run(args, start, setup_done)


@contextlib.contextmanager
def _collector_off_during_setup() -> Iterator[Callable[[], None]]:
    """No cyclic garbage collection while the problem is loaded and built.

    Setup makes tens of thousands of long-lived objects (modules, the problem file's
    validators, the models) and little garbage: each collection there only walks them
    again (one full collection costs about 20 ms, and setup triggered a hundred small
    ones). Calling the function yielded (when planning starts) freezes what setup made
    (:func:`gc.freeze`: planning's collections do not walk it) and turns the collector
    back on as it was; leaving unfreezes it, so that a caller of :func:`main` in the same
    process finds the collector as before (if objects were frozen already, nothing is
    frozen here)."""
    was_enabled = gc.isenabled()
    may_freeze = gc.get_freeze_count() == 0
    frozen = False
    gc.disable()

    def setup_done() -> None:
        nonlocal frozen
        if may_freeze and not frozen:
            gc.freeze()
            frozen = True
        if was_enabled:
            gc.enable()
    try:
        yield setup_done
    finally:
        if frozen:
            gc.unfreeze()
        if was_enabled:
            gc.enable()


def _run(args, start: dict[str, float], setup_done: Callable[[], None] = lambda: None) -> int:
    from foliation.optimization.solution import solution
    from foliation.planners.problem import QueryError
    from foliation.problems.pathfile import path_document
    from foliation.problems.problem import load_problem, resolve_problem

    check_output(args.output, "output file", args.force)
    check_output(args.trajectory, "trajectory file", args.force)
    spec = load_problem(resolve_problem(args.problem))
    opts, validation = _settings(args, spec)
    problem, retiming = _build(args, spec, validation)
    source = str(spec.source) if spec.source else None
    setup = _CLOCKS[opts.clock]() - start[opts.clock]
    extra: dict = {"setup_time_s": setup}
    if not setup < opts.time_limit:
        log.info("%s: not solved: setup used the whole time limit (%.3f s %s of %.3g s)", spec.name,
                 setup, "CPU" if opts.clock == "cpu" else "wall", opts.time_limit)
        extra["status"] = "time_limit"
        doc = path_document(problem.space, spec.name, None, None, problem.q_init, problem.q_goals,
                            args.sample_step, args.seed, source, extra)
        _write(doc, args)
        return EXIT_FAILED
    opts = replace(opts, time_limit=opts.time_limit - setup)
    import numpy as np

    rng = np.random.default_rng(args.seed)
    progress = progress_printer(args.quiet, opts.time_limit)
    planner = problem.make_planner(args.planner or spec.planner.name, opts, progress, **spec.planner.settings)
    setup_done()
    log.debug("planning: %.3f s %s left after %.3f s of setup", opts.time_limit, opts.clock, setup)
    try:
        result = planner.solve(rng)
    except QueryError as exc:  # no configuration could be drawn from the goal sets
        raise FoliationError(f"{spec.source or spec.name}: {exc.key}: {exc}") from None
    finally:
        if progress:
            progress.close()
    sol = None
    if result.solved:
        optimization = None if args.no_shortcut else spec.optimization
        if optimization is not None and args.optimize_time is not None:
            optimization = replace(optimization, time_limit=args.optimize_time)
        sol = solution(problem, result, rng, optimization)
        extra["length_before_optimization"] = sol.length_before_optimization
        if sol.optimization_cpu_s is not None:
            extra["optimization_cpu_time_s"] = sol.optimization_cpu_s
            extra["optimization"] = sol.optimization_stats
        extra["length"] = sol.path.length
        extra["metrics"] = sol.metrics(problem.robot, problem.space).as_dict()
        _check_sample_count(sol.path.length, args.sample_step)
    extra.update(result.details)
    doc = path_document(problem.space, spec.name, result, sol.path if sol else None, problem.q_init,
                        problem.q_goals, args.sample_step, args.seed, source, extra, args.roadmap,
                        sol.labels if sol else None, sol.segment_paths if sol else None)
    _check_document_size(doc)
    s = result.stats
    log.info("%s: %s in %.3f s CPU (%.3f s wall) after %.3f s of setup, %d iterations, %d nodes%s",
             spec.name, result.status.value, s.cpu_time_s, s.wall_time_s, setup, s.iterations,
             s.nodes, f", length {sol.path.length:.4g}" if sol is not None else "")
    _log_transitions(result.details.get("transitions"))
    if sol is not None:
        _log_solution(sol, extra["metrics"], s.cpu_time_s)
    traj = None
    if args.trajectory:
        if sol is None:
            log.info("no trajectory written: %s is not solved", spec.name)
        else:
            traj = _retime(args, spec, problem, sol, retiming)
            doc["stats"]["trajectory"] = {"duration_s": traj.duration, "stops": traj.stats["stops"],
                                          "method": traj.method}
    _write(doc, args)  # both outputs are complete before the first is written
    if traj is not None:
        from foliation.optimization.trajectory import write_trajectory

        write_output(args.trajectory, "trajectory file", args.force, lambda p: write_trajectory(traj, p))
        log.info("trajectory: %.3f s (%s, %d samples, %d stops, %.3f s CPU) written to %s", traj.duration,
                 traj.method, len(traj.t), traj.stats["stops"], traj.stats["cpu_time_s"], args.trajectory)
    return EXIT_OK if result.solved else EXIT_FAILED


def _log_transitions(stats: dict | None) -> None:
    """With ``-v``: per transition of a manipulation run, its successes and failures, and
    the pairs that stopped most of its extensions."""
    if not stats or not log.isEnabledFor(logging.DEBUG):
        return
    from foliation.manipulation.export import top_pairs

    for name, st in sorted(stats.items(), key=lambda x: -x[1]["failures"]["collision"]):
        if not st["chosen"]:
            continue
        f = st["failures"]
        pairs = ", ".join(f"{p} ({n})" for p, n in top_pairs(st))
        log.debug("transition %s: chosen %d, ok %d; failed: target %d, path %d, collision %d%s", name,
                  st["chosen"], st["success"], f["target_projection"], f["path_projection"], f["collision"],
                  f" [{pairs}]" if pairs else "")


def _log_solution(sol, metrics: dict, planning_cpu: float) -> None:
    """The optimization's CPU beside the planning's, and the common metric."""
    if sol.optimization_cpu_s is not None:
        st = sol.optimization_stats
        log.info("optimization: %.3f s CPU (planning %.3f s), length %.4g -> %.4g%s", sol.optimization_cpu_s,
                 planning_cpu, sol.length_before_optimization, sol.path.length,
                 f", stopped by its budget of {st['time_limit_s']:g} s" if st.get("budget_spent") else "")
    robots = ", ".join(f"{k} {v:.4g}" for k, v in metrics["robot_joint_length"].items())
    moved, turned = metrics["object_translation_m"], metrics["object_rotation_rad"]
    objects = ", ".join(f"{k} {moved[k]:.3g} m {turned[k]:.3g} rad" for k in moved)
    changes = f", {metrics['state_changes']} changes of state" if "state_changes" in metrics else ""
    log.info("path: robot joint length %s%s%s", robots or "-", f"; objects {objects}" if objects else "",
             changes)


def _write(doc: dict, args) -> None:
    from foliation.problems.pathfile import write_path_file

    if args.output:
        write_output(args.output, "path file", args.force, lambda p: write_path_file(doc, p))
    else:  # one write of the whole text: an interrupt cannot cut the document short
        sys.stdout.write(json.dumps(doc) + "\n")
        sys.stdout.flush()


def _ceil3(x: float) -> str:
    """``x`` rounded up to 3 significant digits."""
    if not x > 0:
        return f"{x:.3g}"
    e = math.floor(math.log10(x)) - 2
    return f"{math.ceil(x / 10 ** e * (1 - 1e-12)) * 10 ** e:.3g}"


def _check_sample_count(length: float, step: float) -> None:
    """Refuse (bad input) a ``--sample-step`` that would give the path file more samples
    than it may hold, before sampling: the count is exactly that of
    :meth:`~foliation.paths.path.Path.sample`."""
    from foliation.problems.pathfile import MAX_SAMPLES

    n = max(math.ceil(length / step - 1e-9), 1) + 1
    if n > MAX_SAMPLES:
        raise FoliationError(
            f"--sample-step: {step:g} gives the path (length {length:.4g}) {n} samples, more than a "
            f"path file holds ({MAX_SAMPLES}, foliation.problems.pathfile.MAX_SAMPLES); nothing "
            f"written; use --sample-step {_ceil3(length / (MAX_SAMPLES - 1))} or more")


def _check_document_size(doc: dict) -> None:
    """Refuse a path file that its readers would refuse: lists longer than MAX_SAMPLES."""
    from foliation.problems.pathfile import MAX_SAMPLES

    sizes = {"waypoints": len(doc["waypoints"]), "segments": len(doc["segments"])}
    if "roadmap" in doc:
        sizes["roadmap nodes"] = len(doc["roadmap"]["nodes"])
        sizes["roadmap edges"] = len(doc["roadmap"]["edges"])
    for what, n in sizes.items():
        if n > MAX_SAMPLES:
            hint = " (leave out --roadmap)" if what.startswith("roadmap") else ""
            raise FoliationError(f"the path file would have {n} {what}, more than it holds "
                                 f"({MAX_SAMPLES}, foliation.problems.pathfile.MAX_SAMPLES){hint}; "
                                 f"nothing written")


def _duration_lower_bound(sol, space, retiming) -> float:
    """A lower bound (s) of the duration of the retimed solution.

    On each straight piece every tangent coordinate moves at most at its velocity limit;
    and the robot stands still between the runs of
    :func:`~foliation.optimization.trajectory.stop_runs` (where the state changes, at
    corners sharper than ``corner_tolerance``), so within each run each coordinate also
    starts and stops within its acceleration limit.
    """
    import numpy as np

    from foliation.optimization.trajectory import acceleration_limits, stop_runs, velocity_limits

    vmax = velocity_limits(space, retiming)
    amax = acceleration_limits(space, retiming)
    pieces = list(sol.path.paths)
    states = sol.piece_states() or [None] * len(pieces)
    total = 0.0
    for run in stop_runs(space, pieces, states, retiming):
        travel, cruise = np.zeros(space.nv), 0.0
        for k in run:
            d = space.difference(pieces[k].initial, pieces[k].end)
            travel += np.abs(d)
            cruise += float(np.max(np.abs(d) / vmax))
        total += _rest_to_rest(travel, cruise, vmax, amax)
    return total


def _rest_to_rest(travel: np.ndarray, cruise: float, vmax: np.ndarray, amax: np.ndarray) -> float:
    """Shortest time (s) of a motion from rest to rest moving each coordinate over
    ``travel`` at most ``vmax`` fast and ``amax`` sharp (``X/V + V/A``, or ``2 sqrt(X/A)``
    when it never reaches ``V``), and at least ``cruise``."""
    import numpy as np

    full = travel >= vmax ** 2 / amax
    t = np.where(full, travel / vmax + vmax / amax, 2 * np.sqrt(travel / amax))
    return max(cruise, float(np.max(t))) if travel.size else cruise


def _retime(args, spec, problem, sol, retiming):
    """Retime the solution's validated path itself (``--trajectory``), refusing (bad
    input) a ``--dt`` that gives more samples than a trajectory file holds: before
    retiming from a lower bound of the duration, after it from the samples."""
    from foliation.optimization.trajectory import MAX_TRAJECTORY_SAMPLES, SampleLimitError, retime

    limit = f"more than a trajectory file holds ({MAX_TRAJECTORY_SAMPLES}, " \
            f"foliation.optimization.trajectory.MAX_TRAJECTORY_SAMPLES); nothing written"
    at_least = 0.9 * _duration_lower_bound(sol, problem.space, retiming)  # 0.9: sampled limits
    if at_least / args.dt + 1 > MAX_TRAJECTORY_SAMPLES:
        raise FoliationError(
            f"--dt: {args.dt:g} s gives the trajectory (at least {at_least:.3g} s long) at least "
            f"{at_least / args.dt + 1:.3g} samples, {limit}; use --dt "
            f"{_ceil3(at_least / (MAX_TRAJECTORY_SAMPLES - 1))} or more")
    logging.getLogger("toppra").setLevel(logging.DEBUG if args.verbose else logging.WARNING)
    try:
        return retime(sol.path, problem.space, retiming, sol.piece_transitions(), problem=spec.name,
                      states=sol.piece_states())
    except SampleLimitError as exc:
        raise FoliationError(f"--dt: {exc} (foliation.optimization.trajectory.MAX_TRAJECTORY_SAMPLES); "
                             "nothing written; use a larger --dt") from None


def _retiming_options(args, nv: int):
    """RetimingOptions from ``--dt``, ``--velocity-scale`` and ``--acceleration``."""
    from foliation.optimization.trajectory import RetimingOptions

    acc = args.acceleration
    if acc is not None:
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

