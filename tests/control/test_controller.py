"""MPCController / RBCController: MPC + SI policy in a short closed loop against a 1R1C
'plant', the fallback chain, and bit-identical checkpoints."""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.bench import bench_setup, synthetic_july
from semantic_mpc.control.controller import (
    Disturbance,
    Horizon,
    MPCController,
    RBCController,
    Window,
    make_controller,
)
from semantic_mpc.control.mpc import MPCOptions
from semantic_mpc.control.options import (
    MPCControllerOptions,
    RBCControllerOptions,
    parse_options,
)
from semantic_mpc.control.rc_model import discretise
from semantic_mpc.errors import ConfigError, ValidationError

START = pd.Timestamp("2018-07-02 00:00", tz="Europe/Berlin").tz_convert("UTC")


def _small_setup(**kw):
    # 2 h horizon, trigger window 2 h, SI window 12 h: a short loop exercises everything
    return dataclasses.replace(bench_setup(n_c=24), trigger_horizon=2 * 3600.0,
                               identification_horizon=12 * 3600.0, trigger_threshold=0.01,
                               **kw)


class ArrayHistory:
    """The loop's store, in memory: states and commands by step."""

    def __init__(self, n: int, m: int, w: dict[str, np.ndarray]) -> None:
        self.t_zone = np.full(n + 1, np.nan)
        self.u = np.full((n, m), np.nan)
        self.w = w

    def window(self, k: int, n: int) -> Window:
        i0 = k - n
        return Window(t_zone=self.t_zone[i0:k + 1].copy(), u=self.u[i0:k].copy(),
                      t_amb=self.w["t_amb"][i0:k], solar=self.w["ghi"][i0:k],
                      q_int=self.w["q_int"][i0:k])


def _loop(ctrl, setup, truth, n_steps, *, seed=0, start=0, state=None, history=None,
          t0=26.0, total=None):
    """Steps ``start`` .. ``n_steps`` - 1 against a 1R1C 'truth' (inputs drawn for ``total``
    steps); returns the decisions, the final temperature and the history."""
    n_c = setup.n_c
    total = n_steps if total is None else total
    w = synthetic_july(total + n_c + 1, seed=seed)
    idx = pd.date_range(START, periods=len(w["t_amb"]), freq=pd.Timedelta(seconds=setup.dt))
    lo = np.where((idx.hour >= 8) & (idx.hour < 18), 21.0, 17.0)
    hi = np.where((idx.hour >= 8) & (idx.hour < 18), 27.0, 32.0)
    d = discretise(truth, setup.dt)
    rng = np.random.default_rng(seed)
    noise = rng.normal(0, 0.003, total)
    hist = history or ArrayHistory(total, len(setup.actuators), w)
    t = t0 if state is None else state
    decisions = []
    for k in range(start, n_steps):
        hist.t_zone[k] = t
        sl = slice(k, k + n_c)
        hz = Horizon(t_amb=w["t_amb"][sl], solar=w["ghi"][sl], q_int=w["q_int"][sl],
                     price=w["price"][sl], t_lower=lo[k + 1:k + 1 + n_c],
                     t_upper=hi[k + 1:k + 1 + n_c])
        now = Disturbance(t_amb=float(w["t_amb"][k]), solar=float(w["ghi"][k]),
                          q_int=float(w["q_int"][k]))
        dec = ctrl.step(k=k, time=idx[k], t_zone=t, horizon=hz, now=now, history=hist)
        decisions.append(dec)
        hist.u[k] = dec.u
        q = float(dec.u @ ctrl.gain)
        t = (d.a * t + d.b * (w["t_amb"][k] / truth[0] + q + w["q_int"][k] * setup.floor_area
                              + truth[2] * w["ghi"][k]) + noise[k])
    return decisions, t, hist


