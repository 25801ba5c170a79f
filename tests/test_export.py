"""Exports of a mission record: each format is written, parsed back (MOOS text,
QGC JSON, GeoJSON, KML through xml.etree) and its coordinates projected back
and compared with the record to a metre (a centimetre for the lat/lon round
trip); the CLI hook; atomic writes."""
import json
import re
import types
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import mission.io
from mission.cli import InputError
from mission.export import (EXTENSIONS, FORMATS, ExportError, default_path, export_command, export_record,
                            moos_local, moos_to_geo)
from models.geo import LocalFrame

ORIGIN = (-35.10, 138.42)
FRAME = LocalFrame(*ORIGIN)
KML = "{http://www.opengis.net/kml/2.2}"


def make_record():
    """A small record in the shape `synchron run` writes (1-based numbers)."""
    wps = np.array([[0.0, 0.0, 5.0], [4000.0, 1000.0, 20.0], [2500.0, 6000.0, 35.0],
                    [-3000.0, 4000.0, 12.0], [8000.0, 7000.0, 50.0]])
    seq = [1, 3, 2, 5]
    legs = []
    for a, b in zip(seq[:-1], seq[1:]):
        s = np.linspace(0, 1, 25)[:, None]
        p = wps[a - 1] * (1 - s) + wps[b - 1] * s
        p[:, 0] += 300 * np.sin(np.pi * s[:, 0])  # a bowed path, as in a current
        legs.append({"edge": [a, b], "path": p.tolist(), "times": (s[:, 0] * 1000).tolist(),
                     "t_path_s": 1000.0, "status": "exact", "extra": {"ignored": True}})
    return {
        "frame": {"origin_lat": ORIGIN[0], "origin_lon": ORIGIN[1]},
        "vehicle": {"speed": 2.5, "max_pitch_deg": 20},
        "network": {"waypoints": wps.tolist(), "start": 1, "end": 5,
                    "tasks": [{"edge": [1, 3], "weight": 5.0}, {"edge": [4, 5], "weight": 3.0}]},
        "flown_sequence": seq,
        "legs": legs,
        "route_plans": [{"sequence": [1, 3, 4, 5]}, {"sequence": [3, 2, 5]}],
        "arrived": True,
        "something_new": [1, 2, 3],
    }


def geo_to_local(lat, lon):
    x, y = FRAME.to_local(np.asarray(lat), np.asarray(lon))
    return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])


def route_xyz(rec, dense):
    wps = np.asarray(rec["network"]["waypoints"])
    if not dense:
        return wps[np.asarray(rec["flown_sequence"]) - 1]
    pts = [np.asarray(rec["legs"][0]["path"])[:1]] + [np.asarray(leg["path"])[1:] for leg in rec["legs"]]
    return np.vstack(pts)


def parse_bhv(text):
    """Behaviour blocks as dicts of lists (a key may repeat, e.g. condition)."""
    blocks = []
    for kind, body in re.findall(r"Behavior\s*=\s*(\w+)\s*\{(.*?)\}", text, re.S):
        d = {"kind": kind}
        for line in body.strip().splitlines():
            k, _, v = line.partition("=")
            d.setdefault(k.strip(), []).append(v.strip())
        blocks.append(d)
    return blocks


