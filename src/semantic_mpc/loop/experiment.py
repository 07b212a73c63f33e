"""One TOML file describes a closed-loop experiment; :func:`load_experiment` validates it.

Example (``examples/demo.toml`` and ``examples/reproduce.toml`` are complete ones)::

    name = "demo"
    seed = 1                          # seeds sensor noise and noisy forecasts
    sensor_noise = 0.0                # K, std of Gaussian noise on the measured zone temperature
    workers = 2                       # parallel controller runs (processes)

    [building]                        # exactly one of: graph, ifc, generate
    generate = { case = "600", site = "denver" }   # author the BESTEST IFC
    # ifc = "model.ifc"               # or an IFC file of your own
    # graph = "graph.ttl"             # or a finished graph (Turtle)
    spec = "bestest600/spec.toml"     # HVAC/points/forecasts/controller spec (with ifc/generate;
                                      # with generate it applies to the generated case's zone)
    zone = "BESTEST_case600"          # "BESTEST_case900" with generate = { case = "900" }
    # zones = "all"                   # instead of zone: every heated zone (one that has an
                                      # HVAC actuator in the graph) under one building
                                      # controller, or a list of labels: zones = ["1", "2"]

    [stores]                          # "{out}" is the run's output folder
    graph = "oxigraph:{out}/graph"
    timeseries = "duckdb:{out}/ts"    # a folder: one DuckDB file per controller

    [period]                          # or several: [periods.winter], [periods.summer], ...
    start = "2018-07-01T00:00:00Z"    # UTC
    end = "2018-08-01T00:00:00Z"
    dt = 300                          # s (must equal the graph's dt unless override_dt = true)
    warmup_h = 48                     # plant warm-up under rbc-setback before start (not scored)

    [plant]
    kind = "energyplus"               # or "rc" (the reference RC plant)
    weather = "pyenergyplus:denver"   # an EPW path, or a weather file shipped by pyenergyplus
    case = "600"
    site = "denver"

    [forecasts]                       # optional: override the sources the graph names
    # weather = "..."; price = "..."; occupancy = "..."

    [overrides]                       # optional: replace the graph's horizons (hours)
    # prediction_horizon_h = 8; trigger_horizon_h = 24; identification_horizon_h = 168

    [controllers.mpc]                 # the table name is the preset (see PRESETS) ...
    [controllers.my-mpc]              # ... or any name with kind = one of the presets
    kind = "mpc"
    back_off = 0.5

Paths are relative to the TOML file's folder; ``${shared}`` expands to the shared data folder
(``--shared``). Unknown keys, unknown presets, unknown options and missing files raise
:class:`~semantic_mpc.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from semantic_mpc._toml import load_toml, one_line
from semantic_mpc.errors import ConfigError
from semantic_mpc.plant.weather import pyenergyplus_weather

__all__ = [
    "BuildingSource",
    "ControllerConfig",
    "Experiment",
    "OURS",
    "PRESETS",
    "PeriodConfig",
    "PlantConfig",
    "StoresConfig",
    "load_experiment",
    "parse_experiment",
    "pyenergyplus_weather",
]

#: The preset controllers: kind -> (family, option overrides). Options left out take the
#: family's defaults (:mod:`semantic_mpc.control.options`), which take the graph's controller
#: settings (back-off, solar input, trigger threshold, penalties) where they are None.
#: Our MPC (issue 12; chosen on the reproduce month only, docs/results.md "Tuning"): the
#: two-state model with its Kalman filter, offset-free, identified from the first day on, the
#: band tightened by the 0.99-quantile of the model's own k-step errors (the graph's fixed
#: back-off as the prior); move suppression is the graph's (smpc:movePenalty); the trigger
#: fires 0.02 K above the error after the last fit (event-relative margin; 0.05 in the policy:
#: within 0.3 % of SI at every step on that month, examples/tune-reproduce.toml).
OURS: dict[str, Any] = {"model": "2state", "offset_free": True, "si_start_h": 24.0,
                        "back_off": "horizon:0.98", "margin": 0.02, "warmup_learning": True}
PRESETS: dict[str, tuple[str, dict[str, Any]]] = {
    # our defaults
    "mpc": ("mpc", dict(OURS)),
    "mpc-every-step": ("mpc", {**OURS, "si_mode": "every_step"}),
    "mpc-fixed": ("mpc", {**OURS, "si_mode": "never"}),
    # our earlier defaults on the paper's 1R1C (the graph's back-off, SI after N_s, no move
    # suppression)
    "mpc-1r1c": ("mpc", {"model": "1r1c", "move_penalty": 0.0}),
    "mpc-1r1c-every-step": ("mpc", {"model": "1r1c", "move_penalty": 0.0,
                                    "si_mode": "every_step"}),
    # the paper's exact settings: GHI solar input, total capacity, rho = 0.1 K absolute, no back-off
    "mpc-paper": ("mpc", {"model": "1r1c", "solar_input": "ghi", "capacity_mode": "total",
                          "si_mode": "event", "threshold": 0.1, "back_off": 0.0,
                          "move_penalty": 0.0}),
    "rbc-paper": ("rbc", {"mode": "paper"}),
    "rbc-setback": ("rbc", {"mode": "setback"}),
    # the set-back RBC with its occupied set-points moved inward from the comfort band by the
    # smallest margin that keeps occupied discomfort <= 0.5 K h, searched on the evaluated
    # period by the experiment (semantic_mpc.loop.tuning): the baseline to quote savings against
    "rbc-tuned": ("rbc", {"mode": "setback", "tune": True}),
    # the bound: the MPC on the plant's own model, state and disturbances (plant kind "rc";
    # semantic_mpc.control.oracle), no back-off
    "mpc-oracle": ("oracle", {}),
    # the MPC service over HTTP (semantic_mpc.services.remote; needs url = "http://...")
    "remote": ("remote", {}),
}

_TOP = {"name", "seed", "sensor_noise", "workers", "building", "stores", "period", "periods",
        "plant",
        "forecasts", "controllers", "description", "overrides", "faults"}
#: [overrides]: controller settings that replace the graph's (hours), for experiments
_OVERRIDES = {"prediction_horizon_h", "trigger_horizon_h", "identification_horizon_h"}
_BUILDING = {"graph", "ifc", "generate", "spec", "zone", "zones", "space_boundaries"}
_GENERATE = {"case", "site"}
_STORES = {"graph", "timeseries"}
_PERIOD = {"start", "end", "dt", "override_dt", "warmup_h"}
_FORECASTS = {"weather", "price", "occupancy"}


@dataclass(frozen=True, kw_only=True)
class BuildingSource:
    """Where the graph comes from: a Turtle graph, an IFC file + spec, or a generated IFC;
    and what it controls: one ``zone`` (the single-zone loop) or ``zones`` ("all": every
    heated zone, or a tuple of labels / names / IRIs: the building loop)."""

    zone: str = ""
    graph: Path | None = None
    ifc: Path | None = None
    generate: dict[str, str] | None = None  # {"case": "600", "site": "denver"}
    spec: Path | None = None
    zones: str | tuple[str, ...] | None = None
    #: False: the IFC's IfcRelSpaceBoundary relations are ignored (faces from the geometry)
    space_boundaries: bool = True

    @property
    def multizone(self) -> bool:
        """Whether the experiment runs the building loop (``zones`` given)."""
        return self.zones is not None

    @property
    def zone_selection(self) -> tuple[str, ...] | None:
        """The zones asked for (None: every heated zone); single-zone: ``(zone,)``."""
        if self.zones is None:
            return (self.zone,)
        return None if self.zones == "all" else tuple(self.zones)


@dataclass(frozen=True, kw_only=True)
class StoresConfig:
    """Store URLs; ``{out}`` is replaced by the output folder at run time."""

    graph: str = "oxigraph:{out}/graph"
    timeseries: str = "duckdb:{out}/ts"

    def resolve(self, out: Path) -> StoresConfig:
        return StoresConfig(graph=self.graph.replace("{out}", str(out)),
                            timeseries=self.timeseries.replace("{out}", str(out)))


@dataclass(frozen=True, kw_only=True)
class PeriodConfig:
    """Simulated period [start, end) in UTC and the step [s]."""

    start: pd.Timestamp
    end: pd.Timestamp
    dt: float = 300.0
    override_dt: bool = False
    warmup: float = 0.0  # s of plant warm-up under rbc-setback before start (not evaluated)

    @property
    def steps(self) -> int:
        return int(round((self.end - self.start).total_seconds() / self.dt))


@dataclass(frozen=True, kw_only=True)
class PlantConfig:
    """The emulator: a registered ``kind`` (see :mod:`semantic_mpc.plant.registry`) and its
    validated options (for the BESTEST kinds: ``weather``, ``case``, ``site``,
    ``internal_gains``)."""

    kind: str = "energyplus"
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """One controller run: ``family`` "mpc" or "rbc", with its typed options
    (:class:`~semantic_mpc.control.options.MPCControllerOptions` or
    :class:`~semantic_mpc.control.options.RBCControllerOptions`)."""

    name: str
    kind: str
    family: str
    options: Any = None

    def options_dict(self) -> dict[str, Any]:
        """The options as plain JSON-able data (checkpoints, kpis.json)."""
        return _plain(dataclasses.asdict(self.options)) if self.options is not None else {}


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    return x


@dataclass(frozen=True, kw_only=True)
class Experiment:
    """A validated experiment."""

    name: str
    building: BuildingSource
    stores: StoresConfig
    period: PeriodConfig
    plant: PlantConfig
    controllers: tuple[ControllerConfig, ...]
    forecasts: dict[str, str] = field(default_factory=dict)
    #: setup fields replacing the graph's (seconds): prediction/trigger/identification_horizon
    overrides: dict[str, float] = field(default_factory=dict)
    seed: int = 0
    sensor_noise: float = 0.0  # K
    #: injected sensor faults (loop.faults.FaultSpec)
    faults: tuple[Any, ...] = ()
    workers: int = 2
    path: Path | None = None
    description: str = ""
    #: ``[periods.NAME]``: several periods, each run as the experiment with that period into
    #: ``out/NAME`` (``period`` is the first); empty with a single ``[period]``
    periods: dict[str, PeriodConfig] = field(default_factory=dict)

    def controller(self, name: str) -> ControllerConfig:
        for c in self.controllers:
            if c.name == name:
                return c
        raise ConfigError(f"controller {name!r} is not in the experiment; it has "
                          f"{[c.name for c in self.controllers]}")


class _Ctx:
    def __init__(self, source: str, base: Path, shared: Path | None) -> None:
        self.source = source
        self.base = base
        self.shared = shared

    def err(self, key: str, msg: str) -> ConfigError:
        return ConfigError(one_line(f"{self.source}: {key}: {msg}"))

    def table(self, data: Any, key: str, allowed: set[str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.err(key, f"expected a table, got {type(data).__name__}")
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise self.err(f"{key}.{unknown[0]}" if key else unknown[0],
                           f"unknown key; expected one of {sorted(allowed)}")
        return data

    def string(self, data: dict[str, Any], key: str, where: str, default: Any = ...) -> Any:
        if key not in data:
            if default is ...:
                raise self.err(f"{where}.{key}" if where else key, "missing key")
            return default
        v = data[key]
        if not isinstance(v, str) or not v.strip():
            raise self.err(f"{where}.{key}" if where else key,
                           f"expected a non-empty string, got {v!r}")
        return v

    def path(self, value: str, key: str, *, must_exist: bool = True) -> Path:
        if "${shared}" in value:
            if self.shared is None:
                raise self.err(key, f"{value!r} uses ${{shared}} but no shared data folder is "
                                    "known (pass --shared or set SEMANTIC_MPC_SHARED)")
            value = value.replace("${shared}", str(self.shared))
        p = Path(value).expanduser()
        if not p.is_absolute():
            p = (self.base / p).resolve()
        if must_exist and not p.exists():
            raise self.err(key, f"file not found: {p}")
        return p

    def number(self, data: dict[str, Any], key: str, where: str, default: float,
               *, minimum: float = 0.0, strict: bool = False) -> float:
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or (
                v <= minimum if strict else v < minimum):
            bound = f"> {minimum}" if strict else f">= {minimum}"
            raise self.err(f"{where}.{key}" if where else key,
                           f"expected a finite number {bound}, got {v!r}")
        return float(v)


def _timestamp(ctx: _Ctx, value: Any, key: str) -> pd.Timestamp:
    try:
        ts = pd.Timestamp(value)
    except (ValueError, TypeError, OverflowError) as exc:
        raise ctx.err(key, f"expected an ISO 8601 date-time, got {value!r} ({exc})") from None
    if ts is pd.NaT:
        raise ctx.err(key, f"expected an ISO 8601 date-time, got {value!r}")
    if ts.tzinfo is None:
        raise ctx.err(key, f"{value!r} has no time zone; write it in UTC, e.g. "
                           "'2018-07-01T00:00:00Z'")
    return ts.tz_convert("UTC")


def _period(ctx: _Ctx, data: Any, key: str) -> PeriodConfig:
    p = ctx.table(data, key, _PERIOD)
    for k in ("start", "end"):
        if k not in p:
            raise ctx.err(f"{key}.{k}", "missing key")
    start = _timestamp(ctx, p["start"], f"{key}.start")
    end = _timestamp(ctx, p["end"], f"{key}.end")
    if end <= start:
        raise ctx.err(f"{key}.end", f"{end.isoformat()} is not after {key}.start "
                                    f"{start.isoformat()}")
    dt = ctx.number(p, "dt", key, 300.0, strict=True)
    if abs((end - start).total_seconds() / dt - round((end - start).total_seconds() / dt)) > 1e-9:
        raise ctx.err(f"{key}.dt", f"the period is not a whole number of steps of {dt} s")
    warmup = ctx.number(p, "warmup_h", key, 0.0) * 3600.0
    return PeriodConfig(start=start, end=end, dt=dt, override_dt=bool(p.get("override_dt", False)),
                        warmup=warmup)


def _controller(ctx: _Ctx, name: str, data: Any) -> ControllerConfig:
    from semantic_mpc.control.options import parse_options

    key = f"controllers.{name}"
    if not isinstance(data, dict):
        raise ctx.err(key, f"expected a table, got {type(data).__name__}")
    data = dict(data)
    kind = data.pop("kind", name)
    if not isinstance(kind, str) or kind not in PRESETS:
        raise ctx.err(f"{key}.kind" if "kind" in data or kind != name else key,
                      f"unknown controller {kind!r}; expected one of {sorted(PRESETS)}")
    family, preset = PRESETS[kind]
    options = parse_options(family, {**preset, **data}, where=f"{ctx.source}: {key}")
    return ControllerConfig(name=name, kind=kind, family=family, options=options)


def parse_experiment(data: dict[str, Any], *, source: str = "<experiment>",
                     base: Path | None = None, shared: Path | None = None) -> Experiment:
    """Validate an experiment given as a dict (the parsed TOML).

    Args:
        data: the TOML document as a dict.
        source: the file name, for error messages.
        base: folder that relative paths are taken from (default: the current directory).
        shared: the shared data folder that ``${shared}`` expands to.
    """
    ctx = _Ctx(source, (base or Path.cwd()).resolve(), shared)
    ctx.table(data, "", _TOP)
    name = ctx.string(data, "name", "", "experiment")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ctx.err("seed", f"expected a non-negative integer, got {seed!r}")
    noise = ctx.number(data, "sensor_noise", "", 0.0)
    workers = data.get("workers", 2)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ctx.err("workers", f"expected a positive integer, got {workers!r}")

    if "building" not in data:
        raise ctx.err("building", "missing table")
    b = ctx.table(data["building"], "building", _BUILDING)
    if ("zone" in b) == ("zones" in b):
        raise ctx.err("building.zone", "give exactly one of 'zone' (one zone, its own "
                                       "controller) and 'zones' (\"all\" or a list of zone "
                                       "labels: one controller for the building)")
    zone = ctx.string(b, "zone", "building", "")
    zones: str | tuple[str, ...] | None = None
    if "zones" in b:
        zv = b["zones"]
        if zv == "all":
            zones = "all"
        elif (isinstance(zv, list) and zv
              and all(isinstance(x, str) and x.strip() for x in zv)):
            dup = sorted({x for x in zv if zv.count(x) > 1})
            if dup:
                raise ctx.err("building.zones", f"zone {dup[0]!r} is listed twice")
            zones = tuple(zv)
        else:
            raise ctx.err("building.zones", f"expected \"all\" or a non-empty list of zone "
                                            f"labels, got {zv!r}")
    given = [k for k in ("graph", "ifc", "generate") if k in b]
    if len(given) != 1:
        raise ctx.err("building", f"give exactly one of 'graph', 'ifc', 'generate', got "
                                  f"{given or 'none'}")
    graph = ifc = spec = None
    generate = None
    if "graph" in b:
        graph = ctx.path(ctx.string(b, "graph", "building"), "building.graph")
    if "ifc" in b:
        ifc = ctx.path(ctx.string(b, "ifc", "building"), "building.ifc")
    if "generate" in b:
        g = ctx.table(b["generate"], "building.generate", _GENERATE)
        generate = {"case": str(g.get("case", "600")), "site": str(g.get("site", "denver"))}
    if "spec" in b:
        spec = ctx.path(ctx.string(b, "spec", "building"), "building.spec")
    elif graph is None:
        raise ctx.err("building.spec", "missing key: an IFC (given or generated) needs the "
                                       "HVAC/points/forecasts/controller spec")
    sb = b.get("space_boundaries", True)
    if not isinstance(sb, bool):
        raise ctx.err("building.space_boundaries", f"expected true (use the IFC's space "
                                                   f"boundaries) or false, got {sb!r}")
    if not sb and ifc is None:
        raise ctx.err("building.space_boundaries", "applies to a given 'ifc' only")
    building = BuildingSource(zone=zone, zones=zones, graph=graph, ifc=ifc, generate=generate,
                              spec=spec, space_boundaries=sb)

    s = ctx.table(data.get("stores", {}), "stores", _STORES)
    stores = StoresConfig(graph=ctx.string(s, "graph", "stores", "oxigraph:{out}/graph"),
                          timeseries=ctx.string(s, "timeseries", "stores", "duckdb:{out}/ts"))
    from semantic_mpc.config import parse_graph_url, parse_timeseries_url

    parse_graph_url(stores.graph.replace("{out}", "/out"), argument=f"{source}: stores.graph")
    parse_timeseries_url(stores.timeseries.replace("{out}", "/out"),
                         argument=f"{source}: stores.timeseries")

    if "period" not in data and "periods" not in data:
        raise ctx.err("period", "missing table")
    if "period" in data and "periods" in data:
        raise ctx.err("period", "give exactly one of [period] (one period) and [periods.NAME] "
                                "(several, e.g. [periods.winter] and [periods.summer])")
    periods: dict[str, PeriodConfig] = {}
    if "period" in data:
        period = _period(ctx, data["period"], "period")
    else:
        ps = data["periods"]
        if not isinstance(ps, dict) or not ps:
            raise ctx.err("periods", "expected tables [periods.NAME] with start and end")
        for pname, ptable in ps.items():
            if not pname.replace("-", "").replace("_", "").isalnum():
                raise ctx.err(f"periods.{pname}", "expected a name of letters, digits, - and _ "
                                                  "(it names the period's output folder)")
            periods[pname] = _period(ctx, ptable, f"periods.{pname}")
        period = next(iter(periods.values()))

    from semantic_mpc.plant.registry import parse_plant_options

    pl = data.get("plant", {})
    if not isinstance(pl, dict):
        raise ctx.err("plant", f"expected a table, got {type(pl).__name__}")
    if generate is not None and pl.get("kind", "energyplus") in ("energyplus", "rc"):
        pl = {"site": generate["site"], **pl}
    kind, popts = parse_plant_options(pl, ctx)
    plant = PlantConfig(kind=kind, options=popts)

    f = ctx.table(data.get("forecasts", {}), "forecasts", _FORECASTS)
    forecasts: dict[str, str] = {}
    for k, v in f.items():
        v = ctx.string(f, k, "forecasts")
        if v.startswith("pyenergyplus:"):
            try:
                forecasts[k] = str(pyenergyplus_weather(v.split(":", 1)[1]))
            except ConfigError as exc:
                raise ctx.err(f"forecasts.{k}", str(exc)) from None
        elif "/" in v or "\\" in v or "." in v:
            forecasts[k] = str(ctx.path(v, f"forecasts.{k}"))
        else:  # a keyword the forecast service understands (e.g. "tariff", "din16798")
            forecasts[k] = v

    o = ctx.table(data.get("overrides", {}), "overrides", _OVERRIDES)
    overrides = {k[:-2]: ctx.number(o, k, "overrides", 0.0, strict=True) * 3600.0 for k in o}

    cs = data.get("controllers")
    if not cs:
        raise ctx.err("controllers", "missing table: name at least one controller, e.g. "
                                     "[controllers.mpc]")
    if not isinstance(cs, dict):
        raise ctx.err("controllers", f"expected a table, got {type(cs).__name__}")
    controllers = tuple(_controller(ctx, n, v) for n, v in cs.items())
    from semantic_mpc.loop.faults import parse_faults

    faults = parse_faults(data.get("faults"), source=source)
    if building.multizone:  # which zones they name is checked when the graph is built
        for i, fs in enumerate(faults):
            if fs.kind == "solver" and fs.zone is not None:
                raise ctx.err(f"faults[{i}].zone", "a 'solver' fault fails the building's one "
                                                   f"LP for every zone; leave zone out (got "
                                                   f"{fs.zone!r})")
    return Experiment(name=name, building=building, stores=stores, period=period,
                      periods=periods, plant=plant,
                      controllers=controllers, forecasts=forecasts, overrides=overrides,
                      faults=faults,
                      seed=seed,
                      sensor_noise=noise, workers=workers,
                      description=str(data.get("description", "")))


def load_experiment(path: str | Path, *, shared: Path | None = None) -> Experiment:
    """Read and validate an experiment TOML file (see the module docstring)."""
    path = Path(path)
    data = load_toml(path, what="experiment file")
    if shared is None:
        from semantic_mpc._shared import shared_dir

        shared = shared_dir()
    exp = parse_experiment(data, source=str(path), base=path.resolve().parent, shared=shared)
    return dataclasses.replace(exp, path=path.resolve())
