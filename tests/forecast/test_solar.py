"""Window-plane irradiance ('windows' solar input): pvlib Perez transposition, hour middles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pvlib
import pytest

from semantic_mpc.errors import ForecastError
from semantic_mpc.forecast.service import forecast
from semantic_mpc.forecast.solar import (
    DEFAULT_ALBEDO,
    plane_irradiance,
    solar_position,
    window_disturbance,
)
from semantic_mpc.forecast.weather import hourly_weather, read_epw
from tests.forecast.conftest import SOUTH_WINDOWS, make_setup

LAT, LON, ELEV = 48.68, 9.22, 419.0


def _month(epw: Path, month: int) -> pd.DataFrame:
    h = hourly_weather(read_epw(epw), years=[2018])
    return h[h.index.month == month]


def _pvlib_reference(h: pd.DataFrame, *, azimuth: float, tilt: float) -> np.ndarray:
    """pvlib's own Perez transposition for the plane, on the same hourly inputs."""
    mid = h.index + pd.Timedelta(minutes=30)
    sp = pvlib.solarposition.get_solarposition(mid, LAT, LON, altitude=ELEV)
    am = pvlib.atmosphere.get_relative_airmass(sp["apparent_zenith"])
    poa = pvlib.irradiance.get_total_irradiance(
        tilt, azimuth, sp["apparent_zenith"].to_numpy(), sp["azimuth"].to_numpy(),
        h["dni"].to_numpy(), h["ghi"].to_numpy(), h["dhi"].to_numpy(),
        dni_extra=np.asarray(pvlib.irradiance.get_extra_radiation(mid)),
        airmass=np.asarray(am), albedo=DEFAULT_ALBEDO, model="perez")
    return np.clip(np.nan_to_num(np.asarray(poa["poa_global"], dtype=float)), 0.0, None)


@pytest.mark.parametrize("azimuth, tilt", [(180.0, 90.0), (90.0, 90.0), (200.0, 35.0)])
def test_plane_irradiance_equals_pvlib(stuttgart_epw: Path, azimuth: float, tilt: float) -> None:
    h = _month(stuttgart_epw, 7)
    pos = solar_position(h.index, latitude=LAT, longitude=LON, elevation=ELEV)
    ours = plane_irradiance(ghi=h["ghi"].to_numpy(), dni=h["dni"].to_numpy(),
                            dhi=h["dhi"].to_numpy(), position=pos, azimuth=azimuth, tilt=tilt)
    ref = _pvlib_reference(h, azimuth=azimuth, tilt=tilt)
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-9)
    assert ours.max() > 300


def test_service_windows_mode_is_sum_g_a_i(stuttgart_epw: Path, july_prices: Path) -> None:
    """The service's 'solar' column averages, per hour, to sum_j g_j A_j I_j of pvlib (without
    the glazing's angular weighting); with it, the July total is lower."""
    setup = make_setup(weather=str(stuttgart_epw), price=str(july_prices), solar_input="windows",
                       glazing_angular="none")
    df = forecast(setup, "2018-07-01T00:00Z", 31 * 86400)
    weighted = forecast(make_setup(weather=str(stuttgart_epw), price=str(july_prices),
                                   solar_input="windows"), "2018-07-01T00:00Z", 31 * 86400)
    assert 0.7 < weighted["solar"].sum() / df["solar"].sum() < 0.95
    h = _month(stuttgart_epw, 7).loc[:"2018-07-31T23:00Z"]
    h = h[h.index >= pd.Timestamp("2018-07-01T00:00Z")]
    ref = _pvlib_reference(h, azimuth=180.0, tilt=90.0) * sum(w.g_value * w.area
                                                              for w in SOUTH_WINDOWS)
    np.testing.assert_allclose(df["solar"].resample("1h").mean().to_numpy(), ref,
                               rtol=1e-9, atol=1e-6)


