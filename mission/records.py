"""The mission's record: one :class:`LegRecord` per leg (a row of the
paper's Table 2) inside one :class:`MissionRecord`, written as JSON by
``to_dict()``. What each Table 2 column means is in
:data:`mission.report.TABLE2_COLUMNS`; :func:`flown_cost_s` is the ``path C``
of a leg."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from planners.path.verdict import DEFAULT_PENALTY_S_PER_M

__all__ = ["LegRecord", "MissionRecord", "search_summary", "thin_track", "flown_cost_s", "MAX_TRACK_POINTS",
           "MAX_SURVEY_POINTS"]

#: a leg's flown track is recorded with at most this many points
MAX_TRACK_POINTS = 300
#: ... a survey leg's (its points on straight runs dropped first), so that its lines and turns stay as flown
MAX_SURVEY_POINTS = 5000


@dataclass
class LegRecord:
    """One LOP-P leg (a Table 2 row). ``edge`` uses 1-based waypoint numbers."""

    plan: int
    edge: list
    #: the flown track's violation judged in the truth (the sum of its eq. 15 terms over the leg's parts)
    violation: float
    violations: dict
    collisions: int
    #: the flown track's eq. 15 cost in the truth (:func:`flown_cost_s` of t_path_s and violation), s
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
    #: a leg from where the battery guard diverted the vehicle mid-leg to the waypoint the route is planned
    #: again at (:meth:`mission.synchron._Mission.rejoin`); its edge is (the waypoint left, that waypoint) and it
    #: collects no task (it does not fly the edge)
    rejoin: bool = False
    #: path re-plans triggered by the sonar (an obstacle newly seen or outside its belief)
    event_replans: int = 0
    #: safe fallbacks taken (no valid path): [{t_s, duration_s, action, position}]
    fallbacks: list = field(default_factory=list)
    #: "arrived" at the leg's goal, "diverted" home by the battery guard, or "battery_out"
    outcome: str = "arrived"
    #: the leg began with the vehicle at rest (any heading: the mission's start, after a hold, or where no
    #: valid path left along the heading it arrived with, so it stopped and turned there); else its path
    #: turns from the heading the vehicle arrived with, within its turn-rate limit
    started_at_rest: bool = False
    #: the violation LOP-P believed the path it followed had, after each world update
    planned_violation: list = field(default_factory=list)
    distance_m: float = 0.0
    path: list = field(default_factory=list, repr=False)
    times: list = field(default_factory=list, repr=False)
    #: every LOP-P plan of the leg: t_s, kept_new (the vehicle followed the new path), the planner
    #: result that came out (planner spec, stopped_by, status, valid, cpu_s) and the path followed (thinned)
    plans: list = field(default_factory=list, repr=False)
    #: a survey leg (it flew a pattern): area, pattern (1-based), reversed, weight (the pattern's),
    #: flown_share (of its survey lines), weight_collected; None for a transit leg (left out of the JSON)
    survey: dict | None = None
    #: the battery guard's P_home of the rest of the route at the leg's end (None: not asked, or a guard
    #: that states none)
    p_home: float | None = None
    #: on a battery in Wh (issue 28; left out of the JSON on a time budget): the energy the leg drew in the
    #: truth, its expected energy E_eps, the energy left after it (Wh), and the mean through-water speed
    #: flown (m/s; also where the speed is a decision on a time budget); ``remaining_s`` is then None (no
    #: time budget)
    e_path_wh: float | None = None
    e_eps_wh: float | None = None
    energy_left_wh: float | None = None
    mean_speed_m_s: float | None = None
    #: why TOM-P re-planned the route at the leg's end (``replan``): "overrun" (T_path beyond the
    #: re-plan tolerance of T_eps), "rest does not fit" (the rest of the route no longer fits what
    #: remains with the guard's reserve); "" without a re-plan
    replan_reason: str = ""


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
    #: the battery guard (kind "risk" or "reserve", risk eps, members K, recovery waypoints 1-based) and the
    #: belief's error model it prices risk with (models.uncertainty.Uncertainty.describe())
    guard: dict = field(default_factory=dict)
    #: the re-plan rule's tolerances: {"overrun_tolerance": share of T_eps, "overrun_tolerance_s": s}
    replan_rule: dict = field(default_factory=dict)
    route_plans: list = field(default_factory=list)
    legs: list = field(default_factory=list)
    #: the vehicle reached the destination
    arrived: bool = False
    #: after a route cut, the recovery waypoint (1-based, scenario mission.recovery) the vehicle went to instead
    recovered_at: int | None = None
    #: tasks were dropped and the vehicle sent home (route_cut_reason says why)
    route_cut: bool = False
    route_cut_reason: str | None = None
    #: the battery ran out before the destination
    battery_out: bool = False
    #: why the mission failed (not arrived, or a collision in the truth); None on success
    failure: str | None = None
    remaining_time_s: float = 0.0
    #: W_M's rule: a task edge flown the first time adds its weight, any other edge flown the first time 1
    weight_collected: float = 0.0
    n_tasks_done: int = 0
    #: how weight_collected is made (with survey_weight): the task edges flown the first time (their weight,
    #: their count), the other edges flown the first time that weigh (1 each by W_M's rule: weight, count),
    #: and those that weigh 0 (hops between one survey area's pattern ends)
    weight_from_tasks: float = 0.0
    n_task_legs: int = 0
    weight_from_transits: float = 0.0
    n_transit_legs: int = 0
    n_free_legs: int = 0
    distance_m: float = 0.0
    flown_sequence: list = field(default_factory=list)
    #: pieces of the flown track that touched land or entered a true obstacle
    collisions: int = 0
    #: smallest true clearance (m) of the whole flown track to land / to any obstacle's true surface
    min_land_clearance_m: float | None = None
    min_obstacle_clearance_m: float | None = None
    #: the battery guard's reserve (share of the remaining time) when each route was planned
    reserves: list = field(default_factory=list)
    #: the guard's LOP-P prices of the route's last legs and of the legs it declined as first planned:
    #: {t_s, edge (1-based), estimate_s, priced_s, valid}
    prices: list = field(default_factory=list)
    #: the battery guard's diversions mid-leg and the waypoints weighed as places to plan the route again at
    #: instead of going home: {t_s, leg (1-based), to (the 1-based waypoint flown to; None: none was worth it,
    #: the vehicle went home), need (its LOP-P time s, or energy Wh), planned_weight, planned_tasks (TOM-P's
    #: route from there), candidates [{waypoint, need, fits, planned_weight}]}
    rejoins: list = field(default_factory=list)
    event_replans: int = 0
    fallbacks: int = 0
    cpu_route_s: float = 0.0
    cpu_path_s: float = 0.0
    #: CPU time of the battery guard's risk estimates (TOM-P's plans count their own in cpu_route_s)
    cpu_guard_s: float = 0.0
    wall_s: float = 0.0
    #: the survey areas (mission.survey_tasks): per area its water, coverage, notes, patterns (edge, weight,
    #: flown_share, weight_collected) and weight_collected; left out of the JSON without areas
    survey_areas: list = field(default_factory=list)
    #: the weight collected from survey areas (part of weight_collected)
    survey_weight: float = 0.0
    #: on a battery in Wh (issue 28): budget_wh, used_wh, remaining_wh, the mission's time mission_time_s and
    #: the objective; ``time_budget_s`` and ``remaining_time_s`` are then None; left out of the JSON on a time
    #: budget
    energy: dict | None = None
    #: a departure window: window_s, step_s, the chosen depart_s and the curve (times_s, and per departure
    #: the planned route's weight and expected amount); left out of the JSON without a window
    departure: dict | None = None
    #: leg index -> [(t, believed current, path samples, kept_new)] (in memory only, for plots)
    adaptation: dict = field(default_factory=dict, repr=False)

    @property
    def success(self) -> bool:
        """Arrived at the destination (or, after a route cut, a recovery
        waypoint) and never in land or an obstacle in the truth (a route cut
        alone is not a failure)."""
        return (self.arrived or self.recovered_at is not None) and self.collisions == 0

    def to_dict(self) -> dict:
        keep, self.adaptation = self.adaptation, {}
        try:
            d = asdict(self)
        finally:
            self.adaptation = keep
        d.pop("adaptation", None)
        if not self.survey_areas:  # a mission without survey areas is recorded as before there were any
            d.pop("survey_areas")
            d.pop("survey_weight")
            for leg in d["legs"]:
                leg.pop("survey", None)
        for key in ("energy", "departure"):  # (a mission on a time budget, from 0, is recorded as before)
            if d[key] is None:
                d.pop(key)
        if not self.rejoins:  # (a mission the guard never re-routed mid-leg is recorded as before)
            d.pop("rejoins")
        for leg in d["legs"]:
            if not leg.get("rejoin"):
                leg.pop("rejoin", None)
            for key in ("e_path_wh", "e_eps_wh", "energy_left_wh", "mean_speed_m_s"):
                if (self.energy is None and key != "mean_speed_m_s") or leg.get(key, 0) is None:
                    leg.pop(key, None)
        d["success"] = self.success
        d["collided"] = self.collisions > 0
        d["n_route_plans"] = len(self.route_plans)
        d["n_replans"] = max(len(self.route_plans) - 1, 0)
        return d


def search_summary(res) -> dict:
    """What planned a LOP-P result and what stopped its search (the record's
    ``legs[].plans[]``): a plan stopped by ``wall_clock`` in the default work
    mode means the cap, not the work budget, ended it, so the mission may
    differ on a slower or busier machine."""
    return {"planner": res.planner, "stopped_by": res.stopped_by, "status": res.status.value,
            "valid": bool(res.valid), "cpu_s": float(res.cpu_s)}


def flown_cost_s(t_path_s: float, violation: float) -> float:
    """A leg's ``path C``: the eq. 15 cost of the track flown, judged in the
    truth: its time T_path (s) plus the evaluation's penalty
    (:data:`planners.path.evaluation.DEFAULT_PENALTY_S_PER_M`, 1000 s) per
    unit of violation."""
    return float(t_path_s) + DEFAULT_PENALTY_S_PER_M * float(violation)


def thin_track(track: np.ndarray, times: np.ndarray, n: int = MAX_TRACK_POINTS, keep_shape: bool = False):
    """At most ``n`` points of a track (m, 3) and its times (m,), evenly by
    index, the last one kept; ``keep_shape``: first without the points that
    lie on the straight run between their neighbours (within 1 mm)."""
    if keep_shape and len(track) > 2:
        keep = np.ones(len(track), bool)
        a, p, b = track[:-2], track[1:-1], track[2:]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
        keep[1:-1] = np.linalg.norm(a + t[:, None] * ab - p, axis=1) > 1e-3
        track, times = track[keep], times[keep]
    if len(track) <= n:
        return track, times
    idx = np.unique(np.r_[np.linspace(0, len(track) - 1, n).astype(int), len(track) - 1])
    return track[idx], times[idx]
