"""``controller_setup(store, zone) -> ControllerSetup``: the controller, set up from the graph.

Everything comes from named SPARQL queries of ``graph/queries`` (values bound, never
formatted into query text): the zone-level ``zone-by-iri``, ``zone-info``,
``envelope-elements``, ``envelope-layers`` and ``zone-sensors`` that ``semantic-mpc graph
query`` also runs, and, where the zone-level query joins after a property path or an OPTIONAL
chain (Oxigraph 0.5.13 evaluates such a join from the unbound side: 0.02-0.5 s per query at
2,000 zones, measured), the node-level ``integration-*.rq`` (HVAC components, forecasts, tariff
periods, controller and SI settings). Every pattern starts at a bound node: one zone's setup
costs the same in a graph of 10,000 zones as in one.

- θ0 and bounds: :func:`semantic_mpc.integration.envelope.envelope_parameters`.
- Actuators: the HVAC components serving the zone, ordered cooling coil, heating coil, reheat
  coil, radiator (a zone with fewer has fewer inputs), each with its nominal input power
  [W, negative for cooling], efficiency (COP for cooling) and actuator point ID.
- Horizons, step, threshold and penalties from the MPC node and its SI node (OWL-Time
  durations, converted to seconds by the query). A value the graph does not state takes the
  :class:`~semantic_mpc.control.setup.ControllerSetup` default; ``breakdown["defaults"]`` lists
  those. The comfort schedule: the zone's ``smpc:ComfortBand`` (the spec's ``[zone] comfort``)
  where stated, else the DESIGN §6 defaults of :class:`ComfortSchedule`.
- Sensors ``{temperature, set_point_cool, set_point_heat, occupancy}`` -> timeseries ID (by the
  Brick point class, else by the observed property's name) and the store they live in.
- Forecast sources ``{weather, price, occupancy}``: file paths relative to ``base_dir`` (the
  graph file's folder) when it is given, otherwise as the graph states them; ``"tariff"`` for a
  price forecast that carries only a time-of-use tariff (then ``setup.tariff``).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
from pathlib import Path
from typing import Any

from rdflib.term import URIRef

from semantic_mpc.choices import DEFAULT_CAPACITY_MODE, SOLAR_INPUTS, ZONE_MODELS, check_choice
from semantic_mpc.control.setup import (
    ACTUATOR_KINDS,
    Actuator,
    ComfortSchedule,
    ControllerSetup,
    Theta,
    WindowAperture,
)
from semantic_mpc.errors import GraphError, ValidationError
from semantic_mpc.graph.store import resolve_zone
from semantic_mpc.integration._graph import _num, _str, read_zone
from semantic_mpc.integration.envelope import (
    FURNITURE_CAPACITY,
    EnvelopeResult,
    envelope_parameters,
    two_state_parameters,
)

__all__ = ["SENSOR_ROLES", "controller_setup", "envelope_from_graph", "setup_summary"]

log = logging.getLogger(__name__)

SENSOR_ROLES = ("temperature", "set_point_cool", "set_point_heat", "occupancy")

_BRICK = "https://brickschema.org/schema/Brick#"
_CONTROLLER_FIELDS = {  # query variable -> (ControllerSetup field, unit)
    "dt": ("dt", "s"),
    "predictionHorizon": ("prediction_horizon", "s"),
    "triggerHorizon": ("trigger_horizon", "s"),
    "identificationHorizon": ("identification_horizon", "s"),
    "triggerThreshold": ("trigger_threshold", "K"),
    "penaltyLower": ("penalty_lower", "EUR/(K h)"),
    "penaltyUpper": ("penalty_upper", "EUR/(K h)"),
}
_KEYWORD_SOURCES = ("tariff", "din16798-office")


def _role_of(row: dict[str, Any]) -> str | None:
    cls = str(row.get("pointClass") or "")
    name = cls[len(_BRICK):] if cls.startswith(_BRICK) else ""
    if name:
        if "Setpoint" in name and "Cooling" in name:
            return "set_point_cool"
        if "Setpoint" in name and "Heating" in name:
            return "set_point_heat"
        if "Occupancy" in name:
            return "occupancy"
        if "Temperature" in name and "Setpoint" not in name:
            return "temperature"
    prop = re.split(r"[#/]", str(row.get("property") or ""))[-1].lower()
    for role, keys in (("set_point_cool", ("set_point_cool", "setpointcool", "cooling_setpoint")),
                       ("set_point_heat", ("set_point_heat", "setpointheat", "heating_setpoint")),
                       ("occupancy", ("occupancy",)), ("temperature", ("temperature",))):
        if any(k in prop for k in keys):
            return role
    return None


def _sensors(store: Any, zone: URIRef) -> tuple[dict[str, str], str | None, list[dict[str, str]]]:
    rows = store.select("zone-sensors", {"zone": zone})
    sensors: dict[str, str] = {}
    stores: list[str] = []
    listing = []
    for r in rows:
        role = _role_of(r)
        ts_id = str(r["id"])
        listing.append({"property": _str(r, "property") or "", "id": ts_id,
                        "point": _str(r, "point") or "", "role": role or ""})
        if role is None:
            log.debug("zone %s: point %s (%s) has no role", zone, r.get("point"), ts_id)
            continue
        if role in sensors and sensors[role] != ts_id:
            raise GraphError(f"zone {zone}: two {role} points ({sensors[role]!r} and {ts_id!r}); "
                             "expected one")
        sensors[role] = ts_id
        if r.get("store") is not None and str(r["store"]) not in stores:
            stores.append(str(r["store"]))
    if len(stores) > 1:
        log.warning("zone %s: points live in several stores %s; using %s", zone, stores,
                    stores[0])
    return sensors, (stores[0] if stores else None), listing


def _actuators(store: Any, zone: URIRef) -> tuple[Actuator, ...]:
    comps = [r["component"] for r in store.select("integration-hvac", {"zone": zone})]
    out = []
    for comp in comps:
        rows = store.select("integration-hvac-component", {"component": comp})
        node = f"HVAC component {comp}"
        if not rows:  # no smpc:hvacKind: a passive part of the chain (duct, damper)
            log.debug("%s: no smpc:hvacKind, not an input", node)
            continue
        r = rows[0]
        kind = str(r["kind"])
        if kind not in ACTUATOR_KINDS:
            if r.get("power") is None:
                log.debug("%s: kind %r without nominal power, not an input", node, kind)
                continue
            raise GraphError(f"{node}: smpc:hvacKind {kind!r} is not one of "
                             f"{list(ACTUATOR_KINDS)}")
        q_max = _num(r, "power", node=node, prop="nominal power (smpc:NominalPower, W)")
        eff = _num(r, "efficiency", node=node,
                   prop="efficiency (smpc:NominalEfficiency, COP for cooling)")
        points = sorted({str(x["pointId"]) for x in rows if x.get("pointId") is not None})
        if len({str(x.get("power")) for x in rows}) > 1:
            raise GraphError(f"{node}: several nominal powers; expected one")
        if len(points) > 1:
            raise GraphError(f"{node}: several actuator points {points}; expected one")
        out.append(Actuator(kind=kind, q_max=q_max, efficiency=eff,  # type: ignore[arg-type]
                            point=points[0] if points else None,
                            name=_str(r, "label") or str(comp)))
    if not out:
        raise GraphError(f"zone {zone}: no HVAC component exchanges heat or fluid with it "
                         "(fso:transfersHeatTo / fso:suppliesFluidTo with smpc:hvacKind)")
    out.sort(key=lambda a: (ACTUATOR_KINDS.index(a.kind), a.name or ""))
    return tuple(out)


def _resolve_source(source: str, base_dir: Path | None) -> str:
    # keywords, URLs and "scheme:name" sources ("pyenergyplus:...", "din-en-16798-1:office")
    # are left as they are; a Windows drive letter ("C:") is a path
    if source in _KEYWORD_SOURCES or re.match(r"^[a-z][a-z0-9+.-]+:", source, re.I):
        return source
    p = Path(source)
    if base_dir is not None and not p.is_absolute():
        return str((base_dir / p).resolve())
    return source


_OWL_TIME_WEEKDAYS = frozenset(f"http://www.w3.org/2006/time#{d}" for d in (
    "Monday", "Tuesday", "Wednesday", "Thursday", "Friday", "Saturday", "Sunday"))


def _months(values: list[str], *, node: str) -> list[int]:
    """Month numbers 1..12 from the ``smpc:month`` literals of a tariff period."""
    out = []
    for v in values:
        try:
            m = int(v)
        except ValueError:
            m = 0
        if not 1 <= m <= 12:
            raise GraphError(f"{node}: smpc:month {v!r} is not a month; expected 1..12")
        out.append(m)
    return sorted(out)


def _tariff(store: Any, tariff: URIRef) -> dict[str, Any]:
    rows = store.select("integration-tariff-periods", {"tariff": tariff})
    if not rows:
        raise GraphError(f"tariff {tariff}: no smpc:hasPeriod with smpc:pricePerKilowattHour, "
                         "smpc:startHour and smpc:endHour")
    periods = []
    currency = None
    for r in rows:
        node = f"tariff period {r['period']}"
        currency = currency or _str(r, "currency")
        per: dict[str, Any] = {
            "start_hour": _num(r, "startHour", node=node, prop="smpc:startHour"),
            "end_hour": _num(r, "endHour", node=node, prop="smpc:endHour"),
            "price": _num(r, "price", node=node, prop="smpc:pricePerKilowattHour"),
        }
        months = (_str(r, "months") or "").split()
        weekdays = (_str(r, "weekdays") or "").split()
        days = (_str(r, "days") or "").split()
        if months:
            per["months"] = _months(months, node=node)
        if len(days) != len(weekdays):  # a day that is no OWL-Time weekday would be dropped
            unknown = sorted(d for d in days if d not in _OWL_TIME_WEEKDAYS)
            raise GraphError(f"{node}: time:dayOfWeek {', '.join(unknown)} is not a weekday; "
                             "expected time:Monday .. time:Sunday")
        if weekdays:
            per["weekdays"] = sorted(int(w) - 1 for w in weekdays)  # ISO 1..7 -> 0..6
        if _str(r, "label"):
            per["label"] = _str(r, "label")
        periods.append(per)
    return {"currency": currency or "EUR", "periods": periods, "default": None,
            "iri": str(tariff)}


def _forecasts(store: Any, zone: URIRef, site: str | None,
               base_dir: Path | None) -> tuple[dict[str, str], dict[str, Any] | None]:
    """Sources by kind; a forecast for the zone itself wins over one for its site."""
    chosen: dict[str, dict[str, Any]] = {}
    targets = [zone] + ([URIRef(site)] if site else [])
    for rank, target in enumerate(targets):
        for f in store.select("integration-forecasts", {"target": target}):
            for r in store.select("integration-forecast", {"forecast": f["forecast"]}):
                kind = str(r["kind"])
                if kind not in chosen:
                    chosen[kind] = {"rank": rank, "row": r}
                elif chosen[kind]["rank"] == rank and str(chosen[kind]["row"]["forecast"]) != \
                        str(r["forecast"]):
                    log.warning("zone %s: several %s forecasts for %s; using %s", zone, kind,
                                target, chosen[kind]["row"]["forecast"])
    out: dict[str, str] = {}
    tariff = None
    for kind, d in sorted(chosen.items()):
        r = d["row"]
        if r.get("file") is not None:
            out[kind] = _resolve_source(str(r["file"]), base_dir)
        elif kind == "price" and r.get("tariff") is not None:
            out[kind] = "tariff"
            tariff = _tariff(store, r["tariff"])  # type: ignore[arg-type]
        else:
            raise GraphError(f"forecast {r['forecast']}: no smpc:source"
                             + (" or smpc:hasTariff" if kind == "price" else ""))
    return out, tariff


def envelope_from_graph(store: Any, zone: Any, *, capacity_mode: str = DEFAULT_CAPACITY_MODE,
                        solar_input: str = "ghi",
                        bounds_factor: tuple[float, float] = (0.1, 10.0)) -> EnvelopeResult:
    """:func:`~semantic_mpc.integration.envelope.envelope_parameters` for a zone of a graph
    store (``zone``: IRI, local name or label). Raises :class:`~semantic_mpc.errors.GraphError` for missing zone facts."""
    info = read_zone(store, zone)
    return envelope_parameters(info.elements, volume=info.volume,
                               air_change_rate=info.air_change_rate,
                               capacity_mode=capacity_mode, solar_input=solar_input,
                               bounds_factor=bounds_factor, defaults=info.defaults)


def _back_off(c: dict[str, Any], cnode: str) -> dict[str, Any]:
    """The controller's back-off settings (smpc:backOff* ; ControllerSetup.back_off_*)."""
    from semantic_mpc.choices import BACKOFF_MODES

    mode = _str(c, "backOffMode") or "fixed"
    if mode not in BACKOFF_MODES:
        raise GraphError(f"{cnode}: smpc:backOffMode {mode!r} is not one of "
                         f"{list(BACKOFF_MODES)}")
    both = _num(c, "backOff", node=cnode, prop="smpc:backOff (K)", required=False)
    lo = _num(c, "backOffLower", node=cnode, prop="smpc:backOffLower (K)", required=False)
    hi = _num(c, "backOffUpper", node=cnode, prop="smpc:backOffUpper (K)", required=False)
    q = _num(c, "backOffQuantile", node=cnode, prop="smpc:backOffQuantile", required=False)
    out: dict[str, Any] = {
        "back_off_mode": mode,
        "back_off_lower": float(lo if lo is not None else (both or 0.0)),
        "back_off_upper": float(hi if hi is not None else (both or 0.0)),
    }
    if q is not None:
        out["back_off_quantile"] = float(q)
    mp = _num(c, "movePenalty", node=cnode, prop="smpc:movePenalty (EUR/kW)", required=False)
    if mp is not None:
        out["move_penalty"] = float(mp)
    if mode == "fixed" and out["back_off_lower"] == 0.0 and out["back_off_upper"] == 0.0:
        out["back_off_mode"] = "none"
    return out


