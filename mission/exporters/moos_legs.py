"""The geometry a MOOS-IvP helm needs per leg: points, hand-over point, depth along the leg.

pHelmIvP steers in 2-D (``BHV_Waypoint``) and holds depth separately
(``BHV_ConstantDepth``); the planned depth changes along a leg. The export
carries it as *depth bands* on the leg's progress: the waypoint behaviour
posts its distance still to go along its points every helm tick (the
``$[ALL_DIST_TOGO]`` macro, :data:`mission.exporters.moos`), and one depth
behaviour per band holds the planned depth while the distance to go lies in
the band. :func:`moos_legs` builds, per route leg,

- the points in MOOS's local frame (:func:`mission.exporters.moos.moos_local`);
- the corners between legs that the vehicle cannot turn replaced by a
  manoeuvre of arcs of :data:`TURN_MARGIN` times the vehicle's turning
  radius (:mod:`mission.exporters.moos_turns`), which passes within the
  capture radius of the waypoint. synchron plans each leg from the heading
  the vehicle arrived with, so its junctions turn within the vehicle's limit
  and need none; a leg that began at rest (no room to turn at its waypoint,
  the record's ``started_at_rest``) or a record from before synchron did so
  may meet the leg before it at a sharp corner;
- the hand-over point: the next leg's first point (the last leg: a point
  beyond its end, on its last heading). A leg's waypoint behaviour flies on
  to it after its last point, so that the helm has a course decision on the
  tick its leg ends, and hands over to the next behaviour on the next tick;
- the depth bands: the distance to go of every planned sample (mapped onto
  the exported polyline between anchors, the kept points and the waypoint,
  so that a sample between two of them maps between them), the planned depth
  looked ``depth_lead_m`` ahead (the depth loop's lag), cut into bands over
  which it changes by less than ``depth_step_m``; each band commands the
  middle of its range.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.exporters.common import ExportOptions, Mission, Route, geo
from mission.exporters.moos_frame import moos_local

__all__ = ["DepthBand", "MoosLeg", "moos_legs", "depth_bands", "distance_to_go", "to_moos_xy", "turn_radius_m",
           "TURN_MARGIN"]

#: how far beyond the last point the last leg's hand-over point lies, in capture radii
_END_REACH = 3.0
#: resolution of the band search along the leg (m)
_GRID_M = 0.5
#: corner manoeuvres are drawn with the vehicle's turning radius times this (room for the helm's lag)
TURN_MARGIN = 1.05


@dataclass(frozen=True)
class DepthBand:
    """Hold ``depth`` (m) while the distance to go is in (``lo``, ``hi``] (m;
    None: unbounded on that side)."""

    lo: float | None
    hi: float | None
    depth: float


@dataclass
class MoosLeg:
    """One leg for the helm (MOOS local metres): ``points`` (n, 2),
    ``handover`` (2,), ``bands`` (first band: at the leg's start), the
    planned depth at the leg's end ``end_depth`` (m) and its through-water
    ``speed`` (m/s: the planners' where they chose it, issue 28, else the
    vehicle's)."""

    number: int
    label: str
    points: np.ndarray
    handover: np.ndarray
    bands: list
    end_depth: float
    speed: float


def to_moos_xy(m: Mission, pts) -> np.ndarray:
    """MOOS local (x, y) m, (K, 2), of synchron local points (K, 3) m."""
    lat, lon, _ = geo(m.frame, pts)
    x, y = moos_local(m.frame, lat, lon)
    return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])


