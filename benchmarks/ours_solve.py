"""Solve ONE benchmark problem with foliation and print ONE JSON line (the fields of
``hpp/hpp_solve.py``'s output), for side-by-side runs in fresh processes. After a
successful run the path is optimized as ``foliation solve`` does (``--no-optimize``
skips it): ``path_length`` is the planned length, ``path_length_optimized`` the
optimized one, ``optimization_cpu_s`` the optimization's CPU time (not in ``cpu_time_s``).
Then the final path is sampled at ``--samples`` evenly spaced parameters: ``arm_length_rad``
(the arm's joint-space length, computed as ``hpp/hpp_solve.py`` does) and
``bound_excursion``; that measurement's CPU is ``measurement_cpu_s`` (``compare.py`` takes
it out of the process's whole CPU). ``--projector-step`` replaces the graph's path
projector step.

    python benchmarks/ours_solve.py --problem grasp-ball --seed 3 --validation certified --cpu-budget 30
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from metrics import path_metrics  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--problem", required=True)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--planner", default=None, help="birrt, diffusing (motion problems)")
    ap.add_argument("--validation", default="certified", choices=("certified", "discretized"))
    ap.add_argument("--step", type=float, default=0.05)
    ap.add_argument("--cpu-budget", type=float, default=30.0)
    ap.add_argument("--projector-step", type=float, default=None,
                    help="step of the graph's path projector (default: the problem file's)")
    ap.add_argument("--samples", type=int, default=4001,
                    help="evenly spaced samples of the final path for the path metrics "
                         "(arm joint-space length, bound excursion; 0: none), as "
                         "hpp_solve.py's --check-samples")
    ap.add_argument("--samples-out", metavar="FILE.npz", default=None,
                    help="write the --samples configurations of the final path and their "
                         "coordinate names there (compare.py's common metric)")
    ap.add_argument("--no-optimize", action="store_true",
                    help="skip the path optimization (by default: the problem file's, as `foliation solve`)")
    args = ap.parse_args(argv)
    from foliation.planners import PlannerOptions, make_planner
    from foliation.problems import ValidationSettings, load_problem, resolve_problem

    spec = load_problem(resolve_problem(args.problem))
    if args.projector_step is not None:
        spec = with_projector_step(spec, args.projector_step)
    t = time.process_time()
    problem = spec.build(ValidationSettings(method=args.validation, step=args.step))
    setup = time.process_time() - t
    opts = PlannerOptions(time_limit=args.cpu_budget, clock="cpu")
    rng = np.random.default_rng(args.seed)
    out = {"problem": args.problem, "validation": args.validation,
           "step": args.step if args.validation == "discretized" else None, "seed": args.seed,
           "setup_cpu_s": setup, "error": None,
           "projector_step": projector_step(spec) if spec.is_manipulation else None}
    if spec.is_manipulation:
        from foliation.manipulation.planner import ManipulationRRT

        res = ManipulationRRT(problem, opts, **spec.planner.settings).solve(rng)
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
    final = None
    if res.solved:
        final = res.path
        if not args.no_optimize:
            opt, final = optimize(spec, problem, res, rng)
            out.update(opt)
    # Measurement (not part of the work compared): dense samples of the final path; its
    # CPU time is reported so that the caller can take it out of the whole process's.
    m0 = time.process_time()
    if final is not None and args.samples > 0:
        try:
            out.update(measure(problem, final, args.samples, args.samples_out))
        except Exception as e:  # noqa: BLE001 - the measurement never fails the run
            out["measurement_error"] = f"{type(e).__name__}: {e}"
    out["measurement_cpu_s"] = time.process_time() - m0
    print(json.dumps(out))


def projector_step(spec):
    section = spec.factory if spec.factory is not None else spec.graph
    return section.projector.step


def with_projector_step(spec, step: float):
    """The problem with its graph's path projector step replaced."""
    import dataclasses

    if not spec.is_manipulation:
        raise SystemExit("--projector-step needs a manipulation problem")
    key = "factory" if spec.factory is not None else "graph"
    section = getattr(spec, key)
    projector = section.projector.model_copy(update={"step": step})
    return dataclasses.replace(spec, **{key: section.model_copy(update={"projector": projector})})


def measure(problem, path, samples: int, samples_out: str | None = None) -> dict:
    """``samples`` evenly spaced parameters of the final path (as hpp_solve.py's
    check_path): the arm's joint-space length and the largest bound excursion; with
    ``samples_out``, the samples and their coordinate names written there (as
    hpp_solve.py's ``--samples-out``)."""
    space = problem.space
    model = space.model if hasattr(space, "model") else problem.robot.model
    arm, names = [], [None] * model.nq
    for j in range(1, model.njoints):
        iq, nq = model.joints[j].idx_q, model.joints[j].nq
        for i in range(nq):
            names[iq + i] = model.names[j] + (f"[{i}]" if nq > 1 else "")
        if model.names[j].split("/")[0] in ("ur5", "ur3"):
            arm.extend(range(iq, iq + nq))
    L = path.length
    qs = np.array([path(L * k / max(samples - 1, 1)) for k in range(samples)])
    m = path_metrics(qs, arm, space.lower, space.upper, names)
    out = {**m, "path_samples": samples}
    if samples_out:
        np.savez(samples_out, q=qs, names=np.asarray(names, dtype=str))
        out["samples_file"] = samples_out
    return out


def optimize(spec, problem, res, rng) -> dict:
    """The path optimization of `foliation solve`
    (:func:`foliation.optimization.solution.solution` with the problem file's options:
    its iterations and CPU budget); the final path is the solution's straight pieces.
    Its CPU time is not part of ``cpu_time_s``."""
    from foliation.optimization.solution import solution

    t = time.process_time()
    opts = spec.optimization
    sol = solution(problem, res, rng, opts)
    cpu = time.process_time() - t
    n, m = opts.shortcut_iterations, opts.partial_shortcut_iterations
    kind = "along transitions" if spec.is_manipulation else "random + partial shortcut"
    out = {"path_length_optimized": sol.path.length, "optimization_cpu_s": cpu,
           "optimizer": f"solution(): {kind} ({n} + {m} iterations, "
                        f"{getattr(opts, 'time_limit', None)} s CPU budget)",
           "optimization_stats": getattr(sol, "optimization_stats", None)}
    if sol.labels is not None:
        from foliation.paths.metrics import state_changes

        out["state_changes_segments"] = state_changes([lab.get("state") for lab in sol.labels])
    return out, sol.path


if __name__ == "__main__":
    main()
