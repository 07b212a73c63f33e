"""KPI definitions on crafted series (numbers computed by hand in the comments)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.errors import ValidationError
from semantic_mpc.loop.kpi import compute_kpis, kpi_table, kpis_to_json


def _trace(n: int = 8, dt: float = 300.0) -> pd.DataFrame:
    idx = pd.date_range("2018-07-02T06:00Z", periods=n, freq=pd.Timedelta(seconds=dt))
    return pd.DataFrame({
        "t_zone": np.full(n, 22.0), "t_lower": np.full(n, 21.0), "t_upper": np.full(n, 27.0),
        "occupied": np.zeros(n, bool), "price": np.full(n, 0.05), "p_el": np.zeros(n),
    }, index=idx)


def test_discomfort_energy_cost_by_hand():
    tr = _trace()
    # steps 0,1: 1 K and 2 K above the upper bound (occupied); step 5: 0.5 K below, unoccupied
    tr.loc[tr.index[0], "t_zone"] = 28.0
    tr.loc[tr.index[1], "t_zone"] = 29.0
    tr.loc[tr.index[:2], "occupied"] = True
    tr.loc[tr.index[5], "t_zone"] = 20.5
    # 1000 W for 4 steps of 300 s = 1000 * 1200 / 3.6e6 = 0.3333 kWh; at 0.05 and 0.20 EUR/kWh
    tr.loc[tr.index[:4], "p_el"] = 1000.0
    tr.loc[tr.index[2:4], "price"] = 0.20
    k = compute_kpis(tr, dt=300.0, floor_area=48.0)
    # tdis = (1 + 2 + 0.5) K * 300 s / 3600 = 0.291666 K h; occupied part (1 + 2) * 300/3600
    assert k.tdis_kh == pytest.approx(3.5 * 300 / 3600, rel=1e-12)
    assert k.tdis_occupied_kh == pytest.approx(3.0 * 300 / 3600, rel=1e-12)
    assert k.max_violation_k == pytest.approx(2.0)
    assert k.energy_kwh == pytest.approx(1000 * 1200 / 3.6e6, rel=1e-12)
    assert k.energy_kwh_m2 == pytest.approx(k.energy_kwh / 48.0)
    # cost = 2 steps * 1000 W * 300 s / 3.6e6 * 0.05 + 2 * ... * 0.20 = 0.0041667 + 0.0166667
    assert k.cost_eur == pytest.approx((2 * 0.05 + 2 * 0.20) * 1000 * 300 / 3.6e6, rel=1e-12)
    assert k.steps == 8


def test_peak_is_the_largest_15_minute_mean():
    tr = _trace(n=12)  # 06:00 .. 06:55, three 15-min bins of 3 steps each... four bins
    # bin 06:00-06:15: 3000, 0, 0 -> mean 1000 W; bin 06:15-06:30: 1500 x 3 -> 1500 W
    tr.loc[tr.index[0], "p_el"] = 3000.0
    tr.loc[tr.index[3:6], "p_el"] = 1500.0
    k = compute_kpis(tr, dt=300.0, floor_area=48.0)
    assert k.peak_kw == pytest.approx(1.5)
    assert k.peak_kw_m2 == pytest.approx(1.5 / 48.0)


def test_si_share_solve_time_rmse_and_time_ratio():
    tr = _trace(n=10)
    tr["si_eligible"] = [False] * 6 + [True] * 4
    tr["si"] = [False] * 6 + [True, False, True, False]
    tr["solve_ms"] = [1.0, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    tr["ctrl_ms"] = 3.0  # 3 ms / 300 s = 1e-5
    tr["t_meas"] = 22.0
    tr["pred_1"] = 22.0 + np.array([0.1, -0.1] * 5)  # RMSE 0.1 K
    # pred_nc with n_c = 3: prediction at k for the end of step k+2; errors 0.2 at every k
    tr["pred_nc"] = 22.2
    k = compute_kpis(tr, dt=300.0, floor_area=48.0, n_c=3, wall_s=12.5)
    assert k.si_count == 2
    assert k.si_eligible_steps == 4
    assert k.si_share == pytest.approx(0.5)
    assert k.mpc_solve_p50_ms == pytest.approx(5.5)
    assert k.mpc_solve_p95_ms == pytest.approx(np.percentile(np.arange(1, 11), 95))
    assert k.rmse_1step_k == pytest.approx(0.1)
    assert k.rmse_nc_k == pytest.approx(0.2)
    assert k.time_ratio == pytest.approx(1e-5)
    assert k.wall_s == 12.5


def test_rbc_trace_without_optional_columns_gives_nan_not_errors():
    k = compute_kpis(_trace(), dt=300.0, floor_area=48.0)
    assert k.si_count == 0 and k.si_share == 0.0
    assert math.isnan(k.mpc_solve_p50_ms) and math.isnan(k.rmse_1step_k)
    d = k.to_dict()
    assert d["mpc_solve_p50_ms"] is None  # standard JSON: NaN -> null
    json.dumps(d, allow_nan=False)


def test_table_and_json():
    k = compute_kpis(_trace(), dt=300.0, floor_area=48.0)
    table = kpi_table({"rbc-paper": k})
    lines = table.splitlines()
    assert lines[0].startswith("| controller | cost EUR |")
    assert lines[2].startswith("| rbc-paper | 0.00 |")
    assert " - |" in lines[2]  # solve time does not apply
    doc = json.loads(kpis_to_json({"rbc-paper": k}, wall_s=1.0))
    assert doc["controllers"]["rbc-paper"]["tdis_kh"] == 0.0
    assert doc["wall_s"] == 1.0
    assert kpi_table({"rbc-paper": k}, currency="USD").splitlines()[0].startswith(
        "| controller | cost USD |")


def test_fallback_steps_are_counted():
    tr = _trace()
    tr["fallback"] = False
    tr.iloc[3:7, tr.columns.get_loc("fallback")] = True
    assert compute_kpis(tr, dt=300.0, floor_area=48.0).fallback_steps == 4
    assert compute_kpis(_trace(), dt=300.0, floor_area=48.0).fallback_steps == 0


def test_errors_name_the_column_and_argument():
    tr = _trace().drop(columns=["price"])
    with pytest.raises(ValidationError, match="trace: missing column 'price'"):
        compute_kpis(tr, dt=300.0, floor_area=48.0)
    with pytest.raises(ValidationError, match="dt: expected a positive number"):
        compute_kpis(_trace(), dt=0, floor_area=48.0)
    with pytest.raises(ValidationError, match="floor_area: expected a positive area"):
        compute_kpis(_trace(), dt=300.0, floor_area=-1)
    with pytest.raises(ValidationError, match="n_c: expected at least 1 step"):
        compute_kpis(_trace(), dt=300.0, floor_area=48.0, n_c=0)


def test_switches_per_day_and_simultaneous_steps_by_hand():
    tr = _trace(n=12)  # 12 steps of 300 s = 1 h = 1/24 day
    # cooling coil: off, on (0.5), on, off (0.005 is below the 1 % threshold), on -> 3 switches
    tr["u_cooling_coil"] = [0, 0.5, 0.5, 0.005, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    # radiator: on in steps 4 and 5 (while the coil cools: 2 simultaneous steps) -> 2 switches
    tr["u_radiator"] = [0, 0, 0, 0, 0.3, 0.2, 0, 0, 0, 0, 0, 0]
    tr["u_heating_coil"] = np.zeros(12)
    tr["u_reheat_coil"] = np.full(12, np.nan)  # the zone has none: left out
    k = compute_kpis(tr, dt=300.0, floor_area=48.0)
    assert k.switches_per_day == {"cooling_coil": pytest.approx(3 * 24),
                                  "heating_coil": 0.0, "radiator": pytest.approx(2 * 24)}
    assert k.switches_per_day_max == pytest.approx(72.0)
    assert k.simultaneous_steps == 2
    assert "switches/day (max)" in kpi_table({"x": k}) and "| 72.0 | 2 |" in kpi_table({"x": k})
    d = json.loads(kpis_to_json({"x": k}))["controllers"]["x"]
    assert d["switches_per_day"]["cooling_coil"] == pytest.approx(72.0)
    # a trace without the command columns (an old checkpoint): nothing to count
    k0 = compute_kpis(_trace(), dt=300.0, floor_area=48.0)
    assert k0.switches_per_day == {} and k0.simultaneous_steps == 0
    assert math.isnan(k0.switches_per_day_max)


def test_oracle_share_of_the_saving_by_hand():
    from semantic_mpc.loop.kpi import ORACLE_BASELINE, oracle_shares, oracle_table
    from semantic_mpc.loop.orchestrate import comparison

    def run(cost_eur_per_step: float) -> object:
        tr = _trace(n=12)
        # 1 kW for 12 steps = 1 kWh; the price sets the cost
        tr["p_el"] = 1000.0
        tr["price"] = cost_eur_per_step
        return compute_kpis(tr, dt=300.0, floor_area=48.0)

    # baseline 10, oracle 6, mpc 8.5 EUR: the oracle saves 4, mpc 1.5 of them = 37.5 %
    kpis = {ORACLE_BASELINE: run(10.0), "mpc-oracle": run(6.0), "mpc": run(8.5)}
    s = oracle_shares(kpis)
    assert s is not None
    assert s["mpc"] == pytest.approx(0.375, rel=1e-12)
    assert s["mpc-oracle"] == pytest.approx(1.0) and s[ORACLE_BASELINE] == pytest.approx(0.0)
    assert comparison(kpis)["oracle_share"] == s
    table = oracle_table(kpis)
    assert f"share of mpc-oracle's saving over {ORACLE_BASELINE}" in table
    assert "| mpc | 8.50 | 0.00 | 37.5% |" in table
    # no oracle (or no baseline) in the run: no share, no table
    assert oracle_shares({"mpc": kpis["mpc"]}) is None and oracle_table({"mpc": kpis["mpc"]}) == ""
    assert comparison({"mpc": kpis["mpc"]})["oracle_share"] is None
    # an oracle that saves nothing has no share to give
    flat = oracle_shares({ORACLE_BASELINE: run(6.0), "mpc-oracle": run(6.0), "mpc": run(7.0)})
    assert flat is not None and math.isnan(flat["mpc"])
