"""The compiled physics: numba kernels of the current fields, the travel-time
law, the coast and the path verdict's terms, in one module.

The readable numpy definitions are the reference and stay where they are:
the current fields' ``velocity`` (:mod:`models.ocean`), the travel-time law
(:func:`models.vehicle.travel_time` with ``backend="numpy"``), the terrain's
exact coast queries (:meth:`models.terrain.Terrain.segment_clearance`,
:meth:`~models.terrain.Terrain.contains`, shapely/GEOS), the obstacles' exact
clearance (:meth:`models.obstacles.Obstacles.path_clearance`) and the path
evaluation (:func:`planners.path.evaluation.evaluate_paths` with
``backend="numpy"``). The kernels compute the same numbers (tests hold them to
1e-9 relative on random worlds, tests/test_eval_kernel.py) in fused loops
without temporaries. The module reads, section by section:

- **current fields** as a *field program* (:func:`field_program`): uniform,
  shear, Lamb-Oseen (steady, evolving, layered), gridded, and frozen
  snapshots and sums of these; a field with any other part has no program and
  the travel-time law calls its vectorised ``velocity`` instead;
- **the travel-time law** with its fixed-point passes for time-varying fields
  (:func:`travel_time_arrays`);
- **refinement** of the pieces (:func:`refine`);
- **the coast**: the exact distance from points and segments to the land's
  boundary segments through a uniform bucket grid, and the point-in-land test
  by crossing parity inside one bucket (:func:`coast_index`); the same
  distance formulas as GEOS (``Distance::pointToSegment``,
  ``segmentToSegment``), so the values agree with shapely's;
- **the verdict's stages and terms**, table below.

========================  ===============================================  =====================================================
term / stage              kernel                                           numpy definition
========================  ===============================================  =====================================================
refinement                :func:`refine`                                   ``planners.path.evaluation.refine_polylines``
travel time, ``current``  :func:`travel_time_arrays` (``_crab``)           ``models.vehicle.travel_time``, ``ground_speed``
``collision``: land       :func:`land_stage`                               ``planners.path.evaluation._land``
``collision``: obstacles  :func:`static_obstacle_stage`,                   ``planners.path.evaluation._collision_term``
                          :func:`moving_obstacle_stage`
lengths, sums             :func:`piece_sums`                               ``planners.path.evaluation._evaluate_numpy``
(track pieces)            ``_track_pieces``                                ``models.spline.piece_geometry``
``pitch``                 ``_pitch_term``                                  ``planners.path.evaluation._kinematic_terms``
(sample weights)          ``_sample_weights``                              ``planners.path.evaluation._sample_weights``
(corners)                 ``_track_corners``                               ``planners.path.verdict.track_corners``
``yaw_rate``: the start   ``_start_turn``                                  ``planners.path.verdict.start_turn``
``yaw_rate``: corners     ``_corner_yaw_term``                             ``planners.path.evaluation.corner_yaw_rate``
``depth`` (sea floor)     ``_depth_bands`` (``_seafloor``)                 ``planners.path.evaluation._depth_term``
``bounds``                ``_box_samples``                                 ``planners.path.evaluation._box_term``
``endpoints``             ``_end_term``                                    ``planners.path.evaluation._endpoint_term``
========================  ===============================================  =====================================================

:func:`path_terms` runs the terms from ``_track_pieces`` down, path by path,
in the order of the definition; the glue that calls the stages is
:mod:`planners.path._compiled_evaluation`. Constants the kernels copy from
the definitions are named once below, each with its source
(tests/test_kernel_constants.py holds them equal).

Every kernel lives in this one module on purpose: numba's on-disk cache
(``cache=True``) notices a change only in the file of the function it
compiled, so kernels that call one another must share a file (split into
files, a change to a helper would leave its callers' cached code stale). They
use numpy's error model (a division by zero gives inf or NaN, as in the numpy
definitions, and the loops over points can vectorise).
"""
from __future__ import annotations

import math
import threading
import weakref
from typing import NamedTuple

import numpy as np
from numba import njit

from models._det_math import atan2 as _atan2
from models._det_math import exp_neg as _exp_neg
from models._det_math import expm1_neg
from models._det_math import tan as _tan
from models._kernel_args import broadcast_array
from models._memory import retain_freed_memory
from models._threads import split_rows

#: :func:`models._det_math.source_digest` when these kernels were last compiled against it (numba's cache
#: notices a change only in this file: a change there must change this line; tests/test_det_math.py)
DET_MATH_DIGEST = "0fc723bf1d7a"

retain_freed_memory()  # the kernels' callers allocate per call: reuse freed pages (models._memory)

__all__ = [
    "FieldProgram",
    "field_program",
    "travel_time_arrays",
    "CoastIndex",
    "coast_index",
    "coast_signed_distance",
    "coast_queries",
    "refine",
    "piece_lengths",
    "land_stage",
    "static_obstacle_stage",
    "moving_obstacle_stage",
    "path_terms",
    "piece_sums",
    "bounding_box",
]

_TWO_PI = 2.0 * math.pi

# Copies of the definitions' constants. A kernel reads a module global as a compile-time constant,
# and this floor cannot import the planners' definitions; tests/test_kernel_constants.py holds every
# copy equal to its source (named in its comment).
_CRAWL = 0.05  # models.vehicle.MIN_GROUND_SPEED_FRACTION: below this fraction of V a piece is crawled
_MIN_EXCESS = 1e-3  # models.vehicle.MIN_INFEASIBLE_EXCESS
_BIG = 1.7976931348623157e308  # what np.nan_to_num makes of +inf (models.vehicle.ground_speed)
_NO_LAND = 1e9  # models.terrain.NO_LAND_DISTANCE
_MIN_LENGTH2_M2 = 1e-12  # models.obstacles._MIN_LENGTH2_M2
_CORNER_RAD = 1e-7  # planners.path.verdict._CORNER_RAD
_HEADING_ULPS = 8.0 * 2.220446049250313e-16  # planners.path.verdict._HEADING_ULPS
_NO_HEADING_M = 1e-6  # planners.path.verdict._NO_HEADING_M
_AT_REST_M_S = 1e-9  # planners.path.verdict._AT_REST_M_S
_MIN_DT_S = 1e-12  # planners.path.verdict._MIN_DT_S
_MIN_HALF_RUN_M = 1e-9  # planners.path.verdict._MIN_HALF_RUN_M
_MAX_TURN_RAD = math.pi - 1e-9  # planners.path.verdict._MAX_TURN_RAD
_AT_END_M = 1e-6  # planners.path.verdict._AT_END_M
_EXACT_MARGIN_M = 1.0  # planners.path.verdict._EXACT_MARGIN_M
_INSIDE_LAND_M = -1e-3  # planners.path.verdict._INSIDE_LAND_M
_LONE_PIECE_M = 1e-6  # planners.path.verdict._LONE_PIECE_M
_CROSSING_M = 1.0  # planners.path.verdict._CROSSING_M
# The kernels' own: the corner test decides a vertex by the bound |cross| / dot of its turn, without
# atan2, unless the bound lies in this band around its corner tolerance (planners.path.verdict.
# corner_tolerance, at least _CORNER_RAD), as factors of it (wide enough for the bound's rounding).
_STRAIGHT_BELOW = 0.9
_SHARP_ABOVE = 1.1


# =========================================================================== NaN-propagating helpers
# np.minimum / np.maximum propagate NaN; Python's min / max do not.


@njit(cache=True, error_model="numpy", inline="always")
def _nmin(a, b):
    if a != a:
        return a
    if b != b:
        return b
    return a if a <= b else b


@njit(cache=True, error_model="numpy", inline="always")
def _nmax(a, b):
    if a != a:
        return a
    if b != b:
        return b
    return a if a >= b else b


@njit(cache=True, error_model="numpy", inline="always")
def _clip(a, lo, hi):
    return _nmin(_nmax(a, lo), hi)


# =========================================================================== current fields

_UNIFORM, _SHEAR, _LAMB, _GRIDDED = 0, 1, 2, 3


class FieldProgram(NamedTuple):
    """A current field as the kernels read it: a sum of terms, each
    ``scale * term(x, y, z, t or tfix)``, plus ``bias`` (m/s).

    kinds, ioff, foff : (T,) int64, each term's kind and offsets into
        ``iparams`` / ``fparams``; scale, tfix : (T,) float64 (tfix NaN: the
        query time); bias : (3,) float64. ``t_cover`` (s): the Lamb time
        tables cover query times below it (inf: every time).
    """

    kinds: np.ndarray
    ioff: np.ndarray
    foff: np.ndarray
    iparams: np.ndarray
    fparams: np.ndarray
    scale: np.ndarray
    tfix: np.ndarray
    bias: np.ndarray
    t_cover: float

    @property
    def args(self) -> tuple:
        return (self.kinds, self.ioff, self.foff, self.iparams, self.fparams, self.scale, self.tfix, self.bias)


class _Unsupported(Exception):
    pass


def _lamb_term(f, t_need: float):
    """(ints, floats, t_cover) of a LambVortexField for times up to t_need."""
    n = len(f.radii)
    if f.evolve:
        period = float(f.update_period_s)
        kmax = int(math.floor(max(t_need, 0.0) / period)) + 1 if math.isfinite(t_need) else 1
        table = np.ascontiguousarray(f.time_table(kmax).transpose(2, 1, 0))  # (K, n, 4)
        t_cover = (table.shape[0] - 1) * period
    else:
        period = 1.0
        table = f.steady_table if n else np.zeros((1, 0, 4))
        t_cover = math.inf
    layers, z0, dz = f.kernel_layers if n else (np.ones((1, 0, 4)), 0.0, 1.0)
    K, L = table.shape[0], layers.shape[0]
    ints = [K, n, L]
    floats = np.concatenate([[period, float(z0), float(dz), float(f.gamma)], table.ravel(), layers.ravel()])
    return ints, floats, t_cover


def _gridded_term(f):
    ints = [f.t.size, f.z.size, f.y.size, f.x.size]
    floats = np.concatenate([f.t, f.z, f.y, f.x, np.ascontiguousarray(f.velocity_stack).ravel()])
    return ints, floats


def _flatten(field, scale: float, tfix, t_max: float, terms: list, bias: np.ndarray) -> float:
    """Append field's terms (kind, ints, floats, scale, tfix); add its bias. Returns its t_cover."""
    from models.ocean import (
        FrozenField,
        GriddedCurrent,
        LambVortexField,
        ShearCurrent,
        SumField,
        UniformCurrent,
    )

    kind = type(field)
    t_val = math.nan if tfix is None else float(tfix)
    if kind is UniformCurrent:
        terms.append((_UNIFORM, [], np.array([field.u, field.v, field.w], float), scale, t_val))
        return math.inf
    if kind is ShearCurrent:
        terms.append((_SHEAR, [], np.array([field.a], float), scale, t_val))
        return math.inf
    if kind is LambVortexField:
        ints, floats, cover = _lamb_term(field, t_max if tfix is None else float(tfix))
        terms.append((_LAMB, ints, floats, scale, t_val))
        return cover if tfix is None else math.inf
    if kind is GriddedCurrent:
        ints, floats = _gridded_term(field)
        terms.append((_GRIDDED, ints, floats, scale, t_val))
        return math.inf
    if kind is SumField:
        cover = math.inf
        for sub in field.fields:
            cover = min(cover, _flatten(sub, scale, tfix, t_max, terms, bias))
        return cover
    if kind is FrozenField:
        bias += scale * np.asarray(field.bias, float)
        # the innermost snapshot's time wins: a frozen field ignores the time it is asked at
        _flatten(field.base, scale * float(field.scale), float(field.t_freeze), t_max, terms, bias)
        return math.inf
    raise _Unsupported(kind.__name__)


def _build_program(field, t_max: float) -> FieldProgram | None:
    terms: list = []
    bias = np.zeros(3)
    try:
        cover = _flatten(field, 1.0, None, t_max, terms, bias)
    except _Unsupported:
        return None
    kinds = np.array([t[0] for t in terms], np.int64)
    ilens = [len(t[1]) for t in terms]
    flens = [len(t[2]) for t in terms]
    ioff = np.concatenate([[0], np.cumsum(ilens)[:-1]]).astype(np.int64) if terms else np.zeros(0, np.int64)
    foff = np.concatenate([[0], np.cumsum(flens)[:-1]]).astype(np.int64) if terms else np.zeros(0, np.int64)
    iparams = np.array([v for t in terms for v in t[1]], np.int64) if sum(ilens) else np.zeros(1, np.int64)
    fparams = np.concatenate([t[2] for t in terms]) if sum(flens) else np.zeros(1)
    return FieldProgram(kinds, ioff, foff, iparams, np.ascontiguousarray(fparams, float),
                        np.array([t[3] for t in terms], float), np.array([t[4] for t in terms], float),
                        bias, float(cover))


_PROGRAMS: dict = {}
_PROGRAMS_LOCK = threading.RLock()


def field_program(field, t_max: float = 0.0) -> FieldProgram | None:
    """The kernels' form of ``field`` for query times up to ``t_max`` (s),
    cached per field object (rebuilt when an evolving field needs a longer
    time table); None when some part of the field has no kernel."""
    key = id(field)
    with _PROGRAMS_LOCK:  # the kernel threads of one travel-time call may ask at once (the field's tables grow)
        hit = _PROGRAMS.get(key)
        if hit is not None and hit[0]() is field and (hit[1] is None or t_max < hit[1].t_cover):
            return hit[1]
        prog = _build_program(field, max(t_max, 0.0))
        try:
            ref = weakref.ref(field, lambda _r, k=key: _PROGRAMS.pop(k, None))
        except TypeError:  # not weak-referenceable: no cache
            return prog
        _PROGRAMS[key] = (ref, prog)
        return prog


