"""The ``obstacles`` key of problem files: obstacles declared without a URDF file.

::

    obstacles:
      - {name: table, box: [1.0, 0.6, 0.05], pose: [0.5, 0, 0.3, 0, 0, 0, 1],
         contact_surfaces: [top]}
      - {name: ball, sphere: 0.1, pose: [0.4, 0.4, 0.6, 0, 0, 0, 1], color: [1, 0, 0, 1]}
      - {name: post, cylinder: [0.05, 0.8]}          # [radius, length], length along z
      - {name: bar, capsule: [0.03, 0.5], collision: false}     # shown only
      - {name: part, mesh: meshes/part.stl, scale: [0.001, 0.001, 0.001]}
      - {name: scan, point_cloud: scans/room.ply, resolution: 0.02}   # an octree
      - name: shelf
        box: [0.4, 0.3, 0.02]
        contact_surfaces:
          - {name: front, points: [[0.2, -0.15, 0.01], [0.2, 0.15, 0.01], [0.1, 0.15, 0.01]]}

Each entry has a ``name`` (unique among models and obstacles, no ``/``) and exactly one
shape key: ``box`` (full side lengths), ``sphere`` (radius), ``cylinder`` or ``capsule``
(``[radius, length]``), ``mesh`` (a file relative to the problem file or a
``package://`` URI, optional ``scale``) or ``point_cloud`` (PLY ascii or
binary_little_endian, PCD ascii, or ``.npy`` of shape (N, 3); ``resolution``, the side of
the octree cells in metres, is required). ``pose`` is ``[x, y, z, qx, qy, qz, qw]``
(default: identity); ``collision`` and ``visual`` (default true) choose the models it is in;
``color`` is ``[r, g, b, a]`` in [0, 1]. ``contact_surfaces`` are supports for the
constraint-graph factory, named ``NAME/SURFACE`` (``factory.environment_contacts:
[table/top]``): ``top`` (the face at +z of a box or a cylinder) or ``{name, points}``, a
convex polygon in the obstacle frame whose vertex order gives the outward normal.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from foliation.model.obstacles import ObstacleContact, ObstacleSpec
from foliation.problems.schema import Errors, Where
from foliation.problems.sections import ObstacleSection

__all__ = ["obstacle_document", "obstacle_specs"]


def obstacle_specs(sections: Sequence[ObstacleSection], model_names: Sequence[str], where: Where,
                   base: Path) -> tuple[ObstacleSpec, ...]:
    """The :class:`ObstacleSpec` of each ``obstacles`` entry (files are read when the
    robot is built).

    Raises:
        ProblemFileError: a name used twice (by a model or another obstacle), a contact
            polygon that is not convex or planar; every error, each at its key.
    """
    errors = Errors()
    out = []
    seen: dict[str, str] = {}
    for i, m in enumerate(model_names):
        seen.setdefault(m, f"models[{i}]")
    for i, o in enumerate(sections):
        w = where / i
        if o.name in seen:
            errors.found.append((w / "name").error(
                f"name {o.name!r} is already the name of {seen[o.name]}: model and obstacle names "
                "are unique"))
            continue
        seen[o.name] = f"obstacles[{i}]"
        contacts = []
        for k, s in enumerate(o.contact_surfaces):
            with errors.at(w / "contact_surfaces" / k):
                contacts.append(ObstacleContact(s) if isinstance(s, str) else
                                ObstacleContact(s.name, np.asarray(s.points, dtype=float)))
        shape = o.shape
        value = getattr(o, shape)
        size: tuple[float, ...] = () if shape in ("mesh", "point_cloud") else \
            (float(value),) if shape == "sphere" else tuple(value)
        with errors.at(w):
            out.append(ObstacleSpec(
                name=o.name, shape=shape, size=size,
                file=value if shape in ("mesh", "point_cloud") else None,
                scale=tuple(o.scale) if o.scale is not None else (1.0, 1.0, 1.0),  # type: ignore[arg-type]
                resolution=o.resolution, pose=tuple(o.pose) if o.pose is not None else
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
                collision=o.collision, visual=o.visual,
                color=tuple(o.color) if o.color is not None else None,  # type: ignore[arg-type]
                contacts=tuple(contacts), base=base))
    errors.raise_any()
    return tuple(out)


def obstacle_document(spec: ObstacleSpec, rel: Callable[[str], str]) -> dict[str, Any]:
    """The ``obstacles`` entry of an obstacle; ``rel`` rewrites its file for the document's
    folder."""
    d: dict[str, Any] = {"name": spec.name}
    if spec.shape == "sphere":
        d["sphere"] = spec.size[0]
    elif spec.shape in ("mesh", "point_cloud"):
        assert spec.file is not None
        d[spec.shape] = rel(spec.file)
    else:
        d[spec.shape] = list(spec.size)
    if spec.shape == "mesh" and spec.scale != (1.0, 1.0, 1.0):
        d["scale"] = list(spec.scale)
    if spec.resolution is not None:
        d["resolution"] = spec.resolution
    if spec.pose != (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0):
        d["pose"] = list(spec.pose)
    if not spec.collision:
        d["collision"] = False
    if not spec.visual:
        d["visual"] = False
    if spec.color is not None:
        d["color"] = list(spec.color)
    if spec.contacts:
        d["contact_surfaces"] = [c.name if c.points is None else
                                 {"name": c.name, "points": np.asarray(c.points).tolist()}
                                 for c in spec.contacts]
    return d
