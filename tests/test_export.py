"""Exports of a mission record: each format is written, parsed back (MOOS text,
QGC JSON, GeoJSON, KML through xml.etree) and its coordinates projected back
and compared with the record to a metre (a centimetre for the lat/lon round
trip); the flown path thinned within the tolerance and still passing the path
verdict; --waypoints-only; the CLI hook and its file names; atomic writes."""
import json
import re
import types
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import mission.io
from models.errors import InputError
from mission.export_command import export_command
from mission.exporters import EXTENSIONS, FORMATS, ExportError, ExportOptions, default_path, export_files, export_record
from mission.exporters.moos import moos_local, moos_to_geo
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
    out = export_record(rec, "moos", tmp_path / "mission.moos", scenario=None, waypoints_only=not dense, tolerance_m=0)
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
        # BHV_ConstantDepth's duration defaults to 0: without a limit it completes on its first tick and the
        # helm has no depth decision (MissingDecVars:depth, the vehicle never leaves)
        assert d["duration"] == ["no-time-limit"]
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
    out = export_record(rec, "qgc", tmp_path / "m.plan", scenario=None, waypoints_only=not dense, tolerance_m=0)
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
    out = export_record(rec, "geojson", tmp_path / "m.geojson", scenario=None, tolerance_m=0)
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
    out = export_record(rec, "kml", tmp_path / "m.kml", scenario=None, tolerance_m=0)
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
    from mission.exporters import simplify

    rec = make_record()
    rec["legs"][1]["path"] = np.linspace(rec["legs"][1]["path"][0], rec["legs"][1]["path"][-1], 50).tolist()
    rec["legs"][1]["times"] = np.linspace(1000, 2000, 50).tolist()
    plan = json.loads(export_record(rec, "qgc", tmp_path / "m.plan", scenario=None, tolerance_m=1.0).read_text())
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
    plan = json.loads(export_record(rec, "qgc", tmp_path / "m.plan", waypoints_only=True).read_text())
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
        export_record(rec, "geojson", tmp_path / "x.geojson", scenario=None)
    rec = make_record()
    rec["flown_sequence"] = [1, 9]
    with pytest.raises(ExportError, match="not in 1..5"):
        export_record(rec, "kml", tmp_path / "x.kml", scenario=None)
    with pytest.raises(ExportError, match="scenario"):  # the verdict needs the world; this record names none
        export_record(make_record(), "kml", tmp_path / "x.kml")
    rec = make_record()
    for leg in rec["legs"]:
        leg["path"] = []
    with pytest.raises(ExportError, match="path samples.*--waypoints-only"):
        export_record(rec, "moos", tmp_path / "x.bhv")
    export_record(rec, "geojson", tmp_path / "straight.geojson", waypoints_only=True)  # straight lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["straight.geojson"]


def args(**kw):
    return types.SimpleNamespace(**{"out": None, "waypoints_only": False, "tolerance": None, "scenario": None, **kw})


def record_with_scenario(tmp_path, **extra):
    """The test record with a scenario file that rebuilds its world (same
    frame and waypoints; a static obstacle beside leg 3-2)."""
    rec = make_record()
    wps = rec["network"]["waypoints"]
    scen = tmp_path / "scen.toml"
    scen.write_text(f"""seed = 7
[area]
x = [-5000, 10000]
y = [-2000, 9000]
origin_lat = {ORIGIN[0]}
origin_lon = {ORIGIN[1]}
[network]
positions = {json.dumps(wps)}
[mission]
start = 1
end = 5
{extra.get("obstacles", "")}
""")
    rec["scenario"] = str(scen)
    rec["seed"] = 7
    return rec, scen


def test_export_command(tmp_path, capsys):
    rec, _ = record_with_scenario(tmp_path)
    rec_path = tmp_path / "run" / "record.json"
    rec_path.parent.mkdir()
    rec_path.write_text(json.dumps(rec))
    for fmt in FORMATS:
        assert export_command(args(record=str(rec_path), format=fmt)) == 0
        assert default_path(rec_path, fmt) == rec_path.parent / f"mission{EXTENSIONS[fmt]}"
        assert default_path(rec_path, fmt).is_file()
    assert (tmp_path / "run" / "mission.moos_origin").is_file()
    out = capsys.readouterr().out
    assert "mission.plan" in out and "3/3 legs checked" in out
    assert export_command(args(record=str(rec_path), format="kml", out=str(tmp_path / "o.kml"))) == 0
    assert (tmp_path / "o.kml").is_file()
    with pytest.raises(InputError, match="unknown export format"):
        export_command(args(record=str(rec_path), format="shp"))
    with pytest.raises(InputError, match="--tolerance"):
        export_command(args(record=str(rec_path), format="kml", tolerance=float("nan")))
    with pytest.raises(InputError, match="not found"):
        export_command(args(record=str(tmp_path / "none.json"), format="kml"))
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(InputError, match="JSON"):
        export_command(args(record=str(tmp_path / "bad.json"), format="kml"))
    (tmp_path / "empty.json").write_text("{}")
    with pytest.raises(InputError, match="origin_lat"):
        export_command(args(record=str(tmp_path / "empty.json"), format="qgc"))
    other = make_record()
    other["scenario"] = "elsewhere.toml"
    (tmp_path / "other.json").write_text(json.dumps(other))
    with pytest.raises(InputError, match="--scenario FILE"):
        export_command(args(record=str(tmp_path / "other.json"), format="qgc"))
    # --scenario points at the world; a scenario whose waypoints differ is refused
    assert export_command(args(record=str(tmp_path / "other.json"), format="qgc", scenario=rec["scenario"])) == 0
    (tmp_path / "wrong.toml").write_text("[network]\npositions = [[0, 0, 5], [100, 0, 5]]\n")
    with pytest.raises(InputError, match="does not match the record"):
        export_command(args(record=str(tmp_path / "other.json"), format="qgc", scenario=str(tmp_path / "wrong.toml")))


