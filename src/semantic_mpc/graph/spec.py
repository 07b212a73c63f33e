"""The user-facing spec: what IFC does not hold, as TOML (Turtle is taken as is) -> RDF.

A spec names the zone (by ``rdfs:label``, local name or IRI of the IFC graph) and adds HVAC
components (FSO + SSN properties with QUDT units), sensor and actuator points (Brick + SOSA,
``ref:hasExternalReference`` timeseries references), forecasts (SEAS) with a time-of-use tariff,
and controller settings (SEAS optimisation + OWL-Time durations). ``examples/bestest600/spec.toml``
is a complete example; ``docs/semantic-model.md`` documents every key.

Quantities that need a unit are written ``{ value = 8, unit = "h" }``; a bare number there is an
error naming the file and key. Unknown keys are errors too.
"""

from __future__ import annotations

import logging
import math
import re
from pathlib import Path
from typing import Any

import rdflib
from rdflib import BNode, Literal, URIRef
from rdflib.namespace import RDF, RDFS, XSD

from semantic_mpc._toml import load_toml, one_line
from semantic_mpc.choices import BACKOFF_MODES, SOLAR_INPUTS
from semantic_mpc.errors import ConfigError
from semantic_mpc.graph.namespaces import (
    BOT,
    BRICK,
    FSO,
    INST,
    QUDT,
    REF,
    SEAS,
    SMPC,
    SOSA,
    SSN,
    TIME,
    UNIT,
    bind_prefixes,
    is_base_iri,
)

__all__ = ["BOPTEST_SIGNALS", "HVAC_KINDS", "OCCUPANCY_PROFILES", "SENSOR_ROLES", "read_spec",
           "spec_to_graph"]

log = logging.getLogger(__name__)

#: hvac kind -> (FSO class, Brick class or None, actuator command class)
HVAC_KINDS: dict[str, tuple[URIRef, URIRef | None, URIRef | None]] = {
    "cooling_coil": (FSO.TreatmentDevice, BRICK.Cooling_Coil, BRICK.Cooling_Command),
    "heating_coil": (FSO.TreatmentDevice, BRICK.Heating_Coil, BRICK.Heating_Command),
    "reheat_coil": (FSO.TreatmentDevice, BRICK.Heating_Coil, BRICK.Reheat_Command),
    "radiator": (FSO.Terminal, BRICK.Radiator, BRICK.Valve_Command),
    "duct": (FSO.Segment, None, None),
    "fan": (FSO.FlowMovingDevice, BRICK.Fan, None),
}
_POWERED = {"cooling_coil", "heating_coil", "reheat_coil", "radiator"}
#: sensor role -> (Brick point class, Brick quantity)
SENSOR_ROLES: dict[str, tuple[URIRef, URIRef]] = {
    "temperature": (BRICK.Zone_Air_Temperature_Sensor, BRICK.Temperature),
    "cooling_setpoint": (BRICK.Zone_Air_Cooling_Temperature_Setpoint, BRICK.Temperature),
    "heating_setpoint": (BRICK.Zone_Air_Heating_Temperature_Setpoint, BRICK.Temperature),
    "occupancy": (BRICK.Occupancy_Count_Sensor, BRICK.Occupancy_Count),
}
_FORECAST_KINDS = {"weather": SMPC.WeatherForecast, "price": SMPC.ElectricityPriceForecast,
                   "occupancy": SMPC.OccupancyForecast}
_DURATION_UNITS = {"s": TIME.unitSecond, "min": TIME.unitMinute, "h": TIME.unitHour,
                   "day": TIME.unitDay, "d": TIME.unitDay, "week": TIME.unitWeek}
_POWER_UNITS = {"W": 1.0, "kW": 1000.0}
_WEEKDAYS = {"mon": TIME.Monday, "tue": TIME.Tuesday, "wed": TIME.Wednesday,
             "thu": TIME.Thursday, "fri": TIME.Friday, "sat": TIME.Saturday, "sun": TIME.Sunday}

_TOP = {"zone", "timeseries", "hvac", "sensor", "forecast", "tariff", "controller", "element",
        "base", "site", "zones", "boptest", "building"}
_ZONE = {"name", "infiltration_ach", "occupancy", "comfort"}
#: keys of a [[zones]] block: what a [zone] table and the per-zone tables hold, plus the match
_ZONES = {"match", "storey", "infiltration_ach", "occupancy", "comfort", "hvac", "sensor",
          "forecast", "controller", "element"}
_SITE = {"time_zone"}
#: [building]: facts of the building that holds the zone(s) (one per spec)
_BUILDING = {"power_limit"}
_COMFORT = {"occupied", "unoccupied", "hours", "weekdays"}
#: [zone] occupancy -> the occupancy profile (forecast source) it stands for
OCCUPANCY_PROFILES = {"office": "din16798-office", "residential": "din16798-residential"}
_TS = {"store"}
_HVAC = {"name", "kind", "nominal_power", "efficiency", "transfers_heat_to", "supplies_fluid_to",
         "returns_fluid_from", "actuator"}
_ACT = {"id", "store"}
_SENSOR = {"name", "role", "id", "store"}
_FORECAST = {"name", "kind", "for", "source", "tariff"}
_TARIFF = {"name", "currency", "source", "period"}
_PERIOD = {"label", "price", "hours", "weekdays", "months"}
_CONTROLLER = {"dt", "prediction_horizon", "trigger_horizon", "identification_horizon",
               "trigger_threshold", "slack_penalty_lower", "slack_penalty_upper", "solar_input",
               "back_off", "back_off_mode", "back_off_lower", "back_off_upper",
               "back_off_quantile", "move_penalty"}
_ELEMENT = {"name", "areal_heat_capacity", "g_value", "u_value", "area", "exposure"}
_EXPOSURES = ("exterior", "interior", "ground")
_BOPTEST = {"testcase", "point"}
_BOPTEST_POINT = {"name", "signal", "of", "quantity", "unit", "description", "minimum",
                  "maximum"}
