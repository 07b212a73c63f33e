"""The EnergyPlus worker process: one simulation per process, stepped through a pipe.

Imports only the standard library and ``pyenergyplus`` so that the spawned process starts fast.

One worker actuates ``n`` zones (``n == 1`` for the single-zone plant): each zone has its own
actuated convective HVAC ``OtherEquipment`` and its own internal-gains ``OtherEquipment``.
One message each way per step, whatever ``n``.

Protocol (bytes on one duplex ``multiprocessing`` pipe; no per-step pickling):

- parent -> worker: ``b"S" + command(n).pack(*q_hvac, *q_int, has_q_int)`` step
  (:func:`pack_command`), ``b"Q"`` quit.
- worker -> parent: ``b"M" + MEAS_HEAD.pack(...) + zone_block(n).pack(...)`` a measurement
  (the initial one, then one per step; :func:`unpack_measurement`): t_amb, ghi and the
  EnergyPlus clock, then per zone t_zone, q_hvac, q_int, q_sol_trans. ``q_hvac`` and
  ``q_int`` are what EnergyPlus delivered (its ``Other Equipment Total Heating Rate`` of the
  zone's objects), not an echo of the command.
  ``b"E" + utf-8 text`` an exception inside a callback (simulation stopped),
  ``b"D" + pack("<i", exit_code) + utf-8 err lines`` the run finished.
"""

from __future__ import annotations

import os
import struct
import traceback
from pathlib import Path
from typing import Any

__all__ = ["MEAS_HEAD", "pack_command", "run_worker", "unpack_measurement"]

#: t_amb, ghi, month, day, hour, minute (EnergyPlus clock)
MEAS_HEAD = struct.Struct("<2d4i")
#: per zone: t_zone, q_hvac, q_int, q_sol_trans
_ZONE_FIELDS = 4

_SITE = (
    "Site Outdoor Air Drybulb Temperature",
    "Site Direct Solar Radiation Rate per Area",
    "Site Diffuse Solar Radiation Rate per Area",
    "Site Solar Altitude Angle",
)
#: per zone: (variable, key kind) with the key the zone, its HVAC or its gains object
_PER_ZONE = (
    ("Zone Mean Air Temperature", "zone"),
    ("Other Equipment Total Heating Rate", "hvac"),
    ("Other Equipment Total Heating Rate", "gains"),
    ("Enclosure Windows Total Transmitted Solar Radiation Rate", "zone"),
)


def _command(n: int) -> struct.Struct:
    return struct.Struct(f"<{2 * n}d?")


def _zone_block(n: int) -> struct.Struct:
    return struct.Struct(f"<{_ZONE_FIELDS * n}d")


def pack_command(q_hvac: tuple[float, ...], q_int: tuple[float, ...] | None) -> bytes:
    """The step message for ``len(q_hvac)`` zones (``q_int`` None = the default gains)."""
    n = len(q_hvac)
    gains = (0.0,) * n if q_int is None else q_int
    return b"S" + _command(n).pack(*q_hvac, *gains, q_int is not None)


def unpack_measurement(msg: bytes, n: int) -> tuple[tuple[float, float, int, int, int, int],
                                                    list[tuple[float, float, float, float]]]:
    """``(t_amb, ghi, month, day, hour, minute)`` and per zone ``(t_zone, q_hvac, q_int,
    q_sol_trans)`` of a ``b"M"`` message of ``n`` zones."""
    head = MEAS_HEAD.unpack_from(msg, 1)
    values = _zone_block(n).unpack_from(msg, 1 + MEAS_HEAD.size)
    zones = [values[i * _ZONE_FIELDS:(i + 1) * _ZONE_FIELDS] for i in range(n)]
    return head, zones  # type: ignore[return-value]


def read_err(workdir: Path, *, limit: int = 200) -> list[str]:
    """Lines of ``eplusout.err`` that carry a message (warnings, severe, fatal)."""
    path = Path(workdir) / "eplusout.err"
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return []
    return [ln.rstrip() for ln in lines if ln.strip()][:limit]


