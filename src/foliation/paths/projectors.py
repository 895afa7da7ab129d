"""Path projectors: project a path onto constraints and keep its continuous prefix.

Projecting every point of a path with Newton's method may give a discontinuous map
(lecture, *Discontinuous Projection*: on ``C = R^2`` with ``f(x, y) = y^2 - 1``, points with
``y < 0`` go to ``y = -1`` and points with ``y > 0`` to ``y = 1``). A path projector
decides where the projection stays continuous and returns that prefix as a
:class:`~foliation.paths.constrained.ConstrainedPath` with its checked interpolation
points.

* :class:`ProgressiveProjector` marches from the start: from each projected point ``q_i``
  it steers a straight line towards the end of the path, projects the point at ``step``
  along it, and stops when the projected step jumps (longer than ``max_ratio * step``) or
  collapses (progress towards the end below ``collapse_ratio * step``).
* :class:`DichotomyProjector` projects the ends, then midpoints recursively, until
  consecutive projected points are closer than ``step``; an interval shorter than
  ``min_length`` whose projected ends are still farther apart is a discontinuity.
* :class:`GlobalProjector` places interpolation points every ``step`` on the path and
  iterates Newton on all of them together, one step per point per sweep; the first gap
  between consecutive points that grows beyond ``max_ratio`` times its initial length
  (and beyond ``step``) is a discontinuity.

All projectors take the right-hand side of the leaf through the path's start (or an
explicit one), refuse a start that does not satisfy the constraints, and project a
:class:`~foliation.paths.PathVector` piece by piece. A straight piece that leaves every
coordinate the constraints depend on unchanged (:attr:`Solver.variables
<foliation.solver.Solver.variables>`: the arm moves, the resting ball does not) satisfies
them everywhere; it is kept as it is, without projections.

Whatever the projector and its step, the constraints are then verified along the straight
pieces between projected points at a spacing that no user or file sets
(:mod:`foliation.paths.sampling`: samples at most 0.01 apart in parameter and in every
coordinate, tolerance 1e-3, the rule ``foliation check`` applies): a piece that misses it
is split at its projected middle until it holds, or the path stops there
(``DISCONTINUITY``).
"""

from __future__ import annotations

import abc
import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from foliation.paths.constrained import ConstrainedPath
from foliation.paths.path import Path, PathVector, StraightPath
from foliation.paths.sampling import CONSTRAINT_TOLERANCE, straight_fractions
from foliation.solver.newton import RightHandSide, Solver

_MAX_SPLITS = 12
"""Depth of the splits of one piece whose constraints miss the tolerance before the
projected path stops there (2^-12 of the projector's step)."""

UNMOVED_TOLERANCE = 1e-9
"""Largest change of a constrained coordinate along a straight piece that path projectors
treat as none (the piece is then kept as it is, see :meth:`PathProjector.project`)."""

__all__ = ["PathProjectionStatus", "PathProjectionResult", "PathProjector", "PieceCheck",
           "ProgressiveProjector", "DichotomyProjector", "GlobalProjector"]


class PathProjectionStatus(enum.Enum):
    """Outcome of a path projection."""

    COMPLETE = "complete"
    """The whole path was projected continuously."""
    DISCONTINUITY = "discontinuity"
    """The projection jumps (or, progressive, stops advancing): the prefix before it is
    returned."""
    PROJECTION_FAILED = "projection_failed"
    """A point could not be projected: the prefix before it is returned."""
    START_NOT_SATISFIED = "start_not_satisfied"
    """The start of the path does not satisfy the constraints; no path is returned."""
    REJECTED = "rejected"
    """The ``check`` given to :meth:`PathProjector.project` refused a straight piece: the
    path returned ends with that piece, and the result's ``rejection`` is what the check
    returned."""


@dataclass(frozen=True)
class PathProjectionResult:
    """Result of :meth:`PathProjector.project`.

    Attributes:
        status: the outcome.
        path: the continuous projected prefix (a :class:`ConstrainedPath`, or a
            :class:`PathVector` of them for a path vector), ``None`` when the start does
            not satisfy the constraints. May have length 0.
        fraction: fraction of the input path that was projected, in [0, 1] (parameter
            reached over length; progressive: progress of the distance to the end).
        projections: Newton projections (or, global, Newton steps) computed.
        rejection: what the ``check`` of :meth:`PathProjector.project` returned for the
            piece it refused (status ``REJECTED``), else ``None``.
    """

    status: PathProjectionStatus
    path: Path | None
    fraction: float
    projections: int
    rejection: Any = None

    @property
    def complete(self) -> bool:
        return self.status is PathProjectionStatus.COMPLETE


