"""The building MPC (control/multizone.py): the coupled 1R1C model, one LP over the zones with
a building power limit, per-zone identification with the interzone flows, checkpoints."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.bench import bench_setup, synthetic_july
from semantic_mpc.control.building import BuildingSetup, Coupling
from semantic_mpc.control.controller import Disturbance, Horizon, MPCController, Window
from semantic_mpc.control.multizone import (
    BuildingMPCController,
    PerZoneController,
    coupled_rc1,
    make_building_controller,
)
from semantic_mpc.control.options import MPCControllerOptions
from semantic_mpc.control.rc_model import discretise
from semantic_mpc.errors import ConfigError, ValidationError

START = pd.Timestamp("2018-07-02 00:00", tz="Europe/Berlin").tz_convert("UTC")
H_AB = 60.0  # W/K between the two zones


def _zone(name: str, **kw):
    s = dataclasses.replace(bench_setup(n_c=24), zone=name, trigger_horizon=2 * 3600.0,
                            identification_horizon=12 * 3600.0, trigger_threshold=0.01)
    return dataclasses.replace(s, **kw)


def _building(nz: int = 2, *, power_limit: float | None = None, h: float = H_AB
              ) -> BuildingSetup:
    zones = tuple(_zone(f"z{i}") for i in range(nz))
    couplings = tuple(Coupling(a=i, b=i + 1, h=h) for i in range(nz - 1))
    return BuildingSetup(building="test:house", zones=zones,
                         labels=tuple(f"room {i}" for i in range(nz)), couplings=couplings,
                         power_limit=power_limit)


def test_one_uncoupled_zone_is_the_papers_1r1c():
    th = (0.017, 6.6e6, 4.2)
    model, g = coupled_rc1([th], [[0.0]], 300.0, [0, 0])
    d = discretise(th, 300.0)
    assert model.a[0, 0] == pytest.approx(d.a, rel=1e-12)
    np.testing.assert_allclose(model.b[0], [d.b, d.b], rtol=1e-12)
    np.testing.assert_allclose(g[0], [d.b / th[0], d.b, d.b * th[2]], rtol=1e-12)


def test_coupled_zones_settle_where_the_conductance_network_says():
    """Constant heat into zone 0 only: the discrete model's fixed point equals the steady
    state of the continuous network (R_a, R_b to outside, H between)."""
    th = np.array([(0.02, 5e6, 3.0), (0.03, 4e6, 2.0)])
    h = np.array([[0.0, 80.0], [80.0, 0.0]])
    model, g = coupled_rc1(th, h, 300.0, [0, 1])
    q = np.array([1000.0, 0.0])
    d = np.array([10.0, 0.0, 0.0, 10.0, 0.0, 0.0])  # 10 degC outside, no gains, no sun
    x = np.linalg.solve(np.eye(2) - model.a, model.b @ q + g @ d)
    k = np.array([[1 / 0.02 + 80.0, -80.0], [-80.0, 1 / 0.03 + 80.0]])
    want = np.linalg.solve(k, np.array([1000.0 + 10 / 0.02, 10 / 0.03]))
    np.testing.assert_allclose(x, want, rtol=1e-9)
    assert x[0] > x[1] > 10.0  # the heated room is warmest; the neighbour gets some


def test_coupled_rc1_refuses_bad_input():
    with pytest.raises(ValidationError, match="symmetric"):
        coupled_rc1([(0.02, 5e6, 3.0)] * 2, [[0, 1.0], [2.0, 0]], 300.0, [0, 1])
    with pytest.raises(ValidationError, match="actuator_zone"):
        coupled_rc1([(0.02, 5e6, 3.0)] * 2, np.zeros((2, 2)), 300.0, [0, 2])


class Histories:
    """The loop's per-zone stores, in memory."""

    def __init__(self, n: int, nz: int, m: int, w: dict[str, np.ndarray],
                 solar_scale: tuple[float, ...]) -> None:
        self.solar_scale = solar_scale
        self.t = np.full((nz, n + 1), np.nan)
        self.u = np.full((nz, n, m), np.nan)
        self.w = w
        self.zones = [self._Zone(self, z) for z in range(nz)]

    class _Zone:
        def __init__(self, outer: Histories, z: int) -> None:
            self.o, self.z = outer, z

        def window(self, k: int, n: int) -> Window:
            i0, o = k - n, self.o
            return Window(t_zone=o.t[self.z, i0:k + 1].copy(), u=o.u[self.z, i0:k].copy(),
                          t_amb=o.w["t_amb"][i0:k],
                          solar=o.w["ghi"][i0:k] * o.solar_scale[self.z],
                          q_int=o.w["q_int"][i0:k])


