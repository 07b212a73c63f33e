"""A BOPTEST client plant: drive any BOPTEST(-compatible) server over its REST API.

``reset`` selects the test case (``POST /testcases/{testcase}/select``), sets the price
scenario, initialises at the plant's start (``PUT /initialize``) and sets the control step
(``PUT /step``) to ``dt``. Each ``step`` posts the controller's commands to ``/advance``: the
actuator shares (``power`` mode) and/or the set-points (``setpoint`` mode) on the inputs the
graph names for them (:class:`~semantic_mpc.integration.boptest.BoptestRoles`), each with its
``_activate`` flag; a step without a command leaves the case's embedded baseline in control
(the loop's warm-up, whose commands say ``baseline``). A command with set-points (``setpoint`` mode) writes only the
set-points, for the case's thermostat to track; otherwise the shares are written. At the
first commanded step after baseline steps, the test is
re-initialised there with those steps as BOPTEST's warm-up, so that the server's KPIs cover the
commanded steps only. ``close`` reads ``/kpi`` (:attr:`BoptestPlant.boptest_kpis`) and stops
the test.

Time: BOPTEST's seconds from midnight, 1 January of ``year`` in local standard time
(``utc_offset`` hours), default the year of the plant's start.
"""

from __future__ import annotations

import http.client
import math
import select
from typing import Any
from urllib.parse import urlsplit

import pandas as pd

from semantic_mpc.errors import PlantError, ValidationError
from semantic_mpc.integration.boptest_wire import Kelvin, celsius, dumps, loads
from semantic_mpc.plant.base import Command, Measurement, Plant, check_period

__all__ = ["BoptestPlant", "boptest_plant", "command_body", "parse_boptest_options"]

_JSON_HEADERS = {"Content-Type": "application/json", "Accept": "application/json"}


class _Connection:
    """One keep-alive HTTP/1.1 connection to the server (stdlib ``http.client``: on this
    machine ~0.7-1.5 ms less per request than httpx, which matters at one request per step).
    A connection the server closed while idle is reopened before the next request, so that a
    request is never sent twice."""

    def __init__(self, url: str, timeout: float) -> None:
        parts = urlsplit(url)
        self._cls = (http.client.HTTPSConnection if parts.scheme == "https"
                     else http.client.HTTPConnection)
        self._host, self._port = parts.hostname or "", parts.port
        self._base = parts.path.rstrip("/")
        self._timeout = timeout
        self._conn: http.client.HTTPConnection | None = None

    def request(self, method: str, path: str, body: bytes | None) -> tuple[int, bytes]:
        conn = self._conn
        if conn is not None and conn.sock is not None and \
                select.select([conn.sock], [], [], 0)[0]:
            conn.close()  # readable while idle: the server closed it (keep-alive timeout)
        if conn is None:
            conn = self._conn = self._cls(self._host, self._port, timeout=self._timeout)
        try:
            conn.request(method, self._base + path, body=body, headers=_JSON_HEADERS)
            r = conn.getresponse()
            data = r.read()
        except BaseException:
            conn.close()
            raise
        if r.will_close:
            conn.close()
        return r.status, data

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None


