"""What the viewer draws: mesh colours from materials, graph panel labels and legend, time
formatting, collision highlights, --config, and a Ctrl-C at any moment after the address
is printed."""

from __future__ import annotations

import io
import signal
import socket
import sys
import threading

import numpy as np
import pytest

from foliation.cli.main import main
from foliation.problems import load_problem, resolve_problem
from foliation.viewer import display_meshes
from foliation.viewer.geometry import PINOCCHIO_DEFAULT_COLOR, read_dae_mesh
from foliation.viewer.graph_panel import (
    factory_legend,
    neighbourhood,
    panel_html,
    short_transition,
    state_colors,
    state_lines,
)
from foliation.viewer.timeline import Timeline, format_time

WALL_CONFIG = np.zeros(6)  # the UR5 stretched along +x: its upper arm goes through the wall
WALL_PAIR = ("ur5/upper_arm_link_0", "wall/decor_base_0")


@pytest.fixture(scope="module")
def problem():
    return load_problem(resolve_problem("ur5-obstacles")).build()


@pytest.fixture(scope="module")
def ur3():
    return load_problem(resolve_problem("ur3-spheres")).build()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# -- colours ------------------------------------------------------------------------------

def test_ur5_meshes_take_the_colours_of_their_collada_materials(problem):
    meshes = {m.name: m for m in display_meshes(problem.robot.visual_model)}
    arm = [m for n, m in meshes.items() if n.startswith("ur5/")]
    assert arm and all(m.color_source == "file" for m in arm)
    colours = {tuple(np.round(c, 3)) for m in arm for c in
               (m.face_colors if m.face_colors is not None else [m.color])}
    assert len(colours) >= 3  # dark links, blue caps, grey joints: not all one grey
    assert not all(np.allclose(c, PINOCCHIO_DEFAULT_COLOR) for c in colours)
    assert any(c[2] - c[0] > 0.1 for c in colours)  # the UR's blue caps
    # the file's triangles are the mesh pinocchio loaded: same box, same scale
    for m in arm:
        go = problem.robot.visual_model.geometryObjects[m.index]
        v = np.array(go.geometry.vertices()).reshape(-1, 3)
        np.testing.assert_allclose(m.vertices.min(axis=0), v.min(axis=0), atol=1e-4)
        np.testing.assert_allclose(m.vertices.max(axis=0), v.max(axis=0), atol=1e-4)
        assert m.faces.max() < len(m.vertices)
    # colours given with the geometry win: the obstacles' URDF materials
    assert meshes["obstacles/obstacle_base_0"].color_source == "material"
    assert meshes["table/table_base_0"].color[:3] == (1.0, 0.0, 0.0)


def test_read_dae_mesh_colours_each_material(tmp_path):
    dae = tmp_path / "two.dae"
    dae.write_text("""<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <asset><unit meter="0.001"/></asset>
 <library_effects>
  <effect id="r"><profile_COMMON><technique><phong>
   <diffuse><color>1 0 0 1</color></diffuse></phong></technique></profile_COMMON></effect>
  <effect id="b"><profile_COMMON><technique><phong>
   <diffuse><color>0 0 1 1</color></diffuse></phong></technique></profile_COMMON></effect>
 </library_effects>
 <library_materials><material id="R"><instance_effect url="#r"/></material>
  <material id="B"><instance_effect url="#b"/></material></library_materials>
 <library_geometries><geometry id="g"><mesh>
  <source id="p"><float_array id="pa" count="12">0 0 0 1000 0 0 0 1000 0 0 0 1000</float_array></source>
  <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
  <triangles material="red" count="1"><input semantic="VERTEX" source="#v" offset="0"/>
   <p>0 1 2</p></triangles>
  <polylist material="blue" count="1"><input semantic="VERTEX" source="#v" offset="0"/>
   <vcount>4</vcount><p>0 1 3 2</p></polylist>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s"><node><translate>0 0 1000</translate>
  <instance_geometry url="#g"><bind_material><technique_common>
   <instance_material symbol="red" target="#R"/><instance_material symbol="blue" target="#B"/>
  </technique_common></bind_material></instance_geometry></node></visual_scene></library_visual_scenes>
</COLLADA>""")
    v, f, c = read_dae_mesh(dae)
    assert f.shape == (3, 3) and c.shape == (3, 4)  # one triangle, a quad as two
    np.testing.assert_allclose(c[0], [1, 0, 0, 1])
    np.testing.assert_allclose(c[1:], [[0, 0, 1, 1]] * 2)
    np.testing.assert_allclose(v.max(axis=0), [1, 1, 2])  # millimetres, translated by 1 m
    assert read_dae_mesh(tmp_path / "none.dae") is None


