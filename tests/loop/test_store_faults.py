"""The time-series store going away mid-run (issue 17): a real influxd killed and restarted
after 30 s loses and doubles nothing; one gone for good stops the run cleanly with its
checkpoint, and the resumed run equals an uninterrupted one."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.loop.report import load_trace
from tests.conftest import require
from tests.loop.test_runner import START, ctrl, run

pytestmark = [pytest.mark.influxdb, pytest.mark.slow]

DAYS = 3.0
STEPS = 864


@pytest.fixture
def influxd(tmp_path: Path):
    from semantic_mpc.timeseries.influxd import TemporaryInfluxd, find_influxd

    require(find_influxd(), "influxd not found on PATH (Debian: apt-get install influxdb)")
    with TemporaryInfluxd(directory=tmp_path / "influxd") as server:
        yield server


def _counts(url: str, setup: ControllerSetup) -> dict[str, int]:
    from semantic_mpc.timeseries import open_timeseries_store

    with open_timeseries_store(url) as store:
        return {i: len(store.read(i, START, START + pd.Timedelta(days=DAYS)))
                for i in store.list_ids()}


def test_an_influxdb_restart_after_30_s_loses_and_doubles_nothing(
        loop_setup: ControllerSetup, tmp_path: Path, influxd):
    url = influxd.url("outage")
    back = threading.Event()

    def restart_later() -> None:
        time.sleep(30.0)
        influxd.start()
        back.set()

    killed = []

    def progress(name: str, k: int, n: int) -> None:
        if k >= 192 and not killed:  # before the first flush at step 288
            influxd.stop()
            killed.append(k)
            threading.Thread(target=restart_later, daemon=True).start()

    res = run(loop_setup, ctrl("rbc-setback"), tmp_path / "run", url, days=DAYS,
              progress=progress)
    assert killed and back.is_set()
    assert res.success and res.steps == STEPS, res.message
    counts = _counts(url, loop_setup)
    # temperature, set-points, occupancy and four commands: one point per step each
    assert len(counts) >= 5 and set(counts.values()) == {STEPS}, counts


def test_a_store_gone_for_good_stops_cleanly_and_the_resume_equals_an_uninterrupted_run(
        loop_setup: ControllerSetup, tmp_path: Path, influxd):
    c = ctrl("mpc-1r1c", solar_input="ghi")
    whole = run(loop_setup, c, tmp_path / "whole", f"duckdb:{tmp_path / 'w.duckdb'}",
                days=DAYS, checkpoint_every=96)
    url = influxd.url("gone")
    killed = []

    def progress(name: str, k: int, n: int) -> None:
        if k >= 300 and not killed:
            influxd.stop()
            killed.append(k)

    stopped = run(loop_setup, c, tmp_path / "run", url, days=DAYS, checkpoint_every=96,
                  progress=progress, store_outage_limit=3.0)
    assert stopped.status == "stopped" and not stopped.success
    assert "unreachable" in stopped.message and "--resume" in stopped.message
    # the store went away right after the checkpoint at killed[0]: the last consistent one
    assert f"the last checkpoint is at step {killed[0]}" in stopped.message
    influxd.start()
    resumed = run(loop_setup, c, tmp_path / "run", url, days=DAYS, checkpoint_every=96)
    assert resumed.success and resumed.resumed_from == killed[0] and resumed.steps == STEPS
    assert resumed.kpis.cost_eur == whole.kpis.cost_eur
    a, b = load_trace(tmp_path / "whole"), load_trace(tmp_path / "run")
    for col in ("t_zone", "p_el", "r_w", "si", "rmse"):
        np.testing.assert_array_equal(a[col].to_numpy(), b[col].to_numpy(), err_msg=col)
    assert set(_counts(url, loop_setup).values()) == {STEPS}
