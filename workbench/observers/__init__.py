"""State estimation from heading and rudder logs.

* ``eso`` — the article's extended state observer (Eq. 7–9, 18–20) and the rudder channel
* ``svf`` — the state-variable filter of the consistent regression (method.md §7)
* ``ekf`` — the Kalman estimate the article compares the ESO with (Table 4)
* ``tuning`` — the ESO re-run over a recorded window: per-state errors and RMS

Import what you need from its module; this package imports none of them, so a
caller that only needs a name (below) does not load scipy.signal.
"""

#: How the ESO's continuous equations become a recursion (method.md §7: zero- and
#: first-order hold fail at the article's ω0·Δt; forward Euler is the article's Eq. 11).
DISCRETISATIONS = ("tustin", "euler")
