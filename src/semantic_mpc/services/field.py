"""The MPC service's field outputs: each step's commands written to the building where the
graph says where they go, besides the time-series store.

- **BACnet**: the zone's actuator points carry BACnet references (``semantic-mpc graph
  bacnet``) to objects of a device whose address the graph states (``smpc:bacnetAddress``).
  Each step writes the commands, ``100 u`` % of nominal power, to those objects at
  ``services.bacnet_priority`` (default 8, "manual operator") in one WritePropertyMultiple,
  through the client the ``bacnet`` plant kind uses
  (:class:`~semantic_mpc.field.bacnet_client.BACnetClient`). When the service stops (and when
  the zone's state is reset) the commands are relinquished: null at that priority, so the
  device returns to its own control; a one-off ``semantic-mpc control step`` leaves its
  commands in force (a later step or the services replace or relinquish them).
- **BOPTEST**: the graph holds BOPTEST point references (``smpc:BoptestReference``, the spec's
  ``[boptest]`` table) and the configuration names a server and a running test
  (``services.boptest_url``, ``services.boptest_testid``). Each step posts the commands to
  ``/advance/{testid}`` with the inputs and ``_activate`` flags the ``boptest`` plant kind
  writes (:func:`~semantic_mpc.plant.boptest.command_body`); the test case's answer — the zone
  temperature at the end of the step — is written to the store under the zone's sensor ID, so
  the next step reads it (the paper's architecture: measurements reach the MPC through the
  store).

A write that fails does not fail the step (its commands are in the store): the step's answer
says what was written where and the error (``field``), and the failure is logged with the
object or input that was refused. A step replayed for a retrying client is not written again.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import pandas as pd

from semantic_mpc.errors import GraphError, SemanticMPCError

__all__ = ["BACnetOutput", "BoptestOutput", "field_output"]

log = logging.getLogger(__name__)

_K = 273.15


class BACnetOutput:
    """Commands to the BACnet objects of the zone's actuator points."""

    kind = "bacnet"

    def __init__(self, *, address: str, device_instance: int, objects: list[str],
                 priority: int = 8, local_address: str = "127.0.0.1:0",
                 timeout_s: float = 2.0) -> None:
        self.address = address
        self.device_instance = device_instance
        self.objects = objects
        self.priority = priority
        self.local_address = local_address
        self.timeout_s = timeout_s
        self._client: Any = None
        self.target = f"BACnet device {device_instance} at {address}, priority {priority}"

    def _c(self) -> Any:
        if self._client is None:
            from semantic_mpc.field.bacnet_client import BACnetClient

            self._client = BACnetClient(self.address, local_address=self.local_address,
                                        timeout_s=self.timeout_s)
        return self._client

    def write(self, *, time: pd.Timestamp, u: list[float], dt: float,
              store: Any = None, temp_id: str = "") -> dict[str, Any]:
        values = [(o, 100.0 * min(1.0, max(0.0, float(x))))
                  for o, x in zip(self.objects, u, strict=True)]
        self._c().write_many(values, priority=self.priority)
        return {"objects": self.objects}

    def relinquish(self) -> None:
        if self._client is None:
            return
        self._client.write_many([(o, None) for o in self.objects], priority=self.priority)

    def close(self, *, relinquish: bool = True) -> None:
        if self._client is None:
            return
        try:
            if relinquish:
                self.relinquish()
        except SemanticMPCError as exc:
            log.warning("%s: relinquishing at close failed: %s", self.target, exc)
        finally:
            self._client.close()
            self._client = None


