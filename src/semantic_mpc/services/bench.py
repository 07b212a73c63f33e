"""``semantic-mpc bench services``: the services on the demo's stores, timed.

The demo's graph (BESTEST 600 authored as IFC, Denver, the time-of-use tariff) is built in a
temporary folder with a time-series store holding a day of zone temperatures; ``serve api``
runs in its own process on loopback. Measured:

- ``step_*_ms``: ``POST /zones/{zone}/step`` (warm server: after its first step), per step;
- ``setup_*_ms``: 50 concurrent ``GET /zones/{zone}/setup``;
- ``cli_url_s`` / ``cli_url_cpu_s``: ``semantic-mpc control step --zone Z --json`` as a fresh
  process with the project configuration's ``services.url`` naming the running server (the
  default path when services run: the process forwards the step), wall and CPU time;
  ``cli_url_runs_s``: every such run (one per step after the first);
- ``cli_s`` / ``cli_cpu_s``: ``semantic-mpc control step --local`` opening the stores itself
  (server stopped; the forecast grid from the disk cache the server's steps left).

Each answer is checked: status optimal, four commands in [0, 1], the planned trajectory over
N_c, every setup request answered 200 with the graph's sensor ID.
"""

from __future__ import annotations

import json
import os
import resource
import socket
import subprocess
import sys
import tempfile
import time as _time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from semantic_mpc.errors import SemanticMPCError

__all__ = ["run"]

_TOKEN = "bench-token-0123456789"
_ZONE = "BESTEST_case600"


class BenchError(SemanticMPCError):
    """A benchmark's result is wrong."""


