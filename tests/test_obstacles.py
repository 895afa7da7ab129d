"""Obstacles declared in problem files: primitives, meshes and point clouds (octrees).

The problem file of ``tests/data/obstacles/ur5-shapes.yaml`` puts a box, a sphere, a
cylinder, a capsule, a point cloud and a mesh around a UR5. Soundness of certified
validation on the new shape pairs is checked against an oracle independent of coal's
octree code: the occupied cells of the octree as separate boxes (``OcTree.toBoxes``), and
exact distances of primitive pairs.
"""

from __future__ import annotations

import json
import shutil
import socket
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yaml

from foliation.cli.main import main
from foliation.collision import CollisionChecker
from foliation.configuration import ConfigurationSpace
from foliation.errors import ModelError, ProblemFileError
from foliation.model import CompositeRobot, ModelSpec
from foliation.model.obstacles import OBSTACLE_SHAPES, ObstacleContact, ObstacleSpec
from foliation.model.point_cloud import read_point_cloud
from foliation.paths import StraightPath
from foliation.problems import dump_problem, load_problem
from foliation.problems.sections import OBSTACLE_SHAPE_NAMES
from foliation.validation import CertifiedValidator
from foliation.validation.validators import LOWER_BOUND_TOLERANCE

DATA = Path(__file__).parent / "data" / "obstacles"
SHAPES = DATA / "ur5-shapes.yaml"
UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_joint_limited_robot.urdf"
UR5_SRDF = "package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf"


@pytest.fixture(scope="module")
def shapes():
    return load_problem(SHAPES).build()


def test_shape_names_agree_between_the_file_layer_and_the_model():
    assert OBSTACLE_SHAPE_NAMES == OBSTACLE_SHAPES


# -- the problem file ----------------------------------------------------------------------
def test_every_shape_is_loaded_on_the_world(shapes):
    robot = shapes.robot
    names = {o.name: o.shape for o in robot.obstacles}
    assert names == {"table": "box", "ball": "sphere", "post": "cylinder", "bar": "capsule",
                     "scan": "point_cloud", "pyramid": "mesh"}
    gm = robot.collision_model
    kinds = {"box": coal.Box, "sphere": coal.Sphere, "cylinder": coal.Cylinder,
             "capsule": coal.Capsule, "point_cloud": coal.OcTree, "mesh": coal.BVHModelBase}
    for o in robot.obstacles:
        g = gm.getGeometryId(o.geometry_name)
        go = gm.geometryObjects[g]
        assert go.parentJoint == 0 and go.parentFrame == 0
        assert isinstance(go.geometry, kinds[o.shape]), o.name
        assert robot.model_of_geometry(g) == o.name
        np.testing.assert_allclose(go.placement.translation, o.pose[:3])
    ball = gm.geometryObjects[gm.getGeometryId("ball/sphere")].geometry
    assert ball.radius == pytest.approx(0.08)
    post = gm.geometryObjects[gm.getGeometryId("post/cylinder")].geometry
    assert (post.radius, 2 * post.halfLength) == pytest.approx((0.04, 0.6))
    pyramid = gm.geometryObjects[gm.getGeometryId("pyramid/mesh")].geometry
    assert np.max(np.asarray(pyramid.vertices())[:, 2]) == pytest.approx(0.15 * 1.5)
    # every obstacle pairs with every moving geometry, never with another obstacle or the base
    moving = [i for i, go in enumerate(gm.geometryObjects) if go.parentJoint != 0]
    for o in robot.obstacles:
        partners = {p.first if p.second == o.geometry_name else p.second
                    for p in robot.collision_pairs if o.geometry_name in (p.first, p.second)}
        assert partners == {gm.geometryObjects[i].name for i in moving}, o.name


def test_problem_file_solves_and_the_path_passes_check(tmp_path, capsys):
    out = tmp_path / "path.json"
    assert main(["solve", str(SHAPES), "--seed", "0", "-o", str(out), "-q"]) == 0
    doc = json.loads(out.read_text())
    assert doc["solved"] is True
    assert main(["check", str(SHAPES), str(out)]) == 0
    assert "certified collision free" in capsys.readouterr().out


