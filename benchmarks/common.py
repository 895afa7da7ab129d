"""Shared helpers of the benchmark scripts: machine description, statistics, output."""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
from pathlib import Path

import numpy as np

RESULTS = Path(os.environ.get("FOLIATION_BENCH_RESULTS", Path(__file__).parent / "results"))


def machine() -> dict:
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=Path(__file__).parent).stdout.strip()
    except OSError:
        commit = "unknown"
    return {"date": datetime.datetime.now().isoformat(timespec="seconds"),
            "commit": commit, "python": platform.python_version(),
            "machine": platform.machine(), "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine()}


def summarize(runs: list[dict], budget: float) -> dict:
    """Success rate, median and max CPU/wall with failures counted at the budget."""
    cpu = [r["cpu_time_s"] if r["solved"] else budget for r in runs]
    wall = [r["wall_time_s"] if r["solved"] else budget for r in runs]
    solved = [r for r in runs if r["solved"]]

    def med(key):
        vals = [r[key] for r in solved if r.get(key) is not None]
        return float(np.median(vals)) if vals else None

    return {"runs": len(runs), "solved": len(solved),
            "cpu_median_s": float(np.median(cpu)), "cpu_max_s": float(np.max(cpu)),
            "wall_median_s": float(np.median(wall)), "wall_max_s": float(np.max(wall)),
            "nodes_median": float(np.median([r["nodes"] for r in runs])),
            "length_median": med("length"), "length_optimized_median": med("length_optimized")}


def hpp_summary_rows():
    """The ``summary`` rows of every HPP results file (``hpp/run_hpp.py``), oldest file
    first, so that a dict built from them keeps the newest figures."""
    import glob

    for f in sorted(glob.glob(str(RESULTS / "hpp-*.json"))):
        try:
            data = json.loads(Path(f).read_text())
        except (OSError, json.JSONDecodeError):
            continue
        yield from data.get("summary", [])


def write(name: str, payload: dict, table: str) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / f"{name}.json"
    out.write_text(json.dumps(payload, indent=1) + "\n")
    (RESULTS / f"{name}.md").write_text(table + "\n")
    return out


def fmt(x, digits=3):
    if x is None:
        return "-"
    return f"{x:.{digits}g}"
