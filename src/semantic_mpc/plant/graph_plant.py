"""The ``energyplus-graph`` plant: EnergyPlus generated from the building graph.

The plant reads the same IFC (and spec) as the controller's graph, builds a
:class:`~semantic_mpc.buildings.multizone.MultiZoneBuilding` from it
(:func:`semantic_mpc.integration.building_model.building_from_graph`) and runs it in the
co-simulation worker of :class:`~semantic_mpc.plant.energyplus.EnergyPlusPlant` (one code path
for both kinds). :class:`GraphEnergyPlusPlant` actuates one zone (a :class:`Plant`);
:class:`GraphEnergyPlusZonesPlant` actuates every listed zone (a :class:`MultiZonePlant`), one
pipe message per step for all of them. Both list in ``defaults`` every value the generator
assumed (:func:`plant_defaults`). :func:`annual_ideal_loads` runs the model a year with ideal
loads in every zone (the ASHRAE 140 test of the graph path).
"""

from __future__ import annotations

import datetime as _dt
import logging
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from semantic_mpc.buildings.multizone import MultiZoneBuilding, ZoneModel
from semantic_mpc.errors import PlantError, ValidationError
from semantic_mpc.plant._ep_worker import read_err, unpack_measurement
from semantic_mpc.plant.base import MultiZonePlant, ZonesMeasurement
from semantic_mpc.plant.energyplus import EnergyPlusPlant, EnergyPlusRun
from semantic_mpc.plant.idf_graph import actuator_objects, graph_idf, idf_assumptions

__all__ = ["AnnualLoads", "GraphEnergyPlusPlant", "GraphEnergyPlusZonesPlant",
           "annual_ideal_loads", "model_from_sources", "plant_defaults", "resolve_zones"]


def plant_defaults(building: MultiZoneBuilding, *, actuated: Sequence[str] = (),
                   other_zones: str = "ideal",
                   other_setpoints: tuple[float, float] = (20.0, 26.0),
                   internal_gains: str = "actuated") -> tuple[dict[str, Any], ...]:
    """Every value the generator assumed for ``building``'s plant, as ``{"what", "where",
    "value", "why"}`` records: the graph reader's (``building.defaults``: missing or zero
    material properties, g-values, infiltration, ground, ...) and the IDF writer's
    (:func:`~semantic_mpc.plant.idf_graph.idf_assumptions`)."""
    out: list[dict[str, Any]] = []
    for d in building.defaults:
        what = str(d.get("property", ""))
        if d.get("layer") is not None:
            what += f" of layer {d['layer']}" + (f" ({d['material']})" if d.get("material")
                                                 else "")
        label, element = str(d.get("label") or ""), str(d.get("element") or "")
        where = (f"{label} ({element})" if label and element else label or element
                 or "building")
        value = d.get("value")
        out.append({"what": what, "where": where,
                    "value": list(value) if isinstance(value, tuple) else value,
                    "why": str(d.get("source", ""))})
    out += idf_assumptions(building, actuated=actuated, other_zones=other_zones,
                           other_setpoints=other_setpoints, internal_gains=internal_gains)
    return tuple(out)


def resolve_zones(building: MultiZoneBuilding, zones: Sequence[str]) -> list[ZoneModel]:
    """The building's zones named by ``zones`` (each an IRI, a label or an EnergyPlus name:
    ``ControllerSetup.zone`` is the zone's IRI); ValidationError naming a zone the building
    does not have and the zones it has, or a zone listed twice."""
    if isinstance(zones, str) or not zones:
        raise ValidationError(f"zones: expected a non-empty list of zone names or IRIs, got "
                              f"{zones!r}")
    out: list[ZoneModel] = []
    for name in zones:
        by_iri = [z for z in building.zones if z.iri == name]
        match = by_iri or [z for z in building.zones if name in (z.label, z.name)]
        if len(match) != 1:
            have = "; ".join(f"{z.label or z.name} ({z.iri})" for z in building.zones)
            why = "has no zone" if not match else "has several zones named"
            raise ValidationError(f"zones: building {building.name!r} {why} {name!r}; its "
                                  f"zones: {have}")
        if match[0] in out:
            raise ValidationError(f"zones: {name!r} is listed twice (zone {match[0].label!r})")
        out.append(match[0])
    return out

