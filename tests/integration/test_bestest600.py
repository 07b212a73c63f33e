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


def test_two_state_theta0_from_the_graph_is_sane_and_inside_its_bounds(
        bestest_ttl: Path) -> None:
    from semantic_mpc.control.rc2 import Theta2, setup_model
    from semantic_mpc.control.setup import THETA2_NAMES
    from semantic_mpc.integration.envelope import FURNITURE_CAPACITY, H_IS, H_MS

    store = open_graph_store("oxigraph::memory:")
    store.load(bestest_ttl)
    s = controller_setup(store, "BESTEST_case600", solar_input="ghi", model="2state")
    store.close()
    assert s.model == "2state"
    assert s.theta2_0 is not None and s.theta2_lower is not None and s.theta2_upper is not None
    for name, lo, x0, hi in zip(THETA2_NAMES, s.theta2_lower, s.theta2_0, s.theta2_upper,
                                strict=True):
        assert 0 < lo < x0 < hi, name
        assert hi / lo <= 30.0, name  # bounds keep a short-data fit sane
    th = dict(zip(THETA2_NAMES, s.theta2_0, strict=True))
    b = s.breakdown["two_state"]
    # hand calculation (ASHRAE 140 constructions, see test_envelope.py): the effective layers
    # (plasterboard walls and roof, timber floor) give C_m = 63.6 x 9576 + 48 x 7980 +
    # 48 x 19500 = 1928073.6 J/K; A_m = C_m^2 / sum A kappa^2 = 136.97 m2 of A_t = 171.6 m2
    assert th["c_m"] == pytest.approx(C_EFFECTIVE_600 - 1206 * 129.6, rel=0.01)
    assert b["a_m"] == pytest.approx(136.97, rel=0.01)
    assert b["a_t"] == pytest.approx(171.6, rel=0.01)
    assert th["r_am"] == pytest.approx(1 / (H_IS * b["a_t"]) + 1 / (H_MS * b["a_m"]))
    # R_a: windows (12 m2 x 3.0) and 0.5 ach infiltration; R_m: H_op = 49.83 W/K opaque
    assert th["r_a"] == pytest.approx(1 / (36.0 + UA_INF_600), rel=0.01)
    h_em = 1 / (1 / 49.8264 - 1 / (H_MS * b["a_m"]))
    assert th["r_m"] == pytest.approx(1 / h_em, rel=0.01)
    assert th["c_a"] == pytest.approx(129.6 * (1206.0 + FURNITURE_CAPACITY), rel=1e-6)
    assert th["alpha_a"] + th["alpha_m"] == pytest.approx(ALPHA_600, rel=1e-9)
    assert 0.5 < s.q_int_air_fraction < 1.0
    # the equivalent 1R1C has the same steady-state loss as the 1R1C's θ0 within 5 %
    eq = Theta2.from_sequence(s.theta2_0).summary()
    assert eq["r_w"] == pytest.approx(1.0 / (UA_600 + UA_INF_600), rel=0.05)
    assert 600 < eq["tau_fast"] < 7200 and eq["tau_slow"] > 6 * 3600
    model = setup_model(s)
    assert model.b.shape == (2, len(s.actuators))
    assert np.all(np.abs(np.linalg.eigvals(model.a)) < 1)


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
