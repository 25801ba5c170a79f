"""Survey areas as tasks of the route: each lawnmower pattern an edge of the operation network.

A scenario's survey areas (``[[survey_areas]]``, :mod:`models.survey_areas`)
become lawnmower patterns (:mod:`models.lawnmower`, built and judged by
:func:`planners.path.pattern.survey_patterns`). Each pattern is one task:

- its **entry and exit** are two waypoints appended to the operation network
  (after the scenario's own), joined by the pattern's **survey edge**, whose
  weight is the pattern's share of its area's weight and whose time, each way,
  is the pattern's travel time flown that way (the shared verdict in the
  believed current, from the time TOM-P plans). Every route planner sees a
  plain tasks-on-edges :class:`planners.problems.RouteProblem`.
- The survey edge is the pattern and nothing else: the mission flies it as
  the pattern (:class:`mission.leg.LegFlight`), never as a transit, and its
  time is the pattern's; a route that does not survey the area does not take
  the edge. A transit to or from a pattern's end weighs 1, like every edge
  without a task (the paper's convention: a pattern's end is a place like the
  network's waypoints, and a route planner that inserts one node at a time,
  such as ``greedy``, sees the gain of going to a pattern's entry before the
  pattern's own), except between two ends of the same area's patterns (0): a
  route gains nothing by hopping between an area's pattern ends, which lie
  close together, without surveying.
- **Obstacles and currents.** A pattern is a path like any other, judged in the
  belief (obstacles with their uncertainty, the current, land, sea floor, the
  LOP-P margins): while the belief finds it unsafe in a direction it is not
  offered that way (its edge time is infinite; unsafe both ways, its ends are
  off the route too), and TOM-P prices every pattern afresh at each route
  plan. While a pattern is flown the sonar and the world updates re-judge the
  rest of it; when it becomes unsafe the LOP-P rules of any leg apply (fly
  its safe part, re-plan to the pattern's exit, or fall back), and the rest
  of the pattern is given up.
- **Weight collected** is the pattern's weight times the share of its survey
  lines the flown track went along (within :data:`FLOWN_TOL_M`): a pattern
  given up half-way collects half.

The turn radius of an area's patterns is sized for the largest current the
scenario's field (the forecast, else the truth) has over the area during the
mission (its time budget): the turns are designed for the worst current the
vehicle is expected to meet there. Units: m, s, m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import shapely

from models.errors import ScenarioError
from models.lawnmower import densified
from models.network import OperationNetwork
from planners.path.evaluation import path_result

__all__ = ["SurveyTask", "AreaTasks", "SurveyTasks", "build_survey_tasks", "scenario_belief", "pattern_problem",
           "FLOWN_TOL_M", "MAX_FLY_STEP_M", "COMPLETE_SHARE"]

#: a survey line counts as flown where the track passes within this of it, m
FLOWN_TOL_M = 1.0
#: a pattern whose survey lines were flown to this share counts as a task done
COMPLETE_SHARE = 0.999
#: a pattern is flown with no piece longer than this (nor than half its spacing), m: the vehicle's progress
#: along it (the nearest sample) then never jumps to a neighbouring line
MAX_FLY_STEP_M = 25.0


@dataclass(frozen=True)
class SurveyTask:
    """One pattern as a task: flown ``entry`` -> ``exit`` (0-based network
    nodes) along ``points`` (m, 3) m, or the other way along them reversed.

    area : the area's name; index : the pattern's number in its area (0-based).
    lines : the survey lines (polylines (k, 3) m) whose flown share is credited.
    weight : the pattern's share of its area's weight.
    """

    area: str
    index: int
    entry: int
    exit: int
    points: np.ndarray
    lines: tuple
    weight: float

    @property
    def label(self) -> str:
        return f"{self.area} #{self.index + 1}"

    def path(self, i: int, j: int) -> np.ndarray:
        """The pattern flown from node ``i`` to node ``j`` (its two ends), m."""
        return self.points if (i, j) == (self.entry, self.exit) else self.points[::-1].copy()

    def flown_share(self, track) -> float:
        """The share (0..1) of the survey lines' length that ``track`` (k, 3)
        m went along, within :data:`FLOWN_TOL_M` of them (horizontally)."""
        lines = shapely.MultiLineString([np.asarray(ln, float)[:, :2] for ln in self.lines])
        T = np.asarray(track, float)
        if len(T) < 2 or lines.length <= 0:
            return 0.0
        near = shapely.LineString(T[:, :2]).buffer(FLOWN_TOL_M, quad_segs=4)
        return float(min(lines.intersection(near).length / lines.length, 1.0))


@dataclass
class AreaTasks:
    """One area: what :func:`models.lawnmower.lawnmower` made of it (``built``) and its tasks."""

    area: object
    built: object
    tasks: list

    def describe(self) -> dict:
        b = self.built
        return {"name": self.area.name, "weight": float(self.area.weight), "spacing_m": float(self.area.spacing_m),
                "water_m2": b.water_m2, "uncovered_m2": b.uncovered_m2, "coverage": b.coverage,
                "turn_radius_m": b.turn_radius_m, "line_direction_deg": (90.0 - math.degrees(b.line_angle)) % 180.0,
                "notes": list(b.notes),
                "patterns": [{"index": t.index, "edge": [t.entry + 1, t.exit + 1], "weight": t.weight,
                              "length_m": float(np.linalg.norm(np.diff(t.points, axis=0), axis=1).sum()),
                              "flown_share": 0.0, "weight_collected": 0.0} for t in self.tasks],
                "weight_collected": 0.0}


class SurveyTasks:
    """The survey areas' tasks on ``base``, the scenario's operation network:
    :attr:`network` is it with every pattern's entry and exit appended (see
    the module docstring)."""

    def __init__(self, base: OperationNetwork, areas: list[AreaTasks]):
        self.base = base
        self.areas = areas
        self.tasks = [t for a in areas for t in a.tasks]
        self._by_edge = {}
        for t in self.tasks:
            self._by_edge[(t.entry, t.exit)] = self._by_edge[(t.exit, t.entry)] = t
        n, k = base.n, 2 * len(self.tasks)
        W = np.ones((n + k, n + k)) - np.eye(n + k)  # a transit to or from a pattern's end weighs 1 ...
        for a in areas:  # ... but none between two ends of one area's patterns
            ends = [v for t in a.tasks for v in (t.entry, t.exit)]
            W[np.ix_(ends, ends)] = 0.0
        T = np.zeros((n + k, n + k), bool)
        W[:n, :n], T[:n, :n] = base.weights, base.task
        ends = np.zeros((k, 3))
        for t in self.tasks:
            ends[t.entry - n], ends[t.exit - n] = t.points[0], t.points[-1]
            W[t.entry, t.exit] = W[t.exit, t.entry] = t.weight
            T[t.entry, t.exit] = T[t.exit, t.entry] = True
        self.network = OperationNetwork(np.vstack([base.positions, ends]), W, T, start=base.start, end=base.end)

    def task(self, i: int, j: int) -> SurveyTask | None:
        """The task whose survey edge is ``i -> j`` (either way), or None (a transit)."""
        return self._by_edge.get((int(i), int(j)))

    @property
    def edges(self) -> list[tuple[int, int]]:
        """Every directed survey edge."""
        return list(self._by_edge)

    def names(self) -> list[str]:
        """A name per node of :attr:`network`: the base waypoints' numbers, then each pattern's entry and exit."""
        names = [str(k + 1) for k in range(self.base.n)]
        for t in self.tasks:
            names += [f"{t.label} entry", f"{t.label} exit"]
        return names

    def price(self, problem_of, t0: float, edges=None) -> dict:
        """The shared verdict of each survey edge ``(i, j)`` (default: all)
        flown from mission time ``t0`` (s): {(i, j): PathResult};
        ``problem_of(points (m, 3), t0)`` is the PathProblem of flying them."""
        out = {}
        for i, j in (self.edges if edges is None else edges):
            P = self.task(i, j).path(i, j)
            res = path_result(problem_of(P, t0), P)
            res.planner = "survey pattern"
            out[(i, j)] = res
        return out

    def estimates(self, est, priced: dict):
        """TOM-P's edge estimates ``est`` with each survey edge's time replaced
        by its pattern's (inf while the verdict finds it unsafe) and its route
        by the pattern (:class:`mission.estimates.EdgeEstimates`). A pattern
        unsafe both ways takes its ends off the route too (every edge to them
        inf): they are there for the pattern, and may lie by what blocks it."""
        times = est.times.copy()
        energy = None if est.energy_wh is None else est.energy_wh.copy()  # (with an energy model: Wh too)
        routes = dict(est.routes)
        for (i, j), res in priced.items():
            times[i, j] = res.travel_time_s if res.valid else math.inf
            if energy is not None:
                energy[i, j] = res.energy_wh if res.valid and res.energy_wh is not None else math.inf
            routes[(i, j)] = res.samples
        for t in self.tasks:
            if (t.entry, t.exit) in priced and (t.exit, t.entry) in priced \
                    and not (priced[(t.entry, t.exit)].valid or priced[(t.exit, t.entry)].valid):
                for v in (t.entry, t.exit):
                    for m in (times, energy):
                        if m is not None:
                            m[v, :] = m[:, v] = math.inf
                            m[v, v] = 0.0
        return replace(est, times=times, routes=routes, energy_wh=energy)

    def describe(self) -> list:
        """The record's ``survey_areas``: per area its water, coverage, notes and patterns."""
        return [a.describe() for a in self.areas]


