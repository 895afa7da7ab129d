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

from collections.abc import Mapping, Sequence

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
from foliation.errors import FoliationError, UnknownNameError
from foliation.manipulation.graph import ConstraintGraph, MotionSettings
from foliation.problems.schema import Errors, Where
from foliation.problems.sections import ConstraintSection, GraphSection, ProjectorSection
from foliation.solver.newton import SolverOptions
from foliation.validation.settings import ValidationSettings

__all__ = ["build_constraints", "build_graph", "constraint_refs", "motion_settings"]

Constraint = ImplicitConstraint | ExplicitPose

_CMP = {"=": ComparisonType.EQUALITY, "==": ComparisonType.EQUALITY, ">=": ComparisonType.SUPERIOR,
        "<=": ComparisonType.INFERIOR}


def _frame(model: pin.Model, name: str | None, w: Where) -> str | None:
    if name is None or name == "world":
        return None
    if not model.existFrame(name):
        raise w.error(str(UnknownNameError("frame", name, [f.name for f in model.frames])))
    return name


def _is_root_freeflyer(space: ConfigurationSpace, frame: str | None) -> bool:
    if frame is None:
        return False
    try:
        return space.joint(frame).is_root_freeflyer
    except FoliationError:
        return False


def build_constraints(space: ConfigurationSpace, sections: Mapping[str, ConstraintSection], where: Where
                      ) -> dict[str, Constraint]:
    """Make the constraint objects of a ``constraints`` section (every error at once)."""
    out: dict[str, Constraint] = {}
    errors = Errors()
    for name, c in sections.items():
        with errors.at(where / name):
            out[name] = _build_one(space, name, c, where / name)
    errors.raise_any()
    return out


def _build_one(space: ConfigurationSpace, name: str, c: ConstraintSection, w: Where) -> Constraint:
    constant = c.constant_rhs
    if c.type == "locked_joint":
        assert c.joint is not None  # checked by the section
        value = [c.value] if isinstance(c.value, float) else c.value
        lock = LockedJoint(space, c.joint, value)
        _check_locked_value(space, c.joint, np.asarray(value, dtype=float), w / "value")
        return ImplicitConstraint(lock, ComparisonType.EQUAL_TO_ZERO if constant else ComparisonType.EQUALITY,
                                  constant_rhs=constant, name=name)
    f1 = _frame(space.model, c.frame1, w / "frame1")
    f2 = _frame(space.model, c.frame2, w / "frame2")
    T = pin.XYZQUATToSE3(np.asarray(c.target, dtype=float)) if c.target is not None else pin.SE3.Identity()
    mask = list(c.mask) if c.mask is not None else [True] * c.rows
    can_explicit = (c.type == "transformation" and all(mask) and constant and c.rhs is None
                    and c.comparison is None and _is_root_freeflyer(space, f2))
    if c.explicit is True and not can_explicit:
        raise (w / "explicit").error("only a full (6-row) constant transformation whose frame2 is "
                                     "an object's free-flyer root joint can be explicit")
    if can_explicit and c.explicit in (True, "auto"):
        assert f2 is not None
        return ExplicitPose(space, f2, f1, T, constant_rhs=True, name=name)
    cls = {"transformation": RelativeTransformation, "position": RelativePosition,
           "orientation": RelativeOrientation}[c.type]
    f = cls(space, f1, f2, offset1=T, mask=mask, name=name)
    m = f.m
    comparison: ComparisonType | list[ComparisonType]
    if c.comparison is None:
        comparison = ComparisonType.EQUAL_TO_ZERO if constant and c.rhs is None else ComparisonType.EQUALITY
    else:
        items = c.comparison if isinstance(c.comparison, list) else [c.comparison] * m
        if len(items) != m:
            raise (w / "comparison").error(f"expected one of = >= <= or {m} of them (one per row), "
                                           f"got {len(items)}")
        comparison = [_CMP[x] for x in items]
    rhs = None
    if c.rhs is not None:
        if len(c.rhs) != m:
            raise (w / "rhs").error(f"expected {m} numbers (one per row), got {len(c.rhs)}")
        rhs = np.asarray(c.rhs, dtype=float)
    return ImplicitConstraint(f, comparison, rhs=rhs, constant_rhs=constant, name=name)


def _check_locked_value(space: ConfigurationSpace, joint: str, value: np.ndarray, w: Where) -> None:
    """Refuse a locked joint value outside the joint's bounds (no configuration satisfies
    the constraint)."""
    ji = space.joint(joint)
    lo, hi = space.joint_bounds(joint)
    if value.shape != lo.shape:
        return  # the constraint's own check names the size
    bad = np.nonzero((value < lo - 1e-9) | (value > hi + 1e-9))[0]
    if bad.size:
        k = int(bad[0])
        raise w.error(f"value {value[k]:.6g} of joint {joint} ({ji.type}) is outside its bounds "
                      f"[{lo[k]:.6g}, {hi[k]:.6g}]: no configuration satisfies this constraint")


def constraint_refs(constraints: Mapping[str, Constraint], names: Sequence[str] | None, where: Where
                    ) -> list[Constraint]:
    """The constraints named in a list of a problem file (``where``: the list)."""
    out = []
    for i, n in enumerate(names or ()):
        if n not in constraints:
            raise (where / i).error(str(UnknownNameError("constraint", n, constraints)))
        out.append(constraints[n])
    return out


def motion_settings(projector: ProjectorSection, validation: ValidationSettings,
                    solver_options: SolverOptions) -> MotionSettings:
    """The motion settings of a graph section's transitions."""
    return MotionSettings(solver_options, projector.name, projector.step, validation)


def build_graph(robot, space: ConfigurationSpace, constraints: Mapping[str, Constraint],
                section: GraphSection, where: Where, validation: ValidationSettings,
                solver_options: SolverOptions) -> ConstraintGraph:
    """Make the :class:`~foliation.manipulation.ConstraintGraph` of a ``graph`` section."""
    g = ConstraintGraph(robot, space, motion_settings(section.projector, validation, solver_options),
                        section.membership_tolerance)
    errors = Errors()
    with errors.at(where / "constraints"):
        for c in constraint_refs(constraints, section.constraints, where / "constraints"):
            g.add_global_constraint(c)
    for i, s in enumerate(section.states):
        w = where / "states" / i
        with errors.at(w):
            g.add_state(s.name, constraint_refs(constraints, s.constraints, w / "constraints"), s.waypoint)
    errors.raise_any()
    for i, t in enumerate(section.transitions):
        w = where / "transitions" / i
        with errors.at(w):
            g.add_transition(t.name, t.from_, t.to, t.containing, t.weight,
                             constraint_refs(constraints, t.constraints, w / "constraints"))
    errors.raise_any()
    return g
