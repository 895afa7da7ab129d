"""Benchmark of inverse kinematics (``foliation.solve_ik``) on reachable UR5 tool poses.

Usage::

    python benchmarks/bench_ik.py [--quick] [--poses N] [--restarts R] [--seed S]
                                  [--peer-python PATH]

Workload, on ur5-obstacles (UR5 joint-limited, pillars, table and wall): ``--poses``
(default 1000) targets, the ``ur5/tool0`` pose (full 6-row mask) of configurations drawn
uniformly in the bounds from ``--seed`` and kept when in bounds and collision free. Each
target is solved by :func:`foliation.solve_ik` from random starts only (``q_start=None``:
never from the generating configuration), ``restarts`` of them (default 20), with a
generator seeded per target (``seed + 1 + index``). A target counts as solved when a
configuration is returned; every returned configuration is checked independently here:
pinocchio forward kinematics within 1e-4 of the target (translation rows in metres, the
rotation vector rows in radians, inf norm), within the bounds and collision free
(``problem.validate_configuration``).

Reported: success rate, CPU and wall time per solved target (total time over all targets,
failures included, divided by the solved ones), the median per target, attempts per
solution and the failure causes. ``--peer-python`` runs pyroboplan's ``DifferentialIk`` on
the same targets in that interpreter (a separate virtual environment with ``pyroboplan``
installed; never foliation's dependency), with the same 20-attempt budget, the same
collision model (pickled) and the same independent check of its answers; without it the
peer is skipped. Writes ``benchmarks/results/ik.json`` (``ik-quick`` with ``--quick``) and
prints a markdown table.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only cost

import argparse
import json
import pickle
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FRAME = "ur5/tool0"
THRESHOLD = 1e-4


def _pose_error(model, data, fid, q, T) -> float:
    """Inf norm of (position in the target frame, log3 of the relative rotation)."""
    import pinocchio as pin

    pin.framesForwardKinematics(model, data, q)
    E = T.actInv(data.oMf[fid])
    return float(max(np.abs(E.translation).max(), np.abs(pin.log3(E.rotation)).max()))


def make_targets(problem, n: int, seed: int) -> list[np.ndarray]:
    """``n`` tool poses ``[x y z qx qy qz qw]`` of valid configurations drawn from ``seed``."""
    import pinocchio as pin

    space, model = problem.space, problem.space.model
    data, fid = model.createData(), model.getFrameId(FRAME)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = space.random(rng)
        if problem.validate_configuration(q) is None:
            pin.framesForwardKinematics(model, data, q)
            out.append(pin.SE3ToXYZQUAT(data.oMf[fid]).copy())
    return out


def check(problem, q, T) -> str | None:
    """Why ``q`` is not a valid answer for pose ``T`` (``None``: valid)."""
    model = problem.space.model
    if q.shape != (model.nq,) or not np.all(np.isfinite(q)):
        return "shape"
    if _pose_error(model, model.createData(), model.getFrameId(FRAME), q, T) > THRESHOLD:
        return "pose"
    f = problem.validate_configuration(q)
    return None if f is None else f.reason.value


def run_ours(problem, targets, restarts: int, seed: int) -> dict:
    import pinocchio as pin

    from foliation.ik import PoseTarget, solve_ik

    cpu, wall, per, attempts = [], [], [], 0
    causes: Counter[str] = Counter()
    solved = bad = 0
    for k, x in enumerate(targets):
        rng = np.random.default_rng(seed + 1 + k)
        t0, w0 = time.process_time(), time.perf_counter()
        res = solve_ik(problem, [PoseTarget(FRAME, x)], rng, restarts=restarts)
        dc, dw = time.process_time() - t0, time.perf_counter() - w0
        cpu.append(dc)
        wall.append(dw)
        attempts += res.attempts
        causes.update(res.failures)
        if res.success:
            why = check(problem, res.solutions[0], pin.XYZQUATToSE3(x))
            if why is None:
                solved += 1
                per.append(dc)
            else:
                bad += 1
    return _summary("foliation solve_ik", len(targets), solved, bad, cpu, wall, per, attempts, causes)


def _summary(name, n, solved, bad, cpu, wall, per, attempts, causes) -> dict:
    s = max(solved, 1)
    return {"solver": name, "targets": n, "solved": solved, "invalid_answers": bad,
            "success_rate": solved / n, "cpu_ms_per_solution": 1e3 * sum(cpu) / s,
            "wall_ms_per_solution": 1e3 * sum(wall) / s,
            "cpu_ms_median_solved": 1e3 * float(np.median(per)) if per else None,
            "attempts_per_solution": attempts / s if attempts else None,
            "failures": dict(causes.most_common())}


# -- the peer, in its own interpreter --------------------------------------------------------

def peer_worker(job: Path) -> None:
    """Run pyroboplan's DifferentialIk on the job's targets; print JSON (no foliation here)."""
    import pinocchio as pin
    from pyroboplan.ik.differential_ik import DifferentialIk, DifferentialIkOptions

    with open(job, "rb") as f:
        spec = pickle.load(f)
    model, geom = spec["model"], spec["geometry"]
    out = []
    for k, x in enumerate(spec["targets"]):
        opts = DifferentialIkOptions(max_retries=spec["restarts"] - 1, max_translation_error=THRESHOLD,
                                     max_rotation_error=THRESHOLD, rng_seed=spec["seed"] + 1 + k)
        ik = DifferentialIk(model, collision_model=geom, options=opts)
        t0, w0 = time.process_time(), time.perf_counter()
        q = ik.solve(FRAME, pin.XYZQUATToSE3(np.array(x)))
        out.append({"cpu": time.process_time() - t0, "wall": time.perf_counter() - w0,
                    "q": None if q is None else [float(v) for v in q]})
    print(json.dumps(out))


def run_peer(problem, targets, restarts: int, seed: int, python: str) -> dict:
    import pinocchio as pin

    with tempfile.TemporaryDirectory(prefix="foliation-bench-ik-") as d:
        job = Path(d) / "job.pkl"
        with open(job, "wb") as f:
            pickle.dump({"model": problem.robot.model, "geometry": problem.robot.collision_model,
                         "targets": [list(map(float, x)) for x in targets], "restarts": restarts,
                         "seed": seed}, f)
        p = subprocess.run([python, str(Path(__file__).resolve()), "--peer-worker", str(job)],
                           capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"peer failed: {p.stderr[-2000:]}")
    rows = json.loads(p.stdout.strip().splitlines()[-1])
    solved = bad = 0
    per: list[float] = []
    causes: Counter[str] = Counter()
    for r, x in zip(rows, targets, strict=True):
        if r["q"] is None:
            causes["none found"] += 1
            continue
        why = check(problem, np.array(r["q"]), pin.XYZQUATToSE3(x))
        if why is None:
            solved += 1
            per.append(r["cpu"])
        else:
            bad += 1
            causes[f"invalid answer: {why}"] += 1
    return _summary("pyroboplan DifferentialIk", len(targets), solved, bad, [r["cpu"] for r in rows],
                    [r["wall"] for r in rows], per, 0, causes)


def table(rows: list[dict], meta: dict) -> str:
    lines = [f"IK on {meta['targets']} reachable `{FRAME}` poses of ur5-obstacles (seed {meta['seed']}, "
             f"{meta['restarts']} restarts, commit {meta['machine']['commit']})", "",
             "| solver | solved | invalid answers | CPU ms / solution | wall ms / solution | "
             "median CPU ms (solved) | attempts / solution | failures |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fails = ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "-"
        med = "-" if r["cpu_ms_median_solved"] is None else f"{r['cpu_ms_median_solved']:.2f}"
        att = "-" if r["attempts_per_solution"] is None else f"{r['attempts_per_solution']:.2f}"
        lines.append(f"| {r['solver']} | {r['solved']}/{r['targets']} ({100 * r['success_rate']:.1f} %) | "
                     f"{r['invalid_answers']} | {r['cpu_ms_per_solution']:.2f} | "
                     f"{r['wall_ms_per_solution']:.2f} | {med} | {att} | {fails} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="100 targets")
    ap.add_argument("--poses", type=int, default=None, help="targets (default 1000; 100 with --quick)")
    ap.add_argument("--restarts", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--peer-python", default=None, help="interpreter with pyroboplan installed")
    ap.add_argument("--peer-worker", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.peer_worker is not None:
        peer_worker(args.peer_worker)
        return 0
    try:
        import foliation  # noqa: F401
    except ImportError:  # running from a source checkout
        sys.path.insert(0, str(HERE.parent / "src"))
    sys.path.insert(0, str(HERE))
    from common import machine, write

    from foliation.problems import load_problem, resolve_problem

    n = args.poses or (100 if args.quick else 1000)
    problem = load_problem(resolve_problem("ur5-obstacles")).build()
    targets = make_targets(problem, n, args.seed)
    rows = [run_ours(problem, targets, args.restarts, args.seed)]
    if args.peer_python:
        rows.append(run_peer(problem, targets, args.restarts, args.seed, args.peer_python))
    meta = {"targets": n, "seed": args.seed, "restarts": args.restarts, "machine": machine(),
            "command": " ".join(["python", "benchmarks/bench_ik.py", *(argv if argv is not None
                                                                        else sys.argv[1:])])}
    md = table(rows, meta)
    write("ik-quick" if args.quick else "ik", {**meta, "rows": rows}, md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
