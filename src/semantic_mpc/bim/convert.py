"""IFC (IFC2X3, IFC4) -> BOT/BEO/PROPS building graph, following IFCtoLBD's conventions.

The vocabulary is the contract in ``docs/vocabulary.md`` (section "From IFC"); what is mapped and
how is described in ``docs/bim.md``. In short:

- spatial structure: ``bot:Site`` -> ``bot:hasBuilding`` -> ``bot:Building`` -> ``bot:hasStorey``
  -> ``bot:Storey`` -> ``bot:hasSpace`` -> ``bot:Space`` (also typed ``bot:Zone``);
- elements (every ``IfcBuildingElement``; IFC4's ``IfcBuiltElement``) as ``bot:Element`` plus a
  BEO class named after the IFC class (``IfcWallStandardCase`` -> ``beo:Wall``);
- property and quantity sets as level-1 PROPS literals in SI units (converted with the file's
  ``IfcUnitAssignment``), names in lowerCamelCase (``ThermalTransmittance`` ->
  ``props:thermalTransmittance``); standard sets (``Pset_*``, ``Qto_*``, ``BaseQuantities``) win
  over vendor sets for the same name;
- material layers with ``smpc:layerIndex`` counted from the zone side;
- ``bot:adjacentElement`` from ``IfcRelSpaceBoundary`` where the file has them (with the
  boundary face's area on a ``bot:Interface`` node), otherwise from containment and
  bounding-box contact of the meshed space and elements;
- azimuth and tilt of each exterior element's outward normal from its meshed geometry (only the
  envelope elements and the spaces are meshed); windows and doors take their host wall's.

Instance IRIs are ``base + <IFC class without "Ifc"> + "_" + GlobalId`` (percent-encoded), with
``base = INST + <slug of the building name> + "/"`` unless given: stable across runs.
"""

from __future__ import annotations

import logging
import math
import re
import resource
import time
import unicodedata
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np
from rdflib import Graph, Literal, Namespace, URIRef
from rdflib.namespace import RDF, RDFS, XSD

from semantic_mpc.bim._units import UnitTable
from semantic_mpc.errors import IFCError, ValidationError
from semantic_mpc.graph.namespaces import (
    BEO,
    BOT,
    INST,
    PROPS,
    SMPC,
    bind_prefixes,
    is_base_iri,
)

__all__ = ["ConversionResult", "SUPPORTED_SCHEMAS", "TIME_ZONE_PROPERTY", "ifc_to_graph"]

log = logging.getLogger(__name__)

#: IFC schemas the converter reads
SUPPORTED_SCHEMAS = ("IFC2X3", "IFC4")
#: a property (in any property set of IfcProject or IfcSite) holding the IANA time zone
TIME_ZONE_PROPERTY = "TimeZone"

_STANDARD_SET = re.compile(r"^(Pset_|Qto_|BaseQuantities$)")
_EXTERNAL_BOUNDARY = {"EXTERNAL", "EXTERNAL_EARTH", "EXTERNAL_WATER", "EXTERNAL_FIRE"}
#: classes whose geometry is meshed for orientation (the envelope); the rest never is
_ENVELOPE = ("IfcWall", "IfcSlab", "IfcRoof", "IfcCovering", "IfcCurtainWall", "IfcWindow",
             "IfcDoor", "IfcPlate")
_QUANTITY_KIND = {
    "IfcQuantityLength": ("LengthValue", "LENGTHUNIT"),
    "IfcQuantityArea": ("AreaValue", "AREAUNIT"),
    "IfcQuantityVolume": ("VolumeValue", "VOLUMEUNIT"),
    "IfcQuantityWeight": ("WeightValue", "MASSUNIT"),
    "IfcQuantityCount": ("CountValue", "COUNTUNIT"),
    "IfcQuantityTime": ("TimeValue", "TIMEUNIT"),
}


@dataclass(kw_only=True)
class ConversionResult:
    """The outcome of :func:`ifc_to_graph`.

    ``counts`` maps a class CURIE (``"bot:Space"``, ``"beo:Wall"``...) to its number of
    instances in the graph; ``seconds`` is the wall time of the conversion [s];
    ``peak_memory_bytes`` the process' peak resident set size after it [bytes] (a high-water
    mark of the whole process); ``adjacency_source`` is ``"space-boundaries"`` when the file's
    ``IfcRelSpaceBoundary`` relations gave the adjacency, else ``"containment/geometry"``
    (``adjacency_by_space`` gives it per space GlobalId when a file mixes both).
    """

    graph: Graph
    counts: dict[str, int]
    schema: str
    seconds: float
    peak_memory_bytes: int
    adjacency_source: str
    adjacency_by_space: dict[str, str] = field(default_factory=dict)
    path: Path | None = None
    base: str = ""
    warnings: list[str] = field(default_factory=list)
    status: str = "ok"
    success: bool = True
    message: str = ""


# --------------------------------------------------------------------------------------------
# small helpers


def _camel(name: str) -> str:
    """IFC property name -> PROPS local name (ASCII lowerCamelCase, as IFCtoLBD does)."""
    ascii_name = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode()
    words = re.findall(r"[A-Za-z0-9]+", ascii_name)
    if not words:
        return ""
    first = words[0]
    out = first[0].lower() + first[1:] + "".join(w[0].upper() + w[1:] for w in words[1:])
    return out if not out[0].isdigit() else "p" + out


def _slug(text: str) -> str:
    ascii_text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    slug = re.sub(r"[^A-Za-z0-9]+", "-", ascii_text).strip("-").lower()
    return slug or "building"


def _dbl(value: float) -> Literal:
    return Literal(float(value), datatype=XSD.double)


def _compound_angle(values: Iterable[int] | None) -> float | None:
    """IfcCompoundPlaneAngleMeasure (deg, min, s, millionth s) -> decimal degrees."""
    if not values:
        return None
    parts = [int(v) for v in values]
    parts += [0] * (4 - len(parts))
    deg, minutes, sec, micro = parts[:4]
    sign = -1.0 if any(p < 0 for p in parts) else 1.0
    return round(sign * (abs(deg) + abs(minutes) / 60.0 + (abs(sec) + abs(micro) / 1e6) / 3600.0), 9)


