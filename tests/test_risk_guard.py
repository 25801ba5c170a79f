"""The risk guard in the mission loop (mission.risk_policy): P_home re-checked after every leg and
every world update with LOP-P's own planned time for the leg in progress; the vehicle turned home, or
to a recovery waypoint, before P_home drops below 1 - eps; the model checked against the legs flown."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from mission.guard import BatteryGuard, Endurance, LegInProgress, RestOfRoute
from mission.risk import HomeEstimate
from mission.risk_policy import RiskPolicy, evidence_factor
from mission.synchron import _Mission
from mission.world import World
from models.ocean import GriddedCurrent, UniformCurrent
from models.scenario import load_scenario

#: a scenario of a few waypoints in open water, its current scripted by the test (the world's truth)
WORLD = """
base = "none"
seed = {seed}
[area]
x = {x}
y = {y}
depth = [0, 40]
[network]
positions = {positions}
task_edges = {tasks}
[mission]
end = {end}
time_budget_s = {budget}
observation_noise = {noise}
guard = "{guard}"
{recovery}
[current]
kind = "uniform"
[planners]
route = "milp"
path = "straight"
replan_every_s = 1000
"""

#: out 6 km east to the task (waypoint 2), home 6.1 km west to waypoint 3, 1 km north of the start; still
#: water at first (measured without error), 5600 s of battery: 1-2-3 is estimated at 4833 s
SCRIPTED = dict(seed=1, x=[-1000, 7000], y=[-2000, 3000], tasks=[[1, 2, 10]], end=3, budget=5600, noise=0.0)


def east_from(t_on: float, u: float = 1.0) -> GriddedCurrent:
    """Still water until t_on (s), then a uniform current of u m/s to the east."""
    t = np.array([0.0, t_on - 1.0, t_on, 1e6])
    U = np.zeros((4, 1, 2, 2))
    U[2:] = u
    return GriddedCurrent(t, np.array([0.0]), np.array([-1e5, 1e5]), np.array([-1e5, 1e5]), U, np.zeros_like(U))


def scripted_mission(guard: str, recovery: bool = False, u: float = 1.0, mission: list | None = None,
                     price_home_factor: float | None = None) -> dict:
    """The world update at 1000 s measures a 1 m/s current to the east (``u`` m/s): the rest of the leg out
    now takes 1000 s, the way home from waypoint 2 about 4055 s instead of 2433 s. ``mission``: the
    mission object is appended to it; ``price_home_factor``: the loop's (default: its own)."""
    positions = [[0, 0, 10], [6000, 0, 10], [0, 1000, 10]] + ([[3000, -500, 10]] if recovery else [])
    text = WORLD.format(**SCRIPTED, positions=positions, guard=guard, recovery="recovery = [4]" if recovery else "")
    scen = load_scenario(text=text)
    world = World(scen, 1)
    world.truth_current = east_from(1000.0, u)
    m = _Mission(scen, "milp", "straight", 1, False, world=world)
    if price_home_factor is not None:
        m.cfg = replace(m.cfg, price_home_factor=price_home_factor)
    if mission is not None:
        mission.append(m)
    return m.run().to_dict()


def test_a_world_update_that_slows_the_home_leg_turns_the_vehicle_home():
    """At 1000 s the vehicle is 2.5 km out; the rest of the leg (1000 s) and then home from waypoint 2
    (4055 s in the new map) no longer fit the 4590 s left, though home from waypoint 2 as estimated when the
    route was planned (2433 s, in still water) would. The risk guard re-checks P_home with the new map at
    the next sweep and turns home, arriving with time left. So does the fixed-reserve guard, as LOP-P
    prices the way home in the new map; with the way home priced by the plan's estimate alone (no LOP-P
    price mid-leg: ``price_home_factor`` 0, the old code) it flew on to waypoint 2 and ran out of battery
    650 m short of home."""
    rec = scripted_mission("risk")
    plan = rec["route_plans"][0]
    assert plan["sequence"] == [1, 2, 3] and plan["p_home"] >= 0.999 and plan["members"] == 32
    out, home = rec["legs"]
    assert out["outcome"] == "diverted" and 1000.0 <= out["t_path_s"] <= 1000.0 + 10.0 + 1e-6
    assert home["abort"] and home["edge"] == [1, 3]
    assert rec["route_cut"] and "P_home >= 0.999" in rec["route_cut_reason"]
    assert rec["arrived"] and not rec["battery_out"] and rec["success"] and rec["remaining_time_s"] > 2000.0
    reserve = scripted_mission("reserve")
    assert reserve["flown_sequence"] == [1, 3] and reserve["arrived"] and reserve["remaining_time_s"] > 2000.0
    old = scripted_mission("reserve", price_home_factor=0.0)
    assert old["flown_sequence"] == [1, 2] and old["battery_out"] and not old["arrived"]


