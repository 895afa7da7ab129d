"""Composite robot: names, collision pairs, SRDF filtering and loading errors."""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from conftest import (
    SCENES,
    UR5_GRIPPER_SRDF,
    UR5_SRDF,
    UR5_URDF,
    ur5_obstacles_specs,
    ur5_pokeball_specs,
)

from foliation.errors import FoliationError, ModelError, UnknownNameError
from foliation.model import CompositeRobot, ModelSpec, geometry_reach
from foliation.model.resources import resolve


def srdf_disabled(location: str, prefix: str) -> set[frozenset[str]]:
    """The disabled link pairs of an SRDF file, read here independently of the library."""
    root = ET.parse(resolve(location)).getroot()
    return {frozenset((prefix + e.get("link1"), prefix + e.get("link2")))
            for e in root.iter("disable_collisions")}


def expected_pairs(robot: CompositeRobot, disabled: set[frozenset[str]]) -> set[frozenset[str]]:
    """Geometry pairs on different joints, minus the disabled link pairs."""
    gm, model = robot.collision_model, robot.model
    out = set()
    for a, b in itertools.combinations(gm.geometryObjects, 2):
        if a.parentJoint == b.parentJoint:
            continue
        links = frozenset((model.frames[a.parentFrame].name, model.frames[b.parentFrame].name))
        if links in disabled:
            continue
        out.add(frozenset((a.name, b.name)))
    return out


def pair_names(robot: CompositeRobot) -> set[frozenset[str]]:
    return {frozenset((p.first, p.second)) for p in robot.collision_pairs}


# -- names ------------------------------------------------------------------------------
def test_geometry_owners_follow_the_merged_order(ur5_obstacles):
    """pinocchio's appendModel reorders geometries (the obstacles' come between the
    UR5's): each geometry's owner is still its own model."""
    r = ur5_obstacles
    owners = [r.model_of_geometry(g) for g in range(r.collision_model.ngeoms)]
    assert owners == [go.name.split("/")[0] for go in r.collision_model.geometryObjects]
    assert owners != sorted(owners, key=["ur5", "obstacles", "table", "wall"].index)


def test_joint_frame_and_geometry_names_are_prefixed(ur5_pokeball):
    r = ur5_pokeball
    assert r.joint_names == [
        "ur5/shoulder_pan_joint", "ur5/shoulder_lift_joint", "ur5/elbow_joint",
        "ur5/wrist_1_joint", "ur5/wrist_2_joint", "ur5/wrist_3_joint", "pokeball/root_joint"]
    assert r.model.nq == 6 + 7 and r.model.nv == 6 + 6
    owners = {r.model_of_joint(j) for j in range(1, r.model.njoints)}
    assert owners == {"ur5", "pokeball"}
    for name in r.frame_names[1:]:
        assert name.split("/")[0] in ("ur5", "pokeball", "ground"), name
    for g, go in enumerate(r.collision_model.geometryObjects):
        model_name = go.name.split("/")[0]
        assert model_name == r.model_of_geometry(g)
    assert "ground/ground_base" in r.frame_names
    assert r.frame_id("ur5/tool0") == r.model.getFrameId("ur5/tool0")
    assert r.joint_id("pokeball/root_joint") == 7


def test_environment_models_add_no_degree_of_freedom(ur5_obstacles):
    r = ur5_obstacles
    assert r.model.nq == 6
    assert all(n.startswith("ur5/") for n in r.joint_names)
    for go in r.collision_model.geometryObjects:
        if not go.name.startswith("ur5/"):
            assert go.parentJoint == 0, go.name


def test_unknown_joint_names_suggest_close_matches(ur5_pokeball):
    with pytest.raises(UnknownNameError) as exc:
        ur5_pokeball.joint_id("ur5/shoulder_pan_jiont")
    assert "ur5/shoulder_pan_joint" in str(exc.value)
    # the prefix is forgotten: the match is found on the part after the "/"
    with pytest.raises(UnknownNameError) as exc:
        ur5_pokeball.joint_id("elbow_joint")
    assert "ur5/elbow_joint" in str(exc.value)
    assert isinstance(exc.value, KeyError) and isinstance(exc.value, FoliationError)


def test_unknown_frame_and_model_names_suggest_close_matches(ur5_pokeball):
    with pytest.raises(UnknownNameError) as exc:
        ur5_pokeball.frame_id("ur5/tool")
    assert "ur5/tool0" in str(exc.value)
    with pytest.raises(UnknownNameError) as exc:
        ur5_pokeball.spec("pokebal")
    assert "'pokeball'" in str(exc.value)