def _check_file(path: Path) -> None:
    if not path.is_file():
        raise IFCError(f"{path}: no such file")
    with path.open("rb") as fh:
        head = fh.read(4096)
    if not head.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"ISO-10303-21"):
        raise IFCError(f"{path}: not an IFC STEP file (expected the header 'ISO-10303-21;')")
    schema = re.search(rb"FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'", head)
    if schema:
        name = schema.group(1).decode("ascii", "replace").upper()
        base = "IFC2X3" if name.startswith("IFC2X3") else name
        if base not in SUPPORTED_SCHEMAS:
            raise IFCError(f"{path}: unsupported IFC schema {name!r} "
                           f"(supported: {', '.join(SUPPORTED_SCHEMAS)})")
    with path.open("rb") as fh:
        fh.seek(max(0, path.stat().st_size - 4096))
        tail = fh.read()
    if b"END-ISO-10303-21" not in tail:
        raise IFCError(f"{path}: truncated IFC file (no 'END-ISO-10303-21;' at the end)")


def _check_complete(path: Path, model) -> None:  # noqa: ANN001
    """ifcopenshell stops at a syntax error and keeps what it read: find the first instance lost."""
    parsed = {e.id() for e in model}
    text = path.read_bytes()
    for match in re.finditer(rb"(?m)^#(\d+)\s*=", text):
        if int(match.group(1)) not in parsed:
            line = text.count(b"\n", 0, match.start()) + 1
            raise IFCError(f"{path}:{line}: cannot be parsed as IFC: instance "
                           f"#{match.group(1).decode()} and what follows could not be read "
                           f"(a syntax error at or before line {line})")


def _open(path: Path):  # noqa: ANN202 - ifcopenshell.file
    import ifcopenshell

    _check_file(path)
    try:
        model = ifcopenshell.open(str(path))
    except Exception as exc:  # noqa: BLE001 - ifcopenshell raises plain errors
        raise IFCError(f"{path}: cannot be parsed as IFC: {exc}") from exc
    _check_complete(path, model)
    schema = model.schema
    if schema not in SUPPORTED_SCHEMAS:
        raise IFCError(f"{path}: unsupported IFC schema {schema!r} "
                       f"(supported: {', '.join(SUPPORTED_SCHEMAS)})")
    if not model.by_type("IfcProject"):
        raise IFCError(f"{path}: no IfcProject in the file")
    if not model.by_type("IfcSpace"):
        raise IFCError(f"{path}: the file holds no IfcSpace (a building graph needs spaces)")
    return model


# --------------------------------------------------------------------------------------------
# property sets


class _Props:
    """Reads property and quantity sets (occurrence and type), in SI."""

    def __init__(self, model, units: UnitTable) -> None:  # noqa: ANN001
        self.model = model
        self.units = units
        self.ifc2x3 = model.schema == "IFC2X3"

    def _value(self, value, unit=None):  # noqa: ANN001, ANN202
        if value is None:
            return None
        measure = value.is_a()
        raw = value.wrappedValue
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, int | float):
            return self.units.to_si(raw, measure, unit)
        if isinstance(raw, str):
            if measure in ("IfcBoolean", "IfcLogical") or raw in ("T", "F"):
                return {"T": True, "F": False}.get(raw, raw)
            return raw
        return None

    def _property(self, prop):  # noqa: ANN001, ANN202
        kind = prop.is_a()
        if kind == "IfcPropertySingleValue":
            return self._value(prop.NominalValue, prop.Unit)
        if kind == "IfcPropertyEnumeratedValue":
            values = prop.EnumerationValues or ()
            return ", ".join(str(v.wrappedValue) for v in values) or None
        if kind == "IfcPropertyBoundedValue":
            return self._value(getattr(prop, "SetPointValue", None) or prop.UpperBoundValue,
                               prop.Unit)
        if kind == "IfcPropertyListValue":
            values = prop.ListValues or ()
            return self._value(values[0], prop.Unit) if values else None
        if kind.startswith("IfcQuantity"):
            attr, unit_kind = _QUANTITY_KIND.get(kind, (None, None))
            if attr is None:
                return None
            raw = getattr(prop, attr)
            return None if raw is None else self.units.quantity_to_si(raw, unit_kind, prop.Unit)
        return None

    def _set_items(self, definition):  # noqa: ANN001, ANN202
        if definition.is_a("IfcPropertySet"):
            return definition.HasProperties or ()
        if definition.is_a("IfcElementQuantity"):
            return definition.Quantities or ()
        if definition.is_a("IfcMaterialProperties") and hasattr(definition, "Properties"):
            return definition.Properties or ()
        return ()

    def sets(self, product) -> dict[str, dict[str, object]]:  # noqa: ANN001
        """``{set name: {property name: value in SI}}``; occurrence sets win over type sets."""
        found: dict[str, dict[str, object]] = {}
        definitions: list[Any] = []
        type_obj = None
        for rel in getattr(product, "IsDefinedBy", ()) or ():
            if rel.is_a("IfcRelDefinesByProperties"):
                defs = rel.RelatingPropertyDefinition
                definitions.extend(defs if isinstance(defs, tuple) else (defs,))
            elif rel.is_a("IfcRelDefinesByType"):
                type_obj = rel.RelatingType
        for rel in getattr(product, "IsTypedBy", ()) or ():
            type_obj = rel.RelatingType
        occurrence = self._collect(definitions)
        if type_obj is not None:
            for name, values in self._collect(type_obj.HasPropertySets or ()).items():
                found.setdefault(name, {}).update(values)
        for name, values in occurrence.items():
            found.setdefault(name, {}).update(values)
        return found

    def _collect(self, definitions) -> dict[str, dict[str, object]]:  # noqa: ANN001
        out: dict[str, dict[str, object]] = {}
        for definition in definitions:
            items = self._set_items(definition)
            values: dict[str, object] = {}
            for prop in items:
                value = self._property(prop)
                if value is not None and prop.Name:
                    values[prop.Name] = value
            if values:
                out.setdefault(definition.Name or "", {}).update(values)
        return out

    def material_sets(self, material) -> dict[str, dict[str, object]]:  # noqa: ANN001
        """Property sets of an IfcMaterial (IFC4 ``HasProperties``; IFC2X3 typed subclasses)."""
        if not self.ifc2x3:
            return self._collect(getattr(material, "HasProperties", ()) or ())
        out: dict[str, dict[str, object]] = {}
        for props in self.model.get_inverse(material):
            if not props.is_a("IfcMaterialProperties"):
                continue
            values: dict[str, object] = {}
            for attr, measure in (("ThermalConductivity", "IfcThermalConductivityMeasure"),
                                  ("SpecificHeatCapacity", "IfcSpecificHeatCapacityMeasure"),
                                  ("MassDensity", "IfcMassDensityMeasure")):
                raw = getattr(props, attr, None) if hasattr(props, attr) else None
                if raw is not None:
                    values[attr] = self.units.to_si(raw, measure)
            if props.is_a("IfcExtendedMaterialProperties"):
                values.update(self._collect([props]).get("", {}))
            if values:
                out.setdefault(props.is_a(), {}).update(values)
        return out


