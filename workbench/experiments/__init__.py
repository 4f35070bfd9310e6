"""What a user does to the ship: set-points, standard manoeuvres and the responses that teach the loop.

* ``excitation`` — heading set-points and manoeuvres that excite the loop
* ``manoeuvres`` — zigzags, turning circle and their measures beside IMO MSC.137(76)
* ``hull_manoeuvres`` — zigzag and turning circle of the 3-DOF hull (speed loss, drift)
* ``responses`` — open-loop step and Bode, closed-loop modes and zeros (the Ship and Loop tabs)
"""
