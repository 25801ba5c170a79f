"""Lattice machinery for the time-optimal reference, and polyline helpers.

A *lattice* is a regular grid of nodes over the search box at one depth, with
a stencil of moves: every offset ``(i, j)`` with ``max(|i|, |j|) <= radius``
and ``gcd(i, j) = 1`` (radius 4 gives 48 neighbours, 5 gives 80). The cost of
an edge is the exact crab time of the travel-time law
(:func:`models.vehicle.ground_speed`) by the midpoint rule on a few
sub-pieces; edges that touch land or an obstacle's inflated disc, or cross a
current the vehicle cannot beat, are removed. Start and goal join the lattice
by straight edges to every node within ``radius * h`` (and the straight
start -> goal edge is always tried).

Shortest paths:

- steady field, static obstacles: all edge times at once (numpy over every
  node per stencil offset; the two directions of an edge share the currents),
  then ``scipy.sparse.csgraph.dijkstra``;
- evolving field or moving obstacles: time-dependent Dijkstra (arrival
  times, FIFO) as a label-setting sweep in time buckets of width ``delta``
  below the cheapest possible edge (``h / (V + c_max)``): every label below
  ``t_min + delta`` is final, so a whole bucket is settled and its out-edges
  are timed in one vectorised call at their departure times.

Also here, because both the reference and the OMPL planner need them:
:class:`FreeSpace` (land and obstacles as seen at the planning depth, with a
safety margin), :func:`fillet_polyline` (round the corners with arcs the
vehicle can turn at its yaw-rate limit) and :func:`to_3d` (depth along the
path).

Units: metres, seconds, m/s, radians.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from models.vehicle import ground_speed
from planners.path.candidates import start_heading

__all__ = [
    "stencil",
    "angular_bound",
    "Grid",
    "FreeSpace",
    "edge_times",
    "LatticePath",
    "lattice_shortest_path",
    "current_speed_bound",
    "fillet_polyline",
    "relax_tight_corners",
    "heading_lead_in",
    "min_turn_radius",
    "to_3d",
    "polyline_length",
]


# --------------------------------------------------------------------------- stencil


def stencil(radius: int) -> np.ndarray:
    """Moves ``(i, j)`` with ``max(|i|, |j|) <= radius`` and ``gcd(i, j) = 1``,
    sorted by angle: an (M, 2) int array (radius 1: 8, 2: 16, 3: 32, 4: 48, 5: 80)."""
    r = int(radius)
    if r < 1:
        raise ValueError("stencil radius must be at least 1")
    moves = [(i, j) for i in range(-r, r + 1) for j in range(-r, r + 1)
             if (i or j) and math.gcd(i, j) == 1]
    moves.sort(key=lambda m: math.atan2(m[1], m[0]))
    return np.array(moves, dtype=int)


def angular_bound(offsets: np.ndarray) -> float:
    """Worst relative excess length of a lattice path over a straight segment
    in still water: ``1 / cos(gap / 2) - 1`` with ``gap`` the largest angle
    between neighbouring stencil directions (radius 4: 14.04 deg, 0.75 %;
    radius 5: 11.3 deg, 0.49 %). A lattice path is an upper bound on the
    optimum; the optimum is at least about lattice / (1 + bound)."""
    a = np.sort(np.arctan2(offsets[:, 1], offsets[:, 0]))
    gaps = np.diff(np.concatenate([a, a[:1] + 2 * math.pi]))
    return float(1.0 / math.cos(gaps.max() / 2) - 1.0)


# --------------------------------------------------------------------------- grid


@dataclass(frozen=True)
class Grid:
    """Nodes ``(x0 + i h, y0 + j h)`` for ``0 <= i < nx``, ``0 <= j < ny`` at depth z;
    node id ``j * nx + i``."""

    x0: float
    y0: float
    h: float
    nx: int
    ny: int
    z: float

    @classmethod
    def over(cls, bounds, h: float, z: float) -> "Grid":
        """The grid of spacing ``h`` (m) centred in the box ((x0, x1), (y0, y1), ...)."""
        (x0, x1), (y0, y1) = bounds[0], bounds[1]
        nx = int(math.floor((x1 - x0) / h + 1e-9)) + 1
        ny = int(math.floor((y1 - y0) / h + 1e-9)) + 1
        ox = x0 + 0.5 * ((x1 - x0) - (nx - 1) * h)
        oy = y0 + 0.5 * ((y1 - y0) - (ny - 1) * h)
        return cls(ox, oy, float(h), nx, ny, float(z))

    @property
    def n(self) -> int:
        return self.nx * self.ny

    def xy(self, ids=None) -> np.ndarray:
        """(len(ids), 2) node coordinates, m (all nodes by default)."""
        ids = np.arange(self.n) if ids is None else np.asarray(ids)
        return np.stack([self.x0 + (ids % self.nx) * self.h, self.y0 + (ids // self.nx) * self.h], axis=-1)

    def offset_pairs(self, di: int, dj: int):
        """(sources, targets) of every move (di, dj) that stays on the grid."""
        i0, i1 = max(0, -di), self.nx - max(0, di)
        j0, j1 = max(0, -dj), self.ny - max(0, dj)
        if i1 <= i0 or j1 <= j0:
            e = np.zeros(0, dtype=np.int64)
            return e, e
        J, I = np.mgrid[j0:j1, i0:i1]
        src = (J * self.nx + I).ravel().astype(np.int64)
        return src, src + dj * self.nx + di

    def near(self, p, radius_m: float) -> np.ndarray:
        """Ids of the nodes within ``radius_m`` of the point p (x, y)."""
        i0 = max(0, int(math.floor((p[0] - radius_m - self.x0) / self.h)))
        i1 = min(self.nx - 1, int(math.ceil((p[0] + radius_m - self.x0) / self.h)))
        j0 = max(0, int(math.floor((p[1] - radius_m - self.y0) / self.h)))
        j1 = min(self.ny - 1, int(math.ceil((p[1] + radius_m - self.y0) / self.h)))
        if i1 < i0 or j1 < j0:
            return np.zeros(0, dtype=np.int64)
        J, I = np.mgrid[j0:j1 + 1, i0:i1 + 1]
        ids = (J * self.nx + I).ravel().astype(np.int64)
        d = np.hypot(*(self.xy(ids) - np.asarray(p[:2], float)).T)
        return ids[d <= radius_m]


# --------------------------------------------------------------------------- free space


@dataclass
class FreeSpace:
    """Land and obstacles as the planners see them at one depth band.

    A point is free when its land signed distance is at least ``clearance_m +
    margin_m`` and it is at least ``clearance_m + margin_m`` outside every
    obstacle's inflated sphere (radius + k_sigma sigma), measured
    horizontally on the sphere's widest slice inside the depth band
    ``[z_lo, z_hi]`` (exact for a path at one depth, conservative otherwise).
    Moving obstacles are checked where they are at the given times.
    """

    problem: object
    margin_m: float = 2.0
    z_lo: float = 0.0
    z_hi: float = 0.0
    land_step_m: float = 5.0
    _discs: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        p = self.problem
        self.required_m = float(p.clearance_m + self.margin_m)
        obs = p.obstacles
        self.obstacles = obs if (obs is not None and len(obs)) else None
        self.moving = bool(self.obstacles is not None and self.obstacles.any_moving)
        t = p.terrain
        self.terrain = t if (t is not None and getattr(t, "has_land", True)) else None
        if self.terrain is not None:
            cs = getattr(self.terrain, "cell_size", None)
            if cs is not None:
                self.land_step_m = min(self.land_step_m, 0.5 * min(cs))
        if self.obstacles is not None:
            self._discs = self.discs_at(p.start_time_s)
        else:
            self._discs = np.zeros((0, 3))

    # ---------------------------------------------------------------- obstacles
    def discs_at(self, t: float) -> np.ndarray:
        """(K, 3): centre x, y and the horizontal radius (m) a path must stay out of,
        with the obstacles where they are at time t (s)."""
        if self.obstacles is None:
            return np.zeros((0, 3))
        st = self.obstacles.at(np.asarray(float(t)))
        c = np.asarray(st.centres, float).reshape(-1, 3)
        r = np.asarray(st.inflated_radius(self.problem.k_sigma), float).reshape(-1) + self.required_m
        dz = np.maximum(np.maximum(self.z_lo - c[:, 2], c[:, 2] - self.z_hi), 0.0)
        slice_r = np.sqrt(np.maximum(r * r - dz * dz, 0.0))
        keep = slice_r > 0
        return np.column_stack([c[keep, 0], c[keep, 1], slice_r[keep]])

    @property
    def discs(self) -> np.ndarray:
        """The static discs (obstacles at the problem's start time)."""
        return self._discs

    @staticmethod
    def _segment_disc_clear(a, b, discs) -> np.ndarray:
        """Whether segments a -> b (E, 2) miss every disc (K, 3): bool (E,)."""
        ok = np.ones(a.shape[0], dtype=bool)
        d = b - a
        dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
        for cx, cy, r in discs:
            wx = cx - a[:, 0]
            wy = cy - a[:, 1]
            s = np.clip((wx * d[:, 0] + wy * d[:, 1]) / dd, 0.0, 1.0)
            ex = wx - s * d[:, 0]
            ey = wy - s * d[:, 1]
            ok &= ex * ex + ey * ey >= r * r
        return ok

    # ---------------------------------------------------------------- land
    def land_sd(self, xy) -> np.ndarray:
        """Land signed distance (m) at points (..., 2); +inf without land."""
        xy = np.asarray(xy, float)
        if self.terrain is None:
            return np.full(xy.shape[:-1], np.inf)
        return np.asarray(self.terrain.signed_distance(xy), float)

    def _segment_land_clear(self, a, b, sd_a=None, sd_b=None) -> np.ndarray:
        """Whether segments a -> b (E, 2) keep ``required_m`` from land, sampled
        every ``land_step_m``; segments whose ends are far enough from land
        (signed distance is 1-Lipschitz) are accepted without sampling."""
        E = a.shape[0]
        if self.terrain is None or E == 0:
            return np.ones(E, dtype=bool)
        sd_a = self.land_sd(a) if sd_a is None else sd_a
        sd_b = self.land_sd(b) if sd_b is None else sd_b
        L = np.hypot(*(b - a).T)
        ok = np.minimum(sd_a, sd_b) >= self.required_m
        sure = ok & (np.minimum(sd_a, sd_b) - 0.5 * L - 1.5 * self.land_step_m >= self.required_m)
        todo = np.nonzero(ok & ~sure)[0]
        if todo.size:
            n = int(np.ceil(L[todo].max() / self.land_step_m)) + 1
            f = np.linspace(0.0, 1.0, n)
            pts = a[todo, None, :] + f[None, :, None] * (b[todo] - a[todo])[:, None, :]
            ok[todo] = (self.land_sd(pts) >= self.required_m).all(axis=-1)
        return ok

    # ---------------------------------------------------------------- public
    def points_free(self, xy, t=None) -> np.ndarray:
        """Whether points (E, 2) are free (obstacles at time t, default start)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        ok = self.land_sd(xy) >= self.required_m
        discs = self._discs if (t is None or not self.moving) else self.discs_at(t)
        for cx, cy, r in discs:
            ok &= (xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2 >= r * r
        return ok

    def segments_free(self, a, b, sd_a=None, sd_b=None) -> np.ndarray:
        """Whether the straight segments a -> b (E, 2) are free of land and of
        the discs (exact point-segment distance; moving obstacles where they
        are at the start time)."""
        a = np.asarray(a, float).reshape(-1, 2)
        b = np.asarray(b, float).reshape(-1, 2)
        ok = self._segment_land_clear(a, b, sd_a, sd_b)
        if len(self._discs):
            idx = np.nonzero(ok)[0]
            ok[idx] = self._segment_disc_clear(a[idx], b[idx], self._discs)
        return ok

    def segments_free_moving(self, a, b, t_a, t_b) -> np.ndarray:
        """Whether segments a -> b (E, 2), flown from time t_a to t_b (E,), keep
        clear of the obstacles, the moving ones where they are when the vehicle
        passes (static ones are judged too; the method is only called when some
        obstacle moves) — the shared exact clearance of
        :meth:`models.obstacles.Obstacles.path_clearance` (linear relative
        motion between the obstacles' tabulated times; no sampling), with the
        obstacles that cannot come within ``required_m`` culled."""
        a = np.asarray(a, float).reshape(-1, 2)
        b = np.asarray(b, float).reshape(-1, 2)
        if not self.moving or a.shape[0] == 0:
            return np.ones(a.shape[0], dtype=bool)
        z = 0.5 * (self.z_lo + self.z_hi)
        a3 = np.column_stack([a, np.full(len(a), z)])[None]
        b3 = np.column_stack([b, np.full(len(b), z)])[None]
        t_a = np.asarray(t_a, float).reshape(1, -1)
        t_b = np.asarray(t_b, float).reshape(1, -1)
        clr, _ = self.obstacles.path_clearance(a3, b3, t_a, t_b, self.problem.k_sigma, reach=self.required_m)
        return clr[0] >= self.required_m


# --------------------------------------------------------------------------- edge times


def edge_times(field_, speed: float, a: np.ndarray, b: np.ndarray, z: float, t_dep, n_sub: int,
               both: bool = False, frozen: bool = False, objective=None):
    """Crab time (s) of straight edges a -> b (E, 2) at depth z (m), departing at
    ``t_dep`` (s, scalar or (E,)), by the travel-time law on ``n_sub`` equal
    sub-pieces (current at each sub-piece's midpoint, at the time the vehicle
    is there: one pass for a steady field, two for an evolving one).

    ``frozen=True`` takes the current at the departure time along the whole
    edge (one pass, also for an evolving field). Returns (E,) times with
    ``inf`` where the current cannot be beaten; with ``both=True`` (steady or
    frozen only) also the times of the reverse edges b -> a, which use the
    same currents: ``(forward, backward)``.

    ``objective`` (steady or frozen only; issue 28): the least objective
    cost per metre as a function of the current along and across a piece
    (:func:`planners.path.speed_profile.best_rate_table`): each sub-piece is
    then flown at its own best speed and the edges' values are their
    objective costs (s), not times (a tabulated optimum: the lattice only
    picks the corridor).
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    E = a.shape[0]
    if E == 0:
        e = np.zeros(0)
        return (e, e) if both else e
    d = b - a
    L = np.hypot(d[:, 0], d[:, 1])
    safe = np.where(L > 0, L, 1.0)
    tan = np.zeros((E, 1, 3))
    tan[:, 0, 0] = d[:, 0] / safe
    tan[:, 0, 1] = d[:, 1] / safe
    frac = (np.arange(n_sub) + 0.5) / n_sub
    mid = np.empty((E, n_sub, 3))
    mid[..., 0] = a[:, None, 0] + frac[None, :] * d[:, None, 0]
    mid[..., 1] = a[:, None, 1] + frac[None, :] * d[:, None, 1]
    mid[..., 2] = z
    ds = (L / n_sub)[:, None]
    t_dep = np.broadcast_to(np.asarray(t_dep, float), (E,))

    def timed(c, sign):
        if objective is not None:
            return _objective_costs(c, sign * tan, ds, objective)
        g, ok, _ = ground_speed(np.broadcast_to(sign * tan, c.shape), c, speed)
        ok = ok | (ds == 0)
        dt = np.where(ok, ds / np.where(ok & (g > 0), g, 1.0), np.inf)
        return dt

    steady = bool(getattr(field_, "steady", True)) or frozen
    if steady:
        c = field_.velocity(mid, t_dep[:, None] if not np.all(t_dep == t_dep[0]) else float(t_dep[0]))
        fwd = timed(c, 1.0).sum(axis=1)
        if both:
            return fwd, timed(c, -1.0).sum(axis=1)
        return fwd
    if both:
        raise ValueError("both=True needs a steady field (or frozen=True)")
    # evolving field: first pass at still-water times, second at the times of the first
    t_mid = t_dep[:, None] + (frac[None, :] * L[:, None]) / speed
    dt = None
    for _ in range(2):
        c = field_.velocity(mid, t_mid)
        dt = timed(c, 1.0)
        fin = np.where(np.isfinite(dt), dt, ds / speed)
        t_mid = t_dep[:, None] + np.cumsum(fin, axis=1) - 0.5 * fin
    return dt.sum(axis=1)


def _objective_costs(c, tan, ds, per_metre):
    """The objective's cost (s) of sub-pieces of lengths ds along unit
    tangents ``tan`` in currents c, each at its best speed (inf: no speed in
    the range beats the current), by the least cost per metre ``per_metre``
    (c_par, c_perp) -> s/m."""
    c_par = np.einsum("...i,...i->...", c, np.broadcast_to(tan, c.shape))
    perp = c - c_par[..., None] * tan
    c_perp = np.sqrt(np.einsum("...i,...i->...", perp, perp))
    finite = np.isfinite(c_par) & np.isfinite(c_perp)
    dsb = np.broadcast_to(ds, c_par.shape)
    cost = per_metre(np.where(finite, c_par, 0.0), np.where(finite, c_perp, 0.0)) * dsb
    return np.where(dsb == 0, 0.0, np.where(finite, cost, np.inf))


#: lattice edges timed per vectorised block (the wall-clock cap is checked between blocks)
_BLOCK_EDGES = 40_000


def _check_deadline(deadline, what: str) -> None:
    if deadline is not None and deadline.expired():
        raise TimeoutError(f"the wall-clock cap ended {what}")


def current_speed_bound(field_, grid: Grid, t_range=(0.0, 0.0), n_times: int = 5, max_axis: int = 400) -> float:
    """Largest horizontal current speed (m/s) at the lattice nodes and the
    midpoints between them (at most ``max_axis`` points per axis, evenly
    spread, on big lattices) over a few times in t_range, plus 10 % (for the
    lower bound ``h / (V + c_max)`` of an edge's time)."""
    xs = grid.x0 + 0.5 * grid.h * np.arange(2 * grid.nx - 1)
    ys = grid.y0 + 0.5 * grid.h * np.arange(2 * grid.ny - 1)
    if len(xs) > max_axis:
        xs = np.linspace(xs[0], xs[-1], max_axis)
    if len(ys) > max_axis:
        ys = np.linspace(ys[0], ys[-1], max_axis)
    X, Y = np.meshgrid(xs, ys)
    pts = np.stack([X, Y, np.full_like(X, grid.z)], -1).reshape(-1, 3)
    ts = np.unique(np.linspace(t_range[0], t_range[1], n_times)) if getattr(field_, "steady", True) is False \
        else np.array([t_range[0]])
    best = 0.0
    for t in ts:
        c = field_.velocity(pts, float(t))
        best = max(best, float(np.nanmax(np.hypot(c[:, 0], c[:, 1]))))
    return 1.1 * best


# --------------------------------------------------------------------------- shortest path


@dataclass
class LatticePath:
    """A lattice solution: ``points`` (n, 2) m from start to goal, the
    lattice's own time estimate ``time_s`` (s), and the search's size."""

    points: np.ndarray
    time_s: float
    n_nodes: int
    n_edges: int
    mode: str
    h: float
    radius: int
    angular_bound: float
    seconds: float = 0.0
    info: dict = field(default_factory=dict)


def _n_sub(length_m: float, sub_m: float) -> int:
    return max(1, int(math.ceil(length_m / sub_m - 1e-9)))


def _connector_edges(grid: Grid, free: FreeSpace, p, radius_m, outgoing: bool):
    """Straight edges between point p and the free lattice nodes within radius_m:
    (node ids, node xy) of those whose segment is free."""
    ids = grid.near(p, radius_m)
    xy = grid.xy(ids)
    P = np.broadcast_to(np.asarray(p[:2], float), xy.shape)
    ok = free.segments_free(P, xy) if outgoing else free.segments_free(xy, P)
    return ids[ok], xy[ok]


def lattice_shortest_path(problem, h: float = 25.0, radius: int = 4, sub_m: float = 25.0,
                          margin_m: float = 2.0, deadline=None, time_dependent: bool | None = None) -> LatticePath | None:
    """Time-optimal path on the lattice of spacing ``h`` (m) with the stencil of
    ``radius``, at the start's depth, from ``problem.start`` to ``problem.goal``.

    ``time_dependent`` (default: when the field evolves or obstacles move)
    selects the time-dependent Dijkstra; False plans in the field frozen at
    the start time (with static obstacles where they are then). Returns None when the goal cannot be
    reached on the lattice. Raises TimeoutError when ``deadline`` (a
    running :class:`planners.base.Termination`) expires during the search (the steady
    lattice checks it between stencil moves).

    Where the speed is a decision or the objective weighs energy
    (:class:`models.energy.Objective`), the steady search's edges weigh the
    objective at each sub-piece's best speed, so it finds the objective's
    corridor (``time_s`` is then that objective, s); the time-dependent search
    stays the time-optimal one at the cruise speed.
    """
    import time as _time

    t_start = _time.perf_counter()
    lat = _Lattice(problem, h, radius, sub_m, margin_m, deadline)
    if time_dependent is None:
        time_dependent = (not getattr(lat.fld, "steady", True)) or lat.free.moving
    if not time_dependent:
        T_goal, pred, n_edges = _steady_dijkstra(lat)
    else:
        T_goal, pred, n_edges = _td_dijkstra(lat)
        T_goal -= lat.t0
    if not math.isfinite(T_goal):
        return None
    seq = [lat.g_id]
    while seq[-1] != lat.s_id:
        p = int(pred[seq[-1]])
        if p < 0:
            return None
        seq.append(p)
    seq.reverse()
    pts = [lat.S] + [lat.node_xy[v] for v in seq[1:-1]] + [lat.G]
    return LatticePath(points=np.array(pts), time_s=T_goal, n_nodes=lat.N + 2, n_edges=n_edges,
                       mode="time-dependent" if time_dependent else "steady", h=h, radius=radius,
                       angular_bound=angular_bound(lat.offs), seconds=_time.perf_counter() - t_start,
                       info=lat.info)


class _Lattice:
    """One lattice search's frame: the free space (with the margin), the grid
    of spacing h at the start's depth, the stencil, the field, the vehicle's
    speed V (m/s), the start time t0 (s), the start S and goal G (2,) m (ids
    ``s_id``, ``g_id`` after the N grid nodes), the nodes' positions and land
    distances, the connector edges of start and goal (radius ``r_conn`` m),
    whether the direct edge S -> G is free, the quadrature piece ``sub_m`` m,
    the deadline and the search's ``info``."""

    def __init__(self, problem, h: float, radius: int, sub_m: float, margin_m: float, deadline):
        self.V = float(problem.vehicle.speed)
        self.fld = problem.current
        self.z = float(problem.start[2])
        zs = (min(problem.start[2], problem.goal[2]), max(problem.start[2], problem.goal[2]))
        self.free = FreeSpace(problem, margin_m=margin_m, z_lo=zs[0], z_hi=zs[1])
        self.grid = Grid.over(problem.bounds, h, self.z)
        self.offs = stencil(radius)
        self.S = S = np.asarray(problem.start[:2], float)
        self.G = G = np.asarray(problem.goal[:2], float)
        self.t0 = float(problem.start_time_s)
        self.N = self.grid.n
        self.s_id, self.g_id = self.N, self.N + 1
        self.node_xy = self.grid.xy()
        self.node_sd = self.free.land_sd(self.node_xy)
        self.r_conn = radius * h * 1.0001
        self.sub_m, self.deadline = sub_m, deadline
        free = self.free
        self.start_ids, self.start_xy = _connector_edges(self.grid, free, S, self.r_conn, outgoing=True)
        self.goal_ids, self.goal_xy = _connector_edges(self.grid, free, G, self.r_conn, outgoing=False)
        self.direct_ok = bool(free.segments_free(S[None], G[None])[0])
        if not free.points_free(S[None])[0] or not free.points_free(G[None])[0]:
            # start or goal itself inside the margin: still connect them (the
            # margin is ours, the problem's clearance is judged by the evaluation)
            free_nomargin = FreeSpace(problem, margin_m=0.0, z_lo=zs[0], z_hi=zs[1])
            self.start_ids, self.start_xy = _connector_edges(self.grid, free_nomargin, S, self.r_conn, outgoing=True)
            self.goal_ids, self.goal_xy = _connector_edges(self.grid, free_nomargin, G, self.r_conn, outgoing=False)
        self.L_direct = float(np.hypot(*(G - S)))
        self.info = {"grid": [self.grid.nx, self.grid.ny], "h_m": h, "stencil": int(len(self.offs))}
        #: the steady search weighs edges by the objective at their best speeds (edge_times' ``objective``)
        self.objective = _edge_objective(problem, self.grid)


def _edge_objective(problem, grid: Grid):
    """The least objective cost per metre for :func:`edge_times` where the
    speed is a decision or the objective is not the time alone, tabulated up
    to the fastest current on the lattice at the start time; else None (edges
    timed at the cruise speed)."""
    veh, obj = problem.vehicle, problem.objective
    if not veh.decides_speed and (obj is None or obj.is_time):
        return None
    from planners.path.speed_profile import best_rate_table, speed_rate

    lo, hi = veh.speed_bounds
    t0 = float(problem.start_time_s)
    return best_rate_table(speed_rate(veh, obj), lo, hi, current_speed_bound(problem.current, grid, (t0, t0)), n=65)


def _steady_dijkstra(lat: _Lattice):
    """Dijkstra (scipy) on the lattice in the field frozen at the start time:
    (the goal's time s after the start, predecessors, edges)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rows, cols, data = _steady_edges(lat)
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    w = np.maximum(np.concatenate(data), 1e-12)
    A = csr_matrix((w, (r, c)), shape=(lat.N + 2, lat.N + 2))
    dist, pred = dijkstra(A, directed=True, indices=lat.s_id, return_predecessors=True)
    lat.info["dijkstra"] = "scipy.sparse.csgraph (steady)"
    return float(dist[lat.g_id]), pred, int(len(w))


def _steady_edges(lat: _Lattice):
    """The steady lattice's timed edges (rows, cols, times s, as lists of
    arrays): every free stencil move both ways (timed in blocks, the cap
    checked between them), the start's and the goal's connectors, the direct edge."""
    grid, free, fld, V, z, t0, sub_m = lat.grid, lat.free, lat.fld, lat.V, lat.z, lat.t0, lat.sub_m
    node_xy, node_sd, S, G = lat.node_xy, lat.node_sd, lat.S, lat.G
    rows, cols, data = [], [], []
    seen = set()
    for di, dj in lat.offs:
        if (-di, -dj) in seen:
            continue
        _check_deadline(lat.deadline, "building the steady lattice")
        seen.add((int(di), int(dj)))
        src_all, tgt_all = grid.offset_pairs(int(di), int(dj))
        n = _n_sub(grid.h * math.hypot(di, dj), sub_m)
        for at in range(0, src_all.size, _BLOCK_EDGES):  # blocks: the cap is checked between them
            _check_deadline(lat.deadline, "building the steady lattice")
            src, tgt = src_all[at:at + _BLOCK_EDGES], tgt_all[at:at + _BLOCK_EDGES]
            ok = free.segments_free(node_xy[src], node_xy[tgt], node_sd[src], node_sd[tgt])
            src, tgt = src[ok], tgt[ok]
            fwd, bwd = edge_times(fld, V, node_xy[src], node_xy[tgt], z, t0, n, both=True, frozen=True,
                                  objective=lat.objective)
            for a_, b_, w in ((src, tgt, fwd), (tgt, src, bwd)):
                m = np.isfinite(w)
                rows.append(a_[m])
                cols.append(b_[m])
                data.append(w[m])
    # connectors
    ws = edge_times(fld, V, np.broadcast_to(S, lat.start_xy.shape), lat.start_xy, z, t0,
                    _n_sub(lat.r_conn, sub_m), frozen=True, objective=lat.objective)
    wg = edge_times(fld, V, lat.goal_xy, np.broadcast_to(G, lat.goal_xy.shape), z, t0, _n_sub(lat.r_conn, sub_m),
                    frozen=True, objective=lat.objective)
    m = np.isfinite(ws)
    rows.append(np.full(int(m.sum()), lat.s_id))
    cols.append(lat.start_ids[m])
    data.append(ws[m])
    m = np.isfinite(wg)
    rows.append(lat.goal_ids[m])
    cols.append(np.full(int(m.sum()), lat.g_id))
    data.append(wg[m])
    if lat.direct_ok:
        wd = edge_times(fld, V, S[None], G[None], z, t0, _n_sub(lat.L_direct, sub_m), frozen=True,
                        objective=lat.objective)
        if np.isfinite(wd[0]):
            rows.append(np.array([lat.s_id]))
            cols.append(np.array([lat.g_id]))
            data.append(wd)
    return rows, cols, data


class _Labels:
    """The time-dependent search's labels: arrival times T (absolute s),
    predecessors, settled nodes, edges timed so far."""

    def __init__(self, lat: _Lattice, n_sub: int):
        self.lat, self.n_sub = lat, n_sub
        self.T = np.full(lat.N + 2, np.inf)
        self.pred = np.full(lat.N + 2, -1, dtype=np.int64)
        self.settled = np.zeros(lat.N + 2, dtype=bool)
        self.n_timed = 0

    def relax(self, src_nodes, a, b, tgt, t_dep) -> None:
        """Edges a -> b (k, 2) m from nodes ``src_nodes`` to ``tgt`` departing at
        ``t_dep`` (k,) s: the earliest arrival of each unsettled target wins
        (moving obstacles block an edge they meet)."""
        lat = self.lat
        if len(tgt) == 0:
            return
        w = edge_times(lat.fld, lat.V, a, b, lat.z, t_dep, self.n_sub)
        cand = t_dep + w
        if lat.free.moving:
            ok = lat.free.segments_free_moving(a, b, t_dep, np.where(np.isfinite(cand), cand, t_dep))
            cand = np.where(ok, cand, np.inf)
        self.n_timed += len(tgt)
        m = np.isfinite(cand) & ~self.settled[tgt]
        if not m.any():
            return
        tgt, cand, src_nodes = tgt[m], cand[m], src_nodes[m]
        order = np.lexsort((cand, tgt))
        tgt, cand, src_nodes = tgt[order], cand[order], src_nodes[order]
        first = np.ones(len(tgt), dtype=bool)
        first[1:] = tgt[1:] != tgt[:-1]
        tgt, cand, src_nodes = tgt[first], cand[first], src_nodes[first]
        better = cand < self.T[tgt]
        self.T[tgt[better]] = cand[better]
        self.pred[tgt[better]] = src_nodes[better]


def _static_moves(lat: _Lattice) -> np.ndarray:
    """(N, M) bool: the stencil moves from each node that land and static
    obstacles leave free (moving obstacles are judged per departure time)."""
    grid, free, node_xy, node_sd = lat.grid, lat.free, lat.node_xy, lat.node_sd
    static_ok = np.zeros((lat.N, len(lat.offs)), dtype=bool)
    for k, (di, dj) in enumerate(lat.offs):
        _check_deadline(lat.deadline, "building the time-dependent lattice")
        src, tgt = grid.offset_pairs(int(di), int(dj))
        if src.size:
            static_ok[src, k] = free.segments_free(node_xy[src], node_xy[tgt], node_sd[src], node_sd[tgt]) \
                if not free.moving else free._segment_land_clear(node_xy[src], node_xy[tgt], node_sd[src],
                                                                 node_sd[tgt])
    return static_ok


def _td_dijkstra(lat: _Lattice):
    """Time-dependent Dijkstra in time buckets (see the module docstring).
    Returns (arrival time at the goal (absolute s), predecessors, edges timed)."""
    grid, offs, N, G, node_xy = lat.grid, lat.offs, lat.N, lat.G, lat.node_xy
    static_ok = _static_moves(lat)
    move_id = offs[:, 1] * grid.nx + offs[:, 0]
    lengths = grid.h * np.hypot(offs[:, 0], offs[:, 1])
    labels = _Labels(lat, _n_sub(float(lengths.max()), lat.sub_m))
    horizon = lat.t0 + 4.0 * max(lat.L_direct, grid.h) / lat.V + 600.0
    c_max = current_speed_bound(lat.fld, grid, (lat.t0, horizon))
    delta = 0.999 * grid.h / (lat.V + c_max)
    lat.info["bucket_s"] = delta
    T, settled = labels.T, labels.settled
    T[lat.s_id] = lat.t0
    goal_src = np.full(N, -1, dtype=np.int64)
    goal_src[lat.goal_ids] = np.arange(len(lat.goal_ids))
    # the start: connectors and the direct edge
    settled[lat.s_id] = True
    labels.relax(np.full(len(lat.start_ids), lat.s_id), np.broadcast_to(lat.S, lat.start_xy.shape), lat.start_xy,
                 lat.start_ids, np.full(len(lat.start_ids), lat.t0))
    if lat.direct_ok:
        labels.relax(np.array([lat.s_id]), lat.S[None], G[None], np.array([lat.g_id]), np.array([lat.t0]))
    lattice_T = T[:N]
    lattice_settled = settled[:N]
    while True:
        _check_deadline(lat.deadline, "the time-dependent lattice search")
        open_T = np.where(lattice_settled, np.inf, lattice_T)
        t_min = float(open_T.min())
        if not math.isfinite(t_min) or t_min >= T[lat.g_id]:
            break
        F = np.nonzero(open_T < t_min + delta)[0]
        settled[F] = True
        # lattice moves of the bucket
        fi, ki = np.nonzero(static_ok[F])
        src = F[fi]
        tgt = src + move_id[ki]
        labels.relax(src, node_xy[src], node_xy[tgt], tgt, T[src])
        # edges into the goal
        m = goal_src[F] >= 0
        if m.any():
            src = F[m]
            a = node_xy[src]
            labels.relax(src, a, np.broadcast_to(G, a.shape), np.full(len(src), lat.g_id), T[src])
    lat.info["dijkstra"] = "time-dependent label-setting (FIFO)"
    return float(T[lat.g_id]), labels.pred, labels.n_timed


# --------------------------------------------------------------------------- polylines


def polyline_length(points) -> float:
    p = np.asarray(points, float)
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=-1)))


def min_turn_radius(speed: float, max_current: float, max_yaw_rate: float, factor: float = 1.1) -> float:
    """Smallest turn radius (m) a track may have so that the yaw rate at the
    fastest possible ground speed ``V + |c|max`` stays below the limit (rad/s),
    with a safety factor (the planners pass ``V`` plus the problem's corner
    margin, :attr:`planners.problems.PathProblem.corner_margin_m_s`, at which the verdict judges corners)."""
    return factor * (speed + max_current) / max_yaw_rate


def fillet_polyline(points, radius_m: float, step_m: float = 5.0, arc_step_rad: float = math.radians(3.0),
                    lead_in: bool = False):
    """Round the corners of a polyline (n, 2) with circular arcs of radius
    ``radius_m`` (m, shrunk where a segment is too short for it: a corner may
    use half of each adjacent segment) and sample it densely: straight parts
    every ``step_m`` m, arcs every ``arc_step_rad``. ``lead_in``: the first
    segment is a straight lead-in along the vehicle's heading (no corner at
    its start), so the first corner may use all of it. Start and goal stay
    exact. Returns (m, 2)."""
    P = np.asarray(points, float)
    keep = np.ones(len(P), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(P, axis=0), axis=-1) > 1e-9
    P = P[keep]
    if len(P) < 3:
        return _densify(P, step_m)
    seg = np.diff(P, axis=0)
    seglen = np.linalg.norm(seg, axis=-1)
    u = seg / seglen[:, None]
    out = [P[0]]
    for i in range(1, len(P) - 1):
        u0, u1 = u[i - 1], u[i]
        cosang = min(max(float(u0[0] * u1[0] + u0[1] * u1[1]), -1.0), 1.0)
        theta = math.acos(cosang)  # turn angle
        if theta < 1e-6:
            out.append(P[i])
            continue
        d = radius_m * math.tan(theta / 2)
        dmax = min(seglen[i - 1] if (lead_in and i == 1) else 0.5 * seglen[i - 1], 0.5 * seglen[i])
        if theta > math.radians(179.0):
            out.append(P[i])
            continue
        d = min(d, dmax)
        R = d / math.tan(theta / 2)
        a = P[i] - d * u0
        b = P[i] + d * u1
        cross = u0[0] * u1[1] - u0[1] * u1[0]
        nrm = np.array([-u0[1], u0[0]]) * (1.0 if cross > 0 else -1.0)
        centre = a + R * nrm
        phi0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
        k = max(2, int(math.ceil(theta / arc_step_rad)) + 1)
        sgn = 1.0 if cross > 0 else -1.0
        ang = phi0 + sgn * np.linspace(0.0, theta, k)
        arc = centre + R * np.column_stack([np.cos(ang), np.sin(ang)])
        arc[0], arc[-1] = a, b
        out.extend(arc)
    out.append(P[-1])
    return _densify(np.array(out), step_m)


def relax_tight_corners(points, radius_m: float, segments_ok, max_rounds: int = 50,
                        lead_in: bool = False) -> np.ndarray:
    """Drop polyline vertices (n, 2) whose corner cannot be rounded with
    ``radius_m`` (m) inside half of each adjacent segment (a short segment
    next to a sharp turn, typically at the start or goal), where the straight
    segment that replaces the corner is free (``segments_ok(a, b)`` on (E, 2)
    arrays -> bool (E,)). ``lead_in``: the first segment is a straight
    lead-in along the vehicle's heading: its end is kept, its corner may use
    all of it, and when that corner is still too tight the vertex after it
    goes instead. Returns the new polyline."""
    P = np.asarray(points, float)
    for _ in range(max_rounds):
        if len(P) < 3:
            break
        seg = np.diff(P, axis=0)
        L = np.linalg.norm(seg, axis=-1)
        u = seg / np.maximum(L, 1e-12)[:, None]
        cosang = np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0)
        with np.errstate(divide="ignore"):  # tan(theta / 2) = sqrt((1 - cos) / (1 + cos)), inf at a U-turn (numpy's
            # arccos and tan round by the CPU: sqrt is exact)
            need = radius_m * np.sqrt((1.0 - cosang) / (1.0 + cosang))
        room = 0.5 * np.minimum(L[:-1], L[1:])
        if lead_in:
            room[0] = min(L[0], 0.5 * L[1])
        tight = np.nonzero(need > room + 1e-9)[0] + 1
        if lead_in and tight.size and tight[0] == 1:
            # the lead-in's end stays: the vertex after it goes (never the goal)
            tight = np.concatenate([[2], tight[1:]]) if len(P) > 3 else tight[1:]
            tight = np.unique(tight)
        if tight.size == 0:
            break
        ok = segments_ok(P[tight - 1], P[tight + 1])
        cand = tight[ok]
        if cand.size == 0:
            break
        drop = [int(cand[0])]  # never two neighbours at once
        for i in cand[1:]:
            if i > drop[-1] + 1:
                drop.append(int(i))
        P = np.delete(P, drop, axis=0)
    return P


def heading_lead_in(problem, free, turn_r: float):
    """A polyline planner's start on the move (``problem.start_velocity``; the
    lattice reference and OMPL plan from the lead-in's end and prepend the
    start): a straight lead-in along the heading, long enough for the
    polyline's first corner (rounded with the turn radius ``turn_r``, m) to
    be flown after it when that corner
    turns towards the goal (``turn_r (1 + tan(theta / 2))``, theta the
    heading's angle to the goal, at most 150 deg; two turn radii at
    least); None at rest, or where the lead-in is not free or would pass
    the goal (``free``: a :class:`FreeSpace` without extra margin). Returns
    (the problem from the lead-in's end, at rest there, the start (2,) m)."""
    h = start_heading(problem)
    if h is None:
        return None
    to_goal = problem.goal[:2] - problem.start[:2]
    theta = abs(math.atan2(h[0] * to_goal[1] - h[1] * to_goal[0], h[0] * to_goal[0] + h[1] * to_goal[1]))
    L = turn_r * max(2.0, 1.0 + math.tan(0.5 * min(theta, math.radians(150.0))))
    q = problem.start + L * h
    (x0, x1), (y0, y1), _ = problem.bounds
    if L >= 0.5 * problem.distance_m or not (x0 <= q[0] <= x1 and y0 <= q[1] <= y1):
        return None
    a, b = problem.start[None, :2], q[None, :2]
    if not (free.points_free(b)[0] and free.segments_free(a, b)[0]):
        return None
    g = max(float(np.hypot(*problem.start_velocity[:2])), 0.1 * problem.vehicle.speed)
    return replace(problem, start=q, start_time_s=problem.start_time_s + L / g, start_velocity=None,
                   start_run_m=math.inf), problem.start[:2].copy()


def _densify(P, step_m: float):
    """Insert points so that no piece is longer than step_m (m)."""
    P = np.asarray(P, float)
    if len(P) < 2:
        return P
    out = [P[:1]]
    for a, b in zip(P[:-1], P[1:]):
        L = math.dist(a, b)
        if L <= 1e-12:
            continue
        n = max(1, int(math.ceil(L / step_m)))
        f = (np.arange(1, n + 1) / n)[:, None]
        out.append(a + f * (b - a))
    return np.concatenate(out)


def to_3d(xy, z_start: float, z_goal: float) -> np.ndarray:
    """Lift a 2-D track (m, 2) to (m, 3): depth linear in arc length from
    z_start to z_goal (m)."""
    xy = np.asarray(xy, float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=-1))])
    f = s / s[-1] if s[-1] > 0 else np.zeros_like(s)
    return np.column_stack([xy, z_start + f * (z_goal - z_start)])
