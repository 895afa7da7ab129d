"""Whole-process cost of one ``foliation solve``: this tree beside older trees and HPP.

    python benchmarks/bench_start.py                                # 5 runs, this tree vs /tmp/bench-src
    python benchmarks/bench_start.py --runs 11 --baseline /tmp/bench-src --baseline /work/main
    python benchmarks/bench_start.py --bytecode compiled --no-hpp   # only with every module byte-compiled
    python benchmarks/bench_start.py --phases 5                     # and where the CPU goes, by phase

Each run is a fresh process, ``python -m foliation solve PROBLEM --no-shortcut --seed S -q
-o FILE`` (default grasp-ball-factory, seed 0), with ``PYTHONPATH`` at the tree's ``src``
(checked once: ``foliation.__file__`` must be in that tree), from a temporary folder. Cost:
user + system CPU of the child from start to exit (``resource.getrusage(RUSAGE_CHILDREN)``
deltas around it: interpreter start, imports, loading and building the problem, planning,
writing the path file) and wall time. The runs are interleaved: run ``i`` of every side
follows run ``i`` of the others (the side that goes first rotates), so that all see the
same machine load; medians over the runs, and ratios of the medians to this tree's.

HPP (if its virtual environment exists, ``FOLIATION_HPP_VENV`` or
``~/.cache/foliation/hpp-venv``; ``benchmarks/hpp/setup_hpp.sh`` makes it): its whole
process on the same problem, ``hpp/hpp_solve.py --problem PROBLEM --planner manipulation
--validation dichotomy --no-optimize`` (the graph of pyhpp's ConstraintGraphFactory, its
continuous validation as our certified one, no path optimization as ``--no-shortcut``),
less the CPU it reports for re-checking its path afterwards (``measurement_cpu_s``), as
``compare.py`` counts it.

Byte-code (``--bytecode``): ``as-is`` runs every side in this environment as it is (with
``PYTHONDONTWRITEBYTECODE=1`` and no ``__pycache__`` in a tree, Python compiles that tree's
modules at every start; installed libraries have theirs from pip); ``compiled`` gives the
children a private ``PYTHONPYCACHEPREFIX`` filled by one warm-up run of each side, so every
module of every side starts from byte-code, as after ``pip install``; ``both`` (default)
measures the two. No tree is written to.

``--phases N``: N more runs per foliation tree of ``start_phases.py`` (byte-code as-is),
which times each phase of the process (imports by group, loading and building the problem,
planning, the solution, writing, garbage collection, the interpreter's start and
teardown): medians per phase.

For the seed given, the path files of the foliation trees are compared (waypoints,
segments, samples): equal files say the trees plan the same path.

Writes ``results/start.json`` and ``results/start.md`` (``--out``) with the machine, date
and commits; prints the markdown.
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

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from common import fmt, machine, write  # noqa: E402

THIS_TREE = HERE.parent
DEFAULT_BASELINE = Path("/tmp/bench-src")
VENV = Path(os.environ.get("FOLIATION_HPP_VENV", Path.home() / ".cache/foliation/hpp-venv"))
COMPARED_KEYS = ("waypoints", "segments", "samples", "length", "solved")


def _cpu_children() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _src(tree: Path) -> Path:
    """The ``src`` folder of a source tree (the tree itself if it is one)."""
    tree = tree.resolve()
    return tree / "src" if (tree / "src" / "foliation").is_dir() else tree


def _commit(tree: Path) -> str:
    """The tree's commit (a copy without git: its folder's name)."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=tree)
    except OSError:
        return tree.name
    return out.stdout.strip() or tree.name


