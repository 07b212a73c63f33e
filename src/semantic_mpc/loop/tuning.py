"""``rbc-tuned``: the set-back RBC whose occupied set-points sit as far inside the comfort band
as comfort allows, found by a search over the evaluated period itself (DESIGN §6).

The search is over two margins [K]: the occupied heating set-point is the band's lower edge +
``m_lower``, the cooling set-point its upper edge - ``m_upper`` (``RBCConfig.band_margin_lower``
/ ``_upper``). Why two: one margin for both sides was measured to give almost half of the
saving back (RC plant of Case 600, Stuttgart, 2-9 July 2018, ``examples/rbc-rc-week.toml``:
the smallest common margin within the target, 0.6 K, costs 2.87 EUR, the per-side pair
0.0 / 0.6 K 2.71 EUR, ``rbc-setback`` at 21 / 24 degC 3.06 EUR: the common margin raises the
heating set-point for the cool mornings too), and the two sides' discomforts are
measured apart (``tdis_occupied_lower_kh`` below the band, ``_upper_kh`` above), so one trial
serves both sides' searches: each side's margin is bisected at the same time, on its own
share of the target (half each: the occupied discomfort below plus above stays within it).
Every trial is a closed loop of the same plant, period, forecasts, seed and warm-up as the
experiment's run (its own store and folder under ``tuning/<controller>/``).

Rule, per side: the smallest margin on the grid ``0, r, 2r, ... <= m_max`` (``r`` the
resolution, 0.1 K; ``m_max`` the largest margin that keeps the dead-band between the
set-points when both sides take it, :func:`~semantic_mpc.control.rbc.max_band_margin`; 2.5 K
in a 21-27 degC band with the 1 K dead-band) whose discomfort on that side is at most half the
target (0.5 K h in all), by bisection on the grid indices, assuming the side's discomfort does
not grow with its margin (every trial is recorded, so a reader can check that). With 26 grid
points a side needs at most 5 trials; both sides run in the same 5, and a last trial at the
pair the bisections end on (unless it was one of them) measures it: ``tune_max_trials`` (6)
bounds it all. The result is the cheapest trial whose occupied discomfort (both sides) is
within the target: every candidate is a measured closed loop, and a pair found on the way
(one side over its half, the sum within the target) may beat the bisections' end. When no
trial is within the target, the one with the least discomfort is taken and the result says
the target was not reached: where the cooling capacity saturates no set-point in reach holds
the band (``semantic-mpc reproduce --plant rc --controllers rbc-setback,rbc-tuned``: on the RC
plant of Case 600 in July ``rbc-setback``'s 24 degC leaves 1.31 K h, the search's best,
0.0 / 2.5 K, 1.94 K h). A per-side limit of ``m_max`` keeps each pair valid; a side could go
further when the other stays at the edge (up to the band width less the dead-band), which
this search does not try.

Cache: the search's result is written next to the run (``tuning/<controller>.json``) and, when
a cache folder is given, there too, keyed by a hash of everything a trial depends on (the
setup, the period, the plant, seed, noise, faults, the RBC settings and the search's own);
re-running the same experiment reuses it instead of searching again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from semantic_mpc.errors import LoopError, SemanticMPCError

__all__ = [
    "TUNING_VERSION",
    "TrialResult",
    "TuningResult",
    "load_tuning",
    "margin_grid",
    "save_tuning",
    "search_margins",
    "tune_rbc",
    "tuning_key",
    "with_margins",
]

log = logging.getLogger(__name__)

#: bumped when the RBC or the search change what a cached result means
TUNING_VERSION = 1


@dataclass(frozen=True, kw_only=True)
class TrialResult:
    """One closed-loop trial of the search: the (lower, upper) margins [K] and its KPIs."""

    margin_lower: float
    margin_upper: float
    cost: float
    tdis_occupied_kh: float
    tdis_occupied_lower_kh: float
    tdis_occupied_upper_kh: float
    tdis_kh: float
    max_violation_k: float
    energy_kwh: float
    ok: bool  # tdis_occupied_kh <= the target


@dataclass(kw_only=True)
class TuningResult:
    """The margin search of one ``rbc-tuned`` controller."""

    status: str  # "done" (target met), "not-reached" (no trial met it), "failed"
    success: bool
    message: str
    controller: str
    margin_lower: float
    margin_upper: float
    target_kh: float
    resolution: float
    max_margin: float
    trials: list[TrialResult] = field(default_factory=list)
    key: str = ""
    cached: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data (NaN as None)."""
        return _clean(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TuningResult:
        """The inverse of :meth:`to_dict` (None back to NaN)."""
        trials = []
        for t in d.get("trials", []):
            kw: dict[str, Any] = {k: (math.nan if v is None else v) for k, v in t.items()}
            trials.append(TrialResult(**kw))
        rest: dict[str, Any] = {k: (math.nan if v is None and k.startswith("margin") else v)
                                for k, v in d.items()}
        rest["trials"] = trials
        return cls(**rest)


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    return x


def margin_grid(max_margin: float, resolution: float) -> list[float]:
    """The candidate margins ``0, r, 2r, ...`` up to ``max_margin`` [K] (rounded to 1e-9)."""
    if not (resolution > 0 and math.isfinite(resolution)):
        raise ValueError(f"resolution: expected a positive number of K, got {resolution!r}")
    n = int(math.floor(max_margin / resolution + 1e-9))
    return [round(i * resolution, 9) for i in range(max(n, 0) + 1)]


def search_margins(evaluate: Callable[[float, float], TrialResult], *, max_margin: float,
                   resolution: float, target: float, max_trials: int
                   ) -> tuple[tuple[float, float], list[TrialResult], bool]:
    """Bisection of both sides' margins at once (the module docstring's rule).

    Args:
        evaluate: runs one trial at (lower, upper) margins [K].
        max_margin: the largest margin of a side [K].
        resolution: the grid step [K].
        target: the occupied discomfort [K h] the pair must keep; each side bisects on half.
        max_trials: most calls of ``evaluate`` (at least 2).

    Returns:
        ((lower, upper) margins, the trials in the order run, reached): the margins of the
        cheapest trial within ``target``; when no trial is within it, ``reached`` is False and
        the margins are the trial's with the least discomfort.
    """
    grid = margin_grid(max_margin, resolution)
    n = len(grid)
    share = target / 2.0
    lo, hi = [-1, -1], [n, n]  # per side: grid[lo] missed its share (-1: none), grid[hi] met it
    trials: list[TrialResult] = []

    def pick(side: int) -> int:
        return (lo[side] + hi[side]) // 2 if hi[side] - lo[side] > 1 else min(hi[side], n - 1)

    while (hi[0] - lo[0] > 1 or hi[1] - lo[1] > 1) and len(trials) < max_trials - 1:
        idx = (pick(0), pick(1))
        t = evaluate(grid[idx[0]], grid[idx[1]])
        trials.append(t)
        for side, d in ((0, t.tdis_occupied_lower_kh), (1, t.tdis_occupied_upper_kh)):
            if hi[side] - lo[side] > 1:  # still bisecting: this trial was at its midpoint
                if d <= share:
                    hi[side] = idx[side]
                else:
                    lo[side] = idx[side]
    pair = (grid[min(hi[0], n - 1)], grid[min(hi[1], n - 1)])
    if (not any((t.margin_lower, t.margin_upper) == pair for t in trials)
            and len(trials) < max_trials):
        trials.append(evaluate(*pair))
    ok = [t for t in trials if t.ok]
    if ok:  # the cheapest measured pair within the target
        best = min(ok, key=lambda t: (t.cost, t.margin_lower + t.margin_upper))
    else:  # none: the least discomfort
        best = min(trials, key=lambda t: (t.tdis_occupied_kh, t.cost))
    return (best.margin_lower, best.margin_upper), trials, bool(ok)


def tuning_key(parts: dict[str, Any]) -> str:
    """A stable hash of what a search depends on (JSON of ``parts``, keys sorted)."""
    text = json.dumps({"version": TUNING_VERSION, **parts}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:24]


def _paths(name: str, out: Path, key: str, cache_dir: Path | None) -> list[Path]:
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
    paths = [out / "tuning" / f"{safe}.json"]
    if cache_dir is not None:
        paths.append(Path(cache_dir) / f"rbc-tuned-{key}.json")
    return paths


def load_tuning(name: str, *, out: Path, key: str, cache_dir: Path | None = None
                ) -> TuningResult | None:
    """A cached search result for ``key`` (the run's own, then the cache folder's), or None."""
    for p in _paths(name, out, key, cache_dir):
        if not p.is_file():
            continue
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if d.get("key") == key and d.get("status") in ("done", "not-reached"):
            res = TuningResult.from_dict(d)
            res.controller = name
            res.cached = True
            return res
    return None


def save_tuning(res: TuningResult, *, out: Path, cache_dir: Path | None = None) -> None:
    """Write ``res`` to the run's ``tuning/`` folder and to the cache folder."""
    for p in _paths(res.controller, out, res.key, cache_dir):
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps({**res.to_dict(), "cached": False}, indent=2),
                       encoding="utf-8")
        tmp.replace(p)