def test_unknown_name_without_close_match_lists_valid_names(ur5_pokeball):
    with pytest.raises(UnknownNameError) as exc:
        ur5_pokeball.spec("zzzz")
    msg = str(exc.value)
    assert "ur5" in msg and "ground" in msg


# -- collision pairs --------------------------------------------------------------------
@pytest.mark.parametrize("scene", ["ur5_obstacles", "ur5_pokeball"])
def test_pairs_follow_the_kinematic_rules(scene, request):
    robot: CompositeRobot = request.getfixturevalue(scene)
    gm = robot.collision_model
    assert len(robot.collision_pairs) == len(gm.collisionPairs) > 0
    for k, (p, cp) in enumerate(zip(robot.collision_pairs, gm.collisionPairs)):
        assert p.index == k
        a, b = gm.geometryObjects[cp.first], gm.geometryObjects[cp.second]
        assert {p.first, p.second} == {a.name, b.name}
        assert (p.first_joint, p.second_joint) == (a.parentJoint, b.parentJoint)
        # never two geometries carried by the same joint, so never two fixed ones
        assert a.parentJoint != b.parentJoint
        assert not (a.parentJoint == 0 and b.parentJoint == 0)
    assert len(pair_names(robot)) == len(robot.collision_pairs), "duplicate pairs"


def test_ur5_obstacles_pairs_are_exactly_the_expected_ones(ur5_obstacles):
    disabled = srdf_disabled(UR5_SRDF, "ur5/")
    assert disabled, "the SRDF disables some pairs"
    assert pair_names(ur5_obstacles) == expected_pairs(ur5_obstacles, disabled)
    links = {frozenset((p.first_link, p.second_link)) for p in ur5_obstacles.collision_pairs}
    assert not links & disabled
    # adjacent links that the SRDF disables are really gone, others are kept
    assert frozenset(("ur5/forearm_link", "ur5/wrist_1_link")) not in links
    assert frozenset(("ur5/forearm_link", "ur5/ee_link")) in links
    # obstacles are checked against every moving link of the arm
    moving_links = {ur5_obstacles.model.frames[go.parentFrame].name
                    for go in ur5_obstacles.collision_model.geometryObjects if go.parentJoint > 0}
    for obstacle in ("obstacles/obstacle_base", "table/table_base", "wall/decor_base"):
        for link in moving_links:
            assert frozenset((obstacle, link)) in links


def test_ur5_pokeball_pairs_between_models_are_kept(ur5_pokeball):
    r = ur5_pokeball
    disabled = srdf_disabled(UR5_GRIPPER_SRDF, "ur5/") | srdf_disabled(SCENES / "pokeball.srdf", "pokeball/")
    assert pair_names(r) == expected_pairs(r, disabled)
    gm = r.collision_model
    ball = gm.getGeometryId("pokeball/base_link_0")
    names = pair_names(r)
    for g, go in enumerate(gm.geometryObjects):
        if g != ball:
            # the ball moves: it is checked against everything, including the fixed
            # base of the robot and the ground, and including ur5 links whose URDF name
            # ("base_link") is the ball's own link name
            assert frozenset((go.name, "pokeball/base_link_0")) in names, go.name
    # the ground and the robot's base are both fixed: never paired
    assert frozenset(("ur5/base_link_0", "ground/ground_base_0")) not in names


def test_srdf_pairs_are_removed_only_within_their_model():
    # Two UR5s; the second one without SRDF keeps its adjacent pairs.
    specs = [ModelSpec("a", UR5_URDF, UR5_SRDF),
             ModelSpec("b", UR5_URDF, placement=(1.0, 0, 0, 0, 0, 0, 1))]
    r = CompositeRobot.build(specs)
    links = {frozenset((p.first_link, p.second_link)) for p in r.collision_pairs}
    assert frozenset(("a/forearm_link", "a/wrist_1_link")) not in links
    assert frozenset(("b/forearm_link", "b/wrist_1_link")) in links
    assert frozenset(("a/forearm_link", "b/wrist_1_link")) in links
    assert frozenset(("a/base_link", "b/base_link")) not in links  # both fixed


def test_placement_moves_the_model():
    shifted = [ModelSpec("ur5", UR5_URDF, UR5_SRDF),
               ModelSpec("table", SCENES / "table.urdf", kind="environment",
                         placement=(1.0, 2.0, 3.0, 0, 0, 0, 1))]
    r0 = CompositeRobot.build(ur5_obstacles_specs())
    r1 = CompositeRobot.build(shifted)
    q = np.zeros(6)
    placements = []
    for r in (r0, r1):
        d, gd = r.model.createData(), pin.GeometryData(r.collision_model)
        pin.updateGeometryPlacements(r.model, d, r.collision_model, gd, q)
        placements.append(gd.oMg[r.collision_model.getGeometryId("table/table_base_0")].translation.copy())
    np.testing.assert_allclose(placements[1] - placements[0], [1.0, 2.0, 3.0], atol=1e-12)


