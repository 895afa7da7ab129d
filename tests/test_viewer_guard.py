"""What the web viewer accepts from its clients: only its own page's WebSocket clients
(others refused with 403 at the handshake, before any message), ``--allow-origin`` and
``allow_origins`` widening that; GUI values checked; handler errors logged once."""

from __future__ import annotations

import base64
import contextlib
import io
import logging
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

from foliation.cli.main import main
from foliation.errors import FoliationError
from foliation.problems import load_problem, resolve_problem
from foliation.viewer.guard import OriginPolicy, only_value_updates, parse_origin

viser = pytest.importorskip("viser", reason="the viewer needs the viewer extra (viser)")
msgpack = pytest.importorskip("msgspec.msgpack", reason="msgspec is a dependency of viser")

from websockets.exceptions import InvalidStatus  # noqa: E402 - after the skip: a viser dependency
from websockets.sync.client import connect  # noqa: E402

from foliation.viewer import Viewer  # noqa: E402

FOREIGN = "http://evil.example"
SUBPROTOCOL = f"viser-v{viser.__version__}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def problem():
    return load_problem(resolve_problem("ur5-obstacles")).build()


@pytest.fixture(scope="module")
def viewer(problem):
    with Viewer(problem.robot, problem.space, port=_free_port()) as v:
        yield v


