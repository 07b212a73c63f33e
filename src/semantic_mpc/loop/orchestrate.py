"""An experiment end to end: the graph into its store, one setup per (capacity, solar) mode
from the integration layer, the controllers in parallel processes
(:class:`~concurrent.futures.ProcessPoolExecutor`, the most expensive runs first; with one
worker, one after the other in this process), the comparison, ``kpis.json`` / ``kpis.md`` and
the report.

The time-series store is per controller (same IDs, separate databases: :func:`store_url_for`).

``[building] zones = "all"`` (or a list of labels) runs the building loop instead
(:func:`~semantic_mpc.loop.building_loop.run_building_loop`): one
:class:`~semantic_mpc.control.building.BuildingSetup` per (capacity, solar) mode from
:func:`semantic_mpc.integration.multizone.building_setup`, every controller over all zones;
``kpis.json`` / ``kpis.md`` / the report hold the building totals, a row per zone against the
multi-zone ``rbc-setback`` and the values the plant generator assumed.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import ConfigError, SemanticMPCError
from semantic_mpc.loop.closed_loop import ProgressCallback, RunResult, run_closed_loop
from semantic_mpc.loop.experiment import ControllerConfig, Experiment
from semantic_mpc.loop.kpi import KPIs
from semantic_mpc.loop.tuning import TuningResult, with_margins

__all__ = [
    "ExperimentResult",
    "apply_experiment",
    "comparison",
    "oracle_names",
    "prepare_setups",
    "run_experiment",
    "setup_key",
    "store_url_for",
    "tuning_markdown",
]

log = logging.getLogger(__name__)


@dataclass(kw_only=True)
class ExperimentResult:
    """All runs of an experiment, their comparison and the report."""

    status: str
    success: bool
    message: str
    runs: dict[str, RunResult]
    summary: dict[str, Any]
    out: Path
    wall_s: float
    report_path: Path | None = None
    kpi_json: Path | None = None
    kpi_markdown: str = ""
    #: the currency of the costs (the graph tariff's, else EUR: :func:`tariff_currency`)
    currency: str = "EUR"


def store_url_for(url: str, controller: str) -> str:
    """Per-controller store: ``duckdb:DIR`` -> ``duckdb:DIR/NAME.duckdb``; InfluxDB database
    ``DB`` -> ``DB_NAME``; ``duckdb::memory:`` stays in memory."""
    from semantic_mpc.config import parse_timeseries_url

    safe = "".join(c if c.isalnum() else "_" for c in controller)
    p = parse_timeseries_url(url)
    if p.kind == "duckdb":
        if p.location == ":memory:":
            return url
        loc = Path(p.location)
        if loc.suffix == ".duckdb":
            return f"duckdb:{loc.with_name(f'{loc.stem}_{safe}.duckdb')}"
        return f"duckdb:{loc / f'{safe}.duckdb'}"
    head, _, db = url.rpartition("/")
    return f"{head}/{db}_{safe}"


def prepare_setups(exp: Experiment, out: Path) -> dict[tuple[str, str | None], Any]:
    """Build (or load) the graph in its store and derive one setup per (capacity, solar) mode
    (solar None = the graph's): a :class:`ControllerSetup`, or a
    :class:`~semantic_mpc.control.building.BuildingSetup` when the experiment names
    ``[building] zones``."""
    from semantic_mpc.graph.store import open_graph_store
    from semantic_mpc.integration.building import load_building_graph

    stores = exp.stores.resolve(out)
    url = stores.graph
    if url.startswith("oxigraph:") and url[len("oxigraph:"):] != ":memory:":
        Path(url[len("oxigraph:"):]).parent.mkdir(parents=True, exist_ok=True)
    b = exp.building
    with open_graph_store(url) as store:
        load_building_graph(store, graph=b.graph, ifc=b.ifc, generate=b.generate, spec=b.spec,
                            workdir=out, space_boundaries=b.space_boundaries)
        if exp.building.multizone:
            return _building_setups(exp, store)
        return _setups(exp, store)


def setup_key(c: ControllerConfig) -> tuple[str, str | None]:
    """The (capacity mode, solar input) a controller's setup is built with (None: the graph's
    solar input); controllers with the same key share one setup."""
    if c.family == "mpc":
        return (c.options.capacity_mode, c.options.solar_input)
    return ("effective", None)  # RBCs use only actuators, comfort, dt: any mode serves


def apply_experiment(s: ControllerSetup, exp: Experiment) -> ControllerSetup:
    """A graph setup with the experiment's forecast sources, horizon overrides and step."""
    if exp.forecasts:
        s = dataclasses.replace(s, forecasts={**s.forecasts, **exp.forecasts})
    if exp.overrides:
        s = dataclasses.replace(s, **exp.overrides)  # type: ignore[arg-type]
    if not math.isclose(s.dt, exp.period.dt):
        if not exp.period.override_dt:
            raise ConfigError(f"period.dt: {exp.period.dt} s differs from the graph's step "
                              f"{s.dt} s for zone {exp.building.zone!r}; set "
                              "period.override_dt = true to use the experiment's")
        s = dataclasses.replace(s, dt=exp.period.dt)
    return s


