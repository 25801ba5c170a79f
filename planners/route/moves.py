"""Local-search moves on a compiled route problem (:class:`planners.route.data.RouteData`).

Every move keeps the route feasible (time within the budget) and returns the
improved route:

- :func:`two_opt`: reverse a segment (asymmetric times handled exactly);
- :func:`or_opt`: move a segment of 1-3 nodes elsewhere (reversed too when
  times are symmetric);
- :func:`insert_nodes`: best-ratio insertion of unvisited nodes
  (gain / added time) while the budget allows;
- :func:`insert_pairs`: insert a heavy edge (a task on an edge) with both ends;
- :func:`replace_nodes`: exchanges - drop a segment of 1-2 nodes and put an
  unvisited node or a heavy edge in the gap (candidate lists: each end's
  ``NEAR_K`` nearest nodes), or drop a node and insert another elsewhere;
- :func:`local_search`: the moves above until none improves (or the deadline);
- :func:`perturb`: kicks for iterated local search: drop a random segment or
  random nodes, or :func:`add_drop` (add nodes beyond the budget, shorten with
  2-opt, :func:`drop_until_feasible`).

Moves accept a change when it raises the score, or keeps the score and
shortens the route (lexicographic (score, -time)).

The moves are compiled (numba): each move's whole loop is one call. Every
sum is taken in numpy's order (:func:`planners.route.data.np_sum` reproduces ``ndarray.sum``),
so the decisions - and the routes - are the same as a numpy evaluation of the
same formulas. ``deadline`` is only a cap: :func:`local_search` stops between
rounds when ``deadline.expired()``; nothing else depends on time.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from planners.route import three_opt
from planners.route.data import (
    EPS,
    RouteData,
    edge_times,
    is_feasible,
    np_sum,
    route_time,
    seq_score,
    seq_time,
)

__all__ = [
    "two_opt", "or_opt", "insert_nodes", "insert_pairs", "replace_nodes", "local_search", "perturb", "add_drop",
    "drop_until_feasible", "unvisited",
]

SMALL_INSERT = 4096  # |unvisited| x |route| up to which insertion re-evaluates everything
_INF = math.inf
_EMPTY_PAIRS = np.zeros((0, 2), np.int64)

# =========================================================================== compiled helpers


@njit(cache=True, inline="always")
def _ratio(dt, ds, slack, floor):
    """Gain per added second of an insertion, -inf if it does not fit or gains nothing."""
    if math.isfinite(dt) and dt <= slack and ds > EPS:
        return ds / max(dt, floor)
    return -_INF


@njit(cache=True)
def _insert_at(r, q, nodes):
    """r with ``nodes`` inserted after position q."""
    k = nodes.size
    out = np.empty(r.size + k, np.int64)
    out[:q + 1] = r[:q + 1]
    out[q + 1:q + 1 + k] = nodes
    out[q + 1 + k:] = r[q + 1:]
    return out


@njit(cache=True)
def _stable_order(primary, secondary):
    """Indices sorted by (primary, secondary, index) ascending (a stable two-key sort)."""
    idx = np.argsort(secondary, kind="mergesort")
    return idx[np.argsort(primary[idx], kind="mergesort")]


# =========================================================================== 2-opt


@njit(cache=True, inline="always")
def _edge_weights(W, r):
    """(L - 1,) weights of the route's edges."""
    out = np.empty(r.size - 1)
    for i in range(r.size - 1):
        out[i] = W[r[i], r[i + 1]]
    return out


@njit(cache=True, inline="always")
def _reversal_sums(T, W, r, tf, wf, symmetric, has_weights):
    """Prefix sums over the route that price a segment reversal in O(1): count of
    missing backward edges, backward and forward times, backward and forward weights."""
    L = r.size
    inf_b = np.zeros(L, np.int64)
    Fb = np.zeros(L)
    Ff = np.zeros(L)
    Wb = np.zeros(L)
    Wf = np.zeros(L)
    for i in range(L - 1):
        if not symmetric:
            tb = T[r[i + 1], r[i]]
            fin = math.isfinite(tb)
            inf_b[i + 1] = inf_b[i] + (0 if fin else 1)
            Fb[i + 1] = Fb[i] + (tb if fin else 0.0)
            Ff[i + 1] = Ff[i] + tf[i]
        if has_weights:
            Wb[i + 1] = Wb[i] + W[r[i + 1], r[i]]
            Wf[i + 1] = Wf[i] + wf[i]
    return inf_b, Fb, Ff, Wb, Wf


@njit(cache=True, inline="always")
def _reversal_delta(T, W, r, tf, wf, inf_b, Fb, Ff, Wb, Wf, i, j, symmetric, has_weights):
    """(dt, ds) of reversing r[i + 1 .. j] (new edges r[i] -> r[j], r[i + 1] -> r[j + 1])
    from the prefix sums of :func:`_reversal_sums`; dt is inf when a backward edge is missing."""
    a, b, c, d = r[i], r[i + 1], r[j], r[j + 1]
    dt = T[a, c] + T[b, d] - tf[i] - tf[j]
    ds = W[a, c] + W[b, d] - wf[i] - wf[j]
    if not symmetric:
        if inf_b[j] - inf_b[i + 1] > 0:
            dt = dt + _INF
        else:
            dt = dt + ((Fb[j] - Fb[i + 1]) - (Ff[j] - Ff[i + 1]))
    if has_weights:
        ds = ds + (Wb[j] - Wb[i + 1]) - (Wf[j] - Wf[i + 1])
    if math.isnan(dt):
        dt = _INF
    return dt, ds


