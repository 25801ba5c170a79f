"""Safety of the mission loop: the sonar along a leg, event-triggered
re-plans, the safe fallback, the battery guard and the arrived / route-cut /
exit-code rule (issue 11). Small forced cases with known outcomes."""
import json

import numpy as np
import pytest

from mission.sonar import Sonar, in_view
from mission.synchron import learned_reserve, run_mission
from models.scenario import load_scenario
from synchron.cli import main

LINE = """
base = "none"
seed = 3
[area]
x = [-1000, 5000]
y = [-2000, 2000]
depth = [0, 40]
[network]
positions = [[0, 0, 10], [4000, 0, 10]]
task_edges = [[1, 2, 5]]
[mission]
time_budget_s = {budget}
observation_noise = 0.0
[planners]
route = "greedy"
path = "{path}"
replan_every_s = 100000
{extra}
"""


def line(budget=4000.0, path="firefly:fireflies=20,iterations=30", extra=""):
    return load_scenario(text=LINE.format(budget=budget, path=path, extra=extra))


# ---------------------------------------------------------------- pure pieces
def test_sonar_sees_ahead_within_range_not_behind():
    c = np.array([[400.0, 0, 10], [600.0, 0, 10], [-200.0, 0, 10], [100.0, 300.0, 10], [0.0, 30.0, 10]])
    r = np.array([20.0, 20.0, 20.0, 20.0, 50.0])
    seen = in_view([0.0, 0, 10], [1.0, 0.0], c, r, range_m=450.0, fov_deg=130.0)
    # ahead in range; too far; behind; 72 deg off the track (outside +-65 deg); the vehicle is inside it
    assert seen.tolist() == [True, False, False, False, True]
    assert in_view([0.0, 0, 10], [1.0, 0.0], c, r, 450.0, 360.0)[2]  # all round sees behind
    s = Sonar(sigma_m=5.0)
    assert s.surprise(np.array([[100.0, 0, 0]]), np.array([[0.0, 0, 0]]), np.array([20.0]), 3.0)[0]
    assert not s.surprise(np.array([[70.0, 0, 0]]), np.array([[0.0, 0, 0]]), np.array([20.0]), 3.0)[0]


def test_learned_reserve_weights_legs_by_their_expected_time():
    assert learned_reserve([], [], 0.03, 0.9) == 0.03
    # a short leg far over, long legs on time: the reserve stays small
    assert learned_reserve([90, 1200, 1190, 1210], [60, 1200, 1200, 1200], 0.03, 0.9) == pytest.approx(0.03)
    # long legs 20 % over: the reserve learns it
    assert learned_reserve([1200, 1440, 1440], [1200, 1200, 1200], 0.03, 0.9) == pytest.approx(0.2)
    assert learned_reserve([5000], [1000], 0.03, 0.9) == 0.5  # capped


# ---------------------------------------------------------------- sensing during a leg
def test_a_moving_obstacle_crossing_between_waypoint_sweeps_triggers_a_replan_and_is_never_hit():
    # the planners believe still water (forecast none) and so a motionless obstacle 400 m south of the leg;
    # the truth carries it north across the leg at 0.5 m/s, timed to meet the vehicle there
    extra = ('[current]\nkind = "uniform"\nv = 0.5\n[forecast]\nkind = "none"\n'
             '[[obstacles]]\nx = 2000\ny = -400\nz = 10\nradius = 100\nsigma = 0\nmoving = true\n')
    rec = run_mission(line(extra=extra)).to_dict()
    leg = rec["legs"][0]
    assert leg["event_replans"] >= 1, "the sonar must see the obstacle closing in and re-plan"
    assert rec["collisions"] == 0 and leg["violations"]["obstacle_hits"] == 0
    assert rec["min_obstacle_clearance_m"] > 0
    assert rec["arrived"] and rec["success"]
    # without sensing along the leg (a sweep period longer than the leg) the same vehicle would hit it
    blind = line(extra=extra + "[sonar]\nsweep_period_s = 3600\n")
    rec_blind = run_mission(blind).to_dict()
    assert rec_blind["collisions"] > 0