def _setups(exp: Experiment, store: Any) -> dict[tuple[str, str | None], ControllerSetup]:
    from semantic_mpc.integration.setup import controller_setup

    setups: dict[tuple[str, str | None], ControllerSetup] = {}
    for c in exp.controllers:
        key = setup_key(c)
        if key not in setups:
            setups[key] = apply_experiment(
                controller_setup(store, exp.building.zone, capacity_mode=key[0],
                                 solar_input=key[1]), exp)
    return setups


def _building_setups(exp: Experiment, store: Any) -> dict[tuple[str, str | None], Any]:
    """One BuildingSetup per (capacity, solar) mode; a zone the graph does not have is a
    ConfigError naming it, the experiment file and the zones there are."""
    from semantic_mpc.graph.store import list_zones
    from semantic_mpc.integration.multizone import building_setup

    where = f"{exp.path or 'experiment'}: building.zones"
    wanted = exp.building.zone_selection
    if wanted is not None:
        known = list_zones(store)
        names = {str(z.get(k)) for z in known for k in ("iri", "label", "ifc_name")
                 if z.get(k) is not None}
        names |= {str(z["iri"]).rsplit("/", 1)[-1].rsplit("#", 1)[-1] for z in known}
        for w in wanted:
            if w not in names:
                raise ConfigError(f"{where}: zone {w!r} is not a zone of the graph; its zones "
                                  f"are {', '.join(repr(str(z.get('label'))) for z in known)}")
    setups: dict[tuple[str, str | None], Any] = {}
    for c in exp.controllers:
        key = setup_key(c)
        if key in setups:
            continue
        try:
            b = building_setup(store, zones=wanted, capacity_mode=key[0], solar_input=key[1])
        except SemanticMPCError as exc:
            raise ConfigError(f"{where}: {exc}") from exc
        setups[key] = dataclasses.replace(
            b, zones=tuple(apply_experiment(z, exp) for z in b.zones))
    return setups


def check_fault_zones(exp: Experiment, setups: dict[tuple[str, str | None], Any]) -> None:
    """A ``[[faults]]`` ``zone`` must name the run's zone (single-zone) or one of the
    building's zones: ConfigError naming the experiment file, the fault and the zones there
    are (at run start: the zones are known once the graph is built)."""
    if not exp.faults or not any(f.zone is not None for f in exp.faults):
        return
    from semantic_mpc.loop.faults import faults_by_zone

    where = f"{exp.path or 'experiment'}: faults"
    for s in setups.values():
        if isinstance(s, ControllerSetup):
            zones = [(exp.building.zone or s.zone, s.zone)]
        else:
            zones = [(lab, z.zone) for lab, z in zip(s.labels, s.zones, strict=True)]
        faults_by_zone(exp.faults, zones, where=where)


