"""Soundness of certified path validation for every joint type, wherever it sits.

Every straight path the certified validator accepts must be collision free. This is
checked against a dense oracle written here with pinocchio and coal only: the path is
interpolated with pinocchio's own Lie groups (R for revolute and prismatic joints, SO(2)
for continuous ones, R^2 x SO(2) for planar joints, R^3 x SO(3) for free-flyers, as the
configuration space documents), configurations at most 1e-4 apart in the max-norm of the
tangent difference, each checked with ``pinocchio.computeCollisions`` on the robot's
geometry model and its collision pairs.

The scenes (``tests/data/soundness/``) are those where the speed bounds of the validator
are easy to get wrong: a prismatic joint below a revolute joint with bounds wider than
its URDF limits, a free-flyer or a planar joint that is not the root of its model, long
levers; the obstacles are plates 0.5 mm thick. Bounds of quaternion and (cos, sin)
coordinates must hold along the whole path, not only at its ends. Warnings are errors:
no NaN or infinity may appear in the bounds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from foliation.cli.main import main
from foliation.collision import CollisionChecker
from foliation.configuration import ConfigurationSpace
from foliation.model import CompositeRobot, ModelSpec
from foliation.paths import StraightPath
from foliation.problems import load_problem
from foliation.validation import CertifiedValidator, DiscretizedValidator, FailureReason

pytestmark = pytest.mark.filterwarnings("error")

DATA = Path(__file__).parent / "data" / "soundness"
ORACLE_STEP = 1e-4  # max-norm of the tangent difference between two oracle configurations
REFUSED_FOR_CONTACT = (FailureReason.COLLISION, FailureReason.CLEARANCE)


# -- the independent oracle -------------------------------------------------------------
_R1_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
              "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def _joint_group(shortname: str):
    lg = pin.liegroups
    if shortname in _R1_JOINTS:
        return lg.R1()
    if shortname.startswith("JointModelRUB") or shortname == "JointModelRevoluteUnboundedUnaligned":
        return lg.SO2()
    if shortname == "JointModelPlanar":
        return lg.R2() * lg.SO2()
    if shortname == "JointModelFreeFlyer":
        return lg.R3() * lg.SO3()
    if shortname == "JointModelSpherical":
        return lg.SO3()
    raise AssertionError(f"no Lie group for {shortname}")


def lie_group(model: pin.Model):
    """The product of the joints' Lie groups, in configuration order."""
    joints = sorted(range(1, model.njoints), key=lambda j: model.joints[j].idx_q)
    group, nq = None, 0
    for j in joints:
        jm = model.joints[j]
        assert jm.idx_q == nq
        g = _joint_group(jm.shortname())
        assert g.nq == jm.nq
        group = g if group is None else group * g
        nq += jm.nq
    assert nq == model.nq
    return group


class DenseOracle:
    """First colliding configuration of a straight path, with pinocchio and coal only."""

    def __init__(self, robot: CompositeRobot):
        self.model, self.gm = robot.model, robot.collision_model
        assert self.gm.collisionPairs, "the scene has no collision pair"
        self.data, self.gdata = self.model.createData(), pin.GeometryData(self.gm)
        self.group = lie_group(self.model)

    def collides(self, q) -> bool:
        return bool(pin.computeCollisions(self.model, self.data, self.gm, self.gdata, q, True))

    def first_collision(self, q0, q1, step: float = ORACLE_STEP) -> float | None:
        """``u`` in [0, 1] of the first colliding configuration, ``None`` if all are free."""
        d = self.group.difference(q0, q1)
        n = max(1, int(np.ceil(np.max(np.abs(d)) / step)))
        for k in range(n + 1):
            q = self.group.interpolate(q0, q1, k / n)
            if self.collides(q):
                return k / n
        return None


# -- scenes -----------------------------------------------------------------------------
def build_robot(urdf: str, obstacles: str = "spokes.urdf", root_joint: str = "anchor"):
    kind = "robot" if root_joint == "anchor" else "object"
    return CompositeRobot.build([ModelSpec("robot", DATA / urdf, root_joint=root_joint, kind=kind),
                                 ModelSpec("obstacle", DATA / obstacles, kind="environment")])


