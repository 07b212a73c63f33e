"""``semantic-mpc fleet`` on a local Dask cluster: the same KPIs as ``semantic-mpc run``, a
worker killed mid-fleet (the pair resumes from its checkpoint), broken pairs reported with their
message while the others finish."""

from __future__ import annotations

import contextlib
import io
import json
import logging
import math
import os
import signal
import threading
import time
import urllib.request
from pathlib import Path

import duckdb
import pytest

from semantic_mpc.cli import main
from semantic_mpc.fleet import load_fleet, run_fleet
from tests.fleet.conftest import SPEC, building, fleet_text

pytestmark = [pytest.mark.slow]

#: KPIs that are timings (differ between any two runs)
TIMINGS = {"wall_s", "time_ratio", "mpc_solve_p50_ms", "mpc_solve_p95_ms"}

JULY = ("2018-07-02T07:00:00Z", "2018-07-04T07:00:00Z")  # Mon-Wed, local midnight

EXPERIMENT = f"""
name = "one pair"
seed = 1
[building]
generate = {{ case = "600", site = "denver" }}
spec = "{SPEC}"
zone = "BESTEST_case600"
[period]
start = "{JULY[0]}"
end = "{JULY[1]}"
dt = 300
[plant]
kind = "rc"
weather = "pyenergyplus:denver"
[forecasts]
weather = "pyenergyplus:denver"
[controllers.mpc]
[controllers.rbc-setback]
"""


def _numbers(kpis: dict) -> dict:
    return {k: v for k, v in kpis.items() if k not in TIMINGS}


def test_fleet_kpis_equal_semantic_mpc_run(write_fleet, tmp_path: Path):
    cfg = write_fleet(fleet_text(building("house", *JULY)))
    out = tmp_path / "fleet"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["fleet", "--config", str(cfg), "--out", str(out), "--workers", "2",
                     "--json"])
    assert code == 0, buf.getvalue()[-2000:]
    doc = json.loads(buf.getvalue())
    assert doc["status"] == "done" and set(doc["pairs"]) == {"house/mpc", "house/rbc-setback"}
    assert doc["workers"] == 2 and doc["scheduler"].startswith("tcp://127.0.0.1:")

    exp = tmp_path / "e.toml"
    exp.write_text(EXPERIMENT, encoding="utf-8")
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", "--config", str(exp), "--out", str(tmp_path / "run"),
                     "--workers", "1", "--json"]) == 0
    for c in ("mpc", "rbc-setback"):
        ref = json.loads((tmp_path / "run" / "runs" / c / "kpis.json").read_text())
        got = doc["pairs"][f"house/{c}"]["kpis"]
        assert got["steps"] == 576
        assert _numbers(got) == {k: ref[k] for k in _numbers(got)}, c
    # the table: one row per pair, readable parquet, the Markdown report
    rows = duckdb.read_parquet(str(out / "fleet.parquet")).df()
    assert sorted(rows.pair) == ["house/mpc", "house/rbc-setback"]
    mpc = rows[rows.controller == "mpc"].iloc[0]
    assert mpc.cost_eur == pytest.approx(doc["pairs"]["house/mpc"]["kpis"]["cost_eur"])
    base = doc["pairs"]["house/rbc-setback"]["kpis"]["cost_eur"]
    assert mpc.saving == pytest.approx(1 - mpc.cost_eur / base)
    agg = doc["aggregates"]["controllers"]["mpc"]
    assert agg["median_saving"] == pytest.approx(mpc.saving)
    assert agg["share_at_parity"] in (0.0, 1.0)
    assert "| house/mpc | done |" in (out / "fleet.md").read_text()
    # one DuckDB file per pair, one graph store
    assert sorted(p.name for p in (out / "ts").glob("*.duckdb")) == [
        "house__mpc.duckdb", "house__rbc_setback.duckdb"]


