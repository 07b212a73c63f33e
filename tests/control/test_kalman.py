"""The mass Kalman filter (control.kalman): convergence to the true mass temperature on
simulated two-state data, its state()/restore(), and the identification's batched filter."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from semantic_mpc.control.bench import THETA2_BESTEST, si2_dataset
from semantic_mpc.control.kalman import (
    KalmanNoise,
    MassKalmanFilter,
    filter_window,
    stationary_filter_batch,
    stationary_gain_batch,
)
from semantic_mpc.control.rc2 import discretise2, inputs_matrix, two_state_model
from semantic_mpc.errors import ValidationError


@pytest.fixture(scope="module")
def data() -> dict[str, np.ndarray]:
    return si2_dataset(n_samples=864, seed=2)  # 3 days, 0.05 K sensor noise


def _run(filt: MassKalmanFilter, d: dict[str, np.ndarray], k0: int, k1: int) -> list[float]:
    err = []
    for k in range(k0, k1):
        filt.update(d["t_zone"][k])
        err.append(filt.x[1] - d["t_mass"][k])
        filt.predict(d["q_hvac"][k], [d["t_amb"][k], d["q_int"][k] * d["area"], d["solar"][k]])
    return err


@pytest.mark.parametrize(("noise", "worst"), [
    (None, 0.06),  # the defaults (sigma_air 0.3, sigma_mass 0.15 K): measured 0.054 K
    (KalmanNoise(sigma_air=0.1, sigma_mass=0.02), 0.05),  # a model trusted more: smoother
])
def test_filter_converges_to_the_true_mass_temperature(data: dict[str, np.ndarray],
                                                       noise: KalmanNoise | None,
                                                       worst: float) -> None:
    model = two_state_model(THETA2_BESTEST, 300.0, 4,
                            q_int_air_fraction=data["q_int_air_fraction"])
    filt = MassKalmanFilter(model, noise=noise)  # the data have 0.05 K sensor noise
    filt.update(data["t_zone"][0])  # the first update sets mass = air
    assert filt.x[1] == pytest.approx(data["t_zone"][0])
    err = np.abs(_run(filt, data, 0, len(data["t_zone"]) - 1))
    assert err[0] > 0.3  # the start is off (the true mass is 0.5 K warmer)
    assert err[12] < 0.05  # measured 0.019 K after the first hour
    # after a day it tracks the true mass within a hundredth of a kelvin (measured 0.009 K)
    assert np.sqrt(np.mean(err[288:] ** 2)) < 0.02
    assert err[288:].max() < worst


def test_filter_state_restore_is_json_and_continues_identically(
        data: dict[str, np.ndarray]) -> None:
    model = two_state_model(THETA2_BESTEST, 300.0, 1,
                            q_int_air_fraction=data["q_int_air_fraction"])
    a = MassKalmanFilter(model)
    _run(a, data, 0, 100)
    snap = json.loads(json.dumps(a.state()))
    b = MassKalmanFilter(model)
    b.restore(snap)
    ea, eb = _run(a, data, 100, 150), _run(b, data, 100, 150)
    np.testing.assert_allclose(ea, eb, rtol=0, atol=1e-12)


def test_filter_skips_nan_and_checks_its_inputs() -> None:
    model = two_state_model(THETA2_BESTEST, 300.0, 2)
    f = MassKalmanFilter(model)
    assert np.isnan(f.update(float("nan")))  # nothing to start from yet
    f.update(22.0)
    x_pred = f.predict([100.0, 0.0], [20.0, 0.0, 0.0])
    p_pred, n = f.p.copy(), f.n_updates
    assert np.isnan(f.update(float("nan")))
    # no correction: state and covariance stay the prediction's
    np.testing.assert_array_equal(f.x, x_pred)
    np.testing.assert_array_equal(f.p, p_pred)
    assert f.n_updates == n
    with pytest.raises(ValidationError, match="q: expected a total or 2 values"):
        f.predict([1.0, 2.0, 3.0], [20.0, 0.0, 0.0])
    with pytest.raises(ValidationError, match=r"disturbance: expected \[t_amb"):
        f.predict(0.0, [20.0])
    with pytest.raises(ValidationError, match=r"KalmanNoise\.sigma_y"):
        KalmanNoise(sigma_y=0.0)
    with pytest.raises(ValidationError, match=r"MassKalmanFilter.restore: bad state"):
        f.restore({"x": [1.0]})


def test_stationary_gain_matches_scipy_dare() -> None:
    noise = KalmanNoise()
    ads = np.stack([discretise2(np.array(THETA2_BESTEST) * s, 300.0)[0]
                    for s in (0.5, 1.0, 2.0)])
    gains = stationary_gain_batch(ads, noise)
    c = np.array([[1.0], [0.0]])
    q = np.diag([noise.sigma_air ** 2, noise.sigma_mass ** 2])
    for ad, k in zip(ads, gains, strict=True):
        s = solve_discrete_are(ad.T, c, q, np.array([[noise.sigma_y ** 2]]))
        np.testing.assert_allclose(k, s[:, 0] / (s[0, 0] + noise.sigma_y ** 2), rtol=1e-9)


def test_batched_stationary_filter_equals_the_time_varying_one_once_settled(
        data: dict[str, np.ndarray]) -> None:
    ad, gd = discretise2(THETA2_BESTEST, 300.0, q_int_air_fraction=data["q_int_air_fraction"])
    u = inputs_matrix(t_amb=data["t_amb"], q_hvac=data["q_hvac"], q_int=data["q_int"],
                      solar=data["solar"], area=data["area"])
    w = u @ gd.T
    xs, nu = filter_window(ad, w, data["t_zone"])
    gain = stationary_gain_batch(ad[None])
    xb = stationary_filter_batch(ad[None], w[None], data["t_zone"], gain)[0]
    np.testing.assert_allclose(xb[288:], xs[288:], atol=1e-6)
    assert np.isnan(nu[0]) and np.all(np.isfinite(nu[1:]))