def scenario_belief(scenario):
    """What the planners believe before the mission: the scenario's forecast
    (else the truth), its obstacle belief, map and sea floor, and how wrong
    that current may be (the scenario's uncertainty; a :class:`mission.lopp.Belief`)."""
    from mission.lopp import Belief

    return Belief(scenario.forecast() or scenario.current(), scenario.obstacles(), scenario.terrain(),
                  scenario.bathymetry(), scenario.uncertainty())


def pattern_problem(lopp, belief, vehicle, bounds, points, t0: float):
    """The PathProblem of flying a pattern's ``points`` (m, 3) from its first
    point at mission time ``t0`` (s) in ``belief``, as its leg plans it
    (``lopp``'s margins; the search box around the pattern within ``bounds``)."""
    return lopp.problem(points[0], points[-1], t0, belief, vehicle, bounds, points)


def _template(scenario, lopp):
    """The PathProblem whose world the patterns are built and judged in: the scenario's belief
    (:func:`scenario_belief`), LOP-P's margins, the whole operating area as the box."""
    (x0, x1), (y0, y1), (z0, z1) = scenario.bounds
    a, b = np.array([x0, y0, z0]), np.array([x1, y1, z0])
    problem = lopp.problem(a, b, 0.0, scenario_belief(scenario), scenario.vehicle(), scenario.bounds)
    return replace(problem, bounds=scenario.bounds, name="survey pattern")


