"""``semantic-mpc`` sub-commands of the plant layer."""

from __future__ import annotations

import argparse
from pathlib import Path


def _cmd_ashrae140(args: argparse.Namespace) -> int:
    from semantic_mpc._shared import shared_dir
    from semantic_mpc.errors import ValidationError
    from semantic_mpc.plant.ashrae140 import format_result, run_ashrae140, to_json

    ranges_file = args.ranges_file
    if args.ranges and ranges_file is None:
        shared = shared_dir()
        if shared is None:
            raise ValidationError("--ranges: ../shared/data/bestest/case600_reference_ranges.csv "
                                  "not found; pass --ranges-file")
        ranges_file = shared / "data" / "bestest" / "case600_reference_ranges.csv"
    result = run_ashrae140(case=args.case, weather=Path(args.weather), ranges_file=ranges_file,
                           edition=args.ranges)
    print(to_json(result) if args.json else format_result(result))
    return 1 if result.status == 1 else 0


def _cmd_graph_model(args: argparse.Namespace) -> int:
    """The EnergyPlus model the 'energyplus-graph' plant generates: zones, surfaces and every
    default it assumed (optionally the IDF, optionally one year of ideal loads)."""
    import dataclasses
    import datetime as _dt
    import json

    from semantic_mpc.errors import ConfigError
    from semantic_mpc.plant.graph_plant import (
        annual_ideal_loads,
        model_from_sources,
        plant_defaults,
    )
    from semantic_mpc.plant.idf_graph import graph_idf

    if args.furniture_capacity < 0 or args.furniture_capacity != args.furniture_capacity:
        raise ConfigError(f"--furniture-capacity: expected a non-negative capacity in "
                          f"J/(m3 K), got {args.furniture_capacity!r}")
    if args.no_space_boundaries and args.graph is not None:
        raise ConfigError("--no-space-boundaries: applies to --ifc only (a Turtle graph is "
                          "read as it is)")
    model = model_from_sources(weather=args.weather, ifc=args.ifc, spec=args.spec,
                               graph=args.graph, space_boundaries=not args.no_space_boundaries)
    model = dataclasses.replace(model, furniture_capacity=float(args.furniture_capacity))
    out: dict = {
        "building": model.name,
        "site": {"name": model.site.name, "latitude": model.site.latitude,
                 "longitude": model.site.longitude, "utc_offset": model.site.utc_offset},
        "zones": [{"name": z.name, "label": z.label, "iri": z.iri, "floor_area": z.floor_area,
                   "volume": z.volume} for z in model.zones],
        "surfaces": {b: sum(1 for s in model.surfaces if s.boundary == b)
                     for b in ("outdoors", "ground", "zone", "adiabatic")},
        "openings": {k: sum(1 for o in model.openings if o.kind == k)
                     for k in ("window", "door")},
        "north_axis": model.north_axis,
        "defaults": list(model.defaults),
        # what the plant with every zone actuated lists in plant.defaults (and the run's report)
        "assumed": list(plant_defaults(model, actuated=[z.name for z in model.zones])),
    }
    if args.idf is not None:
        args.idf.write_text(graph_idf(model, start_local=_dt.date(2019, 1, 1),
                                      end_local=_dt.date(2019, 12, 31), hvac="ideal"))
    if args.annual:
        loads = annual_ideal_loads(model, weather=args.weather)
        out["annual"] = {"heating_mwh": loads.heating, "cooling_mwh": loads.cooling,
                         "by_zone": loads.by_zone, "wall_s": loads.wall_time}
    if args.json:
        print(json.dumps(out, indent=2, ensure_ascii=False, default=str))
        return 0
    print(f"{model.name}: {len(model.zones)} zones, surfaces {out['surfaces']}, openings "
          f"{out['openings']}, site {model.site.name}")
    for z in out["zones"]:
        print(f"  zone {z['label']}: {z['floor_area']:.2f} m2, {z['volume']:.2f} m3")
    print(f"assumed ({len(out['assumed'])}; the plant's defaults, every zone actuated):")
    for d in out["assumed"]:
        print(f"  {d['where']}: {d['what']} = {d['value']} ({d['why']})")
    if "annual" in out:
        print(f"annual ideal loads: heating {out['annual']['heating_mwh']:.3f} MWh, cooling "
              f"{out['annual']['cooling_mwh']:.3f} MWh ({out['annual']['wall_s']:.1f} s)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add this layer's sub-commands to the top-level parser."""
    plant = sub.add_parser("plant", help="building emulators (EnergyPlus, RC, FMU)")
    psub = plant.add_subparsers(dest="plant_command", metavar="PLANT_COMMAND")
    p = psub.add_parser("ashrae140", help="ASHRAE 140 annual ideal-thermostat validation run")
    p.add_argument("--case", choices=["600", "900"], default="600")
    p.add_argument("--weather", required=True, help="EPW weather file")
    p.add_argument("--ranges", choices=["2020", "2007"], default=None,
                   help="compare with this edition's Case 600 acceptance ranges")
    p.add_argument("--ranges-file", type=Path, default=None,
                   help="ranges CSV (default ../shared/data/bestest/case600_reference_ranges.csv)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_ashrae140)
    g = psub.add_parser("graph-model", help="the EnergyPlus model generated from a building "
                                            "graph: zones, surfaces, every default assumed")
    src = g.add_mutually_exclusive_group(required=True)
    src.add_argument("--ifc", type=Path, help="IFC file")
    src.add_argument("--graph", type=Path, help="Turtle graph (instead of --ifc/--spec)")
    g.add_argument("--spec", type=Path, default=None, help="spec (TOML) for the IFC")
    g.add_argument("--weather", type=Path, required=True, help="EPW weather file (the site)")
    g.add_argument("--furniture-capacity", type=float, default=0.0, metavar="J_PER_M3K",
                   help="furniture lumped with each zone's air, as the plant option "
                        "furniture_capacity (default 0: empty rooms)")
    g.add_argument("--no-space-boundaries", action="store_true",
                   help="ignore the IFC's space boundaries (the geometry path), as "
                        "space_boundaries = false")
    g.add_argument("--idf", type=Path, default=None, help="write the IDF (a year, ideal loads)")
    g.add_argument("--annual", action="store_true", help="run a year with ideal loads")
    g.add_argument("--json", action="store_true", help="print as JSON")
    g.set_defaults(func=_cmd_graph_model)
    plant.set_defaults(func=lambda a: (plant.print_help(), 2)[1])
