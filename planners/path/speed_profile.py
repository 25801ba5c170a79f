"""The through-water speed along a path as a decision (issue 28).

Where the vehicle has a speed range (``vehicle.decides_speed``) the planners
choose a speed per piece of the path. For a *fixed geometry* the choice
separates by piece in a steady field: piece k, of length ds in a current with
components ``c_par`` along and ``c_perp`` across it, flown at v, costs

    f_k(v) = rate(v) ds / g(v),   g(v) = c_par + sqrt(v^2 - c_perp^2),
    rate(v) = a + b P(v) / P_ref                      (the objective per second)

so :func:`piece_optimum` minimises each piece's f_k on its own (a grid scan
of the speed range, then golden-section search in the best grid cell), within
what the kinematic limits allow: a corner's yaw rate is its ground speed over
its arc's radius (the verdict's rule), so each corner caps the ground speed,
hence the through-water speed, of the pieces beside it. In a time-varying
field the currents are taken at the times the vehicle passes at the chosen
speeds, and the choice is repeated (a few fixed-point passes).

:func:`planners.path.evaluation.best_speeds` is the speed polish every
planner's answer gets (:func:`planners.path.evaluation.path_result` calls it): the optimum per
piece, judged by the shared verdict against the constant cruise speed and the
planner's own speeds (``hint``), the best kept (valid first, then the lower
cost), so it is never worse than either. :func:`estimate_speeds` is the same
optimum on many polylines without the kinematic caps (TOM-P's edge estimates).
:func:`knot_profile` is the smooth profile firefly carries in its encoding.
"""
from __future__ import annotations

import math

import numpy as np

from models import linalg
from models.vehicle import MIN_GROUND_SPEED_FRACTION, travel_time

__all__ = ["piece_optimum", "piece_frames", "piece_currents", "best_rate_table", "estimate_speeds", "knot_profile",
           "knot_weights", "speed_rate", "GRID_POINTS", "GOLDEN_STEPS", "PASSES"]

#: speeds of the grid scan over the range
GRID_POINTS = 33
#: golden-section steps inside the best grid cell (the cell shrinks by 0.618 per step)
GOLDEN_STEPS = 40
#: fixed-point passes in a time-varying field (currents at the times the chosen speeds give)
PASSES = 3
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


def speed_rate(vehicle, objective):
    """The objective's cost per second of flight as a function of the speed
    (m/s -> dimensionless): 1 for the time, ``a + b P(v) / P(V)`` otherwise."""
    if objective is None or not objective.uses_energy:
        return lambda v: np.ones_like(np.asarray(v, float))
    model, p_ref = vehicle.energy, vehicle.cruise_power_w
    return lambda v: objective.rate(model.power_w(v), p_ref)


def _piece_cost(v, ds, c_par, c_perp2, rate):
    """f_k(v) = rate(v) ds / g(v); a speed that cannot beat the current
    (``c_perp >= v`` or ``g`` below the crawl floor) costs inf."""
    g = c_par + np.sqrt(np.maximum(v * v - c_perp2, 0.0))
    ok = (c_perp2 < v * v) & (g > MIN_GROUND_SPEED_FRACTION * v)
    return np.where(ok, rate(v) * ds / np.where(ok, g, 1.0), np.inf)


def piece_optimum(ds, c_par, c_perp, rate, lo: float, hi, grid: int = GRID_POINTS, steps: int = GOLDEN_STEPS):
    """The speed (m/s) in [lo, hi] of least ``f_k`` for every piece (arrays of
    one shape: lengths ds m, current along c_par and across c_perp m/s; ``hi``
    a number or a cap per piece, at least ``lo``). A piece no speed in its
    range can fly gets ``hi``."""
    ds, c_par = np.asarray(ds, float), np.asarray(c_par, float)
    c_perp2 = np.asarray(c_perp, float) ** 2
    hi = np.maximum(np.broadcast_to(np.asarray(hi, float), ds.shape), lo)
    u = np.linspace(0.0, 1.0, grid)
    V = lo + u * (hi[..., None] - lo)  # (..., grid)
    F = _piece_cost(V, ds[..., None], c_par[..., None], c_perp2[..., None], rate)
    i = np.argmin(F, axis=-1)
    none = ~np.isfinite(np.take_along_axis(F, i[..., None], -1)[..., 0])
    a = np.take_along_axis(V, np.maximum(i - 1, 0)[..., None], -1)[..., 0]
    b = np.take_along_axis(V, np.minimum(i + 1, grid - 1)[..., None], -1)[..., 0]
    x1, x2 = b - _INVPHI * (b - a), a + _INVPHI * (b - a)
    f1, f2 = (_piece_cost(x, ds, c_par, c_perp2, rate) for x in (x1, x2))
    for _ in range(steps):
        left = f1 <= f2  # the minimum lies in [a, x2]
        a, b = np.where(left, a, x1), np.where(left, x2, b)
        x1n, x2n = b - _INVPHI * (b - a), a + _INVPHI * (b - a)
        f_new = _piece_cost(np.where(left, x1n, x2n), ds, c_par, c_perp2, rate)
        x1, x2 = np.where(left, x1n, x2), np.where(left, x1, x2n)
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    best = np.where(f1 <= f2, x1, x2)
    grid_best = np.take_along_axis(V, i[..., None], -1)[..., 0]  # golden search never loses to its grid point
    best = np.where(_piece_cost(best, ds, c_par, c_perp2, rate)
                    <= _piece_cost(grid_best, ds, c_par, c_perp2, rate), best, grid_best)
    return np.where(none, hi, best)


