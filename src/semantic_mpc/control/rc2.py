"""The two-state grey-box zone model: zone air node and thermal-mass node (issue 12, part 3).

Continuous time (states ``T_a`` air, ``T_m`` mass [degC])::

    C_a dT_a/dt = (T_amb - T_a)/R_a + (T_m - T_a)/R_am + q_hvac + f Q_int + alpha_a solar
    C_m dT_m/dt = (T_amb - T_m)/R_m + (T_a - T_m)/R_am + (1 - f) Q_int + alpha_m solar

``q_hvac`` [W] the delivered HVAC heat (convective, to the air), ``Q_int = q_int * A`` [W] the
internal gains, ``f`` the share of them that reaches the air (``ControllerSetup.
q_int_air_fraction``, fixed, not identified), ``solar`` the setup's solar disturbance (GHI
[W/m2] with apertures in m2, or window gains [W] with dimensionless apertures).

Structure (why): ISO 13790:2008's simple hourly method (its 5R1C network: air node, massless
surface node, mass node; clause 7.2.2 and Annex C) and VDI 6007-1's two-capacity room model
are the reference reduced-order models. We keep ISO 13790's topology but lump the massless
surface node into the air node (the air-surface coupling ``h_is A_t`` is large: 592 W/K for
BESTEST 600 against its 104 W/K to ambient) and give the air node a capacity of its own (air
and furniture) as VDI 6007-1 does: two capacities, so the model stays linear (the MPC stays an
LP) and has one unmeasured state, the mass temperature, estimated by
:class:`~semantic_mpc.control.kalman.MassKalmanFilter`. Parameter vector θ2 =
``(r_a, r_am, r_m, c_a, c_m, alpha_a, alpha_m)`` (:data:`~semantic_mpc.control.setup.
THETA2_NAMES`): the five RC values of the network plus one solar aperture per node; ``f``
stays fixed because the internal gains follow the occupancy schedule, too collinear with the
other inputs to be separated from one temperature measurement.

Discretisation: exact zero-order hold, ``x[k+1] = Ad x[k] + Gd u[k]`` with ``u = [q_hvac,
t_amb, Q_int, solar]``, ``Ad = exp(A dt)`` and ``Gd = (int_0^dt exp(A s) ds) G``: the blocks of
the matrix exponential of the augmented matrix ``[[A, G], [0, 0]] dt``. ``A`` of an RC
network is similar to a symmetric negative-definite matrix (``C^-1/2 (-H) C^-1/2``), so its
eigenvalues are real and negative and the exponential has the closed form of Sylvester's
formula for 2x2 matrices, used here batched over parameter sets (the identification's
finite-difference Jacobian); :func:`discretise2` is checked against ``scipy.linalg.expm`` of the
augmented matrix and a fine Euler simulation in the tests.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from semantic_mpc.control.setup import THETA2_NAMES, ControllerSetup, Theta
from semantic_mpc.control.statespace import LinearModel
from semantic_mpc.errors import ValidationError

__all__ = [
    "THETA2_NAMES",
    "Theta2",
    "as_theta2_array",
    "continuous2",
    "continuous_batch",
    "discretise2",
    "equivalent_1r1c",
    "inputs_matrix",
    "response_batch",
    "setup_model",
    "simulate2",
    "two_state_model",
    "zoh_batch",
]

Theta2Like = Sequence[float] | np.ndarray


@dataclass(frozen=True, kw_only=True)
class Theta2:
    """Two-state parameters (see the module docstring): r_a, r_am, r_m [K/W]; c_a, c_m [J/K];
    alpha_a, alpha_m [m2 in 'ghi' mode, - in 'windows' mode]."""

    r_a: float
    r_am: float
    r_m: float
    c_a: float
    c_m: float
    alpha_a: float
    alpha_m: float

    def as_tuple(self) -> tuple[float, ...]:
        return tuple(float(getattr(self, n)) for n in THETA2_NAMES)

    @classmethod
    def from_sequence(cls, values: Any) -> Theta2:
        arr = as_theta2_array(values)
        return cls(**{n: float(v) for n, v in zip(THETA2_NAMES, arr, strict=True)})

    def summary(self) -> dict[str, float]:
        """The equivalent 1R1C triple and the time constants (see :func:`equivalent_1r1c`):
        ``r_w`` [K/W] total resistance air to ambient (steady state), ``c_z`` [J/K] total
        capacity, ``alpha`` the steady-state solar aperture seen by the air, ``tau_fast`` /
        ``tau_slow`` [s] the two time constants."""
        th = as_theta2_array(self.as_tuple())
        eq = equivalent_1r1c(th)
        lam = np.linalg.eigvals(continuous2(th, 0.5)[0]).real
        tau = np.sort(-1.0 / lam)
        return {"r_w": eq.r_w, "c_z": eq.c_z, "alpha": eq.alpha, "tau_fast": float(tau[0]),
                "tau_slow": float(tau[1])}


def as_theta2_array(theta: Theta2 | Theta2Like, *, name: str = "theta2") -> np.ndarray:
    """``theta`` as a float array in the order of :data:`THETA2_NAMES`; raises naming ``name``."""
    if isinstance(theta, Theta2):
        arr = np.array(theta.as_tuple(), dtype=float)
    else:
        arr = np.asarray(theta, dtype=float).reshape(-1)
    if arr.shape != (len(THETA2_NAMES),):
        raise ValidationError(f"{name}: expected {len(THETA2_NAMES)} values "
                              f"({', '.join(THETA2_NAMES)}), got shape {arr.shape}")
    bad = [n for n, v in zip(THETA2_NAMES, arr, strict=True)
           if not (math.isfinite(v) and (v > 0 or (n.startswith("alpha") and v >= 0)))]
    if bad:
        raise ValidationError(f"{name}.{bad[0]}: expected a positive finite number, got "
                              f"{arr[THETA2_NAMES.index(bad[0])]!r}")
    return arr


def continuous2(theta: Theta2Like, q_int_air_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """``A`` (2, 2) [1/s] and ``G`` (2, 4) [K/(s unit)] of ``dx/dt = A x + G u``,
    ``u = [q_hvac W, t_amb degC, Q_int W, solar]``."""
    a, g = continuous_batch(np.asarray(theta, dtype=float)[None, :], float(q_int_air_fraction))
    return a[0], g[0]


def continuous_batch(th: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """Batched ``A`` (P, 2, 2) and ``G`` (P, 2, 4) for parameter rows ``th`` (P, 7)."""
    r_a, r_am, r_m, c_a, c_m, al_a, al_m = th.T
    p = th.shape[0]
    a = np.empty((p, 2, 2))
    a[:, 0, 0] = -(1.0 / r_a + 1.0 / r_am) / c_a
    a[:, 0, 1] = 1.0 / (r_am * c_a)
    a[:, 1, 0] = 1.0 / (r_am * c_m)
    a[:, 1, 1] = -(1.0 / r_m + 1.0 / r_am) / c_m
    g = np.zeros((p, 2, 4))
    g[:, 0, 0] = 1.0 / c_a
    g[:, 0, 1] = 1.0 / (r_a * c_a)
    g[:, 1, 1] = 1.0 / (r_m * c_m)
    g[:, 0, 2] = f / c_a
    g[:, 1, 2] = (1.0 - f) / c_m
    g[:, 0, 3] = al_a / c_a
    g[:, 1, 3] = al_m / c_m
    return a, g


def zoh_batch(a: np.ndarray, g: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of batched 2x2 systems by Sylvester's formula on the real eigenvalues.

    ``f(A) = (f(l1) (A - l2 I) - f(l2) (A - l1 I)) / (l1 - l2)`` with ``f = exp(l dt)`` for
    ``Ad`` and ``phi(l) = (exp(l dt) - 1) / l`` for ``Gd = phi(A) G``; for (nearly) equal
    eigenvalues the confluent form ``f(l) I + f'(l) (A - l I)``.
    """
    tr = a[:, 0, 0] + a[:, 1, 1]
    det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    disc = np.maximum(tr * tr / 4.0 - det, 0.0)
    s = np.sqrt(disc)
    l1 = tr / 2.0 + s
    l2 = tr / 2.0 - s
    eye = np.eye(2)[None]
    e1, e2 = np.exp(l1 * dt), np.exp(l2 * dt)
    phi1 = np.expm1(l1 * dt) / l1
    phi2 = np.expm1(l2 * dt) / l2
    gap = l1 - l2
    close = gap <= 1e-7 * np.maximum(np.abs(l1), np.abs(l2))
    gap_safe = np.where(close, 1.0, gap)
    a_m_l2 = a - l2[:, None, None] * eye
    a_m_l1 = a - l1[:, None, None] * eye
    ad = (e1[:, None, None] * a_m_l2 - e2[:, None, None] * a_m_l1) / gap_safe[:, None, None]
    ph = (phi1[:, None, None] * a_m_l2 - phi2[:, None, None] * a_m_l1) / gap_safe[:, None, None]
    if np.any(close):
        lm = tr / 2.0
        em = np.exp(lm * dt)
        phim = np.expm1(lm * dt) / lm
        dphi = (dt * em - phim) / lm  # d/dl of (exp(l dt) - 1) / l
        a_m = a - lm[:, None, None] * eye
        ad_c = em[:, None, None] * eye + (dt * em)[:, None, None] * a_m
        ph_c = phim[:, None, None] * eye + dphi[:, None, None] * a_m
        ad = np.where(close[:, None, None], ad_c, ad)
        ph = np.where(close[:, None, None], ph_c, ph)
    return ad, ph @ g


