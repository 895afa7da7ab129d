"""Newton projection: convergence, bounds, priorities, inequalities, explicit substitution."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from foliation.configuration import ConfigurationSpace
from foliation.constraints import (
    ComparisonType,
    ConstraintError,
    ExplicitPose,
    FunctionFromCallables,
    ImplicitConstraint,
    LockedJoint,
    Orientation,
    Position,
    Transformation,
)
from foliation.errors import ConfigurationError
from foliation.solver import LineSearch, ProjectionStatus, PseudoInverse, Solver, SolverOptions

from conftest import plane_space

BALL = "pokeball/root_joint"
BALL_FRAME = "pokeball/base_link"
TOOL = "ur5/tool0"
WRIST = "ur5/wrist_3_joint"
GRASP = pin.XYZQUATToSE3(np.array([0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]))
ARM = slice(0, 6)


@pytest.fixture(scope="module")
def space(ur5_pokeball) -> ConfigurationSpace:
    s = ConfigurationSpace(ur5_pokeball.model)
    s.set_bounds(BALL, [-0.4, 0.4, -0.4, 0.4, -0.1, 2])
    return s


def placement_constraints(space, x=0.3, y=0.0, yaw=0.0):
    level = ImplicitConstraint(Transformation(space, BALL_FRAME, mask=[0, 0, 1, 1, 1, 0]),
                               ComparisonType.EQUALITY, rhs=[0.025, 0, 0])
    leaf = ImplicitConstraint(Transformation(space, BALL_FRAME, mask=[1, 1, 0, 0, 0, 1]),
                              ComparisonType.EQUALITY, rhs=[x, y, yaw], constant_rhs=False)
    return level, leaf


@pytest.mark.parametrize("line_search", list(LineSearch))
def test_tool_pose_from_random_starts(space, line_search):
    rng = np.random.default_rng(10)
    tool = Transformation(space, TOOL)
    opts = SolverOptions(line_search=line_search, stop_on_error_increase=False)
    ok = 0
    n = 30
    for _ in range(n):
        qt = space.random(rng)
        T = tool.placement(qt)
        q0 = space.clamp(qt + np.concatenate([rng.uniform(-0.5, 0.5, 6), np.zeros(7)]))
        c = ImplicitConstraint(Transformation(space, TOOL, offset1=T))
        res = Solver(space, [c], options=opts).solve(q0)
        if res.success:
            ok += 1
            # independent check: the tool frame is at T
            assert tool.placement(res.q).isApprox(T, 1e-3)
            assert space.within_bounds(res.q)
            assert res.residual <= opts.error_threshold
            np.testing.assert_allclose(res.q[6:], q0[6:], atol=1e-12)  # the ball does not move
    assert ok >= 0.85 * n


def test_object_resting_on_plane(space):
    rng = np.random.default_rng(11)
    level, _ = placement_constraints(space)
    solver = Solver(space, [level])
    for _ in range(20):
        q0 = space.random(rng)
        res = solver.solve(q0)
        assert res.success, res
        assert level.is_satisfied(res.q)
        np.testing.assert_allclose(res.q[ARM], q0[ARM], atol=1e-12)
        R = pin.Quaternion(res.q[12], *res.q[9:12]).matrix()
        assert R[2, 2] > 1 - 1e-6  # level: the ball's z axis is vertical
        assert abs(res.q[8] - 0.025) < 1e-4


def test_explicit_substitution_agrees_with_implicit(space):
    rng = np.random.default_rng(12)
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    implicit = Solver(space, [grasp.implicit()])
    explicit = Solver(space, explicit=[grasp])
    for _ in range(10):
        q0 = space.random(rng)
        re = explicit.solve(q0)
        ri = implicit.solve(q0)
        if re.status is ProjectionStatus.INFEASIBLE:  # the ball is out of its bounds
            assert not space.within_bounds(re.q)
            continue
        assert re.success and re.iterations == 0
        assert grasp.implicit().is_satisfied(re.q, 1e-9)
        np.testing.assert_allclose(re.q[ARM], q0[ARM], atol=1e-12)
        assert ri.success
        assert grasp.is_satisfied(ri.q)


def test_grasp_and_placement_with_substitution(space):
    """Ball in the gripper (explicit) and on the ground at a leaf (implicit): Newton moves
    the arm only, through the chain rule of the substituted ball pose."""
    rng = np.random.default_rng(13)
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    level, leaf = placement_constraints(space, 0.3, 0.1, 0.5)
    solver = Solver(space, [level, leaf], explicit=[grasp])
    both = Solver(space, [level, leaf, grasp.implicit()])
    ok_sub = ok_imp = 0
    for _ in range(40):
        q0 = space.random(rng)
        r = solver.solve(q0)
        if r.success:
            ok_sub += 1
            for c in (level, leaf, grasp.implicit()):
                assert c.is_satisfied(r.q, 2e-4)
            assert both.is_satisfied(r.q, 2e-4)
        ri = both.solve(q0)
        if ri.success:
            ok_imp += 1
            assert grasp.is_satisfied(ri.q, 2e-4)
    assert ok_sub >= 4 and ok_imp >= 4


def test_bounds_are_respected(space):
    rng = np.random.default_rng(14)
    s = ConfigurationSpace(space.model)
    s.set_bounds(BALL, [-0.4, 0.4, -0.4, 0.4, -0.1, 2])
    s.set_bounds("ur5/shoulder_pan_joint", [-0.1, 0.1])
    pos = Position(s, TOOL)
    for _ in range(10):
        qt = s.random(rng)
        target = pos.value(qt)
        c = ImplicitConstraint(pos, ComparisonType.EQUALITY, rhs=target)
        res = Solver(s, [c]).solve(s.clamp(qt + np.r_[rng.uniform(-0.5, 0.5, 6), np.zeros(7)]))
        assert s.within_bounds(res.q)
        if res.success:
            assert c.is_satisfied(res.q)


def test_priority_levels(space):
    rng = np.random.default_rng(15)
    pos = Position(space, TOOL)
    lock = LockedJoint(space, "ur5/wrist_3_joint", [0.4])
    ok = 0
    for _ in range(10):
        qt = space.random(rng)
        qt[5] = 0.4
        c0 = ImplicitConstraint(pos, ComparisonType.EQUALITY, rhs=pos.value(qt))
        c1 = ImplicitConstraint(lock)
        solver = Solver(space, [c1, c0], priorities=[1, 0])
        res = solver.solve(space.clamp(qt + np.r_[rng.uniform(-0.3, 0.3, 6), np.zeros(7)]))
        if res.success:
            ok += 1
            assert c0.is_satisfied(res.q) and c1.is_satisfied(res.q)
    assert ok >= 8
    # conflicting lower level: the first level is still solved first
    c0 = ImplicitConstraint(Position(space, TOOL, mask=[0, 0, 1]), ComparisonType.EQUALITY, rhs=[0.4])
    c1 = ImplicitConstraint(Position(space, TOOL, mask=[0, 0, 1]), ComparisonType.EQUALITY, rhs=[0.6])
    res = Solver(space, [c0, c1], priorities=[0, 1],
                 options=SolverOptions(line_search=LineSearch.CONSTANT, max_iterations=20,
                                       stop_on_error_increase=False)).solve(space.random(rng))
    assert not res.success
    assert c0.is_satisfied(res.q, 1e-3)


def test_inequalities_active_only_when_violated(space):
    rng = np.random.default_rng(16)
    z = Position(space, TOOL, mask=[0, 0, 1])
    above = ImplicitConstraint(z, ComparisonType.SUPERIOR, rhs=[0.5])
    solver = Solver(space, [above])
    ok = 0
    for _ in range(20):
        q0 = space.random(rng)
        res = solver.solve(q0)
        if res.success:  # a folded arm at its joint limits may be a local minimum
            ok += 1
            assert z.value(res.q)[0] >= 0.5 - 1e-4
        if z.value(q0)[0] >= 0.5:
            assert res.success and res.iterations == 0
            np.testing.assert_array_equal(res.q, q0)
    assert ok >= 16
    below = ImplicitConstraint(z, ComparisonType.INFERIOR, rhs=[0.2])
    res = Solver(space, [below]).solve(space.random(rng))
    assert res.success and z.value(res.q)[0] <= 0.2 + 1e-4


def test_options_pseudo_inverse_and_failures(space):
    rng = np.random.default_rng(17)
    tool = Transformation(space, TOOL)
    qt = space.random(rng)
    c = ImplicitConstraint(Transformation(space, TOOL, offset1=tool.placement(qt)))
    q0 = qt.copy()
    q0[ARM] += 0.2
    for pi in PseudoInverse:
        res = Solver(space, [c], options=SolverOptions(pseudo_inverse=pi)).solve(q0)
        assert res.success
    # unreachable: 5 m away; an outcome, not an exception
    far = ImplicitConstraint(Position(space, TOOL), ComparisonType.EQUALITY, rhs=[5.0, 0, 0])
    for ls in LineSearch:
        res = Solver(space, [far], options=SolverOptions(line_search=ls)).solve(q0)
        assert res.status in (ProjectionStatus.MAX_ITERATIONS, ProjectionStatus.ERROR_INCREASED,
                              ProjectionStatus.INFEASIBLE, ProjectionStatus.LOCAL_MINIMUM)
        assert res.residual > 1.0


def test_rhs_handling(space):
    rng = np.random.default_rng(18)
    level, leaf = placement_constraints(space)
    grasp = ExplicitPose(space, BALL, None, constant_rhs=False)
    solver = Solver(space, [level, leaf])
    assert solver.rhs_size == 6
    q = space.random(rng)
    q[8] = 0.025
    q[9:13] = [0, 0, np.sin(0.2), np.cos(0.2)]
    r = solver.rhs_from_configuration(q)
    np.testing.assert_allclose(r, [0.025, 0, 0, q[6], q[7], 0.4], atol=1e-12)
    assert not solver.is_satisfied(q)
    solver.set_rhs(r)
    assert solver.is_satisfied(q)
    with pytest.raises(ConstraintError):
        solver.set_rhs([0.03, 0, 0, 0, 0, 0])  # changes a constant right-hand side
    with pytest.raises(ConstraintError):
        solver.solve(q, rhs=np.zeros(5))
    s2 = Solver(space, [], explicit=[grasp])
    assert s2.rhs_size == 7
    s2.set_rhs_from_configuration(q)
    assert s2.is_satisfied(q)


def test_misuse_raises(space):
    c = ImplicitConstraint(Position(space, TOOL))
    with pytest.raises(ConfigurationError):
        Solver(space, [c]).solve(np.zeros(4))
    with pytest.raises(ConstraintError):
        Solver(space, [Position(space, TOOL)])
    with pytest.raises(ConstraintError):
        Solver(space, [c], priorities=[0, 1])
    with pytest.raises(ConstraintError):
        SolverOptions(alpha=1.5)
    with pytest.raises(ConstraintError):
        SolverOptions(max_iterations=-1)
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ConstraintError, match="min_predicted_decrease"):
            SolverOptions(min_predicted_decrease=bad)
    g = ExplicitPose(space, BALL, WRIST, GRASP)
    with pytest.raises(ConstraintError):
        Solver(space, explicit=[g, g])


def test_lecture_example_point_projection():
    """C = R^2, f(x, y) = y^2 - 1: points below the x axis project to y = -1."""
    m = pin.Model()
    j = m.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    m.addJoint(j, pin.JointModelPY(), pin.SE3.Identity(), "y")
    m.lowerPositionLimit[:] = -5
    m.upperPositionLimit[:] = 5
    space = ConfigurationSpace(m)
    f = FunctionFromCallables(space, lambda q: np.array([q[1] ** 2 - 1]),
                              lambda q: np.array([[0.0, 2 * q[1]]]), 1, "y^2-1")
    solver = Solver(space, [ImplicitConstraint(f)])
    for y in (-0.9, -0.3, -1.7):
        res = solver.solve(np.array([0.2, y]))
        assert res.success and abs(res.q[1] + 1) < 1e-4 and res.q[0] == 0.2
    res = solver.solve(np.array([0.2, 0.0]))  # zero Jacobian
    assert res.status is ProjectionStatus.INFEASIBLE


def test_orientation_constraint(space):
    rng = np.random.default_rng(19)
    o = Orientation(space, TOOL, offset1=pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0, 0), np.zeros(3)))
    solver = Solver(space, [ImplicitConstraint(o)])
    ok = sum(solver.solve(space.random(rng)).success for _ in range(20))
    assert ok >= 15


def plane_model() -> ConfigurationSpace:
    return plane_space()


def circle_and_lines(space, y_line, x_line):
    """f(x, y) = (x^2 + y^2 - 1, y - y_line, x - x_line): three rows on two variables."""
    return ImplicitConstraint(FunctionFromCallables(
        space, lambda q: np.array([q[0] ** 2 + q[1] ** 2 - 1, q[1] - y_line, q[0] - x_line]),
        lambda q: np.array([[2 * q[0], 2 * q[1]], [0.0, 1.0], [1.0, 0.0]]), 3, "circle and lines"))


class CountingSolver(Solver):
    """Counts the evaluations of the constraints."""

    evaluations = 0

    def _evaluate(self, q, rhs, jacobian, frozen=None):
        self.evaluations += 1
        return super()._evaluate(q, rhs, jacobian, frozen)


@pytest.mark.parametrize("pseudo_inverse", list(PseudoInverse))
@pytest.mark.parametrize("q0", [[0.3, -0.5], [1.5, 0.2], [-2.0, 3.0], [0.1, 0.1]])
def test_local_minimum_stops_a_hopeless_start_early(q0, pseudo_inverse):
    """The unit circle, the line y = 2 and the line x = 0.3 have no common point: Newton
    goes to a local minimum of the error, more and more slowly. The predicted-decrease
    test stops there after fewer evaluations than Armijo backtracking takes to give up."""
    space = plane_model()
    c = circle_and_lines(space, 2.0, 0.3)
    early = CountingSolver(space, [c], options=SolverOptions(pseudo_inverse=pseudo_inverse))
    late = CountingSolver(space, [c], options=SolverOptions(pseudo_inverse=pseudo_inverse,
                                                            min_predicted_decrease=0.0))
    r_early, r_late = early.solve(np.array(q0)), late.solve(np.array(q0))
    assert r_early.status is ProjectionStatus.LOCAL_MINIMUM
    assert not r_late.success and r_late.status is not ProjectionStatus.LOCAL_MINIMUM
    assert r_early.iterations < r_late.iterations and early.evaluations < late.evaluations
    # it stopped near the same minimum, not at the start
    assert r_early.residual < 0.9 and abs(r_early.residual - r_late.residual) < 0.05
    np.testing.assert_allclose(r_early.q, r_late.q, atol=0.1)


@pytest.mark.parametrize("q0", [[0.3, -0.5], [1.5, 0.2], [-2.0, 3.0], [0.1, 0.1]])
def test_local_minimum_test_lets_converging_starts_converge(q0):
    """The same three rows through a common point (x, y) = (sqrt(3)/2, 1/2): every start
    converges, with the test on or off, to the same point in the same iterations."""
    space = plane_model()
    c = circle_and_lines(space, 0.5, np.sqrt(3) / 2)
    r_on = Solver(space, [c]).solve(np.array(q0))
    r_off = Solver(space, [c], options=SolverOptions(min_predicted_decrease=0.0)).solve(np.array(q0))
    assert r_on.success and r_off.success and r_on.iterations == r_off.iterations
    np.testing.assert_allclose(r_on.q, [np.sqrt(3) / 2, 0.5], atol=1e-4)
    np.testing.assert_array_equal(r_on.q, r_off.q)


def test_local_minimum_test_keeps_the_successes_of_random_starts(space):
    """Grasp-ball transition target from uniformly random arm configurations (most starts
    fail): on these starts, every one that converges without the test converges with it,
    to the same configuration, and the failures stop after fewer iterations."""
    rng = np.random.default_rng(20)
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    level, leaf = placement_constraints(space)
    constraints = [grasp.implicit(), level, leaf]
    on = Solver(space, constraints)
    off = Solver(space, constraints, options=SolverOptions(min_predicted_decrease=0.0))
    successes = stopped = 0
    its_on = its_off = 0
    for _ in range(60):
        q0 = np.r_[rng.uniform(space.lower[ARM], space.upper[ARM]), 0.3, 0.0, 0.025, 0, 0, 0, 1]
        r_on, r_off = on.solve(q0), off.solve(q0)
        if r_off.success:
            successes += 1
            assert r_on.success
            np.testing.assert_allclose(r_on.q, r_off.q, atol=1e-12)
        else:
            assert not r_on.success
            its_on += r_on.iterations
            its_off += r_off.iterations
            stopped += r_on.status is ProjectionStatus.LOCAL_MINIMUM
    assert successes >= 5 and stopped >= 20
    assert its_on < its_off


def test_stacked_jacobian_matches_the_functions(space):
    """The solver evaluates a placement and its complement together and converts the
    stacked Jacobian to the space's tangent once: rows and Jacobian equal each function's
    own, at random configurations."""
    rng = np.random.default_rng(21)
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    level, leaf = placement_constraints(space, 0.1, -0.2, 0.7)
    tool = ImplicitConstraint(Orientation(space, TOOL, mask=[1, 1, 0]))
    constraints = [grasp.implicit(), level, leaf, tool]
    solver = Solver(space, constraints)
    for _ in range(20):
        q = space.random(rng)
        e = solver._evaluate(q, solver.right_hand_side, True).copy()
        J = solver._J.copy()
        rows = 0
        for c in constraints:
            v, Jc = c.function.value_and_jacobian(q)
            np.testing.assert_allclose(e[rows:rows + c.m], c.residual(q), atol=1e-12)
            np.testing.assert_allclose(J[rows:rows + c.m], Jc, atol=1e-12)
            rows += c.m
        np.testing.assert_allclose(solver._evaluate(q, solver.right_hand_side, False), e, atol=1e-12)


def test_right_hand_side_is_a_frozen_public_value(space):
    """The leaf through q is a frozen RightHandSide that every method takes as it is:
    flattened it is rhs_from_configuration(q), parsed back it is equal, and solving or
    stepping with it gives what the flat vector gives."""
    from foliation.solver import RightHandSide

    rng = np.random.default_rng(31)
    grasp = ExplicitPose(space, BALL, WRIST, GRASP)
    level, leaf = placement_constraints(space)
    free = ExplicitPose(space, BALL, None, constant_rhs=False)
    solver = Solver(space, [level, leaf])
    q = space.random(rng)
    r = solver.leaf(q)
    assert isinstance(r, RightHandSide)
    with pytest.raises(AttributeError):
        r.zero = True
    with pytest.raises(ValueError):
        r.implicit[0] = 1.0
    flat = solver.rhs_from_configuration(q)
    np.testing.assert_array_equal(solver.flatten_rhs(r), flat)
    np.testing.assert_array_equal(solver.parse_rhs(flat).implicit, r.implicit)
    assert solver.parse_rhs(r) is r and solver.leaf(q, checked=False).implicit.tolist() == r.implicit.tolist()
    for k, (name, sl, param) in enumerate(solver.rhs_layout()[:len(solver.constraints)]):
        assert solver.rows(k) == sl and name == solver.constraints[k].name
    q0 = space.random(rng)
    a, b = solver.solve(q0, flat), solver.solve(q0, r, checked=False)
    assert a.status is b.status and a.iterations == b.iterations
    np.testing.assert_array_equal(a.q, b.q)
    s1, s2 = solver.newton_step(q0, flat), solver.newton_step(q0, r, checked=False)
    np.testing.assert_array_equal(s1[0], s2[0])
    assert s1[1] == s2[1]
    assert solver.right_hand_side is solver.parse_rhs(solver.right_hand_side)
    import copy
    import pickle
    for c in (copy.deepcopy(r), pickle.loads(pickle.dumps(r))):
        np.testing.assert_array_equal(c.implicit, r.implicit)
        assert c.zero == r.zero and not c.implicit.flags.writeable
    # explicit poses: one SE3 each, a tuple
    s = Solver(space, [], explicit=[free])
    r = s.leaf(grasp.apply(q))
    assert isinstance(r.explicit, tuple) and len(r.explicit) == 1
    np.testing.assert_allclose(s.flatten_rhs(r), s.rhs_from_configuration(grasp.apply(q)))


def test_a_function_written_outside_gets_the_fast_paths(space):
    """A user-written function implementing the public hooks (compute_value /
    compute_value_jacobian, tangent_blocks with compute_value_jacobian_model, pose_key)
    is stacked and grouped like the library's own, with the same rows and Jacobian; one
    written with the public hooks only works beside it."""
    from foliation.constraints import DifferentiableFunction, RelativeTransformation

    class Height(RelativeTransformation):
        """The ball's height: a subclass that keeps the pose protocol."""

        def __init__(self, space):
            super().__init__(space, None, BALL_FRAME, mask=[0, 0, 1, 0, 0, 0])

    class Legacy(DifferentiableFunction):
        """A user's function: the two public hooks only."""

        needs_kinematics = False

        def __init__(self, space):
            super().__init__(space, 1, "legacy")

        def compute_value(self, q, data, out):
            out[0] = q[0] ** 2

        def compute_value_jacobian(self, q, data, out, jac):
            out[0] = q[0] ** 2
            jac[:] = 0.0
            jac[0, 0] = 2 * q[0]

    rng = np.random.default_rng(32)
    level, leaf = placement_constraints(space)
    h = ImplicitConstraint(Height(space), ComparisonType.EQUALITY, rhs=[0.025])
    assert Height(space).pose_key() == level.function.pose_key()
    assert Height(space).tangent_blocks is not None
    solver = Solver(space, [h, level, leaf])
    assert solver._units is not None and len(solver._units) == 1  # one pose group
    legacy = Legacy(space)
    q = space.random(rng)
    assert legacy.value(q)[0] == q[0] ** 2 and legacy.jacobian(q)[0, 0] == 2 * q[0]
    mixed = Solver(space, [h, ImplicitConstraint(legacy, ComparisonType.EQUALITY, rhs=[0.25])])
    for s, cs in ((solver, [h, level, leaf]), (mixed, mixed.constraints)):
        e = s.residual(q)
        np.testing.assert_allclose(e, np.concatenate([c.residual(q) for c in cs]), atol=1e-12)
    res = mixed.solve(q)
    assert res.success and abs(res.q[0] ** 2 - 0.25) < 1e-4


def test_lapack_routines_are_scipys_without_importing_scipy_linalg():
    """The solver's LAPACK routines come from scipy's compiled module, loaded without
    ``scipy.linalg`` (a slow import); a later ``import scipy.linalg`` gets the same
    functions and a complete package."""
    import subprocess
    import sys

    code = ("import sys; import foliation.solver.newton as n; "
            "assert 'scipy.linalg' not in sys.modules; "
            "import scipy.linalg; from scipy.linalg import lapack; "
            "assert n._dposv is lapack.dposv and n._dgesdd is lapack.dgesdd; "
            "assert scipy.linalg._flapack.dposv is lapack.dposv; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_lapack_routines_after_scipy_linalg_are_its_own():
    from scipy.linalg import lapack

    from foliation.solver.lapack import routines

    assert routines() == (lapack.dposv, lapack.dgesdd)