def test_no_valid_path_means_a_safe_fallback_not_driving_on():
    # a static obstacle covers the goal: no path can be valid; the vehicle flies the safe part of the leg,
    # stops short of the danger and holds instead of driving in
    extra = '[[obstacles]]\nx = 4000\ny = 0\nz = 10\nradius = 150\nsigma = 0\n'
    s = line(budget=2000.0, path="straight", extra=extra)
    s.config["network"]["positions"][1] = [3900.0, 0.0, 10.0]
    s._cache.clear()
    rec = run_mission(s).to_dict()
    leg = rec["legs"][0]
    assert leg["fallbacks"], "an invalid path must lead to a recorded fallback"
    assert {f["action"].split()[0] for f in leg["fallbacks"]} <= {"hold", "step"}
    assert rec["collisions"] == 0 and rec["min_obstacle_clearance_m"] > 0
    stop = np.asarray(leg["fallbacks"][0]["position"])
    assert 3000.0 < stop[0] < 4000.0 - 150.0 - 10.0  # it came close (to look), never inside the margin
    assert not rec["arrived"] and rec["battery_out"] and not rec["success"]


# ---------------------------------------------------------------- the battery guard
#: a current against the vehicle on the way out to the first task (waypoint 2, 6 km east)
AGAINST = """
base = "none"
seed = 2
[area]
x = [-500, 6500]
y = [-3000, 3000]
depth = [0, 40]
[network]
positions = [[0, 0, 10], [6000, 0, 10], [6000, 2000, 10], [0, 2000, 10], [0, 1000, 10]]
task_edges = {tasks}
[mission]
start = 1
end = 5
time_budget_s = 5600
observation_noise = 0.0
[current]
kind = "uniform"
u = -1.2
[forecast]
kind = "none"
[planners]
route = "milp"
path = "straight"
"""


def test_a_current_turning_against_the_vehicle_cuts_the_route_and_it_arrives_home():
    """No task is left that the vehicle could still do after the divert (the only ones are out east):
    the route is cut mid-leg and the vehicle goes home from where it is."""
    rec = run_mission(load_scenario(text=AGAINST.format(tasks="[[1, 2, 6], [2, 3, 5]]"))).to_dict()
    assert rec["route_cut"], rec["route_cut_reason"]
    assert rec["arrived"] and rec["remaining_time_s"] > 0 and not rec["battery_out"]
    assert rec["collisions"] == 0 and rec["success"]
    assert "battery guard" in rec["route_cut_reason"]  # cut mid-leg, as the vehicle saw its slow progress
    assert [r["to"] for r in rec["rejoins"]] == [None]  # no waypoint near it leads to a task that fits
    # the way home turns back (123 deg) from the vehicle's heading at 2.5 m/s. The forecast's bias (0.1 m/s
    # sigma) puts the corner margin at 0.3 m/s, and no path that turns home on the move from the diversion
    # point keeps the limit at that speed: the vehicle does not drive on hoping, it holds station and then
    # turns at rest; the truth, judging every leg from the heading flown, finds no turn beyond the limit
    home = rec["legs"][-1]
    assert [f["action"] for f in home["fallbacks"]] == ["hold"] and home["fallbacks"][0]["t_s"] == rec["legs"][-2][
        "plans"][-1]["t_s"]
    assert all(leg["violations"]["yaw_rate"] == 0.0 for leg in rec["legs"])