def _setup_for(c: ControllerConfig, setups: dict[tuple[str, str | None], Any]) -> Any:
    s = setups[setup_key(c)]
    if not isinstance(s, ControllerSetup):  # a BuildingSetup: the loop applies the options
        return s
    return c.options.apply(s) if c.family == "mpc" else s


def _worker(job: dict[str, Any]) -> RunResult:
    """Process-pool entry: one controller run (logging and progress relayed via a queue)."""
    q = job.pop("queue", None)
    level = job.pop("log_level", None)
    if q is not None:
        job["progress"] = lambda name, k, n: q.put((name, k, n))
        if level is not None:  # the worker's log records reach the parent's handlers
            import logging.handlers

            root = logging.getLogger()
            root.handlers[:] = [logging.handlers.QueueHandler(q)]
            root.setLevel(level)
    try:
        if job.pop("loop", "zone") == "building":
            from semantic_mpc.loop.building_loop import run_building_loop

            return run_building_loop(**job)
        return run_closed_loop(**job)
    except SemanticMPCError as exc:
        return RunResult(status="failed", success=False, message=f"{job['controller'].name}: "
                         f"{exc}", controller=job["controller"].name)


def oracle_names(controllers: tuple[ControllerConfig, ...] | list[ControllerConfig]
                 ) -> tuple[str, str] | None:
    """The names of the oracle (kind ``mpc-oracle``) and of the baseline its saving is measured
    against (kind :data:`~semantic_mpc.loop.kpi.ORACLE_BASELINE`) among ``controllers``, the
    preset's own name first; None when either is missing."""
    from semantic_mpc.loop.kpi import ORACLE, ORACLE_BASELINE

    def pick(kind: str) -> str | None:
        names = [c.name for c in controllers if c.kind == kind]
        return kind if kind in names else (names[0] if names else None)

    oracle, base = pick(ORACLE), pick(ORACLE_BASELINE)
    return None if oracle is None or base is None else (oracle, base)


def comparison(kpis: dict[str, KPIs], *, oracle: tuple[str, str] | None = None
               ) -> dict[str, Any]:
    """The headline figures of the issue (NaN where a controller is missing).

    ``cost_vs_rbc_tuned`` = 1 - cost(mpc)/cost(rbc-tuned) (the headline baseline) and
    ``tdis_occupied_vs_rbc_tuned_kh`` = the difference of their occupied discomfort [K h];
    ``cost_vs_rbc_setback`` = 1 - cost(mpc)/cost(rbc-setback); ``tdis_vs_rbc_paper`` =
    1 - tdis(mpc)/tdis(rbc-paper); ``si_share`` = SI runs of ``mpc`` over the steps after the
    first N_s; ``cost_diff_vs_every_step`` = cost(mpc)/cost(mpc-every-step) - 1;
    ``oracle_share`` = each controller's share of the oracle's saving over the baseline
    (:func:`~semantic_mpc.loop.kpi.oracle_shares`; ``oracle`` = (oracle, baseline) names,
    default the presets' names), None without an oracle or a baseline.
    """
    from semantic_mpc.loop.kpi import ORACLE, ORACLE_BASELINE, oracle_shares

    o_name, b_name = oracle or (ORACLE, ORACLE_BASELINE)

    def ratio(a: str, b: str, key: str) -> float:
        if a not in kpis or b not in kpis:
            return math.nan
        den = getattr(kpis[b], key)
        return getattr(kpis[a], key) / den if den else math.nan

    return {
        "cost_vs_rbc_tuned": 1.0 - ratio("mpc", "rbc-tuned", "cost_eur"),
        "tdis_occupied_vs_rbc_tuned_kh": (
            kpis["mpc"].tdis_occupied_kh - kpis["rbc-tuned"].tdis_occupied_kh
            if "mpc" in kpis and "rbc-tuned" in kpis else math.nan),
        "cost_vs_rbc_setback": 1.0 - ratio("mpc", "rbc-setback", "cost_eur"),
        "tdis_vs_rbc_paper": 1.0 - ratio("mpc", "rbc-paper", "tdis_kh"),
        "si_share": kpis["mpc"].si_share if "mpc" in kpis else math.nan,
        "cost_diff_vs_every_step": ratio("mpc", "mpc-every-step", "cost_eur") - 1.0,
        "oracle_share": oracle_shares(kpis, baseline=b_name, oracle=o_name),
    }


