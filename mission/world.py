"""The simulated world a mission runs in.

The truth evolves (currents eq. 7, obstacles eq. 5); planners only see

- the current they are told: the scenario's ``[forecast]`` when it has one,
  otherwise, after each current update, the true field measured at that time
  with a gain and bias error (``observation_noise``, drawn by the belief's
  error model :meth:`models.uncertainty.Uncertainty.measure`) and held until
  the next update (:class:`models.ocean.FrozenField`);
- the obstacles as the forward-looking sonar of :mod:`mission.sonar`
  measures them along the leg (scenario ``[sonar]``), the unseen ones
  predicted from the last belief (drifting in the believed current,
  uncertainty growing).

The vehicle flies its path in the *true* current with the shared travel-time
law, and the truth judges safety with the same exact geometry the planners'
verdict uses (coastline, obstacle spheres at the times the vehicle passes),
without the planners' margins.

:class:`World` implements :class:`mission.world_interface.MissionWorld`, all
the mission loop asks of the world it flies in (a live vehicle can implement
it as well).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from mission.sonar import Sonar
from models import linalg
from models.obstacles import Obstacles
from planners.base import PathProblem
from planners.path.evaluation import (
    evaluate_paths,
    max_piece_length,
    refined_travel_time,
)

__all__ = ["World", "Flight", "SimulatedRun", "merge_judgements", "timed_clearances", "TRACK_WINDOW_S",
           "TRACK_MIN_SPAN_S"]

#: the tracker fits an obstacle's velocity to its sonar contacts of the last TRACK_WINDOW_S (s) ...
TRACK_WINDOW_S = 180.0
#: ... once they span at least TRACK_MIN_SPAN_S (s)
TRACK_MIN_SPAN_S = 30.0


@dataclass
class Flight:
    """A path flown in the truth: samples (m, 3), arrival times (m,) s,
    whether the current could be beaten everywhere, and ``ahead``: for a
    flight cut part-way along a piece (:meth:`until`), the end (3,) of that
    piece, else None. ``speeds``: the through-water speed of each piece
    (m - 1,) m/s, None: the vehicle's cruise speed (what its energy is
    counted at, :meth:`energy_j`)."""

    samples: np.ndarray
    arrival_s: np.ndarray
    feasible: bool
    ahead: np.ndarray | None = None
    speeds: np.ndarray | None = None

    def energy_j(self, model, cruise_speed: float) -> float:
        """The energy (J) the flight drew: ``P(v) dt`` of its pieces (:class:`models.energy.EnergyModel`)."""
        dt = np.diff(self.arrival_s)
        v = np.full(len(dt), float(cruise_speed)) if self.speeds is None else self.speeds
        return float(model.energy_j(v, dt)) if len(dt) else 0.0

    @property
    def duration_s(self) -> float:
        return float(self.arrival_s[-1] - self.arrival_s[0])

    def position_at(self, t: float) -> tuple[np.ndarray, int]:
        """Where the vehicle is at time t, and the index of the next sample."""
        a = self.arrival_s
        if t >= a[-1]:
            return self.samples[-1].copy(), len(a) - 1
        k = int(np.searchsorted(a, t, side="right"))
        k = max(k, 1)
        f = (t - a[k - 1]) / max(a[k] - a[k - 1], 1e-12)
        return self.samples[k - 1] + f * (self.samples[k] - self.samples[k - 1]), k

    def until(self, t: float) -> "Flight":
        """The part flown up to time t (``ahead``: the end of the piece it is cut on)."""
        p, k = self.position_at(t)
        if t >= self.arrival_s[-1]:
            return self
        V = None if self.speeds is None else self.speeds[:k]  # the pieces before k, and k-1 up to p
        return Flight(np.vstack([self.samples[:k], p]), np.r_[self.arrival_s[:k], t], self.feasible,
                      self.samples[k].copy(), V)

    def after(self, t: float) -> "Flight":
        """The part still to fly after time t (starting where the vehicle is then)."""
        p, k = self.position_at(t)
        if t >= self.arrival_s[-1]:
            return Flight(self.samples[-1:].copy(), self.arrival_s[-1:].copy(), self.feasible,
                          speeds=None if self.speeds is None else self.speeds[:0])
        V = None if self.speeds is None else self.speeds[k - 1:]  # from p on the piece k-1, then k ...
        return Flight(np.vstack([p, self.samples[k:]]), np.r_[t, self.arrival_s[k:]], self.feasible, speeds=V)

    def heading(self, t: float) -> np.ndarray:
        """The track's horizontal direction (2,) at time t (zero when stationary)."""
        _, k = self.position_at(t)
        k = min(max(k, 1), len(self.samples) - 1)
        if len(self.samples) < 2:
            return np.zeros(2)
        return (self.samples[k] - self.samples[k - 1])[:2]


