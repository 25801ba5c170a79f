"""The world of ``synchron moos``: synchron's mission loop flying the real MOOS-IvP helm and simulator.

:class:`MoosWorld` implements :class:`mission.world_interface.MissionWorld`
over a MOOS community (:class:`mission.moos.link.VehicleLink`), so that the
very loop of ``synchron run`` (:class:`mission.synchron._Mission`: TOM-P
routes, LOP-P re-plans from the vehicle's position, route re-plans on an
overrun, the sonar and the battery guard) runs on-line:

- what the planners see comes from the simulated truth of the scenario
  (:class:`mission.world.World` at the mission's seed): the current they are
  told, the sonar's sweeps, from where the vehicle really is;
- flying is the helm's: :meth:`MoosWorld.follow` hands the path to pHelmIvP
  (``SYNCHRON_PATH_UPDATES``, from where the vehicle is when it is handed;
  the rest of the same path is not handed again), and
  :meth:`MoosRun.advance` blocks until the vehicle's clock reaches the time
  asked for, or the helm reaches the path's end, and returns the track of
  navigation fixes flown meanwhile; :meth:`MoosWorld.hold` keeps station
  through the helm's ``BHV_StationKeep``;
- the truth judges the navigation track as flown, timed by its fixes
  (:func:`judge_track`: the exact distance to land and to the true
  obstacles where they were at each fix's time, no margins, and the sea floor).

The mission loop's clock is the vehicle's: while the planners work (wall
clock, which ``MOOSTimeWarp`` multiplies) the vehicle flies on along the path
it was given, or keeps station at its end, and the next stretch returned
starts where the loop left off.
"""
from __future__ import annotations

import numpy as np

from mission.moos.link import AlongPath, Handover, VehicleLink

__all__ = ["MoosWorld", "MoosRun", "handed_speed", "judge_track", "replan_roles", "latency_s", "REACH_M"]

#: how far ahead (m) of its last place on the path, beyond the distance flown, the vehicle's next place is looked for
REACH_M = 20.0


class MoosRun:
    """A path being flown by the helm (:meth:`MoosWorld.follow`), as the
    mission loop advances along it (:class:`mission.world_interface.PathRun`).

    Its ``position`` is the vehicle's place on the path: the point of the
    path abreast of the last navigation fix (:class:`~mission.moos.link.AlongPath`;
    the helm keeps the vehicle on the path, the loop plans the rest of the
    path from there); the stretches it returns are the fixes themselves."""

    def __init__(self, link: VehicleLink, handover: Handover, samples: np.ndarray, t0: float):
        self._link, self._handover = link, handover
        self._along = AlongPath(samples)
        #: the path's end was reached (the helm's waypoint behaviour completed it)
        self.finished = False
        #: where the vehicle is on the path (local m, 3) and the mission time (s) after the last stretch
        self.t = float(t0)
        self.position = self._along.at(0.0)

    def advance(self, t_stop: float):
        """Block until the vehicle's mission time ``t_stop`` (s) or the path's
        end; the navigation track flown since the last stretch (a Flight)."""
        t_end, done = self._link.wait_until(t_stop, self._handover, self.t)
        flight = self._link.flight(self.t, t_end)
        flown = float(np.linalg.norm(np.diff(flight.samples[:, :2], axis=0), axis=1).sum())
        self._along.update(flight.samples[-1], reach_m=REACH_M + flown)
        self.t, self.finished = t_end, done
        self.position = self._along.at(self._along.along_m)
        return flight

    def heading(self) -> np.ndarray:
        """The ground track's horizontal direction (2,) where the vehicle is."""
        return self._link.direction_at(self.t)


def handed_speed(samples, speeds) -> float | None:
    """The one through-water speed (m/s) the helm is given for a path whose
    pieces the planners gave ``speeds`` (m/s, one per piece of ``samples``):
    the length-weighted harmonic mean, which flies the path's length in the
    same time through still water; None for None (the cruise speed)."""
    if speeds is None:
        return None
    v = np.asarray(speeds, float)
    length = np.linalg.norm(np.diff(np.asarray(samples, float), axis=0), axis=1)
    return float(length.sum() / (length / v).sum()) if length.sum() > 0 else float(v.mean())


def judge_track(truth, flight) -> dict:
    """Safety of a navigation track in the truth ``truth`` (a
    :class:`mission.world.World`), timed by its own fixes: the clearances of
    :meth:`~mission.world.World.judge_hold` (exact, to land and to the true
    obstacles where they were at those times) and, with a sea floor, how far
    below it the track went (``depth`` violation, m)."""
    out = truth.judge_hold(flight)
    bathy = truth.bathymetry
    if bathy is not None and len(flight.samples):
        floor = np.asarray(bathy.max_depth_at(flight.samples[:, :2], 0.0), float)
        below = np.nan_to_num(flight.samples[:, 2] - floor, nan=0.0)
        out["depth"] = float(max(below.max(), 0.0))
        out["violation"] = float(out["violation"] + out["depth"])
    return out


