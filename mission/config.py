"""The parameters of one running mission, read from the scenario in one place.

:class:`MissionConfig` is what the loop of :mod:`mission.synchron` is told:
the scenario's ``[mission]`` keys (the time budget, the re-plan rule's
overrun tolerance, the safe fallback's hold, the battery guard: its kind, risk
and recovery waypoints, or its reserve floor and quantile),
the period of the world updates, and the loop's own constants (how many legs
the battery guard prices with LOP-P, how long a price is kept, ...). It is
frozen: nothing changes it while the mission runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["MissionConfig", "update_period", "check_update_count"]


@dataclass(frozen=True)
class MissionConfig:
    """One mission's parameters (SI units)."""

    #: the battery, as mission time (s): the mission ends when it is spent
    time_budget_s: float
    #: the re-plan rule (:meth:`overran`): a leg may overrun its expected time T_eps by this share of it ...
    overrun_tolerance: float = 0.01
    #: ... plus this (s) before TOM-P re-plans the route
    overrun_tolerance_s: float = 0.0
    #: the safe fallback (no valid path) holds station, or steps away, this long (s)
    hold_s: float = 60.0
    #: the battery guard: "risk" (P_home >= 1 - risk, mission.risk_policy) or "reserve" (a learned reserve)
    guard: str = "risk"
    #: eps: the largest accepted probability of not getting home (the risk guard; every plan states P_home)
    risk: float = 0.001
    #: waypoints (0-based) where the vehicle may also be recovered after a route cut
    recovery: tuple = ()
    #: the battery guard's smallest reserve, a share of the expected time of the rest of the route
    reserve_floor: float = 0.03
    #: the quantile of the legs' T_path / T_eps ratios the learned reserve covers
    reserve_quantile: float = 0.9
    #: the period of the world updates (s): a new current map, an all-round sweep, a LOP-P re-plan; inf: never
    update_period_s: float = math.inf
    #: the safe fallback steps away along the safest of this many directions
    escape_directions: int = 8
    #: an invalid path is flown up to this many sonar sweeps of travel before its first danger
    stop_sweeps: int = 3
    #: the guard trusts a leg's own progress once it has flown this much planned time (s)
    min_progress_s: float = 120.0
    #: on a leg to the destination that the battery guard finds too slow, LOP-P looks for a faster path
    #: from where the vehicle is at most this often (s of mission time)
    guard_replan_s: float = 120.0
    #: the battery guard prices the rest of the route with LOP-P once it is this many legs or fewer
    price_legs: int = 4
    #: a leg's price is kept this long (s of mission time) before it is planned again
    price_fresh_s: float = 600.0
    #: mid-leg, the guard has LOP-P price the way home from the leg's goal (in the belief now) when what
    #: remains after the leg could not fly it at this many times its estimate (0: never; it is then priced
    #: only as one of the route's last ``price_legs`` legs)
    price_home_factor: float = 2.0
    #: TOM-P re-plans at most this often at one waypoint while the priced rest of its route does not fit
    price_rounds: int = 6
    #: at a world update this close to the leg's goal (m) the vehicle finishes the path it flies when that
    #: is still valid, rather than re-planning
    finish_radius_m: float = 50.0
    #: the battery in watt-hours (``vehicle.battery_wh``): the mission's budget is this energy, not the time
    #: budget; None: the budget is time
    energy_budget_wh: float | None = None
    #: the departure window [t0, t1] (s of mission time): the mission starts at the time in it whose planned
    #: route is best; None: at 0
    depart: tuple | None = None
    #: the departure search's step (s; 0: a 20th of the window)
    depart_step_s: float = 0.0

    def __post_init__(self):
        if self.energy_budget_wh is not None and self.guard == "risk":
            raise ValueError("the risk guard's P_home is a probability on time: a battery in Wh "
                             "(energy_budget_wh) takes guard = 'reserve'")

    def replan_threshold_s(self, t_eps_s: float) -> float:
        """The longest a leg expected to take ``t_eps_s`` (s) may take before
        TOM-P re-plans: T_eps (1 + overrun_tolerance) + overrun_tolerance_s."""
        return float(t_eps_s) * (1.0 + self.overrun_tolerance) + self.overrun_tolerance_s

    def overran(self, t_path_s: float, t_eps_s: float) -> bool:
        """The re-plan rule (the paper's T_path > T_eps, with a tolerance): the
        leg's time ``t_path_s`` went beyond :meth:`replan_threshold_s`."""
        return float(t_path_s) > self.replan_threshold_s(t_eps_s)

    @classmethod
    def from_scenario(cls, scenario, world) -> "MissionConfig":
        """The scenario's ``[mission]`` keys (and ``vehicle.battery_wh``) and the
        world's update period (:func:`update_period`); refuses a mission with
        too many world updates (:func:`check_update_count`)."""
        from models.scenario.validation import mission_horizon_s

        m = scenario.config["mission"]
        time_budget_s = float(m["time_budget_s"])
        period = update_period(scenario, world)
        check_update_count(scenario, period, mission_horizon_s(scenario.config))
        battery = float(scenario.config["vehicle"]["battery_wh"]) or None
        return cls(time_budget_s=time_budget_s, overrun_tolerance=float(m["overrun_tolerance"]),
                   overrun_tolerance_s=float(m["overrun_tolerance_s"]),
                   hold_s=float(m["hold_s"]), guard=m["guard"], risk=float(m["risk"]),
                   recovery=scenario.recovery_nodes(), reserve_floor=float(m["reserve_fraction"]),
                   reserve_quantile=float(m["reserve_quantile"]), update_period_s=period, energy_budget_wh=battery,
                   depart=tuple(m["depart"]) if m["depart"] is not None else None,
                   depart_step_s=float(m["depart_step_s"]))


def update_period(scenario, world) -> float:
    """The period (s) of the mission's world updates: ``[planners]
    replan_every_s`` when set, else the world's own (:attr:`World.update_period_s`)."""
    every = scenario.config["planners"]["replan_every_s"]
    if every > 0:
        return every
    return world.update_period_s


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
        key = "vehicle.battery_wh" if cfg["vehicle"]["battery_wh"] else "mission.time_budget_s"
    what = ("the battery's longest mission" if cfg["vehicle"]["battery_wh"] else "mission.time_budget_s")
    raise ScenarioError(key, f"a world update (sonar sweep and LOP-P re-plan) every {period_s:g} s over "
                             f"{what} = {time_budget_s:g} s makes {n:.0f} updates; at most "
                             f"{MAX_WORLD_UPDATES} are allowed (planners.replan_every_s >= "
                             f"{time_budget_s / MAX_WORLD_UPDATES:g} s)")