def _polyline_distance(q, poly):
    a, b = poly[:-1], poly[1:]
    t = np.clip(np.sum((q - a) * (b - a), 1) / np.sum((b - a) ** 2, 1).clip(1e-12), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * (b - a) - q, axis=1)))


def test_thinned_path_keeps_the_verdict_and_the_tolerance(tmp_path):
    """Leg 3-2 bows around a static obstacle on its straight line with 9 m to
    spare; a 120 m tolerance alone would straighten it through the obstacle;
    the verdict puts points back, and the exported polyline (parsed back) is
    valid and within 120 m of every flown sample."""
    from mission.exporters.thinning import scenario_problems, thin_path
    from models.scenario import load_scenario
    from planners.path.evaluation import path_result

    rec, scen_path = record_with_scenario(tmp_path, obstacles="[[obstacles]]\nx = 3250\ny = 3500\nz = 27.5\n"
                                                              "radius = 80\nsigma = 0\n")
    leg = rec["legs"][1]  # waypoint 3 (2500, 6000, 35) -> 2 (4000, 1000, 20)
    a, b = np.array([2500.0, 6000, 35]), np.array([4000.0, 1000, 20])
    s = np.linspace(0, 1, 120)[:, None]
    straight = a * (1 - s) + b * s
    centre = np.array([3250.0, 3500, 27.5])  # on the straight line, half way
    reach = 80 + 10 + 9  # radius + clearance (LOP-P: 10 m) + 9 m to spare
    side = np.array([5000.0, 1500.0]) / np.hypot(5000.0, 1500.0)  # normal to the line
    dist = np.linalg.norm(straight[:, :2] - centre[:2], axis=1)
    push = np.sqrt(np.clip(reach ** 2 - dist ** 2, 0, None))[:, None] * side
    path = straight.copy()
    path[:, :2] += push
    leg["path"] = path.tolist()
    leg["times"] = np.linspace(1000, 3200, len(path)).tolist()
    scen = load_scenario(scen_path).with_seed(7)
    problem = scenario_problems(scen)(path, 1000.0)
    assert path_result(problem, path).valid  # the flown leg itself is valid
    blind = thin_path(path, 120.0)
    assert not path_result(problem, blind.points).valid  # thinning alone cuts into the clearance
    paths, route = export_files(rec, "qgc", tmp_path / "m.plan", scenario=scen, options=ExportOptions(tolerance_m=120))
    assert route.added_back > 0 and route.verdict[1] == "valid"
    items = json.loads(paths[0].read_text())["mission"]["items"]
    lat = np.array([i["params"][4] for i in items])
    lon = np.array([i["params"][5] for i in items])
    depth = -np.array([i["params"][6] for i in items])
    xy = geo_to_local(lat, lon)
    pts = np.column_stack([xy, depth])
    # the points of leg 3-2: from waypoint 3 to waypoint 2
    k3 = int(np.argmin(np.linalg.norm(pts - a, axis=1)))
    k2 = int(np.argmin(np.linalg.norm(pts - b, axis=1)))
    exported = pts[k3:k2 + 1]
    assert np.allclose(exported[0], a, atol=0.5) and np.allclose(exported[-1], b, atol=0.5)
    assert path_result(problem, exported).valid
    assert max(_polyline_distance(q, exported) for q in path) <= 120.0 + 0.5
    assert len(exported) < len(path) / 4  # still thinned


def test_waypoints_only_is_the_old_behaviour(tmp_path):
    rec = make_record()
    plan = json.loads(export_record(rec, "qgc", tmp_path / "m.plan", waypoints_only=True).read_text())
    lat = [i["params"][4] for i in plan["mission"]["items"]]
    lon = [i["params"][5] for i in plan["mission"]["items"]]
    assert np.abs(geo_to_local(lat, lon) - route_xyz(rec, dense=False)[:, :2]).max() < 1.0


def test_moos_long_origin_is_normalised():
    from mission.exporters.common import mission_from_record
    from mission.exporters.moos import origin_text

    rec = make_record()
    rec["frame"]["origin_lon"] = 200.0
    assert "LongOrigin = -160.0" in origin_text(mission_from_record(rec))


def test_run_export_and_export_write_the_same_files(tmp_path, capsys):
    from synchron.cli import main

    rec, scen = record_with_scenario(tmp_path)
    scen.write_text(scen.read_text() + '[planners]\nroute = "greedy"\npath = "straight"\n[current]\nkind = "uniform"\n'
                    "u = 0.2\n")
    out = tmp_path / "run"
    assert main(["run", str(scen), "--out", str(out), "--no-plots", "--quiet", "--export", "qgc",
                 "--export", "moos"]) in (0, 1)
    first = {p: (out / p).read_bytes() for p in ("mission.plan", "mission.bhv", "mission.moos_origin")}
    for fmt in ("qgc", "moos"):
        assert main(["export", str(out / "record.json"), "--format", fmt]) == 0
    assert {p: (out / p).read_bytes() for p in first} == first
    capsys.readouterr()


def test_a_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    out = tmp_path / "m.geojson"
    out.write_text("previous version")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(mission.io.os, "replace", broken_replace)
    for fmt, name in (("geojson", "m.geojson"), ("kml", "new.kml"), ("qgc", "new.plan"), ("moos", "new.bhv")):
        with pytest.raises(OSError, match="disk full"):
            export_record(make_record(), fmt, tmp_path / name, scenario=None)
    assert out.read_text() == "previous version"  # the old file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.geojson"]  # no partial or temporary files
