"""A tab's page is built in two stages: the first control tab first, the rest, the charts and the 3D view once it is drawn.

Under software WebGL the browser spends its first second on the 3D canvas
and on every message the server sent at connect. Built all at once, the
meshes (three glTF parts, the water grid, labels), the first charts and the
tabs nobody looks at yet arrive in the same batches as the controls on
screen and hold them off it. So a session builds its whole page at once
(every handle exists, so nothing else has to know about the stages), but
:class:`LaterMessages` holds back what belongs inside the tabs not shown at
first (the control panel's other tabs and the chart panel's tabs): the page
first gets the panels, their tab rows and the Run tab, then
:data:`DRAWN_JS`: after the page has painted twice (two animation frames,
so the panel is on screen), it reports back through a hidden text handle,
and only then does the session's loop send what was held, in the order it
was made, and push its first frame, which builds the charts and, a tick
later, the scene.

A page that never reports (a client without a browser, a script blocked)
gets the second stage after :data:`STAGE_WAIT_S` anyway, so nothing waits
on it for long.
"""

from __future__ import annotations

import threading

from workbench.app.views.inputs import run_script

#: Longest wait for the page's report before the charts and scene are sent anyway, s.
STAGE_WAIT_S = 1.0
#: What the page reports once it has painted the control panel.
DRAWN = "drawn"

#: Reports DRAWN to the hidden handle whose uuid replaces UUID, two animation frames after it runs
#: (the messages before it, the control panel, are then on screen), through viser's own channel.
DRAWN_JS = r"""
(() => {
  const report = () => {
    const m = window.__viserMutable;
    if (!m || !m.sendMessage) { setTimeout(report, 50); return; }
    m.sendMessage({type: "GuiUpdateMessage", uuid: "UUID", updates: {value: "DRAWN"}});
  };
  requestAnimationFrame(() => requestAnimationFrame(report));
})();
"""


class DrawnSignal:
    """Set once the page says it has drawn what was sent before this was made (any thread)."""

    def __init__(self, client):
        self._drawn = threading.Event()
        self.handle = client.gui.add_text("drawn", initial_value="", visible=False)
        self.handle.on_update(lambda _: self._on_report())
        run_script(client, DRAWN_JS.replace("UUID", self.handle._impl.uuid).replace("DRAWN", DRAWN))

    def _on_report(self) -> None:
        if self.handle.value == DRAWN:
            self._drawn.set()

    @property
    def drawn(self) -> bool:
        return self._drawn.is_set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait until the page reported (True) or ``timeout_s`` (:data:`STAGE_WAIT_S`) passed (False)."""
        return self._drawn.wait(STAGE_WAIT_S if timeout_s is None else timeout_s)


class LaterMessages:
    """Holds back a client's GUI messages that belong inside chosen containers until :meth:`release`.

    A message belongs to a held container when it creates an element inside
    one (its ``container_uuid``, nested folders included) or changes or
    removes such an element (its ``uuid``); everything else (the tab rows,
    the Run tab, scripts, the hidden report handles) goes out at once. The
    held messages go out in the order they were made, so what the page ends
    up with is what it would have got without the holding. Installed on the
    client's ``gui`` (it stands in for viser's connection there) and taken
    out again by :meth:`release` or :meth:`drop`.
    """

    def __init__(self, gui):
        self._gui = gui
        self._send = gui._websock_interface
        self._held: list | None = []
        self._ids: set[str] = set()
        self._lock = threading.Lock()
        gui._websock_interface = self

    def hold(self, container) -> None:
        """Hold what is built inside ``container`` (a tab, a folder) from now on."""
        with self._lock:
            if self._held is not None:
                self._ids.add(container_id(container))

    @property
    def holding(self) -> int:
        """Messages held now (0 once released)."""
        with self._lock:
            return 0 if self._held is None else len(self._held)

    def queue_message(self, message) -> None:
        with self._lock:
            if self._held is not None and self._belongs(message):
                self._held.append(message)
                return
        self._send.queue_message(message)

    def _belongs(self, message) -> bool:
        uuid = getattr(message, "uuid", None)
        if uuid in self._ids:
            return True
        if getattr(message, "container_uuid", None) in self._ids:
            self._ids.add(uuid)  # what is built inside it (a folder's own elements) is held too
            return True
        return False

    def release(self) -> int:
        """Send every held message, in order, and stop holding; how many were sent."""
        with self._lock, self._send.atomic():
            held, self._held = self._held, None
            # Sent under the lock, so a message made meanwhile for a held element cannot overtake
            # them; as one batch, so viser's sender is woken once, not once a message.
            for message in held or ():
                self._send.queue_message(message)
        self._restore()
        return len(held or ())

    def drop(self) -> None:
        """Forget the held messages and stop holding (the tab is gone)."""
        with self._lock:
            self._held = None
        self._restore()

    def _restore(self) -> None:
        gui, self._gui = self._gui, None
        if gui is not None and gui._websock_interface is self:
            gui._websock_interface = self._send
        # (if something stood in after this, it keeps this holder, which now passes everything on)

    def __getattr__(self, name):
        # everything but queue_message is the connection's own (handlers, locks, atomic, flush)
        if name == "_send":
            raise AttributeError(name)
        return getattr(self._send, name)


def container_id(container) -> str:
    """The id GUI messages name ``container`` by (a tab's, or a folder's handle uuid)."""
    tab_id = getattr(container, "_id", None)
    return tab_id if isinstance(tab_id, str) else container._impl.uuid
