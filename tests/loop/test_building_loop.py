"""The building loop (issue 15): ``[building] zones`` in the experiment file, the building's
totals, and FZK-Haus (SB55) on its generated multi-zone EnergyPlus plant for two days."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.errors import ConfigError
from semantic_mpc.loop.experiment import load_experiment, parse_experiment

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _doc(**building: Any) -> dict[str, Any]:
    return {"name": "t", "building": {"graph": __file__, **building},
            "period": {"start": "2018-01-08T00:00:00Z", "end": "2018-01-09T00:00:00Z"},
            "plant": {"kind": "rc", "weather": "pyenergyplus:denver"},
            "controllers": {"rbc-setback": {}}}


def test_zones_select_the_building_loop() -> None:
    exp = parse_experiment(_doc(zones="all"))
    assert exp.building.multizone and exp.building.zone_selection is None
    exp = parse_experiment(_doc(zones=["1", "2"]))
    assert exp.building.zones == ("1", "2") and exp.building.zone_selection == ("1", "2")
    exp = parse_experiment(_doc(zone="5"))  # today's single-zone path
    assert not exp.building.multizone and exp.building.zone_selection == ("5",)


@pytest.mark.parametrize(("building", "match"), [
    ({"zone": "5", "zones": "all"}, r"building\.zone: give exactly one of 'zone'"),
    ({}, r"building\.zone: give exactly one of 'zone'"),
    ({"zones": []}, r"building\.zones: expected \"all\" or a non-empty list"),
    ({"zones": "every"}, r"building\.zones: expected \"all\""),
    ({"zones": ["1", 2]}, r"building\.zones: expected \"all\""),
    ({"zones": ["1", "1"]}, r"building\.zones: zone '1' is listed twice"),
])
def test_zones_errors_name_the_key(building: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_experiment(_doc(**building), source="x.toml")


def test_periods_table() -> None:
    doc = _doc(zone="5")
    del doc["period"]
    doc["periods"] = {"winter": {"start": "2018-01-08T00:00:00Z", "end": "2018-01-09T00:00:00Z"},
                      "summer": {"start": "2018-07-09T00:00:00Z", "end": "2018-07-10T00:00:00Z",
                                 "warmup_h": 2}}
    exp = parse_experiment(doc)
    assert list(exp.periods) == ["winter", "summer"]
    assert exp.period == exp.periods["winter"] and exp.periods["summer"].warmup == 7200.0
    doc["period"] = doc["periods"]["winter"]
    with pytest.raises(ConfigError, match=r"period: give exactly one of \[period\]"):
        parse_experiment(doc)
    del doc["period"]
    doc["periods"]["summer"]["end"] = "2018-07-08T00:00:00Z"
    with pytest.raises(ConfigError, match=r"periods\.summer\.end: .* is not after"):
        parse_experiment(doc)


def _trace(n: int, *, t: np.ndarray, p: np.ndarray) -> pd.DataFrame:
    idx = pd.date_range("2018-01-08", periods=n, freq="300s", tz="UTC")
    occ = (np.arange(n) // 12) % 2 == 0
    return pd.DataFrame({"t_zone": t, "t_lower": np.full(n, 20.0), "t_upper": np.full(n, 26.0),
                         "occupied": occ, "price": np.linspace(0.05, 0.15, n), "p_el": p,
                         "solve_ms": np.full(n, 2.0), "ctrl_ms": np.full(n, 3.0)}, index=idx)


def test_building_totals_are_the_sums_of_the_zones() -> None:
    from semantic_mpc.loop.kpi import building_kpis, compute_kpis

    n = 96
    rng = np.random.default_rng(3)
    traces = {"a": _trace(n, t=20.0 + rng.normal(0, 1, n), p=rng.uniform(0, 2000, n)),
              "b": _trace(n, t=21.0 + rng.normal(0, 2, n), p=rng.uniform(0, 500, n))}
    zk = {lab: compute_kpis(tr, dt=300.0, floor_area=area)
          for (lab, tr), area in zip(traces.items(), (20.0, 10.0), strict=True)}
    total = traces["a"].copy()
    total["p_el"] = traces["a"]["p_el"] + traces["b"]["p_el"]
    tot = building_kpis(zk, trace=total, dt=300.0, floor_area=30.0)
    for key in ("cost_eur", "energy_kwh", "tdis_kh", "tdis_occupied_kh",
                "tdis_occupied_lower_kh", "tdis_occupied_upper_kh"):
        assert getattr(tot, key) == pytest.approx(sum(getattr(k, key) for k in zk.values()),
                                                  rel=1e-12), key
    assert tot.max_violation_k == max(k.max_violation_k for k in zk.values())
    assert tot.energy_kwh_m2 == pytest.approx(tot.energy_kwh / 30.0)
    # the building's peak is of the summed power (not the sum of the zones' peaks)
    p15 = total["p_el"].resample("15min").mean().max() / 1000.0
    assert tot.peak_kw == pytest.approx(p15)
    assert tot.peak_kw <= zk["a"].peak_kw + zk["b"].peak_kw + 1e-12
    assert tot.mpc_solve_p50_ms == pytest.approx(2.0)


def _sb55(shared: Path, **changes: Any) -> Any:
    data = tomllib.loads((EXAMPLES / "fzk-haus.toml").read_text(encoding="utf-8"))
    for key, value in changes.items():
        table, _, sub = key.partition(".")
        if sub:
            data[table][sub] = value
        else:
            data[table] = value
    return parse_experiment(data, source="fzk-haus.toml", base=EXAMPLES, shared=shared)


def test_unknown_zone_is_named(shared: Path, tmp_path: Path) -> None:
    from semantic_mpc.loop.orchestrate import prepare_setups

    exp = _sb55(shared, **{"building.zones": ["1", "nope"]})
    with pytest.raises(ConfigError, match=r"building\.zones: zone 'nope' is not a zone of the "
                                          r"graph; its zones are '0', '1', '2', '3'"):
        prepare_setups(exp, tmp_path)


def test_examples_select_every_heated_zone(shared: Path, tmp_path: Path) -> None:
    from semantic_mpc.control.building import BuildingSetup
    from semantic_mpc.loop.orchestrate import prepare_setups

    exp = load_experiment(EXAMPLES / "fzk-haus.toml", shared=shared)
    setups = prepare_setups(exp, tmp_path)
    b = next(iter(setups.values()))
    assert isinstance(b, BuildingSetup)
    assert b.labels == ("0", "1", "2", "3")
    assert b.couplings  # the spaces are coupled through their interior walls and slab
    assert [z.sensors["temperature"] for z in b.zones] == [f"{i}.TR21" for i in range(4)]


def _check_building_run(run: Any, labels: tuple[str, ...]) -> None:
    assert run.success, run.message
    assert list(run.zones) == list(labels)
    tot = run.kpis
    for key in ("cost_eur", "energy_kwh", "tdis_kh", "tdis_occupied_kh"):
        assert getattr(tot, key) == pytest.approx(sum(getattr(k, key)
                                                      for k in run.zones.values()),
                                                  rel=1e-9), key
    assert tot.max_violation_k == max(k.max_violation_k for k in run.zones.values())
    assert all(k.steps == tot.steps for k in run.zones.values())
    assert all(k.energy_kwh > 0 for k in run.zones.values())  # every zone was heated
    doc = json.loads(Path(run.kpi_path).read_text(encoding="utf-8"))
    assert list(doc["zones"]) == list(labels)
    assert doc["cost_eur"] == pytest.approx(tot.cost_eur)
    assert doc["defaults"] and all("value" in d for d in doc["defaults"])


@pytest.mark.energyplus
def test_sb55_building_two_days(shared: Path, tmp_path: Path) -> None:
    """Two winter days of FZK-Haus (SB55) on its generated EnergyPlus plant: rbc-setback (one
    RBC per space) and mpc (one LP over the four spaces), every zone's KPIs, totals = sums."""
    pytest.importorskip("pyenergyplus")
    from semantic_mpc.loop.orchestrate import run_experiment

    controllers: dict[str, Any] = {"rbc-setback": {}, "mpc": {}}
    period = {"start": "2018-01-07T23:00:00Z", "end": "2018-01-09T23:00:00Z", "dt": 300,
              "warmup_h": 6}
    exp = _sb55(shared, periods={"winter": period}, controllers=controllers)
    res = run_experiment(exp, tmp_path / "out", workers=2)
    assert res.success, res.message
    labels = ("0", "1", "2", "3")
    for name in controllers:
        _check_building_run(res.runs[name], labels)
    doc = json.loads((tmp_path / "out" / "kpis.json").read_text(encoding="utf-8"))
    assert set(doc["zones"]) == set(controllers)
    assert res.summary["zones"]["rbc-setback"]["0"]["steps"] == 576
    md = res.kpi_markdown
    assert "| **building** | rbc-setback |" in md and "saving vs rbc-setback" in md
    assert "assumed by the plant generator" in md
    page = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert page.count("<td>0</td>") and "Couplings between the controlled zones" in page
    assert "Values the plant generator assumed" in page
    assert math.isfinite(res.summary["cost_vs_rbc_setback"])
    mpc = res.runs["mpc"]
    assert mpc.kpis.mpc_solve_p50_ms > 0  # one LP per step for the building
    assert all(math.isfinite(k.rmse_1step_k) for k in mpc.zones.values())


