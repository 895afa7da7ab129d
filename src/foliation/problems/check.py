"""Independent re-validation of a path file against its problem.

The path is the straight pieces between the file's waypoints; :func:`check_path` certifies
that path, never the file's claims about it:

1. it starts at the problem's initial configuration and ends at one of its goals (a goal
   configuration, or a configuration satisfying the constraints of a goal set, in its
   states: :meth:`Problem.is_goal <foliation.planners.problem.Problem.is_goal>`);
2. segment parameters match the segment lengths;
3. the file's ``samples`` are claims, verified as such: each lies on the path at its
   parameter, and consecutive ones are no further apart than the file's ``step``. They are
   never used as the path;
4. constraints, at samples that :func:`check_path` builds itself: every waypoint, and points
   at most :data:`~foliation.paths.sampling.SAMPLE_SPACING` apart in path parameter and in
   every tangent coordinate (:func:`~foliation.paths.sampling.straight_fractions`). For a
   constrained problem, its path constraints with the leaf through the initial
   configuration; for a manipulation problem, the path constraints of each segment's
   transition with the leaf taken at the segment's start, except that a parameterizable
   constraint the previous segment also has keeps the previous segment's right-hand side
   (an object at rest stays exactly where it was put down: the leaf cannot drift by a
   tolerance per segment). Tolerance ``constraint_tolerance``;
5. bounds along every piece and a certified collision check of every piece (whatever
   validation the problem was planned with), with the transition's collision semantics
   for manipulation problems. A transition does not check the pairs its path constraints
   link rigidly (a resting object and the world along a loop): they keep the status they
   have where the segment starts, which the previous segments established. The first
   start is the problem's initial configuration: the problem's queries are checked
   (:meth:`~foliation.planners.problem.Problem.check_queries`, every pair but those the
   state links rigidly), and so is the path's end.

Failure messages name what failed: ``constraint``, ``collision`` or ``bounds`` (or the
claim of the file that does not hold).

A joint CSV (``t`` and one column per joint, as ``foliation export --format csv`` writes)
is checked by :func:`check_joint_csv`: its rows are the waypoints, steps 1, 4 and 5 apply to
the straight pieces between consecutive rows, and failures name the rows' lines. Only a
problem without a constraint graph takes one: a manipulation path is checked against the
transition of each segment, which a CSV does not name.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from foliation.errors import FoliationError, PathFileError
from foliation.fileio import read_text
from foliation.optimization.joint_trajectory import JointCsvError, read_joint_csv
from foliation.paths.path import PathVector, StraightPath
from foliation.paths.sampling import CONSTRAINT_TOLERANCE, straight_fractions
from foliation.problems.pathfile import checked_path_document, layout_of, path_from_document, segment_pieces
from foliation.validation.result import FailureReason
from foliation.validation.validators import CertifiedValidator

__all__ = ["CheckResult", "check_path", "check_configurations", "check_joint_csv"]

_TOL = 1e-6


@dataclass(frozen=True)
class CheckResult:
    """Outcome of :func:`check_path`: ``valid``, and the first failure's description."""

    valid: bool
    message: str
    segments: int
    collision_calls: int = 0


class _Refused(Exception):
    """A check that failed (internal: becomes an invalid :class:`CheckResult`)."""


def check_path(problem, doc: dict[str, Any], source: str = "path file",
               min_clearance: float = 1e-6,
               constraint_tolerance: float = CONSTRAINT_TOLERANCE) -> CheckResult:
    """Check a path file document against a problem (see the module docstring).

    ``min_clearance`` is the distance under which certification gives up; it is smaller
    than the planners' (1e-4 m) because a certified path is only known to keep a positive
    distance between its checked configurations, where re-checking may sample closer.

    Raises:
        PathFileError: the file is malformed or does not match the problem's layout.
    """
    doc = checked_path_document(doc, source)
    if not doc["solved"]:
        return CheckResult(False, "the path file holds no solution (solved: false)", 0)
    path = path_from_document(problem.space, doc, source)
    groups = segment_pieces(doc, path, source)

    def claims():
        seg_bounds = _check_segment_parameters(groups, source)
        _check_sample_claims(problem.space, path, doc, source)
        return seg_bounds
    return _certify(problem, path, groups, claims, source, min_clearance, constraint_tolerance, "segments")