#: plant kinds whose trials run in this process (the others, EnergyPlus above all, one
#: simulation per process, each in a fresh process)
IN_PROCESS_KINDS = ("rc",)


def _trial(job: dict[str, Any]) -> Any:
    """Process-pool entry: one trial's closed loop (the building loop for a building)."""
    if "source" in job:
        from semantic_mpc.loop.building_loop import run_building_loop

        return run_building_loop(**job)
    from semantic_mpc.loop.closed_loop import run_closed_loop

    return run_closed_loop(**job)


def with_margins(controller: Any, res: TuningResult) -> Any:
    """``controller`` (a tuned RBC's ControllerConfig) with the margins ``res`` found."""
    o = controller.options
    return dataclasses.replace(controller, options=dataclasses.replace(
        o, config=dataclasses.replace(o.config, band_margin_lower=res.margin_lower,
                                      band_margin_upper=res.margin_upper)))


def tune_rbc(*, controller: Any, setup: Any, plant: Any, start: Any, end: Any, out: Path,
             seed: int = 0, sensor_noise: float = 0.0, warmup: float = 0.0,
             faults: tuple[Any, ...] = (), building: Any = None, data_dir: Path | None = None,
             cache_dir: Path | None = None, building_setup: Any = None) -> TuningResult:
    """Run (or load from the cache) the margin search of one ``rbc-tuned`` controller.

    Args:
        controller: its :class:`~semantic_mpc.loop.experiment.ControllerConfig` (family
            "rbc", ``options.tune`` true).
        setup: the zone's setup, as the experiment's run gets it.
        plant: the experiment's :class:`~semantic_mpc.loop.experiment.PlantConfig`.
        start, end, seed, sensor_noise, warmup, faults, building, data_dir: as for
            :func:`~semantic_mpc.loop.closed_loop.run_closed_loop`, the experiment's.
        out: the experiment's output folder (trials under ``tuning/<controller>/``).
        cache_dir: a folder of cached search results shared between output folders.
        building_setup: a :class:`~semantic_mpc.control.building.BuildingSetup` instead of
            ``setup``: one margin pair for every zone's RBC, each trial a building loop
            (:func:`~semantic_mpc.loop.building_loop.run_building_loop`) and the target the
            building's total occupied discomfort (the sum over its zones, each side's half
            of it as for one zone).

    Returns:
        the :class:`TuningResult` (``success`` False, with the reason, when a trial failed).
    """
    from semantic_mpc.control.rbc import max_band_margin
    from semantic_mpc.loop.experiment import ControllerConfig

    opts = controller.options
    name = controller.name
    cfg = dataclasses.replace(opts.config, band_margin=None, band_margin_lower=None,
                              band_margin_upper=None)
    zones = (setup,) if building_setup is None else tuple(building_setup.zones)
    max_m = min(max_band_margin(cfg, z.comfort) for z in zones)
    key = tuning_key({
        "setup": setup.to_dict() if building_setup is None else [z.to_dict() for z in zones],
        "start": str(start), "end": str(end), "warmup": warmup,
        "plant": {"kind": plant.kind, "options": plant.options}, "seed": seed,
        "sensor_noise": sensor_noise, "faults": [repr(f) for f in faults],
        "mode": opts.mode, "config": dataclasses.asdict(cfg), "target": opts.tune_target,
        "resolution": opts.tune_resolution, "max_trials": opts.tune_max_trials,
        # the geometry path changes the plant a graph plant follows (only then: older keys hold)
        **({"space_boundaries": False}
           if getattr(building, "space_boundaries", True) is False else {})})
    cached = load_tuning(name, out=out, key=key, cache_dir=cache_dir)
    if cached is not None:
        log.info("%s: band margins %.2f / %.2f K from the cache (%d trials)", name,
                 cached.margin_lower, cached.margin_upper, len(cached.trials))
        save_tuning(cached, out=out)  # the run's own copy, when it came from the cache folder
        return cached
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
    base = out / "tuning" / safe
    pool = None
    if plant.kind not in IN_PROCESS_KINDS:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"),
                                   max_tasks_per_child=1)

    def evaluate(m_lower: float, m_upper: float) -> TrialResult:
        import shutil

        trial_dir = base / f"margins-{m_lower:.2f}-{m_upper:.2f}"
        shutil.rmtree(trial_dir, ignore_errors=True)  # a fresh trial (no cached result)
        trial_cfg = dataclasses.replace(cfg, band_margin_lower=m_lower, band_margin_upper=m_upper)
        trial_opts = dataclasses.replace(opts, config=trial_cfg, tune=False)
        trial = ControllerConfig(name=f"{name}@{m_lower:.2f}/{m_upper:.2f}K",
                                 kind=controller.kind, family=controller.family,
                                 options=trial_opts)
        job = {"controller": trial, "plant": plant,
               "timeseries": f"duckdb:{trial_dir / 'ts.duckdb'}", "start": start, "end": end,
               "out": trial_dir, "seed": seed, "sensor_noise": sensor_noise,
               "data_dir": data_dir, "faults": faults, "warmup": warmup}
        if building_setup is None:
            job.update(setup=setup, building=building)
        else:
            job.update(building=building_setup, source=building)
        run = _trial(job) if pool is None else pool.submit(_trial, job).result()
        if not run.success or run.kpis is None:
            raise LoopError(f"{name}: the trial at band margins {m_lower:.2f} / {m_upper:.2f} K "
                            f"failed: {run.message}")
        k = run.kpis
        t = TrialResult(margin_lower=m_lower, margin_upper=m_upper, cost=k.cost_eur,
                        tdis_occupied_kh=k.tdis_occupied_kh,
                        tdis_occupied_lower_kh=k.tdis_occupied_lower_kh,
                        tdis_occupied_upper_kh=k.tdis_occupied_upper_kh, tdis_kh=k.tdis_kh,
                        max_violation_k=k.max_violation_k, energy_kwh=k.energy_kwh,
                        ok=k.tdis_occupied_kh <= opts.tune_target)
        log.info("%s: trial margins %.2f / %.2f K: cost %.3f, occupied discomfort %.3f K h "
                 "(%.3f below, %.3f above)", name, m_lower, m_upper, t.cost,
                 t.tdis_occupied_kh, t.tdis_occupied_lower_kh, t.tdis_occupied_upper_kh)
        return t

    common = {"controller": name, "target_kh": opts.tune_target,
              "resolution": opts.tune_resolution, "max_margin": max_m, "key": key}
    try:
        pair, trials, reached = search_margins(evaluate, max_margin=max_m,
                                               resolution=opts.tune_resolution,
                                               target=opts.tune_target,
                                               max_trials=opts.tune_max_trials)
    except SemanticMPCError as exc:
        return TuningResult(status="failed", success=False, message=str(exc),
                            margin_lower=math.nan, margin_upper=math.nan, **common)
    finally:
        if pool is not None:
            pool.shutdown()
    chosen = next((t for t in trials if (t.margin_lower, t.margin_upper) == pair), None)
    said = ("not measured" if chosen is None else
            f"occupied discomfort {chosen.tdis_occupied_kh:.3f} K h, cost {chosen.cost:.3f}")
    if reached:
        msg = (f"band margins {pair[0]:.2f} K (heating) / {pair[1]:.2f} K (cooling): {said}, "
               f"target {opts.tune_target} K h, {len(trials)} trials")
    else:
        msg = (f"band margins {pair[0]:.2f} / {pair[1]:.2f} K did not reach the target "
               f"{opts.tune_target} K h ({said}) in {len(trials)} trials; the margins are at "
               f"most {max_m:.2f} K a side")
        log.warning("%s: %s", name, msg)
    res = TuningResult(status="done" if reached else "not-reached", success=True, message=msg,
                       margin_lower=pair[0], margin_upper=pair[1], trials=trials, **common)
    save_tuning(res, out=out, cache_dir=cache_dir)
    return res
