"""Lawnmower patterns: the polygon's water covered (every sampled point within
half a spacing of a survey line), no line over land on the Gulf St Vincent
coast, turns within the turning limits (skipping orders and bulb turns where
the spacing is below the turn diameter), shallows left out, the floor followed,
and each pattern judged and priced both ways by the shared verdict."""
import math

import numpy as np
import pytest
import shapely

from models.bathymetry import Bathymetry
from models.lawnmower import COVER_TOL_M, MAX_DROPPED_SHARE
from models.ocean import UniformCurrent
from models.scenario import default_scenario
from models.survey_areas import survey_area
from models.survey_turns import ARC_STEP_RAD, line_order, turn_points, turn_radius
from models.vehicle import VehicleLimits
from planners.path.evaluation import corner_yaw_rate, evaluate_paths
from planners.path.pattern import judge_pattern, pattern_problem, survey_patterns
from planners.problems import PathProblem

VEH = VehicleLimits()
BOX = ((0.0, 10000.0), (0.0, 10000.0), (0.0, 100.0))
OPEN = shapely.Polygon([(1000, 1000), (2600, 1200), (2500, 2100), (1100, 1900)],
                       holes=[[(1700, 1400), (1900, 1400), (1900, 1600), (1700, 1600)]])


def world(current=(0.0, 0.0), **kw):
    return PathProblem(start=[0, 0, 10], goal=[1, 0, 10], current=UniformCurrent(*current), vehicle=VEH,
                       bounds=BOX, **kw)


def water_samples(geom, n=4000, seed=1):
    """Points spread over ``geom``: a grid plus random points (seeded)."""
    x0, y0, x1, y1 = geom.bounds
    g = np.stack(np.meshgrid(np.linspace(x0, x1, 60), np.linspace(y0, y1, 60)), -1).reshape(-1, 2)
    p = np.concatenate([g, np.random.default_rng(seed).uniform([x0, y0], [x1, y1], (n, 2))])
    return p[shapely.contains_xy(geom, p[:, 0], p[:, 1])]


def line_distance(built, points):
    lines = shapely.union_all([shapely.LineString(ln[:, :2]) for p in built.patterns for ln in p.lines])
    return shapely.distance(lines, shapely.points(points))


def max_yaw_rate(problem, points):
    P = np.asarray(points)[None]
    ev = evaluate_paths(pattern_problem(problem, points), P, backend="numpy")
    return float(np.abs(corner_yaw_rate(P, ev.arrival_s)).max(initial=0.0))


def test_an_open_water_polygon_is_covered_and_both_senses_are_valid():
    area = survey_area("open", OPEN, {"spacing_m": 80, "depth_m": 20, "weight": 6}, "survey_areas[0]")
    tmpl = world((0.4, -0.2))
    built, priced = survey_patterns(area, tmpl)
    assert len(priced) == 1 and built.coverage == 1.0 and built.uncovered_m2 == 0.0
    d = line_distance(built, water_samples(built.water))
    assert len(d) > 2000 and d.max() <= 40.0 + COVER_TOL_M
    (pp,) = priced
    assert pp.valid and pp.pattern.weight == pytest.approx(6.0)
    assert np.allclose(pp.pattern.points[:, 2], 20.0)
    t_fwd, t_rev = pp.times_s
    assert t_fwd != pytest.approx(t_rev, rel=1e-4)  # the current makes the senses differ
    # in still water the time is the length over the speed, both ways
    still = judge_pattern(world(), pp.pattern.points)
    assert [r.travel_time_s for r in still] == pytest.approx([pp.pattern.length_m / VEH.speed] * 2, rel=1e-9)


def test_multipolygon_parts_are_patterns_of_their_own_sharing_the_weight():
    two = shapely.MultiPolygon([shapely.box(1000, 1000, 1600, 1400), shapely.box(3000, 1000, 3300, 1600)])
    area = survey_area("two", two, {"spacing_m": 50, "depth_m": 20, "weight": 10}, "k")
    built, priced = survey_patterns(area, world())
    assert len(priced) == 2 and all(pp.valid for pp in priced) and built.coverage == 1.0
    assert sum(pp.pattern.weight for pp in priced) == pytest.approx(10.0)
    shares = sorted(pp.pattern.weight for pp in priced)
    assert shares == pytest.approx([10 * 0.18 / 0.42, 10 * 0.24 / 0.42], rel=0.02)  # by water covered
    d = line_distance(built, water_samples(built.water))
    assert d.max() <= 25.0 + COVER_TOL_M


