"""External solvers as planners of a campaign (a fake solver script stands for HPP: the
tests never need HPP), and the checks of every problem x planner setting before any run."""

from __future__ import annotations

import json
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from foliation.campaign.database import read_runs
from foliation.cli.main import main

# The command line and JSON line of benchmarks/hpp/hpp_solve.py; what it does follows the
# seed: 1 solves (copying --fixture's samples), 2 runs out of its budget, 3 hangs, 4 dies
# without a line, 5 allocates 200 MB then solves, 6 spins until the CPU limit kills it,
# 7 reports an error of its own.
FAKE_SOLVER = textwrap.dedent('''
    import argparse, json, shutil, sys, time
    ap = argparse.ArgumentParser()
    for a in ("--problem", "--validation", "--planner", "--samples-out", "--fixture", "--extra"):
        ap.add_argument(a)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--step", type=float)
    ap.add_argument("--cpu-budget", type=float)
    ap.add_argument("--check-samples", type=int)
    ap.add_argument("--no-optimize", action="store_true")
    args = ap.parse_args()
    print("solver chatter on stdout is skipped", flush=True)
    rec = {"argv": sys.argv[1:], "solved": False, "cpu_time_s": None, "wall_time_s": 0.01, "nodes": 7,
           "steps": 3, "setup_cpu_s": 0.02, "error": None}
    if args.seed == 3:
        time.sleep(120)
    if args.seed == 4:
        sys.stderr.write("segfault-like death\\n")
        sys.exit(-11 % 256)
    if args.seed == 5:
        block = bytearray(200 * 1024 * 1024)
        block[::4096] = b"x" * len(block[::4096])
    if args.seed == 6:
        while True:
            pass
    if args.seed == 2:
        rec.update(cpu_time_s=args.cpu_budget, cpu_time_used_s=args.cpu_budget + 0.01,
                   error=f"CPU budget {args.cpu_budget:g} s exhausted")
    elif args.seed == 7:
        rec.update(error="RuntimeError: no path projector")
    else:
        rec.update(solved=True, cpu_time_s=0.125, path_length=3.0, path_length_optimized=2.0,
                   optimization_cpu_s=0.01, path_subpaths_optimized=4,
                   path_check_optimized={"samples": 11, "invalid": 0})
        shutil.copyfile(args.fixture, args.samples_out)
    print(json.dumps(rec))
''')


def _fixture(tmp_path: Path) -> tuple[Path, float]:
    """Samples of the straight segment between ur5-obstacles' initial and goal
    configurations, coordinates in reverse order (the reader reorders them), and the
    joint-space length they make."""
    from foliation.problems.problem import load_problem, resolve_problem

    problem = load_problem(resolve_problem("ur5-obstacles")).build()
    q0, q1 = problem.q_init, problem.q_goals[0]
    qs = np.array([q0 + (q1 - q0) * t for t in np.linspace(0, 1, 11)])
    names = [j.name for j in problem.space.joints]
    f = tmp_path / "fixture.npz"
    np.savez(f, q=qs[:, ::-1], names=np.asarray(names[::-1]))
    return f, float(np.abs(q1 - q0).sum())


def _campaign(tmp_path: Path, seeds, python: str | None = sys.executable, budget=None, **planner) -> Path:
    script = tmp_path / "fake_solver.py"
    script.write_text(FAKE_SOLVER)
    fixture, _ = _fixture(tmp_path)
    ext = {"script": "fake_solver.py", "solves": {"ur5-obstacles": ["birrt", "diffusing"]},
           "validations": {"certified": "dichotomy", "discretized": "discretized"},
           "args": ["--fixture", str(fixture), "--check-samples", "11"],
           "problem_args": {"ur5-obstacles": ["--extra", "x"]}, "setup": "bash make_env.sh"}
    if python is not None:
        ext["python"] = python
    doc = {"schema": 1, "name": "fake", "problems": ["ur5-obstacles"],
           "planners": [{"name": "fake", "time_limit": 5, "external": ext, **planner}],
           "validations": [{"method": "certified"}, {"method": "discretized", "step": 0.02}],
           "seeds": seeds, "budget": budget or {"setup_s": 5, "grace_s": 1}}
    f = tmp_path / "campaign.yaml"
    f.write_text(yaml.safe_dump(doc))
    return f


