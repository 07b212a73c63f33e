"""One building controller in closed loop against one multi-zone plant
(:func:`run_building_loop`), the building-wide twin of
:func:`~semantic_mpc.loop.closed_loop.run_closed_loop`.

::

    TimeseriesStore ◀── every zone's measurements, commands ── loop ── u per zone ──▶ plant
          └── one SI window per zone (its own sensor / actuator IDs) ──▶ building controller

Each zone keeps what it has in the single-zone loop: its own disturbances (its solar on its
windows, its occupancy and comfort band: :func:`~semantic_mpc.loop.disturbances.
run_disturbances`), its own :class:`~semantic_mpc.loop.storeio.StoreIO` (all of them on one
store, each under the graph's point IDs of its zone), its own trace and KPIs
(:func:`~semantic_mpc.loop.kpi.compute_kpis`). The controller
(:func:`semantic_mpc.control.multizone.make_building_controller`: one LP over all zones for
``mpc``, one RBC per zone for the rule-based families) decides for all zones at once, and the
plant (:func:`semantic_mpc.plant.registry.make_zones_plant`) steps all zones at once.

Output folder::

    out/kpis.json        the building totals (building_kpis) + "zones": {label: KPIs}
                         + "defaults" (the values the plant generator assumed)
    out/checkpoint.json  the step, the run's configuration, the controller's state()
    out/trace.npz        the building's trace: summed power and heat, price, LP solve time
    out/zones/<i>-<label>/{trace.npz, checkpoint.json, kpis.json}   each zone's own

Resumable as the single-zone loop: the zones' traces are checkpointed first and the
building's checkpoint last, so the building's step is the one every zone holds; a re-run
replays the store's commands of every zone through the (deterministic) plant and continues.
Injected sensor faults (``[[faults]]``, :mod:`semantic_mpc.loop.faults`) work per zone: each
zone has its own injector with the faults that name it (``zone = "2"``) and those that name no
zone, applied to that zone's reading before the store and the controller see it, as in the
single-zone loop (``nan``: the controller gets NaN; ``gap``: nothing stored, the controller gets
NaN; ``stuck``, ``spike``, ``offset``); a ``solver`` fault gives every zone's horizon a NaN
price, so the building's one LP refuses the forecast and every zone falls back along its own
chain (the last plan, then its rule-based fallback). Each zone's trace and KPIs count its own
``sensor_fault_steps`` and ``fallback_steps``; the building's ``solver_failures`` count the
steps whose LP failed. The faults are in the checkpoint's configuration (a resume with other
faults is refused) and the ``stuck`` readings in its state.
Not supported here (a ConfigError says so): the stale-read fallback, set-point command mode,
and controllers that need the plant's own model (``mpc-oracle``).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time as _time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.control.families import controller_family
from semantic_mpc.errors import ConfigError, LoopError, PlantError, SemanticMPCError
from semantic_mpc.loop.checkpoint import (
    empty_trace,
    load_checkpoint,
    save_checkpoint,
    trace_frame,
)
from semantic_mpc.loop.closed_loop import ProgressCallback, RunResult
from semantic_mpc.loop.disturbances import Disturbances, run_disturbances
from semantic_mpc.loop.experiment import ControllerConfig, PlantConfig
from semantic_mpc.loop.faults import FaultInjector, fault_meta, faults_by_zone
from semantic_mpc.loop.kpi import KPIs, building_kpis, compute_kpis
from semantic_mpc.loop.steptrace import (
    ZoneActuators,
    checkpoint_step,
    record_step,
    redact,
    rss_mb,
)
from semantic_mpc.loop.storeio import StoreIO, StoreOutage, open_store

__all__ = ["run_building_loop", "zone_dirname"]

log = logging.getLogger(__name__)


def zone_dirname(i: int, label: str) -> str:
    """The folder of zone ``i`` under ``out/zones/``: ``<i>-<label>`` (label made safe)."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in label)
    return f"{i}-{safe}"


def _check_controller(controller: ControllerConfig) -> None:
    fam = controller_family(controller.family) if controller.family != "mpc" else None
    if controller.family not in ("mpc", "rbc"):
        raise ConfigError(f"controller {controller.name!r} ({controller.kind}): the building "
                          "loop runs 'mpc' (one LP over all zones) and the rule-based presets "
                          f"(one RBC per zone), not family {controller.family!r}")
    if fam is not None and fam.needs_plant:
        raise ConfigError(f"controller {controller.name!r} ({controller.kind}) needs the "
                          "plant's own model, which a multi-zone plant does not give")
    if getattr(controller.options, "command_mode", "power") == "setpoint":
        raise ConfigError(f"controller {controller.name!r}: command_mode 'setpoint' is not "
                          "supported by the building loop (the multi-zone plant takes heat "
                          "per zone); use command_mode = 'power'")