def controller_setup(store: Any, zone: object, *, capacity_mode: str = DEFAULT_CAPACITY_MODE,
                     solar_input: str | None = None,
                     base_dir: str | os.PathLike[str] | None = None,
                     bounds_factor: tuple[float, float] = (0.1, 10.0), model: str = "1r1c",
                     furniture_capacity: float = FURNITURE_CAPACITY) -> ControllerSetup:
    """Assemble the :class:`ControllerSetup` of ``zone`` (IRI, local name or label).

    ``solar_input`` overrides the graph's ``smpc:solarInput`` (default ``'ghi'``);
    ``capacity_mode`` is ``'total'`` (the paper) or ``'effective'``. ``model`` the zone model
    (``'1r1c'`` or ``'2state'``); the two-state θ2 0 and bounds
    (:func:`~semantic_mpc.integration.envelope.two_state_parameters`, with
    ``furniture_capacity`` [J/(m3 K)] in the air node) are filled in whenever the elements
    allow, and required for ``'2state'``. Raises
    :class:`GraphError` naming the node and property for missing or malformed facts and
    :class:`ValidationError` naming the element for implausible values.
    """
    if solar_input is not None and solar_input not in SOLAR_INPUTS:
        raise ValidationError(f"solar_input: expected 'ghi' or 'windows', got {solar_input!r}")
    base = Path(base_dir).resolve() if base_dir is not None else None
    iri = resolve_zone(store, zone)
    info = read_zone(store, iri)

    ctrl_rows = store.select("integration-controllers", {"zone": iri})
    if not ctrl_rows:
        raise GraphError(f"zone {iri}: no controller (a seas:OptimizationProcedure and "
                         "smpc:ModelPredictiveControl that seas:optimizes the zone)")
    controller = ctrl_rows[0]["controller"]
    cnode = f"controller {controller}"
    c = dict(store.select("integration-controller-settings", {"controller": controller})[0])
    identification = ctrl_rows[0].get("identification")
    if identification is not None:
        si = store.select("integration-identification-settings",
                          {"identification": identification})
        if si:
            c.update({k: v for k, v in si[0].items() if k != "identification"})
    settings: dict[str, Any] = {}
    defaults: list[str] = []
    for var, (fname, unit) in _CONTROLLER_FIELDS.items():
        v = _num(c, var, node=cnode, prop=f"{var} ({unit})", required=False)
        if v is None:
            defaults.append(fname)
        else:
            settings[fname] = v
    back_off = _back_off(c, cnode)
    graph_solar = _str(c, "solarInput")
    mode = solar_input or graph_solar or "ghi"
    if mode not in SOLAR_INPUTS:
        raise GraphError(f"{cnode}: smpc:solarInput {mode!r} is not 'ghi' or 'windows'")

    env = envelope_parameters(info.elements, volume=info.volume,
                              air_change_rate=info.air_change_rate,
                              capacity_mode=capacity_mode, solar_input=mode,
                              bounds_factor=bounds_factor, defaults=info.defaults)
    check_choice(model, ZONE_MODELS, name="model", error=ValidationError)
    two: dict[str, Any] = {}
    try:
        t2 = two_state_parameters(info.elements, volume=info.volume,
                                  air_change_rate=info.air_change_rate, solar_input=mode,
                                  furniture_capacity=furniture_capacity)
    except ValidationError as exc:
        if model == "2state":
            raise
        log.debug("zone %s: no two-state parameters (%s)", iri, exc)
    else:
        two = {"theta2_0": t2.theta0, "theta2_lower": t2.lower, "theta2_upper": t2.upper,
               "q_int_air_fraction": t2.q_int_air_fraction}
    windows = []
    for e in info.elements:
        if not e.is_window:
            continue
        if mode == "windows" and (e.azimuth is None or e.tilt is None):
            raise GraphError(f"element {e.iri}: 'windows' solar input needs smpc:azimuth and "
                             "smpc:tilt of the window")
        if e.azimuth is not None and e.tilt is not None:
            windows.append(WindowAperture(name=e.iri, area=float(e.area),  # type: ignore[arg-type]
                                          g_value=float(e.g_value),  # type: ignore[arg-type]
                                          azimuth=e.azimuth, tilt=e.tilt))

    sensors, ts_store, sensor_list = _sensors(store, iri)
    missing = [r for r in SENSOR_ROLES if r not in sensors]
    if missing:
        log.warning("zone %s: no %s point", iri, ", ".join(missing))
    forecasts, tariff = _forecasts(store, iri, info.site, base)
    if info.timezone is None:
        log.warning("zone %s: the site states no smpc:timeZone; schedules use UTC", iri)
    breakdown = dict(env.breakdown)
    breakdown.update({
        "zone_label": info.label, "floor_area": info.area, "site": info.site,
        "controller": str(controller),
        "identification": str(identification) if identification is not None else None,
        "defaults": defaults, "sensor_points": sensor_list,
        "back_off": _num(c, "backOff", node=cnode, prop="smpc:backOff (K)", required=False),
        "back_off_mode": _str(c, "backOffMode"),
        "paper_theta0": {"r_w": 0.017, "c_z": 6.6e6, "alpha": 4.2},
    })
    if two:
        breakdown["two_state"] = t2.breakdown
    comfort = _comfort(store, iri)
    if comfort is not None:
        breakdown["comfort"] = {"source": "graph (smpc:ComfortBand)",
                                **dataclasses.asdict(comfort)}
    return ControllerSetup(
        zone=str(iri), comfort=comfort if comfort is not None else ComfortSchedule(),
        theta0=Theta(**env.theta0), theta_lower=Theta(**env.lower),
        theta_upper=Theta(**env.upper),
        actuators=_actuators(store, iri), floor_area=info.area,
        sensors=sensors, timeseries_store=ts_store, forecasts=forecasts, tariff=tariff,
        solar_input=mode, windows=tuple(windows), timezone=info.timezone or "UTC",
        **back_off,
        latitude=info.latitude, longitude=info.longitude, elevation=info.elevation,
        model=model, **two, breakdown=breakdown, **settings)


