"""Fixtures of the integration tests: the paper A-box in both graph-store backends.

The SPARQL endpoint is the graph layer's real rdflib-endpoint server on loopback
(``tests/graph/conftest.py``), reused here.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from semantic_mpc.graph.store import GraphStore, open_graph_store
from tests.graph.conftest import sparql_server  # noqa: F401  (re-exported fixture)

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
PAPER_ABOX = EXAMPLES / "paper-abox.ttl"


@pytest.fixture(params=["oxigraph", "sparql-endpoint"])
def any_store(request: pytest.FixtureRequest) -> Iterator[GraphStore]:
    """An empty store of each backend."""
    if request.param == "oxigraph":
        store = open_graph_store("oxigraph::memory:")
    else:
        store = open_graph_store(request.getfixturevalue("sparql_server"))
        store.update("DELETE WHERE { ?s ?p ?o }")
    yield store
    if request.param == "sparql-endpoint":
        store.update("DELETE WHERE { ?s ?p ?o }")
    store.close()


@pytest.fixture
def abox(any_store: GraphStore) -> GraphStore:
    """The paper's A-box loaded into each backend."""
    any_store.load(PAPER_ABOX)
    return any_store


@pytest.fixture
def abox_ox() -> Iterator[GraphStore]:
    """The paper's A-box in an in-memory Oxigraph store (for tests that edit the graph)."""
    store = open_graph_store("oxigraph::memory:")
    store.load(PAPER_ABOX)
    yield store
    store.close()


@pytest.fixture(scope="session")
def fzk_ifc_graph(shared_data: Path):  # noqa: ANN201 -- rdflib.Graph
    """AC20-FZK-Haus converted once for the session (the tests copy it before they add to it)."""
    from semantic_mpc.bim.convert import ifc_to_graph

    return ifc_to_graph(shared_data / "ifc" / "AC20-FZK-Haus.ifc").graph


@pytest.fixture(scope="session")
def sb55_ifc_graph(shared_data: Path):  # noqa: ANN201 -- rdflib.Graph
    """AC20-FZK-Haus_with_SB55 converted once for the session."""
    from semantic_mpc.bim.convert import ifc_to_graph

    return ifc_to_graph(shared_data / "ifc" / "AC20-FZK-Haus_with_SB55.ifc").graph
