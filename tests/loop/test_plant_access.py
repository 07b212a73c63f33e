"""The loop's hook for controllers that read the plant (``needs_plant``, e.g. ``mpc-oracle``):
the state and disturbance increments it hands over are the plant's, at the loop's step, after
the warm-up and with the internal gains the loop applies."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.control.controller import ControlDecision
from semantic_mpc.control.families import _FAMILIES, register_controller
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.loop.closed_loop import run_closed_loop
from semantic_mpc.loop.experiment import ControllerConfig, PlantConfig

START = pd.Timestamp("2018-07-02T00:00:00Z")


@dataclass(frozen=True)
class _Opts:
    pass


class _Probe:
    """Applies a fixed command pattern and checks, each step, that the state it is handed is
    the model's prediction from the previous step's state, command and increment."""

    def __init__(self, setup: ControllerSetup) -> None:
        self.setup = setup
        self.gain = np.array([a.efficiency * a.q_max for a in setup.actuators])
        self.plant: Any = None
        self.prev: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.errors: list[float] = []
        self.horizons = 0

    def attach_plant(self, plant: Any) -> None:
        self.plant = plant
        self.model = plant.linear_model(len(self.setup.actuators))

    def step(self, *, k: int, time: Any, t_zone: float, horizon: Any = None, now: Any = None,
             history: Any = None) -> ControlDecision:
        x = self.plant.state
        w = self.plant.disturbance_increments(k, self.setup.n_c)
        assert w.shape == (self.setup.n_c, len(x))
        self.horizons += horizon is not None and len(horizon.price) == self.setup.n_c
        assert abs(t_zone - x[0]) < 1e-12  # no sensor noise: the measurement is the air node
        if self.prev is not None:
            xp, q, wp = self.prev
            self.errors.append(float(np.abs(self.model.a @ xp + self.model.b @ q + wp - x).max()))
        u = np.zeros(len(self.gain))
        u[k % len(u)] = 0.5  # every actuator in turn
        self.prev = (x, self.gain * u, w[0])
        return ControlDecision(u=u)

    def state(self) -> dict[str, Any]:
        return {}

    def restore(self, state: dict[str, Any]) -> None:
        return None


def test_the_loop_hands_over_the_plant_at_its_step(loop_setup: ControllerSetup,
                                                   shared_data: Path, tmp_path: Path):
    probes: list[_Probe] = []

    def factory(setup: ControllerSetup, options: Any) -> _Probe:
        probes.append(_Probe(setup))
        return probes[-1]

    register_controller("probe-plant", factory, parse=lambda d, w: _Opts(), needs_horizon=True,
                        needs_plant=True)
    try:
        p = PlantConfig(kind="rc", options={
            "weather": shared_data / "weather" / "DEU_Stuttgart.107380_IWEC.epw",
            "case": "600", "site": "stuttgart", "internal_gains": "actuated"})
        res = run_closed_loop(setup=loop_setup, controller=ControllerConfig(
            name="probe", kind="probe", family="probe-plant", options=_Opts()), plant=p,
            timeseries="duckdb::memory:", start=START, end=START + pd.Timedelta(hours=6),
            out=tmp_path / "run", warmup=3600.0)
    finally:
        _FAMILIES.pop("probe-plant", None)
    assert res.success, res.message
    probe = probes[-1]
    assert len(probe.errors) == 71 and probe.horizons == 72
    assert max(probe.errors) < 1e-9
