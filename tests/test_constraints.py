"""Differentiable functions, implicit and explicit constraints."""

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
    RelativeOrientation,
    RelativePosition,
    RelativeTransformation,
    Transformation,
)
from foliation.errors import ConfigurationError, UnknownNameError

BALL = "pokeball/root_joint"
BALL_FRAME = "pokeball/base_link"
TOOL = "ur5/tool0"
WRIST = "ur5/wrist_3_joint"
GRASP = pin.XYZQUATToSE3(np.array([0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]))


@pytest.fixture(scope="module")
def space(ur5_pokeball) -> ConfigurationSpace:
    s = ConfigurationSpace(ur5_pokeball.model)
    s.set_bounds(BALL, [-0.4, 0.4, -0.4, 0.4, -0.1, 2])
    return s


def finite_difference(space, f, q, eps=1e-6):
    """Central differences of outputs along each tangent direction (integrate)."""
    J = np.zeros((f.m, space.nv))
    for k in range(space.nv):
        v = np.zeros(space.nv)
        v[k] = eps
        J[:, k] = (f.value(space.integrate(q, v)) - f.value(space.integrate(q, -v))) / (2 * eps)
    return J


def near_singular(f, q) -> bool:
    """Whether q is close to where the rotation coordinates are not smooth."""
    if not isinstance(f, RelativeTransformation) or f._rot_mode is None:
        return False
    R = f.placement(q).rotation
    if f._rot_mode == "log3":
        return np.linalg.norm(pin.log3(R)) > np.pi - 1e-2
    return R[f._k, f._k] < -1 + 1e-3


def functions(space):
    rng = np.random.default_rng(5)
    O1 = pin.SE3.Random()
    O2 = pin.SE3.Random()
    out = []
    for mask in ([1] * 6, [0, 0, 1, 1, 1, 0], [1, 1, 0, 0, 0, 1], [1, 0, 1, 1, 0, 1], [0, 1, 0, 0, 1, 1],
                 [0, 0, 0, 1, 0, 0], [1, 1, 1, 0, 0, 0]):
        out.append(RelativeTransformation(space, TOOL, BALL_FRAME, O1, O2, mask))
        out.append(RelativeTransformation(space, BALL_FRAME, WRIST, O1, O2, mask))
        out.append(Transformation(space, BALL_FRAME, O1, O2, mask))
        out.append(Transformation(space, TOOL, O1, None, mask))
    out += [
        RelativePosition(space, TOOL, BALL_FRAME, O1),
        Position(space, TOOL, mask=[1, 0, 1]),
        RelativeOrientation(space, WRIST, BALL_FRAME, None, O2, mask=[1, 1, 0]),
        Orientation(space, BALL_FRAME, O1),
        LockedJoint(space, BALL, space.random(rng)[space.joint(BALL).q_slice]),
        LockedJoint(space, "ur5/elbow_joint", [0.3]),
    ]
    return out


def test_jacobians_match_finite_differences(space):
    rng = np.random.default_rng(0)
    qs = [space.random(rng) for _ in range(25)]
    for f in functions(space):
        checked = 0
        for q in qs:
            if near_singular(f, q):
                continue
            v, J = f.value_and_jacobian(q)
            assert v.shape == (f.m,) and J.shape == (f.m, space.nv)
            np.testing.assert_allclose(v, f.value(q), atol=1e-12)
            np.testing.assert_allclose(J, finite_difference(space, f, q), atol=1e-5,
                                       err_msg=f"{f.name} at {q}")
            checked += 1
        assert checked >= 15, f.name


def test_transformation_value_is_relative_pose(space):
    rng = np.random.default_rng(1)
    q = space.random(rng)
    f = RelativeTransformation(space, TOOL, BALL_FRAME)
    data = space.model.createData()
    pin.framesForwardKinematics(space.model, data, q)
    M = data.oMf[space.model.getFrameId(TOOL)].actInv(data.oMf[space.model.getFrameId(BALL_FRAME)])
    v = f.value(q)
    np.testing.assert_allclose(v[:3], M.translation, atol=1e-12)
    np.testing.assert_allclose(v[3:], pin.log3(M.rotation), atol=1e-12)


def ball_config(space, xyz, R):
    q = space.neutral()
    q[space.joint(BALL).q_slice] = np.concatenate([xyz, pin.Quaternion(R).coeffs()])
    return q


def test_swing_rows_vanish_on_any_yaw_and_stay_continuous(space):
    level = Transformation(space, BALL_FRAME, mask=[0, 0, 1, 1, 1, 0])
    full = Transformation(space, BALL_FRAME)
    tilt = pin.rpy.rpyToMatrix(0.01, 0.0, 0.0)
    vals, logs = [], []
    for yaw in (np.pi - 1e-3, np.pi, -np.pi + 1e-3):
        R = pin.rpy.rpyToMatrix(0, 0, yaw)
        np.testing.assert_allclose(level.value(ball_config(space, [0, 0, 0.025], R)), [0.025, 0, 0],
                                   atol=1e-12)
        q = ball_config(space, [0, 0, 0.025], R @ tilt)
        vals.append(level.value(q)[1:])
        logs.append(full.value(q)[3:5])
    # the swing rows do not jump when the yaw passes pi; log3 rows do
    assert np.abs(vals[0] - vals[2]).max() < 1e-3
    assert np.abs(logs[0] - logs[2]).max() > 1e-2


