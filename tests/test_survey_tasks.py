"""Survey areas as tasks: each pattern a survey edge of the operation network,
priced both ways by the shared verdict; the route over areas is the optimum
(checked by hand and against the MILP); a mission flies the patterns it chose,
covering the water, with 0 collisions in the truth; the exporters carry the
pattern; bad area keys exit 2 naming the key."""
import dataclasses
import itertools
import json
import math

import numpy as np
import pytest
import shapely

from mission.problems import route_problem_from_scenario
from mission.survey_tasks import build_survey_tasks
from models.geo import LocalFrame
from models.scenario import load_scenario
from planners.base import Termination
from planners.registry import make
from synchron.cli import main

ORIGIN = (-35.0, 138.0)
FIREFLY = "firefly:iterations=20,fireflies=24"


def write_areas(path, areas, origin=ORIGIN):
    """A GeoJSON file (WGS84 lon/lat) of ``areas``: [(shapely polygon in the local frame, properties)]."""
    frame = LocalFrame(*origin)

    def ring(poly):
        xy = np.asarray(poly.exterior.coords)
        lat, lon = frame.to_geo(xy[:, 0], xy[:, 1])
        return [[[a, b] for a, b in zip(lon, lat)]]

    feats = []
    for geom, props in areas:
        parts = [ring(p) for p in shapely.get_parts(geom)]
        g = {"type": "Polygon", "coordinates": parts[0]} if len(parts) == 1 else \
            {"type": "MultiPolygon", "coordinates": parts}
        feats.append({"type": "Feature", "properties": props, "geometry": g})
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))


def scenario_text(extra="", current="", budget=100000, areas="areas.geojson",
                  positions="[[500, 3000, 10], [6500, 3000, 10]]"):
    return f"""
base = "none"
[area]
x = [0, 7000]
y = [0, 6000]
origin_lat = {ORIGIN[0]}
origin_lon = {ORIGIN[1]}
{current}
[network]
positions = {positions}
[mission]
time_budget_s = {budget}
[[survey_areas]]
path = "{areas}"
spacing_m = 100
depth_m = 10
{extra}
[planners]
route = "greedy"
path = "{FIREFLY}"
"""


THREE = [(shapely.box(1500, 3500, 2100, 3900), {"name": "A", "weight": 5}),
         (shapely.box(3000, 1500, 3600, 1900), {"name": "B", "weight": 4}),
         (shapely.box(4500, 3500, 5100, 3900), {"name": "C", "weight": 3})]


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    d = tmp_path_factory.mktemp("three")
    write_areas(d / "areas.geojson", THREE)
    (d / "s.toml").write_text(scenario_text("orientation_deg = 90"))
    s = load_scenario(d / "s.toml")
    return s, build_survey_tasks(s, s.network()), route_problem_from_scenario(s)


def _by_hand(survey, positions, speed):
    """Travel times and weights worked out without the RouteProblem: still water, open water, so a transit takes
    its straight length over the speed, a survey edge its pattern's length over the speed; a transit weighs 1
    (none between two ends of one area), a survey edge its area's weight."""
    P = np.asarray(positions)
    T = np.linalg.norm(P[:, None] - P[None], axis=-1) / speed
    W = 1.0 - np.eye(len(P))
    for t in survey.tasks:
        W[t.entry, t.exit] = W[t.exit, t.entry] = t.weight
        T[t.entry, t.exit] = T[t.exit, t.entry] = np.linalg.norm(np.diff(t.points, axis=0), axis=1).sum() / speed
    return T, W


def _every_route(T, W, survey, n):
    """Every elementary route 1 -> ... -> 2 over the n nodes: (time, weight, areas surveyed, route)."""
    for k in range(n - 1):
        for inner in itertools.permutations(range(2, n), k):
            r = [0, *inner, 1]
            legs = list(zip(r[:-1], r[1:]))
            yield (sum(T[a, b] for a, b in legs), sum(W[a, b] for a, b in legs),
                   frozenset(survey.task(a, b).area for a, b in legs if survey.task(a, b)), r)