def tariff_currency(setup: ControllerSetup) -> str:
    """The currency of the run's prices: the graph's tariff's, else EUR (the price files)."""
    if setup.forecasts.get("price") == "tariff" and setup.tariff:
        return str(setup.tariff.get("currency", "EUR"))
    return "EUR"


def run_experiment(
    exp: Experiment,
    out: str | Path,
    *,
    workers: int | None = None,
    progress: ProgressCallback | None = None,
    timeseries: str | None = None,
    controllers: list[str] | None = None,
    report: bool = True,
    data_dir: Path | None = None,
    tuning_cache: Path | None = None,
) -> ExperimentResult:
    """Run every controller of ``exp`` (in parallel processes) and write KPIs and the report.

    Args:
        exp: the experiment.
        out: output folder (graph and time-series stores, one sub-folder per controller,
            ``kpis.json``, ``kpis.md``, ``report.html``).
        workers: parallel processes (default ``exp.workers``).
        progress: ``f(controller, steps_done, steps_total)``, called in this process.
        timeseries: override the experiment's time-series store URL.
        controllers: run only these controllers.
        report: write the PNG figures and the HTML page.
        data_dir: folder for relative forecast sources (default: the experiment's folder).
        tuning_cache: a folder that caches the margin searches of ``rbc-tuned`` controllers
            across output folders (:mod:`semantic_mpc.loop.tuning`; the output folder's
            ``tuning/`` always does).

    A tuned controller (``rbc-tuned``: ``options.tune``) first runs its margin search, a few
    closed loops one after the other (:func:`~semantic_mpc.loop.tuning.tune_rbc`); its run is
    then the one at the chosen margin, and the search's record (margin, every trial's margin,
    cost and occupied discomfort) goes into ``kpis.json`` (``tuning``), the run's KPIs
    (``extra["tuning"]``), ``kpis.md`` and the report.
    """
    t0 = _time.perf_counter()
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if len(exp.periods) > 1:
        return _run_periods(exp, out, workers=workers, progress=progress,
                            timeseries=timeseries, controllers=controllers, report=report,
                            data_dir=data_dir, tuning_cache=tuning_cache)
    chosen = [c for c in exp.controllers if controllers is None or c.name in controllers]
    if controllers:
        missing = sorted(set(controllers) - {c.name for c in exp.controllers})
        if missing:
            raise ConfigError(f"controller {missing[0]!r} is not in the experiment")
    setups = prepare_setups(dataclasses.replace(exp, controllers=tuple(chosen)), out)
    check_fault_zones(exp, setups)
    ts_url = (timeseries or exp.stores.resolve(out).timeseries)
    if data_dir is None and exp.path is not None:
        data_dir = exp.path.parent
    multizone = exp.building.multizone
    tuning = _tune(exp, chosen, setups, out=out, data_dir=data_dir, cache_dir=tuning_cache)
    runs: dict[str, RunResult] = {}
    jobs = []
    for i, c in enumerate(chosen):
        t = tuning.get(c.name)
        if t is not None:
            if not t.success:
                runs[c.name] = RunResult(status="failed", success=False, message=t.message,
                                         controller=c.name)
                continue
            c = chosen[i] = with_margins(c, t)
        job = {
            "controller": c, "plant": exp.plant,
            "timeseries": store_url_for(ts_url, c.name), "start": exp.period.start,
            "end": exp.period.end, "out": out / "runs" / c.name, "seed": exp.seed,
            "sensor_noise": exp.sensor_noise, "data_dir": data_dir, "faults": exp.faults,
            "warmup": exp.period.warmup,
        }
        if multizone:
            job.update(loop="building", building=_setup_for(c, setups), source=exp.building)
        else:
            job.update(setup=_setup_for(c, setups), building=exp.building)
        jobs.append(job)
    # the most expensive runs first, so that the cheap ones fill the other workers
    rank = {"every_step": 0, "event": 1, "periodic": 2, "event-relative": 3, "never": 4}
    jobs.sort(key=lambda j: rank.get(getattr(j["controller"].options, "si_mode", ""), 5))
    n_workers = max(1, min(workers or exp.workers, len(jobs)))
    if jobs and n_workers == 1:  # in this process: no interpreter to spawn and re-import
        # (~2.5 s of `bench loop`); an EnergyPlus plant runs its engine in a worker process of
        # its own either way (plant.energyplus), and the results are the same bit for bit
        for job in jobs:
            job["progress"] = progress
            runs[job["controller"].name] = _worker(job)
    elif jobs:
        runs.update(_run_parallel(jobs, n_workers, progress))
    for name, t in tuning.items():  # the search's record travels with the run's KPIs
        r = runs.get(name)
        if r is not None and r.kpis is not None:
            r.kpis = dataclasses.replace(r.kpis, extra={**r.kpis.extra, "tuning": t.to_dict()})
    ok = all(r.success for r in runs.values())
    complete = all(r.status == "done" for r in runs.values())
    kpis: dict[str, KPIs] = {}
    for c in chosen:
        k = runs[c.name].kpis
        if k is not None:
            kpis[c.name] = k
    o_names = oracle_names(chosen)
    summary = _summary(kpis, wall=_time.perf_counter() - t0, oracle=o_names)
    from semantic_mpc.loop.kpi import defaults_table, kpi_table, oracle_table, zone_table

    first = next(iter(setups.values()))
    currency = tariff_currency(first if isinstance(first, ControllerSetup) else first.zones[0])
    table = kpi_table(kpis, currency=currency)
    zone_kpis = {c.name: runs[c.name].zones for c in chosen if runs[c.name].zones}
    defaults = next((r.defaults for r in runs.values() if r.defaults), [])
    if multizone:
        summary["zones"] = {name: {lab: {key: k.to_dict()[key] for key in _JSON_KEYS}
                                   for lab, k in zk.items()} for name, zk in zone_kpis.items()}
        summary["defaults"] = len(defaults)
        table += "\n\n" + zone_table(zone_kpis, kpis, currency=currency)
    if defaults:  # a generated plant's assumed values, single-zone runs' as well
        table += "\n\n" + defaults_table(defaults)
    if o_names is not None:
        o_table = oracle_table(kpis, oracle=o_names[0], baseline=o_names[1], currency=currency)
        if o_table:
            table += "\n\n" + o_table
    kpi_json = out / "kpis.json"
    report_path = None
    if not complete:  # no table or report that would pretend the experiment finished
        table = ""
        for stale in (out / "kpis.md", out / "report.html"):
            stale.unlink(missing_ok=True)
        summary["incomplete"] = {n: r.status for n, r in runs.items() if r.status != "done"}
    else:
        if tuning:
            table += "\n\n" + tuning_markdown(tuning)
        (out / "kpis.md").write_text(table + "\n", encoding="utf-8")
    if report and kpis and complete:
        from semantic_mpc.loop.report import write_report

        n_s = first.n_s if isinstance(first, ControllerSetup) else first.zones[0].n_s
        rep = write_report(out, runs=runs, summary=summary, title=exp.name, n_s=n_s,
                           currency=currency)
        report_path = rep.path
    wall = _time.perf_counter() - t0
    summary["wall_s"] = wall
    doc: dict[str, Any] = {"summary": summary,
                           "kpis": {n: k.to_dict() for n, k in kpis.items()}}
    if tuning:
        doc["tuning"] = {n: t.to_dict() for n, t in tuning.items()}
    if multizone:
        doc["zones"] = {name: {lab: k.to_dict() for lab, k in zk.items()}
                        for name, zk in zone_kpis.items()}
    if multizone or defaults:
        doc["defaults"] = defaults
    kpi_json.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    failed = [r.message for r in runs.values() if not r.success]
    return ExperimentResult(
        status="done" if ok and complete else ("failed" if not ok else "partial"),
        success=ok and complete,
        message="; ".join(failed) if failed else f"{len(runs)} controllers run",
        runs=runs, summary=summary, out=out, wall_s=wall, report_path=report_path,
        kpi_json=kpi_json, kpi_markdown=table, currency=currency)


