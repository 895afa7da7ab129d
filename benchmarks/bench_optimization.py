"""Path optimization and timed trajectories: lengths, optimization time, durations.

    python benchmarks/bench_optimization.py            # ur5-obstacles and grasp-ball, 10 seeds
    python benchmarks/bench_optimization.py --quick    # 3 seeds

For each seed the problem's own planner solves it (its settings from the bundled file),
then the solution is shortened as ``foliation solve`` does: random shortcut (50
iterations; along transitions for grasp-ball), then partial shortcut (30 iterations, one
joint at a time). Reported per problem, medians over the solved seeds:

* path length (weighted configuration space distance) as planned, after the random
  shortcut and after the partial shortcut, and the CPU time of each optimization;
* the duration of the retimed trajectory (``retime``, dt 0.01, URDF velocity limits,
  accelerations 2x), and, as the baseline measured in the same run, the duration when the
  robot stops at every straight piece (``corner_tolerance=0``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import fmt, machine, write  # noqa: E402

from foliation.optimization.shortcut import (  # noqa: E402
    PartialShortcutOptions, ShortcutOptions, partial_shortcut, random_shortcut)
from foliation.optimization.trajectory import RetimingOptions, retime  # noqa: E402
from foliation.paths.path import PathVector  # noqa: E402
from foliation.problems import load_problem, resolve_problem  # noqa: E402

PROBLEMS = ("ur5-obstacles", "grasp-ball")


def _pieces_and_labels(path, labels):
    pieces, out = [], []
    for seg, lab in zip(path, labels):
        for p in (seg.paths if isinstance(seg, PathVector) else [seg]):
            pieces.append(p)
            out.append(lab)
    return pieces, out


def run_one(name: str, seed: int) -> dict:
    spec = load_problem(resolve_problem(name))
    problem = spec.build()
    rng = np.random.default_rng(seed)
    out = {"seed": seed, "solved": False}
    if spec.is_manipulation:
        from foliation.manipulation.planner import solution_segments
        from foliation.optimization.transition_shortcut import (
            partial_shortcut_along_transitions, shortcut_along_transitions)
        res = problem.make_planner(None, spec.planner.options).solve(rng)
        if not res.solved:
            return out
        edges = res.edges
        lengths = [sum(e.path.length for e in edges)]
        t0 = time.process_time()
        edges = shortcut_along_transitions(problem.motions, edges, rng, ShortcutOptions(50))
        t1 = time.process_time()
        lengths.append(sum(e.path.length for e in edges))
        edges = partial_shortcut_along_transitions(problem.motions, edges, rng, PartialShortcutOptions(30))
        t2 = time.process_time()
        lengths.append(sum(e.path.length for e in edges))
        segs = solution_segments(problem.motions, res, edges=edges)
        pieces, labels = _pieces_and_labels([s.path for s in segs], [s.transition for s in segs])
    else:
        res = problem.make_planner(spec.planner.name, spec.planner.options).solve(rng)
        if not res.solved:
            return out
        path = res.path
        lengths = [path.length]
        t0 = time.process_time()
        path = random_shortcut(problem, path, rng, ShortcutOptions(50))
        t1 = time.process_time()
        lengths.append(path.length)
        path = partial_shortcut(problem, path, rng, PartialShortcutOptions(30))
        t2 = time.process_time()
        lengths.append(path.length)
        pieces, labels = _pieces_and_labels([path], [None])
    whole = PathVector(problem.space, pieces)
    c0 = time.process_time()
    traj = retime(whole, problem.space, RetimingOptions(dt=0.01), labels)
    c1 = time.process_time()
    stop_all = retime(whole, problem.space, RetimingOptions(dt=0.01, corner_tolerance=0.0), labels)
    out.update(solved=True, planning_cpu_s=res.stats.cpu_time_s, length_planned=lengths[0],
               length_shortcut=lengths[1], length_partial=lengths[2], shortcut_cpu_s=t1 - t0,
               partial_cpu_s=t2 - t1, pieces=len(pieces), stops=len(traj.segments),
               duration_s=traj.duration, retime_cpu_s=c1 - c0,
               duration_stop_every_piece_s=stop_all.duration)
    return out


KEYS = ("length_planned", "length_shortcut", "length_partial", "shortcut_cpu_s", "partial_cpu_s",
        "pieces", "stops", "duration_s", "duration_stop_every_piece_s", "retime_cpu_s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--problems", nargs="*", default=list(PROBLEMS))
    args = ap.parse_args(argv)
    seeds = args.seeds or (3 if args.quick else 10)
    payload = {"machine": machine(), "seeds": seeds, "results": {}}
    lines = ["| problem | solved | length planned | after shortcut | after partial | shortcut CPU (s) "
             "| partial CPU (s) | pieces | stops | trajectory (s) | stopping at every piece (s) "
             "| retime CPU (s) |", "|" + "---|" * 12]
    for name in args.problems:
        runs = []
        for seed in range(1, seeds + 1):
            r = run_one(name, seed)
            runs.append(r)
            print(name, r, file=sys.stderr, flush=True)
        ok = [r for r in runs if r["solved"]]
        med = {k: float(np.median([r[k] for r in ok])) if ok else None for k in KEYS}
        payload["results"][name] = {"runs": runs, "medians": med}
        lines.append(f"| {name} | {len(ok)}/{len(runs)} | " + " | ".join(fmt(med[k]) for k in KEYS) + " |")
    table = "\n".join(lines)
    print(table)
    write("optimization-quick" if args.quick else "optimization", payload, table)


if __name__ == "__main__":
    main()
