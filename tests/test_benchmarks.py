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
        # whole-process CPU (measured by the parent) covers the planning; the common metric
        assert run["process_cpu_net_s"] > run["cpu_time_s"] and run["arm_length_rad"] > 0
        assert r["ours"]["process_cpu_median_s"] == run["process_cpu_net_s"]
    assert data["foliation_source"]["path"] and "compare.py" in data["command"]
    assert "our process CPU (s)" in table and "our arm length (rad)" in table
    assert "our length / optimized" in table
    for r in rows:  # the common metric, measured by compare.py from the samples
        common = r["our_runs"][0]["common"]
        assert common["robot_joint_length"]["ur5"] > 0 and common["trajectory_duration_s"] > 0
        assert r["ours"]["common_robot_length_median"] == common["robot_joint_length_total"]
    assert "robot joint length HPP / ours (rad, m)" in table


def test_start_runner_one_run(tmp_path):
    """bench_start.py measures this tree's whole solve process and writes its results."""
    env = dict(os.environ, FOLIATION_BENCH_RESULTS=str(tmp_path))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_start.py"), "--runs", "1",
                          "--no-hpp", "--bytecode", "as-is", "--baseline", str(ROOT), "--out", "s"],
                         capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads((tmp_path / "s.json").read_text())
    rows = data["modes"]["as-is"]["rows"]
    assert len(rows) == 1 and rows[0]["runs"] == 1 and rows[0]["solved"] == 1
    assert rows[0]["cpu_median_s"] > rows[0]["planning_cpu_median_s"] > 0
    assert "grasp-ball-factory" in data["solve_command"]
    assert "| this tree" in (tmp_path / "s.md").read_text()


def _load(name, path):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_compare_settings_pair_the_closest_validations():
    compare = _load("bench_compare", ROOT / "benchmarks" / "compare.py")
    from foliation.problems import resolve_problem

    for st in compare.SETTINGS:
        resolve_problem(st.problem)  # each row names a bundled problem
        # construction-set: HPP's benchmark validates with Progressive (tolerance 0.02)
        assert (st.hpp_validation, st.our_validation) in {("dichotomy", "certified"),
                                                          ("progressive", "certified"),
                                                          ("discretized", "discretized")}, st
        assert (st.step is None) == (st.hpp_validation != "discretized"), st
        assert 0 < st.quick_budget <= st.budget
    rows = {(s.problem, s.hpp_validation, s.hpp_variant, s.projector_step): (s.step, s.budget)
            for s in compare.SETTINGS}
    assert rows[("grasp-ball-factory", "discretized", None, None)] == (0.05, 30)
    assert rows[("grasp-ball-in-box-factory", "discretized", None, None)] == (0.01, 60)
    # both sides at each projector step on ur3-spheres
    assert rows[("ur3-spheres", "dichotomy", None, 0.01)] == rows[("ur3-spheres", "dichotomy", None, 0.1)] == (None, 60)
    # one grasp-ball-in-box variant, run by both sides
    assert [(s.hpp_validation, s.our_validation) for s in compare.SETTINGS
            if s.problem == "grasp-ball-in-box"] == [("discretized", "discretized")]
    assert ("grasp-ball", "dichotomy", "drop-pairs", None) in rows
    assert compare.footnotes("ur3-spheres", "manipulation", "dichotomy") == ["pairs", "ur3"]
    assert compare.footnotes("grasp-ball-factory", "manipulation", "discretized") == ["factory"]
    assert compare.footnotes("ur5-obstacles", "birrt", "dichotomy") == []
    assert "bracket" in compare.footnotes("grasp-ball", "manipulation", "dichotomy")
    assert compare.footnotes("grasp-ball", "manipulation", "dichotomy", "drop-pairs") == ["dropped"]