def test_the_straight_path_is_blocked_by_the_point_cloud(shapes):
    res = shapes.validator.validate(StraightPath(shapes.space, shapes.q_init, shapes.q_goals[0]))
    assert not res.valid and "scan/point_cloud" in res.failure.message


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_viewer_scene_shows_every_obstacle(shapes):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    pytest.importorskip("trimesh", reason="primitives are tessellated by trimesh (extra viewer)")
    from foliation.viewer import Viewer, display_meshes

    meshes = {m.name: m for m in display_meshes(shapes.robot.visual_model)}
    for o in shapes.robot.obstacles:
        m = meshes[o.geometry_name]
        assert len(m.faces) > 0 and np.all(np.isfinite(m.vertices))
    cells = meshes["scan/point_cloud"]
    assert cells.kind == "OcTree" and len(cells.vertices) == 8 * len(cells.faces) // 12
    assert meshes["ball/sphere"].color == pytest.approx((0.9, 0.2, 0.2, 1.0))
    with Viewer(shapes.robot, shapes.space, port=_free_port()) as v:
        shown = v.shown_geometries
        for o in shapes.robot.obstacles:
            assert o.geometry_name in shown["visual"] and o.geometry_name in shown["collision"]


def test_visual_only_and_collision_only_obstacles():
    robot = CompositeRobot.build([ModelSpec("ur5", UR5, UR5_SRDF)], obstacles=[
        ObstacleSpec("ghost", "sphere", (0.1,), collision=False),
        ObstacleSpec("glass", "box", (0.1, 0.1, 0.1), visual=False)])
    col = [g.name for g in robot.collision_model.geometryObjects]
    vis = [g.name for g in robot.visual_model.geometryObjects]
    assert "ghost/sphere" in vis and "ghost/sphere" not in col
    assert "glass/box" in col and "glass/box" not in vis
    assert robot.model_of_geometry(col.index("glass/box")) == "glass"


# -- each shape collides -------------------------------------------------------------------
def test_each_shape_collides_with_the_arm_inside_it(tmp_path):
    """Each obstacle centred on a different link of the arm: every one is reported."""
    base = CompositeRobot.build([ModelSpec("ur5", UR5, UR5_SRDF)])
    q = np.array([0.3, -1.2, 1.4, -0.5, 1.2, 0.4])
    data = base.model.createData()
    pin.framesForwardKinematics(base.model, data, q)

    def at(link):
        t = data.oMf[base.model.getFrameId(f"ur5/{link}")].translation
        return (*[float(x) for x in t], 0.0, 0.0, 0.0, 1.0)

    rng = np.random.default_rng(3)
    np.save(tmp_path / "cloud.npy", np.array(at("wrist_3_link")[:3]) + rng.normal(0, 0.02, (200, 3)))
    shutil.copy(DATA / "pyramid.stl", tmp_path / "pyramid.stl")
    obstacles = [ObstacleSpec("box", "box", (0.08, 0.08, 0.08), pose=at("upper_arm_link")),
                 ObstacleSpec("sphere", "sphere", (0.04,), pose=at("forearm_link")),
                 ObstacleSpec("cylinder", "cylinder", (0.03, 0.1), pose=at("wrist_1_link")),
                 ObstacleSpec("capsule", "capsule", (0.03, 0.1), pose=at("wrist_2_link")),
                 ObstacleSpec("cloud", "point_cloud", file="cloud.npy", resolution=0.01, base=tmp_path),
                 ObstacleSpec("mesh", "mesh", file="pyramid.stl", scale=(0.5, 0.5, 0.5),
                              pose=at("ee_link"), base=tmp_path)]
    robot = CompositeRobot.build([ModelSpec("ur5", UR5, UR5_SRDF)], obstacles=obstacles)
    checker = CollisionChecker(robot)
    reports = checker.all_collisions(q)
    hit = {r.pair.second.split("/")[0]: r for r in reports if r.pair.second.split("/")[0] in
           {o.name for o in obstacles}}
    assert set(hit) == {o.name for o in obstacles}, [str(r) for r in reports]
    shape_of = {o.name: o.shape for o in obstacles}
    for name, r in hit.items():
        assert r.pair.first.startswith("ur5/") and r.pair.second == f"{name}/{shape_of[name]}"
        assert f"collision between {r.pair.first} and {r.pair.second}" == str(r)
    # away from them the arm is free of every obstacle
    q_far = np.array([3.0, -1.57, -1.8, 0.0, 0.8, 0.0])
    assert not [r for r in checker.all_collisions(q_far) if not r.pair.second.startswith("ur5/")]


