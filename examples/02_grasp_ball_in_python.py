"""The grasp-ball practical written in Python instead of a problem file.

Run: python examples/02_grasp_ball_in_python.py [--seed N]
"""

from __future__ import annotations

import argparse

import numpy as np

from foliation.collision import CollisionChecker  # noqa: F401  (see the README's API tour)
from foliation.configuration import ConfigurationSpace, reach_weights
from foliation.constraints import ComparisonType, ExplicitPose, ImplicitConstraint, RelativeTransformation
from foliation.manipulation import (
    ConstraintGraph,
    GraphMotions,
    ManipulationProblem,
    ManipulationRRT,
    MotionSettings,
)
from foliation.model import CompositeRobot, ModelSpec, geometry_reach
from foliation.planners import PlannerOptions

ERD = "package://example-robot-data/robots/ur_description"


def build():
    robot = CompositeRobot.build([
        ModelSpec("ur5", f"{ERD}/urdf/ur5_gripper.urdf", f"{ERD}/srdf/ur5_gripper.srdf"),
        ModelSpec("pokeball", "package://foliation/scenes/pokeball.urdf", root_joint="freeflyer",
                  kind="object"),
        ModelSpec("ground", "package://foliation/scenes/ground.urdf", kind="environment"),
    ])
    space = ConfigurationSpace(robot.model)
    space.set_weights(reach_weights(space, geometry_reach(robot.model, robot.collision_model)))
    space.set_bounds("pokeball/root_joint", [-0.4, 0.4, -0.4, 0.4, -0.1, 2] + [-1.0001, 1.0001] * 4)

    # the ball in the gripper: its pose is computed from the arm (explicit constraint)
    grasp = ExplicitPose(space, "pokeball/root_joint", "ur5/wrist_3_joint",
                         [0, 0.137, 0, 0.5, 0.5, -0.5, 0.5], name="grasp")
    # the ball on the ground (z, rx, ry: constant) and where (x, y, rz: a leaf per value)
    on_ground = [0, 0, 0.025, 0, 0, 0, 1]
    placement = ImplicitConstraint(
        RelativeTransformation(space, "world", "pokeball/root_joint", offset1=on_ground,
                               mask=[0, 0, 1, 1, 1, 0]), name="placement")
    complement = ImplicitConstraint(
        RelativeTransformation(space, "world", "pokeball/root_joint", offset1=on_ground,
                               mask=[1, 1, 0, 0, 0, 1]),
        ComparisonType.EQUALITY, constant_rhs=False, name="placement/complement")

    graph = ConstraintGraph(robot, space, MotionSettings(projector="progressive", projector_step=0.1))
    graph.add_state("grasp", [grasp])
    graph.add_state("placement", [placement])
    graph.add_transition("transit", "placement", "placement", constraints=[complement])
    graph.add_transition("grasp-ball", "placement", "grasp", constraints=[complement])
    graph.add_transition("transfer", "grasp", "grasp")
    graph.add_transition("release-ball", "grasp", "placement")

    motions = GraphMotions(graph)    # each transition's solvers, projector, checker, validator
    q = np.array([0, -1.57, 1.57, 0, 0, 0, 0.3, 0, 0.025, 0, 0, 0, 1.0])
    q_init = motions.project_onto_state(q, "placement").q
    q[7] = 0.2
    q_goal = motions.project_onto_state(q, "placement").q
    return ManipulationProblem(graph, q_init, [q_goal], name="grasp-ball", motions=motions)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    problem = build()
    result = ManipulationRRT(problem, PlannerOptions(time_limit=60)).solve(np.random.default_rng(args.seed))
    print(result.status.value, f"{result.stats.cpu_time_s:.2f} s CPU", result.transitions)
    for name, s in result.transition_stats.items():
        print(f"  {name:14s} chosen {s['chosen']:4d}  success {s['success']:4d}  failures {s['failures']}")
    return 0 if result.solved else 1


if __name__ == "__main__":
    raise SystemExit(main())
