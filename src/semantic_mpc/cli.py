"""The ``semantic-mpc`` command line: a thin shell over the library.

Each layer registers its own sub-commands in a private ``_cli`` module (``register(sub)``);
heavy imports happen inside the handlers so that ``semantic-mpc --help`` stays fast. Errors
derived from :class:`~semantic_mpc.errors.SemanticMPCError` are printed as one line naming what
is wrong, with exit code 1 and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
from collections.abc import Callable, Sequence

from semantic_mpc._version import __version__
from semantic_mpc.choices import ZONE_MODELS
from semantic_mpc.errors import SemanticMPCError

__all__ = ["main", "build_parser", "BENCHMARKS"]

# Sub-command modules, each with ``register(subparsers)``.
_COMMAND_MODULES = (
    "semantic_mpc.timeseries._cli",
    "semantic_mpc.bim._cli",
    "semantic_mpc.graph._cli",
    "semantic_mpc.integration._cli",
    "semantic_mpc.forecast._cli",
    "semantic_mpc.plant._cli",
    "semantic_mpc.loop._cli",
    "semantic_mpc.services._cli",
    "semantic_mpc.services.boptest._cli",  # serve boptest (after services._cli)
    "semantic_mpc.field._cli",  # serve bacnet, graph bacnet (after graph._cli)
    "semantic_mpc.fleet._cli",
)

#: The top-level commands each module registers (or extends): ``main`` imports only the
#: modules of the command it runs, so that a quick command (``control step``) does not pay for
#: every layer's imports; ``--help`` and unknown commands build the whole parser
#: (``tests/test_cli.py`` checks this table against what the modules register).
_COMMANDS: dict[str, tuple[str, ...]] = {
    "ts": ("semantic_mpc.timeseries._cli",),
    "bim": ("semantic_mpc.bim._cli",),
    "graph": ("semantic_mpc.graph._cli", "semantic_mpc.field._cli"),
    "setup": ("semantic_mpc.integration._cli",),
    "forecast": ("semantic_mpc.forecast._cli",),
    "plant": ("semantic_mpc.plant._cli",),
    "run": ("semantic_mpc.loop._cli",),
    "demo": ("semantic_mpc.loop._cli",),
    "reproduce": ("semantic_mpc.loop._cli",),
    "sweep": ("semantic_mpc.loop._cli",),
    "evaluate": ("semantic_mpc.loop._cli",),
    "serve": ("semantic_mpc.services._cli", "semantic_mpc.services.boptest._cli",
              "semantic_mpc.field._cli"),
    "control": ("semantic_mpc.services._cli",),
    "fleet": ("semantic_mpc.fleet._cli",),
    "doctor": (),
    "bench": (),
}

#: ``semantic-mpc bench NAME``: NAME -> "module:function"; the function takes no argument and
#: returns a JSON-serialisable dict (it checks its own result and raises when it is wrong).
BENCHMARKS: dict[str, str] = {
    "timeseries": "semantic_mpc.timeseries.bench:run",
    "bim": "semantic_mpc.bim.bench:run",
    "plant": "semantic_mpc.plant.bench:run",
    "mpc": "semantic_mpc.control.bench:run_mpc",
    "si": "semantic_mpc.control.bench:run_si",
    "graph": "semantic_mpc.graph.bench:run",
    "setup": "semantic_mpc.integration.bench:run",
    "setup-batch": "semantic_mpc.integration.bench:run_batch",
    "loop": "semantic_mpc.loop.bench:run",
    "services": "semantic_mpc.services.bench:run",
    "boptest": "semantic_mpc.services.boptest.bench:run",
    "bacnet": "semantic_mpc.plant.bench_bacnet:run",
    "fleet": "semantic_mpc.fleet.bench:run",
}

#: ``semantic-mpc bench NAME --zones 1,2,4``: NAME -> "module:function" taking ``zones=[...]``
ZONE_BENCHMARKS: dict[str, str] = {
    "setup": "semantic_mpc.integration.bench:run_building",
    "mpc": "semantic_mpc.control.bench:run_mpc_zones",
}


def _load(spec: str) -> Callable[..., object]:
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


def _cmd_doctor(args: argparse.Namespace) -> int:
    from semantic_mpc.doctor import format_report, run_checks

    report = run_checks()
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_report(report))
    return 0 if report["ok"] else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    names = list(BENCHMARKS) if args.name == "all" else [args.name]
    if args.model is not None and args.name != "si":
        from semantic_mpc.errors import ConfigError

        raise ConfigError(f"--model: applies to 'bench si' only, not to {args.name!r}")
    if args.zones is not None:
        from semantic_mpc.errors import ConfigError

        if args.name not in ZONE_BENCHMARKS:
            raise ConfigError(f"--zones: applies to 'bench {' / '.join(ZONE_BENCHMARKS)}', not "
                              f"to {args.name!r}")
        try:
            counts = [int(x) for x in args.zones.split(",") if x.strip()]
        except ValueError:
            counts = []
        if not counts or min(counts) < 1:
            raise ConfigError(f"--zones: expected comma-separated zone counts >= 1 such as "
                              f"1,2,4,8, got {args.zones!r}")
        out_z = _load(ZONE_BENCHMARKS[args.name])(zones=counts)
        print(json.dumps(out_z) if args.json else json.dumps(out_z, indent=2))
        return 0
    results: dict[str, object] = {}
    for name in names:
        try:
            func = _load(BENCHMARKS[name])
        except (ImportError, AttributeError) as exc:
            if args.name == "all":
                logging.getLogger(__name__).warning("benchmark %s unavailable: %s", name, exc)
                continue
            raise
        kwargs = {"model": args.model} if args.model is not None and name == "si" else {}
        results[name] = func(**kwargs)
    out = results[names[0]] if len(names) == 1 else results
    if args.json:
        print(json.dumps(out))
    else:
        print(json.dumps(out, indent=2))
    return 0


def _command_of(argv: Sequence[str]) -> str | None:
    """The top-level command in ``argv`` (the first argument that is not an option)."""
    for a in argv:
        if a in ("-h", "--help", "--version"):
            return None
        if not a.startswith("-"):
            return a
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``semantic-mpc`` parser; with ``command`` (a key of ``_COMMANDS``) only the
    modules that register it are imported."""
    parser = argparse.ArgumentParser(
        prog="semantic-mpc",
        description="Semantic-assisted economic MPC with event-triggered system identification.",
    )
    parser.add_argument("--version", action="version", version=f"semantic-mpc {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="log more (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("doctor", help="check the installation and what the tests need")
    p.add_argument("--json", action="store_true", help="print the checks as JSON")
    p.set_defaults(func=_cmd_doctor)

    p = sub.add_parser("bench", help="run a benchmark and print its JSON result")
    p.add_argument("name", choices=[*BENCHMARKS, "all"])
    p.add_argument("--json", action="store_true", help="print compact JSON")
    p.add_argument("--model", choices=ZONE_MODELS, default=None,
                   help="zone model of 'bench si' (default 1r1c)")
    p.add_argument("--zones", default=None, metavar="N,N,...",
                   help="zone counts, e.g. 1,2,4,8,16,32: 'bench setup' times the multi-zone "
                        "building_setup, 'bench mpc' the building LP's solve per count")
    p.set_defaults(func=_cmd_bench)

    wanted = _COMMANDS.get(command) if command is not None else None
    for module in _COMMAND_MODULES:
        if wanted is None or module in wanted:
            importlib.import_module(module).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except SemanticMPCError as exc:
        print(f"semantic-mpc: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("semantic-mpc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
