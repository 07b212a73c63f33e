"""Benchmarks of the control core against peers (``semantic-mpc bench mpc|si``).

Instances are generated in code (no ../shared dependency): a BESTEST Case 600-like zone
(θ = [0.017 K/W, 6.6 MJ/K, 4.2 m2], 48 m2, the paper's four actuators), a July
Stuttgart-like day (ambient 15-31 degC, clear-sky-like GHI up to ~850 W/m2 with clouds),
day-ahead-like hourly prices (morning and evening peaks, 0.03-0.12 EUR/kWh) and the DESIGN
comfort band; N_c = 96 steps of 300 s.

``run_mpc`` solves a *sequence* of 96 receding-horizon instances (the zone state moves along the
plan with a disturbance, the forecast window slides) with our in-place, warm-started HiGHS
model, and the same instances with ``scipy.optimize.linprog`` (HiGHS, matrices prebuilt, only
the call timed), cvxpy (a parametrised DPP problem, HiGHS) and CasADi Opti + IPOPT (the stack
of do-mpc and AgentLib-MPC). Every peer must reach our optimum within 1e-6 relative, else
:class:`~semantic_mpc.errors.SolverError` is raised.

``run_si`` fits θ on 2016 samples (7 days) simulated by the 1R1C model with known θ plus
process noise, from a perturbed start, and checks the relative error; ``run_si(model='2state')``
does the same for the two-state model (:mod:`semantic_mpc.control.identification2`) on its
N_c-step error.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from semantic_mpc.control.mpc import EconomicMPC, MPCOptions
from semantic_mpc.control.rc_model import discretise
from semantic_mpc.control.setup import Actuator, ControllerSetup, Theta
from semantic_mpc.errors import SolverError

__all__ = ["MPCInstance", "bench_setup", "make_instances", "solve_casadi", "solve_linprog",
           "run_mpc", "run_si", "synthetic_july"]

log = logging.getLogger(__name__)

DT = 300.0
N_C = 96
THETA_BESTEST = (0.017, 6.6e6, 4.2)  # the paper's θ0 for Case 600 (DESIGN §4)


def bench_setup(*, n_c: int = N_C, theta: tuple[float, float, float] = THETA_BESTEST
                ) -> ControllerSetup:
    """A Case 600-like :class:`ControllerSetup` with the paper's four actuators."""
    th = Theta.from_sequence(theta)
    return ControllerSetup(
        zone="bench:case600", theta0=th,
        theta_lower=Theta.from_sequence(np.array(theta) * 0.1),
        theta_upper=Theta.from_sequence(np.array(theta) * 10.0),
        actuators=(Actuator(kind="cooling_coil", q_max=-1814.0, efficiency=2.7),
                   Actuator(kind="heating_coil", q_max=1477.0, efficiency=0.8),
                   Actuator(kind="reheat_coil", q_max=261.0, efficiency=0.8),
                   Actuator(kind="radiator", q_max=2787.0, efficiency=0.9)),
        floor_area=48.0, dt=DT, prediction_horizon=n_c * DT, timezone="Europe/Berlin")


