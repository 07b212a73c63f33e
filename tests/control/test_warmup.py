"""The learned start-of-occupancy margin (control/warmup.py)."""

from __future__ import annotations

import numpy as np
import pytest

from semantic_mpc.control.warmup import WarmupMargin
from semantic_mpc.errors import ValidationError


def _band(n: int, up_at: int) -> np.ndarray:
    lo = np.full(n, 17.0)
    lo[up_at:] = 21.0
    return lo


def test_margin_covers_the_steps_after_a_step_up_ahead_and_just_passed() -> None:
    w = WarmupMargin(steps=3, margin=0.5)
    lo = w.lower(_band(8, 4))  # the step-up 4 steps ahead
    np.testing.assert_allclose(lo, [17, 17, 17, 17, 21.5, 21.5, 21.5, 21])
    w = WarmupMargin(steps=3, margin=0.5)
    w.lower(np.full(8, 17.0))
    w.lower(_band(8, 0))  # the bound at the end of this step is the new one: watched
    w.observe(21.2)
    assert w.lower(np.full(8, 21.0))[:3].tolist() == [21.5, 21.5, 21.0]  # 2 steps left


def test_shortfalls_raise_the_margin_and_good_mornings_lower_it() -> None:
    """A plant that ends each morning's first steps 0.3 K below what the plan aimed at (the
    model's too warm air) for three days, then keeps up: the margin learns 0.3 K at the first
    event, holds within one decay of it while the error lasts, and decays once it is gone."""
    w = WarmupMargin(steps=4, decay=0.05)
    margins = []
    for day in range(6):
        err = 0.3 if day < 3 else 0.0
        w.observe(17.5)
        plan = w.lower(np.full(8, 17.0))  # the night: nothing watched
        plan = w.lower(_band(8, 0))  # the bound at the end of this step steps up
        for _ in range(4):  # the next readings: what the plan aimed at, less the error
            w.observe(float(plan[0]) - err)
            plan = w.lower(np.full(8, 21.0))
        margins.append(round(w.margin, 6))
    assert margins == pytest.approx([0.3, 0.25, 0.3, 0.25, 0.2, 0.15])
    assert w.events == 6
    state = w.state()
    again = WarmupMargin(steps=4, decay=0.05)
    again.restore(state)
    assert again.state() == state
    with pytest.raises(ValidationError, match="WarmupMargin.steps"):
        WarmupMargin(steps=0)
