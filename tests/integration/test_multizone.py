"""``building_setup``: every heated zone of FZK-Haus, the couplings between them, the power limit.

Hand calculation of a coupling (ISO 6946:2017 Table 7: R_si = 0.13 m2K/W for horizontal heat
flow, 0.10 upward / 0.17 downward): ArchiCAD's interior walls state U = 1.5 W/m2K, which is
``1 / (0.24 m / 0.49 W/mK + R_si + R_se)`` with R_si + R_se = 0.17; between two zone airs the
exterior film becomes a second interior film: ``1/U_int = 1/1.5 - 0.17 + 2 * 0.13``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rdflib import Graph

from semantic_mpc.control.building import BuildingSetup
from semantic_mpc.errors import ConfigError, GraphError
from semantic_mpc.graph.spec import read_spec, spec_to_graph
from semantic_mpc.graph.store import GraphStore, open_graph_store
from semantic_mpc.integration.multizone import building_setup

ROOT = Path(__file__).resolve().parents[2]
U_WALL_INT = 1.0 / (1.0 / 1.5 - 0.17 + 2 * 0.13)  # Wand-Int-*: 1.3216 W/m2K
U_SLAB_INT = 1.0 / (1.0 / 0.5 - 0.17 + 0.10 + 0.17)  # Slab-033: 0.4762 W/m2K


SPEC_SB55 = ROOT / "examples" / "fzk-haus" / "spec-sb55.toml"


def _with_limit(value: str) -> dict[str, Any]:
    """The SB55 spec with ``[building] power_limit = <value>`` (TOML text)."""
    text = SPEC_SB55.read_text(encoding="utf-8")
    return tomllib.loads(text.replace("[timeseries]", f"[building]\npower_limit = {value}\n\n"
                                      "[timeseries]", 1))


def _store(ifc: Graph, spec: dict[str, Any]) -> GraphStore:
    g = Graph()
    g += ifc
    g += spec_to_graph(spec, file="spec.toml", ifc=ifc)
    store = open_graph_store("oxigraph::memory:")
    store.load(g)
    return store


@pytest.fixture(scope="module")
def sb55_ifc(sb55_ifc_graph: Graph) -> Graph:
    return sb55_ifc_graph


@pytest.fixture(scope="module")
def sb55(sb55_ifc: Graph) -> GraphStore:
    """FZK-Haus with SB55 and its spec, plus ``[building] power_limit = 6 kW``."""
    return _store(sb55_ifc, _with_limit('{ value = 6, unit = "kW" }'))


@pytest.fixture(scope="module")
def fzk(fzk_ifc_graph: Graph) -> GraphStore:
    return _store(fzk_ifc_graph, read_spec(ROOT / "examples" / "fzk-haus" / "spec.toml"))


def _pair(b: BuildingSetup, x: str, y: str) -> float:
    return float(b.coupling_matrix()[b.index(x), b.index(y)])


def _check_interior(b: BuildingSetup) -> None:
    """Every element of a coupling is interior in both zones' θ0: no UA to the outdoors."""
    for row in b.breakdown["couplings"]:
        for side in (row["a"], row["b"]):
            rows = b.zones[b.index(side)].breakdown["elements"]
            for el in row["elements"]:
                mine = [r for r in rows if r["iri"].removesuffix("#interior") == el["element"]
                        and not r["is_external"]]
                assert mine, f"{el['label']} is not interior in zone {side}"
                assert all(r["ua"] == 0.0 for r in mine)


def test_sb55_every_heated_zone_symmetric_couplings_power_limit(sb55: GraphStore) -> None:
    b = building_setup(sb55)
    # the spec gives every space of the file a radiator: 0 (Wohnen+Kueche+Flur+Galerie),
    # 1 Schlafzimmer, 2 Buero, 3 Bad
    assert b.labels == ("0", "1", "2", "3")
    assert [len(z.actuators) for z in b.zones] == [1, 1, 1, 1]
    assert b.power_limit == 6000.0
    h = b.coupling_matrix()
    np.testing.assert_array_equal(h, h.T)
    assert np.all(np.diag(h) == 0)
    # hand calculation, Schlafzimmer (1) - Bad (3): one interior wall, Wand-Int-ERDG-2, the
    # two rooms' space boundaries on it 3.71 m x 2.5 m = 9.275 m2 each, facing each other
    assert _pair(b, "1", "3") == pytest.approx(U_WALL_INT * 9.275, rel=1e-9)
    assert "Wand-Int-ERDG-2" in next(c.source for c in b.couplings
                                     if {c.a, c.b} == {b.index("1"), b.index("3")})
    # Buero (2) and Schlafzimmer (1) share no element: not coupled
    assert _pair(b, "1", "2") == 0.0
    # the open living space sits under the ceiling slab of all three rooms and beside them
    for room in ("1", "2", "3"):
        assert _pair(b, "0", room) > 0
    _check_interior(b)
    assert b.breakdown["uncontrolled_couplings"] == []
    # batched: one query per kind, not per zone
    assert b.breakdown["queries"] <= 25