PieceCheck = Callable[[StraightPath, float], Any]
"""``check(piece, t0)``, called by :meth:`PathProjector.project` on each straight piece
between consecutive verified projected points, in order, as soon as it is verified:
``piece`` spans the parameters ``[t0, t0 + piece.length]`` of the projected path. Returns
``None`` to accept the piece, anything else (a validation failure, say) to stop the
projection there (status ``REJECTED``)."""


class PathProjector(abc.ABC):
    """Base class: checks the start, splits path vectors, assembles the result.

    Args:
        solver: the Newton solver of the constraints.
        step: spacing of interpolation points, in path parameter (weighted distance).
    """

    def __init__(self, solver: Solver, step: float = 0.05):
        if not (isinstance(solver, Solver)):
            raise TypeError(f"a path projector needs a Solver, got {type(solver).__name__}")
        if not step > 0:
            raise ValueError(f"step must be positive, got {step}")
        self.solver = solver
        self.space = solver.space
        self.step = float(step)

    def project(self, path: Path, rhs=None, check: PieceCheck | None = None) -> PathProjectionResult:
        """Project ``path``; return its continuous projected prefix.

        Args:
            path: the path to project; its start must satisfy the constraints.
            rhs: right-hand side, flat or a :class:`~foliation.solver.RightHandSide`
                (default: the leaf through ``path.initial``).
            check: optional :data:`PieceCheck`, called on each straight piece of the
                projected path once its constraints are verified (certified collision
                checking, say): the projection stops at the first piece it refuses. The
                progressive projector interleaves it with its march, so that a path
                refused early is not projected to its end; the others call it after
                projecting each piece of ``path``. The projected points are those of the
                projection without a check, up to where the check refuses a piece (the
                progressive march's inner path is then parameterized by the measured
                length of each segment, as a check sees it, which moves points between
                the projected ones by rounding errors).
        """
        if path.space.nq != self.space.nq:
            raise ValueError(f"path configurations have {path.space.nq} coordinates, "
                             f"the solver's space {self.space.nq}")
        solver = self.solver
        q0 = path.initial
        r = solver.leaf(q0, checked=False) if rhs is None else solver.parse_rhs(rhs)
        if solver.error(q0, r) > solver.options.error_threshold:
            return PathProjectionResult(PathProjectionStatus.START_NOT_SATISFIED, None, 0.0, 0)
        pieces = path.paths if isinstance(path, PathVector) else [path]
        if not pieces:
            return PathProjectionResult(PathProjectionStatus.COMPLETE, path, 1.0, 0)
        out: list[ConstrainedPath] = []
        total = path.length
        done = 0.0
        offset = 0.0  # parameter of the projected path where the piece starts
        count = 0
        status = PathProjectionStatus.COMPLETE
        rejection = None
        start = q0
        for piece in pieces:
            proj = self._unmoved(piece, start, r)
            if proj is not None:  # the constrained coordinates stay where they satisfy the constraints
                out.append(proj)
                inner = proj.inner
                assert isinstance(inner, StraightPath)  # an unmoved piece is straight (_unmoved)
                rejection = None if check is None else check(inner, offset)
                done += piece.length
                if rejection is not None:
                    status = PathProjectionStatus.REJECTED
                    break
                offset += proj.length
                start = proj.end
                continue
            st, proj, frac, n, rejection = self._project_checked(piece, start, r, check, offset)
            count += n
            out.append(proj)
            if st is not PathProjectionStatus.COMPLETE:
                done += frac * piece.length
                status = st
                break
            done += piece.length
            offset += proj.length
            start = proj.end
        fraction = done / total if total > 0 else (1.0 if status is PathProjectionStatus.COMPLETE else 0.0)
        result_path: Path = out[0] if len(out) == 1 else PathVector(self.space, out)
        return PathProjectionResult(status, result_path, float(min(max(fraction, 0.0), 1.0)), count,
                                    rejection)

    def _project_checked(self, piece: Path, q0: np.ndarray, rhs: RightHandSide, check: PieceCheck | None,
                         offset: float) -> tuple[PathProjectionStatus, ConstrainedPath, float, int, Any]:
        """Project one piece, verify its constraints and check its straight pieces (those
        starting at ``offset`` in the projected path): ``(status, prefix, fraction of the
        piece, projections, rejection)``."""
        st, proj, frac, n = self._project_piece(piece, q0, rhs)
        st, proj, frac, m, rejection = self._verified(st, proj, frac, rhs, check, offset)
        return st, proj, frac, n + m, rejection

    @abc.abstractmethod
    def _project_piece(self, path: Path, q0: np.ndarray, rhs: RightHandSide
                       ) -> tuple[PathProjectionStatus, ConstrainedPath, float, int]:
        """Project one piece whose start projects to ``q0`` (on the constraints).

        Returns ``(status, prefix, fraction of the piece, projections)``."""

    def _chord_satisfied(self, qa: np.ndarray, qb: np.ndarray, rhs: RightHandSide) -> bool:
        """Whether the constraints hold within :data:`CONSTRAINT_TOLERANCE` at the
        verification samples inside the straight piece ``qa -> qb``
        (:func:`~foliation.paths.sampling.straight_fractions`; its ends are projected
        points)."""
        fractions = straight_fractions(self.space, qa, qb)[1:-1]
        return self.solver.satisfied_along(qa, qb, fractions, rhs, CONSTRAINT_TOLERANCE)

    def _verified(self, status: PathProjectionStatus, proj: ConstrainedPath, frac: float, rhs: RightHandSide,
                  check: PieceCheck | None = None, offset: float = 0.0
                  ) -> tuple[PathProjectionStatus, ConstrainedPath, float, int, Any]:
        """Verify the constraints along the straight pieces between the projected points of
        ``proj``, whatever the projector's step (module :mod:`foliation.paths.sampling`;
        see :meth:`_verify_chord`), and check each verified piece with ``check``. Returns
        the refined ``(status, path, fraction, projections, rejection)``: the path stops at
        the start of a piece whose verification fails (a discontinuity) or at the end of a
        piece ``check`` refuses."""
        tk, qk = proj.knots()
        if len(tk) < 2:
            return status, proj, frac, 0, None
        inner = proj.inner
        ts, qs = [float(tk[0])], [qk[0]]
        count = 0
        refined = False
        for i in range(len(tk) - 1):
            ok, rejection, n, split = self._verify_chord(inner, rhs, ts, qs, float(tk[i + 1]), qk[i + 1],
                                                         check, offset)
            count += n
            refined = refined or split
            if not ok:
                t_end = ts[-1]
                full = float(tk[-1])
                path = self._path(inner.extract(0.0, t_end) if t_end < full else inner, rhs, ts, qs)
                st = (PathProjectionStatus.DISCONTINUITY if rejection is None
                      else PathProjectionStatus.REJECTED)
                return st, path, frac * (t_end / full if full > 0 else 0.0), count, rejection
        if not refined:
            return status, proj, frac, 0, None
        return status, self._path(inner, rhs, ts, qs), frac, count, None

    def _verify_chord(self, inner: Path, rhs: RightHandSide, ts: list[float], qs: list[np.ndarray],
                      b_t: float, b_q: np.ndarray, check: PieceCheck | None = None, offset: float = 0.0,
                      whole: StraightPath | None = None) -> tuple[bool, Any, int, bool]:
        """Verify the straight piece from the last point of ``ts``, ``qs`` (parameters of
        ``inner`` and projected points) to ``b_q`` at ``b_t``, appending the verified
        points to ``ts`` and ``qs``.

        A piece that misses the tolerance is split at the projection of its middle
        parameter on ``inner``, recursively; the verification fails where the split does
        not converge, or the projected middle is farther than the piece is long. Each
        verified piece is then given to ``check`` (with ``t0 = offset + `` its start):
        ``whole`` (if given) when the piece needed no split, else the straight piece
        between the two points over their parameter interval.

        Returns ``(verified, rejection, projections, split)``: ``verified`` is false when
        the verification failed or ``check`` refused a piece (``rejection``, what it
        returned)."""
        space = self.space
        a_t, a_q = ts[-1], qs[-1]
        stack = [(b_t, b_q)]
        count = 0
        refined = False
        while stack:
            b_t, b_q = stack[-1]
            if self._chord_satisfied(a_q, b_q, rhs):
                stack.pop()
                ts.append(b_t)
                qs.append(b_q)
                if check is not None:
                    piece = (whole if whole is not None and not refined
                             else StraightPath(space, a_q, b_q, b_t - a_t))
                    rejection = check(piece, offset + a_t)
                    if rejection is not None:
                        return False, rejection, count, refined
                a_t, a_q = b_t, b_q
                continue
            refined = True
            d_ab = space.distance(a_q, b_q)
            m_t = 0.5 * (a_t + b_t)
            res = self._solve(inner(m_t), rhs) if len(stack) < _MAX_SPLITS else None
            count += res is not None
            if (res is None or not res.success or
                    space.distance(a_q, res.q) + space.distance(res.q, b_q) > 2.0 * d_ab + 1e-12):
                return False, None, count, refined
            stack.append((m_t, res.q))
        return True, None, count, refined

    def _solve(self, q: np.ndarray, rhs: RightHandSide):
        return self.solver.solve(q, rhs, checked=False)

    def _unmoved(self, piece: Path, q0: np.ndarray, rhs: RightHandSide) -> ConstrainedPath | None:
        """The piece itself, as an exact constrained path, if it is straight from ``q0`` and
        leaves every coordinate the constraints depend on where ``q0`` has it (within
        ``UNMOVED_TOLERANCE``, snapped to ``q0``'s values): then every point satisfies the
        constraints as ``q0`` does (a resting object's pose while the robot moves).
        None otherwise."""
        if type(piece) is not StraightPath:
            return None
        v = self.solver.variables
        q1 = piece.q1
        if not np.array_equal(piece.q0, q0):
            return None
        if v.any():
            if np.abs(q1[v] - q0[v]).max() > UNMOVED_TOLERANCE:
                return None
            q1 = q1.copy()
            q1[v] = q0[v]
        inner = StraightPath(self.space, q0, q1)
        return ConstrainedPath(inner, self.solver, rhs, (np.array([0.0, inner.length]), np.array([q0, q1])),
                               self.step, exact=True)

    def _path(self, inner: Path, rhs: RightHandSide, t: list[float], q: list[np.ndarray]) -> ConstrainedPath:
        return ConstrainedPath(inner, self.solver, rhs, (np.array(t), np.array(q)), self.step)


