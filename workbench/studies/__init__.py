"""Studies that run the whole chain many times: the article's experiment and the Monte Carlo comparison.

* ``reproduce`` — the article's §4 experiment and its Tables 4–6
* ``compare`` — every identification method against the truth and the Cramér–Rao bound
* ``synthetic`` — realistic simulated zigzag logs of a nonlinear ship
* ``hull_fit`` — what a Nomoto fit makes of the 3-DOF KVLCC2 hull
* ``batch`` — many logs identified into one table
* ``cluster`` — where independent tasks run: in process, or on a Dask cluster (the optional extra)
"""
