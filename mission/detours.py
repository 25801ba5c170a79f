"""Detours round strong water: edges the believed current blocks.

Somewhere on an edge's polyline the current may outrun the vehicle (its
component across the edge exceeds the speed, or the ground speed along it
falls to the crawl floor): the travel-time law then calls the polyline
infeasible. The vehicle can still fly the edge: LOP-P plans round the strong
water. TOM-P's estimate of such an edge is the time of a detour of the same
kind:

- the stretch of the polyline from its first to its last infeasible piece
  is pushed sideways, to either side, by ``OFFSETS_M`` (m), with a run-in
  and a run-out of ``TAPERS`` times the offset along the polyline (a
  trapezoid bump, the rest of the polyline kept; a stretch blocked up to a
  waypoint rises from the waypoint over the run-in, so the vehicle leaves
  or arrives at an angle to the edge), and each candidate is resampled
  evenly by arc length to the edge's sample count;
- every candidate of every blocked edge is timed in one batch by the shared
  travel-time law, and kept only if it is feasible both as timed and at the
  risk model's coarse sampling (:func:`coarse_paths`: the
  ensemble's times of the edge are then the members' own, not a ratio of 1)
  and it stays inside the mission area and farther than the clearance
  from land (checked every ``LAND_STEP_M`` along its pieces);
- the fastest candidate kept is the edge's polyline; where none is, the
  candidate with the least infeasible length is pushed again (``ROUNDS``
  in all: two vortices on one edge). An edge with no feasible candidate
  after that keeps an infinite time.

Slow water is the same search for a feasible edge: where somewhere on its
polyline the ground speed falls below ``SLOW_FRACTION`` of the through-water
speed, the stretch from the first to the last such piece is pushed aside
alike (:func:`detour_slow`), and the fastest candidate is kept only where
it beats the polyline's own time (again, from the new polyline, while a
push gains). A current that nearly stops the vehicle is flown round by
LOP-P; an estimate through it can be 3x LOP-P's time (stress-76010: an
edge home estimated at 6871 s through such water, while LOP-P planned the
way home from near the edge's start in 2206 s).

The detour is what TOM-P's estimate, the risk model's ensemble times and
LOP-P's warm start all use (:class:`mission.estimates.EdgeEstimates`).
"""
from __future__ import annotations

import math

import numpy as np

from models.vehicle import MIN_GROUND_SPEED_FRACTION, travel_time

__all__ = ["detour_blocked", "detour_slow", "blocked_pieces", "slow_pieces", "slow_edges", "SLOW_FRACTION", "coarse_paths", "COARSE_SAMPLES", "segments_clear", "OFFSETS_M", "TAPERS", "ROUNDS", "BATCH"]

#: samples per edge polyline when it is timed in every member (8 pieces)
COARSE_SAMPLES = 9


def coarse_paths(paths: np.ndarray, samples: int = COARSE_SAMPLES) -> np.ndarray:
    """``samples`` of the samples (evenly spread, ends kept) of polylines (E, n, 3) m."""
    P = np.asarray(paths, float)
    n = P.shape[-2]
    if n <= samples:
        return P
    idx = np.unique(np.round(np.linspace(0, n - 1, samples)).astype(int))
    return P[..., idx, :]


#: a piece whose ground speed is below this fraction of the through-water speed is slow water: an edge
#: through it is offered the same detours as a blocked one, kept where one is faster (a current that nearly
#: stops the vehicle: LOP-P flies round it, a fixed polyline would crawl through it)
SLOW_FRACTION = 0.5
#: how far a detour pushes the blocked stretch sideways, m (each to either side)
OFFSETS_M = (150.0, 300.0, 600.0, 1200.0, 2400.0, 4000.0)
#: a detour's run-in and run-out along the polyline, in offsets
TAPERS = (0.3, 0.75, 2.0)
#: blocked edges searched together (36 candidates each of 2 n - 1 samples: about 10 MB for 40-sample edges)
BATCH = 128
#: pushes of a blocked stretch at most (a second one: another strong patch on the same edge)
ROUNDS = 3
#: land is checked along a detour's pieces at least every this many metres: the signed distance changes by
#: at most 1 m per metre, so a piece whose checks all exceed the clearance c stays c - 12.5 m from land
LAND_STEP_M = 25.0


