"""Snapshots: keep a response and overlay it, dashed and labelled, on the next setting or vessel.

A chart that offers them (the Loop tab's set-point step, the Ship tab's
zigzag) has a "keep" and a "clear" button. A click only leaves a request;
the loop thread, the one writer of the charts, carries it out at its next
push (:meth:`Snapshots.apply`) with the curve the chart shows then. A kept
curve is drawn against the x of whatever is shown later, NaN outside its
own span, so it lays over another vessel's longer or shorter response.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Curves kept at once; a further keep drops the oldest.
LIMIT = 3
#: Their colours (distinct from the live series), dashed.
COLOURS = ("#0891b2", "#a16207", "#7c3aed")
DASH = (3, 3)


@dataclass(frozen=True)
class Snapshot:
    """One kept curve: its label (vessel and gains) and its samples."""

    label: str
    x: np.ndarray
    y: np.ndarray

    def on(self, x) -> np.ndarray:
        """The curve at ``x`` (linear between its samples, NaN outside them)."""
        return np.interp(np.asarray(x, dtype=float), self.x, self.y, left=np.nan, right=np.nan)


def gains_label(vessel: str, k_p: float, autopilot) -> str:
    """``cargo, PD k_p 0.12 k_d 0.719 s``: which setting a kept curve was."""
    text = f"{vessel}, {autopilot.kind.upper()} k_p {k_p:.3g}"
    if autopilot.has_derivative:
        text += f" k_d {autopilot.k_d:.3g} s"
    if autopilot.has_integral:
        text += f" k_i {autopilot.k_i:.3g} 1/s"
    return text


class Snapshots:
    """The kept curves of one chart and its two buttons."""

    def __init__(self, gui, container, what: str):
        import viser

        with container:
            self.keep_button = gui.add_button(f"Keep this {what}", icon=viser.Icon.PIN,
                                              hint=f"Overlay this {what}, dashed, on the next setting or vessel")
            self.clear_button = gui.add_button("Clear kept curves", icon=viser.Icon.TRASH, disabled=True)
        self.kept: list[Snapshot] = []
        self.pending: str | None = None
        self.keep_button.on_click(lambda _: self.request("keep"))
        self.clear_button.on_click(lambda _: self.request("clear"))

    def request(self, what: str) -> None:
        """Ask for a keep or a clear (any thread): done by the next :meth:`apply`."""
        self.pending = what

    def apply(self, current: Snapshot | None) -> bool:
        """Carry out a pending request with ``current``, the curve shown now (loop thread);
        True when the kept curves changed."""
        what, self.pending = self.pending, None
        if what == "keep" and current is not None:
            self.kept = [*self.kept, current][-LIMIT:]
        elif what == "clear" and self.kept:
            self.kept = []
        else:
            return False
        self.clear_button.disabled = not self.kept
        return True