def test_diverted_by_a_current_against_it_the_vehicle_turns_back_and_does_the_task_it_still_can():
    """The same current with the tasks of the way round (1-2-5 (7) beats 1-4-5 (6) in still water): diverted
    on the way out, the vehicle turns back to waypoint 1 (stopped and turned there: no path turns back on the
    move within the limit), and TOM-P's route from there does task 4-5; it arrives with time left. Before,
    the route was cut and it went home with weight 0. No turn in the truth is beyond the limit."""
    rec = run_mission(load_scenario(text=AGAINST.format(tasks="[[1, 2, 6], [2, 3, 5], [3, 4, 5], [4, 5, 5]]"))
                      ).to_dict()
    assert rec["route_plans"][0]["sequence"] == [1, 2, 5]
    (rejoin,) = rec["rejoins"]
    assert rejoin["leg"] == [1, 2] and rejoin["to"] == 1 and rejoin["planned_tasks"] == 1
    assert rec["flown_sequence"] == [1, 1, 4, 5] and [leg.get("rejoin", False) for leg in rec["legs"]] == [
        False, True, False, False]
    assert not rec["route_cut"] and rec["weight_collected"] == 6.0 and rec["n_tasks_done"] == 1
    assert rec["arrived"] and rec["success"] and not rec["battery_out"] and rec["remaining_time_s"] > 1000.0
    assert all(leg["violations"]["yaw_rate"] == 0.0 for leg in rec["legs"])


def test_the_guard_never_diverts_a_leg_to_the_destination():
    """A leg that already goes home is not "diverted" home: no route cut is recorded (no task is dropped by
    it); a battery that cannot last is battery_out with how far the destination was."""
    extra = '[current]\nkind = "uniform"\nu = -1.2\n[forecast]\nkind = "none"'
    # 4 km against 1.2 m/s takes 3077 s; the still-water forecast says 1600 s, which fits 2600 s
    rec = run_mission(load_scenario(text=LINE.format(budget=2600, path="straight", extra=extra))).to_dict()
    assert not rec["route_cut"], rec["route_cut_reason"]
    assert rec["battery_out"] and not rec["arrived"] and len(rec["legs"]) == 1
    assert "before waypoint 2" in rec["failure"]
    # no world updates, no obstacles: every path re-plan is the guard looking for a faster way home,
    # at most one per 120 s of the leg
    leg = rec["legs"][0]
    assert 1 <= leg["path_replans"] <= leg["t_path_s"] / 120.0 + 1
    assert all(p["t_s"] - q["t_s"] >= 120.0 - 1e-6 for q, p in zip(leg["plans"][1:], leg["plans"][2:]))


def line_with_obstacle(budget: float, guard: str = "risk"):
    """LINE with a third waypoint off the line and a 900-m obstacle on the leg 2-3, in still water."""
    extra = ('[current]\nkind = "uniform"\nu = 0.0\n[forecast]\nkind = "none"\n'
             '[[obstacles]]\nx = 3000\ny = 1100\nradius = 900')
    text = (LINE.format(budget=budget, path="firefly", extra=extra)
            .replace("[4000, 0, 10]]", "[2000, 2000, 10], [4000, 0, 10]]")
            .replace("y = [-2000, 2000]", "y = [-1000, 3000]")
            .replace("observation_noise = 0.0", f'observation_noise = 0.0\nguard = "{guard}"')
            .replace('route = "greedy"', 'route = "milp"').replace("seed = 3", "seed = 4"))
    return load_scenario(text=text)


@pytest.mark.parametrize("guard, budget", [("reserve", 2450), ("risk", 2800)])
def test_the_guard_prices_the_last_legs_with_lopp_and_goes_home_the_way_that_fits(guard, budget):
    """TOM-P's edge estimates see the current, not obstacles: 1-2-3 is estimated at 2 x 1131 s = 2262 s, which
    fits 2450 s with the 3 % reserve (and 2800 s with P_home >= 0.999 in a forecast wrong by its default
    error, 0.1 m/s of bias: its 0.999 quantile is about 2690 s), but a 900-m obstacle sits on the leg 2-3, and
    LOP-P's path around it is about 19 % longer. The guard prices the route's last legs with LOP-P before
    flying them, TOM-P plans again with those prices and the vehicle goes straight home (1-3, 1600 s) with time
    left, instead of flying to 2 and running out of battery on the way home."""
    rec = run_mission(line_with_obstacle(budget, guard)).to_dict()
    assert rec["flown_sequence"] == [1, 3]
    assert rec["arrived"] and not rec["battery_out"] and rec["remaining_time_s"] > 700.0 and rec["success"]
    priced = {tuple(p["edge"]): p for p in rec["prices"]}
    assert priced[(2, 3)]["priced_s"] > 1.15 * priced[(2, 3)]["estimate_s"]
    assert abs(priced[(1, 2)]["priced_s"] / priced[(1, 2)]["estimate_s"] - 1.0) < 0.02  # open water: as estimated
    # with more battery the task is worth its detour: the priced route fits and is flown
    full = run_mission(line_with_obstacle(3200, guard)).to_dict()
    assert full["flown_sequence"] == [1, 2, 3] and full["arrived"]
    assert full["weight_collected"] > rec["weight_collected"]