def test_killed_worker_pair_resumes_from_checkpoint(write_fleet, tmp_path: Path):
    from distributed import Client, LocalCluster

    # checkpoints every 6 h (72 steps) so that a kill lands between two of them
    cfg = write_fleet(fleet_text(building("a", *JULY, controllers=["mpc"]),
                                 building("b", *JULY, controllers=["mpc"]), ck=6))
    fleet = load_fleet(cfg)
    out = tmp_path / "fleet"
    n = 576
    box: dict = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, memory_limit=0,
                      silence_logs=logging.WARNING) as cluster, Client(cluster) as client:
        th = threading.Thread(target=lambda: box.update(
            res=run_fleet(fleet, out, scheduler=cluster.scheduler_address)))
        th.start()
        victim = killed_at = None
        deadline = time.monotonic() + 300
        while victim is None and time.monotonic() < deadline and th.is_alive():
            for pid in ("a__mpc", "b__mpc"):
                ck = out / "runs" / pid / "checkpoint.json"
                if ck.is_file():
                    k = json.loads(ck.read_text())["k"]
                    if 0 < k <= n - 2 * 72:
                        procs = client.processing()
                        addr = next((w for w, keys in procs.items()
                                     if any(str(key).startswith(f"pair-{pid}-")
                                            for key in keys)), None)
                        if addr is not None:
                            victim, killed_at = pid, k
                            os.kill(client.run(os.getpid)[addr], signal.SIGKILL)
                            break
            time.sleep(0.05)
        th.join(timeout=600)
    assert victim is not None, "no pair was caught between two checkpoints"
    res = box["res"]
    assert res.status == "done", res.message
    assert {name: r.status for name, r in res.pairs.items()} == {"a/mpc": "done",
                                                                "b/mpc": "done"}
    run = res.pairs[victim.replace("__", "/")].run
    # the retried task resumed after a checkpoint at or after the one seen before the kill
    assert run.resumed_from >= killed_at and run.resumed_from % 72 == 0
    assert run.steps == n and run.kpis.steps == n
    print(f"killed {victim} after checkpoint {killed_at}; resumed from {run.resumed_from}")
    other = res.pairs[("b" if victim == "a__mpc" else "a") + "/mpc"].run
    assert other.resumed_from == 0
    # the same building, the same controller: the resumed run equals the uninterrupted one
    assert _numbers(run.kpis.to_dict()) == _numbers(other.kpis.to_dict())


def test_broken_pairs_fail_with_their_message_the_others_finish(write_fleet, tmp_path: Path):
    day = ("2018-07-02T07:00:00Z", "2018-07-03T07:00:00Z")
    text = fleet_text(
        building("good", *day, controllers=["rbc-setback"]),
        building("no-zone", *day, controllers=["rbc-setback"], extra='zone = "NoSuchZone"'),
        building("bad-period", "2018-07-03T07:00:00Z", "2018-07-02T07:00:00Z",
                 controllers=["rbc-setback"]))
    text = text.replace("[controllers.rbc-setback]",
                        "[controllers.rbc-setback]\n[controllers.mpc-bad]\nkind = \"mpc\"\n"
                        "back_off = \"a lot\"")
    text += building("bad-option", *day, controllers=["mpc-bad", "rbc-setback"])
    cfg = write_fleet(text)
    res = run_fleet(load_fleet(cfg), tmp_path / "out", workers=1)
    status = {n: r.status for n, r in res.pairs.items()}
    assert status == {"good/rbc-setback": "done", "no-zone/rbc-setback": "failed",
                      "bad-period/rbc-setback": "failed", "bad-option/mpc-bad": "failed",
                      "bad-option/rbc-setback": "done"}
    msg = {n: r.message for n, r in res.pairs.items()}
    assert "NoSuchZone" in msg["no-zone/rbc-setback"]
    assert "building 'no-zone'" in msg["no-zone/rbc-setback"]
    assert f"{cfg}: buildings[2] (bad-period): period.end" in msg["bad-period/rbc-setback"]
    assert "back_off" in msg["bad-option/mpc-bad"]
    assert not res.success and res.status == "failed"
    assert "a lot" in msg["bad-option/mpc-bad"]
    k = res.pairs["good/rbc-setback"].run.kpis
    assert k.steps == 288 and math.isfinite(k.cost_eur)
    doc = json.loads((tmp_path / "out" / "fleet.json").read_text())
    assert doc["aggregates"]["done"] == 2 and doc["aggregates"]["failed"] == 3
    assert "## Not done" in (tmp_path / "out" / "fleet.md").read_text()


