"""One economic MPC for all controlled zones of a building (issue 15): a single LP over the
zones, coupled through the interzone conductances of the graph, with each zone's own
event-triggered identification.

The zones' models are the paper's 1R1C (eq. 2) -- or the two-state model --, one per zone,
joined by the conductances
``H_ab`` [W/K] of :class:`~semantic_mpc.control.building.BuildingSetup`::

    C_a dT_a/dt = (T_amb - T_a)/R_a + sum_b H_ab (T_b - T_a) + alpha_a S_a + A_a q_int,a
                  + sum_{j in a} eta_j Q_j u_j

which is linear, so the building is one :class:`~semantic_mpc.control.statespace.LinearModel`
with a state per zone, discretised exactly (zero-order hold, :func:`coupled_rc1`), and the MPC
stays an LP (:class:`~semantic_mpc.control.mpc.EconomicMPC` with ``ny`` = zones outputs, each
bounded by its own zone's comfort band, and an optional building power-limit row).

Identification stays per zone: each zone keeps its own :class:`MPCController` (sensor guard,
one-step errors, trigger, SI policy, fallback chain) and identifies its own θ = (R, C, α) with
the heat that flowed in from its neighbours counted as a known input (the couplings' values
stay the graph's): with the measured neighbour temperatures the flow
``sum_b H_ab (T_b - T_a)`` is known at every past step, and it enters the zone's 1R1C exactly
as heat delivered to the air does. A zone whose θ changes changes the building model in place
(``EconomicMPC.set_model``).

The single-zone case is the special case: one zone and no coupling give the 1R1C's
``(a, b)`` (to the last bits of ``expm``); a building of one zone is run by the single-zone
controller in the loop, as before.

Zones may also be two-state (air + mass, :mod:`semantic_mpc.control.rc2`, each with its
Kalman filter and optional disturbance state): :func:`coupled_model` joins any zones'
continuous blocks air to air. Back-off in the building LP is the graph's fixed margins per
side (the first zone's); 'quantile'/'horizon' back-off and the set-point command mode are
single-zone features and replaced or refused here with a message.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any, Protocol

import numpy as np

from semantic_mpc.control.building import BuildingSetup, Coupling
from semantic_mpc.control.controller import (
    ControlDecision,
    Controller,
    Disturbance,
    History,
    Horizon,
    MPCController,
    Window,
    make_controller,
)
from semantic_mpc.control.mpc import EconomicMPC, MPCOptions, MPCResult
from semantic_mpc.control.options import MPCControllerOptions
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.control.statespace import LinearModel
from semantic_mpc.errors import ConfigError, ValidationError

__all__ = ["BuildingController", "BuildingDecision", "BuildingMPCController",
           "BuildingSetup", "Coupling", "PerZoneController", "ZoneBlock", "building_lp_setup",
           "coupled_model", "coupled_rc1", "make_building_controller", "rc1_block"]


#: entries of the discretised coupled model smaller than this share of their column's largest
#: are dropped: the matrix exponential couples every zone with every other (k zones apart by
#: about (H dt / C)^k / k!, 2e-9 at k = 3 for a 50 W/K wall between Case 600 zones at 5 min),
#: which would make the LP's dynamics rows dense in the zones; dropped entries change a
#: step's prediction by less than 1e-12 of the kept ones (``bench mpc --zones``)
DROP_BELOW = 1e-12


def _sparsify(m: np.ndarray, tol: float) -> np.ndarray:
    scale = np.abs(m).max(axis=0, keepdims=True)
    return np.where(np.abs(m) >= tol * scale, m, 0.0)


@dataclass(frozen=True, kw_only=True)
class ZoneBlock:
    """One zone's continuous-time model for :func:`coupled_model`: ``dx/dt = a x + g u``,
    ``u = [q_air W, T_amb degC, Q_int W, S]``; ``air`` the index of the air state (where the
    actuators, the interzone flows and the reading are), ``c_air`` [J/K] the air node's
    capacity; ``disturbance`` an integrating disturbance state on the air (offset-free,
    :func:`~semantic_mpc.control.statespace.with_disturbance`) after the zone's states, carried
    ``disturbance_decay`` per step (1: integrating; below 1: fading, ``disturbance_decay_h``)."""

    a: np.ndarray
    g: np.ndarray
    air: int = 0
    c_air: float = 1.0
    disturbance: bool = False
    disturbance_decay: float = 1.0

    @property
    def nx(self) -> int:
        return int(np.asarray(self.a).shape[0]) + (1 if self.disturbance else 0)


def rc1_block(theta: Any) -> ZoneBlock:
    """The paper's 1R1C (R [K/W], C [J/K], alpha) as a :class:`ZoneBlock`."""
    r, c, alpha = (float(x) for x in theta)
    return ZoneBlock(a=np.array([[-1.0 / (r * c)]]),
                     g=np.array([[1.0 / c, 1.0 / (r * c), 1.0 / c, alpha / c]]), c_air=c)


