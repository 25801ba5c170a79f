"""One leg of a mission in flight: LOP-P's side of the loop (the paper's Fig. 3).

A :class:`LegFlight` holds the leg's state, the path the vehicle follows and
everything it flew, planned and decided, and has one method per step:

1. :meth:`~LegFlight.plan`: at the waypoint, a sonar sweep towards the goal,
   then the leg's first path (the battery guard's price of the leg when it
   planned the same problem, else LOP-P).
2. :meth:`~LegFlight.target`: the path to fly, or its safe part when it is
   invalid; none when the vehicle cannot be kept safe on any path.
3. :meth:`~LegFlight.fly_until_event`: fly it in the world until the goal,
   the end of its safe part, or an event, and react: a world update (new
   current map) or a sonar sweep that finds the rest unsafe re-plans from
   where the vehicle is, warm-started from the old path, keeping the new one
   only if it is valid and better; the battery guard, as the vehicle sees its
   progress, diverts it home or asks for a faster path.
4. :meth:`~LegFlight.fall_back`: no safe path: hold station, or step away
   from the danger, look all round and re-plan.
5. :meth:`~LegFlight.guard_the_way_on`: no safe way on that still gets home
   in time: divert home.
6. :meth:`~LegFlight.judge` and :meth:`~LegFlight.to_record`: the flown
   track judged in the truth and the leg's Table 2 row.

A **survey leg** (the survey edge of a pattern, :mod:`mission.survey_tasks`)
flies the pattern instead of a LOP-P path: the pattern is its path from the
start, judged by the same verdict, and a world update keeps it while the rest
of it is valid (a re-plan would trade the survey for a faster transit). When
the rest becomes unsafe, the rules of any leg apply: its safe part is flown,
then LOP-P re-plans to the pattern's exit (the rest of the survey is given
up), or the vehicle falls back. Its progress is the distance flown along the
pattern, not the nearest sample: a pattern's turns cross and overlap.

The loop that strings the steps together is :meth:`mission.synchron._Mission.fly_leg`.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from mission.guard import LegInProgress, RestOfRoute
from mission.records import (
    MAX_SURVEY_POINTS,
    MAX_TRACK_POINTS,
    LegRecord,
    flown_cost_s,
    search_summary,
    thin_track,
)
from mission.world import Flight, merge_judgements, timed_clearances
from models import linalg
from models.polyline import approach, remainder, rest_along
from models.survey_turns import ARC_STEP_RAD, arc_points, turn_radius
from planners.base import PathProblem
from planners.path.evaluation import path_result
from planners.path.verdict import _NO_HEADING_M, track_corners

__all__ = ["LegFlight", "LegProgress", "arrival", "choose_fallback", "escape_track", "safe_prefix"]


class LegProgress:
    """How far along a path the vehicle is, as it knows it (position and
    clock): the planned time of the stretch flown and of the rest, from the
    path's planned duration shared out by length. With ``endurance`` (the
    battery, :mod:`mission.guard`) these amounts are in its unit: on an
    energy battery the path's planned energy, and what it drew since ``t0``."""

    def __init__(self, path, t0: float, endurance=None):
        S = np.asarray(path.samples, float)
        self.samples = S
        self.cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(S, axis=0), axis=1))]
        planned = float(path.travel_time_s) if endurance is None else endurance.amount(path)
        self.duration = planned if np.isfinite(planned) else 0.0
        self.t0 = t0
        self.endurance = endurance
        self.used0 = t0 if endurance is None else endurance.used(t0)

    def at(self, position, t: float, along_m: float | None = None) -> LegInProgress:
        """The leg in progress at ``position`` and time t: the planned rest s,
        the elapsed s and the planned time of the stretch flown s. ``along_m``:
        the distance flown along the path (m), where the nearest sample cannot
        tell (a path over itself)."""
        total = self.cum[-1]
        pos = np.asarray(position, float)
        elapsed = (t if self.endurance is None else self.endurance.used(t)) - self.used0
        if total <= 0 or self.duration <= 0:
            return LegInProgress(0.0, elapsed, 0.0, self.samples, total, pos)
        if along_m is None:
            k = int(np.argmin(np.linalg.norm(self.samples - pos, axis=1)))
            f = self.cum[k] / total
        else:
            f = min(max(along_m / total, 0.0), 1.0)
        return LegInProgress((1.0 - f) * self.duration, elapsed, f * self.duration, self.samples, f * total, pos)


