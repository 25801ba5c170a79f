"""Synchron: TOM-P and LOP-P kept in step while the mission runs (the paper's
section 2.3 and Fig. 4), in the simulated world of :mod:`mission.world`.

The loop:

1. TOM-P plans a route from the current waypoint within the remaining time,
   with the expected time T_eps of each leg.
2. LOP-P flies each leg: a path from the vehicle's position; at every world
   update (current update period, obstacles moving) it re-plans from where
   the vehicle is, warm-started from the old path, and keeps the new path
   only if it is valid and better (Fig. 3). Between updates the forward-
   looking sonar (:mod:`mission.sonar`) sweeps along the leg; an obstacle
   newly seen, or found outside its believed uncertainty, that makes the rest
   of the path unsafe triggers an immediate re-plan (event-triggered).
3. The vehicle never drives on into a predicted collision: when no valid path
   exists it takes a safe fallback (hold station, or step away from the
   danger, for ``mission.hold_s``), recorded in the leg, and re-plans.
4. After each waypoint the leg's real time T_path is compared with T_eps.
   When it overran, the travelled edges are dropped, the remaining time is
   updated and TOM-P re-plans from this waypoint.
5. A battery guard keeps the destination reachable: routes are planned for
   the remaining time less a reserve learned from the legs so far (a high
   quantile of T_path / T_eps); at every waypoint and every path re-plan the
   rest of the route is checked against the remaining time with that
   reserve. Once the rest of the route is ``_PRICE_LEGS`` legs or fewer, the
   guard prices each of them with LOP-P itself (the leg planned in the
   current belief from its waypoint at its expected start time: obstacles in
   the way, not only the current, as TOM-P's edge estimates see it), and
   TOM-P's later plans see those prices. When the rest no longer fits, TOM-P
   re-plans; when no route fits, the route is cut and the vehicle goes home
   on a planned path.
6. The mission ends at the destination (``arrived``), or where the battery
   ran out (``battery_out``). A route cut (tasks dropped) is a separate fact
   with its reason; the mission succeeds when the vehicle arrived without a
   collision in the truth.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from mission.budgets import planner_budgets
from mission.lopp import LOPP, Belief, approach, remainder
from mission.tomp import TOMP, RoutePlan
from mission.world import Flight, World, merge_judgements, timed_clearances
from planners.base import PathProblem
from planners.path.evaluation import path_result

__all__ = ["run_mission", "MissionRecord", "LegRecord", "check_update_count"]

_MAX_TRACK_POINTS = 300


@dataclass
class LegRecord:
    """One LOP-P leg (a Table 2 row). ``edge`` uses 1-based waypoint numbers."""

    plan: int
    edge: list
    violation: float
    violations: dict
    collisions: int
    path_cost: float
    cpu_s: float
    t_path_s: float
    t_eps_s: float
    remaining_s: float
    replan: bool
    path_replans: int
    path_replans_kept: int
    status: str
    #: a leg home after the route was cut (the destination, straight from where the vehicle was)
    abort: bool = False
    #: path re-plans triggered by the sonar (an obstacle newly seen or outside its belief)
    event_replans: int = 0
    #: safe fallbacks taken (no valid path): [{t_s, duration_s, action, position}]
    fallbacks: list = field(default_factory=list)
    #: "arrived" at the leg's goal, "diverted" home by the battery guard, or "battery_out"
    outcome: str = "arrived"
    #: the violation LOP-P believed the path it followed had, after each world update
    planned_violation: list = field(default_factory=list)
    distance_m: float = 0.0
    path: list = field(default_factory=list, repr=False)
    times: list = field(default_factory=list, repr=False)
    #: every LOP-P plan of the leg: t_s, kept_new (the vehicle followed the new path), the planner
    #: result that came out (planner spec, stopped_by, status, valid) and the path followed (thinned)
    plans: list = field(default_factory=list, repr=False)


@dataclass
class MissionRecord:
    """Everything about one mission run; ``to_dict()`` is the JSON record."""

    scenario: str
    seed: int
    planners: dict
    #: the planners' budgets: mode ("work": deterministic, "wall": real time) and per-call route / path budgets
    budgets: dict
    frame: dict
    vehicle: dict
    network: dict
    estimator: str
    update_period_s: float
    time_budget_s: float
    route_plans: list = field(default_factory=list)
    legs: list = field(default_factory=list)
    #: the vehicle reached the destination
    arrived: bool = False
    #: tasks were dropped and the vehicle sent home (route_cut_reason says why)
    route_cut: bool = False
    route_cut_reason: str | None = None
    #: the battery ran out before the destination
    battery_out: bool = False
    #: why the mission failed (not arrived, or a collision in the truth); None on success
    failure: str | None = None
    remaining_time_s: float = 0.0
    weight_collected: float = 0.0
    n_tasks_done: int = 0
    distance_m: float = 0.0
    flown_sequence: list = field(default_factory=list)
    #: pieces of the flown track that touched land or entered a true obstacle
    collisions: int = 0
    #: smallest true clearance (m) of the whole flown track to land / to any obstacle's true surface
    min_land_clearance_m: float | None = None
    min_obstacle_clearance_m: float | None = None
    #: the battery guard's reserve (share of the remaining time) when each route was planned
    reserves: list = field(default_factory=list)
    #: the guard's LOP-P prices of the route's last legs: {t_s, edge (1-based), estimate_s, priced_s, valid}
    prices: list = field(default_factory=list)
    event_replans: int = 0
    fallbacks: int = 0
    cpu_route_s: float = 0.0
    cpu_path_s: float = 0.0
    wall_s: float = 0.0
    #: leg index -> [(t, believed current, path samples, kept_new)] (in memory only, for plots)
    adaptation: dict = field(default_factory=dict, repr=False)

    @property
    def success(self) -> bool:
        """Arrived at the destination and never in land or an obstacle in the
        truth (a route cut alone is not a failure)."""
        return self.arrived and self.collisions == 0

    def to_dict(self) -> dict:
        keep, self.adaptation = self.adaptation, {}
        try:
            d = asdict(self)
        finally:
            self.adaptation = keep
        d.pop("adaptation", None)
        d["success"] = self.success
        d["collided"] = self.collisions > 0
        d["n_route_plans"] = len(self.route_plans)
        d["n_replans"] = max(len(self.route_plans) - 1, 0)
        return d


def _search(res) -> dict:
    """What planned a LOP-P result and what stopped its search (the record's
    ``legs[].plans[]``): a plan stopped by ``wall_clock`` in the default work
    mode means the cap, not the work budget, ended it, so the mission may
    differ on a slower or busier machine."""
    return {"planner": res.planner, "stopped_by": res.stopped_by, "status": res.status.value,
            "valid": bool(res.valid)}


def _thin(track: np.ndarray, times: np.ndarray, n: int = _MAX_TRACK_POINTS):
    if len(track) <= n:
        return track, times
    idx = np.unique(np.r_[np.linspace(0, len(track) - 1, n).astype(int), len(track) - 1])
    return track[idx], times[idx]


def _update_period(scenario, world: World) -> float:
    every = scenario.config["planners"]["replan_every_s"]
    if every > 0:
        return every
    cur = world.truth_current
    if not cur.steady and hasattr(cur, "update_period_s"):
        return float(cur.update_period_s)
    if not cur.steady or world.truth_obstacles.any_moving:
        return 600.0
    return math.inf


def check_update_count(scenario, period_s: float, time_budget_s: float) -> None:
    """Refuse (ScenarioError naming the key that sets the period) a mission
    whose world updates, each a sonar sweep and a LOP-P re-plan, would exceed
    :data:`models.scenario.MAX_WORLD_UPDATES` over its time budget."""
    from models.scenario import MAX_WORLD_UPDATES, ScenarioError

    if not math.isfinite(period_s) or time_budget_s <= 0:
        return
    n = time_budget_s / period_s
    if n <= MAX_WORLD_UPDATES:
        return
    cfg = scenario.config
    if cfg["planners"]["replan_every_s"] > 0:
        key = "planners.replan_every_s"
    elif cfg["current"]["kind"] == "lamb" and cfg["current"]["evolve"]:
        key = "current.update_rate"
    else:
        key = "mission.time_budget_s"
    raise ScenarioError(key, f"a world update (sonar sweep and LOP-P re-plan) every {period_s:g} s over "
                             f"mission.time_budget_s = {time_budget_s:g} s makes {n:.0f} updates; at most "
                             f"{MAX_WORLD_UPDATES} are allowed (planners.replan_every_s >= "
                             f"{time_budget_s / MAX_WORLD_UPDATES:g} s)")


def learned_reserve(t_path_s, t_eps_s, floor: float, quantile: float, cap: float = 0.5) -> float:
    """The battery guard's reserve, a share of the expected time of the rest of
    the route: the ``quantile`` of the flown legs' T_path / T_eps ratios, each
    leg weighted by its expected time T_eps (a 60-s leg that took 90 s says
    less about the next hour than a 20-min leg 10 % late), less one; never
    below ``floor`` nor above ``cap``."""
    tp = np.asarray(t_path_s, float)
    te = np.asarray(t_eps_s, float)
    ok = np.isfinite(tp) & np.isfinite(te) & (te > 0)
    if not ok.any():
        return float(floor)
    ratio, w = tp[ok] / te[ok], te[ok]
    order = np.argsort(ratio)
    cum = np.cumsum(w[order]) / w.sum()
    q = float(ratio[order][min(int(np.searchsorted(cum, quantile)), len(ratio) - 1)])
    return float(min(max(floor, q - 1.0), cap))


_ESCAPE_DIRECTIONS = 8
#: an invalid path is flown up to this many sonar sweeps of travel before its first danger
_STOP_SWEEPS = 3
#: the guard trusts a leg's own progress once it has flown this much planned time (s)
_MIN_PROGRESS_S = 120.0
#: on a leg to the destination that the battery guard finds too slow, LOP-P looks for a faster path
#: from where the vehicle is at most this often (s of mission time)
_GUARD_REPLAN_S = 120.0
#: the battery guard prices the rest of the route with LOP-P once it is this many legs or fewer
_PRICE_LEGS = 4
#: a leg's price is kept this long (s of mission time) before it is planned again
_PRICE_FRESH_S = 600.0
#: TOM-P re-plans at most this often at one waypoint while the priced rest of its route does not fit
_PRICE_ROUNDS = 6


class _Progress:
    """How far along a path the vehicle is, as it knows it (position and
    clock): the planned time of the stretch flown and of the rest, from the
    path's planned duration shared out by length."""

    def __init__(self, path, t0: float):
        S = np.asarray(path.samples, float)
        self.samples = S
        self.cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(S, axis=0), axis=1))]
        self.duration = float(path.travel_time_s) if np.isfinite(path.travel_time_s) else 0.0
        self.t0 = t0

    def at(self, position, t: float) -> tuple[float, float, float]:
        """(planned rest s, elapsed s, planned time of the stretch flown s)."""
        total = self.cum[-1]
        if total <= 0 or self.duration <= 0:
            return 0.0, t - self.t0, 0.0
        k = int(np.argmin(np.linalg.norm(self.samples - np.asarray(position, float), axis=1)))
        f = self.cum[k] / total
        return (1.0 - f) * self.duration, t - self.t0, f * self.duration