def test_diverted_mid_leg_with_time_to_spare_the_vehicle_plans_the_route_again_from_a_waypoint_near_it():
    """The scripted update of the test above, with a second, smaller task (weight 5) on the edge from the
    start to waypoint 4, 2 km south of it: too far to add to the first route (1-4-2-3 takes 5763 s of the
    5600 s). Diverted at 1000 s, 2.5 km out, with 4590 s left, the vehicle does not end the mission: from
    the waypoints near it (the start it left, waypoint 4) TOM-P finds a route home through the small task
    that P_home passes, the vehicle flies to the best of them (a leg that collects nothing itself), does
    the task and arrives home with time left. Before, it went home from where it was: weight 0."""
    text = WORLD.format(**(SCRIPTED | {"tasks": [[1, 2, 10], [1, 4, 5]]}), guard="risk", recovery="",
                        positions=[[0, 0, 10], [6000, 0, 10], [0, 1000, 10], [0, -2000, 10]])
    scen = load_scenario(text=text)
    world = World(scen, 1)
    world.truth_current = east_from(1000.0)
    rec = _Mission(scen, "milp", "straight", 1, False, world=world).run().to_dict()
    assert rec["route_plans"][0]["sequence"] == [1, 2, 3]
    out, back = rec["legs"][:2]
    assert out["outcome"] == "diverted" and not out.get("rejoin")
    (rejoin,) = rec["rejoins"]
    assert rejoin["leg"] == [1, 2] and rejoin["to"] in (1, 4) and rejoin["planned_tasks"] == 1
    assert back["rejoin"] and back["outcome"] == "arrived" and back["edge"][1] == rejoin["to"]
    assert {1, 4} <= set(rec["flown_sequence"]) and rec["flown_sequence"][-1] == 3
    assert rec["n_tasks_done"] == 1 and rec["weight_collected"] >= 5.0
    assert rec["arrived"] and rec["success"] and not rec["battery_out"] and rec["remaining_time_s"] > 0.0


def test_an_invalid_paths_time_does_not_divert_the_vehicle_before_lopp_is_asked_again(monkeypatch):
    """Mid-leg the path followed is invalid (here a loop out of the area) and, priced on its 7600 s, the
    way on does not fit the 5600 s. An invalid path's time promises nothing: LOP-P is asked once more from
    where the vehicle is. When it returns a valid path that fits, the vehicle flies on (before: diverted
    on the invalid path's time); when it finds none, the vehicle is diverted."""
    from mission.leg import LegFlight
    from mission.lopp import Replan
    from planners.path.evaluation import path_result

    text = WORLD.format(**SCRIPTED, positions=[[0, 0, 10], [6000, 0, 10], [0, 1000, 10]], guard="risk",
                        recovery="")
    scen = load_scenario(text=text)
    m = _Mission(scen, "milp", "straight", 1, False, world=World(scen, 1))
    plan = m.plan_fitting_route()
    assert plan.sequence == [0, 1, 2]

    def leg_on(replanned):
        leg = LegFlight(m, 1, plan.t_eps_s[0], 0, onward=m._rest_of_route(plan, 0, price=False))
        leg.plan()
        assert leg.path.valid
        good = leg.path
        loop = np.array([[0.0, 0.0, 10.0], [3000.0, -9000.0, 10.0], [6000.0, 0.0, 10.0]])
        leg.path = path_result(leg._problem(), loop)
        assert not leg.path.valid and leg.path.travel_time_s > 7000.0
        new = good if replanned else leg.path
        monkeypatch.setattr(m.lopp, "replan", lambda problem, old, seed, on_the_way=True: Replan(new, replanned, new))
        leg.guard_the_way_on()
        return leg

    leg = leg_on(replanned=True)
    assert leg.outcome == "arrived" and leg.path.valid and leg.replans == 1
    leg = leg_on(replanned=False)
    assert leg.outcome == "diverted" and leg.replans == 1


def vortex_from(t_on: float, centre, strength: float, radius: float) -> GriddedCurrent:
    """Still water until t_on (s), then a Lamb vortex (``strength`` m^2/s, core ``radius`` m) at ``centre``
    (m), on a 50-m grid."""
    from models.ocean import LambVortexField

    xs, ys = np.arange(-1000.0, 7001.0, 50.0), np.arange(-2000.0, 4001.0, 50.0)
    X, Y = np.meshgrid(xs, ys)
    c = LambVortexField(np.array([centre]), np.array([strength]), np.array([radius])).velocity(
        np.stack([X, Y, np.full_like(X, 10.0)], axis=-1))
    U = np.zeros((4, 1) + X.shape)
    V = np.zeros_like(U)
    U[2:, 0], V[2:, 0] = c[..., 0], c[..., 1]
    return GriddedCurrent(np.array([0.0, t_on - 1.0, t_on, 1e6]), np.array([0.0]), ys, xs, U, V)