_DAYS = ("Monday", "Tuesday", "Wednesday", "Thursday", "Friday", "Saturday", "Sunday")


def _comfort(store: Any, zone: URIRef) -> ComfortSchedule | None:
    """The zone's stated comfort band, on top of the :class:`ComfortSchedule` defaults."""
    import dataclasses

    rows = store.select("zone-comfort", {"zone": zone})
    if not rows:
        return None
    r = rows[0]
    node = f"comfort band {r.get('band')} of zone {zone}"
    values: dict[str, Any] = {}
    for var, field_name in (("occupiedLower", "occupied_lower"),
                            ("occupiedUpper", "occupied_upper"),
                            ("unoccupiedLower", "unoccupied_lower"),
                            ("unoccupiedUpper", "unoccupied_upper"),
                            ("startHour", "occupied_start_hour"),
                            ("endHour", "occupied_end_hour")):
        v = _num(r, var, node=node, prop=f"smpc:{var}", required=False)
        if v is not None:
            values[field_name] = v
    days = sorted({_DAYS.index(str(x["weekday"]).rsplit("#", 1)[-1]) for x in rows
                   if x.get("weekday") is not None
                   and str(x["weekday"]).rsplit("#", 1)[-1] in _DAYS})
    if days:
        values["occupied_weekdays"] = tuple(days)
    return dataclasses.replace(ComfortSchedule(), **values)


