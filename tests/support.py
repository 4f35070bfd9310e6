"""Test doubles and drivers shared by several test modules (fixtures live in ``conftest.py``).

* :class:`FakeClient` — the parts of a ``viser.ClientHandle`` a session uses,
  on a real server's shared APIs;
* :func:`run_ticks`, :func:`finish_job` — drive a session deterministically;
* :class:`RawClient` — a WebSocket client speaking viser's protocol, sending
  whatever it is told to (what a script or a foreign page can do);
* :func:`run_main` — the command line in this process.
"""

from __future__ import annotations

import io
import time
import types
from typing import TYPE_CHECKING

import msgspec
import viser
from viser import _messages
from websockets.sync.client import connect

if TYPE_CHECKING:
    from workbench.app.session import Session


class FakeClient(types.SimpleNamespace):
    """The parts of a ``viser.ClientHandle`` a session uses, on the server's shared APIs."""

    def __init__(self, server):
        super().__init__(gui=server.gui, scene=server.scene, client_id=0, camera=None, downloads=[])
        self.atomic = server.atomic

    def send_file_download(self, name, content, save_immediately=False):
        self.downloads.append((name, content))


def run_ticks(s: "Session", n: int) -> None:
    for _ in range(n):
        s._last_advance = time.monotonic() - s.tick_s  # one full tick of wall time each
        s.tick()


def finish_job(s: "Session", timeout: float = 30.0) -> None:
    """Wait for the identification thread, then tick once so the page shows its outcome."""
    deadline = time.monotonic() + timeout
    while s.job.running and time.monotonic() < deadline:
        time.sleep(0.05)
    s._last_advance = time.monotonic()
    s.tick()


class RawClient:
    """A WebSocket client that registers as a viser client and sends whatever it is told to."""

    def __init__(self, port: int, origin: str | None = "same", host: str = "127.0.0.1"):
        uri = f"ws://{host}:{port}"
        origin = f"http://{host}:{port}" if origin == "same" else origin
        headers = {} if origin is None else {"Origin": origin}
        self.ws = connect(uri, subprotocols=[f"viser-v{viser.__version__}"], additional_headers=headers,
                          open_timeout=10, close_timeout=0.5, max_size=None)
        self.send(_messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, -10.0, 5.0), fov=1.0, near=0.01, far=1000.0,
            image_height=720, image_width=1280, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0)))

    def send(self, message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def set_value(self, handle, value) -> None:
        """What a client sends when a control changes (any value, no range check)."""
        self.send(_messages.GuiUpdateMessage(uuid=handle._impl.uuid, updates={"value": value}))

    def close(self) -> None:
        self.ws.close()


def run_main(*argv):
    """(status, stdout, stderr) of the command line in this process."""
    import contextlib

    from workbench.cli import commands

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = commands.main(list(argv))
        except SystemExit as exc:
            status = exc.code
    return status, out.getvalue(), err.getvalue()