def test_a_way_home_a_new_map_slows_is_estimated_afresh_before_the_vehicle_is_turned(monkeypatch):
    """Out 6 km east to the task, home 6.7 km to waypoint 3 (3 km north of the start); at 1000 s a vortex
    (peak 2.37 m/s against the vehicle's 2.5) appears across the middle of the way home. Carried into the
    new map by the ratio of its polyline's times, the way home (2683 s in still water) no longer fits and
    the vehicle would be turned home with no task done (weight 0, as before). Estimated afresh in the new
    map, TOM-P's estimate goes round the vortex and fits: the vehicle flies on, does the task and arrives.
    (The estimates alone: LOP-P's price of the way home mid-leg is off, ``price_home_factor`` 0, as this
    test's straight-line planner, unlike TOM-P's estimate, cannot go round the vortex.)"""
    import mission.synchron as ms

    text = WORLD.format(**(SCRIPTED | {"y": [-2000, 4000], "budget": 5900}), guard="risk", recovery="",
                        positions=[[0, 0, 10], [6000, 0, 10], [0, 3000, 10]])
    scen = load_scenario(text=text)

    def fly():
        world = World(scen, 1)
        world.truth_current = vortex_from(1000.0, (3000.0, 1500.0), 7000.0, 300.0)
        mission = _Mission(scen, "milp", "straight", 1, False, world=world)
        mission.cfg = replace(mission.cfg, price_home_factor=0.0)
        return mission.run().to_dict()

    rec = fly()
    assert rec["route_plans"][0]["sequence"] == [1, 2, 3]
    assert rec["legs"][0]["outcome"] == "arrived" and rec["flown_sequence"] == [1, 2, 3]
    assert rec["n_tasks_done"] == 1 and rec["weight_collected"] >= 10.0
    assert rec["arrived"] and not rec["battery_out"] and rec["success"] and rec["remaining_time_s"] > 0.0
    monkeypatch.setattr(ms._Mission, "renew_estimates", lambda self: False)  # the carried estimates alone
    old = fly()
    assert old["legs"][0]["outcome"] == "diverted" and old["weight_collected"] == 0.0


def test_a_guards_price_of_an_earlier_map_is_never_taken_for_this_maps_time():
    """A LOP-P price of the edge home made in an earlier map (2433 s, in still water): planned with, the
    guard's fastest way home carries it from that map (not as a time of this one); estimated afresh in a map
    whose current slows the edge (1 m/s against), the way home takes the fresh estimate (about 4055 s),
    not the old price (the scripted test above flew on to an empty battery on it)."""
    text = WORLD.format(**SCRIPTED, positions=[[0, 0, 10], [6000, 0, 10], [0, 1000, 10]], guard="risk",
                        recovery="")
    scen = load_scenario(text=text)
    m = _Mission(scen, "milp", "straight", 1, False, world=World(scen, 1))
    old_map = m.belief.current
    m.plan_route()
    m.belief = replace(m.belief, current=UniformCurrent(0.0))  # a world update: a new map (still water)
    m.priced[(1, 2)] = (2433.0, 2433.0, 0.0, old_map)
    m.plan_route()
    (direct,) = m.ways_home(1)
    assert direct.times_s == (2433.0,) and direct.estimated_in == (old_map,)  # carried from its own map
    m.belief = replace(m.belief, current=UniformCurrent(1.0))  # the next map, 1 m/s east: estimated afresh
    assert m.renew_estimates() and not m.renew_estimates()
    (direct,) = m.ways_home(1)
    assert direct.times_s[0] == pytest.approx(6083.0 / 1.5, rel=0.02) and direct.estimated_in == (m.belief.current,)