@njit(cache=True)
def _two_opt(r, T, W, symmetric, has_weights, limit, max_passes):
    r = r.copy()
    L = r.size
    for _ in range(max_passes):
        tf = edge_times(T, r)
        wf = _edge_weights(W, r)
        time_now = np_sum(tf)
        if L < 4:
            break
        inf_b, Fb, Ff, Wb, Wf = _reversal_sums(T, W, r, tf, wf, symmetric, has_weights)
        npairs = (L - 3) * (L - 2) // 2
        mi = np.empty(npairs, np.int64)
        mj = np.empty(npairs, np.int64)
        mdt = np.empty(npairs)
        mds = np.empty(npairs)
        n_free = 0
        gain_best = -1  # the best gain move (used when no free move exists): i * L + j, -ds, dt
        g_negds, g_dt = 0.0, 0.0
        for i in range(L - 3):  # the O(L^2) loop: _reversal_delta written out (a call, even inlined, doubles it)
            a, b = r[i], r[i + 1]
            for j in range(i + 2, L - 1):
                c, d = r[j], r[j + 1]
                dt = T[a, c] + T[b, d] - tf[i] - tf[j]
                ds = W[a, c] + W[b, d] - wf[i] - wf[j]
                if not symmetric:
                    if inf_b[j] - inf_b[i + 1] > 0:
                        dt = dt + _INF
                    else:
                        dt = dt + ((Fb[j] - Fb[i + 1]) - (Ff[j] - Ff[i + 1]))
                if has_weights:
                    ds = ds + (Wb[j] - Wb[i + 1]) - (Wf[j] - Wf[i + 1])
                if math.isnan(dt):
                    dt = _INF
                if not ((time_now + dt <= limit) or (dt <= 0)):
                    continue
                # moves that lose nothing and cost no time can be applied together (disjoint segments)
                if ds >= -EPS and dt <= EPS and (ds > EPS or dt < -EPS):
                    mi[n_free] = i
                    mj[n_free] = j
                    mdt[n_free] = dt
                    mds[n_free] = -ds
                    n_free += 1
                elif ds > EPS and n_free == 0:
                    if gain_best < 0 or -ds < g_negds or (-ds == g_negds and dt < g_dt):
                        gain_best, g_negds, g_dt = i * L + j, -ds, dt
        if n_free > 0:
            # greedy by quality (score gain, then time), keeping non-overlapping intervals [i, j + 1]
            order = _stable_order(mds[:n_free], mdt[:n_free])
            used = np.zeros(L, np.bool_)
            take = np.zeros(n_free, np.bool_)
            for k in order:
                lo, hi = mi[k], mj[k] + 1
                clash = False
                for x in range(lo, hi + 1):
                    if used[x]:
                        clash = True
                        break
                if not clash:
                    used[lo:hi + 1] = True
                    take[k] = True
            for k in range(n_free):
                if take[k]:
                    r[mi[k] + 1:mj[k] + 1] = r[mi[k] + 1:mj[k] + 1][::-1].copy()
            continue
        if gain_best >= 0:
            i, j = gain_best // L, gain_best % L
            r[i + 1:j + 1] = r[i + 1:j + 1][::-1].copy()
            continue
        break
    return r


@njit(cache=True)
def _two_opt_granular(r, T, W, near_out, near_in, symmetric, has_weights, limit, max_moves):
    """2-opt over a granular neighbourhood: a reversal is tried only where one new edge
    joins a node to one of its fastest successors (a -> c) or predecessors (c -> a).
    For each node the best such move, applied when it improves (score, -time); passes
    until none does. O(L K) per pass."""
    n = T.shape[0]
    K = near_out.shape[1]
    r = r.copy()
    L = r.size
    moves = 0
    improved = L >= 4
    while improved and moves < max_moves:
        improved = False
        i = 0
        stale = True
        while i < L and moves < max_moves:
            if stale:  # route arrays: edge times and weights, reversal prefix sums, positions
                tf = edge_times(T, r)
                wf = _edge_weights(W, r)
                time_now = np_sum(tf)
                inf_b, Fb, Ff, Wb, Wf = _reversal_sums(T, W, r, tf, wf, symmetric, has_weights)
                pos = _positions(r, n)
                stale = False
            a = r[i]
            best_key, bi, bj = -_INF, -1, -1
            for c in range(2 * K):
                if c < K:  # new edge a -> x: reverse r[i + 1 .. j]
                    j = pos[near_out[a, c]]
                    if j < i + 2 or j > L - 2:
                        continue
                    mi, mj = i, j
                else:  # new edge x -> a: reverse r[j .. i - 1]
                    j = pos[near_in[a, c - K]]
                    if j < 1 or j > i - 2:
                        continue
                    mi, mj = j - 1, i - 1
                dt, ds = _reversal_delta(T, W, r, tf, wf, inf_b, Fb, Ff, Wb, Wf, mi, mj, symmetric,
                                         has_weights)
                if not math.isfinite(dt) or not ((time_now + dt <= limit) or (dt <= 0)):
                    continue
                if not (ds > EPS or (ds >= -EPS and dt < -EPS)):
                    continue
                key = ds * 1e6 - dt
                if key > best_key:
                    best_key, bi, bj = key, mi, mj
            if bi >= 0:
                r[bi + 1:bj + 1] = r[bi + 1:bj + 1][::-1].copy()
                moves += 1
                improved = True
                stale = True
            else:
                i += 1
    return r


def two_opt_granular(data: RouteData, route, max_moves: int = 100000, limit: float | None = None) -> list[int]:
    """2-opt restricted to candidate lists (``data.near`` / ``data.near_in``): the fast
    variant for long routes (O(L K) per pass instead of O(L^2)). ``limit``: the time the
    route must stay within (default: the budget; inf shortens an over-budget route)."""
    r = np.asarray(route, np.int64)
    if len(r) < 4:
        return [int(v) for v in r]
    limit = data.budget + data.tol if limit is None else limit
    return _two_opt_granular(r, data.T, data.W, data.near, data.near_in, data.symmetric, data.has_weights,
                             float(limit), int(max_moves)).tolist()


def two_opt(data: RouteData, route, deadline=None, max_passes: int = 1000, limit: float | None = None) -> list[int]:
    """Segment reversals (best improvement, several disjoint ones per pass).
    ``limit``: the time the route must stay within (default: the budget; inf
    shortens an over-budget route). ``deadline`` is not checked inside a call."""
    limit = data.budget + data.tol if limit is None else limit
    r = np.asarray(route, np.int64)
    if len(r) < 4:
        return [int(v) for v in r]
    out = _two_opt(r, data.T, data.W, data.symmetric, data.has_weights, float(limit), int(max_passes))
    return out.tolist()


# =========================================================================== or-opt


@njit(cache=True)
def _or_opt(r, T, W, symmetric, has_weights, limit, max_moves, seg_max):
    for _ in range(max_moves):
        L = r.size
        if L < 4:
            break
        tf = edge_times(T, r)
        wf = _edge_weights(W, r)
        time_now = np_sum(tf)
        best_key = -_INF
        best = (-1, 0, 0, False)
        found = False
        for k in range(1, seg_max + 1):
            if L - k <= 1:
                break
            for rv in range(2 if (symmetric and k > 1) else 1):
                rev = rv == 1
                for p in range(1, L - k):
                    first, last = r[p], r[p + k - 1]
                    x = last if rev else first
                    y = first if rev else last
                    prev, nxt = r[p - 1], r[p + k]
                    for q in range(L - 1):
                        if not (q <= p - 2 or q >= p + k):
                            continue
                        u, v = r[q], r[q + 1]
                        dt = (T[prev, nxt] - tf[p - 1] - tf[p + k - 1]) + (T[u, x] + T[y, v] - tf[q])
                        if math.isnan(dt):
                            dt = _INF
                        feas = (time_now + dt <= limit) or (dt <= 0)
                        if has_weights:
                            ds = (W[prev, nxt] - wf[p - 1] - wf[p + k - 1]) + (W[u, x] + W[y, v] - wf[q])
                            good = feas and ((ds > EPS) or ((ds >= -EPS) and (dt < -EPS)))
                            key = ds * 1e6 - dt
                        else:
                            good = feas and (dt < -EPS)
                            key = -dt
                        if good and (not found or key > best_key):
                            found = True
                            best_key = key
                            best = (p, k, q, rev)
        if not found:
            break
        p0, k0, q0, rv = best
        seg = r[p0:p0 + k0].copy()
        if rv:
            seg = seg[::-1].copy()
        rest = np.concatenate((r[:p0], r[p0 + k0:]))
        qq = q0 if q0 < p0 else q0 - k0  # edge r[q0] -> r[q0+1] in `rest`
        r = _insert_at(rest, qq, seg)
    return r