@pytest.mark.energyplus
@pytest.mark.slow
def test_building_loop_resumes_bit_identical(shared: Path, tmp_path: Path) -> None:
    """A building run stopped after 60 steps and resumed (the plant replayed from the store's
    commands of every zone) gives the trace of an uninterrupted run."""
    pytest.importorskip("pyenergyplus")
    from semantic_mpc.loop.building_loop import run_building_loop
    from semantic_mpc.loop.orchestrate import prepare_setups
    from semantic_mpc.loop.report import load_trace

    period = {"start": "2018-01-08T05:00:00Z", "end": "2018-01-08T17:00:00Z", "dt": 300,
              "warmup_h": 1}
    exp = _sb55(shared, periods={"winter": period}, controllers={"rbc-setback": {}})
    exp = dataclasses.replace(exp, period=exp.periods["winter"], periods={})
    building = next(iter(prepare_setups(exp, tmp_path / "graph").values()))
    c = exp.controllers[0]

    def run(out: Path, **kw: Any) -> Any:
        return run_building_loop(building=building, controller=c, plant=exp.plant,
                                 timeseries=f"duckdb:{out / 'ts.duckdb'}",
                                 start=exp.period.start, end=exp.period.end, out=out,
                                 warmup=exp.period.warmup, source=exp.building,
                                 data_dir=EXAMPLES, **kw)

    full = run(tmp_path / "a")
    part = run(tmp_path / "b", max_steps=60)
    assert part.status == "partial" and part.steps == 60
    again = run(tmp_path / "b")
    assert again.success and again.resumed_from == 60 and again.steps == 144
    for i, lab in enumerate(building.labels):
        sub = f"zones/{i}-{lab}"
        a, b = load_trace(tmp_path / "a" / sub), load_trace(tmp_path / "b" / sub)
        np.testing.assert_array_equal(a["t_zone"].to_numpy(), b["t_zone"].to_numpy())
        np.testing.assert_array_equal(a["p_el"].to_numpy(), b["p_el"].to_numpy())
    assert again.kpis.cost_eur == full.kpis.cost_eur
    from semantic_mpc.errors import LoopError
    from semantic_mpc.loop.faults import parse_faults

    faults = parse_faults([{"kind": "nan", "start": "2018-01-08T06:00:00Z", "zone": "2"}],
                          source="t.toml")
    with pytest.raises(LoopError, match="another configuration"):  # faults are in the meta
        run(tmp_path / "b", faults=faults)


