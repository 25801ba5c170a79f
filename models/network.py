"""The operation network of the paper's eq. 1: waypoints, edges, tasks and weights.

N waypoints drawn uniformly in the area (x, y) and the depth band (z), never
on land (optionally a share of them within a given distance of land, to make
coastal missions); every pair of waypoints is joined by an (undirected) edge q_ij with
its straight distance d_ij (m) and the still-water time estimate
t_ij = d_ij / V (s). ``tasks`` edges carry a task whose integer weight is drawn
in ``weight_range``; edges without a task weigh 1 (the paper). Nodes are
indexed from 0 inside; the paper and the user interface number them from 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import networkx as nx
import numpy as np

__all__ = ["OperationNetwork"]


@dataclass
class OperationNetwork:
    """Waypoints and weighted edges.

    positions : (N, 3) m.
    weights : (N, N) symmetric edge weights (1 without a task, 0 on the diagonal).
    task : (N, N) symmetric bool, which edges carry a task.
    start, end : 0-based node indices of the mission's start and destination.
    """

    positions: np.ndarray
    weights: np.ndarray
    task: np.ndarray
    start: int = 0
    end: int = -1

    def __post_init__(self):
        self.positions = np.asarray(self.positions, float)
        n = len(self.positions)
        self.weights = np.asarray(self.weights, float)
        self.task = np.asarray(self.task, bool)
        if self.end < 0:
            self.end += n
        if not (0 <= self.start < n and 0 <= self.end < n):
            raise ValueError("network start/end must be node indices")

    @property
    def n(self) -> int:
        return len(self.positions)

    @property
    def distances(self) -> np.ndarray:
        """(N, N) straight 3-D distances d_ij, m."""
        d = self.positions[:, None, :] - self.positions[None, :, :]
        return np.sqrt((d * d).sum(-1))

    def straight_times(self, speed: float) -> np.ndarray:
        """(N, N) still-water times t_ij = d_ij / V (eq. 1), s."""
        return self.distances / speed

    def to_networkx(self) -> nx.Graph:
        """The network as a networkx Graph (nodes 0..N-1 with ``pos``; edges with
        ``distance_m``, ``weight`` and ``task``)."""
        g = nx.Graph()
        for i, p in enumerate(self.positions):
            g.add_node(i, pos=tuple(p), label=i + 1)
        d = self.distances
        iu, ju = np.triu_indices(self.n, 1)
        g.add_edges_from(
            (int(i), int(j), {"distance_m": float(d[i, j]), "weight": float(self.weights[i, j]),
                              "task": bool(self.task[i, j])})
            for i, j in zip(iu, ju)
        )
        return g

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        n_waypoints: int = 50,
        n_tasks: int = 30,
        weight_range=(2, 10),
        x_range=(0.0, 10000.0),
        y_range=(0.0, 10000.0),
        depth_range=(0.0, 100.0),
        terrain=None,
        clearance_m: float = 100.0,
        start: int = 0,
        end: int = -1,
        keep_out=(),
        near_land_fraction: float = 0.0,
        near_land_m: float = 1000.0,
    ) -> "OperationNetwork":
        """Draw a network (eq. 1). Waypoints on land, closer than
        ``clearance_m`` (m) to it, or in water cut off from the main body of
        water (a lagoon) are drawn again, and so are waypoints inside a
        ``keep_out`` sphere ((centre (3,), radius) pairs, m: known obstacles
        with their uncertainty), which no safe path could reach.

        ``near_land_fraction`` (0..1) of the waypoints (rounded up) are drawn
        within ``near_land_m`` (m) of land (the terrain's signed distance),
        still at least ``clearance_m`` from it; the others anywhere, as above;
        the two kinds are shuffled together. Ignored without land. With 0 (the
        default) the draw is exactly the uniform one. ValueError when the area
        cannot hold that many near-land waypoints."""
        has_land = terrain is not None and terrain.has_land
        _check_draw(n_waypoints, n_tasks, near_land_fraction, near_land_m, clearance_m, has_land)
        n_near = math.ceil(near_land_fraction * n_waypoints - 1e-9) if has_land else 0
        box = (x_range, y_range, depth_range)
        pts = _draw_waypoints(rng, n_waypoints, n_near, box, terrain if has_land else None, clearance_m, keep_out,
                              near_land_m, near_land_fraction)
        W, T = _draw_tasks(rng, n_waypoints, n_tasks, weight_range)
        return cls(pts, W, T, start=start, end=end)

    def describe(self) -> dict:
        iu, ju = np.nonzero(np.triu(self.task))
        return {
            "waypoints": [[float(v) for v in p] for p in self.positions],
            "start": self.start + 1,
            "end": self.end + 1,
            "tasks": [{"edge": [int(i) + 1, int(j) + 1], "weight": float(self.weights[i, j])}
                      for i, j in zip(iu, ju)],
        }


def _check_draw(n_waypoints: int, n_tasks: int, near_land_fraction: float, near_land_m: float, clearance_m: float,
                has_land: bool) -> None:
    """ValueError naming the first argument of :meth:`OperationNetwork.random` that cannot be drawn."""
    if n_waypoints < 2:
        raise ValueError("a network needs at least 2 waypoints")
    n_edges = n_waypoints * (n_waypoints - 1) // 2
    if not 0 <= n_tasks <= n_edges:
        raise ValueError(f"network.tasks must be between 0 and {n_edges}")
    if not 0.0 <= near_land_fraction <= 1.0:
        raise ValueError(f"network.near_land_fraction must be in [0, 1], got {near_land_fraction:g}")
    if has_land and near_land_fraction > 0 and near_land_m <= clearance_m:
        raise ValueError(f"near_land_m ({near_land_m:g} m) must exceed clearance_m ({clearance_m:g} m): no water "
                         "is both near land and clear of it")


def _draw_waypoints(rng: np.random.Generator, n_waypoints: int, n_near: int, box, terrain, clearance_m: float,
                    keep_out, near_land_m: float, near_land_fraction: float) -> np.ndarray:
    """(n_waypoints, 3) waypoints (m) in ``box`` (x, y, depth ranges): ``n_near`` of them within
    ``near_land_m`` of land, then the rest uniform, shuffled together when there are near ones; every
    one in the main water, ``clearance_m`` from land (``terrain`` None: no land) and outside the
    ``keep_out`` spheres."""
    x_range, y_range, depth_range = box

    def keep(cand: np.ndarray) -> np.ndarray:
        """The candidates (k, 3) a waypoint may take: main water, clear of land and keep-out spheres."""
        if terrain is not None:
            cand = cand[terrain.in_main_water(cand[:, :2], clearance_m)]
        for centre, radius in keep_out:
            cand = cand[np.linalg.norm(cand - np.asarray(centre, float), axis=1) > radius]
        return cand

    def uniform(k: int) -> np.ndarray:
        return np.column_stack([rng.uniform(*x_range, k), rng.uniform(*y_range, k), rng.uniform(*depth_range, k)])

    near = np.empty((0, 3))
    if n_near:
        sampler = _near_land_sampler(terrain, x_range, y_range, depth_range, clearance_m, near_land_m)
        if sampler is not None:
            near = _fill(n_near, lambda k: sampler(rng, k), keep)
        if len(near) < n_near:
            raise ValueError(
                f"could not place {n_near} of the {n_waypoints} waypoints (near_land_fraction = "
                f"{near_land_fraction:g}) within near_land_m = {near_land_m:g} m of land and at least "
                f"clearance_m = {clearance_m:g} m from it: {len(near)} fit; lower near_land_fraction or "
                "widen near_land_m")
    far = _fill(n_waypoints - n_near, uniform, keep)
    if len(far) < n_waypoints - n_near:
        raise ValueError("could not place the waypoints in water: the area is (almost) all land")
    pts = np.vstack([near, far])
    return pts[rng.permutation(n_waypoints)] if n_near else pts


def _draw_tasks(rng: np.random.Generator, n: int, n_tasks: int, weight_range):
    """(weights (n, n), task (n, n) bool): ``n_tasks`` distinct edges drawn with integer weights in
    ``weight_range``; the other edges weigh 1, the diagonal 0."""
    W = np.ones((n, n))
    np.fill_diagonal(W, 0.0)
    T = np.zeros_like(W, dtype=bool)
    iu, ju = np.triu_indices(n, 1)
    pick = rng.choice(len(iu), size=n_tasks, replace=False)
    lo, hi = weight_range
    w = rng.integers(int(lo), int(hi) + 1, size=n_tasks)
    W[iu[pick], ju[pick]] = w
    W[ju[pick], iu[pick]] = w
    T[iu[pick], ju[pick]] = True
    T[ju[pick], iu[pick]] = True
    return W, T


def _fill(n: int, draw, keep, rounds: int = 1000) -> np.ndarray:
    """Up to ``n`` points (n, 3): batches of ``draw(4 * missing)`` candidates
    filtered by ``keep``, at most ``rounds`` batches (fewer rows: no room)."""
    pts = np.empty((0, 3))
    for _ in range(rounds):
        need = n - len(pts)
        if need <= 0:
            break
        pts = np.vstack([pts, keep(draw(4 * need))[:need]])
    return pts


def _near_land_sampler(terrain, x_range, y_range, depth_range, clearance_m: float, near_land_m: float):
    """A function ``draw(rng, k)`` of ``k`` candidate points (<= k rows, (., 3),
    m) uniform over the water band ``clearance_m < distance to land <=
    near_land_m`` of the area, or None when no cell touches the band: a random
    cell of the terrain's signed-distance grid whose centre is within half a
    cell diagonal of the band (the distance is 1-Lipschitz, so every band point
    lies in such a cell), a uniform point in it, kept when it lies in the area
    within ``near_land_m`` of land (the lower bound is the caller's filter)."""
    sd = terrain.signed_distance_grid
    xs, ys = terrain.x_grid, terrain.y_grid
    dx, dy = terrain.cell_size
    half = 0.5 * math.hypot(dx, dy)
    band = (sd > clearance_m - half) & (sd <= near_land_m + half)
    band &= ((ys >= y_range[0] - dy) & (ys <= y_range[1] + dy))[:, None]
    band &= ((xs >= x_range[0] - dx) & (xs <= x_range[1] + dx))[None, :]
    jj, ii = np.nonzero(band)
    if not len(jj):
        return None

    def draw(rng: np.random.Generator, k: int) -> np.ndarray:
        cell = rng.integers(len(jj), size=k)
        cand = np.column_stack([xs[ii[cell]] + rng.uniform(-0.5 * dx, 0.5 * dx, k),
                                ys[jj[cell]] + rng.uniform(-0.5 * dy, 0.5 * dy, k),
                                rng.uniform(*depth_range, k)])
        inside = ((cand[:, 0] >= x_range[0]) & (cand[:, 0] <= x_range[1])
                  & (cand[:, 1] >= y_range[0]) & (cand[:, 1] <= y_range[1]))
        cand = cand[inside]
        return cand[terrain.signed_distance(cand) <= near_land_m]

    return draw
