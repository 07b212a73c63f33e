"""The loop's side of the time-series store: buffered writes by point ID, and the SI's
training window kept in memory.

The window is the store's content by the graph's sensor and actuator IDs (the paper's
architecture: the identification learns from the measurements in the store). It is extended
write-through with what this loop writes, and from the store with only the points it does not
hold yet — all of them after a resume, none while a run writes every point itself — so a step
costs no store round trip; writes are batched (every ``flush_every`` steps and at each
checkpoint).

Store outages: a write that fails (:class:`~semantic_mpc.errors.TimeseriesError`, e.g. InfluxDB
down or a DuckDB file locked) keeps its points in the buffer (at most ``max_buffer`` points)
and is retried at the next flush, with a back-off between attempts; the window needs no read,
so the loop runs on. At the end of a run (``flush(final=True)``) the loop waits for the store,
retrying, up to ``outage_limit`` seconds from the outage's start; a store that does not come
back within it raises :class:`StoreOutage` naming the store, and the run stops with its last
consistent checkpoint (``semantic-mpc run --resume``).
"""

from __future__ import annotations

import logging
import time as _time
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.control.controller import Window
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import LoopError, TimeseriesError

__all__ = ["StoreIO", "StoreOutage", "open_store", "point_ids"]

log = logging.getLogger(__name__)


class StoreOutage(LoopError):
    """The time-series store stayed unreachable longer than the outage limit."""


def open_store(url: str) -> Any:
    """The time-series store at ``url`` (the folder of a DuckDB file is created)."""
    from pathlib import Path

    from semantic_mpc.config import parse_timeseries_url
    from semantic_mpc.timeseries import open_timeseries_store

    p = parse_timeseries_url(url)
    if p.kind == "duckdb" and p.location != ":memory:":
        Path(p.location).parent.mkdir(parents=True, exist_ok=True)
    return open_timeseries_store(url)


def point_ids(setup: ControllerSetup) -> dict[str, Any]:
    """The graph's IDs of the points the loop writes: temperature, set-points, occupancy and
    one per actuator (``<zone>.<kind>.u`` where the graph names none)."""
    sensors = dict(setup.sensors)
    if "temperature" not in sensors:
        raise LoopError(f"zone {setup.zone!r}: the graph names no temperature sensor "
                        "(ControllerSetup.sensors['temperature']); the loop cannot store its "
                        "measurements")
    return {"temperature": sensors["temperature"], "set_point_heat": sensors.get("set_point_heat"),
            "set_point_cool": sensors.get("set_point_cool"),
            "occupancy": sensors.get("occupancy"),
            "actuators": [a.point or f"{setup.zone}.{a.kind}.u" for a in setup.actuators]}


