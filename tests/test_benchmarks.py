"""The benchmark runner itself works (one seed, tiny budget, without HPP)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parent.parent


def test_compare_runner_one_seed(tmp_path):
    env = dict(os.environ, FOLIATION_BENCH_RESULTS=str(tmp_path))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "compare.py"), "--no-hpp", "--quick",
                          "--seeds", "1", "--problems", "ur5-obstacles", "--out", "t"],
                         capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads((tmp_path / "t.json").read_text())
    rows = data["rows"]
    assert len(rows) == 4 and all(r["problem"] == "ur5-obstacles" for r in rows)
    assert all(r["ours"]["runs"] == 1 and r["hpp"] is None for r in rows)
    assert all(r["our_runs"][0]["solved"] for r in rows)
    table = (tmp_path / "t.md").read_text()
    assert "| ur5-obstacles | birrt | dichotomy | certified |" in table
    for r in rows:  # the optimized path is never longer, and its figures reach the summary
        run = r["our_runs"][0]
        assert run["path_length_optimized"] <= run["path_length"] + 1e-9
        assert run["optimization_cpu_s"] >= 0 and "shortcut" in run["optimizer"]
        assert r["ours"]["length_optimized_median"] == run["path_length_optimized"]
    assert "our optimized" in table


def _load(name, path):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_compare_settings_pair_the_closest_validations():
    compare = _load("bench_compare", ROOT / "benchmarks" / "compare.py")
    from foliation.problems import resolve_problem

    for problem, planner, hval, step, ours, budget, quick in compare.SETTINGS:
        resolve_problem(problem)  # each row names a bundled problem
        assert (hval, ours) in {("dichotomy", "certified"), ("discretized", "discretized"),
                                ("discretized", "certified")}, problem
        assert (step is None) == (hval == "dichotomy"), problem
        assert 0 < quick <= budget
    rows = {(p, v): (s, b) for p, _, v, s, _, b, _ in compare.SETTINGS}
    assert rows[("grasp-ball-factory", "discretized")] == (0.05, 30)
    assert rows[("grasp-ball-in-box-factory", "discretized")] == (0.01, 60)
    assert rows[("ur3-spheres", "dichotomy")] == (None, 60)
    assert compare.footnotes("ur3-spheres", "manipulation", "dichotomy") == ["pairs", "ur3"]
    assert compare.footnotes("grasp-ball-factory", "manipulation", "discretized") == ["factory"]
    assert compare.footnotes("ur5-obstacles", "birrt", "dichotomy") == []


def test_hpp_driver_knows_the_problems_of_the_hpp_solver():
    # Both files only import pyhpp when solving, so they load without HPP.
    run_hpp = _load("bench_run_hpp", ROOT / "benchmarks" / "hpp" / "run_hpp.py")
    solver = _load("bench_hpp_solve", ROOT / "benchmarks" / "hpp" / "hpp_solve.py")
    assert set(run_hpp.PROBLEM_SETTINGS) == set(solver.PROBLEMS) == set(run_hpp.QUICK)
    assert run_hpp.PROBLEM_SETTINGS["grasp-ball-in-box-factory"]["step"] == 0.01
    args = solver.parse_args(["--problem", "ur3-spheres", "--seed", "7"])
    assert (args.planner, args.projector_step, args.hash_seed) == ("manipulation", 0.01, 7)
    assert solver.parse_args(["--problem", "grasp-ball-factory"]).projector_step == 0.1


def test_manipulation_benchmark_runs_the_planner_option_against_its_baseline(tmp_path):
    env = dict(os.environ, FOLIATION_BENCH_RESULTS=str(tmp_path))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_manipulation.py"), "--quick",
                          "--seeds", "1", "--problems", "grasp-ball-factory", "--validations", "discretized",
                          "--local-targets", "0", "1"],
                         capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads((tmp_path / "manipulation-quick.json").read_text())["results"]
    assert [r["local_targets"] for r in res] == [0.0, 1.0]
    assert all(r["summary"]["solved"] == 1 for r in res)
    assert "| grasp-ball-factory | discretized 0.05 | 0 |" in (tmp_path / "manipulation-quick.md").read_text()


def test_solutions_are_checked_with_the_command_line(tmp_path):
    env = dict(os.environ, FOLIATION_BENCH_RESULTS=str(tmp_path))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "check_solutions.py"), "--seeds", "1",
                          "--problems", "grasp-ball-factory", "--out", "c"],
                         capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    (row,) = json.loads((tmp_path / "c.json").read_text())["rows"]
    assert row["solved"] == 1 and row["accepted"] == 1