def _clear_noon(epw: Path, month: int) -> tuple[float, float]:
    """(GHI, south-facade irradiance) of the clearest 11:00-12:00Z hour (12-13 h LST)."""
    h = _month(epw, month)
    noon = h[h.index.hour == 11]
    t = noon["dni"].idxmax()
    assert noon.loc[t, "dni"] > 500  # a clear hour
    row = h.loc[[t]]
    pos = solar_position(row.index, latitude=LAT, longitude=LON, elevation=ELEV)
    south = plane_irradiance(ghi=row["ghi"].to_numpy(), dni=row["dni"].to_numpy(),
                             dhi=row["dhi"].to_numpy(), position=pos, azimuth=180.0, tilt=90.0)
    return float(row["ghi"].iloc[0]), float(south[0])


def test_south_facade_below_ghi_in_july_above_in_january(stuttgart_epw: Path) -> None:
    ghi_jul, south_jul = _clear_noon(stuttgart_epw, 7)
    ghi_jan, south_jan = _clear_noon(stuttgart_epw, 1)
    assert south_jul < ghi_jul  # high summer sun: grazing on a vertical south wall
    assert south_jan > ghi_jan  # low winter sun: near-normal on the facade


def test_window_disturbance_errors() -> None:
    idx = pd.date_range("2018-07-01T10:00Z", periods=2, freq="h")
    pos = solar_position(idx, latitude=LAT, longitude=LON)
    z = np.array([500.0, 500.0])
    bad = SOUTH_WINDOWS[0].__class__(name="w9", area=2.0, g_value=1.5, azimuth=180.0, tilt=90.0)
    with pytest.raises(ForecastError, match=r"w9: g-value must be in \[0, 1\], got 1\.5"):
        window_disturbance(ghi=z, dni=z, dhi=z, position=pos, windows=[bad])
    # a zone without windows (Flur of FZK-Haus) has no solar gains, not an error
    assert np.array_equal(window_disturbance(ghi=z, dni=z, dhi=z, position=pos, windows=[]),
                          np.zeros(2))
    with pytest.raises(ForecastError, match=r"w1: tilt must be in \[0, 180\] degrees, got 200"):
        plane_irradiance(ghi=z, dni=z, dhi=z, position=pos, azimuth=180, tilt=200, name="w1")


def test_angular_transmittance_weights_each_component() -> None:
    """With the glazing's angular transmittance the disturbance is below g·A·I whenever the
    sun is up, equals it for 'none', and at normal incidence the beam is not reduced."""
    import pvlib

    times = pd.date_range("2018-07-15 04:00", periods=14, freq="1h", tz="UTC")
    pos = solar_position(times, latitude=48.68, longitude=9.22, elevation=419.0)
    ghi = np.full(len(times), 600.0)
    dni = np.full(len(times), 500.0)
    dhi = np.full(len(times), 150.0)

    class W:
        name, area, g_value, azimuth, tilt = "w", 6.0, 0.789, 180.0, 90.0

    plain = window_disturbance(ghi=ghi, dni=dni, dhi=dhi, position=pos, windows=[W()],
                               angular="none")
    weighted = window_disturbance(ghi=ghi, dni=dni, dhi=dhi, position=pos, windows=[W()])
    expect = 0.789 * 6.0 * plane_irradiance(ghi=ghi, dni=dni, dhi=dhi, position=pos,
                                            azimuth=180.0, tilt=90.0)
    np.testing.assert_allclose(plain, expect, rtol=1e-12)
    up = expect > 0
    assert np.all(weighted[up] < plain[up])
    # the diffuse-only share is reduced by the hemispherical factor of two panes (~0.8)
    sky = pvlib.iam.marion_diffuse("physical", 90.0)["sky"] ** 2
    assert 0.7 < sky < 0.9
    # beam factor is 1 at normal incidence
    assert float(pvlib.iam.physical(np.array([0.0]))[0]) ** 2 == pytest.approx(1.0)
    with pytest.raises(ForecastError, match="angular: expected one of"):
        window_disturbance(ghi=ghi, dni=dni, dhi=dhi, position=pos, windows=[W()],
                           angular="bogus")
