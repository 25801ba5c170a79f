"""The battery guard: does the rest of the route still fit what remains?

Three small objects, each replaceable on its own:

- :class:`Endurance` is *what remains*: the vehicle's battery as mission
  time (s). The loop asks it how much is left and whether it is spent; it
  never computes ``time budget - now`` itself. :class:`EnergyEndurance` is
  the battery in Wh (issue 28): it is told about every stretch flown
  (:meth:`EnergyEndurance.spend`, from the loop's flights and fallbacks) and
  counts their energy. Both speak in their own unit (``unit``: "s" or "Wh"):
  the amounts the guard weighs (a path's planned amount, the route's
  estimates, the legs' flown and expected amounts) are in it.
- a *policy* decides whether the rest of a route (:class:`RestOfRoute`: the
  leg in progress as LOP-P planned it, then the legs after it with their
  expected amounts) fits what remains, and how much of it TOM-P may plan for.
  :class:`LearnedReserve` keeps a reserve learned from the legs flown
  (:func:`learned_reserve`) on the expected amounts (in either unit); the
  risk policy (:class:`mission.risk_policy.RiskPolicy`) asks for the
  probability of getting home with it, on time only (a battery in Wh takes
  the learned reserve).
- :class:`BatteryGuard` asks the one question, with the legs flown so far as
  its evidence: *does the rest of this route, with the leg in progress as
  planned, fit what remains?* The loop asks it at every waypoint (the rest of
  the route, as estimated or as LOP-P priced its legs), mid-leg and after a
  safe fallback (the rest of the leg as LOP-P planned it, then a way home
  from its goal: :meth:`BatteryGuard.check_any`, the rest of the route as
  planned or the fastest way home, the vehicle turned only when neither
  fits), and when TOM-P plans a route (the share of what remains it keeps
  back). Its answer is a :class:`Verdict` (fits, the time needed, and the
  policy's probability of getting home where it states one).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, Sequence

import numpy as np

from models.polyline import rest_along

__all__ = ["Endurance", "EnergyEndurance", "LegInProgress", "RestOfRoute", "Verdict", "ReservePolicy",
           "LearnedReserve", "BatteryGuard", "learned_reserve", "SPENT_S_AT_TOP_POWER"]

#: an energy battery is spent when less than this many seconds at the top speed's power remain (s)
SPENT_S_AT_TOP_POWER = 1.0


@dataclass(frozen=True)
class Endurance:
    """The vehicle's battery as mission time: it is spent at ``total_s`` (s)."""

    total_s: float
    #: the unit of what remains and of the amounts the guard weighs
    unit = "s"

    def remaining(self, now: float) -> float:
        """What remains at mission time ``now`` (s)."""
        return self.total_s - now

    def spent(self, now: float) -> bool:
        """Nothing remains at mission time ``now``."""
        return now >= self.total_s

    def runs_out_at(self, now: float) -> float:
        """The mission time (s) at which what remains at ``now`` is spent."""
        return self.total_s

    def spend(self, flight) -> None:
        """A stretch was flown (time is the clock: nothing to count)."""

    def used(self, now: float) -> float:
        """What has been used by mission time ``now``, in the unit (s: the clock)."""
        return now

    @staticmethod
    def amount(path) -> float:
        """A planned path's amount in the unit: its travel time (s)."""
        return float(path.travel_time_s)

    @staticmethod
    def costs(estimates):
        """TOM-P's edge estimates in the unit: their times (N, N) s."""
        return estimates.times


class EnergyEndurance:
    """The vehicle's battery in watt-hours (issue 28): ``capacity_wh`` less the
    energy of every stretch flown (:meth:`spend`, at the flight's speeds by
    ``model``, :class:`models.energy.EnergyModel`); ``cruise_speed`` is what a
    flight without speeds flew at, ``top_speed`` bounds how fast it can drain
    (m/s)."""

    unit = "Wh"

    def __init__(self, capacity_wh: float, model, cruise_speed: float, top_speed: float):
        self.capacity_wh = float(capacity_wh)
        self.model = model
        self.cruise_speed = float(cruise_speed)
        self.top_power_w = float(model.power_w(max(top_speed, cruise_speed)))
        #: the energy drawn so far, Wh
        self.used_wh = 0.0

    def remaining(self, now: float) -> float:
        """What remains (Wh)."""
        return self.capacity_wh - self.used_wh

    def spent(self, now: float) -> bool:
        """Less than :data:`SPENT_S_AT_TOP_POWER` at the top speed's power remains."""
        return self.remaining(now) * 3600.0 <= SPENT_S_AT_TOP_POWER * self.top_power_w

    def runs_out_at(self, now: float) -> float:
        """The earliest mission time (s) what remains can be spent: at the top speed's power."""
        return now + max(self.remaining(now), 0.0) * 3600.0 / self.top_power_w

    def spend(self, flight) -> None:
        """A stretch was flown (:class:`mission.world.Flight`): its energy is drawn."""
        self.used_wh += flight.energy_j(self.model, self.cruise_speed) / 3600.0

    def used(self, now: float) -> float:
        """The energy drawn so far (Wh)."""
        return self.used_wh

    @staticmethod
    def amount(path) -> float:
        """A planned path's energy (Wh)."""
        return float(path.energy_wh)

    @staticmethod
    def costs(estimates):
        """TOM-P's edge estimates in the unit: their energies (N, N) Wh."""
        return estimates.energy_wh