def _run_periods(exp: Experiment, out: Path, **kw: Any) -> ExperimentResult:
    """``[periods.NAME]``: the experiment once per period, into ``out/NAME``; the summary,
    ``kpis.json`` and ``kpis.md`` hold every period's under its name, ``report.html`` links
    the periods' reports."""
    import html

    t0 = _time.perf_counter()
    results: dict[str, ExperimentResult] = {}
    for pname, period in exp.periods.items():
        sub = dataclasses.replace(exp, period=period, periods={},
                                  name=f"{exp.name} ({pname})")
        results[pname] = run_experiment(sub, out / pname, **kw)
    wall = _time.perf_counter() - t0
    summary: dict[str, Any] = {"periods": {n: r.summary for n, r in results.items()},
                               "wall_s": wall}
    doc = {"periods": {n: json.loads(r.kpi_json.read_text(encoding="utf-8"))
                       for n, r in results.items()
                       if r.kpi_json is not None and r.kpi_json.is_file()}, "wall_s": wall}
    kpi_json = out / "kpis.json"
    kpi_json.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    complete = all(r.kpi_markdown for r in results.values())
    table = ""
    if complete:
        table = "\n\n".join(
            f"## {n}: {exp.periods[n].start.isoformat()} to {exp.periods[n].end.isoformat()}"
            f"\n\n{r.kpi_markdown}" for n, r in results.items())
        (out / "kpis.md").write_text(table + "\n", encoding="utf-8")
    report_path = None
    if all(r.report_path is not None for r in results.values()):
        report_path = out / "report.html"
        links = "".join(f"<li><a href='{html.escape(n)}/report.html'>{html.escape(n)}</a>: "
                        f"{html.escape(exp.periods[n].start.isoformat())} to "
                        f"{html.escape(exp.periods[n].end.isoformat())}</li>"
                        for n in results)
        report_path.write_text(f"<!doctype html><html><head><meta charset='utf-8'><title>"
                               f"{html.escape(exp.name)}</title></head><body><h1>"
                               f"{html.escape(exp.name)}</h1><ul>{links}</ul></body></html>",
                               encoding="utf-8")
    ok = all(r.success for r in results.values())
    failed = [f"{n}: {r.message}" for n, r in results.items() if not r.success]
    return ExperimentResult(
        status="done" if ok else ("failed" if any(r.status == "failed"
                                                  for r in results.values()) else "partial"),
        success=ok, message="; ".join(failed) if failed else
        f"{len(results)} periods: " + ", ".join(f"{n}: {r.message}" for n, r in results.items()),
        runs={f"{n}/{c}": run for n, r in results.items() for c, run in r.runs.items()},
        summary=summary, out=out, wall_s=wall, report_path=report_path, kpi_json=kpi_json,
        kpi_markdown=table, currency=next(iter(results.values())).currency)


