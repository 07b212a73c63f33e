"""Reference multi-node RC plant: a higher-order numpy model built from the building definition.

Model (all parameters from the :class:`~semantic_mpc.buildings.BuildingDefinition`):

- One air node: capacity ``rho c_p V`` with the air density at the site's elevation.
- Each opaque surface (walls, roof, floor) as ``nodes_per_surface`` (2 or 3) capacitance nodes:
  the construction (layers outside -> inside) is cut into slices of equal heat capacity
  ``sum d rho c``; each node sits at its slice's capacity centroid, and the resistances between
  nodes follow from the layers (massless layers add resistance only). The inner node couples
  to the air through the interior combined film; the outer node to the ambient through the
  exterior combined film, or directly to the ground temperature for ground-coupled floors.
- Windows: conductance ``U A`` between ambient and air (no mass); infiltration
  ``rho c_p V n / 3600``.
- Solar: pvlib solar position and Perez transposition on every surface's azimuth/tilt.
  Opaque surfaces absorb ``alpha_sol`` of their plane-of-array irradiance on the outer node;
  windows transmit ``g`` times the plane irradiance (beam and diffuse corrected for the angle of
  incidence with a two-pane Fresnel model), ``solar_to_air`` of it to the air and the rest to
  the floor's inner node. Long-wave exchange with the sky from the EPW horizontal infrared
  irradiance on the outer nodes (``eps F_sky (IR - sigma T_amb^4)``).
- Internal gains: the radiative fraction spread over the inner nodes by area, the rest to the
  air; HVAC heat to the air (convective).

Discretisation: exact (zero-order hold of the inputs over each step, matrix exponential),
unconditionally stable. The discrete model is public (:meth:`ReferenceRCPlant.linear_model`,
:meth:`ReferenceRCPlant.disturbance_increments`, :attr:`ReferenceRCPlant.state`): the
``mpc-oracle`` controller plans with it, so its result is the bound no model can beat. Warm-up: the first day is repeated free-floating (default gains)
``warmup_days`` times before ``start``, as EnergyPlus does.

Time: EPW hour ``h`` (pvlib labels it by its start) holds irradiance integrated over the hour
(placed at its middle, label + 30 min) and the temperature at its end (label + 60 min); both are
interpolated linearly to each step's middle.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from semantic_mpc.buildings.definition import BuildingDefinition, Construction
from semantic_mpc.errors import PlantError, ValidationError
from semantic_mpc.plant.base import Measurement, Plant, check_period, check_weather

__all__ = ["INTERIOR_FILM", "EXTERIOR_FILM", "PlantLinearModel", "RCNetwork", "ReferenceRCPlant",
           "rc_network", "read_weather"]

log = logging.getLogger(__name__)

#: Interior combined (convective + radiative) film coefficients [W/(m2 K)] by surface kind,
#: ASHRAE 140 (Section 7.2.1, "interior combined surface coefficients": vertical 8.29,
#: horizontal heat flow down (ceiling) 6.13, heat flow up (floor) 9.26). With the exterior
#: coefficient below they reproduce the standard's lightweight-wall U-value 0.514 W/(m2 K).
INTERIOR_FILM: dict[str, float] = {"wall": 8.29, "roof": 6.13, "floor": 9.26}
#: Exterior combined film coefficient [W/(m2 K)], ASHRAE 140 (29.3 for the "rough" surfaces).
EXTERIOR_FILM = 29.3
_CP_AIR = 1006.0  # J/(kg K)
_SIGMA = 5.670374419e-8  # W/(m2 K4)


def _air_density(elevation: float, t_c: float = 20.0) -> float:
    """Dry-air density [kg/m3] at ``elevation`` [m] (standard atmosphere) and ``t_c`` [°C]."""
    p = 101325.0 * (1.0 - 2.25577e-5 * elevation) ** 5.25588
    return p / (287.055 * (t_c + 273.15))


def _nodes(construction: Construction, n: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Cut a construction into ``n`` slices of equal heat capacity.

    Returns the slices' capacities [J/(m2 K)], the positions of their nodes (the capacity
    centroid of each slice) as thermal resistance from the outer surface [m2 K/W], and the
    total resistance [m2 K/W]. Massless layers add resistance only. A construction without
    mass falls back to slices of equal resistance with a negligible capacity.
    """
    r = np.array([la.resistance for la in construction.layers], dtype=float)
    c = np.array([la.areal_heat_capacity for la in construction.layers], dtype=float)
    total_r = float(r.sum())
    total_c = float(c.sum())
    if total_c <= 0.0:
        pos = (np.arange(n) + 0.5) * total_r / n
        return np.full(n, 1.0), pos, total_r
    # piecewise-linear map cumulative capacity -> resistance coordinate (massive layers only;
    # a massless layer is a jump of resistance at a constant cumulative capacity)
    cum_c = np.concatenate([[0.0], np.cumsum(c)])
    cum_r = np.concatenate([[0.0], np.cumsum(r)])

    def r_at(q: float) -> float:
        for j in range(len(c)):
            if c[j] > 0 and cum_c[j] <= q <= cum_c[j + 1]:
                return float(cum_r[j] + r[j] * (q - cum_c[j]) / c[j])
        return total_r

    caps = np.full(n, total_c / n)
    pos = np.array([r_at((i + 0.5) * total_c / n) for i in range(n)])
    return caps, pos, total_r