@pytest.mark.energyplus
@pytest.mark.slow
def test_rbc_tuned_searches_one_margin_pair_for_the_building(shared: Path,
                                                             tmp_path: Path) -> None:
    """rbc-tuned on a building: each trial a building loop, the target the building's total
    occupied discomfort, the chosen pair applied to every zone's RBC."""
    pytest.importorskip("pyenergyplus")
    from semantic_mpc.loop.orchestrate import run_experiment

    period = {"start": "2018-01-08T05:00:00Z", "end": "2018-01-08T17:00:00Z", "dt": 300,
              "warmup_h": 1}
    exp = _sb55(shared, periods={"winter": period},
                controllers={"rbc-tuned": {"tune_max_trials": 2}})
    res = run_experiment(exp, tmp_path / "out", workers=1)
    assert res.success, res.message
    run = res.runs["rbc-tuned"]
    t = run.kpis.extra["tuning"]
    assert len(t["trials"]) == 2
    chosen = [x for x in t["trials"] if (x["margin_lower"], x["margin_upper"])
              == (t["margin_lower"], t["margin_upper"])]
    assert chosen and chosen[0]["tdis_occupied_kh"] == pytest.approx(run.kpis.tdis_occupied_kh)
    assert chosen[0]["cost"] == pytest.approx(sum(k.cost_eur for k in run.zones.values()))
    meta = json.loads((run.run_dir / "checkpoint.json").read_text(encoding="utf-8"))["meta"]
    assert meta["options"]["config"]["band_margin_lower"] == t["margin_lower"]


@pytest.mark.energyplus
def test_a_single_zone_run_on_a_generated_plant_lists_its_assumed_values(
        shared: Path, tmp_path: Path) -> None:
    """One room on the graph's EnergyPlus plant (examples/fzk-room.toml, 2 h): the run's
    kpis.json and kpis.md list the values the generator assumed, the furniture among them, as
    a building run does; a re-run of the finished run keeps them."""
    pytest.importorskip("pyenergyplus")
    from semantic_mpc.loop.orchestrate import run_experiment

    exp = load_experiment(EXAMPLES / "fzk-room.toml", shared=shared)
    start = pd.Timestamp("2018-01-08T05:00:00Z")
    exp = dataclasses.replace(
        exp, period=dataclasses.replace(exp.period, start=start,
                                        end=start + pd.Timedelta(hours=2), warmup=0.0),
        controllers=tuple(c for c in exp.controllers if c.name == "rbc-setback"), workers=1)
    res = run_experiment(exp, tmp_path / "r", report=False)
    assert res.success, res.message
    doc = json.loads(res.kpi_json.read_text(encoding="utf-8"))
    what = [d["what"] for d in doc["defaults"]]
    assert "furniture capacity" in what and len(what) > 10
    assert "furniture capacity" in res.kpi_markdown
    assert res.runs["rbc-setback"].defaults
    again = run_experiment(exp, tmp_path / "r", report=False)  # complete: KPIs recomputed
    assert again.runs["rbc-setback"].defaults == res.runs["rbc-setback"].defaults
