"""The ``constraints`` and ``graph`` sections of problem files.

Constraints are declared by name::

    constraints:
      grasp:                         # pose of frame2 in frame1 equals target
        type: transformation         # transformation | position | orientation | locked_joint
        frame1: ur5/wrist_3_joint    # reference frame ("world" for the world)
        frame2: pokeball/root_joint
        target: [0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]   # x y z qx qy qz qw
        mask: [1, 1, 1, 1, 1, 1]     # rows x y z rx ry rz (translation then rotation)
      placement/complement:
        type: transformation
        frame1: world
        frame2: pokeball/root_joint
        mask: [1, 1, 0, 0, 0, 1]
        constant_rhs: false          # parameterizable right-hand side (a foliation)

A transformation's rows are those of the pose of ``frame2`` in the target frame
``frame1 * target`` (zero when reached). ``comparison`` (one of ``=``, ``>=``, ``<=``, or a
list per row) and ``rhs`` make inequalities and offsets. ``explicit: auto`` (default)
substitutes a full 6-row constant transformation whose ``frame2`` is an object's
free-flyer root joint (a grasp): the object's pose is computed, not iterated.
``locked_joint`` takes ``joint`` and ``value``.

The graph::

    graph:
      projector: {name: progressive, step: 0.1}     # progressive | dichotomy | global
      constraints: []                               # graph-wide constraints
      states:                                       # membership tested in this order
        - {name: grasp, constraints: [grasp]}
        - {name: placement, constraints: [placement]}
      transitions:
        - {name: transit, from: placement, to: placement, containing: placement,
           weight: 1, constraints: [placement/complement]}
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace
from foliation.constraints import (
    ComparisonType,
    ExplicitPose,
    ImplicitConstraint,
    LockedJoint,
    RelativeOrientation,
    RelativePosition,
    RelativeTransformation,
)
from foliation.errors import FoliationError
from foliation.problems.schema import Where, check_keys

__all__ = ["CONSTRAINT_TYPES", "parse_constraints_doc", "build_constraints", "parse_graph_doc",
           "build_graph"]

CONSTRAINT_TYPES = ("transformation", "position", "orientation", "locked_joint")
_C_KEYS = ("type", "frame1", "frame2", "target", "mask", "comparison", "rhs", "constant_rhs",
           "explicit", "joint", "value")
_GRAPH_KEYS = ("projector", "constraints", "states", "transitions", "membership_tolerance")
_STATE_KEYS = ("name", "constraints", "waypoint")
_TR_KEYS = ("name", "from", "to", "containing", "weight", "constraints")
_PROJ_KEYS = ("name", "step")
_CMP = {"=": ComparisonType.EQUALITY, "==": ComparisonType.EQUALITY, ">=": ComparisonType.SUPERIOR,
        "<=": ComparisonType.INFERIOR}


def parse_constraints_doc(doc: Any, where: Where) -> dict[str, dict]:
    """Check the ``constraints`` section (structure only; names are checked on build)."""
    if not isinstance(doc, Mapping):
        raise where.error("expected a mapping from constraint name to its description")
    out = {}
    for name, c in doc.items():
        w = where / str(name)
        check_keys(c, w, _C_KEYS, required=("type",))
        if c["type"] not in CONSTRAINT_TYPES:
            raise (w / "type").error(f"expected one of {', '.join(CONSTRAINT_TYPES)}, got {c['type']!r}")
        if c["type"] == "locked_joint":
            if "joint" not in c:
                raise w.error("a locked_joint needs `joint`")
        elif "frame2" not in c:
            raise w.error(f"a {c['type']} constraint needs `frame2` (and optionally `frame1`)")
        if "explicit" in c and c["explicit"] not in (True, False, "auto"):
            raise (w / "explicit").error(f"expected true, false or auto, got {c['explicit']!r}")
        out[str(name)] = dict(c)
    return out


def _frame(robot_model: pin.Model, name, w: Where):
    if name is None or name == "world":
        return None
    if not isinstance(name, str):
        raise w.error(f"expected a frame name, got {name!r}")
    if not robot_model.existFrame(name):
        from foliation.errors import UnknownNameError
        raise w.error(str(UnknownNameError("frame", name, [f.name for f in robot_model.frames])))
    return name


def _target(v, w: Where) -> pin.SE3:
    if v is None:
        return pin.SE3.Identity()
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (7,) or abs(np.linalg.norm(a[3:]) - 1) > 1e-6:
        raise w.error(f"expected [x, y, z, qx, qy, qz, qw] with a unit quaternion, got {v!r}")
    return pin.XYZQUATToSE3(a)


def _is_root_freeflyer(space: ConfigurationSpace, frame: str | None) -> bool:
    if frame is None:
        return False
    try:
        ji = space.joint(frame)
    except FoliationError:
        return False
    return ji.is_root_freeflyer


def build_constraints(space: ConfigurationSpace, specs: Mapping[str, dict], where: Where
                      ) -> dict[str, ImplicitConstraint | ExplicitPose]:
    """Make the constraint objects of a ``constraints`` section."""
    out = {}
    model = space.model
    for name, c in specs.items():
        w = where / name
        try:
            out[name] = _build_one(space, model, name, c, w)
        except FoliationError as exc:
            if str(exc).startswith(w.file):
                raise
            raise w.error(str(exc)) from None
    return out


def _build_one(space, model, name, c, w):
    kind = c["type"]
    constant = bool(c.get("constant_rhs", True))
    if kind == "locked_joint":
        f = LockedJoint(space, str(c["joint"]), c.get("value"))
        comparison = ComparisonType.EQUAL_TO_ZERO if constant else ComparisonType.EQUALITY
        return ImplicitConstraint(f, comparison, constant_rhs=constant, name=name)
    f1 = _frame(model, c.get("frame1"), w / "frame1")
    f2 = _frame(model, c.get("frame2"), w / "frame2")
    T = _target(c.get("target"), w / "target")
    n = {"transformation": 6, "position": 3, "orientation": 3}[kind]
    mask = c.get("mask", [1] * n)
    if not isinstance(mask, list) or len(mask) != n or any(x not in (0, 1, True, False) for x in mask):
        raise (w / "mask").error(f"expected {n} booleans (0/1), got {mask!r}")
    mask = [bool(x) for x in mask]
    explicit = c.get("explicit", "auto")
    can_explicit = (kind == "transformation" and all(mask) and constant and "rhs" not in c
                    and "comparison" not in c and _is_root_freeflyer(space, f2))
    if explicit is True and not can_explicit:
        raise (w / "explicit").error("only a full (6-row) constant transformation whose frame2 is "
                                     "an object's free-flyer root joint can be explicit")
    if can_explicit and explicit in (True, "auto"):
        return ExplicitPose(space, f2, f1, T, constant_rhs=True, name=name)
    cls = {"transformation": RelativeTransformation, "position": RelativePosition,
           "orientation": RelativeOrientation}[kind]
    f = cls(space, f1, f2, offset1=T, mask=mask, name=name)
    m = f.m
    cmp = c.get("comparison")
    if cmp is None:
        comparison = ComparisonType.EQUAL_TO_ZERO if constant and "rhs" not in c else ComparisonType.EQUALITY
    else:
        items = cmp if isinstance(cmp, list) else [cmp] * m
        if len(items) != m or any(x not in _CMP for x in items):
            raise (w / "comparison").error(f"expected one of = >= <= (or {m} of them), got {cmp!r}")
        comparison = [_CMP[x] for x in items]
    rhs = c.get("rhs")
    if rhs is not None:
        rhs = np.asarray(rhs, dtype=float).reshape(-1)
        if rhs.shape != (m,):
            raise (w / "rhs").error(f"expected {m} numbers, got {c['rhs']!r}")
    return ImplicitConstraint(f, comparison, rhs=rhs, constant_rhs=constant, name=name)


def parse_graph_doc(doc: Any, where: Where) -> dict:
    """Check the structure of the ``graph`` section."""
    check_keys(doc, where, _GRAPH_KEYS, required=("states", "transitions"))
    pj = doc.get("projector", {}) or {}
    check_keys(pj, where / "projector", _PROJ_KEYS)
    for i, s in enumerate(doc["states"] or []):
        check_keys(s, where / "states" / i, _STATE_KEYS, required=("name",))
    for i, t in enumerate(doc["transitions"] or []):
        check_keys(t, where / "transitions" / i, _TR_KEYS, required=("name", "from", "to"))
    if not doc["states"]:
        raise (where / "states").error("a constraint graph needs at least one state")
    return dict(doc)


def build_graph(robot, space, constraints: Mapping[str, Any], doc: dict, where: Where,
                validation, solver_options=None):
    """Make the :class:`~foliation.manipulation.ConstraintGraph` of a ``graph`` section."""
    from foliation.manipulation.graph import PROJECTORS, ConstraintGraph

    pj = doc.get("projector", {}) or {}
    pname = pj.get("name", "progressive")
    if pname not in PROJECTORS:
        raise (where / "projector" / "name").error(
            f"unknown path projector {pname!r}; expected one of {', '.join(PROJECTORS)}")
    g = ConstraintGraph(robot, space, solver_options, projector=pname,
                        projector_step=float(pj.get("step", 0.1)), validation=validation.method,
                        validation_step=validation.step,
                        membership_tolerance=float(doc.get("membership_tolerance", 1e-3)),
                        min_clearance=validation.min_clearance)

    def refs(names, w):
        if not isinstance(names, list):
            raise w.error(f"expected a list of constraint names, got {names!r}")
        out = []
        for i, n in enumerate(names):
            if n not in constraints:
                from foliation.errors import UnknownNameError
                raise (w / i).error(str(UnknownNameError("constraint", str(n), constraints)))
            out.append(constraints[n])
        return out

    for c in refs(doc.get("constraints", []) or [], where / "constraints"):
        g.add_global_constraint(c)
    for i, s in enumerate(doc["states"]):
        w = where / "states" / i
        try:
            g.add_state(str(s["name"]), refs(s.get("constraints", []) or [], w / "constraints"),
                        bool(s.get("waypoint", False)))
        except FoliationError as exc:
            raise w.error(str(exc)) from None
    known = [str(s["name"]) for s in doc["states"]]
    for i, t in enumerate(doc["transitions"]):
        w = where / "transitions" / i
        for key in ("from", "to", "containing"):  # name the field of a misspelt state
            if t.get(key) is not None and str(t[key]) not in known:
                from foliation.errors import UnknownNameError
                raise (w / key).error(str(UnknownNameError("state", str(t[key]), known)))
        try:
            g.add_transition(str(t["name"]), str(t["from"]), str(t["to"]),
                             t.get("containing"), float(t.get("weight", 1.0)),
                             refs(t.get("constraints", []) or [], w / "constraints"))
        except FoliationError as exc:
            if str(exc).startswith(w.file):
                raise
            raise w.error(str(exc)) from None
    return g
