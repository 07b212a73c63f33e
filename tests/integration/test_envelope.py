"""θ0 and bounds over plain element records: BESTEST 600 hand calculation, modes, errors."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semantic_mpc.buildings import bestest_case
from semantic_mpc.errors import ValidationError
from semantic_mpc.integration.envelope import (
    AIR_DENSITY,
    AIR_SPECIFIC_HEAT,
    ElementRecord,
    LayerRecord,
    envelope_parameters,
)

# --- BESTEST Case 600 hand calculation (ASHRAE 140-2020 constructions, buildings/bestest.py) ---
# opaque wall area: south 21.6 - 2 x 6 (windows) = 9.6, east 16.2, north 21.6, west 16.2 = 63.6 m2
# UA = 63.6 x 0.514 (wall) + 48 x 0.318 (roof) + 48 x 0.039 (floor) + 12 x 3.0 (windows)
#    = 32.6904 + 15.264 + 1.872 + 36.0 = 85.8264 W/K
# infiltration 0.5 ach: 1.2 x 1005 x 129.6 x 0.5 / 3600 = 21.708 W/K -> UA 107.5344 W/K
# kappa (layers d rho c, inside -> outside):
#   wall  0.012 x 950 x 840 + 0.066 x 12 x 840 + 0.009 x 530 x 900 = 9576 + 665.28 + 4293
#         = 14534.28 J/m2K
#   roof  0.010 x 950 x 840 + 0.1118 x 12 x 840 + 0.019 x 530 x 900 = 7980 + 1126.944 + 9063
#         = 18169.944 J/m2K
#   floor 0.025 x 650 x 1200 + 1.003 x 0 x 0 = 19500 J/m2K
# C total = 63.6 x 14534.28 + 48 x 18169.944 + 48 x 19500 + 1206 x 129.6
#         = 924380.208 + 872157.312 + 936000 + 156297.6 = 2888835.12 J/K
# C effective (inner layers up to the first insulation, lambda <= 0.1 W/mK, or 10 cm):
#   wall plasterboard 9576, roof plasterboard 7980, floor timber 19500 (insulation below)
#   = 63.6 x 9576 + 48 x 7980 + 48 x 19500 + 156297.6 = 2084371.2 J/K
# alpha0 = 2 x 6 x 0.789 = 9.468 m2
UA_600 = 85.8264
UA_INF_600 = 21.708
C_TOTAL_600 = 2888835.12
C_EFFECTIVE_600 = 2084371.2
ALPHA_600 = 9.468


def bestest_records(case: str = "600") -> list[ElementRecord]:
    b = bestest_case(case)
    out = []
    for s in b.surfaces:
        layers = tuple(LayerRecord(thickness=x.thickness, density=x.density,
                                   specific_heat=x.specific_heat, conductivity=x.conductivity,
                                   name=x.name) for x in reversed(s.construction.layers))
        out.append(ElementRecord(iri=f"urn:x:{s.name}", kind=s.kind, area=b.net_area(s),
                                 u_value=s.construction.u_value, layers=layers,
                                 azimuth=s.azimuth, tilt=s.tilt))
    for w in b.windows:
        out.append(ElementRecord(iri=f"urn:x:{w.name}", kind="window", area=w.area,
                                 u_value=w.u_value, g_value=w.g_value, azimuth=180.0, tilt=90.0))
    return out


def test_bestest600_total_matches_hand_calculation() -> None:
    r = envelope_parameters(bestest_records(), volume=129.6, air_change_rate=0.5,
                            capacity_mode="total")
    assert r.success and r.status == 0
    assert r.ua == pytest.approx(UA_600 + UA_INF_600, rel=1e-12)
    assert r.theta0["r_w"] == pytest.approx(1.0 / (UA_600 + UA_INF_600), rel=1e-12)
    assert r.theta0["c_z"] == pytest.approx(C_TOTAL_600, rel=1e-12)
    assert r.theta0["alpha"] == pytest.approx(ALPHA_600, rel=1e-12)
    assert r.breakdown["ua_infiltration"] == pytest.approx(UA_INF_600, rel=1e-12)
    assert r.breakdown["capacity_air"] == pytest.approx(AIR_DENSITY * AIR_SPECIFIC_HEAT * 129.6)
    # the breakdown sums to the totals
    assert sum(e["ua"] for e in r.breakdown["elements"]) == pytest.approx(UA_600, rel=1e-12)
    assert (sum(e["capacity"] for e in r.breakdown["elements"]) + r.breakdown["capacity_air"]
            == pytest.approx(C_TOTAL_600, rel=1e-12))


def test_bestest600_effective_matches_hand_calculation() -> None:
    r = envelope_parameters(bestest_records(), volume=129.6, capacity_mode="effective")
    assert r.theta0["c_z"] == pytest.approx(C_EFFECTIVE_600, rel=1e-12)
    assert r.theta0["r_w"] == pytest.approx(1.0 / UA_600, rel=1e-12)  # no infiltration stated
    wall = next(e for e in r.breakdown["elements"] if e["iri"] == "urn:x:North wall")
    assert [x["name"] for x in wall["layers_used"]] == ["Plasterboard"]
    # the lightweight zone's total is ~1.4 x its effective capacity
    assert C_TOTAL_600 / C_EFFECTIVE_600 == pytest.approx(1.386, abs=1e-3)


def test_windows_mode_alpha_is_one_and_bounds_scale() -> None:
    r = envelope_parameters(bestest_records(), volume=129.6, solar_input="windows",
                            bounds_factor=(0.5, 2.0))
    assert r.theta0["alpha"] == 1.0
    for k in ("r_w", "c_z", "alpha"):
        assert r.lower[k] == pytest.approx(0.5 * r.theta0[k])
        assert r.upper[k] == pytest.approx(2.0 * r.theta0[k])


def test_effective_depth_stops_at_10_cm() -> None:
    concrete = LayerRecord(thickness=0.25, density=2000.0, specific_heat=1000.0,
                           conductivity=1.7, name="concrete")
    e = ElementRecord(iri="urn:x:slab", kind="slab", area=10.0, u_value=0.3, layers=(concrete,))
    w = ElementRecord(iri="urn:x:win", kind="window", area=1.0, u_value=1.0, g_value=0.5)
    eff = envelope_parameters([e, w], volume=30.0, capacity_mode="effective")
    tot = envelope_parameters([e, w], volume=30.0, capacity_mode="total")
    air = AIR_DENSITY * AIR_SPECIFIC_HEAT * 30.0
    assert eff.theta0["c_z"] == pytest.approx(10.0 * 0.10 * 2000 * 1000 + air)
    assert tot.theta0["c_z"] == pytest.approx(10.0 * 0.25 * 2000 * 1000 + air)


def test_interior_element_adds_capacity_not_conductance() -> None:
    inner = ElementRecord(iri="urn:x:partition", kind="wall", area=20.0, u_value=None,
                          areal_heat_capacity=1e4, is_external=False)
    recs = bestest_records()
    a = envelope_parameters(recs, volume=129.6)
    b = envelope_parameters([*recs, inner], volume=129.6)
    assert b.ua == pytest.approx(a.ua)
    assert b.theta0["c_z"] - a.theta0["c_z"] == pytest.approx(2e5)


def test_paper_alpha_is_exact() -> None:
    win = ElementRecord(iri="urn:x:w", kind="window", area=6.0, u_value=0.2, g_value=0.7)
    wall = ElementRecord(iri="urn:x:wall", kind="wall", area=10.0, u_value=0.5,
                         areal_heat_capacity=3e4)
    r = envelope_parameters([wall, win], volume=10.0)
    assert r.theta0["alpha"] == 4.2  # decimal arithmetic: 0.7 x 6 is 4.2, not 4.199999...


@settings(max_examples=40, deadline=None)
@given(scale=st.floats(0.1, 10.0), u=st.floats(0.05, 5.0))
def test_conductances_add_in_parallel(scale: float, u: float) -> None:
    """Scaling every area by k scales UA by k (R_w0 by 1/k); R_w0 = 1 / sum U A."""
    recs = [ElementRecord(iri=f"urn:x:{i}", kind="wall", area=a * scale, u_value=u * (i + 1),
                          areal_heat_capacity=1e4) for i, a in enumerate((3.0, 5.0, 7.0))]
    recs.append(ElementRecord(iri="urn:x:w", kind="window", area=scale, u_value=u, g_value=0.5))
    r = envelope_parameters(recs, volume=50.0)
    expected = sum(x.u_value * x.area for x in recs)  # type: ignore[operator]
    assert r.theta0["r_w"] == pytest.approx(1.0 / expected, rel=1e-9)
    assert r.theta0["r_w"] < min(1.0 / (x.u_value * x.area) for x in recs)  # type: ignore[operator]
    assert math.isfinite(r.theta0["c_z"])


# --------------------------------------------------------------------------- errors
def _one(**kw: object) -> list[ElementRecord]:
    base = dict(iri="urn:x:bad", kind="wall", area=10.0, u_value=0.5, areal_heat_capacity=1e4)
    base.update(kw)
    win = ElementRecord(iri="urn:x:w", kind="window", area=1.0, u_value=1.0, g_value=0.5)
    return [ElementRecord(**base), win]  # type: ignore[arg-type]


@pytest.mark.parametrize("kw, match", [
    ({"u_value": 0.0}, r"element urn:x:bad: U-value 0\.0 is implausible"),
    ({"u_value": -1.0}, r"element urn:x:bad: U-value -1\.0 is implausible"),
    ({"u_value": None}, r"element urn:x:bad: missing U-value \(props:thermalTransmittance"),
    ({"area": 0.0}, r"element urn:x:bad: area 0\.0 is implausible"),
    ({"area": None}, r"element urn:x:bad: missing area"),
    ({"area": float("nan")}, r"element urn:x:bad: area nan is implausible"),
    ({"kind": "window", "g_value": 1.2}, r"element urn:x:bad: g-value 1\.2 is implausible; "
                                         r"expected a value in \[0, 1\]"),
    ({"kind": "window", "g_value": -0.1}, r"element urn:x:bad: g-value -0\.1 is implausible"),
    ({"kind": "window", "g_value": None}, r"element urn:x:bad: missing g-value"),
    ({"areal_heat_capacity": None}, r"element urn:x:bad: missing heat capacity"),
    ({"areal_heat_capacity": -5.0}, r"element urn:x:bad: areal heat capacity -5\.0"),
    ({"areal_heat_capacity": None,
      "layers": (LayerRecord(thickness=0.0, density=1.0, specific_heat=1.0),)},
     r"element urn:x:bad: layer 0 thickness 0\.0 is implausible"),
])
def test_implausible_values_name_element_and_property(kw: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        envelope_parameters(_one(**kw), volume=10.0)


def test_effective_mode_needs_conductivity() -> None:
    layer = LayerRecord(thickness=0.1, density=1000.0, specific_heat=1000.0)
    with pytest.raises(ValidationError, match=r"element urn:x:bad: layer 0 has no conductivity"):
        envelope_parameters(_one(areal_heat_capacity=None, layers=(layer,)), volume=10.0,
                            capacity_mode="effective")


@pytest.mark.parametrize("kw, match", [
    ({"capacity_mode": "mass"}, r"capacity_mode: expected one of \['total', 'effective'\]"),
    ({"solar_input": "sky"}, r"solar_input: expected one of \['ghi', 'windows'\]"),
    ({"volume": 0.0}, r"volume: expected a positive zone volume in m3, got 0\.0"),
    ({"air_change_rate": -1.0}, r"air_change_rate: expected a non-negative rate"),
    ({"bounds_factor": (2.0, 10.0)}, r"bounds_factor: expected 0 < lower <= 1 <= upper"),
    ({"bounds_factor": "x"}, r"bounds_factor: expected \(lower, upper\)"),
])
def test_bad_arguments(kw: dict, match: str) -> None:
    args = {"volume": 10.0, **kw}
    with pytest.raises(ValidationError, match=match):
        envelope_parameters(_one(), **args)  # type: ignore[arg-type]


def test_duplicate_and_missing_windows() -> None:
    recs = _one()
    with pytest.raises(ValidationError, match=r"element urn:x:bad: listed twice"):
        envelope_parameters([*recs, recs[0]], volume=10.0)
    with pytest.raises(ValidationError, match=r"no window; the 'ghi' solar input needs windows"):
        envelope_parameters(recs[:1], volume=10.0)
    with pytest.raises(ValidationError, match=r"elements: the zone has no adjacent elements"):
        envelope_parameters([], volume=10.0)


def test_two_state_parameters_errors_name_the_problem() -> None:
    from semantic_mpc.integration.envelope import two_state_parameters

    windows = [e for e in bestest_records() if e.is_window]
    with pytest.raises(ValidationError, match="no opaque element with an internal heat "
                                              "capacity"):
        two_state_parameters(windows, volume=129.6)
    with pytest.raises(ValidationError, match="furniture_capacity: expected a non-negative"):
        two_state_parameters(bestest_records(), volume=129.6, furniture_capacity=-1.0)
    with pytest.raises(ValidationError, match="bounds_factor: expected 0 < lower"):
        two_state_parameters(bestest_records(), volume=129.6, bounds_factor=(2.0, 5.0))
    r = two_state_parameters(bestest_records(), volume=129.6, furniture_capacity=0.0,
                             solar_input="windows")
    assert r.theta0[3] == pytest.approx(AIR_DENSITY * AIR_SPECIFIC_HEAT * 129.6)
    assert r.theta0[5] + r.theta0[6] == pytest.approx(1.0)  # α0 = 1 in 'windows' mode
    assert r.lower[3] == pytest.approx(r.theta0[3])  # c_a: the air alone is the floor