@dataclass(frozen=True, kw_only=True)
class RCNetwork:
    """A linear thermal network ``C dT/dt = K T + q`` (node 0 = zone air).

    ``k`` [W/K] is the conductance matrix among the nodes (boundary links on its diagonal),
    ``capacity`` [J/K] per node, and the boundary couplings: ``b_amb`` [W/K] per node to the
    ambient temperature, ``b_ground`` [W/K] per node to the ground temperature. Source
    distribution vectors (sum 1): ``e_int`` internal gains, ``e_win`` transmitted solar;
    ``a_sol`` [m2] absorbing area per (node, surface) for opaque solar, ``a_sky`` [m2] for sky
    long-wave, ``surfaces`` the names of the outdoor opaque surfaces (columns of a_sol/a_sky).
    """

    names: tuple[str, ...]
    capacity: np.ndarray
    k: np.ndarray
    b_amb: np.ndarray
    b_ground: np.ndarray
    e_int_conv: np.ndarray
    e_int_rad: np.ndarray
    e_win: np.ndarray
    a_sol: np.ndarray
    a_sky: np.ndarray
    surfaces: tuple[str, ...]


def rc_network(building: BuildingDefinition, *, nodes_per_surface: int = 3,
               solar_to_air: float = 0.1) -> RCNetwork:
    """Build the thermal network of ``building`` (see the module docstring)."""
    if nodes_per_surface not in (2, 3):
        raise ValidationError(f"nodes_per_surface: expected 2 or 3, got {nodes_per_surface!r}")
    if not 0.0 <= solar_to_air <= 1.0:
        raise ValidationError(f"solar_to_air: expected a fraction in [0, 1], got {solar_to_air!r}")
    b = building
    n_surf = len(b.surfaces)
    n = 1 + n_surf * nodes_per_surface
    names = ["air"]
    cap = np.zeros(n)
    k = np.zeros((n, n))
    b_amb = np.zeros(n)
    b_ground = np.zeros(n)
    outdoor = [s for s in b.surfaces if s.boundary == "outdoors"]
    a_sol = np.zeros((n, len(outdoor)))
    a_sky = np.zeros((n, len(outdoor)))
    e_rad = np.zeros(n)
    e_win = np.zeros(n)
    rho = _air_density(b.site.elevation)
    cap[0] = rho * _CP_AIR * b.volume

    def link(i: int, j: int, g: float) -> None:
        k[i, j] += g
        k[j, i] += g
        k[i, i] -= g
        k[j, j] -= g

    inner_nodes: list[tuple[int, float]] = []
    floor_inner: int | None = None
    for si, s in enumerate(b.surfaces):
        if s.kind not in INTERIOR_FILM:
            raise ValidationError(f"surface {s.name!r}: kind must be one of "
                                  f"{sorted(INTERIOR_FILM)}, got {s.kind!r}")
        area = b.net_area(s)
        caps, pos, r_total = _nodes(s.construction, nodes_per_surface)
        if r_total <= 0:
            raise ValidationError(f"surface {s.name!r}: construction has no thermal resistance")
        first = 1 + si * nodes_per_surface
        idx = list(range(first, first + nodes_per_surface))
        names += [f"{s.name} {j + 1}" for j in range(nodes_per_surface)]
        cap[idx] = caps * area
        for j, (a, c) in enumerate(zip(idx[:-1], idx[1:], strict=True)):
            link(a, c, area / max(pos[j + 1] - pos[j], 1e-6))
        # inner node -> air through the rest of the construction and the interior film
        link(idx[-1], 0, area / (r_total - pos[-1] + 1.0 / INTERIOR_FILM[s.kind]))
        inner_nodes.append((idx[-1], area))
        if s.kind == "floor":
            floor_inner = idx[-1]
        if s.boundary == "ground":
            g = area / max(pos[0], 1e-6)
            k[idx[0], idx[0]] -= g
            b_ground[idx[0]] += g
        elif s.boundary == "outdoors":
            r_out = 1.0 / EXTERIOR_FILM
            g = area / (pos[0] + r_out)
            k[idx[0], idx[0]] -= g
            b_amb[idx[0]] += g
            # share of the absorbed flux that reaches the outer node (the rest goes straight
            # back to the ambient through the exterior film)
            share = r_out / (r_out + pos[0])
            col = outdoor.index(s)
            a_sol[idx[0], col] = area * s.construction.solar_absorptance * share
            a_sky[idx[0], col] = area * s.construction.thermal_emissivity * share
        else:
            raise ValidationError(f"surface {s.name!r}: boundary must be outdoors or ground, "
                                  f"got {s.boundary!r}")
    # windows and infiltration: air <-> ambient
    ua_win = sum(w.u_value * w.area for w in b.windows)
    h_inf = rho * _CP_AIR * b.volume * b.infiltration_ach / 3600.0
    k[0, 0] -= ua_win + h_inf
    b_amb[0] += ua_win + h_inf
    total_inner = float(sum(a for _, a in inner_nodes))
    for i, area_i in inner_nodes:
        e_rad[i] = area_i / total_inner
    e_win[0] = solar_to_air
    if floor_inner is None:
        e_win[0] = 1.0
    else:
        e_win[floor_inner] = 1.0 - solar_to_air
    e_conv = np.zeros(n)
    e_conv[0] = 1.0
    return RCNetwork(names=tuple(names), capacity=cap, k=k, b_amb=b_amb, b_ground=b_ground,
                     e_int_conv=e_conv, e_int_rad=e_rad, e_win=e_win, a_sol=a_sol, a_sky=a_sky,
                     surfaces=tuple(s.name for s in outdoor))


