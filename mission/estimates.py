"""Edge travel-time estimates for TOM-P (the expected times T_eps).

An estimate must be honest: a straight edge that crosses land cannot be
estimated as straight, and the current the planners believe (the forecast)
speeds up or slows down each direction of an edge differently.

Estimators (named in the mission record):

- ``straight-still``: the paper's eq. 1, t_ij = d_ij / V (no current, no land).
- ``straight-forecast``: the straight segment in the forecast current, by the
  shared travel-time law (directions differ).
- ``water-forecast`` (default): like ``straight-forecast``, but an edge whose
  segment comes closer to land than ``clearance_m`` follows the shortest water
  route instead (Dijkstra on a coarse grid of water cells, then shortened by
  line-of-sight), timed in the forecast current. Edges with no water route
  get an infinite time. An edge whose polyline the forecast current blocks
  (somewhere on it the current outruns the vehicle) is timed on a detour
  round the strong water instead (:mod:`mission.detours`); infinite only
  when no detour is found.

The water routes and the detours are returned too: LOP-P starts its search
around the coast and the strong water from them, and the risk model times
the edges on the same polylines (``EdgeEstimates.geometry``).

With the vehicle's energy model (issue 28) each estimate also holds the
edges' energies (Wh), and where the speed is a decision the edges are timed
at the speeds LOP-P's objective would fly them (the best speed per piece of
the edge's polyline, :func:`planners.path.speed_profile.estimate_speeds`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from mission.detours import segments_clear, slow_edges
from models import linalg
from models.limits import check_memory
from models.spline import resample_polyline
from models.vehicle import travel_time

__all__ = ["EdgeEstimates", "EdgeGeometry", "edge_geometry", "estimate_edges", "current_detours", "ESTIMATORS"]

ESTIMATORS = ("straight-still", "straight-forecast", "water-forecast")

#: peak memory per edge sample while the edges are timed (the polylines and
#: the travel-time law's per-piece arrays; measured about 260 B), bytes
BYTES_PER_EDGE_SAMPLE = 300
#: peak memory per cell of the water routing grid (coordinates, signed
#: distance, the sparse 8-neighbour graph and Dijkstra's rows), bytes
BYTES_PER_ROUTING_CELL = 400


@dataclass
class EdgeEstimates:
    """times (N, N) s (inf: no route; diagonal 0); routes {(i, j): (k, 3) polyline}
    for edges that detour around land (both directions) or round strong water
    (that direction); estimator name; ``energy_wh`` (N, N) Wh with an energy
    model, else None; ``geometry`` the polylines the times are of
    (:class:`EdgeGeometry`, the detours round strong water included; None for
    ``straight-still``)."""

    times: np.ndarray
    estimator: str
    routes: dict = field(default_factory=dict)
    lengths: np.ndarray | None = None
    energy_wh: np.ndarray | None = None
    geometry: "EdgeGeometry | None" = None

    def route(self, i: int, j: int, positions) -> np.ndarray:
        """The polyline the estimate assumed for edge i -> j (m)."""
        if (i, j) in self.routes:
            return self.routes[(i, j)]
        return np.array([positions[i], positions[j]], float)


def _densify(poly: np.ndarray, step_m: float) -> np.ndarray:
    """Resample a polyline (k, 3) with pieces of at most step_m (keeps its vertices)."""
    out = [poly[:1]]
    for a, b in zip(poly[:-1], poly[1:]):
        n = max(int(np.ceil(math.dist(b, a) / step_m)), 1)
        s = np.linspace(0, 1, n + 1)[1:, None]
        out.append(a + s * (b - a))
    return np.vstack(out)


class _WaterGrid:
    """8-connected grid of water cells (signed distance > clearance) for routing."""

    def __init__(self, terrain, x_range, y_range, cell_m: float, clearance_m: float):
        self.terrain = terrain
        self.clearance = clearance_m
        nx_, ny_ = (max(int(np.ceil((r[1] - r[0]) / cell_m)), 0) for r in (x_range, y_range))
        check_memory("area", f"the {cell_m:g} m routing grid of {nx_} x {ny_} cells around land",
                     float(nx_) * ny_ * BYTES_PER_ROUTING_CELL, "use a smaller area")
        self.xs = np.arange(x_range[0] + cell_m / 2, x_range[1], cell_m)
        self.ys = np.arange(y_range[0] + cell_m / 2, y_range[1], cell_m)
        X, Y = np.meshgrid(self.xs, self.ys)
        self.free = terrain.signed_distance(np.stack([X, Y], -1)) > clearance_m
        ny, nx = self.free.shape
        idx = np.arange(nx * ny).reshape(ny, nx)
        rows, cols, w = [], [], []
        for dj, di in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = idx[max(0, -dj):ny - max(0, dj), max(0, -di):nx - max(0, di)]
            b = idx[max(0, dj):max(0, dj) + a.shape[0], max(0, di):max(0, di) + a.shape[1]]
            ok = self.free.ravel()[a.ravel()] & self.free.ravel()[b.ravel()]
            rows.append(a.ravel()[ok])
            cols.append(b.ravel()[ok])
            w.append(np.full(ok.sum(), cell_m * np.hypot(dj, di)))
        r, c, ww = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
        self.graph = coo_matrix((np.r_[ww, ww], (np.r_[r, c], np.r_[c, r])), shape=(nx * ny,) * 2).tocsr()
        self.nx = nx

    def cell_of(self, p) -> int:
        """The free cell nearest to point p (m)."""
        fy, fx = np.nonzero(self.free)
        d = (self.xs[fx] - p[0]) ** 2 + (self.ys[fy] - p[1]) ** 2
        k = int(np.argmin(d))
        return int(fy[k] * self.nx + fx[k])

    def xy(self, cell: int) -> np.ndarray:
        return np.array([self.xs[cell % self.nx], self.ys[cell // self.nx]])

    def clear(self, a, b) -> bool:
        """Whether the segment a -> b (m) stays farther than the clearance from land."""
        return bool(self.clear_many(a, np.asarray(b, float)[None])[0])

    def clear_many(self, a, bs, step_m: float = 10.0) -> np.ndarray:
        """:meth:`clear` of the segments from a to each row of bs (k, 2 or 3), in
        one signed-distance query: each segment sampled every ``step_m`` (m)
        or less, ends included (the samples of :func:`_densify`)."""
        bs = np.asarray(bs, float)
        return segments_clear(self.terrain, np.broadcast_to(np.asarray(a, float)[:2], (len(bs), 2)), bs[:, :2],
                              self.clearance, step_m)

    def shortcut(self, pts: np.ndarray, passes: int = 12) -> np.ndarray:
        """Shorten a polyline (k, 3) staying clear of land: greedy
        line-of-sight, then pull each interior vertex towards the segment
        joining its neighbours as far as it stays clear (string pulling)."""
        out = [pts[0]]
        i = 0
        while i < len(pts) - 1:  # the farthest vertex in sight (the next one if none is)
            j = i + 1
            cands = np.arange(len(pts) - 1, i + 1, -1)
            for lo, hi in ((0, 1), (1, 8), (8, 64), (64, len(cands))):  # nearest the end first, in batches
                batch = cands[lo:hi]
                if len(batch):
                    ok = self.clear_many(pts[i], pts[batch])
                    if ok.any():
                        j = int(batch[np.argmax(ok)])
                        break
            out.append(pts[j])
            i = j
        P = np.array(out)
        for _ in range(passes):
            moved = False
            for k in range(1, len(P) - 1):
                a, v, b = P[k - 1], P[k], P[k + 1]
                ab = b - a
                t = np.clip(linalg.dot(v - a, ab) / max(linalg.dot(ab, ab), 1e-12), 0.0, 1.0)
                target = a + t * ab
                for lam in (1.0, 0.5, 0.25, 0.125, 0.0625):
                    cand = v + lam * (target - v)
                    if math.dist(cand, v) < 1.0:
                        break
                    if self.clear(a, cand) and self.clear(cand, b):
                        P[k] = cand
                        moved = True
                        break
            if not moved:
                break
        return P


@dataclass
class EdgeGeometry:
    """Where each directed edge goes: ``paths`` (E, samples, 3) m for the edges
    ``ii -> jj``, the detours ``routes`` {(i, j): polyline} and ``lengths``
    (N, N) m (inf: no water route). It depends only on the waypoints and the
    land, so a mission computes it once and times it in each new current."""

    ii: np.ndarray
    jj: np.ndarray
    paths: np.ndarray
    routes: dict
    lengths: np.ndarray


def edge_geometry(positions, terrain=None, clearance_m: float = 30.0, cell_m: float = 100.0, x_range=None,
                  y_range=None, samples: int = 40, pairs=None, detour: bool = True) -> EdgeGeometry:
    """The polylines of every directed edge between waypoints (N, 3) m:
    straight, or (``detour``) the shortest water route when the straight
    segment comes closer to land than ``clearance_m``; ``cell_m`` is the
    routing grid size, m; ``pairs`` restricts the edges to these (i, j).
    (The current's detours are the estimates', :func:`current_detours`.)"""
    P = np.asarray(positions, float)
    n = len(P)
    lengths = np.linalg.norm(P[:, None] - P[None], axis=-1)
    if pairs is None:
        ii, jj = np.nonzero(~np.eye(n, dtype=bool))
    else:
        ii, jj = (np.asarray(v, int) for v in zip(*pairs)) if len(pairs) else (np.zeros(0, int),) * 2
    check_memory("network.waypoints", f"the travel-time estimates of {len(ii)} directed edges between {n} waypoints",
                 float(len(ii)) * samples * BYTES_PER_EDGE_SAMPLE, "use fewer waypoints")
    s = np.linspace(0.0, 1.0, samples)[None, :, None]
    segs = P[ii][:, None] + s * (P[jj] - P[ii])[:, None]  # (E, samples, 3)
    routes: dict = {}
    if detour and terrain is not None and getattr(terrain, "has_land", False):
        blocked = (terrain.signed_distance(segs[..., :2]) <= clearance_m).any(axis=1)
        if blocked.any():
            xr = x_range or (P[:, 0].min() - 1000, P[:, 0].max() + 1000)
            yr = y_range or (P[:, 1].min() - 1000, P[:, 1].max() + 1000)
            grid = _WaterGrid(terrain, xr, yr, cell_m, clearance_m)
            for (lo, hi), poly in _water_polylines(grid, P, ii[blocked], jj[blocked]).items():
                if poly is None:
                    lengths[lo, hi] = lengths[hi, lo] = np.inf
                    continue
                routes[(lo, hi)] = poly
                routes[(hi, lo)] = poly[::-1].copy()
                lengths[lo, hi] = lengths[hi, lo] = float(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum())
            for e in np.nonzero(blocked)[0]:
                poly = routes.get((int(ii[e]), int(jj[e])))
                if poly is not None:
                    segs[e] = resample_polyline(poly, samples)
    return EdgeGeometry(ii, jj, segs, routes, lengths)


def _water_polylines(grid: "_WaterGrid", P: np.ndarray, bi, bj) -> dict:
    """Shortest water routes {(lo, hi): polyline or None} for the pairs bi-bj."""
    srcs = np.unique(np.minimum(bi, bj))
    n_cells = grid.graph.shape[0]
    check_memory("network.waypoints", f"shortest water routes from {len(srcs)} waypoints over {n_cells} routing cells",
                 16.0 * len(srcs) * n_cells, "use fewer waypoints or a smaller area")
    cells = {k: grid.cell_of(P[k]) for k in np.unique(np.r_[bi, bj])}
    dist, pred = dijkstra(grid.graph, directed=False, indices=[cells[k] for k in srcs], return_predecessors=True)
    row = {k: r for r, k in enumerate(srcs)}
    done: dict = {}
    for a, b in zip(bi, bj):
        lo, hi = int(min(a, b)), int(max(a, b))
        if (lo, hi) in done:
            continue
        r, c = row[lo], cells[hi]
        if not np.isfinite(dist[r, c]):
            done[(lo, hi)] = None
            continue
        chain = [c]
        while chain[-1] != cells[lo]:
            chain.append(pred[r, chain[-1]])
        xy = np.array([grid.xy(k) for k in chain[::-1]])
        z = np.linspace(P[lo, 2], P[hi, 2], len(xy) + 2)[1:-1, None]
        done[(lo, hi)] = grid.shortcut(np.vstack([P[lo], np.column_stack([xy, z]), P[hi]]))
    return done


def estimate_edges(positions, speed: float, current=None, terrain=None, estimator: str = "water-forecast",
                   t0: float = 0.0, clearance_m: float = 30.0, cell_m: float = 100.0,
                   x_range=None, y_range=None, samples: int = 40, pairs=None,
                   geometry: EdgeGeometry | None = None, vehicle=None, objective=None) -> EdgeEstimates:
    """Estimated times of every directed edge between waypoints ``positions`` (N, 3) m.

    speed : V, m/s; current : the forecast CurrentField (None = still water);
    terrain : Terrain or None; t0 : mission time of the estimate, s (the field
    is evaluated as the law prescribes from there); ``geometry`` : the edges'
    polylines from :func:`edge_geometry` (computed here when not given; the
    other keywords are passed to it; ``x_range`` and ``y_range``, m, are also
    the area the detours round strong water stay in). ``vehicle`` (VehicleLimits with an
    energy model or a speed range) and ``objective``: the edges' energies
    too, flown at the speeds the objective chooses (the module docstring);
    None: times at ``speed`` alone.
    """
    if estimator not in ESTIMATORS:
        raise ValueError(f"unknown edge estimator '{estimator}'; known: {', '.join(ESTIMATORS)}")
    P = np.asarray(positions, float)
    n = len(P)
    if vehicle is not None and (vehicle.decides_speed or vehicle.energy is not None):
        return _estimate_with_speeds(P, vehicle, objective, current, terrain, estimator, t0, geometry,
                                     dict(clearance_m=clearance_m, cell_m=cell_m, x_range=x_range, y_range=y_range,
                                          samples=samples, pairs=pairs))
    if estimator == "straight-still":
        D = np.linalg.norm(P[:, None] - P[None], axis=-1)
        return EdgeEstimates(D / speed, estimator, lengths=D)
    g = geometry or edge_geometry(P, terrain, clearance_m, cell_m, x_range, y_range, samples, pairs,
                                  detour=estimator == "water-forecast")
    T = np.full((n, n), np.inf)
    np.fill_diagonal(T, 0.0)
    if current is None:
        t = np.linalg.norm(np.diff(g.paths, axis=1), axis=-1).sum(-1) / speed
    else:
        tt = travel_time(g.paths, current, speed, t0=t0)
        t = np.where(tt.feasible, tt.time_s, np.inf)
        if estimator == "water-forecast":
            g, moved, t_moved = current_detours(g, t, current, speed, t0, terrain, clearance_m,
                                                _area(x_range, y_range), slow=slow_edges(tt, speed))
            t[moved] = t_moved
    T[g.ii, g.jj] = t
    T[~np.isfinite(g.lengths)] = np.inf
    return EdgeEstimates(T, estimator, g.routes, g.lengths, geometry=g)


def current_detours(g: EdgeGeometry, times, current, speed: float, t0: float, terrain=None,
                    clearance_m: float = 30.0, area=None, slow=None):
    """The edges of ``g`` with a route but no finite time ``times`` (E,) s
    (the current blocks their polylines) detoured round the strong water at
    the through-water speed ``speed`` (m/s) from mission time ``t0`` (s)
    (:func:`mission.detours.detour_blocked`; inside ``area`` ((x0, x1), (y0,
    y1)) m when given); with ``slow`` (E,) bool, also the feasible edges it
    marks (their polylines cross slow water) where a detour is faster
    (:func:`mission.detours.detour_slow`): (the geometry with the detours,
    a copy, or ``g`` itself when no edge was detoured; the indices of the
    detoured edges (k,); their times (k,) s)."""
    from mission.detours import detour_blocked, detour_slow

    times = np.asarray(times, float)
    routed = np.isfinite(g.lengths[g.ii, g.jj])
    blocked = np.nonzero(~np.isfinite(times) & routed)[0]
    moved, polys, t_moved = [np.zeros(0, int)], [np.zeros((0,) + g.paths.shape[1:])], [np.zeros(0)]
    if len(blocked):
        P, t, found = detour_blocked(g.paths[blocked], current, speed, t0, terrain, clearance_m, area)
        moved.append(blocked[found]), polys.append(P[found]), t_moved.append(t[found])
    if slow is not None:
        crawling = np.nonzero(np.asarray(slow, bool) & np.isfinite(times) & routed)[0]
        if len(crawling):
            P, t, found = detour_slow(g.paths[crawling], current, speed, t0, times[crawling], terrain,
                                      clearance_m, area)
            moved.append(crawling[found]), polys.append(P[found]), t_moved.append(t[found])
    moved, polys, t_moved = np.concatenate(moved), np.concatenate(polys), np.concatenate(t_moved)
    if not len(moved):
        return g, moved, t_moved
    paths, routes, lengths = g.paths.copy(), dict(g.routes), g.lengths.copy()
    paths[moved] = polys
    for e, poly in zip(moved, polys):
        i, j = int(g.ii[e]), int(g.jj[e])
        routes[(i, j)] = poly
        lengths[i, j] = float(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum())
    return EdgeGeometry(g.ii, g.jj, paths, routes, lengths), moved, t_moved


def _area(x_range, y_range):
    """((x0, x1), (y0, y1)) m, the area the detours stay in, or None when either range is not given."""
    return None if x_range is None or y_range is None else (tuple(x_range), tuple(y_range))


def _estimate_with_speeds(P, vehicle, objective, current, terrain, estimator, t0, geometry, kw) -> EdgeEstimates:
    """:func:`estimate_edges` with the vehicle's speeds and energy: every edge's
    polyline flown at the best speed per piece for ``objective`` (the cruise
    speed where the speed is fixed), its time by the shared law and its energy
    ``sum P(v) dt`` (Wh)."""
    n = len(P)
    if estimator == "straight-still":
        ii, jj = np.nonzero(~np.eye(n, dtype=bool))
        paths = np.stack([P[ii], P[jj]], axis=1)
        g = EdgeGeometry(ii, jj, paths, {}, np.linalg.norm(P[:, None] - P[None], axis=-1))
        current = None
    else:
        g = geometry or edge_geometry(P, terrain, kw["clearance_m"], kw["cell_m"], kw["x_range"], kw["y_range"],
                                      kw["samples"], kw["pairs"], detour=estimator == "water-forecast")
    T = np.full((n, n), np.inf)
    E = np.full((n, n), np.inf)
    np.fill_diagonal(T, 0.0)
    np.fill_diagonal(E, 0.0)
    t, e = _timed_at_speeds(g.paths, current, vehicle, objective, t0)
    if current is not None and estimator == "water-forecast":  # detours flown at the top speed, then timed alike
        g, moved, _ = current_detours(g, t, current, vehicle.top_speed, t0, terrain, kw["clearance_m"],
                                      _area(kw["x_range"], kw["y_range"]))
        if len(moved):
            t[moved], e[moved] = _timed_at_speeds(g.paths[moved], current, vehicle, objective, t0)
    T[g.ii, g.jj] = t
    E[g.ii, g.jj] = e
    T[~np.isfinite(g.lengths)] = np.inf
    E[~np.isfinite(g.lengths)] = np.inf
    return EdgeEstimates(T, estimator, g.routes, g.lengths, E if vehicle.energy is not None else None,
                         geometry=None if estimator == "straight-still" else g)


def _timed_at_speeds(paths, current, vehicle, objective, t0):
    """(times (E,) s, energies (E,) Wh: inf where infeasible, or where the
    vehicle has no energy model) of polylines (E, n, 3) m flown at the best
    speed per piece for ``objective`` (the cruise speed where it is fixed)."""
    from models.ocean import UniformCurrent
    from planners.path.speed_profile import estimate_speeds

    V = (estimate_speeds(paths, current, vehicle, objective, t0) if vehicle.decides_speed
         else float(vehicle.speed))
    tt = travel_time(paths, UniformCurrent() if current is None else current, V, t0=t0)
    t = np.where(tt.feasible, tt.time_s, np.inf)
    e = np.full(len(t), np.inf)
    if vehicle.energy is not None:
        e = np.where(tt.feasible, vehicle.energy.energy_j(np.broadcast_to(V, tt.piece_time_s.shape),
                                                          tt.piece_time_s) / 3600.0, np.inf)
    return t, e
