"""External solvers: a planner of a campaign that is not foliation's (HPP, through
``benchmarks/hpp/hpp_solve.py``), run in its own Python environment.

A planner setting with an ``external`` section (:class:`~foliation.campaign.spec.
ExternalSolver`) runs each of its runs as a fresh process of its own interpreter::

    PYTHON SCRIPT --problem NAME --seed SEED --validation V [--step STEP]
                  --cpu-budget TIME_LIMIT [--planner P] [--no-optimize]
                  ARGS... PROBLEM_ARGS... --samples-out FILE.npz

``NAME`` is the problem's bundled example name (or its file's name without suffix), ``V``
the solver's name of the run's validation (``validations``), ``P`` the setting's
``planner`` (default: none given, the solver's own default). The process prints one JSON
line on stdout (its last line that starts with ``{``), with the keys of ``hpp_solve.py``:
``solved``, ``cpu_time_s`` (planning, CPU), ``wall_time_s``, ``cpu_time_used_s``,
``setup_cpu_s``, ``nodes``, ``steps``, ``connected_components``, ``path_length``,
``path_length_optimized``, ``optimization_cpu_s``, ``path_subpaths[_optimized]``,
``path_check[_optimized]`` (its own re-check: ``invalid`` samples of ``samples``) and
``error``; it may write its final path's dense samples into ``FILE.npz`` (arrays ``q``,
``(n, nq)``, and ``names``: ``joint`` or ``joint[i]`` per coordinate).

The run's process has the budget of a foliation run: ``RLIMIT_CPU`` at its CPU budget
plus the grace, killed past its wall budget plus the grace (``timeout``); it dies with its
supervisor. It is supervised from a process forked from the campaign's forkserver, which
then measures the samples with foliation's common metric
(:func:`foliation.paths.metrics.path_metrics` on the problem as foliation builds it, each
sample's state by :meth:`ConstraintGraph.state_of`): the ``robot_joint_length``,
``state_changes`` and ``metrics`` columns of both sides come from one function, as in
``benchmarks/compare.py``. ``memory`` is the peak resident memory of the solver's whole
process (its interpreter and libraries included: it starts from nothing; it is forked
from a bare interpreter, whose few MB are a floor), ``total_cpu_time`` its whole CPU
(user + system, start to exit), both from ``wait4``.

Path files (``store_paths``) and their re-check (``check_paths``) are foliation's runs'
only: an external solver's samples are measured, not stored; its own re-check, when its
line has one, goes to ``path_valid`` and ``path_check``. On a Ray cluster, the script and
the interpreter must exist at the same paths on every node.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from foliation.campaign.spec import DEFAULT_HPP_VENV, HPP_VENV_VARIABLE, ExternalSolver, ValidationEntry

__all__ = ["interpreter", "problem_name", "command", "run_external", "MEASURE_S"]

MEASURE_S = 30.0
"""Wall seconds the supervisor of an external run may take beyond the run's budget and
grace (reading its line, measuring its samples) before it is killed itself."""


def interpreter(ext: ExternalSolver) -> tuple[Path, str]:
    """``(python, where)``: the interpreter of ``ext`` and what named it (the campaign
    key, the environment variable, or the default), for messages."""
    if ext.python is not None:
        p = Path(ext.python).expanduser()
        return (p / "bin" / "python" if p.is_dir() else p), "external.python"
    if os.environ.get(HPP_VENV_VARIABLE):
        venv, where = Path(os.environ[HPP_VENV_VARIABLE]).expanduser(), f"${HPP_VENV_VARIABLE}"
    else:
        venv, where = Path(DEFAULT_HPP_VENV).expanduser(), f"the default (${HPP_VENV_VARIABLE} is unset)"
    return venv / "bin" / "python", where


def problem_name(problem: str) -> str:
    """The name an external solver knows a problem by: a bundled example's name, a
    problem file's name without its suffixes."""
    p = Path(problem)
    if not p.is_absolute():
        return problem
    return p.name.split(".")[0]


