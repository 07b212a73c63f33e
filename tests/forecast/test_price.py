"""Prices: day-ahead CSV (EUR/MWh -> EUR/kWh, held), .mat files, time-of-use tariffs."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.io import savemat

import semantic_mpc.forecast.price as price_module
from semantic_mpc.errors import ForecastError
from semantic_mpc.forecast.price import read_price_csv, read_price_mat, tariff_prices


def test_csv_july(july_prices: Path) -> None:
    hp = read_price_csv(july_prices)
    src = pd.read_csv(july_prices)
    assert len(hp.values) == len(src) == 744
    np.testing.assert_allclose(hp.values, src["price_eur_per_mwh"].to_numpy() / 1000.0,
                               rtol=0, atol=1e-15)
    assert hp.start_ns == pd.Timestamp("2018-06-30T22:00Z").value
    assert hp.values.mean() * 1000 == pytest.approx(49.54, abs=0.01)  # the MANIFEST's mean
    assert read_price_csv(july_prices) is hp  # cached


def test_csv_single_gap_is_held(shared_data: Path, caplog: pytest.LogCaptureFixture,
                                monkeypatch: pytest.MonkeyPatch) -> None:
    """The 2018 file misses 2018-09-30T22:00Z (first DE-LU hour): the hour before is held."""
    caplog.set_level(logging.WARNING, logger="semantic_mpc.forecast.price")
    # files are parsed once per process: start from an empty cache so the warning is logged here
    monkeypatch.setattr(price_module, "_CACHE", {})
    hp = read_price_csv(shared_data / "prices" / "de_dayahead_2018_hourly.csv")
    s = hp.series()
    assert len(s) == 8760
    assert s["2018-09-30T22:00Z"] == s["2018-09-30T21:00Z"]
    assert "missing, holding the previous hour's price" in caplog.text


def _csv(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "p.csv"
    p.write_text(text, encoding="utf-8")
    return p


def test_csv_errors(tmp_path: Path) -> None:
    with pytest.raises(ForecastError, match=r"none\.csv: price file not found"):
        read_price_csv(tmp_path / "none.csv")
    with pytest.raises(ForecastError, match=r"p\.csv: missing column 'price_eur_per_mwh'"):
        read_price_csv(_csv(tmp_path, "utc_timestamp,price\n2018-07-01T00:00:00Z,1\n"))
    with pytest.raises(ForecastError, match=r"p\.csv: line 3: price_eur_per_mwh 'n/a' is not a "
                                            "number"):
        read_price_csv(_csv(tmp_path, "utc_timestamp,price_eur_per_mwh\n"
                                      "2018-07-01T00:00:00Z,1\n2018-07-01T01:00:00Z,n/a\n"))
    with pytest.raises(ForecastError, match=r"p\.csv: line 2: cannot parse utc_timestamp "
                                            "'yesterday'"):
        read_price_csv(_csv(tmp_path, "utc_timestamp,price_eur_per_mwh\nyesterday,1\n"))
    with pytest.raises(ForecastError, match=r"p\.csv: 2 consecutive hours missing from "
                                            r"2018-07-01 01:00:00\+00:00"):
        read_price_csv(_csv(tmp_path, "utc_timestamp,price_eur_per_mwh\n"
                                      "2018-07-01T00:00:00Z,1\n2018-07-01T03:00:00Z,2\n"))
    with pytest.raises(ForecastError, match=r"p\.csv: duplicate hour"):
        read_price_csv(_csv(tmp_path, "utc_timestamp,price_eur_per_mwh\n"
                                      "2018-07-01T00:00:00Z,1\n2018-07-01T00:00:00Z,2\n"))


def test_mat_combitimetable(tmp_path: Path) -> None:
    t = np.arange(48) * 3600.0 + 181 * 86400.0  # from 1 July (day 182) 00:00 UTC
    prices = 30.0 + np.arange(48)
    p = tmp_path / "Electricity_STG.mat"
    savemat(p, {"tab1": np.column_stack([t, prices])})
    hp = read_price_mat(p, year=2018)
    assert hp.start_ns == pd.Timestamp("2018-07-01T00:00Z").value
    np.testing.assert_allclose(hp.values, prices / 1000.0)
    kwh = read_price_mat(p, year=2018, unit="EUR/kWh")
    np.testing.assert_allclose(kwh.values, prices)
    savemat(p, {"a": np.ones((3, 2)), "b": np.ones((3, 2))})
    with pytest.raises(ForecastError, match=r"expected one numeric matrix, found \['a', 'b'\]"):
        read_price_mat(p, year=2018)
    with pytest.raises(ForecastError, match=r"no numeric variable 'c'"):
        read_price_mat(p, year=2018, variable="c")
    with pytest.raises(ForecastError, match=r"unit: expected one of"):
        read_price_mat(p, year=2018, unit="USD")


TOU = {"timezone": "America/Denver", "default": 0.0444, "periods": [
    {"start_hour": 14, "end_hour": 19, "weekdays": [0, 1, 2, 3, 4], "months": [6, 7, 8, 9],
     "price": 0.13814},
    {"start_hour": 9, "end_hour": 14, "weekdays": [0, 1, 2, 3, 4], "price": 0.0842},
]}


def test_tariff_in_local_civil_time() -> None:
    # Monday 2 July 2018, Denver is UTC-6 (MDT): 14:00 local = 20:00Z
    idx = pd.DatetimeIndex(["2018-07-02T19:55Z", "2018-07-02T20:00Z", "2018-07-03T00:55Z",
                            "2018-07-03T01:00Z", "2018-07-02T15:00Z", "2018-07-07T20:00Z"])
    np.testing.assert_allclose(tariff_prices(TOU, idx),
                               [0.0842, 0.13814, 0.13814, 0.0444, 0.0842, 0.0444])
    # January: MST (UTC-7), no summer peak period: 14:00 local = 21:00Z is off-peak
    jan = pd.DatetimeIndex(["2018-01-08T16:00Z", "2018-01-08T21:00Z"])
    np.testing.assert_allclose(tariff_prices(TOU, jan), [0.0842, 0.0444])


def test_tariff_errors() -> None:
    idx = pd.DatetimeIndex(["2018-07-02T12:00Z"])
    with pytest.raises(ForecastError, match=r"tariff.periods\[0\]: missing 'price'"):
        tariff_prices({"periods": [{"start_hour": 0, "end_hour": 1}]}, idx)
    with pytest.raises(ForecastError, match=r"tariff.periods\[0\]: expected 0 <= start_hour"):
        tariff_prices({"periods": [{"start_hour": 5, "end_hour": 2, "price": 1}]}, idx)
    with pytest.raises(ForecastError, match=r"tariff: no period covers .* and no 'default'"):
        tariff_prices({"periods": [{"start_hour": 0, "end_hour": 1, "price": 1}]}, idx)
    with pytest.raises(ForecastError, match=r"tariff.timezone: unknown time zone 'Mars/Base'"):
        tariff_prices({"default": 1.0, "timezone": "Mars/Base"}, idx)


# -- BOPTEST's price scenarios (time: seconds from 1 January, local standard time) ------------
def test_boptest_dynamic_prices_on_the_case_clock(shared_data) -> None:
    from semantic_mpc.forecast.price import is_boptest_price_csv, read_boptest_price_csv
    from semantic_mpc.services.boptest.scenarios import read_prices

    path = shared_data / "boptest_bestest_air" / "electricity_prices_dynamic.csv"
    assert is_boptest_price_csv(path)
    hp = read_boptest_price_csv(path, year=2018, utc_offset_h=-7.0)
    s = hp.series()
    assert s.index[0] == pd.Timestamp("2018-01-01T07:00:00Z")  # midnight, Denver standard
    # the same values as the server's reading of the file, on every 5-min step of July
    grid = np.arange(181 * 86400, 212 * 86400, 300.0)
    utc = pd.Timestamp("2018-01-01T07:00:00Z") + pd.to_timedelta(grid, unit="s")
    ours = s.reindex(utc.floor("h")).to_numpy()
    assert np.array_equal(ours, read_prices(path, grid))
    # an on-peak weekday afternoon of the file: 14:00-18:00 standard time
    assert s[pd.Timestamp("2018-07-03T21:00:00Z")] == 0.13814  # 14:00 MST, file day 183


@pytest.mark.parametrize(("rows", "match"), [
    ("time,PriceElectricPowerDynamic\n0,0.1\n900,0.2\n", "line 3.*within an hour"),
    ("time,PriceElectricPowerDynamic\n0,0.1\n0,0.2\n", "line 3.*does not increase"),
    ("time,PriceElectricPowerDynamic\n0,0.1\n3600,x\n", "line 3.*numbers"),
    ("time,PriceElectricPowerDynamic\n3600,0.1\n", "line 2.*expected 0"),
])
def test_boptest_price_errors_name_file_and_line(tmp_path, rows: str, match: str) -> None:
    from semantic_mpc.errors import ForecastError
    from semantic_mpc.forecast.price import read_boptest_price_csv

    p = tmp_path / "prices.csv"
    p.write_text(rows)
    with pytest.raises(ForecastError, match=rf"prices\.csv: {match}"):
        read_boptest_price_csv(p, year=2018, utc_offset_h=-7.0)
