"""What one loop step leaves in the trace, shared by the single-zone loop
(:mod:`semantic_mpc.loop.closed_loop`) and the building loop
(:mod:`semantic_mpc.loop.building_loop`): one zone's actuator arrays and its trace row."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from semantic_mpc.control.setup import ControllerSetup

__all__ = ["ZoneActuators", "checkpoint_step", "record_step", "redact", "rss_mb"]


@dataclass(frozen=True, kw_only=True)
class ZoneActuators:
    """A zone's actuators as arrays: delivered heat per unit share ``gain`` [W] (η Q_max),
    purchased power per unit share ``p_max`` [W] (|Q_max|), and the indices of each kind."""

    gain: np.ndarray
    p_max: np.ndarray
    by_kind: dict[str, list[int]]

    @classmethod
    def of(cls, setup: ControllerSetup) -> ZoneActuators:
        by_kind: dict[str, list[int]] = {}  # actuator kind -> indices, for the trace's u_<kind>
        for i, a in enumerate(setup.actuators):
            by_kind.setdefault(a.kind, []).append(i)
        return cls(gain=np.array([a.efficiency * a.q_max for a in setup.actuators]),
                   p_max=np.abs(np.array([a.q_max for a in setup.actuators])), by_kind=by_kind)


def record_step(trace: dict[str, np.ndarray], k: int, *, act: ZoneActuators, dist: Any,
                u: np.ndarray, dec: Any, t_zone: float, t_meas: float, q_hvac: float,
                q_int: float, ctrl_ms: float, stale: bool) -> None:
    """Fill row ``k`` of one zone's trace (:data:`~semantic_mpc.loop.checkpoint.TRACE_FIELDS`)
    from the applied shares ``u``, the controller's decision ``dec``, the plant's true zone
    temperature ``t_zone`` and heat ``q_hvac`` [W] at the step's end, the measurement ``t_meas``
    the controller will see, the internal gains ``q_int`` [W/m2] and the disturbances."""
    contrib = act.gain * u
    row = trace
    row["t_zone"][k] = t_zone
    row["t_meas"][k] = t_meas
    row["t_lower"][k] = dist.t_lower[k]
    row["t_upper"][k] = dist.t_upper[k]
    row["occupied"][k] = dist.occupied[k]
    row["price"][k] = dist.price[k]
    row["p_el"][k] = float(act.p_max @ u)
    row["q_hvac"][k] = q_hvac
    row["q_heat"][k] = float(contrib[contrib > 0].sum())
    row["q_cool"][k] = float(-contrib[contrib < 0].sum())
    for kind, idx in act.by_kind.items():  # the largest share of a kind
        row[f"u_{kind}"][k] = float(np.max(u[idx]))
    row["t_amb"][k] = dist.t_amb[k]
    row["solar"][k] = dist.solar[k]
    row["q_int"][k] = q_int
    row["pred_1"][k] = dec.pred_1
    row["pred_nc"][k] = dec.pred_nc
    row["si"][k] = dec.si
    row["si_eligible"][k] = dec.si_eligible
    row["si_accepted"][k] = dec.si_accepted
    row["rmse"][k] = dec.rmse
    row["threshold"][k] = dec.threshold
    row["r_w"][k], row["c_z"][k], row["alpha"][k] = dec.theta
    row["solve_ms"][k] = dec.solve_ms
    row["ctrl_ms"][k] = ctrl_ms
    row["fallback"][k] = bool(dec.fallback)
    row["sensor_fault"][k] = bool(dec.sensor_fault)
    row["stale"][k] = stale
    row["solver_failed"][k] = dec.status == "solver-failed"
    row["si_failed"][k] = bool(dec.si and dec.si_event is not None
                               and dec.si_event.si is not None
                               and not dec.si_event.si.success)


def redact(url: str) -> str:
    """A store URL without credentials (user:password@), for messages."""
    head, sep, rest = url.partition("://")
    if sep and "@" in rest:
        return f"{head}://***@{rest.split('@', 1)[1]}"
    return url


def rss_mb() -> float:
    """The process's resident memory [MB] now (Linux /proc; NaN elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return math.nan
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def checkpoint_step(out: Path) -> int:
    """The step of the checkpoint in ``out`` (0 without one)."""
    ck = out / "checkpoint.json"
    if not ck.is_file():
        return 0
    return int(json.loads(ck.read_text(encoding="utf-8")).get("k", 0))