class ProgressiveProjector(PathProjector):
    """March by ``step``, re-steering from each projected point towards the end.

    The projected path is the concatenation of the straight segments between projected
    points, each projected (HPP's progressive projector). With a ``check``
    (:meth:`project`, :meth:`project_between`), each segment is verified and checked as
    soon as the march accepts it.

    Args:
        solver: the Newton solver of the constraints.
        step: march step (weighted distance).
        max_ratio: a projected step longer than ``max_ratio * step`` is a jump.
        collapse_ratio: a step whose progress towards the end is below
            ``collapse_ratio * step`` has collapsed (the projection does not advance).
    """

    def __init__(self, solver: Solver, step: float = 0.05, max_ratio: float = 2.0,
                 collapse_ratio: float = 0.1):
        super().__init__(solver, step)
        if not max_ratio > 1:
            raise ValueError(f"max_ratio must be > 1, got {max_ratio}")
        if not 0 < collapse_ratio < 1:
            raise ValueError(f"collapse_ratio must be in (0, 1), got {collapse_ratio}")
        self.max_ratio = float(max_ratio)
        self.collapse_ratio = float(collapse_ratio)

    def project_between(self, q0: np.ndarray, q1: np.ndarray, rhs=None,
                        check: PieceCheck | None = None) -> PathProjectionResult:
        """Project the straight path from ``q0`` to ``q1``, marching to exactly ``q1``.

        As :meth:`project` on ``StraightPath(space, q0, q1)``, except that the march starts
        at ``q0`` and steers to ``q1`` as given (not to the path's ends, which the Lie
        group's interpolation may round), and is made even when the constrained
        coordinates stay where they are.

        Args:
            q0, q1: configurations, shape ``(nq,)``; ``q0`` must satisfy the constraints.
            rhs: flat or :class:`~foliation.solver.RightHandSide` (default: the leaf
                through ``q0``).
            check: optional :data:`PieceCheck`, interleaved with the march.
        """
        solver = self.solver
        r = solver.leaf(q0, checked=False) if rhs is None else solver.parse_rhs(rhs)
        if solver.error(q0, r) > solver.options.error_threshold:
            return PathProjectionResult(PathProjectionStatus.START_NOT_SATISFIED, None, 0.0, 0)
        q0 = np.array(q0, dtype=float)
        if check is None:
            st, proj, frac, n = self._project_to(q0, q1, r)
            st, proj, frac, m, _ = self._verified(st, proj, frac, r)
            return PathProjectionResult(st, proj, frac, n + m)
        st, proj, frac, n, rejection = self._march(q0, q1, r, check, 0.0)
        return PathProjectionResult(st, proj, frac, n, rejection)

    def _project_piece(self, path, q0, rhs):
        return self._project_to(q0, path.end, rhs)

    def _project_checked(self, piece, q0, rhs, check, offset):
        if check is None:
            return super()._project_checked(piece, q0, rhs, check, offset)
        return self._march(q0, piece.end, rhs, check, offset)

    def _project_to(self, q0: np.ndarray, q_end: np.ndarray, rhs: RightHandSide
                    ) -> tuple[PathProjectionStatus, ConstrainedPath, float, int]:
        """The march from ``q0`` to ``q_end``, not verified: ``(status, prefix, fraction,
        projections)``."""
        st, path, frac, count, _ = self._march(q0, q_end, rhs, None, 0.0)
        return st, path, frac, count

    def _march(self, q0: np.ndarray, q_end: np.ndarray, rhs: RightHandSide, check: PieceCheck | None,
               offset: float) -> tuple[PathProjectionStatus, ConstrainedPath, float, int, Any]:
        """March from ``q0`` towards ``q_end``: ``(status, prefix, fraction, projections,
        rejection)``. With ``check``, each accepted segment is verified
        (:meth:`_verify_chord`) and its verified pieces checked at once (the fraction is
        then the progress at the start of the segment where the march stops); without,
        the prefix is not verified (:meth:`_verified` does it)."""
        space = self.space
        step = self.step
        d_total = space.distance(q0, q_end)
        qi = q0
        d = d_total
        ts, qs = [0.0], [q0]
        # when checked: the march's segments with their measured lengths (the prefix's
        # inner path), and as the unchecked march parameterizes them (knot differences:
        # the middles of split pieces, so that the points match the unchecked march's)
        segs, probe = PathVector(space), PathVector(space)
        count = 0
        status = PathProjectionStatus.COMPLETE
        rejection = None
        while True:
            if d <= 1e-12:
                break
            last = d <= step
            target = q_end if last else space.interpolate(qi, q_end, step / d)
            res = self._solve(target, rhs)
            count += 1
            if not res.success:
                status = PathProjectionStatus.PROJECTION_FAILED
                break
            qn = res.q
            delta = space.distance(qi, qn)
            if delta > self.max_ratio * step:
                status = PathProjectionStatus.DISCONTINUITY
                break
            dn = space.distance(qn, q_end)
            if not last and d - dn < self.collapse_ratio * step:
                status = PathProjectionStatus.DISCONTINUITY
                break
            if check is None:
                ts.append(ts[-1] + delta)
                qs.append(qn)
            else:
                seg = StraightPath(space, qi, qn, delta)
                segs.append(seg)
                t_n = ts[-1] + delta
                probe.append(StraightPath(space, qi, qn, t_n - ts[-1]))
                ok, rejection, n, _ = self._verify_chord(probe, rhs, ts, qs, t_n, qn, check, offset, seg)
                count += n
                if not ok:
                    status = (PathProjectionStatus.DISCONTINUITY if rejection is None
                              else PathProjectionStatus.REJECTED)
                    break
            qi, d = qn, dn
            if last:
                break
        frac = 1.0 if status is PathProjectionStatus.COMPLETE else (
            1.0 - d / d_total if d_total > 0 else 0.0)
        if check is None:
            pieces = [StraightPath(space, qs[k], qs[k + 1], ts[k + 1] - ts[k]) for k in range(len(qs) - 1)]
            inner = PathVector(space, pieces) if pieces else StraightPath(space, q0, q0, 0.0)
        elif len(segs):
            inner = segs if ts[-1] >= segs.length else segs.extract(0.0, ts[-1])
        else:
            inner = StraightPath(space, q0, q0, 0.0)
        return status, self._path(inner, rhs, ts, qs), max(frac, 0.0), count, rejection


