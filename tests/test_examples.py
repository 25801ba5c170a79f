"""The scenario files in examples/ run end to end, as the README runs them
(with a smaller planner budget: fewer firefly iterations), and produce their
outputs; each test checks what its example is there to show."""
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from models.scenario import load_scenario
from synchron.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FIREFLY = "firefly:iterations=20,fireflies=24"  # the examples' planner, on a smaller work budget


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_every_example_has_a_header_a_readme_line_and_a_test():
    readme = (EXAMPLES.parent / "README.md").read_text()
    here = Path(__file__).read_text()
    for f in sorted(EXAMPLES.glob("*.toml")):
        head = f.read_text().splitlines()[0]
        assert head.startswith("# ") and len(head) > 20, f"{f.name} needs a comment header saying what it shows"
        assert f"examples/{f.name}" in readme, f"README has no line running {f.name}"
        assert f'"{f.name}"' in here, f"no test runs {f.name}"
        load_scenario(f)  # valid


def _leg(capsys, tmp_path, name):
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "path", EXAMPLES / name, "--planner", FIREFLY, "--time-budget", 120,
                            "--out", out, "--json")
    assert code == 0, err
    d = json.loads(stdout)
    assert d["valid"] and d["violation"] == 0.0
    rows = list(csv.DictReader((out / "leg.csv").open()))
    assert len(rows) == len(d["samples"]) > 10
    assert [float(r["x_m"]) for r in rows] == pytest.approx([s["x_m"] for s in d["samples"]], abs=1e-3)
    frame = load_scenario(EXAMPLES / name).frame()
    x, y = frame.to_local(np.array([float(r["lat_deg"]) for r in rows]), np.array([float(r["lon_deg"]) for r in rows]))
    assert np.abs(x - [float(r["x_m"]) for r in rows]).max() < 0.01  # lat/lon and local agree to a centimetre
    gj = json.loads((out / "leg.geojson").read_text())
    line = gj["features"][0]
    assert line["geometry"]["type"] == "LineString" and len(line["geometry"]["coordinates"]) == len(rows)
    assert line["properties"]["travel_time_s"] == pytest.approx(d["travel_time_s"])
    assert (out / "leg.png").stat().st_size > 20_000
    return d, np.array([[s["x_m"], s["y_m"], s["depth_m"]] for s in d["samples"]])


def test_open_water_leg(capsys, tmp_path):
    d, P = _leg(capsys, tmp_path, "open_water_leg.toml")
    # riding the vortices beats the straight line (which also passes an obstacle)
    code, stdout, _ = run(capsys, "path", EXAMPLES / "open_water_leg.toml", "--planner", "straight", "--json")
    straight = json.loads(stdout)
    assert d["travel_time_s"] < straight["travel_time_s"]


def test_gulf_coastal_leg(capsys, tmp_path):
    d, P = _leg(capsys, tmp_path, "gulf_coastal_leg.toml")
    terrain = load_scenario(EXAMPLES / "gulf_coastal_leg.toml").terrain()
    start, goal = np.array(d["start"]), np.array(d["goal"])
    assert terrain.segment_hits_land(start[:2], goal[:2])  # the straight line crosses the headland
    assert not terrain.segment_hits_land(P[:-1, :2], P[1:, :2]).any()
    assert P[:, 0].max() > 5800  # rounds the headland's tip, east of x = 5.8 km


def test_survey_csv(capsys, tmp_path):
    out = tmp_path / "survey"
    code, stdout, err = run(capsys, "run", EXAMPLES / "survey_csv.toml", "--route", "greedy", "--path", FIREFLY,
                            "--out", out, "--export", "qgc", "--quiet")
    assert code == 0, err
    rec = json.loads((out / "record.json").read_text())
    assert rec["arrived"] and rec["collisions"] == 0
    rows = [r for r in csv.reader((EXAMPLES / "survey_waypoints.csv").open()) if r and not r[0].startswith("#")][1:]
    names = [r[0] for r in rows]
    assert rec["flown_sequence"][0] == names.index("dock") + 1
    assert rec["flown_sequence"][-1] == names.index("recovery") + 1
    frame = load_scenario(EXAMPLES / "survey_csv.toml").frame()
    x, y = frame.to_local(np.array([float(r[1]) for r in rows]), np.array([float(r[2]) for r in rows]))
    assert np.allclose(np.asarray(rec["network"]["waypoints"])[:, :2], np.column_stack([x, y]), atol=0.01)
    for f in ("mission.png", "time_management.png", "mission.plan"):
        assert (out / f).stat().st_size > 1000, f
    # the QGC plan follows the flown path: every flown sample within the 5 m thinning tolerance of it
    items = json.loads((out / "mission.plan").read_text())["mission"]["items"]
    px, py = frame.to_local(np.array([i["params"][4] for i in items]), np.array([i["params"][5] for i in items]))
    poly = np.column_stack([px, py])
    a, b = poly[:-1], poly[1:]
    for leg in rec["legs"]:
        for q in np.asarray(leg["path"])[:, :2]:
            t = np.clip(np.sum((q - a) * (b - a), 1) / np.sum((b - a) ** 2, 1).clip(1e-12), 0, 1)
            assert np.min(np.linalg.norm(a + t[:, None] * (b - a) - q, axis=1)) < 5.0 + 0.05
    assert "M_SEQ-1" in stdout


