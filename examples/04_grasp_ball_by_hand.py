"""Solve grasp-ball by hand with the graph operations (the course's second exercise).

On each side (start and goal):

1. project a random configuration onto a *pregrasp* of the lying ball (the gripper 10 cm
   back along its approach axis), on the ball's leaf;
2. ``transit`` from the start configuration to the pregrasp;
3. ``grasp-ball`` from the pregrasp to the grasp that ``generate_target`` finds next to it.

Then ``transfer`` between the two grasps, and concatenate: start -> pregrasp -> grasp ->
(carry) -> grasp -> pregrasp -> goal, the goal side travelled backwards. Random guesses
are drawn until every path is valid (projected continuously and collision free).

Run: python examples/04_grasp_ball_by_hand.py [--seed N]
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from foliation.constraints import ExplicitPose, ImplicitConstraint, RelativeTransformation
from foliation.paths import PathVector
from foliation.problems import load_problem, resolve_problem
from foliation.solver import Solver

PREGRASP = [0, 0.237, 0, 0.5, 0.5, -0.5, 0.5]   # the grasp, 10 cm further along the wrist's y


def approach(problem, q_leaf, rng, tries=200):
    """Paths ``q_leaf -> pregrasp -> grasp`` with the ball lying still, or None."""
    m, space = problem.motions, problem.space
    ball = space.joint("pokeball/root_joint")
    T_ball = pin.XYZQUATToSE3(q_leaf[ball.q_slice])
    pregrasp = Solver(space, [ImplicitConstraint(RelativeTransformation(
        space, "ur5/wrist_3_joint", "pokeball/root_joint", offset1=PREGRASP))],
        explicit=[ExplicitPose(space, "pokeball/root_joint", None, T_ball)])
    checker = m.collision_checker("transit")
    for _ in range(tries):
        pre = pregrasp.solve(space.random(rng))
        if not pre.success or checker.in_collision(pre.q):
            continue
        to_pre = m.validate_transition_path("transit", q_leaf, pre.q)
        if not to_pre.valid:
            continue
        grasp = m.generate_target("grasp-ball", pre.q, pre.q)     # the grasp next to it
        if not grasp.success:
            continue
        to_grasp = m.validate_transition_path("grasp-ball", pre.q, grasp.q)
        if to_grasp.valid:
            return grasp.q, PathVector(space, [to_pre.path, to_grasp.path])
    return None


def solve_by_hand(problem, rng, attempts=20):
    g, m = problem.graph, problem.motions
    q_init, q_goal = problem.q_init, problem.q_goals[0]
    for _ in range(attempts):
        start, end = approach(problem, q_init, rng), approach(problem, q_goal, rng)
        if start is None or end is None:
            continue
        (q1, path1), (q2, path2) = start, end
        carry = m.validate_transition_path("transfer", q1, q2)
        if carry.valid:
            print(f"states: {g.state_of(q_init).name} -> {g.state_of(q1).name} -> "
                  f"{g.state_of(q2).name} -> {g.state_of(q_goal).name}")
            return PathVector(problem.space, [path1, carry.path, path2.reversed()])
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    problem = load_problem(resolve_problem("grasp-ball")).build()
    path = solve_by_hand(problem, np.random.default_rng(args.seed))
    if path is None:
        print("no solution found by hand")
        return 1
    print(f"solved by hand: {len(path)} pieces, length {path.length:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