class DichotomyProjector(PathProjector):
    """Recursive bisection until projected points are closer than ``step``.

    Args:
        solver: the Newton solver of the constraints.
        step: largest distance between consecutive projected points.
        min_length: an interval of path parameter shorter than this whose projected ends
            are farther than ``step`` is a discontinuity (default ``step / 1000``).
    """

    def __init__(self, solver: Solver, step: float = 0.05, min_length: float | None = None):
        super().__init__(solver, step)
        self.min_length = self.step * 1e-3 if min_length is None else float(min_length)
        if not 0 < self.min_length <= self.step:
            raise ValueError(f"min_length must be in (0, step], got {self.min_length}")

    def _project_piece(self, path, q0, rhs):
        space, step, L = self.space, self.step, path.length
        count = 0
        ts, qs = [0.0], [q0]

        def project(t):
            nonlocal count
            count += 1
            r = self._solve(path(t), rhs)
            return r.q if r.success else None

        q_end = project(L) if L > 0 else q0
        status = PathProjectionStatus.COMPLETE
        # iterative bisection, left to right: stack of (b, q_b) right ends still to reach
        stack = [(L, q_end)]
        a, qa = 0.0, q0
        while stack:
            b, qb = stack[-1]
            if qb is not None and space.distance(qa, qb) <= step:
                stack.pop()
                ts.append(b)
                qs.append(qb)
                a, qa = b, qb
                continue
            if b - a < self.min_length:
                status = (PathProjectionStatus.PROJECTION_FAILED if qb is None
                          else PathProjectionStatus.DISCONTINUITY)
                break
            m = 0.5 * (a + b)
            stack.append((m, project(m)))
        if L == 0:
            ts, qs = [0.0], [q0]
        t_end = ts[-1]
        inner = path.extract(0.0, t_end) if t_end < L else path
        frac = 1.0 if status is PathProjectionStatus.COMPLETE else (t_end / L if L > 0 else 0.0)
        return status, self._path(inner, rhs, ts, qs), frac, count


