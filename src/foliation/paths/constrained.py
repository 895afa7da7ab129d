"""Constrained paths: an inner path projected point by point onto numerical constraints.

``q(t) = project(inner(t))`` with the right-hand side of the leaf of the path's start
(lecture, *Projecting path on constraint*). Such a map may be discontinuous: path
projectors (:mod:`foliation.paths.projectors`) decide continuity and build constrained
paths only over the part they have checked, recording the projected *interpolation
points* (knots) they checked. :meth:`ConstrainedPath.knots` returns them; the certified
validator certifies the piecewise-straight path through them.
"""

from __future__ import annotations

import logging

import numpy as np

from foliation.paths.path import Path
from foliation.solver.newton import RightHandSide, Solver

__all__ = ["ConstrainedPath"]

log = logging.getLogger(__name__)


class ConstrainedPath(Path):
    """An inner path projected onto the constraints of a solver.

    Args:
        inner: the path to project (straight path, path vector, ...).
        solver: the Newton solver holding the constraints (shared, not copied; the path
            keeps its own right-hand side).
        rhs: right-hand side, flat or a :class:`~foliation.solver.RightHandSide` (see
            :class:`~foliation.solver.Solver`); default: the leaf through
            ``inner.initial`` (``solver.rhs_from_configuration``).
        knots: ``(t, q)`` checked interpolation points, shapes ``(n,)`` and ``(n, nq)``,
            ``t`` increasing from 0 to ``inner.length``; default: computed on demand every
            ``knot_step`` (projected, not checked for continuity).
        knot_step: parameter step of knots computed on demand.
        exact: the inner path satisfies the constraints everywhere (it leaves the
            coordinates they depend on unchanged): evaluating returns ``inner(t)``.

    Evaluating projects ``inner(t)``; if that projection fails (it should not on a path
    built by a projector), the configuration is interpolated between knots and a debug
    message is logged. Not thread-safe (the solver is shared).
    """

    def __init__(self, inner: Path, solver: Solver, rhs=None,
                 knots: tuple[np.ndarray, np.ndarray] | None = None, knot_step: float = 0.05,
                 exact: bool = False):
        self.space = inner.space
        self.exact = bool(exact)
        self.inner = inner
        self.solver = solver
        if rhs is None:
            rhs = solver.rhs_from_configuration(inner.initial)
        self._rhs: RightHandSide = solver.parse_rhs(rhs)
        if not knot_step > 0:
            raise ValueError(f"knot_step must be positive, got {knot_step}")
        self.knot_step = float(knot_step)
        self._knots = None
        if knots is not None:
            t = np.asarray(knots[0], dtype=float).reshape(-1)
            q = np.asarray(knots[1], dtype=float)
            if q.shape != (t.size, self.space.nq) or t.size < 1:
                raise ValueError(f"knots must be (t (n,), q (n, {self.space.nq})), got {t.shape}, {q.shape}")
            if np.any(np.diff(t) < 0):
                raise ValueError("knot parameters must be non-decreasing")
            self._knots = (t, q)

    @property
    def length(self) -> float:
        return self.inner.length

    @property
    def rhs(self) -> np.ndarray:
        """Flat right-hand side of the leaf the path lies in (a copy)."""
        return self.solver.flatten_rhs(self._rhs)

    @property
    def right_hand_side(self) -> RightHandSide:
        """The right-hand side of the leaf the path lies in."""
        return self._rhs

    def _project(self, q: np.ndarray):
        return self.solver.solve(q, self._rhs, checked=False)

    def _eval(self, t: float) -> np.ndarray:
        if self.exact:
            return self.inner(t)
        if self._knots is not None:
            # the ends are the checked knots, also for parameters within rounding of them
            # (a path vector's local parameters are differences of sums): projecting there
            # could land up to the solver's tolerance away
            tk, qk = self._knots
            eps = 1e-12 * max(1.0, float(tk[-1]))
            if t <= tk[0] + eps:
                return qk[0].copy()
            if t >= tk[-1] - eps:
                return qk[-1].copy()
        res = self._project(self.inner(t))
        if res.success:
            return res.q
        log.debug("constrained path: projection failed at t=%.6g (%s); interpolating knots",
                  t, res.status.name)
        tk, qk = self.knots()
        i = int(np.clip(np.searchsorted(tk, t) - 1, 0, max(len(tk) - 2, 0)))
        if len(tk) == 1 or tk[i + 1] == tk[i]:
            return qk[i].copy()
        return self.space.interpolate(qk[i], qk[i + 1], (t - tk[i]) / (tk[i + 1] - tk[i]))

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t, q)``: interpolation points, first and last included (copies)."""
        if self._knots is None:
            L = self.length
            n = max(int(np.ceil(L / self.knot_step - 1e-9)), 1)
            t = np.linspace(0.0, L, n + 1) if L > 0 else np.zeros(1)
            q = np.array([self._eval(x) for x in t])
            self._knots = (t, q)
        return self._knots[0].copy(), self._knots[1].copy()

    def extract(self, t0: float, t1: float) -> ConstrainedPath:
        L = self.length
        t0 = min(max(float(t0), 0.0), L)
        t1 = min(max(float(t1), 0.0), L)
        inner = self.inner.extract(t0, t1)
        knots = None
        if self._knots is not None:
            tk, qk = self._knots
            lo, hi = min(t0, t1), max(t0, t1)
            inside = (tk > lo) & (tk < hi)
            ts = np.concatenate([[lo], tk[inside], [hi]])
            qs = np.concatenate([[self._eval(lo)], qk[inside], [self._eval(hi)]])
            if hi == lo:
                ts, qs = ts[:1], qs[:1]
            if t1 < t0:
                ts, qs = (hi - ts)[::-1], qs[::-1]
            else:
                ts = ts - lo
            knots = (ts, qs)
        return ConstrainedPath(inner, self.solver, self._rhs, knots, self.knot_step, self.exact)

    def __repr__(self) -> str:
        n = "lazy" if self._knots is None else len(self._knots[0])
        exact = ", exact" if self.exact else ""
        return f"ConstrainedPath(length={self.length:.4g}, knots={n}{exact}, inner={self.inner!r})"
