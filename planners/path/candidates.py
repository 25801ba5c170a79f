"""Candidate paths of the B-spline planners (firefly, casadi): the search
box, the start heading, and families of initial control points.

Nothing here judges a path: travel time and violations come from
:func:`planners.path.evaluation.evaluate_paths` only. These helpers build
candidate control points (straight, bowed, S-shaped, through via points,
uniform as in the paper's eq. 10), keep them in the search box and pin a
path begun on the move to the vehicle's heading.

Units: metres, radians; control points (..., n, 3) m.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from models.spline import clamped_knots
from models.spline import design_matrix as spline_design_matrix
from planners.base import PathProblem

__all__ = [
    "search_box",
    "start_heading",
    "pin_start_heading",
    "heading_pin",
    "greville",
    "design_matrix",
    "lateral_axis",
    "bowed_control_points",
    "via_point_control_points",
    "path_family",
]


def search_box(problem: PathProblem) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (3,) of the search box, m: the problem's bounds
    intersected with the vehicle's depth band (depth: the band wins if they
    do not overlap)."""
    (x0, x1), (y0, y1), (z0, z1) = problem.bounds
    d0, d1 = problem.vehicle.depth_range
    zl, zh = max(z0, d0), min(z1, d1)
    if zl > zh:
        zl, zh = d0, d1
    return np.array([x0, y0, zl], float), np.array([x1, y1, zh], float)


def start_heading(problem: PathProblem) -> np.ndarray | None:
    """The unit horizontal heading (3,) the vehicle has at the start of a path
    begun on the move (``problem.start_velocity``), or None: any heading."""
    v = problem.start_velocity
    if v is None:
        return None
    g = float(np.hypot(v[0], v[1]))
    return None if g < 1e-9 else np.array([v[0] / g, v[1] / g, 0.0])


def _box_exit(p: np.ndarray, d: np.ndarray, lo, hi) -> float:
    """Distance (m) along the horizontal direction d (unit) from p to where it leaves the box [lo, hi]
    (inf when d is about 0; negative when p lies outside)."""
    t = math.inf
    for k in range(2):
        if d[k] > 1e-12:
            t = min(t, (hi[k] - p[k]) / d[k])
        elif d[k] < -1e-12:
            t = min(t, (lo[k] - p[k]) / d[k])
    return t


def _ray_exit(problem: PathProblem, h: np.ndarray) -> float:
    """Distance (m, >= 0) along the heading ray h from the start to where it leaves the search box (horizontally)."""
    return max(_box_exit(problem.start, h, *search_box(problem)), 0.0)


def _pin_distance(problem: PathProblem, n: int) -> float:
    """The least distance (m) of the pinned second control point from the start, n control points."""
    return max(0.25 * problem.distance_m / (n - 1), 1.0)


def pin_start_heading(problem: PathProblem, C: np.ndarray) -> np.ndarray:
    """Control points C (..., n, 3) m with the second one moved onto the
    vehicle's heading ray (keeping its depth): a clamped B-spline leaves its
    first control point towards its second, so the path then starts along the
    heading and the turn onto it is the spline's own curvature. The distance
    along the ray is kept, at least a quarter of the control spacing (1 m at
    least), at most where the ray leaves the search box. A problem without a
    start heading returns C unchanged."""
    h = start_heading(problem)
    if h is None or C.shape[-2] < 3:
        return C
    p0 = problem.start
    d = (C[..., 1, 0] - p0[0]) * h[0] + (C[..., 1, 1] - p0[1]) * h[1]
    d = np.minimum(np.maximum(d, _pin_distance(problem, C.shape[-2])), _ray_exit(problem, h))
    out = np.array(C, float, copy=True)
    out[..., 1, :2] = p0[:2] + d[..., None] * h[:2]
    return out


def heading_pin(problem: PathProblem, n_lo: int, n_hi: int) -> tuple:
    """:func:`pin_start_heading`'s arguments for the compiled firefly
    iteration, control-point counts n_lo..n_hi: (pin?, start (3,) m, heading
    (3,), least distance per count (N,) m, the ray's exit distance m)."""
    h = start_heading(problem)
    counts = range(n_lo, n_hi + 1)
    if h is None:
        return False, np.zeros(3), np.zeros(3), np.ones(len(counts)), math.inf
    d_min = np.array([_pin_distance(problem, n) if n >= 3 else 1.0 for n in counts])
    return True, np.asarray(problem.start, float), h, d_min, _ray_exit(problem, h)