def _runs(db: Path) -> dict[tuple[int, str], dict]:
    return {(r["seed"], r["validation"]): r for r in read_runs(db)}


def test_an_external_solver_runs_in_its_own_process_into_the_same_rows(tmp_path):
    f = _campaign(tmp_path, [1, 2, 4, 5, 7], planner="diffusing")
    db = tmp_path / "r.db"
    assert main(["campaign", "run", str(f), "-o", str(db), "-q", "-j", "2"]) == 0
    runs = _runs(db)
    assert len(runs) == 10
    _, length = _fixture(tmp_path)
    solved = runs[(1, "discretized-0.02")]
    assert solved["status_name"] == "solved" and solved["solved"]
    argv = json.loads(solved["solver_record"])["argv"]
    assert argv[:10] == ["--problem", "ur5-obstacles", "--seed", "1", "--validation", "discretized",
                         "--cpu-budget", "5", "--step", "0.02"]
    assert argv[10:12] == ["--planner", "diffusing"] and argv[-4:-2] == ["--extra", "x"]
    assert "--step" not in json.loads(runs[(1, "certified")]["solver_record"])["argv"]
    assert json.loads(runs[(1, "certified")]["solver_record"])["argv"][5] == "dichotomy"
    assert solved["time"] == 0.125 and solved["cpu_time"] == 0.125 and solved["graph_states"] == 7
    assert solved["iterations"] == 3 and solved["setup_time"] == 0.02
    assert solved["solution_length"] == 2.0 and solved["length_before_optimization"] == 3.0
    assert solved["solution_segments"] == 4 and solved["path_valid"]
    # foliation's common metric of the solver's samples, reordered to the problem's layout
    assert solved["robot_joint_length"] == pytest.approx(length, rel=1e-9)
    assert json.loads(solved["metrics"])["robot_joint_length"] == {"ur5": pytest.approx(length, rel=1e-9)}
    assert solved["memory"] > 5 and solved["memory_start"] is None  # a whole interpreter's peak
    assert solved["total_cpu_time"] > 0 and solved["total_wall_time"] > 0
    over = runs[(2, "certified")]
    assert over["status_name"] == "not_solved" and over["time"] == 5.0 and over["cpu_time"] == 5.01
    assert over["failure_reason"] == "planner: CPU budget 5 s exhausted"
    dead = runs[(4, "certified")]
    assert dead["status_name"] == "crash" and "exit code 245" in dead["failure_reason"]
    assert "segfault-like death" in dead["failure_reason"] and dead["time"] == 5.0
    big, small = runs[(5, "certified")], runs[(1, "certified")]
    assert big["solved"] and big["memory"] - small["memory"] > 190
    err = runs[(7, "certified")]
    assert err["status_name"] == "error"
    assert err["failure_reason"] == "solver: RuntimeError: no path projector"


def test_external_runs_past_their_budget_are_timeouts(tmp_path):
    # seed 3 sleeps: killed past its wall budget (0.5 + 1 s); the CPU budget is set by the
    # kernel: seed 6 spins until RLIMIT_CPU (time limit 0.5 + setup 1 + grace 0.5 = 2 s)
    f = _campaign(tmp_path, [3], budget={"setup_s": 1, "grace_s": 0.5, "wall_s": 1}, time_limit=0.5)
    db = tmp_path / "r.db"
    t = time.monotonic()
    assert main(["campaign", "run", str(f), "-o", str(db), "-q", "-j", "2"]) == 0
    assert time.monotonic() - t < 30
    for r in read_runs(db):
        assert r["status_name"] == "timeout" and "wall budget (1 s + 0.5 s grace)" in r["failure_reason"]
    f = _campaign(tmp_path, [6], budget={"setup_s": 1, "grace_s": 0.5, "wall_s": 60}, time_limit=0.5)
    db = tmp_path / "r2.db"
    assert main(["campaign", "run", str(f), "-o", str(db), "-q", "-j", "2"]) == 0
    for r in read_runs(db):
        assert r["status_name"] == "timeout" and "CPU budget (1.5 s + 0.5 s grace)" in r["failure_reason"]


