"""The event-triggered identification of the two-state model (:mod:`semantic_mpc.control.rc2`).

:class:`TwoStateSIPolicy` is :class:`~semantic_mpc.control.identification.SIPolicy` with the
two-state model in place of the 1R1C: the trigger's RMSE is that of the Kalman filter's
one-step innovations over the last N_t steps (the controller keeps them; on a window they are
recomputed by :func:`~semantic_mpc.control.identification2.window_rmse2` with a one-step
horizon from the filter's own state estimates), a fit is
:func:`~semantic_mpc.control.identification2.identify2_setup` (multi-step over N_c from
filter-estimated starts, warm-started from θ2 in force) and it is accepted only when its N_c-step
RMSE over the trigger window (the filter run over the whole identification window as lead-in)
is not worse than that of θ2 in force.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from semantic_mpc.control.identification import SIData, SIPolicy, SIResult
from semantic_mpc.control.identification2 import identify2_setup, segment_errors2, window_rmse2
from semantic_mpc.control.kalman import KalmanNoise
from semantic_mpc.control.rc2 import Theta2
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import IdentificationError

__all__ = ["TwoStateSIPolicy"]


class TwoStateSIPolicy(SIPolicy):
    """:class:`SIPolicy` for θ2 (module docstring); ``noise`` the filter's noise model."""

    def __init__(self, setup: ControllerSetup, *, noise: KalmanNoise | None = None,
                 **kwargs: Any) -> None:
        if setup.theta2_0 is None or setup.theta2_lower is None or setup.theta2_upper is None:
            raise IdentificationError("ControllerSetup.theta2_0: the two-state model needs "
                                      "theta2_0 and its bounds (integration.setup derives them "
                                      "from the graph)")
        kwargs.setdefault("theta", Theta2.from_sequence(setup.theta2_0))
        super().__init__(setup, **kwargs)
        self.noise = noise or KalmanNoise()

    def _window(self, theta: Any, data: SIData, horizon: int) -> float:
        return window_rmse2(theta, data, area=self.setup.floor_area, dt=self.setup.dt,
                            horizon=horizon, q_int_air_fraction=self.setup.q_int_air_fraction,
                            noise=self.noise)

    def _rmse(self, theta: Any, data: SIData) -> float:
        return self._window(theta, data, 1)

    def _compare_window(self, window: SIData, trig_win: SIData | None) -> SIData | None:
        # the filter needs a lead-in to estimate the mass: the whole window is filtered and
        # only the segments over the trigger window are scored (_fit_rmse)
        return window if trig_win is not None else None

    def _fit_rmse(self, theta: Any, data: SIData) -> float:
        h = max(1, min(self.horizon, len(data) - 1))
        e = segment_errors2(theta, data, area=self.setup.floor_area, dt=self.setup.dt,
                            horizon=h, q_int_air_fraction=self.setup.q_int_air_fraction,
                            noise=self.noise)
        if not e.size:
            return math.nan
        n_seg = max(1, -(-self.n_t // h))  # the segments covering the last N_t steps
        tail = e[-n_seg:]
        return float(np.sqrt(np.mean(tail * tail)))

    def _identify(self, data: SIData) -> SIResult:
        theta: Any = self.theta  # Theta2 here (set by __init__)
        return identify2_setup(self.setup, data, theta=theta, horizon=self.horizon,
                               noise=self.noise)

    def _theta_of(self, res: SIResult) -> Any:
        return res.theta2  # type: ignore[attr-defined]

    def _theta_from(self, values: Any) -> Any:
        return Theta2.from_sequence(values)
