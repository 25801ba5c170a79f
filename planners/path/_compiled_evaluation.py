"""The shared path evaluation through the compiled kernels (models._compiled_physics).

:func:`planners.path.evaluation.evaluate_paths` calls :func:`evaluate_compiled`
by default. It follows the numpy definition in that module step by step —
refinement, the travel-time law, land, obstacles, kinematics, depth, box,
end points — with every per-piece loop compiled; the decisions that look at
the whole population (whether to refine, which obstacles are near it at all)
are taken here exactly as the definition takes them, so every field of the
:class:`~planners.path.evaluation.PathEvaluation` is the definition's (to
rounding). A world of a kind the kernels do not know returns None and the
caller falls back to the definition.
"""
from __future__ import annotations

import math
import weakref

import numpy as np

from models import _compiled_physics as K
from models._threads import split_rows
from models.bathymetry import Bathymetry
from models.obstacles import Obstacles
from models.terrain import Terrain
from planners.path import verdict as E

__all__ = ["evaluate_compiled", "warm_up", "warm_up_for", "WORLD_FEATURES"]


def _terrain_data(terrain):
    """None (land is not judged), False (a terrain the kernels cannot read), or the kernel's arguments."""
    if terrain is None:
        return None
    if type(terrain) is not Terrain:
        return False
    if not (terrain.has_land or terrain.out_of_area_is_land):
        return None
    return terrain.land_kernel_args


_SLOPES: dict = {}


def _bathymetry_data(bathy):
    """None, False (unknown kind) or (x, y, depth, max_slope), the slope cached per object."""
    if bathy is None:
        return None
    if type(bathy) is not Bathymetry:
        return False
    hit = _SLOPES.get(id(bathy))
    if hit is None or hit[0]() is not bathy:
        data = (np.ascontiguousarray(bathy.x, float), np.ascontiguousarray(bathy.y, float),
                np.ascontiguousarray(bathy.depth, float), float(bathy.max_slope))
        key = id(bathy)
        hit = (weakref.ref(bathy, lambda _r, k=key: _SLOPES.pop(k, None)), data)
        _SLOPES[key] = hit
    return hit[1]


def _obstacle_plan(obs: Obstacles, Q, arrival, k_sigma: float, reach: float, per_obs):
    """What the obstacle stages need, decided on the whole population (as
    Obstacles.path_clearance does): the obstacles near its bounding box, the
    far ones' gap written into per_obs (B, K). Returns (static args or None,
    moving args or None) for :func:`_obstacle_rows`."""
    M = Q.shape[1]
    if len(obs) == 0 or M < 2:
        return None, None
    lo, hi = np.empty(3), np.empty(3)
    K.bounding_box(Q, lo, hi)  # the population's box (Obstacles._bounding_box)
    static = moving = None
    if not obs.moving.all():
        near, far, gap = obs.static_near(lo, hi, k_sigma, reach)
        per_obs[:, far] = gap
        if near.size:
            static = (np.ascontiguousarray(obs.centres[near]),
                      np.ascontiguousarray(obs.radius[near] + k_sigma * obs.sigma[near]), near.astype(np.int64),
                      float(reach))
    if obs.any_moving:
        sel, far, gap, (times, C, S) = obs.moving_near(lo, hi, arrival[:, :-1], arrival[:, 1:], k_sigma, reach)
        per_obs[:, far] = gap
        if sel.size:
            moving = (np.ascontiguousarray(times), np.ascontiguousarray(C[:, sel]), np.ascontiguousarray(S[:, sel]),
                      np.ascontiguousarray(obs.radius[sel]), sel.astype(np.int64), float(obs.t_ref),
                      float(obs.dt_s), float(k_sigma), float(reach))
    return static, moving


def _obstacle_rows(Q, seg, arrival, static, moving, piece_min, per_obs) -> None:
    """Obstacles.path_clearance on the refined pieces (lengths seg (b, M-1) m)
    of the paths Q (b, M, 3) flown at ``arrival`` (b, M) (a row range):
    piece_min (b, M-1) and per_obs (b, K), exact below the plan's reach,
    lower bounds above it."""
    if static is not None:
        K.static_obstacle_stage(Q, seg, *static, piece_min, per_obs)
    if moving is not None:
        K.moving_obstacle_stage(Q, arrival, *moving, piece_min, per_obs)


