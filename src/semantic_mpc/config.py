"""The project configuration: one TOML file naming the stores.

Example ``semantic-mpc.toml``::

    graph = "oxigraph:./data/graph"            # or "oxigraph::memory:", or an http(s) SPARQL endpoint
    timeseries = "duckdb:./data/ts.duckdb"     # or "duckdb::memory:", or "influxdb://host:8086/db"

    [influxdb]                                 # optional credentials for an InfluxDB store
    token = "..."                              # or username / password

    [services]                                 # optional: ``semantic-mpc serve api``
    token = "..."                              # bearer token for every write (>= 16 characters)
    protect_reads = false                      # true: reads need the token too
    max_body_bytes = 65536                     # larger request bodies get 413
    state_dir = "./state"                      # the MPC service's per-zone state files
    data_dir = "."                             # relative forecast sources in the graph
    url = "http://127.0.0.1:8000"              # the running services: ``control step`` goes
                                               # through them (the server holds the stores)
    bacnet_priority = 8                        # field writes to BACnet devices the graph names
    bacnet_local_address = "0.0.0.0:47808"     # the services' own BACnet/IP address
    boptest_url = "http://127.0.0.1:5000"      # field writes to a BOPTEST test case ...
    boptest_testid = "..."                     # ... this running test (``/advance``)

Store URLs are parsed here (:func:`parse_graph_url`, :func:`parse_timeseries_url`) so that every
entry point rejects a bad one with the same message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit

from semantic_mpc._toml import load_toml
from semantic_mpc.errors import ConfigError

__all__ = [
    "GraphURL",
    "ProjectConfig",
    "ServicesConfig",
    "TimeseriesURL",
    "load_config",
    "parse_graph_url",
    "parse_timeseries_url",
]

_TOP_KEYS = {"graph", "timeseries", "influxdb", "services"}
_SERVICES_KEYS = {"token", "protect_reads", "max_body_bytes", "state_dir", "data_dir", "url",
                  "bacnet_priority", "bacnet_local_address", "boptest_url", "boptest_testid"}
_INFLUX_KEYS = {"token", "username", "password", "timeout", "batch_size", "retries"}
_INFLUX_TYPES: dict[str, type | tuple[type, ...]] = {
    "token": str, "username": str, "password": str, "timeout": (int, float),
    "batch_size": int, "retries": int}
_INFLUX_EXPECT = {
    "token": "a string", "username": "a string", "password": "a string",
    "timeout": "a number of seconds > 0", "batch_size": "an integer > 0",
    "retries": "an integer >= 0"}


@dataclass(frozen=True, kw_only=True)
class GraphURL:
    """A parsed graph-store URL: ``kind`` is ``"oxigraph"`` or ``"sparql"``."""

    kind: str
    location: str  # a path, ":memory:", or the endpoint URL


@dataclass(frozen=True, kw_only=True)
class TimeseriesURL:
    """A parsed time-series-store URL: ``kind`` is ``"duckdb"`` or ``"influxdb"``."""

    kind: str
    location: str = ""  # duckdb: path or ":memory:"
    host: str = ""
    port: int = 8086
    database: str = ""
    scheme: str = "http"
    username: str | None = None
    password: str | None = None


def _embedded_location(url: str, prefix: str, argument: str) -> str | None:
    """The path after an embedded store's ``prefix`` (``oxigraph:``, ``duckdb:``); None when
    ``url`` does not start with it."""
    if not url.startswith(prefix):
        return None
    location = url[len(prefix):]
    if not location:
        raise ConfigError(f"{argument}: '{prefix}' needs a path or ':memory:', got {url!r}")
    return location


def parse_graph_url(url: str, *, argument: str = "graph") -> GraphURL:
    """Parse ``oxigraph:PATH``, ``oxigraph::memory:`` or an ``http(s)://`` SPARQL endpoint."""
    if not isinstance(url, str) or not url.strip():
        raise ConfigError(f"{argument}: expected a graph store URL such as 'oxigraph:./graph' or "
                          f"'http://host:port/sparql', got {url!r}")
    location = _embedded_location(url, "oxigraph:", argument)
    if location is not None:
        return GraphURL(kind="oxigraph", location=location)
    parts = urlsplit(url)
    if parts.scheme in ("http", "https") and parts.netloc:
        return GraphURL(kind="sparql", location=url)
    raise ConfigError(f"{argument}: unsupported graph store URL {url!r}; expected 'oxigraph:PATH', "
                      "'oxigraph::memory:' or an http(s) SPARQL 1.1 endpoint URL")


