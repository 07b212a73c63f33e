"""The services' library side, without HTTP: the app context (stores, setups, settings), the
MPC service's per-zone runtime (:class:`ZoneRuntime`), the wall-clock :class:`Scheduler`, and
bounded time parsing. Errors are :class:`ServiceError` carrying the HTTP status the routers
answer with (the CLI prints the message).

A step at time t (``POST /zones/{zone}/step``, ``semantic-mpc control step``, the scheduler):

1. the zone's temperature at t: from the request, written to the store under the graph's
   sensor ID, or else read back from the store (the latest sample in (t - dt, t]);
2. the forecasts over N_c steps from the sources the graph names;
3. the controller step: event-triggered identification over a window read from the store by
   the graph's sensor and actuator IDs (states and commands) and the forecast service
   (disturbances); the economic MPC; the fallback chain;
4. the commands written to the store under the actuator point IDs at t, and to the field
   where the graph says so (:mod:`semantic_mpc.services.field`: BACnet objects, a BOPTEST
   test);
5. the controller's state saved (``<state_dir>/<zone>.json``, atomically) and the step
   appended to ``<zone>.steps.jsonl``: a restarted service continues bit-identically.

The first step fixes the zone's step grid (its ``epoch``); later times must lie on it. A step
repeated at the time of the last one returns the recorded answer (a client retrying after a
restart gets the same commands); a time before it is a 409.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import threading
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.choices import DEFAULT_CAPACITY_MODE
from semantic_mpc.control.controller import Disturbance, Horizon, MPCController, Window
from semantic_mpc.control.options import MPCControllerOptions
from semantic_mpc.errors import GraphError, SemanticMPCError

__all__ = ["Scheduler", "ServiceContext", "ServiceError", "ZoneRuntime", "fail", "finite",
           "next_tick", "parse_time", "runtime_of", "short"]

log = logging.getLogger(__name__)
_KEEP = 2016  # steps kept in memory for the page (7 days of 5 min)


class ServiceError(SemanticMPCError):
    """A request the services refuse: ``status`` is the HTTP status (404 unknown zone, 409
    conflicts with the zone's state, 422 invalid argument); the message names the argument."""

    def __init__(self, message: str, *, status: int = 422) -> None:
        super().__init__(message)
        self.status = status


#: times the services accept (pandas' range is 1677..2262; beyond that is a typo)
TIME_RANGE = (pd.Timestamp("1900-01-01T00:00:00Z"), pd.Timestamp("2200-01-01T00:00:00Z"))
_MAX_DETAIL = 300  # characters of an error message (inputs are never echoed whole)


def short(text: str) -> str:
    """One line, at most a few hundred characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= _MAX_DETAIL else line[:_MAX_DETAIL - 1] + "…"


def fail(exc: Exception) -> ServiceError:
    """A library error as a 4xx: 404 for an unknown zone, else 422."""
    if isinstance(exc, ServiceError):
        return exc
    msg = str(exc)
    low = msg.lower()
    status = 404 if isinstance(exc, GraphError) and "zone" in low and "not found" in low else 422
    return ServiceError(short(msg), status=status)


def parse_time(value: str, argument: str) -> pd.Timestamp:
    """An ISO 8601 time with a UTC offset (or ``Z``), within 1900..2200, as UTC."""
    try:
        t = pd.Timestamp(value)
    except (ValueError, TypeError, OverflowError):
        raise ServiceError(status=422, message=short(
            f"{argument}: expected an ISO 8601 time with a UTC offset, got {value!r}")) from None
    if t is pd.NaT or not isinstance(t, pd.Timestamp):
        raise ServiceError(status=422, message=short(f"{argument}: not a time: {value!r}"))
    if t.tzinfo is None:
        raise ServiceError(status=422, message=short(
            f"{argument}: {value!r} has no UTC offset (add 'Z' or '+01:00')"))
    t = t.tz_convert("UTC")
    if not TIME_RANGE[0] <= t < TIME_RANGE[1]:
        raise ServiceError(status=422, message=short(
            f"{argument}: {value!r} is outside the supported range 1900..2200"))
    return t


def finite(x: Any) -> float | None:
    """A JSON-able float (None for NaN/inf/None)."""
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


@dataclass(kw_only=True)
class ServiceContext:
    """The app's state: the stores, one setup per zone (cached), the settings."""

    graph_url: str
    timeseries_url: str | None = None
    token: str | None = field(default=None, repr=False)
    protect_reads: bool = False
    max_body_bytes: int = 65536
    state_dir: Path | None = None
    data_dir: Path | None = None
    capacity_mode: str = DEFAULT_CAPACITY_MODE
    #: the configuration's ``[services]`` (field outputs: BACnet priority, BOPTEST test)
    field_settings: Any = None
    #: hand the field back at close (the server: yes; a one-off ``control step``: its
    #: commands stay in force at their priority until the next step writes new ones)
    relinquish_at_close: bool = True
    graph: Any = None
    timeseries: Any = None
    lock: threading.RLock = field(default_factory=threading.RLock)
    ts_lock: threading.RLock = field(default_factory=threading.RLock)
    setups: dict[str, Any] = field(default_factory=dict)
    iris: dict[str, str] = field(default_factory=dict)
    runtimes: dict[str, Any] = field(default_factory=dict)
    shacl: dict[str, Any] | None = None

    def open(self) -> None:
        """Open the stores (again, after :meth:`close`)."""
        from semantic_mpc.graph.store import open_graph_store

        if self.graph is not None:
            return

        self.graph = open_graph_store(self.graph_url)
        if self.timeseries_url:
            from semantic_mpc.loop.storeio import open_store

            self.timeseries = open_store(self.timeseries_url)

    def close(self) -> None:
        for rt in list(self.runtimes.values()):
            rt.close(relinquish=self.relinquish_at_close)
        self.runtimes.clear()  # they hold the store; restored from their files on next use
        if self.timeseries is not None:
            self.timeseries.close()
            self.timeseries = None
        if self.graph is not None:
            self.graph.close()
            self.graph = None

    def zone_iri(self, zone: str) -> str:
        """The zone's IRI (by IRI, local name or label; bound, never formatted)."""
        from semantic_mpc.graph.store import resolve_zone

        with self.lock:
            if zone not in self.iris:
                try:
                    self.iris[zone] = str(resolve_zone(self.graph, zone))
                except SemanticMPCError as exc:
                    raise fail(exc) from None
            return self.iris[zone]

    def setup(self, zone: str) -> Any:
        """The zone's ControllerSetup from the graph (cached per IRI)."""
        from semantic_mpc.integration.setup import controller_setup

        iri = self.zone_iri(zone)
        with self.lock:
            if iri not in self.setups:
                try:
                    self.setups[iri] = controller_setup(
                        self.graph, iri, capacity_mode=self.capacity_mode,
                        base_dir=self.data_dir)
                except SemanticMPCError as exc:
                    raise fail(exc) from None
            return self.setups[iri]


def _safe(zone: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", zone)[-120:] or "zone"


class StoreHistory:
    """The SI window read back from the time-series store (a ``History``)."""

    def __init__(self, rt: ZoneRuntime) -> None:
        self.rt = rt

    def window(self, k: int, n: int) -> Window:
        from semantic_mpc.forecast.service import forecast

        rt = self.rt
        dt = rt.setup.dt
        assert rt.epoch is not None
        t0 = rt.epoch + pd.Timedelta(seconds=(k - n) * dt)
        grid = pd.date_range(t0, periods=n + 1, freq=pd.Timedelta(seconds=dt))
        ids = list(dict.fromkeys([rt.temp_id, *rt.act_ids]))
        with rt.ctx.ts_lock:
            frame = rt.store.read_many(ids, grid[0], grid[-1] + pd.Timedelta(seconds=dt / 2))
        frame = frame.reindex(grid)
        m = len(rt.act_ids)
        if n == 0:
            z = np.zeros(0)
            return Window(t_zone=frame[rt.temp_id].to_numpy(float), u=np.zeros((0, m)),
                          t_amb=z, solar=z, q_int=z)
        fc = forecast(rt.setup, grid[0], n * dt, data_dir=rt.ctx.data_dir).iloc[:n]
        return Window(t_zone=frame[rt.temp_id].to_numpy(float),
                      u=frame[rt.act_ids].to_numpy(float)[:n],
                      t_amb=fc["t_amb"].to_numpy(float), solar=fc["solar"].to_numpy(float),
                      q_int=fc["q_int"].to_numpy(float))


class ZoneRuntime:
    """The MPC service's state of one zone (see the module docstring)."""

    def __init__(self, ctx: ServiceContext, zone: str, *,
                 options: MPCControllerOptions | None = None) -> None:
        from semantic_mpc.loop.storeio import point_ids

        if ctx.timeseries is None:
            raise ServiceError(status=409, message="the MPC service needs a time-series "
                                "store (timeseries in the project configuration)")
        self.ctx = ctx
        self.setup = ctx.setup(zone)
        self.zone = self.setup.zone
        self.options = options or MPCControllerOptions()
        self.ctrl = MPCController(self.setup, options=self.options)
        self.setup = self.ctrl.setup  # with the options' overrides
        self.store = ctx.timeseries
        try:
            ids = point_ids(self.setup)
        except SemanticMPCError as exc:
            raise fail(exc) from None
        self.temp_id: str = ids["temperature"]
        self.act_ids: list[str] = ids["actuators"]
        self.kinds = [a.kind for a in self.setup.actuators]
        self.p_max = np.abs(np.array([a.q_max for a in self.setup.actuators]))
        self.epoch: pd.Timestamp | None = None
        self.k: int | None = None
        self.last: dict[str, Any] | None = None
        self.kpis = {"steps": 0.0, "energy_kwh": 0.0, "cost": 0.0, "discomfort_kh": 0.0,
                     "occupied_discomfort_kh": 0.0}
        self.records: list[dict[str, Any]] = []
        self.lock = threading.Lock()
        self.history = StoreHistory(self)
        from semantic_mpc.services.field import field_output

        try:  # where the graph says the commands go besides the store (BACnet, BOPTEST)
            self.field = field_output(ctx.graph, self.setup, ctx.field_settings)
        except SemanticMPCError as exc:
            raise fail(exc) from None
        self.state_path: Path | None = None
        if ctx.state_dir is not None:
            ctx.state_dir.mkdir(parents=True, exist_ok=True)
            self.state_path = ctx.state_dir / f"{_safe(self.zone)}.json"
            self._load()

    # -- persistence ---------------------------------------------------------------------------
    @property
    def _steps_path(self) -> Path | None:
        return None if self.state_path is None else self.state_path.with_suffix(".steps.jsonl")

    def _load(self) -> None:
        p = self.state_path
        if p is None or not p.is_file():
            return
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
            self.ctrl.restore(data["controller"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ServiceError(status=409, message=short(
                f"{p}: cannot restore the zone's state ({exc}); move the file away to start "
                "afresh")) from None
        self.epoch = pd.Timestamp(data["epoch"]) if data.get("epoch") else None
        self.k = data.get("k")
        self.last = data.get("last")
        self.kpis.update(data.get("kpis", {}))
        sp = self._steps_path
        if sp is not None and sp.is_file():
            lines = sp.read_text(encoding="utf-8").splitlines()[-_KEEP:]
            self.records = [json.loads(x) for x in lines if x.strip()]
        log.info("zone %s: restored at step %s from %s", self.zone, self.k, p)

    def _save(self, record: dict[str, Any]) -> None:
        state = self.ctrl.state()
        if self.state_path is not None:
            data = {"zone": self.zone, "epoch": None if self.epoch is None
                    else self.epoch.isoformat(), "k": self.k, "last": self.last,
                    "kpis": self.kpis, "controller": state,
                    "options": {k: v for k, v in vars(self.options).items()}}
            tmp = self.state_path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(data), encoding="utf-8")
            os.replace(tmp, self.state_path)
            sp = self._steps_path
            assert sp is not None
            with sp.open("a", encoding="utf-8") as f:
                f.write(json.dumps(record) + "\n")
        # continue from what was saved, as a restarted service will (bit-identical)
        self.ctrl.restore(json.loads(json.dumps(state)))

    def reset(self) -> None:
        """Forget the zone's state (a fresh controller, a new step grid)."""
        with self.lock:
            self.ctrl = MPCController(self.ctx.setup(self.zone), options=self.options)
            self.epoch = self.k = self.last = None
            self.records = []
            self.kpis = dict.fromkeys(self.kpis, 0.0)
            if self.field is not None:
                self.field.close()  # BACnet: commands relinquished
            for p in (self.state_path, self._steps_path):
                if p is not None and p.exists():
                    p.unlink()

    def close(self, *, relinquish: bool = True) -> None:
        """Close the field output; ``relinquish``: hand the field back first (BACnet
        commands relinquished: the device's own control)."""
        if self.field is not None:
            self.field.close(relinquish=relinquish)

    def _write_field(self, time: pd.Timestamp, u: np.ndarray) -> dict[str, Any] | None:
        """The step's commands to the field output; a failure is reported, not raised."""
        f = self.field
        if f is None:
            return None
        out: dict[str, Any] = {"kind": f.kind, "target": f.target, "written": False,
                               "error": None}
        try:
            with self.ctx.ts_lock:
                out.update(f.write(time=time, u=[float(x) for x in u], dt=self.setup.dt,
                                   store=self.store, temp_id=self.temp_id))
            out["written"] = True
        except SemanticMPCError as exc:
            out["error"] = short(str(exc))
            log.warning("zone %s at %s: writing the commands to %s failed: %s", self.zone,
                        time.isoformat(), f.target, exc)
        return out

    # -- the step ------------------------------------------------------------------------------
    def _measurement(self, t: pd.Timestamp, t_zone: float | None) -> float:
        dt = self.setup.dt
        with self.ctx.ts_lock:
            if t_zone is not None:
                self.store.write(pd.DataFrame({"timeseries_id": [self.temp_id],
                                               "timestamp": [t], "value": [float(t_zone)]}))
                return float(t_zone)
            s = self.store.read(self.temp_id, t - pd.Timedelta(seconds=dt) +
                                pd.Timedelta(microseconds=1), t + pd.Timedelta(microseconds=1))
        if s is None or len(s) == 0:
            raise ServiceError(status=409, message=short(
                f"{self.temp_id}: no measurement in ({(t - pd.Timedelta(seconds=dt)).isoformat()}"
                f", {t.isoformat()}] in the time-series store; give t_zone or write the sensor"))
        return float(s.iloc[-1])

    def latest_time(self) -> pd.Timestamp:
        """The time of the zone's latest temperature sample in the store."""
        with self.ctx.ts_lock:
            try:
                last = self.store.latest(self.temp_id)
            except SemanticMPCError:
                last = None
        ts = getattr(last, "timestamp", None)
        if ts is None or pd.isna(ts):
            raise ServiceError(status=409, message=short(
                f"time: the store holds no sample of {self.temp_id}; give the step's time"))
        t = pd.Timestamp(ts)
        return t.tz_localize("UTC") if t.tzinfo is None else t.tz_convert("UTC")

    def step(self, time: pd.Timestamp | None, t_zone: float | None = None) -> dict[str, Any]:
        from semantic_mpc.control.comfort import comfort_bounds
        from semantic_mpc.forecast.service import forecast

        if time is None:
            if t_zone is not None:
                raise ServiceError(status=422, message="time: required when t_zone is "
                                                            "given")
            time = self.latest_time()
        with self.lock:
            dt = self.setup.dt
            if self.epoch is None:
                k = 0
            else:
                off = (time - self.epoch).total_seconds() / dt
                k = int(round(off))
                if abs(off - k) > 1e-6:
                    raise ServiceError(status=422, message=short(
                        f"time: {time.isoformat()} is not on the zone's step grid (every "
                        f"{dt:g} s from {self.epoch.isoformat()})"))
                if self.k is not None and k == self.k and self.last is not None:
                    return {**self.last, "replayed": True}
                if self.k is not None and k < self.k:
                    raise ServiceError(status=409, message=short(
                        f"time: {time.isoformat()} is before the zone's last step "
                        f"({self.last['time'] if self.last else '?'}); reset the zone's state "
                        "to go back"))
            meas = self._measurement(time, t_zone)
            n_c = self.ctrl.n_c
            try:
                fc = forecast(self.setup, time, n_c * dt, data_dir=self.ctx.data_dir)
                horizon = Horizon.from_forecast(self.setup, fc, n=n_c)
            except (SemanticMPCError, ValueError, OverflowError) as exc:
                raise fail(exc) from None
            now = Disturbance(t_amb=float(horizon.t_amb[0]), solar=float(horizon.solar[0]),
                              q_int=float(horizon.q_int[0]))
            if self.epoch is None:
                self.epoch = time
            try:
                dec = self.ctrl.step(k=k, time=time, t_zone=meas, horizon=horizon, now=now,
                                     history=self.history)
            except SemanticMPCError as exc:
                raise fail(exc) from None
            u = np.asarray(dec.u, dtype=float)
            with self.ctx.ts_lock:
                self.store.write(pd.DataFrame({"timeseries_id": self.act_ids,
                                               "timestamp": [time] * len(self.act_ids),
                                               "value": u}))
            field_write = self._write_field(time, u)
            res = dec.mpc
            planned = res is not None and res.success
            times_pred = pd.date_range(time, periods=n_c + 1, freq=pd.Timedelta(seconds=dt))
            out = {
                "zone": self.zone, "time": time.isoformat(), "k": k, "status": dec.status,
                "message": dec.message or ("" if planned else "no plan"),
                "t_zone": meas, "actuators": self.kinds, "points": self.act_ids,
                "u": [float(x) for x in u],
                "setpoints": None if dec.setpoints is None else [float(x)
                                                                 for x in dec.setpoints],
                "t_pred": [float(x) for x in res.t_pred] if planned and res is not None
                else None,
                "times_pred": [t.isoformat() for t in times_pred] if planned else None,
                "pred_1": finite(dec.pred_1), "pred_nc": finite(dec.pred_nc),
                "si": bool(dec.si), "si_eligible": bool(dec.si_eligible),
                "si_accepted": bool(dec.si_accepted),
                "rmse": finite(dec.rmse), "threshold": finite(dec.threshold),
                "theta": [float(x) for x in dec.theta], "fallback": dec.fallback,
                "solve_ms": finite(dec.solve_ms),
                "cost": finite(res.cost) if planned and res is not None else None,
                "field": field_write, "replayed": False}
            # the service's running tally (at the step starts)
            lo, hi, occ = comfort_bounds(self.setup, pd.DatetimeIndex([time]))
            e_kwh = float(self.p_max @ u) * dt / 3.6e6
            miss = max(0.0, float(lo[0]) - meas, meas - float(hi[0])) * dt / 3600.0
            kp = self.kpis
            kp["steps"] += 1
            kp["energy_kwh"] += e_kwh
            kp["cost"] += e_kwh * float(horizon.price[0])
            kp["discomfort_kh"] += miss
            if bool(np.asarray(occ)[0]):
                kp["occupied_discomfort_kh"] += miss
            record = {"time": out["time"], "t_zone": meas, "t_lower": float(lo[0]),
                      "t_upper": float(hi[0]), "u": out["u"], "theta": out["theta"],
                      "si": out["si"], "si_accepted": out["si_accepted"], "rmse": out["rmse"],
                      "threshold": out["threshold"], "price": float(horizon.price[0]),
                      "t_amb": float(horizon.t_amb[0]), "status": out["status"]}
            self.records.append(record)
            del self.records[:-_KEEP]
            self.k = k
            self.last = out
            self._save(record)
            return out

    def summary(self) -> dict[str, Any]:
        return {"zone": self.zone, "epoch": None if self.epoch is None
                else self.epoch.isoformat(), "k": self.k, "last": self.last,
                "n_si": int(self.ctrl.n_si), "kpis": {k: finite(v) for k, v in self.kpis.items()}}


def runtime_of(ctx: ServiceContext, zone: str) -> ZoneRuntime:
    """The zone's runtime (created, and restored from its state file, on first use)."""
    iri = ctx.zone_iri(zone)
    with ctx.lock:
        rt = ctx.runtimes.get(iri)
        if rt is None:
            rt = ctx.runtimes[iri] = ZoneRuntime(ctx, iri)
        return rt


def next_tick(now: float, dt: float) -> float:
    """The scheduler's next step instant [s since the epoch]: the current multiple of dt if it
    began less than a second ago, else the next one."""
    tick = math.floor(now / dt + 1e-9) * dt
    return tick if now - tick < 1.0 else tick + dt


class Scheduler:
    """Steps the given zones every dt on the wall clock (at the UTC multiples of dt), reading
    the measurements from the store. Runs in a daemon thread; ``stop()`` ends it."""

    def __init__(self, ctx: ServiceContext, zones: list[str], *,
                 clock: Any = None) -> None:
        self.ctx = ctx
        self.zones = zones
        self._clock = clock or _time.time  # seconds since the epoch (tests pass their own)
        self.steps: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="mpc-scheduler", daemon=True)
        self.errors: list[str] = []

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)

    def _run(self) -> None:
        while not self._stop.is_set():
            dts = [runtime_of(self.ctx, z).setup.dt for z in self.zones]
            dt = min(dts) if dts else 300.0
            now = float(self._clock())
            nxt = next_tick(now, dt)
            if self._stop.wait(max(0.0, nxt - now)):
                return
            t = pd.Timestamp(nxt, unit="s", tz="UTC")
            for z in self.zones:
                try:
                    runtime_of(self.ctx, z).step(t)
                    self.steps.append(f"{z} {t.isoformat()}")
                except SemanticMPCError as exc:
                    self.errors.append(f"{z}: {exc}")
                    log.warning("scheduler: zone %s at %s: %s", z, t.isoformat(), exc)
            if not self._stop.is_set():
                self._stop.wait(1.0)  # past this step's instant before the next computation
