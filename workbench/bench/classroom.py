"""How fast a lecturer's push reaches a classroom: ``run_push(n_tabs)``.

Starts a ``--classroom`` server in this process (recordings not saved),
opens one lecturer and ``n_tabs`` student tabs as raw viser WebSocket
clients (:class:`ListeningClient`: each gets a full session and reads
every message the server sends it, as a page would, without drawing),
lets them stream for a while, then has the lecturer push a lesson and
measures, per student, the wall time from the lecturer's click until the
student's socket carries the lesson line (which a student tab shows only
once its session has been set up for the lesson). Reports the slowest and
median times over ``pushes`` pushes, and the server's CPU share while the
tabs stream.
"""

from __future__ import annotations

import os
import statistics
import threading
import time


class ListeningClient:
    """A viser client over a raw WebSocket that reads every message and notes when ``marker`` arrives."""

    def __init__(self, port: int, host: str = "127.0.0.1"):
        import msgspec
        import viser
        from viser import _messages
        from websockets.sync.client import connect

        self._encode = lambda m: msgspec.msgpack.encode(m.as_serializable_dict())
        self._messages = _messages
        self.ws = connect(f"ws://{host}:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                          additional_headers={"Origin": f"http://{host}:{port}"}, open_timeout=30,
                          close_timeout=0.5, max_size=None)
        self.lock = threading.Lock()
        self.markers: dict[bytes, float] = {}  # marker → monotonic time it first arrived
        self.frames = 0
        self.closed = False
        self._reader = threading.Thread(target=self._read, daemon=True, name="listening-client")
        self._reader.start()
        self.send(_messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, -10.0, 5.0), fov=1.0, near=0.01, far=1000.0,
            image_height=720, image_width=1280, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0)))

    def watch(self, marker: bytes) -> None:
        with self.lock:
            self.markers.setdefault(marker, None)

    def seen(self, marker: bytes) -> float | None:
        with self.lock:
            return self.markers.get(marker)

    def _read(self) -> None:
        import zstandard

        unzip = zstandard.ZstdDecompressor()
        try:
            for frame in self.ws:
                if not isinstance(frame, bytes) or len(frame) < 16:
                    continue
                size = int.from_bytes(frame[0:8], "little")
                packed = int.from_bytes(frame[8:16], "little")
                inner = unzip.decompress(frame[16:16 + packed], max_output_size=size)
                now = time.monotonic()
                with self.lock:
                    self.frames += 1
                    for marker, when in self.markers.items():
                        if when is None and marker in inner:
                            self.markers[marker] = now
        except Exception:  # noqa: BLE001 - the socket closed
            pass
        self.closed = True

    def send(self, message) -> None:
        self.ws.send(self._encode(message))

    def set_value(self, handle, value) -> None:
        self.send(self._messages.GuiUpdateMessage(uuid=handle._impl.uuid, updates={"value": value}))

    def click(self, handle) -> None:
        self.set_value(handle, True)

    def close(self) -> None:
        self.ws.close()


def lesson_marker(number: int) -> bytes:
    """Bytes every student's socket carries once lesson ``number`` is set up in its tab."""
    return f"Lesson {number}** from the lecturer".encode()


def open_classroom(server, n: int) -> list:
    """``n`` listening clients, each with its session and Classroom folder; [(client, panel), ...]."""
    from workbench.bench.browser import wait_for

    hub = server.workbench_classroom
    out = []
    for _ in range(n):
        before = set(hub.panels)
        client = ListeningClient(server.get_port())
        wait_for(lambda: set(hub.panels) - before, 60)
        tab = (set(hub.panels) - before).pop()
        out.append((client, hub.panels[tab]))
    return out


def unlock(client, panel, token: str, timeout_s: float = 20.0) -> None:
    from workbench.bench.browser import wait_for

    client.set_value(panel.token_box, token)
    wait_for(lambda: panel.token_box.value == token, timeout_s)
    client.click(panel.unlock_button)
    wait_for(lambda: panel.push_button is not None, timeout_s)


