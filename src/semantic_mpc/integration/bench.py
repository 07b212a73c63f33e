"""Benchmark: ``controller_setup`` for one zone of a 10,000-zone graph in embedded Oxigraph.

``run()`` replicates the paper's A-box (examples/paper-abox.ttl, ~200 triples: zone, 7
elements, 4 HVAC components, 8 points, 3 forecasts, 2 controller nodes) 10,000 times under
distinct IRIs, bulk-loads the N-Triples into an in-memory Oxigraph store, and times
``controller_setup`` for random zones given by full IRI string (the way users call it, which
includes resolving the zone). Every answer is checked against the paper's values; a wrong
answer raises :class:`~semantic_mpc.errors.GraphError`. Target: p50 <= 50 ms.
"""

from __future__ import annotations

import os
import random
import re
import statistics
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

from semantic_mpc.errors import GraphError

if TYPE_CHECKING:
    from semantic_mpc.control.setup import ControllerSetup

__all__ = ["make_building_ntriples", "make_graph_ntriples", "run", "run_batch", "run_building"]

_ROOT = Path(__file__).resolve().parents[3]
_ABOX = _ROOT / "examples" / "paper-abox.ttl"
_NS = "https://w3id.org/semantic-mpc/example/paper#"
_BENCH_NS = "https://w3id.org/semantic-mpc/bench/b{}#"


def make_graph_ntriples(zones: int, *, abox: Path = _ABOX) -> str:
    """N-Triples of ``zones`` copies of the A-box (copy i under ``.../bench/b{i}#``)."""
    import rdflib

    g = rdflib.Graph()
    g.parse(abox, format="turtle")
    template = g.serialize(format="nt", encoding="utf-8").decode()
    bnodes = re.compile(r"_:(\w+)")
    template = template.replace(_NS, "\x00NS\x00")
    parts = []
    for i in range(zones):
        ns = _BENCH_NS.format(i)
        suffix = f"z{i}"

        def relabel(m: re.Match[str], suffix: str = suffix) -> str:
            return f"_:{m.group(1)}{suffix}"

        parts.append(bnodes.sub(relabel, template.replace("\x00NS\x00", ns)))
    return "".join(parts)


def _check(setup: ControllerSetup, zone: str) -> None:
    """Raise :class:`GraphError` naming the zone and the field when ``setup`` is not the
    paper's answer (explicit checks: ``assert`` would vanish under ``python -O``)."""
    s = setup
    checks = [
        ("zone", s.zone == zone, s.zone),
        ("theta0.alpha", s.theta0.alpha == 4.2, s.theta0.alpha),
        ("theta0.r_w", abs(s.theta0.r_w - 1 / 58.68) < 1e-12, s.theta0.r_w),
        ("theta0.c_z", abs(s.theta0.c_z - 6600297.6) < 1e-6, s.theta0.c_z),
        ("actuators.q_max", [a.q_max for a in s.actuators] == [-1814.0, 1477.0, 261.0, 2787.0],
         [a.q_max for a in s.actuators]),
        ("sensors.temperature", s.sensors.get("temperature") == "LR101.TR21",
         s.sensors.get("temperature")),
        ("horizons", (s.prediction_horizon, s.trigger_horizon, s.identification_horizon)
         == (28800.0, 86400.0, 604800.0),
         (s.prediction_horizon, s.trigger_horizon, s.identification_horizon)),
    ]
    for name, ok, got in checks:
        if not ok:
            raise GraphError(f"bench setup: zone {zone}: wrong {name} {got!r}")


def run(*, zones: int = 10_000, repeats: int = 40, seed: int = 1) -> dict[str, object]:
    """Time ``controller_setup`` [s] on a ``zones``-zone graph; checks every answer."""
    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.integration.setup import controller_setup

    t0 = time.perf_counter()
    text = make_graph_ntriples(zones)
    gen_s = time.perf_counter() - t0
    store = open_graph_store("oxigraph::memory:")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "zones.nt"
        path.write_text(text, encoding="utf-8")
        del text
        t0 = time.perf_counter()
        store.load(path)
        load_s = time.perf_counter() - t0
    triples = len(store)
    rng = random.Random(seed)
    times: list[float] = []
    try:
        controller_setup(store, _BENCH_NS.format(0) + "BESTEST_case600")  # warm-up
        for _ in range(repeats):
            zone = _BENCH_NS.format(rng.randrange(zones)) + "BESTEST_case600"
            t = time.perf_counter()
            s = controller_setup(store, zone)
            times.append(time.perf_counter() - t)
            _check(s, zone)
    finally:
        store.close()
    times.sort()
    p50 = statistics.median(times)
    return {"zones": zones, "triples": triples, "generate_s": gen_s, "load_s": load_s,
            "repeats": repeats, "p50_s": p50, "p95_s": times[max(0, int(0.95 * len(times)) - 1)],
            "max_s": times[-1], "target_p50_s": 0.05, "ok": p50 <= 0.05}