def _loop(ctrl, building: BuildingSetup, truth, n_steps, *, start=0, state=None, hist=None,
          total=None, solar_scale=(1.0, 0.4), truth2=None):
    """Steps against a coupled 1R1C 'truth' (thetas per zone, the same couplings), or with
    ``truth2`` (θ2 per zone) a coupled two-state one; zone 1 gets less sun than zone 0."""
    nz = building.n_zones
    n_c = building.zones[0].n_c
    dt = building.zones[0].dt
    total = n_steps if total is None else total
    w = synthetic_july(total + n_c + 1, seed=3)
    idx = pd.date_range(START, periods=len(w["t_amb"]), freq=pd.Timedelta(seconds=dt))
    lo = np.where((idx.hour >= 8) & (idx.hour < 18), 21.0, 17.0)
    hi = np.where((idx.hour >= 8) & (idx.hour < 18), 25.0, 32.0)
    acts = [z for z, s in enumerate(building.zones) for _ in s.actuators]
    if truth2 is None:
        model, g = coupled_rc1(truth, building.coupling_matrix(), dt, acts)
    else:
        from semantic_mpc.control.multizone import ZoneBlock, coupled_model
        from semantic_mpc.control.rc2 import continuous2

        blocks = []
        for th2 in truth2:
            a2, g2 = continuous2(th2, 0.6)
            blocks.append(ZoneBlock(a=a2, g=g2, c_air=th2[3]))
        model, g = coupled_model(blocks, building.coupling_matrix(), dt, acts)
    gain = np.concatenate([[a.efficiency * a.q_max for a in s.actuators]
                           for s in building.zones])
    hist = hist or Histories(total, nz, len(building.zones[0].actuators), w, solar_scale)
    x = np.full(model.nx, 26.0) if state is None else state
    decisions, power = [], []
    for k in range(start, n_steps):
        hist.t[:, k] = model.c @ x
        sl = slice(k, k + n_c)
        hzs = [Horizon(t_amb=w["t_amb"][sl], solar=w["ghi"][sl] * solar_scale[z],
                       q_int=w["q_int"][sl], price=w["price"][sl], t_lower=lo[k + 1:k + 1 + n_c],
                       t_upper=hi[k + 1:k + 1 + n_c]) for z in range(nz)]
        nows = [Disturbance(t_amb=float(w["t_amb"][k]), solar=float(w["ghi"][k]) * solar_scale[z],
                            q_int=float(w["q_int"][k])) for z in range(nz)]
        dec = ctrl.step(k=k, time=idx[k], t_zones=model.c @ x, horizons=hzs, nows=nows,
                        histories=hist.zones)
        decisions.append(dec)
        u = np.concatenate([d.u for d in dec.zones])
        for z, d in enumerate(dec.zones):
            hist.u[z, k] = d.u
        power.append(float(np.abs([a.q_max for s in building.zones for a in s.actuators]) @ u))
        d = np.concatenate([[w["t_amb"][k], w["q_int"][k] * s.floor_area,
                             w["ghi"][k] * solar_scale[z]]
                            for z, s in enumerate(building.zones)])
        x = model.a @ x + model.b @ (gain * u) + g @ d
    return decisions, x, hist, np.array(power)


def test_one_lp_holds_every_zone_in_its_band_and_respects_the_power_limit():
    limit = 2500.0
    b = _building(power_limit=limit)
    th0 = b.zones[0].theta0.as_tuple()
    ctrl = BuildingMPCController(b, options=MPCControllerOptions(si_mode="never"))
    assert ctrl.mpc.nx == 2 and ctrl.mpc.ny == 2 and ctrl.mpc.m == 8
    decs, _, _, power = _loop(ctrl, b, [th0, th0], 200)
    assert all(d.mpc is not None and d.mpc.success for d in decs)
    assert power.max() <= limit + 1e-6  # every step, the building's total
    unlimited = BuildingMPCController(_building(), options=MPCControllerOptions(si_mode="never"))
    _, _, _, p_free = _loop(unlimited, _building(), [th0, th0], 200)
    assert p_free.max() > limit  # the limit binds in this test
    # per zone: its own prediction, within its band (the model is the truth here)
    for d in decs[24:]:
        for z in d.zones:
            assert z.status == "optimal" and np.isfinite(z.pred_1)
    pred = np.array([[z.pred_1 for z in d.zones] for d in decs[:-1]])
    meas = np.array([[z.mpc.t_pred[0] for z in d.zones] for d in decs[1:]])
    # each zone's one-step prediction counts the interzone flow at the step start (the
    # neighbour held over the 5 min): within 1 mK of the exact model here
    np.testing.assert_allclose(pred, meas, atol=1e-3)


