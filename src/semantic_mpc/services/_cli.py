"""``semantic-mpc serve api`` and ``semantic-mpc control step``: thin shells over the services."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:
    """Add this layer's sub-commands to the top-level parser."""
    p = sub.add_parser("serve", help="run a service")
    ssub = p.add_subparsers(dest="service", metavar="SERVICE", required=True)
    a = ssub.add_parser("api", help="the semantic layer, forecast and MPC services and the "
                                    "operator page (/ui) in one app")
    a.add_argument("--config", type=Path, default=Path("semantic-mpc.toml"),
                   help="project configuration (default: ./semantic-mpc.toml)")
    a.add_argument("--host", default="127.0.0.1", help="address to listen on (default loopback)")
    a.add_argument("--port", type=int, default=8000)
    a.add_argument("--schedule", metavar="ZONES",
                   help="comma-separated zones to step every dt on the wall clock")
    a.set_defaults(func=_cmd_serve_api)

    p = sub.add_parser("control", help="control steps against the configured stores")
    csub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    s = csub.add_parser("step", help="one MPC step for a zone: commands and planned trajectory")
    s.add_argument("--config", type=Path, default=Path("semantic-mpc.toml"),
                   help="project configuration (default: ./semantic-mpc.toml)")
    s.add_argument("--zone", required=True, help="zone local name, rdfs:label or full IRI")
    s.add_argument("--time", help="step start, ISO 8601 with offset (default: the time of the "
                                  "zone's latest temperature sample in the store)")
    s.add_argument("--url", help="step through the running services at this URL (e.g. "
                                 "http://127.0.0.1:8000; token: the configuration's "
                                 "services.token, else $SEMANTIC_MPC_TOKEN) instead of opening "
                                 "the stores (default: the configuration's services.url)")
    s.add_argument("--local", action="store_true",
                   help="open the stores in this process even when services.url is set")
    s.add_argument("--json", action="store_true", help="print the step as JSON")
    s.set_defaults(func=_cmd_control_step)


def _cmd_serve_api(args: argparse.Namespace) -> int:
    import uvicorn

    from semantic_mpc.errors import ConfigError
    from semantic_mpc.services.app import app_from_config

    if not 0 < args.port < 65536:
        raise ConfigError(f"--port: expected 1..65535, got {args.port}")
    zones = [z.strip() for z in args.schedule.split(",") if z.strip()] if args.schedule else None
    app = app_from_config(args.config, schedule=zones)
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    return 0


def control_step(config: Path, zone: str, time: str | None) -> dict[str, Any]:
    """One MPC step of ``zone`` against the stores of ``config`` (state kept as the service
    keeps it)."""
    from semantic_mpc.config import load_config
    from semantic_mpc.services.runtime import ServiceContext, parse_time, runtime_of

    cfg = load_config(config)
    s = cfg.services
    state_dir = s.state_dir
    if state_dir is None and cfg.path is not None:
        state_dir = cfg.path.resolve().parent / "state"
    ctx = ServiceContext(graph_url=cfg.graph_url, timeseries_url=cfg.timeseries_url,
                         state_dir=state_dir, data_dir=s.data_dir, field_settings=s,
                         relinquish_at_close=False)
    ctx.open()
    try:
        rt = runtime_of(ctx, zone)
        return rt.step(None if time is None else parse_time(time, "--time"))
    finally:
        ctx.close()


def remote_step(url: str, zone: str, time: str | None, *, config: Path | None = None,
                token: str | None = None) -> dict[str, Any]:
    """One step through the running services (``POST {url}/zones/{zone}/step``).

    Standard library only (``urllib``): a process that forwards one step to the services
    starts in a fraction of the time one that opens the stores needs. A refused connection
    raises :class:`ConnectionRefusedError`; an error answer a ConfigError with its detail."""
    import os
    import urllib.error
    import urllib.request
    from urllib.parse import quote

    from semantic_mpc.errors import ConfigError

    if token is None:
        token = os.environ.get("SEMANTIC_MPC_TOKEN")
        if config is not None and config.is_file():
            from semantic_mpc.config import load_config

            token = load_config(config).services.token or token
    headers = {"Content-Type": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    req = urllib.request.Request(f"{url.rstrip('/')}/zones/{quote(zone, safe='')}/step",
                                 data=json.dumps({"time": time}).encode("utf-8"),
                                 headers=headers, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=60) as r:  # noqa: S310 - http(s) checked
            data: dict[str, Any] = json.loads(r.read().decode("utf-8"))
            return data
    except urllib.error.HTTPError as exc:
        body = exc.read().decode("utf-8", "replace")
        try:
            detail = json.loads(body).get("detail", body)
        except ValueError:
            detail = body[:200]
        raise ConfigError(f"{url}: {exc.code}: {detail}") from None
    except urllib.error.URLError as exc:
        if isinstance(exc.reason, ConnectionRefusedError):
            raise exc.reason from None
        raise ConfigError(f"--url: {url}: {exc.reason}") from None
    except (TimeoutError, OSError) as exc:
        raise ConfigError(f"--url: {url}: {exc}") from None


def _cmd_control_step(args: argparse.Namespace) -> int:
    import sys

    from semantic_mpc.errors import ConfigError

    url, token = args.url, None
    if url is None and not args.local and args.config.is_file():
        from semantic_mpc.config import load_config

        s = load_config(args.config).services
        url, token = s.url, s.token
        explicit = False
    else:
        explicit = url is not None
    out = None
    if url and not args.local:
        try:
            out = remote_step(url, args.zone, args.time, config=args.config, token=token)
        except ConnectionRefusedError:
            if explicit:
                raise ConfigError(f"--url: {url}: connection refused (is 'semantic-mpc serve "
                                  "api' running?)") from None
            print(f"semantic-mpc: services.url {url} refused the connection; stepping on the "
                  "stores instead", file=sys.stderr)
    if out is None:
        out = control_step(args.config, args.zone, args.time)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{out['zone']} at {out['time']} (step {out['k']}): {out['status']}"
          + (f" — {out['message']}" if out["message"] else ""))
    print(f"  measured {out['t_zone']:.2f} degC")
    for kind, point, u in zip(out["actuators"], out["points"], out["u"], strict=True):
        print(f"  {kind:<13} {point:<20} u = {u:.3f}")
    if out["t_pred"]:
        tp = out["t_pred"]
        print(f"  planned: {tp[0]:.2f} -> {tp[1]:.2f} (next step) ... {tp[-1]:.2f} degC "
              f"({len(tp) - 1} steps)")
    return 0
