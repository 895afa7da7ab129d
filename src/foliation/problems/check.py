"""Independent re-validation of a path file against its problem.

:func:`check_path` rebuilds the path from the file's waypoints and verifies, in order:

1. the path starts at the problem's initial configuration and ends at one of its goals;
2. segment parameters match the segment lengths;
3. continuity: every sample lies on the path at its parameter, and consecutive samples
   are no further apart than the sample step;
4. constraints: for a constrained problem, every sample satisfies them; for a
   manipulation problem, the samples of each segment satisfy the path constraints of its
   transition with the leaf's right-hand side taken at the segment start (the ball at rest
   outside grasps, rigidly held inside them), within ``constraint_tolerance``;
5. bounds and a certified collision check of every straight piece (whatever validation
   the problem was planned with), with the transition's collision semantics for
   manipulation problems.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from foliation.errors import PathFileError
from foliation.problems.pathfile import path_from_document, segment_pieces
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


def check_path(problem, doc: dict[str, Any], source: str = "path file",
               min_clearance: float = 1e-6, constraint_tolerance: float = 1e-3) -> CheckResult:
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
    groups = segment_pieces(doc, path, source)
    t_start = 0.0
    seg_bounds = []
    for i, (s, pieces) in enumerate(groups):
        t0, t1 = t_start, t_start + sum(p.length for p in pieces)
        try:
            a, b = float(s["t0"]), float(s["t1"])
        except (KeyError, TypeError, ValueError):
            raise PathFileError(f"{source}: segment {i} needs numbers t0 and t1") from None
        if abs(a - t0) > _TOL * max(1.0, t1) or abs(b - t1) > _TOL * max(1.0, t1):
            return _fail(f"segment {i}: [t0, t1] = [{a:.9g}, {b:.9g}] does not match the "
                         f"waypoints ([{t0:.9g}, {t1:.9g}])", n)
        seg_bounds.append((t0, t1))
        t_start = t1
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
    graph = getattr(problem, "graph", None)
    solver = getattr(problem, "solver", None)
    # constraints along the path
    for k, (s, pieces) in enumerate(groups):
        if graph is None and solver is None:
            break
        t0, t1 = seg_bounds[k]
        sel = np.nonzero((ts >= t0 - _TOL) & (ts <= t1 + _TOL))[0]
        if graph is not None:
            name = s.get("transition")
            if name is None:
                return _fail(f"segment {k}: no transition named in a manipulation path", n)
            try:
                sol = graph.path_solver(name)
            except Exception as exc:  # noqa: BLE001 - unknown transition name
                raise PathFileError(f"{source}: segment {k}: {exc}") from None
            rhs = sol.rhs_from_configuration(pieces[0].initial)
        else:
            sol, rhs = solver, None
        for i in sel:
            e = sol.error(qs[i], rhs) if rhs is not None else sol.error(qs[i])
            if e > constraint_tolerance:
                names = [] if graph is not None else [
                    repr(c.name) for c in sol.constraints if c.error(qs[i]) > constraint_tolerance]
                what = (f"transition {s.get('transition')!r}" if graph is not None else
                        f"constraint {', '.join(names)}" if names else "the constraints")
                return _fail(f"segment {k}: sample {i} (t = {ts[i]:.6g}) violates {what} "
                             f"(residual {e:.3g} > {constraint_tolerance:g})", n)
    calls = 0
    for k, (s, pieces) in enumerate(groups):
        if graph is not None:
            checker = graph.collision_checker(s["transition"])
        else:
            checker = problem.checker
        validator = CertifiedValidator(problem.robot, space, checker, min_clearance=min_clearance)
        t = seg_bounds[k][0]
        for p in pieces:
            res = validator.validate(p)
            calls += res.collision_calls
            if not res.valid:
                return _fail(f"segment {k}: {res.failure.reason.value} at t = {t + res.failure.t:.6g}: "
                             f"{res.failure.message}", n, calls)
            t += p.length
    return CheckResult(True, f"valid: {len(groups)} segments, length {path.length:.6g}, "
                             f"certified collision free" + (", constraints satisfied"
                                                            if graph is not None or solver is not None else ""),
                       len(groups), calls)
