"""Economic MPC (the paper's eq. 3) as a linear programme, solved by HiGHS and warm-started.

Decision variables over the horizon ``i = 0..N-1`` (``N = N_c``):
``u[i, j] in [0, 1]`` for the m actuators, the predicted states ``T[i+1]`` and the comfort
slacks ``s_lo[i], s_hi[i] >= 0`` (of state ``T[i+1]``). The LP::

    min  sum_i  price[i] * P[i] * dt / 3.6e6  +  (mu_lo s_lo[i] + mu_hi s_hi[i]) * dt / 3600
    s.t. T[i+1] = a T[i] + b (T_amb[i]/R_w + q_int[i] A + alpha solar[i] + sum_j eta_j Q_j u[i,j])
         T[i+1] + s_lo[i] >= t_lower[i] + backoff
         T[i+1] - s_hi[i] <= t_upper[i] - backoff
         T[0] = t_zone0 (the latest measurement)

with ``P[i] = sum_j |Q_j| u[i, j]`` the *purchased* power [W] (DESIGN §6: the paper's cost line
multiplies by Gamma, i.e. prices delivered heat; ``COP * Q_cc`` is negative, so cooling would
earn money; we pay for purchased energy), ``price`` [EUR/kWh], ``mu`` [EUR/(K h)] and ``(a, b)`` the exact ZOH discretisation of
:mod:`semantic_mpc.control.rc_model`. ``t_lower[i]``/``t_upper[i]`` bound the state at the
*end* of step i.

The model is built once as a ``highspy.Highs`` object; each :meth:`EconomicMPC.solve` changes
only the column costs, the row bounds and (when theta changed) the dynamics coefficients in
place and re-runs dual simplex from the previous optimal basis (warm start, with HiGHS's
factorisation and edge weights kept). :meth:`EconomicMPC.state` holds the basis; a restored MPC
is a fresh HiGHS model whose first solve warm-starts from that basis alone. A run that restores
its own state at each checkpoint (the loop does) and a run resumed from one of those
checkpoints therefore solve bit-identically.

The HiGHS ``time_limit`` option counts the solver object's whole life (measured with highspy
1.16: with 0.05 s set, every solve failed once 0.05 s of solve time had accumulated); each
solve therefore sets it to the run time so far plus :attr:`MPCOptions.time_limit`.

Inputs are checked against physical plausibility (:data:`PLAUSIBLE`) before they reach HiGHS,
which treats |bounds| >= 1e20 as infinite and would return an "optimal" nonsense plan.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import threading
import time as _time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from semantic_mpc.choices import BACKOFF_MODES
from semantic_mpc.control.rc_model import ThetaLike, as_theta_array, discretise
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.control.statespace import LinearModel, rc1_model
from semantic_mpc.errors import SolverError, ValidationError

__all__ = ["BACKOFF_MODES", "EconomicMPC", "HorizonErrors", "MPCOptions", "MPCResult",
           "PLAUSIBLE", "net_opposing", "new_highs"]

log = logging.getLogger(__name__)

_J_PER_KWH = 3.6e6

#: plausible ranges of the solve's inputs (inclusive); a value outside is refused with a
#: ValidationError naming it. Temperatures [degC] span the recorded outdoor extremes (-89.2
#: and 56.7 degC) with a margin; a zone outside -40..80 degC is a sensor fault, not a state.
PLAUSIBLE: dict[str, tuple[float, float]] = {
    "t_zone0": (-40.0, 80.0),
    "t_amb": (-90.0, 60.0),
    "t_lower": (-40.0, 80.0),
    "t_upper": (-40.0, 80.0),
    "solar": (0.0, 1.0e5),     # W/m2 (GHI) or W (window-plane gains of a zone)
    "q_int": (-1.0e3, 1.0e3),  # W/m2
    "price": (-1.0e2, 1.0e2),  # EUR/kWh (day-ahead prices may be negative)
}
_banner_lock = threading.Lock()
_banner_done = False


def new_highs() -> Any:
    """A silent ``highspy.Highs``; HiGHS prints a banner on stdout at its first construction,
    which would corrupt JSON output, so the first construction runs with fd 1 redirected."""
    global _banner_done
    import highspy

    with _banner_lock:
        if _banner_done:
            h = highspy.Highs()
        else:
            fd = os.dup(1)
            try:
                with open(os.devnull, "w") as null:
                    os.dup2(null.fileno(), 1)
                    h = highspy.Highs()
            finally:
                os.dup2(fd, 1)
                os.close(fd)
            _banner_done = True
    h.setOptionValue("output_flag", False)
    return h


@dataclass(frozen=True, kw_only=True)
class MPCOptions:
    """Options of :class:`EconomicMPC`.

    backoff_mode: 'none' (the paper), 'fixed' (tighten the lower bound by ``backoff_lower`` and
        the upper by ``backoff_upper`` [K], each defaulting to ``backoff``) or
        'quantile' (tighten by the ``quantile`` of the absolute one-step prediction errors
        recorded with :meth:`EconomicMPC.record_error` over the last ``window`` steps, capped at
        ``backoff_max`` [K]) or 'horizon' (each bound at each horizon step i by the
        ``quantile`` of the model's recent (i+1)-step errors on its side, recorded in
        :attr:`EconomicMPC.horizon_errors` -- :class:`HorizonErrors`; the fixed margins are
        the prior until ``min_count`` errors exist, capped at ``backoff_max``).
    penalty_lower, penalty_upper: slack penalties mu [EUR per K and hour]; None = from setup.
    horizon: N_c in steps; None = ``setup.n_c``.
    time_limit: HiGHS time limit per solve [s].
    move_penalty: EUR per kW of change in an actuator's purchased power between steps
        (:class:`EconomicMPC`; 0 = no move suppression).
    move_steps: penalise the moves of the first ``move_steps`` steps only (None = all N_c;
        the applied move is the first, the rest are re-planned every step; 24 = 2 h at 5-min
        steps: the LP then needs 4 warm-started iterations instead of 15, bench mpc).
    net_opposing: cancel simultaneous heating and cooling in the plan (:func:`net_opposing`).
    min_count: 'horizon' back-off: errors a horizon step needs before its own quantile
        replaces the prior (``backoff_lower`` / ``backoff_upper``).
    shift_basis: also shift the previous basis by one step before the warm start (fewer
        simplex iterations, but the Python-side basis copy costs more than it saves at N_c=96).
    power_limit: a limit [W] on the purchased power of all actuators together at every step
        (a building's connection or contract limit; ``sum_j |Q_j| u[i, j] <= power_limit``, a
        hard row: the plan stays feasible since all-off meets it); None = no limit.
    price_floor: the LP prices energy at ``max(price, price_floor)`` [the tariff's currency
        per kWh, EUR or USD]: at negative
        prices the plan buys energy where it serves comfort or saves later purchases, never for
        the payment alone -- with the tariff's negative prices the LP earns by heating and
        cooling in alternation (measured: Stuttgart, 1 January 2018, day-ahead down to -0.076
        EUR/kWh, Case 900: 15 cooling pulses between heating steps in January, where the
        thermostat never cools). The reported ``energy_cost`` stays the tariff's. None = the
        tariff's prices as they are (the oracle's bound).
    """

    backoff_mode: str = "none"
    backoff: float = 0.0
    backoff_lower: float | None = None
    backoff_upper: float | None = None
    quantile: float = 0.9
    window: int = 288
    backoff_max: float = 2.0
    penalty_lower: float | None = None
    penalty_upper: float | None = None
    horizon: int | None = None
    time_limit: float = 10.0
    move_penalty: float = 0.0
    move_steps: int | None = 24
    net_opposing: bool = True
    min_count: int = 36
    shift_basis: bool = False
    power_limit: float | None = None
    price_floor: float | None = 0.0

    def __post_init__(self) -> None:
        if self.backoff_mode not in BACKOFF_MODES:
            raise ValidationError(f"MPCOptions.backoff_mode: expected one of {list(BACKOFF_MODES)}"
                                  f", got {self.backoff_mode!r}")
        for name in ("backoff", "backoff_max", "backoff_lower", "backoff_upper"):
            v = getattr(self, name)
            if v is None and name in ("backoff_lower", "backoff_upper"):
                continue
            if not (math.isfinite(v) and v >= 0):
                raise ValidationError(f"MPCOptions.{name}: expected a non-negative margin in K, "
                                      f"got {v!r}")
        if not 0.0 <= self.quantile <= 1.0:
            raise ValidationError(f"MPCOptions.quantile: expected a value in [0, 1], got "
                                  f"{self.quantile!r}")
        if self.window < 1:
            raise ValidationError(f"MPCOptions.window: expected >= 1 steps, got {self.window!r}")
        for name in ("penalty_lower", "penalty_upper"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise ValidationError(f"MPCOptions.{name}: expected a non-negative penalty in "
                                      f"EUR/(K h), got {v!r}")
        if self.horizon is not None and (not isinstance(self.horizon, int) or self.horizon < 1):
            raise SolverError(f"MPCOptions.horizon: expected a positive number of steps, got "
                              f"{self.horizon!r}")
        if not (math.isfinite(self.move_penalty) and self.move_penalty >= 0):
            raise ValidationError(f"MPCOptions.move_penalty: expected a non-negative penalty in "
                                  f"EUR/kW, got {self.move_penalty!r}")
        if self.move_steps is not None and (isinstance(self.move_steps, bool)
                                            or not isinstance(self.move_steps, int)
                                            or self.move_steps < 1):
            raise ValidationError(f"MPCOptions.move_steps: expected a positive number of steps "
                                  f"or None, got {self.move_steps!r}")
        if self.min_count < 1:
            raise ValidationError(f"MPCOptions.min_count: expected >= 1, got "
                                  f"{self.min_count!r}")
        if self.power_limit is not None and not (
                isinstance(self.power_limit, int | float) and not isinstance(self.power_limit, bool)
                and math.isfinite(self.power_limit) and self.power_limit > 0):
            raise ValidationError(f"MPCOptions.power_limit: expected a positive power in W or "
                                  f"None, got {self.power_limit!r}")
        if self.price_floor is not None and not (
                isinstance(self.price_floor, int | float) and not isinstance(self.price_floor, bool)
                and math.isfinite(self.price_floor)):
            raise ValidationError(f"MPCOptions.price_floor: expected a finite price in EUR/kWh "
                                  f"or None, got {self.price_floor!r}")
        if not self.time_limit > 0:
            raise ValidationError(f"MPCOptions.time_limit: expected > 0 s, got "
                                  f"{self.time_limit!r}")

    @classmethod
    def parse_backoff(cls, spec: str | float, **kwargs: Any) -> MPCOptions:
        """Options from a back-off spec: ``0`` / ``"none"``, ``1.0`` / ``"fixed:1.0"``,
        ``"quantile:0.9"``."""
        if isinstance(spec, int | float):
            return cls(backoff_mode="fixed" if spec > 0 else "none", backoff=float(spec),
                       **kwargs)
        mode, _, value = str(spec).partition(":")
        try:
            if mode == "none":
                return cls(backoff_mode="none", **kwargs)
            if mode == "fixed":
                return cls(backoff_mode="fixed", backoff=float(value), **kwargs)
            if mode in ("quantile", "horizon"):
                return cls(backoff_mode=mode, quantile=float(value or 0.9), **kwargs)
        except ValueError as exc:
            raise ValidationError(f"backoff: cannot read {spec!r}: {exc}") from exc
        raise ValidationError(f"backoff: expected 'none', 'fixed:K', 'quantile:q' or "
                              f"'horizon:q', got {spec!r}")


@dataclass(kw_only=True)
class MPCResult:
    """One MPC solve.

    u: (N_c, m) commands in [0, 1]; t_pred: (N_c+1,) predicted temperatures [degC] with
    ``t_pred[0] = t_zone0``; slack_lower/upper: (N_c,) [K]; cost: optimal objective [EUR]
    (energy cost + slack penalties); energy_cost [EUR]; energy: purchased energy [kWh];
    power: (N_c,) purchased power [W]; q_hvac: (N_c,) delivered heat [W]; backoff [K];
    solve_time [s] (HiGHS run only); total_time [s] (updates + run + extraction); iterations.
    """

    status: str
    success: bool
    message: str
    u: np.ndarray
    t_pred: np.ndarray
    slack_lower: np.ndarray
    slack_upper: np.ndarray
    cost: float
    energy_cost: float
    energy: float
    power: np.ndarray
    q_hvac: np.ndarray
    backoff: float = 0.0
    solve_time: float = 0.0
    total_time: float = 0.0
    iterations: int = 0
    x_pred: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _vector(name: str, value: Any, n: int, kind: str | None = None) -> np.ndarray:
    """``value`` as (n,) finite floats inside the plausible range of ``kind`` (default
    ``name``), or a ValidationError naming ``name``."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        arr = np.full(n, arr.item())
    if arr.shape != (n,):
        raise ValidationError(f"{name}: expected {n} values (the horizon N_c), got shape "
                              f"{arr.shape}")
    lo, hi = PLAUSIBLE[kind or name]
    if lo <= arr.min() and arr.max() <= hi:  # all finite and plausible (NaN fails both)
        return arr
    bad = ~np.isfinite(arr)
    if bad.any():
        raise ValidationError(f"{name}: non-finite value {float(arr[bad][0])!r} at index "
                              f"{int(np.flatnonzero(bad)[0])} of the forecast")
    out = (arr < lo) | (arr > hi)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise ValidationError(f"{name}: {float(arr[i])!r} at index {i} is outside the plausible "
                              f"range [{lo:g}, {hi:g}]")
    return arr


