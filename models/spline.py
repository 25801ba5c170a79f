"""Clamped B-spline paths (the paper's eq. 10-12) and polyline path geometry.

A path is given by control points ``(..., n, 3)`` (m). The clamped uniform
B-spline of degree ``min(3, n - 1)`` passes through the first and last control
points, so start and goal are the first and last rows. Sampling is a matrix
product with a cached basis, so whole populations of paths are sampled at once:
``samples = B @ ctrl``.

Geometry of any polyline (samples of a spline, a lattice path, an OMPL path):
yaw (math angle of the horizontal track, rad), pitch (rad, positive climbing,
i.e. depth decreasing), horizontal curvature (1/m) and the yaw rate at the
ground speed (rad/s).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from models import linalg

__all__ = [
    "clamped_knots",
    "basis_matrix",
    "design_matrix",
    "sample_spline",
    "spline_derivatives",
    "polyline_length",
    "piece_yaw_pitch",
    "yaw_rate",
    "spline_curvature",
    "straight_control_points",
    "resample_polyline",
]


def clamped_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Uniform clamped knot vector on [0, 1] for n_ctrl control points."""
    if n_ctrl < 2:
        raise ValueError("a B-spline path needs at least 2 control points")
    degree = min(degree, n_ctrl - 1)
    inner = np.linspace(0.0, 1.0, n_ctrl - degree + 1)
    return np.concatenate([np.zeros(degree), inner, np.ones(degree)])


def design_matrix(u: np.ndarray, knots: np.ndarray, k: int) -> np.ndarray:
    """(len(u), len(knots) - k - 1) values of the degree-``k`` B-spline basis
    on ``knots`` at the parameters u (inside the knots' span): the same
    numbers, bit for bit, as ``scipy.interpolate.BSpline.design_matrix(u,
    knots, k).toarray()`` (the same Cox-de Boor recurrence in the same order
    of operations, over all parameters at once), without importing
    scipy.interpolate (a quarter to half a second of a short command's start)."""
    u = np.asarray(u, float)
    t = np.asarray(knots, float)
    n = t.size - k - 1
    if u.size and not (t[k] <= u.min() and u.max() <= t[n]):
        raise ValueError("design_matrix: parameters outside the knots' span")
    # the knot interval of each parameter: t[ell] <= u < t[ell + 1], the last one closed (scipy's find_interval)
    ell = np.clip(np.searchsorted(t, u, side="right") - 1, k, n - 1)
    h = np.zeros((u.size, k + 1))
    h[:, 0] = 1.0
    for j in range(1, k + 1):
        hh = h[:, :j].copy()
        h[:, 0] = 0.0
        for m in range(1, j + 1):
            xb, xa = t[ell + m], t[ell + m - j]
            same = xb == xa
            with np.errstate(divide="ignore", invalid="ignore"):
                w = hh[:, m - 1] / (xb - xa)
                h[:, m - 1] = np.where(same, h[:, m - 1], h[:, m - 1] + w * (xb - u))
                h[:, m] = np.where(same, 0.0, w * (u - xa))
    B = np.zeros((u.size, n))
    cols = ell[:, None] - k + np.arange(k + 1)
    B[np.arange(u.size)[:, None], cols] = h
    return B


@lru_cache(maxsize=64)
def _basis(n_ctrl: int, n_samples: int, degree: int, nu: int) -> np.ndarray:
    k = min(degree, n_ctrl - 1)
    knots = clamped_knots(n_ctrl, k)
    u = np.linspace(0.0, 1.0, n_samples)
    if nu == 0:
        B = design_matrix(u, knots, k)
    else:
        from scipy.interpolate import BSpline  # (slow to import: the derivatives only)

        # derivative of the basis: differentiate each basis spline
        B = np.empty((n_samples, n_ctrl))
        eye = np.eye(n_ctrl)
        for i in range(n_ctrl):
            B[:, i] = BSpline(knots, eye[i], k).derivative(nu)(u) if nu <= k else 0.0
    B.setflags(write=False)
    return B


def basis_matrix(n_ctrl: int, n_samples: int, degree: int = 3, derivative: int = 0) -> np.ndarray:
    """(n_samples, n_ctrl) matrix mapping control points to samples (or their
    ``derivative``-th derivative with respect to the parameter u in [0, 1])."""
    return _basis(int(n_ctrl), int(n_samples), int(degree), int(derivative))