def _positive(value: object) -> bool:
    return isinstance(value, float) and value > 0


def _flatten(sets: dict[str, dict[str, object]]) -> dict[str, object]:
    """Merge property sets into one ``{camelName: value}``; standard sets first."""
    flat: dict[str, object] = {}
    for name in sorted(sets, key=lambda n: (not _STANDARD_SET.match(n), n)):
        for prop, value in sets[name].items():
            key = _camel(prop)
            if key and key not in flat:
                flat[key] = value
    return flat


def _literal(value: object) -> Literal:
    if isinstance(value, bool):
        return Literal(value, datatype=XSD.boolean)
    if isinstance(value, int | float):
        return _dbl(value)
    return Literal(str(value), datatype=XSD.string)


# --------------------------------------------------------------------------------------------
# geometry


@dataclass
class _Mesh:
    centroid: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    normal: np.ndarray | None  # normal of the dominant plane (sign undetermined)
    face_area: float  # area of one side of the dominant plane [m2]
    volume: float
    floor_area: float  # area of downward-facing faces [m2]


def _analyse(verts: np.ndarray, faces: np.ndarray) -> _Mesh:
    tri = verts[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    keep = area2 > 1e-12
    normals = np.zeros_like(cross)
    normals[keep] = cross[keep] / area2[keep, None]
    areas = 0.5 * area2
    volume = float(abs(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum()) / 6)
    floor_area = float(areas[normals[:, 2] < -0.99].sum())
    # plane families: canonical sign (first non-zero component positive), rounded
    canon = normals.copy()
    flip = (canon[:, 0] < -1e-9) | ((np.abs(canon[:, 0]) <= 1e-9) & (canon[:, 1] < -1e-9)) | (
        (np.abs(canon[:, 0]) <= 1e-9) & (np.abs(canon[:, 1]) <= 1e-9) & (canon[:, 2] < 0))
    canon[flip] *= -1
    keys = np.round(canon[keep], 2)
    normal = None
    face_area = 0.0
    if len(keys):
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        totals = np.bincount(inverse.ravel(), weights=areas[keep])
        best = int(np.argmax(totals))
        members = canon[keep][inverse.ravel() == best]
        weights = areas[keep][inverse.ravel() == best]
        avg = (members * weights[:, None]).sum(axis=0)
        normal = avg / np.linalg.norm(avg)
        face_area = float(totals[best]) / 2.0
        del uniq
    return _Mesh(centroid=tri.reshape(-1, 3).mean(axis=0) if len(tri) else verts.mean(axis=0),
                 lo=verts.min(axis=0), hi=verts.max(axis=0), normal=normal,
                 face_area=face_area, volume=volume, floor_area=floor_area)


def _mesh(model, products: list, progress_step: Callable[[], None]) -> dict[int, _Mesh]:  # noqa: ANN001
    """Triangulate ``products`` in world coordinates (metres); id -> _Mesh."""
    import ifcopenshell.geom

    out: dict[int, _Mesh] = {}
    if not products:
        return out
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    # openings do not change an element's plane or box; skipping the booleans is the main saving
    settings.set("disable-opening-subtractions", True)
    iterator = ifcopenshell.geom.iterator(settings, model, 1, include=products)
    if not iterator.initialize():
        log.warning("geometry: nothing could be triangulated")
        return out
    while True:
        shape = iterator.get()
        geometry = shape.geometry
        verts = np.asarray(geometry.verts, dtype=float).reshape(-1, 3)
        faces = np.asarray(geometry.faces, dtype=np.int64).reshape(-1, 3)
        if len(verts) and len(faces):
            out[shape.id] = _analyse(verts, faces)
        progress_step()
        if not iterator.next():
            break
    return out


def _true_north(model) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """(north, east) unit vectors in world XY from the model context's TrueNorth."""
    north = np.array([0.0, 1.0, 0.0])
    for ctx in model.by_type("IfcGeometricRepresentationContext"):
        if ctx.is_a("IfcGeometricRepresentationSubContext"):
            continue
        tn = getattr(ctx, "TrueNorth", None)
        if tn is not None and ctx.ContextType in ("Model", None):
            ratios = list(tn.DirectionRatios) + [0.0]
            vec = np.array([ratios[0], ratios[1], 0.0])
            if np.linalg.norm(vec) > 0:
                north = vec / np.linalg.norm(vec)
            break
    east = np.array([north[1], -north[0], 0.0])
    return north, east


def _orientation(n: np.ndarray, north: np.ndarray, east: np.ndarray) -> tuple[float, float]:
    """(azimuth, tilt) [deg] of an outward normal, pvlib convention."""
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(n[2])))))
    if math.hypot(float(n @ east), float(n @ north)) < 1e-6:
        azimuth = 0.0
    else:
        azimuth = math.degrees(math.atan2(float(n @ east), float(n @ north))) % 360.0
    return round(azimuth, 6) % 360.0, round(tilt, 6)


def _polyline_points(curve, scale: float) -> list[np.ndarray] | None:  # noqa: ANN001
    if curve is None:
        return None
    if curve.is_a("IfcPolyline"):
        return [np.array((list(p.Coordinates) + [0.0, 0.0])[:3]) * scale for p in curve.Points]
    if curve.is_a("IfcCompositeCurve"):
        pts: list[np.ndarray] = []
        for seg in curve.Segments:
            sub = _polyline_points(seg.ParentCurve, scale)
            if sub is None:
                return None
            if not seg.SameSense:
                sub = sub[::-1]
            pts.extend(sub)
        return pts
    if curve.is_a("IfcIndexedPolyCurve"):
        coords = curve.Points.CoordList
        return [np.array((list(c) + [0.0, 0.0])[:3]) * scale for c in coords]
    return None


def _polygon_area(points: list[np.ndarray]) -> float:
    total = np.zeros(3)
    for i, p in enumerate(points):
        total += np.cross(p, points[(i + 1) % len(points)])
    return 0.5 * float(np.linalg.norm(total))


def _contact_rectangle(space: _Mesh, element: _Mesh) -> list[np.ndarray]:
    """The face where an element's box meets a space's box, as a rectangle on the space box's
    nearest face (world coordinates): the geometry path's stand-in for a space boundary."""
    lo = np.maximum(space.lo, element.lo)
    hi = np.minimum(space.hi, element.hi)
    extent = np.clip(hi - lo, 0.0, None)
    k = int(np.argmin(extent))  # the contact's normal axis
    # the space's face on the element's side
    plane = space.hi[k] if element.centroid[k] >= space.centroid[k] else space.lo[k]
    i, j = [a for a in range(3) if a != k]
    corners = []
    for u, v in ((lo[i], lo[j]), (hi[i], lo[j]), (hi[i], hi[j]), (lo[i], hi[j])):
        p = np.zeros(3)
        p[k], p[i], p[j] = plane, u, v
        corners.append(p)
    return corners


