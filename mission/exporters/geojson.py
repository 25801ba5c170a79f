"""GeoJSON (RFC 7946): the route and the waypoints as a FeatureCollection.

A LineString (``"kind": "flown_path"``) of the exported route (the thinned
flown path, or the waypoints only; properties say which and the tolerance)
and a Point per waypoint (properties ``number``, ``name``, ``depth_m``,
``visited``, ``tasks``: the incident tasks with ``edge``, ``weight`` and
``done``); and a LineString per leg that flew a survey pattern
(``"kind": "survey"``, properties ``area``, ``pattern``, ``weight``,
``flown_share``, ``weight_collected``, ``reversed``, ``leg``). Positions are ``[lon, lat, -depth]``: the optional third element
is an altitude (m above sea level), so below the surface it is negative. The
file reads back as a survey (:mod:`models.survey` skips the path). Where the
planners chose the speeds (issue 28) the route's properties carry
``speeds_m_s`` (the through-water speed towards each point: its leg's) and
``leg_speeds_m_s``; a mission that searched a departure window carries
``departure_s``.
"""
from __future__ import annotations

from pathlib import Path

from mission.exporters.common import (
    ExportOptions,
    Mission,
    Route,
    geo,
    lon180,
    lonlat_alt,
)
from mission.exporters.features import waypoint_info
from mission.io import atomic_write_json

__all__ = ["NAME", "EXTENSION", "SUMMARY", "write", "document"]

NAME = "geojson"
EXTENSION = ".geojson"
SUMMARY = "GeoJSON FeatureCollection: route LineString + waypoint Points (.geojson)"


def document(m: Mission, route: Route) -> dict:
    """The FeatureCollection (see the module docstring)."""
    plat, plon, pdep = geo(m.frame, route.all_points())
    wlat, wlon, wdep = geo(m.frame, m.waypoints)
    feats = [{
        "type": "Feature",
        "geometry": {"type": "LineString",
                     "coordinates": [lonlat_alt(a, b, c) for a, b, c in zip(plat, plon, pdep)]},
        "properties": {"kind": "flown_path", "sequence": [i + 1 for i in m.sequence],
                       "dense": route.dense, "tolerance_m": route.tolerance_m if route.dense else None,
                       "description": route.describe(),
                       "altitude": "third coordinate = -depth (m, negative below sea level)",
                       "origin": [m.frame.origin_lat, lon180(m.frame.origin_lon)], **_speed_properties(m, route)},
    }]
    for leg, pts in route.survey_legs():
        la, lo, d = geo(m.frame, pts)
        feats.append({"type": "Feature",
                      "geometry": {"type": "LineString", "coordinates": [lonlat_alt(*v) for v in zip(la, lo, d)]},
                      "properties": {"kind": "survey", "leg": leg.label, **leg.survey}})
    for (la, lo, d), props in zip(zip(wlat, wlon, wdep), waypoint_info(m)):
        feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": lonlat_alt(la, lo, d)},
                      "properties": {"kind": "waypoint", **props}})
    return {"type": "FeatureCollection", "features": feats}


def _speed_properties(m: Mission, route: Route) -> dict:
    """The route's speeds and the departure (issue 28), where the record has them."""
    props = {}
    if route.has_speeds:
        props["speeds_m_s"] = [None if v is None else round(v, 4) for v in route.point_speeds(m.speed)]
        props["leg_speeds_m_s"] = [leg.speed_m_s for leg in route.legs]
    if m.departure_s is not None:
        props["departure_s"] = m.departure_s
    return props


def write(m: Mission, route: Route, out: Path, options: ExportOptions) -> list[Path]:
    return [atomic_write_json(out, document(m, route))]
