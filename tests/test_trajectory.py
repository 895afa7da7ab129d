"""Timed trajectories: limits at every sample, rest at every segment boundary, on the path,
JSON and CSV round trips, the `solve --trajectory` command."""

from __future__ import annotations

import json
import sys
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foliation.cli.main import main
from foliation.errors import PathFileError
from foliation.optimization.trajectory import (
    RetimingOptions, Trajectory, TrajectorySegment, acceleration_limits, read_trajectory, retime,
    toppra_available, trajectory_csv, trajectory_from_csv, velocity_limits, write_trajectory)
from foliation.paths.path import PathVector, StraightPath
from foliation.problems import load_problem, resolve_problem

METHODS = [pytest.param("toppra", marks=pytest.mark.skipif(
    not toppra_available(), reason="toppra (extra trajectory) is not installed")), "trapezoid"]
TOL = 1e-6  # relative tolerance on the limits


@pytest.fixture(scope="module", params=METHODS)
def retimed(request, planned):
    problem, path = planned
    return problem, path, retime(path, problem.space, RetimingOptions(method=request.param, dt=0.01))


def _assert_within_limits(traj: Trajectory):
    vmax, amax = traj.velocity_limit, traj.acceleration_limit
    v_ratio = np.abs(traj.v) / vmax
    a_ratio = np.abs(traj.a) / amax
    assert v_ratio.max() <= 1 + TOL, f"velocity limit exceeded by {v_ratio.max() - 1:.3g}"
    assert a_ratio.max() <= 1 + TOL, f"acceleration limit exceeded by {a_ratio.max() - 1:.3g}"


def test_limits_hold_at_every_sample(retimed):
    _assert_within_limits(retimed[2])


def test_samples_are_dt_apart_and_segments_tile_time(retimed):
    _, path, traj = retimed
    assert np.allclose(np.diff(traj.t), 0.01, rtol=0, atol=1e-12) and traj.t[0] == 0
    segs = traj.segments
    assert 1 <= len(segs) <= len(path.paths)
    assert segs[0].t0 == 0 and segs[-1].t1 == pytest.approx(traj.duration, abs=1e-12)
    assert segs[0].s0 == 0 and segs[-1].s1 == pytest.approx(path.length, abs=1e-12)
    knots = np.array([b for _, b in path.segment_bounds()])
    for a, b in zip(segs[:-1], segs[1:]):
        assert a.t1 == b.t0 and a.s1 == pytest.approx(b.s0, abs=1e-12)
        assert np.min(np.abs(knots - a.s1)) < 1e-12  # segments end where pieces end
    assert all(g.transition is None for g in segs)


def test_stands_still_at_every_segment_boundary(retimed):
    _, _, traj = retimed
    times = {round(g.t0 / traj.dt) for g in traj.segments} | {round(traj.segments[-1].t1 / traj.dt)}
    for k in times:
        assert traj.t[k] == pytest.approx(k * traj.dt)
        assert np.all(traj.v[k] == 0), f"moving at boundary t={traj.t[k]}"
    moving = np.linalg.norm(traj.v, axis=1) > 0
    assert moving.sum() >= len(traj.t) - len(times)  # and only there


def test_every_sample_lies_on_the_path(retimed):
    problem, path, traj = retimed
    space = problem.space
    assert np.all(np.diff(traj.s) >= -1e-12) and traj.s[0] == 0
    assert traj.s[-1] == pytest.approx(path.length, abs=1e-12)
    err = max(np.linalg.norm(space.difference(path(s), q)) for s, q in zip(traj.s, traj.q))
    assert err < 1e-9
    for g in traj.segments:  # s stays within the segment's parameter range
        k = (traj.t >= g.t0 - 1e-12) & (traj.t <= g.t1 + 1e-12)
        assert np.all(traj.s[k] >= g.s0 - 1e-12) and np.all(traj.s[k] <= g.s1 + 1e-12)


