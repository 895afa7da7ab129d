"""Paths a robot would execute: the common metric, truthful segments, timing that stops
only where the state changes, optimization under a budget."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from foliation.cli.main import main
from foliation.optimization.solution import ROUND, OptimizationOptions, solution
from foliation.optimization.trajectory import RetimingOptions, knot_turns, retime
from foliation.paths.metrics import path_configurations, path_metrics, state_changes
from foliation.paths.path import PathVector, StraightPath
from foliation.problems import load_problem, resolve_problem
from foliation.problems.check import check_path
from foliation.problems.pathfile import path_document


@pytest.fixture(scope="module")
def grasp_ball():
    spec = load_problem(resolve_problem("grasp-ball"))
    return spec, spec.build()


@pytest.fixture(scope="module")
def solved(grasp_ball):
    spec, pb = grasp_ball
    result = pb.make_planner(None, spec.planner.options, **spec.planner.settings).solve(np.random.default_rng(1))
    assert result.solved
    return result, solution(pb, result, np.random.default_rng(1), spec.optimization)


# -- the metric ---------------------------------------------------------------------------

def test_metric_of_hand_made_paths(grasp_ball):
    _, pb = grasp_ball
    space, q0 = pb.space, pb.q_init.copy()
    pan = space.joint("ur5/shoulder_pan_joint")
    ball = space.joint("pokeball/root_joint")
    q1 = q0.copy()
    q1[pan.q_offset] += 1.0
    m = path_metrics(pb.robot, space, [q0, q1])
    assert m.robot_length == {"ur5": pytest.approx(1.0)}
    assert m.object_translation == {"pokeball": pytest.approx(0.0)}
    q2 = q1.copy()
    q2[ball.q_offset + 1] += 0.2  # the ball 0.2 m along y
    q3 = q2.copy()
    q3[pan.q_offset] -= 0.5
    m = path_metrics(pb.robot, space, [q0, q1, q2, q3], ["placement", "grasp", "grasp", "placement"])
    assert m.robot_length["ur5"] == pytest.approx(1.5)
    assert m.object_translation["pokeball"] == pytest.approx(0.2)
    assert m.object_rotation["pokeball"] == pytest.approx(0.0, abs=1e-12)
    assert m.state_changes == 2
    d = m.as_dict()
    assert d["robot_joint_length_total"] == pytest.approx(1.5) and d["state_changes"] == 2
    # a quarter turn of the ball about z
    q4 = q3.copy()
    q4[ball.q_offset + 3:ball.q_offset + 7] = [0, 0, math.sin(math.pi / 8), math.cos(math.pi / 8)]
    assert path_metrics(pb.robot, space, [q3, q4]).object_rotation["pokeball"] == pytest.approx(math.pi / 4)
    # waypoints of a path of straight pieces
    path = PathVector(space, [StraightPath(space, q0, q1), StraightPath(space, q1, q2)])
    np.testing.assert_array_equal(path_configurations(path), [q0, q1, q2])
    assert state_changes([None, "a", None, "a", "b"]) == 1


# -- truthful segments --------------------------------------------------------------------

def test_grasp_ball_segments_are_truthful_and_pass_check(grasp_ball, solved):
    _, pb = grasp_ball
    result, sol = solved
    g = pb.graph
    ends = []
    for sp, lab in zip(sol.segment_paths, sol.labels, strict=True):
        t = g.transition(lab["transition"])
        a, b = g.state_of(sp.initial), g.state_of(sp.end)
        ends.append((a.name, b.name))
        if a is b:  # a segment within one state is never labelled with a change of state
            assert t.source is t.target, (lab, a.name)
        else:
            assert {t.source, t.target} == {a, b}, (lab, a.name, b.name)
            assert lab["reversed"] == (t.source is b)
        assert lab["state"] == t.containing.name and not lab.get("partial")
    # the ball is grasped once and released once
    assert sol.metrics(pb.robot, pb.space).state_changes == 2
    assert sum(a != b for a, b in ends) == 2
    # the roadmap's edges too: each prefix labelled with what it traversed (a loop's
    # ends are in its state, a configuration may be in two: a ball grasped on the ground)
    for e in result.roadmap.edges:
        t = g.transition(e.label)
        if t.source is t.target:
            assert g.in_state(e.path.initial, t.source) and g.in_state(e.path.end, t.source)
        else:  # it reached the target state (a ball put down may still be in the gripper)
            assert g.in_state(e.path.end, t.target), e.label
    doc = path_document(pb.space, "grasp-ball", result, None, pb.q_init, pb.q_goals, 0.01, 1, None, None,
                        labels=sol.labels, segment_paths=sol.segment_paths)
    res = check_path(pb, json.loads(json.dumps(doc)))
    assert res.valid, res.message


# -- timing -------------------------------------------------------------------------------

def test_retimed_grasp_ball_stops_only_at_changes_of_state_and_true_corners(grasp_ball, solved):
    _, pb = grasp_ball
    _, sol = solved
    states = sol.piece_states()
    labels = sol.piece_transitions()
    pieces = sol.path.paths
    bounds = np.cumsum([p.length for p in pieces])
    changes = {k for k in range(1, len(pieces)) if states[k] != states[k - 1]}
    turns = knot_turns(pb.space, pieces)
    assert len(changes) == 2
    opts = RetimingOptions()
    traj = retime(sol.path, pb.space, opts, labels, states=states)
    assert traj.method == "toppra"
    assert traj.stats["stops"] == len(traj.stats["stop_times_s"])
    stop_s = [float(traj.s[round(t / traj.dt)]) for t in traj.stats["stop_times_s"]]
    assert stop_s[0] == 0 and stop_s[-1] == pytest.approx(sol.path.length)
    change_s = [float(bounds[k - 1]) for k in changes]
    for s in change_s:  # at rest where the grasp closes and where the ball is put down
        k = int(np.argmin(np.abs(traj.s - s)))
        assert traj.s[k] == pytest.approx(s, abs=1e-9) and np.all(traj.v[k] == 0)
    for s in stop_s[1:-1]:  # elsewhere only at corners sharper than the tolerance
        k = int(np.argmin(np.abs(bounds - s))) + 1
        assert abs(bounds[k - 1] - s) < 1e-9
        if k in changes:
            continue
        assert labels[k] is not None and states[k] == states[k - 1]
        assert turns[k - 1] > opts.corner_tolerance
    # without stops at corners: at rest at the start, the end and the two changes of state
    smooth = retime(sol.path, pb.space, RetimingOptions(corner_tolerance=math.inf), labels, states=states)
    assert smooth.stats["stops"] == 4
    assert [g.state for g in smooth.segments][0] == "placement"


# -- optimization budget ------------------------------------------------------------------

def test_tiny_budget_stops_shortcutting_and_stats_say_so(grasp_ball, solved):
    _, pb = grasp_ball
    result, _ = solved
    full = solution(pb, result, np.random.default_rng(1), OptimizationOptions(20, 10, time_limit=60.0))
    assert not full.optimization_stats["budget_spent"]
    assert full.optimization_stats["attempts"] == {"shortcut": 20, "partial_shortcut": 10}
    tiny = solution(pb, result, np.random.default_rng(1), OptimizationOptions(20, 10, time_limit=1e-9))
    st = tiny.optimization_stats
    assert st["budget_spent"] and st["time_limit_s"] == 1e-9
    assert st["attempts"]["shortcut"] <= ROUND and st["attempts"]["partial_shortcut"] == 0
    assert tiny.optimization_cpu_s == st["cpu_time_s"]
    assert solution(pb, result, np.random.default_rng(1), OptimizationOptions(time_limit=0)).optimization_cpu_s is None
    with pytest.raises(ValueError, match="time_limit"):
        OptimizationOptions(time_limit=-1.0)


def test_solve_reports_metric_optimization_and_trajectory(tmp_path):
    out, traj = tmp_path / "p.json", tmp_path / "t.json"
    assert main(["solve", "ur5-obstacles", "--seed", "1", "-o", str(out), "-q", "--optimize-time", "0.5",
                 "--trajectory", str(traj)]) == 0
    st = json.loads(out.read_text())["stats"]
    assert st["optimization"]["time_limit_s"] == 0.5
    assert st["optimization_cpu_time_s"] >= 0 and st["cpu_time_s"] > 0
    assert st["metrics"]["robot_joint_length"]["ur5"] > 0 and "state_changes" not in st["metrics"]
    assert st["trajectory"]["duration_s"] > 0 and st["trajectory"]["stops"] >= 2


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "abc"])
def test_optimize_time_refuses_bad_values(value, capsys):
    assert main(["solve", "ur5-obstacles", "--optimize-time", value, "-q"]) == 2
    assert "--optimize-time" in capsys.readouterr().err


def test_problem_file_time_limit_refused_when_negative(tmp_path, capsys):
    doc = yaml.safe_load(resolve_problem("ur5-obstacles").read_text())
    doc["optimization"] = {"time_limit": -1}
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(doc))
    assert main(["solve", str(p), "-q"]) == 2
    assert "time_limit" in capsys.readouterr().err


# -- corner rounding ----------------------------------------------------------------------

def test_a_sharp_corner_is_rounded_on_a_valid_curve_and_the_trajectory_runs_through():
    from foliation.optimization.corners import corner_directions, round_corners

    spec = load_problem(resolve_problem("ur5-obstacles"))
    pb = spec.build()
    space, q0 = pb.space, pb.q_init
    q1 = space.integrate(q0, np.array([0, 0, 0, 0.3, 0, 0]))
    q2 = space.integrate(q1, np.array([0, 0, 0, 0, 0.3, 0]))
    path = PathVector(space, [StraightPath(space, q0, q1), StraightPath(space, q1, q2)])
    motion = pb.motion_of(None)
    assert all(motion.validator.validate(p).valid for p in path.paths)
    rounded, n = round_corners(motion, path, tolerance=0.1)
    assert n == 1
    np.testing.assert_allclose(rounded.initial, q0)
    np.testing.assert_allclose(rounded.end, q2)
    assert max(c for _, c in corner_directions(space, rounded.paths)) <= 0.1
    assert all(motion.validator.validate(p).valid for p in rounded.paths)
    assert rounded.length < path.length  # the curve cuts the corner
    assert retime(path, space).stats["stops"] == 3
    assert retime(rounded, space).stats["stops"] == 2
    # nothing to round: the path comes back as it was
    same, n = round_corners(motion, PathVector(space, [StraightPath(space, q0, q1)]))
    assert n == 0 and len(same.paths) == 1


def test_rounding_keeps_labels_and_certification(grasp_ball, solved):
    _, pb = grasp_ball
    result, sol = solved
    plain = solution(pb, result, np.random.default_rng(1),
                     OptimizationOptions(30, 30, round_corners=False, time_limit=60.0))
    assert plain.optimization_stats["corners_rounded"] == 0
    assert sol.optimization_stats["corners_rounded"] > 0
    assert [lab["transition"] for lab in plain.labels] == [lab["transition"] for lab in sol.labels]
    stops = [retime(s.path, pb.space, RetimingOptions(), s.piece_transitions(), states=s.piece_states())
             .stats["stops"] for s in (plain, sol)]
    assert stops[1] < stops[0]
