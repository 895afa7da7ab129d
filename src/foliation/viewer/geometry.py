"""Triangle meshes of pinocchio geometry objects, for display.

Every geometry object of a :class:`pinocchio.GeometryModel` becomes a triangle mesh in its
own frame: meshes (coal BVH models, as pinocchio loaded them, scale applied) as they are,
convex shapes through their hull, and primitives (box, sphere, cylinder, capsule, cone,
ellipsoid) tessellated with ``trimesh.creation``, octrees (point-cloud obstacles) as the
cubes of their occupied cells in one mesh. Planes and half-spaces are shown as a large
thin box. Unknown geometry types are skipped with a log message.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from foliation.errors import MissingExtraError

__all__ = ["DisplayMesh", "display_meshes", "geometry_mesh", "octree_mesh"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class DisplayMesh:
    """A geometry object as a triangle mesh.

    Attributes:
        name: geometry object name (``ur5/forearm_link_0``).
        index: index in the geometry model.
        vertices: shape ``(n, 3)``, metres, in the geometry's frame.
        faces: shape ``(m, 3)``, vertex indices.
        color: RGBA in [0, 1].
        kind: coal class name (``Box``, ``BVHModelOBBRSS``, ...).
    """

    name: str
    index: int
    vertices: np.ndarray
    faces: np.ndarray
    color: tuple[float, float, float, float]
    kind: str


def _trimesh_creation():
    try:
        import trimesh.creation
    except ImportError:
        raise MissingExtraError("trimesh", "viewer") from None
    return trimesh.creation


# a cube of side 1 centred at the origin: 8 corners, 12 triangles facing out
_CUBE_CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_CUBE_FACES = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                        [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.uint32)


def octree_mesh(octree) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices, faces)`` of the occupied cells of a ``coal.OcTree``: one cube per cell
    (8 vertices, 12 triangles), in the octree's frame."""
    boxes = np.asarray(octree.toBoxes(), dtype=float).reshape(-1, 6)
    boxes = boxes[boxes[:, 4] >= boxes[:, 5]]  # occupancy at least the occupancy threshold
    n = len(boxes)
    v = (boxes[:, None, 3:4] * _CUBE_CORNERS[None] + boxes[:, None, :3]).reshape(-1, 3)
    f = (_CUBE_FACES[None] + (8 * np.arange(n, dtype=np.uint32))[:, None, None]).reshape(-1, 3)
    return v, f


def geometry_mesh(geometry) -> tuple[np.ndarray, np.ndarray] | None:
    """``(vertices, faces)`` of one coal geometry, or ``None`` if its type is unknown."""
    kind = type(geometry).__name__
    if kind == "OcTree":
        return octree_mesh(geometry)
    if kind.startswith("BVHModel"):
        v = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
        f = np.array([[geometry.tri_indices(i)[k] for k in range(3)]
                      for i in range(geometry.num_tris)], dtype=np.uint32).reshape(-1, 3)
        return v, f
    if kind.startswith("Convex"):
        from scipy.spatial import ConvexHull

        pts = np.array(geometry.points(), dtype=float).reshape(-1, 3)
        hull = ConvexHull(pts)
        return pts, hull.simplices.astype(np.uint32)
    tc = _trimesh_creation()
    if kind == "Box":
        m = tc.box(extents=2 * np.asarray(geometry.halfSide, dtype=float))
    elif kind == "Sphere":
        m = tc.icosphere(subdivisions=3, radius=float(geometry.radius))
    elif kind == "Ellipsoid":
        m = tc.icosphere(subdivisions=3, radius=1.0)
        m.vertices = m.vertices * np.asarray(geometry.radii, dtype=float)
    elif kind == "Cylinder":
        m = tc.cylinder(radius=float(geometry.radius), height=2 * float(geometry.halfLength), sections=32)
    elif kind == "Capsule":
        m = tc.capsule(height=2 * float(geometry.halfLength), radius=float(geometry.radius))
    elif kind == "Cone":
        h = 2 * float(geometry.halfLength)
        m = tc.cone(radius=float(geometry.radius), height=h, sections=32)
        m.vertices = m.vertices - np.array([0.0, 0.0, h / 2])
    elif kind in ("Plane", "Halfspace"):
        n = np.asarray(geometry.n, dtype=float)
        m = tc.box(extents=(4.0, 4.0, 1e-3))
        R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), n).matrix()
        m.vertices = m.vertices @ R.T + float(geometry.d) * n
    else:
        return None
    return np.array(m.vertices, dtype=float), np.array(m.faces, dtype=np.uint32)


def display_meshes(geometry_model: pin.GeometryModel) -> list[DisplayMesh]:
    """One :class:`DisplayMesh` per displayable geometry object, in model order."""
    out = []
    for i, go in enumerate(geometry_model.geometryObjects):
        mesh = geometry_mesh(go.geometry)
        if mesh is None:
            log.info("geometry %s of type %s is not displayed", go.name, type(go.geometry).__name__)
            continue
        r, g, b, a = (float(x) for x in np.clip(np.asarray(go.meshColor, dtype=float), 0, 1))
        out.append(DisplayMesh(go.name, i, mesh[0], mesh[1], (r, g, b, a), type(go.geometry).__name__))
    return out
