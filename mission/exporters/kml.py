"""KML (OGC KML 2.2): the route as a LineString and a folder of waypoint Placemarks.

Each leg that flew a survey pattern is also a LineString of its own, in a
folder ``survey patterns`` (its description: area, pattern, weight, share of
the survey lines flown). ``altitudeMode`` is ``absolute`` with negative altitudes (-depth, m relative
to sea level), so viewers draw the path under water.
(``gx:relativeToSeaFloor`` would need the sea floor, which the record does not
hold.) Where the planners chose the speeds (issue 28) the route's placemark
carries ExtendedData ``leg_speeds_m_s`` (per leg, m/s, comma-separated) and,
after a departure window's search, ``departure_s``.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from mission.exporters.common import ExportOptions, Mission, Route, geo
from mission.exporters.features import waypoint_info
from mission.io import atomic_write_text

__all__ = ["NAME", "EXTENSION", "SUMMARY", "write", "text", "KML_NS"]

NAME = "kml"
EXTENSION = ".kml"
SUMMARY = "KML 2.2 document: route LineString + waypoint Placemarks (.kml)"
KML_NS = "http://www.opengis.net/kml/2.2"


def _el(parent, tag, text=None, **attrs):
    e = ET.SubElement(parent, f"{{{KML_NS}}}{tag}", attrs)
    if text is not None:
        e.text = str(text)
    return e


def _coords(lat, lon, depth) -> str:
    return " ".join(f"{lo:.9f},{la:.9f},{-d:.3f}" for la, lo, d in zip(lat, lon, depth))


def text(m: Mission, route: Route) -> str:
    """The KML document (see the module docstring)."""
    ET.register_namespace("", KML_NS)
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = _el(root, "Document")
    _el(doc, "name", "synchron mission")
    _el(doc, "description", "Route and waypoints. Altitudes are absolute: -depth in metres "
                            f"(negative below sea level). Route: {route.describe()}.")
    style = _el(doc, "Style", id="flown")
    ls = _el(style, "LineStyle")
    _el(ls, "color", "ff0000ff")
    _el(ls, "width", "3")
    pm = _el(doc, "Placemark")
    _el(pm, "name", "flown path" if route.dense else "route through the waypoints")
    _el(pm, "description", "route: " + " -> ".join(str(i + 1) for i in m.sequence))
    _el(pm, "styleUrl", "#flown")
    if route.has_speeds or m.departure_s is not None:  # (issue 28)
        ext = _el(pm, "ExtendedData")
        if route.has_speeds:
            data = _el(ext, "Data", name="leg_speeds_m_s")
            _el(data, "value", ",".join("" if leg.speed_m_s is None else f"{leg.speed_m_s:.3f}" for leg in route.legs))
        if m.departure_s is not None:
            data = _el(ext, "Data", name="departure_s")
            _el(data, "value", f"{m.departure_s:.1f}")
    line = _el(pm, "LineString")
    _el(line, "altitudeMode", "absolute")
    _el(line, "coordinates", _coords(*geo(m.frame, route.all_points())))
    surveys = route.survey_legs()
    if surveys:
        sfolder = _el(doc, "Folder")
        _el(sfolder, "name", "survey patterns")
        for leg, pts in surveys:
            sv = leg.survey
            p = _el(sfolder, "Placemark")
            _el(p, "name", f"survey {sv.get('area', '?')} #{sv.get('pattern', '?')}")
            _el(p, "description", f"{leg.label}: weight {sv.get('weight', 0.0):g}, "
                                  f"{100 * sv.get('flown_share', 0.0):.1f} % of its survey lines flown")
            _el(p, "styleUrl", "#flown")
            ls = _el(p, "LineString")
            _el(ls, "altitudeMode", "absolute")
            _el(ls, "coordinates", _coords(*geo(m.frame, pts)))
    folder = _el(doc, "Folder")
    _el(folder, "name", "waypoints")
    wlat, wlon, wdep = geo(m.frame, m.waypoints)
    for la, lo, d, info in zip(wlat, wlon, wdep, waypoint_info(m)):
        p = _el(folder, "Placemark")
        _el(p, "name", f"{info['number']}" + (f" {info['name']}" if info["name"] != str(info["number"]) else ""))
        tasks = "; ".join(f"{t['edge'][0]}-{t['edge'][1]} weight {t['weight']:g}{' (done)' if t['done'] else ''}"
                          for t in info["tasks"]) or "none"
        _el(p, "description", f"depth {info['depth_m']:.1f} m; tasks: {tasks}")
        ext = _el(p, "ExtendedData")
        for k in ("number", "name", "depth_m", "visited"):
            data = _el(ext, "Data", name=k)
            _el(data, "value", info[k])
        pt = _el(p, "Point")
        _el(pt, "altitudeMode", "absolute")
        _el(pt, "coordinates", _coords([la], [lo], [d]))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def write(m: Mission, route: Route, out: Path, options: ExportOptions) -> list[Path]:
    return [atomic_write_text(out, text(m, route))]
