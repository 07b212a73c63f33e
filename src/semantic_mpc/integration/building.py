"""The building graph of an experiment: load a finished graph, or build it from an IFC (given
or generated BESTEST) and a spec, into a graph store."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["load_building_graph"]


def load_building_graph(store: Any, *, graph: Path | None = None, ifc: Path | None = None,
                        generate: Mapping[str, str] | None = None, spec: Path | None = None,
                        workdir: Path, space_boundaries: bool = True) -> Path | None:
    """Load the building into ``store``; return the IFC file used (None for a given graph).

    ``generate = {"case": "600", "site": "denver"}`` authors the BESTEST IFC into ``workdir``
    (once; an existing file is reused); the spec is then applied to that IFC's one zone
    (``BESTEST_case900`` for Case 900), so the Case 600 spec serves Case 900 as well.
    """
    if graph is not None:
        store.load(graph)
        return None
    from semantic_mpc.bim.build import build_graph

    zone_name = None
    if ifc is None:
        from semantic_mpc.bim import author_bestest
        from semantic_mpc.buildings import bestest_case

        gen = dict(generate or {})
        case, site = gen.get("case", "600"), gen.get("site", "denver")
        ifc = Path(workdir) / f"bestest{case}_{site}.ifc"
        if not ifc.is_file():
            author_bestest(case=case, site=site, path=ifc)
        zone_name = bestest_case(case, site=site).zone_name
    store.load(build_graph(ifc=ifc, spec=spec, zone_name=zone_name,
                           space_boundaries=space_boundaries))
    return ifc
