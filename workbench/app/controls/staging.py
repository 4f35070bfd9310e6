"""A tab's page is built in two stages: the control panel first, the charts and the 3D view once it is drawn.

Under software WebGL the browser spends its first second on the 3D canvas
and on every message the server sent at connect. Built all at once, the
meshes (three glTF parts, the water grid, labels) and the first charts
arrive in the same batches as the controls and hold them off the screen.
So a session sends its controls, then :data:`DRAWN_JS`: after the page has
painted twice (two animation frames, so the panel is on screen), it reports
back through a hidden text handle, and only then does the session's loop
push its first frame, which builds the charts and, a tick later, the scene.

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
