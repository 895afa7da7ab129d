"""Reports of a campaign database: box plots, success rates, a table of medians.

:func:`write_report` writes, into a folder:

* ``time.png``, ``length.png``: per experiment (problem x validation), box plots per
  planner setting of the planning time (every run, failures at their time, as OMPL does)
  and of the solution length (solved runs);
* ``success.png``: the success rate per planner setting and experiment;
* ``report.md``: per experiment and planner, the runs, the success rate, and the medians
  of time, length, robot joint-space length and memory with their 95 % confidence
  intervals.

An external solver's runs (:mod:`foliation.campaign.external`) are rows of the same
table and boxes of the same plots, beside foliation's.

The interval of a median is distribution-free: the order statistics ``x_(j)`` and
``x_(n-j+1)`` with the largest ``j`` such that ``P(j <= B <= n - j) >= 0.95`` for
``B ~ Binomial(n, 1/2)``: it holds the true median with probability at least 0.95
whatever the distribution; with fewer than 6 runs no ``j`` does, and it is the whole
range.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from foliation.campaign.database import read_runs
from foliation.errors import MissingExtraError

__all__ = ["median_ci", "summary_rows", "markdown_table", "write_report"]


def median_ci(values, confidence: float = 0.95) -> tuple[float, float, float]:
    """``(median, low, high)`` of ``values``: the median and a distribution-free interval
    holding the true median with probability ``confidence`` (module docstring); NaNs for
    no values."""
    from scipy.stats import binom

    x = np.sort(np.asarray([v for v in values if v is not None], dtype=float))
    n = len(x)
    if n == 0:
        return math.nan, math.nan, math.nan
    med = float(np.median(x))
    for j in range(n // 2, 0, -1):  # 1-based order statistics x_(j), x_(n - j + 1)
        if binom.cdf(n - j, n, 0.5) - binom.cdf(j - 1, n, 0.5) >= confidence:
            return med, float(x[j - 1]), float(x[n - j])
    lo, hi = x[0], x[-1]
    return med, float(lo), float(hi)


def _groups(runs: list[dict]) -> dict[tuple[str, str], dict[str, list[dict]]]:
    out: dict[tuple[str, str], dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in runs:
        out[(r["problem"], r["validation"])][r["planner"]].append(r)
    return out


def summary_rows(runs: list[dict]) -> list[dict[str, Any]]:
    """One row per experiment and planner: counts, success rate, medians and intervals."""
    rows = []
    for (problem, validation), by_planner in _groups(runs).items():
        for planner, rs in by_planner.items():
            solved = [r for r in rs if r["solved"]]
            statuses: dict[str, int] = defaultdict(int)
            for r in rs:
                statuses[r["status_name"]] += 1
            rows.append({
                "problem": problem, "validation": validation, "planner": planner, "runs": len(rs),
                "solved": len(solved), "success": len(solved) / len(rs),
                "time": median_ci([r["time"] for r in rs]),
                "length": median_ci([r["solution_length"] for r in solved]),
                "robot_joint_length": median_ci([r["robot_joint_length"] for r in solved]),
                "memory": median_ci([r.get("memory") for r in rs]),
                "statuses": dict(statuses)})
    return rows


def _ci(m: tuple[float, float, float], digits: int = 3) -> str:
    med, lo, hi = m
    if math.isnan(med):
        return "-"
    return f"{med:.{digits}g} [{lo:.{digits}g}, {hi:.{digits}g}]"


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The summary as a markdown table (medians with their 95 % intervals)."""
    head = ("| problem | validation | planner | runs | solved | time (s) | length | robot joint length "
            "| memory (MiB) | outcomes |\n|---|---|---|---:|---:|---|---|---|---|---|\n")
    lines = [f"| {r['problem']} | {r['validation']} | {r['planner']} | {r['runs']} | "
             f"{100 * r['success']:.0f} % | {_ci(r['time'])} | {_ci(r['length'])} | "
             f"{_ci(r['robot_joint_length'])} | {_ci(r.get('memory', (math.nan,) * 3))} | "
             f"{', '.join(f'{k} {v}' for k, v in sorted(r['statuses'].items()))} |" for r in rows]
    return head + "\n".join(lines) + "\n"


def _plt():
    try:
        import matplotlib
    except ImportError:
        raise MissingExtraError("matplotlib", "plot") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_COLUMNS = 5
"""Experiments per row of a box-plot figure."""


def _box_figure(plt, groups, column: str, ylabel: str, solved_only: bool, path: Path) -> None:
    keys = sorted(groups)
    cols = min(len(keys), _COLUMNS)
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(max(4.0, 3.2 * cols), 3.6 * rows), squeeze=False)
    for ax in axes.flat[len(keys):]:
        ax.set_visible(False)
    for ax, key in zip(axes.flat, keys, strict=False):
        planners = sorted(groups[key])
        data = [[r[column] for r in groups[key][p] if r[column] is not None
                 and (r["solved"] or not solved_only)] for p in planners]
        ax.boxplot([d if d else [math.nan] for d in data], tick_labels=planners)
        ax.set_title(f"{key[0]}\n{key[1]}", fontsize=9)
        ax.set_ylabel(ylabel)
        ax.tick_params(axis="x", labelrotation=25, labelsize=8)
        ax.yaxis.grid(True, color="lightgrey")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _success_figure(plt, rows: list[dict], path: Path) -> None:
    labels = [f"{r['problem']}\n{r['validation']}\n{r['planner']}" for r in rows]
    fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(rows)), 3.6))
    ax.bar(range(len(rows)), [100 * r["success"] for r in rows])
    ax.set_xticks(range(len(rows)), labels, fontsize=7)
    ax.set_ylabel("solved (%)")
    ax.set_ylim(0, 105)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(db_path: str | Path, out_dir: str | Path) -> list[Path]:
    """Write the plots and the table of the database ``db_path`` into ``out_dir``
    (created); return the files written.

    Raises:
        CampaignFileError: not a campaign database.
        MissingExtraError: matplotlib is not installed (extra ``plot``).
    """
    runs = read_runs(db_path)
    out = Path(out_dir)
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    rows = summary_rows(runs)
    written = []
    md = out / "report.md"
    md.write_text(f"# Campaign report: {Path(db_path).name}\n\n{len(runs)} runs. Medians with "
                  f"distribution-free 95 % confidence intervals of the median; time: planning time "
                  f"of every run (s, the planner's clock; a failure counts its time limit); lengths: "
                  f"solved runs, `length` each planner's own measure, `robot joint length` the "
                  f"common one (summed joint-space distance of the robots, one function for every "
                  f"planner); memory: each run's own peak resident memory (MiB; an external "
                  f"solver's: its whole process).\n\n"
                  + markdown_table(rows))
    written.append(md)
    if runs:
        groups = _groups(runs)
        for name, column, label, solved_only in (("time.png", "time", "planning time (s)", False),
                                                 ("length.png", "solution_length", "solution length",
                                                  True)):
            _box_figure(plt, groups, column, label, solved_only, out / name)
            written.append(out / name)
        _success_figure(plt, rows, out / "success.png")
        written.append(out / "success.png")
    return written
