"""How paths are validated: one settings object, turned into a validator in one place."""

from __future__ import annotations

import math
from dataclasses import dataclass

from foliation.collision.checker import CollisionChecker
from foliation.configuration.space import ConfigurationSpace
from foliation.model.composite import CompositeRobot
from foliation.validation.validators import CertifiedValidator, DiscretizedValidator, PathValidator

__all__ = ["VALIDATION_METHODS", "ValidationSettings"]

VALIDATION_METHODS = ("certified", "discretized")


@dataclass(frozen=True)
class ValidationSettings:
    """Path validation of a problem (the ``validation`` section of a problem file)."""

    method: str = "certified"
    """``certified`` (continuous, proven collision free on straight paths) or
    ``discretized`` (configurations every ``step``)."""
    step: float = 0.05
    """Discretization step (path parameter) of ``discretized``."""
    min_clearance: float = 1e-4
    """Distance (m) under which certified validation refuses a path."""

    def __post_init__(self):
        if self.method not in VALIDATION_METHODS:
            raise ValueError(f"validation method must be one of {', '.join(VALIDATION_METHODS)}, "
                             f"got {self.method!r}")
        if not (math.isfinite(self.step) and self.step > 0):
            raise ValueError(f"validation step must be a finite number > 0, got {self.step}")
        if not (math.isfinite(self.min_clearance) and self.min_clearance > 0):
            raise ValueError(f"min_clearance must be a finite number > 0, got {self.min_clearance}")

    def validator(self, robot: CompositeRobot, space: ConfigurationSpace,
                  checker: CollisionChecker) -> PathValidator:
        """The path validator these settings describe, checking with ``checker``."""
        if self.method == "certified":
            return CertifiedValidator(robot, space, checker, min_clearance=self.min_clearance)
        return DiscretizedValidator(space, checker, self.step)