@njit(cache=True, inline="always")
def _succ_edge(r, pos, c):
    """Index q of the route edge c -> next (-1 if c is not on the route or is the end of an open path)."""
    if c == r[0]:
        return 0
    return pos[c] if pos[c] > 0 else -1


@njit(cache=True, inline="always")
def _pred_edge(r, pos, c):
    """Index q of the route edge prev -> c (-1 if c is not on the route or is the start of an open path)."""
    if c == r[r.size - 1]:
        return r.size - 2
    return pos[c] - 1 if pos[c] > 0 else -1


@njit(cache=True)
def _positions(r, n):
    pos = np.full(n, -1, np.int64)
    for i in range(1, r.size - 1):
        pos[r[i]] = i
    return pos


@njit(cache=True)
def _or_opt_granular(r, T, W, near_out, near_in, symmetric, has_weights, limit, seg_max, max_moves):
    """Or-opt over a granular neighbourhood: a segment x..y moves to an edge (u, v)
    only where u is among x's fastest predecessors or v among y's fastest successors
    (and reversed, when times are symmetric). For each segment the best such move,
    applied when it improves (score, -time); passes until none does."""
    n = T.shape[0]
    K = near_out.shape[1]
    moves = 0
    improved = True
    while improved and moves < max_moves:
        improved = False
        p = 1
        L = r.size
        tf = edge_times(T, r)
        time_now = np_sum(tf)
        pos = _positions(r, n)
        while p < L - 1 and moves < max_moves:
            best_key, bq, bk, brev = -_INF, -1, 0, False
            for k in range(1, seg_max + 1):
                if p + k > L - 1:
                    break
                prev, nxt = r[p - 1], r[p + k]
                rem_t = T[prev, nxt] - tf[p - 1] - tf[p + k - 1]
                rem_w = (W[prev, nxt] - W[prev, r[p]] - W[r[p + k - 1], nxt]) if has_weights else 0.0
                for rv in range(2 if (symmetric and k > 1) else 1):
                    rev = rv == 1
                    x = r[p + k - 1] if rev else r[p]
                    y = r[p] if rev else r[p + k - 1]
                    for c in range(2 * K):
                        if c < K:
                            q = _succ_edge(r, pos, near_in[x, c])  # new edge u -> x
                        else:
                            q = _pred_edge(r, pos, near_out[y, c - K])  # new edge y -> v
                        if q < 0 or not (q <= p - 2 or q >= p + k):
                            continue
                        u, v = r[q], r[q + 1]
                        dt = rem_t + (T[u, x] + T[y, v] - tf[q])
                        if not math.isfinite(dt) or not (time_now + dt <= limit or dt <= 0):
                            continue
                        ds = 0.0
                        if has_weights:
                            ds = rem_w + (W[u, x] + W[y, v] - W[u, v])
                            if rev:  # the segment's own edges are travelled backwards
                                for i in range(p, p + k - 1):
                                    ds += W[r[i + 1], r[i]] - W[r[i], r[i + 1]]
                        if not (ds > EPS or (ds >= -EPS and dt < -EPS)):
                            continue
                        key = ds * 1e6 - dt
                        if key > best_key:
                            best_key, bq, bk, brev = key, q, k, rev
            if bq >= 0:
                seg = r[p:p + bk].copy()
                if brev:
                    seg = seg[::-1].copy()
                rest = np.concatenate((r[:p], r[p + bk:]))
                qq = bq if bq < p else bq - bk
                r = _insert_at(rest, qq, seg)
                moves += 1
                improved = True
                tf = edge_times(T, r)
                time_now = np_sum(tf)
                lo, hi = min(p, qq + 1), max(p + bk, qq + 1 + bk)  # the positions that changed
                for i in range(lo, hi):
                    if i < L - 1:
                        pos[r[i]] = i
            else:
                p += 1
    return r


def or_opt_granular(data: RouteData, route, max_moves: int = 100000, seg_max: int = 3) -> list[int]:
    """Or-opt restricted to candidate lists (``data.near`` / ``data.near_in``): the
    fast variant for long routes (O(L K) per pass instead of O(L^2))."""
    return _or_opt_granular(np.asarray(route, np.int64), data.T, data.W, data.near, data.near_in, data.symmetric,
                            data.has_weights, data.budget + data.tol, int(seg_max), int(max_moves)).tolist()


def or_opt(data: RouteData, route, deadline=None, max_moves: int = 1000, seg_max: int = 3,
           limit: float | None = None) -> list[int]:
    """Move a segment of 1..seg_max consecutive nodes to another edge, reversed
    too when times are symmetric (best improvement, one move per pass)."""
    limit = data.budget + data.tol if limit is None else limit
    r = np.asarray(route, np.int64)
    return _or_opt(r, data.T, data.W, data.symmetric, data.has_weights, float(limit), int(max_moves),
                   int(seg_max)).tolist()


# =========================================================================== insertion


def unvisited(data: RouteData, route) -> np.ndarray:
    """Free nodes (not start or end) that the route does not visit, ascending."""
    m = data.free.copy()
    m[np.asarray(route, np.int64)] = False
    return np.flatnonzero(m)


@njit(cache=True)
def _insertion_row(T, W, P, has_weights, r, u, slack, floor):
    """Best feasible insertion edge of node u (by gain / added time): (key, q, dt, ds)."""
    best_k, best_q, best_dt, best_ds = -_INF, 0, 0.0, 0.0
    for q in range(r.size - 1):
        a, b = r[q], r[q + 1]
        dt = T[a, u] + T[u, b] - T[a, b]
        ds = P[u]
        if has_weights:
            ds = ds + W[a, u] + W[u, b] - W[a, b]
        k = _ratio(dt, ds, slack, floor)
        if q == 0 or k > best_k:
            best_k, best_q, best_dt, best_ds = k, q, dt, ds
    return best_k, best_q, best_dt, best_ds


