"""A web viewer for composite robots, configurations, paths and roadmaps (extra ``viewer``).

Runs a `viser <https://viser.studio>`_ server on a local port; open its address in a
browser. The scene shows every robot, object and obstacle with its visual geometry
(collision geometry on a toggle); the side panel has one slider per joint coordinate
(within the joint bounds), a path player (play/pause, time slider, speed, loop; times shown
with two decimals), the current segment's labels, and toggles for the end-effector trace of
the path and the roadmap's end-effector positions.

Meshes are drawn in their colours: a URDF ``<material>`` or a problem file's ``color`` when
given, else the materials of the mesh file (COLLADA diffuse colours); what has no colour
of its own is coloured by the kind of model it belongs to (robots light grey, each object
its own colour, obstacles grey-blue). :meth:`Viewer.show_collisions` paints the bodies of
the colliding pairs of the configuration shown red and lists the pairs in the panel.

Given a constraint graph (:meth:`Viewer.show_graph`), the panel also draws the graph around
the current state (see :mod:`foliation.viewer.graph_panel`): the state of the path's sample
while playing, the state of the configuration after :meth:`Viewer.show`. Each state has a
colour, the same on the roadmap's nodes.

Example::

    from foliation.viewer import Viewer
    v = Viewer(robot, space)          # serves on http://127.0.0.1:8080
    v.show(q)                         # one configuration
    v.play(path)                      # a Path, Trajectory, path file document or samples
    v.show_graph(graph)               # a constraint graph, current state highlighted
    v.show_collisions()               # colliding pairs of the configuration shown, in red
    v.wait()                          # until Ctrl-C

Only the viewer's own page may connect (WebSocket clients of another ``Origin`` are
refused at the handshake, see :mod:`foliation.viewer.guard`; ``allow_origins`` widens
this). Values from the GUI are checked (a joint outside its bounds, a speed or time that is
not a finite number in the slider's range are refused and the widget reset to the last good
value); an error in a GUI handler is logged once, its repeats counted.

Not thread-safe beyond what it does itself: the viewer owns its pinocchio Data and
serializes its own callbacks with a lock.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from foliation.configuration.space import ConfigurationSpace
from foliation.errors import FoliationError, MissingExtraError
from foliation.model.composite import CompositeRobot
from foliation.viewer.geometry import DisplayMesh, display_meshes
from foliation.viewer.graph_panel import factory_legend, panel_html, state_colors
from foliation.viewer.guard import (
    OnceFilter,
    OnceLog,
    OriginPolicy,
    hook_viser_serve,
    origin_guard,
)
from foliation.viewer.timeline import Timeline, format_time

if TYPE_CHECKING:
    from foliation.collision.checker import CollisionReport
    from foliation.manipulation.graph import ConstraintGraph

__all__ = ["Viewer", "default_frame", "kind_colors", "mesh_parts"]

log = logging.getLogger(__name__)
server_log = logging.getLogger("foliation.viewer.server")
"""Where the websockets server of the viewer logs (instead of ``websockets.server``)."""

_COLLISION_RGB = (255, 140, 30)
_COLLIDING_RGB = (230, 20, 20)  # bodies of colliding pairs
_TRACE_RGB = (30, 110, 230)
_ROADMAP_RGB = (40, 170, 90)
_GREY_RGB = (150, 150, 150)
_ROBOT_RGB = (205, 208, 214)  # robot parts without a colour of their own
_ENVIRONMENT_RGB = (180, 186, 204)  # obstacles without a colour of their own
_OBJECT_RGBS = ((242, 142, 43), (78, 121, 167), (89, 161, 79), (176, 122, 161), (237, 201, 72),
                (118, 183, 178), (255, 157, 167), (156, 117, 95))  # objects, in declared order
_FPS = 30.0
ROADMAP_STATE_BUDGET = 2.0
"""Seconds :meth:`Viewer.show_roadmap` spends computing the states of the roadmap's nodes
(about 10 ms a node on a graph of hundreds of states)."""
_SPEED = (0.1, 4.0)  # range of the speed slider


def _viser():
    try:
        import viser
    except ImportError:
        raise MissingExtraError("viser", "viewer") from None
    return viser


def _rgb(color) -> tuple[int, int, int]:
    c = [int(x) for x in np.asarray(color).reshape(-1)[:3]]
    return (c[0], c[1], c[2])


def _slider_marks(marks):
    """Labelled slider marks as viser sends them (its handles have no public setter)."""
    from viser._gui_api import _build_slider_marks

    return _build_slider_marks(marks)


def default_frame(robot: CompositeRobot) -> str:
    """The last frame of the first model of kind ``robot`` (or of the first model)."""
    spec = next((s for s in robot.specs if s.kind == "robot"), robot.specs[0])
    names = [f.name for f in robot.model.frames if f.name.startswith(spec.name + "/")]
    return names[-1] if names else robot.model.frames[robot.model.nframes - 1].name


def _node(name: str) -> str:
    return name.replace("/", ":")


def kind_colors(robot: CompositeRobot) -> dict[str, tuple[int, int, int]]:
    """The colour (RGB, 0..255) of the geometry of each model that has no colour of its
    own: robots light grey, objects one colour each (declared order), environments
    grey-blue."""
    out, k = {}, 0
    for sp in robot.specs:
        if sp.kind == "object":
            out[sp.name] = _OBJECT_RGBS[k % len(_OBJECT_RGBS)]
            k += 1
        else:
            out[sp.name] = _ENVIRONMENT_RGB if sp.kind == "environment" else _ROBOT_RGB
    return out


def mesh_parts(m: DisplayMesh, default_rgb: tuple[int, int, int]
               ) -> list[tuple[np.ndarray, np.ndarray, tuple[int, int, int], float | None]]:
    """The pieces a display mesh is drawn as: ``(vertices, faces, RGB 0..255, opacity or
    None)``, one per colour of its faces (one piece without face colours). ``default_rgb``
    colours a mesh whose :attr:`~DisplayMesh.color_source` is ``"default"``."""
    def rgb_opacity(c) -> tuple[tuple[int, int, int], float | None]:
        return tuple(round(255 * x) for x in c[:3]), (float(c[3]) if c[3] < 1 else None)

    if m.face_colors is None:
        rgb, opacity = rgb_opacity(m.color)
        return [(m.vertices, m.faces, default_rgb if m.color_source == "default" else rgb, opacity)]
    keys, inv = np.unique(m.face_colors, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    out = []
    for k, c in enumerate(keys):
        faces = m.faces[inv == k]
        used, local = np.unique(faces, return_inverse=True)
        out.append((m.vertices[used], local.reshape(-1, 3).astype(np.uint32), *rgb_opacity(c)))
    return out


def _wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(R).coeffs()
    return np.array([w, x, y, z])


class Viewer:
    """Web viewer of a composite robot.

    Args:
        robot: the composite robot (its visual and collision geometry are shown).
        space: its configuration space (for joint bounds and interpolation); default: a
            space on ``robot.model`` with the URDF bounds.
        host: address to serve on (default loopback only).
        port: port to serve on; viser moves to the next free port if it is taken (see
            :attr:`port`).
        show_collision: start with the collision geometry visible.
        frame: frame whose positions the path trace and the roadmap show (default
            :func:`default_frame`).
        camera_position, camera_target: initial camera of new browser tabs (m, world);
            default: looking at the joints of the neutral configuration from the front left.
        allow_origins: web origins (``http://HOST:PORT``, ``https://HOST[:PORT]``) whose pages
            may connect besides the viewer's own; ``"*"`` accepts every origin. By default
            only the viewer's own page (and programs that send no ``Origin``) may connect.

    Raises:
        MissingExtraError: viser is not installed (``pip install 'foliation[viewer]'``).
        UnknownNameError: ``frame`` is not a frame of the robot.
        FoliationError: an entry of ``allow_origins`` is not an origin, or the installed
            viser serves in a way the Origin check cannot hook (the viewer then does not
            start).
    """

    def __init__(self, robot: CompositeRobot, space: ConfigurationSpace | None = None, *,
                 host: str = "127.0.0.1", port: int = 8080, show_collision: bool = False,
                 frame: str | None = None, camera_position: Sequence[float] | None = None,
                 camera_target: Sequence[float] | None = None,
                 allow_origins: Sequence[str] | str = ()):
        policy = OriginPolicy.make(allow_origins, host)
        viser = _viser()
        if policy.any_origin:
            log.warning("viewer: every origin allowed: any web page open in the browser can read "
                        "and drive this viewer")
        self.robot = robot
        self.space = space or ConfigurationSpace(robot.model)
        self.frame = frame or default_frame(robot)
        self._frame_id = robot.frame_id(self.frame)
        self._model = robot.model
        self._data = robot.model.createData()
        self._lock = threading.RLock()
        self._q = self.space.neutral()
        self._timeline: Timeline | None = None
        self._time = 0.0
        self._playing = False
        self._closed = threading.Event()
        self._graph: ConstraintGraph | None = None
        self._graph_stats: dict | None = None
        self._graph_svgs: dict[str | None, str] = {}
        self._graph_html = None
        self._graph_state: str | None = ""
        self._graph_zoom = 1.0
        self._state_colors: dict[str, tuple[int, int, int]] = {}
        self._checker: Any = None  # a CollisionChecker, made when collisions are first shown
        self._collision_check = False
        self._colliding: list[CollisionReport] = []
        self._painted: set[tuple[str, int]] = set()  # (group, geometry index) drawn red
        self._errors = OnceLog(log, logging.ERROR)  # errors in handlers
        self._refused = OnceLog(log, logging.WARNING)  # refused clients and values
        self._good: dict[int, float] = {}  # id(slider) -> last value accepted
        if not any(isinstance(f, OnceFilter) for f in server_log.filters):
            server_log.addFilter(OnceFilter(OnceLog(server_log)))
        banner = io.StringIO()  # viser prints its address banner on stdout: keep stdout clean
        with contextlib.redirect_stdout(banner), \
                hook_viser_serve(origin_guard(policy, self._refused), server_log) as hooked:
            self._server = viser.ViserServer(host=host, port=port, verbose=False)
        log.debug("viser: %s", banner.getvalue().strip())
        self._thread = None
        try:
            if not hooked:
                raise FoliationError(
                    f"viser {getattr(viser, '__version__', '?')} does not start its server the "
                    "way foliation hooks to check the Origin of WebSocket clients; install "
                    "viser 1.1.1 (pip install 'viser==1.1.1')")
            # errors of message handlers on viser's event loop: once, not per message
            self._server.get_event_loop().set_exception_handler(self._on_loop_error)
            self._server.scene.set_up_direction("+z")
            self._geoms: list[tuple[pin.GeometryModel, pin.GeometryData, list]] = []
            self._boxes: list[tuple[int, np.ndarray, str]] = []  # visual mesh boxes, for the camera
            self._shown: dict[str, tuple[str, ...]] = {}
            # group -> geometry index -> (mesh handle, its own colour)
            self._colors: dict[str, dict[int, list[tuple[Any, tuple[int, ...]]]]] = {}
            with self._server.atomic():
                self._server.scene.add_grid("/grid", width=4.0, height=4.0, cell_size=0.25,
                                            section_size=1.0, plane="xy")
                self._add_geometry("visual", robot.visual_model, None, True)
                self._add_geometry("collision", robot.collision_model, _COLLISION_RGB, show_collision)
            pos, target = self._auto_camera()
            self._server.initial_camera.position = tuple(float(x) for x in (camera_position or pos))
            self._server.initial_camera.look_at = tuple(float(x) for x in (camera_target or target))
            self._build_gui(show_collision)
            self.show(self._q)
        except BaseException:
            self.close()  # do not leave a server running behind an error
            raise
        self._thread = threading.Thread(target=self._run, name="foliation-viewer", daemon=True)
        self._thread.start()

    # -- properties -----------------------------------------------------------------------
    @property
    def host(self) -> str:
        return self._server.get_host()

    @property
    def port(self) -> int:
        """The port actually served."""
        return int(self._server.get_port())

    @property
    def url(self) -> str:
        """Address to open in a browser."""
        host = self.host
        host = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{host}:{self.port}"

    @property
    def shown_geometries(self) -> dict[str, tuple[str, ...]]:
        """Names of the geometry objects in the scene, by group (``visual``, ``collision``)."""
        return dict(self._shown)

    @property
    def configuration(self) -> np.ndarray:
        """The configuration shown, shape ``(nq,)`` (a copy)."""
        return self._q.copy()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed.is_set()

    # -- scene ----------------------------------------------------------------------------
    def _auto_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """A camera framing the robots' visual geometry (all geometry if there is no robot)
        in the current configuration, from the side (-y) and above."""
        robots = {sp.name for sp in self.robot.specs if sp.kind == "robot"}
        gm, gd, _ = self._geoms[0]
        pin.forwardKinematics(self._model, self._data, self._q)
        pin.updateGeometryPlacements(self._model, self._data, gm, gd)
        pts = [np.zeros((1, 3))]
        for i, corners, owner in self._boxes:
            if not robots or owner in robots:
                M = gd.oMg[i]
                pts.append(corners @ np.array(M.rotation).T + np.array(M.translation))
        box = np.vstack(pts)
        lo, hi = box.min(axis=0), box.max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.3)
        direction = np.array([-0.25, -1.0, 0.55])
        return centre + 3.2 * radius * direction / np.linalg.norm(direction), centre

    def _add_geometry(self, group: str, gm: pin.GeometryModel, rgb, visible: bool) -> None:
        scene = self._server.scene
        root = scene.add_frame(f"/{group}", show_axes=False, visible=visible)
        defaults = kind_colors(self.robot)
        handles = []
        for m in display_meshes(gm):
            owner = m.name.split("/", 1)[0]
            parts = mesh_parts(m, defaults.get(owner, _ROBOT_RGB))
            for k, (v, f, color, opacity) in enumerate(parts):
                if rgb:
                    color, opacity = rgb, 0.55
                name = f"/{group}/{_node(m.name)}" + (f"/part{k}" if len(parts) > 1 else "")
                h = scene.add_mesh_simple(name, v.astype(np.float32), f, color=color, opacity=opacity,
                                          flat_shading=m.kind in ("Box", "OcTree"),
                                          side="double" if rgb else "front")
                handles.append((m.index, h))
                self._colors.setdefault(group, {}).setdefault(m.index, []).append((h, tuple(color)))
            if group == "visual":
                lo, hi = m.vertices.min(axis=0), m.vertices.max(axis=0)
                corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                    for z in (lo[2], hi[2])])
                self._boxes.append((m.index, corners, owner))
        self._geoms.append((gm, gm.createData(), handles))
        self._shown[group] = tuple(dict.fromkeys(gm.geometryObjects[i].name for i, _ in handles))
        setattr(self, f"_{group}_root", root)

    @property
    def mesh_colors(self) -> dict[str, list[tuple[int, int, int]]]:
        """The colours (RGB, 0..255) the visual geometry is drawn in now, by geometry object
        name (several when its mesh file has several materials; red for the bodies of
        colliding pairs, see :meth:`show_collisions`)."""
        gm = self.robot.visual_model
        return {gm.geometryObjects[i].name: [_rgb(h.color) for h, _ in hs]
                for i, hs in self._colors.get("visual", {}).items()}

    @property
    def highlighted(self) -> tuple[str, ...]:
        """Names of the visual geometry objects drawn red as bodies of colliding pairs."""
        gm = self.robot.visual_model
        return tuple(sorted(gm.geometryObjects[i].name for g, i in self._painted if g == "visual"))

    def _update_scene(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self._model, self._data, q)
        pin.updateFramePlacements(self._model, self._data)
        with self._server.atomic():
            for gm, gd, handles in self._geoms:
                pin.updateGeometryPlacements(self._model, self._data, gm, gd)
                for i, h in handles:
                    M = gd.oMg[i]
                    h.position = np.array(M.translation)
                    h.wxyz = _wxyz(M.rotation)

    def _frame_positions(self, qs: np.ndarray) -> np.ndarray:
        data = self._model.createData()
        out = np.empty((len(qs), 3))
        for k, q in enumerate(qs):
            pin.framesForwardKinematics(self._model, data, np.asarray(q, dtype=float))
            out[k] = data.oMf[self._frame_id].translation
        return out

    # -- GUI ------------------------------------------------------------------------------
    def _build_gui(self, show_collision: bool) -> None:
        gui = self._server.gui
        with gui.add_folder("Scene"):
            self._cb_visual = gui.add_checkbox("visual geometry", True)
            self._cb_collision = gui.add_checkbox("collision geometry", show_collision)
            self._cb_trace = gui.add_checkbox("path trace", True, disabled=True,
                                              hint=f"positions of {self.frame} along the path")
            self._cb_roadmap = gui.add_checkbox("roadmap", False, disabled=True,
                                                hint=f"roadmap nodes: positions of {self.frame}"
                                                " (coloured by state with a constraint graph)")
            self._cb_collisions = gui.add_checkbox(
                "highlight collisions", False,
                hint="bodies of the colliding pairs of the configuration shown in red")
            self._collision_text = gui.add_markdown("", visible=False)
        self._on(self._cb_visual, "visual geometry",
                 lambda: self._set_visible("_visual_root", self._cb_visual.value))
        self._on(self._cb_collision, "collision geometry",
                 lambda: self._set_visible("_collision_root", self._cb_collision.value))
        self._on(self._cb_trace, "path trace", lambda: self._set_visible("_trace", self._cb_trace.value))
        self._on(self._cb_roadmap, "roadmap",
                 lambda: self._set_visible("_roadmap", self._cb_roadmap.value))
        self._on(self._cb_collisions, "highlight collisions",
                 lambda: self.show_collisions(bool(self._cb_collisions.value)))
        self._trace = None
        self._roadmap = None
        with gui.add_folder("Path"):
            self._play_button = gui.add_button("play", icon=None, disabled=True)
            self._time_slider = gui.add_slider("time", 0.0, 1.0, 0.001, 0.0, disabled=True)
            self._speed = gui.add_slider("speed", *_SPEED, 0.1, 1.0,
                                         hint="playback rate: path parameter units or seconds per second")
            self._loop = gui.add_checkbox("loop", True)
            self._label = gui.add_markdown("no path loaded")
        self._speed_value = 1.0  # the speed played at: the slider's last good value
        self._loop_value = True
        self._good[id(self._speed)] = self._speed_value
        self._good[id(self._time_slider)] = 0.0
        self._play_button.on_click(self._guarded("play button",
                                                 lambda: self.pause() if self._playing else self.resume()))
        self._on(self._time_slider, "time slider", self._on_time)
        self._on(self._speed, "speed slider", self._on_speed)
        self._on(self._loop, "loop", self._on_loop)
        self._joint_sliders: list[tuple[int, Any]] = []
        self._bounds: dict[int, tuple[float, float, str]] = {}  # id(slider) -> range, label
        with gui.add_folder("Configuration", expand_by_default=False):
            lo, hi = self.space.lower, self.space.upper
            for ji in self.space.joints:
                # one slider per bounded vector coordinate: an angle or a position
                coords: list[tuple[int, str]] = [
                    (k, ji.name if ji.nq == 1 else f"{ji.name}.{'xyz'[k - ji.q_offset]}")
                    for k in range(ji.q_vector.start, ji.q_vector.stop)]
                for idx, label in coords:
                    a, b = lo[idx], hi[idx]
                    if not (math.isfinite(a) and math.isfinite(b)) or b <= a:
                        continue
                    s = gui.add_slider(label, float(a), float(b), float((b - a) / 1000),
                                       float(np.clip(self._q[idx], a, b)))
                    self._on(s, f"joint slider {label}", lambda i=idx, h=s: self._on_joint(i, h))
                    self._joint_sliders.append((idx, s))
                    self._bounds[id(s)] = (float(a), float(b), label)
                    self._good[id(s)] = float(s.value)

    def _guarded(self, name: str, fn):
        """A GUI callback running ``fn()``: an error is logged once (then counted), never
        raised into viser, which would print it for every message."""
        def callback(_event=None) -> None:
            try:
                fn()
            except Exception as exc:
                self._errors.report(f"GUI handler {name!r}", "viewer: GUI handler %r failed: %s",
                                    name, exc, exc_info=exc)
        return callback

    def _on(self, handle, name: str, fn) -> None:
        handle.on_update(self._guarded(name, fn))

    def _on_loop_error(self, loop, context: dict) -> None:
        """Exception handler of viser's event loop (an error in a message handler)."""
        exc = context.get("exception")
        kind = type(exc).__name__ if exc is not None else "error"
        self._errors.report(f"message handler ({kind})", "viewer: a client message failed: %s",
                            exc if exc is not None else context.get("message"), exc_info=exc)

    def _accept(self, handle, name: str, lo: float, hi: float) -> float | None:
        """The slider's value if it is a finite number in ``[lo, hi]``; else ``None``, and the
        slider is reset to its last good value."""
        value = handle.value
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if math.isfinite(v) and lo <= v <= hi:
            self._good[id(handle)] = v
            return v
        self._refused.report(f"refused {name} values", "viewer: refused %s value %r (not a "
                             "number in %g..%g)", name, value, lo, hi)
        good = self._good.get(id(handle))
        if good is not None:
            handle.value = good  # tells every client; its callback sees a good value again
        return None

    def _set_visible(self, attr: str, value: bool) -> None:
        h = getattr(self, attr, None)
        if h is not None:
            h.visible = bool(value)

    def _on_joint(self, idx: int, handle) -> None:
        with self._lock:
            lo, hi, label = self._bounds[id(handle)]
            v = self._accept(handle, f"joint {label}", lo, hi)
            if v is None or abs(v - self._q[idx]) < 1e-12:
                return  # refused, or the echo of a programmatic update
            q = self._q.copy()
            q[idx] = v
            self._playing = False
            self._play_button.label = "play"
            self._apply(q, sync_sliders=False)

    def _on_time(self) -> None:
        with self._lock:
            T = self._timeline.duration if self._timeline is not None else 0.0
            v = self._accept(self._time_slider, "time", 0.0, max(T, 1e-6))
            if v is None or self._timeline is None or abs(v - self._time) < 1e-9:
                return
            self._set_time(v, sync_slider=False)

    def _on_speed(self) -> None:
        with self._lock:
            v = self._accept(self._speed, "speed", *_SPEED)
            if v is not None:
                self._speed_value = v

    def _on_loop(self) -> None:
        with self._lock:
            self._loop_value = bool(self._loop.value)

    @property
    def speed(self) -> float:
        """The playback speed (the speed slider's last good value)."""
        return self._speed_value

    @property
    def errors(self) -> dict[str, int]:
        """Errors in GUI and message handlers so far, by kind (each logged once)."""
        return self._errors.counts

    @property
    def refused(self) -> dict[str, int]:
        """Connections and GUI values refused so far, by kind (each logged once)."""
        return self._refused.counts

    # -- public API -----------------------------------------------------------------------
    def show(self, q) -> None:
        """Show configuration ``q`` (shape ``(nq,)``); pauses playback."""
        q = self.space.check(q)
        with self._lock:
            self._playing = False
            self._play_button.label = "play"
            self._apply(q)
            if self._graph is not None:
                self._highlight(self._state_of(q))

    def show_collisions(self, enabled: bool = True) -> list[CollisionReport]:
        """Paint the bodies of the colliding pairs red and list the pairs in the panel, for
        the configuration shown and every one shown after (slider, playback) until called
        with ``enabled=False``; the "highlight collisions" checkbox does the same.

        A body is the visual geometry of the link that carries a colliding collision
        geometry (for geometry fixed to the world, the visual geometry of the same name);
        the colliding collision geometries are painted too. All the robot's collision
        pairs are checked (:meth:`CollisionChecker.all_collisions
        <foliation.collision.checker.CollisionChecker.all_collisions>`).

        Returns:
            the colliding pairs of the configuration shown (empty when disabled).
        """
        with self._lock:
            self._collision_check = bool(enabled)
            if bool(self._cb_collisions.value) != self._collision_check:
                self._cb_collisions.value = self._collision_check
            self._update_collisions()
            return list(self._colliding)

    @property
    def colliding_pairs(self) -> list[tuple[str, str]]:
        """The colliding pairs highlighted, as geometry names (empty when not highlighting)."""
        return [(r.pair.first, r.pair.second) for r in self._colliding]

    def _bodies(self, reports: Sequence[CollisionReport]) -> set[tuple[str, int]]:
        """(group, geometry index) of what the colliding pairs paint red."""
        cm, vm = self.robot.collision_model, self.robot.visual_model
        out: set[tuple[str, int]] = set()
        for r in reports:
            for name in (r.pair.first, r.pair.second):
                if not cm.existGeometryName(name):
                    continue
                i = cm.getGeometryId(name)
                out.add(("collision", i))
                go = cm.geometryObjects[i]
                for j, vo in enumerate(vm.geometryObjects):
                    if vo.name == name or (go.parentJoint != 0 and vo.parentJoint == go.parentJoint
                                           and vo.parentFrame == go.parentFrame):
                        out.add(("visual", j))
        return out

    def _update_collisions(self) -> None:
        if self._collision_check:
            if self._checker is None:
                from foliation.collision.checker import CollisionChecker

                self._checker = CollisionChecker(self.robot)
            self._colliding = self._checker.all_collisions(self._q)
        else:
            self._colliding = []
        painted = self._bodies(self._colliding)
        for group, i in painted ^ self._painted:
            for h, own in self._colors.get(group, {}).get(i, []):
                h.color = _COLLIDING_RGB if (group, i) in painted else own
        self._painted = painted
        self._collision_text.visible = self._collision_check
        if self._collision_check:
            n = len(self._colliding)
            lines = [f"**{n} colliding pair{'s' if n != 1 else ''}**" if n else "**no collision**"]
            lines += [f"{r.pair.first} / {r.pair.second}" for r in self._colliding[:20]]
            if n > 20:
                lines.append(f"and {n - 20} more")
            self._collision_text.content = "  \n".join(lines)

    def show_graph(self, graph, stats: dict | None = None) -> None:
        """Draw a constraint graph in the side panel around the current state.

        The current state in the middle, its neighbour states (one chain or transition
        away) around it with what they add or release, full names on hover; a graph of a
        few states is drawn whole too. A zoom slider widens the picture (the panel
        scrolls), and a legend explains the graph factory's names when the graph uses them.

        Args:
            graph: a :class:`~foliation.manipulation.graph.ConstraintGraph` over this
                viewer's configuration space.
            stats: optional per-transition statistics (a path file's
                ``stats.transitions``), written on the arrows of a whole graph.
        """
        if graph.space.nq != self.space.nq:
            raise ValueError(f"the graph is over {graph.space.nq} coordinates, the viewer {self.space.nq}")
        with self._lock:
            self._graph, self._graph_stats, self._graph_svgs = graph, stats, {}
            order = [s.name for s in graph.states if not s.waypoint]
            self._state_colors = state_colors(order + [s.name for s in graph.states if s.waypoint])
            if self._graph_html is None:
                gui = self._server.gui
                with gui.add_folder("Constraint graph"):
                    self._graph_zoom_slider = gui.add_slider(
                        "graph zoom", 1.0, 4.0, 0.25, 1.0,
                        hint="width of the graph picture, in panel widths (the panel scrolls)")
                    self._good[id(self._graph_zoom_slider)] = 1.0
                    self._graph_html = gui.add_html("")
                    self._graph_legend = gui.add_markdown("")
                self._on(self._graph_zoom_slider, "graph zoom", self._on_graph_zoom)
            legend = factory_legend([t.name for t in graph.transitions])
            self._graph_legend.content = legend
            self._graph_legend.visible = bool(legend)
            self._graph_state = ""
            state = None
            if self._timeline is not None:
                state = self._timeline_state(self._time)
            if state is None:
                state = self._state_of(self._q)
            self._highlight(state)

    def _on_graph_zoom(self) -> None:
        with self._lock:
            v = self._accept(self._graph_zoom_slider, "graph zoom", 1.0, 4.0)
            if v is None or v == self._graph_zoom:
                return
            self._graph_zoom, self._graph_svgs = v, {}
            state, self._graph_state = self._graph_state, ""
            self._highlight(state)

    @property
    def graph_picture(self) -> str | None:
        """The HTML of the constraint-graph panel as shown (SVG pictures inside; ``None``
        before :meth:`show_graph`)."""
        return self._graph_html.content if self._graph_html is not None else None

    @property
    def graph_legend(self) -> str:
        """The legend of the graph factory's names shown under the graph ("" if none)."""
        return self._graph_legend.content if self._graph_html is not None else ""

    @property
    def graph_state(self) -> str | None:
        """The state highlighted in the constraint graph (``None``: none)."""
        return self._graph_state or None

    @property
    def state_colors(self) -> dict[str, tuple[int, int, int]]:
        """The colour (RGB, 0..255) of each state of the graph shown (panel and roadmap)."""
        return dict(self._state_colors)

    def _state_of(self, q: np.ndarray) -> str | None:
        if self._graph is None:
            return None
        try:
            return self._graph.state_of(q).name
        except Exception:
            return None

    def _timeline_state(self, t: float) -> str | None:
        tl = self._timeline
        if tl is None:
            return None
        st = tl.state_at(t)
        if st is None:
            i = tl.segment_index(t)
            st = tl.segments[i].state if i is not None else None
        return st

    def _graph_svg(self, state: str | None) -> str:
        svg = self._graph_svgs.get(state)
        if svg is None:
            assert self._graph is not None  # show_graph() set it before drawing
            svg = panel_html(self._graph, state, self._state_colors, self._graph_stats,
                             self._graph_zoom)
            self._graph_svgs[state] = svg
        return svg

    def _highlight(self, state: str | None) -> None:
        if self._graph_html is None or state == self._graph_state:
            return
        self._graph_state = state
        self._graph_html.content = self._graph_svg(state)

    def _apply(self, q: np.ndarray, sync_sliders: bool = True) -> None:
        self._q = np.array(q, dtype=float)
        self._update_scene(self._q)
        if self._collision_check:
            self._update_collisions()
        if sync_sliders:
            for idx, s in self._joint_sliders:
                lo, hi, _ = self._bounds[id(s)]
                v = float(np.clip(self._q[idx], lo, hi))
                self._good[id(s)] = v
                if not abs(s.value - v) <= 1e-12:  # also when the slider holds a refused value
                    s.value = v

    def play(self, path: Any, *, step: float = 0.01, start: bool = True) -> Timeline:
        """Load ``path`` into the player and start playing it (returns at once).

        Args:
            path: a foliation :class:`~foliation.paths.path.Path` (played along its
                parameter), a :class:`~foliation.optimization.trajectory.Trajectory`
                (along time), a path file document (its samples and segment labels),
                ``{"t": ..., "q": ...}`` samples or a ``(t, q)`` pair.
            step: path parameter step of the trace when ``path`` is a Path.
            start: start playing (else stay at the start, paused).

        Returns:
            the :class:`Timeline` being played.
        """
        tl = Timeline.make(self.space, path, step)
        trace = self._frame_positions(tl.q)
        with self._lock:
            self._timeline = tl
            T = tl.duration
            self._time_slider.max = max(T, 1e-6)
            self._time_slider.step = 0.01 if T >= 0.1 else max(T / 100, 1e-6)
            self._time_slider.precision = 2 if T >= 0.1 else 4  # 2 decimals but for tiny paths
            # the slider's ends are labelled "0.00 s" and "15.44 s", not with 6 decimals
            self._time_marks = (format_time(0.0, tl.unit), format_time(T, tl.unit))
            try:
                self._time_slider._marks = _slider_marks(((0.0, self._time_marks[0]),
                                                          (max(T, 1e-6), self._time_marks[1])))
            except Exception as exc:  # another viser: its own end labels
                log.debug("viewer: time slider marks not set: %s", exc)
            self._time_slider.disabled = False
            self._play_button.disabled = False
            if self._trace is not None:
                self._trace.remove()
            self._trace = None
            if len(trace) >= 2:
                pts = np.stack([trace[:-1], trace[1:]], axis=1).astype(np.float32)
                self._trace = self._server.scene.add_line_segments(
                    "/path_trace", pts, _TRACE_RGB, thickness=3.0, thickness_units="screen",
                    visible=self._cb_trace.value)
                self._cb_trace.disabled = False
            self._time = -1.0
            self._set_time(0.0)
            self._playing = start
            self._play_button.label = "pause" if start else "play"
        return tl

    def show_roadmap(self, nodes: Sequence[Sequence[float]], edges: Sequence[Sequence[int]] = (),
                     visible: bool = True, states: Sequence[str | None] | None = None) -> None:
        """Show the roadmap: ``nodes`` (configurations, shape ``(n, nq)``) as the positions of
        :attr:`frame`, and ``edges`` (index pairs) as segments between them.

        With a constraint graph (:meth:`show_graph`), nodes and edges are coloured by state
        (:attr:`state_colors`; an edge between two states, or a node in none, is grey):
        ``states`` gives each node's state name, else each node's state is computed
        (``ConstraintGraph.state_of``, for as many nodes as :data:`ROADMAP_STATE_BUDGET`
        seconds allow: the others stay grey). Without a graph they are green.
        """
        qs = np.array([self.space.check(q, f"roadmap node {i}") for i, q in enumerate(nodes)])
        if qs.size == 0:
            return
        if states is not None and len(states) != len(qs):
            raise ValueError(f"show_roadmap: {len(states)} states for {len(qs)} nodes")
        pos = self._frame_positions(qs)
        with self._lock:
            if self._graph is not None and states is None:
                states = self._states_within_budget(qs)
            node_rgb = self._roadmap_colors(states, len(qs))
            if self._roadmap is not None:
                self._roadmap.remove()
            self._roadmap = self._server.scene.add_frame("/roadmap", show_axes=False, visible=visible)
            self._server.scene.add_point_cloud("/roadmap/nodes", pos.astype(np.float32), node_rgb,
                                               point_size=0.01, point_shape="circle")
            e = np.array([[a, b] for a, b in edges if a != b], dtype=int).reshape(-1, 2)
            if len(e):
                pts = np.stack([pos[e[:, 0]], pos[e[:, 1]]], axis=1).astype(np.float32)
                same = np.all(node_rgb[e[:, 0]] == node_rgb[e[:, 1]], axis=1)
                seg = np.where(same[:, None], node_rgb[e[:, 0]], np.array(_GREY_RGB, np.uint8))
                colors = np.repeat(seg[:, None, :], 2, axis=1)
                self._server.scene.add_line_segments("/roadmap/edges", pts, colors,
                                                     thickness=1.0, thickness_units="screen")
            self._roadmap_node_colors = node_rgb
            self._cb_roadmap.disabled = False
            self._cb_roadmap.value = visible

    def _states_within_budget(self, qs: np.ndarray) -> list[str | None]:
        """The state of each configuration, ``None`` for those beyond the time budget."""
        out: list[str | None] = []
        start = time.monotonic()
        for k, q in enumerate(qs):
            if time.monotonic() - start > ROADMAP_STATE_BUDGET:
                log.info("viewer: states of %d of the %d roadmap nodes computed within %g s; "
                         "the others are drawn grey", k, len(qs), ROADMAP_STATE_BUDGET)
                return out + [None] * (len(qs) - k)
            out.append(self._state_of(q))
        return out

    def _roadmap_colors(self, states, n: int) -> np.ndarray:
        """RGB (uint8) per roadmap node: its state's colour, grey in no state; green
        without a graph."""
        if states is None or self._graph is None:
            return np.tile(np.array(_ROADMAP_RGB, np.uint8), (n, 1))
        return np.array([self._state_colors.get(s, _GREY_RGB) if s else _GREY_RGB for s in states],
                        dtype=np.uint8).reshape(n, 3)

    @property
    def roadmap_colors(self) -> np.ndarray | None:
        """The colours of the roadmap's nodes as drawn, shape ``(n, 3)`` RGB (``None``
        before :meth:`show_roadmap`)."""
        c = getattr(self, "_roadmap_node_colors", None)
        return None if c is None else c.copy()

    def pause(self) -> None:
        with self._lock:
            self._playing = False
            self._play_button.label = "play"

    def resume(self) -> None:
        with self._lock:
            if self._timeline is None:
                return
            if self._time >= self._timeline.duration:
                self._set_time(0.0)
            self._playing = True
            self._play_button.label = "pause"

    def seek(self, t: float) -> None:
        """Show the loaded path at ``t`` (its time or parameter; clamped to the path)."""
        if not math.isfinite(float(t)):
            raise ValueError(f"seek: the time must be a finite number, got {t!r}")
        with self._lock:
            if self._timeline is not None:
                self._set_time(t)

    def _set_time(self, t: float, sync_slider: bool = True) -> None:
        tl = self._timeline
        if tl is None:
            return
        t = min(max(float(t), 0.0), tl.duration)
        self._time = t
        self._apply(tl.at(t))
        self._good[id(self._time_slider)] = t
        if sync_slider and not abs(self._time_slider.value - t) <= 1e-9:
            self._time_slider.value = t
        self._label.content = tl.describe(t)
        if self._graph is not None:
            self._highlight(self._timeline_state(t))

    def _run(self) -> None:
        last = time.monotonic()
        while not self._closed.wait(1.0 / _FPS):
            now = time.monotonic()
            elapsed, last = now - last, now
            with self._lock:
                if not self._playing or self._timeline is None:
                    continue
                T = self._timeline.duration
                t = self._time + elapsed * self._speed_value
                if t >= T:
                    if self._loop_value and T > 0:
                        t = 0.0 if self._time >= T else T
                    else:
                        t = T
                        self._playing = False
                        self._play_button.label = "play"
                try:
                    self._set_time(t)
                except Exception as exc:
                    self._errors.report("playback", "viewer: playback failed: %s", exc, exc_info=exc)
                    self._playing = False
                    self._play_button.label = "play"

    def wait(self) -> None:
        """Block until :meth:`close` (or Ctrl-C, which raises KeyboardInterrupt)."""
        while not self._closed.wait(0.5):
            pass

    def close(self) -> None:
        """Stop playback and the server (and log how many repeated errors were not logged)."""
        first = not self._closed.is_set()
        self._closed.set()
        if (self._thread is not None and self._thread.is_alive()
                and self._thread is not threading.current_thread()):
            self._thread.join(timeout=5)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # viser prints "Server stopped"
                self._server.stop()
        except Exception:
            pass
        if first:
            self._errors.summary()
            self._refused.summary()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