def segments_clear(terrain, starts, ends, clearance_m: float, step_m: float = 10.0) -> np.ndarray:
    """(M,) whether each segment ``starts[k] -> ends[k]`` ((M, 2 or 3) m, in
    the horizontal) stays farther than ``clearance_m`` from land, in one
    signed-distance query: each sampled every ``step_m`` (m) or less, ends
    included."""
    A = np.asarray(starts, float)[:, :2]
    B = np.asarray(ends, float)[:, :2]
    if not len(A):
        return np.zeros(0, bool)
    counts = np.array([max(int(np.ceil(d / step_m)), 1) for d in map(math.dist, B.tolist(), A.tolist())])
    seg = np.repeat(np.arange(len(A)), counts + 1)
    first = np.concatenate([[0], np.cumsum(counts + 1)[:-1]])
    k = np.arange(len(seg)) - first[seg]
    t = k * (1.0 / counts[seg])  # np.linspace(0, 1, n + 1), exactly
    t[k == counts[seg]] = 1.0
    pts = A[seg] + t[:, None] * (B[seg] - A[seg])
    ok = terrain.signed_distance(pts) > clearance_m
    return np.logical_and.reduceat(ok, first)


def blocked_pieces(tt, speed) -> np.ndarray:
    """(B, n - 1) the pieces a :class:`models.vehicle.TravelTime` found
    infeasible (their ground speed is the crawl floor, the law's mark)."""
    floor = MIN_GROUND_SPEED_FRACTION * np.broadcast_to(np.asarray(speed, float), tt.ground_speed.shape)
    return (tt.ground_speed <= floor) & (tt.piece_length_m > 0)


def slow_pieces(tt, speed) -> np.ndarray:
    """(B, n - 1) the pieces of slow water a :class:`models.vehicle.TravelTime`
    found: ground speed below ``SLOW_FRACTION`` of the through-water speed
    (the blocked pieces among them)."""
    floor = SLOW_FRACTION * np.broadcast_to(np.asarray(speed, float), tt.ground_speed.shape)
    return (tt.ground_speed < floor) & (tt.piece_length_m > 0)


def slow_edges(tt, speed) -> np.ndarray:
    """(B,) the polylines a :class:`models.vehicle.TravelTime` found feasible
    that cross slow water somewhere (:func:`slow_pieces`): a detour may be faster."""
    return tt.feasible & slow_pieces(tt, speed).any(axis=1)


def _arc(P: np.ndarray) -> np.ndarray:
    """(..., n) arc length at each sample of polylines (..., n, 3), m."""
    d = np.linalg.norm(np.diff(P, axis=-2), axis=-1)
    return np.concatenate([np.zeros(d.shape[:-1] + (1,)), np.cumsum(d, axis=-1)], axis=-1)


def _points_at(P: np.ndarray, cum: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(R, q, 3) the points at arc lengths x (R, q) m along polylines P (R, m, 3)
    whose arc lengths at the samples are ``cum`` (R, m)."""
    rows = np.arange(len(P))[:, None]
    k = np.clip(_samples_at_or_before(cum, x) - 1, 0, P.shape[1] - 2)  # (R, q) the piece of each x
    c0, c1 = cum[rows, k], cum[rows, k + 1]
    frac = np.clip(np.where(c1 > c0, (x - c0) / np.where(c1 > c0, c1 - c0, 1.0), 0.0), 0.0, 1.0)
    return P[rows, k] + frac[..., None] * (P[rows, k + 1] - P[rows, k])


def _samples_at_or_before(cum: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(R, q) how many of each row's increasing ``cum`` (R, m) are <= each of
    its ``x`` (R, q): one stable sort of the rows' values together (a ``cum``
    entry sorts before an equal ``x``), an x's place in it less its place
    among the x's."""
    R, m = cum.shape
    q = x.shape[1]
    order = np.argsort(np.concatenate([cum, x], axis=1), axis=1, kind="stable")
    place = np.empty_like(order)
    place[np.arange(R)[:, None], order] = np.arange(m + q)[None]
    among = np.empty_like(x, dtype=order.dtype)
    among[np.arange(R)[:, None], np.argsort(x, axis=1, kind="stable")] = np.arange(q)[None]
    return place[:, m:] - among


def _resample_rows(P: np.ndarray, n: int) -> np.ndarray:
    """Polylines (R, m, 3) resampled to n samples each, evenly by arc length (ends kept)."""
    cum = _arc(P)
    out = _points_at(P, cum, np.linspace(0.0, 1.0, n)[None] * cum[:, -1:])
    out[:, 0], out[:, -1] = P[:, 0], P[:, -1]
    return out


def _candidates(P: np.ndarray, blocked: np.ndarray):
    """The detours of polylines P (B, n, 3) whose pieces ``blocked`` (B, n - 1)
    are infeasible: (B, C, n, 3) candidates (C = 2 sides x offsets x tapers,
    see the module docstring)."""
    B, n, _ = P.shape
    dense = np.empty((B, 2 * n - 1, 3))
    dense[:, 0::2] = P
    dense[:, 1::2] = 0.5 * (P[:, 1:] + P[:, :-1])
    s = _arc(dense)  # (B, 2n - 1)
    s_piece = _arc(P)
    first = np.argmax(blocked, axis=1)
    last = blocked.shape[1] - 1 - np.argmax(blocked[:, ::-1], axis=1)
    rows = np.arange(B)
    s_a, s_b, L = s_piece[rows, first], s_piece[rows, last + 1], s_piece[:, -1]
    h = np.array([side * o for side in (1.0, -1.0) for o in OFFSETS_M for _ in TAPERS])  # (C,)
    run = np.array([o * t for _ in (1.0, -1.0) for o in OFFSETS_M for t in TAPERS])
    s_in = np.maximum(s_a[:, None] - run[None], 0.0)  # (B, C)
    s_out = np.minimum(s_b[:, None] + run[None], L[:, None])
    # a stretch blocked up to a waypoint: the waypoint stays, the push rises over the run from it (the
    # vehicle leaves, or arrives, at an angle to the edge instead of across it)
    top_a = np.maximum(s_a[:, None], np.minimum(run[None], s_b[:, None]))
    top_b = np.maximum(np.minimum(s_b[:, None], L[:, None] - run[None]), top_a)
    ss = s[:, None, :]  # (B, 1, 2n-1)
    up = np.clip((ss - s_in[..., None]) / np.maximum(top_a - s_in, 1e-9)[..., None], 0.0, 1.0)
    down = np.clip((s_out[..., None] - ss) / np.maximum(s_out - top_b, 1e-9)[..., None], 0.0, 1.0)
    w = np.minimum(up, down)
    w[..., 0] = w[..., -1] = 0.0  # the waypoints stay where they are
    chord = _points_at(dense, s, s_out) - _points_at(dense, s, s_in)  # (B, C, 3)
    normal = np.stack([-chord[..., 1], chord[..., 0], np.zeros(chord.shape[:-1])], axis=-1)
    normal /= np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-9)
    moved = dense[:, None] + (w * h[None, :, None])[..., None] * normal[:, :, None, :]
    C = len(h)
    return _resample_rows(moved.reshape(B * C, 2 * n - 1, 3), n).reshape(B, C, n, 3)