# -- refusals ------------------------------------------------------------------------------
def _problem(tmp_path, obstacles, models_extra=()) -> Path:
    doc = yaml.safe_load(SHAPES.read_text())
    doc["obstacles"] = obstacles
    doc["models"] += list(models_extra)
    shutil.copy(DATA / "scan.npy", tmp_path / "scan.npy")
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


BALL = {"name": "ball", "sphere": 0.1}
REFUSALS = {
    "two shape keys": ({"name": "a", "box": [1, 1, 1], "sphere": 0.1},
                       r"obstacles\[1\]\.sphere: expected exactly one shape key, got box and sphere"),
    "no shape key": ({"name": "a", "pose": [0, 0, 0, 0, 0, 0, 1]},
                     r"obstacles\[1\]: expected exactly one shape key among box, sphere, cylinder"),
    "negative size": ({"name": "a", "box": [1, -1, 1]},
                      r"obstacles\[1\]\.box: expected 3 positive numbers \[sx, sy, sz\]"
                      r".*got \[1.0, -1.0, 1.0\]"),
    "negative radius": ({"name": "a", "sphere": -0.1}, r"obstacles\[1\]\.sphere: expected a number > 0"),
    "short cylinder": ({"name": "a", "cylinder": [0.1]},
                       r"obstacles\[1\]\.cylinder: expected 2 positive numbers \[radius, length\]"),
    "bad resolution": ({"name": "a", "point_cloud": "scan.npy", "resolution": 0},
                       r"obstacles\[1\]\.resolution: expected a number > 0, got 0"),
    "missing resolution": ({"name": "a", "point_cloud": "scan.npy"},
                           r"obstacles\[1\]: a point_cloud needs `resolution`"),
    "resolution of a box": ({"name": "a", "box": [1, 1, 1], "resolution": 0.1},
                            r"obstacles\[1\]\.resolution: resolution is a setting of a point_cloud"),
    "unknown surface": ({"name": "a", "box": [1, 1, 1], "contact_surfaces": ["tpo"]},
                        r"obstacles\[1\]\.contact_surfaces\[0\]: unknown contact surface 'tpo' "
                        r"\(did you mean 'top'\?\)"),
    "top on a sphere": ({"name": "a", "sphere": 0.1, "contact_surfaces": ["top"]},
                        r"obstacles\[1\]\.contact_surfaces\[0\]: a sphere has no 'top' surface"),
    "surface twice": ({"name": "a", "box": [1, 1, 1], "contact_surfaces": [
        "top", {"name": "top", "points": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}]},
        r"obstacles\[1\]\.contact_surfaces\[1\]\.name: contact surface 'top' declared twice"),
    "non-convex surface": ({"name": "a", "box": [1, 1, 1], "contact_surfaces": [
        {"name": "s", "points": [[0, 0, 0], [1, 0, 0], [0.2, 0.2, 0], [0, 1, 0]]}]},
        r"obstacles\[1\]\.contact_surfaces\[0\]: contact surface 's': the polygon is not convex"),
    "slash in name": ({"name": "a/b", "sphere": 0.1}, r"obstacles\[1\]\.name: expected a name without '/'"),
    "neither collision nor visual": ({"name": "a", "sphere": 0.1, "collision": False, "visual": False},
                                     r"obstacles\[1\]\.visual: collision and visual are both false"),
    "bad color": ({"name": "a", "sphere": 0.1, "color": [1, 0, 0, 2]},
                  r"obstacles\[1\]\.color\[3\]: expected a probability in \[0, 1\], got 2"),
    "unknown key": ({"name": "a", "sphere": 0.1, "radius": 1}, r"obstacles\[1\]: unknown key 'radius'"),
    "duplicate obstacle name": ({"name": "ball", "sphere": 0.2},
                                r"obstacles\[1\]\.name: name 'ball' is already the name of obstacles\[0\]"),
    "duplicate name with a model": ({"name": "ur5", "sphere": 0.2},
                                    r"obstacles\[1\]\.name: name 'ur5' is already the name of models\[0\]"),
}