@pytest.mark.parametrize("dense", [False, True])
def test_moos_points_reproject_to_the_waypoints(tmp_path, dense):
    rec = make_record()
    out = export_record(rec, "moos", tmp_path / "mission.moos", dense=dense, dense_tolerance_m=0)
    assert out.name == "mission.bhv"  # the generic name gets the real extension
    text = out.read_text()
    origin = (tmp_path / "mission.moos_origin").read_text()
    lat0 = float(re.search(r"^LatOrigin\s*=\s*(\S+)", origin, re.M).group(1))
    lon0 = float(re.search(r"^LongOrigin\s*=\s*(\S+)", origin, re.M).group(1))
    assert (lat0, lon0) == ORIGIN
    assert "initialize SYNCHRON_LEG = 1" in text and "initialize DEPLOY = false" in text
    blocks = parse_bhv(text)
    wpt = [b for b in blocks if b["kind"] == "BHV_Waypoint"]
    dep = [b for b in blocks if b["kind"] == "BHV_ConstantDepth"]
    assert len(wpt) == len(dep) == (len(rec["legs"]) + 1)
    for k, (b, d) in enumerate(zip(wpt, dep), start=1):
        assert b["speed"] == ["2.500"] and b["capture_radius"] == ["5"] and b["slip_radius"] == ["15"]
        assert b["lead"] == ["8"]
        assert f"SYNCHRON_LEG = {k}" in b["condition"] and "DEPLOY = true" in b["condition"]
        assert f"SYNCHRON_LEG = {k + 1}" in b["endflag"] and f"SYNCHRON_LEG = {k}" in d["condition"]
    assert "SYNCHRON_DONE = true" in wpt[-1]["endflag"]
    pts = np.array([[float(v) for v in p.split(",")] for b in wpt for p in b["points"][0].split(":")])
    lat, lon = moos_to_geo(LocalFrame(lat0, lon0), pts[:, 0], pts[:, 1])
    want = route_xyz(rec, dense)
    assert np.abs(geo_to_local(lat, lon) - want[:, :2]).max() < 1.0  # metres
    depths = [float(d["depth"][0]) for d in dep]
    ends = [want[0, 2]] + [np.asarray(leg["path"])[-1, 2] for leg in rec["legs"]] if dense else want[:, 2]
    assert np.allclose(depths, ends, atol=0.01)
    # MOOS's UTM-based local grid is not synchron's origin-centred TM: the export re-projects
    lat_w, lon_w = FRAME.to_geo(*np.asarray(rec["network"]["waypoints"])[4, :2])
    mx, my = moos_local(FRAME, lat_w, lon_w)
    assert np.hypot(mx - 8000.0, my - 7000.0) > 10.0


@pytest.mark.parametrize("dense", [False, True])
def test_qgc_plan_items(tmp_path, dense):
    rec = make_record()
    out = export_record(rec, "qgc", tmp_path / "m.plan", dense=dense, dense_tolerance_m=0)
    plan = json.loads(out.read_text())
    assert plan["fileType"] == "Plan" and plan["version"] == 1 and plan["groundStation"] == "QGroundControl"
    assert plan["geoFence"]["polygons"] == [] and plan["geoFence"]["circles"] == []
    assert plan["rallyPoints"]["points"] == []
    ms = plan["mission"]
    assert ms["version"] == 2 and ms["firmwareType"] == 3 and ms["vehicleType"] == 12
    assert ms["cruiseSpeed"] == 2.5
    items = ms["items"]
    assert all(i["type"] == "SimpleItem" and i["command"] == 16 and i["frame"] == 3 for i in items)
    assert [i["doJumpId"] for i in items] == list(range(1, len(items) + 1))
    p = np.array([i["params"] for i in items], dtype=object)
    assert all(v is None for v in p[:, 3])  # yaw: unchanged
    lat, lon, alt = p[:, 4].astype(float), p[:, 5].astype(float), p[:, 6].astype(float)
    want = route_xyz(rec, dense)
    assert np.abs(geo_to_local(lat, lon) - want[:, :2]).max() < 1.0
    assert np.allclose(alt, -want[:, 2]) and np.all(alt <= 0)  # depth as negative altitude
    home = ms["plannedHomePosition"]
    assert np.abs(geo_to_local(home[0], home[1]) - want[0, :2]).max() < 1.0 and home[2] == 0


