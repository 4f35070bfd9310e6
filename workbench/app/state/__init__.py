"""A browser tab's state without any GUI: what it asked for, simulates, records and identifies.

* ``settings`` — a frozen snapshot of every control value and the rules that clean it
* ``live`` — the live closed loop: simulate, measure, observe, record
* ``recording`` — the recorded log and the history behind the plots
* ``frames`` — one tick as plain data (what the page pushes)
* ``jobs`` — one identification at a time, off the simulation loop
* ``results`` — an identification result as the page shows it
* ``scenarios`` — scenario presets
* ``text`` — outside text made safe to show
"""