# ---------------------------------------------------------------- arrived / route cut / exit code
@pytest.mark.parametrize("budget,code,arrived", [(405.0, 0, True), (300.0, 1, False)])
def test_route_cut_arrived_and_exit_code_rule(tmp_path, capsys, budget, code, arrived):
    # 1 km home at 2.5 m/s is 400 s: 405 s cannot hold the 3 % reserve (no route) yet gets home;
    # 300 s cannot get home at all
    p = tmp_path / "s.toml"
    p.write_text(LINE.format(budget=budget, path="straight", extra="").replace("[4000, 0, 10]", "[1000, 0, 10]"))
    got = main(["run", str(p), "--out", str(tmp_path / "o"), "--json", "--no-plots"])
    rec = json.loads(capsys.readouterr().out)
    assert got == code
    assert rec["route_cut"] and "no route" in rec["route_cut_reason"]
    assert rec["arrived"] is arrived and rec["success"] is arrived
    assert rec["battery_out"] is (not arrived)
    assert (rec["failure"] is None) is arrived


def test_a_seen_obstacle_is_believed_at_its_measured_size():
    """The truth draws an obstacle's radius from the prior's spread (radius, sigma); once the sonar sees it,
    the belief takes the measured radius with the sonar's sigma (keeping the nominal radius under the small
    sonar sigma under-covered a larger truth: a vehicle entered one in the 200-mission Monte Carlo)."""
    from mission.world import World

    extra = "[[obstacles]]\nx = 2000\ny = 300\nz = 10\nradius = 100\nsigma = 30\n" \
            "[[obstacles]]\nx = 2000\ny = 1900\nz = 10\nradius = 100\nsigma = 30\n"
    world = World(load_scenario(text=LINE.format(budget=4000, path="straight", extra=extra)), seed=5)
    truth = world.truth_obstacles.radius
    assert abs(truth[0] - 100.0) > 5.0  # the draw differs from the nominal size
    belief, _ = world.observe_obstacles(0.0, np.array([1700.0, 0.0, 10.0]), np.array([1.0, 0.0]))
    seen = world.last_seen
    assert seen[0] and not seen[1]
    assert belief.radius[0] == pytest.approx(truth[0]) and belief.sigma[0] == pytest.approx(world.sonar.sigma_m)
    assert belief.radius[1] == 100.0 and belief.sigma[1] == 30.0  # not seen: the prior
    # the inflated belief covers the true sphere whenever the centre error is within k sigma
    err = np.linalg.norm(belief.centres[0] - world.truth_obstacles.centres[0])
    assert err <= 3 * world.sonar.sigma_m and belief.radius[0] + 3 * belief.sigma[0] >= truth[0] + err


def test_inside_a_believed_margin_the_fallback_steps_out_rather_than_holds():
    """A vehicle a few metres inside an obstacle's believed margin (outside the truth: the sonar's noise moved
    the belief) cannot hold there safely, and every move starts at that same worst point: the fallback takes
    the step that ends farthest out, not a hold (which kept it inside, sweep after sweep)."""
    from mission.leg import choose_fallback
    from mission.synchron import _Mission

    m = _Mission(line_with_obstacle(3000), "greedy", "straight", 4, False)
    c = m.belief.obstacles.centres[0]
    r = m.belief.obstacles.radius[0] + m.lopp.k_sigma * m.belief.obstacles.sigma[0]
    toward = np.array([-1.0, -1.0, 0.0]) / np.sqrt(2.0)
    pos = c + (r + 0.5 * m.lopp.clearance_m) * toward
    pos[2] = 10.0
    action, step = choose_fallback(m.belief, pos, 0.0, m.cfg.hold_s, m.vehicle.speed, m.bounds, m.lopp.k_sigma,
                                   m.lopp.clearance_m)
    assert action.startswith("step away"), action
    end = m.world.follow(step, 0.0).advance(np.inf).samples[-1]
    assert np.linalg.norm((end - c)[:2]) > r + m.lopp.clearance_m + 50.0  # out of the margin, well clear


