"""The operation network of the paper's eq. 1: waypoints, edges, tasks and weights.

N waypoints drawn uniformly in the area (x, y) and the depth band (z), never
on land; every pair of waypoints is joined by an (undirected) edge q_ij with
its straight distance d_ij (m) and the still-water time estimate
t_ij = d_ij / V (s). ``tasks`` edges carry a task whose integer weight is drawn
in ``weight_range``; edges without a task weigh 1 (the paper). Nodes are
indexed from 0 inside; the paper and the user interface number them from 1.
"""
from __future__ import annotations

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
    ) -> "OperationNetwork":
        """Draw a network (eq. 1). Waypoints on land, closer than
        ``clearance_m`` to it, or in water cut off from the main body of
        water (a lagoon) are drawn again, and so are waypoints inside a
        ``keep_out`` sphere ((centre (3,), radius) pairs, m: known obstacles
        with their uncertainty), which no safe path could reach."""
        if n_waypoints < 2:
            raise ValueError("a network needs at least 2 waypoints")
        n_edges = n_waypoints * (n_waypoints - 1) // 2
        if not 0 <= n_tasks <= n_edges:
            raise ValueError(f"network.tasks must be between 0 and {n_edges}")
        pts = np.empty((0, 3))
        for _ in range(1000):
            need = n_waypoints - len(pts)
            if need <= 0:
                break
            cand = np.column_stack([
                rng.uniform(*x_range, 4 * need),
                rng.uniform(*y_range, 4 * need),
                rng.uniform(*depth_range, 4 * need),
            ])
            if terrain is not None and terrain.has_land:
                cand = cand[terrain.in_main_water(cand[:, :2], clearance_m)]
            for centre, radius in keep_out:
                cand = cand[np.linalg.norm(cand - np.asarray(centre, float), axis=1) > radius]
            pts = np.vstack([pts, cand[:need]])
        if len(pts) < n_waypoints:
            raise ValueError("could not place the waypoints in water: the area is (almost) all land")
        W = np.ones((n_waypoints, n_waypoints))
        np.fill_diagonal(W, 0.0)
        T = np.zeros_like(W, dtype=bool)
        iu, ju = np.triu_indices(n_waypoints, 1)
        pick = rng.choice(len(iu), size=n_tasks, replace=False)
        lo, hi = weight_range
        w = rng.integers(int(lo), int(hi) + 1, size=n_tasks)
        W[iu[pick], ju[pick]] = w
        W[ju[pick], iu[pick]] = w
        T[iu[pick], ju[pick]] = True
        T[ju[pick], iu[pick]] = True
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