def _boundary_polygon(rel, scale: float) -> list[np.ndarray] | None:  # noqa: ANN001
    """Outer boundary of a space boundary's connection surface in world coordinates [m], or
    None where it is not a bounded plane (the surface is placed in the space's coordinates)."""
    import ifcopenshell.util.placement as up

    geom = rel.ConnectionGeometry
    if geom is None or not geom.is_a("IfcConnectionSurfaceGeometry"):
        return None
    surface = geom.SurfaceOnRelatingElement
    if surface is None or not surface.is_a("IfcCurveBoundedPlane"):
        return None
    outer = _polyline_points(surface.OuterBoundary, 1.0)
    if not outer or len(outer) < 3:
        return None
    if len(outer) > 3 and np.allclose(outer[0], outer[-1]):
        outer = outer[:-1]
    plane = surface.BasisSurface
    matrix = np.eye(4)
    space = rel.RelatingSpace
    if space is not None and space.ObjectPlacement is not None:
        matrix = np.asarray(up.get_local_placement(space.ObjectPlacement), dtype=float)
    if plane is not None and plane.is_a("IfcPlane") and plane.Position is not None:
        matrix = matrix @ np.asarray(up.get_axis2placement(plane.Position), dtype=float)
    return [(matrix @ np.array([p[0], p[1], 0.0, 1.0]))[:3] * scale for p in outer]


def _boundary_area(rel, scale: float) -> float | None:  # noqa: ANN001
    """Area [m2] of a space boundary's connection surface, where it is a bounded plane."""
    geom = rel.ConnectionGeometry
    if geom is None or not geom.is_a("IfcConnectionSurfaceGeometry"):
        return None
    surface = geom.SurfaceOnRelatingElement
    if surface is None or not surface.is_a("IfcCurveBoundedPlane"):
        return None
    outer = _polyline_points(surface.OuterBoundary, scale)
    if not outer or len(outer) < 3:
        return None
    area = _polygon_area(outer)
    for inner in surface.InnerBoundaries or ():
        pts = _polyline_points(inner, scale)
        if pts is None:
            return None
        area -= _polygon_area(pts)
    return max(area, 0.0)


# --------------------------------------------------------------------------------------------
# the converter


