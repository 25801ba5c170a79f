"""What every export format reads from a mission record, and the route it carries.

:func:`mission_from_record` reads the keys the exports need (leniently: extra
keys are ignored, missing ones raise :class:`ExportError` naming them) into a
:class:`Mission` in local metres with 0-based indices. :class:`Route` is what
a vehicle format writes: one leg per flown leg, each the points to follow
(the thinned flown path, :mod:`mission.exporters.thinning`, or just the next
waypoint with ``--waypoints-only``).
"""
from __future__ import annotations

from models.errors import InputError

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ExportError", "Mission", "Route", "RouteLeg", "ExportOptions", "mission_from_record", "geo",
           "lonlat_alt", "join_polylines", "lon180"]


class ExportError(InputError):
    """The record cannot be exported (missing or malformed keys)."""


@dataclass(frozen=True)
class ExportOptions:
    """How a route is written.

    waypoints_only : carry only the visited waypoints (straight lines between
        them), not the flown path.
    tolerance_m : thinning tolerance, m (3-D): every sample of the flown path
        lies within it of the exported polyline (0 keeps every sample).
    capture_radius_m, slip_radius_m, lead_m : MOOS ``BHV_Waypoint`` radii and
        track-line lead, m. accept_radius_m : QGC acceptance radius, m.
    min_spacing_m : no two exported points of a leg closer than this
        (horizontally, m; None: ``capture_radius_m``, so that a waypoint
        behaviour never starts inside the next point's capture radius).
    depth_step_m, depth_lead_m : MOOS: the planned depth along a leg is
        commanded in steps of at most ``depth_step_m`` (m) as the leg
        progresses, looked ``depth_lead_m`` (m) ahead along the leg.
    moos_time_warp, moos_port : the ``moos-mission`` format's ``MOOSTimeWarp``
        and MOOSDB port.
    """

    waypoints_only: bool = False
    tolerance_m: float = 2.0
    capture_radius_m: float = 5.0
    slip_radius_m: float = 15.0
    lead_m: float = 8.0
    accept_radius_m: float = 2.0
    min_spacing_m: float | None = None
    depth_step_m: float = 2.0
    depth_lead_m: float = 10.0
    moos_time_warp: float = 20.0
    moos_port: int = 9000

    @property
    def spacing_m(self) -> float:
        """The spacing of exported points (m): ``min_spacing_m`` or the capture radius."""
        return float(self.capture_radius_m if self.min_spacing_m is None else self.min_spacing_m)


@dataclass
class Mission:
    """What the exports need from a record (local metres, 0-based indices).

    frame : :class:`models.geo.LocalFrame`.
    speed : vehicle water speed, m/s (None when the record has none).
    waypoints : (N, 3) m, x east, y north, z depth positive down.
    names : N waypoint names.
    sequence : visited (or planned) waypoint indices, in order.
    tasks : [(i, j, weight)] with 0-based i < j.
    legs : [(i, j, path (K, 3) m, times (K,) s)] flown legs in order (empty
        paths allowed; times may be empty).
    scenario, seed : the record's scenario source and seed (to rebuild the
        world the path verdict needs).
    surveys : legs[k] index -> the record's survey dict of a leg that flew a
        survey pattern (area, pattern, weight, flown_share, ...).
    survey_nodes : how many of the waypoints (the last ones) are the survey
        patterns' entries and exits, appended after the scenario's own.
    vehicle : the record's vehicle entries that are numbers (``speed`` m/s,
        ``max_yaw_rate_deg_s``, ``max_pitch_deg``) or number pairs
        (``depth_range`` m), as floats.
    """

    frame: object
    speed: float | None
    waypoints: np.ndarray
    names: list
    sequence: list
    tasks: list
    legs: list
    scenario: str = ""
    seed: int | None = None
    surveys: dict = field(default_factory=dict)
    survey_nodes: int = 0
    vehicle: dict = field(default_factory=dict)

    @property
    def flown_edges(self) -> set:
        s = self.sequence
        return {tuple(sorted((a, b))) for a, b in zip(s[:-1], s[1:])}

    @property
    def has_paths(self) -> bool:
        return any(len(p) >= 2 for _, _, p, _ in self.legs)


