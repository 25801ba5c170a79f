"""The compiled route problem and its evaluation, shared by the route planners.

Every route planner (``aco``, ``milp``, ``greedy``) works on a
:class:`RouteData`, the problem compiled into plain arrays:

- ``T`` (n, n): effective travel times, s; ``inf`` where an edge does not exist,
  is already used (``used_edges``) or is a self loop. For a closed tour the
  self loop of the start is 0: internally a closed tour is ``[s, ..., s]`` and
  the empty tour is ``[s, s]`` (exported as ``[s]``).
- ``W`` (n, n): weight collected on each directed traversal (0 where no edge).
- ``P`` (n,): node prizes, collected once per distinct node.

Scores and times computed here agree with :meth:`RouteProblem.route_score`,
:meth:`RouteProblem.route_time` and :meth:`RouteProblem.check_route` on valid
routes (the tests check that); every result is passed through
``check_route`` before it is returned (:func:`make_result`).

Also here: feasibility, shortest paths (:func:`dijkstra`), the smallest
feasible route, completing a partial route, the paper's mission cost (eq. 17),
warm starts and results. The local-search moves are in
:mod:`planners.route.moves`.
"""
from __future__ import annotations

import heapq
import math
import weakref
from dataclasses import dataclass

import numpy as np
from numba import njit

from planners.problems import RouteProblem, RouteResult, Status

__all__ = [
    "RouteData", "compile_problem", "dijkstra", "nearest", "smallest_per_row", "heavy_edges", "seq_time", "seq_score",
    "batch_time_score", "to_external", "to_internal", "is_feasible", "unreachable_message", "initial_route",
    "shortest_path", "complete_route", "mission_cost", "mission_cost_batch", "mission_cost_value",
    "warm_sequence", "make_result", "EPS", "NEAR_K", "np_sum", "edge_times", "route_time", "route_score",
]

EPS = 1e-9  # score / time comparisons


# =========================================================================== compiled problem


@dataclass
class RouteData:
    """A RouteProblem compiled to arrays (see the module docstring).

    T : (n, n) effective times, s (inf: not allowed); W : (n, n) weights;
    P : (n,) prizes; D : (n,) shortest time from each node to the end, s
    (inf: cannot reach it); budget : s; tol : feasibility tolerance, s (below
    the 1e-6 s of ``RouteProblem.check_route``, so internal feasibility implies a valid route).
    """

    n: int
    start: int
    end: int
    closed: bool
    budget: float
    T: np.ndarray
    W: np.ndarray
    P: np.ndarray
    D: np.ndarray
    symmetric: bool
    has_weights: bool
    tol: float
    heavy: np.ndarray | None = None  # (k, 2) directed edges whose weight exceeds the common one (tasks)
    near: np.ndarray | None = None  # (n, K) each node's K fastest successors (candidate lists)
    near_in: np.ndarray | None = None  # (n, K) each node's K fastest predecessors
    T_in: np.ndarray | None = None  # (n, n) T transposed, C-contiguous: T_in[b, u] = T[u, b] (rows read in order)

    @property
    def free(self) -> np.ndarray:
        """Nodes that may be inserted (every node except start and end)."""
        m = np.ones(self.n, bool)
        m[self.start] = m[self.end] = False
        return m


def dijkstra(T: np.ndarray, source: int, reverse: bool = False, forbidden=None) -> tuple[np.ndarray, np.ndarray]:
    """Shortest times from ``source`` (to it if ``reverse``) over finite entries
    of T, never through ``forbidden`` nodes; returns (dist, predecessor)."""
    n = T.shape[0]
    M = T.T if reverse else T
    dist = np.full(n, math.inf)
    pred = np.full(n, -1)
    blocked = np.zeros(n, bool) if forbidden is None else np.asarray(forbidden, bool).copy()
    dist[source] = 0.0
    done = np.zeros(n, bool)
    heap = [(0.0, source)]
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if blocked[u] and u != source:
            continue
        row = M[u]
        nd = d + row
        better = (nd < dist) & ~done & np.isfinite(row)
        better[u] = False
        for v in np.flatnonzero(better):
            dist[v] = nd[v]
            pred[v] = u
            heapq.heappush(heap, (float(nd[v]), int(v)))
    return dist, pred


#: compiled problems by the id of the (immutable) problem, while it lives: a planner that runs another one
#: on the same problem (milp's incumbent heuristic) compiles it once
_COMPILED: dict = {}


def compile_problem(problem: RouteProblem) -> RouteData:
    """Compile a (validated) problem into a :class:`RouteData` (cached while
    the problem object lives; RouteData is read-only to the planners)."""
    hit = _COMPILED.get(id(problem))
    if hit is not None and hit[0]() is problem:
        return hit[1]
    data = _compile(problem)
    _COMPILED[id(problem)] = (weakref.ref(problem), data)
    weakref.finalize(problem, _COMPILED.pop, id(problem), None)
    return data


