"""Configuration and path validation: discretized and certified continuous."""

from foliation.validation.result import FailureReason, PathValidationResult, ValidationFailure
from foliation.validation.settings import VALIDATION_METHODS, ValidationSettings
from foliation.validation.validators import (
    CertifiedValidator,
    DiscretizedValidator,
    PathValidator,
    validate_configuration,
)

__all__ = [
    "FailureReason", "PathValidationResult", "ValidationFailure", "PathValidator",
    "DiscretizedValidator", "CertifiedValidator", "validate_configuration",
    "ValidationSettings", "VALIDATION_METHODS",
]