def test_fzk_rooms_couplings_and_uncontrolled_neighbour(fzk: GraphStore) -> None:
    rooms = ["Wohnen", "Küche", "Bad", "Buero", "Schlafzimmer", "Galerie"]
    b = building_setup(fzk, zones=rooms)
    assert b.labels == tuple(rooms)
    assert b.power_limit is None  # the spec states none
    h = b.coupling_matrix()
    np.testing.assert_array_equal(h, h.T)
    # Wohnen - Schlafzimmer: Wand-Int-ERDG-4, its boundary 4.05 m x 2.5 m = 10.125 m2
    assert _pair(b, "Wohnen", "Schlafzimmer") == pytest.approx(U_WALL_INT * 10.125, rel=1e-9)
    # Wohnen - Galerie: the ceiling slab over Wohnen (its boundary 10.18432 m2)
    assert _pair(b, "Wohnen", "Galerie") == pytest.approx(U_SLAB_INT * 10.18432, rel=1e-6)
    _check_interior(b)
    # Flur is not controlled here: its walls with the controlled rooms are listed, not coupled
    others = {(u["zone"], u["other"]) for u in b.breakdown["uncontrolled_couplings"]}
    assert ("Bad", "Flur") in others and ("Küche", "Flur") in others


def test_fzk_every_heated_zone_and_bad_names(fzk: GraphStore) -> None:
    # every room has a radiator, so every room is controlled; Flur has no window: no solar
    # gains in the spec's 'windows' solar input
    every = building_setup(fzk)
    assert set(every.labels) == {"Bad", "Buero", "Flur", "Galerie", "Küche", "Schlafzimmer",
                                 "Wohnen"}
    flur = every.zones[every.index("Flur")]
    assert flur.windows == () and flur.solar_input == "windows"
    assert any({every.labels[c.a], every.labels[c.b]} == {"Flur", "Bad"} for c in every.couplings)
    with pytest.raises(GraphError, match=r"'Keller' is not a zone of building .*"
                                         r"Bad, Buero, Flur, Galerie, Küche, Schlafzimmer, Wohnen"):
        building_setup(fzk, zones=["Wohnen", "Keller"])
    with pytest.raises(GraphError, match=r"building 'Nope' not found; buildings in the graph"):
        building_setup(fzk, building="Nope", zones=["Wohnen"])
    b = building_setup(fzk, zones=["5", "Bad"])  # IFC Name "5" is Wohnen
    assert b.labels == ("Wohnen", "Bad") and b.couplings == ()


def test_power_limit_spec_errors(sb55_ifc: Graph) -> None:
    for value, match in (("6000", r"spec\.toml: building\.power_limit: needs a unit"),
                         ('{ value = -1, unit = "W" }', r"building\.power_limit\.value"),
                         ('{ value = 5, unit = "MW" }', r"building\.power_limit\.unit"),
                         ('{ value = 5, unit = "W" }\nlimit = 3', r"building\.limit: unknown")):
        with pytest.raises(ConfigError, match=match):
            spec_to_graph(_with_limit(value), file="spec.toml", ifc=sb55_ifc)