def test_a_leg_takes_its_price_as_first_plan_only_when_the_belief_is_the_same():
    """The guard's price of the next leg is the leg's first plan only when the obstacles believed are the
    same: a sweep that sees nothing new hands the planners the very same belief (lost obstacles left out
    alike), one that measures an obstacle another."""
    from mission.world import World

    scen = line_with_obstacle(3000)
    world = World(scen, 4)
    far = np.array([0.0, -900.0, 10.0])  # the obstacle is out of the sonar's range and view from here
    world._lost[:] = True  # as if its track were lost: the planners' belief is a subset
    a, _ = world.observe_obstacles(0.0, far, np.array([-1.0, 0.0]))
    b, _ = world.observe_obstacles(10.0, far, np.array([-1.0, 0.0]))
    assert a is b
    near = np.array([1900.0, 1100.0, 10.0])  # 200 m from its surface, looking at it: measured afresh
    c, _ = world.observe_obstacles(20.0, near, np.array([1.0, 0.0]))
    assert c is not b


def test_lopp_plans_turns_with_a_margin_the_truth_current_may_use():
    # an arc at 95 % of the yaw-rate limit in the believed still water is flown 10 % faster where the true
    # current runs along it (0.25 m/s): 104.5 % of the limit in the truth. LOP-P's problems keep turns within
    # 90 % of the limit, so they call that arc invalid and one at 89 % valid (98 % in the truth)
    from dataclasses import replace as _replace

    from mission.lopp import LOPP, Belief
    from models.obstacles import Obstacles
    from models.ocean import UniformCurrent
    from models.vehicle import VehicleLimits
    from planners.path.evaluation import path_result

    V = VehicleLimits()

    def arc_path(f):  # east 200 m, a quarter circle at f times the limit at 2.5 m/s, north 200 m
        R = V.speed / (f * V.max_yaw_rate)
        a = np.linspace(-np.pi / 2, 0.0, 400)[1:-1]
        xy = np.vstack([np.linspace([0, 0], [200, 0], 41), np.column_stack([200 + R * np.cos(a), R + R * np.sin(a)]),
                        np.linspace([200 + R, R], [200 + R, R + 200], 41)])
        return np.column_stack([xy, np.full(len(xy), 10.0)])

    none = Obstacles(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, bool))
    belief = Belief(current=UniformCurrent(0.0, 0.0), obstacles=none, terrain=None)
    area = ((-1000.0, 3000.0), (-1500.0, 1500.0), (0.0, 100.0))
    lopp = LOPP("straight")
    assert lopp.turn_margin == pytest.approx(0.1)
    verdicts = {}
    for f in (0.89, 0.95):
        S = arc_path(f)
        p = lopp.problem(S[0], S[-1], 0.0, belief, V, area)
        assert p.vehicle.max_yaw_rate == pytest.approx(0.9 * V.max_yaw_rate) and p.vehicle.speed == V.speed
        truth = path_result(_replace(p, current=UniformCurrent(0.25, 0.0), vehicle=V), S)
        verdicts[f] = (path_result(p, S).valid, truth.valid)
        # without the margin the believed verdict is the bare limit's
        bare = LOPP("straight", turn_margin=0.0).problem(S[0], S[-1], 0.0, belief, V, area)
        assert bare.vehicle == V and path_result(bare, S).valid
    assert verdicts == {0.89: (True, True), 0.95: (False, False)}
    with pytest.raises(ValueError, match="turn_margin"):
        LOPP("straight", turn_margin=0.5)


