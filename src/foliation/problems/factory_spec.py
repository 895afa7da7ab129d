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
        sphere0: {placement: [p0], complement: [p0/complement], preplacement: [p0/pre]}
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

from foliation.errors import FoliationError, UnknownNameError
from foliation.problems.schema import Where, check_keys, expect

__all__ = ["parse_factory_doc", "build_factory_graph"]

_KEYS = ("grippers", "handles", "environment_contacts", "semantics", "rules", "possible_grasps",
         "placements", "preplacement_distance", "pregrasp", "constraints", "projector",
         "membership_tolerance", "weights")
_SEM_KEYS = ("grippers", "handles", "contacts")
_GRIPPER_KEYS = ("name", "link", "position", "clearance")
_HANDLE_KEYS = ("name", "link", "position", "clearance", "mask", "mask_complement",
                "approaching_direction")
_CONTACT_KEYS = ("name", "link", "points", "polygons")
_RULE_KEYS = ("grippers", "handles", "link")
_PLACEMENT_KEYS = ("placement", "complement", "preplacement")
_PROJ_KEYS = ("name", "step")


def _names(v, w: Where, what="a list of names") -> list[str]:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise w.error(f"expected {what}, got {v!r}")
    return list(v)


def parse_factory_doc(doc: Any, where: Where) -> dict:
    """Check the structure of the ``factory`` section (names are checked on build)."""
    if doc is None:
        doc = {}
    check_keys(doc, where, _KEYS)
    for key in ("grippers", "handles", "environment_contacts", "constraints"):
        if doc.get(key) is not None:
            _names(doc[key], where / key)
    sem = doc.get("semantics") or {}
    check_keys(sem, where / "semantics", _SEM_KEYS)
    for key, keys in (("grippers", _GRIPPER_KEYS), ("handles", _HANDLE_KEYS), ("contacts", _CONTACT_KEYS)):
        items = sem.get(key) or []
        if not isinstance(items, list):
            raise (where / "semantics" / key).error("expected a list")
        for i, x in enumerate(items):
            check_keys(x, where / "semantics" / key / i, keys, required=("name",))
    rules = doc.get("rules") or []
    if not isinstance(rules, list):
        raise (where / "rules").error("expected a list of rules")
    for i, r in enumerate(rules):
        w = where / "rules" / i
        check_keys(r, w, _RULE_KEYS, required=("grippers", "handles"))
        _names(r["grippers"], w / "grippers", "a list of regular expressions")
        _names(r["handles"], w / "handles", "a list of regular expressions")
    pg = doc.get("possible_grasps")
    if pg is not None:
        if not isinstance(pg, Mapping):
            raise (where / "possible_grasps").error("expected a mapping gripper -> list of handles")
        for g, hs in pg.items():
            _names(hs, where / "possible_grasps" / str(g), "a list of handle names (regular expressions)")
    pls = doc.get("placements") or {}
    if not isinstance(pls, Mapping):
        raise (where / "placements").error("expected a mapping object -> placement")
    for o, p in pls.items():
        check_keys(p, where / "placements" / str(o), _PLACEMENT_KEYS)
        for k in _PLACEMENT_KEYS:
            if p.get(k) is not None:
                _names(p[k], where / "placements" / str(o) / k, "a list of constraint names")
    if doc.get("preplacement_distance") is not None:
        expect(doc["preplacement_distance"], (int, float), where / "preplacement_distance", "a distance (m)")
    if "pregrasp" in doc:
        expect(doc["pregrasp"], bool, where / "pregrasp", "true or false")
    check_keys(doc.get("projector") or {}, where / "projector", _PROJ_KEYS)
    ws = doc.get("weights") or {}
    if not isinstance(ws, Mapping):
        raise (where / "weights").error("expected a mapping transition name -> weight")
    for k, v in ws.items():
        expect(v, (int, float), where / "weights" / str(k), "a weight")
    return dict(doc)


def _pose(v, w: Where) -> pin.SE3:
    a = np.asarray(v, dtype=float).reshape(-1) if isinstance(v, list) else None
    if a is None or a.shape != (7,) or abs(np.linalg.norm(a[3:]) - 1) > 1e-6:
        raise w.error(f"expected [x, y, z, qx, qy, qz, qw] with a unit quaternion, got {v!r}")
    return pin.XYZQUATToSE3(a)


def _mask(v, w: Where) -> tuple[bool, ...]:
    if not isinstance(v, list) or len(v) != 6 or any(x not in (0, 1, True, False) for x in v):
        raise w.error(f"expected six booleans (0/1: x y z rx ry rz), got {v!r}")
    return tuple(bool(x) for x in v)


