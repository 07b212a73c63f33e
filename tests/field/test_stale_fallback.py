"""The closed loop over BACnet when reads go stale (issue 14): the loop's rule-based controller
takes over beyond the plant's staleness limit and writes its commands to the device; the MPC
takes over again at the first good read. Every point the device serves reaches the store
under its timeseries ID."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.control.options import parse_options
from semantic_mpc.loop.closed_loop import run_closed_loop
from semantic_mpc.loop.experiment import ControllerConfig
from semantic_mpc.loop.report import load_trace
from semantic_mpc.plant.bacnet import BACnetPlant
from semantic_mpc.timeseries import open_timeseries_store
from tests.field.conftest import START, DroppingProxy, rc_plant, thread_device

pytestmark = pytest.mark.shared

N = 48  # 4 h of 5 min steps
DROP = range(20, 30)  # device steps whose reads are dropped


class StepDroppingProxy(DroppingProxy):
    """Drops the reads while the device's step count is in DROP."""

    def __init__(self, device_port: int, device: Any) -> None:
        self.dev = device
        super().__init__(device_port)

    @property  # type: ignore[override]
    def drop_reads(self) -> bool:
        return self.dev.k in DROP

    @drop_reads.setter
    def drop_reads(self, value: bool) -> None:
        pass


def test_stale_reads_hand_the_loop_to_its_rbc_and_back(shared_data, setup, tmp_path):
    mpc = ControllerConfig(name="mpc", kind="mpc", family="mpc",
                           options=parse_options("mpc", {}, where="test"))
    ts = f"duckdb:{tmp_path / 'ts.duckdb'}"
    written: list[tuple[int, list[float]]] = []
    with thread_device(rc_plant(shared_data, hours=6), setup) as dev:
        dev.on_step = lambda k: written.append((k, dev._commands()))
        proxy = StepDroppingProxy(int(dev.address.rsplit(":", 1)[1]), dev)
        try:
            def factory(*, start, end, dt):
                return BACnetPlant(address=f"127.0.0.1:{proxy.port}", setup=setup,
                                   start=start, end=end, dt=dt, timeout_s=0.5,
                                   staleness_s=900.0)

            res = run_closed_loop(setup=setup, controller=mpc, plant=factory, timeseries=ts,
                                  start=START, end=START + pd.Timedelta(seconds=N * 300),
                                  out=tmp_path / "run")
        finally:
            proxy.close()
    assert res.success, res.message
    assert proxy.dropped >= len(DROP)
    tr = load_trace(tmp_path / "run")
    fb = tr["fallback"].to_numpy(bool)
    stale = tr["stale"].to_numpy(bool)
    # the read after device step j is the input of loop step j: reads of steps 20..29 fail;
    # ages 300..900 s use the last good value, beyond 900 s (steps 23..29) the RBC controls
    assert np.flatnonzero(stale).tolist() == list(range(20, 30))
    assert np.flatnonzero(fb).tolist() == list(range(23, 30))
    assert res.kpis is not None and res.kpis.fallback_steps == 7
    # the device received the RBC's commands under the fallback (loop step j -> device j+1):
    # rbc-setback on the estimate from the last good reading (after device step 19)
    from semantic_mpc.control.rbc import RuleBasedController

    got = dict(written)
    rbc = RuleBasedController(setup, mode="setback")
    first = rbc.step(time=tr.index[23], t_zone=float(tr["t_zone"].iloc[18]))
    assert np.allclose(got[24], first, atol=1e-5)
    assert all(len(got[j + 1]) == 4 for j in range(23, 30))
    # after the first good read the MPC steps again (no fallback, a solved plan)
    assert not fb[30:].any() and np.isfinite(tr["solve_ms"].to_numpy()[30:]).all()
    # every point the device serves went to the store under its ID, fresh reads only
    with open_timeseries_store(ts) as store:
        t = store.read("LR101.TR21")
        assert len(t) == N - 10 and t.notna().all()  # no stale value stored
        for name in ("q_hvac", "t_amb", "ghi", "q_int"):
            s = store.read(f"bacnet-599.{name}")
            assert len(s) == N - 10, name
            assert s.notna().all() and math.isfinite(float(s.iloc[0]))
        t_amb = store.read("bacnet-599.t_amb")
        assert float(t_amb.iloc[0]) == pytest.approx(float(tr["t_amb"].iloc[0]), abs=0.5)
        for point in ("LR101.UCC", "LR101.UHC", "LR101.URC", "LR101.URAD"):
            assert len(store.read(point)) == N  # commands of every step
