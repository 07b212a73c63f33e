"""Which BACnet object is which point of the zone: read from the graph's BACnet references.

The integration layer ties the references (``integration-bacnet-points.rq``) to the controller
setup by the points' timeseries IDs: the zone temperature sensor and each actuator, in the
setup's actuator order. The result maps a role (``t_zone``, ``u:0`` .. ``u:3``) to the object
identifier (``"analog-output,8"``), what the ``bacnet`` plant writes and reads.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from semantic_mpc.errors import GraphError

__all__ = ["bacnet_device_points", "bacnet_point_ids", "bacnet_points"]


def _store(graph: Any) -> Any:
    if isinstance(graph, str | Path) or not hasattr(graph, "select"):
        from semantic_mpc.graph.store import OxigraphStore

        store = OxigraphStore()
        store.load(graph if not isinstance(graph, str) else Path(graph))
        return store
    return graph


def bacnet_device_points(graph: Any) -> list[dict[str, Any]]:
    """Every point standing for an object of a BACnet device: rows with ``device_instance``
    (int), ``object_identifier``, ``tsid`` (None without a timeseries ID) and ``address``
    (the device's ``smpc:bacnetAddress``, None when the graph states none)."""
    out = []
    for r in _store(graph).select("integration-bacnet-device-points"):
        try:
            inst = int(str(r["deviceInstance"]))
        except ValueError:
            raise GraphError(f"BACnet device: bacnet:device-instance {r['deviceInstance']!s} "
                             "is not an integer") from None
        out.append({"device_instance": inst, "object_identifier": str(r["objectId"]),
                    "tsid": None if r.get("tsid") is None else str(r["tsid"]),
                    "address": None if r.get("address") is None else str(r["address"])})
    return out


def bacnet_point_ids(graph: Any) -> dict[int, dict[str, str]]:
    """Device instance -> object identifier -> the timeseries ID of the point standing for
    it (objects whose point has none are left out)."""
    out: dict[int, dict[str, str]] = {}
    for r in bacnet_device_points(graph):
        if r["tsid"] is not None:
            out.setdefault(r["device_instance"], {})[r["object_identifier"]] = r["tsid"]
    return out


def bacnet_points(graph: Any, setup: Any) -> dict[str, str]:
    """Role -> BACnet object identifier for ``setup``'s zone, from ``graph`` (a GraphStore,
    an rdflib graph or a Turtle file). GraphError names the point without a reference, or
    two references that disagree."""
    from rdflib import URIRef

    from semantic_mpc.graph.store import resolve_zone

    store = _store(graph)
    zone = resolve_zone(store, setup.zone)
    rows = store.select("integration-bacnet-points", {"zone": URIRef(str(zone))})
    by_tsid: dict[str, set[str]] = {}
    for r in rows:
        if r.get("tsid") is None:
            continue
        by_tsid.setdefault(str(r["tsid"]), set()).add(str(r["objectId"]))
    wanted = {"t_zone": setup.sensors.get("temperature")}
    for j, a in enumerate(setup.actuators):
        wanted[f"u:{j}"] = a.point
    out: dict[str, str] = {}
    for role, tsid in wanted.items():
        ids = by_tsid.get(str(tsid), set()) if tsid is not None else set()
        if not ids:
            raise GraphError(f"zone {zone}: point {tsid!r} ({role}) has no BACnet reference "
                             "(ref:hasExternalReference [ a ref:BACnetReference ; "
                             "bacnet:object-identifier ... ]); run 'semantic-mpc graph bacnet'")
        if len(ids) > 1:
            raise GraphError(f"zone {zone}: point {tsid!r} ({role}) has {len(ids)} BACnet "
                             f"references {sorted(ids)}; expected one")
        out[role] = next(iter(ids))
    return out
