"""Manipulation RRT on the course practicals (grasp-ball, grasp-ball-in-box), their
factory-generated versions and HPP's ur3-spheres benchmark.

    python benchmarks/bench_manipulation.py            # 20 seeds, budgets 30 s / 60 s CPU
    python benchmarks/bench_manipulation.py --quick    # 5 seeds, budgets 10 s / 20 s
    python benchmarks/bench_manipulation.py --problems grasp-ball --validations certified
    python benchmarks/bench_manipulation.py --problems ur3-spheres --validations certified
    python benchmarks/bench_manipulation.py --problems grasp-ball-in-box --validations discretized \
        --step 0.01 --local-targets 0 0.5                # the planner option against its baseline

Each run is a fresh process (``--one`` mode), so that runs do not share caches. Medians
over all runs, failures counted at the budget. Per-transition statistics (chosen,
successes, failures by reason) are summed over the runs. If an HPP results file exists
(``benchmarks/hpp/run_hpp.py``), the table gives HPP's median for the same problem with
the matching validation (certified <-> Dichotomy, discretized <-> Discretized) and the ratio.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import fmt, hpp_summary_rows, machine, summarize, write  # noqa: E402

BUDGETS = {"grasp-ball": 30.0, "grasp-ball-in-box": 60.0, "grasp-ball-factory": 30.0,
           "grasp-ball-in-box-factory": 60.0, "ur3-spheres": 60.0}
QUICK_BUDGETS = {"grasp-ball": 10.0, "grasp-ball-in-box": 20.0, "grasp-ball-factory": 10.0,
                 "grasp-ball-in-box-factory": 20.0, "ur3-spheres": 20.0}
HPP_NAMES = {p: p for p in BUDGETS}


def run_one(problem: str, validation: str, step: float, seed: int, budget: float,
            local_targets: float | None = None) -> dict:
    from foliation.manipulation.planner import ManipulationRRT
    from foliation.planners import PlannerOptions
    from foliation.problems import ValidationSettings, load_problem, resolve_problem

    spec = load_problem(resolve_problem(problem))
    pb = spec.build(ValidationSettings(method=validation, step=step))
    kw = spec.planner.settings
    if local_targets is not None:
        kw["local_targets"] = local_targets
    r = ManipulationRRT(pb, PlannerOptions(time_limit=budget, clock="cpu"), **kw).solve(
        np.random.default_rng(seed))
    return {"seed": seed, "solved": r.solved, "cpu_time_s": r.stats.cpu_time_s,
            "wall_time_s": r.stats.wall_time_s, "nodes": r.stats.nodes,
            "iterations": r.stats.iterations, "collision_checks": r.stats.collision_checks,
            "length": r.path.length if r.solved else None, "length_optimized": None,
            "transitions": r.transition_stats, "solution": r.transitions if r.solved else None,
            "local_targets": kw["local_targets"]}


def hpp_rows() -> dict:
    return {(row["problem"], row["validation"], row.get("step")): row for row in hpp_summary_rows()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--problems", nargs="*", default=list(BUDGETS), choices=list(BUDGETS))
    ap.add_argument("--validations", nargs="*", default=["certified", "discretized"])
    ap.add_argument("--step", type=float, default=0.05, help="discretized validation step")
    ap.add_argument("--out", help="results name (default manipulation or manipulation-quick)")
    ap.add_argument("--local-targets", type=float, nargs="*", default=[None],
                    help="values of the planner's local_targets to run (default: the problem file's)")
    ap.add_argument("--one", nargs=4, metavar=("PROBLEM", "VALIDATION", "SEED", "BUDGET"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        p, v, s, b = args.one
        print(json.dumps(run_one(p, v, args.step, int(s), float(b), args.local_targets[0])))
        return
    seeds = args.seeds or (5 if args.quick else 20)
    budgets = QUICK_BUDGETS if args.quick else BUDGETS
    hpp = hpp_rows()
    payload = {"machine": machine(), "seeds": seeds, "results": []}
    rows = []
    for problem, validation, lt in [(p, v, x) for p in args.problems for v in args.validations
                                    for x in args.local_targets]:
        budget = budgets[problem]
        runs = []
        for seed in range(seeds):
            cmd = [sys.executable, __file__, "--step", str(args.step), "--one",
                   problem, validation, str(seed), str(budget)]
            if lt is not None:
                cmd += ["--local-targets", str(lt)]
            out = subprocess.run(cmd, capture_output=True, text=True)
            if out.returncode != 0:
                runs.append({"seed": seed, "solved": False, "cpu_time_s": budget,
                             "wall_time_s": budget, "nodes": 0, "error": out.stderr[-2000:]})
            else:
                runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
            print(problem, validation, seed, runs[-1]["solved"], round(runs[-1]["cpu_time_s"], 2),
                  file=sys.stderr, flush=True)
        summ = summarize(runs, budget)
        tstats: dict = {}
        for r in runs:
            for name, st in (r.get("transitions") or {}).items():
                acc = tstats.setdefault(name, {"chosen": 0, "success": 0, "target_projection": 0,
                                               "path_projection": 0, "collision": 0})
                acc["chosen"] += st["chosen"]
                acc["success"] += st["success"]
                for k, v in st["failures"].items():
                    acc[k] += v
        hkey = (HPP_NAMES[problem], "dichotomy" if validation == "certified" else "discretized",
                None if validation == "certified" else args.step)
        h = hpp.get(hkey)
        summ["hpp"] = ({"solved": h["solved"], "runs": h["runs"], "cpu_median_s": h["median_cpu_s"],
                        "budget_s": h.get("cpu_budget_s")} if h else None)
        summ["ratio_to_hpp"] = summ["cpu_median_s"] / h["median_cpu_s"] if h else None
        lt_used = runs[0].get("local_targets", lt) if runs else lt
        payload["results"].append({"problem": problem, "validation": validation,
                                   "local_targets": lt_used,
                                   "step": args.step if validation == "discretized" else None,
                                   "budget_cpu_s": budget, "summary": summ,
                                   "transition_stats": tstats, "runs": runs})
        hs = f"{h['solved']}/{h['runs']}, {fmt(h['median_cpu_s'])}" if h else "-"
        rows.append(f"| {problem} | {validation}{' ' + str(args.step) if validation == 'discretized' else ''} | "
                    f"{fmt(lt_used)} | {budget:g} | {summ['solved']}/{summ['runs']} | {fmt(summ['cpu_median_s'])} | "
                    f"{fmt(summ['cpu_max_s'])} | {fmt(summ['wall_median_s'])} | "
                    f"{fmt(summ['nodes_median'])} | {hs} | {fmt(summ['ratio_to_hpp'])} |")
        print(rows[-1], flush=True)
    m = payload["machine"]
    lines = [f"# Manipulation RRT ({m['date']}, commit {m['commit']}, {m['cpus']} CPUs)", "",
             f"{seeds} seeds per row, one process per run; CPU budgets per problem; medians over all "
             "runs with failures counted at the budget. HPP: ManipulationPlanner, Progressive "
             "projector 0.1, Dichotomy (vs certified) or Discretized (vs discretized); pyhpp cannot "
             "exclude the gripper-ball pairs per transition, which handicaps its continuous validation.",
             "",
             "| problem | validation | local_targets | budget (s) | solved | CPU median (s) | CPU max (s) | "
             "wall median (s) | nodes | HPP solved, CPU median (s) | ratio to HPP |",
             "|---|---|---|---|---|---|---|---|---|---|---|", *rows, ""]
    for res in payload["results"]:
        lines.append(f"Transitions, {res['problem']} ({res['validation']}, local_targets "
                     f"{fmt(res['local_targets'])}): chosen / success / "
                     "failures (target projection, path projection, collision), summed over runs")
        lines.append("")
        lines.append("| transition | chosen | success | target | path | collision |")
        lines.append("|---|---|---|---|---|---|")
        for name, st in res["transition_stats"].items():
            lines.append(f"| {name} | {st['chosen']} | {st['success']} | {st['target_projection']} | "
                         f"{st['path_projection']} | {st['collision']} |")
        lines.append("")
    table = "\n".join(lines)
    out = write(args.out or ("manipulation-quick" if args.quick else "manipulation"), payload, table)
    print(table)
    print(f"written {out}")


if __name__ == "__main__":
    main()