class HorizonErrors:
    """The model's recent k-step prediction errors, k = 1..N, for the 'horizon' back-off.

    Each step the caller gives the measured output, the commands' delivered heat and the
    actual disturbance increment of the step just ended, and the state estimate now
    (:meth:`update`). Every open prediction (one started at each of the last N steps from that
    step's state estimate) is advanced by the *model* with the *actual* inputs, so its error
    against the measurement is the model's own k-step error, not the plan's (later moves of a
    receding-horizon plan change) nor the forecast's. The last ``window`` errors of each k are
    kept; :meth:`margins` turns them into per-step tightenings, recomputed every ``refresh``
    updates (the quantiles of N x window errors cost more than the solve).
    """

    def __init__(self, n: int, *, window: int = 288, refresh: int = 12) -> None:
        self.n = int(n)
        self.window = int(window)
        self.refresh = int(refresh)
        self._updates = 0
        self._cache: tuple[int, float, float, float, float, np.ndarray, np.ndarray] | None = None
        self._buf = np.full((self.n, self.window), np.nan)
        self._pos = np.zeros(self.n, dtype=int)
        self._count = np.zeros(self.n, dtype=int)
        self._sims: np.ndarray | None = None  # (n, nx) open predictions
        self._ages = np.full(self.n, -1, dtype=int)
        self._slot = 0

    def update(self, *, a: np.ndarray, b: np.ndarray, c: np.ndarray, q: np.ndarray | None,
               w: np.ndarray | None, y: float, x_now: np.ndarray) -> None:
        """Advance the open predictions over the step just ended (``q`` (m,) delivered heat
        [W] per actuator, ``w`` (nx,) the actual disturbance increment; None = no step yet),
        record their errors against ``y`` (NaN = a bad reading: nothing recorded) and open a
        new prediction from ``x_now``."""
        x_now = np.asarray(x_now, dtype=float).reshape(-1)
        if self._sims is None or self._sims.shape[1] != x_now.size:
            self._sims = np.zeros((self.n, x_now.size))
            self._ages[:] = -1
        open_ = self._ages >= 0
        if q is not None and w is not None and open_.any():
            inc = b @ np.asarray(q, dtype=float) + np.asarray(w, dtype=float)
            sims = self._sims[open_] @ a.T + inc[None, :]
            self._sims[open_] = sims
            self._ages[open_] += 1
            if math.isfinite(y):
                err = y - sims @ c[0]
                ok = np.isfinite(err)
                k = self._ages[open_][ok] - 1
                pos = self._pos[k]
                self._buf[k, pos] = err[ok]
                self._pos[k] = (pos + 1) % self.window
                self._count[k] += 1
            self._ages[self._ages >= self.n] = -1
        elif q is None or w is None:
            self._ages[:] = -1
        self._sims[self._slot] = x_now
        self._ages[self._slot] = 0
        self._slot = (self._slot + 1) % self.n
        self._updates += 1

    def margins(self, quantile: float, *, cap: float, prior: tuple[float, float]
                ) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) tightening [K] per horizon step: the ``quantile`` of the errors
        that would push the zone below (predicted minus measured) / above (measured minus
        predicted) the band, at least 0, non-decreasing along the horizon, capped at ``cap``;
        ``prior`` where fewer than :attr:`min_count` errors exist."""
        c = self._cache
        if (c is not None and self._updates - c[0] < self.refresh
                and c[1:5] == (quantile, cap, prior[0], prior[1])):
            return c[5], c[6]
        lo = np.full(self.n, float(prior[0]))
        hi = np.full(self.n, float(prior[1]))
        have = self._count >= self.min_count
        if have.any():
            rows = self._buf[have]
            if (self._count[have] >= self.window).all():
                qs = np.quantile(rows, [1.0 - quantile, quantile], axis=1)
            else:
                qs = np.nanquantile(rows, [1.0 - quantile, quantile], axis=1)
            lo[have] = np.maximum(-qs[0], 0.0)
            hi[have] = np.maximum(qs[1], 0.0)
        lo = np.minimum(np.maximum.accumulate(lo), cap)
        hi = np.minimum(np.maximum.accumulate(hi), cap)
        self._cache = (self._updates, float(quantile), float(cap), float(prior[0]),
                       float(prior[1]), lo, hi)
        return lo, hi

    min_count = 36

    def state(self) -> dict[str, Any]:
        return {"buf": [[None if not math.isfinite(v) else float(v) for v in row]
                        for row in self._buf],
                "pos": self._pos.tolist(), "count": self._count.tolist(),
                "sims": None if self._sims is None else self._sims.tolist(),
                "ages": self._ages.tolist(), "slot": self._slot, "updates": self._updates,
                "cache": None if self._cache is None else
                [*self._cache[:5], self._cache[5].tolist(), self._cache[6].tolist()]}

    def restore(self, state: dict[str, Any]) -> None:
        self._buf = np.array([[math.nan if v is None else v for v in row]
                              for row in state["buf"]], dtype=float).reshape(self.n,
                                                                             self.window)
        self._pos = np.asarray(state["pos"], dtype=int)
        self._count = np.asarray(state["count"], dtype=int)
        self._sims = None if state["sims"] is None else np.asarray(state["sims"], dtype=float)
        self._ages = np.asarray(state["ages"], dtype=int)
        self._slot = int(state["slot"])
        self._updates = int(state.get("updates", 0))
        c = state.get("cache")
        self._cache = None if c is None else (int(c[0]), float(c[1]), float(c[2]), float(c[3]),
                                              float(c[4]), np.asarray(c[5], dtype=float),
                                              np.asarray(c[6], dtype=float))


def _band(name: str, value: Any, n: int, ny: int) -> np.ndarray:
    """A comfort bound as (N_c, ny)."""
    arr = np.asarray(value, dtype=float)
    if ny == 1 or arr.ndim < 2:
        col = _vector(name, arr.reshape(-1) if arr.size != 1 else arr, n)
        return col[:, None] if ny == 1 else np.repeat(col[:, None], ny, axis=1)
    if arr.shape != (n, ny):
        raise ValidationError(f"{name}: expected shape ({n}, {ny}) for {ny} outputs, got "
                              f"{arr.shape}")
    return np.column_stack([_vector(f"{name}[:, {o}]", arr[:, o], n, name) for o in range(ny)])


def net_opposing(u: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Commands (N, m) with no step in which heating (gain > 0) and cooling (gain < 0) are both
    on: where both are, the smaller delivered heat is cancelled against the larger, so the net
    delivered heat ``u @ gain`` -- and so the predicted temperatures -- stay the same while the
    purchased energy falls (the LP may plan both at once only when a price is negative, or at a
    tie). Heaters (or coolers) keep their shares of the net."""
    heat = gain > 0
    cool = gain < 0
    if not heat.any() or not cool.any():
        return u
    q_h = u[:, heat] @ gain[heat]
    q_c = u[:, cool] @ gain[cool]  # <= 0
    both = (q_h > 0) & (q_c < 0)
    if not both.any():
        return u
    out = u.copy()
    net = q_h + q_c
    with np.errstate(divide="ignore", invalid="ignore"):
        f_h = np.where(both & (net > 0), net / q_h, np.where(both, 0.0, 1.0))
        f_c = np.where(both & (net < 0), net / q_c, np.where(both, 0.0, 1.0))
    out[:, heat] *= f_h[:, None]
    out[:, cool] *= f_c[:, None]
    return out