def run_batch(*, buildings: int = 1000, sample: int = 20, seed: int = 1) -> dict[str, object]:
    """``semantic-mpc bench setup-batch``: the setup of every zone of a ``buildings``-building
    portfolio in one on-disk Oxigraph store, batched
    (:func:`~semantic_mpc.integration.batch.controller_setups`: one query per kind).

    Every setup is checked against the paper's values, and ``sample`` random zones against
    the one-by-one :func:`~semantic_mpc.integration.setup.controller_setup` (field for field).
    Times [s]: ``load_s`` (bulk load), ``setup_s`` (all setups, the queries included; the
    target, <= 10 s, is on this figure) and ``setup_cpu_s`` (this process's CPU time for the
    same: on a shared machine the wall time also counts the waits for a core; the load
    average before the run is reported), ``one_by_one_s_per_zone`` (the sample's mean).
    """
    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.integration.batch import PrefetchedStore, controller_setups
    from semantic_mpc.integration.setup import controller_setup

    zones = [_BENCH_NS.format(i) + "BESTEST_case600" for i in range(buildings)]
    with tempfile.TemporaryDirectory(prefix="smpc-bench-batch-") as tmp:
        path = Path(tmp) / "portfolio.nt"
        path.write_text(make_graph_ntriples(buildings), encoding="utf-8")
        with open_graph_store(f"oxigraph:{Path(tmp) / 'graph'}") as store:
            t0 = time.perf_counter()
            store.load(path)
            load_s = time.perf_counter() - t0
            triples = len(store)
            view = PrefetchedStore(store)
            load_avg = os.getloadavg()[0]
            t0, c0 = time.perf_counter(), time.process_time()
            setups = controller_setups(store, zones, prefetched=view)
            setup_s = time.perf_counter() - t0
            setup_cpu_s = time.process_time() - c0
            for zone in zones:
                _check(setups[zone], zone)  # type: ignore[arg-type]
            rng = random.Random(seed)
            picked = rng.sample(zones, min(sample, len(zones)))
            t0 = time.perf_counter()
            for zone in picked:
                if controller_setup(store, zone) != setups[zone]:
                    raise GraphError(f"bench setup-batch: zone {zone}: the batched setup "
                                     "differs from controller_setup's")
            single_s = (time.perf_counter() - t0) / max(len(picked), 1)
    return {"buildings": buildings, "zones": len(setups), "triples": triples,
            "load_s": load_s, "setup_s": setup_s, "setup_cpu_s": setup_cpu_s,
            "load_average_1min": load_avg, "cpus": os.cpu_count(), "queries": view.queries,
            "one_by_one_s_per_zone": single_s,
            "one_by_one_estimate_s": single_s * buildings,
            "target_setup_s": 10.0, "ok": setup_s <= 10.0}


#: the interior wall between neighbouring zones of :func:`make_building_ntriples`: stated U
#: [W/m2K] (with R_si + R_se = 0.17 m2K/W, like an IFC's), area [m2], areal capacity [J/m2K]
ROW_WALL = {"u": 1.5, "area": 16.2, "kappa": 30000.0}


def make_building_ntriples(zones: int) -> str:
    """N-Triples of one building with ``zones`` copies of the paper's zone in a row: copy i's
    storey in copy 0's building (on copy 0's site), an interior wall (:data:`ROW_WALL`, ``props:isExternal
    false``) between copies i and i+1, and ``bot:adjacentZone`` between them."""
    text = make_graph_ntriples(zones)
    building = f"<{_BENCH_NS.format(0)}Building>"
    for i in range(1, zones):
        text = text.replace(f"<{_BENCH_NS.format(i)}Building>", building)
    # one site (copy 0's, with its forecasts) holds the one building
    has_building = "<https://w3id.org/bot#hasBuilding>"
    text = "".join(line for line in text.splitlines(keepends=True)
                   if has_building not in line or line.startswith(f"<{_BENCH_NS.format(0)}"))
    ns = "https://w3id.org/semantic-mpc/bench/row#"
    dbl = "<http://www.w3.org/2001/XMLSchema#double>"
    bot, props = "https://w3id.org/bot#", "https://w3id.org/props#"
    lines = []
    for i in range(zones - 1):
        wall = f"<{ns}Wall_{i}_{i + 1}>"
        a, b = (f"<{_BENCH_NS.format(j)}BESTEST_case600>" for j in (i, i + 1))
        lines += [
            f"{wall} <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <{bot}Element> .",
            f"{wall} <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> "
            "<https://pi.pauwel.be/voc/buildingelement#Wall> .",
            f'{wall} <http://www.w3.org/2000/01/rdf-schema#label> "Wall_{i}_{i + 1}" .',
            f'{wall} <{props}isExternal> "false"^^<http://www.w3.org/2001/XMLSchema#boolean> .',
            f'{wall} <{props}area> "{ROW_WALL["area"]!r}"^^{dbl} .',
            f'{wall} <{props}thermalTransmittance> "{ROW_WALL["u"]!r}"^^{dbl} .',
            f'{wall} <https://w3id.org/semantic-mpc#arealHeatCapacity> '
            f'"{ROW_WALL["kappa"]!r}"^^{dbl} .',
            f"{a} <{bot}adjacentElement> {wall} .", f"{b} <{bot}adjacentElement> {wall} .",
            f"{a} <{bot}adjacentZone> {b} .",
        ]
    return text + "\n".join(lines) + "\n"