def test_geometry_reach_bounds_the_bodies(ur5_pokeball, rng):
    """reach[j, g] >= distance from joint j to any point of g, in random configurations."""
    r = ur5_pokeball
    model, gm = r.model, r.collision_model
    reach = geometry_reach(model, gm)
    assert reach.shape == (model.njoints, gm.ngeoms)
    assert np.all(reach[0] == 0)
    d, gd = model.createData(), pin.GeometryData(gm)
    points = []
    for go in gm.geometryObjects:
        geom = go.geometry
        if hasattr(geom, "vertices"):
            points.append(np.asarray(geom.vertices()))
        elif hasattr(geom, "halfSide"):
            h = np.asarray(geom.halfSide)
            points.append(np.array(list(itertools.product(*[(-x, x) for x in h]))))
        else:  # sphere: the farthest point is checked through its centre
            points.append(None)
    for _ in range(20):
        q = np.concatenate([rng.uniform(-3, 3, 6), [0.1, 0.2, 0.3], pin.Quaternion.Identity().coeffs()])
        pin.updateGeometryPlacements(model, d, gm, gd, q)
        for g, go in enumerate(gm.geometryObjects):
            j = go.parentJoint
            while j > 0:
                origin = d.oMi[j].translation
                if points[g] is None:
                    far = np.linalg.norm(gd.oMg[g].translation - origin) + go.geometry.radius
                else:
                    world = points[g] @ gd.oMg[g].rotation.T + gd.oMg[g].translation
                    far = np.max(np.linalg.norm(world - origin, axis=1))
                assert far <= reach[j, g] + 1e-9, (go.name, j)
                assert reach[j, g] > 0
                j = model.parents[j]


# -- loading errors ---------------------------------------------------------------------
def test_missing_urdf_names_the_file(tmp_path):
    missing = tmp_path / "no_such_robot.urdf"
    with pytest.raises(ModelError, match="no_such_robot.urdf"):
        CompositeRobot.build([ModelSpec("r", missing)])
    with pytest.raises(ModelError, match="not_there.urdf"):
        CompositeRobot.build([ModelSpec("r", "package://example-robot-data/robots/not_there.urdf")])


def test_relative_paths_resolve_against_base(tmp_path):
    with pytest.raises(ModelError) as exc:
        CompositeRobot.build([ModelSpec("r", "robot.urdf", base=tmp_path)])
    assert str(tmp_path / "robot.urdf") in str(exc.value)
    r = CompositeRobot.build([ModelSpec("t", "table.urdf", base=SCENES, kind="environment")])
    assert r.collision_model.ngeoms == 2


def test_missing_srdf_names_the_file(tmp_path):
    with pytest.raises(ModelError, match="missing.srdf"):
        CompositeRobot.build([ModelSpec("ur5", UR5_URDF, tmp_path / "missing.srdf")])


def test_unreadable_files_name_the_file(tmp_path):
    bad_urdf = tmp_path / "broken.urdf"
    bad_urdf.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ModelError, match="broken.urdf"):
        CompositeRobot.build([ModelSpec("r", bad_urdf)])
    bad_srdf = tmp_path / "broken.srdf"
    bad_srdf.write_text("<robot><disable_collisions link1='a'/></robot>")
    with pytest.raises(ModelError, match="broken.srdf"):
        CompositeRobot.build([ModelSpec("ur5", UR5_URDF, bad_srdf)])


def test_duplicate_model_names_raise():
    specs = ur5_pokeball_specs() + [ModelSpec("ground", SCENES / "ground.urdf", kind="environment")]
    with pytest.raises(ModelError, match="ground"):
        CompositeRobot.build(specs)
    with pytest.raises(ModelError):
        CompositeRobot.build([])


@pytest.mark.parametrize("kwargs, match", [
    (dict(name=""), "name"),
    (dict(name="a/b"), "name"),
    (dict(root_joint="floating"), "root_joint"),
    (dict(kind="obstacle"), "kind"),
    (dict(kind="environment", root_joint="freeflyer"), "anchor"),
    (dict(placement=(0, 0, 0, 0, 0, 0, 2)), "normalized"),
    (dict(placement=(0, 0, 0)), "7 finite numbers"),
])
def test_model_spec_checks_its_fields(kwargs, match):
    args = dict(name="m", urdf="m.urdf")
    args.update(kwargs)
    with pytest.raises(ModelError, match=match):
        ModelSpec(**args)
