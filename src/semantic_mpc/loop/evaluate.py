"""Evaluation on cases that were not used for tuning (issue 12, part 6): ``semantic-mpc evaluate``.

The controllers' defaults (back-off quantile, weights, trigger) are chosen on the reproduce
month only (Stuttgart, July 2018, Case 600: the *in-sample* case). :func:`evaluate` runs the same
controllers on a fixed set of *out-of-sample* cases, shipped as experiment files in
``semantic_mpc/experiments/evaluate/`` (``examples/evaluate/``):

- ``denver-jul-600``, ``denver-jul-900``: Denver TMY3, July, the Xcel summer time-of-use tariff
  of the demo; Case 600 (lightweight) and Case 900 (heavyweight);
- ``stuttgart-jan-600``, ``stuttgart-jan-900``: Stuttgart IWEC, January, the 2018 German
  day-ahead prices (negative on 1 January);
- ``denver-jul-600-noisy``: ``denver-jul-600`` with 0.2 K (std) Gaussian noise on the measured
  zone temperature.

Each case is one :func:`~semantic_mpc.loop.orchestrate.run_experiment` (its controllers in
parallel worker processes) in ``OUT/<case>/``. For every case and controller the evaluation
reports the KPIs and, against the baseline :data:`BASELINE`, the cost ratio, the difference in
occupied discomfort and the worst violation, with the acceptance checks of the issue:

- out of sample: occupied discomfort <= baseline + 0.5 K·h, worst violation <= 1 K, cost at
  least 5 % below the baseline's (all five cases are time-of-use or January cases);
- in sample (the reproduce month): occupied discomfort <= baseline + 0.3 K·h, worst violation
  <= 1 K, cost <= the baseline's;
- where the run's KPIs have them: no step with simultaneous heating and cooling, and switches per
  actuator kind per day at most twice the baseline's same kind (`switches_per_day`,
  `simultaneous_steps`: :data:`COMMAND_KPIS`).

A check compares two numbers and is ``True`` or ``False``; a check whose KPI is missing (a
failed run) fails; a check whose KPI the loop does not compute is left out, and the verdict says
which checks were made. Cost ratios are ``(cost - base) / |base|`` (negative: cheaper) and "5 %
below" is ``cost <= base - 0.05 |base|``, so that a negative baseline cost (negative prices on
1 January) keeps its meaning.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import statistics
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from semantic_mpc._toml import load_toml
from semantic_mpc.errors import ConfigError, SemanticMPCError
from semantic_mpc.loop.closed_loop import ProgressCallback
from semantic_mpc.loop.experiment import PRESETS, Experiment, parse_experiment
from semantic_mpc.loop.kpi import KPIs
from semantic_mpc.loop.orchestrate import ExperimentResult, run_experiment

__all__ = [
    "ACCEPTED",
    "BASELINE",
    "CASES",
    "COMMAND_KPIS",
    "CONTROLLERS",
    "CaseResult",
    "EvalCase",
    "EvaluationResult",
    "PLANTS",
    "case_experiment",
    "case_table",
    "check_row",
    "check_shared",
    "controller_kpis",
    "evaluate",
    "evaluated_controllers",
    "kpis_table",
    "summary_table",
]

log = logging.getLogger(__name__)

#: The baseline every ratio and check is taken against: the setback RBC tuned on the
#: evaluated period itself (issue 12, part 1).
BASELINE = "rbc-tuned"
#: The controllers evaluated (those that are presets; the baseline is always run). The
#: every-step identification is compared on the reproduce month (``reproduce``), not here.
CONTROLLERS: tuple[str, ...] = ("mpc", "mpc-1r1c", "mpc-paper", "rbc-setback", "rbc-tuned")
#: The controller whose checks are the case's acceptance verdict.
ACCEPTED = "mpc"
#: ``--plant``: the cases' EnergyPlus plant, or the reference RC plant of the same case, where
#: ``mpc-oracle`` (the MPC on the plant's own model and state) also runs and each controller's
#: share of its saving over the baseline shows the headroom of the case.
PLANTS = ("energyplus", "rc")


@dataclass(frozen=True, kw_only=True)
class EvalCase:
    """One evaluation case: an experiment file and its acceptance criteria."""

    name: str
    #: the experiment file, relative to the shipped experiments' folder
    file: str
    #: True for the month the defaults were tuned on
    in_sample: bool = False
    #: occupied discomfort may exceed the baseline's by at most this [K·h]
    discomfort_margin_kh: float = 0.5
    #: worst violation of the comfort band at most this [K]
    worst_violation_k: float = 1.0
    #: cost at least this share below the baseline's (0: not above it); None: no cost check
    cost_reduction: float | None = 0.05
    #: switches per actuator per day at most this multiple of the baseline's
    switch_factor: float = 2.0
    description: str = ""


#: The case set: the in-sample reproduce month first, then the out-of-sample cases.
CASES: tuple[EvalCase, ...] = (
    EvalCase(name="reproduce", file="reproduce.toml", in_sample=True, discomfort_margin_kh=0.3,
             cost_reduction=0.0,
             description="BESTEST 600, Stuttgart, July 2018 day-ahead prices (in sample)"),
    EvalCase(name="denver-jul-600", file="evaluate/denver-jul-600.toml",
             description="BESTEST 600, Denver, July, time-of-use tariff"),
    EvalCase(name="denver-jul-900", file="evaluate/denver-jul-900.toml",
             description="BESTEST 900, Denver, July, time-of-use tariff"),
    EvalCase(name="stuttgart-jan-600", file="evaluate/stuttgart-jan-600.toml",
             description="BESTEST 600, Stuttgart, January 2018 day-ahead prices"),
    EvalCase(name="stuttgart-jan-900", file="evaluate/stuttgart-jan-900.toml",
             description="BESTEST 900, Stuttgart, January 2018 day-ahead prices"),
    EvalCase(name="denver-jul-600-noisy", file="evaluate/denver-jul-600-noisy.toml",
             description="BESTEST 600, Denver, July, time-of-use tariff, 0.2 K sensor noise"),
)


def _case(name: str) -> EvalCase:
    for c in CASES:
        if c.name == name:
            return c
    raise ConfigError(f"--cases: unknown case {name!r}; expected some of "
                      f"{[c.name for c in CASES]}")


def evaluated_controllers(subset: list[str] | None = None) -> list[str]:
    """The controllers to run: :data:`CONTROLLERS` that are presets (or ``subset``), with the
    baseline always included; ConfigError naming an unknown one."""
    names = list(subset) if subset else [c for c in CONTROLLERS if c in PRESETS]
    for n in names:
        if n not in PRESETS:
            raise ConfigError(f"--controllers: unknown controller {n!r}; expected some of "
                              f"{sorted(PRESETS)}")
    if BASELINE not in names:
        names.append(BASELINE)
    return list(dict.fromkeys(names))


def case_experiment(case: EvalCase, *, shared: Path, days: float | None = None,
                    controllers: list[str] | None = None, plant: str = "energyplus"
                    ) -> Experiment:
    """The case's experiment with the evaluated controllers, shortened to ``days`` (from its
    start) when given; on the RC plant (``plant="rc"``) with ``mpc-oracle`` as well."""
    from semantic_mpc.loop.kpi import ORACLE
    from semantic_mpc.loop.presets import EXAMPLES_DIR

    if plant not in PLANTS:
        raise ConfigError(f"--plant: expected one of {list(PLANTS)}, got {plant!r}")
    path = EXAMPLES_DIR / case.file
    data = dict(load_toml(path, what="experiment file"))
    names = evaluated_controllers(controllers)
    if plant == "rc":
        data["plant"] = {**data.get("plant", {}), "kind": "rc"}
        names = list(dict.fromkeys([ORACLE, *names]))
        data["name"] = f"{data.get('name', case.name)} (RC plant)"
    data["controllers"] = {n: {} for n in names}
    exp = parse_experiment(data, source=str(path), base=path.parent, shared=shared)
    exp = dataclasses.replace(exp, path=path)
    if days is not None:
        if not (isinstance(days, int | float) and math.isfinite(days) and days > 0):
            raise ConfigError(f"--days: expected a positive number of days, got {days!r}")
        end = exp.period.start + pd.Timedelta(days=days)
        if end > exp.period.end:
            raise ConfigError(f"--days: {days} days is longer than case {case.name!r} "
                              f"({exp.period.start.isoformat()} to {exp.period.end.isoformat()})")
        steps = (end - exp.period.start).total_seconds() / exp.period.dt
        if abs(steps - round(steps)) > 1e-9:
            raise ConfigError(f"--days: {days} days is not a whole number of "
                              f"{exp.period.dt:g} s steps")
        exp = dataclasses.replace(exp, period=dataclasses.replace(exp.period, end=end))
    return exp


# ---- KPIs and checks -----------------------------------------------------------------------

#: the KPIs the evaluation reports per controller (JSON name -> KPIs attribute)
_KPI_KEYS = {"cost": "cost_eur", "energy_kwh": "energy_kwh",
             "tdis_occupied_kh": "tdis_occupied_kh", "tdis_kh": "tdis_kh",
             "max_violation_k": "max_violation_k", "si_share": "si_share",
             "si_count": "si_count", "steps": "steps", "fallback_steps": "fallback_steps",
             "solver_failures": "solver_failures", "wall_s": "wall_s"}


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v


#: The command-quality KPIs of ``loop/kpi.py`` (issue 12, part 5), reported and checked where
#: the KPIs have them: switches per actuator kind and day (a dict), their maximum, and the steps
#: with a heating actuator and the cooling coil both on.
COMMAND_KPIS = ("switches_per_day", "switches_per_day_max", "simultaneous_steps")


def controller_kpis(k: KPIs) -> dict[str, Any]:
    """The evaluation's per-controller KPIs (JSON-able; NaN -> None); with an ``rbc-tuned``
    run, its margin search (``tuning``)."""
    d = k.to_dict()
    out = {key: d[attr] for key, attr in _KPI_KEYS.items()}
    out.update({key: d[key] for key in COMMAND_KPIS if key in d})
    if isinstance(d.get("extra"), dict) and "tuning" in d["extra"]:
        out["tuning"] = d["extra"]["tuning"]
    return _finite(out)


def _check(value: float | None, limit: float | None) -> dict[str, Any]:
    ok = (value is not None and limit is not None and math.isfinite(value)
          and math.isfinite(limit) and value <= limit + 1e-12)
    return {"value": value, "limit": limit, "pass": bool(ok)}


def check_row(case: EvalCase, row: dict[str, Any] | None, base: dict[str, Any] | None
              ) -> dict[str, dict[str, Any]]:
    """The acceptance checks of one controller's KPIs ``row`` against the baseline's ``base``
    (both :func:`controller_kpis` dicts; None: the run failed). Each check is
    ``{"value", "limit", "pass"}``; a missing number fails its check."""
    row = row or {}
    base = base or {}

    def num(d: dict[str, Any], key: str) -> float | None:
        v = d.get(key)
        return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None

    checks: dict[str, dict[str, Any]] = {}
    b_tdis = num(base, "tdis_occupied_kh")
    checks["discomfort"] = _check(num(row, "tdis_occupied_kh"),
                                  None if b_tdis is None else b_tdis + case.discomfort_margin_kh)
    checks["worst_violation"] = _check(num(row, "max_violation_k"), case.worst_violation_k)
    if case.cost_reduction is not None:
        b_cost = num(base, "cost")
        checks["cost"] = _check(num(row, "cost"), None if b_cost is None
                                else b_cost - case.cost_reduction * abs(b_cost))
    if "simultaneous_steps" in row:
        checks["simultaneous_heat_cool"] = _check(num(row, "simultaneous_steps"), 0.0)
    mine, theirs = row.get("switches_per_day"), base.get("switches_per_day")
    if isinstance(mine, dict) and mine and isinstance(theirs, dict):
        # per actuator kind against the baseline's same kind (a kind the baseline never
        # switches allows none); the check reports the kind furthest over its limit
        def excess(kind: str) -> float:
            return float(mine[kind] or 0.0) - case.switch_factor * float(theirs.get(kind) or 0.0)

        worst = max(mine, key=excess)
        checks["switches"] = _check(
            None if mine[worst] is None else float(mine[worst]),
            case.switch_factor * float(theirs.get(worst) or 0.0))
        checks["switches"]["actuator"] = worst
    return checks


# ---- results -------------------------------------------------------------------------------


@dataclass(kw_only=True)
class CaseResult:
    """One case's runs, KPIs and checks."""

    case: EvalCase
    status: str
    success: bool
    message: str
    out: Path
    start: str
    end: str
    currency: str
    controllers: dict[str, dict[str, Any]]
    wall_s: float
    #: the controllers that were run; one whose run failed has a row whose checks fail
    expected: list[str] = field(default_factory=list)
    #: each controller's share of ``mpc-oracle``'s saving over the baseline (RC plant only)
    oracle_share: dict[str, float] | None = None
    experiment: ExperimentResult | None = None

    def rows(self) -> list[dict[str, Any]]:
        """One table row per controller: cost ratio and discomfort difference to the baseline,
        worst violation, and the checks (the baseline's own row has none; a controller without
        KPIs has every number None and fails every check)."""
        base = self.controllers.get(BASELINE)
        out = []
        for name in dict.fromkeys([*self.expected, *self.controllers]):
            r = self.controllers.get(name, {})
            row: dict[str, Any] = {
                "case": self.case.name, "sample": "in" if self.case.in_sample else "out",
                "controller": name, "cost": r.get("cost"), "currency": self.currency,
                "tdis_occupied_kh": r.get("tdis_occupied_kh"),
                "max_violation_k": r.get("max_violation_k"),
                "cost_vs_baseline": None, "tdis_occupied_diff_kh": None,
                "checks": {}, "pass": None}
            if self.oracle_share is not None:
                row["oracle_share"] = self.oracle_share.get(name)
            if base is not None and name != BASELINE:
                bc, c = base.get("cost"), r.get("cost")
                if isinstance(bc, int | float) and isinstance(c, int | float) and bc:
                    row["cost_vs_baseline"] = (c - bc) / abs(bc)  # < 0: cheaper, any sign
                bt, t = base.get("tdis_occupied_kh"), r.get("tdis_occupied_kh")
                if isinstance(bt, int | float) and isinstance(t, int | float):
                    row["tdis_occupied_diff_kh"] = t - bt
            if name != BASELINE:
                row["checks"] = check_row(self.case, r, base)
                row["pass"] = all(ch["pass"] for ch in row["checks"].values())
            out.append(row)
        return out

    def to_dict(self) -> dict[str, Any]:
        rows = {r["controller"]: r for r in self.rows()}
        acc = rows.get(ACCEPTED)
        return _finite({
            "sample": "in" if self.case.in_sample else "out",
            "description": self.case.description, "experiment": self.case.file,
            "status": self.status, "success": self.success, "message": self.message,
            "out": str(self.out), "start": self.start, "end": self.end,
            "currency": self.currency, "wall_s": self.wall_s,
            "criteria": {"baseline": BASELINE,
                         "discomfort_margin_kh": self.case.discomfort_margin_kh,
                         "worst_violation_k": self.case.worst_violation_k,
                         "cost_reduction": self.case.cost_reduction,
                         "switch_factor": self.case.switch_factor},
            "controllers": self.controllers,
            "acceptance": None if acc is None else {"controller": ACCEPTED,
                                                    "pass": acc["pass"],
                                                    "checks": acc["checks"]},
            **({} if self.oracle_share is None else {"oracle_share": self.oracle_share}),
        })