def test_objects_and_obstacles_keep_distinct_colours(ur3):
    pytest.importorskip("trimesh", reason="primitives are tessellated by trimesh (extra viewer)")
    from foliation.viewer.viewer import kind_colors, mesh_parts

    defaults = kind_colors(ur3.robot)
    drawn = {}
    for m in display_meshes(ur3.robot.visual_model):
        owner = m.name.split("/", 1)[0]
        drawn[owner] = {p[2] for p in mesh_parts(m, defaults[owner])}
    kinds = {sp.name: sp.kind for sp in ur3.robot.specs}
    objects = [n for n, k in kinds.items() if k == "object"]
    robots = [n for n, k in kinds.items() if k == "robot"]
    assert len(objects) == 2
    a, b = (drawn[n] for n in objects)
    assert a.isdisjoint(b)  # each object its own colour
    for o in objects:
        assert drawn[o].isdisjoint(*(drawn[r] for r in robots))  # and not the robot's


# -- graph panel --------------------------------------------------------------------------

def test_state_labels_do_not_repeat_themselves():
    assert state_lines("grasp", ["grasp"]) == ["grasp"]
    assert state_lines("Grasp", ["grasp", "placement", "placement"]) == ["Grasp", "placement"]
    assert state_lines("ur5/g grasps ball/h : ur5/h grasps box/h", ["ur5/g grasps ball/h"]) == [
        "ur5/g grasps ball/h", "ur5/h grasps box/h"]
    assert state_lines("free | ball/bottom on table/top") == ["free", "| ball/bottom on table/top"]


def test_factory_names_are_shortened_and_explained():
    assert short_transition("ur5/gripper > cube/top | f_01") == "ur5/gripper > cube/top"
    assert short_transition("ur5/gripper < cube/top | 0-0_10") == "ur5/gripper < cube/top"
    assert short_transition("ur5/gripper < cube/top | 0-0 > cube/bottom on table") == (
        "ur5/gripper < cube/top > cube/bottom on table")
    assert short_transition("Loop | f") == "Loop"
    assert short_transition("grasp-ball") == "grasp-ball"
    legend = factory_legend(["ur5/gripper > cube/top | f_01", "Loop | f"])
    for term in ("G > H | PART", "G < H | PART", "`f`", "_01", "_pregrasp", "Loop | PART"):
        assert term in legend
    assert factory_legend(["transit", "grasp-ball"]) == ""


def test_the_panel_of_a_factory_graph_shows_the_state_and_its_neighbours(ur3):
    g = ur3.graph
    colours = state_colors([s.name for s in g.states])
    assert len(set(colours.values())) == len(colours)
    loops, neighbours = neighbourhood(g, "free")
    assert loops == ["Loop | f"]
    assert [n.name for n in neighbours] == ["ur3/gripper grasps sphere0/handle",
                                            "ur3/gripper grasps sphere1/handle"]
    assert neighbours[0].outgoing == ("ur3/gripper > sphere0/handle | f",)
    assert neighbours[0].incoming == ("ur3/gripper < sphere0/handle | 0-0",)
    html = panel_html(g, "free", colours)
    assert "+ ur3/gripper grasps sphere0/handle" in html  # what the neighbour adds
    assert "<title>ur3/gripper grasps sphere0/handle" in html  # full names on hover
    assert "f_pregrasp" not in html  # waypoints hidden behind their chains
    # a waypoint state shows its own legs
    _, around = neighbourhood(g, "ur3/gripper > sphere0/handle | f_pregrasp")
    assert {n.name for n in around} >= {"free", "ur3/gripper > sphere0/handle | f_intersec"}


def test_a_large_factory_graph_is_drawn_around_the_current_state():
    cs = load_problem(resolve_problem("construction-set")).build()
    g = cs.graph
    html = panel_html(g, "free", state_colors([s.name for s in g.states]))
    assert html.count("<svg") == 1  # no picture of all the states
    assert "10 neighbour states, of 84" in html
    assert html.count("<rect") == 11  # the state and its neighbours


# -- time ---------------------------------------------------------------------------------

def test_times_are_shown_with_two_decimals(problem):
    assert format_time(15.439979, "s") == "15.44 s"
    assert format_time(-1e-9) == "0.00"
    tl = Timeline.from_samples(problem.space, [0.0, 15.439979], [problem.q_init, problem.q_init])
    assert tl.describe(15.439979).startswith("**t** = 15.44 / 15.44")


def test_the_time_slider_is_labelled_in_rounded_times(problem):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    from foliation.optimization.trajectory import RetimingOptions, retime
    from foliation.paths.path import StraightPath
    from foliation.viewer import Viewer

    traj = retime(StraightPath(problem.space, problem.q_init, problem.q_goals[0]), problem.space,
                  RetimingOptions(method="trapezoid"))
    with Viewer(problem.robot, problem.space, port=_free_port()) as v:
        v.play(traj, start=False)
        assert v._time_slider.precision == 2
        assert v._time_marks == ("0.00 s", format_time(traj.duration, "s"))
        assert [m.label for m in v._time_slider._marks] == list(v._time_marks)


# -- collisions and --config --------------------------------------------------------------

