"""A fleet on Dask distributed: one task per building-controller pair (:func:`run_fleet`).

::

    driver:  fleet file -> one graph store with every building -> setups (batched, one query
             per kind) -> one task per pair ------------------------------+
    workers: run_closed_loop(setup, controller, plant, own DuckDB file / InfluxDB database,
             own run folder with checkpoints) -> RunResult <------------------+
    driver:  fleet.parquet, fleet.md, fleet.json (every pair: done / failed with why / not run)

Without a scheduler address a :class:`distributed.LocalCluster` of ``workers`` single-threaded
worker *processes* starts and stops with the call; with one, the tasks go to that cluster
(its workers must see the output folder: a shared file system). A task whose worker dies is
run again on another worker by the scheduler (up to its ``allowed-failures``; Dask's own
``retries`` for a task that raised), and it resumes from its checkpoint in the run folder: the
closed loop checkpoints every ``checkpoint_every_h`` and a re-run continues after the last
checkpoint, bit for bit (:mod:`semantic_mpc.loop.checkpoint`). A pair that fails for a reason of
its own (a SemanticMPCError: bad input) returns its message and does not stop the others.
"""

from __future__ import annotations

import json
import logging
import time as _time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from semantic_mpc.errors import ConfigError, SemanticMPCError
from semantic_mpc.fleet.config import Fleet, PairSpec
from semantic_mpc.fleet.result import FleetResult, PairResult, summary_json, write_json
from semantic_mpc.loop.closed_loop import RunResult
from semantic_mpc.loop.orchestrate import apply_experiment, setup_key

__all__ = ["FleetResult", "PairResult", "run_fleet", "run_pair", "summary_json", "write_json"]

log = logging.getLogger(__name__)

#: ``f(done, total, pair_name, status)`` after every pair that ends
FleetProgress = Callable[[int, int, str, str], None]


def _safe_meta(job: dict[str, Any]) -> str:
    return str(job["controller"].name)


def run_pair(job: dict[str, Any]) -> RunResult:
    """The Dask task of one pair: the closed loop (in a fresh process for EnergyPlus, which
    runs one simulation per process). A SemanticMPCError becomes a failed result with its
    message; anything else propagates (Dask retries the task)."""
    name = job.pop("pair_name", _safe_meta(job))
    try:
        if job["plant"].kind == "energyplus":
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
                return pool.submit(_closed_loop, job).result()
        return _closed_loop(job)
    except SemanticMPCError as exc:
        return RunResult(status="failed", success=False, message=f"{name}: {exc}",
                         controller=job["controller"].name)


def _closed_loop(job: dict[str, Any]) -> RunResult:
    import dataclasses

    from semantic_mpc.loop.closed_loop import run_closed_loop
    from semantic_mpc.loop.tuning import tune_rbc, with_margins

    if not job.pop("tune", False):
        return run_closed_loop(**job)
    # rbc-tuned: its margin search first, in this task (trials and result in the pair's run
    # folder: a task re-run after its worker died takes the saved result, not a new search)
    c = job["controller"]
    t = tune_rbc(controller=c, setup=job["setup"], plant=job["plant"], start=job["start"],
                 end=job["end"], out=Path(job["out"]), seed=job["seed"],
                 sensor_noise=job["sensor_noise"], warmup=job["warmup"], faults=job["faults"],
                 building=job["building"], data_dir=job["data_dir"])
    if not t.success:
        return RunResult(status="failed", success=False, message=t.message, controller=c.name)
    run = run_closed_loop(**{**job, "controller": with_margins(c, t)})
    if run.kpis is not None:  # the search's record travels with the KPIs, as in `run`
        run.kpis = dataclasses.replace(run.kpis, extra={**run.kpis.extra,
                                                        "tuning": t.to_dict()})
    return run