def _build_plant(plant: PlantConfig | Callable[..., Any], building: Any, *,
                 start: pd.Timestamp, end: pd.Timestamp, dt: float, data_dir: Path | None,
                 source: Any) -> tuple[Any, bool]:
    """The multi-zone plant (registry kind, or a factory ``f(start=, end=, dt=)``) and whether
    it takes the forecast's internal gains each step."""
    if isinstance(plant, PlantConfig):
        from semantic_mpc.plant.registry import PlantContext, make_zones_plant, plant_kind

        obj = make_zones_plant(plant.kind, plant.options,
                               zones=[z.zone for z in building.zones], start=start, end=end,
                               dt=dt, context=PlantContext(setup=building, building=source,
                                                           data_dir=data_dir))
        return obj, plant_kind(plant.kind).actuated_gains(plant.options)
    return plant(start=start, end=end, dt=dt), True


def _plant_order(plant_zones: Sequence[str], building: Any) -> list[int]:
    """``order[i]``: the plant's index of the building's zone i (the plant names its zones by
    IRI or label); LoopError naming the zones when the two do not match."""
    names = [str(p) for p in plant_zones]
    order = []
    for z, label in zip(building.zones, building.labels, strict=True):
        hit = [j for j, p in enumerate(names) if p in (z.zone, label)]
        if len(hit) != 1:
            break
        order.append(hit[0])
    else:
        if len(set(order)) == len(order):
            return order
    if len(names) == len(building.zones):
        return list(range(len(names)))  # the plant kept the order it was given
    raise LoopError(f"the plant's zones {names} are not the controller's zones "
                    f"{list(building.labels)}")


def _warm_up(pl: Any, m: Any, building: Any, order: list[int], *, start: pd.Timestamp,
             n: int, data_dir: Path | None, actuated_gains: bool) -> Any:
    """Drive the plant for n steps from ``start`` with ``rbc-setback`` in every zone (the
    single-zone loop's warm-up, per zone)."""
    from semantic_mpc.control.rbc import RuleBasedController
    from semantic_mpc.forecast.service import forecast

    zones = building.zones
    fcs = [forecast(z, start, n * z.dt, data_dir=data_dir) for z in zones]
    q_int = [fc["q_int"].to_numpy(float) * z.floor_area for fc, z in zip(fcs, zones,
                                                                             strict=True)]
    rbcs = [RuleBasedController(z, mode="setback") for z in zones]
    gains = [ZoneActuators.of(z).gain for z in zones]
    for i in range(n):
        q = np.zeros(len(zones))
        qi = np.zeros(len(zones))
        for zi, (rbc, g) in enumerate(zip(rbcs, gains, strict=True)):
            u = np.asarray(rbc.step(time=fcs[zi].index[i], t_zone=float(m.t_zones[order[zi]])),
                           dtype=float)
            q[order[zi]] = float(g @ u)
            qi[order[zi]] = q_int[zi][i]
        m = pl.step(q_hvac=tuple(q), q_int=tuple(qi) if actuated_gains else None)
    return m


