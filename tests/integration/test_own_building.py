"""θ0 of a real IFC room from the room's own boundaries and the stated material defaults.

FZK-Haus (AC20-FZK-Haus.ifc, ArchiCAD 20) room "5" (LongName "Wohnen"): its space boundaries
give the room's own faces; ArchiCAD wrote density and specific heat 0 and no conductivity for
every layer, so the stated defaults of ``semantic_mpc.integration.materials`` apply.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from rdflib import Graph, Literal
from rdflib.namespace import RDF, XSD

from semantic_mpc.graph.namespaces import BEO, PROPS
from semantic_mpc.graph.store import GraphStore, open_graph_store
from semantic_mpc.integration._graph import read_zone
from semantic_mpc.integration.envelope import (
    ElementRecord,
    LayerRecord,
    envelope_parameters,
)
from semantic_mpc.integration.setup import envelope_from_graph

RHO_CP_AIR = 1.2 * 1005.0


def _store(graph: Graph, g_value: float = 0.6) -> GraphStore:
    g = Graph()
    g += graph
    for w in list(g.subjects(RDF.type, BEO.Window)):  # FZK-Haus states no g-value
        g.add((w, PROPS.solarHeatGainTransmittance, Literal(g_value, datatype=XSD.double)))
    store = open_graph_store("oxigraph::memory:")
    store.load(g)
    return store


@pytest.fixture(scope="module")
def fzk(fzk_ifc_graph: Graph) -> Graph:
    return fzk_ifc_graph


@pytest.fixture(scope="module")
def fzk_sb55(sb55_ifc_graph: Graph) -> Graph:
    return sb55_ifc_graph


def test_room5_theta0_equals_hand_calculation(fzk: Graph) -> None:
    store = _store(fzk)
    env = envelope_from_graph(store, "5", capacity_mode="total")
    # the room's own boundary faces [m2] (IfcRelSpaceBoundary of room 5), not the elements'
    # whole areas (Bodenplatte 120 m2, Slab-033 99.8 m2)
    floor, ceiling = 25.98855, 10.18432
    door, window = 4.77375, 2.4
    # the exterior walls' boundary faces are drawn without holes (7.005 x 2.5 and 3.71 x 2.5
    # m): the door and window faces on them are subtracted (one window on each wall)
    wall_ext4, wall_ext3, wall_int4 = 17.5125 - door - window, 9.275 - window, 10.125
    # exterior: floor slab (ground), the two exterior walls, the terrace door, two windows;
    # the ceiling slab and the interior wall are INTERNAL boundaries: no UA
    ua = 0.4 * (floor + wall_ext4 + wall_ext3) + 1.4 * (door + 2 * window)
    # defaults: Stahlbeton 2400 kg/m3 x 1000 J/kgK, "Solid" (unknown) 2000 x 1000,
    # Leichtbeton 1200 x 1000; thicknesses from the IFC layers (0.2, 0.2, 0.3, 0.24 m)
    c = (floor * 0.2 * 2400e3 + ceiling * 0.2 * 2000e3 + (wall_ext4 + wall_ext3) * 0.3 * 1200e3
         + wall_int4 * 0.24 * 1200e3 + RHO_CP_AIR * 64.9713749999)
    assert env.theta0["r_w"] == pytest.approx(1.0 / ua, rel=1e-5)
    assert env.theta0["c_z"] == pytest.approx(c, rel=1e-5)
    assert env.theta0["alpha"] == pytest.approx(0.6 * 2 * window, rel=1e-9)
    # τ of a concrete room: days, not the 21 min of zero-capacity layers
    assert env.theta0["r_w"] * env.theta0["c_z"] / 3600 > 100
    rows = {r["label"]: r for r in env.breakdown["elements"]}
    assert rows["Slab-033"]["is_external"] is False
    assert rows["Slab-033"]["exposure_source"] == "space boundary INTERNAL"
    assert rows["Bodenplatte"]["area_source"] == "zone interfaces"
    assert rows["Wand-Ext-ERDG-3"]["area"] == pytest.approx(6.875, rel=1e-6)
    # every default is listed, by element and property
    used = {(d["label"], d["property"]) for d in env.breakdown["defaults"]}
    for label in ("Bodenplatte", "Slab-033", "Wand-Ext-ERDG-4", "Wand-Int-ERDG-4"):
        assert {(label, "massDensity"), (label, "specificHeatCapacity"),
                (label, "thermalConductivity")} <= used
    assert ("Terrassentuer", "arealHeatCapacity") in used
    store.close()


def test_room5_effective_capacity_runs(fzk: Graph) -> None:
    """capacity_mode 'effective' no longer fails on layers without conductivity."""
    store = _store(fzk)
    env = envelope_from_graph(store, "Wohnen", capacity_mode="effective")
    # 10 cm of each massive layer: floor 2400, ceiling 2000, walls 1200 kg/m3
    walls = (17.5125 - 4.77375 - 2.4) + (9.275 - 2.4) + 10.125
    c = (25.98855 * 0.1 * 2400e3 + 10.18432 * 0.1 * 2000e3 + walls * 0.1 * 1200e3
         + RHO_CP_AIR * 64.9713749999)
    assert env.theta0["c_z"] == pytest.approx(c, rel=1e-5)
    store.close()


def test_zone_label_is_the_long_name(fzk: Graph) -> None:
    store = _store(fzk)
    a = read_zone(store, "Wohnen")
    b = read_zone(store, "5")
    assert a.iri == b.iri and a.label == "Wohnen"
    store.close()


def test_sb55_mixed_boundaries_split_into_exterior_and_interior(fzk_sb55: Graph) -> None:
    """FZK-Haus_with_SB55 merges Wohnen, Küche, Flur and Galerie into its space "0"; an element
    with faces on both kinds of boundary counts its exterior faces in UA only."""
    store = _store(fzk_sb55)
    env = envelope_from_graph(store, "0", capacity_mode="total")
    rows = [r for r in env.breakdown["elements"] if r["label"] == "Slab-033"]
    assert sorted(r["is_external"] for r in rows) == [False, True]
    ext = next(r for r in rows if r["is_external"])
    interior = next(r for r in rows if not r["is_external"])
    assert ext["ua"] == pytest.approx(0.5 * ext["area"])
    assert interior["ua"] == 0.0
    assert ext["area"] < 5.0 < interior["area"]
    excluded = {d["label"] for d in env.breakdown["defaults"] if d["property"] == "excluded"}
    assert "First" in excluded  # the ridge beam: no layers, not an envelope element
    store.close()


def test_stated_areal_capacity_wins_over_layers() -> None:
    layer = LayerRecord(thickness=0.2, density=2400.0, specific_heat=1000.0, conductivity=2.5)
    wall = ElementRecord(iri="urn:x:w", kind="wall", area=10.0, u_value=0.4,
                         areal_heat_capacity=5.0e4, layers=(layer,))
    window = ElementRecord(iri="urn:x:g", kind="window", area=2.0, u_value=1.4, g_value=0.6)
    env = envelope_parameters([wall, window], volume=30.0)
    assert env.theta0["c_z"] == pytest.approx(10.0 * 5.0e4 + RHO_CP_AIR * 30.0)
    assert env.breakdown["elements"][0]["kappa_source"] == "given"


def test_spec_overrides_area_exposure_and_capacity(fzk: Graph) -> None:
    from semantic_mpc.graph.spec import spec_to_graph

    data = {"zone": {"name": "Wohnen"},
            "element": [{"name": "EG-Fenster-*", "g_value": 0.5},
                        {"name": "Slab-033", "area": {"value": 12.0, "unit": "m2"},
                         "exposure": "exterior",
                         "areal_heat_capacity": {"value": 100, "unit": "kJ/(m2 K)"}}]}
    g = Graph()
    g += fzk
    g += spec_to_graph(data, file="spec.toml", ifc=fzk)
    store = open_graph_store("oxigraph::memory:")
    store.load(g)
    env = envelope_from_graph(store, "Wohnen", capacity_mode="total")
    rows = {r["label"]: r for r in env.breakdown["elements"]}
    slab = rows["Slab-033"]
    assert (slab["area"], slab["is_external"], slab["area_source"]) == (12.0, True,
                                                                        "spec override")
    assert slab["ua"] == pytest.approx(0.5 * 12.0)
    assert slab["capacity"] == pytest.approx(12.0 * 1e5)
    assert env.theta0["alpha"] == pytest.approx(0.5 * 4.8)
    store.close()


def test_spec_element_pattern_must_match(fzk: Graph) -> None:
    from semantic_mpc.errors import ConfigError
    from semantic_mpc.graph.spec import spec_to_graph

    with pytest.raises(ConfigError, match=r"spec\.toml: element\[0\]\.name: element 'Fenster-5' "
                                          r"is not adjacent"):
        spec_to_graph({"zone": {"name": "Wohnen"}, "element": [{"name": "Fenster-5"}]},
                      file="spec.toml", ifc=fzk)
    with pytest.raises(ConfigError, match=r"element\[0\]\.exposure: expected one of exterior"):
        spec_to_graph({"zone": {"name": "Wohnen"},
                       "element": [{"name": "Slab-033", "exposure": "outside"}]},
                      file="spec.toml", ifc=fzk)


@pytest.mark.parametrize(("name", "kind", "zone"), [
    ("fzk-haus.toml", "energyplus-graph", None),  # SB55: every heated space, both seasons
    ("fzk-haus-plain.toml", "energyplus-graph", None),  # the plain file's rooms
    ("fzk-haus-geometry.toml", "energyplus-graph", None),  # its boundaries ignored
    ("bestest600-chicago.toml", "energyplus", "BESTEST_case600"),
    ("fzk-room.toml", "energyplus-graph", "Wohnen"),  # one room, the single-zone loop
])
def test_own_building_examples_parse(shared: Path, name: str, kind: str, zone: str | None
                                     ) -> None:
    from semantic_mpc.loop.experiment import load_experiment

    root = Path(__file__).resolve().parents[2] / "examples"
    exp = load_experiment(root / name, shared=shared)
    assert exp.plant.kind == kind
    if zone is None:  # the building loop over every heated zone, one week in each season
        assert exp.building.multizone and exp.building.zones in ("all", (
            "Wohnen", "Küche", "Bad", "Buero", "Schlafzimmer", "Galerie"))
        assert list(exp.periods) == ["winter", "summer"]
        assert all(p.steps == 7 * 288 for p in exp.periods.values())
        assert exp.periods["winter"].start.month == 1 and exp.periods["summer"].start.month == 7
    else:
        assert exp.building.zone == zone
        if zone == "Wohnen":  # two weeks: the 1R1C is identified after N_s = 7 days
            assert exp.period.steps == 14 * 288
            assert {c.name for c in exp.controllers} >= {"mpc", "rbc-tuned",
                                                         "mpc-1r1c-every-step"}
    assert exp.building.space_boundaries is (name != "fzk-haus-geometry.toml")
    if kind == "energyplus-graph":
        assert exp.plant.options["ifc"].is_file()
        assert exp.plant.options["other_zones"] == "ideal"
        assert exp.plant.options["furniture_capacity"] == 12600.0  # furnished, as the model
    else:  # the generated box stands at the site of Chicago's weather file: no site table
        assert Path(exp.plant.options["site"]).name.startswith("USA_IL_Chicago-OHare")
