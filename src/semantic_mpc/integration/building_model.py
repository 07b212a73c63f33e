"""The building graph -> a multi-zone building model for a generated plant.

One :class:`~semantic_mpc.buildings.multizone.ZoneModel` per ``bot:Space``; the surfaces are
the zones' space-boundary polygons (``smpc:polygon`` on the ``bot:Interface`` nodes, second-
level boundaries where the IFC has them); constructions come from the elements' layers and
materials (with the stated material defaults of :mod:`semantic_mpc.integration.materials`,
the same records θ0 is computed from); windows carry their U- and g-value; an internal face
whose element has a face in another zone on the other side becomes an interzone surface; an
exterior floor facing down at the building's lowest level is ground contact.

Where the graph lacks a value the model needs, a stated default is used and listed in
``MultiZoneBuilding.defaults`` (:data:`GENERATOR_DEFAULTS` holds the numbers).
"""

from __future__ import annotations

import logging
import math
import re
from typing import Any

import numpy as np

from semantic_mpc.buildings.definition import Construction, Layer, Site
from semantic_mpc.buildings.multizone import (
    MultiZoneBuilding,
    OpeningModel,
    SurfaceModel,
    ZoneModel,
)
from semantic_mpc.errors import GraphError
from semantic_mpc.integration._graph import read_zone
from semantic_mpc.integration.envelope import ElementRecord
from semantic_mpc.integration.materials import SURFACE_RESISTANCE

__all__ = ["GENERATOR_DEFAULTS", "building_from_graph"]

log = logging.getLogger(__name__)

#: values the generator assumes where the graph is silent (each use is listed in the model)
GENERATOR_DEFAULTS: dict[str, Any] = {
    # exterior solar absorptance and thermal emissivity of opaque surfaces: ASHRAE 140's
    # values for its cases (140-2020 5.2.1.x), also typical of light-coloured render
    "solar_absorptance": 0.6,
    "thermal_emissivity": 0.9,
    # windows without a g-value: a double-glazed unit (project assumption; the spec should
    # state it: [[element]] g_value)
    "g_value": 0.6,
    # zones without smpc:infiltrationAirChangeRate: 0.5 1/h (project assumption, the ASHRAE
    # 140 cases' value; state it in the spec's [zone] infiltration_ach)
    "infiltration_ach": 0.5,
    # ground temperature under ground-contact floors [degC] (constant; ASHRAE 140's 10 degC)
    "ground_temperature": 10.0,
    "ground_reflectance": 0.2,
}

_SAFE = re.compile(r"[^A-Za-z0-9 _.-]+")


def _parse_polygon(text: str, where: str) -> np.ndarray:
    try:
        pts = np.array([[float(c) for c in p.split()] for p in text.split(",")], dtype=float)
    except ValueError:
        raise GraphError(f"{where}: smpc:polygon {text[:60]!r} is not 'x y z, x y z, ...'") \
            from None
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3:
        raise GraphError(f"{where}: smpc:polygon needs at least three 'x y z' points")
    return pts


def _newell(pts: np.ndarray) -> np.ndarray:
    n = np.zeros(3)
    for i in range(len(pts)):
        a, b = pts[i], pts[(i + 1) % len(pts)]
        n += np.array([(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]),
                       (a[0] - b[0]) * (a[1] + b[1])])
    return n


def _simplify(pts: np.ndarray, tol: float = 1e-4) -> np.ndarray:
    """Drop repeated and collinear vertices of a polygon."""
    out = [p for i, p in enumerate(pts) if np.linalg.norm(p - pts[i - 1]) > tol] or list(pts)
    changed = True
    while changed and len(out) > 3:
        changed = False
        for i in range(len(out)):
            a, b, c = out[i - 1], out[i], out[(i + 1) % len(out)]
            span = max(float(np.linalg.norm(c - a)), tol)
            if float(np.linalg.norm(np.cross(b - a, c - b))) < tol * span:
                del out[i]
                changed = True
                break
    return np.asarray(out)


