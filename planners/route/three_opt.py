"""The segment exchange (the pure 3-opt move) on candidate lists, compiled.

Three route edges a -> b, c -> d, e -> f at positions i < j < k
(a = r[i], b = r[i + 1], c = r[j], d = r[j + 1], e = r[k], f = r[k + 1])
become a -> d, e -> b, c -> f: the segment b..c moves, in its own direction,
between e and f (equivalently d..e moves before b). No edge is travelled
backwards, so the move is exact with asymmetric times too. Neither 2-opt nor
or-opt (segments of at most 3 nodes) can make it when both segments are long:
it is the move that shortens a 2-opt/or-opt-optimal tour most often, and a
shorter tour leaves time for more insertions.

Granular search (O(L K^2) per pass, K the candidate-list length): one of the
three new edges joins a node to one of its ``K`` fastest successors, a second
one joins a node to one of its fastest predecessors; the partial time gain
must stay positive (Lin-Kernighan's gain criterion) unless edges carry weights.
For each route position the best such move, applied when it improves
(score, -time) within the budget; passes until none does.

Units: times (s) and weights as in :class:`planners.route.data.RouteData`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from planners.route.data import EPS, RouteData, edge_times, np_sum

_INF = math.inf


@njit(cache=True)
def _route_positions(r, n):
    """Position of every node on the route (-1: not on it); the last node (the end,
    also the start on a closed tour) at L - 1, the first at 0 when they differ."""
    pos = np.full(n, -1, np.int64)
    for i in range(r.size):
        pos[r[i]] = i
    return pos


@njit(cache=True, inline="always")
def _exchange_delta(T, W, r, tf, has_weights, i, j, k):
    """(dt, ds) of the segment exchange at positions i < j < k."""
    a, b, c, d, e, f = r[i], r[i + 1], r[j], r[j + 1], r[k], r[k + 1]
    dt = T[a, d] + T[e, b] + T[c, f] - tf[i] - tf[j] - tf[k]
    ds = 0.0
    if has_weights:
        ds = W[a, d] + W[e, b] + W[c, f] - W[a, b] - W[c, d] - W[e, f]
    if math.isnan(dt):
        dt = _INF
    return dt, ds


@njit(cache=True)
def _best_exchange_at(T, W, r, tf, pos, near_out, near_in, has_weights, time_now, limit, x_pos):
    """The best improving exchange with one new edge out of r[x_pos] to one of its
    fastest successors: (key, i, j, k), i < 0 when there is none."""
    L = r.size
    K = near_out.shape[1]
    x = r[x_pos]
    best_key, bi, bj, bk = -_INF, -1, -1, -1
    for c1 in range(K):
        y = near_out[x, c1]
        py = L - 1 if y == r[L - 1] else pos[y]
        g1 = tf[x_pos] - T[x, y]  # the new edge x -> y replaces x's route edge
        if not has_weights and not g1 > 0:
            break  # sorted: no faster successor follows
        if py <= 0:
            continue
        # the second removed edge is the one into y (r[py - 1] -> y): the gain so far, before the
        # second new edge z -> hub (Lin-Kernighan's criterion: it must stay positive)
        g2 = g1 + tf[py - 1]
        for role in range(3):
            if role == 0:  # x = a (i), y = d (j + 1); z = e among b's fastest predecessors
                i, j = x_pos, py - 1
                if j < i + 1 or j + 1 > L - 2:
                    continue
                hub = r[i + 1]
            elif role == 1:  # x = e (k), y = b (i + 1); z = c among f's fastest predecessors
                i, k = py - 1, x_pos
                if i < 0 or i + 1 > k - 1:
                    continue
                hub = r[k + 1]
            else:  # x = c (j), y = f (k + 1); z = a among d's fastest predecessors
                j, k = x_pos, py - 1
                if k < j + 1 or j < 1:
                    continue
                hub = r[j + 1]
            for c2 in range(K):
                z = near_in[hub, c2]
                if not has_weights and not g2 - T[z, hub] > 0:
                    break  # sorted: no faster edge into hub follows
                pz = pos[z]
                if pz < 0:
                    continue
                if role == 0:
                    k = pz
                    if k < j + 1 or k > L - 2:
                        continue
                elif role == 1:
                    j = pz
                    if j < i + 1 or j > k - 1:
                        continue
                else:
                    i = pz
                    if i > j - 1:
                        continue
                dt, ds = _exchange_delta(T, W, r, tf, has_weights, i, j, k)
                if not math.isfinite(dt) or not (time_now + dt <= limit or dt <= 0):
                    continue
                if not (ds > EPS or (ds >= -EPS and dt < -EPS)):
                    continue
                key = ds * 1e6 - dt
                if key > best_key:
                    best_key, bi, bj, bk = key, i, j, k
    return best_key, bi, bj, bk


@njit(cache=True)
def _route_state(T, r, n):
    """Edge times, the route's time and the node positions (a closed tour's start at 0)."""
    tf = edge_times(T, r)
    pos = _route_positions(r, n)
    if r[0] == r[r.size - 1]:
        pos[r[0]] = 0  # the end is never a new edge's head, the start may be a
    return tf, np_sum(tf), pos


@njit(cache=True)
def _exchanged(r, i, j, k):
    """r with r[i + 1 .. j] and r[j + 1 .. k] swapped."""
    return np.concatenate((r[:i + 1], r[j + 1:k + 1], r[i + 1:j + 1], r[k + 1:]))


@njit(cache=True)
def _segment_exchange(r, T, W, near_out, near_in, has_weights, limit, max_moves):
    """Round the route's positions, applying each position's best move, until a whole
    round (L - 1 positions in a row on the same route) finds none, or ``max_moves``."""
    n = T.shape[0]
    L = r.size
    if L < 4:
        return r.copy()
    tf, time_now, pos = _route_state(T, r, n)
    x_pos = done = idle = 0
    while done < max_moves and idle < L - 1:
        _, i, j, k = _best_exchange_at(T, W, r, tf, pos, near_out, near_in, has_weights, time_now, limit, x_pos)
        if i >= 0:
            r = _exchanged(r, i, j, k)
            tf, time_now, pos = _route_state(T, r, n)
            done += 1
            idle = 0
        else:
            x_pos = (x_pos + 1) % (L - 1)
            idle += 1
    return r


def segment_exchange(data: RouteData, route, max_moves: int = 100000, limit: float | None = None) -> list[int]:
    """Segment exchanges (see the module docstring) on ``data.near`` / ``data.near_in``
    until none improves (score, -time) within the budget (``limit``, s: another time
    limit, e.g. ``math.inf`` to shorten an over-budget route); the result is feasible if
    ``route`` is."""
    r = np.asarray(route, np.int64)
    if len(r) < 4:
        return [int(v) for v in r]
    return _segment_exchange(r, data.T, data.W, data.near, data.near_in, data.has_weights,
                             data.budget + data.tol if limit is None else float(limit), int(max_moves)).tolist()
