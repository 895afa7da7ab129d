"""The common metric of path length, computed the same way on both sides of a comparison."""

from __future__ import annotations

import numpy as np

__all__ = ["path_metrics"]


def path_metrics(qs, arm, lower, upper, names) -> dict:
    """From dense samples of a path (one configuration per row): the robot's joint-space
    length (radians: summed |difference| of the arm coordinates between consecutive
    samples; also from every other sample, which shows whether the sampling has
    converged) and the largest excursion past a joint bound (amount and coordinate).
    Used by both sides: ``ours_solve.py`` and ``hpp/hpp_solve.py`` (in HPP's venv: numpy
    only)."""
    qs = np.asarray(qs, dtype=float)
    a = qs[:, arm]
    length = float(np.abs(np.diff(a, axis=0)).sum())
    half = float(np.abs(np.diff(a[::2], axis=0)).sum())
    over = np.maximum(qs - np.asarray(upper)[None, :], np.asarray(lower)[None, :] - qs)
    k = int(np.argmax(over.max(axis=0)))
    exc = float(max(over[:, k].max(), 0.0))
    return {"arm_length_rad": round(length, 6), "arm_length_rad_half_samples": round(half, 6),
            "bound_excursion": round(exc, 6),
            "bound_excursion_coordinate": names[k] if exc > 0 else None}