@njit(cache=True, error_model="numpy", inline="always")
def _vortex_far(x, y, cx, cy, g2pi, r, gamma):
    """One Lamb-Oseen vortex's (u, v, w) m/s at (x, y) (models.ocean.lamb_oseen_velocity;
    g2pi = strength / 2 pi) where q = r^2 / l^2 >= 1/2, and 0 for the swirl where q < 1/2
    (:func:`_vortex_near` adds it): 1 - exp(-q) has no cancellation there."""
    ddx = x - cx
    ddy = y - cy
    r2 = ddx * ddx + ddy * ddy
    q = r2 / (r * r)
    if gamma != 0.0:
        eh = _exp_neg(-0.5 * q)
        # far from the core eh * eh and w would be subnormal numbers, which the FPU computes slowly
        # (3x the loop's time where the cores are small): below 1e-150 eh * eh is below 1e-300 and
        # 1 - eh * eh is 1.0 exactly either way; a w below (strength term) * 1e-250 m/s is dropped
        ehc = eh if eh > 1e-150 else 1e-150
        fac = 1.0 - ehc * ehc
        w = (gamma / _TWO_PI) * (g2pi * _TWO_PI) / r * (eh if eh > 1e-250 else 0.0)
    else:
        fac = 1.0 - _exp_neg(-q)
        w = 0.0
    fac = fac if q >= 0.5 else 0.0
    kk = g2pi * fac / max(r2, 1e-300)
    return -kk * ddy, kk * ddx, w, q < 0.5


@njit(cache=True, error_model="numpy", inline="always")
def _vortex_near(x, y, cx, cy, g2pi, r):
    """The swirl (u, v) m/s of one vortex where q < 1/2 (by expm1), else (0, 0)."""
    ddx = x - cx
    ddy = y - cy
    r2 = ddx * ddx + ddy * ddy
    q = r2 / (r * r)
    if not q < 0.5:
        return 0.0, 0.0
    kk = g2pi * (-expm1_neg(-q)) / max(r2, 1e-300)
    return -kk * ddy, kk * ddx


@njit(cache=True, error_model="numpy", inline="always")
def _rows_tuple(rows):
    """A vortex's 16 slot-group rows (see :func:`_sweep_slots`) as scalars, so the loops keep them in registers."""
    return (rows[0], rows[1], rows[2], rows[3], rows[4], rows[5], rows[6], rows[7], rows[8], rows[9], rows[10],
            rows[11], rows[12], rows[13], rows[14], rows[15])


@njit(cache=True, error_model="numpy", inline="always")
def _slot_vortex(c, f1, f2):
    """Centre (m), strength / 2 pi (m^2/s) and core radius (m) of a vortex at a point's fractions f1 within
    its time slot and f2 within its depth slot, from its rows c (:func:`_rows_tuple`): a lerp's ends times
    1 - f and f, as models._lamb_kernel.lamb_field interpolates them."""
    g1 = 1.0 - f1
    g2 = 1.0 - f2
    cx = (c[0] * g1 + c[4] * f1) + (c[8] * g2 + c[12] * f2)
    cy = (c[1] * g1 + c[5] * f1) + (c[9] * g2 + c[13] * f2)
    r = (c[3] * g1 + c[7] * f1) * (c[10] * g2 + c[14] * f2)
    g2pi = ((c[2] * g1 + c[6] * f1) * (c[11] * g2 + c[15] * f2)) / _TWO_PI
    return cx, cy, g2pi, r


@njit(cache=True, error_model="numpy")
def _sweep(x, y, u, v, w, near, bit, cx, cy, g2pi, r, gamma):
    """Add one vortex (fixed parameters) at every point (a loop of its own, so
    that it vectorises); near[p] gets ``bit`` where the point is near its core."""
    # (the accumulation is written out in both sweeps: through a helper taking the arrays the loops
    # no longer vectorise)
    for p in range(x.shape[0]):
        du, dv, dw, nr = _vortex_far(x[p], y[p], cx, cy, g2pi, r, gamma)
        u[p] += du
        v[p] += dv
        w[p] += dw
        near[p] |= bit if nr else 0


@njit(cache=True, error_model="numpy")
def _sweep_swirl(x, y, u, v, near, bit, cx, cy, g2pi, r):
    """:func:`_sweep` of a vortex without vertical velocity (gamma 0: its w
    term is +0.0 at every point, and adding it changes no w, which starts at
    +0.0), so w is not touched."""
    for p in range(x.shape[0]):
        du, dv, dw, nr = _vortex_far(x[p], y[p], cx, cy, g2pi, r, 0.0)
        u[p] += du
        v[p] += dv
        near[p] |= bit if nr else 0


@njit(cache=True, error_model="numpy")
def _sweep_slots(x, y, ft, fz, u, v, w, near, p0, count, bit, rows, gamma):
    """Add one vortex at the ``count`` points from ``p0`` (unsigned) that share their time and depth slots:
    rows = its time-table rows (x, y, strength, radius) at the slot's two ends,
    then its layer rows (dx, dy, radius factor, strength factor) at both ends;
    ft, fz the points' fractions within the slots (models._lamb_kernel.lamb_field)."""
    c = _rows_tuple(rows)
    for q in range(count):
        p = p0 + q
        cx, cy, g2pi, r = _slot_vortex(c, ft[p], fz[p])
        du, dv, dw, nr = _vortex_far(x[p], y[p], cx, cy, g2pi, r, gamma)
        u[p] += du
        v[p] += dv
        w[p] += dw
        near[p] |= bit if nr else 0


@njit(cache=True, error_model="numpy")
def _near_slots(x, y, ft, fz, u, v, near, idx, bit, rows):
    """Add one vortex's swirl by expm1 (:func:`_vortex_near`) at the points
    idx of a slot group whose ``near`` has ``bit``; rows as in
    :func:`_sweep_slots`, the parameters computed as there (:func:`_slot_vortex`)."""
    c = _rows_tuple(rows)
    for q in range(idx.shape[0]):
        p = idx[q]
        if not near[p] & bit:
            continue
        cx, cy, g2pi, r = _slot_vortex(c, ft[p], fz[p])
        du, dv = _vortex_near(x[p], y[p], cx, cy, g2pi, r)
        u[p] += du
        v[p] += dv


@njit(cache=True, error_model="numpy")
def _near_steady(x, y, u, v, near, idx, bit, cx, cy, g2pi, r):
    """:func:`_near_slots` for a vortex with fixed parameters."""
    for q in range(idx.shape[0]):
        p = idx[q]
        if near[p] & bit:
            du, dv = _vortex_near(x[p], y[p], cx, cy, g2pi, r)
            u[p] += du
            v[p] += dv


@njit(cache=True, error_model="numpy")
def _slot_keys(pts, t, tfix, ds, skip, lo, hi, K, L, period, z0, dz, ft, fz, key):
    """Each point's time slot (row k, fraction) in the K-row time table and
    depth slot in the L layers (the position clamped to [0, count - 1], the
    lower row at most count - 2, NaN in row 0; written without branches so the
    loop vectorises) of the points lo <= p < hi (their arrays' entry p - lo),
    key = k_t * L + k_z; key K * L for a point skipped (ds 0 when skip)."""
    G = K * L
    for p in range(lo, hi):
        tm = t[p] if tfix != tfix else tfix
        st = max(tm, 0.0) / period if tm == tm else tm
        st = 0.0 if st < 0.0 else st
        st = K - 1.0 if st > K - 1.0 else st
        kt = min(int(st if st == st else 0.0), K - 2) if K > 1 else 0
        f_t = st - kt if K > 1 else 0.0
        sz = (pts[2, p] - z0) / dz
        sz = 0.0 if sz < 0.0 else sz
        sz = L - 1.0 if sz > L - 1.0 else sz
        kz = min(int(sz if sz == sz else 0.0), L - 2) if L > 1 else 0
        f_z = sz - kz if L > 1 else 0.0
        ft[p - lo] = f_t
        fz[p - lo] = f_z
        key[p - lo] = G if (skip and ds[p] == 0.0) else kt * L + kz


#: points per block of :func:`_lamb_steady` (its work arrays stay in the L1 cache)
_FIELD_BLOCK = 256


@njit(cache=True, error_model="numpy")
def _lamb_steady(n, fp, tt, gamma, pts, s, ds, skip, lo, hi, out):
    """:func:`_lamb_add` for vortices that neither evolve nor change with
    depth (one slot): the points lo <= p < hi in blocks of _FIELD_BLOCK in
    their own order (no grouping; the work arrays stay in the cache), the
    points whose ds is 0 (with ``skip``) swept too but left out of ``out``.
    Per point the same arithmetic in the same vortex order as
    :func:`_lamb_add`'s, so the same bits."""
    W = _FIELD_BLOCK
    gx = np.empty(W)
    gy = np.empty(W)
    gu = np.empty(W)
    gv = np.empty(W)
    gw = np.empty(W)
    gnear = np.empty(W, np.int64)  # bit i: the point is near vortex i's core (n <= 63 per sweep)
    near_idx = np.empty(W, np.int64)
    for a in range(lo, hi, W):
        P = min(W, hi - a)
        px, py, pds = pts[0, a:a + P], pts[1, a:a + P], ds[a:a + P] if skip else ds
        ou, ov, ow = out[0, a:a + P], out[1, a:a + P], out[2, a:a + P]
        x, y, u, v, w, near = gx[:P], gy[:P], gu[:P], gv[:P], gw[:P], gnear[:P]
        for j in range(P):  # (indices from 0: no negative-index wrap to check, the loops vectorise)
            x[j] = px[j]
            y[j] = py[j]
            u[j] = 0.0
            v[j] = 0.0
            w[j] = 0.0
            near[j] = 0
        for i in range(n):
            b = tt + i * 4
            if gamma == 0.0:
                _sweep_swirl(x, y, u, v, near, np.int64(1) << (i % 63), fp[b], fp[b + 1], fp[b + 2] / _TWO_PI,
                             fp[b + 3])
            else:
                _sweep(x, y, u, v, w, near, np.int64(1) << (i % 63), fp[b], fp[b + 1], fp[b + 2] / _TWO_PI,
                       fp[b + 3], gamma)
        m = 0
        for j in range(P):  # the points near some core
            near_idx[m] = j
            m += near[j] != 0
        if m:
            for i in range(n):  # their swirl by expm1, vortex by vortex
                b = tt + i * 4
                _near_steady(x, y, u, v, near, near_idx[:m], np.int64(1) << (i % 63), fp[b], fp[b + 1],
                             fp[b + 2] / _TWO_PI, fp[b + 3])
        for j in range(P):
            if skip and pds[j] == 0.0:
                continue
            ou[j] += s * u[j]
            ov[j] += s * v[j]
            ow[j] += s * w[j]


