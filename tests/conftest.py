"""Shared fixtures: the two reference scenes of the foundation layer.

* ``ur5-obstacles``: the joint-limited UR5 with its SRDF, and three obstacle models
  (``obstacles``, ``table``, ``wall``) anchored at the origin as ``environment``.
* ``ur5-pokeball``: the UR5 with gripper, a pokeball on a free-flyer (``object``) and the
  ground (``environment``); the ball's translation is bounded to
  x, y in [-0.4, 0.4], z in [-0.1, 2].

Robots are built once per session (loading meshes is the slow part); configuration
spaces are cheap, and tests that change bounds or weights build their own with
:func:`make_space`. Solutions that several test files read are solved once per test
process by :func:`solved_file`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from foliation.configuration import ConfigurationSpace, reach_weights
from foliation.model import CompositeRobot, ModelSpec, geometry_reach
from foliation.model.resources import bundled_scenes_dir

# Property tests draw the same examples on every run (derandomized: the suite passes or
# fails the same way each time, on any number of test processes) and never time their
# examples or the drawing of them: a busy machine changes no outcome. Test-level settings
# made after this inherit it.
settings.register_profile("foliation", derandomize=True, database=None, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("foliation")

UR = "package://example-robot-data/robots/ur_description/"
UR5_URDF = UR + "urdf/ur5_joint_limited_robot.urdf"
UR5_SRDF = UR + "srdf/ur5_joint_limited_robot.srdf"
UR5_GRIPPER_URDF = UR + "urdf/ur5_gripper.urdf"
UR5_GRIPPER_SRDF = UR + "srdf/ur5_gripper.srdf"
SCENES = bundled_scenes_dir()

BALL_JOINT = "pokeball/root_joint"
BALL_TRANSLATION_BOUNDS = (-0.4, 0.4, -0.4, 0.4, -0.1, 2.0)

# A 2 mm thick plate, close to the UR5 (written by the ``plate_urdf`` fixture).
PLATE_URDF = """<?xml version="1.0"?>
<robot name="plate">
  <link name="plate_link">
    <collision>
      <origin xyz="{x} {y} {z}"/>
      <geometry><box size="{sx} {sy} {sz}"/></geometry>
    </collision>
  </link>
