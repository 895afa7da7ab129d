"""Runs of a campaign: tasks, their isolated execution, the driver that records them.

A :class:`Task` is one run: a problem (and its query, drawn from the seed when the
problem is randomized), a planner setting, a validation setting and a seed. It runs in a
process of its own (:func:`run_isolated`), forked from a ``forkserver`` that has already
imported the library, under ``RLIMIT_CPU`` (its CPU budget plus the grace) and a wall
deadline (its wall budget plus the grace): a run that crashes is recorded as ``crash``, a
run killed past its budget as ``timeout``, and the campaign goes on.

:func:`run_campaign` hands the tasks to an executor (:mod:`foliation.campaign.executors`:
a local pool, or Ray) and records each result in the database as it arrives, committed
before the next is recorded; ``resume`` runs only the tasks the database does not hold.

A task of an external planner (:mod:`foliation.campaign.external`) runs the same way: its
forked process supervises the solver's own process, under the same budgets.

The same seed gives the same run: the planner draws from ``default_rng(seed)`` (as
``foliation solve --seed``), a randomized query from ``default_rng([1, seed])``; with the
CPU clock and a run that finishes within its limit, nothing else decides the result.
"""

from __future__ import annotations

import contextlib
import gzip
import json
import logging
import math
import multiprocessing as mp
import os
import resource
import signal
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from foliation.campaign.memory import PeakMemory
from foliation.campaign.spec import COORDINATES, Campaign, PlannerEntry, Randomize, ValidationEntry
from foliation.errors import CampaignFileError, FoliationError

__all__ = ["STATUSES", "Task", "RunEvent", "tasks_of", "execute", "run_isolated", "run_campaign",
           "allow_runs", "stop_all"]

log = logging.getLogger("foliation")

STATUSES = ("solved", "not_solved", "timeout", "crash", "invalid_query", "error")
"""Outcomes of a run, in the order of the database's ``status`` enum: solved; not solved
within the planner's limit; killed past its budget; died (a signal, an exit); no valid
query drawn; an error raised (the failure reason says which)."""


@dataclass(frozen=True)
class Task:
    """One run of a campaign.

    Attributes:
        key: unique name of the run in its campaign (``problem|planner|validation|seed``).
        problem: problem file path or bundled example name.
        problem_label, planner_label, validation_label: the labels of the database.
        planner: the planner setting, as a dict of :class:`PlannerEntry`, its ``time_limit``
            the run's (the problem's own when it gives one).
        validation: the validation setting, as a dict of :class:`ValidationEntry`.
        seed: the run's seed.
        randomize: the randomized query, as a dict of :class:`Randomize`, or ``None``.
        cpu_budget_s, wall_budget_s: what the run may use (s); ``grace_s`` more before it
            is killed.
        path_file: where to write the solution's path file (gzip JSON), or ``None``.
        check_path: re-check the solution's path file against the problem
            (:func:`foliation.problems.check.check_path`).
    """

    key: str
    problem: str
    problem_label: str
    planner_label: str
    validation_label: str
    planner: dict
    validation: dict
    seed: int
    randomize: dict | None = None
    cpu_budget_s: float = 60.0
    wall_budget_s: float = 60.0
    grace_s: float = 5.0
    path_file: str | None = None
    check_path: bool = False


@dataclass(frozen=True)
class RunEvent:
    """Progress of a campaign, after each recorded run.

    Attributes:
        done: runs recorded so far (this session and, resumed, before).
        failed: of those, runs not solved.
        total: runs of the campaign.
        last: the result just recorded.
    """

    done: int
    failed: int
    total: int
    last: dict = field(default_factory=dict)


def tasks_of(campaign: Campaign, paths_dir: Path | None = None) -> list[Task]:
    """Every run of the campaign, seeds innermost (problem, validation, planner, seed)."""
    f = campaign.file
    out = []
    for p in campaign.problems:
        for v in campaign.validations_of(p):
            for pl in campaign.planners_of(p):
                time_limit = p.time_limit if p.time_limit is not None else pl.time_limit
                cpu = time_limit + f.budget.setup_s
                wall = f.budget.wall_s if f.budget.wall_s is not None else cpu
                planner = {**pl.model_dump(), "time_limit": time_limit}
                for seed in campaign.seeds:
                    key = f"{p.label}|{pl.name}|{v.label}|{seed}"
                    path_file = None
                    if paths_dir is not None and pl.external is None:
                        safe = "".join(c if c.isalnum() or c in "-_." else "_"
                                       for c in key.replace("|", "__"))
                        path_file = str(paths_dir / f"{safe}.path.json.gz")
                    out.append(Task(key, p.problem, p.label, pl.name, v.label, planner,
                                    v.model_dump(), seed,
                                    p.randomize.model_dump() if p.randomize is not None else None,
                                    cpu, wall, f.budget.grace_s, path_file,
                                    f.check_paths and pl.external is None))
    return out


