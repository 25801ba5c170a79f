"""Leg times as distributions, and the probability of getting home.

TOM-P's edge estimates (:mod:`mission.estimates`) are point times T_eps in the
current the planners believe. Over the K plausible truths of
:class:`models.uncertainty.Uncertainty` each edge has K times:

- **cheaply**: the edge's polyline (the estimate's own, around land and
  round strong water: :attr:`mission.estimates.EdgeEstimates.geometry`) is
  coarse-sampled (``coarse`` samples) and timed by the shared compiled
  travel-time law in the belief and in each member; the member's time of the
  edge is the accurate point estimate times the member / belief ratio of the
  coarse times. No path is planned per member.
- **along a route**, the members' legs start when that member's previous leg
  ends (one polyline per member through the route's legs, timed once), so an
  evolving field is met when each member reaches it; the route's time in a
  member is the sum of its legs (the correlation the members carry: one gain
  error, one field, for every leg).

The probability of getting home is ``P_home = P(T_route <= remaining)``.
With K = 32 an empirical frequency cannot resolve ``eps = 0.001``, so the
tail is a fitted one (:func:`home_estimate`), in two parts:

- the **gain error** (the map measured too weak or too strong, one factor for
  the whole field) is what skews route times: a stronger adverse current
  slows the vehicle far more than a weaker one speeds it. Its law is known,
  so it is integrated exactly: the route is timed in the belief at 17 gain
  quantiles (its gain curve ``rho(z)``, relative to the believed gain,
  interpolated by monotone cubic pieces), and
  ``P_home = integral phi(z) P(rho(z) X <= remaining) dz``, ``phi`` the
  standard normal law with its probability above the largest gain quantile
  a truth can have taken at that quantile
  (:meth:`models.uncertainty.Uncertainty.gain_z_max`: a measured map's
  strongest vortex, the one gain shared by the whole field and the Lamb
  law's cap bound how much stronger the truth can be);
- the rest (the field's evolution, the bias) leaves the members' times at
  nominal gain, ``X_k = S_k / rho(z_k)``, close to normal with now and then a
  heavier tail (a vortex walks across a leg): ``X`` is a Student t with
  ``TAIL_DOF`` = 6 degrees of freedom, centre ``mean(X)``, scale ``std(X)
  sqrt(1 + 1/K)``, widened by the legs' independent path errors
  (``Uncertainty.path_sigma``).

A normal, t or lognormal fit of the sums alone misses the gain's skew:
against 2048- and 4096-member ensembles of the same model it exceeded its
0.999 quantile 5.7 times too often on average, up to 22 times (docs/risk.md
has the validation; ``python -m comparisons.risk_tail`` repeats it).
"""
from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.interpolate import PchipInterpolator

from mission.detours import COARSE_SAMPLES, blocked_pieces, coarse_paths, detour_blocked
from models.linalg import weighted_sum
from models.vehicle import travel_time

__all__ = ["HomeEstimate", "home_estimate", "TabulatedLegTimes", "EnsembleLegTimes", "coarse_paths",
           "lead_polyline", "COARSE_SAMPLES", "LEAD_SAMPLES"]

#: at most this many samples of the leg in progress (LOP-P's path, 200 samples) are timed in every member
LEAD_SAMPLES = 201


@dataclass(frozen=True)
class HomeEstimate:
    """The probability of reaching home with a plan.

    p_home : P(remaining route time <= remaining), in [0, 1].
    quantile_s : the route time not exceeded with probability 1 - risk, s.
    mean_s, std_s : the predictive distribution's centre and its standard
        deviation (members and path errors), s.
    members : K.  risk : eps.  remaining_s : what remains, s.
    """

    p_home: float
    quantile_s: float
    mean_s: float
    std_s: float
    members: int
    risk: float
    remaining_s: float

    @property
    def ok(self) -> bool:
        """P_home >= 1 - eps."""
        return self.p_home >= 1.0 - self.risk

    def to_record(self) -> dict:
        return {"p_home": self.p_home, "quantile_s": self.quantile_s, "quantile": 1.0 - self.risk,
                "mean_s": self.mean_s, "std_s": self.std_s, "members": self.members}


