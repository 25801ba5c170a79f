"""The vehicle's energy: battery (Wh), hotel load (W), propulsion power as a
function of the through-water speed, and the planners' objective.

Power drawn at a through-water speed v (m/s)::

    P(v) = hotel + P_prop(v)                                   (W)

``P_prop`` is either the documented default law ``k v^3`` (drag power: ``k =
rho Cd A / (2 eta)`` from the drag coefficient Cd on the frontal area A (m^2),
sea water's density rho = 1025 kg/m^3 and the propulsive efficiency eta; or
``k`` given directly, W s^3/m^3), or a table of (speed, propulsion power)
points interpolated monotonically (scipy's ``PchipInterpolator``: shape
preserving, so an increasing table gives an increasing power). A flight's
energy is ``sum P(v_k) dt_k`` over its pieces (J; /3600 for Wh).

The **objective** of a path planner (:class:`Objective`) is the time, the
energy or a weighted sum, in seconds::

    cost_s = a T + b E / P_ref

with ``P_ref = P(V)`` the power at the cruise speed V, so that at the cruise
speed the energy objective equals the time (``"energy"`` is a = 0, b = 1).

Closed forms (tests hold the planners to them): in still water the energy per
metre at a constant speed is ``E/d = hotel / v + k v^2``, least at ``v* =
(hotel / (2k))^(1/3)``; along a uniform current c (positive: following) the
energy per metre ``(hotel + k v^3) / (v + c)`` is least where its derivative
vanishes (:func:`best_constant_speed` finds it for any model).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["WATER_DENSITY", "EnergyModel", "Objective", "TIME", "ENERGY", "drag_k", "still_water_best_speed",
           "best_constant_speed", "J_PER_WH"]

#: sea water, kg/m^3
WATER_DENSITY = 1025.0
#: joules in a watt-hour
J_PER_WH = 3600.0


def drag_k(drag_coefficient: float, frontal_area_m2: float, efficiency: float,
           density: float = WATER_DENSITY) -> float:
    """The propulsion constant k (W s^3/m^3) of ``P_prop = k v^3``: drag power
    ``rho Cd A v^3 / 2`` over the propulsive efficiency."""
    return 0.5 * density * drag_coefficient * frontal_area_m2 / efficiency


@dataclass(frozen=True)
class EnergyModel:
    """The vehicle's power draw and battery.

    hotel_w : the hotel load (sensors, computer), W, paid every second.
    propulsion_k : k of the default law ``P_prop = k v^3``, W s^3/m^3.
    table : ((speed m/s, propulsion power W), ...) points, or None for the law;
        increasing speeds, non-decreasing powers (interpolated monotonically).
    battery_wh : the battery's capacity, Wh; None: the mission's budget is time.
    """

    hotel_w: float = 40.0
    propulsion_k: float = field(default_factory=lambda: drag_k(0.2, 0.05, 0.4))
    table: tuple | None = None
    battery_wh: float | None = None

    def __post_init__(self):
        if not (self.hotel_w >= 0 and math.isfinite(self.hotel_w)):
            raise ValueError("hotel load must be a finite number of watts >= 0")
        if not (self.propulsion_k >= 0 and math.isfinite(self.propulsion_k)):
            raise ValueError("propulsion k must be a finite number >= 0 (W s^3/m^3)")
        if self.battery_wh is not None and not (self.battery_wh > 0 and math.isfinite(self.battery_wh)):
            raise ValueError("battery capacity must be a positive number of Wh")
        if self.table is not None:
            t = np.asarray(self.table, float)
            if t.ndim != 2 or t.shape[1] != 2 or len(t) < 2 or not np.isfinite(t).all():
                raise ValueError("a power table needs at least two [speed m/s, power W] points")
            if (np.diff(t[:, 0]) <= 0).any() or (t[:, 0] < 0).any():
                raise ValueError("a power table's speeds must increase (m/s, >= 0)")
            if (np.diff(t[:, 1]) < 0).any() or (t[:, 1] < 0).any():
                raise ValueError("a power table's powers must not decrease with speed (W, >= 0)")
            object.__setattr__(self, "table", tuple((float(a), float(b)) for a, b in t))

    # ------------------------------------------------------------------ power
    @property
    def _pchip(self):
        from scipy.interpolate import PchipInterpolator

        cached = self.__dict__.get("_pchip_cache")
        if cached is None:
            t = np.asarray(self.table, float)
            cached = PchipInterpolator(t[:, 0], t[:, 1], extrapolate=True)
            object.__setattr__(self, "_pchip_cache", cached)
        return cached

    @property
    def table_speeds(self) -> tuple[float, float] | None:
        """The speeds (m/s) the table covers, or None for the law."""
        return None if self.table is None else (self.table[0][0], self.table[-1][0])

    def propulsion_w(self, v):
        """Propulsion power (W) at through-water speeds v (m/s), any shape."""
        v = np.asarray(v, float)
        if self.table is None:
            return self.propulsion_k * v * v * v
        return np.maximum(self._pchip(v), 0.0)

    def power_w(self, v):
        """Total power (W): hotel plus propulsion at speeds v (m/s)."""
        return self.hotel_w + self.propulsion_w(v)

    def energy_j(self, speeds, dt_s):
        """Energy (J) of pieces flown at ``speeds`` (m/s) for ``dt_s`` (s), summed over the last axis."""
        return (self.power_w(speeds) * np.asarray(dt_s, float)).sum(axis=-1)

    def casadi_power(self, v):
        """P(v) (W) as a casadi expression of the speed v (the table's PCHIP
        pieces, extrapolated by its end pieces, or the law)."""
        if self.table is None:
            return self.hotel_w + self.propulsion_k * v ** 3
        import casadi as ca

        pp = self._pchip
        x, c = pp.x, pp.c  # c[:, i]: the cubic of interval i in (v - x[i])
        out = 0
        for i in range(len(x) - 1):
            d = v - x[i]
            poly = ((c[0, i] * d + c[1, i]) * d + c[2, i]) * d + c[3, i]
            lo = -math.inf if i == 0 else x[i]
            hi = math.inf if i == len(x) - 2 else x[i + 1]
            out = out + ca.if_else(ca.logic_and(v >= lo, v < hi), poly, 0)
        return self.hotel_w + ca.fmax(out, 0)

    def describe(self) -> dict:
        d = {"hotel_w": self.hotel_w, "battery_wh": self.battery_wh}
        if self.table is None:
            d["propulsion_k"] = self.propulsion_k
        else:
            d["power_table"] = [list(p) for p in self.table]
        return d


@dataclass(frozen=True)
class Objective:
    """What a path planner minimises, in seconds: ``time T + energy E / P_ref``
    weighted (see the module docstring). ``time`` and ``energy`` are the
    weights (>= 0, not both 0)."""

    time: float = 1.0
    energy: float = 0.0

    def __post_init__(self):
        for name in ("time", "energy"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"objective weight {name} must be a finite number >= 0")
        if self.time == 0 and self.energy == 0:
            raise ValueError("objective weights time and energy must not both be 0")

    @property
    def is_time(self) -> bool:
        """Time alone (today's objective: the cost is the travel time)."""
        return self.energy == 0 and self.time == 1

    @property
    def uses_energy(self) -> bool:
        return self.energy > 0

    def cost_s(self, time_s, energy_j, p_ref_w: float):
        """The objective (s) of times (s) and energies (J) with the reference power (W)."""
        if self.is_time:
            return time_s
        return self.time * np.asarray(time_s, float) + self.energy * np.asarray(energy_j, float) / p_ref_w

    def rate(self, power_w, p_ref_w: float):
        """The objective's cost per second of flight (dimensionless) at power ``power_w`` (W)."""
        return self.time + self.energy * np.asarray(power_w, float) / p_ref_w

    def describe(self):
        if self.is_time:
            return "time"
        if self.time == 0 and self.energy == 1:
            return "energy"
        return {"time": self.time, "energy": self.energy}


TIME = Objective()
ENERGY = Objective(time=0.0, energy=1.0)


def still_water_best_speed(hotel_w: float, k: float) -> float:
    """The constant speed (m/s) of least energy per metre in still water for
    ``P = hotel + k v^3``: ``v* = (hotel / (2k))^(1/3)``."""
    return (hotel_w / (2.0 * k)) ** (1.0 / 3.0)


def best_constant_speed(model: EnergyModel, objective: Objective, p_ref_w: float, v_range, along_m_s: float = 0.0,
                        across_m_s: float = 0.0) -> float:
    """The constant through-water speed (m/s) in ``v_range`` that minimises the
    objective per metre of a straight run in a uniform current with
    components ``along_m_s`` (positive: following) and ``across_m_s``:
    ``rate(P(v)) / g(v)``, ``g = c_along + sqrt(v^2 - c_across^2)`` (bounded
    1-D minimisation, to 1e-10 m/s)."""
    from scipy.optimize import minimize_scalar

    lo, hi = float(v_range[0]), float(v_range[1])
    lo = max(lo, abs(across_m_s) * (1.0 + 1e-9))

    def per_metre(v):
        g = along_m_s + math.sqrt(max(v * v - across_m_s * across_m_s, 0.0))
        return float(objective.rate(model.power_w(v), p_ref_w)) / g if g > 0 else math.inf

    if hi <= lo:
        return hi
    res = minimize_scalar(per_metre, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    return float(min((res.x, lo, hi), key=per_metre))
