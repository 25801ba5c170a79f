"""Static uncertain and moving obstacles (the paper's eq. 4-5), queried at time t.

Each obstacle is a sphere: a centre (m), a nominal radius (m) and a radius
uncertainty sigma (m, one standard deviation). Static ones stay put; moving ones
drift with a current field while their uncertainty grows with the current's
speed, ``sigma(t) = sigma_0 + uncertainty_rate * integral |V_c| dt`` (eq. 5:
the uncertainty radiates out from the centre at a rate proportional to |V_c|).

The same class describes two views of the world:

- the *belief* a planner uses: nominal radii, drift predicted in the forecast
  current, growing sigma; a planner keeps ``radius + k * sigma`` clear
  (``inflated_radius``);
- the *truth* the simulator checks against (:meth:`Obstacles.realise`): radii
  drawn once around the nominal value (``N(radius, sigma)``), drift in the
  true current plus a Gaussian random walk of the position whose steps scale
  with the current's speed, sigma zero.

Moving obstacles float at their depth: they drift with the horizontal current,
and stay in water: given the ``land`` (a :class:`models.terrain.Terrain`), a
drift step that would bring a moving obstacle's centre closer to land than
its radius is reflected off the coast (its component towards the land
reversed), or, where the reflected step still would (a corner), slides along
the coast, or waits (:func:`step_in_water`). The truth and every belief drift
by the same rule.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from models import linalg
from models.limits import memory_limit_bytes

__all__ = ["Obstacles", "ObstacleState", "step_in_water"]


#: the drift of moving obstacles is integrated over at most this many steps
#: (about 7 days at the default 30 s, a few seconds of work): later times keep
#: the last predicted state
MAX_TRACK_STEPS = 20_000
#: A segment shorter (squared length, m^2) than this is judged as its first point.
_MIN_LENGTH2_M2 = 1e-12


@dataclass(frozen=True)
class ObstacleState:
    """Obstacles at given times: centres (..., K, 3) m, radius (..., K) m, sigma (..., K) m."""

    centres: np.ndarray
    radius: np.ndarray
    sigma: np.ndarray

    def inflated_radius(self, k_sigma: float) -> np.ndarray:
        return self.radius + k_sigma * self.sigma


@dataclass(frozen=True)
class Obstacles:
    """A set of K spherical obstacles.

    centres : (K, 3) m at time ``t_ref`` (s).
    radius : (K,) nominal radii, m.
    sigma : (K,) radius uncertainty at ``t_ref``, m.
    moving : (K,) bool, which ones drift with ``drift``.
    drift : CurrentField or None — the current that carries moving obstacles.
    uncertainty_rate : growth of sigma per metre drifted (dimensionless).
    noise_rate : the truth's random walk (eq. 5): per step of ``dt_s`` a moving
        obstacle's position gets a Gaussian kick of std ``noise_rate * |V_c|
        * dt_s`` per horizontal axis, i.e. proportional to the current (0 in a
        belief, whose ``uncertainty_rate`` growth of sigma covers it).
    dt_s : integration step of the drift, s.
    seed : seeds the random walk.
    velocity_offset : (K, 2) m/s added to the drift of the moving ones (a
        tracker's correction: the velocity it measured less the current it
        believes there); None: zero.
    land : the land moving obstacles keep out of (a Terrain with
        ``exact_signed_distance``; :func:`step_in_water`); None: no land.
    """

    centres: np.ndarray
    radius: np.ndarray
    sigma: np.ndarray
    moving: np.ndarray
    drift: object = None
    uncertainty_rate: float = 0.05
    noise_rate: float = 0.0
    dt_s: float = 30.0
    t_ref: float = 0.0
    seed: int = 0
    velocity_offset: object = None
    land: object = None
    _track: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        c = np.asarray(self.centres, float).reshape(-1, 3)
        K = len(c)
        object.__setattr__(self, "centres", c)
        for name in ("radius", "sigma"):
            a = np.broadcast_to(np.asarray(getattr(self, name), float), (K,)).copy()
            if np.any(a < 0) or not np.all(np.isfinite(a)):
                raise ValueError(f"obstacle {name} must be finite and non-negative")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "moving", np.broadcast_to(np.asarray(self.moving, bool), (K,)).copy())
        if self.moving.any() and self.drift is None:
            raise ValueError("moving obstacles need a drift current")
        off = np.zeros((K, 2)) if self.velocity_offset is None else np.asarray(self.velocity_offset, float)
        off = np.broadcast_to(off, (K, 2)).copy()
        if not np.all(np.isfinite(off)):
            raise ValueError("obstacle velocity_offset must be finite")
        object.__setattr__(self, "velocity_offset", off)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def empty(cls) -> "Obstacles":
        return cls(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, bool))

    @classmethod
    def random_along(
        cls,
        start,
        goal,
        n: int,
        rng: np.random.Generator,
        radius_range=(40.0, 120.0),
        sigma_fraction=0.1,
        moving_fraction=0.0,
        drift=None,
        spread=0.25,
        keep_clear_m=150.0,
    ) -> "Obstacles":
        """The paper's eq. 4: centres drawn normally around the segment start ->
        goal (uniform along it, normal across it with std ``spread`` x its
        length), kept ``keep_clear_m`` + radius away from both ends."""
        a = np.asarray(start, float)
        b = np.asarray(goal, float)
        L = math.dist(b, a)
        axis = (b - a) / max(L, 1e-9)
        normal = np.array([-axis[1], axis[0], 0.0])
        if linalg.norm(normal) < 1e-9:
            normal = np.array([1.0, 0.0, 0.0])
        normal /= linalg.norm(normal)
        centres, radii = [], []
        tries = 0
        while len(centres) < n and tries < 100 * max(n, 1):
            tries += 1
            r = rng.uniform(*radius_range)
            c = a + rng.uniform(0.15, 0.85) * (b - a) + rng.normal(0.0, spread * L) * normal
            c[2] = a[2] + rng.uniform(0, 1) * (b[2] - a[2])
            if min(math.dist(c, a), math.dist(c, b)) > r + keep_clear_m:
                centres.append(c)
                radii.append(r)
        radii = np.asarray(radii)
        moving = rng.uniform(size=len(radii)) < moving_fraction
        if drift is None:
            moving[:] = False
        return cls(np.asarray(centres).reshape(-1, 3), radii, sigma_fraction * radii, moving, drift=drift)

    def __len__(self):
        return len(self.radius)

    @property
    def any_moving(self) -> bool:
        return bool(self.moving.any())

    # ------------------------------------------------------------------ views
    def realise(self, drift=None, seed: int = 0, noise_rate: float | None = None) -> "Obstacles":
        """The truth behind this belief: radii drawn from N(radius, sigma)
        (clipped to at least half the nominal), sigma 0, drifting in ``drift``
        (default: this belief's current) with the eq. 5 random walk of std
        ``noise_rate * |V_c| * dt`` per step (default: the belief's
        ``uncertainty_rate``, so the belief's 1-sigma growth bounds it)."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
        r = np.maximum(self.radius + rng.normal(0.0, 1.0, len(self)) * self.sigma, 0.5 * self.radius)
        return Obstacles(
            self.centres, r, np.zeros(len(self)), self.moving,
            drift=drift if drift is not None else self.drift,
            uncertainty_rate=0.0,
            noise_rate=(self.uncertainty_rate if noise_rate is None else noise_rate) if self.any_moving else 0.0,
            dt_s=self.dt_s, t_ref=self.t_ref, seed=seed, land=self.land,
        )

    def observed(self, t: float, centres, sigma, drift=None, velocity_offset=None, radius=None) -> "Obstacles":
        """A new belief from a sonar observation at time t: measured centres
        (K, 3) m with measurement std ``sigma`` (m); ``radius`` (K,) m the
        measured radii (default: this belief's); ``velocity_offset`` (K, 2)
        m/s, the tracker's drift correction (default: this belief's)."""
        return Obstacles(
            centres, self.radius if radius is None else np.asarray(radius, float),
            np.broadcast_to(np.asarray(sigma, float), (len(self),)),
            self.moving, drift=drift if drift is not None else self.drift,
            uncertainty_rate=self.uncertainty_rate, noise_rate=0.0,
            dt_s=self.dt_s, t_ref=float(t), seed=self.seed,
            velocity_offset=self.velocity_offset if velocity_offset is None else velocity_offset, land=self.land,
        )

    def subset(self, keep) -> "Obstacles":
        """The obstacles selected by the boolean mask or indices ``keep`` (same
        drift, reference time and tracker corrections)."""
        k = np.asarray(keep)
        return Obstacles(
            self.centres[k], self.radius[k], self.sigma[k], self.moving[k], drift=self.drift,
            uncertainty_rate=self.uncertainty_rate, noise_rate=self.noise_rate, dt_s=self.dt_s,
            t_ref=self.t_ref, seed=self.seed, velocity_offset=self.velocity_offset[k], land=self.land,
        )

    # ------------------------------------------------------------------ queries
    def _trajectory(self, t_end: float):
        """Cached drift of all obstacles on the grid t_ref + k dt_s up to t_end:
        times (M,), centres (M, K, 3), sigma (M, K). At most
        :data:`MAX_TRACK_STEPS` steps (fewer if they would not fit in the
        memory limit of :mod:`models.limits`): later times keep the last state."""
        tr = self._track
        if "t" in tr and tr["t"][-1] >= t_end:  # (before the memory limit: this is the hot path)
            return tr["t"], tr["c"], tr["s"]
        K = len(self)
        cap = max(2, min(MAX_TRACK_STEPS, int(memory_limit_bytes() // (64 * max(K, 1)))))
        if "t" in tr and len(tr["t"]) >= cap:
            return tr["t"], tr["c"], tr["s"]
        steps = int(np.ceil(max(t_end - self.t_ref, 0.0) / self.dt_s)) + 1
        steps = min(max(steps, 2 * len(tr.get("t", [])), 2), cap)
        times = self.t_ref + self.dt_s * np.arange(steps)
        C = np.empty((steps, K, 3))
        S = np.empty((steps, K))
        C[0] = self.centres
        S[0] = self.sigma
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 4]))
        mv = self.moving
        land = self.land if self.land is not None and getattr(self.land, "has_land", False) else None
        # each moving obstacle's clearance to land where it is (m): a step keeps min(radius, it)
        clear = land.exact_signed_distance(C[0][mv, :2]) if land is not None and mv.any() else None
        for k in range(1, steps):
            C[k] = C[k - 1]
            S[k] = S[k - 1]
            if mv.any():
                # floating obstacles keep their depth: they drift with the horizontal current
                c = self.drift.velocity(C[k - 1][mv], times[k - 1])[:, :2] + self.velocity_offset[mv]
                speed = np.linalg.norm(c, axis=-1)
                C[k][mv, :2] = C[k - 1][mv, :2] + c * self.dt_s
                S[k][mv] = S[k - 1][mv] + self.uncertainty_rate * speed * self.dt_s
                if self.noise_rate > 0:
                    C[k][mv, :2] += rng.normal(0.0, 1.0, (int(mv.sum()), 2)) * (self.noise_rate * speed
                                                                               * self.dt_s)[:, None]
                if land is not None:
                    C[k][mv, :2], clear = step_in_water(land, C[k - 1][mv, :2], C[k][mv, :2], clear,
                                                        self.radius[mv])
        tr.update(t=times, c=C, s=S)
        return times, C, S

    def at(self, t, index=None) -> ObstacleState:
        """Obstacles at time(s) t (s): arrays with t's shape prepended to (K, ...);
        ``index`` selects some obstacles (K is then their number)."""
        t = np.asarray(t, float)
        sel = np.arange(len(self)) if index is None else np.asarray(index)
        K = len(sel)
        if not self.moving[sel].any() or K == 0:
            shape = t.shape
            return ObstacleState(
                np.broadcast_to(self.centres[sel], shape + (K, 3)),
                np.broadcast_to(self.radius[sel], shape + (K,)),
                np.broadcast_to(self.sigma[sel], shape + (K,)),
            )
        times, C, S = self._trajectory(float(np.max(t)) if t.size else self.t_ref)
        C = C[:, sel]
        S = S[:, sel]
        s = np.clip((t - self.t_ref) / self.dt_s, 0.0, len(times) - 1.0)
        i = np.minimum(np.floor(s).astype(int), len(times) - 2)
        f = (s - i)[..., None]
        centres = (1 - f)[..., None] * C[i] + f[..., None] * C[i + 1]
        sigma = (1 - f) * S[i] + f * S[i + 1]
        return ObstacleState(centres, np.broadcast_to(self.radius[sel], t.shape + (K,)), sigma)

    def clearance(self, points, t, k_sigma: float = 3.0) -> np.ndarray:
        """Signed clearance (m) of points (..., 3) at times t (...) from every
        obstacle's inflated sphere ``radius + k_sigma * sigma``: (..., K),
        negative inside."""
        p = np.asarray(points, float)
        K = len(self)
        if K == 0:
            return np.zeros(p.shape[:-1] + (0,))
        if self.any_moving:
            st = self.at(np.broadcast_to(np.asarray(t, float), p.shape[:-1]))
            d = np.linalg.norm(p[..., None, :] - st.centres, axis=-1)
            return d - st.inflated_radius(k_sigma)
        d = np.linalg.norm(p[..., None, :] - self.centres, axis=-1)
        return d - (self.radius + k_sigma * self.sigma)

    def segment_clearance(self, a, b, t, k_sigma: float = 3.0) -> np.ndarray:
        """Signed clearance (m) of straight pieces a -> b (..., 3) from every
        inflated sphere, using the closest point of each piece (so nothing
        slips between samples); moving obstacles are taken at times t (...),
        e.g. the pieces' mid times. Returns (..., K), negative when a piece
        cuts a sphere."""
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        K = len(self)
        if K == 0:
            return np.zeros(a.shape[:-1] + (0,))
        if self.any_moving:
            st = self.at(np.broadcast_to(np.asarray(t, float), a.shape[:-1]))
            centres, rad = st.centres, st.inflated_radius(k_sigma)
        else:
            centres, rad = self.centres, self.radius + k_sigma * self.sigma
        return _point_segment_distance(centres, a[..., None, :], b[..., None, :]) - rad

    def path_clearance(self, a, b, t_a, t_b, k_sigma: float = 3.0, reach: float = np.inf):
        """Signed clearance (m) of straight pieces a -> b (B, n, 3), flown from
        time t_a to t_b (B, n) s, from every obstacle's inflated sphere
        ``radius + k_sigma * sigma``, exact whatever the pieces' length:

        - static obstacles: the closest point of each piece;
        - moving obstacles: the vehicle moves linearly along a piece and an
          obstacle's centre linearly between two of its tabulated times
          (``dt_s``), so on every sub-interval between those times the
          relative motion is linear and its closest approach is the distance
          from the origin to a segment; the radius is taken at its largest
          (sigma grows) on the sub-interval.

        Pairs farther than ``reach`` (m) beyond an obstacle's surface get a
        lower bound of their clearance instead of the exact value (every value
        below ``reach`` is exact). Returns ``(piece_min (B, n), per_obstacle
        (B, K))``: the smallest clearance of each piece over the obstacles,
        and of each obstacle over the pieces (``inf`` without obstacles).
        """
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        B, n = a.shape[0], a.shape[1]
        K = len(self)
        piece_min = np.full((B, n), np.inf)
        per_obs = np.full((B, K), np.inf)
        if K == 0 or n == 0:
            return piece_min, per_obs
        t_a = np.broadcast_to(np.asarray(t_a, float), (B, n))
        t_b = np.broadcast_to(np.asarray(t_b, float), (B, n))
        half = 0.5 * np.linalg.norm(b - a, axis=-1)
        lo, hi = _bounding_box(a, b)
        if not self.moving.all():
            near, far, gap = self.static_near(lo, hi, k_sigma, reach)
            per_obs[:, far] = gap
            if near.size:
                c, R = self.centres[near], self.radius[near] + k_sigma * self.sigma[near]
                flat_a, flat_b = a.reshape(-1, 3), b.reshape(-1, 3)
                d2a = linalg.dot(flat_a[:, None, :] - c[None], flat_a[:, None, :] - c[None])
                d2b = linalg.dot(flat_b[:, None, :] - c[None], flat_b[:, None, :] - c[None])
                lower = (np.sqrt(np.maximum(np.minimum(d2a, d2b), 0.0)) - half.reshape(-1, 1) - R).reshape(B, n, -1)
                clr = lower.copy()
                idx = np.nonzero(lower < reach)
                if idx[0].size:
                    pa, pb, cc = a[idx[:-1]], b[idx[:-1]], c[idx[-1]]
                    clr[idx] = _point_segment_distance(cc, pa, pb) - R[idx[-1]]
                piece_min = np.minimum(piece_min, clr.min(axis=-1))
                per_obs[:, near] = clr.min(axis=1)
        moving = np.nonzero(self.moving)[0]
        if moving.size:
            sel, far, gap, (times, _, _) = self.moving_near(lo, hi, t_a, t_b, k_sigma, reach)
            per_obs[:, far] = gap
            if sel.size:
                clr = self._moving_clearance(a, b, t_a, t_b, sel, k_sigma, times)  # (B, n, Ksel)
                piece_min = np.minimum(piece_min, clr.min(axis=-1))
                per_obs[:, sel] = clr.min(axis=1)
        return piece_min, per_obs

    def static_near(self, lo, hi, k_sigma: float, reach: float):
        """Which static obstacles pieces inside the box lo..hi (3,) m may pass
        within ``reach`` (m) of: ``(near, far, gap)`` — the indices of the near
        ones and of the far ones, and the far ones' clearance lower bound (the
        box's distance to the centre less the inflated radius)."""
        static = np.nonzero(~self.moving)[0]
        c = self.centres[static]
        gap = np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0), axis=-1) \
            - (self.radius[static] + k_sigma * self.sigma[static])
        far = gap >= reach
        return static[~far], static[far], gap[far]

    def moving_near(self, lo, hi, t_a, t_b, k_sigma: float, reach: float):
        """Which moving obstacles pieces inside the box lo..hi (3,) m, flown
        between the times t_a and t_b (arrays, s), may pass within ``reach``
        (m) of: ``(near, far, gap, track)`` — the indices of the near ones and
        of the far ones, a lower bound of the far ones' clearance (the box's
        distance to the box their centres sweep over those times, less their
        largest inflated radius), and the tabulated track (times, centres,
        sigma) covering the latest time."""
        moving = np.nonzero(self.moving)[0]
        t_hi = float(np.nanmax(t_b)) if np.isfinite(t_b).any() else self.t_ref
        t_lo = float(np.nanmin(t_a)) if np.isfinite(t_a).any() else self.t_ref
        times, C, S = self._trajectory(t_hi)
        span = (times >= t_lo - self.dt_s) & (times <= t_hi + self.dt_s)
        if not span.any():
            span[np.argmin(np.abs(times - t_lo))] = True
        sw_lo = C[span][:, moving].min(axis=0)
        sw_hi = C[span][:, moving].max(axis=0)
        R_max = self.radius[moving] + k_sigma * S[span][:, moving].max(axis=0)
        gap = np.linalg.norm(np.maximum(np.maximum(lo - sw_hi, sw_lo - hi), 0.0), axis=-1) - R_max
        far = gap >= reach
        return moving[~far], moving[far], gap[far], (times, C, S)

    def _moving_clearance(self, a, b, t_a, t_b, sel, k_sigma, times) -> np.ndarray:
        """Exact clearance (B, n, len(sel)) of pieces from the moving obstacles
        ``sel``, over the sub-intervals between the obstacles' tabulated times."""
        t0 = self.t_ref
        dt = self.dt_s
        last = len(times) - 1
        ka = np.clip(np.floor((t_a - t0) / dt), 0, last).astype(int)
        kb = np.clip(np.floor((t_b - t0) / dt), 0, last).astype(int)
        kb = np.maximum(kb, ka)
        n_int = int((kb - ka).max()) + 1
        dur = np.where(t_b > t_a, t_b - t_a, 1.0)
        out = np.full(a.shape[:-1] + (len(sel),), np.inf)
        for o in range(n_int):
            k = ka + o
            valid = k <= kb
            s0 = np.where(o == 0, t_a, times[np.minimum(k, last)])
            s1 = np.where(k >= kb, t_b, times[np.minimum(k + 1, last)])
            s0 = np.where(valid, s0, t_a)
            s1 = np.where(valid, np.maximum(s1, s0), t_a)
            f0 = np.where(t_b > t_a, (s0 - t_a) / dur, 0.0)[..., None]
            f1 = np.where(t_b > t_a, (s1 - t_a) / dur, 0.0)[..., None]
            p0 = a + f0 * (b - a)
            p1 = a + f1 * (b - a)
            st0 = self.at(s0, sel)
            st1 = self.at(s1, sel)
            r0 = p0[..., None, :] - st0.centres
            r1 = p1[..., None, :] - st1.centres
            d = _point_segment_distance(np.zeros(3), r0, r1)
            R = np.maximum(st0.inflated_radius(k_sigma), st1.inflated_radius(k_sigma))
            out = np.where(valid[..., None], np.minimum(out, d - R), out)
        return out

    def describe(self) -> list:
        return [
            {"x": float(c[0]), "y": float(c[1]), "z": float(c[2]), "radius": float(r),
             "sigma": float(s), "moving": bool(m)}
            for c, r, s, m in zip(self.centres, self.radius, self.sigma, self.moving)
        ]


