"""Constrained motion planning on ur5-tray (the UR5 carrying a tray) with bi-RRT.

    python benchmarks/bench_constrained.py            # 20 seeds, budget 60 s CPU
    python benchmarks/bench_constrained.py --quick    # 5 seeds, budget 30 s CPU

Success, median and max CPU and wall time (failures counted at the budget), nodes, path
length before and after the random shortcut (the problem file's shortcut iterations;
shortcut paths are projected and certified like the planner's). Each run builds the
problem anew and uses ``np.random.default_rng(seed)``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import fmt, machine, summarize, write  # noqa: E402

from foliation.optimization.shortcut import ShortcutOptions, random_shortcut  # noqa: E402
from foliation.planners import PlannerOptions, make_planner  # noqa: E402
from foliation.problems import load_problem, resolve_problem  # noqa: E402

PROBLEM = "ur5-tray"


def run_one(spec, seed, budget):
    problem = spec.build()
    rng = np.random.default_rng(seed)
    res = make_planner("birrt", problem, PlannerOptions(time_limit=budget, clock="cpu")).solve(rng)
    out = {"seed": seed, "solved": res.solved, "cpu_time_s": res.stats.cpu_time_s,
           "wall_time_s": res.stats.wall_time_s, "nodes": res.stats.nodes,
           "iterations": res.stats.iterations, "collision_checks": res.stats.collision_checks,
           "length": None, "length_optimized": None, "shortcut_cpu_s": None}
    if res.solved:
        t = time.process_time()
        short = random_shortcut(problem, res.path, rng, ShortcutOptions(spec.optimization.shortcut_iterations))
        out.update(length=res.path.length, length_optimized=short.length,
                   shortcut_cpu_s=time.process_time() - t)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--budget", type=float)
    args = ap.parse_args(argv)
    seeds = args.seeds or (5 if args.quick else 20)
    budget = args.budget or (30.0 if args.quick else 60.0)
    spec = load_problem(resolve_problem(PROBLEM))
    runs = []
    for s in range(seeds):
        runs.append(run_one(spec, s, budget))
        r = runs[-1]
        print(f"seed {s}: {'solved' if r['solved'] else 'failed'} {r['cpu_time_s']:.2f} s CPU "
              f"{r['wall_time_s']:.2f} s wall, {r['nodes']} nodes, length {fmt(r['length'])} -> "
              f"{fmt(r['length_optimized'])}", flush=True)
    summ = summarize(runs, budget)
    sc = [r["shortcut_cpu_s"] for r in runs if r["shortcut_cpu_s"] is not None]
    summ["shortcut_cpu_median_s"] = float(np.median(sc)) if sc else None
    summ["nodes_max"] = float(np.max([r["nodes"] for r in runs]))
    payload = {"machine": machine(), "problem": PROBLEM, "planner": "birrt",
               "validation": spec.validation.method, "budget_cpu_s": budget, "seeds": seeds,
               "shortcut_iterations": spec.optimization.shortcut_iterations, "summary": summ, "runs": runs}
    m = payload["machine"]
    table = "\n".join([
        f"# {PROBLEM} constrained planning ({m['date']}, commit {m['commit']}, {m['cpus']} CPUs)",
        "",
        f"bi-RRT, {spec.validation.method} validation, {seeds} seeds, budget {budget:g} s CPU; "
        f"medians over all runs, failures at the budget; shortcut: "
        f"{spec.optimization.shortcut_iterations} iterations.",
        "",
        "| solved | CPU median (s) | CPU max (s) | wall median (s) | wall max (s) | nodes median | "
        "nodes max | length | length after shortcut | shortcut CPU median (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
        f"| {summ['solved']}/{summ['runs']} | {fmt(summ['cpu_median_s'])} | {fmt(summ['cpu_max_s'])} | "
        f"{fmt(summ['wall_median_s'])} | {fmt(summ['wall_max_s'])} | {fmt(summ['nodes_median'])} | "
        f"{fmt(summ['nodes_max'])} | {fmt(summ['length_median'])} | "
        f"{fmt(summ['length_optimized_median'])} | {fmt(summ['shortcut_cpu_median_s'])} |"])
    out = write("constrained-quick" if args.quick else "constrained", payload, table)
    print(table)
    print(f"written {out}")


if __name__ == "__main__":
    main()
