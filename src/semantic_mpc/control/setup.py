"""``ControllerSetup``: the controller's own input type (plain, JSON-serialisable dataclasses).

``control/`` knows nothing of RDF: ``integration.setup.controller_setup`` builds this object
from the graph; tests and users may also build it by hand.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import Any

from semantic_mpc.choices import BACKOFF_MODES, SOLAR_INPUTS, ZONE_MODELS, check_choice
from semantic_mpc.errors import ValidationError

__all__ = [
    "ACTUATOR_KINDS",
    "Actuator",
    "ComfortSchedule",
    "ControllerSetup",
    "THETA2_NAMES",
    "Theta",
    "WindowAperture",
]

#: Order of the inputs u = [u_cc, u_hc, u_rc, u_rad] (a zone may have a subset, in this order).
ACTUATOR_KINDS: tuple[str, ...] = ("cooling_coil", "heating_coil", "reheat_coil", "radiator")

#: The two-state model's parameters (:mod:`semantic_mpc.control.rc2`), in this order: r_a
#: [K/W] air to ambient, r_am [K/W] air to mass, r_m [K/W] mass to ambient, c_a [J/K] air node,
#: c_m [J/K] mass node, alpha_a and alpha_m solar apertures of the air and the mass node [m2 in
#: 'ghi' mode, - in 'windows' mode].
THETA2_NAMES: tuple[str, ...] = ("r_a", "r_am", "r_m", "c_a", "c_m", "alpha_a", "alpha_m")


@dataclass(frozen=True, kw_only=True)
class Theta:
    """1R1C parameters: r_w [K/W], c_z [J/K], alpha [m2 in 'ghi' mode, - in 'windows' mode]."""

    r_w: float
    c_z: float
    alpha: float

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.r_w, self.c_z, self.alpha)

    @classmethod
    def from_sequence(cls, values: Any) -> Theta:
        r_w, c_z, alpha = (float(v) for v in values)
        return cls(r_w=r_w, c_z=c_z, alpha=alpha)


@dataclass(frozen=True, kw_only=True)
class Actuator:
    """One HVAC component serving the zone.

    ``q_max`` is the nominal *input* power [W] (negative for cooling); the delivered heat is
    ``efficiency * q_max * u`` and the purchased power ``|q_max| * u``.
    """

    kind: str
    q_max: float
    efficiency: float
    point: str | None = None  # actuator timeseries ID
    name: str | None = None  # graph node, for traceability


@dataclass(frozen=True, kw_only=True)
class ComfortSchedule:
    """Comfort bounds [degC] by occupancy, in local civil time of ``ControllerSetup.timezone``."""

    occupied_lower: float = 21.0
    occupied_upper: float = 27.0
    unoccupied_lower: float = 17.0
    unoccupied_upper: float = 32.0
    occupied_start_hour: float = 8.0
    occupied_end_hour: float = 18.0
    occupied_weekdays: tuple[int, ...] = (0, 1, 2, 3, 4)  # Monday = 0


@dataclass(frozen=True, kw_only=True)
class WindowAperture:
    """A window as the forecast service needs it for the 'windows' solar input."""

    name: str
    area: float  # m2
    g_value: float  # -
    azimuth: float  # deg, outward normal, clockwise from north
    tilt: float  # deg from horizontal


@dataclass(frozen=True, kw_only=True)
class ControllerSetup:
    """Everything the MPC, the SI and the forecasts need for one zone (SI units, seconds)."""

    zone: str
    theta0: Theta
    theta_lower: Theta
    theta_upper: Theta
    actuators: tuple[Actuator, ...]
    floor_area: float  # m2 (q_int is per m2)
    dt: float = 300.0
    prediction_horizon: float = 8 * 3600.0
    trigger_horizon: float = 24 * 3600.0
    identification_horizon: float = 7 * 24 * 3600.0
    trigger_threshold: float = 0.1  # K
    penalty_lower: float = 10.0  # EUR per K and step-hour of violation (see control.mpc)
    penalty_upper: float = 10.0
    comfort: ComfortSchedule = field(default_factory=ComfortSchedule)
    sensors: dict[str, str] = field(default_factory=dict)  # role -> timeseries ID
    timeseries_store: str | None = None
    forecasts: dict[str, str] = field(default_factory=dict)  # weather/price/occupancy -> source
    #: a time-of-use tariff stated in the graph, used when ``forecasts["price"] == "tariff"``:
    #: ``{"currency": "EUR", "timezone": "...", "periods": [{"start_hour": h, "end_hour": h,
    #: "weekdays": [0..6], "months": [1..12], "price": EUR/kWh}, ...], "default": EUR/kWh}``
    tariff: dict[str, Any] | None = None
    solar_input: str = "ghi"  # "ghi" or "windows"
    #: comfort back-off of the MPC (the graph's smpc:backOff*): "none", "fixed" (K per side) or
    #: "quantile" (of the recent one-step errors)
    back_off_mode: str = "none"
    back_off_lower: float = 0.0  # K
    back_off_upper: float = 0.0  # K
    back_off_quantile: float = 0.9
    #: move suppression [EUR per kW of change of an actuator's purchased power between steps]
    #: (the graph's smpc:movePenalty; 0 = off)
    move_penalty: float = 0.0
    windows: tuple[WindowAperture, ...] = ()
    #: angular transmittance of the glazing in 'windows' mode ("physical-double" or "none";
    #: see semantic_mpc.forecast.solar.window_disturbance)
    glazing_angular: str = "physical-double"
    timezone: str = "UTC"
    latitude: float | None = None
    longitude: float | None = None
    elevation: float | None = None
    #: the zone model of the MPC and the SI: "1r1c" (the paper's, from ``theta0`` and its
    #: bounds) or "2state" (zone air + thermal mass, from ``theta2_0`` and its bounds)
    model: str = "1r1c"
    #: two-state parameters in the order of :data:`THETA2_NAMES` (None: not derived)
    theta2_0: tuple[float, ...] | None = None
    theta2_lower: tuple[float, ...] | None = None
    theta2_upper: tuple[float, ...] | None = None
    #: share of the internal gains the two-state model gives the air node (the rest: the mass)
    q_int_air_fraction: float = 0.5
    breakdown: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.validate()

    # -- derived sizes ---------------------------------------------------------------------
    def steps(self, seconds: float) -> int:
        return int(round(seconds / self.dt))

    @property
    def n_c(self) -> int:
        return self.steps(self.prediction_horizon)

    @property
    def n_t(self) -> int:
        return self.steps(self.trigger_horizon)

    @property
    def n_s(self) -> int:
        return self.steps(self.identification_horizon)

    # -- checks ----------------------------------------------------------------------------
    def validate(self) -> None:
        """Raise :class:`ValidationError` naming the first field that is wrong."""

        def positive(name: str, value: float) -> None:
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValidationError(f"ControllerSetup.{name}: expected a positive finite "
                                      f"number, got {value!r}")

        for name in ("theta0", "theta_lower", "theta_upper"):
            th = getattr(self, name)
            for f in ("r_w", "c_z", "alpha"):
                v = getattr(th, f)
                if not (math.isfinite(v) and (v > 0 or (f == "alpha" and v >= 0))):
                    raise ValidationError(f"ControllerSetup.{name}.{f}: expected a positive "
                                          f"finite number, got {v!r}")
        for f in ("r_w", "c_z", "alpha"):
            lo, x0, hi = (getattr(t, f) for t in (self.theta_lower, self.theta0, self.theta_upper))
            if not lo <= x0 <= hi:
                raise ValidationError(f"ControllerSetup.theta0.{f}: {x0!r} is outside its bounds "
                                      f"[{lo!r}, {hi!r}]")
        if not self.actuators:
            raise ValidationError("ControllerSetup.actuators: empty; the zone needs at least one "
                                  "HVAC component")
        for i, a in enumerate(self.actuators):
            if a.kind not in ACTUATOR_KINDS:
                raise ValidationError(f"ControllerSetup.actuators[{i}].kind: {a.kind!r} is not one "
                                      f"of {list(ACTUATOR_KINDS)}")
            if not (math.isfinite(a.q_max) and a.q_max != 0):
                raise ValidationError(f"ControllerSetup.actuators[{i}].q_max: expected a non-zero "
                                      f"finite power in W, got {a.q_max!r}")
            if (a.kind == "cooling_coil") != (a.q_max < 0):
                raise ValidationError(f"ControllerSetup.actuators[{i}].q_max: {a.kind} needs a "
                                      f"{'negative' if a.kind == 'cooling_coil' else 'positive'} "
                                      f"power, got {a.q_max!r}")
            if not (math.isfinite(a.efficiency) and a.efficiency > 0):
                raise ValidationError(f"ControllerSetup.actuators[{i}].efficiency: expected a "
                                      f"positive number, got {a.efficiency!r}")
        positive("floor_area", self.floor_area)
        positive("dt", self.dt)
        for name in ("prediction_horizon", "trigger_horizon", "identification_horizon"):
            positive(name, getattr(self, name))
            if self.steps(getattr(self, name)) < 1:
                raise ValidationError(f"ControllerSetup.{name}: {getattr(self, name)!r} s is "
                                      f"shorter than one step of dt={self.dt!r} s")
        positive("trigger_threshold", self.trigger_threshold)
        for name in ("penalty_lower", "penalty_upper"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValidationError(f"ControllerSetup.{name}: expected a non-negative number, "
                                      f"got {v!r}")
        check_choice(self.solar_input, SOLAR_INPUTS, name="ControllerSetup.solar_input",
                     error=ValidationError)
        check_choice(self.back_off_mode, BACKOFF_MODES, name="ControllerSetup.back_off_mode",
                     error=ValidationError)
        for name in ("back_off_lower", "back_off_upper"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValidationError(f"ControllerSetup.{name}: expected a non-negative margin "
                                      f"in K, got {v!r}")
        if not (isinstance(self.move_penalty, int | float) and math.isfinite(self.move_penalty)
                and self.move_penalty >= 0):
            raise ValidationError(f"ControllerSetup.move_penalty: expected a non-negative "
                                  f"penalty in EUR/kW, got {self.move_penalty!r}")
        if not 0.0 < self.back_off_quantile <= 1.0:
            raise ValidationError(f"ControllerSetup.back_off_quantile: expected a value in (0, 1],"
                                  f" got {self.back_off_quantile!r}")
        if self.glazing_angular not in ("physical-double", "none"):
            raise ValidationError(f"ControllerSetup.glazing_angular: expected 'physical-double' "
                                  f"or 'none', got {self.glazing_angular!r}")
        self._validate_theta2()
        # a zone without windows (a hall, a bathroom inside the plan) has no solar gains in
        # 'windows' mode: its solar disturbance is zero and alpha has nothing to scale

    def _validate_theta2(self) -> None:
        check_choice(self.model, ZONE_MODELS, name="ControllerSetup.model", error=ValidationError)
        given = [n for n in ("theta2_0", "theta2_lower", "theta2_upper")
                 if getattr(self, n) is not None]
        if self.model == "2state" and not given:
            raise ValidationError("ControllerSetup.theta2_0: model '2state' needs theta2_0, "
                                  "theta2_lower and theta2_upper (7 values each: "
                                  f"{', '.join(THETA2_NAMES)})")
        if given and len(given) != 3:
            missing = sorted({"theta2_0", "theta2_lower", "theta2_upper"} - set(given))
            raise ValidationError(f"ControllerSetup.{missing[0]}: missing; theta2_0, "
                                  "theta2_lower and theta2_upper go together")
        if given:
            vals: dict[str, tuple[float, ...]] = {}
            for n in ("theta2_0", "theta2_lower", "theta2_upper"):
                v = getattr(self, n)
                try:
                    t = tuple(float(x) for x in v)
                except (TypeError, ValueError):
                    raise ValidationError(f"ControllerSetup.{n}: expected {len(THETA2_NAMES)} "
                                          f"numbers ({', '.join(THETA2_NAMES)}), got "
                                          f"{v!r}") from None
                if len(t) != len(THETA2_NAMES):
                    raise ValidationError(f"ControllerSetup.{n}: expected {len(THETA2_NAMES)} "
                                          f"values ({', '.join(THETA2_NAMES)}), got {len(t)}")
                for name, x in zip(THETA2_NAMES, t, strict=True):
                    if not (math.isfinite(x) and x > 0):
                        raise ValidationError(f"ControllerSetup.{n}.{name}: expected a positive "
                                              f"finite number, got {x!r}")
                vals[n] = t
                object.__setattr__(self, n, t)
            for i, name in enumerate(THETA2_NAMES):
                lo, x0, hi = (vals[n][i] for n in ("theta2_lower", "theta2_0", "theta2_upper"))
                if not lo <= x0 <= hi:
                    raise ValidationError(f"ControllerSetup.theta2_0.{name}: {x0!r} is outside "
                                          f"its bounds [{lo!r}, {hi!r}]")
        f = self.q_int_air_fraction
        if not (isinstance(f, int | float) and math.isfinite(f) and 0.0 <= f <= 1.0):
            raise ValidationError(f"ControllerSetup.q_int_air_fraction: expected a share in "
                                  f"[0, 1], got {f!r}")

    # -- (de)serialisation -----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ControllerSetup:
        """The inverse of :meth:`to_dict` (e.g. from JSON); unknown or missing fields raise
        :class:`ValidationError` naming them (``ControllerSetup.actuators[1].q_max``)."""
        d = _fields_of(cls, data, "ControllerSetup")
        for k in ("theta0", "theta_lower", "theta_upper"):
            if isinstance(d.get(k), dict):
                d[k] = Theta(**_fields_of(Theta, d[k], f"ControllerSetup.{k}"))
        d["actuators"] = tuple(
            a if isinstance(a, Actuator)
            else Actuator(**_fields_of(Actuator, a, f"ControllerSetup.actuators[{i}]"))
            for i, a in enumerate(d.get("actuators", ())))
        if isinstance(d.get("comfort"), dict):
            c = _fields_of(ComfortSchedule, d["comfort"], "ControllerSetup.comfort")
            c["occupied_weekdays"] = tuple(c.get("occupied_weekdays", (0, 1, 2, 3, 4)))
            d["comfort"] = ComfortSchedule(**c)
        d["windows"] = tuple(
            w if isinstance(w, WindowAperture)
            else WindowAperture(**_fields_of(WindowAperture, w, f"ControllerSetup.windows[{i}]"))
            for i, w in enumerate(d.get("windows", ())))
        return cls(**d)


def _fields_of(cls: type, data: Any, name: str) -> dict[str, Any]:
    """``data`` as keyword arguments of the dataclass ``cls``; unknown or missing fields
    raise :class:`ValidationError` naming ``name.field``."""
    if not isinstance(data, dict):
        raise ValidationError(f"{name}: expected an object of fields, got "
                              f"{type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ValidationError(f"{name}: unknown field {unknown[0]!r}")
    missing = [n for n, f in known.items() if n not in data and f.default is MISSING
               and f.default_factory is MISSING]
    if missing:
        raise ValidationError(f"{name}: missing field {missing[0]!r}")
    return dict(data)