@pytest.mark.parametrize("case", list(REFUSALS))
def test_bad_obstacles_are_refused_naming_the_file_and_key(tmp_path, case):
    entry, match = REFUSALS[case]
    p = _problem(tmp_path, [BALL, entry])
    with pytest.raises(ProblemFileError, match=match) as info:
        load_problem(p)
    assert str(p.resolve()) in str(info.value)


@pytest.mark.parametrize("entry, match", [
    ({"name": "scan", "point_cloud": "nothing.npy", "resolution": 0.02},
     r"obstacles\[1\]\.point_cloud: point cloud file of obstacle 'scan' 'nothing.npy' not found"),
    ({"name": "part", "mesh": "nothing.stl"},
     r"obstacles\[1\]\.mesh: mesh file of obstacle 'part' 'nothing.stl' not found"),
    ({"name": "scan", "point_cloud": "p.yaml", "resolution": 0.02},
     r"obstacles\[1\]\.point_cloud: .*p.yaml: unknown point cloud format '.yaml'"),
])
def test_missing_or_unreadable_files_are_refused_when_building(tmp_path, entry, match, capsys):
    p = _problem(tmp_path, [BALL, entry])
    spec = load_problem(p)
    with pytest.raises(ProblemFileError, match=match):
        spec.build()
    assert main(["solve", str(p), "-q", "-o", str(tmp_path / "out.json")]) == 2
    err = capsys.readouterr().err
    assert "obstacles[1]" in err and "Traceback" not in err


# -- point cloud files ---------------------------------------------------------------------
CLOUD = np.array([[0.0, 0.1, 0.2], [1.0, -1.5, 2.25], [-0.5, 0.0, 3.0]])


def _ply_ascii(path: Path, pts) -> None:
    rows = "\n".join(f"{x} {y} {z} 255 0 0" for x, y, z in pts)
    path.write_text("ply\nformat ascii 1.0\ncomment made by a test\nelement vertex "
                    f"{len(pts)}\nproperty float x\nproperty float y\nproperty float z\n"
                    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                    f"element face 0\nproperty list uchar int vertex_indices\nend_header\n{rows}\n")


def _ply_binary(path: Path, pts) -> None:
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\nproperty double x\n"
            "property float intensity\nproperty double y\nproperty double z\nend_header\n").encode()
    dt = np.dtype([("x", "<f8"), ("i", "<f4"), ("y", "<f8"), ("z", "<f8")])
    arr = np.zeros(len(pts), dtype=dt)
    arr["x"], arr["y"], arr["z"], arr["i"] = pts[:, 0], pts[:, 1], pts[:, 2], 7.0
    path.write_bytes(head + arr.tobytes())


def _pcd(path: Path, pts) -> None:
    rows = "\n".join(f"{x} {y} {z} 0.5" for x, y, z in pts)
    path.write_text("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\n"
                    "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
                    f"WIDTH {len(pts)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(pts)}\n"
                    f"DATA ascii\n{rows}\n")


@pytest.mark.parametrize("name, write", [
    ("c.ply", _ply_ascii), ("b.ply", _ply_binary), ("c.pcd", _pcd),
    ("c.npy", lambda p, pts: np.save(p, pts))])
def test_point_cloud_formats(tmp_path, name, write):
    write(tmp_path / name, CLOUD)
    np.testing.assert_allclose(read_point_cloud(tmp_path / name), CLOUD, rtol=1e-6)