def test_lopp_judges_corners_at_the_ground_speed_plus_k_sigma_of_the_believed_currents_error():
    # an energy-aware leg: the speed polish slows the pieces beside a 40-degree corner (3 m runs) to the yaw-rate
    # cap in the believed 0.6 m/s current along the corner. The truth's current is 30 % stronger (3 sigma of a
    # 0.1 gain error): without the corner margin the leg is valid in the belief and 1 % over the limit in the
    # truth (the 10 % turn margin is not enough at 1.3 m/s over the ground); with the world's error model
    # (gain sigma 0.1, bias 0.02 m/s: current_error_m_s = hypot(0.06, 0.02)) the corner is judged 3 sigma
    # faster, the polish slows it further, and the leg is valid in the belief and within the limit in the truth
    import math
    from dataclasses import replace as _replace

    from mission.lopp import LOPP, Belief
    from models.energy import ENERGY, EnergyModel, drag_k
    from models.ocean import UniformCurrent
    from models.uncertainty import Uncertainty
    from models.vehicle import VehicleLimits
    from planners.path.evaluation import corner_yaw_rate, path_result
    from planners.problems import ProblemError

    V = VehicleLimits(speed=2.5, speed_range=(0.5, 2.5), energy=EnergyModel(hotel_w=40.0,
                                                                            propulsion_k=drag_k(0.2, 0.05, 0.4)))
    u = np.array([math.cos(math.radians(40)), math.sin(math.radians(40))])
    xy = np.array([[0.0, 0.0], [3, 0], [6, 0], [6 + 3 * u[0], 3 * u[1]], [6 + 6 * u[0], 6 * u[1]]])
    S = np.column_stack([xy, np.full(5, 10.0)])
    along = np.array([math.cos(math.radians(20)), math.sin(math.radians(20))])  # the corner's bisector
    believed, true = UniformCurrent(*(0.6 * along)), UniformCurrent(*(0.78 * along))
    area = ((-500.0, 500.0), (-500.0, 500.0), (0.0, 100.0))
    outcome = {}
    for model in (None, Uncertainty.for_measurement(0.1)):
        p = LOPP("straight", objective=ENERGY).problem(S[0], S[-1], 0.0, Belief(believed, None, None, None, model),
                                                      V, area)
        planned = path_result(p, S)  # the speed polish at the corner's cap
        truth = _replace(p, current=true, vehicle=V, k_sigma=0.0, current_error_m_s=0.0)  # as World.judge
        flown = path_result(truth, S, speeds=planned.speeds)
        outcome[model is not None] = (p.current_error_m_s, planned.valid, flown.violations["yaw_rate"])
    assert outcome[False][0] == 0.0 and outcome[False][1] and outcome[False][2] > 0.005  # valid, and breaks it
    error, valid, over = outcome[True]
    assert error == pytest.approx(math.hypot(0.06, 0.02), rel=1e-3)
    assert valid and over == 0.0  # valid, and safe in the truth
    # the rule: the corner's yaw rate at the ground speed plus the margin
    T = np.arange(5.0)  # 3 m/s along the track
    assert corner_yaw_rate(S, T, margin_m_s=0.5)[1] == pytest.approx(corner_yaw_rate(S, T)[1] * 3.5 / 3.0)
    with pytest.raises(ProblemError, match="current_error_m_s"):
        _replace(p, current_error_m_s=-0.1).validate()


def three_waypoints(path: str, budget: float, extra: str = "", still_water: bool = True):
    """LINE with a third waypoint off the line (1 (0, 0), 2 (2000, 2000), 3 (4000, 0): the destination), in
    still water unless ``extra`` sets the current."""
    if still_water:
        extra = '[current]\nkind = "uniform"\nu = 0.0\n[forecast]\nkind = "none"\n' + extra
    text = (LINE.format(budget=budget, path=path, extra=extra)
            .replace("[4000, 0, 10]]", "[2000, 2000, 10], [4000, 0, 10]]")
            .replace("y = [-2000, 2000]", "y = [-1000, 3000]")
            .replace('route = "greedy"', 'route = "milp"').replace("seed = 3", "seed = 4"))
    return load_scenario(text=text)