def test_velocities_integrate_to_the_configurations(retimed):
    """difference(q_k, q_k+1) / dt is the mean of v_k and v_k+1 (constant acceleration)."""
    problem, _, traj = retimed
    fd = np.array([problem.space.difference(a, b) for a, b in zip(traj.q[:-1], traj.q[1:])]) / traj.dt
    mean_v = 0.5 * (traj.v[:-1] + traj.v[1:])
    assert np.max(np.abs(fd - mean_v)) <= np.max(traj.acceleration_limit) * traj.dt
    dv = np.diff(traj.v, axis=0) / traj.dt  # and accelerations to the velocities
    assert np.all(np.abs(dv) <= traj.acceleration_limit * (1 + TOL) + 1e-9)


def test_each_segment_is_time_optimal(retimed):
    """On a straight segment, some coordinate reaches its velocity or acceleration limit."""
    _, _, traj = retimed
    for g in traj.segments:
        k = (traj.t >= g.t0) & (traj.t <= g.t1)
        ratio = max(np.max(np.abs(traj.v[k]) / traj.velocity_limit),
                    np.max(np.abs(traj.a[k]) / traj.acceleration_limit))
        assert ratio > 0.9, f"segment {g} uses only {ratio:.2f} of its limits"


@pytest.mark.skipif(not toppra_available(), reason="toppra (extra trajectory) is not installed")
def test_toppra_beats_the_conservative_trapezoid_on_a_curved_path():
    """A projected (curved) path of ur5-tray: toppra follows the curvature, the trapezoid
    takes the worst derivatives of the whole piece; both keep the limits."""
    problem = load_problem(resolve_problem("ur5-tray")).build()
    q0 = problem.q_init
    q1 = problem.solver.solve(q0 + np.array([0.6, -0.3, 0.4, 0.2, 0.0, 0.5])).q
    curved = problem.steer(q0, q1)
    assert not isinstance(curved, StraightPath) and curved.length > 0.3
    a = retime(curved, problem.space, RetimingOptions(method="toppra"))
    b = retime(curved, problem.space, RetimingOptions(method="trapezoid"))
    for traj in (a, b):
        _assert_within_limits(traj)
        assert len(traj.segments) == 1 and np.all(traj.v[[0, -1]] == 0)
    assert a.duration <= b.duration + a.dt


def _polyline(space, q0, directions, lengths):
    """Straight pieces from q0 along unit tangent directions (weighted norm 1)."""
    pieces, q = [], np.array(q0, dtype=float)
    for d, L in zip(directions, lengths):
        d = np.asarray(d, dtype=float)
        step = d / space.distance(q, space.integrate(q, d))  # unit weighted speed
        q1 = space.integrate(q, step * L)
        pieces.append(StraightPath(space, q, q1))
        q = q1
    return PathVector(space, pieces)


@pytest.mark.parametrize("method", ["toppra", "trapezoid"])
def test_collinear_and_gently_bent_pieces_are_traversed_without_stopping(planned, method):
    problem, _ = planned
    space = problem.space
    q0 = problem.q_init
    whole = StraightPath(space, q0, space.integrate(q0, np.array([0.8, -0.5, 0.3, 0.0, 0.2, 0.1])))
    split = PathVector(space, [whole.extract(a, b) for a, b in
                               zip(np.linspace(0, whole.length, 8)[:-1], np.linspace(0, whole.length, 8)[1:])])
    opts = RetimingOptions(method=method)
    one, many = retime(whole, space, opts), retime(split, space, opts)
    assert len(many.segments) == 1
    assert many.duration == pytest.approx(one.duration, abs=2 * one.dt)
    # chords of an arc of shoulder_pan/shoulder_lift, then a sharp (90 degree) turn
    u = np.linspace(0.0, 1.5, 61)
    arc = [np.array([-np.sin(x), np.cos(x), 0, 0, 0, 0]) for x in u[:-1]]
    turn = np.array([0, 0, 1.0, 0, 0, 0])
    bent = _polyline(space, q0, arc + [turn], [0.02] * len(arc) + [0.3])
    traj = retime(bent, space, opts)
    _assert_within_limits(traj)
    assert len(traj.segments) == 2, "the arc is one segment, the sharp turn stops"
    assert traj.segments[0].s1 == pytest.approx(0.02 * len(arc), abs=1e-9)
    knots = [b for _, b in bent.segment_bounds()][:len(arc) - 1]
    inside = (traj.s > 0.05) & (traj.s < knots[-1] - 0.05)
    assert np.all(np.linalg.norm(traj.v[inside], axis=1) > 0), "stopped inside the arc"
    err = max(np.linalg.norm(space.difference(bent(s), q)) for s, q in zip(traj.s, traj.q))
    assert err < 1e-9, "left the polyline"
    # what the samples do: their velocity jumps at most a_max dt per corner
    fd = np.array([space.difference(a, b) for a, b in zip(traj.q[:-1], traj.q[1:])]) / traj.dt
    jump = np.abs(np.diff(fd, axis=0)) / traj.dt
    assert np.all(jump <= 2 * traj.acceleration_limit * (1 + 1e-6) + 1e-9)
    assert np.max(np.abs(fd - 0.5 * (traj.v[:-1] + traj.v[1:]))) <= np.max(traj.acceleration_limit) * traj.dt


