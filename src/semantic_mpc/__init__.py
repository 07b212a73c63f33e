"""semantic-mpc: semantic-assisted economic MPC with event-triggered system identification.

The front door (``import semantic_mpc as smpc``)::

    ifc = smpc.author_bestest(case="600", site="denver", path="bestest600.ifc")
    store = smpc.open_graph_store("oxigraph::memory:")
    store.load(smpc.build_graph(ifc=ifc, spec=smpc.example("bestest600/spec.toml")))
    setup = smpc.controller_setup(store, "BESTEST_case600")
    ...

The package is layered (DESIGN.md §2), bottom up:

- ``bim``, ``graph``, ``timeseries``: data sources and stores;
- ``integration``: reads the graph and builds controller inputs;
- ``forecast``, ``control``: the services' libraries (``control`` imports no RDF code);
- ``plant``: emulators behind one interface and a registry by kind;
- ``loop``: closed loop, experiments, KPIs, report;
- ``services``, ``cli``: thin shells.

Names load on first use, so ``import semantic_mpc`` stays cheap.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from semantic_mpc._version import __version__
from semantic_mpc.errors import (
    ConfigError,
    ForecastError,
    GraphError,
    IdentificationError,
    IFCError,
    LoopError,
    PlantError,
    SemanticMPCError,
    SolverError,
    TimeseriesError,
    ValidationError,
)

__all__ = [
    # graph and stores
    "author_bestest",
    "build_graph",
    "ifc_to_graph",
    "open_graph_store",
    "open_timeseries_store",
    "validate_graph",
    # integration and forecasts
    "building_setup",
    "controller_setup",
    "forecast_for",
    # control
    "ControllerSetup",
    "ControlDecision",
    "EconomicMPC",
    "Horizon",
    "MPCController",
    "MPCControllerOptions",
    "MPCOptions",
    "MPCResult",
    "RBCController",
    "RBCControllerOptions",
    "RuleBasedController",
    "SIPolicy",
    "Theta",
    "identify",
    # plants
    "Plant",
    "make_plant",
    "plant_kinds",
    "register_plant",
    # closed loop
    "compute_kpis",
    "load_experiment",
    "run_building_loop",
    "run_closed_loop",
    "run_experiment",
    # the shipped examples
    "example",
    # errors
    "ConfigError",
    "ForecastError",
    "GraphError",
    "IFCError",
    "IdentificationError",
    "LoopError",
    "PlantError",
    "SemanticMPCError",
    "SolverError",
    "TimeseriesError",
    "ValidationError",
    "__version__",
]

#: public name -> the module that defines it (loaded on first use)
_LAZY: dict[str, str] = {
    "author_bestest": "semantic_mpc.bim.bestest",
    "ifc_to_graph": "semantic_mpc.bim.convert",
    "build_graph": "semantic_mpc.bim.build",
    "open_graph_store": "semantic_mpc.graph.store",
    "validate_graph": "semantic_mpc.graph.validate",
    "open_timeseries_store": "semantic_mpc.timeseries",
    "controller_setup": "semantic_mpc.integration.setup",
    "building_setup": "semantic_mpc.integration.multizone",
    "forecast_for": "semantic_mpc.forecast.service",
    "ControllerSetup": "semantic_mpc.control.setup",
    "Theta": "semantic_mpc.control.setup",
    "ControlDecision": "semantic_mpc.control.controller",
    "Horizon": "semantic_mpc.control.controller",
    "MPCController": "semantic_mpc.control.controller",
    "RBCController": "semantic_mpc.control.controller",
    "MPCControllerOptions": "semantic_mpc.control.options",
    "RBCControllerOptions": "semantic_mpc.control.options",
    "EconomicMPC": "semantic_mpc.control.mpc",
    "MPCOptions": "semantic_mpc.control.mpc",
    "MPCResult": "semantic_mpc.control.mpc",
    "RuleBasedController": "semantic_mpc.control.rbc",
    "SIPolicy": "semantic_mpc.control.identification",
    "identify": "semantic_mpc.control.identification",
    "Plant": "semantic_mpc.plant.base",
    "make_plant": "semantic_mpc.plant.registry",
    "plant_kinds": "semantic_mpc.plant.registry",
    "register_plant": "semantic_mpc.plant.registry",
    "compute_kpis": "semantic_mpc.loop.kpi",
    "load_experiment": "semantic_mpc.loop.experiment",
    "run_building_loop": "semantic_mpc.loop.building_loop",
    "run_closed_loop": "semantic_mpc.loop.closed_loop",
    "run_experiment": "semantic_mpc.loop.orchestrate",
}

if TYPE_CHECKING:  # pragma: no cover
    from semantic_mpc.bim.bestest import author_bestest
    from semantic_mpc.bim.build import build_graph
    from semantic_mpc.bim.convert import ifc_to_graph
    from semantic_mpc.control.controller import (
        ControlDecision,
        Horizon,
        MPCController,
        RBCController,
    )
    from semantic_mpc.control.identification import SIPolicy, identify
    from semantic_mpc.control.mpc import EconomicMPC, MPCOptions, MPCResult
    from semantic_mpc.control.options import MPCControllerOptions, RBCControllerOptions
    from semantic_mpc.control.rbc import RuleBasedController
    from semantic_mpc.control.setup import ControllerSetup, Theta
    from semantic_mpc.forecast.service import forecast as forecast_for
    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.graph.validate import validate_graph
    from semantic_mpc.integration.multizone import building_setup
    from semantic_mpc.integration.setup import controller_setup
    from semantic_mpc.loop.building_loop import run_building_loop
    from semantic_mpc.loop.closed_loop import run_closed_loop
    from semantic_mpc.loop.experiment import load_experiment
    from semantic_mpc.loop.kpi import compute_kpis
    from semantic_mpc.loop.orchestrate import run_experiment
    from semantic_mpc.plant.base import Plant
    from semantic_mpc.plant.registry import make_plant, plant_kinds, register_plant
    from semantic_mpc.timeseries import open_timeseries_store


def example(name: str) -> Path:
    """The path of a file shipped with the package's experiments (``"demo.toml"``,
    ``"reproduce.toml"``, ``"bestest600/spec.toml"``, ``"paper-abox.ttl"``)."""
    from importlib import resources

    base = Path(str(resources.files("semantic_mpc") / "experiments"))
    path = (base / name).resolve()
    if base.resolve() not in path.parents or not path.is_file():
        shipped = sorted(str(p.relative_to(base)) for p in base.rglob("*") if p.is_file())
        raise ConfigError(f"example: no shipped file {name!r}; expected one of {shipped}")
    return path


#: public names that differ from the defining module's (``forecast`` is also the subpackage's
#: name, which Python binds on the package once it is imported)
_RENAMED = {"forecast_for": "forecast"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), _RENAMED.get(name, name))
        globals()[name] = value
        return value
    raise AttributeError(f"module 'semantic_mpc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
