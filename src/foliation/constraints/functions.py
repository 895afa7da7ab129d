"""Differentiable functions of the configuration, with analytic Jacobians.

A numerical constraint (lecture: *Numerical constraints*) is built on a function

.. math:: f : \\mathcal{C} \\to \\mathbb{R}^m, \\qquad f \\in C^1,

evaluated on a configuration ``q`` of shape ``(nq,)``. Its Jacobian has shape ``(m, nv)``
and is expressed in the tangent convention of
:class:`~foliation.configuration.ConfigurationSpace` (free-flyers are R^3 x SO(3): world
translation velocity, body angular velocity), not in pinocchio's SE(3) convention:
pinocchio's frame Jacobians are converted with
:meth:`~foliation.configuration.ConfigurationSpace.tangent_to_model`. So, to first order,

.. math:: f(q \\oplus v) = f(q) + J(q)\\, v .

**Output space.** Every function here has values in the vector space R^m: right-hand
sides are compared by subtraction. The only exception is the *twist angle* row of
:class:`RelativeTransformation` (one rotation row selected), an angle whose difference
with a right-hand side is wrapped into (-pi, pi] by
:class:`~foliation.constraints.ImplicitConstraint` (see :attr:`DifferentiableFunction.periodic`).

**Kinematics.** Functions that read frame placements say so (``needs_kinematics``). When
called through :meth:`~DifferentiableFunction.value` / :meth:`~DifferentiableFunction.jacobian`
they compute the kinematics in their own pinocchio ``Data``; the solver instead computes
the kinematics once per iteration for all its functions and calls the public hooks
:meth:`~DifferentiableFunction.compute_value` /
:meth:`~DifferentiableFunction.compute_value_jacobian` with that ``Data``. Not thread-safe
(the functions of a space share one ``Data``).

**The protocol a solver uses** (:class:`~foliation.solver.Solver`), all public, so that a
function written outside this package gets the same fast paths:

* ``m``, ``nv``, ``name``, ``periodic`` (bool ``(m,)``), ``variables`` (bool ``(nq,)``:
  coordinates the value depends on), ``needs_kinematics``;
* ``compute_value(q, data, out)`` and ``compute_value_jacobian(q, data, out, jac)``: the
  value ``(m,)`` and the Jacobian ``(m, nv)`` written into the given arrays;
* optionally ``tangent_blocks`` (not ``None``) with
  ``compute_value_jacobian_model(q, data, out, jac)``: the Jacobian in pinocchio's model
  tangent, that a solver converts once for all its functions
  (:func:`~foliation.configuration.to_space_tangent`);
* optionally ``pose_key()`` (not ``None``) with ``relative_pose(data)``,
  ``pose_rows(M, out, C)`` and ``body_jacobian(data, M)``: functions of one relative pose
  ``M``, of which a solver computes ``M`` and its body Jacobian once for all the
  functions that return the same key (:class:`RelativeTransformation`).
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from math import atan2, hypot, pi

import numpy as np
import pinocchio as pin

from foliation.configuration.space import (
    ConfigurationSpace,
    TangentBlock,
    tangent_blocks,
    to_space_tangent,
)
from foliation.errors import ConstraintError, UnknownNameError, show_numbers

__all__ = [
    "ConstraintError",
    "DifferentiableFunction",
    "RelativeTransformation",
    "Transformation",
    "RelativePosition",
    "Position",
    "RelativeOrientation",
    "Orientation",
    "LockedJoint",
    "FunctionFromCallables",
    "frame_id",
    "carrying_joints",
    "support_mask",
    "support_tangent_blocks",
]

_LOCAL = pin.ReferenceFrame.LOCAL


def frame_id(model: pin.Model, name: str | None) -> int | None:
    """Index of frame ``name`` in ``model``; ``None`` for the world (``None``, ``"world"``,
    ``"universe"``).

    Raises:
        UnknownNameError: no such frame (the message lists close matches).
    """
    if name is None or name in ("world", "universe"):
        return None
    if not model.existFrame(name):
        raise UnknownNameError("frame", name, [f.name for f in model.frames])
    return int(model.getFrameId(name))


def _se3(M) -> pin.SE3:
    if M is None:
        return pin.SE3.Identity()
    if isinstance(M, pin.SE3):
        return pin.SE3(M)
    a = np.asarray(M, dtype=float).reshape(-1)
    if a.shape != (7,):
        raise ConstraintError(f"a pose is a pinocchio.SE3 or [x, y, z, qx, qy, qz, qw], "
                              f"got {show_numbers(a)}")
    n = np.linalg.norm(a[3:])
    if abs(n - 1.0) > 1e-6:
        raise ConstraintError(f"quaternion of pose {show_numbers(a)} is not normalized (norm {n:.6g})")
    return pin.XYZQUATToSE3(a)


def _is_identity(M: pin.SE3) -> bool:
    return bool(np.allclose(M.rotation, np.eye(3), atol=1e-15) and np.allclose(M.translation, 0, atol=1e-15))


def carrying_joints(model: pin.Model, frame_ids: Sequence[int]) -> set[int]:
    """Ids of the joints carrying one of the frames (each frame's parent joint and its
    ancestors, the universe excluded)."""
    joints = set()
    for f in frame_ids:
        j = int(model.frames[f].parentJoint)
        while j > 0:
            joints.add(j)
            j = int(model.parents[j])
    return joints


def support_tangent_blocks(space: ConfigurationSpace, frame_ids: Sequence[int]) -> list[TangentBlock]:
    """Tangent blocks (:func:`~foliation.configuration.tangent_blocks`) of the joints
    carrying one of the frames: the columns a model-tangent Jacobian of the frames needs
    converted."""
    return tangent_blocks(space, carrying_joints(space.model, frame_ids))


def support_mask(space: ConfigurationSpace, frame_ids: Sequence[int], tangent: bool = False) -> np.ndarray:
    """Coordinates of the joints carrying one of the frames: bool ``(nq,)``, or ``(nv,)``
    with ``tangent``."""
    joints = carrying_joints(space.model, frame_ids)
    out = np.zeros(space.nv if tangent else space.nq, dtype=bool)
    for ji in space.joints:
        if ji.id in joints:
            out[ji.v_slice if tangent else ji.q_slice] = True
    return out


class DifferentiableFunction(abc.ABC):
    """A differentiable map ``f: C -> R^m`` with its Jacobian in the space's tangent.

    Subclasses implement the two hooks :meth:`compute_value` and
    :meth:`compute_value_jacobian`, which a solver calls with the kinematics it computed;
    the methods :meth:`value` and :meth:`jacobian` check ``q`` and compute the kinematics
    first. (Subclasses written for the former private hooks ``_value`` and
    ``_value_jacobian`` keep working: those names are the hooks' old names.)

    Attributes:
        space: the configuration space (its pinocchio model is ``space.model``).
        m: output size.
        nv: input tangent size (``space.nv``).
        name: a name for messages and reports.
        periodic: bool array ``(m,)``; rows whose value is an angle compared modulo 2 pi.
        variables: bool array ``(nq,)``; the configuration coordinates the value may
            depend on.
        needs_kinematics: whether the hooks read frame placements and Jacobians from
            the ``Data`` they are given.
        tangent_blocks: ``None``, or (a list, maybe empty) the
            :class:`~foliation.configuration.TangentBlock` of the joints whose model
            Jacobian columns :meth:`compute_value_jacobian_model` leaves in pinocchio's
            model tangent. A solver stacking several functions that all set it calls
            :meth:`compute_value_jacobian_model` instead of
            :meth:`compute_value_jacobian` and converts the stacked Jacobian once
            (:func:`~foliation.configuration.to_space_tangent`). A subclass that changes
            the Jacobian of a function that sets it must set it to ``None`` or implement
            :meth:`compute_value_jacobian_model` too.
    """

    needs_kinematics: bool = True

    tangent_blocks: list[TangentBlock] | None = None

    def __init__(self, space: ConfigurationSpace, m: int, name: str):
        self.space = space
        self.model = space.model
        self.nv = space.nv
        self.m = int(m)
        self.name = str(name)
        self.periodic = np.zeros(self.m, dtype=bool)
        self.variables = np.ones(space.nq, dtype=bool)
        """Configuration coordinates the value may depend on, bool ``(nq,)`` (all of them
        unless the subclass knows better): a path along which these stay fixed keeps the
        value of its start."""
        self._data: pin.Data | None = None

    # -- public API ---------------------------------------------------------------------
    def value(self, q: np.ndarray) -> np.ndarray:
        """``f(q)``, shape ``(m,)``."""
        q = self.space.check(q)
        data = self._own_data()
        if self.needs_kinematics:
            pin.framesForwardKinematics(self.model, data, q)
        out = np.empty(self.m)
        self.compute_value(q, data, out)
        return out

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """``df/dq`` in the space's tangent, shape ``(m, nv)``."""
        return self.value_and_jacobian(q)[1]

    def value_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(f(q), J(q))`` with shapes ``(m,)`` and ``(m, nv)``, kinematics computed once."""
        q = self.space.check(q)
        data = self._own_data()
        if self.needs_kinematics:
            pin.computeJointJacobians(self.model, data, q)
            pin.updateFramePlacements(self.model, data)
        out = np.empty(self.m)
        jac = np.zeros((self.m, self.nv))
        self.compute_value_jacobian(q, data, out, jac)
        return out, jac

    def __call__(self, q: np.ndarray) -> np.ndarray:
        return self.value(q)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, m={self.m})"

    def _own_data(self) -> pin.Data:
        if self._data is None:
            self._data = self.space.scratch_data()
        return self._data

    # -- hooks ----------------------------------------------------------------------------
    @abc.abstractmethod
    def compute_value(self, q: np.ndarray, data: pin.Data, out: np.ndarray) -> None:
        """Write ``f(q)`` into ``out`` (shape ``(m,)``), ``q`` of shape ``(nq,)`` unchecked.

        ``data`` (of ``space.model``) holds the frame placements at ``q``
        (``framesForwardKinematics``) if ``needs_kinematics``."""

    @abc.abstractmethod
    def compute_value_jacobian(self, q: np.ndarray, data: pin.Data, out: np.ndarray,
                               jac: np.ndarray) -> None:
        """Write ``f(q)`` into ``out`` (``(m,)``) and the Jacobian in the space's tangent
        into ``jac`` (``(m, nv)``, every entry).

        ``data`` holds ``computeJointJacobians`` and ``updateFramePlacements`` at ``q``."""

    def compute_value_jacobian_model(self, q: np.ndarray, data: pin.Data, out: np.ndarray,
                                     jac: np.ndarray) -> None:
        """As :meth:`compute_value_jacobian`, the columns of :attr:`tangent_blocks` left in
        pinocchio's model tangent. Implemented by the functions that set
        ``tangent_blocks``."""
        raise NotImplementedError(f"{type(self).__name__} has no model-tangent Jacobian")

    def pose_key(self) -> tuple | None:
        """``None``, or a key shared by functions of one relative pose (see
        :meth:`RelativeTransformation.pose_key`): a solver then computes the pose and
        its body Jacobian once for all of them."""
        return None


_MASK_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def _check_mask(mask, n: int) -> np.ndarray:
    m = np.asarray(mask, dtype=bool).reshape(-1)
    if m.shape != (n,):
        raise ConstraintError(f"mask must have {n} booleans, "
                              f"got {show_numbers(np.asarray(mask).reshape(-1))}")
    return m


class RelativeTransformation(DifferentiableFunction):
    """Pose of a frame relative to another: translation and rotation rows, masked.

    With ``T1 = oMf1 * offset1`` and ``T2 = oMf2 * offset2`` (``oMf`` the world pose of a
    frame; the world itself when the frame is ``None`` or ``"world"``), let
    ``M = T1^-1 T2 = (R, u)``. Then ``u = R1^T (t2 - t1)`` is the position of ``T2`` in
    ``T1`` and the value is the selected rows of ``(u, r(R))``: translation and a rotation
    vector, as in the lecture (not the SE(3) logarithm).

    **Rotation rows.** The rotation coordinates ``r(R)`` depend on how many rotation rows
    the mask selects, so that the selected rows are smooth where it matters:

    * all three (``rx, ry, rz``): the rotation vector ``log3(R)`` (angle in [0, pi]).
      Smooth for angles below pi; at angle pi ``log3`` jumps from ``pi n`` to ``-pi n``.
      Its norm is continuous, so ``r = 0`` constraints and Newton steps (invariant when a
      row and its Jacobian change sign together) are unaffected; to constrain a pose to
      an arbitrary target, put the target in ``offset1`` and compare to zero rather than
      subtracting ``log3`` of the target as a right-hand side.
    * two (say ``rx, ry``, the free axis being z): the *swing* of the swing-twist
      decomposition ``R = R_swing(s) R_twist(psi)`` about the free axis, ``s`` being the
      rotation vector of the smallest rotation that takes the free axis ``e_z`` onto
      ``R e_z``. With ``a = R e_z``: ``s = atan2(|a_xy|, a_z) / |a_xy| * (-a_y, a_x)``.
      It vanishes exactly on rotations about z, whatever their angle, and is smooth
      everywhere except where ``R e_z = -e_z`` (the frame upside down). This is the
      placement case (rows ``z, rx, ry``): ``log3`` rows ``rx, ry`` would instead flip sign
      each time the yaw of the object passes pi.
    * one (say ``rz``): the twist angle ``psi`` of the same decomposition,
      ``2 atan2(quat_z, quat_w)`` wrapped into (-pi, pi]; an angle, marked ``periodic``
      (right-hand sides are compared modulo 2 pi). Smooth except at the upside-down
      singularity. Together, ``(s, psi)`` are coordinates of SO(3) around the identity.

    All three choices agree with ``log3`` to first order at the identity.

    **Solver protocol.** Besides the hooks of :class:`DifferentiableFunction`, a relative
    transformation implements the pose protocol: :meth:`relative_pose` (``M`` from a
    ``Data``), :meth:`pose_rows` (the rows of ``M`` and their derivative with respect to
    its body velocity), :meth:`body_jacobian` and :meth:`pose_key`. A solver evaluates
    consecutive functions with the same key (a placement and its complement) from one
    ``M``. Subclasses that change how rows are computed from anything but ``M`` return
    ``None`` from :meth:`pose_key`.

    Attributes:
        frame1_id, frame2_id: pinocchio frame indices of ``frame1`` and ``frame2``
            (``None``: the world).
        mask: bool ``(6,)``, the selected rows.

    Args:
        space: configuration space of the model.
        frame1: name of the reference frame, or ``None`` / ``"world"``.
        frame2: name of the moving frame, or ``None`` / ``"world"``.
        offset1, offset2: :class:`pinocchio.SE3` (or [x, y, z, qx, qy, qz, qw]) fixed in
            frame 1 and 2.
        mask: 6 booleans selecting rows ``x, y, z, rx, ry, rz`` (metres, radians).
        name: defaults to ``"frame1/frame2"`` and the selected rows.

    Example:
        >>> # tool frame on a target pose T (value 0 when reached)
        >>> f = Transformation(space, "ur5/tool0", offset1=T)  # doctest: +SKIP
    """

    def __init__(self, space: ConfigurationSpace, frame1: str | None, frame2: str | None,
                 offset1=None, offset2=None, mask: Sequence[bool] = (True,) * 6,
                 name: str | None = None):
        model = space.model
        self.frame1_id: int | None = frame_id(model, frame1)
        self.frame2_id: int | None = frame_id(model, frame2)
        if self.frame1_id is None and self.frame2_id is None:
            raise ConstraintError("a relative transformation needs at least one frame that is not the world")
        sel = _check_mask(mask, 6)
        if not sel.any():
            raise ConstraintError("the mask selects no row")
        self.mask = sel
        self.frame1 = frame1 if self.frame1_id is not None else None
        self.frame2 = frame2 if self.frame2_id is not None else None
        self._o1 = _se3(offset1)
        self._o2 = _se3(offset2)
        self._A1 = None if _is_identity(self._o1) else self._o1.inverse().action
        self._A2 = None if _is_identity(self._o2) else self._o2.inverse().action
        self._T1inv = self._o1.inverse()  # used when frame1 is the world
        self._tsel = np.nonzero(sel[:3])[0]
        rsel = np.nonzero(sel[3:])[0]
        self._rsel = rsel
        nr = rsel.size
        self._rot_mode: str | None
        if nr == 3:
            self._rot_mode = "log3"
        elif nr == 2:
            self._rot_mode = "swing"
            k = int(({0, 1, 2} - set(int(x) for x in rsel)).pop())
            i, j = (k + 1) % 3, (k + 2) % 3
            self._k, self._i, self._j = k, i, j
            self._swing_i_first = i < j  # output rows in ascending axis order
        elif nr == 1:
            self._rot_mode = "twist"
            k = int(rsel[0])
            self._k, self._i, self._j = k, (k + 1) % 3, (k + 2) % 3
        else:
            self._rot_mode = None
        self._nt = self._tsel.size
        if name is None:
            rows = ",".join(n for n, b in zip(_MASK_NAMES, sel, strict=True) if b)
            name = f"{frame1 or 'world'}/{frame2 or 'world'}[{rows}]"
        super().__init__(space, int(sel.sum()), name)
        if self._rot_mode == "twist":
            self.periodic[-1] = True
        frames = [f for f in (self.frame1_id, self.frame2_id) if f is not None]
        self._blocks = support_tangent_blocks(space, frames)
        self.variables = support_mask(space, frames)
        self.tangent_blocks = self._blocks
        self._tsel_list = [int(x) for x in self._tsel]
        self._blockwise = self._nt in (0, 3) and self._rot_mode in (None, "log3")
        self._C = np.zeros((self.m, 6))

    @property
    def offset1(self) -> pin.SE3:
        return pin.SE3(self._o1)

    @property
    def offset2(self) -> pin.SE3:
        return pin.SE3(self._o2)

    def placement(self, q: np.ndarray) -> pin.SE3:
        """``M = T1^-1 T2`` at ``q`` (all six coordinates, a copy)."""
        q = self.space.check(q)
        data = self._own_data()
        pin.framesForwardKinematics(self.model, data, q)
        return self.relative_pose(data)

    def relative_pose(self, data: pin.Data) -> pin.SE3:
        """``M = T1^-1 T2`` from the frame placements in ``data`` (``oMf``). May be a
        pose the function or ``data`` owns: do not modify it."""
        f1, f2 = self.frame1_id, self.frame2_id
        if f2 is None:
            T2 = self._o2
        elif self._A2 is None:
            T2 = data.oMf[f2]
        else:
            T2 = data.oMf[f2] * self._o2
        if f1 is None:
            return T2 if self._A1 is None else self._T1inv * T2
        T1 = data.oMf[f1] if self._A1 is None else data.oMf[f1] * self._o1
        return T1.actInv(T2)

    def pose_rows(self, M: pin.SE3, out: np.ndarray, C: np.ndarray | None) -> None:
        """Write the selected rows of ``M`` into ``out`` (``(m,)``); with ``C`` (``(m, 6)``),
        also the derivative of those rows with respect to the body velocity of ``M``
        (translation velocity in ``T2``, angular velocity in ``T2``), so that the model
        Jacobian is ``C @ body_jacobian(data, M)``.

        Whole blocks (all translation rows, ``log3``) are numpy copies; the other cases go
        through Python floats: a few numpy calls per evaluation, not dozens."""
        nt = self._nt
        mode = self._rot_mode
        R = M.rotation
        if self._blockwise:
            if nt:
                out[:3] = M.translation
                if C is not None:
                    C[:3, :3] = R
            if mode is not None:
                out[nt:] = pin.log3(R)
                if C is not None:
                    C[nt:, 3:] = pin.Jlog3(R)
            return
        r = R.tolist()
        if mode == "twist":
            xyzquat = pin.SE3ToXYZQUAT(M).tolist()  # x, y, z, qx, qy, qz, qw
            t = xyzquat
        else:
            t = M.translation.tolist()
        vals = [t[x] for x in self._tsel_list]
        rows = None
        if C is not None:
            # d u = R v (the position of T2 in T1 moves with T2's velocity, rotated into T1)
            rows = [r[x] + [0.0, 0.0, 0.0] for x in self._tsel_list]
        if mode == "log3":
            vals += pin.log3(R).tolist()
            if rows is not None:
                rows += [[0.0, 0.0, 0.0, *g] for g in pin.Jlog3(R).tolist()]
        elif mode == "swing":
            self._swing_rows(r, vals, rows)
        elif mode == "twist":
            self._twist_rows(xyzquat, vals, rows)
        out[:] = vals
        if C is not None:
            C[:] = rows

    def _swing_rows(self, r: list, vals: list, rows: list | None) -> None:
        """Append the two swing rows (see the class doc) of the rotation ``r`` (nested
        lists) to ``vals``, and their coefficient rows to ``rows`` unless it is ``None``."""
        i, j, k = self._i, self._j, self._k
        ai0, aj0, ak = r[i][k], r[j][k], r[k][k]  # a = R e_k
        ai, rho = ai0, hypot(ai0, aj0)
        if rho < 1e-6 and ak < 0:
            # upside down: every axis gives a swing of angle pi; pick one (e_i) so that
            # the value (norm pi) and the Jacobian stay finite
            ai, rho = 1e-6, 1e-6
        phi = atan2(rho, ak)
        if phi < 1e-3:
            p2 = phi * phi
            c = 1.0 + p2 / 6.0
            h = -2.0 / 3.0 - p2 / 5.0
        else:
            c = phi / rho
            h = (ak * rho - phi) / (rho * rho * rho)
        # s = c (-a_j, a_i): components i and j of the swing rotation vector
        si, sj = -c * aj0, c * ai
        if rows is not None:
            # da = R (w x e_k) = R[:, i] w_j - R[:, j] w_i (w: angular velocity of T2,
            # the k component does not move a); dc = h (a_i da_i + a_j da_j) - da_k;
            # ds_i = -c da_j - a_j dc, ds_j = c da_i + a_i dc. Coefficients of w_j, w_i:
            rii, rij, rji, rjj = r[i][i], r[i][j], r[j][i], r[j][j]
            dcj = h * (ai0 * rii + aj0 * rji) - r[k][i]
            dci = r[k][j] - h * (ai0 * rij + aj0 * rjj)
            Ji = [0.0] * 6
            Jj = [0.0] * 6
            Ji[3 + j] = -c * rji - aj0 * dcj
            Ji[3 + i] = c * rjj - aj0 * dci
            Jj[3 + j] = c * rii + ai0 * dcj
            Jj[3 + i] = -c * rij + ai0 * dci
        if self._swing_i_first:
            vals += [si, sj]
            if rows is not None:
                rows += [Ji, Jj]
        else:
            vals += [sj, si]
            if rows is not None:
                rows += [Jj, Ji]

    def _twist_rows(self, v: list, vals: list, rows: list | None) -> None:
        """Append the twist angle row of the pose ``v`` ([x, y, z, qx, qy, qz, qw]) to
        ``vals``, and its coefficient row to ``rows`` unless it is ``None``."""
        i, j, k = self._i, self._j, self._k
        w, vi, vj, vk = v[6], v[3 + i], v[3 + j], v[3 + k]
        psi = 2.0 * atan2(vk, w)
        if psi > pi:
            psi -= 2 * pi
        elif psi <= -pi:
            psi += 2 * pi
        vals.append(psi)
        if rows is not None:
            n2 = w * w + vk * vk
            gx = [0.0, 0.0, 0.0]
            gx[k] = 1.0
            gx[j] = (w * vi + vk * vj) / n2
            gx[i] = (vk * vi - w * vj) / n2
            rows.append([0.0, 0.0, 0.0, *gx])

    def compute_value(self, q, data, out):
        self.pose_rows(self.relative_pose(data), out, None)

    def compute_value_jacobian(self, q, data, out, jac):
        self.compute_value_jacobian_model(q, data, out, jac)
        if self._blocks:
            to_space_tangent(jac, q, self._blocks)

    def compute_value_jacobian_model(self, q, data, out, jac):
        M = self.relative_pose(data)
        self.pose_rows(M, out, self._C)
        np.matmul(self._C, self.body_jacobian(data, M), out=jac)

    def body_jacobian(self, data: pin.Data, M: pin.SE3) -> np.ndarray:
        """Body velocity of ``M = T1^-1 T2`` as a Jacobian, shape ``(6, nv)`` in pinocchio's
        model tangent: ``V_2 - Ad(M^-1) V_1``, ``V_k`` the body velocity of ``T_k``.

        ``data`` holds ``computeJointJacobians`` and the frame placements; ``M`` is
        :meth:`relative_pose` of ``data``. Returns a new array."""
        model = self.model
        f1, f2 = self.frame1_id, self.frame2_id
        J = None
        if f2 is not None:
            J = pin.getFrameJacobian(model, data, f2, _LOCAL)
            if self._A2 is not None:
                J = self._A2 @ J
        if f1 is not None:
            J1 = pin.getFrameJacobian(model, data, f1, _LOCAL)
            # Ad(M^-1) Ad(offset1^-1) = Ad((offset1 M)^-1)
            A = (M.inverse() if self._A1 is None else (self._o1 * M).inverse()).action
            if J is None:
                J = A @ J1
                np.negative(J, out=J)
            else:
                J -= A @ J1
        assert J is not None  # the constructor requires a frame that is not the world
        return J

    def pose_key(self) -> tuple | None:
        """Functions with the same key have the same ``M`` (:meth:`relative_pose`) and body
        Jacobian (:meth:`body_jacobian`): a solver computes them once with the first of
        consecutive functions that share the key and calls each one's :meth:`pose_rows`.
        The key is the two frames and the two offsets."""
        return (self.frame1_id, self.frame2_id, tuple(pin.SE3ToXYZQUAT(self._o1)),
                tuple(pin.SE3ToXYZQUAT(self._o2)))



class Transformation(RelativeTransformation):
    """Absolute pose of a frame: :class:`RelativeTransformation` with the world as frame 1.

    ``value = rows of (R1^T (t2 - t1), r(R1^T R2))`` with ``T1 = offset1`` (a fixed pose in
    the world, for instance a target) and ``T2 = oMf * offset2``.
    """

    def __init__(self, space: ConfigurationSpace, frame: str, offset1=None, offset2=None,
                 mask: Sequence[bool] = (True,) * 6, name: str | None = None):
        super().__init__(space, None, frame, offset1, offset2, mask, name)


class RelativePosition(RelativeTransformation):
    """Position of ``frame2 * offset2`` in ``frame1 * offset1`` (rows x, y, z of ``mask``)."""

    def __init__(self, space: ConfigurationSpace, frame1: str | None, frame2: str | None,
                 offset1=None, offset2=None, mask: Sequence[bool] = (True,) * 3,
                 name: str | None = None):
        m = _check_mask(mask, 3)
        super().__init__(space, frame1, frame2, offset1, offset2, tuple(m) + (False,) * 3, name)


class Position(RelativePosition):
    """World position of ``frame * offset2`` expressed in the fixed pose ``offset1``."""

    def __init__(self, space: ConfigurationSpace, frame: str, offset1=None, offset2=None,
                 mask: Sequence[bool] = (True,) * 3, name: str | None = None):
        super().__init__(space, None, frame, offset1, offset2, mask, name)


class RelativeOrientation(RelativeTransformation):
    """Rotation rows ``rx, ry, rz`` (``mask``) of ``frame1 * offset1`` to ``frame2 * offset2``;
    see :class:`RelativeTransformation` for the coordinates used."""

    def __init__(self, space: ConfigurationSpace, frame1: str | None, frame2: str | None,
                 offset1=None, offset2=None, mask: Sequence[bool] = (True,) * 3,
                 name: str | None = None):
        m = _check_mask(mask, 3)
        super().__init__(space, frame1, frame2, offset1, offset2, (False,) * 3 + tuple(m), name)


class Orientation(RelativeOrientation):
    """Orientation of ``frame * offset2`` relative to the fixed rotation of ``offset1``."""

    def __init__(self, space: ConfigurationSpace, frame: str, offset1=None, offset2=None,
                 mask: Sequence[bool] = (True,) * 3, name: str | None = None):
        super().__init__(space, None, frame, offset1, offset2, mask, name)


class LockedJoint(DifferentiableFunction):
    """Configuration of one joint relative to a value, in the joint's Lie group.

    ``f(q) = difference(value, q_joint)`` (``q_joint (-) value``), shape ``(nv_joint,)``: zero
    when the joint is at ``value``. The Jacobian is the identity on the joint's tangent
    slice for vector, SO(2) and planar joints; for rotations in SO(3) (free-flyers and
    spherical joints) it is the exact ``Jlog3`` of the rotation difference (identity at the
    locked value).

    Args:
        space: configuration space.
        joint: joint name.
        value: the joint's configuration, shape ``(nq_joint,)`` (default: its value in
            ``space.neutral()``).
    """

    needs_kinematics = False

    def __init__(self, space: ConfigurationSpace, joint: str,
                 value: Sequence[float] | np.ndarray | None = None, name: str | None = None):
        ji = space.joint(joint)
        self.joint = ji
        self._group = ji.lie_group
        super().__init__(space, ji.nv, name or f"locked {ji.name}")
        self.variables = np.zeros(space.nq, dtype=bool)
        self.variables[ji.q_slice] = True
        self._qs = ji.q_slice
        self._vs = ji.v_slice
        self._exact = ji.has_quaternion
        self.set_value(space.neutral()[ji.q_slice] if value is None else value)

    @property
    def locked_value(self) -> np.ndarray:
        """The joint configuration the function measures from (a copy)."""
        return self._value0.copy()

    def set_value(self, value: Sequence[float] | np.ndarray) -> None:
        v = np.asarray(value, dtype=float).reshape(-1)
        if v.shape != (self.joint.nq,) or not np.all(np.isfinite(v)):
            raise ConstraintError(f"locked value of joint {self.joint.name!r} must be {self.joint.nq} "
                                  f"finite number(s), got {show_numbers(v)}")
        v = v.copy()
        ji = self.joint
        if ji.has_unit_coordinates:
            unit = slice(ji.q_unit.start - ji.q_offset, ji.q_unit.stop - ji.q_offset)
            n = np.linalg.norm(v[unit])
            if not n > 0:
                raise ConstraintError(f"locked value of joint {self.joint.name!r} has a zero "
                                      "quaternion or (cos, sin) pair")
            v[unit] /= n
        self._value0 = v

    def compute_value(self, q, data, out):
        out[:] = self._group.difference(self._value0, q[self._qs])

    def compute_value_jacobian(self, q, data, out, jac):
        qj = q[self._qs]
        out[:] = self._group.difference(self._value0, qj)
        jac[:] = 0.0
        if self._exact:
            jac[:, self._vs] = self._group.dDifference(self._value0, qj, pin.ARG1)
        else:
            jac[:, self._vs] = np.eye(self.m)


class FunctionFromCallables(DifferentiableFunction):
    """A function from user callables.

    Args:
        space: configuration space.
        value: ``value(q) -> (m,)``.
        jacobian: ``jacobian(q) -> (m, nv)``, in the space's tangent convention.
        m: output size.
        name: a name.
        periodic: optional bool mask ``(m,)`` of angle rows.
    """

    needs_kinematics = False

    def __init__(self, space: ConfigurationSpace, value: Callable[[np.ndarray], np.ndarray],
                 jacobian: Callable[[np.ndarray], np.ndarray], m: int, name: str = "function",
                 periodic: Sequence[bool] | None = None):
        if not callable(value) or not callable(jacobian):
            raise ConstraintError("value and jacobian must be callables of q")
        if int(m) < 1:
            raise ConstraintError(f"output size m must be positive, got {m}")
        super().__init__(space, m, name)
        self._f = value
        self._df = jacobian
        if periodic is not None:
            self.periodic = _check_mask(periodic, self.m)

    def compute_value(self, q, data, out):
        v = np.asarray(self._f(q), dtype=float).reshape(-1)
        if v.shape != (self.m,):
            raise ConstraintError(f"function {self.name!r}: value(q) returned shape {v.shape}, "
                                  f"expected ({self.m},)")
        out[:] = v

    def compute_value_jacobian(self, q, data, out, jac):
        self.compute_value(q, data, out)
        J = np.asarray(self._df(q), dtype=float)
        if J.shape != (self.m, self.nv):
            raise ConstraintError(f"function {self.name!r}: jacobian(q) returned shape {J.shape}, "
                                  f"expected ({self.m}, {self.nv})")
        jac[:] = J
