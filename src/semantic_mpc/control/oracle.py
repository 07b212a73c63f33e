"""``mpc-oracle``: the economic MPC with the plant's own linear model, its full state and
perfect forecasts — the bound that no identified model can beat (issue 12).

The controller plans with a :class:`~semantic_mpc.control.statespace.LinearModel` that the
plant gives (``a`` its discrete dynamics, ``b`` the increment per delivered W of each
actuator, ``c`` the zone air), starts each solve from the plant's state and uses the plant's
exact disturbance increments ``w`` over the horizon; the price and the comfort band come from
the :class:`~semantic_mpc.control.controller.Horizon` as for ``mpc``. No back-off by default:
with a perfect model the band edge is safe to ride. No move penalty (whatever the graph states
for ``mpc``): the objective is the purchased energy's cost and the comfort slacks alone, so the
oracle's cost is a bound on the cost.

It never reads plant code: the loop hands it a :class:`PlantAccess` (plain arrays) through
:meth:`OracleController.attach_plant` — the ``needs_plant`` flag of its family in
:mod:`semantic_mpc.control.families`. Plants that can give their model: the reference RC plant
(``plant.kind = "rc"``); any other plant is refused with a ConfigError by the loop.

Experiment TOML::

    [controllers.mpc-oracle]        # preset: back_off = 0, the graph's horizon (8 h)
    # back_off = 1.0                # K on both sides (what a back-off costs the bound)
    # horizon_h = 8                 # N_c in hours (None = the graph's)
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Protocol

import numpy as np

from semantic_mpc.control.controller import ControlDecision, Disturbance, History, Horizon
from semantic_mpc.control.families import register_controller
from semantic_mpc.control.mpc import EconomicMPC, MPCOptions, MPCResult
from semantic_mpc.control.rbc import RuleBasedController
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.control.statespace import LinearModel
from semantic_mpc.errors import ConfigError, ValidationError

__all__ = ["OracleController", "OracleOptions", "PlantAccess", "parse_oracle"]

log = logging.getLogger(__name__)


class PlantModel(Protocol):
    """The plant's discrete model: ``a`` (nx, nx), ``b`` (nx, m) [K/W], ``c`` (1, nx), names."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    names: tuple[str, ...]


class PlantAccess(Protocol):
    """What the oracle reads from the plant, indexed by the loop's step ``k``."""

    @property
    def state(self) -> np.ndarray:
        """The plant's full state [degC] at the start of the current step."""
        ...

    def linear_model(self, m: int) -> PlantModel:
        """The plant's model with ``m`` actuators."""
        ...

    def disturbance_increments(self, k: int, n: int) -> np.ndarray:
        """The exact increments ``w`` (n, nx) [K] of steps k .. k+n-1 (with the internal gains
        the loop will apply)."""
        ...


@dataclass(frozen=True, kw_only=True)
class OracleOptions:
    """Options of the ``oracle`` family: ``back_off`` [K] on both sides of the band (default
    0), ``horizon_h`` N_c [h] (None = the graph's)."""

    back_off: float = 0.0
    horizon_h: float | None = None

    def apply(self, setup: ControllerSetup) -> ControllerSetup:
        """``setup`` with the horizon override in force."""
        if self.horizon_h is None:
            return setup
        return dataclasses.replace(setup, prediction_horizon=float(self.horizon_h) * 3600.0)


def parse_oracle(data: Mapping[str, Any], where: str) -> OracleOptions:
    """The typed options from a TOML table (errors name ``where.key``)."""
    known = {f.name for f in dataclasses.fields(OracleOptions)}
    kw: dict[str, Any] = {}
    for key, v in data.items():
        if key not in known:
            raise ConfigError(f"{where}.{key}: unknown option for an oracle controller; "
                              f"expected one of {sorted(known)}")
        strict = key == "horizon_h"
        if v is None and key == "horizon_h":
            kw[key] = None
            continue
        if (isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                or (v <= 0 if strict else v < 0)):
            raise ConfigError(f"{where}.{key}: expected a finite number "
                              f"{'> 0' if strict else '>= 0'}, got {v!r}")
        kw[key] = float(v)
    return OracleOptions(**kw)


