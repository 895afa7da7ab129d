"""``foliation plot``: joint positions and velocities of a trajectory over time.

One row per joint; left column positions with the joint bounds dashed, right column
velocities with the velocity limits dashed. Segment boundaries are grey vertical lines,
labelled with the segment's transition when it has one. Needs the ``plot`` extra
(matplotlib); writes any format matplotlib knows from the file name (``.png``, ``.svg``,
``.pdf``).
"""

from __future__ import annotations

import argparse
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

from foliation.cli.common import EXIT_OK, check_output, number, write_output
from foliation.errors import FoliationError, MissingExtraError
from foliation.fileio import write_bytes_atomic

if TYPE_CHECKING:  # imported where used, so that the command line starts fast
    from foliation.optimization.trajectory import Trajectory

__all__ = ["plot_trajectory", "add_parser", "run", "MAX_DPI"]

_MAX_ROWS = 16  # beyond that, joints share rows
MAX_DPI = 600
"""Highest ``--dpi``: a figure of 16 rows is then about 100 megapixels."""


class PlotError(FoliationError):
    """The output file cannot be written."""


def _joint_rows(traj: Trajectory) -> list[tuple[str, list[int], list[int]]]:
    """(label, q indices, v indices) per row; quaternions and (cos, sin) are left out."""
    from foliation.configuration.space import JOINT_TYPES, JointInfo

    rows = []
    v_off = 0
    for j in traj.layout:
        q0, nq, nv = j["q_offset"], j["nq"], j["nv"]
        if j.get("type") in JOINT_TYPES:
            vec = JointInfo(j["name"], j["type"], 0, q0, nq, v_off, nv).q_vector
            qi = list(range(vec.start, vec.stop))
        else:
            qi = list(range(q0, q0 + nq))
        rows.append((j["name"], qi, list(range(v_off, v_off + nv))))
        v_off += nv
    if len(rows) > _MAX_ROWS:  # merge consecutive joints
        per = math.ceil(len(rows) / _MAX_ROWS)
        merged = []
        for k in range(0, len(rows), per):
            grp = rows[k:k + per]
            merged.append((", ".join(r[0] for r in grp), [x for r in grp for x in r[1]],
                           [x for r in grp for x in r[2]]))
        rows = merged
    return rows


def plot_trajectory(traj: Trajectory, output: str | Path, title: str | None = None, dpi: int = 100) -> None:
    """Plot positions and velocities of ``traj`` to ``output`` (format from the suffix),
    written atomically (:func:`foliation.fileio.write_bytes_atomic`: only a regular file is
    replaced).

    Raises:
        MissingExtraError: matplotlib is not installed (extra ``plot``).
        PlotError: the file cannot be written.
    """
    import numpy as np

    try:
        import matplotlib
        matplotlib.use("Agg", force=True)
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingExtraError("matplotlib", "plot") from None
    qn, vn = traj.names
    rows = _joint_rows(traj)
    fig, axes = plt.subplots(len(rows), 2, figsize=(11, 0.6 + 1.55 * len(rows)), sharex=True,
                             squeeze=False)
    t = traj.t
    for r, (label, qi, vi) in enumerate(rows):
        axp, axv = axes[r]
        for ax, idx, data, names, lo, hi in (
                (axp, qi, traj.q, qn, traj.position_lower, traj.position_upper),
                (axv, vi, traj.v, vn,
                 None if traj.velocity_limit is None else -traj.velocity_limit, traj.velocity_limit)):
            span = []
            for c, i in enumerate(idx):
                color = f"C{c % 10}"
                ax.plot(t, data[:, i], color=color, lw=1.2, label=names[i].rsplit("/", 1)[-1])
                span += [float(np.min(data[:, i])), float(np.max(data[:, i]))]
                for b in (lo, hi):
                    if b is not None and math.isfinite(b[i]):
                        ax.axhline(b[i], color=color, ls="--", lw=0.8, alpha=0.7)
            if span:  # show bounds near the curves; far ones would flatten them
                low, high = min(span), max(span)
                pad = 0.15 * max(high - low, 1e-3)
                near = 2 * (high - low) + 4 * pad
                vals = [x for bnd in (lo, hi) if bnd is not None for x in (bnd[i] for i in idx)
                        if math.isfinite(x) and low - near <= x <= high + near]
                ax.set_ylim(min([low, *vals]) - pad, max([high, *vals]) + pad)
            for g in traj.segments:
                ax.axvline(g.t0, color="0.6", lw=0.8)
            if traj.segments:
                ax.axvline(traj.segments[-1].t1, color="0.6", lw=0.8)
            ax.grid(alpha=0.3)
            if len(idx) > 1:
                ax.legend(fontsize=6, loc="upper right", ncol=min(len(idx), 4))
        axp.set_ylabel(label.rsplit("/", 1)[-1] if len(rows) <= _MAX_ROWS else label, fontsize=8)
    axes[0][0].set_title("position (rad, m)", fontsize=9)
    axes[0][1].set_title("velocity (rad/s, m/s)", fontsize=9)
    for g in traj.segments:
        if g.transition:
            axes[0][0].annotate(g.transition, xy=(g.t0, 1.0), xycoords=("data", "axes fraction"),
                                fontsize=6, rotation=30, va="bottom")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    head = title or (f"{traj.problem}: " if traj.problem else "")
    fig.suptitle(f"{head}{traj.duration:.2f} s, {len(traj.segments)} segments"
                 + (f", {traj.method}" if traj.method else ""), fontsize=10)
    fig.tight_layout()
    out = Path(output)
    try:  # rendered in memory, then written atomically: never a half-written image
        buf = io.BytesIO()
        fig.savefig(buf, dpi=dpi, format=out.suffix[1:] or None)
        write_bytes_atomic(out, buf.getvalue())
    except (OSError, ValueError) as exc:
        raise PlotError(f"{out}: cannot write the plot: {exc}") from None
    finally:
        plt.close(fig)


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("plot", help="plot a trajectory file (needs the plot extra)")
    p.add_argument("trajectory", help="trajectory file (.json or .csv) from `solve --trajectory`")
    p.add_argument("--output", "-o", required=True, help="image to write (.png, .svg, .pdf)")
    p.add_argument("--force", action="store_true",
                   help="write through a symbolic link (to its target), into a FIFO or a device")
    p.add_argument("--title", help="figure title")
    p.add_argument("--dpi", type=number(int, at_least=1, at_most=MAX_DPI), default=100,
                   help=f"resolution of raster images, 1 to {MAX_DPI} (default 100)")
    return p


def run(args) -> int:
    check_output(args.output, "output file", args.force)
    from foliation.optimization.trajectory import read_trajectory

    traj = read_trajectory(args.trajectory)
    write_output(args.output, "output file", args.force,
                 lambda p: plot_trajectory(traj, p, args.title, args.dpi))
    print(f"{args.output}: {traj.duration:.3f} s, {len(traj.t)} samples")
    return EXIT_OK