class _Converter:
    def __init__(self, model, *, path: Path, base: str | None,  # noqa: ANN001
                 progress: Callable[[int, int], None] | None,
                 space_boundaries: bool = True) -> None:
        self.model = model
        self.space_boundaries = space_boundaries
        self.path = path
        self.units = UnitTable(model)
        self.props = _Props(model, self.units)
        self.graph = Graph()
        bind_prefixes(self.graph)
        self.warnings: list[str] = []
        buildings = model.by_type("IfcBuilding")
        name = (buildings[0].Name if buildings and buildings[0].Name else None) or path.stem
        self.base = base if base is not None else str(INST) + _slug(name) + "/"
        if not self.base.endswith(("/", "#")):
            self.base += "/"
        self.ns = Namespace(self.base)
        self.graph.bind("inst", self.ns, override=True)
        self._progress = progress
        self._done = 0
        self._total = 1
        self.node: dict[int, URIRef] = {}
        self.element_ids: set[int] = set()

    # -- bookkeeping
    def step(self) -> None:
        self._done += 1
        if self._progress is not None:
            self._progress(min(self._done, self._total), self._total)

    def iri(self, entity) -> URIRef:  # noqa: ANN001
        key = entity.id()
        node = self.node.get(key)
        if node is None:
            cls = entity.is_a()[3:] if entity.is_a().startswith("Ifc") else entity.is_a()
            node = self.ns[f"{cls}_{quote(entity.GlobalId, safe='_-')}"]
            self.node[key] = node
        return node

    def add(self, s, p, o) -> None:  # noqa: ANN001
        self.graph.add((s, p, o))

    def describe(self, entity, node: URIRef, *,  # noqa: ANN001
                 skip: frozenset[str] | set[str] = frozenset(),
                 label: str | None = None) -> dict:
        self.add(node, PROPS.globalIdIfcRoot, Literal(entity.GlobalId, datatype=XSD.string))
        if label or entity.Name:
            self.add(node, RDFS.label, Literal(label or entity.Name))
        flat = _flatten(self.props.sets(entity))
        for key, value in flat.items():
            if key in skip:
                continue
            self.add(node, PROPS[key], _literal(value))
        return flat

    # -- spatial structure
    def spatial(self) -> tuple[list, dict[int, int]]:
        import ifcopenshell.util.element as ue

        g = self.graph
        site_nodes = []
        for site in self.model.by_type("IfcSite"):
            node = self.iri(site)
            site_nodes.append(node)
            self.add(node, RDF.type, BOT.Site)
            self.describe(site, node, skip={_camel(TIME_ZONE_PROPERTY)})
            lat = _compound_angle(site.RefLatitude)
            lon = _compound_angle(site.RefLongitude)
            if lat is not None:
                self.add(node, PROPS.refLatitude, _dbl(lat))
            if lon is not None:
                self.add(node, PROPS.refLongitude, _dbl(lon))
            if site.RefElevation is not None:
                self.add(node, PROPS.refElevation, _dbl(site.RefElevation * self.units.length))
        tz = self.time_zone()
        for node in site_nodes:
            if tz:
                self.add(node, SMPC.timeZone, Literal(tz, datatype=XSD.string))
        for building in self.model.by_type("IfcBuilding"):
            node = self.iri(building)
            self.add(node, RDF.type, BOT.Building)
            self.describe(building, node)
            parent = ue.get_aggregate(building)
            if parent is not None and parent.is_a("IfcSite"):
                self.add(self.iri(parent), BOT.hasBuilding, node)
            elif len(site_nodes) == 1:
                self.add(site_nodes[0], BOT.hasBuilding, node)
        for storey in self.model.by_type("IfcBuildingStorey"):
            node = self.iri(storey)
            self.add(node, RDF.type, BOT.Storey)
            self.describe(storey, node)
            parent = ue.get_aggregate(storey)
            if parent is not None and parent.is_a("IfcBuilding"):
                self.add(self.iri(parent), BOT.hasStorey, node)
        spaces = self.model.by_type("IfcSpace")
        space_storey: dict[int, int] = {}
        long_names = [getattr(s, "LongName", None) for s in spaces]
        unique_long = all(long_names) and len(set(long_names)) == len(long_names)
        if not unique_long and any(long_names):
            self.warnings.append("IfcSpace LongName is missing or not unique ("
                                 + ", ".join(sorted({str(n) for n in long_names})) +
                                 "): zones are labelled by their Name")
        for space in spaces:
            node = self.iri(space)
            self.add(node, RDF.type, BOT.Space)
            self.add(node, RDF.type, BOT.Zone)
            self.describe(space, node, label=space.LongName if unique_long else None)
            if space.Name:
                self.add(node, SMPC.ifcName, Literal(space.Name, datatype=XSD.string))
            if getattr(space, "LongName", None):
                self.add(node, SMPC.ifcLongName, Literal(space.LongName, datatype=XSD.string))
            parent = ue.get_aggregate(space)
            while parent is not None and not parent.is_a("IfcBuildingStorey") \
                    and not parent.is_a("IfcBuilding"):
                parent = ue.get_aggregate(parent)
            if parent is not None:
                self.add(self.iri(parent), BOT.hasSpace, node)
                if parent.is_a("IfcBuildingStorey"):
                    space_storey[space.id()] = parent.id()
            self.step()
        del g
        return spaces, space_storey

    def time_zone(self) -> str | None:
        for entity in self.model.by_type("IfcProject") + self.model.by_type("IfcSite"):
            for values in self.props.sets(entity).values():
                tz = values.get(TIME_ZONE_PROPERTY)
                if isinstance(tz, str) and tz:
                    return tz
        return None

    # -- elements
    def elements(self) -> list:
        base_class = "IfcBuildingElement"
        try:
            items = self.model.by_type(base_class)
        except RuntimeError:
            items = []
        try:
            items = items or self.model.by_type("IfcBuiltElement")
        except RuntimeError:
            pass
        items = [e for e in items if not e.is_a("IfcBuildingElementComponent")
                 or e.is_a("IfcBuildingElementProxy")]
        flats = {}
        for element in items:
            node = self.iri(element)
            self.element_ids.add(element.id())
            self.add(node, RDF.type, BOT.Element)
            cls = re.sub(r"(StandardCase|ElementedCase)$", "", element.is_a()[3:])
            self.add(node, RDF.type, BEO[cls])
            flats[element.id()] = self.describe(element, node)
            predefined = getattr(element, "PredefinedType", None)
            if predefined and predefined not in ("NOTDEFINED", "USERDEFINED"):
                declaring = self._declaring(element, "PredefinedType")
                self.add(node, PROPS[f"predefinedType{declaring}"],
                         Literal(predefined, datatype=XSD.string))
            self.step()
        self.flats = flats
        return items

    def _declaring(self, entity, attribute: str) -> str:  # noqa: ANN001
        import ifcopenshell.ifcopenshell_wrapper as wrapper

        # an entity's declaration (the stubs type it as the base ``declaration``)
        decl: Any = wrapper.schema_by_name(self.model.schema).declaration_by_name(entity.is_a())
        while decl is not None:
            names = [a.name() for a in decl.attributes()]
            if attribute in names:
                return decl.name()
            decl = decl.supertype()
        return entity.is_a()

    def containment(self) -> dict[int, int]:
        """Storey/space bot:containsElement; returns element id -> containing structure id."""
        where: dict[int, int] = {}
        for rel in self.model.by_type("IfcRelContainedInSpatialStructure"):
            structure = rel.RelatingStructure
            if structure.id() not in self.node:
                continue
            for element in rel.RelatedElements:
                if element.id() in self.element_ids:
                    self.add(self.node[structure.id()], BOT.containsElement, self.iri(element))
                    where[element.id()] = structure.id()
        return where

    def hosting(self) -> dict[int, int]:
        """wall bot:hasSubElement window (through IfcOpeningElement); filling id -> host id."""
        host_of: dict[int, int] = {}
        for rel in self.model.by_type("IfcRelFillsElement"):
            opening = rel.RelatingOpeningElement
            filling = rel.RelatedBuildingElement
            voids = getattr(opening, "VoidsElements", ()) or ()
            for void in voids:
                host = void.RelatingBuildingElement
                if host.id() in self.element_ids and filling.id() in self.element_ids:
                    self.add(self.iri(host), BOT.hasSubElement, self.iri(filling))
                    host_of[filling.id()] = host.id()
        return host_of

    def layers(self, element, outward: np.ndarray | None, centroid: np.ndarray | None,  # noqa: ANN001
               zone_centroid: np.ndarray | None) -> None:
        import ifcopenshell.util.element as ue
        import ifcopenshell.util.placement as up

        material = ue.get_material(element, should_skip_usage=False)
        if material is None:
            return
        usage = None
        if material.is_a("IfcMaterialLayerSetUsage"):
            usage = material
            layer_set = material.ForLayerSet
        elif material.is_a("IfcMaterialLayerSet"):
            layer_set = material
        else:
            return
        layers = list(layer_set.MaterialLayers)
        reverse = False
        if usage is not None and element.ObjectPlacement is not None:
            matrix = up.get_local_placement(element.ObjectPlacement)
            axis = {"AXIS1": 0, "AXIS2": 1, "AXIS3": 2}.get(usage.LayerSetDirection, 1)
            stack = np.asarray(matrix[:3, axis], dtype=float)
            if usage.DirectionSense == "NEGATIVE":
                stack = -stack
            if outward is not None:
                reverse = float(stack @ outward) < 0
            elif centroid is not None and zone_centroid is not None:
                reverse = float(stack @ (zone_centroid - centroid)) > 0
        if reverse:
            layers = layers[::-1]
        node = self.iri(element)
        for index, layer in enumerate(layers):
            lnode = URIRef(f"{node}_layer{index}")
            self.add(node, SMPC.hasLayer, lnode)
            self.add(lnode, RDF.type, SMPC.MaterialLayer)
            self.add(lnode, SMPC.layerIndex, Literal(index, datatype=XSD.integer))
            if layer.LayerThickness is not None:
                self.add(lnode, PROPS.layerThickness,
                         _dbl(layer.LayerThickness * self.units.length))
            mat = layer.Material
            if mat is None:
                continue
            self.add(lnode, RDFS.label, Literal(mat.Name))
            flat = _flatten(self.props.material_sets(mat))
            lacking = [k for k in ("thermalConductivity", "massDensity", "specificHeatCapacity")
                       if not _positive(flat.get(k))]
            if "thermalConductivity" in lacking:  # 0 density and heat with a λ: massless
                self.warnings.append(
                    f"element {element.GlobalId} ({element.Name}): layer {index} material "
                    f"{mat.Name!r} has no (or zero) {', '.join(lacking)}; the integration layer "
                    "uses stated defaults (semantic_mpc.integration.materials)")
            for key in ("thermalConductivity", "massDensity", "specificHeatCapacity"):
                value = flat.get(key)
                if isinstance(value, float):
                    if key == "thermalConductivity" and value <= 0:
                        continue  # authoring tools write 0 for "unknown"
                    self.add(lnode, PROPS[key], _dbl(value))

    # -- the whole run
    def run(self) -> tuple[str, dict[str, str]]:
        n_elements = len(self._safe_by_type("IfcBuildingElement")
                         or self._safe_by_type("IfcBuiltElement"))
        self._total = len(self.model.by_type("IfcSpace")) * 2 + n_elements * 2 + 1
        spaces, space_storey = self.spatial()
        elements = self.elements()
        where = self.containment()
        host_of = self.hosting()
        by_id = {e.id(): e for e in elements}

        # adjacency from space boundaries
        adjacent: dict[int, list[int]] = {}
        external: set[int] = set()
        boundary_area: dict[tuple[int, int], float] = {}
        space_ids = {s.id() for s in spaces}
        faces: list[dict] = []  # one per boundary: rel, space, element, area, polygon, holes
        rels = self.model.by_type("IfcRelSpaceBoundary") if self.space_boundaries else []
        if not self.space_boundaries and self.model.by_type("IfcRelSpaceBoundary"):
            self.warnings.append("the file's IfcRelSpaceBoundary relations are ignored "
                                 "(space_boundaries = false): faces from the geometry")
        for rel in rels:
            space = rel.RelatingSpace
            element = rel.RelatedBuildingElement
            if space is None or space.id() not in space_ids or element is None:
                continue
            if element.id() not in self.element_ids:
                continue
            lst = adjacent.setdefault(space.id(), [])
            if element.id() not in lst:
                lst.append(element.id())
            if rel.InternalOrExternalBoundary in _EXTERNAL_BOUNDARY:
                external.add(element.id())
            geom = rel.ConnectionGeometry
            surface = getattr(geom, "SurfaceOnRelatingElement", None) if geom else None
            faces.append({"rel": rel, "space": space, "element": element,
                          "area": _boundary_area(rel, self.units.length),
                          "polygon": _boundary_polygon(rel, self.units.length),
                          "holes": bool(getattr(surface, "InnerBoundaries", None))})
        self._net_of_openings(faces, host_of)
        for face in faces:
            rel, space, element, area = face["rel"], face["space"], face["element"], face["area"]
            bnode = self.ns[f"RelSpaceBoundary_{quote(rel.GlobalId, safe='_-')}"]
            self.add(bnode, RDF.type, BOT.Interface)
            self.add(bnode, PROPS.globalIdIfcRoot, Literal(rel.GlobalId, datatype=XSD.string))
            self.add(bnode, BOT.interfaceOf, self.iri(space))
            self.add(bnode, BOT.interfaceOf, self.iri(element))
            for attr in ("InternalOrExternalBoundary", "PhysicalOrVirtualBoundary"):
                value = getattr(rel, attr, None)
                if value:
                    self.add(bnode, PROPS[_camel(attr) + "IfcRelSpaceBoundary"],
                             Literal(value, datatype=XSD.string))
            polygon = face["polygon"]
            if polygon is not None:
                self.add(bnode, SMPC.polygon, Literal(", ".join(
                    " ".join(f"{c:.6g}" for c in p) for p in polygon), datatype=XSD.string))
            if face.get("gross") is not None:
                self.add(bnode, SMPC.grossArea, _dbl(face["gross"]))
            if area is not None:
                self.add(bnode, PROPS.area, _dbl(area))
                key = (space.id(), element.id())
                boundary_area[key] = boundary_area.get(key, 0.0) + area

        # exterior elements: IsExternal or an external boundary
        for eid, flat in self.flats.items():
            if flat.get("isExternal") is True:
                external.add(eid)
        for filling, host in host_of.items():
            if host in external and self.flats.get(filling, {}).get("isExternal") is not False:
                external.add(filling)
        spaces_without = [s for s in spaces if s.id() not in adjacent]

        # geometry: spaces + exterior envelope elements (+ hosts) or all envelope elements of
        # spaces that need geometric adjacency
        # fillings (windows, doors) with a host take the host's orientation: not meshed
        wanted = {e for e in external if e not in host_of} | {
            host_of[f] for f in external if f in host_of}
        if spaces_without:
            wanted |= {e.id() for e in elements if e.is_a() and any(e.is_a(c) for c in _ENVELOPE)}
        wanted = {i for i in wanted if any(by_id[i].is_a(c) for c in _ENVELOPE)}
        to_mesh = [s for s in spaces] + [by_id[i] for i in sorted(wanted)]
        self._total = self._done + len(to_mesh) + len(elements) + 1
        log.debug("meshing %d of %d elements and %d spaces", len(wanted), len(elements),
                  len(spaces))
        meshes = _mesh(self.model, to_mesh, self.step)

        adjacency_by_space: dict[str, str] = {}
        for space in spaces:
            adjacency_by_space[space.GlobalId] = ("space-boundaries" if space.id() in adjacent
                                                  else "containment/geometry")
        self.contact: dict[tuple[int, int], float] = {}
        self.contact_polygon: dict[tuple[int, int], list[np.ndarray]] = {}
        self.geometric_external: set[int] = set()
        for space in spaces_without:
            adjacent[space.id()] = self._geometric_adjacency(space, elements, meshes, where,
                                                             space_storey, host_of)
        for sid, eids in adjacent.items():
            for eid in eids:
                self.add(self.node[sid], BOT.adjacentElement, self.node[eid])
        # windows hosted by an adjacent wall, with no boundary of their own
        geometric = {s.id() for s in spaces_without}
        for sid, eids in adjacent.items():
            for filling, host in host_of.items():
                if sid in geometric and filling in meshes and host in eids:
                    # a window/door sits inside its host: it belongs to the space when its box
                    # overlaps the space's box grown by the host's thickness
                    fm, hm, sm = meshes[filling], meshes.get(host), meshes.get(sid)
                    if hm is None or sm is None:
                        continue
                    grow = float(np.min(hm.hi - hm.lo)) + 0.05
                    overlap = np.minimum(fm.hi, sm.hi + grow) - np.maximum(fm.lo, sm.lo - grow)
                    if np.all(overlap > 0) and np.sum(
                            (np.minimum(fm.hi, sm.hi) - np.maximum(fm.lo, sm.lo)) > 0.1) >= 2:
                        if filling not in eids:
                            eids.append(filling)
                            self.add(self.node[sid], BOT.adjacentElement, self.node[filling])
                        self.contact[(sid, filling)] = 0.0
                        # the opening's box projected on the space's face (within its extent)
                        grown = _Mesh(centroid=sm.centroid, lo=sm.lo - grow, hi=sm.hi + grow,
                                      normal=None, face_area=0.0, volume=0.0, floor_area=0.0)
                        rect = _contact_rectangle(grown, fm)
                        k = int(np.argmin(np.abs(hm.hi - hm.lo)))
                        plane = sm.hi[k] if fm.centroid[k] >= sm.centroid[k] else sm.lo[k]
                        for p in rect:
                            p[k] = plane
                        self.contact_polygon[(sid, filling)] = rect
                    continue
                if host in eids and filling not in eids and not any(
                        filling in v for v in adjacent.values()):
                    self.add(self.node[sid], BOT.adjacentElement, self.node[filling])

        # exterior on the geometry path: IsExternal where stated, else an element touching one
        # space only (a window or door: its host's)
        n_spaces: dict[int, int] = {}
        for eids in adjacent.values():
            for eid in set(eids):
                n_spaces[eid] = n_spaces.get(eid, 0) + 1
        self.geometric_external = set()
        for eid in n_spaces:
            flag = self.flats.get(eid, {}).get("isExternal")
            if flag is True or (flag is None and n_spaces[eid] == 1 and eid not in host_of):
                self.geometric_external.add(eid)
        for filling, host in host_of.items():
            if host in self.geometric_external and \
                    self.flats.get(filling, {}).get("isExternal") is not False:
                self.geometric_external.add(filling)
        self._contact_interfaces(adjacent, host_of, by_id, spaces_without)
        space_of: dict[int, int] = {}
        for sid, eids in adjacent.items():
            for eid in eids:
                space_of.setdefault(eid, sid)
        centres = [meshes[s.id()].centroid for s in spaces if s.id() in meshes]
        building_centre = np.mean(centres, axis=0) if centres else None
        north, east = _true_north(self.model)

        outward: dict[int, np.ndarray] = {}
        for eid in sorted(wanted):
            mesh = meshes.get(eid)
            if mesh is None or mesh.normal is None:
                continue
            ref = None
            space = space_of.get(eid)
            if space is not None and space in meshes:
                ref = meshes[space].centroid
            elif building_centre is not None:
                ref = building_centre
            if ref is None:
                continue
            n = mesh.normal if float(mesh.normal @ (mesh.centroid - ref)) >= 0 else -mesh.normal
            outward[eid] = n
        for filling, host in host_of.items():
            if host in outward:
                outward[filling] = outward[host]

        for element in elements:
            eid = element.id()
            node = self.node[eid]
            flat = self.flats[eid]
            if eid in external and eid in outward:
                azimuth, tilt = _orientation(outward[eid], north, east)
                self.add(node, SMPC.azimuth, _dbl(azimuth))
                self.add(node, SMPC.tilt, _dbl(tilt))
            if "area" not in flat:
                area = self._element_area(element, flat, space_of, boundary_area, meshes)
                if area is not None:
                    self.add(node, PROPS.area, _dbl(area))
            mesh = meshes.get(eid)
            space = space_of.get(eid)
            zone_c = (meshes[space].centroid if space is not None and space in meshes
                      else building_centre)
            self.layers(element, outward.get(eid) if eid in external else None,
                        mesh.centroid if mesh else None, zone_c)
            self.step()

        # spaces lacking area / volume quantities get them from their geometry
        for space in spaces:
            node = self.node[space.id()]
            mesh = meshes.get(space.id())
            if mesh is None:
                continue
            if (node, PROPS.netFloorArea, None) not in self.graph and mesh.floor_area > 0:
                self.add(node, PROPS.netFloorArea, _dbl(mesh.floor_area))
            if (node, PROPS.netVolume, None) not in self.graph and mesh.volume > 0:
                self.add(node, PROPS.netVolume, _dbl(mesh.volume))
        self.step()

        sources = set(adjacency_by_space.values())
        source = "space-boundaries" if sources == {"space-boundaries"} else (
            "containment/geometry" if sources == {"containment/geometry"} else "mixed")
        return source, adjacency_by_space

    @staticmethod
    def _net_of_openings(faces: list[dict], host_of: dict[int, int]) -> None:
        """A host's boundary face drawn without holes (ArchiCAD) covers its windows and doors:
        subtract the areas of the fillings' own boundary faces in the same space that lie on
        it (``gross`` keeps the drawn area)."""
        by_key: dict[tuple[int, int], list[dict]] = {}
        for face in faces:
            by_key.setdefault((face["space"].id(), face["element"].id()), []).append(face)
        for face in faces:
            host = host_of.get(face["element"].id())
            if host is None or face["area"] is None or face["polygon"] is None:
                continue
            candidates = [f for f in by_key.get((face["space"].id(), host), [])
                          if not f["holes"] and f["area"] is not None and f["polygon"] is not None]
            centre = np.mean(face["polygon"], axis=0)
            best, best_d = None, math.inf
            for f in candidates:
                pts = np.asarray(f["polygon"])
                normal = np.cross(pts[1] - pts[0], pts[2] - pts[0])
                if np.linalg.norm(normal) < 1e-12:
                    continue
                normal = normal / np.linalg.norm(normal)
                d = abs(float((centre - pts[0]) @ normal))
                inside = np.all(centre >= pts.min(axis=0) - d - 0.05) and \
                    np.all(centre <= pts.max(axis=0) + d + 0.05)
                if inside and d < best_d:
                    best, best_d = f, d
            if best is not None and best_d < 1.0:
                best.setdefault("gross", best["area"])
                best["area"] = max(best["area"] - face["area"], 0.0)

    def _contact_interfaces(self, adjacent: dict[int, list[int]], host_of: dict[int, int],
                            by_id: dict, spaces_without: list) -> None:  # noqa: ANN001
        """bot:Interface nodes for geometric adjacency: the contact face of a space's box with an
        element's box [m2] (``smpc:areaSource "geometry"``), net of the openings of the fillings
        the element hosts in that space; fillings count with their own area."""
        for space in spaces_without:
            sid = space.id()
            eids = adjacent.get(sid, [])
            for eid in eids:
                area = self.contact.get((sid, eid))
                element = by_id.get(eid)
                if element is None:
                    continue
                if eid in host_of:  # a window or door: its own area
                    flat = self.flats.get(eid, {})
                    width = getattr(element, "OverallWidth", None)
                    height = getattr(element, "OverallHeight", None)
                    area = (float(flat["area"]) if isinstance(flat.get("area"), float)
                            else width * height * self.units.length ** 2 if width and height
                            else area)
                else:
                    for filling, host in host_of.items():
                        if host == eid and area is not None:
                            fl = by_id.get(filling)
                            w = getattr(fl, "OverallWidth", None) if fl is not None else None
                            h = getattr(fl, "OverallHeight", None) if fl is not None else None
                            if w and h and self.contact.get((sid, filling)) is not None:
                                area -= w * h * self.units.length ** 2
                if area is None or area <= 0:
                    continue
                node = self.ns[f"Interface_{quote(space.GlobalId, safe='_-')}_"
                               f"{quote(element.GlobalId, safe='_-')}"]
                self.add(node, RDF.type, BOT.Interface)
                self.add(node, BOT.interfaceOf, self.node[sid])
                self.add(node, BOT.interfaceOf, self.node[eid])
                self.add(node, PROPS.area, _dbl(area))
                self.add(node, SMPC.areaSource, Literal("geometry", datatype=XSD.string))
                polygon = self.contact_polygon.get((sid, eid))
                if polygon is not None:
                    self.add(node, SMPC.polygon, Literal(", ".join(
                        " ".join(f"{c:.6g}" for c in p) for p in polygon), datatype=XSD.string))
                    ext = eid in self.geometric_external
                    self.add(node, PROPS.internalOrExternalBoundaryIfcRelSpaceBoundary,
                             Literal("EXTERNAL" if ext else "INTERNAL", datatype=XSD.string))
                    self.add(node, SMPC.boundarySource, Literal("geometry", datatype=XSD.string))

    def _safe_by_type(self, cls: str) -> list:
        try:
            return self.model.by_type(cls)
        except RuntimeError:
            return []

    def _element_area(self, element, flat, space_of, boundary_area, meshes) -> float | None:  # noqa: ANN001
        """props:area: face adjacent to the zone (boundary), else Qto, else geometry."""
        eid = element.id()
        sid = space_of.get(eid)
        spaces_of_element = [k for k in boundary_area if k[1] == eid]
        if sid is not None and len(spaces_of_element) == 1 and boundary_area[spaces_of_element[0]] > 0:
            return boundary_area[spaces_of_element[0]]
        for key in ("netSideArea", "netArea", "grossArea", "grossSideArea"):
            value = flat.get(key)
            if isinstance(value, float) and value > 0:
                return value
        width, height = getattr(element, "OverallWidth", None), getattr(element, "OverallHeight", None)
        if width and height:
            return width * height * self.units.length ** 2
        mesh = meshes.get(eid)
        if mesh is not None and mesh.face_area > 0:
            return mesh.face_area
        return None

    def _geometric_adjacency(self, space, elements, meshes, where, space_storey,  # noqa: ANN001
                             host_of) -> list[int]:
        """Elements of the space's storey (or the space) whose boxes touch the space's box."""
        mesh = meshes.get(space.id())
        if mesh is None:
            self.warnings.append(f"space {space.GlobalId}: no geometry, no adjacency")
            return []
        tol = 0.05
        storey = space_storey.get(space.id())
        found = []
        for element in elements:
            eid = element.id()
            other = meshes.get(eid)
            if other is None:
                continue
            container = where.get(eid)
            if container is not None and container not in (storey, space.id()) and \
                    not (other.lo[2] < mesh.hi[2] + tol and other.hi[2] > mesh.lo[2] - tol):
                continue
            if np.all(other.lo <= mesh.hi + tol) and np.all(other.hi >= mesh.lo - tol):
                overlap = np.minimum(other.hi, mesh.hi + tol) - np.maximum(other.lo, mesh.lo - tol)
                if np.sum(overlap > 2 * tol + 1e-9) >= 2:  # a face in contact, not an edge
                    found.append(eid)
                    # contact face: the two largest extents of the boxes' overlap (no tolerance)
                    inner = np.clip(np.minimum(other.hi, mesh.hi) - np.maximum(other.lo, mesh.lo),
                                    0.0, None)
                    a, b = sorted(inner)[-2:]
                    self.contact[(space.id(), eid)] = float(a * b)
                    self.contact_polygon[(space.id(), eid)] = _contact_rectangle(mesh, other)
        return found