def test_the_route_over_three_areas_is_the_optimum_by_hand_and_with_every_route_planner(three):
    scen, survey, problem = three
    assert [len(a.tasks) for a in survey.areas] == [1, 1, 1]  # one pattern each: 4 lines of 600 m and 3 turns
    T, W = _by_hand(survey, survey.network.positions, scen.vehicle().speed)
    assert problem.travel_time == pytest.approx(T, rel=1e-9)
    assert np.array_equal(problem.edge_weight, W)
    # the budget fits any two areas but the heaviest pair (A + B), and not all three
    fastest = {}
    for t, w, areas, r in _every_route(T, W, survey, problem.n):
        if areas not in fastest or t < fastest[areas][0]:
            fastest[areas] = (t, w, r)
    ab, bc, ac = (fastest[frozenset(p)][0] for p in ("AB", "BC", "AC"))
    assert ac < bc < ab < fastest[frozenset("ABC")][0]
    budget = 0.5 * (bc + ab)
    best = max((w, -t, r) for t, w, areas, r in _every_route(T, W, survey, problem.n) if t <= budget)
    assert best[0] == 2 + 1 + 5 + 3  # start -> A -> C -> end: three transits and the two areas
    p = dataclasses.replace(problem, time_budget_s=budget)
    milp = make("route", "milp").plan(p, Termination(60.0), seed=1)
    assert milp.optimal and milp.score == pytest.approx(best[0])
    for name in ("aco", "greedy"):
        res = make("route", name).plan(p, Termination(60.0), seed=1)
        assert res.feasible and res.score == pytest.approx(best[0])
        surveyed = {survey.task(a, b).area for a, b in zip(res.sequence[:-1], res.sequence[1:]) if survey.task(a, b)}
        assert surveyed == {"A", "C"}


def test_a_survey_edge_is_its_pattern_priced_both_ways_in_the_current(tmp_path):
    write_areas(tmp_path / "areas.geojson", [(shapely.box(1500, 2000, 2500, 2600), {"name": "A", "weight": 7}),
                                             (shapely.MultiPolygon([shapely.box(4000, 1000, 4400, 1400),
                                                                    shapely.box(4600, 1000, 5000, 1400)]),
                                              {"name": "B"})])
    (tmp_path / "s.toml").write_text(scenario_text(current='[current]\nkind = "uniform"\nu = 0.4\nv = 0.1'))
    scen = load_scenario(tmp_path / "s.toml")
    survey = build_survey_tasks(scen, scen.network())
    problem = route_problem_from_scenario(scen)
    net = survey.network
    assert net.n == 2 + 2 * len(survey.tasks) and np.allclose(net.positions[:2], scen.network().positions)
    a = survey.areas[0].tasks[0]
    fwd, rev = problem.travel_time[a.entry, a.exit], problem.travel_time[a.exit, a.entry]
    assert fwd != pytest.approx(rev, rel=1e-3)  # the current along the lines: each way its own time
    from mission.lopp import LOPP
    from mission.survey_tasks import pattern_problem, scenario_belief
    from planners.path.evaluation import path_result

    lopp, belief = LOPP("straight", rescue=""), scenario_belief(scen)
    for (i, j), t in (((a.entry, a.exit), fwd), ((a.exit, a.entry), rev)):
        P = a.path(i, j)
        assert np.allclose(P[0], net.positions[i]) and np.allclose(P[-1], net.positions[j])
        res = path_result(pattern_problem(lopp, belief, scen.vehicle(), scen.bounds, P, 0.0), P)
        assert res.valid and res.travel_time_s == pytest.approx(t, rel=1e-12)
    assert problem.edge_weight[a.entry, a.exit] == pytest.approx(7.0) and net.task[a.entry, a.exit]
    b1, b2 = survey.areas[1].tasks  # one pattern per part of B
    assert problem.edge_weight[b1.entry, b1.exit] + problem.edge_weight[b2.entry, b2.exit] == pytest.approx(1.0)
    # transits weigh 1 (from a waypoint, between areas), 0 between two ends of one area's patterns
    assert problem.edge_weight[0, a.entry] == 1.0 and problem.edge_weight[a.exit, b1.entry] == 1.0
    assert problem.edge_weight[b1.exit, b2.entry] == 0.0 and problem.edge_weight[b1.entry, b2.exit] == 0.0