log = logging.getLogger(__name__)


class GraphEnergyPlusPlant(EnergyPlusPlant):
    """:class:`EnergyPlusPlant` of a :class:`MultiZoneBuilding`; the HVAC and the actuated
    gains serve ``building.controlled``; the other zones follow ``other_zones`` ("ideal":
    ideal loads between ``other_setpoints`` [degC]; "free": floating)."""

    def __init__(self, building: MultiZoneBuilding, *, other_zones: str = "ideal",
                 other_setpoints: tuple[float, float] = (20.0, 26.0), **kwargs: Any) -> None:
        self.other_zones = other_zones
        self.other_setpoints = other_setpoints
        super().__init__(building, **kwargs)  # type: ignore[arg-type]
        #: every value the generator assumed: ``{"what", "where", "value", "why"}``
        self.defaults = plant_defaults(
            building, actuated=[building.zone_name], other_zones=other_zones,
            other_setpoints=other_setpoints, internal_gains=self.internal_gains)
        _log_defaults(building, self.defaults)

    def _check_building(self, building: Any) -> None:
        if not isinstance(building, MultiZoneBuilding):
            raise ValidationError(
                f"building: expected a MultiZoneBuilding, got {type(building).__name__}")

    def _idf(self, building: Any, *, start_local: Any, end_local: Any,
             timesteps_per_hour: int) -> str:
        return graph_idf(building, start_local=start_local, end_local=end_local,
                         timesteps_per_hour=timesteps_per_hour, hvac="actuated",
                         other_zones=self.other_zones, other_setpoints=self.other_setpoints)


def _log_defaults(building: MultiZoneBuilding, defaults: Sequence[dict[str, Any]]) -> None:
    log.warning("energyplus-graph plant of %s: %d zones, %d assumed values (plant.defaults; "
                "'semantic-mpc plant graph-model' lists them)", building.name,
                len(building.zones), len(defaults))
    for d in defaults:
        log.info("assumed: %s: %s = %s (%s)", d["where"], d["what"], d["value"], d["why"])


class GraphEnergyPlusZonesPlant(EnergyPlusRun, MultiZonePlant):
    """The multi-zone EnergyPlus plant of a :class:`MultiZoneBuilding`: every zone of
    ``zones`` has its own actuated convective HVAC ``OtherEquipment`` and its own actuated
    internal gains; the other zones follow ``other_zones`` ("ideal": ideal loads between
    ``other_setpoints`` [degC]; "free": floating).

    ``zones`` names the controlled zones as the graph knows them (IRI, label or EnergyPlus
    name; ``plant.zones`` keeps them as given, in that order). ``step(q_hvac=[...],
    q_int=[...])`` sets every zone's heat (and gains, ``internal_gains="actuated"``) in one
    message; the :class:`ZonesMeasurement` carries each zone's mean air temperature and the
    heat and gains EnergyPlus delivered. ``extras``: ``q_sol_trans.<i>`` [W] solar
    transmitted through zone i's windows, ``ep_month``, ``ep_day``.
    """

    def __init__(self, building: MultiZoneBuilding, *, zones: Sequence[str], weather: Any,
                 start: Any, end: Any, dt: float = 300.0, internal_gains: str = "actuated",
                 other_zones: str = "ideal",
                 other_setpoints: tuple[float, float] = (20.0, 26.0), workdir: Any = None,
                 startup_timeout: float = 300.0, step_timeout: float = 60.0) -> None:
        super().__init__()
        if not isinstance(building, MultiZoneBuilding):
            raise ValidationError(
                f"building: expected a MultiZoneBuilding, got {type(building).__name__}")
        models = resolve_zones(building, zones)
        self.building = building
        self.zones = tuple(str(z) for z in zones)
        self.zone_models = tuple(models)
        self.other_zones = other_zones
        self.other_setpoints = other_setpoints
        first, last, per_hour = self._init_run(
            site=building.site, weather=weather, start=start, end=end, dt=dt,
            internal_gains=internal_gains, workdir=workdir, startup_timeout=startup_timeout,
            step_timeout=step_timeout)
        names = [z.name for z in models]
        self._objects = actuator_objects(names)
        self.idf_text = graph_idf(building, start_local=first, end_local=last,
                                  timesteps_per_hour=per_hour, hvac="actuated",
                                  other_zones=other_zones, other_setpoints=other_setpoints,
                                  actuated=names)
        #: every value the generator assumed: ``{"what", "where", "value", "why"}``
        self.defaults = plant_defaults(building, actuated=names, other_zones=other_zones,
                                       other_setpoints=other_setpoints,
                                       internal_gains=internal_gains)
        _log_defaults(building, self.defaults)

    def _worker_zones(self) -> tuple[list[str], list[str], list[str]]:
        return ([z.name for z in self.zone_models], [h for h, _ in self._objects],
                [g for _, g in self._objects])

    def _measurement(self, msg: bytes, when: pd.Timestamp) -> ZonesMeasurement:
        (t_amb, ghi, month, day, _, _), zones = unpack_measurement(msg, len(self.zones))
        extras = {f"q_sol_trans.{i}": z[3] for i, z in enumerate(zones)}
        extras.update(ep_month=float(month), ep_day=float(day))
        return ZonesMeasurement(time=when, t_zones=tuple(z[0] for z in zones),
                                q_hvac=tuple(z[1] for z in zones), t_amb=t_amb, ghi=ghi,
                                q_int=tuple(z[2] for z in zones), extras=extras)

    def _reset(self) -> ZonesMeasurement:
        self._start_worker()
        return self._measurement(self._receive(self.startup_timeout), self.start)

    def _step(self, q_hvac: tuple[float, ...],
              q_int: tuple[float, ...] | None) -> ZonesMeasurement:
        if q_int is not None and self.internal_gains != "actuated":
            raise ValidationError(
                "q_int: this plant uses constant gains (internal_gains='standard'); build it "
                "with internal_gains='actuated'")
        msg = self._exchange(q_hvac, q_int)
        assert self._k is not None
        return self._measurement(msg, self._time_after(self._k + 1))


