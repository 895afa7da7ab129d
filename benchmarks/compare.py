"""Side by side with HPP: the same problems, settings and CPU budgets, runs interleaved.

    bash benchmarks/hpp/setup_hpp.sh                     # once: HPP 9.0.2 in its own venv
    python benchmarks/compare.py --quick                 # 5 seeds, small budgets, minutes
    python benchmarks/compare.py                         # 20 seeds, the issues' budgets
    python benchmarks/compare.py --problems grasp-ball --seeds 10
    python benchmarks/summary.py                         # results/SUMMARY.md from the JSON

Every run is a fresh process (HPP: ``hpp/hpp_solve.py`` in the HPP venv; foliation:
``ours_solve.py`` with this interpreter and its ``PYTHONPATH``: set
``PYTHONPATH=/path/to/tree/src`` to measure another source tree), and for each seed HPP's
run and ours follow each other, so that both sides see the same machine load. Medians over
all runs, failures counted at the budget (CPU seconds, equal for both sides). Writes
``results/compare[-quick].json`` and ``.md``.

Per run: planning CPU (the child's own clock, planning only); whole-process CPU (user +
system time of the child process from start to exit, ``resource.getrusage(RUSAGE_CHILDREN)``
around it: interpreter start, imports, building the problem, planning, path optimization),
less the CPU the child reports for measuring its paths afterwards (``measurement_cpu_s``:
dense samples, HPP's re-check), which is not part of the work compared; the optimizer's
CPU; the arm's joint-space length of the final path (radians, summed |difference| of the
robot arm's joint coordinates between consecutive samples at 4001 evenly spaced
parameters, the same function on both sides); on HPP's side, the largest excursion of the
raw path past a joint bound (its Dichotomy does not check bounds). And the common metric
(third table): each child writes its final path's samples (``--samples-out``) and this
script measures both with one function (``metrics.common_metrics``: foliation's
``paths.metrics`` and ``optimization.trajectory.retime`` on the problem as foliation builds
it): every robot's joint-space length (rad, m, unweighted), the objects' travel, the
changes of state between samples, and the duration and stops of the time-optimal
trajectory through the samples under the same limits.

Settings (HPP side -> ours), ``SETTINGS``:
- ur5-obstacles, BiRRTPlanner / DiffusingPlanner: Discretized 0.05 -> discretized 0.05;
  Dichotomy -> certified.
- grasp-ball, ManipulationPlanner, Progressive projector 0.1: Dichotomy -> certified;
  Dichotomy with the ball-gripper collision pairs dropped (unsound; a bracket of what the
  per-transition pairs pyhpp cannot set would save) -> certified; Discretized 0.05 ->
  discretized 0.05.
- grasp-ball-in-box, five-state graph posed as ``grasp-ball-in-box.yaml`` on both sides:
  Discretized 0.01 -> discretized 0.01.
- grasp-ball-factory (graph of HPP's ConstraintGraphFactory on HPP's side, of ours on
  ours), Progressive projector 0.1: Dichotomy -> certified; Discretized 0.05 ->
  discretized 0.05; CPU budget 30 s.
- grasp-ball-in-box-factory: Discretized 0.01 -> discretized 0.01; Dichotomy -> certified;
  60 s.
- ur3-spheres (HPP's benchmark): Dichotomy -> certified, with the path projector step
  0.01 (HPP's benchmark) on both sides, then 0.1 (ours.yaml) on both sides; 60 s.
- construction-set (HPP's benchmark, the ManipulationPlanner on the whole graph as its
  construction-set-mrrt): Progressive with tolerance 0.02 (HPP's settings: a continuous
  validation that tolerates 2 cm of penetration) -> certified; 2 cm security margins and
  the progressive projector 0.05 on both sides; 60 s.
Footnotes (``summary.py``) say where the two sides still differ, with figures from the
results.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from common import fmt, machine, write  # noqa: E402
from metrics import common_metrics  # noqa: E402
from summary import render_tables  # noqa: E402

VENV = Path(os.environ.get("FOLIATION_HPP_VENV", Path.home() / ".cache/foliation/hpp-venv"))
SAMPLES = 4001  # evenly spaced samples of each path for the path metrics (both sides)


class Setting(NamedTuple):
    problem: str
    planner: str          # HPP's planner (ours: the problem's, or this one on ur5-obstacles)
    hpp_validation: str
    step: float | None    # discretization step (both sides), None for dichotomy
    our_validation: str
    budget: float         # CPU seconds, both sides
    quick_budget: float
    projector_step: float | None = None  # path projector step, both sides (None: each default)
    hpp_variant: str | None = None       # "drop-pairs": HPP without the gripper-object pairs


# Runs in this order (the motion-planning rows last).
SETTINGS = [
    Setting("grasp-ball-factory", "manipulation", "dichotomy", None, "certified", 30, 10),
    Setting("grasp-ball-factory", "manipulation", "discretized", 0.05, "discretized", 30, 10),
    Setting("grasp-ball-in-box-factory", "manipulation", "discretized", 0.01, "discretized", 60, 20),
    Setting("grasp-ball-in-box-factory", "manipulation", "dichotomy", None, "certified", 60, 20),
    Setting("grasp-ball", "manipulation", "dichotomy", None, "certified", 30, 10),
    Setting("grasp-ball", "manipulation", "dichotomy", None, "certified", 30, 10,
            hpp_variant="drop-pairs"),
    Setting("grasp-ball", "manipulation", "discretized", 0.05, "discretized", 30, 10),
    Setting("grasp-ball-in-box", "manipulation", "discretized", 0.01, "discretized", 60, 20),
    Setting("ur3-spheres", "manipulation", "dichotomy", None, "certified", 60, 20, projector_step=0.01),
    Setting("ur3-spheres", "manipulation", "dichotomy", None, "certified", 60, 20, projector_step=0.1),
    # HPP's construction-set benchmark: Progressive 0.02, projector 0.05, 2 cm margins
    Setting("construction-set", "manipulation", "progressive", None, "certified", 60, 20),
    Setting("ur5-obstacles", "birrt", "discretized", 0.05, "discretized", 10, 5),
    Setting("ur5-obstacles", "birrt", "dichotomy", None, "certified", 10, 5),
    Setting("ur5-obstacles", "diffusing", "discretized", 0.05, "discretized", 10, 5),
    Setting("ur5-obstacles", "diffusing", "dichotomy", None, "certified", 10, 5),
]


def footnotes(problem: str, planner: str, hpp_validation: str, hpp_variant: str | None = None) -> list:
    """Keys of summary.FOOTNOTES that apply to a row."""
    keys = []
    if planner == "manipulation" and hpp_validation == "dichotomy" and hpp_variant != "drop-pairs":
        keys.append("pairs")
    if hpp_variant == "drop-pairs":
        keys.append("dropped")
    if problem == "grasp-ball" and hpp_validation == "dichotomy" and hpp_variant is None:
        keys.append("bracket")
    if problem.endswith("-factory"):
        keys.append("factory")
    if problem == "ur3-spheres":
        keys.append("ur3")
    if problem == "construction-set":
        keys.append("construction")
    return keys


def _cpu_children() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def run(cmd, budget, env=None) -> dict:
    """One child process; its JSON line, with its whole-process CPU (``process_cpu_s``:
    user + system from start to exit, by getrusage(RUSAGE_CHILDREN) around it; the runs
    are sequential so the difference is this child's) and ``process_cpu_net_s`` (less
    the CPU it reports for measuring its paths)."""
    c0, w0 = _cpu_children(), time.perf_counter()
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=budget * 4 + 60, env=env)
        pcpu, pwall = _cpu_children() - c0, time.perf_counter() - w0
        line = [x for x in out.stdout.strip().splitlines() if x.startswith("{")]
        if out.returncode == 0 and line:
            r = json.loads(line[-1])
            r["process_cpu_s"], r["process_wall_s"] = pcpu, pwall
            r["process_cpu_net_s"] = pcpu - (r.get("measurement_cpu_s") or 0.0)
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


class Measurer:
    """The common metric of both sides' final paths, from the samples each child writes
    (``--samples-out``), computed here with one function
    (:func:`metrics.common_metrics`, this interpreter's foliation) on the problem as
    foliation builds it: the two columns are measured the same way."""

    def __init__(self):
        self._problems: dict = {}
        self.dir = Path(tempfile.mkdtemp(prefix="foliation-compare-"))

    def problem(self, name: str):
        if name not in self._problems:
            from foliation.problems import load_problem, resolve_problem

            self._problems[name] = load_problem(resolve_problem(name)).build()
        return self._problems[name]

    def samples_file(self, side: str, seed: int) -> Path:
        return self.dir / f"{side}-{seed}.npz"

    def measure(self, record: dict, problem: str, file: Path) -> None:
        """Add ``common`` (the figures, or ``common_error``) to a run's record."""
        if not record.get("solved") or not file.exists():
            return
        try:
            data = np.load(file)
            record["common"] = common_metrics(self.problem(problem), data["q"], [str(x) for x in data["names"]])
        except Exception as e:  # noqa: BLE001 - a measurement never fails the comparison
            record["common_error"] = f"{type(e).__name__}: {e}"
        finally:
            file.unlink(missing_ok=True)


def _common(runs, key):
    """Median over the solved runs of a figure of the common metric."""
    xs = []
    for r in runs:
        c = r.get("common") if r.get("solved") else None
        if c is None:
            continue
        v = c.get(key)
        if isinstance(v, dict):
            v = sum(v.values())
        if isinstance(v, (int, float)):
            xs.append(v)
    return float(np.median(xs)) if xs else None


def _state_change_counts(runs) -> dict:
    """How many solved runs changed state how many times (``{changes: runs}``)."""
    out: dict = {}
    for r in runs:
        c = (r.get("common") or {}).get("state_changes") if r.get("solved") else None
        if c is not None:
            out[int(c)] = out.get(int(c), 0) + 1
    return dict(sorted(out.items()))


def summary(runs, budget):
    cpu = [r["cpu_time_s"] if r["solved"] else budget for r in runs]
    wall = [r.get("wall_time_s") or budget for r in runs]
    nodes = [r["nodes"] for r in runs if r.get("nodes") is not None]
    proc = [r["process_cpu_net_s"] for r in runs if isinstance(r.get("process_cpu_net_s"), (int, float))]

    def med(key):  # over the solved runs that have the figure
        xs = [r[key] for r in runs if r["solved"] and isinstance(r.get(key), (int, float))]
        return float(np.median(xs)) if xs else None
    exc = [r["raw_bound_excursion"] for r in runs
           if r["solved"] and isinstance(r.get("raw_bound_excursion"), (int, float))]
    return {"runs": len(runs), "solved": sum(bool(r["solved"]) for r in runs),
            "cpu_median_s": float(np.median(cpu)), "cpu_max_s": float(np.max(cpu)),
            "wall_median_s": float(np.median(wall)), "wall_max_s": float(np.max(wall)),
            "nodes_median": float(np.median(nodes)) if nodes else None,
            "process_cpu_median_s": float(np.median(proc)) if proc else None,
            "process_cpu_max_s": float(np.max(proc)) if proc else None,
            "setup_cpu_median_s": med("setup_cpu_s"),
            "length_median": med("path_length"), "length_optimized_median": med("path_length_optimized"),
            "optimization_cpu_median_s": med("optimization_cpu_s"),
            "arm_length_median_rad": med("arm_length_rad"),
            "arm_length_half_samples_median_rad": med("arm_length_rad_half_samples"),
            "raw_bound_excursions": exc,
            "common_robot_length_median": _common(runs, "robot_joint_length_total"),
            "common_object_translation_median_m": _common(runs, "object_translation_m"),
            "common_object_rotation_median_rad": _common(runs, "object_rotation_rad"),
            "common_state_changes_median": _common(runs, "state_changes"),
            "common_state_changes_counts": _state_change_counts(runs),
            "common_trajectory_duration_median_s": _common(runs, "trajectory_duration_s"),
            "common_trajectory_stops_median": _common(runs, "trajectory_stops"),
            "errors": [r["error"] for r in runs if r.get("error")][:3]}


def source_of_foliation(env=None) -> dict:
    """The foliation tree the children import (this interpreter, this PYTHONPATH or that
    of ``env``) and its git commit (with ``dirty`` if it has changes under src/)."""
    out = subprocess.run([sys.executable, "-c", "import foliation; print(foliation.__file__)"],
                         capture_output=True, text=True, env=env)
    path = Path(out.stdout.strip()).parent if out.returncode == 0 else None
    info = {"path": str(path) if path else None, "commit": None, "dirty": None}
    if path is None:
        return info
    git = ["git", "-C", str(path)]
    rev = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    if rev.returncode == 0:
        info["commit"] = rev.stdout.strip()
        st = subprocess.run(git + ["status", "--porcelain", "--", "."], capture_output=True, text=True)
        info["dirty"] = bool(st.stdout.strip())
    return info


def baseline_table(payload) -> str:
    """Our side against the baseline tree, row by row (planning CPU medians, failures at
    the budget; the same seeds, interleaved)."""
    src, base = payload["foliation_source"], payload.get("baseline_source", {})
    lines = [f"Our side at {src.get('commit', '?')} against the baseline tree at {base.get('commit', '?')} "
             f"({base.get('path', '?')}), the same seeds interleaved:", "",
             "| problem | planner | our validation | projector step | solved baseline / new | "
             "planning CPU median baseline / new (s) | new / baseline | nodes median baseline / new |",
             "|---|---|---|---|---|---|---|---|"]
    for r in payload["rows"]:
        if "baseline" not in r:
            continue
        b, u = r["baseline"], r["ours"]
        ratio = r.get("baseline_ratio")
        lines.append(f"| {r['problem']} | {r['planner']} | {r['our_validation']} | {r['projector_step'] or '-'} | "
                     f"{b['solved']}/{b['runs']} / {u['solved']}/{u['runs']} | "
                     f"{fmt(b['cpu_median_s'])} / {fmt(u['cpu_median_s'])} | "
                     f"{fmt(ratio) if ratio is not None else '-'} | "
                     f"{fmt(b.get('nodes_median'))} / {fmt(u.get('nodes_median'))} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--first-seed", type=int, default=1, help="seeds first-seed, first-seed + 1, ...")
    ap.add_argument("--problems", nargs="*")
    ap.add_argument("--no-hpp", action="store_true", help="our side only")
    ap.add_argument("--out", help="results name (default compare or compare-quick)")
    ap.add_argument("--baseline-src", metavar="DIR",
                    help="also run our side from this foliation source tree (its src folder), "
                    "interleaved with the measured one seed by seed: the old commit of a change")
    args = ap.parse_args(argv)
    seeds = args.seeds or (5 if args.quick else 20)
    hpp_py = VENV / "bin" / "python"
    use_hpp = not args.no_hpp and hpp_py.exists()
    if not use_hpp and not args.no_hpp:
        print(f"HPP venv not found at {VENV}: run benchmarks/hpp/setup_hpp.sh (our side only)",
              file=sys.stderr)
    cmdline = " ".join(["python", "benchmarks/compare.py", *(argv if argv is not None else sys.argv[1:])])
    if os.environ.get("PYTHONPATH"):
        cmdline = f"PYTHONPATH={os.environ['PYTHONPATH']} " + cmdline
    payload = {"machine": machine(), "foliation_source": source_of_foliation(), "command": cmdline,
               "seeds": seeds, "samples": SAMPLES, "rows": []}
    base_env = None
    if args.baseline_src:
        base_env = dict(os.environ, PYTHONPATH=str(Path(args.baseline_src).resolve()))
        payload["baseline_source"] = source_of_foliation(base_env)
    name = args.out or ("compare-quick" if args.quick else "compare")
    measurer = Measurer()
    for st in SETTINGS:
        if args.problems and st.problem not in args.problems:
            continue
        b = st.quick_budget if args.quick else st.budget
        hpp_runs, our_runs, base_runs = [], [], []
        for seed in range(args.first_seed, args.first_seed + seeds):
            if use_hpp:
                cmd = [str(hpp_py), str(HERE / "hpp" / "hpp_solve.py"), "--problem", st.problem,
                       "--seed", str(seed), "--planner", st.planner, "--validation", st.hpp_validation,
                       "--cpu-budget", str(b), "--check-samples", str(SAMPLES)]
                if st.step is not None:
                    cmd += ["--step", str(st.step)]
                if st.projector_step is not None:
                    cmd += ["--projector-step", str(st.projector_step)]
                if st.hpp_variant == "drop-pairs":
                    cmd += ["--drop-gripper-object-pairs"]
                out = measurer.samples_file("hpp", seed)
                hpp_runs.append(run(cmd + ["--samples-out", str(out)], b))
                measurer.measure(hpp_runs[-1], st.problem, out)
            cmd = [sys.executable, str(HERE / "ours_solve.py"), "--problem", st.problem, "--seed", str(seed),
                   "--validation", st.our_validation, "--cpu-budget", str(b), "--samples", str(SAMPLES)]
            if st.planner != "manipulation":
                cmd += ["--planner", st.planner]
            if st.our_validation == "discretized":
                cmd += ["--step", str(st.step)]
            if st.projector_step is not None:
                cmd += ["--projector-step", str(st.projector_step)]
            if base_env is not None and seed % 2 == 0:  # which tree goes first alternates
                base_runs.append(run(cmd, b, base_env))
            out = measurer.samples_file("ours", seed)
            our_runs.append(run(cmd + ["--samples-out", str(out)], b))
            measurer.measure(our_runs[-1], st.problem, out)
            if base_env is not None and seed % 2 == 1:
                base_runs.append(run(cmd, b, base_env))
            print(st.problem, st.planner, st.hpp_validation, st.hpp_variant or "", st.projector_step or "", seed,
                  "hpp", hpp_runs[-1]["solved"] if hpp_runs else "-",
                  round(hpp_runs[-1]["cpu_time_s"], 3) if hpp_runs else "-",
                  "ours", our_runs[-1]["solved"], round(our_runs[-1]["cpu_time_s"], 3),
                  file=sys.stderr, flush=True)
        hs = summary(hpp_runs, b) if hpp_runs else None
        us = summary(our_runs, b)
        ratio = us["cpu_median_s"] / hs["cpu_median_s"] if hs and hs["cpu_median_s"] > 0 else None
        pratio = (us["process_cpu_median_s"] / hs["process_cpu_median_s"]
                  if hs and hs["process_cpu_median_s"] and us["process_cpu_median_s"] else None)
        payload["rows"].append({"problem": st.problem, "planner": st.planner,
                                "hpp_validation": st.hpp_validation, "hpp_variant": st.hpp_variant,
                                "footnotes": footnotes(st.problem, st.planner, st.hpp_validation, st.hpp_variant),
                                "our_validation": st.our_validation, "step": st.step,
                                "projector_step": st.projector_step, "budget_cpu_s": b,
                                "hpp": hs, "ours": us, "ratio": ratio, "process_ratio": pratio,
                                "hpp_runs": hpp_runs, "our_runs": our_runs})
        if base_runs:
            bs = summary(base_runs, b)
            payload["rows"][-1].update(
                baseline=bs, baseline_runs=base_runs,
                baseline_ratio=us["cpu_median_s"] / bs["cpu_median_s"] if bs["cpu_median_s"] > 0 else None)
        # results so far, at each row (a long run can be read, or summarized, before it ends)
        write(name, payload, render_tables([(name, payload)]))
    table = render_tables([(name, payload)])
    if base_env is not None:
        table += "\n" + baseline_table(payload)
    out = write(name, payload, table)
    print(table)
    print(f"written {out}")


if __name__ == "__main__":
    main()
