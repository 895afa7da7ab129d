"""Time parameterization: a timed trajectory that follows a certified path exactly.

A planned path ``p(s)``, ``s`` in ``[0, L]`` (the weighted distance of the configuration
space), says *where* to go; a trajectory says *when*: ``q(t) = p(s(t))``. The path itself
is retimed, never replaced by a spline through its waypoints, so every configuration of
the trajectory is one that path validation accepted and ``foliation check`` certifies.
(Where a path's corners are rounded, it is done before, on the path, by
:mod:`foliation.optimization.corners`, whose curves are validated and certified like
every piece.)

The path's pieces are grouped into runs traversed without stopping. A run is a maximal
sequence of consecutive straight pieces of the same state (the containing state of their
transitions, given per piece as ``states``) that turn at each knot by at most
``corner_tolerance`` (:func:`sharp_knots`: the change of the unit direction from one
piece to the next, pieces shorter than :data:`CORNER_WINDOW` measured over it, knots
between two such pieces being points of a curve): the chords of a projected or rounded
curve, the waypoints of one leaf, the changes of
transition within one state (a transit, then the approach of a grasp). The robot stops
only between runs: where the state changes (a grasp closes, an object is put down:
contact made or broken) and at corners that remain sharp, which a trajectory that
follows a polyline exactly must take from rest.
:func:`retime` finds, for each run, a time-optimal ``s(t)`` from rest to rest under box
limits on the tangent velocity ``v = p'(s) s'`` and acceleration
``a = p'(s) s'' + p''(s) s'^2``::

    |v_i(t)| <= v_max_i,     |a_i(t)| <= a_max_i     for every tangent coordinate i

Inside a run of several pieces, ``q(t)`` follows the polyline exactly; ``v`` and ``a``
are those of the smooth curve the chords approximate (``p'`` interpolated linearly
between the pieces' midpoints; a piece shorter than :data:`CORNER_WINDOW`, the gap a
projection closes, takes the direction of the chord over that window), and each corner
is passed slowly enough that the polyline's velocity jump there is at most ``a_max dt``
(what one sample period allows).

``p'(s)`` and ``p''(s)`` are tangent vectors (shape ``(nv,)``) obtained from the space's
``difference`` over a small ``ds``, so rotations of free-flyers are handled on the
manifold. Profiles:

* a run of several straight pieces: the time-optimal ``s'(s)`` on a grid (knots,
  midpoints and ``grid_step``) from a forward (accelerate) and a backward (brake) pass
  under the limits and the corner caps, whatever the method (toppra on the same chain,
  its corner caps as a varying velocity limit, exceeds the limits between its grid
  points where ``p''`` jumps, and the uniform slow-down that repairs it made a
  grasp-ball trajectory 40 % longer for 10 times the CPU);
* one straight piece: a trapezoidal ``s'(t)``, exactly time optimal there;
* one curved piece (a :class:`~foliation.paths.constrained.ConstrainedPath`): TOPP-RA
  (``toppra``, a dependency; ``auto`` is toppra) with the path parameter as toppra's path
  variable on a grid of ``grid_step``, or the conservative trapezoid (``trapezoid``).

Each run's duration is rounded up to a multiple of ``dt`` (slowing it down by less than
``dt``, which keeps the limits), so runs start and end on samples and samples are exactly
``dt`` apart; a run whose samples would exceed a limit (between grid points) is slowed
down uniformly until none does. The trajectory's ``stats`` count its ``stops`` (instants
of zero velocity, its start and end included) and give their times.

Velocity limits come from the URDF (``model.velocityLimit``, one per tangent coordinate);
coordinates without a finite positive limit (free-flyer objects, unlimited joints) take
``default_linear_velocity`` (m/s) or ``default_angular_velocity`` (rad/s). Acceleration
limits default to ``acceleration_scale`` times the velocity limits (per second).

Files: :func:`write_trajectory` writes JSON (``.json``, the complete format, see
:func:`trajectory_document`) or CSV (``.csv``: header ``t``, ``q:NAME...``, ``v:NAME...``,
``a:NAME...``); :func:`read_trajectory` reads both back.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Annotated, Any, Literal, TypeGuard

import numpy as np
from pydantic import AfterValidator, ConfigDict, Field
from pydantic_core import PydanticCustomError

from foliation.configuration.space import COORDINATE_SUFFIXES, ConfigurationSpace
from foliation.errors import PathFileError, show_numbers
from foliation.fileio import load_json, read_text, write_text_atomic
from foliation.inputs import Finite, LayoutEntry, Section, check_document
from foliation.paths.path import Path, PathVector, StraightPath

__all__ = [
    "TRAJECTORY_SCHEMA", "TRAJECTORY_FORMAT", "RETIMING_METHODS", "RetimingOptions",
    "TrajectorySegment", "Trajectory", "velocity_limits", "acceleration_limits", "retime",
    "coordinate_names", "trajectory_document", "trajectory_from_document", "trajectory_csv",
    "trajectory_from_csv", "write_trajectory", "read_trajectory", "toppra_available",
    "MAX_TRAJECTORY_SAMPLES", "SampleLimitError", "TrajectoryFile", "knot_turns", "piece_directions",
    "sharp_knots", "stop_runs", "CORNER_WINDOW",
]

log = logging.getLogger(__name__)

TRAJECTORY_SCHEMA = 1
TRAJECTORY_FORMAT = "foliation-trajectory"
MAX_TRAJECTORY_SAMPLES = 1_000_000
"""Most samples a trajectory file may hold (and ``retime`` may produce)."""


class SampleLimitError(ValueError):
    """A trajectory would have more than :data:`MAX_TRAJECTORY_SAMPLES` samples."""
RETIMING_METHODS = ("auto", "toppra", "trapezoid")

_BIG = 1e300  # pinocchio marks "no limit" with DBL_MAX


@dataclass(frozen=True)
class RetimingOptions:
    """Options of :func:`retime`.

    Attributes:
        dt: sampling period of the output (s).
        method: ``auto`` (toppra, a dependency: the same result on every install),
            ``toppra`` or ``trapezoid`` (the profiles of the module docstring).
        velocity_limits: tangent velocity limits, shape ``(nv,)`` (rad/s, m/s); ``None``:
            the model's ``velocityLimit`` with the defaults below where it has none.
        acceleration_limits: tangent acceleration limits, shape ``(nv,)`` (rad/s^2,
            m/s^2); ``None``: ``acceleration_scale`` times the velocity limits.
        velocity_scale: fraction in (0, 1] of the velocity limits to use.
        acceleration_scale: default acceleration limits per unit of velocity limit (1/s).
        default_linear_velocity: limit of translation coordinates without one (m/s).
        default_angular_velocity: limit of rotation coordinates without one (rad/s).
        grid_step: path parameter step of toppra's grid (and of the trapezoid's scan of
            curved segments).
        min_grid_points: fewest toppra grid intervals per segment.
        derivative_step: ``ds`` of the finite differences giving ``p'`` and ``p''``.
        corner_tolerance: largest change of direction (per coordinate of ``p'``, whose
            weighted norm is 1) at which two consecutive straight pieces of the same
            state are traversed without stopping, at the speed whose velocity jump
            there the acceleration limits allow over one sample period; the robot stops
            at sharper corners, as following the certified polyline exactly requires
            (a true corner is taken from rest). 0 stops at every piece boundary.
    """

    dt: float = 0.01
    method: str = "auto"
    velocity_limits: tuple[float, ...] | None = None
    acceleration_limits: tuple[float, ...] | None = None
    velocity_scale: float = 1.0
    acceleration_scale: float = 2.0
    default_linear_velocity: float = 0.5
    default_angular_velocity: float = 1.0
    grid_step: float = 0.01
    min_grid_points: int = 20
    derivative_step: float = 1e-4
    corner_tolerance: float = 0.1

    def __post_init__(self):
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError(f"dt must be a positive number of seconds, got {self.dt}")
        if self.method not in RETIMING_METHODS:
            raise ValueError(f"method must be one of {', '.join(RETIMING_METHODS)}, got {self.method!r}")
        if not 0 < self.velocity_scale <= 1:
            raise ValueError(f"velocity_scale must be in (0, 1], got {self.velocity_scale}")
        for name in ("acceleration_scale", "default_linear_velocity", "default_angular_velocity",
                     "grid_step", "derivative_step"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be positive and finite, got {v}")
        if not self.corner_tolerance >= 0:
            raise ValueError(f"corner_tolerance must be >= 0, got {self.corner_tolerance}")
        if self.min_grid_points < 1:
            raise ValueError(f"min_grid_points must be >= 1, got {self.min_grid_points}")
        for name in ("velocity_limits", "acceleration_limits"):
            v = getattr(self, name)
            if v is not None:
                a = np.asarray(v, dtype=float).reshape(-1)
                if not (np.all(np.isfinite(a)) and np.all(a > 0)):
                    raise ValueError(f"{name} must be finite positive numbers, got {show_numbers(a)}")
                object.__setattr__(self, name, tuple(float(x) for x in a))


@dataclass(frozen=True)
class TrajectorySegment:
    """One segment of a trajectory: the part of the path that follows one transition
    within one run (the robot is at rest only at the ends of runs).

    Attributes:
        t0, t1: start and end time (s).
        s0, s1: start and end path parameter.
        transition: name of the constraint graph transition the segment follows
            (``None`` for a motion planning path).
        state: the state it lies in (the transition's containing state), if known.
    """

    t0: float
    t1: float
    s0: float
    s1: float
    transition: str | None = None
    state: str | None = None


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed trajectory sampled every ``dt``.

    Attributes:
        layout: one dict per joint in q order: ``name``, ``type``, ``q_offset``, ``nq``,
            ``nv`` (as in the path file).
        t: sample times (s), shape ``(n,)``, ``t[k] = k * dt``.
        s: path parameter of each sample, shape ``(n,)`` (``NaN`` when read from CSV).
        q: configurations, shape ``(n, nq)``: ``q[k] = path(s[k])``.
        v: tangent velocities, shape ``(n, nv)``.
        a: tangent accelerations, shape ``(n, nv)`` (right limit at segment boundaries,
            left limit at the last sample).
        segments: the segments, in order.
        velocity_limit, acceleration_limit: the limits used, shape ``(nv,)`` (``None``
            when read from CSV).
        position_lower, position_upper: joint bounds, shape ``(nq,)`` (``inf`` where
            unbounded; ``None`` when read from CSV).
        method: ``toppra`` or ``trapezoid`` (``None`` when read from CSV).
        problem: problem name, if known.
        stats: ``cpu_time_s`` and other figures of the retiming.
    """

    layout: tuple[dict, ...]
    t: np.ndarray
    s: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    segments: tuple[TrajectorySegment, ...] = ()
    velocity_limit: np.ndarray | None = None
    acceleration_limit: np.ndarray | None = None
    position_lower: np.ndarray | None = None
    position_upper: np.ndarray | None = None
    method: str | None = None
    problem: str | None = None
    stats: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Time of the last sample (s)."""
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def dt(self) -> float:
        """Sampling period (s)."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def names(self) -> tuple[list[str], list[str]]:
        """Names of the q and v coordinates (see :func:`coordinate_names`)."""
        return coordinate_names(self.layout)


# -- limits -------------------------------------------------------------------------------

def _linear_mask(space: ConfigurationSpace) -> np.ndarray:
    """True for the tangent coordinates that are translations."""
    lin = np.zeros(space.nv, dtype=bool)
    for ji in space.joints:
        lin[ji.v_translation] = True
    return lin


def velocity_limits(space: ConfigurationSpace, options: RetimingOptions | None = None) -> np.ndarray:
    """Tangent velocity limits, shape ``(nv,)`` (rad/s or m/s), scaled by ``velocity_scale``.

    The model's ``velocityLimit`` where it is finite and positive, else the defaults of
    ``options`` (free-flyer objects have none in their URDF).
    """
    opts = options or RetimingOptions()
    if opts.velocity_limits is not None:
        vl = np.array(opts.velocity_limits, dtype=float)
        if vl.shape != (space.nv,):
            raise ValueError(f"velocity_limits must have {space.nv} entries (one per tangent "
                             f"coordinate), got {vl.size}")
    else:
        vl = np.array(space.model.velocityLimit, dtype=float).reshape(-1)
        if vl.shape != (space.nv,):  # not expected with pinocchio >= 3
            vl = np.full(space.nv, np.inf)
        missing = ~np.isfinite(vl) | (vl <= 0) | (vl >= _BIG)
        lin = _linear_mask(space)
        vl[missing & lin] = opts.default_linear_velocity
        vl[missing & ~lin] = opts.default_angular_velocity
    return vl * opts.velocity_scale


def acceleration_limits(space: ConfigurationSpace, options: RetimingOptions | None = None) -> np.ndarray:
    """Tangent acceleration limits, shape ``(nv,)``: given, or ``acceleration_scale`` times
    the (scaled) velocity limits."""
    opts = options or RetimingOptions()
    if opts.acceleration_limits is not None:
        al = np.array(opts.acceleration_limits, dtype=float)
        if al.shape != (space.nv,):
            raise ValueError(f"acceleration_limits must have {space.nv} entries, got {al.size}")
        return al
    return opts.acceleration_scale * velocity_limits(space, opts)


# -- path derivatives ---------------------------------------------------------------------

def _derivatives(space: ConfigurationSpace, piece: Path, s: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``p'(s)`` and ``p''(s)`` of ``piece`` in the tangent space, shape ``(nv,)`` each.

    Finite differences of ``difference`` over ``h``, one sided at the ends.
    """
    L = piece.length
    h = min(h, L / 4) if L > 0 else h
    a = min(max(s - h, 0.0), L - 2 * h) if 2 * h <= L else 0.0
    qa, qb, qc = piece(a), piece(a + h), piece(a + 2 * h)
    d_ab = space.difference(qa, qb) / h
    d_bc = space.difference(qb, qc) / h
    # derivative at s: linear interpolation of the two one-step slopes (centred at a+h/2, a+3h/2)
    u = (s - (a + 0.5 * h)) / h
    d1 = (1 - u) * d_ab + u * d_bc
    d2 = (d_bc - d_ab) / h
    return d1, d2


# -- velocity profiles --------------------------------------------------------------------

@dataclass(frozen=True)
class _Profile:
    """Piecewise constant ``s''``: grid ``s`` (from 0) with speeds ``sd``, times ``t``."""

    s: np.ndarray
    sd: np.ndarray
    t: np.ndarray

    @classmethod
    def from_speeds(cls, s: np.ndarray, sd: np.ndarray) -> _Profile:
        sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
        ds = np.diff(s)
        den = sd[:-1] + sd[1:]
        if np.any((den <= 0) & (ds > 0)):
            raise ArithmeticError("velocity profile stops inside the segment")
        dt = np.where(ds > 0, 2 * ds / np.where(den > 0, den, 1.0), 0.0)
        return cls(np.asarray(s, dtype=float), sd, np.concatenate([[0.0], np.cumsum(dt)]))

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, tau: float) -> tuple[float, float, float]:
        """``(s, s', s'')`` at time ``tau`` from the segment start."""
        i = int(np.clip(np.searchsorted(self.t, tau, side="right") - 1, 0, len(self.t) - 2))
        ds = self.s[i + 1] - self.s[i]
        sdd = (self.sd[i + 1] ** 2 - self.sd[i] ** 2) / (2 * ds) if ds > 0 else 0.0
        x = min(max(tau - self.t[i], 0.0), self.t[i + 1] - self.t[i])
        s = self.s[i] + self.sd[i] * x + 0.5 * sdd * x * x
        sd = self.sd[i] + sdd * x
        return min(max(s, self.s[i]), self.s[i + 1]), max(sd, 0.0), sdd


def _trapezoid(space, piece: Path, vmax: np.ndarray, amax: np.ndarray, opts: RetimingOptions) -> _Profile:
    L = piece.length
    n = max(math.ceil(L / opts.grid_step), 2)
    d1 = np.zeros(space.nv)
    d2 = np.zeros(space.nv)
    for s in np.linspace(0.0, L, n + 1):
        a, b = _derivatives(space, piece, float(s), opts.derivative_step)
        d1 = np.maximum(d1, np.abs(a))
        d2 = np.maximum(d2, np.abs(b))
    # finite-difference noise on straight segments is ~1e-8 * |p'|: treat as zero
    d2[d2 <= 1e-6 * max(float(d1.max()), 1.0)] = 0.0
    with np.errstate(divide="ignore"):
        V = float(np.min(np.where(d1 > 0, vmax / d1, np.inf)))
        if np.any(d2 > 0):  # keep half of the acceleration budget for the curvature term
            V = min(V, float(np.min(np.where(d2 > 0, np.sqrt(amax / (2 * d2)), np.inf))))
        A = float(np.min(np.where(d1 > 0, (amax - d2 * V * V) / d1, np.inf)))
    if not (math.isfinite(V) and math.isfinite(A)) or V <= 0 or A <= 0:
        raise ArithmeticError("segment does not move any coordinate")
    ramp = V * V / (2 * A)
    if 2 * ramp >= L:
        return _Profile.from_speeds(np.array([0.0, L / 2, L]), np.array([0.0, math.sqrt(A * L), 0.0]))
    return _Profile.from_speeds(np.array([0.0, ramp, L - ramp, L]), np.array([0.0, V, V, 0.0]))


def toppra_available() -> bool:
    """Whether ``toppra`` (a dependency of foliation) can be imported."""
    try:
        import toppra  # noqa: F401
    except ImportError:
        return False
    return True


def _toppra(space, geom, vmax: np.ndarray, amax: np.ndarray, opts: RetimingOptions,
            grid: np.ndarray | None = None) -> _Profile:
    """TOPP-RA along ``geom`` (a :class:`_Piece` or a :class:`_Chain`) on ``grid`` (default:
    ``grid_step``, at least ``min_grid_points`` intervals), under the box limits; the
    corner speed caps of ``geom`` bound ``s'`` at their grid points (a velocity limit
    that varies along the path)."""
    try:
        import toppra
        import toppra.algorithm
        import toppra.constraint
    except ImportError:
        raise ImportError("retiming needs toppra, a dependency of foliation: pip install toppra") from None

    L = geom.length
    q_start = geom(0.0)

    class TangentPath(toppra.interpolator.AbstractGeometricPath):
        """The geometry in tangent coordinates at its start; derivatives on the manifold."""

        def __call__(self, path_positions, order=0):
            ss = np.atleast_1d(np.asarray(path_positions, dtype=float))
            out = np.empty((ss.size, space.nv))
            for k, x in enumerate(ss):
                if order == 0:
                    out[k] = space.difference(q_start, geom(float(x)))
                else:
                    out[k] = geom.derivatives(float(x))[order - 1]
            return out[0] if np.ndim(path_positions) == 0 else out

        @property
        def dof(self):
            return space.nv

        @property
        def path_interval(self):
            return np.array([0.0, L])

    if grid is None:
        n = max(math.ceil(L / opts.grid_step), opts.min_grid_points)
        grid = np.linspace(0.0, L, n + 1)
    box = np.column_stack([-vmax, vmax])
    caps = {float(sc): cap for sc, cap in geom.corners if math.isfinite(cap)}
    if caps:
        def vlim(x, caps=caps):
            cap = caps.get(float(x))
            if cap is None:
                return box
            d1 = np.abs(geom.derivatives(float(x))[0])
            lim = np.minimum(vmax, np.maximum(cap * d1, 1e-12))
            return np.column_stack([-lim, lim])
        velocity = toppra.constraint.JointVelocityConstraintVarying(vlim)
    else:
        velocity = toppra.constraint.JointVelocityConstraint(box)
    constraints = [velocity,
                   toppra.constraint.JointAccelerationConstraint(np.column_stack([-amax, amax]))]
    algo = toppra.algorithm.TOPPRA(constraints, TangentPath(), gridpoints=grid, solver_wrapper="seidel")
    algo.compute_parameterization(0.0, 0.0)
    data = algo.problem_data
    if data.return_code != toppra.algorithm.ParameterizationReturnCode.Ok or data.sd_vec is None:
        raise ArithmeticError(f"toppra failed: {data.return_code}")
    sd = np.nan_to_num(np.asarray(data.sd_vec, dtype=float), nan=0.0)
    sd[0] = sd[-1] = 0.0
    if np.any(sd[1:-1] <= 0):
        raise ArithmeticError("toppra's profile stops inside the run")
    return _Profile.from_speeds(np.asarray(data.gridpoints, dtype=float), sd)


# -- retiming -----------------------------------------------------------------------------

def _pieces(path: Path) -> list[Path]:
    return path.paths if isinstance(path, PathVector) else [path]


class _Piece:
    """The geometry of one piece: derivatives by finite differences."""

    def __init__(self, space: ConfigurationSpace, piece: Path, h: float):
        self.space, self.piece, self.h = space, piece, h
        self.length = piece.length
        self.corners: list[tuple[float, float]] = []  # (s, speed cap)
        self.knots: list[float] = []

    def __call__(self, s: float) -> np.ndarray:
        return self.piece(s)

    def derivatives(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        return _derivatives(self.space, self.piece, s, self.h)


class _Chain:
    """Consecutive straight pieces traversed without stopping.

    ``q(s)`` is the polyline itself. The reported derivatives are those of the smooth curve
    whose ``p'`` goes linearly from one piece's direction to the next between the pieces'
    midpoints (``p''`` constant there): the curvature the chords approximate. They differ
    from the polyline's own direction by at most half the direction change at a corner,
    and each corner is passed at a speed ``s'`` where the polyline's velocity jump
    ``|d_next - d| s'`` is at most ``a_max dt`` per coordinate.
    """

    def __init__(self, space: ConfigurationSpace, pieces: list[StraightPath], amax: np.ndarray, dt: float):
        self.pieces = pieces
        lengths = np.array([p.length for p in pieces])
        self.ends = np.cumsum(lengths)
        starts = self.ends - lengths
        self.length = float(self.ends[-1])
        self.mids = starts + 0.5 * lengths
        self.knots = [float(x) for x in self.ends[:-1]]
        # directions: each piece's own, or for a piece shorter than CORNER_WINDOW (whose
        # direction is noise) that of the chord over the window around it
        self.d = piece_directions(space, pieces)
        jumps = np.abs(np.diff(self.d, axis=0))
        with np.errstate(divide="ignore"):
            caps = np.min(np.where(jumps > 0, amax * dt / np.where(jumps > 0, jumps, 1.0), np.inf), axis=1)
        self.corners = list(zip(self.knots, (float(c) for c in caps), strict=True))

    def __call__(self, s: float) -> np.ndarray:
        i = min(int(np.searchsorted(self.ends, s, side="left")), len(self.pieces) - 1)
        start = self.ends[i] - self.pieces[i].length
        return self.pieces[i](min(max(s - start, 0.0), self.pieces[i].length))

    def derivatives(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        m = self.mids
        if s <= m[0]:
            return self.d[0].copy(), np.zeros_like(self.d[0])
        if s >= m[-1]:
            return self.d[-1].copy(), np.zeros_like(self.d[-1])
        j = min(int(np.searchsorted(m, s, side="right")) - 1, len(m) - 2)
        h = m[j + 1] - m[j]
        u = (s - m[j]) / h
        dd = self.d[j + 1] - self.d[j]
        return self.d[j] + u * dd, dd / h


CORNER_WINDOW = 2e-3
"""Pieces shorter than this (path parameter; the gaps of at most 1e-3 that a projection
closes) take the direction of the chord over it around them (:func:`piece_directions`),
not their own noisy one; longer pieces (the 0.01 chords of projected curves) keep theirs."""


def piece_directions(space: ConfigurationSpace, pieces: Sequence[Path], window: float = CORNER_WINDOW
                     ) -> np.ndarray:
    """The unit direction (weighted norm 1) of each piece, shape ``(n, nv)``: its own, or
    for a piece shorter than ``window`` (whose direction is noise: the gap a projection
    closes) that of the chord over ``window`` around its middle (within the pieces given;
    zero for a path of length zero)."""
    pv = PathVector(space, list(pieces))
    L = pv.length
    ends = np.cumsum([p.length for p in pieces])
    out = np.zeros((len(pieces), space.nv))
    for k, p in enumerate(pieces):
        if p.length >= window or p.length >= L:
            a, b = p(0.0), p(p.length)
        else:
            m = float(ends[k]) - 0.5 * p.length
            a, b = pv(max(m - 0.5 * window, 0.0)), pv(min(m + 0.5 * window, L))
        n = space.distance(a, b)
        if n > 0:
            out[k] = space.difference(a, b) / n
    return out


def knot_turns(space: ConfigurationSpace, pieces: Sequence[Path], window: float = CORNER_WINDOW
               ) -> list[float]:
    """The turn at each knot between consecutive pieces, ``len(pieces) - 1`` numbers: the
    largest change of any coordinate of the unit direction (weighted norm 1) from one
    piece to the next, directions by :func:`piece_directions` (pieces shorter than
    ``window`` take the chord over it around them)."""
    if len(pieces) < 2:
        return []
    d = piece_directions(space, pieces, window)
    return [float(x) for x in np.max(np.abs(np.diff(d, axis=0)), axis=1)]


def sharp_knots(space: ConfigurationSpace, pieces: Sequence[Path], tolerance: float) -> list[int]:
    """The knots where a trajectory along ``pieces`` must stop: ``k`` for the knot between
    pieces ``k - 1`` and ``k`` that turns by more than ``tolerance`` (:func:`knot_turns`),
    unless both pieces are shorter than :data:`CORNER_WINDOW` (a point of a finely drawn
    curve: its curvature bounds the speed there, it is no corner)."""
    turns = knot_turns(space, pieces)
    return [k for k, turn in enumerate(turns, start=1)
            if turn > tolerance and max(pieces[k - 1].length, pieces[k].length) >= CORNER_WINDOW]


def _is_straight(piece: Path) -> TypeGuard[StraightPath]:
    return isinstance(piece, StraightPath) and piece.length > 0


def _runs(space: ConfigurationSpace, pieces: list[Path], states: Sequence[str | None],
          opts: RetimingOptions) -> list[list[int]]:
    """Group pieces (their indices) into runs traversed without stopping: consecutive
    straight pieces (and pieces of length zero) of the same state that turn at each
    knot by at most ``corner_tolerance`` (:func:`knot_turns`); a curved piece is a run of
    its own."""
    runs: list[list[int]] = []
    start = 0
    while start < len(pieces):
        if not (_is_straight(pieces[start]) or pieces[start].length <= 0):
            runs.append([start])
            start += 1
            continue
        end = start + 1
        while (end < len(pieces) and states[end] == states[start]
               and (_is_straight(pieces[end]) or pieces[end].length <= 0)):
            end += 1
        block = list(range(start, end))
        sharp = set(sharp_knots(space, [pieces[k] for k in block], opts.corner_tolerance))
        run = [block[0]]
        for i, k in enumerate(block[1:], start=1):
            if i in sharp or opts.corner_tolerance == 0:
                runs.append(run)
                run = []
            run.append(k)
        runs.append(run)
        start = end
    return runs


def stop_runs(space: ConfigurationSpace, pieces: Sequence[Path], states: Sequence[str | None] | None = None,
              options: RetimingOptions | None = None) -> list[list[int]]:
    """The runs :func:`retime` times from rest to rest: lists of piece indices, in order
    (the robot stops between them: where ``states`` change, at sharp knots, around curved
    pieces)."""
    opts = options or RetimingOptions()
    return _runs(space, list(pieces), list(states) if states is not None else [None] * len(pieces), opts)


def _grid(geom, opts: RetimingOptions, min_points: int = 2) -> np.ndarray:
    """The path parameters where a profile of ``geom`` is computed: every ``grid_step``
    (at least ``min_points`` intervals), the knots and, for a chain, the pieces' midpoints."""
    L = geom.length
    n = max(math.ceil(L / opts.grid_step), min_points)
    pts = set(np.linspace(0.0, L, n + 1).tolist())
    pts.update(geom.knots)
    if isinstance(geom, _Chain):
        pts.update(float(x) for x in geom.mids)
    s = np.array(sorted(x for x in pts if 0.0 <= x <= L))
    return s[np.concatenate([[True], np.diff(s) > 1e-12])]


def _chain_profile(space, geom, vmax: np.ndarray, amax: np.ndarray, opts: RetimingOptions) -> _Profile:
    """Time-optimal ``s'(s)`` on a grid by a forward and a backward pass, under the
    velocity and acceleration limits (half of the acceleration budget kept for the
    curvature term where the path curves) and the corner speed caps of ``geom``."""
    s = _grid(geom, opts)
    m = len(s)
    d1 = np.empty((m, space.nv))
    d2 = np.empty((m - 1, space.nv))
    for j, x in enumerate(s):
        d1[j] = geom.derivatives(float(x))[0]
    for j in range(m - 1):  # p'' is constant on each grid interval
        d2[j] = np.abs(geom.derivatives(float(0.5 * (s[j] + s[j + 1])))[1])
    a1 = np.abs(d1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cap_v = np.min(np.where(a1 > 0, vmax / np.where(a1 > 0, a1, 1.0), np.inf), axis=1)
        curv = np.min(np.where(d2 > 0, amax / (2 * np.where(d2 > 0, d2, 1.0)), np.inf), axis=1)
    x_cap = cap_v ** 2
    x_cap[:-1] = np.minimum(x_cap[:-1], curv)
    x_cap[1:] = np.minimum(x_cap[1:], curv)
    for sc, cap in geom.corners:
        j = int(np.argmin(np.abs(s - sc)))
        x_cap[j] = min(x_cap[j], cap * cap)
    # tangential acceleration allowed on each interval, at both of its ends
    A = np.full(m - 1, np.inf)
    for end in (0, 1):
        a = a1[end:m - 1 + end]
        X = x_cap[end:m - 1 + end]
        room = amax - d2 * np.minimum(X, curv)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            A = np.minimum(A, np.min(np.where(a > 0, room / np.where(a > 0, a, 1.0), np.inf), axis=1))
    if not np.all(np.isfinite(x_cap)) or np.any(A <= 0) or not np.all(np.isfinite(A)):
        raise ArithmeticError("segment does not move every coordinate it should, or curves too much")
    x = np.minimum(x_cap, np.inf)
    x[0] = x[-1] = 0.0
    ds = np.diff(s)
    for j in range(m - 1):  # forward: accelerate as much as allowed
        x[j + 1] = min(x[j + 1], x[j] + 2 * A[j] * ds[j])
    for j in range(m - 2, -1, -1):  # backward: brake in time
        x[j] = min(x[j], x[j + 1] + 2 * A[j] * ds[j])
    return _Profile.from_speeds(s, np.sqrt(np.maximum(x, 0.0)))


def retime(path: Path, space: ConfigurationSpace | None = None, options: RetimingOptions | None = None,
           transitions: Sequence[str | None] | None = None, problem: str | None = None,
           states: Sequence[str | None] | None = None) -> Trajectory:
    """Time-optimal trajectory along ``path`` that stops only where the state changes.

    Consecutive straight pieces of the same state are one run, timed as one problem and
    traversed without stopping, through the corners between them at the speed the
    acceleration limits allow over one sample period (see the module docstring); the
    robot is at rest at the start, at the end, and wherever the state changes (a grasp
    closes, an object is put down). A curved piece is a run of its own.

    Args:
        path: the path to follow (a :class:`~foliation.paths.path.PathVector` of pieces).
        space: its configuration space (default ``path.space``).
        options: limits, method, ``dt``.
        transitions: optional label of each piece (constraint graph transition): the
            trajectory's segments say which transition each part follows; the robot
            does not stop where it changes.
        problem: problem name, stored in the result.
        states: optional state of each piece (the containing state of its transition):
            the robot stands still wherever it changes.

    Returns:
        the trajectory, sampled every ``options.dt``; ``q[k] == path(s[k])``. Its stats
        count the ``stops`` (instants of zero velocity, start and end included) and give
        their times (``stop_times_s``).

    Raises:
        ValueError: limits of the wrong size, or ``transitions`` or ``states`` of the
            wrong length.
        SampleLimitError: more than :data:`MAX_TRAJECTORY_SAMPLES` samples at
            ``options.dt`` (raised before they are computed).

    Example:
        >>> traj = retime(path, options=RetimingOptions(dt=0.01))  # doctest: +SKIP
        >>> traj.t[-1], traj.q.shape, traj.stats["stops"]  # doctest: +SKIP
    """
    space = space or path.space
    opts = options or RetimingOptions()
    pieces = _pieces(path)
    if not pieces:
        raise ValueError("cannot retime an empty path")
    for name, given in (("transitions", transitions), ("states", states)):
        if given is not None and len(given) != len(pieces):
            raise ValueError(f"got {len(given)} {name} for {len(pieces)} pieces")
    vmax = velocity_limits(space, opts)
    amax = acceleration_limits(space, opts)
    method = _method(opts.method)
    cpu0 = time.process_time()
    dt = opts.dt
    ts: list[float] = []
    ss: list[float] = []
    qs: list[np.ndarray] = []
    vs: list[np.ndarray] = []
    accs: list[np.ndarray] = []
    segments: list[TrajectorySegment] = []
    k0, s_off = 0, 0.0
    fallbacks = slowed = 0
    labels = list(transitions) if transitions is not None else [None] * len(pieces)
    piece_states = list(states) if states is not None else [None] * len(pieces)
    runs = _runs(space, pieces, piece_states, opts)
    for i, idx in enumerate(runs):
        run = [pieces[k] for k in idx]
        L = sum(p.length for p in run)
        if L <= 0:
            segments.append(TrajectorySegment(k0 * dt, k0 * dt, s_off, s_off, labels[idx[0]],
                                              piece_states[idx[0]]))
            continue
        geom, prof, fell_back = _segment_profile(space, run, method, vmax, amax, opts, i)
        fallbacks += fell_back
        n, samples, a_first, slow = _segment_samples(geom, prof, L, vmax, amax, dt,
                                                     MAX_TRAJECTORY_SAMPLES - len(ts) + (1 if ts else 0))
        slowed += slow
        first = 0 if not ts else 1   # the shared boundary sample is written once
        for j in range(first, n + 1):
            s, v, a = samples[j]
            ts.append((k0 + j) * dt)
            ss.append(s_off + s)
            qs.append(geom(s))
            vs.append(v)
            accs.append(a)
        if first == 1:  # boundary sample: velocity zero; acceleration of the new segment
            accs[-(n + 1)] = a_first
        segments += _labelled_segments(run, [labels[k] for k in idx], piece_states[idx[0]], prof,
                                       k0 * dt, (k0 + n) * dt, s_off)
        k0 += n
        s_off += L
    if not ts:  # a path of length zero: one sample at rest
        q0 = pieces[0](0.0)
        ts, ss, qs = [0.0], [0.0], [q0]
        vs, accs = [np.zeros(space.nv)], [np.zeros(space.nv)]
    cpu = time.process_time() - cpu0
    v_arr = np.array(vs)
    stop_times = _stop_times(np.array(ts), v_arr, vmax)
    return Trajectory(
        layout=tuple(_layout(space)), t=np.array(ts), s=np.array(ss), q=np.array(qs),
        v=v_arr, a=np.array(accs), segments=tuple(segments), velocity_limit=vmax,
        acceleration_limit=amax, position_lower=space.lower, position_upper=space.upper,
        method=method, problem=problem,
        stats={"cpu_time_s": cpu, "pieces": len(pieces), "runs": len(runs), "segments": len(segments),
               "stops": len(stop_times), "stop_times_s": stop_times,
               "toppra_fallbacks": fallbacks, "slowed_down": slowed,
               "path_length": float(path.length)})


def _stop_times(t: np.ndarray, v: np.ndarray, vmax: np.ndarray) -> list[float]:
    """The instants where the trajectory is at rest: the first sample of each maximal
    group of consecutive samples of zero velocity."""
    still = np.all(np.abs(v) <= 1e-12 * vmax, axis=1)
    starts = still & ~np.concatenate([[False], still[:-1]])
    return [float(x) for x in t[starts]]


def _labelled_segments(run: list[Path], labels: list[str | None], state: str | None, prof: _Profile,
                       t0: float, t_end: float, s_off: float) -> list[TrajectorySegment]:
    """The segments of one run (from time ``t0`` to ``t_end``): one per maximal group of
    its pieces with the same label, their times read from the profile (scaled to the
    run's sampled duration)."""
    out: list[TrajectorySegment] = []
    scale = (t_end - t0) / prof.duration if prof.duration > 0 else 0.0
    s = 0.0
    for piece, label in zip(run, labels, strict=True):
        s1 = s + piece.length
        t1 = t0 + scale * float(np.interp(s1, prof.s, prof.t))
        if out and out[-1].transition == label:
            last = out[-1]
            out[-1] = TrajectorySegment(last.t0, t1, last.s0, s_off + s1, label, state)
        else:
            ta = out[-1].t1 if out else t0
            out.append(TrajectorySegment(ta, t1, s_off + s, s_off + s1, label, state))
        s = s1
    last = out[-1]
    out[-1] = TrajectorySegment(last.t0, t_end, last.s0, last.s1, last.transition, state)
    return out


def _method(method: str) -> str:
    """The retiming method used for ``method`` (``auto``: toppra, a dependency)."""
    return "toppra" if method == "auto" else method


def _segment_profile(space: ConfigurationSpace, run: list[Path], method: str, vmax: np.ndarray,
                     amax: np.ndarray, opts: RetimingOptions, i: int):
    """The geometry of run ``i`` (its pieces ``run``) and its velocity profile:
    ``(geometry, profile, 1 if toppra failed and the grid passes replaced it else 0)``.

    Several pieces: the chain of straight pieces (:class:`_Chain`), timed by the forward
    and backward passes on the grid of :func:`_grid`, whatever the method (toppra on the
    same chain, its corner caps as a varying velocity limit, exceeds the limits between
    its grid points where ``p''`` jumps, and the uniform slow-down that repairs it made a
    grasp-ball trajectory 40 % longer and took 10 times the CPU). One straight piece: the
    trapezoid (exactly time optimal there). One curved piece: toppra, or the trapezoid."""
    straight = [p for p in run if _is_straight(p)]
    if len(straight) > 1:
        chain = _Chain(space, straight, amax, opts.dt)
        return chain, _chain_profile(space, chain, vmax, amax, opts), 0
    piece = straight[0] if straight else run[0]
    geom = _Piece(space, piece, opts.derivative_step)
    curved = method == "toppra" and not _is_straight(piece)
    try:  # on a straight piece the trapezoid is exactly time optimal
        return geom, (_toppra(space, geom, vmax, amax, opts) if curved
                      else _trapezoid(space, piece, vmax, amax, opts)), 0
    except ArithmeticError as exc:
        if method != "toppra":
            raise
        log.warning("segment %d: %s; using the trapezoidal profile", i, exc)
        return geom, _trapezoid(space, piece, vmax, amax, opts), 1


def _segment_samples(geom, prof: _Profile, L: float, vmax: np.ndarray, amax: np.ndarray, dt: float,
                     room: int):
    """Samples ``(s, v, a)`` of a segment of length ``L`` every ``dt``, its duration rounded
    up to a multiple of ``dt`` and slowed down uniformly until every sample is within the
    limits: ``(n intervals, samples, acceleration at the start, slow-downs)``.

    Raises:
        ValueError: more than ``room`` samples (the trajectory would exceed
            :data:`MAX_TRAJECTORY_SAMPLES`), before any is computed.
    """
    scale = 1.0
    slowed = 0
    for _ in range(8):  # slow down uniformly until every sample is within the limits
        n = max(math.ceil(scale * prof.duration / dt - 1e-9), 1)
        if n + 1 > room:
            raise SampleLimitError(f"the trajectory sampled every dt = {dt:g} s would have more than "
                                   f"{MAX_TRAJECTORY_SAMPLES} samples")
        k = prof.duration / (n * dt)  # time scale <= 1/scale: slower by less than dt
        samples = []
        for j in range(n + 1):
            s, sd, sdd = prof.at(j * dt * k)
            sd, sdd = sd * k, sdd * k * k
            if j == n:
                s, sd = L, 0.0
            elif j == 0:
                s, sd = 0.0, 0.0
            d1, d2 = geom.derivatives(s)
            samples.append((s, d1 * sd, d1 * sdd + d2 * sd * sd))
        _s0, _, sdd0 = prof.at(0.0)
        a_first = geom.derivatives(0.0)[0] * sdd0 * k * k
        worst = max(max(float(np.max(np.abs(v) / vmax)), math.sqrt(float(np.max(np.abs(a) / amax))))
                    for _, v, a in [*samples, (0.0, 0 * vmax, a_first)])
        if worst <= 1 + 1e-9:
            break
        scale *= worst * (1 + 1e-6)
        slowed += 1
    return n, samples, a_first, slowed


def _layout(space: ConfigurationSpace) -> list[dict[str, Any]]:
    return [{"name": j.name, "type": j.type, "q_offset": j.q_offset, "nq": j.nq, "nv": j.nv}
            for j in space.joints]


# -- names --------------------------------------------------------------------------------

_SUFFIXES = COORDINATE_SUFFIXES


def coordinate_names(layout: Sequence[dict]) -> tuple[list[str], list[str]]:
    """Names of the q and v coordinates: the joint name, with ``.x``, ``.qw``, ... for joints
    of several coordinates (``pokeball/root_joint.qx``)."""
    qn, vn = [], []
    for j in layout:
        sq, sv = _SUFFIXES.get(j.get("type", "revolute"), _SUFFIXES["revolute"])
        if len(sq) != j["nq"] or len(sv) != j["nv"]:  # unknown type of several coordinates
            sq, sv = [str(i) for i in range(j["nq"])], [str(i) for i in range(j["nv"])]
        qn += [j["name"] + ("." + x if x else "") for x in sq]
        vn += [j["name"] + ("." + x if x else "") for x in sv]
    return qn, vn


# -- files --------------------------------------------------------------------------------

def _fl(a) -> list:
    return [None if not math.isfinite(float(x)) else float(x) for x in np.asarray(a).reshape(-1)]


def trajectory_document(traj: Trajectory) -> dict[str, Any]:
    """The JSON document of a trajectory (schema 1)::

        {
          "schema": 1, "format": "foliation-trajectory",
          "problem": "ur5-obstacles",
          "layout": [...],                    # as in the path file
          "names": {"q": [...], "v": [...]},  # coordinate names (see coordinate_names)
          "method": "toppra", "dt": 0.01, "duration": 4.2,
          "limits": {"velocity": [...], "acceleration": [...],       # (nv,)
                     "position_lower": [...], "position_upper": [...]},  # (nq,), null: none
          "segments": [{"t0": 0.0, "t1": 1.3, "s0": 0.0, "s1": 0.8, "transition": null,
                        "state": null}],
          "t": [...],                         # s, every dt
          "s": [...],                         # path parameter of each sample
          "q": [[...]], "v": [[...]], "a": [[...]],   # (n, nq), (n, nv), (n, nv)
          "stats": {"cpu_time_s": ..., ...}
        }

    Configurations are in layout order, quaternions x, y, z, w; velocities and
    accelerations are tangent vectors of the configuration space (free-flyer: linear
    part in the world frame, angular part in the body frame).
    """
    def lim(a):
        return None if a is None else _fl(a)
    qn, vn = traj.names
    return {
        "schema": TRAJECTORY_SCHEMA, "format": TRAJECTORY_FORMAT, "problem": traj.problem,
        "layout": [dict(j) for j in traj.layout], "names": {"q": qn, "v": vn},
        "method": traj.method, "dt": traj.dt, "duration": traj.duration,
        "limits": {"velocity": lim(traj.velocity_limit), "acceleration": lim(traj.acceleration_limit),
                   "position_lower": lim(traj.position_lower), "position_upper": lim(traj.position_upper)},
        "segments": [{"t0": g.t0, "t1": g.t1, "s0": g.s0, "s1": g.s1, "transition": g.transition,
                      "state": g.state} for g in traj.segments],
        "t": _fl(traj.t), "s": _fl(traj.s),
        "q": [_fl(x) for x in traj.q], "v": [_fl(x) for x in traj.v], "a": [_fl(x) for x in traj.a],
        "stats": dict(traj.stats),
    }


def _array(doc, key, shape, source, fill_none=None, at: tuple = ()) -> np.ndarray:
    """``doc[key]`` as a float array of ``shape``; ``None`` entries of a vector become
    ``fill_none``."""
    value = doc[key]  # numbers, lists of numbers (TrajectoryFile)
    if len(shape) == 1:
        value = [fill_none if x is None else x for x in value]
    elif any(len(row) != shape[1] for row in value):
        i = next(i for i, row in enumerate(value) if len(row) != shape[1])
        raise PathFileError(f"expected {shape[1]} numbers, got {len(value[i])}", file=source,
                            key_path=(*at, key, i))
    if len(value) != shape[0]:
        raise PathFileError(f"expected {shape[0]} entries (one per entry of t), got {len(value)}",
                            file=source, key_path=(*at, key))
    a = np.array(value, dtype=float)
    return a.reshape(tuple(shape))


class _Limits(Section):
    velocity: list[Finite | None] | None = None
    acceleration: list[Finite | None] | None = None
    position_lower: list[Finite | None] | None = None
    position_upper: list[Finite | None] | None = None


class _Segment(Section):
    t0: Finite
    t1: Finite
    s0: Finite
    s1: Finite
    transition: str | None = None
    state: str | None = None


def _trajectory_schema(v: int) -> int:
    if v != TRAJECTORY_SCHEMA:
        raise PydanticCustomError("schema", "unsupported trajectory schema {value}; this version of "
                                  "foliation reads schema {version}",
                                  {"value": v, "version": TRAJECTORY_SCHEMA})
    return v


class TrajectoryFile(Section):
    """The JSON document of a trajectory file (:func:`trajectory_document`); keys it does
    not name are ignored."""

    model_config = ConfigDict(extra="ignore")

    schema_: Annotated[int, AfterValidator(_trajectory_schema)] = Field(alias="schema")
    format: Literal["foliation-trajectory"]
    problem: str | None = None
    layout: list[LayoutEntry]
    method: str | None = None
    dt: Finite | None = None
    duration: Finite | None = None
    limits: _Limits = _Limits()
    segments: Annotated[list[_Segment], Field(max_length=MAX_TRAJECTORY_SAMPLES)]
    t: Annotated[list[Finite], Field(max_length=MAX_TRAJECTORY_SAMPLES)]
    s: Annotated[list[Finite | None], Field(max_length=MAX_TRAJECTORY_SAMPLES)]
    q: Annotated[list[list[Finite]], Field(max_length=MAX_TRAJECTORY_SAMPLES)]
    v: Annotated[list[list[Finite]], Field(max_length=MAX_TRAJECTORY_SAMPLES)]
    a: Annotated[list[list[Finite]], Field(max_length=MAX_TRAJECTORY_SAMPLES)]
    stats: dict[str, Any] = {}  # noqa: RUF012 - pydantic copies defaults


def trajectory_from_document(doc: Any, source: str = "trajectory file") -> Trajectory:
    """Inverse of :func:`trajectory_document`.

    Raises:
        PathFileError: wrong schema or format, missing key, wrong types or shapes; every
            error of the document, each naming the file and the key.
    """
    if isinstance(doc, dict) and doc.get("format") != TRAJECTORY_FORMAT:
        raise PathFileError(f"not a trajectory file (format {doc.get('format')!r}, expected "
                            f"{TRAJECTORY_FORMAT!r})", file=source, key_path=("format",))
    check_document(TrajectoryFile, doc, source, PathFileError)
    layout = tuple({"name": j["name"], "type": j["type"], "q_offset": j["q_offset"], "nq": j["nq"],
                    "nv": j["nv"]} for j in doc["layout"])
    nq = sum(j["nq"] for j in layout)
    nv = sum(j["nv"] for j in layout)
    n = len(doc["t"]) if isinstance(doc["t"], list) else -1
    t = _array(doc, "t", (n,), source)
    s = _array(doc, "s", (n,), source, fill_none=math.nan)
    q = _array(doc, "q", (n, nq), source)
    v = _array(doc, "v", (n, nv), source)
    a = _array(doc, "a", (n, nv), source)
    lims = doc["limits"] or {}
    out = {}
    for key, size, fill in (("velocity", nv, math.inf), ("acceleration", nv, math.inf),
                            ("position_lower", nq, -math.inf), ("position_upper", nq, math.inf)):
        out[key] = None if lims.get(key) is None else _array(lims, key, (size,), source, fill, ("limits",))
    segments = tuple(TrajectorySegment(float(g["t0"]), float(g["t1"]), float(g["s0"]),
                                       float(g["s1"]), g.get("transition"), g.get("state"))
                     for g in doc["segments"])
    if np.any(np.diff(t) < 0):
        i = int(np.argmax(np.diff(t) < 0)) + 1
        raise PathFileError(f"times decrease at sample {i} ({t[i - 1]:g} then {t[i]:g})", file=source,
                            key_path=("t", i))
    return Trajectory(layout, t, s, q, v, a, segments, out["velocity"], out["acceleration"],
                      out["position_lower"], out["position_upper"], doc.get("method"),
                      doc.get("problem"), dict(doc.get("stats") or {}))


def trajectory_csv(traj: Trajectory) -> str:
    """CSV text: header ``t, q:NAME..., v:NAME..., a:NAME...``, one row per sample.

    Floats are written with ``repr`` so that reading gives the same numbers back. The CSV
    carries neither joint types, limits nor segments: use JSON for the complete record.
    """
    qn, vn = traj.names
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t"] + [f"q:{x}" for x in qn] + [f"v:{x}" for x in vn] + [f"a:{x}" for x in vn])
    for k in range(len(traj.t)):
        w.writerow([repr(float(traj.t[k]))] + [repr(float(x)) for x in traj.q[k]]
                   + [repr(float(x)) for x in traj.v[k]] + [repr(float(x)) for x in traj.a[k]])
    return buf.getvalue()


def _layout_from_names(qn: list[str], vn: list[str]) -> tuple[dict, ...]:
    """Rebuild a layout from coordinate names; 1-coordinate joints get type ``None``
    (revolute and prismatic cannot be told apart)."""
    def split(names):
        groups: dict[str, list[str]] = {}
        for x in names:
            base, _, suf = x.rpartition(".")
            if not base or suf not in {s for v in _SUFFIXES.values() for s in v[0] + v[1]}:
                base, suf = x, ""
            groups.setdefault(base, []).append(suf)
        return groups
    gq, gv = split(qn), split(vn)
    if list(gq) != list(gv):
        raise ValueError("q and v columns name different joints")
    layout, off = [], 0
    for name, sq in gq.items():
        kind = next((k for k, (a, b) in _SUFFIXES.items() if a == sq and b == gv[name] and len(a) > 1),
                    None)
        layout.append({"name": name, "type": kind, "q_offset": off, "nq": len(sq), "nv": len(gv[name])})
        off += len(sq)
    return tuple(layout)


def trajectory_from_csv(text: str, source: str = "trajectory CSV") -> Trajectory:
    """Inverse of :func:`trajectory_csv` (``s`` is ``NaN``, limits and segments absent).

    Raises:
        PathFileError: malformed header or rows.
    """
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or not rows[0] or rows[0][0] != "t":
        raise PathFileError(f"{source}: the first column of the header must be 't'")
    head = rows[0]
    qn = [h[2:] for h in head if h.startswith("q:")]
    vn = [h[2:] for h in head if h.startswith("v:")]
    an = [h[2:] for h in head if h.startswith("a:")]
    if head != ["t"] + [f"q:{x}" for x in qn] + [f"v:{x}" for x in vn] + [f"a:{x}" for x in an] or an != vn:
        raise PathFileError(f"{source}: header must be t, q:..., v:..., a:... (same names for v and a)")
    try:
        layout = _layout_from_names(qn, vn)
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
    except ValueError as exc:
        raise PathFileError(f"{source}: {exc}") from None
    if data.size == 0:
        data = data.reshape(0, len(head))
    if data.shape[0] > MAX_TRAJECTORY_SAMPLES:
        raise PathFileError(f"{source}: {data.shape[0]} rows (at most {MAX_TRAJECTORY_SAMPLES})")
    bad = np.argwhere(~np.isfinite(data))
    if len(bad):
        raise PathFileError(f"{source}: row {int(bad[0][0]) + 2}, column {head[int(bad[0][1])]!r}: "
                            f"non-finite number (NaN and infinities are refused)")
    if data.shape[1] != len(head):
        raise PathFileError(f"{source}: rows must have {len(head)} columns")
    nq, nv = len(qn), len(vn)
    t = data[:, 0]
    if np.any(np.diff(t) < 0):
        raise PathFileError(f"{source}: row {int(np.argmax(np.diff(t) < 0)) + 3}: times decrease")
    return Trajectory(layout, t, np.full(len(t), math.nan), data[:, 1:1 + nq],
                      data[:, 1 + nq:1 + nq + nv], data[:, 1 + nq + nv:])


def write_trajectory(traj: Trajectory, path: str | os.PathLike) -> None:
    """Write ``traj`` atomically: CSV if the name ends with ``.csv``, else JSON."""
    p = FsPath(path)
    if p.suffix.lower() == ".csv":
        text = trajectory_csv(traj)
    else:
        text = json.dumps(trajectory_document(traj), indent=1, allow_nan=False) + "\n"
    write_text_atomic(p, text)


def read_trajectory(path: str | os.PathLike) -> Trajectory:
    """Read a trajectory file written by :func:`write_trajectory` (JSON or ``.csv``).

    Raises:
        PathFileError: missing or malformed file.
    """
    p = FsPath(path)
    text = read_text(p, "trajectory file", PathFileError)
    if p.suffix.lower() == ".csv":
        return trajectory_from_csv(text, str(p))
    return trajectory_from_document(load_json(text, p, PathFileError), str(p))
