"""Grippers, handles and contact surfaces: the manipulation semantics of models.

HPP declares them in SRDF files, next to ``disable_collisions``; this module reads those
files as they are and lets the same objects be declared in Python or in problem files.

* A **gripper** is a frame on a link: ``T_link_gripper``. Its **x axis is the approach
  axis**: the gripper closes on a handle by moving along +x, and a pregrasp backs it off
  along -x (the handle then lies at ``+shift`` on the gripper's x axis).
* A **handle** is a frame on a link of an object: ``T_link_handle``. A grasp makes the
  gripper frame and the handle frame coincide on the rows of the handle's ``mask``
  (translations x, y, z then rotations rx, ry, rz, in the gripper frame); the other rows
  (``mask_complement``, by default the complement of ``mask``) are free in the state and
  kept constant along a transfer.
* A **contact surface** is a set of convex polygons on a link. The vertex order of a
  polygon gives its outward normal: ``(p1 - p0) x (p2 - p1)`` points out of the body
  (the pokeball's bottom faces -z, the ground's surface +z).

SRDF syntax (HPP's)::

    <gripper name="gripper" clearance="0.03">
      <position> 0 0 0.055 0.5 -0.5 -0.5 -0.5 </position>   <!-- x y z qw qx qy qz -->
      <link name="tool0"/>
    </gripper>
    <handle name="handle" clearance="0.025">
      <position xyz="0 0 0" rpy="0 1.5708 0"/>              <!-- or wxyz=, xyzw= -->
      <link name="base_link"/>
      <mask> true true true false true true </mask>         <!-- optional -->
      <mask_complement> 0 0 0 1 0 0 </mask_complement>      <!-- optional -->
      <approaching_direction> 1 0 0 </approaching_direction><!-- optional -->
    </handle>
    <contact name="bottom">
      <link name="base_link"/>
      <point> x0 y0 z0  x1 y1 z1 ... </point>
      <shape> 4 3 2 1 0 </shape>                           <!-- N i1 ... iN, repeated -->
    </contact>

**The quaternion of ``<position>`` text comes first** (``x y z qw qx qy qz``), unlike
configurations (x, y, z, qx, qy, qz, qw). **Names are prefixed by the model name given
by the problem** (``ModelSpec.name``), never by the SRDF's ``<robot name=...>``
(``ur3_gripper.srdf`` says ``ur5``): ``ur3/gripper`` on link ``ur3/tool0``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from foliation.errors import ModelError, UnknownNameError, show_numbers
from foliation.model.composite import as_se3
from foliation.model.srdf import parse_srdf

__all__ = ["Gripper", "Handle", "ContactSurface", "Semantics", "read_semantics",
           "robot_semantics", "obstacle_semantics", "parse_position", "parse_mask", "FULL_MASK"]

FULL_MASK = (True,) * 6
"""All six rows: translations x, y, z then rotations rx, ry, rz."""


def _pose(p) -> pin.SE3:
    return as_se3(p, "pose")


def _check_frame_fields(obj, kind: str) -> None:
    """Check and normalize the fields grippers and handles share (in ``__post_init__``)."""
    _check_name(obj.name, kind)
    _check_name(obj.link, "link")
    object.__setattr__(obj, "position", _pose(obj.position))
    if not (np.isfinite(obj.clearance) and obj.clearance >= 0):
        raise ModelError(f"{kind} {obj.name!r}: clearance must be >= 0, got {obj.clearance}")
    object.__setattr__(obj, "clearance", float(obj.clearance))
    if not obj.model:
        object.__setattr__(obj, "model", obj.name.split("/")[0] if "/" in obj.name else "")


def _mask(m, what: str) -> tuple[bool, ...]:
    vals = tuple(m)
    if len(vals) != 6 or not all(isinstance(x, (bool, np.bool_)) or x in (0, 1) for x in vals):
        raise ModelError(f"{what} is six booleans (x y z rx ry rz), got {show_numbers(vals)}")
    return tuple(bool(x) for x in vals)


def _check_name(name: str, what: str) -> str:
    if not isinstance(name, str) or not name:
        raise ModelError(f"a {what} name is a non-empty string, got {name!r}")
    return name


@dataclass(frozen=True)
class Gripper:
    """A gripper: a frame on a link, whose x axis is the approach axis.

    Attributes:
        name: full name, model prefix included (``ur5/gripper``).
        link: frame (link) name it is attached to, prefixed (``ur5/tool0``).
        position: ``T_link_gripper`` (:class:`pinocchio.SE3`, or [x, y, z, qx, qy, qz, qw]).
        clearance: distance (m) the gripper needs in front of it; pregrasps back off by
            the sum of the gripper's and the handle's clearances.
        model: name of the model it belongs to (a robot, or an object that grasps).
    """

    name: str
    link: str
    position: pin.SE3 = field(default_factory=pin.SE3.Identity)
    clearance: float = 0.0
    model: str = ""

    def __post_init__(self):
        _check_frame_fields(self, "gripper")


@dataclass(frozen=True)
class Handle:
    """A handle: a frame on an object's link that a gripper frame coincides with.

    Attributes:
        name: full name (``pokeball/handle``).
        link: frame (link) name, prefixed (``pokeball/base_link``).
        position: ``T_link_handle``.
        clearance: see :attr:`Gripper.clearance`.
        mask: rows of the grasp (x y z rx ry rz, in the gripper frame).
        mask_complement: rows kept constant along transfers (default: ``not mask``).
        approaching_direction: unit vector of the handle frame along which the gripper
            approaches (default: the x axis); the pregrasp puts the handle at
            ``shift * approaching_direction`` in the gripper frame.
        model: name of the model it belongs to.
    """

    name: str
    link: str
    position: pin.SE3 = field(default_factory=pin.SE3.Identity)
    clearance: float = 0.0
    mask: tuple[bool, ...] = FULL_MASK
    mask_complement: tuple[bool, ...] | None = None
    approaching_direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    model: str = ""

    def __post_init__(self):
        _check_frame_fields(self, "handle")
        m = _mask(self.mask, f"mask of handle {self.name!r}")
        if not any(m):
            raise ModelError(f"handle {self.name!r}: the mask selects no row")
        object.__setattr__(self, "mask", m)
        mc = tuple(not x for x in m) if self.mask_complement is None else \
            _mask(self.mask_complement, f"mask_complement of handle {self.name!r}")
        object.__setattr__(self, "mask_complement", mc)
        d = np.asarray(self.approaching_direction, dtype=float).reshape(-1)
        if d.shape != (3,) or not np.linalg.norm(d) > 0:
            raise ModelError(f"handle {self.name!r}: approaching_direction is a non-zero 3-vector, "
                             f"got {show_numbers(d)}")
        object.__setattr__(self, "approaching_direction", tuple(float(x) for x in d / np.linalg.norm(d)))

    @property
    def full_mask(self) -> bool:
        """Whether the grasp fixes all six rows."""
        return all(self.mask)


@dataclass(frozen=True, eq=False)  # its own __eq__ (an array field), and so unhashable
class ContactSurface:
    """Convex polygons on a link (contact surfaces for placements).

    Attributes:
        name: full name (``ground/surface``).
        link: frame (link) name, prefixed.
        points: vertices in the link frame, shape ``(n, 3)`` (metres).
        polygons: each polygon as a tuple of vertex indices; their order gives the
            outward normal (right-hand rule).
        model: name of the model it belongs to.
    """

    name: str
    link: str
    points: np.ndarray
    polygons: tuple[tuple[int, ...], ...]
    model: str = ""

    def __post_init__(self):
        _check_name(self.name, "contact")
        _check_name(self.link, "link")
        p = np.array(self.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
            raise ModelError(f"contact {self.name!r}: points must have shape (n, 3), got {p.shape}")
        p.setflags(write=False)
        object.__setattr__(self, "points", p)
        polys = tuple(tuple(int(i) for i in poly) for poly in self.polygons)
        if not polys:
            raise ModelError(f"contact {self.name!r} has no polygon")
        for poly in polys:
            if len(poly) < 3 or any(not 0 <= i < len(p) for i in poly):
                raise ModelError(f"contact {self.name!r}: polygon {show_numbers(poly)} needs at least 3 "
                                 f"vertex indices in [0, {len(p)})")
            if not np.linalg.norm(self._normal(p[list(poly)])) > 1e-12:
                raise ModelError(f"contact {self.name!r}: polygon {show_numbers(poly)} is degenerate")
        object.__setattr__(self, "polygons", polys)
        if not self.model:
            object.__setattr__(self, "model", self.name.split("/")[0] if "/" in self.name else "")

    def __eq__(self, other):
        return (isinstance(other, ContactSurface) and self.name == other.name
                and self.link == other.link and self.polygons == other.polygons
                and np.array_equal(self.points, other.points) and self.model == other.model)

    # no __hash__: a class that defines __eq__ is unhashable (with eq=True, the dataclass
    # would add a hash of the fields, which fails on the points array)

    @staticmethod
    def _normal(v: np.ndarray) -> np.ndarray:
        # Newell's method: robust for any (planar) vertex order
        n = np.zeros(3)
        for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
            n += np.cross(a, b)
        return n

    def vertices(self, i: int = 0) -> np.ndarray:
        """Vertices of polygon ``i`` in the link frame, ``(k, 3)``."""
        return self.points[list(self.polygons[i])].copy()

    def normal(self, i: int = 0) -> np.ndarray:
        """Outward unit normal of polygon ``i`` in the link frame, ``(3,)``."""
        n = self._normal(self.points[list(self.polygons[i])])
        return n / np.linalg.norm(n)

    def centroid(self, i: int = 0) -> np.ndarray:
        """Mean of the vertices of polygon ``i`` (inside the convex polygon), ``(3,)``."""
        return self.points[list(self.polygons[i])].mean(axis=0)

    def frame(self, i: int = 0, inward: bool = False) -> pin.SE3:
        """``T_link_surface`` of polygon ``i``: origin at its centroid, z along its
        outward normal (``inward``: against it), x along the link's x axis projected
        on the plane (its y axis if x is nearly normal)."""
        n = self.normal(i)
        z = -n if inward else n
        for e in (np.array([1.0, 0, 0]), np.array([0, 1.0, 0])):
            x = e - z * (e @ z)
            if np.linalg.norm(x) > 1e-3:
                break
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        return pin.SE3(R, self.centroid(i))


@dataclass(frozen=True)
class Semantics:
    """Grippers, handles and contact surfaces, each by full name.

    Combine with ``+`` (later declarations of a name replace earlier ones) and look up
    with :meth:`gripper`, :meth:`handle`, :meth:`contact` (unknown names raise
    :class:`~foliation.errors.UnknownNameError` with close matches).
    """

    grippers: tuple[Gripper, ...] = ()
    handles: tuple[Handle, ...] = ()
    contacts: tuple[ContactSurface, ...] = ()

    def __add__(self, other: Semantics) -> Semantics:
        def merge(a, b):
            d = {x.name: x for x in a}
            d.update({x.name: x for x in b})
            return tuple(d.values())
        return Semantics(merge(self.grippers, other.grippers), merge(self.handles, other.handles),
                         merge(self.contacts, other.contacts))

    def gripper(self, name: str) -> Gripper:
        for g in self.grippers:
            if g.name == name:
                return g
        raise UnknownNameError("gripper", name, [g.name for g in self.grippers])

    def handle(self, name: str) -> Handle:
        for h in self.handles:
            if h.name == name:
                return h
        raise UnknownNameError("handle", name, [h.name for h in self.handles])

    def contact(self, name: str) -> ContactSurface:
        for c in self.contacts:
            if c.name == name:
                return c
        raise UnknownNameError("contact surface", name, [c.name for c in self.contacts])

    def of_model(self, model: str) -> Semantics:
        """The part that belongs to one model."""
        return Semantics(tuple(g for g in self.grippers if g.model == model),
                         tuple(h for h in self.handles if h.model == model),
                         tuple(c for c in self.contacts if c.model == model))

    def replace_handle(self, name: str, **changes) -> Semantics:
        """A copy with handle ``name`` changed (e.g. ``mask=(1, 1, 1, 0, 1, 1)``); the
        complement mask is recomputed unless given."""
        h = self.handle(name)
        if "mask" in changes and "mask_complement" not in changes:
            changes["mask_complement"] = None
        new = replace(h, **changes)
        return Semantics(self.grippers, tuple(new if x.name == name else x for x in self.handles),
                         self.contacts)


# -- SRDF ---------------------------------------------------------------------------------
def _floats(text: str | None, where: str) -> np.ndarray:
    try:
        return np.array([float(x) for x in (text or "").split()], dtype=float)
    except ValueError:
        raise ModelError(f"{where}: expected numbers, got {text!r}") from None


def parse_position(el: ET.Element | None, where: str = "<position>") -> pin.SE3:
    """A ``<position>`` element as ``T_link_frame``.

    Text: ``x y z qw qx qy qz`` (quaternion **w first**, HPP's convention). Attributes
    (when the text is empty): ``xyz`` with ``rpy`` (roll, pitch, yaw: ``R = Rz Ry Rx``),
    ``wxyz`` or ``xyzw``. A missing element is the identity.
    """
    if el is None:
        return pin.SE3.Identity()
    text = (el.text or "").strip()
    if text:
        v = _floats(text, where)
        if v.shape != (7,):
            raise ModelError(f"{where}: a position is 7 numbers x y z qw qx qy qz, got {len(v)}")
        qw, qx, qy, qz = v[3:]
        q = np.array([qx, qy, qz, qw])
        n = np.linalg.norm(q)
        if abs(n - 1) > 1e-3:
            raise ModelError(f"{where}: quaternion (w x y z) {show_numbers(v[3:])} is not normalized")
        return pin.XYZQUATToSE3(np.concatenate([v[:3], q / n]))
    xyz = _floats(el.get("xyz", "0 0 0"), where)
    if xyz.shape != (3,):
        raise ModelError(f"{where}: attribute xyz is 3 numbers, got {el.get('xyz')!r}")
    given = [k for k in ("rpy", "wxyz", "xyzw") if el.get(k) is not None]
    if len(given) > 1:
        raise ModelError(f"{where}: give one of rpy, wxyz, xyzw, not {', '.join(given)}")
    R = np.eye(3)
    if given == ["rpy"]:
        rpy = _floats(el.get("rpy"), where)
        if rpy.shape != (3,):
            raise ModelError(f"{where}: attribute rpy is 3 numbers, got {el.get('rpy')!r}")
        R = pin.rpy.rpyToMatrix(*rpy)
    elif given:
        a = _floats(el.get(given[0]), where)
        if a.shape != (4,):
            raise ModelError(f"{where}: attribute {given[0]} is 4 numbers, got {el.get(given[0])!r}")
        w, x, y, z = a if given[0] == "wxyz" else (a[3], a[0], a[1], a[2])
        quat = pin.Quaternion(w, x, y, z)
        if abs(quat.norm() - 1) > 1e-3:
            raise ModelError(f"{where}: quaternion {show_numbers(a)} is not normalized")
        quat.normalize()
        R = quat.matrix()
    return pin.SE3(R, xyz)


_TRUE = {"true", "1"}
_FALSE = {"false", "0"}


def parse_mask(text: str | None, where: str = "<mask>") -> tuple[bool, ...]:
    """Six booleans (``true``/``false``/``1``/``0``): x y z rx ry rz."""
    words = (text or "").split()
    if len(words) != 6 or any(w.lower() not in _TRUE | _FALSE for w in words):
        raise ModelError(f"{where}: a mask is six booleans (translations then rotations), got {text!r}")
    return tuple(w.lower() in _TRUE for w in words)


def _link(el: ET.Element, where: str) -> str:
    links = el.findall("link")
    name = links[0].get("name") if len(links) == 1 else None
    if not name:
        raise ModelError(f"{where}: needs exactly one <link name=\"...\"/>")
    return name


def _clearance(el: ET.Element, where: str) -> float:
    c = el.get("clearance", "0")
    try:
        return float(c)
    except ValueError:
        raise ModelError(f"{where}: clearance must be a number, got {c!r}") from None


def read_semantics(path: str | Path, prefix: str) -> Semantics:
    """Grippers, handles and contacts of an SRDF file, named ``prefix/NAME`` on links
    ``prefix/LINK``.

    Args:
        path: the SRDF file.
        prefix: the model name given by the problem (not the SRDF's robot name).

    Raises:
        ModelError: malformed element; the message names the file and the element.
    """
    path = Path(path)
    root = parse_srdf(path)
    pre = f"{prefix}/" if prefix else ""
    grippers, handles, contacts = [], [], []
    for el in root.iter("gripper"):
        name = el.get("name")
        where = f"{path}: <gripper name={name!r}>"
        if not name:
            raise ModelError(f"{path}: a <gripper> needs a name")
        grippers.append(Gripper(pre + name, pre + _link(el, where),
                                parse_position(el.find("position"), where + " <position>"),
                                _clearance(el, where), model=prefix))
    for el in root.iter("handle"):
        name = el.get("name")
        where = f"{path}: <handle name={name!r}>"
        if not name:
            raise ModelError(f"{path}: a <handle> needs a name")
        m = el.find("mask")
        mask = parse_mask(m.text, where + " <mask>") if m is not None else FULL_MASK
        mc = el.find("mask_complement")
        mcomp = parse_mask(mc.text, where + " <mask_complement>") if mc is not None else None
        ad = el.find("approaching_direction")
        d = (1.0, 0.0, 0.0)
        if ad is not None:
            v = _floats(ad.text, where + " <approaching_direction>")
            if v.shape != (3,):
                raise ModelError(f"{where} <approaching_direction>: expected 3 numbers, got {ad.text!r}")
            d = tuple(v)
        handles.append(Handle(pre + name, pre + _link(el, where),
                              parse_position(el.find("position"), where + " <position>"),
                              _clearance(el, where), mask, mcomp, d, model=prefix))
    for el in root.iter("contact"):
        name = el.get("name")
        where = f"{path}: <contact name={name!r}>"
        if not name:
            raise ModelError(f"{path}: a <contact> needs a name")
        pts = _floats(el.findtext("point"), where + " <point>")
        if pts.size == 0 or pts.size % 3:
            raise ModelError(f"{where} <point>: expected 3 numbers per point, got {pts.size}")
        shape = _floats(el.findtext("shape"), where + " <shape>")
        polys, i = [], 0
        while i < shape.size:
            n = int(shape[i])
            if n != shape[i] or n < 3 or i + 1 + n > shape.size:
                raise ModelError(f"{where} <shape>: expected 'N i1 ... iN' groups, "
                                 f"got {el.findtext('shape')!r}")
            polys.append(tuple(int(x) for x in shape[i + 1:i + 1 + n]))
            i += 1 + n
        contacts.append(ContactSurface(pre + name, pre + _link(el, where), pts.reshape(-1, 3),
                                       tuple(polys), model=prefix))
    return Semantics(tuple(grippers), tuple(handles), tuple(contacts))


def robot_semantics(robot, package_dirs: Sequence[str | Path] = ()) -> Semantics:
    """The semantics of every model of a :class:`~foliation.model.CompositeRobot` that
    has an SRDF file, prefixed by the model names, and the contact surfaces of its
    obstacles (``OBSTACLE/SURFACE`` on the world frame ``universe``, vertices in the world
    frame); links are checked to exist."""
    from foliation.model.resources import resolve

    out = Semantics()
    for spec in robot.specs:
        if spec.srdf is None:
            continue
        path = resolve(spec.srdf, spec.base, package_dirs, what=f"SRDF of model {spec.name!r}")
        out = out + read_semantics(path, spec.name)
    out = out + obstacle_semantics(getattr(robot, "obstacles", ()))
    check_links(robot, out)
    return out


def obstacle_semantics(obstacles: Iterable) -> Semantics:
    """The contact surfaces of obstacles (:class:`~foliation.model.obstacles.ObstacleSpec`):
    one polygon each, on the world frame ``universe``, named ``OBSTACLE/SURFACE``."""
    contacts = []
    for o in obstacles:
        for name, points in o.world_contacts():
            contacts.append(ContactSurface(name, "universe", points, (tuple(range(len(points))),),
                                           model=o.name))
    return Semantics(contacts=tuple(contacts))


def check_links(robot, semantics: Semantics) -> None:
    """Raise :class:`UnknownNameError` if a gripper, handle or contact names a link
    (frame) that the robot does not have."""
    for what, items in (("gripper", semantics.grippers), ("handle", semantics.handles),
                        ("contact", semantics.contacts)):
        for x in items:
            if not robot.model.existFrame(x.link):
                raise ModelError(f"{what} {x.name!r}: " + str(
                    UnknownNameError("link", x.link, robot.frame_names)))


def semantics_from(items: Iterable[Gripper | Handle | ContactSurface]) -> Semantics:
    """A :class:`Semantics` from a mix of grippers, handles and contacts."""
    items = list(items)
    return Semantics(tuple(x for x in items if isinstance(x, Gripper)),
                     tuple(x for x in items if isinstance(x, Handle)),
                     tuple(x for x in items if isinstance(x, ContactSurface)))
