"""``semantic-mpc run``, ``demo``, ``reproduce``, ``sweep`` and ``evaluate``: thin shells over
``loop.orchestrate`` and ``loop.evaluate``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:
    """Add this layer's sub-commands to the top-level parser."""
    p = sub.add_parser("run", help="run a closed-loop experiment from a TOML file")
    p.add_argument("--config", type=Path, help="experiment TOML file")
    p.add_argument("--out", type=Path, help="output folder")
    p.add_argument("--resume", type=Path, metavar="DIR",
                   help="continue a stopped run in DIR (its experiment and options are kept "
                        "there); bit-identical to an uninterrupted run")
    p.add_argument("--timeseries", help="override the time-series store URL")
    p.add_argument("--controllers", help="comma-separated subset of the controllers")
    p.add_argument("--workers", type=int, help="parallel processes")
    p.add_argument("--json", action="store_true", help="print the KPI summary as JSON")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("demo", help="the July demo on the embedded defaults (EnergyPlus, "
                                    "Denver, time-of-use tariff)")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--workers", type=int, help="parallel processes")
    p.add_argument("--json", action="store_true", help="print the KPI summary as JSON")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("reproduce", help="the paper's July experiment (Stuttgart, 2018 "
                                         "day-ahead prices)")
    p.add_argument("--shared", required=True, type=Path, help="the shared data folder")
    p.add_argument("--out", type=Path, help="output folder (default: out/reproduce, "
                                            "out/reproduce-rc with --plant rc)")
    p.add_argument("--plant", choices=("energyplus", "rc"), default="energyplus",
                   help="the plant: EnergyPlus (default) or the reference RC plant, which "
                        "also runs mpc-oracle (the bound) and reports each controller's share "
                        "of its saving")
    p.add_argument("--timeseries", help="time-series store URL, e.g. influxdb://host:8086/db")
    p.add_argument("--controllers", help="comma-separated subset of the controllers")
    p.add_argument("--workers", type=int, help="parallel processes")
    p.add_argument("--json", action="store_true", help="print the KPI summary as JSON")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("evaluate", help="the controllers on cases not used for tuning (Denver "
                                        "July TOU and Stuttgart January, Cases 600 and 900, "
                                        "noisy sensor) against the reproduce month")
    p.add_argument("--shared", required=True, type=Path, help="the shared data folder")
    p.add_argument("--out", type=Path, help="output folder (default: out/evaluate, "
                                            "out/evaluate-rc with --plant rc)")
    p.add_argument("--plant", choices=("energyplus", "rc"), default="energyplus",
                   help="the cases' EnergyPlus plant (default) or the reference RC plant, "
                        "which also runs mpc-oracle and reports each controller's share of "
                        "its saving (the case's headroom)")
    p.add_argument("--cases", help="comma-separated subset of the cases (default: all)")
    p.add_argument("--controllers", help="comma-separated subset of the controllers (the "
                                         "baseline is always run)")
    p.add_argument("--days", type=float, help="shorten every case to N days from its start")
    p.add_argument("--baseline", help="the preset the ratios and checks are taken against "
                                      "(default: rbc-tuned, loop.evaluate.BASELINE)")
    p.add_argument("--workers", type=int, help="parallel processes per case")
    p.add_argument("--report", action="store_true", help="also write each case's HTML report")
    p.add_argument("--json", action="store_true", help="print the evaluation as JSON")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("sweep", help="the paper's case with one controller option varied "
                                     "(e.g. back_off 0,0.5,1)")
    p.add_argument("--shared", required=True, type=Path, help="the shared data folder")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--base", default="mpc", help="the preset to vary (default: mpc)")
    p.add_argument("--param", required=True, help="the option to vary, e.g. back_off")
    p.add_argument("--values", required=True, help="comma-separated values, e.g. 0,0.5,1")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="fix another option of every variant (repeatable)")
    p.add_argument("--with-baselines", action="store_true",
                   help="also run rbc-setback, rbc-tuned and rbc-paper")
    p.add_argument("--timeseries", help="time-series store URL")
    p.add_argument("--workers", type=int, help="parallel processes")
    p.add_argument("--json", action="store_true", help="print the KPI summary as JSON")
    p.set_defaults(func=_cmd_sweep)


