"""The web viewer: timelines and labels, meshes of geometry objects, the Viewer API, and
`foliation view` rendered in headless Chromium (the scene is drawn, the path slider is there).
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from foliation.cli.main import main
from foliation.errors import MissingExtraError, PathFileError
from foliation.optimization.trajectory import RetimingOptions, retime
from foliation.paths.path import PathVector, StraightPath
from foliation.problems import load_problem, resolve_problem
from foliation.viewer import Timeline, default_frame, display_meshes
from foliation.viewer.geometry import geometry_mesh

CHROMIUM = Path("/usr/bin/chromium")
SCREENSHOT_OUT = os.environ.get("FOLIATION_VIEWER_SCREENSHOT")  # keep the screenshot there


@pytest.fixture(scope="module")
def problem():
    return load_problem(resolve_problem("ur5-obstacles")).build()


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("view") / "path.json"
    assert main(["solve", "ur5-obstacles", "--seed", "0", "-o", str(out), "--roadmap", "-q"]) == 0
    return out


def _three_piece_path(problem) -> PathVector:
    q0 = problem.q_init
    q2 = problem.q_goals[0]
    q1 = problem.space.interpolate(q0, q2, 0.4)
    q1[1] += 0.2
    return PathVector(problem.space, [StraightPath(problem.space, q0, q1),
                                      StraightPath(problem.space, q1, q2),
                                      StraightPath(problem.space, q2, q0)])


# -- timeline -----------------------------------------------------------------------------

def test_timeline_from_path_evaluates_the_path(problem):
    path = _three_piece_path(problem)
    tl = Timeline.make(problem.space, path)
    assert tl.duration == pytest.approx(path.length)
    assert len(tl.segments) == 3
    for t in np.linspace(0, path.length, 17):
        assert problem.space.distance(tl.at(t), path(t)) < 1e-12
    assert tl.segment_index(0.0) == 0 and tl.segment_index(path.length) == 2


def test_timeline_from_samples_interpolates_on_the_manifold(problem):
    path = _three_piece_path(problem)
    t, q = path.sample(0.05)
    tl = Timeline.make(problem.space, (t, q))
    mid = 0.5 * (t[3] + t[4])
    assert problem.space.distance(tl.at(mid), problem.space.interpolate(q[3], q[4], 0.5)) < 1e-12
    assert problem.space.distance(tl.at(-1.0), q[0]) == 0 and problem.space.distance(tl.at(1e9), q[-1]) == 0


def test_timeline_shows_segment_labels_when_present(problem, solved):
    doc = json.loads(solved.read_text())
    n = len(doc["segments"])
    doc["segments"] = [dict(g, transition=f"transit-{i}", state="free" if i % 2 else "grasp")
                       for i, g in enumerate(doc["segments"])]
    doc["samples"]["states"] = [f"s{k % 3}" for k in range(len(doc["samples"]["t"]))]
    tl = Timeline.make(problem.space, doc)
    g = doc["segments"][1]
    text = tl.describe(0.5 * (g["t0"] + g["t1"]))
    assert f"segment** 2 / {n}" in text and "transit-1" in text and "free" in text
    plain = Timeline.make(problem.space, json.loads(solved.read_text()))
    assert "transition" not in plain.describe(0.0) and "segment** 1" in plain.describe(0.0)


def test_timeline_from_trajectory_runs_in_seconds(problem):
    traj = retime(_three_piece_path(problem), problem.space, RetimingOptions(method="trapezoid"),
                  transitions=["a", None, "c"])
    tl = Timeline.make(problem.space, traj)
    assert tl.unit == "s" and tl.duration == pytest.approx(traj.duration)
    assert "**transition** a" in tl.describe(0.0)


def test_timeline_rejects_bad_input(problem, solved):
    doc = json.loads(solved.read_text())
    doc["layout"] = doc["layout"][:-1]
    with pytest.raises(PathFileError, match="do not match"):
        Timeline.make(problem.space, doc)
    with pytest.raises(PathFileError, match="shape"):
        Timeline.make(problem.space, ([0.0, 1.0], [[0.0] * 3, [0.0] * 3]))
    with pytest.raises(TypeError, match="play"):
        Timeline.make(problem.space, 42)


# -- meshes -------------------------------------------------------------------------------

def test_every_geometry_object_has_a_mesh(problem):
    pytest.importorskip("trimesh", reason="primitives are tessellated by trimesh (extra viewer)")
    for gm in (problem.robot.visual_model, problem.robot.collision_model):
        meshes = display_meshes(gm)
        assert [m.index for m in meshes] == list(range(gm.ngeoms))
        for m in meshes:
            assert m.vertices.ndim == 2 and m.vertices.shape[1] == 3 and len(m.faces) > 0
            assert m.faces.max() < len(m.vertices) and np.all(np.isfinite(m.vertices))


@pytest.mark.parametrize("make, extent", [
    (lambda coal: coal.Box(0.2, 0.4, 0.6), [0.1, 0.2, 0.3]),
    (lambda coal: coal.Sphere(0.25), [0.25, 0.25, 0.25]),
    (lambda coal: coal.Cylinder(0.1, 0.8), [0.1, 0.1, 0.4]),
    (lambda coal: coal.Capsule(0.1, 0.8), [0.1, 0.1, 0.5]),
    (lambda coal: coal.Cone(0.1, 0.8), [0.1, 0.1, 0.4]),
    (lambda coal: coal.Ellipsoid(0.1, 0.2, 0.3), [0.1, 0.2, 0.3]),
])
def test_primitive_meshes_have_the_primitive_extent(make, extent):
    pytest.importorskip("trimesh", reason="primitives are tessellated by trimesh (extra viewer)")
    import coal

    v, f = geometry_mesh(make(coal))
    np.testing.assert_allclose(np.max(np.abs(v), axis=0), extent, rtol=0.02)
    assert f.shape[1] == 3


def test_default_frame_is_the_last_frame_of_the_robot(problem):
    assert default_frame(problem.robot) == "ur5/tool0"


# -- Viewer API ---------------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_viewer_api_shows_and_plays(problem, solved):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    from foliation.viewer import Viewer

    path = _three_piece_path(problem)
    with Viewer(problem.robot, problem.space, port=_free_port()) as v:
        assert v.url.startswith("http://127.0.0.1:")
        v.show(problem.q_goals[0])
        assert problem.space.distance(v.configuration, problem.q_goals[0]) == 0
        v.play(path, start=False)
        v.seek(1.0)
        assert problem.space.distance(v.configuration, path(1.0)) < 1e-12
        v.resume()
        time.sleep(0.3)  # the playback thread advances the time
        v.pause()
        assert problem.space.distance(v.configuration, path(1.0)) > 1e-6
        doc = json.loads(solved.read_text())
        v.play(doc)
        v.show_roadmap(doc["roadmap"]["nodes"], doc["roadmap"]["edges"])
        v.play(retime(path, problem.space, RetimingOptions(method="trapezoid")))
        with pytest.raises(Exception, match="coordinates"):
            v.show([0.0])


@pytest.fixture(scope="module")
def grasp_ball(tmp_path_factory):
    out = tmp_path_factory.mktemp("view-grasp") / "path.json"
    assert main(["solve", "grasp-ball", "--seed", "1", "-o", str(out), "-q"]) == 0
    return load_problem(resolve_problem("grasp-ball")).build(), out


def test_viewer_draws_the_constraint_graph_with_the_current_state(grasp_ball):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    from foliation.viewer import Viewer

    problem, solved = grasp_ball
    doc = json.loads(solved.read_text())
    states = doc["samples"]["states"]
    k = states.index("grasp")  # the first sample with the ball in the gripper
    with Viewer(problem.robot, problem.space, port=_free_port()) as v:
        assert v.graph_picture is None and v.graph_state is None
        v.show_graph(problem.graph, doc["stats"]["transitions"])
        assert v.graph_state is None  # the neutral configuration is in no state
        v.show(problem.q_init)
        assert v.graph_state == "placement"
        svg = v.graph_picture
        assert svg.count("<svg") == 2  # the whole (small) graph, and around the current state
        for tag in svg.split("<svg")[1:]:  # both fit the panel's width
            tag = tag.split(">", 1)[0]
            assert 'width="100%"' in tag or "max-width:100%" in tag
        for name in ("placement", "grasp", "transfer", "transit", "chosen"):
            assert name in svg
        assert v.graph_legend == ""  # no graph factory names to explain
        v.play(doc, start=False)
        v.seek(doc["samples"]["t"][k])
        assert v.graph_state == "grasp"
        assert v.graph_picture != svg  # the highlight moved
        v.show(problem.q_init)
        assert v.graph_state == "placement"
        with pytest.raises(ValueError, match="coordinates"):
            other = load_problem(resolve_problem("ur5-obstacles")).build()
            Viewer.show_graph(v, type("G", (), {"space": other.space})())


def test_viewer_without_viser_names_the_extra(problem, monkeypatch):
    monkeypatch.setitem(sys.modules, "viser", None)
    from foliation.viewer import Viewer

    with pytest.raises(MissingExtraError, match=r"foliation\[viewer\]"):
        Viewer(problem.robot)


def test_view_rejects_bad_input(tmp_path, capsys):
    assert main(["view", "ur5-obstacles", "--path", str(tmp_path / "none.json")]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["view", "no-such-problem"]) == 2
    assert main(["view", "ur5-obstacles", "--port", "0"]) == 2
    assert main(["view", "ur5-obstacles", "--frame", "ur5/no_frame"]) == 2


# -- in a browser -------------------------------------------------------------------------

class Chromium:
    """Headless Chromium driven over the DevTools protocol (websockets, a viser dependency)."""

    FLAGS: ClassVar[list[str]] = [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--remote-debugging-port=0"]

    def __init__(self, width=1280, height=800, timeout=30.0):
        from websockets.sync.client import connect

        self.width, self.height = width, height
        self._dir = tempfile.mkdtemp(prefix="foliation-chromium-")
        self.proc = subprocess.Popen(
            [str(CHROMIUM), *self.FLAGS, f"--user-data-dir={self._dir}",
             f"--window-size={width},{height}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        url, t0 = None, time.monotonic()
        while url is None and time.monotonic() - t0 < timeout:
            line = self.proc.stderr.readline()
            if not line and self.proc.poll() is not None:
                break
            m = re.search(r"DevTools listening on (ws://\S+)", line)
            url = m.group(1) if m else None
        if url is None:
            self.close()
            raise RuntimeError("chromium did not start its DevTools endpoint")
        self.ws = connect(url, max_size=2 ** 28, open_timeout=timeout)
        self._id = 0
        self.session = None

    def call(self, method, **params):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if self.session:
            msg["sessionId"] = self.session
        self.ws.send(json.dumps(msg))
        while True:
            r = json.loads(self.ws.recv(timeout=60))
            if r.get("id") == self._id:
                if "error" in r:
                    raise RuntimeError(f"{method}: {r['error']}")
                return r["result"]

    def open(self, url):
        target = self.call("Target.createTarget", url=url)["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        self.call("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height,
                  deviceScaleFactor=1, mobile=False)

    def eval(self, expression):
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True)["result"].get("value")

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])

    def close(self):
        with contextlib.suppress(Exception):
            self.ws.close()
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        shutil.rmtree(self._dir, ignore_errors=True)


def scene_statistics(png: bytes, box=(320, 150, 930, 790)) -> dict:
    """Distinct colours and strongly red pixels in the 3D area (left of the GUI panel)."""
    from io import BytesIO

    from PIL import Image

    img = np.asarray(Image.open(BytesIO(png)).convert("RGB").crop(box)).astype(int)
    flat = img.reshape(-1, 3)
    colours = len(np.unique(flat[:, 0] * 65536 + flat[:, 1] * 256 + flat[:, 2]))
    red = int(np.sum((flat[:, 0] > 150) & (flat[:, 0] - flat[:, 1] > 60)))
    return {"colours": colours, "red": red}


def _stop(proc) -> tuple[int | None, str]:
    """Ctrl-C the viewer and wait for it, reading its output meanwhile (a full pipe would
    block it); ``(exit code or None, stderr)``."""
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
        return proc.returncode, err
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        return None, err


def _start_view(pathfile: Path, port: int, problem: str = "ur5-obstacles"):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "foliation", "view", problem,
                             "--path", str(pathfile), "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline()  # printed once the server is up
    m = re.search(r"(http://127\.0\.0\.1:\d+)", line)
    if m is None:
        proc.kill()
        raise AssertionError(f"no address printed: {line!r} {proc.stderr.read()!r}")
    return proc, m.group(1)


@pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium at /usr/bin/chromium "
                    "(apt-get install -y chromium)")
def test_view_renders_in_a_browser(solved, tmp_path):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    pytest.importorskip("PIL", reason="reading the screenshot needs Pillow")
    proc, url = _start_view(solved, _free_port())
    browser = None
    try:
        browser = Chromium()
        browser.open(url)
        deadline = time.monotonic() + 60
        dom = ""
        while time.monotonic() < deadline:  # the GUI arrives over the websocket
            dom = browser.eval("document.body ? document.body.innerText : ''") or ""
            if "Connected" in dom and "segment" in dom:
                break
            time.sleep(0.5)
        assert re.search(r"^time$", dom, re.M), dom[:500]
        assert "play" in dom or "pause" in dom
        assert browser.eval("document.querySelectorAll('[role=slider]').length") >= 2
        assert browser.eval("document.querySelectorAll('canvas').length") >= 1
        stats, png = {}, b""
        while time.monotonic() < deadline:  # software WebGL fades the scene in slowly
            png = browser.screenshot()
            stats = scene_statistics(png)
            if stats["colours"] > 1500 and stats["red"] > 2000:
                break
            time.sleep(1.0)
        (tmp_path / "viewer.png").write_bytes(png)
        if SCREENSHOT_OUT:
            Path(SCREENSHOT_OUT).write_bytes(png)
        assert stats["colours"] > 1500, f"the 3D area looks blank: {stats}"
        assert stats["red"] > 2000, f"the obstacles are not drawn in colour: {stats}"
    finally:
        if browser is not None:
            browser.close()
        rc, err = _stop(proc)
    assert rc == 0, f"the viewer did not stop cleanly on Ctrl-C (exit {rc}): {err[-2000:]}"


@pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium at /usr/bin/chromium "
                    "(apt-get install -y chromium)")
def test_view_shows_the_constraint_graph_in_a_browser(grasp_ball):
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    _, solved = grasp_ball
    proc, url = _start_view(solved, _free_port(), "grasp-ball")
    browser = None
    try:
        browser = Chromium()
        browser.open(url)
        deadline = time.monotonic() + 60
        n = 0
        while time.monotonic() < deadline and not n:
            n = browser.eval("Array.from(document.querySelectorAll('svg')).filter("
                             "s => s.textContent.includes('transfer')).length") or 0
            time.sleep(0.5)
        assert n >= 1, "no constraint graph picture in the page"
        text = browser.eval("document.body.innerText") or ""
        assert "Constraint graph" in text
    finally:
        if browser is not None:
            browser.close()
        _stop(proc)


def test_view_stops_on_sigint_even_when_started_ignoring_it():
    """A background job of a non-interactive shell starts with SIGINT ignored; the viewer
    still stops cleanly on it. The signal is sent as soon as the address line is read (no
    sleep): from that line on, a signal only asks the viewer's loop to stop, so the exit
    code does not depend on when it arrives."""
    pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "foliation", "view", "ur5-obstacles", "--port",
                             str(_free_port())], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert "viewer of ur5-obstacles at http://127.0.0.1:" in proc.stdout.readline()
    rc, err = _stop(proc)
    assert rc == 0, err[-2000:]
