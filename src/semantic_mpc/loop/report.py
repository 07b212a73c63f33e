"""Figures and an HTML page for an experiment, in the manner of the paper's two result figures.

- ``trigger.png``: the trigger's RMSE of one-step errors with its threshold ρ, the SI runs, and
  the estimated θ̂ = (R_w, C_z, α) over time (one column per MPC controller);
- ``<period>.png`` (e.g. ``july-2018.png``): electricity price; zone temperature with the comfort bounds; heating and cooling
  power delivered — MPC against RBC.

Matplotlib runs on the Agg backend (no display needed).
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.errors import LoopError
from semantic_mpc.loop.kpi import ORACLE, ORACLE_BASELINE

__all__ = ["KPI_LABELS", "Report", "headline", "kpi_label", "load_trace", "write_report"]


@dataclass(frozen=True, kw_only=True)
class Report:
    """What :func:`write_report` wrote."""

    status: str
    success: bool
    message: str
    path: Path
    figures: dict[str, Path] = field(default_factory=dict)


def load_trace(run_dir: str | Path) -> pd.DataFrame:
    """The per-step trace of a run folder as a DataFrame indexed by step start (UTC)."""
    run_dir = Path(run_dir)
    ck = run_dir / "checkpoint.json"
    tr = run_dir / "trace.npz"
    if not ck.is_file() or not tr.is_file():
        raise LoopError(f"{run_dir}: no trace (checkpoint.json and trace.npz); run it first")
    meta = json.loads(ck.read_text(encoding="utf-8"))["meta"]
    with np.load(tr) as z:
        data = {k: z[k] for k in z.files}
    n = len(next(iter(data.values()))) if data else 0
    idx = pd.date_range(pd.Timestamp(meta["start"]), periods=n,
                        freq=pd.Timedelta(seconds=float(meta["dt"])))
    df = pd.DataFrame(data, index=idx)
    df.attrs["meta"] = meta
    return df


def _fig_trigger(traces: dict[str, pd.DataFrame], thresholds: dict[str, float],
                 path: Path, n_s: int | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(traces)
    fig, axes = plt.subplots(4, len(names), figsize=(6.5 * len(names), 9), sharex="col",
                             squeeze=False)
    for j, name in enumerate(names):
        tr = traces[name]
        ax = axes[0, j]
        ax.plot(tr.index, tr["rmse"], lw=0.8, label="RMSE of one-step errors")
        rho = thresholds.get(name)
        if "threshold" in tr.columns and np.isfinite(tr["threshold"].to_numpy(float)).any():
            ax.step(tr.index, tr["threshold"], where="post", color="k", ls="--", lw=0.8,
                    label="threshold in force" + (f" (ρ = {rho:g} K)" if rho else ""))
        elif rho is not None and math.isfinite(rho):
            ax.axhline(rho, color="k", ls="--", lw=0.8, label=f"ρ = {rho:g} K")
        si = tr.index[tr["si"].astype(bool)]
        if len(si):
            ax.plot(si, np.full(len(si), 0.0), "|", color="tab:red", ms=6,
                    label=f"SI ({len(si)} runs)")
        if n_s is not None and n_s < len(tr):
            ax.axvline(tr.index[n_s], color="grey", lw=0.6)
        ax.set_ylabel("RMSE [K]")
        ax.set_title(name)
        ax.legend(loc="upper right", fontsize=7)
        for i, (col, label, scale) in enumerate((("r_w", "R_w [K/W]", 1.0),
                                                 ("c_z", "C_z [MJ/K]", 1e-6),
                                                 ("alpha", "α [m² or -]", 1.0)), start=1):
            axes[i, j].plot(tr.index, tr[col] * scale, lw=0.9)
            axes[i, j].set_ylabel(label)
        axes[-1, j].set_xlabel("time (UTC)")
    fig.autofmt_xdate()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig_period(traces: dict[str, pd.DataFrame], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(12, 10), sharex=True)
    first = next(iter(traces.values()))
    axes[0].step(first.index, first["price"] * 1000.0, where="post", lw=0.8, color="k")
    axes[0].set_ylabel("price [per MWh]")
    axes[1].fill_between(first.index, first["t_lower"], first["t_upper"], step="post",
                         color="tab:green", alpha=0.12, label="comfort band")
    for name, tr in traces.items():
        axes[1].plot(tr.index, tr["t_zone"], lw=0.8, label=name)
        axes[2].plot(tr.index, tr["q_heat"] / 1000.0, lw=0.7, label=name)
        axes[3].plot(tr.index, tr["q_cool"] / 1000.0, lw=0.7, label=name)
    axes[1].set_ylabel("zone temperature [°C]")
    axes[2].set_ylabel("heating power [kW]")
    axes[3].set_ylabel("cooling power [kW]")
    for ax in axes[1:]:
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("time (UTC)")
    fig.autofmt_xdate()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig_zones(zone_traces: dict[str, dict[str, pd.DataFrame]],
               totals: dict[str, pd.DataFrame], path: Path) -> None:
    """A building run: each zone's temperature in its band (one panel per zone, a line per
    controller) and the building's total heating and cooling power."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(zone_traces)
    fig, axes = plt.subplots(len(labels) + 1, 1, figsize=(12, 2.2 * (len(labels) + 1) + 1),
                             sharex=True, squeeze=False)
    for ax, lab in zip(axes[:-1, 0], labels, strict=True):
        first = next(iter(zone_traces[lab].values()))
        ax.fill_between(first.index, first["t_lower"], first["t_upper"], step="post",
                        color="tab:green", alpha=0.12, label="comfort band")
        for name, tr in zone_traces[lab].items():
            ax.plot(tr.index, tr["t_zone"], lw=0.8, label=name)
        ax.set_ylabel(f"{lab} [°C]")
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    ax = axes[-1, 0]
    for name, tr in totals.items():
        ax.plot(tr.index, (tr["q_heat"] - tr["q_cool"]) / 1000.0, lw=0.7, label=name)
    ax.set_ylabel("building HVAC [kW]")
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    ax.set_xlabel("time (UTC)")
    fig.autofmt_xdate()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _zones_html(runs: dict[str, Any], *, baseline: str = "rbc-setback",
                currency: str = "EUR") -> str:
    """A building run's per-zone table (a row per zone and controller, the building's total
    last, the cost saving against the multi-zone ``baseline``) and the plant's assumptions."""
    zk = {n: r.zones for n, r in runs.items() if getattr(r, "zones", None)}
    if not zk:
        return ""
    cols = ("cost_eur", "energy_kwh", "tdis_kh", "tdis_occupied_kh", "max_violation_k",
            "si_count", "rmse_1step_k")
    head = ("<tr><th>zone</th><th>controller</th>"
            + "".join(f"<th>{html.escape(kpi_label(c, currency=currency))}</th>" for c in cols)
            + f"<th>cost saving vs {html.escape(baseline)}</th></tr>")
    labels: list[str] = []
    for z in zk.values():
        labels += [lab for lab in z if lab not in labels]
    rows = []

    def row(zone: str, name: str, k: Any, base: Any) -> str:
        d = k.to_dict()
        sav = (_NO_VALUE if base is None or not base.cost_eur or name == baseline
               else f"{(1.0 - k.cost_eur / base.cost_eur) * 100:.1f} %")
        return (f"<tr><td>{html.escape(zone)}</td><td>{html.escape(name)}</td>"
                + "".join(f"<td>{html.escape(_fmt(d.get(c)))}</td>" for c in cols)
                + f"<td>{sav}</td></tr>")

    for lab in labels:
        base = zk.get(baseline, {}).get(lab)
        rows += [row(lab, n, z[lab], base) for n, z in zk.items() if lab in z]
    base_r = runs.get(baseline)
    rows += [row("building", n, runs[n].kpis, None if base_r is None else base_r.kpis)
             for n in zk if runs[n].kpis is not None]
    parts = ["<h2>Zones</h2>", f"<table>{head}{''.join(rows)}</table>"]
    first = next(iter(zk))
    kp = Path(runs[first].run_dir or ".") / "kpis.json"
    couplings = (json.loads(kp.read_text(encoding="utf-8")).get("couplings") or []
                 if kp.is_file() else [])
    if couplings:  # what the building LP couples, with the graph's provenance
        parts += ["<h3>Couplings between the controlled zones (from the graph)</h3>",
                  "<table><tr><th>zone</th><th>zone</th><th>H [W/K]</th><th>elements</th></tr>"
                  + "".join(f"<tr><td>{html.escape(str(c['a']))}</td><td>"
                            f"{html.escape(str(c['b']))}</td><td>{_fmt(c['h'])}</td>"
                            f"<td style='text-align:left'>{html.escape(str(c['source']))}</td>"
                            "</tr>" for c in couplings) + "</table>"]
    defaults: list[dict[str, Any]] = next(
        (r.defaults for r in runs.values() if getattr(r, "defaults", None)), [])
    if defaults:
        keys: list[str] = []
        for d in defaults:
            keys += [k for k in d if k not in keys]
        parts += [f"<h2>Values the plant generator assumed ({len(defaults)})</h2>",
                  "<table><tr>" + "".join(f"<th>{html.escape(k)}</th>" for k in keys) + "</tr>"
                  + "".join("<tr>" + "".join(f"<td style='text-align:left'>"
                                              f"{html.escape(str(d.get(k, '')))}</td>"
                                              for k in keys) + "</tr>" for d in defaults)
                  + "</table>"]
    return "\n".join(parts)


