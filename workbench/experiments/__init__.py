"""What a user does to the ship: set-points, standard manoeuvres and the responses that teach the loop.

* ``excitation`` — heading set-points and manoeuvres that excite the loop
* ``manoeuvres`` — zigzags, turning circle and their measures beside IMO MSC.137(76)
* ``hull_manoeuvres`` — zigzag and turning circle of the 3-DOF hull (speed loss, drift)
* ``kempf`` — Kempf's zigzag analysis: the first-order K and T from a zigzag run (Nomoto 1957)
* ``spiral`` — Dieudonné's spiral and Bech's reverse spiral: the steady r–δ curve and its loop
* ``responses`` — open-loop step and Bode, closed-loop modes and zeros (the Ship and Loop tabs)
"""