def sample_spline(ctrl: np.ndarray, n_samples: int = 200, degree: int = 3) -> np.ndarray:
    """Points (..., n_samples, 3) of the clamped B-spline of ``ctrl`` (..., n, 3)."""
    ctrl = np.asarray(ctrl, float)
    B = basis_matrix(ctrl.shape[-2], n_samples, degree)
    return linalg.matmul(B, ctrl)


def spline_derivatives(ctrl: np.ndarray, n_samples: int = 200, degree: int = 3):
    """First and second derivatives dP/du, d2P/du2, each (..., n_samples, 3)."""
    ctrl = np.asarray(ctrl, float)
    n = ctrl.shape[-2]
    d1 = linalg.matmul(basis_matrix(n, n_samples, degree, 1), ctrl)
    d2 = linalg.matmul(basis_matrix(n, n_samples, degree, 2), ctrl)
    return d1, d2


def spline_curvature(ctrl: np.ndarray, n_samples: int = 200, degree: int = 3) -> np.ndarray:
    """Signed horizontal curvature (1/m) of the spline at its samples."""
    d1, d2 = spline_derivatives(ctrl, n_samples, degree)
    num = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    den = np.power(np.maximum(d1[..., 0] ** 2 + d1[..., 1] ** 2, 1e-12), 1.5)
    return num / den


def straight_control_points(start, goal, n_ctrl: int) -> np.ndarray:
    """n_ctrl control points evenly spaced on the segment start -> goal."""
    s = np.linspace(0.0, 1.0, n_ctrl)[:, None]
    return (1 - s) * np.asarray(start, float) + s * np.asarray(goal, float)


def polyline_length(points: np.ndarray) -> np.ndarray:
    """Length (m) of polylines (..., n, 3)."""
    d = np.diff(points, axis=-2)
    return np.sqrt(np.einsum("...i,...i->...", d, d)).sum(axis=-1)


def piece_geometry(points: np.ndarray):
    """Yaw (math angle from +x, rad), pitch (rad, positive when depth
    decreases) and horizontal length (m) of each piece of polylines
    (..., n, 3): three (..., n-1) arrays. (The angles by :mod:`models.det_numpy`:
    numpy's arctan2 rounds by the CPU's SIMD kernels.)"""
    from models import det_numpy

    d = np.diff(points, axis=-2)
    horiz = np.hypot(d[..., 0], d[..., 1])
    yaw = det_numpy.arctan2(d[..., 1], d[..., 0])
    pitch = det_numpy.arctan2(-d[..., 2], horiz)
    return yaw, pitch, horiz


def piece_yaw_pitch(points: np.ndarray):
    """Yaw and pitch (rad) of each piece of polylines (..., n, 3), see
    :func:`piece_geometry`: two (..., n-1) arrays."""
    yaw, pitch, _ = piece_geometry(points)
    return yaw, pitch


def turn_rate(yaw: np.ndarray, horiz_m: np.ndarray, piece_time_s: np.ndarray) -> np.ndarray:
    """Yaw rate (rad/s) between consecutive pieces (..., n-1) of yaw (rad),
    horizontal length (m) and travel time (s): the wrapped yaw change over
    the time between the pieces' midpoints. A piece without horizontal length
    (vertical, or a repeated point) has no yaw: no turn there. (..., n-2)."""
    dpsi = np.remainder(np.diff(yaw, axis=-1) + np.pi, 2.0 * np.pi) - np.pi
    flat = horiz_m < 1e-6
    dpsi = np.where(flat[..., 1:] | flat[..., :-1], 0.0, dpsi)
    dt = 0.5 * (piece_time_s[..., 1:] + piece_time_s[..., :-1])
    return dpsi / np.maximum(dt, 1e-9)


def yaw_rate(points: np.ndarray, piece_time_s: np.ndarray) -> np.ndarray:
    """Yaw rate (rad/s) at the interior samples of polylines (..., n, 3).

    The track turns by the wrapped yaw change between consecutive pieces,
    over the time between their midpoints (from the travel-time law, so the
    rate is taken at the ground speed). Returns (..., n-2).
    """
    yaw, _, horiz = piece_geometry(points)
    return turn_rate(yaw, horiz, piece_time_s)


def resample_polyline(points: np.ndarray, n: int) -> np.ndarray:
    """n points evenly spaced by arc length along a polyline (k, 3) (m)."""
    P = np.asarray(points, float)
    d = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    s = np.linspace(0.0, d[-1], n)
    return np.column_stack([np.interp(s, d, P[:, k]) for k in range(P.shape[1])])
