"""Key performance indicators of a closed-loop run, with BOPTEST's definitions.

Definitions (``../shared/data/boptest_bestest_air/core_kpi.rst``; one zone, so "per zone"
averages are the zone's own values):

- thermal discomfort ``tdis_kh`` [K·h]: ∫ |s(t)| dt, s the deviation of the zone temperature
  from the comfort band; evaluated on the plant's *true* zone temperature at the end of every
  step (``t_zone``) against the band at that instant, times dt (rectangle rule). ``tdis_occupied_kh``
  counts only instants in occupied hours; ``tdis_occupied_lower_kh`` / ``_upper_kh`` split it
  into the part below the lower and above the upper bound.
- energy ``energy_kwh`` [kWh]: ∫ Σ_i P_i dt of the *purchased* power P = Σ_j |Q_max,j| u_j (held
  over each step); ``energy_kwh_m2`` divides by the floor area.
- operating cost ``cost_eur`` [EUR]: ∫ p(t) P(t) dt with the price over each step.
- peak power ``peak_kw`` [kW]: the largest 15-minute mean of P (BOPTEST's ``max_15``);
  ``peak_kw_m2`` per floor area.
- computational time ratio ``time_ratio`` [-]: mean over steps of the controller's compute time
  divided by the step dt.

Project additions: maximum violation ``max_violation_k`` [K]; command quality: on/off switches
per actuator kind and day ``switches_per_day`` (a switch is the applied share ``u_<kind>``
crossing :data:`SWITCH_THRESHOLD` = 1 % of full power between two steps, either way, so one
on/off cycle is two switches; ``switches_per_day_max`` the largest over the kinds) and
``simultaneous_steps``, the steps in which a heating actuator and the cooling coil are both
above that threshold; SI runs ``si_count`` and their
share ``si_share`` of the steps at which SI may run (after the first N_s); MPC solve time p50 / p95
[ms]; one-step and N_c-ahead prediction RMSE [K] of the controller's model against the
measurement it will see; wall time [s].

The per-step input is a *trace* DataFrame with the columns listed in :data:`TRACE_COLUMNS`
(extra columns are ignored; the prediction and SI columns may be NaN / False for an RBC).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.errors import ValidationError

__all__ = [
    "KPIs",
    "building_kpis",
    "defaults_table",
    "ORACLE",
    "ORACLE_BASELINE",
    "SWITCH_THRESHOLD",
    "TRACE_COLUMNS",
    "compute_kpis",
    "kpi_table",
    "kpis_to_json",
    "oracle_shares",
    "oracle_table",
    "zone_table",
]

#: Columns a trace must have (per step k, index = step start, tz-aware UTC):
#: ``t_zone`` true zone temperature at the end of the step [degC]; ``t_lower``/``t_upper`` the
#: comfort band at that instant [degC]; ``occupied`` (bool) at that instant; ``price``
#: [EUR/kWh] over the step; ``p_el`` purchased power over the step [W].
TRACE_COLUMNS: tuple[str, ...] = ("t_zone", "t_lower", "t_upper", "occupied", "price", "p_el")

#: Optional columns used when present: ``t_meas`` (measured zone temperature at the end of the
#: step), ``pred_1`` (the model's prediction of ``t_meas`` made at the step's start),
#: ``pred_nc`` (prediction made at this step for the end of step k + N_c - 1), ``si`` (bool,
#: SI ran at this step), ``si_eligible`` (bool), ``solve_ms`` (MPC solve time), ``ctrl_ms``
#: (controller compute time per step).
OPTIONAL_COLUMNS: tuple[str, ...] = ("t_meas", "pred_1", "pred_nc", "si", "si_eligible",
                                     "solve_ms", "ctrl_ms", "fallback", "sensor_fault", "stale",
                                     "solver_failed", "si_failed", "u_cooling_coil",
                                     "u_heating_coil", "u_reheat_coil", "u_radiator")

#: share of full power above which an actuator counts as on (switches, simultaneous steps)
SWITCH_THRESHOLD = 0.01
#: actuator kinds that heat (the cooling coil cools)
_HEATING_KINDS = ("heating_coil", "reheat_coil", "radiator")


@dataclass(frozen=True, kw_only=True)
class KPIs:
    """The KPIs of one controller's run (units in the names; see the module docstring)."""

    steps: int
    dt: float  # s
    cost_eur: float
    energy_kwh: float
    energy_kwh_m2: float
    peak_kw: float
    peak_kw_m2: float
    tdis_kh: float
    tdis_occupied_kh: float
    max_violation_k: float
    si_count: int
    si_share: float
    si_eligible_steps: int
    mpc_solve_p50_ms: float
    mpc_solve_p95_ms: float
    rmse_1step_k: float
    rmse_nc_k: float
    time_ratio: float
    wall_s: float
    fallback_steps: int = 0
    solver_failures: int = 0
    stale_steps: int = 0
    si_failures: int = 0
    sensor_fault_steps: int = 0
    tdis_occupied_lower_kh: float = 0.0
    tdis_occupied_upper_kh: float = 0.0
    switches_per_day: dict[str, float] = field(default_factory=dict)
    switches_per_day_max: float = math.nan
    simultaneous_steps: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict; NaN becomes ``None`` so that the JSON is standard."""
        return {k: _clean(v) for k, v in asdict(self).items()}


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, np.generic):
        return _clean(v.item())
    return v


def _rmse(err: np.ndarray) -> float:
    err = err[np.isfinite(err)]
    return float(np.sqrt(np.mean(err * err))) if err.size else math.nan


def compute_kpis(
    trace: pd.DataFrame,
    *,
    dt: float,
    floor_area: float,
    n_c: int = 1,
    wall_s: float = math.nan,
) -> KPIs:
    """Compute the KPIs of one run from its per-step ``trace``.

    Args:
        trace: one row per step (see :data:`TRACE_COLUMNS` and :data:`OPTIONAL_COLUMNS`).
        dt: step [s].
        floor_area: zone floor area [m2] for the per-area KPIs.
        n_c: prediction horizon [steps]; ``pred_nc`` at step k is compared with ``t_meas`` at
            step k + n_c - 1 (the end of the horizon's last step).
        wall_s: wall time of the run [s].

    Raises:
        ValidationError: naming a missing column or a bad argument.
    """
    if not (isinstance(dt, int | float) and dt > 0 and math.isfinite(dt)):
        raise ValidationError(f"dt: expected a positive number of seconds, got {dt!r}")
    if not (isinstance(floor_area, int | float) and floor_area > 0):
        raise ValidationError(f"floor_area: expected a positive area in m2, got {floor_area!r}")
    if n_c < 1:
        raise ValidationError(f"n_c: expected at least 1 step, got {n_c!r}")
    missing = [c for c in TRACE_COLUMNS if c not in trace.columns]
    if missing:
        raise ValidationError(f"trace: missing column {missing[0]!r}; expected columns "
                              f"{list(TRACE_COLUMNS)}")
    n = len(trace)
    hours = dt / 3600.0
    t = trace["t_zone"].to_numpy(float)
    lo = trace["t_lower"].to_numpy(float)
    hi = trace["t_upper"].to_numpy(float)
    occ = trace["occupied"].to_numpy(bool)
    below = np.maximum(lo - t, 0.0)
    below = np.where(np.isfinite(below), below, 0.0)
    above = np.maximum(t - hi, 0.0)
    above = np.where(np.isfinite(above), above, 0.0)
    viol = np.maximum(below, above)
    p_el = trace["p_el"].to_numpy(float)
    price = trace["price"].to_numpy(float)
    e_kwh = p_el * dt / 3.6e6
    energy = float(np.sum(e_kwh))
    cost = float(np.sum(price * e_kwh))
    # BOPTEST max_15: mean over 15-minute intervals (aligned on the clock), then the max.
    if n:
        p15 = pd.Series(p_el, index=pd.DatetimeIndex(trace.index)).resample("15min").mean()
        peak_kw = float(p15.max()) / 1000.0
    else:
        peak_kw = 0.0

    def col(name: str, default: Any) -> np.ndarray:
        if name in trace.columns:
            return trace[name].to_numpy()
        return np.full(n, default)

    si = col("si", False).astype(bool)
    eligible = col("si_eligible", False).astype(bool)
    solve = col("solve_ms", math.nan).astype(float)
    solve = solve[np.isfinite(solve)]
    ctrl = col("ctrl_ms", math.nan).astype(float)
    t_meas = col("t_meas", math.nan).astype(float)
    if "t_meas" not in trace.columns:
        t_meas = t
    pred_1 = col("pred_1", math.nan).astype(float)
    pred_nc = col("pred_nc", math.nan).astype(float)
    rmse_1 = _rmse(pred_1 - t_meas)
    if n >= n_c:
        rmse_nc = _rmse(pred_nc[: n - n_c + 1] - t_meas[n_c - 1:])
    else:
        rmse_nc = math.nan
    switches, simultaneous = _switching(trace, n=n, dt=dt)
    n_elig = int(eligible.sum())
    si_count = int(si.sum())
    ctrl_f = ctrl[np.isfinite(ctrl)]
    return KPIs(
        steps=n,
        dt=float(dt),
        cost_eur=cost,
        energy_kwh=energy,
        energy_kwh_m2=energy / floor_area,
        peak_kw=peak_kw,
        peak_kw_m2=peak_kw / floor_area,
        tdis_kh=float(np.sum(viol) * hours),
        tdis_occupied_kh=float(np.sum(viol[occ]) * hours),
        tdis_occupied_lower_kh=float(np.sum(below[occ]) * hours),
        tdis_occupied_upper_kh=float(np.sum(above[occ]) * hours),
        max_violation_k=float(np.max(viol)) if n else 0.0,
        si_count=si_count,
        si_share=(si_count / n_elig) if n_elig else 0.0,
        si_eligible_steps=n_elig,
        mpc_solve_p50_ms=float(np.percentile(solve, 50)) if solve.size else math.nan,
        mpc_solve_p95_ms=float(np.percentile(solve, 95)) if solve.size else math.nan,
        rmse_1step_k=rmse_1,
        rmse_nc_k=rmse_nc,
        time_ratio=float(np.mean(ctrl_f) / 1000.0 / dt) if ctrl_f.size else math.nan,
        wall_s=float(wall_s),
        fallback_steps=int(col("fallback", False).astype(bool).sum()),
        solver_failures=int(col("solver_failed", False).astype(bool).sum()),
        stale_steps=int(col("stale", False).astype(bool).sum()),
        si_failures=int(col("si_failed", False).astype(bool).sum()),
        sensor_fault_steps=int(col("sensor_fault", False).astype(bool).sum()),
        switches_per_day=switches,
        switches_per_day_max=max(switches.values()) if switches else math.nan,
        simultaneous_steps=simultaneous,
    )


def building_kpis(zones: dict[str, KPIs], *, trace: pd.DataFrame, dt: float,
                  floor_area: float, wall_s: float = math.nan) -> KPIs:
    """The building's totals of a multi-zone run from its zones' KPIs.

    Sums over the zones: cost, energy, thermal discomfort (all, occupied, below, above), SI
    runs and eligible steps, fallback / stale / SI-failure / simultaneous steps (zone-steps);
    the worst zone's ``max_violation_k`` and ``switches_per_day_max``. From the building's own
    ``trace`` (summed purchased power ``p_el`` [W], ``price``, the controller's ``solve_ms`` /
    ``ctrl_ms`` per step): the 15-minute peak of the summed power (not the sum of the zones'
    peaks), solve-time percentiles, the time ratio and ``solver_failures`` (steps at which the
    controller failed in some zone: one LP fails for all zones at once). ``energy_kwh_m2`` and
    ``peak_kw_m2`` divide by the zones' total ``floor_area`` [m2]; the prediction RMSEs are
    the root mean square of the zones' (every zone has one error per step).
    """
    if not zones:
        raise ValidationError("zones: expected the KPIs of at least one zone")
    ks = list(zones.values())
    base = compute_kpis(trace, dt=dt, floor_area=floor_area, wall_s=wall_s)

    def total(key: str) -> Any:
        return sum(getattr(k, key) for k in ks)

    def rms(key: str) -> float:
        v = np.array([getattr(k, key) for k in ks], dtype=float)
        v = v[np.isfinite(v)]
        return float(np.sqrt(np.mean(v * v))) if v.size else math.nan

    n_elig = int(total("si_eligible_steps"))
    si_count = int(total("si_count"))
    sw = [k.switches_per_day_max for k in ks if math.isfinite(k.switches_per_day_max)]
    energy = float(total("energy_kwh"))
    return dataclasses.replace(
        base, cost_eur=float(total("cost_eur")), energy_kwh=energy,
        energy_kwh_m2=energy / floor_area, tdis_kh=float(total("tdis_kh")),
        tdis_occupied_kh=float(total("tdis_occupied_kh")),
        tdis_occupied_lower_kh=float(total("tdis_occupied_lower_kh")),
        tdis_occupied_upper_kh=float(total("tdis_occupied_upper_kh")),
        max_violation_k=max(k.max_violation_k for k in ks), si_count=si_count,
        si_eligible_steps=n_elig, si_share=(si_count / n_elig) if n_elig else 0.0,
        rmse_1step_k=rms("rmse_1step_k"), rmse_nc_k=rms("rmse_nc_k"),
        fallback_steps=int(total("fallback_steps")),
        solver_failures=base.solver_failures, stale_steps=int(total("stale_steps")),
        si_failures=int(total("si_failures")),
        sensor_fault_steps=int(total("sensor_fault_steps")), switches_per_day={},
        switches_per_day_max=max(sw) if sw else math.nan,
        simultaneous_steps=int(total("simultaneous_steps")),
        extra={"zones": len(ks)})


def _switching(trace: pd.DataFrame, *, n: int, dt: float) -> tuple[dict[str, float], int]:
    """(switches per day by actuator kind, steps with heating and cooling both on) from the
    trace's ``u_<kind>`` columns (kinds without a finite value are left out)."""
    from semantic_mpc.control.setup import ACTUATOR_KINDS

    days = n * dt / 86400.0
    on: dict[str, np.ndarray] = {}
    for kind in ACTUATOR_KINDS:
        name = f"u_{kind}"
        if name not in trace.columns:
            continue
        x = trace[name].to_numpy(float)
        if not np.isfinite(x).any():
            continue
        on[kind] = np.where(np.isfinite(x), x, 0.0) > SWITCH_THRESHOLD
    switches = {kind: (int(np.count_nonzero(b[1:] != b[:-1])) / days if days else 0.0)
                for kind, b in on.items()}
    heat = np.zeros(n, dtype=bool)
    for kind in _HEATING_KINDS:
        if kind in on:
            heat |= on[kind]
    cool = on.get("cooling_coil", np.zeros(n, dtype=bool))
    return switches, int(np.count_nonzero(heat & cool))


#: the cost column's header says the tariff's currency (kpi_table(currency=...))
#: (key, header, format) of the Markdown table's columns.
_TABLE = (
    ("cost_eur", "cost EUR", "{:.2f}"),
    ("energy_kwh", "energy kWh", "{:.1f}"),
    ("energy_kwh_m2", "kWh/m²", "{:.2f}"),
    ("peak_kw", "peak kW", "{:.2f}"),
    ("tdis_kh", "tdis K·h", "{:.2f}"),
    ("tdis_occupied_kh", "tdis occ. K·h", "{:.2f}"),
    ("max_violation_k", "max viol. K", "{:.2f}"),
    ("si_count", "SI runs", "{:d}"),
    ("si_share", "SI share", "{:.1%}"),
    ("mpc_solve_p50_ms", "solve p50 ms", "{:.2f}"),
    ("mpc_solve_p95_ms", "solve p95 ms", "{:.2f}"),
    ("rmse_1step_k", "RMSE 1-step K", "{:.3f}"),
    ("rmse_nc_k", "RMSE N_c K", "{:.3f}"),
    ("time_ratio", "time ratio", "{:.2e}"),
    ("switches_per_day_max", "switches/day (max)", "{:.1f}"),
    ("simultaneous_steps", "heat+cool steps", "{:d}"),
    ("fallback_steps", "fallback steps", "{:d}"),
    ("solver_failures", "solver failures", "{:d}"),
    ("wall_s", "wall s", "{:.1f}"),
)


def kpi_table(kpis: dict[str, KPIs], *, currency: str = "EUR") -> str:
    """A Markdown table, one row per controller (``-`` where a KPI does not apply); costs in
    ``currency`` (the tariff's)."""
    head = "| controller | " + " | ".join(h.replace("EUR", currency) for _, h, _ in _TABLE) + " |"
    sep = "|---|" + "---:|" * len(_TABLE)
    rows = [head, sep]
    for name, k in kpis.items():
        d = asdict(k)
        cells = []
        for key, _, fmt in _TABLE:
            v = d[key]
            if v is None or (isinstance(v, float) and not math.isfinite(v)):
                cells.append("-")
            else:
                cells.append(fmt.format(v))
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


#: the baseline of a building's per-zone comparison (issue 15: the multi-zone set-back RBC)
ZONE_BASELINE = "rbc-setback"
_ZONE_COLS = (("cost_eur", "cost EUR", "{:.2f}"), ("energy_kwh", "energy kWh", "{:.1f}"),
              ("tdis_kh", "tdis K·h", "{:.2f}"), ("tdis_occupied_kh", "tdis occ. K·h", "{:.2f}"),
              ("max_violation_k", "max viol. K", "{:.2f}"), ("si_count", "SI runs", "{:d}"),
              ("rmse_1step_k", "RMSE 1-step K", "{:.3f}"))


def zone_table(zones: dict[str, dict[str, KPIs]], totals: dict[str, KPIs], *,
               baseline: str = ZONE_BASELINE, currency: str = "EUR") -> str:
    """A Markdown table of a building run: per zone (in the building's order) and for the
    building's total, one row per controller, with its cost saving against ``baseline`` in
    the same zone (``-`` without the baseline or where it costs nothing)."""
    labels: list[str] = []
    for zk in zones.values():
        labels += [lab for lab in zk if lab not in labels]
    head = ("| zone | controller | " + " | ".join(h.replace("EUR", currency)
                                                  for _, h, _ in _ZONE_COLS)
            + f" | saving vs {baseline} |")
    rows = [head, "|---|---|" + "---:|" * (len(_ZONE_COLS) + 1)]

    def row(zone: str, name: str, k: KPIs, base: KPIs | None) -> str:
        d = asdict(k)
        cells = ["-" if d[key] is None or (isinstance(d[key], float)
                                             and not math.isfinite(d[key]))
                 else fmt.format(d[key]) for key, _, fmt in _ZONE_COLS]
        saving = ("-" if base is None or not base.cost_eur or name == baseline
                  else f"{1.0 - k.cost_eur / base.cost_eur:.1%}")
        return f"| {zone} | {name} | " + " | ".join(cells) + f" | {saving} |"

    for lab in labels:
        base = zones.get(baseline, {}).get(lab)
        rows += [row(lab, name, zk[lab], base) for name, zk in zones.items() if lab in zk]
    base_t = totals.get(baseline)
    rows += [row("**building**", name, totals[name], base_t) for name in zones
             if name in totals]
    return "\n".join(rows)


def defaults_table(defaults: list[dict[str, Any]]) -> str:
    """A Markdown table of the values a plant generator assumed (one row each; the columns
    are the entries' keys, e.g. what / where / value / why)."""
    if not defaults:
        return ""
    keys: list[str] = []
    for d in defaults:
        keys += [k for k in d if k not in keys]
    rows = [f"assumed by the plant generator ({len(defaults)} values):", "",
            "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for d in defaults:
        rows.append("| " + " | ".join(str(d.get(k, "")).replace("|", "/") for k in keys)
                    + " |")
    return "\n".join(rows)


#: the baseline the oracle's saving is measured against (issue 12: the tuned thermostat)
ORACLE_BASELINE = "rbc-tuned"
#: the preset of the bound (the MPC on the plant's own model and state)
ORACLE = "mpc-oracle"


def oracle_shares(kpis: dict[str, KPIs], *, baseline: str = ORACLE_BASELINE,
                  oracle: str = ORACLE) -> dict[str, float] | None:
    """Each controller's share of the oracle's saving over the baseline:
    ``(cost_baseline - cost_c) / (cost_baseline - cost_oracle)`` (1 = the bound, 0 = no better
    than the baseline, < 0 = dearer than it; NaN when the oracle saves nothing). None when
    the run has no oracle or no baseline."""
    if baseline not in kpis or oracle not in kpis:
        return None
    base = kpis[baseline].cost_eur
    saving = base - kpis[oracle].cost_eur
    return {name: ((base - k.cost_eur) / saving if saving > 0 else math.nan)
            for name, k in kpis.items()}


def oracle_table(kpis: dict[str, KPIs], *, baseline: str = ORACLE_BASELINE,
                 oracle: str = ORACLE, currency: str = "EUR") -> str:
    """A Markdown table of :func:`oracle_shares` (cost, occupied discomfort, share), or "" when
    the run has no oracle or no baseline."""
    shares = oracle_shares(kpis, baseline=baseline, oracle=oracle)
    if shares is None:
        return ""
    rows = [f"| controller | cost {currency} | tdis occ. K·h | share of {oracle}'s saving over "
            f"{baseline} |", "|---|---:|---:|---:|"]
    for name, k in kpis.items():
        s = shares[name]
        rows.append(f"| {name} | {k.cost_eur:.2f} | {k.tdis_occupied_kh:.2f} | "
                    f"{'-' if not math.isfinite(s) else f'{s:.1%}'} |")
    return "\n".join(rows)


def kpis_to_json(kpis: dict[str, KPIs], **extra: Any) -> str:
    """JSON text of ``{"controllers": {name: kpis}, **extra}``."""
    return json.dumps({"controllers": {n: k.to_dict() for n, k in kpis.items()},
                       **{k: _clean(v) for k, v in extra.items()}}, indent=2)
