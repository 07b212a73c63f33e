"""Faults a running loop meets (issue 17): each injected fault is detected and counted, the run
finishes, and the zone stays within the band +-2 K; a solver outage hands over to the RBC."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import ConfigError
from semantic_mpc.loop.faults import parse_faults
from semantic_mpc.loop.report import load_trace
from tests.loop.test_runner import START, ctrl, run


def _faults(*specs: dict) -> tuple:
    return parse_faults(list(specs), source="t.toml")


def _violation(trace: pd.DataFrame) -> float:
    t = trace["t_zone"].to_numpy(float)
    lo, hi = trace["t_lower"].to_numpy(float), trace["t_upper"].to_numpy(float)
    return float(np.max(np.maximum(np.maximum(lo - t, t - hi), 0.0)))


@pytest.fixture
def baseline(loop_setup: ControllerSetup, tmp_path: Path):
    c = ctrl("mpc-1r1c", solar_input="ghi")
    res = run(loop_setup, c, tmp_path / "base", "duckdb::memory:", days=2.0)
    assert res.success and res.kpis.sensor_fault_steps == 0 and res.kpis.fallback_steps == 0
    return c, res


@pytest.mark.parametrize("spec, kind, min_steps", [
    ({"kind": "nan", "start": "2018-07-02T11:00:00Z", "duration_h": 0.25}, "missing", 3),
    ({"kind": "gap", "start": "2018-07-02T12:00:00Z", "duration_h": 1.0}, "missing", 12),
    ({"kind": "stuck", "start": "2018-07-02T09:00:00Z", "duration_h": 6.0}, "stuck", 30),
    ({"kind": "spike", "start": "2018-07-02T13:00:00Z", "value": 10.0}, "spike", 1),
])
def test_sensor_faults_are_detected_counted_and_ridden_out(
        loop_setup: ControllerSetup, tmp_path: Path, baseline, spec, kind, min_steps, caplog):
    c, base = baseline
    res = run(loop_setup, c, tmp_path / "f", f"duckdb:{tmp_path / 'f.duckdb'}", days=2.0,
              faults=_faults(spec))
    assert res.success and res.steps == 576, res.message
    k = res.kpis
    assert k.sensor_fault_steps >= min_steps, k
    assert "sensor-fault steps" in res.message  # the summary line says so
    assert loop_setup.sensors["temperature"] in caplog.text and kind in caplog.text
    tr = load_trace(tmp_path / "f")
    assert _violation(tr) <= 2.0
    assert k.tdis_kh <= base.kpis.tdis_kh + 1.0
    if spec["kind"] == "gap":  # no point in the store for the gap's steps
        from semantic_mpc.timeseries import open_timeseries_store

        with open_timeseries_store(f"duckdb:{tmp_path / 'f.duckdb'}") as store:
            s = store.read(loop_setup.sensors["temperature"], START, START + pd.Timedelta(days=2))
        assert len(s) == 576 - 12


def test_a_solver_outage_hands_over_to_the_rbc(loop_setup: ControllerSetup, tmp_path: Path,
                                               baseline):
    c, base = baseline
    res = run(loop_setup, c, tmp_path / "s", "duckdb::memory:", days=2.0,
              faults=_faults({"kind": "solver", "start": "2018-07-02T10:00:00Z",
                              "duration_h": 2.0}))
    assert res.success, res.message
    k = res.kpis
    assert k.solver_failures == 24 and k.fallback_steps == 24
    assert "24 solver failures" in res.message
    tr = load_trace(tmp_path / "s")
    assert tr["fallback"].sum() == 24
    assert abs(k.tdis_kh - base.kpis.tdis_kh) <= 1.0


@pytest.mark.parametrize("spec, match", [
    ({"kind": "melt", "start": "2018-07-02T10:00:00Z"}, r"t\.toml: faults\[0\]\.kind: expected"),
    ({"kind": "nan"}, r"faults\[0\]\.start: expected an ISO 8601"),
    ({"kind": "nan", "start": "2018-07-02T10:00"}, r"faults\[0\]\.start: .* has no time zone"),
    ({"kind": "nan", "start": "2018-07-02T10:00Z", "duration_h": -1},
     r"faults\[0\]\.duration_h: expected hours > 0"),
    ({"kind": "nan", "start": "2018-07-02T10:00Z", "sensor": "co2"},
     r"faults\[0\]\.sensor: only the zone temperature"),
    ({"kind": "nan", "start": "2018-07-02T10:00Z", "when": 1}, r"faults\[0\]\.when: unknown key"),
])
def test_bad_fault_specs_name_the_key(spec, match):
    with pytest.raises(ConfigError, match=match):
        _faults(spec)


def test_worker_processes_log_lines_reach_the_parent(shared_data: Path, tmp_path: Path, caplog):
    """Runs in parallel worker processes: their warnings (here the sensor guard's, naming the
    sensor ID) are handled by the parent's logging, as a terminal shows them."""
    import logging

    from semantic_mpc.loop.experiment import parse_experiment
    from semantic_mpc.loop.orchestrate import run_experiment
    from semantic_mpc.loop.presets import EXAMPLES_DIR

    weather = str(shared_data / "weather" / "DEU_Stuttgart.107380_IWEC.epw")
    data = {
        "name": "log relay", "workers": 2,
        "building": {"generate": {"case": "600", "site": "stuttgart"},
                     "spec": "bestest600/spec.toml", "zone": "BESTEST_case600"},
        "period": {"start": "2018-07-02T00:00:00Z", "end": "2018-07-02T12:00:00Z", "dt": 300},
        "plant": {"kind": "rc", "weather": weather, "case": "600", "site": "stuttgart"},
        "forecasts": {"weather": weather,
                      "price": str(shared_data / "prices" / "de_dayahead_2018_hourly.csv")},
        "faults": [{"kind": "nan", "start": "2018-07-02T06:00:00Z", "duration_h": 0.5}],
        "controllers": {"mpc": {}, "rbc-setback": {}},
    }
    exp = parse_experiment(data, source="t.toml", base=EXAMPLES_DIR)
    with caplog.at_level(logging.WARNING):
        res = run_experiment(exp, tmp_path / "out", workers=2, report=False)
    assert res.success, res.message
    relayed = [r for r in caplog.records if r.name == "semantic_mpc.control.sensor"
               and "LR101.TR21" in r.getMessage() and "missing" in r.getMessage()]
    assert len(relayed) >= 2  # one from each controller's worker process


