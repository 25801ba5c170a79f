"""What the evaluation's speed-ups must not change (models._compiled_physics, models._memory).

The Lamb kernel groups points by time and depth slot, skips a padded path's
zero-length pieces, and avoids subnormal arithmetic far from small cores; the
travel time and the evaluation's stages split the paths across threads once
per call; freed memory is kept for reuse. None of it may change a number.
"""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from models import _compiled_physics as K
from models import _memory
from models.ocean import FrozenField, LambVortexField, SumField, UniformCurrent
from models.vehicle import travel_time
from tests.eval_worlds import AREA


def _fields(rng):
    evolving = LambVortexField.random(rng, AREA, AREA, n_vortices=(6, 6), gamma=0.1, depth_variation=0.2,
                                      evolve=True, seed=4)
    layered = LambVortexField.random(rng, AREA, AREA, n_vortices=(3, 3), depth_variation=0.3, seed=5)
    steady = LambVortexField.random(rng, AREA, AREA, n_vortices=(4, 4))
    return {"evolving": evolving, "layered": layered, "steady": steady,
            "frozen": FrozenField(evolving, 2500.0, 0.9, (0.1, -0.05, 0.0)),
            "sum": SumField((steady, UniformCurrent(0.2, -0.1, 0.0)))}


def _points(rng, n=3000):
    pts = np.column_stack([rng.uniform(-200, 3200, (n, 2)), rng.uniform(0, 100, n)])
    return pts, rng.uniform(0, 12000, n)


@pytest.mark.parametrize("name", ["evolving", "layered", "steady", "frozen", "sum"])
def test_the_field_kernel_does_not_depend_on_the_order_of_the_points(name):
    """Grouping by slot only reorders the work: any permutation of the points
    gives every point's current bit for bit."""
    rng = np.random.default_rng(3)
    field = _fields(rng)[name]
    pts, t = _points(rng)
    prog = K.field_program(field, float(t.max()))
    ref = K.field_velocity(prog, pts, t)
    perm = rng.permutation(len(t))
    got = np.empty_like(ref)
    got[perm] = K.field_velocity(prog, pts[perm], t[perm])
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_allclose(ref, field.velocity(pts, t), rtol=1e-12, atol=1e-13)


def test_skipped_points_get_the_bias_alone_and_the_others_their_current():
    rng = np.random.default_rng(8)
    field = _fields(rng)["frozen"]
    pts, t = _points(rng, 2000)
    prog = K.field_program(field, float(t.max()))
    ds = rng.uniform(1.0, 20.0, len(t))
    ds[rng.random(len(t)) < 0.3] = 0.0
    cols = np.ascontiguousarray(pts.T)
    full = np.empty((3, len(t)))
    K._field_eval(*prog.args, cols, t, np.zeros(1), False, 0, len(t), full)
    part = np.full((3, len(t)), np.nan)
    K._field_eval(*prog.args, cols, t, ds, True, 0, len(t), part)
    live = ds != 0.0
    np.testing.assert_array_equal(part[:, live], full[:, live])
    np.testing.assert_array_equal(part[:, ~live], np.broadcast_to(prog.bias[:, None], (3, (~live).sum())))
    # a row range leaves the rest alone
    rng_out = np.full((3, len(t)), -7.0)
    K._field_eval(*prog.args, cols, t, ds, True, 500, 1500, rng_out)
    np.testing.assert_array_equal(rng_out[:, 500:1500], part[:, 500:1500])
    assert (rng_out[:, :500] == -7.0).all() and (rng_out[:, 1500:] == -7.0).all()


def test_small_cores_far_away_stay_the_definition():
    """Where q = r^2 / l^2 is in the thousands exp(-q / 2) squared would be
    subnormal: the kernel skips that arithmetic and still gives the field."""
    rng = np.random.default_rng(2)
    base = LambVortexField.random(rng, AREA, AREA, n_vortices=(5, 5), gamma=0.3, evolve=True, seed=9)
    field = LambVortexField(base.centres, base.strengths, base.radii * 0.05, gamma=0.3, evolve=True, seed=9)
    assert field.radii.max() < 60.0
    pts, t = _points(rng)
    prog = K.field_program(field, float(t.max()))
    got = K.field_velocity(prog, pts, t)
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got, field.velocity(pts, t), rtol=1e-12, atol=1e-13)


