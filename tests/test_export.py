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
from mission.export_command import export_command
from mission.exporters import (
    EXTENSIONS,
    FORMATS,
    ExportError,
    ExportOptions,
    default_path,
    export_files,
    export_record,
)
from mission.exporters.moos import moos_local, moos_to_geo
from models.errors import InputError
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


def moos_blocks(tmp_path, dense, **options):
    """Export the test record as MOOS; returns (blocks, text, origin (lat, lon))."""
    rec = make_record()
    out = export_record(rec, "moos", tmp_path / "mission.moos", scenario=None, waypoints_only=not dense,
                        **{"tolerance_m": 0, **options})
    assert out.name == "mission.bhv"  # the generic name gets the real extension
    text = out.read_text()
    origin = (tmp_path / "mission.moos_origin").read_text()
    lat0 = float(re.search(r"^LatOrigin\s*=\s*(\S+)", origin, re.M).group(1))
    lon0 = float(re.search(r"^LongOrigin\s*=\s*(\S+)", origin, re.M).group(1))
    return parse_bhv(text), text, (lat0, lon0)


def _points(block):
    return np.array([[float(v) for v in p.split(",")] for p in block["points"][0].split(":")])


@pytest.mark.parametrize("dense", [False, True])
def test_moos_legs_hand_over_without_a_gap(tmp_path, dense):
    """Leg k flies while leg k-1's index has reached its points and its own
    has not; it flies on to leg k+1's first point, so the helm always has a
    course decision; the depth behaviours have a duration (a ConstantDepth
    without one completes on its first tick: MissingDecVars:depth)."""
    blocks, text, origin = moos_blocks(tmp_path, dense)
    rec = make_record()
    assert origin == ORIGIN
    n = len(rec["legs"])
    header = " ".join(ln[2:].strip() for ln in text.splitlines() if ln.startswith("//"))
    assert f"synchron mission export: {n + 1} legs (waypoint behaviours) = 1 lead-in + {n} " in header
    assert f"legs 2-{n + 1} are the record's legs 1-{n} in order" in header
    assert "initialize SYNCHRON_LEG = 1" in text and "initialize DEPLOY = false" in text
    wpt = [b for b in blocks if b["kind"] == "BHV_Waypoint"]
    dep = [b for b in blocks if b["kind"] == "BHV_ConstantDepth"]
    end = [b for b in blocks if b["kind"] == "BHV_StationKeep"]
    assert len(wpt) == len(rec["legs"]) + 1 and len(end) == 1 and len(dep) >= len(wpt)
    for k, b in enumerate(wpt, start=1):
        pts = _points(b)
        n = len(pts) - 1  # the last point is the next leg's first: where this leg hands over
        assert f"SYNCHRON_WPT_{k:03d} < {n}" in b["condition"] and "DEPLOY = true" in b["condition"]
        assert b["runflag"] == [f"SYNCHRON_LEG = {k}"] and b["wpt_index_var"] == [f"SYNCHRON_WPT_{k:03d}"]
        assert b["runxflag"] == [f"SYNCHRON_TOGO_{k:03d} = $[ALL_DIST_TOGO]"]
        assert b["lead_to_start"] == ["true"] and b["capture_line"] == ["true"] and b["lead"] == ["8"]
        assert b["speed"] == ["2.500"] and b["capture_radius"] == ["5"] and b["slip_radius"] == ["15"]
        if k < len(wpt):
            nxt = wpt[k]
            assert f"SYNCHRON_WPT_{k:03d} = {n}" in nxt["condition"]
            assert np.allclose(pts[-1], _points(nxt)[0])
        else:
            assert f"SYNCHRON_WPT_{k:03d} = {n}" in end[0]["condition"]
    assert end[0]["runflag"] == ["SYNCHRON_DONE = true"]
    assert all(d["duration"] == ["no-time-limit"] for d in dep)
    assert f"initialize SYNCHRON_TOGO_{len(wpt):03d} = 1000000000" in text  # a double: the bands compare numbers


@pytest.mark.parametrize("dense", [False, True])
def test_moos_points_reproject_to_the_route(tmp_path, dense):
    """The points are the route's in MOOS's UTM-based local grid (not
    synchron's origin-centred TM: the export re-projects); corners a vehicle
    cannot turn are rounded, passing within the capture radius of the
    waypoint that ends each leg, and never far from the planned path."""
    blocks, _, origin = moos_blocks(tmp_path, dense)
    rec = make_record()
    wpt = [b for b in blocks if b["kind"] == "BHV_Waypoint"]
    frame = LocalFrame(*origin)
    ends = np.asarray(rec["network"]["waypoints"])[np.asarray(rec["flown_sequence"]) - 1]
    plan = route_xyz(rec, dense)
    for k, b in enumerate(wpt):
        pts = _points(b)[:-1]
        lat, lon = moos_to_geo(frame, pts[:, 0], pts[:, 1])
        local = geo_to_local(lat, lon)
        assert np.hypot(*(local[-1] - ends[k, :2])) <= 5.0  # the leg ends at its waypoint
        assert max(_polyline_distance(np.r_[q, 0.0], np.column_stack([plan[:, :2], 0 * plan[:, 0]]))
                   for q in local) < 20.0
    lat_w, lon_w = FRAME.to_geo(*np.asarray(rec["network"]["waypoints"])[4, :2])
    mx, my = moos_local(FRAME, lat_w, lon_w)
    assert np.hypot(mx - 8000.0, my - 7000.0) > 10.0


