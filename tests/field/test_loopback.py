"""Two processes on loopback: ``semantic-mpc serve bacnet`` (the device) and the closed loop
with plant kind ``bacnet`` (the controller, this process), on distinct UDP ports.

Acceptance (issue 14): a 3-day closed loop over BACnet with advance on command gives the same
KPIs as the in-process loop on the same plant within 0.5 % cost and 0.1 K h; a device killed
mid-run and restarted: the loop resumes and no step is missing from the store.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from semantic_mpc.loop import load_experiment, run_experiment
from semantic_mpc.loop.presets import EXAMPLES_DIR
from tests.field.conftest import free_port

pytestmark = [pytest.mark.shared, pytest.mark.slow]

TOML = """
name = "bacnet loopback"
workers = 1
[building]
generate = {{ case = "600", site = "stuttgart" }}
spec = "{spec}"
zone = "BESTEST_case600"
[period]
start = "2018-07-02T00:00:00Z"
end = "{end}"
[plant]
{plant}
[forecasts]
weather = "{shared}/weather/DEU_Stuttgart.107380_IWEC.epw"
price = "{shared}/prices/de_dayahead_2018_hourly.csv"
[controllers.{controller}]
"""

RC = ('kind = "rc"\nweather = "{shared}/weather/DEU_Stuttgart.107380_IWEC.epw"\n'
      'site = "stuttgart"')


def _toml(path: Path, shared: Path, *, controller: str, end: str, plant: str) -> Path:
    path.write_text(TOML.format(spec=EXAMPLES_DIR / "bestest600" / "spec.toml", shared=shared,
                                controller=controller, end=end,
                                plant=plant.format(shared=shared)), encoding="utf-8")
    return path


def _serve(config: Path, port: int, out: Path, *extra: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "semantic_mpc.cli", "serve", "bacnet", "--config", str(config),
         "--address", f"127.0.0.1:{port}", "--out", str(out), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    assert proc.stdout is not None
    line = proc.stdout.readline()  # blocks until the device is up (or the process died)
    if not line.startswith("serving BACnet device"):
        proc.kill()
        raise AssertionError(f"device did not start: {line!r} {proc.stderr.read()[-2000:]}")
    return proc


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _run(config: Path, out: Path):
    return run_experiment(load_experiment(config), out, report=False)


@pytest.mark.parametrize("controller", ["mpc", "rbc-setback"])
def test_three_days_over_bacnet_match_the_in_process_loop(shared_data, tmp_path, controller):
    end = "2018-07-05T00:00:00Z"
    direct = _run(_toml(tmp_path / "rc.toml", shared_data, controller=controller, end=end,
                        plant=RC), tmp_path / "direct")
    port, local = free_port(), free_port()
    dev = _serve(tmp_path / "rc.toml", port, tmp_path / "dev")
    try:
        plant = (f'kind = "bacnet"\naddress = "127.0.0.1:{port}"\n'
                 f'local_address = "127.0.0.1:{local}"\ndevice_instance = 599\n'
                 'timeout_s = 5.0')  # no stale read on a loaded machine: they change KPIs
        field = _run(_toml(tmp_path / "bacnet.toml", shared_data, controller=controller,
                           end=end, plant=plant), tmp_path / "field")
    finally:
        _stop(dev)
    assert direct.success and field.success, (direct.message, field.message)
    a, b = direct.runs[controller].kpis, field.runs[controller].kpis
    assert a.steps == b.steps == 864
    print(f"{controller}: cost {a.cost_eur:.4f} / {b.cost_eur:.4f} EUR, tdis {a.tdis_kh:.4f} / "
          f"{b.tdis_kh:.4f} K h, wall {a.wall_s:.1f} / {b.wall_s:.1f} s")
    assert b.cost_eur == pytest.approx(a.cost_eur, rel=0.005)
    assert b.tdis_kh == pytest.approx(a.tdis_kh, abs=0.1)
    if controller == "mpc":
        # the difference is BACnet's REAL alone: the in-process loop with the plant's outputs
        # and the commands rounded to float32 gives the field run's KPIs
        c = _float32_run(tmp_path / "rc.toml", tmp_path / "f32")
        assert c.cost_eur == pytest.approx(b.cost_eur, rel=1e-9)
        assert c.tdis_kh == pytest.approx(b.tdis_kh, rel=1e-9)


def _float32_run(config: Path, out: Path):
    import dataclasses

    import numpy as np

    from semantic_mpc.loop.closed_loop import run_closed_loop
    from semantic_mpc.loop.orchestrate import prepare_setups
    from semantic_mpc.plant.registry import PlantContext, make_plant

    exp = load_experiment(config)
    out.mkdir()
    setup = next(iter(prepare_setups(exp, out).values()))
    gain = np.array([a.efficiency * a.q_max for a in setup.actuators])

    def f32(x: float) -> float:
        return float(np.float32(x))

    class Float32Plant:
        def __init__(self, plant):
            self.plant = plant

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.plant.close()

        def _out(self, m):
            return dataclasses.replace(m, t_zone=f32(m.t_zone), q_hvac=f32(m.q_hvac))

        def reset(self, start=None):
            return self._out(self.plant.reset(start))

        def step(self, *, q_hvac, q_int=None, command=None):
            u = np.array([f32(100.0 * x) / 100.0 for x in command.u])
            return self._out(self.plant.step(q_hvac=float(gain @ u),
                                             q_int=None if q_int is None else f32(q_int)))

    def factory(*, start, end, dt):
        return Float32Plant(make_plant(exp.plant.kind, exp.plant.options, start=start, end=end,
                                       dt=dt, context=PlantContext(setup=setup,
                                                                   building=exp.building)))

    r = run_closed_loop(setup=setup, controller=exp.controllers[0], plant=factory,
                        timeseries="duckdb::memory:", start=exp.period.start,
                        end=exp.period.end, out=out / "run", data_dir=config.parent)
    assert r.success, r.message
    return r.kpis


def test_device_killed_and_restarted_the_loop_resumes(shared_data, tmp_path):
    end = "2018-07-03T00:00:00Z"
    rc = _toml(tmp_path / "rc.toml", shared_data, controller="rbc-setback", end=end, plant=RC)
    direct = _run(rc, tmp_path / "direct")
    port, local = free_port(), free_port()
    journal = tmp_path / "device.jsonl"
    dev = _serve(rc, port, tmp_path / "dev", "--journal", str(journal))
    plant = (f'kind = "bacnet"\naddress = "127.0.0.1:{port}"\nlocal_address = '
             f'"127.0.0.1:{local}"\ntimeout_s = 0.5\nresume_s = 60')
    cfg = _toml(tmp_path / "bacnet.toml", shared_data, controller="rbc-setback", end=end,
                plant=plant)
    box: dict[str, object] = {}
    th = threading.Thread(target=lambda: box.update(r=_run(cfg, tmp_path / "field")))
    th.start()
    killed_at = restarted = None
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:
            n = len(journal.read_text().splitlines()) if journal.is_file() else 0
            if n >= 100:
                dev.kill()  # no clean shutdown
                dev.wait(10)
                killed_at = n
                break
            time.sleep(0.05)
        assert killed_at is not None, "the loop did not reach step 100"
        time.sleep(2.0)  # the loop's requests time out meanwhile
        dev = _serve(rc, port, tmp_path / "dev", "--journal", str(journal))
        restarted = True
        th.join(300)
    finally:
        _stop(dev)
    assert restarted and not th.is_alive()
    res = box["r"]
    assert res.success, res.message  # type: ignore[attr-defined]
    run = res.runs["rbc-setback"]  # type: ignore[attr-defined]
    assert run.steps == 288
    assert len(journal.read_text().splitlines()) == 288  # every step once on the device
    # no step lost in the store: the commands of every step, and every value read (a read
    # that timed out while the device was down is not a value: that step has none)
    from semantic_mpc.timeseries import open_timeseries_store

    stale = run.kpis.stale_steps  # steps whose input was the last good value
    assert stale <= 2
    db = tmp_path / "field" / "ts" / "rbc_setback.duckdb"
    assert db.is_file()
    store = open_timeseries_store(f"duckdb:{db}")
    try:
        s = store.read("LR101.TR21")
        u = store.read("LR101.RD01")
        q = store.read("bacnet-599.q_hvac")
    finally:
        store.close()
    assert len(u) == 288 and u.notna().all()
    assert len(s) == 288 - stale and s.notna().all()
    assert len(q) == 288 - stale and q.notna().all()
    # the read of the step the device died in may time out: that step uses the last good
    # temperature (the staleness rule), so the run is close to, not equal to, the direct one
    a, b = direct.runs["rbc-setback"].kpis, run.kpis
    assert b.cost_eur == pytest.approx(a.cost_eur, rel=0.05)
    assert b.tdis_kh == pytest.approx(a.tdis_kh, abs=0.5)
