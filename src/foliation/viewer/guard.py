"""What the web viewer accepts from its clients: their Origin, and how their errors are logged.

A browser lets any web page open a WebSocket to ``ws://127.0.0.1:PORT``; only the server
can refuse it, from the ``Origin`` header the browser sends with the handshake (and that
a page cannot forge). The viewer accepts same-origin clients only: an ``Origin`` of
``http://HOST:PORT`` where PORT is the port the connection arrived on and HOST is
``127.0.0.1``, ``localhost``, ``[::1]``, the address the connection arrived on or the
host the viewer was asked to serve on. Other origins get HTTP 403 at the handshake, before
any message is sent, unless allowed (:class:`OriginPolicy`, ``foliation view
--allow-origin``). A handshake without ``Origin`` is accepted: browsers always send one,
so it comes from a program of this machine (a test, a script), which could send any
``Origin`` it liked anyway.

:class:`OnceLog` logs the first event of a kind (an error in a GUI handler, a refused
connection) and only counts the repeats, so that a client sending thousands of bad
messages costs one log record, not thousands of tracebacks.
"""

from __future__ import annotations

import contextlib
import http
import logging
import threading
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

from foliation.errors import FoliationError

__all__ = [
    "ANY_ORIGIN",
    "OnceLog",
    "OriginPolicy",
    "hook_viser_serve",
    "only_value_updates",
    "origin_guard",
    "parse_origin",
]

ANY_ORIGIN = "*"
"""The ``--allow-origin`` value that accepts every origin (no protection at all)."""

_DEFAULT_PORTS = {"http": 80, "https": 443}
_LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")

Origin = tuple[str, str, int]
"""``(scheme, host, port)``: lower case, IPv6 hosts without brackets, the port explicit."""


def parse_origin(text: str) -> Origin:
    """``scheme://host[:port]`` (http or https, no path) as ``(scheme, host, port)``.

    Raises:
        FoliationError: ``text`` is not such an origin.
    """
    bad = f"not a web origin: {text!r} (expected http://HOST:PORT or https://HOST:PORT)"
    try:
        parts = urlsplit(text.strip())
        port = parts.port
    except (ValueError, AttributeError):
        raise FoliationError(bad) from None
    scheme = parts.scheme.lower()
    if (scheme not in _DEFAULT_PORTS or not parts.hostname or parts.path not in ("", "/")
            or parts.query or parts.fragment or parts.username is not None):
        raise FoliationError(bad)
    return scheme, parts.hostname.lower(), port if port is not None else _DEFAULT_PORTS[scheme]


def _host_name(host: str) -> str:
    return host.strip().strip("[]").lower()


@dataclass(frozen=True)
class OriginPolicy:
    """Which WebSocket clients the viewer accepts (see the module documentation).

    Args:
        allowed: origins accepted besides the viewer's own (``(scheme, host, port)``).
        any_origin: accept every origin.
        own_host: the host the viewer serves on (its name is one of its own origins).
    """

    allowed: frozenset[Origin] = frozenset()
    any_origin: bool = False
    own_host: str = "127.0.0.1"

    @classmethod
    def make(cls, allow: Iterable[str] | str = (), own_host: str = "127.0.0.1") -> OriginPolicy:
        """The policy accepting the viewer's own origin and the origins in ``allow``
        (``"*"``: every origin).

        Raises:
            FoliationError: an entry of ``allow`` is not an origin.
        """
        if isinstance(allow, str):
            allow = [allow]
        entries = [str(a).strip() for a in allow]
        return cls(frozenset(parse_origin(a) for a in entries if a != ANY_ORIGIN),
                   ANY_ORIGIN in entries, _host_name(own_host))

    def accepts(self, origin: str | None, local: tuple[str, int] | None) -> bool:
        """Whether a handshake with header ``Origin: origin`` (``None``: no header), arriving
        at ``local`` (the server's address and port for that connection), is accepted."""
        if origin is None or self.any_origin:
            return True
        try:
            o = parse_origin(origin)
        except FoliationError:  # "null" (sandboxed pages, file: URLs) and garbage
            return False
        if o in self.allowed:
            return True
        if local is None or o[0] != "http" or o[2] != local[1]:
            return False
        return o[1] in {*_LOOPBACK_NAMES, _host_name(local[0]), self.own_host}


class OnceLog:
    """Log the first event of each kind, count the others.

    ``report(kind, msg, *args, exc_info=exc)`` logs ``msg % args`` (with the traceback of
    ``exc_info``) the first time ``kind`` is reported, and only counts later reports of
    it; :meth:`summary` logs how many were not logged. Thread-safe.
    """

    def __init__(self, logger: logging.Logger, level: int = logging.ERROR):
        self.logger = logger
        self.level = level
        self._counts: dict[str, int] = {}
        self._lock = threading.Lock()

    def report(self, kind: str, msg: str, *args: Any, exc_info: BaseException | None = None) -> bool:
        """Count one event of ``kind``; log it if it is the first. Returns whether it was logged."""
        with self._lock:
            n = self._counts[kind] = self._counts.get(kind, 0) + 1
        if n > 1:
            return False
        self.logger.log(self.level, msg + " (repeats are counted, not logged)", *args,
                        exc_info=exc_info)
        return True

    @property
    def counts(self) -> dict[str, int]:
        """Events reported so far, by kind."""
        with self._lock:
            return dict(self._counts)

    def summary(self) -> None:
        """Log, for each kind reported more than once, how many repeats were not logged."""
        for kind, n in sorted(self.counts.items()):
            if n > 1:
                self.logger.log(self.level, "%s: %d more not logged", kind, n - 1)


