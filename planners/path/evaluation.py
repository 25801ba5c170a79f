"""The one path evaluation every path planner, reference and comparison uses.

``evaluate_paths(problem, samples)`` judges a whole population of polylines
(B, m, 3) at once. Its verdict does not depend on how densely a path is
sampled: a polyline is the path, and inserting points on its pieces changes
neither its validity nor (beyond 0.1 %) its time, because

- pieces are refined where the world could hide something between samples:
  no piece longer than a quarter of the current field's length scale
  (:attr:`models.ocean.CurrentField.length_scale_m`), than the sea floor's
  grid, or than the distance a moving obstacle's tabulated drift takes to
  change (``speed * dt_s``); a path is cut into at most
  :data:`planners.path.verdict.MAX_REFINED_PIECES` pieces (longer ones, with
  a warning, in worlds whose length scale asks for more: only the travel
  time's accuracy suffers, land and obstacles are judged exactly on pieces of
  any length);
- land is judged against the exact coastline geometry: a piece is certified
  clear by a proven lower bound of the distance to land
  (:meth:`models.terrain.Terrain.clearance_lower_bound`, 1-Lipschitz along
  the piece), and every piece that bound cannot certify gets its exact
  clearance (:meth:`models.terrain.Terrain.segment_clearance`);
- obstacles are judged exactly along each piece at the times the vehicle
  passes (:meth:`models.obstacles.Obstacles.path_clearance`: closest point
  for static ones, closest approach of the relative linear motion for
  moving ones);
- the current is taken on the refined pieces, where and when the vehicle is;
- the sea floor is bounded along a piece by its grid's largest slope;
- the yaw rate of a corner is its turn over the time between the middles of
  the straight runs on either side (collinear points do not split a run, nor
  do points collinear to within the rounding of their pieces' headings, as a
  flown track cut micrometres past a sample: :func:`planners.path.verdict.corner_tolerance`;
  a repeated point carries the heading on, so a corner with its point twice
  is the same corner: :func:`planners.path.verdict.incoming_pieces`),
  judged at the ground speed plus the problem's corner margin
  (:attr:`planners.problems.PathProblem.corner_margin_m_s`: k_sigma times the
  believed current's error, so that a corner at the limit in the belief is
  within it where the true current runs that much faster along the track).

Violation terms (the paper's eq. 15), each the path integral of a normalised
excess (units: metres of path weighted by how badly they violate):

- ``collision``: pieces closer to land than ``clearance_m`` (by how much) and
  pieces closer than ``clearance_m`` to an obstacle's inflated sphere
  (radius + k_sigma * sigma), / 10 m;
- ``yaw_rate``: (|yaw rate at the ground speed plus the corner margin| - limit) / limit;
- ``pitch``: (|pitch| - limit) / limit;
- ``depth``: distance outside the vehicle's depth band, or below the sea
  floor less ``bathymetry_clearance_m`` where a bathymetry is given, / 10 m;
- ``bounds``: distance outside the horizontal search box / 10 m;
- ``current``: pieces where the current cannot be beaten (see ``ground_speed``);
- ``endpoints``: how far the path's first and last samples are from the
  problem's start and goal, / 10 m (a path that stops short is not valid).

Two implementations compute it: this module's numpy code is the definition
(``backend="numpy"``); by default the same steps run as compiled kernels
(:mod:`planners.path._compiled_evaluation`, :mod:`models._compiled_physics`), which
the tests hold to the definition (identical verdicts; times, costs and
violations within 1e-9 relative).

``cost = time + penalty_s_per_m * violation`` (s) is the eq. 15 cost. The
evaluation also reports each path's smallest clearance to land and to every
obstacle's inflated surface (exact below the required clearance, a lower
bound above it; exact everywhere with ``exact=True``).
"""
from __future__ import annotations

import math

import numpy as np