#: KPI key -> readable name (units from :data:`semantic_mpc.glossary.GLOSSARY`)
KPI_LABELS: dict[str, str] = {
    "cost_eur": "energy cost", "energy_kwh": "purchased energy",
    "energy_kwh_m2": "purchased energy per floor area", "peak_kw": "peak power (15 min)",
    "peak_kw_m2": "peak power per floor area", "tdis_kh": "thermal discomfort",
    "tdis_occupied_kh": "occupied discomfort", "max_violation_k": "largest band violation",
    "si_count": "identifications", "si_share": "identification share",
    "si_eligible_steps": "steps eligible for identification",
    "mpc_solve_p50_ms": "MPC solve time, median", "mpc_solve_p95_ms": "MPC solve time, p95",
    "rmse_1step_k": "one-step prediction RMSE", "rmse_nc_k": "horizon prediction RMSE",
    "time_ratio": "compute time per step / dt", "wall_s": "wall time", "steps": "steps",
    "fallback_steps": "fallback steps", "solver_failures": "solver failures",
    "stale_steps": "stale-measurement steps", "si_failures": "failed identifications",
    "sensor_fault_steps": "sensor-fault steps", "dt": "step",
    "tdis_occupied_lower_kh": "occupied discomfort, too cold",
    "tdis_occupied_upper_kh": "occupied discomfort, too warm",
    "switches_per_day": "on/off switches per day, by actuator",
    "switches_per_day_max": "on/off switches per day, most switching actuator",
    "simultaneous_steps": "steps heating and cooling at once",
}
_NO_VALUE = "—"