def _counts(graph: Graph) -> dict[str, int]:
    counts: dict[str, int] = {}
    for cls in set(graph.objects(None, RDF.type)):
        curie = graph.namespace_manager.normalizeUri(str(cls))
        counts[curie] = sum(1 for _ in graph.subjects(RDF.type, cls))
    return dict(sorted(counts.items()))


def _check_base(base: str | None) -> None:
    """``base`` must be an absolute IRI without characters that cannot stand in one."""
    if base is not None and not is_base_iri(base):
        raise ValidationError(f"base: expected an absolute IRI namespace such as "
                              f"'https://example.org/building/', got {base!r}")


def ifc_to_graph(path: str | Path, *, base: str | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 space_boundaries: bool = True) -> ConversionResult:
    """Convert an IFC2X3/IFC4 file to a BOT/BEO/PROPS graph (see ``docs/bim.md``).

    ``base`` is the namespace of the instance IRIs (default ``INST + slug(building name) +
    "/"``). ``progress(done, total)`` is called as the conversion advances (the CLI draws a
    bar with it). ``space_boundaries=False`` ignores the file's ``IfcRelSpaceBoundary``
    relations, as if it had none: the zones' faces come from the spaces' and elements'
    geometry (for a file whose boundaries are missing in part or wrong). Raises :class:`~semantic_mpc.errors.IFCError` naming the file and the reason
    for a missing, non-IFC or truncated file, an unsupported schema, or a file without spaces.
    """
    path = Path(path)
    _check_base(base)
    start = time.perf_counter()
    model = _open(path)
    converter = _Converter(model, path=path, base=base, progress=progress,
                           space_boundaries=space_boundaries)
    source, by_space = converter.run()
    seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    counts = _counts(converter.graph)
    message = (f"{path.name}: {model.schema}, {len(converter.graph)} triples, "
               f"{counts.get('bot:Space', 0)} spaces, {len(converter.element_ids)} elements, "
               f"adjacency from {source}, {seconds:.2f} s, peak RSS {peak / 2**20:.0f} MiB")
    log.info(message)
    for warning in converter.warnings:
        log.warning("%s: %s", path, warning)
    return ConversionResult(graph=converter.graph, counts=counts, schema=model.schema,
                            seconds=seconds, peak_memory_bytes=peak, adjacency_source=source,
                            adjacency_by_space=by_space, path=path, base=converter.base,
                            warnings=converter.warnings, message=message)