from models.spline import piece_geometry
from models.vehicle import travel_time
from planners.path.speed_profile import (
    PASSES,
    piece_currents,
    piece_frames,
    piece_optimum,
    speed_rate,
)
from planners.path.verdict import (  # noqa: F401 (part of this module's interface)
    _AT_END_M,
    _CORNER_RAD,
    _CROSSING_M,
    _EXACT_MARGIN_M,
    _INSIDE_LAND_M,
    _LENGTH_SCALE_M,
    _LONE_PIECE_M,
    _MAX_TURN_RAD,
    _MIN_DT_S,
    _MIN_HALF_RUN_M,
    DEFAULT_PENALTY_S_PER_M,
    VIOLATION_TERMS,
    PathEvaluation,
    incoming_pieces,
    max_piece_length,
    objective_cost,
    path_piece_lengths,
    piece_speeds,
    refined_speeds,
    start_turn,
    track_corners,
)
from planners.problems import PathProblem, PathResult, Status

__all__ = ["PathEvaluation", "evaluate_paths", "path_result", "best_speeds", "refine_polylines", "max_piece_length",
           "refined_travel_time", "BACKENDS",
           "corner_yaw_rate", "VIOLATION_TERMS", "DEFAULT_PENALTY_S_PER_M"]

def _sample_weights(piece_len: np.ndarray) -> np.ndarray:
    """Length attributed to each sample: half of each adjacent piece."""
    w = np.zeros(piece_len.shape[:-1] + (piece_len.shape[-1] + 1,))
    w[..., 1:] += 0.5 * piece_len
    w[..., :-1] += 0.5 * piece_len
    return w


# --------------------------------------------------------------------------- refinement


def refine_polylines(P: np.ndarray, max_piece_m: float):
    """Insert evenly spaced points on every piece longer than ``max_piece_m``
    (longer on a path that would otherwise be cut into more than
    :data:`planners.path.verdict.MAX_REFINED_PIECES` pieces:
    :func:`planners.path.verdict.path_piece_lengths`).

    P : (B, m, 3). Returns ``(Q, index)``: the refined polylines (B, M, 3),
    padded to a common length by repeating the last point (zero-length pieces
    change nothing), and ``index`` (B, m), where each original sample lies in Q.
    """
    B, m, _ = P.shape
    d = np.diff(P, axis=1)
    seg = np.sqrt(np.einsum("...i,...i->...", d, d))
    if not math.isfinite(max_piece_m) or max_piece_m <= 0 or not np.isfinite(seg).all() \
            or seg.max(initial=0.0) <= max_piece_m:
        return P, np.broadcast_to(np.arange(m), (B, m))
    L = path_piece_lengths(P, max_piece_m)
    n = np.maximum(np.ceil(seg / L[:, None]), 1).astype(np.int64)  # sub-pieces per piece
    index = np.concatenate([np.zeros((B, 1), np.int64), np.cumsum(n, axis=1)], axis=1)
    M = int(index[:, -1].max()) + 1
    Q = np.repeat(P[:, -1:, :], M, axis=1)  # padding: the last point
    flat_n = n.ravel()
    piece = np.repeat(np.arange(flat_n.size), flat_n)
    first = np.repeat(np.cumsum(flat_n) - flat_n, flat_n)
    j = np.arange(piece.size) - first
    f = (j / flat_n[piece])[:, None]
    b_idx, k_idx = np.divmod(piece, m - 1)
    Q[b_idx, index[b_idx, k_idx] + j] = P[b_idx, k_idx] + f * d[b_idx, k_idx]
    Q[np.arange(B), index[:, -1]] = P[:, -1]
    return Q, index


def refined_travel_time(samples: np.ndarray, field, speed, t0: float, max_piece_m: float,
                        backend: str = "compiled"):
    """The travel-time law on polylines (B, m, 3) refined to ``max_piece_m``
    at ``speed`` (m/s: a number, or one per piece (B, m - 1), which each
    refined piece takes from its piece): ``(arrival (B, m) s at the original
    samples, feasible (B,), TravelTime of the refined pieces, refined points
    Q, index)``."""
    Q, index = refine_polylines(np.asarray(samples, float), max_piece_m)
    tt = travel_time(Q, field, refined_speeds(speed, index, Q.shape[1]), t0=t0, backend=backend)
    return np.take_along_axis(tt.arrival_s, index, axis=-1), tt.feasible, tt, Q, index