def build_survey_tasks(scenario, network: OperationNetwork, lopp=None) -> SurveyTasks | None:
    """The tasks of the scenario's survey areas on ``network`` (None without
    areas); ``lopp``: the :class:`mission.lopp.LOPP` whose margins the
    patterns are judged with (default: LOP-P's defaults). Raises
    ScenarioError naming the area's key when an area cannot be surveyed, or
    ``survey_areas`` when the network would have too many waypoints."""
    from mission.lopp import LOPP
    from models.scenario import MAX_WAYPOINTS
    from planners.path.pattern import survey_patterns

    areas = scenario.survey_areas()
    if not areas:
        return None
    template = _template(scenario, lopp or LOPP("straight", rescue=""))
    horizon = float(scenario.config["mission"]["time_budget_s"])
    node = network.n
    out = []
    for area in areas:
        built, _ = survey_patterns(area, template, horizon_s=horizon)
        step = min(0.5 * area.spacing_m, MAX_FLY_STEP_M)
        tasks = []
        for p in built.patterns:
            for end, where in ((p.entry, "entry"), (p.exit, "exit")):
                scenario.check_point(f"{area.key} (pattern {p.index + 1} {where})", end)
            tasks.append(SurveyTask(area.name, p.index, node, node + 1, densified(p.points, step), p.lines, p.weight))
            node += 2
        out.append(AreaTasks(area, built, tasks))
    if node > MAX_WAYPOINTS:
        raise ScenarioError("survey_areas", f"the areas' {node - network.n} pattern ends and the {network.n} "
                                            f"waypoints make {node}; at most {MAX_WAYPOINTS} are allowed (a wider "
                                            "spacing_m, fewer or simpler areas)")
    return SurveyTasks(network, out)
