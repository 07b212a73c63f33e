"""The MPC service's router: ``POST /zones/{zone}/step``, ``GET|DELETE /zones/{zone}/state``
and ``GET /zones/{zone}/dashboard`` over the per-zone runtimes of :mod:`.runtime` (the step,
its state across restarts and the scheduler are documented there)."""

from __future__ import annotations

from typing import Annotated, Any

import pandas as pd
from fastapi import APIRouter, Depends, Query, Request
from pydantic import BaseModel, ConfigDict, Field

from semantic_mpc.errors import SemanticMPCError
from semantic_mpc.services._common import ERRORS, context, read_access, write_access
from semantic_mpc.services.runtime import (
    Scheduler,
    ZoneRuntime,
    finite,
    next_tick,
    parse_time,
    runtime_of,
)

__all__ = ["Scheduler", "StepRequest", "ZoneRuntime", "next_tick", "router", "runtime_of"]


class StepRequest(BaseModel):
    """Body of ``POST /zones/{zone}/step``."""

    model_config = ConfigDict(extra="forbid")

    time: str | None = Field(default=None, max_length=64,
                             description="the step's start, ISO 8601 with a UTC offset; null "
                             "= the time of the zone's latest temperature sample in the store")
    t_zone: float | None = Field(default=None, strict=True, allow_inf_nan=False, ge=-50.0,
                                 le=100.0, description="measured zone temperature [degC]; "
                                 "null = read it from the time-series store")


class FieldWrite(BaseModel):
    """Where the step's commands went besides the store (docs/services.md)."""

    kind: str = Field(description="bacnet or boptest")
    target: str = Field(description="the device or test written to")
    written: bool
    error: str | None = Field(description="why the write failed (the commands are in the "
                                          "store regardless)")
    objects: list[str] | None = Field(default=None, description="BACnet objects written")
    inputs: list[str] | None = Field(default=None, description="BOPTEST inputs written")
    t_zone_next: float | None = Field(default=None, description="BOPTEST: the zone "
                                      "temperature at the step's end, stored [degC]")


class StepResponse(BaseModel):
    """One step's decision (null where a number does not apply)."""

    zone: str
    time: str = Field(description="the step's start (UTC)")
    k: int = Field(description="steps since the zone's first step")
    status: str
    message: str
    t_zone: float = Field(description="the measurement used [degC]")
    actuators: list[str]
    points: list[str] = Field(description="the actuator point IDs the commands were written to")
    u: list[float] = Field(description="commands in [0, 1], in the actuators' order")
    setpoints: list[float] | None = Field(description="heating, cooling set-points [degC]")
    t_pred: list[float] | None = Field(description="planned zone temperature [degC], N_c+1")
    times_pred: list[str] | None
    pred_1: float | None
    pred_nc: float | None
    si: bool
    si_eligible: bool
    si_accepted: bool
    rmse: float | None = Field(description="trigger's RMSE [K]")
    threshold: float | None = Field(description="trigger's threshold [K]")
    theta: list[float] = Field(description="r_w [K/W], c_z [J/K], alpha")
    fallback: str
    solve_ms: float | None
    cost: float | None = Field(description="planned cost over the horizon [currency]")
    field: FieldWrite | None = Field(default=None, description="the commands written to "
                                     "the field where the graph says so (BACnet, BOPTEST)")
    replayed: bool = Field(description="true: the recorded answer of a repeated step")


class ZoneState(BaseModel):
    zone: str
    epoch: str | None
    k: int | None
    last: StepResponse | None
    n_si: int
    kpis: dict[str, float | None]


router = APIRouter(tags=["MPC service"])


@router.post("/zones/{zone:path}/step", response_model=StepResponse, responses=ERRORS,
             dependencies=[Depends(write_access)],
             summary="one control step at a given time (commands written to the store)")
def post_step(zone: str, body: StepRequest, request: Request) -> dict[str, Any]:
    t = None if body.time is None else parse_time(body.time, "time")
    return runtime_of(context(request), zone).step(t, body.t_zone)


@router.get("/zones/{zone:path}/state", response_model=ZoneState, responses=ERRORS,
            dependencies=[Depends(read_access)], summary="the zone's MPC state")
def get_state(zone: str, request: Request) -> dict[str, Any]:
    return runtime_of(context(request), zone).summary()


@router.delete("/zones/{zone:path}/state", response_model=ZoneState, responses=ERRORS,
               dependencies=[Depends(write_access)],
               summary="reset the zone's MPC state (a fresh controller)")
def delete_state(zone: str, request: Request) -> dict[str, Any]:
    rt = runtime_of(context(request), zone)
    rt.reset()
    return rt.summary()