def test_single_zone_fault_may_name_its_zone_and_no_other(loop_setup: ControllerSetup,
                                                          tmp_path: Path):
    """A fault naming the run's zone (IRI or its last segment) is the fault without ``zone``,
    step for step; one naming another zone is refused before the run, naming both."""
    c = ctrl("mpc-1r1c", solar_input="ghi")
    spec = {"kind": "nan", "start": "2018-07-02T06:00:00Z", "duration_h": 0.5}
    local = loop_setup.zone.rsplit("#", 1)[-1].rsplit("/", 1)[-1]
    a = run(loop_setup, c, tmp_path / "a", "duckdb::memory:", days=0.5, faults=_faults(spec))
    b = run(loop_setup, c, tmp_path / "b", "duckdb::memory:", days=0.5,
            faults=_faults({**spec, "zone": local}))
    assert a.success and b.success and a.kpis.sensor_fault_steps == 6
    ta, tb = load_trace(tmp_path / "a"), load_trace(tmp_path / "b")
    np.testing.assert_array_equal(ta["t_zone"].to_numpy(), tb["t_zone"].to_numpy())
    np.testing.assert_array_equal(ta["p_el"].to_numpy(), tb["p_el"].to_numpy())
    with pytest.raises(ConfigError, match=rf"faults\[0\]\.zone: 'Kueche' is not the run's zone "
                                          rf".*\({loop_setup.zone}\)"):
        run(loop_setup, c, tmp_path / "c", "duckdb::memory:", days=0.5,
            faults=_faults({**spec, "zone": "Kueche"}))


def test_a_run_resumed_inside_a_stuck_fault_holds_the_faults_reading(
        loop_setup: ControllerSetup, tmp_path: Path):
    """The checkpoint keeps the reading a ``stuck`` fault holds: a run stopped and resumed in
    the middle of the fault repeats the reading from the fault's start, as the uninterrupted
    run does, not the reading at the resume."""
    c = ctrl("rbc-setback")
    faults = _faults({"kind": "stuck", "start": "2018-07-02T09:00:00Z", "duration_h": 3.0})
    full = run(loop_setup, c, tmp_path / "a", f"duckdb:{tmp_path / 'a.duckdb'}", days=0.6,
               faults=faults)
    part = run(loop_setup, c, tmp_path / "b", f"duckdb:{tmp_path / 'b.duckdb'}", days=0.6,
               faults=faults, max_steps=120)  # 10:00, inside the fault
    assert part.status == "partial" and part.steps == 120
    again = run(loop_setup, c, tmp_path / "b", f"duckdb:{tmp_path / 'b.duckdb'}", days=0.6,
                faults=faults)
    assert again.success and again.resumed_from == 120
    a, b = load_trace(tmp_path / "a"), load_trace(tmp_path / "b")
    np.testing.assert_array_equal(a["t_zone"].to_numpy(), b["t_zone"].to_numpy())
    np.testing.assert_array_equal(a["p_el"].to_numpy(), b["p_el"].to_numpy())
    clean = run(loop_setup, c, tmp_path / "c", "duckdb::memory:", days=0.6)
    assert clean.success  # the fault changes the run: the held reading matters
    assert not np.array_equal(a["p_el"].to_numpy(), load_trace(tmp_path / "c")["p_el"].to_numpy())
    assert full.kpis.cost_eur == again.kpis.cost_eur