def test_each_zone_identifies_its_own_theta_with_the_interzone_flows():
    b = _building()
    th0 = np.array(b.zones[0].theta0.as_tuple())
    truth = [th0 * (1.6, 0.5, 0.7), th0 * (0.7, 1.4, 1.2)]
    ctrl = BuildingMPCController(b, options=MPCControllerOptions(si_mode="event"))
    n = b.zones[0].n_s + 40
    decs, _, _, _ = _loop(ctrl, b, truth, n)
    for z, c in enumerate(ctrl.zones):
        assert c.policy.n_accepted >= 1, f"zone {z} never identified"
        got = np.array(c.policy.theta.as_tuple())
        assert np.all(np.abs(got / truth[z] - 1) < np.abs(th0 / truth[z] - 1)), (z, got)
    np.testing.assert_allclose(ctrl._thetas, [c.theta for c in ctrl.zones])  # LP follows


def test_the_building_controller_resumes_bit_identically():
    """A checkpoint is a restart point (as in the loop): the run that restores its own state
    at the cut and a new controller restored from that state continue bit-identically."""
    b = _building(power_limit=4000.0)
    th0 = np.array(b.zones[0].theta0.as_tuple())
    truth = [th0 * (1.3, 0.8, 0.9), th0]
    opts = MPCControllerOptions(si_mode="periodic", period_h=1.0)
    n = b.zones[0].n_s + 30
    cut = b.zones[0].n_s + 10
    first = BuildingMPCController(b, options=opts)
    _, x_cut, hist, _ = _loop(first, b, truth, cut, total=n)
    snap = json.loads(json.dumps(first.state()))
    first.restore(snap)
    again = BuildingMPCController(b, options=opts)
    again.restore(json.loads(json.dumps(snap)))
    hist2 = Histories(n, 2, 4, hist.w, hist.solar_scale)
    hist2.t[:], hist2.u[:] = hist.t, hist.u
    whole, x_end, _, _ = _loop(first, b, truth, n, start=cut, state=x_cut, hist=hist, total=n)
    rest, x_end2, _, _ = _loop(again, b, truth, n, start=cut, state=x_cut, hist=hist2, total=n)
    for p, q in zip(whole, rest, strict=True):
        for zp, zq in zip(p.zones, q.zones, strict=True):
            assert np.array_equal(zp.u, zq.u) and zp.theta == zq.theta
    assert any(z.si for d in rest for z in d.zones)
    assert np.array_equal(x_end, x_end2)


def test_a_bad_reading_in_one_zone_falls_back_there_only():
    b = _building()
    ctrl = BuildingMPCController(b, options=MPCControllerOptions(si_mode="never"))
    th0 = b.zones[0].theta0.as_tuple()
    _loop(ctrl, b, [th0, th0], 5)
    hz = [Horizon(t_amb=np.full(24, 25.0), solar=np.zeros(24), q_int=np.zeros(24),
                  price=np.full(24, 0.3), t_lower=np.full(24, 21.0), t_upper=np.full(24, 25.0))
          ] * 2
    dec = ctrl.step(k=5, time=START, t_zones=[np.nan, 23.0], horizons=hz)
    # a missing reading: the zone's model estimate stands in (the sensor guard's rule) ...
    assert dec.zones[0].sensor_fault == "missing" and dec.zones[0].status == "optimal"
    for k in range(6, 14):  # ... for 30 min; then that zone's fallback chain decides
        dec = ctrl.step(k=k, time=START, t_zones=[np.nan, 23.0], horizons=hz)
    assert dec.zones[0].status == "bad-measurement" and dec.zones[0].fallback
    assert dec.zones[1].status == "optimal" and not dec.zones[1].fallback
    assert dec.mpc is not None and dec.mpc.success  # the LP still plans the building


def test_rbc_baselines_run_one_thermostat_per_zone_and_modes_are_checked():
    b = _building()
    rbc = make_building_controller("rbc", b)
    assert isinstance(rbc, PerZoneController) and len(rbc.zones) == 2
    dec = rbc.step(k=0, time=START + pd.Timedelta(hours=10), t_zones=[15.0, 33.0])
    gain = np.array([a.efficiency * a.q_max for a in b.zones[0].actuators])
    assert dec.zones[0].u @ gain > 0 > dec.zones[1].u @ gain  # cold room heats, hot one cools
    with pytest.raises(ConfigError, match="command_mode"):
        BuildingMPCController(b, options=MPCControllerOptions(command_mode="setpoint"))
    with pytest.raises(ValidationError, match="one reading per zone"):
        BuildingMPCController(b).step(k=0, time=START, t_zones=[20.0], horizons=[None, None])


