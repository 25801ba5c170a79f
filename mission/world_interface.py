"""What the mission loop asks of the world it flies in.

The loop of :mod:`mission.synchron` talks to its world through these two
protocols only: it flies a path until the next event or time, it observes
(the current it is told and a sonar sweep), and it has each flown stretch
judged in the truth. :class:`mission.world.World`, the simulated world,
implements them; a bridge to a real vehicle (its position from the
navigation, the helm flying the path) can implement them too.

Frames and units as everywhere: metres (x east, y north, z depth down),
seconds of mission time, m/s.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from mission.world import Flight

__all__ = ["MissionWorld", "PathRun"]


class PathRun(Protocol):
    """A path being flown (:meth:`MissionWorld.follow`)."""

    #: the path's end was reached
    finished: bool
    #: where the vehicle is (3,) m and the mission time (s) after the last stretch flown
    position: np.ndarray
    t: float

    def advance(self, t_stop: float) -> "Flight":
        """Fly on until mission time ``t_stop`` (s) or the path's end, whichever
        comes first; the stretch flown (its samples and arrival times)."""

    def heading(self) -> np.ndarray:
        """The track's horizontal direction (2,) where the vehicle is (zero: none)."""


class MissionWorld(Protocol):
    """The world one mission flies in."""

    #: the map (land, coast) and the sea floor the vehicle knows (the planners' belief shares them)
    terrain: object
    bathymetry: object
    #: the forward-looking sonar (its ``sweep_period_s``: the time between two sweeps along a leg)
    sonar: object
    #: which obstacles the last sweep saw (K,) bool
    last_seen: np.ndarray
    #: how wrong the current it tells may be (models.uncertainty.Uncertainty): the battery guard's risk model
    uncertainty: object

    @property
    def update_period_s(self) -> float:
        """The period (s) of the world's own updates (inf: a steady world)."""

    # -- observe
    def current_belief(self, t: float):
        """The current field the planners use from time t until the next update."""

    def start_leg(self) -> None:
        """A new leg begins (the sonar's sightings of the last leg no longer count as seen)."""

    def observe_obstacles(self, t: float, position, heading=None, current=None):
        """A sonar sweep at time t from ``position`` along ``heading`` (None: all
        round): (the obstacles the planners believe, the indices of those that
        call for a re-plan: newly seen or outside their belief)."""

    # -- fly
    def follow(self, samples: np.ndarray, t0: float, speeds=None) -> PathRun:
        """Start flying the path ``samples`` (m, 3) from mission time t0 at the
        through-water ``speeds`` (m/s per piece; None: the cruise speed)."""

    def hold(self, position, t0: float, duration_s: float) -> "Flight":
        """Hold station at ``position`` from t0 for ``duration_s`` (what was
        flown; its ``speeds``: the through-water speed that held station)."""

    # -- judge in the truth
    def judge(self, flight: "Flight", approach=None) -> dict:
        """Safety of a flown track in the truth (violations, ``land_hits``,
        ``obstacle_hits``, smallest clearances); ``approach``: (ground velocity
        m/s, straight run m) with which the track was entered."""

    def judge_hold(self, flight: "Flight") -> dict:
        """Safety of a hold in the truth, the same keys as :meth:`judge`."""
