"""Rounding the sharp corners of a path of straight pieces, on its leaf.

A path of straight pieces has corners where two shortcut pieces meet. A trajectory that
follows it exactly must stand still at a corner (its velocity changes direction at once),
so :func:`round_corners` replaces the corners sharper than ``tolerance`` (those where
:func:`~foliation.optimization.trajectory.sharp_knots` would stop it) by curves. Corners closer than
twice ``radius`` form one cluster; its curve goes from ``p(s_first - r)`` to
``p(s_last + r)``: the Bezier curve whose control points are the cluster's corners
(inside the corners, shorter), else, if that one is not valid, the Catmull-Rom spline
through them (outside the corners, clear of an obstacle a corner wraps around); each at
``r = radius``, then its half and its quarter. The curve is drawn in the tangent space
at its middle control point, with enough points that its direction turns by less than
``tolerance`` between them; each point is projected onto the path's leaf, consecutive
points are joined by the motion's valid paths (:meth:`Motion.path_between
<foliation.planners.motion.Motion.path_between>`: projected, collision free with its
collision semantics), and those are re-cut into certified straight pieces
(:func:`~foliation.planners.motion.straight_pieces`). A curve is kept only if the path
through it has no sharp knot, its two ends included; a cluster
whose curves are all refused is tried corner by corner, then kept. The result is a path
of straight pieces like its input, certified in the same way and checked by ``foliation
check``; the retimed trajectory runs through its curves
(:func:`~foliation.optimization.trajectory.retime`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from itertools import pairwise

import numpy as np

from foliation.paths.path import Path, PathVector, StraightPath
from foliation.planners.motion import Motion, straight_pieces

__all__ = ["corner_directions", "round_corners", "rounding_deadline"]


def _flat(path: Path) -> list[StraightPath]:
    out: list[StraightPath] = []
    stack = [path]
    while stack:
        p = stack.pop()
        if isinstance(p, PathVector):
            stack.extend(reversed(p.paths))
        else:
            assert isinstance(p, StraightPath)  # paths of straight pieces only
            out.append(p)
    return out


def corner_directions(space, pieces: list[StraightPath]) -> list[tuple[int, float]]:
    """``(k, turn)`` per knot between pieces ``k - 1`` and ``k`` (pieces of length zero
    skipped): the turn of :func:`~foliation.optimization.trajectory.knot_turns`, the
    measure of :class:`~foliation.optimization.trajectory.RetimingOptions`'
    ``corner_tolerance``."""
    idx = [k for k, p in enumerate(pieces) if p.length > 0]
    from foliation.optimization.trajectory import knot_turns

    turns = knot_turns(space, [pieces[k] for k in idx])
    return list(zip(idx[1:], turns, strict=True))


def round_corners(motion: Motion, path: Path, tolerance: float = 0.1, radius: float = 0.2,
                  knot_step: float = 0.01, max_points: int = 200,
                  deadline: Callable[[], bool] | None = None) -> tuple[PathVector, int]:
    """``path`` (straight pieces of one motion, on one leaf) with its corners sharper
    than ``tolerance`` rounded (module docstring).

    Corners closer than ``2 radius`` to each other are one cluster, rounded by one
    curve whose control points are the cluster's corners.

    Args:
        motion: the motion the path follows (a transition's; its solver, validator).
        path: straight pieces (a :class:`PathVector`, possibly nested).
        tolerance: the direction change above which a corner is rounded.
        radius: the largest distance (path parameter) before the first corner of a
            cluster and after its last at which its curve starts and ends (at most half
            of the way to the neighbouring clusters), halved twice if the curve is not
            valid.
        knot_step: step of the re-projection into straight pieces.
        max_points: most points of one curve.
        deadline: called between clusters; ``True`` stops the rounding.

    Returns:
        the path, and the number of corners rounded.
    """
    space = motion.space
    pieces = _flat(path)
    idx = [k for k, p in enumerate(pieces) if p.length > 0]
    from foliation.optimization.trajectory import sharp_knots

    corners = [idx[k] for k in sharp_knots(space, [pieces[k] for k in idx], tolerance)]
    if not corners:
        return PathVector(space, list(pieces)), 0
    ends = np.cumsum([p.length for p in pieces])
    L = float(ends[-1])
    clusters: list[list[float]] = []
    for k in corners:
        s = float(ends[k - 1])
        if clusters and s - clusters[-1][-1] < 2 * radius:
            clusters[-1].append(s)
        else:
            clusters.append([s])
    project = _projector(motion, pieces[0].q0)
    pv = PathVector(space, list(pieces))
    out: list[Path] = []
    done, s_prev = 0, 0.0
    i = 0
    while i < len(clusters):
        if deadline is not None and deadline():
            break
        cl = clusters[i]
        right = clusters[i + 1][0] if i + 1 < len(clusters) else L
        lo = max(s_prev, 0.5 * (s_prev + cl[0]) if i > 0 else 0.0)
        hi = 0.5 * (cl[-1] + right) if i + 1 < len(clusters) else L
        found = _round_cluster(motion, pv, cl, lo, hi, radius, tolerance, knot_step, max_points, project)
        if found is None:
            if len(cl) > 1:  # each of its corners on its own
                clusters[i:i + 1] = [[x] for x in cl]
                continue
            i += 1
            continue
        a, b, curve = found
        out.extend(pv.extract(s_prev, a).paths if a > s_prev else [])
        out.extend(curve.paths)
        s_prev = b
        done += len(cl)
        i += 1
    out.extend(pv.extract(s_prev, L).paths if s_prev < L else [])
    flat = [p for p in _flat(PathVector(space, out)) if p.length > 0] or list(pieces[:1])
    return PathVector(space, _absorb_slivers(motion, flat)), done


def _round_cluster(motion: Motion, pv: PathVector, cl: list[float], lo: float, hi: float,
                   radius: float, tolerance: float, knot_step: float, max_points: int, project
                   ) -> tuple[float, float, PathVector] | None:
    """``(a, b, curve)``: the curve from ``p(a)`` to ``p(b)`` (within ``[lo, hi]``) that
    rounds the corners at ``cl``, or None: inside the corners, else outside them, each at
    ``radius`` then at its half and its quarter."""
    space = motion.space
    for through in (False, True):
        r = radius
        for _ in range(3):
            # the curve starts and ends on the path's straight pieces (where the path
            # projector closes a gap of the solver's tolerance, the sliver is absorbed)
            a, b = max(cl[0] - r, lo), min(cl[-1] + r, hi)
            if a < cl[0] and b > cl[-1]:
                curve = _curve(motion, [pv(x) for x in (a, *cl, b)], tolerance, knot_step, max_points,
                               project, through)
                if curve is not None and _smooth(space, pv, a, b, curve, tolerance):
                    return a, b, curve
            r *= 0.5
    return None


def _smooth(space, pv: PathVector, a: float, b: float, curve: PathVector, tolerance: float) -> bool:
    """Whether the path through ``curve`` from ``p(a)`` to ``p(b)`` has no sharp knot
    (:func:`~foliation.optimization.trajectory.sharp_knots`), its joins included
    (projection can bend a curve drawn smooth: an object's pose recomputed from the
    robot's)."""
    from foliation.optimization.trajectory import CORNER_WINDOW, sharp_knots

    w = 2 * CORNER_WINDOW
    before = pv.extract(max(a - w, 0.0), a).paths if a > 0 else []
    after = pv.extract(b, min(b + w, pv.length)).paths if b < pv.length else []
    pieces = [p for p in _flat(PathVector(space, [*before, *curve.paths, *after])) if p.length > 0]
    return not sharp_knots(space, pieces, tolerance)


SLIVER = 1e-3
"""Pieces shorter than this (path parameter) are slivers: the gap that
:meth:`Motion.path_between <foliation.planners.motion.Motion.path_between>` closes where a
projection recomputed an object's pose (at most its ``max_gap``, 1e-3); their direction is
noise."""


def _absorb_slivers(motion: Motion, pieces: list[StraightPath]) -> list[StraightPath]:
    """``pieces`` with each sliver merged into the next piece (the straight piece from the
    sliver's start to the next piece's end, validated with the motion's validator; the
    two kept where it is not valid)."""
    out: list[StraightPath] = []
    k = 0
    while k < len(pieces):
        p = pieces[k]
        if p.length < SLIVER and k + 1 < len(pieces):
            merged = StraightPath(motion.space, p.q0, pieces[k + 1].q1)
            if motion.validator.validate(merged).valid:
                out.append(merged)
                k += 2
                continue
        out.append(p)
        k += 1
    return out


def _projector(motion: Motion, q_leaf: np.ndarray) -> Callable[[np.ndarray], np.ndarray | None]:
    """Projection onto the leaf of the motion through ``q_leaf`` (identity without
    constraints)."""
    solver = motion.solver
    if solver is None:
        return lambda q: q
    rhs = solver.rhs_from_configuration(q_leaf)

    def project(q):
        res = solver.solve(q, rhs)
        return res.q if res.success else None
    return project


def _curve(motion: Motion, control: list[np.ndarray], tolerance: float, knot_step: float,
           max_points: int, project, through: bool = False) -> PathVector | None:
    """Valid straight pieces of the curve of ``control`` (its first and last points are
    its ends), drawn in the tangent space at the middle one, its points projected onto
    the leaf: the Bezier curve of those control points (inside the corners), or with
    ``through`` the Catmull-Rom spline through them (outside the corners, where an
    obstacle the corner wraps around is not); None if a point does not project, a leg is
    not valid, or the curve turns too sharply (:func:`_turn_spread`)."""
    space = motion.space
    mid = control[len(control) // 2]
    C = np.array([space.difference(mid, q) for q in control])
    point, tangent = (_catmull_rom(C) if through else _bezier(C))
    us = _turn_spread(space, tangent, tolerance, max_points)
    if us is None:
        return None
    pts = [control[0]]
    for x in point(us[1:-1]):
        q = project(space.integrate(mid, x))
        if q is None:
            return None
        pts.append(q)
    pts.append(control[-1])
    legs: list[Path] = []
    for a, b in pairwise(pts):
        leg = motion.path_between(a, b)
        if leg is None:
            return None
        legs.extend(leg.paths if isinstance(leg, PathVector) else [leg])
    return straight_pieces(space, motion.validator, legs, knot_step)


def _bernstein(C: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points of the Bezier curve of control points ``C`` (n + 1, nv) at ``u`` (m,)."""
    n = len(C) - 1
    k = np.arange(n + 1)
    coeff = np.array([math.comb(n, i) for i in range(n + 1)], dtype=float)
    basis = coeff[None, :] * u[:, None] ** k[None, :] * (1 - u[:, None]) ** (n - k)[None, :]
    return basis @ C


def _bezier(C: np.ndarray):
    """The Bezier curve of control points ``C`` and its derivative, functions of ``u``."""
    D = (len(C) - 1) * np.diff(C, axis=0)
    return (lambda u: _bernstein(C, u)), (lambda u: _bernstein(D, u))


def _catmull_rom(X: np.ndarray):
    """The Catmull-Rom spline through the points ``X`` (n + 1, nv), one cubic Hermite
    piece per interval on equal shares of ``u``, and its derivative."""
    n = len(X) - 1
    T = np.empty_like(X)
    T[1:-1] = 0.5 * (X[2:] - X[:-2])
    T[0], T[-1] = X[1] - X[0], X[-1] - X[-2]

    def split(u):
        x = np.clip(np.asarray(u, dtype=float) * n, 0.0, n)
        i = np.minimum(x.astype(int), n - 1)
        return i, (x - i)[:, None]

    def point(u):
        i, t = split(u)
        h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
        return h00 * X[i] + h10 * T[i] + h01 * X[i + 1] + h11 * T[i + 1]

    def tangent(u):
        i, t = split(u)
        d00, d10, d01, d11 = 6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1, -6 * t**2 + 6 * t, 3 * t**2 - 2 * t
        return n * (d00 * X[i] + d10 * T[i] + d01 * X[i + 1] + d11 * T[i + 1])
    return point, tangent


def _turn_spread(space, tangent, tolerance: float, max_points: int) -> np.ndarray | None:
    """Parameters ``0 = u_0 < ... < u_m = 1`` of a curve of derivative ``tangent(u)``
    between which its unit direction turns by equal amounts, each below ``0.8
    tolerance``; None when that needs more than ``max_points`` points, or where the curve
    stops (a cusp, as where a path goes back the way it came)."""
    w = space.weights
    u = np.linspace(0.0, 1.0, 2001)
    t = tangent(u)
    n = np.linalg.norm(t * w[None, :], axis=1)
    if np.min(n) <= 1e-9 * max(float(np.max(n)), 1e-12):
        return None
    t /= n[:, None]
    turn = np.concatenate([[0.0], np.cumsum(np.max(np.abs(np.diff(t, axis=0)), axis=1))])
    m = max(math.ceil(turn[-1] / (0.8 * tolerance)), 2)
    if m > max_points:
        return None
    return np.interp(np.linspace(0.0, turn[-1], m + 1), turn, u) if turn[-1] > 0 else np.linspace(0, 1, m + 1)


def rounding_deadline(limit: float, t0: float | None = None) -> Callable[[], bool]:
    """A ``deadline`` for :func:`round_corners`: true once ``limit`` CPU seconds have
    passed since ``t0`` (default now)."""
    start = time.process_time() if t0 is None else t0
    return lambda: time.process_time() - start >= limit