class _Mission:
    """The state of one running mission (internal; use :func:`run_mission`)."""

    def __init__(self, scenario, route: str, path: str, seed: int, progress: bool):
        cfg = scenario.config
        self.scenario = scenario
        self.seed = seed
        route_budget, path_budget = planner_budgets(cfg["planners"])
        self.tomp = TOMP(route, budget=route_budget)
        self.lopp = LOPP(path, budget=path_budget)
        self.world = World(scenario, seed, k_sigma=self.lopp.k_sigma)
        self.net = scenario.network()
        self.vehicle = scenario.vehicle()
        self.bounds = scenario.bounds
        m = cfg["mission"]
        self.T_total = float(m["time_budget_s"])
        self.tolerance = float(m["overrun_tolerance_s"])
        self.hold_s = float(m["hold_s"])
        self.reserve_floor = float(m["reserve_fraction"])
        self.reserve_quantile = float(m["reserve_quantile"])
        self.period = _update_period(scenario, self.world)
        check_update_count(scenario, self.period, self.T_total)
        self.now = 0.0
        self.node = self.net.start
        self.pos = self.net.positions[self.node].copy()
        self.moving = None  # (ground velocity m/s, straight run m) while under way on a path, else None
        self._flying = None  # the path followed when the last leg ended
        self.used: set = set()
        self.calls = 0
        self.flown_times: list[tuple[float, float]] = []  # (T_path, T_eps) of the legs flown as planned
        self.priced: dict[tuple[int, int], tuple[float, float]] = {}  # edge -> (LOP-P's planned time s, when)
        self._priced_plan = None  # the price of the next leg, kept as its first plan (see _price_plan)
        self.belief = self._observe()
        self.bar = None
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(total=None, unit="leg", desc="mission", leave=False, dynamic_ncols=True)
        a = cfg["area"]
        self.rec = MissionRecord(
            scenario=scenario.source, seed=seed,
            planners={"route": self.tomp.spec, "path": self.lopp.spec},
            budgets={"mode": path_budget.mode, "route": route_budget.describe(), "path": path_budget.describe()},
            frame={"origin_lat": a["origin_lat"], "origin_lon": a["origin_lon"]}, vehicle=self.vehicle.describe(),
            network=self.net.describe(), estimator=self.tomp.estimator,
            update_period_s=self.period if math.isfinite(self.period) else None, time_budget_s=self.T_total,
            remaining_time_s=self.T_total, flown_sequence=[self.node + 1])

    # ------------------------------------------------------------------ helpers
    def _seed(self) -> int:
        self.calls += 1
        return int(np.random.SeedSequence([self.seed, 60, self.calls]).generate_state(1)[0])

    def _observe(self, heading=None) -> Belief:
        """A world update: the current measured afresh and a sonar sweep."""
        current = self.world.current_belief(self.now)
        obstacles, _ = self.world.observe_obstacles(self.now, self.pos, heading, current)
        return Belief(current, obstacles, self.world.terrain, self.world.bathymetry)

    def _sweep(self, heading) -> np.ndarray:
        """A sonar sweep along the track: the belief's obstacles updated; the events."""
        obstacles, events = self.world.observe_obstacles(self.now, self.pos, heading, self.belief.current)
        self.belief = Belief(self.belief.current, obstacles, self.belief.terrain, self.belief.bathymetry)
        return events

    @property
    def remaining(self) -> float:
        return self.T_total - self.now

    @property
    def reserve(self) -> float:
        tp, te = zip(*self.flown_times) if self.flown_times else ((), ())
        return learned_reserve(tp, te, self.reserve_floor, self.reserve_quantile)

    def _next_update(self) -> float:
        if not math.isfinite(self.period):
            return math.inf
        return (math.floor(self.now / self.period + 1e-9) + 1) * self.period

    def _problem(self, goal, route=None) -> PathProblem:
        """The path problem from where the vehicle is now, on the move
        (``self.moving``: the approach along the path it flies) or not."""
        return self.lopp.problem(self.pos, goal, self.now, self.belief, self.vehicle, self.bounds, route,
                                 moving=self.moving)

    # ------------------------------------------------------------------ the safe fallback
    def _fallback(self) -> tuple[Flight, str]:
        """No valid path: hold station for ``hold_s``, or, when holding is not
        safe in the belief (a drifting obstacle, a current the vehicle cannot
        stem), step away along the safest of eight directions. The choice is
        made in the belief; the truth flies it."""
        V = self.vehicle.speed
        H = max(min(self.hold_s, self.remaining), 1.0)
        margin = self.lopp.clearance_m

        def score(S, T):
            """(the smallest clearance over the move, the clearance where it ends) m."""
            obs, land = timed_clearances(S, T, self.belief.obstacles, self.belief.terrain, self.lopp.k_sigma)
            per_piece = np.minimum(obs, land - margin)
            return float(per_piece.min()), float(per_piece[-1])

        def better(a, b) -> bool:
            # the smallest clearance decides; where it ties (the vehicle is already inside a margin, so the
            # start binds every move), the move that ends farther out
            return a[0] > b[0] + 1e-6 or (abs(a[0] - b[0]) <= 1e-6 and a[1] > b[1] + 1e-6)

        n = max(int(np.ceil(H / 10.0)), 1)
        T = self.now + np.linspace(0.0, H, n + 1)
        c = np.asarray(self.belief.current.velocity(self.pos[None], self.now), float).reshape(-1)
        stay = np.repeat(self.pos[None], n + 1, axis=0)
        cannot_hold = np.inf if np.linalg.norm(c[:2]) > V else 0.0
        hold = score(stay, T)
        best = ((hold[0] - cannot_hold, hold[1] - cannot_hold), "hold", None)
        if best[0][0] < margin:
            (x0, x1), (y0, y1), _ = self.bounds
            for k in range(_ESCAPE_DIRECTIONS):
                ang = 2.0 * np.pi * k / _ESCAPE_DIRECTIONS
                end = self.pos + V * H * np.array([np.cos(ang), np.sin(ang), 0.0])
                end[0] = min(max(end[0], x0), x1)
                end[1] = min(max(end[1], y0), y1)
                S = self.pos + np.linspace(0.0, 1.0, n + 1)[:, None] * (end - self.pos)
                sc = score(S, T)
                if better(sc, best[0]):
                    best = (sc, f"step away {int(round(np.degrees(ang))) % 360} deg", S)
        if best[2] is None:
            return self.world.hold(self.pos, self.now, H), "hold"
        return self.world.fly(best[2], self.now), best[1]

    def _safe_prefix(self, problem: PathProblem, path) -> object | None:
        """The part of an invalid path the vehicle may still fly: the longest
        prefix that is valid in the belief (found by bisection over its
        samples), less a stopping distance of ``_STOP_SWEEPS`` sonar sweeps of
        travel before the danger; None when that is shorter than one sweep's
        travel (the danger is at hand: fall back). A danger far ahead (say an
        unseen obstacle whose believed uncertainty has grown over the goal) is
        approached on a valid path and looked at with the sonar, not waited for."""
        S = np.asarray(path.samples, float)
        if len(S) < 3:
            return None

        def ok(k: int) -> bool:
            sub = replace(problem, goal=S[k].copy())
            return path_result(sub, S[:k + 1]).valid

        lo, hi = 0, len(S) - 1  # ok(lo) holds (a point), ok(hi) does not (the path is invalid)
        if not ok(1):
            return None
        lo = 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(S[:lo + 1], axis=0), axis=1))]
        step = self.vehicle.speed * self.world.sonar.sweep_period_s
        k = int(np.searchsorted(cum, cum[-1] - _STOP_SWEEPS * step, side="right")) - 1
        if k < 1 or cum[k] < step:
            return None
        return path_result(replace(problem, goal=S[k].copy()), S[:k + 1])

    # ------------------------------------------------------------------ one leg
    def fly_leg(self, goal_node: int, t_eps: float | None, route, plan_idx: int, home: bool = False) -> LegRecord:
        """Fly to waypoint ``goal_node``; ``home``: a leg to the destination
        after a route cut, or any leg to the destination (never diverted: going
        home is what a diversion would do; a battery that cannot last is
        recorded as ``battery_out`` with how far the destination was)."""
        stay = home or goal_node == self.net.end  # the guard never diverts this leg
        goal = self.net.positions[goal_node]
        if np.linalg.norm(self.pos - self.net.positions[self.node]) < 1.0:
            self.moving = None  # a leg begun at a waypoint: any heading (the vehicle turns there)
        # else a leg home from where the guard diverted the vehicle: it is still under way on its heading
        lead_in = self.moving  # how the leg's first run is entered (the truth judges its turn from it)
        self.world.start_leg()
        # a sonar sweep at the waypoint before planning the leg, looking towards the goal
        self._sweep((goal - self.pos)[:2])
        problem = self._problem(goal, route)
        res = self._price_plan(goal_node)
        path = None
        if res is not None:
            self.rec.cpu_path_s -= res.cpu_s  # the price's CPU now counts in this leg
        elif self.moving is not None and self._flying is not None:
            # diverted mid-leg: re-planned from the path the vehicle is on, as any re-plan on the move
            path, _, res, _ = self.lopp.replan(problem, self._flying, self._seed())
        else:
            res = self.lopp.plan(problem, self._seed(), route)
        cpu = res.cpu_s
        if path is None or path.samples is None:
            path = res if res.samples is not None else path_result(problem, np.array([self.pos, goal]))
        if t_eps is None:  # a leg home from mid-leg: expected as LOP-P planned it
            t_eps = float(path.travel_time_s)
        start_t = self.now
        flown: list[Flight] = []  # every part flown, in order (the record's track)
        runs: list[list[Flight]] = [[]]  # contiguous parts of planned paths, judged together
        judgements: list[dict] = []
        replans = kept = events = 0
        fallbacks: list[dict] = []
        snaps = [(self.now, self.belief.current, path.samples, True)]
        searches = [_search(res)]  # what planned each entry of snaps, and what stopped it
        planned_violation = [float(path.violation)]
        outcome = "arrived"
        guard_t = -math.inf  # when the battery guard last asked for a faster path on this leg (s)
        while outcome == "arrived":
            target = path
            if not path.valid and np.linalg.norm(goal - self.pos) >= 1.0:
                target = self._safe_prefix(self._problem(goal), path) or path
            if not target.valid and np.linalg.norm(goal - self.pos) >= 1.0:
                # the vehicle cannot be kept safe on any path: never drive on hoping
                flight, action = self._fallback()
                judgements.append(self.world.judge_hold(flight) if action == "hold" else self.world.judge(flight))
                fallbacks.append({"t_s": self.now, "duration_s": flight.duration_s, "action": action,
                                  "position": self.pos.tolist()})
                flown.append(flight)
                runs.append([])
                self.now = float(flight.arrival_s[-1])
                self.pos = flight.samples[-1].copy()
                self.moving = None  # held or stepped away: it turns where it is
                if self.now >= self.T_total:
                    outcome = "battery_out"
                    break
                self.belief = self._observe()  # held or stepped away: the vehicle turns and looks all round
                problem = self._problem(goal)
                path, took_new, new, _ = self.lopp.replan(problem, path, self._seed())
                cpu += new.cpu_s
                replans += 1
                kept += int(took_new)
                snaps.append((self.now, self.belief.current, path.samples, took_new))
                searches.append(_search(new))
                planned_violation.append(float(path.violation))
                if not stay and not path.valid and self._guard_fails(path.travel_time_s, 0.0, 0.0, goal_node):
                    # still no safe way on after holding, and the way on no longer gets home in time (stress-97
                    # held 17 times, 1000 s, off a blocked waypoint and then could not get home): go home now
                    outcome = "diverted"
                    break
                continue
            flight = self.world.fly(target.samples, self.now)
            progress = _Progress(path, self.now)
            while True:
                t_up = self._next_update()
                t_sweep = self.now + self.world.sonar.sweep_period_s
                t_stop = min(t_up, t_sweep, self.T_total)
                if flight.arrival_s[-1] <= t_stop:
                    runs[-1].append(flight)
                    flown.append(flight)
                    self.now = float(flight.arrival_s[-1])
                    self.pos = flight.samples[-1].copy()
                    if target is path:
                        self.pos = goal.copy()
                        break
                    self.moving = approach(target.samples, target.sample_times, self.pos)[:2]
                    trigger = "prefix"  # at the end of the safe part of an invalid path: look again, re-plan
                else:
                    trigger = None
                if trigger is None:
                    runs[-1].append(flight.until(t_stop))
                    flown.append(runs[-1][-1])
                    flight = flight.after(t_stop)
                    self.now = float(t_stop)
                    self.pos = flight.samples[0].copy()
                    self.moving = approach(target.samples, target.sample_times, self.pos)[:2]
                    if t_stop >= self.T_total:
                        outcome = "battery_out"
                        break
                    short = self._guard_fails(*progress.at(self.pos, self.now), goal_node)
                    if short and not stay:
                        outcome = "diverted"  # the battery guard, as the vehicle sees its progress on the leg
                        break
                    if t_up <= t_sweep:  # a world update: new current map, all-round sweep (Fig. 3)
                        self.belief = self._observe(flight.heading(self.now))
                        trigger = "update"
                    else:
                        self._sweep(flight.heading(self.now))
                        # anything in view (newly seen, outside its belief, or closing in): is the rest safe?
                        if self.world.last_seen.any():
                            ahead = replace(self._problem(goal), goal=target.samples[-1].copy())
                            if not path_result(ahead, remainder(target.samples, self.pos)).valid:
                                trigger = "event"
                    if trigger is None and short and self.now - guard_t >= _GUARD_REPLAN_S:
                        # a leg that already goes home and no longer fits: look for a faster path from here
                        guard_t = self.now
                        trigger = "guard"
                else:
                    self._sweep(flight.heading(self.now))
                if trigger is None:
                    continue
                problem = self._problem(goal)
                if target is not path:  # the rest of the whole path, not of its safe part, is the old plan
                    path = path_result(problem, remainder(path.samples, self.pos))
                if np.linalg.norm(goal - self.pos) < 50.0 and trigger == "update":
                    path = path_result(problem, remainder(path.samples, self.pos))  # nearly there: finish it
                    if path.valid:
                        target = path  # the flight goes on along the same samples
                        continue
                path, took_new, new, _ = self.lopp.replan(problem, path, self._seed())
                cpu += new.cpu_s
                replans += 1
                events += trigger == "event"
                kept += int(took_new)
                snaps.append((self.now, self.belief.current, path.samples, took_new))
                searches.append(_search(new))
                planned_violation.append(float(path.violation))
                break
            if outcome != "arrived" or np.linalg.norm(goal - self.pos) < 1e-6:
                break
            if not stay and not path.valid and self._guard_fails(path.travel_time_s, 0.0, 0.0, goal_node):
                outcome = "diverted"  # no safe way on to the waypoint that still gets home: go home
                break
        leg = self._record_leg(goal_node, plan_idx, flown, runs, judgements, res, path, cpu, start_t, t_eps,
                               replans, kept, events, fallbacks, snaps, searches, planned_violation, outcome,
                               home, lead_in)
        self._flying = path  # what the vehicle was following when the leg ended
        return leg

    def _guard_fails(self, rest_s: float, elapsed_s: float, planned_elapsed_s: float, goal_node: int) -> bool:
        """The mid-leg battery guard: the rest of the leg (``rest_s`` as
        planned), then home from the goal by the fastest estimate, no longer
        fits the remaining time with the reserve, learned from the legs flown
        and from this leg so far (``elapsed_s`` against the ``planned_elapsed_s``
        of the same stretch)."""
        end = self.net.end
        home_s = 0.0 if goal_node == end else float(self._est.times[goal_node, end])
        trusted = planned_elapsed_s >= _MIN_PROGRESS_S
        flown = list(self.flown_times) + ([(elapsed_s, planned_elapsed_s)] if trusted else [])
        tp, te = zip(*flown) if flown else ((), ())
        reserve = learned_reserve(tp, te, self.reserve_floor, self.reserve_quantile)
        return (rest_s + home_s) * (1.0 + reserve) > self.remaining

    def _record_leg(self, goal_node, plan_idx, flown, runs, judgements, res, path, cpu, start_t, t_eps, replans, kept,
                    events, fallbacks, snaps, searches, planned_violation, outcome, home, lead_in=None) -> LegRecord:
        for i, run in enumerate(runs):
            if run:
                track = np.vstack([run[0].samples] + [p.samples[1:] for p in run[1:]])
                times = np.concatenate([run[0].arrival_s] + [p.arrival_s[1:] for p in run[1:]])
                if len(track) >= 2:
                    flight = Flight(track, times, all(p.feasible for p in run), run[-1].ahead)
                    judgements.append(self.world.judge(flight, approach=lead_in if i == 0 else None))
        safety = merge_judgements(judgements) if judgements else self.world.judge(
            Flight(self.pos[None].repeat(2, 0), np.array([self.now, self.now]), True))
        track = np.vstack([flown[0].samples] + [p.samples[1:] for p in flown[1:]]) if flown else self.pos[None]
        times = np.concatenate([flown[0].arrival_s] + [p.arrival_s[1:] for p in flown[1:]]) if flown else \
            np.array([self.now])
        thin_track, thin_times = _thin(track, times)
        leg = LegRecord(
            plan=plan_idx, edge=[self.node + 1, goal_node + 1], violation=safety.get("violation", 0.0),
            violations={k: v for k, v in safety.items() if k not in ("violation",)},
            collisions=int(safety.get("land_hits", 0) + safety.get("obstacle_hits", 0)),
            path_cost=float(path.cost), cpu_s=float(cpu), t_path_s=float(self.now - start_t), t_eps_s=float(t_eps),
            remaining_s=float(self.remaining), replan=False, path_replans=replans, path_replans_kept=kept,
            status=res.status.value, abort=home, event_replans=events, fallbacks=fallbacks, outcome=outcome,
            planned_violation=planned_violation,
            distance_m=float(np.linalg.norm(np.diff(track, axis=0), axis=1).sum()),
            path=thin_track.tolist(), times=thin_times.tolist(),
            plans=[{"t_s": t, "kept_new": k, **srch, "path": _thin(p, np.zeros(len(p)), 80)[0].tolist()}
                   for (t, _, p, k), srch in zip(snaps, searches)])
        r = self.rec
        r.legs.append(leg)
        r.adaptation[len(r.legs) - 1] = snaps
        r.cpu_path_s += leg.cpu_s
        r.distance_m += leg.distance_m
        r.collisions += leg.collisions
        r.event_replans += events
        r.fallbacks += len(fallbacks)
        for key in ("min_land_clearance_m", "min_obstacle_clearance_m"):
            v = safety.get(key)
            if v is not None:
                old = getattr(r, key)
                setattr(r, key, float(v) if old is None else min(old, float(v)))
        r.remaining_time_s = self.remaining
        if outcome == "battery_out":
            r.battery_out = True
            r.failure = (f"the battery ran out {np.linalg.norm(self.net.positions[goal_node] - self.pos):.0f} m "
                         f"before waypoint {goal_node + 1}")
        elif outcome == "arrived":
            i, j = sorted((self.node, goal_node))
            if (i, j) not in self.used and not home:
                r.weight_collected += float(self.net.weights[i, j])
                r.n_tasks_done += int(self.net.task[i, j])
            self.used.add((i, j))
            self.node = goal_node
            r.flown_sequence.append(goal_node + 1)
            if not home and t_eps > 0 and math.isfinite(t_eps):
                self.flown_times.append((leg.t_path_s, t_eps))
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(node=self.node + 1, left=f"{self.remaining:.0f}s")
        return leg

    # ------------------------------------------------------------------ the loop
    def plan_route(self, warm) -> RoutePlan:
        est = self.tomp.estimates(self.net, self.vehicle, self.belief.current, self.world.terrain, self.now,
                                  self.bounds)
        if self.priced:  # the guard's LOP-P prices replace TOM-P's estimates of those edges
            times = est.times.copy()
            for (i, j), (t, _) in self.priced.items():
                times[i, j] = t
            est = replace(est, times=times)
        self._est = est
        res = self.reserve
        self.tomp.reserve_fraction = res / (1.0 + res)  # the route fits remaining / (1 + reserve)
        plan = self.tomp.plan(self.net, self.node, self.remaining, self.used, est, self._seed(), warm)
        self.rec.route_plans.append(plan.to_record())
        self.rec.reserves.append(res)
        self.rec.cpu_route_s += plan.cpu_s
        return plan

    def cut_route(self, reason: str, from_waypoint: bool = True) -> None:
        """The route is cut: record why and go home on a planned path (from the
        waypoint the vehicle is at, or from where it was diverted)."""
        r = self.rec
        r.route_cut = True
        r.route_cut_reason = f"{r.route_cut_reason}; {reason}" if r.route_cut_reason else reason
        end = self.net.end
        if self.node == end and from_waypoint:
            return
        t_eps = float(self._est.times[self.node, end]) if from_waypoint else None
        route = self._est.routes.get((self.node, end)) if from_waypoint else None
        self.fly_leg(end, t_eps, route, len(r.route_plans) - 1, home=True)

    def _route_fits(self, plan: RoutePlan, k: int) -> bool:
        """The waypoint battery guard: the rest of the route after leg k, as
        estimated when it was planned, or as LOP-P priced its legs, fits the
        remaining time with the reserve. Prices the legs first (see
        :meth:`_price`) once there are ``_PRICE_LEGS`` or fewer."""
        legs = list(zip(plan.sequence[k + 1:-1], plan.sequence[k + 2:]))
        if len(legs) <= _PRICE_LEGS:
            self._price(legs)
        rest = sum(self.priced.get(e, (t, 0.0))[0] for e, t in zip(legs, plan.t_eps_s[k + 1:]))
        return rest * (1.0 + self.reserve) <= self.remaining

    def _price_plan(self, goal_node: int):
        """The guard's price of the leg from here to ``goal_node`` as the leg's
        first plan: a valid LOP-P plan of the same problem (same place, time,
        current and obstacles: the waypoint's sonar sweep saw nothing new), or
        None."""
        hit, self._priced_plan = self._priced_plan, None
        if hit is None:
            return None
        i, j, t, current, obstacles, res = hit
        same = (i, j) == (self.node, goal_node) and t == self.now and current is self.belief.current \
            and obstacles is self.belief.obstacles
        return res if same and res.valid and res.samples is not None else None

    def _price(self, legs) -> None:
        """LOP-P's price of each leg (i, j): the leg planned in the current
        belief from waypoint i at its expected start (now plus the prices of
        the legs before it); kept ``_PRICE_FRESH_S``. The path planner alone,
        no rescue: a leg it finds no valid path for is priced as blocked
        (infinite: no route through it fits, and TOM-P's next plans avoid it
        until the price is renewed; its best path's time still dates the
        legs after it). An invalid path's time promises nothing (stress-1:
        a leg priced 320 s on an invalid path took the route into a blocked
        leg with no time left to go round)."""
        t = self.now
        for i, j in legs:
            est = float(self._est.times[i, j])
            old = self.priced.get((i, j))
            if old is not None and self.now - old[1] < _PRICE_FRESH_S:
                t += old[0] if math.isfinite(old[0]) else est
                continue
            start = self.pos if i == self.node else self.net.positions[i]
            route = self._est.routes.get((i, j))
            problem = self.lopp.problem(start, self.net.positions[j], t, self.belief, self.vehicle, self.bounds, route)
            res = self.lopp.plan_alone(problem, self._seed(), route)
            self.rec.cpu_path_s += res.cpu_s
            if i == self.node:  # the leg about to be flown: its first plan, if the belief stays the same
                self._priced_plan = (i, j, self.now, self.belief.current, self.belief.obstacles, res)
            time_s = float(res.travel_time_s) if math.isfinite(res.travel_time_s) else est
            self.priced[(i, j)] = (time_s if res.valid else math.inf, self.now)
            self.rec.prices.append({"t_s": self.now, "edge": [i + 1, j + 1], "estimate_s": est, "priced_s": time_s,
                                    "valid": bool(res.valid), "stopped_by": res.stopped_by})
            t += time_s

    def run(self) -> MissionRecord:
        t0 = time.perf_counter()
        end = self.net.end
        warm = None
        max_legs = self.net.n * (self.net.n - 1) // 2 + 1
        try:
            while len(self.rec.legs) < max_legs and self.node != end:
                plan = self.plan_route(warm)
                rounds = 0
                while plan.valid and not self._route_fits(plan, -1):
                    rounds += 1  # the guard priced the route's last legs: TOM-P plans again with those prices
                    if rounds > _PRICE_ROUNDS:
                        break
                    plan = self.plan_route(None)
                if plan.valid and rounds > _PRICE_ROUNDS:
                    self.cut_route(f"at waypoint {self.node + 1}: after {_PRICE_ROUNDS} routes, none of whose "
                                   f"last legs as LOP-P priced them fit the remaining {self.remaining:.0f} s "
                                   f"with a {100 * self.reserve:.0f} % reserve")
                    break
                if not plan.valid:
                    fastest = self._est.times[self.node, end]
                    self.cut_route(f"at waypoint {self.node + 1}: no route reaches waypoint {end + 1} within the "
                                   f"remaining {self.remaining:.0f} s with a {100 * self.reserve:.0f} % reserve "
                                   f"(direct estimate {fastest:.0f} s; {plan.status}: {plan.message})")
                    break
                warm = plan.result
                replan = False
                for k in range(len(plan.sequence) - 1):
                    nxt = plan.sequence[k + 1]
                    leg = self.fly_leg(nxt, plan.t_eps_s[k], plan.routes.get((plan.sequence[k], nxt)),
                                       len(self.rec.route_plans) - 1)
                    if leg.outcome == "battery_out":
                        break
                    if leg.outcome == "diverted":
                        self.cut_route(f"battery guard on leg {leg.edge[0]}-{leg.edge[1]}: the waypoint and then "
                                       f"home no longer fit the remaining {self.remaining:.0f} s with the "
                                       f"reserve learned from the legs so far", from_waypoint=False)
                        break
                    if self.node == end:
                        break
                    overran = leg.t_path_s > leg.t_eps_s + self.tolerance
                    if overran or not self._route_fits(plan, k):
                        leg.replan = True
                        replan = True
                        warm = None
                        break
                if not replan:
                    break
        finally:
            if self.bar is not None:
                self.bar.close()
        r = self.rec
        r.arrived = self.node == end and not r.battery_out
        r.remaining_time_s = self.remaining
        if not r.arrived and r.failure is None:
            r.failure = f"the vehicle did not reach the destination (waypoint {end + 1})"
        if r.collisions and r.failure is None:
            r.failure = f"the flown track entered land or an obstacle in {r.collisions} pieces"
        r.wall_s = time.perf_counter() - t0
        return r


def run_mission(scenario, route: str | None = None, path: str | None = None, seed: int | None = None,
                progress: bool = False) -> MissionRecord:
    """Run one mission of a scenario; planners default to the scenario's
    ``[planners]`` and the seed to its ``seed``."""
    cfg = scenario.config["planners"]
    seed = scenario.seed if seed is None else int(seed)
    if seed != scenario.seed:
        scenario = scenario.with_seed(seed)
    return _Mission(scenario, route or cfg["route"], path or cfg["path"], seed, progress).run()

