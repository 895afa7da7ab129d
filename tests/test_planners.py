"""Planners on the bundled ur5-obstacles problem, with independent path checks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from foliation.errors import PlanningError, UnknownNameError
from foliation.optimization.shortcut import PartialShortcutOptions, partial_shortcut, random_shortcut
from foliation.paths.path import PathVector, StraightPath
from foliation.planners import PlannerOptions, Roadmap, Status, make_planner
from foliation.problems import load_problem, resolve_problem


@pytest.fixture(scope="module")
def spec():
    return load_problem(resolve_problem("ur5-obstacles"))


def dense_collision_free(problem, path, max_move=1e-3):
    """Check a path against pinocchio directly: no body moves more than ``max_move`` m
    between two checked configurations (bounded with the reach of each joint)."""
    robot, space = problem.robot, problem.space
    model, gmodel = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    # max distance from any joint to any point it carries, for the displacement bound
    from foliation.model.reach import geometry_reach
    reach = geometry_reach(model, gmodel).max(axis=1)
    for piece in path.paths:
        dq = space.difference(piece.q0, piece.q1)
        move = sum(abs(dq[j.v_offset]) * reach[j.id] for j in space.joints)
        n = max(int(np.ceil(move / max_move)), 1)
        for i in range(n + 1):
            q = space.interpolate(piece.q0, piece.q1, i / n)
            if pin.computeCollisions(model, data, gmodel, gdata, q, True):
                return False
            if not space.within_bounds(q):
                return False
    return True


@pytest.mark.parametrize("planner,seed", [("birrt", 0), ("birrt", 1), ("diffusing", 0)])
def test_planner_solves_ur5_obstacles_with_valid_paths(spec, planner, seed):
    problem = spec.build()
    res = make_planner(planner, problem, PlannerOptions(time_limit=60)).solve(
        np.random.default_rng(seed))
    assert res.status is Status.SOLVED
    path = res.path
    assert space_close(problem.space, path.initial, problem.q_init)
    assert space_close(problem.space, path.end, problem.q_goals[0])
    assert dense_collision_free(problem, path)
    short = random_shortcut(problem, path, np.random.default_rng(seed))
    assert short.length <= path.length + 1e-12
    assert space_close(problem.space, short.initial, problem.q_init)
    assert space_close(problem.space, short.end, problem.q_goals[0])
    assert dense_collision_free(problem, short)
    partial = partial_shortcut(problem, short, np.random.default_rng(seed))
    assert partial.length <= short.length + 1e-12
    assert space_close(problem.space, partial.initial, problem.q_init)
    assert space_close(problem.space, partial.end, problem.q_goals[0])
    assert dense_collision_free(problem, partial)


def test_partial_shortcut_straightens_one_joint_and_keeps_the_others(spec):
    """The wrist turns 0.8 rad and back while the arm moves: moving the wrist alone
    removes the detour; the other joints keep their motion."""
    problem = spec.build()
    space = problem.space
    q0 = problem.q_init
    q2 = q0 + np.array([-0.3, -0.1, 0.1, 0.0, 0.0, 0.0])
    q1 = 0.5 * (q0 + q2)
    q1[5] += 0.8
    path = PathVector(space, [StraightPath(space, q0, q1), StraightPath(space, q1, q2)])
    assert problem.validator.validate(path).valid
    out = partial_shortcut(problem, path, np.random.default_rng(0),
                           PartialShortcutOptions(20, groups=(("ur5/wrist_3_joint",),)))
    ideal = space.distance(q0, q2)  # the wrist detour is most of the gap to the straight path
    assert out.length < ideal + 0.3 * (path.length - ideal)
    assert dense_collision_free(problem, out)
    assert space_close(space, out.initial, q0) and space_close(space, out.end, q2)
    t, qs = out.sample(0.01)
    assert np.max(qs[:, 5]) < q0[5] + 0.4, "the wrist detour is still there"
    for k in (0, 1, 2):  # the other joints still go straight from q0 to q2
        u = (qs[:, k] - q0[k]) / (q2[k] - q0[k])
        assert np.all(np.diff(u) >= -1e-9)
    with pytest.raises(UnknownNameError, match="wrist_3_joint"):
        partial_shortcut(problem, path, np.random.default_rng(0),
                         PartialShortcutOptions(1, groups=(("ur5/wrist3_joint",),)))
    with pytest.raises(ValueError, match="groups"):
        PartialShortcutOptions(groups=((),))


def space_close(space, a, b, tol=1e-9):
    return space.distance(a, b) < tol


def test_same_seed_same_path(spec):
    paths = []
    for _ in range(2):
        problem = spec.build()
        res = make_planner("birrt", problem, PlannerOptions(time_limit=60)).solve(
            np.random.default_rng(3))
        assert res.solved
        paths.append(np.array([p.end for p in res.path.paths]))
    assert paths[0].shape == paths[1].shape
    np.testing.assert_array_equal(paths[0], paths[1])


def test_iteration_limit_is_reported(spec):
    problem = spec.build()
    res = make_planner("birrt", problem, PlannerOptions(max_iterations=2)).solve(
        np.random.default_rng(0))
    assert res.status is Status.ITERATION_LIMIT
    assert res.path is None and res.stats.iterations == 2


def test_start_in_collision_raises(spec):
    problem = spec.build()
    problem.q_init = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # arm through the table/wall
    assert problem.validate_configuration(problem.q_init) is not None
    with pytest.raises(PlanningError, match="initial configuration"):
        make_planner("birrt", problem).solve(np.random.default_rng(0))


def test_roadmap_components_and_nearest(spec):
    problem = spec.build()
    rm = Roadmap(problem.space)
    a = rm.add_node(problem.q_init)
    b = rm.add_node(problem.q_goals[0])
    c = rm.add_node(problem.q_init + 0.01)
    assert rm.n_components == 3
    assert rm.nearest(problem.q_init + 0.002)[0] == a
    assert rm.nearest(problem.q_init, component=b) == [b]
    rm.add_edge(a, c, problem.steer(problem.q_init, problem.q_init + 0.01))
    assert rm.n_components == 2 and rm.connected(a, c) and not rm.connected(a, b)
    assert rm.nearest(problem.q_init, component=c, k=5) == [a, c]
    p = rm.path(c, a)
    assert p is not None and np.allclose(p.end, problem.q_init)


def test_roadmap_nodes_with_tag(spec):
    problem = spec.build()
    rm = Roadmap(problem.space)
    a = rm.add_node(problem.q_init, tag="x")
    b = rm.add_node(problem.q_goals[0], tag="x")
    c = rm.add_node(problem.q_init + 0.01, tag="y")
    assert rm.nodes_with_tag("x") == [a, b] and rm.nodes_with_tag("y") == [c]
    assert rm.nodes_with_tag("z") == []
    rm.add_edge(a, c, problem.steer(problem.q_init, problem.q_init + 0.01))
    assert rm.nodes_with_tag("x", exclude=c) == [b]
    assert rm.nodes_with_tag("y", exclude=a) == []


def test_batched_distance_matches_space(spec):
    from foliation.configuration import ConfigurationSpace
    from foliation.model import CompositeRobot, ModelSpec
    from foliation.model.resources import bundled_scenes_dir
    from foliation.planners.nearest import BatchDistance

    robot = CompositeRobot.build([
        ModelSpec("ur5", "package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf"),
        ModelSpec("ball", str(bundled_scenes_dir() / "pokeball.urdf"), root_joint="freeflyer",
                  kind="object")])
    space = ConfigurationSpace(robot.model, weights=np.r_[np.linspace(0.5, 1.5, 6), 1, 1, 1, 0.3, 0.3, 0.3])
    space.set_bounds("ball/root_joint", [-1, 1, -1, 1, -1, 1])
    rng = np.random.default_rng(0)
    Q = np.array([space.random(rng) for _ in range(50)])
    q = space.random(rng)
    bd = BatchDistance(space)
    np.testing.assert_allclose(bd(q, Q), [space.distance(q, x) for x in Q], rtol=1e-7, atol=1e-9)


