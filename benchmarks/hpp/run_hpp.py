#!/usr/bin/env python3
"""Run HPP 9.0.2 on the benchmark problems, one fresh process per run, and summarise.

Runs under any Python 3.8+ (standard library only); HPP itself runs in the virtual
environment made by ``setup_hpp.sh``, through ``hpp_solve.py``. Examples::

    python benchmarks/hpp/run_hpp.py --quick
    python benchmarks/hpp/run_hpp.py --problems ur5-obstacles --planners birrt \
        --validations discretized --seeds 20
    python benchmarks/hpp/run_hpp.py --problems grasp-ball --validations discretized --seeds 5
    python benchmarks/hpp/run_hpp.py --problems grasp-ball-factory,grasp-ball-in-box-factory,ur3-spheres

Writes ``benchmarks/results/hpp-<date>.json`` (never overwrites: ``-2``, ``-3``... are
appended) and prints a markdown table. CPU statistics count a failure at the budget.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shlex
import signal
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO_ROOT = os.path.dirname(os.path.dirname(HERE))
SOLVER = os.path.join(HERE, "hpp_solve.py")
RESULTS_DIR = os.path.join(REPO_ROOT, "benchmarks", "results")

# Default settings of each problem: planners, validations (with step), CPU budget (s).
PROBLEM_SETTINGS = {
    "ur5-obstacles": {
        "planners": ["birrt", "diffusing"],
        "validations": ["discretized", "dichotomy"],
        "budget": 10.0,
    },
    "grasp-ball": {
        "planners": ["manipulation"],
        "validations": ["dichotomy", "discretized"],
        "budget": 30.0,
    },
    "grasp-ball-in-box": {
        "planners": ["manipulation"],
        "validations": ["discretized", "dichotomy"],
        "budget": 60.0,
    },
    # Graphs made by HPP's ConstraintGraphFactory (see README.md).
    "grasp-ball-factory": {
        "planners": ["manipulation"],
        "validations": ["dichotomy", "discretized"],
        "budget": 30.0,
    },
    "grasp-ball-in-box-factory": {
        "planners": ["manipulation"],
        "validations": ["discretized", "dichotomy"],
        "budget": 60.0,
        "step": 0.01,  # as the course's box script
    },
    "ur3-spheres": {  # as HPP's benchmark: Dichotomy, Progressive projector 0.01
        "planners": ["manipulation"],
        "validations": ["dichotomy"],
        "budget": 60.0,
    },
    # as HPP's benchmark: Progressive validation 0.02, projector 0.05, margins 2 cm
    "construction-set": {
        "planners": ["manipulation"],
        "validations": ["progressive"],
        "budget": 60.0,
    },
    # ur3-spheres with a third sphere, moved around a cycle (benchmarks/results/task-planner.md)
    "ur3-three-spheres": {
        "planners": ["manipulation", "states-path-finder"],
        "validations": ["dichotomy"],
        "budget": 60.0,
    },
}
DEFAULT_STEP = 0.05  # discretized validation step of a problem that names none
SUPPORTED_PLANNERS = {
    "ur5-obstacles": ("birrt", "diffusing"),
    "grasp-ball": ("manipulation",),
    "grasp-ball-in-box": ("manipulation",),
    "grasp-ball-factory": ("manipulation",),
    "grasp-ball-in-box-factory": ("manipulation",),
    "ur3-spheres": ("manipulation", "states-path-finder"),
    "construction-set": ("manipulation", "states-path-finder"),
    "ur3-three-spheres": ("manipulation", "states-path-finder"),
}
VALIDATIONS = ("discretized", "dichotomy", "progressive")
QUICK = {  # --quick: the headline setting of each problem, 3 seeds
    "ur5-obstacles": {"planners": ["birrt"], "validations": ["discretized"]},
    "grasp-ball": {"planners": ["manipulation"], "validations": ["discretized"]},
    "grasp-ball-in-box": {"planners": ["manipulation"], "validations": ["discretized"]},
    "grasp-ball-factory": {"planners": ["manipulation"], "validations": ["discretized"]},
    "grasp-ball-in-box-factory": {"planners": ["manipulation"], "validations": ["discretized"]},
    "ur3-spheres": {"planners": ["manipulation"], "validations": ["dichotomy"]},
    "construction-set": {"planners": ["manipulation"], "validations": ["progressive"]},
    "ur3-three-spheres": {"planners": ["states-path-finder"], "validations": ["dichotomy"]},
}


def default_venv_python() -> str:
    venv = os.environ.get("FOLIATION_HPP_VENV") or os.path.join(
        os.path.expanduser("~"), ".cache", "foliation", "hpp-venv"
    )
    return os.path.join(venv, "bin", "python")


def split_list(values):
    out = []
    for v in values or []:
        out.extend(x for x in v.split(",") if x)
    return out


def run_one(python: str, problem: str, planner: str, validation: str, step: float,
            seed: int, budget: float, extra: list) -> dict:
    cmd = [python, SOLVER, "--problem", problem, "--seed", str(seed), "--planner", planner,
           "--validation", validation, "--step", repr(step), "--cpu-budget", repr(budget)]
    cmd += extra
    timeout = 3.0 * budget + 90.0  # wall clock, generous: the solver stops on CPU time
    base = {"problem": problem, "planner": planner, "validation": validation,
            "step": step if validation == "discretized" else None, "seed": seed,
            "solved": False, "cpu_time_s": None, "wall_time_s": None, "nodes": None,
            "path_length": None, "cpu_budget_s": budget}
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, cwd=REPO_ROOT)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # this run's own process group only
        out, err = proc.communicate()
        base.update(error=f"killed after {timeout:.0f} s wall clock", returncode=None,
                    cpu_time_s=budget, wall_time_s=round(time.perf_counter() - t0, 3))
        return base
    lines = [ln for ln in out.splitlines() if ln.startswith("{")]
    if not lines:
        tail = " | ".join(err.strip().splitlines()[-3:])
        base.update(error=f"no JSON from hpp_solve.py (exit code {proc.returncode}): {tail}",
                    returncode=proc.returncode, cpu_time_s=budget)
        return base
    try:
        rec = json.loads(lines[-1])
    except json.JSONDecodeError as e:
        base.update(error=f"bad JSON from hpp_solve.py: {e}", returncode=proc.returncode)
        return base
    rec["returncode"] = proc.returncode
    return rec


def cpu_at_budget(r: dict) -> float:
    budget = float(r.get("cpu_budget_s") or 0.0)
    if r.get("solved") and r.get("cpu_time_s") is not None:
        return float(r["cpu_time_s"])
    return budget


def summarise(runs: list) -> list:
    groups = {}
    for r in runs:
        key = (r["problem"], r["planner"], r["validation"], r.get("step"))
        groups.setdefault(key, []).append(r)
    rows = []
    for (problem, planner, validation, step), rs in groups.items():
        solved = [r for r in rs if r.get("solved")]
        cpus = [cpu_at_budget(r) for r in rs]
        walls = [r["wall_time_s"] for r in rs if r.get("wall_time_s") is not None]
        nodes = [r["nodes"] for r in solved if r.get("nodes") is not None]
        lengths = [r["path_length"] for r in solved if r.get("path_length") is not None]
        bad = [r for r in solved if (r.get("path_check") or {}).get("invalid")]
        # refused only for joint bounds (Dichotomy checks collisions only)
        bounds_only = [r for r in bad if r["path_check"].get("out_of_bounds") is not None
                       and r["path_check"]["out_of_bounds"] == r["path_check"]["invalid"]]
        errors = sorted({r["error"] for r in rs if r.get("error")})
        rows.append({
            "problem": problem, "planner": planner, "validation": validation, "step": step,
            "tolerance": rs[0].get("tolerance"),
            "cpu_budget_s": rs[0].get("cpu_budget_s"), "runs": len(rs),
            "solved": len(solved),
            "median_cpu_s": statistics.median(cpus) if cpus else None,
            "max_cpu_s": max(cpus) if cpus else None,
            "median_wall_s": statistics.median(walls) if walls else None,
            "median_nodes": statistics.median(nodes) if nodes else None,
            "median_path_length": statistics.median(lengths) if lengths else None,
            "paths_with_invalid_samples": len(bad),
            "paths_out_of_bounds_only": len(bounds_only),
            "errors": errors[:5],
        })
    return rows


def fmt(x, digits=3):
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}" if abs(x) < 1e4 else f"{x:.0f}"
    return str(x)


def bad_paths(row: dict) -> str:
    n, b = row["paths_with_invalid_samples"], row.get("paths_out_of_bounds_only") or 0
    return f"{n} ({b} bounds only)" if b else str(n)


def markdown(rows: list) -> str:
    head = ("| problem | planner | validation | budget (CPU s) | success | median CPU (s) "
            "| max CPU (s) | median wall (s) | median nodes | median length | bad paths |")
    sep = "|" + "---|" * 11
    out = [head, sep]
    for r in rows:
        val = r["validation"]
        if r["step"] is not None:
            val += f" {r['step']:g}"
        elif r.get("tolerance") is not None:
            val += f" (tol {r['tolerance']:g})"
        out.append("| {} | {} | {} | {} | {}/{} | {} | {} | {} | {} | {} | {} |".format(
            r["problem"], r["planner"], val, fmt(r["cpu_budget_s"]), r["solved"], r["runs"],
            fmt(r["median_cpu_s"]), fmt(r["max_cpu_s"]), fmt(r["median_wall_s"]),
            fmt(r["median_nodes"]), fmt(r["median_path_length"]), bad_paths(r)))
    out.append("")
    out.append("CPU statistics count a failure at the budget; nodes and length are over the "
               "solved runs; bad paths = solved runs whose path, re-checked at 2001 samples, "
               "has an invalid configuration; \"bounds only\": of them, paths whose invalid "
               "samples all break a joint bound and none collides.")
    return "\n".join(out)


def output_path(explicit):
    if explicit:
        return explicit
    os.makedirs(RESULTS_DIR, exist_ok=True)
    base = os.path.join(RESULTS_DIR, f"hpp-{dt.date.today().isoformat()}")
    path, k = base + ".json", 2
    while os.path.exists(path):
        path, k = f"{base}-{k}.json", k + 1
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problems", action="append",
                    help="comma-separated; default: " + ",".join(PROBLEM_SETTINGS))
    ap.add_argument("--planners", action="append",
                    help="comma-separated, instead of each problem's defaults (planners a "
                         "problem does not support are skipped)")
    ap.add_argument("--validations", action="append",
                    help="comma-separated, instead of the defaults: " + ",".join(VALIDATIONS))
    ap.add_argument("--seeds", type=int, default=None,
                    help="number of seeds, run as 1..N (libc srand: 0 and 1 are the same "
                         "seed); default 20, 3 with --quick")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true",
                    help="headline setting of each problem only, 3 seeds")
    ap.add_argument("--step", type=float, default=None,
                    help="discretized validation step (default: the problem's, 0.01 on "
                         "grasp-ball-in-box-factory, 0.05 elsewhere)")
    ap.add_argument("--cpu-budget", type=float, default=None,
                    help="override the per-problem CPU budget (s)")
    ap.add_argument("--python", default=None,
                    help="python of the HPP venv (default: $FOLIATION_HPP_VENV/bin/python "
                         "or ~/.cache/foliation/hpp-venv/bin/python)")
    ap.add_argument("--out", default=None, help="result file (default benchmarks/results/"
                                                "hpp-<date>.json)")
    ap.add_argument("--solver-arg", action="append", default=[],
                    help="extra argument passed to hpp_solve.py (repeatable), e.g. "
                         "--solver-arg=--solve-mode=solve")
    args = ap.parse_args(argv)

    python = args.python or default_venv_python()
    if not os.path.exists(python):
        sys.stderr.write(f"run_hpp.py: {python} not found; run "
                         f"'bash benchmarks/hpp/setup_hpp.sh' first\n")
        return 2
    problems = split_list(args.problems) or list(PROBLEM_SETTINGS)
    for p in problems:
        if p not in PROBLEM_SETTINGS:
            ap.error(f"unknown problem {p!r}; known: {', '.join(PROBLEM_SETTINGS)}")
    n_seeds = args.seeds if args.seeds is not None else (3 if args.quick else 20)
    seeds = list(range(args.first_seed, args.first_seed + n_seeds))
    want_planners = set(split_list(args.planners))
    want_validations = set(split_list(args.validations))
    for v in want_validations:
        if v not in VALIDATIONS:
            ap.error(f"unknown validation {v!r}; known: {', '.join(VALIDATIONS)}")

    plan = []
    for p in problems:
        s = QUICK[p] if args.quick else PROBLEM_SETTINGS[p]
        budget = args.cpu_budget or PROBLEM_SETTINGS[p]["budget"]
        step = args.step if args.step is not None else \
            PROBLEM_SETTINGS[p].get("step", DEFAULT_STEP)
        supported = SUPPORTED_PLANNERS[p]
        planners = [x for x in split_list(args.planners) if x in supported] \
            if want_planners else s["planners"]
        validations = split_list(args.validations) if want_validations else s["validations"]
        for planner in planners:
            for val in validations:
                for seed in seeds:
                    plan.append((p, planner, val, step, seed, budget))
    if not plan:
        ap.error("nothing to run with these filters")

    out_path = output_path(args.out)
    meta = {
        "tool": "HPP 9.0.2 (pyhpp) via benchmarks/hpp/hpp_solve.py",
        "started": dt.datetime.now().isoformat(timespec="seconds"),
        "command": " ".join(shlex.quote(a) for a in [sys.argv[0]] + (argv or sys.argv[1:])),
        "python": python,
        "machine": {"platform": platform.platform(), "nproc": os.cpu_count()},
        "seeds": seeds,
        "step": args.step if args.step is not None else "per problem",
        "note": "one fresh process per run; CPU time of the planning only; failures "
                "counted at the budget in the summary",
    }
    runs = []
    for i, (p, planner, val, step, seed, budget) in enumerate(plan, 1):
        rec = run_one(python, p, planner, val, step, seed, budget, args.solver_arg)
        runs.append(rec)
        status = "ok " if rec.get("solved") else "FAIL"
        sys.stderr.write(
            f"[{i}/{len(plan)}] {p} {planner} {val} seed={seed}: {status} "
            f"cpu={fmt(rec.get('cpu_time_s'))} wall={fmt(rec.get('wall_time_s'))} "
            f"nodes={fmt(rec.get('nodes'))}"
            + (f" ({rec['error']})" if rec.get("error") else "") + "\n")
        rows = summarise(runs)
        with open(out_path, "w") as f:  # rewritten after each run: partial results survive
            json.dump({"meta": meta, "summary": rows, "runs": runs}, f, indent=1)
    meta["finished"] = dt.datetime.now().isoformat(timespec="seconds")
    rows = summarise(runs)
    with open(out_path, "w") as f:
        json.dump({"meta": meta, "summary": rows, "runs": runs}, f, indent=1)
    print(markdown(rows))
    shown = os.path.abspath(out_path)
    if shown.startswith(REPO_ROOT + os.sep):
        shown = os.path.relpath(shown, REPO_ROOT)
    print(f"\nresults: {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
