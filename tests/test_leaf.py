"""Continuous shortening on a leaf: the elastic band shortens a constrained run and keeps
its constraints; the optimized path still passes ``foliation check``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from foliation.cli.main import main
from foliation.optimization.leaf import straighten_on_leaf
from foliation.optimization.shortcut import ShortcutOptions, random_shortcut
from foliation.problems import load_problem, resolve_problem


@pytest.fixture(scope="module")
def tray():
    pb = load_problem(resolve_problem("ur5-tray")).build()
    res = pb.make_planner().solve(np.random.default_rng(1))
    assert res.solved
    return pb, random_shortcut(pb, res.path, np.random.default_rng(0), ShortcutOptions(50))


def test_a_leaf_constrained_run_is_shortened_with_its_constraints_kept(tray):
    pb, path = tray
    out = straighten_on_leaf(pb.motion, path, iterations=3)
    assert out.length < path.length - 1e-3  # after 50 random shortcuts, still shorter
    assert np.array_equal(out.initial, path.initial) and np.array_equal(out.end, path.end)
    threshold = pb.solver.options.error_threshold
    for t in np.linspace(0.0, out.length, 400):
        assert pb.solver.error(out(t)) <= threshold * 1.0001
    for piece in out.paths:
        assert pb.motion.validate(piece).valid


def test_a_path_without_room_is_returned_as_it_is(tray):
    pb, path = tray
    once = straighten_on_leaf(pb.motion, path, iterations=3)
    assert straighten_on_leaf(pb.motion, path, iterations=0) is path
    assert straighten_on_leaf(pb.motion, once, iterations=1).length <= once.length


def test_a_motion_without_constraints_is_refused():
    pb = load_problem(resolve_problem("ur5-obstacles")).build()
    with pytest.raises(ValueError, match="needs a motion with path constraints"):
        straighten_on_leaf(pb.motion, pb.motion.steer(pb.q_init, pb.q_goals[0]))


def test_solve_reports_the_gain_and_the_path_passes_check(tmp_path):
    out = tmp_path / "path.json"
    assert main(["solve", "ur5-tray", "--seed", "1", "-o", str(out), "-q"]) == 0
    assert main(["check", "ur5-tray", str(out)]) == 0
    stats = json.loads(out.read_text())["stats"]["optimization"]
    assert stats["leaf_straightening_gain"] > 0