def _pool_main(port: int, n: int, lessons: int) -> None:
    """The student tabs, in a process of their own (their reading must not load the server's
    interpreter): connects ``n`` listening clients, says ``ready``, then prints one JSON line
    per lesson 1 … ``lessons`` with the time each client's socket carried it."""
    import json

    clients = []
    for _ in range(n):
        client = ListeningClient(port)
        for k in range(1, lessons + 1):
            client.watch(lesson_marker(k))
        clients.append(client)
    print("ready", flush=True)
    for k in range(1, lessons + 1):
        marker = lesson_marker(k)
        while any(c.seen(marker) is None for c in clients):
            time.sleep(0.005)
        print(json.dumps({"lesson": k, "seen": [c.seen(marker) for c in clients]}), flush=True)
    for client in clients:
        client.close()


def run_push(n_tabs: int, pushes: int = 3, stream_s: float = 10.0, vessel: str = "cargo") -> dict:
    """Push ``pushes`` lessons to ``n_tabs`` streaming student tabs; the arrival times (s from the click).

    The students are raw clients in a separate process; CLOCK_MONOTONIC is the machine's, so
    their arrival times and the click's compare directly.
    """
    import json
    import subprocess
    import sys

    from workbench.app.server import serve, shutdown
    from workbench.app.state.scenarios import SCENARIOS
    from workbench.bench.browser import wait_for

    server = serve(host="127.0.0.1", port=0, vessel=vessel, block=False, recordings=None, classroom=True)
    pool = None
    try:
        hub = server.workbench_classroom
        (lecturer, lpanel), = open_classroom(server, 1)
        unlock(lecturer, lpanel, hub.state.token)
        pool = subprocess.Popen([sys.executable, "-m", "workbench.bench.classroom", "--pool", str(server.get_port()),
                                 str(n_tabs), str(pushes)], stdout=subprocess.PIPE, text=True)
        if pool.stdout.readline().strip() != "ready":
            raise RuntimeError("the student clients did not start")
        wait_for(lambda: len(hub.panels) == n_tabs + 1, 120)
        cpu0, wall0 = os.times(), time.monotonic()
        time.sleep(stream_s)  # the tabs stream as they would in a lesson
        t = os.times()
        cpu = (t.user + t.system - cpu0.user - cpu0.system) / (time.monotonic() - wall0)
        names = list(SCENARIOS)
        slowest, medians, set_up = [], [], []
        for k in range(pushes):
            lpanel.session.controls.scenario.value = names[(k + 1) % len(names)]
            clicked = time.monotonic()
            lecturer.click(lpanel.push_button)
            report = json.loads(pool.stdout.readline())
            delays = [seen - clicked for seen in report["seen"]]
            slowest.append(max(delays))
            medians.append(statistics.median(delays))
            wait_for(lambda: hub.last_push and hub.last_push["lesson"] == report["lesson"], 60)
            set_up.append(hub.last_push["set_up_s"])
            time.sleep(2.0)
        lecturer.close()
        return {"tabs": n_tabs, "pushes": pushes, "push_to_all_s_max": max(slowest),
                "push_to_all_s_each": slowest, "push_median_s_each": medians, "set_up_all_s_each": set_up,
                "server_cpu_percent_streaming": 100 * cpu, "loadavg": os.getloadavg()}
    finally:
        if pool is not None:
            try:
                pool.wait(30)  # it ends by itself after the last lesson
            except subprocess.TimeoutExpired:
                pool.kill()  # a run that failed part-way: its clients wait for lessons never pushed
                pool.wait()
        shutdown(server)


if __name__ == "__main__":
    import json
    import sys

    if sys.argv[1:2] == ["--pool"]:
        _pool_main(*map(int, sys.argv[2:5]))
    else:
        print(json.dumps(run_push(int(sys.argv[1]) if len(sys.argv) > 1 else 10), indent=1))