#: degrees of freedom of the predictive t of the members' times at nominal gain: heavier tails than the
#: normal (now and then the walk drives a vortex across a leg); chosen on 4096-member ensembles of the
#: development seeds (docs/risk.md)
TAIL_DOF = 6.0
#: the gain quantiles (standard-normal z) at which a route is timed in the belief (its gain curve)
GAIN_NODES = np.arange(-8.0, 8.5, 1.0)
#: the fine grid the gain's law is integrated on (the curve interpolated linearly between nodes)
_Z_FINE = np.linspace(-8.0, 8.0, 641)


@functools.cache
def _gain_weights() -> np.ndarray:
    """Trapezoid weights of the standard normal density on ``_Z_FINE`` (sum 1; the density by
    :mod:`models.det_numpy`'s exp, as scipy's by numpy's would round by the CPU)."""
    from models import det_numpy  # (numba: loaded when a guard first needs it)

    w = det_numpy.exp_neg(-0.5 * _Z_FINE * _Z_FINE) / math.sqrt(2.0 * math.pi) * np.gradient(_Z_FINE)
    return w / w.sum()


def _gain_law(z_max: float) -> tuple[np.ndarray, np.ndarray]:
    """(z, weights) the gain's law is integrated on: ``_Z_FINE`` below
    ``z_max`` with the normal's weights, then ``z_max`` itself with all the
    probability above it (the strongest truth the measured map allows:
    :meth:`models.uncertainty.Uncertainty.gain_z_max`); sum 1."""
    if not z_max < _Z_FINE[-1]:
        return _Z_FINE, _gain_weights()
    below = _Z_FINE < z_max
    w = _gain_weights()
    return np.r_[_Z_FINE[below], z_max], np.r_[w[below], max(1.0 - float(w[below].sum()), 0.0)]


def home_estimate(sums, remaining_s: float, risk: float, extra_var_s2: float = 0.0, gain=None,
                  dof: float | None = TAIL_DOF) -> HomeEstimate:
    """P_home from the members' route times ``sums`` (K,) s.

    Without ``gain``: the sums are modelled by a Student t with ``dof``
    degrees of freedom (None: K - 1, the posterior predictive of a normal
    model with unknown mean and variance), centre ``mean(S)``, scale
    ``std(S) sqrt(1 + 1/K)``, widened by ``extra_var_s2`` (s^2, the legs'
    independent errors).

    ``gain = (z (K,), curve (len(GAIN_NODES),)[, z_max])``: each member's
    gain quantile and the route's time in the belief at the gain quantiles
    ``GAIN_NODES`` (and the largest gain quantile a truth can have: the
    law's probability above it is taken there; default none). The gain, the error that skews route
    times, is then integrated over its known law: with ``rho(z) = curve(z) / curve(0)``,
    the members' times at nominal gain ``S_k / rho(z_k)`` get the t model
    above, and ``P_home = integral phi(z) P_t(rho(z) X <= remaining) dz``
    (normal density phi, ``X`` the t). Infinite sums (a member that cannot
    fly the route) count as over any time."""
    S = np.asarray(sums, float).reshape(-1)
    K = S.size
    if K < 2:
        raise ValueError("home_estimate needs at least 2 member sums")
    finite = np.isfinite(S)
    if finite.sum() < 2:
        return HomeEstimate(0.0, math.inf, math.inf, math.inf, K, float(risk), float(remaining_s))
    z_max = math.inf
    if gain is not None:
        z, curve = (np.asarray(v, float) for v in gain[:2])
        z_max = float(gain[2]) if len(gain) > 2 else math.inf
        ok = np.isfinite(curve) & (curve > 0)
        if ok.sum() < 2:
            return HomeEstimate(0.0, math.inf, math.inf, math.inf, K, float(risk), float(remaining_s))
        ref = curve[np.argmin(np.abs(GAIN_NODES))]
        curve_of = PchipInterpolator(GAIN_NODES[ok], curve[ok] / ref, extrapolate=False)  # monotone pieces
        rho_k = curve_of(np.clip(z, GAIN_NODES[ok].min(), GAIN_NODES[ok].max()))
        z_law, weights = _gain_law(z_max)
        rho = curve_of(np.maximum(z_law, GAIN_NODES[ok].min()))
        rho[~np.isfinite(rho)] = np.inf  # beyond the last flyable gain: not home
        F = S[finite] / rho_k[finite]
    else:
        F = S[finite]
        rho, weights = np.ones(1), np.ones(1)
    share = F.size / K
    mean = float(F.mean())
    var = float(F.var(ddof=1)) * (1.0 + 1.0 / F.size)
    extra = max(float(extra_var_s2), 0.0)
    df = F.size - 1 if dof is None else min(float(dof), F.size - 1)

    def cdf(x: float) -> float:
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.sqrt(rho * rho * var + extra)
            u = np.where(np.isfinite(rho), (x - rho * mean) / np.maximum(scale, 1e-9), -np.inf)
        return share * weighted_sum(weights, stats.t.cdf(u, df))

    p = cdf(float(remaining_s))
    centre = weighted_sum(weights, np.where(np.isfinite(rho), rho, 0.0)) * mean
    spread = math.sqrt(max(weighted_sum(weights, np.where(np.isfinite(rho), rho * rho * (var + mean * mean), 0.0))
                           + extra - centre * centre, 0.0))
    return HomeEstimate(p, _quantile(cdf, 1.0 - risk, centre, spread), centre, spread, K, float(risk),
                        float(remaining_s))


