"""The battery guard's risk policy: the probability of getting home, re-checked as the mission runs.

:class:`MissionRisk` is one mission's risk model: the belief's error model
(:class:`models.uncertainty.Uncertainty`), eps, the vehicle's speed and the
edges' polylines (TOM-P's). For each new belief (a world update: a new
current map) it draws the K plausible truths once, from a stream of their
own, and keeps the edges' statistics (:class:`mission.risk.EnsembleLegTimes`)
for every plan made in that belief (:meth:`MissionRisk.leg_times`).
:meth:`MissionRisk.home` is P_home of a rest of route
(:class:`mission.guard.RestOfRoute`): the rest of the leg in progress along
LOP-P's path with LOP-P's planned time, then the legs after it along their
polylines with their expected times (T_eps, or LOP-P's prices, carried into
the current belief when they were estimated in an earlier one), each
member's legs flown one after the other from now.

:class:`RiskPolicy` is the guard's policy (:class:`mission.guard.ReservePolicy`):
the rest fits when P_home >= 1 - eps. It estimates P_home afresh at every
waypoint, after a fallback, at a new belief and on a new path; between those,
while the vehicle flies the same path in the same belief, it carries the last
estimate of each way home after the leg forward: the (1 - eps) quantile of the rest, less the planned time
flown since, against what remains. A vehicle that keeps to its plan keeps its
margin, one that falls behind loses it; a margin that would be lost is
estimated afresh before the vehicle is turned home. TOM-P keeps nothing back
(:meth:`RiskPolicy.route_share` is 0): the chance constraint is its reserve.

The model is checked against the legs flown (:func:`evidence_factor`): when
the legs' times say, beyond the noise the model expects of them, that its
times run short (a current the model does not foresee), the rest's expected
times are scaled up by what they say, and TOM-P plans with them too
(:meth:`RiskPolicy.time_factor`). A model that is right leaves the factor at 1.
Each leg is judged in the map it was flown in (``RiskPolicy.evidence =
"map"``: :meth:`mission.leg.LegFlight.stretch`): the time flown since its
path was first planned in the map of its end, against LOP-P's planned time
then. Judged against its T_eps instead, a leg that met a current the map of
its start got wrong, corrected by a world update on the way, or whose first
path went round an obstacle, scaled every later leg as if every map would be
as wrong: on ``mission-montecarlo`` seed 65000 a 689-s leg flown in 1857 s
through two world updates (its last 188 s as planned in the last map), then
a 134-s edge whose first path was a 2.4-km loop, took every expected time
1.66 and then 1.89 times longer, and the routes were cut to weight 33 (the
fixed reserve: 42) with 1941 s of battery left; judged in their maps, 48.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from mission.guard import RestOfRoute, Verdict
from mission.risk import EnsembleLegTimes, HomeEstimate
from models.linalg import weighted_sum

__all__ = ["MissionRisk", "RiskPolicy", "evidence_factor", "LEG_NOISE"]

#: the relative error of one flown leg's time against its expected time that the model expects (the
#: members' spread of a leg, median 1.6-2.2 %, and the path's against the edge's polyline, robust spread
#: 1.2-2.5 %, on the development worlds: docs/risk.md)
LEG_NOISE = 0.035


def evidence_factor(flown, noise: float = LEG_NOISE, min_leg_s: float = 120.0, z: float = 2.0) -> float:
    """What the legs flown (``flown``: [(flown s, expected s)]; the risk
    guard's: each leg's stretch in the map it ended in,
    :meth:`mission.leg.LegFlight.stretch`) say of the expected times:
    ``exp(b)``, with ``b`` the legs' mean log overrun ``ln(flown /
    expected)`` weighted by the expected time, when it exceeds ``z`` times
    its standard error under the model (each leg's log time off by
    ``noise``, independently: ``noise sqrt(sum w^2) / sum w``); else 1 (the
    model stands). Legs shorter than ``min_leg_s`` say too little to count."""
    legs = [(tp, te) for tp, te in flown if np.isfinite(tp) and np.isfinite(te) and te >= min_leg_s and tp > 0]
    if not legs:
        return 1.0
    from models import det_numpy  # (numba: loaded when the evidence is first weighed)

    tp, w = (np.array(v, float) for v in zip(*legs))
    b = weighted_sum(w, det_numpy.log(tp / w)) / float(w.sum())  # (numpy's log rounds by the CPU)
    se = noise * math.sqrt(weighted_sum(w, w)) / float(w.sum())
    return det_numpy.exp(b) if b > z * se else 1.0


class MissionRisk:
    """One mission's risk model (see the module docstring).

    uncertainty : the belief's error model.  risk : eps.  speed : V, m/s.
    terrain, area, clearance_m : the map, the mission area ((x0, x1), (y0, y1)) m and the clearance from land
        (m) of the detours a member flies round water it blocks.
    geometry : returns the edges' polylines (:class:`mission.estimates.EdgeGeometry`), those the
        point estimates are of (the estimates' own, detours round strong water included).
    """

    def __init__(self, uncertainty, risk: float, speed: float, geometry: Callable, terrain=None, area=None,
                 clearance_m: float = 30.0):
        self.uncertainty = uncertainty
        #: where a member's detours round water it blocks may go (:class:`mission.risk.EnsembleLegTimes`)
        self.detour_bounds = {"terrain": terrain, "area": area, "clearance_m": float(clearance_m)}
        self.risk = float(risk)
        self.speed = float(speed)
        self._geometry = geometry
        self._belief = None  # the belief of the last ensemble drawn
        self._base: EnsembleLegTimes | None = None
        self._streams = 0  # ensembles drawn: each belief's members come from a stream of their own
        #: CPU time (s) of the guard's estimates (TOM-P's plans count theirs in the plan)
        self.cpu_s = 0.0

    @property
    def members(self) -> int:
        """K."""
        return int(self.uncertainty.members)

    def leg_times(self, belief, point, now: float) -> EnsembleLegTimes:
        """The edges' time distributions in ``belief`` at mission time ``now``
        (s), with the point estimates ``point`` (n, n) s: the members drawn
        and the edge statistics computed once per belief (again for the
        edges whose polylines the geometry changed: detours round strong
        water, :meth:`mission.risk.EnsembleLegTimes.with_geometry`)."""
        geometry = self._geometry()
        if belief is not self._belief or self._base is None:
            ensemble = self.uncertainty.members_of(belief, now, self._streams)
            self._streams += 1
            self._base = EnsembleLegTimes(geometry, point, ensemble, self.speed, now, **self.detour_bounds)
            self._belief = belief
        elif geometry is not self._base.geometry:
            self._base = self._base.with_geometry(geometry, point, now)
        return self._base.at(point, now)

    def home(self, rest: RestOfRoute, remaining_s: float, now: float, belief, point) -> HomeEstimate:
        """P_home of ``rest`` with ``remaining_s`` (s) left at mission time
        ``now`` in ``belief`` (``point``: the point estimates of the edges)."""
        lt = self.leg_times(belief, point, now)
        lead = None
        if rest.leg is not None and rest.leg.rest_s > 0:
            poly = rest.leg.rest_path()
            if poly is not None and len(poly) >= 2 and np.linalg.norm(poly[-1] - poly[0]) > 0:
                lead = (poly, float(rest.leg.rest_s))
        seq = [rest.edges[0][0]] + [j for _, j in rest.edges] if rest.edges else []
        if lead is None and not rest.edges:  # nothing left to fly
            return HomeEstimate(float(remaining_s >= 0), 0.0, 0.0, 0.0, lt.K, self.risk, float(remaining_s))
        return lt.home(seq, remaining_s, self.risk, t0=now, lead=lead, times=rest.times_s,
                       estimated_in=rest.estimated_in or None)


@dataclass(frozen=True, eq=False)
class _Carried:
    """The last fresh estimate mid-leg: for what (belief, path, legs after
    it), its quantile (s), the planned rest of the leg then (s), the estimate."""

    belief: object
    path: object
    edges: tuple
    times_s: tuple
    quantile_s: float
    rest_s: float
    home: HomeEstimate

    def holds_for(self, belief, rest: RestOfRoute) -> bool:
        return (self.belief is belief and self.path is rest.leg.path and self.edges == rest.edges
                and self.times_s == rest.times_s)


class RiskPolicy:
    """The battery guard's policy with a stated risk (see the module
    docstring): the rest of a route fits when its P_home is at least
    ``1 - model.risk``. ``belief`` returns the planners' current now,
    ``point`` TOM-P's point estimates of the edges (n, n) s."""

    #: the legs' evidence: each judged in the map it was flown in (:meth:`mission.guard.BatteryGuard.record_leg`)
    evidence = "map"

    def __init__(self, model: MissionRisk, belief: Callable, point: Callable):
        self.model = model
        self._belief = belief
        self._point = point
        #: the last fresh estimate mid-leg of each way home (its edges) after the leg in progress
        self._carried: dict[tuple, _Carried] = {}

    def reserve(self, flown, leg=None) -> float:
        """No reserve share: the risk is priced (the record's ``reserves`` hold 0)."""
        return 0.0

    def route_share(self, flown) -> float:
        """TOM-P plans for all that remains: the chance constraint is its reserve."""
        return 0.0

    def terms(self, flown) -> str:
        """What the policy keeps, in words."""
        f = self.time_factor(flown)
        scaled = f" on expected times scaled by {f:.2f} (the legs flown)" if f > 1.0 else ""
        return f"P_home >= {1.0 - self.model.risk:g}{scaled}"

    def time_factor(self, flown) -> float:
        """The factor on the expected times that the legs flown call for (:func:`evidence_factor`)."""
        return evidence_factor(flown)

    def check(self, rest: RestOfRoute, remaining: float, now: float, flown) -> Verdict:
        """P_home of ``rest`` against ``1 - eps`` (carried forward mid-leg, see the module docstring)."""
        belief = self._belief()
        f = self.time_factor(flown)
        if f != 1.0:
            leg = rest.leg if rest.leg is None else replace(rest.leg, rest_s=rest.leg.rest_s * f)
            rest = replace(rest, leg=leg, times_s=tuple(t * f for t in rest.times_s))
        c = None if rest.leg is None else self._carried.get(rest.edges)
        if c is not None and c.holds_for(belief, rest):
            if c.quantile_s - (c.rest_s - rest.leg.rest_s) <= remaining:
                return Verdict(True, rest.need_s, c.home)
        cpu0 = time.process_time()
        home = self.model.home(rest, remaining, now, belief, self._point())
        self.model.cpu_s += time.process_time() - cpu0
        if rest.leg is not None:
            if any(k.path is not rest.leg.path for k in self._carried.values()):
                self._carried = {}  # a new path: the estimates of the old one say nothing of it
            self._carried[rest.edges] = _Carried(belief, rest.leg.path, rest.edges, rest.times_s, home.quantile_s,
                                                 float(rest.leg.rest_s), home)
        return Verdict(home.ok, rest.need_s, home)