def corner_yaw_rate(P: np.ndarray, arrival_s: np.ndarray, lead_m=None, margin_m_s: float = 0.0) -> np.ndarray:
    """Yaw rate (rad/s) at the interior vertices of polylines P (..., m, 3)
    flown with ``arrival_s`` (..., m).

    A vertex where the horizontal track turns by theta is a corner the
    vehicle rounds on an arc that fits within half of the shorter straight
    run next to it (a run ends at the previous / next corner or at the path's
    end, so points inserted on a straight piece change nothing): tangent
    length ``t = min(run_before, run_after) / 2``, radius ``t / tan(theta/2)``,
    and the yaw rate is the ground speed at the vertex over that radius. For
    finely sampled smooth paths (equal pieces l) this is the discrete turn
    rate ``theta g / l``. Pieces without horizontal length have no heading
    (a repeated point: the track comes in on the piece before it, its turn
    and ground speed those of that piece, :func:`planners.path.verdict.incoming_pieces`);
    a vertex that is not a corner (its turn within its pieces' heading
    rounding, :func:`planners.path.verdict.corner_tolerance`) turns by nothing.
    ``lead_m`` (...,) m: a straight run flown before the path's start that
    continues into it (:func:`planners.path.verdict.start_turn`), added to
    the run before the first corner. ``margin_m_s`` (m/s >= 0): added to
    every corner's ground speed (the problem's
    :attr:`~planners.problems.PathProblem.corner_margin_m_s`). Returns (..., m - 2)."""
    m = P.shape[-2]
    if m < 3:
        return np.zeros(P.shape[:-2] + (0,))
    _, horiz, dpsi, corner = track_corners(P)  # corner (..., m-2): vertex k + 1
    s = np.concatenate([np.zeros(horiz.shape[:-1] + (1,)), np.cumsum(horiz, axis=-1)], axis=-1)  # (..., m)
    k = np.arange(1, m - 1)
    prev = np.where(corner, k, 0)
    prev = np.maximum.accumulate(np.concatenate([np.zeros(prev.shape[:-1] + (1,), int), prev[..., :-1]], -1), -1)
    nxt = np.where(corner, k, m - 1)
    nxt = np.concatenate([nxt[..., 1:], np.full(nxt.shape[:-1] + (1,), m - 1)], -1)
    nxt = np.flip(np.minimum.accumulate(np.flip(nxt, -1), -1), -1)
    sk = s[..., 1:-1]
    s_prev = np.take_along_axis(s, prev, -1)
    if lead_m is not None:
        s_prev = s_prev - np.where(prev == 0, np.asarray(lead_m, float)[..., None], 0.0)
    run = np.minimum(sk - s_prev, np.take_along_axis(s, nxt, -1) - sk)
    dt = np.diff(arrival_s, axis=-1)
    j = np.maximum(incoming_pieces(horiz), 0)  # the piece the track comes in on (past repeated points)
    h_in, dt_in = np.take_along_axis(horiz, j, -1), np.take_along_axis(dt, j, -1)
    g = (horiz[..., 1:] + h_in) / np.maximum(dt[..., 1:] + dt_in, _MIN_DT_S)  # m/s at the vertex
    g = g + float(margin_m_s)
    dpsi = np.where(corner, dpsi, 0.0)  # a vertex that is not a corner turns by nothing (its rounding)
    half = 0.5 * np.minimum(np.abs(dpsi), _MAX_TURN_RAD)
    from models import det_numpy  # (numpy's tan rounds by the CPU's SIMD kernels)

    return np.sign(dpsi) * g * det_numpy.tan(half) / np.maximum(0.5 * run, _MIN_HALF_RUN_M)


# --------------------------------------------------------------------------- the evaluation


