"""Envelope parameters θ0 = (R_w0, C_z0, α0) and their bounds from the zone's elements.

Over plain records (:class:`ElementRecord`), so the arithmetic is testable without a graph;
:func:`semantic_mpc.integration.setup.envelope_from_graph` reads the records from a graph store.

- Conductance ``UA = sum_i U_i A_i`` over the zone's *exterior* elements (walls, roof, floor,
  windows), plus infiltration ``rho_air c_p V n / 3600`` when an air-change rate ``n`` [1/h] is
  stated; ``R_w0 = 1 / UA`` [K/W]. The paper calls R_w0 "the sum of thermal resistance of all
  surfaces"; the surfaces are thermally in **parallel** between zone air and outdoors, so it is
  their conductances that add (a sum of resistances would be the series connection).
- Capacity ``C_z0 = sum_i kappa_i A_i + rho_air c_p V`` [J/K] over all adjacent elements, with
  ``kappa_i`` [J/(m2 K)] the areal heat capacity: given (``smpc:arealHeatCapacity``) or
  ``sum d rho c`` of the layers. Two modes:

  * ``total`` (the paper): all layers;
  * ``effective``: the effective internal heat capacity in the spirit of ISO 13790:2008 (12.3.1)
    and ISO 13786:2017 (effective-thickness method): only the layers from the inner surface up
    to the first thermal-insulation layer or to a depth of 10 cm, whichever comes first (a
    layer crossing 10 cm counts with the part inside). An insulation layer is one with
    conductivity ``<= INSULATION_CONDUCTIVITY`` = 0.1 W/(m K) (the usual convention, e.g. in
    German practice after DIN 4108, for "Wärmedämmstoff"). ISO 13786 also caps the depth at
    half the element thickness; that cap is not applied here. Elements with a given areal
    capacity and no layers keep it in both modes.

  Windows' capacity is neglected (as in the paper). A stated ``smpc:arealHeatCapacity`` wins
  over layers (the spec overrides what the IFC says).

Which area and exposure count is the zone's own (:func:`envelope_from_graph` via
``integration._graph.read_elements``): the zone's interface faces with the element (space
boundaries, else geometric contact faces), not the element's whole area; exterior vs interior
from the zone's space boundaries, else ``props:isExternal``, else the adjacency; the spec can
override both. Layers without thermal data get the stated defaults of
:mod:`semantic_mpc.integration.materials`, each listed in ``breakdown["defaults"]``.
- ``α0 = sum_j g_j A_j`` [m2] over windows in ``ghi`` mode (6 m2 × 0.7 = 4.2 m2 in the paper),
  ``α0 = 1`` (a dimensionless correction) in ``windows`` mode, where the forecast computes
  ``sum_j g_j A_j I_j(t)`` itself.
- Bounds ``[f_lo θ0, f_hi θ0]`` with ``bounds_factor = (0.1, 10)`` unless stated otherwise.

Air properties: ``rho_air = 1.2 kg/m3`` and ``c_p = 1005 J/(kg K)`` (dry air near 20 °C at sea
level: ISO 13789:2017 uses ``rho c = 1200 J/(m3 K)``; 1005 J/(kg K) is the tabulated c_p of dry
air, e.g. VDI Heat Atlas); ``rho_air c_p = 1206 J/(m3 K)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Any

from semantic_mpc.choices import CAPACITY_MODES, DEFAULT_CAPACITY_MODE, SOLAR_INPUTS
from semantic_mpc.errors import ValidationError


def _dec(x: float) -> Decimal:
    # the shortest repr of a float is the decimal literal the graph stated ("0.7", "6.0"):
    # summing in decimal arithmetic gives 0.7 * 6 = 4.2 exactly, as a hand calculation does
    return Decimal(repr(float(x)))

__all__ = [
    "AIR_DENSITY",
    "AIR_SPECIFIC_HEAT",
    "DOOR_DEFAULT",
    "EFFECTIVE_DEPTH",
    "FURNITURE_CAPACITY",
    "H_IS",
    "H_MS",
    "INSULATION_CONDUCTIVITY",
    "THETA2_BOUNDS",
    "ElementRecord",
    "EnvelopeResult",
    "LayerRecord",
    "TwoStateResult",
    "envelope_parameters",
    "two_state_parameters",
]

AIR_DENSITY = 1.2  # kg/m3
AIR_SPECIFIC_HEAT = 1005.0  # J/(kg K)
INSULATION_CONDUCTIVITY = 0.1  # W/(m K): a layer at or below this is thermal insulation
EFFECTIVE_DEPTH = 0.10  # m, ISO 13786 / ISO 13790 maximum effective thickness

#: how a door without layers or a stated capacity counts (listed among the defaults)
DOOR_DEFAULT = "door without layers or stated capacity: neglected (kappa = 0), like a window"

_CAPACITY_MODES = CAPACITY_MODES
_SOLAR_MODES = SOLAR_INPUTS


@dataclass(frozen=True, kw_only=True)
class LayerRecord:
    """A material layer (SI): thickness [m], density [kg/m3], specific heat [J/(kg K)],
    conductivity [W/(m K)] (``None`` when unknown)."""

    thickness: float
    density: float
    specific_heat: float
    conductivity: float | None = None
    name: str = ""


@dataclass(frozen=True, kw_only=True)
class ElementRecord:
    """One element adjacent to the zone, as the graph states it.

    ``kind``: ``wall``, ``roof``, ``slab``/``floor``, ``window``, ``door``, ... (windows are
    recognised by ``kind == 'window'``). ``layers`` are ordered from the zone side outward.
    """

    iri: str
    kind: str
    area: float | None  # m2
    u_value: float | None  # W/(m2 K)
    g_value: float | None = None  # -
    areal_heat_capacity: float | None = None  # J/(m2 K)
    layers: tuple[LayerRecord, ...] = ()
    azimuth: float | None = None  # deg
    tilt: float | None = None  # deg
    is_external: bool = True
    label: str = ""
    #: where ``area`` / ``is_external`` came from (spec override, zone interfaces, ...)
    area_source: str = ""
    exposure_source: str = ""
    #: resistance the stated U-value needs beyond the layers [m2 K/W] (an unstated
    #: insulation layer, assumed on the exterior side); 0 when the layers account for U
    extra_resistance: float = 0.0

    @property
    def is_window(self) -> bool:
        return self.kind.lower() == "window"


@dataclass(frozen=True, kw_only=True)
class EnvelopeResult:
    """θ0 and bounds (dicts with ``r_w`` [K/W], ``c_z`` [J/K], ``alpha`` [m2 or -]).

    ``breakdown`` makes every number traceable: per element its UA share, κ and capacity, and
    the air and infiltration terms.
    """

    status: int
    success: bool
    message: str
    theta0: dict[str, float]
    lower: dict[str, float]
    upper: dict[str, float]
    ua: float  # W/K (incl. infiltration)
    capacity_mode: str
    solar_input: str
    breakdown: dict[str, Any] = field(default_factory=dict)


def _bad(iri: str, prop: str, value: object, expected: str) -> ValidationError:
    return ValidationError(f"element {iri}: {prop} {value!r} is implausible; expected {expected}")


def _finite(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _check(e: ElementRecord) -> None:
    if e.area is None:
        raise ValidationError(f"element {e.iri}: missing area (props:area, m2)")
    if not (_finite(e.area) and e.area > 0):
        raise _bad(e.iri, "area", e.area, "a positive area in m2")
    if e.is_external or e.is_window:
        if e.u_value is None:
            raise ValidationError(f"element {e.iri}: missing U-value "
                                  "(props:thermalTransmittance, W/m2K)")
        if not (_finite(e.u_value) and e.u_value > 0):
            raise _bad(e.iri, "U-value", e.u_value, "a positive U-value in W/m2K")
    if e.is_window:
        if e.g_value is None:
            raise ValidationError(f"element {e.iri}: missing g-value "
                                  "(props:solarHeatGainTransmittance)")
        if not (_finite(e.g_value) and 0.0 <= e.g_value <= 1.0):
            raise _bad(e.iri, "g-value", e.g_value, "a value in [0, 1]")
    if e.areal_heat_capacity is not None and not (_finite(e.areal_heat_capacity)
                                                  and e.areal_heat_capacity >= 0):
        raise _bad(e.iri, "areal heat capacity", e.areal_heat_capacity,
                   "a non-negative value in J/m2K")
    for i, layer in enumerate(e.layers):
        for prop, v, allow_zero in (("thickness", layer.thickness, False),
                                    ("density", layer.density, True),
                                    ("specific heat", layer.specific_heat, True)):
            if not (_finite(v) and (v >= 0 if allow_zero else v > 0)):
                raise _bad(e.iri, f"layer {i} {prop}", v,
                           "a non-negative number" if allow_zero else "a positive number")
        if layer.conductivity is not None and not (_finite(layer.conductivity)
                                                   and layer.conductivity > 0):
            raise _bad(e.iri, f"layer {i} conductivity", layer.conductivity,
                       "a positive conductivity in W/mK")


def _kappa(e: ElementRecord, mode: str) -> tuple[float, str, list[dict[str, Any]]]:
    """Areal heat capacity [J/(m2 K)], where it came from, and the layers used."""
    if e.is_window:
        return 0.0, "window (neglected)", []
    if e.areal_heat_capacity is not None:
        # a stated areal capacity (the spec's override, or a graph without layers) wins over
        # layers, in both modes: the user said what the element holds
        return float(e.areal_heat_capacity), "given", []
    if not e.layers and e.kind.lower() == "door":
        return 0.0, DOOR_DEFAULT, []
    if not e.layers:
        if e.areal_heat_capacity is None:
            raise ValidationError(f"element {e.iri}: missing heat capacity; expected "
                                  "smpc:arealHeatCapacity (J/m2K) or material layers "
                                  "(thickness, density, specific heat)")
        return float(e.areal_heat_capacity), "given", []
    used: list[dict[str, Any]] = []
    kappa = 0.0
    depth = 0.0
    for i, layer in enumerate(e.layers):
        d = layer.thickness
        stop = False
        if mode == "effective":
            if layer.conductivity is None:
                raise ValidationError(f"element {e.iri}: layer {i} has no conductivity; the "
                                      "effective capacity needs it to find the insulation")
            if layer.conductivity <= INSULATION_CONDUCTIVITY:
                break  # the first insulating layer ends the effective depth
            if depth + d >= EFFECTIVE_DEPTH:
                d = EFFECTIVE_DEPTH - depth
                stop = True
        k = d * layer.density * layer.specific_heat
        kappa += k
        depth += d
        used.append({"index": i, "name": layer.name, "thickness": d, "kappa": k})
        if stop:
            break
    return kappa, "layers" if mode == "total" else "layers (effective)", used


def _check_arguments(*, solar_input: str, volume: float, air_change_rate: float | None,
                     bounds_factor: Any, elements: Any) -> tuple[float, float, list[Any]]:
    """The checks both envelope models share: the solar input, the volume, the air change
    rate, the bounds factor (returned as floats) and a non-empty element list (returned)."""
    if solar_input not in _SOLAR_MODES:
        raise ValidationError(f"solar_input: expected one of {list(_SOLAR_MODES)}, got "
                              f"{solar_input!r}")
    if not (_finite(volume) and volume > 0):
        raise ValidationError(f"volume: expected a positive zone volume in m3, got {volume!r}")
    if air_change_rate is not None and not (_finite(air_change_rate) and air_change_rate >= 0):
        raise ValidationError(f"air_change_rate: expected a non-negative rate in 1/h, got "
                              f"{air_change_rate!r}")
    try:
        f_lo, f_hi = (float(f) for f in bounds_factor)
    except (TypeError, ValueError):
        raise ValidationError(f"bounds_factor: expected (lower, upper), got "
                              f"{bounds_factor!r}") from None
    if not (0 < f_lo <= 1.0 <= f_hi and math.isfinite(f_hi)):
        raise ValidationError(f"bounds_factor: expected 0 < lower <= 1 <= upper, got "
                              f"{bounds_factor!r}")
    elements = list(elements)
    if not elements:
        raise ValidationError("elements: the zone has no adjacent elements")
    return f_lo, f_hi, elements


def envelope_parameters(elements: list[ElementRecord] | tuple[ElementRecord, ...], *,
                        volume: float, air_change_rate: float | None = None,
                        capacity_mode: str = DEFAULT_CAPACITY_MODE, solar_input: str = "ghi",
                        bounds_factor: tuple[float, float] = (0.1, 10.0),
                        defaults: list[dict[str, Any]] | tuple[dict[str, Any], ...] = (),
                        ) -> EnvelopeResult:
    """θ0 = (R_w0, C_z0, α0) and bounds from element records (see the module docstring).

    ``defaults`` (the material defaults used to make the records) is copied into
    ``breakdown["defaults"]`` so that the result lists every assumed value.

    ``volume`` [m3] is the zone air volume; ``air_change_rate`` [1/h] adds infiltration.
    Raises :class:`ValidationError` naming the element IRI and property, or the argument.
    """
    if capacity_mode not in _CAPACITY_MODES:
        raise ValidationError(f"capacity_mode: expected one of {list(_CAPACITY_MODES)}, got "
                              f"{capacity_mode!r}")
    f_lo, f_hi, elements = _check_arguments(solar_input=solar_input, volume=volume,
                                            air_change_rate=air_change_rate,
                                            bounds_factor=bounds_factor, elements=elements)
    seen: set[str] = set()
    assumed: list[dict[str, Any]] = [dict(d) for d in defaults]
    rows: list[dict[str, Any]] = []
    ua = cap = ga = Decimal(0)
    n_windows = 0
    for e in elements:
        if e.iri in seen:
            raise ValidationError(f"element {e.iri}: listed twice")
        seen.add(e.iri)
        _check(e)
        area = float(e.area)  # type: ignore[arg-type]
        ua_d = (_dec(e.u_value) * _dec(area)  # type: ignore[arg-type]
                if (e.is_external or e.is_window) else Decimal(0))
        kappa, source, used = _kappa(e, capacity_mode)
        if source == DOOR_DEFAULT:
            assumed.append({"element": e.iri, "label": e.label, "layer": None, "material": "",
                            "property": "arealHeatCapacity", "value": 0.0, "source": source})
        c_d = _dec(kappa) * _dec(area)
        g_d = _dec(e.g_value) * _dec(area) if e.is_window else Decimal(0)  # type: ignore[arg-type]
        n_windows += e.is_window
        ua += ua_d
        cap += c_d
        ga += g_d
        ua_i, c_i, g_a = float(ua_d), float(c_d), float(g_d)
        rows.append({"iri": e.iri, "label": e.label, "kind": e.kind, "area": area,
                     "is_external": e.is_external, "u_value": e.u_value, "ua": ua_i,
                     "area_source": e.area_source, "exposure_source": e.exposure_source,
                     "kappa": kappa, "kappa_source": source, "capacity": c_i,
                     "g_value": e.g_value, "g_area": g_a, "layers_used": used})
    rho_cp_d = _dec(AIR_DENSITY) * _dec(AIR_SPECIFIC_HEAT)
    rho_cp = float(rho_cp_d)
    c_air_d = rho_cp_d * _dec(volume)
    ua_inf_d = (c_air_d * _dec(air_change_rate) / Decimal(3600) if air_change_rate
                else Decimal(0))
    ua_total_d = ua + ua_inf_d
    ua_total, ua_inf, c_air = float(ua_total_d), float(ua_inf_d), float(c_air_d)
    c_total = float(cap + c_air_d)
    ua_el, cap_el, g_area = float(ua), float(cap), float(ga)
    if ua_total <= 0:
        raise ValidationError("elements: no exterior element with a U-value; the zone's "
                              "conductance UA is 0")
    if solar_input == "ghi" and n_windows == 0:
        raise ValidationError("elements: no window; the 'ghi' solar input needs windows with "
                              "area and g-value (alpha0 = sum g A)")
    theta0 = {"r_w": 1.0 / ua_total, "c_z": c_total,
              "alpha": g_area if solar_input == "ghi" else 1.0}
    lower = {k: f_lo * v for k, v in theta0.items()}
    upper = {k: f_hi * v for k, v in theta0.items()}
    breakdown = {
        "elements": rows,
        "ua_elements": ua_el, "ua_infiltration": ua_inf, "ua_total": ua_total,
        "air_change_rate": air_change_rate, "volume": volume,
        "capacity_elements": cap_el, "capacity_air": c_air,
        "rho_cp_air": rho_cp, "g_area": g_area,
        "capacity_mode": capacity_mode, "solar_input": solar_input,
        "bounds_factor": [f_lo, f_hi],
        "defaults": assumed,
    }
    return EnvelopeResult(status=0, success=True,
                          message=f"{len(rows)} elements, UA {ua_total:.3f} W/K, C "
                                  f"{theta0['c_z'] / 1e6:.3f} MJ/K ({capacity_mode})",
                          theta0=theta0, lower=lower, upper=upper, ua=ua_total,
                          capacity_mode=capacity_mode, solar_input=solar_input,
                          breakdown=breakdown)


# -- the two-state model's θ2 0 (control.rc2) -----------------------------------------------------
#: ISO 13790:2008, 7.2.2.2: coupling coefficient between the air node and the surface node,
#: h_is = 3.45 W/(m2 K) per m2 of the internal surfaces (the standard takes A_t = 4.5 A_f; we
#: use the areas the graph states)
H_IS = 3.45
#: ISO 13790:2008, 12.2.2: coupling coefficient between the mass node and the surface node,
#: h_ms = 9.1 W/(m2 K) per m2 of the effective mass area A_m
H_MS = 9.1
#: Furniture and contents lumped with the air node: 12.6 kJ/(m3 K) per m3 of room volume, the
#: furniture sensible heat capacity of the Building Research Institute of Japan's heat-load
#: model (BRI-EES-House/heat_load_calc, furniture module: "furniture_sensible_capacity = 12.6
#: kJ/m3 K"). Pass 0 for an empty room (ASHRAE 140's test cell has no furniture).
FURNITURE_CAPACITY = 12.6e3  # J/(m3 K)
#: bounds of θ2 as factors of θ2 0 (resistances, c_m, solar apertures); c_a between the air
#: alone and ``C_A_UPPER`` times its θ2 0
THETA2_BOUNDS = (0.2, 5.0)
C_A_UPPER = 2.0


@dataclass(frozen=True, kw_only=True)
class TwoStateResult:
    """θ2 0 and bounds of the two-state model (tuples in the order of
    ``control.setup.THETA2_NAMES``), the internal-gain split, and every intermediate figure."""

    theta0: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    q_int_air_fraction: float
    breakdown: dict[str, Any] = field(default_factory=dict)


def two_state_parameters(elements: list[ElementRecord] | tuple[ElementRecord, ...], *,
                         volume: float, air_change_rate: float | None = None,
                         solar_input: str = "ghi",
                         furniture_capacity: float = FURNITURE_CAPACITY,
                         bounds_factor: tuple[float, float] = THETA2_BOUNDS) -> TwoStateResult:
    """θ2 0 = (R_a, R_am, R_m, C_a, C_m, α_a, α_m) from the zone's elements, mapping ISO
    13790:2008's 5R1C network onto the two-state model (control.rc2; its massless surface node
    lumped with the air):

    - mass node: ``C_m = sum kappa_i A_i`` with the effective (room-side) areal capacity
      ``kappa_i`` of every adjacent opaque element (inner layers up to the first insulation
      layer or 10 cm, as ``capacity_mode='effective'``; ISO 13790:2008 12.3.1.2 / ISO 13786),
      and its effective area ``A_m = C_m^2 / sum A_i kappa_i^2`` (ISO 13790:2008 12.3.1.2);
    - ``R_am = 1 / (h_is A_t) + 1 / (h_ms A_m)``: air - surface - mass in series (7.2.2.2,
      12.2.2), ``A_t`` the sum of the zone's element areas;
    - ``R_m = 1 / H_em``, ``H_em = 1 / (1 / H_op - 1 / (h_ms A_m))`` with ``H_op = sum U A``
      of the exterior opaque elements (12.2.2: the opaque transmission is split so that the
      mass-to-outside and mass-to-surface conductances in series give H_op);
    - ``R_a = 1 / (H_w + H_ve)``: windows (``sum U A``) and infiltration ``rho c_p V n/3600``;
    - air node: ``C_a = rho c_p V + furniture_capacity V`` (:data:`FURNITURE_CAPACITY`);
    - solar: α0 (``sum g A`` in 'ghi' mode, 1 in 'windows' mode) split as ISO 13790:2008 Annex C
      splits the solar gain, ``A_m / A_t`` to the mass node and the rest to the surface node
      (here: the air): ``α_m = α0 A_m/A_t``, ``α_a = α0 (1 - A_m/A_t)``;
    - internal gains: Annex C gives half to the air and splits the other half like the solar,
      so the air's share is ``1 - 0.5 A_m / A_t`` (``q_int_air_fraction``).

    Bounds: ``bounds_factor`` (default 0.2-5) times θ2 0 for the resistances, C_m and the
    apertures; C_a from the air alone to :data:`C_A_UPPER` times its θ2 0. Raises
    :class:`ValidationError` naming the element or argument.
    """
    f_lo, f_hi, elements = _check_arguments(solar_input=solar_input, volume=volume,
                                            air_change_rate=air_change_rate,
                                            bounds_factor=bounds_factor, elements=elements)
    if not (_finite(furniture_capacity) and furniture_capacity >= 0):
        raise ValidationError(f"furniture_capacity: expected a non-negative capacity in "
                              f"J/(m3 K), got {furniture_capacity!r}")
    c_m = sum_ak2 = a_t = h_op = h_w = g_area = 0.0
    rows = []
    seen: set[str] = set()
    for e in elements:
        if e.iri in seen:
            raise ValidationError(f"element {e.iri}: listed twice")
        seen.add(e.iri)
        _check(e)
        area = float(e.area)  # type: ignore[arg-type]
        a_t += area
        if e.is_window:
            h_w += float(e.u_value) * area  # type: ignore[arg-type]
            g_area += float(e.g_value) * area  # type: ignore[arg-type]
            continue
        kappa, source, _ = _kappa(e, "effective")
        c_m += kappa * area
        sum_ak2 += area * kappa * kappa
        if e.is_external:
            h_op += float(e.u_value) * area  # type: ignore[arg-type]
        rows.append({"iri": e.iri, "area": area, "kappa_effective": kappa,
                     "kappa_source": source})
    if c_m <= 0:
        raise ValidationError("elements: no opaque element with an internal heat capacity; the "
                              "two-state model needs a mass node (layers or "
                              "smpc:arealHeatCapacity)")
    a_m = c_m * c_m / sum_ak2
    share = min(a_m / a_t, 1.0)
    rho_cp = AIR_DENSITY * AIR_SPECIFIC_HEAT
    h_ve = rho_cp * volume * (air_change_rate or 0.0) / 3600.0
    h_is, h_ms = H_IS * a_t, H_MS * a_m
    notes = []
    if h_op <= 0:
        h_em = 1e-3  # an interior zone: the mass barely sees the ambient
        notes.append("no exterior opaque element: H_em set to 1e-3 W/K")
    elif h_op >= h_ms:
        h_em = h_op
        notes.append("H_op >= h_ms A_m: H_em set to H_op")
    else:
        h_em = 1.0 / (1.0 / h_op - 1.0 / h_ms)
    h_a = h_w + h_ve
    if h_a <= 0:
        h_a = 1e-3
        notes.append("no window and no infiltration: H_a set to 1e-3 W/K")
    c_air = rho_cp * volume
    c_a = c_air + float(furniture_capacity) * volume
    alpha0 = g_area if solar_input == "ghi" else 1.0
    if solar_input == "ghi" and g_area <= 0:
        raise ValidationError("elements: no window; the 'ghi' solar input needs windows with "
                              "area and g-value (alpha0 = sum g A)")
    alpha_m = alpha0 * share
    alpha_a = alpha0 * max(1.0 - share, 0.01)
    theta0 = (1.0 / h_a, 1.0 / h_is + 1.0 / h_ms, 1.0 / h_em, c_a, c_m, alpha_a, alpha_m)
    lower = tuple(v * f_lo for v in theta0)
    upper = tuple(v * f_hi for v in theta0)
    lower = lower[:3] + (c_air,) + lower[4:]
    upper = upper[:3] + (C_A_UPPER * c_a,) + upper[4:]
    breakdown = {
        "elements": rows, "c_m": c_m, "a_m": a_m, "a_t": a_t, "a_m_over_a_t": share,
        "h_is": h_is, "h_ms": h_ms, "h_op": h_op, "h_em": h_em, "h_w": h_w, "h_ve": h_ve,
        "c_air": c_air, "c_furniture": float(furniture_capacity) * volume,
        "furniture_capacity": float(furniture_capacity), "alpha0": alpha0,
        "solar_input": solar_input, "bounds_factor": [f_lo, f_hi], "c_a_upper": C_A_UPPER,
        "notes": notes,
        "sources": {"h_is": "ISO 13790:2008 7.2.2.2", "h_ms": "ISO 13790:2008 12.2.2",
                    "a_m, c_m": "ISO 13790:2008 12.3.1.2 (effective layers)",
                    "gain split": "ISO 13790:2008 Annex C",
                    "furniture": "BRI-EES-House/heat_load_calc (12.6 kJ/(m3 K))"},
    }
    return TwoStateResult(theta0=theta0, lower=lower, upper=upper,
                          q_int_air_fraction=1.0 - 0.5 * share, breakdown=breakdown)
