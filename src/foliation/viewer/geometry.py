"""Triangle meshes of pinocchio geometry objects, for display.

Every geometry object of a :class:`pinocchio.GeometryModel` becomes a triangle mesh in its
own frame: meshes (coal BVH models, as pinocchio loaded them, scale applied) as they are,
convex shapes through their hull, and primitives (box, sphere, cylinder, capsule, cone,
ellipsoid) tessellated with ``trimesh.creation``, octrees (point-cloud obstacles) as the
cubes of their occupied cells in one mesh. Planes and half-spaces are shown as a large
thin box. Unknown geometry types are skipped with a log message.

Colours: a geometry object whose colour was given (a URDF ``<material>``, which pinocchio
marks with ``overrideMaterial``, or a colour other than pinocchio's default grey, as a
problem file's obstacle ``color``) is drawn in that colour. Otherwise the materials of its
mesh file are used: a COLLADA (``.dae``) file's per-material diffuse colours are read (the
triangles of the file, checked against the mesh pinocchio loaded, carry them as
:attr:`DisplayMesh.face_colors`). What has no colour of its own at all keeps pinocchio's
default, and :attr:`DisplayMesh.color_source` says so (the viewer then colours it by the
kind of model it belongs to).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from foliation.errors import MissingExtraError

__all__ = ["DisplayMesh", "display_meshes", "geometry_mesh", "octree_mesh", "read_dae_mesh",
           "PINOCCHIO_DEFAULT_COLOR"]

PINOCCHIO_DEFAULT_COLOR = (0.9, 0.9, 0.9, 1.0)
"""The ``meshColor`` pinocchio gives a geometry object without a material."""

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class DisplayMesh:
    """A geometry object as a triangle mesh.

    Attributes:
        name: geometry object name (``ur5/forearm_link_0``).
        index: index in the geometry model.
        vertices: shape ``(n, 3)``, metres, in the geometry's frame.
        faces: shape ``(m, 3)``, vertex indices.
        color: RGBA in [0, 1]: the geometry's colour (with face colours: the colour of
            most of the surface).
        kind: coal class name (``Box``, ``BVHModelOBBRSS``, ...).
        face_colors: RGBA in [0, 1] per face, shape ``(m, 4)``, when the mesh file has
            several materials; else ``None`` (every face has :attr:`color`).
        color_source: ``"material"`` (given with the geometry: URDF material, problem
            file), ``"file"`` (the mesh file's materials) or ``"default"`` (none given).
    """

    name: str
    index: int
    vertices: np.ndarray
    faces: np.ndarray
    color: tuple[float, float, float, float]
    kind: str
    face_colors: np.ndarray | None = None
    color_source: str = "default"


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


# -- COLLADA materials -------------------------------------------------------------------

def _tag(e) -> str:
    return e.tag.rsplit("}", 1)[-1]


def _children(e, name: str) -> list:
    return [c for c in e if _tag(c) == name]


def _find(e, name: str):
    return next((c for c in e.iter() if _tag(c) == name), None)


def _effect_colors(root) -> dict[str, tuple[float, float, float, float]]:
    """Material id -> diffuse RGBA (a texture or no diffuse colour: pinocchio's grey; the
    file's transparency, whose convention varies between exporters, is not used)."""
    effects = {}
    for eff in root.iter():
        if _tag(eff) != "effect":
            continue
        diffuse = _find(eff, "diffuse")
        col = _find(diffuse, "color") if diffuse is not None else None
        rgba = PINOCCHIO_DEFAULT_COLOR
        if col is not None and col.text:
            v = [float(np.clip(float(x), 0, 1)) for x in col.text.split()] + [1.0] * 4
            rgba = (v[0], v[1], v[2], v[3])
        effects[eff.get("id", "")] = rgba
    out = {}
    for mat in root.iter():
        if _tag(mat) == "material":
            inst = _find(mat, "instance_effect")
            url = inst.get("url", "").lstrip("#") if inst is not None else ""
            out[mat.get("id", "")] = effects.get(url, PINOCCHIO_DEFAULT_COLOR)
    return out


def _primitive_triangles(prim) -> tuple[str, np.ndarray] | None:
    """``(vertices source id, triangle vertex indices (k, 3))`` of a ``<triangles>`` or
    ``<polylist>`` element (polygons as fans)."""
    inputs = _children(prim, "input")
    stride = 1 + max(int(i.get("offset", 0)) for i in inputs)
    vin = next((i for i in inputs if i.get("semantic") == "VERTEX"), None)
    p = _find(prim, "p")
    if vin is None or p is None or not p.text:
        return None
    idx = np.array(p.text.split(), dtype=np.int64).reshape(-1, stride)[:, int(vin.get("offset", 0))]
    if _tag(prim) == "triangles":
        return vin.get("source", "").lstrip("#"), idx.reshape(-1, 3)
    vcount = np.array((_find(prim, "vcount").text or "").split(), dtype=np.int64)
    tris: list[tuple[int, int, int]] = []
    start = 0
    for n in vcount:
        tris.extend((idx[start], idx[start + k], idx[start + k + 1]) for k in range(1, n - 1))
        start += n
    return vin.get("source", "").lstrip("#"), np.array(tris, dtype=np.int64).reshape(-1, 3)


def _geometry_parts(geom) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """``(vertices, faces, material symbol)`` of each primitive of a ``<geometry>``."""
    mesh = _find(geom, "mesh")
    if mesh is None:
        return []
    arrays = {}
    for src in _children(mesh, "source"):
        fa = _find(src, "float_array")
        if fa is not None and fa.text:
            arrays[src.get("id", "")] = np.array(fa.text.split(), dtype=float).reshape(-1, 3)
    verts: dict[str, np.ndarray | None] = {}
    for v in _children(mesh, "vertices"):
        pos = next((i for i in _children(v, "input") if i.get("semantic") == "POSITION"), None)
        if pos is not None:
            verts[v.get("id", "")] = arrays.get(pos.get("source", "").lstrip("#"))
    out = []
    for prim in mesh:
        if _tag(prim) not in ("triangles", "polylist"):
            continue
        tri = _primitive_triangles(prim)
        positions = verts.get(tri[0]) if tri is not None else None
        if tri is None or positions is None:
            continue
        out.append((positions, tri[1], prim.get("material", "")))
    return out


def _node_matrix(node) -> np.ndarray:
    M = np.eye(4)
    for t in node:
        kind, v = _tag(t), np.array((t.text or "").split(), dtype=float)
        if kind == "matrix" and v.size == 16:
            M = M @ v.reshape(4, 4)
        elif kind == "translate" and v.size == 3:
            T = np.eye(4)
            T[:3, 3] = v
            M = M @ T
        elif kind == "scale" and v.size == 3:
            M = M @ np.diag([*v, 1.0])
        elif kind == "rotate" and v.size == 4:
            T = np.eye(4)
            axis = v[:3] / (np.linalg.norm(v[:3]) or 1.0)
            T[:3, :3] = pin.AngleAxis(np.deg2rad(v[3]), axis).matrix()
            M = M @ T
    return M


def read_dae_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The triangles of a COLLADA file with their material colours.

    Every ``<instance_geometry>`` of the visual scene, placed by its nodes' transforms,
    in the file's unit (``<unit meter>``) converted to metres; each triangle coloured with
    the diffuse colour of the material bound to it.

    Returns:
        ``(vertices (n, 3), faces (m, 3), face colours RGBA (m, 4))``, or ``None`` when
        the file cannot be read or has no triangles.
    """
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        log.info("mesh file %s: materials not read: %s", path, exc)
        return None
    unit = _find(root, "unit")
    meter = float(unit.get("meter", 1.0)) if unit is not None else 1.0
    colors = _effect_colors(root)
    geoms = {g.get("id", ""): g for g in root.iter() if _tag(g) == "geometry"}
    V, F, C, n = [], [], [], 0

    def visit(node, M):
        nonlocal n
        M = M @ _node_matrix(node)
        for inst in _children(node, "instance_geometry"):
            g = geoms.get(inst.get("url", "").lstrip("#"))
            if g is None:
                continue
            bind = {im.get("symbol", ""): im.get("target", "").lstrip("#")
                    for im in inst.iter() if _tag(im) == "instance_material"}
            for v, f, symbol in _geometry_parts(g):
                V.append(v @ M[:3, :3].T + M[:3, 3])
                F.append(f + n)
                rgba = colors.get(bind.get(symbol, symbol), PINOCCHIO_DEFAULT_COLOR)
                C.append(np.tile(rgba, (len(f), 1)))
                n += len(v)
        for child in _children(node, "node"):
            visit(child, M)

    for scene in root.iter():
        if _tag(scene) == "visual_scene":
            for node in _children(scene, "node"):
                visit(node, np.eye(4))
    if not F:
        return None
    return np.vstack(V) * meter, np.vstack(F).astype(np.uint32), np.vstack(C)


def _file_colors(go, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The mesh file's triangles and face colours, scaled as pinocchio scaled them, when it
    is a COLLADA file with materials whose triangles span the same box as ``vertices`` (the
    mesh pinocchio loaded); else ``None``."""
    path = str(getattr(go, "meshPath", ""))
    if not path.lower().endswith(".dae") or not Path(path).is_file():
        return None
    read = read_dae_mesh(path)
    if read is None:
        return None
    v, f, c = read
    v = v * np.asarray(go.meshScale, dtype=float)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    tol = 1e-3 * max(float(np.max(hi - lo)), 1e-6)
    if not (np.allclose(v.min(axis=0), lo, atol=tol) and np.allclose(v.max(axis=0), hi, atol=tol)):
        log.info("mesh file %s: its triangles do not span the loaded mesh; materials not used", path)
        return None
    return v, f, c


def _dominant(face_colors: np.ndarray, vertices: np.ndarray, faces: np.ndarray
              ) -> tuple[float, float, float, float]:
    """The face colour covering most of the area."""
    a = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]), axis=1)
    keys, inv = np.unique(face_colors, axis=0, return_inverse=True)
    best = keys[int(np.argmax(np.bincount(inv.reshape(-1), weights=area)))]
    return (float(best[0]), float(best[1]), float(best[2]), float(best[3]))


