"""Simulation of the steering loop (article Eq. 1, 3, 5), in one package.

* ``discrete`` — the one home of discretisation: zero/first-order hold, Van Loan, the modal recursion
* ``exact`` — the linear loop solved exactly, without a Python loop
* ``controller`` — the digital autopilot and zigzag switch, per sample, for every per-sample loop
* ``stepping`` — the per-sample loop: digital autopilot, gear limits, disturbance, nonlinear Eq. 1
* ``switching`` — zigzag reversals at the interpolated instant the heading crosses its threshold
* ``stretch`` — vectorised stretches of the PD/PID loop between limit events
* ``loop_stream`` — what both streamed loops share: clock, stability check, poles, manoeuvre setters
* ``streaming`` — chunked simulation for the live app
* ``hull``, ``hull_stream`` — a 3-DOF hull as the true ship, offline and streamed chunk by chunk
* ``handover`` — switching the live loop's true ship, so the run continues
* ``run`` — :func:`~workbench.simulation.run.run`, the entry point: true trajectory and measured log
"""
