"""Every enumeration of choices the toolkit checks, defined once (STYLE.md, practice 12).

A module that checks one of these imports it from here; :func:`check_choice` raises the one
message. This is a base module: it imports nothing of the package but the errors.
"""

from __future__ import annotations

from typing import Any

from semantic_mpc.errors import ConfigError, SemanticMPCError

__all__ = [
    "BACKOFF_MODES",
    "CAPACITY_MODES",
    "COMMAND_MODES",
    "DEFAULT_CAPACITY_MODE",
    "FORECAST_MODES",
    "RBC_MODES",
    "SI_MODES",
    "SI_OBJECTIVES",
    "SOLAR_INPUTS",
    "ZONE_MODELS",
    "check_choice",
]

#: solar input of the zone model: global horizontal irradiance (the paper) or the irradiance on
#: each window's plane from the graph's orientations (ours; DESIGN §5)
SOLAR_INPUTS: tuple[str, ...] = ("ghi", "windows")
#: the zone's heat capacity C_z0: every layer (the paper) or ISO 13790's effective capacity
CAPACITY_MODES: tuple[str, ...] = ("total", "effective")
#: the default everywhere (CLI, setup, services, experiments): the paper's total capacity was
#: 3-6 times the identified one (DESIGN §5)
DEFAULT_CAPACITY_MODE = "effective"
#: the zone model of the MPC and the SI: the paper's 1R1C, or the two-state grey-box (zone air
#: and thermal mass, :mod:`semantic_mpc.control.rc2`) with a Kalman filter for the mass
ZONE_MODELS: tuple[str, ...] = ("1r1c", "2state")
#: when the system identification runs (DESIGN §6)
SI_MODES: tuple[str, ...] = ("event", "event-relative", "every_step", "periodic", "never")
#: what the identification fits: one-step or multi-step (simulation over N_c) errors
SI_OBJECTIVES: tuple[str, ...] = ("one-step", "multi-step")
#: the MPC's tightening of the comfort band: none (the paper), a fixed margin per side [K], or a
#: quantile of the recent one-step prediction errors, or per horizon step of the k-step errors
BACKOFF_MODES: tuple[str, ...] = ("none", "fixed", "quantile", "horizon")
#: rule-based baselines: unoccupied-off (the paper) or set-back with optimal start
RBC_MODES: tuple[str, ...] = ("paper", "setback")
#: forecasts the MPC sees: the actual values or seeded noisy forecasts
FORECAST_MODES: tuple[str, ...] = ("perfect", "noisy")
#: what the controller writes to the plant: actuator shares, or heating/cooling set-points
COMMAND_MODES: tuple[str, ...] = ("power", "setpoint")


def check_choice(value: Any, choices: tuple[str, ...], *, name: str,
                 error: type[SemanticMPCError] = ConfigError) -> str:
    """Return ``value`` if it is one of ``choices``; else raise ``error`` naming ``name``."""
    if not isinstance(value, str) or value not in choices:
        raise error(f"{name}: expected one of {list(choices)}, got {value!r}")
    return value