class OracleController:
    """The economic MPC on the plant's own model and state (module docstring).

    :meth:`attach_plant` must be called before the first :meth:`step` (the loop does it).
    A failed solve (after the MPC's own retry from scratch) falls back to the rule-based
    controller (``rbc-setback``) for that step.
    """

    def __init__(self, setup: ControllerSetup, *, options: OracleOptions | None = None) -> None:
        self.options = options or OracleOptions()
        self.setup = self.options.apply(setup)
        self.n_c = self.setup.n_c
        self.mpc: EconomicMPC | None = None
        self.model: LinearModel | None = None
        self._plant: PlantAccess | None = None
        self._pending: dict[str, Any] | None = None  # an MPC state restored before attaching
        self.fallback = RuleBasedController(self.setup, mode="setback")
        self.n_solver_failures = 0

    def attach_plant(self, plant: PlantAccess) -> None:
        """Plan with ``plant``'s model, state and disturbances from now on."""
        pm = plant.linear_model(len(self.setup.actuators))
        model = LinearModel(a=pm.a, b=pm.b, c=pm.c, names=tuple(pm.names))
        if model.ny != 1 or model.m != len(self.setup.actuators):
            raise ValidationError(f"plant model: expected 1 output and "
                                  f"{len(self.setup.actuators)} actuator columns, got "
                                  f"c {model.c.shape}, b {model.b.shape}")
        b = float(self.options.back_off)
        opts = MPCOptions(backoff_mode="fixed" if b > 0 else "none", backoff_lower=b,
                          backoff_upper=b, price_floor=None)  # a bound: the tariff as it is
        self.model = model
        self.mpc = EconomicMPC(self.setup, options=opts, model=model)
        self._plant = plant
        if self._pending is not None:
            self.mpc.restore(self._pending)
            self._pending = None

    def step(self, *, k: int, time: datetime, t_zone: float, horizon: Horizon | None = None,
             now: Disturbance | None = None, history: History | None = None
             ) -> ControlDecision:
        if self._plant is None or self.mpc is None or self.model is None:
            raise ConfigError("mpc-oracle: no plant attached; the oracle needs the plant's own "
                              "model and state (attach_plant), which the closed loop gives on "
                              "a plant that has them (plant kind 'rc')")
        if horizon is None:
            raise ValidationError("horizon: the oracle needs the prices and the comfort band "
                                  "over N_c steps")
        n = self.n_c
        x = np.asarray(self._plant.state, dtype=float)
        w = np.asarray(self._plant.disturbance_increments(k, n), dtype=float)
        y0 = float((self.model.c @ x)[0])
        out = ControlDecision(u=np.zeros(len(self.setup.actuators)))
        res: MPCResult | None
        try:
            # (a warm start that ends without an optimum is re-run from scratch by the MPC:
            # EconomicMPC.n_retries)
            res = self.mpc.solve(t_zone0=y0, t_amb=horizon.t_amb, solar=horizon.solar,
                                 q_int=horizon.q_int, price=horizon.price,
                                 t_lower=horizon.t_lower, t_upper=horizon.t_upper, x0=x, w=w)
            why = ""
        except ValidationError as exc:
            res, why = None, str(exc)
        out.mpc = res
        if res is not None and res.success:
            out.status = res.status
            out.solve_ms = res.total_time * 1000.0
            out.u = np.clip(np.asarray(res.u[0], dtype=float), 0.0, 1.0)
            out.pred_1 = float(res.t_pred[1])
            out.pred_nc = float(res.t_pred[-1])
            return out
        self.n_solver_failures += 1
        if res is not None:
            out.solve_ms = res.total_time * 1000.0
            why = f"MPC {res.status}: {res.message}"
        out.status = "solver-failed"
        out.fallback = "rbc"
        out.u = np.asarray(self.fallback.step(time=time, t_zone=y0), dtype=float)
        out.message = f"{why}; the rule-based fallback (rbc-setback) controls"
        log.warning("step %d: mpc-oracle: %s", k, out.message)
        return out

    def state(self) -> dict[str, Any]:
        """The warm start and the fallback's state (JSON-serialisable)."""
        mpc = self.mpc.state() if self.mpc is not None else self._pending
        return {"mpc": mpc, "fallback": self.fallback.state(),
                "n_solver_failures": self.n_solver_failures}

    def restore(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state` (before or after :meth:`attach_plant`)."""
        mpc = state.get("mpc")
        if mpc is not None:
            if self.mpc is None:
                self._pending = mpc
            else:
                self.mpc.restore(mpc)
        self.fallback.restore(state["fallback"])
        self.n_solver_failures = int(state.get("n_solver_failures", 0))


def _factory(setup: ControllerSetup, options: Any) -> OracleController:
    if options is not None and not isinstance(options, OracleOptions):
        raise ConfigError(f"options: expected OracleOptions for an oracle controller, got "
                          f"{type(options).__name__}")
    return OracleController(setup, options=options)


register_controller("oracle", _factory, parse=parse_oracle, needs_horizon=True,
                    needs_plant=True)
