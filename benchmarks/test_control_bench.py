"""Benchmarks of the control core (``make bench``): each checks its result, then times it.

Run: ``.venv/bin/python -m pytest -q benchmarks/test_control_bench.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from semantic_mpc.control.bench import (
    THETA_BESTEST,
    bench_setup,
    make_instances,
    run_mpc,
    run_si,
    si_dataset,
    solve_linprog,
)
from semantic_mpc.control.identification import identify
from semantic_mpc.control.mpc import EconomicMPC

pytest.importorskip("pytest_benchmark")


@pytest.fixture(scope="module")
def instances():
    setup = bench_setup()
    return setup, make_instances(setup, n_steps=96)


def test_mpc_sequence(benchmark, instances):
    setup, insts = instances
    mpc = EconomicMPC(setup)
    it = iter(range(10**9))

    def step():
        return mpc.solve(**insts[next(it) % len(insts)].kwargs())

    res = benchmark(step)
    assert res.success
    # the last solved instance must match an independent formulation
    k = (next(it) - 1) % len(insts)
    ref = solve_linprog(setup, insts[k])
    assert res.cost == pytest.approx(ref, rel=1e-6)


def test_si_2016(benchmark):
    data = si_dataset(n_samples=2016)
    area = float(data.pop("area"))
    truth = np.array(THETA_BESTEST)

    def fit():
        return identify(theta0=truth * [1.5, 0.6, 1.4], lower=truth * 0.1, upper=truth * 10,
                        **data, area=area, dt=300.0)

    res = benchmark(fit)
    assert res.success
    np.testing.assert_allclose(res.theta.as_tuple(), truth, rtol=0.02)


def test_bench_commands_meet_targets():
    """The JSON of ``semantic-mpc bench mpc|si`` (targets of issue 6, medians)."""
    mpc = run_mpc()
    assert set(mpc) == {"n_steps", "ours_p50_ms", "linprog_p50_ms", "cvxpy_p50_ms",
                        "casadi_ipopt_p50_ms", "max_rel_obj_diff", "moves_penalty_eur_per_kw",
                        "moves_steps", "moves_ours_p50_ms", "moves_linprog_p50_ms",
                        "moves_cvxpy_p50_ms", "moves_max_rel_obj_diff", "peers_warm_started"}
    # move suppression (issue 12): <= 1.5 ms and >= 3x faster than the cold peers
    assert mpc["moves_max_rel_obj_diff"] <= 1e-6
    assert mpc["moves_ours_p50_ms"] <= 1.5
    assert mpc["moves_linprog_p50_ms"] >= 3 * mpc["moves_ours_p50_ms"]
    assert mpc["moves_cvxpy_p50_ms"] >= 3 * mpc["moves_ours_p50_ms"]
    assert mpc["peers_warm_started"] is False
    assert mpc["n_steps"] == 96
    assert mpc["max_rel_obj_diff"] <= 1e-6
    assert mpc["ours_p50_ms"] <= 1.0
    assert mpc["linprog_p50_ms"] >= 3 * mpc["ours_p50_ms"]
    assert mpc["cvxpy_p50_ms"] >= 3 * mpc["ours_p50_ms"]
    assert mpc["casadi_ipopt_p50_ms"] >= 25 * mpc["ours_p50_ms"]
    si = run_si()
    assert si["n_samples"] == 2016
    assert si["theta_rel_err"] <= 0.02
    assert si["si_p50_ms"] <= 20.0


def test_si2_2016(benchmark):
    """The two-state fit on 7 days (issue 12): θ2 within 5 % from a start 0.5-2x off."""
    from semantic_mpc.control.bench import THETA2_BESTEST, si2_dataset
    from semantic_mpc.control.identification import SIData
    from semantic_mpc.control.identification2 import identify2

    d = si2_dataset(n_samples=2016)
    f, area = float(d.pop("q_int_air_fraction")), float(d.pop("area"))
    d.pop("t_mass")
    d.pop("t_air")
    data = SIData(**d)
    truth = np.array(THETA2_BESTEST)

    def fit():
        return identify2(theta0=truth * [0.7, 1.5, 0.7, 0.5, 1.6, 0.6, 1.4], lower=truth * 0.1,
                         upper=truth * 10, data=data, area=area, dt=300.0, horizon=96,
                         q_int_air_fraction=f)

    res = benchmark(fit)
    assert res.success
    np.testing.assert_allclose(res.theta2.as_tuple(), truth, rtol=0.05)


def test_bench_si_2state_meets_target():
    """``semantic-mpc bench si --model 2state``: <= 30 ms p50 (issue 12) in CPU time; the wall
    time on a shared machine includes waiting for a core."""
    si = run_si(model="2state")
    assert si["n_samples"] == 2016 and si["horizon"] == 96
    assert si["theta_rel_err"] <= 0.05
    assert si["rmse_fit"] <= si["rmse_truth"] + 1e-4
    assert si["si_cpu_p50_ms"] <= 30.0


def test_si_policy_every_step(benchmark):
    """SI at every step (``semantic-mpc bench loop``'s policy) on a 7-day window sliding over
    48 steps: each decision's fit is identify() from the θ in force on the same window, bit for
    bit, and its trigger RMSE is eq. 5's (the policy's hoisted residuals must keep both)."""
    from semantic_mpc.control.identification import SIData, SIPolicy, trigger_rmse

    setup = bench_setup()
    n_s, n_t, steps = setup.n_s, setup.n_t, 48
    data = si_dataset(n_samples=n_s + 1 + steps)
    area = float(data.pop("area"))
    full = SIData(**data)
    wins = [full[k - n_s:k + 1] for k in range(n_s, n_s + steps)]

    def run():
        policy = SIPolicy(setup, mode="every_step")
        before = []
        decisions = []
        for i, w in enumerate(wins):
            before.append(policy.theta)
            decisions.append(policy.decide(n_s + i, w))
        return before, decisions

    before, decisions = benchmark.pedantic(run, rounds=3, iterations=1)
    for th0, w, dec in zip(before, wins, decisions, strict=True):
        assert dec.triggered and dec.si is not None and dec.si.success
        ref = identify(theta0=th0, lower=setup.theta_lower, upper=setup.theta_upper,
                       **w.arrays(), area=area, dt=setup.dt)
        assert dec.si.theta == ref.theta and dec.si.cost == ref.cost
        assert dec.rmse == trigger_rmse(th0, **w.tail(n_t + 1).arrays(), area=area,
                                        dt=setup.dt)
    np.testing.assert_allclose(decisions[-1].theta.as_tuple(), THETA_BESTEST, rtol=0.05)


def test_mpc_theta_every_step(benchmark, instances):
    """The MPC with θ changing at every solve (set_theta's in-place coefficient updates, as
    with SI at every step): the last solve matches linprog on the model of its θ."""
    setup, insts = instances
    from semantic_mpc.control.bench import bench_setup as _setup

    mpc = EconomicMPC(setup)
    base = np.array(THETA_BESTEST)
    it = iter(range(10**9))
    last: dict[str, object] = {}

    def step():
        k = next(it)
        th = base * (1.0 + 0.05 * np.sin([0.1 * k, 0.07 * k, 0.13 * k]))
        last["theta"], last["k"] = th, k % len(insts)
        return mpc.solve(**insts[k % len(insts)].kwargs(), theta=th)

    res = benchmark(step)
    assert res.success
    ref = solve_linprog(_setup(theta=tuple(last["theta"])), insts[last["k"]])
    assert res.cost == pytest.approx(ref, rel=1e-6)


def test_bench_mpc_zones():
    """``semantic-mpc bench mpc --zones 1,2,4,8,16,32`` (issue 15): the building LP's p50 per
    zone count. Targets: 32 zones <= 30 ms (met on a quiet machine, 25-29 ms); growth no
    faster than linear (not met: log-log slope 1.15, docs/control.md)."""
    import logging

    from semantic_mpc.control.bench import run_mpc_zones

    out = run_mpc_zones()
    logging.getLogger(__name__).warning("bench mpc --zones: %s", out)
    for variant in ("room", "paper"):
        rows = out[variant]["zones"]
        assert [r["zones"] for r in rows] == [1, 2, 4, 8, 16, 32]
        assert all(r["max_model_residual_k"] < 1e-6 for r in rows)
        assert rows[-1]["p50_ms"] <= 30.0, (variant, rows[-1])
