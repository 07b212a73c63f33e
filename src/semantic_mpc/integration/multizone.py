"""``building_setup(store, ...) -> BuildingSetup``: every controlled zone of a building, the
conductances between them and the building's power limit, from the graph (issue 15).

- Zones: the ones asked for (label, IFC name or long name, local name or IRI), or every zone
  of the building with an HVAC actuator (a component with ``smpc:hvacKind`` and a nominal
  power that heats or cools it); each zone's :class:`ControllerSetup` is the one
  :func:`~semantic_mpc.integration.setup.controller_setup` gives, computed through the batched
  view of :mod:`semantic_mpc.integration.batch` (one query per kind for all zones).
- Couplings between two controlled zones: the sum of ``U_int * A`` over the elements both
  zones bound (``bot:adjacentElement`` of both) through INTERNAL, physical interfaces:

  * ``A``: the area the two zones' faces on the element share: the overlap of their polygons
    (``smpc:polygon``) projected onto the face's plane, scaled by the face's net/drawn area
    ratio (an interior wall's boundary is drawn over its door; ``props:area`` is net of it);
    without polygons, an element between exactly two zones counts with the smaller of the two
    zones' face areas (else their element areas); an element between more than two zones
    without polygons cannot be apportioned and is listed under
    ``breakdown["not_apportioned"]`` instead.
  * ``U_int``: the zone-air to zone-air transmittance. A stated U-value is taken to include
    ``R_si + R_se = 0.17 m2K/W`` (the convention of the envelope code,
    :data:`semantic_mpc.integration.materials.SURFACE_RESISTANCE`; ArchiCAD's interior walls
    of FZK-Haus state 1.5 W/m2K = 1/(0.24/0.49 + 0.17)): its exterior film is replaced by a
    second interior one, ``1/U_int = 1/U - 0.17 + 2 R_si``. Without a stated U-value, from the
    layers (with the stated material defaults): ``1/U_int = 2 R_si + sum d/lambda``. ``R_si``
    from ISO 6946:2017 Table 7: 0.13 m2K/W for horizontal heat flow (walls, doors, windows);
    for slabs, floors and roofs, where the flow is upward or downward, the mean of 0.10
    (upward) and 0.17 (downward), 0.135 m2K/W per surface. An element with neither is left
    out and listed under ``breakdown["not_apportioned"]``.

  Such elements are interior for each zone's θ0 (exterior vs interior comes from the space
  boundaries, else ``props:isExternal``, else the adjacency: ``integration._graph``), so an
  interzone element adds to the coupling and never to a zone's UA. ``bot:adjacentZone``,
  where the graph states it, is cross-checked: a stated pair with no shared element is listed
  under ``breakdown["adjacent_without_elements"]`` (h = 0, no coupling).
- Zones that are not controlled: a coupling to one of them is **not** part of the LP (that
  zone's temperature is not a state of it); it is listed under
  ``breakdown["uncontrolled_couplings"]`` (zone, other zone, h, elements) so that the report
  shows what the model leaves out. (The zone's θ0 treats such an element as interior too: no
  UA to the outdoors.)
- ``power_limit``: the building's ``smpc:powerLimit`` [W] (the spec's ``[building]
  power_limit``), else None.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rdflib.term import URIRef

from semantic_mpc.control.building import BuildingSetup, Coupling
from semantic_mpc.errors import GraphError, SemanticMPCError, ValidationError
from semantic_mpc.integration._graph import _num, _str, read_zone
from semantic_mpc.integration.batch import PrefetchedStore
from semantic_mpc.integration.envelope import ElementRecord
from semantic_mpc.integration.materials import SURFACE_RESISTANCE

__all__ = ["R_SI_HORIZONTAL", "R_SI_VERTICAL_FLOW", "building_setup", "interzone_u_value"]

log = logging.getLogger(__name__)

#: ISO 6946:2017 Table 7, internal surface resistance for horizontal heat flow [m2K/W]
R_SI_HORIZONTAL = 0.13
#: ISO 6946:2017 Table 7: upward 0.10, downward 0.17 [m2K/W]; a slab between two zones
#: conducts both ways, so each of its surfaces counts with the mean
R_SI_VERTICAL_FLOW = (0.10 + 0.17) / 2
_HORIZONTAL_KINDS = ("slab", "floor", "roof", "covering")
_EXTERNAL = ("EXTERNAL", "EXTERNAL_EARTH", "EXTERNAL_WATER", "EXTERNAL_FIRE")


def _r_si(kind: str) -> float:
    return R_SI_VERTICAL_FLOW if kind.lower() in _HORIZONTAL_KINDS else R_SI_HORIZONTAL


def interzone_u_value(e: ElementRecord) -> tuple[float, str] | None:
    """``(U_int [W/m2K], how)`` of an element between two zone airs, or None (no U, no layers).

    See the module docstring: a stated U (with R_si + R_se = 0.17) gets its exterior film
    replaced by a second interior film; else ``1 / (2 R_si + sum d/lambda)`` of the layers.
    """
    r_si = _r_si(e.kind)
    if e.u_value is not None and e.u_value > 0:
        r = 1.0 / e.u_value - SURFACE_RESISTANCE + 2 * r_si
        if r > 0:
            return 1.0 / r, (f"stated U {e.u_value:g} with R_si+R_se {SURFACE_RESISTANCE} -> "
                             f"2 R_si {2 * r_si:g} m2K/W")
    if e.layers and all(la.conductivity for la in e.layers):
        r_layers = sum(la.thickness / float(la.conductivity or 1.0)
                       for la in e.layers) + e.extra_resistance
        return 1.0 / (2 * r_si + r_layers), (f"layers {r_layers:.3f} m2K/W + 2 R_si "
                                             f"{2 * r_si:g} m2K/W")
    return None


# -- geometry: the shared area of two zones' faces on one element -------------------------------
def _points(text: str | None) -> list[tuple[float, float, float]] | None:
    if not text:
        return None
    try:
        pts = [tuple(float(c) for c in p.split()) for p in text.split(",") if p.strip()]
    except ValueError:
        return None
    if len(pts) < 3 or any(len(p) != 3 for p in pts):
        return None
    return pts  # type: ignore[return-value]


def _plane(pts: list[tuple[float, float, float]]) -> tuple[Any, Any, Any, Any] | None:
    """An origin, two in-plane unit vectors and the unit normal of a face (Newell's method),
    or None for a degenerate face."""
    import numpy as np

    p = np.asarray(pts, dtype=float)
    n = np.zeros(3)
    for i in range(len(p)):
        a, b = p[i], p[(i + 1) % len(p)]
        n += np.array([(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]),
                       (a[0] - b[0]) * (a[1] + b[1])])
    norm = float(np.linalg.norm(n))
    if norm < 1e-12:
        return None
    n /= norm
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return p[0], u, v, n


def _polygon2d(pts: list[tuple[float, float, float]], frame: tuple[Any, Any, Any, Any]) -> Any:
    import numpy as np
    from shapely.geometry import Polygon
    from shapely.validation import make_valid

    origin, u, v, _ = frame
    p = np.asarray(pts, dtype=float) - origin
    poly = Polygon(list(zip(p @ u, p @ v, strict=True)))
    return poly if poly.is_valid else make_valid(poly)


@dataclass
class _Face:
    area: float
    polygon: list[tuple[float, float, float]] | None


def _overlap(a: list[_Face], b: list[_Face]) -> float | None:
    """Shared area [m2] of two zones' faces on one element: the faces of ``b`` parallel to a
    face of ``a`` (the element's other side), projected onto it (None: a face has no
    polygon)."""
    if any(f.polygon is None for f in a + b):
        return None
    frames_b = [_plane(fb.polygon) for fb in b]  # type: ignore[arg-type]
    total = 0.0
    for fa in a:
        frame = _plane(fa.polygon)  # type: ignore[arg-type]
        if frame is None:
            continue
        pa = _polygon2d(fa.polygon, frame)  # type: ignore[arg-type]
        drawn = float(pa.area)
        if drawn <= 0:
            continue
        net_share = min(fa.area / drawn, 1.0)  # the face's openings, drawn over
        for fb, fr in zip(b, frames_b, strict=True):
            if fr is None or abs(float(frame[3] @ fr[3])) < 0.99:
                continue  # not parallel: not the same pair of faces of the element
            pb = _polygon2d(fb.polygon, frame)  # type: ignore[arg-type]
            total += float(pa.intersection(pb).area) * net_share
    return total


# -- the building and its zones -----------------------------------------------------------------
def _local(iri: str) -> str:
    return re.split(r"[#/]", iri)[-1]


def _zone_names(row: dict[str, Any]) -> list[str]:
    iri = str(row["zone"])
    return [iri, _local(iri)] + [str(row[k]) for k in ("label", "ifcName", "ifcLongName")
                                 if row.get(k) is not None]


def _buildings(view: PrefetchedStore) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for r in view.select("building-zones"):
        b = out.setdefault(str(r["building"]), {"label": _str(r, "buildingLabel"),
                                                 "power_limit": [], "zones": {}})
        pl = _num(r, "powerLimit", node=f"building {r['building']}", prop="smpc:powerLimit (W)",
                  required=False)
        if pl is not None and pl not in b["power_limit"]:
            b["power_limit"].append(pl)
        z = b["zones"].setdefault(str(r["zone"]), {"names": [], "label": None})
        for n in _zone_names(r):
            if n not in z["names"]:
                z["names"].append(n)
        z["label"] = z["label"] or _str(r, "label") or _str(r, "ifcLongName")
    return out


def _pick_building(buildings: dict[str, dict[str, Any]], building: str | None,
                   zones: Sequence[str] | None) -> str:
    if not buildings:
        raise GraphError("building_setup: the graph has no bot:Building with zones "
                         "(bot:hasStorey / bot:hasSpace)")
    if building is not None:
        hits = [b for b, d in buildings.items()
                if building in (b, _local(b), d["label"])]
        if len(hits) != 1:
            known = ", ".join(f"{d['label'] or _local(b)} ({b})" for b, d in buildings.items())
            raise GraphError(f"building {building!r} " + ("is ambiguous" if hits else
                             "not found") + f"; buildings in the graph: {known}")
        return hits[0]
    if len(buildings) == 1:
        return next(iter(buildings))
    if zones:  # the building of the first named zone
        for b, d in buildings.items():
            if any(zones[0] in z["names"] for z in d["zones"].values()):
                return b
    known = ", ".join(f"{d['label'] or _local(b)} ({b})" for b, d in buildings.items())
    raise GraphError(f"building_setup: the graph holds several buildings ({known}); pass "
                     "building=")


def _heated(view: PrefetchedStore, zone: str) -> bool:
    for r in view.select("integration-hvac", {"zone": URIRef(zone)}):
        for c in view.select("integration-hvac-component", {"component": r["component"]}):
            if c.get("power") is not None:
                return True
    return False


def _resolve(names: Sequence[str], zones: dict[str, dict[str, Any]], building: str) -> list[str]:
    out: list[str] = []
    for name in names:
        if not isinstance(name, str) or not name:
            raise ValidationError(f"zones: expected zone names or IRIs, got {name!r}")
        hits = [z for z, d in zones.items() if name in d["names"]]
        if len(hits) != 1:
            known = ", ".join(sorted(f"{d['label'] or _local(z)}" for z, d in zones.items()))
            what = "is ambiguous (" + ", ".join(hits) + ")" if hits else "is not a zone"
            raise GraphError(f"zones: {name!r} {what} of building {building}; its zones are: "
                             f"{known}")
        if hits[0] in out:
            raise ValidationError(f"zones: {name!r} is listed twice")
        out.append(hits[0])
    return out


def building_setup(store: Any, *, building: str | None = None,
                   zones: Sequence[str] | None = None, **setup_kwargs: Any) -> BuildingSetup:
    """The :class:`~semantic_mpc.control.building.BuildingSetup` of a building (see the module
    docstring for what comes from where).

    Args:
        store: a graph store holding the building.
        building: the building's IRI, local name or label; may be left out when the graph
            holds one building (or when ``zones`` names zones of one).
        zones: the zones to control, in LP order (label, IFC name/long name, local name or
            IRI); None: every zone of the building with an HVAC actuator, ordered by label.
        **setup_kwargs: passed to
            :func:`~semantic_mpc.integration.setup.controller_setup` for every zone
            (``capacity_mode``, ``solar_input``, ``base_dir``, ``bounds_factor``, ``model``,
            ``furniture_capacity``).

    Raises :class:`GraphError` naming a zone that is not in the building (and the zones that
    are) or a zone whose setup facts are missing; :class:`ValidationError` from the checks of
    :class:`BuildingSetup` (e.g. zones with different steps or horizons).
    """
    from semantic_mpc.integration.setup import controller_setup

    if isinstance(zones, str):
        zones = [zones]
    view = store if isinstance(store, PrefetchedStore) else PrefetchedStore(store)
    buildings = _buildings(view)
    b_iri = _pick_building(buildings, building, zones)
    b = buildings[b_iri]
    if len(b["power_limit"]) > 1:
        raise GraphError(f"building {b_iri}: several smpc:powerLimit values {b['power_limit']}; "
                         "expected one")
    if zones is None:
        chosen = sorted((z for z in b["zones"] if _heated(view, z)),
                        key=lambda z: (b["zones"][z]["label"] or _local(z), z))
        if not chosen:
            raise GraphError(f"building {b_iri}: no zone has an HVAC actuator (a component with "
                             "smpc:hvacKind and a nominal power that heats or cools it)")
    else:
        chosen = _resolve(list(zones), b["zones"], b_iri)
    labels = _labels(chosen, b["zones"])
    setups = []
    for z, lab in zip(chosen, labels, strict=True):
        try:
            setups.append(controller_setup(view, URIRef(z), **setup_kwargs))
        except SemanticMPCError as exc:  # name the zone: the setup's message may not
            raise type(exc)(f"zone {lab!r} ({z}): {exc}") from exc
    couplings, breakdown = _couplings(view, chosen, labels,
                                      {z: d["label"] or _local(z) for z, d in b["zones"].items()})
    breakdown["queries"] = view.queries
    return BuildingSetup(building=b_iri, zones=tuple(setups), labels=labels, couplings=couplings,
                         power_limit=b["power_limit"][0] if b["power_limit"] else None,
                         breakdown=breakdown)


def _labels(chosen: list[str], zones: dict[str, dict[str, Any]]) -> tuple[str, ...]:
    """A label per zone: its rdfs:label (the IfcSpace LongName where unique); two zones with one
    label get their local names added, and their IRIs where those are equal too."""
    labels = [zones[z]["label"] or _local(z) for z in chosen]
    for extra in (_local, str):
        if len(set(labels)) == len(labels):
            break
        labels = [lab if labels.count(lab) == 1 else f"{zones[z]['label'] or _local(z)} "
                  f"({extra(z)})" for lab, z in zip(labels, chosen, strict=True)]
    return tuple(labels)


def _faces(view: PrefetchedStore, zone: str) -> tuple[dict[str, list[_Face]], set[str]]:
    """The zone's INTERNAL, physical faces per element (element IRI -> faces), and every
    element the zone has an interface with."""
    out: dict[str, list[_Face]] = {}
    seen: set[str] = set()
    bounded: set[str] = set()
    for r in view.select("zone-element-interfaces", {"zone": URIRef(zone)}):
        face = str(r["interface"])
        if face in seen:
            continue
        seen.add(face)
        bounded.add(str(r["element"]))
        if _str(r, "physical") == "VIRTUAL" or _str(r, "boundary") in _EXTERNAL:
            continue
        a = _num(r, "area", node=f"interface {face}", prop="props:area", required=False)
        if a is None or a <= 0:
            continue
        out.setdefault(str(r["element"]), []).append(_Face(area=a,
                                                           polygon=_points(_str(r, "polygon"))))
    return out, bounded


def _couplings(view: PrefetchedStore, chosen: list[str], labels: tuple[str, ...],
               building_zones: dict[str, str]) -> tuple[tuple[Coupling, ...], dict[str, Any]]:
    index = {z: i for i, z in enumerate(chosen)}
    records: dict[str, dict[str, ElementRecord]] = {}
    faces: dict[str, dict[str, list[_Face]]] = {}
    bounded: dict[str, set[str]] = {}  # zone -> elements it has any interface with
    sharing: dict[str, dict[str, set[str]]] = {}  # zone -> element -> other zones

    def load(z: str) -> None:
        if z in faces:
            return
        faces[z], bounded[z] = _faces(view, z)
        sh: dict[str, set[str]] = {}
        for r in view.select("zone-element-sharing", {"zone": URIRef(z)}):
            sh.setdefault(str(r["element"]), set()).add(str(r["other"]))
        sharing[z] = sh
        if z in index:
            recs = read_zone(view, URIRef(z)).elements
            records[z] = {}
            for e in recs:  # an element split into exterior and interior parts: the interior
                base = e.iri.removesuffix("#interior")
                if base not in records[z] or not e.is_external:
                    records[z][base] = e

    for z in chosen:
        load(z)
    pairs: dict[tuple[str, str], dict[str, Any]] = {}
    not_apportioned: list[dict[str, Any]] = []
    for z in chosen:
        for el, others in sorted(sharing[z].items()):
            for o in sorted(others):
                if o in index and index[o] < index[z]:
                    continue  # each controlled pair once, from its first zone
                load(o)
                rec = records[z].get(el)
                if rec is None:
                    continue
                fa, fb = faces[z].get(el), faces[o].get(el)
                if (fa is None and el in bounded[z]) or (fb is None and el in bounded[o]):
                    continue  # exterior for one of them (e.g. the ground slab both stand on)
                n_zones = len(others) + 1
                item = {"zone": labels[index[z]], "other": labels[index[o]] if o in index
                        else building_zones.get(o, _local(o)), "element": el, "label": rec.label}
                area: float | None = None
                how = ""
                if fa and fb:
                    area, how = _overlap(fa, fb), "polygon overlap"
                if area is None and n_zones == 2:
                    if fa is None and fb is None and rec.is_external:
                        continue  # no faces, and the zone's θ0 counts it as exterior
                    sizes = [sum(f.area for f in x) for x in (fa, fb) if x]
                    if not sizes:
                        sizes = [float(rec.area or 0.0)]
                    area, how = min(sizes), "smaller face area (an element between two zones)"
                if area is None:
                    if not (fa is None and fb is None and rec.is_external):
                        not_apportioned.append({**item, "why": f"between {n_zones} zones, "
                                                               "faces without polygons"})
                    continue
                if area <= 1e-9:
                    continue
                u = interzone_u_value(rec)
                if u is None:
                    not_apportioned.append({**item, "area": area,
                                            "why": "no U-value and no layers with conductivity"})
                    continue
                d = pairs.setdefault((z, o), {"h": 0.0, "elements": []})
                d["h"] += u[0] * area
                d["elements"].append({"element": el, "label": rec.label or _local(el),
                                      "kind": rec.kind, "u": u[0], "u_source": u[1],
                                      "area": area, "area_source": how, "ua": u[0] * area})
    couplings: list[Coupling] = []
    uncontrolled: list[dict[str, Any]] = []
    for (z, o), d in sorted(pairs.items(), key=lambda kv: (index[kv[0][0]], kv[0][1])):
        source = (f"{len(d['elements'])} element{'s' if len(d['elements']) > 1 else ''}: "
                  + ", ".join(f"{e['label']} (U {e['u']:.3g}, {e['area']:.3g} m2)"
                              for e in d["elements"]))
        if o in index:
            a, b = sorted((index[z], index[o]))
            couplings.append(Coupling(a=a, b=b, h=d["h"], source=source))
        else:
            uncontrolled.append({"zone": labels[index[z]],
                                 "other": building_zones.get(o, _local(o)), "other_iri": o,
                                 "in_building": o in building_zones, "h": d["h"],
                                 "source": source, "elements": d["elements"]})
    stated = {(str(r["zone"]), str(r["other"])) for r in view.select("building-adjacent-zones")}
    coupled = {frozenset(p) for p in pairs}
    without = sorted({tuple(sorted((z, o))) for z, o in stated
                      if z in index and frozenset((z, o)) not in coupled})
    breakdown: dict[str, Any] = {
        "couplings": [{"a": labels[c.a], "b": labels[c.b], "h": c.h, "source": c.source,
                       "elements": pairs.get((chosen[c.a], chosen[c.b]),
                                             pairs.get((chosen[c.b], chosen[c.a]), {}))
                       .get("elements", [])} for c in couplings],
        "uncontrolled_couplings": uncontrolled,
        "not_apportioned": not_apportioned,
        "adjacent_without_elements": [list(p) for p in without],
        "r_si": {"horizontal": R_SI_HORIZONTAL, "vertical_flow": R_SI_VERTICAL_FLOW,
                 "source": "ISO 6946:2017 Table 7 (0.13 horizontal; 0.10 up, 0.17 down)",
                 "stated_u_films": SURFACE_RESISTANCE},
    }
    for c in couplings:
        if not math.isfinite(c.h):
            raise GraphError(f"coupling {labels[c.a]} - {labels[c.b]}: h is not finite")
    return tuple(couplings), breakdown