def build_space(robot, bounds):
    space = ConfigurationSpace(robot.model)
    for joint, b in bounds.items():
        space.set_bounds(joint, b)
    return space


def configuration(space, values: dict) -> np.ndarray:
    q = space.neutral()
    for name, v in values.items():
        ji = space.joint(name)
        q[ji.q_slice] = np.atleast_1d(np.asarray(v, dtype=float))
    return q


def quat_z(angle: float) -> list[float]:
    """Quaternion x, y, z, w of a rotation by ``angle`` about z."""
    return [0.0, 0.0, float(np.sin(angle / 2)), float(np.cos(angle / 2))]


# name: (URDF, bounds, revolute joints moved by the "carrier only" paths,
#        tangent amplitude, number of random paths)
SCENES = {
    "nested_prismatic": ("nested_prismatic.urdf", {"robot/slide": [0.0, 1.5]}, ["robot/turn"], 1.0, 120),
    "nested_freeflyer": ("nested_floating.urdf",
                         {"robot/float": [-0.3, 0.3, -0.3, 0.3, -0.05, 0.05]}, ["robot/turn"], 0.5, 90),
    "nested_planar": ("nested_planar.urdf", {"robot/glide": [-0.3, 0.3, -0.3, 0.3]}, ["robot/turn"], 0.5, 90),
    "long_lever": ("lever.urdf", {}, ["robot/yaw"], 1.5, 90),
}


def random_paths(space, checker, rng, carriers, amplitude, n):
    """``n`` straight paths between free configurations within bounds.

    A third of them move every coordinate, a third only the revolute joints that carry
    the others, a third everything but those (the nested joint alone).
    """
    carrier_v = np.zeros(space.nv, dtype=bool)
    for name in carriers:
        carrier_v[space.joint(name).v_slice] = True
    paths = []
    while len(paths) < n:
        q0 = space.random(rng)
        if checker.in_collision(q0):
            continue
        v = rng.uniform(-amplitude, amplitude, space.nv)
        kind = len(paths) % 3
        if kind == 1:
            v[~carrier_v] = 0.0
        elif kind == 2:
            v[carrier_v] = 0.0
        q1 = space.integrate(q0, v)
        if not space.within_bounds(q1) or checker.in_collision(q1):
            continue
        paths.append((q0, q1))
    return paths


@pytest.mark.parametrize("scene", list(SCENES))
def test_every_accepted_path_is_collision_free(scene):
    urdf, bounds, carriers, amplitude, n = SCENES[scene]
    robot = build_robot(urdf)
    space = build_space(robot, bounds)
    checker = CollisionChecker(robot)
    validator = CertifiedValidator(robot, space, checker)
    oracle = DenseOracle(robot)
    rng = np.random.default_rng(sum(map(ord, scene)))
    paths = random_paths(space, checker, rng, carriers, amplitude, n)
    accepted, refused, false_accepts = 0, 0, []
    for q0, q1 in paths:
        V = validator.velocity_bounds(q0, q1)
        assert np.all(np.isfinite(V)), (scene, q0, q1, V)
        res = validator.validate(StraightPath(space, q0, q1))
        if not res.valid:
            refused += 1
            assert res.failure.reason in (*REFUSED_FOR_CONTACT, FailureReason.BOUNDS)
            continue
        accepted += 1
        u = oracle.first_collision(q0, q1)
        if u is not None:
            false_accepts.append((q0, q1, u))
    assert not false_accepts, (
        f"{scene}: {len(false_accepts)} of {accepted} accepted paths collide, e.g. "
        f"q0 = {list(false_accepts[0][0])}, q1 = {list(false_accepts[0][1])} "
        f"at u = {false_accepts[0][2]:.6g}")
    # the scene is a real test: paths hit the plates, and free paths get through
    assert refused >= 5, (scene, refused)
    assert accepted >= 5, (scene, accepted)