#: BOPTEST signal kinds of a point reference (the API's inputs, measurements, forecast points)
BOPTEST_SIGNALS = ("input", "measurement", "forecast")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


class _Ctx:
    def __init__(self, file: str, graph: rdflib.Graph, ifc: rdflib.Graph | None,
                 base: str) -> None:
        self.file = file
        self.g = graph
        self.ifc = ifc
        self.base = rdflib.Namespace(base)

    def err(self, key: str, what: str) -> ConfigError:
        return ConfigError(one_line(f"{self.file}: {key}: {what}"))

    def keys(self, table: Any, allowed: set[str], key: str) -> dict[str, Any]:
        if not isinstance(table, dict):
            raise self.err(key, f"expected a table, got {type(table).__name__}")
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise self.err(f"{key}.{unknown[0]}" if key else unknown[0],
                           f"unknown key; expected one of {', '.join(sorted(allowed))}")
        return table

    def req(self, table: dict[str, Any], name: str, key: str) -> Any:
        if name not in table:
            raise self.err(f"{key}.{name}", "missing")
        return table[name]

    def node(self, name: Any, key: str) -> URIRef:
        if not isinstance(name, str) or not _NAME.match(name):
            raise self.err(key, f"expected a name of letters, digits, '_', '.', '-', got {name!r}")
        return self.base[name]

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.err(key, f"expected a number, got {value!r}")
        try:
            x = float(value)
        except OverflowError:  # an integer beyond the float range
            x = math.inf
        if not math.isfinite(x):
            raise self.err(key, f"expected a finite number, got {value!r}")
        return x

    def array(self, data: dict[str, Any], name: str) -> list[Any]:
        """The array of tables ``[[name]]`` (empty when absent)."""
        value = data.get(name, [])
        if not isinstance(value, list):
            raise self.err(name, f"expected an array of tables ([[{name}]]), got "
                                 f"{type(value).__name__}")
        return value

    def choice(self, value: Any, key: str, choices: Any, what: str) -> str:
        """``value`` when it is one of ``choices`` (strings), else an error naming ``key``."""
        if not isinstance(value, str) or value not in choices:
            raise self.err(key, f"unknown {what} {value!r}; expected one of "
                                f"{', '.join(choices)}")
        return value

    def quantity(self, value: Any, key: str, units: dict[str, Any]) -> tuple[float, str]:
        if not isinstance(value, dict):
            raise self.err(key, f"needs a unit: write {{ value = {value!r}, unit = "
                                f"\"{next(iter(units))}\" }} (units: {', '.join(units)})")
        self.keys(value, {"value", "unit"}, key)
        unit = self.choice(self.req(value, "unit", key), f"{key}.unit", units, "unit")
        return self.number(self.req(value, "value", key), f"{key}.value"), unit


def _dbl(x: float) -> Literal:
    return Literal(repr(float(x)), datatype=XSD.double)


def _ts_ref(ctx: _Ctx, point: URIRef, ts_id: Any, store: Any, key: str) -> None:
    if not isinstance(ts_id, str) or not ts_id:
        raise ctx.err(f"{key}.id", f"expected a timeseries ID string, got {ts_id!r}")
    ref = BNode()
    ctx.g.add((point, REF.hasExternalReference, ref))
    ctx.g.add((ref, RDF.type, REF.TimeseriesReference))
    ctx.g.add((ref, REF.hasTimeseriesId, Literal(ts_id)))
    if store is not None:
        if not isinstance(store, str):
            raise ctx.err(f"{key}.store", f"expected a store URL string, got {store!r}")
        ctx.g.add((ref, REF.storedAt, Literal(store)))


def _find_zone(ctx: _Ctx, name: Any) -> tuple[URIRef, URIRef | None]:
    if not isinstance(name, str) or not name:
        raise ctx.err("zone.name", f"expected a zone name, got {name!r}")
    pool = ctx.ifc if ctx.ifc is not None else ctx.g
    zones = [z for z in pool.subjects(RDF.type, BOT.Zone) if isinstance(z, URIRef)]
    match = [z for z in zones if str(z) == name] or \
            [z for z in zones if re.split(r"[#/]", str(z))[-1] == name] or \
            [z for z in zones if any(str(lb) == name for lb in pool.objects(z, RDFS.label))] or \
            [z for z in zones if any(str(lb) == name for p in (SMPC.ifcName, SMPC.ifcLongName)
                                     for lb in pool.objects(z, p))]
    if ctx.ifc is None and not match:
        return ctx.node(name, "zone.name"), None
    if not match:
        raise ctx.err("zone.name", f"zone {name!r} not found in the IFC graph (zones: "
                      f"{', '.join(sorted(str(lb) for z in zones for lb in pool.objects(z, RDFS.label))) or 'none'})")
    zone = match[0]
    site: URIRef | None = None
    for s in pool.subjects(RDF.type, BOT.Site):
        if not isinstance(s, URIRef):
            continue
        for b in pool.objects(s, BOT.hasBuilding):
            for st in pool.objects(b, BOT.hasStorey):
                if (st, BOT.hasSpace, zone) in pool or (st, BOT.containsZone, zone) in pool:
                    site = s
    return zone, site


