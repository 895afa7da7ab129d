"""foliation: manipulation planning on constraint graphs, with pinocchio and coal.

The package reads bottom to top like the lecture it implements: the composite robot
(:mod:`foliation.model`), its configuration space (:mod:`foliation.configuration`),
collision checking (:mod:`foliation.collision`), constraints and their Newton projection
(:mod:`foliation.constraints`, :mod:`foliation.solver`), paths (:mod:`foliation.paths`)
and their validation (:mod:`foliation.validation`), motion planners
(:mod:`foliation.planners`), manipulation planning (:mod:`foliation.manipulation`), path
optimization (:mod:`foliation.optimization`), and problem files
(:mod:`foliation.problems`).

The names a user needs are here, loaded on first use (``import foliation`` itself loads
neither pinocchio nor an optional extra)::

    import foliation as fo
    problem = fo.load_problem(fo.resolve_problem("grasp-ball")).build()
    result = problem.make_planner(None, fo.PlannerOptions(time_limit=30)).solve(fo.rng(1))
"""

from __future__ import annotations

import importlib

from foliation.errors import FoliationError

__version__ = "0.1.0"

_LAZY = {
    "CompositeRobot": "foliation.model.composite",
    "ModelSpec": "foliation.model.composite",
    "ConfigurationSpace": "foliation.configuration.space",
    "CollisionChecker": "foliation.collision.checker",
    "RelativeTransformation": "foliation.constraints.functions",
    "Transformation": "foliation.constraints.functions",
    "LockedJoint": "foliation.constraints.functions",
    "ImplicitConstraint": "foliation.constraints.implicit",
    "ComparisonType": "foliation.constraints.implicit",
    "ExplicitPose": "foliation.constraints.explicit",
    "Solver": "foliation.solver.newton",
    "SolverOptions": "foliation.solver.newton",
    "StraightPath": "foliation.paths.path",
    "PathVector": "foliation.paths.path",
    "CertifiedValidator": "foliation.validation.validators",
    "DiscretizedValidator": "foliation.validation.validators",
    "ValidationSettings": "foliation.validation.settings",
    "Roadmap": "foliation.planners.roadmap",
    "Problem": "foliation.planners.problem",
    "PlanningProblem": "foliation.planners.problem",
    "Motion": "foliation.planners.motion",
    "PlannerOptions": "foliation.planners.result",
    "make_planner": "foliation.planners.rrt",
    "ConstraintGraph": "foliation.manipulation.graph",
    "MotionSettings": "foliation.manipulation.graph",
    "GraphMotions": "foliation.manipulation.motions",
    "GraphFactory": "foliation.manipulation.factory",
    "ManipulationProblem": "foliation.manipulation.planner",
    "ManipulationRRT": "foliation.manipulation.planner",
    "solution": "foliation.optimization.solution",
    "OptimizationOptions": "foliation.optimization.solution",
    "solve_ik": "foliation.ik",
    "PoseTarget": "foliation.ik",
    "IKResult": "foliation.ik",
    "ConstraintGoal": "foliation.goals",
    "GoalSet": "foliation.goals",
    "load_problem": "foliation.problems.problem",
    "resolve_problem": "foliation.problems.problem",
    "dump_problem": "foliation.problems.problem",
    "ProblemFileError": "foliation.errors",
    "check_path": "foliation.problems.check",
    "read_path_file": "foliation.problems.pathfile",
    "Viewer": "foliation.viewer",
}
"""Top-level name -> the module that defines it (imported on first use)."""

__all__ = ["FoliationError", "__version__", "rng", *_LAZY]


def rng(seed: int | None = None):
    """``numpy.random.default_rng(seed)``: the only source of randomness of a run."""
    import numpy as np

    return np.random.default_rng(seed)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'foliation' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
