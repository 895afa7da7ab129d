"""Manipulation planning: the constraint graph (states, transitions, leaves) and the
Manipulation RRT that explores it."""

from foliation.manipulation.graph import (
    ConstraintGraph,
    GraphError,
    State,
    StateMembershipError,
    Transition,
    TransitionPathResult,
    TransitionStats,
)
from foliation.manipulation.planner import (
    ManipulationProblem,
    ManipulationResult,
    ManipulationRRT,
    SolutionSegment,
    solution_segments,
)

__all__ = [
    "ConstraintGraph", "GraphError", "State", "StateMembershipError", "Transition",
    "TransitionPathResult", "TransitionStats", "ManipulationProblem", "ManipulationResult",
    "ManipulationRRT", "SolutionSegment", "solution_segments",
]
