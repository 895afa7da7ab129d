"""Queries of manipulation problems checked before planning: bounds, how far the
projections onto a state move a configuration, locked joint values within bounds."""

from __future__ import annotations

import pytest
import yaml

from foliation.cli.main import main
from foliation.manipulation.factory import CONTACT_GAP
from foliation.problems import load_problem, resolve_problem
from foliation.problems.problem import bundled_examples


def _copy(tmp_path, name: str, edit) -> str:
    d = yaml.safe_load(resolve_problem(name).read_text())
    edit(d)
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return str(p)


def _refused(tmp_path, capsys, name, edit) -> str:
    p = _copy(tmp_path, name, edit)
    assert main(["solve", p, "-q", "-o", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and not (tmp_path / "o.json").exists()
    return err


def test_out_of_bounds_manipulation_goal_is_refused_not_clamped(tmp_path, capsys):
    def edit(d):
        d["goals"][0][6] = 0.9  # the ball's x; bounds +-0.4
    err = _refused(tmp_path, capsys, "grasp-ball-factory", edit)
    assert "goals[0]: the configuration is out of bounds: joint pokeball/root_joint[0] = 0.9 outside " \
           "bounds [-0.4, 0.4]" in err


def test_a_projection_that_moves_the_object_far_is_refused(tmp_path, capsys):
    def edit(d):
        d["initial"][8] = 0.1  # the ball 7.5 cm above the ground
    err = _refused(tmp_path, capsys, "grasp-ball-factory", edit)
    assert "initial: project_initial: projecting onto state 'free' would move joint pokeball/root_joint " \
           "by 0.0745 m (projection_limits: 0.01 m, 0.1 rad), to satisfy 'pokeball/bottom on ground/surface'" in err


def test_a_configuration_only_near_its_state_is_refused_with_a_hint(tmp_path, capsys):
    def edit(d):
        d.pop("project_initial")  # the ball given on the ground polygon, not CONTACT_GAP above
    err = _refused(tmp_path, capsys, "grasp-ball-factory", edit)
    assert "initial: initial configuration is in state 'free' only within the membership tolerance: " \
           "'pokeball/bottom on ground/surface' (residual 0.0005)" in err
    assert "project it onto the state (project_initial / project_goals: free)" in err


def test_projection_limits_can_be_raised(tmp_path):
    def edit(d):
        d["initial"][8] = 0.1
        d["projection_limits"] = {"translation": 0.1}
    pb = load_problem(_copy(tmp_path, "grasp-ball-factory", edit)).build()
    assert abs(pb.q_init[8] - 0.025 - CONTACT_GAP) < 1e-4


def test_a_support_whose_normal_points_down_is_refused(tmp_path, capsys):
    scenes = resolve_problem("grasp-ball-factory").parent / "scenes"
    srdf = (scenes / "ground.srdf").read_text().replace("4 0 1 2 3", "4 3 2 1 0")  # normal -z
    (tmp_path / "ground.srdf").write_text(srdf)

    def edit(d):
        d["models"][2]["srdf"] = str(tmp_path / "ground.srdf")
    err = _refused(tmp_path, capsys, "grasp-ball-factory", edit)
    assert "initial: project_initial: projecting onto state 'free' would move joint pokeball/root_joint by" in err
    assert "rad" in err and "'pokeball/bottom on ground/surface'" in err


def test_a_locked_joint_outside_its_bounds_is_refused(tmp_path, capsys):
    def edit(d):
        d["constraints"] = {"lock": {"type": "locked_joint", "joint": "ur5/elbow_joint", "value": 4.0}}
        d["path_constraints"] = ["lock"]
    err = _refused(tmp_path, capsys, "ur5-obstacles", edit)
    assert "constraints.lock.value: value 4 of joint ur5/elbow_joint (revolute) is outside its bounds " \
           "[-3.14159, 3.14159]" in err


@pytest.mark.parametrize("name", sorted(bundled_examples()))
def test_bundled_queries_pass_the_checks(name):
    load_problem(resolve_problem(name)).build().check_queries()


def _ball_in_the_wall(d):
    d["goals"][0][6:8] = [0.34, 0.0]  # the ball's centre inside a wall of the open box


def test_a_goal_with_the_object_inside_an_obstacle_is_refused(tmp_path, capsys):
    err = _refused(tmp_path, capsys, "grasp-ball-in-box-factory", _ball_in_the_wall)
    assert "goals: goal configuration 0 is invalid: collision between pokeball/base_link_0 and " \
           "box/base_link_0" in err


def test_check_refuses_a_transit_that_starts_with_the_object_inside_an_obstacle(tmp_path):
    """Along a transit, the resting ball and the world are linked rigidly and their pairs
    are not checked: the check must establish them at the path's start."""
    import numpy as np

    from foliation.paths.path import PathVector, StraightPath
    from foliation.problems.check import check_path
    from foliation.problems.pathfile import path_document

    def edit(d):
        d["initial"][6] = 0.34
        d["initial"][8] = 0.025 + CONTACT_GAP  # resting, exactly
        d.pop("project_initial")
    pb = load_problem(_copy(tmp_path, "grasp-ball-in-box-factory", edit)).build()
    q0 = pb.q_init
    q1 = q0.copy()
    q1[0] += 0.05  # the arm moves, the ball stays in the wall
    transit = next(t.name for t in pb.graph.transitions if t.name.startswith("Loop | f"))
    seg = PathVector(pb.space, [StraightPath(pb.space, q0, q1)])
    doc = path_document(pb.space, "forged", None, None, q0, [q1], labels=[{"transition": transit,
                        "state": "free", "reversed": False}], segment_paths=[seg])
    # the transit alone would pass: its checker skips the ball's pairs with the world
    assert pb.motions.motion(transit).validate(seg.paths[0]).valid
    res = check_path(pb, doc)
    assert not res.valid
    assert "the problem's query is invalid (initial)" in res.message
    assert "collision between pokeball/base_link_0 and box/base_link_0" in res.message
    assert np.isfinite(q1).all()


def test_check_names_the_clearance_it_certifies_down_to(tmp_path, capsys):
    out = tmp_path / "path.json"
    assert main(["solve", "ur5-obstacles", "--seed", "1", "-o", str(out), "-q"]) == 0
    assert main(["check", "ur5-obstacles", str(out), "--min-clearance", "0.05"]) == 1
    text = capsys.readouterr().out
    assert "closer than 0.05 m" in text and "min_clearance = 0.05 m, `foliation check --min-clearance`" in text
    assert main(["check", "ur5-obstacles", str(out), "--min-clearance", "0"]) == 2
    assert "--min-clearance: expected a finite number > 0 and <= 1, got '0'" in capsys.readouterr().err