def model_from_sources(*, weather: Path, ifc: Path | None = None, spec: Path | None = None,
                       graph: Path | None = None, internal_gains: float = 0.0,
                       site_from: str = "weather",
                       space_boundaries: bool = True) -> MultiZoneBuilding:
    """Build the graph (IFC + spec, or a Turtle file) and read the multi-zone model at the
    weather file's site, checked against the graph's IfcSite (error naming both);
    ``space_boundaries=False`` ignores the IFC's space boundaries (the geometry path)."""
    from semantic_mpc.bim.build import build_graph
    from semantic_mpc.buildings.sites import check_site, epw_site
    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.integration.building_model import building_from_graph

    header = epw_site(Path(weather))
    if graph is not None:
        from semantic_mpc.graph.store import parse_rdf

        g = parse_rdf(Path(graph))
    else:
        g = build_graph(ifc=ifc, spec=spec, space_boundaries=space_boundaries)
    store = open_graph_store("oxigraph::memory:")
    try:
        store.load(g)
        source = ifc or graph
        model = building_from_graph(store, site=header, internal_gains=internal_gains,
                                    name=Path(source).stem if source is not None else None)
        rows = store.select("zone-info", {"zone": _first_zone(model)})
    finally:
        store.close()
    if rows and rows[0].get("latitude") is not None and rows[0].get("longitude") is not None:
        from semantic_mpc.buildings.definition import Site

        r = rows[0]
        ifc_site = Site(name=str(r.get("site", "IfcSite")).rsplit("/", 1)[-1],
                        latitude=float(str(r["latitude"])), longitude=float(str(r["longitude"])),
                        elevation=float(str(r.get("elevation") or 0.0)),
                        timezone=header.timezone, utc_offset=header.utc_offset)
        check_site(ifc_site, header, a_from="the graph's IfcSite",
                   b_from=f"weather file {Path(weather).name}", check_elevation=False)
    return model


def _first_zone(model: MultiZoneBuilding) -> Any:
    from rdflib import URIRef

    return URIRef(model.zones[0].iri)


@dataclass(kw_only=True)
class AnnualLoads:
    """Annual ideal loads of a generated model: per zone and in total [MWh], peaks [kW]."""

    heating: float
    cooling: float
    peak_heating: float
    peak_cooling: float
    by_zone: dict[str, dict[str, float]] = field(default_factory=dict)
    wall_time: float = 0.0
    idf: str = ""


