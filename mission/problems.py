"""What a scenario asks of the planners: its planner specs checked, and its problems built.

The world floor (:mod:`models.scenario`) builds the world's objects and knows
nothing of planners; this module turns a validated scenario into what the
planners read:

- :func:`check_planner_specs`: ``planners.route`` and ``planners.path`` name
  known planners in a well-formed spec (bad input raises
  :class:`models.errors.ScenarioError` naming the key, before any long work);
- :func:`leg_problem`: the :class:`planners.problems.PathProblem` of
  ``[leg]`` (what ``synchron path`` plans);
- :func:`route_problem_from_scenario`: the mission's first
  :class:`planners.problems.RouteProblem` (what ``synchron route FILE.toml``
  plans), with TOM-P's edge estimates.
"""
from __future__ import annotations

from models.errors import ScenarioError, did_you_mean, shown_value
from planners.problems import PathProblem, RouteProblem

__all__ = ["check_planner_specs", "leg_problem", "route_problem_from_scenario"]


def check_planner_specs(scenario) -> None:
    """Raise ScenarioError(``planners.route`` / ``planners.path``) when the
    scenario's planner spec is malformed or names an unknown planner (its
    parameters are checked when the planner is built)."""
    from planners.registry import SpecError, available, parse_spec

    for kind in ("route", "path"):
        key = f"planners.{kind}"
        spec = scenario.config["planners"][kind]
        try:
            stages = parse_spec(spec)
        except SpecError as exc:
            raise ScenarioError(key, str(exc)) from None
        known = available(kind)
        for name, _ in stages:
            if name not in known:
                raise ScenarioError(key, f"unknown {kind} planner {shown_value(name)}{did_you_mean(name, known)}; "
                                         f"known: {', '.join(known)}")


def leg_problem(scenario) -> PathProblem:
    """The PathProblem of the scenario's ``[leg]``, in the forecast current if
    there is one, else the truth (a start or goal on land or outside the area
    raises ScenarioError naming ``leg.start`` / ``leg.goal``)."""
    leg = scenario.config["leg"]
    scenario.check_point("leg.start", leg["start"], leg["start_time"])
    scenario.check_point("leg.goal", leg["goal"], leg["start_time"])
    return PathProblem(start=leg["start"], goal=leg["goal"], current=scenario.forecast() or scenario.current(),
                       vehicle=scenario.vehicle(), terrain=scenario.terrain(), obstacles=scenario.obstacles(),
                       bathymetry=scenario.bathymetry(), start_time_s=leg["start_time"], bounds=scenario.bounds,
                       name=f"{scenario.source}:leg",
                       start_velocity=leg["start_velocity"] if any(leg["start_velocity"]) else None,
                       start_run_m=leg["start_run"], objective=scenario.objective())


def route_problem_from_scenario(scenario) -> RouteProblem:
    """The mission's first RouteProblem for a scenario (``synchron route FILE.toml``):
    with survey areas, each pattern's survey edge priced as the mission's
    first route plan prices it (:mod:`mission.survey_tasks`), in the
    forecast (else the true) current from time 0."""
    from functools import partial

    from mission.lopp import LOPP
    from mission.survey_tasks import (
        build_survey_tasks,
        pattern_problem,
        scenario_belief,
    )
    from mission.tomp import TOMP

    check_planner_specs(scenario)
    lopp = LOPP("straight", rescue="")
    survey = build_survey_tasks(scenario, scenario.network(), lopp)
    net = scenario.network() if survey is None else survey.network
    tomp = TOMP(scenario.config["planners"]["route"], reserve_fraction=0.0)
    est = tomp.estimates(net, scenario.vehicle(), scenario.forecast() or scenario.current(), scenario.terrain(),
                         0.0, scenario.bounds)
    if survey is not None:
        problem_of = partial(pattern_problem, lopp, scenario_belief(scenario), scenario.vehicle(), scenario.bounds)
        est = survey.estimates(est, survey.price(problem_of, 0.0))
    return tomp.route_problem(net, net.start, scenario.config["mission"]["time_budget_s"], (), est,
                              name=f"{scenario.source}:network")