@dataclass
class RouteLeg:
    """One leg of an exported route: ``points`` (K, 3) m to follow in order
    (the leg's start is the previous leg's last point); ``survey``: the
    record's survey dict when the leg flies a survey pattern, else None;
    ``profile`` (L, 3) m: the path planned along the leg from its start (the
    flown samples; the straight line between waypoints with
    ``waypoints_only``; the start point alone for the lead-in to the first
    leg), which the points thin."""

    label: str
    points: np.ndarray
    survey: dict | None = None
    profile: np.ndarray | None = None


@dataclass
class Route:
    """The route a vehicle format writes, and how it was thinned.

    legs : the first goes to the route's first point; then one per flown leg.
    dense : the legs carry the flown path (False: only the waypoints).
    tolerance_m : the thinning tolerance, m.
    min_spacing_m : the smallest horizontal distance between a leg's points, m.
    samples, points : flown samples in, exported points out (dense only).
    added_back : points the path verdict put back after thinning.
    max_deviation_m : largest distance of a flown sample from the exported polyline, m.
    verdict : per leg, "valid" | "no worse than flown" | "not checked".
    """

    legs: list
    dense: bool
    tolerance_m: float = 0.0
    min_spacing_m: float = 0.0
    samples: int = 0
    points: int = 0
    added_back: int = 0
    max_deviation_m: float = 0.0
    verdict: list = field(default_factory=list)

    def all_points(self) -> np.ndarray:
        return np.vstack([leg.points for leg in self.legs])

    def survey_legs(self) -> list[tuple[RouteLeg, np.ndarray]]:
        """Each leg that flies a survey pattern, with its points from the leg's start (K + 1, 3) m."""
        return [(leg, np.vstack([prev.points[-1:], leg.points]))
                for prev, leg in zip(self.legs[:-1], self.legs[1:]) if leg.survey is not None]

    def describe(self) -> str:
        if not self.dense:
            surveys = sum(leg.survey is not None for leg in self.legs)
            return f"{len(self.legs) - 1} legs through the waypoints only" + (
                f" ({surveys} survey legs along their patterns)" if surveys else "")
        checked = sum(v != "not checked" for v in self.verdict)
        worse = sum(v == "worse than flown" for v in self.verdict)
        return (f"flown path thinned from {self.samples} samples to {self.points} points (tolerance "
                f"{self.tolerance_m:g} m, spacing {self.min_spacing_m:g} m, largest deviation "
                f"{self.max_deviation_m:.2f} m; {self.added_back} points put back by the path verdict; "
                f"{checked}/{len(self.verdict)} legs checked" + (f", {worse} worse than flown" if worse else "") + ")")


def lon180(lon: float) -> float:
    """A longitude in -180..180 degrees (unchanged when it already is: MOOS-IvP's
    geodesy and RFC 7946 take longitudes in that range only)."""
    lon = float(lon)
    return lon if -180.0 <= lon <= 180.0 else (lon + 180.0) % 360.0 - 180.0