class BoptestOutput:
    """Commands to a running BOPTEST test (one ``/advance`` per step)."""

    kind = "boptest"

    def __init__(self, *, url: str, testid: str, roles: Any, timeout_s: float = 120.0) -> None:
        self.url = url.rstrip("/")
        self.testid = testid
        self.roles = roles
        self.timeout_s = timeout_s
        self.target = f"BOPTEST test {testid} at {self.url}"

    def write(self, *, time: pd.Timestamp, u: list[float], dt: float,
              store: Any = None, temp_id: str = "") -> dict[str, Any]:
        import httpx

        from semantic_mpc.errors import PlantError
        from semantic_mpc.plant.base import Command
        from semantic_mpc.plant.boptest import command_body

        body = command_body(self.roles, Command(u=tuple(float(x) for x in u)))
        try:
            r = httpx.post(f"{self.url}/advance/{self.testid}", json=body,
                           timeout=self.timeout_s)
        except httpx.HTTPError as exc:
            raise PlantError(f"{self.target}: /advance: {exc}") from None
        try:
            doc = r.json()
        except ValueError:
            doc = None
        if r.status_code != 200:
            msg = doc.get("message") if isinstance(doc, dict) else r.text[:200]
            raise PlantError(f"{self.target}: /advance: HTTP {r.status_code}: {msg}")
        y = doc.get("payload", doc) if isinstance(doc, dict) else None
        out: dict[str, Any] = {"inputs": sorted(body)}
        t_k = (y or {}).get(self.roles.zone_temperature) if isinstance(y, dict) else None
        if t_k is not None and math.isfinite(float(t_k)) and store is not None and temp_id:
            t_c = float(t_k) - _K
            store.write(pd.DataFrame({"timeseries_id": [temp_id], "value": [t_c],
                                      "timestamp": [time + pd.Timedelta(seconds=dt)]}))
            out["t_zone_next"] = t_c
        return out

    def close(self, *, relinquish: bool = True) -> None:
        pass


def field_output(graph: Any, setup: Any, settings: Any) -> BACnetOutput | BoptestOutput | None:
    """The zone's field output from the graph (and ``settings``, the configuration's
    ``[services]``), or None when the graph names no field points for its actuators.
    GraphError names what is missing when the graph says some but not enough."""
    from semantic_mpc.graph.store import resolve_zone
    from semantic_mpc.integration.bacnet import bacnet_device_points, bacnet_points

    zone = resolve_zone(graph, setup.zone)
    from rdflib import URIRef

    rows = graph.select("integration-bacnet-points", {"zone": URIRef(str(zone))})
    act_points = {a.point for a in setup.actuators}
    if any(r.get("tsid") is not None and str(r["tsid"]) in act_points for r in rows):
        objects = bacnet_points(graph, setup)  # every actuator, or a GraphError naming one
        insts = {str(r["deviceInstance"]) for r in rows
                 if r.get("tsid") is not None and str(r["tsid"]) in act_points
                 and r.get("deviceInstance") is not None}
        if len(insts) != 1:
            raise GraphError(f"zone {zone}: the actuator points' BACnet references name "
                             f"{len(insts)} devices ({sorted(insts)}); expected one device "
                             "with bacnet:device-instance")
        inst = int(next(iter(insts)))
        addrs = {r["address"] for r in bacnet_device_points(graph)
                 if r["device_instance"] == inst and r["address"] is not None}
        if len(addrs) != 1:
            raise GraphError(f"BACnet device {inst}: the graph states {len(addrs)} addresses "
                             f"(smpc:bacnetAddress {sorted(addrs)}); expected one HOST:PORT")
        return BACnetOutput(address=next(iter(addrs)), device_instance=inst,
                            objects=[objects[f"u:{j}"] for j in range(len(setup.actuators))],
                            priority=int(getattr(settings, "bacnet_priority", 8)),
                            local_address=str(getattr(settings, "bacnet_local_address",
                                                      "127.0.0.1:0")))
    url = getattr(settings, "boptest_url", None)
    testid = getattr(settings, "boptest_testid", None)
    if url and testid:
        from semantic_mpc.integration.boptest import boptest_points, boptest_roles

        points = boptest_points(graph)
        cases = {p.testcase for p in points}
        if not points:
            raise GraphError("services.boptest_url is set but the graph has no BOPTEST point "
                             "references (smpc:BoptestReference; the spec's [boptest] table)")
        if len(cases) > 1:
            raise GraphError(f"the graph's BOPTEST points name {len(cases)} test cases "
                             f"{sorted(cases)}; the services drive one")
        return BoptestOutput(url=url, testid=testid, roles=boptest_roles(points, setup))
    return None
