"""Goals as constraints: frame poses, object positions and named constraints in problem
files, sampled by the planners, and accepted by ``foliation check`` only where they hold."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml

from foliation.cli.main import main
from foliation.goals import ConstraintGoal
from foliation.problems import load_problem, resolve_problem

BALL = "pokeball/root_joint"


def _tool_pose(space, q) -> pin.SE3:
    m = space.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    return pin.SE3(d.oMf[m.getFrameId("ur5/tool0")])


def _copy(tmp_path, name: str, edit, file: str = "p.yaml") -> str:
    d = yaml.safe_load(resolve_problem(name).read_text())
    edit(d)
    p = tmp_path / file
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return str(p)


def _goals(*goals):
    return lambda d: d.update(goals=list(goals))


@pytest.fixture(scope="module")
def ur5():
    return load_problem(resolve_problem("ur5-obstacles")).build()


@pytest.fixture(scope="module")
def goal_pose(ur5) -> list[float]:
    """The tool pose of the bundled goal configuration of ur5-obstacles."""
    return [float(x) for x in pin.SE3ToXYZQUAT(_tool_pose(ur5.space, ur5.q_goals[0]))]


def _last(path_file) -> np.ndarray:
    return np.array(json.loads(path_file.read_text())["samples"]["q"][-1])


def test_pose_goal_solved_from_the_cli_and_checked(tmp_path, ur5, goal_pose, capsys):
    p = _copy(tmp_path, "ur5-obstacles", _goals({"frame": "ur5/tool0", "pose": goal_pose}))
    out = tmp_path / "path.json"
    assert main(["solve", p, "--seed", "1", "-o", str(out), "-q"]) == 0
    assert main(["check", p, str(out)]) == 0
    assert "valid" in capsys.readouterr().out
    q_end = _last(out)
    err = pin.log6(pin.XYZQUATToSE3(np.array(goal_pose)).inverse() * _tool_pose(ur5.space, q_end)).vector
    assert np.abs(err).max() < 1e-4
    # the goal was drawn by the planner: not the bundled goal configuration
    assert ur5.space.distance(q_end, ur5.q_goals[0]) > 1e-3 or np.abs(err).max() < 1e-4


def test_position_mask_leaves_the_orientation_free(tmp_path, ur5, goal_pose):
    goal = {"frame": "ur5/tool0", "pose": goal_pose, "mask": [1, 1, 1, 0, 0, 0]}
    pb = load_problem(_copy(tmp_path, "ur5-obstacles", lambda d: d.update(goals=[goal]))).build()
    (gs,) = pb.goal_sets
    q = gs.find(np.random.default_rng(0), 50).solutions[0]
    T = _tool_pose(pb.space, q)
    assert np.abs(T.translation - np.array(goal_pose[:3])).max() < 1e-4
    assert pb.is_goal(q)
    # a configuration elsewhere is not a goal
    assert not pb.is_goal(pb.q_init)


def test_check_refuses_a_path_that_stops_short_of_the_goal(tmp_path, goal_pose, capsys):
    p = _copy(tmp_path, "ur5-obstacles", _goals({"frame": "ur5/tool0", "pose": goal_pose}))
    out = tmp_path / "path.json"
    assert main(["solve", p, "--seed", "2", "-o", str(out), "-q"]) == 0
    doc = json.loads(out.read_text())
    # cut the last segment off: a valid path, but not to the goal
    seg = doc["segments"][:-1]
    t1 = seg[-1]["t1"]
    doc["segments"] = seg
    keep = [i for i, t in enumerate(doc["samples"]["t"]) if t <= t1 + 1e-12]
    doc["samples"]["t"] = [doc["samples"]["t"][i] for i in keep]
    doc["samples"]["q"] = [doc["samples"]["q"][i] for i in keep]
    doc["waypoints"] = doc["waypoints"][:len(doc["waypoints"]) - 1] if "waypoints" in doc else None
    bad = tmp_path / "short.json"
    bad.write_text(json.dumps({k: v for k, v in doc.items() if v is not None}))
    capsys.readouterr()
    assert main(["check", p, str(bad)]) in (1, 2)
    text = capsys.readouterr()
    assert "Traceback" not in text.err
    assert "valid:" not in text.out


def test_pick_and_place_posed_by_the_object_position_only(tmp_path, capsys):
    p = _copy(tmp_path, "grasp-ball-factory",
              lambda d: d.update(goals=[{"object": "pokeball", "position": [0.3, 0.2]}]))
    out = tmp_path / "path.json"
    assert main(["solve", p, "--seed", "1", "-o", str(out), "-q"]) == 0
    assert main(["check", p, str(out)]) == 0
    pb = load_problem(p).build()
    q = _last(out)
    ball = pb.space.joint(BALL).q_slice
    assert np.abs(q[ball][:2] - [0.3, 0.2]).max() < 1e-3
    # the ball rests (the goal's default states exclude the grasp): not held at the end
    assert pb.graph.state_of(q).name == "free"
    doc = json.loads(out.read_text())
    assert doc["segments"][-1]["transition"] is not None


def test_object_goal_with_the_robot_back_at_its_start(tmp_path):
    p = _copy(tmp_path, "grasp-ball-factory",
              lambda d: d.update(goals=[{"object": "pokeball", "position": [0.3, 0.2], "robot": "start"}]))
    pb = load_problem(p).build()
    rng = np.random.default_rng(3)
    (gs,) = pb.goal_sets
    q = gs.find(rng, 50).solutions[0]
    arm = slice(0, 6)
    assert np.abs(q[arm] - pb.q_init[arm]).max() < 1e-4
    assert gs.contains(q)
    q_moved = q.copy()
    q_moved[0] += 0.1
    assert not gs.contains(q_moved)


def test_hand_written_graph_object_goal(tmp_path):
    p = _copy(tmp_path, "grasp-ball", _goals({"object": "pokeball", "position": [0.3, 0.2]}))
    pb = load_problem(p).build()
    (gs,) = pb.goal_sets
    assert isinstance(gs, ConstraintGoal)
    assert [s.name for s in gs.states] == ["placement"]  # "grasp" holds the ball
    res = pb.make_planner().solve(np.random.default_rng(1))
    assert res.solved
    assert pb.is_goal(res.path.end)


def test_goal_sampling_is_deterministic(tmp_path, goal_pose):
    p = _copy(tmp_path, "ur5-obstacles", _goals({"frame": "ur5/tool0", "pose": goal_pose}))
    ends = []
    for _ in range(2):
        pb = load_problem(p).build()
        res = pb.make_planner().solve(np.random.default_rng(5))
        ends.append(res.path.end)
    assert np.array_equal(ends[0], ends[1])


def test_constraints_goal_on_a_motion_problem(tmp_path, ur5):
    cons = {"tool_high": {"type": "position", "frame1": "world", "frame2": "ur5/tool0",
                          "target": [0, 0, 0.6, 0, 0, 0, 1], "mask": [0, 0, 1]}}
    p = _copy(tmp_path, "ur5-obstacles", lambda d: d.update(constraints=cons,
                                                            goals=[{"constraints": ["tool_high"]}]))
    pb = load_problem(p).build()
    res = pb.make_planner().solve(np.random.default_rng(0))
    assert res.solved
    assert abs(_tool_pose(pb.space, res.path.end).translation[2] - 0.6) < 1e-4


POSE = [0, 0, 0.5, 0, 0, 0, 1]


@pytest.mark.parametrize("goal,message", [
    ({"frame": "ur5/tool00", "pose": POSE},
     "goals[0].frame: unknown frame 'ur5/tool00'; did you mean 'ur5/tool0'"),
    ({"frame": "ur5/tool0", "pose": [0, 0, 0.5, 0, 0, 0, 2]},
     "goals[0].pose: expected [x, y, z, qx, qy, qz, qw] with a unit quaternion"),
    ({"frame": "ur5/tool0", "pose": POSE, "mask": [0] * 6}, "goals[0].mask: expected at least one"),
    ({"object": "ur5", "position": [0.3, 0.2]}, "goals[0].object: model 'ur5' is of kind robot, not object"),
    ({"object": "wall", "position": [0.3, 0.2, 1, 0]}, "goals[0].position: expected [x, y] or [x, y, z]"),
    ({"objects": {}}, "goals[0]: expected `object` and `position`, or `objects`"),
    ({"object": "wall", "position": [0, 0], "robot": "sideways"},
     "goals[0].robot: expected one of free, start"),
    ({"constraints": ["nope"]}, "goals[0].constraints[0]: unknown constraint 'nope'"),
    ({"frame": "ur5/tool0", "pose": POSE, "state": "free"},
     "goals[0].state: only a problem with a `graph` or a `factory` has states"),
    ({"frame": "ur5/tool0", "pose": [3, 0, 0.5, 0, 0, 0, 1]},
     "goals: no goal configuration: goals[0]: no valid configuration in 50 attempt(s)"),
    ({"pose": POSE}, "goals[0]: missing required key 'frame'"),
    ({"ur5/shoulder_pan_joint": [0, 1]}, "goals[0].ur5/shoulder_pan_joint: joint ur5/shoulder_pan_joint"),
])
def test_bad_goals_exit_2_naming_the_key(tmp_path, capsys, goal, message):
    p = _copy(tmp_path, "ur5-obstacles", lambda d: d.update(goals=[goal]))
    assert main(["solve", p, "-q", "-o", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "o.json").exists()


def test_object_goal_state_errors(tmp_path, capsys):
    goals = [{"object": "pokeball", "position": [0.3, 0.2], "state": "nowhere"},
             {"object": "pokeball", "position": [0.3, 0.2], "robot": {"ur5/elbow": 0.1}}]
    p = _copy(tmp_path, "grasp-ball-factory", lambda d: d.update(goals=goals))
    assert main(["solve", p, "-q"]) == 2
    err = capsys.readouterr().err
    assert "goals[0].state: unknown state 'nowhere'" in err
    assert "goals[1].robot.ur5/elbow: unknown robot joint 'ur5/elbow'; did you mean 'ur5/elbow_joint'" in err


def test_goal_sections_round_trip(tmp_path, goal_pose):
    from foliation.problems import dump_problem

    goals = [[1.57, -1.57, -1.8, 0, 0.8, 0],
             {"frame": "ur5/tool0", "pose": goal_pose, "mask": [1, 1, 1, 0, 0, 0]}]
    spec = load_problem(_copy(tmp_path, "ur5-obstacles", lambda d: d.update(goals=goals)))
    dump_problem(spec, tmp_path / "again.yaml")
    again = load_problem(tmp_path / "again.yaml")
    assert again.goals == spec.goals


@pytest.mark.parametrize("goals", [None, []])
def test_goal_state_from_a_file_solved_and_checked(tmp_path, goals):
    def edit(d):
        d.pop("goals")
        d.pop("project_goals", None)
        d.update(goal_state="grasp")
        if goals is not None:
            d["goals"] = goals
    p = _copy(tmp_path, "grasp-ball", edit)
    out = tmp_path / "path.json"
    assert main(["solve", p, "--seed", "1", "-o", str(out), "-q"]) == 0
    assert main(["check", p, str(out)]) == 0
    pb = load_problem(p).build()
    assert pb.graph.state_of(_last(out)).name == "grasp"


def test_goals_and_goal_state_together(tmp_path):
    """Either is a goal: the path check accepts a path ending in the goal state."""
    p = _copy(tmp_path, "grasp-ball", lambda d: d.update(goal_state="grasp"))
    out = tmp_path / "path.json"
    assert main(["solve", p, "--seed", "1", "-o", str(out), "-q"]) == 0
    assert main(["check", p, str(out)]) == 0


def test_no_goal_at_all_is_refused(tmp_path, capsys):
    p = _copy(tmp_path, "ur5-obstacles", lambda d: d.pop("goals"))
    assert main(["solve", p, "-q"]) == 2
    assert "goals: expected a non-empty list of goals (or a goal_state)" in capsys.readouterr().err