class EconomicMPC:
    """The economic MPC of one zone, built once and updated in place.

    ``model`` (a :class:`~semantic_mpc.control.statespace.LinearModel`) generalises the 1R1C:
    its states ``x[i+1]`` are the LP's state columns (``nx`` per step), its outputs ``y = c x``
    carry the comfort band and its slacks (``ny`` per step). Without ``model`` it is the
    paper's 1R1C of θ, and :meth:`set_theta` updates it.

    Move suppression (``MPCOptions.move_penalty`` [EUR per kW of change in an actuator's
    purchased power], 0 = off): ``u[i,j] - u[i-1,j] = dp[i,j] - dn[i,j]``, ``dp, dn >= 0``,
    with ``move_penalty * p_max_j / 1000 * (dp + dn)`` in the objective (still an LP);
    ``u[-1]`` is the command in force (``u_prev`` of :meth:`solve`; without it the first move
    is free).

    >>> mpc = EconomicMPC(setup)                       # doctest: +SKIP
    >>> res = mpc.solve(t_zone0=22.0, t_amb=..., solar=..., q_int=..., price=...,
    ...                 t_lower=..., t_upper=...)    # doctest: +SKIP
    """

    def __init__(self, setup: ControllerSetup, *, options: MPCOptions | None = None,
                 theta: ThetaLike | None = None,
                 backoff: str | float | None = None,
                 model: LinearModel | None = None) -> None:
        """``options`` (default :class:`MPCOptions`); ``theta`` the initial θ (default
        ``setup.theta0``); ``backoff`` a shortcut spec (``"fixed:1.0"``, ``"quantile:0.9"``,
        a number in K) that overrides ``options.backoff_mode``; ``model`` a linear model in
        place of the 1R1C of θ (its ``b`` has one column per actuator of the setup)."""
        if not isinstance(setup, ControllerSetup):
            raise SolverError(f"setup: expected a ControllerSetup, got {type(setup).__name__}")
        setup.validate()
        self.setup = setup
        opts = options or MPCOptions()
        if backoff is not None:
            parsed = MPCOptions.parse_backoff(backoff)
            opts = dataclasses.replace(opts, backoff_mode=parsed.backoff_mode,
                                       backoff=parsed.backoff, quantile=parsed.quantile)
        self.options = opts
        n = self.options.horizon if self.options.horizon is not None else setup.n_c
        if n < 1:
            raise SolverError(f"horizon: N_c must be at least 1 step, got {n!r}")
        self.n = int(n)
        self.m = len(setup.actuators)
        self.dt = float(setup.dt)
        self.area = float(setup.floor_area)
        self.q_max = np.array([a.q_max for a in setup.actuators], dtype=float)
        self.gain = np.array([a.efficiency * a.q_max for a in setup.actuators])  # W delivered
        self.p_max = np.abs(self.q_max)  # W purchased
        mu_lo = (self.options.penalty_lower if self.options.penalty_lower is not None
                 else setup.penalty_lower)
        mu_hi = (self.options.penalty_upper if self.options.penalty_upper is not None
                 else setup.penalty_upper)
        self.mu = (float(mu_lo), float(mu_hi))
        self._errors: deque[float] = deque(maxlen=self.options.window)
        self.horizon_errors = HorizonErrors(self.n, window=self.options.window)
        self.horizon_errors.min_count = self.options.min_count
        self._restored_basis: tuple[list[int], list[int]] | None = None  # set by restore()
        self.theta = as_theta_array(theta if theta is not None else setup.theta0, name="theta")
        self._rc1 = model is None
        self.model = rc1_model(self.theta, self.dt, self.m) if model is None else model
        if self.model.m != self.m:
            raise SolverError(f"model: b has {self.model.m} actuator columns, the setup has "
                              f"{self.m} actuators")
        self.nx, self.ny = self.model.nx, self.model.ny
        self._build()
        self.n_solves = 0
        self.n_retries = 0  # warm starts that ended without an optimum and were re-run cold

    # -- layout ----------------------------------------------------------------------------
    def _cols(self) -> tuple[int, int, int, int]:
        n, m, nx, ny = self.n, self.m, self.nx, self.ny
        cx = n * m
        cl = cx + n * nx
        ch = cl + n * ny
        return 0, cx, cl, ch  # u, x, s_lo, s_hi offsets (dp, dn follow s_hi when on)

    @property
    def _moves(self) -> bool:
        return self.options.move_penalty > 0

    @property
    def n_moves(self) -> int:
        """Leading horizon steps whose moves are penalised (``MPCOptions.move_steps``)."""
        ms = self.options.move_steps
        return self.n if ms is None else max(1, min(self.n, int(ms)))

    def _coeffs(self, model: LinearModel) -> dict[tuple[int, int], float]:
        """The model-dependent matrix entries {(row, col): value}: -b gain (u) and -a (x)."""
        n, m, nx = self.n, self.m, self.nx
        _, cx, _, _ = self._cols()
        out: dict[tuple[int, int], float] = {}
        bg = model.b * self.gain[None, :]
        for i in range(n):
            for r in range(nx):
                for j in range(m):
                    if bg[r, j] != 0.0:
                        out[(i * nx + r, i * m + j)] = -bg[r, j]
                if i + 1 < n:
                    for r2 in range(nx):
                        if model.a[r2, r] != 0.0:
                            out[((i + 1) * nx + r2, cx + i * nx + r)] = -model.a[r2, r]
        return out

    def _build(self) -> None:
        import highspy

        n, m, nx, ny = self.n, self.m, self.nx, self.ny
        cu, cx, cl, ch = self._cols()
        moves = self._moves
        n_mv = self.n_moves
        nmov = n_mv * m if moves else 0
        ncol = ch + n * ny + 2 * nmov
        r_lo, r_hi, r_mv = n * nx, n * nx + n * ny, n * nx + 2 * n * ny
        limit = self.options.power_limit
        r_pl = r_mv + nmov  # the power-limit rows (one per step) follow the move rows
        nrow = r_pl + (n if limit is not None else 0)
        model = self.model
        coeffs = self._coeffs(model)
        bg = model.b * self.gain[None, :]
        # column-wise sparse matrix
        starts, index, value = [0], [], []
        for i in range(n):  # u[i, j]: dynamics rows of step i, move rows i and i+1
            for j in range(m):
                for r in range(nx):
                    if bg[r, j] != 0.0:
                        index.append(i * nx + r)
                        value.append(-bg[r, j])
                if moves and i < n_mv:
                    index.append(r_mv + i * m + j)
                    value.append(1.0)
                    if i + 1 < n_mv:
                        index.append(r_mv + (i + 1) * m + j)
                        value.append(-1.0)
                if limit is not None and self.p_max[j] != 0.0:
                    index.append(r_pl + i)
                    value.append(float(self.p_max[j]))
                starts.append(len(index))
        for i in range(n):  # x[i+1, r]: dynamics rows i (+1) and i+1 (-a), comfort rows
            for r in range(nx):
                index.append(i * nx + r)
                value.append(1.0)
                if i + 1 < n:
                    for r2 in range(nx):
                        if model.a[r2, r] != 0.0:
                            index.append((i + 1) * nx + r2)
                            value.append(-model.a[r2, r])
                for lo_hi in (r_lo, r_hi):
                    for o in range(ny):
                        if model.c[o, r] != 0.0:
                            index.append(lo_hi + i * ny + o)
                            value.append(float(model.c[o, r]))
                starts.append(len(index))
        for i in range(n * ny):  # s_lo
            index.append(r_lo + i)
            value.append(1.0)
            starts.append(len(index))
        for i in range(n * ny):  # s_hi
            index.append(r_hi + i)
            value.append(-1.0)
            starts.append(len(index))
        for sign in (-1.0, 1.0):  # dp, dn of the move rows
            for i in range(nmov):
                index.append(r_mv + i)
                value.append(sign)
                starts.append(len(index))
        inf = highspy.kHighsInf
        lp = highspy.HighsLp()
        lp.num_col_ = ncol
        lp.num_row_ = nrow
        cost = np.zeros(ncol)
        cost[cl:ch] = self.mu[0] * self.dt / 3600.0
        cost[ch:ch + n * ny] = self.mu[1] * self.dt / 3600.0
        if moves:
            w = self.options.move_penalty * np.tile(self.p_max / 1000.0, n_mv)
            cost[ch + n * ny:] = np.concatenate([w, w])
        lower = np.zeros(ncol)
        upper = np.full(ncol, inf)
        upper[cu:cx] = 1.0
        lower[cx:cl] = -inf
        lp.col_cost_ = cost
        lp.col_lower_ = lower
        lp.col_upper_ = upper
        n_pl = nrow - r_pl
        lp.row_lower_ = np.concatenate([np.zeros(n * nx), np.full(2 * n * ny, -inf),
                                        np.zeros(nmov), np.full(n_pl, -inf)])
        lp.row_upper_ = np.concatenate([np.zeros(n * nx), np.full(2 * n * ny, inf),
                                        np.zeros(nmov), np.full(n_pl, float(limit or 0.0))])
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.asarray(starts, dtype=np.int32)
        lp.a_matrix_.index_ = np.asarray(index, dtype=np.int32)
        lp.a_matrix_.value_ = np.asarray(value, dtype=float)
        h = new_highs()
        for k, v in (("presolve", "off"), ("solver", "simplex"), ("simplex_strategy", 1),
                     ("time_limit", float(self.options.time_limit)),
                     ("threads", 1)):
            h.setOptionValue(k, v)
        status = h.passModel(lp)
        if status == highspy.HighsStatus.kError:  # kWarning (e.g. tiny coefficients of a
            # many-state plant model, measured on the Case 900 RC plant) still solves
            raise SolverError(f"EconomicMPC: HiGHS rejected the LP ({status})")
        self._h = h
        self._inf = inf
        self._kopt = highspy.HighsModelStatus.kOptimal
        self._kinfeasible = highspy.HighsModelStatus.kInfeasible
        self._coef: dict[tuple[int, int], float] | None = coeffs
        self._disc = discretise(self.theta, self.dt)
        self._u_cols = np.arange(cu, cx, dtype=np.int32)
        self._nrow = nrow
        self._r_mv = r_mv
        self._all_rows = np.arange(nrow, dtype=np.int32)
        self._row_lo = np.array(lp.row_lower_, dtype=float)
        self._row_hi = np.array(lp.row_upper_, dtype=float)
        self._cost_u = np.zeros(n * m)
        self._energy_u = np.zeros(n * m)
        self._has_basis = False

    # -- in-place updates --------------------------------------------------------------------
    #: set_theta's coefficient positions, built at its first call
    _theta_layout: tuple[tuple[int, int, int], list[tuple[int, int]],
                         list[tuple[int, int]]] | None = None

    def set_theta(self, theta: ThetaLike) -> None:
        """Change the 1R1C parameters: updates the dynamics coefficients in place."""
        th = as_theta_array(theta, name="theta")
        if np.array_equal(th, self.theta):
            return
        if not self._rc1:
            raise SolverError("set_theta: this MPC runs a general linear model; use set_model")
        d = discretise(th, self.dt)
        # HiGHS changes one coefficient per call (no batched update in highspy 1.16): the
        # (row, column) pairs are built once and the loop does nothing else
        n, m = self.n, self.m
        layout = self._theta_layout
        if layout is None or layout[0] != (n, m, self._cols()[1]):
            _, cx, _, _ = self._cols()
            layout = self._theta_layout = (
                (n, m, cx),
                [(i, i * m + j) for i in range(n) for j in range(m)],  # u[i, j]: -b gain_j
                [(i, cx + i - 1) for i in range(1, n)])                # x[i]: -a
        change = self._h.changeCoeff
        if d.b != self._disc.b:
            for (row, col), v in zip(layout[1], np.tile(-d.b * self.gain, n).tolist(),
                                     strict=True):
                change(row, col, v)
        if d.a != self._disc.a:
            v = -d.a
            for row, col in layout[2]:
                change(row, col, v)
        self.theta = th
        self._disc = d
        self.model = rc1_model(th, self.dt, self.m)
        self._coef = None  # recomputed by set_model when needed

    def set_model(self, model: LinearModel) -> None:
        """Change the linear model (same state, output and actuator sizes) in place."""
        if (model.nx, model.ny, model.m) != (self.nx, self.ny, self.m):
            raise SolverError(f"set_model: expected (nx, ny, m) = {(self.nx, self.ny, self.m)}, "
                              f"got {(model.nx, model.ny, model.m)}")
        if not np.array_equal(model.c, self.model.c):
            raise SolverError("set_model: the output matrix c cannot change in place")
        new = self._coeffs(model)
        h = self._h
        old = self._coef if self._coef is not None else self._coeffs(self.model)
        for key, v in new.items():
            if old.get(key) != v:
                h.changeCoeff(key[0], key[1], v)
        for key in old.keys() - new.keys():
            h.changeCoeff(key[0], key[1], 0.0)
        self._coef = new
        self.model = model
        self._rc1 = False  # the model no longer follows θ

    def record_error(self, error: float) -> None:
        """Record a one-step prediction error [K] for the 'quantile' back-off."""
        if math.isfinite(error):
            self._errors.append(abs(float(error)))

    def current_backoff(self) -> tuple[float, float]:
        """The margins [K] the next solve tightens the (lower, upper) comfort bounds by at the
        end of its first step (:meth:`backoff_profile` has every step's)."""
        o = self.options
        if o.backoff_mode == "fixed":
            return (o.backoff if o.backoff_lower is None else o.backoff_lower,
                    o.backoff if o.backoff_upper is None else o.backoff_upper)
        if o.backoff_mode == "quantile":
            if not self._errors:
                return 0.0, 0.0
            b = float(min(np.quantile(np.fromiter(self._errors, float), o.quantile),
                          o.backoff_max))
            return b, b
        if o.backoff_mode == "horizon":
            lo, hi = self.backoff_profile()
            return float(lo[0]), float(hi[0])
        return 0.0, 0.0

    def backoff_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """The (lower, upper) tightening [K] of the band at the end of each horizon step."""
        o = self.options
        if o.backoff_mode == "horizon":
            prior = (o.backoff if o.backoff_lower is None else o.backoff_lower,
                     o.backoff if o.backoff_upper is None else o.backoff_upper)
            return self.horizon_errors.margins(o.quantile, cap=o.backoff_max, prior=prior)
        lo, hi = self.current_backoff()
        return np.full(self.n, lo), np.full(self.n, hi)

    # -- checkpoint --------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything a restored MPC needs to solve exactly as this one: θ (or the model), the
        recorded errors of the back-off and the warm-start basis (JSON-serialisable)."""
        basis = self._restored_basis
        if basis is None and self._has_basis:  # read from HiGHS only here, not every solve
            b = self._h.getBasis()
            basis = ([int(s) for s in b.col_status], [int(s) for s in b.row_status])
        out: dict[str, Any] = {"theta": [float(x) for x in self.theta], "errors": list(self._errors),
               "basis": None if basis is None else [list(basis[0]), list(basis[1])],
               "n_solves": self.n_solves}
        if self.options.backoff_mode == "horizon":  # its N_c x window record, only when used
            out["horizon_errors"] = self.horizon_errors.state()
        if not self._rc1:
            out["model"] = {"a": self.model.a.tolist(), "b": self.model.b.tolist(),
                            "c": self.model.c.tolist(),
                            "e": None if self.model.e is None else self.model.e.tolist(),
                            "names": list(self.model.names)}
        return out

    def restore(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state` (on an MPC built from the same setup and options).

        The HiGHS model is rebuilt from scratch: a restored MPC holds exactly what a newly
        started process would (the solver's internal state beyond the basis cannot be saved),
        so a run that restores its own state at every checkpoint and a run resumed from one of
        those checkpoints solve bit-identically from there on."""
        self.theta = as_theta_array(state["theta"], name="theta")
        if self._rc1:
            self.model = rc1_model(self.theta, self.dt, self.m)
        elif state.get("model") is not None:
            mdl = state["model"]
            self.model = LinearModel(a=np.asarray(mdl["a"]), b=np.asarray(mdl["b"]),
                                     c=np.asarray(mdl["c"]),
                                     e=None if mdl["e"] is None else np.asarray(mdl["e"]),
                                     names=tuple(mdl["names"]))
        self._build()
        self._errors.clear()
        self._errors.extend(float(e) for e in state["errors"])
        if "horizon_errors" in state:
            self.horizon_errors.restore(state["horizon_errors"])
        b = state.get("basis")
        self._restored_basis = (None if b is None else
                                ([int(x) for x in b[0]], [int(x) for x in b[1]]))
        self._has_basis = False
        self.n_solves = int(state.get("n_solves", 0))

    def _set_basis(self, basis: tuple[list[int], list[int]]) -> None:
        import highspy

        b = highspy.HighsBasis()
        status = highspy.HighsBasisStatus
        b.col_status = [status(s) for s in basis[0]]
        b.row_status = [status(s) for s in basis[1]]
        b.valid = True
        self._h.setBasis(b)

    def _shift_basis(self) -> None:
        """Shift the stored basis one step forward (receding horizon warm start): every
        per-step block of columns and rows (commands, states, slacks, moves, the power limit)
        moves one step earlier and its last step is repeated."""
        h = self._h
        basis = h.getBasis()
        if not basis.valid:
            return
        n, m, nx, ny = self.n, self.m, self.nx, self.ny
        n_mv = self.n_moves if self._moves else 0
        col = list(basis.col_status)
        row = list(basis.row_status)

        def shifted(xs: list[Any], blocks: list[tuple[int, int]]) -> list[Any]:
            out: list[Any] = []
            pos = 0
            for steps, width in blocks:
                blk = xs[pos:pos + steps * width]
                out += blk[width:] + blk[-width:] if steps > 1 else blk
                pos += steps * width
            return out + xs[pos:]

        col_blocks = [(n, m), (n, nx), (n, ny), (n, ny), (n_mv, m), (n_mv, m)]
        row_blocks = [(n, nx), (n, ny), (n, ny), (n_mv, m)]
        if self.options.power_limit is not None:
            row_blocks.append((n, 1))
        basis.col_status = shifted(col, col_blocks)
        basis.row_status = shifted(row, row_blocks)
        h.setBasis(basis)

    # -- solve -------------------------------------------------------------------------------
    def solve(self, *, t_zone0: float, t_amb: Any, solar: Any, q_int: Any, price: Any,
              t_lower: Any, t_upper: Any, theta: ThetaLike | None = None,
              warm_start: bool = True, x0: Any = None, w: Any = None,
              u_prev: Any = None) -> MPCResult:
        """Solve the MPC from the measured ``t_zone0`` [degC].

        Forecasts have ``N_c`` values, held over step i: ``t_amb`` [degC], ``solar`` (GHI
        [W/m2] or window-plane gains [W], see rc_model), ``q_int`` [W/m2], ``price``
        [EUR/kWh]; ``t_lower``/``t_upper`` [degC] bound the output at the end of step i
        (shape (N_c,), or (N_c, ny) for several outputs). ``x0`` (nx,) the state at the step
        start (default ``[t_zone0]``, required when nx > 1); ``w`` (N_c, nx) the disturbance
        increments (default from the model's ``e`` and the forecasts); ``u_prev`` (m,) the
        commands in force (the move penalty's reference; None = the first move is free).
        Raises :class:`ValidationError` for non-finite or mis-shaped inputs; a failed solve
        returns ``success=False`` with the reason.
        """
        t_start = _time.perf_counter()
        n, m, nx, ny = self.n, self.m, self.nx, self.ny
        if not (isinstance(t_zone0, int | float | np.floating) and math.isfinite(t_zone0)):
            raise ValidationError(f"t_zone0: expected a finite measured temperature in degC, "
                                  f"got {t_zone0!r}")
        lo0, hi0 = PLAUSIBLE["t_zone0"]
        if not lo0 <= t_zone0 <= hi0:
            raise ValidationError(f"t_zone0: {float(t_zone0)!r} degC is outside the plausible "
                                  f"range [{lo0:g}, {hi0:g}]")
        t_amb = _vector("t_amb", t_amb, n)
        solar = _vector("solar", solar, n)
        q_int = _vector("q_int", q_int, n)
        price = _vector("price", price, n)
        t_lower = _band("t_lower", t_lower, n, ny)
        t_upper = _band("t_upper", t_upper, n, ny)
        if theta is not None:
            self.set_theta(theta)
        h = self._h
        b_lo, b_hi = self.backoff_profile()
        backoff = float(max(b_lo[0], b_hi[0]))
        # row bounds: dynamics right-hand sides and the comfort band
        if nx == 1 and x0 is None:
            x_0 = np.array([float(t_zone0)])
        elif x0 is None:
            raise ValidationError(f"x0: a model with {nx} states needs the state at the step "
                                  f"start")
        else:
            x_0 = np.asarray(x0, dtype=float).reshape(-1)
            if x_0.shape != (nx,) or not np.all(np.isfinite(x_0)):
                raise ValidationError(f"x0: expected {nx} finite states, got {x0!r}")
        if w is None and self._rc1:
            r_w, _, alpha = self.theta
            d = self._disc
            rhs = d.b * (t_amb / r_w + q_int * self.area + alpha * solar)
            rhs[0] += d.a * float(x_0[0])
        else:
            if w is None:
                w_arr = self.model.disturbance(t_amb=t_amb, q_int_w=q_int * self.area,
                                               solar=solar)
            else:
                w_arr = np.asarray(w, dtype=float).reshape(n, nx) if np.size(w) == n * nx \
                    else np.asarray(w, dtype=float)
                if w_arr.shape != (n, nx) or not np.all(np.isfinite(w_arr)):
                    raise ValidationError(f"w: expected ({n}, {nx}) finite disturbance "
                                          f"increments, got shape {np.shape(w)}")
            w_arr = w_arr.copy()
            w_arr[0] += self.model.a @ x_0
            rhs = w_arr.reshape(-1)
        lo, hi = self._row_lo, self._row_hi
        r_lo = n * nx
        lo[:r_lo] = rhs
        hi[:r_lo] = rhs
        lo[r_lo:r_lo + n * ny] = (t_lower + b_lo[:, None]).reshape(-1)
        hi[r_lo + n * ny:self._r_mv] = (t_upper - b_hi[:, None]).reshape(-1)
        if self._moves:
            r = self._r_mv
            if u_prev is None:
                lo[r:r + m] = -self._inf
                hi[r:r + m] = self._inf
            else:
                up = np.clip(np.asarray(u_prev, dtype=float).reshape(-1), 0.0, 1.0)
                if up.shape != (m,) or not np.all(np.isfinite(up)):
                    raise ValidationError(f"u_prev: expected {m} finite commands, got "
                                          f"{u_prev!r}")
                lo[r:r + m] = up
                hi[r:r + m] = up
        h.changeRowsBounds(self._nrow, self._all_rows, lo, hi)
        # costs of u
        cu = (price * (self.dt / _J_PER_KWH))[:, None] * self.p_max[None, :]
        self._energy_u = cu.reshape(-1)  # the tariff's cost of u (the reported energy cost)
        floor = self.options.price_floor
        if floor is not None and float(price.min()) < floor:
            cu = (np.maximum(price, floor) * (self.dt / _J_PER_KWH))[:, None] \
                * self.p_max[None, :]
        self._cost_u = cu.reshape(-1)
        h.changeColsCost(n * m, self._u_cols, self._cost_u)
        if not warm_start:
            h.clearSolver()
        elif self._restored_basis is not None:
            # the first solve after restore(): the saved basis is the warm start, exactly as in
            # the run the state was saved from (which restores itself at each checkpoint)
            h.clearSolver()
            self._set_basis(self._restored_basis)
        elif self._has_basis and self.options.shift_basis:
            self._shift_basis()
        self._restored_basis = None
        t_run = _time.perf_counter()
        try:
            status = self._run()
            if status != self._kopt and warm_start and status != self._kinfeasible:
                # a warm start can end without an optimum (HiGHS 'Unknown': measured a few
                # times a month on the two-state LP, more on larger ones); once more from scratch
                self.n_retries += 1
                h.clearSolver()
                status = self._run()
        except Exception as exc:  # noqa: BLE001 -- never raise inside the loop
            return self._failure("error", f"HiGHS raised {type(exc).__name__}: {exc}",
                                 t_start, backoff)
        solve_time = _time.perf_counter() - t_run
        self.n_solves += 1
        if status != self._kopt:
            self._has_basis = False
            h.clearSolver()
            msg = h.modelStatusToString(status)
            log.warning("MPC solve failed: %s", msg)
            return self._failure(str(msg), f"HiGHS did not reach an optimum: {msg}", t_start,
                                 backoff, solve_time=solve_time)
        self._has_basis = True
        x = np.asarray(h.getSolution().col_value)
        _, cx, cl, ch = self._cols()
        u = np.clip(x[:cx].reshape(n, m), 0.0, 1.0)
        if self.options.net_opposing and self._opposing(u):
            u = net_opposing(u, self.gain)
        xs = np.empty((n + 1, nx))
        xs[0] = x_0
        xs[1:] = x[cx:cl].reshape(n, nx)
        y = xs @ self.model.c[0]
        y[0] = float(t_zone0)
        power = u @ self.p_max
        energy = float(power.sum() * self.dt / _J_PER_KWH)
        s_lo = np.maximum(x[cl:ch].reshape(n, ny), 0.0)
        s_hi = np.maximum(x[ch:ch + n * ny].reshape(n, ny), 0.0)
        return MPCResult(
            status="optimal", success=True, message="optimal",
            u=u, t_pred=y, slack_lower=s_lo[:, 0] if ny == 1 else s_lo,
            slack_upper=s_hi[:, 0] if ny == 1 else s_hi,
            cost=float(h.getObjectiveValue()),  # = getInfo()'s, without copying the info
            energy_cost=float(self._energy_u @ u.reshape(-1)), energy=energy, power=power,
            q_hvac=u @ self.gain, backoff=backoff, solve_time=solve_time,
            total_time=_time.perf_counter() - t_start,
            iterations=int(h.getInfoValue("simplex_iteration_count")[1]), x_pred=xs)

    def _opposing(self, u: np.ndarray) -> bool:
        """Whether a step of the plan ``u`` (N, m) has a heater and a cooler on at once (else
        :func:`net_opposing` leaves it as it is: its delivered heats are sums of positive
        terms, each on only when its command is)."""
        heat, cool = self.gain > 0, self.gain < 0
        if not heat.any() or not cool.any():
            return False
        on = u > 0.0
        return bool((on[:, heat].any(axis=1) & on[:, cool].any(axis=1)).any())

    def _run(self) -> Any:
        """One HiGHS run; returns the model status. HiGHS's time limit counts the object's
        whole life: it is set to this run's."""
        h = self._h
        h.setOptionValue("time_limit", float(h.getRunTime()) + float(self.options.time_limit))
        h.run()
        return h.getModelStatus()

    def _failure(self, status: str, message: str, t_start: float, backoff: float,
                 solve_time: float = 0.0) -> MPCResult:
        n, m = self.n, self.m
        nan = np.full(n, np.nan)
        return MPCResult(status=status, success=False, message=message,
                         u=np.zeros((n, m)), t_pred=np.full(n + 1, np.nan), slack_lower=nan,
                         slack_upper=nan.copy(), cost=math.nan, energy_cost=math.nan,
                         energy=math.nan, power=nan.copy(), q_hvac=nan.copy(), backoff=backoff,
                         solve_time=solve_time, total_time=_time.perf_counter() - t_start)
