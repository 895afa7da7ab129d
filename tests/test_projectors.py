"""Constrained paths and path projectors (continuity of projected paths)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from foliation.collision.checker import CollisionChecker
from foliation.configuration import ConfigurationSpace
from foliation.constraints import (
    ComparisonType,
    ExplicitPose,
    FunctionFromCallables,
    ImplicitConstraint,
    Transformation,
)
from foliation.paths.constrained import ConstrainedPath
from foliation.paths.path import PathVector, StraightPath
from foliation.paths.projectors import (
    DichotomyProjector,
    GlobalProjector,
    PathProjectionStatus,
    ProgressiveProjector,
)
from foliation.solver import Solver
from foliation.validation.validators import CertifiedValidator

from conftest import plane_space

PROJECTORS = [ProgressiveProjector, DichotomyProjector, GlobalProjector]
BALL = "pokeball/root_joint"
WRIST = "ur5/wrist_3_joint"
GRASP = pin.XYZQUATToSE3(np.array([0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]))


@pytest.fixture(scope="module")
def plane() -> ConfigurationSpace:
    """C = R^2 from two prismatic joints."""
    return plane_space()


def solver_of(space, value, jacobian, name):
    f = FunctionFromCallables(space, value, jacobian, 1, name)
    return Solver(space, [ImplicitConstraint(f)])


def y2(space):
    return solver_of(space, lambda q: np.array([q[1] ** 2 - 1]), lambda q: np.array([[0.0, 2 * q[1]]]),
                     "y^2-1")


def circle(space):
    return solver_of(space, lambda q: np.array([q @ q - 1]), lambda q: np.array([2 * q]), "circle")


@pytest.mark.parametrize("projector", PROJECTORS)
def test_lecture_discontinuity_is_caught(plane, projector):
    """f(x, y) = y^2 - 1: the straight path (0, -1) -> (0, 1) has no continuous projection;
    the prefix returned stays on the branch y = -1."""
    solver = y2(plane)
    path = StraightPath(plane, np.array([0.0, -1.0]), np.array([0.0, 1.0]))
    res = projector(solver, step=0.05).project(path)
    assert not res.complete
    assert res.status in (PathProjectionStatus.DISCONTINUITY, PathProjectionStatus.PROJECTION_FAILED)
    assert res.fraction < 0.51
    p = res.path
    assert p is not None and p.length <= 1.0 + 1e-9
    t, q = p.knots()
    assert np.all(np.abs(q[:, 1] + 1) < 1e-3)
    for s in np.linspace(0, p.length, 41):
        assert abs(p(s)[1] + 1) < 1e-3
    assert abs(p.end[1] + 1) < 1e-3


@pytest.mark.parametrize("projector", PROJECTORS)
def test_circle_is_projected_continuously(plane, projector):
    solver = circle(plane)
    path = StraightPath(plane, np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    res = projector(solver, step=0.05).project(path)
    assert res.complete and res.fraction == 1.0
    t, q = res.path.knots()
    assert t[0] == 0 and abs(t[-1] - res.path.length) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1, atol=1e-4)
    gaps = np.linalg.norm(np.diff(q, axis=0), axis=1)
    assert gaps.max() <= 2 * 0.05
    for s in np.linspace(0, res.path.length, 23):
        assert abs(np.linalg.norm(res.path(s)) - 1) < 1e-4
    np.testing.assert_allclose(res.path.end, [0, 1], atol=1e-4)


@pytest.mark.parametrize("projector", PROJECTORS)
def test_start_not_satisfied(plane, projector):
    path = StraightPath(plane, np.array([0.5, 0.0]), np.array([0.0, 1.0]))
    res = projector(circle(plane)).project(path)
    assert res.status is PathProjectionStatus.START_NOT_SATISFIED and res.path is None


@pytest.mark.parametrize("projector", PROJECTORS)
def test_path_vector_is_projected_piecewise(plane, projector):
    solver = circle(plane)
    a, b, c = np.array([1.0, 0]), np.array([0.8, 0.6]), np.array([0.0, 1.0])
    pv = PathVector(plane, [StraightPath(plane, a, b), StraightPath(plane, b, c)])
    res = projector(solver).project(pv)
    assert res.complete and isinstance(res.path, PathVector) and len(res.path) == 2


def test_constrained_path_extract_and_knots(plane):
    solver = circle(plane)
    inner = StraightPath(plane, np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    p = DichotomyProjector(solver, 0.05).project(inner).path
    assert isinstance(p, ConstrainedPath)
    sub = p.extract(0.3, 1.0)
    np.testing.assert_allclose(sub.initial, p(0.3), atol=1e-9)
    np.testing.assert_allclose(sub.end, p(1.0), atol=1e-9)
    ts, qs = sub.knots()
    assert ts[0] == 0 and abs(ts[-1] - 0.7) < 1e-12
    rev = p.reversed()
    np.testing.assert_allclose(rev.initial, p.end, atol=1e-9)
    np.testing.assert_allclose(rev(0.2), p(p.length - 0.2), atol=1e-6)
    tr, _ = rev.knots()
    assert np.all(np.diff(tr) >= 0)
    lazy = ConstrainedPath(inner, solver, knot_step=0.1)
    t, q = lazy.knots()
    assert len(t) == 16
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1, atol=1e-4)


def test_transfer_path_with_implicit_grasp_is_certified(ur5_pokeball):
    """A transfer path (implicit grasp) projected by each projector; the certified
    validator certifies it piecewise through its knots."""
    space = ConfigurationSpace(ur5_pokeball.model)
    space.set_bounds(BALL, [-0.4, 0.4, -0.4, 0.4, -0.1, 2])
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    solver = Solver(space, [grasp.implicit()])
    checker = CollisionChecker(ur5_pokeball)
    validator = CertifiedValidator(ur5_pokeball, space, checker)
    arm = np.array([0.86, -1.45, -2.88, -3.04, 1.97, 2.59])
    q0 = grasp.apply(np.r_[arm, np.zeros(6), 1.0])
    q1 = grasp.apply(np.r_[arm + [0.4, 0.2, -0.2, 0.2, 0.2, 0.3], np.zeros(6), 1.0])
    assert space.within_bounds(q0) and space.within_bounds(q1)
    for projector in PROJECTORS:
        res = projector(solver, step=0.05).project(StraightPath(space, q0, q1))
        assert res.complete, projector
        t, q = res.path.knots()
        for x in q:
            assert grasp.is_satisfied(x, 2e-4)
        for s in np.linspace(0, res.path.length, 15):
            assert grasp.is_satisfied(res.path(s), 2e-4)
        v = validator.validate(res.path)  # certified piecewise through the knots
        assert 0 <= v.valid_until <= res.path.length + 1e-9


def test_straight_piece_that_keeps_the_constrained_coordinates_is_exact(ur5_pokeball):
    """A resting ball's placement depends on the ball's coordinates only: a straight path
    that moves the arm alone satisfies it everywhere and is kept without projections
    (its end snapped onto the start's ball coordinates when they differ by rounding);
    a path that moves the ball is projected."""
    space = ConfigurationSpace(ur5_pokeball.model)
    rest = Transformation(space, "pokeball/base_link", mask=(False, False, True, True, True, False))
    solver = Solver(space, [ImplicitConstraint(rest, ComparisonType.EQUALITY, constant_rhs=False)])
    assert set(np.nonzero(solver.variables)[0]) == set(range(6, 13))
    q0 = np.r_[0.2, -1.2, 1.0, 0.3, 0.1, 0.0, 0.3, 0.0, 0.025, 0, 0, 0, 1]
    q1 = q0.copy()
    q1[:6] += [0.5, -0.3, 0.2, 0.4, -0.6, 1.0]
    q1[6] += 1e-12  # below UNMOVED_TOLERANCE
    for projector in PROJECTORS:
        res = projector(solver, step=0.05).project(StraightPath(space, q0, q1))
        assert res.complete and res.projections == 0, projector
        p = res.path
        assert isinstance(p, ConstrainedPath) and p.exact
        np.testing.assert_array_equal(p.end[6:], q0[6:])
        np.testing.assert_array_equal(p.end[:6], q1[:6])
        for t in np.linspace(0, p.length, 7):
            np.testing.assert_array_equal(p(t)[6:], q0[6:])
            np.testing.assert_allclose(p(t), p.inner(t))
        sub = p.extract(0.1, 0.4)
        assert sub.exact and sub.length == pytest.approx(0.3)
        moved = q1.copy()
        moved[6] += 0.1  # the ball moves: projected as usual
        res2 = projector(solver, step=0.05).project(StraightPath(space, q0, moved))
        assert res2.projections > 0 and not getattr(res2.path, "exact", False)
    # unknown dependencies (a function of callables): never taken as unmoved
    f = FunctionFromCallables(space, lambda q: np.array([q[6] - 0.3]),
                              lambda q: np.eye(1, space.nv, 6), 1, "x")
    s2 = Solver(space, [ImplicitConstraint(f)])
    assert s2.variables.all()
    assert ProgressiveProjector(s2, 0.05).project(StraightPath(space, q0, q1)).projections > 0


def test_constrained_path_ends_are_its_knots_up_to_rounding(plane):
    """A start on the constraints only within the solver's tolerance stays the path's
    start for parameters within rounding of 0 (a path vector's local parameters are
    differences of sums), and so does the end: extracting up to the end ends there."""
    solver = circle(plane)
    q0 = np.array([1.0 + 5e-7, 0.0])
    q1 = np.array([0.0, 1.0])
    inner = StraightPath(plane, q0, q1)
    L = inner.length
    p = ConstrainedPath(inner, solver, knots=(np.array([0.0, L]), np.array([q0, q1])))
    np.testing.assert_array_equal(p(L * 1e-14), q0)
    np.testing.assert_array_equal(p(L * (1 - 1e-14)), q1)
    assert solver.is_satisfied(p(0.1)) and not solver.is_satisfied(inner(0.1))  # inside: projected
    v = PathVector(plane, [StraightPath(plane, np.array([1.0 + 5e-7, -0.3]), q0), p])
    np.testing.assert_array_equal(v.extract(0.1, v.length).end, q1)


@pytest.mark.parametrize("step", [0.05, 0.5])
def test_progressive_check_is_interleaved_with_the_march(plane, step):
    """A check sees, in order, the straight pieces between the verified projected points
    (split where a coarse step leaves the chords off the circle), and the path is the one
    projected without a check; refusing a piece stops the march there."""
    solver = circle(plane)
    q0, q1 = np.array([1.0, 0.0]), np.array([-0.6, 0.8])
    pj = ProgressiveProjector(solver, step=step)
    plain = pj.project_between(q0, q1)
    assert plain.complete
    seen = []
    checked = pj.project_between(q0, q1, check=lambda piece, t0: seen.append((t0, piece)))
    assert checked.complete and checked.rejection is None
    tk, qk = plain.path.knots()
    tc, qc = checked.path.knots()
    np.testing.assert_array_equal(tk, tc)
    np.testing.assert_array_equal(qk, qc)
    if step == 0.5:  # the chords of the march needed splitting
        assert len(tk) > int(np.ceil(checked.path.length / step)) + 1
    assert [t0 for t0, _ in seen] == list(tk[:-1])
    for (t0, piece), a, b, t1 in zip(seen, qk[:-1], qk[1:], tk[1:]):
        np.testing.assert_array_equal(piece.q0, a)
        np.testing.assert_array_equal(piece.q1, b)
        assert piece.length == pytest.approx(t1 - t0, abs=1e-12)
    calls = []

    def refuse_third(piece, t0):
        calls.append(t0)
        return "refused" if len(calls) == 3 else None

    res = pj.project_between(q0, q1, check=refuse_third)
    assert res.status is PathProjectionStatus.REJECTED and res.rejection == "refused"
    tr, qr = res.path.knots()
    np.testing.assert_array_equal(tr, tk[:4])
    np.testing.assert_array_equal(qr, qk[:4])
    assert res.path.length == pytest.approx(tk[3])
    assert res.projections < plain.projections


@pytest.mark.parametrize("projector", PROJECTORS)
def test_project_with_a_check_sees_the_pieces_of_the_projected_path(plane, projector):
    """Every projector gives the check the straight pieces between the points of the
    path it returns, parameters in the projected path (a path vector: offsets add up)."""
    solver = circle(plane)
    a, b, c = np.array([1.0, 0.0]), np.array([0.6, 0.8]), np.array([-0.6, 0.8])
    path = PathVector(plane, [StraightPath(plane, a, b), StraightPath(plane, b, c)])
    pj = projector(solver, step=0.1)
    plain = pj.project(path)
    seen = []
    checked = pj.project(path, check=lambda piece, t0: seen.append((t0, piece)))
    assert plain.complete and checked.complete
    starts = []
    offset = 0.0
    for p in plain.path.paths:
        tk, qk = p.knots()
        starts += [offset + t for t in tk[:-1]]
        offset += p.length
    assert [t0 for t0, _ in seen] == pytest.approx(starts, abs=1e-12)
    assert seen[-1][0] + seen[-1][1].length == pytest.approx(plain.path.length, abs=1e-9)
    res = pj.project(path, check=lambda piece, t0: "far" if t0 > 0.5 * plain.path.length else None)
    assert res.status is PathProjectionStatus.REJECTED and res.rejection == "far"
    assert res.path.length < plain.path.length