def _vertex_indices(profile: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """For each vertex of ``polyline`` (its points are profile samples, in
    order), the index of that sample in ``profile`` (searching forward)."""
    out = np.zeros(len(polyline), int)
    k = 0
    for j, p in enumerate(polyline):
        d = np.linalg.norm(profile[k:] - p, axis=1)
        k += int(np.argmin(d))
        out[j] = k
    return out


def distance_to_go(profile, xy, anchors) -> np.ndarray:
    """Distance to go (m, along the polyline ``xy`` (n, 2), MOOS local) at
    every sample of ``profile`` (L, 3), synchron local. ``anchors``:
    [(polyline vertex, profile sample)] pairs in order, the first and last
    vertex among them; between two anchors the profile samples map onto the
    polyline at their fraction of the profile's horizontal arc length there."""
    P = np.asarray(profile, float)
    s_p = np.r_[0.0, np.cumsum(np.hypot(*np.diff(P[:, :2], axis=0).T))]
    s_e = np.r_[0.0, np.cumsum(np.hypot(*np.diff(np.asarray(xy, float), axis=0).T))]
    total = s_e[-1]
    togo = np.full(len(P), total)
    for (va, pa), (vb, pb) in zip(anchors[:-1], anchors[1:]):
        span = s_p[pb] - s_p[pa]
        f = (s_p[pa:pb + 1] - s_p[pa]) / span if span > 0 else np.ones(pb - pa + 1)
        togo[pa:pb + 1] = total - (s_e[va] + f * (s_e[vb] - s_e[va]))
    va, pa = anchors[-1]
    togo[pa:] = total - s_e[va]
    return togo


def depth_bands(togo, depth, step_m: float, lead_m: float) -> list:
    """Bands (see :class:`DepthBand`, first at the largest distance to go)
    over which the planned depth, looked ``lead_m`` ahead, changes by less
    than ``step_m``; each holds the middle of its range (m)."""
    t = np.asarray(togo, float)
    z = np.asarray(depth, float)
    order = np.argsort(t, kind="stable")
    t, z = t[order], z[order]
    grid = np.arange(t[-1], -0.5 * _GRID_M, -_GRID_M)
    ahead = np.interp(grid - lead_m, t, z)
    bands = []
    start = 0
    for k in range(1, len(grid) + 1):
        if k < len(grid) and abs(ahead[k] - ahead[start]) < step_m:
            continue
        run = ahead[start:k]
        hi = None if start == 0 else float(grid[start])
        lo = None if k == len(grid) else float(grid[k])
        bands.append(DepthBand(lo, hi, float(0.5 * (run.min() + run.max()))))
        start = k
    return bands


@dataclass
class _Polyline:
    """A leg's polyline in MOOS local metres (vertex 0: the leg's start) and
    its anchors [(vertex, profile sample)]."""

    xy: np.ndarray
    anchors: list


def _polylines(m: Mission, route: Route) -> tuple[list, list]:
    profiles, lines = [], []
    for leg in route.legs:
        profile = leg.profile if leg.profile is not None else np.vstack([leg.points[:1], leg.points])
        local = np.vstack([profile[:1], leg.points])
        profiles.append(profile)
        lines.append(_Polyline(to_moos_xy(m, local), list(enumerate(_vertex_indices(profile, local).tolist()))))
    return profiles, lines


def _spaced(points: np.ndarray, spacing: float) -> list[int]:
    """Indices of ``points`` kept from the first on, each at least ``spacing`` from the previous kept one."""
    kept = [0]
    for i in range(1, len(points)):
        if np.hypot(*(points[i] - points[kept[-1]])) >= spacing:
            kept.append(i)
    return kept


def _round_corner(a: _Polyline, b: _Polyline, last_sample: int, radius_m: float, spacing: float) -> bool:
    """Replace the corner where leg ``a`` ends and leg ``b`` begins by a
    manoeuvre (:func:`mission.exporters.moos_turns.corner_turn`), in place;
    ``last_sample``: the index of ``a``'s profile end. False when none is needed or fits."""
    from mission.exporters.moos_turns import corner_turn

    if len(a.xy) < 2 or len(b.xy) < 2:
        return False
    V = a.xy[-1]
    d_in, d_out = V - a.xy[-2], b.xy[1] - V
    l_in, l_out = float(np.hypot(*d_in)), float(np.hypot(*d_out))
    if l_in < 1e-6 or l_out < 1e-6:
        return False
    found = corner_turn(d_in / l_in, d_out / l_out, radius_m, spacing, l_in - spacing, l_out - spacing)
    if found is None:
        return False
    P, ic, _ = found
    P = P + V
    pre = P[:ic + 1][::-1]
    pre = pre[_spaced(pre, spacing)][::-1]            # ends at the point closest to the corner
    post = P[ic:]
    post = post[_spaced(post, spacing)]               # begins there
    if np.hypot(*(post[-1] - b.xy[1])) < spacing:
        post = post[:-1]
    n_old = len(a.xy)
    a.xy = np.vstack([a.xy[:-1], pre])
    a.anchors = [(v, p) for v, p in a.anchors if v < n_old - 1] + [(len(a.xy) - 1, last_sample)]
    shift = len(post) - 1
    b.xy = np.vstack([post, b.xy[1:]])
    b.anchors = [(0, 0)] + [(v + shift, p) for v, p in b.anchors if v > 0]
    return True


def turn_radius_m(m: Mission) -> float:
    """The radius (m) the corner manoeuvres are drawn with: the vehicle's
    turning radius (speed over its yaw-rate limit) with :data:`TURN_MARGIN`,
    at the fastest speed a leg flies (the vehicle's, or a planner's faster one)."""
    yaw = float(m.vehicle.get("max_yaw_rate_deg_s", 10.0))
    return TURN_MARGIN * max([float(m.speed)] + [v for v in m.leg_speeds if v is not None]) / np.radians(yaw)


def moos_legs(m: Mission, route: Route, options: ExportOptions) -> list[MoosLeg]:
    """The helm's legs of ``route`` (see the module docstring)."""
    profiles, lines = _polylines(m, route)
    spacing = options.spacing_m
    radius = turn_radius_m(m)
    for k in range(1, len(lines) - 1):  # not after the lead-in: the vehicle starts heading along leg 2
        _round_corner(lines[k], lines[k + 1], len(profiles[k]) - 1, radius, spacing)
    legs = []
    for k, (profile, line) in enumerate(zip(profiles, lines)):
        xy = line.xy
        if k + 1 < len(lines):
            handover = lines[k + 1].xy[1] if len(lines[k + 1].xy) > 1 else lines[k + 1].xy[0]
        else:
            handover = xy[-1] + _END_REACH * options.capture_radius_m * _last_heading(xy)
        togo = distance_to_go(profile, xy, line.anchors) + float(np.hypot(*(handover - xy[-1])))
        bands = depth_bands(togo, profile[:, 2], options.depth_step_m, options.depth_lead_m)
        speed = route.legs[k].speed_m_s
        legs.append(MoosLeg(k + 1, route.legs[k].label, xy[1:], handover, bands, float(profile[-1, 2]),
                            float(m.speed) if speed is None else float(speed)))
    return legs


def _last_heading(xy: np.ndarray) -> np.ndarray:
    """Unit vector of the last piece with length (x east when there is none)."""
    d = np.diff(xy, axis=0)
    n = np.hypot(d[:, 0], d[:, 1])
    ok = np.flatnonzero(n > 1e-6)
    return d[ok[-1]] / n[ok[-1]] if len(ok) else np.array([1.0, 0.0])
