"""Constraint graph and Manipulation RRT on the course practical, with an independent
check of the solution written against pinocchio directly."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from foliation.cli.main import main
from foliation.errors import FoliationError, PlanningError
from foliation.manipulation.graph import StateMembershipError
from foliation.problems import load_problem, resolve_problem

from conftest import fine_samples

T_GRASP = pin.XYZQUATToSE3(np.array([0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]))


@pytest.fixture(scope="module")
def problem():
    return load_problem(resolve_problem("grasp-ball")).build()


def ball_pose(model, data, q):
    pin.framesForwardKinematics(model, data, q)
    return data.oMi[model.getJointId("pokeball/root_joint")]


def independent_check(problem, doc, max_move=1e-3, tol=1e-3):
    """Ball at rest on the ground outside grasp segments, rigidly in the gripper inside
    them, no collision (all pairs, but the held ball against the wrist's last link) with
    no body moving more than ``max_move`` between two checks."""
    robot, space = problem.robot, problem.space
    model, gmodel = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    wrist = model.getJointId("ur5/wrist_3_joint")
    ball = model.getJointId("pokeball/root_joint")
    from foliation.model.reach import geometry_reach
    reach = geometry_reach(model, gmodel).max(axis=1)
    W = np.array(doc["waypoints"])
    for seg in doc["segments"]:
        i0, i1 = seg["waypoints"]
        held = seg["state"] == "grasp"
        active = np.ones(len(gmodel.collisionPairs), dtype=bool)
        if held:
            for k, cp in enumerate(gmodel.collisionPairs):
                js = {gmodel.geometryObjects[cp.first].parentJoint, gmodel.geometryObjects[cp.second].parentJoint}
                if js == {wrist, ball}:
                    active[k] = False
        for k, on in enumerate(active):
            (gdata.activateCollisionPair if on else gdata.deactivateCollisionPair)(k)
        M0 = ball_pose(model, data, W[i0])
        for a, b in zip(W[i0:i1], W[i0 + 1:i1 + 1]):
            for q in fine_samples(space, reach, a, b, max_move):
                M = ball_pose(model, data, q)
                if held:
                    rel = data.oMi[wrist].inverse() * M
                    err = pin.log6(rel.inverse() * T_GRASP).vector
                else:
                    err = pin.log6(M0.inverse() * M).vector
                    assert abs(M.translation[2] - 0.025) < tol, "ball not on the ground"
                assert np.abs(err).max() < tol, f"ball moved in segment {seg['transition']}"
                assert not pin.computeCollisions(model, data, gmodel, gdata, q, True), \
                    f"collision in segment {seg['transition']}"
    return True


@pytest.mark.parametrize("seed", [1, 5])
def test_solve_grasp_ball_and_check(solved_file, problem, seed):
    out = solved_file("grasp-ball", seed)
    doc = json.loads(out.read_text())
    assert doc["solved"]
    names = {s["transition"] for s in doc["segments"]}
    assert names <= {"transit", "grasp-ball", "transfer", "release-ball"}
    assert {s["state"] for s in doc["segments"]} <= {"grasp", "placement"}
    assert len(doc["samples"]["states"]) == len(doc["samples"]["t"])
    assert set(doc["stats"]["transitions"]) == {"transit", "grasp-ball", "transfer", "release-ball"}
    # the shortcut along transitions never lengthens the path
    assert doc["stats"]["length"] <= doc["stats"]["length_before_optimization"] + 1e-9
    assert main(["check", "grasp-ball", str(out)]) == 0
    assert independent_check(problem, doc)


def test_manipulation_trajectory_stops_where_the_state_changes(solved_file):
    """Projected segments are many short straight pieces: the trajectory runs through
    them and through changes of transition within one state, and stands still where the
    state changes (the grasp, the release) and at corners that stay sharp only."""
    from foliation.optimization.trajectory import read_trajectory

    out = solved_file("grasp-ball", 1)
    tf = out.with_name("traj.json")
    doc, traj = json.loads(out.read_text()), read_trajectory(tf)
    pieces = len(doc["waypoints"]) - 1
    stops = traj.stats["stops"]
    assert stops < pieces / 10, f"{stops} stops for {pieces} pieces"
    assert doc["stats"]["trajectory"]["stops"] == stops

    def runs(labels):
        return [a for i, a in enumerate(labels) if i == 0 or labels[i - 1] != a]
    assert runs([(g.transition, g.state) for g in traj.segments]) == \
        runs([(g["transition"], g["state"]) for g in doc["segments"]])
    changes = 0
    for a, b in zip(traj.segments[:-1], traj.segments[1:]):
        if a.state != b.state:
            k = round(a.t1 / traj.dt)
            assert traj.t[k] == pytest.approx(a.t1)
            assert np.all(traj.v[k] == 0), f"moving between {a.state} and {b.state}"
            changes += 1
    assert changes == 2 and stops >= changes + 2
    assert np.all(np.abs(traj.v) <= traj.velocity_limit * (1 + 1e-6))
    assert np.all(np.abs(traj.a) <= traj.acceleration_limit * (1 + 1e-6))


def test_check_rejects_teleported_ball(tmp_path, solved_file):
    out = solved_file("grasp-ball", 1)
    doc = json.loads(out.read_text())
    # move the ball by 5 cm in the middle of the first placement segment, consistently in
    # waypoints and samples: a jump the ball cannot make at rest
    seg = next(s for s in doc["segments"] if s["state"] == "placement")
    i0, i1 = seg["waypoints"]
    mid = (i0 + i1) // 2
    for w in doc["waypoints"][mid:i1 + 1]:
        w[7] += 0.05
    from foliation.problems.pathfile import path_from_document
    pb = load_problem(resolve_problem("grasp-ball")).build()
    path = path_from_document(pb.space, doc)
    t, q = path.sample(doc["samples"]["step"])
    doc["samples"]["t"], doc["samples"]["q"] = t.tolist(), q.tolist()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["check", "grasp-ball", str(bad)]) == 1


def test_same_seed_same_solution(problem):
    from foliation.manipulation.planner import ManipulationRRT
    from foliation.planners import PlannerOptions

    sols = []
    for _ in range(2):
        pb = load_problem(resolve_problem("grasp-ball")).build()
        r = ManipulationRRT(pb, PlannerOptions(time_limit=60)).solve(np.random.default_rng(1))
        assert r.solved
        sols.append((r.transitions, np.array([e.path.end for e in r.edges])))
    assert sols[0][0] == sols[1][0]
    np.testing.assert_array_equal(sols[0][1], sols[1][1])


def test_graph_operations(problem):
    g, m = problem.graph, problem.motions
    q0 = problem.q_init
    assert g.state_of(q0).name == "placement"
    rng = np.random.default_rng(0)
    # a grasp configuration on the leaf of q0 (ball still at its place)
    for _ in range(200):
        res = m.generate_target("grasp-ball", q0, problem.space.random(rng))
        if res.success:
            break
    assert res.success
    qg = res.q
    assert g.state_of(qg).name == "grasp"           # grasp is tested first
    np.testing.assert_allclose(qg[6:9], q0[6:9], atol=1e-4)
    assert m.same_leaf("grasp-ball", q0, qg)
    # a configuration with the ball elsewhere is on another leaf
    q_other = q0.copy()
    q_other[7] += 0.1
    assert not m.same_leaf("transit", q0, q_other)
    proj = m.transition_path("transit", q0, q_other)
    assert not proj.complete or proj.path.end[7] == pytest.approx(q0[7])
    assert [t.name for t in g.transitions_between(g.state("grasp"), g.state("placement"))] == ["release-ball"]


def test_state_membership_error_names_closest(problem):
    q = problem.q_init.copy()
    q[8] = 0.3  # ball floating in the air, not in the gripper
    with pytest.raises(StateMembershipError, match="closest is 'placement'"):
        problem.graph.state_of(q)


def test_collision_semantics_per_transition(problem):
    pairs = problem.robot.collision_pairs
    off = lambda t: {str(pairs[k]) for k in np.nonzero(~problem.motions.collision_checker(t).active)[0]}
    transfer = off("transfer")
    assert transfer and all("pokeball" in p for p in transfer)
    assert any("wrist_3_link" in p for p in transfer)
    # the resting ball is not checked against the world, but is against the gripper
    transit = off("transit")
    assert any("ground" in p for p in transit)
    assert not any("tool0" in p or "wrist" in p for p in transit)
    assert not off("grasp-ball") & transfer


def test_start_in_no_state_is_an_error(tmp_path):
    pb = load_problem(resolve_problem("grasp-ball")).build()
    pb.q_init = pb.q_init.copy()
    pb.q_init[8] = 0.5
    from foliation.manipulation.planner import ManipulationRRT
    with pytest.raises(PlanningError, match="in no state"):
        ManipulationRRT(pb).solve(np.random.default_rng(0))


def test_unknown_state_in_graph_is_reported(tmp_path):
    import yaml
    src = resolve_problem("grasp-ball")
    d = yaml.safe_load(src.read_text())
    for m in d["models"]:
        if not m["urdf"].startswith("package://"):
            m["urdf"] = str(src.parent / m["urdf"])
    d["graph"]["transitions"][0]["to"] = "placment"
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(FoliationError, match=r"transitions\[0\]\.to: unknown state 'placment'.*'placement'"):
        load_problem(p).build()


def _run_example(name, *args):
    import runpy
    from pathlib import Path

    ex = Path(__file__).parent.parent / "examples" / name
    return runpy.run_path(str(ex))["main"](list(args))


def test_by_hand_example_runs():
    assert _run_example("04_grasp_ball_by_hand.py", "--seed", "0") == 0


def test_python_problem_example_runs():
    assert _run_example("02_grasp_ball_in_python.py", "--seed", "1") == 0


def test_goal_state_instead_of_configurations():
    from foliation.manipulation.planner import ManipulationProblem, ManipulationRRT
    from foliation.planners import PlannerOptions

    pb = load_problem(resolve_problem("grasp-ball")).build()
    goal = ManipulationProblem(pb.graph, pb.q_init, [], goal_state="grasp")
    res = ManipulationRRT(goal, PlannerOptions(time_limit=60)).solve(np.random.default_rng(0))
    assert res.solved
    assert pb.graph.state_of(res.path.end).name == "grasp"
    assert pb.graph.state_of(res.path.initial).name == "placement"


@pytest.mark.parametrize("seed", [1, 3])
def test_factory_solution_passes_check(tmp_path, seed):
    """Edges meet their nodes exactly, also through chains of sub-transitions (the
    projected end of a path is joined to the node it connects to)."""
    out = tmp_path / "path.json"
    assert main(["solve", "grasp-ball-factory", "--seed", str(seed), "--time-limit", "60",
                 "-o", str(out), "-q"]) == 0
    assert main(["check", "grasp-ball-factory", str(out)]) == 0
