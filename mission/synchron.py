"""Synchron: TOM-P and LOP-P kept in step while the mission runs (the paper's
section 2.3 and Fig. 4), in a world that implements
:class:`mission.world_interface.MissionWorld` (the simulated
:class:`mission.world.World` by default).

The loop (:meth:`_Mission.run`), in named steps:

1. **Plan a route** (:meth:`_Mission.plan_fitting_route`): TOM-P plans from
   the current waypoint within what remains, less the share the battery
   guard keeps back, with the expected time T_eps of each leg. Once the rest
   of a route is ``price_legs`` legs or fewer, the guard prices each of them
   with LOP-P itself (the leg planned in the current belief from its waypoint
   at its expected start time: obstacles in the way, not only the current, as
   TOM-P's edge estimates see it), and TOM-P's later plans see those prices.
   When no route fits, the route is cut and the vehicle goes home.
2. **Fly the route** (:meth:`_Mission.fly_route`), leg by leg
   (:meth:`_Mission.fly_leg`, the steps of :class:`mission.leg.LegFlight`):
   a path from the vehicle's position; at every world update (current update
   period, obstacles moving) LOP-P re-plans from where the vehicle is,
   warm-started from the old path, and keeps the new path only if it is
   valid and better (Fig. 3). Between updates the forward-looking sonar
   (:mod:`mission.sonar`) sweeps along the leg; an obstacle newly seen, or
   found outside its believed uncertainty, that makes the rest of the path
   unsafe triggers an immediate re-plan. The vehicle never drives on into a
   predicted collision: when no valid path exists it takes a safe fallback
   (hold station, or step away from the danger, for ``hold_s``), recorded in
   the leg, and re-plans.
3. **Re-plan the route** after a waypoint when the leg's real time T_path
   overran T_eps beyond the tolerance (the paper's rule T_path > T_eps, as
   T_path > T_eps (1 + ``overrun_tolerance``) + ``overrun_tolerance_s``:
   :meth:`MissionConfig.overran`; on a battery in Wh its energy E_path
   against E_eps by the same rule), or when the rest of the route no longer
   fits what remains: the travelled edges are dropped and TOM-P plans again
   from this waypoint.
   A leg whose first path (LOP-P's), then any way home, does not fit what
   remains is not flown: its path's time becomes its price and TOM-P plans
   again from the waypoint (:meth:`_Mission._declined`).
4. **Divert** when the battery guard (:class:`mission.guard.BatteryGuard`)
   finds mid-leg that the leg and then no way home from its goal (the
   fastest, or the rest of the route as planned) fit any longer, and LOP-P
   finds no faster path that does. The vehicle does not give up what time
   remains (:meth:`_Mission.rejoin`): it flies to a waypoint near it (the
   one it left, or one of the nearest) from which TOM-P plans a route that
   does a task and that the guard passes, and the loop plans again there.
   Where no such waypoint is, the route is **cut**
   (:meth:`_Mission.cut_route`) and the vehicle goes home on a planned path.
5. The mission ends at the destination (``arrived``), or where the battery
   ran out (``battery_out``). A route cut (tasks dropped) is a separate fact
   with its reason; the mission succeeds when the vehicle arrived without a
   collision in the truth.

On a battery in watt-hours (``vehicle.battery_wh``, issue 28) the budget is
energy: :class:`mission.guard.EnergyEndurance` counts the energy of every
stretch flown (the through-water speeds the paths were planned at, holds at
the station-keeping speed), TOM-P plans within the energy left with edge
estimates in Wh, the guard weighs energies, and Table 2 carries E_path,
E_eps and the energy left. A departure window (``mission.depart``) starts the
mission at the time whose first route is best
(:func:`mission.departure.best_mission_departure`).

Survey areas (:mod:`mission.survey_tasks`) are tasks like any other: each
pattern's entry and exit are waypoints of the network, its survey edge's time
is the pattern's (priced in the belief at every route plan), and a leg along
it flies the pattern (:class:`mission.leg.LegFlight`); the weight it collects
is its share of the pattern's survey lines flown.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from mission.budgets import planner_budgets
from mission.chance import ChanceConstraint
from mission.config import MissionConfig, check_update_count
from mission.guard import (
    BatteryGuard,
    Endurance,
    EnergyEndurance,
    LearnedReserve,
    LegInProgress,
    RestOfRoute,
    Verdict,
    learned_reserve,
)
from mission.leg import GOAL_BLOCKED_S, LegFlight
from mission.lopp import LOPP, Belief
from mission.records import LegRecord, MissionRecord
from mission.risk_policy import MissionRisk, RiskPolicy
from mission.survey_tasks import COMPLETE_SHARE, build_survey_tasks, pattern_problem
from mission.tomp import TOMP, RoutePlan
from mission.world import World
from planners.base import PathProblem
from planners.path.infeasibility import nearest_obstacle
from planners.route.data import dijkstra

#: diverted mid-leg, the waypoints nearest the vehicle tried as places to plan the route again at, besides the
#: waypoint the leg left (:meth:`_Mission.rejoin`; each costs a LOP-P plan and a TOM-P plan)
REJOIN_NEAREST = 3

__all__ = ["run_mission", "MissionRecord", "LegRecord", "MissionConfig", "check_update_count", "learned_reserve"]

#: a way home within this share of one LOP-P priced from the same waypoint in the same belief is not priced too
HOME_PRICE_TOLERANCE = 0.1


class _Mission:
    """The state of one running mission (internal; use :func:`run_mission`):
    the vehicle (``node``, ``pos``, ``now``, ``moving``, ``belief``), the
    modules (TOM-P, LOP-P, the battery guard), the world and the record."""

    def __init__(self, scenario, route: str, path: str, seed: int, progress: bool,
                 config: MissionConfig | None = None, world=None):
        self.scenario = scenario
        self.seed = seed
        route_budget, path_budget = planner_budgets(scenario.config["planners"])
        self.objective = scenario.objective()
        self.lopp = LOPP(path, budget=path_budget, objective=None if self.objective.is_time else self.objective)
        self.world = World(scenario, seed, k_sigma=self.lopp.k_sigma) if world is None else world
        self.cfg = MissionConfig.from_scenario(scenario, self.world) if config is None else config
        self.tomp = TOMP(route, budget=route_budget, unit="s" if self.cfg.energy_budget_wh is None else "Wh",
                         objective=self.objective)
        #: the survey areas' patterns as tasks (None without areas); their ends extend the network
        self.survey = build_survey_tasks(scenario, scenario.network(), self.lopp)
        self.net = scenario.network() if self.survey is None else self.survey.network
        self.vehicle = scenario.vehicle()
        self.bounds = scenario.bounds
        self.node = self.net.start
        self.calls = 0
        #: the departure (s of mission time): 0, or the best of the window (mission.departure)
        self.departure = None if self.cfg.depart is None else self._choose_departure()
        self.now = 0.0 if self.departure is None else float(self.departure["depart_s"])
        #: what remains of the battery, and the guard that keeps the destination within it
        self.endurance = (Endurance(self.now + self.cfg.time_budget_s) if self.cfg.energy_budget_wh is None else
                          EnergyEndurance(self.cfg.energy_budget_wh, self.vehicle.energy, self.vehicle.speed,
                                          self.vehicle.top_speed))
        #: the risk model: every route plan on a time budget states its P_home; with the risk guard, TOM-P's
        #: chance constraint and the guard's checks keep it at least 1 - risk (a battery in Wh takes the
        #: learned reserve on energy: P_home is a probability on time, see docs/energy.md)
        self.risk = MissionRisk(self.world.uncertainty, self.cfg.risk, self.risk_speed(), self.estimated_geometry,
                                terrain=self.world.terrain, area=None if self.bounds is None else self.bounds[:2],
                                clearance_m=self.tomp.clearance_m)
        self.chance = ChanceConstraint(self.cfg.risk) if self.cfg.guard == "risk" else None
        if self.cfg.guard == "risk":
            policy = RiskPolicy(self.risk, lambda: self.belief.current, lambda: self.estimates.times)
        else:
            policy = LearnedReserve(self.cfg.reserve_floor, self.cfg.reserve_quantile, self.cfg.min_progress_s)
        self.guard = BatteryGuard(policy, self.endurance)
        self.pos = self.net.positions[self.node].copy()
        self.moving = None  # (ground velocity m/s, straight run m) while under way on a path, else None
        self.flying = None  # the path the vehicle was flying when the last leg ended (None: held or stepped away)
        self.used: set = set()
        #: TOM-P's edge estimates of the last route plan (with the guard's prices); None before it
        self.estimates = None
        self.estimated_in = None  # the current they were estimated in
        self.plan_in = None  # the current the route plan flown was estimated in (its T_eps)
        #: the edges whose estimate is a guard's price made in an earlier map than the estimates': that map
        self._priced_in: dict = {}
        #: edge -> (LOP-P's planned time s, its amount in the budget's unit (s or Wh), when s, the current it was
        #: planned in)
        self.priced: dict[tuple[int, int], tuple[float, float, float, object]] = {}
        #: edge -> (LOP-P's planned time s, its amount, (when s, the current map, how many obstacles the belief
        #: knew of)): the guard's prices (those in ``priced`` and the ways home mid-leg: see _price_way)
        self._guard_prices: dict = {}
        self._tried: dict = {}  # edge -> the same stamp: a way home's leg LOP-P found no valid path for
        self._home_priced: dict = {}  # waypoint -> (the amount of its fastest way home LOP-P priced, the stamp)
        self._priced_plan = None  # the price of the next leg, kept as its first plan (see priced_first_plan)
        self._declines = (None, 0)  # ((waypoint, time), legs declined there then: see _declined)
        self._gave_up: int | None = None  # the waypoint the last leg gave up, blocked by an obstacle (after_divert)
        self.belief = self.observe()
        self.bar = None
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(total=None, unit="leg", desc="mission", leave=False, dynamic_ncols=True)
        self.rec = self._new_record(route_budget, path_budget)

    def _new_record(self, route_budget, path_budget) -> MissionRecord:
        a = self.scenario.config["area"]
        period = self.cfg.update_period_s
        planners = {"route": self.tomp.spec, "path": self.lopp.spec}
        if not self.objective.is_time:  # (a time objective is recorded as before there were others)
            planners["objective"] = self.objective.describe()
        battery = self.cfg.energy_budget_wh
        energy = None if battery is None else {"budget_wh": battery, "used_wh": 0.0, "remaining_wh": battery,
                                               "mission_time_s": 0.0, "objective": self.objective.describe()}
        return MissionRecord(
            scenario=self.scenario.source, seed=self.seed, planners=planners,
            budgets={"mode": path_budget.mode, "route": route_budget.describe(), "path": path_budget.describe()},
            frame={"origin_lat": a["origin_lat"], "origin_lon": a["origin_lon"]}, vehicle=self.vehicle.describe(),
            network=self.net.describe() if self.survey is None else {**self.net.describe(),
                                                                      "names": self.survey.names()},
            estimator=self.tomp.estimator, guard=self._guard_record(),
            update_period_s=period if math.isfinite(period) else None,
            time_budget_s=self.cfg.time_budget_s if battery is None else None,
            replan_rule={"overrun_tolerance": self.cfg.overrun_tolerance,
                         "overrun_tolerance_s": self.cfg.overrun_tolerance_s},
            remaining_time_s=self.cfg.time_budget_s if battery is None else None, flown_sequence=[self.node + 1],
            survey_areas=[] if self.survey is None else self.survey.describe(), energy=energy,
            departure=self.departure)

    def risk_speed(self) -> float:
        """The through-water speed (m/s) the risk model times its members at:
        the vehicle's, or, where the speed is a decision, the constant speed
        of least objective per metre in still water (what LOP-P flies without
        a current: the top speed for time, v* for energy)."""
        veh = self.vehicle
        if not veh.decides_speed or veh.energy is None:
            return float(veh.speed)
        from models.energy import best_constant_speed

        return best_constant_speed(veh.energy, self.objective, veh.cruise_power_w, veh.speed_bounds)

    def _guard_record(self) -> dict:
        """The battery guard and the risk model, for the record."""
        guard = {"kind": self.cfg.guard, "risk": self.cfg.risk, "members": self.risk.members,
                 "recovery": [k + 1 for k in self.cfg.recovery], "uncertainty": self.world.uncertainty.describe()}
        if self.vehicle.decides_speed:  # (issue 28)
            guard["speed_m_s"] = self.risk.speed
        if self.unit == "Wh":  # (issue 28: the risk guard's P_home is a probability on time)
            guard["basis"] = ("a battery in Wh: the reserve learned from the legs' E_path / E_eps on the expected "
                              "energies; no P_home (the risk guard's is on time)")
        return guard

    # ------------------------------------------------------------------ the vehicle and its world
    def next_seed(self) -> int:
        """The seed of the next planner call (one stream per mission seed)."""
        self.calls += 1
        return int(np.random.SeedSequence([self.seed, 60, self.calls]).generate_state(1)[0])

    def estimated_geometry(self):
        """The polylines of TOM-P's last estimates (:attr:`mission.estimates.EdgeEstimates.geometry`:
        around land and round strong water), or before any its edges' polylines around land."""
        if self.estimates is not None and self.estimates.geometry is not None:
            return self.estimates.geometry
        return self.tomp.geometry(self.net, self.world.terrain, self.bounds)

    def observe(self, heading=None) -> Belief:
        """A world update: the current measured afresh and a sonar sweep."""
        current = self.world.current_belief(self.now)
        obstacles, _ = self.world.observe_obstacles(self.now, self.pos, heading, current)
        return Belief(current, obstacles, self.world.terrain, self.world.bathymetry, self.world.uncertainty)

    def sweep(self, heading) -> np.ndarray:
        """A sonar sweep along the track: the belief's obstacles updated; the events."""
        obstacles, events = self.world.observe_obstacles(self.now, self.pos, heading, self.belief.current)
        self.belief = replace(self.belief, obstacles=obstacles)
        return events

    @property
    def remaining(self) -> float:
        """What remains of the battery now (s, or Wh on an energy battery)."""
        return self.endurance.remaining(self.now)

    @property
    def unit(self) -> str:
        """The budget's unit: "s" (time) or "Wh" (an energy battery)."""
        return self.endurance.unit

    def _choose_departure(self) -> dict:
        """The departure window's search (:func:`mission.departure.best_mission_departure`):
        TOM-P's first route from the start planned for each departure time, in
        the current known before the mission (the forecast, else the current
        model); the curve, with the chosen ``depart_s``."""
        from mission.departure import best_mission_departure
        from mission.survey_tasks import scenario_belief

        belief = scenario_belief(self.scenario)
        budget = self.cfg.time_budget_s if self.cfg.energy_budget_wh is None else self.cfg.energy_budget_wh

        def patterns(points, t0):
            return pattern_problem(self.lopp, belief, self.vehicle, self.bounds, points, t0)

        def plan_at(t: float):
            est = self.tomp.estimates(self.net, self.vehicle, belief.current, belief.terrain, t, self.bounds)
            if self.survey is not None:
                est = self.survey.estimates(est, self.survey.price(patterns, t))
            return self.tomp.plan(self.net, self.node, budget, (), est, self.next_seed(),
                                  reserve_fraction=self.cfg.reserve_floor)

        _, curve = best_mission_departure(plan_at, self.cfg.depart, self.cfg.depart_step_s, self.tomp.unit)
        return curve

    def next_update(self) -> float:
        """The mission time (s) of the next world update (inf: none)."""
        period = self.cfg.update_period_s
        if not math.isfinite(period):
            return math.inf
        return (math.floor(self.now / period + 1e-9) + 1) * period

    def path_problem(self, goal, route=None) -> PathProblem:
        """The path problem from where the vehicle is now, on the move
        (``self.moving``: the approach along the path it flies) or not."""
        return self.lopp.problem(self.pos, goal, self.now, self.belief, self.vehicle, self.bounds, route,
                                 moving=self.moving)

    def pattern_problem(self, points, t0: float) -> PathProblem:
        """The problem of flying a survey pattern ``points`` (m, 3) from mission
        time ``t0`` in the current belief (:func:`mission.survey_tasks.pattern_problem`)."""
        return pattern_problem(self.lopp, self.belief, self.vehicle, self.bounds, points, t0)

    def ways_home(self, node: int, onward: RestOfRoute | None = None, leg: LegInProgress | None = None,
                  arrive_s: float | None = None) -> list[RestOfRoute]:
        """The ways home from waypoint ``node`` the guard weighs mid-leg: the
        cheapest estimated one (to the destination or a recovery waypoint),
        then ``onward`` (the rest of the route as planned from ``node``, when
        it is another way). Each a :class:`RestOfRoute` without a leg in
        progress: its legs ((i, j), 0-based), their expected amounts (s, or
        Wh on an energy battery) and the currents they were estimated in.

        With the leg in progress ``leg`` (arriving at ``node`` at mission
        time ``arrive_s``), a way home that what remains after the leg could
        not fly at ``price_home_factor`` times its estimate is first priced
        by LOP-P in the belief now (:meth:`_price_way_home`): TOM-P's
        estimate knows no obstacle (mc-79137: a moving obstacle seen on the
        leg to waypoint 31 made the way home from it 1474 s where it was
        estimated 552 s; the guard saw it only at 31, with 877 s left, and
        the battery ran out 295 m short)."""
        ends = (self.net.end,) + tuple(self.cfg.recovery)
        if node in ends:
            return [RestOfRoute()]
        way = self._fastest_way_home(node, ends)
        if leg is not None and arrive_s is not None:
            way = self._price_way_home(node, ends, way, self.remaining - float(leg.rest_s), arrive_s)
        ways = [way]
        if onward is not None and onward.edges and onward.edges != ways[0].edges:
            ways.append(self._with_prices_now(onward))
        return ways

    def _with_prices_now(self, rest: RestOfRoute) -> RestOfRoute:
        """``rest`` with LOP-P's prices made in the belief now in place of its
        legs' expected amounts (mc-79137: the rest of the route, 31-33 at
        545 s as planned, passed while LOP-P had just priced it 1477 s)."""
        now = [self._price_now(e) for e in rest.edges]
        if not any(now):
            return rest
        made_in = rest.estimated_in or (self.plan_in,) * len(rest.edges)
        return RestOfRoute(rest.leg, rest.edges, tuple(t if p is None else p[1] for t, p in zip(rest.times_s, now)),
                           tuple(b if p is None else self.belief.current for b, p in zip(made_in, now)))

    def _fastest_way_home(self, node: int, ends) -> RestOfRoute:
        """The fastest of the ways home from waypoint ``node`` to any of ``ends`` (:meth:`way_home`)."""
        return min((self.way_home(node, c) for c in ends), key=lambda w: w.need_s)

    def _price_way_home(self, node: int, ends, way: RestOfRoute, afford: float, arrive_s: float) -> RestOfRoute:
        """``way`` (the fastest way home from waypoint ``node``), its legs
        first priced by LOP-P from ``arrive_s`` (s) in the belief now when
        ``afford`` (what remains after the leg in progress, s or Wh) is less
        than ``price_home_factor`` times its expected amount and a leg of it
        has no price in this belief (:meth:`_priced_now`); then the fastest
        way again, with those prices (twice at most: a way found slower
        gives way to another). A way within ``HOME_PRICE_TOLERANCE`` of one
        priced from ``node`` in this belief is not priced too: LOP-P's paths
        come out a few per cent above TOM-P's estimates, so every way not yet
        priced looked faster and was priced in turn, ten at one waypoint of
        the default mission within 30 s."""
        factor = self.cfg.price_home_factor
        for _ in range(2):
            need = float(sum(way.times_s))
            if not (factor > 0 and math.isfinite(need) and afford < factor * need):
                break
            if all(self._priced_now(e) or self._tried_now(e) for e in way.edges):
                break
            known = self._home_priced.get(node)
            if known is not None and self._of_belief_now(known[1]) and known[0] <= need * (1 + HOME_PRICE_TOLERANCE):
                break
            self._price_way(way.edges, arrive_s)
            prices = [self._price_now(e) for e in way.edges]
            if all(p is not None for p in prices):
                priced = float(sum(p[1] for p in prices))
                if known is None or not self._of_belief_now(known[1]) or priced < known[0]:
                    self._home_priced[node] = (priced, self._stamp())
            way = self._fastest_way_home(node, ends)
        return way

    def _obstacles_known(self) -> int:
        """How many obstacles the belief knows of now."""
        return 0 if self.belief.obstacles is None else len(self.belief.obstacles.radius)

    def _stamp(self) -> tuple:
        """What a plan made now is of (:meth:`_of_belief_now`): (mission time s, the current map, how many
        obstacles the belief knows of)."""
        return self.now, self.belief.current, self._obstacles_known()

    def _price_now(self, e) -> tuple | None:
        """The guard's LOP-P price of edge ``e`` made in the belief now, (time s, amount in the budget's
        unit), or None (:meth:`_of_belief_now`)."""
        p = self._guard_prices.get(e)
        return p[:2] if p is not None and self._of_belief_now(p[2]) else None

    def _priced_now(self, e) -> bool:
        """Edge ``e`` has a LOP-P price for the guard made in the belief now (:meth:`_price_now`)."""
        return self._price_now(e) is not None

    def _tried_now(self, e) -> bool:
        """LOP-P found no valid path for edge ``e`` in the belief now (:meth:`_price_way`)."""
        return self._of_belief_now(self._tried.get(e))

    def _of_belief_now(self, stamp) -> bool:
        """A plan made at ``stamp`` (mission time s, the current map, how
        many obstacles the belief knew of) is of the belief now: in this
        current map, within ``price_fresh_s``, and with no obstacle seen
        since (or made within ``guard_replan_s``: obstacles newly seen on
        every sweep do not have it planned again on every sweep)."""
        if stamp is None:
            return False
        t, current, known = stamp
        if current is not self.belief.current or self.now - t >= self.cfg.price_fresh_s:
            return False
        return self._obstacles_known() <= known or self.now - t < self.cfg.guard_replan_s

    def way_home(self, node: int, end: int) -> RestOfRoute:
        """The fastest way from waypoint ``node`` to ``end`` over TOM-P's edge
        estimates (the direct edge when it is the fastest; on an energy
        battery the least energy), as a :class:`RestOfRoute` at a
        waypoint: its edges, their expected amounts and the currents they
        were estimated in (a price of an earlier map is carried from it).
        Where no edge leads there, the direct edge at its (infinite) estimate.
        A cut route flies it edge by edge (stress-78027: the direct edge was
        blocked, 2759 s remained, the way by another waypoint took 2784 s;
        flown direct, the vehicle ran out 1193 m short)."""
        if node == end:
            return RestOfRoute()
        costs = np.array(self.tomp.costs(self.estimates), float)
        now = {e: p for e in self._guard_prices if (p := self._price_now(e)) is not None}  # LOP-P's, made now
        for e, (_, amount) in now.items():
            costs[e] = amount
        np.fill_diagonal(costs, math.inf)
        dist, pred = dijkstra(costs, node)
        seq = [end]
        while math.isfinite(dist[end]) and seq[-1] != node:
            seq.append(int(pred[seq[-1]]))
        seq.reverse()
        edges = tuple(zip(seq, seq[1:])) if len(seq) > 1 else ((node, end),)
        return RestOfRoute(None, edges, tuple(float(costs[e]) for e in edges),
                           tuple(self.belief.current if e in now else self._priced_in.get(e, self.estimated_in)
                                 for e in edges))

    # ------------------------------------------------------------------ the loop
    def run(self) -> MissionRecord:
        """Plan a route, fly it, re-plan at a waypoint where it no longer
        fits, until the destination (or the battery) ends the mission."""
        t0 = time.perf_counter()
        max_legs = self.net.n * (self.net.n - 1) // 2 + 1
        try:
            while len(self.rec.legs) < max_legs and self.node != self.net.end:
                plan = self.plan_fitting_route()
                if plan is None or not self.fly_route(plan):
                    break
        finally:
            if self.bar is not None:
                self.bar.close()
        return self._finish(t0)

    def plan_fitting_route(self) -> RoutePlan | None:
        """A route from this waypoint whose rest fits what remains as the
        guard prices it (TOM-P plans again with the prices, at most
        ``price_rounds`` times); None when there is none: the route is then
        cut and the vehicle sent home."""
        plan = self.plan_route()
        rounds = 0
        while plan.valid and not self._route_fits(plan, -1):
            rounds += 1  # the guard priced the route's last legs: TOM-P plans again with those prices
            if rounds > self.cfg.price_rounds:
                self.cut_route(f"at waypoint {self.node + 1}: after {self.cfg.price_rounds} routes, none of whose "
                               f"last legs as LOP-P priced them fit the remaining {self.remaining:.0f} {self.unit} "
                               f"with {self.guard.terms()}")
                return None
            plan = self.plan_route()
        if not plan.valid:
            end = self.net.end
            fastest = self.tomp.costs(self.estimates)[self.node, end]
            self.cut_route(f"at waypoint {self.node + 1}: no route reaches waypoint {end + 1} within the "
                           f"remaining {self.remaining:.0f} {self.unit} with {self.guard.terms()} "
                           f"(direct estimate {fastest:.0f} {self.unit}; {plan.status}: {plan.message})")
            return None
        return plan

    def plan_route(self) -> RoutePlan:
        """TOM-P's route from this waypoint: edge estimates in the belief (the
        guard's prices replace those it priced), planned for what remains less
        the share the guard keeps back."""
        est, self._priced_in = self._edge_estimates()
        self.estimates, self.estimated_in = est, self.belief.current
        self.plan_in = self.estimated_in
        plan = self._tomp_plan(self.node, self.remaining)
        self.rec.route_plans.append(plan.to_record())
        self.rec.reserves.append(self.guard.reserve())
        self.rec.cpu_route_s += plan.cpu_s
        return plan

    def renew_estimates(self) -> bool:
        """TOM-P's edge estimates (the guard's fastest ways home) renewed in
        the current map when they are of an earlier one; True when they were.
        The route plan flown keeps its T_eps, carried into the new map as any
        estimate of an earlier one (:attr:`plan_in`)."""
        if self.estimated_in is self.belief.current:
            return False
        (self.estimates, self._priced_in), self.estimated_in = self._edge_estimates(this_map=True), self.belief.current
        return True

    def _edge_estimates(self, this_map: bool = False):
        """TOM-P's edge estimates in the current belief from now: each survey
        edge its pattern's, and the guard's LOP-P prices in place of the
        estimates of the edges it priced (with ``this_map``, a price made in
        an earlier map only where it is the longer: it may know of an
        obstacle, or a leg LOP-P found no valid path for, but its time in
        the old current says nothing of a slower one now). Returns (the
        estimates, {edge: the earlier map} of the edges whose estimate is a
        price made in an earlier map)."""
        est = self.tomp.estimates(self.net, self.vehicle, self.belief.current, self.world.terrain, self.now,
                                  self.bounds)
        if self.survey is not None:  # each survey edge: its pattern flown from now in the belief
            est = self.survey.estimates(est, self.survey.price(self.pattern_problem, self.now))
        made_in = {}
        if self.priced:  # the guard's LOP-P prices replace TOM-P's estimates of those edges
            times = est.times.copy()
            energy = None if est.energy_wh is None else est.energy_wh.copy()
            for (i, j), (t, amount, _, priced_in) in self.priced.items():
                stale = this_map and priced_in is not self.belief.current
                times[i, j] = max(t, times[i, j]) if stale else t
                if energy is not None and self.unit == "Wh":
                    energy[i, j] = max(amount, energy[i, j]) if stale else amount
                if not this_map and priced_in is not self.belief.current:
                    made_in[(i, j)] = priced_in
            est = replace(est, times=times, energy_wh=energy)
        return est, made_in

    def _tomp_plan(self, node: int, remaining: float) -> RoutePlan:
        """TOM-P's plan from waypoint ``node`` with ``remaining`` left (s, or
        Wh) on the current estimates, under the guard's chance constraint or
        share (not recorded: :meth:`plan_route` records the plans flown)."""
        est = self.estimates
        leg_times = None if self.unit != "s" else \
            self.risk.leg_times(self.belief.current, est.times * self.guard.time_factor(), self.now).carrying(
                self._priced_in)
        return self.tomp.plan(self.net, node, remaining, self.used, est, self.next_seed(),
                              reserve_fraction=self.guard.route_share(), leg_times=leg_times, chance=self.chance,
                              risk=self.cfg.risk)

    def fly_route(self, plan: RoutePlan) -> bool:
        """Fly the route's legs in turn; True when TOM-P is to re-plan from the
        waypoint reached (the leg overran its T_eps, or the rest no longer
        fits), False when the mission is over (home, cut or battery out)."""
        for k in range(len(plan.sequence) - 1):
            nxt = plan.sequence[k + 1]
            leg = self.fly_leg(nxt, plan.t_eps_s[k], plan.routes.get((plan.sequence[k], nxt)),
                               len(self.rec.route_plans) - 1,
                               e_eps=None if plan.e_eps_wh is None else plan.e_eps_wh[k],
                               onward=self._rest_of_route(plan, k, price=False))
            if leg is None:  # declined as LOP-P first planned it: TOM-P plans again from here with its price
                return True
            if leg.outcome == "battery_out":
                return False
            if leg.outcome == "diverted":
                return self.after_divert(leg)
            if self.node == self.net.end:
                return False
            overran = self._overran(leg)
            verdict = self._route_check(plan, k)
            leg.p_home = None if verdict.home is None else float(verdict.home.p_home)
            if overran or not verdict.fits:
                leg.replan, leg.replan_reason = True, "overrun" if overran else "rest does not fit"
                return True
        return False

    def after_divert(self, leg: LegRecord) -> bool:
        """The battery guard diverted the vehicle mid-leg ``leg``: on to a
        waypoint to plan the route again at (:meth:`rejoin`; True: TOM-P plans
        from there), or, where none is worth it, the route is cut and the
        vehicle goes home (False: the mission is over)."""
        where = f"leg {leg.edge[0]}-{leg.edge[1]}"
        self._adopt_home_prices()
        blocked, self._gave_up = self._gave_up, None
        if blocked is not None:  # the waypoint is given up: no route goes there again
            self._ban_waypoint(blocked)
        reason = None if blocked is None else f"waypoint {blocked + 1} within an obstacle's clearance"
        w = None if leg.rejoin else self.rejoin(leg.edge[1] - 1, reason)
        if w is not None:
            row = self.fly_leg(w, None, None, len(self.rec.route_plans) - 1, rejoin=True)
            if row.outcome == "arrived":
                return True
            if row.outcome == "battery_out":
                return False
            where = f"the way from {where} to waypoint {w + 1}"
        if blocked is not None:
            why = f"its waypoint lay within an obstacle's clearance for {GOAL_BLOCKED_S:.0f} s"
        else:
            why = (f"the waypoint and then home no longer fit the remaining {self.remaining:.0f} {self.unit} with "
                   f"{self.guard.terms()}")
        self.cut_route(f"battery guard on {where}: {why}", from_waypoint=False)
        return False

    def _ban_waypoint(self, g: int) -> None:
        """Waypoint ``g`` given up (its clearance blocked): every edge into it
        priced as blocked (infinite), so TOM-P's routes no longer go there."""
        for k in range(self.net.n):
            if k != g:
                self.priced[(k, g)] = (math.inf, math.inf, self.now, self.belief.current)

    def rejoin(self, goal: int, reason: str | None = None) -> int | None:
        """Diverted mid-leg to waypoint ``goal`` (it, then home, no longer fits;
        or ``reason``, recorded with the diversion): the waypoint to fly to and
        plan the route again at, instead of ending the mission there, or None
        (home).

        The candidates are the waypoint the leg left and the
        ``REJOIN_NEAREST`` waypoints nearest the vehicle (not the leg's goal,
        the destination or a recovery waypoint). Each gets LOP-P's plan from
        where the vehicle is (turning from its heading, or stopped and turned
        where it is when no valid path leaves along it: a waypoint behind
        it); a candidate counts only if that path is valid,
        the battery guard passes it and then a way home from there (the same
        check as mid-leg), and TOM-P, asked from there with what would then
        remain, plans a valid route that does a task. The one whose route
        weighs most (then the nearest) is flown to; its LOP-P plan is the
        leg's first path. All of it in the belief (TOM-P's estimates renewed
        first when they are of an earlier map); the CPU counts in the
        mission's."""
        self.renew_estimates()
        ends = {self.net.end, *self.cfg.recovery}
        d = np.linalg.norm(self.net.positions[:, :2] - self.pos[:2], axis=1)
        near = [int(k) for k in np.argsort(d, kind="stable")
                if int(k) not in ends and int(k) not in (goal, self.node)][:REJOIN_NEAREST]
        cands = ([self.node] if self.node not in ends else []) + near
        best, tried = None, []
        for w in cands:
            res = self.lopp.plan_turning(self.path_problem(self.net.positions[w]), self.next_seed(), alone=True)
            self.rec.cpu_path_s += res.cpu_s
            need = float(self.endurance.amount(res)) if res.valid else math.inf
            fits = res.valid and self.guard.check_any(LegInProgress(need, path=res.samples, position=self.pos),
                                                      self.ways_home(w), self.now).fits
            plan = None
            if fits:
                plan = self._tomp_plan(w, self.remaining - need)
                self.rec.cpu_route_s += plan.cpu_s
            worth = plan is not None and plan.valid and plan.n_tasks > 0
            tried.append({"waypoint": w + 1, "need": need if math.isfinite(need) else None, "fits": bool(fits),
                          "planned_weight": float(plan.weight) if worth else None})
            if worth and (best is None or (plan.weight, -need) > (best[3].weight, -best[2])):
                best = (w, res, need, plan)
        row = {"t_s": self.now, "leg": [self.node + 1, goal + 1], "to": None, "need": None, "planned_weight": None,
               "planned_tasks": None, "candidates": tried}
        if reason is not None:
            row["reason"] = reason
        self.rec.rejoins.append(row)
        if best is None:
            return None
        w, res, need, plan = best
        self._keep_first_plan(w, res)
        row.update(to=w + 1, need=need, planned_weight=float(plan.weight), planned_tasks=int(plan.n_tasks))
        return w

    def _overran(self, leg: LegRecord) -> bool:
        """The re-plan rule: the leg took more than expected, its time T_path
        over T_eps (1 + overrun_tolerance) + overrun_tolerance_s
        (:meth:`MissionConfig.overran`); on an energy battery its energy
        E_path over E_eps (1 + overrun_tolerance) plus overrun_tolerance_s's
        energy at the cruise speed's power."""
        if self.unit == "s":
            return self.cfg.overran(leg.t_path_s, leg.t_eps_s)
        tol_wh = self.cfg.overrun_tolerance_s * self.vehicle.cruise_power_w / 3600.0
        return leg.e_eps_wh is not None and \
            leg.e_path_wh > leg.e_eps_wh * (1.0 + self.cfg.overrun_tolerance) + tol_wh

    def cut_route(self, reason: str, from_waypoint: bool = True) -> None:
        """The route is cut: record why and go home on a planned path (from the
        waypoint the vehicle is at, or from where it was diverted), to the
        destination or the nearest recovery waypoint it reaches
        (:meth:`recovery_target`)."""
        r = self.rec
        r.route_cut = True
        r.route_cut_reason = f"{r.route_cut_reason}; {reason}" if r.route_cut_reason else reason
        ends = (self.net.end,) + tuple(self.cfg.recovery)
        if self.node in ends and from_waypoint:
            return
        end = self.recovery_target(from_waypoint)
        if not from_waypoint:
            self.fly_leg(end, None, None, len(r.route_plans) - 1, home=True)
            return
        way = self._way_to_fly_home(end)
        for k, (i, j) in enumerate(way.edges):  # edge by edge (one edge: the direct leg)
            t_eps = way.times_s[k] if self.unit == "s" else float(self.estimates.times[i, j])
            e_eps = way.times_s[k] if self.unit == "Wh" else None
            onward = RestOfRoute(None, way.edges[k + 1:], way.times_s[k + 1:], way.estimated_in[k + 1:])
            leg = self.fly_leg(j, t_eps, self.estimates.routes.get((i, j)), len(r.route_plans) - 1, home=True,
                               e_eps=e_eps, onward=onward)
            if leg.outcome != "arrived":
                return

    def _way_to_fly_home(self, end: int) -> RestOfRoute:
        """The way a cut route flies home from this waypoint to ``end``: the
        fastest way over TOM-P's estimates (:meth:`way_home`); where that is
        by other waypoints, the direct leg instead when LOP-P plans it valid
        and no slower (that plan is then the leg's first)."""
        way = self.way_home(self.node, end)
        if len(way.edges) == 1:
            return way
        res = self.lopp.plan_turning(self.path_problem(self.net.positions[end]), self.next_seed())
        self.rec.cpu_path_s += res.cpu_s
        amount = self.endurance.amount(res) if res.valid else math.inf
        if amount > way.need_s:
            return way
        self._keep_first_plan(end, res)
        return RestOfRoute(None, ((self.node, end),), (amount,), (self.belief.current,))

    def recovery_target(self, from_waypoint: bool) -> int:
        """Where a cut route goes: the destination, or (where the scenario
        names recovery waypoints) the one with the shortest expected time
        among those reached with P_home >= 1 - risk, else the one most likely
        reached (on an energy battery: the least expected energy among those
        the guard's reserve fits, else the least). From a waypoint the ways
        are TOM-P's edges; from where the vehicle was diverted, LOP-P's plans
        to each."""
        ends = (self.net.end,) + tuple(self.cfg.recovery)
        if len(ends) == 1:
            return ends[0]
        best = None
        for c in ends:
            if from_waypoint:
                rest = self.way_home(self.node, c)
            else:
                res = self.lopp.plan_turning(self.path_problem(self.net.positions[c]), self.next_seed(), alone=True)
                self.rec.cpu_path_s += res.cpu_s
                rest = RestOfRoute(LegInProgress(self.endurance.amount(res) if res.valid else math.inf,
                                                 path=res.samples, position=self.pos))
            if self.unit == "s":
                home = self.risk.home(rest, self.remaining, self.now, self.belief.current, self.estimates.times)
                key = (home.ok, -rest.need_s if home.ok else home.p_home)
            else:
                key = (self.guard.fits(rest, self.now), -rest.need_s)
            if best is None or key > best[0]:
                best = (key, c)
        return best[1]

    def fly_leg(self, goal_node: int, t_eps: float | None, route, plan_idx: int, home: bool = False,
                e_eps: float | None = None, onward: RestOfRoute | None = None,
                rejoin: bool = False) -> LegRecord | None:
        """Fly to waypoint ``goal_node`` (the steps of :class:`LegFlight`);
        ``home``: a leg to the destination after a route cut; ``e_eps``: its
        expected energy (Wh) on an energy battery; ``onward``: the rest of
        the route after it (one of the guard's ways home mid-leg);
        ``rejoin``: a leg from where the guard diverted the vehicle to the
        waypoint the route is planned again at (:meth:`rejoin`). None: the
        guard declined the leg as first planned (:meth:`_declined`)."""
        leg = LegFlight(self, goal_node, t_eps, plan_idx, home, e_eps, onward, rejoin)
        self._gave_up = None
        moving = self.moving
        leg.plan(route)
        if self._declined(leg, moving):
            return None
        while leg.outcome == "arrived":
            target = leg.target()
            if target is None:
                leg.fall_back()  # the vehicle cannot be kept safe on any path: never drive on hoping
            else:
                leg.fly_until_event(target)
                if leg.outcome == "arrived" and leg.at_goal():
                    break
            if leg.outcome == "arrived":
                leg.guard_the_way_on()
        self.flying = leg.path if leg.under_way else None  # what the vehicle was flying when the leg ended
        self._gave_up = goal_node if leg.blocked_goal else None
        return self._account(leg)

    def _finish(self, t0: float) -> MissionRecord:
        r = self.rec
        end = self.net.end
        r.arrived = self.node == end and not r.battery_out
        if not r.arrived and r.route_cut and self.node in self.cfg.recovery and not r.battery_out:
            r.recovered_at = self.node + 1
        self._note_remaining()
        if not r.arrived and r.recovered_at is None and r.failure is None:
            r.failure = f"the vehicle did not reach the destination (waypoint {end + 1})"
        if r.collisions and r.failure is None:
            r.failure = f"the flown track entered land or an obstacle in {r.collisions} pieces"
        r.cpu_guard_s = self.risk.cpu_s
        r.wall_s = time.perf_counter() - t0
        return r

    # ------------------------------------------------------------------ the guard's prices
    def _route_fits(self, plan: RoutePlan, k: int) -> bool:
        """The waypoint battery guard: the rest of the route after leg k, as
        estimated when it was planned, or as LOP-P priced its legs, fits what
        remains (:meth:`_route_check`)."""
        return self._route_check(plan, k).fits

    def _route_check(self, plan: RoutePlan, k: int) -> Verdict:
        """The guard's verdict on the rest of the route after leg k (:meth:`BatteryGuard.check`)."""
        return self.guard.check(self._rest_of_route(plan, k), self.now)

    def _rest_of_route(self, plan: RoutePlan, k: int, price: bool = True) -> RestOfRoute:
        """The route's legs after leg k with their expected times (s): LOP-P's
        prices where the guard priced them (first pricing them, see
        :meth:`_price`, once there are ``price_legs`` or fewer, unless
        ``price`` is False: the prices so far), else T_eps."""
        legs = list(zip(plan.sequence[k + 1:-1], plan.sequence[k + 2:]))
        if price and len(legs) <= self.cfg.price_legs:
            self._price(legs)
        times, made_in = [], []
        for i, e in zip(range(k + 1, len(plan.sequence) - 1), legs):
            price = self.priced.get(e)
            times.append(plan.expected(i) if price is None else price[1])
            made_in.append(self.plan_in if price is None else price[3])
        return RestOfRoute(None, tuple(legs), tuple(times), tuple(made_in))

    def _keep_first_plan(self, goal_node: int, res) -> None:
        """LOP-P's plan ``res`` from here to ``goal_node`` kept as that leg's
        first plan if it is flown next in the same belief (:meth:`priced_first_plan`)."""
        self._priced_plan = (self.node, goal_node, self.now, self.belief.current, self.belief.obstacles, res)

    def priced_first_plan(self, goal_node: int):
        """The guard's price of the leg from here to ``goal_node`` as the leg's
        first plan: a valid LOP-P plan of the same problem (same place, time,
        current and obstacles: the waypoint's sonar sweep saw nothing new), or
        None. Its CPU time then counts in the leg, no longer in the prices."""
        hit, self._priced_plan = self._priced_plan, None
        if hit is None:
            return None
        i, j, t, current, obstacles, res = hit
        same = (i, j) == (self.node, goal_node) and t == self.now and current is self.belief.current \
            and obstacles is self.belief.obstacles
        if not (same and res.valid and res.samples is not None):
            return None
        self.rec.cpu_path_s -= res.cpu_s
        return res

    def _price(self, legs) -> None:
        """LOP-P's price of each leg (i, j): the leg planned in the current
        belief from waypoint i at its expected start (now plus the prices of
        the legs before it); kept ``price_fresh_s``. The path planner alone,
        no rescue: a leg it finds no valid path for is priced as blocked
        (infinite: no route through it fits, and TOM-P's next plans avoid it
        until the price is renewed; its best path's time still dates the
        legs after it). An invalid path's time promises nothing (stress-1:
        a leg priced 320 s on an invalid path took the route into a blocked
        leg with no time left to go round)."""
        t = self.now
        for i, j in legs:
            est = float(self.estimates.times[i, j])
            old = self.priced.get((i, j))
            if old is not None and self.now - old[2] < self.cfg.price_fresh_s:
                t += old[0] if math.isfinite(old[0]) else est
                continue
            res = self._price_leg(i, j, t)
            self.rec.cpu_path_s += res.cpu_s
            t += self._keep_price(i, j, res)

    def _price_way(self, legs, t0: float) -> None:
        """LOP-P's prices of the legs (i, j) of a way home weighed mid-leg,
        each planned from waypoint i at its expected start (``t0``, s, plus
        the times of the legs before it); a leg priced or tried in the
        belief now (:meth:`_priced_now`) is not planned again. The prices
        are the guard's alone: a leg ahead priced from a waypoint the vehicle
        has not reached is often slower than when it gets there (stress-80103:
        3-5 priced 743 s, flown in 223 s), and TOM-P's routes keep its
        estimates until the guard acts on them (:meth:`_adopt_home_prices`). A path that is not valid is recorded but not kept as a
        price: firefly alone finds none on many a leg ahead that the vehicle,
        once there, flies round (stress-80110: priced as blocked, ten such
        legs made every way home look blocked and the vehicle went home with
        1298 s left and 15 less weight), so the estimate stands for it."""
        t = t0
        for e in legs:
            est = float(self.estimates.times[e])
            price = self._price_now(e)
            if price is not None or self._tried_now(e):
                t += price[0] if price is not None and math.isfinite(price[0]) else est
                continue
            res = self._price_leg(*e, t, here=False)
            self.rec.cpu_path_s += res.cpu_s
            t += self._keep_price(*e, res, use="home")

    def _keep_price(self, i: int, j: int, res, use: str = "route") -> float:
        """LOP-P's plan ``res`` of leg (i, j) kept as its price (infinite when
        it is not valid) and recorded with what it priced, ``use`` ("route":
        the rest of the route at a waypoint, "leg": a leg at its start: both
        also TOM-P's from then on; "home": a way home mid-leg, the guard's
        alone, and only when valid, else noted as tried: :meth:`_price_way`);
        returns its time (s; TOM-P's estimate when it has none)."""
        est = float(self.estimates.times[i, j])
        time_s = float(res.travel_time_s) if math.isfinite(res.travel_time_s) else est
        amount = time_s if self.unit == "s" else self.endurance.amount(res)
        kept = (time_s if res.valid else math.inf, amount if res.valid else math.inf)
        stamp = self._stamp()
        if use != "home":
            self.priced[(i, j)] = kept + (self.now, self.belief.current)
        if res.valid or use != "home":
            self._guard_prices[(i, j)] = kept + (stamp,)
        else:
            self._tried[(i, j)] = stamp
        price = {"t_s": self.now, "edge": [i + 1, j + 1], "estimate_s": est, "priced_s": time_s,
                 "valid": bool(res.valid), "stopped_by": res.stopped_by, "for": use}
        if self.unit == "Wh":
            price.update(estimate_wh=float(self.estimates.energy_wh[i, j]), priced_wh=amount)
        self.rec.prices.append(price)
        return time_s

    def _declined(self, leg: LegFlight, moving) -> bool:
        """The guard at a leg's start: when the leg as LOP-P first planned it
        (valid or not), then any way home, does not fit what remains, the
        leg is not flown. Its first plan becomes its price (infinite when it
        is not valid: a blocked leg, as :meth:`_price` prices it), so TOM-P
        plans again from this waypoint knowing it (a route with fewer tasks,
        or another order), at most ``price_rounds`` times at one waypoint and
        time; after that the leg is flown and the guard mid-leg decides. A
        leg to the destination, home or along a survey pattern is always
        flown. ``moving``: how the vehicle was under way before the leg's
        plan (restored: it did not stop to turn)."""
        if leg.stay or leg.rejoin or leg.surveying or leg.fits_as_planned():
            return False
        at, n = self._declines
        n = n + 1 if at == (self.node, self.now) else 1
        if n > self.cfg.price_rounds:
            return False
        self._declines = ((self.node, self.now), n)
        self._keep_price(self.node, leg.goal_node, leg.path, use="leg")
        self._adopt_home_prices()
        self.rec.cpu_path_s += leg.cpu
        self.moving = moving
        return True

    def _adopt_home_prices(self) -> None:
        """The guard's prices of ways home made in the belief now become
        TOM-P's too, once the guard acts on them (a leg declined, the vehicle
        diverted): TOM-P's next route then knows why (without them it planned
        the declined leg again, six times, then flew it and was diverted)."""
        for e, (t, amount, stamp) in self._guard_prices.items():
            if self._of_belief_now(stamp) and (e not in self.priced or self.priced[e][2] < stamp[0]):
                self.priced[e] = (t, amount, stamp[0], stamp[1])

    def _price_leg(self, i: int, j: int, t: float, here: bool = True):
        """One leg's price from waypoint i at mission time t: LOP-P's plan
        (kept as the leg's first plan when it is the next one: from the
        heading the vehicle arrived with; a leg ahead from any heading, its
        arrival not known yet), or a survey edge's pattern judged by the
        verdict."""
        if self.survey is not None and self.survey.task(i, j) is not None:
            return self.survey.price(self.pattern_problem, t, [(i, j)])[(i, j)]
        here = here and i == self.node  # from where the vehicle is, as it is under way; a leg ahead: any heading
        start = self.pos if here else self.net.positions[i]
        route = self.estimates.routes.get((i, j))
        problem = self.lopp.problem(start, self.net.positions[j], t, self.belief, self.vehicle, self.bounds, route,
                                    moving=self.moving if here else None)
        res = self.lopp.plan_turning(problem, self.next_seed(), route, alone=True)
        if here:  # the leg about to be flown: its first plan, if the belief stays the same
            self._keep_first_plan(j, res)
        return res

    # ------------------------------------------------------------------ the record
    def _account(self, leg: LegFlight) -> LegRecord:
        """A leg is over: its row in the record, the mission's totals, and, at
        its goal, the waypoint reached (the task done, the guard's evidence)."""
        safety = leg.judge()
        row = leg.to_record(safety, self.remaining)
        r = self.rec
        r.legs.append(row)
        r.adaptation[len(r.legs) - 1] = leg.snaps
        r.cpu_path_s += row.cpu_s
        r.distance_m += row.distance_m
        r.collisions += row.collisions
        r.event_replans += leg.events
        r.fallbacks += len(leg.fallbacks)
        for key in ("min_land_clearance_m", "min_obstacle_clearance_m"):
            v = safety.get(key)
            if v is not None:
                old = getattr(r, key)
                setattr(r, key, float(v) if old is None else min(old, float(v)))
        self._note_remaining()
        goal_node = leg.goal_node
        if row.outcome == "battery_out":
            r.battery_out = True
            r.failure = (f"the battery ran out {np.linalg.norm(self.net.positions[goal_node] - self.pos):.0f} m "
                         f"before waypoint {goal_node + 1}" + self._blocked_note(goal_node))
        if leg.survey is not None:  # the lines flown were surveyed, whatever ended the leg
            self._credit_survey(leg, row)
        elif row.outcome == "arrived" and not leg.rejoin:
            i, j = sorted((self.node, goal_node))
            if (i, j) not in self.used and not leg.home:
                self._credit_edge(i, j)
        if row.outcome == "arrived":
            if not leg.rejoin:  # (a leg from mid-edge flies no edge: none is used up)
                self.used.add(tuple(sorted((self.node, goal_node))))
            self.node = goal_node
            r.flown_sequence.append(goal_node + 1)
            flown, expected = (row.t_path_s, leg.t_eps) if self.unit == "s" else (row.e_path_wh, leg.e_eps)
            if not (leg.home or leg.rejoin) and expected is not None and expected > 0 and math.isfinite(expected):
                self.guard.record_leg(flown, expected, leg.stretch())
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(node=self.node + 1, left=f"{self.remaining:.0f}{self.unit}")
        return row

    def within_obstacle_clearance(self, point) -> bool:
        """Whether ``point`` (3,) m lies within an obstacle's clearance as the
        belief has it now (radius + k_sigma sigma + LOP-P's clearance): no
        path can end there (:func:`planners.path.infeasibility.nearest_obstacle`)."""
        near = nearest_obstacle(self.belief.obstacles, point, self.now, self.lopp.k_sigma)
        return near is not None and near[1] < self.lopp.clearance_m

    def _blocked_note(self, node: int) -> str:
        """What a battery-out failure adds when waypoint ``node`` lies within an
        obstacle's clearance now (stress-78004, a drifting obstacle on the
        destination), else nothing."""
        return " (the waypoint lay within an obstacle's clearance)" \
            if self.within_obstacle_clearance(self.net.positions[node]) else ""

    def _note_remaining(self) -> None:
        """What remains, in the record: the time left, or on an energy battery
        the energy used and left and the mission's time so far."""
        r = self.rec
        if r.energy is None:
            r.remaining_time_s = self.remaining
            return
        start = 0.0 if self.departure is None else float(self.departure["depart_s"])
        r.energy.update(used_wh=float(self.endurance.used_wh), remaining_wh=float(self.remaining),
                        mission_time_s=float(self.now - start))

    def _credit_edge(self, i: int, j: int) -> None:
        """W_M's rule for an edge flown the first time (0-based ``i < j``): a
        task's weight, else the edge's (1; 0 between one survey area's
        pattern ends), booked by kind so the summary can say how the weight
        is made (:func:`mission.report.weight_made`)."""
        r, w = self.rec, float(self.net.weights[i, j])
        r.weight_collected += w
        if self.net.task[i, j]:
            r.n_tasks_done += 1
            r.n_task_legs += 1
            r.weight_from_tasks += w
        elif w > 0:
            r.n_transit_legs += 1
            r.weight_from_transits += w
        else:
            r.n_free_legs += 1

    def _credit_survey(self, leg: LegFlight, row: LegRecord) -> None:
        """A survey leg's weight: its pattern's, times the share of the
        pattern's survey lines the flown track went along (never counted
        twice); the leg's row and the record's area say what was surveyed."""
        task, r = leg.survey, self.rec
        share = task.flown_share(leg.flown_track()[0])
        k = next(a for a, area in enumerate(self.survey.areas) if task in area.tasks)
        area = r.survey_areas[k]
        pattern = area["patterns"][self.survey.areas[k].tasks.index(task)]
        before = pattern["flown_share"]
        gained = task.weight * max(share - before, 0.0)
        pattern["flown_share"] = max(share, before)
        pattern["weight_collected"] += gained
        area["weight_collected"] += gained
        r.weight_collected += gained
        r.survey_weight += gained
        r.n_tasks_done += int(share >= COMPLETE_SHARE > before)  # a pattern done counts as a task done
        row.survey = {"area": task.area, "pattern": task.index + 1, "reversed": leg.start_node == task.exit,
                      "weight": task.weight, "flown_share": share, "weight_collected": gained}


def run_mission(scenario, route: str | None = None, path: str | None = None, seed: int | None = None,
                progress: bool = False, config: MissionConfig | None = None) -> MissionRecord:
    """Run one mission of a scenario; planners default to the scenario's
    ``[planners]``, the seed to its ``seed`` and the mission's parameters to
    :meth:`MissionConfig.from_scenario`."""
    cfg = scenario.config["planners"]
    seed = scenario.seed if seed is None else int(seed)
    if seed != scenario.seed:
        scenario = scenario.with_seed(seed)
    return _Mission(scenario, route or cfg["route"], path or cfg["path"], seed, progress, config).run()