def coupled_model(blocks: Sequence[ZoneBlock], h: Any, dt: float, actuator_zone: Any, *,
                  names: Sequence[str] = (), drop_below: float = DROP_BELOW
                  ) -> tuple[LinearModel, np.ndarray]:
    """The zones of ``blocks`` joined air to air by ``h`` (nz, nz) [W/K] (symmetric, zero
    diagonal), discretised at ``dt`` [s] by the matrix exponential (zero-order hold, exact);
    ``actuator_zone[j]`` the zone actuator j heats. The states are the zones' states in
    order (each zone's disturbance state after its own); the outputs the zones' air.

    Returns the model (``b`` per W delivered, ``e`` None) and ``g`` (nx, 3 nz): the
    disturbance increment of a step is ``g @ d``, ``d = [T_amb, Q_int,1, S_1, T_amb, Q_int,2,
    S_2, ...]`` held over the step (Q_int in W). Entries below ``drop_below`` of their
    column's largest are zeroed (:data:`DROP_BELOW`; 0 keeps the dense exponential).
    """
    from scipy.linalg import expm

    nz = len(blocks)
    hm = np.asarray(h, dtype=float).reshape(nz, nz)
    if not (np.allclose(hm, hm.T) and np.all(hm >= 0) and np.all(np.diag(hm) == 0)):
        raise ValidationError("h: expected a symmetric, non-negative coupling matrix with a "
                              "zero diagonal [W/K]")
    act = np.asarray(actuator_zone, dtype=int)
    if act.size and (act.min() < 0 or act.max() >= nz):
        raise ValidationError(f"actuator_zone: zone indices must be in 0..{nz - 1}, got "
                              f"{act.tolist()!r}")
    sizes = [int(np.asarray(b.a).shape[0]) for b in blocks]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    n = int(off[-1])
    air = np.array([off[z] + blocks[z].air for z in range(nz)])
    a_c = np.zeros((n, n))
    m = act.size
    inputs = np.zeros((n, m + 3 * nz))
    for z, blk in enumerate(blocks):
        sl = slice(off[z], off[z + 1])
        a_c[sl, sl] = np.asarray(blk.a, dtype=float)
        g = np.asarray(blk.g, dtype=float)
        inputs[sl, m + 3 * z:m + 3 * z + 3] = g[:, 1:4]
        for j in np.flatnonzero(act == z):
            inputs[sl, j] = g[:, 0]
    for za in range(nz):
        for zb in np.flatnonzero(hm[za]):
            k = hm[za, zb] / blocks[za].c_air
            a_c[air[za], air[za]] -= k
            a_c[air[za], air[zb]] += k
    aug = np.zeros((n + inputs.shape[1], n + inputs.shape[1]))
    aug[:n, :n] = a_c * dt
    aug[:n, n:] = inputs * dt
    phi = expm(aug)
    a_d, b_d, g_d = phi[:n, :n], phi[:n, n:n + m], phi[:n, n + m:]
    if drop_below > 0 and nz > 1:
        a_d, b_d, g_d = (_sparsify(x, drop_below) for x in (a_d, b_d, g_d))
    # the zones' disturbance states, after each zone's own states: the exponential's states
    # (in zone order) go to rows ``ri`` of the full model
    rows: list[int] = []
    big = sum(b.nx for b in blocks)
    a_full = np.zeros((big, big))
    b_full = np.zeros((big, m))
    g_full = np.zeros((big, 3 * nz))
    c_full = np.zeros((nz, big))
    pos = 0
    for z, blk in enumerate(blocks):
        k = sizes[z]
        rows.extend(range(pos, pos + k))
        if blk.disturbance:
            d_idx = pos + k
            a_full[pos + blk.air, d_idx] = 1.0
            a_full[d_idx, d_idx] = float(blk.disturbance_decay)
        c_full[z, pos + blk.air] = 1.0
        pos += blk.nx
    ri = np.array(rows)
    a_full[np.ix_(ri, ri)] += a_d
    b_full[ri] = b_d
    g_full[ri] = g_d
    model = LinearModel(a=a_full, b=b_full, c=c_full,
                        names=tuple(names) if names and len(names) == big else ())
    return model, g_full


