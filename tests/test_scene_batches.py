"""How a streaming tab's pushes reach the browser: one batch a tick, the scene with the charts.

viser's browser applies a batch of GUI updates only as it arrives and one that touches the
3D scene at its next WebGL frame. While the tab streams, the scene rides in the charts'
batch (one wake-up of viser's sender a tick instead of 1.67: 12 % of the tab's server
CPU); what a control changed goes out as a GUI batch of its own, with no scene in it.
Truth: the frames a real server sends a raw WebSocket client, decoded as the browser does.
"""

from __future__ import annotations

import time

from support import RawClient, frame_messages
from workbench.app.server import serve, shutdown
from workbench.bench.browser import wait_for

SCENE = {"SetPositionMessage", "SetOrientationMessage", "SceneNodeUpdateMessage"}


def _kinds(messages) -> tuple[bool, bool]:
    """(carries chart data, carries a scene update)."""
    charts = any(m["type"] == "GuiUpdateMessage" and "data" in m.get("updates", {}) for m in messages)
    return charts, any(m["type"] in SCENE and str(m.get("name", "")).startswith("/") for m in messages)


def _frames(client, seconds: float) -> list[tuple[float, bool, bool]]:
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        out.append((time.monotonic(), *_kinds(frame_messages(client.ws.recv(timeout=5)))))
    return out


def test_streaming_sends_the_scene_with_the_charts_and_a_control_change_without_it():
    server = serve(host="127.0.0.1", port=0, block=False, recordings=None)
    client = None
    try:
        client = RawClient(server.get_port())
        wait_for(lambda: len(server.workbench_sessions) == 1, 30)
        session = next(iter(server.workbench_sessions.values()))
        wait_for(lambda: session.ticks > 20, 30)  # past the first stage and its urgent frames
        _frames(client, 1.0)
        frames = _frames(client, 3.0)
        scene = [f for f in frames if f[2]]
        assert len(scene) >= 15  # 10 scene updates a second
        assert all(charts for _, charts, _ in scene)  # never a scene batch of its own
        # A control change: its charts leave at once, without the scene (held a second anyway)
        changed = time.monotonic()
        client.set_value(session.controls.window, 120.0)
        after = [f for f in _frames(client, 0.5) if f[0] > changed and f[1]]
        assert after and not after[0][2]
        wait_for(lambda: session.settings.window_s == 120.0, 5)
    finally:
        if client is not None:
            client.close()
        shutdown(server)