# -- one run, in its own process ------------------------------------------------------------
def execute(task: Task) -> dict:
    """Run ``task`` in this process; return its result (the database's run columns but
    ``memory``, which :func:`run_isolated` measures). An external planner's task runs its
    solver's process (:func:`foliation.campaign.external.run_external`).

    Never raises for a failed run: a library error is a result with status ``error`` and
    its message as the failure reason.
    """
    if task.planner.get("external") is not None:
        from foliation.campaign.external import run_external

        return run_external(task)
    start_wall, start_cpu = time.perf_counter(), time.process_time()
    out: dict[str, Any] = {"key": task.key, "seed": task.seed, "solved": False, "status": "error"}
    try:
        _plan(task, out, start_cpu)
    except FoliationError as exc:
        out.update(status="error", failure_reason=f"{type(exc).__name__}: {exc}")
    except Exception as exc:
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        out.update(status="error", failure_reason=f"{type(exc).__name__}: {exc} ({Path(tb.filename).name}:"
                                                  f"{tb.lineno})")
    out["total_wall_time"] = time.perf_counter() - start_wall
    out["total_cpu_time"] = time.process_time() - start_cpu
    return out


def _plan(task: Task, out: dict, start_cpu: float) -> None:
    from foliation.optimization.solution import solution
    from foliation.planners.problem import QueryError
    from foliation.problems.problem import load_problem, resolve_problem
    from foliation.validation.settings import ValidationSettings

    pl = PlannerEntry(**task.planner)
    v = ValidationEntry(**task.validation)
    spec = load_problem(resolve_problem(task.problem))
    validation = ValidationSettings(method=v.method, step=v.step)
    if task.randomize is not None:
        problem, attempts = _random_query(spec, validation, Randomize(**task.randomize),
                                          np.random.default_rng([1, task.seed]))
        out["query_attempts"] = attempts
        if problem is None:
            out.update(status="invalid_query",
                       failure_reason=f"no valid query in {attempts} draws of the randomized ranges")
            return
    else:
        problem = spec.build(validation)
        try:
            problem.check_queries()
        except QueryError as exc:
            out.update(status="invalid_query", failure_reason=f"{exc.key}: {exc}")
            return
    opts = replace(spec.planner.options, time_limit=pl.time_limit, clock=pl.clock,
                   max_iterations=pl.max_iterations)
    settings = dict(spec.planner.settings)
    settings.update({k: getattr(pl, k) for k in ("leaf_sampling", "local_targets")
                     if getattr(pl, k) is not None})
    out["setup_time"] = time.process_time() - start_cpu
    rng = np.random.default_rng(task.seed)
    planner = problem.make_planner(pl.planner or spec.planner.name, opts, None, **settings)
    try:
        result = planner.solve(rng)
    except QueryError as exc:
        out.update(status="invalid_query", failure_reason=f"{exc.key}: {exc}")
        return
    s = result.stats
    out.update(solved=result.solved, status="solved" if result.solved else "not_solved",
               planner_status=result.status.value, time=s.cpu_time_s if pl.clock == "cpu" else s.wall_time_s,
               cpu_time=s.cpu_time_s, wall_time=s.wall_time_s, iterations=s.iterations, nodes=s.nodes,
               collision_checks=s.collision_checks, components=s.components)
    if not result.solved:
        out["failure_reason"] = f"planner: {result.status.value}"
        return
    sol = solution(problem, result, rng, spec.optimization if pl.optimize else None)
    metrics = sol.metrics(problem.robot, problem.space)
    out.update(solution_length=sol.path.length, length_before_optimization=sol.length_before_optimization,
               optimization_time=sol.optimization_cpu_s, robot_joint_length=metrics.robot_length_total,
               state_changes=metrics.state_changes, segments=len(sol.path.paths),
               transitions=len(sol.labels) if sol.labels is not None else None,
               metrics=metrics.as_dict())
    if task.path_file is not None or task.check_path:
        _path_file(task, spec, problem, result, sol, out)


