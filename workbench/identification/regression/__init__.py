"""The article's regression methods (§3.3, Eq. 21–31) and their consistent variants.

* ``form`` — Eq. 29 regressors and the θ ↔ (K, T1, T2, T3) map (Eq. 31, corrected)
* ``lssvr``, ``abc`` — LS-SVR / RW-LSSVR in the primal (Eq. 21–28, 30), bee colony for C (Table 3)
* ``article`` — the article's pipeline: ESO states → (RW-)LSSVR, plus least squares
* ``consistent`` — Eq. 29 on state-variable-filtered signals, instrumental variables
"""
