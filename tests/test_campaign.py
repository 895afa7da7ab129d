"""Campaigns: strict files, isolated runs, the same results per seed on every executor,
resumption after SIGTERM with every run exactly once, timeouts, randomized queries,
reports."""

from __future__ import annotations

import gzip
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from foliation.campaign.database import read_runs
from foliation.campaign.engine import run_campaign
from foliation.campaign.executors import LocalExecutor
from foliation.campaign.report import median_ci
from foliation.campaign.spec import load_campaign
from foliation.cli.main import main

SRC = Path(__file__).parent.parent / "src"

CAMPAIGN_2x2x3 = """
schema: 1
name: two-by-two-by-three
problems: [ur5-obstacles, grasp-ball-factory]
planners:
  - {name: default, time_limit: 20}
  - {name: raw, time_limit: 20, optimize: false}
validations: [{method: discretized, step: 0.05}]
seeds: {start: 0, count: 3}
budget: {setup_s: 30, grace_s: 5}
"""

COMPARED = ("run_key", "solved", "status", "graph_states", "iterations", "collision_checks",
            "solution_length", "robot_joint_length", "state_changes", "transitions")


def _write(tmp_path: Path, text: str, name: str = "campaign.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _outcomes(db: Path) -> dict[str, tuple]:
    return {r["run_key"]: tuple(r[k] for k in COMPARED) for r in read_runs(db)}


@pytest.fixture(scope="module")
def local_db(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("campaign")
    f = _write(d, CAMPAIGN_2x2x3)
    db = d / "local.db"
    assert main(["campaign", "run", str(f), "-o", str(db), "--jobs", "2", "-q"]) == 0
    return db


def test_campaign_records_every_run_with_its_figures(local_db):
    runs = read_runs(local_db)
    assert len(runs) == 2 * 2 * 3
    assert len({r["run_key"] for r in runs}) == 12
    assert all(r["solved"] and r["status_name"] == "solved" for r in runs)
    for r in runs:
        assert r["memory"] > 0 and r["time"] > 0 and r["cpu_time"] > 0
        assert r["graph_states"] > 0 and r["collision_checks"] > 0
        assert r["solution_length"] > 0 and r["robot_joint_length"] > 0
    grasp = [r for r in runs if r["problem"] == "grasp-ball-factory"]
    assert all(r["state_changes"] >= 2 and r["transitions"] >= 2 for r in grasp)
    raw = {r["seed"]: r for r in runs if r["planner"] == "raw" and r["problem"] == "ur5-obstacles"}
    opt = {r["seed"]: r for r in runs if r["planner"] == "default" and r["problem"] == "ur5-obstacles"}
    assert all(opt[s]["solution_length"] <= raw[s]["solution_length"] + 1e-9 for s in raw)


def test_database_has_the_ompl_schema(local_db):
    conn = sqlite3.connect(local_db)
    tables = {t for (t,) in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"experiments", "plannerConfigs", "runs", "enums", "progress"} <= tables
    cols = {c[1] for c in conn.execute("PRAGMA table_info(experiments)")}
    assert {"id", "name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname",
            "cpuinfo", "date", "seed", "setup"} <= cols
    cols = {c[1] for c in conn.execute("PRAGMA table_info(runs)")}
    assert {"id", "experimentid", "plannerid", "time", "memory", "solved", "status", "graph_states",
            "solution_length", "cpu_time", "collision_checks", "state_changes", "failure_reason"} <= cols
    assert conn.execute("SELECT count(*) FROM experiments").fetchone()[0] == 2
    assert conn.execute("SELECT count(*) FROM plannerConfigs").fetchone()[0] == 2
    assert conn.execute("SELECT description FROM enums WHERE name = 'status' AND value = 0").fetchone()[0] \
        == "solved"
    conn.close()


def test_same_seed_same_results_on_a_second_run(local_db, tmp_path):
    c = load_campaign(_write(tmp_path, CAMPAIGN_2x2x3))
    db = tmp_path / "again.db"
    run_campaign(c, db, LocalExecutor(1))
    assert _outcomes(db) == _outcomes(local_db)


def test_same_seed_same_results_on_ray(local_db, tmp_path, monkeypatch):
    ray = pytest.importorskip("ray")
    from foliation.campaign.executors import RayExecutor

    # Ray starts its workers at nice 15: beside busy processes (the other test processes)
    # the runs would get a few percent of a core and take minutes
    monkeypatch.setenv("RAY_worker_niceness", "0")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": str(SRC)}})
    try:
        c = load_campaign(_write(tmp_path, CAMPAIGN_2x2x3))
        db = tmp_path / "ray.db"
        run_campaign(c, db, RayExecutor(init=False))
    finally:
        ray.shutdown()
    assert _outcomes(db) == _outcomes(local_db)


def test_sigterm_then_resume_records_every_run_exactly_once(tmp_path):
    f = _write(tmp_path, """
schema: 1
name: interrupted
problems: [grasp-ball-factory]  # runs of ~0.5 s: long enough to be interrupted
planners: [{name: default, time_limit: 10, optimize: false}]
seeds: {count: 8}
validations: [{method: discretized, step: 0.05}]
""")
    db = tmp_path / "r.db"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen([sys.executable, "-m", "foliation", "campaign", "run", str(f), "-o", str(db),
                             "-j", "1", "-q"], env=env, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    recorded = 0
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
        try:
            conn = sqlite3.connect(db)
            recorded = conn.execute("SELECT count(*) FROM runs").fetchone()[0]
            conn.close()
        except sqlite3.Error:
            continue
        if recorded >= 2:
            proc.send_signal(signal.SIGTERM)
            break
    rc = proc.wait(60)
    assert rc == 128 + signal.SIGTERM, proc.stderr.read().decode() if proc.stderr else ""
    before = {r["run_key"] for r in read_runs(db)}
    assert 2 <= len(before) < 8
    # without --resume the database is refused; with it, the campaign finishes
    assert main(["campaign", "run", str(f), "-o", str(db), "-q"]) == 2
    assert main(["campaign", "run", str(f), "-o", str(db), "-q", "--resume", "-j", "2"]) == 0
    keys = [r["run_key"] for r in read_runs(db)]
    assert len(keys) == 8 and len(set(keys)) == 8 and before <= set(keys)


BLOCKED = Path(__file__).parent / "data" / "blocked" / "ur5-blocked.yaml"  # no solution


def test_a_run_past_its_budget_is_a_timeout_and_the_campaign_goes_on(tmp_path):
    # planning may take 100 s of wall time on problems without a solution, a run's wall
    # budget is 0.3 s: each run is killed, recorded, and the next one runs
    f = _write(tmp_path, f"""
schema: 1
name: hang
problems: [{BLOCKED}, {{problem: {BLOCKED}, name: blocked-again}}]
planners: [{{name: long, time_limit: 100, clock: wall, optimize: false}}]
seeds: [0, 1]
validations: [{{method: discretized, step: 0.05}}]
budget: {{wall_s: 0.2, grace_s: 0.1}}
""")
    db = tmp_path / "r.db"
    t = time.monotonic()
    assert main(["campaign", "run", str(f), "-o", str(db), "-q", "-j", "2"]) == 0
    assert time.monotonic() - t < 30
    runs = read_runs(db)
    assert len(runs) == 4
    for r in runs:
        assert r["status_name"] == "timeout" and not r["solved"]
        assert "killed past its wall budget (0.2 s + 0.1 s grace)" in r["failure_reason"]
        assert r["time"] == 100.0  # OMPL's convention: a failed run counts the time limit


def _grandchildren() -> list[int]:
    """The processes whose parent is a child of this one (the runs, forked by the forkserver)."""
    parents: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parents[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
    children = {p for p, pp in parents.items() if pp == os.getpid()}
    return [p for p, pp in parents.items() if pp in children]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_a_killed_run_is_a_crash_and_the_campaign_goes_on(tmp_path):
    import threading

    f = _write(tmp_path, """
schema: 1
name: killed
problems: [grasp-ball-factory]  # runs of ~0.5 s: long enough to be interrupted
planners: [{name: default, time_limit: 10, optimize: false}]
validations: [{method: discretized, step: 0.05}]
seeds: {count: 3}
""")
    db = tmp_path / "r.db"
    codes = []
    t = threading.Thread(target=lambda: codes.append(main(["campaign", "run", str(f), "-o", str(db),
                                                           "-q", "-j", "1"])))
    before = set(_grandchildren())
    t.start()
    killed = None
    deadline = time.monotonic() + 60
    while killed is None and time.monotonic() < deadline:
        new = [p for p in _grandchildren() if p not in before]
        if new:
            killed = new[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    t.join(120)
    assert killed is not None and codes == [0]
    runs = read_runs(db)
    assert len(runs) == 3
    crashed = [r for r in runs if r["status_name"] == "crash"]
    assert len(crashed) == 1 and "SIGKILL" in crashed[0]["failure_reason"]
    assert sum(r["solved"] for r in runs) == 2


RANDOM = """
schema: 1
name: random-grasp
problems:
  - problem: grasp-ball-factory
    name: grasp-ball-random
    randomize:
      initial: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
      goal: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
  - problem: grasp-ball-factory
    name: out-of-bounds
    randomize: {initial: {pokeball/root_joint: {x: [5, 6]}}, attempts: 3}
planners: [{name: default, time_limit: 20}]
validations: [{method: discretized, step: 0.05}]
seeds: {count: 3}
store_paths: true
check_paths: true
"""


def test_randomized_queries_are_drawn_from_the_seed_and_checked(tmp_path):
    f = _write(tmp_path, RANDOM)
    db = tmp_path / "r.db"
    assert main(["campaign", "run", str(f), "-o", str(db), "-q", "-j", "2"]) == 0
    runs = read_runs(db)
    bad = [r for r in runs if r["problem"] == "out-of-bounds"]
    assert len(bad) == 3 and all(r["status_name"] == "invalid_query" and r["query_attempts"] == 3
                                 for r in bad)
    good = [r for r in runs if r["problem"] == "grasp-ball-random"]
    assert all(r["solved"] for r in good)
    assert all(r["path_valid"] for r in good), [r["path_check"] for r in good]  # re-checked
    starts = []
    for r in good:
        with gzip.open(Path(str(db) + ".paths") / r["path_file"], "rt") as fh:
            doc = json.load(fh)
        names = [e["name"] for e in doc["layout"]]
        off = doc["layout"][names.index("pokeball/root_joint")]["q_offset"]
        q0, q1 = np.asarray(doc["waypoints"][0]), np.asarray(doc["waypoints"][-1])
        for q in (q0, q1):
            assert 0.2 - 1e-3 <= q[off] <= 0.35 + 1e-3 and -0.2 - 1e-3 <= q[off + 1] <= 0.2 + 1e-3
        starts.append(tuple(q0[off:off + 2]))
    assert len(set(starts)) == 3  # each seed its own query
    # the same seeds draw the same queries
    db2 = tmp_path / "r2.db"
    assert main(["campaign", "run", str(f), "-o", str(db2), "-q"]) == 0
    assert _outcomes(db2) == _outcomes(db)


@pytest.mark.parametrize(("text", "where"), [
    ("planners: [{name: a, time_limt: 3}]",
     "planners[0]: unknown key 'time_limt'; did you mean 'time_limit'?"),
    ("planners: [{name: a, clock: cpux}]", "planners[0].clock"),
    ("planners: [{name: a}]\nseeds: {count: 0}", "seeds.count"),
    ("planners: [{name: a}]\nproblems: [ur5-obstacle]", "problems[0]: ur5-obstacle: no such problem"),
    ("planners: [{name: a}, {name: a}]", "planners[1]: 'a' appears twice"),
])
def test_bad_campaign_files_exit_2_naming_the_key(tmp_path, capsys, text, where):
    doc = {"schema": 1, "name": "bad", "problems": ["ur5-obstacles"], "seeds": [0]}
    doc.update(yaml.safe_load(text))
    f = _write(tmp_path, yaml.safe_dump(doc))
    assert main(["campaign", "run", str(f), "-o", str(tmp_path / "r.db")]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and where in err
    assert "Traceback" not in err
    assert not (tmp_path / "r.db").exists()


def test_report_writes_plots_and_table(local_db, tmp_path):
    out = tmp_path / "report"
    assert main(["campaign", "report", str(local_db), "-o", str(out)]) == 0
    for name in ("time.png", "length.png", "success.png"):
        assert (out / name).stat().st_size > 1000
    md = (out / "report.md").read_text()
    assert "| ur5-obstacles | discretized-0.05 | default | 3 | 100 % |" in md
    assert "grasp-ball-factory" in md


def test_report_of_a_file_that_is_no_database_exits_2(tmp_path, capsys):
    f = _write(tmp_path, "not a database", "x.db")
    assert main(["campaign", "report", str(f), "-o", str(tmp_path / "o")]) == 2
    assert "not a campaign database" in capsys.readouterr().err


def test_median_interval_is_the_order_statistics_of_the_binomial():
    med, lo, hi = median_ci(range(1, 21))
    assert (med, lo, hi) == (10.5, 6.0, 15.0)  # x_(6), x_(15) for n = 20
    med, lo, hi = median_ci([3.0, 1.0, 2.0])
    assert (med, lo, hi) == (2.0, 1.0, 3.0)  # too few runs: the range
    rng = np.random.default_rng(0)
    covered = sum(lo <= 0.0 <= hi for _, lo, hi in (median_ci(rng.normal(size=30)) for _ in range(400)))
    assert covered / 400 >= 0.93


def test_progress_bar_counts_runs_and_failures_and_is_quiet_off_a_terminal(monkeypatch):
    import io

    from foliation.campaign.engine import RunEvent
    from foliation.cli import campaign as cli_campaign

    class Tty(io.StringIO):
        def isatty(self):
            return True

    assert cli_campaign._progress_bar(False, 3) is None  # pytest's stderr is no terminal
    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    assert cli_campaign._progress_bar(True, 3) is None  # -q
    bar = cli_campaign._progress_bar(False, 3)
    assert bar is not None
    bar.update(RunEvent(2, 1, 3))  # resumed: one run recorded before
    bar.update(RunEvent(3, 1, 3))
    bar.close()
    out = err.getvalue()
    assert "3/3" in out and "failed=1" in out
