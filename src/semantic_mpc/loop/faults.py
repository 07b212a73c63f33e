"""The fault injector of an experiment (``[[faults]]`` in the TOML): what a field deployment
meets, applied to the measured zone temperature before the store and the controller see it.

::

    [[faults]]
    kind = "stuck"                    # nan | gap | stuck | spike | offset | solver
    sensor = "temperature"            # the point's role (only the zone temperature for now)
    start = "2018-07-03T10:00:00Z"    # UTC
    duration_h = 6                    # default: one step
    value = 8.0                       # K: the spike's or offset's size (default 10 K / 1 K)
    zone = "2"                        # optional: the zone whose sensor fails (its label, e.g.
                                      # "Wohnen" or "2", or its IRI); default: every zone

``nan`` reports NaN, ``gap`` reports nothing (no point in the store), ``stuck`` repeats the
reading at the fault's start, ``spike`` and ``offset`` add ``value``; ``solver`` makes every MPC
solve in the interval fail (the MPC is handed a forecast it must refuse — a price of NaN — the
same path as a solve that ends without an optimum).

In a building experiment (``[building] zones``, :mod:`semantic_mpc.loop.building_loop`) each
zone has its own injector with the faults that name it and those without a ``zone``; a
``solver`` fault fails the building's one LP (every zone's horizon gets the NaN price, every
zone falls back along its own chain) and so names no zone there. A ``zone`` that is not one of
the run's zones is a :class:`~semantic_mpc.errors.ConfigError` naming it and the zones there
are (:func:`faults_by_zone`); in a single-zone run without ``zone`` nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from semantic_mpc.errors import ConfigError

__all__ = ["FAULT_KINDS", "FaultInjector", "FaultSpec", "fault_meta", "faults_by_zone",
           "parse_faults", "zone_names"]

FAULT_KINDS: tuple[str, ...] = ("nan", "gap", "stuck", "spike", "offset", "solver")
_KEYS = {"kind", "sensor", "start", "duration_h", "value", "zone"}
_DEFAULT_VALUE = {"spike": 10.0, "offset": 1.0}


@dataclass(frozen=True, kw_only=True)
class FaultSpec:
    """One injected fault on ``sensor`` (a role) over ``[start, end)`` (UTC), in ``zone`` (a
    zone's label or IRI; None: every zone of the run)."""

    kind: str
    sensor: str
    start: pd.Timestamp
    end: pd.Timestamp | None  # None: one step
    value: float = 0.0
    zone: str | None = None

    def __repr__(self) -> str:  # without zone as before it existed (tuning cache keys)
        z = "" if self.zone is None else f", zone={self.zone!r}"
        return (f"FaultSpec(kind={self.kind!r}, sensor={self.sensor!r}, start={self.start!r}, "
                f"end={self.end!r}, value={self.value!r}{z})")


def parse_faults(data: Any, *, source: str) -> tuple[FaultSpec, ...]:
    """Validate the ``[[faults]]`` array; errors name ``source: faults[i].key``."""
    if data is None:
        return ()
    if not isinstance(data, list):
        raise ConfigError(f"{source}: faults: expected an array of tables ([[faults]])")
    out = []
    for i, f in enumerate(data):
        where = f"{source}: faults[{i}]"
        if not isinstance(f, dict):
            raise ConfigError(f"{where}: expected a table, got {type(f).__name__}")
        unknown = sorted(set(f) - _KEYS)
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key; expected one of "
                              f"{sorted(_KEYS)}")
        kind = f.get("kind")
        if kind not in FAULT_KINDS:
            raise ConfigError(f"{where}.kind: expected one of {list(FAULT_KINDS)}, got {kind!r}")
        sensor = f.get("sensor", "temperature")
        if sensor != "temperature":
            raise ConfigError(f"{where}.sensor: only the zone temperature ('temperature') can "
                              f"be faulted, got {sensor!r}")
        try:
            start = pd.Timestamp(f["start"])
            if start is pd.NaT:
                raise ValueError("NaT")
        except (KeyError, TypeError, ValueError, OverflowError):
            raise ConfigError(f"{where}.start: expected an ISO 8601 UTC time, got "
                              f"{f.get('start')!r}") from None
        if start.tzinfo is None:
            raise ConfigError(f"{where}.start: {f['start']!r} has no time zone")
        dur = f.get("duration_h")
        end = None
        if dur is not None:
            if (isinstance(dur, bool) or not isinstance(dur, int | float)
                    or not math.isfinite(dur) or dur <= 0):
                raise ConfigError(f"{where}.duration_h: expected hours > 0, got {dur!r}")
            try:
                end = start + pd.Timedelta(hours=float(dur))
            except (OverflowError, ValueError):  # beyond pandas' time range (year 2262)
                raise ConfigError(f"{where}.duration_h: {dur!r} h ends beyond the year 2262"
                                  ) from None
        value = f.get("value", _DEFAULT_VALUE.get(kind, 0.0))
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise ConfigError(f"{where}.value: expected a number in K, got {value!r}")
        zone = f.get("zone")
        if zone is not None and not (isinstance(zone, str) and zone.strip()):
            raise ConfigError(f"{where}.zone: expected a zone's label or IRI (a non-empty "
                              f"string), got {zone!r}")
        out.append(FaultSpec(kind=kind, sensor=sensor, start=start.tz_convert("UTC"), end=end,
                             value=float(value), zone=zone))
    return tuple(out)


