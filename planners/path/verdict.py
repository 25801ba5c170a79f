"""What a path verdict is: its violation terms and cost weight, the batch
evaluation's result (:class:`PathEvaluation`) and the refinement rule
(:func:`max_piece_length`, capped per path by :func:`path_piece_lengths`), shared by the readable numpy definition
(:mod:`planners.path.evaluation`) and the compiled pass
(:mod:`planners.path._compiled_evaluation`) without either importing the other.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from models.spline import piece_geometry
from planners.problems import PathProblem

__all__ = ["VIOLATION_TERMS", "DEFAULT_PENALTY_S_PER_M", "MAX_REFINED_PIECES", "PathEvaluation", "max_piece_length",
           "path_piece_lengths", "incoming_pieces", "track_corners", "start_turn", "piece_speeds", "refined_speeds", "objective_cost"]

VIOLATION_TERMS = ("collision", "yaw_rate", "pitch", "depth", "bounds", "current", "endpoints")
#: Seconds of cost per metre of violation: large, so that any valid path beats
#: an invalid one of similar time.
DEFAULT_PENALTY_S_PER_M = 1000.0
_LENGTH_SCALE_M = 10.0
# The verdict's thresholds (models/_compiled_physics.py holds copies, tests/test_kernel_constants.py
# ties each copy to its name here).
#: A vertex whose track turns by less than this (rad) is not a corner.
_CORNER_RAD = 1e-7
#: A piece's heading is known to within about this many units of rounding of its ends' coordinates
#: over its horizontal length (rad): a vertex whose turn is within that of its pieces' headings (a
#: point a few micrometres from a sample, where a flown track was cut) is not a corner either
#: (:func:`corner_tolerance`).
_HEADING_ULPS = 8.0 * 2.220446049250313e-16
#: A piece with less horizontal length (m) has no heading.
_NO_HEADING_M = 1e-6
#: A vehicle slower over the ground (m/s) at the start is at rest: any heading.
_AT_REST_M_S = 1e-9
#: The shortest time (s) a corner's ground speed is taken over.
_MIN_DT_S = 1e-12
#: The shortest half-run (m) a corner's arc fits in.
_MIN_HALF_RUN_M = 1e-9
#: The largest turn (rad) a corner's arc is drawn for (just below a U-turn, where the arc has no size).
_MAX_TURN_RAD = math.pi - 1e-9
#: End points within this distance (m) of the start / goal are on them.
_AT_END_M = 1e-6
#: Clearances are exact below the problem's clearance plus this margin (m), lower bounds above it.
_EXACT_MARGIN_M = 1.0
#: The clearance (m) of a piece with an end inside land (invalid whatever its exact clearance).
_INSIDE_LAND_M = -1e-3
#: A path that is a single point is judged as a piece this long (m) eastwards.
_LONE_PIECE_M = 1e-6
#: The penalty (m) added to a piece that touches or crosses the coast, before the crossing's depth.
_CROSSING_M = 1.0
#: The most pieces the refinement cuts one path into. The pieces follow the world's length scale
#: (:func:`max_piece_length`), which in-range values can make as fine as a quarter of a 1 mm vortex
#: core or of a 1/s shear's 0.5 m; a path that would need more pieces gets longer ones (its length
#: over this many, :func:`path_piece_lengths`) and a warning says so. So refining B paths costs at
#: most about B x this many pieces of memory and time (every normal world needs far fewer: a 14 km
#: leg in 300 m vortex cores takes about 400).
MAX_REFINED_PIECES = 8192


@dataclass
class PathEvaluation:
    """Batch evaluation; every array has the batch shape B (plus sample axes).

    land_clearance_m : (B,) smallest distance from the path to land, m
        (negative inside land); obstacle_clearance_m : (B, K) smallest
        distance to each obstacle's inflated sphere (radius + k_sigma sigma),
        m. Both are exact where they are below the problem's clearance (plus
        a margin) and lower bounds above it, unless ``exact=True``.
    pieces : number of pieces judged per path after refinement.
    piece_land_clearance_m, piece_obstacle_clearance_m : (B, pieces) the
        clearance of every refined piece (``exact=True`` only, else None).
    energy_j : (B,) the energy of each path (J) at its speeds, when the
        vehicle has an energy model (else None).
    """

    time_s: np.ndarray
    length_m: np.ndarray
    arrival_s: np.ndarray  # (B, m)
    violations: dict  # name -> (B,)
    violation: np.ndarray
    cost: np.ndarray
    land_clearance_m: np.ndarray | None = None
    obstacle_clearance_m: np.ndarray | None = None
    pieces: int = 0
    piece_land_clearance_m: np.ndarray | None = None
    piece_obstacle_clearance_m: np.ndarray | None = None
    energy_j: np.ndarray | None = None

    def row(self, i) -> dict:
        return {k: float(v[i]) for k, v in self.violations.items()}



def max_piece_length(problem: PathProblem, current=None) -> float:
    """The longest piece (m) the evaluation judges whole: a quarter of the
    current's length scale, the sea floor's grid spacing, and (with moving
    obstacles) the distance the vehicle covers in one step of their drift."""
    field = problem.current if current is None else current
    L = 0.25 * float(getattr(field, "length_scale_m", math.inf))
    bathy = problem.bathymetry
    if bathy is not None:
        steps = [float(np.min(np.diff(g))) for g in (bathy.x, bathy.y) if g.size > 1]
        if steps:
            L = min(L, min(steps))
    obs = problem.obstacles
    if obs is not None and len(obs) and obs.any_moving:
        L = min(L, problem.vehicle.top_speed * obs.dt_s)
    return L


def path_piece_lengths(P: np.ndarray, max_piece_m: float, approx_length=None) -> np.ndarray:
    """The piece length (m) each polyline of P (B, m, 3) is refined to:
    ``max_piece_m``, or, on a path that would then have more than
    :data:`MAX_REFINED_PIECES` pieces, its length over the pieces left once
    its own m - 1 are counted (inf when none are left: it is judged as given),
    with a warning (once per ``max_piece_m``). Its own pieces' ceilings add at
    most one piece each, so no path is cut into more than the cap.

    ``approx_length`` (B,) m: the paths' lengths summed in another order
    (the compiled kernels' running sum, within m - 1 ulp): only the paths
    it puts within 1e-9 of the cap are measured again here, so the result is
    the same as without it."""
    B, m = P.shape[0], P.shape[1]
    L = np.full(B, float(max_piece_m))
    if m < 2 or not (math.isfinite(max_piece_m) and max_piece_m > 0):
        return L
    room = MAX_REFINED_PIECES - (m - 1)
    if approx_length is not None:
        near = ~(approx_length / max_piece_m <= room * (1.0 - 1e-9))  # (NaN: measured again)
        if not near.any():
            return L
        length = np.full(B, np.nan)
        length[near] = np.linalg.norm(np.diff(P[near], axis=1), axis=-1).sum(axis=-1)
    else:
        length = np.linalg.norm(np.diff(P, axis=1), axis=-1).sum(axis=-1)
    over = np.isfinite(length) & (length / max_piece_m > room)
    if over.any():
        L[over] = length[over] / room if room > 0 else math.inf
        warnings.warn(f"this world asks for path pieces of at most {max_piece_m:.3g} m (a quarter of the current's "
                      "length scale, the sea floor's grid spacing or a moving obstacle's drift step); the path "
                      f"evaluation cuts a path into at most {MAX_REFINED_PIECES} pieces "
                      "(planners.path.verdict.MAX_REFINED_PIECES), so longer paths are judged with longer pieces "
                      "and their travel times are less exact", stacklevel=3)
    return L


def piece_speeds(problem: PathProblem, P: np.ndarray, speeds):
    """The through-water speed of each piece of polylines P (B, m, 3): the
    vehicle's speed (a number) when ``speeds`` is None, else ``speeds``
    broadcast to (B, m - 1) m/s (ProblemError where it is not a positive
    finite speed per piece)."""
    if speeds is None:
        return float(problem.vehicle.speed)
    from planners.problems import ProblemError

    try:
        V = np.broadcast_to(np.asarray(speeds, float), P.shape[:-2] + (P.shape[-2] - 1,))
    except ValueError:
        raise ProblemError("speeds", f"must give one speed per piece, {P.shape[-2] - 1}, got shape "
                                     f"{np.shape(speeds)}") from None
    if not (np.isfinite(V).all() and (V > 0).all()):
        raise ProblemError("speeds", "must be positive finite speeds (m/s)")
    return V


def refined_speeds(V, index: np.ndarray, M: int):
    """The speed of each refined piece (B, M - 1): its original piece's
    (``index`` (B, m): where the original samples lie among the M refined
    ones; padding after the last sample takes the last piece's speed). A
    number stays a number."""
    if np.ndim(V) == 0:
        return V
    B, m = index.shape
    if M == m:
        return np.ascontiguousarray(V)
    mark = np.zeros((B, M - 1), np.int64)
    if m > 2:
        np.put_along_axis(mark, np.asarray(index[:, 1:-1], np.int64), 1, axis=1)
    piece = np.minimum(np.cumsum(mark, axis=1), m - 2)
    return np.take_along_axis(np.asarray(V, float), piece, axis=1)


def objective_cost(problem: PathProblem, time_s, dt_s, V, violation, penalty_s_per_m: float):
    """``(cost (B,) s, energy (B,) J or None)``: the problem's objective of
    paths flown in ``time_s`` (B,) s on pieces of ``dt_s`` (B, M - 1) s at the
    speeds V (a number or (B, M - 1) m/s), plus the weighted violation."""
    veh = problem.vehicle
    energy = None if veh.energy is None else veh.energy.energy_j(np.broadcast_to(V, np.shape(dt_s)), dt_s)
    obj = problem.objective
    if obj is None or obj.is_time:
        return time_s + penalty_s_per_m * violation, energy
    return obj.cost_s(time_s, energy, veh.cruise_power_w) + penalty_s_per_m * violation, energy


def corner_tolerance(x, y, *lengths) -> np.ndarray:
    """The smallest turn (rad) that makes a vertex at ``x``, ``y`` (m) a
    corner: ``_CORNER_RAD`` plus the rounding of the headings of the pieces
    next to it, of horizontal ``lengths`` (m; the piece before, then the one
    after). A piece's heading is known to ``_HEADING_ULPS`` times the vertex's
    larger horizontal coordinate over its horizontal length (rad), so a point
    inserted on a straight piece (in floating point: a flown track cut
    micrometres from a sample) is not a corner, whatever its rounding, and the
    verdict does not depend on it. Pieces of a few metres add some 1e-11 rad."""
    inv = 1.0 / np.maximum(lengths[0], _NO_HEADING_M)
    for h in lengths[1:]:
        inv = inv + 1.0 / np.maximum(h, _NO_HEADING_M)
    return _CORNER_RAD + (_HEADING_ULPS * np.maximum(np.abs(x), np.abs(y))) * inv


def incoming_pieces(horiz: np.ndarray) -> np.ndarray:
    """For each interior vertex k + 1 of polylines with horizontal piece
    lengths ``horiz`` (..., m-1) m, the piece its track comes in on (..., m-2):
    the last piece up to k with a heading (``_NO_HEADING_M`` or longer), -1
    where none has. A repeated point (a piece without length) carries the
    heading on, so a corner with a point repeated at it is the same corner."""
    n = horiz.shape[-1]
    idx = np.where(horiz >= _NO_HEADING_M, np.arange(n), -1)
    return np.maximum.accumulate(idx, axis=-1)[..., :-1] if n else idx


def track_corners(P: np.ndarray):
    """The horizontal track of polylines P (..., m, 3): piece yaws (..., m-1)
    rad (atan2(dy, dx)), horizontal piece lengths (..., m-1) m, the wrapped
    turn at each interior vertex (..., m-2) rad from the piece the track comes
    in on (:func:`incoming_pieces`: a repeated point carries the heading on)
    to the next (0 where either has no heading) and which interior vertices
    are corners (turn above :func:`corner_tolerance`: ``_CORNER_RAD`` and the
    rounding of the pieces' headings; collinear points are not)."""
    yaw, _, horiz = piece_geometry(P)
    inc = incoming_pieces(horiz)
    j = np.maximum(inc, 0)
    yaw_in = np.take_along_axis(yaw, j, -1)
    h_in = np.take_along_axis(horiz, j, -1)
    dpsi = np.remainder((yaw[..., 1:] - yaw_in) + np.pi, 2.0 * np.pi) - np.pi
    dpsi = np.where((horiz[..., 1:] < _NO_HEADING_M) | (inc < 0), 0.0, dpsi)
    tol = corner_tolerance(P[..., 1:-1, 0], P[..., 1:-1, 1], h_in, horiz[..., 1:])
    return yaw, horiz, dpsi, np.abs(dpsi) > tol


def start_turn(problem: PathProblem, P: np.ndarray, arrival_s: np.ndarray):
    """The turn onto paths P (B, m, 3) that begin while the vehicle is moving
    (``problem.start_velocity`` set; else nothing to judge).

    The start is a corner like any other (:func:`planners.path.evaluation.
    corner_yaw_rate`) between the straight run the vehicle flew on its
    heading (``problem.start_run_m`` long, at the speed of
    ``start_velocity``) and the path's first piece with horizontal length: the
    arc fits within half of the shorter of that run and the path's first run
    (to its first corner), and the ground speed is the larger of the two
    pieces' (a conservative choice: the yaw rate grows with it), plus the
    problem's corner margin (:attr:`planners.problems.PathProblem.corner_margin_m_s`).

    Returns ``(violation (B,), lead (B,) m)``: the yaw-rate term of the start
    vertex (normalised excess times half its piece, as every corner's), and
    the run before the path's first corner that the approach adds (the
    approach's length where the path leaves along the heading, so that a path
    continuing the flown track straight is judged as the flown track; 0 where
    the start is a corner)."""
    B = P.shape[0]
    v = problem.start_velocity
    zero = np.zeros(B)
    if v is None or P.shape[-2] < 2:
        return zero, zero
    gb = float(np.hypot(v[0], v[1]))
    if gb < _AT_REST_M_S:  # not moving over the ground: any heading
        return zero, zero
    run_b = float(problem.start_run_m)
    yaw, horiz, _, corner = track_corners(P)
    m = P.shape[-2]
    has = horiz >= _NO_HEADING_M
    j0 = np.argmax(has, axis=-1)  # the first piece with a heading
    rows = np.arange(B)
    any_h = has[rows, j0]
    dpsi0 = np.remainder(yaw[rows, j0] - math.atan2(v[1], v[0]) + np.pi, 2.0 * np.pi) - np.pi
    dpsi0 = np.where(any_h, dpsi0, 0.0)
    turn = np.abs(dpsi0) > corner_tolerance(P[rows, j0, 0], P[rows, j0, 1], horiz[rows, j0])
    s = np.concatenate([np.zeros((B, 1)), np.cumsum(horiz, axis=-1)], axis=-1)  # (B, m)
    # the first corner after the start (interior vertex k + 1), else the end
    if m >= 3:
        first = np.where(corner.any(axis=-1), np.argmax(corner, axis=-1) + 1, m - 1)
    else:
        first = np.full(B, m - 1)
    run = np.minimum(run_b, s[rows, first])
    dt = arrival_s[rows, j0 + 1] - arrival_s[rows, j0]
    g = np.maximum(gb, horiz[rows, j0] / np.maximum(dt, _MIN_DT_S)) + problem.corner_margin_m_s
    yr = g * np.tan(0.5 * np.minimum(np.abs(dpsi0), _MAX_TURN_RAD)) / np.maximum(0.5 * run, _MIN_HALF_RUN_M)
    w = 0.5 * np.linalg.norm(P[rows, j0 + 1] - P[rows, j0], axis=-1)
    omega = float(problem.vehicle.max_yaw_rate)
    viol = np.where(turn, np.maximum(np.abs(yr) - omega, 0.0) / omega * w, 0.0)
    lead = np.where(turn, 0.0, run_b)
    return viol, lead