def test_one_zone_building_plans_as_the_single_zone_mpc():
    """The special case: a building of one uncoupled zone solves the same plan (to round-off
    of expm against the closed form) as the single-zone controller."""
    s = _zone("solo")
    b = BuildingSetup(building="test:solo", zones=(s,), labels=("solo",))
    opts = MPCControllerOptions(si_mode="never")
    one = BuildingMPCController(b, options=opts)
    ref = MPCController(s, options=dataclasses.replace(opts, model="1r1c"))
    w = synthetic_july(40, seed=1)
    hz = Horizon(t_amb=w["t_amb"][:24], solar=w["ghi"][:24], q_int=w["q_int"][:24],
                 price=w["price"][:24], t_lower=np.full(24, 21.0), t_upper=np.full(24, 25.0))
    a = one.step(k=0, time=START, t_zones=[26.0], horizons=[hz]).zones[0]
    r = ref.step(k=0, time=START, t_zone=26.0, horizon=hz)
    np.testing.assert_allclose(a.u, r.u, atol=1e-7)
    assert a.pred_nc == pytest.approx(r.pred_nc, abs=1e-6)


def test_bench_mpc_zones_checks_its_result_and_reports_per_count():
    from semantic_mpc.control.bench import run_mpc_zones

    out = run_mpc_zones(zones=(1, 3), n_steps=9)
    for variant in ("room", "paper"):
        rows = out[variant]["zones"]
        assert [r["zones"] for r in rows] == [1, 3]
        assert rows[1]["columns"] == 3 * rows[0]["columns"]  # the zones side by side
        assert all(r["max_model_residual_k"] < 1e-6 and r["p50_ms"] > 0 for r in rows)


def _two_state_house() -> tuple[np.ndarray, tuple, BuildingSetup]:
    """Two coupled two-state zones of the bench's BESTEST θ2: (θ2, zones, building)."""
    from semantic_mpc.control.bench import THETA2_BESTEST

    th2 = np.array(THETA2_BESTEST)
    zones = tuple(_zone(f"z{i}", model="2state", theta2_0=tuple(th2),
                        theta2_lower=tuple(th2 * 0.2), theta2_upper=tuple(th2 * 5.0),
                        q_int_air_fraction=0.6) for i in range(2))
    return th2, zones, BuildingSetup(building="test:house2", zones=zones, labels=("a", "b"),
                                     couplings=(Coupling(a=0, b=1, h=H_AB),))


def test_two_state_zones_in_one_lp_with_their_filters():
    """Two-state zones (air + mass, Kalman filter, offset-free): the building LP carries every
    zone's filtered state; each zone's filter counts the interzone flow."""
    th2, zones, b = _two_state_house()
    ctrl = BuildingMPCController(b, options=MPCControllerOptions(si_mode="never",
                                                                 offset_free=True))
    assert ctrl.mpc.nx == 6 and ctrl.mpc.ny == 2  # (air, mass, disturbance) per zone
    decs, x, _, _ = _loop(ctrl, b, None, 150, truth2=[th2, th2])
    assert all(d.mpc is not None and d.mpc.success for d in decs)
    # the filters track the air of the true (coupled) plant: one-step predictions within 0.06 K
    # (the flow from the neighbour held over the step, as for 1R1C zones; measured 0.057 K with
    # the default filter noise, sigma_air 0.3 K and sigma_mass 0.15 K per step)
    pred = np.array([[z.pred_1 for z in d.zones] for d in decs[50:-1]])
    meas = np.array([[z.mpc.t_pred[0] for z in d.zones] for d in decs[51:]])
    assert np.abs(pred - meas).max() < 0.06
    # the LP starts from every zone's filtered (air, mass, disturbance) state
    x0 = decs[-1].mpc.x_pred[0]
    assert x0.shape == (6,) and np.all(np.isfinite(x0)) and x0[1] != x0[0]


def test_the_building_lp_fades_the_zones_disturbance_as_their_filters_do():
    """``disturbance_decay_h`` in a building: the LP carries each zone's disturbance
    ``exp(-dt/tau)`` per step, as the zone's filter does (not integrating)."""
    th2, zones, b = _two_state_house()
    ctrl = BuildingMPCController(b, options=MPCControllerOptions(
        si_mode="never", offset_free=True, disturbance_decay_h=3.0))
    decay = np.exp(-zones[0].dt / 10800.0)
    assert [c.mpc.model.a[2, 2] for c in ctrl.zones] == pytest.approx([decay, decay])
    assert ctrl.mpc.model.a[2, 2] == pytest.approx(decay)
    assert ctrl.mpc.model.a[5, 5] == pytest.approx(decay)


