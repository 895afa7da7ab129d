"""Constraints derived from grippers, handles and contact surfaces (HPP's handles and
contact surfaces, lecture: *Constraint graph*).

**Grasp** of handle ``h`` by gripper ``g``: the rows ``h.mask`` of the pose of the handle
frame in the gripper frame are zero,

.. math:: M = (T_{world,link_g} T_{link_g,g})^{-1}\\, T_{world,link_h} T_{link_h,h},
   \\qquad \\mathrm{rows}_{mask}(u(M), r(M)) = 0

(``u``: translation, ``r``: rotation coordinates of
:class:`~foliation.constraints.RelativeTransformation`). Its **complement** (rows
``h.mask_complement``) is parameterizable: along a transfer the object keeps the pose it
has in the gripper on the free rows. With a full mask on an object whose root joint is a
free-flyer, the grasp is the explicit constraint ``T_world_object = T_world_link_g
T_link_g,g T_link_h,h^-1 ...`` (:class:`~foliation.constraints.ExplicitPose`, the
*hold*): the solver computes the object's pose, and there is no complement.

**Pregrasp**: the same rows with the gripper backed off along its x axis (the handle's
approaching direction) by ``shift = g.clearance + h.clearance``: ``M = Translation(shift d)``.

**Placement** of an object's contact polygon ``C`` on a support polygon ``S`` (HPP's
convex shape contact, simplified): let ``F_S`` be the support polygon's frame (origin at
its centroid, z its outward normal) and ``F_C`` the object polygon's frame (origin at its
centroid, z *against* its outward normal). With ``M = F_S^-1 F_C``:

* ``z, rx, ry`` rows of ``M`` are zero (equality): ``C`` lies on the plane of ``S``, faces
  it, free to slide and turn in the plane (the rotation rows are the swing about z);
* the centroid of ``C`` is inside ``S``: one inequality row per edge of ``S``,
  ``n_i . (p - v_i) <= -margin`` (``p``: the x, y rows of ``M``; ``n_i``: the edge's
  outward normal in the plane; ``v_i``: its first vertex). Only the centroid is tested,
  not the whole polygon;
* the complement, rows ``x, y, rz`` (the twist about z), parameterizable: a leaf is one
  stable pose.

A **contact gap** ``g`` lifts ``F_S`` along its normal (``M = (F_S T_z(g))^-1 F_C``): the
object rests ``g`` above its support polygon (HPP's placement margin). A support polygon
drawn on its collision surface then never touches the resting object, and the legs that
lift it off or put it down start clear of the support; a support whose collision geometry
rises more than ``g`` above its polygon still collides, and is reported.

**Preplacement**: the placement rows with ``F_S`` lifted along its normal by a distance
(default 0.05 m) above the resting pose. An object without contact surface keeps its pose when released: its
placement is empty and its complement is the parameterizable locked root joint.

When the support is fixed in the world and the object polygon's normal is along the
z axis of its root free-flyer joint, the rows are written on the joint frame itself
(``M' = F_{J,C} M F_{J,C}^{-1}``, a planar motion exactly when ``M`` is): the constraint
graph then substitutes a resting object's pose explicitly along its leaves.

Which placement pair: one polygon of the object on one polygon of a support. Objects
with several polygons facing several supports are not handled here (give their
placement as constraints instead).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace
from foliation.constraints import (
    ComparisonType,
    ExplicitPose,
    ImplicitConstraint,
    LockedJoint,
    RelativeTransformation,
)
from foliation.constraints.functions import DifferentiableFunction
from foliation.errors import FoliationError
from foliation.model.semantics import ContactSurface, Gripper, Handle

__all__ = ["GraspConstraints", "PlacementConstraints", "PolygonInclusion", "grasp_constraints",
           "contact_placement", "locked_placement", "user_placement", "root_freeflyer",
           "DerivedConstraintError", "PLACEMENT_MASK", "PLACEMENT_COMPLEMENT_MASK"]

Constraint = ImplicitConstraint | ExplicitPose

PLACEMENT_MASK = (False, False, True, True, True, False)
"""Rows ``z, rx, ry``: on the plane, facing it."""
PLACEMENT_COMPLEMENT_MASK = (True, True, False, False, False, True)
"""Rows ``x, y, rz``: where on the plane, and the yaw."""


class DerivedConstraintError(FoliationError, ValueError):
    """A grasp or placement cannot be derived (contact pair ambiguous, frames unknown...)."""


@dataclass(frozen=True)
class GraspConstraints:
    """The constraints of one (gripper, handle) pair.

    Attributes:
        gripper, handle: the pair.
        grasp: the grasp, constant right-hand side (explicit hold for a full mask on a
            free-flying object, else implicit rows ``handle.mask``).
        complement: rows ``handle.mask_complement``, parameterizable (``None`` if empty).
        pregrasp: the grasp rows with the gripper backed off by ``shift`` (constant).
        shift: the pregrasp distance (m).
    """

    gripper: Gripper
    handle: Handle
    grasp: Constraint
    complement: ImplicitConstraint | None
    pregrasp: ImplicitConstraint
    shift: float

    @property
    def hold(self) -> tuple[Constraint, ...]:
        """Grasp and complement together: the object rigidly held."""
        return (self.grasp,) if self.complement is None else (self.grasp, self.complement)

    @property
    def explicit(self) -> bool:
        return isinstance(self.grasp, ExplicitPose)


@dataclass(frozen=True)
class PlacementConstraints:
    """How an object rests when no gripper holds it.

    Attributes:
        object: model name of the object.
        placement: constant constraints of a resting object (state constraints).
        complement: parameterizable constraints (transition constraints): with them a
            leaf is one resting pose.
        preplacement: constant constraints of the object just above its placement
            (empty: no preplacement waypoint).
    """

    object: str
    placement: tuple[Constraint, ...] = ()
    complement: tuple[Constraint, ...] = ()
    preplacement: tuple[Constraint, ...] = ()
    support: tuple[str, ...] = ()
    """Models the object rests on (their security margins with it are dropped while it
    rests, see :mod:`foliation.collision.margins`)."""


def root_freeflyer(space: ConfigurationSpace, frame: str):
    """The joint info of the free-flyer root joint that carries ``frame`` directly
    (``None`` if the frame's parent joint is not a root free-flyer)."""
    model = space.model
    if not model.existFrame(frame):
        return None
    jid = int(model.frames[model.getFrameId(frame)].parentJoint)
    if jid == 0 or int(model.parents[jid]) != 0:
        return None
    ji = next((j for j in space.joints if j.id == jid), None)
    return ji if ji is not None and ji.is_root_freeflyer else None


def _check_frame(space, name: str, what: str):
    if not space.model.existFrame(name):
        from foliation.errors import UnknownNameError
        raise DerivedConstraintError(f"{what}: " + str(UnknownNameError(
            "link", name, [f.name for f in space.model.frames])))


def grasp_constraints(space: ConfigurationSpace, gripper: Gripper, handle: Handle,
                      shift: float | None = None, explicit: bool | str = "auto") -> GraspConstraints:
    """Grasp, complement and pregrasp of ``handle`` by ``gripper``.

    Args:
        space: configuration space.
        gripper, handle: the pair (links are frame names of ``space.model``).
        shift: pregrasp distance (default ``gripper.clearance + handle.clearance``).
        explicit: ``"auto"``: explicit hold when the mask is full and the handle's link
            is carried by a root free-flyer; ``False``: always implicit.

    Names: ``"{gripper} grasps {handle}"``, ``"... /complement"``, ``"{gripper}
    pregrasps {handle}"``.
    """
    _check_frame(space, gripper.link, f"gripper {gripper.name!r}")
    _check_frame(space, handle.link, f"handle {handle.name!r}")
    name = f"{gripper.name} grasps {handle.name}"
    shift = gripper.clearance + handle.clearance if shift is None else float(shift)
    T_lg, T_lh = gripper.position, handle.position
    ji = root_freeflyer(space, handle.link)
    model = space.model
    if explicit not in (True, False, "auto"):
        raise DerivedConstraintError(f"explicit must be True, False or 'auto', got {explicit!r}")
    can = ji is not None and handle.full_mask
    if explicit is True and not can:
        raise DerivedConstraintError(f"{name}: an explicit grasp needs a full mask on an object "
                                     "whose root joint is a free-flyer")
    if can and explicit in (True, "auto"):
        T_jl = model.frames[model.getFrameId(handle.link)].placement
        T_gj = T_lg * T_lh.inverse() * T_jl.inverse()   # T_link_g,joint of the object
        grasp: Constraint = ExplicitPose(space, ji.name, gripper.link, T_gj, constant_rhs=True, name=name)
    else:
        f = RelativeTransformation(space, gripper.link, handle.link, T_lg, T_lh, handle.mask, name=name)
        grasp = ImplicitConstraint(f, ComparisonType.EQUAL_TO_ZERO, name=name)
    complement = None
    mask_complement = handle.mask_complement
    assert mask_complement is not None  # a handle computes it when not given
    if any(mask_complement):
        cname = f"{name}/complement"
        f = RelativeTransformation(space, gripper.link, handle.link, T_lg, T_lh,
                                   mask_complement, name=cname)
        complement = ImplicitConstraint(f, ComparisonType.EQUALITY, constant_rhs=False, name=cname)
    pname = f"{gripper.name} pregrasps {handle.name}"
    d = np.asarray(handle.approaching_direction)
    T_back = T_lg * pin.SE3(np.eye(3), shift * d)
    f = RelativeTransformation(space, gripper.link, handle.link, T_back, T_lh, handle.mask, name=pname)
    pregrasp = ImplicitConstraint(f, ComparisonType.EQUAL_TO_ZERO, name=pname)
    return GraspConstraints(gripper, handle, grasp, complement, pregrasp, shift)


class PolygonInclusion(DifferentiableFunction):
    """Signed distances of a point of frame 2 to the edges of a convex polygon of frame 1.

    ``f_i(q) = n_i . (p(q) - v_i) + margin``, one row per edge, where ``p`` is the
    (x, y) position of ``frame2 * offset2`` in ``frame1 * offset1`` and ``v_i``, ``n_i``
    are the first vertex and the outward unit normal of edge ``i`` (vertices counter
    clockwise about z). Inside the polygon, at least ``margin`` from every edge, when
    every row is ``<= 0`` (use :class:`~foliation.constraints.ComparisonType` ``INFERIOR``).

    Args:
        space: configuration space.
        frame1, frame2, offset1, offset2: as for
            :class:`~foliation.constraints.RelativeTransformation`.
        polygon: vertices in the plane of ``frame1 * offset1``, shape ``(k, 2)``,
            counter clockwise.
        margin: distance (m) kept from the edges.
    """

    def __init__(self, space: ConfigurationSpace, frame1: str | None, frame2: str | None,
                 offset1, offset2, polygon: np.ndarray, margin: float = 0.0, name: str | None = None):
        P = np.asarray(polygon, dtype=float)
        if P.ndim != 2 or P.shape[1] != 2 or len(P) < 3:
            raise DerivedConstraintError(f"a polygon is (k >= 3, 2) vertices, got shape {P.shape}")
        self._xy = RelativeTransformation(space, frame1, frame2, offset1, offset2,
                                          (True, True, False, False, False, False))
        E = np.roll(P, -1, axis=0) - P
        E2 = np.roll(E, -1, axis=0)
        if (E[:, 0] * E2[:, 1] - E[:, 1] * E2[:, 0]).min() < -1e-12:
            raise DerivedConstraintError("polygon vertices must be convex and counter clockwise")
        N = np.column_stack([E[:, 1], -E[:, 0]])
        N /= np.linalg.norm(N, axis=1)[:, None]
        self.normals = N
        self.offsets = np.einsum("ij,ij->i", N, P) - float(margin)
        self.polygon = P.copy()
        super().__init__(space, len(P), name or f"{self._xy.name} in polygon")
        self.variables = self._xy.variables.copy()
        self._p = np.empty(2)
        self._J = np.zeros((2, space.nv))

    def compute_value(self, q, data, out):
        self._xy.compute_value(q, data, self._p)
        np.subtract(self.normals @ self._p, self.offsets, out=out)

    def compute_value_jacobian(self, q, data, out, jac):
        self._xy.compute_value_jacobian(q, data, self._p, self._J)
        np.subtract(self.normals @ self._p, self.offsets, out=out)
        np.matmul(self.normals, self._J, out=jac)


def _link_is_fixed(space, frame: str) -> bool:
    model = space.model
    return int(model.frames[model.getFrameId(frame)].parentJoint) == 0


def contact_placement(space: ConfigurationSpace, contact: ContactSurface, support: ContactSurface,
                      polygon: int = 0, support_polygon: int = 0,
                      preplacement_distance: float | None = 0.05, margin: float = 0.0,
                      name: str | None = None, gap: float = 0.0) -> PlacementConstraints:
    """Placement, complement and preplacement of polygon ``polygon`` of ``contact`` (on
    an object) on polygon ``support_polygon`` of ``support`` (see the module docstring).

    Args:
        preplacement_distance: lift of the preplacement (m); ``None``: no preplacement.
        margin: distance (m) the object polygon's centroid keeps from the support edges.
        name: base name (default ``"{contact} on {support}"``).
        gap: height (m) of the object polygon above the support polygon when it rests
            (the preplacement is ``preplacement_distance`` above that).

    Names: ``NAME`` (plane rows), ``NAME/inside`` (inequalities), ``NAME/complement``,
    ``NAME/preplacement``.
    """
    _check_frame(space, contact.link, f"contact {contact.name!r}")
    _check_frame(space, support.link, f"contact {support.name!r}")
    model = space.model
    name = name or f"{contact.name} on {support.name}"
    obj = root_freeflyer(space, contact.link)
    if obj is None:
        raise DerivedConstraintError(f"{name}: the link {contact.link!r} of contact {contact.name!r} "
                                     "is not carried by a free-flyer root joint")
    T_lC = contact.frame(polygon, inward=True)
    T_mS = support.frame(support_polygon)
    # the support polygon in its own frame (2D, counter clockwise about its normal)
    V = support.vertices(support_polygon)
    P = np.array([T_mS.actInv(v)[:2] for v in V])
    f1: str | None = support.link
    T1 = T_mS
    if _link_is_fixed(space, support.link):
        data = model.createData()
        pin.framesForwardKinematics(model, data, space.neutral())
        T1 = data.oMf[model.getFrameId(support.link)] * T_mS
        f1 = None
    T_JC = model.frames[model.getFrameId(contact.link)].placement * T_lC
    on_joint = f1 is None and abs(abs(T_JC.rotation[2, 2]) - 1.0) < 1e-9
    lift = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.0]))

    def rows(mask, up: float, cname: str, comparison, constant: bool):
        lift.translation = np.array([0.0, 0.0, up])
        if on_joint:
            f = RelativeTransformation(space, None, obj.name, T1 * lift * T_JC.inverse(), None, mask,
                                       name=cname)
        else:
            f = RelativeTransformation(space, f1, contact.link, T1 * lift, T_lC, mask, name=cname)
        return ImplicitConstraint(f, comparison, constant_rhs=constant, name=cname)

    if not (np.isfinite(gap) and gap >= 0):
        raise DerivedConstraintError(f"{name}: the contact gap must be a finite number >= 0, got {gap}")
    plane = rows(PLACEMENT_MASK, gap, name, ComparisonType.EQUAL_TO_ZERO, True)
    comp = rows(PLACEMENT_COMPLEMENT_MASK, gap, f"{name}/complement", ComparisonType.EQUALITY, False)
    iname = f"{name}/inside"
    inside = ImplicitConstraint(PolygonInclusion(space, f1, contact.link, T1, T_lC, P, margin, iname),
                                ComparisonType.INFERIOR, name=iname)
    pre: tuple[Constraint, ...] = ()
    if preplacement_distance is not None:
        if not preplacement_distance > 0:
            raise DerivedConstraintError(f"{name}: preplacement distance must be > 0, "
                                         f"got {preplacement_distance}")
        pre = (rows(PLACEMENT_MASK, gap + float(preplacement_distance), f"{name}/preplacement",
                    ComparisonType.EQUAL_TO_ZERO, True), inside)
    return PlacementConstraints(contact.model or obj.name.split("/")[0], (plane, inside), (comp,), pre,
                                support=(support.model,) if support.model else ())