def test_controller_identifies_a_wrong_prior_and_controls():
    setup = _small_setup()
    truth = (0.017 * 1.6, 6.6e6 * 0.5, 4.2 * 0.7)
    ctrl = MPCController(setup, options=MPCControllerOptions(si_mode="event"))
    decs, _, _ = _loop(ctrl, setup, truth, n_steps=setup.n_s + 40)
    assert all(d.mpc is not None and d.mpc.success for d in decs)
    assert all(np.all((d.u >= 0) & (d.u <= 1)) for d in decs)
    assert ctrl.policy.n_triggers >= 1 and ctrl.policy.n_accepted >= 1
    assert any(d.si_accepted for d in decs)
    assert len(ctrl.policy.history) == ctrl.policy.n_triggers  # every SI run is recorded
    final = np.array(ctrl.policy.theta.as_tuple())
    prior = np.array(setup.theta0.as_tuple())
    # closer to the truth than the prior in every component
    assert np.all(np.abs(final / truth - 1) < np.abs(prior / truth - 1))
    assert decs[-1].theta == ctrl.policy.theta.as_tuple()
    np.testing.assert_allclose(ctrl.mpc.theta, final)


def test_a_restored_controller_continues_bit_identically():
    setup = _small_setup()
    truth = (0.017 * 1.6, 6.6e6 * 0.5, 4.2 * 0.7)
    n = setup.n_s + 60
    opts = MPCControllerOptions(si_mode="periodic", period_h=1.0, back_off="quantile:0.9")
    whole, t_end, _ = _loop(MPCController(setup, options=opts), setup, truth, n)
    first = MPCController(setup, options=opts)
    cut = setup.n_s + 25
    part, t_cut, hist = _loop(first, setup, truth, cut, total=n)
    resumed = MPCController(setup, options=opts)
    resumed.restore(json.loads(json.dumps(first.state())))
    rest, t_end2, _ = _loop(resumed, setup, truth, n, start=cut, state=t_cut, history=hist,
                            total=n)
    for a, b in zip(whole[cut:], rest, strict=True):
        assert np.array_equal(a.u, b.u)
        assert a.theta == b.theta and a.si == b.si
    assert any(d.si for d in rest)  # the resumed part identifies too
    assert t_end == t_end2


def test_the_rbc_checkpoint_keeps_the_optimal_start_latch():
    setup = _small_setup()
    opts = parse_options("rbc", {"mode": "setback"})
    a = RBCController(setup, options=opts)
    times = pd.date_range(START, periods=400, freq="5min")
    ts = 18.0 + 0.01 * np.arange(400)
    us = [a.step(k=i, time=times[i], t_zone=float(ts[i])).u for i in range(200)]
    b = RBCController(setup, options=opts)
    b.restore(json.loads(json.dumps(a.state())))
    for i in range(200, 400):
        assert np.array_equal(a.step(k=i, time=times[i], t_zone=float(ts[i])).u,
                              b.step(k=i, time=times[i], t_zone=float(ts[i])).u)
    assert len(us) == 200


def test_a_failing_solver_falls_back_to_the_plan_then_the_rbc():
    setup = _small_setup()
    ctrl = MPCController(setup, options=MPCControllerOptions(si_mode="never",
                                                             fallback_plan_h=0.25))
    w = synthetic_july(setup.n_c + 10, seed=1)
    n_c = setup.n_c
    hz = Horizon(t_amb=w["t_amb"][:n_c], solar=w["ghi"][:n_c], q_int=w["q_int"][:n_c],
                 price=w["price"][:n_c], t_lower=np.full(n_c, 21.0), t_upper=np.full(n_c, 24.0))
    t0 = START + pd.Timedelta(hours=10)  # Monday 10:00, occupied: the RBC cools to 24 degC
    ok = ctrl.step(k=0, time=t0, t_zone=26.0, horizon=hz)
    assert ok.status == "optimal" and ok.fallback == ""
    # force failures: a time limit no cold solve meets (a warm start from the optimal basis
    # would need no iteration at all)
    ctrl.mpc.options = dataclasses.replace(ctrl.mpc.options, time_limit=1e-9)
    ctrl.mpc.solve = functools.partial(ctrl.mpc.solve, warm_start=False)
    fb = [ctrl.step(k=k, time=t0 + pd.Timedelta(minutes=5 * k), t_zone=26.0, horizon=hz)
          for k in range(1, 6)]
    # 0.25 h = 3 steps of the last plan, then the rule-based fallback; never one command held
    assert [d.fallback for d in fb] == ["plan", "plan", "plan", "rbc", "rbc"]
    assert all(d.status == "solver-failed" for d in fb)
    np.testing.assert_array_equal(fb[0].u, ok.mpc.u[1])
    np.testing.assert_array_equal(fb[2].u, ok.mpc.u[3])
    cool = [a.kind for a in setup.actuators].index("cooling_coil")
    assert fb[3].u[cool] > 0  # the RBC cools a 26 degC zone toward its 24 degC set-point
    assert ctrl.n_solver_failures == 5 and ctrl.n_fallback == 5


