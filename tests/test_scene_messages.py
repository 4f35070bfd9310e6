"""A streaming tab's messages per tick (a real viser server, its outgoing queue counted).

The browser's sender pays per message, so the set-point course rides on the compass frame (the
ship's move costs it no message of its own) and the rudder's text label is sent at a few Hz.
Truth: the same session and ticks counted twice in one test, once with the label sent on every
update (as before) and once as shipped, plus the message the grouping removes (no position is
ever sent for the set-point node). Counts are of messages, not of time.
"""

from __future__ import annotations

import collections

import numpy as np
from viser import _messages
from viser.infra import _infra

from support import run_ticks

SCENE_TYPES = (_messages.SetPositionMessage, _messages.SetOrientationMessage, _messages.SceneNodeUpdateMessage)


def _count(session, monkeypatch, ticks: int):
    """(messages per tick, scene messages per scene update, chart data messages, scene messages in order)."""
    sent = []
    queue = _infra.WebsockMessageHandler.queue_message

    def counting(handler, message):
        sent.append(message)
        return queue(handler, message)

    monkeypatch.setattr(_infra.WebsockMessageHandler, "queue_message", counting)
    scenes = collections.Counter()
    push_scene = session.page.push_scene
    monkeypatch.setattr(session.page, "push_scene", lambda frame: (scenes.update(["n"]), push_scene(frame)))
    run_ticks(session, ticks)
    monkeypatch.undo()
    scene = [m for m in sent if isinstance(m, SCENE_TYPES)]
    charts = [m for m in sent if isinstance(m, _messages.GuiUpdateMessage) and "data" in m.updates]
    return len(sent) / ticks, len(scene) / max(scenes["n"], 1), len(charts), scene


def _key(message):
    return type(message).__name__, message.name, tuple(sorted(getattr(message, "updates", {})))


def _value(message):
    if isinstance(message, _messages.SceneNodeUpdateMessage):
        return repr({k: np.asarray(v).tolist() for k, v in message.updates.items()})
    return repr(tuple(np.asarray(message.position if hasattr(message, "position") else message.wxyz).tolist()))


def test_a_streaming_tab_sends_fewer_scene_messages_and_no_unchanged_write(session, monkeypatch):
    session.configure(excitation="steps", amplitude_deg=10.0, warp=50)
    run_ticks(session, 30)
    scene = session.page.scene
    scene.writes.enabled, scene.rudder_text_s = False, 0.0
    old_tick, old_scene, old_charts, _ = _count(session, monkeypatch, 60)
    scene.writes.enabled, scene.rudder_text_s = True, 0.25
    new_tick, new_scene, new_charts, sent = _count(session, monkeypatch, 60)
    print(f"messages per tick {old_tick:.2f} → {new_tick:.2f}; per scene update {old_scene:.2f} → {new_scene:.2f}")
    assert old_scene >= 9  # every moving node, the rudder's text on every update
    assert new_scene <= old_scene - 0.5  # the text at 4 Hz of ~10 scene updates a second
    assert not any(isinstance(m, _messages.SetPositionMessage) and "setpoint" in m.name and m.name != "/labels/setpoint"
                   for m in sent)  # the set-point course moves with the compass frame
    assert new_tick < old_tick
    assert new_charts == old_charts  # the charts keep the push rate
    last = {}
    for message in sent:  # no node property is sent twice in a row with the same value
        key, value = _key(message), _value(message)
        assert last.get(key) != value, key
        last[key] = value
