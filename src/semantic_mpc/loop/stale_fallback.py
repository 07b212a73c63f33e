"""The loop's rule-based controller while a field plant's reads are stale.

A field plant (``bacnet``) reports in ``Measurement.extras`` how old the values it returns are
(``stale_s``: 0 for a fresh read; the last good values while reads time out or fail) and
``fallback = 1`` once that age exceeds its staleness limit (``staleness_s``). From then on the
loop stops stepping the controller and :class:`StaleReadFallback` writes the commands:

    **the rule**: ``rbc-setback`` (the same rule-based controller the loop's warm-up uses: PI
    heating and cooling loops to the comfort set-points of the hour, set-back set-points when
    unoccupied, optimal start) acting on the open-loop estimate of the zone temperature — the
    last good reading carried forward by the 1R1C model with the θ the controller last had in
    force (θ0 before any decision), the commands it applied itself and the step's
    disturbances (the same forecasts the loop feeds the controller).

A PI loop on a frozen reading would wind up (a reading 0.5 K above the cooling set-point would
ramp the cooling to full while the zone cools unseen); the estimate lets the thermostat act as
the building would. The first fresh read releases it: the controller steps again from the
measured temperature. Steps under the fallback are marked in the trace (``fallback``, ``stale``)
and no zone temperature is stored for them (nothing was read).
"""

from __future__ import annotations

import math
from datetime import datetime
from typing import Any

import numpy as np

from semantic_mpc.control.controller import ControlDecision, Disturbance
from semantic_mpc.control.rbc import RuleBasedController
from semantic_mpc.control.rc_model import discretise
from semantic_mpc.control.setup import ControllerSetup

__all__ = ["StaleReadFallback", "plant_fallback", "plant_stale_s"]


def plant_stale_s(m: Any) -> float:
    """Age [s] of the values in measurement ``m`` (0 when fresh or when the plant does not
    say)."""
    v = float(m.extras.get("stale_s", 0.0)) if getattr(m, "extras", None) else 0.0
    return v if math.isfinite(v) and v > 0 else 0.0


def plant_fallback(m: Any) -> bool:
    """Whether the plant says its reads are older than its staleness limit."""
    return bool(getattr(m, "extras", None)) and float(m.extras.get("fallback", 0.0)) > 0.5


class StaleReadFallback:
    """``rbc-setback`` on the model's open-loop estimate (module docstring)."""

    def __init__(self, setup: ControllerSetup) -> None:
        self.setup = setup
        self.rbc = RuleBasedController(setup, mode="setback")
        self.gain = np.array([a.efficiency * a.q_max for a in setup.actuators], dtype=float)
        self.active = False
        self.estimate = math.nan
        self.theta = np.array(setup.theta0.as_tuple(), dtype=float)
        self.engaged = 0  # times it took over
        self.steps = 0  # steps it controlled

    def engage(self, *, t_zone: float, theta: Any = None) -> None:
        """Take over from the last good reading ``t_zone`` [degC] with ``theta`` (r_w, c_z,
        alpha; None or NaN = keep the one in force)."""
        if theta is not None:
            th = np.asarray(theta, dtype=float)
            if th.shape == (3,) and np.isfinite(th).all() and (th[:2] > 0).all():
                self.theta = th
        self.rbc.reset()
        self.estimate = float(t_zone)
        self.active = True
        self.engaged += 1

    def release(self) -> None:
        self.active = False

    def step(self, *, k: int, time: datetime, now: Disturbance, age_s: float
             ) -> ControlDecision:
        """The commands of step ``k`` and the estimate carried to step ``k + 1``."""
        est = self.estimate
        u = np.asarray(self.rbc.step(time=time, t_zone=est), dtype=float)
        th = self.theta
        d = discretise(th, self.setup.dt)
        q = float(self.gain @ u) + now.q_int * self.setup.floor_area + th[2] * now.solar
        self.estimate = d.a * est + d.b * (now.t_amb / th[0] + q)
        self.steps += 1
        return ControlDecision(
            u=u, status="stale-reads", fallback="rbc", stale=True,
            setpoints=self.rbc.setpoints_in_force, pred_1=self.estimate,
            theta=(float(th[0]), float(th[1]), float(th[2])),
            message=(f"step {k}: no good read for {age_s:g} s; the loop's rule-based fallback "
                     f"(rbc-setback on the model estimate {est:.2f} degC) controls"))