@pytest.mark.parametrize("reading", [float("nan"), float("inf"), -300.0, 1e21])
def test_an_implausible_reading_never_reaches_the_solver(reading):
    setup = _small_setup()
    ctrl = MPCController(setup, options=MPCControllerOptions(si_mode="never"))
    w = synthetic_july(setup.n_c, seed=1)
    n_c = setup.n_c
    hz = Horizon(t_amb=w["t_amb"], solar=w["ghi"], q_int=w["q_int"], price=w["price"],
                 t_lower=np.full(n_c, 21.0), t_upper=np.full(n_c, 27.0))
    dec = ctrl.step(k=0, time=START, t_zone=reading, horizon=hz)
    assert dec.status == "bad-measurement" and dec.mpc is None
    assert dec.fallback == "off" and np.all(dec.u == 0)
    assert dec.sensor_fault in ("missing", "out-of-range") and dec.stale
    assert f"{dec.sensor_fault} reading" in dec.message


def test_quantile_backoff_learns_from_the_loop():
    setup = _small_setup()
    ctrl = MPCController(setup, options=MPCControllerOptions(si_mode="never"),
                         mpc_options=MPCOptions.parse_backoff("quantile:0.9"))
    decs, _, _ = _loop(ctrl, setup, (0.02, 5e6, 3.0), n_steps=20)
    assert decs[0].mpc.backoff == 0.0
    assert decs[-1].mpc.backoff > 0.0


def test_the_graphs_back_off_reaches_the_mpc_and_the_options_override_it():
    setup = _small_setup(back_off_mode="fixed", back_off_lower=0.5, back_off_upper=1.5)
    assert MPCController(setup).mpc.current_backoff() == (0.5, 1.5)
    over = MPCController(setup, options=MPCControllerOptions(back_off_upper=2.0))
    assert over.mpc.current_backoff() == (0.5, 2.0)
    none = MPCController(setup, options=MPCControllerOptions(back_off=0.0))
    assert none.mpc.current_backoff() == (0.0, 0.0)
    q = MPCController(setup, options=MPCControllerOptions(back_off="quantile:0.8"))
    assert q.mpc.options.backoff_mode == "quantile" and q.mpc.options.quantile == 0.8


def test_setpoint_mode_derives_setpoints_from_the_plan():
    setup = _small_setup()
    ctrl = MPCController(setup, options=MPCControllerOptions(si_mode="never",
                                                             command_mode="setpoint"))
    decs, _, _ = _loop(ctrl, setup, (0.017, 6.6e6, 4.2), n_steps=12, t0=34.0)
    for d in decs:
        heat, cool = d.setpoints
        assert heat <= cool
    assert decs[0].setpoints[1] < 34.0  # cooling: the cooling set-point is below the zone


