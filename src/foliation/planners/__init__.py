"""Motion planning: the problem and planner bases, the motion on a leaf, roadmap,
nearest neighbours, RRT family, step-by-step primitives."""

from foliation.planners.motion import DirectPathResult, Motion
from foliation.planners.planner import Planner
from foliation.planners.problem import PlanningProblem, Problem, QueryError
from foliation.planners.result import (
    PlannerOptions,
    PlanningResult,
    PlanningStats,
    Progress,
    Status,
)
from foliation.planners.roadmap import Edge, Roadmap
from foliation.planners.rrt import PLANNERS, PRM, BiRRT, DiffusingRRT, make_planner

__all__ = [
    "Problem", "PlanningProblem", "QueryError", "Motion", "DirectPathResult", "PlannerOptions",
    "PlanningResult", "PlanningStats", "Progress", "Status", "Roadmap", "Edge", "Planner", "BiRRT",
    "DiffusingRRT", "PRM", "PLANNERS", "make_planner",
]