def test_tomps_check_of_a_route_carries_an_earlier_maps_price_as_the_guard_does():
    """The edge home was priced by LOP-P in a map with 0.5 m/s of current; in this map (still water) TOM-P's
    P_home of its route and the guard's check of the same route at the waypoint are the same number: both
    carry the price from its own map. (TOM-P took the price as a time of this map, the guard carried it:
    at the default mission's waypoint 4 TOM-P passed a route at 0.99901 that the guard refused at 0.99896,
    six times, and the route was cut.)"""
    text = WORLD.format(**(SCRIPTED | {"budget": 6400}), positions=[[0, 0, 10], [6000, 0, 10], [0, 1000, 10]],
                        guard="risk", recovery="")
    scen = load_scenario(text=text)
    m = _Mission(scen, "milp", "straight", 1, False, world=World(scen, 1))
    old_map = UniformCurrent(0.5)
    m.priced[(1, 2)] = (3000.0, 3000.0, 0.0, old_map)
    m.plan_route()
    plan = m.rec.route_plans[-1]
    assert plan["sequence"] == [1, 2, 3] and m._priced_in == {(1, 2): old_map}
    tomp_plan = m._tomp_plan(m.node, m.remaining)
    guard = m._route_check(tomp_plan, -1)
    assert tomp_plan.home.p_home == pytest.approx(guard.home.p_home, rel=1e-9)
    assert tomp_plan.home.quantile_s == pytest.approx(guard.home.quantile_s, rel=1e-9)
    assert guard.home.mean_s == pytest.approx(2400.0 + 2433.0, rel=0.02)  # 3000 s against 0.5 m/s: 2433 s in still water


def test_with_a_recovery_waypoint_the_vehicle_collects_the_task_and_is_recovered_there():
    """Waypoint 4 (3 km out, 500 m south) is a recovery point: from waypoint 2 it is about 2030 s away in the
    new current, so the guard lets the vehicle fly on to the task; at waypoint 2 no route reaches the
    destination with P_home >= 0.999, and the cut route goes to waypoint 4, where the mission ends."""
    rec = scripted_mission("risk", recovery=True)
    assert rec["flown_sequence"] == [1, 2, 4] and rec["weight_collected"] == 10.0
    assert rec["route_cut"] and rec["recovered_at"] == 4 and not rec["arrived"] and not rec["battery_out"]
    assert rec["success"] and rec["failure"] is None and rec["guard"]["recovery"] == [4]


def test_a_leg_slowed_by_a_current_the_next_map_measures_is_judged_in_that_map():
    """A 0.7 m/s current to the west from 1000 s: the leg out, estimated at 2400 s in still water, takes
    2944 s (the rest, 3.5 km, at 1.8 m/s from the update on). The maps measured from 1000 s on are right,
    so the leg says nothing against the model: the guard judges it in the map it ended in (the stretch
    from that map's update at 2000 s, 944 s, against LOP-P's planned 944 s) and the way home is expected as
    estimated. Judged against its T_eps (2400 s), the leg scaled every expected time 1.23 times: home
    from waypoint 2 (1908 s, 2656 s left) no longer fitted with P_home >= 0.999 and the route was cut."""
    box = []
    rec = scripted_mission("risk", u=-0.7, mission=box)
    out = rec["legs"][0]
    assert out["edge"] == [1, 2] and out["t_eps_s"] == pytest.approx(2400.0, rel=0.01)
    assert out["t_path_s"] == pytest.approx(1000.0 + 3500.0 / 1.8, rel=0.01)
    guard = box[0].guard
    flown, planned = guard.flown[0]
    assert flown == pytest.approx(out["t_path_s"] - 2000.0, abs=1.0) and flown == pytest.approx(planned, rel=0.01)
    assert guard.time_factor() == 1.0
    assert rec["flown_sequence"] == [1, 2, 3] and not rec["route_cut"] and rec["arrived"] and rec["success"]
    assert rec["weight_collected"] == 11.0  # the task and the transit home (a cut route: 10)
    assert rec["remaining_time_s"] > 700.0


# ----------------------------------------------------------------------- the policy's pieces


def test_the_legs_flown_scale_the_times_only_when_they_say_so_beyond_the_noise():
    rng = np.random.default_rng(4)
    te = rng.uniform(300.0, 1500.0, 12)
    right = te * np.exp(rng.normal(0.0, 0.03, 12))  # the model's own noise: the factor stays 1
    assert evidence_factor(list(zip(right, te))) == 1.0
    slow = te * 1.2 * np.exp(rng.normal(0.0, 0.03, 12))  # 20 % slow throughout: believed
    f = evidence_factor(list(zip(slow, te)))
    assert f == pytest.approx(1.2, rel=0.03)
    assert evidence_factor([(90.0, 60.0)]) == 1.0  # a 60-s leg says too little
    assert evidence_factor([(1100.0, 1000.0)]) == pytest.approx(1.1)  # one long leg 10 % slow: beyond 2 x 3.5 %
    assert evidence_factor([(1050.0, 1000.0)]) == 1.0  # 5 %: within the noise


class _CountingModel:
    """A risk model whose rest of route takes ``quantile_s`` at the 1 - eps level when fresh."""

    risk = 0.001

    def __init__(self, quantile_s: float):
        self.quantile_s = quantile_s
        self.calls = 0
        self.cpu_s = 0.0

    def home(self, rest, remaining_s, now, belief, point):
        self.calls += 1
        q = self.quantile_s(rest) if callable(self.quantile_s) else self.quantile_s
        return HomeEstimate(1.0 if q <= remaining_s else 0.0, q, q, 1.0, 32, self.risk, remaining_s)