def run_building_loop(
    *,
    building: Any,
    controller: ControllerConfig,
    plant: PlantConfig | Callable[..., Any],
    timeseries: str,
    start: pd.Timestamp,
    end: pd.Timestamp,
    out: Path,
    seed: int = 0,
    sensor_noise: float = 0.0,
    data_dir: Path | None = None,
    checkpoint_every: int = 288,
    flush_every: int = 288,
    warmup: float = 0.0,
    progress: ProgressCallback | None = None,
    max_steps: int | None = None,
    source: Any = None,
    faults: tuple[Any, ...] = (),
    store_outage_limit: float = 300.0,
) -> RunResult:
    """Run one building controller in closed loop against a multi-zone plant.

    Args:
        building: the :class:`~semantic_mpc.control.building.BuildingSetup` (from the graph:
            :func:`semantic_mpc.integration.building_setup`).
        controller: the controller and its typed options (``loop.experiment.PRESETS``); the
            options apply to every zone.
        plant: a :class:`PlantConfig` (built through
            :func:`~semantic_mpc.plant.registry.make_zones_plant`) or a factory
            ``f(start=, end=, dt=) -> MultiZonePlant``.
        timeseries: the time-series store URL of this run (every zone's points in it).
        start, end: the simulated period [start, end) (UTC).
        out: the run's folder (see the module docstring).
        seed: seeds the sensor noise (one stream for all zones) and noisy forecasts.
        sensor_noise: standard deviation [K] of the noise on every measured zone temperature.
        data_dir: folder that relative forecast sources in the graph are taken from.
        checkpoint_every, flush_every, warmup, progress, max_steps, store_outage_limit: as for
            :func:`~semantic_mpc.loop.closed_loop.run_closed_loop`.
        source: the experiment's building source, passed on to the plant factory.
        faults: injected sensor faults (:mod:`semantic_mpc.loop.faults`): those with a
            ``zone`` in that zone only (ConfigError when it names none of the building's
            zones), the others in every zone; a ``solver`` fault names no zone.

    Returns:
        the :class:`RunResult`: ``kpis`` the building totals
        (:func:`~semantic_mpc.loop.kpi.building_kpis`), ``zones`` each zone's KPIs by label,
        ``defaults`` the values the plant generator assumed. Never raises for failures inside
        the loop (``success=False`` with the reason); configuration errors raise
        :class:`~semantic_mpc.errors.SemanticMPCError`.
    """
    from semantic_mpc.control.multizone import make_building_controller

    t_wall = _time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = controller.name
    _check_controller(controller)
    opts = controller.options
    if opts is not None and hasattr(opts, "apply"):
        building = dataclasses.replace(building,
                                       zones=tuple(opts.apply(z) for z in building.zones))
    zones = building.zones
    labels = list(building.labels)
    nz = len(zones)
    for i, f in enumerate(faults):
        if f.kind == "solver" and f.zone is not None:
            raise ConfigError(f"faults[{i}].zone: a 'solver' fault fails the building's one LP "
                              f"for every zone; leave zone out (got {f.zone!r})")
    zone_faults = faults_by_zone(tuple(faults), [(lab, z.zone) for lab, z in
                                                 zip(labels, zones, strict=True)])
    dt = zones[0].dt
    n_c = zones[0].n_c
    n = int(round((end - start).total_seconds() / dt))
    times = pd.date_range(start, periods=n + 1, freq=pd.Timedelta(seconds=dt))
    dists: list[Disturbances] = [
        run_disturbances(z, start=start, n=n,
                         forecast_mode=getattr(opts, "forecast_mode", "perfect"),
                         forecast_seed=getattr(opts, "forecast_seed", None), seed=seed,
                         data_dir=data_dir) for z in zones]
    store = open_store(timeseries)
    try:
        ios = [StoreIO(store, setup=z, times=times, disturbances=d,
                       name=f"time-series store {redact(timeseries)} (zone {lab})",
                       outage_limit=store_outage_limit)
               for z, d, lab in zip(zones, dists, labels, strict=True)]
        owner: dict[str, str] = {}
        for io, lab in zip(ios, labels, strict=True):  # one store: IDs must not collide
            for ident in (io.temp_id, io.heat_id, io.cool_id, io.occ_id, *io.act_ids):
                if ident is None:
                    continue
                if ident in owner:
                    raise LoopError(f"point ID {ident!r} belongs to zone {owner[ident]!r} and "
                                    f"to zone {lab!r}; each zone needs its own timeseries IDs "
                                    "(e.g. id = '{zone}.TR21' in the spec)")
                owner[ident] = lab
        ctrl = make_building_controller(controller.family, building, options=opts)
    except BaseException:
        store.close()
        raise
    family = controller_family(controller.family) if controller.family != "mpc" else None
    wants_horizon = controller.family == "mpc" or bool(family and family.needs_horizon)
    rng = np.random.default_rng(seed)
    noise = (rng.normal(0.0, sensor_noise, (nz, n + 1)) if sensor_noise > 0
             else np.zeros((nz, n + 1)))
    acts = [ZoneActuators.of(z) for z in zones]
    areas = [z.floor_area for z in zones]
    meta = {"controller": name, "kind": controller.kind, "options": controller.options_dict(),
            "start": start.isoformat(), "end": end.isoformat(), "dt": dt, "seed": seed,
            "sensor_noise": sensor_noise, "building": building.building, "zones": labels,
            "zone_iris": [z.zone for z in zones], "warmup": warmup}
    faults = tuple(faults)
    if faults:  # only then: earlier checkpoints without faults stay valid
        meta["faults"] = fault_meta(faults)
    injectors = [FaultInjector(fz, times) for fz in zone_faults]
    dirs = [out / "zones" / zone_dirname(i, lab) for i, lab in enumerate(labels)]
    zmeta = [{**meta, "zone": z.zone, "label": lab} for z, lab in zip(zones, labels,
                                                                        strict=True)]
    for zd in dirs:
        zd.mkdir(parents=True, exist_ok=True)

    # -- resume ------------------------------------------------------------------------------
    traces = [empty_trace(n) for _ in zones]
    btrace = empty_trace(n)  # the building's: summed power and heat, price, LP time
    k0 = 0
    wall0 = 0.0
    state = load_checkpoint(out, meta=meta, trace=btrace)
    if state is not None:
        k0 = int(state["k"])
        for i, (zd, tr) in enumerate(zip(dirs, traces, strict=True)):
            zs = load_checkpoint(zd, meta=zmeta[i], trace=tr)
            if zs is None or int(zs["k"]) < k0:
                store.close()
                raise LoopError(f"{zd}: zone {labels[i]!r} has no checkpoint at step {k0} (the "
                                "building's); cannot resume")
        for io in ios:
            k_store = io.last_step()
            if k_store < k0:
                store.close()
                raise LoopError(f"{out / 'checkpoint.json'}: checkpoint at step {k0} but the "
                                f"store {redact(timeseries)} holds only {k_store} steps of "
                                f"{io.temp_id}; cannot resume")
            io.skip_before = times[k_store]
        ctrl.restore(state["agent"])
        for inj, st in zip(injectors, state["agent"].get("faults", ()), strict=False):
            inj.restore(st)
        wall0 = float(state.get("wall_s", 0.0))
        log.info("%s: resuming after step %d of %d", name, k0, n)

    def agent_state(snap: dict[str, Any]) -> dict[str, Any]:
        """The controller's state, with the injectors' (``stuck`` readings) when faulted."""
        return {**snap, "faults": [inj.state() for inj in injectors]} if faults else snap

    def kpis_of(k: int, wall: float) -> tuple[dict[str, KPIs], KPIs]:
        zk = {lab: compute_kpis(trace_frame(tr, times, k), dt=dt, floor_area=a, n_c=n_c,
                                wall_s=wall)
              for lab, tr, a in zip(labels, traces, areas, strict=True)}
        return zk, building_kpis(zk, trace=trace_frame(btrace, times, k), dt=dt,
                                 floor_area=float(sum(areas)), wall_s=wall)

    if k0 == n:  # complete: only recompute the KPIs (wall time of the original run)
        store.close()
        timing_path = out / "timing.json"
        timing = (json.loads(timing_path.read_text(encoding="utf-8"))
                  if timing_path.is_file() else {})
        wall0 = float(timing.get("wall_s", wall0))
        zk, total = kpis_of(n, wall0)
        doc = json.loads((out / "kpis.json").read_text(encoding="utf-8")) \
            if (out / "kpis.json").is_file() else {}
        return RunResult(status="done", success=True, message=f"{name}: complete ({n} steps)",
                         controller=name, kpis=total, zones=zk, steps=n, resumed_from=n,
                         wall_s=wall0, run_dir=out, trace_path=out / "trace.npz",
                         kpi_path=out / "kpis.json", timing=timing,
                         defaults=list(doc.get("defaults", [])))

    n_w = int(round(warmup / dt))
    p_start = start - pd.Timedelta(seconds=n_w * dt)
    status, message = "done", f"{name}: {n} steps, {nz} zones"
    t_plant = t_ctrl = 0.0
    rss: list[list[float]] = []
    k = k0
    stop = n if max_steps is None else min(n, k0 + max_steps)
    try:
        plant_obj, actuated_gains = _build_plant(plant, building, start=p_start, end=end,
                                                 dt=dt, data_dir=data_dir, source=source)
    except BaseException:
        store.close()
        raise
    defaults = [dict(d) for d in (getattr(plant_obj, "defaults", None) or ())]
    try:
        with plant_obj as pl:
            order = _plant_order(pl.zones, building)
            m = pl.reset(p_start)
            if n_w:
                m = _warm_up(pl, m, building, order, start=p_start, n=n_w, data_dir=data_dir,
                             actuated_gains=actuated_gains)
            q_int_w = np.array([d.q_int[:n] * a for d, a in zip(dists, areas, strict=True)])

            def plant_step(u_zones: Sequence[np.ndarray], i: int) -> Any:
                q = np.zeros(len(pl.zones))
                qi = np.zeros(len(pl.zones))
                for zi in range(nz):
                    q[order[zi]] = float(acts[zi].gain @ u_zones[zi])
                    qi[order[zi]] = q_int_w[zi, i]
                return pl.step(q_hvac=tuple(q), q_int=tuple(qi) if actuated_gains else None)

            t_true = np.array([float(m.t_zones[j]) for j in order])
            if k0:  # replay the recorded commands through the plant
                cmds = [io.read_commands(k0) for io in ios]
                for zi, c in enumerate(cmds):
                    if not np.isfinite(c).all():
                        raise LoopError(f"{name}: the store lacks commands of zone "
                                        f"{labels[zi]!r} before step {k0}; cannot replay for "
                                        "resumption")
                for i in range(k0):
                    m = plant_step([c[i] for c in cmds], i)
                t_true = np.array([float(m.t_zones[j]) for j in order])
                for zi in range(nz):
                    if not math.isclose(t_true[zi], traces[zi]["t_zone"][k0 - 1], abs_tol=1e-6):
                        raise LoopError(f"{name}: replaying {k0} steps gave {t_true[zi]:.6f} "
                                        f"degC in zone {labels[zi]!r}, the trace has "
                                        f"{traces[zi]['t_zone'][k0 - 1]:.6f}; the plant is "
                                        "not deterministic, cannot resume")
            for k in range(k0, stop):
                t_k = times[k]
                t_meas = t_true + noise[:, k]
                if faults:  # each zone's reading after its faults (None: a gap, NaN to the MPC)
                    for zi, inj in enumerate(injectors):
                        r = inj.apply(k, float(t_meas[zi]))
                        t_meas[zi] = math.nan if r is None else r
                for zi, (io, d) in enumerate(zip(ios, dists, strict=True)):
                    if math.isfinite(t_meas[zi]):  # a gap or NaN is not stored
                        io.record_state(k, float(t_meas[zi]))
                    io.add(io.heat_id, t_k, d.extra["band_lower"][k])
                    io.add(io.cool_id, t_k, d.extra["band_upper"][k])
                c0 = _time.perf_counter()
                horizons = [d.horizon(k, n_c) for d in dists] if wants_horizon else None
                if horizons is not None and faults and any(inj.solver_down(k)
                                                           for inj in injectors):
                    # the LP is handed a forecast it must refuse: every zone's solve fails
                    horizons = [dataclasses.replace(h, price=np.full(n_c, np.nan))
                                for h in horizons]
                bdec = ctrl.step(k=k, time=t_k, t_zones=t_meas.copy(), horizons=horizons,
                                 nows=[d.now(k) for d in dists], histories=ios)
                c1 = _time.perf_counter()
                us = [np.asarray(dec.u, dtype=float) for dec in bdec.zones]
                m = plant_step(us, k)
                c2 = _time.perf_counter()
                t_ctrl += c1 - c0
                t_plant += c2 - c1
                t_true = np.array([float(m.t_zones[j]) for j in order])
                ctrl_ms = (c1 - c0) * 1000.0
                p_sum = q_heat = q_cool = 0.0
                for zi, (io, d, dec) in enumerate(zip(ios, dists, bdec.zones, strict=True)):
                    io.record_commands(k, us[zi])
                    if io.occ_id is not None and "occupancy" in d.extra:
                        io.add(io.occ_id, t_k, d.extra["occupancy"][k])
                    record_step(traces[zi], k, act=acts[zi], dist=d, u=us[zi], dec=dec,
                                t_zone=float(t_true[zi]), t_meas=float(t_true[zi]
                                                                       + noise[zi, k + 1]),
                                q_hvac=float(m.q_hvac[order[zi]]), q_int=float(d.q_int[k]),
                                ctrl_ms=ctrl_ms, stale=bool(dec.stale))
                    p_sum += traces[zi]["p_el"][k]
                    q_heat += traces[zi]["q_heat"][k]
                    q_cool += traces[zi]["q_cool"][k]
                btrace["p_el"][k] = p_sum
                btrace["q_heat"][k] = q_heat
                btrace["q_cool"][k] = q_cool
                btrace["q_hvac"][k] = float(np.sum(m.q_hvac))
                btrace["price"][k] = dists[0].price[k]
                btrace["t_amb"][k] = dists[0].t_amb[k]
                btrace["solve_ms"][k] = bdec.solve_ms
                btrace["ctrl_ms"][k] = ctrl_ms
                btrace["solver_failed"][k] = any(dec.status == "solver-failed"
                                                 for dec in bdec.zones)
                if (k + 1) % flush_every == 0:
                    for io in ios:
                        io.flush()
                if (k + 1) % checkpoint_every == 0 or k + 1 == n:
                    flushed = [io.flush(final=k + 1 == n) for io in ios]
                    if all(flushed):  # a checkpoint only when the store holds every step
                        rss.append([k + 1, rss_mb()])
                        wall = wall0 + _time.perf_counter() - t_wall
                        for zi in range(nz):  # the zones first: the building's k is theirs
                            save_checkpoint(dirs[zi], k=k + 1, trace=traces[zi], state=None,
                                            meta=zmeta[zi], wall=wall)
                        snap = ctrl.state()
                        save_checkpoint(out, k=k + 1, trace=btrace, state=agent_state(snap),
                                        meta=meta, wall=wall)
                        ctrl.restore(json.loads(json.dumps(snap)))  # as a resumed run will
                if progress is not None and ((k + 1) % 96 == 0 or k + 1 == stop):
                    progress(name, k + 1, n)
            k = stop
            for io in ios:
                io.flush(final=True)
            if k < n:
                wall = wall0 + _time.perf_counter() - t_wall
                for zi in range(nz):
                    save_checkpoint(dirs[zi], k=k, trace=traces[zi], state=None,
                                    meta=zmeta[zi], wall=wall)
                save_checkpoint(out, k=k, trace=btrace, state=agent_state(ctrl.state()),
                                meta=meta, wall=wall)
    except (StoreOutage, PlantError) as exc:
        last = checkpoint_step(out)
        status = "stopped"
        message = (f"{name}: stopped at step {k}: {exc}; the last checkpoint is at step {last} "
                   f"(semantic-mpc run --resume {out.parent.parent})")
        log.error(message)
    except SemanticMPCError as exc:
        status, message = "failed", f"{name}: step {k}: {exc}"
        log.error(message)
    finally:
        try:
            store.close()
        except SemanticMPCError as exc:
            log.warning("%s: closing the time-series store: %s", name, exc)
    wall = wall0 + _time.perf_counter() - t_wall
    zk, total = kpis_of(k, wall)
    for zd, lab, kp in zip(dirs, labels, zk.values(), strict=True):
        (zd / "kpis.json").write_text(json.dumps({"controller": name, "zone": lab,
                                                 **kp.to_dict()}, indent=2), encoding="utf-8")
    doc = {"controller": name, "kind": controller.kind, "options": controller.options_dict(),
           "building": building.building, **total.to_dict(),
           "zones": {lab: kp.to_dict() for lab, kp in zk.items()},
           "couplings": [{"a": labels[c.a], "b": labels[c.b], "h": c.h, "source": c.source}
                         for c in building.couplings],
           "power_limit": building.power_limit, "defaults": defaults}
    kpi_path = out / "kpis.json"
    kpi_path.write_text(json.dumps(doc, indent=2, default=str), encoding="utf-8")
    timing = {"wall_s": wall, "plant_s": t_plant, "controller_s": t_ctrl,
              "store_write_s": sum(io.t_write for io in ios),
              "store_read_s": sum(io.t_read for io in ios),
              "store_writes": float(sum(io.n_writes for io in ios)),
              "store_reads": float(sum(io.n_reads for io in ios)),
              "points_read": float(sum(io.points_read for io in ios)), "rss_mb": rss}
    (out / "timing.json").write_text(json.dumps(timing, indent=2), encoding="utf-8")
    if status == "done" and k < n:
        status, message = "partial", f"{name}: stopped after {k} of {n} steps (resumable)"
    said = [f"{v} {key}" for key, v in {"solver failures": total.solver_failures,
                                        "fallback steps": total.fallback_steps,
                                        "SI failures": total.si_failures,
                                        "sensor-fault steps": total.sensor_fault_steps
                                        }.items() if v]
    if said:
        message += "; " + ", ".join(said)
    return RunResult(status=status, success=status not in ("failed", "stopped"),
                     message=message, controller=name, kpis=total, zones=zk, steps=k,
                     resumed_from=k0, wall_s=wall, run_dir=out, trace_path=out / "trace.npz",
                     kpi_path=kpi_path, timing=timing, defaults=defaults)