def _check_building(b: object, zones: int) -> None:
    """Raise :class:`GraphError` when a building setup of :func:`make_building_ntriples` is
    wrong: every zone the paper's (θ0's R_w without the interior walls), ``zones - 1``
    couplings of ``U_int * A`` between neighbours."""
    from semantic_mpc.integration.materials import SURFACE_RESISTANCE
    from semantic_mpc.integration.multizone import R_SI_HORIZONTAL

    setup = b  # BuildingSetup
    got = len(setup.zones)  # type: ignore[attr-defined]
    if got != zones:
        raise GraphError(f"bench setup --zones: {got} zones set up, expected {zones}")
    for i, z in enumerate(setup.zones):  # type: ignore[attr-defined]
        if abs(z.theta0.r_w - 1 / 58.68) > 1e-12 or z.theta0.alpha != 4.2:
            raise GraphError(f"bench setup --zones: zone {i}: theta0 {z.theta0} is not the "
                             "paper's (the interior walls must not count as exterior)")
    u_int = 1.0 / (1.0 / ROW_WALL["u"] - SURFACE_RESISTANCE + 2 * R_SI_HORIZONTAL)
    want = u_int * ROW_WALL["area"]
    h = setup.coupling_matrix()  # type: ignore[attr-defined]
    copy = [int(re.search(r"/b(\d+)#", z.zone).group(1))  # type: ignore[union-attr]
            for z in setup.zones]  # type: ignore[attr-defined]
    for i in range(zones):
        for j in range(zones):
            expected = want if abs(copy[i] - copy[j]) == 1 else 0.0
            if abs(h[i, j] - expected) > 1e-9:
                raise GraphError(f"bench setup --zones: coupling {i}-{j} is {h[i, j]!r} W/K, "
                                 f"expected {expected!r}")


def run_building(*, zones: list[int] | tuple[int, ...] = (1, 2, 4, 8, 16, 32),
                 repeats: int = 5) -> dict[str, object]:
    """``semantic-mpc bench setup --zones 1,2,4,...``: :func:`building_setup` of a building
    with N zones (:func:`make_building_ntriples`) per N, from a loaded in-memory Oxigraph
    store (every zone's setup, the couplings and the power limit: the batched queries
    included). Times [s] are the median (p50) and the maximum of ``repeats`` runs; every
    result is checked (:func:`_check_building`)."""
    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.integration.multizone import building_setup

    rows = []
    for n in zones:
        if not (isinstance(n, int) and n >= 1):
            raise GraphError(f"bench setup --zones: expected zone counts >= 1, got {n!r}")
        with open_graph_store("oxigraph::memory:") as store, \
                tempfile.TemporaryDirectory(prefix="smpc-bench-building-") as tmp:
            path = Path(tmp) / "building.nt"
            path.write_text(make_building_ntriples(n), encoding="utf-8")
            t0 = time.perf_counter()
            store.load(path)
            load_s = time.perf_counter() - t0
            times = []
            setup = None
            for _ in range(repeats):
                t0 = time.perf_counter()
                setup = building_setup(store)
                times.append(time.perf_counter() - t0)
            _check_building(setup, n)
            rows.append({"zones": n, "triples": len(store), "load_s": load_s,
                         "p50_s": statistics.median(times), "max_s": max(times),
                         "per_zone_ms": 1e3 * statistics.median(times) / n,
                         "couplings": len(setup.couplings),  # type: ignore[union-attr]
                         "queries": setup.breakdown["queries"]})  # type: ignore[union-attr]
    return {"benchmark": "building_setup", "repeats": repeats,
            "load_average_1min": os.getloadavg()[0], "results": rows}