def test_mid_leg_the_margin_is_carried_forward_and_estimated_afresh_before_it_turns_the_vehicle():
    """A fresh estimate on a new path; while the vehicle keeps to its plan on the same path in the same
    belief the margin carries (no new estimate); when it falls behind by more than the margin, P_home is
    estimated afresh (here: it still fits, the rest being shorter than feared) before any diversion."""
    path = np.array([[0.0, 0.0, 10.0], [2500.0, 0.0, 10.0]])
    model = _CountingModel(lambda rest: rest.leg.rest_s + 1500.0)  # the rest of the leg, then 1500 s home
    belief = object()
    guard = BatteryGuard(RiskPolicy(model, lambda: belief, lambda: None), Endurance(3000.0))

    def at(t, rest_s):
        return RestOfRoute(LegInProgress(rest_s, t, 1000.0 - rest_s, path=path), ((1, 0),), (1200.0,))

    assert guard.fits(at(0.0, 1000.0), 0.0) and model.calls == 1  # 2500 s of 3000 s: a 500-s margin
    assert guard.fits(at(400.0, 600.0), 400.0) and model.calls == 1  # on plan: carried
    assert guard.fits(at(700.0, 600.0), 700.0) and model.calls == 1  # 300 s behind, within the margin
    model.quantile_s = lambda rest: rest.leg.rest_s + 1400.0  # a fresh estimate now would say 100 s less
    assert guard.fits(at(1000.0, 550.0), 1000.0) and model.calls == 2  # 550 s behind: estimated afresh, fits
    model.quantile_s = lambda rest: rest.leg.rest_s + 2000.0  # the new estimate no longer fits
    assert not guard.fits(at(1200.0, 700.0), 1200.0) and model.calls == 3
    other = object()  # a world update: estimated afresh at once
    guard.policy._belief = lambda: other
    guard.fits(at(1210.0, 690.0), 1210.0)
    assert model.calls == 4


def test_the_risk_policy_keeps_no_reserve_share_and_says_its_terms():
    policy = RiskPolicy(_CountingModel(0.0), lambda: None, lambda: None)
    assert policy.route_share([]) == 0.0 and policy.reserve([]) == 0.0
    assert policy.terms([]) == "P_home >= 0.999"
    assert "scaled by 1.20" in policy.terms([(1200.0, 1000.0), (2400.0, 2000.0)])
    assert math.isclose(policy.time_factor([(1200.0, 1000.0), (2400.0, 2000.0)]), 1.2)


# ----------------------------------------------------------------------- mid-leg: any way home that fits

#: a task out east (1-2), then north (2-3) and a second task west to the destination (3-4); the direct way
#: home from waypoint 2 (the diagonal 2-4) crosses a band of 1.7 m/s current against it (the vehicle: 2.5 m/s),
#: measured with a 10 % gain error: a truth 1.6 sigma stronger than measured would stop the vehicle there
DETOUR = WORLD.format(seed=2, x=[-1000, 5000], y=[-1000, 4000], positions=[[0, 0, 10], [4000, 0, 10],
                      [4000, 3000, 10], [0, 3000, 10]], tasks=[[1, 2, 10], [3, 4, 10]], end=4, budget=6000,
                      noise=0.1, guard="risk", recovery="")


def band_against_the_diagonal(speed: float = 1.7) -> GriddedCurrent:
    """``speed`` m/s towards the south-east (against the diagonal from waypoint 2 to 4) in the square
    x 1500-2500 m, y 1000-2000 m, fading to still water 500 m beyond it; still water elsewhere."""
    x = np.array([-1e5, 1000.0, 1500.0, 2500.0, 3000.0, 1e5])
    y = np.array([-1e5, 500.0, 1000.0, 2000.0, 2500.0, 1e5])
    U, V = np.zeros((1, 1, 6, 6)), np.zeros((1, 1, 6, 6))
    U[0, 0, 2:4, 2:4], V[0, 0, 2:4, 2:4] = 0.8 * speed, -0.6 * speed
    return GriddedCurrent(np.array([0.0]), np.array([0.0]), y, x, U, V)


