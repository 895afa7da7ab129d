"""Grippers, handles and contact surfaces read from HPP's SRDF files as they are, with
each convention checked by a value that a mistake would change."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from foliation.errors import ModelError, UnknownNameError
from foliation.model import CompositeRobot, ModelSpec
from foliation.model.resources import bundled_scenes_dir, resolve
from foliation.model.semantics import (
    ContactSurface,
    Gripper,
    Handle,
    Semantics,
    read_semantics,
    robot_semantics,
)

REF = Path("/work/shared/reference")   # HPP's files, unchanged (when available)
PRACTICALS = REF / "hpp-practicals" / "srdf"
CONSTRUCTION = bundled_scenes_dir() / "construction_set"   # a verbatim copy of hpp-environments'
needs_ref = pytest.mark.skipif(not PRACTICALS.is_dir(), reason="reference files not available")
UR = "package://example-robot-data/robots/ur_description/"


def erd_srdf(name: str) -> Path:
    return resolve(UR + "srdf/" + name)


def reference_files():
    files = [erd_srdf("ur3_gripper.srdf"), erd_srdf("ur5_gripper.srdf")]
    for d in (PRACTICALS, REF / "hpp-environments" / "construction_set", CONSTRUCTION):
        if d.is_dir():
            files += sorted(d.glob("*.srdf"))
    return files


@pytest.mark.parametrize("path", reference_files(), ids=lambda p: "/".join(p.parts[-3:]))
def test_reference_files_load_unchanged(path):
    s = read_semantics(path, "m")
    for x in s.grippers + s.handles + s.contacts:
        assert x.name.startswith("m/") and x.link.startswith("m/") and x.model == "m"


def test_gripper_position_text_is_w_first():
    g = read_semantics(erd_srdf("ur5_gripper.srdf"), "ur5").gripper("ur5/gripper")
    assert g.link == "ur5/tool0" and g.clearance == pytest.approx(0.03)
    np.testing.assert_allclose(g.position.translation, [0, 0, 0.055])
    # "0.5 -0.5 -0.5 -0.5" is w x y z: the gripper's x axis (approach) is tool0's z axis,
    # pointing out of the flange; read as x y z w it would be tool0's -y axis
    np.testing.assert_allclose(g.position.rotation, pin.Quaternion(0.5, -0.5, -0.5, -0.5).matrix(), atol=1e-12)
    np.testing.assert_allclose(g.position.rotation[:, 0], [0, 0, 1], atol=1e-12)


def test_identity_quaternion_w_first():
    s = read_semantics(CONSTRUCTION / "cylinder_08.srdf", "cyl")
    # magnet1: "0.062 0 0 1 0 0 0" is the identity (w = 1), not a half turn about x
    np.testing.assert_allclose(s.gripper("cyl/magnet1").position.rotation, np.eye(3), atol=1e-12)
    # magnet0: "-0.062 0 0 0 0 0 1" is a half turn about z: its approach axis points to -x
    np.testing.assert_allclose(s.gripper("cyl/magnet0").position.rotation[:, 0], [-1, 0, 0], atol=1e-12)
    assert s.gripper("cyl/magnet0").model == "cyl"


def test_handle_axis_and_masks():
    s = read_semantics(CONSTRUCTION / "sphere.srdf", "sphere0")
    h = s.handle("sphere0/handle")
    assert h.clearance == pytest.approx(0.025) and h.full_mask
    assert h.mask_complement == (False,) * 6
    # handle x axis (the approach) points down: the gripper comes from above
    np.testing.assert_allclose(h.position.rotation[:, 0], [0, 0, -1], atol=1e-12)
    m = s.handle("sphere0/magnet")
    assert m.mask == (True, True, True, False, False, False)
    assert m.mask_complement == (False, False, False, True, True, True)
    np.testing.assert_allclose(m.position.rotation, np.eye(3), atol=1e-12)


def test_prefix_comes_from_the_problem_not_the_srdf():
    # ur3_gripper.srdf says <robot name="ur5">
    robot = CompositeRobot.build([ModelSpec("ur3", UR + "urdf/ur3_gripper.urdf", UR + "srdf/ur3_gripper.srdf")])
    s = robot_semantics(robot)
    assert [g.name for g in s.grippers] == ["ur3/gripper"]
    assert s.gripper("ur3/gripper").link == "ur3/tool0"
    with pytest.raises(UnknownNameError, match="ur3/gripper"):
        s.gripper("ur5/gripper")


@needs_ref
def test_contact_normals_from_vertex_order():
    ball = read_semantics(PRACTICALS / "pokeball.srdf", "pokeball").contact("pokeball/bottom")
    np.testing.assert_allclose(ball.normal(), [0, 0, -1])
    np.testing.assert_allclose(ball.centroid(), [0, 0, -0.025])
    ground = read_semantics(PRACTICALS / "ground.srdf", "ground").contact("ground/surface")
    np.testing.assert_allclose(ground.normal(), [0, 0, 1])
    box = read_semantics(PRACTICALS / "box.srdf", "box").contact("box/box_surface")
    assert box.polygons == ((0, 2, 3, 1), (4, 5, 7, 6))
    np.testing.assert_allclose(box.normal(0), [-1, 0, 0])
    np.testing.assert_allclose(box.normal(1), [1, 0, 0])
    # the frame used for placements: z along the normal (or against it, for the object)
    F = ball.frame(inward=True)
    np.testing.assert_allclose(F.rotation[:, 2], [0, 0, 1])
    np.testing.assert_allclose(F.translation, [0, 0, -0.025])


HANDLES_SRDF = """<?xml version="1.0"?>
<robot name="whatever">
  <handle name="text"><position> 0.1 0.2 0.3 0.7071067811865476 0 0.7071067811865476 0 </position>
    <link name="base_link"/></handle>
  <handle name="rpy"><position xyz="0.1 0.2 0.3" rpy="0 1.5707963267948966 0"/><link name="base_link"/></handle>
  <handle name="wxyz"><position xyz="0.1 0.2 0.3" wxyz="0.7071067811865476 0 0.7071067811865476 0"/>
    <link name="base_link"/></handle>
  <handle name="xyzw"><position xyz="0.1 0.2 0.3" xyzw="0 0.7071067811865476 0 0.7071067811865476"/>
    <link name="base_link"/><approaching_direction> 0 0 1 </approaching_direction></handle>
