"""The ``factory`` section of problem files: a constraint graph generated from grippers,
handles and contact surfaces (instead of a hand-written ``graph``).

::

    factory:
      grippers: [ur3/gripper]             # used grippers, in order (default: all)
      handles: [sphere0/handle, sphere1/handle]   # default: the handles of objects
      environment_contacts: [ground/surface]      # supports (default: environment contacts)
      semantics:                          # declared here, or overriding the SRDF's
        grippers:
          - {name: ur3/gripper2, link: ur3/tool0, position: [0, 0, 0.1, 0, 0, 0, 1],
             clearance: 0.01}
        handles:
          - {name: sphere0/handle, mask: [1, 1, 1, 0, 1, 1]}   # only the mask changes
        contacts:
          - {name: table/top, link: table/base_link,
             points: [[0.5, 0.5, 0.7], [-0.5, 0.5, 0.7], [-0.5, -0.5, 0.7], [0.5, -0.5, 0.7]],
             polygons: [[0, 1, 2, 3]]}
      rules:                              # allowed states (regular expressions)
        - {grippers: [ur3/gripper], handles: [sphere0/handle], link: true}
      possible_grasps: {ur3/gripper: [sphere.*/handle]}
      placements:                         # placement of an object given as constraints
        sphere0: {placement: [p0], complement: [p0/complement], preplacement: [p0/pre],
                  support: [ground]}        # models it rests on (margins dropped)
      security_margins:                   # distances kept between bodies of models
        default: 0.02                     # any two different models
        between: [{models: [r0, r1], margin: 0.05}]
      preplacement_distance: 0.05
      pregrasp: true
      constraints: []                     # graph-wide constraints
      projector: {name: progressive, step: 0.1}
      membership_tolerance: 0.001
      weights: {"Loop | f": 2}            # transition or chain name -> weight

Positions in problem files are ``[x, y, z, qx, qy, qz, qw]`` (the quaternion last, as
everywhere in problem files; SRDF ``<position>`` text puts it first). Masks are six 0/1
(translations then rotations). Names are full names (model prefix included).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin

from foliation.collision.margins import SecurityMargins
from foliation.errors import FoliationError, UnknownNameError
from foliation.manipulation.derived import user_placement
from foliation.manipulation.factory import GraphFactory, Rule
from foliation.manipulation.graph import ConstraintGraph
from foliation.model.semantics import ContactSurface, Gripper, Handle, Semantics, robot_semantics
from foliation.problems.constraints_spec import Constraint, constraint_refs, motion_settings
from foliation.problems.schema import Errors, Where
from foliation.problems.sections import (
    FactorySection,
    GripperEntry,
    SecurityMarginsSection,
    SemanticsSection,
)
from foliation.solver.newton import SolverOptions
from foliation.validation.settings import ValidationSettings

__all__ = ["build_factory_graph"]


def _pose(v: list[float]) -> pin.SE3:
    return pin.XYZQUATToSE3(np.asarray(v, dtype=float))


def _model_of(name: str) -> str:
    return name.split("/")[0] if "/" in name else ""


def _frame_fields(d: GripperEntry) -> dict[str, Any]:
    """``link``, ``position``, ``clearance`` of a gripper or handle entry, those given."""
    kw: dict[str, Any] = {}
    if d.link is not None:
        kw["link"] = d.link
    if d.position is not None:
        kw["position"] = _pose(d.position)
    if d.clearance is not None:
        kw["clearance"] = d.clearance
    return kw


def _semantics(base: Semantics, section: SemanticsSection, where: Where) -> Semantics:
    grippers = {g.name: g for g in base.grippers}
    handles = {h.name: h for h in base.handles}
    contacts = {c.name: c for c in base.contacts}
    errors = Errors()

    def override_or_add(table: dict, cls: type, what: str, name: str, w: Where, kw: dict) -> None:
        """Change the fields of an SRDF entry of that name, or declare a new one."""
        with errors.at(w):
            old = table.get(name)
            if old is not None:
                table[name] = replace(old, **kw)
            elif "link" not in kw:
                raise w.error(f"{what} {name!r} is not in an SRDF: it needs `link`")
            else:
                table[name] = cls(name, model=_model_of(name), **kw)

    for i, g in enumerate(section.grippers):
        override_or_add(grippers, Gripper, "gripper", g.name, where / "grippers" / i, _frame_fields(g))
    for i, h in enumerate(section.handles):
        kw = _frame_fields(h)
        if h.mask is not None:
            kw["mask"] = tuple(h.mask)
            kw.setdefault("mask_complement", None)
        if h.mask_complement is not None:
            kw["mask_complement"] = tuple(h.mask_complement)
        if h.approaching_direction is not None:
            kw["approaching_direction"] = tuple(h.approaching_direction)
        override_or_add(handles, Handle, "handle", h.name, where / "handles" / i, kw)
    for i, c in enumerate(section.contacts):
        with errors.at(where / "contacts" / i):
            contacts[c.name] = ContactSurface(c.name, c.link, np.asarray(c.points, dtype=float),
                                              tuple(tuple(p) for p in c.polygons), model=_model_of(c.name))
    errors.raise_any()
    return Semantics(tuple(grippers.values()), tuple(handles.values()), tuple(contacts.values()))


def _check_model(robot, name: str, w: Where) -> None:
    known = [s.name for s in robot.specs] + [o.name for o in robot.obstacles]
    if name not in known:
        raise w.error(str(UnknownNameError("model", name, known)))


def _security_margins(robot, section: SecurityMarginsSection, where: Where, errors: Errors
                      ) -> SecurityMargins | None:
    """The section's margins (model names checked), ``None`` if there are none."""
    between = []
    for i, e in enumerate(section.between):
        for j, name in enumerate(e.models):
            with errors.at(where / "between" / i / "models" / j):
                _check_model(robot, name, where / "between" / i / "models" / j)
        between.append((e.models[0], e.models[1], e.margin))
    if section.default == 0 and all(m == 0 for _, _, m in between):
        return None
    return SecurityMargins(section.default, tuple(between))