def prepare_pairs(fleet: Fleet, out: Path) -> tuple[dict[str, dict[str, Any]],
                                                    dict[str, str]]:
    """Every building into the one graph store, the setups batched (one query per kind);
    return (the task input of every runnable pair, the error of every other pair) by pair id."""
    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.integration.batch import (
        PrefetchedStore,
        add_building,
        controller_setups,
    )
    from semantic_mpc.loop.orchestrate import store_url_for

    graph_url, ts_url = fleet.resolve_stores(out)
    if graph_url.startswith("oxigraph:"):
        Path(graph_url[len("oxigraph:"):]).parent.mkdir(parents=True, exist_ok=True)
    errors: dict[str, str] = {p.id: p.error for p in fleet.pairs if p.error is not None}
    zones: dict[str, str] = {}  # building -> zone IRI
    jobs: dict[str, dict[str, Any]] = {}
    data_dir = fleet.path.parent if fleet.path is not None else None
    index = out / "zones.json"  # building -> zone IRI of the buildings in the graph store
    known: dict[str, str] = (json.loads(index.read_text(encoding="utf-8"))
                             if index.is_file() else {})
    with open_graph_store(graph_url) as store:
        if len(store) == 0:
            known = {}
        for b in fleet.buildings:
            if b.experiment is None:
                continue
            if b.name in known:  # a re-run into the same folder (resume): already loaded
                zones[b.name] = known[b.name]
                continue
            src = b.experiment.building
            try:
                zones[b.name] = add_building(
                    store, name=b.name, zone=src.zone, graph=src.graph, ifc=src.ifc,
                    generate=src.generate, spec=src.spec, workdir=out / "ifc")
            except SemanticMPCError as exc:
                for p in fleet.pairs:
                    if p.building == b.name:
                        errors[p.id] = f"{p.name}: {exc}"
        index.write_text(json.dumps({**known, **zones}, indent=2), encoding="utf-8")
        view = PrefetchedStore(store)
        wanted: dict[tuple[str, str | None], list[str]] = {}
        for p in fleet.pairs:
            if p.id in errors or p.building not in zones or p.config is None:
                continue
            wanted.setdefault(setup_key(p.config), []).append(zones[p.building])
        setups: dict[tuple[str, str | None], dict[str, Any]] = {}
        for key, iris in wanted.items():
            setups[key] = controller_setups(store, sorted(set(iris)), capacity_mode=key[0],
                                            solar_input=key[1], prefetched=view,
                                            errors="collect")
    for p in fleet.pairs:
        if p.id in errors or p.building not in zones:
            continue
        exp = fleet.building(p.building).experiment
        assert exp is not None and p.config is not None
        s = setups[setup_key(p.config)][zones[p.building]]
        if isinstance(s, SemanticMPCError):
            errors[p.id] = f"{p.name}: {s}"
            continue
        try:
            s = apply_experiment(s, exp)
        except SemanticMPCError as exc:
            errors[p.id] = f"{p.name}: {fleet.building(p.building).name}: {exc}"
            continue
        c = p.config
        jobs[p.id] = {
            "pair_name": p.name,
            "setup": c.options.apply(s) if c.family == "mpc" else s,
            "controller": c, "plant": exp.plant,
            "timeseries": store_url_for(ts_url, p.id), "start": exp.period.start,
            "end": exp.period.end, "out": out / "runs" / p.id, "seed": exp.seed,
            "sensor_noise": exp.sensor_noise, "data_dir": data_dir, "faults": exp.faults,
            "warmup": exp.period.warmup, "building": exp.building,
            "checkpoint_every": max(1, int(round(fleet.checkpoint_every_h * 3600.0
                                                 / s.dt))),
            "tune": bool(getattr(c.options, "tune", False)),  # rbc-tuned: search, then run
        }
    return jobs, errors


def _client(scheduler: str | None, workers: int, retries: int) -> tuple[Any, Any]:
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except OSError as exc:
            raise ConfigError(f"--scheduler: cannot reach the Dask scheduler at {scheduler!r}: "
                              f"{exc}") from None
    # the scheduler runs in this process: a task may lose its worker this many times
    dask.config.set({"distributed.scheduler.allowed-failures": max(retries, 1),
                     "distributed.worker.daemon": False,  # EnergyPlus pairs spawn a process
                     # the statistical profiler samples every worker thread every 10 ms:
                     # CPU taken from the closed loops for a dashboard page
                     "distributed.worker.profile.enabled": False})
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address="127.0.0.1:0",
                           memory_limit=0, silence_logs=logging.WARNING)
    return Client(cluster), cluster