def locked_placement(space: ConfigurationSpace, obj: str, joint: str | None = None) -> PlacementConstraints:
    """An object without contact surface: kept where it is released (its root joint
    locked, parameterizable right-hand side); no placement, no preplacement."""
    joint = joint or f"{obj}/root_joint"
    name = f"{obj} locked"
    c = ImplicitConstraint(LockedJoint(space, joint, name=name), ComparisonType.EQUALITY,
                           constant_rhs=False, name=name)
    return PlacementConstraints(obj, (), (c,), ())


def user_placement(obj: str, placement: Sequence[Constraint] = (), complement: Sequence[Constraint] = (),
                   preplacement: Sequence[Constraint] = (), support: Sequence[str] = ()
                   ) -> PlacementConstraints:
    """A placement given as constraints (placement and preplacement constant, complement
    parameterizable); checked. ``support``: the models the object rests on."""
    for c in list(placement) + list(preplacement):
        if isinstance(c, ImplicitConstraint) and not c.constant_rhs:
            raise DerivedConstraintError(f"placement of {obj!r}: {c.name!r} must have a constant "
                                         "right-hand side")
    for c in complement:
        if getattr(c, "constant_rhs", True):
            raise DerivedConstraintError(f"placement complement of {obj!r}: {c.name!r} must be "
                                         "parameterizable (constant_rhs: false)")
    return PlacementConstraints(obj, tuple(placement), tuple(complement), tuple(preplacement),
                                tuple(support))
