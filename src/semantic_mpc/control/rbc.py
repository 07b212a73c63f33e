"""Rule-based baselines (DESIGN §6): ``rbc-paper``, ``rbc-setback`` and (tuned by the loop,
:mod:`semantic_mpc.loop.tuning`) ``rbc-tuned``.

All run an ASHRAE Guideline 36-style occupied sequence: a PI heating loop to the heating
set-point (the delivered heat demand is filled radiator first, then heating coil, then reheat
coil) and a PI cooling loop to the cooling set-point (cooling coil). Outside occupied hours
``paper`` switches everything off ("unoccupied-off", as in the paper; a lightweight zone then
floats far out of the band) and ``setback`` keeps the same loops on set-back set-points
(17.5 / 31.5 degC), the comfort-equivalent baseline. ``band_margin`` places the occupied
set-points at the comfort band's edges moved inward by a margin (``rbc-tuned``: the smallest
margin that keeps occupied discomfort within a target, found by a search).

Optimal start (``setback`` mode, on by default): as in Guideline 36's warm-up / cool-down modes,
the occupied set-points are switched on early enough that the zone reaches them at the start of
occupancy. The lead is ``warmup_min_lead`` plus the temperature gap to the occupied set-point
over an assumed warm-up (``warmup_rate``) or cool-down (``cooldown_rate``) rate, capped at
``warmup_max_lead``; once started, the warm-up holds until occupancy begins. ``paper`` mode stays
strictly unoccupied-off (no warm-up): the paper's baseline (an ASHRAE sequence with
"Unoccupied-Off" mode, its section on results) states no warm-up, so ``rbc-paper`` keeps the
paper's rule; ``optimal_start=True`` turns it on in ``paper`` mode as a variant.

PI gains from the zone (unless set): the loops are tuned on the setup's own 1R1C prior θ0
(gain R_w0 [K/W], time constant R_w0 C_z0 [s]) with the SIMC rules (Skogestad, "Simple analytic
rules for model reduction and PID controller tuning", J. Process Control 13 (2003) 291-309):

- ``kp = C_z0 / tau_c`` [W/K]: a 1 K error asks for the power that moves the zone's capacity
  by 1 K in the closed-loop time constant ``tau_c`` (``pi_time_constant``; default
  ``max(30 min, 6 dt)``). For a zone that is lag-dominant (R_w0 C_z0 >> tau_c: 5.4 h against
  30 min for Case 600) this is SIMC's ``kc = tau / (k tau_c)`` with the zone seen as an
  integrator of slope 1/C_z0.
- ``ti = min(R_w0 C_z0, tau_c)`` [s]: SIMC's ``min(tau, 4 tau_c)`` with the factor 1
  instead of 4. On the integrating approximation the closed loop then has
  ``s^2 + s/tau_c + 1/tau_c^2`` as characteristic polynomial: damping 0.5 (about 16 %
  overshoot of a set-point step; 4 gives 1, critically damped) for a much faster rejection of
  the solar load, which an RBC has no forecast of. Measured on the EnergyPlus Case 600 plant
  (``examples/rbc-rc-week.toml`` with ``[plant] kind = "energyplus"``, ``internal_gains =
  "actuated"`` and ``band_margin_upper = 0.5``: cooling to 26.5 degC): occupied discomfort 0.07 K h with
  ti = tau_c against 2.30 K h with 2 tau_c; on the RC plant the command did not ring more
  (it moved 5.6 against 4.9 full-scale units a day).
- the actuators' power enters through the proportional band ``Q_max / kp`` (the error at
  which a loop's proportional part alone is at full power; Case 600 with the default
  ``tau_c``: 3.4 K heating, 4.2 K cooling) and the anti-windup limit; ``kp`` is capped at
  ``Q_max / min_proportional_band`` (2 K) so that a zone whose capacity is large against its
  actuators' power does not get a loop that acts on/off on its light air node. Case 900 (C_z0
  14.8 MJ/K, seven times Case 600's, with the same actuators) has a derived band of 0.5 K;
  with that band its set-back RBC switched the radiator 143 times a day and left 7.0 K h of
  occupied discomfort (worst 2.6 K) in the first January week on EnergyPlus (Stuttgart); with
  2 K it switches 6.9 times a day at 0.52 K h (worst 0.50 K) for 3 % more cost, with 3 K 4.9
  times at 0.71 K h. Case 600's bands are wider than 2 K, so its loops are unchanged.
- why ``tau_c`` is not shorter: C_z0 holds the capacity that a change of the zone temperature
  moves over hours. Within one 5-min step the HVAC heat moves the air node and the surfaces'
  first layers only: on the reference RC plant of Case 600 one step at full heating (3.9 kW)
  raised the zone air 3.4 K where C_z0 (2.08 MJ/K) predicts 0.56 K, i.e. the capacity seen
  within a step is about 6 times smaller. A loop's per-step gain on that fast node is
  ``kp dt / C_fast`` = 6 dt / tau_c: 1 at the default (an error is corrected in about one
  step without overshoot), 2 is the limit of stability. Measured on that plant
  (``examples/rbc-rc-week.toml``: 2-9 July 2018, the set-back RBC): with the default the most
  switching actuator switches 4.3 times a day; with tau_c = 20 min 52.9 (the cooling coil rings
  between full power and off at night) and with the first version's fixed 1500 W/K,
  Ti 1800 s (a per-step gain of about 1.2) 40.6, with 6.2 K h of (unoccupied) discomfort
  against 0.4. Before the interlock below, that first version also flipped between heating
  and cooling: 289 sign changes of the heating-minus-cooling command in the week (code of
  commit 9dd26c9), 13 now (about two a day: morning heating, afternoon cooling), at 5.08 EUR
  and 5.5 K h occupied discomfort against 3.06 EUR and 0.00 K h. On the EnergyPlus plant of
  the same zone (4 July days) the gains from 1500 W/K down to tau_c = 45 min were all calm. ``6 dt`` keeps
  the per-step gain at 1 for longer steps. ``tests/loop/test_rbc_tuned.py`` checks it on 2
  days of the RC plant.

Dead-band (``deadband``, 1 K): the heating and cooling set-points in force are at least this far
apart (checked), and the two loops are interlocked so that no step heats and cools at once:
when both loops ask for power (an integral that has not yet decayed), the loop whose
set-point the zone is nearer to or beyond (the larger signed error) keeps its output, the other
is set to zero and its integral cleared; a loop's integral is also cleared whenever the other
one delivers. ASHRAE 90.1-2016 (section 6.4.3.1.2, as stated in PNNL's ConStrain rule
``ZoneTempControl``, https://pnnl.github.io/ConStrain/ZoneTempControl.html) asks for a 5 degF
(2.8 K) dead-band on thermostats that control both heating and cooling; the default here is narrower on purpose
(``rbc-tuned`` may bring the set-points up to 1 K of each other); set ``deadband = 2.8`` for
the code value.

Anti-windup: conditional integration (the integral is frozen while the output is saturated
and the error would drive it further into saturation) and the integral part is kept within
[0, capacity]; loops reset when switched off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

import numpy as np

from semantic_mpc.choices import RBC_MODES
from semantic_mpc.control.comfort import is_occupied
from semantic_mpc.control.setup import ComfortSchedule, ControllerSetup
from semantic_mpc.errors import ValidationError

__all__ = ["PIGains", "RBC_MODES", "RBCConfig", "RuleBasedController", "max_band_margin",
           "occupied_setpoints", "pi_gains"]



@dataclass(frozen=True, kw_only=True)
class RBCConfig:
    """Parameters of the rule-based controllers (degC, K, W/K, s).

    heating_setpoint / cooling_setpoint: occupied set-points [degC] (21 / 24, the paper).
    band_margin: when set [K], the occupied set-points are the setup's occupied comfort band
        moved inward by this margin (heating = lower + margin, cooling = upper - margin) and
        heating_setpoint / cooling_setpoint are not used (``rbc-tuned``).
    band_margin_lower / band_margin_upper: the same for one side (None = band_margin; a side
        with neither keeps its fixed set-point).
    setback_heating / setback_cooling: unoccupied set-points of ``setback`` mode [degC], inside
        the unoccupied comfort band 17-32 degC with a 0.5 K margin.
    deadband: least gap [K] between the heating and the cooling set-point in force (1 K).
    kp_heating / kp_cooling: proportional gains [W/K] of delivered heat per K of error;
        None (default) = from the zone (module docstring: C_z0 / pi_time_constant, capped by
        the proportional band).
    ti_heating / ti_cooling: integral times [s]; None = min(R_w0 C_z0, pi_time_constant).
    pi_time_constant: the closed-loop time constant tau_c [s] the derived gains aim at; None
        (default) = max(1800 s, 6 dt).
    min_proportional_band: least error [K] at which a loop with derived gains is at full power
        (2 K; module docstring).
    heating_order: actuator kinds that heat, filled in this order.
    optimal_start: morning warm-up / cool-down before occupancy; None (default) = on in
        ``setback`` mode, off in ``paper`` mode (the paper's unoccupied-off rule).
    warmup_rate / cooldown_rate: assumed rates [K/h] at which the HVAC closes the gap to the
        occupied heating / cooling set-point; None (default) = ``warmup_capacity_share`` of
        the full heating (cooling) capacity into the setup's zone capacity C_z0. A rate from
        the setup, not a learned one (G36 learns it), keeps the rule simple and reproducible.
    warmup_capacity_share: share of the capacity assumed to warm (cool) C_z0, the rest going
        into the losses and the slower mass (0.8: on the EnergyPlus Case 600 plant with its
        effective C_z0 = 2.1 MJ/K, 3.9 kW of heating give 6.7 K/h at full share and 5.4 K/h
        at 0.8, a 54 min lead from the 17.5 degC setback; the zone air took 15-50 min from
        17.5 to 21 degC; docs/results.md, "rbc-setback's optimal start").
    warmup_min_lead: lead [s] added to the gap-based one so that the PI loop has settled at
        the set-point when occupancy begins (900 s).
    warmup_max_lead: cap [s] on the lead (3 h, a usual optimal-start limit).
    """

    heating_setpoint: float = 21.0
    cooling_setpoint: float = 24.0
    band_margin: float | None = None
    band_margin_lower: float | None = None
    band_margin_upper: float | None = None
    setback_heating: float = 17.5
    setback_cooling: float = 31.5
    deadband: float = 1.0
    kp_heating: float | None = None
    ti_heating: float | None = None
    kp_cooling: float | None = None
    ti_cooling: float | None = None
    pi_time_constant: float | None = None
    min_proportional_band: float = 2.0
    heating_order: tuple[str, ...] = ("radiator", "heating_coil", "reheat_coil")
    optimal_start: bool | None = None
    warmup_rate: float | None = None
    cooldown_rate: float | None = None
    warmup_capacity_share: float = 0.8
    warmup_min_lead: float = 900.0
    warmup_max_lead: float = 10800.0

    def __post_init__(self) -> None:
        optional = ("kp_heating", "ti_heating", "kp_cooling", "ti_cooling", "warmup_rate",
                    "cooldown_rate", "pi_time_constant")
        for name in (*optional, "warmup_capacity_share", "pi_time_constant",
                     "min_proportional_band"):
            v = getattr(self, name)
            if v is None and name in optional:
                continue
            if not (math.isfinite(v) and v > 0):
                raise ValidationError(f"RBCConfig.{name}: expected a positive number, got {v!r}")
        for name in ("warmup_min_lead", "warmup_max_lead"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValidationError(f"RBCConfig.{name}: expected a non-negative number of "
                                      f"seconds, got {v!r}")
        for name in ("deadband", "band_margin", "band_margin_lower", "band_margin_upper"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise ValidationError(f"RBCConfig.{name}: expected a non-negative number of K, "
                                      f"got {v!r}")
        if self.warmup_min_lead > self.warmup_max_lead:
            raise ValidationError(f"RBCConfig.warmup_min_lead: {self.warmup_min_lead!r} s must "
                                  f"not exceed warmup_max_lead {self.warmup_max_lead!r} s")
        if self.margins == (None, None) and not (
                self.cooling_setpoint - self.heating_setpoint >= self.deadband):
            raise ValidationError(f"RBCConfig.heating_setpoint: {self.heating_setpoint!r} must be "
                                  f"below cooling_setpoint {self.cooling_setpoint!r} by at least "
                                  f"the deadband {self.deadband!r} K")
        if not self.setback_cooling - self.setback_heating >= self.deadband:
            raise ValidationError(f"RBCConfig.setback_heating: {self.setback_heating!r} must be "
                                  f"below setback_cooling {self.setback_cooling!r} by at least "
                                  f"the deadband {self.deadband!r} K")

    @property
    def margins(self) -> tuple[float | None, float | None]:
        """The (lower, upper) band margins [K] in force (None: the side's fixed set-point)."""
        lo = self.band_margin_lower if self.band_margin_lower is not None else self.band_margin
        hi = self.band_margin_upper if self.band_margin_upper is not None else self.band_margin
        return lo, hi


def occupied_setpoints(config: RBCConfig, comfort: ComfortSchedule) -> tuple[float, float]:
    """The occupied (heating, cooling) set-points [degC] of ``config`` for a zone with the
    ``comfort`` schedule: each side's edge of the occupied band moved inward by its margin
    (:attr:`RBCConfig.margins`), else the side's fixed set-point.

    Raises:
        ValidationError: when the set-points are closer than the dead-band.
    """
    m_lo, m_hi = config.margins
    if m_lo is None and m_hi is None:
        return config.heating_setpoint, config.cooling_setpoint
    lo = config.heating_setpoint if m_lo is None else comfort.occupied_lower + m_lo
    hi = config.cooling_setpoint if m_hi is None else comfort.occupied_upper - m_hi
    if not hi - lo >= config.deadband - 1e-9:
        raise ValidationError(f"RBCConfig.band_margin: the margins ({m_lo!r}, {m_hi!r}) K give "
                              f"occupied set-points {lo!r} / {hi!r} degC in the band "
                              f"[{comfort.occupied_lower}, {comfort.occupied_upper}] degC, closer "
                              f"than the deadband {config.deadband!r} K; expected at most "
                              f"{max_band_margin(config, comfort)!r} K a side")
    return lo, hi


def max_band_margin(config: RBCConfig, comfort: ComfortSchedule) -> float:
    """The largest margin [K] that, taken on both sides, keeps the dead-band between the
    occupied set-points."""
    return max(0.0, (comfort.occupied_upper - comfort.occupied_lower - config.deadband) / 2.0)


@dataclass(frozen=True)
class PIGains:
    """The gains a loop runs with: kp [W/K], ti [s], capacity [W]; ``derived`` = from the
    zone (module docstring), else from the config."""

    kp: float
    ti: float
    capacity: float
    derived: bool

    @property
    def proportional_band(self) -> float:
        """Error [K] at which the loop's proportional part alone is at full power."""
        return self.capacity / self.kp


def pi_gains(setup: ControllerSetup, config: RBCConfig, *, capacity: float,
             kp: float | None, ti: float | None) -> PIGains:
    """The PI gains of a loop delivering up to ``capacity`` [W] into ``setup``'s zone: the
    given ``kp`` / ``ti``, or the ones derived from θ0 (the module docstring's rule)."""
    th = setup.theta0
    tau_c = (config.pi_time_constant if config.pi_time_constant is not None
             else max(1800.0, 6.0 * setup.dt))
    derived_kp = th.c_z / tau_c
    if capacity > 0:
        derived_kp = min(derived_kp, capacity / config.min_proportional_band)
    derived_ti = min(th.r_w * th.c_z, tau_c)
    return PIGains(kp=derived_kp if kp is None else kp, ti=derived_ti if ti is None else ti,
                   capacity=capacity, derived=kp is None and ti is None)


class _PI:
    """PI loop on delivered power [W] in [0, capacity], conditional integration."""

    def __init__(self, kp: float, ti: float, capacity: float) -> None:
        self.kp, self.ti, self.capacity = kp, ti, capacity
        self.integral = 0.0  # K s

    def reset(self) -> None:
        self.integral = 0.0

    def __call__(self, error: float, dt: float) -> float:
        i_max = self.capacity * self.ti / self.kp
        candidate = min(max(self.integral + error * dt, 0.0), i_max)
        out = self.kp * (error + candidate / self.ti)
        if not ((out > self.capacity and error > 0) or (out < 0 and error < 0)):
            self.integral = candidate
        out = self.kp * (error + self.integral / self.ti)
        return min(max(out, 0.0), self.capacity)


class RuleBasedController:
    """``rbc-paper`` (``mode='paper'``) or ``rbc-setback`` (``mode='setback'``) for one zone.

    :meth:`step` takes the current time (tz-aware) and measured ``t_zone`` [degC] and returns
    ``u`` (m,) in [0, 1] in the order of ``setup.actuators``.
    """

    def __init__(self, setup: ControllerSetup, config: RBCConfig | None = None, *,
                 mode: str = "paper") -> None:
        if mode not in RBC_MODES:
            raise ValidationError(f"mode: expected one of {list(RBC_MODES)}, got {mode!r}")
        self.setup = setup
        self.config = config or RBCConfig()
        self.mode = mode
        kinds = [a.kind for a in setup.actuators]
        self._cool = [i for i, k in enumerate(kinds) if k == "cooling_coil"]
        self._heat = [i for kind in self.config.heating_order for i, k in enumerate(kinds)
                      if k == kind]
        self._cap = np.array([a.efficiency * abs(a.q_max) for a in setup.actuators])  # W
        c = self.config
        #: occupied (heating, cooling) set-points [degC]
        self.occupied = occupied_setpoints(c, setup.comfort)
        cap_h = float(self._cap[self._heat].sum())
        cap_c = float(self._cap[self._cool].sum())
        #: the loops' gains (derived from the zone unless the config sets them)
        self.heating_gains = pi_gains(setup, c, capacity=cap_h, kp=c.kp_heating,
                                      ti=c.ti_heating)
        self.cooling_gains = pi_gains(setup, c, capacity=cap_c, kp=c.kp_cooling,
                                      ti=c.ti_cooling)
        g_h, g_c = self.heating_gains, self.cooling_gains
        self._heat_pi = _PI(g_h.kp, g_h.ti, cap_h)
        self._cool_pi = _PI(g_c.kp, g_c.ti, cap_c)
        self._was_on = False
        self.optimal_start = (mode == "setback") if c.optimal_start is None else c.optimal_start
        self._warmup = False  # latched from the start of a warm-up until occupancy
        #: (heating, cooling) set-points [degC] of the last step, None when it was off
        self.setpoints_in_force: tuple[float, float] | None = None
        c_z = setup.theta0.c_z  # J/K
        share = c.warmup_capacity_share
        self.warmup_rate = (c.warmup_rate if c.warmup_rate is not None else
                            share * 3600.0 * self._heat_pi.capacity / c_z)  # K/h
        self.cooldown_rate = (c.cooldown_rate if c.cooldown_rate is not None else
                              share * 3600.0 * self._cool_pi.capacity / c_z)  # K/h

    def reset(self) -> None:
        """Reset both PI loops (the optimal-start latch is kept)."""
        self._heat_pi.reset()
        self._cool_pi.reset()

    def state(self) -> dict[str, Any]:
        """Everything a restored controller needs to act exactly as this one: the PI loops'
        integrals, whether the loops were on, and the optimal-start latch."""
        return {"heat_integral": self._heat_pi.integral, "cool_integral": self._cool_pi.integral,
                "was_on": self._was_on, "warmup": self._warmup}

    def restore(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state` (on a controller built with the same setup and config)."""
        self._heat_pi.integral = float(state["heat_integral"])
        self._cool_pi.integral = float(state["cool_integral"])
        self._was_on = bool(state["was_on"])
        self._warmup = bool(state["warmup"])

    def warmup_lead(self, t_zone: float) -> float:
        """Optimal-start lead [s] for the measured ``t_zone`` [degC] (0 when disabled)."""
        if not self.optimal_start:
            return 0.0
        c = self.config
        sp_h, sp_c = self.occupied
        gap_h = max(sp_h - t_zone, 0.0) / max(self.warmup_rate, 1e-9)
        gap_c = max(t_zone - sp_c, 0.0) / max(self.cooldown_rate, 1e-9)
        return min(c.warmup_min_lead + 3600.0 * max(gap_h, gap_c), c.warmup_max_lead)

    def setpoints(self, time: datetime, t_zone: float | None = None) -> tuple[float, float] | None:
        """(heating, cooling) set-points [degC] at ``time``; None when the plant is off.

        With optimal start and the measured ``t_zone`` [degC], the occupied set-points apply
        from the warm-up's start on (and the warm-up latches until occupancy).
        """
        occ = is_occupied(self.setup.comfort, time, self.setup.timezone)
        c = self.config
        if occ:
            self._warmup = False
            return self.occupied
        if self.optimal_start and t_zone is not None:
            tz = self.setup.timezone
            horizon = timedelta(seconds=c.warmup_max_lead + self.setup.dt)
            if self._warmup and not is_occupied(self.setup.comfort, time + horizon, tz):
                self._warmup = False  # occupancy is no longer ahead (e.g. a clock jump)
            if not self._warmup:
                # the step ends at time + dt: the band must hold by then
                lead = self.warmup_lead(t_zone) + self.setup.dt
                self._warmup = is_occupied(self.setup.comfort,
                                           time + timedelta(seconds=lead), tz)
            if self._warmup:
                return self.occupied
        if self.mode == "setback":
            return c.setback_heating, c.setback_cooling
        return None

    def step(self, *, time: datetime, t_zone: float) -> np.ndarray:
        """Commands u (m,) for the step starting at ``time`` from the measured ``t_zone``."""
        if not math.isfinite(t_zone):
            raise ValidationError(f"t_zone: expected a finite temperature in degC, got "
                                  f"{t_zone!r}")
        u = np.zeros(len(self.setup.actuators))
        sp = self.setpoints(time, t_zone)
        self.setpoints_in_force = sp
        if sp is None:
            if self._was_on:
                self.reset()
            self._was_on = False
            return u
        self._was_on = True
        dt = self.setup.dt
        e_heat, e_cool = sp[0] - t_zone, t_zone - sp[1]
        heat = self._heat_pi(e_heat, dt) if self._heat else 0.0
        cool = self._cool_pi(e_cool, dt) if self._cool else 0.0
        # the interlock (module docstring): never heat and cool in the same step
        if heat > 0.0 and cool > 0.0:
            if e_heat >= e_cool:
                cool = 0.0
            else:
                heat = 0.0
        if heat > 0.0:
            self._cool_pi.reset()
        elif cool > 0.0:
            self._heat_pi.reset()
        for i in self._heat:  # fill heating capacities in order
            share = min(heat, self._cap[i])
            u[i] = share / self._cap[i]
            heat -= share
        for i in self._cool:
            share = min(cool, self._cap[i])
            u[i] = share / self._cap[i]
            cool -= share
        return u