def command(task, samples: str | None) -> list[str]:
    """The command line of ``task``'s process (module docstring)."""
    ext = ExternalSolver(**task.planner["external"])
    v = ValidationEntry(**task.validation)
    name = problem_name(task.problem)
    python, _ = interpreter(ext)
    cmd = [str(python), ext.script, "--problem", name, "--seed", str(task.seed),
           "--validation", ext.validations[v.method], "--cpu-budget", f"{task.planner['time_limit']:g}"]
    if v.method == "discretized":
        cmd += ["--step", f"{v.step:g}"]
    if task.planner.get("planner"):
        cmd += ["--planner", task.planner["planner"]]
    if not task.planner.get("optimize", True):
        cmd += ["--no-optimize"]
    cmd += list(ext.args) + list(ext.problem_args.get(name, []))
    if samples is not None:
        cmd += ["--samples-out", samples]
    return cmd


# The solver's process is started by a bare interpreter (``python -I -S``, a few MB) that
# forks and execs it and reports its rusage: a process forked from the run's supervisor
# (which holds the library, ~150 MB) would count the supervisor's resident memory in its
# peak (``ru_maxrss`` keeps the largest resident set of the process, its forked image
# before ``exec`` included). The solver gets its CPU limit and dies with the launcher,
# which dies with the supervisor.
_LAUNCHER = """
import ctypes, json, os, resource, sys
def die_with_parent():
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
    except Exception:
        pass
die_with_parent()
info, cpu, cmd = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
pid = os.fork()
if pid == 0:
    die_with_parent()
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 5))
    try:
        os.execv(cmd[0], cmd)
    except OSError as exc:
        sys.stderr.write(f"cannot start {cmd[0]}: {exc}\\n")
        os._exit(127)
_, status, ru = os.wait4(pid, 0)
code = -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)
with open(info, "w") as fh:
    json.dump({"returncode": code, "maxrss_kib": ru.ru_maxrss, "cpu_s": ru.ru_utime + ru.ru_stime}, fh)
"""