def coupled_rc1(thetas: Any, h: Any, dt: float, actuator_zone: Any, *,
                names: Sequence[str] = (), drop_below: float = DROP_BELOW
                ) -> tuple[LinearModel, np.ndarray]:
    """The building's coupled 1R1C zones at step ``dt`` [s] (:func:`coupled_model` of
    :func:`rc1_block`): ``thetas`` (nz, 3) the zones' (R [K/W], C [J/K], alpha [m2]); the
    states are the zones' air temperatures, ``g`` (nz, 3 nz)."""
    th = np.atleast_2d(np.asarray(thetas, dtype=float))
    nz = th.shape[0]
    if th.shape != (nz, 3) or not np.all(np.isfinite(th)) or np.any(th[:, :2] <= 0):
        raise ValidationError(f"thetas: expected ({nz}, 3) finite (R > 0, C > 0, alpha), got "
                              f"{th.tolist()!r}")
    return coupled_model([rc1_block(t) for t in th], h, dt, actuator_zone, names=names,
                         drop_below=drop_below)


def building_lp_setup(building: BuildingSetup) -> ControllerSetup:
    """The setup the building's one LP is built from: the first zone's settings (horizon,
    step, penalties) with every zone's actuators, in zone order, and the zones' total floor
    area."""
    z0 = building.zones[0]
    acts = tuple(a for z in building.zones for a in z.actuators)
    return dataclasses.replace(z0, zone=building.building, actuators=acts,
                               floor_area=float(sum(z.floor_area for z in building.zones)),
                               breakdown={"zones": list(building.labels)})


@dataclass(kw_only=True)
class BuildingDecision:
    """What a building's controller decided at one step: a :class:`ControlDecision` per zone
    (its ``u`` = that zone's actuators), the building LP's status and time."""

    zones: list[ControlDecision]
    status: str = "ok"
    solve_ms: float = math.nan
    mpc: MPCResult | None = field(default=None, repr=False)


class BuildingController(Protocol):
    """What the building loop drives (one decision for all zones per step)."""

    building: BuildingSetup

    def step(self, *, k: int, time: datetime, t_zones: Any,
             horizons: Sequence[Horizon] | None = None,
             nows: Sequence[Disturbance] | None = None,
             histories: Sequence[History] | None = None) -> BuildingDecision: ...

    def state(self) -> dict[str, Any]: ...

    def restore(self, state: dict[str, Any]) -> None: ...


def _seq(name: str, value: Sequence[Any] | None, nz: int) -> list[Any]:
    if value is None:
        return [None] * nz
    out = list(value)
    if len(out) != nz:
        raise ValidationError(f"{name}: expected one per zone ({nz}), got {len(out)}")
    return out


class PerZoneController:
    """A controller per zone, each on its own (the building's rule-based baselines: one
    ``rbc-setback`` or ``rbc-tuned`` thermostat per room, as a building has them)."""

    def __init__(self, family: str, building: BuildingSetup, *, options: Any = None) -> None:
        self.building = building
        self.family = family
        self.zones: list[Controller] = [make_controller(family, z, options=options)
                                        for z in building.zones]

    def step(self, *, k: int, time: datetime, t_zones: Any,
             horizons: Sequence[Horizon] | None = None,
             nows: Sequence[Disturbance] | None = None,
             histories: Sequence[History] | None = None) -> BuildingDecision:
        nz = len(self.zones)
        t = np.asarray(t_zones, dtype=float).reshape(-1)
        if t.size != nz:
            raise ValidationError(f"t_zones: expected one reading per zone ({nz}), got {t.size}")
        hz, nw, hs = _seq("horizons", horizons, nz), _seq("nows", nows, nz), \
            _seq("histories", histories, nz)
        decs = [c.step(k=k, time=time, t_zone=float(t[z]), horizon=hz[z], now=nw[z],
                       history=hs[z]) for z, c in enumerate(self.zones)]
        return BuildingDecision(zones=decs, status="ok")

    def state(self) -> dict[str, Any]:
        return {"zones": [c.state() for c in self.zones]}

    def restore(self, state: dict[str, Any]) -> None:
        for c, s in zip(self.zones, state["zones"], strict=True):
            c.restore(s)


