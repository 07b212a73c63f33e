"""Closed loop, KPIs and report.

- :func:`~semantic_mpc.loop.orchestrate.run_experiment`: an experiment end to end;
- :func:`~semantic_mpc.loop.closed_loop.run_closed_loop`: one controller against one plant;
- :func:`~semantic_mpc.loop.building_loop.run_building_loop`: one building controller against
  one multi-zone plant;
- :mod:`~semantic_mpc.loop.storeio` (store I/O), :mod:`~semantic_mpc.loop.checkpoint`,
  :mod:`~semantic_mpc.loop.disturbances`, :mod:`~semantic_mpc.loop.kpi`,
  :mod:`~semantic_mpc.loop.report`;
- :func:`~semantic_mpc.loop.experiment.load_experiment`: the experiment file.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from semantic_mpc.loop.building_loop import run_building_loop
    from semantic_mpc.loop.closed_loop import RunResult, run_closed_loop
    from semantic_mpc.loop.experiment import Experiment, load_experiment, parse_experiment
    from semantic_mpc.loop.kpi import KPIs, compute_kpis, kpi_table
    from semantic_mpc.loop.orchestrate import ExperimentResult, comparison, run_experiment

#: public name -> its module; imported on first use, so that a process that needs one module
#: of the loop (the services' store I/O) does not import the experiment machinery
_LAZY = {
    "RunResult": "closed_loop", "run_closed_loop": "closed_loop",
    "run_building_loop": "building_loop",
    "Experiment": "experiment", "load_experiment": "experiment",
    "parse_experiment": "experiment",
    "KPIs": "kpi", "compute_kpis": "kpi", "kpi_table": "kpi",
    "ExperimentResult": "orchestrate", "comparison": "orchestrate",
    "run_experiment": "orchestrate",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'semantic_mpc.loop' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"semantic_mpc.loop.{module}"), name)
    globals()[name] = value
    return value


__all__ = [
    "Experiment",
    "ExperimentResult",
    "KPIs",
    "RunResult",
    "comparison",
    "compute_kpis",
    "kpi_table",
    "load_experiment",
    "parse_experiment",
    "run_building_loop",
    "run_closed_loop",
    "run_experiment",
]
