"""Heading fits: the identifiers that fit the measured heading from the rudder, one per structure.

* ``prepare`` — the log as these identifiers see it: cleaned, split, σ, input, initial state
* ``gear`` — the steering gear fitted to the log's command (Eq. 3)
* ``decimate`` — long logs at a rate set by the ship
* ``first_order``, ``nonlinear``, ``output_error`` (with ``varpro``), ``nonlinear_second`` — one fit per structure
* ``fits`` — those fits as registered methods, and ``auto``
* ``kempf`` — Kempf's zigzag analysis (Nomoto 1957) as the ``kempf`` method: first-order K, T of a zigzag
"""
