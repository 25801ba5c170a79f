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
  true current plus a Gaussian random walk of the position, sigma zero.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Obstacles", "ObstacleState"]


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
    position_noise_m : random-walk std of a moving obstacle's position per
        step of ``dt_s`` seconds (truth only; 0 in a belief).
    dt_s : integration step of the drift, s.
    seed : seeds the random walk.
    """

    centres: np.ndarray
    radius: np.ndarray
    sigma: np.ndarray
    moving: np.ndarray
    drift: object = None
    uncertainty_rate: float = 0.05
    position_noise_m: float = 0.0
    dt_s: float = 30.0
    t_ref: float = 0.0
    seed: int = 0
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
        L = float(np.linalg.norm(b - a))
        axis = (b - a) / max(L, 1e-9)
        normal = np.array([-axis[1], axis[0], 0.0])
        if np.linalg.norm(normal) < 1e-9:
            normal = np.array([1.0, 0.0, 0.0])
        normal /= np.linalg.norm(normal)
        centres, radii = [], []
        tries = 0
        while len(centres) < n and tries < 100 * max(n, 1):
            tries += 1
            r = rng.uniform(*radius_range)
            c = a + rng.uniform(0.15, 0.85) * (b - a) + rng.normal(0.0, spread * L) * normal
            c[2] = a[2] + rng.uniform(0, 1) * (b[2] - a[2])
            if min(np.linalg.norm(c - a), np.linalg.norm(c - b)) > r + keep_clear_m:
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
    def realise(self, drift=None, seed: int = 0, position_noise_m: float = 5.0) -> "Obstacles":
        """The truth behind this belief: radii drawn from N(radius, sigma)
        (clipped to at least half the nominal), sigma 0, drifting in ``drift``
        (default: this belief's current) with a position random walk."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
        r = np.maximum(self.radius + rng.normal(0.0, 1.0, len(self)) * self.sigma, 0.5 * self.radius)
        return Obstacles(
            self.centres, r, np.zeros(len(self)), self.moving,
            drift=drift if drift is not None else self.drift,
            uncertainty_rate=0.0, position_noise_m=position_noise_m if self.any_moving else 0.0,
            dt_s=self.dt_s, t_ref=self.t_ref, seed=seed,
        )

    def observed(self, t: float, centres, sigma, drift=None) -> "Obstacles":
        """A new belief from a sonar observation at time t: measured centres
        (K, 3) m with measurement std ``sigma`` (m); radii stay nominal."""
        return Obstacles(
            centres, self.radius, np.broadcast_to(np.asarray(sigma, float), (len(self),)),
            self.moving, drift=drift if drift is not None else self.drift,
            uncertainty_rate=self.uncertainty_rate, position_noise_m=0.0,
            dt_s=self.dt_s, t_ref=float(t), seed=self.seed,
        )

    # ------------------------------------------------------------------ queries
    def _trajectory(self, t_end: float):
        """Cached drift of all obstacles on the grid t_ref + k dt_s up to t_end:
        times (M,), centres (M, K, 3), sigma (M, K)."""
        tr = self._track
        if "t" in tr and tr["t"][-1] >= t_end:
            return tr["t"], tr["c"], tr["s"]
        steps = int(np.ceil(max(t_end - self.t_ref, 0.0) / self.dt_s)) + 1
        steps = max(steps, 2 * len(tr.get("t", [])), 2)
        times = self.t_ref + self.dt_s * np.arange(steps)
        K = len(self)
        C = np.empty((steps, K, 3))
        S = np.empty((steps, K))
        C[0] = self.centres
        S[0] = self.sigma
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 4]))
        mv = self.moving
        for k in range(1, steps):
            C[k] = C[k - 1]
            S[k] = S[k - 1]
            if mv.any():
                c = self.drift.velocity(C[k - 1][mv], times[k - 1])
                C[k][mv] = C[k - 1][mv] + c * self.dt_s
                S[k][mv] = S[k - 1][mv] + self.uncertainty_rate * np.linalg.norm(c[:, :2], axis=-1) * self.dt_s
                if self.position_noise_m > 0:
                    noise = rng.normal(0.0, self.position_noise_m, (int(mv.sum()), 3))
                    noise[:, 2] = 0.0
                    C[k][mv] += noise
        tr.update(t=times, c=C, s=S)
        return times, C, S

    def at(self, t) -> ObstacleState:
        """Obstacles at time(s) t (s): arrays with t's shape prepended to (K, ...)."""
        t = np.asarray(t, float)
        K = len(self)
        if not self.any_moving or K == 0:
            shape = t.shape
            return ObstacleState(
                np.broadcast_to(self.centres, shape + (K, 3)),
                np.broadcast_to(self.radius, shape + (K,)),
                np.broadcast_to(self.sigma, shape + (K,)),
            )
        times, C, S = self._trajectory(float(np.max(t)) if t.size else self.t_ref)
        s = np.clip((t - self.t_ref) / self.dt_s, 0.0, len(times) - 1.0)
        i = np.minimum(np.floor(s).astype(int), len(times) - 2)
        f = (s - i)[..., None]
        centres = (1 - f)[..., None] * C[i] + f[..., None] * C[i + 1]
        sigma = (1 - f) * S[i] + f * S[i + 1]
        return ObstacleState(centres, np.broadcast_to(self.radius, t.shape + (K,)), sigma)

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
        ab = (b - a)[..., None, :]
        ac = centres - a[..., None, :]
        L2 = np.maximum((ab * ab).sum(-1), 1e-12)
        u = np.clip((ac * ab).sum(-1) / L2, 0.0, 1.0)
        closest = a[..., None, :] + u[..., None] * ab
        return np.linalg.norm(centres - closest, axis=-1) - rad

    def describe(self) -> list:
        return [
            {"x": float(c[0]), "y": float(c[1]), "z": float(c[2]), "radius": float(r),
             "sigma": float(s), "moving": bool(m)}
            for c, r, s, m in zip(self.centres, self.radius, self.sigma, self.moving)
        ]
