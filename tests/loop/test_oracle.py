"""``mpc-oracle`` in closed loop on the reference RC plant: the plant's own model, state and
disturbances give a zone kept in the band at no more than the rule-based baseline's cost; a
plant without a model is refused by name."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.controller import make_controller
from semantic_mpc.control.options import parse_options
from semantic_mpc.control.oracle import OracleController, OracleOptions, parse_oracle
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import ConfigError
from semantic_mpc.loop.closed_loop import run_closed_loop
from semantic_mpc.loop.experiment import PRESETS, ControllerConfig, PlantConfig
from semantic_mpc.loop.kpi import oracle_shares
from semantic_mpc.loop.report import load_trace

START = pd.Timestamp("2018-07-02T00:00:00Z")  # a Monday: occupied hours in the band 21-27


def ctrl(kind: str, **over: object) -> ControllerConfig:
    fam, preset = PRESETS[kind]
    return ControllerConfig(name=kind, kind=kind, family=fam,
                            options=parse_options(fam, {**preset, **over}, where=kind))


def plant(shared_data: Path, kind: str = "rc") -> PlantConfig:
    return PlantConfig(kind=kind, options={
        "weather": shared_data / "weather" / "DEU_Stuttgart.107380_IWEC.epw", "case": "600",
        "site": "stuttgart", "internal_gains": "actuated"})


def run(setup: ControllerSetup, c: ControllerConfig, p: PlantConfig, out: Path, *,
        days: float = 1.0, **kw: object):
    return run_closed_loop(setup=setup, controller=c, plant=p, timeseries="duckdb::memory:",
                           start=START, end=START + pd.Timedelta(days=days), out=out, **kw)


@pytest.fixture
def day_runs(loop_setup: ControllerSetup, shared_data: Path, tmp_path: Path):
    out = tmp_path
    setup = loop_setup  # N_c = 4 h (the graph's is 8 h): a short test
    p = plant(shared_data)
    oracle = run(setup, ctrl("mpc-oracle"), p, out / "oracle", checkpoint_every=96)
    base = run(setup, ctrl("rbc-setback"), p, out / "base")
    return oracle, base, out


def test_oracle_keeps_the_band_for_no_more_than_the_baseline(day_runs):
    oracle, base, out = day_runs
    assert oracle.success, oracle.message
    assert base.success, base.message
    ko, kb = oracle.kpis, base.kpis
    assert ko.steps == 288 and ko.solver_failures == 0 and ko.fallback_steps == 0
    # the plant's own model: riding the band edge costs no discomfort (solver tolerance)
    assert ko.tdis_kh < 1e-3 and ko.max_violation_k < 1e-4
    assert ko.cost_eur <= kb.cost_eur
    tr = load_trace(out / "oracle")
    # the one-step prediction is the plant's next air temperature (the model is exact)
    np.testing.assert_allclose(tr["pred_1"].to_numpy(), tr["t_zone"].to_numpy(), atol=1e-6)
    shares = oracle_shares({"rbc-setback": kb, "mpc-oracle": ko}, baseline="rbc-setback")
    assert shares is not None and shares["mpc-oracle"] == pytest.approx(1.0)


def test_oracle_needs_a_plant_with_a_model(loop_setup: ControllerSetup, shared_data: Path,
                                           tmp_path: Path):
    pytest.importorskip("pyenergyplus")
    with pytest.raises(ConfigError, match=r"controller 'mpc-oracle' \(mpc-oracle\) needs the "
                                          r"plant's own linear model and state, but plant kind "
                                          r"'energyplus' cannot give them"):
        run(loop_setup, ctrl("mpc-oracle"), plant(shared_data, "energyplus"), tmp_path / "ep",
            days=0.25)
    # outside the loop (no plant attached): named, not a crash
    c = make_controller("oracle", loop_setup, options=OracleOptions())
    assert isinstance(c, OracleController)
    with pytest.raises(ConfigError, match="mpc-oracle: no plant attached"):
        c.step(k=0, time=START, t_zone=22.0)


def test_oracle_options():
    assert parse_oracle({}, "x") == OracleOptions(back_off=0.0, horizon_h=None)
    o = parse_oracle({"back_off": 1, "horizon_h": 4}, "x")
    assert o == OracleOptions(back_off=1.0, horizon_h=4.0)
    with pytest.raises(ConfigError, match=r"x\.nope: unknown option for an oracle controller"):
        parse_oracle({"nope": 1}, "x")
    with pytest.raises(ConfigError, match=r"x\.horizon_h: expected a finite number > 0"):
        parse_oracle({"horizon_h": 0}, "x")
    with pytest.raises(ConfigError, match=r"x\.back_off: expected a finite number >= 0"):
        parse_oracle({"back_off": -1}, "x")
    assert PRESETS["mpc-oracle"] == ("oracle", {})
