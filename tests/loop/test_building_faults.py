"""Injected sensor faults in a building experiment: ``[[faults]] zone`` names the zone whose
sensor fails (or none: every zone), each zone's injector applies them to its own reading, and a
``solver`` fault makes the building's one LP fail, every zone falling back on its own."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.errors import ConfigError, LoopError
from semantic_mpc.loop.experiment import parse_experiment
from semantic_mpc.loop.faults import faults_by_zone, parse_faults
from tests.loop.test_building_loop import EXAMPLES, _doc, _sb55

START = pd.Timestamp("2018-01-08T05:00:00Z")  # a Monday, 06:00 local
END = START + pd.Timedelta(hours=4)  # 48 steps of 5 min


def _faults(*specs: dict[str, Any]) -> tuple[Any, ...]:
    return parse_faults(list(specs), source="t.toml")


def test_zone_key_is_parsed_and_checked() -> None:
    (f,) = _faults({"kind": "nan", "start": "2018-01-08T10:00:00Z", "zone": "Wohnen"})
    assert f.zone == "Wohnen"
    (g,) = _faults({"kind": "nan", "start": "2018-01-08T10:00:00Z"})
    assert g.zone is None and "zone" not in repr(g)  # as before the key existed
    for bad in (2, "", " ", ["2"]):
        with pytest.raises(ConfigError, match=r"t\.toml: faults\[0\]\.zone: expected a zone's "
                                              r"label or IRI"):
            _faults({"kind": "gap", "start": "2018-01-08T10:00:00Z", "zone": bad})


def test_faults_by_zone_names_the_fault_and_the_zones() -> None:
    zones = [("0", "urn:x#Space_0"), ("2", "urn:x#Space_2")]
    fs = _faults({"kind": "nan", "start": "2018-01-08T10:00:00Z", "zone": "2"},
                 {"kind": "stuck", "start": "2018-01-08T11:00:00Z"},
                 {"kind": "spike", "start": "2018-01-08T12:00:00Z", "zone": "urn:x#Space_0"})
    per = faults_by_zone(fs, zones)
    assert [[f.kind for f in z] for z in per] == [["stuck", "spike"], ["nan", "stuck"]]
    bad = _faults({"kind": "nan", "start": "2018-01-08T10:00:00Z"},
                  {"kind": "nan", "start": "2018-01-08T10:00:00Z", "zone": "Bad"})
    with pytest.raises(ConfigError, match=r"x\.toml: faults\[1\]\.zone: 'Bad' is not a zone of "
                                          r"the building; its zones are '0', '2'"):
        faults_by_zone(bad, zones, where="x.toml: faults")
    with pytest.raises(ConfigError, match=r"faults\[1\]\.zone: 'Bad' is not the run's zone "
                                          r"'BESTEST_case600' \(urn:b#BESTEST_case600\)"):
        faults_by_zone(bad, [("BESTEST_case600", "urn:b#BESTEST_case600")])


def test_building_experiment_takes_faults_but_no_solver_zone() -> None:
    doc = _doc(zones="all")
    doc["faults"] = [{"kind": "nan", "start": "2018-01-08T10:00:00Z", "duration_h": 1.0,
                      "zone": "2"},
                     {"kind": "solver", "start": "2018-01-08T12:00:00Z"}]
    exp = parse_experiment(doc, source="x.toml")
    assert [f.zone for f in exp.faults] == ["2", None]
    doc["faults"][1]["zone"] = "2"
    with pytest.raises(ConfigError, match=r"x\.toml: faults\[1\]\.zone: a 'solver' fault fails "
                                          r"the building's one LP"):
        parse_experiment(doc, source="x.toml")


@pytest.fixture(scope="module")
def sb55(shared: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    """FZK-Haus (SB55): the experiment (mpc, 4 h from 05:00 UTC, 1 h warm-up) and its
    BuildingSetup (spaces '0'-'3')."""
    from semantic_mpc.loop.orchestrate import prepare_setups

    period = {"start": START.isoformat(), "end": END.isoformat(), "dt": 300, "warmup_h": 1}
    exp = _sb55(shared, periods={"w": period}, controllers={"mpc": {}})
    exp = dataclasses.replace(exp, period=exp.periods["w"], periods={})
    building = next(iter(prepare_setups(exp, tmp_path_factory.mktemp("graph")).values()))
    assert building.labels == ("0", "1", "2", "3")
    return exp, building


def _run(exp: Any, building: Any, out: Path, **kw: Any) -> Any:
    from semantic_mpc.loop.building_loop import run_building_loop

    return run_building_loop(building=building, controller=exp.controllers[0], plant=exp.plant,
                             timeseries=f"duckdb:{out / 'ts.duckdb'}", start=exp.period.start,
                             end=exp.period.end, out=out, warmup=exp.period.warmup,
                             source=exp.building, data_dir=EXAMPLES, **kw)


def test_unknown_fault_zone_is_named_at_run_start(sb55: tuple[Any, Any], tmp_path: Path) -> None:
    from semantic_mpc.loop.orchestrate import check_fault_zones

    exp, building = sb55
    exp = dataclasses.replace(exp, faults=_faults(
        {"kind": "nan", "start": "2018-01-08T06:00:00Z", "zone": "Wohnen"}))
    with pytest.raises(ConfigError, match=r"faults\[0\]\.zone: 'Wohnen' is not a zone of the "
                                          r"building; its zones are '0', '1', '2', '3'"):
        check_fault_zones(exp, {("effective", None): building})
    with pytest.raises(ConfigError, match=r"faults\[0\]\.zone: 'Wohnen' is not a zone"):
        _run(exp, building, tmp_path / "r", faults=exp.faults)
    assert not (tmp_path / "r" / "ts.duckdb").exists()  # refused before the store was opened
    check_fault_zones(dataclasses.replace(exp, faults=_faults(
        {"kind": "nan", "start": "2018-01-08T06:00:00Z", "zone": building.zones[2].zone})),
        {("effective", None): building})  # the zone's IRI names it as well


@pytest.mark.energyplus
def test_one_rooms_sensor_fails(sb55: tuple[Any, Any], tmp_path: Path) -> None:
    """Zone '2' reads NaN for 1 h, then reports nothing for 30 min, then sticks: only zone '2'
    counts sensor-fault steps, the store has no point of its for the NaN and gap steps, and a
    run stopped inside the stuck stretch and resumed gives the uninterrupted run's trace."""
    pytest.importorskip("pyenergyplus")
    from semantic_mpc.loop.report import load_trace
    from semantic_mpc.timeseries import open_timeseries_store

    exp, building = sb55
    faults = _faults(
        {"kind": "nan", "start": "2018-01-08T06:00:00Z", "duration_h": 1.0, "zone": "2"},
        {"kind": "gap", "start": "2018-01-08T07:15:00Z", "duration_h": 0.5, "zone": "2"},
        {"kind": "stuck", "start": "2018-01-08T08:00:00Z", "duration_h": 0.75, "zone": "2"})
    full = _run(exp, building, tmp_path / "a", faults=faults)
    assert full.success and full.steps == 48, full.message
    k = {lab: z.sensor_fault_steps for lab, z in full.zones.items()}
    assert k["2"] >= 18 and k["0"] == k["1"] == k["3"] == 0, k
    assert full.kpis.sensor_fault_steps == k["2"]
    assert f"{k['2']} sensor-fault steps" in full.message
    doc = json.loads(Path(full.kpi_path).read_text(encoding="utf-8"))
    assert doc["zones"]["2"]["sensor_fault_steps"] == k["2"]
    with open_timeseries_store(f"duckdb:{tmp_path / 'a' / 'ts.duckdb'}") as store:
        t2 = store.read("2.TR21", START, END).index
        t0 = store.read("0.TR21", START, END).index
    assert len(t0) == 48
    gone = pd.date_range("2018-01-08T06:00:00Z", "2018-01-08T07:00:00Z", freq="5min",
                         inclusive="left").append(
        pd.date_range("2018-01-08T07:15:00Z", "2018-01-08T07:45:00Z", freq="5min",
                      inclusive="left"))
    assert len(t2) == 48 - 18 and not t2.isin(gone).any()
    # resume inside the stuck stretch (step 40 = 08:20): the same trace as the full run
    part = _run(exp, building, tmp_path / "b", faults=faults, max_steps=40)
    assert part.status == "partial" and part.steps == 40
    again = _run(exp, building, tmp_path / "b", faults=faults)
    assert again.success and again.resumed_from == 40 and again.steps == 48, again.message
    for i, lab in enumerate(building.labels):
        sub = f"zones/{i}-{lab}"
        a, b = load_trace(tmp_path / "a" / sub), load_trace(tmp_path / "b" / sub)
        np.testing.assert_array_equal(a["t_zone"].to_numpy(), b["t_zone"].to_numpy())
        np.testing.assert_array_equal(a["p_el"].to_numpy(), b["p_el"].to_numpy())
    assert again.zones["2"].sensor_fault_steps == k["2"]
    with pytest.raises(LoopError, match="another configuration"):  # other faults: refused
        _run(exp, building, tmp_path / "b", faults=faults[:2])


