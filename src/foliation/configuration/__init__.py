"""The configuration space as a Lie group: integrate, difference, interpolate, distance,
bounds and sampling."""

from foliation.configuration.space import (
    JOINT_TYPES,
    ConfigurationSpace,
    JointInfo,
    reach_weights,
)

__all__ = ["ConfigurationSpace", "JointInfo", "JOINT_TYPES", "reach_weights"]
