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
    frame_id,
)
from foliation.constraints.implicit import DEFAULT_TOLERANCE, ComparisonType, ImplicitConstraint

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
    "ComparisonType",
    "ImplicitConstraint",
    "DEFAULT_TOLERANCE",
    "ExplicitPose",
]
