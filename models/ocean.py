"""Ocean current fields behind one interface.

Every field answers ``velocity(points, t)`` for many points and times at once
(numpy, vectorised) and ``casadi_velocity(x, y, z, t)`` with casadi symbols for
the NLP planner. Points are ``(..., 3)`` arrays of local metres (x east, y north,
z depth positive down); ``t`` is seconds since the mission start, a scalar or an
array broadcastable to ``points.shape[:-1]``. Velocities are ``(..., 3)`` in m/s
(u east, v north, w down).

Fields
------
- :class:`UniformCurrent`: the same vector everywhere.
- :class:`ShearCurrent`: Zermelo's linear shear ``u = a * y``.
- :class:`TidalCurrent`: a uniform current that oscillates with a tide.
- :class:`LambVortexField`: Lamb-Oseen vortices of the paper's eq. 6 with the
  layered depth structure and the eq. 7 random-walk evolution in time.
- :class:`GriddedCurrent`: ``(time, depth, y, x)`` arrays, multilinear
  interpolation (what the NetCDF reader feeds).
- :class:`SumField`: the sum of fields (e.g. a tide plus eddies).
- :class:`FrozenField`: another field measured at one time, with an error
  (what a vehicle believes after a current update).

A ``NaN`` velocity means "unknown here" (a fill value in gridded data): the
travel-time law treats such a piece as infeasible, never as still water.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from models.limits import check_memory, memory_limit_bytes

__all__ = [
    "CurrentField",
    "UniformCurrent",
    "ShearCurrent",
    "LambVortexField",
    "GriddedCurrent",
    "SumField",
    "FrozenField",
    "LAMB_PEAK_FACTOR",
]

#: Peak speed of one Lamb-Oseen vortex is ``LAMB_PEAK_FACTOR * |G| / (2 pi l)``
#: (reached at r = 1.1209 l).
LAMB_PEAK_FACTOR = 0.6381726863389515


def evolution_bytes(n_vortices: int, n_steps: int) -> float:
    """Memory an evolving :class:`LambVortexField` of ``n_vortices`` keeps for
    ``n_steps`` random-walk steps (each step's snapshot and its rows in the
    time table and the kernel's copy of it), bytes."""
    return float(n_steps) * (450.0 + 160.0 * float(n_vortices))


class CurrentField:
    """Interface of a current field. Subclasses implement :meth:`velocity`."""

    #: True when the field does not change in time (travel time can be
    #: integrated in one vectorised pass).
    steady: bool = True

    @property
    def length_scale_m(self) -> float:
        """The shortest distance (m) over which the current changes
        appreciably; the shared path evaluation keeps its pieces below a
        quarter of it (inf: the same current everywhere)."""
        return math.inf

    def velocity(self, points, t=0.0) -> np.ndarray:  # pragma: no cover - interface
        """Current (u, v, w) in m/s at ``points`` (..., 3) m and times ``t`` s."""
        raise NotImplementedError

    def casadi_velocity(self, x, y, z, t, t_window=None):  # pragma: no cover
        """The same field as casadi expressions: returns a 3x1 ``vertcat(u, v, w)``.

        ``t_window=(t0, t1)`` bounds the times the expression must be right for
        (time-varying fields only blend the snapshots inside it).
        """
        raise NotImplementedError

    def describe(self) -> dict:
        """A small JSON-able description for records."""
        return {"kind": type(self).__name__}

    def max_speed(self, x_range, y_range, z_range=(0.0, 0.0), t_range=(0.0, 0.0), n=60) -> float:
        """Largest horizontal speed (m/s) on an n x n grid over the box and a few times."""
        xs = np.linspace(*x_range, n)
        ys = np.linspace(*y_range, n)
        X, Y = np.meshgrid(xs, ys)
        best = 0.0
        for z in np.unique(np.asarray(z_range, float)):
            for t in np.unique(np.linspace(*t_range, 3)):
                pts = np.stack([X, Y, np.full_like(X, z)], axis=-1)
                c = self.velocity(pts, t)
                best = max(best, float(np.nanmax(np.hypot(c[..., 0], c[..., 1]))))
        return best


def _as_points(points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.shape[-1] == 2:
        p = np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
    if p.shape[-1] != 3:
        raise ValueError(f"points must have a last axis of 2 or 3, got shape {p.shape}")
    return p


@dataclass(frozen=True)
class UniformCurrent(CurrentField):
    """The same current everywhere and always: (u, v, w) in m/s."""

    u: float = 0.0
    v: float = 0.0
    w: float = 0.0
    steady = True

    def velocity(self, points, t=0.0):
        p = _as_points(points)
        out = np.empty(p.shape)
        out[...] = (self.u, self.v, self.w)
        return out

    def casadi_velocity(self, x, y, z, t, t_window=None):
        import casadi as ca

        zero = 0 * x
        return ca.vertcat(zero + self.u, zero + self.v, zero + self.w)

    def describe(self):
        return {"kind": "uniform", "u": self.u, "v": self.v, "w": self.w}


@dataclass(frozen=True)
class ShearCurrent(CurrentField):
    """Zermelo's linear shear flow: ``u = a * y``, ``v = w = 0`` (a in 1/s)."""

    a: float = 5e-4
    steady = True

    def velocity(self, points, t=0.0):
        p = _as_points(points)
        out = np.zeros(p.shape)
        out[..., 0] = self.a * p[..., 1]
        return out

    def casadi_velocity(self, x, y, z, t, t_window=None):
        import casadi as ca

        zero = 0 * x
        return ca.vertcat(self.a * y, zero, zero)

    @property
    def length_scale_m(self) -> float:
        """Distance over which the shear changes the current by 0.5 m/s."""
        return 0.5 / abs(self.a) if self.a else math.inf

    def describe(self):
        return {"kind": "shear", "a": self.a}


@dataclass(frozen=True)
class TidalCurrent(CurrentField):
    """A tidal stream, the same everywhere: ``(u, v) + (amplitude_u,
    amplitude_v) sin(2 pi (t - phase_s) / period_s)`` m/s, w = 0."""

    u: float = 0.0
    v: float = 0.0
    amplitude_u: float = 0.5
    amplitude_v: float = 0.0
    period_s: float = 44714.0
    phase_s: float = 0.0

    @property
    def steady(self):  # type: ignore[override]
        return self.amplitude_u == 0 and self.amplitude_v == 0

    def _tide(self, t):
        return np.sin(2.0 * math.pi * (np.asarray(t, float) - self.phase_s) / self.period_s)

    def velocity(self, points, t=0.0):
        p = _as_points(points)
        s = np.broadcast_to(self._tide(t), p.shape[:-1])
        out = np.zeros(p.shape)
        out[..., 0] = self.u + self.amplitude_u * s
        out[..., 1] = self.v + self.amplitude_v * s
        return out

    def casadi_velocity(self, x, y, z, t, t_window=None):
        import casadi as ca

        s = ca.sin(2.0 * math.pi * (t - self.phase_s) / self.period_s) + 0 * x
        return ca.vertcat(self.u + self.amplitude_u * s, self.v + self.amplitude_v * s, 0 * x)

    def max_speed(self, x_range, y_range, z_range=(0.0, 0.0), t_range=(0.0, 0.0), n=60) -> float:
        """The largest speed over the tide (its peak, m/s: the same everywhere)."""
        return max(math.hypot(self.u + self.amplitude_u, self.v + self.amplitude_v),
                   math.hypot(self.u - self.amplitude_u, self.v - self.amplitude_v))

    def describe(self):
        return {"kind": "tidal", "u": self.u, "v": self.v, "amplitude_u": self.amplitude_u,
                "amplitude_v": self.amplitude_v, "period_s": self.period_s, "phase_s": self.phase_s}


@dataclass(frozen=True)
class SumField(CurrentField):
    """The sum of several fields."""

    fields: tuple = ()

    @property
    def steady(self):  # type: ignore[override]
        return all(f.steady for f in self.fields)

    @property
    def length_scale_m(self) -> float:
        return min((f.length_scale_m for f in self.fields), default=math.inf)

    def velocity(self, points, t=0.0):
        p = _as_points(points)
        out = np.zeros(p.shape)
        for f in self.fields:
            out = out + f.velocity(p, t)
        return out

    def casadi_velocity(self, x, y, z, t, t_window=None):
        total = 0
        for f in self.fields:
            total = total + f.casadi_velocity(x, y, z, t, t_window)
        return total

    def describe(self):
        return {"kind": "sum", "fields": [f.describe() for f in self.fields]}


# --------------------------------------------------------------------------- Lamb-Oseen


def lamb_oseen_velocity(x, y, cx, cy, strength, radius, gamma=0.0):
    """Velocity of Lamb-Oseen vortices (the paper's eq. 6), summed over vortices.

    ``x, y`` (m) are point coordinates of shape (P,); the vortex parameters
    ``cx, cy`` (centre, m), ``strength`` G (circulation, m^2/s, positive
    counter-clockwise) and ``radius`` l (core radius, m) have shape (n,)
    (shared by all points) or (n, P) (per point). With r the distance to the
    centre, the azimuthal speed is ``G / (2 pi r) (1 - exp(-r^2 / l^2))``;
    ``w = gamma * G / (2 pi l) * exp(-r^2 / (2 l^2))`` is the paper's Gaussian
    vertical profile with covariance l^2 I (its ``lambda_w = l I`` is not
    dimensionally consistent; this keeps w in m/s and the Gaussian width l).
    Returns u, v, w, each (P,). Loops over the few vortices, vectorised over
    the many points (faster than reducing a short last axis).
    """
    u = np.zeros(np.shape(x))
    v = np.zeros(np.shape(x))
    w = np.zeros(np.shape(x))
    n = np.shape(strength)[0]
    two_pi = 2.0 * math.pi
    for i in range(n):
        dx = x - cx[i]
        dy = y - cy[i]
        r2 = dx * dx + dy * dy
        q = r2 / (radius[i] * radius[i])
        # (1 - exp(-r^2/l^2)) / r^2, zero (not 0/0) at the centre where u = v = 0
        k = (strength[i] / two_pi) * (-np.expm1(-q)) / np.maximum(r2, 1e-300)
        u -= k * dy
        v += k * dx
        if gamma:
            w += (gamma / two_pi) * strength[i] / radius[i] * np.exp(-0.5 * q)
    return u, v, w


def _lamb_casadi(x, y, cx, cy, strength, radius, gamma):
    import casadi as ca

    u = 0
    v = 0
    w = 0
    for i in range(len(cx)):
        dx = x - cx[i]
        dy = y - cy[i]
        l2 = radius[i] ** 2
        r2 = dx * dx + dy * dy + 1e-6
        k = strength[i] / (2.0 * math.pi) * (1.0 - ca.exp(-r2 / l2)) / r2
        u = u - k * dy
        v = v + k * dx
        if gamma:
            w = w + gamma * strength[i] / (2.0 * math.pi * radius[i]) * ca.exp(-0.5 * r2 / l2)
    zero = 0 * x
    return ca.vertcat(u + zero, v + zero, w + zero)


def _interp_rows(table: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Linear interpolation of the rows of ``table`` (R, K) at fractional
    column positions ``pos`` (P,), clamped: returns (R, P). Grouped by the
    few distinct columns (much faster than gathering per point)."""
    R, K = table.shape
    if K == 1:
        return np.repeat(table, pos.size, axis=1)
    s = np.clip(pos, 0.0, K - 1.0)
    i = np.minimum(np.floor(s).astype(int), K - 2)
    f = s - i
    out = np.empty((R, pos.size))
    for k in np.unique(i):  # the slopes of the used columns only: the table may be long
        m = np.nonzero(i == k)[0]
        out[:, m] = table[:, k, None] + (table[:, k + 1] - table[:, k])[:, None] * f[m]
    return out


@dataclass(frozen=True)
class LambVortexField(CurrentField):
    """Lamb-Oseen vortices (eq. 6), layered in depth, evolving in time (eq. 7).

    Parameters
    ----------
    centres : (n, 2) array, m — vortex centres (x, y) at t = 0 in the top layer.
    strengths : (n,) array, m^2/s — circulations G (positive: counter-clockwise).
    radii : (n,) array, m — core radii l.
    gamma : float — scale of the vertical component w (0: horizontal flow).
    depth_range : (z0, z1), m — the layers span this depth band.
    n_layers : int — number of 2-D layers; velocities blend linearly between them.
    depth_variation : float — how much the circulation pattern changes from one
        layer to the next: per layer the centres move by N(0, (dv * l)^2) per
        axis, radius and strength change by a factor 1 + N(0, (dv / 2)^2).
        0 gives the same 2-D field at every depth.
    evolve : bool — whether the field changes in time.
    update_rate : float, 1/h — the paper's current update rate U_R: the field
        takes a new random-walk step (eq. 7) every ``3600 / update_rate`` s and
        blends linearly between consecutive steps.
    centre_step_m, radius_step_m : float, m — standard deviations of the eq. 7
        random-walk steps of the centres (per axis) and the radii.
    strength_step : float — standard deviation of a strength step as a fraction
        of the vortex's initial |G|.
    peak_speed_cap : float, m/s — the random walk never makes one vortex's
        peak speed exceed this (random draws set it to their ``max_speed``,
        so an evolving field stays below the vehicle's speed as it was drawn).
    seed : int — seeds the layer structure and the time evolution.
    walk_seed, walk_from_step : a branch of the evolution: the random walk
        follows ``seed`` up to step ``walk_from_step`` and draws its later
        steps from ``walk_seed`` (None: no branch). See :meth:`continued`.

    With ``gamma = 0``, ``evolve = False`` and ``depth_variation = 0`` this is
    the same 2-D field at every depth and time (``steady`` is then True).
    """

    centres: np.ndarray
    strengths: np.ndarray
    radii: np.ndarray
    gamma: float = 0.0
    depth_range: tuple = (0.0, 100.0)
    n_layers: int = 5
    depth_variation: float = 0.0
    evolve: bool = False
    update_rate: float = 3.0
    centre_step_m: float = 100.0
    radius_step_m: float = 20.0
    strength_step: float = 0.05
    peak_speed_cap: float = math.inf
    seed: int = 0
    walk_seed: int | None = None
    walk_from_step: int = 0
    _snapshots: list = field(default_factory=list, repr=False, compare=False)
    _snapshots_table: list = field(default_factory=list, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "centres", np.atleast_2d(np.asarray(self.centres, float)).reshape(-1, 2))
        object.__setattr__(self, "strengths", np.asarray(self.strengths, float).reshape(-1))
        object.__setattr__(self, "radii", np.asarray(self.radii, float).reshape(-1))
        n = len(self.centres)
        if len(self.strengths) != n or len(self.radii) != n:
            raise ValueError("centres, strengths and radii must describe the same number of vortices")
        if np.any(self.radii <= 0):
            raise ValueError("vortex radii must be positive")

    # ------------------------------------------------------------------ structure
    @property
    def steady(self):  # type: ignore[override]
        return not self.evolve

    @property
    def layered(self) -> bool:
        """Whether the field changes with depth (several layers over a depth band of non-zero width)."""
        return self.depth_variation > 0 and self.n_layers > 1 and self.depth_range[1] > self.depth_range[0]

    @property
    def length_scale_m(self) -> float:
        """The smallest core radius (halved when the radii evolve in time or
        vary with depth)."""
        if len(self.radii) == 0:
            return math.inf
        r = float(np.min(self.radii))
        return 0.5 * r if (self.evolve or self.layered) else r

    @property
    def update_period_s(self) -> float:
        """Seconds between two random-walk steps of the field."""
        return 3600.0 / self.update_rate if self.update_rate > 0 else math.inf

    @cached_property
    def layer_depths(self) -> np.ndarray:
        if not self.layered:
            return np.array([float(self.depth_range[0])])
        return np.linspace(self.depth_range[0], self.depth_range[1], self.n_layers)

    @cached_property
    def _layer_offsets(self):
        """Per-layer (centre offset (L, n, 2), radius factor (L, n), strength factor (L, n))."""
        n = len(self.radii)
        L = len(self.layer_depths)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 1]))
        dc = np.zeros((L, n, 2))
        fr = np.ones((L, n))
        fs = np.ones((L, n))
        dv = self.depth_variation
        for j in range(1, L):
            dc[j] = dc[j - 1] + rng.normal(0.0, dv, (n, 2)) * self.radii[:, None]
            fr[j] = fr[j - 1] * np.clip(1.0 + rng.normal(0.0, dv / 2, n), 0.5, 1.5)
            fs[j] = fs[j - 1] * np.clip(1.0 + rng.normal(0.0, dv / 2, n), 0.5, 1.5)
        return dc, fr, fs

    def _snapshot(self, k: int):
        """Base (top-layer) parameters after k random-walk steps: (centres, strengths, radii)."""
        snaps = self._snapshots
        if not snaps:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, 2]))
            snaps.append((rng, (self.centres, self.strengths, self.radii)))
        while len(snaps) <= k:
            rng, (c, s, r) = snaps[-1]
            if self.walk_seed is not None and len(snaps) - 1 == self.walk_from_step:
                rng = np.random.default_rng(np.random.SeedSequence([self.walk_seed, 2]))  # the branch point
            n = len(r)
            c = c + rng.normal(0.0, self.centre_step_m, (n, 2))
            r = np.maximum(r + rng.normal(0.0, self.radius_step_m, n), 0.25 * self.radii)
            s = s + rng.normal(0.0, self.strength_step, n) * np.abs(self.strengths)
            # the walk may not make a vortex faster than the cap (its peak is 0.638 |G| / (2 pi l))
            g_max = self.peak_speed_cap * 2.0 * math.pi * r / LAMB_PEAK_FACTOR
            s = np.clip(s, -g_max, g_max)
            snaps.append((rng, (c, s, r)))
        return snaps[k][1]

    def time_table(self, kmax: int) -> np.ndarray:
        """(4, n, >= kmax + 1) rows cx, cy (m), strength (m^2/s), radius (m) of the
        random-walk steps 0..kmax (and possibly more: the table grows by doubling);
        read by the compiled kernels."""
        tab = self._snapshots_table
        if tab and tab[0].shape[2] > kmax:
            return tab[0]
        n = len(self.radii)
        check_memory("current.update_rate", f"{kmax + 1} random-walk steps of an evolving field of {n} vortices "
                     f"(one every {self.update_period_s:g} s)", evolution_bytes(n, kmax + 1),
                     "the field is evaluated too far in time for its update rate")
        fits = int(memory_limit_bytes() // evolution_bytes(n, 1))
        have = tab[0].shape[2] if tab else 0
        steps = max(kmax + 1, min(2 * max(have, 1), fits))  # grow by doubling, within the limit
        new = [self._snapshot(k) for k in range(have, steps)]
        T = np.stack([np.stack([c[:, 0], c[:, 1], g, r]) for c, g, r in new], axis=-1)
        if have:
            T = np.concatenate([tab[0], T], axis=-1)
        tab[:] = [T]
        return T

    @cached_property
    def _layer_table(self) -> np.ndarray:
        """(4, n, L) rows: centre offsets dx, dy (m), radius and strength factors."""
        dc, fr, fs = self._layer_offsets
        return np.stack([dc[..., 0], dc[..., 1], fr, fs]).transpose(0, 2, 1)

    def parameters(self, t, z) -> np.ndarray:
        """Vortex parameters where and when they apply, interpolated linearly
        in time between the random-walk steps and in depth between layers.

        t, z : arrays (P,) of times (s) and depths (m).
        Returns a (4, n, P) array: rows cx, cy (m), strength (m^2/s), radius (m).
        """
        t = np.asarray(t, float)
        z = np.asarray(z, float)
        P = max(t.size, z.size)
        n = len(self.radii)
        if self.evolve:
            s = np.maximum(t, 0.0) / self.update_period_s
            kmax = int(np.floor(s.max())) + 1 if s.size else 1
            T = self.time_table(kmax)
            prm = _interp_rows(T.reshape(4 * n, -1), s).reshape(4, n, P)
        else:
            base = np.stack([self.centres[:, 0], self.centres[:, 1], self.strengths, self.radii])
            prm = np.repeat(base[:, :, None], P, axis=2)
        if self.layered:
            zd = self.layer_depths
            Lt = self._layer_table
            off = _interp_rows(Lt.reshape(4 * n, -1), (z - zd[0]) / (zd[1] - zd[0])).reshape(4, n, P)
            prm[0] += off[0]
            prm[1] += off[1]
            prm[3] *= off[2]
            prm[2] *= off[3]
        return prm

    # ------------------------------------------------------------------ other realisations of the law
    def _copy(self, **changes) -> "LambVortexField":
        """A new field with ``changes`` and empty caches (dataclasses.replace
        would share this field's snapshot lists)."""
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init and not f.name.startswith("_")}
        kw.update(changes)
        return LambVortexField(**kw)

    def continued(self, t: float, walk_seed: int) -> "LambVortexField":
        """Another realisation of this field's evolution from time t (s): the
        same field (its layers, its random-walk steps) up to the last step at
        or before t, then eq. 7's random walk with the same step sizes, floors
        and cap drawn from ``walk_seed``. What a vehicle that knows the law,
        not the realisation, can imagine the field doing after it measured it
        at t. A steady field has no evolution: it is returned itself."""
        if not self.evolve:
            return self
        k = int(math.floor(max(float(t), 0.0) / self.update_period_s + 1e-9)) if self.update_rate > 0 else 0
        if self.walk_seed is not None and k > self.walk_from_step:
            raise ValueError("continued: a branch of a branch is not supported (continue the original field)")
        return self._copy(walk_seed=int(walk_seed), walk_from_step=k)

    def scaled(self, gain: float, within_cap: bool = False) -> "LambVortexField":
        """``gain`` times this field, exactly, at every point and time: the
        strengths, their random-walk steps and the peak-speed cap scale
        together (centres and radii walk as before). ``within_cap``: the
        scaled field still obeys this field's cap instead (each vortex's peak
        speed at most ``peak_speed_cap`` at every step, the first included),
        as any realisation of the law does: gain times the field where that
        stays below the cap, the cap where it would not."""
        g = float(gain)
        if not within_cap:
            return self._copy(strengths=self.strengths * g, peak_speed_cap=self.peak_speed_cap * abs(g))
        g_max = self.peak_speed_cap * 2.0 * math.pi * self.radii / LAMB_PEAK_FACTOR
        return self._copy(strengths=np.clip(self.strengths * g, -g_max, g_max))

    # ------------------------------------------------------------------ evaluation
    def velocity_reference(self, points, t=0.0):
        """The field by plain numpy (:meth:`parameters` and
        :func:`lamb_oseen_velocity`): the readable definition, which the
        compiled kernels are tested against (:meth:`velocity` is theirs: numpy's
        exp and expm1 round by the CPU's SIMD kernels, theirs do not)."""
        p = _as_points(points)
        shape = p.shape[:-1]
        x = p[..., 0].reshape(-1)
        y = p[..., 1].reshape(-1)
        if self.steady and not self.layered:
            c = self.centres
            u, v, w = lamb_oseen_velocity(x, y, c[:, 0], c[:, 1], self.strengths, self.radii, self.gamma)
        else:
            tt = np.broadcast_to(np.asarray(t, float), shape).reshape(-1)
            cx, cy, g, r = self.parameters(tt, p[..., 2].reshape(-1))
            u, v, w = lamb_oseen_velocity(x, y, cx, cy, g, r, self.gamma)
        return np.stack([u, v, w], axis=-1).reshape(shape + (3,))

    @cached_property
    def steady_table(self) -> np.ndarray:
        """(1, n, 4) the vortices at t = 0 (cx, cy m, strength m^2/s, radius m), as the kernels read them."""
        return np.ascontiguousarray(
            np.stack([self.centres[:, 0], self.centres[:, 1], self.strengths, self.radii], axis=-1)[None])

    @cached_property
    def kernel_layers(self):
        """The depth layers as the compiled kernels read them: (L, n, 4) per-layer
        offsets dx, dy (m), radius and strength factors; the first layer's depth
        and the layer spacing (m)."""
        if not self.layered:
            return np.ones((1, len(self.radii), 4)), 0.0, 1.0
        zd = self.layer_depths
        return np.ascontiguousarray(self._layer_table.transpose(2, 1, 0)), float(zd[0]), float(zd[1] - zd[0])

    def velocity(self, points, t=0.0):
        """The compiled kernels (:mod:`models._lamb_kernel`): the same bits on any CPU. A steady field
        without layers vortex by vortex (about numpy's speed with its SIMD maths, 4-7 times faster on a few
        points); else point by point (with layers 3-4 times numpy's; evolving without layers 3-11 times on
        up to a few hundred points, 0.8-0.9 times on thousands)."""
        from models._kernel_args import broadcast_array
        from models._lamb_kernel import lamb_field, lamb_steady

        p = _as_points(points)
        shape = p.shape[:-1]
        flat = np.ascontiguousarray(p.reshape(-1, 3))
        P = flat.shape[0]
        if self.steady and not self.layered:
            c = self.centres
            out = np.zeros((3, P))
            lamb_steady(flat[:, 0].copy(), flat[:, 1].copy(), c[:, 0].copy(), c[:, 1].copy(),
                        np.array(self.strengths, float), np.array(self.radii, float), float(self.gamma), *out)
            return np.ascontiguousarray(out.T).reshape(shape + (3,))
        tt = broadcast_array(t, shape).reshape(-1)  # writable: one kernel signature
        if self.evolve:
            kmax = int(np.floor(max(float(tt.max()) if P else 0.0, 0.0) / self.update_period_s)) + 1
            table = np.ascontiguousarray(self.time_table(kmax).transpose(2, 1, 0))
        else:
            table = self.steady_table
        layers, z0, dz = self.kernel_layers
        out = np.empty((P, 3))
        lamb_field(flat[:, 0].copy(), flat[:, 1].copy(), flat[:, 2].copy(), tt, table,
                   float(self.update_period_s if self.evolve else 1.0), layers, z0, dz, float(self.gamma), out)
        return out.reshape(shape + (3,))

    def casadi_velocity(self, x, y, z, t, t_window=None):
        """Symbolic field with the same parameter interpolation as
        :meth:`velocity` (hat functions in time and depth); only the
        random-walk steps inside ``t_window`` (s; default: the first update
        period) are included."""
        import casadi as ca

        def hat(s, centre):
            return ca.fmax(0, 1 - ca.fabs(s - centre))

        n = len(self.radii)
        if self.evolve:
            t0, t1 = t_window if t_window is not None else (0.0, self.update_period_s)
            k_lo = int(math.floor(max(t0, 0.0) / self.update_period_s))
            k_hi = int(math.floor(max(t1, 0.0) / self.update_period_s)) + 1
            s = ca.fmin(ca.fmax(ca.fmax(t, 0) / self.update_period_s, k_lo), k_hi)
            cx = [0] * n
            cy = [0] * n
            g = [0] * n
            r = [0] * n
            for k in range(k_lo, k_hi + 1):
                Ck, Gk, Rk = self._snapshot(k)
                wk = hat(s, k)
                for i in range(n):
                    cx[i] += wk * Ck[i, 0]
                    cy[i] += wk * Ck[i, 1]
                    g[i] += wk * Gk[i]
                    r[i] += wk * Rk[i]
        else:
            cx = list(self.centres[:, 0])
            cy = list(self.centres[:, 1])
            g = list(self.strengths)
            r = list(self.radii)
        if self.layered:
            zd = self.layer_depths
            sz = ca.fmin(ca.fmax((z - zd[0]) / (zd[1] - zd[0]), 0), len(zd) - 1)
            dc, fr, fs = self._layer_offsets
            for i in range(n):
                ox = oy = ofr = ofs = 0
                for j in range(len(zd)):
                    wj = hat(sz, j)
                    ox += wj * dc[j, i, 0]
                    oy += wj * dc[j, i, 1]
                    ofr += wj * fr[j, i]
                    ofs += wj * fs[j, i]
                cx[i] = cx[i] + ox
                cy[i] = cy[i] + oy
                r[i] = r[i] * ofr
                g[i] = g[i] * ofs
        return _lamb_casadi(x, y, cx, cy, g, r, self.gamma)

    def describe(self):
        return {
            "kind": "lamb",
            "vortices": [
                {"x": float(c[0]), "y": float(c[1]), "strength": float(g), "radius": float(r)}
                for c, g, r in zip(self.centres, self.strengths, self.radii)
            ],
            "gamma": self.gamma,
            "depth_variation": self.depth_variation,
            "evolve": self.evolve,
            "update_rate": self.update_rate,
            "seed": self.seed,
        }

    # ------------------------------------------------------------------ random draws
    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        x_range,
        y_range,
        n_vortices=(3, 6),
        radius_range=(200.0, 800.0),
        max_speed=1.5,
        **kwargs,
    ) -> "LambVortexField":
        """Draw 3 to 6 vortices uniformly over the box; each vortex's peak speed is
        drawn in [0.3, 1] x ``max_speed`` (m/s) and the whole field is scaled
        down so that its largest horizontal speed on the box stays below
        ``max_speed`` (keep it clearly below the vehicle's speed)."""
        lo, hi = n_vortices if np.ndim(n_vortices) else (n_vortices, n_vortices)
        n = int(rng.integers(lo, hi + 1))
        centres = np.column_stack([rng.uniform(*x_range, n), rng.uniform(*y_range, n)])
        radii = rng.uniform(*radius_range, n)
        peaks = rng.uniform(0.3, 1.0, n) * max_speed
        signs = rng.choice([-1.0, 1.0], n)
        strengths = signs * peaks * 2 * math.pi * radii / LAMB_PEAK_FACTOR
        kwargs.setdefault("peak_speed_cap", max_speed)
        field_ = cls(centres, strengths, radii, **kwargs)
        top = field_.max_speed(x_range, y_range, n=80)
        if top > max_speed:
            field_ = cls(centres, strengths * (max_speed / top), radii, **kwargs)
        return field_


# --------------------------------------------------------------------------- gridded


@dataclass(frozen=True)
class GriddedCurrent(CurrentField):
    """Currents on a regular (time, depth, y, x) grid, multilinear interpolation.

    ``t`` (s since mission start), ``z`` (m, positive down), ``y``, ``x`` (m,
    local frame) are increasing 1-D coordinate arrays (length 1 allowed: the
    field is then constant along that axis); ``u``, ``v`` and optionally ``w``
    are (nt, nz, ny, nx) arrays in m/s. NaN marks unknown water or land: a
    point gets NaN when a node with a positive interpolation weight is NaN
    (a point exactly on a node or level ignores the NaN nodes beside it).
    Outside the grid the nearest edge value holds. ``source`` names where the
    values came from; ``reading`` holds lines saying how a file reader built
    the field (``synchron field`` prints them).
    """

    t: np.ndarray
    z: np.ndarray
    y: np.ndarray
    x: np.ndarray
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray | None = None
    source: str = ""
    reading: tuple = ()

    def __post_init__(self):
        for name in ("t", "z", "y", "x"):
            a = np.atleast_1d(np.asarray(getattr(self, name), float))
            if a.ndim != 1 or (a.size > 1 and np.any(np.diff(a) <= 0)):
                raise ValueError(f"gridded current: coordinate {name} must be 1-D and increasing")
            object.__setattr__(self, name, a)
        shape = (self.t.size, self.z.size, self.y.size, self.x.size)
        for name in ("u", "v", "w"):
            a = getattr(self, name)
            if a is None:
                a = np.zeros(shape)
            a = np.asarray(a, float)
            if a.shape != shape:
                raise ValueError(f"gridded current: {name} has shape {a.shape}, expected {shape}")
            object.__setattr__(self, name, a)

    @property
    def steady(self):  # type: ignore[override]
        return self.t.size == 1

    @property
    def length_scale_m(self) -> float:
        """Four times the finest horizontal grid spacing: the field is linear
        between nodes, so pieces of one spacing follow it closely."""
        steps = [np.min(np.diff(g)) for g in (self.x, self.y) if g.size > 1]
        return 4.0 * float(min(steps)) if steps else math.inf

    @cached_property
    def velocity_stack(self) -> np.ndarray:
        """(nt, nz, ny, nx, 3) u, v, w (m/s) node by node, as the interpolation and the kernels read them."""
        return np.stack([self.u, self.v, self.w], axis=-1)  # (nt, nz, ny, nx, 3)

    @staticmethod
    def _locate(grid, q):
        """Lower index and fraction of q in grid (clamped), for linear interpolation."""
        if grid.size == 1:
            return np.zeros(q.shape, int), np.zeros(q.shape)
        q = np.clip(q, grid[0], grid[-1])
        i = np.clip(np.searchsorted(grid, q, side="right") - 1, 0, grid.size - 2)
        f = (q - grid[i]) / (grid[i + 1] - grid[i])
        return i, f

    def velocity(self, points, t=0.0):
        p = _as_points(points)
        shape = p.shape[:-1]
        flat = p.reshape(-1, 3)
        tt = np.broadcast_to(np.asarray(t, float), shape).reshape(-1)
        idx = [
            self._locate(self.t, tt),
            self._locate(self.z, flat[:, 2]),
            self._locate(self.y, flat[:, 1]),
            self._locate(self.x, flat[:, 0]),
        ]
        sizes = (self.t.size, self.z.size, self.y.size, self.x.size)
        data = self.velocity_stack
        out = np.zeros((flat.shape[0], 3))
        # sum over the 2^4 corners; axes of size 1 contribute a single corner. A corner of zero
        # weight is pointed at its partner node, so a NaN there (land below a level the point
        # lies exactly on) never enters as 0 * NaN
        corners = [[(np.where(f >= 1.0, i + 1, i), 1.0 - f), (np.where(f <= 0.0, i, i + 1), f)] if n > 1
                   else [(i, np.ones_like(f))] for (i, f), n in zip(idx, sizes)]
        for it, wt in corners[0]:
            for iz, wz in corners[1]:
                for iy, wy in corners[2]:
                    for ix, wx in corners[3]:
                        wgt = wt * wz * wy * wx
                        out += wgt[:, None] * data[it, iz, iy, ix]
        return out.reshape(shape + (3,))

    def casadi_velocity(self, x, y, z, t, t_window=None):
        """casadi linear interpolants over the same grid (NaN replaced by 0:
        the NLP must keep away from unknown cells through the terrain)."""
        import casadi as ca

        axes = [(self.x, x), (self.y, y), (self.z, z), (self.t, t)]
        keep = [(g, s) for g, s in axes if g.size > 1]
        comps = []
        for k, arr in enumerate((self.u, self.v, self.w)):
            data = np.nan_to_num(arr)  # (nt, nz, ny, nx)
            # casadi wants the first grid axis fastest: order x, y, z, t
            data_xyzt = np.transpose(data, (3, 2, 1, 0))
            squeeze = tuple(i for i, (g, _) in enumerate(axes) if g.size == 1)
            d = data_xyzt.squeeze(axis=squeeze) if squeeze else data_xyzt
            if not keep:
                comps.append(0 * x + float(d))
                continue
            f = ca.interpolant(f"c{k}", "linear", [g for g, _ in keep], d.ravel(order="F"))
            comps.append(f(ca.vertcat(*[s for _, s in keep])))
        return ca.vertcat(*comps)

    def describe(self):
        out = {
            "kind": "gridded",
            "source": self.source,
            "shape": [int(self.t.size), int(self.z.size), int(self.y.size), int(self.x.size)],
        }
        if self.reading:
            out["reading"] = list(self.reading)
        return out


@dataclass(frozen=True)
class FrozenField(CurrentField):
    """A snapshot of another field at time ``t_freeze`` (s), optionally
    observed with an error: ``scale * base(p, t_freeze) + bias``.

    This is what a vehicle believes after a current update: the map measured
    at that moment (with the sensor's error), held constant until the next
    update, since it cannot know how the field will evolve.
    scale : dimensionless gain error (1 = exact); bias : (u, v, w) m/s offset.
    """

    base: CurrentField
    t_freeze: float = 0.0
    scale: float = 1.0
    bias: tuple = (0.0, 0.0, 0.0)
    steady = True

    @property
    def length_scale_m(self) -> float:
        return self.base.length_scale_m

    def velocity(self, points, t=0.0):
        p = _as_points(points)
        return self.scale * self.base.velocity(p, self.t_freeze) + np.asarray(self.bias, float)

    def casadi_velocity(self, x, y, z, t, t_window=None):
        import casadi as ca

        c = self.base.casadi_velocity(x, y, z, self.t_freeze, (self.t_freeze, self.t_freeze))
        return self.scale * c + ca.DM(list(self.bias))

    def describe(self):
        return {"kind": "frozen", "t_freeze": self.t_freeze, "scale": self.scale, "bias": list(self.bias),
                "base": self.base.describe()}
