"""Where the ship is: position from heading and forward speed.

The Nomoto model assumes a constant forward speed U and neglects sway
(drift angle), so the track follows the heading (Fossen 2011, §7.1)::

    x' = U·cos ψ   (north),   y' = U·sin ψ   (east)

Between samples the heading is taken as linear (constant yaw rate), for which
the step is exact: an arc of radius U/r,

    Δx = U·Δt·sinc(Δψ/2)·cos ψ̄,   Δy = U·Δt·sinc(Δψ/2)·sin ψ̄,   ψ̄ = (ψ[k] + ψ[k+1])/2,

with sinc(a) = sin(a)/a. A steady turn therefore closes a circle of radius
U/r exactly, whatever the step.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InvalidParametersError


def track(psi: np.ndarray, dt: float, speed: float, start=(0.0, 0.0), psi_before: float | None = None):
    """North and east positions (m) at the samples of ``psi`` (rad).

    ``start`` is the position at the sample before the first one when
    ``psi_before`` (its heading) is given, otherwise at the first sample:
    so consecutive chunks continue one track.
    """
    if not (np.isfinite(speed) and speed >= 0 and dt > 0):
        raise InvalidParametersError(f"speed must be ≥ 0 m/s and dt > 0 s, got {speed!r}, {dt!r}")
    psi = np.asarray(psi, dtype=float)
    if psi_before is None:
        headings = psi
        x0, y0 = start
        offset = 0
    else:
        headings = np.concatenate([[psi_before], psi])
        x0, y0 = start
        offset = 1
    mean = 0.5 * (headings[1:] + headings[:-1])
    chord = speed * dt * np.sinc(np.diff(headings) / (2 * np.pi))
    north = np.concatenate([[x0], x0 + np.cumsum(chord * np.cos(mean))])
    east = np.concatenate([[y0], y0 + np.cumsum(chord * np.sin(mean))])
    return north[offset:], east[offset:]