# -- the probes of the issue ------------------------------------------------------------
def _issue_probe_space(kind: str):
    if kind == "problem-file":
        problem = load_problem(DATA / "nested_prismatic.yaml").build()
        return problem.robot, problem.space, problem.checker
    robot = build_robot("nested_prismatic.urdf", "plate.urdf")
    space = build_space(robot, {"robot/slide": [0.0, 1.5]})
    return robot, space, CollisionChecker(robot)


@pytest.mark.parametrize("kind", ["set_bounds", "problem-file"])
def test_revolute_carrying_a_widened_prismatic_cannot_swing_through_a_plate(kind):
    """The issue's probe: URDF travel [0, 0.1], bounds [0, 1.5], a 0.5 mm plate."""
    robot, space, checker = _issue_probe_space(kind)
    assert space.joint_bounds("robot/slide")[1][0] == 1.5
    q0 = configuration(space, {"robot/turn": -0.6, "robot/slide": 1.2})
    q1 = configuration(space, {"robot/turn": 0.6, "robot/slide": 1.2})
    oracle = DenseOracle(robot)
    assert not oracle.collides(q0) and not oracle.collides(q1)
    assert oracle.first_collision(q0, q1) is not None  # the tip sweeps through the plate
    validator = CertifiedValidator(robot, space, checker)
    res = validator.validate(StraightPath(space, q0, q1))
    assert not res.valid, "a path through a 0.5 mm plate was certified"
    assert res.failure.reason in REFUSED_FOR_CONTACT
    if res.prefix.length > 0:  # what is kept is free
        assert oracle.first_collision(res.prefix.initial, res.prefix.end) is None


FLOAT_BOUNDS = [-0.3, 0.3, -0.3, 0.3, -0.05, 0.05]
NESTED_CROSSINGS = {
    # the nested joint alone carries the body through the plate y = 0 (turn fixed at 0)
    "freeflyer-translates": ("nested_floating.urdf", {"robot/float": FLOAT_BOUNDS},
                             {"robot/float": [0, -0.2, 0, 0, 0, 0, 1]},
                             {"robot/float": [0, 0.2, 0, 0, 0, 0, 1]}),
    "planar-translates": ("nested_planar.urdf", {"robot/glide": [-0.3, 0.3, -0.3, 0.3]},
                          {"robot/glide": [0, -0.2, 1, 0]}, {"robot/glide": [0, 0.2, 1, 0]}),
    # the revolute joint swings the nested body through the plate
    "freeflyer-carried": ("nested_floating.urdf", {"robot/float": FLOAT_BOUNDS},
                          {"robot/turn": -0.5}, {"robot/turn": 0.5}),
    "planar-carried": ("nested_planar.urdf", {"robot/glide": [-0.3, 0.3, -0.3, 0.3]},
                       {"robot/turn": -0.5}, {"robot/turn": 0.5}),
    # both at once: the free-flyer also spins
    "freeflyer-both": ("nested_floating.urdf", {"robot/float": FLOAT_BOUNDS},
                       {"robot/turn": -0.3, "robot/float": [0.2, 0, 0] + quat_z(-1.0)},
                       {"robot/turn": 0.3, "robot/float": [-0.2, 0, 0] + quat_z(1.0)}),
}


@pytest.mark.parametrize("case", list(NESTED_CROSSINGS))
def test_nested_freeflyer_and_planar_cannot_pass_through_a_plate(case):
    urdf, bounds, a, b = NESTED_CROSSINGS[case]
    robot = build_robot(urdf)
    space = build_space(robot, bounds)
    q0, q1 = configuration(space, a), configuration(space, b)
    oracle = DenseOracle(robot)
    assert not oracle.collides(q0) and not oracle.collides(q1)
    assert oracle.first_collision(q0, q1) is not None
    checker = CollisionChecker(robot)
    validator = CertifiedValidator(robot, space, checker)
    assert np.all(np.isfinite(validator.velocity_bounds(q0, q1)))
    res = validator.validate(StraightPath(space, q0, q1))
    assert not res.valid, f"{case}: a path through a 0.5 mm plate was certified"
    assert res.failure.reason in REFUSED_FOR_CONTACT


