"""The state-space MPC: general linear models, move suppression, netting of opposing
actuators and the per-horizon-step back-off from the model's k-step errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from semantic_mpc.control.bench import bench_setup
from semantic_mpc.control.mpc import EconomicMPC, HorizonErrors, MPCOptions, net_opposing
from semantic_mpc.control.statespace import LinearModel, rc1_model
from semantic_mpc.errors import SolverError, ValidationError


def _inst(n, rng, **over):
    hours = np.arange(n) * 300 / 3600
    base = dict(t_zone0=float(rng.uniform(18, 30)),
                t_amb=28 + 6 * np.sin(2 * np.pi * (hours - 9) / 24),
                solar=np.maximum(0, 700 * np.sin(np.pi * (hours - 5) / 16)),
                q_int=np.full(n, 4.0), price=0.05 + 0.1 * rng.random(n),
                t_lower=np.full(n, 21.0), t_upper=np.full(n, 25.0))
    base.update(over)
    return base


def _two_state(setup, dt=300.0):
    """A 2-node (air, mass) model discretised exactly: air 0.5 MJ/K, mass 8 MJ/K."""
    c = np.array([5e5, 8e6])
    g_am, g_a, g_m = 300.0, 60.0, 20.0  # W/K: air-mass, air-ambient, mass-ambient
    k = np.array([[-(g_am + g_a), g_am], [g_am, -(g_am + g_m)]]) / c[:, None]
    bq = np.array([1.0, 0.0]) / c           # HVAC heat to the air
    bd = np.column_stack([np.array([g_a, g_m]) / c,           # t_amb
                          np.array([0.5, 0.5]) / c,           # q_int * A
                          np.array([0.3, 0.7]) * 10.0 / c])   # solar (aperture 10 m2)
    aug = np.zeros((6, 6))
    aug[:2, :2] = k
    aug[:2, 2:3] = bq[:, None]
    aug[:2, 3:] = bd
    phi = expm(aug * dt)
    m = len(setup.actuators)
    return LinearModel(a=phi[:2, :2], b=np.repeat(phi[:2, 2:3], m, axis=1), c=[[1.0, 0.0]],
                       e=phi[:2, 3:], names=("t_air", "t_mass"))


def test_rc1_as_a_linear_model_gives_the_paper_lp():
    setup = bench_setup(n_c=48)
    rng = np.random.default_rng(3)
    ref = EconomicMPC(setup)
    gen = EconomicMPC(setup, model=rc1_model(setup.theta0.as_tuple(), setup.dt, 4))
    for _ in range(5):
        inst = _inst(48, rng)
        a, b = ref.solve(**inst), gen.solve(**inst)
        assert a.success and b.success
        assert b.cost == pytest.approx(a.cost, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(b.t_pred, a.t_pred, atol=1e-7)


def test_two_state_plan_follows_its_model():
    setup = bench_setup(n_c=48)
    model = _two_state(setup)
    mpc = EconomicMPC(setup, model=model)
    rng = np.random.default_rng(4)
    inst = _inst(48, rng, t_zone0=26.0)
    x0 = np.array([26.0, 24.0])
    res = mpc.solve(**inst, x0=x0)
    assert res.success and res.x_pred.shape == (49, 2)
    # simulate the model with the plan: the LP's states are the model's
    w = model.disturbance(t_amb=inst["t_amb"], q_int_w=inst["q_int"] * setup.floor_area,
                          solar=inst["solar"])
    x = x0.copy()
    for i in range(48):
        x = model.step(x, mpc.gain * res.u[i], w[i])
        np.testing.assert_allclose(res.x_pred[i + 1], x, atol=1e-6)
    assert res.t_pred[-1] == pytest.approx(x[0], abs=1e-6)
    # without the mass state the call is refused; a wrong state is named
    with pytest.raises(ValidationError, match="x0"):
        mpc.solve(**inst)
    with pytest.raises(ValidationError, match="x0"):
        mpc.solve(**inst, x0=[26.0, np.nan])
    with pytest.raises(SolverError, match="actuator columns"):
        EconomicMPC(setup, model=LinearModel(a=model.a, b=model.b[:, :2], c=model.c, e=model.e))


def test_set_model_changes_coefficients_in_place():
    setup = bench_setup(n_c=24)
    m1 = _two_state(setup)
    m2 = LinearModel(a=m1.a * 0.999, b=m1.b * 1.1, c=m1.c, e=m1.e)
    rng = np.random.default_rng(5)
    inst = _inst(24, rng)
    x0 = np.array([24.0, 23.0])
    live = EconomicMPC(setup, model=m1)
    live.solve(**inst, x0=x0)
    live.set_model(m2)
    fresh = EconomicMPC(setup, model=m2)
    a, b = live.solve(**inst, x0=x0), fresh.solve(**inst, x0=x0)
    assert a.cost == pytest.approx(b.cost, rel=1e-9)
    np.testing.assert_allclose(a.x_pred, b.x_pred, atol=1e-7)
    with pytest.raises(SolverError, match="nx, ny, m"):
        live.set_model(rc1_model(setup.theta0.as_tuple(), setup.dt, 4))


def test_move_penalty_smooths_the_plan_and_keeps_it_an_lp():
    setup = bench_setup(n_c=96)
    rng = np.random.default_rng(6)
    inst = _inst(96, rng, price=np.tile([0.05, 0.3], 48))  # a price that invites chatter
    free = EconomicMPC(setup).solve(**inst)
    smooth = EconomicMPC(setup, options=MPCOptions(move_penalty=0.05, move_steps=None)).solve(
        **inst, u_prev=np.zeros(4))
    assert free.success and smooth.success

    def total_moves(u):
        return float(np.abs(np.diff(np.vstack([np.zeros(4), u]), axis=0)).sum())

    assert total_moves(smooth.u) < 0.5 * total_moves(free.u)
    # the penalty is part of the objective: cost >= the energy + comfort part
    assert smooth.cost >= smooth.energy_cost - 1e-9
    # penalised over the first hour only: that hour is smooth, the rest as free
    hot = dict(inst, t_zone0=25.0)
    free_hot = EconomicMPC(setup).solve(**hot)
    near = EconomicMPC(setup, options=MPCOptions(move_penalty=0.05, move_steps=12)).solve(
        **hot, u_prev=np.zeros(4))
    assert near.success
    assert total_moves(near.u[:12]) < 0.2 * total_moves(free_hot.u[:12])
    with pytest.raises(ValidationError, match="move_penalty"):
        MPCOptions(move_penalty=-1.0)
    with pytest.raises(ValidationError, match="move_steps"):
        MPCOptions(move_steps=0)
    with pytest.raises(ValidationError, match="u_prev"):
        EconomicMPC(setup, options=MPCOptions(move_penalty=0.05)).solve(**inst,
                                                                        u_prev=[0.0, 1.0])


def test_no_simultaneous_heating_and_cooling_even_at_negative_prices():
    setup = bench_setup(n_c=48)
    rng = np.random.default_rng(7)
    inst = _inst(48, rng, t_zone0=23.0, price=np.full(48, -0.05))  # paid to consume
    tariff = MPCOptions(price_floor=None)  # the LP sees the negative prices as they are
    raw = EconomicMPC(setup, options=MPCOptions(net_opposing=False, price_floor=None)
                      ).solve(**inst)
    net = EconomicMPC(setup, options=tariff).solve(**inst)
    heat = np.array([a.q_max > 0 for a in setup.actuators])
    both_raw = (raw.u[:, heat].sum(axis=1) > 1e-6) & (raw.u[:, ~heat].sum(axis=1) > 1e-6)
    assert both_raw.any()  # the LP does plan both at once when paid for it
    both = (net.u[:, heat].sum(axis=1) > 1e-9) & (net.u[:, ~heat].sum(axis=1) > 1e-9)
    assert not both.any()
    # the same delivered heat, hence the same predicted temperatures, for less energy
    np.testing.assert_allclose(net.q_hvac, raw.q_hvac, atol=1e-6)
    assert net.energy < raw.energy
    gain = np.array([1000.0, -2000.0])
    u = net_opposing(np.array([[0.5, 0.1], [0.1, 0.5], [0.2, 0.1], [0.0, 0.3]]), gain)
    np.testing.assert_allclose(u, [[0.3, 0.0], [0.0, 0.45], [0.0, 0.0], [0.0, 0.3]])


def test_negative_prices_do_not_buy_energy_for_the_payment_alone():
    """A mild day inside the band needs no HVAC: at negative prices the tariff's LP still
    buys energy to be paid (it runs heating and cooling at once, netted to a cooling that the
    zone does not need; across steps it alternates, the pulses measured in Stuttgart's
    January);
    with the default price floor (0 EUR/kWh) the plan buys nothing, and the energy cost it
    reports is the tariff's."""
    setup = bench_setup(n_c=48)
    n = 48
    price = np.where(np.arange(n) < 24, -0.06, 0.10)
    inst = dict(t_zone0=23.0, t_amb=np.full(n, 23.0), solar=np.zeros(n),
                q_int=np.zeros(n), price=price, t_lower=np.full(n, 21.0),
                t_upper=np.full(n, 25.0))
    paid = EconomicMPC(setup, options=MPCOptions(price_floor=None)).solve(**inst)
    floored = EconomicMPC(setup).solve(**inst)
    assert paid.success and floored.success
    assert paid.u[:24].sum() > 1.0 and paid.energy_cost < 0.0
    assert paid.t_pred[24] < 22.5  # cooled for the payment
    assert floored.energy == pytest.approx(0.0, abs=1e-9)
    assert floored.u.sum() == pytest.approx(0.0, abs=1e-9)
    # where energy is bought, energy_cost is priced at the tariff, not at the floor
    cold = dict(inst, t_amb=np.full(n, 0.0), t_zone0=21.0)
    res = EconomicMPC(setup).solve(**cold)
    assert res.energy_cost == pytest.approx(
        float((res.power * price).sum() * 300.0 / 3.6e6), rel=1e-9)
    assert res.energy_cost < float((res.power * np.maximum(price, 0)).sum() * 300.0 / 3.6e6)
    with pytest.raises(ValidationError, match="price_floor"):
        MPCOptions(price_floor=float("nan"))


