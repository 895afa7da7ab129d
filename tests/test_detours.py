"""Detours through other states removed: a grasp and a release that bring the system back
to a leaf it left are replaced by a loop of that leaf's state, valid and shorter."""

from __future__ import annotations

import json

import numpy as np
import pytest

from foliation.cli.main import main
from foliation.optimization.transition_shortcut import remove_detours
from foliation.problems import load_problem, resolve_problem


def _changes(graph, edges) -> int:
    states = [graph.state_of(edges[0].path.initial).name] + [graph.state_of(e.path.end).name for e in edges]
    return sum(a != b for a, b in zip(states, states[1:], strict=False))


@pytest.fixture(scope="module")
def ur3():
    pb = load_problem(resolve_problem("ur3-spheres")).build()
    res = pb.make_planner().solve(np.random.default_rng(4))
    assert res.solved
    return pb, res


def test_a_grasp_release_detour_is_removed(ur3):
    pb, res = ur3
    edges = list(res.edges)
    before = _changes(pb.graph, edges)
    out = remove_detours(pb.motions, edges)
    assert _changes(pb.graph, out) < before  # seed 4 plans 10 changes, a detour removable
    assert _changes(pb.graph, out) >= 6
    assert sum(e.path.length for e in out) < sum(e.path.length for e in edges)
    assert np.array_equal(out[0].path.initial, edges[0].path.initial)
    assert np.array_equal(out[-1].path.end, edges[-1].path.end)
    for a, b in zip(out, out[1:], strict=False):  # still one continuous path
        assert pb.space.distance(a.path.end, b.path.initial) < 1e-9
    for e in out:  # each piece is its transition's, on its leaf
        assert pb.motions.same_leaf(e.label, e.path.initial, e.path.end)


def test_nothing_to_remove_leaves_the_path_as_it_is(ur3):
    pb, res = ur3
    out = remove_detours(pb.motions, list(res.edges))
    assert remove_detours(pb.motions, out) == out


def test_the_optimized_path_changes_state_six_times_and_passes_check(tmp_path):
    out = tmp_path / "path.json"
    assert main(["solve", "ur3-spheres", "--seed", "3", "-o", str(out), "-q"]) == 0
    assert main(["check", "ur3-spheres", str(out)]) == 0
    stats = json.loads(out.read_text())["stats"]
    assert stats["metrics"]["state_changes"] == 6
    assert stats["optimization"]["edges_removed_with_detours"] > 0