def test_mid_leg_the_guard_flies_on_while_the_rest_of_the_route_gets_home(monkeypatch):
    """The route 1-2-3-4 gets home with P_home >= 0.999 (it avoids the band). On the first leg the fastest
    way home from waypoint 2, the diagonal through the band, has P_home below 0.999 (the gain error's tail):
    the old guard, asking only for that way, turned the vehicle home at its first sonar sweep with 5990 s of
    6000 s left and no task done. The rest of the route as planned still fits, so the guard flies on, and
    the vehicle collects both tasks and arrives."""
    import mission.detours as detours

    # the diagonal's estimate kept through the band (no slow-water detour round it), as the old guard saw it
    monkeypatch.setattr(detours, "SLOW_FRACTION", 0.0)
    scen = load_scenario(text=DETOUR)
    world = World(scen, 2)
    world.truth_current = band_against_the_diagonal()
    mission = _Mission(scen, "milp", "straight", 2, False, world=world)
    rec = mission.run().to_dict()
    plan = rec["route_plans"][0]
    assert plan["sequence"] == [1, 2, 3, 4] and plan["p_home"] >= 0.999
    assert rec["flown_sequence"] == [1, 2, 3, 4] and not rec["route_cut"]
    assert rec["weight_collected"] == 21.0 and rec["arrived"] and rec["success"]
    # the fastest way home from waypoint 2 alone, as the old guard weighed it after the first sweep
    first = LegInProgress(1590.0, 10.0, 10.0, path=np.array([[25.0, 0.0, 10.0], [4000.0, 0.0, 10.0]]))
    direct = RestOfRoute(None, ((1, 3),), (float(mission.estimates.times[1, 3]),))
    # today's fastest way home from waypoint 2 is by waypoint 3 (the route's rest), not the diagonal
    (fastest,) = mission.ways_home(1, RestOfRoute(None, ((1, 2), (2, 3)), (1200.0, 1600.0)))
    assert fastest.edges == ((1, 2), (2, 3)) and fastest.need_s < direct.need_s
    home = mission.risk.home(replace(direct, leg=first), 5990.0, 10.0, mission.belief.current,
                             mission.estimates.times)
    assert home.p_home < 0.999


def test_check_any_turns_the_vehicle_only_when_no_way_home_fits():
    """The leg then each way home: flies on when one fits (the one that fitted is asked first next time),
    turns when none does."""
    path = np.array([[0.0, 0.0, 10.0], [2500.0, 0.0, 10.0]])
    need = {((1, 0),): 2500.0, ((1, 2), (2, 0)): 1800.0}  # the way's time at the 1 - eps level after the leg
    model = _CountingModel(lambda rest: rest.leg.rest_s + need[rest.edges])
    belief = object()
    guard = BatteryGuard(RiskPolicy(model, lambda: belief, lambda: None), Endurance(3000.0))
    leg = LegInProgress(1000.0, 0.0, 0.0, path=path)
    ways = [RestOfRoute(None, ((1, 0),), (1200.0,)), RestOfRoute(None, ((1, 2), (2, 0)), (700.0, 900.0))]
    v = guard.check_any(leg, ways, 0.0)
    assert v.fits and v.home.quantile_s == 2800.0 and model.calls == 2  # direct 3500 s > 3000 s; onward fits
    assert guard.check_any(leg, ways, 0.0).fits and model.calls == 2  # the onward way first: carried
    need[((1, 2), (2, 0))] = 2200.0
    other = object()  # a world update: both ways estimated afresh, neither fits
    guard.policy._belief = lambda: other
    assert not guard.check_any(leg, ways, 0.0).fits and model.calls == 4


def cut_at_the_start(rescue: bool) -> dict:
    """Waypoints 1 (4000, 0), 2 (4000, 3000) and the destination 3 (0, 3000); the direct edge 1-3 crosses
    2.5 m/s of water against it (faster than the vehicle), so TOM-P's straight-line estimate of it is
    infinite and the fastest way home is by waypoint 2 (2800 s). The route is cut at the start."""
    text = WORLD.format(seed=2, x=[-1000, 5000], y=[-1000, 4000], tasks=[[2, 3, 10]], end=3, budget=9000,
                        positions=[[4000, 0, 10], [4000, 3000, 10], [0, 3000, 10]], noise=0.0, guard="risk",
                        recovery="")
    scen = load_scenario(text=text)
    world = World(scen, 2)
    world.truth_current = band_against_the_diagonal(2.5)
    mission = _Mission(scen, "milp", "straight", 2, False, world=world)
    mission.tomp.estimator = "straight-forecast"  # no detour round the band in the estimates
    if not rescue:
        mission.lopp.rescue_planner = None  # LOP-P finds no valid direct path (stress-78027's firefly)
    mission.plan_route()
    assert mission.way_home(0, 2).edges == ((0, 1), (1, 2))
    mission.cut_route("test")
    return mission.rec.to_dict()