def test_path_metrics_are_the_same_function_on_both_sides():
    import numpy as np

    ours = _load("bench_ours_solve", ROOT / "benchmarks" / "ours_solve.py")
    solver = _load("bench_hpp_solve2", ROOT / "benchmarks" / "hpp" / "hpp_solve.py")
    qs = np.array([[0.0, 0.0, 0.5], [0.1, -0.2, 0.7], [0.3, -0.1, 0.2]])
    lo, hi = np.array([-1.0, -1.0, -0.4]), np.array([1.0, 1.0, 0.4])
    names = ["a", "b", "ball"]
    m = ours.path_metrics(qs, [0, 1], lo, hi, names)
    assert m == solver.path_metrics(qs, [0, 1], lo, hi, names)
    assert abs(m["arm_length_rad"] - (0.1 + 0.2 + 0.2 + 0.1)) < 1e-12
    assert abs(m["bound_excursion"] - 0.3) < 1e-12 and m["bound_excursion_coordinate"] == "ball"


def test_summary_is_rendered_from_the_results(tmp_path):
    summary = _load("bench_summary", ROOT / "benchmarks" / "summary.py")
    run = {"solved": True, "cpu_time_s": 1.0, "process_cpu_net_s": 2.0, "arm_length_rad": 3.0,
           "arm_length_rad_half_samples": 3.0, "raw_bound_excursion": 0.25,
           "raw_bound_excursion_coordinate": "pokeball/root_joint[0]", "projector": {"step": 0.1},
           "projector_step": 0.1, "measurement_cpu_s": 0.1, "bound_excursion": 0.0, "hpp_version": "9.0.2"}
    side = {"runs": 1, "solved": 1, "cpu_median_s": 1.0, "process_cpu_median_s": 2.0,
            "arm_length_median_rad": 3.0, "nodes_median": 5}
    row = {"problem": "grasp-ball-factory", "planner": "manipulation", "hpp_validation": "dichotomy",
           "hpp_variant": None, "footnotes": ["pairs", "factory"], "our_validation": "certified",
           "step": None, "projector_step": None, "budget_cpu_s": 30, "hpp": side, "ours": side,
           "ratio": 1.0, "process_ratio": 1.0, "hpp_runs": [run], "our_runs": [run]}
    payload = {"machine": {"commit": "abc", "date": "d", "cpus": 2, "machine": "x", "python": "3"},
               "foliation_source": {"commit": "def", "dirty": False, "path": "/tmp/t"},
               "command": "python benchmarks/compare.py", "seeds": 1, "samples": 4001, "rows": [row]}
    text = summary.render_summary([("t", payload)], "python benchmarks/summary.py")
    assert "commit **def**" in text and "`python benchmarks/compare.py`" in text
    assert "| grasp-ball-factory | manipulation | dichotomy (1) (2) | certified | 0.1 | 30 |" in text
    assert "1 of 1 solved raw paths, by 25 cm (pokeball x)" in text


def test_hpp_driver_knows_the_problems_of_the_hpp_solver():
    # Both files only import pyhpp when solving, so they load without HPP.
    run_hpp = _load("bench_run_hpp", ROOT / "benchmarks" / "hpp" / "run_hpp.py")
    solver = _load("bench_hpp_solve", ROOT / "benchmarks" / "hpp" / "hpp_solve.py")
    assert set(run_hpp.PROBLEM_SETTINGS) == set(solver.PROBLEMS) == set(run_hpp.QUICK)
    assert run_hpp.PROBLEM_SETTINGS["grasp-ball-in-box-factory"]["step"] == 0.01
    args = solver.parse_args(["--problem", "ur3-spheres", "--seed", "7"])
    assert (args.planner, args.projector_step, args.hash_seed) == ("manipulation", 0.01, 7)
    assert solver.parse_args(["--problem", "grasp-ball-factory"]).projector_step == 0.1
    cs = solver.parse_args(["--problem", "construction-set"])
    assert (cs.validation, cs.tolerance, cs.projector_step) == ("progressive", 0.02, 0.05)
    given = solver.parse_args(["--problem", "construction-set", "--validation", "progressive"])
    assert given.tolerance == 0.02
    assert solver.parse_args(["--problem", "grasp-ball"]).validation == "discretized"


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