def _check(d: dict[str, Any], n_c: int) -> None:
    if d.get("status") != "optimal" or len(d.get("u", [])) != 4 or not all(
            0.0 <= u <= 1.0 for u in d["u"]) or len(d.get("t_pred") or []) != n_c + 1:
        raise BenchError(f"services bench: unexpected step answer {json.dumps(d)[:300]}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(url: str, proc: subprocess.Popen[bytes], timeout: float = 120.0) -> None:
    import httpx

    end = _time.monotonic() + timeout
    while _time.monotonic() < end:
        if proc.poll() is not None:
            raise BenchError(f"serve api exited with {proc.returncode}")
        try:
            if httpx.get(f"{url}/health", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            _time.sleep(0.1)
    raise BenchError(f"{url}: not healthy within {timeout} s")


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(*, steps: int = 24, cli_runs_n: int = 5) -> dict[str, Any]:
    """Run the benchmark; return its JSON-able result (raises when an answer is wrong)."""
    import httpx
    import pandas as pd

    from semantic_mpc.loop.orchestrate import prepare_setups
    from semantic_mpc.loop.presets import demo_experiment
    from semantic_mpc.timeseries import open_timeseries_store

    exp = demo_experiment()
    with tempfile.TemporaryDirectory(prefix="smpc-bench-services-") as tmp:
        out = Path(tmp)
        setups = prepare_setups(exp, out)
        setup = next(iter(setups.values()))
        start = exp.period.start
        times = pd.date_range(start, periods=steps + cli_runs_n + 290,
                              freq=pd.Timedelta(seconds=setup.dt))
        ts_url = f"duckdb:{out / 'ts.duckdb'}"
        with open_timeseries_store(ts_url) as store:  # a day of readings, then the steps'
            store.write(pd.DataFrame({"timeseries_id": "LR101.TR21", "timestamp": times,
                                      "value": 24.0 + 2.0 * np.sin(np.arange(len(times))
                                                                   / 288 * 2 * np.pi)}))
        cfg = out / "semantic-mpc.toml"
        port = _free_port()
        url = f"http://127.0.0.1:{port}"
        cfg.write_text(f'graph = "oxigraph:{out / "graph"}"\ntimeseries = "{ts_url}"\n'
                       f'[services]\ntoken = "{_TOKEN}"\nstate_dir = "state"\n'
                       f'url = "{url}"\n', encoding="utf-8")
        cmd = [sys.executable, "-m", "semantic_mpc.cli"]
        proc = subprocess.Popen([*cmd, "serve", "api", "--config", str(cfg), "--port",
                                 str(port)], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            _wait(url, proc)
            headers = {"Authorization": f"Bearer {_TOKEN}"}
            step_ms = []
            with httpx.Client(base_url=url, headers=headers, timeout=120) as c:
                path = f"/zones/{_ZONE}/step"
                for i in range(steps + 1):
                    t0 = _time.perf_counter()
                    r = c.post(path, json={"time": times[288 + i - 1].isoformat()})
                    ms = (_time.perf_counter() - t0) * 1000.0
                    if r.status_code != 200:
                        raise BenchError(f"services bench: step {i}: {r.status_code} {r.text}")
                    _check(r.json(), setup.n_c)
                    if i:  # the first step warms the server's forecasts
                        step_ms.append(ms)
            client = httpx.Client(timeout=120, limits=httpx.Limits(max_connections=50))

            def one(_: int) -> tuple[int, float, str]:
                t0 = _time.perf_counter()
                r = client.get(f"{url}/zones/{_ZONE}/setup")
                sensor = r.json().get("sensors", {}).get("temperature", "")
                return r.status_code, (_time.perf_counter() - t0) * 1000.0, sensor

            with client, ThreadPoolExecutor(max_workers=50) as pool:
                answers = list(pool.map(one, range(50)))
            if any(code != 200 or s != "LR101.TR21" for code, _, s in answers):
                raise BenchError(f"services bench: setup answers {answers[:3]}")
            setup_ms = np.array([ms for _, ms, _ in answers])
            # the acceptance's command, as written, in the configuration's folder: the
            # services.url path (each run a new step: the next sample reaches the store first
            # through the server's own step, so the time is given)
            cli_runs: list[float] = []
            cli_cpu: list[float] = []
            for j in range(cli_runs_n):
                t_next = times[288 + steps + j].isoformat()
                c0, w0 = _child_cpu(), _time.perf_counter()
                p = subprocess.run([*cmd, "control", "step", "--zone", _ZONE, "--time", t_next,
                                    "--json"], cwd=out, capture_output=True, text=True,
                                   timeout=120)
                cli_runs.append(_time.perf_counter() - w0)
                cli_cpu.append(_child_cpu() - c0)
                if p.returncode != 0:
                    raise BenchError(f"services bench: control step: {p.stderr.strip()}")
                d = json.loads(p.stdout)
                _check(d, setup.n_c)
                if d.get("replayed") or d["time"] != t_next:
                    raise BenchError(f"services bench: control step answered {d['time']} "
                                     f"(replayed {d.get('replayed')}), not a new step at {t_next}")
            cli_url_s, cli_url_cpu = float(np.median(cli_runs)), float(np.median(cli_cpu))
        finally:
            proc.terminate()
            proc.wait(timeout=30)
        c0, w0 = _child_cpu(), _time.perf_counter()
        p = subprocess.run([*cmd, "control", "step", "--config", str(cfg), "--zone", _ZONE,
                            "--local", "--time", times[288 + steps + cli_runs_n].isoformat(),
                            "--json"], capture_output=True, text=True, timeout=120)
        cli_s, cli_local_cpu = _time.perf_counter() - w0, _child_cpu() - c0
        if p.returncode != 0:
            raise BenchError(f"services bench: control step: {p.stderr.strip()}")
        _check(json.loads(p.stdout), setup.n_c)
    sm = np.array(step_ms)
    return {"steps": len(step_ms), "step_p50_ms": float(np.percentile(sm, 50)),
            "step_p95_ms": float(np.percentile(sm, 95)),
            "setup_concurrent": 50, "setup_p50_ms": float(np.percentile(setup_ms, 50)),
            "setup_p95_ms": float(np.percentile(setup_ms, 95)),
            "cli_url_s": cli_url_s, "cli_url_cpu_s": cli_url_cpu,
            "cli_url_runs_s": [round(x, 3) for x in cli_runs],
            "cli_url_max_s": float(max(cli_runs)), "cli_s": cli_s,
            "cli_cpu_s": cli_local_cpu, "load_average_1min": os.getloadavg()[0]}
