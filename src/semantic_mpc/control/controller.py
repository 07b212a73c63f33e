"""The controllers the loop, the services and the tests share: :class:`MPCController` (economic
MPC + event-triggered SI) and :class:`RBCController` (the rule-based baselines).

Each step the caller gives the step index ``k``, its start ``time``, the measured ``t_zone``
[degC], the :class:`Horizon` (forecasts and comfort bounds over N_c steps), the actual
disturbances of step k (:class:`Disturbance`: what the one-step prediction used for the
trigger is computed with) and a :class:`History` that reads past measurements (the loop
implements it over the time-series store). The controller returns a :class:`ControlDecision`.

:class:`MPCController` per step:

1. records the one-step error of the previous prediction (ring buffer of the last N_t errors,
   and the quantile back-off's errors);
2. consults the :class:`~semantic_mpc.control.identification.SIPolicy` with a window read
   from the history only when :meth:`~SIPolicy.needs_window` says the trigger may fire;
   an accepted fit replaces θ and the buffer is recomputed with it;
3. solves the MPC from the measurement and applies the first move.

Sensor faults (:mod:`semantic_mpc.control.sensor`): a missing, out-of-range, spiking or stuck
reading is replaced by the model's estimate and kept out of identification; the MPC runs on
the estimate for ``SensorRules.stale_after``, then the reading is stale and the rule-based
fallback controls on the estimate until good readings return.

Fallback chain (never one command held indefinitely): a solve that fails applies the last
optimal plan's next moves for at most ``fallback_plan_h`` (and never past that plan's horizon),
then the rule-based controller (``rbc-setback``) until the MPC solves again.
``ControlDecision.fallback`` says which ("plan", "rbc", or "off" with neither a plan nor an
estimate), and ``status`` why.

Every stateful part has ``state()`` / ``restore()``: a checkpoint is ``controller.state()``,
and a controller restored from it acts bit-identically to the one it was taken from.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any, Protocol

import numpy as np

from semantic_mpc.control.families import (
    controller_family,
    family_names,
    register_controller,
)
from semantic_mpc.control.identification import SIData, SIDecision, SIPolicy
from semantic_mpc.control.mpc import PLAUSIBLE, EconomicMPC, MPCOptions, MPCResult
from semantic_mpc.control.options import (
    MPCControllerOptions,
    RBCControllerOptions,
)
from semantic_mpc.control.rbc import RuleBasedController
from semantic_mpc.control.rc_model import discretise
from semantic_mpc.control.sensor import SensorGuard, SensorRules
from semantic_mpc.control.setup import ControllerSetup, Theta
from semantic_mpc.control.statespace import LinearModel, with_disturbance
from semantic_mpc.control.warmup import WarmupMargin
from semantic_mpc.errors import ConfigError, ValidationError

__all__ = [
    "ControlDecision",
    "Controller",
    "Disturbance",
    "History",
    "Horizon",
    "MPCController",
    "RBCController",
    "Window",
    "controller_family",
    "make_controller",
    "register_controller",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class Window:
    """A training window of n samples: states ``t_zone`` (n+1,) [degC] at the step starts,
    commands ``u`` (n, m) held over each step, and the disturbances over each step
    (``t_amb`` [degC], ``solar``, ``q_int`` [W/m2])."""

    t_zone: np.ndarray
    u: np.ndarray
    t_amb: np.ndarray
    solar: np.ndarray
    q_int: np.ndarray
    #: (n,) heat [W] the zone air received over each step besides its actuators' (in a
    #: building: the flows from the neighbouring zones through the interzone couplings)
    q_extra: np.ndarray | None = None


class History(Protocol):
    """Reads past samples for the identification."""

    def window(self, k: int, n: int) -> Window:
        """The ``n`` steps before step ``k`` (states k-n .. k, commands k-n .. k-1)."""
        ...


@dataclass(frozen=True, kw_only=True)
class Horizon:
    """Forecasts over the N_c steps from ``k`` (held over step i) and the comfort band at the
    *end* of each step: ``t_amb`` [degC], ``solar`` (GHI [W/m2] or window gains [W]),
    ``q_int`` [W/m2], ``price`` [EUR/kWh], ``t_lower`` / ``t_upper`` [degC]."""

    t_amb: np.ndarray
    solar: np.ndarray
    q_int: np.ndarray
    price: np.ndarray
    t_lower: np.ndarray
    t_upper: np.ndarray

    @classmethod
    def from_forecast(cls, setup: ControllerSetup, forecast: Any, *, n: int | None = None
                      ) -> Horizon:
        """From a forecast DataFrame (``forecast.service.forecast``: a tz-aware index of step
        starts, columns t_amb, solar, q_int, price); the band from the setup's schedule."""
        import pandas as pd

        from semantic_mpc.control.comfort import comfort_bounds

        n = setup.n_c if n is None else n
        missing = [c for c in ("t_amb", "solar", "q_int", "price") if c not in forecast.columns]
        if missing:
            raise ValidationError(f"forecast: missing column {missing[0]!r}")
        if len(forecast) < n:
            raise ValidationError(f"forecast: {len(forecast)} rows, the horizon needs N_c={n}")
        fc = forecast.iloc[:n]
        ends = pd.DatetimeIndex(fc.index) + pd.Timedelta(seconds=setup.dt)
        lo, hi, _ = comfort_bounds(setup, ends)
        return cls(t_amb=fc["t_amb"].to_numpy(float), solar=fc["solar"].to_numpy(float),
                   q_int=fc["q_int"].to_numpy(float), price=fc["price"].to_numpy(float),
                   t_lower=np.asarray(lo, float), t_upper=np.asarray(hi, float))


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """The actual disturbances over one step: ``t_amb`` [degC], ``solar``, ``q_int`` [W/m2]."""

    t_amb: float
    solar: float
    q_int: float


