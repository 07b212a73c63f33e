"""Plain dataclasses describing a multi-zone building read from a building graph (SI units).

The counterpart of :class:`~semantic_mpc.buildings.definition.BuildingDefinition` for a
building that comes from an IFC file: one :class:`ZoneModel` per ``bot:Space``, opaque
:class:`SurfaceModel` polygons (world coordinates, counter-clockwise seen from outside the
zone) with their construction and outside boundary, and :class:`OpeningModel` windows and
doors on them. ``defaults`` lists every value the reader had to assume (never a silent guess).
``integration.building_model.building_from_graph`` builds it; ``plant.idf_graph`` writes the
EnergyPlus model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from semantic_mpc.buildings.definition import Construction, Site

__all__ = ["BOUNDARIES", "MultiZoneBuilding", "OpeningModel", "SurfaceModel", "ZoneModel"]

#: outside boundary conditions of a surface
BOUNDARIES = ("outdoors", "ground", "zone", "adiabatic")


@dataclass(frozen=True, kw_only=True)
class ZoneModel:
    """One thermal zone: ``name`` is the EnergyPlus name (unique, IDF-safe)."""

    name: str
    iri: str
    label: str
    floor_area: float  # m2
    volume: float  # m3
    infiltration_ach: float = 0.0  # 1/h
    internal_gains: float = 0.0  # W (constant; the co-simulation may actuate them)


@dataclass(frozen=True, kw_only=True)
class SurfaceModel:
    """An opaque surface of ``zone``; ``other_zone`` for ``boundary == "zone"``."""

    name: str
    zone: str
    kind: str  # "wall", "floor", "roof", "ceiling"
    construction: Construction
    vertices: tuple[tuple[float, float, float], ...]
    boundary: str = "outdoors"
    other_zone: str | None = None
    element: str = ""  # IRI of the graph element

    @property
    def area(self) -> float:
        return _polygon_area(self.vertices)


@dataclass(frozen=True, kw_only=True)
class OpeningModel:
    """A window or door on the opaque surface ``surface`` (vertices in its plane)."""

    name: str
    surface: str
    kind: str  # "window" or "door"
    vertices: tuple[tuple[float, float, float], ...]
    u_value: float  # W/(m2 K)
    g_value: float = 0.0  # - (windows)
    visible_transmittance: float | None = None
    construction: Construction | None = None  # doors
    element: str = ""

    @property
    def area(self) -> float:
        return _polygon_area(self.vertices)


@dataclass(frozen=True, kw_only=True)
class MultiZoneBuilding:
    """A building of several zones; ``controlled`` names the zone the plant's HVAC serves."""

    name: str
    zones: tuple[ZoneModel, ...]
    surfaces: tuple[SurfaceModel, ...]
    openings: tuple[OpeningModel, ...]
    site: Site
    controlled: str = ""
    ground_temperature: float = 10.0  # degC
    ground_reflectance: float = 0.2  # -
    internal_gains_radiative_fraction: float = 0.6  # -
    defaults: tuple[dict[str, Any], ...] = field(default_factory=tuple)
    #: EnergyPlus Building North Axis [deg]: the true azimuth of the vertices' +y axis
    #: (clockwise from north); ``north_axis_source`` says where it came from when assumed
    north_axis: float = 0.0
    north_axis_source: str = ""
    #: furniture and contents lumped with each zone's air [J/(m3 K) of zone volume] (the
    #: plant's ``furniture_capacity`` option; 0 = empty zones, as ASHRAE 140's test cell)
    furniture_capacity: float = 0.0

    def zone(self, name: str) -> ZoneModel:
        for z in self.zones:
            if name in (z.name, z.iri, z.label):
                return z
        raise KeyError(f"building {self.name!r} has no zone {name!r}; zones: "
                       f"{', '.join(z.label for z in self.zones)}")

    # the single-zone interface EnergyPlusPlant uses (controlled zone)
    @property
    def zone_name(self) -> str:
        return self.zone(self.controlled).name if self.controlled else self.zones[0].name

    @property
    def internal_gains(self) -> float:
        return self.zone(self.zone_name).internal_gains


def _polygon_area(vertices: tuple[tuple[float, float, float], ...]) -> float:
    nx = ny = nz = 0.0
    for i, (x1, y1, z1) in enumerate(vertices):
        x2, y2, z2 = vertices[(i + 1) % len(vertices)]
        nx += (y1 - y2) * (z1 + z2)
        ny += (z1 - z2) * (x1 + x2)
        nz += (x1 - x2) * (y1 + y2)
    return 0.5 * math.sqrt(nx * nx + ny * ny + nz * nz)