def _path_file(task: Task, spec, problem, result, sol, out: dict) -> None:
    """Write the solution's path file (``task.path_file``) and check it (``task.check_path``)."""
    from foliation.problems.check import check_path
    from foliation.problems.pathfile import path_document

    doc = path_document(problem.space, spec.name, result, sol.path, problem.q_init, problem.q_goals,
                        0.01, task.seed, str(spec.source) if spec.source else None,
                        {"length": sol.path.length, "metrics": out["metrics"]}, False,
                        sol.labels, sol.segment_paths)
    doc = json.loads(json.dumps(doc))  # as a reader of the file sees it
    if task.check_path:
        res = check_path(problem, doc, task.key)
        out.update(path_valid=res.valid, path_check=res.message)
    if task.path_file is None:
        return
    p = Path(task.path_file)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    with gzip.open(tmp, "wt", encoding="utf-8") as fh:
        json.dump(doc, fh)
    os.replace(tmp, p)
    out["path_file"] = p.name


def _random_query(spec, validation, rz: Randomize, rng: np.random.Generator):
    """``(problem, draws)``: the problem with its initial and goal configurations drawn
    in the ranges of ``rz`` until its queries are valid, or ``(None, rz.attempts)``."""
    from foliation.planners.problem import QueryError
    from foliation.problems.problem import configuration_from
    from foliation.problems.schema import Where

    _, space = spec.build_space()
    where = Where(spec.source)
    q0 = configuration_from(space, spec.initial, where / "initial")
    goals = [(i, configuration_from(space, g, where / "goals" / i)) for i, g in spec.goal_configurations]
    for attempt in range(1, rz.attempts + 1):
        q_init = _drawn(space, q0, rz.initial, rng, "initial")
        new_goals = list(spec.goals)
        for i, g in goals:
            new_goals[i] = _drawn(space, g, rz.goal, rng, "goal").tolist()
        drawn = replace(spec, initial=q_init.tolist(), goals=tuple(new_goals))
        try:
            problem = drawn.build(validation)
            problem.check_queries()
        except (QueryError, FoliationError) as exc:  # in collision, out of bounds, not projected
            log.debug("randomized query %d refused: %s", attempt, exc)
            continue
        return problem, attempt
    return None, rz.attempts


def _drawn(space, q: np.ndarray, ranges: dict, rng: np.random.Generator, key: str) -> np.ndarray:
    """``q`` with the coordinates of ``ranges`` drawn uniformly, joints and coordinates in
    sorted order (so the draws depend on the ranges only)."""
    out = q.copy()
    for joint in sorted(ranges):
        ji = space.joint(joint)
        for c in sorted(ranges[joint]):
            k = COORDINATES[c]
            if (c == "q" and ji.nq != 1) or (c != "q" and ji.nq < 3):
                raise CampaignFileError(f"coordinate {c!r} of joint {joint} ({ji.type}, nq {ji.nq}): "
                                        "x, y, z are for free-flyer and planar joints, q for one-dof joints",
                                        key_path=("randomize", key, joint, c))
            lo, hi = ranges[joint][c]
            out[ji.q_offset + k] = rng.uniform(lo, hi)
    return out


# -- isolation ---------------------------------------------------------------------------
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()
_STOPPING = threading.Event()
_CONTEXT: Any = None


def _context():
    """The forkserver context (created once per process), the library preloaded."""
    global _CONTEXT
    if _CONTEXT is None:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["foliation.campaign.engine", "foliation.campaign.external",
                                    "foliation.problems.problem",
                                    "foliation.manipulation.planner", "foliation.optimization.solution"])
        _CONTEXT = ctx
    return _CONTEXT


def _die_with_parent() -> None:
    """Linux: this process gets SIGKILL when its parent (the forkserver, which exits with
    its supervisor) dies, so that no run outlives a killed campaign."""
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _child(task: Task, conn, work: Callable[[Task], dict]) -> None:
    meter = PeakMemory()  # first: the run's memory is what it adds to the forked process
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver decides when a run stops
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    soft = math.ceil(task.cpu_budget_s + task.grace_s)
    with contextlib.suppress(ValueError, OSError):
        resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 5))
    result = work(task)
    if "memory" not in result:  # an external solver's result holds its own process's
        result.update(memory=meter.own_peak_mib(), memory_start=meter.start_mib)
    conn.send(result)
    conn.close()