def test_common_metric_reorders_named_samples():
    import numpy as np

    from foliation.problems import load_problem, resolve_problem

    metrics = _load("bench_metrics_common", ROOT / "benchmarks" / "metrics.py")
    pb = load_problem(resolve_problem("grasp-ball")).build()
    q0 = pb.q_init.copy()
    q1 = q0.copy()
    q1[0] += 0.5  # the shoulder pan
    q1[7] += 0.2  # the ball, 0.2 m along y
    names = [None] * pb.space.nq
    for j in pb.space.joints:
        for i in range(j.nq):
            names[j.q_offset + i] = j.name if j.nq == 1 else f"{j.name}[{i}]"
    order = list(range(pb.space.nq))[::-1]  # the samples' columns in another order
    qs = np.array([q0, q1])[:, order]
    m = metrics.common_metrics(pb, qs, [names[k] for k in order])
    assert abs(m["robot_joint_length"]["ur5"] - 0.5) < 1e-9
    assert abs(m["object_translation_m"]["pokeball"] - 0.2) < 1e-9
    assert m["trajectory_duration_s"] > 0 and m["trajectory_stops"] == 2


def test_peer_scenes_are_nested_files_that_keep_the_queries_free(tmp_path):
    import yaml

    from foliation.problems import load_problem, resolve_problem

    scenes = _load("bench_peer_scenes", ROOT / "benchmarks" / "peers" / "scenes.py")
    files = scenes.write_scenes(tmp_path, (0, 2, 5), seed=0)  # loads each back, checks its queries
    assert files[0] == resolve_problem("ur5-obstacles")
    small, large = (yaml.safe_load(files[k].read_text()) for k in (2, 5))
    assert [o["name"] for o in large["obstacles"]] == [f"box_{i:02d}" for i in range(5)]
    assert small["obstacles"] == large["obstacles"][:2]  # nested: the first boxes of the larger scene
    committed = ROOT / "benchmarks" / "peers" / "scenes" / "ur5-obstacles-5.yaml"
    assert yaml.safe_load(committed.read_text()) == large  # the committed files are what it writes
    problem = load_problem(files[5]).build()
    prims = scenes.environment_primitives(problem)
    assert len(prims) == 8 + 5 and {p["shape"] for p in prims} == {"box", "cylinder"}
    assert len(scenes.checked_pairs(problem)) == 71 + 5 * 7


def test_peer_benchmark_runs_and_checks_every_path(tmp_path):
    """foliation's two sides always; the peers' too when their venvs exist (setup_peers.sh)."""
    cache = Path.home() / ".cache" / "foliation"  # the venvs bench_peers.py looks for
    venvs = {"ompl": os.environ.get("FOLIATION_OMPL_VENV", cache / "ompl-venv"),
             "roboplan": os.environ.get("FOLIATION_PEERS_VENV", cache / "peers-venv")}
    sides = ["certified", "discretized"]
    sides += [k for k, venv in venvs.items() if (Path(venv) / "bin" / "python").exists()]
    env = dict(os.environ, FOLIATION_BENCH_RESULTS=str(tmp_path))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_peers.py"), "--quick",
                          "--seeds", "1", "--scenes", "0", "--configs", "5", "--repeats", "1",
                          "--sides", *sides, "--paths", str(tmp_path / "paths"), "--out", "p"],
                         capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads((tmp_path / "p.json").read_text())
    assert sorted(data["results"]) == sorted(f"{s}@0" for s in sides)
    for key, r in data["results"].items():
        (run,) = r["runs"]
        assert run["solved"] and run["cpu_s"] > 0, key
        assert Path(run["check"]["path_file"]).exists() and run["check"]["cli_agrees"], key
        if key.startswith(("certified", "discretized")):
            assert run["check"]["valid"], run["check"]["message"]
    agree = data["pose_agreement"]["0"]
    assert all(agree[w] == agree["configurations"] for w in ("ompl", "roboplan") if w in sides)
    table = (tmp_path / "p.md").read_text()
    assert "| 0 (71) | foliation bi-RRT, certified | 1/1 |" in table and "certified / discretized" in table