@dataclass(kw_only=True)
class EvaluationResult:
    """All cases of an evaluation, the in-sample vs out-of-sample table and the summary."""

    status: str
    success: bool
    message: str
    cases: dict[str, CaseResult]
    out: Path
    wall_s: float
    days: float | None = None
    plant: str = "energyplus"
    json_path: Path | None = None
    markdown_path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        return [r for c in self.cases.values() for r in c.rows()]

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per controller: the in-sample cost ratio and discomfort difference to the baseline,
        the out-of-sample median cost ratio and largest discomfort difference, and how many
        out-of-sample cases pass."""
        out: dict[str, dict[str, Any]] = {}
        rows = [r for r in self.rows() if r["controller"] != BASELINE]
        for name in dict.fromkeys(r["controller"] for r in rows):
            mine = [r for r in rows if r["controller"] == name]
            ins = [r for r in mine if r["sample"] == "in"]
            oos = [r for r in mine if r["sample"] == "out"]
            costs = [r["cost_vs_baseline"] for r in oos if r["cost_vs_baseline"] is not None]
            diffs = [r["tdis_occupied_diff_kh"] for r in oos
                     if r["tdis_occupied_diff_kh"] is not None]
            worst = [r["max_violation_k"] for r in oos if r["max_violation_k"] is not None]
            out[name] = {
                "in_sample_cost_vs_baseline": ins[0]["cost_vs_baseline"] if ins else None,
                "in_sample_tdis_occupied_diff_kh": (ins[0]["tdis_occupied_diff_kh"]
                                                    if ins else None),
                "in_sample_pass": ins[0]["pass"] if ins else None,
                "out_of_sample_median_cost_vs_baseline": (statistics.median(costs)
                                                          if costs else None),
                "out_of_sample_max_tdis_occupied_diff_kh": max(diffs) if diffs else None,
                "out_of_sample_max_violation_k": max(worst) if worst else None,
                "out_of_sample_cases": len(oos),
                "out_of_sample_passed": sum(1 for r in oos if r["pass"]),
            }
        return out

    def to_dict(self) -> dict[str, Any]:
        return _finite({
            "status": self.status, "success": self.success, "message": self.message,
            "baseline": BASELINE, "accepted_controller": ACCEPTED, "days": self.days,
            "plant": self.plant,
            "out": str(self.out), "wall_s": self.wall_s,
            "cases": {n: c.to_dict() for n, c in self.cases.items()},
            "table": self.rows(), "summary": self.summary()})

    def markdown(self) -> str:
        """Each case's KPIs, the per-case checks and the in-sample vs out-of-sample summary
        (Markdown)."""
        return "\n\n".join([kpis_table(self.cases), case_table(self.rows()),
                             summary_table(self.summary())])


def _fmt(v: Any, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return spec.format(v)


def _verdict(row: dict[str, Any]) -> str:
    if row["pass"] is None:
        return "baseline"
    failed = [k for k, c in row["checks"].items() if not c["pass"]]
    return "pass" if not failed else "fail (" + ", ".join(failed) + ")"


#: the command-quality columns of :func:`kpis_table` (shown where a run has the KPI)
_COMMAND_COLUMNS = (("switches_per_day_max", "switches/day (max)", "{:.1f}"),
                    ("simultaneous_steps", "heat+cool steps", "{:d}"))


def kpis_table(cases: dict[str, CaseResult]) -> str:
    """Markdown: each case's KPIs per controller (the command-quality KPIs where the loop
    computes them)."""
    extra = [col for col in _COMMAND_COLUMNS
             if any(col[0] in r for c in cases.values() for r in c.controllers.values())]
    lines = ["| case | controller | cost | energy kWh | occ. discomfort K·h | discomfort K·h | "
             "worst K | SI share | fallback steps | " + "".join(f"{h} | " for _, h, _ in extra)
             + "wall s |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|" + "---:|" * len(extra) + "---:|"]
    for name, c in cases.items():
        if not c.controllers:
            lines.append(f"| {name} | {c.status}: {c.message} |")
        for ctrl, r in c.controllers.items():
            cost = _fmt(r.get("cost"), "{:.2f}")
            cells = [f"{cost} {c.currency}" if cost != "-" else cost,
                     _fmt(r.get("energy_kwh"), "{:.1f}"), _fmt(r.get("tdis_occupied_kh"), "{:.2f}"),
                     _fmt(r.get("tdis_kh"), "{:.2f}"), _fmt(r.get("max_violation_k"), "{:.2f}"),
                     _fmt(r.get("si_share"), "{:.1%}"), _fmt(r.get("fallback_steps"), "{:d}")]
            cells += [_fmt(r.get(key), spec) for key, _, spec in extra]
            cells.append(_fmt(r.get("wall_s"), "{:.1f}"))
            lines.append(f"| {name} | {ctrl} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def case_table(rows: list[dict[str, Any]]) -> str:
    """Markdown: one row per case and controller, the checks' verdict in the last column."""
    oracle = any("oracle_share" in r for r in rows)
    lines = [f"| case | sample | controller | cost | vs {BASELINE} | occ. discomfort K·h | "
             f"Δ vs {BASELINE} K·h | worst K | "
             + ("share of the oracle's saving | " if oracle else "") + "checks |",
             "|---|---|---|---:|---:|---:|---:|---:|" + ("---:|" if oracle else "") + "---|"]
    for r in rows:
        cost = _fmt(r["cost"], "{:.2f}")
        if cost != "-":
            cost += f" {r['currency']}"
        share = f"{_fmt(r.get('oracle_share'), '{:.1%}')} | " if oracle else ""
        lines.append(
            f"| {r['case']} | {r['sample']} | {r['controller']} | {cost} | "
            f"{_fmt(r['cost_vs_baseline'], '{:+.1%}')} | "
            f"{_fmt(r['tdis_occupied_kh'], '{:.2f}')} | "
            f"{_fmt(r['tdis_occupied_diff_kh'], '{:+.2f}')} | "
            f"{_fmt(r['max_violation_k'], '{:.2f}')} | {share}{_verdict(r)} |")
    return "\n".join(lines)


