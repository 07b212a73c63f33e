"""Solar input on window planes (the ``windows`` solar-input mode, DESIGN §5).

For each window the irradiance on its plane ``I_j(t)`` [W/m2] is computed from the hourly
EPW irradiance (``ghi``, ``dni``, ``dhi``) with pvlib: solar position
(:func:`pvlib.solarposition.get_solarposition`) at the **middle** of each hour (EPW values are
hour means; pvlib labels the hour by its start, hence ``+30 min``), extraterrestrial normal
irradiance (:func:`pvlib.irradiance.get_extra_radiation`), relative air mass
(:func:`pvlib.atmosphere.get_relative_airmass` of the apparent zenith) and the Perez
transposition (:func:`pvlib.irradiance.get_total_irradiance`, ``model='perez'``). The
disturbance of the 1R1C model is then ``sum_j g_j A_j I_j(t)`` [W], with α a dimensionless
correction (α0 = 1).

Orientation follows pvlib: ``azimuth`` of the outward normal clockwise from north [deg]
(180 = south), ``tilt`` from the horizontal [deg] (90 = vertical).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pandas as pd

from semantic_mpc.errors import ForecastError

__all__ = ["ANGULAR_MODELS", "DEFAULT_ALBEDO", "plane_irradiance", "solar_position",
           "window_disturbance"]

#: Ground reflectance when the weather file states none: 0.2, the value ASHRAE 140 specifies
#: for BESTEST (Standard 140-2020, 7.2.1) and the common default for grass-like ground.
DEFAULT_ALBEDO = 0.2


def solar_position(hour_starts_utc: pd.DatetimeIndex, *, latitude: float, longitude: float,
                   elevation: float = 0.0) -> pd.DataFrame:
    """pvlib solar position at the middle of each hour (``start + 30 min``).

    Returns ``apparent_zenith``, ``zenith``, ``azimuth`` [deg], ``dni_extra`` [W/m2] and
    ``airmass`` (relative, NaN at night), indexed like ``hour_starts_utc``.
    """
    import pvlib

    mid = hour_starts_utc + pd.Timedelta(minutes=30)
    sp = pvlib.solarposition.get_solarposition(mid, latitude, longitude, altitude=elevation)
    out = pd.DataFrame({
        "apparent_zenith": sp["apparent_zenith"].to_numpy(),
        "zenith": sp["zenith"].to_numpy(),
        "azimuth": sp["azimuth"].to_numpy(),
        "dni_extra": np.asarray(pvlib.irradiance.get_extra_radiation(mid), dtype=float),
    }, index=hour_starts_utc)
    out["airmass"] = np.asarray(
        pvlib.atmosphere.get_relative_airmass(out["apparent_zenith"].to_numpy()), dtype=float)
    return out


def _check_orientation(azimuth: float, tilt: float, *, name: str) -> None:
    if not (isinstance(azimuth, int | float) and math.isfinite(azimuth)):
        raise ForecastError(f"{name}: azimuth must be a finite number of degrees, got "
                            f"{azimuth!r}")
    if not (isinstance(tilt, int | float) and 0.0 <= tilt <= 180.0):
        raise ForecastError(f"{name}: tilt must be in [0, 180] degrees, got {tilt!r}")


def plane_irradiance(*, ghi: np.ndarray, dni: np.ndarray, dhi: np.ndarray,
                     position: pd.DataFrame, azimuth: float, tilt: float,
                     albedo: float | np.ndarray = DEFAULT_ALBEDO,
                     name: str = "window") -> np.ndarray:
    """Total (beam + sky diffuse + ground-reflected) irradiance on a plane [W/m2], hourly.

    ``ghi``, ``dni``, ``dhi`` are hour means [W/m2] aligned with ``position`` (from
    :func:`solar_position`). Night hours and NaNs give 0; negative values are clipped to 0.
    """
    return _poa(ghi=ghi, dni=dni, dhi=dhi, position=position, azimuth=azimuth, tilt=tilt,
                albedo=albedo, name=name)["poa_global"]


def _poa(*, ghi: np.ndarray, dni: np.ndarray, dhi: np.ndarray, position: pd.DataFrame,
         azimuth: float, tilt: float, albedo: float | np.ndarray,
         name: str) -> dict[str, np.ndarray]:
    """Perez plane-of-array components [W/m2] (``poa_global``, ``poa_direct``,
    ``poa_sky_diffuse``, ``poa_ground_diffuse``): NaN -> 0, clipped at 0."""
    import pvlib

    _check_orientation(azimuth, tilt, name=name)
    poa = pvlib.irradiance.get_total_irradiance(
        surface_tilt=float(tilt), surface_azimuth=float(azimuth),
        solar_zenith=position["apparent_zenith"].to_numpy(),
        solar_azimuth=position["azimuth"].to_numpy(),
        dni=np.asarray(dni, dtype=float), ghi=np.asarray(ghi, dtype=float),
        dhi=np.asarray(dhi, dtype=float), dni_extra=position["dni_extra"].to_numpy(),
        airmass=position["airmass"].to_numpy(), albedo=albedo, model="perez")
    return {k: np.clip(np.nan_to_num(np.asarray(poa[k], dtype=float), nan=0.0), 0.0, None)
            for k in ("poa_global", "poa_direct", "poa_sky_diffuse", "poa_ground_diffuse")}


#: Angular transmittance of the glazing used by :func:`window_disturbance` by default: pvlib's
#: physical (Fresnel + Snell + absorption) model of one glass cover with n = 1.526, K = 4 /m,
#: L = 2 mm (soda-lime glass, pvlib's defaults), squared for the two panes of a double-glazed
#: window such as ASHRAE 140's.
ANGULAR_MODELS = ("physical-double", "none")


def _angular_factors(position: pd.DataFrame, *, azimuth: float, tilt: float,
                     model: str) -> tuple[np.ndarray, float, float]:
    """Relative transmittance (to normal incidence) for the beam (per hour), the sky-diffuse
    and the ground-reflected irradiance on a plane."""
    import pvlib

    if model == "none":
        return np.ones(len(position)), 1.0, 1.0
    aoi = pvlib.irradiance.aoi(float(tilt), float(azimuth),
                               position["apparent_zenith"].to_numpy(),
                               position["azimuth"].to_numpy())
    beam = np.nan_to_num(np.asarray(pvlib.iam.physical(aoi), dtype=float)) ** 2
    diffuse = pvlib.iam.marion_diffuse("physical", float(tilt))
    return beam, float(diffuse["sky"]) ** 2, float(diffuse["ground"]) ** 2


def window_disturbance(*, ghi: np.ndarray, dni: np.ndarray, dhi: np.ndarray,
                       position: pd.DataFrame, windows: Iterable[object],
                       albedo: float | np.ndarray = DEFAULT_ALBEDO,
                       angular: str = "physical-double") -> np.ndarray:
    """``sum_j g_j A_j I_j(t)`` [W], hourly, over ``windows`` (zero without windows).

    ``windows`` are objects with ``name``, ``area`` [m2], ``g_value`` [-], ``azimuth`` and
    ``tilt`` [deg] (:class:`semantic_mpc.control.setup.WindowAperture`). The g-value is a
    normal-incidence value; with ``angular="physical-double"`` (the default) each component of
    ``I_j`` (beam, sky diffuse, ground reflected) is weighted by the glazing's relative angular
    transmittance, so that the high summer sun on a vertical window is not over-counted
    (``"none"``: ``g_j A_j I_j`` as is). Measured against EnergyPlus's transmitted solar of
    BESTEST 600 in a Stuttgart July (docs/forecast.md): hourly RMSE 522 W without, 209 W with
    the angular weighting.
    """
    if angular not in ANGULAR_MODELS:
        raise ForecastError(f"angular: expected one of {list(ANGULAR_MODELS)}, got {angular!r}")
    total = np.zeros(len(position))
    for w in windows:
        name = str(getattr(w, "name", "window"))
        area, g = float(w.area), float(w.g_value)  # type: ignore[attr-defined]
        if not area > 0:
            raise ForecastError(f"{name}: window area must be positive, got {area!r}")
        if not 0.0 <= g <= 1.0:
            raise ForecastError(f"{name}: g-value must be in [0, 1], got {g!r}")
        azimuth, tilt = w.azimuth, w.tilt  # type: ignore[attr-defined]
        poa = _poa(ghi=ghi, dni=dni, dhi=dhi, position=position, azimuth=azimuth, tilt=tilt,
                   albedo=albedo, name=name)
        if angular == "none":
            irr = poa["poa_global"]
        else:
            beam, sky, ground = _angular_factors(position, azimuth=azimuth, tilt=tilt,
                                                 model=angular)
            irr = (poa["poa_direct"] * beam + poa["poa_sky_diffuse"] * sky
                   + poa["poa_ground_diffuse"] * ground)
        total += g * area * irr
    return total  # zero for a zone without windows: no solar gains