def _screened(terrain, area, cands: np.ndarray, clearance_m: float) -> np.ndarray:
    """(..., ) whether the samples of polylines ``cands`` (..., n, 3) all lie
    inside the mission area (``area`` ((x0, x1), (y0, y1)) m, or None) and
    farther than the clearance from land: one query, before the pieces'
    finer check (:func:`_clear`)."""
    ok = np.ones(cands.shape[:-2], bool)
    if area is not None:
        (x0, x1), (y0, y1) = area
        x, y = cands[..., 0], cands[..., 1]
        ok = ((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)).all(axis=-1)
    if terrain is not None and getattr(terrain, "has_land", False):
        sd = terrain.signed_distance(cands[..., :2].reshape(-1, 2)).reshape(cands.shape[:-1])
        ok &= (sd > clearance_m).all(axis=-1)
    return ok


def _clear(terrain, cands: np.ndarray, clearance_m: float) -> np.ndarray:
    """(R,) whether the pieces of polylines ``cands`` (R, n, 3) stay clear of
    land (:func:`segments_clear`)."""
    R, n, _ = cands.shape
    if terrain is None or not getattr(terrain, "has_land", False):
        return np.ones(R, bool)
    clear = segments_clear(terrain, cands[:, :-1].reshape(-1, 3), cands[:, 1:].reshape(-1, 3), clearance_m,
                           LAND_STEP_M)
    return clear.reshape(R, n - 1).all(axis=1)


def detour_blocked(paths: np.ndarray, current, speed: float, t0: float, terrain=None, clearance_m: float = 30.0,
                   area=None, coarse: int | None = None):
    """Detours of the polylines ``paths`` (B, n, 3) m that are infeasible in
    ``current`` at the through-water speed ``speed`` (m/s) from mission time
    ``t0`` (s) (see the module docstring), inside ``area`` ((x0, x1), (y0,
    y1)) m when given and ``clearance_m`` (m) from land; ``coarse``: the
    risk model's samples per polyline (default its own). Returns (polylines
    (B, n, 3): the detour, or the polyline given where none was found;
    their times (B,) s, inf where none was found; whether each is a detour
    (B,) bool). Searched ``BATCH`` edges at a time (each edge's detour is
    its own: the batches bound the candidates' memory, not the answer)."""
    return _in_batches(paths, current, speed, t0, terrain, clearance_m, area, coarse, None)


