"""Benchmark of Newton projection and path projection (issue: numerical constraints).

Usage::

    python benchmarks/bench_projection.py [--quick] [--seeds 0,1,2] [--output FILE]

Workloads, on the UR5 with gripper and a pokeball on a free-flyer:

a. the tool0 frame onto random reachable poses, from starts within +-0.5 rad of a
   configuration reaching the pose (target: median < 200 us, success >= 95%);
b. the grasp state with explicit substitution (ball pose = wrist pose * grasp) from
   random configurations (target < 50 us);
c. the grasp-ball transition target: ball in the gripper (6 rows) and on the ground at the
   leaf of its initial pose (rows z, rx, ry = (0.025, 0, 0) and x, y, rz = (0.3, 0, 0)),
   from uniformly random arm configurations, all implicit (HPP: 13% success, 1.05 ms
   median); also with the ball pose substituted (explicit) and the grasp implicit. Each
   start is also projected with the local-minimum stop disabled
   (``SolverOptions(min_predicted_decrease=0)``, the schedule without it) in the same run:
   the table gives that variant's success rate and median and the ratio of the medians
   (run against a source tree without that option, the script skips the variant);
d. transfer paths (implicit grasp) projected by each path projector: time per unit length.

Times are per projection, CPU (``process_time``) and wall clock, excluding the solver's
construction. Each projection is run ``--repeat`` times (default 3), in passes over all the
starts of a workload, and its smallest time kept, which filters out preemption and bursts
of load on a shared machine. Every workload runs once per seed
(``--seeds``, default 0, 1, 2); medians and success rates are over all starts of all
seeds, and the table also gives the range of the per-seed medians. Writes JSON to
``benchmarks/results/projection.json`` (``projection-quick.json`` with ``--quick``) and a
markdown table next to it, and prints the table.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only cost

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

HERE = Path(__file__).resolve().parent
try:
    import foliation  # noqa: F401
except ImportError:  # running from a source checkout
    sys.path.insert(0, str(HERE.parent / "src"))

from foliation.configuration import ConfigurationSpace  # noqa: E402
from foliation.constraints import (  # noqa: E402
    ComparisonType,
    ExplicitPose,
    ImplicitConstraint,
    Transformation,
)
from foliation.model import CompositeRobot, ModelSpec  # noqa: E402
from foliation.paths.path import StraightPath  # noqa: E402
from foliation.paths.projectors import (  # noqa: E402
    DichotomyProjector,
    GlobalProjector,
    ProgressiveProjector,
)
from foliation.solver import Solver, SolverOptions  # noqa: E402

sys.path.insert(0, str(HERE))
from common import machine  # noqa: E402

UR = "package://example-robot-data/robots/ur_description/"
BALL = "pokeball/root_joint"
BALL_FRAME = "pokeball/base_link"
WRIST = "ur5/wrist_3_joint"
TOOL = "ur5/tool0"
GRASP = pin.XYZQUATToSE3(np.array([0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]))
BALL_START = np.array([0.3, 0.0, 0.025, 0, 0, 0, 1.0])


def build():
    robot = CompositeRobot.build([
        ModelSpec("ur5", UR + "urdf/ur5_gripper.urdf", UR + "srdf/ur5_gripper.srdf"),
        ModelSpec("pokeball", "package://foliation/scenes/pokeball.urdf", root_joint="freeflyer",
                  kind="object"),
    ])
    space = ConfigurationSpace(robot.model)
    space.set_bounds(BALL, [-0.4, 0.4, -0.4, 0.4, -0.1, 2])
    return robot, space


def timed(fn, repeat):
    best_cpu = best_wall = float("inf")
    out = None
    for _ in range(repeat):
        c0, w0 = time.process_time_ns(), time.perf_counter_ns()
        out = fn()
        c1, w1 = time.process_time_ns(), time.perf_counter_ns()
        best_cpu = min(best_cpu, (c1 - c0) * 1e-3)
        best_wall = min(best_wall, (w1 - w0) * 1e-3)
    return out, best_cpu, best_wall


def summary(name, cpu, wall, ok, iters=None, extra=None):
    """One workload of one seed; the raw samples are kept under ``_samples`` for
    :func:`merge`."""
    cpu, wall, ok = np.array(cpu), np.array(wall), np.array(ok, dtype=bool)
    row = {
        "workload": name,
        "n": int(ok.size),
        "success_rate": float(ok.mean()) if ok.size else 0.0,
        "median_cpu_us": float(np.median(cpu)),
        "median_wall_us": float(np.median(wall)),
        "median_cpu_us_success": float(np.median(cpu[ok])) if ok.any() else None,
        "p90_cpu_us": float(np.percentile(cpu, 90)),
    }
    samples = {"cpu": cpu, "wall": wall, "ok": ok}
    if iters is not None:
        row["median_iterations"] = float(np.median(iters))
        samples["iters"] = np.array(iters)
    if extra:
        row.update({k: v for k, v in extra.items() if not k.startswith("_")})
        samples.update({k[1:]: np.array(v) for k, v in extra.items() if k.startswith("_")})
    row["_samples"] = samples
    return row


def merge(per_seed):
    """Rows of the same workload over several seeds: statistics over all their starts,
    with the per-seed medians."""
    first = per_seed[0]
    S = {k: np.concatenate([r["_samples"][k] for r in per_seed]) for k in first["_samples"]}
    cpu, wall, ok = S["cpu"], S["wall"], S["ok"].astype(bool)
    row = {k: v for k, v in first.items() if k != "_samples"}
    row.update({
        "n": int(ok.size),
        "seeds": len(per_seed),
        "success_rate": float(ok.mean()) if ok.size else 0.0,
        "median_cpu_us": float(np.median(cpu)),
        "median_wall_us": float(np.median(wall)),
        "median_cpu_us_success": float(np.median(cpu[ok])) if ok.any() else None,
        "p90_cpu_us": float(np.percentile(cpu, 90)),
        "per_seed_median_cpu_us": [r["median_cpu_us"] for r in per_seed],
    })
    if "iters" in S:
        row["median_iterations"] = float(np.median(S["iters"]))
    if "cpu_nostop" in S:
        ok0 = S["ok_nostop"].astype(bool)
        row["nostop_success_rate"] = float(ok0.mean())
        row["nostop_median_cpu_us"] = float(np.median(S["cpu_nostop"]))
        row["nostop_median_wall_us"] = float(np.median(S["wall_nostop"]))
        row["ratio_to_nostop"] = row["median_cpu_us"] / row["nostop_median_cpu_us"]
        row["median_per_start_ratio_to_nostop"] = float(np.median(cpu / S["cpu_nostop"]))
        row["per_seed_nostop_median_cpu_us"] = [float(np.median(r["_samples"]["cpu_nostop"]))
                                                for r in per_seed]
    if "inb" in S:
        row["ball_within_bounds_rate"] = float(np.mean(S["inb"]))
    if "per_len" in S:
        row["median_cpu_us_per_unit_length"] = float(np.median(S["per_len"]))
        row["median_path_length"] = float(np.median(S["length"]))
        row["median_projections"] = float(np.median(S["nproj"]))
        row["mean_fraction"] = float(np.mean(S["frac"]))
    return row


def timed_passes(jobs, repeat):
    """Run every job (a callable) ``repeat`` times, in passes over all the jobs, and keep
    each job's smallest CPU and wall times: a burst of load from other processes then
    spoils one run of a job, not all of them. Returns ``(results, cpu_us, wall_us)``."""
    out = [None] * len(jobs)
    cpu = [float("inf")] * len(jobs)
    wall = [float("inf")] * len(jobs)
    for _ in range(repeat):
        for k, fn in enumerate(jobs):
            c0, w0 = time.process_time_ns(), time.perf_counter_ns()
            out[k] = fn()
            c1, w1 = time.process_time_ns(), time.perf_counter_ns()
            cpu[k] = min(cpu[k], (c1 - c0) * 1e-3)
            wall[k] = min(wall[k], (w1 - w0) * 1e-3)
    return out, cpu, wall


def bench_tool_pose(space, rng, n, repeat):
    tool = Transformation(space, TOOL)
    jobs, targets = [], []
    for _ in range(n):
        qt = space.random(rng)
        T = tool.placement(qt)
        q0 = qt.copy()
        q0[:6] += rng.uniform(-0.5, 0.5, 6)
        q0 = space.clamp(q0)
        solver = Solver(space, [ImplicitConstraint(Transformation(space, TOOL, offset1=T))])
        jobs.append(lambda solver=solver, q0=q0: solver.solve(q0))
        targets.append(T)
    res, cpu, wall = timed_passes(jobs, repeat)
    ok = [r.success and tool.placement(r.q).isApprox(T, 1e-3) for r, T in zip(res, targets)]
    return summary("a. UR5 tool0 onto a reachable pose (+-0.5 rad starts)", cpu, wall, ok,
                   [r.iterations for r in res], {"target_us": 200, "target_success": 0.95})


def bench_grasp_explicit(space, rng, n, repeat):
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    solver = Solver(space, explicit=[grasp])
    check = grasp.implicit()
    starts = [space.random(rng) for _ in range(n)]
    res, cpu, wall = timed_passes([lambda q0=q0: solver.solve(q0) for q0 in starts], repeat)
    ok = [check.is_satisfied(r.q, 1e-9) for r in res]
    inb = [r.success for r in res]
    return summary("b. UR5 + ball grasp, explicit substitution", cpu, wall, ok, None,
                   {"target_us": 50, "ball_within_bounds_rate": float(np.mean(inb)), "_inb": inb})


def transition_constraints(space):
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    level = ImplicitConstraint(Transformation(space, BALL_FRAME, mask=[0, 0, 1, 1, 1, 0]),
                               ComparisonType.EQUALITY, rhs=[0.025, 0, 0])
    leaf = ImplicitConstraint(Transformation(space, BALL_FRAME, mask=[1, 1, 0, 0, 0, 1]),
                              ComparisonType.EQUALITY, rhs=[0.3, 0.0, 0.0], constant_rhs=False)
    return grasp, level, leaf


def bench_transition(space, rng, n, repeat, explicit_ball):
    grasp, level, leaf = transition_constraints(space)
    try:
        options = [None, SolverOptions(min_predicted_decrease=0.0)]
    except TypeError:  # a source tree from before the local-minimum stop (before/after runs)
        options = [None]
    if explicit_ball:
        place = ExplicitPose(space, BALL, None, pin.XYZQUATToSE3(BALL_START))
        solvers = [Solver(space, [grasp.implicit()], explicit=[place], options=o) for o in options]
        name = "c'. grasp-ball target, ball pose substituted, grasp implicit over the arm"
    else:
        solvers = [Solver(space, [grasp.implicit(), level, leaf], options=o) for o in options]
        name = "c. grasp-ball target (grasp + placement leaf), all implicit"
    checks = [grasp.implicit(), level, leaf]
    lo, hi = space.lower[:6], space.upper[:6]
    starts = [np.r_[rng.uniform(lo, hi), BALL_START] for _ in range(n)]
    # both variants on each start, one after the other, in every pass
    jobs = [lambda s=s, q0=q0: s.solve(q0) for q0 in starts for s in solvers]
    res, cpu, wall = timed_passes(jobs, repeat)
    ok = [r.success and all(k.is_satisfied(r.q, 2e-4) for k in checks) for r in res]
    k = len(solvers)
    extra = {"hpp_success": 0.13, "hpp_median_us": 1050}
    if k == 2:
        extra.update({"_cpu_nostop": cpu[1::2], "_wall_nostop": wall[1::2], "_ok_nostop": ok[1::2]})
    return summary(name, cpu[0::k], wall[0::k], ok[0::k], [r.iterations for r in res[0::k]], extra)


def bench_paths(robot, rng, n, repeat):
    space = ConfigurationSpace(robot.model)
    space.set_bounds(BALL, [-2, 2, -2, 2, -2, 2])
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    solver = Solver(space, [grasp.implicit()])
    paths = []
    lo, hi = space.lower[:6], space.upper[:6]
    while len(paths) < n:
        a = rng.uniform(lo, hi)
        b = np.clip(a + rng.uniform(-0.3, 0.3, 6), lo, hi)
        qa = grasp.apply(np.r_[a, np.zeros(6), 1.0])
        qb = grasp.apply(np.r_[b, np.zeros(6), 1.0])
        paths.append(StraightPath(space, qa, qb))
    rows = []
    for cls in (ProgressiveProjector, DichotomyProjector, GlobalProjector):
        proj = cls(solver, step=0.05)
        per_len, cpu, wall, ok, frac, nproj = [], [], [], [], [], []
        for p in paths:
            res, c, w = timed(lambda: proj.project(p), max(1, repeat - 1))
            L = max(p.length, 1e-9)
            per_len.append(c / L), cpu.append(c), wall.append(w)
            ok.append(res.complete), frac.append(res.fraction), nproj.append(res.projections)
        row = summary(f"d. transfer path, {cls.__name__} (step 0.05)", cpu, wall, ok, None, {
            "median_cpu_us_per_unit_length": float(np.median(per_len)),
            "median_path_length": float(np.median([p.length for p in paths])),
            "median_projections": float(np.median(nproj)),
            "mean_fraction": float(np.mean(frac)),
            "_per_len": per_len, "_length": [p.length for p in paths], "_nproj": nproj,
            "_frac": frac,
        })
        rows.append(row)
    return rows


def markdown(rows, meta):
    seeds = ", ".join(str(s) for s in meta["seeds"])
    lines = [f"Projection benchmark ({meta['date']}, commit {meta['commit']}, {meta['machine']}, seeds {seeds}, "
             f"{'quick' if meta['quick'] else 'full'}; min of {meta['repeat']} runs per start, "
             "medians over the starts of all seeds, per-seed medians in brackets; load average "
             f"{meta['load_average'][0]:.1f} at the end)", "",
             "| workload | n | success | median CPU (us) | median wall (us) | median CPU, successes (us) "
             "| iterations | notes |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        notes = []
        if "target_us" in r:
            notes.append(f"target < {r['target_us']} us")
        if "target_success" in r:
            notes.append(f"success >= {r['target_success']:.0%}")
        if "hpp_success" in r:
            notes.append(f"HPP: {r['hpp_success']:.0%}, {r['hpp_median_us'] / 1000:.2f} ms")
        if "ball_within_bounds_rate" in r:
            notes.append(f"ball within bounds {r['ball_within_bounds_rate']:.0%}")
        if "median_cpu_us_per_unit_length" in r:
            notes.append(f"{r['median_cpu_us_per_unit_length'] / 1000:.2f} ms per unit length, "
                         f"{r['median_projections']:.0f} projections, "
                         f"length {r['median_path_length']:.2f}")
        if "nostop_median_cpu_us" in r:
            notes.append(f"without the local-minimum stop: {r['nostop_success_rate']:.1%}, "
                         f"{r['nostop_median_cpu_us']:.0f} us CPU "
                         f"[{' '.join(f'{x:.0f}' for x in r['per_seed_nostop_median_cpu_us'])}], "
                         f"ratio {r['ratio_to_nostop']:.2f}")
        succ_cpu = r["median_cpu_us_success"]
        per_seed = " ".join(f"{x:.0f}" for x in r.get("per_seed_median_cpu_us", []))
        success = f"{r['success_rate']:.1%}" if "nostop_success_rate" in r else f"{r['success_rate']:.0%}"
        lines.append(
            f"| {r['workload']} | {r['n']} | {success} | {r['median_cpu_us']:.0f} [{per_seed}] | "
            f"{r['median_wall_us']:.0f} | {'-' if succ_cpu is None else f'{succ_cpu:.0f}'} | "
            f"{r.get('median_iterations', '-')} | {'; '.join(notes)} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer samples")
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated seeds (default 0,1,2)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per start (the fastest is kept)")
    ap.add_argument("--output", type=Path, default=None,
                    help="JSON file (default results/projection.json, projection-quick.json with --quick)")
    args = ap.parse_args(argv)
    try:
        seeds = [int(x) for x in args.seeds.split(",") if x.strip()]
    except ValueError:
        ap.error(f"--seeds: expected comma-separated integers, got {args.seeds!r}")
    if not seeds:
        ap.error("--seeds: at least one seed")
    if args.output is None:
        args.output = HERE / "results" / ("projection-quick.json" if args.quick else "projection.json")
    n = 100 if args.quick else 500
    n_paths = 10 if args.quick else 40
    robot, space = build()
    per_seed = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        rows = [
            bench_tool_pose(space, rng, n, args.repeat),
            bench_grasp_explicit(space, rng, n, args.repeat),
            bench_transition(space, rng, n, args.repeat, explicit_ball=False),
            bench_transition(space, rng, n, args.repeat, explicit_ball=True),
        ]
        rows += bench_paths(robot, rng, n_paths, args.repeat)
        per_seed.append(rows)
    rows = [merge([rs[k] for rs in per_seed]) for k in range(len(per_seed[0]))]
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "machine": f"{platform.machine()}, {os.cpu_count()} cpus, python {platform.python_version()}, "
                   f"pin {pin.__version__}",
        "commit": machine()["commit"],  # of the benchmark script's tree
        "foliation_source": str(Path(sys.modules["foliation"].__file__).parent),
        "seeds": seeds, "quick": args.quick, "repeat": args.repeat,
        "load_average": list(os.getloadavg()),
        "solver_options": {k: (v.name if hasattr(v, "name") else v)
                           for k, v in SolverOptions().__dict__.items()},
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({"meta": meta, "results": rows}, indent=2) + "\n")
    md = markdown(rows, meta)
    args.output.with_suffix(".md").write_text(md)
    sys.stdout.write(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
