"""Data and their checks: records between the stages, CSV logs, strict JSON, metrics, input checks.

* ``records`` — true trajectories and measured logs
* ``logio`` / ``logtable`` — heading/rudder CSV logs (the one place degrees become radians)
* ``jsonsafe`` — strict JSON from any result
* ``metrics`` — RMSE, R² (article Eq. 32–33) and the fit % of a free run
* ``checks`` — the input checks (positive, finite, in range) shared by the core
"""