class StoreIO:
    """Buffered writes to the store and the in-memory SI window (a :class:`History`).

    ``times`` are the run's step starts (n + 1 values, the last is the run's end);
    ``disturbances`` holds ``t_amb``, ``solar``, ``q_int`` over the run (the window's inputs).
    """

    def __init__(self, store: Any, *, setup: ControllerSetup, times: pd.DatetimeIndex,
                 disturbances: Any, name: str = "the time-series store",
                 outage_limit: float = 300.0, max_buffer: int = 2_000_000,
                 retry_backoff: tuple[float, float] = (1.0, 30.0)) -> None:
        self.store = store
        self.name = name
        self.outage_limit = float(outage_limit)
        self.max_buffer = int(max_buffer)
        self.retry_backoff = retry_backoff
        self._down_since: float | None = None
        self._next_try = 0.0
        self._tries = 0
        self.n_outages = 0
        self.times = times
        self._stamps = list(times)  # times[k] without a pandas lookup per point written
        self.dt = setup.dt
        self.dist = disturbances
        ids = point_ids(setup)
        self.temp_id: str = ids["temperature"]
        self.heat_id: str | None = ids["set_point_heat"]
        self.cool_id: str | None = ids["set_point_cool"]
        self.occ_id: str | None = ids["occupancy"]
        self.act_ids: list[str] = ids["actuators"]
        self._ids: list[str] = []
        self._ts: list[pd.Timestamp] = []
        self._vals: list[float] = []
        self.skip_before: pd.Timestamp | None = None  # on resume: the store already holds these
        n = len(times)
        self._t_zone = np.full(n, np.nan)  # the window, read back from the store
        self._u = np.full((n, len(self.act_ids)), np.nan)
        self._read_to = 0  # rows before this index are complete in memory
        self._have_t = np.zeros(n, dtype=bool)  # rows whose temperature the loop wrote
        self._have_u = np.zeros(n, dtype=bool)  # rows whose commands the loop wrote
        self.n_writes = self.n_reads = self.points_read = 0
        self.t_write = self.t_read = 0.0

    # -- writes ------------------------------------------------------------------------------
    def add(self, ident: str | None, ts: pd.Timestamp, value: float) -> None:
        if ident is not None and (self.skip_before is None or ts >= self.skip_before):
            self._ids.append(ident)
            self._ts.append(ts)
            self._vals.append(float(value))

    @property
    def pending(self) -> int:
        """Points buffered and not yet in the store."""
        return len(self._ids)

    def flush(self, *, final: bool = False) -> bool:
        """Write the buffer; True when the store holds every point. During an outage the
        points stay buffered (``final``: wait for the store up to the outage limit)."""
        while self._ids:
            now = _time.monotonic()
            if self._down_since is not None and now < self._next_try and not final:
                return False  # backing off
            if self._down_since is not None and now < self._next_try:
                _time.sleep(self._next_try - now)
            t0 = _time.perf_counter()
            df = pd.DataFrame({"timeseries_id": self._ids,
                               "timestamp": pd.DatetimeIndex(self._ts),
                               "value": np.asarray(self._vals, dtype=float)})
            try:
                self.store.write(df)
            except TimeseriesError as exc:
                self.t_write += _time.perf_counter() - t0
                self._outage(exc)
                if not final:
                    return False
                continue
            if self._down_since is not None:
                log.warning("%s is back after %.0f s; %d buffered points written", self.name,
                            _time.monotonic() - self._down_since, len(self._ids))
            self._down_since, self._tries = None, 0
            self._ids, self._ts, self._vals = [], [], []
            self.n_writes += 1
            self.t_write += _time.perf_counter() - t0
        return True

    def _outage(self, exc: Exception) -> None:
        now = _time.monotonic()
        if self._down_since is None:
            self._down_since = now
            self.n_outages += 1
            log.warning("%s is unreachable (%s); buffering the points and retrying", self.name,
                        exc)
        down = now - self._down_since
        if down > self.outage_limit or len(self._ids) > self.max_buffer:
            why = (f"unreachable for {down:.0f} s (limit {self.outage_limit:g} s)"
                   if down > self.outage_limit else
                   f"{len(self._ids)} points buffered (limit {self.max_buffer})")
            raise StoreOutage(f"{self.name}: {why}: {exc}")
        self._tries += 1
        lo, hi = self.retry_backoff
        self._next_try = now + min(hi, lo * 2 ** (self._tries - 1))

    def record_state(self, k: int, t_meas: float) -> None:
        """Write the measured temperature of step k (buffered) and keep it in the window."""
        self.add(self.temp_id, self._stamps[k], t_meas)
        self._t_zone[k] = t_meas
        self._have_t[k] = True

    def record_commands(self, k: int, u: np.ndarray) -> None:
        """Write the commands of step k (buffered) and keep them in the window."""
        ts = self._stamps[k]
        for ident, v in zip(self.act_ids, u, strict=True):
            self.add(ident, ts, v)
        self._u[k] = u
        self._have_u[k] = True

    # -- reads -------------------------------------------------------------------------------
    def _extend(self, k: int) -> None:
        """Complete the window up to step k (temperature) / k-1 (commands): from memory where
        this loop wrote the points, else from the store (rows ``_read_to .. k``)."""
        i0 = self._read_to
        if self._have_t[i0:k + 1].all() and self._have_u[i0:k].all():
            self._read_to = k
            return
        if not self.flush(final=True):
            raise LoopError(f"{self.name}: cannot read the window while points are pending")
        t0 = _time.perf_counter()
        i0 = self._read_to
        ids = list(dict.fromkeys([self.temp_id, *self.act_ids]))
        frame = self.store.read_many(ids, self.times[i0],
                                     self.times[k] + pd.Timedelta(seconds=self.dt / 2))
        frame = frame.reindex(self.times[i0:k + 1])
        t = frame[self.temp_id].to_numpy(dtype=float)
        u = frame[self.act_ids].to_numpy(dtype=float)
        keep_t = self._have_t[i0:k + 1]
        keep_u = self._have_u[i0:k + 1]
        self._t_zone[i0:k + 1] = np.where(keep_t, self._t_zone[i0:k + 1], t)
        self._u[i0:k + 1] = np.where(keep_u[:, None], self._u[i0:k + 1], u)
        self.points_read += int(np.isfinite(frame.to_numpy(dtype=float)).sum())
        # the commands of step k are written after this read: row k is read again next time
        self._read_to = k
        self.n_reads += 1
        self.t_read += _time.perf_counter() - t0

    def window(self, k: int, n: int) -> Window:
        """The n steps before k (states k-n..k, commands k-n..k-1)."""
        self._extend(k)
        i0 = k - n
        d = self.dist
        return Window(t_zone=self._t_zone[i0:k + 1].copy(), u=self._u[i0:k].copy(),
                      t_amb=d.t_amb[i0:k], solar=d.solar[i0:k], q_int=d.q_int[i0:k])

    def last_step(self) -> int:
        """Index of the step after the store's last temperature sample (0 when empty)."""
        s = self.store.read(self.temp_id, self.times[0], self.times[-1])
        if s is None or len(s) == 0:
            return 0
        last = s.index.max()
        return int(round((last - self.times[0]).total_seconds() / self.dt)) + 1

    def read_commands(self, k: int) -> np.ndarray:
        """Commands u (k, m) of steps 0..k-1 from the store."""
        if k == 0:
            return np.zeros((0, len(self.act_ids)))
        self._extend(k)
        return self._u[:k].copy()