@njit(cache=True, error_model="numpy")
def _lamb_add(ip, fp, io, fo, pts, t, tfix, s, ds, skip, lo, hi, out):
    """out += s * the Lamb-Oseen vortices with their time and depth
    interpolation (models._lamb_kernel.lamb_field) at the points lo <= p < hi
    of pts (3, N) at times t (N,) (tfix instead when not NaN); with ``skip``,
    points whose ds is 0 are left out.

    The points are grouped by their time and depth slot (a stable counting
    sort; one group when the vortices neither evolve nor change with depth):
    within a group the tables' rows are scalars, so one long loop per group
    and vortex vectorises. Its swirl factor 1 - exp(-q) is :func:`_exp_neg`'s
    where q >= 1/2; the pairs closer to a core (q < 1/2) get it from expm1
    after all the vortices' sweeps. The per-point arithmetic and the order of
    the vortices are the definition's, so the numbers do not depend on the
    grouping."""
    K = ip[io]
    n = ip[io + 1]
    L = ip[io + 2]
    period = fp[fo]
    z0 = fp[fo + 1]
    dz = fp[fo + 2]
    gamma = fp[fo + 3]
    tt = fo + 4
    lt = tt + K * n * 4
    P = hi - lo
    vary = K > 1 or L > 1
    if not vary:
        _lamb_steady(n, fp, tt, gamma, pts, s, ds, skip, lo, hi, out)
        return
    G = K * L
    ft = np.empty(P)
    fz = np.empty(P)
    key = np.empty(P, np.int64)
    _slot_keys(pts, t, tfix, ds, skip, lo, hi, K, L, period, z0, dz, ft, fz, key)
    start = np.zeros(G + 2, np.int64)
    for p in range(P):
        start[key[p] + 1] += 1
    for g in range(G + 1):
        start[g + 1] += start[g]
    fill = start[:G + 1].copy()
    live = start[G]
    order = np.empty(live, np.int64)
    gx = np.empty(live)
    gy = np.empty(live)
    gft = np.empty(live)
    gfz = np.empty(live)
    lo_u = np.uint64(lo)  # unsigned indices: no negative-index wrap to check
    x_row = pts[0]
    y_row = pts[1]
    for p in range(np.uint64(P)):
        g = key[p]
        if g == G:
            continue
        j = np.uint64(fill[g])
        fill[g] = j + np.uint64(1)
        order[j] = p + lo_u
        gx[j] = x_row[p + lo_u]
        gy[j] = y_row[p + lo_u]
        gft[j] = ft[p]
        gfz[j] = fz[p]
    gu = np.zeros(live)
    gv = np.zeros(live)
    gw = np.zeros(live)
    gnear = np.zeros(live, np.int64)  # bit i: the point is near vortex i's core (n <= 63 per sweep)
    near_idx = np.empty(live, np.int64)
    rows = np.empty((n, 16))
    for g in range(G):
        r0 = start[g]
        r1 = start[g + 1]
        if r1 == r0:
            continue
        k_t = g // L
        k_z = g - k_t * L
        for i in range(n):
            bit = np.int64(1) << (i % 63)
            if not vary:
                b = tt + i * 4
                _sweep(gx[r0:r1], gy[r0:r1], gu[r0:r1], gv[r0:r1], gw[r0:r1], gnear[r0:r1], bit, fp[b], fp[b + 1],
                       fp[b + 2] / _TWO_PI, fp[b + 3], gamma)
                continue
            a0 = tt + (k_t * n + i) * 4
            a1 = a0 + n * 4 if K > 1 else a0
            rows[i, 0], rows[i, 1], rows[i, 2], rows[i, 3] = fp[a0], fp[a0 + 1], fp[a0 + 2], fp[a0 + 3]
            rows[i, 4], rows[i, 5], rows[i, 6], rows[i, 7] = fp[a1], fp[a1 + 1], fp[a1 + 2], fp[a1 + 3]
            if L > 1:
                b0 = lt + (k_z * n + i) * 4
                b1 = b0 + n * 4
                rows[i, 8], rows[i, 9], rows[i, 10], rows[i, 11] = fp[b0], fp[b0 + 1], fp[b0 + 2], fp[b0 + 3]
                rows[i, 12], rows[i, 13], rows[i, 14], rows[i, 15] = fp[b1], fp[b1 + 1], fp[b1 + 2], fp[b1 + 3]
            else:  # no layers: offsets 0 and factors 1 (exact)
                rows[i, 8], rows[i, 9], rows[i, 10], rows[i, 11] = 0.0, 0.0, 1.0, 1.0
                rows[i, 12], rows[i, 13], rows[i, 14], rows[i, 15] = 0.0, 0.0, 1.0, 1.0
            # unsigned indices: no negative-index wrap to check, so the loop vectorises
            _sweep_slots(gx, gy, gft, gfz, gu, gv, gw, gnear, np.uint64(r0), np.uint64(r1 - r0), bit, rows[i], gamma)
        m = 0
        for j in range(r0, r1):  # the group's points near some core
            near_idx[m] = j
            m += gnear[j] != 0
        if m == 0:
            continue
        for i in range(n):  # their swirl by expm1, vortex by vortex
            bit = np.int64(1) << (i % 63)
            if vary:
                _near_slots(gx, gy, gft, gfz, gu, gv, gnear, near_idx[:m], bit, rows[i])
            else:
                b = tt + i * 4
                _near_steady(gx, gy, gu, gv, gnear, near_idx[:m], bit, fp[b], fp[b + 1], fp[b + 2] / _TWO_PI,
                             fp[b + 3])
    for j in range(live):
        p = order[j]
        out[0, p] += s * gu[j]
        out[1, p] += s * gv[j]
        out[2, p] += s * gw[j]


@njit(cache=True, error_model="numpy", inline="always")
def _locate(fp, g0, n, q):
    """(lower index, fraction) of q on the grid fp[g0:g0+n], clamped
    (models.ocean.GriddedCurrent._locate: searchsorted right - 1)."""
    if n == 1:
        return 0, 0.0
    if q != q:
        return n - 2, math.nan
    lo_v = fp[g0]
    hi_v = fp[g0 + n - 1]
    if q < lo_v:
        q = lo_v
    if q > hi_v:
        q = hi_v
    lo = 0
    hi = n
    while lo < hi:
        mid = (lo + hi) >> 1
        if fp[g0 + mid] <= q:
            lo = mid + 1
        else:
            hi = mid
    i = min(max(lo - 1, 0), n - 2)
    return i, (q - fp[g0 + i]) / (fp[g0 + i + 1] - fp[g0 + i])


@njit(cache=True, error_model="numpy")
def _gridded_add(ip, fp, io, fo, pts, t, tfix, s, ds, skip, lo, hi, out):
    """out += s * the multilinear interpolation on a (t, z, y, x) grid, corner
    order and weights as models.ocean.GriddedCurrent.velocity (NaN corners
    propagate), at the points lo <= p < hi of pts (3, N); with ``skip``, points whose ds is 0 are left out."""
    nt = ip[io]
    nz = ip[io + 1]
    ny = ip[io + 2]
    nx = ip[io + 3]
    gt = fo
    gz = gt + nt
    gy = gz + nz
    gx = gy + ny
    data = gx + nx
    for p in range(lo, hi):
        if skip and ds[p] == 0.0:
            continue
        it, ft = _locate(fp, gt, nt, t[p] if tfix != tfix else tfix)
        iz, fz = _locate(fp, gz, nz, pts[2, p])
        iy, fy = _locate(fp, gy, ny, pts[1, p])
        ix, fx = _locate(fp, gx, nx, pts[0, p])
        u = 0.0
        v = 0.0
        w = 0.0
        for a in range(2 if nt > 1 else 1):
            ia = it if a == 0 else min(it + 1, nt - 1)
            wa = (1.0 - ft if a == 0 else ft) if nt > 1 else 1.0
            for b in range(2 if nz > 1 else 1):
                ib = iz if b == 0 else min(iz + 1, nz - 1)
                wb = (1.0 - fz if b == 0 else fz) if nz > 1 else 1.0
                for c in range(2 if ny > 1 else 1):
                    ic = iy if c == 0 else min(iy + 1, ny - 1)
                    wc = (1.0 - fy if c == 0 else fy) if ny > 1 else 1.0
                    for d in range(2 if nx > 1 else 1):
                        idd = ix if d == 0 else min(ix + 1, nx - 1)
                        wd = (1.0 - fx if d == 0 else fx) if nx > 1 else 1.0
                        wgt = wa * wb * wc * wd
                        at = data + (((ia * nz + ib) * ny + ic) * nx + idd) * 3
                        u += wgt * fp[at]
                        v += wgt * fp[at + 1]
                        w += wgt * fp[at + 2]
        out[0, p] += s * u
        out[1, p] += s * v
        out[2, p] += s * w


@njit(cache=True, error_model="numpy", nogil=True)
def _field_eval(kinds, ioff, foff, ip, fp, scale, tfix, bias, pts, t, ds, skip, lo, hi, out):
    """The program's current (m/s) at the points lo <= p < hi of pts (3, N) m
    (component-major: x, y, z rows) at times t (N,) s into out (3, N): the
    terms' sum, term by term, then the bias. With ``skip``, points whose ds
    (N,) is 0 (a padded path's zero-length pieces) get the bias alone."""
    for c in range(3):
        row = out[c, lo:hi]
        for j in range(row.shape[0]):  # (indices from 0: the loop vectorises)
            row[j] = 0.0
    for m in range(kinds.shape[0]):
        kind = kinds[m]
        fo = foff[m]
        s = scale[m]
        if kind == _LAMB:
            _lamb_add(ip, fp, ioff[m], fo, pts, t, tfix[m], s, ds, skip, lo, hi, out)
        elif kind == _GRIDDED:
            _gridded_add(ip, fp, ioff[m], fo, pts, t, tfix[m], s, ds, skip, lo, hi, out)
        else:
            for p in range(lo, hi):
                if skip and ds[p] == 0.0:
                    continue
                if kind == _UNIFORM:
                    out[0, p] += s * fp[fo]
                    out[1, p] += s * fp[fo + 1]
                    out[2, p] += s * fp[fo + 2]
                else:  # shear u = a y
                    out[0, p] += s * (fp[fo] * pts[1, p])
    for c in range(3):
        row = out[c, lo:hi]
        bc = bias[c]
        for j in range(row.shape[0]):
            row[j] += bc


def field_velocity(prog: FieldProgram, points: np.ndarray, t) -> np.ndarray:
    """The program's current (..., 3) m/s at points (..., 3) m and times t (broadcast) s."""
    p = np.asarray(points, float)
    cols = np.ascontiguousarray(p.reshape(-1, 3).T)
    tt = broadcast_array(t, p.shape[:-1]).reshape(-1)
    out = np.empty(cols.shape)
    _field_eval(*prog.args, cols, tt, np.zeros(1), False, 0, cols.shape[1], out)
    return np.ascontiguousarray(out.T).reshape(p.shape)


# =========================================================================== the travel-time law


@njit(cache=True, error_model="numpy", inline="always")
def _sel_min(a, b):
    """np.minimum (NaN propagates) by selects only, so that loops vectorise."""
    r = a if a <= b else b
    r = b if b != b else r
    return a if a != a else r


@njit(cache=True, error_model="numpy", inline="always")
def _sel_max(a, b):
    """np.maximum (NaN propagates) by selects only, so that loops vectorise."""
    r = a if a >= b else b
    r = b if b != b else r
    return a if a != a else r


@njit(cache=True, error_model="numpy", inline="always")
def _crab(tx, ty, tz, cx, cy, cz, ds, V):
    """One piece by the crab law (models.vehicle.ground_speed and the crawl
    floor): (dt s, effective ground speed m/s, ok, excess). Written with
    selects, no branches, so that the loop over pieces vectorises."""
    V2 = V * V
    g_min = _CRAWL * V
    c_par = cx * tx + cy * ty + cz * tz
    px = cx - c_par * tx
    py = cy - c_par * ty
    pz = cz - c_par * tz
    c_perp2 = px * px + py * py + pz * pz
    g = c_par + math.sqrt(_sel_max(V2 - c_perp2, 0.0))
    unknown = not (abs(g) < math.inf)
    feasible = (c_perp2 < V2) & (g > g_min) & (not unknown)
    ex = _sel_max(math.sqrt(_sel_max(c_perp2, 0.0)) - V, 0.0) / V + _sel_max(g_min - g, 0.0) / V
    ex = 0.0 if ex != ex else ex
    ex = _BIG if ex > _BIG else ex
    excess = 1.0 if unknown else ex
    g = 0.0 if unknown else g
    ok = feasible | (ds == 0.0)
    g_eff = _sel_max(g, g_min) if ok else g_min
    return ds / g_eff, g_eff, ok, excess


@njit(cache=True, error_model="numpy")
def _geometry_row(qx, qy, qz, ds, tx, ty, tz, mx, my, mz):
    """One path's pieces from its points component by component (contiguous
    rows: the loop vectorises)."""
    for k in range(ds.shape[0]):
        dx = qx[k + 1] - qx[k]
        dy = qy[k + 1] - qy[k]
        dz = qz[k + 1] - qz[k]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        ds[k] = d
        safe = d if d > 0 else 1.0
        tx[k] = dx / safe
        ty[k] = dy / safe
        tz[k] = dz / safe
        mx[k] = 0.5 * (qx[k + 1] + qx[k])
        my[k] = 0.5 * (qy[k + 1] + qy[k])
        mz[k] = 0.5 * (qz[k + 1] + qz[k])


@njit(cache=True, error_model="numpy", nogil=True)
def _piece_geometry(Q, ds, tan, mid, lo, hi):
    """Length, unit tangent and midpoint of every piece of the polylines
    lo <= b < hi of Q (B, n, 3); tan and mid are component-major (3, B, n-1)."""
    n = Q.shape[1]
    qx = np.empty(n)
    qy = np.empty(n)
    qz = np.empty(n)
    for b in range(lo, hi):
        q = Q[b]
        for k in range(n):
            qx[k] = q[k, 0]
            qy[k] = q[k, 1]
            qz[k] = q[k, 2]
        _geometry_row(qx, qy, qz, ds[b], tan[0, b], tan[1, b], tan[2, b], mid[0, b], mid[1, b], mid[2, b])


@njit(cache=True, error_model="numpy", nogil=True)
def _mid_times(dt, t0, out):
    """Times (B, n-1) s at the pieces' middles: t0 + the time before the piece + half its own."""
    for b in range(dt.shape[0]):
        acc = 0.0
        for k in range(dt.shape[1]):
            out[b, k] = (t0[b] + acc) + 0.5 * dt[b, k]
            acc += dt[b, k]


@njit(cache=True, error_model="numpy")
def _crab_row(tx, ty, tz, cx, cy, cz, ds, V, dt_new, g_eff, ok, exc):
    """The crab law on the pieces of one path (a loop of its own over contiguous rows: it vectorises)."""
    for k in range(ds.shape[0]):
        d, g, o, e = _crab(tx[k], ty[k], tz[k], cx[k], cy[k], cz[k], ds[k], V)
        dt_new[k] = d
        g_eff[k] = g
        ok[k] = o
        exc[k] = e


@njit(cache=True, error_model="numpy", inline="always")
def _settle(dt_new, dt_row, tol):
    """A path's new piece times into ``dt_row``; True while it is not settled
    (its largest change of a piece's time is NaN or not below ``tol``)."""
    moved = 0.0
    nan = False
    for k in range(dt_row.shape[0]):
        ch = abs(dt_new[k] - dt_row[k])
        nan |= ch != ch
        moved = ch if ch > moved else moved
        dt_row[k] = dt_new[k]
    return nan or not moved < tol


@njit(cache=True, error_model="numpy", nogil=True)
def _crab_pass(tan, cur, ds, V, dt, g_eff, ok, exc, rows, tol, active, lo, hi):
    """One fixed-point pass of the crab law on the paths rows[lo:hi] (their
    currents cur (3, len(rows), n-1), row r of cur for path rows[r]; tan
    (3, B, n-1)): each path's pieces get their new time, ground speed, ok and
    excess in place; a path whose largest change of a piece's time is below
    ``tol`` (not NaN) is settled (active[path] = False). Returns how many
    stay active."""
    n = ds.shape[1]
    dt_new = np.empty(n)
    left = 0
    for r in range(lo, hi):
        b = rows[r]
        _crab_row(tan[0, b], tan[1, b], tan[2, b], cur[0, r], cur[1, r], cur[2, r], ds[b], V, dt_new, g_eff[b],
                  ok[b], exc[b])
        if _settle(dt_new, dt[b], tol):
            left += 1
        else:
            active[b] = False
    return left