def _discretise(net: RCNetwork, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation: ``T+ = phi T + gamma q`` with q [W] per node."""
    from scipy.linalg import expm

    n = len(net.capacity)
    cinv = np.diag(1.0 / net.capacity)
    aug = np.zeros((2 * n, 2 * n))
    aug[:n, :n] = cinv @ net.k
    aug[:n, n:] = cinv
    e = expm(aug * dt)
    return e[:n, :n], e[:n, n:]


def read_weather(path: Path, *, start: pd.Timestamp, end: pd.Timestamp) -> tuple[pd.DataFrame,
                                                                                    dict]:
    """Hourly EPW data (pvlib) covering ``[start - 1 day, end + 1 day]`` as tz-aware UTC.

    The typical year is repeated for each calendar year needed (local standard time).
    """
    from pvlib.iotools import read_epw

    frames = []
    meta: dict = {}
    try:
        for year in range(start.year - 1, end.year + 2):
            df, meta = read_epw(str(path), coerce_year=year)
            frames.append(df)
    except Exception as exc:  # noqa: BLE001 - pvlib raises many types
        raise ValidationError(f"weather: cannot read {path} with pvlib: {exc}") from exc
    df = pd.concat(frames)
    df.index = df.index.tz_convert("UTC")
    df = df[~df.index.duplicated()].sort_index()
    return df, meta


def _interp(times: pd.DatetimeIndex, src_times: pd.DatetimeIndex, values: np.ndarray) -> np.ndarray:
    x = times.asi8.astype(np.float64)
    xp = src_times.asi8.astype(np.float64)
    return np.interp(x, xp, values)


def _solar_inputs(building: BuildingDefinition, net: RCNetwork, weather: pd.DataFrame,
                  meta: dict, mids: pd.DatetimeIndex) -> dict[str, np.ndarray]:
    """Per-step weather and solar inputs at the step midpoints ``mids`` (UTC)."""
    import pvlib

    site = building.site
    rad_t = weather.index + pd.Timedelta(minutes=30)
    tmp_t = weather.index + pd.Timedelta(minutes=60)
    pos = pvlib.solarposition.get_solarposition(rad_t, site.latitude, site.longitude,
                                                altitude=site.elevation)
    zen = pos["apparent_zenith"].to_numpy()
    azi = pos["azimuth"].to_numpy()
    dni = weather["dni"].to_numpy(dtype=float)
    dhi = weather["dhi"].to_numpy(dtype=float)
    ghi = weather["ghi"].to_numpy(dtype=float)
    dni_extra = pvlib.irradiance.get_extra_radiation(rad_t).to_numpy()
    airmass = pvlib.atmosphere.get_relative_airmass(zen)
    albedo = building.ground_reflectance

    def poa(tilt: float, azimuth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        irr = pvlib.irradiance.get_total_irradiance(
            tilt, azimuth, zen, azi, dni, ghi, dhi, dni_extra=dni_extra, airmass=airmass,
            albedo=albedo, model="perez")
        aoi = pvlib.irradiance.aoi(tilt, azimuth, zen, azi)
        return (np.nan_to_num(np.asarray(irr["poa_global"], dtype=float)),
                np.nan_to_num(np.asarray(irr["poa_direct"], dtype=float)),
                np.asarray(aoi, dtype=float))

    out: dict[str, np.ndarray] = {
        "t_amb": _interp(mids, tmp_t, weather["temp_air"].to_numpy(dtype=float)),
        "ghi": _interp(mids, rad_t, ghi),
    }
    ir = weather["ghi_infrared"].to_numpy(dtype=float) if "ghi_infrared" in weather else None
    q_sol = np.zeros((len(mids), len(net.capacity)))
    for col, name in enumerate(net.surfaces):
        s = building.surface(name)
        g, _, _ = poa(s.tilt, s.azimuth)
        q_sol += np.outer(_interp(mids, rad_t, g), net.a_sol[:, col])
        if ir is not None:
            f_sky = (1.0 + math.cos(math.radians(s.tilt))) / 2.0
            t_k = weather["temp_air"].to_numpy(dtype=float) + 273.15
            lw = f_sky * (ir - _SIGMA * t_k**4)
            lw = np.where(np.isfinite(lw) & (ir < 9999), lw, 0.0)
            q_sol += np.outer(_interp(mids, rad_t, lw), net.a_sky[:, col])
    trans = np.zeros(len(mids))
    for w in building.windows:
        host = building.surface(w.wall)
        g_tot, g_dir, aoi = poa(host.tilt, host.azimuth)
        iam_b = np.asarray(pvlib.iam.physical(aoi, n=1.526, K=4.0, L=0.002), dtype=float) ** 2
        diff = pvlib.iam.marion_diffuse("physical", host.tilt, n=1.526, K=4.0, L=0.002)
        iam_d = float(diff["sky"]) ** 2
        tr = w.g_value * w.area * (g_dir * np.nan_to_num(iam_b) + (g_tot - g_dir) * iam_d)
        trans += _interp(mids, rad_t, tr)
    q_sol += np.outer(trans, net.e_win)
    out["q_sol"] = q_sol
    out["q_sol_trans"] = trans
    return out


@dataclass(frozen=True, kw_only=True)
class PlantLinearModel:
    """The plant's own discrete model at its step: ``x[i+1] = a x[i] + b q[i] + w[i]``,
    ``y = c x``.

    ``a`` (nx, nx) [-]; ``b`` (nx, m) [K/W] the state increment per W delivered by actuator j
    (every actuator delivers convective heat to the air node: each column is the same);
    ``c`` (1, nx) picks the zone air; ``names`` the nodes. ``w`` comes from
    :meth:`ReferenceRCPlant.disturbance_increments`.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    names: tuple[str, ...]


class ReferenceRCPlant(Plant):
    """Multi-node RC plant of ``building`` driven by an EPW weather file (pvlib).

    Parameters
    ----------
    building : BuildingDefinition
    weather : path
        EPW file readable by ``pvlib.iotools.read_epw`` (35-field EPW).
    start, end : tz-aware timestamps
        Period ``[start, end)``; any time zone, converted to UTC.
    dt : float
        Step [s].
    nodes_per_surface : {2, 3}
    solar_to_air : float
        Fraction of the transmitted solar given directly to the air (rest to the floor).
    warmup_days : int
        Free-floating repetitions of the first day before ``start``.
    lookahead_steps : int or None
        Steps after ``end`` whose disturbances are computed too, so that
        :meth:`disturbance_increments` serves a prediction horizon up to the last step
        (default: one day).

    ``Measurement.extras``: ``q_sol_trans`` [W] solar transmitted through the windows,
    ``t_floor_inner`` [°C] the floor's inner node.
    """

    def __init__(self, building: BuildingDefinition, *, weather: Any, start: Any, end: Any,
                 dt: float = 300.0, nodes_per_surface: int = 3, solar_to_air: float = 0.1,
                 warmup_days: int = 10, lookahead_steps: int | None = None) -> None:
        super().__init__()
        if not isinstance(building, BuildingDefinition):
            raise ValidationError(
                f"building: expected a BuildingDefinition, got {type(building).__name__}")
        self.start, self.end, self.dt, self.n_steps = check_period(start=start, end=end, dt=dt)
        if isinstance(warmup_days, bool) or not isinstance(warmup_days, int) or warmup_days < 0:
            raise ValidationError(f"warmup_days: expected an integer >= 0, got {warmup_days!r}")
        self.weather = check_weather(weather)
        self.building = building
        self.network = rc_network(building, nodes_per_surface=nodes_per_surface,
                                  solar_to_air=solar_to_air)
        self._phi, self._gamma = _discretise(self.network, self.dt)
        data, meta = read_weather(self.weather, start=self.start, end=self.end)
        data = data.loc[self.start - pd.Timedelta(days=2):self.end + pd.Timedelta(days=2)]
        per_day = max(1, int(round(86400.0 / self.dt)))
        if lookahead_steps is None:
            lookahead_steps = per_day
        if (isinstance(lookahead_steps, bool) or not isinstance(lookahead_steps, int)
                or not 0 <= lookahead_steps <= per_day):
            raise ValidationError(f"lookahead_steps: expected an integer in [0, {per_day}] (one "
                                  f"day), got {lookahead_steps!r}")
        n_all = self.n_steps + lookahead_steps
        mids = self.start + pd.to_timedelta((np.arange(n_all) + 0.5) * self.dt, unit="s")
        day_mids = self.start + pd.to_timedelta((np.arange(per_day) + 0.5) * self.dt, unit="s")
        inputs = _solar_inputs(building, self.network, data, meta, mids.append(day_mids))
        net = self.network
        t_amb = inputs["t_amb"]
        bnd = (np.outer(t_amb, net.b_amb)
               + building.ground_temperature * net.b_ground[None, :])
        q_dist = bnd + inputs["q_sol"]  # W per node and step
        self._d = q_dist @ self._gamma.T  # temperature increment per step from disturbances
        self._t_amb = t_amb
        self._ghi = inputs["ghi"]
        self._q_sol_trans = inputs["q_sol_trans"]
        self._n_main = self.n_steps
        self._n_known = n_all  # steps with known disturbances (the period + the look-ahead)
        self._per_day = per_day
        self._warmup_days = warmup_days
        frac = building.internal_gains_radiative_fraction
        self._g_hvac = self._gamma @ net.e_int_conv
        self._g_int = self._gamma @ (frac * net.e_int_rad + (1.0 - frac) * net.e_int_conv)
        self._q_int_default = float(building.internal_gains)
        self._x = np.zeros(len(net.capacity))
        self._floor_inner = next((i for i, nm in enumerate(net.names)
                                  if nm.startswith(tuple(s.name for s in building.surfaces
                                                         if s.kind == "floor"))
                                  and nm.endswith(str(nodes_per_surface))), 0)

    @property
    def state(self) -> np.ndarray:
        """Node temperatures [°C] (copy), node names in ``self.network.names``."""
        return self._x.copy()

    def linear_model(self, m: int = 1) -> PlantLinearModel:
        """The plant's discrete model with ``m`` actuators (:class:`PlantLinearModel`)."""
        if isinstance(m, bool) or not isinstance(m, int) or m < 1:
            raise ValidationError(f"m: expected a number of actuators >= 1, got {m!r}")
        n = len(self.network.capacity)
        c = np.zeros((1, n))
        c[0, 0] = 1.0
        return PlantLinearModel(a=self._phi.copy(), b=np.tile(self._g_hvac[:, None], (1, m)),
                                c=c, names=self.network.names)

    def disturbance_increments(self, k: int, n: int, *, q_int: Any = None) -> np.ndarray:
        """The increments ``w`` (n, nx) [K] of the plant's steps ``k .. k+n-1`` (k counted from
        :meth:`reset`): weather, ground and solar, plus the internal gains ``q_int`` [W] per
        step that the caller will apply (None: the plant's default gains, as :meth:`step`
        with ``q_int=None``). Exact: ``state`` after step k is ``a x + b q + w[0]``."""
        for name, v in (("k", k), ("n", n)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0:
                raise ValidationError(f"{name}: expected an integer >= 0, got {v!r}")
        if k + n > self._n_known:
            raise PlantError(f"ReferenceRCPlant: disturbances of steps {k}..{k + n - 1} "
                             f"requested, but only {self._n_known} are known ({self._n_main} "
                             f"of the period + {self._n_known - self._n_main} look-ahead)")
        if q_int is None:
            qi = np.full(n, self._q_int_default)
        else:
            qi = np.asarray(q_int, dtype=float).reshape(-1)
            if qi.shape != (n,) or not np.all(np.isfinite(qi)):
                raise ValidationError(f"q_int: expected {n} finite values [W], got shape "
                                      f"{qi.shape}")
        return self._d[k:k + n] + np.outer(qi, self._g_int)

    def _reset(self) -> Measurement:
        n0 = self._n_known
        x = np.full(len(self.network.capacity), float(np.mean(self._t_amb[n0:])) + 5.0)
        q0 = self._q_int_default
        for _ in range(self._warmup_days):
            for j in range(self._per_day):
                x = self._phi @ x + self._d[n0 + j] + self._g_int * q0
        self._x = x
        return self._measure(0, 0.0, q0, self.start)

    def _measure(self, k: int, q_hvac: float, q_int: float, when: pd.Timestamp) -> Measurement:
        i = min(k, self._n_main - 1)
        return Measurement(time=when, t_zone=float(self._x[0]), q_hvac=q_hvac,
                           t_amb=float(self._t_amb[i]), ghi=float(self._ghi[i]), q_int=q_int,
                           extras={"q_sol_trans": float(self._q_sol_trans[i]),
                                   "t_floor_inner": float(self._x[self._floor_inner])})

    def _step(self, q_hvac: float, q_int: float | None) -> Measurement:
        k = self._k
        assert k is not None
        qi = self._q_int_default if q_int is None else q_int
        self._x = self._phi @ self._x + self._d[k] + self._g_hvac * q_hvac + self._g_int * qi
        if not math.isfinite(float(self._x.sum())):
            raise PlantError(f"ReferenceRCPlant: non-finite state after step {k + 1}")
        return self._measure(k, q_hvac, qi, self._time_after(k + 1))
