"""The project configuration: every ConfigError message is pinned here."""

from __future__ import annotations

from pathlib import Path

import pytest

from semantic_mpc.config import (
    GraphURL,
    TimeseriesURL,
    load_config,
    parse_graph_url,
    parse_timeseries_url,
)
from semantic_mpc.errors import ConfigError, SemanticMPCError


def _write(tmp_path: Path, text: str, name: str = "semantic-mpc.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_valid_config_resolves_relative_paths(tmp_path) -> None:
    path = _write(tmp_path, 'graph = "oxigraph:./data/graph"\n'
                            'timeseries = "duckdb:data/ts.duckdb"\n'
                            '[influxdb]\ntoken = "abc"\ntimeout = 2.5\nbatch_size = 5000\n'
                            'retries = 0\n')
    cfg = load_config(path)
    assert cfg.graph == GraphURL(kind="oxigraph", location=str(tmp_path / "data" / "graph"))
    assert cfg.timeseries == TimeseriesURL(kind="duckdb",
                                           location=str(tmp_path / "data" / "ts.duckdb"))
    assert cfg.influxdb == {"token": "abc", "timeout": 2.5, "batch_size": 5000, "retries": 0}
    assert cfg.path == path


def test_memory_stores_and_influx_url_are_kept(tmp_path) -> None:
    cfg = load_config(_write(tmp_path, 'graph = "oxigraph::memory:"\n'
                                       'timeseries = "influxdb://db.example:8087/bldg"\n'))
    assert cfg.graph.location == ":memory:"
    assert cfg.timeseries == TimeseriesURL(kind="influxdb", host="db.example", port=8087,
                                           database="bldg")
    cfg = load_config(_write(tmp_path, 'graph = "http://localhost:7878/query"\n'
                                       'timeseries = "duckdb::memory:"\n'))
    assert cfg.graph == GraphURL(kind="sparql", location="http://localhost:7878/query")
    assert cfg.timeseries.location == ":memory:"


def test_missing_file(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"nope\.toml: configuration file not found"):
        load_config(tmp_path / "nope.toml")


def test_toml_syntax_error_names_the_line(tmp_path) -> None:
    path = _write(tmp_path, 'graph = "oxigraph::memory:"\ntimeseries = \n')
    with pytest.raises(ConfigError, match=r"semantic-mpc\.toml: invalid TOML: .*line 2"):
        load_config(path)


def test_not_utf8(tmp_path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes('graph = "oxigraph:gr\xe4ph"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match=r"latin1\.toml: not UTF-8 text"):
        load_config(path)


def test_unknown_key(tmp_path) -> None:
    path = _write(tmp_path, 'graph = "oxigraph::memory:"\ntimeseries = "duckdb::memory:"\n'
                            'timeserie = "duckdb:x"\n')
    with pytest.raises(ConfigError, match=r"semantic-mpc\.toml: unknown key 'timeserie'; "
                                          r"expected keys: graph, influxdb, services, timeseries"):
        load_config(path)


def test_unknown_influxdb_key(tmp_path) -> None:
    path = _write(tmp_path, 'graph = "oxigraph::memory:"\ntimeseries = "duckdb::memory:"\n'
                            '[influxdb]\ntokn = "x"\n')
    with pytest.raises(ConfigError, match=r"unknown key 'influxdb\.tokn'; expected keys: "
                                          r"batch_size, password, retries, timeout, token, "
                                          r"username"):
        load_config(path)


@pytest.mark.parametrize(("table", "match"), [
    ('timeout = -1', r"influxdb\.timeout must be a number of seconds > 0, got -1"),
    ('batch_size = "big"', r"influxdb\.batch_size must be an integer > 0, got 'big'"),
    ('retries = true', r"influxdb\.retries must be an integer >= 0, got True"),
    ('token = 42', r"influxdb\.token must be a string, got 42"),
])
def test_bad_influxdb_values(tmp_path, table: str, match: str) -> None:
    path = _write(tmp_path, 'graph = "oxigraph::memory:"\ntimeseries = "duckdb::memory:"\n'
                            f'[influxdb]\n{table}\n')
    with pytest.raises(ConfigError, match=match):
        load_config(path)


def test_influxdb_must_be_a_table(tmp_path) -> None:
    path = _write(tmp_path, 'graph = "oxigraph::memory:"\ntimeseries = "duckdb::memory:"\n'
                            'influxdb = "x"\n')
    with pytest.raises(ConfigError, match=r"\[influxdb\] must be a table"):
        load_config(path)


def test_missing_and_non_string_keys(tmp_path) -> None:
    with pytest.raises(ConfigError, match="missing key 'timeseries'"):
        load_config(_write(tmp_path, 'graph = "oxigraph::memory:"\n'))
    with pytest.raises(ConfigError, match="key 'graph' must be a string URL, got int"):
        load_config(_write(tmp_path, 'graph = 3\ntimeseries = "duckdb::memory:"\n'))


def test_bad_urls_in_file_name_file_and_key(tmp_path) -> None:
    path = _write(tmp_path, 'graph = "oxigraph::memory:"\ntimeseries = "influxdb://h:1/"\n')
    with pytest.raises(ConfigError, match=r"semantic-mpc\.toml: timeseries: 'influxdb://h:1/' "
                                          r"names no database"):
        load_config(path)
    path = _write(tmp_path, 'graph = "ftp://x/y"\ntimeseries = "duckdb::memory:"\n')
    with pytest.raises(ConfigError, match=r"semantic-mpc\.toml: graph: unsupported graph store "
                                          r"URL 'ftp://x/y'"):
        load_config(path)


@pytest.mark.parametrize(("url", "match"), [
    ("", r"timeseries: expected a time-series store URL such as 'duckdb:\./ts\.duckdb'"),
    ("duckdb:", r"timeseries: 'duckdb:' needs a path or ':memory:', got 'duckdb:'"),
    ("influxdb:///db", r"timeseries: 'influxdb:///db' has no host"),
    ("influxdb://h:99999/db", r"timeseries: 'influxdb://h:99999/db' has an invalid port"),
    ("influxdb://h:abc/db", r"timeseries: 'influxdb://h:abc/db' has an invalid port"),
    ("influxdb://h:8086", r"timeseries: 'influxdb://h:8086' names no database"),
    ("influxdb://h:8086/a/b", r"names no database; expected 'influxdb://HOST:PORT/DB'"),
    ("influxdb://h:8086/db?token=x", r"'influxdb://h:8086/db\?token=x' carries a query or "
                                     r"fragment, which is not used; put options in the "
                                     r"\[influxdb\] table"),
    ("postgres://h/db", r"timeseries: unsupported time-series store URL 'postgres://h/db'; "
                        r"expected 'duckdb:PATH', 'duckdb::memory:' or 'influxdb://HOST:PORT/DB'"),
])
def test_bad_timeseries_urls(url: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_timeseries_url(url)


@pytest.mark.parametrize(("url", "match"), [
    ("", r"graph: expected a graph store URL"),
    ("oxigraph:", r"graph: 'oxigraph:' needs a path or ':memory:'"),
    ("http://", r"graph: unsupported graph store URL 'http://'"),
])
def test_bad_graph_urls(url: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_graph_url(url)


def test_influxdb_url_with_credentials_and_https() -> None:
    u = parse_timeseries_url("influxdbs://al%40ice:p%3Aw@Host.example/my%20db")
    assert u == TimeseriesURL(kind="influxdb", host="host.example", port=8086,
                              database="my db", scheme="https", username="al@ice",
                              password="p:w")


def test_argument_name_is_used_and_error_is_a_value_error() -> None:
    with pytest.raises(ConfigError, match=r"--store: unsupported") as info:
        parse_timeseries_url("x", argument="--store")
    assert isinstance(info.value, ValueError) and isinstance(info.value, SemanticMPCError)


def test_services_table(tmp_path) -> None:
    path = _write(tmp_path, 'graph = "oxigraph:g"\ntimeseries = "duckdb:ts.duckdb"\n'
                            '[services]\ntoken = "0123456789abcdef"\nprotect_reads = true\n'
                            'max_body_bytes = 1024\nstate_dir = "state"\n')
    cfg = load_config(path)
    assert cfg.services.token == "0123456789abcdef" and cfg.services.protect_reads
    assert cfg.services.max_body_bytes == 1024
    assert cfg.services.state_dir == (tmp_path / "state").resolve()
    assert cfg.graph_url == f"oxigraph:{(tmp_path / 'g').resolve()}"
    assert cfg.timeseries_url == f"duckdb:{(tmp_path / 'ts.duckdb').resolve()}"
    assert "0123456789abcdef" not in repr(cfg)


@pytest.mark.parametrize(("body", "match"), [
    ('token = "short"', r"services\.token must be a string of at least 16"),
    ('protect_reads = "yes"', r"services\.protect_reads must be true or false, got 'yes'"),
    ('max_body_bytes = 10', r"services\.max_body_bytes must be an integer in \[256, "),
    ('state_dir = 3', r"services\.state_dir must be a folder path, got 3"),
    ('tokens = "x"', r"unknown key 'services\.tokens'; expected keys: bacnet_local_address, "
                     r"bacnet_priority, boptest_testid, boptest_url, data_dir, "),
    ('url = "localhost:8000"', r"services\.url must be an http\(s\) URL such as "
                               r"'http://127\.0\.0\.1:8000', got 'localhost:8000'"),
    ('bacnet_priority = 0', r"services\.bacnet_priority must be an integer 1\.\.16"),
    ('bacnet_local_address = "x"', r"services\.bacnet_local_address must be HOST:PORT"),
    ('boptest_url = "http://127.0.0.1:5000"',
     r"services\.boptest_url and services\.boptest_testid go together"),
    ('boptest_url = "http://h:5000"\nboptest_testid = "a/b"',
     r"services\.boptest_testid must be a BOPTEST test id, got 'a/b'"),
])
def test_services_errors(tmp_path, body, match) -> None:
    path = _write(tmp_path, f'graph = "oxigraph:g"\ntimeseries = "duckdb:t"\n[services]\n{body}\n')
    with pytest.raises(ConfigError, match=match):
        load_config(path)