@njit(cache=True)
def _insert_nodes(r, U, T, W, P, has_weights, limit, floor, small_limit):
    U = U.copy()
    slack = limit - route_time(T, r)
    if U.size * r.size <= small_limit:  # small: re-evaluate every (node, edge) pair after each insertion
        alive = np.ones(U.size, np.bool_)
        n_alive = U.size
        while n_alive > 0:
            m, km, qm, dtm = -1, -_INF, np.int64(0), 0.0  # typed: _insert_at compiles once
            for x in range(U.size):
                if not alive[x]:
                    continue
                k, q, dt, _ = _insertion_row(T, W, P, has_weights, r, U[x], slack, floor)
                if m < 0 or k > km:
                    m, km, qm, dtm = x, k, q, dt
            if not math.isfinite(km):
                break
            r = _insert_at(r, qm, U[m:m + 1])
            slack -= dtm
            alive[m] = False
            n_alive -= 1
        return r
    # large: keep each node's best edge; re-evaluate the two new edges, the rows whose
    # best edge was split and those whose best no longer fits
    nU = U.size
    key = np.empty(nU)
    bq = np.empty(nU, np.int64)
    bdt = np.empty(nU)
    bds = np.empty(nU)
    for x in range(nU):
        key[x], bq[x], bdt[x], bds[x] = _insertion_row(T, W, P, has_weights, r, U[x], slack, floor)
    alive = np.ones(nU, np.bool_)
    stale = np.zeros(nU, np.bool_)
    while True:
        m, km = 0, -_INF
        for x in range(nU):
            kx = key[x] if alive[x] else -_INF
            if x == 0 or kx > km:
                m, km = x, kx
        if not math.isfinite(km):
            break
        u, q = U[m], bq[m]
        a, b = r[q], r[q + 1]
        r = _insert_at(r, q, U[m:m + 1])
        slack -= bdt[m]
        alive[m] = False
        for x in range(nU):  # rows at -inf can only gain through the new edges
            stale[x] = alive[x] and math.isfinite(key[x]) and (bq[x] == q or bdt[x] > slack)
            if bq[x] > q:
                bq[x] += 1
        for side in range(2):
            qq = q if side == 0 else q + 1
            xa = a if side == 0 else u
            xb = u if side == 0 else b
            for x in range(nU):
                if not alive[x] or stale[x]:
                    continue
                v = U[x]
                dtn = T[xa, v] + T[v, xb] - T[xa, xb]
                dsn = P[v] + ((W[xa, v] + W[v, xb] - W[xa, xb]) if has_weights else 0.0)
                kn = _ratio(dtn, dsn, slack, floor)
                if kn > key[x]:
                    key[x], bq[x], bdt[x], bds[x] = kn, qq, dtn, dsn
        for x in range(nU):
            if stale[x]:
                key[x], bq[x], bdt[x], bds[x] = _insertion_row(T, W, P, has_weights, r, U[x], slack, floor)
    return r


@njit(cache=True)
def _insertion_row_granular(T, W, P, has_weights, r, pos, near_out, near_in, u, slack, floor):
    """Best feasible insertion edge of node u among the edges next to its fastest
    predecessors (a -> u) and successors (u -> b): (key, q, dt)."""
    K = near_out.shape[1]
    best_k, best_q, best_dt = -_INF, -1, 0.0
    for c in range(2 * K):
        q = _succ_edge(r, pos, near_in[u, c]) if c < K else _pred_edge(r, pos, near_out[u, c - K])
        if q < 0:
            continue
        a, b = r[q], r[q + 1]
        dt = T[a, u] + T[u, b] - T[a, b]
        ds = P[u]
        if has_weights:
            ds = ds + W[a, u] + W[u, b] - W[a, b]
        k = _ratio(dt, ds, slack, floor)
        if k > best_k:
            best_k, best_q, best_dt = k, q, dt
    return best_k, best_q, best_dt


@njit(cache=True)
def _best_insertion(T, T_in, W, P, has_weights, r, U, alive, slack, floor):
    """The best (node, edge) insertion over every route edge: (x, key, q, dt), x the index
    in U (-1 if none has a finite key). The same choice as :func:`_insertion_row` of each
    alive node, best key first (ties: the first node, its first edge), read edge by edge
    from the rows of T and of its transpose ``T_in`` (contiguous: a large graph's T
    does not fit in the cache)."""
    nU = U.size
    best_k = np.full(nU, -_INF)
    best_q = np.zeros(nU, np.int64)
    best_dt = np.zeros(nU)
    for q in range(r.size - 1):
        a, b = r[q], r[q + 1]
        tab = T[a, b]
        for x in range(nU):
            if not alive[x]:
                continue
            u = U[x]
            dt = T[a, u] + T_in[b, u] - tab
            ds = P[u]
            if has_weights:
                ds = ds + W[a, u] + W[u, b] - W[a, b]
            k = _ratio(dt, ds, slack, floor)
            if k > best_k[x]:
                best_k[x], best_q[x], best_dt[x] = k, q, dt
    m, km, qm, dtm = -1, -_INF, np.int64(0), 0.0  # typed: _insert_at compiles once
    for x in range(nU):
        if alive[x] and best_k[x] > km:
            m, km, qm, dtm = x, best_k[x], best_q[x], best_dt[x]
    return m, km, qm, dtm


@njit(cache=True)
def _candidate_users(U, near_out, near_in, n):
    """Which of the nodes U (by index x) list a node w among their fastest predecessors
    (``near_in``) or successors (``near_out``): CSR arrays (start (n + 1,), x's), the
    rows an insertion next to w changes."""
    K = near_in.shape[1]
    count = np.zeros(n + 1, np.int64)
    for x in range(U.size):
        for c in range(K):
            count[near_in[U[x], c] + 1] += 1
            count[near_out[U[x], c] + 1] += 1
    start = np.cumsum(count)
    fill = start[:n].copy()
    users = np.empty(start[n], np.int64)
    for x in range(U.size):
        for c in range(K):
            for w in (near_in[U[x], c], near_out[U[x], c]):
                users[fill[w]] = x
                fill[w] += 1
    return start, users


