"""The BACnet references of a served device's points, added to the graph (Brick's model).

For every object of the device (from its layout, or discovered: Who-Is, then the object list
and names) the point it stands for gets::

    <point> ref:hasExternalReference [ a ref:BACnetReference ;
        rdfs:label "BACnet analog-input,3 of device 599" ;
        bacnet:object-identifier "analog-input,3" ; bacnet:object-type "analog-input" ;
        bacnet:object-name "LR101.TR21" ; bacnet:description "..." ;
        bacnet:objectOf <device> ] .
    <device> a bacnet:BACnetDevice ; bacnet:device-instance 599 ; smpc:bacnetAddress "..." .

A graph point is matched by its timeseries ID (the object's name, as the device names its
objects). Objects no graph point stands for (``advance``, ``time``, weather, powers) become
``brick:Point`` nodes of their own under the device, as BOPTEST's ``bacnet.ttl`` has them,
each with a timeseries reference ``bacnet-<instance>.<object name>`` (where the loop stores
what it reads from the object).
``smpc:bacnetAddress`` is the project's own term (BACnet's ontology has no address property).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import rdflib
from rdflib import BNode, Literal, Namespace, URIRef
from rdflib.namespace import RDF, RDFS, XSD

from semantic_mpc.graph.namespaces import BRICK, INST, REF, SMPC, bind_prefixes

__all__ = ["BACNET", "bacnet_references", "discover_layout"]

BACNET = Namespace("http://data.ashrae.org/bacnet/2020#")


def discover_layout(address: str, *, device_instance: int | None = None,
                    timeout_s: float = 2.0) -> dict[str, Any]:
    """The layout of the device at ``address`` found as a commissioning engineer would:
    Who-Is, then the object list with names, units and descriptions."""
    from semantic_mpc.errors import PlantError
    from semantic_mpc.field.bacnet_client import BACnetClient

    with BACnetClient(address, timeout_s=timeout_s) as c:
        found = c.who_is(device_instance, device_instance)
        if device_instance is None:
            if len(found) != 1:
                raise PlantError(f"Who-Is to {address}: expected one device, got {found}")
            device_instance = found[0]
        elif device_instance not in found:
            raise PlantError(f"Who-Is to {address}: device {device_instance} did not answer "
                             f"(got {found})")
        objs = c.objects(device_instance)
    return {"device_instance": device_instance, "device_name": "",
            "objects": [{"object_identifier": o.identifier, "object_name": o.name,
                         "units": o.units, "description": o.description, "point": None}
                        for o in objs]}


def _ts_points(g: rdflib.Graph) -> dict[str, set[URIRef]]:
    out: dict[str, set[URIRef]] = {}
    for point, ref in g.subject_objects(REF.hasExternalReference):
        for tsid in g.objects(ref, REF.hasTimeseriesId):
            out.setdefault(str(tsid), set()).add(point)  # type: ignore[arg-type]
    for point, tsid in g.subject_objects(BRICK.hasTimeseriesID):
        out.setdefault(str(tsid), set()).add(point)  # type: ignore[arg-type]
    return out


def bacnet_references(graph: Path | str | rdflib.Graph, layout: dict[str, Any], *,
                      address: str | None = None) -> rdflib.Graph:
    """``graph`` with the BACnet references of every object of ``layout`` added (a copy when
    ``graph`` is a file; in place for an rdflib graph)."""
    from semantic_mpc.errors import GraphError
    from semantic_mpc.graph.store import parse_rdf

    g = graph if isinstance(graph, rdflib.Graph) else parse_rdf(Path(graph))
    bind_prefixes(g)
    g.bind("bacnet", BACNET)
    try:
        inst = int(layout["device_instance"])
        objects = list(layout["objects"])
    except (KeyError, TypeError, ValueError) as exc:
        raise GraphError(f"BACnet layout: expected device_instance and objects ({exc})") from None
    device = INST[f"bacnet-device-{inst}"]
    g.add((device, RDF.type, BACNET.BACnetDevice))
    g.add((device, BACNET["device-instance"], Literal(inst, datatype=XSD.nonNegativeInteger)))
    if layout.get("device_name"):
        g.add((device, RDFS.label, Literal(str(layout["device_name"]))))
    if address:
        g.add((device, SMPC.bacnetAddress, Literal(address)))
    points = _ts_points(g)
    for o in objects:
        ident = str(o["object_identifier"])
        name = str(o.get("object_name") or "")
        key = o.get("point") or name
        targets = points.get(str(key), set())
        if not targets:
            safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name or ident)
            p = INST[f"bacnet-device-{inst}/{safe}"]
            g.add((p, RDF.type, BRICK.Point))
            g.add((p, RDFS.label, Literal(name or ident)))
            if not any((r, RDF.type, REF.TimeseriesReference) in g
                       for r in g.objects(p, REF.hasExternalReference)):
                # where the loop stores what it reads from this object
                ts = BNode()
                g.add((p, REF.hasExternalReference, ts))
                g.add((ts, RDF.type, REF.TimeseriesReference))
                g.add((ts, REF.hasTimeseriesId, Literal(f"bacnet-{inst}.{safe}")))
            targets = {p}
        for point in targets:
            for old in list(g.objects(point, REF.hasExternalReference)):
                if (old, BACNET["object-identifier"], None) in g:  # replace an older one
                    g.remove((point, REF.hasExternalReference, old))
                    g.remove((old, None, None))
            ref = BNode()
            g.add((point, REF.hasExternalReference, ref))
            g.add((ref, RDF.type, REF.BACnetReference))
            g.add((ref, RDFS.label, Literal(f"BACnet {ident} of device {inst}")))
            g.add((ref, BACNET["object-identifier"], Literal(ident)))
            g.add((ref, BACNET["object-type"], Literal(ident.split(",")[0])))
            if name:
                g.add((ref, BACNET["object-name"], Literal(name)))
            if o.get("description"):
                g.add((ref, BACNET.description, Literal(str(o["description"]))))
            g.add((ref, BACNET.objectOf, device))
    return g
