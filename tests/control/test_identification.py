"""System identification (eq. 4), the trigger (eq. 5) and the SI policies."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from semantic_mpc.control.bench import THETA_BESTEST, bench_setup, si_dataset
from semantic_mpc.control.identification import (
    SIData,
    SIPolicy,
    identify,
    trigger_rmse,
    window_rmse,
)
from semantic_mpc.control.setup import Theta
from semantic_mpc.errors import IdentificationError, ValidationError

TRUTH = np.array(THETA_BESTEST)
DT = 300.0


def _fit(data, **kw):
    d = dict(data)
    area = float(d.pop("area"))
    args = dict(theta0=TRUTH, lower=TRUTH * 0.1, upper=TRUTH * 10, area=area, dt=DT)
    args.update(kw)
    return identify(**d, **args)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(r=st.floats(0.5, 2.0), c=st.floats(0.5, 2.0), alpha=st.floats(0.5, 2.0),
       noise=st.floats(0.0, 0.001), seed=st.integers(0, 10_000))
def test_si_recovers_theta_within_2_percent(r, c, alpha, noise, seed):
    """Process noise up to 1 mK per step: the estimator is exact without noise (checked to
    1e-12) and R_w's statistical spread is ~ noise / (sqrt(N) std(T - T_amb) dt/(R C)), which
    for a slow zone (R, C x2) reaches 2 % (1 sigma) at 4 mK; the benchmark uses 10 mK on
    the nominal zone."""
    theta = tuple(TRUTH * [r, c, alpha])
    data = si_dataset(n_samples=2016, seed=seed, noise=noise, theta=theta)
    res = _fit(data, theta0=TRUTH * 1.3)  # start away from the truth, bounds around θ0
    assert res.success, res.message
    np.testing.assert_allclose(res.theta.as_tuple(), theta, rtol=0.02)
    assert res.n_used == 2015 and res.n_dropped == 0
    assert res.rmse <= noise * 1.2 + 1e-6


def test_multi_step_objective_recovers_theta():
    data = si_dataset(n_samples=2016, seed=4, noise=0.005)
    res = _fit(data, theta0=TRUTH * [1.5, 0.7, 1.3], objective="multi-step", horizon=96)
    assert res.success, res.message
    assert res.objective == "multi-step"
    np.testing.assert_allclose(res.theta.as_tuple(), TRUTH, rtol=0.02)
    assert res.n_used == (2015 // 96) * 96


def test_nan_and_gaps_are_dropped_and_counted():
    data = si_dataset(n_samples=2016, seed=9, noise=0.01)
    rng = np.random.default_rng(0)
    t = data["t_zone"].copy()
    t[rng.choice(2016, 60, replace=False)] = np.nan
    t[1000:1040] = np.nan  # a gap
    amb = data["t_amb"].copy()
    amb[5] = np.nan
    ok = np.isfinite(t[:-1]) & np.isfinite(t[1:]) & np.isfinite(amb[:-1])
    res = _fit({**data, "t_zone": t, "t_amb": amb}, theta0=TRUTH * 0.8)
    assert res.success
    assert res.n_used == int(ok.sum())
    assert res.n_dropped == 2015 - int(ok.sum()) > 100
    np.testing.assert_allclose(res.theta.as_tuple(), TRUTH, rtol=0.02)
    ms = _fit({**data, "t_zone": t}, objective="multi-step", horizon=96)
    assert ms.success and ms.n_dropped > 0


def test_insufficient_data_is_a_result_not_an_exception():
    data = si_dataset(n_samples=50, seed=1)
    t = np.full(50, np.nan)
    t[:3] = 22.0
    res = _fit({**data, "t_zone": t})
    assert not res.success and res.status == "insufficient_data"
    assert "only 2 valid residuals" in res.message
    assert res.theta == Theta.from_sequence(TRUTH)


def test_weights_of_one_change_nothing_and_zero_weights_drop_samples():
    data = si_dataset(n_samples=600, seed=2, noise=0.01)
    a = _fit(data, theta0=TRUTH * 1.2)
    b = _fit(data, theta0=TRUTH * 1.2, weights=np.ones(599))
    np.testing.assert_allclose(a.theta.as_tuple(), b.theta.as_tuple(), rtol=1e-10)
    w = np.ones(599)
    w[:300] = 0.0
    c = _fit(data, theta0=TRUTH * 1.2, weights=w)
    d = _fit({k: (v[300:] if isinstance(v, np.ndarray) else v) for k, v in data.items()},
             theta0=TRUTH * 1.2)
    np.testing.assert_allclose(c.theta.as_tuple(), d.theta.as_tuple(), rtol=1e-6)


def test_bad_identification_setups_raise_naming_the_argument():
    data = si_dataset(n_samples=100, seed=1)
    with pytest.raises(IdentificationError, match=r"objective: expected one of"):
        _fit(data, objective="two-step")
    with pytest.raises(IdentificationError, match=r"horizon: the multi-step objective needs"):
        _fit(data, objective="multi-step")
    with pytest.raises(IdentificationError, match=r"lower.c_z: .* is above upper.c_z"):
        _fit(data, lower=TRUTH * [0.1, 20, 0.1])
    with pytest.raises(IdentificationError, match=r"q_hvac: expected 100 \(or 99\) values"):
        _fit({**data, "q_hvac": np.zeros(7)})
    with pytest.raises(IdentificationError, match=r"theta0: expected r_w > 0"):
        _fit(data, theta0=(-1.0, 1.0, 1.0))
    with pytest.raises(IdentificationError, match=r"weights: expected finite non-negative"):
        _fit(data, weights=-np.ones(99))
    with pytest.raises(IdentificationError, match=r"area: expected a positive floor area"):
        _fit(data, area=0.0)


def test_trigger_rmse_is_eq5():
    data = si_dataset(n_samples=300, seed=5, noise=0.0)
    area = data.pop("area")
    assert trigger_rmse(TRUTH, **data, area=area, dt=DT) == pytest.approx(0.0, abs=1e-9)
    off = TRUTH * [2.0, 1.0, 1.0]
    from semantic_mpc.control.rc_model import one_step_errors

    eps = one_step_errors(off, **data, area=area, dt=DT)
    assert trigger_rmse(off, **data, area=area, dt=DT) == pytest.approx(
        np.sqrt(np.mean(eps**2)), rel=1e-12)


# -- policy ------------------------------------------------------------------------------------
def _stream(n, k_change, factor, seed, noise=0.01, before=1.0):
    """1R1C data (the inputs of ``si_dataset``) with R_w = ``before`` x nominal up to sample
    ``k_change`` and ``factor`` x nominal from there on."""
    from semantic_mpc.control.rc_model import discretise

    a = si_dataset(n_samples=n, seed=seed, noise=noise)
    t = a["t_zone"].copy()
    rng = np.random.default_rng(seed + 99)
    for k in range(n - 1):
        r = TRUTH[0] * (factor if k >= k_change else before)
        if r == TRUTH[0] and before == 1.0 and k < k_change:
            continue  # the nominal part as generated by si_dataset
        d = discretise((r, TRUTH[1], TRUTH[2]), DT)
        t[k + 1] = (d.a * t[k] + d.b * (a["t_amb"][k] / r + a["q_hvac"][k]
                                         + a["q_int"][k] * a["area"] + TRUTH[2] * a["solar"][k])
                    + rng.normal(0, noise))
    return SIData(t_zone=t, t_amb=a["t_amb"], q_hvac=a["q_hvac"], q_int=a["q_int"],
                  solar=a["solar"])


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(factor=st.sampled_from([0.3, 0.5, 2.5, 4.0]), seed=st.integers(0, 1000))
def test_trigger_fires_after_a_step_in_r_w_and_stays_quiet_otherwise(factor, seed):
    setup = bench_setup()
    n, k_change = 2880, 2400
    data = _stream(n, k_change, factor, seed, noise=0.002)
    policy = SIPolicy(setup, mode="event", threshold=0.005)
    fired = []
    for k in range(setup.n_t, n, 6):
        dec = policy.decide(k, data[:k + 1])
        if dec.triggered:
            fired.append(k)
    assert fired, "no trigger after the change"
    assert min(fired) >= k_change, f"fired before the change at {min(fired)}"
    assert min(fired) - k_change <= setup.n_t  # within the trigger window N_t
    assert policy.n_triggers == len(fired)
    assert policy.n_accepted >= 1


def test_trigger_stays_quiet_on_an_unchanged_zone():
    setup = bench_setup()
    data = _stream(2880, 10**9, 1.0, seed=3, noise=0.002)
    policy = SIPolicy(setup, mode="event", threshold=0.005)
    for k in range(0, 2880, 12):
        dec = policy.decide(k, data[:k + 1])
        assert not dec.triggered
        if k >= setup.n_t:
            assert dec.rmse < 0.004
        else:
            assert np.isnan(dec.rmse)
    assert policy.n_triggers == 0


def test_every_step_periodic_and_never_modes():
    setup = bench_setup()
    data = _stream(2300, 10**9, 1.0, seed=5)
    every = SIPolicy(setup, mode="every_step")
    periodic = SIPolicy(setup, mode="periodic", period_hours=2.0)
    never = SIPolicy(setup, mode="never")
    for k in range(2000, 2300):
        win = data[:k + 1]
        for p in (every, periodic, never):
            p.decide(k, win)
    assert every.n_triggers == 2300 - 2016  # SI needs N_s + 1 samples
    assert periodic.n_triggers == int(np.ceil((2300 - 2016) / 24))
    assert never.n_triggers == 0 and never.theta == setup.theta0
    assert every.si_time > 0 and every.counts["triggers"] == every.n_triggers


def test_a_fit_worse_on_the_trigger_window_is_rejected():
    setup = bench_setup()
    # 7 days with R_w x2, then the last day with the nominal R_w; the policy holds the
    # nominal θ: a fit dominated by the old data is worse on the trigger window
    mixed = _stream(2017, 2017 - 288, 1.0, seed=7, before=2.0)
    policy = SIPolicy(setup, mode="every_step")
    dec = policy.decide(2016, mixed)
    assert dec.triggered and not dec.accepted
    assert "rejected" in dec.reason
    assert policy.n_rejected == 1 and policy.theta == setup.theta0


def test_event_relative_uses_a_fresh_reference_above_the_model_floor():
    setup = bench_setup()
    # a "floor" of 0.05 K noise with rho = 0.01 K: the paper's trigger fires every time
    data = _stream(2880, 10**9, 1.0, seed=11, noise=0.05)
    absolute = SIPolicy(setup, mode="event", threshold=0.01)
    relative = SIPolicy(setup, mode="event-relative", threshold=0.01, margin=0.03,
                        theta=Theta.from_sequence(TRUTH * [1.5, 1.0, 1.0]))
    for k in range(2016, 2880, 6):
        win = data[:k + 1]
        absolute.decide(k, win)
        dec = relative.decide(k, win)
    assert absolute.n_triggers == len(range(2016, 2880, 6))
    assert relative.n_triggers == 1  # the first fit (no reference yet), then quiet
    assert relative.n_accepted == 1
    assert relative._ref_k >= 2016 + setup.n_t  # measured on fresh data after the fit
    assert relative.reference == pytest.approx(0.05, rel=0.2)
    assert dec.threshold == pytest.approx(max(0.01, relative.reference * 0.5 ** (
        (2874 - relative._ref_k) * DT / relative.half_life) + 0.03))


def test_window_rmse_multi_step_and_policy_errors():
    setup = bench_setup()
    data = _stream(400, 10**9, 1.0, seed=1, noise=0.0)
    assert window_rmse(TRUTH, data, area=48.0, dt=DT, objective="multi-step",
                       horizon=96) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(IdentificationError, match=r"mode: expected one of"):
        SIPolicy(setup, mode="sometimes")
    with pytest.raises(IdentificationError, match=r"threshold: expected a positive RMSE"):
        SIPolicy(setup, threshold=0.0)
    with pytest.raises(ValidationError, match=r"SIData.q_hvac: expected 3 values like t_zone"):
        SIData(t_zone=np.zeros(3), t_amb=np.zeros(3), q_hvac=np.zeros(2), q_int=np.zeros(3),
               solar=np.zeros(3))


def test_policy_with_the_multi_step_objective_improves_a_wrong_prior():
    setup = bench_setup()
    data = _stream(2017, 10**9, 1.0, seed=21, noise=0.003)
    wrong = Theta.from_sequence(TRUTH * [1.6, 0.6, 1.4])
    policy = SIPolicy(setup, mode="periodic", objective="multi-step", theta=wrong)
    dec = policy.decide(2016, data)
    assert dec.triggered and dec.accepted and dec.si.objective == "multi-step"
    before = window_rmse(wrong, data, area=48.0, dt=DT, objective="multi-step", horizon=96)
    after = window_rmse(policy.theta, data, area=48.0, dt=DT, objective="multi-step", horizon=96)
    assert after < 0.1 * before
    np.testing.assert_allclose(policy.theta.as_tuple(), TRUTH, rtol=0.05)


@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("nan", [False, True])
def test_one_step_problem_is_bit_identical_to_rc_model(weighted, nan):
    """The fit's residuals and Jacobian (hoisted for speed) are rc_model's one-step prediction
    and its Jacobian operation for operation, in the layout least_squares was given before:
    the closed-loop results stay bit-identical (docs/performance)."""
    from semantic_mpc.control.identification import _OneStep, _prepare
    from semantic_mpc.control.rc_model import one_step_jacobian, one_step_predict

    rng = np.random.default_rng(3)
    n = 400
    t = 22.0 + rng.normal(0.0, 1.0, n)
    if nan:
        t[[5, 170]] = np.nan
    arrays = _prepare(t, 15.0 + 10.0 * rng.random(n), 2000.0 * rng.random(n) - 1000.0,
                      5.0 * rng.random(n), 800.0 * rng.random(n))
    w = rng.random(n) if weighted else None
    prob = _OneStep(*arrays, 48.0, DT, w)
    ok = np.isfinite(arrays[0][:-1]) & np.isfinite(arrays[0][1:])
    sel = np.flatnonzero(ok)
    sw = np.ones(sel.size) if w is None else np.sqrt(w[sel])
    inp = dict(t_amb=arrays[1][sel], q_hvac=arrays[2][sel], q_int=arrays[3][sel],
               solar=arrays[4][sel], area=48.0, dt=DT)
    for th in (TRUTH, TRUTH * [1.3, 0.7, 0.4]):
        ref = sw * (arrays[0][sel + 1] - one_step_predict(th, t_zone=arrays[0][sel], **inp))
        assert np.array_equal(prob.residuals(th), ref)
        jac = -sw[:, None] * one_step_jacobian(th, t_zone=arrays[0][sel], **inp)
        assert np.array_equal(prob.jacobian(th), jac)
        for free in (np.array([True, True, True]), np.array([True, False, True])):
            want = (jac * th[None, :])[:, free]
            got = prob.log_jacobian(th, free)
            assert np.array_equal(got, want)
            assert got.strides == want.strides  # the layout least_squares' products see
    with pytest.raises(ValidationError, match="r_w > 0"):
        prob.residuals(np.array([-1.0, 1e6, 1.0]))