class _CoupledHistory:
    """Zone ``z``'s history with the heat that flowed in from its neighbours over each step
    (``Window.q_extra``), from the neighbours' recorded temperatures and the couplings; a step
    where a neighbour's reading is missing counts no flow from that neighbour."""

    def __init__(self, histories: Sequence[History], h: np.ndarray, z: int) -> None:
        self.histories = histories
        self.h = h
        self.z = z

    def window(self, k: int, n: int) -> Window:
        own = self.histories[self.z].window(k, n)
        q = np.zeros(len(own.u))
        t_a = own.t_zone[:-1]
        for b in np.flatnonzero(self.h[self.z]):
            t_b = self.histories[int(b)].window(k, n).t_zone[:-1]
            flow = self.h[self.z, b] * (t_b - t_a)
            q += np.where(np.isfinite(flow), flow, 0.0)
        return dataclasses.replace(own, q_extra=q)


def _zone_result(res: MPCResult, air: int, cols: np.ndarray, x0: float, z: int,
                 gain: np.ndarray, p_max: np.ndarray, price: np.ndarray, dt: float
                 ) -> MPCResult:
    """Zone ``z``'s part of the building LP's result (its air is state ``air``), shaped as a
    single zone's: its own commands, prediction, slacks, power and energy; ``cost`` stays the
    building's."""
    u = res.u[:, cols]
    xs = (res.x_pred[:, air].copy() if res.x_pred is not None
          else np.full(len(u) + 1, math.nan))
    xs[0] = x0
    s_lo = np.asarray(res.slack_lower)
    s_hi = np.asarray(res.slack_upper)
    power = u @ p_max[cols]
    return MPCResult(status=res.status, success=res.success, message=res.message, u=u,
                     t_pred=xs, slack_lower=s_lo[:, z] if s_lo.ndim == 2 else s_lo,
                     slack_upper=s_hi[:, z] if s_hi.ndim == 2 else s_hi, cost=res.cost,
                     energy_cost=float(price[:len(power)] @ power * dt / 3.6e6),
                     energy=float(power.sum() * dt / 3.6e6), power=power,
                     q_hvac=u @ gain[cols], backoff=res.backoff, solve_time=res.solve_time,
                     total_time=res.total_time, iterations=res.iterations,
                     x_pred=xs[:, None])