@dataclass(kw_only=True)
class ControlDecision:
    """What a controller decided at one step (NaN where a field does not apply).

    ``u`` (m,) in [0, 1]; ``setpoints`` (heating, cooling) [degC] in ``setpoint`` command
    mode; ``solve_ms`` the MPC's time; ``pred_1`` / ``pred_nc`` the predicted zone temperature
    after one step / at the horizon; ``si`` an identification ran, ``si_eligible`` it could,
    ``si_accepted`` its θ was taken; ``rmse`` / ``threshold`` [K] the trigger's; ``theta`` in
    force; ``fallback`` "" / "plan" / "rbc"; ``status`` ("optimal", "ok", or why not).
    """

    u: np.ndarray
    status: str = "ok"
    message: str = ""
    solve_ms: float = math.nan
    pred_1: float = math.nan
    pred_nc: float = math.nan
    si: bool = False
    si_eligible: bool = False
    si_accepted: bool = False
    rmse: float = math.nan
    threshold: float = math.nan
    theta: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    fallback: str = ""
    sensor_fault: str = ""
    stale: bool = False
    setpoints: tuple[float, float] | None = None
    mpc: MPCResult | None = field(default=None, repr=False)
    si_event: SIDecision | None = field(default=None, repr=False)


class Controller(Protocol):
    """What the loop and the services drive."""

    setup: ControllerSetup

    def step(self, *, k: int, time: datetime, t_zone: float, horizon: Horizon | None = None,
             now: Disturbance | None = None, history: History | None = None
             ) -> ControlDecision: ...

    def state(self) -> dict[str, Any]: ...

    def restore(self, state: dict[str, Any]) -> None: ...


def _mpc_options(setup: ControllerSetup, price_floor: float | None = 0.0) -> MPCOptions:
    """The MPC's back-off from the setup's (the graph's, or the experiment's) settings."""
    mode = setup.back_off_mode
    if mode == "fixed" and setup.back_off_lower == 0.0 and setup.back_off_upper == 0.0:
        mode = "none"
    return MPCOptions(backoff_mode=mode, backoff_lower=setup.back_off_lower,
                      backoff_upper=setup.back_off_upper, quantile=setup.back_off_quantile,
                      move_penalty=setup.move_penalty, price_floor=price_floor)


def _plausible(t_zone: float) -> bool:
    lo, hi = PLAUSIBLE["t_zone0"]
    return isinstance(t_zone, int | float | np.floating) and math.isfinite(t_zone) and \
        lo <= t_zone <= hi