#: the finite-difference step (m) of the coast's normal in :func:`step_in_water`
_NORMAL_STEP_M = 1.0


def step_in_water(land, xy, proposed, clearance, radius):
    """One drift step of obstacles at ``xy`` (K, 2) m to ``proposed`` (K, 2)
    m, kept in water: a centre may not come closer to ``land`` (its exact
    signed distance, m, positive in water) than ``min(radius, clearance)``
    (``clearance`` (K,): its distance now, so an obstacle already nearer
    than its radius never comes nearer). A step that would is reflected off
    the coast (its component along the land's normal, taken where the
    obstacle is, reversed); where that still would (a corner), it slides along
    the coast (that component removed); else the obstacle waits. Returns the
    new centres (K, 2) and their clearances (K,)."""
    xy = np.asarray(xy, float)
    new = np.array(proposed, float)
    step = new - xy
    floor = np.minimum(np.asarray(radius, float), clearance)
    d = land.exact_signed_distance(new)
    bad = np.flatnonzero(d < floor)
    if bad.size:
        p, h = xy[bad], _NORMAL_STEP_M
        grad = np.stack([land.exact_signed_distance(p + [h, 0.0]) - land.exact_signed_distance(p - [h, 0.0]),
                         land.exact_signed_distance(p + [0.0, h]) - land.exact_signed_distance(p - [0.0, h])], -1)
        n = grad / np.maximum(np.linalg.norm(grad, axis=-1, keepdims=True), 1e-12)  # towards open water
        towards = np.minimum((step[bad] * n).sum(-1), 0.0)[:, None]
        for moved in (step[bad] - 2.0 * towards * n, step[bad] - towards * n):  # reflected, then slid
            left = np.flatnonzero(d[bad] < floor[bad])
            if not left.size:
                break
            trial = p[left] + moved[left]
            d_trial = land.exact_signed_distance(trial)
            ok = d_trial >= floor[bad][left]
            new[bad[left[ok]]], d[bad[left[ok]]] = trial[ok], d_trial[ok]
        stuck = bad[d[bad] < floor[bad]]
        new[stuck], d[stuck] = xy[stuck], clearance[stuck]  # it waits where it is
    return new, d


def _bounding_box(a: np.ndarray, b: np.ndarray):
    """Corners (lo, hi), each (3,), of the box around the points a and b
    (..., 3). Reduced one coordinate at a time: a reduction over the leading
    axes of a (..., 3) view is strided and some 10x slower."""
    lo = np.array([min(a[..., k].min(), b[..., k].min()) for k in range(3)])
    hi = np.array([max(a[..., k].max(), b[..., k].max()) for k in range(3)])
    return lo, hi


def _point_segment_distance(c, a, b) -> np.ndarray:
    """Distance (m) from points c to segments a -> b (broadcast, last axis 3)."""
    ab = b - a
    ac = c - a
    L2 = np.maximum((ab * ab).sum(-1), _MIN_LENGTH2_M2)
    u = np.clip((ac * ab).sum(-1) / L2, 0.0, 1.0)
    return np.linalg.norm(c - (a + u[..., None] * ab), axis=-1)
