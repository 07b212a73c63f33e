"""Typed options of the controller families, parsed once (from an experiment, a service call).

The graph states a zone's controller settings (horizons, trigger threshold, penalties, solar
input, back-off: :class:`~semantic_mpc.control.setup.ControllerSetup`); an experiment may
override them per controller. An option left ``None`` takes the graph's value;
:meth:`MPCControllerOptions.apply` returns the setup with the overrides in force, which is
all the controller then reads.

:func:`parse_options` turns a plain mapping (a TOML table) into the family's dataclass,
rejecting unknown keys and bad values with a :class:`~semantic_mpc.errors.ConfigError` that
names ``where.key``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from semantic_mpc.choices import (
    CAPACITY_MODES,
    COMMAND_MODES,
    DEFAULT_CAPACITY_MODE,
    FORECAST_MODES,
    RBC_MODES,
    SI_MODES,
    SI_OBJECTIVES,
    SOLAR_INPUTS,
    ZONE_MODELS,
    check_choice,
)
from semantic_mpc.control.rbc import RBCConfig
from semantic_mpc.control.setup import ControllerSetup
from semantic_mpc.errors import ConfigError, ValidationError

__all__ = [
    "FAMILIES",
    "MPCControllerOptions",
    "RBCControllerOptions",
    "parse_options",
]


@dataclass(frozen=True, kw_only=True)
class MPCControllerOptions:
    """Options of the MPC family (``None`` = the graph's setting).

    solar_input: "ghi" (the paper) or "windows" (window-plane irradiance); None = the graph's.
    capacity_mode: "total" (the paper) or "effective" (ISO 13790's internal heat capacity).
    si_mode, threshold [K], margin [K], period_h [h], si_objective: the identification policy
        (:class:`~semantic_mpc.control.identification.SIPolicy`); threshold None = the graph's ρ.
    back_off: K on both sides, or "quantile:Q" / "horizon:Q" / "none"; back_off_lower / back_off_upper: K on
        one side (None = back_off); all None = the graph's back-off.
    penalty_lower / penalty_upper: slack penalties [EUR/(K h)]; None = the graph's.
    move_penalty: move suppression [EUR/kW of change]; None = the graph's.
    model: the zone model, "1r1c" (the paper's) or "2state" (air + mass with a Kalman filter);
        None = the graph's (``ControllerSetup.model``).
    offset_free: the two-state model's filter also estimates a disturbance on the air (K per
        step, a random walk) that the MPC carries over its horizon (offset-free MPC).
    disturbance_decay_h: with offset_free, the disturbance fades with this time constant [h]
        over the horizon (an AR(1), ``exp(-dt/tau)`` per step) instead of being carried whole;
        None = carried whole (integrating).
    warmup_learning: learn a margin on the lower bound after each step-up of the band (the
        start of occupancy) from the shortfalls measured after the past ones
        (:class:`~semantic_mpc.control.warmup.WarmupMargin`).
    si_start_h: hours of data before the first identification may run (capped at the
        identification horizon N_s, which is the default: the paper's).
    forecast_mode: "perfect" or "noisy" (seeded by forecast_seed, None = the experiment seed).
    command_mode: "power" (actuator shares) or "setpoint" (heating/cooling set-points from the
        optimal trajectory, for a plant whose thermostat tracks them).
    price_floor: the LP's energy price is at least this [the tariff's currency per kWh]
        (``MPCOptions.price_floor``:
        0 = negative prices are not chased by burning energy); "none" = the tariff's prices.
    fallback_plan_h: after a failed solve, the last optimal plan's next moves are applied for
        at most this long [h] (and never past its horizon), then the rule-based fallback.
    """

    solar_input: str | None = None
    capacity_mode: str = DEFAULT_CAPACITY_MODE
    si_mode: str = "event-relative"
    threshold: float | None = None
    margin: float | None = None
    period_h: float | None = None
    si_objective: str = "one-step"
    back_off: float | str | None = None
    back_off_lower: float | None = None
    back_off_upper: float | None = None
    penalty_lower: float | None = None
    penalty_upper: float | None = None
    move_penalty: float | None = None
    si_start_h: float | None = None
    model: str | None = None
    offset_free: bool = False
    disturbance_decay_h: float | None = None
    warmup_learning: bool = False
    forecast_mode: str = "perfect"
    forecast_seed: int | None = None
    command_mode: str = "power"
    fallback_plan_h: float = 1.0
    price_floor: float | None = 0.0

    def apply(self, setup: ControllerSetup) -> ControllerSetup:
        """``setup`` with this controller's overrides of the graph's settings in force."""
        changes: dict[str, Any] = {}
        if self.threshold is not None:
            changes["trigger_threshold"] = float(self.threshold)
        if self.penalty_lower is not None:
            changes["penalty_lower"] = float(self.penalty_lower)
        if self.penalty_upper is not None:
            changes["penalty_upper"] = float(self.penalty_upper)
        if self.move_penalty is not None:
            changes["move_penalty"] = float(self.move_penalty)
        if self.model is not None:
            changes["model"] = self.model
        b, lo, hi = self.back_off, self.back_off_lower, self.back_off_upper
        if isinstance(b, str):
            mode, _, q = b.partition(":")
            changes["back_off_mode"] = mode
            if mode in ("quantile", "horizon"):
                changes["back_off_quantile"] = float(q or 0.9)
            if mode == "horizon" and (lo is not None or hi is not None):
                # the fixed margins are the prior until the k-step errors exist
                changes["back_off_lower"] = setup.back_off_lower if lo is None else float(lo)
                changes["back_off_upper"] = setup.back_off_upper if hi is None else float(hi)
        elif b is not None or lo is not None or hi is not None:
            base = float(b) if b is not None else None
            lo_v = lo if lo is not None else base
            hi_v = hi if hi is not None else base
            lo_v = setup.back_off_lower if lo_v is None else float(lo_v)
            hi_v = setup.back_off_upper if hi_v is None else float(hi_v)
            changes["back_off_mode"] = "fixed" if (lo_v > 0 or hi_v > 0) else "none"
            changes["back_off_lower"] = lo_v
            changes["back_off_upper"] = hi_v
        return dataclasses.replace(setup, **changes) if changes else setup


@dataclass(frozen=True, kw_only=True)
class RBCControllerOptions:
    """Options of the rule-based family: ``mode`` ("paper" or "setback"), the
    :class:`~semantic_mpc.control.rbc.RBCConfig` (set-points, dead-band, gains, optimal start)
    and the margin search of ``rbc-tuned`` (:mod:`semantic_mpc.loop.tuning`).

    tune: the experiment searches the band margins [K] (``config.band_margin_lower`` /
        ``_upper``: the occupied set-points moved inward from the comfort band) for the
        smallest ones whose closed loop keeps the occupied discomfort within ``tune_target``
        [K h] over the evaluated period (:mod:`semantic_mpc.loop.tuning`).
    tune_target: the occupied discomfort the margin must keep [K h] (0.5).
    tune_resolution: the margin's resolution [K] (0.1).
    tune_max_trials: most closed-loop trials of the search (6).
    """

    mode: str = "paper"
    config: RBCConfig = field(default_factory=RBCConfig)
    tune: bool = False
    tune_target: float = 0.5
    tune_resolution: float = 0.1
    tune_max_trials: int = 6


#: family -> options class
FAMILIES: dict[str, type] = {"mpc": MPCControllerOptions, "rbc": RBCControllerOptions}

_MPC_CHOICES: dict[str, tuple[str, ...]] = {
    "solar_input": SOLAR_INPUTS, "capacity_mode": CAPACITY_MODES, "si_mode": SI_MODES,
    "si_objective": SI_OBJECTIVES, "forecast_mode": FORECAST_MODES,
    "command_mode": COMMAND_MODES,
    "model": ZONE_MODELS,
}
_MPC_NUMBERS = {"threshold": True, "margin": False, "period_h": True, "back_off_lower": False,
                "back_off_upper": False, "penalty_lower": False, "penalty_upper": False,
                "fallback_plan_h": False, "move_penalty": False,
                "si_start_h": True, "disturbance_decay_h": True}  # name -> strictly positive
_RBC_FIELDS = {f.name: f for f in dataclasses.fields(RBCConfig)}


def _number(value: Any, key: str, *, strict: bool) -> float:
    if (isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value)
            or (value <= 0 if strict else value < 0)):
        bound = "> 0" if strict else ">= 0"
        raise ConfigError(f"{key}: expected a finite number {bound}, got {value!r}")
    return float(value)


def _back_off(value: Any, key: str) -> float | str:
    if isinstance(value, str):
        mode, _, q = value.partition(":")
        if mode == "none" and not q:
            return "none"
        try:
            ok = mode in ("quantile", "horizon") and 0.0 < float(q or 0.9) <= 1.0
        except ValueError:
            ok = False
        if not ok:
            raise ConfigError(f"{key}: expected a margin in K, 'quantile:Q' or 'horizon:Q' with "
                              f"Q in (0, 1], got {value!r}")
        return value
    return _number(value, key, strict=False)


def _parse_mpc(data: Mapping[str, Any], where: str) -> MPCControllerOptions:
    known = {f.name for f in dataclasses.fields(MPCControllerOptions)}
    kw: dict[str, Any] = {}
    for opt, value in data.items():
        key = f"{where}.{opt}"
        if opt not in known:
            raise ConfigError(f"{key}: unknown option for a mpc controller; expected one of "
                              f"{sorted(known)}")
        if value is None:  # "none" from a sweep: the default rule
            kw[opt] = None
        elif opt in _MPC_CHOICES:
            kw[opt] = check_choice(value, _MPC_CHOICES[opt], name=key)
        elif opt == "back_off":
            kw[opt] = _back_off(value, key)
        elif opt in _MPC_NUMBERS:
            kw[opt] = _number(value, key, strict=_MPC_NUMBERS[opt])
        elif opt == "price_floor":
            if value == "none":
                kw[opt] = None
            elif isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value):
                raise ConfigError(f"{key}: expected a price in EUR/kWh or 'none', got {value!r}")
            else:
                kw[opt] = float(value)
        elif opt in ("offset_free", "warmup_learning"):
            if not isinstance(value, bool):
                raise ConfigError(f"{key}: expected true or false, got {value!r}")
            kw[opt] = value
        elif opt == "forecast_seed":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{key}: expected an integer, got {value!r}")
            kw[opt] = value
    for opt in ("capacity_mode", "si_mode", "si_objective", "forecast_mode", "command_mode",
                "fallback_plan_h"):
        if opt in kw and kw[opt] is None:
            raise ConfigError(f"{where}.{opt}: expected a value, got none")
    opts = MPCControllerOptions(**kw)
    if opts.si_mode == "periodic" and opts.period_h is None:
        raise ConfigError(f"{where}.period_h: si_mode 'periodic' needs period_h (hours)")
    if opts.disturbance_decay_h is not None and not opts.offset_free:
        raise ConfigError(f"{where}.disturbance_decay_h: fades the offset-free disturbance; "
                          f"it needs offset_free = true")
    return opts


_RBC_TUNE = {"tune", "tune_target", "tune_resolution", "tune_max_trials"}
#: RBCConfig numbers that may be 0 (the others must be > 0)
_RBC_NON_NEGATIVE = ("warmup_min_lead", "warmup_max_lead", "deadband", "band_margin",
                     "band_margin_lower", "band_margin_upper")
#: a side's band margins and the fixed set-point they replace
_RBC_SIDES = (("heating_setpoint", ("band_margin", "band_margin_lower")),
              ("cooling_setpoint", ("band_margin", "band_margin_upper")))


def _parse_rbc(data: Mapping[str, Any], where: str) -> RBCControllerOptions:
    mode = "paper"
    cfg: dict[str, Any] = {}
    tune: dict[str, Any] = {}
    for opt, value in data.items():
        key = f"{where}.{opt}"
        if opt == "mode":
            mode = check_choice(value, RBC_MODES, name=key)
            continue
        if opt in _RBC_TUNE:
            if opt == "tune":
                if not isinstance(value, bool):
                    raise ConfigError(f"{key}: expected true or false, got {value!r}")
                tune[opt] = value
            elif opt == "tune_max_trials":
                if isinstance(value, bool) or not isinstance(value, int) or not 2 <= value <= 20:
                    raise ConfigError(f"{key}: expected an integer from 2 to 20, got {value!r}")
                tune[opt] = value
            else:
                tune[opt] = _number(value, key, strict=True)
            continue
        if opt not in _RBC_FIELDS:
            raise ConfigError(f"{key}: unknown option for a rbc controller; expected one of "
                              f"{sorted({'mode', *_RBC_TUNE, *_RBC_FIELDS})}")
        if value is None and _RBC_FIELDS[opt].default is None:  # "none": the derived rule
            cfg[opt] = None
        elif opt == "heating_order":
            if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
                raise ConfigError(f"{key}: expected a list of actuator kinds, got {value!r}")
            cfg[opt] = tuple(value)
        elif opt == "optimal_start":
            if not isinstance(value, bool):
                raise ConfigError(f"{key}: expected true or false, got {value!r}")
            cfg[opt] = value
        elif opt.endswith("_setpoint") or opt.startswith("setback_"):
            if (isinstance(value, bool) or not isinstance(value, int | float)
                    or not math.isfinite(value) or not -40.0 <= value <= 80.0):
                raise ConfigError(f"{key}: expected a set-point in degC, got {value!r}")
            cfg[opt] = float(value)
        else:
            cfg[opt] = _number(value, key, strict=opt not in _RBC_NON_NEGATIVE)
    for fixed, margins in _RBC_SIDES:
        given = [m for m in margins if cfg.get(m) is not None]
        if fixed in cfg and given:
            raise ConfigError(f"{where}.{fixed}: give either {given[0]} or the occupied "
                              "set-point, not both")
    margins_given = [m for m in ("band_margin", "band_margin_lower", "band_margin_upper")
                     if cfg.get(m) is not None]
    if tune.get("tune") and margins_given:
        raise ConfigError(f"{where}.{margins_given[0]}: the margins of a tuned controller "
                          "(tune = true) are found by the search; leave them out")
    try:
        config = RBCConfig(**cfg)
    except ValidationError as exc:  # RBCConfig's own checks (set-point order, leads)
        msg = str(exc)
        if msg.startswith("RBCConfig."):
            raise ConfigError(f"{where}.{msg[len('RBCConfig.'):]}") from None
        raise ConfigError(f"{where}: {msg}") from None
    return RBCControllerOptions(mode=mode, config=config, **tune)


def parse_options(family: str, data: Mapping[str, Any], *,
                  where: str = "options") -> MPCControllerOptions | RBCControllerOptions | Any:
    """The typed options of ``family`` ("mpc", "rbc" or a registered family, e.g. "remote":
    :func:`~semantic_mpc.control.families.register_controller`) from a plain mapping."""
    if family == "mpc":
        return _parse_mpc(data, where)
    if family == "rbc":
        return _parse_rbc(data, where)
    from semantic_mpc.control.families import controller_family  # registered families

    plugin = controller_family(family)
    if plugin is not None:
        return plugin.parse(data, where)
    raise ConfigError(f"{where}: unknown controller family {family!r}; expected one of "
                      f"{sorted(FAMILIES)}")
