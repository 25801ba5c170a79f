"""A path begun on the move (a re-plan mid-leg): the turn from the vehicle's
heading onto the new path is judged like any corner of a path (the shared
verdict, numpy and compiled alike), the spline planners leave along the
heading, and LOP-P's re-plan joins the old path where the flown track can turn."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from models.ocean import LambVortexField, UniformCurrent
from models.vehicle import VehicleLimits
from planners.base import PathProblem, Termination
from planners.path.evaluation import evaluate_paths, path_result
from planners.problems import ProblemError
from planners.registry import make
from tests.eval_worlds import population, world
from tests.test_eval_kernel import compare
from tests.test_evaluation import densify

V = VehicleLimits()


def open_water(**kw):
    return PathProblem(start=[0, 0, 10], goal=[2000, 0, 10], current=UniformCurrent(0.0, 0.0),
                       bounds=((-800, 2800), (-1000, 1000), (0, 100)), **kw)


def heading(deg, speed=V.speed):
    a = math.radians(deg)
    return [speed * math.cos(a), speed * math.sin(a), 0.0]


def first_heading_deg(S):
    d = S[1] - S[0]
    return math.degrees(math.atan2(d[1], d[0]))


def test_a_turn_too_sharp_for_the_approach_is_a_yaw_violation():
    line = np.linspace([0, 0, 10], [2000, 0, 10], 60)
    free = path_result(open_water(), line)
    assert free.valid  # at a waypoint (no heading) the line is fine
    # flying north on a 4-m run, the vehicle cannot swing east at the start
    sharp = path_result(open_water(start_velocity=heading(90.0), start_run_m=4.0), line)
    assert not sharp.valid and sharp.violations["yaw_rate"] > 0
    # a long straight approach leaves room for the same turn (tangent half of the shorter run)
    assert path_result(open_water(start_velocity=heading(90.0), start_run_m=math.inf), line).valid
    # along the heading there is no turn at all, whatever the run
    assert path_result(open_water(start_velocity=heading(0.0), start_run_m=0.5), line).valid
    # holding station (no ground speed): any heading
    assert path_result(open_water(start_velocity=[0.0, 0.0, 0.0], start_run_m=0.5), line).valid


def test_a_path_that_goes_on_straight_uses_the_run_flown_before_it():
    # the first corner is 3 m after the start: judged on that 3-m run alone it is too tight, but the
    # vehicle has flown 300 m straight into it (as the flown track is judged in the truth)
    S = np.vstack([[0, 0, 10], [3, 0, 10], np.linspace([3, 0, 10], [2000, 1000, 10], 40)[1:]])
    p = replace(open_water(), goal=S[-1].copy())
    assert not path_result(p, S).valid and path_result(p, S).violations["yaw_rate"] > 0
    assert path_result(replace(p, start_velocity=heading(0.0), start_run_m=300.0), S).valid
    assert not path_result(replace(p, start_velocity=heading(0.0), start_run_m=1.0), S).valid


def test_the_start_turn_does_not_depend_on_the_sampling():
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = open_water(start_velocity=heading(rng.uniform(-180, 180)), start_run_m=float(rng.uniform(2, 400)))
        inner = np.column_stack([np.sort(rng.uniform(100, 1900, 3)), rng.uniform(-600, 600, 3), np.full(3, 10.0)])
        P = np.vstack([p.start, inner, p.goal])
        coarse = path_result(p, P)
        for n in (30, 400):
            fine = path_result(p, densify(P, n))
            assert fine.valid == coarse.valid
            assert (fine.violations["yaw_rate"] > 0) == (coarse.violations["yaw_rate"] > 0)


def test_the_compiled_start_turn_is_the_definition():
    turned = 0
    for seed in range(0, 24, 2):
        rng = np.random.default_rng(seed)
        p = world(seed)
        p = replace(p, start_velocity=[*rng.normal(0, 2, 2), 0.0], start_run_m=float(rng.uniform(1, 300)))
        ev = compare(p, population(p, seed), False)
        free = evaluate_paths(replace(p, start_velocity=None), population(p, seed), backend="numpy")
        turned += int((ev.violations["yaw_rate"] > free.violations["yaw_rate"]).sum())
    assert turned > 0  # the heading made some paths' start turns violations


def test_a_bad_start_velocity_or_run_is_named():
    with pytest.raises(ProblemError, match="start_velocity"):
        open_water(start_velocity=[math.nan, 0, 0]).validate()
    with pytest.raises(ProblemError, match="start_run_m"):
        open_water(start_velocity=heading(0), start_run_m=0.0).validate()


def vortex_leg(**kw):
    field = LambVortexField(np.array([[600.0, 300.0], [1400.0, -300.0]]), np.array([400.0, 500.0]),
                            np.array([200.0, 200.0]), gamma=0.3, seed=0)
    return PathProblem(start=[0, 0, 10], goal=[2000, 0, 10], current=field,
                       bounds=((-800, 2800), (-1000, 1000), (0, 100)), **kw)


@pytest.mark.parametrize("spec", ["firefly:iterations=40", "firefly:iterations=20>casadi"])
@pytest.mark.parametrize("deg", [90.0, -150.0])
def test_the_spline_planners_leave_along_the_heading(spec, deg):
    p = vortex_leg(start_velocity=heading(deg), start_run_m=20.0)
    res = make("path", spec).plan(p, Termination(wall_s=60.0), seed=2)
    assert res.valid, res.message
    assert res.violations["yaw_rate"] == 0.0
    assert abs((first_heading_deg(res.samples) - deg + 180.0) % 360.0 - 180.0) < 30.0
    # the same leg from a waypoint goes the short way: the heading is what changed the path
    free = make("path", spec).plan(vortex_leg(), Termination(wall_s=60.0), seed=2)
    assert abs(first_heading_deg(free.samples)) < 60.0


def test_a_replan_on_the_move_joins_the_old_path_where_the_track_can_turn():
    from mission.lopp import LOPP
    from models.polyline import approach

    p0 = vortex_leg()
    lopp = LOPP("firefly:iterations=30", Termination(wall_s=60.0), rescue="")
    old = lopp.plan(p0, seed=1)
    assert old.valid
    # the vehicle is a third of the way along piece 40 of the old path, flying it
    k = 40
    pos = old.samples[k] + 0.3 * (old.samples[k + 1] - old.samples[k])
    t = old.sample_times[k] + 0.3 * (old.sample_times[k + 1] - old.sample_times[k])
    v, run, piece = approach(old.samples, old.sample_times, pos)
    assert piece == k and run == pytest.approx(0.3 * np.linalg.norm(old.samples[k + 1] - old.samples[k]))
    # the world changed: the goal moved, so the old path's rest is no longer the way
    moved = replace(p0, start=pos, goal=np.array([1800.0, 700.0, 10.0]), start_time_s=float(t),
                    start_velocity=v, start_run_m=run)
    again = lopp.replan(moved, old, seed=3)
    follow = again.path
    assert again.kept_new and follow.valid
    np.testing.assert_allclose(follow.samples[0], pos)
    # it flies on along the old path to the end of the first piece wholly ahead, and turns there
    np.testing.assert_allclose(follow.samples[1:3], old.samples[k + 1:k + 3])
    # the track as flown (the old path up to the vehicle, then the new one), judged without any heading
    # as the truth judges it: no turn beyond the vehicle's yaw-rate limit at the junction
    track = np.vstack([old.samples[:k + 1], follow.samples])
    judge = replace(p0, goal=track[-1].copy())
    ev = evaluate_paths(judge, track[None])
    assert ev.violations["yaw_rate"][0] == 0.0


@pytest.mark.parametrize("deg", [90.0, -150.0])
def test_ompl_leaves_along_the_heading_through_a_lead_in(deg):
    # OMPL searches from the end of a straight lead-in along the heading; the lead-in's corner is rounded
    # with the turn radius on the whole lead-in (nothing turns at its start), and a vertex after it too
    # close for that turn is dropped (the old code planned from the start: yaw violation at the start)
    for leg in (vortex_leg, open_water):
        p = leg(start_velocity=heading(deg), start_run_m=20.0)
        res = make("path", "ompl:iterations=1500").plan(p, Termination(wall_s=60.0), seed=2)
        assert res.valid, res.message
        assert res.violations["yaw_rate"] == 0.0
        assert res.info["lead_in_m"] >= 2 * res.info["turn_radius_m"] - 1e-6
        assert abs((first_heading_deg(res.samples) - deg + 180.0) % 360.0 - 180.0) < 1.0
    assert abs(first_heading_deg(make("path", "ompl:iterations=1500").plan(
        open_water(), Termination(wall_s=60.0), seed=2).samples)) < 5.0


def test_a_lead_in_gives_its_corner_the_whole_segment():
    from planners.path.lattice import fillet_polyline, relax_tight_corners

    def smallest_radius(track):
        d = np.diff(track, axis=0)
        a = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        return float(np.min(np.linalg.norm(d[1:], axis=1) / np.maximum(np.abs(np.diff(a)), 1e-12)))

    # a 150-deg turn 60 m after the start: rounding it with 15 m needs 56 m of straight before it
    P = np.array([[0.0, 0.0], [60.0, 0.0], [60.0 - 200 * math.cos(math.radians(30)), 100.0]])
    assert smallest_radius(fillet_polyline(P, 15.0, step_m=1.0)) < 9.0  # half the lead-in: shrunk
    assert smallest_radius(fillet_polyline(P, 15.0, step_m=1.0, lead_in=True)) == pytest.approx(15.0, rel=0.02)
    # a vertex 20 m after the lead-in's end leaves too little room: it goes, the lead-in's end stays
    Q = np.array([[0.0, 0.0], [60.0, 0.0], [45.0, 10.0], [-500.0, 300.0]])
    always = lambda a, b: np.ones(len(a), bool)  # noqa: E731
    np.testing.assert_array_equal(relax_tight_corners(Q, 15.0, always, lead_in=True), Q[[0, 1, 3]])
    assert len(relax_tight_corners(Q, 15.0, always)) < 4  # the plain rule drops the lead-in's end first
    assert not (relax_tight_corners(Q, 15.0, always)[1] == Q[1]).all()


# --------------------------------------------------------------------------- legs begun at a waypoint
REVERSAL = """
seed = 5
[area]
x = [-1000, 4000]
y = [-1500, 1500]
depth = [0, 40]
[network]
positions = [[0, 0, 10], [2000, 0, 10], [200, 300, 10]]
task_edges = [[1, 2, 5], [2, 3, 5]]
[mission]
time_budget_s = 3000
observation_noise = 0.0
[current]
kind = "uniform"
u = 0.1
[forecast]
kind = "none"
[planners]
route = "greedy"
path = "firefly:fireflies=20,iterations=30"
replan_every_s = 100000
"""


def junction_turns(rec: dict, window_m: float = 150.0) -> list[tuple[float, float]]:
    """At each junction of consecutive legs of a mission record, from the
    record's points: (the largest excess (rad) of the track's turn between two
    pieces of the recorded paths near the junction over what the vehicle's
    turn-rate limit allows there, the distance (m) by which the vehicle
    rounding the corner at the junction itself misses the waypoint). A turn
    is allowed the track between the two pieces plus the shorter of them (a
    corner's arc fits within half of each piece next to it) over the turning
    radius (ground speed over the yaw-rate limit); collinear pieces are one
    run; the corner at the junction, rounded on that radius, misses the
    waypoint by R (1 / cos(theta / 2) - 1)."""
    omega = math.radians(rec["vehicle"]["max_yaw_rate_deg_s"])
    out = []
    for a, b in zip(rec["legs"], rec["legs"][1:]):
        P = np.vstack([np.array(a["path"]), np.array(b["path"])[1:]])
        T = np.r_[a["times"], b["times"][1:]]
        d = np.diff(P[:, :2], axis=0)
        length = np.hypot(d[:, 0], d[:, 1])
        keep = length > 1e-6
        d, length, dt = d[keep], length[keep], np.diff(T)[keep]
        yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        first_b = int(np.searchsorted(np.flatnonzero(keep), len(a["path"]) - 1))  # the second leg's first piece
        new_run = np.abs(np.diff(yaw)) > 1e-6
        new_run[first_b - 1] = True  # a run ends at the waypoint
        run = np.r_[0, np.cumsum(new_run)]
        yaw, dt, length = yaw[np.r_[True, new_run]], np.bincount(run, dt), np.bincount(run, length)
        end = np.cumsum(length)
        at = end[run[first_b] - 1]  # the junction, m along
        near = (end >= at - window_m) & (end - length <= at + window_m)
        radius = float(np.max(length[near] / dt[near])) / omega
        y, s0, s1, ln = yaw[near], (end - length)[near], end[near], length[near]
        room = np.where(s0[None, :] >= s1[:, None], s0[None, :] - s1[:, None], s0[:, None] - s1[None, :])
        room = np.maximum(room, 0.0) + np.minimum(ln[:, None], ln[None, :])
        theta = min(abs(yaw[run[first_b]] - yaw[run[first_b] - 1]), math.pi - 1e-9)
        out.append((float(np.max(np.abs(y[:, None] - y[None, :]) - room / radius)),
                    radius * (1.0 / math.cos(0.5 * theta) - 1.0)))
    return out


def test_a_leg_begun_at_a_waypoint_turns_from_the_heading_it_arrived_with():
    """Waypoint 2 reverses the route (the heading turns by about 170 deg): the second leg leaves along the
    heading the vehicle arrived with and turns round within its turn-rate limit, as the recorded paths show,
    and the truth judges that turn (no yaw-rate violation, no collision). Before, each leg was planned from
    the waypoint with any heading: a 170-deg corner at a point."""
    from mission.synchron import run_mission
    from models.scenario import load_scenario

    rec = run_mission(load_scenario(text=REVERSAL)).to_dict()
    assert rec["flown_sequence"] == [1, 2, 3] and rec["arrived"] and rec["collisions"] == 0
    first, second = rec["legs"]
    u = np.diff(np.array(first["path"])[-2:, :2], axis=0)[0]
    w = np.array(second["path"])[-1, :2] - np.array(second["path"])[0, :2]
    assert math.degrees(math.acos(u @ w / np.linalg.norm(u) / np.linalg.norm(w))) > 150.0  # a reversal
    assert not second["started_at_rest"] and first["started_at_rest"]
    (excess, miss), = junction_turns(rec)
    assert excess <= 0.1 and miss <= 0.5  # 0.1 rad: the record's points, not the planned samples
    assert all(leg["violations"]["yaw_rate"] == 0.0 for leg in rec["legs"])
    # the same record with the second leg flown straight from the waypoint (as before: any heading there)
    straight = {**second, "path": [second["path"][0], second["path"][-1]], "times": [second["times"][0],
                                                                                     second["times"][-1]]}
    assert junction_turns({**rec, "legs": [first, straight]})[0][1] > 100.0
