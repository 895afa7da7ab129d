"""Explicit constraints: the pose of a free-flying object computed from the other variables.

An explicit constraint ``q_out = g(q_in)`` gives some configuration variables (the
*output*: here the seven coordinates of an object's free-flyer) as a function of others
(the *input*). Solvers substitute it instead of iterating on it: they recompute the output
after every step and see only the remaining variables (HPP's explicit constraints).

:class:`ExplicitPose` places an object relative to a frame,

.. math:: T_{world,object}(q) = T_{world,frame}(q_{in})\\; T_{frame,object},

which is the grasp (frame: the gripper, ``T_frame_object``: the grasp transform) or, with
``frame=None``, an object at a fixed pose in the world (a placement leaf). The right-hand
side of the constraint is ``T_frame_object``; a parameterizable one is set from a
configuration (``T_frame_object := T_world_frame(q)^-1 T_world_object(q)``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace, to_space_tangent
from foliation.constraints.functions import (
    ConstraintError,
    RelativeTransformation,
    _se3,
    carrying_joints,
    frame_id,
    support_mask,
    support_tangent_blocks,
)
from foliation.constraints.implicit import DEFAULT_TOLERANCE, ImplicitConstraint

__all__ = ["ExplicitPose"]

_LOCAL = pin.ReferenceFrame.LOCAL


class ExplicitPose:
    """Free-flyer pose of an object as a function of a frame: ``T_world_object = oMf * T``.

    The object's pose is the pose of its free-flyer joint frame. The output variables are
    that joint's 7 coordinates; the input variables are the joints that move ``frame``.

    Args:
        space: configuration space.
        joint: the object's free-flyer joint (a root joint: its parent is the world),
            e.g. ``"pokeball/root_joint"``.
        frame: the frame the object is attached to (``None`` / ``"world"``: fixed in the
            world).
        T_frame_object: pose of the object in ``frame`` (:class:`pinocchio.SE3` or
            [x, y, z, qx, qy, qz, qw]); the right-hand side.
        constant_rhs: whether ``T_frame_object`` is fixed (a grasp) or set per leaf.
        name: a name for reports.

    Raises:
        ConstraintError: the joint is not a root free-flyer, or the frame is carried by
            the object itself.
        UnknownNameError: unknown joint or frame name.

    Attributes:
        joint: the output joint (:class:`~foliation.configuration.JointInfo`).
        frame: the frame's name (``None``: the world).
        frame_id: the frame's pinocchio index (``None``: the world; the output is then
            constant).
        q_slice, v_slice: the output coordinates in ``q`` (7) and ``v`` (6).
        input_mask: bool ``(nv,)``, the tangent coordinates the output depends on.
        variables: bool ``(nq,)``, the coordinates of the output and of the inputs.

    **Solver protocol.** A solver substitutes the constraint with the three hooks
    :meth:`compute_output`, :meth:`compute_jacobian` and :meth:`compute_residual`, which
    read the kinematics it computed.
    """

    def __init__(self, space: ConfigurationSpace, joint: str, frame: str | None,
                 T_frame_object=None, constant_rhs: bool = True, name: str | None = None):
        ji = space.joint(joint)
        model = space.model
        if not ji.is_root_freeflyer:
            raise ConstraintError(f"explicit pose output {joint!r} must be a free-flyer joint attached "
                                  f"to the world, got a {ji.type} joint")
        self.space = space
        self.model = model
        self.joint = ji
        self.frame_id: int | None = frame_id(model, frame)
        self.frame = frame if self.frame_id is not None else None
        self.constant_rhs = bool(constant_rhs)
        self.name = name or f"{ji.name} = {self.frame or 'world'} * T"
        self._T = _se3(T_frame_object)
        self._P_inv = model.jointPlacements[ji.id].inverse()
        self.q_slice = ji.q_slice
        self.v_slice = ji.v_slice
        self._group = ji.lie_group
        frames = [self.frame_id] if self.frame_id is not None else []
        if ji.id in carrying_joints(model, frames):
            raise ConstraintError(f"frame {frame!r} is carried by the output joint {joint!r}")
        self._blocks = support_tangent_blocks(space, frames)
        self.input_mask = support_mask(space, frames, tangent=True)
        """Tangent coordinates the output depends on, bool ``(nv,)``."""
        self.variables = support_mask(space, frames)
        self.variables[ji.q_slice] = True
        """Configuration coordinates of the output and of the inputs, bool ``(nq,)``."""
        self._data: pin.Data | None = None

    # -- right-hand side ------------------------------------------------------------------
    @property
    def T_frame_object(self) -> pin.SE3:
        """The right-hand side ``T_frame_object`` (a copy)."""
        return pin.SE3(self._T)

    @property
    def rhs(self) -> np.ndarray:
        """The right-hand side as [x, y, z, qx, qy, qz, qw], shape ``(7,)``."""
        return pin.SE3ToXYZQUAT(self._T)

    def set_rhs(self, T_frame_object) -> None:
        if self.constant_rhs:
            raise ConstraintError(f"explicit constraint {self.name!r} has a constant right-hand side")
        self._T = _se3(T_frame_object)

    def rhs_from_configuration(self, q: np.ndarray) -> pin.SE3:
        """``T_frame_object`` read from ``q`` (returned as it is when the rhs is constant)."""
        if self.constant_rhs:
            return pin.SE3(self._T)
        q = self.space.check(q)
        data = self._own_data()
        pin.framesForwardKinematics(self.model, data, q)
        T_wo = data.oMi[self.joint.id]
        if self.frame_id is None:
            return pin.SE3(T_wo)
        return data.oMf[self.frame_id].actInv(T_wo)

    def set_rhs_from_configuration(self, q: np.ndarray) -> None:
        if self.constant_rhs:
            raise ConstraintError(f"explicit constraint {self.name!r} has a constant right-hand side")
        self._T = self.rhs_from_configuration(q)

    # -- evaluation -----------------------------------------------------------------------
    def output(self, q: np.ndarray, T_frame_object: pin.SE3 | None = None) -> np.ndarray:
        """The object's joint configuration ``g(q_in)``, shape ``(7,)``."""
        q = self.space.check(q)
        data = self._own_data()
        if self.frame_id is not None:
            pin.forwardKinematics(self.model, data, q)
            pin.updateFramePlacement(self.model, data, self.frame_id)
        return self.compute_output(data, self._T if T_frame_object is None else T_frame_object)

    def apply(self, q: np.ndarray) -> np.ndarray:
        """A copy of ``q`` with the output coordinates replaced by ``g(q_in)``."""
        out = np.array(self.space.check(q), dtype=float)
        out[self.q_slice] = self.output(out)
        return out

    # -- solver hooks ---------------------------------------------------------------------
    def compute_output(self, data: pin.Data, T: pin.SE3) -> np.ndarray:
        """The output ``g(q_in)`` for the right-hand side ``T`` (``T_frame_object``), shape
        ``(7,)``, from the placement of ``frame`` in ``data`` (``oMf``; unused when the frame
        is the world)."""
        if self.frame_id is None:
            return pin.SE3ToXYZQUAT(self._P_inv * T)
        return pin.SE3ToXYZQUAT(self._P_inv * (data.oMf[self.frame_id] * T))

    def compute_jacobian(self, q: np.ndarray, data: pin.Data, T: pin.SE3) -> np.ndarray | None:
        """``d q_out / dq`` in the space's tangent, shape ``(6, nv)``; ``None`` when the
        output is constant (the frame is the world).

        Needs ``computeJointJacobians`` and the frame placements in ``data``; ``q`` (shape
        ``(nq,)``) holds the output already."""
        if self.frame_id is None:
            return None
        J = pin.getFrameJacobian(self.model, data, self.frame_id, _LOCAL)
        V = T.inverse().action @ J  # body velocity of the object
        o = self.q_slice.start
        x, y, z, w = q[o + 3], q[o + 4], q[o + 5], q[o + 6]
        Rq = pin.Quaternion(w, x, y, z).matrix()
        Jg = np.empty((6, self.space.nv))
        Jg[:3] = Rq @ V[:3]
        Jg[3:] = V[3:]
        if self._blocks:
            to_space_tangent(Jg, q, self._blocks)
        return Jg

    def residual(self, q: np.ndarray, T_frame_object: pin.SE3 | None = None) -> np.ndarray:
        """``difference(g(q_in), q_out)``, shape ``(6,)``: 0 when satisfied."""
        q = self.space.check(q)
        return self._group.difference(self.output(q, T_frame_object), q[self.q_slice])

    def compute_residual(self, q: np.ndarray, data: pin.Data, T: pin.SE3) -> np.ndarray:
        """:meth:`residual` for the right-hand side ``T``, shape ``(6,)``, with the frame
        placements of ``q`` already in ``data``."""
        return self._group.difference(self.compute_output(data, T), q[self.q_slice])

    def error(self, q: np.ndarray, T_frame_object: pin.SE3 | None = None) -> float:
        return float(np.max(np.abs(self.residual(q, T_frame_object))))

    def is_satisfied(self, q: np.ndarray, tol: float = DEFAULT_TOLERANCE) -> bool:
        return self.error(q) <= tol

    def implicit(self) -> ImplicitConstraint:
        """The same constraint in implicit form: the relative transformation from
        ``frame * T_frame_object`` to the object's joint frame equals zero (6 rows).

        The implicit form has a constant right-hand side equal to zero whatever
        ``constant_rhs`` (the current ``T_frame_object`` is built into the function).
        """
        joint_frame = self.joint.name
        if not self.model.existFrame(joint_frame):
            raise ConstraintError(f"no frame named after joint {joint_frame!r}")
        f = RelativeTransformation(self.space, self.frame, joint_frame, offset1=self._T,
                                   name=f"implicit {self.name}")
        return ImplicitConstraint(f, name=f"implicit {self.name}")

    def _own_data(self) -> pin.Data:
        if self._data is None:
            self._data = self.space.scratch_data()
        return self._data

    def __repr__(self) -> str:
        return f"ExplicitPose({self.name!r})"