def test_an_obstacle_on_a_pattern_keeps_it_off_the_route(tmp_path):
    write_areas(tmp_path / "areas.geojson", THREE)
    rock = "[[obstacles]]\nx = 1800\ny = 3650\nz = 10\nradius = 30\nsigma = 2"  # on the second of A's lines
    (tmp_path / "s.toml").write_text(scenario_text("orientation_deg = 90", current=rock, budget=7000))
    scen = load_scenario(tmp_path / "s.toml")
    survey = build_survey_tasks(scen, scen.network())
    problem = route_problem_from_scenario(scen)
    a = next(t for t in survey.tasks if t.area == "A")
    assert math.isinf(problem.travel_time[a.entry, a.exit]) and math.isinf(problem.travel_time[a.exit, a.entry])
    for v in (a.entry, a.exit):  # blocked both ways: its ends are off the route too
        T = problem.travel_time
        assert np.isinf(np.delete(T[v], v)).all() and np.isinf(np.delete(T[:, v], v)).all()
    for name in ("milp", "aco", "greedy"):
        res = make("route", name).plan(problem, Termination(60.0), seed=1)
        assert res.feasible and not {a.entry, a.exit} & set(res.sequence)
        surveyed = {survey.task(i, j).area for i, j in zip(res.sequence[:-1], res.sequence[1:]) if survey.task(i, j)}
        assert surveyed == {"B", "C"}  # the budget that fitted all three now goes to the other two


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A mission over two areas in a tidal stream, with every export."""
    d = tmp_path_factory.mktemp("flown")
    write_areas(d / "areas.geojson", [(shapely.Polygon([(1500, 2400), (2600, 2600), (2500, 3300), (1600, 3100)]),
                                       {"name": "bank", "weight": 6}),
                                      (shapely.box(4200, 2200, 4900, 2700), {"name": "box", "weight": 4})])
    (d / "s.toml").write_text(scenario_text(current='[current]\nkind = "uniform"\nu = 0.2\nv = 0.15', budget=9000))
    out = d / "out"
    code = main(["run", str(d / "s.toml"), "--out", str(out), "--quiet", "--no-plots", "--export", "geojson",
                 "--export", "moos", "--export", "qgc", "--export", "kml"])
    return code, d, out, json.loads((out / "record.json").read_text())


def _water_samples(geom, n=3000, seed=2):
    x0, y0, x1, y1 = geom.bounds
    p = np.random.default_rng(seed).uniform([x0, y0], [x1, y1], (n, 2))
    return p[shapely.contains_xy(geom, p[:, 0], p[:, 1])]


def test_a_mission_flies_the_patterns_it_chose_and_covers_their_water(flown):
    code, d, out, rec = flown
    assert code == 0 and rec["arrived"] and rec["collisions"] == 0
    scen = load_scenario(d / "s.toml")
    survey = build_survey_tasks(scen, scen.network())
    legs = [leg for leg in rec["legs"] if leg.get("survey")]
    assert {leg["survey"]["area"] for leg in legs} == {"bank", "box"}
    for area in survey.areas:
        assert area.built.coverage == 1.0
        mine = [leg for leg in legs if leg["survey"]["area"] == area.area.name]
        assert len(mine) == len(area.tasks) and all(leg["survey"]["flown_share"] > 0.999 for leg in mine)
        track = shapely.MultiLineString([np.asarray(leg["path"])[:, :2] for leg in mine])
        pts = _water_samples(area.built.water)
        assert len(pts) > 300
        gap = shapely.distance(track, shapely.points(pts))
        assert gap.max() <= 0.5 * area.area.spacing_m + 0.05  # every sampled water point within half a spacing
    assert rec["survey_weight"] == pytest.approx(10.0)
    assert rec["weight_collected"] == pytest.approx(10.0 + sum(1 for leg in rec["legs"] if not leg.get("survey")))
    assert [a["weight_collected"] for a in rec["survey_areas"]] == pytest.approx([6.0, 4.0])


def test_the_summary_says_how_the_weight_is_made_with_survey_areas(flown):
    from mission.report import summary_line, weight_made

    _, _, _, rec = flown
    assert rec["weight_from_tasks"] + rec["survey_weight"] + rec["weight_from_transits"] == pytest.approx(
        rec["weight_collected"])
    transits = [leg for leg in rec["legs"] if not leg.get("survey")]  # no task edges in this network
    assert rec["n_task_legs"] == 0 and rec["n_transit_legs"] + rec["n_free_legs"] == len(transits)
    text = weight_made(rec)
    assert text.startswith(f"weight {rec['weight_collected']:.0f} = 0 from 0 tasks + 10 from survey areas "
                           f"(2 patterns of 2 areas) + {rec['n_transit_legs']} from {rec['n_transit_legs']} transit ")
    assert "(1 each, W_M's rule" in text and text in summary_line(rec)


def test_the_exports_carry_the_pattern(flown):
    code, d, out, rec = flown
    legs = [leg for leg in rec["legs"] if leg.get("survey")]
    frame = LocalFrame(*ORIGIN)
    gj = json.loads((out / "mission.geojson").read_text())
    lines = [f for f in gj["features"] if f["properties"]["kind"] == "survey"]
    assert [(f["properties"]["area"], f["properties"]["pattern"]) for f in lines] == \
        [(leg["survey"]["area"], leg["survey"]["pattern"]) for leg in legs]

    def within(points_xy, polyline_xy, tol):
        return shapely.distance(shapely.LineString(polyline_xy), shapely.points(points_xy)).max() <= tol

    for f, leg in zip(lines, legs):
        c = np.asarray(f["geometry"]["coordinates"])
        x, y = frame.to_local(c[:, 1], c[:, 0])
        assert np.allclose(-c[:, 2], 10.0)  # at the survey depth
        assert within(np.asarray(leg["path"])[:, :2], np.column_stack([x, y]), 5.0 + 0.01)  # the 5 m thinning
    # MOOS: the survey leg's points; QGC: a plain waypoint list through them; KML: a folder of survey lines
    from mission.exporters.moos import moos_to_geo

    bhv = (out / "mission.bhv").read_text()
    blocks = bhv.split("Behavior = BHV_Waypoint")[1:]
    for leg in legs:
        label = f"(survey {leg['survey']['area']} #{leg['survey']['pattern']})"
        block = next(b for b in bhv.split("// leg ")[1:] if label in b.splitlines()[0])
        pts = np.array([[float(v) for v in p.split(",")] for p in
                        block.split("points         = ")[1].splitlines()[0].split(":")])
        lat, lon = moos_to_geo(frame, pts[:, 0], pts[:, 1])
        x, y = frame.to_local(lat, lon)
        assert "lead           =" in block and "capture_radius =" in block
        entry = np.asarray(leg["path"])[:1, :2]  # where the leg starts: the previous leg's last point
        assert within(np.asarray(leg["path"])[:, :2], np.vstack([entry, np.column_stack([x, y])]), 5.0 + 0.05)
    assert len(blocks) == len(rec["legs"]) + 1
    items = json.loads((out / "mission.plan").read_text())["mission"]["items"]
    assert all(i["command"] == 16 and i["type"] == "SimpleItem" for i in items)
    qx, qy = frame.to_local(np.array([i["params"][4] for i in items]), np.array([i["params"][5] for i in items]))
    for leg in legs:
        assert within(np.asarray(leg["path"])[:, :2], np.column_stack([qx, qy]), 5.0 + 0.05)
    kml = (out / "mission.kml").read_text()
    assert "<name>survey patterns</name>" in kml and kml.count("<name>survey ") == len(legs) + 1
    # waypoints only: straight lines between the waypoints, but a survey leg is its pattern
    from mission.exporters import export_record

    only = json.loads(export_record(rec, "geojson", d / "only.geojson", waypoints_only=True).read_text())
    lines = [f for f in only["features"] if f["properties"]["kind"] == "survey"]
    assert len(lines) == len(legs)
    for f, leg in zip(lines, legs):
        c = np.asarray(f["geometry"]["coordinates"])
        x, y = frame.to_local(c[:, 1], c[:, 0])
        assert within(np.asarray(leg["path"])[:, :2], np.column_stack([x, y]), 5.0 + 0.01)


@pytest.mark.parametrize("extra, key", [
    ("spacing = 100", "survey_areas[0].spacing"),
    ("orientation_deg = \"north\"", "survey_areas[0].orientation_deg"),
    ("orientation_deg = 400", "survey_areas[0].orientation_deg"),
    ("altitude_m = 5", "survey_areas[0].altitude_m"),
    ("weight = -1", "survey_areas[0].weight"),
])
def test_bad_area_keys_exit_2_naming_the_key(tmp_path, capsys, extra, key):
    write_areas(tmp_path / "areas.geojson", THREE)
    (tmp_path / "s.toml").write_text(scenario_text(extra))
    code, out, err = run_cli(capsys, "run", tmp_path / "s.toml", "--out", tmp_path / "out")
    assert code == 2 and err.startswith(f"synchron: error: {key}:") and err.count("\n") == 1
    assert not (tmp_path / "out" / "record.json").exists()


@pytest.mark.parametrize("props, text, key", [
    ({"weight": "heavy"}, None, "survey_areas[0].path (feature 1 'A').weight"),
    ({"spacing_m": None}, "spacing_m = 100", "survey_areas[0].path (feature 1 'A').spacing_m"),
    (None, "missing.geojson", "survey_areas[0].path"),
])
def test_bad_area_files_and_features_exit_2_naming_them(tmp_path, capsys, props, text, key):
    areas = [(THREE[0][0], {**THREE[0][1], **(props or {})})]
    write_areas(tmp_path / "areas.geojson", areas)
    body = scenario_text()
    if text == "missing.geojson":
        body = body.replace('path = "areas.geojson"', 'path = "missing.geojson"')
    elif text:
        body = body.replace(f"\n{text}\n", "\n")
    (tmp_path / "s.toml").write_text(body)
    code, out, err = run_cli(capsys, "run", tmp_path / "s.toml", "--out", tmp_path / "out")
    assert code == 2 and err.startswith(f"synchron: error: {key}") and err.count("\n") == 1


def test_a_pattern_the_sonar_finds_blocked_is_given_up_for_a_safe_path_to_its_exit(tmp_path):
    """An obstacle the planners had lost (moving, its believed position too vague for the sonar's range, so the
    pattern was offered) sits by the pattern's far lines: the sonar sees it on the way, the rest of the pattern is
    unsafe, and LOP-P's rules of any leg take the vehicle safely to the pattern's exit; the weight collected is the
    share of the survey lines flown."""
    from mission.synchron import run_mission

    write_areas(tmp_path / "areas.geojson", [(shapely.box(3000, 2600, 4000, 3400), {"name": "box", "weight": 4})])
    rock = "[[obstacles]]\nx = 3500\ny = 3300\nz = 10\nradius = 40\nsigma = 160\nmoving = true"
    (tmp_path / "s.toml").write_text(scenario_text(current=rock, budget=8000,
                                                   positions="[[500, 1000, 10], [6500, 1000, 10]]"))
    scen = load_scenario(tmp_path / "s.toml")
    rec = run_mission(scen, seed=1).to_dict()
    assert rec["arrived"] and rec["collisions"] == 0
    (leg,) = [leg for leg in rec["legs"] if leg.get("survey")]
    sv = leg["survey"]
    assert leg["event_replans"] >= 1 and leg["outcome"] == "arrived" and leg["edge"][1] in rec["flown_sequence"]
    assert 0.1 < sv["flown_share"] < 0.9  # surveyed up to where the obstacle came into view, then given up
    assert sv["weight_collected"] == pytest.approx(sv["weight"] * sv["flown_share"]) == rec["survey_weight"]
    assert rec["survey_areas"][0]["patterns"][0]["flown_share"] == sv["flown_share"]
    assert rec["n_tasks_done"] == 0  # a pattern given up is no task done


def test_a_record_without_survey_areas_has_no_survey_keys():
    from mission.records import LegRecord, MissionRecord

    leg = LegRecord(0, [1, 2], 0.0, {}, 0, 1.0, 0.0, 1.0, 1.0, 0.0, False, 0, 0, "exact")
    rec = MissionRecord("s", 1, {}, {}, {}, {}, {}, "e", 0.0, 1.0, legs=[leg])
    d = rec.to_dict()
    assert "survey_areas" not in d and "survey_weight" not in d and "survey" not in d["legs"][0]
    rec.survey_areas = [{"name": "a"}]
    leg.survey = {"area": "a"}
    d = rec.to_dict()
    assert d["survey_areas"] == [{"name": "a"}] and d["legs"][0]["survey"] == {"area": "a"}


def test_the_rest_of_a_pattern_is_found_by_the_distance_flown_where_its_turns_run_over_each_other():
    from models.polyline import remainder, rest_along

    # a racetrack: out along y = 0, back along y = 10, then out again along y = 0 (a turn's run flown twice)
    S = np.array([[0, 0, 5], [100, 0, 5], [100, 10, 5], [0, 10, 5], [0, 0, 5], [50, 0, 5], [100, 0, 5]], float)
    pos = np.array([75.0, 0.0, 5.0])  # on the last run: 220 m + 75 m flown
    assert np.allclose(rest_along(S, 295.0, pos), [pos, S[-1]])
    assert len(remainder(S, pos)) > 2  # the nearest sample lies on the first run: it would fly most of it again
    assert np.allclose(rest_along(S, 0.0, S[0]), S)
    assert np.allclose(rest_along(S, 1e9, S[-1]), [S[-1], S[-1]])
