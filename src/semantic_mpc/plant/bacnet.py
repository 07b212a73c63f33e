"""Plant kind ``bacnet``: the loop's plant is a BACnet/IP device (field I/O).

Each step the plant writes, in one WritePropertyMultiple (one WriteProperty each where the
device lacks it), the controller's actuator commands (% of nominal power) to the device's
commandable outputs at ``priority`` (default 8, BACnet's "manual operator"), the internal gains
to the emulator input when the device has one, and ``steps + 1`` to the device's ``advance``
object (advance on command); then it reads every present value back with one
ReadPropertyMultiple.

Which object is which point comes from the graph's BACnet references
(:func:`semantic_mpc.integration.bacnet.bacnet_points`, option ``graph``) or, without a graph,
from the device's object names (the points' timeseries IDs), as a commissioning engineer would.

Every value read goes to the time-series store under its point's timeseries ID: the zone
temperature and the commands as with any plant, and the device's other measurements
(``q_hvac``, ``t_amb``, ``ghi``, ``q_int``) under the IDs :attr:`BACnetPlant.measured_points`
names — from the graph's timeseries references of those objects' points (``graph bacnet``
gives them ``bacnet-<instance>.<object name>``), else that same default.

Faults: a read that times out or returns an error uses the last good value while it is no
older than ``staleness_s`` (simulated seconds) and reports its age in ``extras["stale_s"]``;
beyond that the plant reports ``extras["fallback"] = 1`` and the loop's rule-based
controller takes over (:mod:`semantic_mpc.loop.stale_fallback`): the plant keeps writing
the commands it is given (the fallback's) until a read succeeds again. A device that stops
answering is retried for ``resume_s`` wall seconds before the step fails; a device that comes
back (with its journal) resumes at the step it was at. At close, every command is
relinquished (null at ``priority``: the device returns to its own control).

``[plant]`` options::

    kind = "bacnet"
    address = "127.0.0.1:47808"      # the device (HOST:PORT)
    clock = "advance"                # write advance each step, or "device": wait for its time
    device_instance = 599            # optional: checked by Who-Is (default: whoever answers)
    local_address = "127.0.0.1:0"    # the client's own UDP address (0 = any free port)
    priority = 8                     # 1..16
    timeout_s = 1.0                  # per request [s]
    staleness_s = 900                # last good value kept this long [s simulated]
    resume_s = 30                    # retry a silent device this long [s wall]
    graph = "graph-bacnet.ttl"       # optional: BACnet references of the points
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from semantic_mpc.errors import PlantError
from semantic_mpc.plant.base import Command, Measurement, Plant, check_period

__all__ = ["BACnetPlant", "parse_bacnet_options"]

log = logging.getLogger(__name__)

_MEAS = ("t_zone", "q_hvac", "t_amb", "ghi", "q_int")
#: measurements besides the zone temperature, stored under their points' timeseries IDs
STORED = ("q_hvac", "t_amb", "ghi", "q_int")
CLOCKS = ("advance", "device")
_KEYS = {"clock", "address", "device_instance", "local_address", "priority", "timeout_s",
         "staleness_s",
         "resume_s", "graph"}


class BACnetPlant(Plant):
    """The plant behind a BACnet/IP device (see the module docstring)."""

    def __init__(self, *, address: str, setup: Any, start: Any, end: Any, dt: float = 300.0,
                 device_instance: int | None = None, local_address: str = "127.0.0.1:0",
                 priority: int = 8, timeout_s: float = 1.0, staleness_s: float = 900.0,
                 resume_s: float = 30.0, points: Mapping[str, str] | None = None,
                 point_ids: Mapping[int, Mapping[str, str]] | None = None,
                 clock: str = "advance") -> None:
        super().__init__()
        from semantic_mpc.field.bacnet_client import check_priority

        self.start, self.end, self.dt, self.n_steps = check_period(start=start, end=end, dt=dt)
        if setup is None:
            raise PlantError("bacnet plant: needs the zone's controller setup (actuators)")
        check_priority(priority)
        for name, v in (("timeout_s", timeout_s), ("staleness_s", staleness_s),
                        ("resume_s", resume_s)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                raise PlantError(f"{name}: expected a non-negative number of seconds, got {v!r}")
        self.address = address
        self.setup = setup
        self.device_instance = device_instance
        self.local_address = local_address
        self.priority = priority
        self.timeout_s = float(timeout_s)
        self.staleness_s = float(staleness_s)
        self.resume_s = float(resume_s)
        if clock not in CLOCKS:
            raise PlantError(f"clock: expected one of {list(CLOCKS)}, got {clock!r}")
        self.clock = clock
        self._points = dict(points) if points else None
        # device instance -> object identifier -> timeseries ID (from the graph)
        self._point_ids = {int(d): dict(m) for d, m in (point_ids or {}).items()}
        #: Measurement field -> timeseries ID of the device's other measurements (the loop
        #: stores each fresh read under it); set when the device is resolved at reset
        self.measured_points: dict[str, str] = {}
        self._client: Any = None
        self.objects: dict[str, str] = {}  # role -> object identifier
        self._last: dict[str, float] = {}
        self._last_ok_k = 0
        self._last_ok_k_before = 0
        self.fallback = False
        self.fallback_steps = 0
        self.stale_steps = 0
        self._t0 = 0.0  # device time at reset [s]
        self._names: dict[str, str] = {}  # role -> object name

    # -- connection -------------------------------------------------------------------------
    def _connect(self) -> None:
        from semantic_mpc.field.bacnet_client import BACnetClient

        if self._client is None:
            self._client = BACnetClient(self.address, local_address=self.local_address,
                                        timeout_s=self.timeout_s)
        if self.device_instance is None:
            found = self._client.who_is()
            if len(found) != 1:
                raise PlantError(f"bacnet plant: Who-Is to {self.address}: expected one "
                                 f"device, got {found}")
            self.device_instance = found[0]
        self.objects = self._resolve()
        ids = self._point_ids.get(int(self.device_instance), {})
        self.measured_points = {
            r: ids.get(self.objects[r], f"bacnet-{self.device_instance}.{self._names.get(r, r)}")
            for r in STORED}

    def _resolve(self) -> dict[str, str]:
        """role -> object identifier: from the graph's references or the device's names."""
        assert self._client is not None and self.device_instance is not None
        info = self._client.objects(self.device_instance)
        by_name = {o.name: o.identifier for o in info}
        ids = {o.identifier for o in info}
        wanted = {"advance": "advance", "time": "time", "q_hvac": "q_hvac", "t_amb": "t_amb",
                  "ghi": "ghi", "q_int": "q_int",
                  "t_zone": self.setup.sensors.get("temperature", "t_zone")}
        for j, a in enumerate(self.setup.actuators):
            wanted[f"u:{j}"] = a.point or f"u_{a.kind}"
        out: dict[str, str] = {}
        names = {o.identifier: o.name for o in info}
        for role, name in wanted.items():
            ident = (self._points or {}).get(role)
            if ident is not None:
                if ident not in ids:
                    raise PlantError(f"bacnet plant: the graph names {ident} for {role} "
                                     f"({name}); device {self.device_instance} has no such "
                                     "object")
                out[role] = ident
            elif name in by_name:
                out[role] = by_name[name]
            else:
                raise PlantError(f"bacnet plant: device {self.device_instance} at "
                                 f"{self.address} has no object named {name!r} ({role}); it "
                                 f"has {sorted(by_name)}")
        if "internal_gains" in by_name:
            out["q_int_input"] = by_name["internal_gains"]
        self._names = {r: names.get(i, r) for r, i in out.items()}
        return out

    # -- plant interface --------------------------------------------------------------------
    def _reset(self) -> Measurement:
        self._connect()
        vals = self._read_all(k=0, required=True)
        self._t0 = vals.get("time", 0.0) if self.clock == "device" else 0.0
        if self.clock == "advance" and vals.get("time", 0.0) != 0.0:
            raise PlantError(f"bacnet plant: device {self.device_instance} is at simulated "
                             f"time {vals['time']:g} s, not at the start; restart it (one "
                             "controller run per served device)")
        return self._measurement(0)

    def _step(self, q_hvac: float, q_int: float | None) -> Measurement:
        raise PlantError("bacnet plant: step needs command=Command(u=...) (the actuator "
                         "commands the device receives), not q_hvac alone")

    def _step_command(self, q_hvac: float, q_int: float | None,
                      command: Command) -> Measurement:
        assert self._k is not None
        k = self._k
        u = tuple(command.u)
        if len(u) != len(self.setup.actuators):
            raise PlantError(f"command.u: expected {len(self.setup.actuators)} actuator "
                             f"commands, got {len(u)}")
        for j, x in enumerate(u):
            if not math.isfinite(x):
                raise PlantError(f"command.u[{j}]: expected a finite share, got {x!r}")

        def write_and_advance() -> None:
            # one WritePropertyMultiple, processed in order: commands, gains, then advance;
            # all of it again after a timeout (a restarted device has lost its commands)
            values: list[tuple[str, float | None]] = [
                (self.objects[f"u:{j}"], 100.0 * min(1.0, max(0.0, x))) for j, x in enumerate(u)]
            if q_int is not None and "q_int_input" in self.objects:
                values.append((self.objects["q_int_input"], q_int))
            if self.clock == "advance":
                values.append((self.objects["advance"], float(k + 1)))
            if values:
                self._client.write_many(values, priority=self.priority)

        self._retry(write_and_advance, what=f"step {k}")
        if self.clock == "device":
            self._wait_for_device_time(self._t0 + (k + 1) * self.dt)
        want = (k + 1) * self.dt
        for attempt in range(3):
            vals = self._read_all(k=k + 1)
            if self.clock != "advance" or self._last_ok_k != k + 1:
                break  # the device's own clock, or a stale read (its time is unknown)
            t_dev = vals["time"]
            if abs(t_dev - want) <= max(1e-3, 1e-6 * want):
                break
            if abs(t_dev - k * self.dt) <= max(1e-3, 1e-6 * want) and attempt < 2:
                # an acknowledgement for a step the device did not take: take it now
                log.warning("bacnet plant: step %d: device %s is at %g s after the advance, "
                            "not %g s; writing the step again", k, self.device_instance,
                            t_dev, want)
                self._retry(write_and_advance, what=f"step {k}")
                continue
            raise PlantError(f"bacnet plant: step {k}: device {self.device_instance} at "
                             f"{self.address} is at simulated time {t_dev:g} s, expected "
                             f"{want:g} s (one device per controller run)")
        return self._measurement(k + 1)

    def _close(self) -> None:
        if self._client is None:
            return
        try:
            if self.objects:  # resolved: there are commands to hand back
                self._relinquish_all()
        except PlantError as exc:
            log.warning("bacnet plant: relinquish at close failed: %s", exc)
        finally:
            self._client.close()
            self._client = None

    # -- helpers ----------------------------------------------------------------------------
    def _wait_for_device_time(self, t_end: float) -> None:
        """A device running at its own speed: poll its ``time`` until the step has passed."""
        from semantic_mpc.field.bacnet_client import FieldIOError

        ident = self.objects["time"]
        t_give_up = time.monotonic() + self.resume_s + self.dt
        while time.monotonic() < t_give_up:
            try:
                if float(self._client.read_property(ident)) >= t_end - 1e-6:
                    return
            except FieldIOError as exc:
                log.warning("bacnet plant: reading %s: %s", ident, exc)
            time.sleep(0.02)
        raise PlantError(f"bacnet plant: device {self.device_instance} at {self.address}: its "
                         f"time did not reach {t_end:g} s")

    def _retry(self, fn: Any, *, what: str) -> None:
        from semantic_mpc.field.bacnet_client import FieldTimeout

        t_end = time.monotonic() + self.resume_s
        while True:
            try:
                fn()
                return
            except FieldTimeout as exc:
                if time.monotonic() >= t_end:
                    raise PlantError(f"bacnet plant: {what}: device {self.device_instance} at "
                                     f"{self.address} silent for {self.resume_s:g} s: "
                                     f"{exc}") from None
                log.warning("bacnet plant: %s: %s; retrying", what, exc)

    def _read_all(self, *, k: int, required: bool = False) -> dict[str, float]:
        from semantic_mpc.field.bacnet_client import FieldIOError

        roles = [*_MEAS, "time"]
        idents = [self.objects[r] for r in roles]
        try:
            got = self._client.read_present_values(idents)
            bad = [i for i in idents if not isinstance(got.get(i), float)]
            if bad:
                raise FieldIOError(f"read {bad[0]}: {got.get(bad[0])}", identifier=bad[0])
        except FieldIOError as exc:
            if required:
                raise
            self._stale(k, exc)
            return dict(self._last)
        vals = {r: float(got[self.objects[r]]) for r in roles}  # type: ignore[arg-type]
        self._last_ok_k_before = self._last_ok_k
        self._last = vals
        self._last_ok_k = k
        if self.fallback:
            log.warning("bacnet plant: step %d: a good read again, %g s after the last", k,
                        (k - self._last_ok_k_before) * self.dt)
            self.fallback = False
        return vals

    def _stale(self, k: int, exc: Exception) -> None:
        age = (k - self._last_ok_k) * self.dt
        self.stale_steps += 1
        if age <= self.staleness_s:
            log.warning("bacnet plant: step %d: %s; using the value of step %d (%g s old)",
                        k, exc, self._last_ok_k, age)
            return
        if not self.fallback:
            log.warning("bacnet plant: step %d: no good read for %g s (> %g s); reporting "
                        "fallback (the loop's rule-based controller takes over)", k, age,
                        self.staleness_s)
            self.fallback = True
        self.fallback_steps += 1

    def _relinquish_all(self) -> None:
        roles = [f"u:{j}" for j in range(len(self.setup.actuators))]
        roles += ["q_int_input"] if "q_int_input" in self.objects else []
        self._client.write_many([(self.objects[r], None) for r in roles],
                                priority=self.priority)

    def _measurement(self, k: int) -> Measurement:
        v = self._last
        age = (k - self._last_ok_k) * self.dt
        return Measurement(time=self._time_after(k), t_zone=v["t_zone"], q_hvac=v["q_hvac"],
                           t_amb=v["t_amb"], ghi=v["ghi"], q_int=v["q_int"],
                           extras={"stale_s": age, "fallback": float(self.fallback),
                                   "device_time_s": v["time"]})


def parse_bacnet_options(table: Mapping[str, Any], reader: Any) -> dict[str, Any]:
    """Validate a ``[plant]`` table of kind ``bacnet`` (errors name the key)."""
    from semantic_mpc.field.bacnet_device import parse_address

    unknown = sorted(set(table) - _KEYS)
    if unknown:
        raise reader.err(f"plant.{unknown[0]}", f"unknown key for a 'bacnet' plant; expected "
                                                f"one of {sorted(_KEYS | {'kind'})}")
    if "address" not in table:
        raise reader.err("plant.address", "missing key: the device's HOST:PORT")
    out: dict[str, Any] = {}
    for key in ("address", "local_address"):
        if key in table:
            v = table[key]
            try:
                parse_address(v, key=f"plant.{key}")
            except Exception as exc:  # noqa: BLE001 - re-raised naming the file and key
                raise reader.err(f"plant.{key}", f"expected HOST:PORT, got {v!r}") from exc
            out[key] = v
    for key, lo, hi in (("device_instance", 0, 4194302), ("priority", 1, 16)):
        if key in table:
            v = table[key]
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise reader.err(f"plant.{key}", f"expected an integer {lo}..{hi}, got {v!r}")
            out[key] = v
    if "clock" in table:
        if table["clock"] not in CLOCKS:
            raise reader.err("plant.clock", f"expected one of {list(CLOCKS)} ('advance': write "
                                            "the advance object; 'device': the device runs "
                                            f"at its own speed), got {table['clock']!r}")
        out["clock"] = table["clock"]
    for key in ("timeout_s", "staleness_s", "resume_s"):
        if key in table:
            v = table[key]
            if (isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                    or v < 0 or (key == "timeout_s" and v == 0)):
                raise reader.err(f"plant.{key}", f"expected a non-negative number of seconds, "
                                                 f"got {v!r}")
            out[key] = float(v)
    if "graph" in table:
        v = table["graph"]
        if not isinstance(v, str) or not v.strip():
            raise reader.err("plant.graph", f"expected a path to a Turtle graph, got {v!r}")
        out["graph"] = reader.path(v, "plant.graph")
    return out


def make_bacnet_plant(options: Mapping[str, Any], *, start: pd.Timestamp, end: pd.Timestamp,
                      dt: float, context: Any) -> BACnetPlant:
    """Registry factory: the zone's setup from ``context``; points from ``options['graph']``."""
    setup = getattr(context, "setup", None)
    points = None
    if options.get("graph") is not None:
        from semantic_mpc.integration.bacnet import bacnet_point_ids, bacnet_points

        points = bacnet_points(Path(options["graph"]), setup)
        point_ids = bacnet_point_ids(Path(options["graph"]))
    else:
        point_ids = None
    kw = {k: v for k, v in options.items() if k != "graph"}
    return BACnetPlant(setup=setup, start=start, end=end, dt=dt, points=points,
                       point_ids=point_ids, **kw)