class OnceFilter(logging.Filter):
    """A logging filter passing the first record with a traceback per message, counting
    (in ``log``) and dropping the repeats; records without a traceback pass."""

    def __init__(self, log: OnceLog):
        super().__init__()
        self.log = log

    def filter(self, record: logging.LogRecord) -> bool:
        if not record.exc_info:
            return True
        with self.log._lock:
            kind = f"{record.name}: {record.msg}"
            n = self.log._counts[kind] = self.log._counts.get(kind, 0) + 1
        return n == 1


def origin_guard(policy: OriginPolicy, refused: OnceLog) -> Callable[[Any, Any], Any]:
    """A websockets ``process_request`` refusing (403) the handshakes ``policy`` refuses.

    Requests without an ``Upgrade`` header are no handshakes (the viewer's page and its
    files) and are let through, as are handshakes ``policy`` accepts.
    """
    def check(connection, request):
        headers = request.headers
        if not headers.get_all("Upgrade"):
            return None
        origins = headers.get_all("Origin")
        origin = origins[0] if len(origins) == 1 else None
        local = connection.local_address
        local = (str(local[0]), int(local[1])) if local else None
        if len(origins) <= 1 and policy.accepts(origin, local):
            return None
        shown = origin if len(origins) <= 1 else ", ".join(origins)
        refused.report("refused WebSocket connections from other origins",
                       "viewer: refused a WebSocket connection from origin %s (another web "
                       "page); allow it with --allow-origin or Viewer(allow_origins=...)", shown)
        return connection.respond(
            http.HTTPStatus.FORBIDDEN,
            "This viewer accepts WebSocket connections from its own page only.\n")
    return check


def _chain(first: Callable, then: Callable | None) -> Callable:
    def process_request(connection, request):
        response = first(connection, request)
        if response is not None or then is None:
            return response
        return then(connection, request)
    return process_request


_SERVE_LOCK = threading.Lock()


@contextlib.contextmanager
def hook_viser_serve(process_request: Callable, logger: logging.Logger | None = None
                     ) -> Iterator[list[int]]:
    """Within the context, websockets servers that viser starts run ``process_request``
    on each request before viser's own handler, pass the messages of clients through
    :func:`only_value_updates` and log on ``logger``.

    Relies on how viser (1.1.1) serves, which it has no public option for: its
    ``WebsockServer`` calls ``websockets.asyncio.server.serve(ws_handler, host, port, ...,
    process_request=<its HTTP handler>)`` in its own thread, and ``ViserServer()``
    returns only once that server listens. This replaces the public websockets function
    ``serve`` by a wrapper for the time of the context (one context at a time), for
    handlers defined in a ``viser`` module only; it reads no private attribute of viser.
    The yielded list holds the port of each server hooked: empty after ``ViserServer()``
    means that viser no longer serves this way, and that its server must not be trusted
    (``tests/test_viewer_guard.py`` checks both).
    """
    import websockets.asyncio.server as ws_server

    original = ws_server.serve
    hooked: list[int] = []

    def serve(handler, *args, **kwargs):
        if str(getattr(handler, "__module__", "")).split(".")[0] == "viser":
            kwargs["process_request"] = _chain(process_request, kwargs.get("process_request"))
            kwargs.setdefault("create_connection", _value_updates_only_connection())
            if logger is not None:
                kwargs.setdefault("logger", logger)
            hooked.append(int(args[1]) if len(args) > 1 else int(kwargs.get("port") or 0))
        return original(handler, *args, **kwargs)

    with _SERVE_LOCK:
        ws_server.serve = serve  # type: ignore[misc,assignment]
        try:
            yield hooked
        finally:
            ws_server.serve = original  # type: ignore[misc]


def only_value_updates(raw: bytes) -> bytes:
    """A client's viser message with, if it is a GUI update, every property but ``value``
    dropped (and, when nothing is left, no element named).

    viser applies any property a client names in a ``GuiUpdateMessage`` to the GUI element
    (its bounds, even its list of callbacks), while its own page only ever sends ``value``.
    Messages are msgpack maps (``{"type": ..., "uuid": ..., "updates": {...}}``); anything
    else is returned as it is, for viser to refuse.
    """
    if b"GuiUpdateMessage" not in raw:
        return raw
    import msgspec  # a dependency of viser

    try:
        message = msgspec.msgpack.decode(raw)
    except msgspec.DecodeError:
        return raw
    if not isinstance(message, dict) or message.get("type") != "GuiUpdateMessage":
        return raw
    updates = message.get("updates")
    if isinstance(updates, dict) and "value" in updates:
        if len(updates) == 1:
            return raw
        message["updates"] = {"value": updates["value"]}
    else:  # nothing to apply: name no element at all
        message["updates"], message["uuid"] = {}, ""
    return msgspec.msgpack.encode(message)


def _value_updates_only_connection() -> type:
    """A websockets ``ServerConnection`` whose :meth:`recv` passes the messages it receives
    through :func:`only_value_updates` (websockets' ``create_connection`` option)."""
    from websockets.asyncio.server import ServerConnection

    class ValueUpdatesOnly(ServerConnection):
        async def recv(self, decode=None):
            data = await super().recv(decode)
            return only_value_updates(data) if isinstance(data, bytes) else data

    return ValueUpdatesOnly