def test_moos_depth_bands_follow_the_planned_depth(tmp_path):
    """Each leg's depth bands partition its distance to go, step by at most
    depth_step_m and stay within the leg's planned depths."""
    from mission.exporters.common import ExportOptions

    blocks, _, _ = moos_blocks(tmp_path, dense=True)
    rec = make_record()
    for k, leg in enumerate(rec["legs"], start=2):
        bands = [d for d in blocks if d["kind"] == "BHV_ConstantDepth" and f"SYNCHRON_LEG = {k}" in d["condition"]]
        hi = [next((float(c.split("<=")[1]) for c in d["condition"] if "<=" in c), np.inf) for d in bands]
        lo = [next((float(c.split(">")[1]) for c in d["condition"] if ">" in c), -np.inf) for d in bands]
        assert hi[0] == np.inf and lo[-1] == -np.inf and np.allclose(lo[:-1], hi[1:])  # a partition
        depth = np.array([float(d["depth"][0]) for d in bands])
        z = np.asarray(leg["path"])[:, 2]
        assert np.all(np.abs(np.diff(depth)) <= ExportOptions().depth_step_m + 0.05)
        assert z.min() - 0.01 <= depth.min() and depth.max() <= z.max() + 0.01
        assert len(bands) >= abs(z[-1] - z[0]) / ExportOptions().depth_step_m  # the profile is carried


def test_depth_bands_hold_the_depth_one_lead_ahead():
    """On a leg whose depth changes linearly along its track, the band holding
    at a distance to go d commands the planned depth at d - lead (to half a step)."""
    from mission.exporters.moos_legs import depth_bands, distance_to_go

    s = np.linspace(0.0, 400.0, 201)
    profile = np.column_stack([s, 0.3 * np.sin(s / 50.0), 10.0 + 0.25 * s])  # 14 deg down, gently weaving
    xy = profile[[0, 100, 200], :2] + 1000.0  # a thinned polyline in another frame (shifted)
    togo = distance_to_go(profile, xy, [(0, 0), (1, 100), (2, 200)])
    assert togo[0] == pytest.approx(np.hypot(*np.diff(xy, axis=0).T).sum()) and togo[-1] == 0.0
    assert np.all(np.diff(togo) < 0)
    bands = depth_bands(togo, profile[:, 2], step_m=1.0, lead_m=10.0)
    for d in (350.0, 200.0, 55.0, 12.0):
        band = next(b for b in bands if (b.lo is None or b.lo < d) and (b.hi is None or d <= b.hi))
        want = np.interp(-(d - 10.0), -togo, profile[:, 2])
        assert abs(band.depth - want) <= 0.5 + 0.15
    assert bands[-1].depth == pytest.approx(profile[-1, 2], abs=0.5)