@pytest.mark.parametrize("spacing", [25.0, 12.0])
def test_spacing_below_the_turn_diameter_keeps_turns_within_the_limits(spacing):
    tmpl = world((0.3, 0.3))
    area = survey_area("tight", shapely.box(1000, 1000, 1500, 1300), {"spacing_m": spacing, "depth_m": 20}, "k")
    built, priced = survey_patterns(area, tmpl)
    R = built.turn_radius_m
    assert spacing < 2 * R and built.coverage == 1.0
    (pp,) = priced
    assert pp.valid and pp.forward.violations["yaw_rate"] == 0.0
    assert max_yaw_rate(tmpl, pp.pattern.points) <= VEH.max_yaw_rate
    # the lines are flown in a skipping order: most jumps span a flat turn (2 R), the rest are bulbs
    offsets = [ln[0, 1] for ln in pp.pattern.lines]
    jumps = np.abs(np.diff(offsets))
    assert np.mean(jumps >= 2 * R - 1e-6) > 0.7
    assert sorted(np.round(offsets, 6)) == sorted(set(np.round(offsets, 6)))  # every line flown once


def test_turn_shapes_meet_the_lines_and_never_turn_tighter_than_the_radius():
    R = 20.0
    for d in (5.0, 25.0, 39.9, 40.0, 41.0, 120.0):
        P = turn_points(d, R)
        assert np.allclose(P[0], [0, 0]) and np.allclose(P[-1], [0, d])
        h0, h1 = np.diff(P[:2], axis=0)[0], np.diff(P[-2:], axis=0)[0]
        assert h0[0] > 0 and abs(h0[1]) < 0.07 * np.linalg.norm(h0)  # leaves along +u
        assert h1[0] < 0 and abs(h1[1]) < 0.07 * np.linalg.norm(h1)  # arrives along -u
        # the verdict's corner radius: half the shorter neighbouring piece over tan(turn / 2)
        seg = np.diff(P, axis=0)
        L = np.linalg.norm(seg, axis=1)
        turn = np.abs(np.diff(np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))))
        bent = turn > 1e-9
        radius = 0.5 * np.minimum(L[:-1], L[1:])[bent] / np.tan(0.5 * turn[bent])
        assert radius.min() >= R * math.cos(0.5 * ARC_STEP_RAD) - 1e-9


def test_line_order_skips_where_the_spacing_is_below_the_turn_diameter():
    assert line_order(np.arange(6) * 50.0, 50.0, 20.0) == list(range(6))  # 2 R <= spacing: plain
    order = line_order(np.arange(13) * 10.0, 10.0, 20.0)  # 2 R = 4 spacings
    assert sorted(order) == list(range(13))
    jumps = np.abs(np.diff(order))
    assert (jumps >= 4).sum() >= 10


@pytest.fixture(scope="module")
def gulf():
    s = default_scenario()
    return s, PathProblem(start=[8000, 5000, 10], goal=[8001, 5000, 10], current=UniformCurrent(0.3, 0.2),
                          vehicle=s.vehicle(), terrain=s.terrain(), bounds=s.bounds)


@pytest.mark.parametrize("orientation", ["auto", 45.0])
def test_a_polygon_on_the_gulf_coast_keeps_every_line_off_the_land(gulf, orientation):
    _, tmpl = gulf
    terrain = tmpl.terrain
    poly = shapely.box(5000, 3500, 7000, 5000)  # its west corner lies on Yorke Peninsula
    assert terrain.land_geometry.intersection(poly).area > 2e5
    area = survey_area("coast", poly, {"spacing_m": 80, "depth_m": 15, "orientation_deg": orientation}, "k")
    built, priced = survey_patterns(area, tmpl)
    assert built.water.intersection(terrain.land_geometry).area == 0.0
    for pp in priced:
        assert pp.valid and pp.forward.violations["collision"] == 0.0
        P = pp.pattern.points
        clearance = terrain.segment_clearance(P[:-1], P[1:])  # exact, every piece of lines and turns
        assert clearance.min() >= tmpl.clearance_m
        assert max_yaw_rate(tmpl, P) <= VEH.max_yaw_rate
    # covered but for what the turning limits cannot reach and the slivers not worth a pattern of their own
    assert built.coverage > 1.0 - MAX_DROPPED_SHARE - 1e-4
    d = line_distance(built, water_samples(built.water, n=6000))
    assert np.mean(d <= 40.0 + COVER_TOL_M) > 1.0 - MAX_DROPPED_SHARE - 1e-3


def slope_floor(shallow, deep):
    return Bathymetry.synthetic((0, 10000), (0, 10000), "slope", resolution_m=100.0, shallow_m=shallow,
                                deep_m=deep)


