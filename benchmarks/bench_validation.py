"""Path validation on ur5-obstacles: certified against discretized validation.

    python benchmarks/bench_validation.py            # 300 paths per set, 5 repetitions
    python benchmarks/bench_validation.py --quick    # 100 paths per set, 3 repetitions
    python benchmarks/bench_validation.py --profile  # and a pyinstrument profile of the
                                                     # certified validator (extra `bench`)

Random straight paths between collision-free configurations within the bounds: *short*
ones (weighted length uniform in [0.05, 0.1], the scale of an RRT extension) and *long*
ones (weighted length 1.0). Each set is validated by the certified validator (default
options) and by discretized validation at steps 0.05 and 0.005. Per path: time per
validation (median over repetitions; CPU from ``time.process_time`` and wall), collision
calls, and whether it was accepted; the table gives medians over paths. ``disagree``
counts paths the certified validator accepts and the fine discretization refuses (must
be 0) and paths the fine discretization accepts and the certified validator refuses
(conservatism, or collisions the discretization misses).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_collision import ur5_obstacles  # noqa: E402
from common import machine, write  # noqa: E402

from foliation.collision import CollisionChecker  # noqa: E402
from foliation.paths import StraightPath  # noqa: E402
from foliation.validation import CertifiedValidator, DiscretizedValidator  # noqa: E402

SETS = {"short": (0.05, 0.1), "long": (1.0, 1.0)}


def make_paths(space, checker, rng, n, lengths):
    lo, hi = lengths
    out = []
    while len(out) < n:
        q0 = space.random(rng)
        if checker.in_collision(q0):
            continue
        d = rng.standard_normal(space.nv)
        q1 = space.integrate(q0, rng.uniform(lo, hi) * d / np.linalg.norm(d * space.weights))
        if space.within_bounds(q1) and not checker.in_collision(q1):
            out.append(StraightPath(space, q0, q1))
    return out


def run(validator, paths, reps):
    """Per path: (median CPU s, median wall s, collision calls, valid)."""
    cpu = np.zeros((reps, len(paths)))
    wall = np.zeros((reps, len(paths)))
    calls, valid = [], []
    for r in range(reps):
        for i, p in enumerate(paths):
            c0, w0 = time.process_time(), time.perf_counter()
            res = validator.validate(p)
            cpu[r, i], wall[r, i] = time.process_time() - c0, time.perf_counter() - w0
            if r == 0:
                calls.append(res.collision_calls)
                valid.append(res.valid)
    return np.median(cpu, axis=0), np.median(wall, axis=0), np.array(calls), np.array(valid)


def profile(validator, paths):
    try:
        from pyinstrument import Profiler
    except ImportError:
        print("pyinstrument is not installed: pip install 'foliation[bench]'", file=sys.stderr)
        return
    prof = Profiler(interval=0.0002)
    prof.start()
    for _ in range(3):
        for p in paths:
            validator.validate(p)
    prof.stop()
    print(prof.output_text(unicode=False, color=False, show_all=False))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--paths", type=int)
    ap.add_argument("--repeats", type=int)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args(argv)
    n = args.paths or (100 if args.quick else 300)
    reps = args.repeats or (3 if args.quick else 5)

    robot, space = ur5_obstacles()
    checker = CollisionChecker(robot)
    rng = np.random.default_rng(args.seed)
    path_sets = {name: make_paths(space, checker, rng, n, lengths) for name, lengths in SETS.items()}
    validators = {
        "certified": CertifiedValidator(robot, space, checker),
        "discretized 0.05": DiscretizedValidator(space, checker, 0.05),
        "discretized 0.005": DiscretizedValidator(space, checker, 0.005),
    }
    results = {}
    for set_name, paths in path_sets.items():
        results[set_name] = {"lengths": [float(p.length) for p in paths]}
        for v_name, v in validators.items():
            cpu, wall, calls, valid = run(v, paths, reps)
            results[set_name][v_name] = {
                "cpu_us_median": float(np.median(cpu) * 1e6), "wall_us_median": float(np.median(wall) * 1e6),
                "cpu_us_mean": float(np.mean(cpu) * 1e6),
                "calls_median": float(np.median(calls)), "calls_mean": float(np.mean(calls)),
                "accepted": int(valid.sum()), "valid": valid.tolist(), "calls": calls.tolist()}
        cert = np.array(results[set_name]["certified"]["valid"])
        fine = np.array(results[set_name]["discretized 0.005"]["valid"])
        results[set_name]["certified_accepts_fine_refuses"] = int(np.sum(cert & ~fine))
        results[set_name]["fine_accepts_certified_refuses"] = int(np.sum(fine & ~cert))

    m = machine()
    payload = {"machine": m, "scene": "ur5-obstacles", "paths_per_set": n, "repeats": reps,
               "seed": args.seed, "sets": {k: list(v) for k, v in SETS.items()}, "results": results}
    lines = [
        f"# Path validation, ur5-obstacles ({m['date']}, commit {m['commit']}, {m['cpus']} CPUs)",
        "",
        f"{n} random straight paths per set between free configurations; medians over paths of "
        f"the median of {reps} repetitions. short: weighted length in [0.05, 0.1]; long: 1.0.",
        "",
        "| paths | validator | CPU us/path | wall us/path | mean CPU us/path | collision calls (median) "
        "| calls (mean) | accepted |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for set_name in path_sets:
        for v_name in validators:
            r = results[set_name][v_name]
            lines.append(f"| {set_name} | {v_name} | {r['cpu_us_median']:.0f} | {r['wall_us_median']:.0f} | "
                         f"{r['cpu_us_mean']:.0f} | {r['calls_median']:.0f} | {r['calls_mean']:.1f} | "
                         f"{r['accepted']}/{n} |")
    lines.append("")
    for set_name in path_sets:
        r = results[set_name]
        lines.append(f"- {set_name}: certified accepts / discretized 0.005 refuses: "
                     f"{r['certified_accepts_fine_refuses']}; discretized 0.005 accepts / certified "
                     f"refuses: {r['fine_accepts_certified_refuses']}")
    table = "\n".join(lines)
    out = write("validation-quick" if args.quick else "validation", payload, table)
    print(table)
    print(f"\nwritten {out}")
    if args.profile:
        for set_name, paths in path_sets.items():
            print(f"\n## profile: certified validation, {set_name} paths\n")
            profile(validators["certified"], paths)
    return 0


if __name__ == "__main__":
    sys.exit(main())