def geo(frame, pts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lat, lon, depth) arrays of local points (K, 3) m; lon in -180..180."""
    pts = np.asarray(pts, float).reshape(-1, 3)
    lat, lon = frame.to_geo(pts[:, 0], pts[:, 1])
    lon = np.atleast_1d(np.asarray(lon, float))
    lon = np.where((lon >= -180.0) & (lon <= 180.0), lon, (lon + 180.0) % 360.0 - 180.0)
    return np.atleast_1d(lat), lon, pts[:, 2]


def lonlat_alt(la, lo, d) -> list:
    """An RFC 7946 position ``[lon, lat, altitude]`` with altitude = -depth
    (m, negative below sea level); ~1 mm precision."""
    return [round(float(lo), 9), round(float(la), 9), round(-float(d), 3)]


def join_polylines(parts) -> np.ndarray:
    """Concatenate polylines, dropping a point that repeats the previous one."""
    pts = np.vstack(parts)
    keep = np.ones(len(pts), bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6
    return pts[keep]


def _number(v, n, where) -> int:
    """A 1-based waypoint number -> 0-based index."""
    k = int(v)
    if k != v or not 1 <= k <= n:
        raise ExportError(f"{where}: waypoint number {v!r} is not in 1..{n}")
    return k - 1


def mission_from_record(record: dict) -> Mission:
    """Read the keys the exports need, leniently (extra keys are ignored)."""
    from models.geo import LocalFrame

    if not isinstance(record, dict):
        raise ExportError("a mission record must be a JSON object")
    fr = record.get("frame") or {}
    try:
        frame = LocalFrame(float(fr["origin_lat"]), float(fr["origin_lon"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise ExportError(f"the record needs frame.origin_lat and frame.origin_lon ({exc})") from None
    net = record.get("network") or {}
    try:
        wps = np.asarray(net["waypoints"], float).reshape(-1, 3)
    except (KeyError, TypeError, ValueError):
        raise ExportError("the record needs network.waypoints as [[x, y, z], ...] (m)") from None
    n = len(wps)
    if n == 0 or not np.all(np.isfinite(wps)):
        raise ExportError("network.waypoints is empty or not finite")
    names = [str(v) for v in net.get("names") or []]
    if len(names) != n:
        names = [str(k + 1) for k in range(n)]
    seq = record.get("flown_sequence") or []
    if len(seq) < 1:
        plans = record.get("route_plans") or []
        seq = (plans[-1] or {}).get("sequence", []) if plans else []
    if not seq:
        raise ExportError("the record has neither flown_sequence nor route_plans[-1].sequence")
    sequence = [_number(v, n, "flown_sequence") for v in seq]
    tasks = []
    for t in net.get("tasks") or []:
        try:
            i, j = (_number(v, n, "network.tasks") for v in t["edge"])
            tasks.append((min(i, j), max(i, j), float(t.get("weight", 1.0))))
        except (KeyError, TypeError, ValueError) as exc:
            raise ExportError(f"malformed task {t!r}: {exc}") from None
    legs, surveys = [], {}
    for k, leg in enumerate(record.get("legs") or []):
        try:
            i, j = (_number(v, n, f"legs[{k}].edge") for v in leg["edge"])
            path = np.asarray(leg.get("path") or [], float).reshape(-1, 3)
            times = np.asarray(leg.get("times") or [], float).reshape(-1)
        except (KeyError, TypeError, ValueError) as exc:
            raise ExportError(f"malformed legs[{k}]: {exc}") from None
        if len(times) != len(path):
            times = np.zeros(0)
        legs.append((i, j, path, times))
        if isinstance(leg.get("survey"), dict):
            surveys[k] = leg["survey"]
    try:
        survey_nodes = sum(2 * len(a["patterns"]) for a in record.get("survey_areas") or [])
    except (KeyError, TypeError) as exc:
        raise ExportError(f"malformed survey_areas: {exc}") from None
    vehicle = _vehicle(record.get("vehicle"))
    speed = vehicle.get("speed")
    seed = record.get("seed")
    return Mission(frame, speed, wps, names, sequence, tasks, legs, scenario=str(record.get("scenario") or ""),
                   seed=int(seed) if isinstance(seed, int) and not isinstance(seed, bool) else None,
                   surveys=surveys, survey_nodes=survey_nodes, vehicle=vehicle)


def _vehicle(entries) -> dict:
    """The record's vehicle entries that are finite numbers or pairs of them, as floats."""
    out = {}
    for k, v in (entries if isinstance(entries, dict) else {}).items():
        try:
            val = float(v) if not isinstance(v, (list, tuple)) else tuple(float(x) for x in v)
        except (TypeError, ValueError):
            continue
        if np.all(np.isfinite(val)) and not isinstance(v, bool):
            out[k] = val
    return out
