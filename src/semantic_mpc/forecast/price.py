"""Electricity price forecasts [EUR/kWh]: day-ahead CSV, MATLAB ``.mat`` and time-of-use tariffs.

- CSV (the ENTSO-E / Open Power System Data export in ``../shared/data/prices``): one row per
  hour, columns ``utc_timestamp`` (ISO 8601, UTC, the hour's start) and ``price_eur_per_mwh``
  [EUR/MWh]. Values are converted to EUR/kWh and held over their hour. A single missing hour is
  filled with the previous hour's price (logged); longer gaps raise :class:`ForecastError`.
- ``.mat`` (the paper's format, read with :func:`scipy.io.loadmat`): a numeric matrix in the
  layout of a Modelica ``CombiTimeTable`` — first column the time [s] since the start of the
  year (UTC), second column the price. The unit is EUR/MWh unless stated (``unit=``). The
  paper's files are not public; this layout is our assumption, documented in docs/forecast.md.
- BOPTEST's price scenario CSV (``time,PriceElectricPower...``; BOPTEST's test case clock:
  seconds from 1 January in local standard time), see :func:`read_boptest_price_csv`.
- Time-of-use tariff (``ControllerSetup.tariff``): periods in *local civil* time of the
  tariff's time zone, see :func:`tariff_prices`.
"""

from __future__ import annotations

import logging
import os
import threading
import zoneinfo
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.errors import ForecastError
from semantic_mpc.forecast._grid import HOUR_NS, NS_PER_S, index_ns

__all__ = ["HourlyPrices", "is_boptest_price_csv", "read_boptest_price_csv", "read_price_csv",
           "read_price_mat", "tariff_prices"]

log = logging.getLogger(__name__)

_UNITS = {"EUR/MWh": 1e-3, "EUR/kWh": 1.0}
_CACHE: dict[tuple[Any, ...], HourlyPrices] = {}
_LOCK = threading.Lock()


class HourlyPrices:
    """Hourly prices [EUR/kWh] on a regular UTC grid: ``start_ns`` + k hours, k < len(values)."""

    def __init__(self, *, source: str, start_ns: int, values: np.ndarray) -> None:
        self.source = source
        self.start_ns = int(start_ns)
        self.values = np.asarray(values, dtype=float)

    @property
    def stop_ns(self) -> int:
        return self.start_ns + HOUR_NS * len(self.values)

    @property
    def hour_starts_ns(self) -> np.ndarray:
        return self.start_ns + HOUR_NS * np.arange(len(self.values), dtype=np.int64)

    def series(self) -> pd.Series:
        """The hourly prices [EUR/kWh] indexed by tz-aware UTC hour starts."""
        idx = pd.DatetimeIndex(self.hour_starts_ns.astype("datetime64[ns]")).tz_localize("UTC")
        return pd.Series(self.values, index=idx, name="price")

    def covered(self) -> str:
        f = pd.Timestamp(self.start_ns, tz="UTC")
        t = pd.Timestamp(self.stop_ns, tz="UTC")
        return f"{f.isoformat()} .. {t.isoformat()}"


def _file_key(p: Path, *extra: object) -> tuple[Any, ...]:
    st = p.stat()
    return (str(p.resolve()), st.st_size, st.st_mtime_ns, *extra)


