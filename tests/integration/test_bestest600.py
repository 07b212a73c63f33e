"""The generated BESTEST Case 600 graph (IFC authored by ``bim`` + examples/bestest600/spec.toml).

Hand calculation from ASHRAE 140's constructions: see ``test_envelope.py`` (the numbers) and
docs/semantic-model.md "Envelope parameters θ0" (the derivation).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.forecast.service import forecast
from semantic_mpc.graph.store import GraphStore, open_graph_store
from semantic_mpc.integration.setup import controller_setup
from tests.integration.conftest import EXAMPLES
from tests.integration.test_envelope import (
    ALPHA_600,
    C_EFFECTIVE_600,
    C_TOTAL_600,
    UA_600,
    UA_INF_600,
)


@pytest.fixture(scope="module")
def bestest_ttl(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from semantic_mpc.bim.bestest import author_bestest
    from semantic_mpc.bim.build import build_graph

    folder = tmp_path_factory.mktemp("bestest600")
    ifc = author_bestest(case="600", site="denver", path=folder / "case600.ifc")
    graph = build_graph(ifc=ifc, spec=EXAMPLES / "bestest600" / "spec.toml")
    path = folder / "case600.ttl"
    graph.serialize(path, format="turtle")
    return path


@pytest.fixture(scope="module", params=["oxigraph", "sparql-endpoint"])
def bestest(request: pytest.FixtureRequest, bestest_ttl: Path) -> Iterator[GraphStore]:
    if request.param == "oxigraph":
        store = open_graph_store("oxigraph::memory:")
    else:
        store = open_graph_store(request.getfixturevalue("sparql_server"))
        store.update("DELETE WHERE { ?s ?p ?o }")
    store.load(bestest_ttl)
    yield store
    if request.param == "sparql-endpoint":
        store.update("DELETE WHERE { ?s ?p ?o }")
    store.close()


def test_theta0_within_1_percent_of_hand_calculation(bestest: GraphStore) -> None:
    total = controller_setup(bestest, "BESTEST_case600", solar_input="ghi",
                             capacity_mode="total")
    ua = UA_600 + UA_INF_600  # the spec states 0.5 ach
    assert total.theta0.r_w == pytest.approx(1.0 / ua, rel=0.01)
    assert total.theta0.c_z == pytest.approx(C_TOTAL_600, rel=0.01)
    assert total.theta0.alpha == pytest.approx(ALPHA_600, rel=0.01)
    eff = controller_setup(bestest, "BESTEST_case600")  # the default: effective capacity
    assert eff.theta0.c_z == pytest.approx(C_EFFECTIVE_600, rel=0.01)
    assert eff.solar_input == "windows" and eff.theta0.alpha == 1.0  # the spec's mode
    assert total.breakdown["ua_infiltration"] == pytest.approx(UA_INF_600, rel=1e-9)


def test_windows_face_south_and_setup_is_complete(bestest: GraphStore) -> None:
    s = controller_setup(bestest, "BESTEST_case600")
    assert len(s.windows) == 2
    for w in s.windows:
        assert (w.azimuth, w.tilt) == (pytest.approx(180.0, abs=1e-6), pytest.approx(90.0,
                                                                                    abs=1e-6))
        assert (w.area, w.g_value) == (pytest.approx(6.0), pytest.approx(0.789))
    assert [a.kind for a in s.actuators] == ["cooling_coil", "heating_coil", "reheat_coil",
                                             "radiator"]
    assert s.timezone == "America/Denver"
    assert s.forecasts["price"] == "tariff" and s.tariff is not None
    assert s.forecasts["weather"].startswith("pyenergyplus:")
    assert s.sensors["temperature"] == "LR101.TR21"


def test_forecast_from_the_generated_graph(bestest_ttl: Path) -> None:
    """The demo's sources (shipped Denver TMY3, Xcel TOU tariff, DIN 16798 profile) in July."""
    store = open_graph_store("oxigraph::memory:")
    store.load(bestest_ttl)
    s = controller_setup(store, "BESTEST_case600")
    store.close()
    df = forecast(s, "2018-07-02T06:00Z", 24 * 3600)  # Monday 00:00 MDT
    assert len(df) == 288 and not df.isna().any().any()
    # on-peak 14:00-18:00 MDT (UTC-6) = 20:00Z-24:00Z on weekdays
    assert (df.loc["2018-07-02T20:00Z":"2018-07-02T23:55Z", "price"] == 0.13814).all()
    assert (df.loc["2018-07-02T06:00Z":"2018-07-02T14:55Z", "price"] == 0.0444).all()
    # occupied 08:00-18:00 MDT = 14:00Z-24:00Z
    assert df["occupied"].sum() == 120 and df.loc["2018-07-02T14:00Z", "occupied"]
    # two south windows: the disturbance is at most sum g A x the plane irradiance bound
    assert df["solar"].max() <= 2 * 0.789 * 6.0 * 1100.0 and df["solar"].max() > 500
    assert np.all(df["solar"].to_numpy() >= 0)
    assert df.index[0] == pd.Timestamp("2018-07-02T06:00Z")


def test_generated_case_900_takes_the_600_spec_on_its_own_zone(tmp_path: Path) -> None:
    """``[building] generate = {case = "900"}`` with the Case 600 spec: the spec is applied to
    the generated IFC's one zone, and the heavyweight zone's θ0 differs from Case 600's."""
    from semantic_mpc.integration.building import load_building_graph

    with open_graph_store("oxigraph::memory:") as store:
        ifc = load_building_graph(store, generate={"case": "900", "site": "denver"},
                                  spec=EXAMPLES / "bestest600" / "spec.toml", workdir=tmp_path)
        assert ifc == tmp_path / "bestest900_denver.ifc"
        s900 = controller_setup(store, "BESTEST_case900", capacity_mode="effective")
    with open_graph_store("oxigraph::memory:") as store:
        load_building_graph(store, generate={"case": "600", "site": "denver"},
                            spec=EXAMPLES / "bestest600" / "spec.toml", workdir=tmp_path)
        s600 = controller_setup(store, "BESTEST_case600", capacity_mode="effective")
    assert s900.zone != s600.zone and "case-900" in s900.zone  # the zone node's IRI
    assert [a.q_max for a in s900.actuators] == [a.q_max for a in s600.actuators]
    assert s900.sensors == s600.sensors
    assert s900.theta0.c_z > 2 * s600.theta0.c_z  # concrete floor and block walls
