"""The reference RC plant's own discrete model (what ``mpc-oracle`` plans with) is exact."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from semantic_mpc.buildings import SITES, bestest_case
from semantic_mpc.errors import PlantError, ValidationError
from semantic_mpc.plant.rc import ReferenceRCPlant

START = pd.Timestamp("2018-07-02T00:00:00Z")


@pytest.fixture(scope="module")
def stuttgart_plant(shared_data: Path) -> ReferenceRCPlant:
    return ReferenceRCPlant(bestest_case("600", site=SITES["stuttgart"]),
                            weather=shared_data / "weather" / "DEU_Stuttgart.107380_IWEC.epw",
                            start=START, end=START + pd.Timedelta(days=1), warmup_days=1)


def test_linear_model_reproduces_the_plant_step(stuttgart_plant: ReferenceRCPlant):
    p = stuttgart_plant
    p.reset()
    lm = p.linear_model(4)
    nx = len(p.network.capacity)
    assert lm.a.shape == (nx, nx) and lm.b.shape == (nx, 4) and lm.c.shape == (1, nx)
    assert lm.names == p.network.names and lm.c[0, 0] == 1.0 and lm.c.sum() == 1.0
    # every actuator delivers to the air node: the columns are equal
    np.testing.assert_array_equal(lm.b[:, 0], lm.b[:, 3])
    rng = np.random.default_rng(3)
    n = p.n_steps
    q = rng.uniform([-1814 * 2.7, 0, 0, 0], [0, 1477 * 0.8, 261 * 0.8, 2787 * 0.9], (n, 4))
    qi = rng.uniform(0.0, 600.0, n)
    # the whole horizon at once: w of steps 0..n-1 with the gains the caller will apply
    w_all = p.disturbance_increments(0, n, q_int=qi)
    assert w_all.shape == (n, nx)
    for k in range(n):
        x = p.state
        w = p.disturbance_increments(k, 1, q_int=qi[k:k + 1])[0]
        np.testing.assert_array_equal(w, w_all[k])
        m = p.step(q_hvac=float(q[k].sum()), q_int=float(qi[k]))
        np.testing.assert_allclose(lm.a @ x + lm.b @ q[k] + w, p.state, rtol=0, atol=1e-9)
        assert m.t_zone == pytest.approx(float((lm.c @ p.state)[0]), abs=1e-12)
    # the plant's default gains (q_int=None) are what q_int=None gives here too
    p.reset()
    x = p.state
    w = p.disturbance_increments(0, 1)[0]
    p.step(q_hvac=0.0)
    np.testing.assert_allclose(lm.a @ x + w, p.state, rtol=0, atol=1e-9)


def test_disturbances_cover_a_look_ahead_and_say_when_not(stuttgart_plant: ReferenceRCPlant):
    p = stuttgart_plant
    n = p.n_steps
    # one day past the period (a prediction horizon from the last step)
    assert p.disturbance_increments(n, 288).shape == (288, len(p.network.capacity))
    with pytest.raises(PlantError, match=r"steps 288\.\.576 requested, but only 576 are known "
                                         r"\(288 of the period \+ 288 look-ahead\)"):
        p.disturbance_increments(n, 289)
    with pytest.raises(ValidationError, match=r"q_int: expected 4 finite values \[W\]"):
        p.disturbance_increments(0, 4, q_int=[1.0, 2.0])
    with pytest.raises(ValidationError, match="n: expected an integer >= 0"):
        p.disturbance_increments(0, -1)
    with pytest.raises(ValidationError, match="m: expected a number of actuators >= 1"):
        p.linear_model(0)