def _land(problem, Q, seg, exact: bool):
    """Penetration (B, M-1) of each piece into land's clearance band, m, and
    each piece's clearance to land (B, M-1), m."""
    terrain = problem.terrain
    if terrain is None or not (getattr(terrain, "has_land", True) or getattr(terrain, "out_of_area_is_land", False)):
        return np.zeros(seg.shape), np.full(seg.shape, np.inf)
    c = problem.clearance_m
    a, b = Q[:, :-1], Q[:, 1:]
    zero = seg <= 0  # padding (or a repeated point): judged as the point where no piece has length
    lone = zero & ~(~zero).any(axis=-1, keepdims=True)
    if hasattr(terrain, "clearance_lower_bound"):
        lb = terrain.clearance_lower_bound(Q[..., :2])
        clr = np.minimum(lb[:, :-1], lb[:, 1:]) - 0.5 * seg  # proven lower bound along the piece
        todo = ~zero & ((clr < c + _EXACT_MARGIN_M) | exact)
        if todo.any() and not exact:
            # a piece with an end inside land is invalid whatever its exact clearance: no distance query
            inside = terrain.contains(Q[..., :2])
            wet = ~(inside[:, :-1] | inside[:, 1:])
            clr = np.where(todo & ~wet, np.minimum(clr, _INSIDE_LAND_M), clr)
            todo &= wet
        if todo.any():
            clr[todo] = terrain.segment_clearance(a[todo], b[todo])
        if lone.any():
            clr[lone] = terrain.segment_clearance(a[lone], a[lone] + np.array([_LONE_PIECE_M, 0.0, 0.0]))
    else:  # a terrain without exact geometry: its signed distance at the ends
        sd = terrain.signed_distance(Q[..., :2])
        clr = np.minimum(sd[:, :-1], sd[:, 1:])
    clr = np.where(zero & ~lone, np.inf, clr)
    pen = np.maximum(c - clr, 0.0)
    crossing = clr <= 0.0  # touching or crossing the coast is a collision whatever the clearance
    if crossing.any():  # plus the depth of the crossing (a gradient for the optimisers)
        sd = terrain.signed_distance(Q[..., :2])
        deep = np.maximum(-np.minimum(sd[:, :-1], sd[:, 1:]), 0.0)
        pen = np.where(crossing, pen + _CROSSING_M + deep, pen)
    return pen, clr


#: The evaluation's implementations: "compiled" (numba, the default) and "numpy" (the reference).
BACKENDS = ("compiled", "numpy")


def evaluate_paths(problem: PathProblem, samples: np.ndarray,
                   penalty_s_per_m: float = DEFAULT_PENALTY_S_PER_M,
                   current=None, exact: bool = False, backend: str = "compiled", speeds=None) -> PathEvaluation:
    """Evaluate polylines ``samples`` (..., m, 3) for ``problem``.

    ``speeds`` (..., m - 1) m/s: the through-water speed of each piece (a
    refined piece takes its piece's); None: the vehicle's speed. The cost is
    the problem's objective (:class:`models.energy.Objective`: the travel
    time unless it says otherwise) plus the weighted violation, and with an
    energy model the evaluation reports each path's energy.

    ``current`` overrides the problem's field (the simulator judges a plan in
    the true current with the same code). ``exact=True`` computes the exact
    clearances to land and obstacles of every piece (the records do; the
    verdict is the same either way). ``backend``: ``"numpy"`` is the readable
    definition below; ``"compiled"`` (default) computes the same numbers
    (verdicts identical, times, costs and violations within 1e-9 relative)
    in one compiled pass per stage (:mod:`models._compiled_physics`); a world it
    does not know (a terrain, obstacle set or bathymetry of another class)
    is evaluated by the definition.
    """
    P0 = np.asarray(samples, float)
    batch_shape = P0.shape[:-2]
    P = P0.reshape((-1,) + P0.shape[-2:])
    field = problem.current if current is None else current
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    V = piece_speeds(problem, P0, speeds)
    V = V if np.ndim(V) == 0 else np.ascontiguousarray(V.reshape(P.shape[0], -1))
    ev = None
    if backend == "compiled" and P.shape[-2] >= 2 and P.shape[0] > 0:
        from planners.path._compiled_evaluation import evaluate_compiled

        ev = evaluate_compiled(problem, P, penalty_s_per_m, field, exact, V)
    if ev is None:
        ev = _evaluate_numpy(problem, P, penalty_s_per_m, field, exact, V)
    if batch_shape != (P.shape[0],):
        ev = _reshape(ev, batch_shape)
    return ev