class Side:
    """One thing measured: a foliation source tree, or HPP."""

    def __init__(self, label: str, cmd: list[str], env: dict[str, str], path_file: Path | None = None):
        self.label, self.cmd, self.env, self.path_file = label, cmd, env, path_file
        self.runs: list[dict] = []

    def run(self, cwd: str, env_extra: dict[str, str] | None = None, keep: bool = True) -> dict:
        env = dict(self.env, **(env_extra or {}))
        if env_extra and "PYTHONPYCACHEPREFIX" in env_extra:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
        c0, w0 = _cpu_children(), time.perf_counter()
        out = subprocess.run(self.cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=600)
        cpu, wall = _cpu_children() - c0, time.perf_counter() - w0
        r = {"cpu_s": cpu, "wall_s": wall, "returncode": out.returncode}
        if self.path_file is None:  # HPP: its JSON line, less the CPU of its re-check
            line = [x for x in out.stdout.strip().splitlines() if x.startswith("{")]
            info = json.loads(line[-1]) if line else {}
            r["solved"] = bool(info.get("solved"))
            r["planning_cpu_s"] = info.get("cpu_time_s")
            r["measurement_cpu_s"] = info.get("measurement_cpu_s") or 0.0
            r["cpu_s"] = cpu - r["measurement_cpu_s"]
        else:
            try:
                doc = json.loads(self.path_file.read_text())
                st = doc.get("stats", {})
                r["solved"] = bool(doc.get("solved"))
                r["planning_cpu_s"] = st.get("cpu_time_s")
                r["setup_s"] = st.get("setup_time_s")
            except (OSError, json.JSONDecodeError):
                r["solved"] = False
        if out.returncode != 0 and not r.get("solved"):
            r["error"] = out.stderr[-800:]
        if keep:
            self.runs.append(r)
        return r


def _check_tree(src: Path) -> None:
    code = "import foliation, sys; print(foliation.__file__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(src)), cwd=tempfile.gettempdir())
    if not out.stdout.strip().startswith(str(src)):
        sys.exit(f"bench_start: {src} does not import its own foliation ({out.stdout.strip() or out.stderr})")


def _path_signature(path_file: Path) -> dict | None:
    try:
        doc = json.loads(path_file.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return {k: doc.get(k) for k in COMPARED_KEYS}


def _summary(side: Side, reference: dict | None, hpp: dict | None) -> dict:
    cpu = [r["cpu_s"] for r in side.runs]
    wall = [r["wall_s"] for r in side.runs]
    planning = [r["planning_cpu_s"] for r in side.runs if r.get("planning_cpu_s") is not None]
    setup = [r["setup_s"] for r in side.runs if r.get("setup_s") is not None]
    s = {"side": side.label, "runs": len(cpu), "solved": sum(bool(r.get("solved")) for r in side.runs),
         "cpu_median_s": float(np.median(cpu)), "cpu_min_s": float(np.min(cpu)),
         "cpu_max_s": float(np.max(cpu)), "wall_median_s": float(np.median(wall)),
         "planning_cpu_median_s": float(np.median(planning)) if planning else None,
         "setup_median_s": float(np.median(setup)) if setup else None}
    if reference is not None:
        s["cpu_ratio_to_this_tree"] = s["cpu_median_s"] / reference["cpu_median_s"]
    if hpp is not None:
        s["cpu_ratio_to_hpp"] = s["cpu_median_s"] / hpp["cpu_median_s"]
    return s


_DISCOVER = ("import json, runpy, sys\n"
             "sys.argv = ['foliation', 'solve', sys.argv[1], '--no-shortcut', '-q', '-o', sys.argv[2]]\n"
             "try:\n    runpy.run_module('foliation', run_name='__main__')\nexcept SystemExit:\n    pass\n"
             "libs = ('scipy', 'networkx', 'pydantic', 'pydantic_core', 'yaml', 'toppra')\n"
             "print(json.dumps([m for m, v in list(sys.modules.items()) if v is not None and "
             "(m.startswith('foliation') or m.split('.')[0] in libs)]))\n")


def phases(sides: list[Side], runs: int, problem: str, cwd: str) -> dict:
    """Medians of each phase (``start_phases.py``) of each foliation tree, interleaved runs."""
    trees = [s for s in sides if s.path_file is not None]
    out_file = str(Path(cwd) / "phases.path")
    mods = {}
    for s in trees:
        r = subprocess.run([sys.executable, "-c", _DISCOVER, problem, out_file], capture_output=True,
                           text=True, cwd=cwd, env=s.env)
        mods[s.label] = r.stdout.strip().splitlines()[-1]
    found: dict[str, list[dict]] = {s.label: [] for s in trees}
    for i in range(runs):
        k = i % len(trees)
        for s in trees[k:] + trees[:k]:
            cmd = [sys.executable, str(HERE / "start_phases.py"), "--modules", mods[s.label],
                   "--problem", problem, "--output", out_file]
            c0 = _cpu_children()
            r = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=s.env)
            whole = _cpu_children() - c0
            lines = r.stdout.strip().splitlines()
            if r.returncode != 0 or not lines:
                print(f"{s.label}: phases run failed: {r.stderr[-800:]}", file=sys.stderr)
                continue
            d = json.loads(lines[-1])
            d["phases"]["interpreter teardown (after main)"] = whole - d["process_cpu_s"]
            d["whole_process_cpu_s"] = whole
            found[s.label].append(d)
    found = {t: rs for t, rs in found.items() if rs}
    labels: list[str] = []
    for runs_of in found.values():
        for p in runs_of[0]["phases"]:
            if p not in labels:
                labels.append(p)
    med = {t: {p: float(np.median([d["phases"].get(p, 0.0) for d in rs])) for p in labels}
           for t, rs in found.items()}
    whole = {t: float(np.median([d["whole_process_cpu_s"] for d in rs])) for t, rs in found.items()}
    return {"labels": labels, "medians": med, "whole_process_cpu_s": whole, "runs": found}


