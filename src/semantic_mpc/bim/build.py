"""Build a building's graph: the IFC graph (:mod:`semantic_mpc.bim.convert`) merged with a spec
(:func:`semantic_mpc.graph.spec.spec_to_graph`, or a Turtle file taken as is).

This lives in ``bim/`` because it needs both the IFC converter and the graph layer's spec
reader; the graph layer itself never imports ``bim``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import rdflib

from semantic_mpc.errors import GraphError
from semantic_mpc.graph.namespaces import bind_prefixes
from semantic_mpc.graph.spec import read_spec, spec_to_graph

__all__ = ["build_graph"]


def build_graph(*, ifc: str | Path | None = None, spec: str | Path | None = None,
                base: str | None = None, zone_name: str | None = None,
                progress: Callable[[int, int], None] | None = None,
                space_boundaries: bool = True) -> rdflib.Graph:
    """Merge the IFC graph (:func:`ifc_to_graph`) and a spec into one graph.

    ``spec`` is a TOML file or a Turtle file (``.ttl``, merged as is). ``base`` is the namespace
    of instance IRIs (IFC nodes and spec nodes). ``space_boundaries=False`` ignores the IFC's
    space boundaries (:func:`~semantic_mpc.bim.convert.ifc_to_graph`). ``zone_name`` replaces the TOML spec's
    ``[zone] name`` (a generated BESTEST IFC's one zone, so that one spec serves every case).
    Raises :class:`ConfigError` for spec errors
    (file and key) and :class:`GraphError` when neither input is given.
    """
    if ifc is None and spec is None:
        raise GraphError("build_graph: give ifc= and/or spec=")
    graph = rdflib.Graph()
    bind_prefixes(graph)
    ifc_graph = None
    ifc_base = base
    if ifc is not None:
        from semantic_mpc.bim.convert import ifc_to_graph  # ifcopenshell: imported on use

        result = ifc_to_graph(Path(ifc), base=base, progress=progress,
                              space_boundaries=space_boundaries)
        ifc_graph = result.graph
        ifc_base = ifc_base or result.base
        graph += ifc_graph
    if spec is not None:
        path = Path(spec)
        if path.suffix.lower() in (".ttl", ".turtle", ".nt"):
            from semantic_mpc.graph.store import parse_rdf

            graph += parse_rdf(path)
        else:
            data = read_spec(path)
            if zone_name is not None:
                data = {**data, "zone": {**data.get("zone", {}), "name": zone_name}}
            graph += spec_to_graph(data, file=str(path), ifc=ifc_graph, base=ifc_base)
    if ifc_base:
        graph.bind("", rdflib.Namespace(ifc_base), override=True)
    return graph