def _rectangle(pts: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The polygon's bounding rectangle in its plane, shrunk to the polygon's area, same
    centre and orientation (EnergyPlus sub-surfaces have at most four vertices)."""
    area = 0.5 * float(np.linalg.norm(_newell(pts)))
    u = pts[1] - pts[0]
    u = u / np.linalg.norm(u)
    v = np.cross(normal, u)
    c = pts.mean(axis=0)
    pu, pv = (pts - c) @ u, (pts - c) @ v
    w, h = float(pu.max() - pu.min()), float(pv.max() - pv.min())
    k = math.sqrt(area / (w * h)) if w * h > 0 else 1.0
    cu, cv = (pu.max() + pu.min()) / 2, (pv.max() + pv.min()) / 2
    w, h = w * k, h * k
    centre = c + cu * u + cv * v
    return np.array([centre + a * u * w / 2 + b * v * h / 2
                     for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


def _contains(pts: np.ndarray, normal: np.ndarray, point: np.ndarray) -> bool:
    """Whether ``point`` projected on the polygon's plane lies inside it (ray casting)."""
    u = pts[1] - pts[0]
    u = u / np.linalg.norm(u)
    v = np.cross(normal, u)
    xs, ys = (pts - pts[0]) @ u, (pts - pts[0]) @ v
    x, y = float((point - pts[0]) @ u), float((point - pts[0]) @ v)
    inside = False
    for i in range(len(xs)):
        x1, y1, x2, y2 = xs[i - 1], ys[i - 1], xs[i], ys[i]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _points(pts: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    return tuple((float(p[0]), float(p[1]), float(p[2])) for p in pts)


def _name(text: str, used: set[str]) -> str:
    import unicodedata

    text = text.replace("ß", "ss")
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    base = _SAFE.sub("_", text).strip()[:80] or "surface"
    name, i = base, 1
    while name.upper() in used:
        i += 1
        name = f"{base} {i}"
    used.add(name.upper())
    return name


def _construction(e: ElementRecord, name: str, notes: list[dict[str, Any]]) -> Construction:
    """Layers outside -> inside (the graph counts from the zone side), plus the unstated
    resistance as a massless layer on the exterior side."""
    layers = [Layer(name=la.name or f"layer {i}", thickness=la.thickness,
                    conductivity=float(la.conductivity or 1.0), density=la.density,
                    specific_heat=la.specific_heat)
              for i, la in enumerate(e.layers)][::-1]
    if e.extra_resistance > 0:
        layers.insert(0, Layer(name="unstated insulation", thickness=e.extra_resistance * 0.04,
                               conductivity=0.04, density=0.0, specific_heat=0.0))
    if not layers:
        u = e.u_value
        if u is None or u <= 0:
            raise GraphError(f"element {e.iri}: no layers and no U-value; the plant needs one "
                             "(state [[element]] u_value or areal_heat_capacity in the spec)")
        r = max(1.0 / u - SURFACE_RESISTANCE, 1e-3)
        layers = [Layer(name="resistance from U", thickness=r * 0.04, conductivity=0.04,
                        density=0.0, specific_heat=0.0)]
        notes.append({"element": e.iri, "label": e.label, "property": "construction",
                      "value": r, "source": f"no layers: one massless layer R = 1/U - "
                                            f"{SURFACE_RESISTANCE} m2K/W"})
    u_value = e.u_value if e.u_value else 1.0 / (SURFACE_RESISTANCE + sum(
        la.thickness / la.conductivity for la in layers))
    return Construction(name=name, layers=tuple(layers), u_value=float(u_value),
                        solar_absorptance=GENERATOR_DEFAULTS["solar_absorptance"],
                        thermal_emissivity=GENERATOR_DEFAULTS["thermal_emissivity"])


def building_from_graph(store: Any, *, site: Site, name: str | None = None,
                        internal_gains: float = 0.0) -> MultiZoneBuilding:
    """Read every zone of ``store`` into a :class:`MultiZoneBuilding` at ``site``.

    ``internal_gains`` [W] is each zone's constant default gain (the co-simulation actuates
    the controlled zone's). Raises :class:`GraphError` naming the zone or element when a
    zone has no boundary polygons (the geometry path is not supported yet) or an element
    lacks what a construction needs.
    """
    from semantic_mpc.graph.store import list_zones

    zones_rows = list_zones(store)
    if not zones_rows:
        raise GraphError("the graph has no zone (bot:Zone / bot:Space)")
    hosts = {str(r["filling"]): str(r["host"]) for r in store.select("element-hosts")}
    used: set[str] = set()
    notes: list[dict[str, Any]] = []

    def note(what: str, value: Any, source: str, element: str = "", label: str = "") -> None:
        notes.append({"element": element, "label": label, "property": what, "value": value,
                      "source": source})

    zones: list[ZoneModel] = []
    faces: list[dict[str, Any]] = []  # every physical face with a polygon
    records: dict[tuple[str, str], ElementRecord] = {}
    constructions: dict[str, Construction] = {}
    for row in zones_rows:
        info = read_zone(store, row["iri"])
        zname = _name(info.label or row["iri"].rsplit("/", 1)[-1], used)
        ach = info.air_change_rate
        if ach is None:
            ach = GENERATOR_DEFAULTS["infiltration_ach"]
            note("infiltrationAirChangeRate", ach, "no smpc:infiltrationAirChangeRate: project "
                 "assumption (GENERATOR_DEFAULTS)", row["iri"], info.label)
        zones.append(ZoneModel(name=zname, iri=info.iri, label=info.label,
                               floor_area=info.area, volume=info.volume, infiltration_ach=ach,
                               internal_gains=internal_gains))
        for assumed in info.defaults:
            notes.append(dict(assumed))
        for e in info.elements:
            records[(info.iri, e.iri)] = e
        from rdflib import URIRef

        for r in store.select("zone-element-interfaces", {"zone": URIRef(info.iri)}):
            if r.get("polygon") is None or str(r.get("physical") or "") == "VIRTUAL":
                continue
            el = str(r["element"])
            faces.append({"zone": zname, "zone_iri": info.iri, "element": el,
                          "interface": str(r["interface"]),
                          "boundary": str(r.get("boundary") or ""),
                          "pts": _parse_polygon(str(r["polygon"]), f"interface {r['interface']}")})
    if not faces:
        raise GraphError("the graph's zones have no boundary polygons (smpc:polygon): a plant "
                         "from the graph needs an IFC with space boundaries (the geometry path "
                         "is not supported yet)")
    # orientation: outward normals point away from the zone's centre
    centre: dict[str, np.ndarray] = {}
    for z in zones:
        pts = np.vstack([f["pts"] for f in faces if f["zone"] == z.name] or [np.zeros((1, 3))])
        centre[z.name] = pts.mean(axis=0)
    seen_faces: set[str] = set()
    uniq = []
    for f in faces:
        key = f["zone"] + "|" + f["interface"]
        if key in seen_faces:
            continue
        seen_faces.add(key)
        f["pts"] = _simplify(f["pts"])
        n = _newell(f["pts"])
        if len(f["pts"]) < 3 or np.linalg.norm(n) < 1e-9:
            continue
        if float(n @ (f["pts"].mean(axis=0) - centre[f["zone"]])) < 0:
            f["pts"] = f["pts"][::-1]
            n = -n
        f["normal"] = n / np.linalg.norm(n)
        f["area"] = 0.5 * float(np.linalg.norm(n))
        uniq.append(f)
    faces = uniq
    z_min = min(float(f["pts"][:, 2].min()) for f in faces)

    def record(f: dict[str, Any]) -> ElementRecord | None:
        return records.get((f["zone_iri"], f["element"]))

    # interzone pairs: faces of one element in two zones, facing each other
    def opening(f: dict[str, Any]) -> bool:
        e = record(f)
        return e is not None and e.kind in ("window", "door")

    internal = [f for f in faces if f["boundary"] == "INTERNAL" and not opening(f)]
    # a face emits a 'Zone' surface towards the opposite face of its element in another zone
    # when it is the smaller of the two (EnergyPlus adds the other side); the larger face is
    # then left out (its area is covered by the smaller faces opposite it)
    partner: dict[int, dict[str, Any]] = {}
    for f in internal:
        best: dict[str, Any] | None = None
        best_d = math.inf
        for o in internal:
            if o is f or o["zone"] == f["zone"] or o["element"] != f["element"]:
                continue
            if float(f["normal"] @ o["normal"]) > -0.9:
                continue
            cf, co = f["pts"].mean(axis=0), o["pts"].mean(axis=0)
            across = abs(float((co - cf) @ f["normal"]))  # the element's thickness
            if across > 1.0 or not (_contains(o["pts"], o["normal"], cf)
                                    or _contains(f["pts"], f["normal"], co)):
                continue
            smaller = f["area"] < o["area"] - 1e-6 or (
                abs(f["area"] - o["area"]) <= 1e-6 and f["zone"] < o["zone"])
            if not smaller:
                continue
            dist = across + float(np.linalg.norm(co - cf))
            if dist < best_d:
                best, best_d = o, dist
        if best is not None:
            partner[id(f)] = best
            best["skip"] = True
    surfaces: list[SurfaceModel] = []
    openings: list[OpeningModel] = []
    opaque_faces: list[tuple[dict[str, Any], SurfaceModel]] = []
    for f in faces:
        rec = record(f)
        if rec is None:  # left out of the zone's envelope (see the defaults): no surface
            continue
        e = rec
        if e.kind in ("window", "door") or f.get("skip"):
            continue
        nz = float(f["normal"][2])
        boundary, other = "outdoors", None
        if f["boundary"] == "EXTERNAL_EARTH" or (
                f["boundary"].startswith("EXTERNAL") and nz < -0.7
                and float(f["pts"][:, 2].max()) <= z_min + 0.5):
            boundary = "ground"
            if f["boundary"] != "EXTERNAL_EARTH":
                note("boundary", "ground", "an exterior floor facing down at the building's "
                     "lowest level: ground contact", e.iri, e.label)
        elif f["boundary"] == "INTERNAL" or not e.is_external:
            p = partner.get(id(f))
            if p is not None:
                boundary, other = "zone", p["zone"]
            else:
                boundary = "adiabatic"
                note("boundary", "adiabatic", "an internal face with no face of its element "
                     "in another zone opposite it", e.iri, e.label)
        kind = ("roof" if boundary == "outdoors" else "ceiling") if nz > 0.7 else (
            "floor" if nz < -0.7 else "wall")
        base_iri = e.iri.split("#")[0]
        if base_iri not in constructions:
            constructions[base_iri] = _construction(
                e, _name(f"C {e.label or base_iri.rsplit('/', 1)[-1]}", used), notes)
        s = SurfaceModel(name=_name(f"{f['zone']} {e.label or 'surface'}", used),
                         zone=f["zone"], kind=kind, construction=constructions[base_iri],
                         vertices=_points(f["pts"]),
                         boundary=boundary, other_zone=other, element=e.iri)
        surfaces.append(s)
        opaque_faces.append((f, s))

    for f in faces:
        rec = record(f)
        if rec is None or rec.kind not in ("window", "door"):
            continue
        e = rec
        host_iri = hosts.get(e.iri)
        cands = [(hf, s) for hf, s in opaque_faces if hf["zone"] == f["zone"]
                 and (host_iri is None or hf["element"] == host_iri)]
        host: tuple[dict[str, Any], SurfaceModel] | None = None
        best_d = math.inf
        c = f["pts"].mean(axis=0)
        for hf, s in cands:
            dist = abs(float((c - hf["pts"][0]) @ hf["normal"]))
            if not _contains(hf["pts"], hf["normal"], c):
                dist += 10.0  # a face that does not hold the opening only as the last resort
            if float(hf["normal"] @ f["normal"]) > 0.9 and dist < best_d:
                host, best_d = (hf, s), dist
        if host is None or best_d > 1.0:
            note("opening", "left out", f"a {e.kind} with no host surface in its zone",
                 e.iri, e.label)
            continue
        hf, s = host
        if s.boundary != "outdoors":
            note("opening", "part of its wall", f"a {e.kind} in an interior or ground surface "
                 "is modelled as part of that surface", e.iri, e.label)
            continue
        # project onto the host's plane (EnergyPlus needs coplanar sub-surfaces)
        pts = f["pts"] - np.outer((f["pts"] - hf["pts"][0]) @ hf["normal"], hf["normal"])
        if len(pts) > 4:
            pts = _rectangle(pts, hf["normal"])
            note("opening geometry", "rectangle", f"a {e.kind} polygon of {len(f['pts'])} "
                 "vertices: its bounding rectangle at the same area and centre", e.iri, e.label)
        if e.kind == "window":
            g = e.g_value
            if g is None:
                g = GENERATOR_DEFAULTS["g_value"]
                note("g_value", g, "no props:solarHeatGainTransmittance: project assumption "
                     "(GENERATOR_DEFAULTS)", e.iri, e.label)
            if e.u_value is None:
                raise GraphError(f"element {e.iri}: a window without a U-value "
                                 "(props:thermalTransmittance)")
            openings.append(OpeningModel(name=_name(f"{f['zone']} {e.label or 'window'}", used),
                                         surface=s.name, kind="window",
                                         vertices=_points(pts),
                                         u_value=e.u_value, g_value=g, element=e.iri))
        else:
            cons = _construction(e, _name(f"C {e.label or 'door'}", used), notes)
            openings.append(OpeningModel(name=_name(f"{f['zone']} {e.label or 'door'}", used),
                                         surface=s.name, kind="door",
                                         vertices=_points(pts),
                                         u_value=cons.u_value, construction=cons,
                                         element=e.iri))
    north_axis, north_source = _north_axis(opaque_faces, record)
    if north_source:
        note("north axis", north_axis, north_source)
    for key in ("ground_temperature", "ground_reflectance"):
        note(key, GENERATOR_DEFAULTS[key], "not in the graph: GENERATOR_DEFAULTS")
    note("solar_absorptance / thermal_emissivity",
         (GENERATOR_DEFAULTS["solar_absorptance"], GENERATOR_DEFAULTS["thermal_emissivity"]),
         "not in the graph: every opaque construction uses GENERATOR_DEFAULTS")
    unique: dict[tuple[Any, ...], dict[str, Any]] = {}
    for d in notes:  # elements seen from several zones report their defaults once
        key = (d.get("element"), d.get("layer"), d.get("property"), repr(d.get("value")))
        unique.setdefault(key, d)
    notes = list(unique.values())
    return MultiZoneBuilding(
        name=name or "building from graph", zones=tuple(zones), surfaces=tuple(surfaces),
        openings=tuple(openings), site=site,
        ground_temperature=GENERATOR_DEFAULTS["ground_temperature"],
        ground_reflectance=GENERATOR_DEFAULTS["ground_reflectance"],
        defaults=tuple(notes), north_axis=north_axis, north_axis_source=north_source)


def _north_axis(opaque: list[tuple[dict[str, Any], SurfaceModel]],
                record: Any) -> tuple[float, str]:
    """EnergyPlus' Building North Axis [deg]: the true azimuth of the polygons' +y axis, from
    the exterior walls' ``smpc:azimuth`` (true azimuths: the converter applies the IFC's
    TrueNorth) against their polygons' normals; ``(0, why)`` when no wall states one."""
    deltas = []
    for f, s in opaque:
        e = record(f)
        if s.boundary != "outdoors" or s.kind != "wall" or e is None or e.azimuth is None:
            continue
        n = f["normal"]
        deltas.append((float(e.azimuth) - math.degrees(math.atan2(n[0], n[1]))) % 360.0)
    if not deltas:
        return 0.0, ("no exterior wall states smpc:azimuth: the polygons' +y axis is taken as "
                     "true north")
    ref = deltas[0]
    unwrapped = sorted(ref + ((d - ref + 180.0) % 360.0 - 180.0) for d in deltas)
    return round(float(np.median(unwrapped)) % 360.0, 6), ""
