"""Constrained motion planning on the bundled ``ur5-tray`` example.

The UR5 of ``ur5-obstacles`` carries a tray: ``ur5/tool0`` stays at z = 0.3 m with its z
axis vertical (rows z, rx, ry of a transformation, a path constraint). The checks of the
planned paths are independent of the planner: pinocchio forward kinematics for the
constraint, ``pinocchio.computeCollisions`` on a fresh ``GeometryData`` for collisions.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from foliation.cli.main import main
from foliation.model.reach import geometry_reach
from foliation.optimization.shortcut import (
    PartialShortcutOptions,
    ShortcutOptions,
    partial_shortcut,
    random_shortcut,
)
from foliation.paths.path import PathVector, StraightPath
from foliation.planners import PlannerOptions, make_planner
from foliation.problems import load_problem, resolve_problem
from foliation.problems.pathfile import path_document, write_path_file
from foliation.validation.result import FailureReason

TOOL = "ur5/tool0"
Z = 0.3
TOL = 1e-3          # constraint tolerance of the independent check
RESOLUTION = 1e-3   # path parameter step of the constraint check
MAX_MOTION = 1e-3   # m: largest motion of any body between two collision checks


@pytest.fixture(scope="module")
def problem():
    return load_problem(resolve_problem("ur5-tray")).build()


def tool_error(model, data, fid, q):
    """(|z - 0.3|, |R e_z - e_z|) of tool0 at ``q``, by pinocchio forward kinematics."""
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[fid]
    return abs(M.translation[2] - Z), float(np.linalg.norm(M.rotation[:, 2] - [0, 0, 1]))


def check_constraints(problem, path):
    model = problem.robot.model
    data, fid = model.createData(), model.getFrameId(TOOL)
    ts = np.append(np.arange(0.0, path.length, RESOLUTION), path.length)
    worst = np.max([tool_error(model, data, fid, path(t)) for t in ts], axis=0)
    assert worst[0] <= TOL and worst[1] <= TOL, f"tray constraint violated: {worst}"


def motion_bound(iq, reach, q0, q1):
    """Largest displacement (m) of any point of any geometry between ``q0`` and ``q1``
    (straight interpolation): sum over the revolute joints carrying it of
    |joint motion| * reach (``iq``: configuration index of joints 1..n)."""
    return float(np.max(np.abs(q1[iq] - q0[iq]) @ reach))


def check_collisions(problem, path):
    """Collision free at configurations of ``path`` such that no body moves more than 1 mm
    between consecutive ones (the motion between two samples 1e-3 apart in parameter is
    bounded as if straight: the path deviates from its chords to second order)."""
    robot = problem.robot
    model, gmodel = robot.model, robot.collision_model
    assert len(gmodel.collisionPairs) > 0
    gdata = pin.GeometryData(gmodel)
    data = model.createData()
    reach = geometry_reach(model, gmodel)[1:]
    assert all(j.nq == 1 for j in model.joints[1:])   # revolute joints only (the UR5)
    iq = np.array([j.idx_q for j in model.joints[1:]])

    def free(q):
        return not pin.computeCollisions(model, data, gmodel, gdata, q, True)

    ts = np.append(np.arange(0.0, path.length, RESOLUTION), path.length)
    t_prev, q_prev = ts[0], path(ts[0])
    assert free(q_prev)
    checks = 1
    for t in ts[1:]:
        stack = [(t, path(t))]
        while stack:
            tb, qb = stack[-1]
            if motion_bound(iq, reach, q_prev, qb) > MAX_MOTION:
                tm = 0.5 * (t_prev + tb)
                stack.append((tm, path(tm)))
                continue
            stack.pop()
            assert free(qb), f"collision at t = {tb:.6g}"
            checks += 1
            t_prev, q_prev = tb, qb
    return checks


def test_start_and_goal_on_the_tray_constraint(problem):
    model = problem.robot.model
    data, fid = model.createData(), model.getFrameId(TOOL)
    for q in (problem.q_init, problem.q_goals[0]):
        dz, dzaxis = tool_error(model, data, fid, q)
        assert dz < 1e-6 and dzaxis < 1e-6      # z axis up (+e_z), z = 0.3
        assert problem.solver.error(q) < 1e-6
        assert problem.validate_configuration(q) is None


def test_projected_direct_path_is_rejected(problem):
    res = problem.direct_path(problem.q_init, problem.q_goals[0])
    assert not res.valid
    # The projection itself is continuous all the way: the projected path is refused
    # because the arm hits (comes closer than the clearance to) an obstacle on the way.
    proj = problem.projector.project(StraightPath(problem.space, problem.q_init, problem.q_goals[0]))
    assert proj.complete
    assert res.failure.reason in (FailureReason.COLLISION, FailureReason.CLEARANCE)
    assert res.failure.collision is not None
    assert "ur5/" in res.failure.message and "obstacles/" in res.failure.message
    assert res.prefix.length < 0.5 * proj.path.length   # it fails early on the way


@pytest.mark.parametrize("seed", [0, 3])
def test_birrt_solves_ur5_tray(problem, seed):
    rng = np.random.default_rng(seed)
    result = make_planner("birrt", problem, PlannerOptions(time_limit=30)).solve(rng)
    assert result.solved
    path = result.path
    assert problem.space.distance(path.initial, problem.q_init) < 1e-9
    assert problem.space.distance(path.end, problem.q_goals[0]) < 1e-9
    check_constraints(problem, path)
    check_collisions(problem, path)
    short = random_shortcut(problem, path, rng, ShortcutOptions(20))
    assert short.length <= path.length
    check_constraints(problem, short)
    check_collisions(problem, short)
    partial = partial_shortcut(problem, short, rng, PartialShortcutOptions(20))
    assert partial.length <= short.length
    assert problem.space.distance(partial.end, problem.q_goals[0]) < 1e-9
    check_constraints(problem, partial)
    check_collisions(problem, partial)


def test_cli_solve_check_and_corrupted_file(problem, tmp_path, capsys):
    out = tmp_path / "tray.json"
    assert main(["solve", "ur5-tray", "--seed", "0", "-q", "-o", str(out)]) == 0
    assert main(["check", "ur5-tray", str(out)]) == 0
    assert "constraints satisfied" in capsys.readouterr().out
    # Corrupt it: lift a run of consecutive waypoints by 1 cm in z (a smooth ramp in and
    # out, the joint motion from the frame Jacobian's pseudo-inverse), then write the
    # samples of that path: continuous, on the path, but off the constraint.
    doc = json.loads(out.read_text())
    space = problem.space
    model = problem.robot.model
    data, fid = model.createData(), model.getFrameId(TOOL)
    wps = [np.array(w) for w in doc["waypoints"]]
    n = len(wps)
    a, b = n // 4, n // 2
    for i in range(a, b + 1):
        ramp = min(1.0, (i - a) / 10, (b - i) / 10)
        J = pin.computeFrameJacobian(model, data, wps[i], fid, pin.LOCAL_WORLD_ALIGNED)
        wps[i] = wps[i] + ramp * np.linalg.pinv(J) @ np.array([0, 0, 0.01, 0, 0, 0])
    bad = PathVector(space, [StraightPath(space, p, q) for p, q in zip(wps[:-1], wps[1:])])
    bad_doc = path_document(space, "ur5-tray", None, bad, problem.q_init, problem.q_goals,
                            doc["samples"]["step"], 0)
    bad_file = tmp_path / "bad.json"
    write_path_file(bad_doc, bad_file)
    assert main(["check", "ur5-tray", str(bad_file)]) == 1
    msg = capsys.readouterr().out
    assert "violates constraint 'tray'" in msg, msg
