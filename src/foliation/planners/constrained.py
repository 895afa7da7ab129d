"""Motion planning on a constraint manifold (lecture, *Projecting path on constraint*).

A constrained problem projects every sample onto the constraints and replaces straight
paths by their projections: :meth:`ConstrainedPlanningProblem.direct_path` projects the
straight path with a path projector (keeping the continuous prefix), then validates the
projected path. With certified validation, the straight pieces between the projected
interpolation points are certified collision free (as HPP does): the path that is
guaranteed is the piecewise-straight path through those points, which satisfies the
constraints at each point and approximately (to second order in the projector step) in
between.

With the default progressive projector and certified validation, projection and
validation are interleaved: each straight piece between consecutive projected points is
certified as soon as the march accepts it, and the march stops at the first invalid
piece. The result is the same as projecting the whole path and then validating it, but a
path that collides early is not projected to its end (in random planners most direct
paths collide: projecting them whole spent most of the planning time).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from foliation.constraints.explicit import ExplicitPose
from foliation.constraints.implicit import ImplicitConstraint
from foliation.errors import PlanningError
from foliation.paths.constrained import ConstrainedPath
from foliation.paths.path import PathVector
from foliation.paths.projectors import ProgressiveProjector
from foliation.planners.motion import Motion, straight_pieces
from foliation.planners.problem import PlanningProblem
from foliation.solver.newton import Solver, SolverOptions

__all__ = ["ConstrainedPlanningProblem", "constrained_problem"]


class ConstrainedPlanningProblem(PlanningProblem):
    """A :class:`PlanningProblem` whose configurations and paths satisfy constraints: its
    motion (:class:`~foliation.planners.motion.Motion`) has the constraints as path
    constraints, projects every path and certifies each projected piece as soon as the
    progressive projector accepts it.

    Args:
        solver: Newton solver holding the constraints (right-hand sides constant).
        projector: path projector using ``solver`` (default: progressive, step 0.05).

    The other arguments are those of :class:`PlanningProblem`.
    """

    def __init__(self, robot, space, checker, validator, q_init, q_goals, *, solver: Solver,
                 projector=None, name: str = "problem", goal_sets=()):
        motion = Motion(space, checker, validator, solver=solver,
                        projector=projector or ProgressiveProjector(solver, 0.05),
                        interleave=True, name=name)
        super().__init__(robot, space, checker, validator, q_init, q_goals, name=name, motion=motion,
                         sampler=self._sample_projected, goal_sets=goal_sets)
        self.solver = solver
        self.projector = motion.projector

    def _sample_projected(self, rng: np.random.Generator):
        res = self.solver.solve(self.space.random(rng))
        return res.q if res.success else None

    def straighten(self, path, knot_step: float = 0.01) -> PathVector:
        """``path`` as straight pieces, the form path files store and ``foliation check``
        certifies: each constrained piece re-projected every ``knot_step`` of parameter,
        or its own interpolation points where that is not valid
        (:func:`~foliation.planners.motion.straight_pieces`)."""
        space = self.space
        out = PathVector(space)

        def flat(p):
            if isinstance(p, PathVector):
                for x in p.paths:
                    yield from flat(x)
            else:
                yield p

        for p in flat(path):
            segs = straight_pieces(space, self.validator, [p], knot_step).paths \
                if isinstance(p, ConstrainedPath) else [p]
            for sg in segs:
                out.append(sg)
        return out

    def check_queries(self) -> None:
        super().check_queries()

        def satisfied(what, q):
            e = self.solver.error(q)
            if e > self.solver.options.error_threshold:
                raise PlanningError(f"{what} does not satisfy the constraints (residual {e:.3g})")
        self._check_query(satisfied)


def constrained_problem(robot, space, checker, validator, q_init, q_goals,
                        constraints: Sequence[ImplicitConstraint | ExplicitPose],
                        solver_options: SolverOptions | None = None, projector_step: float = 0.05,
                        name: str = "problem", goal_sets=()) -> ConstrainedPlanningProblem:
    """A constrained planning problem from a list of constraints (constant right-hand sides)."""
    imp = [c for c in constraints if isinstance(c, ImplicitConstraint)]
    exp = [c for c in constraints if isinstance(c, ExplicitPose)]
    solver = Solver(space, imp, explicit=exp, options=solver_options)
    return ConstrainedPlanningProblem(robot, space, checker, validator, q_init, q_goals,
                                      solver=solver, projector=ProgressiveProjector(solver, projector_step),
                                      name=name, goal_sets=goal_sets)
