"""QGroundControl: a ``.plan`` mission for ArduSub.

``fileType "Plan"``, ``version 1``; mission ``version 2``, ``firmwareType 3``
(ArduPilot), ``vehicleType 12`` (submarine), ``plannedHomePosition`` at the
first point on the surface, and one ``SimpleItem`` per point: command 16
(MAV_CMD_NAV_WAYPOINT), frame 3 (global, relative altitude), params ``[hold 0,
acceptance radius, pass radius 0, yaw null, lat, lon, -depth]`` (depth as a
negative altitude). ``geoFence`` and ``rallyPoints`` are present and empty.
Where the planners chose the speeds (issue 28) a speed-change item (command
178, MAV_CMD_DO_CHANGE_SPEED, frame 2: params ``[0 (speed through the
water), speed m/s, -1 (throttle unchanged), 0, 0, 0, 0]``) precedes each
leg's first point whose speed differs from the one before.
"""
from __future__ import annotations

from pathlib import Path

from mission.exporters.common import ExportError, ExportOptions, Mission, Route, geo
from mission.io import atomic_write_json

__all__ = ["NAME", "EXTENSION", "SUMMARY", "write", "plan"]

NAME = "qgc"
EXTENSION = ".plan"
SUMMARY = "QGroundControl mission plan for ArduSub (.plan)"


def plan(m: Mission, route: Route, options: ExportOptions) -> dict:
    """The ``.plan`` document (see the module docstring)."""
    if m.speed is None or not m.speed > 0:
        raise ExportError("QGC export needs the vehicle's speed (vehicle.speed in the record)")
    lat, lon, depth = geo(m.frame, route.all_points())
    speeds = route.point_speeds(float(m.speed)) if route.has_speeds else [None] * len(lat)
    items, current = [], float(m.speed)
    for la, lo, d, v in zip(lat, lon, depth, speeds):
        alt = -float(d)
        if v is not None and abs(v - current) > 1e-3:  # the leg's own speed (issue 28)
            current = float(v)
            items.append({"autoContinue": True, "command": 178, "doJumpId": len(items) + 1, "frame": 2,
                          "params": [0, round(current, 3), -1, 0, 0, 0, 0], "type": "SimpleItem"})
        k = len(items) + 1
        items.append({
            "AMSLAltAboveTerrain": None,
            "Altitude": alt,
            "AltitudeMode": 1,
            "autoContinue": True,
            "command": 16,
            "doJumpId": k,
            "frame": 3,
            "params": [0, float(options.accept_radius_m), 0, None, float(la), float(lo), alt],
            "type": "SimpleItem",
        })
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": float(m.speed),
            "firmwareType": 3,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": float(m.speed),
            "items": items,
            "plannedHomePosition": [float(lat[0]), float(lon[0]), 0],
            "vehicleType": 12,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def write(m: Mission, route: Route, out: Path, options: ExportOptions) -> list[Path]:
    return [atomic_write_json(out, plan(m, route, options), indent=4)]
