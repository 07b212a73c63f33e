"""One BOPTEST test of a case: the EnergyPlus plant, the embedded baseline, scenarios, KPIs.

Every public method answers BOPTEST's way, ``(status, message, payload)``: 200 with the
payload, or 400 with a message naming the argument that is wrong (payload None). Out-of-range
inputs are clipped to the point's bounds with a warning in the message, as BOPTEST does.

Time is BOPTEST's: seconds from midnight, 1 January of the case's year in the site's local
standard time. The plant runs at the case's ``dt``; a control step (``PUT /step``) is a whole
number of plant steps. Within a control step, inputs that are not activated are the embedded
baseline's (``rbc-setback``, tracking the set-point overrides when they are activated).
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from typing import Any, TypeGuard

import numpy as np
import pandas as pd

from semantic_mpc.errors import ConfigError
from semantic_mpc.integration.boptest_wire import Kelvin, celsius
from semantic_mpc.services.boptest.catalogue import PRICE_SCENARIOS, TIME_PERIODS, CaseBundle

__all__ = ["Emulator", "Reply", "baseline_days"]

Reply = tuple[int, str, Any]

_K = 273.15
_DAY = 86400.0
#: BOPTEST's time periods: two weeks centred on the day, one week of warm-up before
_PERIOD_HALF = 7 * _DAY
_WARMUP = 7 * _DAY
_UNSUPPORTED_SCENARIO = ("temperature_uncertainty", "solar_uncertainty", "seed")


def _is_number(v: Any) -> TypeGuard[int | float]:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


class Emulator:
    """A BOPTEST test of one case (runs inside its worker process)."""

    def __init__(self, bundle: CaseBundle) -> None:
        from semantic_mpc.control.comfort import comfort_bounds
        from semantic_mpc.forecast.service import forecast
        from semantic_mpc.services.boptest.scenarios import read_prices

        self.bundle = bundle
        spec = bundle.spec
        self.name = spec.name
        self.setup = bundle.setup
        self.dt = float(spec.dt)
        self.step_s = float(spec.step)
        self.area = float(self.setup.floor_area)
        self.epoch = (pd.Timestamp(f"{spec.year}-01-01", tz="UTC")
                      - pd.Timedelta(hours=bundle.utc_offset))
        self.year_end = float((pd.Timestamp(f"{spec.year + 1}-01-01", tz="UTC")
                               - pd.Timestamp(f"{spec.year}-01-01", tz="UTC")).total_seconds())
        self.points = {p.name: p for p in bundle.points}
        self.inputs = {p.name: p for p in bundle.points if p.signal == "input"}
        self.measurements = {p.name: p for p in bundle.points if p.signal == "measurement"}
        self.forecasts = {p.name: p for p in bundle.points if p.signal == "forecast"}
        kinds = [a.kind for a in self.setup.actuators]
        self._act_index: dict[str, int] = {}
        for n, p in self.inputs.items():
            if p.quantity == "actuator_share":
                if p.kind not in kinds:
                    raise ValueError(f"BOPTEST input {n}: no actuator of kind {p.kind!r}")
                self._act_index[n] = kinds.index(p.kind)
        self._power_index = {n: kinds.index(p.kind) for n, p in self.measurements.items()
                             if p.quantity == "actuator_power" and p.kind in kinds}
        self.gain = np.array([a.efficiency * a.q_max for a in self.setup.actuators])
        self.p_max = np.abs(np.array([a.q_max for a in self.setup.actuators]))
        # the boundary conditions of the whole year, on the plant's grid (one forecast call)
        n = int(round(self.year_end / self.dt))
        # (the forecast's own price is not used: prices are the scenario's; a default keeps a
        # seasonal tariff in the graph from failing outside its months)
        fsetup = self.setup
        if fsetup.tariff is not None:
            fsetup = dataclasses.replace(fsetup, tariff={**fsetup.tariff, "default": 0.0})
        fc = forecast(fsetup, self.epoch, n * self.dt)
        self._grid = np.arange(n) * self.dt  # BOPTEST seconds of each step start
        self._t_amb = fc["t_amb"].to_numpy(float)[:n]
        self._ghi = fc["ghi"].to_numpy(float)[:n]
        self._q_int = fc["q_int"].to_numpy(float)[:n] * self.area  # W
        self._occ = fc["occupied"].to_numpy(float)[:n]
        lo, hi, _ = comfort_bounds(self.setup, pd.DatetimeIndex(fc.index[:n]))
        self._lower, self._upper = lo, hi
        self._prices = {s: read_prices(spec.prices[s], self._grid) for s in PRICE_SCENARIOS
                        if s in spec.prices}
        self.scenario: dict[str, Any] = {"electricity_price": "constant", "time_period": None}
        self.plant: Any = None
        self.thermostat: Any = None
        self._t_zone = math.nan
        self.t = 0.0
        self.end_time = math.inf
        self._origin: float | None = None  # the simulation's first time (initialize's t0)
        self._baseline_only = False  # no override since _origin (the state is the baseline's)
        self._overrides: dict[str, float] = {}
        self._override_c: dict[str, float] = {}  # set-point overrides in degC (exact)
        self._celsius: dict[str, float] = {}  # the state's kelvin points, in degC
        self._history: dict[str, list[float]] = {}
        self._trace: dict[str, list[Any]] = {}
        self._ratios: list[float] = []
        self._tic: float | None = None
        self._current: dict[str, float] = {}

    # -- helpers ---------------------------------------------------------------------------
    def _k(self, t: float) -> int:
        return min(max(int(round(t / self.dt)), 0), len(self._grid) - 1)

    def _utc(self, t: float) -> pd.Timestamp:
        return self.epoch + pd.Timedelta(seconds=t)

    def _quantity_now(self, p: Any, k: int) -> float:
        q = p.quantity
        if q == "outdoor_air_temperature":
            return float(self._t_amb[k]) + _K
        if q == "global_horizontal_irradiance":
            return float(self._ghi[k])
        if q.startswith("price_"):
            arr = self._prices.get(q[len("price_"):])
            return float(arr[k]) if arr is not None else math.nan
        if q == "comfort_lower":
            return float(self._lower[k]) + _K
        if q == "comfort_upper":
            return float(self._upper[k]) + _K
        if q == "occupancy":
            return float(self._occ[k])
        if q == "internal_gains":
            return float(self._q_int[k])
        return math.nan

    def _celsius_now(self, p: Any, k: int) -> float | None:
        """degC of a kelvin quantity at step k (None for other quantities)."""
        q = p.quantity
        if q == "outdoor_air_temperature":
            return float(self._t_amb[k])
        if q == "comfort_lower":
            return float(self._lower[k])
        if q == "comfort_upper":
            return float(self._upper[k])
        return None

    def _state(self) -> dict[str, Any]:
        """The payload of /advance and /initialize: kelvin points as :class:`Kelvin` (written
        as exact decimals, so that a client's ``- 273.15`` gives back our degC double)."""
        out: dict[str, Any] = {"time": self.t, **self._current}
        for name, c in self._celsius.items():
            if math.isfinite(c) and name in out:
                out[name] = Kelvin(c)
        return out

    def _record(self, values: dict[str, float]) -> None:
        self._current = values
        self._history.setdefault("time", []).append(self.t)
        for k, v in values.items():
            self._history.setdefault(k, []).append(v)

    def _make_thermostat(self) -> Any:
        from semantic_mpc.control.rbc import RuleBasedController

        emulator = self

        class Thermostat(RuleBasedController):
            """rbc-setback with the set-point overrides of the current step; ``last`` the
            set-points of its last step (None when off)."""

            last: tuple[float, float] | None = None

            def setpoints(self, time: Any, t_zone: float | None = None
                          ) -> tuple[float, float] | None:
                sp = super().setpoints(time, t_zone)
                heat = emulator._active_setpoint("heating_setpoint")
                cool = emulator._active_setpoint("cooling_setpoint")
                if sp is None and heat is None and cool is None:
                    self.last = None
                    return None
                if sp is None:
                    sp = (-math.inf, math.inf)
                self.last = (sp[0] if heat is None else heat, sp[1] if cool is None else cool)
                return self.last

        return Thermostat(self.setup, mode="setback")

    def _active_setpoint(self, quantity: str) -> float | None:
        for name, p in self.inputs.items():
            if p.quantity == quantity and name in self._overrides:
                return self._override_c.get(name, self._overrides[name] - _K)
        return None

    # -- plant stepping ----------------------------------------------------------------------
    def _substep(self, *, store: bool) -> None:
        """One plant step from ``self.t`` under the baseline + overrides."""
        k = self._k(self.t)
        now = self._utc(self.t)
        t_zone = self._t_zone
        u = np.asarray(self.thermostat.step(time=now.to_pydatetime(), t_zone=t_zone),
                       dtype=float)
        heat_sp = self.thermostat.last  # the set-points the step used
        for name, i in self._act_index.items():
            if name in self._overrides:
                u[i] = self._overrides[name]
        q_hvac = float(self.gain @ u)
        m = self.plant.step(q_hvac=q_hvac, q_int=float(self._q_int[k]))
        self.t += self.dt
        self._t_zone = float(m.t_zone)
        k1 = self._k(self.t)
        values: dict[str, float] = {}
        kelvin: dict[str, float] = {}
        for name, p in self.measurements.items():
            if p.quantity == "zone_air_temperature":
                kelvin[name] = self._t_zone
                values[name] = self._t_zone + _K
            elif p.quantity == "actuator_power":
                i = self._power_index[name]
                values[name] = float(self.p_max[i] * u[i])
            else:
                values[name] = self._quantity_now(p, k)
                c = self._celsius_now(p, k)
                if c is not None:
                    kelvin[name] = c
        for name, p in self.inputs.items():
            if p.quantity == "actuator_share":
                values[name] = float(u[self._act_index[name]])
            elif p.quantity in ("heating_setpoint", "cooling_setpoint"):
                sp = heat_sp
                v = math.nan if sp is None else sp[0 if p.quantity == "heating_setpoint" else 1]
                values[name] = v + _K if math.isfinite(v) else math.nan
                kelvin[name] = v
            values[name[:-2] + "_activate"] = 1.0 if name in self._overrides else 0.0
        self._celsius = kelvin
        if store:
            self._record(values)
            tr = self._trace
            tr.setdefault("time", []).append(self._utc(self.t - self.dt))
            tr.setdefault("t_zone", []).append(self._t_zone)
            tr.setdefault("t_lower", []).append(float(self._lower[k1]))
            tr.setdefault("t_upper", []).append(float(self._upper[k1]))
            tr.setdefault("occupied", []).append(bool(self._occ[k1] > 0.5))
            price = self._prices.get(self.scenario["electricity_price"])
            tr.setdefault("price", []).append(float(price[k]) if price is not None else 0.0)
            tr.setdefault("p_el", []).append(float(self.p_max @ u))
            contrib = self.gain * u
            tr.setdefault("q_heat", []).append(float(contrib[contrib > 0].sum()))
            tr.setdefault("q_cool", []).append(float(-contrib[contrib < 0].sum()))
        else:
            self._current = values

    # -- API ---------------------------------------------------------------------------------
    def initialize(self, start_time: Any, warmup_period: Any, *,
                   end_time: float = math.inf) -> Reply:
        from semantic_mpc.plant.energyplus import EnergyPlusPlant

        for name, v in (("start_time", start_time), ("warmup_period", warmup_period)):
            if not _is_number(v):
                return 400, (f"Parameter '{name}' for initializing the test simulation expects "
                             f"a number but is {type(v).__name__} ({v!r})."), None
            if v < 0:
                return 400, (f"Parameter '{name}' for initializing the test simulation cannot "
                             "be negative."), None
        start = float(start_time)
        if start % self.dt:
            return 400, (f"Parameter 'start_time' for initializing the test simulation must be "
                         f"a multiple of the test case's simulation step {self.dt:g} s, got "
                         f"{start:g}."), None
        if start + self.dt > self.year_end:
            return 400, (f"Parameter 'start_time' for initializing the test simulation must be "
                         f"within the test case's year [0, {self.year_end - self.dt:g}] s, got "
                         f"{start:g}."), None
        warm = min(float(warmup_period), start)
        warm = math.floor(warm / self.dt) * self.dt
        t0 = start - warm
        if (self.plant is not None and self._baseline_only and self._origin == t0
                and abs(self.t - start) < 1e-9):
            # the test ran from t0 to start under the embedded baseline alone: a replay from
            # t0 (deterministic) would reach this very state; keep it, start fresh KPIs
            self._history, self._trace, self._ratios, self._tic = {}, {}, [], None
        else:
            if self.plant is not None:
                self.plant.close()
            self.plant = EnergyPlusPlant(
                _building(self.bundle), weather=self.bundle.weather, start=self._utc(t0),
                end=self._utc(self.year_end), dt=self.dt, internal_gains="actuated")
            m = self.plant.reset()
            self._t_zone = float(m.t_zone)
            self.thermostat = self._make_thermostat()
            self._overrides, self._override_c, self._celsius = {}, {}, {}
            self.t = t0
            self._history, self._trace, self._ratios, self._tic = {}, {}, [], None
            while self.t < start - 1e-9:
                self._substep(store=False)
        self._origin, self._baseline_only = t0, True
        self.t = start
        self.end_time = end_time
        # the state at the start: measurements, and the inputs the baseline would apply
        k = self._k(start)
        values = dict(self._current)
        for name, p in self.measurements.items():
            if p.quantity == "zone_air_temperature":
                values[name] = self._t_zone + _K
                self._celsius[name] = self._t_zone
            elif name not in values:
                values[name] = (0.0 if p.quantity == "actuator_power"
                                else self._quantity_now(p, k))
                c = self._celsius_now(p, k)
                if c is not None:
                    self._celsius[name] = c
        for name in self.inputs:
            values.setdefault(name, math.nan)
            values.setdefault(name[:-2] + "_activate", 0.0)
        self._record(values)
        msg = "Test simulation initialized successfully."
        if warm < float(warmup_period):
            msg = (f"WARNING: warmup_period shortened to {warm:g} s (the year starts at 0 and "
                   f"warm-up runs on the {self.dt:g} s step); " + msg)
        return 200, msg, _jsonable(self._state())

    def _ensure(self) -> Reply | None:
        if self.plant is None:
            status, message, _ = self.initialize(0.0, 0.0)
            if status != 200:
                return status, message, None
        return None

    def advance(self, body: Any) -> Reply:
        now = _time.monotonic()
        if not isinstance(body, dict):
            return 400, "Unexpected input: expected a JSON object of input values.", None
        overrides: dict[str, float] = {}
        override_c: dict[str, float] = {}
        warnings: list[str] = []
        for key, value in body.items():
            base = key[:-9] + "_u" if key.endswith("_activate") else key
            if key == "time":
                continue
            if base not in self.inputs or not (key.endswith("_u") or key.endswith("_activate")):
                return 400, f"Unexpected input variable: {key}.", None
            if value is None:
                continue
            if not _is_number(value):
                return 400, (f"Invalid value for {key} - value must be a number but is "
                             f"{type(value).__name__} ({value!r})."), None
        for key, value in body.items():
            if not key.endswith("_u") or value is None:
                continue
            act = body.get(key[:-2] + "_activate")
            if not act:
                continue
            p = self.inputs[key]
            v = float(value)
            lo = -math.inf if p.minimum is None else p.minimum
            hi = math.inf if p.maximum is None else p.maximum
            if not lo <= v <= hi:
                clipped = min(max(v, lo), hi)
                warnings.append(f"WARNING: value {v:g} of {key} is outside [{lo:g}, {hi:g}]; "
                                f"clipped to {clipped:g}")
                v = clipped
            overrides[key] = v
            if p.unit == "K":  # degC exactly as the client meant it (boptest_wire)
                override_c[key] = celsius(value) if v == float(value) else v - _K
        err = self._ensure()
        if err is not None:
            return err
        if self.t >= min(self.end_time, self.year_end) - 1e-9:
            return 200, "End of test case scenario time period reached.", {}
        if self._tic is not None:
            self._ratios.append((now - self._tic) / self.step_s)
        self._overrides, self._override_c = overrides, override_c
        if overrides:
            self._baseline_only = False
        final = min(self.t + self.step_s, self.end_time, self.year_end)
        while self.t < final - 1e-9:
            self._substep(store=True)
        self._tic = _time.monotonic()
        msg = "; ".join(warnings) if warnings else "Advanced simulation successfully."
        return 200, msg, _jsonable(self._state())

    def get_step(self) -> Reply:
        return 200, "Queried the control step successfully.", self.step_s

    def set_step(self, body: Any) -> Reply:
        step = body.get("step") if isinstance(body, dict) else None
        if not _is_number(step):
            return 400, (f"Parameter 'step' expects a number but is {type(step).__name__} "
                         f"({step!r})."), None
        if step < 0:
            return 400, "Parameter 'step': negative values are not supported.", None
        if step == 0 or float(step) % self.dt:
            return 400, (f"Parameter 'step' must be a positive multiple of the test case's "
                         f"simulation step {self.dt:g} s, got {step!r}."), None
        self.step_s = float(step)
        return 200, "Control step set successfully.", {"step": self.step_s}

    def _meta(self, points: dict[str, Any], *, bounded: bool) -> dict[str, Any]:
        out = {}
        for name, p in sorted(points.items()):
            meta: dict[str, Any] = {"Description": p.description, "Unit": p.unit}
            if bounded:
                meta["Minimum"] = p.minimum
                meta["Maximum"] = p.maximum
            out[name] = meta
            if p.signal == "input":
                out[name[:-2] + "_activate"] = (
                    {"Description": f"Activation for {p.description}", "Unit": None,
                     "Minimum": None, "Maximum": None})
        return out

    def get_inputs(self) -> Reply:
        return 200, "Queried the inputs successfully.", self._meta(self.inputs, bounded=True)

    def get_measurements(self) -> Reply:
        return (200, "Queried the measurements successfully.",
                self._meta(self.measurements, bounded=True))

    def get_forecast_points(self) -> Reply:
        return (200, "Queried the forecast points successfully.",
                self._meta(self.forecasts, bounded=False))

    def get_forecast(self, body: Any) -> Reply:
        if not isinstance(body, dict):
            return 400, "Forecast query: expected a JSON object.", None
        names = body.get("point_names")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            return 400, (f"Parameter 'point_names' for the forecast expects a list of point "
                         f"names but is {names!r}."), None
        for n in names:
            if n not in self.forecasts:
                return 400, f"Parameter 'point_names': invalid forecast point {n!r}.", None
        raw = {k: body.get(k) for k in ("horizon", "interval")}
        for label, v in raw.items():
            if not _is_number(v):
                return 400, (f"Parameter '{label}' for the forecast expects a number but is "
                             f"{type(v).__name__} ({v!r})."), None
        horizon, interval = float(raw["horizon"]), float(raw["interval"])  # type: ignore[arg-type]
        if horizon < 0:
            return 400, "Parameter 'horizon' for the forecast cannot be negative.", None
        if interval <= 0:
            return 400, "Parameter 'interval' for the forecast must be positive.", None
        if horizon / interval > 1e5:
            return 400, (f"Parameters 'horizon' / 'interval': at most 100000 points, got "
                         f"{horizon / interval:.0f}."), None
        err = self._ensure()
        if err is not None:
            return err
        times = self.t + np.arange(0.0, horizon + 1e-9, interval)
        times = times[times < self.year_end]
        payload: dict[str, list[float]] = {"time": times.tolist()}
        for n in names:
            p = self.forecasts[n]
            payload[n] = [self._quantity_now(p, self._k(math.floor(t / self.dt) * self.dt))
                          for t in times]
        return 200, "Queried the forecast successfully.", _jsonable(payload)

    def get_results(self, body: Any) -> Reply:
        if not isinstance(body, dict):
            return 400, "Results query: expected a JSON object.", None
        names = body.get("point_names")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            return 400, (f"Parameter 'point_names' for the results expects a list of point "
                         f"names but is {names!r}."), None
        known = set(self._history) - {"time"} | set(self.measurements) | set(self.inputs)
        for n in names:
            if n not in known:
                return 400, f"Parameter 'point_names': {n!r} is not a valid point name.", None
        raw = {k: body.get(k) for k in ("start_time", "final_time")}
        for label, v in raw.items():
            if not _is_number(v):
                return 400, (f"Parameter '{label}' for the results expects a number but is "
                             f"{type(v).__name__} ({v!r})."), None
        t0, t1 = float(raw["start_time"]), float(raw["final_time"])  # type: ignore[arg-type]
        if t1 < t0:
            return 400, (f"Parameter 'final_time' ({t1:g}) for the results is before "
                         f"'start_time' ({t0:g})."), None
        times = np.asarray(self._history.get("time", []), float)
        if times.size == 0 or t0 > times[-1] or t1 < times[0]:
            span = "nothing yet" if times.size == 0 else f"[{times[0]:g}, {times[-1]:g}] s"
            return 400, (f"Parameters 'start_time'/'final_time': [{t0:g}, {t1:g}] is outside "
                         f"the simulated range ({span})."), None
        sel = (times >= t0) & (times <= t1)
        payload = {"time": times[sel].tolist()}
        for n in names:
            arr = np.asarray(self._history.get(n, [math.nan] * times.size), float)
            payload[n] = arr[sel].tolist()
        return 200, "Queried results data successfully.", _jsonable(payload)

    def get_scenario(self) -> Reply:
        # (the OpenAPI document has string values: unset keys are left out)
        return 200, "Queried the scenario successfully.", {
            k: v for k, v in self.scenario.items() if v is not None}

    def set_scenario(self, body: Any) -> Reply:
        if not isinstance(body, dict):
            return 400, "Scenario: expected a JSON object.", None
        for key, value in body.items():
            if key == "electricity_price":
                if value not in self._prices:
                    return 400, (f"Scenario 'electricity_price': expected one of "
                                 f"{sorted(self._prices)}, got {value!r}."), None
            elif key == "time_period":
                days = self.bundle.spec.days
                if value is not None and value not in days:
                    return 400, (f"Scenario 'time_period': expected one of "
                                 f"{[p for p in TIME_PERIODS if p in days]}, got {value!r}."
                                 ), None
            elif key in _UNSUPPORTED_SCENARIO:
                if value not in (None, "none", "None"):
                    return 400, (f"Scenario '{key}': this test case supports only none, got "
                                 f"{value!r}."), None
            else:
                return 400, (f"Scenario: unknown key {key!r}; expected electricity_price, "
                             f"time_period, {', '.join(_UNSUPPORTED_SCENARIO)}."), None
        payload: dict[str, Any] = {}
        if "electricity_price" in body:
            self.scenario["electricity_price"] = body["electricity_price"]
            payload["electricity_price"] = body["electricity_price"]
        if body.get("time_period") is not None:
            day = self.bundle.spec.days[body["time_period"]]
            start = max(day * _DAY - _PERIOD_HALF, 0.0)
            status, message, state = self.initialize(start, _WARMUP,
                                                     end_time=start + 2 * _PERIOD_HALF)
            if status != 200:
                return status, message, None
            self.scenario["time_period"] = body["time_period"]
            payload["time_period"] = state
        return 200, "Scenario set successfully.", payload

    def get_kpis(self) -> Reply:
        from semantic_mpc.services.boptest.kpis import boptest_kpis

        tr = self._trace
        frame = pd.DataFrame({k: v for k, v in tr.items() if k != "time"},
                             index=pd.DatetimeIndex(tr.get("time", []), tz="UTC"))
        if frame.empty:
            frame = pd.DataFrame({c: [] for c in ("t_zone", "t_lower", "t_upper", "occupied",
                                                  "price", "p_el")},
                                 index=pd.DatetimeIndex([], tz="UTC"))
        kpis = boptest_kpis(frame, dt=self.dt, floor_area=self.area,
                            emission_factor=self.bundle.spec.emission_factor,
                            time_ratios=self._ratios)
        return 200, "Queried KPIs successfully.", kpis

    def loads(self) -> tuple[np.ndarray, np.ndarray]:
        """Delivered heating and cooling power [W] of each plant step since ``initialize``."""
        return (np.asarray(self._trace.get("q_heat", []), float),
                np.asarray(self._trace.get("q_cool", []), float))

    def close(self) -> None:
        if self.plant is not None:
            self.plant.close()
            self.plant = None


def _building(bundle: CaseBundle) -> Any:
    from semantic_mpc.buildings import bestest_case

    return bestest_case(bundle.spec.case, site=bundle.spec.site)


def _jsonable(obj: Any) -> Any:
    """NaN/inf -> None (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def baseline_days(bundle: CaseBundle) -> dict[str, int]:
    """Run the case's year under its embedded baseline and apply
    :func:`~semantic_mpc.services.boptest.scenarios.derive_days` (BOPTEST's period rule)."""
    from semantic_mpc.services.boptest.scenarios import derive_days

    emu = Emulator(bundle)
    try:
        status, message, _ = emu.initialize(0.0, 0.0)
        if status != 200:
            raise ConfigError(f"baseline_days: {message}")
        emu.step_s = 86400.0
        while True:
            status, message, payload = emu.advance({})
            if status != 200:
                raise ConfigError(f"baseline_days: {message}")
            if not payload:
                break
        heat, cool = emu.loads()
    finally:
        emu.close()
    return derive_days(heat, cool, dt=emu.dt)
