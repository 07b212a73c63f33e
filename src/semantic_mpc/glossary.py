"""Canonical names and units used across semantic-mpc.

SI units inside the library; a unit suffix marks a non-SI quantity (``t_zone_c`` in °C,
``e_kwh``, ``price`` in EUR/kWh by convention). Use these names for arguments, DataFrame
columns and JSON keys.
"""

from __future__ import annotations

__all__ = ["GLOSSARY"]

#: name -> (unit, meaning)
GLOSSARY: dict[str, tuple[str, str]] = {
    "t_zone": ("°C", "zone mean air temperature (absolute temperatures are in °C at the edges; "
                     "the RC model is affine, so differences are K)"),
    "t_amb": ("°C", "ambient (outdoor dry-bulb) air temperature"),
    "ghi": ("W/m^2", "global horizontal irradiance"),
    "solar": ("W/m^2 or W", "the solar disturbance multiplied by alpha: GHI in 'ghi' mode, "
                            "sum_j g_j A_j I_j(t) in 'windows' mode"),
    "q_hvac": ("W", "heat delivered to the zone by the HVAC system (negative = cooling)"),
    "q_int": ("W/m^2", "internal heat gains per floor area"),
    "price": ("EUR/kWh", "electricity price"),
    "p_el": ("W", "purchased (electric) power, sum_j |Q_max,j| u_j"),
    "u": ("-", "normalised actuator commands in [0, 1]"),
    "q_max": ("W", "nominal input power of an actuator (cooling coil negative)"),
    "efficiency": ("-", "efficiency (COP for cooling) of an actuator"),
    "r_w": ("K/W", "envelope thermal resistance of the 1R1C model"),
    "c_z": ("J/K", "zone heat capacity of the 1R1C model"),
    "alpha": ("m^2 ('ghi' mode) or - ('windows' mode)", "solar aperture / correction"),
    "theta": ("-", "(r_w, c_z, alpha)"),
    "dt": ("s", "controller and plant step"),
    "area": ("m^2", "zone floor area"),
    "volume": ("m^3", "zone air volume"),
    "e_kwh": ("kWh", "energy"),
    # -- the per-step trace of a closed-loop run (loop.checkpoint.TRACE_FIELDS)
    "t_meas": ("°C", "measured zone temperature (t_zone plus sensor noise) at the end of a step"),
    "t_lower": ("°C", "lower comfort bound at the end of a step"),
    "t_upper": ("°C", "upper comfort bound at the end of a step"),
    "occupied": ("-", "the zone is occupied at the end of a step (bool)"),
    "q_heat": ("W", "heat delivered by the heating actuators over a step"),
    "q_cool": ("W", "heat removed by the cooling actuators over a step (positive)"),
    "pred_1": ("°C", "the controller's model prediction of the next step's t_meas"),
    "pred_nc": ("°C", "the controller's prediction of t_meas at the end of its horizon"),
    "si": ("-", "a system identification ran at this step (bool)"),
    "si_eligible": ("-", "a system identification could run at this step (bool)"),
    "si_accepted": ("-", "the identified theta replaced the one in force (bool)"),
    "rmse": ("K", "RMSE of the last N_t one-step prediction errors (the event trigger's)"),
    "threshold": ("K", "the event trigger's threshold in force"),
    "solve_ms": ("ms", "time of the MPC solve (updates, HiGHS, extraction)"),
    "ctrl_ms": ("ms", "the controller's compute time for one step"),
    "fallback": ("-", "the step's command came from the fallback chain, not an MPC optimum"),
    # -- KPIs of a run (loop.kpi.KPIs); BOPTEST's definitions where BOPTEST has one
    "steps": ("-", "number of steps"),
    "cost_eur": ("EUR (the tariff's currency)", "operating cost of the purchased energy"),
    "energy_kwh": ("kWh", "purchased energy"),
    "energy_kwh_m2": ("kWh/m^2", "purchased energy per floor area"),
    "peak_kw": ("kW", "largest 15-minute mean purchased power (BOPTEST max_15)"),
    "peak_kw_m2": ("kW/m^2", "peak_kw per floor area"),
    "tdis_kh": ("K·h", "thermal discomfort: the deviation from the comfort band over time"),
    "tdis_occupied_kh": ("K·h", "thermal discomfort in occupied hours"),
    "max_violation_k": ("K", "largest deviation from the comfort band"),
    "si_count": ("-", "system identification runs"),
    "si_share": ("-", "si_count over the steps at which an identification could run"),
    "si_eligible_steps": ("-", "steps at which an identification could run"),
    "mpc_solve_p50_ms": ("ms", "median MPC solve time"),
    "mpc_solve_p95_ms": ("ms", "95th percentile of the MPC solve time"),
    "rmse_1step_k": ("K", "RMSE of the one-step predictions against the measurement"),
    "rmse_nc_k": ("K", "RMSE of the N_c-ahead predictions against the measurement"),
    "time_ratio": ("-", "mean controller compute time per step over dt (BOPTEST time_rat)"),
    "wall_s": ("s", "wall time of a run"),
    "fallback_steps": ("-", "steps whose command came from the fallback chain"),
    "solver_failures": ("-", "MPC solves that did not reach an optimum"),
    "stale_steps": ("-", "steps without a good zone-temperature reading for longer than the "
                         "staleness limit"),
    "si_failures": ("-", "identifications that failed (no fit)"),
    "sensor_fault_steps": ("-", "steps whose zone-temperature reading was faulty"),
    "sensor_fault": ("-", "the step's zone-temperature reading was faulty (bool)"),
    "stale": ("-", "no good reading for longer than the staleness limit at this step (bool)"),
    "solver_failed": ("-", "the step's MPC solve did not reach an optimum (bool)"),
    "si_failed": ("-", "the step's identification failed (bool)"),
    "u_cooling_coil": ("-", "the cooling coil's applied share over a step (NaN: no such "
                            "actuator)"),
    "u_heating_coil": ("-", "the heating coil's applied share over a step"),
    "u_reheat_coil": ("-", "the reheat coil's applied share over a step"),
    "u_radiator": ("-", "the radiator's applied share over a step"),
    "tdis_occupied_lower_kh": ("K·h", "occupied discomfort below the lower comfort bound"),
    "tdis_occupied_upper_kh": ("K·h", "occupied discomfort above the upper comfort bound"),
    "switches_per_day": ("1/d", "per actuator kind: on/off switches per day, a switch being "
                                "the share crossing 1 % of full power (either way)"),
    "switches_per_day_max": ("1/d", "the largest switches_per_day over the actuators"),
    "simultaneous_steps": ("-", "steps in which a heating and a cooling actuator are both "
                                "above 1 % of full power"),
}