def _until(condition, timeout=10.0, what="the condition"):
    """Poll ``condition()`` every 5 ms until true (the server handles messages in its
    threads); fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.005)


def handshake(port: int, origin: str | None = None, origins: tuple[str, ...] = ()
              ) -> tuple[int, bytes, bytes]:
    """A raw WebSocket opening handshake: ``(status, response head, what followed it)``.
    After a refusal, everything the server sent until it closed the connection; after an
    acceptance, the first bytes of the first frame."""
    key = base64.b64encode(os.urandom(16)).decode()
    lines = ["GET / HTTP/1.1", f"Host: 127.0.0.1:{port}", "Upgrade: websocket",
             "Connection: Upgrade", f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13",
             f"Sec-WebSocket-Protocol: {SUBPROTOCOL}"]
    lines += [f"Origin: {o}" for o in ((origin,) if origin else ()) + origins]
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
        head, _, rest = data.partition(b"\r\n\r\n")
        status = int(head.split()[1])
        if status == 101:
            while not rest:
                rest += s.recv(65536)
        else:
            while chunk := s.recv(65536):
                rest += chunk
    return status, head, rest


class Client:
    """A WebSocket client speaking viser's protocol, registered as a viser client (which
    takes its first camera message) so that its GUI messages are handled."""

    def __init__(self, viewer: Viewer, origin: str | None = None):
        before = set(viewer._server.get_clients())
        self.ws = connect(f"ws://127.0.0.1:{viewer.port}", subprotocols=[SUBPROTOCOL],
                          origin=origin or viewer.url, max_size=None, open_timeout=10)
        self.send({"type": "ViewerCameraMessage", "wxyz": [1.0, 0, 0, 0], "position": [0, 0, 1.0],
                   "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 100, "image_width": 100,
                   "look_at": [0, 0, 0.0], "up_direction": [0, 0, 1.0]})
        _until(lambda: set(viewer._server.get_clients()) - before, what="the client to register")

    def send(self, message: dict) -> None:
        self.ws.send(msgpack.encode(message))

    def gui(self, handle, updates) -> None:
        self.send({"type": "GuiUpdateMessage", "uuid": handle._impl.uuid, "updates": updates})

    def close(self) -> None:
        self.ws.close()


# -- origins ------------------------------------------------------------------------------

def test_origins_are_parsed_and_compared_with_the_servers_own():
    assert parse_origin("http://127.0.0.1:8080") == ("http", "127.0.0.1", 8080)
    assert parse_origin("HTTPS://App.Example/") == ("https", "app.example", 443)
    assert parse_origin("http://[::1]:9") == ("http", "::1", 9)
    for bad in ("null", "127.0.0.1:8080", "ftp://x", "http://x:99999", "http://x/path", "http://",
                "http://u@x:1"):
        with pytest.raises(FoliationError, match="not a web origin"):
            parse_origin(bad)
    own = OriginPolicy.make()
    local = ("127.0.0.1", 8080)
    for ok in ("http://127.0.0.1:8080", "http://localhost:8080", "http://[::1]:8080", None):
        assert own.accepts(ok, local), ok
    for refused in ("http://127.0.0.1:8081", "https://127.0.0.1:8080", "http://evil.example:8080",
                    "http://127.0.0.1", "null", "garbage"):
        assert not own.accepts(refused, local), refused
    lan = OriginPolicy.make(own_host="0.0.0.0")
    assert lan.accepts("http://192.168.1.5:8080", ("192.168.1.5", 8080))  # the address it arrived on
    wide = OriginPolicy.make(["http://app.example:3000", "https://notebook.example"])
    assert wide.accepts("http://app.example:3000", local)
    assert wide.accepts("https://notebook.example:443", local)
    assert not wide.accepts("http://app.example:3001", local)
    assert OriginPolicy.make("*").accepts("http://anything.example", local)


def test_a_foreign_origin_is_refused_at_the_handshake_before_any_message(viewer):
    n = viewer.refused.get("refused WebSocket connections from other origins", 0)
    for origin, extra in ((FOREIGN, ()), (f"http://evil.example:{viewer.port}", ()),  # DNS rebinding
                          (f"http://127.0.0.1:{_free_port()}", ()),  # another local web server's page
                          ("null", ()), (viewer.url, (FOREIGN,))):  # two Origin headers
        status, head, rest = handshake(viewer.port, origin, extra)
        assert status == 403, (origin, head)
        assert b"Upgrade:" not in head
        # the whole exchange: the response head and its short text, then the server closed
        assert rest == b"This viewer accepts WebSocket connections from its own page only.\n"
    with pytest.raises(InvalidStatus) as err:
        connect(f"ws://127.0.0.1:{viewer.port}", subprotocols=[SUBPROTOCOL], origin=FOREIGN)
    assert err.value.response.status_code == 403
    assert viewer.refused["refused WebSocket connections from other origins"] == n + 6
    assert viewer.errors == {}


def test_the_viewers_own_page_and_programs_without_origin_are_accepted(viewer):
    for origin in (viewer.url, f"http://localhost:{viewer.port}", None):
        status, head, rest = handshake(viewer.port, origin)
        assert status == 101, (origin, head)
        assert rest[:1] == b"\x82"  # a binary frame: the scene follows
    ws = connect(f"ws://127.0.0.1:{viewer.port}", subprotocols=[SUBPROTOCOL],
                 origin=f"http://localhost:{viewer.port}", max_size=None)
    try:
        assert isinstance(ws.recv(timeout=10), bytes)  # the scene
    finally:
        ws.close()
    # a plain HTTP request (no Origin check) still gets the page
    with socket.create_connection(("127.0.0.1", viewer.port), timeout=10) as s:
        s.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{viewer.port}\r\n\r\n".encode())
        assert s.recv(64).startswith(b"HTTP/1.1 200")


def test_allow_origins_widens_the_viewer(problem):
    with Viewer(problem.robot, problem.space, port=_free_port(),
                allow_origins=["http://app.example:3000"]) as v:
        assert handshake(v.port, "http://app.example:3000")[0] == 101
        assert handshake(v.port, v.url)[0] == 101
        assert handshake(v.port, "http://app.example:3001")[0] == 403
    with Viewer(problem.robot, problem.space, port=_free_port(), allow_origins="*") as v:
        assert handshake(v.port, FOREIGN)[0] == 101
    with pytest.raises(FoliationError, match="not a web origin"):
        Viewer(problem.robot, problem.space, allow_origins=["app.example"])


def test_the_hook_is_in_place_and_removed_after_the_server_starts(viewer):
    """Fails when viser no longer serves through ``websockets.asyncio.server.serve`` from
    ViserServer() (and :func:`test_client_updates_of_other_properties_are_dropped` when it
    no longer reads client messages through the connection's ``recv``)."""
    import websockets.asyncio.server as ws_server

    from foliation.viewer import guard

    original = ws_server.serve
    assert original.__module__ == "websockets.asyncio.server"  # restored after the viewer started
    with guard.hook_viser_serve(lambda c, r: None) as hooked, contextlib.redirect_stdout(io.StringIO()):
        assert ws_server.serve is not original
        server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    assert ws_server.serve is original
    try:
        assert hooked == [server.get_port()]
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def test_a_viser_that_cannot_be_hooked_does_not_serve(problem, monkeypatch):
    from foliation.viewer import viewer as viewer_module

    @contextlib.contextmanager
    def unhooked(*_args, **_kwargs):
        yield []  # as if viser had started its server some other way
    monkeypatch.setattr(viewer_module, "hook_viser_serve", unhooked)
    port = _free_port()
    with pytest.raises(FoliationError, match=r"viser .*Origin"):
        Viewer(problem.robot, problem.space, port=port)
    with socket.socket() as s:  # the server was stopped
        s.bind(("127.0.0.1", port))


# -- the command line ---------------------------------------------------------------------

def test_view_allow_origin_widens_and_refusals_are_logged_once():
    port = _free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "foliation", "view", "ur5-obstacles", "--port",
                             str(port), "--allow-origin", "http://app.example:3000",
                             "--allow-origin", "https://notebook.example"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)", line)
        assert m, line
        port = int(m.group(1))
        assert handshake(port, "http://app.example:3000")[0] == 101
        assert handshake(port, "https://notebook.example")[0] == 101
        assert handshake(port, f"http://127.0.0.1:{port}")[0] == 101
        for _ in range(5):
            assert handshake(port, FOREIGN)[0] == 403
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert proc.returncode == 0, err[-2000:]
    assert err.count("refused a WebSocket connection from origin http://evil.example") == 1, err
    assert "4 more not logged" in err and "Traceback" not in err


