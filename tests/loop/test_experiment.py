"""The experiment file: parsing, presets, and errors that name the file and the key."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from semantic_mpc.errors import ConfigError
from semantic_mpc.loop.experiment import OURS, PRESETS, load_experiment, parse_experiment
from semantic_mpc.loop.presets import (
    DEMO_TOML,
    EXAMPLES_DIR,
    REPRODUCE_RC_TOML,
    REPRODUCE_TOML,
    demo_experiment,
    reproduce_experiment,
)

MINIMAL = """
name = "t"
[building]
graph = "g.ttl"
zone = "Z"
[period]
start = "2018-07-01T00:00:00Z"
end = "2018-07-02T00:00:00Z"
[plant]
kind = "rc"
weather = "w.epw"
[controllers.mpc]
"""


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "g.ttl").write_text("", encoding="utf-8")
    (tmp_path / "w.epw").write_text("", encoding="utf-8")
    return tmp_path


def write(folder: Path, text: str) -> Path:
    p = folder / "e.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_minimal_file_parses_with_defaults(folder: Path):
    exp = load_experiment(write(folder, MINIMAL))
    assert exp.period.steps == 288 and exp.period.dt == 300.0
    assert exp.building.graph == (folder / "g.ttl").resolve()
    (c,) = exp.controllers
    assert c.name == "mpc" and c.family == "mpc"
    # None: the graph's settings (solar input) reach the controller; the preset states the
    # two-state model and the back-off chosen for it
    assert c.options.solar_input is None and c.options.back_off == OURS["back_off"]
    assert c.options.model == "2state" and c.options.offset_free
    assert c.options.capacity_mode == "effective" and c.options.si_mode == "event-relative"
    legacy = PRESETS["mpc-1r1c"][1]
    assert legacy == {"model": "1r1c", "move_penalty": 0.0}  # the graph's back-off, SI after N_s
    assert exp.stores.resolve(Path("/o")).timeseries == "duckdb:/o/ts"


def test_presets_paper_settings():
    fam, opts = PRESETS["mpc-paper"]
    assert fam == "mpc"
    assert opts == {"model": "1r1c", "solar_input": "ghi", "capacity_mode": "total",
                    "si_mode": "event", "threshold": 0.1, "back_off": 0.0, "move_penalty": 0.0}
    assert PRESETS["mpc-fixed"][1]["si_mode"] == "never"
    assert PRESETS["mpc-every-step"][1]["si_mode"] == "every_step"


def test_named_controller_with_kind_and_overrides(folder: Path):
    text = MINIMAL + '[controllers.mine]\nkind = "mpc-paper"\nthreshold = 0.3\n'
    exp = load_experiment(write(folder, text))
    c = exp.controller("mine")
    assert c.kind == "mpc-paper" and c.options.threshold == 0.3
    assert c.options.solar_input == "ghi"


@pytest.mark.parametrize("patch, match", [
    ("bogus = 1\n", r"e\.toml: bogus: unknown key"),
    ("[stores]\ngraf = 'x'\n", r"stores\.graf: unknown key"),
    ("[controllers.mpc2]\nkind = 'nope'\n", r"controllers\.mpc2\.kind: unknown controller 'nope'"),
    ("[controllers.mpc-fixed]\nwobble = 1\n",
     r"controllers\.mpc-fixed\.wobble: unknown option for a mpc controller"),
    ("[controllers.rbc-paper]\nback_off = 1\n",
     r"controllers\.rbc-paper\.back_off: unknown option for a rbc controller"),
    ("[controllers.x]\nkind = 'mpc'\nsi_mode = 'sometimes'\n",
     r"controllers\.x\.si_mode: expected one of \['event'"),
    ("[controllers.x]\nkind = 'mpc'\nsi_mode = 'periodic'\n", r"controllers\.x\.period_h: si_mode"),
    ("[controllers.x]\nkind = 'mpc'\nthreshold = -1\n", r"controllers\.x\.threshold: expected a"),
])
def test_errors_name_the_key(folder: Path, patch: str, match: str):
    text = (patch + MINIMAL) if not patch.startswith("[") else (MINIMAL + patch)
    with pytest.raises(ConfigError, match=match):
        load_experiment(write(folder, text))


def test_missing_files_and_tables(folder: Path):
    with pytest.raises(ConfigError, match=r"nope\.toml: experiment file not found"):
        load_experiment(folder / "nope.toml")
    with pytest.raises(ConfigError, match=r"building\.graph: file not found: .*missing\.ttl"):
        load_experiment(write(folder, MINIMAL.replace("g.ttl", "missing.ttl")))
    with pytest.raises(ConfigError, match=r"plant\.weather: file not found"):
        load_experiment(write(folder, MINIMAL.replace("w.epw", "x.epw")))
    data = tomllib.loads(MINIMAL)
    del data["period"]
    with pytest.raises(ConfigError, match=r"x\.toml: period: missing table"):
        parse_experiment(data, source="x.toml", base=folder)
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_experiment(write(folder, "name = \n"))
    with pytest.raises(ConfigError, match=r"controllers: missing table"):
        load_experiment(write(folder, MINIMAL.replace("[controllers.mpc]", "")))


def test_period_and_building_checks(folder: Path):
    with pytest.raises(ConfigError, match=r"period\.start: .* has no time zone"):
        load_experiment(write(folder, MINIMAL.replace("2018-07-01T00:00:00Z",
                                                      "2018-07-01T00:00:00")))
    with pytest.raises(ConfigError, match=r"period\.end: .* is not after period\.start"):
        load_experiment(write(folder, MINIMAL.replace("2018-07-02", "2018-06-02")))
    bad = MINIMAL.replace('graph = "g.ttl"', 'graph = "g.ttl"\nifc = "g.ttl"')
    with pytest.raises(ConfigError, match=r"building: give exactly one of"):
        load_experiment(write(folder, bad))
    gen = MINIMAL.replace('graph = "g.ttl"', 'generate = { case = "600" }')
    with pytest.raises(ConfigError, match=r"building\.spec: missing key"):
        load_experiment(write(folder, gen))
    with pytest.raises(ConfigError, match=r"uses \$\{shared\} but no shared data folder"):
        parse_experiment(tomllib.loads(MINIMAL.replace('"w.epw"', '"${shared}/w.epw"')),
                         base=folder, shared=None)
    with pytest.raises(ConfigError, match=r"stores\.timeseries: unsupported time-series"):
        load_experiment(write(folder, MINIMAL + '[stores]\ntimeseries = "sqlite:x"\n'))
    assert load_experiment(write(folder, MINIMAL)).building.space_boundaries is True
    (folder / "h.ifc").write_text("", encoding="utf-8")
    ifc = MINIMAL.replace('graph = "g.ttl"', 'ifc = "h.ifc"\nspec = "g.ttl"')
    exp = load_experiment(write(folder, ifc.replace('zone = "Z"',
                                                    'zone = "Z"\nspace_boundaries = false')))
    assert exp.building.space_boundaries is False
    with pytest.raises(ConfigError, match=r"building\.space_boundaries: expected true"):
        load_experiment(write(folder, ifc.replace('zone = "Z"',
                                                  'zone = "Z"\nspace_boundaries = "no"')))
    with pytest.raises(ConfigError, match=r"building\.space_boundaries: applies to a given "):
        load_experiment(write(folder, MINIMAL.replace('zone = "Z"',
                                                      'zone = "Z"\nspace_boundaries = false')))


def test_examples_equal_the_embedded_presets():
    # the repository's examples/ links to the shipped package data: one copy of each file
    root = Path(__file__).resolve().parents[2]
    for name, text in (("demo.toml", DEMO_TOML), ("reproduce.toml", REPRODUCE_TOML),
                       ("reproduce-rc.toml", REPRODUCE_RC_TOML)):
        assert (root / "examples" / name).resolve() == (EXAMPLES_DIR / name).resolve()
        assert (EXAMPLES_DIR / name).read_text(encoding="utf-8") == text


def test_demo_experiment_uses_only_shipped_data():
    exp = demo_experiment()
    assert [c.name for c in exp.controllers] == ["mpc", "mpc-1r1c", "rbc-paper",
                                                "rbc-setback", "rbc-tuned"]
    assert exp.controller("rbc-tuned").options.tune
    assert exp.plant.options["weather"] is not None
    assert exp.plant.options["weather"].name == "USA_CO_Denver-Aurora-Buckley.AFB.724695_TMY3.epw"
    assert "shared" not in str(exp.plant.options["weather"])
    assert exp.period.steps == 8928


def test_reproduce_experiment(shared: Path):
    exp = reproduce_experiment(shared)
    assert [c.name for c in exp.controllers] == ["mpc-paper", "mpc", "mpc-1r1c",
                                                "mpc-every-step", "mpc-fixed", "rbc-paper",
                                                "rbc-setback", "rbc-tuned"]
    assert exp.plant.options["weather"] == shared / "data/weather/DEU_Stuttgart.107380_IWEC.epw"
    assert exp.forecasts["price"].endswith("de_dayahead_2018_hourly.csv")
    with pytest.raises(ConfigError, match="--shared: .* has no data/ folder"):
        reproduce_experiment(shared / "data")


def test_reproduce_experiment_on_the_rc_plant(shared: Path):
    ep = reproduce_experiment(shared)
    rc = reproduce_experiment(shared, plant="rc")
    assert rc.plant.kind == "rc" and ep.plant.kind == "energyplus"
    assert [c.name for c in rc.controllers] == ["mpc-oracle", "mpc", "rbc-setback", "rbc-tuned",
                                                "rbc-paper"]
    assert rc.controller("mpc-oracle").family == "oracle"
    # the same month, weather, prices and gains as the EnergyPlus reproduction
    assert rc.period == ep.period and rc.forecasts == ep.forecasts
    assert rc.plant.options["weather"] == ep.plant.options["weather"]
    assert rc.plant.options["internal_gains"] == ep.plant.options["internal_gains"]
    with pytest.raises(ConfigError, match=r"--plant: expected one of \['energyplus', 'rc'\]"):
        reproduce_experiment(shared, plant="fmu")


def test_back_off_quantile_spec(folder: Path):
    exp = load_experiment(write(folder, MINIMAL + '[controllers.q]\nkind = "mpc"\n'
                                                  'back_off = "quantile:0.9"\n'))
    assert exp.controller("q").options.back_off == "quantile:0.9"
    with pytest.raises(ConfigError, match=r"controllers\.q\.back_off: expected a margin in K, "
                                          r"'quantile:Q' or 'horizon:Q'"):
        load_experiment(write(folder, MINIMAL + '[controllers.q]\nkind = "mpc"\n'
                                                'back_off = "median"\n'))