# ------------------------------------------------------------- a speed profile (issue 28)
# The same law with a through-water speed per piece, V (B, n-1) m/s: the pass and its row loop are separate
# kernels (the constant-speed ones above stay as they are).


@njit(cache=True, error_model="numpy")
def _crab_row_profile(tx, ty, tz, cx, cy, cz, ds, V, dt_new, g_eff, ok, exc):
    """:func:`_crab_row` with the speed V[k] (m/s) of each piece."""
    for k in range(ds.shape[0]):
        d, g, o, e = _crab(tx[k], ty[k], tz[k], cx[k], cy[k], cz[k], ds[k], V[k])
        dt_new[k] = d
        g_eff[k] = g
        ok[k] = o
        exc[k] = e


@njit(cache=True, error_model="numpy", nogil=True)
def _crab_pass_profile(tan, cur, ds, V, dt, g_eff, ok, exc, rows, tol, active, lo, hi):
    """:func:`_crab_pass` with a speed per piece, V (B, n-1) m/s."""
    n = ds.shape[1]
    dt_new = np.empty(n)
    left = 0
    for r in range(lo, hi):
        b = rows[r]
        _crab_row_profile(tan[0, b], tan[1, b], tan[2, b], cur[0, r], cur[1, r], cur[2, r], ds[b], V[b], dt_new,
                          g_eff[b], ok[b], exc[b])
        if _settle(dt_new, dt[b], tol):
            left += 1
        else:
            active[b] = False
    return left


@njit(cache=True, error_model="numpy", nogil=True)
def _gather_rows(src, rows, out):
    """out[r] = src[rows[r]] for (B, n, ...) src."""
    for r in range(rows.shape[0]):
        out[r] = src[rows[r]]


@njit(cache=True, error_model="numpy", nogil=True)
def _gather_cols(src, rows, out):
    """out[:, r] = src[:, rows[r]] for component-major (3, B, n) src."""
    for c in range(src.shape[0]):
        for r in range(rows.shape[0]):
            out[c, r] = src[c, rows[r]]


@njit(cache=True, error_model="numpy")
def _arrivals(dt, ds, ok, exc, t0, arrival, infeasible):
    """Arrival times (B, n) s and the metres of infeasible path (B,)."""
    for b in range(dt.shape[0]):
        acc = 0.0
        arrival[b, 0] = t0[b] + acc
        bad = 0.0
        for k in range(dt.shape[1]):
            acc += dt[b, k]
            arrival[b, k + 1] = t0[b] + acc
            if not ok[b, k]:
                bad += ds[b, k] * _nmax(exc[b, k], _MIN_EXCESS)
        infeasible[b] = bad


def travel_time_arrays(Q: np.ndarray, field, speed, t0, max_passes: int = 6,
                       tol_s: float = 1e-2, skip_zero: bool = False):
    """The travel-time law on polylines Q (B, n, 3) m (n >= 2) from times t0 (B,) s
    at the through-water ``speed`` (m/s): one number, or one per piece
    (broadcast to (B, n-1): a speed profile).

    Returns ``(arrival (B, n), dt (B, n-1), ground speed (B, n-1), ok (B, n-1),
    piece length (B, n-1), infeasible_m (B,))``, the same as
    :func:`models.vehicle.travel_time`'s numpy definition (fixed-point passes
    over all paths until no piece's time moves by ``tol_s``). ``skip_zero``:
    zero-length pieces (padding) are not sent to the field (their time is 0
    whatever the current; their ground speed is then not the law's). A field
    without a program is evaluated through its vectorised ``velocity``.

    A path's time never depends on the others', so the paths are split across
    the kernel threads once, each range running its own passes (the same
    numbers as one range: every path settles on its own pieces).
    """
    Q = np.ascontiguousarray(Q, dtype=float)
    t0 = broadcast_array(t0, Q.shape[:1])
    B, n = Q.shape[0], Q.shape[1]
    passes = 1 if field.steady else int(max_passes)
    shape = (B, n - 1)
    ds, dt, g, exc = (np.empty(shape) for _ in range(4))
    ok = np.empty(shape, np.bool_)
    prog = field_program(field, 0.0)
    if np.ndim(speed):  # a speed per piece
        V = broadcast_array(speed, shape)
        speed_of = lambda a, b: V[a:b]  # noqa: E731
    else:
        speed_of = lambda a, b: float(speed)  # noqa: E731

    def rows(a: int, b: int) -> None:
        _travel_rows(Q[a:b], field, prog, speed_of(a, b), t0[a:b], passes, float(tol_s), skip_zero, ds[a:b],
                     dt[a:b], g[a:b], ok[a:b], exc[a:b])

    if prog is None:  # the field's own velocity (numpy): one range
        rows(0, B)
    else:
        split_rows(B, n * (1 if passes == 1 else 3), rows)
    arrival = np.empty((B, n))
    infeasible = np.empty(B)
    _arrivals(dt, ds, ok, exc, t0, arrival, infeasible)
    return arrival, dt, g, ok, ds, infeasible


def _travel_rows(Q, field, prog, speed, t0, passes: int, tol_s: float, skip_zero: bool, ds, dt, g, ok,
                 exc) -> None:
    """The fixed-point passes of :func:`travel_time_arrays` on the paths Q (B, n, 3)
    into ds, dt, g, ok, exc (B, n-1) (one thread); ``speed`` m/s, a number
    or one per piece (B, n-1). The pieces' tangents, midpoints and currents
    are held component-major (3, B, n-1), so the loops over pieces read
    contiguous rows and vectorise."""
    crab_pass = _crab_pass if np.ndim(speed) == 0 else _crab_pass_profile
    B, n = Q.shape[0], Q.shape[1]
    if B == 0:
        return
    shape = (B, n - 1)
    tm = np.empty(shape)
    tan = np.empty((3,) + shape)
    mid = np.empty((3,) + shape)
    cur = np.empty((3,) + shape)
    _piece_geometry(Q, ds, tan, mid, 0, B)
    np.divide(ds, speed, out=dt)
    rows = np.arange(B, dtype=np.int64)
    active = np.ones(B, np.bool_)
    no_ds = np.zeros(1)
    for _ in range(passes):  # each path until its own pieces settle (its time never depends on the others)
        _mid_times(dt, t0, tm)
        R = len(rows)
        if R == B:  # every path (the first pass; a steady field)
            m_mid, m_tm, m_ds, m_cur = mid, tm, ds, cur
        else:  # only the paths still moving
            m_mid, m_tm = np.empty((3, R, n - 1)), np.empty((R, n - 1))
            m_ds, m_cur = np.empty((R, n - 1)), np.empty((3, R, n - 1))
            _gather_cols(mid, rows, m_mid)
            _gather_rows(tm, rows, m_tm)
            _gather_rows(ds, rows, m_ds)
        if prog is None:
            vel = field.velocity(np.moveaxis(m_mid, 0, -1), m_tm)
            m_cur = np.ascontiguousarray(np.moveaxis(np.asarray(vel, dtype=float), -1, 0))
        elif m_tm.size:
            if prog.t_cover < math.inf:
                t_hi = float(np.nanmax(m_tm)) if np.isfinite(m_tm).any() else 0.0
                if t_hi >= prog.t_cover:  # an evolving field's table must reach further
                    prog = field_program(field, 2.0 * t_hi)
            P = R * (n - 1)
            _field_eval(*prog.args, m_mid.reshape(3, P), m_tm.reshape(P), m_ds.reshape(P) if skip_zero else no_ds,
                        skip_zero, 0, P, m_cur.reshape(3, P))
        left = crab_pass(tan, m_cur, ds, speed, dt, g, ok, exc, rows, tol_s, active, 0, R)
        if passes == 1 or left == 0:
            break
        rows = np.nonzero(active)[0].astype(np.int64)


# =========================================================================== refinement


@njit(cache=True, error_model="numpy")
def _refine_counts(seg, L, n_sub, index):
    """Sub-pieces per piece (ceil(length / L[b]), at least 1; seg (B, m-1)
    the pieces' lengths, :func:`piece_lengths`; L (B,) the piece length of
    each path) and where each original sample lands in the refined polyline;
    returns the refined length. A path none of whose pieces is longer than
    its L (most of a population: one long piece refines them all) is counted
    by a loop without ceilings."""
    B, m = seg.shape[0], seg.shape[1] + 1
    M = 0
    for b in range(B):
        sb = seg[b]
        nb = n_sub[b]
        ib = index[b]
        Lb = L[b]
        long = 0
        for k in range(m - 1):  # (indices from 0: the loop vectorises)
            long += sb[k] / Lb > 1.0
        ib[0] = 0
        if long == 0:  # every ceiling is 1 (or 0, counted as 1)
            for k in range(m - 1):
                nb[k] = 1
                ib[k + 1] = k + 1
            acc = m - 1
        else:
            acc = 0
            for k in range(m - 1):
                c = math.ceil(sb[k] / Lb)
                nk = int(c) if c > 1.0 else 1
                nb[k] = nk
                acc += nk
                ib[k + 1] = acc
        if acc + 1 > M:
            M = acc + 1
    return M


@njit(cache=True, error_model="numpy")
def _refine_fill(P, n_sub, index, Q):
    """Evenly spaced points on every piece (models: refine_polylines), padded
    with each path's last point. A path without sub-pieces gets its points as
    ``P + 0.0 * (next - P)`` (the general formula's first point, bit for bit),
    in one flat loop."""
    B, m = P.shape[0], P.shape[1]
    M = Q.shape[1]
    for b in range(B):
        if index[b, m - 1] == m - 1:
            src = P[b].reshape(-1)
            dst = Q[b].reshape(-1)
            for i in range(3 * (m - 1)):
                dst[i] = src[i] + 0.0 * (src[i + 3] - src[i])
        else:
            for k in range(m - 1):
                nk = n_sub[b, k]
                at = index[b, k]
                for j in range(nk):
                    f = j / nk
                    for c in range(3):
                        Q[b, at + j, c] = P[b, k, c] + f * (P[b, k + 1, c] - P[b, k, c])
        for r in range(index[b, m - 1], M):
            for c in range(3):
                Q[b, r, c] = P[b, m - 1, c]


@njit(cache=True, error_model="numpy", nogil=True)
def piece_lengths(P, seg, total):
    """The pieces of the polylines P (B, m, 3) m: seg (B, m-1) each piece's
    length (m) and total (B,) their sum in piece order (m: a plain running
    sum, not numpy's pairwise one, so within (m - 1) ulp of
    ``np.linalg.norm(np.diff(P, axis=1), axis=-1).sum(-1)``). Returns the
    longest piece (NaN if any piece is not finite)."""
    best = 0.0
    finite = True
    for b in range(P.shape[0]):
        acc = 0.0
        for k in range(P.shape[1] - 1):
            dx = P[b, k + 1, 0] - P[b, k, 0]
            dy = P[b, k + 1, 1] - P[b, k, 1]
            dz = P[b, k + 1, 2] - P[b, k, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            seg[b, k] = d
            acc += d
            finite &= abs(d) < math.inf
            best = d if d > best else best
        total[b] = acc
    return best if finite else math.nan


def refine(P: np.ndarray, max_piece_m, pieces=None):
    """planners.path.evaluation.refine_polylines: ``(Q (B, M, 3), index (B, m))``;
    ``max_piece_m``: one piece length (m) for every path, or one per path (B,)
    (planners.path.verdict.path_piece_lengths: the refinement's cap applied).
    ``pieces``: P's (seg, longest) from :func:`piece_lengths` when the caller
    has them (else they are computed here)."""
    P = np.ascontiguousarray(P, dtype=float)
    B, m, _ = P.shape
    L = broadcast_array(max_piece_m, (B,))
    shortest = float(L.min()) if B else math.inf
    if pieces is None and m > 1:
        seg = np.empty((B, m - 1))
        pieces = (seg, piece_lengths(P, seg, np.empty(B)))
    longest = pieces[1] if m > 1 else 0.0
    if not shortest > 0 or not math.isfinite(longest) or longest <= shortest:  # (inf: no refinement)
        return P, np.broadcast_to(np.arange(m), (B, m))
    n_sub = np.empty((B, m - 1), np.int64)
    index = np.empty((B, m), np.int64)
    M = _refine_counts(pieces[0], L, n_sub, index)
    Q = np.empty((B, M, 3))
    _refine_fill(P, n_sub, index, Q)
    return Q, index


# =========================================================================== the coast


class CoastIndex(NamedTuple):
    """The land's boundary segments in a uniform bucket grid.

    segs : (S, 4) x0, y0, x1, y1 (m). The grid: origin (gx0, gy0), cell size
    h (m), gnx x gny cells; the segments meeting cell c are
    ``items[start[c]:start[c + 1]]``. ref (C, 2): a point of every cell off
    the boundary and ref_in (C,): whether it lies in the land (exact, by
    shapely), the anchor of the crossing-parity test.
    """

    segs: np.ndarray
    gx0: float
    gy0: float
    h: float
    gnx: int
    gny: int
    start: np.ndarray
    items: np.ndarray
    ref: np.ndarray
    ref_in: np.ndarray

    @property
    def args(self) -> tuple:
        return (self.segs, self.gx0, self.gy0, self.h, self.gnx, self.gny, self.start, self.items, self.ref,
                self.ref_in)


@njit(cache=True, error_model="numpy")
def _cell_span(segs, gx0, gy0, h, gnx, gny, s, row):
    """Columns [i0, i1] of grid row ``row`` that segment s may meet (slightly widened)."""
    x0, y0, x1, y1 = segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3]
    ylo = gy0 + row * h
    yhi = ylo + h
    eps = 1e-9 * h + 1e-12 * (abs(x0) + abs(x1) + abs(y0) + abs(y1))
    if y1 != y0:
        ta = (ylo - y0) / (y1 - y0)
        tb = (yhi - y0) / (y1 - y0)
        lo_t = max(min(ta, tb), 0.0)
        hi_t = min(max(ta, tb), 1.0)
        xa = x0 + lo_t * (x1 - x0)
        xb = x0 + hi_t * (x1 - x0)
        xmin = min(xa, xb) - eps
        xmax = max(xa, xb) + eps
    else:
        xmin = min(x0, x1) - eps
        xmax = max(x0, x1) + eps
    i0 = int(math.floor((xmin - gx0) / h))
    i1 = int(math.floor((xmax - gx0) / h))
    return max(i0, 0), min(i1, gnx - 1)