def _semantics(base, doc: Mapping, where: Where):
    from foliation.model.semantics import ContactSurface, Gripper, Handle, Semantics

    grippers = {g.name: g for g in base.grippers}
    handles = {h.name: h for h in base.handles}
    contacts = {c.name: c for c in base.contacts}

    def model_of(name):
        return name.split("/")[0] if "/" in name else ""

    def frame_fields(d, w) -> dict:
        """``link``, ``position``, ``clearance`` of a gripper or handle entry."""
        kw = {}
        if "link" in d:
            kw["link"] = expect(d["link"], str, w / "link", "a link name")
        if "position" in d:
            kw["position"] = _pose(d["position"], w / "position")
        if "clearance" in d:
            kw["clearance"] = float(expect(d["clearance"], (int, float), w / "clearance", "a distance"))
        return kw

    def override_or_add(table, cls, what, d, w, kw) -> None:
        """Change the fields of an SRDF entry of that name, or declare a new one."""
        old = table.get(d["name"])
        try:
            if old is not None:
                table[d["name"]] = replace(old, **kw)
            else:
                if "link" not in kw:
                    raise w.error(f"{what} {d['name']!r} is not in an SRDF: it needs `link`")
                table[d["name"]] = cls(d["name"], model=model_of(d["name"]), **kw)
        except FoliationError as exc:
            if str(exc).startswith(w.file):
                raise
            raise w.error(str(exc)) from None

    for i, d in enumerate(doc.get("grippers") or []):
        w = where / "grippers" / i
        override_or_add(grippers, Gripper, "gripper", d, w, frame_fields(d, w))
    for i, d in enumerate(doc.get("handles") or []):
        w = where / "handles" / i
        kw = frame_fields(d, w)
        if "mask" in d:
            kw["mask"] = _mask(d["mask"], w / "mask")
            kw.setdefault("mask_complement", None)
        if "mask_complement" in d:
            kw["mask_complement"] = _mask(d["mask_complement"], w / "mask_complement")
        if "approaching_direction" in d:
            v = d["approaching_direction"]
            if not isinstance(v, list) or len(v) != 3:
                raise (w / "approaching_direction").error(f"expected 3 numbers, got {v!r}")
            kw["approaching_direction"] = tuple(float(x) for x in v)
        override_or_add(handles, Handle, "handle", d, w, kw)
    for i, d in enumerate(doc.get("contacts") or []):
        w = where / "contacts" / i
        check_keys(d, w, _CONTACT_KEYS, required=("name", "link", "points", "polygons"))
        try:
            contacts[d["name"]] = ContactSurface(
                d["name"], expect(d["link"], str, w / "link", "a link name"),
                np.asarray(d["points"], dtype=float), tuple(tuple(p) for p in d["polygons"]),
                model=model_of(d["name"]))
        except (FoliationError, ValueError, TypeError) as exc:
            raise w.error(str(exc)) from None
    return Semantics(tuple(grippers.values()), tuple(handles.values()), tuple(contacts.values()))


def build_factory_graph(robot, space, constraints: Mapping[str, Any], doc: dict, where: Where,
                        validation, solver_options=None, package_dirs=()):
    """Generate the :class:`~foliation.manipulation.ConstraintGraph` of a ``factory``
    section; returns ``(graph, factory)``."""
    from foliation.manipulation.derived import user_placement
    from foliation.manipulation.factory import GraphFactory, Rule
    from foliation.manipulation.graph import PROJECTORS
    from foliation.model.semantics import robot_semantics

    def refs(names, w):
        out = []
        for i, n in enumerate(names or []):
            if n not in constraints:
                raise (w / i).error(str(UnknownNameError("constraint", str(n), constraints)))
            out.append(constraints[n])
        return out

    try:
        base = robot_semantics(robot, package_dirs)
    except FoliationError as exc:
        raise where.error(str(exc)) from None
    sem = _semantics(base, doc.get("semantics") or {}, where / "semantics")
    pj = doc.get("projector") or {}
    pname = pj.get("name", "progressive")
    if pname not in PROJECTORS:
        raise (where / "projector" / "name").error(
            f"unknown path projector {pname!r}; expected one of {', '.join(PROJECTORS)}")
    options = dict(solver_options=solver_options, projector=pname,
                   projector_step=float(pj.get("step", 0.1)), validation=validation.method,
                   validation_step=validation.step,
                   membership_tolerance=float(doc.get("membership_tolerance", 1e-3)),
                   min_clearance=validation.min_clearance)
    placements = {}
    for o, p in (doc.get("placements") or {}).items():
        w = where / "placements" / str(o)
        try:
            placements[str(o)] = user_placement(
                str(o), refs(p.get("placement"), w / "placement"), refs(p.get("complement"), w / "complement"),
                refs(p.get("preplacement"), w / "preplacement"))
        except FoliationError as exc:
            if str(exc).startswith(w.file):
                raise
            raise w.error(str(exc)) from None
    try:
        rules = [Rule(r["grippers"], r["handles"], bool(r.get("link", True))) for r in doc.get("rules") or []]
        pre = doc.get("preplacement_distance", 0.05)
        factory = GraphFactory(
            robot, space, sem, grippers=doc.get("grippers"), handles=doc.get("handles"),
            environment_contacts=doc.get("environment_contacts"), rules=rules,
            possible_grasps=doc.get("possible_grasps"), placements=placements,
            preplacement_distance=None if pre is None else float(pre),
            pregrasp=bool(doc.get("pregrasp", True)),
            graph_constraints=refs(doc.get("constraints"), where / "constraints"), graph_options=options)
        graph = factory.build()
    except FoliationError as exc:
        if str(exc).startswith(where.file):
            raise
        raise where.error(str(exc)) from None
    for name, wgt in (doc.get("weights") or {}).items():
        w = where / "weights" / str(name)
        try:
            item = graph.chain(name) if name in {c.name for c in graph.chains} else graph.transition(name)
        except FoliationError as exc:
            raise w.error(str(exc)) from None
        if not wgt >= 0:
            raise w.error(f"a weight is >= 0, got {wgt}")
        item.weight = float(wgt)
    return graph, factory