class MoosWorld:
    """The mission's world over a MOOS community (see the module docstring).

    truth : the scenario's simulated :class:`mission.world.World` (what the
        planners are told, the sonar, the judge).
    link : the started :class:`mission.moos.link.VehicleLink`, deployed.
    """

    def __init__(self, truth, link: VehicleLink):
        self.truth, self.link = truth, link
        self.terrain = truth.terrain
        self.bathymetry = truth.bathymetry
        self.sonar = truth.sonar
        #: how wrong the current the truth tells may be (the battery guard's risk model)
        self.uncertainty = truth.uncertainty
        self._handed: np.ndarray | None = None  # the samples of the path last handed to the helm

    @property
    def last_seen(self) -> np.ndarray:
        return self.truth.last_seen

    @property
    def update_period_s(self) -> float:
        return self.truth.update_period_s

    def current_belief(self, t: float):
        return self.truth.current_belief(t)

    def start_leg(self) -> None:
        self.truth.start_leg()

    def observe_obstacles(self, t: float, position, heading=None, current=None):
        return self.truth.observe_obstacles(t, position, heading, current)

    # ------------------------------------------------------------------ fly
    def _continues(self, samples: np.ndarray) -> bool:
        """``samples`` is the rest of the path the helm flies: a point in
        front of its own last samples, to the same end."""
        prev, h = self._handed, self.link.current_handover
        n = len(samples) - 1
        return (prev is not None and h is not None and h.kind == "path" and 1 <= n <= len(prev)
                and np.array_equal(prev[-n:], samples[1:]))

    def follow(self, samples, t0: float, speeds=None) -> MoosRun:
        """Fly the path ``samples`` (m, 3) the loop planned from mission time
        ``t0``: handed to the helm, unless it is the rest of the path it flies.
        ``speeds`` (m/s per piece: the energy planners' profile; None: the
        cruise speed) are handed as one speed per path, :func:`handed_speed`
        (the helm's waypoint behaviour flies one speed per update; each LOP-P
        re-plan hands a new one)."""
        S = np.asarray(samples, float)
        if self._continues(S):
            return MoosRun(self.link, self.link.current_handover, S, t0)
        handover = self.link.hand_path(S, t0, handed_speed(S, speeds))
        self._handed = S
        return MoosRun(self.link, handover, S, t0)

    def hold(self, position, t0: float, duration_s: float):
        """Keep station from mission time ``t0`` for ``duration_s`` (s) of the
        vehicle's clock, where the vehicle is when the hold is handed (the
        loop's ``position`` when its clock is the vehicle's); the track flown
        meanwhile."""
        self.link.hand_hold(t0)
        self._handed = None
        t_end, _ = self.link.wait_until(t0 + duration_s, None, t0)
        return self.link.flight(t0, t_end)

    # ------------------------------------------------------------------ judge in the truth
    def judge(self, flight, approach=None) -> dict:
        """The navigation track judged in the truth (:func:`judge_track`); the
        turn it was entered with is in the track itself (``approach`` unused)."""
        return judge_track(self.truth, flight)

    def judge_hold(self, flight) -> dict:
        return judge_track(self.truth, flight)


def replan_roles(record: dict, handovers: list[Handover]) -> dict[int, str]:
    """Which mission decision each path hand-over carried, from the record:
    ``route`` (the first path of a leg of a route TOM-P re-planned), ``path``
    (a LOP-P re-plan kept mid-leg), ``leg`` (the first path of any other
    leg), ``home`` (a leg home after a route cut); hand-over id -> role. A
    plan is matched to the path hand-over made at its mission time (the loop
    hands a path over at the time it planned it)."""
    paths = [h for h in handovers if h.kind == "path"]
    times = np.array([h.t_s for h in paths]) if paths else np.zeros(0)
    roles: dict[int, str] = {}
    prev_plan = 0
    for leg in record.get("legs") or []:
        for j, plan in enumerate(leg.get("plans") or []):
            if j > 0 and not plan.get("kept_new"):
                continue
            role = "path" if j > 0 else "home" if leg.get("abort") else \
                "route" if leg.get("plan", 0) != prev_plan else "leg"
            hit = np.flatnonzero(np.abs(times - float(plan["t_s"])) < 1e-6) if len(times) else []
            for k in hit:
                roles.setdefault(paths[int(k)].ident, role)
        prev_plan = leg.get("plan", prev_plan)
    return roles


def latency_s(handovers: list[Handover]) -> dict:
    """How far the vehicle's clock was ahead of the loop's when a path was
    handed (the planners' wall clock times ``MOOSTimeWarp``): median and max s."""
    lag = [h.posted_s - h.t_s for h in handovers if h.kind == "path"]
    if not lag:
        return {"median": None, "max": None}
    return {"median": float(np.median(lag)), "max": float(np.max(lag))}

