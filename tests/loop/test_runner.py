"""The closed loop on a small plant with DuckDB: store round trip, SI, resumption, determinism."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.loop.closed_loop import run_closed_loop
from semantic_mpc.loop.experiment import PRESETS, ControllerConfig
from semantic_mpc.loop.orchestrate import comparison
from semantic_mpc.loop.report import load_trace
from semantic_mpc.timeseries import open_timeseries_store
from tests.loop.conftest import SENSORS, TwoNodePlant

START = pd.Timestamp("2018-07-02T00:00:00Z")  # a Monday


def ctrl(kind: str, **over: object) -> ControllerConfig:
    from semantic_mpc.control.options import parse_options

    fam, preset = PRESETS[kind]
    return ControllerConfig(name=kind, kind=kind, family=fam,
                            options=parse_options(fam, {**preset, **over}, where=kind))


def run(setup: ControllerSetup, c: ControllerConfig, out: Path, ts: str, *, days: float = 1.0,
        **kw: object):
    end = START + pd.Timedelta(days=days)
    return run_closed_loop(setup=setup, controller=c,
                           plant=lambda **p: TwoNodePlant(setup, **p), timeseries=ts,
                           start=START, end=end, out=out, **kw)


def test_mpc_day_writes_the_store_and_identifies(loop_setup: ControllerSetup, tmp_path: Path):
    ts = f"duckdb:{tmp_path / 'ts.duckdb'}"
    res = run(loop_setup, ctrl("mpc-paper", solar_input="ghi", capacity_mode="total"),
              tmp_path / "run", ts, days=1.0, checkpoint_every=96)
    assert res.success, res.message
    assert res.steps == 288
    k = res.kpis
    # N_s = 12 h = 144 steps: SI may run at the last 144 steps; rho = 0.1 K on a 2-node plant
    assert k.si_eligible_steps == 144
    assert k.si_count >= 1
    assert k.mpc_solve_p50_ms > 0
    assert np.isfinite(k.rmse_1step_k) and k.rmse_1step_k < 1.0
    tr = load_trace(tmp_path / "run")
    with open_timeseries_store(ts) as store:
        ids = set(store.list_ids())
        assert set(SENSORS.values()) <= ids
        assert {"LR101.UCC", "LR101.UHC", "LR101.URC", "LR101.URAD"} <= ids
        t = store.read(SENSORS["temperature"], START, START + pd.Timedelta(days=1))
        u = store.read("LR101.UCC", START, START + pd.Timedelta(days=1))
    assert len(t) == 288 and len(u) == 288
    # the stored measurement at step k+1 is the trace's measurement at the end of step k
    np.testing.assert_allclose(t.to_numpy()[1:], tr["t_meas"].to_numpy()[:-1], atol=1e-12)
    # purchased power recomputed from the stored commands equals the trace
    cmds = np.column_stack([store_u for store_u in _read_all(ts, tr.index)])
    p = cmds @ np.abs([a.q_max for a in loop_setup.actuators])
    np.testing.assert_allclose(p, tr["p_el"].to_numpy(), rtol=1e-12, atol=1e-9)
    # comfort: the MPC keeps the zone in the band after the first hours
    assert k.tdis_kh < 5.0
    doc = json.loads((tmp_path / "run" / "kpis.json").read_text())
    assert doc["steps"] == 288 and doc["kind"] == "mpc-paper"


def _read_all(ts: str, index: pd.DatetimeIndex) -> list[np.ndarray]:
    with open_timeseries_store(ts) as store:
        return [store.read(i, index[0], index[-1] + pd.Timedelta(minutes=5))
                .reindex(index).to_numpy()
                for i in ("LR101.UCC", "LR101.UHC", "LR101.URC", "LR101.URAD")]


def test_rbc_runs_and_comparison(loop_setup: ControllerSetup, tmp_path: Path):
    r1 = run(loop_setup, ctrl("rbc-setback"), tmp_path / "rbc", "duckdb::memory:", days=0.5)
    assert r1.success, r1.message
    assert r1.kpis.si_count == 0 and np.isnan(r1.kpis.mpc_solve_p50_ms)
    assert r1.kpis.energy_kwh > 0
    r2 = run(loop_setup, ctrl("mpc-1r1c", solar_input="ghi", si_mode="never"), tmp_path / "mpc",
             "duckdb::memory:", days=0.5)
    assert r2.success and r2.kpis.si_count == 0
    c = comparison({"mpc": r2.kpis, "rbc-setback": r1.kpis})
    assert c["cost_vs_rbc_setback"] == pytest.approx(1 - r2.kpis.cost_eur / r1.kpis.cost_eur)
    assert np.isnan(c["tdis_vs_rbc_paper"])


@pytest.mark.parametrize("kind", ["mpc-1r1c", "rbc-setback"])
def test_resume_continues_bit_identically(loop_setup: ControllerSetup, tmp_path: Path,
                                          kind: str):
    """A run stopped mid-way and resumed equals the uninterrupted run bit for bit: the MPC
    (θ, trigger state, warm-start basis, plan) and rbc-setback (PI integrals, optimal-start
    latch) are restored from the checkpoint."""
    c = ctrl(kind, solar_input="ghi", si_mode="event-relative") if kind == "mpc-1r1c" else ctrl(kind)
    full = run(loop_setup, c, tmp_path / "full", f"duckdb:{tmp_path / 'a.duckdb'}", days=1.5,
               checkpoint_every=3)
    part_out = tmp_path / "part"
    ts = f"duckdb:{tmp_path / 'b.duckdb'}"
    # stop at a checkpoint at 07:45 local time on the first day: inside the optimal start's
    # warm-up (a killed run resumes from its last checkpoint)
    first = run(loop_setup, c, part_out, ts, days=1.5, checkpoint_every=3, max_steps=69)
    assert first.status == "partial" and first.steps == 69
    if kind == "rbc-setback":  # the checkpoint holds the latched warm-up
        ck = json.loads((part_out / "checkpoint.json").read_text(encoding="utf-8"))
        assert ck["agent"]["rbc"]["warmup"] is True
    second = run(loop_setup, c, part_out, ts, days=1.5, checkpoint_every=3)
    assert second.success and second.resumed_from == 69 and second.steps == 432
    a, b = load_trace(tmp_path / "full"), load_trace(part_out)
    for col in ("t_zone", "t_meas", "p_el", "q_heat", "q_cool", "r_w", "c_z", "alpha", "si",
                "rmse", "pred_1", "pred_nc", "threshold"):
        np.testing.assert_array_equal(a[col].to_numpy(), b[col].to_numpy(), err_msg=col)
    assert second.kpis.cost_eur == full.kpis.cost_eur
    assert second.kpis.si_count == full.kpis.si_count
    if kind == "mpc-1r1c":
        assert full.kpis.si_count >= 1 and b["si"].to_numpy()[69:].any()


def test_deterministic_for_a_seed_with_sensor_noise(loop_setup: ControllerSetup,
                                                    tmp_path: Path):
    c = ctrl("mpc-1r1c", solar_input="ghi")
    r = [run(loop_setup, c, tmp_path / f"r{i}", "duckdb::memory:", days=0.75, seed=s,
             sensor_noise=0.05) for i, s in enumerate((7, 7, 8))]
    t = [load_trace(tmp_path / f"r{i}") for i in range(3)]
    np.testing.assert_array_equal(t[0]["t_meas"].to_numpy(), t[1]["t_meas"].to_numpy())
    np.testing.assert_array_equal(t[0]["p_el"].to_numpy(), t[1]["p_el"].to_numpy())
    assert r[0].kpis.cost_eur == r[1].kpis.cost_eur
    assert not np.array_equal(t[0]["t_meas"].to_numpy(), t[2]["t_meas"].to_numpy())
    # the noise is on the measurement only: measured minus true has the requested spread
    d = (t[0]["t_meas"] - t[0]["t_zone"]).to_numpy()
    assert 0.03 < d.std() < 0.07


def test_checkpoint_of_another_configuration_is_refused(loop_setup: ControllerSetup,
                                                        tmp_path: Path):
    from semantic_mpc.errors import LoopError

    c = ctrl("mpc-1r1c", solar_input="ghi", si_mode="never")
    run(loop_setup, c, tmp_path / "r", f"duckdb:{tmp_path / 'x.duckdb'}", days=0.5,
        max_steps=60, checkpoint_every=24)
    with pytest.raises(LoopError, match="checkpoint belongs to another configuration"):
        run(loop_setup, ctrl("mpc-1r1c", solar_input="ghi", si_mode="never", back_off=0.3), tmp_path / "r",
            f"duckdb:{tmp_path / 'x.duckdb'}", days=0.5)


def test_warm_up_under_the_baseline_is_not_stored_or_scored(loop_setup: ControllerSetup,
                                                           tmp_path: Path):
    ts = f"duckdb:{tmp_path / 'w.duckdb'}"
    res = run(loop_setup, ctrl("mpc-1r1c", solar_input="ghi", si_mode="never"), tmp_path / "w", ts, days=0.25,
              warmup=6 * 3600.0)
    assert res.success and res.steps == 72
    with open_timeseries_store(ts) as store:
        t = store.read(SENSORS["temperature"])
    assert t.index[0] == START and len(t) == 72  # nothing before start
    # the zone starts from the warmed-up state, not from the plant's initial 24.0 degC
    assert abs(t.iloc[0] - 24.0) > 0.01


def test_rerun_of_a_complete_run_only_recomputes_kpis(loop_setup: ControllerSetup,
                                                      tmp_path: Path):
    c = ctrl("rbc-paper")
    ts = f"duckdb:{tmp_path / 'c.duckdb'}"
    first = run(loop_setup, c, tmp_path / "c", ts, days=0.25)
    again = run(loop_setup, c, tmp_path / "c", ts, days=0.25)
    assert again.status == "done" and again.resumed_from == again.steps == 72
    assert again.kpis.cost_eur == first.kpis.cost_eur
    assert again.kpis.wall_s == first.kpis.wall_s  # the original run's wall time


def test_noisy_forecasts_are_seeded_and_reach_only_the_mpc(loop_setup: ControllerSetup,
                                                            tmp_path: Path):
    base = ctrl("mpc-1r1c", solar_input="ghi", si_mode="never")
    noisy = ctrl("mpc-1r1c", solar_input="ghi", si_mode="never", forecast_mode="noisy")
    r0 = run(loop_setup, base, tmp_path / "p", "duckdb::memory:", days=0.5)
    r1 = run(loop_setup, noisy, tmp_path / "n1", "duckdb::memory:", days=0.5, seed=4)
    r2 = run(loop_setup, noisy, tmp_path / "n2", "duckdb::memory:", days=0.5, seed=4)
    t0, t1, t2 = (load_trace(tmp_path / d) for d in ("p", "n1", "n2"))
    np.testing.assert_array_equal(t1["p_el"].to_numpy(), t2["p_el"].to_numpy())
    assert not np.array_equal(t0["p_el"].to_numpy(), t1["p_el"].to_numpy())
    # the trace's weather is the actual one (what the plant saw), not the forecast
    np.testing.assert_array_equal(t0["t_amb"].to_numpy(), t1["t_amb"].to_numpy())
    assert r1.kpis.cost_eur == r2.kpis.cost_eur and r0.success