def test_twist_row_is_periodic(space):
    yaw = Transformation(space, BALL_FRAME, mask=[0, 0, 0, 0, 0, 1])
    assert yaw.periodic.tolist() == [True]
    c = ImplicitConstraint(yaw, ComparisonType.EQUALITY, rhs=[np.pi - 0.01], constant_rhs=False)
    q = ball_config(space, [0, 0, 0], pin.rpy.rpyToMatrix(0, 0, -np.pi + 0.01))
    np.testing.assert_allclose(c.residual(q), [0.02], atol=1e-9)


def test_locked_joint(space):
    rng = np.random.default_rng(2)
    q = space.random(rng)
    ji = space.joint(BALL)
    f = LockedJoint(space, BALL, q[ji.q_slice])
    np.testing.assert_allclose(f.value(q), 0, atol=1e-12)
    J = f.jacobian(q)
    np.testing.assert_allclose(J[:, ji.v_slice], np.eye(6), atol=1e-9)
    assert not J[:, :ji.v_offset].any()
    with pytest.raises(ConstraintError):
        LockedJoint(space, BALL, [0, 0, 0])


def test_function_from_callables_checks_shapes(space):
    f = FunctionFromCallables(space, lambda q: np.zeros(2), lambda q: np.zeros((2, space.nv)), 2)
    q = space.neutral()
    assert f.value(q).shape == (2,)
    bad = FunctionFromCallables(space, lambda q: np.zeros(3), lambda q: np.zeros((2, space.nv)), 2)
    with pytest.raises(ConstraintError):
        bad.value(q)


def test_misuse_raises(space):
    with pytest.raises(UnknownNameError, match="tool0"):
        Transformation(space, "ur5/tool")
    with pytest.raises(ConstraintError):
        Transformation(space, TOOL, mask=[1, 1, 1])
    with pytest.raises(ConstraintError):
        Transformation(space, TOOL, mask=[0] * 6)
    with pytest.raises(ConstraintError):
        RelativeTransformation(space, None, "world")
    f = Position(space, TOOL)
    with pytest.raises(ConfigurationError):
        f.value(np.zeros(3))


def test_implicit_comparisons_and_rhs(space):
    rng = np.random.default_rng(3)
    q = space.random(rng)
    f = Position(space, TOOL)
    p = f.value(q)
    comp = [ComparisonType.EQUALITY, ComparisonType.SUPERIOR, ComparisonType.INFERIOR]
    c = ImplicitConstraint(f, comp, rhs=[p[0] + 0.1, p[1] - 0.1, p[2] - 0.1], constant_rhs=False)
    np.testing.assert_allclose(c.residual(q), [-0.1, 0.0, 0.1], atol=1e-12)
    assert not c.is_satisfied(q)
    c.set_rhs_from_configuration(q)
    np.testing.assert_allclose(c.rhs, [p[0], p[1] - 0.1, p[2] - 0.1], atol=1e-12)
    np.testing.assert_allclose(c.residual(q), [0.0, 0.0, 0.1], atol=1e-12)
    with pytest.raises(ConstraintError):
        ImplicitConstraint(f, rhs=[1, 0, 0])  # EQUAL_TO_ZERO rows have a zero rhs
    with pytest.raises(ConstraintError):
        ImplicitConstraint(f, ComparisonType.EQUALITY, rhs=[1, 0]).rhs
    const = ImplicitConstraint(f, ComparisonType.EQUALITY, rhs=p)
    assert const.is_satisfied(q)
    with pytest.raises(ConstraintError):
        const.set_rhs_from_configuration(q)
    np.testing.assert_allclose(const.rhs_from_configuration(space.random(rng)), p)
    # the comparison rows a solver stacks are public
    assert c.equality.tolist() == [True, False, False] and c.superior.tolist() == [False, True, False]
    assert c.inferior.tolist() == [False, False, True] and not c.equal_to_zero.any()
    assert c.has_inequality and not const.has_inequality
    zero = ImplicitConstraint(f)
    np.testing.assert_array_equal(zero.check_rhs([0, 0, 0]), [0, 0, 0])
    with pytest.raises(ConstraintError):
        zero.check_rhs([0, 1, 0])


def test_explicit_pose_output_and_jacobian(space):
    rng = np.random.default_rng(4)
    e = ExplicitPose(space, BALL, WRIST, GRASP)
    imp = e.implicit()
    for _ in range(10):
        q = e.apply(space.random(rng))
        assert e.is_satisfied(q)
        assert imp.is_satisfied(q, 1e-9)
        # derivative of the output along each tangent direction
        data = space.model.createData()
        pin.computeJointJacobians(space.model, data, q)
        pin.updateFramePlacements(space.model, data)
        Jg = e.compute_jacobian(q, data, e.T_frame_object)
        np.testing.assert_allclose(e.compute_residual(q, data, e.T_frame_object), e.residual(q), atol=1e-12)
        assert e.frame_id == space.model.getFrameId(WRIST)
        grp = pin.liegroups.R3() * pin.liegroups.SO3()
        eps = 1e-6
        for k in range(space.nv):
            v = np.zeros(space.nv)
            v[k] = eps
            d = grp.difference(e.output(space.integrate(q, -v)), e.output(space.integrate(q, v))) / (2 * eps)
            np.testing.assert_allclose(Jg[:, k], d, atol=1e-5)
    fixed = ExplicitPose(space, BALL, None, constant_rhs=False)
    q = space.random(rng)
    fixed.set_rhs_from_configuration(q)
    assert fixed.is_satisfied(q)
    with pytest.raises(ConstraintError):
        ExplicitPose(space, "ur5/elbow_joint", None)
    with pytest.raises(ConstraintError):
        ExplicitPose(space, BALL, WRIST).set_rhs(GRASP)