def test_geojson_path_and_waypoints_round_trip_to_a_centimetre(tmp_path):
    rec = make_record()
    out = export_record(rec, "geojson", tmp_path / "m.geojson")
    doc = json.loads(out.read_text())
    assert doc["type"] == "FeatureCollection"
    line = [f for f in doc["features"] if f["geometry"]["type"] == "LineString"]
    points = [f for f in doc["features"] if f["geometry"]["type"] == "Point"]
    assert len(line) == 1 and len(points) == len(rec["network"]["waypoints"])
    c = np.array(line[0]["geometry"]["coordinates"])
    want = route_xyz(rec, True)  # the flown path samples, joints not repeated
    assert c.shape == want.shape
    assert np.abs(geo_to_local(c[:, 1], c[:, 0]) - want[:, :2]).max() < 0.01
    assert np.allclose(c[:, 2], -want[:, 2])
    wps = np.asarray(rec["network"]["waypoints"])
    pc = np.array([f["geometry"]["coordinates"] for f in points])
    assert np.abs(geo_to_local(pc[:, 1], pc[:, 0]) - wps[:, :2]).max() < 0.01
    props = {f["properties"]["number"]: f["properties"] for f in points}
    assert props[1]["depth_m"] == 5.0 and props[1]["visited"] and not props[4]["visited"]
    assert props[1]["tasks"] == [{"edge": [1, 3], "weight": 5.0, "done": True}]
    assert props[5]["tasks"] == [{"edge": [4, 5], "weight": 3.0, "done": False}]
    # the export reads back as a survey (the flown path is skipped)
    from models.survey import read_survey

    s = read_survey(out)
    assert len(s.waypoints) == 5 and np.allclose([w.depth for w in s.waypoints], wps[:, 2])


def test_kml_parses_with_etree(tmp_path):
    rec = make_record()
    out = export_record(rec, "kml", tmp_path / "m.kml")
    root = ET.parse(out).getroot()
    assert root.tag == f"{KML}kml"
    line = root.find(f".//{KML}LineString")
    assert line.find(f"{KML}altitudeMode").text == "absolute"
    c = np.array([[float(v) for v in t.split(",")] for t in line.find(f"{KML}coordinates").text.split()])
    want = route_xyz(rec, True)
    assert np.abs(geo_to_local(c[:, 1], c[:, 0]) - want[:, :2]).max() < 1.0
    assert np.allclose(c[:, 2], -want[:, 2])
    marks = root.findall(f".//{KML}Folder/{KML}Placemark")
    assert len(marks) == 5
    pc = np.array([[float(v) for v in m.find(f".//{KML}coordinates").text.split(",")] for m in marks])
    assert np.abs(geo_to_local(pc[:, 1], pc[:, 0]) - np.asarray(rec["network"]["waypoints"])[:, :2]).max() < 1.0
    assert "1-3 weight 5 (done)" in marks[0].find(f"{KML}description").text


def test_dense_routes_are_thinned_within_the_tolerance(tmp_path):
    from mission.export import simplify

    rec = make_record()
    rec["legs"][1]["path"] = np.linspace(rec["legs"][1]["path"][0], rec["legs"][1]["path"][-1], 50).tolist()
    plan = json.loads(export_record(rec, "qgc", tmp_path / "m.plan", dense=True, dense_tolerance_m=1.0).read_text())
    lat = [i["params"][4] for i in plan["mission"]["items"]]
    lon = [i["params"][5] for i in plan["mission"]["items"]]
    got = geo_to_local(lat, lon)
    full = route_xyz(rec, True)
    assert len(got) < len(full) - 48  # the straight leg became one segment
    # every flown sample lies within ~1 m of the exported polyline
    seg_a, seg_b = got[:-1], got[1:]
    for q in full[:, :2]:
        t = np.clip(np.sum((q - seg_a) * (seg_b - seg_a), 1) / np.sum((seg_b - seg_a) ** 2, 1).clip(1e-12), 0, 1)
        assert np.min(np.linalg.norm(seg_a + t[:, None] * (seg_b - seg_a) - q, axis=1)) < 1.05
    # the waypoints are kept exactly
    wps = np.asarray(rec["network"]["waypoints"])[np.asarray(rec["flown_sequence"]) - 1]
    assert all(np.min(np.linalg.norm(got - w[:2], axis=1)) < 0.01 for w in wps)
    zig = np.array([[0, 0, 0], [1, 0.5, 0], [2, 0, 0], [3, 5, 0], [4, 0, 0.0]])
    assert np.array_equal(simplify(zig, 1.0), zig[[0, 2, 3, 4]])