@lru_cache(maxsize=64)
def greville(n_ctrl: int, degree: int = 3) -> np.ndarray:
    """Greville abscissae (n_ctrl,) in [0, 1] of the clamped uniform B-spline:
    a control point placed on a curve at its Greville parameter makes the
    spline follow that curve closely. Cached: the array is read-only."""
    k = min(degree, n_ctrl - 1)
    t = clamped_knots(n_ctrl, k)
    g = np.array([t[i + 1:i + k + 1].mean() for i in range(n_ctrl)])
    g.flags.writeable = False
    return g


def design_matrix(u: np.ndarray, n_ctrl: int, degree: int = 3) -> np.ndarray:
    """(len(u), n_ctrl) basis of the clamped uniform B-spline at parameters u in [0, 1]."""
    k = min(degree, n_ctrl - 1)
    u = np.clip(np.asarray(u, float), 0.0, 1.0)
    return spline_design_matrix(u, clamped_knots(n_ctrl, k), k)


def lateral_axis(problem: PathProblem) -> tuple[np.ndarray, float]:
    """Unit horizontal normal (3,) to the start -> goal line (to its left) and
    the horizontal distance start -> goal, m."""
    d = problem.goal - problem.start
    L = float(np.hypot(d[0], d[1]))
    if L < 1e-9:
        return np.array([0.0, 1.0, 0.0]), 0.0
    return np.array([-d[1] / L, d[0] / L, 0.0]), L


def bowed_control_points(problem: PathProblem, n_ctrl: int, offsets_m: np.ndarray,
                         shape: str = "bow", centre: float = 0.5) -> np.ndarray:
    """Control points (M, n_ctrl, 3) of paths that leave the straight line
    sideways by ``offsets_m`` (M,) metres (positive: to the left).

    shape ``"bow"``: one arc, peak offset at the parameter ``centre``
    (a skewed sine; one centre, or one per offset); ``"s"``: an S-curve (one
    period of a sine). Control points sit on the curve at their Greville
    abscissae.
    """
    s = greville(n_ctrl)
    if shape == "bow":
        c = np.clip(np.asarray(centre, float), 0.05, 0.95)
        c = c.reshape(-1, 1) if c.ndim else c
        # skewed bump: 0 at both ends, 1 at s = c
        w = np.where(s <= c, np.sin(0.5 * np.pi * s / c), np.sin(0.5 * np.pi * (1 - s) / (1 - c)))
    elif shape == "s":
        w = np.sin(2 * np.pi * s)
    else:
        raise ValueError(f"unknown shape {shape!r}")
    normal, _ = lateral_axis(problem)
    base = problem.start + s[:, None] * (problem.goal - problem.start)
    offsets_m = np.asarray(offsets_m, float).reshape(-1)
    w = w.reshape(-1, n_ctrl)  # one row, or one per offset
    return base[None] + offsets_m[:, None, None] * w[:, :, None] * normal


def via_point_control_points(problem: PathProblem, n_ctrl: int, vias: np.ndarray) -> np.ndarray:
    """Control points (M, n_ctrl, 3) of paths start -> via(s) -> goal: the
    polyline through ``vias`` (M, k, 3) m, with control points placed on it
    at their Greville abscissae by arc length (the spline rounds its corners)."""
    vias = np.asarray(vias, float)
    M = len(vias)
    poly = np.concatenate([np.broadcast_to(problem.start, (M, 1, 3)), vias,
                           np.broadcast_to(problem.goal, (M, 1, 3))], axis=1)  # (M, k+2, 3)
    seg = np.linalg.norm(np.diff(poly, axis=1), axis=-1)
    s = np.concatenate([np.zeros((M, 1)), np.cumsum(seg, axis=1)], axis=1)
    s /= np.maximum(s[:, -1:], 1e-9)
    g = greville(n_ctrl)
    out = np.empty((M, n_ctrl, 3))
    for i in range(M):
        for k in range(3):
            out[i, :, k] = np.interp(g, s[i], poly[i, :, k])
    return out