def _compile(problem: RouteProblem) -> RouteData:
    n = problem.n
    A = problem.allowed
    T = np.where(A, problem.travel_time, math.inf)
    W = np.where(A, problem.edge_weight, 0.0)
    closed = problem.closed
    s, e = problem.start, problem.end
    if closed:
        T[s, s] = 0.0  # the empty tour [s, s] internally
        W[s, s] = 0.0
    finite = np.isfinite(T)
    Tf = np.where(finite, T, 0.0)
    # exactly symmetric (the common case, cheap to see) or within allclose's tolerance
    symmetric = bool(np.array_equal(finite, finite.T) and (np.array_equal(Tf, Tf.T) or np.allclose(Tf, Tf.T)))
    D, _ = dijkstra(np.where(np.eye(n, dtype=bool), math.inf, T), e, reverse=True)
    D[e] = 0.0
    budget = float(problem.time_budget_s)
    return RouteData(n=n, start=s, end=e, closed=closed, budget=budget, T=T, W=W,
                     P=problem.node_prize.astype(float), D=D, symmetric=symmetric,
                     has_weights=bool(np.any(W != 0)), tol=min(1e-9 * max(1.0, abs(budget)), 5e-7),
                     heavy=heavy_edges(W, T, s, e), near=nearest(T, NEAR_K),
                     near_in=nearest(T.T, NEAR_K), T_in=T if np.array_equal(T, T.T) else np.ascontiguousarray(T.T))


NEAR_K = 16  # candidate-list length of the exchange moves


def nearest(T: np.ndarray, k: int) -> np.ndarray:
    """(n, k) the k fastest successors of every node (ties by index, missing edges last)."""
    n = T.shape[0]
    M = T.copy()
    np.fill_diagonal(M, math.inf)
    k = max(1, min(k, n - 1)) if n > 1 else 1
    return smallest_per_row(M, k).astype(np.int64)


def smallest_per_row(M: np.ndarray, k: int) -> np.ndarray:
    """(n, k) the columns of each row's k smallest values of M (n, m), k <= m, ascending, ties by the lowest
    column (what a stable sort of the row gives; numpy's partition and unstable sorts order ties by the
    SIMD kernels the CPU has). By partition (linear), then sorted; a full stable sort of the row (n log n)
    only where ties straddle the k-th place."""
    part = np.argpartition(M, k - 1, axis=1)[:, :k]
    kth = np.take_along_axis(M, part, 1).max(axis=1, keepdims=True)
    ambiguous = np.flatnonzero(np.count_nonzero(M <= kth, axis=1) > k)
    part.sort(axis=1)
    order = np.take_along_axis(part, np.argsort(np.take_along_axis(M, part, 1), axis=1, kind="stable"), 1)
    if ambiguous.size:
        order[ambiguous] = np.argsort(M[ambiguous], axis=1, kind="stable")[:, :k]
    return order


def heavy_edges(W: np.ndarray, T: np.ndarray, s: int, e: int, cap: int = 400) -> np.ndarray:
    """Directed edges (u, v) between free nodes whose weight exceeds the smallest
    positive weight (the paper's tasks: other edges weigh 1), heaviest first, at most ``cap``."""
    pos = W[(W > 0) & np.isfinite(T)]
    if pos.size == 0:
        return np.zeros((0, 2), np.int64)
    base = pos.min()
    M = (W > base + EPS) & np.isfinite(T)
    M[[s, e], :] = False
    M[:, [s, e]] = False
    u, v = np.nonzero(M)
    order = np.argsort(-W[u, v], kind="stable")[:cap]
    return np.column_stack([u[order], v[order]]).astype(np.int64)


# =========================================================================== evaluation


# compiled sums: numpy's summation order, so that compiled and numpy evaluations agree bit for bit


