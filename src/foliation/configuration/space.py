"""The configuration space of a composite robot, as a Lie group.

A configuration ``q`` is a float64 array of shape ``(nq,)``; a tangent vector ``v`` one of
shape ``(nv,)``. The space is the Cartesian product of one Lie group per joint, evaluated
by pinocchio's C++ Lie group classes:

=============  ======================  ==========  ===========================
joint type     group                   q           v
=============  ======================  ==========  ===========================
revolute       R                       angle       angular velocity
prismatic      R                       position    velocity
continuous     SO(2)                   cos, sin    angular velocity
planar         R^2 x SO(2)             x, y, c, s  vx, vy (world), wz
freeflyer      R^3 x SO(3)             x, y, z,    vx, vy, vz (world),
                                       qx, qy,     wx, wy, wz (body)
                                       qz, qw
spherical      SO(3)                   quaternion  body angular velocity
=============  ======================  ==========  ===========================

Free-flyers use R^3 x SO(3), not SE(3): interpolation moves the origin on a straight line
and slerps the rotation. Pinocchio's own kinematic Jacobians use SE(3)'s body-frame
translation velocity; :meth:`ConfigurationSpace.tangent_to_model` converts between the
two conventions.

**Distance.** ``distance(q0, q1) = || w * difference(q0, q1) ||_2`` with one weight per
tangent coordinate: 1 for translations, and for a rotation the largest distance from the
joint to a point of the bodies it carries (see :mod:`foliation.model.reach`), so that a
distance approximates, in metres, how far the robot's bodies travel. Paths are
parameterized by this distance. Override with :meth:`ConfigurationSpace.set_weights`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from foliation.errors import BoundsError, ConfigurationError, UnknownNameError, show_numbers

__all__ = ["JointInfo", "ConfigurationSpace", "JOINT_TYPES", "QUATERNION_SLACK", "COORDINATE_SUFFIXES",
           "TangentBlock", "joint_group", "tangent_blocks", "to_space_tangent"]

JOINT_TYPES = ("revolute", "continuous", "prismatic", "planar", "freeflyer", "spherical")

QUATERNION_SLACK = 1e-4
"""Default bounds of quaternion and (cos, sin) coordinates are [-1 - slack, 1 + slack]."""

_NORM_TOL = 1e-6

_SHORTNAMES = {
    "JointModelRX": "revolute", "JointModelRY": "revolute", "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelRUBX": "continuous", "JointModelRUBY": "continuous", "JointModelRUBZ": "continuous",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
    "JointModelPX": "prismatic", "JointModelPY": "prismatic", "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
    "JointModelPlanar": "planar", "JointModelFreeFlyer": "freeflyer",
    "JointModelSpherical": "spherical",
}


# per joint type: (translation coordinates in q, translation coordinates in v, rotation
# coordinates in v, unit-norm coordinates in q, vector coordinates in q and in v), each as
# (offset, count) within the joint
_STRUCTURE = {
    "revolute": ((0, 0), (0, 0), (0, 1), (0, 0), (0, 1)),
    "continuous": ((0, 0), (0, 0), (0, 1), (0, 2), (0, 0)),
    "prismatic": ((0, 1), (0, 1), (0, 0), (0, 0), (0, 1)),
    "planar": ((0, 2), (0, 2), (2, 1), (2, 2), (0, 2)),
    "freeflyer": ((0, 3), (0, 3), (3, 3), (3, 4), (0, 3)),
    "spherical": ((0, 0), (0, 0), (0, 3), (0, 4), (0, 0)),
}

COORDINATE_SUFFIXES: dict[str, tuple[list[str], list[str]]] = {
    "revolute": ([""], [""]), "prismatic": ([""], [""]),
    "continuous": (["cos", "sin"], [""]),
    "planar": (["x", "y", "cos", "sin"], ["x", "y", "theta"]),
    "freeflyer": (["x", "y", "z", "qx", "qy", "qz", "qw"], ["x", "y", "z", "wx", "wy", "wz"]),
    "spherical": (["qx", "qy", "qz", "qw"], ["wx", "wy", "wz"]),
}
"""Per joint type, the suffixes naming its q and v coordinates in files (``""``: the joint
name alone), e.g. ``pokeball/root_joint.qx``."""


@dataclass(frozen=True)
class JointInfo:
    """Where a joint lives in configuration and tangent vectors, and its structure.

    Attributes:
        name: joint name with its model prefix, e.g. ``ur5/shoulder_pan_joint``.
        type: one of :data:`JOINT_TYPES`.
        id: index of the joint in the pinocchio model.
        q_offset, nq: slice ``q[q_offset:q_offset + nq]``.
        v_offset, nv: slice ``v[v_offset:v_offset + nv]``.
        parent: index of the parent joint in the pinocchio model (0: the world).

    The structure properties (``q_translation``, ``v_translation``, ``v_rotation``,
    ``q_unit``, ``q_vector``, ``v_vector``) are slices of the full ``q`` or ``v`` vectors,
    empty where the joint has no such part. Along a straight path of the space,
    translation coordinates move on a straight line (in the parent joint's frame) and
    unit-norm coordinates (a quaternion, or the (cos, sin) of a continuous or planar
    joint) on a great circle.

    Example:
        >>> ji = JointInfo("ball/root_joint", "freeflyer", 7, 6, 7, 6, 6)
        >>> ji.q_translation, ji.q_unit, ji.v_rotation
        (slice(6, 9, None), slice(9, 13, None), slice(9, 12, None))
        >>> ji.is_root_freeflyer, ji.translation_in_world
        (True, True)
    """

    name: str
    type: str
    id: int
    q_offset: int
    nq: int
    v_offset: int
    nv: int
    parent: int = 0

    @property
    def q_slice(self) -> slice:
        return slice(self.q_offset, self.q_offset + self.nq)

    @property
    def v_slice(self) -> slice:
        return slice(self.v_offset, self.v_offset + self.nv)

    def _part(self, k: int, base: int) -> slice:
        o, n = _STRUCTURE[self.type][k]
        return slice(base + o, base + o + n)

    @property
    def q_translation(self) -> slice:
        """Translation coordinates in ``q`` (prismatic: 1, planar: x, y, free-flyer: x, y, z),
        in the parent joint's frame."""
        return self._part(0, self.q_offset)

    @property
    def v_translation(self) -> slice:
        """Translation velocity coordinates in ``v`` (world-aligned for planar and free-flyer
        joints: see :meth:`ConfigurationSpace.tangent_to_model`)."""
        return self._part(1, self.v_offset)

    @property
    def v_rotation(self) -> slice:
        """Angular velocity coordinates in ``v`` (1 for revolute, continuous and planar
        joints, 3 for spherical joints and free-flyers)."""
        return self._part(2, self.v_offset)

    @property
    def q_unit(self) -> slice:
        """Unit-norm coordinates in ``q``: a quaternion (x, y, z, w) or a (cos, sin) pair."""
        return self._part(3, self.q_offset)

    @property
    def q_vector(self) -> slice:
        """Vector coordinates in ``q``: those with joint bounds that clamping and uniform
        sampling treat one by one (a revolute angle, a prismatic position, the translation
        of a planar joint or free-flyer). The other coordinates are unit-norm."""
        return self._part(4, self.q_offset)

    @property
    def v_vector(self) -> slice:
        """Tangent coordinates of :attr:`q_vector`, in the same order (one per coordinate)."""
        return self._part(4, self.v_offset)

    @property
    def is_root(self) -> bool:
        """Whether the joint is attached to the world (its model's root)."""
        return self.parent == 0

    @property
    def is_root_freeflyer(self) -> bool:
        """Whether the joint is a free-flyer attached to the world: a free object's pose,
        its 7 coordinates ``x, y, z, qx, qy, qz, qw`` the world pose of the joint frame
        (up to the joint placement)."""
        return self.type == "freeflyer" and self.parent == 0

    @property
    def translates(self) -> bool:
        return self.q_translation.stop > self.q_translation.start

    @property
    def rotates(self) -> bool:
        return self.v_rotation.stop > self.v_rotation.start

    @property
    def has_unit_coordinates(self) -> bool:
        """Whether part of ``q`` is a unit quaternion or a (cos, sin) pair."""
        return self.q_unit.stop > self.q_unit.start

    @property
    def has_quaternion(self) -> bool:
        """Whether ``q_unit`` is a unit quaternion (a rotation in SO(3))."""
        return self.q_unit.stop - self.q_unit.start == 4

    @property
    def translation_in_world(self) -> bool:
        """Whether this space's translation velocity of the joint is world-aligned while
        pinocchio's is in the joint frame (planar joints and free-flyers): model
        Jacobian columns of ``v_translation`` then need :func:`to_space_tangent`."""
        return self.type in ("freeflyer", "planar")

    @property
    def lie_group(self):
        """The joint's pinocchio Lie group (a new object), see :func:`joint_group`."""
        return joint_group(self.type)

    @property
    def suffixes(self) -> tuple[list[str], list[str]]:
        """Names of the q and v coordinates within the joint (:data:`COORDINATE_SUFFIXES`)."""
        return COORDINATE_SUFFIXES[self.type]


def joint_group(kind: str):
    """The pinocchio Lie group of a joint type (one of :data:`JOINT_TYPES`): R for revolute
    and prismatic joints, SO(2) for continuous ones, R^2 x SO(2) (planar), R^3 x SO(3)
    (free-flyer), SO(3) (spherical)."""
    lg = pin.liegroups
    return {
        "revolute": lg.R1(), "prismatic": lg.R1(),
        "continuous": lg.SO2(),
        "planar": lg.R2() * lg.SO2(),
        "freeflyer": lg.R3() * lg.SO3(),
        "spherical": lg.SO3(),
    }[kind]


class TangentBlock(NamedTuple):
    """Translation columns of a planar joint or free-flyer whose pinocchio (model tangent)
    Jacobian columns need a rotation to be in this space's tangent (see
    :func:`to_space_tangent`)."""

    v_slice: slice
    """The joint's translation velocity columns (2 or 3)."""
    q_offset: int
    """The joint's first coordinate in ``q``."""
    kind: str
    """``"freeflyer"`` or ``"planar"``."""


def tangent_blocks(space: ConfigurationSpace, joint_ids) -> list[TangentBlock]:
    """The :class:`TangentBlock` of each joint of ``joint_ids`` (ids in the pinocchio model)
    whose translation velocity is world-aligned in this space, in the order of the
    joints."""
    out = []
    for ji in space.joints:
        if ji.id in joint_ids and ji.translation_in_world:
            out.append(TangentBlock(ji.v_translation, ji.q_offset, ji.type))
    return out


def to_space_tangent(jac: np.ndarray, q: np.ndarray, blocks: Sequence[TangentBlock]) -> None:
    """In place: the columns of a Jacobian ``jac`` (``(m, nv)``) in pinocchio's model tangent
    become columns in this space's tangent: ``jac[:, s] = jac[:, s] @ R^T`` on each block's
    translation columns, ``R`` the joint's rotation at ``q`` (see
    :meth:`ConfigurationSpace.tangent_to_model`)."""
    for s, o, kind in blocks:
        if kind == "freeflyer":
            x, y, z, w = q[o + 3:o + 7].tolist()
            # R^T of the unit quaternion (x, y, z, w)
            RT = np.array([
                [1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)],
                [2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)],
                [2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)],
            ])
        else:
            c, sn = q[o + 2:o + 4].tolist()
            RT = np.array([[c, sn], [-sn, c]])
        jac[:, s] = jac[:, s] @ RT