def _find_elements(ctx: _Ctx, zone: URIRef, name: Any, key: str) -> list[URIRef]:
    """The zone's adjacent elements named ``name`` (IRI, local name or label; a label may be
    a glob pattern such as ``"EG-Fenster-*"``, matching every such element of the zone)."""
    import fnmatch

    if not isinstance(name, str) or not name:
        raise ctx.err(key, f"expected an element name or label pattern, got {name!r}")
    pool = ctx.ifc if ctx.ifc is not None else ctx.g
    found: list[URIRef] = []
    for e in sorted(pool.objects(zone, BOT.adjacentElement), key=str):
        if not isinstance(e, URIRef):
            continue
        labels = [str(lb) for lb in pool.objects(e, RDFS.label)]
        if str(e) == name or re.split(r"[#/]", str(e))[-1] == name or name in labels or any(
                fnmatch.fnmatchcase(lb, name) for lb in labels):
            found.append(e)
    if not found and not any(c in name for c in "*?["):
        # an exact name must exist; a pattern may match nothing in some zones of a block
        raise ctx.err(key, f"element {name!r} is not adjacent to the zone in the IFC graph")
    return found


def _element_facts(ctx: _Ctx, graph: rdflib.Graph, zone: URIRef, node: URIRef,
                   el: dict[str, Any], key: str) -> None:
    """Facts the IFC lacks or the user overrides for one element of the zone: areal heat
    capacity, U-value, g-value (on the element), area and exposure (per zone, on an
    ``smpc:ElementOverride`` node)."""
    if "areal_heat_capacity" in el:
        factors = {"J/(m2 K)": 1.0, "kJ/(m2 K)": 1000.0}
        v, unit = ctx.quantity(el["areal_heat_capacity"], f"{key}.areal_heat_capacity",
                               factors)
        graph.add((node, SMPC.arealHeatCapacity, _dbl(v * factors[unit])))
    if "u_value" in el:
        v, _ = ctx.quantity(el["u_value"], f"{key}.u_value", {"W/(m2 K)": 1.0})
        graph.add((node, rdflib.URIRef("https://w3id.org/props#thermalTransmittance"),
                   _dbl(v)))
    if "g_value" in el:
        graph.add((node, rdflib.URIRef("https://w3id.org/props#solarHeatGainTransmittance"),
                   _dbl(ctx.number(el["g_value"], f"{key}.g_value"))))

    if "area" in el or "exposure" in el:
        o = ctx.node(f"Override_{re.split(r'[#/]', str(zone))[-1]}_"
                     f"{re.split(r'[#/]', str(node))[-1]}".replace("%", "_"), f"{key}.name")
        graph.add((o, RDF.type, SMPC.ElementOverride))
        graph.add((o, SMPC.forZone, zone))
        graph.add((o, SMPC.overridesElement, node))
        if "area" in el:
            v, _ = ctx.quantity(el["area"], f"{key}.area", {"m2": 1.0})
            if v <= 0:
                raise ctx.err(f"{key}.area.value", f"must be > 0, got {v}")
            graph.add((o, SMPC.area, _dbl(v)))
        if "exposure" in el:
            if el["exposure"] not in _EXPOSURES:
                raise ctx.err(f"{key}.exposure", f"expected one of {', '.join(_EXPOSURES)}, "
                                                 f"got {el['exposure']!r}")
            graph.add((o, SMPC.exposure, Literal(el["exposure"])))


def _slug(text: str) -> str:
    import unicodedata

    ascii_text = unicodedata.normalize("NFKD", text.replace("ß", "ss")).encode(
        "ascii", "ignore").decode()
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", ascii_text).strip("_") or "zone"


def _fill(value: Any, zone: str) -> Any:
    """``{zone}`` in every string of a [[zones]] block -> the zone's slug."""
    if isinstance(value, str):
        return value.replace("{zone}", zone)
    if isinstance(value, list):
        return [_fill(v, zone) for v in value]
    if isinstance(value, dict):
        return {k: _fill(v, zone) for k, v in value.items()}
    return value


def _zone_blocks(data: dict[str, Any], *, file: str, ifc: rdflib.Graph | None,
                 base_iri: str) -> list[tuple[dict[str, Any], str]]:
    """Expand ``[[zones]]`` blocks into one single-zone spec per matching zone (``match``: a
    glob on the zone's label, IFC name or long name; ``storey``: the storey's label), each
    with its own namespace ``base + <zone slug> + "/"`` so that node names never clash."""
    import fnmatch

    blocks = data["zones"]
    if not isinstance(blocks, list) or not blocks:
        raise ConfigError(f"{file}: zones: expected an array of tables ([[zones]])")
    if ifc is None:
        raise ConfigError(f"{file}: zones: [[zones]] blocks select zones of an IFC graph; "
                          "build with an IFC (or use one [zone] table)")
    zones = sorted((z for z in ifc.subjects(RDF.type, BOT.Space) if isinstance(z, URIRef)),
                   key=str)
    out: list[tuple[dict[str, Any], str]] = []
    claimed: dict[URIRef, int] = {}
    shared: dict[str, Any] = {k: data[k] for k in ("timeseries", "site") if k in data}
    for i, block in enumerate(blocks):
        key = f"zones[{i}]"
        if not isinstance(block, dict):
            raise ConfigError(f"{file}: {key}: expected a table")
        unknown = sorted(set(block) - _ZONES)
        if unknown:
            raise ConfigError(f"{file}: {key}.{unknown[0]}: unknown key; expected one of "
                              f"{', '.join(sorted(_ZONES))}")
        pattern = block.get("match", "*")
        storey = block.get("storey")
        if not isinstance(pattern, str) or (storey is not None and not isinstance(storey, str)):
            raise ConfigError(f"{file}: {key}: match and storey must be strings")
        hits = []
        for z in zones:
            names = [str(v) for p in (RDFS.label, SMPC.ifcName, SMPC.ifcLongName)
                     for v in ifc.objects(z, p)]
            if not any(fnmatch.fnmatchcase(n, pattern) for n in names):
                continue
            if storey is not None and not any(
                    str(lb) == storey for st in ifc.subjects(BOT.hasSpace, z)
                    for lb in ifc.objects(st, RDFS.label)):
                continue
            hits.append(z)
        if not hits:
            raise ConfigError(f"{file}: {key}: no zone matches match={pattern!r}"
                              + (f" storey={storey!r}" if storey else ""))
        for z in hits:
            if z in claimed:
                raise ConfigError(f"{file}: {key}: zone {z} is already specified by "
                                  f"zones[{claimed[z]}]")
            claimed[z] = i
            label = next((str(v) for v in ifc.objects(z, RDFS.label)), str(z))
            slug = _slug(label)
            sub = {k: _fill(v, slug) for k, v in block.items() if k not in ("match", "storey")}
            zone_t = {"name": str(z)}
            for k in ("infiltration_ach", "occupancy", "comfort"):
                if k in sub:
                    zone_t[k] = sub.pop(k)
            if "tariff" in data and any(isinstance(f, dict) and "tariff" in f
                                        for f in sub.get("forecast", [])):
                sub["tariff"] = data["tariff"]
            out.append(({**shared, **sub, "zone": zone_t}, f"{base_iri}{slug}/"))
    return out