def run_isolated(task: Task, work: Callable[[Task], dict] = execute) -> dict:
    """Run ``task`` in a child process; its result, or a ``timeout`` or ``crash`` result.

    The child is killed past ``wall_budget_s + grace_s`` of wall time (an external
    planner's supervisor :data:`~foliation.campaign.external.MEASURE_S` later), and by the
    kernel (``RLIMIT_CPU``) past ``cpu_budget_s + grace_s`` of CPU. Its ``memory`` is the
    run's own peak resident memory (MiB), above the forked process's at its start
    (``memory_start``; :mod:`foliation.campaign.memory`).

    Args:
        task: the run.
        work: what the child runs (default :func:`execute`): a function of the task,
            importable by name in the child, returning the run's result.
    """
    ctx = _context()
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(task, send, work), daemon=True)
    margin = 0.0
    if task.planner.get("external") is not None:
        from foliation.campaign.external import MEASURE_S

        margin = MEASURE_S
    start = time.perf_counter()
    with _LIVE_LOCK:
        if _STOPPING.is_set():
            return {"key": task.key, "status": "cancelled"}
        proc.start()
        _LIVE.add(proc)
    send.close()
    result = None
    try:
        if recv.poll(task.wall_budget_s + task.grace_s + margin):
            with contextlib.suppress(EOFError, OSError):
                result = recv.recv()
        elapsed = time.perf_counter() - start
        proc.join(2.0)
    finally:
        if proc.is_alive():
            proc.kill()
            proc.join()
        with _LIVE_LOCK:
            _LIVE.discard(proc)
        recv.close()
    if result is not None:
        return result
    code = proc.exitcode
    base = {"key": task.key, "seed": task.seed, "solved": False, "total_wall_time": elapsed}
    if code == -signal.SIGXCPU:
        return {**base, "status": "timeout", "failure_reason": f"killed past its CPU budget "
                f"({task.cpu_budget_s:g} s + {task.grace_s:g} s grace)"}
    if elapsed >= task.wall_budget_s + task.grace_s + margin:
        return {**base, "status": "timeout", "failure_reason": f"killed past its wall budget "
                f"({task.wall_budget_s:g} s + {task.grace_s:g} s grace)"}
    why = f"signal {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit code {code}"
    return {**base, "status": "crash", "failure_reason": f"the run's process died ({why})"}


def allow_runs() -> None:
    """Let :func:`run_isolated` start runs again (after :func:`stop_all`)."""
    _STOPPING.clear()


def stop_all() -> None:
    """Kill every live run of this process and start no other (on an interrupt)."""
    with _LIVE_LOCK:
        _STOPPING.set()
        for proc in list(_LIVE):
            with contextlib.suppress(Exception):
                proc.kill()


# -- the driver ----------------------------------------------------------------------------
def run_campaign(campaign: Campaign, db_path: str | Path, executor, *, resume: bool = False,
                 force: bool = False, store_paths: bool | None = None,
                 progress: Callable[[RunEvent], None] | None = None, checked: bool = False) -> dict:
    """Run every task of ``campaign`` not yet in the database ``db_path``; return counts.

    Args:
        executor: :class:`~foliation.campaign.executors.LocalExecutor` or
            :class:`~foliation.campaign.executors.RayExecutor`.
        resume: continue the database of an interrupted run of the same campaign.
        force: replace an existing database.
        store_paths: write path files beside the database (default: the campaign's
            ``store_paths``).
        progress: called after each recorded run.
        checked: the caller has already run :func:`~foliation.campaign.checks.check_runs`.

    Returns:
        ``{"total", "done_before", "recorded", "solved", "failed"}``.

    Raises:
        CampaignFileError: a planner setting does not fit a problem, an external solver's
            interpreter is missing (:func:`~foliation.campaign.checks.check_runs`: nothing
            is written then); the database exists (and neither ``resume`` nor ``force``),
            or belongs to another campaign.
    """
    from foliation.campaign.checks import check_runs
    from foliation.campaign.database import CampaignDatabase

    if not checked:
        check_runs(campaign)  # every problem x planner setting, before the database or a run
    db = CampaignDatabase.open(db_path, campaign, resume=resume, force=force)
    store = campaign.file.store_paths if store_paths is None else store_paths
    paths_dir = Path(str(db_path) + ".paths") if store else None
    try:
        tasks = tasks_of(campaign, paths_dir)
        done = db.done_keys()
        todo = [t for t in tasks if t.key not in done]
        by_key = {t.key: t for t in todo}
        failed = db.failed_count()
        counts = {"total": len(tasks), "done_before": len(tasks) - len(todo), "recorded": 0,
                  "solved": 0, "failed": 0}
        n_done = counts["done_before"]
        t0 = time.perf_counter()
        for result in executor.map_unordered(run_isolated, todo):
            if result.get("status") == "cancelled":
                continue
            task = by_key[result["key"]]
            db.record(task, result)  # committed before the next result is looked at
            n_done += 1
            counts["recorded"] += 1
            if result.get("solved"):
                counts["solved"] += 1
            else:
                counts["failed"] += 1
                failed += 1
            if progress is not None:
                progress(RunEvent(n_done, failed, len(tasks), result))
        db.finish(time.perf_counter() - t0)
    finally:
        db.close()
    return counts