class RBCController:
    """``rbc-paper`` / ``rbc-setback`` (:class:`~semantic_mpc.control.rbc.RuleBasedController`)
    behind the :class:`Controller` interface."""

    def __init__(self, setup: ControllerSetup, *,
                 options: RBCControllerOptions | None = None,
                 sensor_rules: SensorRules | None = None) -> None:
        self.setup = setup
        self.options = options or RBCControllerOptions()
        self.rbc = RuleBasedController(setup, self.options.config, mode=self.options.mode)
        self.guard = SensorGuard(sensor=setup.sensors.get("temperature", "t_zone"),
                                 dt=setup.dt, rules=sensor_rules)

    def step(self, *, k: int, time: datetime, t_zone: float, horizon: Horizon | None = None,
             now: Disturbance | None = None, history: History | None = None
             ) -> ControlDecision:
        chk = self.guard.check(k, t_zone)  # no model: the estimate is the last good reading
        if not math.isfinite(chk.value) or chk.stale:
            # hold off: the PI loops would act (and wind up) on a reading that is not there
            return ControlDecision(u=np.zeros(len(self.setup.actuators)),
                                   status="bad-measurement", sensor_fault=chk.fault,
                                   stale=chk.stale, fallback="off",
                                   message=f"t_zone {t_zone!r}: {chk.fault or 'stale'} reading")
        u = np.asarray(self.rbc.step(time=time, t_zone=float(chk.value)), dtype=float)
        sp = self.rbc.setpoints_in_force
        return ControlDecision(u=u, setpoints=sp, sensor_fault=chk.fault)

    def state(self) -> dict[str, Any]:
        return {"rbc": self.rbc.state(), "guard": self.guard.state()}

    def restore(self, state: dict[str, Any]) -> None:
        self.rbc.restore(state["rbc"])
        if "guard" in state:
            self.guard.restore(state["guard"])