@njit(cache=True)
def _insert_nodes_granular(r, U, T, T_in, W, P, near_out, near_in, has_weights, limit, floor):
    """Best-ratio insertion over candidate edges (each node's fastest neighbours on the
    route); when none fits, one full scan of every (node, edge) pair confirms it.

    Each node's best candidate edge is kept between insertions and re-evaluated only
    when an inserted node's edges are among its candidates (a node next to the new
    node lists it, or the new node) or its best no longer fits: the same choices as
    re-evaluating every node after each insertion."""
    n = T.shape[0]
    nU = U.size
    slack = limit - route_time(T, r)
    alive = np.ones(nU, np.bool_)
    stale = np.ones(nU, np.bool_)
    key = np.full(nU, -_INF)
    bq = np.full(nU, -1, np.int64)
    bdt = np.zeros(nU)
    pos = _positions(r, n)
    start, users = np.zeros(0, np.int64), np.zeros(0, np.int64)  # built at the first insertion
    while True:
        m, km, qm, dtm = -1, -_INF, np.int64(0), 0.0  # typed: _insert_at compiles once
        for x in range(nU):
            if not alive[x]:
                continue
            if stale[x]:
                key[x], bq[x], bdt[x] = _insertion_row_granular(T, W, P, has_weights, r, pos, near_out, near_in,
                                                                U[x], slack, floor)
                stale[x] = False
            if key[x] > km:
                m, km, qm, dtm = x, key[x], bq[x], bdt[x]
        if m < 0:  # nothing among the candidates: every edge
            m, km, qm, dtm = _best_insertion(T, T_in, W, P, has_weights, r, U, alive, slack, floor)
        if m < 0 or not math.isfinite(km):
            break
        a, u, b = r[qm], U[m], r[qm + 1]
        r = _insert_at(r, qm, U[m:m + 1])
        slack -= dtm
        alive[m] = False
        for i in range(qm + 1, r.size - 1):
            pos[r[i]] = i
        for x in range(nU):
            if bq[x] > qm:
                bq[x] += 1  # the same edge, one place on
            if math.isfinite(key[x]) and bdt[x] > slack:
                stale[x] = True
        if start.size == 0:
            start, users = _candidate_users(U, near_out, near_in, n)
        for w in (a, u, b):
            for c in range(start[w], start[w + 1]):
                stale[users[c]] = True
    return r


def _floor(data: RouteData) -> float:
    """Smallest added time a ratio divides by, s."""
    return 1e-12 * max(1.0, data.budget)


def insert_nodes(data: RouteData, route, deadline=None, candidates: np.ndarray | None = None,
                 granular: bool = False) -> list[int]:
    """Insert unvisited nodes one at a time, best gain / added-time ratio first,
    while the budget allows and the gain is positive (``candidates``: only
    these nodes).

    Small instances re-evaluate every (node, edge) pair after each insertion;
    large ones keep each node's best edge and re-evaluate only the two new
    edges, the nodes whose best edge was split and those whose best no longer
    fits (O(|U|) per insertion instead of O(|U| L)). ``granular``: each node
    only at the edges next to its fastest neighbours on the route (O(|U| K) per
    insertion), every edge once nothing fits there."""
    r = np.asarray(route, np.int64)
    U = unvisited(data, r) if candidates is None else np.asarray(candidates, np.int64)
    if U.size == 0 or len(r) < 2:
        return [int(v) for v in r]
    if granular:
        return _insert_nodes_granular(r, U.astype(np.int64), data.T, data.T_in, data.W, data.P, data.near,
                                      data.near_in, data.has_weights, data.budget + data.tol, _floor(data)).tolist()
    return _insert_nodes(r, U.astype(np.int64), data.T, data.W, data.P, data.has_weights,
                         data.budget + data.tol, _floor(data), SMALL_INSERT).tolist()


@njit(cache=True)
def _insert_pairs(r, H, T, W, P, n, limit, floor, max_moves):
    for _ in range(max_moves):
        inr = np.zeros(n, np.bool_)
        for v in r:
            inr[v] = True
        slack = limit - route_time(T, r)
        best_k, best_h, best_q = -_INF, -1, np.int64(0)  # typed: _insert_at compiles once
        first = True
        for h in range(H.shape[0]):
            u, v = H[h, 0], H[h, 1]
            if inr[u] or inr[v]:
                continue
            for q in range(r.size - 1):
                a, b = r[q], r[q + 1]
                dt = T[a, u] + T[u, v] + T[v, b] - T[a, b]
                ds = W[a, u] + W[u, v] + W[v, b] - W[a, b] + P[u] + P[v]
                k = _ratio(dt, ds, slack, floor)
                if first or k > best_k:
                    best_k, best_h, best_q = k, h, q
                    first = False
        if best_h < 0 or not math.isfinite(best_k):
            break
        r = _insert_at(r, best_q, H[best_h].copy())
    return r


def insert_pairs(data: RouteData, route, deadline=None, max_moves: int = 1000) -> list[int]:
    """Insert a heavy edge (u, v) - both ends unvisited - into a route edge
    (a, b) as a -> u -> v -> b, best gain / added-time ratio first, while the
    budget allows: the move that collects a task lying on an edge."""
    H = data.heavy
    if H is None or len(H) == 0:
        return [int(v) for v in route]
    return _insert_pairs(np.asarray(route, np.int64), H, data.T, data.W, data.P, data.n,
                         data.budget + data.tol, _floor(data), int(max_moves)).tolist()


# =========================================================================== exchanges


_GAP, _PAIR, _MOVE, _GAP2 = 0, 1, 2, 3  # exchange kinds


@njit(cache=True)
def _smallest(values, m):
    """Indices of the m smallest values, ascending by (value, index)."""
    order = np.argsort(values, kind="mergesort")[:m]
    return order


