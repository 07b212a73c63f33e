"""``graph bacnet``: the BACnet references of a served device's points, in Brick's model;
SHACL accepts a timeseries or a BACnet reference and names a point that has neither; the
integration layer resolves which object is which point from them."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import rdflib
from rdflib.namespace import RDF

from semantic_mpc.cli import main
from semantic_mpc.errors import GraphError
from semantic_mpc.field.bacnet_device import device_layout
from semantic_mpc.field.graph import BACNET, bacnet_references
from semantic_mpc.graph.namespaces import BRICK, REF
from semantic_mpc.graph.validate import validate_graph
from semantic_mpc.integration.bacnet import bacnet_device_points, bacnet_point_ids, bacnet_points
from semantic_mpc.loop.presets import EXAMPLES_DIR
from tests.field.conftest import START, rc_plant, thread_device

ABOX = EXAMPLES_DIR / "paper-abox.ttl"
EX = rdflib.Namespace("https://w3id.org/semantic-mpc/example/paper#")


@pytest.fixture(scope="module")
def paper_setup():
    from semantic_mpc.graph.store import OxigraphStore
    from semantic_mpc.integration.setup import controller_setup

    store = OxigraphStore()
    store.load(ABOX)
    return controller_setup(store, "BESTEST_case600")


def _refs(g: rdflib.Graph, point: rdflib.URIRef) -> list[str]:
    return sorted(str(g.value(r, BACNET["object-identifier"]))
                  for r in g.objects(point, REF.hasExternalReference)
                  if (r, RDF.type, REF.BACnetReference) in g)


def test_references_follow_brick_and_validate(paper_setup):
    lay = device_layout(paper_setup, device_instance=1234)
    g = bacnet_references(ABOX, lay.to_dict(), address="127.0.0.1:47808")
    assert _refs(g, EX.LR101_TR21) == ["analog-input,3"]
    assert _refs(g, EX.LR101_CC01) == ["analog-output,8"]
    assert _refs(g, EX.LR101_RD01) == ["analog-output,11"]
    ref = next(r for r in g.objects(EX.LR101_TR21, REF.hasExternalReference)
               if (r, RDF.type, REF.BACnetReference) in g)
    assert str(g.value(ref, BACNET["object-name"])) == "LR101.TR21"
    dev = g.value(ref, BACNET.objectOf)
    assert (dev, RDF.type, BACNET.BACnetDevice) in g
    assert int(g.value(dev, BACNET["device-instance"])) == 1234
    # objects no graph point stands for get points of their own (as BOPTEST's bacnet.ttl)
    own = {str(g.value(p, rdflib.RDFS.label)) for p in g.subjects(RDF.type, BRICK.Point)}
    assert {"advance", "time", "q_hvac", "t_amb", "ghi", "q_int", "internal_gains"} <= own
    # the timeseries references stay
    assert (None, REF.hasTimeseriesId, rdflib.Literal("LR101.TR21")) in g
    assert validate_graph(g).conforms
    # running it twice replaces, not duplicates
    g2 = bacnet_references(g, lay.to_dict())
    assert _refs(g2, EX.LR101_TR21) == ["analog-input,3"]


def _drop_ts(g: rdflib.Graph, point: rdflib.URIRef) -> None:
    for r in list(g.objects(point, REF.hasExternalReference)):
        if (r, REF.hasTimeseriesId, None) in g:
            g.remove((point, REF.hasExternalReference, r))
            g.remove((r, None, None))


def _drop_bacnet(g: rdflib.Graph, point: rdflib.URIRef) -> None:
    for r in list(g.objects(point, REF.hasExternalReference)):
        if (r, BACNET["object-identifier"], None) in g:
            g.remove((point, REF.hasExternalReference, r))
            g.remove((r, None, None))


@pytest.mark.parametrize(("point", "words"), [
    (EX.LR101_TR21, "has point :LR101_TR21 without a timeseries ID or a BACnet reference"),
    (EX.LR101_RD01, "has actuator point :LR101_RD01 of HVAC component :Radiator without a "
                    "timeseries ID or a BACnet reference"),
])
def test_validate_names_a_point_with_neither_reference(paper_setup, point, words):
    g = bacnet_references(ABOX, device_layout(paper_setup).to_dict())
    _drop_ts(g, point)
    assert validate_graph(g).conforms  # the BACnet reference is enough
    _drop_bacnet(g, point)
    report = validate_graph(g)
    assert not report.conforms
    assert any(words in p.message for p in report.problems), report.problems


def test_integration_resolves_the_objects(paper_setup, tmp_path: Path):
    g = bacnet_references(ABOX, device_layout(paper_setup).to_dict())
    path = tmp_path / "g.ttl"
    g.serialize(path, format="turtle")
    assert bacnet_points(path, paper_setup) == {
        "t_zone": "analog-input,3", "u:0": "analog-output,8", "u:1": "analog-output,9",
        "u:2": "analog-output,10", "u:3": "analog-output,11"}
    # every object's point has a timeseries ID: the zone's points theirs, the device's own
    # measurements "bacnet-<instance>.<name>" (where the loop stores what it reads)
    ids = bacnet_point_ids(path)[599]
    assert ids["analog-input,3"] == "LR101.TR21" and ids["analog-output,8"] == "LR101.CC01"
    assert [ids[f"analog-input,{i}"] for i in range(4, 8)] == [
        "bacnet-599.q_hvac", "bacnet-599.t_amb", "bacnet-599.ghi", "bacnet-599.q_int"]
    assert {r["address"] for r in bacnet_device_points(path)} == {None}
    g3 = bacnet_references(g, device_layout(paper_setup).to_dict())  # again: no duplicates
    assert len(bacnet_device_points(g3)) == len(bacnet_device_points(path))
    _drop_bacnet(g, EX.LR101_HC01)
    with pytest.raises(GraphError, match=r"point 'LR101.HC01' \(u:1\) has no BACnet reference"):
        bacnet_points(g, paper_setup)


@pytest.mark.shared
def test_cli_from_the_layout_and_by_discovery(shared_data, paper_setup, tmp_path: Path,
                                              capsys):
    layout = tmp_path / "layout.json"
    layout.write_text(json.dumps(device_layout(paper_setup).to_dict()))
    out1 = tmp_path / "from-layout.ttl"
    assert main(["graph", "bacnet", str(ABOX), "--layout", str(layout), "--out",
                 str(out1)]) == 0
    assert main(["graph", "validate", str(out1)]) == 0
    with thread_device(rc_plant(shared_data), paper_setup) as dev:
        out2 = tmp_path / "discovered.ttl"
        assert main(["graph", "bacnet", str(ABOX), "--address", dev.address, "--out",
                     str(out2)]) == 0
        g1 = rdflib.Graph().parse(out1)
        g2 = rdflib.Graph().parse(out2)
        for p in (EX.LR101_TR21, EX.LR101_CC01, EX.LR101_HC01, EX.LR101_RC01, EX.LR101_RD01):
            assert _refs(g1, p) == _refs(g2, p) and _refs(g2, p)
        # the bacnet plant finds its objects through the graph
        from semantic_mpc.plant.bacnet import make_bacnet_plant
        from semantic_mpc.plant.registry import PlantContext

        pl = make_bacnet_plant({"address": dev.address, "graph": out2}, start=START,
                               end=START + pd.Timedelta(hours=1), dt=300,
                               context=PlantContext(setup=paper_setup))
        with pl:
            pl.reset()
            assert pl.objects["u:3"] == "analog-output,11"
            assert pl.objects["t_zone"] == "analog-input,3"
            # what it reads besides the zone temperature is stored under the graph's IDs
            assert pl.measured_points == {r: f"bacnet-599.{r}"
                                          for r in ("q_hvac", "t_amb", "ghi", "q_int")}
        out3 = tmp_path / "renamed.ttl"  # an engineer's own ID for the HVAC power point
        out3.write_text(out2.read_text().replace('"bacnet-599.q_hvac"', '"AHU1.PWR"'))
        with make_bacnet_plant({"address": dev.address, "graph": out3}, start=START,
                               end=START + pd.Timedelta(hours=1), dt=300,
                               context=PlantContext(setup=paper_setup)) as pl:
            pl.reset()
            assert pl.measured_points["q_hvac"] == "AHU1.PWR"
    capsys.readouterr()
    assert main(["graph", "bacnet", str(ABOX)]) == 1
    assert "give exactly one of --layout" in capsys.readouterr().err