def test_options_are_checked_and_named():
    with pytest.raises(ConfigError, match=r"x\.si_mode: expected one of"):
        parse_options("mpc", {"si_mode": "sometimes"}, where="x")
    with pytest.raises(ConfigError, match=r"x\.bogus: unknown option for a mpc controller"):
        parse_options("mpc", {"bogus": 1}, where="x")
    with pytest.raises(ConfigError, match=r"x\.cooling_setpoint: expected a set-point"):
        parse_options("rbc", {"cooling_setpoint": "warm"}, where="x")
    with pytest.raises(ConfigError, match=r"x\.heating_setpoint: 26\.0 must be below"):
        parse_options("rbc", {"heating_setpoint": 26.0, "cooling_setpoint": 25.0}, where="x")
    rbc = parse_options("rbc", {"mode": "setback", "cooling_setpoint": 26.5}, where="x")
    assert isinstance(rbc, RBCControllerOptions) and rbc.config.cooling_setpoint == 26.5
    with pytest.raises(ConfigError, match=r"options: expected MPCControllerOptions"):
        make_controller("mpc", _small_setup(), options=rbc)


def test_horizon_from_a_forecast_frame_names_what_is_missing():
    setup = _small_setup()
    w = synthetic_july(setup.n_c, seed=1)
    idx = pd.date_range(START, periods=setup.n_c, freq="5min")
    fc = pd.DataFrame({"t_amb": w["t_amb"], "solar": w["ghi"], "q_int": w["q_int"],
                       "price": w["price"]}, index=idx)
    hz = Horizon.from_forecast(setup, fc)
    assert hz.t_lower.shape == (setup.n_c,)
    with pytest.raises(ValidationError, match=r"forecast: missing column 'price'"):
        Horizon.from_forecast(setup, fc.drop(columns="price"))
    with pytest.raises(ValidationError, match=r"forecast: 5 rows, the horizon needs N_c=24"):
        Horizon.from_forecast(setup, fc.iloc[:5])


def _two_state_setup(theta2, **kw):
    lo = tuple(v * 0.2 for v in theta2)
    hi = tuple(v * 5.0 for v in theta2)
    return _small_setup(model="2state", theta2_0=tuple(theta2), theta2_lower=lo,
                        theta2_upper=hi, q_int_air_fraction=0.6, **kw)


def _loop2(ctrl, setup, truth2, n_steps, *, seed=0, start=0, x=None, history=None, total=None):
    """Like _loop against a two-state 'truth' (states x = (air, mass))."""
    from semantic_mpc.control.rc2 import discretise2

    n_c = setup.n_c
    total = n_steps if total is None else total
    w = synthetic_july(total + n_c + 1, seed=seed)
    idx = pd.date_range(START, periods=len(w["t_amb"]), freq=pd.Timedelta(seconds=setup.dt))
    lo = np.where((idx.hour >= 8) & (idx.hour < 18), 21.0, 17.0)
    hi = np.where((idx.hour >= 8) & (idx.hour < 18), 27.0, 32.0)
    ad, gd = discretise2(truth2, setup.dt, q_int_air_fraction=0.6)
    hist = history or ArrayHistory(total, len(setup.actuators), w)
    x = np.array([26.0, 25.0]) if x is None else x
    decisions = []
    for k in range(start, n_steps):
        hist.t_zone[k] = x[0]
        sl = slice(k, k + n_c)
        hz = Horizon(t_amb=w["t_amb"][sl], solar=w["ghi"][sl], q_int=w["q_int"][sl],
                     price=w["price"][sl], t_lower=lo[k + 1:k + 1 + n_c],
                     t_upper=hi[k + 1:k + 1 + n_c])
        now = Disturbance(t_amb=float(w["t_amb"][k]), solar=float(w["ghi"][k]),
                          q_int=float(w["q_int"][k]))
        dec = ctrl.step(k=k, time=idx[k], t_zone=float(x[0]), horizon=hz, now=now,
                        history=hist)
        decisions.append(dec)
        hist.u[k] = dec.u
        q = float(dec.u @ ctrl.gain)
        x = ad @ x + gd @ np.array([q, w["t_amb"][k], w["q_int"][k] * setup.floor_area,
                                    w["ghi"][k]])
    return decisions, x, hist


