"""Event-triggered system identification of the 1R1C parameters (the paper's eqs. 4 and 5).

:func:`identify` is a bounded least-squares fit (``scipy.optimize.least_squares``, trust-region
reflective, analytic Jacobian) in log-parameters ``p = log(theta)``, so that ``r_w ~ 1e-2`` and
``c_z ~ 1e7`` are equally well conditioned; bounds are the setup's ``[theta_lower,
theta_upper]``, the start is the current theta (warm start). Two objectives:

``one-step`` (the paper's eq. 4)
    ``sum_k xi_k eps_k^2`` with ``eps_k = T[k+1] - f(T[k], u[k], e[k], theta)``.
``multi-step`` (ours)
    the simulation error over the prediction horizon ``H``: the window is cut into chained
    segments of ``H`` steps, each simulated from its *measured* initial state; the residuals are
    ``T_meas - T_sim`` over each segment. This is what the MPC needs (one-step fits were ~4 K off
    4-8 h ahead on an EnergyPlus plant, DESIGN §6).

Pairs (one-step) or segments (multi-step) touching a NaN are dropped and counted.

:func:`trigger_rmse` is eq. 5; :class:`SIPolicy` decides at each step whether to identify
(modes ``event``, ``event-relative``, ``every_step``, ``periodic``, ``never``).
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from semantic_mpc.choices import SI_MODES, SI_OBJECTIVES
from semantic_mpc.control.rc_model import (
    ThetaLike,
    as_theta_array,
    simulate_jacobian,
)
from semantic_mpc.control.setup import ControllerSetup, Theta
from semantic_mpc.errors import IdentificationError, ValidationError

__all__ = [
    "OBJECTIVES",
    "SI_MODES",
    "SIData",
    "SIDecision",
    "SIPolicy",
    "SIResult",
    "identify",
    "trigger_rmse",
    "window_rmse",
]

log = logging.getLogger(__name__)

OBJECTIVES = SI_OBJECTIVES


@dataclass(kw_only=True)
class SIResult:
    """One identification. ``theta`` is the fit (the start value when ``success`` is False);
    ``cost`` = 0.5 sum of weighted squared residuals [K^2]; ``rmse`` [K] of the residuals;
    ``n_used``/``n_dropped`` residuals kept / dropped for NaN; ``nfev`` model evaluations;
    ``time`` [s]."""

    status: str
    success: bool
    message: str
    theta: Theta
    cost: float
    rmse: float
    n_used: int
    n_dropped: int
    nfev: int
    time: float
    objective: str = "one-step"


@dataclass(frozen=True, kw_only=True)
class SIData:
    """Measured history, oldest first, one value per step of dt: ``t_zone`` [degC], ``t_amb``
    [degC], ``q_hvac`` [W] delivered, ``q_int`` [W/m2], ``solar`` (GHI [W/m2] or window gains
    [W]). Inputs at index k are those held over ``[k, k+1)``."""

    t_zone: np.ndarray
    t_amb: np.ndarray
    q_hvac: np.ndarray
    q_int: np.ndarray
    solar: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.t_zone).size
        for name in ("t_zone", "t_amb", "q_hvac", "q_int", "solar"):
            arr = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if arr.size != n:
                raise ValidationError(f"SIData.{name}: expected {n} values like t_zone, got "
                                      f"{arr.size}")
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.t_zone.size)

    def __getitem__(self, index: slice) -> SIData:
        """A slice of the history (e.g. ``data[:k + 1]``, the samples up to step k)."""
        if not isinstance(index, slice):
            raise ValidationError(f"SIData: expected a slice, got {type(index).__name__}")
        return SIData(**{k: getattr(self, k)[index] for k in ("t_zone", "t_amb", "q_hvac",
                                                              "q_int", "solar")})

    def tail(self, n: int) -> SIData:
        """The last ``n`` samples."""
        return SIData(**{k: getattr(self, k)[-n:] for k in ("t_zone", "t_amb", "q_hvac",
                                                            "q_int", "solar")})

    def arrays(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("t_zone", "t_amb", "q_hvac", "q_int", "solar")}


# -- residuals ----------------------------------------------------------------------------------
def _prepare(t_zone: Any, t_amb: Any, q_hvac: Any, q_int: Any, solar: Any
             ) -> tuple[np.ndarray, ...]:
    t_zone = np.asarray(t_zone, dtype=float).reshape(-1)
    n = t_zone.size
    out = [t_zone]
    for name, x in (("t_amb", t_amb), ("q_hvac", q_hvac), ("q_int", q_int),
                    ("solar", solar)):
        if (type(x) is np.ndarray and x.dtype == np.float64 and x.ndim == 1 and x.size == n
                and n > 1):  # already what the lines below make of it (an SIData's arrays)
            out.append(x)
            continue
        arr = np.atleast_1d(np.asarray(x, dtype=float)).reshape(-1)
        if arr.size == 1:
            arr = np.full(n, arr.item())
        elif arr.size == n - 1:
            arr = np.append(arr, np.nan)
        if arr.size != n:
            raise IdentificationError(f"{name}: expected {n} (or {n - 1}) values like t_zone, "
                                      f"got {arr.size}")
        out.append(arr)
    return tuple(out)


def _theta_floats(theta: np.ndarray) -> tuple[float, float, float]:
    """``theta`` as three floats, checked as :func:`as_theta_array` checks it (which raises
    the error when it is invalid)."""
    r_w, c_z, alpha = theta.tolist()
    if not (r_w > 0 and c_z > 0 and alpha >= 0 and math.isfinite(r_w) and math.isfinite(c_z)
            and math.isfinite(alpha)):
        as_theta_array(theta)  # raises naming the values
    return r_w, c_z, alpha


class _OneStep:
    """Eq. 4's residuals on the usable pairs of a window.

    The arithmetic is that of :func:`~semantic_mpc.control.rc_model.one_step_predict` and
    :func:`~semantic_mpc.control.rc_model.one_step_jacobian`, operation for operation (so the
    fit is bit-identical to one that calls them), with the per-call argument handling hoisted
    out: the fit evaluates them a few times per identification, at every step.
    """

    def __init__(self, t_zone: np.ndarray, t_amb: np.ndarray, q_hvac: np.ndarray,
                 q_int: np.ndarray, solar: np.ndarray, area: float, dt: float,
                 weights: np.ndarray | None) -> None:
        n = t_zone.size - 1
        ok = np.isfinite(t_zone[:-1]) & np.isfinite(t_zone[1:])
        for x in (t_amb, q_hvac, q_int, solar):
            ok &= np.isfinite(x[:-1])
        self.n_total = max(n, 0)
        self.n_used = int(np.count_nonzero(ok))
        if n > 0 and self.n_used == n:  # every pair usable: views, no gathers
            sel: slice | np.ndarray = slice(0, n)
            self.x = t_zone[:-1]
            self.y = t_zone[1:]
        else:
            sel = np.flatnonzero(ok)
            self.x = t_zone[sel]
            self.y = t_zone[sel + 1]
        self.area = area
        self.dt = dt
        self.t_amb = t_amb[sel]
        self.q_hvac = q_hvac[sel]
        self.solar = solar[sel]
        self.q_int_w = q_int[sel] * area  # [W], as one_step_predict forms it
        self.sw = None if weights is None else np.sqrt(weights[sel])

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        r_w, c_z, alpha = _theta_floats(theta)
        a = math.exp(-self.dt / (r_w * c_z))  # discretise()
        b = r_w * (1.0 - a)
        pred = a * self.x + b * (self.t_amb / r_w + self.q_hvac + self.q_int_w
                                 + alpha * self.solar)
        res = self.y - pred
        return res if self.sw is None else self.sw * res

    def _prediction_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, ...]:
        """The columns of ``one_step_jacobian`` (d prediction / d (r_w, c_z, alpha))."""
        r_w, c_z, alpha = _theta_floats(theta)
        dt = self.dt
        a = math.exp(-dt / (r_w * c_z))  # _partials()
        da_dr = a * dt / (r_w * r_w * c_z)
        da_dc = a * dt / (r_w * c_z * c_z)
        one_m_a = 1.0 - a
        w = self.q_hvac + self.q_int_w + alpha * self.solar
        gap = self.x - self.t_amb - r_w * w
        return (da_dr * gap + one_m_a * w, da_dc * gap, one_m_a * r_w * self.solar)

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        cols = self._prediction_jacobian(theta)
        jac = np.empty((self.x.size, 3))
        for j, c in enumerate(cols):
            jac[:, j] = c if self.sw is None else self.sw * c
        return -jac

    def log_jacobian(self, theta: np.ndarray, free: np.ndarray) -> np.ndarray:
        """``(jacobian(theta) * theta)[:, free]``: the Jacobian in the free log-parameters."""
        cols = self._prediction_jacobian(theta)
        th = theta.tolist()
        idx = np.flatnonzero(free).tolist()
        # laid out as that indexing lays it out (Fortran order): least_squares' products
        # with it round differently for another layout
        buf = np.empty((len(idx), self.x.size))
        for o, j in enumerate(idx):
            if self.sw is None:  # (-1 * J) * theta == J * (-theta), exactly
                np.multiply(cols[j], -th[j], out=buf[o])
            else:
                buf[o] = -self.sw * cols[j] * th[j]
        return buf.T


class _MultiStep:
    def __init__(self, t_zone: np.ndarray, t_amb: np.ndarray, q_hvac: np.ndarray,
                 q_int: np.ndarray, solar: np.ndarray, area: float, dt: float,
                 weights: np.ndarray | None, horizon: int) -> None:
        n = t_zone.size - 1
        h = int(horizon)
        n_seg = n // h
        self.n_total = max(n, 0)
        idx = np.arange(n_seg * h).reshape(n_seg, h) if n_seg else np.empty((0, h), dtype=int)
        # a step is usable when its target state and its inputs are finite; a segment also
        # needs its measured initial state
        ok_pair = np.isfinite(t_zone[1:])
        for x in (t_amb, q_hvac, q_int, solar):
            ok_pair &= np.isfinite(x[:-1])
        if n_seg:
            seg_ok = np.isfinite(t_zone[idx[:, 0]]) & ok_pair[idx].all(axis=1)
        else:
            seg_ok = np.zeros(0, bool)
        keep = idx[seg_ok]
        self.n_used = int(keep.size)
        self.t0 = t_zone[keep[:, 0]] if keep.size else np.empty(0)
        self.y = t_zone[keep + 1]
        self.inp = dict(t_amb=t_amb[keep], q_hvac=q_hvac[keep], q_int=q_int[keep],
                        solar=solar[keep], area=area, dt=dt)
        self.sw = (np.ones(keep.shape) if weights is None else np.sqrt(weights[keep])).reshape(-1)
        self._cache: tuple[bytes, np.ndarray, np.ndarray] | None = None

    def _sim(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = theta.tobytes()
        if self._cache is None or self._cache[0] != key:
            x, s = simulate_jacobian(theta, t0=self.t0, **self.inp)
            self._cache = (key, x, s)
        return self._cache[1], self._cache[2]

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        x, _ = self._sim(theta)
        return self.sw * (self.y - x[:, 1:]).reshape(-1)

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        _, s = self._sim(theta)
        return -self.sw[:, None] * s[:, 1:, :].reshape(-1, 3)

    def log_jacobian(self, theta: np.ndarray, free: np.ndarray) -> np.ndarray:
        """``(jacobian(theta) * theta)[:, free]``: the Jacobian in the free log-parameters."""
        return (self.jacobian(theta) * theta[None, :])[:, free]


def _problem(objective: str, arrays: tuple[np.ndarray, ...], area: float, dt: float,
             weights: np.ndarray | None, horizon: int | None):
    if objective == "one-step":
        t_zone, t_amb, q_hvac, q_int, solar = arrays
        return _OneStep(t_zone, t_amb, q_hvac, q_int, solar, area, dt, weights)
    if objective == "multi-step":
        if horizon is None or int(horizon) < 1:
            raise IdentificationError(f"horizon: the multi-step objective needs a horizon of at "
                                      f"least 1 step, got {horizon!r}")
        t_zone, t_amb, q_hvac, q_int, solar = arrays
        return _MultiStep(t_zone, t_amb, q_hvac, q_int, solar, area, dt, weights, int(horizon))
    raise IdentificationError(f"objective: expected one of {list(OBJECTIVES)}, got "
                              f"{objective!r}")


def _theta(x: Any, name: str) -> np.ndarray:
    if isinstance(x, Theta):  # as as_theta_array makes it, without its array checks
        r_w, c_z, alpha = v = x.as_tuple()
        if (r_w > 0 and c_z > 0 and alpha >= 0 and math.isfinite(r_w) and math.isfinite(c_z)
                and math.isfinite(alpha)):
            return np.array(v, dtype=float)
    try:
        return as_theta_array(x, name=name)
    except ValidationError as exc:
        raise IdentificationError(str(exc)) from exc


def identify(*, theta0: ThetaLike, lower: ThetaLike, upper: ThetaLike, t_zone: Any, t_amb: Any, q_hvac: Any, q_int: Any,
             solar: Any, area: float, dt: float, objective: str = "one-step",
             horizon: int | None = None, weights: Any = None, ftol: float = 1e-10,
             xtol: float = 1e-10, max_nfev: int = 200) -> SIResult:
    """Fit theta = (r_w [K/W], c_z [J/K], alpha) to measured data (eq. 4).

    ``t_zone`` [degC] holds N samples; ``t_amb`` [degC], ``q_hvac`` [W], ``q_int`` [W/m2],
    ``solar`` hold N (last unused) or N-1 values (scalars broadcast). ``weights`` (xi_k, one
    per sample k, default 1). ``horizon`` [steps] is required for ``objective='multi-step'``.
    Raises :class:`IdentificationError` for a bad set-up; a fit that fails returns
    ``success=False``.
    """
    t_start = _time.perf_counter()
    th0, lo, hi = _theta(theta0, "theta0"), _theta(lower, "lower"), _theta(upper, "upper")
    names = ("r_w", "c_z", "alpha")
    for i, nm in enumerate(names):
        if not lo[i] <= hi[i]:
            raise IdentificationError(f"lower.{nm}: {lo[i]!r} is above upper.{nm} {hi[i]!r}")
    if not (math.isfinite(area) and area > 0):
        raise IdentificationError(f"area: expected a positive floor area in m2, got {area!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a positive step in s, got {dt!r}")
    arrays = _prepare(t_zone, t_amb, q_hvac, q_int, solar)
    w = None
    if weights is not None:
        w = np.asarray(weights, dtype=float).reshape(-1)
        if w.size != arrays[0].size - 1 and w.size != arrays[0].size:
            raise IdentificationError(f"weights: expected {arrays[0].size - 1} values, got "
                                      f"{w.size}")
        if np.any(~np.isfinite(w)) or np.any(w < 0):
            raise IdentificationError("weights: expected finite non-negative values")
        w = np.append(w, 1.0) if w.size == arrays[0].size - 1 else w
    prob = _problem(objective, arrays, float(area), float(dt), w, horizon)
    n_dropped = prob.n_total - prob.n_used
    start = Theta.from_sequence(th0)
    if prob.n_used < 3:
        return SIResult(status="insufficient_data", success=False,
                        message=f"only {prob.n_used} valid residuals after dropping "
                                f"{n_dropped} with NaN (need >= 3)", theta=start,
                        cost=math.nan, rmse=math.nan, n_used=prob.n_used, n_dropped=n_dropped,
                        nfev=0, time=_time.perf_counter() - t_start, objective=objective)
    # log-parameters; alpha's lower bound may be 0
    tiny = 1e-12
    p_lo = np.log(np.maximum(lo, tiny))
    p_lo[lo <= 0] = -np.inf
    p_hi = np.log(np.maximum(hi, tiny))
    p0 = np.clip(np.log(np.maximum(th0, np.maximum(lo, tiny))), p_lo, p_hi)
    fixed = p_lo >= p_hi  # degenerate bounds: keep the parameter fixed
    free = ~fixed
    p_base = p0.copy()

    def full(p_free: np.ndarray) -> np.ndarray:
        p = p_base.copy()
        p[free] = p_free
        return np.exp(p)

    def fun(p_free: np.ndarray) -> np.ndarray:
        return prob.residuals(full(p_free))

    def jac(p_free: np.ndarray) -> np.ndarray:
        return prob.log_jacobian(full(p_free), free)

    from scipy.optimize import least_squares

    if not free.any():
        theta = full(p0[free])
        r = prob.residuals(theta)
        return SIResult(status="fixed", success=True, message="all parameters fixed by bounds",
                        theta=Theta.from_sequence(theta), cost=float(0.5 * r @ r),
                        rmse=float(np.sqrt(np.mean(r * r))), n_used=prob.n_used,
                        n_dropped=n_dropped, nfev=1, time=_time.perf_counter() - t_start,
                        objective=objective)
    lo_f, hi_f = p_lo[free], p_hi[free]
    x0 = np.clip(p0[free], np.nextafter(lo_f, np.inf), np.nextafter(hi_f, -np.inf))
    try:
        sol = least_squares(fun, x0, jac=jac, bounds=(lo_f, hi_f), method="trf", ftol=ftol,
                            xtol=xtol, gtol=1e-12, max_nfev=max_nfev, x_scale=1.0)
    except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
        return SIResult(status="error", success=False, message=f"least_squares failed: {exc}",
                        theta=start, cost=math.nan, rmse=math.nan, n_used=prob.n_used,
                        n_dropped=n_dropped, nfev=0, time=_time.perf_counter() - t_start,
                        objective=objective)
    theta = full(sol.x)
    r = prob.residuals(theta)
    ok = bool(sol.status > 0 and np.all(np.isfinite(theta)))
    return SIResult(status="converged" if ok else "failed", success=ok, message=str(sol.message),
                    theta=Theta.from_sequence(theta) if ok else start, cost=float(sol.cost),
                    rmse=float(np.sqrt(np.mean(r * r))), n_used=prob.n_used,
                    n_dropped=n_dropped, nfev=int(sol.nfev),
                    time=_time.perf_counter() - t_start, objective=objective)


def trigger_rmse(theta: Theta | Sequence[float], *, t_zone: Any, t_amb: Any, q_hvac: Any,
                 q_int: Any, solar: Any, area: float, dt: float) -> float:
    """Eq. 5: RMSE [K] of the one-step errors over the given window (NaN pairs skipped; NaN
    when no pair is valid)."""
    arrays = _prepare(t_zone, t_amb, q_hvac, q_int, solar)
    t_z, t_a, q_h, q_i, sol = arrays
    prob = _OneStep(t_z, t_a, q_h, q_i, sol, float(area), float(dt), None)
    if prob.n_used == 0:
        return math.nan
    r = prob.residuals(as_theta_array(theta))
    return float(np.sqrt(np.mean(r * r)))


def window_rmse(theta: Theta | Sequence[float], data: SIData, *, area: float, dt: float,
                objective: str = "one-step", horizon: int | None = None) -> float:
    """RMSE [K] of ``objective``'s residuals on ``data`` with ``theta`` (NaN if none valid)."""
    arrays = _prepare(**data.arrays())
    if objective == "multi-step" and horizon is not None:
        horizon = max(1, min(int(horizon), len(data) - 1))
    prob = _problem(objective, arrays, float(area), float(dt), None, horizon)
    if prob.n_used == 0:
        return math.nan
    r = prob.residuals(as_theta_array(theta))
    return float(np.sqrt(np.mean(r * r)))