def escape_track(position, heading, direction: float, length_m: float, radius_m: float, piece_m: float,
                 bounds) -> np.ndarray:
    """A step away from ``position`` (3,) m along ``direction`` (rad), as a
    vehicle with the horizontal ``heading`` (2,) (None: at rest, any heading)
    flies it: an arc of ``radius_m`` m turning the shorter way onto the
    direction (sampled as :func:`models.survey_turns.arc_points`), then
    straight in pieces of at most ``piece_m`` m, ``length_m`` m in all, the
    straight part shortened to stay within the area ``bounds``. Points (k, 3)
    m at the position's depth. A turn begins after one arc step
    (``radius_m * ARC_STEP_RAD``) flown on along the heading: the vehicle may
    be just past a corner of the path it was on (the truth judges the turn
    onto the step as a corner after the run flown, :func:`planners.path.verdict.start_turn`),
    and that corner's arc ends within half the run after it."""
    p = np.asarray(position, float)
    xy = p[None, :2]
    if heading is not None and radius_m > 0:
        h = math.atan2(heading[1], heading[0])
        turn = (direction - h + math.pi) % (2.0 * math.pi) - math.pi
        side = 1.0 if turn >= 0 else -1.0  # +1: a left turn, the centre on the left
        ahead = min(radius_m * ARC_STEP_RAD, length_m) if abs(turn) > 0 else 0.0  # straight on, then the arc
        start = p[:2] + ahead * np.array([math.cos(h), math.sin(h)])
        centre = start + side * radius_m * np.array([-math.sin(h), math.cos(h)])
        a0 = h - side * 0.5 * math.pi
        turn = math.copysign(min(abs(turn), max(length_m - ahead, 0.0) / radius_m), turn)  # a step too short
        xy = np.vstack([p[None, :2], arc_points(centre, radius_m, a0, a0 + turn)]) if ahead > 0 else \
            arc_points(centre, radius_m, a0, a0 + turn)
    (x0, x1), (y0, y1), _ = bounds
    xy = np.column_stack([np.clip(xy[:, 0], x0, x1), np.clip(xy[:, 1], y0, y1)])
    u = np.array([math.cos(direction), math.sin(direction)])
    rest = length_m - float(np.hypot(*np.diff(xy, axis=0).T).sum())
    for k in range(2):  # where the straight run leaves the area
        if abs(u[k]) > 1e-12:
            rest = min(rest, ((bounds[k][1] if u[k] > 0 else bounds[k][0]) - xy[-1, k]) / u[k])
    n = max(int(math.ceil(max(rest, 0.0) / piece_m)), 1)
    straight = xy[-1] + np.linspace(0.0, max(rest, 0.0), n + 1)[1:, None] * u
    return np.column_stack([np.vstack([xy, straight]), np.full(len(xy) + n, p[2])])


def choose_fallback(belief, position, now: float, duration_s: float, speed: float, bounds, k_sigma: float,
                    clearance_m: float, directions: int = 8, heading=None, turn_radius_m: float = 0.0):
    """The safe fallback when no path is valid, chosen in the ``belief``: hold
    station at ``position`` (m) for ``duration_s``, or, when holding is not
    safe (a drifting obstacle, a current faster than ``speed`` m/s, a position
    inside a margin), step away along the safest of ``directions`` directions
    within the area ``bounds`` (flown from the vehicle's ``heading``, (2,) or
    None at rest, on a turn of ``turn_radius_m`` m: :func:`escape_track`).
    Safety is the clearance to the obstacles inflated by ``k_sigma`` sigma
    and to land less ``clearance_m``. Returns (action, samples (k, 3) m of
    the step, or None for a hold)."""
    pos = np.asarray(position, float)
    H = duration_s

    def score(S, T):
        """(the smallest clearance over the move, the clearance where it ends) m."""
        obs, land = timed_clearances(S, T, belief.obstacles, belief.terrain, k_sigma)
        per_piece = np.minimum(obs, land - clearance_m)
        return float(per_piece.min()), float(per_piece[-1])

    def better(a, b) -> bool:
        # the smallest clearance decides; where it ties (the vehicle is already inside a margin, so the
        # start binds every move), the move that ends farther out
        return a[0] > b[0] + 1e-6 or (abs(a[0] - b[0]) <= 1e-6 and a[1] > b[1] + 1e-6)

    n = max(int(np.ceil(H / 10.0)), 1)
    T = now + np.linspace(0.0, H, n + 1)
    c = np.asarray(belief.current.velocity(pos[None], now), float).reshape(-1)
    stay = np.repeat(pos[None], n + 1, axis=0)
    cannot_hold = np.inf if linalg.norm(c[:2]) > speed else 0.0
    hold = score(stay, T)
    best = ((hold[0] - cannot_hold, hold[1] - cannot_hold), "hold", None)
    if best[0][0] < clearance_m:
        for k in range(directions):
            ang = 2.0 * np.pi * k / directions
            S = escape_track(pos, heading, ang, speed * H, turn_radius_m, speed * H / n, bounds)
            along = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(S, axis=0), axis=1))]
            sc = score(S, now + along / speed)
            if better(sc, best[0]):
                best = (sc, f"step away {int(round(np.degrees(ang))) % 360} deg", S)
    return best[1], best[2]