def best_rate_table(rate, lo: float, hi: float, c_max: float, n: int = 129):
    """The least objective cost per metre (s/m) over the speed range as a
    function of the current along and across a piece, ``(c_par, c_perp) ->
    min_v rate(v) / g(v)``: tabulated on an n x n grid over
    [-c_max, c_max] x [0, c_max] m/s by :func:`piece_optimum` and
    interpolated bilinearly (inf where a grid corner cannot be flown), for
    searches that weigh millions of pieces (the reference's lattice)."""
    c_max = max(float(c_max), 1e-6)
    par = np.linspace(-c_max, c_max, n)
    perp = np.linspace(0.0, c_max, n)
    Cp, Cq = np.meshgrid(par, perp, indexing="ij")
    v = piece_optimum(np.ones_like(Cp), Cp, Cq, rate, lo, hi)
    g = Cp + np.sqrt(np.maximum(v * v - Cq * Cq, 0.0))
    ok = (Cq < v) & (g > MIN_GROUND_SPEED_FRACTION * v)
    table = np.where(ok, rate(v) / np.where(ok, g, 1.0), np.inf)
    step = c_max / (n - 1)

    def per_metre(c_par, c_perp):
        x = np.clip((np.asarray(c_par, float) + c_max) / step, 0.0, n - 1.0)
        y = np.clip(np.asarray(c_perp, float) / step, 0.0, n - 1.0)
        i = np.minimum(x.astype(int), n - 2)
        j = np.minimum(y.astype(int), n - 2)
        fx, fy = x - i, y - j
        t00, t10, t01, t11 = table[i, j], table[i + 1, j], table[i, j + 1], table[i + 1, j + 1]
        with np.errstate(invalid="ignore"):
            out = (t00 * (1 - fx) + t10 * fx) * (1 - fy) + (t01 * (1 - fx) + t11 * fx) * fy
        return np.where(np.isfinite(out), out, np.inf)

    return per_metre


def piece_frames(S: np.ndarray):
    """Lengths (..., n) m, unit tangents (..., n, 3) and midpoints of the pieces of polylines S (..., n + 1, 3)."""
    d = np.diff(S, axis=-2)
    ds = np.linalg.norm(d, axis=-1)
    return ds, d / np.where(ds > 0, ds, 1.0)[..., None], 0.5 * (S[..., 1:, :] + S[..., :-1, :])


def piece_currents(field, S, mid, tangent, V, t0):
    """(c_par, c_perp) m/s of the pieces of S (..., n + 1, 3) at the times the vehicle passes their
    middles flown at the speeds V (a number or (..., n))."""
    if field.steady:
        t_mid = np.full(mid.shape[:-1], float(np.max(t0)))
    else:
        tt = travel_time(S, field, V, t0=t0)
        t_mid = tt.arrival_s[..., :-1] + 0.5 * tt.piece_time_s
    c = np.asarray(field.velocity(mid, t_mid), float)
    c_par = np.einsum("...i,...i->...", c, tangent)
    perp = c - c_par[..., None] * tangent
    return c_par, np.sqrt(np.einsum("...i,...i->...", perp, perp))


def estimate_speeds(S: np.ndarray, field, vehicle, objective, t0=0.0) -> np.ndarray:
    """The speed (..., n) m/s of least objective for each piece of polylines
    S (..., n + 1, 3) within the vehicle's speed range (no kinematic caps:
    TOM-P's estimates), currents at the times the vehicle passes (a few
    passes in a time-varying field; ``field`` None: still water)."""
    lo, hi = vehicle.speed_bounds
    ds, tangent, mid = piece_frames(np.asarray(S, float))
    rate = speed_rate(vehicle, objective)
    if field is None:
        return piece_optimum(ds, np.zeros_like(ds), np.zeros_like(ds), rate, lo, hi)
    V = np.full(ds.shape, float(vehicle.speed))
    for _ in range(1 if field.steady else PASSES):
        c_par, c_perp = piece_currents(field, S, mid, tangent, V, t0)
        V = piece_optimum(ds, c_par, c_perp, rate, lo, hi)
    return V


def knot_weights(n_knots: int, n_pieces: int) -> np.ndarray:
    """(n_pieces, n_knots) weights of a piecewise-linear profile through
    ``n_knots`` evenly spaced knots, at the pieces' middles (rows sum to 1)."""
    u = (np.arange(n_pieces) + 0.5) / n_pieces
    knots = np.linspace(0.0, 1.0, n_knots)
    if n_knots == 1:
        return np.ones((n_pieces, 1))
    return np.maximum(1.0 - np.abs(u[:, None] - knots[None, :]) * (n_knots - 1), 0.0)


def knot_profile(knots: np.ndarray, n_pieces: int, lo: float, hi: float) -> np.ndarray:
    """Speeds (..., n_pieces) m/s of the profiles through ``knots`` (..., K) in
    box units (0: ``lo``, 1: ``hi`` m/s)."""
    W = knot_weights(knots.shape[-1], n_pieces)
    return lo + np.clip(linalg.matmul(np.asarray(knots, float)[..., None, :], W.T)[..., 0, :], 0.0, 1.0) * (hi - lo)