class Dashboard(BaseModel):
    """What the operator page draws (times in the building's local time, naive)."""

    zone: str
    timezone: str
    currency: str
    records: dict[str, list[Any]]
    actuators: list[str]
    plan: dict[str, list[Any]] | None
    forecast: dict[str, list[Any]] | None
    si_events: list[dict[str, Any]]
    kpis: dict[str, float | None]
    last: StepResponse | None
    figures: dict[str, dict[str, Any]] = Field(
        description="plotly.js figures (data, layout) of semantic_mpc.loop.plots: "
                    "temperature, commands, theta, forecast")


def _local(times: Any, tz: str) -> list[str]:
    idx = pd.DatetimeIndex(pd.to_datetime(list(times), utc=True))
    return [t.strftime("%Y-%m-%d %H:%M") for t in idx.tz_convert(tz)]


@router.get("/zones/{zone:path}/dashboard", response_model=Dashboard, responses=ERRORS,
            dependencies=[Depends(read_access)], summary="the operator page's data for a zone")
def get_dashboard(zone: str, request: Request,
                  hours: Annotated[float, Query(gt=0, le=168, allow_inf_nan=False,
                                                description="history shown [h]")] = 72.0
                  ) -> dict[str, Any]:
    from semantic_mpc.forecast.service import forecast
    from semantic_mpc.loop.orchestrate import tariff_currency

    ctx = context(request)
    rt = runtime_of(ctx, zone)
    tz = rt.setup.timezone or "UTC"
    with rt.lock:
        recs = list(rt.records)
        last = rt.last
    if recs:
        end = pd.Timestamp(recs[-1]["time"])
        recs = [r for r in recs if pd.Timestamp(r["time"]) > end - pd.Timedelta(hours=hours)]
    cols: dict[str, list[Any]] = {"time": _local([r["time"] for r in recs], tz)}
    for key in ("t_zone", "t_lower", "t_upper", "price", "t_amb", "rmse", "threshold"):
        cols[key] = [finite(r[key]) for r in recs]
    for i, kind in enumerate(rt.kinds):
        cols[f"u_{kind}"] = [r["u"][i] for r in recs]
    for i, name in enumerate(("r_w", "c_z", "alpha")):
        cols[name] = [r["theta"][i] for r in recs]
    events = [{"time": _local([r["time"]], tz)[0], "accepted": r["si_accepted"],
               "rmse": finite(r["rmse"]), "theta": r["theta"]} for r in recs if r["si"]]
    plan = None
    fc_out: dict[str, list[Any]] | None = None
    if last is not None:
        if last.get("t_pred"):
            from semantic_mpc.control.comfort import comfort_bounds

            tp = pd.DatetimeIndex(pd.to_datetime(last["times_pred"], utc=True))
            lo, hi, _ = comfort_bounds(rt.setup, tp)
            plan = {"time": _local(tp, tz), "t_pred": last["t_pred"],
                    "t_lower": [float(x) for x in lo], "t_upper": [float(x) for x in hi]}
        try:
            fc = forecast(rt.setup, pd.Timestamp(last["time"]), rt.ctrl.n_c * rt.setup.dt,
                          data_dir=ctx.data_dir)
            fc_out = {"time": _local(fc.index, tz),
                      "t_amb": [finite(v) for v in fc["t_amb"]],
                      "price": [finite(v) for v in fc["price"]],
                      "ghi": [finite(v) for v in fc["ghi"]] if "ghi" in fc else []}
        except (SemanticMPCError, ValueError):
            fc_out = None
    from semantic_mpc.loop import plots

    currency = tariff_currency(rt.setup)
    axis = f"local time ({tz})"
    t = cols["time"]
    figures = {
        "temperature": plots.temperature_figure(
            t, {"zone": cols["t_zone"]}, cols["t_lower"], cols["t_upper"], axis=axis,
            plan=plan, si_times=[e["time"] for e in events],
            si_accepted=[bool(e["accepted"]) for e in events]),
        "commands": plots.commands_figure(t, {k: cols[f"u_{k}"] for k in rt.kinds},
                                          axis=axis),
        "theta": plots.theta_figure(t, cols["r_w"], cols["c_z"], cols["alpha"], axis=axis),
        "forecast": plots.forecast_figure(fc_out["time"] if fc_out else [],
                                          fc_out["t_amb"] if fc_out else [],
                                          fc_out["price"] if fc_out else [],
                                          currency=currency, axis=axis)}
    return {"zone": rt.zone, "timezone": tz, "currency": currency,
            "records": cols, "actuators": rt.kinds, "plan": plan, "forecast": fc_out,
            "si_events": events, "kpis": {k: finite(v) for k, v in rt.kpis.items()},
            "last": last, "figures": figures}


