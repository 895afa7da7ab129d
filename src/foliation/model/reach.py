"""How far the bodies carried by each joint are from that joint.

For a joint ``j`` and a collision geometry ``g`` carried by ``j`` (``j`` is the joint of
``g`` or one of its ancestors), ``reach[j, g]`` is an upper bound of the distance from the
origin of joint ``j`` to any point of ``g``:

    reach[j, g] = sum over joints i strictly below j down to g's joint of
                  (|translation of i's placement in its parent| + travel of i)
                  + |centre of g's bounding sphere in its joint frame| + its radius

Norms of sums are bounded by sums of norms, and rotations keep norms, so the bound holds
whatever the joint values, given the travel of each translating joint ``i`` (its largest
translation). It is used twice: as the weight of a rotational degree of freedom in the
configuration-space distance (how far bodies move per radian; travel from the URDF
limits), and as the lever arm in the velocity bounds of certified path validation, which
takes the fixed part only and bounds each travel along the path it validates
(:meth:`foliation.validation.CertifiedValidator.velocity_bounds`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["geometry_reach", "ancestors"]


def ancestors(model: pin.Model, joint: int) -> list[int]:
    """Joints from ``joint`` up to (excluding) the world, child first."""
    out = []
    while joint > 0:
        out.append(joint)
        joint = model.parents[joint]
    return out


def _travel(model: pin.Model, joint: int) -> float:
    """Largest displacement of a joint's child frame along its own translation, from the
    URDF limits (infinite for free-flyers and planar joints)."""
    j = model.joints[joint]
    name = j.shortname()
    if "Prismatic" in name or (name.startswith("JointModelP") and name != "JointModelPlanar"):
        lo = model.lowerPositionLimit[j.idx_q]
        hi = model.upperPositionLimit[j.idx_q]
        return float(max(abs(lo), abs(hi)))
    if name in ("JointModelFreeFlyer", "JointModelPlanar", "JointModelTranslation"):
        return float("inf")
    return 0.0


def geometry_reach(model: pin.Model, geometry_model: pin.GeometryModel, travel: bool = True) -> np.ndarray:
    """Matrix ``(njoints, ngeoms)`` of reach bounds in metres (0 where not carried).

    Row 0 (the world) is always 0.

    Args:
        travel: add the travel of translating joints from the URDF limits (infinite for
            free-flyers and planar joints), as the distance weights do. Without it the
            matrix holds the fixed part only (joint offsets and bounding spheres), and
            the caller bounds the translations itself: certified validation takes them
            from the ends of each straight path, which holds whatever the limits.
    """
    out = np.zeros((model.njoints, geometry_model.ngeoms))
    for g, go in enumerate(geometry_model.geometryObjects):
        geom = go.geometry
        geom.computeLocalAABB()
        centre = go.placement.act(np.asarray(geom.aabb_center, dtype=float))
        r = float(np.linalg.norm(centre) + geom.aabb_radius)
        j = int(go.parentJoint)
        while j > 0:
            out[j, g] = r
            # move to the parent joint's frame: add this joint's offset (and travel)
            r = r + float(np.linalg.norm(model.jointPlacements[j].translation))
            if travel:
                r += _travel(model, j)
            j = model.parents[j]
    return out
