"""The article's pipeline (ESO → Eq. 29 → LS-SVR / RW-LSSVR / LS) as registered methods.

Truths: exact simulated states (Eq. 29 holds to rounding), the nominal cargo
ship, method.md §7's measured size of the ESO-lag bias at ω0 = 45 rad/s and
its 1/ω0 scaling (the observer's ψ''' estimate lags by 4/ω0).
"""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.data import metrics
from workbench.simulation import run as simulation
from workbench.errors import NotIdentifiableError
from workbench.identification import IdentifyOptions, get, identify, methods
from workbench.identification.regression.article import fit_regression
from workbench.identification.regression.form import params_from_theta, regressors
from workbench.data.records import Log
from workbench.ship.vessels import CARGO, PATROL


@pytest.fixture(scope="module")
def cargo_sinusoid_log():
    """The article's experiment: cargo ship, 6000 s at Δt = 0.02 s, sinusoidal set-point, no noise."""
    _, log = simulation.run(CARGO, excitation.article_sinusoid(CARGO), 6000.0, dt=0.02)
    return log


@pytest.fixture(scope="module")
def cargo_multisine_log():
    _, log = simulation.run(CARGO, excitation.default_excitation(CARGO), 3000.0, dt=0.02)
    return log


def test_methods_are_registered():
    names = methods()
    for name in ("rw-lssvr", "lssvr", "ls"):
        assert name in names and names[name]


@pytest.mark.parametrize("method", ["ls", "lssvr", "rw-lssvr"])
@pytest.mark.parametrize("p", [CARGO, PATROL], ids=lambda p: p.name)
def test_fit_regression_on_exact_states_is_exact(method, p):
    t = np.arange(30_000) * 0.02
    traj = simulation.simulate_exact(p, t, excitation.default_excitation(p).setpoint(t))
    X = regressors(traj.r_dot, traj.r, traj.delta_dot, traj.delta)
    theta, b, info = fit_regression(X, traj.r_ddot, method, IdentifyOptions(abc=False))
    np.testing.assert_allclose(params_from_theta(theta), (p.K, p.T1, p.T2, p.T3), rtol=1e-9)
    assert abs(b) < 1e-9 * np.std(traj.r_ddot)
    assert info["condition_number"] < 1e3


@pytest.mark.parametrize("method", ["ls", "lssvr"])
def test_article_experiment_cargo_lands_in_eso_lag_range(cargo_sinusoid_log, method):
    """method.md §7: at ω0 = 45 the ESO lag biases T2 by about +2.5 % and T3 by +1.8 %.

    Measured here with the gear-model δ': T2 +3.0 %, T3 +2.2 %, K and T1 ≈ 0.1 %.
    The article's Table 5 reports errors of the same size (0.7–5 %).
    """
    res = identify(cargo_sinusoid_log, method, IdentifyOptions(T_m=CARGO.T_m))
    err = metrics.parameter_errors(res.params(), CARGO)
    assert 1.5 < err["T2"] < 5.0, err
    assert 1.0 < err["T3"] < 4.0, err
    assert abs(err["T1"]) < 1.0 and abs(err["K"]) < 1.0, err
    assert res.metrics["r2_r_ddot"] > 0.999
    assert res.metrics["heading_fit_percent"] > 99.0


def test_eso_lag_bias_scales_as_one_over_omega0(cargo_sinusoid_log):
    errs = {}
    for omega0 in (45.0, 90.0):
        res = identify(cargo_sinusoid_log, "ls", IdentifyOptions(T_m=CARGO.T_m, eso_omega0=omega0))
        errs[omega0] = metrics.parameter_errors(res.params(), CARGO)
    for name in ("T2", "T3"):
        assert errs[45.0][name] / errs[90.0][name] == pytest.approx(2.0, rel=0.05)


def test_rw_lssvr_on_single_sinusoid_discards_the_transient(cargo_sinusoid_log):
    """The 3σ rule drops the start-up transient, which carries most of the excitation of Eq. 29."""
    from workbench.identification.regression.article import article_states, check_excitation
    from workbench.identification.regression.lssvr import RWLSSVR

    st = article_states(cargo_sinusoid_log, IdentifyOptions(T_m=CARGO.T_m))
    n = int(round(0.6 * len(cargo_sinusoid_log)))
    X = regressors(st["r_dot"], st["r"], st["delta_dot"], st["delta"])[100:n]
    est = RWLSSVR(1e10).fit(X, st["r_ddot"][100:n])
    removed = np.flatnonzero(~est.inliers_)
    assert removed.size > 0.05 * len(X)
    assert removed.max() < 0.1 * len(X)  # all within the first 360 s of the 3600 s
    assert est.condition_number_ > 10 * check_excitation(X)
    try:
        res = identify(cargo_sinusoid_log, "rw-lssvr", IdentifyOptions(T_m=CARGO.T_m))
    except NotIdentifiableError as exc:
        assert "3σ rule removed" in str(exc)
    else:
        assert any("took most of the excitation" in w for w in res.warnings), res.warnings


def test_rw_lssvr_result_is_complete(cargo_multisine_log):
    n = len(cargo_multisine_log)
    res = identify(cargo_multisine_log, "rw-lssvr", IdentifyOptions(T_m=CARGO.T_m))
    err = metrics.parameter_errors(res.params(), CARGO)
    assert max(abs(v) for v in err.values()) < 10.0, err  # ESO lag, multisine: T2, T3 ≈ +8 %
    assert res.T1 >= res.T2 > 0
    n_val = n - int(round(0.6 * n))
    for key in ("t_val", "r_ddot_target", "r_ddot_pred", "heading_val", "heading_sim"):
        assert res.overlay.validation_series()[key].shape == (n_val,)
    np.testing.assert_array_equal(res.overlay.validation_series()["t_val"], cargo_multisine_log.t[-n_val:])
    for key in ("C", "eso_omega0", "eso_discretisation", "outliers_removed", "iterations", "n_train", "n_val"):
        assert key in res.settings
    assert res.settings["n_val"] == n_val
    assert 1e-2 <= res.settings["C"] <= 1e10
    assert res.settings["tuning"]["method"] == "abc"
    assert res.metrics["r2_r_ddot"] > 0.99 and res.metrics["heading_fit_percent"] > 95.0
    np.testing.assert_allclose(params_from_theta(res.theta), (res.K, res.T1, res.T2, res.T3), rtol=1e-12)
    assert res.to_dict()["method"] == "rw-lssvr"


def test_rudder_observer_used_without_T_m(cargo_multisine_log):
    res = get("ls")(cargo_multisine_log, IdentifyOptions(T_m=None))
    assert res.settings["rudder_rate"].startswith("rudder observer")
    res_gear = get("ls")(cargo_multisine_log, IdentifyOptions(T_m=CARGO.T_m))
    assert res_gear.settings["rudder_rate"].startswith("gear model")


def test_no_excitation_is_not_identifiable():
    t = np.arange(5000) * 0.02
    log = Log(t=t, heading=np.full(t.size, 0.3), rudder=np.zeros(t.size))
    with pytest.raises(NotIdentifiableError, match="constant over the training data"):
        identify(log, "lssvr", IdentifyOptions())


def test_too_short_log():
    t = np.arange(60) * 0.02
    log = Log(t=t, heading=np.sin(t), rudder=np.cos(t))
    with pytest.raises(NotIdentifiableError, match="log too short"):
        identify(log, "ls", IdentifyOptions())