def _value(text: str) -> Any:
    """A sweep value: ``none`` -> None, a number when it reads as one, else the string."""
    if text.lower() in ("none", "null"):
        return None
    try:
        return int(text) if text.lstrip("-").isdigit() else float(text)
    except ValueError:
        return text


def _cmd_sweep(args: argparse.Namespace) -> int:
    import dataclasses
    import tomllib

    from semantic_mpc.errors import ConfigError
    from semantic_mpc.loop.experiment import parse_experiment
    from semantic_mpc.loop.presets import EXAMPLES_DIR, REPRODUCE_TOML, reproduce_experiment

    reproduce_experiment(args.shared)  # validates --shared
    data = tomllib.loads(REPRODUCE_TOML)
    fixed: dict[str, Any] = {}
    for item in args.set:
        key, sep, val = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set: expected KEY=VALUE, got {item!r}")
        fixed[key.strip()] = _value(val.strip())
    values = [_value(v.strip()) for v in args.values.split(",") if v.strip()]
    if not values:
        raise ConfigError("--values: give at least one value")
    controllers: dict[str, Any] = {}
    for v in values:
        controllers[f"{args.base}[{args.param}={v}]"] = {"kind": args.base, **fixed,
                                                          args.param: v}
    if args.with_baselines:
        controllers["rbc-setback"] = {}
        controllers["rbc-tuned"] = {}
        controllers["rbc-paper"] = {}
    data["controllers"] = controllers
    data["name"] = f"sweep of {args.param} over {values} ({args.base}, {fixed or 'defaults'})"
    exp = parse_experiment(data, source="<sweep>", base=EXAMPLES_DIR,
                           shared=Path(args.shared).resolve())
    exp = dataclasses.replace(exp, description=" ".join(["semantic-mpc sweep", *[
        f"--{k} {v}" for k, v in (("base", args.base), ("param", args.param),
                                  ("values", args.values))]]))
    return _execute(exp, args)


_RESUME = "resume.json"


def _execute(exp: Any, args: argparse.Namespace, *, config: Path | None = None,
             shared: Path | None = None, **kw: Any) -> int:
    from semantic_mpc.loop.orchestrate import run_experiment

    controllers = ([c.strip() for c in args.controllers.split(",") if c.strip()]
                   if getattr(args, "controllers", None) else None)
    if config is not None:  # what `run --resume` needs to continue this run
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / _RESUME).write_text(json.dumps({
            "config": str(Path(config).resolve()),
            "shared": None if shared is None else str(Path(shared).resolve()),
            "controllers": controllers, "workers": args.workers,
            "timeseries": getattr(args, "timeseries", None)}, indent=2), encoding="utf-8")
    progress, finish = _progress(enabled=not args.json)
    try:
        res = run_experiment(exp, args.out, workers=args.workers, progress=progress,
                             timeseries=getattr(args, "timeseries", None),
                             controllers=controllers, **kw)
    finally:
        finish()
    if args.json:
        print(json.dumps(res.summary))
    elif not res.kpi_markdown:  # incomplete: no table that would pretend it finished
        for r in res.runs.values():
            print(f"{r.controller}: {r.status}: {r.message}")
    else:
        print(res.kpi_markdown)
        print()
        for k, v in res.summary.items():
            if k == "oracle_share" and isinstance(v, dict):
                v = ", ".join(f"{n} {'-' if x is None else f'{x:.1%}'}" for n, x in v.items())
            if k not in ("controllers", "zones", "periods"):
                print(f"{k}: {'-' if v is None else (f'{v:.4f}' if isinstance(v, float) else v)}")
        if res.report_path is not None:
            print(f"report: {res.report_path}")
    if not res.success:
        import sys

        print(f"semantic-mpc: error: {res.message}", file=sys.stderr)
        return 1
    return 0