def _quantile(cdf, level: float, centre: float, spread: float) -> float:
    """The x with cdf(x) = level (inf when no time reaches it)."""
    from scipy.optimize import brentq

    lo, hi = centre, centre + 4.0 * max(spread, 1.0)
    for _ in range(60):
        if cdf(hi) >= level:
            break
        lo, hi = hi, centre + 2.0 * (hi - centre)
    else:
        return math.inf
    while cdf(lo) > level:
        lo -= 4.0 * max(spread, 1.0)
    return float(brentq(lambda x: cdf(x) - level, lo, hi, xtol=0.5))


class TabulatedLegTimes:
    """Leg-time distributions given as K member times of every edge
    (``members`` (K, n, n) s; inf: no edge), no start-time effects: a leg's
    member time is the same whenever it is flown. ``point`` (n, n) s is the
    point estimate (default the members' mean); ``path_sigma`` the legs'
    independent relative error; ``dof`` the tail's degrees of freedom
    (:func:`home_estimate`; None for members known to be normal). The
    analytic networks of the tests use it."""

    def __init__(self, members, point=None, path_sigma: float = 0.0, dof: float | None = TAIL_DOF):
        self.members = np.asarray(members, float)
        self.dof = dof
        with np.errstate(invalid="ignore"):
            self.point = self.members.mean(axis=0) if point is None else np.asarray(point, float)
        self.path_sigma = float(path_sigma)

    @property
    def K(self) -> int:
        return self.members.shape[0]

    def edge_moments(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean (n, n), standard deviation (n, n)) of each edge's member times, s."""
        with np.errstate(invalid="ignore"):
            return self.members.mean(axis=0), self.members.std(axis=0, ddof=1)

    def route_times(self, seq) -> np.ndarray:
        """(K, L) member times of the L legs of the node sequence ``seq``, s."""
        a, b = np.asarray(seq[:-1], int), np.asarray(seq[1:], int)
        return self.members[:, a, b]

    def home(self, seq, remaining_s: float, risk: float) -> HomeEstimate:
        """P_home of the route ``seq`` with ``remaining_s`` left (:func:`home_estimate`)."""
        a, b = np.asarray(seq[:-1], int), np.asarray(seq[1:], int)
        extra = float(np.sum((self.path_sigma * self.point[a, b]) ** 2))
        return home_estimate(self.route_times(seq).sum(axis=1), remaining_s, risk, extra, dof=self.dof)


