"""The per-step trace of a run and its checkpoints (``trace.npz`` + ``checkpoint.json``).

A checkpoint is the step it was taken after, the run's configuration (``meta``: a resumed run
must have the same), the controller's ``state()`` and the wall time so far. Files are written
to a temporary name and renamed, so a killed run leaves the previous checkpoint whole.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.errors import LoopError

__all__ = ["TRACE_FIELDS", "empty_trace", "load_checkpoint", "save_checkpoint", "trace_frame"]

#: (name, dtype) of the per-step trace saved in ``trace.npz`` (the glossary has each name).
TRACE_FIELDS: tuple[tuple[str, str], ...] = (
    ("t_zone", "f8"), ("t_meas", "f8"), ("t_lower", "f8"), ("t_upper", "f8"),
    ("occupied", "b1"), ("price", "f8"), ("p_el", "f8"), ("q_hvac", "f8"), ("q_heat", "f8"),
    ("q_cool", "f8"), ("t_amb", "f8"), ("solar", "f8"), ("q_int", "f8"), ("pred_1", "f8"),
    ("pred_nc", "f8"), ("si", "b1"), ("si_eligible", "b1"), ("si_accepted", "b1"),
    ("rmse", "f8"), ("threshold", "f8"), ("r_w", "f8"), ("c_z", "f8"), ("alpha", "f8"),
    ("solve_ms", "f8"), ("ctrl_ms", "f8"), ("fallback", "b1"), ("sensor_fault", "b1"),
    ("stale", "b1"), ("solver_failed", "b1"), ("si_failed", "b1"),
    # the applied actuator shares by kind (NaN where the zone has no such actuator)
    ("u_cooling_coil", "f8"), ("u_heating_coil", "f8"), ("u_reheat_coil", "f8"),
    ("u_radiator", "f8"),
)


def empty_trace(n: int) -> dict[str, np.ndarray]:
    tr: dict[str, np.ndarray] = {}
    for name, dtype in TRACE_FIELDS:
        tr[name] = np.zeros(n, dtype=bool) if dtype == "b1" else np.full(n, np.nan)
    return tr


def trace_frame(trace: dict[str, np.ndarray], times: pd.DatetimeIndex, k: int) -> pd.DataFrame:
    return pd.DataFrame({name: arr[:k] for name, arr in trace.items()}, index=times[:k])


def save_checkpoint(run_dir: Path, *, k: int, trace: dict[str, np.ndarray], state: Any,
                    meta: dict[str, Any], wall: float) -> None:
    tmp = run_dir / "trace.tmp.npz"
    np.savez(tmp, **{name: arr[:k] for name, arr in trace.items()})  # type: ignore[arg-type]
    os.replace(tmp, run_dir / "trace.npz")
    doc = {"k": k, "meta": meta, "agent": state, "wall_s": wall}
    tmpj = run_dir / "checkpoint.tmp.json"
    tmpj.write_text(json.dumps(doc), encoding="utf-8")
    os.replace(tmpj, run_dir / "checkpoint.json")


def load_checkpoint(run_dir: Path, *, meta: dict[str, Any], trace: dict[str, np.ndarray]
                    ) -> dict[str, Any] | None:
    """The checkpoint in ``run_dir`` (its trace copied into ``trace``), or None when there is
    none; LoopError when it belongs to another configuration."""
    ck = run_dir / "checkpoint.json"
    if not (ck.is_file() and (run_dir / "trace.npz").is_file()):
        return None
    state = json.loads(ck.read_text(encoding="utf-8"))
    if state.get("meta") != json.loads(json.dumps(meta)):
        raise LoopError(f"{ck}: the checkpoint belongs to another configuration; use a new "
                        f"--out folder or delete {run_dir}")
    k0 = int(state["k"])
    with np.load(run_dir / "trace.npz") as z:
        for nm, _ in TRACE_FIELDS:
            if nm in z:
                trace[nm][:k0] = z[nm][:k0]
    return state
