"""The vehicle: limits, kinematics (eq. 9) and the travel-time law in a current.

The travel-time law (DESIGN.md) shared by every planner, reference and the
simulator: the vehicle keeps a constant water-referenced speed V and crabs so
that its ground track follows the path. For a piece of length ds with unit
tangent s in a current c::

    c_par  = c . s
    c_perp = |c - c_par s|
    g      = c_par + sqrt(V^2 - c_perp^2)        (ground speed along the path)

feasible only where ``c_perp < V`` and ``g > 0``; time = sum ds / g. An
infeasible piece is reported as a violation and timed at a crawl
(``ds / (MIN_GROUND_SPEED_FRACTION * V)``), never as a negative or NaN time.
In a time-varying field the current is taken at the time the vehicle reaches
the piece.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models import linalg

__all__ = [
    "VehicleLimits",
    "TravelTime",
    "ground_speed",
    "travel_time",
    "straight_uniform_time",
    "body_velocity",
    "MIN_GROUND_SPEED_FRACTION",
    "MIN_INFEASIBLE_EXCESS",
]

#: An infeasible piece is timed as if crossed at this fraction of V.
MIN_GROUND_SPEED_FRACTION = 0.05
#: An infeasible piece counts at least this excess (dimensionless) in ``TravelTime.infeasible_m``.
MIN_INFEASIBLE_EXCESS = 1e-3


@dataclass(frozen=True)
class VehicleLimits:
    """What the vehicle can do.

    speed : water-referenced cruise speed V, m/s (the paper: 2.5).
    max_yaw_rate : rad/s (10 deg/s).
    max_pitch : rad (20 deg), climb or dive angle of the track.
    depth_range : (min, max) operating depth band, m (positive down).
    speed_range : (v_min, v_max) m/s, the through-water speeds the planners may
        choose along a path (the speed is then a decision; ``speed`` is the
        cruise speed, inside the range); None: always ``speed``.
    energy : :class:`models.energy.EnergyModel` (hotel load, propulsion power,
        battery) or None: no energy is computed.
    """

    speed: float = 2.5
    max_yaw_rate: float = math.radians(10.0)
    max_pitch: float = math.radians(20.0)
    depth_range: tuple = (0.0, 100.0)
    speed_range: tuple | None = None
    energy: object = None

    def __post_init__(self):
        if not (self.speed > 0 and math.isfinite(self.speed)):
            raise ValueError("vehicle speed must be a positive number (m/s)")
        if not self.max_yaw_rate > 0 or not self.max_pitch > 0:
            raise ValueError("vehicle yaw-rate and pitch limits must be positive")
        if self.depth_range[0] > self.depth_range[1]:
            raise ValueError("vehicle depth band must have min <= max")
        if self.speed_range is not None:
            lo, hi = (float(v) for v in self.speed_range)
            if not (0 < lo <= self.speed <= hi and math.isfinite(hi)):
                raise ValueError("vehicle speed range must be 0 < v_min <= speed <= v_max (m/s)")
            object.__setattr__(self, "speed_range", (lo, hi))

    @property
    def decides_speed(self) -> bool:
        """The planners choose the through-water speed along a path (a speed range wider than a point)."""
        return self.speed_range is not None and self.speed_range[0] < self.speed_range[1]

    @property
    def speed_bounds(self) -> tuple[float, float]:
        """(v_min, v_max) m/s: the speed range, or (speed, speed)."""
        return self.speed_range if self.speed_range is not None else (self.speed, self.speed)

    @property
    def top_speed(self) -> float:
        """The fastest through-water speed the vehicle flies, m/s."""
        return self.speed_bounds[1]

    @property
    def cruise_power_w(self) -> float:
        """Power (W) at the cruise speed: the objective's reference (needs an energy model)."""
        return float(self.energy.power_w(self.speed))

    def describe(self) -> dict:
        d = {
            "speed": self.speed,
            "max_yaw_rate_deg_s": math.degrees(self.max_yaw_rate),
            "max_pitch_deg": math.degrees(self.max_pitch),
            "depth_range": list(self.depth_range),
        }
        if self.speed_range is not None:  # (a vehicle without them is recorded as before they existed)
            d["speed_range"] = list(self.speed_range)
        if self.energy is not None and self.energy.battery_wh is not None:
            d["energy"] = self.energy.describe()
        return d