def test_nested_freeflyer_without_finite_bounds_is_refused_naming_the_joint(capsys):
    """No finite speed bound exists: bad input naming the joint, never NaN or a traceback."""
    rc = main(["solve", str(DATA / "nested_floating_unbounded.yaml"), "--seed", "1", "-q"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "robot/float" in err and "Traceback" not in err


# -- bounds of quaternion and (cos, sin) coordinates along a piece ----------------------
ONE = 1.0001  # the default bound of unit coordinates
FREE_ROT = [-ONE, ONE] * 3  # qx, qy, qz

BOUNDED_ROTATIONS = {
    # a free-flyer root, qw <= 0.999: the slerp from -0.2 to 0.2 rad about z passes identity
    "freeflyer-qw": ("body.urdf", "freeflyer", "robot/root_joint",
                     [-1, 1, -1, 1, -1, 1] + FREE_ROT + [-ONE, 0.999],
                     [0, 0, 0.5] + quat_z(-0.2), [0, 0, 0.5] + quat_z(0.2),
                     [0, 0, 0.5] + quat_z(0.2), [0, 0, 0.5] + quat_z(0.4)),
    # qz <= 0.995: from pi - 0.3 to pi + 0.3 about z, qz reaches 1 half-way
    "freeflyer-qz": ("body.urdf", "freeflyer", "robot/root_joint",
                     [-1, 1, -1, 1, -1, 1] + [-ONE, ONE, -ONE, ONE, -ONE, 0.995, -ONE, ONE],
                     [0, 0, 0.5] + quat_z(np.pi - 0.3), [0, 0, 0.5] + quat_z(np.pi + 0.3),
                     [0, 0, 0.5] + quat_z(np.pi - 0.3), [0, 0, 0.5] + quat_z(np.pi - 0.6)),
    # a free-flyer below a revolute joint, 14 numbers, qw <= 0.999
    "nested-freeflyer-qw": ("nested_floating.urdf", "anchor", "robot/float",
                            [-0.3, 0.3, -0.3, 0.3, -0.05, 0.05] + FREE_ROT + [-ONE, 0.999],
                            [0, 0, 0] + quat_z(-0.2), [0, 0, 0] + quat_z(0.2),
                            [0, 0, 0] + quat_z(0.2), [0, 0, 0] + quat_z(0.4)),
    # a continuous joint, cos <= 0.99: from -0.3 to 0.3 rad, cos reaches 1 half-way
    "continuous-cos": ("wheel.urdf", "anchor", "robot/spin", [-ONE, 0.99, -ONE, ONE],
                       [np.cos(-0.3), np.sin(-0.3)], [np.cos(0.3), np.sin(0.3)],
                       [np.cos(0.3), np.sin(0.3)], [np.cos(0.6), np.sin(0.6)]),
    # a continuous joint, sin >= -0.99: from -pi/2 - 0.3 to -pi/2 + 0.3, sin reaches -1
    "continuous-sin": ("wheel.urdf", "anchor", "robot/spin", [-ONE, ONE, -0.99, ONE],
                       [np.cos(-np.pi / 2 - 0.3), np.sin(-np.pi / 2 - 0.3)],
                       [np.cos(-np.pi / 2 + 0.3), np.sin(-np.pi / 2 + 0.3)],
                       [np.cos(-np.pi / 2 + 0.3), np.sin(-np.pi / 2 + 0.3)],
                       [np.cos(-np.pi / 2 + 0.6), np.sin(-np.pi / 2 + 0.6)]),
    # a planar joint below a revolute joint, its cos <= 0.99
    "nested-planar-cos": ("nested_planar.urdf", "anchor", "robot/glide",
                          [-0.3, 0.3, -0.3, 0.3, -ONE, 0.99, -ONE, ONE],
                          [0, 0, np.cos(-0.3), np.sin(-0.3)], [0, 0, np.cos(0.3), np.sin(0.3)],
                          [0, 0, np.cos(0.3), np.sin(0.3)], [0, 0, np.cos(0.6), np.sin(0.6)]),
}


def _bounded_rotation_case(case):
    urdf, root, joint, bounds, a, b, c, d = BOUNDED_ROTATIONS[case]
    robot = build_robot(urdf, "far_block.urdf", root_joint=root)
    space = build_space(robot, {joint: bounds})
    ends = [configuration(space, {joint: x}) for x in (a, b, c, d)]
    for q in ends:
        assert space.within_bounds(q), (case, q)
    return robot, space, joint, ends


def _validators(robot, space):
    checker = CollisionChecker(robot)
    return {"certified": CertifiedValidator(robot, space, checker),
            "discretized": DiscretizedValidator(space, checker)}


@pytest.mark.parametrize("method", ["certified", "discretized"])
@pytest.mark.parametrize("case", list(BOUNDED_ROTATIONS))
def test_bounds_of_unit_coordinates_hold_along_the_piece(case, method):
    robot, space, joint, (q0, q1, _, _) = _bounded_rotation_case(case)
    ji = space.joint(joint)
    lo, hi = space.joint_bounds(joint)
    group = lie_group(robot.model)
    mid = group.interpolate(q0, q1, 0.5)[ji.q_slice]
    assert np.any((mid < lo - 1e-6) | (mid > hi + 1e-6)), "the case does not leave its bounds"
    res = _validators(robot, space)[method].validate(StraightPath(space, q0, q1))
    assert not res.valid, f"{case}: a path leaving the bounds of {joint} between its ends was accepted"
    assert res.failure.reason is FailureReason.BOUNDS


@pytest.mark.parametrize("method", ["certified", "discretized"])
@pytest.mark.parametrize("case", list(BOUNDED_ROTATIONS))
def test_pieces_within_bounds_of_unit_coordinates_are_accepted(case, method):
    robot, space, joint, (_, _, q0, q1) = _bounded_rotation_case(case)
    ji = space.joint(joint)
    lo, hi = space.joint_bounds(joint)
    group = lie_group(robot.model)
    for u in np.linspace(0, 1, 101):
        x = group.interpolate(q0, q1, u)[ji.q_slice]
        assert np.all((x >= lo) & (x <= hi))
    res = _validators(robot, space)[method].validate(StraightPath(space, q0, q1))
    assert res.valid, (case, res.failure and res.failure.message)


# -- planning on the nested-prismatic scene ---------------------------------------------
@pytest.fixture(scope="module")
def nested_prismatic_solution(tmp_path_factory):
    out = tmp_path_factory.mktemp("soundness") / "p.json"
    rc = main(["solve", str(DATA / "nested_prismatic.yaml"), "--seed", "1", "--output", str(out), "-q"])
    return rc, out


def test_solve_on_the_nested_prismatic_scene_goes_around_the_plate(nested_prismatic_solution, capsys):
    import json

    rc, out = nested_prismatic_solution
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["solved"] is True
    assert main(["check", str(DATA / "nested_prismatic.yaml"), str(out)]) == 0, capsys.readouterr()
    problem = load_problem(DATA / "nested_prismatic.yaml").build()
    oracle = DenseOracle(problem.robot)
    wps = [np.array(w, dtype=float) for w in doc["waypoints"]]
    assert len(wps) >= 2
    np.testing.assert_allclose(wps[0], problem.q_init, atol=1e-9)
    np.testing.assert_allclose(wps[-1], problem.q_goals[0], atol=1e-9)
    lo, hi = problem.space.lower, problem.space.upper
    for i, (a, b) in enumerate(zip(wps[:-1], wps[1:])):
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
        u = oracle.first_collision(a, b)
        assert u is None, f"piece {i} of the solution collides at u = {u:.6g}: {list(a)} -> {list(b)}"
