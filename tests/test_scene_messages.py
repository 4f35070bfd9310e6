"""A streaming tab's messages per tick (a real viser server, its outgoing queue counted).

viser pays per message (its loop thread and its sender), so the ship stays at the origin and
the earth-fixed world (water, trail) moves under it as one frame; the compass, the set-point
course and the labels sit about the origin and are sent only when the set-point changes; the
rudder's text label is sent at a few Hz. Truths: the same session and ticks counted twice in one
test, once with every write made and the label sent on every update (as before) and once as
shipped; the names of the messages a cruising ship sends, listed here; the set-point the
session holds. Counts are of messages, not of time.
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
    assert old_scene >= 6  # world, yaw, rudder, its text, water, trail head on every update
    assert new_scene <= old_scene - 0.5  # the text at 4 Hz of ~10 scene updates a second
    assert not any(isinstance(m, _messages.SetPositionMessage) and m.name in ("/vessel", "/compass", "/compass/setpoint")
                   for m in sent)  # the ship and its marks stay at the origin
    assert new_tick < old_tick
    assert new_charts == old_charts  # the charts keep the push rate
    last = {}
    for message in sent:  # no node property is sent twice in a row with the same value
        key, value = _key(message), _value(message)
        assert last.get(key) != value, key
        last[key] = value


def _scene_batches(session, monkeypatch, ticks: int) -> list[list]:
    """The messages each scene update queued (its batch), over ``ticks`` ticks."""
    batches, current = [], None
    queue = _infra.WebsockMessageHandler.queue_message

    def counting(handler, message):
        if current is not None:
            current.append(message)
        return queue(handler, message)

    push_scene = session.page.push_scene

    def counted(frame):
        nonlocal current
        current = []
        try:
            push_scene(frame)
        finally:
            batches.append(current)
            current = None

    monkeypatch.setattr(_infra.WebsockMessageHandler, "queue_message", counting)
    monkeypatch.setattr(session.page, "push_scene", counted)
    run_ticks(session, ticks)
    monkeypatch.undo()
    return batches


#: What a cruising ship may send per scene update: the world's move, the ship's yaw, the rudder's
#: deflection and text, the trail's head (and once a second the whole trail), the water's cell jump.
CRUISING_NAMES = {"/world", "/vessel", "/vessel/rudder", "/vessel/rudder_label", "/world/trail_head",
                  "/world/trail", "/world/water"}


def test_a_cruising_ship_sends_at_most_five_messages_per_scene_update_and_its_marks_none(session, monkeypatch):
    """A steady course at warp 10 (set-point steps 5000 s apart: held): at most 5 messages per scene update (every
    message its batch queued), none for the compass or the labels. (That the camera sends nothing
    while the ship sails: test_app_views.)"""
    session.configure(excitation="steps", period_s=5000.0, amplitude_deg=10.0, warp=10.0)
    run_ticks(session, 30)
    psi_set = session.live.history.last("psi_set")
    batches = _scene_batches(session, monkeypatch, 90)
    assert session.live.history.last("psi_set") == psi_set  # the set-point was steady
    sent = [m for batch in batches for m in batch]
    per_update = len(sent) / len(batches)
    print(f"{len(batches)} scene updates, {per_update:.2f} messages each:",
          collections.Counter(getattr(m, "name", type(m).__name__) for m in sent))
    assert len(batches) >= 50 and per_update <= 5.0
    names = {getattr(m, "name", type(m).__name__) for m in sent}
    assert names <= CRUISING_NAMES, names - CRUISING_NAMES
    assert sum(getattr(m, "name", None) == "/world" for m in sent) == len(batches)  # the ship sailed on


def test_the_marks_are_sent_when_the_set_point_changes(session, monkeypatch):
    """Steps of the set-point: the course and the set-point label are sent in the updates where
    ψ_set changed (and only then: the north and east labels never move)."""
    session.configure(excitation="steps", amplitude_deg=20.0, warp=50)
    run_ticks(session, 30)  # past the hold after the control change: the marks were placed once
    scene = session.page.scene
    placed = []
    place = scene._place_marks
    monkeypatch.setattr(scene, "_place_marks", lambda psi_set: (placed.append(psi_set), place(psi_set)))
    batches = _scene_batches(session, monkeypatch, 150)
    changed = [i for i in range(1, len(placed)) if placed[i] != placed[i - 1]]
    assert changed, "the steps changed the set-point"
    for i, batch in enumerate(batches[:len(placed)]):
        marks = {m.name for m in batch if getattr(m, "name", "").startswith(("/labels", "/compass"))}
        if i in changed:
            assert {"/compass/setpoint", "/labels/setpoint"} <= marks, (i, marks)
        else:
            assert not marks, (i, marks)
        assert not marks & {"/labels/north", "/labels/east"}