def test_interrupted_fleet_lists_pairs_not_run_and_resumes(write_fleet, tmp_path: Path):
    day = ("2018-07-02T07:00:00Z", "2018-07-03T07:00:00Z")
    cfg = write_fleet(fleet_text(*(building(f"h{i}", *day, controllers=["rbc-setback"])
                                   for i in range(3))))
    fleet = load_fleet(cfg)
    out = tmp_path / "out"

    def stop(done: int, total: int, pair: str, status: str) -> None:
        raise KeyboardInterrupt  # Ctrl-C while the first pair reports

    pages: list[tuple[int, str]] = []

    def started(link: str | None, address: str) -> None:  # the dashboard link printed at start
        assert link is not None and link.startswith("http://127.0.0.1:"), link
        with urllib.request.urlopen(link, timeout=30) as page:  # served (bokeh is pinned)
            pages.append((page.status, page.read().decode("utf-8", "replace")))

    res = run_fleet(fleet, out, workers=1, progress=stop, on_start=started)
    assert len(pages) == 1 and pages[0][0] == 200 and "Dask" in pages[0][1], pages[:1]
    assert res.status == "interrupted" and not res.success
    status = [r.status for r in res.pairs.values()]
    assert status.count("done") == 1 and "not run" in status
    doc = json.loads((out / "fleet.json").read_text())
    assert {p["status"] for p in doc["pairs"].values()} <= {"done", "not run"}
    assert doc["aggregates"]["not_run"] == status.count("not run")
    first = next(n for n, r in res.pairs.items() if r.status == "done")
    # the same command into the same folder: the graph store is reused, every pair finishes,
    # the finished one only recomputes its KPIs
    again = run_fleet(fleet, out, workers=1)
    assert again.status == "done", again.message
    assert again.pairs[first].run.resumed_from == 288
    assert (_numbers(again.pairs[first].run.kpis.to_dict())
            == _numbers(res.pairs[first].run.kpis.to_dict()))


def test_unreachable_scheduler_is_named(write_fleet, tmp_path: Path):
    import socket

    from semantic_mpc.errors import ConfigError

    with socket.socket() as s:  # a free loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    cfg = write_fleet(fleet_text(building("a", *JULY, controllers=["rbc-setback"])))
    with pytest.raises(ConfigError, match=rf"--scheduler: cannot reach the Dask scheduler at "
                                          rf"'tcp://127.0.0.1:{port}'"):
        run_fleet(load_fleet(cfg), tmp_path / "out", scheduler=f"tcp://127.0.0.1:{port}")


def test_tuned_baseline_searches_in_its_task_like_run(write_fleet, tmp_path: Path):
    """``rbc-tuned`` in a fleet: its margin search runs inside the pair's task and finds what
    ``semantic-mpc run`` finds; a re-run of the task (its worker died) takes the saved search."""
    from semantic_mpc.fleet.run import prepare_pairs, run_pair

    day = ("2018-07-02T07:00:00Z", "2018-07-03T07:00:00Z")
    text = fleet_text(building("house", *day, controllers=["rbc-tuned"]))
    cfg = write_fleet(text.replace("[controllers.rbc-setback]", "[controllers.rbc-tuned]")
                      .replace("seed = 1\n", "seed = 1\nbaseline = \"rbc-tuned\"\n", 1))
    jobs, errors = prepare_pairs(load_fleet(cfg), tmp_path / "fleet")
    assert not errors and list(jobs) == ["house__rbc-tuned"]
    got = run_pair(dict(jobs["house__rbc-tuned"]))
    assert got.success, got.message
    tuning = got.kpis.extra["tuning"]
    assert tuning["status"] in ("done", "not-reached") and len(tuning["trials"]) >= 2

    exp = tmp_path / "e.toml"
    exp.write_text(EXPERIMENT.replace(JULY[1], day[1]).replace(
        "[controllers.mpc]\n[controllers.rbc-setback]", "[controllers.rbc-tuned]"),
        encoding="utf-8")
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", "--config", str(exp), "--out", str(tmp_path / "run"),
                     "--workers", "1", "--json"]) == 0
    ref = json.loads((tmp_path / "run" / "runs" / "rbc-tuned" / "kpis.json").read_text())
    want = json.loads((tmp_path / "run" / "kpis.json").read_text())["tuning"]["rbc-tuned"]
    assert (tuning["margin_lower"], tuning["margin_upper"], tuning["trials"]) == (
        want["margin_lower"], want["margin_upper"], want["trials"])
    kp = {k: v for k, v in _numbers(got.kpis.to_dict()).items() if k != "extra"}
    assert kp == {k: ref[k] for k in kp}
    # the task again (as after a lost worker): complete, and the search is not run again
    again = run_pair(dict(jobs["house__rbc-tuned"]))
    assert again.resumed_from == 288 and again.kpis.extra["tuning"]["cached"] is True
