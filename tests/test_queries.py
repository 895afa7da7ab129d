"""Queries of manipulation problems checked before planning: bounds, how far the
projections onto a state move a configuration, locked joint values within bounds."""

from __future__ import annotations

import pytest
import yaml

from foliation.cli.main import main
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
           "by 0.075 m (projection_limits: 0.01 m, 0.1 rad), to satisfy 'pokeball/bottom on ground/surface'" in err


def test_projection_limits_can_be_raised(tmp_path):
    def edit(d):
        d["initial"][8] = 0.1
        d["projection_limits"] = {"translation": 0.1}
    pb = load_problem(_copy(tmp_path, "grasp-ball-factory", edit)).build()
    assert abs(pb.q_init[8] - 0.025) < 1e-4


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