def spec_to_graph(data: dict[str, Any], *, file: str = "<spec>",
                  ifc: rdflib.Graph | None = None, base: str | None = None) -> rdflib.Graph:
    """Turn a parsed TOML spec into RDF (raises :class:`ConfigError` naming file and key).

    ``[[zones]]`` blocks apply one block to every zone they match (see :func:`_zone_blocks`);
    a spec holds either one ``[zone]`` table or ``[[zones]]`` blocks.
    """
    base_iri = data.get("base") or base or str(INST) + "spec/"
    if not is_base_iri(base_iri):
        raise ConfigError(f"{file}: base: expected an absolute IRI namespace such as "
                          f"'https://example.org/building/', got {base_iri!r}")
    if "zones" in data:
        extra = sorted(set(data) - {"zones", "timeseries", "tariff", "site", "base", "forecast",
                                    "building"})
        if extra:
            raise ConfigError(f"{file}: {extra[0]}: with [[zones]] blocks, per-zone tables go "
                              "inside the blocks")
        graph = rdflib.Graph()
        bind_prefixes(graph)
        blocks = _zone_blocks(data, file=file, ifc=ifc, base_iri=base_iri)
        for sub, zone_base in blocks:
            graph += _one_zone(sub, file=file, ifc=ifc, base_iri=zone_base)
        if "forecast" in data:  # the site's forecasts: stated once, for all zones
            for i, f in enumerate(data["forecast"]):
                if not isinstance(f, dict) or f.get("for", "site" if f.get("kind") in (
                        "weather", "price") else "zone") != "site":
                    raise ConfigError(f"{file}: forecast[{i}]: with [[zones]] blocks, top-level "
                                      "forecasts are the site's (weather, price); a zone's "
                                      "go inside its block")
            site_only: dict[str, Any] = {k: data[k] for k in ("forecast", "tariff", "timeseries")
                                         if k in data}
            site_only["zone"] = {"name": blocks[0][0]["zone"]["name"]}
            graph += _one_zone(site_only, file=file, ifc=ifc, base_iri=base_iri)
        if "building" in data:
            ctx = _Ctx(file, graph, ifc, base_iri)
            _building_facts(ctx, [URIRef(sub["zone"]["name"]) for sub, _ in blocks],
                            data["building"])
        return graph
    return _one_zone(data, file=file, ifc=ifc, base_iri=base_iri)


def _comfort(ctx: _Ctx, zone: URIRef, value: Any, key: str) -> None:
    c = ctx.keys(value, _COMFORT, key)
    node = ctx.node(f"Comfort_{re.split(r'[#/]', str(zone))[-1]}".replace("%", "_"), key)
    ctx.g.add((zone, SMPC.hasComfortBand, node))
    ctx.g.add((node, RDF.type, SMPC.ComfortBand))
    bands = {}
    for part in ("occupied", "unoccupied"):
        if part in c:
            band = c[part]
            if (not isinstance(band, list) or len(band) != 2
                    or not all(isinstance(x, int | float) and not isinstance(x, bool)
                               for x in band) or not band[0] < band[1]):
                raise ctx.err(f"{key}.{part}", f"expected [lower, upper] degC with lower < "
                                               f"upper, got {band!r}")
            bands[part] = band
    for part, (lo_p, hi_p) in (("occupied", (SMPC.occupiedLower, SMPC.occupiedUpper)),
                               ("unoccupied", (SMPC.unoccupiedLower, SMPC.unoccupiedUpper))):
        if part in bands:
            ctx.g.add((node, lo_p, _dbl(bands[part][0])))
            ctx.g.add((node, hi_p, _dbl(bands[part][1])))
    if "hours" in c:
        hours = c["hours"]
        if (not isinstance(hours, list) or len(hours) != 2
                or not all(isinstance(x, int | float) and 0 <= x <= 24 for x in hours)
                or hours[0] >= hours[1]):
            raise ctx.err(f"{key}.hours", f"expected [start, end] hours of day with 0 <= start "
                                          f"< end <= 24, got {hours!r}")
        ctx.g.add((node, SMPC.startHour, _dbl(hours[0])))
        ctx.g.add((node, SMPC.endHour, _dbl(hours[1])))
    if "weekdays" in c:
        days = c["weekdays"]
        if not isinstance(days, list) or not days:
            raise ctx.err(f"{key}.weekdays", f"expected weekday names, got {days!r}")
        for d in days:
            if not isinstance(d, str) or d.lower()[:3] not in _WEEKDAYS:
                raise ctx.err(f"{key}.weekdays", f"expected weekday names (Mon..Sun), got {d!r}")
            ctx.g.add((node, TIME.dayOfWeek, _WEEKDAYS[d.lower()[:3]]))