def ground_speed(tangent: np.ndarray, current: np.ndarray, speed: float):
    """Ground speed along unit tangents in a current, and where it is feasible.

    tangent, current : (..., 3) arrays (unit, and m/s). speed : V in m/s (a
    number, or an array of the batch shape: a speed per piece).
    Returns ``(g, feasible, excess)``: g (m/s, the formula's value, may be
    <= 0 where infeasible), a bool mask, and a non-negative dimensionless
    infeasibility measure (``max(0, c_perp - V) / V + max(0, g_min - g) / V``,
    NaN current counts as 1).
    """
    c_par = np.einsum("...i,...i->...", current, tangent)
    perp = current - c_par[..., None] * tangent
    c_perp2 = np.einsum("...i,...i->...", perp, perp)
    V2 = speed * speed
    g = c_par + np.sqrt(np.maximum(V2 - c_perp2, 0.0))
    g_min = MIN_GROUND_SPEED_FRACTION * speed
    unknown = ~np.isfinite(g)
    feasible = (c_perp2 < V2) & (g > g_min) & ~unknown
    excess = (
        np.maximum(np.sqrt(np.maximum(c_perp2, 0.0)) - speed, 0.0) / speed
        + np.maximum(g_min - g, 0.0) / speed
    )
    excess = np.where(unknown, 1.0, np.nan_to_num(excess))
    g = np.where(unknown, 0.0, g)
    return g, feasible, excess


@dataclass
class TravelTime:
    """The travel-time law applied to polylines.

    Arrays have the batch shape B of the input (one entry per path) plus, for
    per-piece values, one axis of n - 1 pieces and for per-sample values one
    axis of n samples.

    time_s : (B) total travel time, s.
    arrival_s : (B, n) time at each sample, s (absolute: includes t0).
    piece_time_s : (B, n-1) s.
    ground_speed : (B, n-1) m/s (clipped to the crawl speed where infeasible).
    piece_length_m : (B, n-1) m.
    infeasible_m : (B) metres of path where the current cannot be beaten,
        weighted by how badly (the excess of :func:`ground_speed`).
    feasible : (B) bool, no infeasible piece.
    """

    time_s: np.ndarray
    arrival_s: np.ndarray
    piece_time_s: np.ndarray
    ground_speed: np.ndarray
    piece_length_m: np.ndarray
    infeasible_m: np.ndarray
    feasible: np.ndarray


