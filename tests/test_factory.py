"""Derived constraints (grasp, pregrasp, placement) and the constraint graph factory:
values against the hand-written grasp-ball problem, generated graphs counted and named,
problem-file sections, and a solve of the bundled factory problem."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml

from foliation.configuration import ConfigurationSpace
from foliation.constraints import ComparisonType, ExplicitPose, ImplicitConstraint, LockedJoint
from foliation.errors import FoliationError, ProblemFileError
from foliation.manipulation.derived import (
    PolygonInclusion,
    contact_placement,
    grasp_constraints,
    locked_placement,
)
from foliation.manipulation.factory import FactoryError, GraphFactory, Rule
from foliation.manipulation.motions import GraphMotions
from foliation.model import CompositeRobot, ModelSpec
from foliation.model.resources import bundled_scenes_dir
from foliation.model.semantics import Gripper, Semantics, robot_semantics
from foliation.problems import load_problem, resolve_problem
from foliation.solver import Solver

from conftest import fine_samples, make_space

UR = "package://example-robot-data/robots/ur_description/"
CS = bundled_scenes_dir() / "construction_set"


@pytest.fixture(scope="module")
def pokeball(ur5_pokeball):
    space = make_space(ur5_pokeball)
    return ur5_pokeball, space, robot_semantics(ur5_pokeball)


@pytest.fixture(scope="module")
def ur3_spheres():
    pb = load_problem(resolve_problem("ur3-spheres")).build()
    return pb


@pytest.fixture(scope="module")
def cylinders():
    robot = CompositeRobot.build([
        ModelSpec("ur3", UR + "urdf/ur3_gripper.urdf", UR + "srdf/ur3_gripper.srdf"),
        ModelSpec("c0", CS / "cylinder_08.urdf", CS / "cylinder_08.srdf", root_joint="freeflyer", kind="object"),
        ModelSpec("c1", CS / "cylinder_08.urdf", CS / "cylinder_08.srdf", root_joint="freeflyer", kind="object"),
        ModelSpec("s", CS / "sphere.urdf", CS / "sphere.srdf", root_joint="freeflyer", kind="object"),
    ])
    return robot, ConfigurationSpace(robot.model), robot_semantics(robot)


def counts(factory):
    return (sum(not s.waypoint for s in factory.states), len(factory.transitions))


def selectable_count(graph):
    return (sum(not s.waypoint for s in graph.states),
            sum(t.selectable for t in graph.transitions) + len(graph.chains))


# -- derived constraints --------------------------------------------------------------------
def test_grasp_matches_the_hand_written_one(pokeball):
    robot, space, sem = pokeball
    gc = grasp_constraints(space, sem.gripper("ur5/gripper"), sem.handle("pokeball/handle"))
    assert isinstance(gc.grasp, ExplicitPose) and gc.complement is None
    assert gc.shift == pytest.approx(0.055)
    q = space.neutral()
    q[:6] = [0.3, -1.2, 1.4, 0.2, 0.5, -0.4]
    q = gc.grasp.apply(q)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    T_w3_ball = data.oMi[model.getJointId("ur5/wrist_3_joint")].actInv(
        data.oMi[model.getJointId("pokeball/root_joint")])
    # the grasp of grasp-ball.yaml (written by hand in the course)
    ref = pin.XYZQUATToSE3(np.array([0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]))
    np.testing.assert_allclose(T_w3_ball.homogeneous, ref.homogeneous, atol=5e-4)
    assert np.abs(gc.pregrasp.function.value(q)).max() == pytest.approx(0.055)


def test_pregrasp_backs_off_along_the_gripper_x_axis(pokeball):
    robot, space, sem = pokeball
    gc = grasp_constraints(space, sem.gripper("ur5/gripper"), sem.handle("pokeball/handle"))
    q = space.neutral()
    q[:6] = [0.3, -1.2, 1.4, 0.2, 0.5, -0.4]
    q = gc.grasp.apply(q)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    T_wg = data.oMf[model.getFrameId("ur5/tool0")] * sem.gripper("ur5/gripper").position
    # move the ball away from the gripper along the gripper's x axis: pregrasp satisfied
    q2 = q.copy()
    q2[6:9] += 0.055 * T_wg.rotation[:, 0]
    assert gc.pregrasp.is_satisfied(q2, 1e-9)
    q3 = q.copy()
    q3[6:9] -= 0.055 * T_wg.rotation[:, 0]
    assert not gc.pregrasp.is_satisfied(q3, 1e-3)
    # and the approach axis points away from the wrist (tool0's z axis)
    T_wt = data.oMf[model.getFrameId("ur5/tool0")]
    np.testing.assert_allclose(T_wg.rotation[:, 0], T_wt.rotation[:, 2], atol=1e-12)


def test_partial_mask_grasp_is_implicit_with_a_complement(ur3_spheres):
    g = ur3_spheres.graph
    st = g.state("ur3/gripper grasps sphere0/handle")
    grasp = next(c for c in st.constraints if c.name == "ur3/gripper grasps sphere0/handle")
    assert isinstance(grasp, ImplicitConstraint) and grasp.m == 5 and grasp.constant_rhs
    loop = g.transition("Loop | 0-0")
    comp = next(c for c in loop.constraints if c.name.endswith("/complement") and "grasps" in c.name)
    assert comp.m == 1 and not comp.constant_rhs and comp.function.periodic.all()


def test_placement_rows_and_polygon(pokeball):
    robot, space, sem = pokeball
    pl = contact_placement(space, sem.contact("pokeball/bottom"), sem.contact("ground/surface"))
    plane, inside = pl.placement
    (comp,) = pl.complement
    assert plane.m == 3 and comp.m == 3 and not comp.constant_rhs
    assert inside.comparison == (ComparisonType.INFERIOR,) * 4
    q = space.neutral()
    q[6:9] = [0.3, 0.1, 0.025]
    assert plane.is_satisfied(q, 1e-12) and inside.is_satisfied(q)
    np.testing.assert_allclose(comp.function.value(q), [0.3, 0.1, 0.0], atol=1e-12)
    q_up = q.copy()
    q_up[8] = 0.075
    assert not plane.is_satisfied(q_up) and pl.preplacement[0].is_satisfied(q_up, 1e-12)
    # on its side: not a placement (the bottom must face the ground)
    q_flip = q.copy()
    q_flip[9:13] = [np.sqrt(0.5), 0, 0, np.sqrt(0.5)]
    assert not plane.is_satisfied(q_flip)
    # centroid outside the support polygon (1.2 m away): inequality violated
    q_out = q.copy()
    q_out[6] = 1.2
    assert inside.error(q_out) == pytest.approx(0.2)


def test_polygon_inclusion_jacobian(pokeball):
    robot, space, sem = pokeball
    P = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])
    f = PolygonInclusion(space, "ur5/tool0", "pokeball/base_link", None, None, P, margin=0.01)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = space.random(rng)
        J = f.jacobian(q)
        v0 = f.value(q)
        Jn = np.column_stack([(f.value(space.integrate(q, e * 1e-6)) - v0) / 1e-6 for e in np.eye(space.nv)])
        np.testing.assert_allclose(J, Jn, atol=1e-5)
    with pytest.raises(FoliationError, match="counter clockwise"):
        PolygonInclusion(space, None, "pokeball/base_link", None, None, P[::-1])


def test_object_without_contact_is_locked(cylinders):
    robot, space, sem = cylinders
    pl = locked_placement(space, "s")
    assert pl.placement == () and pl.preplacement == ()
    (c,) = pl.complement
    assert isinstance(c.function, LockedJoint) and not c.constant_rhs


# -- generated graphs -----------------------------------------------------------------------
def test_one_gripper_one_handle(pokeball):
    robot, space, sem = pokeball
    f = GraphFactory(robot, space, sem)
    g = f.build()
    assert counts(f) == (2, 4) and selectable_count(g) == (2, 4)
    assert [s.name for s in g.states if not s.waypoint] == ["ur5/gripper grasps pokeball/handle", "free"]
    names = {t.name for t in f.transitions}
    assert names == {"Loop | f", "Loop | 0-0", "ur5/gripper > pokeball/handle | f",
                     "ur5/gripper < pokeball/handle | 0-0"}
    grasp = g.chain("ur5/gripper > pokeball/handle | f")
    assert [t.name for t in grasp.transitions] == [f"ur5/gripper > pokeball/handle | f_{i}{i + 1}"
                                                   for i in range(4)]
    assert [t.target.name for t in grasp.transitions] == [
        "ur5/gripper > pokeball/handle | f_pregrasp", "ur5/gripper > pokeball/handle | f_intersec",
        "ur5/gripper > pokeball/handle | f_preplace", "ur5/gripper grasps pokeball/handle"]
    assert all(t.target.waypoint for t in grasp.transitions[:-1])
    assert not any(t.selectable for t in grasp.transitions)
    release = g.chain("ur5/gripper < pokeball/handle | 0-0")
    assert [t.name for t in release.transitions] == [f"ur5/gripper < pokeball/handle | 0-0_{i + 1}{i}"
                                                     for i in reversed(range(4))]
    assert release.transitions[-1].target.name == "free"
    # containing states: the ball rests until grasped, then is held
    assert [t.containing.name for t in grasp.transitions] == ["free", "free"] + \
        ["ur5/gripper grasps pokeball/handle"] * 2
    # the lift keeps the placement complement (straight up), the last leg does not
    lift = grasp.transitions[2]
    assert [c.name for c in lift.constraints] == ["pokeball/bottom on ground/surface/complement"]
    assert grasp.transitions[3].constraints == ()
    assert [c.name for c in g.transition("Loop | f").constraints] == \
        ["pokeball/bottom on ground/surface/complement"]


def test_one_gripper_two_objects(ur3_spheres):
    g = ur3_spheres.graph
    assert selectable_count(g) == (3, 7)
    assert [s.name for s in g.states if not s.waypoint] == [
        "ur3/gripper grasps sphere0/handle", "ur3/gripper grasps sphere1/handle", "free"]
    assert {c.name for c in g.chains} == {
        "ur3/gripper > sphere0/handle | f", "ur3/gripper < sphere0/handle | 0-0",
        "ur3/gripper > sphere1/handle | f", "ur3/gripper < sphere1/handle | 0-1"}
    # the problem's placement complement is kept between grasp-while-placed and preplacement
    lift = g.transition("ur3/gripper > sphere0/handle | f_23")
    assert lift.source.name.endswith("_intersec") and lift.target.name.endswith("_preplace")
    assert "place_sphere0/complement" in [c.name for c in lift.constraints]
    assert "preplace_sphere0" in [c.name for c in lift.target.constraints]
    assert "place_sphere1" in [c.name for c in lift.target.constraints]


def test_two_grippers_two_objects(ur3_spheres):
    robot, space = ur3_spheres.robot, ur3_spheres.space
    sem = robot_semantics(robot) + Semantics(grippers=(
        Gripper("ur3/other", "ur3/wrist_1_link", [0, 0.1, 0, 0, 0, 0, 1], 0.01),))
    f = GraphFactory(robot, space, sem, handles=["sphere0/handle", "sphere1/handle"])
    g = f.build()
    assert counts(f) == (7, 23) and selectable_count(g) == (7, 23)
    names = [s.name for s in g.states if not s.waypoint]
    assert names[:2] == ["ur3/gripper grasps sphere0/handle : ur3/other grasps sphere1/handle",
                         "ur3/gripper grasps sphere1/handle : ur3/other grasps sphere0/handle"]
    assert names[-1] == "free"
    assert "ur3/other > sphere1/handle | 0-0" in {c.name for c in g.chains}
    assert "ur3/other < sphere1/handle | 0-0:1-1" in {c.name for c in g.chains}
    assert "Loop | 0-0:1-1" in {t.name for t in g.transitions}
    # the spheres have no contact surface and no placement here: they are locked when
    # released, so a grasp goes through the pregrasp only
    ch = g.chain("ur3/other > sphere1/handle | 0-0")
    assert len(ch.transitions) == 2
    assert ch.transitions[0].target.name == "ur3/other > sphere1/handle | 0-0_pregrasp"


def test_rules_and_possible_grasps(ur3_spheres):
    robot, space = ur3_spheres.robot, ur3_spheres.space
    sem = robot_semantics(robot)
    f = GraphFactory(robot, space, sem, handles=["sphere0/handle", "sphere1/handle"],
                     rules=[Rule(["ur3/gripper"], ["sphere1/handle"], False),
                            Rule(["ur3/gripper"], [".*"], True)])
    f.build()
    assert counts(f) == (2, 4)
    f = GraphFactory(robot, space, sem, handles=["sphere0/handle", "sphere1/handle"],
                     possible_grasps={"ur3/gripper": ["sphere0/.*"]})
    f.build()
    assert [s.name for s in f.states if not s.waypoint] == ["ur3/gripper grasps sphere0/handle", "free"]
    with pytest.raises(FactoryError, match="ur3/gripper"):
        GraphFactory(robot, space, sem, grippers=["ur3/griper"])
    with pytest.raises(FactoryError):
        Rule(["a", "b"], ["c"])


def test_objects_that_grasp(cylinders):
    robot, space, sem = cylinders
    f = GraphFactory(robot, space, sem, grippers=["c0/magnet0", "c1/magnet0"],
                     handles=["c0/handle", "c1/handle", "s/handle"])
    f.build()
    names = {s.name for s in f.states if not s.waypoint}
    assert "c0/magnet0 grasps s/handle" in names
    assert "c0/magnet0 grasps c1/handle" in names
    assert "c0/magnet0 grasps c0/handle" not in names                    # its own handle
    assert "c0/magnet0 grasps c1/handle : c1/magnet0 grasps c0/handle" not in names  # a loop
    assert "c0/magnet0 grasps c1/handle : c1/magnet0 grasps s/handle" in names
    # objects without contact surfaces are locked: no grasp-while-placed or preplacement
    tr = next(t for t in f.transitions if t.name == "c0/magnet0 > s/handle | f")
    assert [w.rsplit("_", 1)[1] for w in tr.waypoints] == ["pregrasp"]
    # a handover: s held by c0 by one handle, then also by c1 by the other (pregrasp only,
    # contained in the source state: s moves with c0)
    f = GraphFactory(robot, space, sem, grippers=["c0/magnet0", "c1/magnet0"],
                     handles=["c0/handle", "c1/handle", "s/handle", "s/magnet"])
    g = f.build()
    ch = g.chain("c1/magnet0 > s/magnet | 0-2")
    assert len(ch.transitions) == 2
    assert all(t.containing.name == "c0/magnet0 grasps s/handle" for t in ch.transitions)


def test_membership_more_grasps_first(ur3_spheres):
    g = ur3_spheres.graph
    q = ur3_spheres.q_init
    assert g.state_of(q).name == "free"
    # a configuration with sphere0 in the gripper is in the grasp state, not in free
    gc = next(c for c in g.state("ur3/gripper grasps sphere0/handle").constraints)
    res = ur3_spheres.motions.project_onto_state(q, "ur3/gripper grasps sphere0/handle")
    assert res.success and g.state_of(res.q).name == "ur3/gripper grasps sphere0/handle"
    assert gc.is_satisfied(res.q)


def test_graph_operations_on_generated_graph(pokeball, rng):
    robot, space, sem = pokeball
    g = GraphFactory(robot, space, sem).build()
    m = GraphMotions(g)
    q0 = space.neutral()
    q0[:6] = [0, -1.57, 1.57, 0, 0, 0]
    q0[6:9] = [0.3, 0, 0.025]
    assert g.state_of(q0).name == "free"
    name = "ur5/gripper > pokeball/handle | f_01"
    for _ in range(100):
        res = m.generate_target(name, q0, space.random(rng))
        if res.success:
            break
    assert res.success
    qp = res.q
    np.testing.assert_allclose(qp[6:13], q0[6:13], atol=1e-6)   # the ball did not move
    assert g.in_state(qp, g.state("ur5/gripper > pokeball/handle | f_pregrasp"))
    # the ball at rest is not checked against the ground; the gripper is checked against it
    pairs = robot.collision_pairs
    off = {str(pairs[k]) for k in np.nonzero(~m.collision_checker("Loop | f").active)[0]}
    assert any("ground" in p and "pokeball" in p for p in off)
    assert not any("wrist" in p or "tool0" in p or "forearm" in p for p in off)


# -- problem files --------------------------------------------------------------------------
def test_bundled_factory_problems_load():
    for name in ("grasp-ball-factory", "grasp-ball-in-box-factory", "ur3-spheres"):
        spec = load_problem(resolve_problem(name))
        assert spec.is_manipulation and spec.factory is not None and spec.graph is None
        pb = spec.build()
        pb.check_queries()
        assert pb.graph.state_of(pb.q_init).name == "free"


def test_ur3_spheres_settings(ur3_spheres):
    sp = ur3_spheres.space
    lo, hi = sp.lower, sp.upper
    j = sp.joint("ur3/shoulder_pan_joint")
    assert (lo[j.q_slice][0], hi[j.q_slice][0]) == (pytest.approx(-np.pi), 4)
    j = sp.joint("sphere0/root_joint")
    np.testing.assert_allclose(lo[j.q_slice][:3], [-1, -1, -0.1])
    np.testing.assert_allclose(hi[j.q_slice][:3], [1, 1, 1])
    q0, q1 = ur3_spheres.q_init, ur3_spheres.q_goals[0]
    np.testing.assert_allclose(q0[:6], [np.pi / 6, -np.pi / 2, np.pi / 2, 0, 0, 0])
    np.testing.assert_allclose(q0[6:9], [0.2, 0, 0.02])
    np.testing.assert_allclose(q0[13:16], [0.3, 0, 0.02])
    np.testing.assert_allclose(q1[6:9], [0.3, 0, 0.02])
    np.testing.assert_allclose(q1[13:16], [0.2, 0, 0.02])


def _with_absolute_paths(src):
    d = yaml.safe_load(src.read_text())
    for m in d["models"]:
        for k in ("urdf", "srdf"):
            if k in m and not m[k].startswith("package://"):
                m[k] = str(src.parent / m[k])
    return d


def test_factory_and_graph_are_exclusive(tmp_path):
    d = _with_absolute_paths(resolve_problem("grasp-ball-factory"))
    d["graph"] = {"states": [{"name": "a"}], "transitions": [{"name": "t", "from": "a", "to": "a"}]}
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ProblemFileError, match="either `graph` or `factory`"):
        load_problem(p)


@pytest.mark.parametrize("change, match", [
    (lambda f: f.update(gripers=[]), "did you mean 'grippers'"),
    (lambda f: f.update(grippers=["ur5/gripr"]), "ur5/gripper"),
    (lambda f: f.setdefault("semantics", {}).update(handles=[{"name": "pokeball/handle", "mask": [1, 1]}]),
     "six booleans"),
    (lambda f: f.update(weights={"Loop | x": 2}), "Loop | f"),
])
def test_factory_section_errors(tmp_path, change, match):
    d = _with_absolute_paths(resolve_problem("grasp-ball-factory"))
    change(d["factory"])
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ProblemFileError, match=match):
        load_problem(p).build()


def test_factory_round_trip(tmp_path):
    from foliation.problems import dump_problem

    spec = load_problem(resolve_problem("ur3-spheres"))
    out = tmp_path / "ur3.yaml"
    dump_problem(spec, out)
    again = load_problem(out)
    assert again.factory == spec.factory and again.constraints == spec.constraints


def test_weights_from_the_problem_file(tmp_path):
    d = _with_absolute_paths(resolve_problem("grasp-ball-factory"))
    d["factory"]["weights"] = {"Loop | f": 3, "ur5/gripper > pokeball/handle | f": 0.5}
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d))
    g = load_problem(p).build().graph
    assert g.transition("Loop | f").weight == 3
    assert g.chain("ur5/gripper > pokeball/handle | f").weight == 0.5


# -- planning -------------------------------------------------------------------------------
def test_solve_grasp_ball_factory():
    from foliation.manipulation import ManipulationRRT
    from foliation.planners import PlannerOptions

    pb = load_problem(resolve_problem("grasp-ball-factory")).build()
    r = ManipulationRRT(pb, PlannerOptions(time_limit=60)).solve(np.random.default_rng(1))
    assert r.solved
    used = set(r.transitions)
    assert "ur5/gripper > pokeball/handle | f_12" in used or "ur5/gripper < pokeball/handle | 0-0_21" in used
    # the ball ends where the goal puts it, on the ground, and rests or is held in between
    g = pb.graph
    space = pb.space
    for e in r.edges:
        t = g.transition(e.label)
        q0, q1 = e.path.initial, e.path.end
        for s in np.linspace(0, e.path.length, 7):
            q = e.path(s)
            for c in list(t.containing.constraints):
                assert c.error(q) < 1e-3, (t.name, c.name)
        if t.containing.name == "free":
            np.testing.assert_allclose(q0[6:9], q1[6:9], atol=1e-4)
    np.testing.assert_allclose(space.difference(r.path.end, pb.q_goals[0]), 0, atol=1e-6)


def ur3_spheres_independent_check(problem, doc, max_move=1e-3, tol=1e-3):
    """Checked against pinocchio directly: outside grasp segments every sphere rests
    (its pose constant, on the ground at z = 0.02, level); inside a segment contained in
    ``ur3/gripper grasps S/handle`` sphere S keeps its pose relative to the gripper
    frame, the gripper's x axis on the handle's x axis at the same point (the rotation
    about it free, constant), and the other sphere rests; no collision (all pairs but
    the held sphere against the wrist's last link) with no body moving more than
    ``max_move`` between two checks."""
    from foliation.model.reach import geometry_reach

    robot, space = problem.robot, problem.space
    model, gmodel = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    tool0 = model.getFrameId("ur3/tool0")
    # ur3_gripper.srdf: <position> 0 0 0.055 0.5 -0.5 -0.5 -0.5 (x y z qw qx qy qz) on tool0
    T_tool0_gripper = pin.SE3(pin.Quaternion(0.5, -0.5, -0.5, -0.5).matrix(), np.array([0, 0, 0.055]))
    wrist = model.getJointId("ur3/wrist_3_joint")
    spheres = {s: model.getJointId(f"{s}/root_joint") for s in ("sphere0", "sphere1")}
    T_sphere_handle = pin.XYZQUATToSE3(np.array([0, 0, 0, 0, 0.7071067811865476, 0, 0.7071067811865476]))
    reach = geometry_reach(model, gmodel).max(axis=1)
    W = np.array(doc["waypoints"])
    held_seen = set()
    for seg in doc["segments"]:
        i0, i1 = seg["waypoints"]
        held = next((s for s in spheres if seg["state"] == f"ur3/gripper grasps {s}/handle"), None)
        assert held is not None or seg["state"] == "free", seg["state"]
        held_seen.add(held)
        for k, cp in enumerate(gmodel.collisionPairs):
            js = {gmodel.geometryObjects[cp.first].parentJoint, gmodel.geometryObjects[cp.second].parentJoint}
            on = not (held is not None and js == {wrist, spheres[held]})
            (gdata.activateCollisionPair if on else gdata.deactivateCollisionPair)(k)

        def poses(q):
            pin.framesForwardKinematics(model, data, q)
            return {s: data.oMi[j].copy() for s, j in spheres.items()}, data.oMf[tool0] * T_tool0_gripper

        P0, G0 = poses(W[i0])
        rel0 = G0.inverse() * P0[held] * T_sphere_handle if held else None
        for a, b in zip(W[i0:i1], W[i0 + 1:i1 + 1]):
            for q in fine_samples(space, reach, a, b, max_move):
                P, G = poses(q)
                for s, M in P.items():
                    if s == held:
                        rel = G.inverse() * M * T_sphere_handle   # handle in the gripper frame
                        assert np.abs(rel.translation).max() < tol, "handle off the gripper"
                        assert abs(abs(rel.rotation[0, 0]) - 1) < tol, "approach axes differ"
                        assert np.abs(pin.log6(rel0.inverse() * rel).vector).max() < tol, \
                            f"{s} slipped in segment {seg['transition']}"
                    else:
                        assert np.abs(pin.log6(P0[s].inverse() * M).vector).max() < tol, \
                            f"{s} moved at rest in segment {seg['transition']}"
                        assert abs(M.translation[2] - 0.02) < tol and abs(M.rotation[2, 2] - 1) < tol, \
                            f"{s} not lying on the ground"
                assert not pin.computeCollisions(model, data, gmodel, gdata, q, True), \
                    f"collision in segment {seg['transition']}"
    return held_seen


def test_solve_ur3_spheres_and_check_independently(tmp_path, ur3_spheres):
    from foliation.cli.main import main

    out = tmp_path / "path.json"
    assert main(["solve", "ur3-spheres", "--seed", "3", "--time-limit", "60", "-o", str(out), "-q"]) == 0
    doc = json.loads(out.read_text())
    assert doc["solved"]
    assert main(["check", "ur3-spheres", str(out)]) == 0
    # both spheres are carried (a swap needs one of them put down elsewhere first)
    assert ur3_spheres_independent_check(ur3_spheres, doc) == {None, "sphere0", "sphere1"}
    W = np.array(doc["waypoints"])
    np.testing.assert_allclose(ur3_spheres.space.difference(W[-1], ur3_spheres.q_goals[0]), 0, atol=1e-6)


def test_chain_targets_end_on_the_leaf_of_another_configuration(ur3_spheres):
    """A release can put the sphere exactly where another configuration has it (the
    leaf another connected component is on), or fail at once when that place is taken."""
    pb = ur3_spheres
    g, m, space = pb.graph, pb.motions, pb.space
    rng = np.random.default_rng(0)
    grasp = g.chain("ur3/gripper > sphere0/handle | f")
    release = g.chain("ur3/gripper < sphere0/handle | 0-0")
    assert [c.name for c in m.chain_new_leaf(grasp)] == ["ur3/gripper grasps sphere0/handle/complement"]
    assert [c.name for c in m.chain_new_leaf(release)] == ["place_sphere0/complement"]
    ts = next(t for t in (m.chain_targets(grasp, pb.q_init, space.random(rng)) for _ in range(50))
              if t is not None)
    assert len(ts) == len(grasp.transitions)
    assert g.state_of(ts[-1]).name == "ur3/gripper grasps sphere0/handle"
    np.testing.assert_allclose(ts[-1][13:20], pb.q_init[13:20], atol=1e-9)   # sphere1 stays
    q_leaf = pb.q_init.copy()
    q_leaf[6:9] = [-0.2, 0.25, 0.02]
    q_leaf[9:13] = [0, 0, np.sin(0.15), np.cos(0.15)]
    tr = next(t for t in (m.chain_targets(release, ts[-1], space.random(rng), q_leaf) for _ in range(50))
              if t is not None)
    assert g.state_of(tr[-1]).name == "free"
    assert np.abs(space.difference(tr[-1], q_leaf)[6:12]).max() < 1e-3
    np.testing.assert_allclose(tr[-1][13:20], pb.q_init[13:20], atol=1e-9)
    # on sphere1's place: the waypoint above it is free, the grasp-while-placed is not
    taken = pb.q_init.copy()
    taken[6:9] = pb.q_init[13:16]
    assert all(m.chain_targets(release, ts[-1], space.random(rng), taken) is None for _ in range(5))


def test_factory_loops_weigh_zero_by_default(ur3_spheres):
    g = ur3_spheres.graph
    assert {t.weight for t in g.transitions if t.name.startswith("Loop")} == {0.0}
    assert {c.weight for c in g.chains} == {1.0}
    with pytest.raises(FactoryError, match="loop_weight"):
        GraphFactory(ur3_spheres.robot, ur3_spheres.space, robot_semantics(ur3_spheres.robot),
                     loop_weight=-1)


def test_planner_probabilities_are_checked(ur3_spheres):
    from foliation.errors import PlanningError
    from foliation.manipulation import ManipulationRRT

    with pytest.raises(PlanningError, match="leaf_sampling"):
        ManipulationRRT(ur3_spheres, leaf_sampling=1.5)
    with pytest.raises(PlanningError, match="local_targets must be in"):
        ManipulationRRT(ur3_spheres, local_targets=-0.1)


@pytest.mark.parametrize("local", [0.0, 1.0])
def test_local_targets_start_newton_from_the_near_node(ur3_spheres, local, monkeypatch):
    """With ``local_targets`` 1 every chain (they all change state here) generates its
    targets by Newton from the near node; with 0, from the random configuration."""
    from foliation.manipulation import ManipulationRRT
    from foliation.planners import PlannerOptions

    g = ur3_spheres.motions
    calls = []
    original = type(g).chain_targets

    def spy(self, chain, q0, q_guess, q_leaf=None):
        calls.append(np.array_equal(q0, q_guess))
        return original(self, chain, q0, q_guess, q_leaf)

    monkeypatch.setattr(type(g), "chain_targets", spy)
    ManipulationRRT(ur3_spheres, PlannerOptions(max_iterations=15, time_limit=60),
                    local_targets=local).solve(np.random.default_rng(3))
    assert len(calls) >= 10
    assert all(calls) if local == 1.0 else not any(calls)


def test_support_polygon_rows_are_frozen_in_target_solvers(pokeball, rng):
    """On a leaf the resting ball's pose is set by an explicit constraint, so the rows
    keeping it inside the ground polygon cannot change during the iterations: the
    target solver evaluates them once per right-hand side, with the results of a full
    evaluation at every iteration, and a leaf outside the polygon gives no target."""
    robot, _, sem = pokeball
    space = make_space(robot)
    space.set_bounds("pokeball/root_joint", [-1, 1, -1, 1, -0.1, 1])  # beyond the ground's edges
    g = GraphMotions(GraphFactory(robot, space, sem).build())
    name = "ur5/gripper > pokeball/handle | f_01"
    solver = g.target_solver(name)
    assert [f.name for f, _ in solver._frozen] == ["pokeball/bottom on ground/surface/inside"]
    full = Solver(space, solver.constraints, explicit=solver.explicit, options=solver.options)
    full._frozen = []  # the same solver evaluating every row at every iteration
    full._live_units, full._live_views, full._live_ineq = full._units, full._views, full._any_ineq
    q0 = space.neutral()
    q0[:6] = [0, -1.57, 1.57, 0, 0, 0]
    guesses = [space.random(rng) for _ in range(40)]

    def targets(x):
        q = q0.copy()
        q[6:9] = [x, 0.0, 0.025]
        return [g.generate_target(name, q, r) for r in guesses], q

    inside, q_in = targets(0.45)
    assert sum(r.success for r in inside) >= 3
    rhs = solver.rhs_from_configuration(q_in)
    for r, guess in zip(inside, guesses):
        ref = full.solve(guess, rhs)
        assert ref.status is r.status and ref.iterations == r.iterations
        np.testing.assert_allclose(ref.q, r.q, atol=1e-12)
    # the same with a 1 m x 1 m support polygon: a ball 5 cm beyond its edge has no target
    square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    small = ImplicitConstraint(PolygonInclusion(space, None, "pokeball/base_link", None, None, square),
                               ComparisonType.INFERIOR)
    cons = [c for c in solver.constraints if not isinstance(c.function, PolygonInclusion)] + [small]
    s2 = Solver(space, cons, explicit=solver.explicit, options=solver.options)
    assert [f for f, _ in s2._frozen] == [small.function]
    for x, ok in ((0.45, True), (0.55, False)):
        q = q0.copy()
        q[6:9] = [x, 0.0, 0.025]
        res = [s2.solve(r, s2.rhs_from_configuration(q)) for r in guesses]
        assert any(r.success for r in res) is ok
        if not ok:
            assert min(r.residual for r in res) >= 0.05 - 1e-9


def test_planner_probabilities_from_the_problem_file(tmp_path):
    from foliation.problems import dump_problem

    doc = yaml.safe_load(resolve_problem("grasp-ball-factory").read_text())
    doc["planner"] = {**(doc.get("planner") or {}), "local_targets": 0.25, "leaf_sampling": 1}
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(doc))
    spec = load_problem(p)
    assert spec.planner.settings == {"leaf_sampling": 1.0, "local_targets": 0.25}
    dump_problem(spec, tmp_path / "again.yaml")
    assert load_problem(tmp_path / "again.yaml").planner == spec.planner
    doc["planner"]["local_targets"] = 2
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(ProblemFileError, match=r"planner.*local_targets.*probability in \[0, 1\], got 2"):
        load_problem(p)
    motion = yaml.safe_load(resolve_problem("ur5-obstacles").read_text())
    motion["planner"] = {**(motion.get("planner") or {}), "local_targets": 0.5}
    p.write_text(yaml.safe_dump(motion))
    with pytest.raises(ProblemFileError, match="local_targets.*Manipulation RRT"):
        load_problem(p)


def test_leaf_right_hand_sides_are_those_of_the_constraints(ur3_spheres, rng):
    """A solver's leaf right-hand side (one forward kinematics for all its constraints)
    is what each constraint reads from the configuration: ``f(q)`` on the equality rows
    of the parameterizable ones, the pose of the object in its frame for explicit ones
    (rotation normalized), the constant values elsewhere; for every solver of the graph."""
    g, m = ur3_spheres.graph, ur3_spheres.motions
    solvers = ([m.path_solver(t) for t in g.transitions] + [m.target_solver(t) for t in g.transitions]
               + [m.chain_solver(c, i)[0] for c in g.chains for i in range(len(c.transitions) - 1)])
    for s in solvers:
        q = ur3_spheres.space.random(rng)
        r = s.rhs_from_configuration(q)
        for k, c in enumerate(s.constraints):
            np.testing.assert_allclose(r[s._constraint_rows[k]], c.rhs_from_configuration(q), atol=1e-12)
        for i, e in enumerate(s.explicit):
            T = pin.XYZQUATToSE3(r[s.m + 7 * i:s.m + 7 * i + 7])
            assert abs(np.linalg.norm(r[s.m + 7 * i + 3:s.m + 7 * i + 7]) - 1) < 1e-15
            assert T.isApprox(e.rhs_from_configuration(q), 1e-9), e.name


def test_an_object_with_two_ways_to_rest_gets_a_state_for_each(pokeball):
    """A ground surface of two polygons (its halves x > 0 and x < 0): the ball rests on
    either, a discrete choice. Each way is a state (its leaves the ball's pose on that
    half), reached and left by its own grasp and release chains; a configuration belongs
    to the state of the half the ball lies on; and the planner moves the ball from one
    half to the other through the grasp."""
    from foliation.manipulation import ManipulationProblem, ManipulationRRT
    from foliation.manipulation.factory import CONTACT_GAP
    from foliation.model.semantics import ContactSurface
    from foliation.planners import PlannerOptions

    robot, space, sem = pokeball
    halves = ContactSurface("ground/surface", "ground/ground_base",
                            np.array([[1, 1, 0], [0, 1, 0], [0, -1, 0], [1, -1, 0], [-1, 1, 0], [-1, -1, 0.0]]),
                            [(0, 1, 2, 3), (1, 4, 5, 2)])
    factory = GraphFactory(robot, space, sem + Semantics(contacts=(halves,)))
    assert [p.placement[0].name for p in factory.placements_of("pokeball")] == [
        "pokeball/bottom on ground/surface#0", "pokeball/bottom on ground/surface#1"]
    g = factory.build()
    right, left = "free | pokeball/bottom on ground/surface#0", "free | pokeball/bottom on ground/surface#1"
    assert [s.name for s in g.states if not s.waypoint] == ["ur5/gripper grasps pokeball/handle", right, left]
    assert sorted(c.name for c in g.chains) == [
        "ur5/gripper < pokeball/handle | 0-0 > pokeball/bottom on ground/surface#0",
        "ur5/gripper < pokeball/handle | 0-0 > pokeball/bottom on ground/surface#1",
        "ur5/gripper > pokeball/handle | f/0", "ur5/gripper > pokeball/handle | f/1"]
    assert sorted(t.name for t in g.transitions if t.name.startswith("Loop")) == [
        "Loop | 0-0", "Loop | f/0", "Loop | f/1"]
    assert g.chain("ur5/gripper > pokeball/handle | f/1").source.name == left
    assert g.chain("ur5/gripper < pokeball/handle | 0-0 > pokeball/bottom on ground/surface#0").target.name == right
    q0 = space.neutral()
    q0[:6] = [0, -1.57, 1.57, 0, 0, 0]
    z = 0.025 + CONTACT_GAP  # the ball rests CONTACT_GAP above the ground polygon
    q0[6:9] = [0.3, 0.0, z]
    q1 = q0.copy()
    q1[6:9] = [-0.25, 0.2, z]
    assert g.state_of(q0).name == right and g.state_of(q1).name == left
    res = ManipulationRRT(ManipulationProblem(g, q0, [q1]), PlannerOptions(time_limit=60)).solve(
        np.random.default_rng(2))
    assert res.solved
    states = [g.transition(e.label).containing.name for e in res.edges]
    assert "ur5/gripper grasps pokeball/handle" in states
    for e in res.edges:  # resting where it rests, on the half of its state
        t = g.transition(e.label)
        for s in np.linspace(0, e.path.length, 5):
            q = e.path(s)
            assert all(c.error(q) < 1e-3 for c in t.containing.constraints), t.name
            if t.containing.name in (right, left):
                assert (q[6] > 0) == (t.containing.name == right)
    np.testing.assert_allclose(space.difference(res.path.end, q1), 0, atol=1e-6)
