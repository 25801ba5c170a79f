"""Where the vehicle is on a path, and the rest of the path from there.

Pure geometry of polylines (``(m, 3)`` points, m: x east, y north, z depth
down; times in s), shared by the planners' warm starts and the mission loop:

- :func:`project_onto_pieces`: the foot of a point on every piece;
- :func:`approach`: how the vehicle, flying a path, arrives at a point on it
  (its planned ground velocity, the run flown on the piece, the piece);
- :func:`remainder`: the rest of a path the vehicle flies on, its own samples
  from the one ahead of the vehicle (what the mission re-judges and follows);
- :func:`resampled_remainder`: the rest of an old path cut at the vehicle's
  foot on it and led to a (new) goal, evenly re-sampled (a planner's warm start);
- :func:`resample_by_arc_length`: points evenly spaced along a polyline.
"""
from __future__ import annotations

import math

import numpy as np

from models import linalg

__all__ = ["project_onto_pieces", "approach", "remainder", "rest_along", "resampled_remainder",
           "resample_by_arc_length"]


def project_onto_pieces(samples: np.ndarray, point) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closest point to ``point`` (3,) m on every piece of the polyline
    ``samples`` (m, 3) m: ``(t, foot, dd)`` with t (m - 1,) the fraction along
    each piece in [0, 1], foot (m - 1, 3) m the closest points and dd (m - 1,)
    m^2 the squared piece lengths (a repeated point: a piece of length 0,
    whose foot is that point)."""
    S = np.asarray(samples, float)
    p = np.asarray(point, float)
    a, d = S[:-1], np.diff(S, axis=0)
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(dd, 1e-12), 0.0, 1.0)
    return t, a + t[:, None] * d, dd


def approach(samples: np.ndarray, sample_times: np.ndarray, position):
    """How the vehicle, flying the polyline ``samples`` (m, 3) with planned
    arrival times ``sample_times`` (m,) s, arrives at ``position`` on it:
    ``(velocity (3,) m/s, run m, piece)``: the ground velocity on the piece it
    is on (as planned), the length of that piece flown so far, and the
    piece's index (its end, ``samples[piece + 1]``, is the next sample ahead).
    At a sample the piece that ends there counts (the vehicle's heading is
    the one it arrived with)."""
    S = np.asarray(samples, float)
    T = np.asarray(sample_times, float)
    p = np.asarray(position, float)
    t, foot, dd = project_onto_pieces(S, p)
    gap = np.linalg.norm(foot - p, axis=1)
    gap = np.where(dd > 1e-12, gap, np.inf)  # a repeated point has no heading
    i = int(np.argmin(gap))
    dt = float(T[i + 1] - T[i])
    v = (S[i + 1] - S[i]) / dt if dt > 1e-9 else np.zeros(3)
    return v, max(float(t[i]) * math.sqrt(float(dd[i])), 1e-3), i


def remainder(samples: np.ndarray, position) -> np.ndarray:
    """The rest of a path from the vehicle's position (3,) m: the samples
    (m, 3) m after the one closest to it (or from it, when the vehicle has
    not passed it), with the position in front; at least two points."""
    S = np.asarray(samples, float)
    p = np.asarray(position, float)
    d = np.linalg.norm(S - p, axis=1)
    k = int(np.argmin(d))
    if k < len(S) - 1:
        # move on if the vehicle is past the closest sample
        ahead = linalg.dot(S[k + 1] - S[k], p - S[k]) > 0
        k = k + 1 if ahead else k
    rest = S[k:]
    if len(rest) == 0 or math.dist(rest[0], p) > 1e-9:
        rest = np.vstack([p, rest])
    if len(rest) < 2:
        rest = np.vstack([p, S[-1]])
    return rest


def rest_along(samples: np.ndarray, flown_m: float, position) -> np.ndarray:
    """The rest of a path once the vehicle has flown ``flown_m`` (m) along
    it from its first sample, with ``position`` (where it is, on the path) in
    front. Unlike :func:`remainder` (the nearest sample), it cannot jump to
    another part of a path that crosses or runs over itself, as a survey
    pattern's turns do."""
    S = np.asarray(samples, float)
    p = np.asarray(position, float)
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(S, axis=0), axis=1))]
    rest = S[int(np.searchsorted(cum, flown_m + 1e-3, side="right")):]  # the samples more than 1 mm ahead
    rest = np.vstack([p, rest]) if len(rest) else np.vstack([p, S[-1]])
    return rest


def resampled_remainder(samples: np.ndarray | None, start, goal, n: int) -> np.ndarray | None:
    """The rest of an old path from ``start`` (3,) m to ``goal`` (3,) m, as
    ``n`` points evenly spaced by arc length, or None when the old path
    ``samples`` (m, 3) m is unusable (missing, not (m >= 2, 3), not finite).

    The old polyline is cut at the point of its pieces nearest to ``start``
    (:func:`project_onto_pieces`); ``start`` is joined to that point, and
    ``goal`` is appended if the old path ended elsewhere (the last point is
    ``goal`` exactly)."""
    S = np.asarray(samples, float) if samples is not None else None
    if S is None or S.ndim != 2 or S.shape[1] != 3 or len(S) < 2 or not np.isfinite(S).all():
        return None
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)
    _, foot, _ = project_onto_pieces(S, start)
    k = int(np.argmin(np.linalg.norm(foot - start, axis=1)))
    pts = [start[None], foot[k][None], S[k + 1:]]
    if math.dist(S[-1], goal) > 1e-6:
        pts.append(goal[None])
    P = np.concatenate(pts, axis=0)
    P[-1] = goal
    return resample_by_arc_length(P, n)


def resample_by_arc_length(points: np.ndarray, n: int) -> np.ndarray:
    """n points (n, 3) m evenly spaced by arc length along the polyline
    ``points`` (m, 3) m (pieces of length 0 are skipped; a polyline of
    length 0 gives its first point n times)."""
    P = np.asarray(points, float)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(P[:1], n, axis=0)
    keep = np.concatenate([[True], seg > 0])
    s, P = s[keep], P[keep]
    q = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(q, s, P[:, k]) for k in range(3)], axis=1)
