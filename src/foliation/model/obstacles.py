"""Obstacles declared without a URDF file: primitives, meshes and point clouds.

An obstacle is one coal geometry fixed in the world (parent joint 0, parent frame 0) at
``pose``: a box (full side lengths), a sphere, a cylinder or a capsule (radius and length
along the local z axis, as in coal and URDF), a triangle mesh (loaded by
``coal.MeshLoader``, scaled) or a point cloud made into a ``coal.OcTree`` whose occupied
cells (cubes of side ``resolution``) are the obstacle. Its geometry is named
``NAME/SHAPE`` (``table/box``) in the collision model (``collision``) and in the visual
model (``visual``); it is paired with every moving geometry, never with another obstacle
or a fixed base, as any geometry on the world.

Contact surfaces of an obstacle (supports for placements) are convex polygons in the
obstacle frame; ``top`` is the face at ``+z`` of a box (its rectangle) or of a cylinder (a
regular polygon of :data:`TOP_SIDES` sides inscribed in its disc). They are named
``NAME/SURFACE``, lie on the world frame (``universe``), and reach the constraint-graph
factory with the contact surfaces of the environment models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from foliation.errors import ModelError, show_numbers
from foliation.model.point_cloud import read_point_cloud
from foliation.model.resources import resolve

__all__ = ["OBSTACLE_SHAPES", "TOP_SIDES", "ObstacleContact", "ObstacleSpec", "obstacle_geometry",
           "obstacle_object"]

OBSTACLE_SHAPES = ("box", "sphere", "cylinder", "capsule", "mesh", "point_cloud")
"""Shape kinds of an obstacle."""
_SIZES = {"box": 3, "sphere": 1, "cylinder": 2, "capsule": 2, "mesh": 0, "point_cloud": 0}
TOP_SIDES = 16
"""Sides of the polygon inscribed in the top disc of a cylinder (its ``top`` surface)."""
DEFAULT_COLOR = (0.6, 0.6, 0.65, 1.0)
"""Colour of an obstacle that gives none."""
_IDENTITY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True, eq=False)  # its own __eq__ (an array field)
class ObstacleContact:
    """A contact surface of an obstacle: one convex polygon.

    Attributes:
        name: surface name without the obstacle prefix (``top``).
        points: vertices in the obstacle frame, shape ``(k, 3)`` (metres), in the order
            that gives the outward normal (right-hand rule); ``None`` for ``top``, whose
            polygon follows from the shape.
    """

    name: str
    points: np.ndarray | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ModelError(f"a contact surface name is a non-empty string without '/', got {self.name!r}")
        if self.points is None:
            if self.name != "top":
                raise ModelError(f"contact surface {self.name!r} needs points (only `top` is implicit)")
            return
        p = np.array(self.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3 or not np.all(np.isfinite(p)):
            raise ModelError(f"contact surface {self.name!r}: expected at least 3 finite points [x, y, z], "
                             f"got shape {p.shape}")
        _check_convex_polygon(p, self.name)
        p.setflags(write=False)
        object.__setattr__(self, "points", p)

    def __eq__(self, other):
        if not isinstance(other, ObstacleContact) or self.name != other.name:
            return False
        if self.points is None or other.points is None:
            return self.points is None and other.points is None
        return bool(np.array_equal(self.points, other.points))


def _check_convex_polygon(p: np.ndarray, name: str, tol: float = 1e-9) -> None:
    """Raise unless ``p`` (k, 3) is a planar, convex, non-degenerate polygon."""
    n = np.zeros(3)
    for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
        n += np.cross(a, b)
    scale = max(float(np.max(np.abs(p - p.mean(axis=0)))), 1e-12)
    if not np.linalg.norm(n) > 1e-9 * scale * scale:
        raise ModelError(f"contact surface {name!r}: the polygon is degenerate (no area)")
    n /= np.linalg.norm(n)
    if np.max(np.abs((p - p.mean(axis=0)) @ n)) > 1e-6 * max(scale, 1.0):
        raise ModelError(f"contact surface {name!r}: the points are not in one plane")
    for i in range(len(p)):
        e1, e2 = p[(i + 1) % len(p)] - p[i], p[(i + 2) % len(p)] - p[(i + 1) % len(p)]
        if np.cross(e1, e2) @ n < -tol * scale * scale:
            raise ModelError(f"contact surface {name!r}: the polygon is not convex (or its vertices "
                             "are not in order around it)")


@dataclass(frozen=True, eq=False)
class ObstacleSpec:
    """One obstacle: a shape at a pose in the world.

    Attributes:
        name: obstacle name, prefix of its geometry and contact names (no ``/``).
        shape: one of :data:`OBSTACLE_SHAPES`.
        size: ``box``: full side lengths ``(sx, sy, sz)``; ``sphere``: ``(radius,)``;
            ``cylinder``, ``capsule``: ``(radius, length)`` (length along local z);
            ``()`` for meshes and point clouds (metres).
        file: mesh or point cloud file: a path (relative to ``base``) or a ``package://``
            URI.
        scale: scale of a mesh along its x, y, z axes.
        resolution: side (m) of the octree cells of a point cloud.
        pose: ``T_world_obstacle``, ``[x, y, z, qx, qy, qz, qw]``.
        collision: whether the obstacle is in the collision model.
        visual: whether it is in the visual model.
        color: RGBA in [0, 1], or ``None`` (a default grey).
        contacts: contact surfaces.
        base: folder against which a relative ``file`` resolves.
    """

    name: str
    shape: str
    size: tuple[float, ...] = ()
    file: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    resolution: float | None = None
    pose: tuple[float, ...] = _IDENTITY
    collision: bool = True
    visual: bool = True
    color: tuple[float, float, float, float] | None = None
    contacts: tuple[ObstacleContact, ...] = field(default_factory=tuple)
    base: str | Path | None = None

    def __post_init__(self):
        from foliation.model.composite import as_se3

        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ModelError(f"an obstacle name is a non-empty string without '/', got {self.name!r}")
        where = f"obstacle {self.name!r}"
        if self.shape not in OBSTACLE_SHAPES:
            raise ModelError(f"{where}: shape must be one of {', '.join(OBSTACLE_SHAPES)}, "
                             f"got {self.shape!r}")
        size = tuple(float(x) for x in self.size)
        if len(size) != _SIZES[self.shape] or not all(math.isfinite(x) and x > 0 for x in size):
            raise ModelError(f"{where}: a {self.shape} takes {_SIZES[self.shape]} positive size(s), "
                             f"got {show_numbers(size)}")
        object.__setattr__(self, "size", size)
        needs_file = self.shape in ("mesh", "point_cloud")
        if needs_file != (self.file is not None):
            raise ModelError(f"{where}: a {self.shape} {'needs' if needs_file else 'takes no'} file")
        scale = tuple(float(x) for x in self.scale)
        if len(scale) != 3 or not all(math.isfinite(x) and x > 0 for x in scale):
            raise ModelError(f"{where}: scale is 3 positive numbers, got {show_numbers(scale)}")
        object.__setattr__(self, "scale", scale)
        if (self.shape == "point_cloud") != (self.resolution is not None):
            raise ModelError(f"{where}: resolution is given for a point cloud, and only for one")
        if self.resolution is not None:
            if not (math.isfinite(self.resolution) and self.resolution > 0):
                raise ModelError(f"{where}: resolution must be a positive number (m), got {self.resolution}")
            object.__setattr__(self, "resolution", float(self.resolution))
        M = as_se3(self.pose, f"pose of {where}")
        object.__setattr__(self, "pose", tuple(float(x) for x in pin.SE3ToXYZQUAT(M)))
        if not (self.collision or self.visual):
            raise ModelError(f"{where}: neither collision nor visual: it would not exist")
        object.__setattr__(self, "collision", bool(self.collision))
        object.__setattr__(self, "visual", bool(self.visual))
        if self.color is not None:
            c = tuple(float(x) for x in self.color)
            if len(c) != 4 or not all(0.0 <= x <= 1.0 for x in c):
                raise ModelError(f"{where}: color is [r, g, b, a] in [0, 1], got {show_numbers(c)}")
            object.__setattr__(self, "color", c)
        contacts = tuple(self.contacts)
        names = [c.name for c in contacts]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ModelError(f"{where}: contact surfaces named twice: {', '.join(dup)}")
        if any(c.points is None for c in contacts) and self.shape not in ("box", "cylinder"):
            raise ModelError(f"{where}: only a box or a cylinder has a `top` surface; give the points "
                             f"of the polygon for a {self.shape}")
        object.__setattr__(self, "contacts", contacts)

    def __eq__(self, other):
        if not isinstance(other, ObstacleSpec):
            return NotImplemented
        keys = ("name", "shape", "size", "file", "scale", "resolution", "pose", "collision", "visual",
                "color", "contacts")
        return all(getattr(self, k) == getattr(other, k) for k in keys)

    __hash__ = None  # type: ignore[assignment]

    @property
    def pose_se3(self) -> pin.SE3:
        """``T_world_obstacle`` as a :class:`pinocchio.SE3` (a copy)."""
        return pin.XYZQUATToSE3(np.array(self.pose))

    @property
    def geometry_name(self) -> str:
        """Name of its geometry object: ``NAME/SHAPE``."""
        return f"{self.name}/{self.shape}"

    def contact_polygon(self, contact: ObstacleContact) -> np.ndarray:
        """Vertices of a contact surface in the obstacle frame, shape ``(k, 3)``, ordered
        so that the right-hand rule gives the outward normal."""
        if contact.points is not None:
            return np.array(contact.points)
        if self.shape == "box":
            hx, hy, hz = (s / 2 for s in self.size)
            return np.array([[hx, hy, hz], [-hx, hy, hz], [-hx, -hy, hz], [hx, -hy, hz]])
        if self.shape == "cylinder":
            r, length = self.size
            a = 2 * np.pi * np.arange(TOP_SIDES) / TOP_SIDES
            return np.column_stack([r * np.cos(a), r * np.sin(a), np.full(TOP_SIDES, length / 2)])
        raise ModelError(f"obstacle {self.name!r}: a {self.shape} has no `top` surface")  # pragma: no cover

    def world_contacts(self) -> list[tuple[str, np.ndarray]]:
        """``(NAME/SURFACE, vertices in the world frame (k, 3))`` of each contact surface."""
        M = self.pose_se3
        R, t = np.array(M.rotation), np.array(M.translation)
        return [(f"{self.name}/{c.name}", self.contact_polygon(c) @ R.T + t) for c in self.contacts]


def obstacle_geometry(spec: ObstacleSpec, package_dirs=()) -> Any:
    """The coal geometry of an obstacle (files read here).

    Raises:
        ModelError: a missing or unreadable mesh or point cloud file, an empty cloud, a
            point that is not finite, a cloud too large (``model=spec.name``).
    """
    try:
        if spec.shape == "box":
            return coal.Box(*spec.size)
        if spec.shape == "sphere":
            return coal.Sphere(spec.size[0])
        if spec.shape == "cylinder":
            return coal.Cylinder(*spec.size)
        if spec.shape == "capsule":
            return coal.Capsule(*spec.size)
        assert spec.file is not None
        what = f"{spec.shape.replace('_', ' ')} file of obstacle {spec.name!r}"
        path = resolve(spec.file, spec.base, package_dirs, what=what)
        if spec.shape == "mesh":
            try:
                mesh = coal.MeshLoader().load(str(path), np.array(spec.scale, dtype=float))
            except (RuntimeError, ValueError) as exc:
                raise ModelError(f"{path}: cannot load the mesh of obstacle {spec.name!r}: "
                                 f"{str(exc).splitlines()[0] if str(exc) else exc}") from None
            if mesh.num_tris == 0:
                raise ModelError(f"{path}: the mesh of obstacle {spec.name!r} has no triangle")
            return mesh
        points = read_point_cloud(path)
        assert spec.resolution is not None
        _check_octree_range(points, spec.resolution, path, spec.name)
        return coal.makeOctree(points, spec.resolution)
    except ModelError as exc:
        raise ModelError(str(exc), model=spec.name) from None


OCTREE_CELLS = 32767
"""An octree (16 levels) holds coordinates within this many cells of its origin: octomap
drops points beyond, so clouds reaching further are refused."""


def _check_octree_range(points: np.ndarray, resolution: float, path, name: str) -> None:
    """Refuse a cloud that an octree of cells ``resolution`` cannot hold whole."""
    reach = float(np.max(np.abs(points)))
    if reach >= OCTREE_CELLS * resolution:
        k = int(np.argmax(np.max(np.abs(points), axis=1)))
        raise ModelError(f"{path}: point {k} of the cloud of obstacle {name!r} ({show_numbers(points[k])}) "
                         f"lies beyond the octree's reach, {OCTREE_CELLS * resolution:g} m from the "
                         f"obstacle's origin at resolution {resolution:g} m: use a coarser resolution "
                         "or points nearer the origin (and the obstacle's pose)")


def obstacle_object(spec: ObstacleSpec, geometry: Any) -> pin.GeometryObject:
    """The pinocchio geometry object of an obstacle: ``geometry`` on the world (parent
    joint 0, parent frame 0) at ``spec.pose``, named :attr:`ObstacleSpec.geometry_name`."""
    go = pin.GeometryObject(spec.geometry_name, 0, 0, spec.pose_se3, geometry)
    go.meshColor = np.array(spec.color if spec.color is not None else DEFAULT_COLOR, dtype=float)
    if spec.shape == "mesh":
        go.meshScale = np.array(spec.scale, dtype=float)
    return go
