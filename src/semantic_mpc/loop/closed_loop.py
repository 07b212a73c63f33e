"""One controller in closed loop against one plant (:func:`run_closed_loop`).

::

    TimeseriesStore ◀── measurements, commands ── loop ── u ──▶ plant
          └── SI window (in memory, extended from the store) ──▶ controller

Each step the loop writes the measured zone temperature, the set-points and the occupancy
under the graph's sensor IDs and the commands under the actuator IDs, asks the controller
(:mod:`semantic_mpc.control.controller`) for the commands, and steps the plant. Resumable:
every ``checkpoint_every`` steps the store is flushed and the controller's state and the trace
are checkpointed (:mod:`semantic_mpc.loop.checkpoint`); a re-run continues after the last
step both hold, replaying the recorded commands through the (deterministic) plant. Sensor
noise is drawn once per run from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.control.controller import make_controller
from semantic_mpc.control.families import controller_family
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import ConfigError, LoopError, PlantError, SemanticMPCError
from semantic_mpc.loop.checkpoint import (
    empty_trace,
    load_checkpoint,
    save_checkpoint,
    trace_frame,
)
from semantic_mpc.loop.disturbances import run_disturbances
from semantic_mpc.loop.experiment import ControllerConfig, PlantConfig
from semantic_mpc.loop.faults import FaultInjector, fault_meta, faults_by_zone
from semantic_mpc.loop.kpi import KPIs, compute_kpis
from semantic_mpc.loop.stale_fallback import StaleReadFallback, plant_fallback, plant_stale_s
from semantic_mpc.loop.steptrace import ZoneActuators, record_step
from semantic_mpc.loop.steptrace import checkpoint_step as _checkpoint_step
from semantic_mpc.loop.steptrace import redact as _redact
from semantic_mpc.loop.steptrace import rss_mb as _rss_mb
from semantic_mpc.loop.storeio import StoreIO, StoreOutage, open_store
from semantic_mpc.plant.base import Command

__all__ = ["ProgressCallback", "RunResult", "run_closed_loop"]

log = logging.getLogger(__name__)

ProgressCallback = Callable[[str, int, int], None]


@dataclass(kw_only=True)
class RunResult:
    """One controller's closed-loop run."""

    status: str  # "done", "partial", "failed"
    success: bool
    message: str
    controller: str
    kpis: KPIs | None = None
    steps: int = 0
    resumed_from: int = 0
    wall_s: float = 0.0
    run_dir: Path | None = None
    trace_path: Path | None = None
    kpi_path: Path | None = None
    timing: dict[str, Any] = field(default_factory=dict)
    #: a building run (:func:`~semantic_mpc.loop.building_loop.run_building_loop`): each
    #: zone's KPIs by label (``kpis`` holds the building totals) and the values the plant
    #: generator assumed ({"what", "where", "value", "why"} or the plant's own keys)
    zones: dict[str, KPIs] = field(default_factory=dict)
    defaults: list[dict[str, Any]] = field(default_factory=list)


def _warm_up(pl: Any, m: Any, setup: ControllerSetup, *, start: pd.Timestamp, n: int,
             data_dir: Path | None, actuated_gains: bool) -> Any:
    """Drive the plant for n steps from ``start`` with the rbc-setback baseline."""
    from semantic_mpc.control.rbc import RuleBasedController
    from semantic_mpc.forecast.service import forecast

    fc = forecast(setup, start, n * setup.dt, data_dir=data_dir)
    q_int = fc["q_int"].to_numpy(float) * setup.floor_area
    rbc = RuleBasedController(setup, mode="setback")
    gain = np.array([a.efficiency * a.q_max for a in setup.actuators])
    for i in range(n):
        u = np.asarray(rbc.step(time=fc.index[i], t_zone=float(m.t_zone)), dtype=float)
        m = pl.step(q_hvac=float(gain @ u), q_int=float(q_int[i]) if actuated_gains else None,
                    command=Command(u=tuple(float(x) for x in u), baseline=True))  # field plants
    return m


def _applied(m: Any, u: np.ndarray) -> np.ndarray:
    """The actuator shares a plant reports it applied (``extras["u_0"]`` ..., e.g. a BOPTEST
    case whose local thermostat tracked set-points), else the commanded ``u``."""
    if "u_0" not in m.extras:
        return u
    return np.array([m.extras.get(f"u_{i}", u[i]) for i in range(len(u))], dtype=float)


