"""Static collision checking: is a configuration in collision, and which pair."""

from foliation.collision.checker import CollisionChecker, CollisionReport

__all__ = ["CollisionChecker", "CollisionReport"]