class BoptestPlant(Plant):
    """A BOPTEST test case as a plant (see the module docstring).

    ``roles`` (:class:`~semantic_mpc.integration.boptest.BoptestRoles`) names the zone
    temperature measurement and the inputs; ``measurements`` maps optional quantities
    (``outdoor_air_temperature``, ``global_horizontal_irradiance``) to point names.

    ``Measurement.extras``: ``boptest_time`` [s], and ``u_0`` .. ``u_{m-1}`` the actuator
    shares the case applied over the step (the loop stores and costs those).
    """

    def __init__(self, *, url: str, testcase: str, roles: Any, start: Any, end: Any,
                 dt: float, utc_offset: float, year: int | None = None,
                 electricity_price: str | None = None,
                 measurements: dict[str, str] | None = None, timeout: float = 300.0
                 ) -> None:
        super().__init__()
        self.start, self.end, self.dt, self.n_steps = check_period(start=start, end=end, dt=dt)
        if not isinstance(url, str) or not url.startswith(("http://", "https://")):
            raise ValidationError(f"url: expected an http(s) URL, got {url!r}")
        self.url = url.rstrip("/")
        self.testcase = testcase
        self.roles = roles
        self.utc_offset = float(utc_offset)
        local = self.start + pd.Timedelta(hours=self.utc_offset)
        self.year = int(year if year is not None else local.year)
        self.epoch = (pd.Timestamp(f"{self.year}-01-01", tz="UTC")
                      - pd.Timedelta(hours=self.utc_offset))
        self.electricity_price = electricity_price
        self.measurement_points = dict(measurements or {})
        self.timeout = float(timeout)
        self._client: _Connection | None = None
        self.testid: str | None = None
        self.boptest_kpis: dict[str, Any] | None = None
        self._baseline_steps = 0
        self._commanded = False

    # -- HTTP ------------------------------------------------------------------------------
    def _http(self) -> _Connection:
        if self._client is None:
            self._client = _Connection(self.url, self.timeout)
        return self._client

    def _call(self, method: str, path: str, body: Any = None) -> Any:
        # kelvin values go both ways as exact decimals (integration.boptest_wire): the
        # degC double we send or read is the one the other side meant
        try:
            status, content = self._http().request(
                method, path, None if body is None else dumps(body).encode("utf-8"))
        except (OSError, http.client.HTTPException) as exc:
            raise PlantError(f"BOPTEST {method} {self.url}{path}: "
                             f"{type(exc).__name__}: {exc}") from exc
        try:
            doc = loads(content)
        except ValueError:
            doc = None
        if status != 200:
            msg = (doc.get("message") if isinstance(doc, dict)
                   else content[:300].decode("utf-8", "replace"))
            raise PlantError(f"BOPTEST {method} {path}: HTTP {status}: {msg}")
        if isinstance(doc, dict) and "payload" in doc:
            return doc["payload"]
        return doc

    def _seconds(self, when: pd.Timestamp) -> float:
        return float((when - self.epoch).total_seconds())

    def _measurement(self, y: dict[str, Any], when: pd.Timestamp) -> Measurement:
        if not isinstance(y, dict) or self.roles.zone_temperature not in y:
            raise PlantError(f"BOPTEST: the answer lacks {self.roles.zone_temperature!r} "
                             f"(got {sorted(y)[:10] if isinstance(y, dict) else y!r})")

        def get(quantity: str, kelvin: bool = False) -> float:
            name = self.measurement_points.get(quantity)
            v = None if name is None else y.get(name)
            if v is None:
                return math.nan
            return celsius(v) if kelvin else float(v)

        extras = {"boptest_time": float(y.get("time", math.nan))}
        # the shares the case applied (the embedded baseline's or the overrides)
        for i, name in enumerate(self.roles.actuators):
            v = y.get(name)
            if v is not None:
                extras[f"u_{i}"] = float(v)
        t_zone = y[self.roles.zone_temperature]
        if t_zone is None:
            raise PlantError(f"BOPTEST: {self.roles.zone_temperature!r} is null at {when}")
        return Measurement(time=when, t_zone=celsius(t_zone),
                           q_hvac=math.nan, t_amb=get("outdoor_air_temperature", True),
                           ghi=get("global_horizontal_irradiance"), q_int=math.nan,
                           extras=extras)

    # -- Plant API -------------------------------------------------------------------------
    def _initialize(self, start_time: float, warmup: float) -> dict[str, Any]:
        y = self._call("PUT", f"/initialize/{self.testid}",
                       {"start_time": start_time, "warmup_period": warmup})
        self._call("PUT", f"/step/{self.testid}", {"step": self.dt})
        return y

    def _reset(self) -> Measurement:
        doc = self._call("POST", f"/testcases/{self.testcase}/select", {})
        if not isinstance(doc, dict) or "testid" not in doc:
            raise PlantError(f"BOPTEST select {self.testcase}: no testid in {doc!r}")
        self.testid = str(doc["testid"])
        if self.electricity_price is not None:
            self._call("PUT", f"/scenario/{self.testid}",
                       {"electricity_price": self.electricity_price})
        y = self._initialize(self._seconds(self.start), 0.0)
        self._baseline_steps = 0
        self._commanded = False
        return self._measurement(y, self.start)

    def _advance(self, body: dict[str, Any]) -> Measurement:
        y = self._call("POST", f"/advance/{self.testid}", body)
        if not y:
            raise PlantError(f"BOPTEST advance: the test ended at {self.time}")
        assert self._k is not None
        return self._measurement(y, self._time_after(self._k + 1))

    def _step(self, q_hvac: float, q_int: float | None) -> Measurement:
        """A step without a command: the case's embedded baseline controls."""
        if self._commanded:
            raise PlantError("BOPTEST plant: step() without a command after commanded steps; "
                             "pass command=Command(u=...)")
        self._baseline_steps += 1
        return self._advance({})

    def _step_command(self, q_hvac: float, q_int: float | None,
                      command: Command) -> Measurement:
        if command.baseline and not self._commanded:
            # the loop's warm-up: the case's own embedded baseline controls (not in /kpi)
            return self._step(q_hvac, q_int)
        if not self._commanded and self._baseline_steps:
            # restart with the baseline steps as BOPTEST's warm-up (same state, fresh KPIs)
            now = self._seconds(self._time_after(self._k or 0))
            self._initialize(now, self._baseline_steps * self.dt)
        self._commanded = True
        return self._advance(command_body(self.roles, command))

    def _close(self) -> None:
        try:
            if self.testid is not None:
                try:
                    kpis = self._call("GET", f"/kpi/{self.testid}")
                    self.boptest_kpis = kpis if isinstance(kpis, dict) else None
                finally:
                    self._call("PUT", f"/stop/{self.testid}")
        finally:
            if self._client is not None:
                self._client.close()


