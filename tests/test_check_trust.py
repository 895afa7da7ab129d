"""``foliation check`` certifies the path of a path file, not the file's claims.

The path of a path file is the polyline through its waypoints. ``check`` must verify
every constraint of every segment along that polyline (at samples of its own: every
waypoint and points at most 0.01 apart), whatever the file says its sample step is and
wherever the file puts its samples; and it must refuse, as bad input (exit 2, naming
where), any non-finite number in the file. Each hostile file below is built from a real
solution or from the documented schema, and is consistent in everything it claims
(samples on the path, no further apart than its step, each at its segment's leaf): only
the path between the samples is wrong.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from foliation.cli.main import main
from foliation.paths import PathVector, StraightPath
from foliation.problems import load_problem, resolve_problem

FAILURE_WORDS = ("constraint", "collision", "bounds")


# -- fixtures: real solutions -----------------------------------------------------------
def _solve(solved_file, name):
    return json.loads(solved_file(name, 1).read_text())


@pytest.fixture(scope="module")
def grasp_ball(solved_file):
    return _solve(solved_file, "grasp-ball"), load_problem(resolve_problem("grasp-ball")).build()


@pytest.fixture(scope="module")
def ur5_tray(solved_file):
    return _solve(solved_file, "ur5-tray"), load_problem(resolve_problem("ur5-tray")).build()


@pytest.fixture(scope="module")
def ur5_obstacles(solved_file):
    return _solve(solved_file, "ur5-obstacles"), None


def write(tmp_path, doc, name="path.json"):
    f = tmp_path / name
    f.write_text(json.dumps(doc, indent=1))  # NaN and Infinity written as JSON extensions
    return str(f)


def run_check(problem_name, path_file, capsys):
    rc = main(["check", problem_name, path_file])
    out = capsys.readouterr()
    return rc, out.out + out.err


def assert_refused(rc, text):
    assert "Traceback" not in text
    assert rc == 1, f"exit {rc}: {text}"
    low = text.lower()
    assert any(w in low for w in FAILURE_WORDS), text


# -- building path files ----------------------------------------------------------------
def _fl(q):
    return [float(x) for x in np.asarray(q).reshape(-1)]


def manipulation_document(template, space, segments, sample_ts, step):
    """A path file of a manipulation problem from scratch (the documented schema).

    ``segments``: list of ``(transition, state, [waypoints...])``, consecutive segments
    sharing their boundary waypoint. Samples are taken on the polyline at ``sample_ts``.
    """
    waypoints, segs, pieces = [segments[0][2][0]], [], []
    t = 0.0
    for transition, state, wps in segments:
        assert np.array_equal(wps[0], waypoints[-1])
        w0 = len(waypoints) - 1
        seg_pieces = [StraightPath(space, a, b) for a, b in zip(wps[:-1], wps[1:])]
        waypoints += list(wps[1:])
        length = sum(p.length for p in seg_pieces)
        segs.append({"t0": t, "t1": t + length, "transition": transition, "state": state,
                     "reversed": False, "waypoints": [w0, len(waypoints) - 1]})
        pieces += seg_pieces
        t += length
    path = PathVector(space, pieces)
    ts = [float(x) for x in sample_ts]
    assert ts[0] == 0.0 and ts[-1] == pytest.approx(path.length)
    ts[-1] = path.length
    ends = np.array([s["t1"] for s in segs])
    states = [segs[min(int(np.searchsorted(ends, x, side="left")), len(segs) - 1)]["state"] for x in ts]
    doc = {key: copy.deepcopy(template[key]) for key in
           ("schema", "problem", "problem_file", "solved", "seed", "layout", "q_init", "q_goals", "stats")}
    doc.update(waypoints=[_fl(w) for w in waypoints], segments=segs, length=path.length,
               samples={"step": step, "t": ts, "q": [_fl(path(x)) for x in ts], "states": states})
    return doc, path


def sliding_ball_document(doc, problem, step=1e9):
    """Probe (a): two transit segments slide the unheld ball 20 cm along the ground; two
    samples (start and end)."""
    space = problem.space
    q_init, q_goal = problem.q_init, problem.q_goals[0]
    ball = space.joint("pokeball/root_joint").q_offset
    assert np.linalg.norm(q_goal[ball:ball + 2] - q_init[ball:ball + 2]) == pytest.approx(0.2)
    q_mid = q_goal.copy()
    q_mid[0] += 0.1  # the arm turns a little while the ball slides, then turns back
    segments = [("transit", "placement", [q_init, q_mid]), ("transit", "placement", [q_mid, q_goal])]
    length = space.distance(q_init, q_mid) + space.distance(q_mid, q_goal)
    return manipulation_document(doc, space, segments, [0.0, length], step)[0]


def test_sliding_ball_with_a_huge_sample_step_is_refused(grasp_ball, tmp_path, capsys):
    doc, problem = grasp_ball
    bad = sliding_ball_document(doc, problem, step=1e9)
    assert len(bad["samples"]["t"]) == 2 and bad["samples"]["step"] == 1e9
    rc, text = run_check("grasp-ball", write(tmp_path, bad), capsys)
    assert_refused(rc, text)


def test_sliding_ball_in_short_segments_sampled_after_each_boundary_is_refused(grasp_ball, tmp_path, capsys):
    """Probe (b): 24 transit segments, each shorter than the default step (0.01) and each
    moving the ball about 9 mm, one sample 2e-6 after each segment start (where the ball
    has not moved yet); the arm then turns away and back in one last segment."""
    doc, problem = grasp_ball
    space = problem.space
    q_init, q_goal = problem.q_init, problem.q_goals[0]
    n = 24
    slides = [space.interpolate(q_init, q_goal, k / n) for k in range(n + 1)]
    ball = space.joint("pokeball/root_joint").q_offset
    moves = [np.linalg.norm(b[ball:ball + 3] - a[ball:ball + 3]) for a, b in zip(slides[:-1], slides[1:])]
    assert all(0.008 < m < 0.01 for m in moves)
    away = q_goal.copy()
    away[0] += 0.02
    segments = [("transit", "placement", [a, b]) for a, b in zip(slides[:-1], slides[1:])]
    segments.append(("transit", "placement", [q_goal, away, q_goal]))
    lengths = [space.distance(a, b) for a, b in zip(slides[:-1], slides[1:])]
    assert all(x < 0.01 for x in lengths)
    starts = np.concatenate([[0.0], np.cumsum(lengths)])  # starts[n]: start of the last segment
    tail = 2 * space.distance(q_goal, away)
    total = starts[n] + tail
    ts = [0.0] + [float(s) + 2e-6 for s in starts[1:]]
    m = int(math.ceil(tail / 0.009))
    ts += [float(starts[n] + tail * k / m) for k in range(1, m)] + [total]
    bad, _ = manipulation_document(doc, space, segments, ts, 0.01)
    assert bad["samples"]["step"] == 0.01 and len(bad["segments"]) == n + 1
    rc, text = run_check("grasp-ball", write(tmp_path, bad), capsys)
    assert_refused(rc, text)


def test_sliding_ball_in_steps_under_the_tolerance_is_refused(grasp_ball, tmp_path, capsys):
    """250 consecutive transit segments each move the unheld ball 0.8 mm, less than the
    constraint tolerance (1e-3): every segment stays within the tolerance of the leaf at
    its own start, but the ball slides 20 cm. Consecutive transit segments are on one leaf
    (nothing holds the ball between them), so the drift must be caught."""
    doc, problem = grasp_ball
    space = problem.space
    n = 250
    slides = [space.interpolate(problem.q_init, problem.q_goals[0], k / n) for k in range(n + 1)]
    segments = [("transit", "placement", [a, b]) for a, b in zip(slides[:-1], slides[1:])]
    ts = np.concatenate([[0.0], np.cumsum([space.distance(a, b) for a, b in zip(slides[:-1], slides[1:])])])
    bad, _ = manipulation_document(doc, space, segments, ts, 0.01)
    rc, text = run_check("grasp-ball", write(tmp_path, bad), capsys)
    assert_refused(rc, text)


def tilted_tray_document(doc, problem, step):
    """Probe (c): the real ur5-tray solution with an excursion at its start to a waypoint
    where the tray is tilted by 0.6 rad; two samples (start and end)."""
    space = problem.space
    wps = [np.array(w, dtype=float) for w in doc["waypoints"]]
    tilted = wps[0].copy()
    tilted[3] += 0.6  # wrist 1: the tool's z axis leaves the vertical
    assert problem.solver.error(tilted) > 0.4
    wps = [wps[0], tilted] + wps
    pieces = [StraightPath(space, a, b) for a, b in zip(wps[:-1], wps[1:])]
    path = PathVector(space, pieces)
    segs, t = [], 0.0
    for p in pieces:
        segs.append({"t0": t, "t1": t + p.length})
        t += p.length
    bad = copy.deepcopy(doc)
    bad.update(waypoints=[_fl(w) for w in wps], segments=segs, length=path.length,
               samples={"step": step, "t": [0.0, path.length], "q": [_fl(wps[0]), _fl(wps[-1])]})
    assert space.distance(wps[0], wps[-1]) < step
    return bad


def test_tilted_tray_between_two_samples_is_refused(ur5_tray, tmp_path, capsys):
    doc, problem = ur5_tray
    bad = tilted_tray_document(doc, problem, step=1e3)
    rc, text = run_check("ur5-tray", write(tmp_path, bad), capsys)
    assert_refused(rc, text)


def test_nan_sample_step_is_refused(grasp_ball, tmp_path, capsys):
    """Probe (d): the sliding-ball file with a NaN step. Refused either as an invalid path
    (exit 1, failure named) or as bad input (exit 2, naming the step)."""
    doc, problem = grasp_ball
    bad = sliding_ball_document(doc, problem, step=float("nan"))
    rc, text = run_check("grasp-ball", write(tmp_path, bad), capsys)
    assert "Traceback" not in text
    if rc == 2:
        assert "step" in text, text
    else:
        assert_refused(rc, text)


def test_nan_sample_step_of_a_real_solution_is_not_accepted(grasp_ball, tmp_path, capsys):
    doc, _ = grasp_ball
    bad = copy.deepcopy(doc)
    bad["samples"]["step"] = float("nan")
    rc, text = run_check("grasp-ball", write(tmp_path, bad), capsys)
    assert "Traceback" not in text
    # the path itself is valid: either the file is refused as bad input, or its path is
    # certified without using the step
    assert rc in (0, 2), text
    if rc == 2:
        assert "step" in text, text


# -- non-finite numbers are bad input ---------------------------------------------------
def _set(doc, where, value):
    if where == "waypoint":
        doc["waypoints"][len(doc["waypoints"]) // 2][0] = value
    elif where == "q_init":
        doc["q_init"][0] = value
    elif where == "q_goals":
        doc["q_goals"][0][1] = value
    elif where == "t0":
        doc["segments"][1]["t0"] = value
    elif where == "t1":
        doc["segments"][0]["t1"] = value
    elif where == "samples":
        doc["samples"]["q"][len(doc["samples"]["q"]) // 2][0] = value
    elif where == "length":
        doc["length"] = value
    else:
        raise AssertionError(where)


@pytest.mark.parametrize("value", [float("nan"), float("inf")], ids=["nan", "inf"])
@pytest.mark.parametrize("where", ["waypoint", "q_init", "q_goals", "t0", "t1", "samples", "length"])
def test_non_finite_numbers_are_bad_input(grasp_ball, tmp_path, capsys, where, value):
    doc, _ = grasp_ball
    bad = copy.deepcopy(doc)
    _set(bad, where, value)
    rc, text = run_check("grasp-ball", write(tmp_path, bad), capsys)
    assert "Traceback" not in text
    assert rc == 2, f"exit {rc}: {text}"
    assert where.rstrip("s") in text or (where == "samples" and "sample" in text), text


# -- real solutions are still accepted --------------------------------------------------
@pytest.mark.parametrize("name", ["grasp-ball", "ur5-tray", "ur5-obstacles"])
def test_real_solutions_are_accepted(name, solved_file, capsys):
    rc, text = run_check(name, str(solved_file(name, 1)), capsys)
    assert rc == 0, text
    assert "valid" in text