def display_meshes(geometry_model: pin.GeometryModel) -> list[DisplayMesh]:
    """One :class:`DisplayMesh` per displayable geometry object, in model order."""
    out = []
    for i, go in enumerate(geometry_model.geometryObjects):
        kind = type(go.geometry).__name__
        c = np.clip(np.asarray(go.meshColor, dtype=float), 0, 1)
        rgba = (float(c[0]), float(c[1]), float(c[2]), float(c[3]))
        given = bool(go.overrideMaterial) or not np.allclose(rgba, PINOCCHIO_DEFAULT_COLOR, atol=1e-6)
        if not given and kind.startswith("BVHModel"):
            file = _file_colors(go, np.array(go.geometry.vertices(), dtype=float).reshape(-1, 3))
            if file is not None:
                v, f, c = file
                out.append(DisplayMesh(go.name, i, v, f, _dominant(c, v, f), kind,
                                       c if len(np.unique(c, axis=0)) > 1 else None, "file"))
                continue
        mesh = geometry_mesh(go.geometry)
        if mesh is None:
            log.info("geometry %s of type %s is not displayed", go.name, kind)
            continue
        out.append(DisplayMesh(go.name, i, mesh[0], mesh[1], rgba, kind, None,
                               "material" if given else "default"))
    return out
