"""Failure statistics that point at the cause: the colliding pairs of each transition's
collision failures, in the run's statistics, the path file, ``solve -v`` and the graph
picture."""

from __future__ import annotations

import json
import logging

import numpy as np

from foliation.cli.main import main
from foliation.manipulation.export import to_dot, top_pairs
from foliation.manipulation.planner import TransitionStats
from foliation.planners import PlannerOptions
from foliation.problems import load_problem, resolve_problem


def test_top_pairs_are_counted_and_sorted():
    s = TransitionStats()
    for p in ["a / b", "c / d", "a / b", None, "e / f", "a / b", "c / d"]:
        s.add_collision(p)
    assert s.collision == 7
    assert s.top_pairs() == [("a / b", 3), ("c / d", 2), ("e / f", 1)]
    d = s.as_dict()
    assert d["failures"]["collision"] == 7 and d["colliding_pairs"] == {"a / b": 3, "c / d": 2, "e / f": 1}
    assert top_pairs(d, 2) == [("a / b", 3), ("c / d", 2)]


def test_a_run_counts_the_pairs_that_stopped_its_extensions():
    pb = load_problem(resolve_problem("ur3-spheres")).build()
    res = pb.make_planner(options=PlannerOptions(max_iterations=30, time_limit=120)).solve(
        np.random.default_rng(1))
    stats = res.details["transitions"]
    with_pairs = {k: v for k, v in stats.items() if v.get("colliding_pairs")}
    assert with_pairs
    for v in stats.values():
        assert sum(v.get("colliding_pairs", {}).values()) <= v["failures"]["collision"]
    name, entry = max(with_pairs.items(), key=lambda x: x[1]["failures"]["collision"])
    (pair, n), *_ = top_pairs(entry)
    assert f"{pair} {n}" in to_dot(pb.graph, stats)


def test_solve_verbose_names_the_pairs_and_the_path_file_keeps_them(tmp_path, caplog):
    out = tmp_path / "path.json"
    with caplog.at_level(logging.DEBUG, logger="foliation"):
        assert main(["-v", "solve", "ur3-spheres", "--seed", "3", "-o", str(out)]) == 0
    err = caplog.text
    doc = json.loads(out.read_text())
    entries = [(k, v) for k, v in doc["stats"]["transitions"].items() if v.get("colliding_pairs")]
    assert entries
    name, entry = entries[0]
    (pair, n), *_ = top_pairs(entry)
    assert f"transition {name}: chosen {entry['chosen']}" in err and f"{pair} ({n})" in err