def evaluate_compiled(problem, P: np.ndarray, penalty_s_per_m: float, field, exact: bool, V=None):
    """The evaluation of polylines P (B, m >= 2, 3) flown at the speeds V (a
    number, or (B, m - 1) m/s; None: the vehicle's) by the compiled kernels,
    or None when the problem holds something they cannot read."""
    land = _terrain_data(problem.terrain)
    bathy = _bathymetry_data(problem.bathymetry)
    obs = problem.obstacles
    if land is False or bathy is False or (obs is not None and type(obs) is not Obstacles):
        return None
    P = np.ascontiguousarray(P, dtype=float)
    B, m = P.shape[0], P.shape[1]
    veh = problem.vehicle
    t0 = float(problem.start_time_s)
    seg_P, length_P = np.empty((B, m - 1)), np.empty(B)
    longest = K.piece_lengths(P, seg_P, length_P)
    L = E.path_piece_lengths(P, E.max_piece_length(problem, field), approx_length=length_P)
    Q, index = K.refine(P, L, (seg_P, longest))
    index = np.array(index, dtype=np.int64, order="C")  # a writable copy: one kernel signature for every case
    VQ = E.refined_speeds(veh.speed if V is None else V, index, Q.shape[1])
    arrival_Q, dt_Q, _, _, seg, infeasible = K.travel_time_arrays(Q, field, VQ, np.full(B, t0), skip_zero=True)
    M = Q.shape[1]

    # collision (land and obstacles on the refined pieces), kinematics, depth band and sea floor, search box,
    # end points: path by path, so the paths are split across the kernel threads once
    clearance = float(problem.clearance_m)
    Kn = len(obs) if obs is not None else 0
    obs_clr = np.full((B, Kn), np.inf)
    piece_min = np.full((B, M - 1), np.inf)
    static = moving = None
    if Kn:
        reach = math.inf if exact else clearance + E._EXACT_MARGIN_M
        static, moving = _obstacle_plan(obs, Q, arrival_Q, float(problem.k_sigma), reach, obs_clr)
    pen_land = np.zeros((B, M - 1)) if land is None else np.empty((B, M - 1))
    land_piece = np.full((B, M - 1), np.inf) if land is None else np.empty((B, M - 1))
    z0, z1 = veh.depth_range
    (bx0, bx1), (by0, by1), _ = problem.bounds
    if bathy is None:
        bathy_args = (False, np.zeros(1), np.zeros(1), np.zeros((1, 1)), 0.0, 0.0)
    else:
        bathy_args = (True, bathy[0], bathy[1], bathy[2], float(problem.bathymetry_clearance_m), bathy[3])
    pitch_v, yaw_v, depth_v, bounds_v, end_v = (np.empty(B) for _ in range(5))
    arrival = np.empty((B, m))
    shared = (float(veh.max_pitch), float(veh.max_yaw_rate), float(z0), float(z1), *bathy_args,
              np.array([bx0, bx1, by0, by1], float), np.asarray(problem.start, float), np.asarray(problem.goal, float))
    v = problem.start_velocity  # a path begun on the move: the turn from its heading is judged
    approach = np.zeros(3) if v is None else np.array([v[0], v[1], float(problem.start_run_m)])
    margin = float(problem.corner_margin_m_s)  # judged at the ground speed plus it (PathProblem.corner_margin_m_s)

    def rows(a: int, b: int) -> None:
        if land is not None:
            K.land_stage(Q[a:b], seg[a:b], clearance, bool(exact), *land, pen_land[a:b], land_piece[a:b])
        if static is not None or moving is not None:
            _obstacle_rows(Q[a:b], seg[a:b], arrival_Q[a:b], static, moving, piece_min[a:b], obs_clr[a:b])
        K.path_terms(P[a:b], Q[a:b], seg[a:b], arrival_Q[a:b], index[a:b], *shared, approach, margin, pitch_v[a:b],
                     yaw_v[a:b], depth_v[a:b], bounds_v[a:b], end_v[a:b], arrival[a:b])

    split_rows(B, M * (2 + Kn), rows)
    sums = np.empty((B, 4))
    K.piece_sums(seg, pen_land, piece_min, clearance, Kn > 0, land_piece, sums)
    violations = _violations(sums, Kn > 0, yaw_v, pitch_v, depth_v, bounds_v, infeasible, end_v)
    total = sum(violations.values())
    time_s = arrival_Q[:, -1] - t0
    cost, energy = E.objective_cost(problem, time_s, dt_Q, VQ, total, penalty_s_per_m)
    return E.PathEvaluation(
        time_s=time_s,
        length_m=sums[:, 0],
        arrival_s=arrival,
        violations=violations,
        violation=total,
        cost=cost,
        land_clearance_m=sums[:, 3],
        obstacle_clearance_m=obs_clr,
        pieces=int(M - 1),
        piece_land_clearance_m=land_piece if exact else None,
        piece_obstacle_clearance_m=piece_min if exact else None,
        energy_j=energy,
    )


