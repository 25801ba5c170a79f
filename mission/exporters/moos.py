"""MOOS-IvP: a pHelmIvP behaviour file (``.bhv``) and its origin (``.moos_origin``).

Per leg k (the lead-in to the first leg's start is leg 1) one ``BHV_Waypoint``
(``points``, ``speed``, ``capture_radius``, ``slip_radius``, ``capture_line``,
a track line on every piece: ``lead`` and ``lead_to_start``) and its depth
behaviours (``BHV_ConstantDepth`` with ``duration = no-time-limit``, one per
depth band of :mod:`mission.exporters.moos_legs`). All wait for
``DEPLOY = true``. The legs hand over without a tick lacking a decision:

- leg k's waypoint behaviour flies on to the next leg's first point after its
  last one; reaching its last point raises its index ``SYNCHRON_WPT_k`` (the
  behaviour's ``wpt_index``) to the number of its points, which idles it and
  starts leg k+1's behaviour on the next tick (its condition
  ``SYNCHRON_WPT_<k-1> = <points of leg k-1>``);
- a running leg posts ``SYNCHRON_LEG = k`` (``runflag``) and its distance to
  go ``SYNCHRON_TOGO_k`` (``runxflag``, every tick); a depth band of leg k
  holds while ``SYNCHRON_LEG = k`` and the distance to go is in its band, so
  leg k's last band holds until leg k+1 posts its own progress;
- after the last leg, ``BHV_StationKeep`` keeps station at its end
  (``runflag SYNCHRON_DONE = true``) at the last planned depth.

A leg's ``speed`` is the through-water speed the planners chose for it (its
mean, issue 28), else the vehicle's; the corner manoeuvres are drawn for the
fastest. A mission that chose its departure time in a window posts
``SYNCHRON_DEPART_S`` (s of mission time) and says so in the header.

Coordinates are MOOS local coordinates: metres east/north
of ``LatOrigin``/``LongOrigin`` as MOOS-IvP computes them (built with
``USE_UTM``, the default of its build scripts: the UTM offsets from the origin
in the origin's UTM zone). These differ from synchron's local frame (a
transverse Mercator centred on the origin) by the UTM grid convergence and
scale, which is why the export re-projects rather than copying x, y. The two
origin lines (``LongOrigin`` in -180..180) are written to ``<name>.moos_origin``
(``#include`` it in the ``.moos`` file's global section, through nsplug, or
copy the two lines; the ``moos-mission`` format writes a complete ``.moos``)
and repeated in the ``.bhv`` header comment.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from mission.exporters.common import ExportError, ExportOptions, Mission, Route, lon180
from mission.exporters.moos_frame import moos_local, moos_to_geo, utm_zone
from mission.exporters.moos_legs import moos_legs
from mission.io import atomic_write_text

__all__ = ["NAME", "EXTENSION", "SUMMARY", "write", "bhv_text", "origin_text", "utm_zone", "moos_local",
           "moos_to_geo"]

NAME = "moos"
EXTENSION = ".bhv"
SUMMARY = "MOOS-IvP pHelmIvP behaviour file (.bhv) + its origin (.moos_origin)"
EXTRA_SUFFIXES = (".moos_origin",)  # written beside the .bhv (checked before any work)


def _origin_lines(m: Mission) -> tuple[str, str]:
    return f"LatOrigin  = {m.frame.origin_lat!r}", f"LongOrigin = {lon180(m.frame.origin_lon)!r}"


def origin_text(m: Mission) -> str:
    zone = utm_zone(m.frame.origin_lat, m.frame.origin_lon)
    lat_line, lon_line = _origin_lines(m)
    return ("// synchron export: origin of the MOOS local frame of the matching .bhv file.\n"
            "// #include this file in the .moos file's global section (or copy the two lines).\n"
            f"// Local x, y are UTM zone {zone}{'S' if m.frame.origin_lat < 0 else 'N'} offsets from this origin.\n"
            f"{lat_line}\n{lon_line}\n")


def _var(name: str, k: int) -> str:
    return f"SYNCHRON_{name}_{k:03d}"


def _leg_count_lines(m: Mission, route: Route) -> list[str]:
    """Why the file has one leg more than the record: leg 1 is the lead-in to
    where the record's first leg starts (a record has no leg for it), and
    which record legs are left out (none with a path to fly)."""
    n = len(route.legs)
    kind = "waypoint legs of the route" if not route.dense else "legs flown in the record"
    text = (f"synchron mission export: {n} legs (waypoint behaviours) = 1 lead-in + {n - 1} {kind}. Leg 1, the "
            f"lead-in, goes from wherever the vehicle is deployed to {route.legs[0].label.replace('to ', '', 1)}, "
            f"where the record's first leg begins (the record has no leg for it); legs 2-{n} are the record's "
            f"legs 1-{n - 1} in order.")
    missing = len(m.legs) - (n - 1) if route.dense else 0
    if missing > 0:
        text += f" {missing} record leg{'s' if missing != 1 else ''} without path samples left out."
    return textwrap.wrap(text, 70, initial_indent="// ", subsequent_indent="//   ")


def _header(m: Mission, route: Route, origin_file: str) -> list[str]:
    zone = utm_zone(m.frame.origin_lat, m.frame.origin_lon)
    seq = " -> ".join(str(i + 1) for i in m.sequence)
    lat_line, lon_line = _origin_lines(m)
    return [
        "//--------------------------------------------------------------------",
        *_leg_count_lines(m, route),
        f"// route (waypoint numbers): {seq}",
        *textwrap.wrap(f"points: {route.describe()}", 70, initial_indent="// ", subsequent_indent="//   "),
        f"// MOOS local frame: x east, y north (m) from {lat_line.replace('  ', ' ')},",
        f"//   {lon_line} (UTM zone {zone} offsets, MOOS-IvP's USE_UTM geodesy);",
        f"//   #include \"{origin_file}\" in the .moos file's global section (the",
        "//   moos-mission format's .moos file has the two lines).",
        "// Leg k flies while SYNCHRON_WPT_<k-1> has reached its last index and",
        "// SYNCHRON_WPT_k has not (DEPLOY = true); it posts SYNCHRON_LEG = k and its",
        "// distance to go SYNCHRON_TOGO_k, and the planned depth is held in bands",
        "// of that distance (BHV_ConstantDepth). After the last leg the vehicle",
        "// keeps station at the end (BHV_StationKeep) and SYNCHRON_DONE = true.",
    ] + ([] if m.departure_s is None else [  # (issue 28)
        f"// Departure: at mission time {m.departure_s:.0f} s (the best of the window; set DEPLOY = true then)."]) + [
        "//--------------------------------------------------------------------",
    ]


def _waypoint_block(leg, prev_points: int | None, options: ExportOptions) -> list[str]:
    k = leg.number
    pts = np.vstack([leg.points, leg.handover[None]])
    points = ":".join(f"{a:.2f},{b:.2f}" for a, b in pts)
    lines = ["", f"// leg {k}: {leg.label}", "Behavior = BHV_Waypoint", "{",
             f"  name           = synchron_wpt_{k:03d}", "  pwt            = 100",
             "  condition      = DEPLOY = true"]
    if prev_points is not None:
        lines.append(f"  condition      = {_var('WPT', k - 1)} = {prev_points}")
    lines += [f"  condition      = {_var('WPT', k)} < {len(leg.points)}",
              f"  runflag        = SYNCHRON_LEG = {k}",
              f"  runxflag       = {_var('TOGO', k)} = $[ALL_DIST_TOGO]",
              f"  wpt_index_var  = {_var('WPT', k)}",
              f"  speed          = {leg.speed:.3f}",
              f"  capture_radius = {options.capture_radius_m:g}",
              f"  slip_radius    = {options.slip_radius_m:g}",
              "  capture_line   = true",
              f"  lead           = {options.lead_m:g}",
              "  lead_to_start  = true",
              f"  points         = {points}",
              "}"]
    return lines


def _depth_blocks(leg) -> list[str]:
    k = leg.number
    lines = []
    for j, band in enumerate(leg.bands, start=1):
        lines += ["", "Behavior = BHV_ConstantDepth", "{", f"  name      = synchron_depth_{k:03d}_{j:03d}",
                  "  pwt       = 100", "  condition = DEPLOY = true", f"  condition = SYNCHRON_LEG = {k}"]
        if band.hi is not None:
            lines.append(f"  condition = {_var('TOGO', k)} <= {band.hi:.2f}")
        if band.lo is not None:
            lines.append(f"  condition = {_var('TOGO', k)} > {band.lo:.2f}")
        lines += [f"  depth     = {band.depth:.2f}", "  duration  = no-time-limit", "}"]
    return lines


def _end_block(last, options: ExportOptions, speed: float) -> list[str]:
    x, y = last.points[-1]
    return ["", "// the end: keep station at the last point (its depth bands hold the last depth)",
            "Behavior = BHV_StationKeep", "{", "  name         = synchron_end", "  pwt          = 100",
            "  condition    = DEPLOY = true", f"  condition    = {_var('WPT', last.number)} = {len(last.points)}",
            "  runflag      = SYNCHRON_DONE = true", f"  station_pt   = {x:.2f},{y:.2f}",
            f"  inner_radius = {options.capture_radius_m:g}", f"  outer_radius = {options.slip_radius_m:g}",
            f"  outer_speed  = {0.5 * speed:.3f}", f"  transit_speed = {speed:.3f}", "}"]


def bhv_text(m: Mission, route: Route, options: ExportOptions, origin_file: str = "mission.moos_origin") -> str:
    """The pHelmIvP behaviour file (see the module docstring)."""
    if m.speed is None or not m.speed > 0:
        raise ExportError("MOOS export needs the vehicle's speed (vehicle.speed in the record)")
    legs = moos_legs(m, route, options)
    lines = _header(m, route, origin_file) + ["", "initialize DEPLOY = false", "initialize SYNCHRON_LEG = 1",
                                              "initialize SYNCHRON_DONE = false"]
    if m.departure_s is not None:  # the departure the mission chose in its window (issue 28)
        lines.append(f"initialize SYNCHRON_DEPART_S = {m.departure_s:.1f}")
    for leg in legs:
        lines += [f"initialize {_var('WPT', leg.number)} = 0", f"initialize {_var('TOGO', leg.number)} = 1000000000"]
    for i, leg in enumerate(legs):
        prev = len(legs[i - 1].points) if i else None
        lines += _waypoint_block(leg, prev, options) + _depth_blocks(leg)
    lines += _end_block(legs[-1], options, m.speed)
    return "\n".join(lines) + "\n"


def write(m: Mission, route: Route, out: Path, options: ExportOptions) -> list[Path]:
    """``out`` (.bhv) and ``out.with_suffix('.moos_origin')``."""
    origin = out.with_suffix(".moos_origin")
    text = bhv_text(m, route, options, origin_file=origin.name)  # fails before anything is written
    return [atomic_write_text(out, text), atomic_write_text(origin, origin_text(m))]