def parse_timeseries_url(url: str, *, argument: str = "timeseries") -> TimeseriesURL:
    """Parse ``duckdb:PATH``, ``duckdb::memory:`` or ``influxdb://[user:pw@]HOST:PORT/DB``.

    ``influxdbs://`` selects HTTPS.
    """
    if not isinstance(url, str) or not url.strip():
        raise ConfigError(f"{argument}: expected a time-series store URL such as "
                          f"'duckdb:./ts.duckdb' or 'influxdb://localhost:8086/db', got {url!r}")
    location = _embedded_location(url, "duckdb:", argument)
    if location is not None:
        return TimeseriesURL(kind="duckdb", location=location)
    parts = urlsplit(url)
    if parts.scheme in ("influxdb", "influxdbs"):
        if parts.query or parts.fragment:
            raise ConfigError(f"{argument}: {url!r} carries a query or fragment, which is not "
                              "used; put options in the [influxdb] table")
        if not parts.hostname:
            raise ConfigError(f"{argument}: {url!r} has no host; expected "
                              "'influxdb://HOST:PORT/DB'")
        try:
            port = parts.port or 8086
        except ValueError as exc:
            raise ConfigError(f"{argument}: {url!r} has an invalid port ({exc})") from None
        database = unquote(parts.path.lstrip("/"))
        if not database or "/" in database:
            raise ConfigError(f"{argument}: {url!r} names no database; expected "
                              "'influxdb://HOST:PORT/DB'")
        return TimeseriesURL(
            kind="influxdb",
            host=parts.hostname,
            port=port,
            database=database,
            scheme="https" if parts.scheme == "influxdbs" else "http",
            username=unquote(parts.username) if parts.username else None,
            password=unquote(parts.password) if parts.password else None,
        )
    raise ConfigError(f"{argument}: unsupported time-series store URL {url!r}; expected "
                      "'duckdb:PATH', 'duckdb::memory:' or 'influxdb://HOST:PORT/DB'")


@dataclass(frozen=True, kw_only=True)
class ServicesConfig:
    """The ``[services]`` table: the services' bearer ``token`` (None: writes are refused),
    whether reads need it too, the request-body limit [bytes], the folder of the MPC service's
    per-zone state files, the folder relative forecast sources are taken from, the URL of
    the running services (``control step`` steps through them), and the field outputs the
    MPC service writes commands to where the graph says so (BACnet priority and local
    address; a BOPTEST server and running test)."""

    token: str | None = field(default=None, repr=False)
    protect_reads: bool = False
    max_body_bytes: int = 65536
    state_dir: Path | None = None
    data_dir: Path | None = None
    url: str | None = None
    bacnet_priority: int = 8
    bacnet_local_address: str = "127.0.0.1:0"
    boptest_url: str | None = None
    boptest_testid: str | None = None


@dataclass(frozen=True, kw_only=True)
class ProjectConfig:
    """The validated project configuration."""

    graph: GraphURL
    timeseries: TimeseriesURL
    influxdb: dict[str, object] = field(default_factory=dict)
    services: ServicesConfig = field(default_factory=ServicesConfig)
    path: Path | None = None

    @property
    def graph_url(self) -> str:
        """The graph store URL (``oxigraph:PATH`` with the resolved path)."""
        return (f"oxigraph:{self.graph.location}" if self.graph.kind == "oxigraph"
                else self.graph.location)

    @property
    def timeseries_url(self) -> str:
        """The time-series store URL (``duckdb:PATH`` with the resolved path, or the InfluxDB
        URL as written)."""
        if self.timeseries.kind == "duckdb":
            return f"duckdb:{self.timeseries.location}"
        return self._ts_text

    _ts_text: str = field(default="", repr=False)


def _resolve(location: str, base: Path) -> str:
    if location == ":memory:" or Path(location).is_absolute():
        return location
    return str((base / location).resolve())