def test_travel_time_split_by_path_ranges_is_the_one_range_answer(monkeypatch):
    """Each thread runs its own paths' fixed-point passes: the answer of one range, bit for bit."""
    from models import _threads

    rng = np.random.default_rng(6)
    field = _fields(rng)["evolving"]
    P = rng.uniform(0, 3000, (9, 40, 3))
    P[..., 2] = rng.uniform(0, 100, (9, 40))
    P[2, 10:15] = P[2, 10]  # zero-length pieces
    t0 = rng.uniform(0, 9000, 9)
    old = _threads.set_threads(1)
    try:
        one = travel_time(P, field, 2.5, t0=t0)
        _threads.set_threads(3)
        monkeypatch.setattr(_threads, "MIN_ITEMS", 1)
        three = travel_time(P, field, 2.5, t0=t0)
    finally:
        _threads.set_threads(old)
    for name in ("time_s", "arrival_s", "piece_time_s", "ground_speed", "piece_length_m", "infeasible_m"):
        np.testing.assert_array_equal(getattr(three, name), getattr(one, name), err_msg=name)


_FAULTS = textwrap.dedent("""
    import resource, sys
    import numpy as np
    if sys.argv[1] == "retain":
        from models._memory import retain_freed_memory
        assert retain_freed_memory()
    def churn():
        for _ in range(40):
            a = [np.ones(40_000) for _ in range(8)]  # 320 kB each, freed at once
            del a
    churn()
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    churn()
    print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
""")


def _faults(mode: str) -> int:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    out = subprocess.run([sys.executable, "-c", _FAULTS, mode], capture_output=True, text=True, env=env,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))), check=True)
    return int(out.stdout.strip())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_memory_is_reused_instead_of_faulted_in_again():
    plain, kept = _faults("plain"), _faults("retain")
    assert plain > 1000  # glibc hands 320-kB blocks back and faults them in again
    assert kept < plain / 10


def test_keeping_memory_respects_the_users_choice(monkeypatch):
    for env in ({"SYNCHRON_KEEP_MEMORY": "0"}, {"MALLOC_TRIM_THRESHOLD_": "131072"}):
        monkeypatch.setattr(_memory, "_state", {"done": False, "applied": False})
        for k, v in env.items():
            monkeypatch.setenv(k, v)
        assert _memory.retain_freed_memory() is False
        for k in env:
            monkeypatch.delenv(k)


# --------------------------------------------------------------- issue 27's firefly speed work: the new kernel paths

import warnings  # noqa: E402

from numba import njit  # noqa: E402


@njit
def _lamb_reference(centres, strengths, radii, gamma, x, y):
    """The Lamb kernel's arithmetic point by point: every vortex's far part in
    order, then the near cores' swirl by expm1 in order (models._compiled_physics)."""
    n, N = centres.shape[0], x.shape[0]
    out = np.zeros((3, N))
    for p in range(N):
        u = 0.0
        v = 0.0
        w = 0.0
        near = np.zeros(n, np.bool_)
        for i in range(n):
            du, dv, dw, nr = K._vortex_far(x[p], y[p], centres[i, 0], centres[i, 1], strengths[i] / K._TWO_PI,
                                           radii[i], gamma)
            u += du
            v += dv
            w += dw
            near[i] = nr
        for i in range(n):
            if near[i]:
                du, dv = K._vortex_near(x[p], y[p], centres[i, 0], centres[i, 1], strengths[i] / K._TWO_PI, radii[i])
                u += du
                v += dv
        out[0, p] = 0.0 + u
        out[1, p] = 0.0 + v
        out[2, p] = 0.0 + w
    return out