def test_bathymetry_mission(capsys, tmp_path):
    out = tmp_path / "seamount"
    code, stdout, err = run(capsys, "run", EXAMPLES / "bathymetry_mission.toml", "--route", "greedy",
                            "--path", FIREFLY, "--out", out, "--quiet")
    assert code == 0, err
    rec = json.loads((out / "record.json").read_text())
    scen = load_scenario(EXAMPLES / "bathymetry_mission.toml")
    bathy = scen.bathymetry()
    clearance = scen.config["bathymetry"]["clearance_m"]
    P = np.vstack([np.asarray(leg["path"]) for leg in rec["legs"]])
    floor = bathy.seafloor_depth(P[:, :2])
    assert np.min(floor - clearance - P[:, 2]) > -1.0  # never closer than the clearance to the sea floor (1 m slack)
    assert P[:, 2].min() < 30.0  # the seamount made the vehicle leave its 40 m working depth
    assert (out / "mission.png").stat().st_size > 1000


def test_netcdf_current_leg(capsys, tmp_path):
    d, P = _leg(capsys, tmp_path, "netcdf_current.toml")
    # the current is the file's, rotated to east/north: the field command reads the same value
    code, stdout, err = run(capsys, "field", EXAMPLES / "netcdf_current.toml", "--at", "20000,20000,1", "--json")
    assert code == 0, err
    f = json.loads(stdout)
    cur = f["current"]
    assert f["water"] and cur["known"] and 0.01 < math.hypot(cur["east_m_s"], cur["north_m_s"]) < 1.0
    scen = load_scenario(EXAMPLES / "netcdf_current.toml")
    c = scen.current().velocity(np.array([[20000.0, 20000.0, 1.0]]), 0.0)[0]
    assert (c[0], c[1]) == pytest.approx((cur["east_m_s"], cur["north_m_s"]), abs=1e-9)
    assert scen.terrain().has_land  # the file's mask is the coast
    assert not scen.terrain().is_land(P[:, :2]).any()


def test_survey_area_mission(capsys, tmp_path):
    out = tmp_path / "survey-areas"
    code, stdout, err = run(capsys, "run", EXAMPLES / "survey_area_mission.toml", "--path", FIREFLY, "--out", out,
                            "--export", "geojson", "--quiet", "--no-plots")
    assert code == 0, err
    rec = json.loads((out / "record.json").read_text())
    assert rec["arrived"] and rec["collisions"] == 0
    areas = rec["survey_areas"]
    assert [a["name"] for a in areas] == ["headland-bay", "islet-shoal", "offshore-patch"]
    assert areas[0]["water_m2"] < 0.85 * 900 * 600  # the bay's west side is land: clipped to the water
    assert len(areas[1]["patterns"]) > 1  # the islet splits the shoal's lines into cells
    patterns = [p for a in areas for p in a["patterns"]]
    flown = [p for p in patterns if p["flown_share"] > 0]
    assert 0 < len(flown) < len(patterns)  # the battery does not last for all: the route chose
    legs = [leg for leg in rec["legs"] if leg.get("survey")]
    assert len(legs) == len(flown) and all(leg["survey"]["flown_share"] > 0.999 for leg in legs)
    assert rec["survey_weight"] > 0 and rec["survey_weight"] == pytest.approx(sum(a["weight_collected"] for a in areas))
    # it prints which areas were surveyed, and marks the survey legs
    line = next(ln for ln in stdout.splitlines() if ln.startswith("survey areas:"))
    for a in areas:
        assert a["name"] in line
    assert stdout.count("  survey ") == len(legs)
    gj = json.loads((out / "mission.geojson").read_text())
    assert sum(f["properties"]["kind"] == "survey" for f in gj["features"]) == len(legs)