# -- policy ------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class SIDecision:
    """What :meth:`SIPolicy.decide` did at step ``k``: ``rmse`` [K] of the trigger window with
    the θ in force (NaN before N_t samples), the ``threshold`` [K] it was compared with,
    ``triggered`` (an SI was run), ``accepted`` (its θ replaced the old one), ``theta`` the θ in
    force afterwards, ``reason`` in words, ``si`` the :class:`SIResult` (or None), ``time`` [s]."""

    k: int
    rmse: float
    threshold: float
    triggered: bool
    accepted: bool
    theta: Theta
    reason: str
    si: SIResult | None = None
    time: float = 0.0


class SIPolicy:
    """When to identify, and with what (DESIGN §6).

    mode:
        ``event`` (the paper): RMSE over the last N_t one-step errors > ``threshold`` (ρ);
        ``event-relative`` (ours): RMSE > max(ρ, reference + ``margin``), the reference being the
        RMSE measured on the N_t samples *after* the last accepted fit (no trigger until they
        exist) and decaying with ``reference_half_life`` [s]; before the first fit, ρ alone;
        after a rejected fit the current RMSE becomes the reference (θ cannot do better);
        ``every_step`` (the paper's "MHE"-like comparison); ``periodic`` (every
        ``period_hours``); ``never`` (θ0 throughout).
    RMSE is evaluated once N_t+1 samples exist and an SI runs once ``min_samples``+1 exist
    (default N_s, the paper: a full identification window; ours starts earlier, on the data
    there is, the bounds keeping the fit sane) on the last N_s+1 of them (or all there are). A fit that is worse on the trigger window than the θ in force
    (by ``objective``'s RMSE) is rejected and counted.
    """

    def __init__(self, setup: ControllerSetup, *, mode: str = "event",
                 threshold: float | None = None, margin: float = 0.05,
                 period_hours: float = 24.0, objective: str = "one-step",
                 horizon: int | None = None, reference_half_life: float = 7 * 86400.0,
                 theta: Theta | None = None, min_samples: int | None = None) -> None:
        if mode not in SI_MODES:
            raise IdentificationError(f"mode: expected one of {list(SI_MODES)}, got {mode!r}")
        if objective not in OBJECTIVES:
            raise IdentificationError(f"objective: expected one of {list(OBJECTIVES)}, got "
                                      f"{objective!r}")
        rho = setup.trigger_threshold if threshold is None else threshold
        if not (math.isfinite(rho) and rho > 0):
            raise IdentificationError(f"threshold: expected a positive RMSE in K, got {rho!r}")
        if not (math.isfinite(margin) and margin >= 0):
            raise IdentificationError(f"margin: expected a non-negative margin in K, got "
                                      f"{margin!r}")
        if not (math.isfinite(period_hours) and period_hours > 0):
            raise IdentificationError(f"period_hours: expected > 0, got {period_hours!r}")
        if not reference_half_life > 0:
            raise IdentificationError(f"reference_half_life: expected > 0 s, got "
                                      f"{reference_half_life!r}")
        self.setup = setup
        self.mode = mode
        self.threshold = float(rho)
        self.margin = float(margin)
        self.period_steps = max(1, int(round(period_hours * 3600.0 / setup.dt)))
        self.objective = objective
        self.horizon = int(horizon) if horizon is not None else setup.n_c
        self.half_life = float(reference_half_life)
        self.theta = theta or setup.theta0
        self.n_t = setup.n_t
        self.n_s = setup.n_s
        n_min = self.n_s if min_samples is None else int(min_samples)
        if not 2 <= n_min <= self.n_s:
            raise IdentificationError(f"min_samples: expected 2..N_s={self.n_s} samples, got "
                                      f"{min_samples!r}")
        self.n_min = n_min
        # counters
        self.n_triggers = 0
        self.n_accepted = 0
        self.n_rejected = 0
        self.n_failed = 0
        self.si_time = 0.0
        self.history: list[SIDecision] = []
        self._rmse_cache: tuple[SIData, _OneStep, dict[bytes, float]] | None = None
        # event-relative state
        self.reference: float | None = None
        self._ref_k: int | None = None
        self._last_fit_k: int | None = None
        self._last_si_k: int | None = None

    # -- helpers -----------------------------------------------------------------------------
    def _rmse(self, theta: Theta, data: SIData) -> float:
        return self._one_step_rmse(theta, data)

    def _fit_rmse(self, theta: Theta, data: SIData) -> float:
        if self.objective == "one-step":
            return self._one_step_rmse(theta, data)
        return window_rmse(theta, data, area=self.setup.floor_area, dt=self.setup.dt,
                           objective=self.objective, horizon=self.horizon)

    def _one_step_rmse(self, theta: Theta, data: SIData) -> float:
        """:func:`trigger_rmse` (= the one-step :func:`window_rmse`) of ``theta`` on ``data``.

        A decision measures the trigger window up to three times (the trigger, then the θ in
        force and the fit compared on it): the window's residual problem and each θ's RMSE are
        kept for the decision (:meth:`decide` clears them)."""
        c = self._rmse_cache
        if c is None or c[0] is not data:
            t_z, t_a, q_h, q_i, sol = _prepare(**data.arrays())
            c = self._rmse_cache = (data, _OneStep(t_z, t_a, q_h, q_i, sol,
                                                   float(self.setup.floor_area),
                                                   float(self.setup.dt), None), {})
        th = as_theta_array(theta)
        key = th.tobytes()
        value = c[2].get(key)
        if value is None:
            prob = c[1]
            if prob.n_used == 0:
                value = math.nan
            else:
                r = prob.residuals(th)
                value = float(np.sqrt(np.mean(r * r)))
            c[2][key] = value
        return value

    def _identify(self, data: SIData) -> SIResult:
        """One identification on ``data`` from the θ in force (subclasses fit other models)."""
        return identify(theta0=self.theta, lower=self.setup.theta_lower,
                        upper=self.setup.theta_upper, **data.arrays(),
                        area=self.setup.floor_area, dt=self.setup.dt, objective=self.objective,
                        horizon=self.horizon if self.objective == "multi-step" else None)

    def _compare_window(self, window: SIData, trig_win: SIData | None) -> SIData | None:
        """The data a fit is compared on with the θ in force (the trigger window)."""
        return trig_win

    def _theta_of(self, res: SIResult) -> Any:
        """The fitted parameters of ``res`` in this policy's θ type."""
        return res.theta

    def _theta_from(self, values: Any) -> Any:
        return Theta.from_sequence(values)

    def current_threshold(self, k: int) -> float:
        """The RMSE [K] above which the policy fires at step ``k`` (inf when it cannot)."""
        if self.mode == "event":
            return self.threshold
        if self.mode == "event-relative":
            if self._last_fit_k is not None and self.reference is None:
                return math.inf  # waiting for fresh data after the fit
            if self.reference is None:
                return self.threshold
            ref_k = k if self._ref_k is None else self._ref_k  # (a step 0 reference is valid)
            decay = 0.5 ** ((k - ref_k) * self.setup.dt / self.half_life)
            return max(self.threshold, self.reference * decay + self.margin)
        return math.inf

    @property
    def last_fit_k(self) -> int | None:
        """Step of the last accepted fit (None before the first)."""
        return self._last_fit_k

    @property
    def last_si_k(self) -> int | None:
        """Step of the last identification run (None before the first)."""
        return self._last_si_k

    def needs_window(self, k: int, rmse: float) -> bool:
        """Whether :meth:`decide` must see the measured window at step ``k``.

        ``rmse`` [K] is the caller's running RMSE of the last N_t one-step errors with the θ in
        force (NaN before N_t of them exist): the event modes fire on it, so a caller that
        keeps it can skip reading the window on every other step. Also True once the N_t
        fresh samples after an accepted fit exist (``event-relative`` measures its reference
        on them) and whenever ``every_step`` / ``periodic`` are due.
        """
        if (self.mode == "event-relative" and self._last_fit_k is not None
                and self.reference is None and k - self._last_fit_k >= self.n_t):
            return True
        if k < self.n_min:
            return False
        if self.mode in ("event", "event-relative"):
            return bool(math.isfinite(rmse) and rmse > self.current_threshold(k))
        if self.mode == "every_step":
            return True
        if self.mode == "periodic":
            return self._last_si_k is None or k - self._last_si_k >= self.period_steps
        return False

    _STATE = ("n_triggers", "n_accepted", "n_rejected", "n_failed", "si_time", "reference",
              "_ref_k", "_last_fit_k", "_last_si_k")

    def state(self) -> dict[str, Any]:
        """The policy's state (θ in force, counters, trigger reference), JSON-serialisable."""
        out: dict[str, Any] = {n.lstrip("_"): getattr(self, n) for n in self._STATE}
        out["theta"] = list(self.theta.as_tuple())
        return out

    def restore(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state` (on a policy built with the same setup and options)."""
        for n in self._STATE:
            setattr(self, n, state[n.lstrip("_")])
        self.theta = self._theta_from(state["theta"])

    @property
    def counts(self) -> dict[str, float]:
        return {"triggers": self.n_triggers, "accepted": self.n_accepted,
                "rejected": self.n_rejected, "failed": self.n_failed, "si_time": self.si_time}

    # -- decision ----------------------------------------------------------------------------
    def decide(self, k: int, window: SIData, *, rmse: float | None = None) -> SIDecision:
        """Decide at step ``k`` given the measured history ``window`` (oldest first, at least
        the last N_s+1 samples; the last sample is the current one, its inputs unused).
        ``rmse`` [K]: the caller's running RMSE of the last N_t one-step errors (a filter's
        innovations), used instead of recomputing it on the window when given and finite."""
        try:
            return self._decide(k, window, rmse)
        finally:
            self._rmse_cache = None

    def _decide(self, k: int, window: SIData, rmse: float | None) -> SIDecision:
        n = len(window)
        given = rmse if rmse is not None and math.isfinite(rmse) else None
        rmse = math.nan
        trig_win = window.tail(self.n_t + 1) if n >= self.n_t + 1 else None
        if trig_win is not None and self.mode != "never":
            rmse = self._rmse(self.theta, trig_win) if given is None else given
            # event-relative: measure the reference on fresh data after a fit
            if (self.mode == "event-relative" and self._last_fit_k is not None
                    and self.reference is None and k - self._last_fit_k >= self.n_t):
                self.reference = rmse
                self._ref_k = k
        thr = self.current_threshold(k)
        fire = False
        if self.mode == "never" or trig_win is None:
            reason = "never" if self.mode == "never" else f"fewer than N_t+1={self.n_t + 1} samples"
        elif self.mode in ("event", "event-relative"):
            fire = bool(math.isfinite(rmse) and rmse > thr)
            reason = f"RMSE {rmse:.3f} K {'>' if fire else '<='} {thr:.3f} K"
        elif self.mode == "every_step":
            fire, reason = True, "every step"
        else:  # periodic
            fire = self._last_si_k is None or k - self._last_si_k >= self.period_steps
            reason = f"periodic every {self.period_steps} steps"
        if fire and n < self.n_min + 1:
            fire = False
            reason += f"; waiting for {self.n_min + 1} samples"
        if not fire:
            dec = SIDecision(k=k, rmse=rmse, threshold=thr, triggered=False, accepted=False,
                             theta=self.theta, reason=reason)
            return dec
        self.n_triggers += 1
        self._last_si_k = k
        t0 = _time.perf_counter()
        si_win = window.tail(self.n_s + 1)
        res = self._identify(si_win)
        accepted = False
        if not res.success:
            self.n_failed += 1
            reason += f"; SI failed: {res.message}"
        else:
            cmp_win = self._compare_window(window, trig_win)
            old = self._fit_rmse(self.theta, cmp_win) if cmp_win is not None else math.inf
            new = (self._fit_rmse(self._theta_of(res), cmp_win) if cmp_win is not None
                   else 0.0)
            if math.isfinite(old) and not new <= old:
                self.n_rejected += 1
                reason += f"; fit rejected ({new:.3f} K > {old:.3f} K on the trigger window)"
                if self.mode == "event-relative" and math.isfinite(rmse):
                    # no better θ exists for these data: the current RMSE is the floor
                    self.reference = rmse
                    self._ref_k = k
            else:
                accepted = True
                self.n_accepted += 1
                self.theta = self._theta_of(res)
                self._last_fit_k = k
                self.reference = None
                self._ref_k = None
                reason += "; fit accepted"
        elapsed = _time.perf_counter() - t0
        self.si_time += elapsed
        dec = SIDecision(k=k, rmse=rmse, threshold=thr, triggered=True, accepted=accepted,
                         theta=self.theta, reason=reason, si=res, time=elapsed)
        self.history.append(dec)
        log.debug("SI at step %d: %s", k, reason)
        return dec
