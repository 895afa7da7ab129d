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
from foliation.paths.path import PathVector, StraightPath
from foliation.paths.projectors import PathProjectionStatus, ProgressiveProjector
from foliation.planners.problem import DirectPathResult, PlanningProblem
from foliation.solver.newton import Solver, SolverOptions
from foliation.validation.result import FailureReason, ValidationFailure
from foliation.validation.validators import CertifiedValidator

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
        if type(self.projector) is ProgressiveProjector and isinstance(self.validator, CertifiedValidator):
            return self._project_and_validate(inner.q0, inner.q1)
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

    def _project_and_validate(self, q0, q1) -> DirectPathResult:
        """The progressive projector's march from ``q0`` towards ``q1`` (same steps, same
        jump and collapse tests), certifying each accepted straight piece at once."""
        pj, solver, space = self.projector, self.solver, self.space
        step = pj.step
        rhs = solver._leaf_rhs(q0)
        if solver.error(q0, rhs) > solver.options.error_threshold:
            f = ValidationFailure(FailureReason.PROJECTION, 0.0, np.array(q0), None,
                                  "the start does not satisfy the constraints")
            empty = StraightPath(space, q0, q0)
            return DirectPathResult(False, empty, empty, f)
        qi = np.array(q0, dtype=float)
        d = space.distance(qi, q1)
        ts, qs, segs = [0.0], [qi], []
        status = PathProjectionStatus.COMPLETE
        failure, valid_until = None, None
        while d > 1e-12:
            last = d <= step
            target = q1 if last else space.interpolate(qi, q1, step / d)
            res = solver._solve(np.array(target, dtype=float), rhs)
            if not res.success:
                status = PathProjectionStatus.PROJECTION_FAILED
                break
            qn = res.q
            delta = space.distance(qi, qn)
            if delta > pj.max_ratio * step:
                status = PathProjectionStatus.DISCONTINUITY
                break
            dn = space.distance(qn, q1)
            if not last and d - dn < pj.collapse_ratio * step:
                status = PathProjectionStatus.DISCONTINUITY
                break
            seg = StraightPath(space, qi, qn, delta)
            v = self.validator.validate(seg)
            t0 = ts[-1]
            segs.append(seg)
            ts.append(t0 + delta)
            qs.append(qn)
            if not v.valid:
                f = v.failure
                failure = ValidationFailure(f.reason, t0 + f.t, f.q, f.collision, f.message)
                valid_until = t0 + v.prefix.length
                break
            qi, d = qn, dn
            if last:
                break
        inner = PathVector(space, segs) if segs else StraightPath(space, q0, q0, 0.0)
        path = ConstrainedPath(inner, solver, rhs, (np.array(ts), np.array(qs)), step)
        if failure is not None:
            return DirectPathResult(False, path, path.extract(0.0, valid_until), failure)
        if status is not PathProjectionStatus.COMPLETE:
            f = ValidationFailure(FailureReason.PROJECTION, path.length, path.end, None,
                                  f"path projection stopped ({status.value})")
            return DirectPathResult(False, path, path, f)
        return DirectPathResult(True, path, path, None)

    def straighten(self, path, knot_step: float = 0.01) -> PathVector:
        """``path`` as straight pieces, the form path files store and ``foliation check``
        certifies.

        Each constrained piece is re-projected every ``knot_step`` of parameter; its
        straight pieces between those configurations are certified again and, if that
        fails, its own (coarser, already certified) interpolation points are kept. The
        pieces satisfy the constraints at their ends and, in between, up to a second-order
        error in the spacing.
        """
        space = self.space
        out = PathVector(space)

        def flat(p):
            if isinstance(p, PathVector):
                for x in p.paths:
                    yield from flat(x)
            else:
                yield p

        def straight(qs):
            segs = [StraightPath(space, a, b) for a, b in zip(qs[:-1], qs[1:])
                    if space.distance(a, b) > 0]
            return segs or [StraightPath(space, qs[0], qs[-1])]

        for p in flat(path):
            if isinstance(p, ConstrainedPath):
                _, qk = p.knots()
                L = p.length
                n = max(int(np.ceil(L / knot_step)), 1)
                qf = [p(L * i / n) for i in range(n + 1)]
                qf[0], qf[-1] = qk[0], qk[-1]
                segs = straight(qf)
                if not self.validator.validate(PathVector(space, segs)).valid:
                    segs = straight(list(qk))
            else:
                segs = [p]
            for sg in segs:
                out.append(sg)
        return out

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