def _tune(exp: Experiment, chosen: list[ControllerConfig],
          setups: dict[tuple[str, str | None], Any], *, out: Path,
          data_dir: Path | None, cache_dir: Path | None) -> dict[str, TuningResult]:
    """The margin search of every tuned controller (``rbc-tuned``), one after the other."""
    from semantic_mpc.loop.tuning import tune_rbc

    found: dict[str, TuningResult] = {}
    for c in chosen:
        if c.family != "rbc" or not getattr(c.options, "tune", False):
            continue
        s = _setup_for(c, setups)
        multi = not isinstance(s, ControllerSetup)
        found[c.name] = tune_rbc(
            controller=c, setup=None if multi else s, building_setup=s if multi else None,
            plant=exp.plant, start=exp.period.start,
            end=exp.period.end, out=out, seed=exp.seed, sensor_noise=exp.sensor_noise,
            warmup=exp.period.warmup, faults=exp.faults, building=exp.building,
            data_dir=data_dir, cache_dir=cache_dir)
    return found


def tuning_markdown(tuning: dict[str, TuningResult]) -> str:
    """The margin searches as Markdown: the chosen margin and every trial, in the order run."""
    lines = []
    for name, t in tuning.items():
        lines.append(f"{name}: {t.message}{' (cached)' if t.cached else ''}; resolution "
                     f"{t.resolution} K, margins at most {t.max_margin:.2f} K a side")
        if t.trials:
            lines += ["", "| margin heating K | margin cooling K | cost | tdis occ. K·h | "
                          "below K·h | above K·h | max viol. K |",
                      "|---:|---:|---:|---:|---:|---:|---:|"]
            lines += [f"| {x.margin_lower:.2f} | {x.margin_upper:.2f} | {x.cost:.3f} | "
                      f"{x.tdis_occupied_kh:.3f} | {x.tdis_occupied_lower_kh:.3f} | "
                      f"{x.tdis_occupied_upper_kh:.3f} | {x.max_violation_k:.2f} |"
                      for x in t.trials]
    return "\n".join(lines)