@njit(cache=True, error_model="numpy")
def _rows_of(segs, gy0, h, gny, s):
    eps = 1e-9 * h
    lo = min(segs[s, 1], segs[s, 3]) - eps
    hi = max(segs[s, 1], segs[s, 3]) + eps
    return max(int(math.floor((lo - gy0) / h)), 0), min(int(math.floor((hi - gy0) / h)), gny - 1)


@njit(cache=True, error_model="numpy")
def _bucket_segments(segs, gx0, gy0, h, gnx, gny):
    """CSR lists of the segments meeting every cell (a cover: every cell a
    segment passes through lists it)."""
    S = segs.shape[0]
    count = np.zeros(gnx * gny + 1, np.int64)
    for s in range(S):
        j0, j1 = _rows_of(segs, gy0, h, gny, s)
        for j in range(j0, j1 + 1):
            i0, i1 = _cell_span(segs, gx0, gy0, h, gnx, gny, s, j)
            for i in range(i0, i1 + 1):
                count[j * gnx + i + 1] += 1
    start = np.cumsum(count)
    items = np.empty(start[-1], np.int64)
    fill = start[:-1].copy()
    for s in range(S):
        j0, j1 = _rows_of(segs, gy0, h, gny, s)
        for j in range(j0, j1 + 1):
            i0, i1 = _cell_span(segs, gx0, gy0, h, gnx, gny, s, j)
            for i in range(i0, i1 + 1):
                c = j * gnx + i
                items[fill[c]] = s
                fill[c] += 1
    return start, items


# ---------------------------------------------------------------- GEOS's distance formulas


@njit(cache=True, error_model="numpy", inline="always")
def _pt_dist(px, py, ax, ay):
    dx = px - ax
    dy = py - ay
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, error_model="numpy")
def _point_segment(px, py, ax, ay, bx, by):
    """GEOS Distance::pointToSegment."""
    if ax == bx and ay == by:
        return _pt_dist(px, py, ax, ay)
    len2 = (bx - ax) * (bx - ax) + (by - ay) * (by - ay)
    r = ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / len2
    if r <= 0.0:
        return _pt_dist(px, py, ax, ay)
    if r >= 1.0:
        return _pt_dist(px, py, bx, by)
    s = ((ay - py) * (bx - ax) - (ax - px) * (by - ay)) / len2
    return abs(s) * math.sqrt(len2)


@njit(cache=True, error_model="numpy")
def _segment_segment(ax, ay, bx, by, cx, cy, dx, dy):
    """GEOS Distance::segmentToSegment (0 when the segments meet)."""
    if ax == bx and ay == by:
        return _point_segment(ax, ay, cx, cy, dx, dy)
    if cx == dx and cy == dy:
        return _point_segment(dx, dy, ax, ay, bx, by)
    no_hit = False
    if (max(ax, bx) < min(cx, dx) or min(ax, bx) > max(cx, dx) or max(ay, by) < min(cy, dy)
            or min(ay, by) > max(cy, dy)):
        no_hit = True
    else:
        denom = (bx - ax) * (dy - cy) - (by - ay) * (dx - cx)
        if denom == 0.0:
            no_hit = True
        else:
            r_num = (ay - cy) * (dx - cx) - (ax - cx) * (dy - cy)
            s_num = (ay - cy) * (bx - ax) - (ax - cx) * (by - ay)
            s = s_num / denom
            r = r_num / denom
            if r < 0.0 or r > 1.0 or s < 0.0 or s > 1.0:
                no_hit = True
    if no_hit:
        return min(_point_segment(ax, ay, cx, cy, dx, dy),
                   min(_point_segment(bx, by, cx, cy, dx, dy),
                       min(_point_segment(cx, cy, ax, ay, bx, by), _point_segment(dx, dy, ax, ay, bx, by))))
    return 0.0


@njit(cache=True, error_model="numpy")
def _nearest(segs, gx0, gy0, h, gnx, gny, start, items, stamp, qid, ax, ay, bx, by):
    """Exact distance (m) from the segment a -> b (a point when a = b) to the
    nearest boundary segment: rings of cells around the query until the best
    distance found is no more than the distance to every cell not searched.
    ``stamp`` (S,) marks the segments already measured for query ``qid``."""
    if segs.shape[0] == 0:
        return _NO_LAND
    if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(bx) and math.isfinite(by)):
        return math.nan
    qx0 = min(ax, bx)
    qx1 = max(ax, bx)
    qy0 = min(ay, by)
    qy1 = max(ay, by)
    i0 = min(max(int(math.floor((qx0 - gx0) / h)), 0), gnx - 1)
    i1 = min(max(int(math.floor((qx1 - gx0) / h)), 0), gnx - 1)
    j0 = min(max(int(math.floor((qy0 - gy0) / h)), 0), gny - 1)
    j1 = min(max(int(math.floor((qy1 - gy0) / h)), 0), gny - 1)
    best = math.inf
    r = 0
    while True:
        lo_i, hi_i, lo_j, hi_j = i0 - r, i1 + r, j0 - r, j1 + r
        for j in range(max(lo_j, 0), min(hi_j, gny - 1) + 1):
            edge_row = j == lo_j or j == hi_j
            for i in range(max(lo_i, 0), min(hi_i, gnx - 1) + 1):
                if r > 0 and not edge_row and i != lo_i and i != hi_i:
                    continue
                c = j * gnx + i
                for e in range(start[c], start[c + 1]):
                    s = items[e]
                    if stamp[s] == qid:
                        continue
                    stamp[s] = qid
                    if ax == bx and ay == by:
                        d = _point_segment(ax, ay, segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3])
                    else:
                        d = _segment_segment(ax, ay, bx, by, segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3])
                    if d < best:
                        best = d
        if lo_i <= 0 and hi_i >= gnx - 1 and lo_j <= 0 and hi_j >= gny - 1:
            break
        bound = math.inf  # no segment outside the searched cells is closer than this
        if lo_i > 0:
            bound = min(bound, qx0 - (gx0 + lo_i * h))
        if hi_i < gnx - 1:
            bound = min(bound, gx0 + (hi_i + 1) * h - qx1)
        if lo_j > 0:
            bound = min(bound, qy0 - (gy0 + lo_j * h))
        if hi_j < gny - 1:
            bound = min(bound, gy0 + (hi_j + 1) * h - qy1)
        if best <= bound:
            break
        r += 1
    return best if math.isfinite(best) else _NO_LAND


@njit(cache=True, error_model="numpy", inline="always")
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True, error_model="numpy")
def _in_land(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, px, py, closed):
    """Whether (px, py) lies in the land: the parity of the boundary
    crossings on the way to its cell's reference point (whose side is known
    exactly), all of which are listed in that cell. ``closed``: a point on
    the boundary counts as land (shapely's intersects; else contains)."""
    if segs.shape[0] == 0 or not (math.isfinite(px) and math.isfinite(py)):
        return False
    fi = math.floor((px - gx0) / h)
    fj = math.floor((py - gy0) / h)
    if fi < 0 or fj < 0 or fi >= gnx or fj >= gny:
        return False  # off the grid, which covers the boundary's bounding box
    c = int(fj) * gnx + int(fi)
    rx = ref[c, 0]
    ry = ref[c, 1]
    inside = ref_in[c]
    for e in range(start[c], start[c + 1]):
        s = items[e]
        ux, uy, vx, vy = segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3]
        op = _orient(ux, uy, vx, vy, px, py)
        if op == 0.0 and min(ux, vx) <= px <= max(ux, vx) and min(uy, vy) <= py <= max(uy, vy):
            return closed  # on the boundary
        su = _orient(px, py, rx, ry, ux, uy) > 0.0
        sv = _orient(px, py, rx, ry, vx, vy) > 0.0
        if su != sv and (op > 0.0) != (_orient(ux, uy, vx, vy, rx, ry) > 0.0):
            inside = not inside
    return inside


@njit(cache=True, error_model="numpy")
def _signed_distances(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, x, y, out):
    """Exact signed distance (m) of points to the land (positive in water, minus
    the distance to the coast inside land; models.terrain._exact_signed_distance)."""
    stamp = np.full(segs.shape[0], -1, np.int64)
    for p in range(x.shape[0]):
        d = _nearest(segs, gx0, gy0, h, gnx, gny, start, items, stamp, p, x[p], y[p], x[p], y[p])
        if _in_land(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, x[p], y[p], np.bool_(True)):
            d = -d
        out[p] = d


@njit(cache=True, error_model="numpy")
def _ref_clearance(segs, gx0, gy0, h, gnx, gny, start, items, ref, out):
    """Distance from every cell's reference point to the segments listed in the cell."""
    for c in range(gnx * gny):
        best = math.inf
        for e in range(start[c], start[c + 1]):
            s = items[e]
            d = _point_segment(ref[c, 0], ref[c, 1], segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3])
            if d < best:
                best = d
        out[c] = best