def _site_facts(ctx: _Ctx, site: URIRef | None, value: Any) -> None:
    s = ctx.keys(value, _SITE, "site")
    if "time_zone" not in s:
        return
    tz = s["time_zone"]
    import zoneinfo

    try:
        zoneinfo.ZoneInfo(str(tz))
    except (zoneinfo.ZoneInfoNotFoundError, ValueError):
        raise ctx.err("site.time_zone", f"unknown IANA time zone {tz!r} (e.g. 'Europe/Berlin')") \
            from None
    if site is None:
        raise ctx.err("site.time_zone", "the zone is on no site (the IFC graph has no IfcSite "
                                        "above it)")
    pool = ctx.ifc if ctx.ifc is not None else ctx.g
    stated = [str(v) for v in pool.objects(site, SMPC.timeZone)]
    if stated and stated[0] != tz:
        raise ctx.err("site.time_zone", f"{tz!r} differs from the IFC's time zone {stated[0]!r} "
                                        f"of site {site}")
    if not stated:
        ctx.g.add((site, SMPC.timeZone, Literal(str(tz), datatype=XSD.string)))


def _building_facts(ctx: _Ctx, zones: list[URIRef], value: Any) -> None:
    """``[building] power_limit = { value = 6000, unit = "W" }`` -> ``smpc:powerLimit`` [W,
    xsd:double] on the ``bot:Building`` above the spec's zone(s): the building's total
    purchased power that a multi-zone controller keeps to at every step."""
    b = ctx.keys(value, _BUILDING, "building")
    if "power_limit" not in b:
        return
    watts, unit = ctx.quantity(b["power_limit"], "building.power_limit", _POWER_UNITS)
    watts *= _POWER_UNITS[unit]
    if not (math.isfinite(watts) and watts > 0):
        raise ctx.err("building.power_limit.value", f"expected a positive power, got {watts!r}")
    pool = ctx.ifc if ctx.ifc is not None else ctx.g
    found: set[URIRef] = set()
    for zone in zones:
        for st in set(pool.subjects(BOT.hasSpace, zone)) | set(pool.subjects(BOT.containsZone,
                                                                             zone)):
            found |= {bd for bd in pool.subjects(BOT.hasStorey, st) if isinstance(bd, URIRef)}
            if isinstance(st, URIRef) and (st, RDF.type, BOT.Building) in pool:
                found.add(st)  # a building that holds the zone itself
    if not found:
        raise ctx.err("building.power_limit", "the zone is in no bot:Building of the graph "
                                              "(build the graph from an IFC with an IfcBuilding)")
    if len(found) > 1:
        raise ctx.err("building.power_limit", f"the spec's zones lie in several buildings "
                                              f"({', '.join(sorted(found))}); one spec per "
                                              "building")
    ctx.g.add((found.pop(), SMPC.powerLimit, _dbl(watts)))