def _launch(cmd: list[str], info: str, cpu_s: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-I", "-S", "-c", _LAUNCHER, info, str(cpu_s), *cmd],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=_die_with_parent)


def _die_with_parent() -> None:  # in the launcher's process, before it starts
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def run_external(task) -> dict:
    """Run ``task`` (an external planner's) in a process of its own; its result (the
    database's run columns). Never raises for a failed run."""
    base: dict[str, Any] = {"key": task.key, "seed": task.seed, "solved": False, "status": "error"}
    with tempfile.TemporaryDirectory(prefix="foliation-external-") as tmp:
        samples, info = str(Path(tmp) / "samples.npz"), Path(tmp) / "process.json"
        cmd = command(task, samples)
        deadline = task.wall_budget_s + task.grace_s
        start = time.perf_counter()
        timed_out = False
        proc = _launch(cmd, str(info), math.ceil(task.cpu_budget_s + task.grace_s))
        try:
            out, err = proc.communicate(timeout=deadline)
        except subprocess.TimeoutExpired:
            timed_out = True
            with contextlib.suppress(OSError):
                os.killpg(proc.pid, signal.SIGKILL)  # the launcher and the solver
            out, err = proc.communicate()
        wall = time.perf_counter() - start
        base["total_wall_time"] = wall
        if timed_out:
            return {**base, "status": "timeout", "failure_reason": f"killed past its wall budget "
                    f"({task.wall_budget_s:g} s + {task.grace_s:g} s grace)"}
        try:
            pinfo = json.loads(info.read_text())
        except (OSError, ValueError):
            return {**base, "status": "crash", "failure_reason": f"the solver's launcher died "
                    f"(exit code {proc.returncode}): {err.strip()[-300:]}"}
        base.update(total_cpu_time=pinfo["cpu_s"], memory=pinfo["maxrss_kib"] / 1024.0, memory_start=None)
        code = pinfo["returncode"]
        if code == -signal.SIGXCPU:
            return {**base, "status": "timeout", "failure_reason": f"killed past its CPU budget "
                    f"({task.cpu_budget_s:g} s + {task.grace_s:g} s grace)"}
        lines = [ln for ln in out.splitlines() if ln.startswith("{")]
        record = None
        if lines:
            with contextlib.suppress(ValueError):
                record = json.loads(lines[-1])
        if not isinstance(record, dict):
            why = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
            tail = " | ".join(err.strip().splitlines()[-3:])[-400:]
            return {**base, "status": "crash" if code != 0 else "error",
                    "failure_reason": f"the solver printed no JSON line ({why}){': ' + tail if tail else ''}"}
        result = {**base, **_columns(record, task)}
        if result["solved"] and Path(samples).is_file():
            _measure(task, samples, result)
        return result


def _number(record: dict, *keys: str) -> float | None:
    for k in keys:
        v = record.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return v
    return None


def _columns(record: dict, task) -> dict:
    """The database's run columns from the solver's JSON line."""
    solved = bool(record.get("solved"))
    limit = float(task.planner["time_limit"])
    cpu = _number(record, "cpu_time_s")
    error = record.get("error")
    out: dict[str, Any] = {
        "solved": solved, "time": cpu if cpu is not None else limit,
        "cpu_time": _number(record, "cpu_time_used_s", "cpu_time_s"),
        "wall_time": _number(record, "wall_time_s"),
        "setup_time": _number(record, "setup_cpu_s"), "nodes": _number(record, "nodes"),
        "iterations": _number(record, "steps"), "components": _number(record, "connected_components"),
        "optimization_time": _number(record, "optimization_cpu_s"),
        "length_before_optimization": _number(record, "path_length"),
        "solution_length": _number(record, "path_length_optimized", "path_length") if solved else None,
        "segments": _number(record, "path_subpaths_optimized", "path_subpaths") if solved else None,
        "solver_record": json.dumps(record, sort_keys=True),
    }
    if solved:
        out["status"] = "solved"
        check = record.get("path_check_optimized") or record.get("path_check")
        if isinstance(check, dict) and isinstance(check.get("invalid"), int):
            out["path_valid"] = check["invalid"] == 0
            out["path_check"] = (f"the solver's own re-check: {check['invalid']} of {check.get('samples')} "
                                 f"samples invalid")
    elif isinstance(error, str) and error.startswith("CPU budget"):
        out.update(status="not_solved", planner_status="time_limit", failure_reason=f"planner: {error}")
    elif error:
        out.update(status="error", failure_reason=f"solver: {str(error)[:400]}")
    else:
        out.update(status="not_solved", failure_reason="planner: not solved")
    return out


def _measure(task, samples: str, out: dict) -> None:
    """Add foliation's common metric of the solver's samples to ``out``."""
    from foliation.errors import FoliationError
    from foliation.paths.metrics import coordinate_order, path_metrics, sample_states
    from foliation.problems.problem import load_problem, resolve_problem

    try:
        data = np.load(samples)
        problem = load_problem(resolve_problem(task.problem)).build()
        order = coordinate_order(problem.space, [str(x) for x in data["names"]])
        qs = np.asarray(data["q"], dtype=float)[:, order]
        graph = getattr(problem, "graph", None)
        states = sample_states(graph, qs) if graph is not None else None
        m = path_metrics(problem.robot, problem.space, qs, states)
    except (OSError, KeyError, ValueError, FoliationError) as exc:
        out["path_check"] = f"{out.get('path_check') or ''}; common metric not measured: " \
                            f"{type(exc).__name__}: {exc}".lstrip("; ")
        return
    out.update(metrics=m.as_dict(), robot_joint_length=m.robot_length_total, state_changes=m.state_changes)

