"""Motion planners on ur5-obstacles: success, CPU and wall time, nodes, path lengths.

    python benchmarks/bench_planners.py            # 20 seeds, budget 30 s CPU
    python benchmarks/bench_planners.py --quick    # 5 seeds, budget 10 s CPU

Medians over all runs, failures counted at the budget. Each run builds the problem anew
and uses ``np.random.default_rng(seed)``. If an HPP results file for ur5-obstacles exists
(``benchmarks/hpp/run_hpp.py``), the table adds the ratio to HPP's median CPU time for the
matching planner and validation kind.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import fmt, hpp_summary_rows, machine, summarize, write  # noqa: E402

from foliation.optimization.shortcut import random_shortcut  # noqa: E402
from foliation.planners import PlannerOptions, make_planner  # noqa: E402
from foliation.problems import ValidationSettings, load_problem, resolve_problem  # noqa: E402

SETTINGS = [("birrt", "certified"), ("birrt", "discretized"), ("diffusing", "certified"),
            ("diffusing", "discretized")]
HPP_VALIDATION = {"certified": "dichotomy", "discretized": "discretized"}


def run_one(spec, planner, method, seed, budget):
    problem = spec.build(ValidationSettings(method=method, step=0.05))
    res = make_planner(planner, problem, PlannerOptions(time_limit=budget, clock="cpu")).solve(
        np.random.default_rng(seed))
    out = {"seed": seed, "solved": res.solved, "cpu_time_s": res.stats.cpu_time_s,
           "wall_time_s": res.stats.wall_time_s, "nodes": res.stats.nodes,
           "iterations": res.stats.iterations, "collision_checks": res.stats.collision_checks,
           "length": None, "length_optimized": None, "shortcut_cpu_s": None}
    if res.solved:
        t = time.process_time()
        short = random_shortcut(problem, res.path, np.random.default_rng(seed))
        out.update(length=res.path.length, length_optimized=short.length,
                   shortcut_cpu_s=time.process_time() - t)
    return out


def hpp_medians() -> dict:
    """HPP's median CPU per (planner, validation) on ur5-obstacles, newest file first."""
    return {(row["planner"], row["validation"]): (row["median_cpu_s"], row["runs"], row["solved"])
            for row in hpp_summary_rows() if row.get("problem") == "ur5-obstacles"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--budget", type=float)
    ap.add_argument("--settings", nargs="*", help="planner:validation, e.g. birrt:certified")
    args = ap.parse_args(argv)
    seeds = args.seeds or (5 if args.quick else 20)
    budget = args.budget or (10.0 if args.quick else 30.0)
    settings = [tuple(s.split(":")) for s in args.settings] if args.settings else SETTINGS
    spec = load_problem(resolve_problem("ur5-obstacles"))
    hpp = hpp_medians()
    rows, payload = [], {"machine": machine(), "problem": "ur5-obstacles", "budget_cpu_s": budget,
                         "seeds": seeds, "results": []}
    for planner, method in settings:
        runs = [run_one(spec, planner, method, s, budget) for s in range(seeds)]
        summ = summarize(runs, budget)
        h = hpp.get((planner, HPP_VALIDATION[method]))
        summ["hpp_cpu_median_s"] = h[0] if h else None
        summ["ratio_to_hpp"] = summ["cpu_median_s"] / h[0] if h else None
        sc = [r["shortcut_cpu_s"] for r in runs if r["shortcut_cpu_s"] is not None]
        summ["shortcut_cpu_median_s"] = float(np.median(sc)) if sc else None
        payload["results"].append({"planner": planner, "validation": method, "summary": summ,
                                   "runs": runs})
        rows.append(f"| {planner} | {method}{' 0.05' if method == 'discretized' else ''} | "
                    f"{summ['solved']}/{summ['runs']} | {fmt(summ['cpu_median_s'])} | "
                    f"{fmt(summ['cpu_max_s'])} | {fmt(summ['wall_median_s'])} | "
                    f"{fmt(summ['nodes_median'])} | {fmt(summ['length_median'])} | "
                    f"{fmt(summ['length_optimized_median'])} | {fmt(summ['hpp_cpu_median_s'])} | "
                    f"{fmt(summ['ratio_to_hpp'])} |")
        print(rows[-1], flush=True)
    m = payload["machine"]
    table = "\n".join([
        f"# ur5-obstacles planners ({m['date']}, commit {m['commit']}, {m['cpus']} CPUs)",
        "",
        f"{seeds} seeds, budget {budget:g} s CPU; medians over all runs, failures at the budget. "
        "HPP column: BiRRT/Diffusing with Dichotomy (for certified) or Discretized 0.05, "
        "from the newest benchmarks/results/hpp-*.json.",
        "",
        "| planner | validation | solved | CPU median (s) | CPU max (s) | wall median (s) | nodes | "
        "length | length after shortcut | HPP CPU median (s) | ratio to HPP |",
        "|---|---|---|---|---|---|---|---|---|---|---|", *rows])
    out = write("planners-quick" if args.quick else "planners", payload, table)
    print(table)
    print(f"written {out}")


if __name__ == "__main__":
    main()