@dataclass(frozen=True, eq=False)
class LegInProgress:
    """The leg the vehicle is flying: ``rest_s``, LOP-P's planned time of the
    rest of it; ``elapsed_s`` the time it has flown of it, against
    ``planned_elapsed_s``, the planned time of the stretch flown (s; on an
    energy battery, these amounts are in its unit, Wh).
    ``path`` (m, 3) m: the path it follows (None: not known), of which it has
    flown ``flown_m`` (m) and is at ``position`` (3,) m."""

    rest_s: float
    elapsed_s: float = 0.0
    planned_elapsed_s: float = 0.0
    path: np.ndarray | None = None
    flown_m: float = 0.0
    position: np.ndarray | None = None

    def rest_path(self) -> np.ndarray | None:
        """The rest of the path from where the vehicle is (m, 3) m, or None."""
        if self.path is None:
            return None
        return rest_along(self.path, self.flown_m, self.path[0] if self.position is None else self.position)


@dataclass(frozen=True, eq=False)
class RestOfRoute:
    """What the vehicle still has to fly to get home: the leg in progress
    (None at a waypoint), then the legs ``edges`` ((i, j), 0-based
    waypoints) with their expected times ``times_s`` (s: T_eps, or LOP-P's
    prices; on an energy battery their amounts in its unit, Wh), each estimated in the current field ``estimated_in`` (the
    belief of that moment; empty: all in the belief now)."""

    leg: LegInProgress | None = None
    edges: tuple = ()
    times_s: tuple = ()
    estimated_in: tuple = ()

    @property
    def need_s(self) -> float:
        """The expected time of it all (s; on an energy battery its energy, Wh)."""
        return (0.0 if self.leg is None else float(self.leg.rest_s)) + float(sum(self.times_s))


@dataclass(frozen=True)
class Verdict:
    """The guard's answer: ``fits``; ``need_s`` the expected time of the rest
    (s); ``home`` the policy's probability of getting home with it
    (:class:`mission.risk.HomeEstimate`; None for a policy that states none)."""

    fits: bool
    need_s: float
    home: Any = None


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
    order = np.argsort(ratio, kind="stable")  # (ties by index: an unstable sort orders them by the CPU)
    cum = np.cumsum(w[order]) / w.sum()
    q = float(ratio[order][min(int(np.searchsorted(cum, quantile)), len(ratio) - 1)])
    return float(min(max(floor, q - 1.0), cap))


class ReservePolicy(Protocol):
    """How the guard judges the rest of a route against what remains, given
    the legs flown (``flown``: [(T_path s, T_eps s)], or with ``evidence =
    "map"`` each leg's stretch in the map it ended in, see
    :meth:`BatteryGuard.record_leg`)."""

    #: what a flown leg is judged by: "estimate" (T_path against T_eps) or "map"
    evidence: ClassVar[str]

    def reserve(self, flown: Sequence[tuple[float, float]], leg: LegInProgress | None = None) -> float:
        """The reserve kept (a share of the expected time), for the record."""

    def check(self, rest: RestOfRoute, remaining: float, now: float, flown) -> Verdict:
        """Whether ``rest`` fits ``remaining`` (s) at mission time ``now`` (s)."""

    def route_share(self, flown) -> float:
        """The share of what remains TOM-P keeps back when it plans a route."""

    def terms(self, flown) -> str:
        """What the policy keeps, in words (for the record's reasons)."""

    def time_factor(self, flown) -> float:
        """The factor TOM-P's expected times are taken at (1: as estimated)."""


