"""The motion of the robot on one leaf: HPP's Edge with its steering method and path
validation, OMPL's ``MotionValidator::checkMotion(s1, s2, lastValid)``.

A :class:`Motion` owns everything that makes and checks a path between two
configurations of one leaf: the Newton solver of its path constraints (none for plain
motion planning), the solver of its targets, the path projector, the collision checker
(with its collision semantics: the pairs checked) and the path validator. Every planner
moves through motions only:

* a plain planning problem is one motion with no constraints (straight paths, validated);
* a constrained planning problem is one motion with constant path constraints;
* each transition of a constraint graph is one motion, whose leaf is the right-hand side
  of its parameterizable constraints through the path's start.

>>> res = motion.direct_path(q0, q1)        # doctest: +SKIP
>>> res.valid, res.prefix.length, res.failure  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np

from foliation.collision.checker import CollisionChecker
from foliation.configuration.space import ConfigurationSpace
from foliation.paths.path import Path, PathVector, StraightPath
from foliation.validation.result import FailureReason, PathValidationResult, ValidationFailure
from foliation.validation.validators import CertifiedValidator, PathValidator, validate_configuration

if TYPE_CHECKING:  # constraints, solver and projectors load with the first constrained motion
    from foliation.paths.projectors import PathProjectionResult, PathProjector
    from foliation.solver.newton import ProjectionResult, Solver

__all__ = ["Motion", "DirectPathResult", "straight_pieces"]


@dataclass(frozen=True)
class DirectPathResult:
    """Result of :meth:`Motion.direct_path`.

    Attributes:
        valid: whether the whole path is valid.
        path: the full path (steered, and projected when the motion has constraints).
        prefix: its valid part (the whole path when ``valid``).
        failure: first failure along the path, or ``None``.
    """

    valid: bool
    path: Path
    prefix: Path
    failure: ValidationFailure | None


def straight_pieces(space: ConfigurationSpace, validator: PathValidator | None, pieces,
                    knot_step: float = 0.01) -> PathVector:
    """``pieces`` (consecutive paths) as straight pieces, the form path files store and
    ``foliation check`` certifies.

    A constrained piece is re-projected every ``knot_step`` of its parameter (its ends kept);
    the straight pieces between those configurations are validated again with
    ``validator`` and, if that fails for any of ``pieces``, the pieces' own (coarser,
    already validated) interpolation points are kept for all of them (``validator`` None:
    the re-projected pieces are kept unvalidated). Other pieces become
    the straight piece between their ends. The result satisfies the constraints at its
    knots, and is verified between them by the path projectors
    (:mod:`foliation.paths.sampling`).
    """
    from foliation.paths.constrained import ConstrainedPath

    coarse: list[np.ndarray] = []
    fine: list[np.ndarray] = []
    for p in pieces:
        qk: np.ndarray | list[np.ndarray]
        qf: list[np.ndarray]
        if isinstance(p, ConstrainedPath):
            _, qk = p.knots()
            L = p.length
            n = max(int(np.ceil(L / knot_step)), 1)
            qf = [p(L * i / n) for i in range(n + 1)]
            qf[0], qf[-1] = qk[0], qk[-1]
        else:
            qk = [p.initial, p.end]
            qf = qk
        coarse.extend(qk if not coarse else qk[1:])
        fine.extend(qf if not fine else qf[1:])

    def straight(qs):
        return PathVector(space, [StraightPath(space, a, b) for a, b in pairwise(qs)
                                  if space.distance(a, b) > 0] or [StraightPath(space, qs[0], qs[-1])])

    path = straight(fine)
    if validator is not None and not validator.validate(path).valid:
        path = straight(coarse)
    return path


class Motion:
    """How the robot moves on one leaf (see the module docstring).

    Args:
        space: the configuration space.
        checker: the collision checker of the motion (its pairs are the collision
            semantics); owned by the motion, not thread-safe.
        validator: the path validator using ``checker``.
        solver: Newton solver of the path constraints (``None``: no constraints).
        target_solver: solver of the targets (:meth:`generate_target`); default
            ``solver``.
        projector: path projector of ``solver`` (default: progressive, step 0.05).
        steer: the path between two configurations before projection (default:
            straight).
        interleave: with a progressive projector and certified validation, certify each
            projected piece as soon as the march accepts it and stop at the first
            invalid one (the same result as projecting, then validating, without
            projecting the part after a collision).
        name: for reports (a transition's name).
    """

    def __init__(self, space: ConfigurationSpace, checker: CollisionChecker, validator: PathValidator,
                 solver: Solver | None = None, target_solver: Solver | None = None,
                 projector: PathProjector | None = None,
                 steer: Callable[[np.ndarray, np.ndarray], Path] | None = None,
                 interleave: bool = False, name: str = "motion"):
        self.space = space
        self.checker = checker
        self.validator = validator
        self.solver = solver
        self.target_solver = target_solver if target_solver is not None else solver
        self.interleave = False
        if solver is not None:
            from foliation.paths.projectors import ProgressiveProjector

            if projector is None:
                projector = ProgressiveProjector(solver, 0.05)
            self.interleave = bool(interleave) and type(projector) is ProgressiveProjector and isinstance(
                validator, CertifiedValidator)
        self.projector = projector
        self._steer = steer
        self.name = name

    def __repr__(self) -> str:
        return f"Motion({self.name!r}, {'constrained' if self.solver is not None else 'free'})"

    # -- leaves and targets ---------------------------------------------------------------
    def leaf(self, q: np.ndarray):
        """The right-hand side of the path constraints through ``q`` (the leaf ``q`` lies
        on), parsed for the solver; ``None`` without constraints."""
        if self.solver is None:
            return None
        return self.solver.leaf(q)

    def generate_target(self, q_near: np.ndarray, q_rand: np.ndarray) -> ProjectionResult:
        """A configuration near ``q_rand`` that satisfies the target constraints on
        ``q_near``'s leaf (Newton from ``q_rand``)."""
        ts = self.target_solver
        if ts is None:
            raise ValueError(f"motion {self.name!r} has no constraints to generate targets with")
        return ts.solve(q_rand, ts.leaf(q_near))

    def same_leaf(self, q0: np.ndarray, q1: np.ndarray, tol: float | None = None) -> bool:
        """Whether ``q0`` and ``q1`` lie on the same leaf: both satisfy the path
        constraints with the right-hand side through ``q0`` (within ``tol``, default the
        solver's ``error_threshold``)."""
        s = self.solver
        if s is None:
            return True
        tol = s.options.error_threshold if tol is None else tol
        r0 = self.leaf(q0)
        return s.error(q0, r0) <= tol and s.error(q1, r0) <= tol

    # -- paths ----------------------------------------------------------------------------
    def steer(self, q0: np.ndarray, q1: np.ndarray) -> Path | None:
        """The path from ``q0`` to ``q1`` before validation: straight (or the motion's
        steering function), projected onto the leaf of ``q0`` when constrained (its
        continuous prefix; ``None`` when ``q0`` does not satisfy the constraints)."""
        if self.solver is not None:
            return self.project(StraightPath(self.space, q0, q1), self.leaf(q0)).path
        return self._steer(q0, q1) if self._steer is not None else StraightPath(self.space, q0, q1)

    def project(self, path: Path, rhs=None) -> PathProjectionResult:
        """Project ``path`` onto the leaf of its start (or ``rhs``): its continuous
        prefix, with checked knots."""
        if self.projector is None:
            raise ValueError(f"motion {self.name!r} has no constraints to project onto")
        return self.projector.project(path, self.leaf(path.initial) if rhs is None else rhs)

    def validate(self, path: Path) -> PathValidationResult:
        """Validate ``path`` (bounds and collisions with this motion's pairs)."""
        return self.validator.validate(path)

    def validate_configuration(self, q: np.ndarray) -> ValidationFailure | None:
        """``None`` if ``q`` is within bounds and free of collisions of this motion's pairs."""
        return validate_configuration(self.space, self.checker, q)

    def direct_path(self, q0: np.ndarray, q1: np.ndarray, max_length: float = float("inf")
                    ) -> DirectPathResult:
        """Steer from ``q0`` towards ``q1`` (at most ``max_length`` of the unprojected
        path), project onto ``q0``'s leaf and validate: the path, its valid prefix and the
        first failure (``PROJECTION`` where the projection stops)."""
        if self.solver is None:
            path = self.steer(q0, q1)
            assert path is not None  # unconstrained: the straight path or the steering function's
            if path.length > max_length:
                path = path.extract(0.0, max_length)
            res = self.validator.validate(path)
            return DirectPathResult(res.valid, path, res.prefix, res.failure)
        inner = StraightPath(self.space, q0, q1)
        if inner.length > max_length:
            inner = inner.extract(0.0, max_length)
        if self.interleave:
            return self._project_and_validate(inner.q0, inner.q1)
        proj = self.project(inner, self.leaf(q0))
        if proj.path is None:
            f = ValidationFailure(FailureReason.PROJECTION, 0.0, np.array(q0), None,
                                  f"the start does not satisfy the constraints ({proj.status.value})")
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

    def path_between(self, q0: np.ndarray, q1: np.ndarray, max_gap: float = 1e-3) -> Path | None:
        """The valid path from ``q0`` to exactly ``q1`` on their common leaf, or None.

        The projected path ends at the projection of ``q1``, which can differ from ``q1``
        by the solver's tolerance (an object's pose recomputed by an explicit constraint);
        a gap up to ``max_gap`` is closed by a straight piece, validated with this motion's
        collision semantics, so that consecutive paths meet exactly.
        """
        res = self.direct_path(q0, q1)
        if not res.valid:
            return None
        path = res.prefix
        if self.space.distance(path.end, q1) > 0.0:
            gap = StraightPath(self.space, path.end, q1)
            if gap.length > max_gap or not self.validator.validate(gap).valid:
                return None
            path = PathVector(self.space, [path, gap])
        return path

    def _project_and_validate(self, q0, q1) -> DirectPathResult:
        """The progressive projector's march from ``q0`` towards ``q1``, certifying each
        accepted straight piece at once (see ``interleave``)."""
        space = self.space

        def check(piece, t0):
            v = self.validator.validate(piece)
            if v.valid:
                return None
            f = v.failure
            assert f is not None  # an invalid result has its failure
            return ValidationFailure(f.reason, t0 + f.t, f.q, f.collision, f.message), t0 + v.prefix.length

        from foliation.paths.projectors import ProgressiveProjector

        projector = self.projector
        assert isinstance(projector, ProgressiveProjector)  # interleave is set for no other
        proj = projector.project_between(q0, q1, self.leaf(q0), check)
        if proj.path is None:
            f = ValidationFailure(FailureReason.PROJECTION, 0.0, np.array(q0), None,
                                  "the start does not satisfy the constraints")
            empty = StraightPath(space, q0, q0)
            return DirectPathResult(False, empty, empty, f)
        path = proj.path
        if proj.rejection is not None:
            failure, valid_until = proj.rejection
            return DirectPathResult(False, path, path.extract(0.0, valid_until), failure)
        if not proj.complete:
            f = ValidationFailure(FailureReason.PROJECTION, path.length, path.end, None,
                                  f"path projection stopped ({proj.status.value})")
            return DirectPathResult(False, path, path, f)
        return DirectPathResult(True, path, path, None)