def coast_index(coords: np.ndarray, land_geometry) -> CoastIndex:
    """The bucket grid of boundary segments ``coords`` (S, 2, 2) m of the
    shapely geometry ``land_geometry`` (about two segments per cell)."""
    import shapely

    segs = np.ascontiguousarray(np.asarray(coords, float).reshape(-1, 4))
    S = len(segs)
    if S == 0:
        z = np.zeros(2, np.int64)
        return CoastIndex(np.zeros((0, 4)), 0.0, 0.0, 1.0, 1, 1, z, np.zeros(0, np.int64), np.zeros((1, 2)),
                          np.zeros(1, np.bool_))
    lo = np.minimum(segs[:, :2].min(0), segs[:, 2:].min(0))
    hi = np.maximum(segs[:, :2].max(0), segs[:, 2:].max(0))
    ext = np.maximum(hi - lo, 1e-6)
    h = float(max(math.sqrt(ext[0] * ext[1] / max(2.0 * S, 1.0)), ext.max() / 2048.0, 1e-3))
    gnx = int(ext[0] // h) + 1
    gny = int(ext[1] // h) + 1
    # the grid starts a fraction of a cell before the boundary's box: its lines fall off the
    # raster's grid lines (rasterised coasts run along those)
    gx0 = float(lo[0] - 0.3819660112501051 * h)
    gy0 = float(lo[1] - 0.2360679774997897 * h)
    gnx += 1
    gny += 1
    start, items = _bucket_segments(segs, gx0, gy0, h, gnx, gny)
    # a reference point per cell, clearly off the boundary
    jj, ii = np.divmod(np.arange(gnx * gny), gnx)
    ref = np.empty((gnx * gny, 2))
    todo = np.ones(gnx * gny, bool)
    clearance = np.empty(gnx * gny)
    for fx, fy in ((0.5, 0.5), (0.3090, 0.6545), (0.7071, 0.2929), (0.1123, 0.8877), (0.8660, 0.5774),
                   (0.4142, 0.1716)):
        ref[todo, 0] = gx0 + (ii[todo] + fx) * h
        ref[todo, 1] = gy0 + (jj[todo] + fy) * h
        _ref_clearance(segs, gx0, gy0, h, gnx, gny, start, items, ref, clearance)
        todo = clearance < 1e-6 * h
        if not todo.any():
            break
    if todo.any():  # pragma: no cover - a boundary through six chosen points of a cell
        raise ValueError("coast index: no cell reference point clear of the boundary")
    ref_in = np.asarray(shapely.intersects_xy(land_geometry, ref[:, 0], ref[:, 1]), np.bool_)
    return CoastIndex(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in)


def coast_signed_distance(index: CoastIndex, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Exact signed distance (m) of points (x, y) to the land, positive in water."""
    x = np.ascontiguousarray(x, float).ravel()
    y = np.ascontiguousarray(y, float).ravel()
    out = np.empty(x.shape)
    if len(x):
        _signed_distances(*index.args, x, y, out)
    return out


# =========================================================================== land


@njit(cache=True, error_model="numpy", inline="always")
def _box_distance(x, y, ax0, ax1, ay0, ay1):
    """Distance to the area's edge, positive inside (models.terrain._box_distance)."""
    return _nmin(_nmin(x - ax0, ax1 - x), _nmin(y - ay0, ay1 - y))


@njit(cache=True, error_model="numpy")
def _bilinear(grid, x0, y0, dx, dy, x, y):
    """models.terrain.Raster.bilinear at one point (NaN for non-finite input)."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return math.nan
    ny, nx = grid.shape
    fx = min(max((x - x0) / dx - 0.5, 0.0), nx - 1.0)
    fy = min(max((y - y0) / dy - 0.5, 0.0), ny - 1.0)
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    tx = fx - i
    ty = fy - j
    v00 = grid[j, i]
    v10 = grid[j, i + 1]
    v01 = grid[j + 1, i]
    v11 = grid[j + 1, i + 1]
    bottom = v00 + tx * (v10 - v00)
    top = v01 + tx * (v11 - v01)
    return bottom + ty * (top - bottom)


@njit(cache=True, error_model="numpy", nogil=True)
def land_stage(Q, seg, clearance, exact, has_land, out_area, area, raster, F, SD,
               segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, pen, clr):
    """planners.path.evaluation._land: the penetration pen (B, M-1) m of every
    refined piece into land's clearance band and its clearance clr (B, M-1) m.

    area : (x0, x1, y0, y1) of the terrain's area; raster : (x0, y0, dx, dy);
    F : the touch-distance grid (Terrain.touch_distance_grid); SD : the signed
    distance raster (Terrain.signed_distance_raster); the coast index as in
    :class:`CoastIndex` (all of them: Terrain.land_kernel_args).
    """
    B, M = Q.shape[0], Q.shape[1]
    ax0, ax1, ay0, ay1 = area[0], area[1], area[2], area[3]
    rx0, ry0, rdx, rdy = raster[0], raster[1], raster[2], raster[3]
    rx1 = rx0 + F.shape[1] * rdx
    ry1 = ry0 + F.shape[0] * rdy
    diag = math.hypot(rdx, rdy)
    lb = np.empty(M)
    known = np.empty(M, np.int8)
    stamp = np.full(segs.shape[0], -1, np.int64)
    qid = np.int64(0)  # not a literal: _nearest compiles one specialisation for every caller
    for b in range(B):
        known[:] = -1
        for k in range(M):  # Terrain.clearance_lower_bound
            x = Q[b, k, 0]
            y = Q[b, k, 1]
            if has_land:
                v = _bilinear(F, rx0, ry0, rdx, rdy, x, y) - diag
                off = not (x >= rx0 and x <= rx1 and y >= ry0 and y <= ry1)
                if off or not math.isfinite(v):
                    v = -math.inf
            else:
                v = _NO_LAND
            if out_area:
                v = _nmin(v, _box_distance(x, y, ax0, ax1, ay0, ay1))
            lb[k] = v
        moving = False
        for k in range(M - 1):
            if not seg[b, k] <= 0.0:
                moving = True
                break
        for k in range(M - 1):
            zero = seg[b, k] <= 0.0
            lone = zero and not moving
            c = _nmin(lb[k], lb[k + 1]) - 0.5 * seg[b, k]
            todo = (not zero) and (c < clearance + _EXACT_MARGIN_M or exact)
            if todo and not exact:
                # a piece with an end inside land is invalid whatever its exact clearance
                inside = False
                for e in (k, k + 1):
                    if known[e] < 0:  # Terrain.contains, once per point
                        x = Q[b, e, 0]
                        y = Q[b, e, 1]
                        ins = not (math.isfinite(x) and math.isfinite(y))
                        if not ins and has_land:
                            ins = _in_land(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, x, y,
                                           np.bool_(True))  # a typed bool, not a literal: one specialisation
                        if out_area and not ins:
                            ins = not (_box_distance(x, y, ax0, ax1, ay0, ay1) >= 0.0)
                        known[e] = 1 if ins else 0
                    inside = inside or known[e] == 1
                if inside:
                    c = _nmin(c, _INSIDE_LAND_M)
                    todo = False
            if todo or lone:
                px = Q[b, k, 0]
                py = Q[b, k, 1]
                if lone:
                    qx = px + _LONE_PIECE_M
                    qy = py + 0.0
                else:
                    qx = Q[b, k + 1, 0]
                    qy = Q[b, k + 1, 1]
                # Terrain.segment_clearance
                if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(qx) and math.isfinite(qy)):
                    c = -_NO_LAND
                elif has_land:
                    d = _nearest(segs, gx0, gy0, h, gnx, gny, start, items, stamp, qid, px, py, qx, qy)
                    qid += 1
                    if d > 0 and _in_land(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, px, py,
                                          np.bool_(False)):
                        d = -d
                    c = d
                else:
                    c = _NO_LAND
                if out_area:
                    c = _nmin(c, _nmin(_box_distance(px, py, ax0, ax1, ay0, ay1),
                                       _box_distance(qx, qy, ax0, ax1, ay0, ay1)))
            if zero and not lone:
                c = math.inf
            p = _nmax(clearance - c, 0.0)
            if c <= 0.0:  # touching or crossing the coast: a collision, plus the crossing's depth
                sd = math.inf
                for e in (k, k + 1):
                    v = _bilinear(SD, rx0, ry0, rdx, rdy, Q[b, e, 0], Q[b, e, 1]) if has_land else _NO_LAND
                    if out_area:
                        v = _nmin(v, _box_distance(Q[b, e, 0], Q[b, e, 1], ax0, ax1, ay0, ay1))
                    sd = v if e == k else _nmin(sd, v)
                p = p + _CROSSING_M + _nmax(-sd, 0.0)
            pen[b, k] = p
            clr[b, k] = c


# =========================================================================== obstacles


@njit(cache=True, error_model="numpy", inline="always")
def _psd(cx, cy, cz, ax, ay, az, bx, by, bz):
    """Distance (m) from point c to segment a -> b (models.obstacles._point_segment_distance)."""
    abx = bx - ax
    aby = by - ay
    abz = bz - az
    L2 = max(abx * abx + aby * aby + abz * abz, _MIN_LENGTH2_M2)
    u = _clip(((cx - ax) * abx + (cy - ay) * aby + (cz - az) * abz) / L2, 0.0, 1.0)
    ex = cx - (ax + u * abx)
    ey = cy - (ay + u * aby)
    ez = cz - (az + u * abz)
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, error_model="numpy", inline="always")
def _row_box(qx, qy, qz, box):
    """box (6,): the lower then upper corner of the points (qx, qy, qz) (NaN
    coordinates ignored, as :func:`_box_gap` does)."""
    for e in range(3):
        q = qx if e == 0 else (qy if e == 1 else qz)
        a = math.inf
        z = -math.inf
        for k in range(q.shape[0]):
            v = q[k]
            a = v if v < a else a
            z = v if v > z else z
        box[e] = a
        box[3 + e] = z


@njit(cache=True, error_model="numpy", inline="always")
def _row_box_gap(box, cx, cy, cz):
    """:func:`_box_gap` of a path's box (:func:`_row_box`) and the point (cx, cy, cz)."""
    g2 = 0.0
    for e in range(3):
        c = cx if e == 0 else (cy if e == 1 else cz)
        gap = max(max(box[e] - c, c - box[3 + e]), 0.0)
        g2 += gap * gap
    return math.sqrt(g2) * (1.0 - 1e-12)


@njit(cache=True, error_model="numpy", nogil=True)
def static_obstacle_stage(Q, seg, cen, R, cols, reach, piece_min, per_obs):
    """Obstacles.path_clearance, static obstacles near the population: for
    every refined piece (lengths seg (B, M-1) m) and obstacle j (centre
    cen[j], inflated radius R[j], column cols[j] of per_obs), the lower bound
    from the end points, exact (closest point) where that bound is below
    ``reach``. A path whose box keeps ``reach`` from the obstacle reports
    that distance (a lower bound, as the definition promises above reach)
    without looking at its pieces."""
    B, M = Q.shape[0], Q.shape[1]
    K = cen.shape[0]
    dist = np.empty(M)  # centre distance of every point (the sqrt of a min is the min of the sqrts)
    bound = np.empty(max(M - 1, 1))
    box = np.empty(6)
    qx = np.empty(M)  # the path's points component by component: contiguous rows for the loops below
    qy = np.empty(M)
    qz = np.empty(M)
    finite_reach = math.isfinite(reach)
    for b in range(B):
        for k in range(M):
            qx[k] = Q[b, k, 0]
            qy[k] = Q[b, k, 1]
            qz[k] = Q[b, k, 2]
        sb = seg[b]
        if finite_reach:
            _row_box(qx, qy, qz, box)
        for j in range(K):
            cx, cy, cz = cen[j, 0], cen[j, 1], cen[j, 2]
            if finite_reach:
                whole = _row_box_gap(box, cx, cy, cz) - R[j] - 1e-9
                if whole >= reach:  # the path stays clear: its lower bound, no piece below reach
                    per_obs[b, cols[j]] = whole
                    continue
            for k in range(M):
                ex = qx[k] - cx
                ey = qy[k] - cy
                ez = qz[k] - cz
                dist[k] = math.sqrt(ex * ex + ey * ey + ez * ez)
            # the bound from the end points on every piece (half its length: the point midway is the
            # farthest from both ends; selects only: the loop vectorises), then the exact distance on the
            # few pieces whose bound is below reach
            Rj = R[j]
            below = 0
            for k in range(M - 1):
                c = _sel_min(dist[k], dist[k + 1]) - 0.5 * sb[k] - Rj
                bound[k] = c
                below += c < reach
            if below:
                for k in range(M - 1):
                    if bound[k] < reach:
                        bound[k] = _psd(cx, cy, cz, qx[k], qy[k], qz[k], qx[k + 1], qy[k + 1], qz[k + 1]) - Rj
            pm = piece_min[b]
            for k in range(M - 1):
                pm[k] = _sel_min(pm[k], bound[k])
            best = math.inf
            for k in range(M - 1):
                best = _nmin(best, bound[k])
            per_obs[b, cols[j]] = best


@njit(cache=True, error_model="numpy", inline="always")
def _track_at(times, C, S, t_ref, dt_s, j, t):
    """Obstacles.at for obstacle column j of the tabulated track (C (T, K, 3), S (T, K)) at time t."""
    T = times.shape[0]
    s = _clip((t - t_ref) / dt_s, 0.0, T - 1.0)
    i = min(int(math.floor(s)), T - 2)
    f = s - i
    g = 1.0 - f
    return (g * C[i, j, 0] + f * C[i + 1, j, 0], g * C[i, j, 1] + f * C[i + 1, j, 1],
            g * C[i, j, 2] + f * C[i + 1, j, 2], g * S[i, j] + f * S[i + 1, j])


@njit(cache=True, error_model="numpy")
def _moving_exact(times, C, S, rad, t_ref, dt_s, k_sigma, j, ax, ay, az, bx, by, bz, ta, tb):
    """Obstacles._moving_clearance of one piece (a -> b flown from ta to tb) and
    moving obstacle j: on every sub-interval between the tabulated times the
    vehicle and the centre move linearly, so the closest approach is a
    point-to-segment distance of the relative motion; the radius is the larger
    of the sub-interval's ends."""
    last = times.shape[0] - 1
    ka = min(max(math.floor((ta - t_ref) / dt_s), 0.0), float(last))
    kb = min(max(math.floor((tb - t_ref) / dt_s), 0.0), float(last))
    ka_i = int(ka)
    kb_i = max(int(kb), ka_i)
    dur = tb - ta if tb > ta else 1.0
    best = math.inf
    for o in range(kb_i - ka_i + 1):
        kk = ka_i + o
        s0 = ta if o == 0 else times[min(kk, last)]
        s1 = tb if kk >= kb_i else times[min(kk + 1, last)]
        s1 = _nmax(s1, s0)
        f0 = (s0 - ta) / dur if tb > ta else 0.0
        f1 = (s1 - ta) / dur if tb > ta else 0.0
        c0x, c0y, c0z, sg0 = _track_at(times, C, S, t_ref, dt_s, j, s0)
        c1x, c1y, c1z, sg1 = _track_at(times, C, S, t_ref, dt_s, j, s1)
        r0x = (ax + f0 * (bx - ax)) - c0x
        r0y = (ay + f0 * (by - ay)) - c0y
        r0z = (az + f0 * (bz - az)) - c0z
        r1x = (ax + f1 * (bx - ax)) - c1x
        r1y = (ay + f1 * (by - ay)) - c1y
        r1z = (az + f1 * (bz - az)) - c1z
        d = _psd(0.0, 0.0, 0.0, r0x, r0y, r0z, r1x, r1y, r1z)
        Rr = _nmax(rad[j] + k_sigma * sg0, rad[j] + k_sigma * sg1)
        best = _nmin(best, d - Rr)
    return best


@njit(cache=True, error_model="numpy", inline="always")
def _box_gap(Q, b, k0, k1, lo, hi):
    """Distance (m) between the box of points Q[b, k0..k1] and the box lo..hi."""
    g2 = 0.0
    for e in range(3):
        a = math.inf
        z = -math.inf
        for k in range(k0, k1 + 1):
            v = Q[b, k, e]
            a = v if v < a else a
            z = v if v > z else z
        gap = max(max(a - hi[e], lo[e] - z), 0.0)
        g2 += gap * gap
    return math.sqrt(g2) * (1.0 - 1e-12)


@njit(cache=True, error_model="numpy")
def _swept_box(C, j, i_lo, i_hi, lo, hi):
    """The box of obstacle j's tabulated centres i_lo..i_hi."""
    for c in range(3):
        lo[c] = math.inf
        hi[c] = -math.inf
    for r in range(i_lo, i_hi + 1):
        for c in range(3):
            lo[c] = min(lo[c], C[r, j, c])
            hi[c] = max(hi[c], C[r, j, c])


@njit(cache=True, error_model="numpy", inline="always")
def _rows(t_ref, dt_s, T, ta, tb):
    """The tabulated rows the track's interpolation uses for times in [ta, tb]."""
    i_lo = int(min(max(math.floor((min(ta, tb) - t_ref) / dt_s), 0.0), T - 1.0))
    i_hi = int(min(max(math.ceil((max(ta, tb) - t_ref) / dt_s), 0.0), T - 1.0))
    return i_lo, i_hi


@njit(cache=True, error_model="numpy", nogil=True)
def moving_obstacle_stage(Q, arr, times, C, S, rad, cols, t_ref, dt_s, k_sigma, reach, piece_min, per_obs):
    """Obstacles.path_clearance for the moving obstacles near the population
    (tracks C (T, K, 3), S (T, K) of its columns, radius rad, per_obs column
    cols): every clearance below ``reach`` exact (each piece's and each
    obstacle's smallest over a path), lower bounds above it (as the
    definition promises; with reach = inf everything is exact).

    The bounds: the distance between a path's (then a 16-piece chunk's, then
    a piece's) box and the box its flight time lets the obstacle's centre
    sweep, less the obstacle's largest inflated radius; then the distance
    from the piece's middle to the centre at the middle time less half the
    piece, the centre's largest drift over half the piece's duration and the
    radius. Only pairs that no bound keeps at ``reach`` or more get the exact
    closest approach (two track interpolations per sub-interval between the
    tabulated times)."""
    B, M = Q.shape[0], Q.shape[1]
    K = rad.shape[0]
    T = times.shape[0]
    vmax = np.zeros(K)  # the largest drift speed along each track (m/s)
    rmax = np.empty(K)  # the largest inflated radius
    for j in range(K):
        top = 0.0
        for k in range(T - 1):
            dx = C[k + 1, j, 0] - C[k, j, 0]
            dy = C[k + 1, j, 1] - C[k, j, 1]
            dz = C[k + 1, j, 2] - C[k, j, 2]
            top = max(top, math.sqrt(dx * dx + dy * dy + dz * dz))
        vmax[j] = top / dt_s * (1.0 + 1e-9)
        sg = 0.0
        for k in range(T):
            sg = max(sg, S[k, j])
        rmax[j] = (rad[j] + k_sigma * sg) * (1.0 + 1e-12) + 1e-9
    screen = math.isfinite(reach)
    lo = np.empty(3)
    hi = np.empty(3)
    chunk = 16
    for b in range(B):
        finite = math.isfinite(arr[b, 0]) and math.isfinite(arr[b, M - 1])
        for j in range(K):
            best = math.inf
            if screen and finite:
                i_lo, i_hi = _rows(t_ref, dt_s, T, arr[b, 0], arr[b, M - 1])
                _swept_box(C, j, i_lo, i_hi, lo, hi)
                whole = _box_gap(Q, b, 0, M - 1, lo, hi) - rmax[j]
                if whole >= reach:  # the path stays clear of this obstacle
                    per_obs[b, cols[j]] = whole
                    continue
            for k0 in range(0, M - 1, chunk):
                k1 = min(k0 + chunk, M - 1)
                if screen and math.isfinite(arr[b, k0]) and math.isfinite(arr[b, k1]):
                    i_lo, i_hi = _rows(t_ref, dt_s, T, arr[b, k0], arr[b, k1])
                    _swept_box(C, j, i_lo, i_hi, lo, hi)
                    part = _box_gap(Q, b, k0, k1, lo, hi) - rmax[j]
                    if part >= reach:
                        best = _nmin(best, part)
                        for k in range(k0, k1):
                            piece_min[b, k] = _nmin(piece_min[b, k], part)
                        continue
                for k in range(k0, k1):
                    ta = arr[b, k]
                    tb = arr[b, k + 1]
                    if not (math.isfinite(ta) and math.isfinite(tb)):
                        piece_min[b, k] = math.nan
                        best = math.nan
                        continue
                    c = -math.inf
                    if screen:
                        cx, cy, cz, _ = _track_at(times, C, S, t_ref, dt_s, j, 0.5 * (ta + tb))
                        ex = 0.5 * (Q[b, k, 0] + Q[b, k + 1, 0]) - cx
                        ey = 0.5 * (Q[b, k, 1] + Q[b, k + 1, 1]) - cy
                        ez = 0.5 * (Q[b, k, 2] + Q[b, k + 1, 2]) - cz
                        dx = Q[b, k + 1, 0] - Q[b, k, 0]
                        dy = Q[b, k + 1, 1] - Q[b, k, 1]
                        dz = Q[b, k + 1, 2] - Q[b, k, 2]
                        c = (math.sqrt(ex * ex + ey * ey + ez * ez) * (1.0 - 1e-12)
                             - 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz) * (1.0 + 1e-12)
                             - vmax[j] * 0.5 * abs(tb - ta) - rmax[j])
                    if not c >= reach:
                        c = _moving_exact(times, C, S, rad, t_ref, dt_s, k_sigma, j, Q[b, k, 0], Q[b, k, 1],
                                          Q[b, k, 2], Q[b, k + 1, 0], Q[b, k + 1, 1], Q[b, k + 1, 2], ta, tb)
                    best = _nmin(best, c)
                    piece_min[b, k] = _nmin(piece_min[b, k], c)
            per_obs[b, cols[j]] = best


# =========================================================================== the path terms


@njit(cache=True, error_model="numpy")
def _seafloor(bx, by, bd, x, y):
    """models.bathymetry.Bathymetry.seafloor_depth at one point."""
    nx = bx.shape[0]
    ny = by.shape[0]
    iy, fy = _locate(by, 0, ny, y)
    ix, fx = _locate(bx, 0, nx, x)
    iy1 = min(iy + 1, ny - 1)
    ix1 = min(ix + 1, nx - 1)
    return ((1 - fy) * ((1 - fx) * bd[iy, ix] + fx * bd[iy, ix1])
            + fy * ((1 - fx) * bd[iy1, ix] + fx * bd[iy1, ix1]))


@njit(cache=True, error_model="numpy", inline="always")
def _track_pieces(P, b, tan_pitch, px, py, pz, plen, horiz, pdx, pdy, pdz):
    """Path b's samples component by component (contiguous rows, so the loops
    vectorise) and its pieces: 3-D and horizontal lengths (m), deltas (m).
    Returns how many pieces may be steeper than the pitch limit."""
    m = P.shape[1]
    for k in range(m):
        px[k] = P[b, k, 0]
        py[k] = P[b, k, 1]
        pz[k] = P[b, k, 2]
    steep = 0
    for k in range(m - 1):
        dx = px[k + 1] - px[k]
        dy = py[k + 1] - py[k]
        dz = pz[k + 1] - pz[k]
        plen[k] = math.sqrt(dx * dx + dy * dy + dz * dz)
        hz = math.sqrt(dx * dx + dy * dy)
        horiz[k] = hz
        pdx[k] = dx
        pdy[k] = dy
        pdz[k] = dz
        # |pitch| = atan2(|dz|, hz) exceeds the limit only if |dz| > tan(limit) hz (a margin of
        # 1e-12 covers rounding): elsewhere its term is exactly 0 and atan2 is not needed
        steep += not (abs(dz) < tan_pitch * hz)
    return steep


@njit(cache=True, error_model="numpy", inline="always")
def _pitch_term(m, plen, horiz, pdz, steep, tan_pitch, max_pitch):
    """The pitch violation (m): each piece's normalised excess over the pitch limit times its length."""
    pv = 0.0
    if steep:
        for k in range(m - 1):
            if not abs(pdz[k]) < tan_pitch * horiz[k]:
                pitch = _atan2(-pdz[k], horiz[k])
                pv += (_nmax(abs(pitch) - max_pitch, 0.0) / max_pitch) * plen[k]
    return pv


@njit(cache=True, error_model="numpy", inline="always")
def _sample_weights(m, plen, w):
    """The length (m) each sample stands for: half of each adjacent piece."""
    for k in range(m):
        wk = 0.5 * plen[k - 1] if k > 0 else 0.0
        if k < m - 1:
            wk += 0.5 * plen[k]
        w[k] = wk


@njit(cache=True, error_model="numpy", inline="always")
def _corner_tolerance(x, y, h0, h1):
    """The smallest turn (rad) that makes a vertex at x, y (m) between pieces of
    horizontal lengths h0, h1 (m; h1 < 0: one piece) a corner
    (planners.path.verdict.corner_tolerance, the same operations in the same order)."""
    inv = 1.0 / max(h0, _NO_HEADING_M)
    if h1 >= 0.0:
        inv = inv + 1.0 / max(h1, _NO_HEADING_M)
    return _CORNER_RAD + (_HEADING_ULPS * max(abs(x), abs(y))) * inv


@njit(cache=True, error_model="numpy", inline="always")
def _track_corners(m, px, py, horiz, pdx, pdy, s, dpsi, ratio, have, corner, close_k, prev, nxt, inc):
    """The track's horizontal arc length s (m) at each sample and its corners
    (planners.path.verdict.track_corners): the turn at a vertex is dpsi = the
    wrapped difference of the yaws (atan2 each) of the piece the track comes
    in on (``inc``, planners.path.verdict.incoming_pieces: the last with a
    heading, -1: none) and the next; its size is also
    atan2(|cross|, dot) <= |cross| / dot (``ratio``, inf without a heading),
    which decides whether the vertex is a corner (|dpsi| above its tolerance,
    :func:`_corner_tolerance` of the vertex ``px``, ``py`` and its pieces) without
    atan2 unless it is close to the threshold (``have``: dpsi is known). Then
    the corner before (``prev``, 0: the start) and after (``nxt``, m - 1: the
    end) each interior vertex. (``s`` is filled by :func:`_running_sums`.)"""
    if m < 3:
        return
    j = -1
    for k in range(m - 2):  # the piece the track comes in on at vertex k + 1 (a repeated point carries it)
        if horiz[k] >= _NO_HEADING_M:
            j = k
        inc[k] = j
    close = 0
    for k in range(m - 2):  # selects and gathers only
        j = max(inc[k], 0)
        flat = (horiz[k + 1] < _NO_HEADING_M) | (inc[k] < 0)  # no heading: not a corner
        cr = pdx[j] * pdy[k + 1] - pdy[j] * pdx[k + 1]
        dt = pdx[j] * pdx[k + 1] + pdy[j] * pdy[k + 1]
        x = abs(cr) / dt if dt > 0.0 else math.inf
        tol = _corner_tolerance(px[k + 1], py[k + 1], horiz[j], horiz[k + 1])
        straight = (dt > 0.0) & (x < _STRAIGHT_BELOW * tol)  # clearly below the corner threshold
        sharp = x > _SHARP_ABOVE * tol  # clearly above it
        ratio[k] = math.inf if flat else x  # an upper bound of |dpsi| (inf: none)
        dpsi[k] = 0.0
        have[k] = flat
        corner[k] = (not flat) & sharp
        near = (not flat) & (not straight) & (not sharp)
        close_k[k] = near
        close += near
    if close:
        for k in range(m - 2):
            if close_k[k]:  # near the corner threshold: as the definition computes it
                j = inc[k]
                d = ((_atan2(pdy[k + 1], pdx[k + 1]) - _atan2(pdy[j], pdx[j])) + math.pi) \
                    % _TWO_PI - math.pi  # np.remainder: the sign of the divisor (Python's float %)
                dpsi[k] = d
                have[k] = True
                corner[k] = abs(d) > _corner_tolerance(px[k + 1], py[k + 1], horiz[j], horiz[k + 1])
    last = 0
    for k in range(m - 2):  # the corner before vertex k + 1 (0: the start)
        prev[k] = last
        if corner[k]:
            last = k + 1
    last = m - 1
    for k in range(m - 3, -1, -1):  # the corner after vertex k + 1 (m - 1: the end)
        nxt[k] = last
        if corner[k]:
            last = k + 1


@njit(cache=True, error_model="numpy", inline="always")
def _start_turn(m, b, px, py, horiz, pdx, pdy, plen, s, corner, arrival, gb, heading, run_b, max_yaw, margin):
    """The turn onto a path begun on the move (planners.path.verdict.start_turn):
    (its yaw-rate violation (m), the run (m) before the first corner the
    approach adds: its length ``run_b`` where the path leaves along the heading
    ``heading`` (rad), 0 where the start is a corner). ``gb``: the approach's
    ground speed (m/s); ``margin`` (m/s): added to the turn's ground speed."""
    j0 = 0  # the first piece with a heading
    while j0 < m - 2 and horiz[j0] < _NO_HEADING_M:
        j0 += 1
    d0 = 0.0
    if horiz[j0] >= _NO_HEADING_M:
        d0 = ((_atan2(pdy[j0], pdx[j0]) - heading) + math.pi) % _TWO_PI - math.pi
    if not abs(d0) > _corner_tolerance(px[j0], py[j0], horiz[j0], -1.0):
        return 0.0, run_b
    first = m - 1  # the first corner after the start, else the end
    for k in range(m - 2):
        if corner[k]:
            first = k + 1
            break
    run0 = min(run_b, s[first])
    g0 = _nmax(gb, horiz[j0] / _nmax(arrival[b, j0 + 1] - arrival[b, j0], _MIN_DT_S)) + margin
    yr0 = g0 * _tan(0.5 * min(abs(d0), _MAX_TURN_RAD)) / _nmax(0.5 * run0, _MIN_HALF_RUN_M)
    return _nmax(abs(yr0) - max_yaw, 0.0) / max_yaw * (0.5 * plen[j0]), 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _corner_yaw_term(m, b, horiz, pdx, pdy, s, dpsi, ratio, have, corner, inc, prev, nxt, w, arrival, lead, margin,
                     max_yaw, yaw_floor, work, todo):
    """The corners' yaw-rate violation (m) (planners.path.evaluation.corner_yaw_rate):
    each corner's normalised excess over the yaw-rate limit times its sample
    weight ``w`` (a vertex that is not a ``corner`` turns by nothing; its ground
    speed over the piece the track comes in on, ``inc``, and the next); ``lead`` (m) lengthens the run before the first corner;
    ``margin`` (m/s) is added to every corner's ground speed.
    First the arc length at the corners before and after each vertex (a
    gather), then every vertex's ground speed, half run and whether a bound
    keeps it below the limit (selects only: the loop vectorises; work
    (4, m - 2) and todo (m - 2,) its scratch), then the exact term on the
    vertices left."""
    arr = arrival[b]
    g_at = work[0]
    den_at = work[1]
    s_before = work[2]
    s_after = work[3]
    for k in range(m - 2):
        pk = prev[k]
        s_before[k] = s[pk] - lead if pk == 0 else s[pk]
        s_after[k] = s[nxt[k]]
    left = 0
    for k in range(m - 2):
        sk = s[k + 1]
        run = min(sk - s_before[k], s_after[k] - sk)
        j = max(inc[k], 0)
        dt = (arr[k + 2] - arr[k + 1]) + (arr[j + 1] - arr[j])
        g = (horiz[k + 1] + horiz[j]) / max(dt, _MIN_DT_S) + margin
        den = max(0.5 * run, _MIN_HALF_RUN_M)
        # tan(x) <= x + (tan(1) - 1) x^3 on [0, 1] (its series has positive terms): a corner
        # that bound keeps below the limit has a term of exactly 0, without tan
        hb = 0.5 * ratio[k] * (1.0 + 1e-12) + 1e-15 if not have[k] else 0.5 * min(abs(dpsi[k]), _MAX_TURN_RAD)
        below = (not corner[k]) | ((hb <= 1.0) & (g * (hb + 0.5575 * hb * hb * hb) / den < yaw_floor))
        g_at[k] = g
        den_at[k] = den
        todo[k] = not below
        left += not below
    yv = 0.0
    if left == 0:
        return yv
    for k in range(m - 2):
        if not todo[k]:
            continue
        if not have[k]:
            j = inc[k]
            dpsi[k] = ((_atan2(pdy[k + 1], pdx[k + 1]) - _atan2(pdy[j], pdx[j])) + math.pi) \
                % _TWO_PI - math.pi
        d = dpsi[k]
        half = 0.5 * min(abs(d), _MAX_TURN_RAD)
        sign = 1.0 if d > 0 else (-1.0 if d < 0 else (0.0 if d == 0 else d))
        yr = sign * g_at[k] * _tan(half) / den_at[k]
        yv += (_nmax(abs(yr) - max_yaw, 0.0) / max_yaw) * w[k + 1]
    return yv


@njit(cache=True, error_model="numpy", inline="always")
def _depth_bands(qb, sb, z0, z1, has_bathy, bath_x, bath_y, bath_d, bath_clear, max_slope, floor, band):
    """Each piece's depth violation band (M-1,) (m, before the length scale;
    their sum in order is the term, :func:`_running_sums`) of one refined path
    qb (M, 3) with pieces sb (M-1,) m: outside the depth band [z0, z1], or
    below the sea floor less ``bath_clear`` bounded along a piece by its
    largest slope (selects: it vectorises)."""
    M = qb.shape[0]
    if has_bathy:
        for k in range(M):
            f = _seafloor(bath_x, bath_y, bath_d, qb[k, 0], qb[k, 1]) - bath_clear
            floor[k] = f if math.isfinite(f) else math.inf
    for k in range(M - 1):
        za = qb[k, 2]
        zb = qb[k + 1, 2]
        z_hi = _sel_max(zb, za)
        z_lo = _sel_min(zb, za)
        deepest = z1
        if has_bathy:
            deepest = _sel_min(z1, _sel_min(floor[k + 1], floor[k]) - max_slope * 0.5 * sb[k])
        band[k] = (_sel_max(z0 - z_lo, 0.0) + _sel_max(z_hi - deepest, 0.0)) * sb[k]


@njit(cache=True, error_model="numpy", inline="always")
def _box_samples(m, px, py, w, bx0, bx1, by0, by1, out):
    """Each sample's search-box violation out (m,) (m, before the length
    scale; their sum in order is the term): its distance outside the
    horizontal box times its weight (the box is convex: the samples decide)."""
    for k in range(m):
        x = px[k]
        y = py[k]
        o = (_sel_max(bx0 - x, 0.0) + _sel_max(x - bx1, 0.0)) + _sel_max(by0 - y, 0.0) + _sel_max(y - by1, 0.0)
        out[k] = o * w[k]


@njit(cache=True, error_model="numpy", inline="always")
def _running_sums(m, M, horiz, s, band, box):
    """The three running sums of a path, each in its own order, in one loop
    (independent chains overlap): the horizontal arc length s (m,) at the
    samples (s[0] = 0), and returns (the depth term: the sum of band (M-1,),
    the box term: the sum of box (m,))."""
    s[0] = 0.0
    arc = 0.0
    dv = 0.0
    bv = 0.0
    common = min(m - 1, M - 1)
    for k in range(common):
        arc = arc + horiz[k]
        s[k + 1] = arc
        dv += band[k]
        bv += box[k]
    for k in range(common, m - 1):
        arc = arc + horiz[k]
        s[k + 1] = arc
        bv += box[k]
    for k in range(common, M - 1):
        dv += band[k]
    for k in range(max(m - 1, 0), m):
        bv += box[k]
    return dv, bv


@njit(cache=True, error_model="numpy", inline="always")
def _end_term(P, b, start, goal):
    """The end-point violation (m, before the length scale): how far path b's
    first and last samples are from the start and the goal (0 within _AT_END_M)."""
    m = P.shape[1]
    e0 = 0.0
    e1 = 0.0
    for c in range(3):
        e0 += (P[b, 0, c] - start[c]) ** 2
        e1 += (P[b, m - 1, c] - goal[c]) ** 2
    ends = math.sqrt(e0) + math.sqrt(e1)
    return ends if ends > _AT_END_M else 0.0


@njit(cache=True, error_model="numpy", nogil=True)
def path_terms(P, Q, seg, arr_Q, index, max_pitch, max_yaw, z0, z1, has_bathy, bath_x, bath_y, bath_d,
               bath_clear, max_slope, box, start, goal, approach, margin, pitch_v, yaw_v, depth_v, bounds_v, end_v,
               arrival):
    """The kinematic (pitch per piece, corner yaw rate), depth-band / sea-floor,
    search-box and end-point violations of paths P (B, m, 3) refined to Q
    (B, M, 3), as planners.path.evaluation defines them (the depth, box and
    end-point terms in metres, before the evaluation's length scale); also
    the arrival times at the original samples (B, m). ``approach`` (3,): the
    ground velocity (vx, vy) m/s and the straight run m of a path begun on the
    move (planners.path.verdict.start_turn: the turn from that heading onto
    the path is a corner, and a path going on straight keeps the run; a zero
    velocity: at rest, any heading). ``margin`` (m/s): added to the ground
    speed of every corner and of the start's turn (the problem's
    ``corner_margin_m_s``). One helper per term, in the order of the
    definition (the module docstring's table)."""
    B, m = P.shape[0], P.shape[1]
    M = Q.shape[1]
    bx0, bx1, by0, by1 = box[0], box[1], box[2], box[3]
    plen = np.empty(max(m - 1, 1))
    horiz = np.empty(max(m - 1, 1))
    pdx = np.empty(max(m - 1, 1))
    pdy = np.empty(max(m - 1, 1))
    pdz = np.empty(max(m - 1, 1))
    w = np.empty(m)
    s = np.empty(m)
    dpsi = np.empty(max(m - 2, 1))
    ratio = np.empty(max(m - 2, 1))
    have = np.empty(max(m - 2, 1), np.bool_)
    corner = np.empty(max(m - 2, 1), np.bool_)
    close_k = np.empty(max(m - 2, 1), np.bool_)
    prev = np.empty(max(m - 2, 1), np.int64)
    nxt = np.empty(max(m - 2, 1), np.int64)
    inc = np.empty(max(m - 2, 1), np.int64)
    work = np.empty((4, max(m - 2, 1)))
    todo = np.empty(max(m - 2, 1), np.bool_)
    floor = np.empty(M)
    band = np.empty(max(M - 1, 1))
    box_w = np.empty(m)
    px = np.empty(m)
    py = np.empty(m)
    pz = np.empty(m)
    tan_pitch = _tan(max_pitch) * (1.0 - 1e-12)
    yaw_floor = max_yaw * (1.0 - 1e-9)
    gvx, gvy, run_b = approach[0], approach[1], approach[2]
    gb = math.hypot(gvx, gvy)
    moving = gb >= _AT_REST_M_S and m >= 2
    heading = _atan2(gvy, gvx)
    for b in range(B):
        for k in range(m):
            arrival[b, k] = arr_Q[b, index[b, k]]
        steep = _track_pieces(P, b, tan_pitch, px, py, pz, plen, horiz, pdx, pdy, pdz)
        pitch_v[b] = _pitch_term(m, plen, horiz, pdz, steep, tan_pitch, max_pitch)
        _sample_weights(m, plen, w)
        _depth_bands(Q[b], seg[b], z0, z1, has_bathy, bath_x, bath_y, bath_d, bath_clear, max_slope, floor, band)
        _box_samples(m, px, py, w, bx0, bx1, by0, by1, box_w)
        depth_v[b], bounds_v[b] = _running_sums(m, M, horiz, s, band, box_w)
        _track_corners(m, px, py, horiz, pdx, pdy, s, dpsi, ratio, have, corner, close_k, prev, nxt, inc)
        sv, lead = 0.0, 0.0
        if moving:
            sv, lead = _start_turn(m, b, px, py, horiz, pdx, pdy, plen, s, corner, arrival, gb, heading, run_b,
                                   max_yaw, margin)
        yv = 0.0
        if m >= 3:
            yv = _corner_yaw_term(m, b, horiz, pdx, pdy, s, dpsi, ratio, have, corner, inc, prev, nxt, w, arrival,
                                  lead, margin, max_yaw, yaw_floor, work, todo)
        yaw_v[b] = yv + sv
        end_v[b] = _end_term(P, b, start, goal)


@njit(cache=True, error_model="numpy")
def _coast_queries(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, a, b, closed, dist, inside):
    stamp = np.full(segs.shape[0], -1, np.int64)
    for p in range(a.shape[0]):
        dist[p] = _nearest(segs, gx0, gy0, h, gnx, gny, start, items, stamp, p, a[p, 0], a[p, 1], b[p, 0], b[p, 1])
        inside[p] = _in_land(segs, gx0, gy0, h, gnx, gny, start, items, ref, ref_in, a[p, 0], a[p, 1], closed)


def coast_queries(index: CoastIndex, a: np.ndarray, b: np.ndarray | None = None, closed: bool = True):
    """The coast kernels on their own: for segments a -> b (N, 2) m (points
    when b is None) the exact distance (m) to the nearest boundary segment
    and whether a lies in the land (``closed``: the boundary counts, as
    shapely's intersects; else contains)."""
    a = np.ascontiguousarray(np.asarray(a, float).reshape(-1, 2))
    b = a if b is None else np.ascontiguousarray(np.asarray(b, float).reshape(-1, 2))
    dist = np.empty(len(a))
    inside = np.empty(len(a), np.bool_)
    if len(a):
        _coast_queries(*index.args, a, b, bool(closed), dist, inside)
    return dist, inside




@njit(cache=True, error_model="numpy")
def piece_sums(seg, pen_land, piece_min, clearance, obstacles, land_clr, out):
    """Per path (B,): out[:, 0] the length (m), out[:, 1] the collision integral of
    land (m), out[:, 2] of obstacles (m), out[:, 3] the smallest land clearance (m)."""
    for b in range(seg.shape[0]):
        length = 0.0
        land = 0.0
        obs = 0.0
        low = math.inf
        for k in range(seg.shape[1]):
            length += seg[b, k]
            land += pen_land[b, k] * seg[b, k]
            if obstacles:
                obs += _nmax(clearance - piece_min[b, k], 0.0) * seg[b, k]
            low = _nmin(low, land_clr[b, k])
        out[b, 0] = length
        out[b, 1] = land
        out[b, 2] = obs
        out[b, 3] = low


@njit(cache=True, error_model="numpy")
def bounding_box(Q, lo, hi):
    """Corners of the box around every point of Q (B, M, 3) (NaN if any coordinate is NaN):
    one pass over the points, the six running extremes side by side."""
    flat = Q.reshape(-1)
    nan = False
    x0 = y0 = z0 = math.inf
    x1 = y1 = z1 = -math.inf
    for i in range(flat.shape[0] // 3):
        x = flat[3 * i]
        y = flat[3 * i + 1]
        z = flat[3 * i + 2]
        nan |= (x != x) | (y != y) | (z != z)
        x0 = x if x < x0 else x0
        x1 = x if x > x1 else x1
        y0 = y if y < y0 else y0
        y1 = y if y > y1 else y1
        z0 = z if z < z0 else z0
        z1 = z if z > z1 else z1
    lo[0], lo[1], lo[2] = x0, y0, z0
    hi[0], hi[1], hi[2] = x1, y1, z1
    if nan:
        for c in range(3):
            lo[c] = math.nan
            hi[c] = math.nan