def test_state_changes_and_zero_tolerance_stop_the_robot_label_changes_do_not(planned):
    problem, _ = planned
    space = problem.space
    q0 = problem.q_init
    whole = StraightPath(space, q0, space.integrate(q0, np.array([0.8, -0.5, 0.3, 0.0, 0.2, 0.1])))
    split = PathVector(space, [whole.extract(0, 0.3), whole.extract(0.3, 0.6), whole.extract(0.6, whole.length)])
    traj = retime(split, space, transitions=["a", "a", "b"])
    assert [g.transition for g in traj.segments] == ["a", "b"]
    assert traj.stats["stops"] == 2, "a change of label within one state does not stop"
    k = round(traj.segments[0].t1 / traj.dt)
    assert not np.all(traj.v[k] == 0)
    traj = retime(split, space, transitions=["a", "a", "b"], states=["s", "s", "t"])
    assert [(g.transition, g.state) for g in traj.segments] == [("a", "s"), ("b", "t")]
    k = round(traj.segments[0].t1 / traj.dt)
    assert traj.t[k] == pytest.approx(traj.segments[0].t1) and np.all(traj.v[k] == 0)
    assert traj.stats["stops"] == 3 and traj.stats["stop_times_s"][1] == pytest.approx(traj.segments[0].t1)
    assert len(retime(split, space, RetimingOptions(corner_tolerance=0)).segments) == 3
    with pytest.raises(ValueError, match="corner_tolerance"):
        RetimingOptions(corner_tolerance=-1)


def test_custom_limits_and_free_flyer_defaults(ur5_pokeball, pokeball_space, rng):
    space = pokeball_space
    opts = RetimingOptions(default_linear_velocity=0.3, default_angular_velocity=0.7,
                           acceleration_scale=3.0, method="trapezoid", dt=0.02)
    vl = velocity_limits(space, opts)
    ball = space.joint("pokeball/root_joint")
    np.testing.assert_allclose(vl[ball.v_offset:ball.v_offset + 3], 0.3)
    np.testing.assert_allclose(vl[ball.v_offset + 3:ball.v_offset + 6], 0.7)
    np.testing.assert_allclose(acceleration_limits(space, opts), 3.0 * vl)
    q0, q1 = space.random(rng), space.random(rng)
    path = PathVector(space, [StraightPath(space, q0, q1), StraightPath(space, q1, q0)])
    for method in [m for m in ("trapezoid", "toppra") if m == "trapezoid" or toppra_available()]:
        traj = retime(path, space, replace(opts, method=method))
        _assert_within_limits(traj)
        err = max(np.linalg.norm(space.difference(path(s), q)) for s, q in zip(traj.s, traj.q))
        assert err < 1e-9
        assert all(space.is_normalized(q) for q in traj.q)
    slow = retime(path, space, replace(opts, velocity_scale=0.5))
    assert slow.duration > retime(path, space, opts).duration


def test_degenerate_and_bad_input(planned):
    problem, path = planned
    q = problem.q_init
    still = retime(StraightPath(problem.space, q, q), problem.space)
    assert still.duration == 0 and len(still.t) == 1 and np.all(still.v == 0)
    with pytest.raises(ValueError, match="dt"):
        RetimingOptions(dt=0)
    with pytest.raises(ValueError, match="method"):
        RetimingOptions(method="spline")
    with pytest.raises(ValueError, match="entries"):
        retime(path, problem.space, RetimingOptions(velocity_limits=(1.0, 2.0)))
    with pytest.raises(ValueError, match="transitions"):
        retime(path, problem.space, transitions=["a"])


