"""Inverse kinematics: solve_ik, the constraint sampler's projection, and `foliation ik`."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml

import foliation
from foliation.cli.main import main
from foliation.ik import ConstraintSampler, PoseTarget, solve_ik
from foliation.problems import load_problem, resolve_problem

FRAME = "ur5/tool0"
THRESHOLD = 1e-4


@pytest.fixture(scope="module")
def ur5():
    return load_problem(resolve_problem("ur5-obstacles")).build()


@pytest.fixture(scope="module")
def grasp_ball():
    return load_problem(resolve_problem("grasp-ball")).build()


def _pose(problem, q, frame=FRAME) -> np.ndarray:
    """[x y z qx qy qz qw] of ``frame`` at ``q`` (pinocchio, independently of foliation)."""
    m = problem.space.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    return pin.SE3ToXYZQUAT(d.oMf[m.getFrameId(frame)]).copy()


def _rows(problem, q, pose, frame=FRAME) -> np.ndarray:
    """Position of the frame in the target frame and rotation vector from the target."""
    E = pin.XYZQUATToSE3(np.asarray(pose)).actInv(pin.XYZQUATToSE3(_pose(problem, q, frame)))
    return np.concatenate([E.translation, pin.log3(E.rotation)])


def _valid_targets(problem, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = problem.space.random(rng)
        if problem.validate_configuration(q) is None:
            out.append((q, _pose(problem, q)))
    return out


def _assert_valid(problem, q, pose, mask=(1,) * 6):
    assert np.abs(_rows(problem, q, pose)[np.array(mask, dtype=bool)]).max() <= THRESHOLD
    assert problem.space.within_bounds(q)
    assert problem.validate_configuration(q) is None


def test_toplevel_exports():
    assert foliation.solve_ik is solve_ik and foliation.PoseTarget is PoseTarget
    assert foliation.IKResult.__name__ == "IKResult"


def test_solve_ik_reaches_reachable_poses_with_valid_configurations(ur5):
    solved = 0
    for k, (_q0, pose) in enumerate(_valid_targets(ur5, 12, seed=5)):
        res = solve_ik(ur5, [PoseTarget(FRAME, pose)], np.random.default_rng(k), restarts=20)
        for q in res.solutions:
            _assert_valid(ur5, q, pose)
        solved += res.success
    assert solved >= 11


def test_full_circle_joints_cross_the_seam(ur5):
    # a target whose configuration has joints near +-pi: a solver clamping at the bounds
    # stops there; the sampler iterates across and wraps the angles back
    q0 = np.array([3.0, -1.2, 1.4, -3.05, 1.2, 3.1])
    assert ur5.validate_configuration(q0) is None
    pose = _pose(ur5, q0)
    sampler = ConstraintSampler(ur5.space, [PoseTarget(FRAME, pose).constraint(ur5.space)],
                                ur5.validate_configuration)
    start = q0.copy()
    start[[0, 3, 5]] = [-3.0, 3.0, -3.1]  # the same angles up to 2 pi, just across the seam
    start[[0, 3, 5]] += 0.1 * np.array([-1, 1, -1])
    res = sampler.project(start)
    assert res.success
    _assert_valid(ur5, res.q, pose)
    assert ur5.space.distance(res.q, q0) < 1e-2


def test_n_solutions_distinct_and_valid(ur5):
    _q0, pose = _valid_targets(ur5, 1, seed=11)[0]
    res = solve_ik(ur5, [PoseTarget(FRAME, pose, mask=(1, 1, 1, 0, 0, 0))], np.random.default_rng(3),
                   n_solutions=3, restarts=40)
    assert len(res.solutions) == 3
    for q in res.solutions:
        _assert_valid(ur5, q, pose, mask=(1, 1, 1, 0, 0, 0))
    for i in range(3):
        for j in range(i):
            assert ur5.space.distance(res.solutions[i], res.solutions[j]) > 1e-3


def test_same_seed_same_result(ur5):
    _q0, pose = _valid_targets(ur5, 1, seed=12)[0]
    a = solve_ik(ur5, [PoseTarget(FRAME, pose)], np.random.default_rng(9), n_solutions=2)
    b = solve_ik(ur5, [PoseTarget(FRAME, pose)], np.random.default_rng(9), n_solutions=2)
    assert a.attempts == b.attempts and a.failures == b.failures
    assert len(a.solutions) == len(b.solutions) >= 1
    for qa, qb in zip(a.solutions, b.solutions, strict=True):
        assert np.array_equal(qa, qb)


def test_unreachable_reason_names_causes(ur5):
    res = solve_ik(ur5, [PoseTarget(FRAME, [3.0, 0, 0.5, 0, 0, 0, 1])], np.random.default_rng(0), restarts=5)
    assert not res.success and res.attempts == 5
    assert sum(res.failures.values()) == 5
    assert "projection" in res.reason and "5 attempt(s)" in res.reason


def test_state_configurations_lie_in_the_state(grasp_ball):
    from foliation.validation.validators import validate_configuration

    pb = grasp_ball
    q_init = pb.q_init
    st = pb.graph.state("placement")
    checker = pb.state_checker(st)
    assert pb.graph.in_state(q_init, st)
    # move the arm only: a tool pose of another arm configuration, ball where it lies
    rng = np.random.default_rng(2)
    arm = [ji for ji in pb.space.joints if ji.name.startswith("ur5/")]
    for _ in range(200):
        q = q_init.copy()
        r = pb.space.random(rng)
        for ji in arm:
            q[ji.q_slice] = r[ji.q_slice]
        if validate_configuration(pb.space, checker, q) is None:
            break
    pose = _pose(pb, q)
    res = solve_ik(pb, [PoseTarget(FRAME, pose)], np.random.default_rng(0), restarts=30, q_start=q_init,
                   state="placement")
    assert res.success
    for s in res.solutions:
        assert pb.graph.in_state(s, st)
        assert np.abs(_rows(pb, s, pose)).max() <= THRESHOLD
        assert pb.space.within_bounds(s)
        assert validate_configuration(pb.space, checker, s) is None


# -- the command line ---------------------------------------------------------------------

def _args(pose, *extra):
    return ["ik", "ur5-obstacles", "--frame", FRAME, "--pose", *[repr(float(x)) for x in pose], *extra]


def test_cli_reachable_pose_yaml_and_json(ur5, tmp_path, capsys):
    _q0, pose = _valid_targets(ur5, 1, seed=21)[0]
    out = tmp_path / "ik.yaml"
    assert main(_args(pose, "--seed", "1", "-o", str(out))) == 0
    text = capsys.readouterr().out
    assert "ur5/shoulder_pan_joint" in text and "position error" in text
    doc = yaml.safe_load(out.read_text())
    assert doc["status"] == "solved" and len(doc["goals"]) == 1
    # a goals entry of a problem file: joint names -> values
    q = np.array([doc["goals"][0][ji.name] for ji in ur5.space.joints])
    _assert_valid(ur5, q, pose)
    assert main(_args(pose, "--seed", "1", "--json")) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["goals"] == doc["goals"] and j["errors"][0]["worst_row"] <= THRESHOLD


def test_cli_position_only(ur5, capsys, tmp_path):
    _q0, pose = _valid_targets(ur5, 1, seed=22)[0]
    out = tmp_path / "ik.json"
    assert main(_args(pose, "--mask", "1", "1", "1", "0", "0", "0", "--solutions", "2", "--no-from-initial",
                      "-o", str(out))) == 0
    doc = json.loads(out.read_text())
    assert doc["mask"] == [1, 1, 1, 0, 0, 0] and len(doc["goals"]) == 2
    for g in doc["goals"]:
        q = np.array([g[ji.name] for ji in ur5.space.joints])
        _assert_valid(ur5, q, pose, mask=(1, 1, 1, 0, 0, 0))


def test_cli_unreachable_exits_1_with_reason(capsys):
    assert main(_args([3.0, 0.0, 0.5, 0, 0, 0, 1], "--restarts", "3")) == 1
    err = capsys.readouterr().err
    assert "no configuration found" in err and "projection" in err and "4 attempt(s)" in err


@pytest.mark.parametrize("extra, message", [
    (["--frame", "tool0"], "did you mean 'ur5/tool0'"),
    (["--pose", "0.4", "0.2", "0.5", "0", "1", "0", "1"], "unit quaternion"),
    (["--pose", "0.4", "0.2", "0.5", "0", "0", "0", "0"], "unit quaternion"),
    (["--pose", "0.4", "0.2", "0.5", "0", "1", "0"], "expected 7 arguments"),
    (["--pose", "0.4", "0.2", "nan", "0", "1", "0", "0"], "finite number"),
    (["--mask", "1", "1", "1", "0", "0"], "expected 6 arguments"),
    (["--mask", "1", "1", "1", "0", "0", "2"], "expected 0 or 1"),
    (["--mask", "0", "0", "0", "0", "0", "0"], "at least one row"),
    (["--reference", "ur5/tool"], "did you mean"),
    (["--state", "grasp"], "has no states"),
    (["-o", "out.txt"], ".yaml, .yml or .json"),
])
def test_cli_bad_input_exits_2(capsys, tmp_path, monkeypatch, extra, message):
    monkeypatch.chdir(tmp_path)
    argv = ["ik", "ur5-obstacles", "--frame", FRAME, "--pose", "0.4", "0.2", "0.5", "0", "1", "0", "0"]
    flag = extra[0]
    if flag in argv:  # replace the flag and its values
        k = argv.index(flag)
        n = 7 if flag == "--pose" else 1
        argv = argv[:k] + argv[k + 1 + n:]
    assert main(argv + extra) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_cli_unknown_state_exits_2(capsys):
    argv = ["ik", "grasp-ball", "--frame", FRAME, "--pose", "0.4", "0.2", "0.5", "0", "1", "0", "0",
            "--state", "grasped"]
    assert main(argv) == 2
    assert "did you mean 'grasp'" in capsys.readouterr().err