def test_two_state_controller_filters_the_mass_and_identifies():
    from semantic_mpc.control.bench import THETA2_BESTEST

    truth = np.array(THETA2_BESTEST)
    prior = truth * np.array([1.3, 0.7, 1.2, 1.5, 0.6, 1.2, 0.8])
    setup = _two_state_setup(prior)
    ctrl = MPCController(setup, options=MPCControllerOptions(si_mode="event"))
    assert ctrl.mpc.nx == 2 and ctrl.kf is not None
    decs, x_end, _ = _loop2(ctrl, setup, truth, n_steps=setup.n_s + 60)
    assert all(d.mpc is not None and d.mpc.success for d in decs)
    assert ctrl.policy.n_accepted >= 1
    # the filter tracks the unmeasured mass of the truth, and after the fit the one-step
    # innovations are small
    assert abs(ctrl.kf.x[1] - x_end[1]) < 0.5
    tail = [d.rmse for d in decs[-10:] if np.isfinite(d.rmse)]
    assert tail and max(tail) < 0.05
    # the trace's theta is the steady-state 1R1C equivalent of theta2 in force
    from semantic_mpc.control.rc2 import equivalent_1r1c

    assert decs[-1].theta == pytest.approx(equivalent_1r1c(ctrl.theta2).as_tuple())


def test_two_state_controller_resumes_bit_identically():
    from semantic_mpc.control.bench import THETA2_BESTEST

    truth = np.array(THETA2_BESTEST)
    setup = _two_state_setup(truth * 1.2)
    opts = MPCControllerOptions(si_mode="periodic", period_h=1.0, back_off="horizon:0.9",
                                move_penalty=0.002)
    n = setup.n_s + 40
    cut = setup.n_s + 20
    # the loop's contract: a run restores its own state at each checkpoint, and a run resumed
    # from that checkpoint continues bit-identically
    first = MPCController(setup, options=opts)
    _, x_cut, hist = _loop2(first, setup, truth, cut, total=n)
    saved = json.dumps(first.state())
    first.restore(json.loads(saved))
    whole, _, _ = _loop2(first, setup, truth, n, start=cut, x=x_cut.copy(),
                         history=hist, total=n)
    resumed = MPCController(setup, options=opts)
    resumed.restore(json.loads(saved))
    _, x_cut2, hist2 = _loop2(MPCController(setup, options=opts), setup, truth, cut, total=n)
    rest, _, _ = _loop2(resumed, setup, truth, n, start=cut, x=x_cut2, history=hist2, total=n)
    assert np.array_equal(x_cut, x_cut2)
    for a, b in zip(whole, rest, strict=True):
        assert np.array_equal(a.u, b.u)
        assert a.theta == b.theta and a.si == b.si
    assert any(d.si for d in rest)


