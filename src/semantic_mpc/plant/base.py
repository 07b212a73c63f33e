"""The :class:`Plant` interface shared by every building emulator, and its :class:`Measurement`.

A plant runs on a fixed period ``[start, end)`` (tz-aware timestamps, converted to UTC) with a
fixed step ``dt`` [s]. ``reset(start)`` returns the state at ``start``; each ``step`` advances
by ``dt`` with the given convective HVAC heat and returns the :class:`Measurement` at the *end*
of the step. Plants are deterministic: the same inputs give the same outputs.

:class:`MultiZonePlant` is the same contract for a building of several controlled zones: one
heat (and gains) per zone per step, one :class:`ZonesMeasurement` back. Both kinds carry
``defaults``: every value the plant's generator had to assume, as ``{"what", "where",
"value", "why"}`` records for the run's report (empty where the plant assumes nothing).

EPW files and EnergyPlus run on local *standard* time (the EPW header's offset); the API is UTC.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar

import pandas as pd

from semantic_mpc._time import to_utc
from semantic_mpc.errors import PlantError, ValidationError

__all__ = ["Command", "Measurement", "MultiZonePlant", "Plant", "ZonesMeasurement", "check_period",
           "check_power", "check_powers", "check_weather", "to_utc"]


@dataclass(frozen=True, kw_only=True)
class Measurement:
    """What a plant reports after a step.

    Attributes
    ----------
    time : pd.Timestamp
        tz-aware UTC time at the *end* of the step (at ``start`` for the initial state).
    t_zone : float
        Zone mean air temperature [°C].
    q_hvac : float
        HVAC heat delivered to the zone air during the step [W] (negative = cooling).
    t_amb : float
        Outdoor dry-bulb temperature seen during the step [°C].
    ghi : float
        Global horizontal irradiance seen during the step [W/m2].
    q_int : float
        Total internal heat gains during the step [W].
    extras : dict
        Plant-specific extra outputs (names with units in the plant's docs).
    """

    time: pd.Timestamp
    t_zone: float
    q_hvac: float
    t_amb: float
    ghi: float
    q_int: float
    extras: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class ZonesMeasurement:
    """What a :class:`MultiZonePlant` reports after a step: one value per controlled zone
    (in ``plant.zones`` order) where the single-zone :class:`Measurement` has one.

    Attributes
    ----------
    time : pd.Timestamp
        tz-aware UTC time at the *end* of the step (at ``start`` for the initial state).
    t_zones : tuple of float
        Zone mean air temperature per controlled zone [°C].
    q_hvac : tuple of float
        HVAC heat delivered to each zone's air during the step [W] (negative = cooling).
    t_amb, ghi : float
        Outdoor dry-bulb temperature [°C] and global horizontal irradiance [W/m2].
    q_int : tuple of float
        Internal heat gains per controlled zone during the step [W].
    extras : dict
        Plant-specific extra outputs (names with units in the plant's docs).
    """

    time: pd.Timestamp
    t_zones: tuple[float, ...]
    q_hvac: tuple[float, ...]
    t_amb: float
    ghi: float
    q_int: tuple[float, ...]
    extras: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class Command:
    """What the controller decided for one step, for plants that take more than the heat.

    ``u`` the actuator commands (share of nominal power, 0..1, in the setup's actuator order);
    ``t_set_heat`` / ``t_set_cool`` [degC] set-points for a plant whose local thermostat tracks
    them (``setpoint`` command mode), None in ``power`` mode. ``baseline`` True marks the
    loop's warm-up under the ``rbc-setback`` baseline: a plant with an embedded baseline of its
    own (a BOPTEST case) lets that one control instead, and a field plant writes ``u``. Plants
    that emulate the zone from heat alone (EnergyPlus, RC, FMU) ignore it and use ``q_hvac``.
    """

    u: tuple[float, ...] = ()
    t_set_heat: float | None = None
    t_set_cool: float | None = None
    baseline: bool = False


def check_period(*, start: Any, end: Any, dt: Any) -> tuple[pd.Timestamp, pd.Timestamp, float, int]:
    """Validate a plant period; return ``(start_utc, end_utc, dt, n_steps)``."""
    t0 = to_utc(start, argument="start")
    t1 = to_utc(end, argument="end")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise ValidationError(f"dt: expected a positive number of seconds, got {dt!r}")
    if t1 <= t0:
        raise ValidationError(f"end: expected a time after start {t0}, got {t1}")
    span = (t1 - t0).total_seconds()
    n = round(span / dt)
    if abs(n * dt - span) > 1e-6:
        raise ValidationError(
            f"end: the period {t0} .. {t1} ({span:g} s) is not a whole number of dt={dt:g} s steps")
    return t0, t1, float(dt), int(n)


def check_weather(weather: Any) -> Path:
    """Return ``weather`` as an existing file path or raise ValidationError naming it."""
    try:
        path = Path(weather)
    except TypeError as exc:
        raise ValidationError(f"weather: expected a path to an EPW file, got {weather!r}") from exc
    if not path.is_file():
        raise ValidationError(f"weather: EPW file not found: {path}")
    return path


def check_power(value: Any, *, name: str) -> float:
    """Return ``value`` as a finite float [W] or raise ValidationError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValidationError(f"{name}: expected a finite number of watts, got {value!r}")
    return float(value)


def check_powers(values: Any, *, name: str, zones: Sequence[str]) -> tuple[float, ...]:
    """Return ``values`` (one power per zone of ``zones``) as floats [W]; ValidationError
    naming ``name``, the zone and the expected length otherwise."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise ValidationError(f"{name}: expected one number of watts per zone ({len(zones)}: "
                              f"{', '.join(zones)}), got {values!r}")
    items = list(values)
    if len(items) != len(zones):
        raise ValidationError(f"{name}: expected {len(zones)} values (one per zone: "
                              f"{', '.join(zones)}), got {len(items)}")
    return tuple(check_power(v, name=f"{name}[{i}] (zone {z!r})")
                 for i, (v, z) in enumerate(zip(items, zones, strict=True)))


_Self = TypeVar("_Self", bound="_Stepped")


class _Stepped:
    """What :class:`Plant` and :class:`MultiZonePlant` share: the period, the time grid, the
    call sequence (reset before step, no step past the end, nothing after close)."""

    start: pd.Timestamp
    end: pd.Timestamp
    dt: float
    n_steps: int
    #: every value the plant's generator had to assume: ``{"what", "where", "value", "why"}``
    defaults: tuple[dict[str, Any], ...] = ()

    def __init__(self) -> None:
        self._k: int | None = None  # steps taken since reset; None before reset
        self._closed = False

    @property
    def time(self) -> pd.Timestamp | None:
        """UTC time of the current state (None before :meth:`reset`)."""
        if self._k is None:
            return None
        return self._time_after(self._k)

    @property
    def steps_left(self) -> int:
        """Steps left before ``end`` (0 before reset)."""
        return 0 if self._k is None else self.n_steps - self._k

    def _begin_reset(self, start: Any) -> None:
        self._check_open()
        t0 = self.start if start is None else to_utc(start, argument="start")
        if t0 != self.start:
            raise ValidationError(
                f"start: this plant runs from {self.start}; got {t0} (build a new plant for "
                "another period)")
        self._time_after(0)  # build the time grid outside the stepping loop

    def _begin_step(self) -> None:
        self._check_open()
        if self._k is None:
            raise PlantError("step: call reset() before step()")
        if self._k >= self.n_steps:
            raise PlantError(f"step: the period ends at {self.end}; no steps left")

    def close(self) -> None:
        """Release the plant's resources (idempotent)."""
        if not self._closed:
            self._closed = True
            self._close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self: _Self) -> _Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _close(self) -> None:  # noqa: B027 - optional hook
        """Release resources."""

    def _check_open(self) -> None:
        if self._closed:
            raise PlantError(f"{type(self).__name__}: the plant is closed")

    def _time_after(self, k: int) -> pd.Timestamp:
        """UTC time after ``k`` steps (the grid is built once: cheap per step)."""
        times = self.__dict__.get("_times")
        if times is None:
            times = list(pd.date_range(self.start, periods=self.n_steps + 1,
                                       freq=pd.Timedelta(seconds=self.dt)))
            self.__dict__["_times"] = times
        return times[k]


class Plant(_Stepped, abc.ABC):
    """A building emulator stepped at a fixed ``dt`` over ``[start, end)``.

    Subclasses set ``self.start``, ``self.end`` (UTC), ``self.dt`` [s] and ``self.n_steps`` and
    implement :meth:`_reset` and :meth:`_step`; this base class checks the call sequence.
    ``defaults`` lists what the plant's generator assumed (``()`` when nothing).
    """

    def reset(self, start: Any = None) -> Measurement:
        """Put the plant in its initial state at ``start`` (default: the period's start).

        ``start`` must equal the period's start given at construction: plants cannot jump in
        time (build a new plant for another period).
        """
        self._begin_reset(start)
        m = self._reset()
        self._k = 0
        return m

    def step(self, *, q_hvac: float, q_int: float | None = None,
             command: Command | None = None) -> Measurement:
        """Advance one ``dt`` with ``q_hvac`` [W] delivered (convective) to the zone air.

        ``q_int`` [W] total internal gains during the step; ``None`` = the plant's default
        schedule. ``command`` the controller's actuator commands / set-points, for plants that
        take them (:meth:`_step_command`). Returns the measurement at the end of the step.
        """
        self._begin_step()
        q = check_power(q_hvac, name="q_hvac")
        qi = None if q_int is None else check_power(q_int, name="q_int")
        m = self._step(q, qi) if command is None else self._step_command(q, qi, command)
        assert self._k is not None
        self._k += 1
        return m

    # -- to implement -------------------------------------------------------------------------
    @abc.abstractmethod
    def _reset(self) -> Measurement:
        """Return the initial measurement at ``self.start``."""

    @abc.abstractmethod
    def _step(self, q_hvac: float, q_int: float | None) -> Measurement:
        """Advance one step (arguments already validated)."""

    def _step_command(self, q_hvac: float, q_int: float | None,
                      command: Command) -> Measurement:
        """Advance one step with the controller's ``command``; default: the heat alone."""
        return self._step(q_hvac, q_int)


class MultiZonePlant(_Stepped, abc.ABC):
    """A building emulator of several controlled zones, stepped at a fixed ``dt``.

    ``zones`` names the controlled zones as the graph / ``BuildingSetup`` knows them (the
    order of every vector in and out). ``step(q_hvac=[...], q_int=[...])`` takes one
    convective heat [W] (and optionally one internal gain [W]) per zone for the step and
    returns the :class:`ZonesMeasurement` at its end. Subclasses set ``zones``, ``start``,
    ``end``, ``dt``, ``n_steps`` (and ``defaults``) and implement :meth:`_reset` and
    :meth:`_step`; this base class checks the call sequence and the vectors.
    """

    zones: tuple[str, ...]

    def reset(self, start: Any = None) -> ZonesMeasurement:
        """Put the plant in its initial state at ``start`` (default: the period's start)."""
        self._begin_reset(start)
        m = self._reset()
        self._k = 0
        return m

    def step(self, *, q_hvac: Sequence[float],
             q_int: Sequence[float] | None = None) -> ZonesMeasurement:
        """Advance one ``dt`` with ``q_hvac[i]`` [W] delivered (convective) to zone
        ``zones[i]``'s air; ``q_int[i]`` [W] its internal gains (None = the plant's default)."""
        self._begin_step()
        q = check_powers(q_hvac, name="q_hvac", zones=self.zones)
        qi = None if q_int is None else check_powers(q_int, name="q_int", zones=self.zones)
        m = self._step(q, qi)
        assert self._k is not None
        self._k += 1
        return m

    @abc.abstractmethod
    def _reset(self) -> ZonesMeasurement:
        """Return the initial measurement at ``self.start``."""

    @abc.abstractmethod
    def _step(self, q_hvac: tuple[float, ...],
              q_int: tuple[float, ...] | None) -> ZonesMeasurement:
        """Advance one step (arguments already validated, one value per zone)."""