@pytest.mark.parametrize("gamma", [0.0, 0.2])
def test_the_steady_lamb_blocks_are_the_point_by_point_arithmetic(gamma):
    """Steady vortices are swept in blocks of points (no slot grouping; with
    gamma 0 w is not touched): every point's current is the per-point
    arithmetic bit for bit, across block borders, with skipped points left to
    the bias."""
    rng = np.random.default_rng(11)
    base = LambVortexField.random(rng, AREA, AREA, n_vortices=(5, 5))
    field = LambVortexField(base.centres, base.strengths, base.radii, gamma=gamma)
    n = 3 * K._FIELD_BLOCK + 17
    pts, t = _points(rng, n)
    pts[:40, :2] = field.centres[0] + rng.normal(0, 5.0, (40, 2))  # inside a core: the expm1 swirl
    ref = _lamb_reference(field.centres, field.strengths, field.radii, gamma, pts[:, 0].copy(), pts[:, 1].copy())
    prog = K.field_program(field, 0.0)
    cols = np.ascontiguousarray(pts.T)
    got = np.empty((3, n))
    K._field_eval(*prog.args, cols, t, np.zeros(1), False, 0, n, got)
    assert got.tobytes() == ref.tobytes()
    ds = np.where(rng.random(n) < 0.2, 0.0, 1.0)
    part = np.full((3, n), np.nan)
    K._field_eval(*prog.args, cols, t, ds, True, 100, n - 3, part)
    live = np.zeros(n, bool)
    live[100:n - 3] = ds[100:n - 3] != 0.0
    assert part[:, live].tobytes() == ref[:, live].tobytes()
    assert (part[:, (ds == 0.0) & (np.arange(n) >= 100) & (np.arange(n) < n - 3)] == 0.0).all()


def test_piece_lengths_and_the_refinement_cap_are_numpys():
    """The compiled piece lengths are numpy's norms bit for bit, their running
    total within m - 1 ulp of numpy's sum, the longest piece NaN where a piece
    is not finite; the cap computed with that total is the cap without it,
    also on a path long enough to reach MAX_REFINED_PIECES."""
    from planners.path import verdict as V

    rng = np.random.default_rng(12)
    P = rng.uniform(0, 100, (7, 30, 3))
    P[3] *= 1e4  # 29 pieces of ~1e5 m: over the cap at 50 m pieces
    seg, total = np.empty((7, 29)), np.empty(7)
    longest = K.piece_lengths(P, seg, total)
    ref = np.linalg.norm(np.diff(P, axis=1), axis=-1)
    assert seg.tobytes() == ref.tobytes()
    assert longest == ref.max()
    np.testing.assert_allclose(total, ref.sum(-1), rtol=30 * np.finfo(float).eps, atol=0)
    with pytest.warns(UserWarning, match="MAX_REFINED_PIECES"):
        got = V.path_piece_lengths(P, 50.0, approx_length=total)
    with pytest.warns(UserWarning, match="MAX_REFINED_PIECES"):
        want = V.path_piece_lengths(P, 50.0)
    assert got.tobytes() == want.tobytes()
    assert got[3] > 50.0 and (np.delete(got, 3) == 50.0).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert (V.path_piece_lengths(P, 1e6, approx_length=total) == 1e6).all()
    P[5, 4, 1] = np.nan
    assert np.isnan(K.piece_lengths(P, seg, total))


def test_the_compiled_refinement_is_the_definition_bit_for_bit():
    """Paths with and without long pieces (the short ones take the flat copy
    loop), -0.0 coordinates, a padded population: the numpy definition's
    points and indices exactly; the bounding box is numpy's."""
    from planners.path.evaluation import refine_polylines
    from planners.path.verdict import path_piece_lengths

    rng = np.random.default_rng(13)
    P = np.cumsum(rng.uniform(-20, 20, (6, 25, 3)), axis=1)
    P[1, 7:9] += [400.0, -300.0, 0.0]  # one long excursion: the whole population is refined
    P[2, :, 2] = -0.0
    P[4, 3:6] = P[4, 3]  # repeated points
    Q_ref, i_ref = refine_polylines(P, 60.0)
    Q, idx = K.refine(P, path_piece_lengths(P, 60.0))
    assert Q.shape == Q_ref.shape and Q.shape[1] > P.shape[1]
    assert Q.tobytes() == Q_ref.tobytes()
    np.testing.assert_array_equal(idx, i_ref)
    lo, hi = np.empty(3), np.empty(3)
    K.bounding_box(Q, lo, hi)
    np.testing.assert_array_equal(lo, Q.reshape(-1, 3).min(0))
    np.testing.assert_array_equal(hi, Q.reshape(-1, 3).max(0))
    Q[3, 5, 1] = np.nan
    K.bounding_box(Q, lo, hi)
    assert np.isnan(lo).all() and np.isnan(hi).all()