@njit(cache=True)
def _replace_nodes(r, T, W, P, free0, near, near_in, H, limit, max_moves, seg_max, gap_pairs, granular):
    n = free0.size
    for _ in range(max_moves):
        L = r.size
        inr = np.zeros(n, np.bool_)
        for v in r:
            inr[v] = True
        free = free0 & ~inr
        U = np.flatnonzero(free)
        if U.size == 0 or L < 3:
            break
        tf = edge_times(T, r)
        wf = _edge_weights(W, r)
        F = np.zeros(L)
        Fw = np.zeros(L)
        Pr = np.zeros(L + 1)
        for i in range(L - 1):
            F[i + 1] = F[i] + tf[i]
            Fw[i + 1] = Fw[i] + wf[i]
        for i in range(L):
            Pr[i + 1] = Pr[i] + P[r[i]]
        slack = limit - F[L - 1]
        # candidates, one per (kind, k, row): the row's best feasible improving move
        cap = 3 * seg_max * L + L
        c_ds = np.empty(cap)
        c_dt = np.empty(cap)
        c_kind = np.empty(cap, np.int64)
        c_p = np.empty(cap, np.int64)
        c_k = np.empty(cap, np.int64)
        c_u = np.empty(cap, np.int64)
        c_v = np.empty(cap, np.int64)
        nc = 0
        hmask = np.empty(H.shape[0], np.bool_)
        for h in range(H.shape[0]):
            hmask[h] = not inr[H[h, 0]] and not inr[H[h, 1]]
        any_h = hmask.any()
        K = near.shape[1]
        for k in range(1, seg_max + 1):
            if L - k <= 1:
                break
            for kind in (_GAP, _PAIR, _GAP2):
                if (kind == _PAIR and not any_h) or (kind == _GAP2 and gap_pairs <= 0):
                    continue
                for p in range(1, L - k):
                    a, b = r[p - 1], r[p + k]
                    seg_t = F[p + k] - F[p - 1]
                    seg_s = Fw[p + k] - Fw[p - 1] + Pr[p + k] - Pr[p]
                    best_key, bdt, bds, bu, bv = -_INF, 0.0, 0.0, -1, -1
                    if kind == _GAP:  # one node in the gap: among the nearest nodes of both ends
                        for c in range(2 * K):
                            x = near[a, c] if c < K else near[b, c - K]
                            dt = (T[a, x] + T[x, b] - seg_t) if free[x] else _INF
                            ds = P[x] + W[a, x] + W[x, b] - seg_s
                            if math.isfinite(dt) and dt <= slack and (ds > EPS or (ds >= -EPS and dt < -EPS)):
                                key = ds - 1e-12 * dt
                                if key > best_key:
                                    best_key, bdt, bds, bu = key, dt, ds, x
                    elif kind == _GAP2:  # two unvisited nodes in the gap: a -> u -> v -> b
                        for i in range(min(gap_pairs, K)):
                            u = near[a, i]
                            if not free[u]:
                                continue
                            for j in range(min(gap_pairs, K)):
                                v = near_in[b, j]
                                if v == u or not free[v]:
                                    continue
                                dt = T[a, u] + T[u, v] + T[v, b] - seg_t
                                ds = P[u] + P[v] + W[a, u] + W[u, v] + W[v, b] - seg_s
                                if math.isfinite(dt) and dt <= slack and (ds > EPS or (ds >= -EPS and dt < -EPS)):
                                    key = ds - 1e-12 * dt
                                    if key > best_key:
                                        best_key, bdt, bds, bu, bv = key, dt, ds, u, v
                    else:  # a heavy edge in the gap
                        for h in range(H.shape[0]):
                            if not hmask[h]:
                                continue
                            u, v = H[h, 0], H[h, 1]
                            dt = T[a, u] + T[u, v] + T[v, b] - seg_t
                            ds = W[a, u] + W[u, v] + W[v, b] + P[u] + P[v] - seg_s
                            if math.isfinite(dt) and dt <= slack and (ds > EPS or (ds >= -EPS and dt < -EPS)):
                                key = ds - 1e-12 * dt
                                if key > best_key:
                                    best_key, bdt, bds, bu, bv = key, dt, ds, u, v
                    if bu >= 0:
                        c_ds[nc], c_dt[nc], c_kind[nc], c_p[nc], c_k[nc] = bds, bdt, kind, p, k
                        c_u[nc], c_v[nc] = bu, bv
                        nc += 1
        # drop p, insert u at one of its three fastest edges not touching p (edges p-1, p);
        # u among the M unvisited nodes cheapest to insert
        nU = U.size
        kbest = min(3, L - 1)
        best_q = np.full((nU, kbest), -1, np.int64)  # each node's kbest fastest insertion edges,
        best_t = np.full((nU, kbest), _INF)  # ascending (ties: the earlier edge)
        row_min = np.empty(nU)
        if granular:
            pos = _positions(r, n)
        for x in range(nU):
            u = U[x]
            for c in range(2 * K if granular else L - 1):
                if granular:  # only the edges next to u's fastest neighbours on the route
                    q = _succ_edge(r, pos, near_in[u, c]) if c < K else _pred_edge(r, pos, near[u, c - K])
                    if q < 0 or q == best_q[x, 0] or q == best_q[x, kbest - 1] or (kbest > 2 and q == best_q[x, 1]):
                        continue
                else:
                    q = c
                t = T[r[q], u] + T[u, r[q + 1]] - tf[q]
                if math.isnan(t):
                    t = _INF
                if t < best_t[x, kbest - 1]:
                    o = kbest - 1
                    while o > 0 and t < best_t[x, o - 1]:
                        best_t[x, o] = best_t[x, o - 1]
                        best_q[x, o] = best_q[x, o - 1]
                        o -= 1
                    best_t[x, o] = t
                    best_q[x, o] = q
            row_min[x] = best_t[x, 0]
        M = min(nU, 32)
        top = np.sort(_smallest(row_min, M)) if M < nU else np.arange(nU)
        for p in range(1, L - 1):
            rem_t = T[r[p - 1], r[p + 1]] - tf[p - 1] - tf[p]
            rem_s = W[r[p - 1], r[p + 1]] - wf[p - 1] - wf[p] - P[r[p]]
            best_key, bdt, bds, bu, bq = -_INF, 0.0, 0.0, -1, -1
            for c in range(M):
                x = top[c]
                q, tq = -1, _INF
                for o in range(kbest):
                    qc = best_q[x, o]
                    if qc != p - 1 and qc != p:
                        q, tq = qc, best_t[x, o]
                        break
                if q < 0:
                    continue
                u = U[x]
                dt = rem_t + tq
                ds = rem_s + (P[u] + W[r[q], u] + W[u, r[q + 1]] - wf[q])
                if math.isfinite(dt) and dt <= slack and (ds > EPS or (ds >= -EPS and dt < -EPS)):
                    key = ds - 1e-12 * dt
                    if key > best_key:
                        best_key, bdt, bds, bu, bq = key, dt, ds, u, q
            if bu >= 0:
                c_ds[nc], c_dt[nc], c_kind[nc], c_p[nc], c_k[nc] = bds, bdt, _MOVE, p, 1
                c_u[nc], c_v[nc] = bu, bq
                nc += 1
        if nc == 0:
            break
        # the exchanges on disjoint stretches of the route are independent: apply the
        # best ones together (score gain first, then saved time)
        neg = np.empty(nc)
        for c in range(nc):
            neg[c] = -c_ds[c]
        order_c = _stable_order(neg, c_dt[:nc])
        used_edge = np.zeros(L, np.bool_)
        used_node = np.zeros(n, np.bool_)
        budget_left = slack
        replace_k = np.zeros(L, np.int64)  # segment length replaced at p (0: none)
        replace_u = np.full(L, -1, np.int64)
        replace_v = np.full(L, -1, np.int64)
        delete = np.zeros(L, np.bool_)
        insert_after = np.full(L, -1, np.int64)
        for c in order_c:
            dt = c_dt[c]
            if dt > budget_left:
                continue
            p0, k = c_p[c], c_k[c]
            if c_kind[c] == _MOVE:
                q0 = c_v[c]
                if used_edge[p0 - 1] or used_edge[p0] or used_edge[q0] or used_node[c_u[c]]:
                    continue
                used_edge[p0 - 1] = used_edge[p0] = used_edge[q0] = True
                used_node[c_u[c]] = True
                delete[p0] = True
                insert_after[q0] = c_u[c]
            else:
                clash = used_node[c_u[c]] or (c_v[c] >= 0 and used_node[c_v[c]])
                for e in range(p0 - 1, p0 + k):
                    clash = clash or used_edge[e]
                if clash:
                    continue
                used_edge[p0 - 1:p0 + k] = True
                used_node[c_u[c]] = True
                if c_v[c] >= 0:
                    used_node[c_v[c]] = True
                replace_k[p0], replace_u[p0], replace_v[p0] = k, c_u[c], c_v[c]
            budget_left -= dt
        out = np.empty(L + n, np.int64)  # rebuild the route with every picked (independent) edit
        m = 0
        i = 0
        while i < L:
            if replace_k[i] > 0:
                out[m] = replace_u[i]
                m += 1
                if replace_v[i] >= 0:
                    out[m] = replace_v[i]
                    m += 1
                i += replace_k[i]
                continue
            if not delete[i]:
                out[m] = r[i]
                m += 1
            if insert_after[i] >= 0:
                out[m] = insert_after[i]
                m += 1
            i += 1
        r = out[:m].copy()
    return r