def test_constant_depth_lines_leave_the_shallows_out():
    bathy = slope_floor(5.0, 105.0)  # 1 cm per m, deepening to the east
    tmpl = world(bathymetry=bathy, bathymetry_clearance_m=10.0)
    area = survey_area("slope", shapely.box(500, 1000, 4500, 1800), {"spacing_m": 100, "depth_m": 20}, "k")
    built, priced = survey_patterns(area, tmpl)
    # the floor is 30 m deep (20 m + 10 m clearance) at x = 2500: the water starts a little east of it
    assert 2500 < built.water.bounds[0] < 2700 and built.coverage >= 1.0 - MAX_DROPPED_SHARE
    for pp in priced:
        assert pp.valid and pp.forward.violations["depth"] == 0.0
        assert (bathy.seafloor_depth(pp.pattern.points[:, :2]) - 20.0 >= 10.0).all()


def test_altitude_lines_follow_the_floor():
    bathy = slope_floor(20.0, 120.0)
    tmpl = world(bathymetry=bathy, bathymetry_clearance_m=5.0)
    area = survey_area("alt", shapely.box(1000, 1000, 3000, 1600), {"spacing_m": 100, "altitude_m": 15}, "k")
    built, priced = survey_patterns(area, tmpl)
    assert built.coverage == 1.0
    for pp in priced:
        P = pp.pattern.points
        assert pp.valid
        assert np.allclose(bathy.seafloor_depth(P[:, :2]) - P[:, 2], 15.0)
        assert np.ptp(P[:, 2]) > 15.0  # it really climbs and dives with the floor


def test_an_island_and_a_headland_split_the_lines_into_cells_and_passes(monkeypatch):
    import models.lawnmower as lawnmower
    from models.terrain import Terrain

    island = shapely.Point(2000, 1500).buffer(200)
    headland = shapely.Polygon([(2900, 500), (3100, 500), (3050, 1700), (2950, 1700)])
    terrain = Terrain.from_polygons([island, headland], (0, 6000), (0, 4000), resolution_m=20)
    tmpl = PathProblem(start=[100, 100, 10], goal=[101, 100, 10], current=UniformCurrent(0.2, 0.1), vehicle=VEH,
                       terrain=terrain, bounds=((0, 6000), (0, 4000), (0, 100)))
    area = survey_area("isl", shapely.box(1200, 800, 3800, 2200), {"spacing_m": 70, "depth_m": 20, "weight": 3}, "k")
    kept, _ = survey_patterns(area, tmpl)
    monkeypatch.setattr(lawnmower, "MIN_PATTERN_SHARE", 0.0)  # every pass kept, however little it covers
    built, priced = survey_patterns(area, tmpl)
    straight = [pp for pp in priced if all(len(ln) == 2 for ln in pp.pattern.lines)]
    loops = [pp for pp in priced if np.allclose(pp.pattern.entry, pp.pattern.exit)]
    assert len(straight) >= 4  # south, north, and the cells either side of the island and the headland
    assert loops  # a pass round the island
    assert all(pp.valid for pp in priced) and built.coverage == 1.0
    assert sum(pp.pattern.weight for pp in priced) == pytest.approx(3.0)
    for pp in priced:
        P = pp.pattern.points
        assert terrain.segment_clearance(P[:-1], P[1:]).min() >= tmpl.clearance_m
    # by default the passes that cover under 0.5 % each (0.4 % in all, 5.3 km of track) are dropped, and said so
    small = [pp.pattern for pp in priced if pp.pattern.weight < 3 * 0.005]
    assert len(small) == 3 and len(kept.patterns) == len(priced) - 3
    assert kept.coverage == pytest.approx(1.0 - sum(p.covered_m2 for p in small) / built.water_m2, abs=1e-9)
    assert any("3 pattern(s) dropped" in n for n in kept.notes)
    assert sum(p.weight for p in kept.patterns) == pytest.approx(3.0)


def test_a_current_stronger_than_sampled_widens_the_turns_until_the_verdict_accepts_them(monkeypatch):
    import planners.path.pattern as pattern

    monkeypatch.setattr(pattern, "_current_bound", lambda *a, **k: 0.0)  # as if the field were still
    tmpl = world((1.5, 0.0))  # along the lines: 4 m/s over the ground downstream
    area = survey_area("fast", shapely.box(1000, 1000, 2000, 1300), {"spacing_m": 60, "depth_m": 20}, "k")
    built, priced = survey_patterns(area, tmpl)
    R0 = turn_radius(VEH.speed, VEH.max_yaw_rate, 0.0)
    assert built.turn_radius_m == pytest.approx(R0 * 1.25 ** 2)
    assert all(pp.valid for pp in priced)
    assert max_yaw_rate(tmpl, priced[0].pattern.points) <= VEH.max_yaw_rate
