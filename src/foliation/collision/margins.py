"""Security margins between the bodies of pairs of models (HPP's ``SecurityMargins``).

A margin keeps the bodies of two models that many metres apart: a configuration or a path
on which two such bodies come closer is refused, as if they collided. Margins are per
pair of model names; ``default`` applies to every pair of *different* models, a pair
named twice (``(r0, r0)``) sets a margin between the bodies of one model.

Where bodies are meant to touch, the margin is dropped (the constraint graph factory
does it, per state and per transition): between a gripper and the object it grasps (the
bodies of the gripper's link and of the links below it, against the object's), and
between a resting object and its support. That is the rule of resting contact (the
factory's contact gap): an object rests ``contact_gap`` above its support, which is the
least distance then kept between them.

Example:
    >>> m = SecurityMargins(default=0.02, between=(("r0", "r0", 0.01),))
    >>> m.margin("r0", "sphere0"), m.margin("r0", "r0"), m.margin("sphere0", "sphere0")
    (0.02, 0.01, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["SecurityMargins"]


@dataclass(frozen=True)
class SecurityMargins:
    """Minimum distances (m) kept between the bodies of pairs of models."""

    default: float = 0.0
    """Margin between the bodies of any two different models (m, >= 0)."""
    between: tuple[tuple[str, str, float], ...] = ()
    """``(model_a, model_b, margin)`` entries overriding ``default`` for that pair (in
    either order); ``model_a == model_b`` sets a margin inside one model."""

    def __post_init__(self):
        entries = tuple((str(a), str(b), float(m)) for a, b, m in self.between)
        object.__setattr__(self, "between", entries)
        for m in [self.default] + [m for _, _, m in entries]:
            if not (isinstance(m, (int, float)) and math.isfinite(m) and m >= 0):
                raise ValueError(f"a security margin is a finite number >= 0 (m), got {m!r}")
        object.__setattr__(self, "default", float(self.default))
        object.__setattr__(self, "_table", {frozenset((a, b)): m for a, b, m in entries})

    @property
    def models(self) -> set[str]:
        """The model names ``between`` mentions."""
        return {n for a, b, _ in self.between for n in (a, b)}

    def margin(self, a: str, b: str) -> float:
        """The margin (m) between the bodies of models ``a`` and ``b``."""
        m = self._table.get(frozenset((a, b)))  # type: ignore[attr-defined]
        if m is not None:
            return m
        return self.default if a != b else 0.0

    def pair_margins(self, robot, exempt: Iterable[tuple[Collection[int], Collection[int]]] = ()
                     ) -> np.ndarray:
        """The margin of each collision pair of ``robot`` (shape ``(n_pairs,)``, m).

        Args:
            robot: a :class:`~foliation.model.composite.CompositeRobot`.
            exempt: ``(geometries_a, geometries_b)`` index sets: a pair with one geometry
                in each (either way round) has no margin (a gripper and the object it
                grasps, a resting object and its support).
        """
        gm = robot.collision_model
        owner = robot.model_of_geometry
        out = np.empty(len(robot.collision_pairs))
        firsts = np.empty(len(out), dtype=int)
        seconds = np.empty(len(out), dtype=int)
        for k, cp in enumerate(gm.collisionPairs):
            firsts[k], seconds[k] = cp.first, cp.second
            out[k] = self.margin(owner(cp.first), owner(cp.second))
        for a, b in exempt:
            a_ = np.fromiter(a, dtype=int)
            b_ = np.fromiter(b, dtype=int)
            hit = (np.isin(firsts, a_) & np.isin(seconds, b_)) | (np.isin(firsts, b_) & np.isin(seconds, a_))
            out[hit] = 0.0
        return out