@njit(cache=True)
def _pairwise_block(a, lo, n):
    """numpy's ``pairwise_sum_DOUBLE`` of a[lo:lo + n] for n <= 128 (8 accumulators)."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    m = n - (n % 8)
    while i < m:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def _pairwise(a, lo, n):
    """numpy's pairwise summation of a[lo:lo + n]: halves (cut at a multiple of 8)
    summed separately down to blocks of 128 (an explicit stack: numba cannot cache recursion)."""
    if n <= 128:
        return _pairwise_block(a, lo, n)
    depth = 64
    f_lo = np.empty(depth, np.int64)  # frames: a range longer than 128, split in two halves
    f_n = np.empty(depth, np.int64)
    f_left = np.empty(depth)  # the left half's sum once known
    f_right = np.zeros(depth, np.bool_)  # the right half is pending
    f_lo[0], f_n[0], sp = lo, n, 1
    while True:
        t = sp - 1
        n2 = f_n[t] // 2
        n2 -= n2 % 8
        c_lo = f_lo[t] + n2 if f_right[t] else f_lo[t]
        c_n = f_n[t] - n2 if f_right[t] else n2
        if c_n > 128:
            f_lo[sp], f_n[sp], f_right[sp] = c_lo, c_n, False
            sp += 1
            continue
        val = _pairwise_block(a, c_lo, c_n)
        while True:  # hand the sum up: a left half waits for its right half, a right half completes the frame
            t = sp - 1
            if not f_right[t]:
                f_left[t] = val
                f_right[t] = True
                break
            val = f_left[t] + val
            sp -= 1
            if sp == 0:
                return val


@njit(cache=True)
def np_sum(a):
    """``a.sum()`` of a 1-D float array, bit for bit as numpy computes it."""
    return 0.0 + _pairwise(a, 0, a.size)


@njit(cache=True)
def edge_times(T, r):
    """(L - 1,) times of the route's edges."""
    out = np.empty(r.size - 1)
    for i in range(r.size - 1):
        out[i] = T[r[i], r[i + 1]]
    return out


@njit(cache=True)
def route_time(T, r):
    """Time of a route (int64 nodes), s: :func:`seq_time` compiled."""
    if r.size < 2:
        return 0.0
    return np_sum(edge_times(T, r))


@njit(cache=True)
def route_score(P, W, r):
    """Score of a route (int64 nodes): :func:`seq_score` compiled."""
    if r.size == 0:
        return 0.0
    s = np_sum(P[np.unique(r)])
    if r.size >= 2:
        w = np.empty(r.size - 1)
        for i in range(r.size - 1):
            w[i] = W[r[i], r[i + 1]]
        s += np_sum(w)
    return s


def seq_time(data: RouteData, seq) -> float:
    """Time of an internal sequence, s (inf if it uses a forbidden edge)."""
    return float(route_time(data.T, np.asarray(seq, np.int64)))


def seq_score(data: RouteData, seq) -> float:
    """Score of an internal sequence: weights of its edges + prizes of its distinct nodes."""
    return float(route_score(data.P, data.W, np.asarray(seq, np.int64)))