def replace_nodes(data: RouteData, route, deadline=None, max_moves: int = 1000, seg_max: int = 2,
                  gap_pairs: int = 0, granular: bool = False) -> list[int]:
    """Exchange moves, whenever they raise the score (or keep it and save time)
    within the budget:

    - drop a segment of 1..``seg_max`` consecutive nodes and put one unvisited
      node in the gap (1-1 swap, 2-1 exchange, ...);
    - drop a segment and put a heavy edge (a task: both ends unvisited) in the gap;
    - with ``gap_pairs`` > 0: drop a segment and put two unvisited nodes u, v in
      the gap a -> u -> v -> b, u among a's ``gap_pairs`` fastest successors and v
      among b's fastest predecessors (1-2 and 2-2 exchanges);
    - drop one node and insert one unvisited node at one of its three fastest
      other edges (``granular``: among the edges next to its fastest neighbours).

    Several exchanges on disjoint stretches of the route are applied together."""
    H = data.heavy if data.heavy is not None else _EMPTY_PAIRS
    return _replace_nodes(np.asarray(route, np.int64), data.T, data.W, data.P, data.free, data.near, data.near_in,
                          H, data.budget + data.tol, int(max_moves), int(seg_max), int(gap_pairs),
                          bool(granular)).tolist()


# =========================================================================== drop / kicks


@njit(cache=True)
def _drop_until_feasible(r, T, W, P, limit, floor):
    while r.size > 2 and route_time(T, r) > limit:
        best, bkey, any_ok = -1, _INF, False
        for p in range(1, r.size - 1):
            a, x, b = r[p - 1], r[p], r[p + 1]
            saved = T[a, x] + T[x, b] - T[a, b]
            lost = P[x] + W[a, x] + W[x, b] - W[a, b]
            ok = math.isfinite(T[a, b])
            any_ok = any_ok or ok
            key = _INF
            if ok and not saved <= 0:
                key = lost / (saved if saved > floor else floor)
            if best < 0 or key < bkey:
                best, bkey = p, key
        if not any_ok:
            break
        r = np.concatenate((r[:best], r[best + 1:]))
    return r


def drop_until_feasible(data: RouteData, route) -> list[int]:
    """Remove interior nodes, the smallest (lost gain) / (saved time) first,
    until the route fits the budget."""
    return _drop_until_feasible(np.asarray(route, np.int64), data.T, data.W, data.P, data.budget + data.tol,
                                _floor(data)).tolist()


@njit(cache=True)
def _best_ratio_edges(r, U, T, T_in, W, P, floor):
    """Each node U[x]'s best route edge by (gain + 1e-9) / max(added time, floor), the budget
    ignored: (edge index q (nU,), ratio (nU,), -inf where no edge is allowed). The first edge
    of the largest ratio, each term summed in the order of the numpy expression
    ``T[a, u] + T[u, b] - T[a, b]`` and ``P[u] + W[a, u] + W[u, b] - W[a, b]``: the same bits
    as that expression and ``argmax`` over the edges. Read edge by edge from the rows of T
    and of its transpose ``T_in`` (a large graph's T does not fit in the cache)."""
    nU = U.size
    best_q = np.zeros(nU, np.int64)
    best_r = np.full(nU, -_INF)
    for q in range(r.size - 1):
        a, b = r[q], r[q + 1]
        tab, wab = T[a, b], W[a, b]
        for x in range(nU):
            u = U[x]
            dt = T[a, u] + T_in[b, u] - tab
            if not math.isfinite(dt):
                continue
            ds = P[u] + W[a, u] + W[u, b] - wab
            k = (ds + 1e-9) / max(dt, floor)
            if math.isnan(k):  # argmax's rule: the first NaN wins (and is not finite: no pool)
                if not math.isnan(best_r[x]):
                    best_q[x], best_r[x] = q, k
            elif k > best_r[x]:
                best_q[x], best_r[x] = q, k
    return best_q, best_r


def add_drop(data: RouteData, route, rng: np.random.Generator, n_add: int, deadline=None,
             granular: bool = False) -> list[int]:
    """Insert about ``n_add`` unvisited nodes ignoring the budget - drawn among
    the best gain / added-time ratios, each at its best edge, and (with edge
    weights) heavy edges with both ends - then shorten the over-budget route
    with 2-opt (``granular``: on candidate lists, :func:`two_opt_granular`) and
    drop nodes until it fits again."""
    r = [int(v) for v in route]
    T, W, P = data.T, data.W, data.P
    ra = np.asarray(r)
    a, b = ra[:-1], ra[1:]
    inserts = []  # (edge q, [nodes])
    taken = np.zeros(data.n, bool)
    taken[ra] = True
    H = data.heavy
    n_pairs = int(rng.binomial(n_add, 0.5)) if H is not None and len(H) else 0
    with np.errstate(invalid="ignore", over="ignore"):
        if n_pairs:
            h = H[~taken[H[:, 0]] & ~taken[H[:, 1]]]
            for k in rng.permutation(len(h))[:n_pairs]:
                u, v = int(h[k, 0]), int(h[k, 1])
                if taken[u] or taken[v]:
                    continue
                q = int(np.argmin(T[a, u] + T[u, v] + T[v, b] - T[a, b]))
                inserts.append((q, [u, v]))
                taken[u] = taken[v] = True
        U = np.flatnonzero(data.free & ~taken)
        n_single = n_add - n_pairs
        if U.size and n_single > 0:
            best_q, best_r = _best_ratio_edges(ra, U, T, data.T_in, W, P, _floor(data))
            fin = np.flatnonzero(np.isfinite(best_r))
            pool = fin[np.argsort(-best_r[fin], kind="stable")[:max(3, 2 * n_single)]]  # (ties by index on any CPU)
            for k in rng.permutation(pool)[:n_single]:
                inserts.append((int(best_q[k]), [int(U[k])]))
    for q, nodes in sorted(inserts, key=lambda x: -x[0]):  # right to left: earlier positions stay valid
        r[q + 1:q + 1] = nodes
    if not inserts:
        return r
    r = two_opt_granular(data, r, limit=math.inf) if granular else two_opt(data, r, deadline, limit=math.inf)
    return drop_until_feasible(data, r)