class GlobalProjector(PathProjector):
    """All interpolation points iterated together; discontinuity from spacing growth.

    Args:
        solver: the Newton solver of the constraints (its ``max_iterations`` bounds the
            sweeps, its ``alpha`` is the step of each Newton update).
        step: initial spacing of the interpolation points.
        max_ratio: a gap longer than ``max_ratio`` times its initial length and than
            ``step`` is a discontinuity.
    """

    def __init__(self, solver: Solver, step: float = 0.05, max_ratio: float = 2.0):
        super().__init__(solver, step)
        if not max_ratio > 1:
            raise ValueError(f"max_ratio must be > 1, got {max_ratio}")
        self.max_ratio = float(max_ratio)

    def _project_piece(self, path, q0, rhs):
        space, solver = self.space, self.solver
        L = path.length
        n = max(int(np.ceil(L / self.step - 1e-9)), 1)
        t = np.linspace(0.0, L, n + 1)
        Q = [q0] + [path(x) for x in t[1:]]
        d0 = np.array([space.distance(Q[k], Q[k + 1]) for k in range(n)])
        limit = np.maximum(self.max_ratio * d0, self.step)
        done = np.zeros(n + 1, dtype=bool)
        done[0] = True
        active = n + 1  # points 0 .. active-1 are kept
        status = PathProjectionStatus.COMPLETE
        count = 0
        thr = solver.options.error_threshold
        alpha = solver.options.alpha
        for _ in range(solver.options.max_iterations + 1):
            for k in range(1, active):
                if done[k]:
                    continue
                qn, err = solver.newton_step(Q[k], rhs, alpha, checked=False)
                count += 1
                if err <= thr:
                    done[k] = True
                Q[k] = qn
            for k in range(active - 1):
                if space.distance(Q[k], Q[k + 1]) > limit[k]:
                    active = k + 1
                    status = PathProjectionStatus.DISCONTINUITY
                    break
            if done[:active].all():
                break
        # keep the prefix of converged points
        conv = done[:active]
        if not conv.all():
            active = int(np.argmin(conv))
            status = PathProjectionStatus.PROJECTION_FAILED
        t_end = float(t[active - 1])
        inner = path.extract(0.0, t_end) if active <= n else path
        frac = 1.0 if status is PathProjectionStatus.COMPLETE else (t_end / L if L > 0 else 0.0)
        return status, self._path(inner, rhs, list(t[:active]), Q[:active]), frac, count
