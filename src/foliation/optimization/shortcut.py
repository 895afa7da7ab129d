"""Random shortcut: replace pieces of a path by direct paths when they are valid and
shorter.

Each iteration draws two parameters ``t0 < t1`` on the current path, steers directly from
``path(t0)`` to ``path(t1)`` and, if that path is valid and shorter than the piece it
replaces, splices it in. The result is never longer than the input and every piece of it
has passed the problem's validator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from foliation.paths.path import Path, PathVector
from foliation.planners.problem import PlanningProblem

__all__ = ["ShortcutOptions", "random_shortcut", "shortcut_path"]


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
        if piece is None:
            continue
        new = PathVector(space)
        if t0 > 0:
            new.append(current.extract(0.0, t0))
        new.append(piece)
        if t1 < L:
            new.append(current.extract(t1, L))
        if new.length < L:
            current = new
    return current


def random_shortcut(problem: PlanningProblem, path: Path, rng: np.random.Generator,
                    options: ShortcutOptions | None = None) -> PathVector:
    """Shorten ``path`` by random shortcuts; return a path never longer than ``path``."""

    def direct(q0, q1):
        res = problem.direct_path(q0, q1)
        return res.path if res.valid else None

    return shortcut_path(problem.space, path, direct, rng, options)
