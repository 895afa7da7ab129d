"""HPP's construction-set benchmark, bundled in two forms: the goal as HPP's configuration
(``construction-set``) and as constraints (``construction-set-assembly``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from foliation.problems import load_problem, resolve_problem

ARM = [math.pi / 6, -math.pi / 2, math.pi / 2, 0, 0, 0]
C = math.sqrt(2) / 2
LEVEL = [0, 0, 0, 1]
INITIAL = ARM + ARM + [0, -0.08, 0.025, *LEVEL, -0.05, -0.16, 0.025, *LEVEL,
                       0.45, -0.16, 0.025, *LEVEL, 0.5, -0.08, 0.025, *LEVEL]
GOAL = ARM + ARM + [-0.0620214, -0.15, 0.025, C, 0, -C, 0, 0.0620214, -0.15, 0.025, C, 0, C, 0,
                    0, -0.15, 0.025, *LEVEL, 0.5, -0.08, 0.025, *LEVEL]
ASSEMBLED = "cylinder0/magnet0 grasps sphere0/magnet : cylinder0/magnet1 grasps sphere1/magnet"


@pytest.fixture(scope="module", params=["construction-set", "construction-set-assembly"])
def problem(request):
    return load_problem(resolve_problem(request.param)).build()


def test_models_bounds_and_initial_configuration(problem):
    assert problem.robot.joint_names[:6] == [f"r0/{j}_joint" for j in
                                              ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1",
                                               "wrist_2", "wrist_3")]
    np.testing.assert_allclose(problem.q_init, INITIAL, atol=1e-12)
    lo, hi = problem.space.lower, problem.space.upper
    for r in (0, 6):
        assert (lo[r], hi[r]) == pytest.approx((-math.pi, 4))
        assert (lo[r + 1], hi[r + 1]) == pytest.approx((-math.pi, 0))
        assert (lo[r + 2], hi[r + 2]) == pytest.approx((-2.6, 2.6))
    r1 = problem.robot.model.jointPlacements[problem.robot.joint_id("r1/shoulder_pan_joint")]
    np.testing.assert_allclose(r1.translation[:2], [0.25, 0], atol=1e-12)
    assert problem.graph.state_of(problem.q_init).name == "free"
    problem.check_queries()


def test_the_graph_has_hpp_s_possible_grasps(problem):
    names = {s.name for s in problem.graph.states if not s.waypoint}
    assert ASSEMBLED in names
    assert not any("cylinder0/magnet0 grasps sphere1" in n or "cylinder0/magnet1 grasps sphere0" in n
                   or "r0/gripper grasps sphere0/magnet" in n for n in names)
    # each arm any sphere or cylinder handle (not both arms the same), magnets one sphere each
    arms = 1 + 4 + 4 + 4 * 3
    assert len(names) == arms * 2 * 2


def test_the_goal_as_a_configuration():
    p = load_problem(resolve_problem("construction-set")).build()
    assert len(p.q_goals) == 1
    np.testing.assert_allclose(p.q_goals[0], GOAL, atol=1e-12)
    assert p.graph.state_of(p.q_goals[0]).name == ASSEMBLED


def test_the_goal_as_constraints():
    p = load_problem(resolve_problem("construction-set-assembly")).build()
    assert len(p.q_goals) == 0 and len(p.goal_sets) == 1
    rng = np.random.default_rng(1)
    q = None
    for _ in range(20):
        q = p.goal_sets[0].sample(rng)
        if q is not None:
            break
    assert q is not None
    assert p.graph.state_of(q).name == ASSEMBLED
    np.testing.assert_allclose(q[:12], ARM + ARM, atol=1e-4)
    assert abs(q[26 + 2] - 0.025) < 1e-3  # cylinder0 on the ground