def _build_plant(plant: PlantConfig | Callable[..., Any], setup: ControllerSetup, *,
                 start: pd.Timestamp, end: pd.Timestamp, dt: float,
                 data_dir: Path | None, building: Any) -> tuple[Any, bool]:
    if isinstance(plant, PlantConfig):
        from semantic_mpc.plant.registry import PlantContext, make_plant, plant_kind

        obj = make_plant(plant.kind, plant.options, start=start, end=end, dt=dt,
                         context=PlantContext(setup=setup, data_dir=data_dir,
                                              building=building))
        return obj, plant_kind(plant.kind).actuated_gains(plant.options)
    return plant(start=start, end=end, dt=dt), True


class _PlantAccess:
    """What a ``needs_plant`` controller (``mpc-oracle``) reads from the plant, by loop step:
    the plant's state, its linear model and its disturbance increments with the internal gains
    the loop applies (``q_int_w`` [W] per loop step, None = the plant's own schedule)."""

    def __init__(self, plant: Any, *, offset: int, q_int_w: np.ndarray | None) -> None:
        self._plant = plant
        self._offset = offset  # plant steps before loop step 0 (the warm-up)
        self._q = q_int_w

    @property
    def state(self) -> np.ndarray:
        return np.asarray(self._plant.state, dtype=float)

    def linear_model(self, m: int) -> Any:
        return self._plant.linear_model(m)

    def disturbance_increments(self, k: int, n: int) -> np.ndarray:
        q = None if self._q is None else self._q[k:k + n]
        return np.asarray(self._plant.disturbance_increments(self._offset + k, n, q_int=q))


_PLANT_ACCESS = ("state", "linear_model", "disturbance_increments")


def _attach_plant(ctrl: Any, controller: ControllerConfig, plant: PlantConfig | Callable[..., Any],
                  plant_obj: Any, *, offset: int, q_int_w: np.ndarray | None) -> None:
    """Give a ``needs_plant`` controller the plant's model and state; ConfigError naming the
    controller and the plant kind when the plant cannot give them."""
    fam = controller_family(controller.family)
    if fam is None or not fam.needs_plant:
        return
    missing = [a for a in _PLANT_ACCESS if not hasattr(plant_obj, a)]
    if missing:
        kind = plant.kind if isinstance(plant, PlantConfig) else type(plant_obj).__name__
        raise ConfigError(f"controller {controller.name!r} ({controller.kind}) needs the plant's "
                          f"own linear model and state, but plant kind {kind!r} cannot give "
                          f"them (no {missing[0]}); use plant.kind = 'rc' (the reference RC "
                          "plant) for it")
    ctrl.attach_plant(_PlantAccess(plant_obj, offset=offset, q_int_w=q_int_w))