def _certify(problem, path, groups, claims, source: str, min_clearance: float,
             constraint_tolerance: float, unit: str) -> CheckResult:
    """Steps 1 to 5 of the module docstring; ``claims()`` checks the file's claims (2, 3)
    and returns the parameter range of each group."""
    n = len(path)
    calls = 0
    try:
        _check_query(problem, path)
        seg_bounds = claims()
        _check_constraints(problem, groups, seg_bounds, source, constraint_tolerance)
        calls = _check_collisions(problem, groups, seg_bounds, min_clearance)
    except _Refused as exc:
        msg, calls = exc.args if len(exc.args) == 2 else (exc.args[0], calls)
        return CheckResult(False, msg, n, calls)
    constrained = any(problem.motion_of(s.get("transition")).solver is not None for s, _ in groups)
    return CheckResult(True, f"valid: {len(groups)} {unit}, length {path.length:.6g}, "
                             f"certified collision free" + (", constraints satisfied" if constrained else ""),
                       len(groups), calls)


def check_configurations(problem, configurations, source: str = "configurations",
                         min_clearance: float = 1e-6,
                         constraint_tolerance: float = CONSTRAINT_TOLERANCE,
                         lines: Sequence[int] | None = None) -> CheckResult:
    """Certify the straight pieces between consecutive ``configurations`` (shape
    ``(n, nq)``, ``n >= 2``) of a problem without a constraint graph, as :func:`check_path`
    certifies a path file's waypoints (steps 1, 4 and 5 of the module docstring: start,
    goal, path constraints, bounds, certified collision check). Failures name the piece
    by its rows (``lines``: the line of the file of each configuration, for messages).

    Raises:
        PathFileError: a manipulation problem (its paths are checked against the
            transitions that path files name), a malformed configuration (the message
            names its line), fewer than 2 configurations.
    """
    if problem.graph is not None:
        raise PathFileError("the problem has a constraint graph: a path of a manipulation problem is "
                            "checked against the transition of each of its segments, which only a "
                            "path file names (use the path file of `foliation solve`)", file=source)
    space = problem.space
    qs = np.asarray(configurations, dtype=float)
    at = list(lines) if lines is not None else list(range(1, len(qs) + 1))
    if qs.ndim != 2 or len(qs) < 2:
        raise PathFileError(f"expected at least 2 configurations, got {len(qs)}", file=source)
    checked = []
    for q, line in zip(qs, at, strict=True):
        try:
            checked.append(space.check(q, "row" if lines is not None else f"configuration {line}"))
        except FoliationError as exc:
            if lines is None:
                raise PathFileError(str(exc), file=source) from None
            raise JointCsvError(str(exc), source, line) from None
    pieces = [StraightPath(space, a, b) for a, b in itertools.pairwise(checked)]
    path = PathVector(space, pieces)
    groups = [({"transition": None}, [p]) for p in pieces]

    def bounds():
        ends = np.cumsum([0.0] + [p.length for p in pieces])
        return list(itertools.pairwise(ends.tolist()))
    res = _certify(problem, path, groups, bounds, source, min_clearance, constraint_tolerance, "pieces")
    if res.valid or lines is None:
        return res
    return CheckResult(False, _name_rows(res.message, at), res.segments, res.collision_calls)


def _name_rows(message: str, lines: list[int]) -> str:
    """``segment 4: ...`` as ``segment 4 (lines 6 to 7): ...``."""
    head, sep, rest = message.partition(": ")
    if sep and head.startswith("segment ") and head[8:].isdigit():
        k = int(head[8:])
        return f"piece {k} (lines {lines[k]} to {lines[k + 1]}): {rest}"
    return message


