"""The results of a campaign: one SQLite database in the schema of OMPL's benchmarks.

The tables and columns of OMPL's ``ompl_benchmark_statistics.py`` (which Planner Arena
loads): ``experiments`` (one per problem x validation setting), ``plannerConfigs`` (one
per planner setting), ``enums`` (the ``status`` values), ``runs`` with OMPL's run
properties (``time``: planning time in seconds on the planner's clock, ``memory``: the
run's own peak resident memory in MiB, ``solved``, ``status``, ``graph_states``,
``solution_length``, ...) and ``progress`` (empty). Our own columns follow in ``runs``:
CPU and wall times, collision checks, transitions, changes of state, the robots'
joint-space length, the failure reason, the run's key and seed.

``memory`` of a foliation run is the peak resident memory of its process above what the
process held when it was forked from the campaign's forkserver (``memory_start``, MiB:
the preloaded library, shared by every run; :mod:`foliation.campaign.memory`); of an
external solver's run, the peak resident memory of the solver's whole process (started
afresh: its interpreter and libraries included), ``memory_start`` empty and the
solver's JSON line in ``solver_record``. A table ``campaign``
holds the campaign's name and digest, so that ``--resume`` refuses another campaign's
database.

Each run is committed as it is recorded (:meth:`CampaignDatabase.record`): an interrupted
campaign loses only the runs in progress.
"""

from __future__ import annotations

import json
import platform
import socket
import sqlite3
import time
from pathlib import Path
from typing import Any

from foliation.campaign.spec import Campaign
from foliation.errors import CampaignFileError

__all__ = ["RUN_COLUMNS", "CampaignDatabase", "read_runs"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS experiments
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
    totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER,
    version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
    date DATETIME, seed VARCHAR(24), setup TEXT, problem TEXT, validation TEXT);
