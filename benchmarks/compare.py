"""Side by side with HPP: the same problems, settings and CPU budgets, runs interleaved.

    bash benchmarks/hpp/setup_hpp.sh                     # once: HPP 9.0.2 in its own venv
    python benchmarks/compare.py --quick                 # 5 seeds, small budgets, minutes
    python benchmarks/compare.py                         # 20 seeds, the issues' budgets
    python benchmarks/compare.py --problems grasp-ball --seeds 10

Every run is a fresh process (HPP: ``hpp/hpp_solve.py`` in the HPP venv; foliation:
``ours_solve.py``), and for each seed HPP's run and ours follow each other, so that both
sides see the same machine load. Medians over all runs, failures counted at the budget
(CPU seconds, equal for both sides). Writes ``results/compare[-quick].json`` and ``.md``.

Settings (HPP side -> ours):
- ur5-obstacles, BiRRTPlanner / DiffusingPlanner: Discretized 0.05 -> discretized 0.05;
  Dichotomy -> certified.
- grasp-ball, ManipulationPlanner, Progressive projector 0.1: Dichotomy -> certified;
  Discretized 0.05 -> discretized 0.05. pyhpp cannot exclude the gripper-ball pairs per
  transition, which handicaps its continuous validation.
- grasp-ball-in-box, five-state graph: Discretized 0.01 -> discretized 0.01 and certified.
- grasp-ball-factory (graph of HPP's ConstraintGraphFactory on HPP's side, of ours on
  ours), Progressive projector 0.1: Dichotomy -> certified; Discretized 0.05 ->
  discretized 0.05; CPU budget 30 s.
- grasp-ball-in-box-factory: Discretized 0.01 -> discretized 0.01; Dichotomy -> certified;
  60 s.
- ur3-spheres (HPP's benchmark), Progressive projector 0.01 on HPP's side: Dichotomy ->
  certified; 60 s.
Footnotes printed under the table (FOOTNOTES) say where the two sides still differ.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from common import fmt, machine, write  # noqa: E402

VENV = Path(os.environ.get("FOLIATION_HPP_VENV", Path.home() / ".cache/foliation/hpp-venv"))

# (problem, hpp planner, hpp validation, step, our validation, budget, quick budget)
SETTINGS = [
    ("ur5-obstacles", "birrt", "discretized", 0.05, "discretized", 10, 5),
    ("ur5-obstacles", "birrt", "dichotomy", None, "certified", 10, 5),
    ("ur5-obstacles", "diffusing", "discretized", 0.05, "discretized", 10, 5),
    ("ur5-obstacles", "diffusing", "dichotomy", None, "certified", 10, 5),
    ("grasp-ball", "manipulation", "dichotomy", None, "certified", 30, 10),
    ("grasp-ball", "manipulation", "discretized", 0.05, "discretized", 30, 10),
    ("grasp-ball-in-box", "manipulation", "discretized", 0.01, "discretized", 60, 20),
    ("grasp-ball-in-box", "manipulation", "discretized", 0.01, "certified", 60, 20),
    ("grasp-ball-factory", "manipulation", "dichotomy", None, "certified", 30, 10),
    ("grasp-ball-factory", "manipulation", "discretized", 0.05, "discretized", 30, 10),
    ("grasp-ball-in-box-factory", "manipulation", "discretized", 0.01, "discretized", 60, 20),
    ("grasp-ball-in-box-factory", "manipulation", "dichotomy", None, "certified", 60, 20),
    ("ur3-spheres", "manipulation", "dichotomy", None, "certified", 60, 20),
]

# Where HPP's side differs from ours (benchmarks/hpp/README.md has the details).
FOOTNOTES = {
    "pairs": "pyhpp cannot exclude gripper-object pairs per transition: its continuous "
             "validation checks the held object against the fingers (a 2.5 mm gap for the "
             "ball), which slows it down.",
    "factory": "HPP's graph is made by pyhpp's ConstraintGraphFactory from the same "
               "gripper, handle and contact surfaces (placement complement kept from "
               "grasp-while-placed to preplacement, as ours; loops of weight 0 on both sides). "
               "It differs from ours in: its "
               "contact placement leaves the ball 0.07 mm above the ground; Dichotomy "
               "checks collisions only, not joint bounds, so some HPP paths take the held "
               "ball slightly (mm) past its x or y bound.",
    "ur3": "As HPP's benchmark: graph of pyhpp's ConstraintGraphFactory with the "
           "placements given as constraints, plus level-set transitions (weight 10) that "
           "ours does not have (ours takes a chain's new leaf from a node of another "
           "component with probability 0.9 instead); HPP's path projector is "
           "Progressive 0.01, ours progressive 0.1 (ur3-spheres.yaml). HPP's own script "
           "assigns its validation and projector as attributes, which pyhpp ignores; "
           "here they are set.",
}


def footnotes(problem: str, planner: str, hpp_validation: str) -> list:
    """Keys of FOOTNOTES that apply to a row."""
    keys = []
    if planner == "manipulation" and hpp_validation == "dichotomy":
        keys.append("pairs")
    if problem.endswith("-factory"):
        keys.append("factory")
    if problem == "ur3-spheres":
        keys.append("ur3")
    return keys


def run(cmd, budget) -> dict:
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=budget * 4 + 60)
        line = [x for x in out.stdout.strip().splitlines() if x.startswith("{")]
        if out.returncode == 0 and line:
            r = json.loads(line[-1])
            if not isinstance(r.get("cpu_time_s"), (int, float)):
                r["cpu_time_s"] = budget
                r["solved"] = False
            r["solved"] = bool(r.get("solved")) and r["cpu_time_s"] <= budget
            return r
        err = out.stderr[-1500:]
    except subprocess.TimeoutExpired:
        err = "timeout"
    return {"solved": False, "cpu_time_s": budget, "wall_time_s": budget, "nodes": None,
            "error": err}


def summary(runs, budget):
    cpu = [r["cpu_time_s"] if r["solved"] else budget for r in runs]
    wall = [r.get("wall_time_s") or budget for r in runs]
    nodes = [r["nodes"] for r in runs if r.get("nodes") is not None]

    def med(key):  # over the solved runs that have the figure
        xs = [r[key] for r in runs if r["solved"] and isinstance(r.get(key), (int, float))]
        return float(np.median(xs)) if xs else None
    return {"runs": len(runs), "solved": sum(bool(r["solved"]) for r in runs),
            "cpu_median_s": float(np.median(cpu)), "cpu_max_s": float(np.max(cpu)),
            "wall_median_s": float(np.median(wall)), "wall_max_s": float(np.max(wall)),
            "nodes_median": float(np.median(nodes)) if nodes else None,
            "length_median": med("path_length"), "length_optimized_median": med("path_length_optimized"),
            "optimization_cpu_median_s": med("optimization_cpu_s"),
            "errors": [r["error"] for r in runs if r.get("error")][:3]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--problems", nargs="*")
    ap.add_argument("--no-hpp", action="store_true", help="our side only")
    ap.add_argument("--out", help="results name (default compare or compare-quick)")
    args = ap.parse_args(argv)
    seeds = args.seeds or (5 if args.quick else 20)
    hpp_py = VENV / "bin" / "python"
    use_hpp = not args.no_hpp and hpp_py.exists()
    if not use_hpp and not args.no_hpp:
        print(f"HPP venv not found at {VENV}: run benchmarks/hpp/setup_hpp.sh (our side only)",
              file=sys.stderr)
    payload = {"machine": machine(), "seeds": seeds, "rows": []}
    rows, details = [], []
    marks = {}  # footnote key -> number, in order of first use
    for problem, hplanner, hval, step, ours_val, budget, qbudget in SETTINGS:
        if args.problems and problem not in args.problems:
            continue
        b = qbudget if args.quick else budget
        hpp_runs, our_runs = [], []
        for seed in range(1, seeds + 1):
            if use_hpp:
                cmd = [str(hpp_py), str(HERE / "hpp" / "hpp_solve.py"), "--problem", problem,
                       "--seed", str(seed), "--planner", hplanner, "--validation", hval,
                       "--cpu-budget", str(b)]
                if step is not None:
                    cmd += ["--step", str(step)]
                hpp_runs.append(run(cmd, b))
            cmd = [sys.executable, str(HERE / "ours_solve.py"), "--problem", problem, "--seed", str(seed),
                   "--validation", ours_val, "--cpu-budget", str(b)]
            if hplanner != "manipulation":
                cmd += ["--planner", hplanner]
            if ours_val == "discretized":
                cmd += ["--step", str(step)]
            our_runs.append(run(cmd, b))
            print(problem, hplanner, hval, seed,
                  "hpp", hpp_runs[-1]["solved"] if hpp_runs else "-",
                  round(hpp_runs[-1]["cpu_time_s"], 3) if hpp_runs else "-",
                  "ours", our_runs[-1]["solved"], round(our_runs[-1]["cpu_time_s"], 3),
                  file=sys.stderr, flush=True)
        hs = summary(hpp_runs, b) if hpp_runs else None
        us = summary(our_runs, b)
        ratio = us["cpu_median_s"] / hs["cpu_median_s"] if hs and hs["cpu_median_s"] > 0 else None
        keys = footnotes(problem, hplanner, hval)
        payload["rows"].append({"problem": problem, "planner": hplanner, "hpp_validation": hval,
                                "footnotes": [FOOTNOTES[k] for k in keys],
                                "our_validation": ours_val, "step": step, "budget_cpu_s": b,
                                "hpp": hs, "ours": us, "ratio": ratio,
                                "hpp_runs": hpp_runs, "our_runs": our_runs})
        hv = f"{hval}{' ' + str(step) if step else ''}"
        ov = f"{ours_val}{' ' + str(step) if ours_val == 'discretized' else ''}"
        for k in keys:
            marks.setdefault(k, len(marks) + 1)
        note = "".join(f" ({marks[k]})" for k in keys)
        rows.append(f"| {problem} | {hplanner} | {hv}{note} | {ov} | {b:g} | "
                    f"{hs['solved'] if hs else '-'}/{hs['runs'] if hs else '-'} | "
                    f"{fmt(hs['cpu_median_s']) if hs else '-'} | {us['solved']}/{us['runs']} | "
                    f"{fmt(us['cpu_median_s'])} | {fmt(ratio)} | "
                    f"{fmt(hs['nodes_median']) if hs else '-'} / {fmt(us['nodes_median'])} |")
        print(rows[-1], flush=True)

        def side(x):
            if x is None:
                return ["-"] * 6
            return [fmt(x["cpu_max_s"]), fmt(x["wall_median_s"]), fmt(x["wall_max_s"]),
                    fmt(x.get("length_median")), fmt(x.get("length_optimized_median")),
                    fmt(x.get("optimization_cpu_median_s"))]
        details.append(f"| {problem} | {hplanner} | {hv}{note} | {ov} | " + " | ".join(side(hs)) + " | "
                       + " | ".join(side(us)) + " |")
    m = payload["machine"]
    table = "\n".join([
        f"# foliation vs HPP 9.0.2 ({m['date']}, commit {m['commit']}, {m['cpus']} CPUs, "
        f"{m['machine']})", "",
        f"{seeds} seeds per row, each run in its own process, HPP's and ours interleaved per seed. "
        "CPU seconds, medians over all runs, failures counted at the budget.", "",
        "| problem | planner | HPP validation | our validation | budget (s) | HPP solved | "
        "HPP CPU median (s) | ours solved | our CPU median (s) | ratio ours/HPP | nodes HPP / ours |",
        "|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        "Maximum CPU, wall-clock median and maximum (s), and path length (each side's own "
        "configuration-space metric, medians over the solved runs) before and after each side's "
        "path optimizer, with the optimizer's CPU median (s, not counted above):", "",
        "| problem | planner | HPP validation | our validation | HPP CPU max | HPP wall median | "
        "HPP wall max | HPP length | HPP optimized | HPP opt. CPU | our CPU max | our wall median | "
        "our wall max | our length | our optimized | our opt. CPU |",
        "|" + "---|" * 16, *details, "",
        *[f"({n}) {FOOTNOTES[k]}" for k, n in marks.items()], ""])
    out = write(args.out or ("compare-quick" if args.quick else "compare"), payload, table)
    print(table)
    print(f"written {out}")


if __name__ == "__main__":
    main()