def path_family(problem: PathProblem, n_ctrl: int, n_paths: int, rng: np.random.Generator,
                uniform_fraction: float = 0.1, via_fraction: float = 0.35) -> np.ndarray:
    """A diverse set of initial control points (n_paths, n_ctrl, 3), clipped
    to the search box, so that every part of the box is visited by some path
    (the fields have several local optima):

    - the straight line;
    - bows to the left and right at offsets up to (and, clipped, beyond) the
      box's reach, with their peak at various places along the leg;
    - S-curves;
    - (``via_fraction``) paths through one or two via points drawn uniformly
      in the box or, half of them, near its edges (routes along the rim);
    - (``uniform_fraction``) control points drawn uniformly in the box as in
      the paper's eq. 10, ordered along the start -> goal axis.
    """
    lo, hi = search_box(problem)
    normal, L = lateral_axis(problem)
    reach = _reach(problem, normal, lo, hi)  # how far the box lets a path bow to either side (m)
    n_uni = int(round(uniform_fraction * n_paths))
    n_via = int(round(via_fraction * n_paths))
    n_shape = max(n_paths - n_uni - n_via, 1)
    out = [bowed_control_points(problem, n_ctrl, [0.0])]
    n_s = n_shape // 6
    n_bow = n_shape - 1 - n_s
    if n_bow > 0:
        from models import det_numpy  # (numpy's power rounds by the CPU's SIMD kernels)

        side = np.where(np.arange(n_bow) % 2 == 0, 1.0, -1.0)
        mag = 1.3 * det_numpy.power(rng.uniform(0.03, 1.0, n_bow), 1.5)  # more small bows than large ones
        offs = side * mag * np.where(side > 0, reach[0], reach[1])
        centres = rng.uniform(0.2, 0.8, n_bow)
        out.append(bowed_control_points(problem, n_ctrl, offs, "bow", centres))
    if n_s > 0:
        offs = rng.uniform(-1.0, 1.0, n_s) * 0.5 * min(reach)
        out.append(bowed_control_points(problem, n_ctrl, offs, "s"))
    if n_via > 0:
        k = np.where(np.arange(n_via) % 3 == 2, 2, 1)  # a third through two via points
        vias = lo + rng.random((n_via, 2, 3)) * (hi - lo)
        # half of them near the box's edges (routes along the rim of the box)
        rim = rng.random((n_via, 2)) < 0.5
        edge = rng.integers(0, 4, (n_via, 2))
        depth = rng.uniform(0.0, 0.06, (n_via, 2))
        for e, (ax, frac) in enumerate(((0, depth), (0, 1.0 - depth), (1, depth), (1, 1.0 - depth))):
            sel = rim & (edge == e)
            vias[..., ax][sel] = lo[ax] + frac[sel] * (hi[ax] - lo[ax])
        vias[:, :, 2] = problem.start[2] + rng.random((n_via, 2)) * (problem.goal[2] - problem.start[2])
        axis = problem.goal - problem.start
        two = vias[k == 2]
        order = np.argsort(_along(two, axis), axis=1, kind="stable")  # (ties by index on any CPU)
        vias[k == 2] = np.take_along_axis(two, order[..., None], axis=1)
        out.append(via_point_control_points(problem, n_ctrl, vias[k == 1, :1]))
        out.append(via_point_control_points(problem, n_ctrl, vias[k == 2]))
    if n_uni > 0:
        out.append(_uniform_control_points(problem, n_ctrl, n_uni, rng, lo, hi))
    C = np.concatenate(out, axis=0)[:n_paths]
    return np.clip(C, lo, hi)


def _reach(problem, normal, lo, hi) -> tuple[float, float]:
    """Largest lateral offsets (m) to the left and right of the mid-point that stay in the box."""
    mid = 0.5 * (problem.start + problem.goal)
    out = []
    for sgn in (1.0, -1.0):
        lim = _box_exit(mid, sgn * normal[:2], lo, hi)
        out.append(max(min(lim, 2.0 * problem.distance_m), 0.0))
    return out[0], out[1]


def _uniform_control_points(problem, n_ctrl, n, rng, lo, hi) -> np.ndarray:
    """eq. 10: interior control points uniform in the box, sorted along the leg's axis."""
    inner = lo + rng.random((n, n_ctrl - 2, 3)) * (hi - lo)
    axis = problem.goal - problem.start
    order = np.argsort(_along(inner, axis), axis=1, kind="stable")
    inner = np.take_along_axis(inner, order[..., None], axis=1)
    ends = np.broadcast_to
    return np.concatenate([ends(problem.start, (n, 1, 3)), inner, ends(problem.goal, (n, 1, 3))], axis=1)


def _along(points: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Projections (...,) of points (..., 3) onto ``axis`` (3,), x + y + z in that order (no BLAS)."""
    return points[..., 0] * axis[0] + points[..., 1] * axis[1] + points[..., 2] * axis[2]
