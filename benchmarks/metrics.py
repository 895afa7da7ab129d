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


def common_metrics(problem, qs, names=None, retiming=None) -> dict:
    """The common metric of one path from its samples, the same function for both sides
    (``compare.py``, with this interpreter's foliation): ``qs`` (n, nq) in the order of
    ``names`` (one per coordinate, as ``hpp/hpp_solve.py``'s ``coordinate_names``:
    ``ur5/shoulder_pan_joint``, ``pokeball/root_joint[3]``; ``None``: the problem's own
    layout), reordered to the problem's layout.

    Returns the figures of :func:`foliation.paths.metrics.path_metrics` (robot joint-space
    length per robot model, object travel, changes of state between consecutive samples,
    each sample's state being :meth:`ConstraintGraph.state_of`) and the duration and stops
    of the time-optimal trajectory through the samples (:func:`foliation.optimization.
    trajectory.retime`, default limits; at rest wherever the samples' state changes)."""
    import time
    from itertools import pairwise

    from foliation.optimization.trajectory import RetimingOptions, retime
    from foliation.paths.metrics import coordinate_order, path_metrics, sample_states
    from foliation.paths.path import PathVector, StraightPath

    c0 = time.process_time()
    space = problem.space
    qs = np.asarray(qs, dtype=float)
    if names is not None:
        qs = qs[:, coordinate_order(space, list(names))]
    graph = getattr(problem, "graph", None)
    states = sample_states(graph, qs) if graph is not None else None
    m = path_metrics(problem.robot, space, qs, states).as_dict()
    path = PathVector(space, [StraightPath(space, a, b) for a, b in pairwise(qs)])
    piece_states = None if states is None else states[1:]
    traj = retime(path, space, retiming or RetimingOptions(), states=piece_states)
    m.update(trajectory_duration_s=traj.duration, trajectory_stops=traj.stats["stops"],
             metrics_cpu_s=time.process_time() - c0)
    return m