def summary_table(summary: dict[str, dict[str, Any]]) -> str:
    """Markdown: in sample (the reproduce month) vs out of sample, per controller."""
    lines = [f"| controller | in sample: cost vs {BASELINE} | Δ occ. discomfort K·h | checks | "
             "out of sample: median cost vs baseline | max Δ occ. discomfort K·h | "
             "max worst K | cases passed |",
             "|---|---:|---:|---|---:|---:|---:|---:|"]
    for name, s in summary.items():
        ins = "-" if s["in_sample_pass"] is None else ("pass" if s["in_sample_pass"] else "fail")
        lines.append(
            f"| {name} | {_fmt(s['in_sample_cost_vs_baseline'], '{:+.1%}')} | "
            f"{_fmt(s['in_sample_tdis_occupied_diff_kh'], '{:+.2f}')} | {ins} | "
            f"{_fmt(s['out_of_sample_median_cost_vs_baseline'], '{:+.1%}')} | "
            f"{_fmt(s['out_of_sample_max_tdis_occupied_diff_kh'], '{:+.2f}')} | "
            f"{_fmt(s['out_of_sample_max_violation_k'], '{:.2f}')} | "
            f"{s['out_of_sample_passed']}/{s['out_of_sample_cases']} |")
    return "\n".join(lines)


