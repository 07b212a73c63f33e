"""Identification of the two-state model (:mod:`semantic_mpc.control.rc2`) on multi-step error.

What the MPC needs is the model's error over its horizon, so the objective is the simulation
error over segments of ``horizon`` (N_c) steps, like the 1R1C's ``multi-step`` objective of
:mod:`semantic_mpc.control.identification`; the difference is the unmeasured mass: each
segment starts from the Kalman filter's estimate of (t_air, t_mass) at its first step, the
filter (:func:`semantic_mpc.control.kalman.filter_window`) re-run over the window with the
current θ2 — which is how the controller starts each MPC solve.

Algorithm (:func:`identify2`):

1. Segments: ``n_seg = (N - 1) // H`` chained segments aligned to the *end* of the window (the
   most recent data; the remainder at the start serves as the filter's burn-in); with four or
   more segments the first is dropped as burn-in too, and so are those starting in the first
   ``BURN_IN`` (36) steps while three or more remain (short horizons, e.g. H = 1 for the
   innovations). A segment touching a NaN is dropped.
2. Outer loop (at most ``max_outer``): run the filter with the θ2 in force, take the starting
   states, then a bounded least-squares fit (``scipy.optimize.least_squares``, trust-region
   reflective) in log-parameters of the residuals with those starts held, warm-started from
   the θ2 in force; stop when θ2 moves by less than ``outer_tol`` (relative).
3. The residuals of all segments come at once from the filter's innovations (see
   ``_Problem.errors``) and the Jacobian is a forward difference in log-parameters, all 7
   perturbed parameter sets evaluated in the same batch.

Identification may start on less than N_s of data (e.g. one day: ``H = min(horizon, N - 1)``);
the bounds (``ControllerSetup.theta2_lower/upper``) keep it sane.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np

from semantic_mpc.control.identification import SIData, SIResult
from semantic_mpc.control.kalman import (
    KalmanNoise,
    stationary_filter_batch,
    stationary_gain_batch,
)
from semantic_mpc.control.rc2 import (
    THETA2_NAMES,
    Theta2,
    Theta2Like,
    as_theta2_array,
    continuous_batch,
    equivalent_1r1c,
    inputs_matrix,
    zoh_batch,
)
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import IdentificationError, ValidationError

__all__ = ["SIResult2", "Segments", "identify2", "identify2_setup", "segment_errors2",
           "window_rmse2"]


@dataclass(kw_only=True)
class SIResult2(SIResult):
    """An :class:`~semantic_mpc.control.identification.SIResult` of the two-state model:
    ``theta`` is the equivalent 1R1C triple of ``theta2`` (for the trace columns), ``theta2``
    the fit (the start when ``success`` is False)."""

    theta2: Theta2


@dataclass(frozen=True, kw_only=True)
class Segments:
    """The window cut into segments: ``starts`` (S,) step indices, ``u`` (S, H, 4) inputs,
    ``y`` (S, H) the measured air temperatures at steps 1..H of each segment."""

    starts: np.ndarray
    u: np.ndarray
    y: np.ndarray
    n_total: int

    @property
    def n_used(self) -> int:
        return int(self.y.size)


def _arrays(data: SIData, area: float) -> tuple[np.ndarray, np.ndarray]:
    u = inputs_matrix(t_amb=data.t_amb, q_hvac=data.q_hvac, q_int=data.q_int, solar=data.solar,
                      area=area, n=len(data))
    return np.asarray(data.t_zone, dtype=float), u


#: steps of the filter's start (mass = air) kept out of the residuals when the window allows
BURN_IN = 36  # 3 h at dt = 300 s


def _segments(y: np.ndarray, u: np.ndarray, horizon: int) -> Segments:
    n = y.size - 1
    h = max(1, min(int(horizon), n))
    n_seg = n // h if n > 0 else 0
    if n_seg == 0:
        return Segments(starts=np.empty(0, int), u=np.empty((0, h, 4)), y=np.empty((0, h)),
                        n_total=max(n, 0))
    offset = n - n_seg * h
    starts = offset + h * np.arange(n_seg)
    if n_seg >= 4:  # the filter's burn-in: the first segment, and at least BURN_IN steps
        starts = starts[1:]
        late = starts[starts >= BURN_IN]
        if late.size >= 3:
            starts = late
    idx = starts[:, None] + np.arange(h)[None, :]
    seg_u = u[idx]
    seg_y = y[idx + 1]
    ok = (np.isfinite(y[starts]) & np.isfinite(seg_y).all(axis=1)
          & np.isfinite(seg_u).all(axis=(1, 2)))
    return Segments(starts=starts[ok], u=seg_u[ok], y=seg_y[ok], n_total=starts.size * h)


class _Problem:
    """Residuals of the segments for batches of parameter sets, each segment starting from the
    stationary Kalman filter's estimate with the same parameters (so that the Jacobian sees the
    starts move with θ2)."""

    def __init__(self, y: np.ndarray, u: np.ndarray, seg: Segments, *, dt: float, f: float,
                 noise: KalmanNoise) -> None:
        self.u_all = u
        self.seg = seg
        self.dt, self.f, self.noise = dt, f, noise
        s, h = seg.y.shape
        self.s, self.h = s, h
        self.idx = seg.starts[:, None] + np.arange(h)[None, :]
        lag = np.arange(h)[:, None] - np.arange(h)[None, :]
        self._toep = np.where(lag >= 0, lag, h)
        # the filter needs every step: gaps in y are bridged linearly, unknown inputs held
        # (segments touching either are not fitted)
        self.y_filter = _fill(y)
        self.u_filter = np.column_stack([_fill(u[:, j], hold=True) for j in range(4)])

    def discretise(self, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, g = continuous_batch(th, self.f)
        return zoh_batch(a, g, self.dt)

    def errors(self, th: np.ndarray) -> np.ndarray:
        """The k-step errors ``y_meas - y_sim`` (P, S, H) for parameter rows ``th`` (P, 7).

        With the stationary filter ``x+[n+1] = ad x+[n] + w[n] + K nu[n]`` (``nu[n]`` the
        innovation of ``y[n+1]``), the open-loop simulation from ``x+[s]`` differs from the
        filter by the filtered innovations, so the segment errors are a causal FIR of the
        innovations restarted at each segment: ``e[s, k] = sum_{j<=k} g[k-j] nu[s+j]`` with
        ``g[0] = 1`` and ``g[m] = c ad^m K``. One filter pass over the window and one small
        Toeplitz product per parameter set: no simulation loop, no second pass."""
        ad, gd = self.discretise(th)
        p = th.shape[0]
        w_all = self.u_filter[None, :, :] @ gd.transpose(0, 2, 1)  # (P, N, 2)
        gain = stationary_gain_batch(ad, self.noise)
        xs = stationary_filter_batch(ad, w_all, self.y_filter, gain)
        prior = (xs[:, :-1, 0] * ad[:, 0, 0, None] + xs[:, :-1, 1] * ad[:, 0, 1, None]
                 + w_all[:, :-1, 0])
        nu = self.y_filter[None, 1:] - prior  # (P, N-1)
        h = self.h
        g = (_first_row_powers(ad, h - 1) @ gain[:, :, None])[:, :, 0]  # (P, H): c ad^m K
        g[:, 0] = 1.0
        toep = np.concatenate([g, np.zeros((p, 1))], axis=1)[:, self._toep]  # [k, j] = g[k-j]
        return nu[:, self.idx] @ toep.transpose(0, 2, 1)

    def residuals(self, th: np.ndarray) -> np.ndarray:
        """(P, S*H) residuals ``y_meas - y_sim``."""
        return self.errors(th).reshape(th.shape[0], -1)


def _first_row_powers(ad: np.ndarray, n: int) -> np.ndarray:
    """``c ad^m`` (P, n+1, 2) for m = 0..n, ``c = [1, 0]``, by Sylvester's formula on the real
    eigenvalues of each ``ad`` (P, 2, 2) (the confluent form where they coincide)."""
    tr = ad[:, 0, 0] + ad[:, 1, 1]
    det = ad[:, 0, 0] * ad[:, 1, 1] - ad[:, 0, 1] * ad[:, 1, 0]
    sq = np.sqrt(np.maximum(tr * tr / 4.0 - det, 0.0))
    m1, m2 = tr / 2.0 + sq, tr / 2.0 - sq
    k = np.arange(n + 1)[None, :]
    gap = m1 - m2
    close = gap <= 1e-9 * np.maximum(np.abs(m1), 1e-300)
    safe = np.where(close, 1.0, gap)[:, None]
    p1, p2 = m1[:, None] ** k, m2[:, None] ** k
    # first row of (m1^k (A - m2 I) - m2^k (A - m1 I)) / (m1 - m2)
    out = np.empty((ad.shape[0], n + 1, 2))
    a00, a01 = ad[:, 0, 0][:, None], ad[:, 0, 1][:, None]
    out[:, :, 0] = (p1 * (a00 - m2[:, None]) - p2 * (a00 - m1[:, None])) / safe
    out[:, :, 1] = (p1 - p2) * a01 / safe
    if np.any(close):
        mm = (tr / 2.0)[:, None]
        pk = mm ** k
        pk1 = k * mm ** np.maximum(k - 1, 0)
        c0 = pk + pk1 * (a00 - mm)
        c1 = pk1 * a01
        out[:, :, 0] = np.where(close[:, None], c0, out[:, :, 0])
        out[:, :, 1] = np.where(close[:, None], c1, out[:, :, 1])
    return out


def _fill(x: np.ndarray, *, hold: bool = False) -> np.ndarray:
    """``x`` with NaN replaced: linear interpolation (``hold``: the previous value); the ends
    take the nearest finite value; all-NaN gives zeros."""
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    if ok.all():
        return x
    if not ok.any():
        return np.zeros_like(x)
    i = np.arange(x.size)
    if hold:
        last = np.maximum.accumulate(np.where(ok, i, -1))
        first = int(np.flatnonzero(ok)[0])
        return x[np.where(last < 0, first, last)]
    return np.interp(i, i[ok], x[ok])


def _bounds(theta0: Any, lower: Any, upper: Any) -> tuple[np.ndarray, ...]:
    try:
        th0 = as_theta2_array(theta0, name="theta0")
        lo = as_theta2_array(lower, name="lower")
        hi = as_theta2_array(upper, name="upper")
    except ValidationError as exc:
        raise IdentificationError(str(exc)) from exc
    for i, nm in enumerate(THETA2_NAMES):
        if not lo[i] <= hi[i]:
            raise IdentificationError(f"lower.{nm}: {float(lo[i])!r} is above upper.{nm} "
                                     f"{float(hi[i])!r}")
        if not lo[i] > 0:
            raise IdentificationError(f"lower.{nm}: expected a positive bound (the fit is in "
                                      f"log-parameters), got {float(lo[i])!r}")
    return th0, lo, hi


def _check(area: float, dt: float, horizon: int, f: float) -> None:
    if not (math.isfinite(area) and area > 0):
        raise IdentificationError(f"area: expected a positive floor area in m2, got {area!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a positive step in s, got {dt!r}")
    if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
        raise IdentificationError(f"horizon: expected at least 1 step, got {horizon!r}")
    if not (math.isfinite(f) and 0.0 <= f <= 1.0):
        raise IdentificationError(f"q_int_air_fraction: expected a share in [0, 1], got {f!r}")


_FD_STEP = 1e-6  # forward-difference step in log-parameters


def _levenberg_marquardt(prob: _Problem, p0: np.ndarray, free: np.ndarray, lo: np.ndarray,
                         hi: np.ndarray, *, max_iter: int, ftol: float, xtol: float
                         ) -> tuple[np.ndarray, np.ndarray, int, str]:
    """Box-constrained Levenberg-Marquardt in log-parameters (steps projected on the bounds;
    Marquardt's diagonal scaling). Small dense normal equations (7 x 7): faster here than
    ``scipy.optimize.least_squares``, whose SVD of the tall Jacobian dominated (measured
    ~50 ms per iteration on a (2016, 7) C-ordered Jacobian with scipy 1.x LAPACK gesdd)."""
    idx = np.flatnonzero(free)
    nf = idx.size
    p = p0.copy()

    def residuals(q: np.ndarray) -> np.ndarray:
        return prob.residuals(np.exp(q)[None])[0]

    def with_jacobian(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows = np.repeat(q[None], nf + 1, axis=0)
        rows[np.arange(1, nf + 1), idx] += _FD_STEP
        r = prob.residuals(np.exp(rows))
        return r[0], (r[1:] - r[0][None]) / _FD_STEP  # (m,), (nf, m)

    r, jt = with_jacobian(p)
    nfev = nf + 1
    cost = 0.5 * float(r @ r)
    lam = 1e-3
    message = f"maximum number of iterations ({max_iter}) reached"
    for _ in range(max_iter):
        g = jt @ r
        h = jt @ jt.T
        d = np.maximum(np.diag(h), 1e-12)
        improved = False
        for _ in range(12):
            try:
                step = -np.linalg.solve(h + lam * np.diag(d), g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            q = p.copy()
            q[idx] = np.clip(p[idx] + step, lo, hi)
            r_new = residuals(q)
            nfev += 1
            cost_new = 0.5 * float(r_new @ r_new)
            if np.isfinite(cost_new) and cost_new < cost:
                improved = True
                break
            lam *= 4.0
        if not improved:
            message = "no further decrease of the cost"
            break
        dp = float(np.max(np.abs(q - p)))
        rel = (cost - cost_new) / max(cost, 1e-300)
        p, cost, r = q, cost_new, r_new
        lam = max(lam / 3.0, 1e-9)
        if rel < ftol or dp < xtol:
            message = (f"converged: relative cost decrease {rel:.2g} < ftol" if rel < ftol
                       else f"converged: parameter step {dp:.2g} < xtol")
            break
        r, jt = with_jacobian(p)
        nfev += nf + 1
    return p, r, nfev, message


def identify2(*, theta0: Theta2 | Theta2Like, lower: Theta2 | Theta2Like,
              upper: Theta2 | Theta2Like, data: SIData, area: float, dt: float, horizon: int,
              q_int_air_fraction: float = 0.5, noise: KalmanNoise | None = None,
              max_iter: int = 30, ftol: float = 1e-3, xtol: float = 1e-5) -> SIResult2:
    """Fit θ2 on the ``horizon``-step simulation error of ``data`` (module docstring).

    ``theta0`` is the warm start (the θ2 in force), ``lower``/``upper`` the bounds (positive).
    Raises :class:`IdentificationError` for a bad set-up; a fit that fails returns
    ``success=False`` with the start value.
    """
    t_start = _time.perf_counter()
    th0, lo, hi = _bounds(theta0, lower, upper)
    _check(float(area), float(dt), horizon, float(q_int_air_fraction))
    if not isinstance(data, SIData):
        raise IdentificationError(f"data: expected SIData, got {type(data).__name__}")
    noise = noise or KalmanNoise()
    y, u = _arrays(data, float(area))
    seg = _segments(y, u, int(horizon))
    n_dropped = seg.n_total - seg.n_used
    start = Theta2.from_sequence(np.clip(th0, lo, hi))

    def result(status: str, ok: bool, msg: str, theta: np.ndarray, cost: float, rmse: float,
               nfev: int) -> SIResult2:
        t2 = Theta2.from_sequence(theta)
        return SIResult2(status=status, success=ok, message=msg, theta=equivalent_1r1c(theta),
                         theta2=t2, cost=cost, rmse=rmse, n_used=seg.n_used,
                         n_dropped=n_dropped, nfev=nfev, time=_time.perf_counter() - t_start,
                         objective="multi-step")

    if seg.n_used < 3:
        return result("insufficient_data", False,
                      f"only {seg.n_used} valid residuals after dropping {n_dropped} with NaN "
                      "(need >= 3)", np.array(start.as_tuple()), math.nan, math.nan, 0)
    prob = _Problem(y, u, seg, dt=float(dt), f=float(q_int_air_fraction), noise=noise)
    p_lo, p_hi = np.log(lo), np.log(hi)
    free = p_lo < p_hi
    p = np.clip(np.log(np.array(start.as_tuple())), p_lo, p_hi)
    if not free.any():
        r = prob.residuals(np.exp(p)[None])[0]
        return result("fixed", True, "all parameters fixed by bounds", np.exp(p),
                      float(0.5 * r @ r), float(np.sqrt(np.mean(r * r))), 1)
    lo_f, hi_f = p_lo[free], p_hi[free]
    p, r, nfev, message = _levenberg_marquardt(prob, p, free, lo_f, hi_f, max_iter=max_iter,
                                               ftol=ftol, xtol=xtol)
    ok = bool(np.all(np.isfinite(p)))
    theta = np.exp(p)
    if not ok:
        return result("failed", False, message, np.array(start.as_tuple()), math.nan, math.nan,
                      nfev)
    return result("converged", True, message, theta, float(0.5 * r @ r),
                  float(np.sqrt(np.mean(r * r))), nfev)


def identify2_setup(setup: ControllerSetup, data: SIData, *,
                    theta: Theta2 | Theta2Like | None = None, horizon: int | None = None,
                    noise: KalmanNoise | None = None, **kwargs: Any) -> SIResult2:
    """:func:`identify2` with the setup's bounds, floor area, dt, N_c and internal-gain split
    (warm start ``theta``, default ``setup.theta2_0``)."""
    if setup.theta2_0 is None or setup.theta2_lower is None or setup.theta2_upper is None:
        raise IdentificationError("ControllerSetup.theta2_0: not set; the two-state "
                                  "identification needs theta2_0 and its bounds")
    return identify2(theta0=setup.theta2_0 if theta is None else theta,
                     lower=setup.theta2_lower, upper=setup.theta2_upper, data=data,
                     area=setup.floor_area, dt=setup.dt,
                     horizon=setup.n_c if horizon is None else int(horizon),
                     q_int_air_fraction=setup.q_int_air_fraction, noise=noise, **kwargs)


def segment_errors2(theta: Theta2 | Theta2Like, data: SIData, *, area: float, dt: float,
                    horizon: int, q_int_air_fraction: float = 0.5,
                    noise: KalmanNoise | None = None) -> np.ndarray:
    """The k-step errors ``y_meas - y_sim`` (S, H) of the window's segments (same segments and
    filter-estimated starts as :func:`identify2`), k = 1..H along axis 1."""
    th = as_theta2_array(theta)
    _check(float(area), float(dt), horizon, float(q_int_air_fraction))
    y, u = _arrays(data, float(area))
    seg = _segments(y, u, int(horizon))
    if seg.n_used == 0:
        return np.empty((0, seg.y.shape[1]))
    prob = _Problem(y, u, seg, dt=float(dt), f=float(q_int_air_fraction),
                    noise=noise or KalmanNoise())
    return prob.errors(th[None])[0]


def window_rmse2(theta: Theta2 | Theta2Like, data: SIData, *, area: float, dt: float,
                 horizon: int, q_int_air_fraction: float = 0.5,
                 noise: KalmanNoise | None = None) -> float:
    """RMSE [K] of :func:`segment_errors2` (NaN when no segment is valid)."""
    e = segment_errors2(theta, data, area=area, dt=dt, horizon=horizon,
                        q_int_air_fraction=q_int_air_fraction, noise=noise)
    return float(np.sqrt(np.mean(e * e))) if e.size else math.nan
