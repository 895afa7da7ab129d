"""Random shortcut and partial shortcut: replace pieces of a path by shorter valid ones.

*Random shortcut*: each iteration draws two parameters ``t0 < t1`` on the current path,
steers directly from ``path(t0)`` to ``path(t1)`` and, if that path is valid and shorter
than the piece it replaces, splices it in.

*Partial shortcut*: each iteration draws ``t0 < t1`` and a group of joints (by default one
joint), and moves only that group straight from its value at ``t0`` to its value at
``t1`` while every other joint keeps its motion: at each knot ``t_k`` of the piece (the
ends of its straight pieces), the group's coordinates are replaced by the interpolation of
``path(t0)`` and ``path(t1)`` at ``(t_k - t0) / (t1 - t0)``, and the new knots are joined by
valid direct paths. This removes the detours of one joint that a random shortcut cannot
remove without also changing the others (where the others' motion is what avoids an
obstacle). On a constraint manifold the new knots are projected first.

Both return paths that are never longer than their input, and every piece of which has
passed the validator.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from foliation.paths.path import Path, PathVector
from foliation.planners.problem import PlanningProblem

__all__ = ["ShortcutOptions", "PartialShortcutOptions", "random_shortcut", "shortcut_path",
           "partial_shortcut", "partial_shortcut_path", "joint_groups"]


@dataclass(frozen=True)
class ShortcutOptions:
    """Options of :func:`random_shortcut`.

    Attributes:
        iterations: shortcut attempts.
        min_gain: relative length gain (0..1) below which a shortcut is not taken.
    """

    iterations: int = 50
    min_gain: float = 1e-3

    def __post_init__(self):
        if self.iterations < 0:
            raise ValueError(f"iterations must be >= 0, got {self.iterations}")
        if not 0 <= self.min_gain < 1:
            raise ValueError(f"min_gain must be in [0, 1), got {self.min_gain}")


def shortcut_path(space, path: Path, direct: Callable[[np.ndarray, np.ndarray], Path | None],
                  rng: np.random.Generator, options: ShortcutOptions | None = None) -> PathVector:
    """The random shortcut loop: ``direct(q0, q1)`` returns a valid path from ``q0`` to
    exactly ``q1``, or ``None``; a shortcut replaces the piece between two random
    parameters when it is shorter. Never returns a longer path."""
    opts = options or ShortcutOptions()
    current = path if isinstance(path, PathVector) else PathVector(space, [path])
    for _ in range(opts.iterations):
        L = current.length
        if L <= 0:
            break
        t0, t1 = np.sort(rng.uniform(0.0, L, 2))
        if t1 - t0 < 1e-9 * max(L, 1.0):
            continue
        q0, q1 = current(t0), current(t1)
        if space.distance(q0, q1) >= (t1 - t0) * (1.0 - opts.min_gain):
            continue
        piece = direct(q0, q1)
        if piece is not None:
            current = _splice(space, current, t0, t1, [piece])
    return current


def _splice(space, current: PathVector, t0: float, t1: float, pieces: list[Path]) -> PathVector:
    """``current`` with its part between ``t0`` and ``t1`` replaced by ``pieces``, if
    that is shorter; else ``current``."""
    L = current.length
    new = PathVector(space)
    if t0 > 0:
        new.append(current.extract(0.0, t0))
    for piece in pieces:
        new.append(piece)
    if t1 < L:
        new.append(current.extract(t1, L))
    return new if new.length < L else current


def random_shortcut(problem: PlanningProblem, path: Path, rng: np.random.Generator,
                    options: ShortcutOptions | None = None) -> PathVector:
    """Shorten ``path`` by random shortcuts; return a path never longer than ``path``."""

    def direct(q0, q1):
        res = problem.direct_path(q0, q1)
        return res.path if res.valid else None

    return shortcut_path(problem.space, path, direct, rng, options)


@dataclass(frozen=True)
class PartialShortcutOptions:
    """Options of :func:`partial_shortcut`.

    Attributes:
        iterations: partial shortcut attempts.
        min_gain: relative length gain (0..1) below which a shortcut is not taken.
        groups: the joint groups to move alone, by joint name (``(("ur5/elbow_joint",),
            ("ur5/wrist_1_joint", "ur5/wrist_2_joint"))``); ``None``: each joint of
            non-zero dimension alone.
    """

    iterations: int = 50
    min_gain: float = 1e-3
    groups: tuple[tuple[str, ...], ...] | None = None

    def __post_init__(self):
        if self.iterations < 0:
            raise ValueError(f"iterations must be >= 0, got {self.iterations}")
        if not 0 <= self.min_gain < 1:
            raise ValueError(f"min_gain must be in [0, 1), got {self.min_gain}")
        if self.groups is not None:
            groups = tuple(tuple(str(n) for n in g) for g in self.groups)
            if not groups or any(not g for g in groups):
                raise ValueError("groups must be non-empty lists of joint names")
            object.__setattr__(self, "groups", groups)


def joint_groups(space, groups: Sequence[Sequence[str]] | None = None) -> list[np.ndarray]:
    """Configuration indices of each joint group (default: each joint alone).

    Raises:
        UnknownNameError: a joint name that is not in the space (with close matches).
    """
    if groups is None:
        return [np.arange(j.q_offset, j.q_offset + j.nq) for j in space.joints if j.nq > 0]
    out = []
    for g in groups:
        idx = [np.arange(j.q_offset, j.q_offset + j.nq) for j in (space.joint(n) for n in g)]
        out.append(np.unique(np.concatenate(idx)))
    return out


def _knots(current: PathVector, t0: float, t1: float) -> np.ndarray:
    ends = np.array([b for _, b in current.segment_bounds()])
    inner = ends[(ends > t0 + 1e-12) & (ends < t1 - 1e-12)]
    return np.concatenate([[t0], inner, [t1]])


def partial_shortcut_path(space, path: Path, direct: Callable[[np.ndarray, np.ndarray], Path | None],
                          rng: np.random.Generator, groups: Sequence[np.ndarray],
                          options: PartialShortcutOptions | None = None,
                          project: Callable[[np.ndarray], np.ndarray | None] | None = None) -> PathVector:
    """The partial shortcut loop (see the module documentation).

    Args:
        direct: ``direct(q0, q1)``, a valid path from ``q0`` to exactly ``q1``, or ``None``.
        groups: configuration indices of each joint group (:func:`joint_groups`).
        project: maps a modified knot onto the constraints (``None``: unconstrained), or
            returns ``None`` when it cannot.

    Returns:
        a path never longer than ``path``.
    """
    opts = options or PartialShortcutOptions()
    current = path if isinstance(path, PathVector) else PathVector(space, [path])
    if not groups:
        return current
    for _ in range(opts.iterations):
        L = current.length
        if L <= 0:
            break
        idx = groups[int(rng.integers(len(groups)))]
        t0, t1 = np.sort(rng.uniform(0.0, L, 2))
        if t1 - t0 < 1e-9 * max(L, 1.0):
            continue
        ts = _knots(current, t0, t1)
        qa, qb = current(t0), current(t1)
        knots: list[np.ndarray] = []
        for t in ts:
            q = current(t)
            q[idx] = space.interpolate(qa, qb, (t - t0) / (t1 - t0))[idx]
            if project is not None and 0 < len(knots) < len(ts) - 1:
                projected = project(q)
                if projected is None:
                    break
                q = projected
            knots.append(q)
        if len(knots) < len(ts):
            continue
        knots[0], knots[-1] = qa, qb  # the ends stay exactly on the path
        if sum(space.distance(a, b) for a, b in pairwise(knots)) >= (t1 - t0) * (1 - opts.min_gain):
            continue
        pieces = []
        for a, b in pairwise(knots):
            piece = direct(a, b) if space.distance(a, b) > 0 else None
            if piece is None and space.distance(a, b) > 0:
                break
            if piece is not None:
                pieces.append(piece)
        else:
            current = _splice(space, current, t0, t1, pieces)
    return current


def partial_shortcut(problem: PlanningProblem, path: Path, rng: np.random.Generator,
                     options: PartialShortcutOptions | None = None) -> PathVector:
    """Shorten ``path`` by moving one joint group at a time straight (see the module
    documentation); return a path never longer than ``path``.

    On a constrained problem (one with a ``solver``), the new knots are projected onto
    its constraints.
    """
    opts = options or PartialShortcutOptions()
    groups = joint_groups(problem.space, opts.groups)

    def direct(q0, q1):
        res = problem.direct_path(q0, q1)
        if not res.valid:
            return None
        if problem.space.distance(res.path.end, q1) > 1e-9:  # projected end: not exactly q1
            return None
        return res.path

    solver = getattr(problem, "solver", None)

    def project(q):
        assert solver is not None  # only passed on when there is a solver
        res = solver.solve(q)
        return res.q if res.success else None

    return partial_shortcut_path(problem.space, path, direct, rng, groups, opts,
                                 project if solver is not None else None)
