"""Test doubles and drivers shared by several test modules (fixtures live in ``conftest.py``).

* :class:`FakeClient` — the parts of a ``viser.ClientHandle`` a session uses,
  on a real server's shared APIs;
* :func:`run_ticks`, :func:`finish_job` — drive a session deterministically;
* :class:`RawClient` — a WebSocket client speaking viser's protocol, sending
  whatever it is told to (what a script or a foreign page can do);
* :class:`PrintedLines` — what any thread prints while a test waits for it (none lost);
* :func:`run_main` — the command line in this process;
* :func:`identify_in_page` — record five minutes in a browser tab and identify them there;
* :func:`lines_of`, :func:`wait_line`, :func:`reap` — a server in a subprocess: its output, and its end.
"""

from __future__ import annotations

import io
import queue
import re
import subprocess
import sys
import threading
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
        self.flush = server.flush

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


#: The positions Chromium holds for scene nodes (what it draws them at), by name.
_POSES = """(names) => names.map((n) => {
  const d = window.__viserMutable.nodePoseData[n];
  return d ? d.position : null;
})"""


def wait_scene_drawn(page, session, timeout_s: float = 15.0):
    """Wait until the page draws the paused session's newest sample: ``/world`` at −(east, north)
    of the last history sample (1 cm); returns the drawn positions of ``/vessel`` and ``/world``.
    (The 3D view waits a second after a control change, so a picture taken sooner can show the
    scene from before it.)"""
    import numpy as np
    from workbench.bench.browser import wait_for

    history = session.live.history
    ship = np.array([history.last("east"), history.last("north")])

    def drawn():
        got = page.evaluate(_POSES, ["/vessel", "/world"])
        return None if None in got else np.array(got, dtype=float)

    wait_for(lambda: drawn() is not None and np.allclose(drawn()[1][:2], -ship, atol=1e-2), timeout_s)
    return drawn()


def payload(frame: bytes) -> bytes:
    """The msgpack part of one viser frame (16-byte header of sizes, then zstd; see viser's infra)."""
    import zstandard  # (a dependency of viser)

    raw, packed = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
    return zstandard.ZstdDecompressor().decompress(frame[16:16 + packed], max_output_size=raw)


def frame_messages(frame: bytes) -> list[dict]:
    """The messages of one viser frame, as the dicts the browser decodes."""
    return msgspec.msgpack.decode(payload(frame))["messages"]


class RawClient:
    """A WebSocket client that registers as a viser client and sends whatever it is told to.

    It reads the server's pushes only when a test calls ``ws.recv()``: after 16 unread ones
    websockets stops reading its socket, so keepalive pongs go unread too and the connection
    is closed ("keepalive ping timeout") about 40 s after it opened. A test that sends and
    waits must be done well within that (measured: a patrol tab, closed at 40–45 s).
    """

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


class PrintedLines:
    """Everything written to ``sys.stdout`` inside ``with PrintedLines() as printed:``, by any thread,
    kept in order and passed on to the stream it replaced (so capture and the terminal still see it).

    Why not poll ``capfd.readouterr()``: pytest empties its capture file with read, then
    seek and truncate; a line another thread (the server's event loop) writes between the
    read and the truncate is in neither this read nor the next. Polling it while a server
    logs lost one line in a few thousand (a test that waited for two lines then timed out).
    Reading here never empties anything, and the list is guarded by a lock.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._parts: list[str] = []
        self._through = None

    def write(self, text: str) -> int:
        with self._lock:
            self._parts.append(text)
        return self._through.write(text)

    def flush(self) -> None:
        self._through.flush()

    def __getattr__(self, name):  # encoding, isatty, fileno...: the replaced stream's
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._through, name)

    def text(self) -> str:
        with self._lock:
            return "".join(self._parts)

    def __enter__(self) -> "PrintedLines":
        self._through, sys.stdout = sys.stdout, self
        return self

    def __exit__(self, *exc) -> None:
        sys.stdout = self._through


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


def identify_in_page(page, session, minutes: float = 5.0, method: str = "output-error"):
    """Record ``minutes`` of the tab's ship at warp 200, Identify with ``method`` in the page, open the
    Validation tab and wait for the outcome; its (result, request)."""
    from workbench.bench.browser import open_tab, type_value, wait_for

    type_value(page, session.controls.warp, 200)
    samples = int(60 * minutes / session.dt)
    wait_for(lambda: len(session.live.record) - session.live.record.segment_start() >= samples, 60)
    open_tab(page, "Identify")
    session.configure(method=method)
    page.get_by_role("button", name="Identify", exact=True).click()
    open_tab(page, "Validation")
    wait_for(lambda: session.evidence.last is not None, 120)
    return session.evidence.last


def lines_of(proc: subprocess.Popen) -> "queue.Queue[str]":
    """The process's output lines, read by a thread (a pipe's buffered reader and select do not mix)."""
    lines: queue.Queue = queue.Queue()

    def read():
        for line in proc.stdout:
            lines.put(line)
        lines.put("")  # end of output

    threading.Thread(target=read, daemon=True).start()
    return lines


def wait_line(lines: "queue.Queue[str]", pattern: str, timeout_s: float = 60.0) -> re.Match:
    """The first output line matching ``pattern``; AssertionError with what was said otherwise."""
    deadline, said = time.monotonic() + timeout_s, []
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=max(deadline - time.monotonic(), 0.01))
        except queue.Empty:
            break
        found = re.search(pattern, line)
        if found:
            return found
        if line == "":
            break
        said.append(line)
    raise AssertionError(f"no line matching {pattern!r}; the process said: {''.join(said)[-2000:]}")


def reap(proc: subprocess.Popen) -> None:
    """Kill ``proc`` if it is still running (a test that failed half-way), and wait for it."""
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def hide_notices(page) -> None:
    """Hide the page's notices (the software-WebGL one covers the tabs and the view). Clicking their
    close buttons can meet one mid-animation, or after it left by itself; hidden, they take no clicks."""
    page.add_style_tag(content=".mantine-Notification-root { visibility: hidden; }")
