"""``BuildingSetup`` and ``Coupling``: the multi-zone controller's input types (issue 15).

A building is a tuple of per-zone :class:`~semantic_mpc.control.setup.ControllerSetup` (in
LP order) plus the conductances between the controlled zones' air nodes and an optional
building-wide limit on purchased power. ``control/`` knows nothing of RDF:
``integration.building_setup`` builds this object from the graph; tests and users may also
build it by hand. See /work/MZ_INTERFACE.md (the agreed interface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import ValidationError

__all__ = ["BuildingSetup", "Coupling"]


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True, kw_only=True)
class Coupling:
    """A conductance ``h`` [W/K] between the air nodes of zones ``a`` and ``b``.

    ``h`` is the sum of U*A of the interface elements between the two zones (internal surface
    film resistances included); ``a`` and ``b`` index ``BuildingSetup.zones``. ``source`` is
    the provenance for the report.
    """

    a: int
    b: int
    h: float
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("a", "b"):
            v = getattr(self, name)
            if not (isinstance(v, int | np.integer) and not isinstance(v, bool) and v >= 0):
                raise ValidationError(f"Coupling.{name}: expected a zone index >= 0, got {v!r}")
        if self.a == self.b:
            raise ValidationError(f"Coupling.b: a zone cannot be coupled to itself "
                                  f"(a = b = {self.a})")
        if not (_is_number(self.h) and math.isfinite(self.h) and self.h >= 0):
            raise ValidationError(f"Coupling.h: expected a finite conductance >= 0 in W/K "
                                  f"between zones {self.a} and {self.b}, got {self.h!r}")
        if not isinstance(self.source, str):
            raise ValidationError(f"Coupling.source: expected a string, got {self.source!r}")


@dataclass(frozen=True, kw_only=True)
class BuildingSetup:
    """Everything one building-wide controller needs: the zones, their couplings, the limit.

    ``labels[i]`` names ``zones[i]`` for people (IfcSpace LongName where present); couplings
    join controlled zones only; ``power_limit`` [W] bounds the building's total purchased
    power at every step (None: no limit). ``breakdown`` carries provenance for the report
    (e.g. couplings to zones that are not controlled).
    """

    building: str
    zones: tuple[ControllerSetup, ...]
    labels: tuple[str, ...]
    couplings: tuple[Coupling, ...] = ()
    power_limit: float | None = None
    breakdown: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        # accept lists for convenience, store tuples (the dataclass is frozen)
        for name in ("zones", "labels", "couplings"):
            v = getattr(self, name)
            if isinstance(v, list):
                object.__setattr__(self, name, tuple(v))
        self.validate()

    @property
    def n_zones(self) -> int:
        return len(self.zones)

    def validate(self) -> None:
        """Raise :class:`ValidationError` naming the first field (and zone) that is wrong."""
        if not isinstance(self.building, str) or not self.building:
            raise ValidationError(f"BuildingSetup.building: expected a building IRI or name, "
                                  f"got {self.building!r}")
        if not self.zones:
            raise ValidationError("BuildingSetup.zones: empty; a building needs at least one "
                                  "controlled zone")
        for i, z in enumerate(self.zones):
            if not isinstance(z, ControllerSetup):
                raise ValidationError(f"BuildingSetup.zones[{i}]: expected a ControllerSetup, "
                                      f"got {type(z).__name__}")
        nz = len(self.zones)
        if len(self.labels) != nz:
            raise ValidationError(f"BuildingSetup.labels: {len(self.labels)} labels for {nz} "
                                  f"zones (one label per zone)")
        seen: dict[str, int] = {}
        for i, lab in enumerate(self.labels):
            if not isinstance(lab, str) or not lab:
                raise ValidationError(f"BuildingSetup.labels[{i}]: expected a non-empty string "
                                      f"(zone {self.zones[i].zone}), got {lab!r}")
            if lab in seen:
                raise ValidationError(f"BuildingSetup.labels[{i}]: label {lab!r} is also the "
                                      f"label of zone {seen[lab]} ({self.zones[seen[lab]].zone}); "
                                      f"labels must be unique")
            seen[lab] = i
        z0 = self.zones[0]
        for i, z in enumerate(self.zones[1:], start=1):
            if z.dt != z0.dt:
                raise ValidationError(f"BuildingSetup.zones[{i}].dt: zone {self.labels[i]!r} has "
                                      f"dt={z.dt!r} s, zone {self.labels[0]!r} dt={z0.dt!r} s; all "
                                      f"zones share one step")
            if z.n_c != z0.n_c:
                raise ValidationError(f"BuildingSetup.zones[{i}].prediction_horizon: zone "
                                      f"{self.labels[i]!r} has {z.n_c} steps, zone "
                                      f"{self.labels[0]!r} {z0.n_c}; all zones share one horizon")
        pairs: dict[frozenset[int], int] = {}
        for k, c in enumerate(self.couplings):
            if not isinstance(c, Coupling):
                raise ValidationError(f"BuildingSetup.couplings[{k}]: expected a Coupling, got "
                                      f"{type(c).__name__}")
            for name in ("a", "b"):
                idx = getattr(c, name)
                if idx >= nz:
                    raise ValidationError(f"BuildingSetup.couplings[{k}].{name}: zone index "
                                          f"{idx} is out of range for {nz} zones")
            key = frozenset((int(c.a), int(c.b)))
            if key in pairs:
                raise ValidationError(f"BuildingSetup.couplings[{k}]: zones {c.a} "
                                      f"({self.labels[c.a]!r}) and {c.b} ({self.labels[c.b]!r}) "
                                      f"are already coupled by couplings[{pairs[key]}]; state "
                                      f"one coupling per pair (sum the elements' U*A)")
            pairs[key] = k
        pl = self.power_limit
        if pl is not None and not (_is_number(pl) and math.isfinite(pl) and pl > 0):
            raise ValidationError(f"BuildingSetup.power_limit: expected a positive finite power "
                                  f"in W or None, got {pl!r}")

    def coupling_matrix(self) -> np.ndarray:
        """The (nz, nz) symmetric conductance matrix [W/K] with a zero diagonal."""
        nz = len(self.zones)
        h = np.zeros((nz, nz))
        for c in self.couplings:
            h[c.a, c.b] += c.h
            h[c.b, c.a] += c.h
        return h

    def index(self, zone: str) -> int:
        """The LP index of a zone given by its label or its ``ControllerSetup.zone``."""
        for i, (z, lab) in enumerate(zip(self.zones, self.labels, strict=True)):
            if zone in (lab, z.zone):
                return i
        raise ValidationError(f"BuildingSetup: no zone {zone!r}; zones are "
                              f"{', '.join(repr(lab) for lab in self.labels)}")