def test_a_missing_solver_environment_is_refused_before_any_run(tmp_path, capsys, monkeypatch):
    f = _campaign(tmp_path, [1], python=str(tmp_path / "no-venv"))
    db = tmp_path / "r.db"
    assert main(["campaign", "run", str(f), "-o", str(db)]) == 2
    err = capsys.readouterr().err
    assert f"{f}: planners[0].external.python: " in err
    assert f"Python interpreter {tmp_path / 'no-venv'} (from external.python), which does not exist" in err
    assert "make it with `bash make_env.sh`" in err and "Traceback" not in err
    assert not db.exists()
    # a virtual environment's folder: its bin/python
    (tmp_path / "venv").mkdir()
    f = _campaign(tmp_path, [1], python=str(tmp_path / "venv"))
    assert main(["campaign", "run", str(f), "-o", str(db)]) == 2
    assert f"{tmp_path / 'venv' / 'bin' / 'python'} (from external.python)" in capsys.readouterr().err
    # no interpreter named: $FOLIATION_HPP_VENV's, whose bin/python is missing
    f = _campaign(tmp_path, [1], python=None)
    monkeypatch.setenv("FOLIATION_HPP_VENV", str(tmp_path / "hpp-venv"))
    assert main(["campaign", "run", str(f), "-o", str(db)]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'hpp-venv' / 'bin' / 'python'} (from $FOLIATION_HPP_VENV)" in err
    assert not db.exists()


BAD = """
schema: 1
name: bad-per-problem
problems:
  - grasp-ball-factory
  - problem: ur5-obstacles
    planners: [birrt, fast, mrrt, hpp, hpx]
  - problem: grasp-ball-factory
    name: random
    planners: [mrrt, hpp]
    randomize: {initial: {pokeball/root_join: {x: [0.2, 0.3]}, ur5/elbow_joint: {x: [0, 1]}}}
planners:
  - {name: birrt, planner: birrt}
  - {name: fast, planner: birt, leaf_sampling: 0.5}
  - {name: mrrt, local_targets: 0.3}
  - name: hpp
    external: {script: solver.py, python: %s, solves: {ur5-obstacle: [birrt]}}
seeds: [1]
"""