def test_bench_setup_zones_checks_its_building(capsys: pytest.CaptureFixture[str]) -> None:
    """``bench setup --zones``: a row of paper zones, interior walls coupled, θ0 unchanged."""
    import json

    from semantic_mpc.cli import main
    from semantic_mpc.integration.bench import run_building

    out = run_building(zones=[1, 3], repeats=1)
    rows = out["results"]
    assert [(r["zones"], r["couplings"], r["queries"]) for r in rows] == [(1, 0, 18), (3, 2, 18)]
    assert main(["bench", "setup", "--zones", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["couplings"] == 1
    assert main(["bench", "si", "--zones", "2"]) == 1
    assert "--zones: applies to 'bench setup / mpc', not to 'si'" in capsys.readouterr().err
    assert main(["bench", "setup", "--zones", "0,x"]) == 1
    assert "--zones: expected comma-separated zone counts" in capsys.readouterr().err


def test_single_zone_is_the_special_case(abox: GraphStore) -> None:
    """The paper's one zone (both store backends): the zone's own setup, no coupling."""
    from semantic_mpc.integration.setup import controller_setup

    b = building_setup(abox)
    assert b.labels == ("BESTEST_case600",) and b.couplings == () and b.power_limit is None
    assert b.zones[0] == controller_setup(abox, "BESTEST_case600")
    assert b.building.endswith("#Building")


def test_power_limit_of_a_single_zone_spec() -> None:
    abox = Graph().parse(ROOT / "examples" / "paper-abox.ttl")
    spec = {"zone": {"name": "BESTEST_case600"},
            "building": {"power_limit": {"value": 3.5, "unit": "kW"}}}
    g = Graph()
    g += abox
    g += spec_to_graph(spec, file="s.toml", ifc=abox)
    store = open_graph_store("oxigraph::memory:")
    store.load(g)
    assert building_setup(store, building="BESTEST Case 600").power_limit == 3500.0


def test_shared_area_and_interzone_u_by_hand() -> None:
    """Faces of a 0.2 m wall (plane x = 0 / x = 0.2): zone A's side face 4 m x 2.5 m and its
    face on the wall's end (not parallel, not shared); zone B's side face 3 m x 2.5 m, 1 m
    further along. Shared: 3 m x 2.5 m. U_int from layers: 1 / (2 R_si + d / lambda)."""
    from semantic_mpc.integration.envelope import ElementRecord, LayerRecord
    from semantic_mpc.integration.multizone import _Face, _overlap, interzone_u_value

    end = _Face(area=0.5, polygon=[(0, 4, 0), (0.2, 4, 0), (0.2, 4, 2.5), (0, 4, 2.5)])
    side_a = _Face(area=10.0, polygon=[(0, 0, 0), (0, 4, 0), (0, 4, 2.5), (0, 0, 2.5)])
    side_b = _Face(area=7.5, polygon=[(0.2, 1, 0), (0.2, 4, 0), (0.2, 4, 2.5), (0.2, 1, 2.5)])
    assert _overlap([end, side_a], [side_b]) == pytest.approx(7.5, rel=1e-12)
    assert _overlap([side_a], [_Face(area=7.5, polygon=None)]) is None
    wall = ElementRecord(iri="w", kind="wall", area=7.5, u_value=None, is_external=False,
                         layers=(LayerRecord(thickness=0.2, density=2000.0, specific_heat=1000.0,
                                             conductivity=1.0),))
    u, how = interzone_u_value(wall)  # type: ignore[misc]
    assert u == pytest.approx(1.0 / (2 * 0.13 + 0.2), rel=1e-12) and "layers" in how
    slab = ElementRecord(iri="s", kind="slab", area=7.5, u_value=0.5, is_external=False)
    assert interzone_u_value(slab)[0] == pytest.approx(U_SLAB_INT, rel=1e-12)  # type: ignore[index]
    assert interzone_u_value(ElementRecord(iri="d", kind="door", area=2.0, u_value=None)) is None


def test_the_graphs_building_plans_in_one_lp_under_its_power_limit(sb55: GraphStore) -> None:
    """building_setup -> control.multizone: one LP over FZK-Haus SB55's four zones, the spec's
    6 kW limit holding on a cold morning (every zone below its band)."""
    import pandas as pd

    from semantic_mpc.control.controller import Disturbance, Horizon
    from semantic_mpc.control.multizone import make_building_controller
    from semantic_mpc.control.options import MPCControllerOptions

    b = building_setup(sb55)
    ctrl = make_building_controller("mpc", b, options=MPCControllerOptions(si_mode="never"))
    n = b.zones[0].n_c
    hz = [Horizon(t_amb=np.full(n, -5.0), solar=np.zeros(n), q_int=np.full(n, 2.0),
                  price=np.full(n, 0.3), t_lower=np.full(n, 20.0), t_upper=np.full(n, 26.0))
          for _ in b.zones]
    nows = [Disturbance(t_amb=-5.0, solar=0.0, q_int=2.0) for _ in b.zones]
    d = ctrl.step(k=0, time=pd.Timestamp("2026-01-10T06:00Z"), t_zones=np.full(4, 19.0),
                  horizons=hz, nows=nows, histories=None)
    assert d.status == "optimal" and len(d.zones) == 4
    u = np.concatenate([z.u for z in d.zones])
    power = float(np.abs([a.q_max for z in b.zones for a in z.actuators]) @ u)
    assert 0 < power <= 6000.0 + 1e-6