def _evaluate_numpy(problem: PathProblem, P: np.ndarray, penalty_s_per_m: float, field,
                    exact: bool, V=None) -> PathEvaluation:
    """The definition: polylines P (B, m, 3) judged with numpy, shapely and the models' own queries,
    flown at the speeds V (a number, or (B, m - 1) m/s; None: the vehicle's)."""
    V = problem.vehicle.speed if V is None else V
    arrival, _, tt, Q, index = refined_travel_time(P, field, V, problem.start_time_s,
                                                   max_piece_length(problem, field), backend="numpy")
    seg = tt.piece_length_m
    collision, land_piece, obs_clr, piece_min = _collision_term(problem, Q, seg, tt.arrival_s, exact)
    w = _sample_weights(np.linalg.norm(np.diff(P, axis=-2), axis=-1))
    yaw_v, pitch_v = _kinematic_terms(problem, P, arrival, w)
    violations = {
        "collision": collision,
        "yaw_rate": yaw_v,
        "pitch": pitch_v,
        "depth": _depth_term(problem, Q, seg),
        "bounds": _box_term(problem, P, w),
        "current": tt.infeasible_m,
        "endpoints": _endpoint_term(problem, P),
    }
    total = sum(violations.values())
    cost, energy = objective_cost(problem, tt.time_s, tt.piece_time_s, refined_speeds(V, index, Q.shape[1]), total,
                                  penalty_s_per_m)
    ev = PathEvaluation(
        time_s=tt.time_s,
        length_m=seg.sum(-1),
        arrival_s=arrival,
        violations=violations,
        violation=total,
        cost=cost,
        land_clearance_m=land_piece.min(axis=-1),
        obstacle_clearance_m=obs_clr,
        pieces=int(Q.shape[1] - 1),
        piece_land_clearance_m=land_piece if exact else None,
        piece_obstacle_clearance_m=piece_min if exact else None,
        energy_j=energy,
    )
    return ev


def _collision_term(problem: PathProblem, Q: np.ndarray, seg: np.ndarray, arrival_s: np.ndarray, exact: bool):
    """Land and obstacles, judged on the refined pieces Q (B, n, 3) m of
    lengths ``seg`` (B, n - 1) m passed at ``arrival_s`` (B, n) s:
    ``(violation (B,) m, land clearance per piece (B, n - 1) m, obstacle
    clearance per path and obstacle (B, K) m, least obstacle clearance per
    piece (B, n - 1) m)``."""
    pen_land, land_piece = _land(problem, Q, seg, exact)
    collision = (pen_land * seg).sum(-1) / _LENGTH_SCALE_M
    obs = problem.obstacles
    K = len(obs) if obs is not None else 0
    obs_clr = np.full((Q.shape[0], K), np.inf)
    piece_min = np.full(seg.shape, np.inf)
    if K:
        reach = np.inf if exact else problem.clearance_m + _EXACT_MARGIN_M
        piece_min, obs_clr = obs.path_clearance(Q[:, :-1], Q[:, 1:], arrival_s[:, :-1], arrival_s[:, 1:],
                                                problem.k_sigma, reach)
        pen_obs = np.maximum(problem.clearance_m - piece_min, 0.0)
        collision = collision + (pen_obs * seg).sum(-1) / _LENGTH_SCALE_M
    return collision, land_piece, obs_clr, piece_min


def _kinematic_terms(problem: PathProblem, P: np.ndarray, arrival: np.ndarray, w: np.ndarray):
    """(yaw-rate, pitch) violations (B,) m along the track, at the original
    vertices P (B, m, 3) m (refinement adds no corners) reached at ``arrival``
    (B, m) s; ``w`` (B, m) m the samples' weights; the turn onto a path begun
    on the move counts in the yaw rate; every turn is judged at its ground
    speed plus the problem's corner margin."""
    veh = problem.vehicle
    piece_len = np.linalg.norm(np.diff(P, axis=-2), axis=-1)
    _, pitch, _ = piece_geometry(P)
    pitch_x = np.maximum(np.abs(pitch) - veh.max_pitch, 0.0) / veh.max_pitch
    pitch_v = (pitch_x * piece_len).sum(-1)
    start_v, lead = start_turn(problem, P, arrival)  # the turn onto a path begun on the move
    if P.shape[-2] >= 3:
        yr = corner_yaw_rate(P, arrival, lead, problem.corner_margin_m_s)
        yr_x = np.maximum(np.abs(yr) - veh.max_yaw_rate, 0.0) / veh.max_yaw_rate
        yaw_v = (yr_x * w[..., 1:-1]).sum(-1) + start_v
    else:
        yaw_v = start_v
    return yaw_v, pitch_v