def test_offset_free_two_state_controller_estimates_an_unmodelled_gain():
    """The truth has 300 W more internal gains than the model knows; the offset-free filter's
    disturbance state finds it and the one-step innovations shrink."""
    from semantic_mpc.control.bench import THETA2_BESTEST

    truth = np.array(THETA2_BESTEST)
    setup = _two_state_setup(truth)
    plain = MPCController(setup, options=MPCControllerOptions(si_mode="never"))
    free = MPCController(setup, options=MPCControllerOptions(si_mode="never", offset_free=True))
    assert free.mpc.nx == 3 and free.kf.x.size == 3
    extra = 300.0 / setup.floor_area  # W/m2 the model does not know

    def run(ctrl):
        from semantic_mpc.control.rc2 import discretise2

        w = synthetic_july(200 + setup.n_c + 1, seed=1)
        ad, gd = discretise2(truth, setup.dt, q_int_air_fraction=0.6)
        idx = pd.date_range(START, periods=len(w["t_amb"]), freq=pd.Timedelta(seconds=setup.dt))
        x = np.array([25.0, 25.0])
        errs = []
        for k in range(200):
            sl = slice(k, k + setup.n_c)
            hz = Horizon(t_amb=w["t_amb"][sl], solar=w["ghi"][sl], q_int=w["q_int"][sl],
                         price=w["price"][sl], t_lower=np.full(setup.n_c, 21.0),
                         t_upper=np.full(setup.n_c, 26.0))
            now = Disturbance(t_amb=float(w["t_amb"][k]), solar=float(w["ghi"][k]),
                              q_int=float(w["q_int"][k]))
            dec = ctrl.step(k=k, time=idx[k], t_zone=float(x[0]), horizon=hz, now=now)
            q = float(dec.u @ ctrl.gain)
            x = ad @ x + gd @ np.array([q, w["t_amb"][k],
                                        (w["q_int"][k] + extra) * setup.floor_area, w["ghi"][k]])
            errs.append(x[0] - dec.pred_1)
        return np.array(errs[100:])

    e_plain, e_free = run(plain), run(free)
    assert abs(e_free.mean()) < 0.3 * abs(e_plain.mean())
    assert free.kf.x[2] > 0  # the disturbance it found heats the air
    # a fading disturbance (3 h): the same state, carried exp(-dt/3 h) per step
    fade = MPCController(setup, options=MPCControllerOptions(
        si_mode="never", offset_free=True, disturbance_decay_h=3.0))
    assert fade.mpc.model.a[2, 2] == pytest.approx(np.exp(-setup.dt / 10800.0))
    assert free.mpc.model.a[2, 2] == 1.0
    with pytest.raises(ValidationError, match="decay"):
        from semantic_mpc.control.statespace import with_disturbance

        with_disturbance(free.mpc.model, decay=1.5)
    from semantic_mpc.control.options import parse_options

    assert parse_options("mpc", {"offset_free": True, "disturbance_decay_h": 3.0},
                         where="x.toml: controllers.m").disturbance_decay_h == 3.0
    with pytest.raises(ConfigError, match=r"x\.toml: controllers\.m\.disturbance_decay_h: .*"
                                          r"needs offset_free = true"):
        parse_options("mpc", {"disturbance_decay_h": 3.0}, where="x.toml: controllers.m")


def test_observe_carries_the_filter_over_steps_decided_elsewhere():
    """Steps the loop's stale-read fallback decides: the two-state filter is advanced with
    the commands applied, and the first step back records no one-step error."""
    from semantic_mpc.control.bench import THETA2_BESTEST

    truth = np.array(THETA2_BESTEST)
    setup = _two_state_setup(truth)
    ctrl = MPCController(setup, options=MPCControllerOptions(si_mode="never"))
    decs, x, hist = _loop2(ctrl, setup, truth, 30, total=60)
    n_before = ctrl._n_err
    w = synthetic_july(60 + setup.n_c + 1, seed=0)
    from semantic_mpc.control.rc2 import discretise2

    ad, gd = discretise2(truth, setup.dt, q_int_air_fraction=0.6)
    u = np.array([0.5, 0.0, 0.0, 0.0])
    for k in range(30, 36):  # six steps under someone else's commands, no reading
        now = Disturbance(t_amb=float(w["t_amb"][k]), solar=float(w["ghi"][k]),
                          q_int=float(w["q_int"][k]))
        ctrl.observe(k=k, time=START, u=u, now=now)
        x = ad @ x + gd @ np.array([float(u @ ctrl.gain), w["t_amb"][k],
                                    w["q_int"][k] * setup.floor_area, w["ghi"][k]])
    # the filter followed the gap open loop on the true model: its air estimate is close
    assert abs(ctrl.kf.x[0] - x[0]) < 0.05 and abs(ctrl._pred_next - x[0]) < 0.05
    rest, _, _ = _loop2(ctrl, setup, truth, 40, start=36, x=x, history=hist, total=60)
    assert ctrl._n_err == n_before + len(rest) - 1  # the first step back is not counted
    assert all(d.mpc is not None and d.mpc.success for d in rest)
