"""Plant kind ``bacnet``: the loop's plant is a BACnet/IP device (field I/O).

Against a real bacpypes3 device on loopback serving the reference RC plant: the same
trajectory as the RC plant in-process (to float32, BACnet's REAL), commands written at the
priority and relinquished at close, stale reads, the fallback and its release, option errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from semantic_mpc.errors import ConfigError, PlantError
from semantic_mpc.loop.experiment import parse_experiment
from semantic_mpc.plant.bacnet import BACnetPlant
from semantic_mpc.plant.base import Command
from tests.field.conftest import START, DroppingProxy, rc_plant, thread_device
from tests.loop.conftest import make_setup

pytestmark = pytest.mark.shared


@pytest.fixture()
def setup(shared_data):
    return make_setup(shared_data)


def _plant(setup, address, **kw):
    return BACnetPlant(address=address, setup=setup, start=START,
                       end=START + np.timedelta64(24, "h"), dt=300, **kw)


def _commands(k: int) -> np.ndarray:
    rng = np.random.default_rng(k)
    return rng.uniform(0, 1, 4) * np.array([1.0, 0.5, 0.2, 0.3])


def test_same_trajectory_as_the_plant_in_process(shared_data, setup):
    gain = np.array([a.efficiency * a.q_max for a in setup.actuators])
    with thread_device(rc_plant(shared_data), setup) as dev, rc_plant(shared_data) as ref, \
            _plant(setup, dev.address, priority=9) as pl:
        m_ref, m = ref.reset(), pl.reset()
        assert m.t_zone == pytest.approx(m_ref.t_zone, abs=1e-5)
        for k in range(24):
            u = _commands(k)
            q_int = 100.0 + 10.0 * k
            m_ref = ref.step(q_hvac=float(gain @ u), q_int=q_int)
            m = pl.step(q_hvac=float(gain @ u), q_int=q_int, command=Command(u=tuple(u)))
            assert m.time == m_ref.time
            assert m.t_zone == pytest.approx(m_ref.t_zone, abs=1e-5)
            assert m.q_hvac == pytest.approx(m_ref.q_hvac, rel=1e-6, abs=1e-3)
            assert m.q_int == pytest.approx(q_int)
            assert m.extras["stale_s"] == 0.0 and m.extras["fallback"] == 0.0
        ao = dev._objects["u:3"]
        assert float(ao.presentValue) == pytest.approx(100 * u[3], rel=1e-6)
        assert ao.currentCommandPriority.unsigned == 9  # written at the plant's priority
    # closed: every command relinquished (the device's relinquish default, 0 %)
    assert float(ao.presentValue) == 0.0
    assert ao.currentCommandPriority.null is not None


def test_needs_the_commands(shared_data, setup):
    with thread_device(rc_plant(shared_data), setup) as dev, _plant(setup, dev.address) as pl:
        pl.reset()
        with pytest.raises(PlantError, match=r"step needs command=Command\(u=...\)"):
            pl.step(q_hvac=0.0)
        with pytest.raises(PlantError, match="command.u: expected 4 actuator commands, got 2"):
            pl.step(q_hvac=0.0, command=Command(u=(0.0, 0.0)))


def test_a_device_past_its_start_is_refused(shared_data, setup):
    with thread_device(rc_plant(shared_data), setup) as dev:
        with _plant(setup, dev.address) as pl:
            pl.reset()
            pl.step(q_hvac=0.0, command=Command(u=(0, 0, 0, 0)))
        with _plant(setup, dev.address) as pl:
            with pytest.raises(PlantError, match="is at simulated time 300 s, not at the start"):
                pl.reset()


def test_stale_reads_then_fallback_then_release(shared_data, setup):
    """Reads time out for 5 steps: two steps use the last good value (staleness 600 s), then
    the plant reports fallback until reads come back; it writes the commands it is given
    throughout (under the fallback: the loop's rule-based controller's)."""
    with thread_device(rc_plant(shared_data), setup) as dev:
        proxy = DroppingProxy(int(dev.address.rsplit(":", 1)[1]))
        try:
            with _plant(setup, f"127.0.0.1:{proxy.port}", timeout_s=1.0,
                        staleness_s=600.0) as pl:
                pl.reset()
                u = (0.0, 0.0, 0.0, 0.5)
                seen = []
                for k in range(12):
                    proxy.drop_reads = 4 <= k < 9
                    m = pl.step(q_hvac=0.0, command=Command(u=u))
                    ao = float(dev._objects["u:3"].presentValue)
                    seen.append((m.extras["stale_s"], m.extras["fallback"], ao, dev.k))
                    if k == 3:
                        good = m.t_zone
                    if 4 <= k < 9:
                        assert m.t_zone == good  # the last good value
        finally:
            proxy.close()
    assert proxy.dropped >= 5
    stale = [s[0] for s in seen]
    fallback = [s[1] for s in seen]
    ao = [s[2] for s in seen]
    assert stale == [0, 0, 0, 0, 300, 600, 900, 1200, 1500, 0, 0, 0]
    assert fallback == [0, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0]
    assert ao == [50.0] * 12  # the commands given, never relinquished while running
    assert [s[3] for s in seen] == list(range(1, 13))  # no step lost on the device


def test_silent_device_fails_the_step_naming_it(shared_data, setup):
    with thread_device(rc_plant(shared_data), setup) as dev:
        proxy = DroppingProxy(int(dev.address.rsplit(":", 1)[1]))
        try:
            with _plant(setup, f"127.0.0.1:{proxy.port}", timeout_s=0.5, resume_s=1.0) as pl:
                pl.reset()
                proxy.device = ("127.0.0.1", 9)  # the device is gone
                with pytest.raises(PlantError, match=r"step 0: device 599 at 127.0.0.1:\d+ "
                                                     r"silent for 1 s"):
                    pl.step(q_hvac=0.0, command=Command(u=(0, 0, 0, 0)))
        finally:
            proxy.close()


TOML = """
name = "bacnet options"
[building]
graph = "{graph}"
zone = "z"
[period]
start = "2018-07-02T00:00:00Z"
end = "2018-07-03T00:00:00Z"
[plant]
kind = "bacnet"
{plant}
[controllers.rbc-setback]
"""


@pytest.mark.parametrize(("plant", "match"), [
    ('', r"plant.address: missing key"),
    ('address = "127.0.0.1:47808"\nport = 1', r"plant.port: unknown key for a 'bacnet' plant"),
    ('address = "localhost"', r"plant.address: expected HOST:PORT, got 'localhost'"),
    ('address = "127.0.0.1:47808"\npriority = 17', r"plant.priority: expected an integer 1..16"),
    ('address = "127.0.0.1:47808"\ntimeout_s = 0',
     r"plant.timeout_s: expected a non-negative number"),
    ('address = "127.0.0.1:47808"\ndevice_instance = "599"',
     r"plant.device_instance: expected an integer"),
    ('address = "127.0.0.1:47808"\nclock = "wall"', r"plant.clock: expected one of"),
])
def test_option_errors_name_the_key(tmp_path, plant, match):
    import tomllib

    g = tmp_path / "g.ttl"
    g.write_text("")
    data = tomllib.loads(TOML.format(graph=g, plant=plant))
    with pytest.raises(ConfigError, match=match):
        parse_experiment(data, source="e.toml", base=tmp_path)


def test_options_parse(tmp_path):
    import tomllib

    g = tmp_path / "g.ttl"
    g.write_text("")
    data = tomllib.loads(TOML.format(graph=g, plant='address = "127.0.0.1:47808"\n'
                                                    'priority = 10\nstaleness_s = 600'))
    exp = parse_experiment(data, source="e.toml", base=tmp_path)
    assert exp.plant.kind == "bacnet"
    assert exp.plant.options == {"address": "127.0.0.1:47808", "priority": 10,
                                 "staleness_s": 600.0}


def test_a_device_at_its_own_speed(shared_data, setup):
    """``serve --speed``: the device steps by itself (600 x real time: 0.5 s per step); the
    plant with clock = "device" writes its commands and waits for the device's time."""
    with thread_device(rc_plant(shared_data), setup, speed=600.0) as dev, \
            _plant(setup, dev.address, clock="device") as pl:
        t0 = pl.reset().extras["device_time_s"]  # wherever the device's clock is
        m = pl.step(q_hvac=0.0, command=Command(u=(0.0, 0.0, 0.0, 1.0)))
        assert m.extras["device_time_s"] >= t0 + 300.0
        m = pl.step(q_hvac=0.0, command=Command(u=(0.0, 0.0, 0.0, 1.0)))
        assert m.extras["device_time_s"] >= t0 + 600.0
        assert float(dev._objects["u:3"].presentValue) == 100.0
        from semantic_mpc.field.bacnet_client import FieldIOError

        with pytest.raises(FieldIOError, match="write-access-denied"):
            pl._client.write("analog-output,1", float(dev.k + 1))  # no advance at own speed