def run_closed_loop(
    *,
    setup: ControllerSetup,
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
    building: Any = None,
    faults: tuple[Any, ...] = (),
    store_outage_limit: float = 300.0,
) -> RunResult:
    """Run one controller in closed loop against a plant; return its :class:`RunResult`.

    Args:
        setup: the zone's controller setup (from the graph).
        controller: the controller and its typed options (``loop.experiment.PRESETS``).
        plant: a :class:`PlantConfig` (built through the plant registry), or a factory
            ``f(start=, end=, dt=) -> Plant``.
        timeseries: the time-series store URL of this run (its own database).
        start, end: the simulated period [start, end) (UTC).
        out: the run's folder (checkpoint, trace, KPIs).
        seed: seeds the sensor noise (and noisy forecasts unless the controller sets one).
        sensor_noise: standard deviation [K] of the noise on the measured zone temperature.
        data_dir: folder that relative forecast sources in the graph are taken from.
        checkpoint_every: steps between checkpoints (store flush + state).
        flush_every: steps between batched store writes (the store is also flushed before
            every window read, so the SI always sees every sample).
        warmup: seconds of plant warm-up before ``start`` under the ``rbc-setback`` baseline
            (as BOPTEST warms its test cases up): the same for every controller, nothing
            stored, no KPIs.
        progress: ``f(controller, steps_done, steps_total)``, called every few steps.
        max_steps: stop after this many steps in this call (for tests of resumption).
        building: the experiment's building source, passed on to the plant factory.
        faults: injected sensor faults (:mod:`semantic_mpc.loop.faults`); one that names a
            ``zone`` other than this run's is a ConfigError.
        store_outage_limit: seconds the time-series store may stay unreachable (points are
            buffered meanwhile) before the run stops with its last consistent checkpoint.

    Never raises for failures inside the loop: returns ``success=False`` with the reason.
    Configuration errors (missing sensor IDs, bad plant) are raised as SemanticMPCError.
    """
    t_wall = _time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = controller.name
    opts = controller.options
    if opts is not None and hasattr(opts, "apply"):
        setup = opts.apply(setup)
    if any(getattr(f, "zone", None) is not None for f in faults):  # must name this zone
        label = getattr(building, "zone", None) or setup.zone
        faults_by_zone(faults, [(str(label), setup.zone)])
    dt = setup.dt
    n = int(round((end - start).total_seconds() / dt))
    times = pd.date_range(start, periods=n + 1, freq=pd.Timedelta(seconds=dt))
    dist = run_disturbances(setup, start=start, n=n,
                            forecast_mode=getattr(opts, "forecast_mode", "perfect"),
                            forecast_seed=getattr(opts, "forecast_seed", None), seed=seed,
                            data_dir=data_dir)
    store = open_store(timeseries)
    io = StoreIO(store, setup=setup, times=times, disturbances=dist,
                 name=f"time-series store {_redact(timeseries)}", outage_limit=store_outage_limit)
    ctrl = make_controller(controller.family, setup, options=opts)
    setpoint_mode = getattr(opts, "command_mode", "power") == "setpoint"
    family = controller_family(controller.family) if controller.family != "mpc" else None
    wants_horizon = controller.family == "mpc" or bool(family and family.needs_horizon)
    n_c = setup.n_c
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, sensor_noise, n + 1) if sensor_noise > 0 else np.zeros(n + 1)
    act = ZoneActuators.of(setup)
    gain = act.gain
    area = setup.floor_area
    band_lo, band_hi = dist.extra["band_lower"], dist.extra["band_upper"]
    meta = {"controller": name, "kind": controller.kind, "options": controller.options_dict(),
            "start": start.isoformat(), "end": end.isoformat(), "dt": dt, "seed": seed,
            "sensor_noise": sensor_noise, "zone": setup.zone, "warmup": warmup,
            "faults": fault_meta(faults)}
    injector = FaultInjector(tuple(faults), times)

    def saved(snap: dict[str, Any]) -> dict[str, Any]:
        """The controller's state, with the readings the ``stuck`` faults hold (a resume
        inside a stuck fault repeats the reading from the fault's start, not its own)."""
        return {**snap, "fault_injector": injector.state()} if faults else snap

    # -- resume ------------------------------------------------------------------------------
    trace = empty_trace(n)
    k0 = 0
    wall0 = 0.0  # wall time of earlier calls (resumed runs)
    state = load_checkpoint(out, meta=meta, trace=trace)
    if state is not None:
        k_store = io.last_step()
        k0 = int(state["k"])
        if k_store < k0:
            raise LoopError(f"{out / 'checkpoint.json'}: checkpoint at step {k0} but the store "
                            f"{timeseries} holds only {k_store} steps; cannot resume")
        # steps k0 .. k_store-1 are recomputed (deterministic) but not written again
        io.skip_before = times[k_store]
        agent = dict(state["agent"])
        held = agent.pop("fault_injector", None)  # the readings 'stuck' faults hold
        ctrl.restore(agent)
        if held is not None:
            injector.restore(held)
        wall0 = float(state.get("wall_s", 0.0))
        log.info("%s: resuming after step %d of %d", name, k0, n)
    if k0 == n:  # complete: only recompute the KPIs (wall time of the original run)
        store.close()
        timing_path = out / "timing.json"
        timing = (json.loads(timing_path.read_text(encoding="utf-8"))
                  if timing_path.is_file() else {})
        wall0 = float(timing.get("wall_s", wall0))  # the original run's, to its very end
        kpis = compute_kpis(trace_frame(trace, times, n), dt=dt, floor_area=area,
                            n_c=n_c, wall_s=wall0)
        done = (json.loads((out / "kpis.json").read_text(encoding="utf-8"))
                if (out / "kpis.json").is_file() else {})
        return RunResult(status="done", success=True, message=f"{name}: complete ({n} steps)",
                         controller=name, kpis=kpis, steps=n, resumed_from=n, wall_s=wall0,
                         run_dir=out, trace_path=out / "trace.npz", kpi_path=out / "kpis.json",
                         timing=timing, defaults=list(done.get("defaults", [])))

    n_w = int(round(warmup / dt))
    p_start = start - pd.Timedelta(seconds=n_w * dt)
    status, message = "done", f"{name}: {n} steps"
    t_plant = t_ctrl = 0.0
    rss: list[list[float]] = []  # [step, resident memory MB] at each checkpoint
    k = k0
    stop = n if max_steps is None else min(n, k0 + max_steps)
    try:
        plant_obj, actuated_gains = _build_plant(plant, setup, start=p_start, end=end, dt=dt,
                                                 data_dir=data_dir, building=building)
        try:
            _attach_plant(ctrl, controller, plant, plant_obj, offset=n_w,
                          q_int_w=dist.q_int * area if actuated_gains else None)
        except BaseException:
            plant_obj.close()
            raise
    except BaseException:
        store.close()
        raise
    try:
        with plant_obj as pl:
            m = pl.reset(p_start)
            if n_w:
                m = _warm_up(pl, m, setup, start=p_start, n=n_w, data_dir=data_dir,
                             actuated_gains=actuated_gains)
            t_true = float(m.t_zone)
            # the plant's own points (a field plant's powers and weather) stored by their IDs
            measured = dict(getattr(pl, "measured_points", None) or {})
            stale_fb = StaleReadFallback(setup)
            theta_in_force: Any = None
            if k0:  # replay the recorded commands through the plant
                cmds = io.read_commands(k0)
                if not np.isfinite(cmds).all():
                    raise LoopError(f"{name}: the store lacks commands before step {k0}; "
                                    "cannot replay for resumption")
                for i in range(k0):
                    m = pl.step(q_hvac=float(cmds[i] @ gain),
                                q_int=dist.q_int[i] * area if actuated_gains else None,
                                command=Command(u=tuple(float(x) for x in cmds[i])))
                t_true = float(m.t_zone)
                if not math.isclose(t_true, trace["t_zone"][k0 - 1], abs_tol=1e-6):
                    raise LoopError(f"{name}: replaying {k0} steps gave {t_true:.6f} degC, the "
                                    f"trace has {trace['t_zone'][k0 - 1]:.6f}; the plant is not "
                                    "deterministic, cannot resume")
            for k in range(k0, stop):
                t_k = times[k]
                t_meas = t_true + noise[k]
                reading = injector.apply(k, t_meas) if faults else t_meas
                age = plant_stale_s(m)  # > 0: the plant's read failed, the value is its last
                if reading is not None and math.isfinite(reading) and age == 0.0:
                    io.record_state(k, reading)  # a gap, NaN or stale value is not stored
                io.add(io.heat_id, t_k, band_lo[k])  # the set-points in force at t_k
                io.add(io.cool_id, t_k, band_hi[k])
                c0 = _time.perf_counter()
                horizon = dist.horizon(k, n_c) if wants_horizon else None
                if horizon is not None and faults and injector.solver_down(k):
                    horizon = dataclasses.replace(horizon, price=np.full(n_c, np.nan))
                if plant_fallback(m):  # reads older than the plant's staleness limit
                    if not stale_fb.active:
                        log.warning("%s: step %d: the plant's reads are %g s old; the loop's "
                                    "rule-based fallback takes over", name, k, age)
                        stale_fb.engage(t_zone=t_true, theta=theta_in_force)
                    dec = stale_fb.step(k=k, time=t_k, now=dist.now(k), age_s=age)
                    observe = getattr(ctrl, "observe", None)
                    if observe is not None:  # the controller's model follows the gap
                        observe(k=k, time=t_k, u=dec.u, now=dist.now(k))
                else:
                    if stale_fb.active:
                        log.warning("%s: step %d: reads are back; the controller takes over "
                                    "again", name, k)
                        stale_fb.release()
                    dec = ctrl.step(k=k, time=t_k,
                                    t_zone=math.nan if reading is None else reading,
                                    horizon=horizon, now=dist.now(k), history=io)
                    theta_in_force = dec.theta
                c1 = _time.perf_counter()
                u = dec.u
                q_hvac = float(gain @ u)
                q_int = float(dist.q_int[k])
                # set-points go to the plant only in setpoint command mode (Command's contract;
                # an RBC reports the set-points it tracks in every mode)
                sp = dec.setpoints if setpoint_mode else None
                cmd = Command(u=tuple(float(x) for x in u),
                              t_set_heat=None if sp is None else sp[0],
                              t_set_cool=None if sp is None else sp[1])
                m = pl.step(q_hvac=q_hvac, q_int=q_int * area if actuated_gains else None,
                            command=cmd)
                c2 = _time.perf_counter()
                u = _applied(m, u)  # the shares the plant applied, where it reports them
                io.record_commands(k, u)
                if measured and plant_stale_s(m) == 0.0:  # values of step k, read fresh
                    for attr, ident in measured.items():
                        io.add(ident, t_k, float(getattr(m, attr)))
                t_ctrl += c1 - c0
                t_plant += c2 - c1
                t_true = float(m.t_zone)
                if io.occ_id is not None and "occupancy" in dist.extra:
                    io.add(io.occ_id, t_k, dist.extra["occupancy"][k])
                record_step(trace, k, act=act, dist=dist, u=u, dec=dec, t_zone=t_true,
                            t_meas=t_true + noise[k + 1], q_hvac=float(m.q_hvac), q_int=q_int,
                            ctrl_ms=(c1 - c0) * 1000.0, stale=dec.stale or age > 0.0)
                if (k + 1) % flush_every == 0:
                    io.flush()
                if ((k + 1) % checkpoint_every == 0 or k + 1 == n) and io.flush(
                        final=k + 1 == n):
                    # a checkpoint only when the store holds every step before it (a resume
                    # replays the plant from the store's commands)
                    rss.append([k + 1, _rss_mb()])
                    snap = ctrl.state()
                    save_checkpoint(out, k=k + 1, trace=trace, state=saved(snap), meta=meta,
                                    wall=wall0 + _time.perf_counter() - t_wall)
                    # a checkpoint is a restart point: continue from the saved state, as a
                    # resumed run will (bit-identical continuation, docs/control.md)
                    ctrl.restore(json.loads(json.dumps(snap)))
                if progress is not None and ((k + 1) % 96 == 0 or k + 1 == stop):
                    progress(name, k + 1, n)
            k = stop
            io.flush(final=True)
            if k < n:
                save_checkpoint(out, k=k, trace=trace, state=saved(ctrl.state()), meta=meta,
                                wall=wall0 + _time.perf_counter() - t_wall)
    except (StoreOutage, PlantError) as exc:  # the run can continue later: say how
        last = _checkpoint_step(out)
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
        except SemanticMPCError as exc:  # a store that is gone cannot be closed cleanly
            log.warning("%s: closing %s: %s", name, io.name, exc)
    wall = wall0 + _time.perf_counter() - t_wall
    kpis = compute_kpis(trace_frame(trace, times, k), dt=dt, floor_area=area, n_c=n_c,
                        wall_s=wall)
    kpi_path = out / "kpis.json"
    doc = {"controller": name, "kind": controller.kind, "options": controller.options_dict(),
           **kpis.to_dict()}
    plant_kpis = getattr(plant_obj, "boptest_kpis", None)  # the plant's own (BOPTEST /kpi)
    if plant_kpis is not None:
        doc["plant_kpis"] = plant_kpis
    # the values a generated plant assumed (energyplus-graph), as the building loop lists them
    defaults = [dict(d) for d in (getattr(plant_obj, "defaults", None) or ())]
    if defaults:
        doc["defaults"] = defaults
    kpi_path.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    timing = {"wall_s": wall, "plant_s": t_plant, "controller_s": t_ctrl,
              "store_write_s": io.t_write, "store_read_s": io.t_read,
              "store_writes": float(io.n_writes), "store_reads": float(io.n_reads),
              "points_read": float(io.points_read), "rss_mb": rss}
    if hasattr(ctrl, "policy"):
        timing["si_s"] = float(ctrl.policy.si_time)
    (out / "timing.json").write_text(json.dumps(timing, indent=2), encoding="utf-8")
    if status == "done" and k < n:
        status, message = "partial", f"{name}: stopped after {k} of {n} steps (resumable)"
    faults_seen = {"solver failures": kpis.solver_failures, "fallback steps": kpis.fallback_steps,
                   "stale steps": kpis.stale_steps, "SI failures": kpis.si_failures,
                   "sensor-fault steps": kpis.sensor_fault_steps}
    said = [f"{v} {key}" for key, v in faults_seen.items() if v]
    if said:  # a run with failures says so in its summary line
        message += "; " + ", ".join(said)
    return RunResult(status=status, success=status not in ("failed", "stopped"),
                     message=message,
                     controller=name, kpis=kpis, steps=k, resumed_from=k0, wall_s=wall,
                     run_dir=out, trace_path=out / "trace.npz", kpi_path=kpi_path,
                     timing=timing, defaults=defaults)