</robot>
"""
PLATE_THICKNESS = 0.002


def ur5_obstacles_specs() -> list[ModelSpec]:
    specs = [ModelSpec("ur5", UR5_URDF, UR5_SRDF)]
    specs += [ModelSpec(name, SCENES / f"{name}.urdf", kind="environment")
              for name in ("obstacles", "table", "wall")]
    return specs


def ur5_pokeball_specs() -> list[ModelSpec]:
    return [
        ModelSpec("ur5", UR5_GRIPPER_URDF, UR5_GRIPPER_SRDF),
        ModelSpec("pokeball", SCENES / "pokeball.urdf", SCENES / "pokeball.srdf",
                  root_joint="freeflyer", kind="object"),
        ModelSpec("ground", SCENES / "ground.urdf", SCENES / "ground.srdf", kind="environment"),
    ]


def make_space(robot: CompositeRobot) -> ConfigurationSpace:
    """A configuration space with reach-based distance weights (and the ball's bounds)."""
    space = ConfigurationSpace(robot.model)
    space.set_weights(reach_weights(space, geometry_reach(robot.model, robot.collision_model)))
    if BALL_JOINT in space.joint_names:
        space.set_bounds(BALL_JOINT, BALL_TRANSLATION_BOUNDS)
    return space


@pytest.fixture(scope="session")
def ur5_obstacles() -> CompositeRobot:
    return CompositeRobot.build(ur5_obstacles_specs())


@pytest.fixture(scope="session")
def ur5_pokeball() -> CompositeRobot:
    return CompositeRobot.build(ur5_pokeball_specs())


@pytest.fixture(scope="session")
def ur5_obstacles_space(ur5_obstacles) -> ConfigurationSpace:
    """Shared, read only: do not change its bounds or weights."""
    return make_space(ur5_obstacles)


@pytest.fixture(scope="session")
def pokeball_space(ur5_pokeball) -> ConfigurationSpace:
    """Shared, read only: do not change its bounds or weights."""
    return make_space(ur5_pokeball)


def write_plate(folder: Path) -> Path:
    """A 2 mm thick, 30 cm wide vertical plate, 0.4 m in front of the robot's base."""
    urdf = folder / "plate.urdf"
    urdf.write_text(PLATE_URDF.format(x=0.4, y=0.0, z=0.35, sx=PLATE_THICKNESS, sy=0.3, sz=0.3))
    return urdf


@pytest.fixture(scope="session")
def plate_urdf(tmp_path_factory) -> Path:
    return write_plate(tmp_path_factory.mktemp("plate"))


@pytest.fixture(scope="session")
def ur5_plate(plate_urdf) -> CompositeRobot:
    """The UR5 and the thin plate."""
    return CompositeRobot.build([
        ModelSpec("ur5", UR5_URDF, UR5_SRDF),
        ModelSpec("plate", plate_urdf, kind="environment"),
    ])


@pytest.fixture(scope="session")
def pokeball_plate(plate_urdf) -> CompositeRobot:
    """The ur5-pokeball scene and the thin plate (the ball is a free-flyer)."""
    return CompositeRobot.build(ur5_pokeball_specs() + [
        ModelSpec("plate", plate_urdf, kind="environment"),
    ])


@pytest.fixture(scope="session")
def planned():
    """ur5-obstacles and a shortened bi-RRT path of it (seed 3), shared by the trajectory
    tests."""
    from foliation.optimization.shortcut import ShortcutOptions, random_shortcut
    from foliation.planners.rrt import make_planner
    from foliation.problems import load_problem, resolve_problem

    spec = load_problem(resolve_problem("ur5-obstacles"))
    problem = spec.build()
    rng = np.random.default_rng(3)
    result = make_planner("birrt", problem, spec.planner.options).solve(rng)
    assert result.solved
    return problem, random_shortcut(problem, result.path, rng, ShortcutOptions(50))


@pytest.fixture(scope="session")
def solved_file(tmp_path_factory) -> Callable[[str, int], Path]:
    """``solved_file(problem, seed)``: the path file of
    ``foliation solve PROBLEM --seed SEED --time-limit 60 -o path.json --trajectory traj.json``
    (the trajectory file beside it), solved once per test process and kept for every test
    that asks again. Shared: read the files, never write them."""
    from foliation.cli.main import main

    solved: dict[tuple[str, int], Path] = {}

    def solve(problem: str, seed: int) -> Path:
        if (problem, seed) not in solved:
            d = tmp_path_factory.mktemp(f"solved-{problem}-{seed}")
            out = d / "path.json"
            rc = main(["solve", problem, "--seed", str(seed), "--time-limit", "60", "-o", str(out),
                       "--trajectory", str(d / "traj.json"), "-q"])
            assert rc == 0, f"{problem} not solved with seed {seed}"
            solved[problem, seed] = out
        return solved[problem, seed]

    return solve


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def plane_space() -> ConfigurationSpace:
    """C = R^2 from two prismatic joints ``x`` and ``y``, bounds [-5, 5]."""
    import pinocchio as pin

    m = pin.Model()
    j = m.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    m.addJoint(j, pin.JointModelPY(), pin.SE3.Identity(), "y")
    m.lowerPositionLimit[:] = -5
    m.upperPositionLimit[:] = 5
    return ConfigurationSpace(m)


def fine_samples(space, reach, a, b, max_move):
    """Configurations along the straight piece ``a -> b`` close enough that no body moves
    more than ``max_move`` (m) between two of them: each joint's motion times the reach of
    what it carries (plus 1 m per unit of a free-flyer's motion)."""
    dq = space.difference(a, b)
    move = sum(np.linalg.norm(dq[j.v_slice]) * (reach[j.id] + (1 if j.type == "freeflyer" else 0))
               for j in space.joints)
    n = max(int(np.ceil(move / max_move)), 1)
    return [space.interpolate(a, b, k / n) for k in range(n + 1)]
