"""Numerical constraints: differentiable functions with Jacobians, implicit constraints
(comparison types, constant or parameterizable right-hand sides) and explicit constraints
(object poses substituted by the solver)."""

from foliation.constraints import explicit as _explicit
from foliation.constraints import functions as _functions
from foliation.constraints import implicit as _implicit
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

__all__ = [*_functions.__all__, *_implicit.__all__, *_explicit.__all__]