_JSON_KEYS = ("cost_eur", "energy_kwh", "tdis_kh", "tdis_occupied_kh", "max_violation_k",
              "si_count", "si_share", "steps", "mpc_solve_p50_ms", "rmse_1step_k", "wall_s")


def _summary(kpis: dict[str, KPIs], *, wall: float, oracle: tuple[str, str] | None = None
             ) -> dict[str, Any]:
    """The ``--json`` document of the issue (exactly these keys)."""
    ctrl = {}
    for name, k in kpis.items():
        d = k.to_dict()
        ctrl[name] = {key: d[key] for key in _JSON_KEYS}
    return {"controllers": ctrl, **{k: _json_value(v)
                                    for k, v in comparison(kpis, oracle=oracle).items()},
            "wall_s": wall}


def _json_value(v: Any) -> Any:
    """NaN -> None (JSON), also inside a mapping."""
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _run_parallel(jobs: list[dict[str, Any]], n_workers: int,
                  progress: ProgressCallback | None) -> dict[str, RunResult]:
    import multiprocessing as mp
    import threading
    from concurrent.futures import ProcessPoolExecutor

    ctx = mp.get_context("spawn")
    manager = ctx.Manager()  # progress and the workers' log records come back through it
    queue = manager.Queue()
    done = threading.Event()
    level = logging.getLogger().getEffectiveLevel()

    def pump() -> None:
        while not done.is_set() or (queue is not None and not queue.empty()):
            try:
                item = queue.get(timeout=0.2)
            except Exception:  # noqa: BLE001 - queue.Empty from a manager proxy
                continue
            if isinstance(item, logging.LogRecord):
                logging.getLogger(item.name).handle(item)
            elif progress is not None:
                progress(*item)

    thread = None
    if queue is not None:
        thread = threading.Thread(target=pump, daemon=True)
        thread.start()
    runs: dict[str, RunResult] = {}
    try:
        with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx,
                                 max_tasks_per_child=1) as pool:
            futs = {}
            for job in jobs:
                job = {**job, "queue": queue, "log_level": level}
                futs[job["controller"].name] = pool.submit(_worker, job)
            for name, f in futs.items():
                try:
                    runs[name] = f.result()
                except Exception as exc:  # noqa: BLE001 - a crashed worker is a failed run
                    runs[name] = RunResult(status="failed", success=False,
                                           message=f"{name}: worker failed: {exc!r}",
                                           controller=name)
    finally:
        done.set()
        if thread is not None:
            thread.join(timeout=5)
        if manager is not None:
            manager.shutdown()
    return runs