CREATE TABLE IF NOT EXISTS plannerConfigs
    (id INTEGER PRIMARY KEY AUTOINCREMENT,
    name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE IF NOT EXISTS enums
    (name VARCHAR(512), value INTEGER, description TEXT,
    PRIMARY KEY (name, value));
CREATE TABLE IF NOT EXISTS runs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    {columns},
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS progress
    (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS campaign (key TEXT PRIMARY KEY, value TEXT);
"""

RUN_COLUMNS = {
    # OMPL's run properties (names as ompl_benchmark_statistics.py writes them)
    "time": ("REAL", "time"), "memory": ("REAL", "memory"), "solved": ("BOOLEAN", "solved"),
    "status": ("ENUM", None), "graph_states": ("INTEGER", "nodes"),
    "graph_motions": ("INTEGER", None), "solution_length": ("REAL", "solution_length"),
    "solution_clearance": ("REAL", None), "solution_segments": ("INTEGER", "segments"),
    "approximate_solution": ("BOOLEAN", None), "iterations": ("INTEGER", "iterations"),
    # ours
    "run_key": ("TEXT UNIQUE", "key"), "seed": ("INTEGER", "seed"),
    "cpu_time": ("REAL", "cpu_time"), "wall_time": ("REAL", "wall_time"),
    "setup_time": ("REAL", "setup_time"), "total_cpu_time": ("REAL", "total_cpu_time"),
    "total_wall_time": ("REAL", "total_wall_time"), "collision_checks": ("INTEGER", "collision_checks"),
    "components": ("INTEGER", "components"), "transitions": ("INTEGER", "transitions"),
    "state_changes": ("INTEGER", "state_changes"), "robot_joint_length": ("REAL", "robot_joint_length"),
    "length_before_optimization": ("REAL", "length_before_optimization"),
    "optimization_time": ("REAL", "optimization_time"), "query_attempts": ("INTEGER", "query_attempts"),
    "planner_status": ("TEXT", "planner_status"), "failure_reason": ("TEXT", "failure_reason"),
    "path_file": ("TEXT", "path_file"), "path_valid": ("BOOLEAN", "path_valid"),
    "path_check": ("TEXT", "path_check"), "metrics": ("TEXT", None),
    "memory_start": ("REAL", "memory_start"), "solver_record": ("TEXT", "solver_record"),
}
"""Column -> (SQL type, key of the run's result it is read from)."""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"foliation {version('foliation')}"
    except PackageNotFoundError:
        return "foliation 0.0.0"


class CampaignDatabase:
    """The database of one campaign (module docstring). Not thread-safe: the driver alone
    writes it."""

    def __init__(self, conn: sqlite3.Connection, campaign: Campaign):
        self.conn = conn
        self.campaign = campaign
        self._experiments: dict[tuple[str, str], int] = {}
        self._planners: dict[str, int] = {}

    @classmethod
    def open(cls, path: str | Path, campaign: Campaign, *, resume: bool = False,
             force: bool = False) -> CampaignDatabase:
        """Create the database (``force``: replacing one), or reopen it (``resume``).

        Raises:
            CampaignFileError: it exists and neither flag is given, or it holds another
                campaign.
        """
        p = Path(path)
        exists = p.exists() and p.stat().st_size > 0
        if exists and not resume and not force:
            raise CampaignFileError(f"results database {str(p)!r} exists; --resume continues it, "
                                    f"--force replaces it")
        if exists and force and not resume:
            p.unlink()
            exists = False
        conn = sqlite3.connect(p)
        conn.execute("PRAGMA foreign_keys = ON")
        db = cls(conn, campaign)
        if exists:
            db._check_same_campaign(p)
            db._add_missing_columns()
        else:
            db._create()
        db._load_ids()
        return db

    def _create(self) -> None:
        c = self.conn
        cols = ",\n    ".join(f"{name} {sql}" for name, (sql, _) in RUN_COLUMNS.items())
        c.executescript(_SCHEMA.format(columns=cols))
        from foliation.campaign.engine import STATUSES

        c.executemany("INSERT INTO enums VALUES (?, ?, ?)",
                      [("status", i, s) for i, s in enumerate(STATUSES)])
        camp, f = self.campaign, self.campaign.file
        c.executemany("INSERT INTO campaign VALUES (?, ?)",
                      [("name", camp.name), ("digest", camp.digest()),
                       ("file", str(camp.source) if camp.source else ""),
                       ("definition", json.dumps(f.model_dump(mode="json", by_alias=True,
                                                              warnings=False)))])
        date = time.strftime("%Y-%m-%d %H:%M:%S")
        for p in camp.problems:
            planners = camp.planners_of(p)
            limit = p.time_limit if p.time_limit is not None else max(pl.time_limit for pl in planners)
            for v in camp.validations_of(p):
                setup = json.dumps({"problem": p.problem, "randomize": p.randomize.model_dump()
                                    if p.randomize else None, "validation": v.model_dump(),
                                    "planners": [pl.name for pl in planners]})
                c.execute("INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, "
                          "version, hostname, cpuinfo, date, seed, setup, problem, validation) "
                          "VALUES (?, 0, ?, 0, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                          (f"{camp.name}/{p.label}/{v.label}", limit,
                           len(camp.seeds), _version(), socket.gethostname(), _cpuinfo(), date,
                           str(camp.seeds[0]), setup, p.label, v.label))
        for pl in f.planners:
            c.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)",
                      (pl.name, json.dumps(pl.model_dump(mode="json"), sort_keys=True)))
        c.commit()

    def _check_same_campaign(self, p: Path) -> None:
        try:
            row = self.conn.execute("SELECT value FROM campaign WHERE key = 'digest'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise CampaignFileError(f"{str(p)!r} is not a campaign database: {exc}") from None
        if row is None or row[0] != self.campaign.digest():
            raise CampaignFileError(f"results database {str(p)!r} holds another campaign (or this "
                                    f"campaign's file changed); --force replaces it")

    def _add_missing_columns(self) -> None:
        """Add the run columns a database written by an earlier version lacks."""
        have = {row[1] for row in self.conn.execute("PRAGMA table_info(runs)")}
        for name, (sql, _) in RUN_COLUMNS.items():
            if name not in have:
                self.conn.execute(f"ALTER TABLE runs ADD COLUMN {name} {sql.replace(' UNIQUE', '')}")
        self.conn.commit()

    def _load_ids(self) -> None:
        for eid, prob, val in self.conn.execute("SELECT id, problem, validation FROM experiments"):
            self._experiments[(prob, val)] = eid
        for pid, name in self.conn.execute("SELECT id, name FROM plannerConfigs"):
            self._planners[name] = pid

    def done_keys(self) -> set[str]:
        """The keys of the runs recorded."""
        return {k for (k,) in self.conn.execute("SELECT run_key FROM runs")}

    def failed_count(self) -> int:
        return int(self.conn.execute("SELECT count(*) FROM runs WHERE NOT solved").fetchone()[0])

    def record(self, task, result: dict[str, Any]) -> None:
        """Insert one run and commit it."""
        from foliation.campaign.engine import STATUSES

        experiment = self._experiments[(task.problem_label, task.validation_label)]
        values: dict[str, Any] = {"experimentid": experiment,
                                  "plannerid": self._planners[task.planner_label]}
        for name, (_, key) in RUN_COLUMNS.items():
            if key is not None:
                values[name] = result.get(key)
        values["status"] = STATUSES.index(result.get("status", "error"))
        values["solved"] = bool(result.get("solved"))
        values["approximate_solution"] = False
        if result.get("metrics") is not None:
            values["metrics"] = json.dumps(result["metrics"])
        if values["time"] is None:  # failed before or outside planning: OMPL counts the limit
            values["time"] = float(task.planner["time_limit"])
        names = ", ".join(values)
        self.conn.execute(f"INSERT INTO runs ({names}) VALUES ({', '.join('?' * len(values))})",
                          tuple(values.values()))
        self.conn.commit()

    def finish(self, wall_s: float) -> None:
        """Add this session's wall time to every experiment's ``totaltime``."""
        self.conn.execute("UPDATE experiments SET totaltime = totaltime + ?", (wall_s,))
        self.conn.commit()

    def close(self) -> None:
        self.conn.close()


def _cpuinfo() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "")
    except OSError:
        model = ""
    return f"{model or platform.processor()} ({platform.machine()})"


def read_runs(path: str | Path) -> list[dict[str, Any]]:
    """Every run of a campaign database, with its experiment's problem and validation
    and its planner's name.

    Raises:
        CampaignFileError: not a campaign database.
    """
    p = Path(path)
    if not p.is_file():
        raise CampaignFileError(f"results database {str(p)!r}: no such file")
    conn = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
    conn.row_factory = sqlite3.Row
    try:
        rows = conn.execute(
            "SELECT runs.*, experiments.problem AS problem, experiments.validation AS validation, "
            "plannerConfigs.name AS planner, enums.description AS status_name FROM runs "
            "JOIN experiments ON runs.experimentid = experiments.id "
            "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id "
            "LEFT JOIN enums ON enums.name = 'status' AND enums.value = runs.status "
            "ORDER BY runs.id").fetchall()
    except sqlite3.DatabaseError as exc:
        raise CampaignFileError(f"{str(p)!r} is not a campaign database: {exc}") from None
    finally:
        conn.close()
    return [dict(r) for r in rows]
