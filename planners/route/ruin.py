"""Ruin-and-recreate kicks: change *which* nodes a route visits, a region at a time.

On large orienteering graphs the routes a colony ends with are usually
optimal for the tour moves (2-opt, or-opt, the segment exchange); what is
left is node selection. The kicks of :func:`planners.route.moves.perturb` add
or drop nodes scattered over the route; the two kicks here work on a spatial
cluster instead (a large-neighbourhood search, as the drop-and-add moves of
EA4OP and the ILS of Vansteenwegen et al. for the orienteering problem):

- :func:`cluster_swap`: put a cluster of unvisited nodes (a random unvisited
  node and its nearest unvisited neighbours) into the route beyond the budget,
  each at its cheapest edge, shorten the route by 2-opt (and the segment
  exchange), then drop nodes, the smallest (lost gain) / (saved time) first,
  until it fits: a region of the route is traded for the new cluster when
  that pays;
- :func:`cluster_ruin`: remove a cluster of visited nodes (a random visited
  node and its nearest visited neighbours) and fill the freed time by
  best-ratio insertion of *other* nodes first (the removed ones may come back
  in the local search that follows).

Both return a feasible route (the input when nothing changed); the caller
runs the local search on it. They depend only on the route, the problem and
the generator's draws. Times are the problem's (s).
"""
from __future__ import annotations

import math

import numpy as np

from planners.route import moves, three_opt
from planners.route.data import RouteData, is_feasible

__all__ = ["cluster_swap", "cluster_ruin", "ruin_kick", "KERNELS"]

#: the :data:`planners.route.moves.LOCAL_SEARCH_KERNELS` the kicks run (granular 2-opt and
#: insertion, the segment exchange, the drop), for a planner's warm-up
KERNELS = frozenset({"plain", "granular", "exchange"})


def _cluster(data: RouteData, centre: int, pool: np.ndarray, size: int) -> np.ndarray:
    """``centre`` and the ``size - 1`` nodes of ``pool`` nearest to it (T both ways; ties by index)."""
    others = pool[pool != centre]
    d = data.T[centre, others] + data.T[others, centre]
    near = others[np.argsort(d, kind="stable")[:max(0, size - 1)]]
    return np.concatenate(([centre], near)).astype(np.int64)


def _insert_cheapest(data: RouteData, route: list[int], nodes) -> list[int]:
    """Insert ``nodes`` one after another, each at the edge where it adds the least time
    (the budget ignored; an edge that is not allowed is never chosen)."""
    r = list(route)
    T = data.T
    for u in nodes:
        ra = np.asarray(r)
        a, b = ra[:-1], ra[1:]
        with np.errstate(invalid="ignore"):
            added = T[a, u] + T[u, b] - T[a, b]
        added = np.where(np.isfinite(added), added, math.inf)
        q = int(np.argmin(added))
        if not math.isfinite(added[q]):
            continue
        r.insert(q + 1, int(u))
    return r


def cluster_swap(data: RouteData, route, rng: np.random.Generator, size: int) -> list[int]:
    """Trade part of the route for a cluster of ``size`` unvisited nodes (see the module docstring)."""
    r = [int(v) for v in route]
    taken = np.zeros(data.n, bool)
    taken[r] = True
    U = np.flatnonzero(data.free & ~taken & (data.P > 0))
    if U.size == 0 or len(r) < 2:
        return r
    nodes = _cluster(data, int(rng.choice(U)), U, size)
    grown = _insert_cheapest(data, r, nodes)
    if len(grown) == len(r):
        return r
    grown = moves.two_opt_granular(data, grown, limit=math.inf)
    grown = three_opt.segment_exchange(data, grown, limit=math.inf)
    out = moves.drop_until_feasible(data, grown)
    return out if is_feasible(data, out) else r


def cluster_ruin(data: RouteData, route, rng: np.random.Generator, size: int) -> list[int]:
    """Remove a cluster of ``size`` visited nodes and refill the freed time with other nodes
    by best-ratio insertion (see the module docstring)."""
    r = [int(v) for v in route]
    interior = np.asarray(r[1:-1], np.int64)
    if interior.size == 0:
        return r
    nodes = _cluster(data, int(rng.choice(interior)), interior, size)
    gone = np.zeros(data.n, bool)
    gone[nodes] = True
    keep = [v for i, v in enumerate(r) if i in (0, len(r) - 1) or not gone[v]]
    if not is_feasible(data, keep):  # times without the triangle inequality
        return r
    taken = np.zeros(data.n, bool)
    taken[keep] = True
    others = np.flatnonzero(data.free & ~taken & ~gone)
    return moves.insert_nodes(data, keep, candidates=others, granular=True)


def ruin_kick(data: RouteData, route, rng: np.random.Generator, strength: float) -> list[int]:
    """One ruin-and-recreate kick, a swap or a ruin with equal probability, of a cluster of
    about ``strength`` times the route's interior nodes (at least 2)."""
    interior = max(len(route) - 2, 1)
    size = max(2, int(round(strength * interior * rng.uniform(0.5, 1.5))))
    if rng.random() < 0.5:
        return cluster_swap(data, route, rng, size)
    return cluster_ruin(data, route, rng, size)