def test_a_cut_route_flies_home_by_the_fastest_way_when_lopp_finds_no_direct_path():
    """Without a valid direct path the vehicle flies the estimates' fastest way, edge by edge, and arrives
    with 6200 s left; flown direct (the old code), the battery ran out 3241 m short."""
    rec = cut_at_the_start(rescue=False)
    assert rec["flown_sequence"] == [1, 2, 3] and not rec["battery_out"]
    assert [leg["abort"] for leg in rec["legs"]] == [True, True]
    assert rec["remaining_time_s"] == pytest.approx(9000.0 - 2800.0, abs=5.0)


def test_a_cut_route_flies_the_direct_leg_when_lopp_plans_it_valid_and_faster():
    """The rescue plans the direct leg round the band in less than the 2800 s by waypoint 2: flown."""
    rec = cut_at_the_start(rescue=True)
    assert rec["flown_sequence"] == [1, 3] and not rec["battery_out"]
    assert rec["legs"][0]["status"] == "valid" and rec["legs"][0]["t_path_s"] < 2800.0


def test_a_waypoint_an_obstacles_clearance_covers_is_given_up_and_the_route_planned_again():
    """A static obstacle 50 m from waypoint 2 (radius 45 m, sigma 1 m): its clearance (radius + 3 sigma +
    10 m) covers the waypoint, so no path can end there. The guard's prices are off (they would price the
    leg as blocked at the start). After GOAL_BLOCKED_S near it the vehicle gives the waypoint up, plans
    again from waypoint 1 and does task 1-3's 6, with 3563 s left; before, it held 103 times (7337 s) until
    no time was left and went home with nothing done (stress-80002: weight 21 against the reserve's 70)."""
    from mission.leg import GOAL_BLOCKED_S

    text = WORLD.format(seed=3, x=[-1000, 4000], y=[-1000, 3000], tasks=[[1, 2, 10], [3, 4, 5]], end=4,
                        positions=[[0, 0, 10], [3000, 0, 10], [3000, 2000, 10], [0, 2000, 10]], budget=9000,
                        noise=0.0, guard="risk", recovery="")
    text += "[[obstacles]]\nx = 3000\ny = 50\nz = 10\nradius = 45\nsigma = 1\n"
    mission = _Mission(load_scenario(text=text), "milp", "straight", 3, False)
    mission.cfg = replace(mission.cfg, price_legs=0)
    rec = mission.run().to_dict()
    first = rec["legs"][0]
    assert first["edge"] == [1, 2] and first["outcome"] == "diverted"
    assert first["t_path_s"] < 1100.0 + GOAL_BLOCKED_S + 60.0  # the way there, the wait, one hold
    (row,) = rec["rejoins"]
    assert row["reason"] == "waypoint 2 within an obstacle's clearance" and row["to"] == 1
    assert rec["arrived"] and rec["weight_collected"] == 6.0 and rec["remaining_time_s"] > 3000.0
    assert rec["collisions"] == 0 and 2 not in rec["flown_sequence"]
    # a battery-out failure at waypoint 2 would say why no path reached it; at waypoint 3 nothing
    assert mission._blocked_note(1) == " (the waypoint lay within an obstacle's clearance)"
    assert mission._blocked_note(2) == ""


def _polyline(points, step_m: float = 10.0) -> np.ndarray:
    """The polyline through ``points`` (k, 3) m, sampled every ``step_m`` m or less."""
    P = np.asarray(points, float)
    pieces = [np.linspace(a, b, max(int(np.ceil(np.linalg.norm(b - a) / step_m)), 1), endpoint=False)
              for a, b in zip(P[:-1], P[1:])]
    return np.vstack(pieces + [P[-1:]])


def detoured_way_home(factor: float, detour: bool = True) -> _Mission:
    """Out 6 km east to the task (waypoint 2), home to waypoint 3 at (0, 3000): 1-2-3 is estimated at
    5083 s of the 5700 s. A known static obstacle sits on the edge 2-3, which TOM-P's estimate does not
    see. LOP-P (straight lines) goes round it by (6000, 4000) and (0, 4000): 11 km, 4400 s; so the fastest
    way home from waypoint 2 is by the start (3600 s). The route's last legs are not priced at the
    waypoints (``price_legs`` 0, as on a route of more than four legs): only the guard's way home mid-leg
    can see the detour (``price_home_factor``). ``detour`` False: LOP-P flies the straight line (invalid)."""
    from planners.path.evaluation import path_result

    text = WORLD.format(**(SCRIPTED | {"budget": 5700, "y": [-2000, 5000]}), guard="risk", recovery="",
                        positions=[[0, 0, 10], [6000, 0, 10], [0, 3000, 10]])
    text += "[[obstacles]]\nx = 3000\ny = 1500\nz = 10\nradius = 100\nsigma = 1\n"
    mission = _Mission(load_scenario(text=text), "milp", "straight", 1, False)
    mission.cfg = replace(mission.cfg, price_legs=0, price_home_factor=factor)
    plan = mission.lopp.plan_turning
    path = _polyline([[6000, 0, 10], [6000, 4000, 10], [0, 4000, 10], [0, 3000, 10]])

    def round_the_obstacle(problem, *args, **kwargs):
        if np.allclose(problem.start, path[0]) and np.allclose(problem.goal, path[-1]):
            return path_result(problem, path)
        return plan(problem, *args, **kwargs)

    if detour:
        mission.lopp.plan_turning = round_the_obstacle
    return mission


