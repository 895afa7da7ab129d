"""Batched weighted distances for nearest-neighbour queries.

A roadmap with thousands of nodes asks "which node is nearest to q" at every iteration.
Calling the Lie group's ``difference`` once per node costs a Python call each; instead
the weighted distance is evaluated on all rows at once with numpy, group by group:

- vector coordinates: ``w * (x1 - x0)``;
- SO(2) pairs (cos, sin): ``w * atan2(sin(a1 - a0), cos(a1 - a0))``;
- SO(3) quaternions: ``w * angle``, with ``angle = 4 asin(min(|p - q|, |p + q|) / 2)``
  (q and -q are the same rotation).

These are exactly ``|| w * difference(q0, q1) ||`` of
:class:`foliation.configuration.ConfigurationSpace`.
"""

from __future__ import annotations

import numpy as np

from foliation.configuration.space import ConfigurationSpace

__all__ = ["BatchDistance"]


class BatchDistance:
    """Weighted distances from one configuration to many, vectorized.

    Args:
        space: the configuration space (weights are read at construction).
    """

    def __init__(self, space: ConfigurationSpace):
        w = space.weights
        vec_q: list[int] = []
        vec_w: list[float] = []
        so2: list[tuple[int, float]] = []
        so3: list[tuple[int, float]] = []
        for ji in space.joints:
            vec_q += range(ji.q_vector.start, ji.q_vector.stop)
            vec_w += list(w[ji.v_vector])
            if ji.has_quaternion:
                so3.append((ji.q_unit.start, float(np.linalg.norm(w[ji.v_rotation]) / np.sqrt(3))))
            elif ji.has_unit_coordinates:  # (cos, sin): one rotation
                so2.append((ji.q_unit.start, w[ji.v_rotation.start]))
        self._vec_q = np.array(vec_q, dtype=int)
        self._vec_w = np.array(vec_w, dtype=float)
        self._so2 = so2
        self._so3 = so3
        self._equal_rot_weights = all(
            np.allclose(w[ji.v_rotation], w[ji.v_rotation.start]) for ji in space.joints if ji.has_quaternion)
        if not self._equal_rot_weights:
            raise ValueError("batched distances need equal weights on the 3 rotation axes of "
                             "a free-flyer or spherical joint")

    def squared(self, q: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """Squared weighted distances from ``q`` (nq,) to each row of ``Q`` (n, nq)."""
        d = (Q[:, self._vec_q] - q[self._vec_q]) * self._vec_w
        out = np.einsum("ij,ij->i", d, d)
        for o, w in self._so2:
            c0, s0 = q[o], q[o + 1]
            c1, s1 = Q[:, o], Q[:, o + 1]
            a = np.arctan2(c0 * s1 - s0 * c1, c0 * c1 + s0 * s1) * w
            out += a * a
        for o, w in self._so3:
            p = q[o:o + 4]
            X = Q[:, o:o + 4]
            chord = np.minimum(np.linalg.norm(X - p, axis=1), np.linalg.norm(X + p, axis=1))
            a = 4.0 * np.arcsin(np.minimum(chord / 2.0, 1.0)) * w
            out += a * a
        return out

    def __call__(self, q: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """Weighted distances from ``q`` to each row of ``Q``."""
        return np.sqrt(self.squared(q, Q))
