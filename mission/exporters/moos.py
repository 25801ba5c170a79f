"""MOOS-IvP: a pHelmIvP behaviour file (``.bhv``) and its origin (``.moos_origin``).

One ``BHV_Waypoint`` (``points = x1,y1:x2,y2:...``, ``speed``,
``capture_radius``, ``slip_radius``, ``lead``) and one ``BHV_ConstantDepth``
per leg, gated by ``condition = SYNCHRON_LEG = k``; each leg's ``endflag``
starts the next, the last one posts ``SYNCHRON_DONE = true``. All legs wait for
``DEPLOY = true``. The first leg goes to the route's first point. A leg's
depth is the depth of the point it ends at (the helm changes depth at the
start of the leg). Coordinates are MOOS local coordinates: metres east/north
of ``LatOrigin``/``LongOrigin`` as MOOS-IvP computes them (built with
``USE_UTM``, the default of its build scripts: the UTM offsets from the origin
in the origin's UTM zone). These differ from synchron's local frame (a
transverse Mercator centred on the origin) by the UTM grid convergence and
scale, which is why the export re-projects rather than copying x, y. The two
origin lines (``LongOrigin`` in -180..180) are written to ``<name>.moos_origin``
(``#include`` it in the ``.moos`` file's global section) and repeated in the
``.bhv`` header comment.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mission.exporters.common import ExportError, ExportOptions, Mission, Route, geo, lon180
from mission.io import atomic_write_text

__all__ = ["NAME", "EXTENSION", "SUMMARY", "write", "bhv_text", "origin_text", "utm_zone", "moos_local",
           "moos_to_geo"]

NAME = "moos"
EXTENSION = ".bhv"
SUMMARY = "MOOS-IvP pHelmIvP behaviour file (.bhv) + its origin (.moos_origin)"


def utm_zone(lat: float, lon: float) -> int:
    """The UTM zone of a position (with the Norway and Svalbard exceptions)."""
    lon = lon180(lon)
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    if 72.0 <= lat < 84.0 and 0.0 <= lon < 42.0:
        zone = 31 if lon < 9 else 33 if lon < 21 else 35 if lon < 33 else 37
    return min(zone, 60)


def _utm(frame):
    import pyproj

    zone = utm_zone(frame.origin_lat, frame.origin_lon)
    south = " +south" if frame.origin_lat < 0 else ""
    crs = f"+proj=utm +zone={zone}{south} +ellps=WGS84 +datum=WGS84 +units=m +no_defs"
    fwd = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    inv = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    e0, n0 = fwd.transform(lon180(frame.origin_lon), frame.origin_lat)
    return fwd, inv, e0, n0, zone


def moos_local(frame, lat, lon):
    """MOOS-IvP local coordinates (m east, m north of LatOrigin/LongOrigin =
    the frame's origin): UTM offsets in the origin's zone, as MOOS's geodesy
    computes them (``LatLong2LocalUTM``)."""
    fwd, _, e0, n0, _ = _utm(frame)
    lon = np.asarray(lon, float)
    lon = np.where((lon >= -180.0) & (lon <= 180.0), lon, (lon + 180.0) % 360.0 - 180.0)
    e, n = fwd.transform(lon, np.asarray(lat, float))
    return np.asarray(e) - e0, np.asarray(n) - n0


def moos_to_geo(frame, x, y):
    """Inverse of :func:`moos_local`: (lat, lon) degrees of MOOS local (x, y) m."""
    _, inv, e0, n0, _ = _utm(frame)
    lon, lat = inv.transform(np.asarray(x, float) + e0, np.asarray(y, float) + n0)
    return np.asarray(lat), np.asarray(lon)


def _origin_lines(m: Mission) -> tuple[str, str]:
    return f"LatOrigin  = {m.frame.origin_lat!r}", f"LongOrigin = {lon180(m.frame.origin_lon)!r}"


def origin_text(m: Mission) -> str:
    zone = utm_zone(m.frame.origin_lat, m.frame.origin_lon)
    lat_line, lon_line = _origin_lines(m)
    return ("// synchron export: origin of the MOOS local frame of the matching .bhv file.\n"
            "// #include this file in the .moos file's global section (or copy the two lines).\n"
            f"// Local x, y are UTM zone {zone}{'S' if m.frame.origin_lat < 0 else 'N'} offsets from this origin.\n"
            f"{lat_line}\n{lon_line}\n")


def bhv_text(m: Mission, route: Route, options: ExportOptions, origin_file: str = "mission.moos_origin") -> str:
    """The pHelmIvP behaviour file (see the module docstring)."""
    if m.speed is None or not m.speed > 0:
        raise ExportError("MOOS export needs the vehicle's speed (vehicle.speed in the record)")
    zone = utm_zone(m.frame.origin_lat, m.frame.origin_lon)
    seq = " -> ".join(str(i + 1) for i in m.sequence)
    lat_line, lon_line = _origin_lines(m)
    lines = [
        "//--------------------------------------------------------------------",
        f"// synchron mission export: {len(route.legs)} legs",
        f"// route (waypoint numbers): {seq}",
        f"// points: {route.describe()}",
        f"// MOOS local frame: x east, y north (m) from {lat_line.replace('  ', ' ')},",
        f"//   {lon_line} (UTM zone {zone} offsets, MOOS-IvP's USE_UTM geodesy);",
        f"//   #include \"{origin_file}\" in the .moos file's global section.",
        "// Legs run one after the other: leg k is active while SYNCHRON_LEG = k",
        "// and DEPLOY = true; its endflag starts leg k+1. The last leg posts",
        "// SYNCHRON_DONE = true. Depth is held per leg (BHV_ConstantDepth).",
        "//--------------------------------------------------------------------",
        "",
        "initialize DEPLOY = false",
        "initialize SYNCHRON_LEG = 1",
        "initialize SYNCHRON_DONE = false",
    ]
    for k, leg in enumerate(route.legs, start=1):
        lat, lon, depth = geo(m.frame, leg.points)
        x, y = moos_local(m.frame, lat, lon)
        points = ":".join(f"{a:.2f},{b:.2f}" for a, b in zip(np.atleast_1d(x), np.atleast_1d(y)))
        lines += [
            "",
            f"// leg {k}: {leg.label}",
            "Behavior = BHV_Waypoint",
            "{",
            f"  name           = synchron_wpt_{k:03d}",
            "  pwt            = 100",
            "  condition      = DEPLOY = true",
            f"  condition      = SYNCHRON_LEG = {k}",
            f"  endflag        = SYNCHRON_LEG = {k + 1}",
        ]
        if k == len(route.legs):
            lines.append("  endflag        = SYNCHRON_DONE = true")
        lines += [
            f"  speed          = {m.speed:.3f}",
            f"  capture_radius = {options.capture_radius_m:g}",
            f"  slip_radius    = {options.slip_radius_m:g}",
            f"  lead           = {options.lead_m:g}",
            f"  points         = {points}",
            "}",
            "",
            "Behavior = BHV_ConstantDepth",
            "{",
            f"  name      = synchron_depth_{k:03d}",
            "  pwt       = 100",
            "  condition = DEPLOY = true",
            f"  condition = SYNCHRON_LEG = {k}",
            f"  depth     = {float(depth[-1]):.2f}",
            "  duration  = no-time-limit",
            "}",
        ]
    return "\n".join(lines) + "\n"


def write(m: Mission, route: Route, out: Path, options: ExportOptions) -> list[Path]:
    """``out`` (.bhv) and ``out.with_suffix('.moos_origin')``."""
    origin = out.with_suffix(".moos_origin")
    text = bhv_text(m, route, options, origin_file=origin.name)  # fails before anything is written
    return [atomic_write_text(out, text), atomic_write_text(origin, origin_text(m))]