def test_the_shifted_warm_start_of_a_building_lp_finds_the_same_optima():
    """``MPCOptions.shift_basis`` on the general layout (states, outputs, moves and the power
    limit per step): the same optimum as the plain warm start."""
    from semantic_mpc.control.bench import bench_building, make_instances
    from semantic_mpc.control.mpc import EconomicMPC, MPCOptions
    from semantic_mpc.control.multizone import building_lp_setup

    b = bench_building(3, variant="room", n_c=24)
    s = b.zones[0]
    lm, g = coupled_rc1([s.theta0.as_tuple()] * 3, b.coupling_matrix(), s.dt, [0, 0, 1, 1, 2, 2])
    kw = dict(move_penalty=0.002, power_limit=3000.0)
    plain = EconomicMPC(building_lp_setup(b), options=MPCOptions(**kw), model=lm)
    shift = EconomicMPC(building_lp_setup(b), options=MPCOptions(shift_basis=True, **kw),
                        model=lm)
    u_prev = np.zeros(6)
    for inst in make_instances(dataclasses.replace(s, actuators=s.actuators), n_steps=12):
        d = np.tile(np.column_stack([inst.t_amb, inst.q_int * s.floor_area, inst.solar]), 3)
        x0 = inst.t_zone0 + np.array([0.0, 0.5, -0.5])
        args = dict(t_zone0=float(x0[0]), t_amb=inst.t_amb, solar=inst.solar, q_int=inst.q_int,
                    price=inst.price, t_lower=np.repeat(inst.t_lower[:, None], 3, axis=1),
                    t_upper=np.repeat(inst.t_upper[:, None], 3, axis=1), x0=x0, w=d @ g.T,
                    u_prev=u_prev)
        a, c = plain.solve(**args), shift.solve(**args)
        assert a.success and c.success
        assert a.cost == pytest.approx(c.cost, rel=1e-9, abs=1e-12)
        assert a.power.max() <= 3000.0 + 1e-6
        u_prev = a.u[0]


def test_each_zone_of_the_building_lp_learns_its_warm_up_margin():
    """``warmup_learning`` in a building: each zone's margin raises that zone's lower bound in
    the one LP over the steps after its band steps up, learned from its own readings, and is
    part of the building's state."""
    b = _building()
    ctrl = BuildingMPCController(b, options=MPCControllerOptions(si_mode="never",
                                                                 warmup_learning=True))
    lo = np.full(24, 17.0)
    lo[2:] = 21.0  # the band steps up at the end of the third step
    hz = [Horizon(t_amb=np.full(24, 10.0), solar=np.zeros(24), q_int=np.zeros(24),
                  price=np.full(24, 0.3), t_lower=lo, t_upper=np.full(24, 25.0))] * 2
    ctrl.zones[0].warmup.margin = 0.5  # zone a has learned 0.5 K, zone b nothing yet
    ctrl.step(k=0, time=START, t_zones=[18.0, 18.0], horizons=hz)
    planned = [ctrl._lower(c, None, hz[0]) for c in ctrl.zones]
    assert planned[0][2:8].tolist() == [21.5] * 6 and planned[0][8] == 21.0
    assert planned[1][2:8].tolist() == [21.0] * 6
    # a morning in which zone b ends 0.3 K short of the new bound: it learns 0.3 K
    shifted = [dataclasses.replace(h, t_lower=np.concatenate([lo[1:], [21.0]])) for h in hz]
    ctrl.step(k=1, time=START, t_zones=[18.0, 18.0], horizons=shifted)
    up = [dataclasses.replace(h, t_lower=np.concatenate([lo[2:], [21.0, 21.0]])) for h in hz]
    ctrl.step(k=2, time=START, t_zones=[18.0, 18.0], horizons=up)  # the step-up's step
    flat = [dataclasses.replace(h, t_lower=np.full(24, 21.0)) for h in hz]
    for k in range(3, 9):
        ctrl.step(k=k, time=START, t_zones=[21.6, 20.7], horizons=flat)
    assert ctrl.zones[1].warmup.margin == pytest.approx(0.3)
    assert ctrl.zones[0].warmup.margin == pytest.approx(0.48)  # met: the decay
    state = ctrl.state()
    assert state["zones"][1]["warmup"]["margin"] == pytest.approx(0.3)