def _violations(sums, obstacles: bool, yaw_v, pitch_v, depth_v, bounds_v, infeasible, end_v) -> dict:
    """The verdict's terms (:data:`planners.path.verdict.VIOLATION_TERMS`) from the kernels' sums and stages."""
    collision = sums[:, 1] / E._LENGTH_SCALE_M
    if obstacles:
        collision = collision + sums[:, 2] / E._LENGTH_SCALE_M
    return {
        "collision": collision,
        "yaw_rate": yaw_v,
        "pitch": pitch_v,
        "depth": depth_v / E._LENGTH_SCALE_M,
        "bounds": bounds_v / E._LENGTH_SCALE_M,
        "current": infeasible,
        "endpoints": end_v / E._LENGTH_SCALE_M,
    }


#: What a world may hold that has kernels of its own: land, obstacles, moving obstacles, a sea floor.
WORLD_FEATURES = ("land", "obstacles", "moving", "seafloor")


def warm_up(features=WORLD_FEATURES) -> None:
    """Compile the kernels (or load them from numba's cache) on a tiny world
    with an evolving layered current and the ``features`` (of
    :data:`WORLD_FEATURES`; default all: land, static and moving obstacles, a
    bathymetry), so that the first real evaluation does not pay for it."""
    import shapely

    from models.ocean import LambVortexField, UniformCurrent
    from planners.problems import PathProblem

    terrain = (Terrain.from_polygons([shapely.box(400, 400, 600, 600)], (0, 1000), (0, 1000), resolution_m=50,
                                     margin_m=0.0, out_of_area_is_land=True) if "land" in features else None)
    field = LambVortexField(np.array([[300.0, 700.0]]), np.array([500.0]), np.array([150.0]), gamma=0.1,
                            depth_variation=0.2, evolve=True, seed=0)
    moving = "moving" in features
    obs = (Obstacles([[500.0, 200.0, 10.0], [200.0, 500.0, 10.0]][:1 + moving], [20.0, 20.0][:1 + moving],
                     [1.0, 1.0][:1 + moving], [False, True][:1 + moving], drift=UniformCurrent(0.1, 0.0))
           if "obstacles" in features or moving else None)
    bathy = (Bathymetry.synthetic((0, 1000), (0, 1000), "slope", resolution_m=100.0) if "seafloor" in features
             else None)
    p = PathProblem(start=[50, 50, 10], goal=[950, 950, 10], current=field, terrain=terrain, obstacles=obs,
                    bathymetry=bathy, bounds=((0, 1000), (0, 1000), (0, 100)))
    S = np.stack([np.linspace(p.start, p.goal, 12), np.linspace(p.start, [900, 100, 10], 12)])
    S[1, -1] = p.goal
    evaluate_compiled(p, S, E.DEFAULT_PENALTY_S_PER_M, field, False)
    evaluate_compiled(p, S[:1], E.DEFAULT_PENALTY_S_PER_M, field, True)
    evaluate_compiled(p, S, E.DEFAULT_PENALTY_S_PER_M, field, False, np.full((2, 11), 2.0))  # a speed profile


_WARM: set = set()


def warm_up_once() -> None:
    """:func:`warm_up` of every feature, the first time it is asked for in a process."""
    warm_up_for(None)


def world_features(problem) -> frozenset:
    """The :data:`WORLD_FEATURES` a path problem's world holds (None, or a
    problem whose world cannot be read: all of them)."""
    try:
        terrain, obs = problem.terrain, problem.obstacles
        out = set()
        if terrain is not None and (getattr(terrain, "has_land", True) or getattr(terrain, "out_of_area_is_land", True)):
            out.add("land")
        if obs is not None and len(obs.radius):
            out.add("obstacles")
            if np.any(np.asarray(obs.moving, bool)):
                out.add("moving")
        if problem.bathymetry is not None:
            out.add("seafloor")
        return frozenset(out)
    except (AttributeError, TypeError, ValueError):
        return frozenset(WORLD_FEATURES)


def warm_up_for(problem) -> None:
    """The kernels ``problem``'s world needs (:func:`world_features`), each
    set compiled or loaded once per process: an open-water leg compiles
    neither the land, obstacle nor sea-floor kernels."""
    features = frozenset(WORLD_FEATURES) if problem is None else world_features(problem)
    if not any(features <= done for done in _WARM):
        warm_up(features)
        _WARM.add(features)


if __name__ == "__main__":  # python -m planners.path._compiled_evaluation: compile (or load) the kernels
    import time

    t = time.perf_counter()
    warm_up()
    print(f"compiled evaluation ready in {time.perf_counter() - t:.1f} s (numba's cache: later runs load it)")
