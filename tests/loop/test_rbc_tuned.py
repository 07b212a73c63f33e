"""The set-back RBC in closed loop on the reference RC plant: the derived PI gains against the
old fixed ones, and ``rbc-tuned``'s margin search (trials, record, cache); the search rule on
synthetic discomfort curves; the options' errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from semantic_mpc.errors import ConfigError
from semantic_mpc.loop.experiment import parse_experiment
from semantic_mpc.loop.orchestrate import run_experiment
from semantic_mpc.loop.presets import EXAMPLES_DIR
from semantic_mpc.loop.tuning import TrialResult, margin_grid, search_margins

WEATHER = "${shared}/data/weather/DEU_Stuttgart.107380_IWEC.epw"


def _experiment(shared: Path, controllers: dict, *, days: int = 2, **extra: object):
    data = {
        "name": "rbc on rc", "seed": 1, "workers": 1,
        "building": {"generate": {"case": "600", "site": "stuttgart"},
                     "spec": "bestest600/spec.toml", "zone": "BESTEST_case600"},
        "period": {"start": "2018-07-02T00:00:00Z", "end": f"2018-07-0{2 + days}T00:00:00Z",
                   "dt": 300, "warmup_h": 24},
        "plant": {"kind": "rc", "weather": WEATHER, "case": "600", "site": "stuttgart"},
        "forecasts": {"weather": WEATHER,
                      "price": "${shared}/data/prices/de_dayahead_2018_hourly.csv"},
        "controllers": controllers, **extra,
    }
    return parse_experiment(data, source="rbc.toml", base=EXAMPLES_DIR, shared=shared)


def _sign_changes(trace: Path, threshold: float) -> int:
    """Sign changes of the heating-minus-cooling command (ignoring steps within threshold)."""
    with np.load(trace) as z:
        net = z["q_heat"] - z["q_cool"]
    s = np.sign(net[np.abs(net) > threshold])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def test_derived_gains_end_the_flip_flop_on_the_rc_plant(shared: Path, tmp_path: Path):
    # the first version's fixed 1500 W/K, Ti 1800 s against the gains from theta0
    exp = _experiment(shared, {"rbc-setback": {}, "fixed-1500": {
        "kind": "rbc-setback", "kp_heating": 1500, "ti_heating": 1800, "kp_cooling": 1500,
        "ti_cooling": 1800}})
    res = run_experiment(exp, tmp_path / "out", report=False)
    assert res.success, res.message
    derived, fixed = res.runs["rbc-setback"], res.runs["fixed-1500"]
    # 1 % of the cooling coil's 4.9 kW of delivered heat
    changes = _sign_changes(derived.trace_path, 49.0)
    # heating in the cool morning, cooling in the afternoon: at most 2 changes a day
    assert changes <= 2 * 2, changes
    # the fixed gain rings between full power and off (measured: radiator 37, cooling coil 16
    # switches a day); the derived gains switch a few times a day
    k_d, k_f = derived.kpis, fixed.kpis
    assert k_f.switches_per_day["radiator"] >= 20 and k_f.switches_per_day_max >= 20
    assert k_d.switches_per_day_max <= 8, k_d.switches_per_day  # measured: 6 (heating coil)
    with np.load(fixed.trace_path) as z:
        full = np.abs(np.diff(z["q_cool"])) > 0.8 * 4897.8  # full cooling <-> off in one step
    assert full.sum() >= 10
    # the interlock holds for both, and the derived loop keeps the occupied band
    assert k_d.simultaneous_steps == 0 and k_f.simultaneous_steps == 0
    assert k_d.tdis_occupied_kh <= 0.1


def test_rbc_tuned_searches_records_and_caches_its_margins(shared: Path, tmp_path: Path):
    exp = _experiment(shared, {"rbc-setback": {}, "rbc-tuned": {}}, days=1)
    out = tmp_path / "out"
    res = run_experiment(exp, out, report=False, tuning_cache=tmp_path / "cache")
    assert res.success, res.message
    doc = json.loads((out / "kpis.json").read_text())
    t = doc["tuning"]["rbc-tuned"]
    assert t["status"] == "done" and not t["cached"]
    assert 1 <= len(t["trials"]) <= 6 and t["resolution"] == 0.1 and t["max_margin"] == 2.5
    # the run is the chosen trial's: the same closed loop, the same KPIs
    chosen = [x for x in t["trials"]
              if (x["margin_lower"], x["margin_upper"]) == (t["margin_lower"], t["margin_upper"])]
    assert len(chosen) == 1
    k = doc["kpis"]["rbc-tuned"]
    assert k["tdis_occupied_kh"] == pytest.approx(chosen[0]["tdis_occupied_kh"], abs=1e-9)
    assert k["cost_eur"] == pytest.approx(chosen[0]["cost"], rel=1e-12)
    assert k["tdis_occupied_kh"] <= 0.5
    # it is the cheapest trial within the target, and cheaper than the untuned set-back RBC
    ok = [x for x in t["trials"] if x["tdis_occupied_kh"] <= 0.5]
    assert chosen[0]["cost"] == min(x["cost"] for x in ok)
    assert k["cost_eur"] < doc["kpis"]["rbc-setback"]["cost_eur"]
    assert k["extra"]["tuning"]["margin_upper"] == t["margin_upper"]
    run_kpis = json.loads((out / "runs" / "rbc-tuned" / "kpis.json").read_text())
    assert run_kpis["options"]["config"]["band_margin_upper"] == t["margin_upper"]
    md = (out / "kpis.md").read_text()
    assert "rbc-tuned: band margins" in md and "| margin heating K |" in md
    # a re-run into the same folder, and one into a new folder with the cache: no new trials
    trial_dirs = sorted((out / "tuning" / "rbc-tuned").iterdir())
    mtimes = [p.stat().st_mtime_ns for p in trial_dirs]
    again = run_experiment(exp, out, report=False)
    assert json.loads((out / "kpis.json").read_text())["tuning"]["rbc-tuned"]["cached"]
    assert [p.stat().st_mtime_ns for p in trial_dirs] == mtimes
    assert again.runs["rbc-tuned"].kpis.cost_eur == pytest.approx(k["cost_eur"], rel=1e-12)
    fresh = run_experiment(exp, tmp_path / "out2", report=False,
                           controllers=["rbc-tuned"], tuning_cache=tmp_path / "cache")
    t2 = json.loads((tmp_path / "out2" / "kpis.json").read_text())["tuning"]["rbc-tuned"]
    assert t2["cached"] and t2["margin_upper"] == t["margin_upper"]
    assert not (tmp_path / "out2" / "tuning" / "rbc-tuned").exists()
    assert fresh.runs["rbc-tuned"].kpis.cost_eur == pytest.approx(k["cost_eur"], rel=1e-12)


def _fake(lower: float, upper: float, *, target: float = 0.5):
    """Trials from discomfort curves falling with the margin: below = f(m_lower)."""
    calls: list[tuple[float, float]] = []

    def evaluate(m_lo: float, m_hi: float) -> TrialResult:
        calls.append((m_lo, m_hi))
        d_lo = max(0.0, lower - m_lo) * 0.8
        d_hi = max(0.0, upper - m_hi) * 3.0
        return TrialResult(margin_lower=m_lo, margin_upper=m_hi, cost=10.0 + 0.5 * m_lo + m_hi,
                           tdis_occupied_kh=d_lo + d_hi, tdis_occupied_lower_kh=d_lo,
                           tdis_occupied_upper_kh=d_hi, tdis_kh=d_lo + d_hi,
                           max_violation_k=0.0, energy_kwh=1.0, ok=d_lo + d_hi <= target)

    return evaluate, calls


def test_search_finds_each_sides_margin_within_six_trials():
    assert margin_grid(2.5, 0.1)[:3] == [0.0, 0.1, 0.2] and len(margin_grid(2.5, 0.1)) == 26
    evaluate, calls = _fake(0.1, 1.35)
    (m_lo, m_hi), trials, reached = search_margins(evaluate, max_margin=2.5, resolution=0.1,
                                                   target=0.5, max_trials=6)
    assert reached and len(trials) == len(calls) <= 6
    # per side, the smallest grid margin within half the target: upper 3 (1.35 - m) <= 0.25
    # -> m >= 1.267 -> 1.3; lower 0.8 (0.1 - m) <= 0.25 -> 0.0
    assert (m_lo, m_hi) == (0.0, pytest.approx(1.3))
    chosen = [t for t in trials if (t.margin_lower, t.margin_upper) == (m_lo, m_hi)]
    assert chosen and chosen[0].ok
    # nothing reaches the target: the least discomfort, said so
    evaluate, calls = _fake(0.0, 9.0)
    (m_lo, m_hi), trials, reached = search_margins(evaluate, max_margin=2.5, resolution=0.1,
                                                   target=0.5, max_trials=6)
    assert not reached and m_hi == pytest.approx(2.5) and len(trials) <= 6
    # a budget too small to finish: the best pair measured so far
    evaluate, _ = _fake(0.3, 0.8)
    (m_lo, m_hi), trials, reached = search_margins(evaluate, max_margin=2.5, resolution=0.1,
                                                   target=0.5, max_trials=2)
    assert 1 <= len(trials) <= 2 and reached == any(t.ok for t in trials)
    assert math.isfinite(m_lo + m_hi)


@pytest.mark.parametrize("table, match", [
    ({"kind": "rbc-tuned", "band_margin": 0.5},
     r"rbc\.toml: controllers\.x\.band_margin: the margins of a tuned controller"),
    ({"kind": "rbc-setback", "band_margin": 0.5, "cooling_setpoint": 26.0},
     r"controllers\.x\.cooling_setpoint: give either band_margin or the occupied set-point"),
    ({"kind": "rbc-setback", "band_margin_lower": 0.5, "heating_setpoint": 21.5},
     r"controllers\.x\.heating_setpoint: give either band_margin_lower"),
    ({"kind": "rbc-setback", "deadband": -1},
     r"controllers\.x\.deadband: expected a finite number >= 0"),
    ({"kind": "rbc-setback", "heating_setpoint": 23.5},
     r"controllers\.x\.heating_setpoint: 23\.5 must be below cooling_setpoint 24\.0 by at least "
     r"the deadband 1\.0 K"),
    ({"kind": "rbc-setback", "pi_time_constant": 0},
     r"controllers\.x\.pi_time_constant: expected a finite number > 0"),
    ({"kind": "rbc-tuned", "tune_max_trials": 1},
     r"controllers\.x\.tune_max_trials: expected an integer from 2 to 20"),
    ({"kind": "rbc-tuned", "tune_target": -0.5},
     r"controllers\.x\.tune_target: expected a finite number > 0"),
    ({"kind": "rbc-setback", "tune": "yes"}, r"controllers\.x\.tune: expected true or false"),
    ({"kind": "rbc-setback", "deadbands": 1},
     r"controllers\.x\.deadbands: unknown option for a rbc controller"),
])
def test_rbc_options_errors_name_file_and_key(shared: Path, table: dict, match: str):
    with pytest.raises(ConfigError, match=match):
        _experiment(shared, {"x": table})


def test_rbc_options_from_the_experiment(shared: Path):
    exp = _experiment(shared, {"rbc-tuned": {"tune_target": 0.3, "deadband": 2.8},
                               "mine": {"kind": "rbc-setback", "band_margin_upper": 0.5,
                                        "optimal_start": False, "pi_time_constant": 2700}})
    t = exp.controller("rbc-tuned").options
    assert t.mode == "setback" and t.tune and t.tune_target == 0.3 and t.config.deadband == 2.8
    m = exp.controller("mine").options
    assert not m.tune and m.config.margins == (None, 0.5)
    assert m.config.optimal_start is False and m.config.pi_time_constant == 2700.0
