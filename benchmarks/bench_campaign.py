"""Campaign throughput: 2 local workers against 1, and the Ray executor against the local pool.

    PYTHONPATH=src python benchmarks/bench_campaign.py --runs 40
    PYTHONPATH=src python benchmarks/bench_campaign.py --runs 200      # the issue's size

One campaign of ``--runs`` short runs (``ur5-obstacles``, bi-RRT, discretized 0.05, no path
optimization, one seed per run), run three times into fresh databases: local pool with
1 job, local pool with 2 jobs, Ray with 2 CPUs (a local instance, its start-up timed
apart). Reported: wall time of each campaign, the speed-up of 2 jobs over 1, and the
overhead per run of each executor (campaign wall x jobs / runs, less the runs' own mean
wall time as measured inside each run's process); a run's CPU beside its wall time tells
how much of a slow-down is the machine's other load. Writes ``results/campaign.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from common import RESULTS, machine  # noqa: E402

CAMPAIGN = """
schema: 1
name: bench-campaign
problems: [ur5-obstacles]
planners: [{{name: birrt, planner: birrt, time_limit: 10, optimize: false}}]
validations: [{{method: discretized, step: 0.05}}]
seeds: {{count: {runs}}}
"""


def _campaign(tmp: Path, runs: int):
    from foliation.campaign.spec import load_campaign

    f = tmp / "bench.yaml"
    f.write_text(CAMPAIGN.format(runs=runs))
    return load_campaign(f)


def _timed(campaign, db: Path, executor) -> tuple[float, list[dict]]:
    from foliation.campaign.database import read_runs
    from foliation.campaign.engine import run_campaign

    t = time.perf_counter()
    run_campaign(campaign, db, executor)
    wall = time.perf_counter() - t
    return wall, read_runs(db)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args(argv)
    from foliation.campaign.executors import LocalExecutor, RayExecutor

    rows = []
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        c = _campaign(tmp, args.runs)
        for jobs in (1, 2):
            wall, runs = _timed(c, tmp / f"local{jobs}.db", LocalExecutor(jobs))
            rows.append(("local", jobs, wall, runs, None))
        if not args.no_ray:
            import ray

            t = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": os.environ.get("PYTHONPATH", "")}})
            start = time.perf_counter() - t
            try:
                wall, runs = _timed(c, tmp / "ray.db", RayExecutor(init=False))
            finally:
                ray.shutdown()
            rows.append(("ray", 2, wall, runs, start))
    load_after = os.getloadavg()[0]
    m = machine()
    one = rows[0][2]
    lines = [f"# Campaign throughput ({args.runs} runs)", "",
             f"`PYTHONPATH=src python benchmarks/bench_campaign.py --runs {args.runs}` on {m['cpus']} CPUs "
             f"({m['processor']}), commit {m['commit']}, {m['date']}; the machine is shared: load "
             f"average {load_before:.2f} before, {load_after:.2f} after (ours included), so the "
             "figures carry the other work's load.", "",
             "Each run: ur5-obstacles, bi-RRT, discretized 0.05, no optimization, its own process "
             "(forked from a preloaded forkserver), loading the problem and planning.", "",
             "| executor | jobs | campaign wall (s) | speed-up vs 1 job | mean run wall inside its "
             "process (s) | its CPU (s) | overhead per run (s) | solved |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for kind, jobs, wall, runs, start in rows:
        inside = statistics.fmean(r["total_wall_time"] for r in runs)
        cpu = statistics.fmean(r["total_cpu_time"] for r in runs)
        overhead = wall * jobs / len(runs) - inside
        solved = sum(bool(r["solved"]) for r in runs)
        extra = f" (+ {start:.1f} s to start Ray)" if start is not None else ""
        lines.append(f"| {kind} | {jobs} | {wall:.1f}{extra} | {one / wall:.2f} | {inside:.3f} | "
                     f"{cpu:.3f} | {overhead:.3f} | {solved}/{len(runs)} |")
    if len(rows) == 3:
        per_run = (rows[2][2] - rows[1][2]) / args.runs * 1000
        lines += ["", f"Ray against the local pool (2 jobs each): {per_run:+.0f} ms per run of "
                      "campaign wall time."]
    text = "\n".join(lines) + "\n"
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "campaign.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