def _check_dt(dt: float) -> float:
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise ValidationError(f"dt: expected a positive step in s, got {dt!r}")
    return float(dt)


def discretise2(theta: Theta2 | Theta2Like, dt: float, *, q_int_air_fraction: float = 0.5
                ) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH at ``dt`` [s]: ``Ad`` (2, 2) and ``Gd`` (2, 4), ``x[k+1] = Ad x[k] + Gd u[k]``,
    ``u = [q_hvac W, t_amb degC, Q_int W, solar]``."""
    th = as_theta2_array(theta)
    dt = _check_dt(dt)
    a, g = continuous_batch(th[None, :], float(q_int_air_fraction))
    ad, gd = zoh_batch(a, g, dt)
    return ad[0], gd[0]


def two_state_model(theta: Theta2 | Theta2Like, dt: float, m: int, *,
                    q_int_air_fraction: float = 0.5) -> LinearModel:
    """θ2 as the MPC's :class:`~semantic_mpc.control.statespace.LinearModel`: states
    ``(t_air, t_mass)``, ``b`` (2, m) the same column for every actuator (all deliver their heat
    to the air), ``c = [[1, 0]]``, ``e`` (2, 3) mapping ``[t_amb, q_int * A, solar]``."""
    if isinstance(m, bool) or not isinstance(m, int) or m < 1:
        raise ValidationError(f"m: expected the number of actuators (>= 1), got {m!r}")
    ad, gd = discretise2(theta, dt, q_int_air_fraction=q_int_air_fraction)
    return LinearModel(a=ad, b=np.repeat(gd[:, :1], m, axis=1), c=np.array([[1.0, 0.0]]),
                       e=gd[:, 1:4].copy(), names=("t_air", "t_mass"))


def setup_model(setup: ControllerSetup, theta: Theta2 | Theta2Like | None = None
                ) -> LinearModel:
    """:func:`two_state_model` for a setup (θ2 default: ``setup.theta2_0``)."""
    if theta is None:
        if setup.theta2_0 is None:
            raise ValidationError("ControllerSetup.theta2_0: not set; the two-state model needs "
                                  "it (integration.setup derives it from the graph)")
        theta = setup.theta2_0
    return two_state_model(theta, setup.dt, len(setup.actuators),
                           q_int_air_fraction=setup.q_int_air_fraction)


def equivalent_1r1c(theta: Theta2 | Theta2Like) -> Theta:
    """The 1R1C triple with the same steady state (so r_w / c_z / alpha trace columns keep their
    meaning): ``r_w = R_a || (R_am + R_m)``, ``c_z = C_a + C_m``, ``alpha = alpha_a + alpha_m
    R_m / (R_am + R_m)`` (the share of the mass node's solar gain that reaches the air in the
    steady state)."""
    r_a, r_am, r_m, c_a, c_m, al_a, al_m = as_theta2_array(theta)
    r_w = 1.0 / (1.0 / r_a + 1.0 / (r_am + r_m))
    return Theta(r_w=float(r_w), c_z=float(c_a + c_m),
                 alpha=float(al_a + al_m * r_m / (r_am + r_m)))


def simulate2(theta: Theta2 | Theta2Like, *, x0: Any, t_amb: Any, q_hvac: Any, q_int: Any,
              solar: Any, area: float, dt: float, q_int_air_fraction: float = 0.5
              ) -> np.ndarray:
    """Simulate from ``x0`` = (t_air, t_mass) [degC]; returns the states (N+1, 2).

    Inputs like :func:`semantic_mpc.control.rc_model.simulate` (length N, scalars broadcast;
    ``q_int`` in W/m2, times ``area``)."""
    ad, gd = discretise2(theta, dt, q_int_air_fraction=q_int_air_fraction)
    u = inputs_matrix(t_amb=t_amb, q_hvac=q_hvac, q_int=q_int, solar=solar, area=area)
    w = u @ gd.T
    x = np.empty((u.shape[0] + 1, 2))
    x[0] = np.asarray(x0, dtype=float).reshape(2)
    for k in range(u.shape[0]):
        x[k + 1] = ad @ x[k] + w[k]
    return x


def inputs_matrix(*, t_amb: Any, q_hvac: Any, q_int: Any, solar: Any, area: float,
                  n: int | None = None) -> np.ndarray:
    """``u`` (N, 4) = ``[q_hvac W, t_amb degC, q_int * area W, solar]`` (scalars broadcast)."""
    arrs = [np.atleast_1d(np.asarray(x, dtype=float)).reshape(-1)
            for x in (q_hvac, t_amb, q_int, solar)]
    if n is None:
        n = max(a.size for a in arrs)
    out = np.empty((n, 4))
    for j, (name, arr) in enumerate(zip(("q_hvac", "t_amb", "q_int", "solar"), arrs,
                                        strict=True)):
        if arr.size == 1:
            out[:, j] = arr.item()
        elif arr.size == n:
            out[:, j] = arr
        else:
            raise ValidationError(f"{name}: expected {n} values, got {arr.size}")
    out[:, 2] *= float(area)
    return out


def response_batch(f: np.ndarray, src: np.ndarray) -> np.ndarray:
    """``x[n] = f x[n-1] + src[n]``, ``x[-1] = 0``, for batched 2x2 ``f`` (P, 2, 2) and inputs
    ``src`` (P, N, 2); returns ``x`` (P, N, 2). Runs as linear filters (``scipy.signal.lfilter``
    on ``adj(I - f z^-1) / det(I - f z^-1)``: the FIR numerators in numpy, one IIR call per
    model), i.e. at C speed over long windows."""
    from scipy.signal import lfilter

    p, n = src.shape[0], src.shape[1]
    s0, s1 = src[:, :, 0], src[:, :, 1]
    v = np.empty((p, 2, n))
    v[:, 0, :] = s0
    v[:, 1, :] = s1
    v[:, 0, 1:] += -f[:, 1, 1, None] * s0[:, :-1] + f[:, 0, 1, None] * s1[:, :-1]
    v[:, 1, 1:] += f[:, 1, 0, None] * s0[:, :-1] - f[:, 0, 0, None] * s1[:, :-1]
    out = np.empty((p, n, 2))
    for i in range(p):
        den = [1.0, -(f[i, 0, 0] + f[i, 1, 1]), f[i, 0, 0] * f[i, 1, 1] - f[i, 0, 1] * f[i, 1, 0]]
        out[i] = lfilter([1.0], den, v[i], axis=-1).T
    return out
