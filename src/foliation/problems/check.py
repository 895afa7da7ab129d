"""Independent re-validation of a path file against its problem.

:func:`check_path` rebuilds the path from the file's waypoints and verifies, in order:

1. the path starts at the problem's initial configuration and ends at one of its goals;
2. segment parameters match the segment lengths;
3. continuity: every sample lies on the path at its parameter, and consecutive samples
   are no further apart than the sample step;
4. bounds and a certified collision check of every segment (whatever validation the
   problem was planned with).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from foliation.errors import PathFileError
from foliation.planners.problem import PlanningProblem
from foliation.problems.pathfile import path_from_document
from foliation.validation.validators import CertifiedValidator

__all__ = ["CheckResult", "check_path"]

_TOL = 1e-6


@dataclass(frozen=True)
class CheckResult:
    """Outcome of :func:`check_path`: ``valid``, and the first failure's description."""

    valid: bool
    message: str
    segments: int
    collision_calls: int = 0


def _fail(msg: str, n: int, calls: int = 0) -> CheckResult:
    return CheckResult(False, msg, n, calls)


def check_path(problem: PlanningProblem, doc: dict[str, Any], source: str = "path file",
               min_clearance: float = 1e-6) -> CheckResult:
    """Check a path file document against a problem (see the module docstring).

    ``min_clearance`` is the distance under which certification gives up; it is smaller
    than the planners' (1e-4 m) because a certified path is only known to keep a positive
    distance between its checked configurations, where re-checking may sample closer.

    Raises:
        PathFileError: the file is malformed or does not match the problem's layout.
    """
    space = problem.space
    if not doc.get("solved"):
        return _fail("the path file holds no solution (solved: false)", 0)
    path = path_from_document(space, doc, source)
    n = len(path)
    if space.distance(path.initial, problem.q_init) > _TOL:
        return _fail("the path does not start at the problem's initial configuration", n)
    if min(space.distance(path.end, g) for g in problem.q_goals) > _TOL:
        return _fail("the path does not end at a goal configuration of the problem", n)
    segs = doc["segments"]
    if len(segs) != n:
        return _fail(f"{len(segs)} segments listed for {n} waypoint intervals", n)
    for i, ((t0, t1), s) in enumerate(zip(path.segment_bounds(), segs)):
        try:
            a, b = float(s["t0"]), float(s["t1"])
        except (KeyError, TypeError, ValueError):
            raise PathFileError(f"{source}: segment {i} needs numbers t0 and t1") from None
        if abs(a - t0) > _TOL * max(1.0, t1) or abs(b - t1) > _TOL * max(1.0, t1):
            return _fail(f"segment {i}: [t0, t1] = [{a:.9g}, {b:.9g}] does not match the "
                         f"waypoints ([{t0:.9g}, {t1:.9g}])", n)
    smp = doc["samples"]
    try:
        step = float(smp["step"])
        ts = np.asarray(smp["t"], dtype=float)
        qs = np.asarray(smp["q"], dtype=float)
    except (KeyError, TypeError, ValueError):
        raise PathFileError(f"{source}: samples need step, t and q") from None
    if ts.size == 0 or qs.shape != (ts.size, space.nq):
        raise PathFileError(f"{source}: samples.q must hold one configuration of {space.nq} "
                            f"numbers per samples.t entry")
    if np.any(np.diff(ts) < 0):
        return _fail("sample parameters are not increasing", n)
    if abs(ts[0]) > _TOL or abs(ts[-1] - path.length) > _TOL * max(1.0, path.length):
        return _fail("samples do not cover the path from start to end", n)
    for i, (t, q) in enumerate(zip(ts, qs)):
        if i > 0 and space.distance(qs[i - 1], q) > step * (1 + 1e-6) + _TOL:
            return _fail(f"discontinuity: samples {i - 1} and {i} (t = {t:.6g}) are "
                         f"{space.distance(qs[i - 1], q):.6g} apart, more than the step {step:g}", n)
        if not space.is_normalized(q):
            return _fail(f"sample {i}: unnormalized quaternion", n)
        d = space.distance(path(t), q)
        if d > 1e-5:
            return _fail(f"discontinuity: sample {i} (t = {t:.6g}) is {d:.6g} away from the "
                         f"path through the waypoints", n)
    validator = CertifiedValidator(problem.robot, space, problem.checker, min_clearance=min_clearance)
    calls = 0
    for i, p in enumerate(path.paths):
        res = validator.validate(p)
        calls += res.collision_calls
        if not res.valid:
            t0 = path.segment_bounds()[i][0]
            return _fail(f"segment {i}: {res.failure.reason.value} at t = {t0 + res.failure.t:.6g}: "
                         f"{res.failure.message}", n, calls)
    return CheckResult(True, f"valid: {n} segments, length {path.length:.6g}, "
                             f"certified collision free", n, calls)
