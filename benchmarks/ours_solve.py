"""Solve ONE benchmark problem with foliation and print ONE JSON line (the fields of
``hpp/hpp_solve.py``'s output), for side-by-side runs in fresh processes. After a
successful run the path is optimized as ``foliation solve`` does (``--no-optimize``
skips it): ``path_length`` is the planned length, ``path_length_optimized`` the
optimized one, ``optimization_cpu_s`` the optimization's CPU time (not in ``cpu_time_s``).

    python benchmarks/ours_solve.py --problem grasp-ball --seed 3 --validation certified --cpu-budget 30
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--problem", required=True)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--planner", default=None, help="birrt, diffusing (motion problems)")
    ap.add_argument("--validation", default="certified", choices=("certified", "discretized"))
    ap.add_argument("--step", type=float, default=0.05)
    ap.add_argument("--cpu-budget", type=float, default=30.0)
    ap.add_argument("--no-optimize", action="store_true",
                    help="skip the path optimization (by default: the problem file's, as `foliation solve`)")
    args = ap.parse_args(argv)
    from foliation.planners import PlannerOptions, make_planner
    from foliation.problems import ValidationSettings, load_problem, resolve_problem

    spec = load_problem(resolve_problem(args.problem))
    t = time.process_time()
    problem = spec.build(ValidationSettings(method=args.validation, step=args.step))
    setup = time.process_time() - t
    opts = PlannerOptions(time_limit=args.cpu_budget, clock="cpu")
    rng = np.random.default_rng(args.seed)
    out = {"problem": args.problem, "validation": args.validation,
           "step": args.step if args.validation == "discretized" else None, "seed": args.seed,
           "setup_cpu_s": setup, "error": None}
    if spec.is_manipulation:
        from foliation.manipulation.planner import ManipulationRRT

        res = ManipulationRRT(problem, opts, **spec.planner.manipulation_kwargs).solve(rng)
        out["planner"] = "manipulation"
        out["transitions"] = res.transition_stats
    else:
        out["planner"] = args.planner or spec.planner.name
        res = make_planner(out["planner"], problem, opts).solve(rng)
    out.update(solved=res.solved, cpu_time_s=res.stats.cpu_time_s if res.solved else args.cpu_budget,
               cpu_time_used_s=res.stats.cpu_time_s, wall_time_s=res.stats.wall_time_s,
               nodes=res.stats.nodes, iterations=res.stats.iterations,
               path_length=res.path.length if res.solved else None, path_length_optimized=None,
               optimization_cpu_s=None, optimizer=None)
    if res.solved and not args.no_optimize:
        out.update(optimize(spec, problem, res, rng))
    print(json.dumps(out))


def optimize(spec, problem, res, rng) -> dict:
    """The path optimization of `foliation solve` (the problem file's iterations): random
    shortcut then partial shortcut, along transitions for manipulation problems. Its CPU
    time is not part of ``cpu_time_s``."""
    from foliation.optimization.shortcut import (
        PartialShortcutOptions, ShortcutOptions, partial_shortcut, random_shortcut)

    t = time.process_time()
    n, m = spec.shortcut_iterations, spec.partial_shortcut_iterations
    if spec.is_manipulation:
        from foliation.optimization.transition_shortcut import (
            partial_shortcut_along_transitions, shortcut_along_transitions)
        edges = res.edges
        if n:
            edges = shortcut_along_transitions(problem.graph, edges, rng, ShortcutOptions(n))
        if m:
            edges = partial_shortcut_along_transitions(problem.graph, edges, rng, PartialShortcutOptions(m))
        length = sum(e.path.length for e in edges)
        name = "shortcut_along_transitions + partial_shortcut_along_transitions"
    else:
        path = res.path
        if n:
            path = random_shortcut(problem, path, rng, ShortcutOptions(n))
        if m:
            path = partial_shortcut(problem, path, rng, PartialShortcutOptions(m))
        length = path.length
        name = "random_shortcut + partial_shortcut"
    return {"path_length_optimized": length, "optimization_cpu_s": time.process_time() - t,
            "optimizer": f"{name} ({n} + {m} iterations)"}


if __name__ == "__main__":
    main()