def test_a_device_without_the_multiple_services(shared_data, setup, caplog):
    """A device that rejects ReadPropertyMultiple and WritePropertyMultiple (unrecognized
    service): the plant falls back to one request per object, with the same results."""
    gain = np.array([a.efficiency * a.q_max for a in setup.actuators])
    with thread_device(rc_plant(shared_data), setup) as dev, rc_plant(shared_data) as ref:
        dev.app.do_ReadPropertyMultipleRequest = None  # bacpypes3 then rejects the service
        dev.app.do_WritePropertyMultipleRequest = None
        with _plant(setup, dev.address) as pl:
            ref.reset()
            with caplog.at_level("INFO", logger="semantic_mpc.field.bacnet_client"):
                pl.reset()
                for k in range(3):
                    u = _commands(k)
                    m_ref = ref.step(q_hvac=float(gain @ u), q_int=150.0)
                    m = pl.step(q_hvac=0.0, q_int=150.0, command=Command(u=tuple(u)))
                    assert m.t_zone == pytest.approx(m_ref.t_zone, abs=1e-5)
            assert pl._client._rpm is False and pl._client._wpm is False
        assert float(dev._objects["u:0"].presentValue) == 0.0  # relinquished one by one
    assert any("no ReadPropertyMultiple" in r.getMessage() for r in caplog.records)