def build_factory_graph(robot, space, constraints: Mapping[str, Constraint], section: FactorySection,
                        where: Where, validation: ValidationSettings, solver_options: SolverOptions,
                        package_dirs=()) -> tuple[ConstraintGraph, GraphFactory]:
    """Generate the :class:`~foliation.manipulation.ConstraintGraph` of a ``factory``
    section; returns ``(graph, factory)``."""
    try:
        base = robot_semantics(robot, package_dirs)
    except FoliationError as exc:
        raise where.located(exc) from None
    sem = _semantics(base, section.semantics, where / "semantics")
    errors = Errors()
    placements = {}
    for o, p in section.placements.items():
        w = where / "placements" / o
        with errors.at(w):
            for i, sup in enumerate(p.support):
                _check_model(robot, sup, w / "support" / i)
            placements[o] = user_placement(
                o, constraint_refs(constraints, p.placement, w / "placement"),
                constraint_refs(constraints, p.complement, w / "complement"),
                constraint_refs(constraints, p.preplacement, w / "preplacement"), support=p.support)
    margins = _security_margins(robot, section.security_margins, where / "security_margins", errors)
    graph_constraints: list[Constraint] = []
    with errors.at(where / "constraints"):
        graph_constraints = constraint_refs(constraints, section.constraints, where / "constraints")
    errors.raise_any()
    options = {"motion_settings": motion_settings(section.projector, validation, solver_options),
               "membership_tolerance": section.membership_tolerance}
    try:
        factory = GraphFactory(
            robot, space, sem, grippers=section.grippers, handles=section.handles,
            environment_contacts=section.environment_contacts,
            rules=[Rule(tuple(r.grippers), tuple(r.handles), r.link) for r in section.rules],
            possible_grasps=section.possible_grasps, placements=placements,
            preplacement_distance=section.preplacement_distance, pregrasp=section.pregrasp,
            contact_gap=section.contact_gap,
            graph_constraints=graph_constraints, graph_options=options, security_margins=margins)
        if not factory.handles or not factory.grippers:
            missing = "handle (no object to grasp)" if not factory.handles else "gripper"
            raise where.error(f"the models declare no {missing}: the factory has no grasp to make; "
                              "a problem without grasps needs no factory")
        graph = factory.build()
    except FoliationError as exc:
        raise where.located(exc) from None
    chains = {c.name for c in graph.chains}
    for name, weight in section.weights.items():
        with errors.at(where / "weights" / name):
            item = graph.chain(name) if name in chains else graph.transition(name)
            item.weight = weight
    errors.raise_any()
    return graph, factory
