"""Manipulation planning: the constraint graph (states, transitions, leaves), the motions
along its transitions, and the Manipulation RRT that explores it."""

from foliation.manipulation.graph import (
    Chain,
    ConstraintGraph,
    GraphError,
    MotionSettings,
    State,
    StateMembershipError,
    Transition,
)
from foliation.manipulation.motions import GraphMotions
from foliation.manipulation.planner import (
    ManipulationProblem,
    ManipulationResult,
    ManipulationRRT,
    SolutionSegment,
    TransitionStats,
    solution_segments,
)

__all__ = [
    "ConstraintGraph", "GraphError", "State", "StateMembershipError", "Transition", "Chain",
    "MotionSettings", "GraphMotions", "TransitionStats", "ManipulationProblem", "ManipulationResult",
    "ManipulationRRT", "SolutionSegment", "solution_segments",
]