def test_horizon_errors_learn_a_growing_bias_per_step():
    """A model that misses a constant heat gain under-predicts by more at each step ahead;
    the tightening of the upper bound grows along the horizon and the lower one stays 0."""
    n = 12
    rec = HorizonErrors(n, window=50, refresh=1)
    rec.min_count = 10
    a, b, c = np.array([[0.95]]), np.array([[1e-4]]), np.array([[1.0]])
    true_w = 0.05 * 20.0 + 0.02  # the plant: +0.02 K per step the model does not know
    x = 20.0
    prior = (0.4, 0.6)
    lo, hi = rec.margins(0.9, cap=5.0, prior=prior)
    assert np.all(lo == 0.4) and np.all(hi == 0.6)  # no data: the prior
    q = None
    for _ in range(200):
        rec.update(a=a, b=b, c=c, q=q, w=None if q is None else np.array([0.05 * 20.0]),
                   y=x, x_now=np.array([x]))
        q = np.array([0.0])
        x = 0.95 * x + true_w
    lo, hi = rec.margins(0.9, cap=5.0, prior=prior)
    assert np.all(lo == 0.0)
    expect = [0.02 * sum(0.95 ** j for j in range(k)) for k in range(1, n + 1)]
    np.testing.assert_allclose(hi, expect, rtol=1e-6)
    assert np.all(np.diff(hi) > 0)
    capped = rec.margins(0.9, cap=0.05, prior=prior)[1]
    assert capped.max() == pytest.approx(0.05)
    # a checkpoint restores the record exactly
    other = HorizonErrors(n, window=50, refresh=1)
    other.min_count = 10
    other.restore(rec.state())
    np.testing.assert_array_equal(other.margins(0.9, cap=5.0, prior=prior)[1], hi)


def test_horizon_backoff_tightens_each_step_of_the_band():
    setup = bench_setup(n_c=24)
    mpc = EconomicMPC(setup, options=MPCOptions.parse_backoff("horizon:0.9", backoff_lower=0.3,
                                                              backoff_upper=0.7))
    rng = np.random.default_rng(8)
    inst = _inst(24, rng, t_zone0=23.0)
    res = mpc.solve(**inst)
    lo, hi = mpc.backoff_profile()
    assert lo.shape == (24,) and np.all(lo == 0.3) and np.all(hi == 0.7)
    # the plan respects the tightened band where it has no slack
    ok = (res.slack_lower < 1e-9) & (res.slack_upper < 1e-9)
    assert np.all(res.t_pred[1:][ok] >= 21.0 + 0.3 - 1e-6)
    assert np.all(res.t_pred[1:][ok] <= 25.0 - 0.7 + 1e-6)
