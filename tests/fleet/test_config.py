"""The fleet file: pairs from buildings and grids, every error named (file, key, building)."""

from __future__ import annotations

from pathlib import Path

import pytest

from semantic_mpc.errors import ConfigError
from semantic_mpc.fleet import load_fleet, pair_id, parse_fleet
from semantic_mpc.loop.presets import EXAMPLES_DIR
from tests.fleet.conftest import building, fleet_text

ROOT = Path(__file__).resolve().parents[2]
JULY = ("2018-07-02T07:00:00Z", "2018-07-04T07:00:00Z")


def test_fleet_small_has_eight_pairs_of_one_week():
    fleet = load_fleet(ROOT / "examples" / "fleet-small.toml")
    assert len(fleet.pairs) == 8 and len(fleet.buildings) == 4
    assert {p.controller for p in fleet.pairs} == {"mpc", "rbc-tuned"}
    assert all(p.error is None for p in fleet.pairs)
    for b in fleet.buildings:
        e = b.experiment
        assert e is not None and e.plant.kind == "rc"
        assert (e.period.end - e.period.start).total_seconds() == 7 * 86400
        assert e.period.start.hour == 7 and e.period.start.day == 1
    assert [b.name for b in fleet.buildings] == [f"600-denver-2018-0{m}" for m in (6, 7, 8, 9)]
    assert fleet.baseline == "rbc-tuned" and fleet.retries == 2


def test_buildings_list_subset_and_placeholders(write_fleet):
    text = fleet_text(building("a", *JULY, controllers=["mpc"]), building("b", *JULY))
    fleet = load_fleet(write_fleet(text.replace('zone = "BESTEST_case600"',
                                                'zone = "BESTEST_case{case}"')))
    assert [p.name for p in fleet.pairs] == ["a/mpc", "b/mpc", "b/rbc-setback"]
    assert fleet.building("a").experiment.building.zone == "BESTEST_case600"
    assert pair_id("b", "rbc-setback") == "b__rbc-setback"
    assert pair_id("house 1/x", "mpc") == "house_1_x__mpc"


def _parse(text: str, tmp_path: Path):
    import tomllib

    return parse_fleet(tomllib.loads(text), source="f.toml", base=tmp_path)


@pytest.mark.parametrize("edit, match", [
    (lambda t: "bogus = 1\n" + t, r"f.toml: bogus: unknown key"),
    (lambda t: t.replace("[controllers.mpc]", "[controllers.mpc]\n[grid]\nmonths = ['2018-7']"),
     r"f.toml: grid.months: expected months as 'YYYY-MM', got '2018-7'"),
    (lambda t: t + building("a", *JULY), r"f.toml: buildings\[1\]: two buildings are named 'a'"),
    (lambda t: t.replace("seed = 1", "seed = 1\nbaseline = 'rbc-paper'"),
     r"f.toml: baseline: 'rbc-paper' is not in \[controllers\]"),
    (lambda t: t.replace("[defaults]", "[stores]\ngraph = 'oxigraph::memory:'\n[defaults]"),
     r"f.toml: stores.graph: an in-memory graph store cannot be shared"),
    (lambda t: t.replace("seed = 1", "seed = 1\nretries = -1"),
     r"f.toml: retries: expected a non-negative integer, got -1"),
    (lambda t: t.replace('name = "a"', 'name = "a"\ncolour = "red"'),
     r"f.toml: buildings\[0\].colour: unknown key"),
])
def test_fleet_errors_name_file_and_key(tmp_path: Path, edit, match):
    text = fleet_text(building("a", *JULY))
    with pytest.raises(ConfigError, match=match):
        _parse(edit(text), tmp_path)


def test_a_bad_building_or_controller_fails_only_its_pairs(tmp_path: Path):
    text = fleet_text(building("ok", *JULY),
                      building("late", JULY[1], JULY[0]),
                      building("sub", *JULY, controllers=["mpc", "nope"]))
    fleet = _parse(text, tmp_path)
    err = {p.name: p.error for p in fleet.pairs}
    assert err["ok/mpc"] is None and err["ok/rbc-setback"] is None
    assert err["late/mpc"].startswith("f.toml: buildings[1] (late): period.end: ")
    assert "is not after period.start" in err["late/rbc-setback"]
    assert err["sub/mpc"] == ("f.toml: buildings[2] (sub): controllers: 'nope' is not in "
                              "[controllers] (['mpc', 'rbc-setback'])")


def test_missing_fleet_file(tmp_path: Path):
    with pytest.raises(ConfigError, match=r"missing.toml: fleet file not found"):
        load_fleet(tmp_path / "missing.toml")
    assert (EXAMPLES_DIR / "bestest600" / "spec.toml").is_file()