def test_auto_is_toppra_on_every_install(planned):
    problem, path = planned
    assert toppra_available()  # a dependency of foliation
    assert retime(path, problem.space).method == "toppra"


# -- files --------------------------------------------------------------------------------

def _same(a: Trajectory, b: Trajectory, *, full: bool):
    for key in ("t", "q", "v", "a"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert a.names == b.names
    if full:
        np.testing.assert_array_equal(a.s, b.s)
        assert a.segments == b.segments and a.layout == b.layout and a.method == b.method
        for key in ("velocity_limit", "acceleration_limit", "position_lower", "position_upper"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_json_and_csv_round_trip(retimed, tmp_path):
    traj = retimed[2]
    write_trajectory(traj, tmp_path / "traj.json")
    _same(traj, read_trajectory(tmp_path / "traj.json"), full=True)
    write_trajectory(traj, tmp_path / "traj.csv")
    back = read_trajectory(tmp_path / "traj.csv")
    _same(traj, back, full=False)
    head = (tmp_path / "traj.csv").read_text().splitlines()[0].split(",")
    qn, vn = traj.names
    assert head == ["t"] + ["q:" + n for n in qn] + ["v:" + n for n in vn] + ["a:" + n for n in vn]
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary file


def test_json_document_is_documented(retimed, tmp_path):
    write_trajectory(retimed[2], tmp_path / "t.json")
    doc = json.loads((tmp_path / "t.json").read_text())
    assert doc["schema"] == 1 and doc["format"] == "foliation-trajectory"
    assert [j["name"] for j in doc["layout"]][0] == "ur5/shoulder_pan_joint"
    assert set(doc["segments"][0]) == {"t0", "t1", "s0", "s1", "transition", "state"}
    assert len(doc["limits"]["velocity"]) == 6 and doc["dt"] == pytest.approx(0.01)


_floats = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 5), data=st.data())
def test_files_round_trip_any_numbers(n, data, tmp_path_factory):
    layout = ({"name": "arm/j1", "type": "revolute", "q_offset": 0, "nq": 1, "nv": 1},
              {"name": "ball/root_joint", "type": "freeflyer", "q_offset": 1, "nq": 7, "nv": 6})
    arr = lambda *shape: np.array(data.draw(st.lists(_floats, min_size=int(np.prod(shape)),  # noqa: E731
                                                     max_size=int(np.prod(shape))))).reshape(shape)
    traj = Trajectory(layout, np.arange(n) * 0.01, arr(n), arr(n, 8), arr(n, 7), arr(n, 7),
                      (TrajectorySegment(0.0, 0.01 * (n - 1), 0.0, 1.0, data.draw(st.none() | st.text())),),
                      np.ones(7), 2 * np.ones(7), np.full(8, -np.inf), np.full(8, np.inf), "trapezoid")
    folder = tmp_path_factory.mktemp("rt")
    for name in ("t.json", "t.csv"):
        write_trajectory(traj, folder / name)
        back = read_trajectory(folder / name)
        _same(traj, back, full=name.endswith("json"))
    assert trajectory_from_csv(trajectory_csv(traj)).layout[1]["type"] == "freeflyer"