class SimulatedRun:
    """A path being flown in the simulated truth (:meth:`World.follow`): the
    whole flight is computed at once and handed out stretch by stretch."""

    def __init__(self, flight: Flight):
        self._rest = flight
        #: the path's end was reached
        self.finished = False
        #: where the vehicle is (3,) m and the mission time (s), after the last stretch
        self.position = flight.samples[0].copy()
        self.t = float(flight.arrival_s[0])

    def advance(self, t_stop: float) -> Flight:
        """Fly on until mission time ``t_stop`` (s) or the path's end, whichever
        comes first; returns the stretch flown."""
        f = self._rest
        if f.arrival_s[-1] <= t_stop:
            self.finished = True
            self.position, self.t = f.samples[-1].copy(), float(f.arrival_s[-1])
            return f
        part = f.until(t_stop)
        self._rest = f.after(t_stop)
        self.position, self.t = self._rest.samples[0].copy(), float(t_stop)
        return part

    def heading(self) -> np.ndarray:
        """The track's horizontal direction (2,) where the vehicle is (zero when stationary)."""
        return self._rest.heading(self.t)


def timed_clearances(samples, times, obstacles, terrain, k_sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Clearances (m) of the pieces of a track ``samples`` (m, 3) flown at
    ``times`` (m,) s, whatever its own timing (a hold, a step away): to the
    obstacles' spheres inflated by ``k_sigma`` sigma, exactly (linear relative
    motion between their tabulated times; ``inf`` without obstacles), and to
    land by the exact distance of the pieces' ends less half the piece (a lower
    bound, exact while the vehicle stays put; ``inf`` without land). Returns
    (obstacle (m - 1,), land (m - 1,))."""
    S = np.asarray(samples, float)
    T = np.asarray(times, float)
    obs = np.full(len(S) - 1, np.inf)
    land = np.full(len(S) - 1, np.inf)
    if obstacles is not None and len(obstacles):
        obs = obstacles.path_clearance(S[:-1][None], S[1:][None], T[:-1][None], T[1:][None], k_sigma=k_sigma)[0][0]
    if terrain is not None and terrain.has_land:
        d = terrain.exact_signed_distance(S[:, :2])
        land = np.minimum(d[:-1], d[1:]) - 0.5 * np.linalg.norm(np.diff(S, axis=0), axis=1)
    return obs, land


def merge_judgements(parts: list[dict]) -> dict:
    """One leg's safety from the judgements of its parts (flown pieces and
    holds): violation terms (path integrals) and hits add up over the parts,
    clearances take the smallest."""
    out: dict = {}
    for j in parts:
        for k, v in j.items():
            if k.endswith("_hits"):
                out[k] = out.get(k, 0) + int(v)
            elif k.startswith("min_"):
                if v is not None:
                    out[k] = v if out.get(k) is None else min(out[k], v)
                else:
                    out.setdefault(k, None)
            else:
                out[k] = out.get(k, 0.0) + float(v)
    return out


class World:
    """Truth and observations for one mission (deterministic in ``seed``)."""

    def __init__(self, scenario, seed: int, k_sigma: float = 3.0):
        self.scenario = scenario
        self.vehicle = scenario.vehicle()
        self.terrain = scenario.terrain()
        self.bathymetry = scenario.bathymetry()
        self.truth_current = scenario.current()
        self.forecast = scenario.forecast()
        #: the belief's error model (models.uncertainty.Uncertainty): the world measures the current with it, the
        #: planners price the risk of not getting home with it
        self.uncertainty = scenario.uncertainty()
        self.sonar = Sonar.from_config(scenario.config)
        self.k_sigma = float(k_sigma)
        belief = scenario.obstacles()
        self.truth_obstacles = belief.realise(drift=self.truth_current, seed=seed) if len(belief) else belief
        self._belief_obstacles = belief
        #: obstacles the sonar has seen on the current leg (an obstacle's first sighting is an event)
        self._seen_on_leg = np.zeros(len(belief), bool)
        #: which obstacles the last sweep saw
        self.last_seen = np.zeros(len(belief), bool)
        #: moving obstacles the sonar looked for where the belief put them and did not find: left out of
        #: the planners' belief until seen again (their truth is somewhere the sonar is not looking)
        self._lost = np.zeros(len(belief), bool)
        self._planning_cache = None  # (belief, lost mask, the planners' belief) of the last sweep
        #: the tracker's recent sonar contacts of each obstacle: [(t, x, y)], within TRACK_WINDOW_S
        self._contacts: list[list] = [[] for _ in range(len(belief))]
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 50]))
        self.bounds = scenario.bounds

    @property
    def update_period_s(self) -> float:
        """The period (s) of the world's own updates: the true current's update
        period when it evolves in steps, 600 s when it or an obstacle moves
        otherwise, inf in a steady world."""
        cur = self.truth_current
        if not cur.steady and hasattr(cur, "update_period_s"):
            return float(cur.update_period_s)
        if not cur.steady or self.truth_obstacles.any_moving:
            return 600.0
        return math.inf

    # ------------------------------------------------------------------ what planners see
    def current_belief(self, t: float):
        """The current the planners use from time t until the next update."""
        if self.forecast is not None:
            return self.forecast
        return self.uncertainty.measure(self.truth_current, t, self._rng)

    def start_leg(self) -> None:
        """A new leg begins: every obstacle the sonar sees again counts as newly seen."""
        self._seen_on_leg[:] = False

    def observe_obstacles(self, t: float, position, heading=None, current=None):
        """A sonar sweep at time t from ``position`` looking along ``heading``
        (2,) (None or zero: all round): the new obstacle belief the planners
        use and the events (indices of obstacles seen for the first time on
        this leg, or measured outside their believed uncertainty). A moving
        obstacle predicted inside the sonar's view but not seen, or whose
        believed uncertainty ``k_sigma * sigma`` has grown beyond the sonar's
        range, is lost: the planners' belief leaves it out until the sonar
        finds it again (as a tracker drops a track; what drifts with the
        water can only be met ahead, where the sonar looks). Moving obstacles are predicted to
        drift in ``current`` (the believed field; default the forecast, or a
        new measurement)."""
        prev = self._belief_obstacles
        if not len(prev):
            self.last_seen = np.zeros(0, bool)
            return prev, np.zeros(0, int)
        truth = self.truth_obstacles.at(t)
        pred = prev.at(t)
        seen = self.sonar.sees(position, np.zeros(2) if heading is None else heading, truth.centres, truth.radius)
        noise = self._rng.normal(0.0, self.sonar.sigma_m, truth.centres.shape)
        noise[:, 2] = 0.0
        measured = truth.centres + noise
        surprise = self.sonar.surprise(measured, pred.centres, pred.sigma, self.k_sigma)
        events = np.nonzero(seen & (~self._seen_on_leg | surprise))[0]
        self._seen_on_leg |= seen
        self.last_seen = seen
        looked = self.sonar.sees(position, np.zeros(2) if heading is None else heading, pred.centres, pred.radius)
        # lost: looked for where predicted and not found, or predicted so vaguely (k sigma beyond the sonar's
        # range) that the sonar, which sees anything ahead in time to re-plan, is the better safeguard
        vague = self.k_sigma * pred.sigma > self.sonar.range_m
        self._lost = (self._lost | (prev.moving & (looked | vague) & ~seen)) & ~seen
        if not seen.any():
            return self._planning(prev), events
        centres = np.where(seen[:, None], measured, pred.centres)
        # the sonar resolves a seen obstacle's extent: its radius is measured, and sigma is then the centre's
        # measurement noise only (keeping the nominal radius with the sonar's small sigma under-covered a
        # truth drawn from the prior's radius spread: mc-197 entered a static obstacle 28 m larger)
        radius = np.where(seen, truth.radius, pred.radius)
        sigma = np.where(seen, self.sonar.sigma_m, pred.sigma)
        drift = current if current is not None else (self.forecast or self.current_belief(t))
        offset = self._track_velocities(t, seen & prev.moving, measured, drift, prev.velocity_offset)
        self._belief_obstacles = prev.observed(t, centres, sigma, drift=drift if prev.any_moving else None,
                                               velocity_offset=offset, radius=radius)
        return self._planning(self._belief_obstacles), events

    def _planning(self, belief: Obstacles) -> Obstacles:
        """The belief the planners get: without the obstacles the sonar lost.
        The same belief and the same lost set give the same object (a sweep
        that saw nothing new changes nothing: the planners' belief, and the
        drift tables it has tabulated, stay as they were)."""
        if not self._lost.any():
            return belief
        cached = self._planning_cache
        if cached is not None and cached[0] is belief and np.array_equal(cached[1], self._lost):
            return cached[2]
        out = belief.subset(~self._lost)
        self._planning_cache = (belief, self._lost.copy(), out)
        return out

    def _track_velocities(self, t: float, seen_moving, measured, drift, offset) -> np.ndarray:
        """The tracker: each moving obstacle seen in at least three sweeps over
        at least ``TRACK_MIN_SPAN_S`` within the last ``TRACK_WINDOW_S`` gets
        its velocity by least squares over those contacts; the belief then
        drifts it with the believed current plus the difference (K, 2) m/s
        returned here (the others keep theirs)."""
        offset = np.array(offset, float)
        for k in np.nonzero(seen_moving)[0]:
            c = self._contacts[k]
            c.append((t, measured[k, 0], measured[k, 1]))
            while c and c[0][0] < t - TRACK_WINDOW_S:
                c.pop(0)
            T = np.array([x[0] for x in c])
            if len(c) < 3 or T[-1] - T[0] < TRACK_MIN_SPAN_S:
                continue
            XY = np.array([x[1:] for x in c])
            Tc = T - T.mean()
            v = (Tc[:, None] * (XY - XY.mean(axis=0))).sum(axis=0) / float((Tc * Tc).sum())
            here = np.asarray(drift.velocity(measured[k][None], t), float).reshape(-1)[:2]
            offset[k] = v - here
        return offset

    # ------------------------------------------------------------------ the truth
    def follow(self, samples: np.ndarray, t0: float, speeds=None) -> SimulatedRun:
        """Start flying a path from mission time t0 (s) at ``speeds`` (m/s per
        piece; None: the cruise speed): a run to advance stretch by stretch
        (:meth:`SimulatedRun.advance`)."""
        return SimulatedRun(self.fly(samples, t0, speeds))

    def fly(self, samples: np.ndarray, t0: float, speeds=None) -> Flight:
        """Fly a path in the true current from time t0 (s) at the through-water
        ``speeds`` (m/s per piece; None: the cruise speed), timed by the
        shared law on the same refined pieces the evaluation judges."""
        S = np.asarray(samples, float)
        probe = PathProblem(start=S[0], goal=S[-1], current=self.truth_current, vehicle=self.vehicle,
                            obstacles=self.truth_obstacles, bathymetry=self.bathymetry, bounds=self.bounds)
        V = None if speeds is None or len(S) < 2 else np.asarray(speeds, float).reshape(-1)
        arrival, feasible, *_ = refined_travel_time(S[None], self.truth_current,
                                                    self.vehicle.speed if V is None else V[None], t0,
                                                    max_piece_length(probe))
        return Flight(S, arrival[0], bool(feasible[0]), speeds=V)

    def hold(self, position, t0: float, duration_s: float, step_s: float = 10.0) -> Flight:
        """Hold station at ``position`` from t0 for ``duration_s`` (s) in the
        true current: where the current is faster than the vehicle, it is
        pushed downstream by the excess."""
        n = max(int(np.ceil(duration_s / step_s)), 1)
        times = t0 + np.linspace(0.0, duration_s, n + 1)
        P = np.empty((n + 1, 3))
        P[0] = np.asarray(position, float)
        V = self.vehicle.speed
        feasible = True
        keep = np.empty(n)  # the through-water speed that holds station: the current's, at most V
        for k in range(n):
            c = np.asarray(self.truth_current.velocity(P[k][None], times[k]), float).reshape(-1)[:3]
            sp = linalg.norm(c[:2])
            P[k + 1] = P[k]
            keep[k] = min(sp, V)
            if sp > V:
                feasible = False
                P[k + 1, :2] += c[:2] / sp * (sp - V) * (times[k + 1] - times[k])
        return Flight(P, times, feasible, speeds=keep)

    def judge_hold(self, flight: Flight) -> dict:
        """Safety of a hold (:meth:`hold`) in the truth, timed by its own
        samples (:func:`timed_clearances` without margins)."""
        S, T = flight.samples, flight.arrival_s
        if len(S) < 2:
            S, T = np.vstack([S, S]), np.r_[T, T]
        obs, land = timed_clearances(S, T, self.truth_obstacles, self.terrain, k_sigma=0.0)
        has_land = self.terrain is not None and self.terrain.has_land
        out = {"land_hits": int((land <= 0).sum()) if has_land else 0, "obstacle_hits": int((obs < 0).sum()),
               "min_land_clearance_m": float(land.min()) if has_land else None,
               "min_obstacle_clearance_m": float(obs.min()) if len(self.truth_obstacles) else None}
        out["violation"] = float(max(-obs.min(), 0.0) + (max(-land.min(), 0.0) if has_land else 0.0))
        return out

    def judge(self, flight: Flight, approach=None) -> dict:
        """Safety of a flown track in the truth, by the shared evaluation with
        the exact geometry (the same verdict the planners get, without their
        safety margins; ``approach``: (ground velocity m/s, straight run m) with
        which the vehicle entered the track, whose turn is then judged too; a
        track cut part-way along a piece (``flight.ahead``: the vehicle then
        held, stepped away or turned home) has the turn onto that piece judged
        with the whole piece, as it was planned and begun, not with the few
        metres flown of it, a cut that no planner's corner rule saw): the
        violation terms, ``land_hits`` and
        ``obstacle_hits`` (pieces of the refined track that touch land or
        enter a true obstacle), and the smallest true clearances
        ``min_land_clearance_m`` and ``min_obstacle_clearance_m`` (m; None
        without land / obstacles)."""
        if len(flight.samples) < 2:
            return {"violation": 0.0, "land_hits": 0, "obstacle_hits": 0, "min_land_clearance_m": None,
                    "min_obstacle_clearance_m": None}
        truth_problem = PathProblem(
            start=flight.samples[0], goal=flight.samples[-1], current=self.truth_current, vehicle=self.vehicle,
            terrain=self.terrain, obstacles=self.truth_obstacles, bathymetry=self.bathymetry,
            bathymetry_clearance_m=0.0, start_time_s=float(flight.arrival_s[0]), bounds=self.bounds,
            k_sigma=0.0, clearance_m=0.0, start_velocity=None if approach is None else approach[0],
            start_run_m=math.inf if approach is None else float(approach[1]))
        V = None if flight.speeds is None or len(flight.speeds) != len(flight.samples) - 1 else flight.speeds[None]
        ev = evaluate_paths(truth_problem, flight.samples[None], exact=True, speeds=V)  # timed as it was flown
        land = ev.piece_land_clearance_m[0]
        obs = ev.piece_obstacle_clearance_m[0]
        out = {k: float(v[0]) for k, v in ev.violations.items()}
        if flight.ahead is not None and len(flight.samples) >= 3:
            whole = np.vstack([flight.samples[:-1], flight.ahead])
            turn = evaluate_paths(replace(truth_problem, goal=whole[-1]), whole[None], speeds=V)
            out["yaw_rate"] = float(turn.violations["yaw_rate"][0])
        has_land = self.terrain is not None and self.terrain.has_land
        out.update(violation=float(sum(out.values())),
                   land_hits=int((land <= 0).sum()) if has_land else 0,
                   obstacle_hits=int((obs < 0).sum()),
                   min_land_clearance_m=float(land.min()) if has_land else None,
                   min_obstacle_clearance_m=float(obs.min()) if len(self.truth_obstacles) else None)
        return out
