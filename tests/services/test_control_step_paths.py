"""``semantic-mpc control step``: through the services when ``services.url`` is configured
(forwarded with the standard library), falling back to the stores when that URL refuses the
connection; ``--local`` opens the stores; an explicit ``--url`` that refuses is an error."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd

from semantic_mpc.cli import main

from .conftest import ZONE, free_port, make_env, start_server, stop_server

T0 = pd.Timestamp("2018-07-02T18:00:00Z")


def _sample(env, t: pd.Timestamp, value: float) -> None:
    from semantic_mpc.timeseries import open_timeseries_store

    with open_timeseries_store(env.timeseries) as store:
        store.write(pd.DataFrame({"timeseries_id": ["LR101.TR21"], "timestamp": [t],
                                  "value": [value]}))


def test_refused_url_falls_back_to_the_stores(tmp_path: Path, graph_dir: Path, capsys,
                                              monkeypatch):
    env = make_env(tmp_path / "p", graph_dir, url=f'"http://127.0.0.1:{free_port()}"')
    _sample(env, T0, 25.5)
    monkeypatch.chdir(env.root)  # the command as written: ./semantic-mpc.toml
    assert main(["control", "step", "--zone", ZONE, "--json"]) == 0
    cap = capsys.readouterr()
    assert "refused the connection; stepping on the stores instead" in cap.err
    d = json.loads(cap.out)
    assert d["t_zone"] == 25.5 and d["status"] == "optimal" and len(d["u"]) == 4
    url = f"http://127.0.0.1:{free_port()}"
    assert main(["control", "step", "--zone", ZONE, "--url", url]) == 1
    assert "connection refused (is 'semantic-mpc serve api' running?)" in capsys.readouterr().err


def test_configured_url_steps_through_the_running_services(tmp_path: Path, graph_dir: Path,
                                                           capsys, monkeypatch):
    port = free_port()
    env = make_env(tmp_path / "p", graph_dir, url=f'"http://127.0.0.1:{port}"')
    _sample(env, T0, 26.0)
    server = start_server(env.config, port)
    try:
        monkeypatch.chdir(env.root)
        assert main(["control", "step", "--zone", ZONE, "--json"]) == 0
        cap = capsys.readouterr()
        assert "refused" not in cap.err
        d = json.loads(cap.out)
        assert d["t_zone"] == 26.0 and d["k"] == 0 and not d["replayed"]
        # the server answered it: the same step again is its recorded answer
        assert main(["control", "step", "--zone", ZONE, "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["replayed"]
        # a bad zone comes back as the service's one-line 404
        assert main(["control", "step", "--zone", "Nope", "--json"]) == 1
        assert "404: zone 'Nope' not found" in capsys.readouterr().err
    finally:
        stop_server(server)
    assert os.path.isdir(env.state_dir)