def detour_slow(paths: np.ndarray, current, speed: float, t0: float, own_s, terrain=None,
                clearance_m: float = 30.0, area=None, coarse: int | None = None):
    """Detours of the feasible polylines ``paths`` (B, n, 3) m through slow
    water (:func:`slow_pieces`) in ``current`` at ``speed`` (m/s) from
    ``t0`` (s), found as :func:`detour_blocked` finds them (the stretch from
    the first to the last slow piece pushed aside; a second push round slow
    water the first left) and kept only where faster than the polylines' own
    times ``own_s`` (B,) s. Returns (polylines (B, n, 3); their times (B,)
    s, ``own_s`` where no detour is faster; whether each is a detour (B,) bool)."""
    return _in_batches(paths, current, speed, t0, terrain, clearance_m, area, coarse, np.asarray(own_s, float))


def _in_batches(paths, current, speed, t0, terrain, clearance_m, area, coarse, own_s):
    """:func:`_detour_batch` over ``BATCH`` polylines at a time (each edge's
    detour is its own: the batches bound the candidates' memory)."""
    P = np.asarray(paths, float)
    parts = [_detour_batch(P[k:k + BATCH], current, speed, t0, terrain, clearance_m, area, coarse,
                           None if own_s is None else own_s[k:k + BATCH])
             for k in range(0, len(P), BATCH)] or [(P.copy(), np.zeros(0), np.zeros(0, bool))]
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))


def _detour_batch(paths: np.ndarray, current, speed: float, t0: float, terrain, clearance_m: float, area, coarse,
                  own_s: np.ndarray | None = None):
    """:func:`detour_blocked` (``own_s`` None) or :func:`detour_slow` (the
    polylines' own times ``own_s`` (B,) s to beat) of one batch of polylines
    (B, n, 3) m."""
    coarse = COARSE_SAMPLES if coarse is None else int(coarse)
    slow = own_s is not None
    given = np.asarray(paths, float)
    P = given.copy()
    B, n, _ = P.shape
    start = np.full(B, np.inf) if own_s is None else np.asarray(own_s, float).copy()
    times = start.copy()
    avoided = slow_pieces if slow else blocked_pieces  # (slow pieces include the blocked ones)
    avoid = avoided(travel_time(P, current, speed, t0=t0), speed)
    todo = np.arange(B)
    for _ in range(ROUNDS):
        todo = todo[avoid[todo].any(axis=1)]
        if not len(todo):
            break
        cands = _candidates(P[todo], avoid[todo])
        C = cands.shape[1]
        flat = cands.reshape(-1, n, 3)
        tt = travel_time(flat, current, speed, t0=t0)
        ok = (tt.feasible & travel_time(coarse_paths(flat, coarse), current, speed, t0=t0).feasible).reshape(-1, C)
        # the fastest feasible candidate clear of land; failing that, the least blocked one, to push again
        key = np.where(ok, tt.time_s.reshape(-1, C), 1e30 + tt.infeasible_m.reshape(-1, C))
        pick = _first_allowed(key, cands, terrain, area, clearance_m)
        rows = np.nonzero(pick >= 0)[0]
        t_pick = tt.time_s.reshape(-1, C)[rows, pick[rows]]
        won = ok[rows, pick[rows]] & (t_pick < times[todo[rows]])
        moved = rows[won] if slow else rows  # a blocked edge's least blocked candidate is pushed again
        P[todo[moved]] = cands[moved, pick[moved]]
        times[todo[rows[won]]] = t_pick[won]
        again = avoided(tt, speed).reshape(len(todo), C, n - 1)
        avoid[todo] = False  # pushed again only where the pick still crosses water to avoid
        if slow:
            avoid[todo[rows[won]]] = again[rows[won], pick[rows[won]]]
        else:
            avoid[todo[rows]] = again[rows, pick[rows]] & ~won[:, None]
    found = times < start
    P[~found] = given[~found]
    return P, times, found


def _first_allowed(key: np.ndarray, cands: np.ndarray, terrain, area, clearance_m: float) -> np.ndarray:
    """(B,) for each row of candidates ``cands`` (B, C, n, 3), the one of
    least ``key`` (B, C) inside the area whose pieces stay clear of land
    (-1: none): the samples of all screened in one query
    (:func:`_screened`), then the rows' best survivors' pieces checked
    together, the next where one fails."""
    screen = _screened(terrain, area, cands, clearance_m)
    order = np.argsort(np.where(screen, key, np.inf), axis=1, kind="stable")
    survivors = screen.sum(axis=1)
    B = len(key)
    pick = np.full(B, -1)
    rank = np.zeros(B, int)
    pending = survivors > 0
    while pending.any():
        r = np.nonzero(pending)[0]
        c = order[r, rank[r]]
        clear = _clear(terrain, cands[r, c], clearance_m)
        pick[r[clear]] = c[clear]
        rank[r] += 1
        pending[r[clear]] = False
        pending[r[rank[r] >= survivors[r]]] = False
    return pick