def _one_zone(data: dict[str, Any], *, file: str, ifc: rdflib.Graph | None,
              base_iri: str) -> rdflib.Graph:
    graph = rdflib.Graph()
    bind_prefixes(graph)
    ctx = _Ctx(file, graph, ifc, base_iri)
    ctx.keys(data, _TOP, "")
    zone_t = ctx.keys(ctx.req(data, "zone", ""), _ZONE, "zone")
    zone, site = _find_zone(ctx, ctx.req(zone_t, "name", "zone"))
    if ifc is None:
        graph.add((zone, RDF.type, BOT.Zone))
    if "infiltration_ach" in zone_t:
        value, _ = ctx.quantity(zone_t["infiltration_ach"], "zone.infiltration_ach", {"1/h": 1})
        graph.add((zone, SMPC.infiltrationAirChangeRate, _dbl(value)))
    if "site" in data:
        _site_facts(ctx, site, data["site"])
    if "building" in data:
        _building_facts(ctx, [zone], data["building"])
    if "comfort" in zone_t:
        _comfort(ctx, zone, zone_t["comfort"], "zone.comfort")
    if "occupancy" in zone_t:
        occ = zone_t["occupancy"]
        if occ not in OCCUPANCY_PROFILES:
            raise ctx.err("zone.occupancy", f"expected one of {', '.join(OCCUPANCY_PROFILES)}, "
                                            f"got {occ!r}")
        if any(f.get("kind") == "occupancy" for f in data.get("forecast", [])
               if isinstance(f, dict)):
            raise ctx.err("zone.occupancy", "give the occupancy profile here or as an "
                                            "occupancy [[forecast]], not both")
        data = {**data, "forecast": [*data.get("forecast", []),
                                     {"name": "Occupancy_Forecast", "kind": "occupancy",
                                      "for": "zone", "source": OCCUPANCY_PROFILES[occ]}]}
    default_store = ctx.keys(data.get("timeseries", {}), _TS, "timeseries").get("store")
    names: dict[str, URIRef] = {}

    # elements: facts IFC lacks
    for i, el in enumerate(ctx.array(data, "element")):
        key = f"element[{i}]"
        ctx.keys(el, _ELEMENT, key)
        for node in _find_elements(ctx, zone, ctx.req(el, "name", key), f"{key}.name"):
            _element_facts(ctx, graph, zone, node, el, key)
    # HVAC components
    hvac = ctx.array(data, "hvac")
    for i, h in enumerate(hvac):
        key = f"hvac[{i}]"
        ctx.keys(h, _HVAC, key)
        name = ctx.req(h, "name", key)
        node = ctx.node(name, f"{key}.name")
        if name in names or name == "zone":
            raise ctx.err(f"{key}.name", f"{name!r} names another component (or the zone) "
                                         "already; give each component its own name")
        names[name] = node
    for i, h in enumerate(hvac):
        key = f"hvac[{i}]"
        node = names[h["name"]]
        kind = ctx.choice(ctx.req(h, "kind", key), f"{key}.kind", HVAC_KINDS, "kind")
        fso_cls, brick_cls, cmd_cls = HVAC_KINDS[kind]
        graph.add((node, RDF.type, fso_cls))
        if brick_cls is not None:
            graph.add((node, RDF.type, brick_cls))
        graph.add((node, RDFS.label, Literal(h["name"])))

        def target(ref: Any, k: str) -> URIRef:
            if ref == "zone":
                return zone
            if not isinstance(ref, str) or ref not in names:
                raise ctx.err(k, f"unknown component {ref!r}; expected 'zone' or one of "
                                 f"{', '.join(names)}")
            return names[ref]

        for k, pred, inverse in (("transfers_heat_to", FSO.transfersHeatTo, False),
                                 ("supplies_fluid_to", FSO.suppliesFluidTo, False),
                                 ("returns_fluid_from", FSO.returnsFluidTo, True)):
            if k in h:
                refs = h[k] if isinstance(h[k], list) else [h[k]]
                for r in refs:
                    t = target(r, f"{key}.{k}")
                    graph.add((t, pred, node) if inverse else (node, pred, t))
        if kind in _POWERED:
            graph.add((node, SMPC.hvacKind, Literal(kind)))
            p, unit = ctx.quantity(ctx.req(h, "nominal_power", key), f"{key}.nominal_power",
                                   _POWER_UNITS)
            prop = ctx.node(f"{h['name']}_Nominal_Power", f"{key}.name")
            graph.add((node, SSN.hasProperty, prop))
            graph.add((prop, RDF.type, SSN.Property))
            graph.add((prop, RDF.type, SMPC.NominalPower))
            graph.add((prop, QUDT.numericValue, _dbl(p * _POWER_UNITS[unit])))
            graph.add((prop, QUDT.unit, UNIT.W))
            eff = ctx.number(ctx.req(h, "efficiency", key), f"{key}.efficiency")
            if eff <= 0:
                raise ctx.err(f"{key}.efficiency", f"must be > 0, got {eff}")
            prop = ctx.node(f"{h['name']}_Efficiency", f"{key}.name")
            graph.add((node, SSN.hasProperty, prop))
            graph.add((prop, RDF.type, SSN.Property))
            graph.add((prop, RDF.type, SMPC.NominalEfficiency))
            graph.add((prop, QUDT.numericValue, _dbl(eff)))
            graph.add((prop, QUDT.unit, UNIT.UNITLESS))
            act = ctx.keys(ctx.req(h, "actuator", key), _ACT, f"{key}.actuator")
            point = ctx.node(f"{h['name']}_Command", f"{key}.name")
            graph.add((point, RDF.type, SOSA.Actuator))
            if cmd_cls is not None:
                graph.add((point, RDF.type, cmd_cls))
            graph.add((point, BRICK.isPointOf, node))
            _ts_ref(ctx, point, ctx.req(act, "id", f"{key}.actuator"),
                    act.get("store", default_store), f"{key}.actuator")
        else:
            for k in ("nominal_power", "efficiency", "actuator"):
                if k in h:
                    raise ctx.err(f"{key}.{k}", f"a {kind} has no {k}")

    # sensor points
    for i, s in enumerate(ctx.array(data, "sensor")):
        key = f"sensor[{i}]"
        ctx.keys(s, _SENSOR, key)
        role = ctx.choice(ctx.req(s, "role", key), f"{key}.role", SENSOR_ROLES, "role")
        cls, quantity = SENSOR_ROLES[role]
        prop = ctx.node(ctx.req(s, "name", key), f"{key}.name")
        point = ctx.node(f"{s['name']}_Point", f"{key}.name")
        graph.add((prop, RDF.type, SOSA.ObservableProperty))
        graph.add((prop, SSN.isPropertyOf, zone))
        graph.add((zone, SSN.hasProperty, prop))
        graph.add((point, RDF.type, cls))
        graph.add((point, SOSA.observes, prop))
        graph.add((point, BRICK.isPointOf, zone))
        graph.add((point, BRICK.hasQuantity, quantity))
        _ts_ref(ctx, point, ctx.req(s, "id", key), s.get("store", default_store), key)

    # tariffs
    tariffs: dict[str, URIRef] = {}
    for i, t in enumerate(ctx.array(data, "tariff")):
        key = f"tariff[{i}]"
        ctx.keys(t, _TARIFF, key)
        node = ctx.node(ctx.req(t, "name", key), f"{key}.name")
        if t["name"] in tariffs:
            raise ctx.err(f"{key}.name", f"tariff {t['name']!r} is defined twice")
        tariffs[t["name"]] = node
        graph.add((node, RDF.type, SMPC.TimeOfUseTariff))
        currency = t.get("currency", "EUR")
        if not isinstance(currency, str) or not re.fullmatch(r"[A-Z]{3}", currency):
            raise ctx.err(f"{key}.currency", f"expected an ISO 4217 code such as 'EUR', got "
                                             f"{currency!r}")
        graph.add((node, SMPC.currency, Literal(currency)))
        if "source" in t:
            graph.add((node, RDFS.comment, Literal(str(t["source"]))))
        periods = ctx.req(t, "period", key)
        if not isinstance(periods, list) or not periods:
            raise ctx.err(f"{key}.period", "expected a non-empty array of tables")
        for j, p in enumerate(periods):
            pk = f"{key}.period[{j}]"
            ctx.keys(p, _PERIOD, pk)
            per = ctx.node(f"{t['name']}_P{j}", pk)
            graph.add((node, SMPC.hasPeriod, per))
            graph.add((per, RDF.type, SMPC.TariffPeriod))
            if "label" in p:
                graph.add((per, RDFS.label, Literal(str(p["label"]))))
            price, unit = ctx.quantity(ctx.req(p, "price", pk), f"{pk}.price",
                                       {f"{currency}/kWh": 1.0})
            graph.add((per, SMPC.pricePerKilowattHour, _dbl(price)))
            hours = ctx.req(p, "hours", pk)
            if (not isinstance(hours, list) or len(hours) != 2
                    or not all(isinstance(x, int) and not isinstance(x, bool) and 0 <= x <= 24
                               for x in hours)
                    or hours[0] >= hours[1]):
                raise ctx.err(f"{pk}.hours", f"expected [start, end] hours of day with 0 <= start"
                                             f" < end <= 24, got {hours!r}")
            graph.add((per, SMPC.startHour, Literal(hours[0])))
            graph.add((per, SMPC.endHour, Literal(hours[1])))
            months = p.get("months", list(range(1, 13)))
            if not isinstance(months, list):
                raise ctx.err(f"{pk}.months", f"expected an array of months 1..12, got "
                                              f"{months!r}")
            for m in months:
                if not isinstance(m, int) or isinstance(m, bool) or not 1 <= m <= 12:
                    raise ctx.err(f"{pk}.months", f"expected months 1..12, got {m!r}")
                graph.add((per, SMPC.month, Literal(m)))
            weekdays = p.get("weekdays", list(_WEEKDAYS))
            if not isinstance(weekdays, list):
                raise ctx.err(f"{pk}.weekdays", f"expected an array of weekday names, got "
                                                f"{weekdays!r}")
            for d in weekdays:
                if not isinstance(d, str) or d.lower()[:3] not in _WEEKDAYS:
                    raise ctx.err(f"{pk}.weekdays", f"expected weekday names (Mon..Sun), got "
                                                    f"{d!r}")
                graph.add((per, TIME.dayOfWeek, _WEEKDAYS[d.lower()[:3]]))

    # forecasts
    for i, f in enumerate(ctx.array(data, "forecast")):
        key = f"forecast[{i}]"
        ctx.keys(f, _FORECAST, key)
        node = ctx.node(ctx.req(f, "name", key), f"{key}.name")
        kind = ctx.choice(ctx.req(f, "kind", key), f"{key}.kind", _FORECAST_KINDS, "kind")
        graph.add((node, RDF.type, SEAS.Forecast))
        graph.add((node, RDF.type, _FORECAST_KINDS[kind]))
        target = f.get("for", "site" if kind in ("weather", "price") else "zone")
        if target == "zone":
            graph.add((node, SEAS.forecasts, zone))
        elif target == "site":
            if site is None:
                if ifc is not None:
                    raise ctx.err(f"{key}.for", "the IFC graph has no site for the zone")
                site = ctx.node("Site", f"{key}.for")
                graph.add((site, RDF.type, BOT.Site))
                # without an IFC the spec's site contains the zone directly (BOT: a Site is
                # a Zone, so bot:containsZone applies), so zone-scoped queries reach it
                graph.add((site, BOT.containsZone, zone))
            graph.add((node, SEAS.forecasts, site))
        else:
            raise ctx.err(f"{key}.for", f"expected 'site' or 'zone', got {target!r}")
        if "source" in f:
            if not isinstance(f["source"], str) or not f["source"]:
                raise ctx.err(f"{key}.source", "expected a file path or URL")
            graph.add((node, SMPC.source, Literal(f["source"])))
        if "tariff" in f:
            if not isinstance(f["tariff"], str) or f["tariff"] not in tariffs:
                raise ctx.err(f"{key}.tariff", f"unknown tariff {f['tariff']!r}")
            graph.add((node, SMPC.hasTariff, tariffs[f["tariff"]]))
        if "source" not in f and "tariff" not in f:
            raise ctx.err(key, "needs a 'source' (file path or URL) or a 'tariff'")

    # controller
    if "controller" in data:
        c = ctx.keys(data["controller"], _CONTROLLER, "controller")
        # one controller per zone: two specs in one store never share a controller node
        local = re.split(r"[#/]", str(zone))[-1].replace("%", "_")
        local = local if _NAME.match(local) else _slug(local)
        mpc = ctx.node(f"MPC_{local}", "controller")
        si = ctx.node(f"Event_Triggered_SI_{local}", "controller")
        graph.add((mpc, RDF.type, SEAS.OptimizationProcedure))
        graph.add((mpc, RDF.type, SMPC.ModelPredictiveControl))
        graph.add((mpc, SEAS.optimizes, zone))
        graph.add((mpc, SMPC.hasIdentification, si))
        graph.add((si, RDF.type, SEAS.OptimizationProcedure))
        graph.add((si, RDF.type, SMPC.EventTriggeredIdentification))
        graph.add((si, SEAS.optimizes, zone))

        def duration(node: URIRef, pred: URIRef, k: str) -> None:
            value, unit = ctx.quantity(ctx.req(c, k, "controller"), f"controller.{k}",
                                       _DURATION_UNITS)
            if value <= 0:
                raise ctx.err(f"controller.{k}.value", f"must be > 0, got {value}")
            d = BNode()
            graph.add((node, pred, d))
            graph.add((d, RDF.type, TIME.Duration))
            graph.add((d, TIME.numericDuration, Literal(repr(value), datatype=XSD.decimal)
                       if value != int(value) else Literal(str(int(value)),
                                                           datatype=XSD.decimal)))
            graph.add((d, TIME.unitType, _DURATION_UNITS[unit]))

        duration(mpc, SMPC.timeStep, "dt")
        duration(mpc, SMPC.predictionHorizon, "prediction_horizon")
        duration(si, SMPC.triggerHorizon, "trigger_horizon")
        duration(si, SMPC.identificationHorizon, "identification_horizon")
        rho, _ = ctx.quantity(ctx.req(c, "trigger_threshold", "controller"),
                              "controller.trigger_threshold", {"K": 1.0})
        graph.add((si, SMPC.triggerThreshold, _dbl(rho)))
        for k, pred in (("slack_penalty_lower", SMPC.slackPenaltyLower),
                        ("slack_penalty_upper", SMPC.slackPenaltyUpper)):
            if k in c:
                v, _ = ctx.quantity(c[k], f"controller.{k}", {"EUR/(K h)": 1.0})
                graph.add((mpc, pred, _dbl(v)))
        mode = c.get("solar_input", "ghi")
        if mode not in SOLAR_INPUTS:
            raise ctx.err("controller.solar_input", f"expected 'ghi' or 'windows', got {mode!r}")
        graph.add((mpc, SMPC.solarInput, Literal(mode)))
        if "back_off" in c:
            v, _ = ctx.quantity(c["back_off"], "controller.back_off", {"K": 1.0})
            graph.add((mpc, SMPC.backOff, _dbl(v)))
        for k, pred in (("back_off_lower", SMPC.backOffLower),
                        ("back_off_upper", SMPC.backOffUpper)):
            if k in c:
                v, _ = ctx.quantity(c[k], f"controller.{k}", {"K": 1.0})
                graph.add((mpc, pred, _dbl(v)))
        bmode = c.get("back_off_mode", "fixed")
        if bmode not in BACKOFF_MODES:
            hint = " ('adaptive' is now 'quantile')" if bmode == "adaptive" else ""
            raise ctx.err("controller.back_off_mode",
                          f"expected one of {list(BACKOFF_MODES)}, got {bmode!r}{hint}")
        graph.add((mpc, SMPC.backOffMode, Literal(bmode)))
        if "back_off_quantile" in c:
            v = c["back_off_quantile"]
            if (isinstance(v, bool) or not isinstance(v, int | float)
                    or not 0.0 < float(v) <= 1.0):
                raise ctx.err("controller.back_off_quantile",
                              f"expected a quantile in (0, 1], got {v!r}")
            graph.add((mpc, SMPC.backOffQuantile, _dbl(float(v))))
        if "move_penalty" in c:
            v, _ = ctx.quantity(c["move_penalty"], "controller.move_penalty", {"EUR/kW": 1.0})
            if v < 0:
                raise ctx.err("controller.move_penalty",
                              f"expected a non-negative penalty in EUR/kW, got {v!r}")
            graph.add((mpc, SMPC.movePenalty, _dbl(v)))
    if "boptest" in data:
        _boptest_points(ctx, data["boptest"], zone)
    return graph


