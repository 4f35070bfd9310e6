"""The identified model structures and the heading response they simulate (article Eq. 1, corrected; Norrbin).

* ``structures`` — first-order, second-order and nonlinear models that simulate themselves
* ``response`` — the rudder-driven heading of the linear models (Eq. 1 in partial fractions)
"""