def kpi_label(key: str, *, currency: str = "EUR") -> str:
    """``energy cost [USD]``: the KPI's readable name with its unit."""
    from semantic_mpc.glossary import GLOSSARY

    name = KPI_LABELS.get(key, key.replace("_", " "))
    unit = GLOSSARY.get(key, ("", ""))[0]
    if key == "cost_eur":
        unit = currency
    elif key == "dt":
        unit = "s"
    unit = unit.replace("^2", "²")
    return f"{name} [{unit}]" if unit and unit != "-" else name


def _fmt(v: Any) -> str:
    """A table cell: "—" for None/NaN, 4 significant digits for floats."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return _NO_VALUE
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return ", ".join(f"{k} {_fmt(x)}" for k, x in v.items()) or _NO_VALUE
    return str(v)


def _html_table(kpis: dict[str, dict[str, Any]], *, currency: str = "EUR") -> str:
    """KPIs as rows (name and unit), controllers as columns: no horizontal overflow."""
    if not kpis:
        return "<p>no KPIs</p>"
    names = list(kpis)
    keys = [k for k in next(iter(kpis.values())) if k not in ("extra", "dt")]
    head = "".join(f"<th>{html.escape(n)}</th>" for n in names)
    rows = []
    for k in keys:
        cells = "".join(f"<td>{html.escape(_fmt(kpis[n].get(k)))}</td>" for n in names)
        rows.append(f"<tr><th class='kpi' title='{html.escape(k)}'>"
                    f"{html.escape(kpi_label(k, currency=currency))}</th>{cells}</tr>")
    return ("<div class='scroll'><table><tr><th class='kpi'>KPI</th>" + head + "</tr>"
            + "".join(rows) + "</table></div>")


def _baseline(names: list[str]) -> str | None:
    for b in ("rbc-tuned", "rbc-setback", "rbc-paper"):
        if b in names:
            return b
    rbcs = [n for n in names if n.startswith("rbc")]
    return rbcs[0] if rbcs else None


def headline(kpis: dict[str, dict[str, Any]], *, currency: str = "EUR") -> str:
    """The headline comparison in a sentence, e.g. "mpc: 3.1 % cheaper than rbc-tuned
    (12.02 against 12.41 USD) at 0.2 K·h more occupied discomfort"; "" without an MPC and a
    rule-based baseline."""
    names = list(kpis)
    base = _baseline(names)
    mpcs = [n for n in names if n != base and not n.startswith("rbc")]
    mpc = "mpc" if "mpc" in mpcs else (mpcs[0] if mpcs else None)
    if base is None or mpc is None:
        return ""
    a, b = kpis[mpc], kpis[base]

    def num(d: dict[str, Any], key: str) -> float | None:
        v = d.get(key)
        return float(v) if isinstance(v, int | float) and math.isfinite(v) else None

    ca, cb = num(a, "cost_eur"), num(b, "cost_eur")
    if ca is None or cb is None or not cb:
        return ""
    rel = 1.0 - ca / cb
    word = "cheaper" if rel > 0 else "dearer"
    text = (f"{mpc}: {abs(rel) * 100:.1f} % {word} than {base} ({ca:.2f} against "
            f"{cb:.2f} {currency})")
    da, db = num(a, "tdis_occupied_kh"), num(b, "tdis_occupied_kh")
    if da is not None and db is not None:
        diff = da - db
        if abs(diff) < 0.05:
            text += " at the same occupied discomfort"
        else:
            text += (f" at {abs(diff):.1f} K·h {'more' if diff > 0 else 'less'} occupied "
                     "discomfort")
        text += f" ({da:.1f} against {db:.1f} K·h)"
    return text + "."


#: summary key -> (readable name, "%" for a share shown in per cent)
_SUMMARY_LABELS: dict[str, tuple[str, str]] = {
    "cost_vs_rbc_tuned": ("cost saving of mpc against rbc-tuned", "%"),
    "tdis_occupied_vs_rbc_tuned_kh": ("occupied discomfort of mpc over rbc-tuned", "K·h"),
    "cost_vs_rbc_setback": ("cost saving of mpc against rbc-setback", "%"),
    "tdis_vs_rbc_paper": ("discomfort reduction of mpc against rbc-paper", "%"),
    "si_share": ("identification share of mpc", "%"),
    "cost_diff_vs_every_step": ("cost of mpc over mpc-every-step, difference", "%"),
    "oracle_share": (f"share of {ORACLE}'s cost saving over {ORACLE_BASELINE}, per controller",
                     "%"),
    "wall_s": ("wall time [s]", ""),
}


def _summary_items(summary: dict[str, Any]) -> str:
    items = []
    for k, v in summary.items():
        if k == "controllers":
            continue
        name, kind = _SUMMARY_LABELS.get(k, (k.replace("_", " "), ""))
        if k == "oracle_share" and isinstance(v, dict):
            val = ", ".join(f"{n} {'-' if x is None or not math.isfinite(x) else f'{x:.1%}'}"
                            for n, x in v.items())
            items.append(f"<li>{html.escape(name)}: <b>{html.escape(val)}</b></li>")
            continue
        if kind == "%" and isinstance(v, int | float) and math.isfinite(v):
            val = f"{v * 100:.1f} %"
        elif isinstance(v, dict | list):
            continue
        else:
            val = _fmt(v)
        items.append(f"<li>{html.escape(name)}: <b>{html.escape(val)}</b></li>")
    return "<ul>" + "".join(items) + "</ul>"


def period_label(index: pd.DatetimeIndex) -> str:
    """A file-name label of a run's period: ``july-2018`` for a run within one month, else
    ``2018-07-01_2018-08-14`` (the first and last step's UTC dates)."""
    if len(index) == 0:
        return "period"
    a, b = pd.Timestamp(index[0]), pd.Timestamp(index[-1])
    # a month run in local time starts late on the previous month's last day in UTC
    mid = a + (b - a) / 2
    if (b - a) <= pd.Timedelta(days=31) and (a + pd.Timedelta(days=1)).month == mid.month \
            == (b - pd.Timedelta(days=1)).month:
        return f"{mid:%B-%Y}".lower()
    return f"{a:%Y-%m-%d}_{b:%Y-%m-%d}"


def _interactive(out: Path, traces: dict[str, pd.DataFrame], *, max_points: int = 3000
                 ) -> str:
    """The operator page's figures (:mod:`semantic_mpc.loop.plots`) for the run, drawn by the
    ``plotly.min.js`` copied next to the page (no network needed); "" without plotly."""
    import shutil

    from semantic_mpc.loop import plots

    js = plots.plotly_js_path()
    if not js.is_file():
        return ""
    shutil.copyfile(js, out / "plotly.min.js")
    first = next(iter(traces.values()))
    step = max(1, math.ceil(len(first) / max_points))
    sub = {n: t.iloc[::step] for n, t in traces.items()}
    f0 = next(iter(sub.values()))
    times = [t.strftime("%Y-%m-%d %H:%M") for t in f0.index]
    axis = "time (UTC)"
    figs: dict[str, dict[str, Any]] = {}
    main = "mpc" if "mpc" in traces else next((n for n, t in traces.items()
                                               if np.isfinite(t["r_w"].to_numpy(float)).any()),
                                              None)
    si_times: list[str] = []
    if main is not None:
        tr = traces[main]
        si_times = [t.strftime("%Y-%m-%d %H:%M") for t in tr.index[tr["si"].astype(bool)]]
    figs["temperature"] = plots.temperature_figure(
        times, {n: t["t_zone"].to_numpy(float)[:len(times)] for n, t in sub.items()},
        f0["t_lower"].to_numpy(float), f0["t_upper"].to_numpy(float), axis=axis,
        si_times=si_times)
    if main is not None:
        m = sub[main]
        figs["theta"] = plots.theta_figure(times, m["r_w"].to_numpy(float),
                                           m["c_z"].to_numpy(float), m["alpha"].to_numpy(float),
                                           axis=axis)
    figs["forecast"] = plots.forecast_figure(times, f0["t_amb"].to_numpy(float),
                                             f0["price"].to_numpy(float), axis=axis)
    captions = {"temperature": "Zone temperature in the comfort band"
                               + (f" (identifications of {main} as lines)" if main else ""),
                "theta": f"θ of {main} over time", "forecast": "Outdoor temperature and price"}
    parts = ["<h2>Interactive figures (as on the operator page)</h2>",
             "<script src='plotly.min.js'></script>"]
    for key, fig in figs.items():
        parts.append(f"<h3>{html.escape(captions[key])}</h3><div id='fig-{key}'></div>"
                     f"<script>Plotly.newPlot('fig-{key}', {json.dumps(fig['data'])}, "
                     f"{json.dumps(fig['layout'])}, {{responsive: true}});</script>")
    return "\n".join(parts)


def _tuning_html(kpis: dict[str, dict[str, Any]]) -> str:
    """The margin search of each tuned RBC (``extra["tuning"]``): its result and every trial."""
    parts = []
    for name, k in kpis.items():
        t = (k.get("extra") or {}).get("tuning")
        if not t:
            continue
        head = ("<tr><th>margin heating [K]</th><th>margin cooling [K]</th><th>cost</th>"
                "<th>occupied discomfort [K·h]</th><th>below [K·h]</th><th>above [K·h]</th>"
                "</tr>")
        rows = "".join(
            f"<tr><td>{_fmt(x['margin_lower'])}</td><td>{_fmt(x['margin_upper'])}</td>"
            f"<td>{_fmt(x['cost'])}</td><td>{_fmt(x['tdis_occupied_kh'])}</td>"
            f"<td>{_fmt(x['tdis_occupied_lower_kh'])}</td>"
            f"<td>{_fmt(x['tdis_occupied_upper_kh'])}</td></tr>" for x in t.get("trials", []))
        parts.append(f"<h3>{html.escape(name)}: the margin search</h3>"
                     f"<p>{html.escape(str(t.get('message', '')))}"
                     f"{' (from the cache)' if t.get('cached') else ''}</p>"
                     f"<table>{head}{rows}</table>")
    return "\n".join(parts)


def write_report(out: str | Path, *, runs: dict[str, Any], summary: dict[str, Any],
                 title: str = "semantic-mpc", n_s: int | None = None,
                 currency: str = "EUR") -> Report:
    """Write ``trigger.png``, ``<period>.png`` (e.g. ``july-2018.png``, see
    :func:`period_label`) and ``report.html`` into ``out``; costs are in ``currency``.

    ``runs`` maps controller names to :class:`~semantic_mpc.loop.closed_loop.RunResult` (their
    ``run_dir`` holds the trace); ``summary`` is the ``--json`` document.
    """
    out = Path(out)
    traces: dict[str, pd.DataFrame] = {}
    kpis: dict[str, dict[str, Any]] = {}
    thresholds: dict[str, float] = {}
    for name, r in runs.items():
        if r.run_dir is None or r.kpis is None:
            continue
        try:
            traces[name] = load_trace(r.run_dir)
        except LoopError:
            continue
        kpis[name] = r.kpis.to_dict()
        opts = traces[name].attrs["meta"].get("options", {})
        if opts.get("threshold") is not None:
            thresholds[name] = float(opts["threshold"])
    figures: dict[str, Path] = {}
    building = {n: r for n, r in runs.items() if getattr(r, "zones", None)}
    if building:  # a building run: per-zone figures, no single-zone ones
        from semantic_mpc.loop.building_loop import zone_dirname

        zone_traces: dict[str, dict[str, pd.DataFrame]] = {}
        for name, r in building.items():
            for i, lab in enumerate(r.zones):
                try:
                    tr = load_trace(Path(r.run_dir) / "zones" / zone_dirname(i, lab))
                except LoopError:
                    continue
                zone_traces.setdefault(lab, {})[name] = tr
        if zone_traces:
            label = period_label(next(iter(traces.values())).index) if traces else "zones"
            figures["period"] = out / f"{label}-zones.png"
            _fig_zones(zone_traces, {n: traces[n] for n in building if n in traces},
                       figures["period"])
        traces = {}
    mpcs = {n: t for n, t in traces.items() if np.isfinite(t["r_w"].to_numpy(float)).any()}
    if mpcs:
        figures["trigger"] = out / "trigger.png"
        _fig_trigger(mpcs, thresholds, figures["trigger"], n_s)
    if traces:
        chosen = ({n: t for n, t in traces.items()
                   if n in ("mpc", "mpc-paper", "rbc-paper", "rbc-setback", "rbc-tuned")}
                  or traces)
        label = period_label(next(iter(chosen.values())).index)
        figures["period"] = out / f"{label}.png"
        _fig_period(chosen, figures["period"])
    interactive = _interactive(out, traces) if traces else ""
    zones_html = _zones_html(runs, currency=currency) if building else ""
    lead = headline(kpis, currency=currency)
    body = [f"<h1>{html.escape(title)}</h1>",
            f"<p class='lead'>{html.escape(lead)}</p>" if lead else "",
            "<h2>Comparison</h2>", _summary_items(summary),
            "<h2>KPIs</h2>" if not building else "<h2>KPIs of the building (sum over its zones)"
                                                 "</h2>",
            _html_table(kpis, currency=currency), zones_html, _tuning_html(kpis)]
    for key, caption in (("trigger", "Event trigger: RMSE with threshold ρ, SI runs and θ̂"),
                         ("period", "Zone temperatures with bounds, building HVAC power" if building
                          else "Price, zone temperature with bounds, heating and cooling power")):
        if key in figures:
            body.append(f"<h2>{html.escape(caption)}</h2><img src='{figures[key].name}' "
                        f"style='max-width:100%'>")
    if interactive:
        body.append(interactive)
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>"
            f"{html.escape(title)}</title><style>body{{font-family:sans-serif;margin:2em;"
            "max-width:75em}.lead{font-size:1.15em}.scroll{overflow-x:auto}"
            "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;"
            "padding:3px 8px;text-align:right}th.kpi{text-align:left;font-weight:normal}"
            "img{max-width:100%}</style></head><body>"
            + "\n".join(body) + "</body></html>")
    path = out / "report.html"
    path.write_text(page, encoding="utf-8")
    return Report(status="done", success=True, message=f"report written to {path}", path=path,
                  figures=figures)