def test_planner_settings_are_checked_for_every_problem_before_any_run(tmp_path, capsys):
    (tmp_path / "solver.py").write_text("")
    f = tmp_path / "c.yaml"
    f.write_text(BAD % sys.executable)
    db = tmp_path / "r.db"
    t = time.monotonic()
    assert main(["campaign", "run", str(f), "-o", str(db)]) == 2
    assert time.monotonic() - t < 20
    err = capsys.readouterr().err
    assert "Traceback" not in err and not db.exists()
    # the labels of a problem's planners, with close matches
    assert f"{f}: problems[1].planners[4]: no planner setting 'hpx'; did you mean 'hpp'?" in err
    f.write_text(BAD.replace(", hpx]", "]") % sys.executable)
    assert main(["campaign", "run", str(f), "-o", str(db)]) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    expected = [
        "planners[0].planner: problem 'grasp-ball-factory' (with a constraint graph) is solved by "
        "manipulation-rrt, states-path-finder, not 'birrt'; leave 'birrt' out of problems[0].planners",
        "planners[1].planner: problem 'ur5-obstacles' (without a constraint graph) is solved by birrt, "
        "diffusing, prm, not 'birt'; did you mean 'birrt'?",
        "planners[1].leaf_sampling: leaf_sampling is a setting of the Manipulation RRT; problem "
        "'ur5-obstacles' is solved by birt",
        "planners[2].local_targets: local_targets is a setting of the Manipulation RRT; problem "
        "'ur5-obstacles' is solved by birrt",
        "planners[3].external.solves: the external solver of 'hpp' does not solve problem "
        "'grasp-ball-factory' (it solves ur5-obstacle); leave 'hpp' out of problems[2].planners",
        "planners[3].external.solves: the external solver of 'hpp' does not solve problem 'ur5-obstacles' "
        "(it solves ur5-obstacle); did you mean 'ur5-obstacle'?",
        "problems[2].randomize.initial.pokeball/root_join: ",
        "problems[2].randomize.initial.ur5/elbow_joint.x: coordinate 'x' of joint ur5/elbow_joint",
    ]
    for e in expected:
        assert any(f"{f}: {e}" in ln for ln in lines), (e, err)
    assert "did you mean 'pokeball/root_joint'" in err
    # an external solver on a randomized problem: the query is foliation's to draw
    f.write_text(RANDOM_EXTERNAL % sys.executable)
    assert main(["campaign", "run", str(f), "-o", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (f"foliation: error: {f}: problems[0].randomize: randomized queries are drawn "
                           "by foliation's runs: the external solver of 'hpp' cannot take them; leave "
                           "'hpp' out of problems[0].planners"), err


RANDOM_EXTERNAL = """
schema: 1
name: random-external
problems:
  - problem: grasp-ball-factory
    randomize: {initial: {pokeball/root_joint: {x: [0.2, 0.3]}}}
planners:
  - name: hpp
    external: {script: solver.py, python: %s, solves: {grasp-ball-factory: [manipulation]}}
seeds: [1]
"""


def test_report_puts_both_sides_in_one_table(tmp_path):
    f = _campaign(tmp_path, [1])
    doc = yaml.safe_load(f.read_text())
    doc["planners"].insert(0, {"name": "ours", "time_limit": 5, "optimize": False})
    doc["validations"] = [{"method": "discretized", "step": 0.05}]
    f.write_text(yaml.safe_dump(doc))
    db, out = tmp_path / "r.db", tmp_path / "report"
    assert main(["campaign", "run", str(f), "-o", str(db), "-q", "-j", "2"]) == 0
    runs = {r["planner"]: r for r in read_runs(db)}
    assert runs["ours"]["solved"] and runs["fake"]["solved"]
    assert runs["ours"]["robot_joint_length"] > 0 and runs["fake"]["robot_joint_length"] > 0
    assert main(["campaign", "report", str(db), "-o", str(out)]) == 0
    md = (out / "report.md").read_text()
    assert "| ur5-obstacles | discretized-0.05 | ours | 1 | 100 % |" in md
    assert "| ur5-obstacles | discretized-0.05 | fake | 1 | 100 % |" in md
    assert (out / "time.png").stat().st_size > 1000


def _processes_running(needle: str) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if needle in cmd and "--problem" in cmd:
                out.append(int(d.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
def test_sigterm_to_the_driver_leaves_no_solver_process(tmp_path):
    import os
    import signal
    import subprocess

    f = _campaign(tmp_path, [3], budget={"setup_s": 100, "grace_s": 1})  # seed 3 hangs
    script = str(tmp_path / "fake_solver.py")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent.parent / "src")}
    proc = subprocess.Popen([sys.executable, "-m", "foliation", "campaign", "run", str(f), "-o",
                             str(tmp_path / "r.db"), "-q", "-j", "2"], env=env, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(_processes_running(script)) < 2:
        time.sleep(0.1)
    assert _processes_running(script), "the solver never started"
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(30) == 128 + signal.SIGTERM
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _processes_running(script):
        time.sleep(0.1)
    assert _processes_running(script) == []
