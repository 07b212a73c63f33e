"""``semantic-mpc run --json`` prints exactly the documented keys; errors are one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from semantic_mpc.loop.presets import EXAMPLES_DIR

pytestmark = [pytest.mark.shared, pytest.mark.slow]

TOML = """
name = "cli"
workers = 2
[building]
generate = {{ case = "600", site = "stuttgart" }}
spec = "{spec}"
zone = "BESTEST_case600"
[period]
start = "2018-07-02T00:00:00Z"
end = "2018-07-03T00:00:00Z"
[plant]
kind = "rc"
weather = "{shared}/data/weather/DEU_Stuttgart.107380_IWEC.epw"
site = "stuttgart"
[forecasts]
weather = "{shared}/data/weather/DEU_Stuttgart.107380_IWEC.epw"
price = "{shared}/data/prices/de_dayahead_2018_hourly.csv"
[controllers.mpc]
[controllers.rbc-setback]
[controllers.rbc-paper]
"""

KEYS = {"cost_eur", "energy_kwh", "tdis_kh", "tdis_occupied_kh", "max_violation_k", "si_count",
        "si_share", "steps", "mpc_solve_p50_ms", "rmse_1step_k", "wall_s"}


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "semantic_mpc.cli", *args],
                          capture_output=True, text=True, timeout=600)


def test_run_json_has_exactly_the_documented_keys(shared: Path, tmp_path: Path):
    cfg = tmp_path / "e.toml"
    cfg.write_text(TOML.format(spec=EXAMPLES_DIR / "bestest600" / "spec.toml", shared=shared),
                   encoding="utf-8")
    r = _cli("run", "--config", str(cfg), "--out", str(tmp_path / "out"), "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(r.stdout)
    assert set(doc) == {"controllers", "cost_vs_rbc_tuned", "tdis_occupied_vs_rbc_tuned_kh",
                        "cost_vs_rbc_setback", "tdis_vs_rbc_paper", "si_share",
                        "cost_diff_vs_every_step", "oracle_share", "wall_s"}
    assert doc["cost_vs_rbc_tuned"] is None  # no rbc-tuned in this run
    assert doc["oracle_share"] is None  # no mpc-oracle in this run
    assert set(doc["controllers"]) == {"mpc", "rbc-setback", "rbc-paper"}
    for k in doc["controllers"].values():
        assert set(k) == KEYS
        assert k["steps"] == 288
    c = doc["controllers"]
    assert doc["cost_vs_rbc_setback"] == pytest.approx(
        1 - c["mpc"]["cost_eur"] / c["rbc-setback"]["cost_eur"])
    assert doc["tdis_vs_rbc_paper"] == pytest.approx(
        1 - c["mpc"]["tdis_kh"] / c["rbc-paper"]["tdis_kh"])
    assert doc["cost_diff_vs_every_step"] is None  # mpc-every-step was not run
    # the table, the report and the per-run files
    out = tmp_path / "out"
    assert (out / "report.html").is_file() and any(out.glob("*-20??.png"))
    assert (out / "kpis.md").read_text().startswith("| controller |")
    r2 = _cli("run", "--config", str(cfg), "--out", str(out))  # complete: KPIs only
    assert r2.returncode == 0 and "| mpc |" in r2.stdout and "report:" in r2.stdout


def test_cli_errors_are_one_line(tmp_path: Path):
    r = _cli("run", "--config", str(tmp_path / "missing.toml"), "--out", str(tmp_path))
    assert r.returncode == 1
    assert r.stderr.strip() == f"semantic-mpc: error: {tmp_path / 'missing.toml'}: experiment " \
                               "file not found"
    r = _cli("reproduce", "--shared", str(tmp_path), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "has no data/ folder" in r.stderr
    r = _cli("reproduce", "--plant", "rc", "--shared", str(tmp_path), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "has no data/ folder" in r.stderr
    assert "Traceback" not in r.stderr


def test_run_resume_continues_a_killed_run_to_the_uninterrupted_result(shared: Path,
                                                                        tmp_path: Path):
    """`semantic-mpc run` killed (SIGKILL) after its first checkpoint; `run --resume DIR`
    finishes it, with the KPIs of an uninterrupted run."""
    import os
    import signal
    import time

    text = TOML.format(spec=EXAMPLES_DIR / "bestest600" / "spec.toml", shared=shared)
    text = text.replace('end = "2018-07-03T00:00:00Z"', 'end = "2018-07-05T00:00:00Z"')
    text = text.replace("workers = 2", "workers = 1")
    text = text.replace("[controllers.rbc-setback]\n[controllers.rbc-paper]\n", "")
    cfg = tmp_path / "e.toml"
    cfg.write_text(text, encoding="utf-8")
    whole = _cli("run", "--config", str(cfg), "--out", str(tmp_path / "whole"), "--json")
    assert whole.returncode == 0, whole.stderr[-2000:]
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "semantic_mpc.cli", "run", "--config",
                             str(cfg), "--out", str(out), "--json"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ck = out / "runs" / "mpc" / "checkpoint.json"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if ck.is_file() and json.loads(ck.read_text(encoding="utf-8"))["k"] >= 288:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    k0 = json.loads(ck.read_text(encoding="utf-8"))["k"]
    assert 288 <= k0 < 864
    r = _cli("run", "--resume", str(out), "--json")
    assert r.returncode == 0, r.stderr[-2000:]
    a = json.loads(whole.stdout)["controllers"]["mpc"]
    b = json.loads(r.stdout)["controllers"]["mpc"]
    for key in ("cost_eur", "energy_kwh", "tdis_kh", "si_count", "steps"):
        assert a[key] == b[key], key
    bad = _cli("run", "--resume", str(tmp_path / "nowhere"))
    assert bad.returncode == 1 and "resume.json not found" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