@dataclass(frozen=True)
class LearnedReserve:
    """Today's policy: an expected time fits when it does with a reserve
    learned from the legs flown (:func:`learned_reserve` of their T_path /
    T_eps, at least ``floor``, the ``quantile`` of the ratios); a leg in
    progress counts once it has flown ``min_progress_s`` of planned time."""

    floor: float
    quantile: float
    min_progress_s: float = 120.0
    #: each flown leg judged against its T_eps (:meth:`BatteryGuard.record_leg`)
    evidence: ClassVar[str] = "estimate"

    def reserve(self, flown, leg: LegInProgress | None = None) -> float:
        trusted = leg is not None and leg.planned_elapsed_s >= self.min_progress_s
        legs = list(flown) + ([(leg.elapsed_s, leg.planned_elapsed_s)] if trusted else [])
        tp, te = zip(*legs) if legs else ((), ())
        return learned_reserve(tp, te, self.floor, self.quantile)

    def check(self, rest: RestOfRoute, remaining: float, now: float, flown) -> Verdict:
        need = rest.need_s
        return Verdict(need * (1.0 + self.reserve(flown, rest.leg)) <= remaining, need)

    def route_share(self, flown) -> float:
        res = self.reserve(flown)
        return res / (1.0 + res)  # the route fits remaining / (1 + reserve)

    def terms(self, flown) -> str:
        return f"a {100 * self.reserve(flown):.0f} % reserve"

    def time_factor(self, flown) -> float:
        return 1.0  # the reserve is the margin


def _likelier(a: Verdict, b: Verdict) -> bool:
    """Verdict ``a`` is likelier home than ``b``: a higher P_home, or without one a smaller need."""
    if a.home is not None and b.home is not None:
        return a.home.p_home > b.home.p_home
    return a.need_s < b.need_s


class BatteryGuard:
    """Keeps the destination reachable: asks ``policy`` whether the rest of a
    route fits what ``endurance`` has left, with the legs flown as planned
    (:meth:`record_leg`) as its evidence."""

    def __init__(self, policy: ReservePolicy, endurance: Endurance):
        self.policy = policy
        self.endurance = endurance
        #: (T_path s, T_eps s) of the legs flown as planned
        self.flown: list[tuple[float, float]] = []
        self._last_way: tuple = ()  # the edges of the way home that fitted last mid-leg (asked first)

    def check(self, rest: RestOfRoute, now: float) -> Verdict:
        """The guard's one question: does the rest of this route, with the
        leg in progress as planned, fit what remains at mission time ``now``?
        ``rest.leg``: the leg being flown (None at a waypoint); ``rest.edges``:
        the legs after it (at a waypoint the rest of the route; mid-leg, the
        way home from the leg's goal)."""
        return self.policy.check(rest, self.endurance.remaining(now), now, self.flown)

    def fits(self, rest: RestOfRoute, now: float) -> bool:
        """:meth:`check`'s answer alone."""
        return self.check(rest, now).fits

    def check_any(self, leg: LegInProgress, ways: Sequence[RestOfRoute], now: float) -> Verdict:
        """Mid-leg: the leg in progress ``leg``, then any of ``ways`` (ways
        home from the leg's goal: the rest of the route as planned, the
        fastest way home; their ``leg`` is ignored), fits what remains at
        mission time ``now``. The vehicle flies on while one way fits; the
        verdict is the first that fits (the way that fitted last is asked
        first), else the one most likely home (the least need where the
        policy states no probability)."""
        ways = sorted(ways, key=lambda w: w.edges != self._last_way)  # (a stable sort: the rest keep their order)
        worst = None
        for way in ways:
            verdict = self.check(RestOfRoute(leg, way.edges, way.times_s, way.estimated_in), now)
            if verdict.fits:
                self._last_way = way.edges
                return verdict
            if worst is None or _likelier(verdict, worst):
                worst = verdict
        return worst if worst is not None else self.check(RestOfRoute(leg), now)

    def reserve(self) -> float:
        """The reserve the policy keeps now, from the legs flown (the record's ``reserves``)."""
        return self.policy.reserve(self.flown)

    def route_share(self) -> float:
        """The share of what remains that TOM-P keeps back for the next route."""
        return self.policy.route_share(self.flown)

    def terms(self) -> str:
        """What the guard keeps now, in words ("a 3 % reserve", "P_home >= 0.999")."""
        return self.policy.terms(self.flown)

    def time_factor(self) -> float:
        """The factor on the expected times the policy takes from the legs flown (1: as estimated)."""
        return self.policy.time_factor(self.flown)

    def record_leg(self, t_path_s: float, t_eps_s: float, stretch: tuple[float, float] | None = None) -> None:
        """A leg flown as planned: its time T_path against its expectation T_eps
        (s). ``stretch``: (flown, planned) s of the stretch flown since its path
        was first planned in the map it ended in (:meth:`mission.leg.LegFlight.stretch`),
        the evidence instead of (T_path, T_eps) for a policy that judges its
        model in the map the vehicle flew in (``evidence = "map"``: the risk
        policy); the learned reserve keeps judging T_eps."""
        judged_in_map = stretch is not None and self.policy.evidence == "map"
        self.flown.append((float(stretch[0]), float(stretch[1])) if judged_in_map else (t_path_s, t_eps_s))