def _progress(*, enabled: bool) -> tuple[Any, Any]:
    """A rich progress bar (one task per controller) on stderr; no-op when disabled."""
    if not enabled:
        return None, lambda: None
    import sys

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    bar = Progress("[progress.description]{task.description}", BarColumn(),
                   MofNCompleteColumn(), TimeElapsedColumn(),
                   console=Console(file=sys.stderr), transient=False)
    tasks: dict[str, Any] = {}
    bar.start()

    def update(name: str, k: int, n: int) -> None:
        if name not in tasks:
            tasks[name] = bar.add_task(name, total=n)
        bar.update(tasks[name], completed=k)

    return update, bar.stop


def _cmd_run(args: argparse.Namespace) -> int:
    from semantic_mpc.errors import ConfigError
    from semantic_mpc.loop.experiment import load_experiment

    if args.resume is not None:
        if args.config is not None or args.out is not None:
            raise ConfigError("--resume: give the run's folder alone (its experiment, output "
                              "folder and options are the stopped run's)")
        info_path = Path(args.resume) / _RESUME
        if not info_path.is_file():
            raise ConfigError(f"--resume: {info_path} not found; is {args.resume} the output "
                              "folder of a `semantic-mpc run`?")
        info = json.loads(info_path.read_text(encoding="utf-8"))
        args.out = Path(args.resume)
        args.controllers = ",".join(info["controllers"]) if info.get("controllers") else None
        args.workers = info.get("workers") if args.workers is None else args.workers
        args.timeseries = info.get("timeseries")
        shared = Path(info["shared"]) if info.get("shared") else None
        return _execute(load_experiment(info["config"], shared=shared), args,
                        config=Path(info["config"]), shared=shared)
    if args.config is None or args.out is None:
        raise ConfigError("run: give --config and --out (or --resume DIR)")
    return _execute(load_experiment(args.config), args, config=args.config)


def _cmd_demo(args: argparse.Namespace) -> int:
    from semantic_mpc.loop.presets import EXAMPLES_DIR, demo_experiment

    return _execute(demo_experiment(), args, config=EXAMPLES_DIR / "demo.toml")


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from semantic_mpc.loop.presets import EXAMPLES_DIR, REPRODUCE_PLANTS, reproduce_experiment

    if args.out is None:  # as evaluate: a default folder, so that the command stands alone
        args.out = Path("out/reproduce" + ("-rc" if args.plant == "rc" else ""))
    return _execute(reproduce_experiment(args.shared, plant=args.plant), args,
                    config=EXAMPLES_DIR / REPRODUCE_PLANTS[args.plant], shared=args.shared)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from semantic_mpc.loop.evaluate import evaluate

    def split(text: str | None) -> list[str] | None:
        return [x.strip() for x in text.split(",") if x.strip()] if text else None

    progress, finish = _progress(enabled=not args.json)
    try:
        out = args.out or Path("out/evaluate" + ("-rc" if args.plant == "rc" else ""))
        ev = evaluate(args.shared, out, cases=split(args.cases), days=args.days,
                      controllers=split(args.controllers), workers=args.workers,
                      report=args.report, plant=args.plant, progress=progress,
                      **({"baseline": args.baseline} if args.baseline else {}))
    finally:
        finish()
    if args.json:
        print(json.dumps(ev.to_dict()))
    else:
        print(ev.markdown())
        print()
        print(f"evaluation: {ev.json_path} ({ev.wall_s:.0f} s)")
    if not ev.success:
        import sys

        print(f"semantic-mpc: error: {ev.message}", file=sys.stderr)
        return 1
    return 0
