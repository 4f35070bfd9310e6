"""How good an identified model is, and which structure the data support.

* ``noise`` — sensor σ, outliers, the heading noise model, whiteness
* ``uncertainty`` — standard errors, 95 % intervals, the Cramér–Rao bound
* ``loop_bound`` — the exact closed-loop Cramér–Rao bound
* ``validation`` — honest validation (article Step 4, Eq. 32–33): free runs from the measured state
* ``selection`` — the structure-selection rule (``auto``): BIC of the prediction-error innovations
* ``verdict`` — one line: the structure, why, and whether the intervals can be trusted
* ``evidence`` — coverage over repeated runs, residual auto/cross-correlation with bands
* ``manoeuvre`` — zigzag measures of a log, measured beside predicted
"""