def _depth_term(problem: PathProblem, Q: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """The depth band and the sea floor (B,) m: z is linear along a piece, so
    its ends decide the band; the floor is bounded along a piece by its
    largest slope."""
    z0, z1 = problem.vehicle.depth_range
    z_hi = np.maximum(Q[:, 1:, 2], Q[:, :-1, 2])
    z_lo = np.minimum(Q[:, 1:, 2], Q[:, :-1, 2])
    deepest = z1
    if problem.bathymetry is not None:
        bathy = problem.bathymetry
        floor = bathy.max_depth_at(Q[..., :2], problem.bathymetry_clearance_m)
        floor = np.where(np.isfinite(floor), floor, np.inf)  # unknown floor: the band only
        lowest = np.minimum(floor[:, 1:], floor[:, :-1]) - bathy.max_slope * 0.5 * seg
        deepest = np.minimum(z1, lowest)
    return ((np.maximum(z0 - z_lo, 0.0) + np.maximum(z_hi - deepest, 0.0)) * seg).sum(-1) / _LENGTH_SCALE_M


def _box_term(problem: PathProblem, P: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The horizontal search box (B,) m: it is convex, so the samples decide."""
    (x0, x1), (y0, y1), _ = problem.bounds
    out = (np.maximum(x0 - P[..., 0], 0) + np.maximum(P[..., 0] - x1, 0)
           + np.maximum(y0 - P[..., 1], 0) + np.maximum(P[..., 1] - y1, 0))
    return (out * w).sum(-1) / _LENGTH_SCALE_M


def _endpoint_term(problem: PathProblem, P: np.ndarray) -> np.ndarray:
    """The distance (B,) of the paths' ends from the start and the goal (beyond ``_AT_END_M``)."""
    ends = (np.linalg.norm(P[..., 0, :] - problem.start, axis=-1)
            + np.linalg.norm(P[..., -1, :] - problem.goal, axis=-1))
    return np.where(ends > _AT_END_M, ends, 0.0) / _LENGTH_SCALE_M


def _reshape(ev: PathEvaluation, shape) -> PathEvaluation:
    r = lambda a: None if a is None else a.reshape(shape + a.shape[1:])  # noqa: E731
    return PathEvaluation(time_s=r(ev.time_s), length_m=r(ev.length_m), arrival_s=r(ev.arrival_s),
                          violations={k: r(v) for k, v in ev.violations.items()}, violation=r(ev.violation),
                          cost=r(ev.cost), land_clearance_m=r(ev.land_clearance_m),
                          obstacle_clearance_m=r(ev.obstacle_clearance_m), pieces=ev.pieces,
                          piece_land_clearance_m=r(ev.piece_land_clearance_m),
                          piece_obstacle_clearance_m=r(ev.piece_obstacle_clearance_m), energy_j=r(ev.energy_j))


def path_result(problem: PathProblem, samples: np.ndarray, *, control_points=None,
                status: Status | None = None, message: str = "", evaluations: int = 0,
                history=None, info=None, penalty_s_per_m: float = DEFAULT_PENALTY_S_PER_M,
                speeds=None, speed_hint=None) -> PathResult:
    """Build a PathResult for one path by the shared evaluation.

    Without an explicit ``status`` it is ``valid`` when the path is valid and
    ``violating`` otherwise (:meth:`planners.base.Planner.plan` then settles a
    violating answer that the wall-clock cap stopped as ``timeout``).
    ``speeds`` (m - 1,) m/s: the speed of each piece; None: the vehicle's
    speed, or, where the speed is a decision
    (``problem.vehicle.decides_speed``), the best speeds for this geometry
    (:func:`best_speeds`: a path cut or joined from others gets its own;
    ``speed_hint``, a planner's own speeds, is kept when they are no better).
    """
    S = np.asarray(samples, float)
    if speeds is None and problem.vehicle.decides_speed and len(S) >= 2:
        speeds = best_speeds(problem, S, hint=speed_hint, penalty_s_per_m=penalty_s_per_m)
    V = None if speeds is None else np.asarray(speeds, float).reshape(-1)
    ev = evaluate_paths(problem, S[None], penalty_s_per_m, speeds=None if V is None else V[None])
    viol = float(ev.violation[0])
    if status is None:
        status = Status.VALID if viol <= PathResult.VALID_TOL else Status.VIOLATING
    if not message:
        message = "valid path" if viol <= PathResult.VALID_TOL else "path violates: " + ", ".join(
            f"{k}={v:.3g}" for k, v in ev.row(0).items() if v > 0)
    return PathResult(
        status=status,
        message=message,
        samples=S,
        sample_times=ev.arrival_s[0],
        control_points=None if control_points is None else np.asarray(control_points, float),
        travel_time_s=float(ev.time_s[0]),
        length_m=float(ev.length_m[0]),
        violation=viol,
        violations=ev.row(0),
        cost=float(ev.cost[0]),
        speeds=V,
        energy_wh=None if ev.energy_j is None else float(ev.energy_j[0]) / 3600.0,
        evaluations=evaluations,
        history=list(history or []),
        info=dict(info or {}),
    )


# --------------------------------------------------------------------------- the speed polish (issue 28)


def _ground_caps(problem, S: np.ndarray, tangent, c_par, c_perp, v_hi: float) -> np.ndarray:
    """The fastest through-water speed (m/s) of each piece of the path S (m, 3)
    that keeps the corners beside it within the yaw-rate limit (the verdict's
    rule: the yaw rate is the ground speed at the vertex, plus the problem's
    corner margin, times a factor of the corner's geometry, the factor being
    its yaw rate at unit speed)."""
    n = len(S) - 1
    cap = np.full(n, v_hi)
    if n < 2:
        return cap
    horiz = np.hypot(*np.diff(S[:, :2], axis=0).T)
    unit = np.r_[0.0, np.cumsum(np.maximum(horiz, 1e-9))]  # arrival times at a horizontal speed of 1 m/s
    _, lead = start_turn(problem, S[None], unit[None])
    factor = np.abs(corner_yaw_rate(S[None], unit[None], lead))[0]  # (n - 1,) 1/m: yaw rate per m/s of ground speed
    with np.errstate(divide="ignore"):
        g_vertex = np.where(factor > 0, problem.vehicle.max_yaw_rate / factor - problem.corner_margin_m_s, np.inf)
    ds = np.linalg.norm(np.diff(S, axis=0), axis=1)
    g_piece = np.full(n, np.inf)
    g_piece[:-1] = np.minimum(g_piece[:-1], g_vertex)
    g_piece[1:] = np.minimum(g_piece[1:], g_vertex)
    g_piece = g_piece * np.where(horiz > 1e-9, ds / np.maximum(horiz, 1e-9), np.inf)  # horizontal -> along the piece
    room = g_piece - c_par
    v_cap = np.where(room > 0, np.sqrt(np.maximum(room, 0.0) ** 2 + c_perp ** 2), 0.0)
    return np.minimum(cap, v_cap)


def best_speeds(problem, samples, hint=None, penalty_s_per_m: float = DEFAULT_PENALTY_S_PER_M) -> np.ndarray:
    """The through-water speed (m - 1,) m/s of each piece of the path
    ``samples`` (m, 3) that minimises the problem's objective within the speed
    range and the corners' yaw-rate caps (:func:`planners.path.speed_profile.piece_optimum`, currents at
    the times the vehicle passes), judged by the shared verdict against the
    constant cruise speed and ``hint`` (the planner's own speeds): the best
    of them (valid first, then the lower cost)."""
    S = np.asarray(samples, float)
    veh = problem.vehicle
    lo, hi = veh.speed_bounds
    rate = speed_rate(veh, problem.objective)
    ds, tangent, mid = piece_frames(S)
    V = np.full(len(ds), float(veh.speed)) if hint is None else np.asarray(hint, float).reshape(-1)
    field = problem.current
    for _ in range(1 if field.steady else PASSES):
        c_par, c_perp = piece_currents(field, S, mid, tangent, V, problem.start_time_s)
        cap = _ground_caps(problem, S, tangent, c_par, c_perp, hi)
        V = piece_optimum(ds, c_par, c_perp, rate, lo, np.maximum(cap, lo))
    candidates = [V, np.full(len(ds), float(veh.speed))] + ([] if hint is None else [np.asarray(hint, float)])
    C = np.stack([np.clip(c.reshape(-1), lo, hi) for c in candidates])
    ev = evaluate_paths(problem, np.broadcast_to(S, (len(C),) + S.shape), penalty_s_per_m, speeds=C)
    valid = ev.violation <= 1e-9
    key = np.where(valid, 0.0, 1.0) * 1e300 + np.nan_to_num(ev.cost, nan=np.inf)
    return C[int(np.argmin(key))].copy()