@pytest.mark.energyplus
def test_a_building_solver_outage_falls_back_in_every_zone(sb55: tuple[Any, Any],
                                                           tmp_path: Path) -> None:
    """30 min without a solution of the building LP: the run completes, 6 solver failures in
    the building and in every zone, each zone on its own fallback chain for those 6 steps."""
    pytest.importorskip("pyenergyplus")
    from semantic_mpc.loop.report import load_trace

    exp, building = sb55
    res = _run(exp, building, tmp_path / "s", faults=_faults(
        {"kind": "solver", "start": "2018-01-08T06:00:00Z", "duration_h": 0.5}))
    assert res.success and res.steps == 48, res.message
    assert res.kpis.solver_failures == 6
    assert all(z.solver_failures == 6 and z.fallback_steps == 6 for z in res.zones.values())
    assert res.kpis.fallback_steps == 24 and res.kpis.sensor_fault_steps == 0
    assert "6 solver failures, 24 fallback steps" in res.message
    tr = load_trace(tmp_path / "s" / "zones" / "2-2")
    down = (tr.index >= "2018-01-08T06:00:00Z") & (tr.index < "2018-01-08T06:30:00Z")
    assert tr["solver_failed"].to_numpy()[down].all() and not tr["solver_failed"][~down].any()
    assert tr["fallback"].to_numpy()[down].all()
