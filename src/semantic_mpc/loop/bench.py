"""``semantic-mpc bench loop``: the demo's July closed loop (EnergyPlus BESTEST 600, Denver,
5-min steps) with identification at every step, timed by phase.

The run reads its SI windows back from the time-series store (DuckDB), incrementally: only the
points new since the last read. Reported per step [ms]: store write, store read, SI, MPC,
plant, and the rest of the controller; the run's total wall time [s] (graph and setup, plant
warm-up, the loop, KPIs). The result is checked: every step ran, SI ran at every eligible step,
the KPIs are finite and occupied discomfort stays small.
"""

from __future__ import annotations

import json
import math
import tempfile
import time as _time
from pathlib import Path
from typing import Any

import numpy as np

from semantic_mpc.errors import LoopError

__all__ = ["run"]


def run(*, controller: str = "mpc-1r1c-every-step", out: str | Path | None = None) -> dict[str, Any]:
    """Run the benchmark; return its JSON-able result (raises LoopError when it is wrong)."""
    from semantic_mpc.loop.orchestrate import run_experiment
    from semantic_mpc.loop.presets import demo_experiment
    from semantic_mpc.loop.report import load_trace

    exp = demo_experiment()
    if all(c.name != controller for c in exp.controllers):  # a preset the demo does not run
        import dataclasses

        from semantic_mpc.control.options import parse_options
        from semantic_mpc.loop.experiment import PRESETS, ControllerConfig

        if controller not in PRESETS:
            raise LoopError(f"bench loop: {controller!r} is neither a demo controller nor a "
                            f"preset ({sorted(PRESETS)})")
        family, preset = PRESETS[controller]
        cfg = ControllerConfig(name=controller, kind=controller, family=family,
                               options=parse_options(family, preset, where=controller))
        exp = dataclasses.replace(exp, controllers=(*exp.controllers, cfg))
    with tempfile.TemporaryDirectory(prefix="smpc-bench-loop-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        t0 = _time.perf_counter()
        res = run_experiment(exp, folder, workers=1, controllers=[controller], report=False)
        wall = _time.perf_counter() - t0
        r = res.runs[controller]
        if not r.success or r.kpis is None or r.run_dir is None:
            raise LoopError(f"bench loop: the run failed: {r.message}")
        timing = json.loads((r.run_dir / "timing.json").read_text(encoding="utf-8"))
        trace = load_trace(r.run_dir)
    k = r.kpis
    n = k.steps
    if n != exp.period.steps:
        raise LoopError(f"bench loop: {n} of {exp.period.steps} steps ran")
    if controller.endswith("every-step") and not k.si_share == 1.0:
        raise LoopError(f"bench loop: SI ran on {k.si_share:.1%} of the eligible steps, not all")
    if not (math.isfinite(k.cost_eur) and k.cost_eur > 0 and k.tdis_occupied_kh < 5.0):
        raise LoopError(f"bench loop: implausible KPIs: cost {k.cost_eur}, occupied discomfort "
                        f"{k.tdis_occupied_kh} K h")
    solve = trace["solve_ms"].to_numpy(float)
    mpc_s = float(np.nansum(solve)) / 1000.0
    ms = 1000.0 / n
    si_s = float(timing.get("si_s", 0.0))
    ctrl_s = float(timing["controller_s"])
    read_s = float(timing["store_read_s"])
    return {
        "controller": controller,
        "steps": n,
        "total_s": wall,
        "loop_s": float(timing["wall_s"]),
        "per_step_ms": {
            "store_write": float(timing["store_write_s"]) * ms,
            "store_read": read_s * ms,
            "si": si_s * ms,
            "mpc": mpc_s * ms,
            "plant": float(timing["plant_s"]) * ms,
            "controller_other": max(ctrl_s - si_s - mpc_s - read_s, 0.0) * ms,
        },
        "store_reads": int(timing["store_reads"]),
        "points_read": int(timing.get("points_read", 0)),
        "si_count": k.si_count,
        "cost_eur": k.cost_eur,
        "tdis_occupied_kh": k.tdis_occupied_kh,
        "target_total_s": 30.0,
        "meets_target": wall <= 30.0,
    }