def test_a_leg_priced_on_an_invalid_path_counts_as_blocked():
    """The straight-line planner's path 2-3 runs through a 300-m obstacle: its time (1131 s) is no promise.
    The guard prices that leg as blocked, so TOM-P's next plan goes home directly (1-3) instead of flying to
    2 and meeting the obstacle there (the old code took 1-2-3 on the invalid path's time)."""
    rec = run_mission(three_waypoints("straight", 3200, "[[obstacles]]\nx = 3000\ny = 1000\nradius = 300")).to_dict()
    priced = {tuple(p["edge"]): p for p in rec["prices"]}
    assert not priced[(2, 3)]["valid"] and priced[(1, 2)]["valid"]
    assert rec["flown_sequence"] == [1, 3] and rec["arrived"] and rec["success"]
    # without the obstacle the task leg is flown
    assert run_mission(three_waypoints("straight", 3200)).to_dict()["flown_sequence"] == [1, 2, 3]


def test_a_track_cut_just_after_a_corner_is_judged_with_the_piece_it_was_cut_on():
    """A flight cut 0.2 m after a 40-deg corner of a path (the vehicle then holds or turns home): that turn
    was planned on 200-m pieces, within the yaw-rate limit; judged on the 0.2 m flown of the second piece it
    looked 100 times too fast (stress-23 at ad563bb: a hold right after a corner). A corner too sharp for the
    whole piece is still a violation."""
    from mission.world import Flight, World

    world = World(line(extra='[current]\nkind = "uniform"\nu = 0.0\n[forecast]\nkind = "none"'), seed=1)

    def cut_after_corner(piece_m):
        a = np.radians(40.0)
        S = np.array([[0.0, 0, 10], [200.0, 0, 10], [200.0 + piece_m * np.cos(a), piece_m * np.sin(a), 10]])
        flight = world.fly(S, 0.0)
        return flight, flight.until(float(flight.arrival_s[1]) + 0.2 / 2.5)

    whole, cut = cut_after_corner(200.0)
    assert whole.ahead is None and cut.ahead is not None and len(cut.samples) == 3
    assert world.judge(whole)["yaw_rate"] == 0.0
    assert world.judge(cut)["yaw_rate"] == 0.0 and world.judge(cut)["violation"] == 0.0
    bare = Flight(cut.samples, cut.arrival_s, cut.feasible)  # the same track without the piece it was cut on
    assert world.judge(bare)["yaw_rate"] > 0.0
    _, sharp = cut_after_corner(4.0)  # a 40-deg turn within 2 m: too fast however it is cut
    assert world.judge(sharp)["yaw_rate"] > 0.0


def test_holding_off_a_blocked_waypoint_the_guard_still_sends_the_vehicle_home_in_time():
    """A 300-m obstacle the forecast believes still drifts south (0.05 m/s) onto waypoint 2 and stays on it:
    near it the vehicle holds station sweep after sweep (no safe way on). The battery guard judges each hold
    too: once the way on and home from 2 no longer fit, it goes home directly. The old code checked only while
    flying, held two more minutes and arrived with 3.6 s of battery left (stress-97 held 17 times and ran out
    573 m short)."""
    extra = ('[current]\nkind = "uniform"\nv = -0.05\n[forecast]\nkind = "uniform"\nv = 0.0\n'
             '[[obstacles]]\nx = 2000\ny = 2350\nradius = 300\nmoving = true')
    rec = run_mission(three_waypoints("firefly:fireflies=20,iterations=30", 4000, extra, still_water=False)).to_dict()
    assert rec["route_cut"] and rec["arrived"] and rec["collisions"] == 0
    assert rec["remaining_time_s"] > 60.0
    out, _ = rec["legs"]
    assert out["outcome"] == "diverted" and len(out["fallbacks"]) >= 5
    assert all(f["action"] == "hold" for f in out["fallbacks"])
