"""The Vessel tab's speed slider (knots) and its readout: what a change of speed rebuilds.

The slider is bound to ``Settings.speed_kn`` like any other field
(:func:`workbench.app.controls.binding.bindings`); a change rescales the
simulated hull through K′, T′ and moves the path speed
(:meth:`workbench.app.state.live.LiveLoop.set_speed`), and the Loop tab and
the poles follow (``session._show_poles``). A preset switch puts the slider
back on the new preset's service speed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # (type hints only)
    import viser

from workbench.ship.fleet import Vessel
from workbench.ship.vessels import NomotoParams
from workbench.app.state.settings import LIMITS
from workbench.app.state.speed import SPEED_STEP_KN, service_speed_kn, speed_markdown


def shown_kn(vessel: Vessel) -> float:
    """The slider's value for ``vessel``'s service speed (on its 0.1 kn grid, so it snaps back to it)."""
    service = service_speed_kn(vessel)
    return round(service, 1)


def build_speed_controls(gui: viser.GuiApi, vessel: Vessel) -> dict:
    """The speed slider and its readout (call inside the Vessel tab); field → handle."""
    lo, hi = LIMITS["speed_kn"]
    slider = gui.add_slider("Speed U (kn)",
                            min=lo, max=hi, step=SPEED_STEP_KN, initial_value=shown_kn(vessel))
    text = gui.add_markdown(speed_markdown(vessel.params, vessel, None))
    return {"speed_kn": slider, "speed_text": text}


def show_speed(controls, vessel: Vessel) -> None:
    """Put the slider on ``vessel``'s service speed (the caller suspends the callbacks)."""
    handle = getattr(controls, "speed_kn", None)
    if handle is not None and handle.value != shown_kn(vessel):
        handle.value = shown_kn(vessel)


def show_speed_text(controls, params: NomotoParams, vessel: Vessel, speed_kn: float | None) -> None:
    text = getattr(controls, "speed_text", None)
    if text is not None:
        text.content = speed_markdown(params, vessel, speed_kn)


def apply_speed(session) -> None:
    """The speed changed (under the session lock): rescale the hull and the path, redraw the loop."""
    session.live.set_speed(session.settings)
    session._show_poles(session.params)