def test_bad_point_clouds_are_refused(tmp_path, monkeypatch):
    np.save(tmp_path / "empty.npy", np.zeros((0, 3)))
    np.save(tmp_path / "nan.npy", np.array([[0.0, 0.0, 0.0], [np.nan, 0, 0]]))
    np.save(tmp_path / "flat.npy", np.zeros((4, 2)))
    _ply_ascii(tmp_path / "short.ply", CLOUD)
    (tmp_path / "short.ply").write_text((tmp_path / "short.ply").read_text().replace(
        "element vertex 3", "element vertex 5"))
    for f, match in [("empty.npy", "has no point"), ("nan.npy", "point 1 of the cloud is not finite"),
                     ("flat.npy", r"shape \(N, 3\)"), ("short.ply", "expected 5 vertex rows")]:
        with pytest.raises(ModelError, match=match) as info:
            read_point_cloud(tmp_path / f)
        assert f in str(info.value)
    # an octree drops points beyond 2^15 cells from its origin: such a cloud is refused
    np.save(tmp_path / "far.npy", np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [40.0, 0.0, 0.0]]))
    for resolution, ok in ((0.01, True), (0.001, False)):
        spec = ObstacleSpec("far", "point_cloud", file="far.npy", resolution=resolution, base=tmp_path)
        if ok:
            robot = CompositeRobot.build([ModelSpec("ur5", UR5, UR5_SRDF)], obstacles=[spec])
            tree = robot.collision_model.geometryObjects[-1].geometry
            assert len(tree.toBoxes()) == 3
        else:
            with pytest.raises(ModelError, match=r"far.npy: point 2 .* beyond the octree's reach") as info:
                CompositeRobot.build([ModelSpec("ur5", UR5, UR5_SRDF)], obstacles=[spec])
            assert info.value.model == "far"
    import foliation.model.point_cloud as pc

    monkeypatch.setattr(pc, "MAX_POINTS", 2)
    np.save(tmp_path / "big.npy", CLOUD)
    with pytest.raises(ModelError, match="has 3 points; at most 2"):
        read_point_cloud(tmp_path / "big.npy")


# -- round trip ----------------------------------------------------------------------------
def test_round_trip(tmp_path):
    spec = load_problem(SHAPES)
    dump_problem(spec, tmp_path / "one.yaml")
    one = load_problem(tmp_path / "one.yaml")
    for a, b in zip(spec.obstacles, one.obstacles, strict=True):
        if a.file is not None:  # rewritten for the new folder, the same file
            assert (spec.base / a.file).resolve() == (one.base / b.file).resolve()
            b = type(b)(**{**{k: getattr(b, k) for k in b.__dataclass_fields__}, "file": a.file})
        assert a == b
    dump_problem(one, tmp_path / "two.yaml")
    two = load_problem(tmp_path / "two.yaml")
    assert (tmp_path / "one.yaml").read_text() == (tmp_path / "two.yaml").read_text()
    assert two.obstacles == one.obstacles
    explicit = ObstacleSpec("shelf", "box", (0.4, 0.3, 0.02), pose=(0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0),
                            color=(0.1, 0.2, 0.3, 0.5), collision=False, contacts=(
                                ObstacleContact("top"),
                                ObstacleContact("lip", [[0.2, -0.15, 0.01], [0.2, 0.15, 0.01],
                                                        [0.1, 0.0, 0.01]])))
    three = type(one)(**{**{k: getattr(one, k) for k in one.__dataclass_fields__},
                         "obstacles": (*one.obstacles, explicit)})
    dump_problem(three, tmp_path / "three.yaml")
    assert load_problem(tmp_path / "three.yaml").obstacles == three.obstacles


# -- the factory ---------------------------------------------------------------------------
def test_factory_places_an_object_on_a_box_top():
    problem = load_problem(DATA / "ball-on-box.yaml").build()
    names = {c.name for s in problem.graph.states for c in s.constraints}
    assert "pokeball/bottom on floor/top" in names
    from foliation.model.semantics import robot_semantics

    top = robot_semantics(problem.robot).contact("floor/top")
    assert top.link == "universe" and top.model == "floor"
    np.testing.assert_allclose(top.normal(), [0, 0, 1])
    np.testing.assert_allclose(top.points[:, 2], 0.0, atol=1e-12)
    assert problem.graph.state("free") is not None


def test_cylinder_top_is_a_polygon_inscribed_in_its_disc():
    o = ObstacleSpec("post", "cylinder", (0.05, 0.6), pose=(1.0, 0, 0, 0, 0, 0, 1),
                     contacts=(ObstacleContact("top"),))
    (name, pts), = o.world_contacts()
    assert name == "post/top" and len(pts) == 16
    np.testing.assert_allclose(np.linalg.norm(pts[:, :2] - [1.0, 0], axis=1), 0.05)
    np.testing.assert_allclose(pts[:, 2], 0.3)
    from foliation.model.semantics import obstacle_semantics

    np.testing.assert_allclose(obstacle_semantics([o]).contact("post/top").normal(), [0, 0, 1])