class ConfigurationSpace:
    """Lie group of configurations of a pinocchio model, with joint bounds and weights.

    Args:
        model: the pinocchio model (kept by reference, read only).
        weights: distance weights, shape ``(nv,)``; default: 1 everywhere (the composite
            robot supplies reach-based weights).

    Bounds start as the model's position limits, with quaternion and (cos, sin)
    coordinates in [-1 - slack, 1 + slack]. Infinite bounds are allowed until sampling.
    Not thread-safe (bounds and weights are mutable).
    """

    def __init__(self, model: pin.Model, weights: np.ndarray | None = None):
        self.model = model
        self._scratch: pin.Data | None = None
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        joints = []
        for j in range(1, model.njoints):
            jm = model.joints[j]
            kind = _SHORTNAMES.get(jm.shortname())
            if kind is None:
                raise ConfigurationError(
                    f"joint {model.names[j]!r} has unsupported type {jm.shortname()}; "
                    f"supported: {', '.join(JOINT_TYPES)}")
            joints.append(JointInfo(model.names[j], kind, j, jm.idx_q, jm.nq, jm.idx_v, jm.nv,
                                    int(model.parents[j])))
        self.joints: tuple[JointInfo, ...] = tuple(joints)
        self._by_name = {ji.name: ji for ji in joints}
        # Cartesian product of per-joint groups, consecutive vector spaces merged
        group = None
        run = 0

        def flush(g, n):
            if n == 0:
                return g
            r = pin.liegroups.Rn(n)
            return r if g is None else g * r

        for ji in joints:
            if not ji.has_unit_coordinates:  # R: merged with its neighbours into R^n
                run += 1
                continue
            jg = ji.lie_group
            group = flush(group, run)
            run = 0
            group = jg if group is None else group * jg
        group = flush(group, run)
        if group is None:
            group = pin.liegroups.Rn(0)
        self.group = group
        self._quat_blocks = [ji.q_unit.start for ji in joints if ji.q_unit.stop - ji.q_unit.start == 4]
        self._so2_blocks = [ji.q_unit.start for ji in joints if ji.q_unit.stop - ji.q_unit.start == 2]
        unit = np.zeros(self.nq, dtype=bool)
        for o in self._quat_blocks:
            unit[o:o + 4] = True
        for o in self._so2_blocks:
            unit[o:o + 2] = True
        self._unit_mask = unit
        lo = np.array(model.lowerPositionLimit, dtype=float)
        hi = np.array(model.upperPositionLimit, dtype=float)
        lo[unit] = -1.0 - QUATERNION_SLACK
        hi[unit] = 1.0 + QUATERNION_SLACK
        # pinocchio marks unlimited coordinates (free-flyer translations) with +-DBL_MAX
        big = np.finfo(float).max
        lo[lo <= -big] = -np.inf
        hi[hi >= big] = np.inf
        self._lower = lo
        self._upper = hi
        self._tolerant_bounds()
        self._weights = np.ones(self.nv) if weights is None else self._check_weights(weights)

    _BOUND_TOL = 1e-9

    def _tolerant_bounds(self) -> None:
        """Cache the bounds widened by the default tolerance (for :meth:`within_bounds`),
        and the unit-norm blocks whose bounds exclude part of their circle or sphere (the
        only coordinates whose bounds can be left between the ends of a straight path)."""
        self._lo_tol = self._lower - self._BOUND_TOL
        self._hi_tol = self._upper + self._BOUND_TOL
        # what :meth:`random` draws from: the vector coordinates' bounds, and the bounds
        # of each rotation block
        free = self._free = ~self._unit_mask
        self._free_lo, self._free_hi = self._lower[free], self._upper[free]
        self._free_finite = bool(np.isfinite(self._free_lo).all() and np.isfinite(self._free_hi).all())
        self._quat_bounds = [(o, self._lower[o:o + 4], self._upper[o:o + 4]) for o in self._quat_blocks]
        self._so2_bounds = [(o, self._lower[o:o + 2], self._upper[o:o + 2]) for o in self._so2_blocks]
        blocks = []
        for ji in self.joints:
            s = ji.q_unit
            if s.stop > s.start and (np.any(self._lower[s] > -1.0) or np.any(self._upper[s] < 1.0)):
                blocks.append(s)
        self._cut_unit_blocks = blocks

    # -- layout ---------------------------------------------------------------------------
    def joint(self, name: str) -> JointInfo:
        """Layout of joint ``name``; raises :class:`UnknownNameError` with close matches."""
        try:
            return self._by_name[name]
        except KeyError:
            raise UnknownNameError("joint", name, self._by_name) from None

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    # -- bounds ---------------------------------------------------------------------------
    @property
    def lower(self) -> np.ndarray:
        """Lower bounds, shape ``(nq,)`` (a copy)."""
        return self._lower.copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds, shape ``(nq,)`` (a copy)."""
        return self._upper.copy()

    def set_bounds(self, joint: str, bounds: Sequence[float]) -> None:
        """Set the bounds of one joint as interleaved ``[min, max, min, max, ...]`` pairs.

        A joint takes ``2 * nq`` numbers (a free-flyer 14: x, y, z, qx, qy, qz, qw), or for
        a free-flyer 6 numbers (translation only) and for a planar joint 4 (x, y only).
        Bounds may be wider than the URDF limits.

        Raises:
            BoundsError: wrong count, NaN, or min > max.
        """
        ji = self.joint(joint)
        b = np.asarray(bounds, dtype=float).reshape(-1)
        allowed = {2 * ji.nq}
        if ji.type == "freeflyer":
            allowed.add(6)
        if ji.type == "planar":
            allowed.add(4)
        if b.size not in allowed:
            raise BoundsError(
                f"joint {joint!r} ({ji.type}) takes {' or '.join(str(a) for a in sorted(allowed))} "
                f"bounds as [min, max, ...] pairs, got {b.size}")
        if np.any(np.isnan(b)):
            raise BoundsError(f"joint {joint!r}: bounds contain NaN: {show_numbers(b)}")
        lo, hi = b[0::2], b[1::2]
        bad = np.nonzero(lo > hi)[0]
        if bad.size:
            k = int(bad[0])
            raise BoundsError(f"joint {joint!r}: inverted bounds for coordinate {k}: "
                              f"min {lo[k]} > max {hi[k]}")
        s = slice(ji.q_offset, ji.q_offset + lo.size)
        self._lower[s] = lo
        self._upper[s] = hi
        self._tolerant_bounds()

    def joint_bounds(self, joint: str) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` of one joint's coordinates."""
        ji = self.joint(joint)
        return self._lower[ji.q_slice].copy(), self._upper[ji.q_slice].copy()

    # -- weights --------------------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """Distance weights, shape ``(nv,)`` (a copy)."""
        return self._weights.copy()

    def _check_weights(self, w) -> np.ndarray:
        w = np.asarray(w, dtype=float).reshape(-1)
        if w.shape != (self.nv,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ConfigurationError(f"weights must be {self.nv} finite positive numbers, "
                                     f"got {show_numbers(w)}")
        return w.copy()

    def set_weights(self, weights: ArrayLike) -> None:
        """Replace the distance weights (shape ``(nv,)``, positive)."""
        self._weights = self._check_weights(weights)

    # -- checks ---------------------------------------------------------------------------
    def scratch_data(self) -> pin.Data:
        """A pinocchio ``Data`` of the model shared by the public evaluations of the
        constraints on this space (each computes its kinematics into it, then reads
        them): one per space rather than one per constraint. Not thread-safe."""
        if self._scratch is None:
            self._scratch = self.model.createData()
        return self._scratch

    def check(self, q, what: str = "configuration") -> np.ndarray:
        """Return ``q`` as a float64 array after checking it; raise otherwise.

        Checks the size, finiteness and unit norm of quaternions and (cos, sin) pairs
        (tolerance 1e-6). Bounds are not checked here (see :meth:`within_bounds`).

        Raises:
            ConfigurationError: the message says what is wrong and where.
        """
        try:
            a = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{what} must be a vector of {self.nq} numbers") from None
        if a.shape != (self.nq,):
            raise ConfigurationError(f"{what} must have {self.nq} coordinates "
                                     f"({self._layout_hint()}), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            k = int(np.nonzero(~np.isfinite(a))[0][0])
            raise ConfigurationError(f"{what} coordinate {k} ({self._coord_name(k)}) is {a[k]}")
        for o in self._quat_blocks:
            n = float(np.linalg.norm(a[o:o + 4]))
            if abs(n - 1.0) > _NORM_TOL:
                raise ConfigurationError(
                    f"{what}: quaternion of {self._coord_name(o)} (coordinates {o}..{o + 3}, "
                    f"x y z w) has norm {n:.9g}, expected 1 (use normalize())")
        for o in self._so2_blocks:
            n = float(np.hypot(a[o], a[o + 1]))
            if abs(n - 1.0) > _NORM_TOL:
                raise ConfigurationError(
                    f"{what}: (cos, sin) of {self._coord_name(o)} has norm {n:.9g}, expected 1")
        return a

    def check_tangent(self, v, what: str = "tangent vector") -> np.ndarray:
        a = np.asarray(v, dtype=float)
        if a.shape != (self.nv,) or not np.all(np.isfinite(a)):
            raise ConfigurationError(f"{what} must be {self.nv} finite numbers, got shape {a.shape}")
        return a

    def _coord_name(self, k: int) -> str:
        for ji in self.joints:
            if ji.q_offset <= k < ji.q_offset + ji.nq:
                return f"joint {ji.name}" + (f"[{k - ji.q_offset}]" if ji.nq > 1 else "")
        return "?"

    def _layout_hint(self) -> str:
        parts = [f"{ji.name}: {ji.nq}" for ji in self.joints[:8]]
        if len(self.joints) > 8:
            parts.append("...")
        return ", ".join(parts)

    def within_bounds(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether every coordinate of ``q`` lies within bounds (up to ``tol``)."""
        if tol == self._BOUND_TOL:  # the common case: one fused comparison, no temporaries
            return bool(np.logical_and(q >= self._lo_tol, q <= self._hi_tol).all())
        return bool(np.all(q >= self._lower - tol) and np.all(q <= self._upper + tol))

    def bounds_violation(self, q: np.ndarray, tol: float = 1e-9) -> str | None:
        """``None`` if within bounds, else a message naming the first violated coordinate."""
        bad = np.nonzero((q < self._lower - tol) | (q > self._upper + tol))[0]
        if bad.size == 0:
            return None
        k = int(bad[0])
        return (f"{self._coord_name(k)} = {q[k]:.6g} outside bounds "
                f"[{self._lower[k]:.6g}, {self._upper[k]:.6g}]")

    def path_bounds_violation(self, q0: np.ndarray, q1: np.ndarray, tol: float = 1e-9
                              ) -> tuple[float, str] | None:
        """``None`` if the whole straight path ``interpolate(q0, q1, u)``, ``u`` in [0, 1],
        lies within bounds (up to ``tol``), else ``(u, message)`` for a violating point.

        Vector coordinates move linearly, so their bounds hold along the path when they hold
        at both ends. Unit-norm coordinates (quaternions, (cos, sin) pairs) move on a great
        circle ``x(u) = cos(u phi) a + sin(u phi) b``: each component is
        ``R cos(u phi - delta)``, whose extremes over ``[0, phi]`` are computed exactly.
        """
        for u, q in ((0.0, q0), (1.0, q1)):
            msg = self.bounds_violation(q, tol)
            if msg is not None:
                return u, msg
        if not self._cut_unit_blocks:
            return None
        qm = self.group.interpolate(q0, q1, 0.5)
        for s in self._cut_unit_blocks:
            a, m = q0[s], qm[s]
            half = float(np.arccos(np.clip(a.dot(m), -1.0, 1.0)))   # phi / 2, in [0, pi/2]
            if half < 1e-7:  # the block hardly moves: within 1e-14 of its chord
                continue
            b = (m - np.cos(half) * a) / np.sin(half)
            phi = 2.0 * half
            R = np.hypot(a, b)
            delta = np.arctan2(b, a)
            lo, hi = self._lower[s], self._upper[s]
            for c in range(a.size):
                for ext, psi in ((R[c], delta[c]), (-R[c], delta[c] + np.pi)):
                    psi = float(np.mod(psi, 2.0 * np.pi))
                    if psi <= phi and not lo[c] - tol <= ext <= hi[c] + tol:
                        k = s.start + c
                        return psi / phi, (f"{self._coord_name(k)} reaches {ext:.6g} at u = {psi / phi:.6g} "
                                           f"along the path, outside bounds [{lo[c]:.6g}, {hi[c]:.6g}]")
        return None

    # -- Lie group operations -------------------------------------------------------------
    def integrate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``q (+) v``: move from ``q`` along tangent vector ``v`` for unit time."""
        return self.group.integrate(q, v)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``q1 (-) q0``: the tangent vector ``v`` with ``integrate(q0, v) == q1``."""
        return self.group.difference(q0, q1)

    def interpolate(self, q0: np.ndarray, q1: np.ndarray, u: float) -> np.ndarray:
        """Point at fraction ``u`` in [0, 1] of the geodesic from ``q0`` to ``q1``."""
        return self.group.interpolate(q0, q1, u)

    def distance(self, q0: np.ndarray, q1: np.ndarray) -> float:
        """Weighted distance ``|| w * difference(q0, q1) ||`` (metres of body travel)."""
        d = self.group.difference(q0, q1) * self._weights
        return float(np.sqrt(d.dot(d)))

    def distances(self, q: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """Weighted distances from ``q`` to each row of ``qs`` (shape ``(n, nq)``)."""
        d = np.array([self.group.difference(q, x) for x in qs]) * self._weights
        return np.sqrt(np.einsum("ij,ij->i", d, d))

    def normalize(self, q: np.ndarray) -> np.ndarray:
        """A copy of ``q`` with unit quaternions and (cos, sin) pairs."""
        # (the Python binding of LieGroup.normalize neither returns nor writes its result)
        return pin.normalize(self.model, np.array(q, dtype=float))

    def is_normalized(self, q: np.ndarray, tol: float = _NORM_TOL) -> bool:
        return not (any(abs(np.linalg.norm(q[o:o + 4]) - 1.0) > tol for o in self._quat_blocks)
                    or any(abs(np.hypot(q[o], q[o + 1]) - 1.0) > tol for o in self._so2_blocks))

    def neutral(self) -> np.ndarray:
        """Neutral configuration: zeros, identity rotations, clipped into the bounds."""
        q = np.array(self.group.neutral, dtype=float)
        free = ~self._unit_mask
        q[free] = np.clip(q[free], self._lower[free], self._upper[free])
        return q

    def unbounded_joints(self) -> list[str]:
        """The joints with a coordinate that :meth:`random` samples uniformly (all but the
        unit-norm ones) and whose bounds are infinite: sampling them fails."""
        bad = ~self._unit_mask & ~(np.isfinite(self._lower) & np.isfinite(self._upper))
        return [ji.name for ji in self.joints if np.any(bad[ji.q_slice])]

    def random(self, rng: np.random.Generator, max_tries: int = 100) -> np.ndarray:
        """A configuration drawn uniformly within bounds.

        Vector coordinates are uniform in their bounds; rotations are uniform (unit
        quaternions from normalized Gaussian 4-vectors, angles uniform in [-pi, pi]),
        redrawn if outside the bounds.

        Args:
            rng: the random generator (the only source of randomness).

        Raises:
            BoundsError: a coordinate to sample has infinite bounds, or a rotation's
                bounds admit almost no rotation.
        """
        free = self._free
        lo, hi = self._free_lo, self._free_hi
        if not self._free_finite:
            k = int(np.nonzero(free)[0][np.nonzero(~(np.isfinite(lo) & np.isfinite(hi)))[0][0]])
            raise BoundsError(f"cannot sample: {self._coord_name(k)} has infinite bounds; "
                              "set them (set_bounds or the problem's `bounds`)")
        q = np.empty(self.nq)
        q[free] = rng.uniform(lo, hi)
        for o, qlo, qhi in self._quat_bounds:
            for _ in range(max_tries):
                x = rng.standard_normal(4)
                x /= math.sqrt(x.dot(x))  # np.linalg.norm's value, without its overhead
                if (x >= qlo).all() and (x <= qhi).all():
                    break
                if (-x >= qlo).all() and (-x <= qhi).all():
                    x = -x
                    break
            else:
                raise BoundsError(f"cannot sample a rotation of {self._coord_name(o)} within its bounds")
            q[o:o + 4] = x
        for o, alo, ahi in self._so2_bounds:
            for _ in range(max_tries):
                a = rng.uniform(-np.pi, np.pi)
                x = np.array([np.cos(a), np.sin(a)])
                if (x >= alo).all() and (x <= ahi).all():
                    break
            else:
                raise BoundsError(f"cannot sample an angle of {self._coord_name(o)} within its bounds")
            q[o:o + 2] = x
        return q

    def clamp(self, q: np.ndarray) -> np.ndarray:
        """A copy of ``q`` with vector coordinates clipped into bounds."""
        out = np.array(q, dtype=float)
        free = ~self._unit_mask
        out[free] = np.clip(out[free], self._lower[free], self._upper[free])
        return out

    # -- tangent conventions --------------------------------------------------------------
    def tangent_to_model(self, q: np.ndarray) -> list[tuple[slice, np.ndarray]]:
        """Blocks converting this space's tangent vectors to pinocchio's model tangent.

        For free-flyer and planar joints, the translation velocity of this space is in
        the world frame while pinocchio's is in the joint frame: ``v_model = R^T v``.
        Returns ``[(v_slice_of_translation, R^T), ...]``; a Jacobian ``J_model`` of
        pinocchio becomes ``J_model[:, s] @ R^T`` in this space.
        """
        out = []
        for ji in self.joints:
            if ji.type == "freeflyer":
                R = pin.Quaternion(q[ji.q_offset + 6], *q[ji.q_offset + 3:ji.q_offset + 6]).matrix()
                out.append((slice(ji.v_offset, ji.v_offset + 3), R.T))
            elif ji.type == "planar":
                c, s = q[ji.q_offset + 2], q[ji.q_offset + 3]
                out.append((slice(ji.v_offset, ji.v_offset + 2), np.array([[c, s], [-s, c]])))
        return out


def reach_weights(space: ConfigurationSpace, reach: np.ndarray, floor: float = 1e-2) -> np.ndarray:
    """Distance weights from a reach matrix (see :mod:`foliation.model.reach`).

    Translations weigh 1; a rotation weighs the largest reach of the joint over the
    geometries it carries (at least ``floor`` metres, so that the distance stays a
    metric for joints that carry no geometry).
    """
    w = np.ones(space.nv)
    for ji in space.joints:
        r = max(float(reach[ji.id].max()) if reach.shape[1] else 0.0, floor)
        if not np.isfinite(r):
            r = 1.0
        w[ji.v_rotation] = r
    return w
