"""Rule-based baselines on a simple simulated zone (the 1R1C model as plant)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.bench import synthetic_july
from semantic_mpc.control.comfort import comfort_bounds
from semantic_mpc.control.rbc import RBCConfig, RuleBasedController, max_band_margin
from semantic_mpc.control.rc_model import discretise
from semantic_mpc.errors import ValidationError

# Monday 2018-07-02 00:00 in Berlin; synthetic_july starts at local midnight
START = pd.Timestamp("2018-07-02 00:00", tz="Europe/Berlin").tz_convert("UTC")


def _run(setup, mode, days=7, t0=26.0, config=None):
    n = int(days * 86400 / setup.dt)
    w = synthetic_july(n, seed=2)
    times = pd.date_range(START, periods=n, freq=pd.Timedelta(seconds=setup.dt))
    rbc = RuleBasedController(setup, config, mode=mode)
    th = setup.theta0
    d = discretise(th, setup.dt)
    gain = np.array([a.efficiency * a.q_max for a in setup.actuators])
    t = np.empty(n + 1)
    t[0] = t0
    us = np.empty((n, len(gain)))
    for k in range(n):
        u = rbc.step(time=times[k], t_zone=t[k])
        us[k] = u
        t[k + 1] = d.a * t[k] + d.b * (w["t_amb"][k] / th.r_w + u @ gain
                                       + w["q_int"][k] * setup.floor_area + th.alpha * w["ghi"][k])
    return times, t, us


def _discomfort_kh(setup, times, t):
    lower, upper, occ = comfort_bounds(setup, times)
    viol = np.maximum(lower - t, 0) + np.maximum(t - upper, 0)
    dt_h = setup.dt / 3600
    return float((viol * occ).sum() * dt_h), float((viol * ~occ).sum() * dt_h), occ


@pytest.mark.parametrize("mode", ["paper", "setback"])
def test_rbc_holds_the_occupied_band(setup, mode):
    times, t, u = _run(setup, mode)
    occ_kh, _, occ = _discomfort_kh(setup, times, t[:-1])
    assert occ_kh <= 1.5
    assert np.all((u >= 0) & (u <= 1))
    # after the first occupied hour the PI loops keep 21-24 degC within their overshoot
    hour = times.tz_convert("Europe/Berlin").hour
    settled = occ & (hour >= 9)
    assert t[:-1][settled].max() <= 25.0
    assert t[:-1][settled].min() >= 20.5


def test_rbc_paper_is_off_when_unoccupied_and_setback_holds_its_band(setup):
    times, t_paper, u_paper = _run(setup, "paper", t0=30.0)
    _, _, occ = comfort_bounds(setup, times)
    assert np.all(u_paper[~occ] == 0)
    times, t_sb, u_sb = _run(setup, "setback", t0=30.0)
    hour = times.tz_convert("Europe/Berlin").hour
    unocc_settled = ~occ & ((hour >= 20) | (hour < 6))
    assert t_sb[:-1][unocc_settled].max() <= 31.5 + 0.3
    assert t_sb[:-1][unocc_settled].min() >= 17.5 - 0.3
    assert u_sb[~occ, 0].sum() > 0  # setback cooling works at night when needed


def test_heating_fills_the_radiator_first_and_the_pi_does_not_wind_up(setup):
    rbc = RuleBasedController(setup, mode="setback")
    monday_9 = pd.Timestamp("2018-07-02 07:00", tz="UTC")
    for _ in range(50):  # a long cold spell saturates the heating loop
        u = rbc.step(time=monday_9, t_zone=10.0)
    assert u[3] == 1.0 and u[1] == 1.0  # radiator then heating coil at full power
    assert u[0] == 0.0
    # anti-windup: as soon as the zone is above the set-point, heating backs off quickly
    steps = 0
    while rbc.step(time=monday_9, t_zone=21.5)[[1, 2, 3]].sum() > 0 and steps < 20:
        steps += 1
    assert steps <= 8
    # and a small deficit is served by the radiator alone
    rbc.reset()
    u = rbc.step(time=monday_9, t_zone=20.9)
    assert 0 < u[3] < 1 and u[1] == 0 and u[2] == 0


def test_rbc_config_and_mode_are_checked(setup):
    with pytest.raises(ValidationError, match=r"RBCConfig.kp_heating: expected a positive"):
        RBCConfig(kp_heating=0.0)
    with pytest.raises(ValidationError, match=r"RBCConfig.heating_setpoint: 25.0 must be below"):
        RBCConfig(heating_setpoint=25.0)
    with pytest.raises(ValidationError, match=r"mode: expected one of \['paper', 'setback'\]"):
        RuleBasedController(setup, mode="eco")
    rbc = RuleBasedController(setup)
    with pytest.raises(ValidationError, match=r"t_zone: expected a finite temperature"):
        rbc.step(time=START, t_zone=float("nan"))


def _cold_night_run(setup, mode, config=None, days=3):
    """A cold zone (12 degC outside at night, no sun before 07:00) from Monday 00:00 local."""
    n = int(days * 86400 / setup.dt)
    times = pd.date_range(START, periods=n, freq=pd.Timedelta(seconds=setup.dt))
    hour = np.asarray(times.tz_convert("Europe/Berlin").hour, dtype=float)
    t_amb = np.where((hour < 7) | (hour >= 20), 12.0, 18.0)
    rbc = RuleBasedController(setup, config, mode=mode)
    th = setup.theta0
    d = discretise(th, setup.dt)
    gain = np.array([a.efficiency * a.q_max for a in setup.actuators])
    t = np.empty(n + 1)
    t[0] = 17.5
    for k in range(n):
        u = rbc.step(time=times[k], t_zone=t[k])
        t[k + 1] = d.a * t[k] + d.b * (t_amb[k] / th.r_w + u @ gain)
    return times, t


def test_setback_optimal_start_reaches_the_band_at_occupancy(setup):
    # t[k + 1] is the temperature at the end of step k, scored against the band then
    times, t = _cold_night_run(setup, "setback")
    end = times + pd.Timedelta(seconds=setup.dt)
    _, _, occ_end = comfort_bounds(setup, end)
    assert occ_end.sum() > 0
    assert t[1:][occ_end].min() >= 21.0 - 0.05  # the band holds from 08:00 on
    local = end.tz_convert("Europe/Berlin")
    first = np.flatnonzero(occ_end & (local.hour == 8) & (local.minute == 0))
    assert len(first) == 3 and np.all(t[1:][first] >= 20.95)
    # ... and the warm-up does not start hours early: from the 17.5 degC setback of the first
    # night the zone reaches 21 degC less than an hour before occupancy
    reached = np.flatnonzero(t[1:] >= 20.95)[0]
    assert pd.Timedelta(hours=0) < end[first[0]] - end[reached] < pd.Timedelta(hours=1)
    # without optimal start the same zone is cold at 08:00 (the old behaviour)
    times, t_off = _cold_night_run(setup, "setback", RBCConfig(optimal_start=False))
    assert np.all(t_off[1:][first] < 20.0)


def test_rbc_paper_stays_unoccupied_off_before_occupancy(setup):
    rbc = RuleBasedController(setup, mode="paper")
    assert not rbc.optimal_start and rbc.warmup_lead(15.0) == 0.0
    monday_7 = pd.Timestamp("2018-07-02 05:00", tz="UTC")  # 07:00 local, 1 h before occupancy
    assert np.all(rbc.step(time=monday_7, t_zone=15.0) == 0)
    variant = RuleBasedController(setup, RBCConfig(optimal_start=True), mode="paper")
    assert variant.step(time=monday_7, t_zone=15.0).sum() > 0


def test_warmup_lead_grows_with_the_gap_and_is_capped(setup):
    rbc = RuleBasedController(setup, mode="setback")
    c = rbc.config
    assert rbc.warmup_lead(22.0) == c.warmup_min_lead  # inside the band: the settling lead
    # the default rates: 0.8 of the capacity [W] into C_z0 [J/K], in K/h
    cap_heat = sum(a.efficiency * a.q_max for a in setup.actuators if a.q_max > 0)
    assert rbc.warmup_rate == pytest.approx(0.8 * 3600 * cap_heat / setup.theta0.c_z)
    assert rbc.warmup_lead(19.0) == pytest.approx(c.warmup_min_lead
                                                  + 2.0 / rbc.warmup_rate * 3600)
    assert rbc.warmup_lead(25.0) == pytest.approx(c.warmup_min_lead
                                                  + 1.0 / rbc.cooldown_rate * 3600)
    assert rbc.warmup_lead(0.0) == c.warmup_max_lead
    fixed = RuleBasedController(setup, RBCConfig(warmup_rate=2.0, cooldown_rate=4.0),
                                mode="setback")
    assert fixed.warmup_lead(17.0) == pytest.approx(c.warmup_min_lead + 2.0 * 3600)
    assert fixed.warmup_lead(30.0) == pytest.approx(c.warmup_min_lead + 1.5 * 3600)
    with pytest.raises(ValidationError, match=r"RBCConfig.warmup_rate: expected a positive"):
        RBCConfig(warmup_rate=0.0)
    with pytest.raises(ValidationError, match=r"RBCConfig.warmup_min_lead: 7200.0 s must not"):
        RBCConfig(warmup_min_lead=7200.0, warmup_max_lead=3600.0)
    with pytest.raises(ValidationError, match=r"RBCConfig.warmup_max_lead: expected a non-neg"):
        RBCConfig(warmup_max_lead=-1.0)


def test_derived_gains_follow_the_zone_and_the_step(setup):
    # tau_c = max(1800 s, 6 dt) = 1800 s at dt = 300 s: kp = C_z0 / tau_c, ti = min(RC, tau_c),
    # on a Case 600-like zone (the effective C_z0 of the BESTEST graph, 2.08 MJ/K)
    setup = dataclasses.replace(setup, theta0=dataclasses.replace(setup.theta0, c_z=2.08e6))
    rbc = RuleBasedController(setup, mode="setback")
    th = setup.theta0
    g_h, g_c = rbc.heating_gains, rbc.cooling_gains
    assert g_h.derived and g_c.derived
    assert g_h.kp == pytest.approx(th.c_z / 1800.0) and g_c.kp == pytest.approx(th.c_z / 1800.0)
    assert g_h.ti == pytest.approx(min(th.r_w * th.c_z, 1800.0))
    cap_h = sum(a.efficiency * a.q_max for a in setup.actuators if a.q_max > 0)
    assert g_h.capacity == pytest.approx(cap_h)
    assert g_h.proportional_band == pytest.approx(cap_h / g_h.kp)
    assert g_h.proportional_band > 3.0  # the 2 K floor does not bind
    # 1.5 times the capacity, 1.5 times the gain (the band stays above 2 K); a 15-min step
    # slows the loop to tau_c = 6 dt
    heavy = dataclasses.replace(setup, theta0=dataclasses.replace(th, c_z=1.5 * th.c_z))
    assert RuleBasedController(heavy).heating_gains.kp == pytest.approx(1.5 * g_h.kp)
    # seven times (Case 900's C_z0 against Case 600's): the band floor of 2 K binds
    c900 = dataclasses.replace(setup, theta0=dataclasses.replace(th, c_z=7 * th.c_z))
    assert RuleBasedController(c900).heating_gains.proportional_band == pytest.approx(2.0)
    slow = dataclasses.replace(setup, dt=900.0)
    assert RuleBasedController(slow).heating_gains.kp == pytest.approx(th.c_z / 5400.0)
    # the proportional band never falls below 2 K: kp <= Q_max / 2 K
    tiny = RuleBasedController(setup, RBCConfig(pi_time_constant=60.0))
    assert tiny.heating_gains.kp == pytest.approx(cap_h / 2.0)
    # gains given in the config win
    fixed = RuleBasedController(setup, RBCConfig(kp_heating=1500.0, ti_heating=1800.0))
    assert (fixed.heating_gains.kp, fixed.heating_gains.ti) == (1500.0, 1800.0)
    assert not fixed.heating_gains.derived and fixed.cooling_gains.derived


def test_the_interlock_never_heats_and_cools_in_one_step(setup):
    # a narrow 21 / 22 degC pair and a wide heating band (500 W/K, 7.8 K): the heating
    # integral built up just below 21 degC still asks for heat when the zone jumps above
    # 22 degC, while the cooling loop asks for cooling
    cfg = RBCConfig(cooling_setpoint=22.0, kp_heating=500.0, ti_heating=3600.0)
    rbc = RuleBasedController(setup, cfg, mode="setback")
    heat = [i for i, a in enumerate(setup.actuators) if a.kind != "cooling_coil"]
    cool = [i for i, a in enumerate(setup.actuators) if a.kind == "cooling_coil"]
    monday_10 = pd.Timestamp("2018-07-02 08:00", tz="UTC")
    for _ in range(40):
        u = rbc.step(time=monday_10, t_zone=20.5)
    assert u[heat].sum() > 0 and rbc.state()["heat_integral"] > 0
    u = rbc.step(time=monday_10, t_zone=22.2)
    # without the interlock: heat = 500 W/K (-1.2 K + 6000 K s / 3600 s) > 0, cool > 0
    assert u[cool].sum() > 0 and u[heat].sum() == 0  # the zone beyond 22 degC cools ...
    assert rbc.state()["heat_integral"] == 0.0  # ... and the losing loop is cleared
    # a random walk of readings through both set-points, occupied and not: never both
    rng = np.random.default_rng(4)
    t = 21.5 + np.cumsum(rng.normal(0, 0.4, 3000))
    t = 17.0 + np.abs((t - 17.0) % 30.0 - 15.0)  # folded into 17-32 degC
    times = pd.date_range(START, periods=3000, freq="5min")
    for time_k, t_k in zip(times, t, strict=True):
        u = rbc.step(time=time_k, t_zone=float(t_k))
        assert not (u[heat].sum() > 0.01 and u[cool].sum() > 0.01), (time_k, t_k, u)


def test_band_margins_place_the_occupied_setpoints(setup):
    c = setup.comfort
    rbc = RuleBasedController(setup, RBCConfig(band_margin=0.5), mode="setback")
    assert rbc.occupied == (c.occupied_lower + 0.5, c.occupied_upper - 0.5)
    one = RuleBasedController(setup, RBCConfig(band_margin_upper=0.3), mode="setback")
    assert one.occupied == (21.0, c.occupied_upper - 0.3)  # the heating side keeps 21 degC
    both = RuleBasedController(setup, RBCConfig(band_margin=1.0, band_margin_lower=0.0))
    assert both.occupied == (c.occupied_lower, c.occupied_upper - 1.0)
    monday_10 = pd.Timestamp("2018-07-02 08:00", tz="UTC")
    assert rbc.setpoints(monday_10) == rbc.occupied
    assert max_band_margin(RBCConfig(), c) == pytest.approx((6.0 - 1.0) / 2)
    with pytest.raises(ValidationError, match=r"RBCConfig\.band_margin: the margins \(3\.0, 3\.0"
                                              r"\) K give .* closer than the deadband 1\.0 K"):
        RuleBasedController(setup, RBCConfig(band_margin=3.0))
    with pytest.raises(ValidationError, match=r"RBCConfig\.heating_setpoint: 23\.5 must be below "
                                              r"cooling_setpoint 24\.0 by at least the deadband"):
        RBCConfig(heating_setpoint=23.5)
    with pytest.raises(ValidationError, match=r"RBCConfig\.setback_heating: 31\.0 must be below"):
        RBCConfig(setback_heating=31.0)
    with pytest.raises(ValidationError, match=r"RBCConfig\.deadband: expected a non-negative"):
        RBCConfig(deadband=-1.0)
