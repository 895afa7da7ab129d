"""Motion planning on a constraint manifold (lecture, *Projecting path on constraint*).

A constrained problem projects every sample onto the constraints and replaces straight
paths by their projections: :meth:`ConstrainedPlanningProblem.direct_path` projects the
straight path with a path projector (keeping the continuous prefix), then validates the
projected path. With certified validation, the straight pieces between the projected
interpolation points are certified collision free (as HPP does): the path that is
guaranteed is the piecewise-straight path through those points, which satisfies the
constraints at each point and approximately (to second order in the projector step) in
between.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.implicit import ImplicitConstraint
from foliation.errors import PlanningError
from foliation.paths.path import StraightPath
from foliation.paths.projectors import ProgressiveProjector
from foliation.planners.problem import DirectPathResult, PlanningProblem
from foliation.solver.newton import Solver, SolverOptions
from foliation.validation.result import FailureReason, ValidationFailure

__all__ = ["ConstrainedPlanningProblem", "constrained_problem"]


class ConstrainedPlanningProblem(PlanningProblem):
    """A :class:`PlanningProblem` whose configurations and paths satisfy constraints.

    Args:
        solver: Newton solver holding the constraints (right-hand sides constant).
        projector: path projector using ``solver`` (default: progressive, step 0.05).
        Other arguments as :class:`PlanningProblem`.
    """

    def __init__(self, *args, solver: Solver, projector=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.solver = solver
        self.projector = projector or ProgressiveProjector(solver, 0.05)
        self._sampler = self._sample_projected

    def _sample_projected(self, rng: np.random.Generator):
        res = self.solver.solve(self.space.random(rng))
        return res.q if res.success else None

    def steer(self, q0, q1):
        """The projection of the straight path (its continuous prefix)."""
        return self.projector.project(StraightPath(self.space, q0, q1)).path

    def direct_path(self, q0, q1, max_length: float = float("inf")) -> DirectPathResult:
        inner = StraightPath(self.space, q0, q1)
        if inner.length > max_length:
            inner = inner.extract(0.0, max_length)
        proj = self.projector.project(inner)
        if proj.path is None:
            f = ValidationFailure(FailureReason.PROJECTION, 0.0, np.array(q0), None,
                                  "the start does not satisfy the constraints")
            empty = StraightPath(self.space, q0, q0)
            return DirectPathResult(False, empty, empty, f)
        res = self.validator.validate(proj.path)
        if not res.valid:
            return DirectPathResult(False, proj.path, res.prefix, res.failure)
        if not proj.complete:
            f = ValidationFailure(FailureReason.PROJECTION, proj.path.length, proj.path.end, None,
                                  f"path projection stopped ({proj.status.value})")
            return DirectPathResult(False, proj.path, proj.path, f)
        return DirectPathResult(True, proj.path, proj.path, None)

    def check_queries(self) -> None:
        super().check_queries()
        for what, q in [("initial configuration", self.q_init)] + [
                (f"goal configuration {i}", g) for i, g in enumerate(self.q_goals)]:
            e = self.solver.error(q)
            if e > self.solver.options.error_threshold:
                raise PlanningError(f"{what} does not satisfy the constraints (residual {e:.3g})")


def constrained_problem(robot, space, checker, validator, q_init, q_goals,
                        constraints: Sequence[ImplicitConstraint | ExplicitPose],
                        solver_options: SolverOptions | None = None, projector_step: float = 0.05,
                        name: str = "problem") -> ConstrainedPlanningProblem:
    """A constrained planning problem from a list of constraints (constant right-hand sides)."""
    imp = [c for c in constraints if isinstance(c, ImplicitConstraint)]
    exp = [c for c in constraints if isinstance(c, ExplicitPose)]
    solver = Solver(space, imp, explicit=exp, options=solver_options)
    return ConstrainedPlanningProblem(robot, space, checker, validator, q_init, q_goals,
                                      solver=solver, projector=ProgressiveProjector(solver, projector_step),
                                      name=name)
