"""The "MPC-ready" check: SHACL shapes (``graph/shapes/mpc-ready.ttl``) run with pyshacl.

Only the shapes are loaded (no OWL reasoning, no Brick): the shapes spell out the classes they
accept. Each problem names the focus zone, the missing path and a sentence a person
understands, with IRIs shortened to prefixed names.
"""

from __future__ import annotations

import functools
import logging
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import rdflib
from rdflib.namespace import RDF, SH, XSD
from rdflib.term import Literal, Node, URIRef

from semantic_mpc.errors import GraphError
from semantic_mpc.graph.namespaces import BOT, PREFIXES

__all__ = ["Problem", "ValidationReport", "SHAPES_PATH", "load_shapes", "validate_graph"]

log = logging.getLogger(__name__)

SHAPES_PATH = Path(__file__).with_name("shapes") / "mpc-ready.ttl"
_SMPC_ASPECT = URIRef("https://w3id.org/semantic-mpc#aspect")
_IRI = re.compile(r"(?<![<\w])(https?://[^\s,()\"']+|urn:[^\s,()\"']+)")


@dataclass(frozen=True, kw_only=True)
class Problem:
    """One missing or wrong fact: ``focus`` and ``path`` as prefixed names, ``aspect`` 1..5."""

    focus: str
    path: str
    message: str
    value: str = ""
    aspect: int = 0


@dataclass(frozen=True, kw_only=True)
class ValidationReport:
    """Result of :func:`validate_graph`; ``conforms`` is True when the graph is MPC-ready."""

    conforms: bool
    problems: list[Problem] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def status(self) -> str:
        return "ready" if self.conforms else "not-ready"

    @property
    def success(self) -> bool:
        return self.conforms

    @property
    def message(self) -> str:
        if self.conforms:
            return "the graph is MPC-ready"
        return f"{len(self.problems)} problem(s) keep the graph from being MPC-ready"

    def to_dict(self) -> dict[str, object]:
        return {"conforms": self.conforms, "status": self.status, "message": self.message,
                "seconds": self.seconds,
                "problems": [{"focus": p.focus, "path": p.path, "value": p.value,
                              "aspect": p.aspect, "message": p.message} for p in self.problems]}


@functools.lru_cache(maxsize=256)
def _prepared(text: str):  # noqa: ANN202 - rdflib Query
    from rdflib.plugins.sparql import prepareQuery

    return prepareQuery(text)


