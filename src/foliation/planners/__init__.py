"""Random motion planning: roadmap, nearest neighbours, RRT family, step-by-step
primitives."""

from foliation.planners.problem import DirectPathResult, PlanningProblem
from foliation.planners.result import (
    PlannerOptions,
    PlanningResult,
    PlanningStats,
    Progress,
    Status,
)
from foliation.planners.roadmap import Edge, Roadmap
from foliation.planners.rrt import PLANNERS, PRM, BiRRT, DiffusingRRT, Planner, make_planner

__all__ = [
    "PlanningProblem", "DirectPathResult", "PlannerOptions", "PlanningResult", "PlanningStats",
    "Progress", "Status", "Roadmap", "Edge", "Planner", "BiRRT", "DiffusingRRT", "PRM",
    "PLANNERS", "make_planner",
]