def check_joint_csv(problem, path, min_clearance: float = 1e-6,
                    constraint_tolerance: float = CONSTRAINT_TOLERANCE) -> CheckResult:
    """Certify the joint CSV ``path`` (header ``t`` and joint names, as ``foliation export
    --format csv`` writes: :func:`~foliation.optimization.joint_trajectory.read_joint_csv`)
    against a problem without a constraint graph: the straight pieces between consecutive
    rows (:func:`check_configurations`).

    Raises:
        PathFileError: missing or malformed file (naming the line and the column), a
            manipulation problem (a CSV names no transitions to check its rows against).
    """
    source = str(path)
    if problem.graph is not None:
        raise JointCsvError("the problem has a constraint graph: a joint CSV names no transitions "
                            "(grasps, placements) to check its rows against; check the path file of "
                            "`foliation solve` instead", file=source)
    text = read_text(path, "joint CSV", PathFileError)
    data = read_joint_csv(text, layout_of(problem.space), source)
    return check_configurations(problem, data.q, source, min_clearance, constraint_tolerance,
                                lines=data.lines.tolist())


def _check_query(problem, path) -> None:
    from foliation.planners.problem import QueryError

    space = problem.space
    if space.distance(path.initial, problem.q_init) > _TOL:
        raise _Refused("the path does not start at the problem's initial configuration")
    try:  # what the segments' checks build on (module docstring, 5)
        problem.check_queries()
    except QueryError as exc:
        raise _Refused(f"the problem's query is invalid ({exc.key}): {exc}") from None
    if problem.graph is not None:  # the end, with every pair its state does not link
        from foliation.manipulation.graph import StateMembershipError
        from foliation.validation.validators import validate_configuration

        try:
            state = problem.graph.state_of(path.end)
        except StateMembershipError as exc:
            raise _Refused(f"the path ends in no state: {exc}") from None
        f = validate_configuration(space, problem.state_checker(state), path.end)
        if f is not None:
            raise _Refused(f"the path ends at an invalid configuration: {f.message}")
    if not problem.is_goal(path.end, _TOL):
        raise _Refused("the path does not end at a goal of the problem (a goal configuration, "
                       "or a configuration of a goal set)")


def _check_segment_parameters(groups, source: str) -> list[tuple[float, float]]:
    t_start = 0.0
    seg_bounds = []
    for i, (s, pieces) in enumerate(groups):
        t0, t1 = t_start, t_start + sum(p.length for p in pieces)
        a, b = s["t0"], s["t1"]  # finite numbers (PathFile)
        if abs(a - t0) > _TOL * max(1.0, t1) or abs(b - t1) > _TOL * max(1.0, t1):
            raise _Refused(f"segment {i}: [t0, t1] = [{a:.9g}, {b:.9g}] does not match the "
                           f"waypoints ([{t0:.9g}, {t1:.9g}])")
        seg_bounds.append((t0, t1))
        t_start = t1
    return seg_bounds


def _check_sample_claims(space, path, doc: dict, source: str) -> None:
    """The file's samples are claims about the path: each must hold."""
    smp = doc["samples"]  # finite numbers (PathFile)
    step = smp["step"]  # present on a solved path (PathFile)
    # t and one q per t, on a solved path (PathFile)
    for i, q in enumerate(smp["q"]):
        if len(q) != space.nq:
            raise PathFileError(f"expected a configuration of {space.nq} numbers, got {len(q)}",
                                file=source, key_path=("samples", "q", i))
    ts = np.asarray(smp["t"], dtype=float)
    qs = np.asarray(smp["q"], dtype=float)
    if np.any(np.diff(ts) < 0):
        raise _Refused("sample parameters are not increasing")
    if abs(ts[0]) > _TOL or abs(ts[-1] - path.length) > _TOL * max(1.0, path.length):
        raise _Refused("samples do not cover the path from start to end")
    for i, (t, q) in enumerate(zip(ts, qs, strict=True)):
        if i > 0 and space.distance(qs[i - 1], q) > step * (1 + 1e-6) + _TOL:
            raise _Refused(f"discontinuity: samples {i - 1} and {i} (t = {t:.6g}) are "
                           f"{space.distance(qs[i - 1], q):.6g} apart, more than the step {step:g}")
        if not space.is_normalized(q):
            raise _Refused(f"sample {i}: unnormalized quaternion")
        d = space.distance(path(t), q)
        if d > 1e-5:
            raise _Refused(f"discontinuity: sample {i} (t = {t:.6g}) is {d:.6g} away from the "
                           f"path through the waypoints")


