"""Thinning a flown path for a vehicle: few points, within a tolerance, spaced, still valid.

A leg's flown path has up to a few hundred samples; a vehicle's waypoint
behaviour wants few points, and none closer together than its capture radius
(a waypoint behaviour that captures a point within its radius of the previous
one loops or skips). :func:`thin_path`:

1. keeps the fewest samples such that every dropped sample lies within
   ``tolerance_m`` (3-D distance, m) of the kept polyline
   (Ramer-Douglas-Peucker, :func:`rdp_mask`; the ends are always kept);
2. with ``min_spacing_m``, drops kept samples that lie closer than that
   (horizontally) to the previous kept one, or to the leg's end
   (:func:`space_mask`);
3. judges the thinned polyline with the shared path evaluation
   (:func:`planners.path.evaluation.path_result` on the leg's
   :class:`~planners.base.PathProblem`: land and obstacle clearance, yaw rate,
   pitch, depth and sea floor, the search box, the current). It passes when
   its violation is no larger than the flown path's own (so a valid flown
   path stays valid; an invalid one never gets worse);
4. where it fails, puts samples back: each stretch between two kept samples
   is tried alone (the flown path with only that stretch straightened, all
   stretches in one batched evaluation); a stretch that alone raises the
   violation gets back its dropped sample farthest from the chord among those
   at least ``min_spacing_m`` from both of its ends (when no single stretch
   is to blame, every stretch does). Repeat until it passes, or until no
   sample can be put back without breaking the spacing: the verdict then says
   "worse than flown" (with ``min_spacing_m = 0`` every sample can come back,
   and the flown path itself passes).

:func:`scenario_problems` builds the leg problems the way LOP-P does in the
mission (:meth:`mission.lopp.LOPP.problem`: search box around the path,
LOP-P's clearances and turn margin) in the world the mission was flown in:
the true current and the true obstacles of :class:`mission.world.World` at
the record's seed (moving ones where they were when the vehicle passed), the
map and the sea floor. (The planners' prior belief would put a moving
obstacle hours of forecast drift away from where it was, on the flown path.)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models import linalg

__all__ = ["rdp_mask", "space_mask", "simplify", "max_deviation", "thin_path", "Thinned", "scenario_problems"]


def rdp_mask(points, tolerance_m: float) -> np.ndarray:
    """Ramer-Douglas-Peucker on a polyline (K, 3) m: a bool mask of the kept
    samples, the ends and the fewest others such that every dropped sample
    lies within ``tolerance_m`` (3-D) of the kept polyline. ``tolerance_m <=
    0`` keeps everything."""
    pts = np.asarray(points, float)
    keep = np.zeros(len(pts), bool)
    if tolerance_m <= 0 or len(pts) < 3:
        keep[:] = True
        return keep
    keep[[0, -1]] = True
    stack = [(0, len(pts) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        d = _chord_distance(pts[a:b + 1])
        k = int(np.argmax(d))
        if d[k] > tolerance_m:
            mid = a + 1 + k
            keep[mid] = True
            stack += [(a, mid), (mid, b)]
    return keep


def simplify(points, tolerance_m: float) -> np.ndarray:
    """The samples :func:`rdp_mask` keeps."""
    pts = np.asarray(points, float)
    return pts[rdp_mask(pts, tolerance_m)]


def _hdist(a, b) -> float:
    return float(np.hypot(a[0] - b[0], a[1] - b[1]))


def space_mask(points, keep, min_spacing_m: float) -> np.ndarray:
    """``keep`` (a bool mask over ``points`` (K, 3)) without the kept samples
    that lie closer than ``min_spacing_m`` (horizontal distance, m) to the
    previous kept one; the ends stay, and kept samples too close to the last
    one give way to it. Only a polyline shorter than the spacing keeps two
    points closer than it (its ends)."""
    pts = np.asarray(points, float)
    idx = np.flatnonzero(keep)
    out = np.zeros(len(pts), bool)
    if len(idx) == 0:
        return out
    kept = [int(idx[0])]
    for i in idx[1:-1]:
        if _hdist(pts[i], pts[kept[-1]]) >= min_spacing_m:
            kept.append(int(i))
    last = int(idx[-1])
    while len(kept) > 1 and _hdist(pts[last], pts[kept[-1]]) < min_spacing_m:
        kept.pop()
    out[kept + [last]] = True
    return out


def _chord_distance(run: np.ndarray) -> np.ndarray:
    """Distances (m) of the interior samples of ``run`` (n, 3) from the
    segment joining its ends."""
    a, b = run[0], run[-1]
    seg = b - a
    rel = run[1:-1] - a
    L2 = float(linalg.dot(seg, seg))
    if L2 > 0:
        s = np.clip(linalg.dot(rel, seg) / L2, 0.0, 1.0)
        return np.linalg.norm(rel - s[:, None] * seg, axis=1)
    return np.linalg.norm(rel, axis=1)


def max_deviation(points, keep) -> float:
    """Largest distance (m) of a sample from the polyline of the kept ones."""
    pts = np.asarray(points, float)
    idx = np.flatnonzero(keep)
    worst = 0.0
    for a, b in zip(idx[:-1], idx[1:]):
        if b - a > 1:
            worst = max(worst, float(_chord_distance(pts[a:b + 1]).max()))
    return worst


def _straightened(S: np.ndarray, segments) -> np.ndarray:
    """(len(segments), K, 3): the path ``S`` with one stretch (a, b) each
    replaced by the chord, its samples moved onto the chord at their arc-length
    fractions (same polyline as the thinned stretch, same sample count)."""
    out = np.repeat(S[None], len(segments), axis=0)
    for c, (a, b) in enumerate(segments):
        arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(S[a:b + 1], axis=0), axis=1))]
        f = arc[1:-1] / max(arc[-1], 1e-12)
        out[c, a + 1:b] = S[a] + f[:, None] * (S[b] - S[a])
    return out


@dataclass
class Thinned:
    """A thinned leg: ``points`` (k, 3) m; ``kept`` mask over the samples;
    ``added_back`` samples the verdict put back; ``verdict`` "valid", "no
    worse than flown", "worse than flown" (the spacing left no sample to put
    back) or "not checked"; violations of the flown and the thinned path
    (None unchecked); ``max_deviation_m``; ``min_spacing_m`` (the spacing asked for)."""

    points: np.ndarray
    kept: np.ndarray
    added_back: int
    verdict: str
    flown_violation: float | None
    violation: float | None
    max_deviation_m: float
    min_spacing_m: float = 0.0


def _put_back(S: np.ndarray, keep: np.ndarray, segments, min_spacing_m: float) -> int:
    """Put back, in each stretch (a, b), its sample farthest from the chord
    among those at least ``min_spacing_m`` (horizontally) from both ends;
    returns how many were put back."""
    added = 0
    for a, b in segments:
        inner = np.arange(a + 1, b)
        ok = [i for i in inner if _hdist(S[i], S[a]) >= min_spacing_m and _hdist(S[i], S[b]) >= min_spacing_m]
        if not ok:
            continue
        d = _chord_distance(S[a:b + 1])[np.asarray(ok) - a - 1]
        keep[ok[int(np.argmax(d))]] = True
        added += 1
    return added


def thin_path(samples, tolerance_m: float, problem=None, *, min_spacing_m: float = 0.0,
              tol: float = 1e-9) -> Thinned:
    """Thin a leg's samples (K, 3) m to within ``tolerance_m`` with kept points
    at least ``min_spacing_m`` (m, horizontal) apart; with a ``problem`` (the
    leg's PathProblem), also keep the path verdict (see the module
    docstring). ``tol``: violation slack (the evaluation's validity tolerance)."""
    from planners.path.evaluation import evaluate_paths, path_result

    S = np.asarray(samples, float)
    keep = space_mask(S, rdp_mask(S, tolerance_m), min_spacing_m) if len(S) else np.zeros(0, bool)
    if problem is None or len(S) < 3:
        return Thinned(S[keep], keep, 0, "not checked", None, None, max_deviation(S, keep), min_spacing_m)
    flown = float(path_result(problem, S).violation)
    limit = flown + tol
    added = 0
    v = float(path_result(problem, S[keep]).violation)
    while v > limit:
        idx = np.flatnonzero(keep)
        segments = [(a, b) for a, b in zip(idx[:-1], idx[1:]) if b - a > 1]
        if not segments:  # every sample is back: the flown path itself
            break
        tried = evaluate_paths(problem, _straightened(S, segments)).violation
        bad = [s for s, vs in zip(segments, tried) if vs > limit]
        n = _put_back(S, keep, bad, min_spacing_m) if bad else 0
        if n == 0:
            n = _put_back(S, keep, segments, min_spacing_m)
        if n == 0:  # the spacing leaves nothing to put back
            break
        added += n
        v = float(path_result(problem, S[keep]).violation)
    verdict = "valid" if v <= tol else "no worse than flown" if v <= limit else "worse than flown"
    return Thinned(S[keep], keep, added, verdict, flown, v, max_deviation(S, keep), min_spacing_m)


def scenario_problems(scenario):
    """``problem(samples (K, 3) m, t0 s) -> PathProblem`` for a leg flown
    along ``samples`` from time ``t0``, built as LOP-P builds it in the mission
    (search box around the path, LOP-P's clearances and turn margin) in the
    world the mission was flown in: the scenario's true current and the true
    obstacles of its :class:`mission.world.World` (at the scenario's seed),
    its map and sea floor."""
    from mission.lopp import LOPP, Belief
    from mission.world import World

    lopp = LOPP("straight", rescue="")
    world = World(scenario, scenario.seed, k_sigma=lopp.k_sigma)
    belief = Belief(world.truth_current, world.truth_obstacles, world.terrain, world.bathymetry)
    vehicle = scenario.vehicle()
    bounds = scenario.bounds

    def problem(samples, t0: float):
        S = np.asarray(samples, float)
        return lopp.problem(S[0], S[-1], float(t0), belief, vehicle, bounds, route=S)

    return problem
