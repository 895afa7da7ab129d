"""Joint trajectory exports (ROS 2 YAML, MCAP, CSV, npz) read back and compared to the
trajectory; joint CSVs certified by `foliation check`, and refused with their location."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from foliation.cli.main import main
from foliation.errors import PathFileError
from foliation.optimization.joint_trajectory import (
    JOINT_TRAJECTORY_FORMATS,
    JointCsvError,
    export_trajectory,
    joint_csv,
    joint_trajectory,
    read_joint_csv,
    ros2_yaml,
)
from foliation.optimization.trajectory import RetimingOptions, Trajectory, read_trajectory, retime
from foliation.problems.pathfile import layout_of

UR5_JOINTS = [f"ur5/{j}" for j in ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                   "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")]


@pytest.fixture(scope="module")
def ur5(planned):
    """The ur5-obstacles problem and a planned, retimed trajectory of it."""
    problem, path = planned
    return problem, retime(path, problem.space, RetimingOptions(method="trapezoid", dt=0.02))


@pytest.fixture(scope="module")
def grasp_ball(tmp_path_factory) -> Path:
    """The trajectory file of `foliation solve grasp-ball --seed 1 --trajectory`."""
    d = tmp_path_factory.mktemp("grasp-ball")
    out = d / "traj.json"
    assert main(["solve", "grasp-ball", "--seed", "1", "-o", str(d / "path.json"), "--trajectory",
                 str(out), "--dt", "0.05"]) == 0
    return out


def _times(points) -> np.ndarray:
    return np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in points])


def _assert_message_is(msg: dict, traj: Trajectory, frame_id: str = "world"):
    """A JointTrajectory message (as a dict) holds the UR5 joints of ``traj`` (the first six
    coordinates of both problems)."""
    assert msg["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id}
    assert msg["joint_names"] == UR5_JOINTS
    pts = msg["points"]
    assert len(pts) == len(traj.t)
    np.testing.assert_array_equal([p["positions"] for p in pts], traj.q[:, :6])
    np.testing.assert_array_equal([p["velocities"] for p in pts], traj.v[:, :6])
    np.testing.assert_array_equal([p["accelerations"] for p in pts], traj.a[:, :6])
    np.testing.assert_allclose(_times(pts), traj.t, rtol=0, atol=1e-9)
    assert all(p["effort"] == [] for p in pts)


def test_ros2_yaml_is_the_joint_trajectory_message(ur5, tmp_path):
    _, traj = ur5
    out = tmp_path / "traj.yaml"
    export_trajectory(traj, out, "ros2-yaml", frame_id="base_link")
    msg = yaml.safe_load(out.read_text())  # PyYAML, as ROS 2 tools read it: numbers stay numbers
    _assert_message_is(msg, traj, "base_link")
    durations = [p["time_from_start"] for p in msg["points"]]
    assert all(isinstance(d["sec"], int) and 0 <= d["nanosec"] < 10**9 for d in durations)


def test_mcap_of_grasp_ball_is_read_back_by_the_mcap_reader(grasp_ball, tmp_path):
    from mcap.reader import make_reader

    traj = read_trajectory(grasp_ball)
    out = tmp_path / "traj.mcap"
    assert main(["export", str(grasp_ball), "--format", "mcap", "-o", str(out)]) == 0
    with out.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        topics = {c.topic: c for c in summary.channels.values()}
        assert set(topics) == {"/joint_trajectory", "/joint_states"}
        for c in topics.values():
            assert c.message_encoding == "json"
            assert summary.schemas[c.schema_id].encoding == "jsonschema"
        assert summary.schemas[topics["/joint_trajectory"].schema_id].name == \
            "trajectory_msgs/msg/JointTrajectory"
        trajectories, states = [], []
        for _schema, channel, message in reader.iter_messages():
            decoded = json.loads(message.data)
            (trajectories if channel.topic == "/joint_trajectory" else states).append((message, decoded))
    assert len(trajectories) == 1
    _assert_message_is(trajectories[0][1], traj)  # the ball's free-flyer is left out
    assert len(states) == len(traj.t)
    for k, (message, state) in enumerate(states):
        assert state["name"] == UR5_JOINTS
        assert state["position"] == traj.q[k, :6].tolist()
        assert message.log_time == round(traj.t[k] * 1e9)


def test_mcap_without_the_package_names_the_extra(ur5, tmp_path, monkeypatch, capsys):
    from foliation.optimization.trajectory import write_trajectory

    write_trajectory(ur5[1], tmp_path / "traj.json")
    monkeypatch.setitem(sys.modules, "mcap.writer", None)  # import fails
    assert main(["export", str(tmp_path / "traj.json"), "-f", "mcap"]) == 2
    assert "pip install 'foliation[export]'" in capsys.readouterr().err
    assert not (tmp_path / "traj.mcap").exists()


def test_csv_and_npz_round_trip(grasp_ball, tmp_path):
    traj = read_trajectory(grasp_ball)
    jt = export_trajectory(traj, tmp_path / "traj.csv", "csv")
    assert jt.skipped == ("pokeball/root_joint",)
    head, *rows = (tmp_path / "traj.csv").read_text().splitlines()
    assert head.split(",") == ["t", *UR5_JOINTS]
    data = np.array([[float(x) for x in r.split(",")] for r in rows])
    np.testing.assert_array_equal(data[:, 0], traj.t)
    np.testing.assert_array_equal(data[:, 1:], traj.q[:, :6])

    export_trajectory(traj, tmp_path / "traj.npz", "npz")
    with np.load(tmp_path / "traj.npz") as z:  # no pickled objects
        assert z["joint_names"].tolist() == UR5_JOINTS
        np.testing.assert_array_equal(z["t"], traj.t)
        for key, whole, full in (("q", "configuration", traj.q), ("v", "velocity", traj.v),
                                 ("a", "acceleration", traj.a)):
            np.testing.assert_array_equal(z[key], full[:, :6])
            np.testing.assert_array_equal(z[whole], full)  # the ball's coordinates too
        assert z["q_names"].tolist() == traj.names[0]
        assert z["skipped_joints"].tolist() == ["pokeball/root_joint"]


_number = st.floats(-1e3, 1e3, allow_nan=False) | st.sampled_from([1e-5, -3e-12, 1e20, 0.0, -0.0])


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 4), st.integers(2, 6), st.data())
def test_yaml_and_csv_give_every_number_back(joints, n, data):
    """Any numbers, tiny and huge ones included (YAML 1.1, which ROS 2 tools read, takes
    ``1e-05`` for a string)."""
    layout = tuple({"name": f"arm/j{i}", "type": "revolute", "q_offset": i, "nq": 1, "nv": 1}
                   for i in range(joints))
    t = np.cumsum(data.draw(st.lists(st.floats(1e-3, 10), min_size=n, max_size=n)))
    q, v, a = (np.array(data.draw(st.lists(st.lists(_number, min_size=joints, max_size=joints),
                                           min_size=n, max_size=n))) for _ in range(3))
    jt = joint_trajectory(Trajectory(layout, t, np.full(n, np.nan), q, v, a))
    msg = yaml.safe_load(ros2_yaml(jt))
    np.testing.assert_array_equal([p["positions"] for p in msg["points"]], q)
    np.testing.assert_array_equal([p["accelerations"] for p in msg["points"]], a)
    np.testing.assert_allclose(_times(msg["points"]), t, rtol=0, atol=1e-9)
    back = read_joint_csv(joint_csv(jt), layout, "x.csv")
    np.testing.assert_array_equal(back.q, q)
    np.testing.assert_array_equal(back.t, t)


def _continuous_and_free_flyer(n: int = 50) -> Trajectory:
    """A continuous joint turning through pi, and a free-flyer at rest."""
    layout = ({"name": "r/wheel", "type": "continuous", "q_offset": 0, "nq": 2, "nv": 1},
              {"name": "box/root_joint", "type": "freeflyer", "q_offset": 2, "nq": 7, "nv": 6})
    t = np.linspace(0, 1, n)
    angle = 2.5 + 1.5 * t  # from 2.5 to 4 rad: through pi
    q = np.zeros((n, 9))
    q[:, 0], q[:, 1], q[:, 8] = np.cos(angle), np.sin(angle), 1.0
    v = np.zeros((n, 7))
    v[:, 0] = 1.5
    return Trajectory(layout, t, np.full(n, np.nan), q, v, np.zeros((n, 7)))


def test_continuous_joints_are_unwrapped_angles_free_flyers_left_out(tmp_path):
    traj = _continuous_and_free_flyer()
    jt = joint_trajectory(traj)
    assert jt.joint_names == ("r/wheel",) and jt.skipped == ("box/root_joint",)
    np.testing.assert_allclose(jt.positions[:, 0], 2.5 + 1.5 * traj.t, atol=1e-12)  # no 2 pi jump
    np.testing.assert_array_equal(jt.velocities[:, 0], 1.5)
    # read back: the angle becomes (cos, sin); the free-flyer takes coordinate columns
    text = joint_csv(jt).splitlines()
    head = text[0] + "," + ",".join(f"box/root_joint.{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw"))
    rows = [r + ",0,0,0,0,0,0,1" for r in text[1:]]
    back = read_joint_csv("\n".join([head, *rows]) + "\n", traj.layout, "wheel.csv")
    np.testing.assert_allclose(back.q, traj.q, atol=1e-12)
    np.testing.assert_array_equal(back.t, traj.t)
    np.testing.assert_array_equal(back.lines, np.arange(2, len(traj.t) + 2))


def test_a_trajectory_of_free_flyers_only_has_nothing_to_export(tmp_path):
    traj = _continuous_and_free_flyer()
    only = Trajectory(traj.layout[1:2], traj.t, traj.s, traj.q[:, 2:], traj.v[:, 1:], traj.a[:, 1:])
    with pytest.raises(PathFileError, match=r"no joint of one degree of freedom.*box/root_joint"):
        export_trajectory(only, tmp_path / "x.csv", "csv")
    assert not (tmp_path / "x.csv").exists()


def test_export_command_formats_outputs_and_bad_input(ur5, tmp_path, capsys):
    from foliation.optimization.trajectory import write_trajectory

    _, traj = ur5
    src = tmp_path / "traj.json"
    write_trajectory(traj, src)
    for fmt in JOINT_TRAJECTORY_FORMATS:  # format from --format, file from the trajectory's name
        assert main(["export", str(src), "--format", fmt]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "traj.csv", "traj.json", "traj.mcap", "traj.npz", "traj.yaml"]
    assert main(["export", str(src), "-o", str(tmp_path / "again.yml")]) == 0  # format from the suffix
    assert yaml.safe_load((tmp_path / "again.yml").read_text())["joint_names"] == UR5_JOINTS
    old = (tmp_path / "traj.csv").read_text()
    assert main(["export", str(src), "-f", "csv"]) == 0  # a regular file is replaced, as solve -o does
    assert (tmp_path / "traj.csv").read_text() == old
    capsys.readouterr()

    path_file = tmp_path / "path.json"
    path_file.write_text(json.dumps({"schema": 1, "problem": "x"}))
    for argv, message in (
            (["export", str(tmp_path / "missing.json"), "-f", "csv"], "trajectory file not found"),
            (["export", str(path_file), "-o", str(tmp_path / "out.csv")], "not a trajectory file"),
            (["export", str(src), "-f", "rosbag"], "invalid choice: 'rosbag'"),
            (["export", str(src), "-o", str(tmp_path / "out.txt")], "give --format"),
            (["export", str(tmp_path / "traj.csv"), "-f", "csv"], "is the trajectory file itself"),
            (["export", str(src), "-f", "csv", "-o", str(tmp_path)], "is a folder")):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (argv, err)
    assert not (tmp_path / "out.csv").exists()


# -- check of joint CSVs ------------------------------------------------------------------

def test_check_certifies_an_exported_csv(ur5, tmp_path, capsys):
    from foliation.optimization.trajectory import write_trajectory

    _, traj = ur5
    write_trajectory(traj, tmp_path / "traj.json")
    assert main(["export", str(tmp_path / "traj.json"), "-o", str(tmp_path / "joints.csv")]) == 0
    capsys.readouterr()
    assert main(["check", "ur5-obstacles", str(tmp_path / "joints.csv")]) == 0
    out = capsys.readouterr().out
    assert f"valid: {len(traj.t) - 1} pieces" in out and "certified collision free" in out


def _write_csv(path: Path, names, rows) -> Path:
    path.write_text("\n".join([",".join(names)] + [",".join(str(x) for x in r) for r in rows]) + "\n")
    return path


def test_check_refuses_a_csv_through_an_obstacle(ur5, tmp_path, capsys):
    problem, _ = ur5
    start, goal = problem.q_init, problem.q_goals[0]
    f = _write_csv(tmp_path / "straight.csv", ["t", *UR5_JOINTS],
                   [[0.0, *start.tolist()], [1.0, *goal.tolist()]])
    assert main(["check", "ur5-obstacles", str(f)]) == 1
    out = capsys.readouterr().out
    assert "piece 0 (lines 2 to 3): collision at t = " in out


def test_check_refuses_malformed_csvs_naming_file_line_and_column(ur5, tmp_path, capsys):
    problem, traj = ur5
    good = [[float(traj.t[k]), *traj.q[k].tolist()] for k in range(3)]
    head = ["t", *UR5_JOINTS]
    cases = [
        ([*head[:3], "ur5/elbow_jont", *head[4:]], good,
         "line 1, column 'ur5/elbow_jont': unknown column (not a joint of the problem); did you mean "
         "'ur5/elbow_joint'"),
        (head[:-1], [r[:-1] for r in good], "line 1: no column for ur5/wrist_3_joint"),
        (head[:2] + head[1:], [r[:2] + r[1:] for r in good], "line 1, column 'ur5/shoulder_pan_joint': "
                                                              "column repeated"),
        (["time", *UR5_JOINTS], good, "line 1, column 1: the first column must be the time 't'"),
        (head, [good[0], [good[1][0], "abc", *good[1][2:]], good[2]],
         "line 3, column 'ur5/shoulder_pan_joint': not a number: 'abc'"),
        (head, [good[0], [good[1][0], "nan", *good[1][2:]], good[2]],
         "line 3, column 'ur5/shoulder_pan_joint': 'nan' is not a finite number"),
        (head, [good[0], good[1], [good[1][0], *good[2][1:]]],
         f"line 4, column 't': time {good[1][0]!r} does not increase"),
        (head, [good[0], good[1][:-1], good[2]], "line 3: 6 values, expected 7"),
        (head, good[:1], "1 rows: a path needs at least 2"),
    ]
    for k, (names, rows, message) in enumerate(cases):
        f = _write_csv(tmp_path / f"bad{k}.csv", names, rows)
        assert main(["check", "ur5-obstacles", str(f)]) == 2, message
        err = capsys.readouterr().err
        assert f"foliation: error: {f}: {message}" in err and "Traceback" not in err, (message, err)
    with pytest.raises(JointCsvError) as info:  # the location is data too
        read_joint_csv("t,ur5/elbow_jont\n", layout_of(problem.space), "x.csv")
    assert (info.value.file, info.value.line_number, info.value.column) == ("x.csv", 1, "ur5/elbow_jont")


def test_check_refuses_a_csv_for_a_manipulation_problem(grasp_ball, tmp_path, capsys):
    out = tmp_path / "joints.csv"
    export_trajectory(read_trajectory(grasp_ball), out, "csv")
    assert main(["check", "grasp-ball", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{out}: the problem has a constraint graph: a joint CSV names no transitions" in err