def local_search(data: RouteData, route, deadline=None, max_rounds: int = 50, use_or_opt=True,
                 gap_pairs: int = 0, granular: bool = False, exchange: bool = False) -> list[int]:
    """2-opt, or-opt, insertion and replacement until no move improves
    (score, -time), or the deadline (checked between rounds). The result is
    feasible if ``route`` is.

    use_or_opt : True (every or-opt move, O(L^2) per move), ``"granular"``
        (:func:`or_opt_granular`, candidate lists) or False.
    gap_pairs : candidate-list length of the 1-2 / 2-2 exchanges of
        :func:`replace_nodes` (0: off).
    granular : every move on candidate lists (:func:`two_opt_granular`,
        :func:`or_opt_granular` unless ``use_or_opt`` is False, granular
        insertion and exchanges): O(L K) per pass instead of O(L^2), for long
        routes.
    exchange : also the segment exchange (the pure 3-opt move on candidate
        lists, :func:`planners.route.three_opt.segment_exchange`) after 2-opt."""
    r = [int(v) for v in route]
    best_key = (seq_score(data, r), -seq_time(data, r))
    for _ in range(max_rounds):
        if deadline is not None and deadline.expired():
            break
        r = two_opt_granular(data, r) if granular else two_opt(data, r, deadline)
        if exchange:
            r = three_opt.segment_exchange(data, r)
        if use_or_opt == "granular" or (granular and use_or_opt):
            r = or_opt_granular(data, r)
        elif use_or_opt:
            r = or_opt(data, r, deadline)
        r = insert_nodes(data, r, deadline, granular=granular)
        if data.heavy is not None and len(data.heavy):
            r = insert_pairs(data, r, deadline)
        r = replace_nodes(data, r, deadline, gap_pairs=gap_pairs, granular=granular)
        key = (seq_score(data, r), -seq_time(data, r))
        if not (key[0] > best_key[0] + EPS or (key[0] >= best_key[0] - EPS and key[1] > best_key[1] + EPS)):
            break
        best_key = key
    return r


def perturb(data: RouteData, route, rng: np.random.Generator, strength: float = 0.2,
            add_share: float = 0.5, granular: bool = False) -> list[int]:
    """A kick for iterated local search, about ``strength`` of the route's nodes:
    with probability ``add_share`` :func:`add_drop` (add nodes beyond the budget,
    shorten, drop the worst; ``granular``: shorten by :func:`two_opt_granular`),
    else drop a random contiguous segment or random interior nodes."""
    r = [int(v) for v in route]
    interior = len(r) - 2
    if rng.random() < add_share:
        out = add_drop(data, r, rng, max(1, int(round(strength * max(interior, 1) * rng.uniform(0.5, 1.5)))),
                       granular=granular)
        return out if is_feasible(data, out) else r
    if interior <= 0:
        return r
    k = max(1, int(round(strength * interior * rng.uniform(0.5, 1.5))))
    k = min(k, interior)
    if rng.random() < 0.5:
        p0 = int(rng.integers(1, interior - k + 2))
        keep = r[:p0] + r[p0 + k:]
    else:
        drop = set((rng.choice(interior, size=k, replace=False) + 1).tolist())
        keep = [v for i, v in enumerate(r) if i not in drop]
    # dropping nodes can only shorten a route when times obey the triangle inequality;
    # otherwise keep it only if still feasible
    if seq_time(data, keep) > data.budget + data.tol:
        return r
    return keep


_WARM: set = set()
#: The local search's kernel sets: "plain" (2-opt, insertion, replacement, task pairs, the kicks), "or_opt"
#: (every or-opt move), "granular" (the candidate-list moves, or-opt and the 1-2 / 2-2 exchanges),
#: "exchange" (the segment exchange, :mod:`planners.route.three_opt`).
LOCAL_SEARCH_KERNELS = ("plain", "or_opt", "granular", "exchange")


def local_search_kernels(use_or_opt=True, gap_pairs: int = 0, granular: bool = False,
                         exchange: bool = False) -> frozenset:
    """The :data:`LOCAL_SEARCH_KERNELS` a :func:`local_search` with these settings runs."""
    out = {"plain"}
    if use_or_opt is True:
        out.add("or_opt")
    if granular or use_or_opt == "granular" or gap_pairs > 0:
        out.add("granular")
    if exchange:
        out.add("exchange")
    return frozenset(out)


def warm_up(kernels=LOCAL_SEARCH_KERNELS) -> None:
    """Compile the ``kernels`` (of :data:`LOCAL_SEARCH_KERNELS`; default all)
    of this module once (or load them from numba's on-disk cache), on a
    6-node problem, so that a planner's first call does not spend its time
    budget on compilation. Idempotent; route planners call it before their
    first clock starts."""
    kernels = frozenset(kernels)
    if any(kernels <= done for done in _WARM):
        return
    from planners.problems import RouteProblem
    from planners.route.data import compile_problem, initial_route

    rng = np.random.default_rng(0)
    xy = rng.uniform(0.0, 10.0, (6, 2))
    T = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + 1.0
    W = np.ones((6, 6))
    W[2, 3] = W[3, 2] = 5.0
    for end in (0, 5):
        d = compile_problem(RouteProblem(travel_time=T, time_budget_s=30.0, start=0, end=end, edge_weight=W,
                                         node_prize=np.arange(6.0)))
        r = initial_route(d)
        r = local_search(d, r, use_or_opt="or_opt" in kernels)
        if "or_opt" in kernels:
            or_opt(d, r, limit=math.inf)
        r = perturb(d, r, rng, 0.5, add_share=1.0)
        r = perturb(d, r, rng, 0.5, add_share=0.0)
        if "granular" in kernels:
            r = local_search(d, r, use_or_opt="granular", gap_pairs=4)
            local_search(d, r, gap_pairs=4, granular=True)
        if "exchange" in kernels:
            three_opt.segment_exchange(d, r)
    _WARM.add(kernels)