def command_body(roles: Any, command: Command) -> dict[str, Any]:
    """The ``/advance`` body of a command on the inputs ``roles`` names (each with its
    ``_activate`` flag): the set-points [K] when the command has any, else the actuator
    shares."""
    body: dict[str, Any] = {}
    setpoint_mode = command.t_set_heat is not None or command.t_set_cool is not None
    if command.u and not setpoint_mode:
        if len(command.u) != len(roles.actuators):
            raise ValidationError(f"command.u: expected {len(roles.actuators)} "
                                  f"actuator shares, got {len(command.u)}")
        for name, v in zip(roles.actuators, command.u, strict=True):
            body[name] = float(v)
            body[name[:-2] + "_activate"] = 1
    for point, sp in ((roles.heating_setpoint, command.t_set_heat),
                      (roles.cooling_setpoint, command.t_set_cool)):
        if sp is not None:
            if point is None:
                raise PlantError("BOPTEST plant: the graph names no set-point input for "
                                 "a setpoint command")
            body[point] = Kelvin(float(sp))  # written as the exact decimal in K (boptest_wire)
            body[point[:-2] + "_activate"] = 1
    return body


def boptest_plant(options: Any, *, start: pd.Timestamp, end: pd.Timestamp, dt: float,
                  context: Any) -> BoptestPlant:
    """The registry's factory: the point roles come from the experiment's building graph
    (``context.building``, built into an in-memory store; or ``context.extra["graph"]``, a graph
    store URL) and the zone's setup (``context.setup``)."""
    import tempfile
    from datetime import datetime
    from pathlib import Path
    from zoneinfo import ZoneInfo

    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.integration.boptest import boptest_points, boptest_roles

    setup = context.setup
    building = context.building
    graph = (context.extra or {}).get("graph")
    if setup is None or (building is None and not graph):
        raise PlantError("boptest plant: needs the zone's setup and the experiment's building "
                         "(PlantContext.setup, .building) to resolve the BOPTEST points")
    if building is not None:
        from semantic_mpc.integration.building import load_building_graph

        with open_graph_store("oxigraph::memory:") as store, \
                tempfile.TemporaryDirectory(prefix="smpc-boptest-") as tmp:
            load_building_graph(store, graph=building.graph, ifc=building.ifc,
                                generate=building.generate, spec=building.spec,
                                workdir=Path(tmp),
                                space_boundaries=getattr(building, "space_boundaries", True))
            points = boptest_points(store, testcase=options["testcase"])
    else:
        with open_graph_store(str(graph)) as store:
            points = boptest_points(store, testcase=options["testcase"])
    if not points:
        raise PlantError(f"boptest plant: the building's graph has no smpc:BoptestReference "
                         f"for test case {options['testcase']!r} (spec [boptest] table)")
    roles = boptest_roles(points, setup)
    meas = {p.quantity: p.name for p in points if p.signal == "measurement"
            and p.quantity in ("outdoor_air_temperature", "global_horizontal_irradiance")}
    offset: float | None = options.get("utc_offset")
    if offset is None:
        tz = ZoneInfo(setup.timezone)
        off = datetime(int(start.year), 1, 1, tzinfo=tz).utcoffset()
        offset = 0.0 if off is None else off.total_seconds() / 3600.0
    return BoptestPlant(url=options["url"], testcase=options["testcase"], roles=roles,
                        start=start, end=end, dt=dt, utc_offset=float(offset),
                        year=options.get("year"),
                        electricity_price=options.get("electricity_price"),
                        measurements=meas, timeout=float(options.get("timeout", 300.0)))


def parse_boptest_options(table: Any, reader: Any) -> dict[str, Any]:
    """Validate a ``[plant]`` table of kind ``boptest`` (keys already checked by the registry):
    ``url``, ``testcase``, ``scenario = { electricity_price = ... }``, ``year``, ``utc_offset``,
    ``timeout``. Errors name the key (``reader.err``)."""
    out: dict[str, Any] = {}
    for key in ("url", "testcase"):
        v = table.get(key)
        if not isinstance(v, str) or not v.strip():
            raise reader.err(f"plant.{key}", f"expected a non-empty string, got {v!r}")
        out[key] = v.strip()
    if not out["url"].startswith(("http://", "https://")):
        raise reader.err("plant.url", f"expected an http(s) URL, got {out['url']!r}")
    scenario = table.get("scenario", {})
    if not isinstance(scenario, dict) or sorted(set(scenario) - {"electricity_price"}):
        raise reader.err("plant.scenario", "expected a table with electricity_price (the "
                                           "experiment's period sets the time)")
    if "electricity_price" in scenario:
        out["electricity_price"] = str(scenario["electricity_price"])
    for key in ("year", "utc_offset", "timeout"):
        if key in table:
            v = table[key]
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise reader.err(f"plant.{key}", f"expected a number, got {v!r}")
            out[key] = v
    return out
