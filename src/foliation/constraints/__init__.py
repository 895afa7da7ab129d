"""Numerical constraints: differentiable functions with Jacobians, implicit constraints
(comparison types, constant or parameterizable right-hand sides) and explicit constraints
(object poses substituted by the solver)."""

from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.functions import (
    ConstraintError,
    DifferentiableFunction,
    FunctionFromCallables,
    LockedJoint,
    Orientation,
    Position,
    RelativeOrientation,
    RelativePosition,
    RelativeTransformation,
    Transformation,
    carrying_joints,
    frame_id,
    support_mask,
    support_tangent_blocks,
)
from foliation.constraints.implicit import DEFAULT_TOLERANCE, ComparisonType, ImplicitConstraint

__all__ = [
    "ConstraintError", "DifferentiableFunction", "RelativeTransformation", "Transformation",
    "RelativePosition", "Position", "RelativeOrientation", "Orientation", "LockedJoint",
    "FunctionFromCallables", "frame_id", "carrying_joints", "support_mask", "support_tangent_blocks",
    "ComparisonType", "ImplicitConstraint", "DEFAULT_TOLERANCE", "ExplicitPose",
]
