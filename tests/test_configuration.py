"""Configuration space of the UR5 with gripper and a free-flying ball: Lie group axioms,
bounds, sampling, distance, weights and tangent conventions."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import BALL_JOINT, BALL_TRANSLATION_BOUNDS, make_space
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from foliation.configuration import ConfigurationSpace
from foliation.errors import BoundsError, ConfigurationError, UnknownNameError
from foliation.model import geometry_reach

SETTINGS = settings(max_examples=150, deadline=None)
ATOL = 1e-8

# layout of the UR5-gripper + pokeball space: 6 revolute angles, then x y z qx qy qz qw
NQ, NV = 13, 12
T = slice(6, 9)  # ball translation in q and in v
QUAT = slice(9, 13)
LO = np.array([-np.pi] * 6 + list(BALL_TRANSLATION_BOUNDS[0::2]))
HI = np.array([np.pi] * 6 + list(BALL_TRANSLATION_BOUNDS[1::2]))


@st.composite
def configurations(draw):
    """Configurations within bounds, with a unit quaternion drawn from 4 numbers."""
    x = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=9, max_size=9)))
    quat = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)))
    n = np.linalg.norm(quat)
    assume(n > 0.1)
    return np.concatenate([LO + x * (HI - LO), quat / n])


def flipped(q: np.ndarray) -> np.ndarray:
    """The same configuration with the opposite quaternion (the same rotation)."""
    out = q.copy()
    out[QUAT] = -out[QUAT]
    return out


def rotation(q: np.ndarray) -> np.ndarray:
    return pin.Quaternion(q[12], *q[9:12]).matrix()


def angle_between(q0: np.ndarray, q1: np.ndarray) -> float:
    return float(np.linalg.norm(pin.log3(rotation(q0).T @ rotation(q1))))


def assert_same(space, q0, q1, atol=ATOL):
    np.testing.assert_allclose(space.difference(q0, q1), np.zeros(space.nv), atol=atol)


# -- Lie group axioms -------------------------------------------------------------------
@SETTINGS
@given(q0=configurations(), q1=configurations())
def test_integrate_of_difference_reaches_the_target(pokeball_space, q0, q1):
    v = pokeball_space.difference(q0, q1)
    assert v.shape == (NV,)
    assert_same(pokeball_space, pokeball_space.integrate(q0, v), q1, atol=1e-7)


@SETTINGS
@given(q=configurations(), v=st.lists(st.floats(-2.0, 2.0), min_size=NV, max_size=NV))
def test_difference_of_integrate_is_the_tangent(pokeball_space, q, v):
    v = np.array(v)
    assume(np.linalg.norm(v[9:12]) < np.pi - 1e-3)  # log is the inverse of exp below pi
    q1 = pokeball_space.integrate(q, v)
    assert pokeball_space.is_normalized(q1)
    np.testing.assert_allclose(pokeball_space.difference(q, q1), v, atol=1e-7)


@SETTINGS
@given(q=configurations(), q1=configurations())
def test_opposite_quaternions_are_the_same_configuration(pokeball_space, q, q1):
    space = pokeball_space
    assert_same(space, q, flipped(q))
    assert space.distance(q, flipped(q)) == pytest.approx(0.0, abs=ATOL)
    np.testing.assert_allclose(space.difference(q1, q), space.difference(q1, flipped(q)), atol=1e-7)
    # the geodesic does not depend on the sign of the target's quaternion either
    assert_same(space, space.interpolate(q1, q, 0.3), space.interpolate(q1, flipped(q), 0.3), atol=1e-7)


@SETTINGS
@given(q0=configurations(), q1=configurations(), u=st.floats(0.0, 1.0))
def test_interpolation(pokeball_space, q0, q1, u):
    space = pokeball_space
    assert_same(space, space.interpolate(q0, q1, 0.0), q0)
    assert_same(space, space.interpolate(q0, q1, 1.0), q1, atol=1e-7)
    qu = space.interpolate(q0, q1, u)
    assert space.is_normalized(qu)
    # R^3 x SO(3), not SE(3): the ball's origin moves on a straight line, and so do the
    # revolute joints
    np.testing.assert_allclose(qu[:9], q0[:9] + u * (q1[:9] - q0[:9]), atol=1e-12)
    # the rotation moves along the geodesic at constant speed
    total = angle_between(q0, q1)
    assert angle_between(q0, qu) == pytest.approx(u * total, abs=1e-7)
    assert angle_between(qu, q1) == pytest.approx((1 - u) * total, abs=1e-7)
    # distances split along the geodesic
    assert space.distance(q0, qu) + space.distance(qu, q1) == pytest.approx(space.distance(q0, q1), abs=1e-7)


@SETTINGS
@given(q0=configurations(), q1=configurations())
def test_free_flyer_midpoint_is_linear_in_translation(pokeball_space, q0, q1):
    qm = pokeball_space.interpolate(q0, q1, 0.5)
    np.testing.assert_allclose(qm[T], 0.5 * (q0[T] + q1[T]), atol=1e-12)
    assert angle_between(q0, qm) == pytest.approx(angle_between(qm, q1), abs=1e-7)


# -- distance ---------------------------------------------------------------------------
@SETTINGS
@given(a=configurations(), b=configurations(), c=configurations())
def test_distance_is_a_metric(pokeball_space, a, b, c):
    d = pokeball_space.distance
    assert d(a, a) == pytest.approx(0.0, abs=ATOL)
    assert d(a, b) >= 0
    assert d(a, b) == pytest.approx(d(b, a), rel=1e-9, abs=1e-9)
    assert d(a, c) <= d(a, b) + d(b, c) + 1e-9


def test_distance_on_samples(pokeball_space, rng):
    qs = np.array([pokeball_space.random(rng) for _ in range(40)])
    D = np.array([pokeball_space.distances(q, qs) for q in qs])
    np.testing.assert_allclose(D, D.T, atol=1e-9)
    np.testing.assert_allclose(np.diag(D), 0.0, atol=1e-9)
    # triangle inequality on every triple
    assert np.all(D[:, None, :] <= D[:, :, None] + D[None, :, :] + 1e-9)
    assert D[0, 1] == pytest.approx(pokeball_space.distance(qs[0], qs[1]))


def test_weights_are_positive_and_revolute_weights_are_the_reach(ur5_pokeball, pokeball_space):
    w = pokeball_space.weights
    assert w.shape == (NV,) and np.all(w > 0)
    reach = geometry_reach(ur5_pokeball.model, ur5_pokeball.collision_model)
    for ji in pokeball_space.joints:
        if ji.type == "revolute":
            assert w[ji.v_offset] == pytest.approx(reach[ji.id].max())
    ball = pokeball_space.joint(BALL_JOINT)
    np.testing.assert_array_equal(w[ball.v_offset:ball.v_offset + 3], 1.0)
    np.testing.assert_allclose(w[ball.v_offset + 3:ball.v_offset + 6], 0.025)  # ball radius
    # the base joint carries the whole arm: it weighs the most
    assert w[0] == max(w[:6]) and w[0] > 0.8


def test_set_weights_checks_its_input(ur5_pokeball):
    space = make_space(ur5_pokeball)
    with pytest.raises(ConfigurationError, match="12"):
        space.set_weights(np.ones(11))
    with pytest.raises(ConfigurationError):
        space.set_weights(np.r_[np.ones(11), 0.0])
    space.set_weights(2 * np.ones(NV))
    q0, q1 = space.random(np.random.default_rng(0)), space.random(np.random.default_rng(1))
    assert space.distance(q0, q1) == pytest.approx(2 * np.linalg.norm(space.difference(q0, q1)))


# -- bounds and sampling ----------------------------------------------------------------
def test_sampling_stays_within_bounds_with_unit_quaternions(pokeball_space, rng):
    for _ in range(500):
        q = pokeball_space.random(rng)
        assert q.shape == (NQ,)
        assert np.all(q[:9] >= LO) and np.all(q[:9] <= HI)
        assert np.linalg.norm(q[QUAT]) == pytest.approx(1.0, abs=1e-12)
        assert pokeball_space.within_bounds(q)
        pokeball_space.check(q)


def test_same_seed_gives_the_same_samples(pokeball_space):
    a = [pokeball_space.random(np.random.default_rng(7)) for _ in range(3)]
    r1, r2 = np.random.default_rng(7), np.random.default_rng(7)
    s1 = np.array([pokeball_space.random(r1) for _ in range(20)])
    s2 = np.array([pokeball_space.random(r2) for _ in range(20)])
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(a[0], a[1])
    other = np.array([pokeball_space.random(np.random.default_rng(8)) for _ in range(20)])
    assert not np.allclose(s1, other)
    # pinocchio's own generator plays no part
    pin.seed(1)
    s3 = pokeball_space.random(np.random.default_rng(7))
    pin.seed(2)
    np.testing.assert_array_equal(s3, pokeball_space.random(np.random.default_rng(7)))


def test_set_bounds_with_six_numbers_sets_the_translation(ur5_pokeball):
    space = ConfigurationSpace(ur5_pokeball.model)
    lo, hi = space.joint_bounds(BALL_JOINT)
    assert np.all(np.isinf(lo[:3])) and np.all(np.isinf(hi[:3]))
    with pytest.raises(BoundsError, match=BALL_JOINT):
        space.random(np.random.default_rng(0))  # unbounded translation cannot be sampled
    space.set_bounds(BALL_JOINT, [0.1, 0.2, -0.3, -0.2, 1.0, 1.5])
    lo, hi = space.joint_bounds(BALL_JOINT)
    np.testing.assert_array_equal(lo[:3], [0.1, -0.3, 1.0])
    np.testing.assert_array_equal(hi[:3], [0.2, -0.2, 1.5])
    np.testing.assert_allclose(lo[3:], -1.0001)  # the quaternion's bounds are untouched
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = space.random(rng)
        assert np.all(q[T] >= lo[:3]) and np.all(q[T] <= hi[:3])
    space.set_bounds("ur5/elbow_joint", [-0.5, 0.5])
    assert space.lower[2] == -0.5 and space.upper[2] == 0.5
    q = space.random(rng)
    q[2] = 0.6
    assert not space.within_bounds(q)
    assert "ur5/elbow_joint" in space.bounds_violation(q)


@pytest.mark.parametrize("bounds, match", [
    ([0.4, -0.4, -0.4, 0.4, -0.1, 2.0], "inverted"),
    ([-0.4, 0.4, -0.4, 0.4, 2.0, -0.1], "coordinate 2"),
    ([-0.4, 0.4, -0.4, 0.4], "6 or 14"),
    ([-0.4, 0.4] * 5, "got 10"),
    ([-0.4, np.nan, -0.4, 0.4, -0.1, 2.0], "NaN"),
])
def test_set_bounds_errors(ur5_pokeball, bounds, match):
    space = make_space(ur5_pokeball)
    before = space.lower, space.upper
    with pytest.raises(BoundsError, match=match):
        space.set_bounds(BALL_JOINT, bounds)
    np.testing.assert_array_equal(space.lower, before[0])  # nothing changed
    np.testing.assert_array_equal(space.upper, before[1])


def test_set_bounds_of_unknown_joint(ur5_pokeball):
    space = make_space(ur5_pokeball)
    with pytest.raises(UnknownNameError, match="pokeball/root_joint"):
        space.set_bounds("pokeball/root", BALL_TRANSLATION_BOUNDS)
    with pytest.raises(BoundsError, match="2"):
        space.set_bounds("ur5/elbow_joint", [0.0, 1.0, 2.0])


# -- configuration checks ---------------------------------------------------------------
def test_check_accepts_good_configurations(pokeball_space, rng):
    q = pokeball_space.random(rng)
    out = pokeball_space.check(list(q))
    assert out.dtype == np.float64 and out.shape == (NQ,)
    np.testing.assert_array_equal(out, q)


def test_check_errors_are_informative(pokeball_space, rng):
    q = pokeball_space.random(rng)
    with pytest.raises(ConfigurationError, match=r"13 coordinates.*got shape \(12,\)"):
        pokeball_space.check(q[:12])
    bad = q.copy()
    bad[7] = np.nan
    with pytest.raises(ConfigurationError, match=r"coordinate 7 \(joint pokeball/root_joint\[1\]\) is nan"):
        pokeball_space.check(bad)
    bad = q.copy()
    bad[QUAT] *= 1.1
    with pytest.raises(ConfigurationError) as exc:
        pokeball_space.check(bad, what="goal")
    msg = str(exc.value)
    assert "goal" in msg and "pokeball/root_joint" in msg and "norm 1.1" in msg
    with pytest.raises(ConfigurationError, match="13 numbers"):
        pokeball_space.check(["a"] * 13)
    with pytest.raises(ConfigurationError, match="12"):
        pokeball_space.check_tangent(np.zeros(13))
    # normalize() returns a repaired copy
    fixed = pokeball_space.normalize(bad)
    pokeball_space.check(fixed)
    np.testing.assert_allclose(fixed[QUAT], q[QUAT], atol=1e-12)
    np.testing.assert_array_equal(fixed[:9], q[:9])
    assert np.linalg.norm(bad[QUAT]) == pytest.approx(1.1)  # the input is untouched


def test_neutral_and_clamp(pokeball_space):
    q = pokeball_space.neutral()
    pokeball_space.check(q)
    assert pokeball_space.within_bounds(q)
    np.testing.assert_array_equal(q[QUAT], [0, 0, 0, 1])
    far = q.copy()
    far[T] = [5.0, -5.0, 5.0]
    far[0] = 10.0
    c = pokeball_space.clamp(far)
    np.testing.assert_array_equal(c[T], [0.4, -0.4, 2.0])
    assert c[0] == pytest.approx(np.pi)
    assert pokeball_space.within_bounds(c)


def test_joint_layout(pokeball_space):
    ball = pokeball_space.joint(BALL_JOINT)
    assert (ball.type, ball.q_offset, ball.nq, ball.v_offset, ball.nv) == ("freeflyer", 6, 7, 6, 6)
    assert [j.type for j in pokeball_space.joints[:6]] == ["revolute"] * 6
    with pytest.raises(UnknownNameError, match="ur5/wrist_1_joint"):
        pokeball_space.joint("wrist_1_joint")


# -- tangent conventions ----------------------------------------------------------------
def space_jacobian(space: ConfigurationSpace, J: np.ndarray, q: np.ndarray) -> np.ndarray:
    out = J.copy()
    for s, M in space.tangent_to_model(q):
        out[:, s] = J[:, s] @ M
    return out


def finite_difference_jacobian(space, model, frame, q, eps=1e-6):
    """d(frame position, world orientation) / d(tangent of space), by central differences."""
    data = model.createData()

    def placement(x):
        pin.framesForwardKinematics(model, data, x)
        return data.oMf[frame].copy()

    J = np.zeros((6, space.nv))
    for k in range(space.nv):
        e = np.zeros(space.nv)
        e[k] = eps
        Mp, Mm = placement(space.integrate(q, e)), placement(space.integrate(q, -e))
        J[:3, k] = (Mp.translation - Mm.translation) / (2 * eps)
        J[3:, k] = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * eps)
    return J


@pytest.mark.parametrize("frame_name", ["pokeball/base_link", "ur5/tool0"])
def test_tangent_to_model_matches_finite_differences(ur5_pokeball, pokeball_space, rng, frame_name):
    model = ur5_pokeball.model
    frame = ur5_pokeball.frame_id(frame_name)
    data = model.createData()
    for _ in range(5):
        q = pokeball_space.random(rng)
        J_model = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        J_fd = finite_difference_jacobian(pokeball_space, model, frame, q)
        np.testing.assert_allclose(space_jacobian(pokeball_space, J_model, q), J_fd, atol=1e-6)
        if frame_name.startswith("pokeball"):
            # the conversion matters: pinocchio's SE(3) tangent is not the space's one
            assert not np.allclose(J_model, J_fd, atol=1e-3)


def test_tangent_to_model_blocks(pokeball_space, rng):
    q = pokeball_space.random(rng)
    blocks = pokeball_space.tangent_to_model(q)
    assert len(blocks) == 1
    s, M = blocks[0]
    assert s == slice(6, 9)
    np.testing.assert_allclose(M, rotation(q).T, atol=1e-12)


def every_joint_type_space() -> ConfigurationSpace:
    """One joint of each type, all children of the world but the last (nested)."""
    m = pin.Model()
    j = 0
    for k, jm in enumerate([pin.JointModelRZ(), pin.JointModelFreeFlyer(), pin.JointModelRUBX(),
                            pin.JointModelPlanar(), pin.JointModelPX(), pin.JointModelSpherical()]):
        j = m.addJoint(0, jm, pin.SE3.Identity(), f"j{k}")
    m.addJoint(j, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "nested")
    return ConfigurationSpace(m)


def test_joint_structure_covers_every_coordinate():
    """Each joint's vector and unit-norm coordinates partition its q; its translation and
    rotation velocities partition its v; its Lie group is the space's on its slice; the
    root free-flyer flag holds for root free-flyers only."""
    from foliation.configuration import joint_group, tangent_blocks

    space = every_joint_type_space()
    rng = np.random.default_rng(5)
    q0 = space.normalize(rng.normal(size=space.nq))
    q1 = space.normalize(rng.normal(size=space.nq))
    for ji in space.joints:
        q_idx = sorted(list(range(ji.q_vector.start, ji.q_vector.stop))
                       + list(range(ji.q_unit.start, ji.q_unit.stop)))
        assert q_idx == list(range(ji.q_offset, ji.q_offset + ji.nq)), ji.name
        v_idx = sorted(list(range(ji.v_translation.start, ji.v_translation.stop))
                       + list(range(ji.v_rotation.start, ji.v_rotation.stop)))
        assert v_idx == list(range(ji.v_offset, ji.v_offset + ji.nv)), ji.name
        assert ji.v_vector.stop - ji.v_vector.start == ji.q_vector.stop - ji.q_vector.start
        assert ji.has_quaternion == (ji.q_unit.stop - ji.q_unit.start == 4)
        assert ji.is_root_freeflyer == (ji.type == "freeflyer" and ji.name != "nested")
        g = ji.lie_group
        assert g.nq == ji.nq and g.nv == ji.nv and joint_group(ji.type).name == g.name
        np.testing.assert_allclose(g.difference(q0[ji.q_slice], q1[ji.q_slice]),
                                   space.difference(q0, q1)[ji.v_slice], atol=1e-12)
        assert len(ji.suffixes[0]) == ji.nq and len(ji.suffixes[1]) == ji.nv
    blocks = tangent_blocks(space, {ji.id for ji in space.joints})
    assert [b.kind for b in blocks] == ["freeflyer", "planar", "freeflyer"]
    model_blocks = space.tangent_to_model(q0)
    assert [b.v_slice for b in blocks] == [s for s, _ in model_blocks]


def test_to_space_tangent_is_the_transpose_of_tangent_to_model():
    from foliation.configuration import tangent_blocks, to_space_tangent

    space = every_joint_type_space()
    rng = np.random.default_rng(6)
    q = space.normalize(rng.normal(size=space.nq))
    J = rng.normal(size=(4, space.nv))
    expected = J.copy()
    for s, RT in space.tangent_to_model(q):
        expected[:, s] = J[:, s] @ RT
    to_space_tangent(J, q, tangent_blocks(space, {ji.id for ji in space.joints}))
    np.testing.assert_allclose(J, expected, atol=1e-12)
