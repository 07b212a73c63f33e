"""The two-state model (control.rc2): exact ZOH, the LinearModel it makes, the 1R1C summary,
and the ControllerSetup fields that carry θ2."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

from semantic_mpc.control.bench import THETA2_BESTEST, bench_setup
from semantic_mpc.control.rc2 import (
    Theta2,
    continuous2,
    discretise2,
    equivalent_1r1c,
    setup_model,
    simulate2,
    two_state_model,
)
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import ValidationError

F = 0.6


def test_zoh_matches_expm_of_the_augmented_matrix() -> None:
    a, g = continuous2(THETA2_BESTEST, F)
    aug = np.zeros((6, 6))
    aug[:2, :2], aug[:2, 2:] = a, g
    ref = expm(aug * 300.0)
    ad, gd = discretise2(THETA2_BESTEST, 300.0, q_int_air_fraction=F)
    np.testing.assert_allclose(ad, ref[:2, :2], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(gd, ref[:2, 2:], rtol=1e-10, atol=1e-14)


def test_zoh_with_equal_time_constants_uses_the_confluent_form() -> None:
    # symmetric network with equal eigenvalues is impossible for a coupled pair; a nearly
    # uncoupled pair (huge r_am) with equal r c per node has (nearly) equal eigenvalues
    th = (0.01, 1e9, 0.01, 1e6, 1e6, 1.0, 1.0)
    a, g = continuous2(th, 0.5)
    aug = np.zeros((6, 6))
    aug[:2, :2], aug[:2, 2:] = a, g
    ref = expm(aug * 300.0)
    ad, gd = discretise2(th, 300.0, q_int_air_fraction=0.5)
    np.testing.assert_allclose(ad, ref[:2, :2], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(gd, ref[:2, 2:], rtol=1e-8, atol=1e-12)


def test_zoh_matches_a_fine_euler_simulation() -> None:
    rng = np.random.default_rng(1)
    n, dt = 24, 300.0
    u = np.column_stack([rng.uniform(-3000, 3000, n), rng.uniform(10, 30, n),
                         rng.uniform(0, 500, n), rng.uniform(0, 800, n)])
    x_zoh = simulate2(THETA2_BESTEST, x0=(22.0, 23.0), q_hvac=u[:, 0], t_amb=u[:, 1],
                      q_int=u[:, 2] / 48.0, solar=u[:, 3], area=48.0, dt=dt,
                      q_int_air_fraction=F)
    a, g = continuous2(THETA2_BESTEST, F)
    sub = 3000  # Euler sub-steps of 0.1 s
    h = dt / sub
    x = np.array([22.0, 23.0])
    for k in range(n):
        gu = g @ u[k]
        for _ in range(sub):
            x = x + h * (a @ x + gu)
        np.testing.assert_allclose(x, x_zoh[k + 1], atol=2e-3)


def test_linear_model_shapes_and_disturbance_map() -> None:
    model = two_state_model(THETA2_BESTEST, 300.0, 4, q_int_air_fraction=F)
    ad, gd = discretise2(THETA2_BESTEST, 300.0, q_int_air_fraction=F)
    assert model.a.shape == (2, 2) and model.b.shape == (2, 4) and model.c.shape == (1, 2)
    assert model.e is not None and model.e.shape == (2, 3)
    assert model.names == ("t_air", "t_mass")
    np.testing.assert_allclose(model.b, np.repeat(gd[:, :1], 4, axis=1))
    # one step of the LinearModel equals the ZOH step
    x = np.array([21.0, 22.0])
    q = np.array([-500.0, 200.0, 0.0, 100.0])
    d = np.array([28.0, 300.0, 600.0])
    w = model.disturbance(t_amb=d[:1], q_int_w=d[1:2], solar=d[2:])[0]
    np.testing.assert_allclose(model.step(x, q, w),
                               ad @ x + gd @ np.array([q.sum(), *d]), rtol=1e-12)


def test_summary_is_the_steady_state_1r1c() -> None:
    th = Theta2.from_sequence(THETA2_BESTEST)
    s = th.summary()
    r_a, r_am, r_m, c_a, c_m, al_a, al_m = THETA2_BESTEST
    # steady state of the network with 1 W into the air: T_a - T_amb = R_a || (R_am + R_m)
    a, g = continuous2(THETA2_BESTEST, F)
    x_ss = -np.linalg.solve(a, g @ np.array([1.0, 0.0, 0.0, 0.0]))
    assert s["r_w"] == pytest.approx(x_ss[0], rel=1e-12)
    x_sol = -np.linalg.solve(a, g @ np.array([0.0, 0.0, 0.0, 1.0]))
    assert s["alpha"] * s["r_w"] == pytest.approx(x_sol[0], rel=1e-12)
    assert s["c_z"] == pytest.approx(c_a + c_m)
    assert 0 < s["tau_fast"] < s["tau_slow"]
    assert equivalent_1r1c(THETA2_BESTEST).r_w == pytest.approx(s["r_w"])


def test_bad_theta2_is_named() -> None:
    with pytest.raises(ValidationError, match=r"theta2\.c_m: expected a positive"):
        discretise2((0.01, 0.002, 0.02, 1e5, -1.0, 1.0, 1.0), 300.0)
    with pytest.raises(ValidationError, match="expected 7 values"):
        discretise2((0.01, 0.002), 300.0)
    with pytest.raises(ValidationError, match="dt: expected a positive step"):
        discretise2(THETA2_BESTEST, 0.0)


def _two_state(setup: ControllerSetup, **kw: object) -> ControllerSetup:
    th = np.array(THETA2_BESTEST)
    fields = dict(model="2state", theta2_0=tuple(th), theta2_lower=tuple(th * 0.2),
                  theta2_upper=tuple(th * 5), q_int_air_fraction=F)
    fields.update(kw)
    return dataclasses.replace(setup, **fields)  # type: ignore[arg-type]


def test_setup_carries_theta2_and_round_trips() -> None:
    s = _two_state(bench_setup())
    model = setup_model(s)
    assert model.b.shape == (2, 4)
    back = ControllerSetup.from_dict(s.to_dict())
    assert back.theta2_0 == s.theta2_0 and back.model == "2state"
    # JSON gives lists: they come back as tuples
    d = s.to_dict()
    d["theta2_0"] = list(d["theta2_0"])
    assert ControllerSetup.from_dict(d).theta2_0 == s.theta2_0


@pytest.mark.parametrize(("kw", "match"), [
    ({"model": "3state"}, r"ControllerSetup\.model: expected one of"),
    ({"theta2_0": None, "theta2_lower": None, "theta2_upper": None},
     r"ControllerSetup\.theta2_0: model '2state' needs"),
    ({"theta2_upper": None}, r"ControllerSetup\.theta2_upper: missing"),
    ({"theta2_0": (1.0,) * 6}, r"ControllerSetup\.theta2_0: expected 7 values"),
    ({"theta2_lower": (0.0,) * 7}, r"ControllerSetup\.theta2_lower\.r_a: expected a positive"),
    ({"theta2_0": tuple(np.array(THETA2_BESTEST) * 6)},
     r"ControllerSetup\.theta2_0\.r_a: .* outside its bounds"),
    ({"q_int_air_fraction": 1.5}, r"ControllerSetup\.q_int_air_fraction: expected a share"),
])
def test_setup_theta2_errors(kw: dict[str, object], match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        _two_state(bench_setup(), **kw)


def test_setup_default_stays_1r1c() -> None:
    s = bench_setup()
    assert s.model == "1r1c" and s.theta2_0 is None
    with pytest.raises(ValidationError, match="theta2_0: not set"):
        setup_model(s)