def synthetic_july(n: int, *, seed: int = 0, dt: float = DT) -> dict[str, np.ndarray]:
    """July-like series from local midnight: t_amb [degC], ghi [W/m2], price [EUR/kWh],
    q_int [W/m2], occupied flag (weekday 08-18 h) and comfort bounds [degC]."""
    rng = np.random.default_rng(seed)
    hours = np.arange(n) * dt / 3600.0
    hod = hours % 24.0
    day = (hours // 24).astype(int)
    n_days = int(day.max()) + 1
    t_mean = 22.0 + rng.normal(0.0, 1.5, n_days)
    swing = 7.0 + rng.uniform(-1.5, 1.5, n_days)
    t_amb = t_mean[day] + swing[day] * np.sin(2 * np.pi * (hod - 9.0) / 24.0)
    cloud = rng.uniform(0.55, 1.0, n_days)[day] * (1 - 0.25 * rng.random(n))
    ghi = np.maximum(0.0, 870.0 * np.sin(np.pi * (hod - 5.0) / 16.0)) * cloud
    base = np.array([40, 37, 35, 34, 34, 36, 45, 58, 64, 60, 55, 50,
                     47, 45, 44, 47, 53, 63, 75, 80, 72, 60, 52, 45], float) / 1000.0
    hourly = base[np.floor(hod).astype(int)] * (1 + 0.15 * rng.normal(0, 1, n_days)[day])
    price = np.maximum(hourly + 0.004 * rng.normal(0, 1, n // 12 + 1).repeat(12)[:n], 0.005)
    weekday = (day % 7) < 5
    occupied = weekday & (hod >= 8.0) & (hod < 18.0)
    q_int = np.where(occupied, 10.0, 1.5)
    lower = np.where(occupied, 21.0, 17.0)
    upper = np.where(occupied, 27.0, 32.0)
    return {"t_amb": t_amb, "ghi": ghi, "price": price, "q_int": q_int, "occupied": occupied,
            "lower": lower, "upper": upper}


@dataclass(frozen=True, kw_only=True)
class MPCInstance:
    """One MPC problem: the measured state [degC] and the N_c-long forecasts and bounds."""

    t_zone0: float
    t_amb: np.ndarray
    solar: np.ndarray
    q_int: np.ndarray
    price: np.ndarray
    t_lower: np.ndarray
    t_upper: np.ndarray

    def kwargs(self) -> dict[str, Any]:
        return dict(t_zone0=self.t_zone0, t_amb=self.t_amb, solar=self.solar, q_int=self.q_int,
                    price=self.price, t_lower=self.t_lower, t_upper=self.t_upper)


def make_instances(setup: ControllerSetup, *, n_steps: int = 96, seed: int = 0,
                   start_hour: float = 6.0) -> list[MPCInstance]:
    """A receding-horizon sequence: the state follows our own plan's first step (1R1C with a
    random disturbance), the window slides by one step."""
    n = setup.n_c
    k0 = int(start_hour * 3600 / setup.dt)
    w = synthetic_july(k0 + n_steps + n + 2, seed=seed, dt=setup.dt)
    mpc = EconomicMPC(setup)
    rng = np.random.default_rng(seed + 1)
    d = discretise(setup.theta0, setup.dt)
    r_w, _, alpha = setup.theta0.as_tuple()
    t = 24.5
    out = []
    for s in range(n_steps):
        k = k0 + s
        inst = MPCInstance(t_zone0=t, t_amb=w["t_amb"][k:k + n], solar=w["ghi"][k:k + n],
                           q_int=w["q_int"][k:k + n], price=w["price"][k:k + n],
                           t_lower=w["lower"][k + 1:k + n + 1],
                           t_upper=w["upper"][k + 1:k + n + 1])
        out.append(inst)
        res = mpc.solve(**inst.kwargs())
        q = float(res.q_hvac[0]) if res.success else 0.0
        t = (d.a * t + d.b * (inst.t_amb[0] / r_w + q + inst.q_int[0] * setup.floor_area
                              + alpha * inst.solar[0]) + rng.normal(0.0, 0.15))
    return out


# -- peers ---------------------------------------------------------------------------------------
def _zero_instance(n: int) -> MPCInstance:
    """An all-zero instance of ``n`` steps: the peers' static data (a, b, gains) at build time."""
    z = np.zeros(n)
    return MPCInstance(t_zone0=0.0, t_amb=z, solar=z, q_int=z, price=z, t_lower=z, t_upper=z)


def _peer_data(setup: ControllerSetup, inst: MPCInstance) -> dict[str, Any]:
    d = discretise(setup.theta0, setup.dt)
    r_w, _, alpha = setup.theta0.as_tuple()
    gain = np.array([a.efficiency * a.q_max for a in setup.actuators])
    pmax = np.abs([a.q_max for a in setup.actuators])
    e = d.b * (inst.t_amb / r_w + inst.q_int * setup.floor_area + alpha * inst.solar)
    return dict(a=d.a, b=d.b, gain=gain, pmax=pmax, e=e,
                cu=np.outer(inst.price * setup.dt / 3.6e6, pmax),
                cs=(setup.penalty_lower * setup.dt / 3600, setup.penalty_upper * setup.dt / 3600))


class _LinprogModel:
    """scipy.optimize.linprog formulation, written independently of control.mpc: variables
    x = [u (N x m, row-major), T_1..T_N, s_lo, s_hi]; the state is substituted nowhere."""

    def __init__(self, setup: ControllerSetup) -> None:
        import scipy.sparse as sp

        self.setup = setup
        n, m = setup.n_c, len(setup.actuators)
        self.n, self.m = n, m
        p = _peer_data(setup, _zero_instance(n))
        eye = sp.identity(n, format="csr")
        shift = sp.diags([np.full(n - 1, -p["a"])], [-1], shape=(n, n))
        bu = sp.kron(eye, sp.csr_matrix(-p["b"] * p["gain"][None, :]))
        z = sp.csr_matrix((n, n))
        self.a_eq = sp.hstack([bu, eye + shift, z, z], format="csc")
        # -T - s_lo <= -lo ;  T - s_hi <= hi
        zu = sp.csr_matrix((n, n * m))
        self.a_ub = sp.vstack([sp.hstack([zu, -eye, -eye, z]), sp.hstack([zu, eye, z, -eye])],
                              format="csc")
        self.bounds = [(0.0, 1.0)] * (n * m) + [(None, None)] * n + [(0.0, None)] * (2 * n)
        self.p = p

    def args(self, inst: MPCInstance) -> dict[str, Any]:
        p = _peer_data(self.setup, inst)
        b_eq = p["e"].copy()
        b_eq[0] += p["a"] * inst.t_zone0
        c = np.concatenate([p["cu"].reshape(-1), np.zeros(self.n),
                            np.full(self.n, p["cs"][0]), np.full(self.n, p["cs"][1])])
        b_ub = np.concatenate([-inst.t_lower, inst.t_upper])
        return dict(c=c, A_ub=self.a_ub, b_ub=b_ub, A_eq=self.a_eq, b_eq=b_eq,
                    bounds=self.bounds, method="highs")


def solve_linprog(setup: ControllerSetup, inst: MPCInstance) -> float:
    """Optimal objective [EUR] by scipy.optimize.linprog (raises SolverError on failure)."""
    from scipy.optimize import linprog

    res = linprog(**_LinprogModel(setup).args(inst))
    if res.status != 0:
        raise SolverError(f"linprog: {res.message}")
    return float(res.fun)


class _CvxpyModel:
    def __init__(self, setup: ControllerSetup) -> None:
        import cvxpy as cp

        n, m = setup.n_c, len(setup.actuators)
        p = _peer_data(setup, _zero_instance(n))
        self.setup = setup
        self.u = cp.Variable((n, m), nonneg=True)
        self.t = cp.Variable(n + 1)
        self.sl = cp.Variable(n, nonneg=True)
        self.sh = cp.Variable(n, nonneg=True)
        self.t0 = cp.Parameter()
        self.e = cp.Parameter(n)
        self.cu = cp.Parameter((n, m))
        self.lo = cp.Parameter(n)
        self.hi = cp.Parameter(n)
        cons = [self.u <= 1, self.t[0] == self.t0,
                self.t[1:] == p["a"] * self.t[:-1] + p["b"] * (self.u @ p["gain"]) + self.e,
                self.t[1:] + self.sl >= self.lo, self.t[1:] - self.sh <= self.hi]
        obj = (cp.sum(cp.multiply(self.cu, self.u)) + p["cs"][0] * cp.sum(self.sl)
               + p["cs"][1] * cp.sum(self.sh))
        self.prob = cp.Problem(cp.Minimize(obj), cons)

    def set(self, inst: MPCInstance) -> None:
        p = _peer_data(self.setup, inst)
        self.t0.value = inst.t_zone0
        self.e.value = p["e"]
        self.cu.value = p["cu"]
        self.lo.value = inst.t_lower
        self.hi.value = inst.t_upper

    def solve(self) -> float:
        val = self.prob.solve(solver="HIGHS")
        if self.prob.status != "optimal":
            raise SolverError(f"cvxpy: status {self.prob.status}")
        return float(val)


class _CasadiModel:
    def __init__(self, setup: ControllerSetup) -> None:
        import casadi as ca

        n, m = setup.n_c, len(setup.actuators)
        p = _peer_data(setup, _zero_instance(n))
        self.setup = setup
        opti = ca.Opti()
        u = opti.variable(n, m)
        t = opti.variable(n + 1)
        sl = opti.variable(n)
        sh = opti.variable(n)
        self.t0 = opti.parameter()
        self.e = opti.parameter(n)
        self.cu = opti.parameter(n, m)
        self.lo = opti.parameter(n)
        self.hi = opti.parameter(n)
        gain = ca.DM(p["gain"])
        opti.subject_to(t[0] == self.t0)
        opti.subject_to(t[1:] == p["a"] * t[:-1] + p["b"] * (u @ gain) + self.e)
        opti.subject_to(opti.bounded(0, ca.vec(u), 1))
        opti.subject_to(sl >= 0)
        opti.subject_to(sh >= 0)
        opti.subject_to(t[1:] + sl >= self.lo)
        opti.subject_to(t[1:] - sh <= self.hi)
        opti.minimize(ca.sum1(ca.sum2(self.cu * u)) + p["cs"][0] * ca.sum1(sl)
                      + p["cs"][1] * ca.sum1(sh))
        opti.solver("ipopt", {"print_time": False},
                    {"print_level": 0, "sb": "yes", "tol": 1e-10, "acceptable_tol": 1e-10,
                     "bound_relax_factor": 0.0,  # else IPOPT relaxes bounds by 1e-8 (obj ~1e-5 off)
                     "max_iter": 500})
        self.opti = opti

    def set(self, inst: MPCInstance) -> None:
        p = _peer_data(self.setup, inst)
        self.opti.set_value(self.t0, inst.t_zone0)
        self.opti.set_value(self.e, p["e"])
        self.opti.set_value(self.cu, p["cu"])
        self.opti.set_value(self.lo, inst.t_lower)
        self.opti.set_value(self.hi, inst.t_upper)

    def solve(self) -> float:
        try:
            sol = self.opti.solve()
        except RuntimeError as exc:
            raise SolverError(f"casadi/ipopt: {exc}") from exc
        return float(sol.value(self.opti.f))


def solve_casadi(setup: ControllerSetup, inst: MPCInstance) -> float:
    """Optimal objective [EUR] by CasADi Opti + IPOPT."""
    model = _CasadiModel(setup)
    model.set(inst)
    return model.solve()


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-9)


#: move penalty of the move-suppression section of ``bench mpc`` [EUR/kW]
BENCH_MOVE_PENALTY = 0.002


def _move_peers(setup: ControllerSetup, insts: list[MPCInstance], u_prev: list[np.ndarray],
                penalty: float, ref: list[float], n_mv: int) -> dict[str, Any]:
    """linprog and cvxpy on the LP with move suppression over the first ``n_mv`` steps
    (written independently of control.mpc: ``|u[i] - u[i-1]|`` as ``dp - dn`` in linprog,
    ``cp.abs`` in cvxpy); neither is warm-started (their HiGHS interfaces take no basis); the
    cvxpy problem is built once."""
    import cvxpy as cp
    import scipy.sparse as sp
    from scipy.optimize import linprog

    n, m = setup.n_c, len(setup.actuators)
    base = _LinprogModel(setup)
    wm = penalty * np.abs([a.q_max for a in setup.actuators]) / 1000.0
    # moves: u[i] - u[i-1] - dp[i] + dn[i] = 0 for i < n_mv (u[-1] = u_prev on the rhs)
    k = n_mv * m
    sel = sp.hstack([sp.identity(k, format="csr"), sp.csr_matrix((k, (n - n_mv) * m))])
    shift = sp.diags([np.ones(k - m)], [-m], shape=(k, k))
    eye_k = sp.identity(k, format="csr")
    nx = n + 2 * n  # T, s_lo, s_hi
    mov = sp.hstack([sel - sp.hstack([shift, sp.csr_matrix((k, (n - n_mv) * m))]),
                     sp.csr_matrix((k, nx)), -eye_k, eye_k])
    a_eq = sp.vstack([sp.hstack([base.a_eq, sp.csr_matrix((n, 2 * k))]), mov], format="csc")
    a_ub = sp.hstack([base.a_ub, sp.csr_matrix((2 * n, 2 * k))], format="csc")
    bounds = base.bounds + [(0.0, None)] * (2 * k)
    p0 = _peer_data(setup, _zero_instance(n))
    u = cp.Variable((n, m), nonneg=True)
    t = cp.Variable(n + 1)
    sl = cp.Variable(n, nonneg=True)
    sh = cp.Variable(n, nonneg=True)
    t0, e, cu = cp.Parameter(), cp.Parameter(n), cp.Parameter((n, m))
    lo, hi, up = cp.Parameter(n), cp.Parameter(n), cp.Parameter((1, m))
    du = cp.vstack([u[:1] - up, u[1:n_mv] - u[:n_mv - 1]])
    prob = cp.Problem(cp.Minimize(
        cp.sum(cp.multiply(cu, u)) + p0["cs"][0] * cp.sum(sl) + p0["cs"][1] * cp.sum(sh)
        + cp.sum(cp.multiply(np.tile(wm, (n_mv, 1)), cp.abs(du)))),
        [u <= 1, t[0] == t0, t[1:] == p0["a"] * t[:-1] + p0["b"] * (u @ p0["gain"]) + e,
         t[1:] + sl >= lo, t[1:] - sh <= hi])
    times: dict[str, list[float]] = {"linprog": [], "cvxpy": []}
    max_diff = 0.0
    for inst, u0, r in zip(insts, u_prev, ref, strict=True):
        t_start = _time.perf_counter()
        args = base.args(inst)
        c = np.concatenate([args["c"], np.tile(wm, n_mv), np.tile(wm, n_mv)])
        b_eq = np.concatenate([args["b_eq"], u0, np.zeros(k - m)])
        res = linprog(c=c, A_ub=a_ub, b_ub=args["b_ub"], A_eq=a_eq, b_eq=b_eq, bounds=bounds,
                      method="highs")
        times["linprog"].append(_time.perf_counter() - t_start)
        if res.status != 0:
            raise SolverError(f"bench mpc: linprog (moves) failed: {res.message}")
        max_diff = max(max_diff, _rel(float(res.fun), r))
        t_start = _time.perf_counter()
        p = _peer_data(setup, inst)
        t0.value, e.value, cu.value = inst.t_zone0, p["e"], p["cu"]
        lo.value, hi.value, up.value = inst.t_lower, inst.t_upper, u0[None, :]
        v = prob.solve(solver="HIGHS")
        times["cvxpy"].append(_time.perf_counter() - t_start)
        if prob.status != "optimal":
            raise SolverError(f"bench mpc: cvxpy (moves) status {prob.status}")
        max_diff = max(max_diff, _rel(float(v), r))
    return {"times": times, "max_diff": max_diff}


def run_mpc(*, n_steps: int = 96, seed: int = 0) -> dict[str, float | int]:
    """Side-by-side MPC benchmark (medians in ms); raises SolverError if a peer disagrees."""
    from scipy.optimize import linprog

    setup = bench_setup()
    insts = make_instances(setup, n_steps=n_steps, seed=seed)
    # ours: one model, in-place updates, warm start, in sequence
    mpc = EconomicMPC(setup, options=MPCOptions())
    ours_t, ours_obj = [], []
    for inst in insts:
        t0 = _time.perf_counter()
        res = mpc.solve(**inst.kwargs())
        ours_t.append(_time.perf_counter() - t0)
        if not res.success:
            raise SolverError(f"bench mpc: our solve failed: {res.message}")
        ours_obj.append(res.cost)
    lp_model = _LinprogModel(setup)
    cvx = _CvxpyModel(setup)
    cas = _CasadiModel(setup)
    times: dict[str, list[float]] = {"linprog": [], "cvxpy": [], "casadi": []}
    max_diff = 0.0
    for inst, ref in zip(insts, ours_obj, strict=True):
        args = lp_model.args(inst)
        t0 = _time.perf_counter()
        r = linprog(**args)
        times["linprog"].append(_time.perf_counter() - t0)
        if r.status != 0:
            raise SolverError(f"bench mpc: linprog failed: {r.message}")
        max_diff = max(max_diff, _rel(float(r.fun), ref))
        t0 = _time.perf_counter()
        cvx.set(inst)
        v = cvx.solve()
        times["cvxpy"].append(_time.perf_counter() - t0)
        max_diff = max(max_diff, _rel(v, ref))
        t0 = _time.perf_counter()
        cas.set(inst)
        v = cas.solve()
        times["casadi"].append(_time.perf_counter() - t0)
        max_diff = max(max_diff, _rel(v, ref))
    if max_diff > 1e-6:
        raise SolverError(f"bench mpc: peers disagree with our optimum (max relative objective "
                          f"difference {max_diff:.3g} > 1e-6)")

    def p50(x: list[float]) -> float:
        return round(float(np.median(x)) * 1e3, 4)

    # move suppression: ours (warm-started, in place) against linprog and cvxpy (cold)
    mv = EconomicMPC(setup, options=MPCOptions(move_penalty=BENCH_MOVE_PENALTY))
    mv_t, mv_obj, mv_prev = [], [], []
    u_prev = np.zeros(len(setup.actuators))
    for inst in insts:
        mv_prev.append(u_prev)
        t0 = _time.perf_counter()
        res = mv.solve(**inst.kwargs(), u_prev=u_prev)
        mv_t.append(_time.perf_counter() - t0)
        if not res.success:
            raise SolverError(f"bench mpc: our solve with move suppression failed: "
                              f"{res.message}")
        mv_obj.append(res.cost)
        u_prev = mv._h.getSolution().col_value[:len(setup.actuators)]
        u_prev = np.asarray(u_prev, dtype=float)
    peers = _move_peers(setup, insts, mv_prev, BENCH_MOVE_PENALTY, mv_obj, mv.n_moves)
    if peers["max_diff"] > 1e-6:
        raise SolverError(f"bench mpc: peers disagree with our optimum with move suppression "
                          f"(max relative objective difference {peers['max_diff']:.3g} > 1e-6)")
    return {"n_steps": n_steps, "ours_p50_ms": p50(ours_t),
            "linprog_p50_ms": p50(times["linprog"]), "cvxpy_p50_ms": p50(times["cvxpy"]),
            "casadi_ipopt_p50_ms": p50(times["casadi"]), "max_rel_obj_diff": float(max_diff),
            "moves_penalty_eur_per_kw": BENCH_MOVE_PENALTY, "moves_steps": mv.n_moves,
            "moves_ours_p50_ms": p50(mv_t),
            "moves_linprog_p50_ms": p50(peers["times"]["linprog"]),
            "moves_cvxpy_p50_ms": p50(peers["times"]["cvxpy"]),
            "moves_max_rel_obj_diff": float(peers["max_diff"]),
            "peers_warm_started": False}


def si_dataset(*, n_samples: int = 2016, seed: int = 0, noise: float = 0.01,
               theta: tuple[float, float, float] = THETA_BESTEST) -> dict[str, Any]:
    """1R1C data with known θ: July weather, a setback-RBC-like excitation of q_hvac [W] and
    Gaussian process noise ``noise`` [K] per step."""
    setup = bench_setup(theta=theta)
    w = synthetic_july(n_samples, seed=seed)
    rng = np.random.default_rng(seed + 7)
    d = discretise(theta, DT)
    r_w, _, alpha = theta
    t = np.empty(n_samples)
    q = np.zeros(n_samples)
    t[0] = 24.0
    cool_cap = 1814.0 * 2.7
    heat_cap = 2787 * 0.9 + 1477 * 0.8 + 261 * 0.8
    for k in range(n_samples - 1):
        # a crude thermostat with random modulation: excites all three parameters
        if t[k] > w["upper"][k] - 3.0:
            q[k] = -cool_cap * rng.uniform(0.2, 1.0)
        elif t[k] < w["lower"][k] + 0.5:
            q[k] = heat_cap * rng.uniform(0.1, 0.6)
        else:
            q[k] = rng.choice([0.0, -0.3 * cool_cap, 0.2 * heat_cap])
        t[k + 1] = (d.a * t[k] + d.b * (w["t_amb"][k] / r_w + q[k]
                                         + w["q_int"][k] * setup.floor_area
                                         + alpha * w["ghi"][k]) + rng.normal(0.0, noise))
    return {"t_zone": t, "t_amb": w["t_amb"], "q_hvac": q, "q_int": w["q_int"],
            "solar": w["ghi"], "area": setup.floor_area}


def run_si(*, n_samples: int = 2016, repeats: int = 21, seed: int = 0,
           model: str = "1r1c") -> dict[str, float | int | str]:
    """SI benchmark: median fit time [ms] on ``n_samples`` and the worst relative θ error.

    ``model='1r1c'``: the paper's one-step fit of θ (:func:`si_dataset`), within 2 %.
    ``model='2state'``: the two-state multi-step fit over N_c = 96 steps with filter-estimated
    mass starts (:func:`si2_dataset`: 0.01 K process and 0.05 K sensor noise), from three
    starts 0.5-2x off, each parameter within 5 % of the truth; also reports the CPU time
    (``si_cpu_p50_ms``: on a shared machine wall time includes waiting for a core).
    """
    from semantic_mpc.choices import ZONE_MODELS, check_choice

    check_choice(model, ZONE_MODELS, name="model")
    if model == "2state":
        return _run_si2(n_samples=n_samples, repeats=repeats, seed=seed)
    from semantic_mpc.control.identification import identify

    truth = np.array(THETA_BESTEST)
    data = si_dataset(n_samples=n_samples, seed=seed)
    area = float(data.pop("area"))
    times, errs = [], []
    starts = [truth * f for f in ([1.5, 0.6, 1.4], [0.7, 1.8, 0.6], [2.0, 2.0, 2.0])]
    for i in range(repeats):
        res = identify(theta0=starts[i % len(starts)], lower=truth * 0.1, upper=truth * 10,
                       **data, area=area, dt=DT)
        if not res.success:
            raise SolverError(f"bench si: identification failed: {res.message}")
        times.append(res.time)
        errs.append(float(np.max(np.abs(np.array(res.theta.as_tuple()) / truth - 1))))
    err = max(errs)
    if err > 0.02:
        raise SolverError(f"bench si: θ recovered only within {err:.3g} (> 0.02)")
    return {"n_samples": n_samples, "si_p50_ms": round(float(np.median(times)) * 1e3, 4),
            "theta_rel_err": err}


#: tolerance of the two-state benchmark: every parameter of θ2 within 5 % of the truth
SI2_TOLERANCE = 0.05


def _run_si2(*, n_samples: int, repeats: int, seed: int) -> dict[str, float | int | str]:
    from semantic_mpc.control.identification import SIData
    from semantic_mpc.control.identification2 import identify2, window_rmse2

    truth = np.array(THETA2_BESTEST)
    d = si2_dataset(n_samples=n_samples, seed=seed)
    f = float(d.pop("q_int_air_fraction"))
    area = float(d.pop("area"))
    for k in ("t_mass", "t_air"):
        d.pop(k)
    data = SIData(**d)
    kw: dict[str, Any] = dict(lower=truth * 0.1, upper=truth * 10.0, data=data, area=area,
                              dt=DT, horizon=N_C, q_int_air_fraction=f)
    starts = [truth * np.array(s) for s in ([1.5, 0.7, 1.4, 2.0, 0.6, 1.5, 0.7],
                                            [0.7, 1.5, 0.7, 0.5, 1.6, 0.6, 1.4],
                                            [1.2] * 7)]
    identify2(theta0=starts[0], **kw)  # warm-up: imports (scipy.signal) and first calls
    times, cpu, errs, nfev = [], [], [], []
    res = None
    for i in range(repeats):
        c0 = _time.process_time()
        res = identify2(theta0=starts[i % len(starts)], **kw)
        cpu.append(_time.process_time() - c0)
        if not res.success:
            raise SolverError(f"bench si --model 2state: identification failed: {res.message}")
        times.append(res.time)
        nfev.append(res.nfev)
        errs.append(float(np.max(np.abs(np.array(res.theta2.as_tuple()) / truth - 1))))
    err = max(errs)
    if err > SI2_TOLERANCE:
        raise SolverError(f"bench si --model 2state: θ2 recovered only within {err:.3g} "
                          f"(> {SI2_TOLERANCE})")
    assert res is not None
    rmse_truth = window_rmse2(truth, data, area=area, dt=DT, horizon=N_C, q_int_air_fraction=f)
    return {"model": "2state", "n_samples": n_samples, "horizon": N_C,
            "si_p50_ms": round(float(np.median(times)) * 1e3, 4),
            "si_cpu_p50_ms": round(float(np.median(cpu)) * 1e3, 4),
            "nfev_p50": int(np.median(nfev)), "theta_rel_err": err,
            "rmse_fit": round(res.rmse, 5), "rmse_truth": round(rmse_truth, 5)}


#: A BESTEST 600-like two-state θ2 (r_a, r_am, r_m [K/W], c_a, c_m [J/K], alpha_a, alpha_m
#: [m2]): the graph's θ2 0 of the lightweight case (integration.envelope.two_state_parameters)
#: with the air node at air + a little furniture.
THETA2_BESTEST = (0.0173, 0.0025, 0.0192, 4.0e5, 1.93e6, 1.9, 7.6)


def si2_dataset(*, n_samples: int = 2016, seed: int = 0, noise: float = 0.01,
                sensor_noise: float = 0.05,
                theta: tuple[float, ...] = THETA2_BESTEST, q_int_air_fraction: float = 0.6
                ) -> dict[str, Any]:
    """Two-state data with known θ2: the same weather and thermostat-like excitation as
    :func:`si_dataset`, process noise ``noise`` [K] per step on the air node and Gaussian
    sensor noise ``sensor_noise`` [K] on the reported air temperature. Also returns the true
    mass temperature (``t_mass``)."""
    from semantic_mpc.control.rc2 import discretise2

    setup = bench_setup()
    w = synthetic_july(n_samples, seed=seed)
    rng = np.random.default_rng(seed + 7)
    ad, gd = discretise2(theta, DT, q_int_air_fraction=q_int_air_fraction)
    x = np.empty((n_samples, 2))
    q = np.zeros(n_samples)
    x[0] = (24.0, 24.5)
    cool_cap = 1814.0 * 2.7
    heat_cap = 2787 * 0.9 + 1477 * 0.8 + 261 * 0.8
    y = np.empty(n_samples)
    for k in range(n_samples):
        y[k] = x[k, 0] + rng.normal(0.0, sensor_noise)
        if k == n_samples - 1:
            break
        if y[k] > w["upper"][k] - 3.0:
            q[k] = -cool_cap * rng.uniform(0.2, 1.0)
        elif y[k] < w["lower"][k] + 0.5:
            q[k] = heat_cap * rng.uniform(0.1, 0.6)
        else:
            q[k] = rng.choice([0.0, -0.3 * cool_cap, 0.2 * heat_cap])
        u = np.array([q[k], w["t_amb"][k], w["q_int"][k] * setup.floor_area, w["ghi"][k]])
        x[k + 1] = ad @ x[k] + gd @ u + np.array([rng.normal(0.0, noise), 0.0])
    return {"t_zone": y, "t_amb": w["t_amb"], "q_hvac": q, "q_int": w["q_int"],
            "solar": w["ghi"], "area": setup.floor_area, "t_mass": x[:, 1],
            "t_air": x[:, 0], "q_int_air_fraction": q_int_air_fraction}


# -- the building MPC: solve time against the number of zones ----------------------------------
#: the zones of ``bench mpc --zones``: "paper" = the bench zone's four actuators (the paper's
#: BESTEST HVAC: cooling coil, heating coil, reheat coil, radiator); "room" = a room's radiator
#: and cooling unit (its cooling coil and radiator)
ZONE_VARIANTS: dict[str, tuple[int, ...]] = {"room": (0, 3), "paper": (0, 1, 2, 3)}
#: the largest log-log slope of p50 against zones that counts as linear growth (1 plus the
#: timing noise of a p50 over 48 solves)
LINEAR_SLOPE_MAX = 1.05


def bench_building(nz: int, *, h: float = 50.0, n_c: int = N_C, variant: str = "paper") -> Any:
    """A row of ``nz`` Case 600-like zones (the bench zone with the actuators of
    ``variant``, :data:`ZONE_VARIANTS`), neighbours coupled by ``h`` [W/K]: the BuildingSetup
    of ``bench mpc --zones``."""
    import dataclasses

    from semantic_mpc.control.building import BuildingSetup, Coupling

    base = bench_setup(n_c=n_c)
    acts = tuple(base.actuators[i] for i in ZONE_VARIANTS[variant])
    zones = tuple(dataclasses.replace(base, zone=f"bench:zone{i}", actuators=acts)
                  for i in range(nz))
    return BuildingSetup(building=f"bench:row{nz}", zones=zones,
                         labels=tuple(f"zone {i}" for i in range(nz)),
                         couplings=tuple(Coupling(a=i, b=i + 1, h=h) for i in range(nz - 1)))


def run_mpc_zones(*, zones: Sequence[int] = (1, 2, 4, 8, 16, 32), n_steps: int = 48,
                  seed: int = 0) -> dict[str, Any]:
    """``bench mpc --zones``: the building LP's warm-started solve time (p50, ms) per zone
    count, over a receding-horizon sequence (each zone's forecasts with its own solar share),
    for rooms with a radiator and a cooling unit ("room") and with the paper's four actuators
    ("paper"), and the growth slope (log-log fit of p50 against zones; 1 = linear).

    Checked at every count: with the couplings set to zero the building's optimum equals the
    sum of its zones' single-zone optima (to 1e-6 relative), i.e. the LP is the zones' LPs
    side by side, and every plan's predicted states follow the coupled model."""
    out: dict[str, Any] = {"n_steps": n_steps, "n_c": N_C, "target_32_zones_p50_ms": 30.0}
    for variant in ZONE_VARIANTS:
        rows = [_zones_row(nz, variant, n_steps=n_steps, seed=seed) for nz in zones]
        z = np.array([r["zones"] for r in rows], dtype=float)
        t = np.array([r["p50_ms"] for r in rows], dtype=float)
        slope = float(np.polyfit(np.log(z), np.log(t), 1)[0]) if len(rows) > 1 else math.nan
        big = [r for r in rows if r["zones"] == 32]
        out[variant] = {"actuators_per_zone": len(ZONE_VARIANTS[variant]), "zones": rows,
                        "loglog_slope": slope,
                        "ok_32": bool(big[0]["p50_ms"] <= 30.0) if big else None,
                        # linear growth = slope 1; 0.05 allows the p50s' timing noise
                        "ok_linear": bool(slope <= LINEAR_SLOPE_MAX) if math.isfinite(slope)
                        else None}
    return out


def _zones_row(nz: int, variant: str, *, n_steps: int, seed: int) -> dict[str, Any]:
    import dataclasses

    from semantic_mpc.control.multizone import building_lp_setup, coupled_rc1

    if nz < 1:
        raise SolverError(f"bench mpc --zones: zone counts must be >= 1, got {nz}")
    b = bench_building(nz, variant=variant)
    setup = b.zones[0]
    insts = make_instances(dataclasses.replace(bench_setup(), actuators=setup.actuators),
                           n_steps=n_steps, seed=seed)
    shares = 1.0 - 0.5 * np.arange(nz) / max(nz - 1, 1)  # sun: 1.0 .. 0.5 per zone
    acts = [z for z in range(nz) for _ in b.zones[z].actuators]
    mpcs = {}
    for label, h in (("coupled", b.coupling_matrix()), ("uncoupled", np.zeros((nz, nz)))):
        lm, g = coupled_rc1([setup.theta0.as_tuple()] * nz, h, setup.dt, acts)
        mpcs[label] = (EconomicMPC(building_lp_setup(b), options=MPCOptions(), model=lm), lm, g)
    singles = [EconomicMPC(setup, options=MPCOptions()) for _ in range(nz)]
    times: list[float] = []
    worst = 0.0
    for s, inst in enumerate(insts):
        d = np.empty((setup.n_c, 3 * nz))
        for z in range(nz):
            d[:, 3 * z] = inst.t_amb
            d[:, 3 * z + 1] = inst.q_int * setup.floor_area
            d[:, 3 * z + 2] = inst.solar * shares[z]
        x0 = inst.t_zone0 + 0.1 * np.arange(nz)
        lo = np.repeat(inst.t_lower[:, None], nz, axis=1)
        hi = np.repeat(inst.t_upper[:, None], nz, axis=1)
        mpc, lm, g = mpcs["coupled"]
        kw: dict[str, Any] = dict(t_zone0=float(x0[0]), t_amb=inst.t_amb, solar=inst.solar,
                                  q_int=inst.q_int,
                  price=inst.price, t_lower=lo, t_upper=hi, x0=x0)
        t0 = _time.perf_counter()
        res = mpc.solve(**kw, w=d @ g.T)
        times.append(_time.perf_counter() - t0)
        if not res.success or res.x_pred is None:
            raise SolverError(f"bench mpc --zones: {nz} zones, solve {s} failed: {res.message}")
        # the plan's states follow the coupled model (the opposing-heat netting keeps the net
        # heat u @ gain, so the check holds after it)
        xs = res.x_pred
        sim = xs[:-1] @ lm.a.T + (res.u * mpc.gain[None, :]) @ lm.b.T + d @ g.T
        worst = max(worst, float(np.abs(sim - xs[1:]).max()))
        if s % 8 == 0:  # the uncoupled identity, every 8th instance
            u_mpc, _, ug = mpcs["uncoupled"]
            ru = u_mpc.solve(**kw, w=d @ ug.T)
            parts = sum(singles[z].solve(t_zone0=float(x0[z]), t_amb=inst.t_amb,
                                         solar=inst.solar * shares[z], q_int=inst.q_int,
                                         price=inst.price, t_lower=inst.t_lower,
                                         t_upper=inst.t_upper).cost for z in range(nz))
            if not ru.success or _rel(ru.cost, parts) > 1e-6:
                raise SolverError(f"bench mpc --zones: {nz} uncoupled zones cost {ru.cost!r}, "
                                  f"the zones alone {parts!r}")
    if worst > 1e-6:
        raise SolverError(f"bench mpc --zones: {nz} zones: the plan leaves the coupled model "
                          f"by {worst:.3g} K")
    h_ = mpcs["coupled"][0]._h
    return {"zones": nz, "p50_ms": round(float(np.median(times)) * 1e3, 4),
            "p95_ms": round(float(np.quantile(times, 0.95)) * 1e3, 4),
            "columns": int(h_.getNumCol()), "rows": int(h_.getNumRow()),
            "max_model_residual_k": worst}
