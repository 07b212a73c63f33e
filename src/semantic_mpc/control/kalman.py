"""Kalman filter for the two-state model: the unmeasured mass temperature from the air sensor.

Model (:mod:`semantic_mpc.control.rc2`, as a :class:`~semantic_mpc.control.statespace.
LinearModel` at dt)::

    x[k+1] = a x[k] + b q[k] + e d[k] + v[k]     v ~ N(0, Q),  Q = diag(s_air^2, s_mass^2)
    y[k]   = c x[k] + n[k]                       n ~ N(0, R),  R = s_y^2

:class:`MassKalmanFilter` is the *time-varying* filter (covariance propagated every step):
the loop starts with the mass at the air temperature and a large mass variance, and the
identification changes the model; the time-varying gain corrects the mass estimate at once and
settles on the steady-state gain of each new model by itself within hours, where a fixed
steady-state gain would keep the start's error for as long as its slow closed-loop pole lasts.
:func:`filter_window` (the identification's re-run over its window) uses the same recursion
with the data-independent covariance sequence, switching to the stationary gain once the gain
has converged (a scalar loop; ~1 us per step).

Noise defaults (:class:`KalmanNoise`, per step of dt = 300 s):

- ``sigma_y = 0.1 K``: the measurement; room temperature sensors of class ~0.1-0.2 K and the
  noisy-sensor case of issue 12 uses 0.2 K (set it there).
- ``sigma_air = 0.3 K``: the air node's model error per step, the order of the one-step RMSE
  the 1R1C leaves on an EnergyPlus plant (0.2-0.47 K, DESIGN §6). It was 0.1 K (a two-state
  model should remove part of that error); on the reproduce month (the only month defaults
  are chosen on, docs/results.md "Tuning", fourth round) 0.3 K with the mass at 0.15 K gave
  the lower cost on both plants, the filter following the air and the mass more quickly;
- ``sigma_mass = 0.15 K`` (was 0.02 K): half the air's error per step, so that the mass
  estimate moves within the hour when the air's errors persist (the morning warm-up, when the
  plant's surfaces are colder than the model's mass);
- initial standard deviations ``sigma_air0 = sigma_y`` and ``sigma_mass0 = 2 K`` (mass = air at
  the start, within a couple of kelvin of it in a conditioned zone).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from semantic_mpc.control.rc2 import response_batch
from semantic_mpc.control.statespace import LinearModel
from semantic_mpc.errors import ValidationError

__all__ = ["KalmanNoise", "MassKalmanFilter", "filter_window", "stationary_filter_batch",
           "stationary_gain_batch"]


@dataclass(frozen=True, kw_only=True)
class KalmanNoise:
    """Standard deviations [K] of the filter (module docstring for the reasoning)."""

    sigma_y: float = 0.1
    sigma_air: float = 0.3
    sigma_mass: float = 0.15
    sigma_air0: float = 0.1
    sigma_mass0: float = 2.0
    #: the offset-free model's disturbance state (:func:`~semantic_mpc.control.statespace.
    #: with_disturbance`, K per step on the air): its random walk per step and its start
    sigma_dist: float = 0.01
    sigma_dist0: float = 0.05

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValidationError(f"KalmanNoise.{name}: expected a positive standard "
                                      f"deviation in K, got {v!r}")


def _check_model(model: LinearModel) -> None:
    if not isinstance(model, LinearModel):
        raise ValidationError(f"model: expected a LinearModel, got {type(model).__name__}")
    if model.nx not in (2, 3) or model.ny != 1 or model.e is None:
        raise ValidationError(f"model: the mass filter needs a two-state model (and optionally "
                              f"its disturbance state) with one output "
                              f"and a disturbance map e, got nx={model.nx}, ny={model.ny}, "
                              f"e={'None' if model.e is None else 'set'}")


class MassKalmanFilter:
    """Time-varying Kalman filter of (t_air, t_mass) for a two-state :class:`LinearModel`.

    Use per step: :meth:`update` with the measured air temperature of the step start (returns
    the innovation), read :attr:`x` (the state the MPC starts from), then after the step
    :meth:`predict` with the heat delivered and the disturbances of that step. The first
    :meth:`update` (or :meth:`initialise`) sets the mass to the measured air temperature.
    """

    def __init__(self, model: LinearModel, *, noise: KalmanNoise | None = None) -> None:
        _check_model(model)
        self.model = model
        self.noise = noise or KalmanNoise()
        n = self.noise
        self._q = np.diag([n.sigma_air ** 2, n.sigma_mass ** 2, n.sigma_dist ** 2][:model.nx])
        self._r = n.sigma_y ** 2
        self.x: np.ndarray = np.full(model.nx, np.nan)
        self.p: np.ndarray = self._p0()
        self.initialised = False
        self.last_innovation = math.nan
        self.n_updates = 0

    def set_model(self, model: LinearModel) -> None:
        """Replace the model (after an identification); the state and covariance carry on."""
        _check_model(model)
        if model.nx != self.model.nx:
            raise ValidationError(f"model: expected {self.model.nx} states like the filter's, "
                                  f"got {model.nx}")
        self.model = model

    def initialise(self, t_air: float, t_mass: float | None = None) -> None:
        """Start at ``t_air`` [degC] with the mass at ``t_mass`` (default: the air's)."""
        if not math.isfinite(t_air):
            raise ValidationError(f"t_air: expected a finite temperature, got {t_air!r}")
        tm = t_air if t_mass is None else float(t_mass)
        self.x = np.array([float(t_air), tm, 0.0][:self.model.nx])
        self.p = self._p0()
        self.initialised = True

    def _p0(self) -> np.ndarray:
        n = self.noise
        return np.diag([n.sigma_air0 ** 2, n.sigma_mass0 ** 2, n.sigma_dist0 ** 2]
                       [:self.model.nx])

    def predict(self, q: Any, disturbance: Any) -> np.ndarray:
        """Propagate over one step: ``q`` the heat delivered [W], a scalar total (all actuators
        heat the air) or one value per actuator; ``disturbance`` = ``[t_amb degC, q_int * A W,
        solar]`` of the step. Returns the predicted state."""
        if not self.initialised:
            raise ValidationError("MassKalmanFilter.predict: call initialise() or update() "
                                  "first")
        m = self.model
        qa = np.atleast_1d(np.asarray(q, dtype=float)).reshape(-1)
        if qa.size == 1:
            bq = m.b[:, 0] * qa[0]
        elif qa.size == m.m:
            bq = m.b @ qa
        else:
            raise ValidationError(f"q: expected a total or {m.m} values (one per actuator), "
                                  f"got {qa.size}")
        d = np.asarray(disturbance, dtype=float).reshape(-1)
        if d.size != 3:
            raise ValidationError(f"disturbance: expected [t_amb, q_int * area, solar], got "
                                  f"{d.size} values")
        if not (np.all(np.isfinite(bq)) and np.all(np.isfinite(d))):
            # an unknown input: keep the state, grow the uncertainty
            self.p = m.a @ self.p @ m.a.T + 4.0 * self._q
            return self.x.copy()
        assert m.e is not None
        self.x = m.a @ self.x + bq + m.e @ d
        self.p = m.a @ self.p @ m.a.T + self._q
        return self.x.copy()

    def update(self, y: float) -> float:
        """Correct with the measured air temperature ``y`` [degC]; returns the innovation
        ``y - c x_prior`` [K] (NaN, and no correction, when ``y`` is NaN)."""
        y = float(y)
        if not self.initialised:
            if not math.isfinite(y):
                return math.nan
            self.initialise(y)
            self.last_innovation = 0.0
            return 0.0
        if not math.isfinite(y):
            self.last_innovation = math.nan
            return math.nan
        c = self.model.c[0]
        nu = y - float(c @ self.x)
        pc = self.p @ c
        s = float(c @ pc) + self._r
        k = pc / s
        self.x = self.x + k * nu
        self.p = self.p - np.outer(k, pc)
        self.p = 0.5 * (self.p + self.p.T)
        self.last_innovation = nu
        self.n_updates += 1
        return nu

    @property
    def innovation_variance(self) -> float:
        """``c P c' + R`` [K^2] of the next update (for normalised innovations)."""
        c = self.model.c[0]
        return float(c @ self.p @ c) + self._r

    def state(self) -> dict[str, Any]:
        """JSON-serialisable state (the model is not part of it: the caller rebuilds it)."""
        return {"x": [float(v) for v in self.x], "p": [[float(v) for v in r] for r in self.p],
                "initialised": self.initialised,
                "last_innovation": float(self.last_innovation), "n_updates": self.n_updates}

    def restore(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state` on a filter built with the same model and noise."""
        try:
            nx = self.model.nx
            x = np.array(state["x"], dtype=float).reshape(nx)
            p = np.array(state["p"], dtype=float).reshape(nx, nx)
            self.initialised = bool(state["initialised"])
            self.last_innovation = float(state["last_innovation"])
            self.n_updates = int(state["n_updates"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValidationError(f"MassKalmanFilter.restore: bad state ({exc})") from None
        self.x, self.p = x, p


def filter_window(ad: np.ndarray, w: np.ndarray, y: np.ndarray, *,
                  noise: KalmanNoise | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run the filter over a window: ``ad`` (2, 2), ``w`` (N, 2) the input increments
    ``Gd u[k]`` of each step, ``y`` (N,) the measured air temperatures (NaN: no update).
    Starts at ``x = [y0, y0]`` (the first finite y). Returns the posterior states (N, 2) and the
    innovations (N,) (NaN at index 0 and where y is NaN)."""
    n_ = noise or KalmanNoise()
    y = np.asarray(y, dtype=float).reshape(-1)
    n = y.size
    xs = np.full((n, 2), np.nan)
    nus = np.full(n, np.nan)
    if n == 0:
        return xs, nus
    finite = np.flatnonzero(np.isfinite(y))
    if finite.size == 0:
        return xs, nus
    k0 = int(finite[0])
    a00, a01, a10, a11 = (float(v) for v in np.asarray(ad, dtype=float).reshape(-1))
    qa, qm, r = n_.sigma_air ** 2, n_.sigma_mass ** 2, n_.sigma_y ** 2
    wl = np.asarray(w, dtype=float).tolist()
    yl = y.tolist()
    x0 = x1 = yl[k0]
    p00, p01, p11 = n_.sigma_air0 ** 2, 0.0, n_.sigma_mass0 ** 2
    k_0 = k_1 = 0.0
    varying = True
    out0 = [math.nan] * n
    out1 = [math.nan] * n
    nu_l = [math.nan] * n
    out0[k0], out1[k0] = x0, x1
    for k in range(k0, n - 1):
        w0, w1 = wl[k]
        z0 = a00 * x0 + a01 * x1 + w0
        z1 = a10 * x0 + a11 * x1 + w1
        yk = yl[k + 1]
        ok = yk == yk and w0 == w0 and w1 == w1
        if not (w0 == w0 and w1 == w1):  # unknown input: hold the state
            z0, z1 = x0, x1
        if varying:
            t00 = a00 * p00 + a01 * p01
            t01 = a00 * p01 + a01 * p11
            t10 = a10 * p00 + a11 * p01
            t11 = a10 * p01 + a11 * p11
            m00 = t00 * a00 + t01 * a01 + qa
            m01 = t00 * a10 + t01 * a11
            m11 = t10 * a10 + t11 * a11 + qm
            if ok:
                s = m00 + r
                g0, g1 = m00 / s, m01 / s
                p00, p01, p11 = m00 - g0 * m00, m01 - g0 * m01, m11 - g1 * m01
                if abs(g0 - k_0) + abs(g1 - k_1) < 1e-10:
                    varying = False
                k_0, k_1 = g0, g1
            else:
                p00, p01, p11 = m00, m01, m11
        if ok:
            nu = yk - z0
            x0 = z0 + k_0 * nu
            x1 = z1 + k_1 * nu
            nu_l[k + 1] = nu
        else:
            x0, x1 = z0, z1
        out0[k + 1] = x0
        out1[k + 1] = x1
    xs[:, 0] = out0
    xs[:, 1] = out1
    nus[:] = nu_l
    return xs, nus


def stationary_gain_batch(ad: np.ndarray, noise: KalmanNoise | None = None, *,
                          iterations: int = 40) -> np.ndarray:
    """Stationary Kalman gains (P, 2) of batched two-state models ``ad`` (P, 2, 2) with
    ``c = [1, 0]``: the prior covariance from the filter DARE ``S = a S a' - a S c' (c S c' +
    R)^-1 c S a' + Q``, solved by the structure-preserving doubling algorithm (quadratic
    convergence: ``a^(2^k)``; 40 doublings cover poles up to 1 - 1e-12), and ``K = S c' / (c S
    c' + R)``."""
    n_ = noise or KalmanNoise()
    ad = np.asarray(ad, dtype=float)
    p = ad.shape[0]
    eye = np.broadcast_to(np.eye(2), (p, 2, 2))
    a_k = ad.transpose(0, 2, 1).copy()  # the control-form DARE with A = ad', B = c'
    g_k = np.zeros((p, 2, 2))
    g_k[:, 0, 0] = 1.0 / n_.sigma_y ** 2
    h_k = np.zeros((p, 2, 2))
    h_k[:, 0, 0] = n_.sigma_air ** 2
    h_k[:, 1, 1] = n_.sigma_mass ** 2
    for _ in range(iterations):
        w_inv = _inv2(eye + g_k @ h_k)
        a_w = a_k @ w_inv
        at = a_k.transpose(0, 2, 1)
        h_new = h_k + at @ h_k @ w_inv @ a_k
        g_k = g_k + a_w @ g_k @ at
        a_k = a_w @ a_k
        done = np.max(np.abs(h_new - h_k)) <= 1e-14 * max(1.0, float(np.max(np.abs(h_new))))
        h_k = 0.5 * (h_new + h_new.transpose(0, 2, 1))
        if done:
            break
    s00 = h_k[:, 0, 0]
    return h_k[:, :, 0] / (s00 + n_.sigma_y ** 2)[:, None]


def _inv2(m: np.ndarray) -> np.ndarray:
    """Inverses of batched 2x2 matrices (P, 2, 2) by the adjugate."""
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    out = np.empty_like(m)
    out[:, 0, 0] = m[:, 1, 1]
    out[:, 1, 1] = m[:, 0, 0]
    out[:, 0, 1] = -m[:, 0, 1]
    out[:, 1, 0] = -m[:, 1, 0]
    return out / det[:, None, None]


def stationary_filter_batch(ad: np.ndarray, w: np.ndarray, y: np.ndarray, gain: np.ndarray
                            ) -> np.ndarray:
    """The stationary filter over a window for batched models, as linear filters (C speed).

    ``ad`` (P, 2, 2), ``w`` (P, N, 2) the input increments of each step, ``y`` (N,) finite
    measurements, ``gain`` (P, 2). Starts at ``[y0, y0]``; returns the posterior states
    (P, N, 2). The recursion ``x[n+1] = F x[n] + g[n]`` with ``F = (I - K c) ad`` and
    ``g[n] = (I - K c) w[n] + K y[n+1]`` runs as linear filters
    (:func:`semantic_mpc.control.rc2.response_batch`)."""
    ad = np.asarray(ad, dtype=float)
    y = np.asarray(y, dtype=float).reshape(-1)
    p, n = ad.shape[0], y.size
    k0, k1 = gain[:, 0, None], gain[:, 1, None]
    # F = (I - K c) ad with c = [1, 0]
    f = np.empty((p, 2, 2))
    f[:, 0, :] = (1.0 - gain[:, 0, None]) * ad[:, 0, :]
    f[:, 1, :] = ad[:, 1, :] - gain[:, 1, None] * ad[:, 0, :]
    src = np.empty((p, n, 2))
    src[:, 0, :] = y[0]
    w0, w1 = w[:, :-1, 0], w[:, :-1, 1]
    src[:, 1:, 0] = (1.0 - k0) * w0 + k0 * y[None, 1:]
    src[:, 1:, 1] = w1 - k1 * w0 + k1 * y[None, 1:]
    return response_batch(f, src)