def load_config(path: str | Path) -> ProjectConfig:
    """Read and validate a project configuration file.

    Raises :class:`ConfigError` naming the file and the key for a missing file, TOML syntax
    errors (with the line), unknown keys, missing keys and bad URLs. Relative store paths are
    taken relative to the file's folder.
    """
    path = Path(path)
    data = load_toml(path, what="configuration file")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(f"{path}: unknown key {unknown[0]!r}; expected keys: "
                          f"{', '.join(sorted(_TOP_KEYS))}")
    for key in ("graph", "timeseries"):
        if key not in data:
            raise ConfigError(f"{path}: missing key {key!r}")
        if not isinstance(data[key], str):
            raise ConfigError(f"{path}: key {key!r} must be a string URL, got "
                              f"{type(data[key]).__name__}")
    graph = parse_graph_url(data["graph"], argument=f"{path}: graph")
    ts = parse_timeseries_url(data["timeseries"], argument=f"{path}: timeseries")
    base = path.resolve().parent
    if graph.kind == "oxigraph":
        graph = GraphURL(kind="oxigraph", location=_resolve(graph.location, base))
    if ts.kind == "duckdb":
        ts = TimeseriesURL(kind="duckdb", location=_resolve(ts.location, base))
    influx = data.get("influxdb", {})
    if not isinstance(influx, dict):
        raise ConfigError(f"{path}: [influxdb] must be a table")
    bad = sorted(set(influx) - _INFLUX_KEYS)
    if bad:
        raise ConfigError(f"{path}: unknown key 'influxdb.{bad[0]}'; expected keys: "
                          f"{', '.join(sorted(_INFLUX_KEYS))}")
    for key, value in influx.items():
        kind = _INFLUX_TYPES[key]
        ok = isinstance(value, kind) and not isinstance(value, bool)
        if ok and key in ("timeout", "batch_size"):
            ok = value > 0
        if ok and key == "retries":
            ok = value >= 0
        if not ok:
            raise ConfigError(f"{path}: influxdb.{key} must be {_INFLUX_EXPECT[key]}, got "
                              f"{value!r}")
    services = _services(data.get("services", {}), path, base)
    return ProjectConfig(graph=graph, timeseries=ts, influxdb=dict(influx), services=services,
                         path=path, _ts_text=data["timeseries"])


def _services(table: object, path: Path, base: Path) -> ServicesConfig:
    """Validate the ``[services]`` table (keys named ``services.KEY`` in every message)."""
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: [services] must be a table")
    bad = sorted(set(table) - _SERVICES_KEYS)
    if bad:
        raise ConfigError(f"{path}: unknown key 'services.{bad[0]}'; expected keys: "
                          f"{', '.join(sorted(_SERVICES_KEYS))}")
    token = table.get("token")
    if token is not None and (not isinstance(token, str) or len(token) < 16
                              or not token.isprintable() or " " in token):
        raise ConfigError(f"{path}: services.token must be a string of at least 16 printable "
                          "characters without spaces")
    reads = table.get("protect_reads", False)
    if not isinstance(reads, bool):
        raise ConfigError(f"{path}: services.protect_reads must be true or false, got {reads!r}")
    limit = table.get("max_body_bytes", 65536)
    if isinstance(limit, bool) or not isinstance(limit, int) or not 256 <= limit <= 64 * 2**20:
        raise ConfigError(f"{path}: services.max_body_bytes must be an integer in "
                          f"[256, {64 * 2**20}], got {limit!r}")
    dirs: dict[str, Path | None] = {}
    for key in ("state_dir", "data_dir"):
        value = table.get(key)
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise ConfigError(f"{path}: services.{key} must be a folder path, got {value!r}")
        dirs[key] = None if value is None else Path(_resolve(value, base))
    urls: dict[str, str | None] = {}
    for key in ("url", "boptest_url"):
        url = table.get(key)
        if url is not None and (not isinstance(url, str) or not url.startswith(("http://",
                                                                                 "https://"))
                                or not urlsplit(url).hostname):
            raise ConfigError(f"{path}: services.{key} must be an http(s) URL such as "
                              f"'http://127.0.0.1:8000', got {url!r}")
        urls[key] = None if url is None else url.rstrip("/")
    prio = table.get("bacnet_priority", 8)
    if isinstance(prio, bool) or not isinstance(prio, int) or not 1 <= prio <= 16:
        raise ConfigError(f"{path}: services.bacnet_priority must be an integer 1..16 (8 = "
                          f"manual operator), got {prio!r}")
    local = table.get("bacnet_local_address", "127.0.0.1:0")
    host, _, port = str(local).rpartition(":")
    if not isinstance(local, str) or not host or not port.isdigit() or int(port) > 65535:
        raise ConfigError(f"{path}: services.bacnet_local_address must be HOST:PORT, got "
                          f"{local!r}")
    testid = table.get("boptest_testid")
    if testid is not None and (not isinstance(testid, str) or not testid.strip()
                               or not testid.isprintable() or "/" in testid):
        raise ConfigError(f"{path}: services.boptest_testid must be a BOPTEST test id, got "
                          f"{testid!r}")
    if (testid is None) != (urls["boptest_url"] is None):
        raise ConfigError(f"{path}: services.boptest_url and services.boptest_testid go "
                          "together (the server and the running test the commands go to)")
    return ServicesConfig(token=token, protect_reads=reads, max_body_bytes=limit,
                          state_dir=dirs["state_dir"], data_dir=dirs["data_dir"],
                          url=urls["url"], bacnet_priority=prio, bacnet_local_address=local,
                          boptest_url=urls["boptest_url"], boptest_testid=testid)
