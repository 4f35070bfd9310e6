"""Tabs without a browser: ``python -m workbench.bench.rawtabs PORT N`` opens N viser WebSocket clients.

Each registers as a viser client (so the server builds it a full session)
and reads every message the server pushes, as a browser would, without
decoding or rendering it: what a server costs per tab, without the
browser's cost on the same processor. Runs as a process of its own (so its
CPU is not the server's) until its standard input closes; it prints
``connected N`` once every client is registered, and at the end the bytes
each one received.
"""

from __future__ import annotations

import sys
import threading

import msgspec
import viser
from viser import _messages
from websockets.sync.client import connect


def open_client(port: int, host: str = "127.0.0.1"):
    """A WebSocket to the server at ``port`` that has introduced itself as a viewer."""
    ws = connect(f"ws://{host}:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                 additional_headers={"Origin": f"http://{host}:{port}"}, open_timeout=60, close_timeout=0.5,
                 max_size=None)
    camera = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, -10.0, 5.0), fov=1.0, near=0.01, far=1000.0,
        image_height=720, image_width=1280, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
    return ws


def main(argv: list[str]) -> int:
    port, n = int(argv[0]), int(argv[1])
    received = [0] * n
    sockets = []

    def read(i, ws):
        try:
            while True:
                received[i] += len(ws.recv())
        except Exception:  # closed: the run is over
            pass

    for i in range(n):
        sockets.append(open_client(port))
        threading.Thread(target=read, args=(i, sockets[-1]), daemon=True).start()
    print(f"connected {n}", flush=True)
    sys.stdin.read()  # until the benchmark closes our input
    for ws in sockets:
        ws.close()
    print("received MB " + " ".join(f"{b / 1e6:.1f}" for b in received), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
