"""Newton-Raphson projection onto numerical constraints: step schedules, priority levels,
joint bounds and explicit substitution."""

from foliation.solver.newton import (
    LineSearch,
    ProjectionResult,
    ProjectionStatus,
    PseudoInverse,
    RightHandSide,
    Solver,
    SolverOptions,
)

__all__ = ["Solver", "SolverOptions", "LineSearch", "PseudoInverse", "ProjectionStatus",
           "ProjectionResult", "RightHandSide"]
