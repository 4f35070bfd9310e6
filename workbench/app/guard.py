"""Who may open a workbench tab (the Origin check and the session cap, at the handshake), and what
a connected client may send (:func:`install_input_filter`).

A browser sends the page's origin with every WebSocket handshake, so a
foreign web page that tries to drive a workbench on this machine (or in
this class room) is recognisable: its ``Origin`` is not the host the
workbench was opened at. :class:`HandshakeGuard` answers such a handshake
with HTTP 403 before viser sees it. Allowed are: the same origin as the
``Host`` the browser asked for (for a loopback server, only loopback names,
so a DNS-rebound name is refused), and whatever ``--allow-origin`` lists
(``*`` for any). A handshake without ``Origin`` is not a browser, which an
Origin check cannot restrain; the session cap does.

viser 1.1.1 offers no hook into its handshake, so :func:`guarded_server`
builds the ``ViserServer`` while websockets' ``serve`` is replaced by a
subclass that puts the guard in front of viser's own ``process_request``;
the original is restored before it returns, and servers built without a
guard are unaffected. The same subclass keeps websockets' server on the
guard, so :func:`prepare_connections_for_stop` can close the connections a
browser opened and never used, and bound the closing handshake, before the
server stops.

Once connected, a client's control changes pass :func:`install_input_filter`
before viser applies them: only a control's value, and only one the
control itself could show (a listed choice; a finite number within the
slider's own range, clamped). A refused value is logged in one line of at
most :data:`LOG_LINE_CHARS` characters, at most :data:`LOGGED_PER_MINUTE`
lines a minute per client.
"""

from __future__ import annotations

import http
import inspect
import ipaddress
import math
import threading
import time
from urllib.parse import urlsplit

import websockets.asyncio.server as ws_server

_install_lock = threading.Lock()
_pending_guard: "HandshakeGuard | None" = None


def _is_loopback(hostname: str | None) -> bool:
    if not hostname:
        return False
    if hostname.lower() == "localhost" or hostname.lower().endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(hostname.strip("[]")).is_loopback
    except ValueError:
        return False


class HandshakeGuard:
    """Refuses foreign-origin handshakes (403) and handshakes beyond ``admit()`` (503).

    Parameters
    ----------
    served_host : the interface the server listens on (loopback → only loopback origins)
    allow_origins : extra origins allowed, e.g. ``"http://lab.example:8080"``; ``"*"`` allows any
    admit : called for each WebSocket handshake that passed the Origin check; False refuses it
    """

    def __init__(self, served_host: str, allow_origins=(), admit=lambda: True):
        self.loopback_only = _is_loopback(served_host)
        self.allow = {o.strip().rstrip("/").lower() for o in allow_origins if o.strip()}
        self.admit = admit
        self.refused_origins = 0
        self.refused_full = 0

    def origin_allowed(self, origin: str | None, host: str | None) -> bool:
        if origin is None:
            return True
        origin = origin.strip().rstrip("/").lower()
        if "*" in self.allow or origin in self.allow:
            return True
        parts = urlsplit(origin)
        if parts.scheme not in ("http", "https") or not host or parts.netloc != host.strip().lower():
            return False
        return _is_loopback(parts.hostname) or not self.loopback_only

    def check(self, connection, request):
        """A refusal response for this handshake, or None to let it through."""
        if request.headers.get("Upgrade", "").lower() != "websocket":
            return None  # the page and its assets: nothing to guard
        origin = request.headers.get("Origin")
        if not self.origin_allowed(origin, request.headers.get("Host")):
            self.refused_origins += 1
            return connection.respond(http.HTTPStatus.FORBIDDEN,
                                      f"Origin {origin[:200]!r} is not allowed (serve --allow-origin)\n")
        if not self.admit():
            self.refused_full += 1
            return connection.respond(http.HTTPStatus.SERVICE_UNAVAILABLE,
                                      "The workbench is full (serve --max-sessions)\n")
        return None


class _GuardedServe(ws_server.serve):
    """websockets' ``serve`` with the pending guard in front of the given ``process_request``."""

    def __init__(self, handler, *args, process_request=None, **kwargs):
        guard, inner = _pending_guard, process_request
        if guard is not None:
            async def process_request(connection, request):  # noqa: F811 - wraps the caller's hook
                refused = guard.check(connection, request)
                if refused is not None:
                    return refused
                if inner is None:
                    return None
                response = inner(connection, request)
                return await response if inspect.isawaitable(response) else response
        super().__init__(handler, *args, process_request=process_request, **kwargs)
        if guard is not None:
            guard.websocket_server = self.server


#: How long a stopping server waits for a client to answer its closing handshake, s (websockets: 10).
STOP_CLOSE_WAIT_S = 0.5


def prepare_connections_for_stop(guard: HandshakeGuard, loop) -> tuple[int, int]:
    """Make the server's connections end quickly when it stops: (aborted, open) counts.

    A browser keeps a spare connection open to a page's server, ready for its
    next request, and a client that stopped reading never answers the
    closing handshake. websockets waits 10 s for either, while viser's
    ``stop`` gives up after 6 s, leaving its event loop running and the tabs'
    disconnect callbacks unrun. So the connections that never sent a request
    are aborted (nothing was said on them), and each open one gets
    :data:`STOP_CLOSE_WAIT_S` to answer the close. Every tab is saved before
    this (:func:`workbench.app.server.shutdown`), so nothing is lost by it.
    """
    server = getattr(guard, "websocket_server", None)
    if server is None or loop is None or loop.is_closed():
        return 0, 0
    import asyncio

    from websockets.protocol import State

    async def prepare() -> tuple[int, int]:
        connections = list(server.handlers)
        unspoken = [c for c in connections if c.protocol.state is State.CONNECTING]
        for connection in unspoken:
            connection.transport.abort()
        for connection in connections:
            connection.close_timeout = min(connection.close_timeout or STOP_CLOSE_WAIT_S, STOP_CLOSE_WAIT_S)
        return len(unspoken), len(connections) - len(unspoken)

    try:
        return asyncio.run_coroutine_threadsafe(prepare(), loop).result(timeout=2.0)
    except Exception:  # the loop is already stopping, or websockets changed: viser's stop waits as before
        return 0, 0


