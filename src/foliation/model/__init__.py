"""The composite robot: pinocchio kinematics and coal geometry of several models."""

from foliation.model.composite import CollisionPair, CompositeRobot, ModelSpec
from foliation.model.reach import geometry_reach

__all__ = ["CompositeRobot", "ModelSpec", "CollisionPair", "geometry_reach"]