def test_malformed_files_raise_path_file_errors(tmp_path):
    with pytest.raises(PathFileError, match="not found"):
        read_trajectory(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text('{"schema": 1}')
    with pytest.raises(PathFileError, match="not a trajectory file"):
        read_trajectory(tmp_path / "bad.json")
    (tmp_path / "bad.csv").write_text("time,x\n1,2\n")
    with pytest.raises(PathFileError, match="header"):
        read_trajectory(tmp_path / "bad.csv")
    (tmp_path / "short.csv").write_text("t,q:a,v:a,a:a\n0,1\n")
    with pytest.raises(PathFileError, match="columns"):
        read_trajectory(tmp_path / "short.csv")


# -- command line -------------------------------------------------------------------------

def test_solve_writes_the_trajectory(tmp_path):
    out, traj_file = tmp_path / "path.json", tmp_path / "traj.json"
    assert main(["solve", "ur5-obstacles", "--seed", "0", "-o", str(out), "--trajectory",
                 str(traj_file), "--dt", "0.02", "-q"]) == 0
    doc = json.loads(out.read_text())
    traj = read_trajectory(traj_file)
    assert traj.dt == pytest.approx(0.02) and traj.problem == "ur5-obstacles"
    assert [dict(j) for j in traj.layout] == doc["layout"]
    ends = np.array([g["t1"] for g in doc["segments"]])  # a segment per piece, or several
    assert all(np.min(np.abs(ends - g.s1)) < 1e-6 for g in traj.segments)
    assert traj.segments[-1].s1 == pytest.approx(ends[-1], abs=1e-6)
    assert main(["solve", "ur5-obstacles", "--seed", "0", "-o", str(out), "--trajectory",
                 str(tmp_path / "traj.csv"), "-q"]) == 0
    assert read_trajectory(tmp_path / "traj.csv").q.shape[1] == 6
    assert main(["solve", "ur5-obstacles", "--dt", "-1"]) == 2


def test_solve_takes_acceleration_limits_and_velocity_scale(tmp_path, capsys):
    out, tf = tmp_path / "path.json", tmp_path / "traj.json"
    assert main(["solve", "ur5-obstacles", "--seed", "0", "-o", str(out), "--trajectory", str(tf),
                 "--acceleration", "1.5", "--velocity-scale", "0.5", "-q"]) == 0
    traj = read_trajectory(tf)
    np.testing.assert_allclose(traj.acceleration_limit, 1.5)
    spec = load_problem(resolve_problem("ur5-obstacles"))
    urdf = np.array(spec.build().space.model.velocityLimit)
    np.testing.assert_allclose(traj.velocity_limit, 0.5 * urdf)
    _assert_within_limits(traj)
    per = ",".join(["1", "2", "3", "4", "5", "6"])
    assert main(["solve", "ur5-obstacles", "--seed", "0", "-o", str(out), "--trajectory", str(tf),
                 "--acceleration", per, "-q"]) == 0
    np.testing.assert_allclose(read_trajectory(tf).acceleration_limit, [1, 2, 3, 4, 5, 6])
    tf.unlink()
    for bad, msg in ((["--acceleration", "1,2"], "1 or 6 numbers"), (["--acceleration", "fast"], "numbers"),
                     (["--velocity-scale", "2"], "velocity_scale")):
        assert main(["solve", "ur5-obstacles", "-o", str(out), "--trajectory", str(tf), "-q", *bad]) == 2
        assert msg in capsys.readouterr().err
        assert not tf.exists()


def test_view_and_retime_example_runs(tmp_path):
    import subprocess
    from pathlib import Path

    ex = Path(__file__).parent.parent / "examples" / "03_view_and_retime.py"
    out = subprocess.run([sys.executable, str(ex), "--out", str(tmp_path)], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    traj = read_trajectory(tmp_path / "traj.json")
    _assert_within_limits(traj)
    assert read_trajectory(tmp_path / "traj.csv").q.shape == traj.q.shape
    assert (tmp_path / "traj.png").stat().st_size > 10_000



def test_retime_refuses_more_samples_than_a_trajectory_holds(planned, monkeypatch):
    import foliation.optimization.trajectory as trajectory

    problem, path = planned
    space = problem.space
    full = retime(path, space, RetimingOptions(dt=0.01, method="trapezoid"))
    monkeypatch.setattr(trajectory, "MAX_TRAJECTORY_SAMPLES", len(full.t) - 1)
    with pytest.raises(trajectory.SampleLimitError, match=f"more than {len(full.t) - 1} samples"):
        retime(path, space, RetimingOptions(dt=0.01, method="trapezoid"))
    monkeypatch.setattr(trajectory, "MAX_TRAJECTORY_SAMPLES", len(full.t))
    assert len(retime(path, space, RetimingOptions(dt=0.01, method="trapezoid")).t) == len(full.t)