def guarded_server(guard: HandshakeGuard, **viser_kwargs):
    """A ``viser.ViserServer(**viser_kwargs)`` whose WebSocket handshakes pass ``guard`` first
    (kept as its ``workbench_guard``); stop it with :func:`stop_guarded`."""
    import viser

    global _pending_guard
    with _install_lock:
        original = ws_server.serve
        ws_server.serve = _GuardedServe
        _pending_guard = guard
        try:
            # viser binds its socket (and so calls serve) before the constructor returns.
            server = viser.ViserServer(**viser_kwargs)
        finally:
            _pending_guard = None
            ws_server.serve = original
    server.workbench_guard = guard
    return server


def stop_guarded(server) -> None:
    """Stop a :func:`guarded_server` at once: :func:`prepare_connections_for_stop`, then viser's stop."""
    prepare_connections_for_stop(server.workbench_guard, server._websock_server._background_event_loop)
    server.stop()


# ------------------------------------------------------------------ what a connected client may send

#: Longest piece of a client's value quoted in the server's log, and the longest such log line.
LOGGED_VALUE_CHARS = 80
LOG_LINE_CHARS = 200


def quoted(value) -> str:
    """``repr(value)`` cut to :data:`LOGGED_VALUE_CHARS` (a client may send megabytes)."""
    text = repr(value) if not isinstance(value, (str, bytes)) else repr(value[:LOGGED_VALUE_CHARS + 1])
    return text if len(text) <= LOGGED_VALUE_CHARS else text[:LOGGED_VALUE_CHARS] + "…"


#: Refusals logged per client and minute; the rest are counted into the next line logged.
LOGGED_PER_MINUTE = 20


class _RefusalLog:
    """One short log line per refused value, at most :data:`LOGGED_PER_MINUTE` a minute per client."""

    def __init__(self):
        self.minute = None
        self.logged = 0
        self.suppressed = 0

    def __call__(self, handle, why: str, value) -> None:
        minute = int(time.monotonic() // 60)
        if minute != self.minute:
            self.minute, self.logged = minute, 0
        if self.logged >= LOGGED_PER_MINUTE:
            self.suppressed += 1
            return
        self.logged += 1
        label = getattr(handle._impl.props, "label", "?")
        more = f" ({self.suppressed} more not logged)" if self.suppressed else ""
        self.suppressed = 0
        line = f"Nomoto Workbench: ignored a client's {quoted(label)}: {why} {quoted(value)}{more}"
        print(line if len(line) <= LOG_LINE_CHARS else line[:LOG_LINE_CHARS - 1] + "…", flush=True)


def checked_value(handle, value):
    """(ok, value) for a value a client sent to ``handle``, judged by what the server built.

    A dropdown takes only one of its options; a slider or number box a
    finite number, clamped to the control's own ``min``/``max``; a checkbox
    a bool. Anything else keeps the previous value (``ok`` False).
    """
    props = handle._impl.props
    current = handle._impl.value
    options = getattr(props, "options", None)
    if options is not None and isinstance(current, str):
        return isinstance(value, str) and value in options, value
    if isinstance(current, bool):
        return isinstance(value, bool), value
    if isinstance(current, (int, float)) and hasattr(props, "min"):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False, value
        lo, hi = props.min, props.max
        clamped = min(value, hi) if hi is not None else value
        clamped = max(clamped, lo) if lo is not None else clamped
        return True, clamped
    return True, value


def install_input_filter(gui) -> None:
    """Put a check in front of viser's own handler of a client's control changes on ``gui``.

    viser applies every key of a client's ``GuiUpdateMessage`` to the
    handle's state with ``setattr``, whatever its name, and its widgets
    enforce no range on the server. The page's widgets only ever send
    ``value``; so here every other key is dropped, and the value is
    checked by :func:`checked_value` (an unknown choice never reaches a
    callback; a number arrives clamped). The check runs first because the
    interface calls a message's handlers in the order of this list.
    """
    from viser import _messages

    controls = gui._gui_input_handle_from_uuid
    _refused = _RefusalLog()

    def check(_client_id, message) -> None:
        handle = controls.get(message.uuid)
        updates = message.updates
        if handle is None or not isinstance(updates, dict):
            return  # not a control of this tab (viser's own handler ignores it too)
        extra = [k for k in updates if k != "value"]
        for key in extra:
            _refused(handle, "not a value:", key)
            del updates[key]
        if "value" in updates:
            ok, value = checked_value(handle, updates["value"])
            if ok:
                updates["value"] = value
            else:
                _refused(handle, "not one of its values:", updates.pop("value"))

    handlers = gui._websock_interface._incoming_handlers.setdefault(_messages.GuiUpdateMessage, [])
    handlers.insert(0, check)