def test_the_way_home_from_a_legs_goal_is_priced_by_lopp_when_the_battery_could_not_fly_it_twice():
    """Mid-leg, a way home that what remains after the leg could fly at twice its estimate is not priced;
    one it could not is priced by LOP-P first (the direct edge's detour is slower than the way by the
    start, which is then the fastest), and the rest of the route as planned takes LOP-P's price too
    (mc-79137: it passed at its planned 545 s while LOP-P had just priced it 1477 s)."""
    mission = detoured_way_home(2.0)
    mission.plan_route()
    onward = RestOfRoute(None, ((1, 2),), (2683.3,), ())
    (way,) = mission.ways_home(1, onward, LegInProgress(100.0), 100.0)  # 5600 s after the leg
    assert way.edges == ((1, 2),) and way.times_s == pytest.approx((2683.3,), abs=0.1)
    assert not mission.rec.prices
    (way, rest) = mission.ways_home(1, onward, LegInProgress(2400.0), 2400.0)  # 3300 s after the leg
    assert way.edges == ((1, 0), (0, 2)) and way.times_s == pytest.approx((2400.0, 1200.0), abs=0.1)
    assert [p["edge"] for p in mission.rec.prices] == [[2, 3], [2, 1], [1, 3]]
    assert all(p["valid"] for p in mission.rec.prices)
    assert rest.edges == ((1, 2),) and rest.times_s == pytest.approx((4400.0,), abs=0.5)
    assert mission.ways_home(1, onward, LegInProgress(2400.0), 2400.0)[0].edges == way.edges
    assert len(mission.rec.prices) == 3  # priced in this belief: not planned again
    assert all(p["for"] == "home" for p in mission.rec.prices) and not mission.priced  # the guard's alone ...
    mission._adopt_home_prices()  # ... until it acts on them
    assert set(mission.priced) == {(1, 2), (1, 0), (0, 2)} and mission.priced[(1, 2)][0] == pytest.approx(4400.0)
    del mission._guard_prices[(1, 0)]  # a way as fast as the one priced from waypoint 2 (3600 s): not priced
    assert mission.ways_home(1, onward, LegInProgress(2400.0), 2400.0)[0].edges == way.edges
    assert len(mission.rec.prices) == 3


def test_a_leg_whose_goal_lopp_finds_no_fast_way_home_from_is_not_flown():
    """The vehicle does not fly out to waypoint 2: the way home from it, as LOP-P priced it (3600 s by the
    start), does not fit the 3300 s that would remain, and it goes home with 4500 s left. Without the
    pricing (the old code) it flew to waypoint 2 and, on the detour, ran out of battery short of home."""
    rec = detoured_way_home(2.0).run().to_dict()
    assert rec["route_plans"][0]["sequence"] == [1, 2, 3]
    assert rec["flown_sequence"] == [1, 3] and rec["arrived"] and rec["remaining_time_s"] > 4000.0
    old = detoured_way_home(0.0).run().to_dict()
    assert old["flown_sequence"] == [1, 2] and old["battery_out"] and not old["arrived"]


def test_a_way_home_lopp_finds_no_valid_path_for_mid_leg_keeps_its_estimate():
    """Firefly alone finds no valid path on many a leg ahead that the vehicle, once there, flies round
    (stress-80110): mid-leg such a leg is not priced as blocked. Here the straight line through the
    obstacle is not valid: the way home stays the direct edge at its estimate, and the try is recorded
    and not repeated in the same belief."""
    mission = detoured_way_home(2.0, detour=False)
    mission.plan_route()
    (way,) = mission.ways_home(1, None, LegInProgress(2400.0), 2400.0)
    assert way.edges == ((1, 2),) and way.times_s == pytest.approx((2683.3,), abs=0.1)
    assert [(p["edge"], p["valid"]) for p in mission.rec.prices] == [([2, 3], False)]
    mission.ways_home(1, None, LegInProgress(2400.0), 2400.0)
    assert len(mission.rec.prices) == 1 and (1, 2) not in mission.priced