# ---- the evaluation ------------------------------------------------------------------------


def check_shared(shared: str | Path | None) -> Path:
    """The shared data folder, or ConfigError saying what is wrong with ``--shared``."""
    if shared is None:
        raise ConfigError("--shared: give the shared data folder (e.g. ../shared); the "
                          "in-sample month and the Stuttgart cases read its weather and prices")
    p = Path(shared).expanduser().resolve()
    if not p.is_dir():
        raise ConfigError(f"--shared: {p} is not a folder; expected the shared data folder "
                          "(e.g. ../shared)")
    if not (p / "data").is_dir():
        raise ConfigError(f"--shared: {p} has no data/ folder; expected the shared data folder "
                          "(e.g. ../shared)")
    return p


def evaluate(
    shared: str | Path,
    out: str | Path,
    *,
    cases: list[str] | None = None,
    days: float | None = None,
    controllers: list[str] | None = None,
    workers: int | None = None,
    report: bool = False,
    plant: str = "energyplus",
    progress: ProgressCallback | None = None,
) -> EvaluationResult:
    """Run the evaluation cases and write ``evaluation.json`` and ``evaluation.md`` to ``out``.

    Args:
        shared: the shared data folder (``../shared``).
        out: output folder; each case runs in ``out/<case>/``.
        cases: names from :data:`CASES` (default: all, in their order).
        days: shorten every case to this many days from its start (for tests).
        controllers: preset names (default :data:`CONTROLLERS` that exist; the baseline is
            always added).
        workers: parallel processes per case (default: the case file's).
        report: also write each case's HTML report and figures.
        plant: "energyplus" (the cases' plant) or "rc": the same cases on the reference RC
            plant with ``mpc-oracle``, the bound (:data:`PLANTS`).
        progress: ``f(label, steps_done, steps_total)``; the label is ``case/controller``.

    Raises:
        ConfigError: naming a bad ``--shared``, an unknown case or controller, a bad ``days``.
    """
    t0 = _time.perf_counter()
    shared_p = check_shared(shared)
    chosen = [_case(n) for n in dict.fromkeys(cases)] if cases else list(CASES)
    names = evaluated_controllers(controllers)
    exps = [(c, case_experiment(c, shared=shared_p, days=days, controllers=names,
                                plant=plant))
            for c in chosen]  # every file validated before the first run
    out_p = Path(out).resolve()
    out_p.mkdir(parents=True, exist_ok=True)
    results: dict[str, CaseResult] = {}
    for case, exp in exps:
        prog = None
        if progress is not None:
            def prog(ctrl: str, k: int, n: int, _c: str = case.name) -> None:
                progress(f"{_c}/{ctrl}", k, n)
        t_case = _time.perf_counter()
        run_names = [c.name for c in exp.controllers]
        try:
            res = run_experiment(exp, out_p / case.name, workers=workers, progress=prog,
                                 report=report)
        except SemanticMPCError as exc:  # the case fails its checks; the others still run
            log.error("evaluate: case %s: %s", case.name, exc)
            results[case.name] = CaseResult(
                case=case, status="failed", success=False, message=str(exc),
                out=out_p / case.name, start=exp.period.start.isoformat(),
                end=exp.period.end.isoformat(), currency="-", controllers={},
                expected=run_names, wall_s=_time.perf_counter() - t_case)
        else:
            done = {n: r.kpis for n, r in res.runs.items()
                    if r.kpis is not None and r.status == "done"}
            kpis = {n: controller_kpis(k) for n, k in done.items()}
            results[case.name] = CaseResult(
                case=case, status=res.status, success=res.success, message=res.message,
                out=res.out, start=exp.period.start.isoformat(),
                end=exp.period.end.isoformat(), currency=res.currency,
                controllers={n: kpis[n] for n in run_names if n in kpis},
                expected=run_names, wall_s=_time.perf_counter() - t_case, experiment=res,
                oracle_share=_oracle_share(done))
        _write(out_p, results, days=days, wall=_time.perf_counter() - t0,  # as it goes
               plant=plant)
    ok = all(c.success for c in results.values())
    failed = [f"{n}: {c.message}" for n, c in results.items() if not c.success]
    ev = EvaluationResult(status="done" if ok else "failed", success=ok,
                          message="; ".join(failed) if failed else f"{len(results)} cases run",
                          cases=results, out=out_p, days=days, plant=plant,
                          wall_s=_time.perf_counter() - t0)
    ev.json_path, ev.markdown_path = _write(out_p, results, days=days, wall=ev.wall_s, ev=ev)
    return ev


def _oracle_share(kpis: dict[str, KPIs]) -> dict[str, float] | None:
    """Each controller's share of the oracle's saving over :data:`BASELINE`
    (:func:`~semantic_mpc.loop.kpi.oracle_shares`), None without an oracle run."""
    from semantic_mpc.loop.kpi import oracle_shares

    return oracle_shares(kpis, baseline=BASELINE)


def _write(out: Path, results: dict[str, CaseResult], *, days: float | None, wall: float,
           ev: EvaluationResult | None = None, plant: str = "energyplus") -> tuple[Path, Path]:
    if ev is None:
        ok = all(c.success for c in results.values())
        ev = EvaluationResult(status="running", success=ok, message=f"{len(results)} cases so "
                              "far", cases=results, out=out, days=days, wall_s=wall,
                              plant=plant)
    jp, mp = out / "evaluation.json", out / "evaluation.md"
    jp.write_text(json.dumps(ev.to_dict(), indent=2), encoding="utf-8")
    mp.write_text(ev.markdown() + "\n", encoding="utf-8")
    return jp, mp