def test_latlon_local_latlon_round_trip_to_a_centimetre():
    rng = np.random.default_rng(0)
    lat = ORIGIN[0] + rng.uniform(-0.2, 0.2, 200)
    lon = ORIGIN[1] + rng.uniform(-0.2, 0.2, 200)
    x, y = FRAME.to_local(lat, lon)
    lat2, lon2 = FRAME.to_geo(x, y)
    err_m = np.hypot((lat2 - lat) * 111_320, (lon2 - lon) * 111_320 * np.cos(np.radians(lat)))
    assert err_m.max() < 0.01
    mx, my = moos_local(FRAME, lat, lon)
    lat3, lon3 = moos_to_geo(FRAME, mx, my)
    assert np.hypot((lat3 - lat) * 111_320, (lon3 - lon) * 111_320 * np.cos(np.radians(lat))).max() < 0.01


def test_planned_sequence_when_nothing_was_flown(tmp_path):
    rec = make_record()
    del rec["flown_sequence"]
    plan = json.loads(export_record(rec, "qgc", tmp_path / "m.plan").read_text())
    lat = [i["params"][4] for i in plan["mission"]["items"]]
    lon = [i["params"][5] for i in plan["mission"]["items"]]
    wps = np.asarray(rec["network"]["waypoints"])[np.array([3, 2, 5]) - 1]
    assert np.abs(geo_to_local(lat, lon) - wps[:, :2]).max() < 1.0


def test_bad_records_and_formats(tmp_path):
    with pytest.raises(ValueError, match="unknown export format"):
        export_record(make_record(), "gpx", tmp_path / "x")
    rec = make_record()
    del rec["frame"]
    with pytest.raises(ExportError, match="origin_lat"):
        export_record(rec, "geojson", tmp_path / "x.geojson")
    rec = make_record()
    rec["flown_sequence"] = [1, 9]
    with pytest.raises(ExportError, match="not in 1..5"):
        export_record(rec, "kml", tmp_path / "x.kml")
    rec = make_record()
    for leg in rec["legs"]:
        leg["path"] = []
    with pytest.raises(ExportError, match="path samples"):
        export_record(rec, "moos", tmp_path / "x.bhv", dense=True)
    export_record(rec, "geojson", tmp_path / "straight.geojson")  # no paths: straight lines through the route


def args(**kw):
    return types.SimpleNamespace(**{"out": None, "dense": False, **kw})


def test_export_command(tmp_path, capsys):
    rec_path = tmp_path / "run" / "record.json"
    rec_path.parent.mkdir()
    rec_path.write_text(json.dumps(make_record()))
    for fmt in FORMATS:
        assert export_command(args(record=str(rec_path), format=fmt)) == 0
        assert default_path(rec_path, fmt).is_file()
        assert default_path(rec_path, fmt).suffix == EXTENSIONS[fmt]
    assert (tmp_path / "run" / "record.moos_origin").is_file()
    assert "record.plan" in capsys.readouterr().out
    assert export_command(args(record=str(rec_path), format="kml", out=str(tmp_path / "o.kml"))) == 0
    assert (tmp_path / "o.kml").is_file()
    with pytest.raises(InputError, match="unknown export format"):
        export_command(args(record=str(rec_path), format="shp"))
    with pytest.raises(InputError, match="not found"):
        export_command(args(record=str(tmp_path / "none.json"), format="kml"))
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(InputError, match="JSON"):
        export_command(args(record=str(tmp_path / "bad.json"), format="kml"))
    (tmp_path / "empty.json").write_text("{}")
    with pytest.raises(InputError, match="origin_lat"):
        export_command(args(record=str(tmp_path / "empty.json"), format="qgc"))


def test_a_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    out = tmp_path / "m.geojson"
    out.write_text("previous version")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(mission.io.os, "replace", broken_replace)
    for fmt, name in (("geojson", "m.geojson"), ("kml", "new.kml"), ("qgc", "new.plan"), ("moos", "new.bhv")):
        with pytest.raises(OSError, match="disk full"):
            export_record(make_record(), fmt, tmp_path / name)
    assert out.read_text() == "previous version"  # the old file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.geojson"]  # no partial or temporary files