class MPCController:
    """Economic MPC with event-triggered identification for one zone (module docstring)."""

    def __init__(self, setup: ControllerSetup, *, options: MPCControllerOptions | None = None,
                 mpc_options: MPCOptions | None = None,
                 sensor_rules: SensorRules | None = None) -> None:
        self.options = options or MPCControllerOptions()
        setup = self.options.apply(setup)
        self.setup = setup
        o = self.options
        self.two_state = setup.model == "2state"
        self.kf: Any = None
        self.warmup: WarmupMargin | None = WarmupMargin() if o.warmup_learning else None
        self.theta2: np.ndarray | None = None
        if self.two_state:
            from semantic_mpc.control.kalman import MassKalmanFilter
            from semantic_mpc.control.rc2 import setup_model

            if setup.theta2_0 is None:
                raise ConfigError(f"{setup.zone}: the two-state model needs theta2_0 and its "
                                  f"bounds in the setup (derived from the graph's envelope)")
            self.theta2 = np.array(setup.theta2_0, dtype=float)
            lm = self._model2(setup_model(setup, self.theta2))
            self.mpc = EconomicMPC(setup, options=mpc_options
                                   or _mpc_options(setup, o.price_floor), model=lm)
            self.kf = MassKalmanFilter(lm)
        else:
            self.mpc = EconomicMPC(setup,
                                   options=mpc_options or _mpc_options(setup, o.price_floor))
        kw: dict[str, Any] = {"mode": o.si_mode, "objective": o.si_objective}
        if o.margin is not None:
            kw["margin"] = float(o.margin)
        if o.period_h is not None:
            kw["period_hours"] = float(o.period_h)
        if o.si_start_h is not None:
            kw["min_samples"] = min(setup.n_s, max(2, setup.steps(o.si_start_h * 3600.0)))
        if self.two_state:
            from semantic_mpc.control.policy2 import TwoStateSIPolicy

            self.policy: SIPolicy = TwoStateSIPolicy(setup, **kw)
        else:
            self.policy = SIPolicy(setup, **kw)
        self.fallback = RuleBasedController(setup, mode="setback")
        self.guard = SensorGuard(sensor=setup.sensors.get("temperature", "t_zone"),
                                 dt=setup.dt, rules=sensor_rules)
        self.n_c = self.mpc.n
        self.n_t = setup.n_t
        self.n_s = setup.n_s
        self.gain = self.mpc.gain
        self.theta = self._theta3()
        self._disc = discretise(self.theta, setup.dt)
        self._fallback_steps = max(0, int(round(o.fallback_plan_h * 3600.0 / setup.dt)))
        self._errors = np.full(self.n_t, np.nan)  # ring buffer of one-step errors
        self._pos = 0
        self._n_err = 0
        self._last_u: np.ndarray | None = None
        self._last_now: Disturbance | None = None
        self._open_loop = False  # the last step was decided elsewhere (observe)
        self._pred_next = math.nan
        self._plan: tuple[int, np.ndarray] | None = None  # (step, u (N_c, m)) of the last optimum
        self.n_si = 0
        self.n_si_failures = 0
        self.n_solver_failures = 0
        self.n_fallback = 0
        #: heat [W] the zone air receives besides its actuators' over the coming step, in the
        #: one-step prediction (a building's controller sets the interzone flows; 0 alone)
        self.q_extra = 0.0

    @property
    def predicted_next(self) -> float:
        """The model's prediction of the next reading [degC] (NaN before the first step)."""
        return self._pred_next

    @property
    def last_command(self) -> np.ndarray | None:
        """The commands (m,) applied over the last step (None before the first)."""
        return self._last_u

    # -- model helpers ---------------------------------------------------------------------
    def _theta3(self) -> np.ndarray:
        """θ in force as the 1R1C triple (the two-state model's steady-state equivalent)."""
        if self.theta2 is not None:
            from semantic_mpc.control.rc2 import equivalent_1r1c

            return np.array(equivalent_1r1c(self.theta2).as_tuple(), dtype=float)
        return np.array(self.policy.theta.as_tuple(), dtype=float)

    @property
    def disturbance_decay(self) -> float:
        """The offset-free disturbance's factor per step (1: integrating; ``exp(-dt/tau)``
        with ``disturbance_decay_h``); the building LP carries the zone's the same way."""
        tau = self.options.disturbance_decay_h
        return 1.0 if tau is None else math.exp(-self.setup.dt / (float(tau) * 3600.0))

    def _model2(self, model: LinearModel) -> LinearModel:
        """The two-state model, with the filter's disturbance state when offset-free."""
        if not self.options.offset_free:
            return model
        return with_disturbance(model, decay=self.disturbance_decay)

    def _set_theta2(self, theta2: Any) -> None:
        """Put θ2 in force: the MPC's and the filter's model."""
        from semantic_mpc.control.rc2 import setup_model

        self.theta2 = np.array(theta2, dtype=float)
        lm = self._model2(setup_model(self.setup, self.theta2))
        self.mpc.set_model(lm)
        self.kf.set_model(lm)
        self.theta = self._theta3()
        self._disc = discretise(self.theta, self.setup.dt)

    def _advance(self, t0: float, u: np.ndarray, now: Disturbance) -> float:
        """The predicted zone temperature at the next step start; the two-state model's filter
        is advanced over the step (its prior is the prediction)."""
        if self.kf is None:
            return self._predict1(t0, u, now)
        if not self.kf.initialised:
            if not math.isfinite(t0):
                return math.nan
            self.kf.initialise(float(t0))
        q = self.gain * u if self.q_extra == 0.0 else float((self.gain * u).sum()) + self.q_extra
        x = self.kf.predict(q, [now.t_amb, now.q_int * self.setup.floor_area, now.solar])
        return float(self.mpc.model.c[0] @ x)

    def _state_now(self, t_zone: float) -> np.ndarray:
        return np.array([t_zone]) if self.kf is None else self.kf.x.copy()

    def _predict1(self, t0: float, u: np.ndarray, now: Disturbance) -> float:
        d, th = self._disc, self.theta
        q = (float(self.gain @ u) + self.q_extra + now.q_int * self.setup.floor_area
             + th[2] * now.solar)
        return d.a * t0 + d.b * (now.t_amb / th[0] + q)

    def _rmse(self) -> float:
        if self._n_err < self.n_t:
            return math.nan
        e = self._errors
        if not np.isfinite(e).all():
            e = e[np.isfinite(e)]
        if not e.size:
            return math.nan
        return float(np.sqrt(np.add.reduce(e * e) / e.size))  # np.mean's own arithmetic

    def _si_data(self, history: History, k: int) -> SIData:
        """SIData of samples k-n..k (n = N_s, or k when shorter)."""
        n = min(self.n_s, k)
        w = history.window(k, n)
        t_zone = w.t_zone
        bad = [i - (k - n) for i in self.guard.bad if k - n <= i <= k]
        if bad:  # faulty readings stay out of the identification
            t_zone = t_zone.copy()
            t_zone[bad] = np.nan
        q = w.u @ self.gain if w.q_extra is None else w.u @ self.gain + w.q_extra
        q_hvac = np.append(q, 0.0)  # the last sample's inputs are unused

        def pad(x: np.ndarray) -> np.ndarray:
            return np.append(x, x[-1] if len(x) else 0.0)

        return SIData(t_zone=t_zone, t_amb=pad(w.t_amb), q_hvac=q_hvac, q_int=pad(w.q_int),
                      solar=pad(w.solar))

    def _reset_errors(self, data: SIData) -> None:
        """Recompute the last N_t one-step errors with the θ in force from ``data``."""
        tail = data.tail(self.n_t + 1) if len(data) > self.n_t else data
        if self.theta2 is not None:
            from semantic_mpc.control.identification2 import segment_errors2

            # the filter over the whole window (its lead-in), the last N_t innovations kept
            e2 = segment_errors2(self.theta2, data, area=self.setup.floor_area, dt=self.setup.dt,
                                 horizon=1, q_int_air_fraction=self.setup.q_int_air_fraction)
            self._errors[:] = np.nan
            if e2.size:
                self._errors[-min(e2.size, self.n_t):] = e2[-self.n_t:, 0]
            self._pos = 0
            return
        t = tail.t_zone
        d, th = self._disc, self.theta
        pred = d.a * t[:-1] + d.b * (tail.t_amb[:-1] / th[0] + tail.q_hvac[:-1]
                                     + tail.q_int[:-1] * self.setup.floor_area
                                     + th[2] * tail.solar[:-1])
        err = t[1:] - pred
        self._errors[:] = np.nan
        if err.size:
            self._errors[-err.size:] = err
        self._pos = 0

    def _setpoints(self, res: MPCResult, horizon: Horizon) -> tuple[float, float]:
        """Heating/cooling set-points that a local thermostat tracks to follow the plan: the
        planned end-of-step temperature on the side the plan acts, the tightened band edge on
        the other."""
        b_lo, b_hi = self.mpc.current_backoff()
        heat = float(horizon.t_lower[0] + b_lo)
        cool = float(horizon.t_upper[0] - b_hi)
        q = float(res.q_hvac[0])
        target = float(res.t_pred[1])
        if q > 0:
            heat = min(max(target, heat), cool)
        elif q < 0:
            cool = max(min(target, cool), heat)
        return heat, cool

    # -- the step --------------------------------------------------------------------------
    def step(self, *, k: int, time: datetime, t_zone: float, horizon: Horizon | None = None,
             now: Disturbance | None = None, history: History | None = None
             ) -> ControlDecision:
        if horizon is None:
            raise ValidationError("horizon: the MPC needs the forecasts over N_c steps")
        if now is None:
            now = Disturbance(t_amb=float(horizon.t_amb[0]), solar=float(horizon.solar[0]),
                              q_int=float(horizon.q_int[0]))
        out, good = self.begin_step(k=k, time=time, t_zone=t_zone, now=now, history=history)
        if good is None:  # no usable reading: decided by the fallback chain
            return out
        t_zone = good
        why = ""
        t_lower = horizon.t_lower
        if self.warmup is not None:  # the learned start-of-occupancy margin
            self.warmup.observe(t_zone)
            t_lower = self.warmup.lower(np.asarray(horizon.t_lower, dtype=float))
        # 3. the MPC from the measurement
        try:
            res = self.mpc.solve(t_zone0=t_zone, t_amb=horizon.t_amb, solar=horizon.solar,
                                 q_int=horizon.q_int, price=horizon.price,
                                 t_lower=t_lower, t_upper=horizon.t_upper,
                                 theta=None if self.kf is not None else self.theta,
                                 x0=None if self.kf is None else self.kf.x,
                                 u_prev=self._last_u if self.mpc.options.move_penalty > 0
                                 else None)
        except ValidationError as exc:  # an implausible forecast: a fault like a failed solve
            res = None
            why = str(exc)
        return self.end_step(k=k, time=time, t_zone=t_zone, out=out, res=res, why=why,
                             now=now, horizon=horizon)

    def begin_step(self, *, k: int, time: datetime, t_zone: float, now: Disturbance,
                   history: History | None) -> tuple[ControlDecision, float | None]:
        """The step up to the solve: the reading checked, the one-step error recorded, the
        filter corrected, the identification decided. Returns the decision so far and the
        good reading, or (the fallback's decision, None) when there is no usable reading.
        :meth:`step` is ``begin_step``, the solve, :meth:`end_step`; a building's controller
        calls the two around its one LP for all zones."""
        out = ControlDecision(u=np.zeros(len(self.gain)))
        reading = t_zone
        chk = self.guard.check(k, reading, predicted=self._pred_next, spread=self._rmse())
        out.sensor_fault, out.stale = chk.fault, chk.stale
        if chk.flagged:  # a stuck stretch found in retrospect: its errors do not count
            self._errors[:] = np.nan
            self._n_err = 0
        if not math.isfinite(chk.value) or chk.stale:
            why = f"t_zone {reading!r}: {chk.fault} reading; no good reading for more than " \
                  f"{self.guard.rules.stale_after:g} s"
            est = chk.value if math.isfinite(chk.value) else math.nan
            out = self._fall_back(k, time, est, out, status="bad-measurement", why=why,
                                  use_plan=False)
            if self.kf is not None and self.kf.initialised:
                self.kf.update(math.nan)
            self._pred_next = (self._advance(est, out.u, now) if math.isfinite(est)
                               or self.kf is not None else math.nan)
            out.pred_1 = self._pred_next
            out.theta = (float(self.theta[0]), float(self.theta[1]), float(self.theta[2]))
            self._last_u = out.u
            self._last_now = now
            return out, None
        t_zone = float(chk.value)
        # 1. the one-step error of the previous step (its prediction used the θ in force; not
        # after steps decided elsewhere, whose prediction ran open loop: observe())
        open_loop, self._open_loop = self._open_loop, False
        if (not chk.fault and not open_loop and self._last_u is not None
                and math.isfinite(self._pred_next)):
            err = t_zone - self._pred_next
            self._errors[self._pos] = err
            self._pos = (self._pos + 1) % self.n_t
            self._n_err += 1
            self.mpc.record_error(err)
        if self.kf is not None:  # the filter's correction with the reading (if it is good)
            self.kf.update(math.nan if chk.fault else t_zone)
        if self.mpc.options.backoff_mode == "horizon":
            self._track_horizon_errors(t_zone, good=not chk.fault)
        rmse = self._rmse()
        out.rmse = rmse
        # 2. the SI policy: read a window from the history only when it may fire
        p = self.policy
        out.si_eligible = k >= p.n_min and p.mode != "never"
        if history is not None and p.needs_window(k, rmse):
            data = self._si_data(history, k)
            # the two-state trigger is on the live filter's innovations (a window re-run would
            # start its filter cold)
            dec = p.decide(k, data, rmse=rmse if self.kf is not None else None)
            out.si_event = dec
            out.rmse = dec.rmse if math.isfinite(dec.rmse) else rmse
            if dec.triggered:
                out.si = True
                self.n_si += 1
                if dec.si is not None and not dec.si.success:
                    self.n_si_failures += 1
            if dec.accepted:
                out.si_accepted = True
                if self.theta2 is not None:
                    self._set_theta2(dec.theta.as_tuple())
                else:
                    self.theta = np.array(dec.theta.as_tuple(), dtype=float)
                    self._disc = discretise(self.theta, self.setup.dt)
                self._reset_errors(data)
        if p.mode in ("event", "event-relative"):
            thr = p.current_threshold(k)
            out.threshold = thr if math.isfinite(thr) else math.nan
        return out, t_zone

    def end_step(self, *, k: int, time: datetime, t_zone: float, out: ControlDecision,
                 res: MPCResult | None, why: str, now: Disturbance, horizon: Horizon
                 ) -> ControlDecision:
        """The step after the solve (``res``; None = it raised ``why``): the command, or the
        fallback chain when the solve failed, and the prediction of the next reading."""
        out.mpc = res
        if res is not None and res.success:
            out.solve_ms = res.total_time * 1000.0
            out.status = res.status
            u = np.clip(np.asarray(res.u[0], dtype=float), 0.0, 1.0)
            out.pred_nc = float(res.t_pred[-1])
            self._plan = (k, res.u)
            out.u = u
            if self.options.command_mode == "setpoint":
                out.setpoints = self._setpoints(res, horizon)
        else:
            self.n_solver_failures += 1
            if res is not None:
                out.solve_ms = res.total_time * 1000.0
                why = f"MPC {res.status}: {res.message}"
            out = self._fall_back(k, time, t_zone, out, status="solver-failed", why=why)
        u = out.u
        self._pred_next = self._advance(t_zone, u, now)
        out.pred_1 = self._pred_next
        out.theta = (float(self.theta[0]), float(self.theta[1]), float(self.theta[2]))
        self._last_u = u
        self._last_now = now
        return out

    def observe(self, *, k: int, time: datetime, u: Any, now: Disturbance) -> None:
        """Step ``k`` was decided elsewhere without a reading (the loop's stale-read fallback):
        carry the model over it with the commands ``u`` applied and the actual disturbances
        ``now``, so that the filter's state (two-state model), the next one-step prediction
        and the k-step error record stay aligned. The first step back records no one-step
        error (its prediction ran open loop)."""
        u_arr = np.clip(np.asarray(u, dtype=float).reshape(-1), 0.0, 1.0)
        est = self._pred_next  # the model's estimate of the zone temperature at step k
        if self.kf is not None and self.kf.initialised:
            self.kf.update(math.nan)
        if self.mpc.options.backoff_mode == "horizon" and math.isfinite(est):
            self._track_horizon_errors(est, good=False)
        self._pred_next = self._advance(est, u_arr, now) if math.isfinite(est) else math.nan
        self._last_u = u_arr
        self._last_now = now
        self._open_loop = True

    def _track_horizon_errors(self, y: float, *, good: bool) -> None:
        """Feed the MPC's k-step error record (the 'horizon' back-off) with the step that
        just ended: the commands applied, the actual disturbances, the measurement now."""
        model = self.mpc.model
        u, now = self._last_u, self._last_now
        q = w = None
        if u is not None and now is not None and model.e is not None:
            q = self.gain * u
            w = model.e @ np.array([now.t_amb, now.q_int * self.setup.floor_area, now.solar])
        self.mpc.horizon_errors.update(a=model.a, b=model.b, c=model.c, q=q, w=w,
                                       y=y if good else math.nan, x_now=self._state_now(y))

    def _fall_back(self, k: int, time: datetime, t_zone: float, out: ControlDecision, *,
                   status: str, why: str, use_plan: bool = True) -> ControlDecision:
        """The fallback chain: the last plan's next moves for a bounded time, then the RBC."""
        self.n_fallback += 1
        out.status = status
        plan = self._plan
        age = k - plan[0] if plan is not None else None
        if use_plan and plan is not None and age is not None and 0 < age < min(
                self._fallback_steps + 1, len(plan[1])):
            out.u = np.clip(np.asarray(plan[1][age], dtype=float), 0.0, 1.0)
            out.fallback = "plan"
            out.message = f"{why}; applying move {age} of the plan of step {plan[0]}"
        elif _plausible(t_zone):
            out.u = np.asarray(self.fallback.step(time=time, t_zone=float(t_zone)), dtype=float)
            out.fallback = "rbc"
            out.message = f"{why}; the rule-based fallback (rbc-setback) controls"
        else:
            out.u = np.zeros(len(self.gain))
            out.fallback = "off"
            out.message = f"{why}; no plausible reading and no plan: all actuators off"
        log.warning("step %d: %s", k, out.message)
        return out

    def restore_theta(self, theta: Any) -> None:
        """Put ``theta`` = (r_w, c_z, alpha) in force (e.g. one identified elsewhere)."""
        from semantic_mpc.control.rc_model import as_theta_array

        self.theta = as_theta_array(theta, name="theta")
        self._disc = discretise(self.theta, self.setup.dt)
        self.policy.theta = Theta.from_sequence(self.theta)
        self.mpc.set_theta(self.theta)

    # -- checkpoint --------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything needed to resume bit-identically (JSON-serialisable)."""
        return {"theta": self.theta.tolist(),
                "errors": [_f(e) for e in self._errors.tolist()], "pos": self._pos,
                "n_err": self._n_err, "pred_next": _f(self._pred_next),
                "last_u": None if self._last_u is None else self._last_u.tolist(),
                "last_now": None if self._last_now is None else
                [self._last_now.t_amb, self._last_now.solar, self._last_now.q_int],
                "open_loop": self._open_loop,
                "plan": None if self._plan is None else [self._plan[0],
                                                         np.asarray(self._plan[1]).tolist()],
                "n_si": self.n_si, "n_solver_failures": self.n_solver_failures,
                "n_fallback": self.n_fallback, "n_si_failures": self.n_si_failures,
                "guard": self.guard.state(),
                "theta2": None if self.theta2 is None else self.theta2.tolist(),
                "kf": None if self.kf is None else self.kf.state(),
                "policy": self.policy.state(), "mpc": self.mpc.state(),
                "fallback": self.fallback.state(),
                **({"warmup": self.warmup.state()} if self.warmup is not None else {})}

    def restore(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state` (on a controller built with the same setup and options)."""
        self.theta = np.asarray(state["theta"], dtype=float)
        self._disc = discretise(self.theta, self.setup.dt)
        self._errors = np.array([math.nan if e is None else e for e in state["errors"]],
                                dtype=float)
        self._pos = int(state["pos"])
        self._n_err = int(state["n_err"])
        self._pred_next = math.nan if state["pred_next"] is None else float(state["pred_next"])
        lu = state["last_u"]
        self._last_u = None if lu is None else np.asarray(lu, dtype=float)
        self._open_loop = bool(state.get("open_loop", False))
        ln = state.get("last_now")
        self._last_now = None if ln is None else Disturbance(t_amb=float(ln[0]),
                                                             solar=float(ln[1]),
                                                             q_int=float(ln[2]))
        plan = state.get("plan")
        self._plan = None if plan is None else (int(plan[0]), np.asarray(plan[1], dtype=float))
        self.n_si = int(state["n_si"])
        self.n_solver_failures = int(state.get("n_solver_failures", 0))
        self.n_fallback = int(state.get("n_fallback", 0))
        self.n_si_failures = int(state.get("n_si_failures", 0))
        if "guard" in state:
            self.guard.restore(state["guard"])
        self.policy.restore(state["policy"])
        self.mpc.restore(state["mpc"])
        self.fallback.restore(state["fallback"])
        if self.warmup is not None and "warmup" in state:
            self.warmup.restore(state["warmup"])
        if self.theta2 is not None:
            self.theta2 = np.asarray(state["theta2"], dtype=float)
            self.kf.set_model(self.mpc.model)
            self.kf.restore(state["kf"])
            self.policy.theta = self.policy._theta_from(self.theta2)
        else:
            self.policy.theta = Theta.from_sequence(self.theta)


def _f(x: float) -> float | None:
    return x if math.isfinite(x) else None


def make_controller(family: str, setup: ControllerSetup, *,
                    options: MPCControllerOptions | RBCControllerOptions | Any | None = None
                    ) -> MPCController | RBCController | Controller:
    """The controller of ``family`` ("mpc", "rbc" or a registered one) with its typed
    options."""
    if family == "mpc":
        if options is not None and not isinstance(options, MPCControllerOptions):
            raise ConfigError(f"options: expected MPCControllerOptions for an mpc controller, "
                              f"got {type(options).__name__}")
        return MPCController(setup, options=options)
    if family == "rbc":
        if options is not None and not isinstance(options, RBCControllerOptions):
            raise ConfigError(f"options: expected RBCControllerOptions for an rbc controller, "
                              f"got {type(options).__name__}")
        return RBCController(setup, options=options)
    plugin = controller_family(family)
    if plugin is not None:
        return plugin.factory(setup, options)
    raise ConfigError(f"controller family {family!r}: expected one of "
                      f"{sorted({'mpc', 'rbc', *family_names()})}")