@pytest.mark.parametrize("value", ["evil.example", "ftp://x", "http://x:0x", "http://x/page", ""])
def test_view_rejects_a_bad_allow_origin_in_one_line(value, capsys):
    assert main(["view", "ur5-obstacles", "--allow-origin", value]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("foliation: error: --allow-origin"), err
    assert "Traceback" not in err


# -- GUI values ---------------------------------------------------------------------------

def _three_piece(problem):
    from foliation.paths.path import PathVector, StraightPath

    q0, q2 = problem.q_init, problem.q_goals[0]
    q1 = problem.space.interpolate(q0, q2, 0.4)
    return PathVector(problem.space, [StraightPath(problem.space, q0, q1),
                                      StraightPath(problem.space, q1, q2)])


def test_a_nan_speed_is_refused_and_the_slider_reset(viewer, problem):
    viewer.play(_three_piece(problem), start=False)
    viewer._speed.value = 2.0
    assert viewer.speed == 2.0
    n = viewer.refused.get("refused speed values", 0)
    for bad in (math.nan, math.inf, -math.inf, -1.0, 0.0, 100.0):
        viewer._speed.value = bad  # the callback runs at once, as for a client's update
        assert viewer.speed == 2.0 and viewer._speed.value == 2.0, bad
    assert viewer.refused["refused speed values"] == n + 6
    viewer.seek(0.0)
    viewer.resume()  # playback goes on at the good speed
    _until(lambda: viewer._time > 0, what="playback to advance")
    viewer.pause()
    viewer._speed.value = 1.0


def test_a_nan_speed_from_a_client_is_refused(viewer, problem):
    client = Client(viewer)
    try:
        n = viewer.refused.get("refused speed values", 0)
        client.gui(viewer._speed, {"value": math.nan})
        _until(lambda: viewer.refused.get("refused speed values", 0) > n, what="the refusal")
        _until(lambda: viewer._speed.value == 1.0, what="the slider reset")
        assert viewer.speed == 1.0
        client.gui(viewer._speed, {"value": 3.0})
        _until(lambda: viewer.speed == 3.0, what="a good speed")
    finally:
        client.close()
        viewer._speed.value = 1.0


def test_bad_joint_and_time_values_are_refused(viewer, problem):
    path = _three_piece(problem)
    viewer.show(problem.q_init)
    idx, slider = viewer._joint_sliders[0]
    lo, hi = problem.space.lower[idx], problem.space.upper[idx]
    for bad in (math.nan, math.inf, hi + 1.0, lo - 1.0):
        slider.value = bad
        assert problem.space.distance(viewer.configuration, problem.q_init) == 0, bad
        assert slider.value == pytest.approx(problem.q_init[idx])
    slider.value = 0.5 * (lo + hi)  # a good value moves the joint
    assert viewer.configuration[idx] == pytest.approx(0.5 * (lo + hi))
    viewer.play(path, start=False)
    viewer.seek(0.5)
    for bad in (math.nan, -1.0, path.length + 1.0):
        viewer._time_slider.value = bad
        assert viewer._time == pytest.approx(0.5) and viewer._time_slider.value == pytest.approx(0.5)
    with pytest.raises(ValueError, match="finite"):
        viewer.seek(math.nan)
    assert viewer.errors == {}


def test_only_value_updates_are_kept_from_client_messages():
    def dec(m):
        return msgpack.decode(only_value_updates(msgpack.encode(m)))
    assert dec({"type": "GuiUpdateMessage", "uuid": "u", "updates": {"value": 1.0, "min": 3}}) == \
        {"type": "GuiUpdateMessage", "uuid": "u", "updates": {"value": 1.0}}
    assert dec({"type": "GuiUpdateMessage", "uuid": "u", "updates": {"update_cb": [1]}}) == \
        {"type": "GuiUpdateMessage", "uuid": "", "updates": {}}
    assert dec({"type": "GuiUpdateMessage", "uuid": "u", "updates": 5})["uuid"] == ""
    camera = msgpack.encode({"type": "ViewerCameraMessage", "fov": 1.0})
    assert only_value_updates(camera) is camera
    garbage = b"\xc1GuiUpdateMessage"
    assert only_value_updates(garbage) is garbage


def test_client_updates_of_other_properties_are_dropped(viewer):
    client = Client(viewer)
    try:
        for updates in ({"min": math.nan}, {"max": 1e9}, {"update_cb": [1]}, {"disabled": True}, 5):
            client.gui(viewer._speed, updates)
        client.gui(viewer._speed, {"value": 2.5})
        _until(lambda: viewer.speed == 2.5, what="the speed update")  # its callback survived
        assert (viewer._speed.min, viewer._speed.max, viewer._speed.disabled) == (0.1, 4.0, False)
    finally:
        client.close()
        viewer._speed.value = 1.0


# -- errors logged once -------------------------------------------------------------------

def test_a_handler_error_is_logged_once(viewer, problem, caplog, monkeypatch):
    caplog.set_level(logging.WARNING, logger="foliation.viewer")
    viewer.show(problem.q_init)

    def broken(*_args, **_kwargs):
        raise RuntimeError("broken scene")
    monkeypatch.setattr(viewer, "_apply", broken)
    idx, slider = viewer._joint_sliders[1]
    lo, hi = problem.space.lower[idx], problem.space.upper[idx]
    values = [float(lo + (hi - lo) * k / 60) for k in range(1, 51)]
    for v in values[:25]:  # from the program: the callbacks run at once
        slider.value = v
    client = Client(viewer)  # from a client: in viser's threads
    try:
        for v in values[25:]:
            client.gui(slider, {"value": v})
        kind = f"GUI handler 'joint slider {slider.label}'"
        _until(lambda: viewer.errors.get(kind, 0) == 50, what="50 handler errors")
    finally:
        client.close()
    records = [r for r in caplog.records if "broken scene" in r.getMessage()]
    assert len(records) == 1 and records[0].exc_info is not None
    assert "repeats are counted" in records[0].getMessage()


def test_hostile_messages_are_logged_once(viewer, caplog):
    caplog.set_level(logging.WARNING, logger="foliation.viewer")
    client = Client(viewer)
    try:
        for _ in range(200):
            client.gui(viewer._speed, {"value": "not a number"})  # viser cannot cast it
        _until(lambda: viewer.errors.get("message handler (ValueError)", 0) >= 200,
               what="200 message errors")
    finally:
        client.close()
    records = [r for r in caplog.records if "client message failed" in r.getMessage()]
    assert len(records) == 1 and records[0].exc_info is not None
    assert viewer.speed == 1.0