def safe_prefix(problem: PathProblem, path, step_m: float, stop_steps: int):
    """The part of an invalid path the vehicle may still fly: the longest
    prefix that is valid in the belief (found by bisection over its samples),
    less a stopping distance of ``stop_steps`` sonar sweeps of travel
    (``step_m`` m each) before the danger; None when that is shorter than one
    sweep's travel (the danger is at hand: fall back). A danger far ahead (say
    an unseen obstacle whose believed uncertainty has grown over the goal) is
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
    k = int(np.searchsorted(cum, cum[-1] - stop_steps * step_m, side="right")) - 1
    if k < 1 or cum[k] < step_m:
        return None
    return path_result(replace(problem, goal=S[k].copy()), S[:k + 1])


def _joined(flights: list[Flight]) -> tuple[np.ndarray, np.ndarray]:
    """One track (m, 3) and its times (m,) from consecutive flights."""
    track = np.vstack([flights[0].samples] + [p.samples[1:] for p in flights[1:]])
    times = np.concatenate([flights[0].arrival_s] + [p.arrival_s[1:] for p in flights[1:]])
    return track, times


def _joined_speeds(flights: list[Flight], cruise: float) -> np.ndarray | None:
    """The through-water speed of each piece of :func:`_joined`'s track (m/s):
    each flight's own (``cruise`` for one flown without speeds); None when no
    flight carries speeds (all at the cruise speed)."""
    if all(f.speeds is None for f in flights):
        return None
    return np.concatenate([np.full(len(f.samples) - 1, float(cruise)) if f.speeds is None else
                           np.asarray(f.speeds, float) for f in flights])


def arrival(track: np.ndarray, times: np.ndarray):
    """How the vehicle arrives at the end of the ``track`` (m, 3) m it flew
    at ``times`` (m,) s, as the next leg begins with it (a vehicle at speed
    cannot turn on a point): (its ground velocity (3,) m/s on the last piece
    with horizontal length, the straight run (m) it flew on that heading,
    back to the track's last corner or its start). None where the track has
    no horizontal length (the vehicle is at rest: any heading)."""
    yaw, horiz, _, corner = track_corners(np.asarray(track, float)[None])
    horiz, corner = horiz[0], corner[0]
    moved = np.flatnonzero(horiz >= _NO_HEADING_M)
    if not len(moved):
        return None
    j = int(moved[-1])  # the last piece with a heading
    dt = float(times[j + 1] - times[j])
    if dt <= 0.0:
        return None
    v = (np.asarray(track[j + 1], float) - np.asarray(track[j], float)) / dt
    turns = np.flatnonzero(corner[:j])  # corners at vertices k + 1 <= j: the run ends at the last one
    k0 = int(turns[-1]) + 1 if len(turns) else 0
    return v, float(horiz[k0:j + 1].sum())


#: a leg's waypoint found within an obstacle's clearance this long (s of mission time, since first found so on
#: the leg) is given up (:meth:`LegFlight._gives_up_a_blocked_goal`): ten of the fallbacks' 60-s holds
GOAL_BLOCKED_S = 600.0


class LegFlight:
    """One leg being flown to waypoint ``goal_node`` by the running mission
    ``mission`` (:class:`mission.synchron._Mission`: the vehicle's position,
    clock and belief, the world, LOP-P and the battery guard). ``t_eps``: the
    leg's expected time T_eps (s; None: as LOP-P plans it); ``home``: a leg
    home after a route cut. A leg to the destination is never diverted (going
    home is what a diversion would do; a battery that cannot last is recorded
    as ``battery_out``). A leg along a survey edge flies its pattern (the
    module docstring)."""

    def __init__(self, mission, goal_node: int, t_eps: float | None, plan_idx: int, home: bool = False,
                 e_eps: float | None = None, onward: RestOfRoute | None = None, rejoin: bool = False):
        m = self.m = mission
        #: a leg from where the guard diverted the vehicle to the waypoint the route is planned again at
        self.rejoin = rejoin
        #: the rest of the route after this leg (None: not known), a way home the guard weighs mid-leg
        self.onward = onward
        self.goal_node = goal_node
        self.goal = m.net.positions[goal_node]
        self.start_node = m.node
        self.t_eps = t_eps
        #: on an energy battery: the leg's expected energy E_eps (Wh; None: as LOP-P plans it) and the
        #: energy drawn before it (Wh)
        self.e_eps = e_eps
        self.used0 = m.endurance.used(m.now)
        self.plan_idx = plan_idx
        self.home = home
        self.stay = home or goal_node == m.net.end  # the guard never diverts this leg
        self.start_t = m.now
        #: how each run is entered ((ground velocity, straight run) or None at rest): the truth judges its turn
        self.leads: list = [None]
        self.first = None  # the planner result of the leg's first plan
        self.path = None  # the path the vehicle follows
        self.under_way = False  # the vehicle flies the path (not held or stepped away since it was planned)
        self.started_at_rest = False  # the leg began at rest (the mission's start, or no room to turn)
        self.cpu = 0.0
        self.flown: list[Flight] = []  # every part flown, in order (the record's track)
        self.runs: list[list[Flight]] = [[]]  # contiguous parts of planned paths, judged together
        self.judgements: list[dict] = []  # the fallbacks' judgements in the truth
        self.replans = self.kept = self.events = 0
        self.fallbacks: list[dict] = []
        self.snaps: list[tuple] = []  # (t, believed current, path samples, kept_new) of every plan
        self.searches: list[dict] = []  # what planned each entry of snaps, and what stopped it
        self.planned_violation: list[float] = []
        #: "arrived" at the goal, "diverted" home by the battery guard, or "battery_out"
        self.outcome = "arrived"
        self.guard_t = -math.inf  # when the battery guard last asked for a faster path on this leg (s)
        #: the survey task (mission.survey_tasks.SurveyTask) whose pattern this leg flies, or None
        self.survey = None if home or rejoin or m.survey is None else m.survey.task(m.node, goal_node)
        #: the vehicle follows the pattern (False once a re-plan gave up the rest of it)
        self.surveying = self.survey is not None
        self._flown_m = 0.0  # the distance flown along the target since it was set (a survey leg's progress)
        #: (mission time s, LOP-P's planned time of the rest then s, the current map) when the leg's path was
        #: first planned in the map it is flown in: the stretch the guard's model is judged on (:meth:`stretch`)
        self._in_map: tuple | None = None
        #: when the vehicle first found the goal within an obstacle's clearance on this leg (s), and whether it
        #: then gave the goal up (:meth:`_gives_up_a_blocked_goal`)
        self._blocked_since: float | None = None
        self.blocked_goal = False

    # ------------------------------------------------------------------ the steps
    def plan(self, route=None) -> None:
        """At the leg's start: a sonar sweep towards the goal, then the first
        path (the guard's price of this leg when it is the same problem;
        diverted mid-leg, a re-plan from the path the vehicle is on; else
        LOP-P warm-started from ``route``, TOM-P's polyline for the edge).
        The vehicle is under way (``m.moving``): at a waypoint with the
        heading and straight run it arrived with (:func:`arrival`), so the
        path turns from that heading and the truth judges the turn; at rest
        (any heading) at the mission's start, after a hold, and where no
        valid path leaves along the heading (:meth:`mission.lopp.LOPP.plan_turning`:
        the vehicle stops and turns where it is; the record's
        ``started_at_rest``)."""
        m = self.m
        diverted = math.dist(m.pos, m.net.positions[m.node]) >= 1.0  # a leg home from mid-leg
        self.leads[0] = m.moving
        m.world.start_leg()
        m.sweep((self.goal - m.pos)[:2])
        if self.surveying:
            route = self.survey.path(self.start_node, self.goal_node)
        problem = m.path_problem(self.goal, route)
        res, path = m.priced_first_plan(self.goal_node), None
        if self.surveying:  # the pattern is the path, judged by the same verdict
            res = self._pattern_result(problem, route)
        elif res is None and diverted and m.moving is not None and m.flying is not None:
            # diverted mid-leg: re-planned from the path the vehicle is on, as any re-plan on the move
            again = m.lopp.replan(problem, m.flying, m.next_seed())
            path, res = again.path, again.planned
        elif res is None:
            res = m.lopp.plan_turning(problem, m.next_seed(), route)
        if (res.info or {}).get("at_rest"):  # no room to turn along the heading: it stops and turns there
            m.moving = self.leads[0] = None
        self.started_at_rest = self.leads[0] is None
        self.first, self.cpu = res, res.cpu_s
        if path is None or path.samples is None:
            path = res if res.samples is not None else path_result(problem, np.array([m.pos, self.goal]))
        self.path = path
        if self.t_eps is None:  # a leg home from mid-leg: expected as LOP-P planned it
            self.t_eps = float(path.travel_time_s)
        if self.e_eps is None and m.endurance.unit == "Wh":
            self.e_eps = m.endurance.amount(path)
        self.start_t = m.now
        self._note(res, True)

    def _pattern_result(self, problem: PathProblem, pattern):
        """A survey leg's pattern as its path, judged by the verdict from the
        heading the vehicle arrived with; where the turn onto it does not fit
        but the pattern is valid from rest, from rest (as
        :meth:`mission.lopp.LOPP.plan_turning`)."""
        res = path_result(problem, pattern)
        if not res.valid and problem.start_velocity is not None:
            alt = path_result(replace(problem, start_velocity=None, start_run_m=math.inf), pattern)
            if alt.valid:
                res, res.info = alt, {**(alt.info or {}), "at_rest": True}
        res.planner = "survey pattern"
        return res

    def target(self):
        """What to fly next: the path; when it is invalid, its safe part
        (:func:`safe_prefix`); None when neither is valid and the goal is not
        reached (the vehicle must fall back)."""
        m = self.m
        left = self.path.length_m if self.surveying else math.dist(self.goal, m.pos)  # a pattern may loop
        if self.path.valid or left < 1.0:
            return self.path
        target = safe_prefix(self._problem(), self.path, m.vehicle.top_speed * m.world.sonar.sweep_period_s,
                             m.cfg.stop_sweeps) or self.path
        return target if target.valid else None

    def fly_until_event(self, target) -> None:
        """Fly ``target`` (the path or its safe part) from where the vehicle
        is, stretch by stretch between the world updates and the sonar
        sweeps, until the goal, the end of the safe part or an event that
        re-plans the path (:meth:`_react`), or until the leg ends (battery
        out, diverted)."""
        m = self.m
        self.under_way = True
        run = m.world.follow(target.samples, m.now, target.speeds)
        progress = LegProgress(self.path, m.now, m.endurance)
        along = self._flown_m = 0.0  # m flown along the path followed at the start, and along the target
        while True:
            t_up = m.next_update()
            t_sweep = m.now + m.world.sonar.sweep_period_s
            piece = run.advance(min(t_up, t_sweep, m.endurance.runs_out_at(m.now)))
            m.endurance.spend(piece)
            self.runs[-1].append(piece)
            self.flown.append(piece)
            m.now, m.pos = run.t, run.position
            if run.finished and target is self.path:
                m.pos = self.goal.copy()
                m.moving = arrival(*_joined(self.runs[-1]))  # the next leg begins on the move
                return
            step = float(np.linalg.norm(np.diff(piece.samples, axis=0), axis=1).sum())
            along, self._flown_m = along + step, self._flown_m + step
            m.moving = self._approach(target)
            if run.finished:  # at the end of the safe part of an invalid path: look again, re-plan
                m.sweep(run.heading())
                trigger = "prefix"
            else:
                leg = progress.at(m.pos, m.now, along if self.surveying else None)
                trigger = self._look(run, target, leg, update=t_up <= t_sweep)
                if trigger is None:
                    if self.outcome != "arrived":
                        return
                    continue
            target = self._react(trigger, target)
            if target is None:
                return
            self._flown_m = 0.0  # flying on along the same samples: the new target starts where the vehicle is

    def fall_back(self) -> None:
        """The vehicle cannot be kept safe on any path (never drive on
        hoping): hold or step away (:func:`choose_fallback`) for ``hold_s``,
        then look all round and re-plan from where it is.

        A hold stops the vehicle where it is (station keeping): the path
        after it begins at rest and turns where it is. A step away is flown
        at speed from the heading the vehicle had (the truth judges the turn
        onto it) and the path after it turns from the step's heading."""
        m = self.m
        H = max(min(m.cfg.hold_s, m.endurance.runs_out_at(m.now) - m.now), 1.0)
        heading, radius = None, 0.0
        if m.moving is not None and np.hypot(*m.moving[0][:2]) > 0:
            drift = float(np.hypot(*np.asarray(m.belief.current.velocity(m.pos[None], m.now), float).ravel()[:2]))
            margin = self._problem().corner_margin_m_s  # judged at the ground speed plus it, as any corner
            heading, radius = m.moving[0][:2], turn_radius(m.vehicle.speed + margin, m.vehicle.max_yaw_rate, drift)
        action, step = choose_fallback(m.belief, m.pos, m.now, H, m.vehicle.speed, m.bounds, m.lopp.k_sigma,
                                       m.lopp.clearance_m, m.cfg.escape_directions, heading, radius)
        if step is None:  # held: at rest, it turns where it is
            flight = m.world.hold(m.pos, m.now, H)
            self.judgements.append(m.world.judge_hold(flight))
            m.moving = None
        else:
            flight = m.world.follow(step, m.now).advance(math.inf)
            self.judgements.append(m.world.judge(flight, approach=m.moving))
            m.moving = arrival(flight.samples, flight.arrival_s)
        m.endurance.spend(flight)
        self.fallbacks.append({"t_s": m.now, "duration_s": flight.duration_s, "action": action,
                               "position": m.pos.tolist()})
        self.flown.append(flight)
        self.runs.append([])
        self.leads.append(m.moving)
        m.now = float(flight.arrival_s[-1])
        m.pos = flight.samples[-1].copy()
        self.under_way = False  # the new path begins where the vehicle is
        if m.endurance.spent(m.now):
            self.outcome = "battery_out"
            return
        m.belief = m.observe()  # held or stepped away: the vehicle looks all round
        self._replan(self._problem(), "fallback", on_the_way=False)

    def guard_the_way_on(self) -> None:
        """No safe way on to the waypoint (the path is invalid) and the way on
        no longer gets home in time: divert now (stress-97 held 17 times,
        1000 s, off a blocked waypoint and then could not get home). An
        invalid path's time promises nothing, long or short (stress-70013: a
        4342-m invalid path of 1439 s cut the route with 3622 s left): before
        the vehicle is turned, LOP-P is asked once more for a path from where
        it is (:meth:`_valid_path_fits`)."""
        if self._gives_up_a_blocked_goal():
            return
        if self.stay or self.path.valid:
            return
        path = self.path
        if self._fits_renewed(LegInProgress(self.m.endurance.amount(path), path=path.samples, position=self.m.pos)):
            return
        if not self._valid_path_fits():
            self.outcome = "diverted"

    def _gives_up_a_blocked_goal(self) -> bool:
        """The leg's waypoint has lain within the clearance of an obstacle (as
        the belief has it: radius + k_sigma sigma + the clearance) for
        :data:`GOAL_BLOCKED_S` since the vehicle first found it so on this
        leg: no path can end there, and the vehicle gives it up (diverted,
        ``blocked_goal``: the route is planned again without it,
        :meth:`mission.synchron._Mission.after_divert`). Never on a leg the
        guard does not divert (home, the destination). stress-80002: a
        static obstacle's believed clearance covered waypoint 12 by 1-31 m
        (the truth's surface 16 m from it) and the vehicle held, circled and
        re-planned 52-130 m from it for 4800 s; weight 21 against 70."""
        m = self.m
        if self.stay or not m.within_obstacle_clearance(self.goal):
            return False
        if self._blocked_since is None:
            self._blocked_since = m.now
        if m.now - self._blocked_since < GOAL_BLOCKED_S:
            return False
        self.outcome, self.blocked_goal = "diverted", True
        return True

    def _valid_path_fits(self) -> bool:
        """LOP-P asked at once for a path from where the vehicle is (the guard's
        re-plan); True when it is valid and the rest of the leg along it, then
        a way home, fits what remains (the vehicle flies on along it)."""
        self.guard_t = self.m.now
        self._replan(self._problem(), "guard")
        return bool(self.path.valid) and self.fits_as_planned()

    def at_goal(self) -> bool:
        return bool(math.dist(self.goal, self.m.pos) < 1e-6)

    # ------------------------------------------------------------------ where the vehicle is on its path
    def _problem(self) -> PathProblem:
        """The leg's problem from where the vehicle is; while it surveys, the
        search box holds the rest of the pattern."""
        return self.m.path_problem(self.goal, self.path.samples if self.surveying else None)

    def _rest(self, samples) -> np.ndarray:
        """The rest of ``samples`` (the target or the path followed, which
        start where the vehicle was when it was set) from where the vehicle
        is: the nearest point of a LOP-P path (:func:`remainder`), the distance
        flown along a pattern (:func:`rest_along`)."""
        if self.surveying:
            return rest_along(samples, self._flown_m, self.m.pos)
        return remainder(samples, self.m.pos)

    def _approach(self, target):
        """How the vehicle is under way on ``target`` (:func:`approach`): on a
        pattern, on the piece the distance flown along it reaches."""
        S, T = target.samples, target.sample_times
        if self.surveying:
            cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(S, axis=0), axis=1))]
            i = min(max(int(np.searchsorted(cum, self._flown_m, side="left")) - 1, 0), len(S) - 2)
            S, T = S[i:i + 2], T[i:i + 2]
        return approach(S, T, self.m.pos)[:2]

    # ------------------------------------------------------------------ reactions
    def _fits(self, leg: LegInProgress) -> bool:
        """The battery guard mid-leg: the rest of this leg as planned, then a
        way home from its goal (the fastest, or the rest of the route as
        planned: :meth:`mission.guard.BatteryGuard.check_any`), fits what remains."""
        m = self.m
        ways = m.ways_home(self.goal_node, self.onward, leg, m.now + self._rest_time_s(leg))
        return m.guard.check_any(leg, ways, m.now).fits

    def _rest_time_s(self, leg: LegInProgress) -> float:
        """The planned time (s) of the rest of the leg in progress ``leg``
        (on an energy battery, its share of the path's planned energy times
        the path's planned time)."""
        if self.m.unit == "s":
            return float(leg.rest_s)
        planned = self.m.endurance.amount(self.path)
        t = float(self.path.travel_time_s)
        return t * float(leg.rest_s) / planned if planned > 0 and math.isfinite(t) else 0.0

    def _fits_renewed(self, leg: LegInProgress) -> bool:
        """:meth:`_fits`; where it does not and TOM-P's estimates are of an
        earlier map, again with them renewed in this one
        (:meth:`mission.synchron._Mission.renew_estimates`), before the
        vehicle is turned on them. A way home estimated in the old map is
        carried into the new one by the ratio of its polyline's times, which
        a polyline through water the new map slows to a crawl blows up while
        TOM-P's estimate in the new map goes round it (stress-76010: a way
        home of 3122 s in the old map, whose 4.9-km polyline takes 7360 s in
        the new one, gave P_home 0.85 with 9590 s left; LOP-P planned the
        way home in 2206 s)."""
        if self._fits(leg):
            return True
        return not self.stay and self.m.renew_estimates() and self._fits(leg)

    def _look(self, run, target, leg: LegInProgress, update: bool) -> str | None:
        """Between two stretches: the battery (spent: ``battery_out``; the
        guard, as the vehicle sees its progress ``leg``: divert), then a world
        update (``update``: a new current map) or a sonar sweep. Returns the
        re-plan trigger ("update", "event": the rest of ``target`` is unsafe in
        what the sonar saw, "guard": a leg home that no longer fits looks for
        a faster path, "faster": the guard found the leg short and LOP-P a
        faster path that fits, :meth:`_faster_path_fits`) or None."""
        m = self.m
        if m.endurance.spent(m.now):
            self.outcome = "battery_out"
            return None
        short = not self._fits_renewed(leg)
        faster = False  # a faster path that fits was found just now (fly it)
        if short and not self.stay:
            faster = self._faster_path_fits()
            if not faster:
                self.outcome = "diverted"  # the battery guard, as the vehicle sees its progress on the leg
                return None
            short = False
        trigger = None
        if update:  # a world update: new current map and a sweep (Fig. 3)
            m.belief = m.observe(run.heading())
            trigger = "update"
        else:
            m.sweep(run.heading())
            # anything in view (newly seen, outside its belief, or closing in): is the rest safe?
            if m.world.last_seen.any():
                ahead = replace(self._problem(), goal=target.samples[-1].copy())
                if not path_result(ahead, self._rest(target.samples)).valid:
                    trigger = "event"
        if trigger is None and short and m.now - self.guard_t >= m.cfg.guard_replan_s:
            self.guard_t = m.now
            trigger = "guard"
        return "faster" if trigger is None and faster else trigger

    def _faster_path_fits(self) -> bool:
        """Before the guard turns the vehicle: LOP-P asked at once for a
        faster path from where the vehicle is (at most once every
        ``guard_replan_s``; not on a survey pattern, whose re-plan would give
        up the survey). True when it found one on which the rest of the leg,
        then a way home, fits (the vehicle flies on along it)."""
        m = self.m
        if self.surveying or m.now - self.guard_t < m.cfg.guard_replan_s:
            return False
        self.guard_t = m.now
        kept = self.kept
        self._replan(self._problem(), "guard")
        return self.kept > kept and self.fits_as_planned()

    def fits_as_planned(self) -> bool:
        """The battery guard on the path as planned from where the vehicle is:
        all of its rest, then a way home, fits (:meth:`_fits`)."""
        m = self.m
        return self._fits(LegProgress(self.path, m.now, m.endurance).at(m.pos, m.now))

    def _react(self, trigger: str, target):
        """Re-plan from where the vehicle is (Fig. 3) on ``trigger``; returns
        the target to fly on along the same samples (nearly at the goal at a
        world update, the rest of the path still valid: finish it), or None
        once re-planned."""
        if trigger == "faster":  # the guard's re-plan found a faster path just now: fly it
            return None
        m = self.m
        problem = self._problem()
        if target is not self.path or self.surveying:  # the rest of the whole path, not of its safe part
            self.path = path_result(problem, self._rest(self.path.samples))
        if self.surveying:
            if trigger == "update" and self.path.valid:  # the pattern is the task: flown on while it is safe
                self._planned_in_map()
                return self.path
        elif math.dist(self.goal, m.pos) < m.cfg.finish_radius_m and trigger == "update":
            self.path = path_result(problem, remainder(self.path.samples, m.pos))  # nearly there: finish it
            if self.path.valid:
                self._planned_in_map()
                return self.path
        self._replan(problem, trigger)
        return None

    def _replan(self, problem: PathProblem, trigger: str, on_the_way: bool = True) -> None:
        """LOP-P re-plans ``problem`` warm-started from the path followed and
        keeps the new path only if it is valid and better; ``on_the_way``:
        the vehicle flies on along the path followed while LOP-P plans (not
        after a fallback: the new path begins where it is)."""
        m = self.m
        again = m.lopp.replan(problem, self.path, m.next_seed(), on_the_way)
        self.path = again.path
        self.surveying = self.surveying and not again.kept_new  # a new path gives up the rest of the pattern
        self.cpu += again.planned.cpu_s
        self.replans += 1
        self.events += trigger == "event"
        self.kept += int(again.kept_new)
        self._note(again.planned, again.kept_new)

    def _planned_in_map(self) -> None:
        """The path followed was just planned (or judged again) in the current
        map: the first time in this map, the stretch the model is judged on
        starts here (:meth:`stretch`)."""
        m = self.m
        if self._in_map is None or self._in_map[2] is not m.belief.current:
            self._in_map = (m.now, float(self.path.travel_time_s), m.belief.current)

    def stretch(self) -> tuple[float, float] | None:
        """(flown, planned) of the stretch of the leg flown since its path was
        first planned in the map it ended in: the time flown since then and
        LOP-P's planned time of the rest of the path then (s; None before the
        first plan, and on an energy battery, whose guard keeps the learned
        reserve). What the model predicted with all it knew, against what the
        leg took: a leg that overran its T_eps because the map was wrong and
        a world update then corrected it says nothing of the new map, and a
        leg whose first path went round an obstacle was planned that long."""
        if self._in_map is None or self.m.endurance.unit != "s":
            return None
        return float(self.m.now - self._in_map[0]), float(self._in_map[1])

    def _note(self, planned, kept_new: bool) -> None:
        """A plan of the leg, for the record: the path followed after it and the planner result."""
        self._planned_in_map()
        self.snaps.append((self.m.now, self.m.belief.current, self.path.samples, kept_new))
        self.searches.append(search_summary(planned))
        self.planned_violation.append(float(self.path.violation))

    # ------------------------------------------------------------------ the record
    def judge(self) -> dict:
        """The leg's safety in the truth: each run of planned paths judged as
        one track, the turn it is entered with included (:attr:`leads`: the
        first as the leg began, the others as the fallback before them left
        the vehicle), with the fallbacks."""
        world = self.m.world
        for i, run in enumerate(self.runs):
            if run:
                track, times = _joined(run)
                if len(track) >= 2:
                    flight = Flight(track, times, all(p.feasible for p in run), run[-1].ahead,
                                    _joined_speeds(run, self.m.vehicle.speed))  # judged as it was flown
                    self.judgements.append(world.judge(flight, approach=self.leads[i]))
        if self.judgements:
            return merge_judgements(self.judgements)
        m = self.m
        return world.judge(Flight(m.pos[None].repeat(2, 0), np.array([m.now, m.now]), True))

    def flown_track(self) -> tuple[np.ndarray, np.ndarray]:
        """Everything the leg flew as one track (m, 3) m and its times (m,) s."""
        m = self.m
        return _joined(self.flown) if self.flown else (m.pos[None], np.array([m.now]))

    def _energy_fields(self, remaining: float) -> dict:
        """On an energy battery: the leg's E_path, E_eps, the energy left (Wh)
        and its mean through-water speed (m/s); where the speed is a decision
        on a time budget, the mean speed alone; {} otherwise."""
        m = self.m
        if m.endurance.unit != "Wh" and not m.vehicle.decides_speed:
            return {}
        flown = [f for f in self.flown if len(f.samples) > 1]
        mean_v = None
        if flown:  # the time-weighted mean of the through-water speeds flown (holds: the station-keeping speed)
            v = np.concatenate([np.full(len(f.samples) - 1, m.vehicle.speed) if f.speeds is None else f.speeds
                                for f in flown])
            w = np.concatenate([np.diff(f.arrival_s) for f in flown])
            mean_v = float(np.average(v, weights=w)) if w.sum() > 0 else None
        if m.endurance.unit != "Wh":
            return {"mean_speed_m_s": mean_v}
        return {"remaining_s": None, "e_path_wh": float(m.endurance.used(m.now) - self.used0),
                "e_eps_wh": None if self.e_eps is None else float(self.e_eps), "energy_left_wh": float(remaining),
                "mean_speed_m_s": mean_v}

    def to_record(self, safety: dict, remaining: float) -> LegRecord:
        """The leg's Table 2 row, with its safety in the truth (:meth:`judge`)
        and what remains (s, or Wh on an energy battery) at its end."""
        m = self.m
        track, times = self.flown_track()
        t_path = float(m.now - self.start_t)
        thin, thin_times = thin_track(track, times, MAX_TRACK_POINTS if self.survey is None else MAX_SURVEY_POINTS,
                                      keep_shape=self.survey is not None)
        row = LegRecord(
            plan=self.plan_idx, edge=[self.start_node + 1, self.goal_node + 1],
            violation=safety.get("violation", 0.0),
            violations={k: v for k, v in safety.items() if k not in ("violation",)},
            collisions=int(safety.get("land_hits", 0) + safety.get("obstacle_hits", 0)),
            path_cost=flown_cost_s(t_path, safety.get("violation", 0.0)), cpu_s=float(self.cpu), t_path_s=t_path,
            t_eps_s=float(self.t_eps), remaining_s=float(remaining), replan=False, path_replans=self.replans,
            path_replans_kept=self.kept, status=self.first.status.value, abort=self.home, rejoin=self.rejoin,
            event_replans=self.events, fallbacks=self.fallbacks, outcome=self.outcome,
            started_at_rest=self.started_at_rest,
            planned_violation=self.planned_violation,
            distance_m=float(np.linalg.norm(np.diff(track, axis=0), axis=1).sum()),
            path=thin.tolist(), times=thin_times.tolist(),
            plans=[{"t_s": t, "kept_new": k, **srch, "path": thin_track(p, np.zeros(len(p)), 80)[0].tolist()}
                   for (t, _, p, k), srch in zip(self.snaps, self.searches)])
        for key, value in self._energy_fields(remaining).items():
            setattr(row, key, value)
        return row