def zone_names(iri: str, label: str | None = None) -> set[str]:
    """The names a fault's ``zone`` may give a zone by: its IRI, the IRI's last segment and
    its label."""
    names = {iri, iri.rsplit("/", 1)[-1].rsplit("#", 1)[-1]}
    if label:
        names.add(label)
    return names


def faults_by_zone(faults: Sequence[FaultSpec], zones: Sequence[tuple[str, str]], *,
                   where: str = "faults") -> list[tuple[FaultSpec, ...]]:
    """Each zone's faults (``zones``: (label, IRI) per zone of the run): those that name it
    (:func:`zone_names`) and those without ``zone``. A fault whose ``zone`` names none of them
    is a ConfigError naming ``where[i].zone``, the zone and the run's zones."""
    names = [zone_names(iri, label) for label, iri in zones]
    out: list[list[FaultSpec]] = [[] for _ in zones]
    for i, f in enumerate(faults):
        hits = [zi for zi, nm in enumerate(names) if f.zone is None or f.zone in nm]
        if not hits:
            if len(zones) == 1:
                raise ConfigError(f"{where}[{i}].zone: {f.zone!r} is not the run's zone "
                                  f"{zones[0][0]!r} ({zones[0][1]}); name it or leave zone out")
            known = ", ".join(repr(lab) for lab, _ in zones)
            raise ConfigError(f"{where}[{i}].zone: {f.zone!r} is not a zone of the building; "
                              f"its zones are {known}")
        for zi in hits:
            out[zi].append(f)
    return [tuple(x) for x in out]


def fault_meta(faults: Sequence[FaultSpec]) -> list[list[Any]]:
    """The faults as a checkpoint's meta records them (a resume with other faults is refused);
    ``zone`` only where a fault names one (earlier checkpoints stay valid)."""
    out: list[list[Any]] = []
    for f in faults:
        row: list[Any] = [f.kind, f.start.isoformat(),
                          None if f.end is None else f.end.isoformat(), f.value]
        if f.zone is not None:
            row.append(f.zone)
        out.append(row)
    return out


class FaultInjector:
    """Applies the faults to the readings of one run (step starts ``times``)."""

    def __init__(self, faults: tuple[FaultSpec, ...], times: pd.DatetimeIndex) -> None:
        self.faults = faults
        self.times = times
        self._active: list[tuple[int, int, FaultSpec]] = []
        dt = times[1] - times[0] if len(times) > 1 else pd.Timedelta(seconds=300)
        for f in faults:
            i0 = int(times.searchsorted(f.start))
            i1 = int(times.searchsorted(f.end)) if f.end is not None else i0 + 1
            if f.end is None and i0 < len(times) and times[i0] - f.start >= dt:
                continue
            self._active.append((i0, max(i1, i0 + 1), f))
        self._stuck: dict[int, float] = {}
        self.n_injected = 0

    def apply(self, k: int, value: float) -> float | None:
        """The reading of step k after the faults (None: no reading)."""
        out: float | None = value
        for idx, (i0, i1, f) in enumerate(self._active):
            if not i0 <= k < i1 or f.kind == "solver":
                continue
            self.n_injected += 1
            if f.kind == "nan":
                out = math.nan
            elif f.kind == "gap":
                out = None
            elif f.kind == "stuck":
                out = self._stuck.setdefault(idx, value if out is None else out)
            elif out is not None:
                out = out + f.value
        return out

    def state(self) -> dict[str, Any]:
        """The readings the ``stuck`` faults hold and the count (JSON-serialisable)."""
        return {"stuck": {str(i): v for i, v in self._stuck.items()},
                "n_injected": self.n_injected}

    def restore(self, state: dict[str, Any]) -> None:
        self._stuck = {int(i): float(v) for i, v in state.get("stuck", {}).items()}
        self.n_injected = int(state.get("n_injected", 0))

    def solver_down(self, k: int) -> bool:
        """Whether a ``solver`` fault covers step k."""
        return any(i0 <= k < i1 and f.kind == "solver" for i0, i1, f in self._active)