def _segment_motions(problem, groups, source: str) -> list:
    """The motion of each segment (:meth:`Problem.motion_of
    <foliation.planners.problem.Problem.motion_of>`)."""
    out = []
    for k, (s, _) in enumerate(groups):
        try:
            out.append(problem.motion_of(s.get("transition")))
        except FoliationError as exc:  # no or unknown transition name, with close matches
            raise PathFileError(str(exc), file=source, key_path=("segments", k, "transition")) from None
    return out


def _segment_leaves(motions, groups) -> list:
    """The right-hand side of each segment's path constraints (``None`` without
    constraints): the leaf through the segment's start, the parameterizable constraints
    that the previous segment also has keeping its right-hand side (module docstring, 4)."""
    out: list[np.ndarray | None] = []
    carried: dict[str, np.ndarray] = {}
    for motion, (_, pieces) in zip(motions, groups, strict=True):
        sol = motion.solver
        if sol is None:
            out.append(None)
            carried = {}
            continue
        rhs = sol.rhs_from_configuration(pieces[0].initial)
        layout = sol.rhs_layout()
        for cname, sl, param in layout:
            if param and cname in carried and carried[cname].size == sl.stop - sl.start:
                rhs[sl] = carried[cname]
        carried = {cname: rhs[sl].copy() for cname, sl, param in layout if param}
        out.append(rhs)
    return out


def _check_constraints(problem, groups, seg_bounds, source: str, tol: float) -> None:
    motions = _segment_motions(problem, groups, source)
    space = problem.space
    for k, ((s, pieces), motion, rhs) in enumerate(
            zip(groups, motions, _segment_leaves(motions, groups), strict=True)):
        sol = motion.solver
        if sol is None:
            continue
        what = f"transition {s['transition']!r}" if s.get("transition") is not None else None
        t = seg_bounds[k][0]
        for p in pieces:
            for u in straight_fractions(space, p.q0, p.q1):
                q = p.q0 if u == 0.0 else p.q1 if u == 1.0 else space.interpolate(p.q0, p.q1, u)
                e = sol.error(q, rhs)
                if not e <= tol:
                    names = _violated(sol, q, rhs, tol)
                    of = f" of {what}" if what else ""
                    raise _Refused(f"segment {k}: constraint violated at t = {t + u * p.length:.6g}: "
                                   f"the path violates {names}{of} (residual {e:.3g} > {tol:g})")
            t += p.length


def _violated(sol, q: np.ndarray, rhs: np.ndarray, tol: float) -> str:
    """Names of the constraints of ``sol`` that ``q`` violates, for messages."""
    names = [repr(name) for name, _ in sol.unsatisfied(q, tol, rhs)]
    return ("constraint " if len(names) == 1 else "constraints ") + ", ".join(names)


def _check_collisions(problem, groups, seg_bounds, min_clearance: float) -> int:
    calls = 0
    for k, (s, pieces) in enumerate(groups):
        checker = problem.motion_of(s.get("transition")).checker
        validator = CertifiedValidator(problem.robot, problem.space, checker, min_clearance=min_clearance)
        t = seg_bounds[k][0]
        for p in pieces:
            res = validator.validate(p)
            calls += res.collision_calls
            if not res.valid:
                f = res.failure
                assert f is not None  # an invalid result names its failure
                kind = {FailureReason.BOUNDS: "bounds", FailureReason.COLLISION: "collision",
                        FailureReason.CLEARANCE: "collision not excluded (clearance)"
                        }.get(f.reason, f.reason.value)
                note = ""
                if f.reason is FailureReason.CLEARANCE:
                    note = (f" (the check certifies clearances down to min_clearance = {min_clearance:g} m, "
                            "`foliation check --min-clearance`; planning refuses paths closer than the "
                            "problem's validation.min_clearance)")
                raise _Refused(f"segment {k}: {kind} at t = {t + f.t:.6g}: {f.message}{note}", calls)
            t += p.length
    return calls
