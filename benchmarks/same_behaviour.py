"""Same behaviour before and after a change: two git revisions side by side.

    python benchmarks/same_behaviour.py --old HEAD~1 --new HEAD            # every bundled problem, seeds 1..20
    python benchmarks/same_behaviour.py --old main                         # new: this working tree as it is
    python benchmarks/same_behaviour.py --old HEAD~3 --new HEAD --problems grasp-ball-factory ur5-obstacles --seeds 2
    python benchmarks/same_behaviour.py --old HEAD --new HEAD --seeds 3    # determinism smoke test

Each revision is checked out with ``git worktree add --detach`` under a temporary folder
(removed at the end; without ``--new``, the new side is this repository's working tree,
uncommitted changes included). Every run is a fresh process, ``python -m foliation solve
PROBLEM --seed S -q --output FILE`` with ``PYTHONPATH`` set to the side's ``src`` (checked at
the start: ``foliation.__file__`` must be in that tree), so that each side imports its own
code and its own bundled problem files. For each problem, seed by seed, both sides run
twice: with ``--no-shortcut`` (the planner's path as it is) and with the default
optimization; old and new follow each other (the one that goes first alternates with the
seed), so both see the same machine load. The time limit is the problem file's unless
``--time-limit`` is given.

Compared for every (problem, seed, mode): the exit code, ``stats.status``, ``iterations``,
``nodes``, ``components``, ``collision_checks``, the per-transition statistics,
``length_before_optimization`` and ``length``, the segments (parameters, transitions,
states) and the waypoints (count, largest absolute difference, first waypoint that
differs by more than ``--tol``). Each difference is listed with where the two runs first
diverge when that is cheap to tell (status, then search statistics, then the first
differing waypoint or segment) and a hint (e.g. both runs stopped at the time limit: their
iteration counts depend on the CPU time). Within each side, the ``--no-shortcut`` run and the
optimized run of the same seed must plan the same path (same status, iterations, nodes,
planned length): a difference there is reported as non-determinism of that side.

CPU, per problem and side, medians over the seeds: planning CPU (``stats.cpu_time_s`` of the
path files, both modes), the optimizer's CPU (``stats.optimization_cpu_time_s``), and the
whole-process CPU (user + system time of the child, ``getrusage(RUSAGE_CHILDREN)`` deltas
around it: interpreter start, imports, building the problem, planning, optimization, writing
the file), with the ratio new / old. Both trees are byte-compiled before the first run.

Writes ``results/<out>.json`` and ``.md`` (``--out``, default ``same-behaviour``) with the
machine, the date, the benchmarks' commit and both sides' commits; prints the markdown.
Exit status: 0 when every compared field is identical (within ``--tol``, default 0: exact),
1 when something differs, 2 on bad input (unknown revision, a tree that imports the wrong
foliation). Path files of runs that differ are kept (their folder is printed); ``--keep DIR``
keeps all of them.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from common import fmt, machine, write  # noqa: E402

MODES = ("no-shortcut", "optimized")
# stats compared exactly (besides the waypoints and segments); the first two are the issue's
# criterion, every other one makes the divergence easier to locate
STAT_KEYS = ("status", "nodes", "iterations", "components", "collision_checks")
LENGTH_KEYS = ("length_before_optimization", "length")


class Side:
    """One revision: its commit and the ``src`` folder its runs import."""

    def __init__(self, label: str, rev: str | None, repo: Path, tmp: Path):
        self.label, self.rev, self.repo = label, rev, repo
        self.worktree = None
        if rev is None:  # this working tree as it is
            self.root = repo
            head = git(repo, "rev-parse", "HEAD")
            dirty = bool(git(repo, "status", "--porcelain", "--", "src"))
            self.commit = head
            self.describe = f"working tree at {head[:10]}" + (" + uncommitted changes in src/" if dirty else "")
        else:
            self.commit = git(repo, "rev-parse", "--verify", f"{rev}^{{commit}}")
            self.root = tmp / f"{label}-{self.commit[:10]}"
            git(repo, "worktree", "add", "--detach", "--quiet", str(self.root), self.commit)
            self.worktree = self.root
            self.describe = f"{rev} = {self.commit[:10]}"
        self.subject = git(repo, "log", "-1", "--format=%s", self.commit)
        self.src = self.root / "src"
        self.env = dict(os.environ, PYTHONPATH=str(self.src) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.env.pop("PYTHONSAFEPATH", None)

    def check_import(self) -> str:
        """The ``foliation`` this side imports must be its own tree's."""
        out = subprocess.run([sys.executable, "-c", "import foliation; print(foliation.__file__)"],
                             env=self.env, cwd=self.root, capture_output=True, text=True, timeout=300)
        if out.returncode != 0:
            raise SystemExit(f"{self.label} ({self.describe}): cannot import foliation:\n{out.stderr[-2000:]}")
        f = Path(out.stdout.strip()).resolve()
        if not f.is_relative_to(self.src.resolve()):
            raise SystemExit(f"{self.label} ({self.describe}): foliation is imported from {f}, "
                             f"not from {self.src}")
        return str(f)

    def examples(self) -> list[str]:
        out = subprocess.run([sys.executable, "-m", "foliation", "examples"], env=self.env, cwd=self.root,
                             capture_output=True, text=True, timeout=300)
        if out.returncode != 0:
            raise SystemExit(f"{self.label}: `foliation examples` failed:\n{out.stderr[-2000:]}")
        return [line.split("\t")[0].split()[0] for line in out.stdout.splitlines() if line.strip()]

    def time_limit(self, problem: str) -> float | None:
        """The problem file's planner time limit (for the report and the process timeout)."""
        import yaml

        f = self.src / "foliation" / "problems" / "data" / f"{problem}.yaml"
        try:
            return float(yaml.safe_load(f.read_text())["planner"]["time_limit"])
        except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError):
            return None

    def remove(self):
        if self.worktree is not None:
            subprocess.run(["git", "worktree", "remove", "--force", str(self.worktree)], cwd=self.repo,
                           capture_output=True)