def run_worker(conn: Any, idf_text: str, weather: str, workdir: str, zones: list[str],
               hvac_objects: list[str], gains_objects: list[str], n_skip: int,
               actuate_gains: bool) -> None:
    """Run one EnergyPlus simulation, handing control to the parent once per zone time step;
    ``zones[i]`` is actuated through ``hvac_objects[i]`` (and ``gains_objects[i]``)."""
    import math

    wd = Path(workdir)
    wd.mkdir(parents=True, exist_ok=True)
    idf = wd / "in.idf"
    idf.write_text(idf_text)
    parent = os.getppid()
    try:
        from pyenergyplus.api import EnergyPlusAPI
    except Exception:  # noqa: BLE001 - reported to the parent
        conn.send_bytes(b"E" + traceback.format_exc().encode())
        return
    n = len(zones)
    command, block = _command(n), _zone_block(n)
    api = EnergyPlusAPI()
    state = api.state_manager.new_state()  # the Python-aware constructor
    api.runtime.set_console_output_status(state, False)
    keys = [{"zone": z.upper(), "hvac": hv.upper(), "gains": ga.upper()}
            for z, hv, ga in zip(zones, hvac_objects, gains_objects, strict=True)]
    for name in _SITE:
        api.exchange.request_variable(state, name, "Environment")
    for k in keys:
        for name, kind in _PER_ZONE:
            api.exchange.request_variable(state, name, k[kind])
    site: list[int] = []
    per_zone: list[int] = []  # n * _ZONE_FIELDS handles, zone-major
    hvac: list[int] = []
    gains: list[int] = []
    st = {"k": 0, "initial": False, "stopped": False}

    def handles(s: Any) -> None:
        ex = api.exchange
        for k in keys:  # the actuators first: a missing object is named as such
            hv = ex.get_actuator_handle(s, "OtherEquipment", "Power Level", k["hvac"])
            if hv < 0:
                raise RuntimeError(f"actuator OtherEquipment/Power Level/{k['hvac']} not found")
            hvac.append(hv)
            ga = ex.get_actuator_handle(s, "OtherEquipment", "Power Level", k["gains"])
            if actuate_gains and ga < 0:
                raise RuntimeError(f"actuator OtherEquipment/Power Level/{k['gains']} not "
                                   "found")
            gains.append(ga)
        for name in _SITE:
            handle = ex.get_variable_handle(s, name, "Environment")
            if handle < 0:
                raise RuntimeError(f"EnergyPlus output variable {name!r} not found")
            site.append(handle)
        for k in keys:
            for name, kind in _PER_ZONE:
                handle = ex.get_variable_handle(s, name, k[kind])
                if handle < 0:
                    raise RuntimeError(f"EnergyPlus output variable {name!r} for {k[kind]!r} "
                                       "not found")
                per_zone.append(handle)

    def measurement(s: Any) -> bytes:
        ex = api.exchange
        t_amb, direct, diffuse, altitude = (ex.get_variable_value(s, h) for h in site)
        ghi = diffuse + max(0.0, math.sin(math.radians(altitude))) * direct
        values = [ex.get_variable_value(s, h) for h in per_zone]
        return (b"M" + MEAS_HEAD.pack(t_amb, ghi, ex.month(s), ex.day_of_month(s), ex.hour(s),
                                      ex.minutes(s)) + block.pack(*values))

    def fail(s: Any) -> None:
        st["stopped"] = True
        try:
            conn.send_bytes(b"E" + traceback.format_exc().encode())
        finally:
            api.runtime.stop_simulation(s)

    def wait_command() -> bytes:
        while not conn.poll(1.0):
            if os.getppid() != parent:  # the parent died: stop
                return b"Q"
        return conn.recv_bytes()

    def begin(s: Any) -> None:
        try:
            if st["stopped"] or api.exchange.warmup_flag(s):
                return
            if not site:
                handles(s)
            if st["k"] < n_skip:  # before the plant's start: free-floating, default gains
                return
            if not st["initial"]:
                st["initial"] = True
                conn.send_bytes(measurement(s))
            cmd = wait_command()
            if cmd[:1] != b"S":
                st["stopped"] = True
                api.runtime.stop_simulation(s)
                return
            values = command.unpack(cmd[1:])
            ex = api.exchange
            for i in range(n):
                ex.set_actuator_value(s, hvac[i], values[i])
            if actuate_gains:
                if values[-1]:
                    for i in range(n):
                        ex.set_actuator_value(s, gains[i], values[n + i])
                else:
                    for i in range(n):
                        ex.reset_actuator(s, gains[i])
        except BaseException:  # noqa: BLE001 - EnergyPlus swallows exceptions: report, stop
            fail(s)

    def end(s: Any) -> None:
        try:
            if st["stopped"] or api.exchange.warmup_flag(s) or not site:
                return
            st["k"] += 1
            if st["k"] > n_skip:
                conn.send_bytes(measurement(s))
        except BaseException:  # noqa: BLE001
            fail(s)

    api.runtime.callback_begin_zone_timestep_after_init_heat_balance(state, begin)
    api.runtime.callback_end_zone_timestep_after_zone_reporting(state, end)
    try:
        code = api.runtime.run_energyplus(state, ["-d", str(wd), "-w", weather, str(idf)])
    except BaseException:  # noqa: BLE001
        conn.send_bytes(b"E" + traceback.format_exc().encode())
        code = -1
    err = "\n".join(read_err(wd))
    try:
        conn.send_bytes(b"D" + struct.pack("<i", int(code)) + err.encode())
    except (BrokenPipeError, OSError):
        pass


def main(argv: list[str] | None = None) -> int:
    """``python -m semantic_mpc.plant._ep_worker FD CONFIG.json``: the worker's entry point."""
    import json
    import sys
    from multiprocessing.connection import Connection

    args = sys.argv[1:] if argv is None else argv
    fd, config = int(args[0]), Path(args[1])
    cfg = json.loads(config.read_text())
    conn = Connection(fd)
    try:
        run_worker(conn, Path(cfg["idf"]).read_text(), cfg["weather"], cfg["workdir"],
                   list(cfg["zones"]), list(cfg["hvac_objects"]), list(cfg["gains_objects"]),
                   int(cfg["n_skip"]), bool(cfg["actuate_gains"]))
    finally:
        conn.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
