"""A learned margin for the start of occupancy: iterative learning of how far the MPC must aim
above the comfort band's lower bound right after it steps up.

Each weekday the band's lower bound steps up (17 -> 21 degC at the start of occupancy) and an
economic MPC heats just in time: in the last steps before the step its plan brings the model's
air exactly to the new bound. Where the model's air warms faster than the plant's (measured on
the reference RC plant of BESTEST 600: after one full-power step the model's next-step
prediction is 0.3-0.4 K too warm every morning, the plant's inner surfaces, cold from the night,
taking the heat), the zone starts the day short of the band; the k-step back-off cannot see it,
since these few steps a day are beyond its 0.99 quantile of all steps' errors.

The process repeats daily, so it is learned the way iterative learning control learns a
repeated trajectory (Bristow, Tharayil and Alleyne 2006, "A survey of iterative learning
control", IEEE Control Systems Magazine 26(3) 96-114): after each step-up, the largest
shortfall of the measured temperature below the bound over the next ``steps`` steps is added
(times ``gain``) to a margin that raises the plan's lower bound over the ``steps`` steps after
every later step-up; an event without shortfall takes ``decay`` off, so that the margin finds
the least that holds. Only the LP's bound moves: the comfort band of the KPIs is the band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from semantic_mpc.errors import ValidationError

__all__ = ["WarmupMargin"]


@dataclass(kw_only=True)
class WarmupMargin:
    """The learned start-of-occupancy margin (module docstring).

    steps: steps after a step-up that carry the margin and are watched (6 = 30 min at 5 min).
    step_up: the least rise of the lower bound [K] from one step to the next that counts.
    gain: the share of an event's largest shortfall [K] added to the margin.
    decay: the margin taken off after an event without shortfall [K].
    cap: the largest margin [K].
    """

    steps: int = 6
    step_up: float = 1.0
    gain: float = 1.0
    decay: float = 0.02
    cap: float = 1.0
    margin: float = 0.0
    events: int = 0
    _since: int = -1  # steps since the step-up being watched (-1: none)
    _short: float = 0.0
    _bound: float = math.nan  # the bound the last plan had at the end of its first step

    def __post_init__(self) -> None:
        if not (isinstance(self.steps, int) and self.steps >= 1):
            raise ValidationError(f"WarmupMargin.steps: expected >= 1, got {self.steps!r}")
        for name in ("step_up", "gain", "cap"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValidationError(f"WarmupMargin.{name}: expected > 0, got {v!r}")
        if not (math.isfinite(self.decay) and self.decay >= 0):
            raise ValidationError(f"WarmupMargin.decay: expected >= 0, got {self.decay!r}")

    def observe(self, t_zone: float) -> None:
        """The measured temperature now (the end of the previous step): scored against the
        bound the previous plan had for it, while a step-up is watched."""
        if self._since < 0 or not math.isfinite(t_zone):
            return
        if math.isfinite(self._bound):
            self._short = max(self._short, self._bound - float(t_zone))
        self._since += 1
        if self._since >= self.steps:
            if self._short > 1e-3:
                self.margin = min(self.cap, self.margin + self.gain * self._short)
            else:
                self.margin = max(0.0, self.margin - self.decay)
            self.events += 1
            self._since = -1
            self._short = 0.0

    def lower(self, t_lower: np.ndarray) -> np.ndarray:
        """The plan's lower bound: ``t_lower`` (N_c,) [degC] with the margin over the
        ``steps`` steps after each step-up in it (against the bound the previous plan had for
        its first step, the bound in force now). Starts watching a step-up at the plan's
        first step."""
        lo = np.asarray(t_lower, dtype=float)
        first = self._bound if math.isfinite(self._bound) else lo[0]
        prev = np.concatenate([[first], lo[:-1]])
        ups = np.flatnonzero(lo - prev >= self.step_up)
        if ups.size and ups[0] == 0 and self._since < 0:
            self._since, self._short = 0, 0.0
        self._bound = float(lo[0])
        past = self.steps - self._since if self._since > 0 else 0  # a step-up just passed
        if self.margin <= 0.0 or (not ups.size and past <= 0):
            return lo
        out = lo.copy()
        if past > 0:
            out[:past] = np.maximum(out[:past], lo[:past] + self.margin)
        for i in ups:
            out[i:i + self.steps] = np.maximum(out[i:i + self.steps], lo[i:i + self.steps]
                                               + self.margin)
        return out

    def state(self) -> dict[str, Any]:
        return {"margin": self.margin, "events": self.events, "since": self._since,
                "short": self._short,
                "bound": None if not math.isfinite(self._bound) else self._bound}

    def restore(self, state: dict[str, Any]) -> None:
        self.margin = float(state["margin"])
        self.events = int(state["events"])
        self._since = int(state["since"])
        self._short = float(state["short"])
        b = state.get("bound")
        self._bound = math.nan if b is None else float(b)
