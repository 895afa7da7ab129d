"""Static collision checks on ur5-obstacles: foliation's CollisionChecker against a raw
pinocchio loop on the same configurations, in the same run.

    python benchmarks/bench_collision.py            # 2000 configurations, 9 repetitions
    python benchmarks/bench_collision.py --quick    # 500 configurations, 5 repetitions

Every call stops at the first colliding pair (``computeCollisions(..., True)``). Two
workloads: uniform random configurations within the joint bounds (most of them collide,
so most calls stop early), and collision-free ones only (every pair is checked: the
worst case, and what path validation spends its time on). Loops alternate between the
variants in each repetition; figures are medians over repetitions of the time per call,
CPU (``time.process_time``) beside wall (``time.perf_counter``). The target is a checker
within 1.5x of the raw loop.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, write  # noqa: E402

from foliation.collision import CollisionChecker  # noqa: E402
from foliation.configuration import ConfigurationSpace, reach_weights  # noqa: E402
from foliation.model import CompositeRobot, ModelSpec, geometry_reach  # noqa: E402
from foliation.model.resources import bundled_scenes_dir  # noqa: E402

UR = "package://example-robot-data/robots/ur_description/"
TARGET_RATIO = 1.5


def ur5_obstacles() -> tuple[CompositeRobot, ConfigurationSpace]:
    """The ur5-obstacles scene (as in the bundled problem file), with reach weights."""
    scenes = bundled_scenes_dir()
    specs = [ModelSpec("ur5", UR + "urdf/ur5_joint_limited_robot.urdf",
                       UR + "srdf/ur5_joint_limited_robot.srdf")]
    specs += [ModelSpec(n, scenes / f"{n}.urdf", kind="environment") for n in ("obstacles", "table", "wall")]
    robot = CompositeRobot.build(specs)
    space = ConfigurationSpace(robot.model)
    space.set_weights(reach_weights(space, geometry_reach(robot.model, robot.collision_model)))
    return robot, space


def timed(fn, qs) -> tuple[float, float]:
    """(CPU s, wall s) of ``fn(q)`` over all ``qs``."""
    c0, w0 = time.process_time(), time.perf_counter()
    for q in qs:
        fn(q)
    return time.process_time() - c0, time.perf_counter() - w0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--configs", type=int)
    ap.add_argument("--repeats", type=int)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    n = args.configs or (500 if args.quick else 2000)
    reps = args.repeats or (5 if args.quick else 9)

    robot, space = ur5_obstacles()
    model, gm = robot.model, robot.collision_model
    checker = CollisionChecker(robot)
    data, gdata = model.createData(), pin.GeometryData(gm)

    def raw(q):
        return pin.computeCollisions(model, data, gm, gdata, q, True)

    rng = np.random.default_rng(args.seed)
    random_qs = [space.random(rng) for _ in range(n)]
    colliding = sum(bool(raw(q)) for q in random_qs)
    free_qs = []
    while len(free_qs) < n:
        q = space.random(rng)
        if not raw(q):
            free_qs.append(q)

    variants = {
        "raw computeCollisions": raw,
        "CollisionChecker.in_collision": checker.in_collision,
        "CollisionChecker.check": checker.check,
        "CollisionChecker.distance_lower_bounds": checker.distance_lower_bounds,
    }
    workloads = {"random": random_qs, "free": free_qs}
    samples = {w: {v: [] for v in variants} for w in workloads}
    for r in range(reps):
        for w, qs in workloads.items():
            names = list(variants)
            if r % 2:
                names.reverse()  # alternate the order against drifts of the machine
            for v in names:
                cpu, wall = timed(variants[v], qs)
                samples[w][v].append((cpu / len(qs), wall / len(qs)))

    results = {}
    for w in workloads:
        results[w] = {}
        for v in variants:
            a = np.array(samples[w][v])
            results[w][v] = {"cpu_us": float(np.median(a[:, 0]) * 1e6),
                             "wall_us": float(np.median(a[:, 1]) * 1e6)}
        base = results[w]["raw computeCollisions"]
        for v in variants:
            r = results[w][v]
            r["ratio_cpu"] = r["cpu_us"] / base["cpu_us"]
            r["ratio_wall"] = r["wall_us"] / base["wall_us"]
            r["checks_per_s_cpu"] = 1e6 / r["cpu_us"]
    ratio = max(results[w]["CollisionChecker.in_collision"]["ratio_cpu"] for w in workloads)
    m = machine()
    payload = {"machine": m, "scene": "ur5-obstacles", "collision_pairs": len(robot.collision_pairs),
               "configurations": n, "repeats": reps, "seed": args.seed,
               "random_colliding_fraction": colliding / n, "results": results,
               "in_collision_ratio_cpu_max": ratio, "target_ratio": TARGET_RATIO,
               "within_target": bool(ratio <= TARGET_RATIO)}
    lines = [
        f"# Static collision checks, ur5-obstacles ({m['date']}, commit {m['commit']}, {m['cpus']} CPUs)",
        "",
        f"{len(robot.collision_pairs)} collision pairs, stop at first collision; {n} configurations per "
        f"workload, medians of {reps} repetitions. `random`: uniform in the bounds "
        f"({100 * colliding / n:.0f}% colliding); `free`: collision-free only (all pairs checked).",
        "",
        "| workload | call | CPU us/check | wall us/check | checks/s (CPU) | ratio to raw (CPU) | ratio (wall) |",
        "|---|---|---|---|---|---|---|",
    ]
    for w in workloads:
        for v in variants:
            r = results[w][v]
            lines.append(f"| {w} | `{v}` | {r['cpu_us']:.1f} | {r['wall_us']:.1f} | "
                         f"{r['checks_per_s_cpu']:.0f} | {r['ratio_cpu']:.2f} | {r['ratio_wall']:.2f} |")
    lines += ["", f"`in_collision` / raw (CPU, worst workload): {ratio:.2f} "
              f"(target <= {TARGET_RATIO}: {'met' if ratio <= TARGET_RATIO else 'NOT met'})"]
    table = "\n".join(lines)
    out = write("collision-quick" if args.quick else "collision", payload, table)
    print(table)
    print(f"\nwritten {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