</robot>
"""


def test_position_attributes(tmp_path):
    p = tmp_path / "h.srdf"
    p.write_text(HANDLES_SRDF)
    s = read_semantics(p, "obj")
    ref = s.handle("obj/text").position
    for n in ("rpy", "wxyz", "xyzw"):
        M = s.handle(f"obj/{n}").position
        np.testing.assert_allclose(M.homogeneous, ref.homogeneous, atol=1e-12, err_msg=n)
    assert s.handle("obj/xyzw").approaching_direction == (0.0, 0.0, 1.0)
    assert s.handle("obj/text").approaching_direction == (1.0, 0.0, 0.0)


@pytest.mark.parametrize("body, match", [
    ('<gripper name="g"><position>0 0 0 1 0 0</position><link name="l"/></gripper>', "7 numbers"),
    ('<gripper name="g"><position>0 0 0 1 0 0 0</position></gripper>', "link"),
    ('<handle name="h"><link name="l"/><mask>1 1 1</mask></handle>', "six booleans"),
    ('<contact name="c"><link name="l"/><point>0 0 0 1 0 0 0 1 0</point><shape>4 0 1 2</shape></contact>',
     "N i1"),
    ('<contact name="c"><link name="l"/><point>0 0 0 1 0 0 0 1 0</point><shape>3 0 1 5</shape></contact>',
     "vertex indices"),
])
def test_malformed_elements_are_reported(tmp_path, body, match):
    p = tmp_path / "bad.srdf"
    p.write_text(f"<robot name='x'>{body}</robot>")
    with pytest.raises(ModelError, match=match):
        read_semantics(p, "x")


def test_declared_in_python_and_combined():
    base = read_semantics(CONSTRUCTION / "sphere.srdf", "s")
    extra = Semantics(grippers=(Gripper("r/g", "r/tool0", [0, 0, 0.1, 0, 0, 0, 1], 0.01),),
                      contacts=(ContactSurface("t/top", "t/base", [[1, 1, 0], [-1, 1, 0], [-1, -1, 0]],
                                               [(0, 1, 2)]),))
    s = base + extra
    assert s.gripper("r/g").model == "r" and s.contact("t/top").model == "t"
    s2 = s.replace_handle("s/handle", mask=(1, 1, 1, 0, 1, 1))
    assert s2.handle("s/handle").mask == (True, True, True, False, True, True)
    assert s2.handle("s/handle").mask_complement == (False, False, False, True, False, False)
    assert base.handle("s/handle").full_mask  # unchanged
    with pytest.raises(ModelError, match="selects no row"):
        Handle("s/h", "s/l", mask=(0,) * 6)
    with pytest.raises(UnknownNameError, match="s/handle"):
        s.handle("s/handel")


def test_contact_surface_compares_by_value_and_is_unhashable():
    def top():
        return ContactSurface("t/top", "t/base", [[1, 1, 0], [-1, 1, 0], [-1, -1, 0]], [(0, 1, 2)])

    assert top() == top()
    assert top() != ContactSurface("t/top", "t/base", [[2, 1, 0], [-1, 1, 0], [-1, -1, 0]], [(0, 1, 2)])
    # its points are an array: equal surfaces could not have equal hashes of their fields
    assert ContactSurface.__hash__ is None
    with pytest.raises(TypeError, match="unhashable type: 'ContactSurface'"):
        hash(top())