# -- soundness -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def near_shapes(tmp_path_factory):
    """A UR5 among one obstacle of each kind, all within its reach."""
    folder = tmp_path_factory.mktemp("near")
    rng = np.random.default_rng(11)
    np.save(folder / "cloud.npy", rng.normal([0.35, 0.35, 0.35], 0.05, (400, 3)))
    shutil.copy(DATA / "pyramid.stl", folder / "pyramid.stl")
    quat = [float(x) for x in pin.SE3ToXYZQUAT(pin.SE3(pin.rpy.rpyToMatrix(0.3, 0.2, 0.1), np.zeros(3)))[3:]]
    obstacles = [ObstacleSpec("box", "box", (0.15, 0.1, 0.2), pose=(-0.4, 0.3, 0.3, *quat)),
                 ObstacleSpec("sphere", "sphere", (0.08,), pose=(0.0, -0.45, 0.45, 0, 0, 0, 1)),
                 ObstacleSpec("cylinder", "cylinder", (0.05, 0.3), pose=(-0.4, -0.3, 0.3, *quat)),
                 ObstacleSpec("capsule", "capsule", (0.04, 0.3), pose=(0.4, -0.3, 0.5, *quat)),
                 ObstacleSpec("cloud", "point_cloud", file="cloud.npy", resolution=0.03, base=folder),
                 ObstacleSpec("mesh", "mesh", file="pyramid.stl", pose=(0.0, 0.45, 0.5, *quat), base=folder)]
    robot = CompositeRobot.build([ModelSpec("ur5", UR5, UR5_SRDF)], obstacles=obstacles)
    return robot, ConfigurationSpace(robot.model)


def _cells(octree) -> list[tuple[coal.Box, np.ndarray, float]]:
    boxes = np.asarray(octree.toBoxes())
    return [(coal.Box(b[3], b[3], b[3]), b[:3], b[3]) for b in boxes if b[4] >= b[5]]


class ExactDistance:
    """Exact distance of an obstacle pair, without coal's octree code: an octree is the
    union of its occupied cells, each a box."""

    def __init__(self, robot):
        self.gm = robot.collision_model
        self.cells = {}
        for i, go in enumerate(self.gm.geometryObjects):
            if isinstance(go.geometry, coal.OcTree):
                self.cells[i] = _cells(go.geometry)
        self.req = coal.DistanceRequest()

    def __call__(self, gdata, a: int, b: int) -> float:
        ga, gb = self.gm.geometryObjects[a].geometry, self.gm.geometryObjects[b].geometry
        Ta, Tb = coal.Transform3s(gdata.oMg[a]), coal.Transform3s(gdata.oMg[b])
        if b not in self.cells:
            return coal.distance(ga, Ta, gb, Tb, self.req, coal.DistanceResult())
        ga.computeLocalAABB()
        centre, radius = Ta.transform(np.asarray(ga.aabb_center)), ga.aabb_radius
        M = gdata.oMg[b]
        cells = self.cells[b]
        centres = np.array([c for _, c, _ in cells]) @ np.array(M.rotation).T + np.array(M.translation)
        sides = np.array([s for _, _, s in cells])
        reach = np.linalg.norm(centres - centre, axis=1) - np.sqrt(3) / 2 * sides - radius
        best = np.inf
        for k in np.argsort(reach):
            if reach[k] > best:
                break
            box = coal.Transform3s(np.array(M.rotation), centres[k])
            best = min(best, coal.distance(ga, Ta, cells[k][0], box, self.req, coal.DistanceResult()))
        return best


def _near_configurations(space, checker, rng, n):
    """Configurations with some obstacle within 10 cm, half of them in collision."""
    out = []
    while len(out) < n:
        q = space.random(rng)
        _, lb = checker.distance_lower_bounds(q)
        if lb.size == 0 or np.min(lb) < 0.1:
            out.append(q)
    return out


