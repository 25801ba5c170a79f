"""What every export format reads from a mission record, and the route it carries.

:func:`mission_from_record` reads the keys the exports need (extra keys are
ignored; a key that is there must have the right type and shape, and missing
or malformed ones raise :class:`ExportError` naming them) into a
:class:`Mission` in local metres with 0-based indices. :class:`Route` is what
a vehicle format writes: one leg per flown leg, each the points to follow
(the thinned flown path, :mod:`mission.exporters.thinning`, or just the next
waypoint with ``--waypoints-only``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from models.errors import InputError, shown_value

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
    leg_speeds : per leg its mean through-water speed (m/s) where the planners
        chose the speeds (issue 28), else None (the vehicle's speed).
    departure_s : the mission's departure time (s of mission time) when it
        searched a departure window, else None.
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
    leg_speeds: list = field(default_factory=list)
    departure_s: float | None = None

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
    leg), which the points thin.;
    ``speed_m_s``: its through-water speed where the planners chose it
    (issue 28), else None (the vehicle's speed)."""

    label: str
    points: np.ndarray
    survey: dict | None = None
    profile: np.ndarray | None = None
    speed_m_s: float | None = None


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

    @property
    def has_speeds(self) -> bool:
        """Some leg carries its own speed (the planners chose the speeds)."""
        return any(leg.speed_m_s is not None for leg in self.legs)

    def point_speeds(self, default: float | None) -> list:
        """The through-water speed (m/s) towards each of :meth:`all_points`:
        its leg's, or ``default``."""
        return [leg.speed_m_s if leg.speed_m_s is not None else default for leg in self.legs
                for _ in range(len(leg.points))]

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
        why = (f": samples the {self.tolerance_m:g} m simplification had dropped, which the path verdict in the "
               f"mission's truth needed back: without them a thinned stretch breaks a limit the flown path kept "
               f"(clearance from land or obstacles, turn rate, pitch, depth)" if self.added_back else "")
        return (f"flown path thinned from {self.samples} samples to {self.points} points (tolerance "
                f"{self.tolerance_m:g} m, spacing {self.min_spacing_m:g} m, largest deviation "
                f"{self.max_deviation_m:.2f} m; {self.added_back} of them put back by the path verdict{why}; "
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
    if isinstance(v, bool) or not isinstance(v, (int, float)) or int(v) != v or not 1 <= v <= n:
        raise ExportError(f"{where}: waypoint number {shown_value(v)} is not in 1..{n}")
    return int(v) - 1


def _table(parent: dict, key: str, where: str) -> dict:
    """``parent[key]``, which must be a JSON object ({} when absent or null)."""
    v = parent.get(key)
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise ExportError(f"{where}: must be a JSON object, got {shown_value(v)}")
    return v


def _list(v, where: str) -> list:
    """``v``, which must be a JSON array ([] when null)."""
    if v is None:
        return []
    if not isinstance(v, list):
        raise ExportError(f"{where}: must be a JSON array, got {shown_value(v)}")
    return v


def _real(v, where: str, what: str = "a finite number") -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ExportError(f"{where}: must be {what}, got {shown_value(v)}")
    return float(v)


def _positive(v, where: str, what: str) -> float:
    x = _real(v, where, what)
    if x <= 0:
        raise ExportError(f"{where}: must be {what}, got {shown_value(v)}")
    return x


def _points(v, where: str) -> np.ndarray:
    """(K, 3) finite points of a JSON array of [x, y, z] (m)."""
    rows = _list(v, where)
    for k, p in enumerate(rows):
        if not isinstance(p, list) or len(p) != 3:
            raise ExportError(f"{where}[{k}]: must be [x, y, z] (m, depth positive down), got {shown_value(p)}")
        for c in p:
            _real(c, f"{where}[{k}]")
    return np.asarray(rows, float).reshape(-1, 3)


def _edge(v, n: int, where: str) -> tuple[int, int]:
    """The 0-based ends of a JSON [from, to] pair of 1-based waypoint numbers."""
    edge = _list(v, where)
    if len(edge) != 2:
        raise ExportError(f"{where}: must be [from, to] (waypoint numbers), got {shown_value(edge)}")
    return _number(edge[0], n, where), _number(edge[1], n, where)


def _sequence(record: dict, n: int) -> list:
    """The 0-based visited (or last planned) waypoint indices of a record."""
    seq, where = _list(record.get("flown_sequence"), "flown_sequence"), "flown_sequence"
    if not seq:
        plans = _list(record.get("route_plans"), "route_plans")
        if plans:
            where = f"route_plans[{len(plans) - 1}].sequence"
            last = plans[-1] if plans[-1] is not None else {}
            if not isinstance(last, dict):
                raise ExportError(f"route_plans[{len(plans) - 1}]: must be a JSON object, got {shown_value(last)}")
            seq = _list(last.get("sequence"), where)
    if not seq:
        raise ExportError("the record has neither flown_sequence nor route_plans[-1].sequence")
    return [_number(v, n, f"{where}[{k}]") for k, v in enumerate(seq)]


def _tasks(net: dict, n: int) -> list:
    tasks = []
    for k, t in enumerate(_list(net.get("tasks"), "network.tasks")):
        where = f"network.tasks[{k}]"
        if not isinstance(t, dict):
            raise ExportError(f"{where}: must be a JSON object {{edge, weight}}, got {shown_value(t)}")
        i, j = _edge(t.get("edge"), n, f"{where}.edge")
        tasks.append((min(i, j), max(i, j), _real(t.get("weight", 1.0), f"{where}.weight")))
    return tasks


def _legs(record: dict, n: int) -> tuple[list, dict, list]:
    """The flown legs (i, j, path, times), the survey legs' descriptions by
    leg index and the legs' mean through-water speeds (m/s, None where not
    recorded: the planners did not choose them)."""
    legs, surveys, speeds = [], {}, []
    for k, leg in enumerate(_list(record.get("legs"), "legs")):
        where = f"legs[{k}]"
        if not isinstance(leg, dict):
            raise ExportError(f"{where}: must be a JSON object, got {shown_value(leg)}")
        i, j = _edge(leg.get("edge"), n, f"{where}.edge")
        path = _points(leg.get("path"), f"{where}.path")
        times = _list(leg.get("times"), f"{where}.times")
        times = np.array([_real(t, f"{where}.times[{m}]") for m, t in enumerate(times)], float)
        legs.append((i, j, path, times if len(times) == len(path) else np.zeros(0)))
        v = leg.get("mean_speed_m_s")
        speeds.append(None if v is None else _positive(v, f"{where}.mean_speed_m_s", "a positive speed in m/s"))
        if leg.get("survey") is not None:
            surveys[k] = _table(leg, "survey", f"{where}.survey")
    return legs, surveys, speeds


def _survey_nodes(record: dict) -> int:
    """The network nodes the record's survey areas add (two per pattern)."""
    nodes = 0
    for k, area in enumerate(_list(record.get("survey_areas"), "survey_areas")):
        if not isinstance(area, dict):
            raise ExportError(f"survey_areas[{k}]: must be a JSON object, got {shown_value(area)}")
        nodes += 2 * len(_list(area.get("patterns"), f"survey_areas[{k}].patterns"))
    return nodes


def mission_from_record(record: dict) -> Mission:
    """Read the keys the exports need, as strictly as a scenario is read:
    extra keys are ignored, but a key that is there must have the right type
    and shape (ExportError naming it otherwise)."""
    from models.geo import LocalFrame

    if not isinstance(record, dict):
        raise ExportError("a mission record must be a JSON object")
    fr = _table(record, "frame", "frame")
    try:
        frame = LocalFrame(*(_real(fr.get(k), f"frame.{k}", "a latitude / longitude in degrees")
                             for k in ("origin_lat", "origin_lon")))
    except ValueError as exc:
        raise ExportError(f"frame: {exc}") from None
    net = _table(record, "network", "network")
    if net.get("waypoints") is None:
        raise ExportError("the record needs network.waypoints as [[x, y, z], ...] (m)")
    wps = _points(net["waypoints"], "network.waypoints")
    n = len(wps)
    if n == 0:
        raise ExportError("network.waypoints: is empty")
    names = [str(v) for v in _list(net.get("names"), "network.names")]
    if len(names) != n:
        names = [str(k + 1) for k in range(n)]
    table = _table(record, "vehicle", "vehicle")
    speed = table.get("speed")
    speed = None if speed is None else _positive(speed, "vehicle.speed", "a positive speed in m/s")
    depart = _table(record, "departure", "departure").get("depart_s")
    depart = None if depart is None else _real(depart, "departure.depart_s", "a mission time in s")
    scenario, seed = record.get("scenario"), record.get("seed")
    if scenario is not None and not isinstance(scenario, str):
        raise ExportError(f"scenario: must be the scenario's file name, got {shown_value(scenario)}")
    legs, surveys, speeds = _legs(record, n)
    return Mission(frame, speed, wps, names, _sequence(record, n), _tasks(net, n), legs, scenario=scenario or "",
                   seed=seed if isinstance(seed, int) and not isinstance(seed, bool) else None, surveys=surveys,
                   survey_nodes=_survey_nodes(record), vehicle=_vehicle(table), leg_speeds=speeds,
                   departure_s=depart)


def _vehicle(entries: dict) -> dict:
    """The record's vehicle entries that are finite numbers or pairs of them, as floats."""
    out = {}
    for k, v in entries.items():
        try:
            val = float(v) if not isinstance(v, (list, tuple)) else tuple(float(x) for x in v)
        except (TypeError, ValueError):
            continue
        if np.all(np.isfinite(val)) and not isinstance(v, bool):
            out[k] = val
    return out