def _boptest_points(ctx: _Ctx, table: Any, zone: URIRef) -> None:
    """``[boptest]``: BOPTEST point names of the spec's nodes, as external references.

    Each ``[[boptest.point]]`` hangs a ``ref:hasExternalReference`` node of class
    ``smpc:BoptestReference`` on the node it names (``of``: a sensor -> its point, an HVAC
    component -> its command point for an ``input``, the component itself otherwise, a
    forecast, or ``"zone"``), with the point name, test case, signal kind, quantity, unit,
    description and bounds (docs/boptest.md).
    """
    g = ctx.g
    ctx.keys(table, _BOPTEST, "boptest")
    testcase = ctx.req(table, "testcase", "boptest")
    if not isinstance(testcase, str) or not testcase:
        raise ctx.err("boptest.testcase", f"expected a test case name, got {testcase!r}")
    points = table.get("point", [])
    if not isinstance(points, list):
        raise ctx.err("boptest.point", "expected an array of tables")
    seen: set[str] = set()
    for i, p in enumerate(points):
        key = f"boptest.point[{i}]"
        ctx.keys(p, _BOPTEST_POINT, key)
        name = ctx.req(p, "name", key)
        if not isinstance(name, str) or not _NAME.match(name.replace("[", "").replace("]", "")):
            raise ctx.err(f"{key}.name", f"expected a BOPTEST point name, got {name!r}")
        if name in seen:
            raise ctx.err(f"{key}.name", f"duplicate point {name!r}")
        seen.add(name)
        signal = ctx.req(p, "signal", key)
        if signal not in BOPTEST_SIGNALS:
            raise ctx.err(f"{key}.signal", f"expected one of {', '.join(BOPTEST_SIGNALS)}, got "
                                           f"{signal!r}")
        of = ctx.req(p, "of", key)
        if of == "zone":
            host = zone
        else:
            base = ctx.node(of, f"{key}.of")
            candidates = [ctx.base[f"{of}_Point"]]
            if signal == "input":
                candidates.insert(0, ctx.base[f"{of}_Command"])
            candidates.append(base)
            found = [c for c in candidates if (c, None, None) in g]
            if not found:
                raise ctx.err(f"{key}.of", f"no sensor, HVAC component or forecast named {of!r} "
                                           "in this spec")
            host = found[0]
        quantity = ctx.req(p, "quantity", key)
        if not isinstance(quantity, str) or not quantity:
            raise ctx.err(f"{key}.quantity", f"expected a quantity name, got {quantity!r}")
        ref = BNode()
        g.add((host, REF.hasExternalReference, ref))
        g.add((ref, RDF.type, SMPC.BoptestReference))
        g.add((ref, SMPC.boptestPointName, Literal(name)))
        g.add((ref, SMPC.boptestTestCase, Literal(testcase)))
        g.add((ref, SMPC.boptestSignal, Literal(signal)))
        g.add((ref, SMPC.boptestQuantity, Literal(quantity)))
        if "unit" in p:
            if not isinstance(p["unit"], str):
                raise ctx.err(f"{key}.unit", f"expected a unit string, got {p['unit']!r}")
            g.add((ref, SMPC.boptestUnit, Literal(p["unit"])))
        if "description" in p:
            g.add((ref, RDFS.comment, Literal(str(p["description"]))))
        for k, pred in (("minimum", SMPC.boptestMinimum), ("maximum", SMPC.boptestMaximum)):
            if k in p:
                g.add((ref, pred, _dbl(ctx.number(p[k], f"{key}.{k}"))))


def read_spec(path: str | Path) -> dict[str, Any]:
    """Read a spec TOML file; :class:`ConfigError` naming the file for a missing file, a file
    that is not UTF-8 or a TOML syntax error (with its line)."""
    return load_toml(path, what="spec file")