def _regular(source: str, hours_ns: np.ndarray, values: np.ndarray) -> HourlyPrices:
    order = np.argsort(hours_ns, kind="stable")
    hours_ns, values = hours_ns[order], values[order]
    if np.any(np.diff(hours_ns) == 0):
        i = int(np.argmax(np.diff(hours_ns) == 0))
        raise ForecastError(f"{source}: duplicate hour {pd.Timestamp(hours_ns[i], tz='UTC')}")
    if np.any(hours_ns % HOUR_NS):
        i = int(np.argmax(hours_ns % HOUR_NS != 0))
        raise ForecastError(f"{source}: timestamp {pd.Timestamp(hours_ns[i], tz='UTC')} is not "
                            "on a full hour; expected hourly prices")
    n = int((hours_ns[-1] - hours_ns[0]) // HOUR_NS) + 1
    grid = np.full(n, np.nan)
    grid[(hours_ns - hours_ns[0]) // HOUR_NS] = values
    missing = np.flatnonzero(np.isnan(grid))
    if missing.size:
        runs = np.split(missing, np.flatnonzero(np.diff(missing) > 1) + 1)
        for run in runs:
            if len(run) > 1:
                t = pd.Timestamp(hours_ns[0] + HOUR_NS * int(run[0]), tz="UTC")
                raise ForecastError(f"{source}: {len(run)} consecutive hours missing from {t}")
            t = pd.Timestamp(hours_ns[0] + HOUR_NS * int(run[0]), tz="UTC")
            log.warning("%s: hour %s missing, holding the previous hour's price", source, t)
            grid[run[0]] = grid[run[0] - 1]
    return HourlyPrices(source=source, start_ns=int(hours_ns[0]), values=grid)


def read_price_csv(path: str | os.PathLike[str]) -> HourlyPrices:
    """Read an hourly day-ahead price CSV (``utc_timestamp``, ``price_eur_per_mwh``).

    Raises :class:`ForecastError` naming the file (and the line) for a missing file, missing
    columns, an unparsable timestamp or price, duplicate hours or gaps longer than one hour.
    """
    p = Path(path)
    if not p.is_file():
        raise ForecastError(f"{p}: price file not found")
    key = _file_key(p, "csv")
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit
    try:
        df = pd.read_csv(p, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
        raise ForecastError(f"{p}: cannot read CSV: {exc}") from None
    for col in ("utc_timestamp", "price_eur_per_mwh"):
        if col not in df.columns:
            raise ForecastError(f"{p}: missing column {col!r}; expected columns "
                                f"'utc_timestamp' and 'price_eur_per_mwh', found {list(df.columns)}")
    if df.empty:
        raise ForecastError(f"{p}: no price rows")
    times = pd.to_datetime(df["utc_timestamp"], utc=True, errors="coerce", format="ISO8601")
    bad = times.isna().to_numpy()
    if bad.any():
        i = int(np.argmax(bad))
        raise ForecastError(f"{p}: line {i + 2}: cannot parse utc_timestamp "
                            f"{df['utc_timestamp'].iloc[i]!r}")
    prices = pd.to_numeric(df["price_eur_per_mwh"], errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(prices)
    if bad.any():
        i = int(np.argmax(bad))
        raise ForecastError(f"{p}: line {i + 2}: price_eur_per_mwh "
                            f"{df['price_eur_per_mwh'].iloc[i]!r} is not a number")
    hp = _regular(str(p), index_ns(pd.DatetimeIndex(times)), prices * _UNITS["EUR/MWh"])
    with _LOCK:
        _CACHE[key] = hp
    return hp


def read_price_mat(path: str | os.PathLike[str], *, year: int, variable: str | None = None,
                   unit: str = "EUR/MWh") -> HourlyPrices:
    """Read hourly prices from a ``.mat`` file (CombiTimeTable layout, see the module doc).

    ``variable`` names the matrix (default: the only numeric matrix in the file); the first
    column is the time [s] since 1 January ``year`` 00:00 UTC, the second the price in ``unit``
    (``'EUR/MWh'`` or ``'EUR/kWh'``).
    """
    from scipy.io import loadmat

    if unit not in _UNITS:
        raise ForecastError(f"unit: expected one of {sorted(_UNITS)}, got {unit!r}")
    p = Path(path)
    if not p.is_file():
        raise ForecastError(f"{p}: price file not found")
    key = _file_key(p, "mat", year, variable, unit)
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit
    try:
        content = loadmat(str(p))
    except Exception as exc:  # scipy raises ValueError/TypeError/MatReadError variants
        raise ForecastError(f"{p}: cannot read MATLAB file: {exc}") from None
    arrays = {k: v for k, v in content.items() if not k.startswith("__")
              and isinstance(v, np.ndarray) and v.dtype.kind in "fiu"}
    if variable is None:
        if len(arrays) != 1:
            raise ForecastError(f"{p}: expected one numeric matrix, found {sorted(arrays)}; "
                                "name it with variable=")
        variable = next(iter(arrays))
    if variable not in arrays:
        raise ForecastError(f"{p}: no numeric variable {variable!r}; found {sorted(arrays)}")
    m = np.atleast_2d(np.asarray(arrays[variable], dtype=float))
    if m.shape[1] < 2 and m.shape[0] >= 2:
        m = m.T
    if m.shape[1] < 2 or m.shape[0] < 1:
        raise ForecastError(f"{p}: variable {variable!r} has shape {m.shape}; expected "
                            "columns [time_s, price]")
    if not np.all(np.isfinite(m[:, :2])):
        i = int(np.argmax(~np.all(np.isfinite(m[:, :2]), axis=1)))
        raise ForecastError(f"{p}: variable {variable!r} row {i}: not a finite number")
    t0 = pd.Timestamp(year=year, month=1, day=1, tz="UTC").value
    hours = t0 + np.round(m[:, 0] * NS_PER_S).astype(np.int64)
    hp = _regular(f"{p}:{variable}", hours, m[:, 1] * _UNITS[unit])
    with _LOCK:
        _CACHE[key] = hp
    return hp


def is_boptest_price_csv(path: str | os.PathLike[str]) -> bool:
    """True when the CSV's header (after ``#`` comment lines) is BOPTEST's ``time,Price...``."""
    try:
        with Path(path).open(encoding="utf-8") as fh:
            for line in fh:
                if line.strip() and not line.startswith("#"):
                    cols = [c.strip() for c in line.split(",")]
                    return len(cols) >= 2 and cols[0] == "time" and cols[1].startswith("Price")
    except (OSError, UnicodeDecodeError):
        return False
    return False


def read_boptest_price_csv(path: str | os.PathLike[str], *, year: int,
                           utc_offset_h: float) -> HourlyPrices:
    """Read a BOPTEST price scenario (``electricity_prices_<scenario>.csv`` of a test case).

    ``#`` comment lines, then the header ``time,PriceElectricPower<Scenario>`` and rows: the
    time [s] from midnight, 1 January ``year`` in the case's local *standard* time (UTC
    ``utc_offset_h``), and the price [currency/kWh] in force until the next row. Rows between
    full hours (BOPTEST's 15-min rows of a time-of-use tariff) must not change the price
    within the hour: the forecast grid is hourly. Errors name the file and the line.
    """
    p = Path(path)
    if not p.is_file():
        raise ForecastError(f"{p}: price file not found")
    key = _file_key(p, "boptest", year, float(utc_offset_h))
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit
    times: list[float] = []
    values: list[float] = []
    lines: list[int] = []
    with p.open(encoding="utf-8") as fh:
        header = None
        for no, line in enumerate(fh, start=1):
            if not line.strip() or line.startswith("#"):
                continue
            if header is None:
                header = line
                continue
            cols = line.split(",")
            try:
                t, v = float(cols[0]), float(cols[1])
            except (ValueError, IndexError):
                raise ForecastError(f"{p}: line {no}: expected 'time,price' numbers, got "
                                    f"{line.strip()!r}") from None
            if not (np.isfinite(t) and np.isfinite(v)):
                raise ForecastError(f"{p}: line {no}: not a finite number: {line.strip()!r}")
            if times and t <= times[-1]:
                raise ForecastError(f"{p}: line {no}: time {t:g} s does not increase")
            times.append(t)
            values.append(v)
            lines.append(no)
    if not times:
        raise ForecastError(f"{p}: no price rows")
    t_arr, v_arr = np.asarray(times), np.asarray(values)
    if t_arr[0] != 0.0:
        raise ForecastError(f"{p}: line {lines[0]}: the first row is at {t_arr[0]:g} s; "
                            "expected 0 (midnight, 1 January)")
    off_hour = np.flatnonzero(t_arr % 3600.0 != 0.0)
    changed = off_hour[v_arr[off_hour] != v_arr[off_hour - 1]]
    if changed.size:
        i = int(changed[0])
        raise ForecastError(f"{p}: line {lines[i]}: the price changes at {t_arr[i]:g} s, "
                            "within an hour; expected prices constant over each hour")
    hour_s = 3600.0 * np.arange(int(t_arr[-1] // 3600.0) + 1)
    hourly = v_arr[np.searchsorted(t_arr, hour_s, side="right") - 1]
    start = (pd.Timestamp(year=year, month=1, day=1, tz="UTC")
             - pd.Timedelta(hours=float(utc_offset_h))).value
    hp = HourlyPrices(source=f"{p} (BOPTEST time, UTC{float(utc_offset_h):+g} h, {year})",
                      start_ns=int(start), values=hourly)
    with _LOCK:
        _CACHE[key] = hp
    return hp


def _check_tariff(tariff: dict[str, Any]) -> None:
    if not isinstance(tariff, dict):
        raise ForecastError(f"tariff: expected a dict, got {type(tariff).__name__}")
    periods = tariff.get("periods", [])
    if "default" not in tariff and not periods:
        raise ForecastError("tariff: needs 'periods' or a 'default' price")
    for i, per in enumerate(periods):
        for k in ("start_hour", "end_hour", "price"):
            if k not in per:
                raise ForecastError(f"tariff.periods[{i}]: missing {k!r}")
        if not 0 <= float(per["start_hour"]) < float(per["end_hour"]) <= 24:
            raise ForecastError(f"tariff.periods[{i}]: expected 0 <= start_hour < end_hour <= "
                                f"24, got {per['start_hour']!r}..{per['end_hour']!r}")


def tariff_prices(tariff: dict[str, Any], step_starts: pd.DatetimeIndex, *,
                  timezone: str = "UTC", strict: bool = True) -> np.ndarray:
    """Price [EUR/kWh] of a time-of-use tariff at each step start.

    ``tariff`` = ``{"timezone": IANA (optional, else ``timezone``), "periods": [{"start_hour",
    "end_hour" (local civil hours, end exclusive), "weekdays" (0 = Monday, optional),
    "months" (1..12, optional), "price"}], "default": price}``. The first matching period
    wins; steps matching none get ``default``; without a default they are an error
    (``strict=False``: NaN).
    """
    _check_tariff(tariff)
    tzname = str(tariff.get("timezone") or timezone)
    try:
        tz = zoneinfo.ZoneInfo(tzname)
    except (zoneinfo.ZoneInfoNotFoundError, ValueError):
        raise ForecastError(f"tariff.timezone: unknown time zone {tzname!r}") from None
    local = step_starts.tz_convert(tz)
    hour = local.hour.to_numpy() + local.minute.to_numpy() / 60.0
    wd, mo = local.day_of_week.to_numpy(), local.month.to_numpy()
    out = np.full(len(step_starts), np.nan)
    for per in tariff.get("periods", []):
        m = (hour >= float(per["start_hour"])) & (hour < float(per["end_hour"]))
        if per.get("weekdays") is not None:
            m &= np.isin(wd, list(per["weekdays"]))
        if per.get("months") is not None:
            m &= np.isin(mo, list(per["months"]))
        m &= np.isnan(out)
        out[m] = float(per["price"])
    rest = np.isnan(out)
    if rest.any():
        if tariff.get("default") is None and not strict:
            return out
        if tariff.get("default") is None:
            t = step_starts[int(np.argmax(rest))]
            raise ForecastError(f"tariff: no period covers {t} and no 'default' price is given")
        out[rest] = float(tariff["default"])
    return out
