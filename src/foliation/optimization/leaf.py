"""Continuous shortening on a leaf: an elastic band that keeps the constraints.

Random shortcuts (:mod:`foliation.optimization.shortcut`) replace pieces of a path by the
motion's direct path between two of its points, and stop improving once no two points
see each other. :func:`straighten_on_leaf` goes on from there: it places knots along the
path and moves each interior knot, in turn, to the projection onto the leaf of the
midpoint of its neighbours (an elastic band pulled taut on the constraint manifold),
keeping a move only when the motion's valid paths to both neighbours are shorter than the
two pieces they replace. Every piece of the result is a valid path of the motion on the
leaf of the path's start (projected, collision free with the motion's collision
semantics), like every other path the planners make: straightened into certified
straight pieces, it is what path files store and ``foliation check`` certifies.

It needs a motion with path constraints (a constrained problem's, a transition's); the
result is never longer than the input.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

from foliation.paths.path import Path, PathVector
from foliation.planners.motion import Motion

__all__ = ["LEAF_KNOT_STEP", "straighten_on_leaf"]

LEAF_KNOT_STEP = 0.1
"""Default spacing (path parameter) of the knots the band moves."""

MAX_KNOTS = 64
"""Most knots of one band (a longer path gets a coarser spacing)."""


def straighten_on_leaf(motion: Motion, path: Path, iterations: int = 3, knot_step: float = LEAF_KNOT_STEP,
                       deadline: Callable[[], bool] | None = None) -> Path:
    """Shorten ``path`` on its leaf of ``motion`` (see the module docstring).

    Args:
        motion: a motion with path constraints; ``path`` lies on one of its leaves.
        path: the path to shorten (its ends are kept exactly).
        iterations: sweeps over the knots (each stops the band early when none moved).
        knot_step: knot spacing in path parameter (at most :data:`MAX_KNOTS` knots).
        deadline: called between knot moves; ``True`` stops with what was reached.

    Returns:
        ``path`` itself when nothing was shortened, else a :class:`PathVector` of the
        motion's valid paths between consecutive knots.
    """
    solver = motion.solver
    if solver is None:
        raise ValueError("straighten_on_leaf needs a motion with path constraints")
    space = motion.space
    length = path.length
    n = min(MAX_KNOTS, max(2, math.ceil(length / knot_step)))
    if length <= 0 or n < 3:
        return path
    ts = [length * k / n for k in range(n + 1)]
    knots = [path.initial] + [path(t) for t in ts[1:-1]] + [path.end]
    pieces: list[Path] = [path.extract(a, b) for a, b in itertools.pairwise(ts)]
    rhs = solver.rhs_from_configuration(path.initial)
    moved = False
    for _ in range(iterations):
        any_move = False
        for i in range(1, n):
            if deadline is not None and deadline():
                return PathVector(space, pieces) if moved else path
            old = pieces[i - 1].length + pieces[i].length
            mid = space.interpolate(knots[i - 1], knots[i + 1], 0.5)
            res = solver.solve(mid, rhs)
            if not res.success:
                continue
            q = res.q
            if space.distance(knots[i - 1], q) + space.distance(q, knots[i + 1]) >= old - 1e-9:
                continue
            a = motion.path_between(knots[i - 1], q)
            if a is None:
                continue
            b = motion.path_between(q, knots[i + 1])
            if b is None or a.length + b.length >= old - 1e-9:
                continue
            knots[i], pieces[i - 1], pieces[i] = q, a, b
            any_move = moved = True
        if not any_move:
            break
    return PathVector(space, pieces) if moved else path

