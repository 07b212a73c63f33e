"""``semantic-mpc evaluate``: the case set, the JSON document, and checks that agree with the
numbers they judge (issue 12, part 6)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from semantic_mpc.errors import ConfigError
from semantic_mpc.loop.evaluate import (
    BASELINE,
    CASES,
    CaseResult,
    EvalCase,
    case_experiment,
    check_row,
    check_shared,
    evaluated_controllers,
)


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "semantic_mpc.cli", *args],
                          capture_output=True, text=True, timeout=600)


def _expected_checks(case: dict, row: dict, base: dict) -> dict[str, bool]:
    """The acceptance checks recomputed from the KPIs in the JSON."""
    crit = case["criteria"]
    out = {"discomfort": row["tdis_occupied_kh"] <= base["tdis_occupied_kh"]
           + crit["discomfort_margin_kh"] + 1e-12,
           "worst_violation": row["max_violation_k"] <= crit["worst_violation_k"] + 1e-12}
    if crit["cost_reduction"] is not None:
        out["cost"] = row["cost"] <= base["cost"] - crit["cost_reduction"] * abs(base["cost"]) \
            + 1e-12
    return out


@pytest.mark.shared
@pytest.mark.slow
def test_evaluate_json_and_the_checks_agree_with_the_numbers(shared: Path, tmp_path: Path):
    """Case 900 (heavyweight, the 600 spec on its zone), one day, mpc against the baseline."""
    r = _cli("evaluate", "--shared", str(shared), "--out", str(tmp_path / "ev"),
             "--cases", "denver-jul-900", "--days", "1", "--controllers", "mpc", "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(r.stdout)
    assert doc["baseline"] == BASELINE and doc["days"] == 1
    assert set(doc["cases"]) == {"denver-jul-900"}
    case = doc["cases"]["denver-jul-900"]
    assert case["sample"] == "out" and case["currency"] == "USD"
    assert case["start"] == "2018-07-01T06:00:00+00:00"
    assert case["end"] == "2018-07-02T06:00:00+00:00"
    assert set(case["controllers"]) == {"mpc", BASELINE}
    for k in case["controllers"].values():
        assert k["steps"] == 288
        for key in ("cost", "energy_kwh", "tdis_occupied_kh", "max_violation_k", "si_share"):
            assert isinstance(k[key], int | float) and math.isfinite(k[key]), key
        assert k["energy_kwh"] > 0
    mpc, base = case["controllers"]["mpc"], case["controllers"][BASELINE]
    # the table's rows: the numbers and the verdict follow from the KPIs
    rows = {r["controller"]: r for r in doc["table"]}
    assert set(rows) == {"mpc", BASELINE}
    row = rows["mpc"]
    assert row["cost_vs_baseline"] == pytest.approx((mpc["cost"] - base["cost"])
                                                    / abs(base["cost"]))
    assert row["tdis_occupied_diff_kh"] == pytest.approx(mpc["tdis_occupied_kh"]
                                                         - base["tdis_occupied_kh"])
    want = _expected_checks(case, mpc, base)
    got = {n: c["pass"] for n, c in row["checks"].items()}
    assert {n: got[n] for n in want} == want
    assert row["pass"] == all(got.values())
    assert case["acceptance"] == {"controller": "mpc", "pass": row["pass"],
                                  "checks": row["checks"]}
    assert rows[BASELINE]["pass"] is None and rows[BASELINE]["checks"] == {}
    s = doc["summary"]["mpc"]
    assert s["out_of_sample_cases"] == 1
    assert s["out_of_sample_passed"] == int(row["pass"])
    assert s["out_of_sample_median_cost_vs_baseline"] == pytest.approx(row["cost_vs_baseline"])
    assert s["in_sample_cost_vs_baseline"] is None  # reproduce was not run
    # the files beside the runs
    out = tmp_path / "ev"
    assert json.loads((out / "evaluation.json").read_text())["table"] == doc["table"]
    md = (out / "evaluation.md").read_text()
    assert "| denver-jul-900 | out | mpc |" in md and "| denver-jul-900 | mpc | " in md
    assert (out / "denver-jul-900" / "kpis.json").is_file()


def test_evaluate_without_a_usable_shared_folder_is_a_clear_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    from semantic_mpc.cli import main

    with pytest.raises(SystemExit) as exc:  # argparse: a required argument
        main(["evaluate", "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and "--shared" in capsys.readouterr().err
    assert main(["evaluate", "--shared", str(tmp_path), "--out", str(tmp_path / "o")]) == 1
    assert capsys.readouterr().err.strip() == (
        f"semantic-mpc: error: --shared: {tmp_path.resolve()} has no data/ folder; expected "
        "the shared data folder (e.g. ../shared)")
    with pytest.raises(ConfigError, match="is not a folder"):
        check_shared(tmp_path / "missing")
    assert not (tmp_path / "o").exists()  # nothing run


@pytest.mark.shared
def test_unknown_case_controller_and_days_are_named(shared: Path, tmp_path: Path):
    from semantic_mpc.loop.evaluate import evaluate

    with pytest.raises(ConfigError, match=r"--cases: unknown case 'boston'"):
        evaluate(shared, tmp_path, cases=["boston"])
    with pytest.raises(ConfigError, match=r"--controllers: unknown controller 'mpc-x'"):
        evaluate(shared, tmp_path, controllers=["mpc-x"])
    case = next(c for c in CASES if c.name == "stuttgart-jan-600")
    with pytest.raises(ConfigError, match=r"--days: 40 days is longer than case"):
        case_experiment(case, shared=shared, days=40)
    with pytest.raises(ConfigError, match=r"--days: expected a positive number"):
        case_experiment(case, shared=shared, days=0)


@pytest.mark.shared
def test_the_case_files_parse_with_the_evaluated_controllers(shared: Path):
    """Every shipped case: its period, plant case, noise and the controller set."""
    names = evaluated_controllers()
    assert BASELINE in names and "mpc" in names
    seen = {}
    for case in CASES:
        exp = case_experiment(case, shared=shared)
        assert [c.name for c in exp.controllers] == names
        seen[case.name] = exp
    assert [c.name for c in CASES if c.in_sample] == ["reproduce"]
    jan = seen["stuttgart-jan-900"]
    assert jan.plant.options["case"] == "900" and jan.building.zone == "BESTEST_case900"
    assert jan.period.start.isoformat() == "2017-12-31T23:00:00+00:00"  # 1 Jan, Berlin
    assert jan.period.steps == 31 * 288
    assert seen["denver-jul-900"].plant.options["case"] == "900"
    assert seen["denver-jul-600-noisy"].sensor_noise == pytest.approx(0.2)
    assert seen["denver-jul-600"].sensor_noise == 0.0
    short = case_experiment(CASES[1], shared=shared, days=1.5)
    assert short.period.steps == 432
    # --plant rc: the same case on the reference RC plant, with the oracle first
    rc = case_experiment(CASES[4], shared=shared, plant="rc")
    assert rc.plant.kind == "rc" and rc.plant.options["case"] == "900"
    assert [c.name for c in rc.controllers] == ["mpc-oracle", *names]
    assert rc.period == jan.period and rc.forecasts == jan.forecasts
    with pytest.raises(ConfigError, match=r"--plant: expected one of \['energyplus', 'rc'\]"):
        case_experiment(CASES[4], shared=shared, plant="fmu")


def _case(**kw: object) -> EvalCase:
    return EvalCase(**{"name": "c", "file": "x.toml", **kw})  # type: ignore[arg-type]


def test_checks_can_fail_and_pass_on_their_limits():
    base = {"cost": 10.0, "tdis_occupied_kh": 0.2, "max_violation_k": 0.1}
    good = {"cost": 9.5, "tdis_occupied_kh": 0.7, "max_violation_k": 1.0}
    c = check_row(_case(), good, base)
    assert {k: v["pass"] for k, v in c.items()} == {"discomfort": True, "worst_violation": True,
                                                    "cost": True}
    assert c["cost"]["limit"] == pytest.approx(9.5)
    bad = {"cost": 9.51, "tdis_occupied_kh": 0.71, "max_violation_k": 1.01}
    assert not any(v["pass"] for v in check_row(_case(), bad, base).values())
    # a negative baseline cost (negative prices): 5 % below still means cheaper
    neg = check_row(_case(), {**good, "cost": -10.4}, {**base, "cost": -10.0})["cost"]
    assert neg["limit"] == pytest.approx(-10.5) and neg["pass"] is False
    # no cost check where the case has none; a failed run (no KPIs) fails every check
    assert "cost" not in check_row(_case(cost_reduction=None), good, base)
    assert not any(v["pass"] for v in check_row(_case(), None, base).values())
    # command-quality KPIs, where the loop computes them: per actuator kind against the
    # baseline's same kind (one the baseline never switches allows none)
    extra = check_row(_case(), {**good, "simultaneous_steps": 3,
                                "switches_per_day": {"cooling_coil": 4.0, "radiator": 9.0}},
                      {**base, "switches_per_day": {"cooling_coil": 2.0, "radiator": 4.0}})
    assert extra["simultaneous_heat_cool"] == {"value": 3.0, "limit": 0.0, "pass": False}
    assert extra["switches"] == {"value": 9.0, "limit": 8.0, "pass": False,
                                 "actuator": "radiator"}
    ok = check_row(_case(), {**good, "simultaneous_steps": 0,
                             "switches_per_day": {"cooling_coil": 4.0, "reheat_coil": 0.0}},
                   {**base, "switches_per_day": {"cooling_coil": 2.0}})
    assert ok["simultaneous_heat_cool"]["pass"] and ok["switches"]["pass"]
    new = check_row(_case(), {**good, "switches_per_day": {"reheat_coil": 1.0}},
                    {**base, "switches_per_day": {"cooling_coil": 2.0}})["switches"]
    assert new == {"value": 1.0, "limit": 0.0, "pass": False, "actuator": "reheat_coil"}


def test_rows_and_summary_follow_the_kpis(tmp_path: Path):
    from semantic_mpc.loop.evaluate import EvaluationResult

    def result(case: EvalCase, mpc_cost: float) -> CaseResult:
        return CaseResult(
            case=case, status="done", success=True, message="", out=tmp_path, start="s",
            end="e", currency="EUR", wall_s=1.0,
            controllers={"mpc": {"cost": mpc_cost, "tdis_occupied_kh": 0.4,
                                 "max_violation_k": 0.5},
                         BASELINE: {"cost": 10.0, "tdis_occupied_kh": 0.1,
                                    "max_violation_k": 0.2}})

    ev = EvaluationResult(status="done", success=True, message="", out=tmp_path, wall_s=1.0,
                          cases={"in": result(CASES[0], 10.5),
                                 "a": result(_case(name="a"), 9.0),
                                 "b": result(_case(name="b"), 9.8),
                                 "c": result(_case(name="c"), 8.0)})
    s = ev.summary()["mpc"]
    assert s["in_sample_cost_vs_baseline"] == pytest.approx(0.05)
    assert s["in_sample_pass"] is False  # costlier than the baseline in sample
    assert s["out_of_sample_median_cost_vs_baseline"] == pytest.approx(-0.1)
    assert (s["out_of_sample_passed"], s["out_of_sample_cases"]) == (2, 3)  # b: only 2 %
    md = ev.markdown()
    assert "| b | out | mpc | 9.80 EUR | -2.0% | 0.40 | +0.30 | 0.50 | fail (cost) |" in md
    assert "| mpc | +5.0% | +0.30 | fail | -10.0% | +0.30 | 0.50 | 2/3 |" in md
    json.dumps(ev.to_dict())  # JSON-able


def test_a_failed_run_has_a_row_whose_checks_fail(tmp_path: Path):
    from semantic_mpc.loop.evaluate import EvaluationResult

    c = CaseResult(case=CASES[1], status="failed", success=False, message="mpc: step 3: boom",
                   out=tmp_path, start="s", end="e", currency="USD", wall_s=1.0,
                   expected=["mpc", BASELINE],
                   controllers={BASELINE: {"cost": 10.0, "tdis_occupied_kh": 0.0,
                                           "max_violation_k": 0.0}})
    row = {r["controller"]: r for r in c.rows()}["mpc"]
    assert row["pass"] is False and row["cost"] is None
    assert set(row["checks"]) == {"discomfort", "worst_violation", "cost"}
    assert not any(ch["pass"] for ch in row["checks"].values())
    assert c.to_dict()["acceptance"]["pass"] is False
    ev = EvaluationResult(status="failed", success=False, message="", out=tmp_path,
                          wall_s=1.0, cases={c.case.name: c})
    assert ev.summary()["mpc"]["out_of_sample_passed"] == 0
    assert "| denver-jul-600 | out | mpc | - | - | - | - | - | fail (discomfort, " \
           "worst_violation, cost) |" in ev.markdown()
