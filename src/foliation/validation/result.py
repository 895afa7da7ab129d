"""Outcomes of configuration and path validation."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from foliation.collision.checker import CollisionReport
from foliation.paths.path import Path

__all__ = ["FailureReason", "ValidationFailure", "PathValidationResult"]


class FailureReason(enum.Enum):
    """Why a configuration or path is invalid."""

    COLLISION = "collision"
    """Two bodies intersect."""
    BOUNDS = "bounds"
    """A coordinate is outside its joint bounds."""
    CLEARANCE = "clearance"
    """Certified validation: two bodies are closer than the validator's ``min_clearance``,
    so no interval of positive length can be certified there."""
    PROJECTION = "projection"
    """A constrained path could not be projected continuously."""


@dataclass(frozen=True)
class ValidationFailure:
    """The first failure found along a path (or in a configuration).

    Attributes:
        reason: what failed.
        t: path parameter of the failing configuration (0 for a configuration).
        q: the failing configuration, shape ``(nq,)``.
        collision: the colliding pair, for ``COLLISION`` and ``CLEARANCE``.
        message: human-readable description.
    """

    reason: FailureReason
    t: float
    q: np.ndarray
    collision: CollisionReport | None
    message: str

    def __str__(self) -> str:
        return self.message


@dataclass(frozen=True)
class PathValidationResult:
    """Result of validating a path.

    Attributes:
        valid: whether the whole path is valid.
        valid_until: parameter up to which the path is valid (``path.length`` if valid).
        prefix: the valid part ``path.extract(0, valid_until)``.
        failure: the first failure, ``None`` if valid.
        collision_calls: collision checks made.
    """

    valid: bool
    valid_until: float
    prefix: Path
    failure: ValidationFailure | None
    collision_calls: int