def test_moos_mission_is_a_plain_moos_file(tmp_path):
    """moos-mission: a .moos file pAntler reads without nsplug, configured
    from the record's vehicle, beside the .bhv."""
    from mission.moos.mission_file import PITCH_MARGIN_DEG

    rec = make_record()
    rec["vehicle"].update(max_yaw_rate_deg_s=10.0, depth_range=[0.0, 80.0])
    out = export_record(rec, "moos-mission", tmp_path / "mission.moos-mission", scenario=None)
    assert out.name == "mission.moos" and (tmp_path / "mission.bhv").is_file()
    text = out.read_text()
    assert "#include" not in text and "$(" not in text  # nothing for nsplug
    glob = dict(re.findall(r"^(\w+)\s*=\s*(.+?)\s*$", text.split("ProcessConfig")[0], re.M))
    assert glob["ServerHost"] == "localhost" and glob["ServerPort"] == "9000" and glob["MOOSTimeWarp"] == "20"
    assert (float(glob["LatOrigin"]), float(glob["LongOrigin"])) == ORIGIN
    blocks = dict(re.findall(r"ProcessConfig\s*=\s*(\w+)\s*\{(.*?)\}", text, re.S))
    runs = re.findall(r"Run\s*=\s*(\w+)", blocks["ANTLER"])
    assert runs == ["MOOSDB", "pLogger", "uSimMarineV22", "pMarinePIDV22", "pHelmIvP", "pNodeReporter", "uTimerScript"]
    conf = {app: dict((k.lower(), v) for k, v in re.findall(r"^\s*(\w+)\s*=\s*(.+?)\s*$", body, re.M))
            for app, body in blocks.items()}
    assert conf["pHelmIvP"]["behaviors"] == "mission.bhv"
    assert float(conf["pMarinePIDV22"]["maxpitch"]) == 20 - PITCH_MARGIN_DEG
    sim = conf["uSimMarineV22"]
    # full rudder (100 %) at cruise thrust (50 %) turns at the vehicle's 10 deg/s: turn_rate x 2.5 / 5
    assert float(sim["turn_rate"]) * 2.5 / 5.0 == pytest.approx(10.0)
    assert float(sim["thrust_factor"]) * 2.5 == pytest.approx(50.0) and sim["turn_spd_loss"] == "0"
    start = dict(kv.split("=") for kv in sim["start_pos"].replace(" ", "").split(","))
    first = _points(parse_bhv((tmp_path / "mission.bhv").read_text())[0])[0]
    assert np.allclose([float(start["x"]), float(start["y"])], first, atol=0.01)
    assert float(start["depth"]) == pytest.approx(5.0)
    assert "domain    = course:0:359:360" in blocks["pHelmIvP"] and "depth:0:80:321" in blocks["pHelmIvP"]
    assert "var=DEPLOY, val=true" in blocks["uTimerScript"]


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
    scen.write_text(f"""base = "none"
seed = 7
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
        with pytest.raises(mission.io.OutputError, match=f"^cannot write {tmp_path / name}: disk full"):
            export_record(make_record(), fmt, tmp_path / name, scenario=None)
    assert out.read_text() == "previous version"  # the old file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.geojson"]  # no partial or temporary files


@pytest.mark.parametrize("turn_deg", [60.0, 119.0, 130.0, -150.0])
def test_corner_turn_is_flyable_and_stays_near_the_corner(turn_deg):
    """A corner manoeuvre is made of arcs of the given radius (no tighter
    turn), leaves the incoming line and joins the outgoing one heading along
    it, passes within the capture radius of the corner, and stays within the
    deviation its search reports (about R (1 - cos(theta / 2)) or less)."""
    from mission.exporters.moos_turns import corner_turn

    R, c = 16.0, 5.0
    th = np.radians(turn_deg)
    u_in, u_out = np.array([0.0, 1.0]), np.array([-np.sin(th), np.cos(th)])  # heading north, turning by th
    P, ic, turn = corner_turn(u_in, u_out, R, c, 200.0, 200.0)
    assert np.hypot(*P[ic]) <= c + 1e-6
    d = np.diff(P, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    step = np.hypot(*d.T)
    assert np.all(np.abs(np.diff(heading)) <= 0.5 * (step[1:] + step[:-1]) / R * 1.05 + 1e-9)  # radius >= R
    assert abs(P[0] @ np.array([u_in[1], -u_in[0]])) < 1e-6 and P[0] @ u_in < 0   # starts on the incoming line
    end_off = P[-1, 0] * u_out[1] - P[-1, 1] * u_out[0]
    assert abs(end_off) < 0.05 * R and P[-1] @ u_out > 0                          # ends on the outgoing line
    assert abs((heading[-1] - heading[0]) - th) < step.max() / R + 0.01              # heading along it (chords)
    lines = [np.array([[0.0, 0.0, 0.0], [*(-400 * u_in), 0.0]]), np.array([[0.0, 0.0, 0.0], [*(400 * u_out), 0.0]])]
    worst = max(min(_polyline_distance(np.r_[q, 0.0], ln) for ln in lines) for q in P)
    assert worst <= turn.deviation * R + 0.05
    assert worst <= R * (1 - np.cos(th / 2)) + 0.5


def test_thinning_keeps_points_apart():
    """No two thinned points closer than the spacing (a waypoint behaviour
    would capture the next inside its radius), a leg shorter than it keeps
    its ends, and the tolerance still holds where the spacing allows it."""
    from mission.exporters.thinning import thin_path

    t = np.linspace(0.0, np.pi, 400)
    arc = np.column_stack([15.0 * np.cos(t), 15.0 * np.sin(t), np.full_like(t, 10.0)])  # a tight U-turn
    S = np.vstack([np.column_stack([np.full(50, 15.0), np.linspace(-200, -0.5, 50), np.full(50, 10.0)]), arc])
    for spacing in (0.0, 5.0, 12.0):
        th = thin_path(S, 0.5, min_spacing_m=spacing)
        gaps = np.hypot(*np.diff(th.points[:, :2], axis=0).T)
        assert gaps.min() >= spacing - 1e-9
        assert np.allclose(th.points[[0, -1]], S[[0, -1]])
    assert thin_path(S, 0.5, min_spacing_m=5.0).max_deviation_m <= 0.5  # 5 m chords of a 15 m arc sag 0.2 m
    short = thin_path(S[-5:], 0.5, min_spacing_m=5.0)
    assert len(short.points) == 2