class _PreparedQueryGraph(rdflib.Graph):
    """A view of a graph (same store, no copy) whose SPARQL strings are parsed once.

    pyshacl sends each constraint's query text once per focus node and validation; parsing
    (pyparsing) was 75 % of the time. Translated queries are immutable, so caching them is safe.
    """

    def query(self, query_object, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN201
        if isinstance(query_object, str):
            query_object = _prepared(query_object)
        return super().query(query_object, *args, **kwargs)


@functools.cache
def load_shapes() -> rdflib.Graph:
    """The MPC-ready shapes graph (parsed once)."""
    return rdflib.Graph().parse(SHAPES_PATH, format="turtle")


def _short(graph: rdflib.Graph, node: Node | None) -> str:
    if node is None:
        return ""
    if isinstance(node, URIRef):
        try:
            prefix, _, local = graph.namespace_manager.compute_qname(str(node), generate=False)
        except (ValueError, KeyError, Exception):  # noqa: BLE001 - rdflib raises several types
            return f"<{node}>"
        return f"{prefix}:{local}"
    return str(node)


_FLOATS = frozenset({XSD.double, XSD.float})
_P, _S = "https://w3id.org/props#", "https://w3id.org/semantic-mpc#"
#: the properties whose values the integration layer reads as numbers (integration/_graph.py,
#: integration/setup.py): a value that is not a finite number literal is refused there, so it
#: is a validation problem here
NUMERIC_PROPERTIES = frozenset(URIRef(x) for x in (
    *(_P + p for p in ("netFloorArea", "netVolume", "area", "thermalTransmittance",
                       "solarHeatGainTransmittance", "layerThickness", "massDensity",
                       "specificHeatCapacity", "thermalConductivity", "refLatitude",
                       "refLongitude", "refElevation")),
    *(_S + p for p in ("arealHeatCapacity", "azimuth", "tilt", "infiltrationAirChangeRate",
                       "layerIndex", "triggerThreshold", "slackPenaltyLower",
                       "slackPenaltyUpper", "backOff", "backOffLower", "backOffUpper",
                       "backOffQuantile", "movePenalty", "pricePerKilowattHour", "startHour", "endHour",
                       "powerLimit")),
    "http://qudt.org/schema/qudt/numericValue",
    "http://www.w3.org/2006/time#numericDuration"))


def _bad_literals(graph: rdflib.Graph) -> list[Problem]:
    """Literals that no consumer can use: ill-typed ones (``"abc"^^xsd:double``) and doubles
    that are not finite (``1e309`` overflows to INF, ``"NaN"``); ``setup`` refuses them too."""
    out = []
    for s, p, o in graph:
        if p in NUMERIC_PROPERTIES and not isinstance(o, Literal):
            out.append(Problem(focus=_short(graph, s), path=_short(graph, p),
                               value=_short(graph, o),
                               message=f"{_short(graph, o)} is not a number literal"))
            continue
        if not isinstance(o, Literal):
            continue
        if p in NUMERIC_PROPERTIES and (o.datatype is None or o.datatype == XSD.string):
            try:
                finite = math.isfinite(float(str(o)))
            except ValueError:
                out.append(Problem(focus=_short(graph, s), path=_short(graph, p),
                                   value=str(o), message=f"literal {str(o)!r} is not a number"))
                continue
            if not finite:
                out.append(Problem(focus=_short(graph, s), path=_short(graph, p), value=str(o),
                                   message=f"literal {str(o)!r} is not a finite number"))
            continue
        if o.datatype is None:
            continue
        if getattr(o, "ill_typed", False):
            out.append(Problem(focus=_short(graph, s), path=_short(graph, p), value=str(o),
                               message=f"literal {str(o)!r} is not a valid "
                                       f"{_short(graph, o.datatype)}"))
        elif o.datatype in _FLOATS:
            try:
                finite = math.isfinite(float(str(o)))
            except ValueError:
                finite = False
            if not finite:
                out.append(Problem(focus=_short(graph, s), path=_short(graph, p), value=str(o),
                                   message=f"literal {str(o)!r} is not a finite number"))
    return out


def _related(graph: rdflib.Graph, zone: URIRef) -> set[Node]:
    """The nodes one zone's controller reads: the zone, what it links to and what links to it
    (elements, points, HVAC, forecasts, controller), and their own links one step further."""
    def spatial(node: Node) -> bool:  # other zones, storeys, buildings, sites
        return node != zone and ((node, RDF.type, BOT.Zone) in graph
                                 or (node, RDF.type, BOT.Space) in graph
                                 or (node, RDF.type, BOT.Storey) in graph
                                 or (node, RDF.type, BOT.Building) in graph)

    first = {n for n in set(graph.objects(zone, None)) | set(graph.subjects(None, zone))
             if not spatial(n)} | {zone}
    second: set[Node] = set()
    for node in first:
        if isinstance(node, URIRef | rdflib.BNode) and node != zone:
            second |= {o for o in graph.objects(node, None)
                       if not isinstance(o, rdflib.Literal) and not spatial(o)}
    return first | second


def _zone_node(graph: rdflib.Graph, zone: str) -> URIRef:
    from semantic_mpc.graph.store import open_graph_store, resolve_zone

    store = open_graph_store("oxigraph::memory:")
    try:
        store.load(graph)
        return resolve_zone(store, zone)
    finally:
        store.close()


def validate_graph(graph: rdflib.Graph | Path | str, *, zone: str | None = None
                   ) -> ValidationReport:
    """Check that every ``bot:Zone`` of ``graph`` holds what the MPC needs (DESIGN §4).

    ``graph`` is an rdflib graph or an RDF file. A graph without any ``bot:Zone`` does not
    conform (one problem says so). With ``zone`` (local name, label or IRI) only what that
    zone's controller needs is checked: problems of other zones (rooms nobody specified) are
    left out. Each problem's message names the focus node's ``rdfs:label`` where it has one.
    """
    import pyshacl

    if not isinstance(graph, rdflib.Graph):
        from semantic_mpc.graph.store import parse_rdf

        graph = parse_rdf(Path(graph))
    start = time.perf_counter()
    for prefix, ns in PREFIXES.items():
        if prefix not in dict(graph.namespaces()):
            graph.bind(prefix, ns, override=False)
    if (None, RDF.type, BOT.Zone) not in graph:
        return ValidationReport(conforms=False, seconds=time.perf_counter() - start, problems=[
            Problem(focus="", path="rdf:type",
                    message="the graph has no zone (nothing is typed bot:Zone)", aspect=1)])
    shapes = load_shapes()
    try:
        view = _PreparedQueryGraph(store=graph.store, identifier=graph.identifier,
                                   namespace_manager=graph.namespace_manager)
        conforms, results, _ = pyshacl.validate(view, shacl_graph=shapes, inference="none",
                                                advanced=True, allow_warnings=True,
                                                inplace=True)
    except Exception as exc:  # pyshacl raises ReportableRuntimeError and friends
        raise GraphError(f"SHACL validation failed to run: {exc}") from None
    keep = _related(graph, _zone_node(graph, zone)) if zone is not None else None
    problems: list[Problem] = [p for p in _bad_literals(graph)
                               if keep is None or any(p.focus == _short(graph, n) for n in keep)]
    for result in results.subjects(RDF.type, SH.ValidationResult):
        focus = results.value(result, SH.focusNode)
        if keep is not None and focus not in keep:
            continue
        path = results.value(result, SH.resultPath)
        value = results.value(result, SH.value)
        constraint = results.value(result, SH.sourceConstraint)
        message = str(results.value(result, SH.resultMessage) or "")
        message = _IRI.sub(lambda m: _short(graph, URIRef(m.group(1))), message)
        label = graph.value(focus, rdflib.RDFS.label) if focus is not None else None
        if label is not None:
            message = f"{message} [{label}]"
        aspect = shapes.value(constraint, _SMPC_ASPECT) if constraint is not None else None
        problems.append(Problem(focus=_short(graph, focus), path=_short(graph, path),
                                value=_short(graph, value), message=message,
                                aspect=int(aspect) if aspect is not None else 0))
    problems.sort(key=lambda p: (p.focus, p.aspect, p.message))
    seconds = time.perf_counter() - start
    log.info("SHACL validation: %d problem(s) in %.3f s", len(problems), seconds)
    return ValidationReport(conforms=bool(conforms) and not problems, problems=problems,
                            seconds=seconds)
