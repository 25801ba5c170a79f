"""The one path evaluation every path planner, reference and comparison uses.

``evaluate_paths(problem, samples)`` judges a whole population of polylines
(B, m, 3) at once: travel time by the shared law of :mod:`models.vehicle`
(the current taken where and when the vehicle is), length, and the violation
terms of the paper's eq. 15, each the path integral of a normalised excess
(units: metres of path weighted by how badly they violate):

- ``collision``: penetration into land (signed distance below
  ``clearance_m`` at the samples) plus penetration of each piece into an
  obstacle's inflated sphere (radius + k_sigma * sigma + clearance_m, at the
  time the vehicle is there; the closest point of the piece counts, so
  nothing slips between samples), divided by 10 m;
- ``yaw_rate``: (|yaw rate at the ground speed| - limit) / limit;
- ``pitch``: (|pitch| - limit) / limit;
- ``depth``: distance outside the vehicle's depth band, or below the sea
  floor less ``bathymetry_clearance_m`` where a bathymetry is given, / 10 m;
- ``bounds``: distance outside the horizontal search box / 10 m;
- ``current``: pieces where the current cannot be beaten (see ``ground_speed``);
- ``endpoints``: how far the path's first and last samples are from the
  problem's start and goal, / 10 m (a path that stops short is not valid).

``cost = time + penalty_s_per_m * violation`` (s) is the eq. 15 cost.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.spline import piece_geometry, turn_rate
from models.vehicle import travel_time
from planners.base import PathProblem, PathResult, Status

__all__ = ["PathEvaluation", "evaluate_paths", "path_result", "VIOLATION_TERMS", "DEFAULT_PENALTY_S_PER_M"]

VIOLATION_TERMS = ("collision", "yaw_rate", "pitch", "depth", "bounds", "current", "endpoints")
#: Seconds of cost per metre of violation: large, so that any valid path beats
#: an invalid one of similar time.
DEFAULT_PENALTY_S_PER_M = 1000.0
_LENGTH_SCALE_M = 10.0


@dataclass
class PathEvaluation:
    """Batch evaluation; every array has the batch shape B (plus sample axes)."""

    time_s: np.ndarray
    length_m: np.ndarray
    arrival_s: np.ndarray  # (B, m)
    violations: dict  # name -> (B,)
    violation: np.ndarray
    cost: np.ndarray

    def row(self, i) -> dict:
        return {k: float(v[i]) for k, v in self.violations.items()}


def _sample_weights(piece_len: np.ndarray) -> np.ndarray:
    """Length attributed to each sample: half of each adjacent piece."""
    w = np.zeros(piece_len.shape[:-1] + (piece_len.shape[-1] + 1,))
    w[..., 1:] += 0.5 * piece_len
    w[..., :-1] += 0.5 * piece_len
    return w


def evaluate_paths(problem: PathProblem, samples: np.ndarray,
                   penalty_s_per_m: float = DEFAULT_PENALTY_S_PER_M,
                   current=None) -> PathEvaluation:
    """Evaluate polylines ``samples`` (..., m, 3) for ``problem``.

    ``current`` overrides the problem's field (the simulator judges a plan in
    the true current with the same code).
    """
    P = np.asarray(samples, float)
    field = problem.current if current is None else current
    veh = problem.vehicle
    tt = travel_time(P, field, veh.speed, t0=problem.start_time_s)
    w = _sample_weights(tt.piece_length_m)

    # collision: land and obstacles
    pen = np.zeros(P.shape[:-1])
    terrain = problem.terrain
    if terrain is not None and getattr(terrain, "has_land", True):
        sd = terrain.signed_distance(P[..., :2])
        pen = np.maximum(pen, problem.clearance_m - sd)
    collision = (np.maximum(pen, 0.0) * w).sum(-1) / _LENGTH_SCALE_M
    obs = problem.obstacles
    if obs is not None and len(obs):
        # closest point of each piece, so that no obstacle slips between two samples
        t_mid = 0.5 * (tt.arrival_s[..., 1:] + tt.arrival_s[..., :-1])
        pen_obs = obs.piece_penetration(P[..., :-1, :], P[..., 1:, :], t_mid, problem.k_sigma, problem.clearance_m)
        collision = collision + (pen_obs * tt.piece_length_m).sum(-1) / _LENGTH_SCALE_M

    # kinematics along the track
    yaw, pitch, horiz = piece_geometry(P)
    pitch_x = np.maximum(np.abs(pitch) - veh.max_pitch, 0.0) / veh.max_pitch
    pitch_v = (pitch_x * tt.piece_length_m).sum(-1)
    if P.shape[-2] >= 3:
        yr = turn_rate(yaw, horiz, tt.piece_time_s)
        yr_x = np.maximum(np.abs(yr) - veh.max_yaw_rate, 0.0) / veh.max_yaw_rate
        yaw_v = (yr_x * w[..., 1:-1]).sum(-1)
    else:
        yaw_v = np.zeros(P.shape[:-2])

    z = P[..., 2]
    z0, z1 = veh.depth_range
    deepest = z1
    if problem.bathymetry is not None:
        floor = problem.bathymetry.max_depth_at(P[..., :2], problem.bathymetry_clearance_m)
        deepest = np.minimum(z1, np.where(np.isnan(floor), z1, floor))
    depth_v = ((np.maximum(z0 - z, 0.0) + np.maximum(z - deepest, 0.0)) * w).sum(-1) / _LENGTH_SCALE_M
    (x0, x1), (y0, y1), _ = problem.bounds
    out = (np.maximum(x0 - P[..., 0], 0) + np.maximum(P[..., 0] - x1, 0)
           + np.maximum(y0 - P[..., 1], 0) + np.maximum(P[..., 1] - y1, 0))
    bounds_v = (out * w).sum(-1) / _LENGTH_SCALE_M

    ends = (np.linalg.norm(P[..., 0, :] - problem.start, axis=-1)
            + np.linalg.norm(P[..., -1, :] - problem.goal, axis=-1))
    endpoints_v = np.where(ends > 1e-6, ends, 0.0) / _LENGTH_SCALE_M

    violations = {
        "collision": collision,
        "yaw_rate": yaw_v,
        "pitch": pitch_v,
        "depth": depth_v,
        "bounds": bounds_v,
        "current": tt.infeasible_m,
        "endpoints": endpoints_v,
    }
    total = sum(violations.values())
    return PathEvaluation(
        time_s=tt.time_s,
        length_m=tt.piece_length_m.sum(-1),
        arrival_s=tt.arrival_s,
        violations=violations,
        violation=total,
        cost=tt.time_s + penalty_s_per_m * total,
    )


def path_result(problem: PathProblem, samples: np.ndarray, *, control_points=None,
                status: Status | None = None, message: str = "", evaluations: int = 0,
                history=None, info=None, penalty_s_per_m: float = DEFAULT_PENALTY_S_PER_M) -> PathResult:
    """Build a PathResult for one path by the shared evaluation.

    Without an explicit ``status`` it is ``exact`` when the path is valid and
    ``approximate`` otherwise.
    """
    S = np.asarray(samples, float)
    ev = evaluate_paths(problem, S[None], penalty_s_per_m)
    viol = float(ev.violation[0])
    if status is None:
        status = Status.EXACT if viol <= PathResult.VALID_TOL else Status.APPROXIMATE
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
        evaluations=evaluations,
        history=list(history or []),
        info=dict(info or {}),
    )
