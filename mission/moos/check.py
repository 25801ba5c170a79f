"""Judging a MOOS-IvP flight of an export against the record's plan.

:func:`check_flight` reads the flown track from a pLogger log
(:mod:`mission.moos.alog`: NAV_X, NAV_Y, NAV_DEPTH, NAV_PITCH,
SYNCHRON_LEG, SYNCHRON_DONE, DEPLOY, IVPHELM_ALLSTOP, BHV_ERROR) and the
plan from the record (each leg's flown samples, the lead-in to the first
leg's start being leg 1 as in the export), and measures, from the helm's
first decision after ``DEPLOY`` to ``SYNCHRON_DONE``:

- the legs begun (``SYNCHRON_LEG``) and whether ``SYNCHRON_DONE`` came;
- the all-stops (``IVPHELM_ALLSTOP`` other than ``clear``) and ``BHV_ERROR``
  messages after deploy (to the end of the log);
- the cross-track distance (m): horizontal distance of each NAV fix to the
  planned path around the leg the helm was flying (that leg and the two
  beside it, so that a turn from one leg onto the next is measured against
  both; MOOS local frame);
- the depth error (m): NAV_DEPTH less the planned depth at the point of
  the leg's own path nearest the fix;
- the largest |pitch| (deg) against the vehicle's limit, and the flown
  length against the planned one.

:data:`GOALS` are issue 29's bounds; :meth:`FlightCheck.failures` names the
ones a flight misses.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from mission.moos.alog import Alog

__all__ = ["FlightCheck", "check_flight", "GOALS", "planned_legs", "match_track"]

#: the bounds a flight must keep (m, m, m, m; pitch: the vehicle's limit)
GOALS = {"cross_track_max_m": 10.0, "cross_track_median_m": 1.0, "depth_median_m": 2.0, "depth_p95_m": 5.0}


@dataclass
class FlightCheck:
    """What :func:`check_flight` measured (metres, degrees, simulated seconds)."""

    legs: int
    legs_begun: int
    done: bool
    allstops: list = field(default_factory=list)
    bhv_errors: int = 0
    fixes: int = 0
    cross_track_median_m: float = math.nan
    cross_track_p95_m: float = math.nan
    cross_track_max_m: float = math.nan
    depth_median_m: float = math.nan
    depth_p95_m: float = math.nan
    depth_max_m: float = math.nan
    pitch_max_deg: float = math.nan
    pitch_limit_deg: float = math.nan
    flown_length_m: float = math.nan
    planned_length_m: float = math.nan
    duration_s: float = math.nan

    def failures(self, goals=GOALS) -> list[str]:
        """The goals this flight misses, one line each (empty: all kept)."""
        out = []
        if self.legs_begun < self.legs or not self.done:
            out.append(f"legs: {self.legs_begun} of {self.legs} begun, SYNCHRON_DONE {self.done}")
        if self.allstops:
            out.append(f"{len(self.allstops)} all-stops after deploy, first {self.allstops[0]}")
        for key, bound in goals.items():
            value = getattr(self, key)
            if not value <= bound:
                out.append(f"{key} {value:.2f} > {bound:g}")
        if not self.pitch_max_deg <= self.pitch_limit_deg:
            out.append(f"pitch {self.pitch_max_deg:.1f} deg > the vehicle's {self.pitch_limit_deg:g} deg")
        return out

    def summary(self) -> str:
        return (f"legs {self.legs_begun}/{self.legs}, SYNCHRON_DONE {self.done}, {len(self.allstops)} all-stops and "
                f"{self.bhv_errors} BHV_ERROR after deploy; cross-track median {self.cross_track_median_m:.2f} m, "
                f"95% {self.cross_track_p95_m:.2f} m, max {self.cross_track_max_m:.2f} m; depth error median "
                f"{self.depth_median_m:.2f} m, 95% {self.depth_p95_m:.2f} m, max {self.depth_max_m:.2f} m; pitch max "
                f"{self.pitch_max_deg:.1f} deg (limit {self.pitch_limit_deg:g}); flown {self.flown_length_m:.0f} m of "
                f"{self.planned_length_m:.0f} m planned in {self.duration_s:.0f} s")

    def as_dict(self) -> dict:
        return asdict(self)


def planned_legs(record: dict) -> list[np.ndarray]:
    """The plan per exported leg, MOOS local (x, y, depth) m: leg 1 the
    first leg's start point, then each flown leg's samples."""
    from mission.exporters.common import mission_from_record
    from mission.exporters.moos_legs import to_moos_xy
    from mission.exporters.route import build_route

    m = mission_from_record(record)
    route = build_route(m, tolerance_m=0.0)
    return [np.column_stack([to_moos_xy(m, leg.profile), leg.profile[:, 2]]) for leg in route.legs]


def _nearest_on(path: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal distance of points q (n, 2) to polyline ``path`` (K, 3), and
    the path's depth at the nearest point (linear along the nearest piece)."""
    if len(path) == 1:
        return np.hypot(*(q - path[0, :2]).T), np.full(len(q), path[0, 2])
    a, b = path[:-1, :2], path[1:, :2]
    ab = b - a
    L2 = np.maximum((ab ** 2).sum(1), 1e-12)
    t = np.clip(((q[:, None, :] - a[None]) * ab[None]).sum(-1) / L2[None], 0.0, 1.0)  # (n, K-1)
    foot = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(q[:, None, :] - foot, axis=-1)
    k = np.argmin(d, axis=1)
    rows = np.arange(len(q))
    z = path[k, 2] + t[rows, k] * (path[k + 1, 2] - path[k, 2])
    return d[rows, k], z


