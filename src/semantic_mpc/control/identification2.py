"""Identification of the two-state model (:mod:`semantic_mpc.control.rc2`) on multi-step error.

What the MPC needs is the model's error over its horizon, so the objective is the simulation
error over segments of ``horizon`` (N_c) steps, like the 1R1C's ``multi-step`` objective of
:mod:`semantic_mpc.control.identification`; the difference is the unmeasured mass: each
segment starts from the Kalman filter's estimate of (t_air, t_mass) at its first step, the
filter (:func:`semantic_mpc.control.kalman.filter_window`) re-run over the window with the
current θ2 — which is how the controller starts each MPC solve.

Algorithm (:func:`identify2`):

1. Segments: ``n_seg = (N - 1) // H`` chained segments aligned to the *end* of the window (the
   most recent data; the remainder at the start serves as the filter's burn-in), and with four or
   more segments the first is dropped as burn-in too. A segment touching a NaN is dropped.
2. Outer loop (at most ``max_outer``): run the filter with the θ2 in force, take the starting
   states, then a bounded least-squares fit (``scipy.optimize.least_squares``, trust-region
   reflective) in log-parameters of the residuals with those starts held, warm-started from
   the θ2 in force; stop when θ2 moves by less than ``outer_tol`` (relative).
3. The residuals of all segments are simulated at once (a (P, S, 2) state, one matrix product
   per step) and the Jacobian is a forward difference in log-parameters, all 7 perturbed
   parameter sets simulated in the same batch.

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
from semantic_mpc.control.kalman import KalmanNoise, filter_window
from semantic_mpc.control.rc2 import (
    THETA2_NAMES,
    Theta2,
    Theta2Like,
    continuous_batch,
    zoh_batch,
    as_theta2_array,
    equivalent_1r1c,
    inputs_matrix,
)
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import IdentificationError, ValidationError

__all__ = ["SIResult2", "Segments", "identify2", "identify2_setup", "segment_errors2",
           "window_rmse2"]


@dataclass(kw_only=True)
class SIResult2(SIResult):
    """An :class:`~semantic_mpc.control.identification.SIResult` of the two-state model:
    ``theta`` is the equivalent 1R1C triple of ``theta2`` (for the trace columns), ``theta2``
    the fit (the start when ``success`` is False), ``n_outer`` filter re-runs."""

    theta2: Theta2
    n_outer: int = 0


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


def _segments(y: np.ndarray, u: np.ndarray, horizon: int) -> Segments:
    n = y.size - 1
    h = max(1, min(int(horizon), n))
    n_seg = n // h if n > 0 else 0
    if n_seg == 0:
        return Segments(starts=np.empty(0, int), u=np.empty((0, h, 4)), y=np.empty((0, h)),
                        n_total=max(n, 0))
    offset = n - n_seg * h
    starts = offset + h * np.arange(n_seg)
    if n_seg >= 4:
        starts = starts[1:]
    idx = starts[:, None] + np.arange(h)[None, :]
    seg_u = u[idx]
    seg_y = y[idx + 1]
    ok = (np.isfinite(y[starts]) & np.isfinite(seg_y).all(axis=1)
          & np.isfinite(seg_u).all(axis=(1, 2)))
    return Segments(starts=starts[ok], u=seg_u[ok], y=seg_y[ok], n_total=n_seg * h)


class _Problem:
    """Residuals of the segments for batches of log-parameters."""

    def __init__(self, y: np.ndarray, u: np.ndarray, seg: Segments, *, dt: float, f: float,
                 noise: KalmanNoise) -> None:
        self.y_all, self.u_all = y, u
        self.seg = seg
        self.dt, self.f, self.noise = dt, f, noise
        s, h = seg.y.shape
        self.s, self.h = s, h
        self.u_flat = seg.u.reshape(s * h, 4)
        self.x0 = np.zeros((s, 2))

    def discretise(self, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, g = continuous_batch(th, self.f)
        return zoh_batch(a, g, self.dt)

    def set_starts(self, theta: np.ndarray) -> None:
        """Filter the whole window with ``theta``; the segments start from its estimates."""
        ad, gd = self.discretise(theta[None, :])
        w = self.u_all @ gd[0].T
        xs, _ = filter_window(ad[0], w, self.y_all, noise=self.noise)
        self.x0 = xs[self.seg.starts]

    def simulate(self, th: np.ndarray) -> np.ndarray:
        """Air temperatures (P, S, H) for parameter rows ``th`` (P, 7)."""
        ad, gd = self.discretise(th)
        p = th.shape[0]
        w = (self.u_flat[None, :, :] @ gd.transpose(0, 2, 1)).reshape(p, self.s, self.h, 2)
        adt = ad.transpose(0, 2, 1)
        x = np.broadcast_to(self.x0, (p, self.s, 2))
        out = np.empty((p, self.s, self.h))
        for k in range(self.h):
            x = x @ adt + w[:, :, k, :]
            out[:, :, k] = x[:, :, 0]
        return out

    def residuals(self, th: np.ndarray) -> np.ndarray:
        """(P, S*H) residuals ``y_meas - y_sim``."""
        return (self.seg.y[None] - self.simulate(th)).reshape(th.shape[0], -1)


def _bounds(theta0: Any, lower: Any, upper: Any) -> tuple[np.ndarray, ...]:
    try:
        th0 = as_theta2_array(theta0, name="theta0")
        lo = as_theta2_array(lower, name="lower")
        hi = as_theta2_array(upper, name="upper")
    except ValidationError as exc:
        raise IdentificationError(str(exc)) from exc
    for i, nm in enumerate(THETA2_NAMES):
        if not lo[i] <= hi[i]:
            raise IdentificationError(f"lower.{nm}: {lo[i]!r} is above upper.{nm} {hi[i]!r}")
        if not lo[i] > 0:
            raise IdentificationError(f"lower.{nm}: expected a positive bound (the fit is in "
                                      f"log-parameters), got {lo[i]!r}")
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
                         ) -> tuple[np.ndarray, int, str]:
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
        p, cost = q, cost_new
        lam = max(lam / 3.0, 1e-9)
        if rel < ftol or dp < xtol:
            message = (f"converged: relative cost decrease {rel:.2g} < ftol" if rel < ftol
                       else f"converged: parameter step {dp:.2g} < xtol")
            break
        r, jt = with_jacobian(p)
        nfev += nf + 1
    return p, nfev, message


def identify2(*, theta0: Theta2 | Theta2Like, lower: Theta2 | Theta2Like,
              upper: Theta2 | Theta2Like, data: SIData, area: float, dt: float, horizon: int,
              q_int_air_fraction: float = 0.5, noise: KalmanNoise | None = None,
              max_outer: int = 3, max_iter: int = 30, outer_tol: float = 1e-3,
              ftol: float = 1e-6, xtol: float = 1e-5) -> SIResult2:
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
               nfev: int, n_outer: int) -> SIResult2:
        t2 = Theta2.from_sequence(theta)
        return SIResult2(status=status, success=ok, message=msg, theta=equivalent_1r1c(theta),
                         theta2=t2, cost=cost, rmse=rmse, n_used=seg.n_used,
                         n_dropped=n_dropped, nfev=nfev, time=_time.perf_counter() - t_start,
                         objective="multi-step", n_outer=n_outer)

    if seg.n_used < 3:
        return result("insufficient_data", False,
                      f"only {seg.n_used} valid residuals after dropping {n_dropped} with NaN "
                      "(need >= 3)", np.array(start.as_tuple()), math.nan, math.nan, 0, 0)
    prob = _Problem(y, u, seg, dt=float(dt), f=float(q_int_air_fraction), noise=noise)
    p_lo, p_hi = np.log(lo), np.log(hi)
    free = p_lo < p_hi
    p = np.clip(np.log(np.array(start.as_tuple())), p_lo, p_hi)
    if not free.any():
        prob.set_starts(np.exp(p))
        r = prob.residuals(np.exp(p)[None])[0]
        return result("fixed", True, "all parameters fixed by bounds", np.exp(p),
                      float(0.5 * r @ r), float(np.sqrt(np.mean(r * r))), 1, 1)
    lo_f, hi_f = p_lo[free], p_hi[free]
    nfev = 0
    message = ""
    n_outer = 0
    for n_outer in range(1, max_outer + 1):
        prob.set_starts(np.exp(p))
        p_new, nf_i, message = _levenberg_marquardt(prob, p, free, lo_f, hi_f,
                                                   max_iter=max_iter, ftol=ftol, xtol=xtol)
        nfev += nf_i
        moved = float(np.max(np.abs(p_new - p)))
        p = p_new
        if moved < outer_tol:
            break
    ok = bool(np.all(np.isfinite(p)))
    theta = np.exp(p)
    if not ok:
        return result("failed", False, message, np.array(start.as_tuple()), math.nan, math.nan,
                      nfev, n_outer)
    prob.set_starts(theta)
    r = prob.residuals(theta[None])[0]
    return result("converged", True, message, theta, float(0.5 * r @ r),
                  float(np.sqrt(np.mean(r * r))), nfev, n_outer)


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
    prob.set_starts(th)
    return seg.y - prob.simulate(th[None])[0]


def window_rmse2(theta: Theta2 | Theta2Like, data: SIData, *, area: float, dt: float,
                 horizon: int, q_int_air_fraction: float = 0.5,
                 noise: KalmanNoise | None = None) -> float:
    """RMSE [K] of :func:`segment_errors2` (NaN when no segment is valid)."""
    e = segment_errors2(theta, data, area=area, dt=dt, horizon=horizon,
                        q_int_air_fraction=q_int_air_fraction, noise=noise)
    return float(np.sqrt(np.mean(e * e))) if e.size else math.nan