_RUNNER = """
import sys
from pyenergyplus.api import EnergyPlusAPI
api = EnergyPlusAPI()
state = api.state_manager.new_state()
api.runtime.set_console_output_status(state, False)
sys.exit(api.runtime.run_energyplus(state, ["-d", sys.argv[1], "-w", sys.argv[2], sys.argv[3]]))
"""


def annual_ideal_loads(building: MultiZoneBuilding, *, weather: Path, year: int = 2019,
                       timesteps_per_hour: int = 4, heating_setpoint: float = 20.0,
                       cooling_setpoint: float = 27.0, radiative_fraction: float | None = None,
                       timeout: float = 600.0) -> AnnualLoads:
    """One year of ``building`` with ideal loads in every zone (EnergyPlus in a subprocess)."""
    idf = graph_idf(building, start_local=_dt.date(year, 1, 1),
                    end_local=_dt.date(year, 12, 31), timesteps_per_hour=timesteps_per_hour,
                    hvac="ideal", heating_setpoint=heating_setpoint,
                    cooling_setpoint=cooling_setpoint, radiative_fraction=radiative_fraction,
                    output_sqlite=True)
    wd = Path(tempfile.mkdtemp(prefix="smpc-graph-annual-"))
    try:
        (wd / "in.idf").write_text(idf)
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, "-c", _RUNNER, str(wd),
                                   str(Path(weather).resolve()), str(wd / "in.idf")],
                                  cwd=wd, capture_output=True, timeout=timeout)
        except subprocess.TimeoutExpired as exc:
            raise PlantError(f"EnergyPlus annual run exceeded {timeout:g} s",
                             err_lines=read_err(wd)) from exc
        wall = time.perf_counter() - t0
        err = read_err(wd)
        if proc.returncode != 0 or not (wd / "eplusout.sql").is_file():
            severe = [ln for ln in err if "Severe" in ln or "Fatal" in ln][:3]
            raise PlantError(f"EnergyPlus annual run failed (exit code {proc.returncode}): "
                             f"{'; '.join(severe) or proc.stderr.decode()[-300:]}",
                             err_lines=err)
        hourly = _hourly_by_zone(wd / "eplusout.sql")
    finally:
        shutil.rmtree(wd, ignore_errors=True)
    by_zone = {z: {k: sum(v) / 3.6e9 for k, v in d.items()} for z, d in hourly.items()}
    n = len(next(iter(hourly.values()))["heating"])
    total_h = [sum(d["heating"][i] for d in hourly.values()) for i in range(n)]
    total_c = [sum(d["cooling"][i] for d in hourly.values()) for i in range(n)]
    return AnnualLoads(heating=sum(total_h) / 3.6e9, cooling=sum(total_c) / 3.6e9,
                       peak_heating=max(total_h) / 3.6e6, peak_cooling=max(total_c) / 3.6e6,
                       by_zone=by_zone, wall_time=wall, idf=idf)


def _hourly_by_zone(sql: Path) -> dict[str, dict[str, list[float]]]:
    con = sqlite3.connect(sql)
    try:
        out: dict[str, dict[str, list[float]]] = {}
        for key, name in (("heating", "Zone Ideal Loads Zone Sensible Heating Energy"),
                          ("cooling", "Zone Ideal Loads Zone Sensible Cooling Energy")):
            rows = con.execute("SELECT ReportDataDictionaryIndex, KeyValue FROM "
                               "ReportDataDictionary WHERE Name = ? AND ReportingFrequency = "
                               "'Hourly'", (name,)).fetchall()
            if not rows:
                raise PlantError(f"EnergyPlus: {sql} has no hourly {name!r}")
            for index, zone in rows:
                out.setdefault(zone, {})[key] = [r[0] for r in con.execute(
                    "SELECT d.Value FROM ReportData d JOIN Time t ON d.TimeIndex = t.TimeIndex "
                    "WHERE d.ReportDataDictionaryIndex = ? AND (t.WarmupFlag IS NULL OR "
                    "t.WarmupFlag = 0) ORDER BY d.TimeIndex", (index,))]
        return out
    finally:
        con.close()