def test_lower_bounds_are_below_the_exact_distances_for_every_shape_kind(near_shapes):
    robot, space = near_shapes
    checker = CollisionChecker(robot)
    exact = ExactDistance(robot)
    gm = robot.collision_model
    obstacle_pairs = [k for k, p in enumerate(robot.collision_pairs) if p.second_joint == 0]
    kinds_seen: dict[str, int] = {}
    model, data, gdata = robot.model, robot.model.createData(), pin.GeometryData(gm)
    rng = np.random.default_rng(5)
    worst = -np.inf
    for q in _near_configurations(space, checker, rng, 120):
        pin.computeCollisions(model, data, gm, gdata, q, False)
        checker.place(q)
        for k in obstacle_pairs:
            cp = gm.collisionPairs[k]
            res = gdata.collisionResults[k]
            d = exact(gdata, cp.first, cp.second)
            kind = type(gm.geometryObjects[cp.second].geometry).__name__
            if res.isCollision():
                continue
            assert d > 0, f"{robot.collision_pairs[k]}: no collision reported at distance {d}"
            kinds_seen[kind] = kinds_seen.get(kind, 0) + (d < 0.05)
            lb = res.distance_lower_bound
            worst = max(worst, lb - d)
            assert lb <= d + LOWER_BOUND_TOLERANCE, (str(robot.collision_pairs[k]), lb, d, list(q))
            if kind == "OcTree":  # the refinements of certified validation, too
                assert checker.hull_distance(k) <= d + 1e-9, (str(robot.collision_pairs[k]), d)
                assert checker.exact_distance(k) - 1e-6 <= d + 1e-9
    # every kind was met close by, so the bound was tested where it matters
    assert set(kinds_seen) >= {"Box", "Sphere", "Cylinder", "Capsule", "OcTree", "BVHModelOBBRSS"}
    assert all(n >= 3 for n in kinds_seen.values()), kinds_seen


def _first_collision(robot, q0, q1, step=5e-4):
    model, data = robot.model, robot.model.createData()
    gm = robot.collision_model
    gdata = pin.GeometryData(gm)
    n = max(1, int(np.ceil(np.max(np.abs(q1 - q0)) / step)))
    for i in range(n + 1):  # revolute joints only: the straight line is the interpolation
        if pin.computeCollisions(model, data, gm, gdata, q0 + (q1 - q0) * i / n, True):
            return i / n
    return None


KINDS = {"Box", "Sphere", "Cylinder", "Capsule", "OcTree", "BVHModelOBBRSS"}


def test_certified_paths_near_every_shape_are_collision_free(near_shapes):
    """Straight paths between free configurations whose middle is inside, or within 3 cm
    of, each kind of obstacle: those through an obstacle are refused, and those certified
    are free at a resolution of 5e-4 rad (0.5 mm of travel at most)."""
    robot, space = near_shapes
    checker = CollisionChecker(robot)
    validator = CertifiedValidator(robot, space, checker)
    gm = robot.collision_model
    kind_of = [type(gm.geometryObjects[gm.collisionPairs[k].second].geometry).__name__
               if p.second_joint == 0 else None for k, p in enumerate(robot.collision_pairs)]
    rng = np.random.default_rng(8)
    through: dict[str, int] = {}
    grazing: dict[str, int] = {}
    certified = 0
    for _ in range(20000):
        mid = space.random(rng)
        rep, lb = checker.distance_lower_bounds(mid)
        if rep is not None:
            kind, table = kind_of[rep.pair.index], through
        else:
            near = [k for k in np.argsort(lb) if kind_of[k] is not None and lb[k] < 0.03]
            kind, table = (kind_of[near[0]] if near else None), grazing
        if kind is None or table.get(kind, 0) >= 4:
            continue
        v = rng.uniform(-0.3, 0.3, space.nv)
        q0, q1 = mid - v, mid + v
        if not (space.within_bounds(q0) and space.within_bounds(q1)) or checker.in_collision(q0) \
                or checker.in_collision(q1):
            continue
        res = validator.validate(StraightPath(space, q0, q1))
        if table is through:
            assert not res.valid, f"a path through a {kind} was certified: {list(q0)} -> {list(q1)}"
        elif res.valid:
            certified += 1
            assert _first_collision(robot, q0, q1) is None, (kind, list(q0), list(q1))
        table[kind] = table.get(kind, 0) + 1
        if min(through.get(k, 0) for k in KINDS) >= 4 and min(grazing.get(k, 0) for k in KINDS) >= 4:
            break
    assert all(through.get(k, 0) >= 4 for k in KINDS), through
    assert all(grazing.get(k, 0) >= 4 for k in KINDS), grazing
    assert certified >= 6, certified