class BuildingMPCController:
    """One economic MPC for all zones of ``building`` (module docstring), each zone with its
    own event-triggered identification.

    ``options`` are the single-zone controller's (:class:`MPCControllerOptions`), applied to
    every zone; the building's ``power_limit`` becomes the LP's power row.
    """

    def __init__(self, building: BuildingSetup, *,
                 options: MPCControllerOptions | None = None) -> None:
        opts = options or MPCControllerOptions()
        if opts.command_mode != "power":
            raise ConfigError("the building MPC commands actuator powers (command_mode "
                              f"'power'); {opts.command_mode!r} is a single-zone mode")
        model = opts.model
        if model not in (None, "1r1c", "2state"):
            raise ConfigError(f"model: expected '1r1c' or '2state' zones, got {model!r}")
        back_off = opts.back_off
        if isinstance(back_off, str) and back_off.partition(":")[0] in ("quantile", "horizon"):
            back_off = None  # their error records are single-output: the graph's margins
        self.options = dataclasses.replace(opts, back_off=back_off)
        self.building = building
        self.zones = [MPCController(z, options=self.options) for z in building.zones]
        self.labels = building.labels
        self.h = building.coupling_matrix()
        z0 = self.zones[0].setup
        mode = z0.back_off_mode if z0.back_off_mode in ("none", "fixed") else "fixed"
        if mode == "fixed" and z0.back_off_lower == 0.0 and z0.back_off_upper == 0.0:
            mode = "none"
        self.mpc_options = MPCOptions(backoff_mode=mode, backoff_lower=z0.back_off_lower,
                                      backoff_upper=z0.back_off_upper,
                                      move_penalty=z0.move_penalty,
                                      power_limit=building.power_limit,
                                      price_floor=self.options.price_floor)
        self.setup = building_lp_setup(dataclasses.replace(
            building, zones=tuple(c.setup for c in self.zones)))
        self._act_zone = np.array([z for z, c in enumerate(self.zones)
                                   for _ in c.setup.actuators], dtype=int)
        self._cols = [np.flatnonzero(self._act_zone == z) for z in range(len(self.zones))]
        self._thetas = self._theta_matrix()
        lm, self._g = self._coupled()
        # each zone's states in the building's state vector, and its air state
        sizes = [self._block(c).nx for c in self.zones]
        self._state_off = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self._air = np.array([int(np.flatnonzero(lm.c[z])[0]) for z in range(len(self.zones))])
        self.mpc = EconomicMPC(self.setup, options=self.mpc_options, model=lm)
        self.gain = self.mpc.gain
        self.p_max = self.mpc.p_max
        self.n_c = self.mpc.n
        self.areas = np.array([c.setup.floor_area for c in self.zones])

    def _theta_matrix(self) -> np.ndarray:
        """The zones' parameters in force (θ2 for two-state zones, θ for 1R1C), one row each."""
        return np.array([c.theta2 if c.theta2 is not None else c.theta for c in self.zones],
                        dtype=float)

    @staticmethod
    def _block(c: MPCController) -> ZoneBlock:
        if c.theta2 is None:
            return rc1_block(c.theta)
        from semantic_mpc.control.rc2 import continuous2

        a, g = continuous2(c.theta2, c.setup.q_int_air_fraction)
        return ZoneBlock(a=a, g=g, air=0, c_air=float(c.theta2[3]),
                         disturbance=c.options.offset_free,
                         disturbance_decay=c.disturbance_decay)

    def _coupled(self) -> tuple[LinearModel, np.ndarray]:
        return coupled_model([self._block(c) for c in self.zones], self.h, self.setup.dt,
                             self._act_zone)

    def _update_model(self) -> None:
        th = self._theta_matrix()
        if np.array_equal(th, self._thetas):
            return
        lm, self._g = self._coupled()
        self.mpc.set_model(lm)
        self._thetas = th

    def _x0(self, begun: list[tuple[ControlDecision, float | None]],
            horizons: Sequence[Horizon]) -> np.ndarray:
        """The building's state now: each zone's reading (1R1C), or its filter's state
        (two-state, corrected with the reading); a zone without a reading its estimate."""
        x0 = np.empty(int(self._state_off[-1]))
        for z, (c, (_, good)) in enumerate(zip(self.zones, begun, strict=True)):
            sl = slice(self._state_off[z], self._state_off[z + 1])
            if c.kf is not None and c.kf.initialised:
                x0[sl] = c.kf.x
                continue
            t = good if good is not None else c.predicted_next
            if t is None or not math.isfinite(t):
                t = 0.5 * (horizons[z].t_lower[0] + horizons[z].t_upper[0])
            x0[sl] = [t, t, 0.0][:sl.stop - sl.start]
        return x0

    def _disturbance(self, horizons: Sequence[Horizon]) -> np.ndarray:
        """(N_c, nz) increments from every zone's own forecasts."""
        n = self.n_c
        d = np.empty((n, 3 * len(horizons)))
        for z, hz in enumerate(horizons):
            d[:, 3 * z] = np.asarray(hz.t_amb, dtype=float)[:n]
            d[:, 3 * z + 1] = np.asarray(hz.q_int, dtype=float)[:n] * self.areas[z]
            d[:, 3 * z + 2] = np.asarray(hz.solar, dtype=float)[:n]
        if not np.all(np.isfinite(d)):
            raise ValidationError("horizons: non-finite forecast value in a zone's t_amb, "
                                  "q_int or solar")
        return d @ self._g.T

    def _lower(self, c: MPCController, good: float | None, h: Horizon) -> np.ndarray:
        """Zone ``c``'s lower bound over the LP's horizon, with its learned start-of-occupancy
        margin (``warmup_learning``) scored against its good reading ``good``."""
        lo = np.asarray(h.t_lower, dtype=float)[:self.n_c]
        if c.warmup is None:
            return lo
        if good is not None:
            c.warmup.observe(good)
        return c.warmup.lower(lo)

    def step(self, *, k: int, time: datetime, t_zones: Any,
             horizons: Sequence[Horizon] | None = None,
             nows: Sequence[Disturbance] | None = None,
             histories: Sequence[History] | None = None) -> BuildingDecision:
        nz = len(self.zones)
        if horizons is None:
            raise ValidationError("horizons: the building MPC needs every zone's forecasts "
                                  "over N_c steps")
        hz = _seq("horizons", horizons, nz)
        t = np.asarray(t_zones, dtype=float).reshape(-1)
        if t.size != nz:
            raise ValidationError(f"t_zones: expected one reading per zone ({nz}), got {t.size}")
        nw = [n if n is not None else Disturbance(t_amb=float(h.t_amb[0]),
                                                   solar=float(h.solar[0]),
                                                   q_int=float(h.q_int[0]))
              for n, h in zip(_seq("nows", nows, nz), hz, strict=True)]
        hs = _seq("histories", histories, nz)
        # the flows between zones over the coming step, from the readings (the model's
        # estimate where a reading is missing): the zones' one-step predictions count them
        est = np.array([t[z] if math.isfinite(t[z]) else c.predicted_next
                        for z, c in enumerate(self.zones)])
        diff = np.where(np.isfinite(est[None, :] - est[:, None]),
                        est[None, :] - est[:, None], 0.0)
        flows = (self.h * diff).sum(axis=1)
        for z, c in enumerate(self.zones):
            c.q_extra = float(flows[z])
        begun: list[tuple[ControlDecision, float | None]] = []
        for z, c in enumerate(self.zones):
            hist = None if hs[z] is None or any(x is None for x in hs) else \
                _CoupledHistory(hs, self.h, z)
            begun.append(c.begin_step(k=k, time=time, t_zone=float(t[z]), now=nw[z],
                                      history=hist))
        self._update_model()
        x0 = self._x0(begun, hz)
        why = ""
        res: MPCResult | None
        try:
            u_prev = None
            if self.mpc_options.move_penalty > 0 and all(c.last_command is not None
                                                         for c in self.zones):
                u_prev = np.concatenate([c.last_command for c in self.zones])
            lo = np.column_stack([self._lower(c, good, h) for c, (_, good), h
                                  in zip(self.zones, begun, hz, strict=True)])
            hi = np.column_stack([np.asarray(h.t_upper, dtype=float)[:self.n_c] for h in hz])
            res = self.mpc.solve(t_zone0=float(x0[self._air[0]]), t_amb=hz[0].t_amb,
                                 solar=hz[0].solar,
                                 q_int=hz[0].q_int, price=hz[0].price, t_lower=lo,
                                 t_upper=hi, x0=x0, w=self._disturbance(hz), u_prev=u_prev)
        except ValidationError as exc:
            res, why = None, str(exc)
        decs: list[ControlDecision] = []
        for z, (out, good) in enumerate(begun):
            if good is None:
                decs.append(out)
                continue
            zr = (None if res is None else
                  _zone_result(res, int(self._air[z]), self._cols[z], float(x0[self._air[z]]),
                               z, self.gain, self.p_max,
                               np.asarray(hz[0].price, dtype=float), self.setup.dt))
            decs.append(self.zones[z].end_step(k=k, time=time, t_zone=good, out=out, res=zr,
                                               why=why, now=nw[z], horizon=hz[z]))
        status = "error" if res is None else res.status
        solve_ms = math.nan if res is None else res.total_time * 1000.0
        return BuildingDecision(zones=decs, status=status, solve_ms=solve_ms, mpc=res)

    def state(self) -> dict[str, Any]:
        """Everything needed to resume bit-identically (JSON-serialisable)."""
        return {"zones": [c.state() for c in self.zones], "mpc": self.mpc.state()}

    def restore(self, state: dict[str, Any]) -> None:
        for c, s in zip(self.zones, state["zones"], strict=True):
            c.restore(s)
        self.mpc.restore(state["mpc"])
        self._thetas = self._theta_matrix()
        _, self._g = self._coupled()


def make_building_controller(family: str, building: BuildingSetup, *,
                             options: Any = None) -> BuildingMPCController | PerZoneController:
    """The building's controller: ``"mpc"`` one LP for all zones
    (:class:`BuildingMPCController`); any other family one controller of it per zone."""
    if not isinstance(building, BuildingSetup):
        raise ValidationError(f"building: expected a BuildingSetup, got "
                              f"{type(building).__name__}")
    if family == "mpc":
        return BuildingMPCController(building, options=options)
    return PerZoneController(family, building, options=options)
