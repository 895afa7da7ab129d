"""The memory of a run is its own peak, not the forkserver's preloaded library."""

from __future__ import annotations

from foliation.campaign.engine import Task, run_isolated

MIB = 1024 * 1024


def _idle(task: Task) -> dict:
    """A run that allocates nothing (run in the child: importable by name)."""
    return {"key": task.key, "seed": task.seed, "solved": True, "status": "solved"}


def _allocate_200mb(task: Task) -> dict:
    """A run that touches 200 MiB more, then frees them: its peak counts them."""
    block = bytearray(200 * MIB)
    block[::4096] = b"x" * len(range(0, len(block), 4096))
    del block
    return _idle(task)


def _task() -> Task:
    return Task("p|a|v|0", "ur5-obstacles", "p", "a", "v", {"time_limit": 1.0}, {}, 0,
                cpu_budget_s=30.0, wall_budget_s=30.0)


def test_memory_is_the_runs_own_peak_above_its_forked_start():
    idle = run_isolated(_task(), _idle)
    big = run_isolated(_task(), _allocate_200mb)
    # the forked process starts with the library resident (counted by ru_maxrss, not here)
    assert idle["memory_start"] > 30 and big["memory_start"] > 30
    assert idle["memory"] < 20
    assert 195 <= big["memory"] - idle["memory"] <= 230


def test_a_real_run_records_its_own_peak_and_its_start():
    from foliation.campaign.engine import tasks_of
    from foliation.campaign.spec import parse_campaign

    c = parse_campaign({"schema": 1, "name": "m", "problems": ["ur5-obstacles"],
                        "planners": [{"name": "a", "time_limit": 5, "optimize": False}],
                        "validations": [{"method": "discretized", "step": 0.05}], "seeds": [0]})
    r = run_isolated(tasks_of(c)[0])
    assert r["solved"] and 0 < r["memory"] < 400 and r["memory_start"] > 30


def test_a_database_without_the_new_columns_is_resumed_with_them(tmp_path):
    import sqlite3

    from foliation.campaign.database import CampaignDatabase, read_runs
    from foliation.campaign.engine import tasks_of
    from foliation.campaign.spec import parse_campaign

    c = parse_campaign({"schema": 1, "name": "m", "problems": ["ur5-obstacles"],
                        "planners": [{"name": "a"}], "seeds": [0, 1]})
    db = tmp_path / "r.db"
    CampaignDatabase.open(db, c).close()
    conn = sqlite3.connect(db)  # as an earlier version wrote it
    conn.execute("ALTER TABLE runs DROP COLUMN memory_start")
    conn.execute("ALTER TABLE runs DROP COLUMN solver_record")
    conn.commit()
    conn.close()
    d = CampaignDatabase.open(db, c, resume=True)
    t = tasks_of(c)[0]
    d.record(t, {"key": t.key, "seed": 0, "solved": True, "status": "solved", "memory": 1.5,
                 "memory_start": 70.0})
    d.close()
    (run,) = read_runs(db)
    assert run["memory"] == 1.5 and run["memory_start"] == 70.0
