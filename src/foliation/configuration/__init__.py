"""The configuration space as a Lie group: integrate, difference, interpolate, distance,
bounds and sampling."""

from foliation.configuration.space import (
    COORDINATE_SUFFIXES,
    JOINT_TYPES,
    ConfigurationSpace,
    JointInfo,
    TangentBlock,
    joint_group,
    reach_weights,
    tangent_blocks,
    to_space_tangent,
)

__all__ = ["ConfigurationSpace", "JointInfo", "JOINT_TYPES", "COORDINATE_SUFFIXES", "TangentBlock",
           "joint_group", "tangent_blocks", "to_space_tangent", "reach_weights"]