def travel_time(
    points: np.ndarray,
    field,
    speed,
    t0=0.0,
    max_passes: int = 6,
    tol_s: float = 1e-2,
    backend: str = "compiled",
) -> TravelTime:
    """Travel time along polylines ``points`` (..., n, 3) m in a current field.

    The current of each piece is taken at its midpoint, at the time the
    vehicle is there. In a steady field that is one vectorised pass; in a
    time-varying field the arrival times are found by fixed-point passes
    (each fully vectorised over all paths and pieces) until no piece's time
    moves by ``tol_s`` or more, starting from the still-water times; each
    path stops on its own (a path's time never depends on the paths
    evaluated with it), at most ``max_passes``.
    ``t0`` (s) is the time at the first sample (scalar or per path).
    ``speed`` (m/s) is the through-water speed V: one number, or one per
    piece (broadcast to (..., n - 1): a speed profile; each piece is crabbed
    and crawled at its own V).
    ``backend``: ``"numpy"`` is the readable definition below; ``"compiled"``
    (default) computes the same numbers in compiled loops
    (:func:`models._compiled_physics.travel_time_arrays`; fields without a
    compiled form are asked for their ``velocity`` once per pass).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim < 2 or p.shape[-1] != 3 or p.shape[-2] < 2:
        raise ValueError(f"points must be (..., n>=2, 3), got {p.shape}")
    if backend == "compiled":
        return _travel_time_compiled(p, field, speed, t0, max_passes, tol_s)
    if backend != "numpy":
        raise ValueError(f"backend must be 'compiled' or 'numpy', got {backend!r}")
    d = np.diff(p, axis=-2)
    ds = np.sqrt(np.einsum("...i,...i->...", d, d))
    safe = np.where(ds > 0, ds, 1.0)
    tangent = d / safe[..., None]
    mid = 0.5 * (p[..., 1:, :] + p[..., :-1, :])
    t0 = np.asarray(t0, dtype=float)
    t0b = np.broadcast_to(t0, p.shape[:-2])
    if np.ndim(speed):  # a speed per piece
        speed = np.broadcast_to(np.asarray(speed, dtype=float), ds.shape)

    g_floor = MIN_GROUND_SPEED_FRACTION * speed

    def pieces(t_mid):
        c = field.velocity(mid, t_mid)
        g, ok, excess = ground_speed(tangent, c, speed)
        ok = ok | (ds == 0)
        g_eff = np.where(ok, np.maximum(g, g_floor), g_floor)
        return ds / g_eff, g_eff, ok, excess

    # first guess: still water; each path iterates until its own pieces settle (independent of the others)
    dt = ds / speed
    passes = 1 if field.steady else max_passes
    active = np.ones(p.shape[:-2], bool)
    for k in range(passes):
        start = _arrivals(t0b, dt)[..., :-1]
        new = pieces(start + 0.5 * dt)
        moved = np.max(np.abs(new[0] - dt), axis=-1, initial=0.0)  # (NaN stays NaN: not settled)
        if k == 0:  # every path is active
            dt, g_eff, ok, excess = new
        else:  # a settled path keeps its pieces
            keep = active[..., None]
            dt, g_eff, ok, excess = (np.where(keep, n, o) for n, o in zip(new, (dt, g_eff, ok, excess)))
        active = active & ~(moved < tol_s)
        if field.steady or not active.any():
            break
    arrival = _arrivals(t0b, dt)
    infeasible_m = np.where(ok, 0.0, ds * np.maximum(excess, MIN_INFEASIBLE_EXCESS)).sum(axis=-1)
    return TravelTime(
        time_s=arrival[..., -1] - t0b,
        arrival_s=arrival,
        piece_time_s=dt,
        ground_speed=g_eff,
        piece_length_m=ds,
        infeasible_m=infeasible_m,
        feasible=ok.all(axis=-1),
    )


def _arrivals(t0b: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """The times (s) at the samples of paths starting at ``t0b`` (...) whose pieces take ``dt`` (..., n - 1)."""
    return t0b[..., None] + np.concatenate([np.zeros(dt.shape[:-1] + (1,)), np.cumsum(dt, axis=-1)], axis=-1)


def _travel_time_compiled(p: np.ndarray, field, speed, t0, max_passes: int, tol_s: float) -> TravelTime:
    from models._compiled_physics import travel_time_arrays

    batch = p.shape[:-2]
    n = p.shape[-2]
    t0b = np.broadcast_to(np.asarray(t0, dtype=float), batch)
    if np.ndim(speed):  # a speed per piece
        speed = np.broadcast_to(np.asarray(speed, dtype=float), batch + (n - 1,)).reshape(-1, n - 1)
    arrival, dt, g, ok, ds, infeasible = travel_time_arrays(p.reshape(-1, n, 3), field, speed, t0b.reshape(-1),
                                                            max_passes, tol_s)
    arrival = arrival.reshape(batch + (n,))
    return TravelTime(
        time_s=arrival[..., -1] - t0b,
        arrival_s=arrival,
        piece_time_s=dt.reshape(batch + (n - 1,)),
        ground_speed=g.reshape(batch + (n - 1,)),
        piece_length_m=ds.reshape(batch + (n - 1,)),
        infeasible_m=infeasible.reshape(batch),
        feasible=ok.all(axis=-1).reshape(batch),
    )


def straight_uniform_time(displacement, current, speed: float) -> float:
    """Closed-form time (s) of a straight leg in a uniform current.

    ``t = (-d.w + sqrt((d.w)^2 + lam |d|^2)) / lam`` with ``lam = V^2 - |w|^2``
    (requires |w| < V); inf when the leg cannot be flown.
    """
    d = np.asarray(displacement, float)
    w = np.asarray(current, float)
    lam = speed * speed - float(linalg.dot(w, w))
    dw = float(linalg.dot(d, w))
    dd = float(linalg.dot(d, d))
    if lam <= 0:
        return math.inf
    return (-dw + math.sqrt(dw * dw + lam * dd)) / lam


def body_velocity(yaw, pitch, surge, sway=0.0, heave=0.0):
    """Kinematics of the paper's eq. 9: earth-frame velocity (X', Y', Z') of
    body velocities (surge u, sway v, heave w in m/s) at yaw psi and pitch
    theta (rad), with zero roll. Vectorised; returns (..., 3)."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    xd = cy * cp * surge - sy * sway + cy * sp * heave
    yd = sy * cp * surge + cy * sway + sy * sp * heave
    zd = -sp * surge + cp * heave
    return np.stack(np.broadcast_arrays(xd, yd, zd), axis=-1)
