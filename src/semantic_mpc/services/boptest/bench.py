"""``semantic-mpc bench boptest``: the server's overhead per ``/advance`` and the month run.

1. Overhead: a test of ``bestest600`` on a loopback server, 300 s steps from 1 July; each
   ``POST /advance`` (with all four actuator overrides) is timed at the client and the
   worker's time is read from the answer's ``Server-Timing`` header; the overhead is the
   round trip minus the worker's time (HTTP, the app, the pipe to the worker process). The
   result is checked: every step advances the time by one step.
2. The month run: ``examples/boptest.toml`` (the MPC over HTTP, BESTEST 600, July at 5-min
   steps) against the same server; checked: all steps done and the server's ``/kpi``
   ``ener_tot`` and ``cost_tot`` equal to our energy and cost per m² (the same trace, priced
   with the same BOPTEST price file). The load average is reported beside the wall time.
"""

from __future__ import annotations

import os
import socket
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

__all__ = ["run"]

_EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


def _serve(workdir: Path) -> tuple[Any, Any, str, threading.Thread]:
    import uvicorn

    from semantic_mpc.services.boptest.app import create_app
    from semantic_mpc.services.boptest.catalogue import default_catalogue, load_bundle
    from semantic_mpc.services.boptest.worker import TestManager

    spec = default_catalogue()[0]
    manager = TestManager({spec.name: load_bundle(spec, workdir=workdir)}, workers=2)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    server = uvicorn.Server(uvicorn.Config(create_app(manager), host="127.0.0.1", port=port,
                                           log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if time.monotonic() > deadline:
            raise RuntimeError("bench boptest: the server did not start")
        time.sleep(0.05)
    return manager, server, f"http://127.0.0.1:{port}", thread


def _overhead(url: str, n: int = 500) -> dict[str, Any]:
    import http.client
    import json
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    conn = http.client.HTTPConnection(parts.hostname or "", parts.port, timeout=120)
    headers = {"Content-Type": "application/json"}

    def call(method: str, path: str, body: Any) -> tuple[Any, Any]:
        conn.request(method, path, body=json.dumps(body), headers=headers)
        r = conn.getresponse()
        return r, json.loads(r.read())

    # (the stdlib client, as the boptest plant uses: the round trip is the server's, not a
    # client library's)
    try:
        tid = call("POST", "/testcases/bestest600/select", {})[1]["testid"]
        t0 = 181 * 86400.0
        call("PUT", f"/initialize/{tid}", {"start_time": t0, "warmup_period": 0})
        call("PUT", f"/step/{tid}", {"step": 300})
        body = {k: 0.2 for k in ("hvac_oveCooCoi_u", "hvac_oveHeaCoi_u", "hvac_oveReaCoi_u",
                                 "hvac_oveRad_u")}
        body.update({k[:-2] + "_activate": 1 for k in list(body)})
        total, worker = [], []
        for i in range(n):
            a = time.perf_counter()
            r, doc = call("POST", f"/advance/{tid}", body)
            total.append(time.perf_counter() - a)
            y = doc["payload"]
            if r.status != 200 or y["time"] != t0 + 300.0 * (i + 1):
                raise RuntimeError(f"bench boptest: advance {i} answered {r.status} at "
                                   f"{y.get('time') if isinstance(y, dict) else y}")
            dur = r.getheader("server-timing", "").split("dur=")[1]
            worker.append(float(dur) / 1000.0)
        conn.request("PUT", f"/stop/{tid}")
        conn.getresponse().read()
    finally:
        conn.close()
    over = [t - w for t, w in zip(total, worker, strict=True)]
    return {"advances": n, "round_trip_p50_ms": statistics.median(total) * 1e3,
            "worker_p50_ms": statistics.median(worker) * 1e3,
            "overhead_p50_ms": statistics.median(over) * 1e3,
            "overhead_p95_ms": sorted(over)[int(0.95 * n)] * 1e3,
            "target_overhead_p50_ms": 3.0, "load_avg_1_5_15": list(os.getloadavg())}


def _month(url: str, out: Path) -> dict[str, Any]:
    import dataclasses
    import json

    from semantic_mpc.loop.experiment import load_experiment
    from semantic_mpc.loop.orchestrate import run_experiment

    exp = load_experiment(_EXPERIMENTS / "boptest.toml")
    exp = dataclasses.replace(exp, plant=dataclasses.replace(
        exp.plant, options={**exp.plant.options, "url": url}))
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    res = run_experiment(exp, out, report=False)
    wall = time.perf_counter() - t0
    run = res.runs["mpc"]
    if not res.success or run.kpis is None or run.steps != exp.period.steps:
        raise RuntimeError(f"bench boptest: the month run failed: {res.message}")
    doc = json.loads((out / "runs" / "mpc" / "kpis.json").read_text())
    server = doc.get("plant_kpis") or {}
    area = run.kpis.energy_kwh / run.kpis.energy_kwh_m2
    for key, ours in (("ener_tot", run.kpis.energy_kwh_m2), ("cost_tot", run.kpis.cost_eur / area)):
        theirs = server.get(key)
        if theirs is None or abs(theirs - ours) > 1e-9 * max(1.0, abs(ours)):
            raise RuntimeError(f"bench boptest: /kpi {key} {theirs} differs from ours {ours}")
    return {"steps": run.steps, "wall_s": wall, "loop_wall_s": run.wall_s,
            "plant_s": run.timing.get("plant_s"), "cost_eur": run.kpis.cost_eur,
            "tdis_kh": run.kpis.tdis_kh, "energy_kwh": run.kpis.energy_kwh,
            "server_kpis": server, "target_wall_s": 60.0,
            "load_avg_1_5_15": {"before": list(load0), "after": list(os.getloadavg())}}


def run() -> dict[str, Any]:
    """Both measurements (needs EnergyPlus and ../shared)."""
    with tempfile.TemporaryDirectory(prefix="smpc-bench-boptest-") as tmp:
        manager, server, url, thread = _serve(Path(tmp) / "srv")
        try:
            overhead = _overhead(url)
            month = _month(url, Path(tmp) / "month")
        finally:
            server.should_exit = True
            thread.join(timeout=30)
            manager.close()
    return {"advance": overhead, "month_run": month}