def run_fleet(
    fleet: Fleet,
    out: str | Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    progress: FleetProgress | None = None,
    on_start: Callable[[str | None, str], None] | None = None,
    report: bool = True,
) -> FleetResult:
    """Run every pair of ``fleet`` as one Dask task each; write the fleet's KPI table.

    Args:
        fleet: the fleet (:func:`~semantic_mpc.fleet.config.load_fleet`).
        out: output folder: ``graph/`` (every building), ``ts/<pair>.duckdb``,
            ``runs/<pair>/`` (checkpoint, trace, KPIs), ``fleet.parquet``, ``fleet.md``,
            ``fleet.json``. Running again into the same folder resumes every pair.
        workers: worker processes of the local cluster (ignored with ``scheduler``).
        scheduler: a Dask scheduler address (``tcp://host:8786``) instead of a local cluster.
        progress: ``f(done, total, pair, status)`` after every pair that ends.
        on_start: ``f(dashboard_link, scheduler_address)`` once the cluster is up.
        report: write ``fleet.md`` and ``fleet.parquet`` (``fleet.json`` is always written).
    """
    from semantic_mpc.fleet.table import write_tables

    t0 = _time.perf_counter()
    if not scheduler and (isinstance(workers, bool) or not isinstance(workers, int)
                          or workers < 1):
        raise ConfigError(f"--workers: expected a positive integer, got {workers!r}")
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    dashboard: str | None = None
    address = scheduler
    interrupted = False
    client = cluster = None
    warm: list[Any] = []
    worker_cpu: float | None = None
    if any(p.error is None for p in fleet.pairs):
        # the cluster first: its workers import the loop while this process builds the graph
        client, cluster = _client(scheduler, workers, fleet.retries)
    try:
        if client is not None:
            dashboard = getattr(client, "dashboard_link", None)
            address = client.scheduler.address
            if on_start is not None:
                on_start(dashboard, str(address))
            # one warm-up task per worker, not waited for (kept referenced until the end)
            warm = [client.submit(_warm_up, key=f"warm-up-{uuid.uuid4().hex[:8]}",
                                  workers=[w], allow_other_workers=False, pure=False)
                    for w in client.scheduler_info().get("workers", {})]
        jobs, errors = prepare_pairs(fleet, out)
        results: dict[str, PairResult] = {}
        for p in fleet.pairs:
            if p.id in errors:
                results[p.id] = PairResult(pair=p.name, building=p.building,
                                           controller=p.controller, id=p.id, status="failed",
                                           message=errors[p.id])
        by_id = {p.id: p for p in fleet.pairs}
        done = len(results)
        total = len(fleet.pairs)
        for pid in results:
            if progress is not None:
                progress(done, total, by_id[pid].name, "failed")
        t_tasks = _time.perf_counter()
        if jobs and client is not None:
            from distributed import as_completed

            token = uuid.uuid4().hex[:8]
            futures = {}
            # one task per pair, the most expensive first (as the experiment runner does)
            for pid, job in sorted(jobs.items(), key=lambda kv: _rank(kv[1])):
                fut = client.submit(run_pair, job, key=f"pair-{pid}-{token}",
                                    retries=fleet.retries, pure=False)
                futures[fut.key] = (pid, fut)
            try:
                for fut in as_completed([f for _, f in futures.values()]):
                    pid, _ = futures[fut.key]
                    p = by_id[pid]
                    results[pid] = _pair_result(p, fut)
                    done += 1
                    if progress is not None:
                        progress(done, total, p.name, results[pid].status)
            except KeyboardInterrupt:
                interrupted = True
                for _, f in futures.values():
                    f.cancel()
            if not interrupted:
                try:  # the CPU the workers got (a shared machine gives less than the wall)
                    cpu = client.run(_cpu_seconds, on_error="return")
                    worker_cpu = float(sum(v for v in cpu.values() if isinstance(v, float)))
                except Exception:  # noqa: BLE001 - a figure for the report only
                    worker_cpu = None
    finally:
        warm.clear()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    tasks_s = _time.perf_counter() - t_tasks
    for p in fleet.pairs:
        if p.id not in results:
            results[p.id] = PairResult(pair=p.name, building=p.building,
                                       controller=p.controller, id=p.id, status="not run",
                                       message=f"{p.name}: not run (the fleet was interrupted)")
    ordered = {by_id[p.id].name: results[p.id] for p in fleet.pairs}
    wall = _time.perf_counter() - t0
    n_done = sum(r.status == "done" for r in ordered.values())
    status = "interrupted" if interrupted else ("done" if n_done == total else "failed")
    res = FleetResult(
        status=status, success=status == "done",
        message=f"{n_done} of {total} pairs done" + "".join(
            f"; {r.message}" for r in ordered.values() if r.status != "done"),
        pairs=ordered, out=out, wall_s=wall, tasks_s=tasks_s,
        workers=None if scheduler else workers, scheduler=str(address) if address else None,
        dashboard=dashboard, worker_cpu_s=worker_cpu)
    write_tables(res, fleet, report=report)
    return res


def _cpu_seconds() -> float:
    """This worker process's CPU time [s] (user + system, with its finished children: the
    processes of EnergyPlus pairs)."""
    import os

    t = os.times()
    return float(t.user + t.system + t.children_user + t.children_system)


def _warm_up() -> None:
    """Import what a pair needs (run on every worker while the driver builds the graph)."""
    import semantic_mpc.control.controller  # noqa: F401
    import semantic_mpc.forecast.service  # noqa: F401
    import semantic_mpc.loop.closed_loop  # noqa: F401
    import semantic_mpc.plant.registry  # noqa: F401


def _rank(job: dict[str, Any]) -> tuple[int, float]:
    rank = {"every_step": 0, "event": 1, "periodic": 2, "event-relative": 3, "never": 4}
    c = job["controller"]
    steps = (job["end"] - job["start"]).total_seconds() / job["setup"].dt
    return (rank.get(getattr(c.options, "si_mode", ""), 5), -steps)


def _pair_result(p: PairSpec, fut: Any) -> PairResult:
    try:
        r: RunResult = fut.result()
    except Exception as exc:  # noqa: BLE001 - a task that raised after its retries, KilledWorker
        why = type(exc).__name__
        msg = (f"{p.name}: its worker died on every try ({why}: {exc})"
               if why == "KilledWorker" else f"{p.name}: {why}: {exc}")
        return PairResult(pair=p.name, building=p.building, controller=p.controller, id=p.id,
                          status="failed", message=msg)
    status = "done" if r.status == "done" and r.success else "failed"
    msg = r.message if r.message.startswith(p.name) else f"{p.name}: {r.message}"
    return PairResult(pair=p.name, building=p.building, controller=p.controller, id=p.id,
                      status=status, message=msg, run=r)