def lead_polyline(poly, max_samples: int = LEAD_SAMPLES) -> np.ndarray:
    """The rest of the leg in progress (m, 3) m as the members time it: where
    the vehicle is, then LOP-P's own samples ahead, all of them up to
    ``max_samples`` (a longer polyline keeps every s-th sample counted back
    from its end, s the smallest stride that fits). The samples stay where
    the path has them as the vehicle flies on, so two checks a few seconds
    apart time the same path. Resampled evenly from the vehicle's position
    instead, every sample moved with it, and a few chords across a detour's
    corners met a strong current that the path does not: in a stress world
    the 0.999 quantile of the same rest jumped by 600 s between checks 10 s
    apart, and the vehicle was turned home on a jump."""
    P = np.asarray(poly, float)
    n = len(P)
    if n <= max_samples:
        return P
    stride = -(-(n - 2) // (max_samples - 2))  # ceil: at most max_samples - 1 samples ahead of the vehicle
    ahead = np.arange(n - 1, 0, -stride)[::-1]
    return np.vstack([P[:1], P[ahead]])


class EnsembleLegTimes:
    """Leg-time distributions over an :class:`models.uncertainty.Ensemble`
    (see the module docstring).

    geometry : :class:`mission.estimates.EdgeGeometry` (the edges' polylines).
    point : (n, n) the accurate point estimates T_eps, s (TOM-P's).
    ensemble : the K plausible truths and the belief they were drawn around.
    speed : V, m/s.  t0 : mission time of the estimates, s.
    path_sigma : the legs' independent relative error (default the ensemble's model's).
    coarse : samples per polyline when timed in the members.
    terrain, area, clearance_m : where a member's detour may go (the map, the mission area ((x0, x1),
        (y0, y1)) m, the clearance from land, m): an edge a member's current blocks is timed in that
        member on a detour round the strong water (:func:`mission.detours.detour_blocked`), as LOP-P
        would fly it in that truth, not at the travel-time law's crawl.
    """

    def __init__(self, geometry, point, ensemble, speed: float, t0: float, path_sigma: float | None = None,
                 coarse: int = COARSE_SAMPLES, terrain=None, area=None, clearance_m: float = 30.0):
        self.geometry = geometry
        #: where a member's detours round water it blocks may go (:meth:`_detoured`): the map, the area, m
        self.terrain, self.area, self.clearance_m = terrain, area, float(clearance_m)
        self.point = np.asarray(point, float)
        self.ensemble = ensemble
        self.belief = ensemble.belief
        self.speed = float(speed)
        self.t0 = float(t0)
        self.path_sigma = float(ensemble.model.path_sigma if path_sigma is None else path_sigma)
        self.coarse = int(coarse)
        self._paths = coarse_paths(geometry.paths, self.coarse)
        self._index = {(int(i), int(j)): e for e, (i, j) in enumerate(zip(geometry.ii, geometry.jj))}
        #: what is computed once and shared by the copies of :meth:`at`: the ratio table, the gain curve's fields
        self._shared: dict = {}
        #: {(i, j): the current} of the edges whose point estimate was made in an earlier map (:meth:`carrying`)
        self.made_in: dict = {}

    def carrying(self, made_in: dict) -> "EnsembleLegTimes":
        """The same, with the edges of ``made_in`` ({(i, j): the current map
        their point estimate was made in}) carried from that map into the
        belief whenever a route is timed without its own ``estimated_in``
        (:meth:`route_distribution`): TOM-P's check of a route then times an
        earlier map's price as the battery guard does (the default mission,
        waypoint 4: TOM-P passed 4-14-50 at P_home 0.99901 with 14-50's
        price of the last map as it was, the guard refused it at 0.99896
        carried, six times, and the route was cut)."""
        other = copy.copy(self)
        other.made_in = dict(made_in)
        return other

    def at(self, point, t0: float) -> "EnsembleLegTimes":
        """The same ensemble with other point estimates ``point`` (n, n) s at
        mission time ``t0`` (s): the edge statistics are not computed again
        (they stay those of the first time they were asked for; a route's
        member times are always flown from the time asked)."""
        other = copy.copy(self)
        other.point = np.asarray(point, float)
        other.t0 = float(t0)
        return other

    @property
    def K(self) -> int:
        return len(self.ensemble)

    def with_geometry(self, geometry, point, t0: float) -> "EnsembleLegTimes":
        """The same ensemble on other polylines of the same edges
        (``geometry``: e.g. the estimates' detours round strong water,
        :attr:`mission.estimates.EdgeEstimates.geometry`), with the point
        estimates ``point`` (n, n) s at mission time ``t0`` (s): the edge
        statistics of the edges whose polylines changed are computed again
        (from ``t0``), the others kept. ``self`` itself when the geometry is
        its own."""
        other = self.at(point, t0)
        if geometry is self.geometry:
            return other
        if not (np.array_equal(geometry.ii, self.geometry.ii) and np.array_equal(geometry.jj, self.geometry.jj)):
            raise ValueError("with_geometry needs the polylines of the same edges")
        other.geometry = geometry
        other._paths = coarse_paths(geometry.paths, self.coarse)
        other._shared = {k: v for k, v in self._shared.items() if k not in ("ratios", "stale")}
        if "ratios" in self._shared:  # (computed when first asked for: in the plan that asks)
            changed = np.nonzero((other._paths != self._paths).any(axis=(1, 2)))[0]
            other._shared["stale"] = (self._shared["ratios"], changed)
        return other

    def _ratio_table(self) -> np.ndarray:
        """(K, E) member / belief ratios of the coarse edge times from t0
        (computed once; 1 where the belief cannot fly the coarse polyline;
        after :meth:`with_geometry`, those of the changed edges only)."""
        if "ratios" not in self._shared:
            stale = self._shared.pop("stale", None)
            if stale is None:
                self._shared["ratios"] = self._ratios(np.arange(len(self._paths)))
            else:
                ratios = stale[0].copy()
                ratios[:, stale[1]] = self._ratios(stale[1])
                self._shared["ratios"] = ratios
        return self._shared["ratios"]

    def _ratios(self, edges) -> np.ndarray:
        """(K, len(edges)) member / belief ratios of the coarse times of the edges ``edges`` from t0."""
        P = self._paths[edges]
        if not len(P):
            return np.ones((self.K, 0))
        base = travel_time(P, self.belief, self.speed, t0=self.t0).time_s
        return np.array([_ratio(self._edge_times(P, f), base) for f in self.ensemble.fields]).reshape(self.K, len(P))

    def _edge_times(self, P: np.ndarray, field) -> np.ndarray:
        """(E,) times (s) of the coarse polylines P (E, m, 3) flown in ``field``
        from t0; one that ``field`` blocks (its current outruns the vehicle
        somewhere on it) is timed on its detour in ``field``
        (:func:`mission.detours.detour_blocked`), as LOP-P would fly round the
        strong water in that truth; where no detour frees it, its crawl time."""
        tt = travel_time(P, field, self.speed, t0=self.t0)
        t = tt.time_s.copy()
        rows = np.nonzero(~tt.feasible)[0]
        if len(rows):
            t[rows] = self._detoured(P[rows], field, self.t0, t[rows])[1]
        return t

    def _detoured(self, P: np.ndarray, field, t0: float, crawl_s: np.ndarray):
        """(polylines (B, m, 3), times (B,) s) from ``t0`` of the polylines P
        (B, m, 3) that ``field`` blocks: each on its detour in ``field``
        (:func:`mission.detours.detour_blocked`, within this ensemble's map
        and area) where one is found and beats ``crawl_s`` (B,) s (the law's
        crawl over the blocked pieces), else itself at ``crawl_s``."""
        detour, times, found = detour_blocked(P, field, self.speed, t0, self.terrain, self.clearance_m, self.area,
                                              coarse=P.shape[1])
        better = found & (times < crawl_s)
        return np.where(better[:, None, None], detour, P), np.where(better, times, crawl_s)

    def edge_moments(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean (n, n), standard deviation (n, n)) of each edge's member
        times flown from t0, s (inf where the point estimate is)."""
        R = self._ratio_table()
        n = self.point.shape[0]
        mean = np.full((n, n), np.inf)
        std = np.full((n, n), np.inf)
        np.fill_diagonal(mean, 0.0)
        np.fill_diagonal(std, 0.0)
        ii, jj = self.geometry.ii, self.geometry.jj
        T = self.point[ii, jj]
        with np.errstate(invalid="ignore"):  # an edge without a route: inf times a spread of 0
            mean[ii, jj] = T * R.mean(axis=0)
            std[ii, jj] = T * R.std(axis=0, ddof=1)
        bad = ~np.isfinite(self.point)
        mean[bad] = std[bad] = np.inf
        return mean, std

    def _parts(self, seq, lead, times=None) -> list:
        """[(polyline, point time s)] of the lead stretch (:func:`lead_polyline`)
        and the legs of seq (their coarse polylines; their point times
        ``times`` s, default the point estimates)."""
        parts = [] if lead is None else [(lead_polyline(lead[0]), float(lead[1]))]
        legs = list(zip(seq[:-1], seq[1:]))
        times = [self.point[a, b] for a, b in legs] if times is None else list(times)
        if len(times) != len(legs):
            raise ValueError(f"{len(times)} leg times for {len(legs)} legs")
        for (a, b), t in zip(legs, times):
            e = self._index.get((int(a), int(b)))
            if e is None:
                raise KeyError(f"no polyline for edge {int(a) + 1}-{int(b) + 1}")
            parts.append((self._paths[e], float(t)))
        return parts

    def route_times(self, seq, t0: float | None = None, lead=None, times=None) -> np.ndarray:
        """(K, L) member times of the legs of ``seq`` flown one after the
        other from ``t0`` (s; default the estimates' time), each member's leg
        starting when its previous one ends. ``lead``: (polyline (m, 3), its
        point time s) of a stretch flown first (the rest of the leg in
        progress, as LOP-P planned it), returned as the first column;
        ``times``: the legs' point times (s; default the point estimates)."""
        return self._timed(self._parts(seq, lead, times), self.ensemble.fields,
                           self.t0 if t0 is None else float(t0))

    def _timed(self, parts, fields, t0: float, bases=None) -> np.ndarray:
        """(len(fields), len(parts)) the parts' point times scaled by each
        field's / the point's own field's coarse times, flown one after the
        other from t0. ``bases``: the field each part's point time was
        estimated in (None, or a None entry: the belief)."""
        if not parts:
            return np.zeros((len(fields), 0))
        poly = np.vstack([parts[0][0]] + [p[1:] for p, _ in parts[1:]])
        ends = np.r_[0, np.cumsum([len(p) - 1 for p, _ in parts])]  # the sample where each part starts / ends
        point = np.array([t for _, t in parts])

        def times(field):
            return np.diff(travel_time(poly[None], field, self.speed, t0=t0).arrival_s[0][ends])

        base = times(self.belief)
        for f in {id(b): b for b in (bases or ()) if b is not None and b is not self.belief}.values():
            mine = np.array([b is f for b in bases])
            base[mine] = times(f)[mine]
        polys = [p for p, _ in parts]
        return np.array([point * _ratio(self._route_times_in(polys, poly, ends, f, t0), base)
                         for f in fields]).reshape(len(fields), len(parts))

    def _route_times_in(self, polys: list, poly: np.ndarray, ends: np.ndarray, field, t0: float) -> np.ndarray:
        """(len(polys),) the times (s) of the polylines ``polys`` flown one
        after the other in ``field`` from ``t0`` (``poly``: them joined,
        ``ends``: the sample where each starts and ends); each that ``field``
        blocks is flown on its detour in that field from when the vehicle
        gets there (:meth:`_detoured`; in turn, first to last, each once)."""
        tried = np.zeros(len(polys), bool)
        while True:
            tt = travel_time(poly[None], field, self.speed, t0=t0)
            arrival = tt.arrival_s[0][ends]
            if bool(tt.feasible[0]):
                return np.diff(arrival)
            blocked = np.logical_or.reduceat(blocked_pieces(tt, self.speed)[0], ends[:-1])
            todo = np.nonzero(blocked & ~tried)[0]
            if not len(todo):
                return np.diff(arrival)
            k = int(todo[0])
            tried[k] = True
            P = np.asarray(polys[k], float)[None]
            detour, _ = self._detoured(P, field, float(arrival[k]), np.array([arrival[k + 1] - arrival[k]]))
            if not np.array_equal(detour[0], P[0]):
                polys = polys[:k] + [detour[0]] + polys[k + 1:]
                poly = np.vstack([polys[0]] + [p[1:] for p in polys[1:]])

    def route_distribution(self, seq, t0: float | None = None, lead=None, times=None, estimated_in=None) -> dict:
        """What P_home is estimated from, for the route ``seq`` (after the
        ``lead`` stretch, its legs' point times ``times`` estimated in the
        fields ``estimated_in``, default the belief) from ``t0``: ``sums``
        (K,) the members' route times, s; ``gain`` (the members' gain
        quantiles, the route's gain curve at ``GAIN_NODES``) or None;
        ``extra_var_s2`` the legs' independent path errors, s^2 (the keywords
        of :func:`home_estimate`). A leg estimated in an earlier belief is
        first carried into this one by the ratio of its polyline's times in
        the two."""
        t0 = self.t0 if t0 is None else float(t0)
        parts = self._parts(seq, lead, times)
        if estimated_in is None and self.made_in:
            estimated_in = [self.made_in.get((int(a), int(b))) for a, b in zip(seq[:-1], seq[1:])]
        bases = None if not estimated_in else [None] * (len(parts) - len(estimated_in)) + list(estimated_in)
        sums = self._timed(parts, self.ensemble.fields, t0, bases).sum(axis=1)
        point = np.array([t for _, t in parts])
        extra = float(np.sum((self.path_sigma * point) ** 2)) if np.isfinite(point).all() else math.inf
        gain = None
        if self.ensemble.gain_z is not None and self.ensemble.gain_sigma > 0:
            if "gain_fields" not in self._shared:
                self._shared["gain_fields"] = [self.ensemble.at_gain(z) for z in GAIN_NODES]
            gain = (self.ensemble.gain_z, self._timed(parts, self._shared["gain_fields"], t0, bases).sum(axis=1),
                    self.ensemble.gain_z_max)
        return {"sums": sums, "gain": gain, "extra_var_s2": extra}

    def home(self, seq, remaining_s: float, risk: float, t0: float | None = None, lead=None, times=None,
             estimated_in=None) -> HomeEstimate:
        """P_home of the route ``seq`` (after the ``lead`` stretch, its legs'
        point times ``times`` estimated in ``estimated_in``) with
        ``remaining_s`` left, from ``t0`` (:func:`home_estimate` of
        :meth:`route_distribution`: the gain integrated over its law where
        the ensemble has one)."""
        return home_estimate(remaining_s=remaining_s, risk=risk,
                             **self.route_distribution(seq, t0, lead, times, estimated_in))


def _ratio(member_s, belief_s) -> np.ndarray:
    """Member / belief times of the same polylines: 1 where the belief's is
    not finite (no information), inf where only the member's is not."""
    m, b = np.asarray(member_s, float), np.asarray(belief_s, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.isfinite(b), m / np.maximum(b, 1e-9), 1.0)
