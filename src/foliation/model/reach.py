"""How far the bodies carried by each joint are from that joint.

For a joint ``j`` and a collision geometry ``g`` carried by ``j`` (``j`` is the joint of
``g`` or one of its ancestors), ``reach[j, g]`` is an upper bound, valid in every
configuration, of the distance from the origin of joint ``j`` to any point of ``g``:

    reach[j, g] = sum over joints i strictly below j down to g's joint of
                  (|translation of i's placement in its parent| + travel of i if prismatic)
                  + |centre of g's bounding sphere in its joint frame| + its radius

Norms of sums are bounded by sums of norms, and rotations keep norms, so the bound holds
whatever the joint values. It is used twice: as the weight of a rotational degree of
freedom in the configuration-space distance (how far bodies move per radian), and as the
lever arm in the velocity bounds of certified path validation.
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
    """Maximum displacement of a joint's child frame along its own translation."""
    j = model.joints[joint]
    name = j.shortname()
    if "Prismatic" in name or name.startswith("JointModelP"):
        lo = model.lowerPositionLimit[j.idx_q]
        hi = model.upperPositionLimit[j.idx_q]
        return float(max(abs(lo), abs(hi)))
    if name in ("JointModelFreeFlyer", "JointModelPlanar", "JointModelTranslation"):
        return float("inf")
    return 0.0


def geometry_reach(model: pin.Model, geometry_model: pin.GeometryModel) -> np.ndarray:
    """Matrix ``(njoints, ngeoms)`` of reach bounds in metres (0 where not carried).

    Row 0 (the world) is always 0.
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
            r = r + float(np.linalg.norm(model.jointPlacements[j].translation)) + _travel(model, j)
            j = model.parents[j]
    return out