def test_colliding_bodies_are_painted_red_and_listed(problem):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    from foliation.viewer import Viewer

    with Viewer(problem.robot, problem.space, port=_free_port()) as v:
        own = v.mesh_colors
        assert any(c != [(230, 230, 230)] for c in own.values())
        assert len({c for cs in own.values() for c in cs}) >= 5  # not all white
        v.show(WALL_CONFIG)
        reports = v.show_collisions()
        assert [(r.pair.first, r.pair.second) for r in reports] == [WALL_PAIR]
        assert v.colliding_pairs == [WALL_PAIR]
        assert v.highlighted == ("ur5/upper_arm_link_0", "wall/decor_base_0")
        drawn = v.mesh_colors
        assert drawn["ur5/upper_arm_link_0"] == [(230, 20, 20)] * len(own["ur5/upper_arm_link_0"])
        assert drawn["ur5/forearm_link_0"] == own["ur5/forearm_link_0"]
        assert "ur5/upper_arm_link_0 / wall/decor_base_0" in v._collision_text.content
        v.show(problem.q_init)  # collision-free: the colours come back
        assert v.colliding_pairs == [] and v.mesh_colors == own
        assert "no collision" in v._collision_text.content
        v.show(np.array([3.14, 0, 0, 0, 0, 0]))  # an obstacle fixed to the world
        assert v.highlighted == ("obstacles/l_object_one_0", "ur5/upper_arm_link_0")
        assert v.show_collisions(False) == [] and v.highlighted == ()


def test_config_of_the_wrong_length_is_refused_naming_the_joints(capsys):
    assert main(["view", "ur5-obstacles", "--config", "0, 0, 0"]) == 2
    err = capsys.readouterr().err
    assert "--config: expected nq = 6 numbers" in err and "got 3" in err
    assert "ur5/shoulder_pan_joint" in err and "ur5/wrist_3_joint" in err
    assert main(["view", "ur5-obstacles", "--config", "0 0 zero 0 0 0"]) == 2
    assert "JSON list" in capsys.readouterr().err


def test_config_parses_numbers_and_json_lists(problem):
    from foliation.cli.view import parse_configuration

    for text in ("0.1, -0.2, 0.3, 0, 0, 1", "0.1 -0.2 0.3 0 0 1", "[0.1, -0.2, 0.3, 0, 0, 1]",
                 " 0.1,-0.2 ,0.3 0,0 1 "):
        np.testing.assert_array_equal(parse_configuration(text, problem.space),
                                      [0.1, -0.2, 0.3, 0, 0, 1])


class _Announce(io.StringIO):
    """stdout that delivers SIGINT to this process as soon as the viewer's address is
    written: the signal arrives at the worst moment, before the line is even finished."""

    def write(self, s: str) -> int:
        n = super().write(s)
        if "viewer of" in s:
            signal.raise_signal(signal.SIGINT)
        return n


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(),
                    reason="signal handlers need the main thread")
def test_a_ctrl_c_while_the_address_is_printed_stops_cleanly(monkeypatch, capsys):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    out = _Announce()
    monkeypatch.setattr(sys, "stdout", out)
    assert main(["view", "ur5-obstacles", "--config", "0 0 0 0 0 0",
                 "--port", str(_free_port())]) == 0
    assert "viewer of ur5-obstacles at http://127.0.0.1:" in out.getvalue()
    err = capsys.readouterr().err
    assert "1 colliding pair(s)" in err and "ur5/upper_arm_link_0 / wall/decor_base_0" in err
    assert "viewer stopped" in err
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_the_roadmap_is_coloured_by_state(ur3):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    from foliation.viewer import Viewer

    q = ur3.q_init
    with Viewer(ur3.robot, ur3.space, port=_free_port()) as v:
        v.show_roadmap([q, q], [[0, 1]])
        np.testing.assert_array_equal(v.roadmap_colors, [[40, 170, 90]] * 2)  # no graph: green
        v.show_graph(ur3.graph)
        free = v.state_colors["free"]
        v.show_roadmap([q, q], [[0, 1]])  # states computed: both free
        np.testing.assert_array_equal(v.roadmap_colors, [free] * 2)
        other = v.state_colors["ur3/gripper grasps sphere0/handle"]
        v.show_roadmap([q, q], [[0, 1]], states=["free", "ur3/gripper grasps sphere0/handle"])
        np.testing.assert_array_equal(v.roadmap_colors, [free, other])
        with pytest.raises(ValueError, match="2 nodes"):
            v.show_roadmap([q, q], states=["free"])


def test_roadmap_states_are_computed_within_a_budget(ur3, monkeypatch):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    import foliation.viewer.viewer as vv
    from foliation.viewer import Viewer

    monkeypatch.setattr(vv, "ROADMAP_STATE_BUDGET", -1.0)  # no time at all: every node grey
    with Viewer(ur3.robot, ur3.space, port=_free_port()) as v:
        v.show_graph(ur3.graph)
        v.show_roadmap([ur3.q_init] * 3, [[0, 1], [1, 2]])
        np.testing.assert_array_equal(v.roadmap_colors, [[150, 150, 150]] * 3)
