"""The forecast grid cached on disk: a new process loads the grid an earlier one computed, bit
for bit; a changed source file is a new grid; ``SEMANTIC_MPC_CACHE_DIR=off`` disables it."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from semantic_mpc.forecast import service
from semantic_mpc.forecast.service import clear_cache, forecast
from tests.loop.conftest import make_setup

pytestmark = pytest.mark.shared

T0 = pd.Timestamp("2018-07-02T10:00:00Z")


def test_a_new_process_loads_the_grid_bit_for_bit(shared_data, tmp_path, monkeypatch):
    monkeypatch.setenv("SEMANTIC_MPC_CACHE_DIR", str(tmp_path / "cache"))
    epw = tmp_path / "w.epw"
    shutil.copy(shared_data / "weather" / "DEU_Stuttgart.107380_IWEC.epw", epw)
    setup = make_setup(shared_data, forecasts={
        "weather": str(epw), "price": str(shared_data / "prices" / "de_dayahead_2018_hourly.csv"),
        "occupancy": "din16798-office"})
    clear_cache()
    built = forecast(setup, T0, 8 * 3600)
    files = list((tmp_path / "cache" / "forecasts").glob("*.npz"))
    assert len(files) == 1
    clear_cache()  # a new process: nothing in memory

    def no_build(*a, **k):
        raise AssertionError("the grid was computed again")

    monkeypatch.setattr(service, "_build", no_build)
    loaded = forecast(setup, T0, 8 * 3600)
    pd.testing.assert_frame_equal(loaded, built, check_exact=True)
    later = forecast(setup, T0 + pd.Timedelta(days=30), 3600)  # the same year's grid
    assert len(later) == 12
    monkeypatch.undo()
    monkeypatch.setenv("SEMANTIC_MPC_CACHE_DIR", str(tmp_path / "cache"))
    # a changed source is a new grid
    text = epw.read_text(encoding="latin-1").splitlines(keepends=True)
    head, rest = text[:8], text[8:]
    row = rest[4000].split(",")
    row[6] = f"{float(row[6]) + 1.0:.1f}"  # dry-bulb temperature of one hour
    rest[4000] = ",".join(row)
    epw.write_text("".join(head + rest), encoding="latin-1")
    clear_cache()
    forecast(setup, T0, 8 * 3600)
    assert len(list((tmp_path / "cache" / "forecasts").glob("*.npz"))) == 2
    clear_cache()


def test_off_disables_the_cache(shared_data, tmp_path: Path, monkeypatch):
    monkeypatch.setenv("SEMANTIC_MPC_CACHE_DIR", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    clear_cache()
    forecast(make_setup(shared_data), T0, 3600)
    clear_cache()
    assert not (tmp_path / "xdg").exists()