def match_track(plan: list, leg_of_fix: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cross-track distance (m) of every fix ``xy`` (n, 2) to the plan around
    its leg (``leg_of_fix`` (n,), 1-based: that leg and its neighbours), and
    the planned depth (m) at the nearest point of its own leg (legs that
    double back pass the same place at other depths)."""
    dist = np.full(len(xy), np.inf)
    zplan = np.full(len(xy), np.nan)
    for k in np.unique(leg_of_fix):
        sel = np.flatnonzero(leg_of_fix == k)
        for j in (k, k - 1, k + 1):
            if not 1 <= j <= len(plan):
                continue
            for chunk in np.array_split(sel, max(1, len(sel) // 2000)):
                d, z = _nearest_on(plan[j - 1], xy[chunk])
                dist[chunk] = np.minimum(dist[chunk], d)
                if j == k:
                    zplan[chunk] = z
    return np.where(np.isfinite(dist), dist, np.nan), zplan


def _window(alog: Alog) -> tuple[float, float | None]:
    """(the helm's first ``clear`` after DEPLOY, SYNCHRON_DONE) times, s."""
    deploy = alog.first_time("DEPLOY", "true")
    if deploy is None:
        raise ValueError("the log has no DEPLOY = true")
    start = next((t for t, v in alog.strings("IVPHELM_ALLSTOP") if t >= deploy and v.lower() == "clear"), deploy)
    return start, alog.first_time("SYNCHRON_DONE", "true")


def _fixes(alog: Alog, t0: float, t1: float) -> tuple[np.ndarray, ...]:
    tx, x = alog.series("NAV_X")
    ty, y = alog.series("NAV_Y")
    tz, z = alog.series("NAV_DEPTH")
    sel = (tx >= t0) & (tx <= t1)
    t = tx[sel]
    return t, x[sel], np.interp(t, ty, y), np.interp(t, tz, z)


def check_flight(record: dict, alog: Alog) -> FlightCheck:
    """Measure the flight in ``alog`` against ``record``'s plan (see the module docstring)."""
    plan = planned_legs(record)
    start, done_t = _window(alog)
    end = done_t if done_t is not None else max((e[-1][0] for e in alog.entries.values() if e), default=start)
    tl, legs = alog.series("SYNCHRON_LEG")
    chk = FlightCheck(legs=len(plan), legs_begun=int(legs.max()) if len(legs) else 0, done=done_t is not None)
    chk.allstops = [(round(t, 2), v) for t, v in alog.strings("IVPHELM_ALLSTOP") if t > start and v.lower() != "clear"]
    chk.bhv_errors = sum(1 for t, _ in alog.strings("BHV_ERROR") if t > start)
    t, x, y, z = _fixes(alog, start, end)
    chk.fixes = len(t)
    chk.duration_s = float(end - start)
    chk.planned_length_m = float(sum(np.hypot(*np.diff(p[:, :2], axis=0).T).sum() for p in plan))
    pitch_limit = float((record.get("vehicle") or {}).get("max_pitch_deg", math.nan))
    chk.pitch_limit_deg = pitch_limit
    if len(t) == 0:
        return chk
    leg_of_fix = legs[np.clip(np.searchsorted(tl, t, side="right") - 1, 0, None)].astype(int) if len(legs) \
        else np.ones(len(t), int)
    dist, zplan = match_track(plan, leg_of_fix, np.column_stack([x, y]))
    dz = np.abs(z - zplan)
    chk.cross_track_median_m, chk.cross_track_p95_m, chk.cross_track_max_m = _stats(dist)
    chk.depth_median_m, chk.depth_p95_m, chk.depth_max_m = _stats(dz)
    tp, p = alog.series("NAV_PITCH")
    p = p[(tp >= start) & (tp <= end)]
    chk.pitch_max_deg = float(np.degrees(np.abs(p).max())) if len(p) else math.nan
    chk.flown_length_m = float(np.hypot(np.diff(x), np.diff(y)).sum())
    return chk


def _stats(v: np.ndarray) -> tuple[float, float, float]:
    v = v[np.isfinite(v)]
    if not len(v):
        return math.nan, math.nan, math.nan
    return float(np.median(v)), float(np.percentile(v, 95)), float(v.max())