def git(repo: Path, *args) -> str:
    out = subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"git {' '.join(args)}: {out.stderr.strip()}")
    return out.stdout.strip()


def run_one(side: Side, problem: str, seed: int, mode: str, out: Path, time_limit: float | None,
            timeout: float) -> dict:
    cmd = [sys.executable, "-m", "foliation", "solve", problem, "--seed", str(seed), "-q", "--output", str(out)]
    if mode == "no-shortcut":
        cmd.append("--no-shortcut")
    if time_limit is not None:
        cmd += ["--time-limit", str(time_limit)]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, env=side.env, cwd=out.parent, capture_output=True, text=True, timeout=timeout)
        rc, err = p.returncode, p.stderr
    except subprocess.TimeoutExpired as exc:
        rc, err = None, f"process killed after {timeout:.0f} s wall\n{exc.stderr or ''}"
    wall = time.perf_counter() - w0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    rec = {"side": side.label, "problem": problem, "seed": seed, "mode": mode, "exit_code": rc,
           "process_cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
           "process_wall_s": wall, "path_file": str(out), "doc": None, "error": None}
    if rc not in (0, 1):
        rec["error"] = (err or "").strip()[-1500:]
    try:
        rec["doc"] = json.loads(out.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        rec["error"] = rec["error"] or f"no path file: {exc}"
    return rec


def _stats(rec: dict) -> dict:
    return (rec["doc"] or {}).get("stats", {})


def _short(x) -> str:
    if isinstance(x, float):
        return f"{x:.10g}"
    s = json.dumps(x, sort_keys=True) if isinstance(x, (dict, list)) else str(x)
    return s if len(s) <= 120 else s[:117] + "..."


def compare_runs(a: dict, b: dict, tol: float) -> list[dict]:
    """Every difference between two runs of the same (problem, seed, mode), first divergence
    first: each ``{"field", "old", "new", "where"}``."""
    diffs = []

    def add(field, old, new, where=""):
        diffs.append({"field": field, "old": old, "new": new, "where": where})

    if a["exit_code"] != b["exit_code"]:
        add("exit_code", a["exit_code"], b["exit_code"])
    if a["doc"] is None or b["doc"] is None:
        if (a["doc"] is None) != (b["doc"] is None) or a["error"] != b["error"]:
            add("error", a["error"], b["error"], "no path file on one side")
        return diffs
    sa, sb = _stats(a), _stats(b)
    for k in STAT_KEYS:
        if sa.get(k) != sb.get(k):
            add(f"stats.{k}", sa.get(k), sb.get(k))
    ta, tb = sa.get("transitions"), sb.get("transitions")
    if ta != tb:
        names = sorted(set(ta or {}) | set(tb or {}))
        bad = [n for n in names if (ta or {}).get(n) != (tb or {}).get(n)]
        add("stats.transitions", {n: (ta or {}).get(n) for n in bad[:3]}, {n: (tb or {}).get(n) for n in bad[:3]},
            f"{len(bad)} of {len(names)} transitions differ: {', '.join(bad[:6])}")
    for k in LENGTH_KEYS:
        x, y = sa.get(k), sb.get(k)
        if (x is None) != (y is None) or (x is not None and abs(x - y) > tol):
            add(f"stats.{k}", x, y, "" if x is None or y is None else f"|diff| {abs(x - y):.3g}")
    da, db = a["doc"], b["doc"]
    wa, wb = da.get("waypoints") or [], db.get("waypoints") or []
    n = min(len(wa), len(wb))
    first, worst = None, 0.0
    if n:
        A, B = np.asarray(wa[:n], float), np.asarray(wb[:n], float)
        if A.shape == B.shape:
            per = np.max(np.abs(A - B), axis=1) if A.size else np.zeros(n)
            worst = float(np.max(per)) if n else 0.0
            over = np.nonzero(per > tol)[0]
            first = int(over[0]) if len(over) else None
        else:
            first = 0
            worst = float("inf")
    if len(wa) != len(wb) or first is not None:
        where = []
        if first is not None:
            qa, qb = np.asarray(wa[first], float), np.asarray(wb[first], float)
            if qa.shape == qb.shape:
                j = int(np.argmax(np.abs(qa - qb)))
                where.append(f"first differing waypoint {first} (coordinate {j}: "
                             f"{qa[j]:.10g} -> {qb[j]:.10g})")
        elif len(wa) != len(wb):
            where.append(f"common {n} waypoints identical, then one side goes on")
        where.append(f"max |diff| {worst:.3g} over the first {n}")
        add("waypoints", f"{len(wa)} waypoints", f"{len(wb)} waypoints", "; ".join(where))
    ga, gb = da.get("segments") or [], db.get("segments") or []
    seg_first = next((i for i, (x, y) in enumerate(zip(ga, gb)) if not _same_segment(x, y, tol)), None)
    if seg_first is None and len(ga) != len(gb):
        seg_first = min(len(ga), len(gb))
    if seg_first is not None:
        x = ga[seg_first] if seg_first < len(ga) else None
        y = gb[seg_first] if seg_first < len(gb) else None
        add("segments", f"{len(ga)} segments", f"{len(gb)} segments",
            f"first differing segment {seg_first}: {_seg(x)} -> {_seg(y)}")
    if da.get("solved") != db.get("solved"):
        add("solved", da.get("solved"), db.get("solved"))
    return diffs


def _same_segment(x: dict, y: dict, tol: float) -> bool:
    if set(x) != set(y):
        return False
    for k in x:
        if isinstance(x[k], float) and isinstance(y[k], float):
            if abs(x[k] - y[k]) > tol:
                return False
        elif x[k] != y[k]:
            return False
    return True


def _seg(s: dict | None) -> str:
    if s is None:
        return "none"
    name = s.get("transition")
    rng = f"[{s.get('t0', 0):.6g}, {s.get('t1', 0):.6g}]"
    return f"{name} {rng}" if name else rng


def hint(a: dict, b: dict, diffs: list[dict]) -> str:
    """A first reading of a difference (the lead writes the why)."""
    fields = [d["field"] for d in diffs]
    sa, sb = _stats(a), _stats(b)
    limit = ("time_limit",)
    if not fields:
        return ""
    if "error" in fields or a["error"] or b["error"]:
        return "a run failed: see its error"
    if sa.get("status") in limit and sb.get("status") in limit:
        return ("both stopped at the time limit: iterations and nodes depend on the CPU time, "
                "not only on the code")
    if "stats.status" in fields:
        if limit[0] in (sa.get("status"), sb.get("status")):
            return "one side solved, the other stopped at the time limit: the search differs (or ran slower)"
        return "different status"
    if any(f in fields for f in ("stats.nodes", "stats.iterations")):
        return "the search diverges: different iterations or nodes"
    if any(f in fields for f in ("stats.components", "stats.collision_checks", "stats.transitions")):
        return "same nodes and iterations, different search statistics"
    if a["mode"] == "optimized" and "stats.length_before_optimization" not in fields:
        return "same planned path length, the optimizer's result differs"
    return "same search statistics, different path"


def within_side(no: dict, opt: dict, tol: float) -> list[str]:
    """The --no-shortcut and the optimized run of one side and seed plan the same path."""
    if no["doc"] is None or opt["doc"] is None:
        return []
    s, t = _stats(no), _stats(opt)
    if s.get("status") == "time_limit" and t.get("status") == "time_limit":
        return []
    bad = [k for k in ("status", "iterations", "nodes") if s.get(k) != t.get(k)]
    x, y = s.get("length_before_optimization"), t.get("length_before_optimization")
    if (x is None) != (y is None) or (x is not None and abs(x - y) > tol):
        bad.append("length_before_optimization")
    return [f"{k}: {_short(s.get(k))} (--no-shortcut) vs {_short(t.get(k))} (optimized)" for k in bad]


def med(xs):
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else None


def ratio(new, old):
    return new / old if new is not None and old else None


def summarize(problem: str, runs: list[dict], pairs: list[dict]) -> dict:
    row = {"problem": problem}
    for lab in ("old", "new"):
        mine = [r for r in runs if r["side"] == lab]
        st = [_stats(r) for r in mine]
        row[lab] = {
            "runs": len(mine),
            "solved": {m: sum(1 for r in mine if r["mode"] == m and _stats(r).get("status") == "solved")
                       for m in MODES},
            "nodes_median": med([s.get("nodes") for s, r in zip(st, mine) if r["mode"] == "no-shortcut"]),
            "planning_cpu_median_s": med([s.get("cpu_time_s") for s in st]),
            "optimization_cpu_median_s": med([s.get("optimization_cpu_time_s") for s, r in zip(st, mine)
                                              if r["mode"] == "optimized"]),
            "process_cpu_median_s": {m: med([r["process_cpu_s"] for r in mine if r["mode"] == m]) for m in MODES},
        }
    o, n = row["old"], row["new"]
    row["ratio"] = {"planning_cpu": ratio(n["planning_cpu_median_s"], o["planning_cpu_median_s"]),
                    "optimization_cpu": ratio(n["optimization_cpu_median_s"], o["optimization_cpu_median_s"]),
                    **{f"process_cpu_{m}": ratio(n["process_cpu_median_s"][m], o["process_cpu_median_s"][m])
                       for m in MODES}}
    row["pairs"] = len(pairs)
    row["identical"] = sum(1 for p in pairs if not p["diffs"])
    return row


def render(payload: dict) -> str:
    old, new = payload["old"], payload["new"]
    lines = [f"# Same behaviour: {old['describe']} -> {new['describe']}", "",
             f"- old: `{old['commit'][:10]}` {old['subject']}",
             f"- new: `{new['commit'][:10]}` {new['subject']}",
             f"- seeds 1..{payload['seeds']}, modes {', '.join(payload['modes'])}, time limit: "
             f"{payload['time_limit'] if payload['time_limit'] is not None else 'the problem files'}, "
             f"tolerance {payload['tol']:g}",
             f"- machine: {payload['machine']['processor']}, {payload['machine']['cpus']} CPUs, "
             f"load average {payload['load_start']} at the start, {payload['load_end']} at the end; "
             f"{payload['date']}, {payload['elapsed_s'] / 60:.1f} min; benchmarks at {payload['machine']['commit']}",
             f"- command: `{payload['command']}`", "",
             f"**{'IDENTICAL' if payload['identical'] else 'DIFFERENCES'}**: "
             f"{payload['identical_pairs']}/{payload['pairs']} run pairs identical"
             + (f"; {len(payload['nondeterminism'])} within-side inconsistencies" if payload['nondeterminism'] else ""),
             "",
             "| problem | limit (s) | identical | solved old / new | nodes median old / new "
             "| planning CPU median old / new (s) | ratio "
             "| process CPU no-shortcut old / new (s) | ratio "
             "| process CPU optimized old / new (s) | ratio | optimizer CPU old / new (s) | ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def r(x):
        return f"{x:.3f}" if x is not None else "-"

    for row in payload["rows"]:
        o, n, q = row["old"], row["new"], row["ratio"]
        so = "+".join(str(o["solved"][m]) for m in MODES)
        sn = "+".join(str(n["solved"][m]) for m in MODES)
        lines.append(
            f"| {row['problem']} | {fmt(row['time_limit'])} | {row['identical']}/{row['pairs']} | {so} / {sn} "
            f"| {fmt(o['nodes_median'])} / {fmt(n['nodes_median'])} "
            f"| {fmt(o['planning_cpu_median_s'])} / {fmt(n['planning_cpu_median_s'])} | {r(q['planning_cpu'])} "
            f"| {fmt(o['process_cpu_median_s']['no-shortcut'])} / {fmt(n['process_cpu_median_s']['no-shortcut'])} "
            f"| {r(q['process_cpu_no-shortcut'])} "
            f"| {fmt(o['process_cpu_median_s']['optimized'])} / {fmt(n['process_cpu_median_s']['optimized'])} "
            f"| {r(q['process_cpu_optimized'])} "
            f"| {fmt(o['optimization_cpu_median_s'])} / {fmt(n['optimization_cpu_median_s'])} "
            f"| {r(q['optimization_cpu'])} |")
    lines += ["", "Solved counts are `--no-shortcut` + optimized runs. Planning CPU: `stats.cpu_time_s` "
              "of both modes' path files; process CPU: user + system time of the whole child process; "
              "ratio = new / old of the medians."]
    diffs = [p for p in payload["pairs_detail"] if p["diffs"]]
    if diffs:
        lines += ["", "## Differences (old -> new)", ""]
        for p in diffs:
            lines.append(f"- **{p['problem']} seed {p['seed']} {p['mode']}**: {p['hint']}")
            for d in p["diffs"]:
                w = f" ({d['where']})" if d["where"] else ""
                lines.append(f"  - `{d['field']}`: {_short(d['old'])} -> {_short(d['new'])}{w}")
        if payload.get("kept_paths"):
            lines += ["", f"Path files of these runs: `{payload['kept_paths']}` "
                          "(`<problem>-s<seed>-<mode>-<old|new>.json`)."]
    if payload["nondeterminism"]:
        lines += ["", "## Within one side: the --no-shortcut and the optimized run planned differently", ""]
        for x in payload["nondeterminism"]:
            lines.append(f"- {x['side']} {x['problem']} seed {x['seed']}: " + "; ".join(x["diffs"]))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", required=True, help="git revision before the change")
    ap.add_argument("--new", default=None, help="git revision after the change (default: this working tree)")
    ap.add_argument("--problems", nargs="+", default=None, help="default: every `foliation examples` of both sides")
    ap.add_argument("--seeds", type=int, default=20, help="seeds 1..N (default 20)")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds (default: each problem file's)")
    ap.add_argument("--tol", type=float, default=0.0,
                    help="largest accepted absolute difference of lengths and waypoints (default 0: exact)")
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--keep", default=None, help="folder to keep every path file in")
    ap.add_argument("--out", default="same-behaviour", help="results name (default same-behaviour)")
    args = ap.parse_args(argv)
    repo = Path(git(HERE, "rev-parse", "--show-toplevel"))
    cmdline = "python benchmarks/same_behaviour.py " + " ".join(sys.argv[1:] if argv is None else argv)
    t_start = time.perf_counter()
    load_start = round(os.getloadavg()[0], 2)
    tmp = Path(tempfile.mkdtemp(prefix="same-behaviour-"))
    sides = []
    try:
        try:
            for label, rev in (("old", args.old), ("new", args.new)):
                sides.append(Side(label, rev, repo, tmp))
        except SystemExit as exc:
            print(exc, file=sys.stderr)
            return 2
        for s in sides:
            try:
                f = s.check_import()
            except SystemExit as exc:
                print(exc, file=sys.stderr)
                return 2
            print(f"{s.label}: {s.describe} ({s.subject[:70]}): imports {f}", file=sys.stderr)
            subprocess.run([sys.executable, "-m", "compileall", "-q", str(s.src)], capture_output=True)
        old, new = sides
        ex_old, ex_new = old.examples(), new.examples()
        problems = args.problems or ex_new + [p for p in ex_old if p not in ex_new]
        runs_dir = Path(args.keep) if args.keep else tmp / "runs"
        runs_dir.mkdir(parents=True, exist_ok=True)
        all_runs, pairs, nondet, rows = [], [], [], []
        for problem in problems:
            limits = {s.label: args.time_limit or s.time_limit(problem) for s in sides}
            limit = max([x for x in limits.values() if x] or [120.0])
            timeout = 3 * limit + 180
            prob_runs, prob_pairs = [], []
            for seed in range(1, args.seeds + 1):
                order = sides if seed % 2 else sides[::-1]
                by = {}
                for mode in args.modes:
                    for s in order:
                        out = runs_dir / f"{problem}-s{seed}-{mode}-{s.label}.json"
                        rec = run_one(s, problem, seed, mode, out, args.time_limit, timeout)
                        by[(s.label, mode)] = rec
                        prob_runs.append(rec)
                    a, b = by[("old", mode)], by[("new", mode)]
                    d = compare_runs(a, b, args.tol)
                    p = {"problem": problem, "seed": seed, "mode": mode, "diffs": d, "hint": hint(a, b, d)}
                    prob_pairs.append(p)
                    sa, sb = _stats(a), _stats(b)
                    print(f"{problem} seed {seed} {mode}: "
                          f"old {sa.get('status')} {sa.get('nodes')} nodes {sa.get('cpu_time_s', 0):.3g} s, "
                          f"new {sb.get('status')} {sb.get('nodes')} nodes {sb.get('cpu_time_s', 0):.3g} s: "
                          + ("identical" if not d else "DIFFERS: " + ", ".join(x["field"] for x in d)),
                          file=sys.stderr, flush=True)
                if len(args.modes) == 2:
                    for s in sides:
                        w = within_side(by[(s.label, "no-shortcut")], by[(s.label, "optimized")], args.tol)
                        if w:
                            nondet.append({"side": s.label, "problem": problem, "seed": seed, "diffs": w})
            row = summarize(problem, prob_runs, prob_pairs)
            row["time_limit"] = limit if args.time_limit is None else args.time_limit
            row["bundled"] = {"old": problem in ex_old, "new": problem in ex_new}
            rows.append(row)
            all_runs += prob_runs
            pairs += prob_pairs
        kept = None
        differing = [p for p in pairs if p["diffs"]]
        if differing and not args.keep:
            kept = Path(tempfile.mkdtemp(prefix="same-behaviour-diffs-"))
            for p in differing:
                for lab in ("old", "new"):
                    f = runs_dir / f"{p['problem']}-s{p['seed']}-{p['mode']}-{lab}.json"
                    if f.exists():
                        shutil.copy2(f, kept / f.name)
        elif args.keep:
            kept = Path(args.keep).resolve()
        m = machine()
        payload = {
            "machine": m, "date": m["date"], "command": cmdline, "seeds": args.seeds,
            "time_limit": args.time_limit, "tol": args.tol, "modes": args.modes,
            "old": {k: getattr(old, k) for k in ("rev", "commit", "describe", "subject")},
            "new": {k: getattr(new, k) for k in ("rev", "commit", "describe", "subject")},
            "pythonhashseed": os.environ.get("PYTHONHASHSEED"),
            "load_start": load_start, "load_end": round(os.getloadavg()[0], 2),
            "elapsed_s": time.perf_counter() - t_start,
            "pairs": len(pairs), "identical_pairs": len(pairs) - len(differing),
            "identical": not differing and not nondet,
            "rows": rows, "pairs_detail": pairs, "nondeterminism": nondet,
            "kept_paths": str(kept) if kept else None,
            "runs": [{k: v for k, v in r.items() if k != "doc"} | {"stats": _stats(r)} | {"path_file": (
                str(kept / Path(r["path_file"]).name)
                if kept and (kept / Path(r["path_file"]).name).exists() else None)} for r in all_runs],
        }
        table = render(payload)
        write(args.out, payload, table)
        print(table)
        return 0 if payload["identical"] else 1
    finally:
        for s in sides:
            s.remove()
        subprocess.run(["git", "worktree", "prune"], cwd=repo, capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
