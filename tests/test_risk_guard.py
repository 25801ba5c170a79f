"""The risk guard in the mission loop (mission.risk_policy): P_home re-checked after every leg and
every world update with LOP-P's own planned time for the leg in progress; the vehicle turned home, or
to a recovery waypoint, before P_home drops below 1 - eps; the model checked against the legs flown."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mission.guard import BatteryGuard, Endurance, LegInProgress, RestOfRoute
from mission.risk import HomeEstimate
from mission.risk_policy import RiskPolicy, evidence_factor
from mission.synchron import _Mission
from mission.world import World
from models.ocean import GriddedCurrent
from models.scenario import load_scenario

#: out 6 km east to the task (waypoint 2), home 6.1 km west to waypoint 3, 1 km north of the start; still
#: water at first (measured without error), 5600 s of battery: 1-2-3 is estimated at 4833 s
SCRIPTED = """
base = "none"
seed = 1
[area]
x = [-1000, 7000]
y = [-2000, 3000]
depth = [0, 40]
[network]
positions = [[0, 0, 10], [6000, 0, 10], [0, 1000, 10]{extra_waypoint}]
task_edges = [[1, 2, 10]]
[mission]
end = 3
time_budget_s = 5600
observation_noise = 0.0
guard = "{guard}"
{recovery}
[current]
kind = "uniform"
[planners]
route = "milp"
path = "straight"
replan_every_s = 1000
"""


def east_from(t_on: float, u: float = 1.0) -> GriddedCurrent:
    """Still water until t_on (s), then a uniform current of u m/s to the east."""
    t = np.array([0.0, t_on - 1.0, t_on, 1e6])
    U = np.zeros((4, 1, 2, 2))
    U[2:] = u
    return GriddedCurrent(t, np.array([0.0]), np.array([-1e5, 1e5]), np.array([-1e5, 1e5]), U, np.zeros_like(U))


def scripted_mission(guard: str, recovery: bool = False) -> dict:
    """The world update at 1000 s measures a 1 m/s current to the east: the leg out now takes 1000 s
    more, the way home from waypoint 2 about 4055 s instead of 2433 s."""
    text = SCRIPTED.format(guard=guard, extra_waypoint=", [3000, -500, 10]" if recovery else "",
                           recovery="recovery = [4]" if recovery else "")
    scen = load_scenario(text=text)
    world = World(scen, 1)
    world.truth_current = east_from(1000.0)
    return _Mission(scen, "milp", "straight", 1, False, world=world).run().to_dict()


def test_a_world_update_that_slows_the_home_leg_turns_the_vehicle_home():
    """At 1000 s the vehicle is 2.5 km out; the rest of the leg (1000 s) and then home from waypoint 2
    (4055 s in the new map) no longer fit the 4590 s left, though home from waypoint 2 as estimated when the
    route was planned (2433 s, in still water) would. The risk guard re-checks P_home with the new map at
    the next sweep and turns home, arriving with time left; the fixed-reserve guard, pricing the way home
    with the estimate of the plan, flies on to waypoint 2 and runs out of battery 650 m short of home."""
    rec = scripted_mission("risk")
    plan = rec["route_plans"][0]
    assert plan["sequence"] == [1, 2, 3] and plan["p_home"] >= 0.999 and plan["members"] == 32
    out, home = rec["legs"]
    assert out["outcome"] == "diverted" and 1000.0 <= out["t_path_s"] <= 1000.0 + 10.0 + 1e-6
    assert home["abort"] and home["edge"] == [1, 3]
    assert rec["route_cut"] and "P_home >= 0.999" in rec["route_cut_reason"]
    assert rec["arrived"] and not rec["battery_out"] and rec["success"] and rec["remaining_time_s"] > 2000.0
    old = scripted_mission("reserve")
    assert old["flown_sequence"] == [1, 2] and old["battery_out"] and not old["arrived"]


def test_with_a_recovery_waypoint_the_vehicle_collects_the_task_and_is_recovered_there():
    """Waypoint 4 (3 km out, 500 m south) is a recovery point: from waypoint 2 it is about 2030 s away in the
    new current, so the guard lets the vehicle fly on to the task; at waypoint 2 no route reaches the
    destination with P_home >= 0.999, and the cut route goes to waypoint 4, where the mission ends."""
    rec = scripted_mission("risk", recovery=True)
    assert rec["flown_sequence"] == [1, 2, 4] and rec["weight_collected"] == 10.0
    assert rec["route_cut"] and rec["recovered_at"] == 4 and not rec["arrived"] and not rec["battery_out"]
    assert rec["success"] and rec["failure"] is None and rec["guard"]["recovery"] == [4]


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