def setup_summary(setup: ControllerSetup) -> dict[str, Any]:
    """The JSON of ``semantic-mpc setup --json`` (exactly the documented keys)."""
    return {
        "zone": setup.zone,
        "theta0": {"r_w": setup.theta0.r_w, "c_z": setup.theta0.c_z,
                   "alpha": setup.theta0.alpha},
        "theta_lower": {"r_w": setup.theta_lower.r_w, "c_z": setup.theta_lower.c_z,
                        "alpha": setup.theta_lower.alpha},
        "theta_upper": {"r_w": setup.theta_upper.r_w, "c_z": setup.theta_upper.c_z,
                        "alpha": setup.theta_upper.alpha},
        "actuators": [{"kind": a.kind, "q_max": a.q_max, "efficiency": a.efficiency,
                       "point": a.point} for a in setup.actuators],
        "dt": setup.dt,
        "prediction_horizon": setup.prediction_horizon,
        "trigger_horizon": setup.trigger_horizon,
        "identification_horizon": setup.identification_horizon,
        "trigger_threshold": setup.trigger_threshold,
        "sensors": dict(setup.sensors),
        "forecasts": dict(setup.forecasts),
        "solar_input": setup.solar_input,
        "timezone": setup.timezone,
        "breakdown": setup.breakdown,
    }