def batch_time_score(data: RouteData, routes: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times and scores of many elementary internal routes at once.

    routes : (A, L) node indices, padded with anything after ``lengths``;
    lengths : (A,) number of nodes of each route (>= 2)."""
    A, L = routes.shape
    pos = np.arange(L)
    valid_node = pos[None, :] < lengths[:, None]
    valid_edge = pos[None, :-1] < (lengths[:, None] - 1)
    r = np.where(valid_node, routes, 0)
    a, b = r[:, :-1], r[:, 1:]
    t = np.where(valid_edge, data.T[a, b], 0.0).sum(1)
    w = np.where(valid_edge, data.W[a, b], 0.0).sum(1)
    p = np.where(valid_node, data.P[r], 0.0).sum(1)
    if data.closed:  # the start appears twice
        p -= data.P[data.start]
    return t, w + p


def to_external(data: RouteData, seq) -> list[int]:
    """Internal sequence -> RouteProblem sequence ([s, s] -> [s])."""
    seq = [int(v) for v in seq]
    if data.closed and len(seq) == 2 and seq[0] == seq[1] == data.start:
        return [data.start]
    return seq


def to_internal(data: RouteData, seq) -> list[int]:
    """RouteProblem sequence -> internal ([s] -> [s, s] for a closed tour)."""
    seq = [int(v) for v in seq]
    if data.closed and seq == [data.start]:
        return [data.start, data.start]
    return seq


def is_feasible(data: RouteData, seq) -> bool:
    """Elementary, starts/ends right, allowed edges, within the budget."""
    seq = list(seq)
    if len(seq) < 2 or seq[0] != data.start or seq[-1] != data.end:
        return False
    inner = seq[:-1] if data.closed else seq
    if len(set(inner)) != len(inner):
        return False
    return seq_time(data, seq) <= data.budget + data.tol


def shortest_path(data: RouteData, a: int, b: int, forbidden=None) -> tuple[list[int] | None, float]:
    """Fastest path a -> b avoiding ``forbidden`` nodes (bool mask), and its time."""
    T = data.T.copy()
    np.fill_diagonal(T, math.inf)
    dist, pred = dijkstra(T, a, forbidden=forbidden)
    if not math.isfinite(dist[b]):
        return None, math.inf
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    return path[::-1], float(dist[b])


def unreachable_message(data: RouteData) -> str | None:
    """Why no route exists (open paths only: the end is not reachable within the budget), or None."""
    if data.closed:
        return None  # the empty tour [start] is always valid
    d = data.D[data.start]
    if not math.isfinite(d):
        return "the end cannot be reached from the start over the allowed edges"
    if d > data.budget + data.tol:
        return f"the end cannot be reached within the budget: the fastest path takes {d:.6g} s > {data.budget:.6g} s"
    return None


def initial_route(data: RouteData) -> list[int] | None:
    """The smallest feasible route: [s, s] for a tour, the fastest path s -> e otherwise (None if too slow)."""
    if data.closed:
        return [data.start, data.start]
    path, t = shortest_path(data, data.start, data.end)
    if path is None or t > data.budget + data.tol:
        return None
    return path


def complete_route(data: RouteData, partial: list[int], time_s: float) -> list[int] | None:
    """Close a partial route (start ... u) to the end through unvisited nodes, or None."""
    u = partial[-1]
    e = data.end
    if u != e and math.isfinite(data.T[u, e]) and time_s + data.T[u, e] <= data.budget + data.tol:
        return partial + [e]
    forbidden = np.zeros(data.n, bool)
    forbidden[partial] = True
    forbidden[e] = False
    if data.closed:
        forbidden[data.start] = False
    path, t = shortest_path(data, u, e, forbidden=forbidden)
    if path is None or time_s + t > data.budget + data.tol:
        return None
    return partial + path[1:]


# =========================================================================== mission cost (eq. 17)


def mission_cost_value(time_s, budget_s: float, weight, tol: float = 0.0):
    """The paper's mission cost (eq. 17), made dimensionless (scalars or arrays):

    M = |T_M - T_total| / T_total + 1 / W_M  (+ 10 x the relative overrun if T_M > T_total)

    T_M (``time_s``): the route's time, T_total (``budget_s``): the time
    available, W_M (``weight``): the collected weight. Eq. 17 prints the
    weight term as sum(l_ij / w_ij) over the selected edges; taken literally
    that term grows with every edge the route adds and is smallest for the
    single edge start -> end, which contradicts the paper's own plans (8 tasks
    in Table 2); we therefore read it as the reciprocal of the collected
    weight, so that a lower cost means more weight and a mission time closer
    to the available time (eq. 3). Lower is better.
    """
    B = max(float(budget_s), 1e-12)
    t = np.asarray(time_s, float)
    c = np.abs(t - B) / B + 1.0 / np.maximum(np.asarray(weight, float), 1e-9)
    c = c + np.where(t > B + tol, 10.0 * (t - B) / B, 0.0)
    return float(c) if c.ndim == 0 else c


def mission_cost(data: RouteData, seq, time_s: float | None = None, score: float | None = None) -> float:
    """:func:`mission_cost_value` of a route of the compiled problem."""
    t = seq_time(data, seq) if time_s is None else time_s
    w = seq_score(data, seq) if score is None else score
    return mission_cost_value(t, data.budget, w, data.tol)


def mission_cost_batch(data: RouteData, times: np.ndarray, scores: np.ndarray) -> np.ndarray:
    """Vectorised :func:`mission_cost` for arrays of times and scores."""
    return mission_cost_value(times, data.budget, scores, data.tol)



# =========================================================================== warm start / result


def warm_sequence(problem: RouteProblem, data: RouteData, warm_start) -> list[int] | None:
    """An internal route from a previous result, if it (or its suffix from the
    current start, after a re-plan) is valid for this problem."""
    if warm_start is None:
        return None
    seq = [int(v) for v in (getattr(warm_start, "sequence", None) or [])]
    if not seq:
        return None
    cands = [seq]
    if problem.start in seq:
        cands.append(seq[seq.index(problem.start):])
    for c in cands:
        if all(0 <= v < problem.n for v in c) and problem.check_route(c) is None:
            return to_internal(data, c)
    return None


def make_result(problem: RouteProblem, data: RouteData, seq, status: Status, message: str = "", **kw) -> RouteResult:
    """A RouteResult for an internal sequence, checked with ``problem.check_route``.

    A sequence that fails the check is reported (status violating,
    feasible False) rather than hidden."""
    if seq is None:
        return RouteResult(status=status, message=message, **kw)
    ext = to_external(data, seq)
    why = problem.check_route(ext)
    res = RouteResult(status=status, message=message, sequence=ext, score=problem.route_score(ext),
                      time_s=problem.route_time(ext), feasible=why is None, **kw)
    if why is not None:
        res.status = Status.VIOLATING
        res.message = (message + "; " if message else "") + f"route check failed: {why}"
    return res