def measure(sides: list[Side], runs: int, cwd: str, env_extra: dict[str, str] | None) -> None:
    """``runs`` interleaved runs of every side (the first side rotates)."""
    for i in range(runs):
        k = i % len(sides)
        for side in sides[k:] + sides[:k]:
            r = side.run(cwd, env_extra)
            if r.get("error"):
                print(f"{side.label}: run failed: {r['error']}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="runs per side and byte-code mode (default 5)")
    ap.add_argument("--problem", default="grasp-ball-factory")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--baseline", action="append", type=Path, metavar="TREE",
                    help=f"a source tree to compare with (repeatable; default {DEFAULT_BASELINE})")
    ap.add_argument("--bytecode", choices=("as-is", "compiled", "both"), default="both")
    ap.add_argument("--no-hpp", action="store_true", help="leave HPP out")
    ap.add_argument("--phases", type=int, default=0, metavar="N",
                    help="also N runs per tree of start_phases.py: where the CPU goes, by phase")
    ap.add_argument("--out", default="start", help="results/<out>.json and .md (default start)")
    args = ap.parse_args(argv)

    baselines = args.baseline if args.baseline is not None else [DEFAULT_BASELINE]
    trees = [THIS_TREE] + [b for b in baselines if b.resolve() != THIS_TREE.resolve()]
    work = tempfile.mkdtemp(prefix="foliation-bench-start-")
    sides: list[Side] = []
    for k, tree in enumerate(trees):
        src = _src(tree)
        if not (src / "foliation").is_dir():
            sys.exit(f"bench_start: no foliation source tree at {tree}")
        _check_tree(src)
        out = Path(work) / f"side{k}.path"
        cmd = [sys.executable, "-m", "foliation", "solve", args.problem, "--no-shortcut", "--seed",
               str(args.seed), "-q", "-o", str(out)]
        label = ("this tree " if k == 0 else "") + f"{_commit(tree)} ({tree})"
        sides.append(Side(label, cmd, dict(os.environ, PYTHONPATH=str(src)), out))
    hpp_py = VENV / "bin" / "python"
    use_hpp = not args.no_hpp and hpp_py.exists()
    if not use_hpp and not args.no_hpp:
        print(f"HPP venv not found at {VENV}: foliation trees only", file=sys.stderr)
    if use_hpp:
        cmd = [str(hpp_py), str(HERE / "hpp" / "hpp_solve.py"), "--problem", args.problem,
               "--seed", str(max(args.seed, 1)), "--planner", "manipulation", "--validation", "dichotomy",
               "--no-optimize", "--check-samples", "2", "--cpu-budget", "30"]
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        sides.append(Side("HPP 9.0.2 (pyhpp)", cmd, env))

    modes = ["as-is", "compiled"] if args.bytecode == "both" else [args.bytecode]
    payload: dict = {"machine": machine(), "problem": args.problem, "seed": args.seed, "runs": args.runs,
                     "command": " ".join(["python", "benchmarks/bench_start.py", *(argv or sys.argv[1:])]),
                     "solve_command": f"python -m foliation solve {args.problem} --no-shortcut "
                                      f"--seed {args.seed} -q -o FILE",
                     "environment": {k: os.environ.get(k) for k in ("PYTHONDONTWRITEBYTECODE",
                                                                     "PYTHONPYCACHEPREFIX")},
                     "modes": {}}
    same_path = None
    for mode in modes:
        for side in sides:
            side.runs = []
        extra = None
        if mode == "compiled":
            extra = {"PYTHONPYCACHEPREFIX": str(Path(work) / "pycache")}
            for side in sides:  # warm-up: writes every side's byte-code into the private prefix
                side.run(work, extra, keep=False)
        measure(sides, args.runs, work, extra)
        hpp = _summary(sides[-1], None, None) if use_hpp else None
        ref = _summary(sides[0], None, hpp)
        rows = [ref] + [_summary(s, ref, hpp) for s in sides[1:]]
        payload["modes"][mode] = {"rows": rows, "runs": {s.label: s.runs for s in sides}}
        if same_path is None and len(trees) > 1:
            sig = [_path_signature(s.path_file) for s in sides if s.path_file is not None]
            same_path = {sides[k].label: sig[k] == sig[0] for k in range(1, len(sig))}
    payload["same_path_as_this_tree"] = same_path

    lines = [f"# Whole-process cost of `foliation solve {args.problem} --no-shortcut` "
             f"({payload['machine']['date']}, commit {payload['machine']['commit']}, "
             f"{payload['machine']['cpus']} CPUs)", "",
             f"{args.runs} runs per side and mode, interleaved; each a fresh process. CPU: user + system "
             "of the whole process (getrusage of the child), HPP's less its path re-check. Medians; "
             "ratios of medians.", ""]
    for mode in modes:
        lines += [f"Byte-code: **{mode}**"
                  + (" (a private PYTHONPYCACHEPREFIX, warmed: every module from byte-code)"
                     if mode == "compiled" else
                     f" (PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE') or 'unset'})"),
                  "", "| side | solved | CPU median (s) | CPU min-max (s) | wall median (s) "
                  "| planning CPU (s) | ratio to this tree | ratio to HPP |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in payload["modes"][mode]["rows"]:
            lines.append(f"| {r['side']} | {r['solved']}/{r['runs']} | {fmt(r['cpu_median_s'])} | "
                         f"{fmt(r['cpu_min_s'])}-{fmt(r['cpu_max_s'])} | {fmt(r['wall_median_s'])} | "
                         f"{fmt(r['planning_cpu_median_s'])} | {fmt(r.get('cpu_ratio_to_this_tree'))} | "
                         f"{fmt(r.get('cpu_ratio_to_hpp'))} |")
        lines.append("")
    if args.phases:
        ph = phases(sides, args.phases, args.problem, work)
        payload["phases"] = ph
        trees = list(ph["medians"])
        lines += [f"Where the CPU goes (s), medians of {args.phases} runs per tree "
                  "(`start_phases.py`, byte-code as-is):", "",
                  "| phase | " + " | ".join(trees) + " |", "|---|" + "---|" * len(trees)]
        for p in ph["labels"]:
            lines.append(f"| {p} | " + " | ".join(f"{ph['medians'][t][p]:.3f}" for t in trees) + " |")
        lines += ["| **whole process** | " + " | ".join(f"**{ph['whole_process_cpu_s'][t]:.3f}**"
                                                      for t in trees) + " |", ""]
    if same_path:
        lines.append("Same path file (waypoints, segments, samples) as this tree: "
                     + ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in same_path.items()) + ".")
    table = "\n".join(lines)
    print(table)
    out = write(args.out, payload, table)
    print(f"written {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
