"""The scenes of the peer benchmark: ur5-obstacles with 0, 5, 20 and 80 random boxes.

Runs with foliation (it uses its problem loading and its collision model). The boxes are
drawn from one seeded generator and accepted in order, so the 5-box scene is the first 5
boxes of the 20-box scene, which is the first 20 of the 80-box one. A box is accepted when,
grown by ``MARGIN`` on every side, it touches no robot geometry at the problem's initial
configuration nor at its goal: start and goal stay collision free, at least ``MARGIN``
away from every box. Each scene is written as a foliation problem file: the bundled
``ur5-obstacles.yaml`` with an ``obstacles:`` list (boxes ``box_00``, ``box_01``, ...), so
that every side of the benchmark reads the same file.

The world description that the peers without foliation need (roboplan) comes from the
collision model foliation builds from that file (:func:`environment_primitives`): every
fixed geometry of the environment, with its coal shape and its pose in the world, and the
pairs foliation checks.
"""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import yaml

from foliation.problems import load_problem, resolve_problem

BOX_COUNTS = (0, 5, 20, 80)
MARGIN = 0.03
"""Distance (m) every box keeps from the robot at the initial and goal configurations."""
SIDE = (0.04, 0.12)
"""Range (m) of each full side length of a box."""
RADIUS = (0.25, 0.85)
"""Range (m) of the distance of a box centre from the robot's base axis (z)."""
HEIGHT = (0.0, 1.0)
"""Range (m) of the height of a box centre."""
BASE = "ur5-obstacles"


def _robot_geometries(problem, q) -> list[tuple[coal.CollisionGeometry, coal.Transform3s]]:
    """The robot's collision geometries and their world poses at ``q``."""
    robot = problem.robot
    model, gm = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gm)
    pin.updateGeometryPlacements(model, data, gm, gdata, q)
    out = []
    for k, g in enumerate(gm.geometryObjects):
        if g.parentJoint == 0:  # the environment and the fixed base
            continue
        M = gdata.oMg[k]
        out.append((g.geometry, coal.Transform3s(M.rotation, M.translation)))
    return out


def random_boxes(n: int, seed: int = 0) -> list[dict]:
    """``n`` boxes as ``obstacles:`` entries, drawn in order from ``default_rng(seed)``."""
    problem = load_problem(resolve_problem(BASE)).build()
    robot_at = [_robot_geometries(problem, q) for q in (problem.q_init, *problem.q_goals)]
    rng = np.random.default_rng(seed)
    boxes: list[dict] = []
    request, result = coal.CollisionRequest(), coal.CollisionResult()
    while len(boxes) < n:
        size = rng.uniform(*SIDE, size=3)
        r, a = rng.uniform(*RADIUS), rng.uniform(0.0, 2 * np.pi)
        centre = np.array([r * np.cos(a), r * np.sin(a), rng.uniform(*HEIGHT)])
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)  # x, y, z, w: uniform rotation
        R = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
        grown = coal.Box(*(size + 2 * MARGIN))
        T = coal.Transform3s(R, centre)
        free = True
        for geoms in robot_at:
            for geom, M in geoms:
                result.clear()
                if coal.collide(grown, T, geom, M, request, result):
                    free = False
                    break
            if not free:
                break
        if free:
            boxes.append({"name": f"box_{len(boxes):02d}",
                          "box": [round(float(s), 4) for s in size],
                          "pose": [round(float(x), 4) for x in centre] + [float(x) for x in quat]})
    # rounding moved each side by at most 5e-5 m, far inside MARGIN
    return boxes


def scene_document(boxes: list[dict]) -> dict:
    """The bundled ur5-obstacles problem file with ``boxes`` added under ``obstacles:``."""
    doc = yaml.safe_load(resolve_problem(BASE).read_text())
    doc["name"] = f"{BASE}-{len(boxes)}"
    doc["description"] = (f"{doc['description'].strip()} Plus {len(boxes)} random boxes "
                          "(benchmarks/peers/scenes.py), at least "
                          f"{MARGIN:g} m from the robot at the initial and goal configurations.")
    doc["obstacles"] = boxes
    return doc


def write_scenes(folder: Path, counts=BOX_COUNTS, seed: int = 0) -> dict[int, Path]:
    """Write one problem file per box count into ``folder`` (0: the bundled file itself);
    return ``{count: path}``. The files are loaded back and their queries checked."""
    folder.mkdir(parents=True, exist_ok=True)
    boxes = random_boxes(max(counts), seed)
    out = {}
    for k in counts:
        if k == 0:
            out[k] = resolve_problem(BASE)
            continue
        p = folder / f"{BASE}-{k}.yaml"
        text = yaml.safe_dump(scene_document(boxes[:k]), sort_keys=False, default_flow_style=None,
                              width=100)
        if not p.exists() or p.read_text() != text:
            p.write_text(text)
        load_problem(p).build().check_queries()
        out[k] = p
    return out


def environment_primitives(problem) -> list[dict]:
    """Every environment geometry of ``problem`` (parent joint 0, not the robot's fixed
    base) as ``{name, shape, size, T}``: ``box`` full sides, ``cylinder`` [radius, length],
    ``sphere`` [radius]; ``T`` the 4x4 pose in the world."""
    robot = problem.robot
    gm = robot.collision_model
    obstacles = {o.name for o in robot.obstacles}
    environment = {s.name for s in robot.specs if s.kind == "environment"} | obstacles
    out = []
    for g in gm.geometryObjects:
        # by name: CompositeRobot.model_of_geometry follows the load order, which
        # pinocchio.appendModel does not keep (geometries are sorted by joint)
        if g.name.split("/", 1)[0] not in environment:
            continue
        shape = g.geometry
        if isinstance(shape, coal.Box):
            kind, size = "box", [float(2 * h) for h in shape.halfSide]
        elif isinstance(shape, coal.Cylinder):
            kind, size = "cylinder", [float(shape.radius), float(2 * shape.halfLength)]
        elif isinstance(shape, coal.Sphere):
            kind, size = "sphere", [float(shape.radius)]
        else:
            raise ValueError(f"environment geometry {g.name} is a {type(shape).__name__}: only boxes, "
                             "cylinders and spheres are passed to the peers")
        out.append({"name": g.name, "shape": kind, "size": size,
                    "T": g.placement.homogeneous.tolist()})
    return out


def checked_pairs(problem) -> list[tuple[str, str]]:
    """The collision pairs foliation checks, as (first, second) geometry names."""
    gm = problem.robot.collision_model
    return [(gm.geometryObjects[p.first].name, gm.geometryObjects[p.second].name)
            for p in gm.collisionPairs]
