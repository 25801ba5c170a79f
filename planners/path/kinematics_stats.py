"""The vehicle's kinematics along a population of paths: the statistics of
the paper's Fig. 11 box plots (yaw, pitch, yaw rate, surge and sway).

Units: computed in metres, seconds, radians; reported in degrees and m/s
(the key names say so).
"""
from __future__ import annotations

import math

import numpy as np

from models.spline import piece_yaw_pitch, yaw_rate
from planners.base import PathProblem

__all__ = ["kinematics_stats", "STAT_QUANTILES"]

#: Quantiles (percent) recorded per iteration for box plots.
STAT_QUANTILES = (0, 5, 25, 50, 75, 95, 100)


def kinematics_stats(problem: PathProblem, samples: np.ndarray, arrival_s: np.ndarray,
                     n_pieces: int = 24) -> dict:
    """Population statistics of the vehicle's motion along paths (B, m, 3),
    for the paper's Fig. 11 box plots.

    On ``n_pieces`` pieces per path (the samples thinned evenly), with the
    current taken at each piece's midpoint at the arrival time: yaw (deg,
    math angle of the track), pitch (deg), yaw rate (deg/s), and the water
    velocity the vehicle needs to hold the track, split into surge (along the
    track, ``sqrt(V^2 - c_perp^2)``, m/s) and sway (across it, the crab that
    cancels the cross current: ``-c_perp`` signed to the track's left, m/s).
    Returns ``{name: [quantiles at STAT_QUANTILES..., mean]}``.
    """
    B, m, _ = samples.shape
    idx = np.unique(np.linspace(0, m - 1, min(n_pieces + 1, m)).round().astype(int))
    P = samples[:, idx]
    T = arrival_s[:, idx]
    d = np.diff(P, axis=1)
    ds = np.maximum(np.linalg.norm(d, axis=-1), 1e-9)
    tan = d / ds[..., None]
    mid = 0.5 * (P[:, 1:] + P[:, :-1])
    c = problem.current.velocity(mid, 0.5 * (T[:, 1:] + T[:, :-1]))
    c_par = np.einsum("...i,...i->...", c, tan)
    perp = c - c_par[..., None] * tan
    left = np.stack([-tan[..., 1], tan[..., 0], np.zeros_like(ds)], axis=-1)
    left /= np.maximum(np.linalg.norm(left, axis=-1, keepdims=True), 1e-9)
    sway = -np.einsum("...i,...i->...", perp, left)
    V = problem.vehicle.speed
    surge = np.sqrt(np.maximum(V * V - np.einsum("...i,...i->...", perp, perp), 0.0))
    yaw, pitch = piece_yaw_pitch(P)
    yr = yaw_rate(P, np.diff(T, axis=1)) if P.shape[1] >= 3 else np.zeros((B, 0))
    out = {}
    for name, v in (("yaw_deg", np.degrees(yaw)), ("pitch_deg", np.degrees(pitch)),
                    ("yaw_rate_deg_s", np.degrees(yr)), ("sway_m_s", sway), ("surge_m_s", surge)):
        v = v[np.isfinite(v)]
        if v.size == 0:
            out[name] = [math.nan] * (len(STAT_QUANTILES) + 1)
        else:
            out[name] = [float(q) for q in np.percentile(v, STAT_QUANTILES)] + [float(v.mean())]
    return out
