"""Discrete-time linear zone models for the economic MPC (:mod:`semantic_mpc.control.mpc`).

A :class:`LinearModel` at the controller's step ``dt``::

    x[i+1] = a @ x[i] + b @ q[i] + w[i]        y[i] = c @ x[i]

``x`` (nx,) the states [degC]; ``q`` (m,) the heat *delivered* by each actuator [W]
(``efficiency_j * q_max_j * u_j``); ``w`` (nx,) the disturbance increment of step i [K]; ``y``
(ny,) the controlled temperatures (zone air) [degC]. Grey-box models map the forecasts to ``w``
with ``e`` (nx, 3): ``w[i] = e @ [t_amb[i], q_int[i] * floor_area, solar[i]]``; a model whose
disturbance increments come precomputed (the oracle's reference plant) has ``e = None``.

:func:`rc1_model` is the paper's 1R1C (eq. 2) as such a model; the MPC built from it is exactly
the paper's LP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from semantic_mpc.control.rc_model import ThetaLike, as_theta_array, discretise
from semantic_mpc.errors import ValidationError

__all__ = ["LinearModel", "rc1_model", "with_disturbance"]


@dataclass(frozen=True, kw_only=True)
class LinearModel:
    """``x[i+1] = a x[i] + b q[i] + w[i]``, ``y = c x`` (module docstring); ``names`` the states."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    e: np.ndarray | None = None
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        a = np.atleast_2d(np.asarray(self.a, dtype=float))
        nx = a.shape[0]
        if a.shape != (nx, nx):
            raise ValidationError(f"LinearModel.a: expected a square matrix, got shape {a.shape}")
        b = np.asarray(self.b, dtype=float)
        if b.ndim == 1:
            b = b.reshape(nx, -1)
        if b.ndim != 2 or b.shape[0] != nx:
            raise ValidationError(f"LinearModel.b: expected shape ({nx}, m), got {b.shape}")
        c = np.atleast_2d(np.asarray(self.c, dtype=float))
        if c.shape[1] != nx:
            raise ValidationError(f"LinearModel.c: expected shape (ny, {nx}), got {c.shape}")
        e = None if self.e is None else np.asarray(self.e, dtype=float).reshape(nx, -1)
        if e is not None and e.shape != (nx, 3):
            raise ValidationError(f"LinearModel.e: expected shape ({nx}, 3) for [t_amb, "
                                  f"q_int*area, solar], got {e.shape}")
        for name, arr in (("a", a), ("b", b), ("c", c), ("e", e)):
            if arr is not None and not np.all(np.isfinite(arr)):
                raise ValidationError(f"LinearModel.{name}: non-finite entry")
        if self.names and len(self.names) != nx:
            raise ValidationError(f"LinearModel.names: expected {nx} state names, got "
                                  f"{len(self.names)}")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "e", e)

    @property
    def nx(self) -> int:
        return int(self.a.shape[0])

    @property
    def ny(self) -> int:
        return int(self.c.shape[0])

    @property
    def m(self) -> int:
        return int(self.b.shape[1])

    def disturbance(self, *, t_amb: np.ndarray, q_int_w: np.ndarray, solar: np.ndarray
                    ) -> np.ndarray:
        """The increments ``w`` (N, nx) from the forecasts (``q_int_w`` in W, not W/m2)."""
        if self.e is None:
            raise ValidationError("LinearModel.e: this model's disturbance increments must be "
                                  "given (w=...), it has no forecast mapping")
        d = np.column_stack([np.asarray(t_amb, float), np.asarray(q_int_w, float),
                             np.asarray(solar, float)])
        return d @ self.e.T

    def step(self, x: np.ndarray, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """One step: ``a x + b q + w``."""
        return self.a @ x + self.b @ q + w


def rc1_model(theta: ThetaLike, dt: float, m: int) -> LinearModel:
    """The 1R1C of θ = (r_w, c_z, alpha) with ``m`` actuators as a :class:`LinearModel`:
    ``a = exp(-dt / (R C))``, ``b = R (1 - a)`` per W, ``e = b [1 / R, 1, alpha]``."""
    th = as_theta_array(theta, name="theta")
    d = discretise(th, dt)
    return LinearModel(a=np.array([[d.a]]), b=np.full((1, m), d.b), c=np.array([[1.0]]),
                       e=np.array([[d.b / th[0], d.b, d.b * th[2]]]), names=("t_zone",))


def with_disturbance(model: LinearModel, *, decay: float = 1.0) -> LinearModel:
    """``model`` with an integrating disturbance state ``d`` [K per step] on its first state
    (the zone air): ``x[i+1] = a x[i] + b q[i] + w[i] + d[i] e_0``, ``d[i+1] = decay d[i]``
    (``decay`` 1: integrating, offset-free; below 1: a disturbance that fades over the
    horizon, an AR(1) whose estimate the prediction carries less far ahead).

    A filter that estimates ``d`` from the measurements makes the MPC offset-free: a persistent
    model error (a heat input the model does not know, a wrong gain) is estimated and carried
    over the horizon instead of being re-discovered every step (Muske and Badgwell 2002,
    J. Process Control 12(5) 617-632; Pannocchia and Rawlings 2003, AIChE J. 49(2) 426-437)."""
    nx, m = model.nx, model.m
    a = np.zeros((nx + 1, nx + 1))
    a[:nx, :nx] = model.a
    if not (math.isfinite(decay) and 0.0 <= decay <= 1.0):
        raise ValidationError(f"decay: expected a factor per step in [0, 1], got {decay!r}")
    a[0, nx] = 1.0
    a[nx, nx] = float(decay)
    b = np.vstack([model.b, np.zeros((1, m))])
    c = np.hstack([model.c, np.zeros((model.ny, 1))])
    e = None if model.e is None else np.vstack([model.e, np.zeros((1, 3))])
    names = (*model.names, "d_air") if model.names else ()
    return LinearModel(a=a, b=b, c=c, e=e, names=names)
