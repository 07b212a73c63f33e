"""The run report reads as a person wants it: KPI names with units, "—" for missing values,
the headline in a sentence, the tariff's currency, the operator page's figures."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from semantic_mpc.loop.report import headline, kpi_label, write_report

from .conftest import TwoNodePlant


def test_headline_sentence() -> None:
    k = {"mpc": {"cost_eur": 12.02, "tdis_occupied_kh": 0.4},
         "rbc-tuned": {"cost_eur": 12.41, "tdis_occupied_kh": 0.2},
         "rbc-paper": {"cost_eur": 15.0, "tdis_occupied_kh": 9.0}}
    assert headline(k, currency="USD") == (
        "mpc: 3.1 % cheaper than rbc-tuned (12.02 against 12.41 USD) at 0.2 K·h more occupied "
        "discomfort (0.4 against 0.2 K·h).")
    k["mpc"]["cost_eur"] = 13.0
    assert headline({"mpc": k["mpc"], "rbc-setback": k["rbc-tuned"]}).startswith(
        "mpc: 4.8 % dearer than rbc-setback")
    assert headline({"mpc": k["mpc"]}) == ""
    assert headline({"mpc": {"cost_eur": None}, "rbc-paper": k["rbc-paper"]}) == ""


def test_kpi_labels() -> None:
    assert kpi_label("tdis_occupied_kh") == "occupied discomfort [K·h]"
    assert kpi_label("cost_eur", currency="USD") == "energy cost [USD]"
    assert kpi_label("energy_kwh_m2") == "purchased energy per floor area [kWh/m²]"
    assert kpi_label("si_count") == "identifications"


@pytest.mark.slow
def test_report_of_two_runs(loop_setup, tmp_path: Path) -> None:
    from semantic_mpc.control.options import parse_options
    from semantic_mpc.loop.closed_loop import run_closed_loop
    from semantic_mpc.loop.experiment import PRESETS, ControllerConfig

    start = pd.Timestamp("2018-07-02T00:00:00Z")
    runs = {}
    for name in ("mpc", "rbc-setback"):
        family, preset = PRESETS["mpc-1r1c" if name == "mpc" else name]  # the 1R1C setup
        c = ControllerConfig(name=name, kind=name, family=family,
                             options=parse_options(family, preset, where=name))
        runs[name] = run_closed_loop(
            setup=loop_setup, controller=c, timeseries=f"duckdb:{tmp_path / name}.duckdb",
            start=start, end=start + pd.Timedelta(hours=18), out=tmp_path / name,
            plant=lambda **kw: TwoNodePlant(loop_setup, **kw))
        assert runs[name].success, runs[name].message
    rep = write_report(tmp_path, runs=runs, summary={"cost_vs_rbc_setback": 0.05,
                                                     "tdis_vs_rbc_paper": None},
                       currency="USD")
    page = rep.path.read_text(encoding="utf-8")
    assert "energy cost [USD]" in page and "occupied discomfort [K·h]" in page
    assert ">tdis_occupied_kh<" not in page and ">None<" not in page
    assert "cost saving of mpc against rbc-setback: <b>5.0 %</b>" in page
    assert "discomfort reduction of mpc against rbc-paper: <b>—</b>" in page
    assert "% cheaper than rbc-setback" in page or "% dearer than rbc-setback" in page
    assert "Plotly.newPlot('fig-temperature'" in page and "Plotly.newPlot('fig-theta'" in page
    assert (tmp_path / "plotly.min.js").stat().st_size > 1_000_000
    assert (tmp_path / "trigger.png").is_file()
    assert "cdn" not in page.lower()
