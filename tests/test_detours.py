"""Edges the believed current blocks: timed on a detour round the strong water (mission/detours.py),
the same polyline in the risk model's ensemble times and in LOP-P's warm start."""
import numpy as np
import pytest
import shapely

from mission.detours import segments_clear
from mission.estimates import edge_geometry, estimate_edges
from mission.risk import EnsembleLegTimes, coarse_paths
from models.energy import EnergyModel
from models.ocean import LambVortexField
from models.terrain import Terrain
from models.uncertainty import Uncertainty
from models.vehicle import VehicleLimits, travel_time

#: waypoints: an edge 0-1 of 6 km straight through a vortex, a third waypoint well clear of it (m)
WAYPOINTS = np.array([[0.0, 2000.0, 10.0], [6000.0, 2000.0, 10.0], [3000.0, 5500.0, 10.0]])
#: a Lamb vortex on the edge's middle whose ring (peak 3.25 m/s) outruns the vehicle's 2.5 m/s
VORTEX = LambVortexField(np.array([[3000.0, 2000.0]]), np.array([16000.0]), np.array([500.0]))
#: LOP-P's planned time of the edge 0 -> 1 may be this much faster / slower than the detour's estimate
LOPP_FACTOR = 1.15


def _straight_blocked() -> bool:
    """Whether the straight edge 0 -> 1, as the estimates sample it, is infeasible in VORTEX."""
    g = edge_geometry(WAYPOINTS)
    e = list(zip(g.ii, g.jj)).index((0, 1))
    return not bool(travel_time(g.paths[e][None], VORTEX, 2.5).feasible[0])


def test_an_edge_through_a_vortex_is_timed_on_a_detour_near_lopps_time():
    """The straight edge is infeasible (its estimate was infinite); the estimate is now finite, its
    polyline (the route LOP-P starts from) feasible and clear of the ring, and LOP-P's own plan of the
    leg takes within LOPP_FACTOR of it (measured: estimate 1878 s, LOP-P 1854 s)."""
    from mission.lopp import LOPP, Belief
    from planners.base import Termination

    assert _straight_blocked()
    est = estimate_edges(WAYPOINTS, 2.5, VORTEX, None)
    t = est.times[0, 1]
    assert np.isfinite(t) and np.isfinite(est.times[1, 0])
    route = est.routes[(0, 1)]
    assert np.allclose(route[[0, -1]], WAYPOINTS[[0, 1]])
    assert travel_time(route[None], VORTEX, 2.5).time_s[0] == pytest.approx(t)
    assert np.abs(route[:, 1] - 2000.0).max() > 500.0  # round the ring, not through it
    assert (0, 2) not in est.routes and (2, 0) not in est.routes  # an edge the current does not block: straight
    assert est.geometry.paths[list(zip(est.geometry.ii, est.geometry.jj)).index((0, 1))] is not None
    lopp = LOPP("firefly", budget=Termination(60.0, work=60))
    belief = Belief(VORTEX, None, None)
    prob = lopp.problem(WAYPOINTS[0], WAYPOINTS[1], 0.0, belief, VehicleLimits(), ((-1000, 7000), (-2000, 6000),
                                                                                    (0, 100)), route)
    res = lopp.plan(prob, seed=0, route=route)
    assert res.valid
    assert res.travel_time_s / LOPP_FACTOR <= t <= res.travel_time_s * LOPP_FACTOR


def test_the_risk_model_times_the_detour_so_the_edge_has_a_spread():
    """On the estimate's geometry the ensemble times the detour (its coarse samples, feasible in the
    belief, so the members' ratios are their own, not 1): the detoured edge's member times spread
    (> 1 % of its time). Moved onto the detours, an ensemble keeps the other edges' statistics."""
    est = estimate_edges(WAYPOINTS, 2.5, VORTEX, None)
    u = Uncertainty(members=16, forecast_gain_sigma=0.1, forecast_bias_sigma_m_s=0.02, evolve=False,
                    path_sigma=0.0, mode="forecast", seed=3)
    ens = u.members_of(VORTEX, 0.0)
    e = list(zip(est.geometry.ii, est.geometry.jj)).index((0, 1))
    assert travel_time(coarse_paths(est.geometry.paths[e][None]), VORTEX, 2.5).feasible[0]
    lt = EnsembleLegTimes(est.geometry, est.times, ens, 2.5, 0.0)
    assert np.array_equal(lt._paths[e], coarse_paths(est.routes[(0, 1)][None])[0])  # the polyline LOP-P gets
    _, std = lt.edge_moments()
    assert std[0, 1] > 0.01 * est.times[0, 1] and std[1, 0] > 0.01 * est.times[1, 0]
    # the same ensemble moved onto the detours: only the changed edges' statistics are new
    base = EnsembleLegTimes(edge_geometry(WAYPOINTS), est.times, ens, 2.5, 0.0)
    before = base.edge_moments()[1]
    moved = base.with_geometry(est.geometry, est.times, 0.0)
    after = moved.edge_moments()[1]
    assert after[0, 1] == pytest.approx(std[0, 1]) and after[0, 2] == before[0, 2]
    assert np.isfinite(moved.home([0, 1], 3.0 * est.times[0, 1], 0.001).p_home)


def test_both_estimate_branches_detour_and_keep_clear_of_land():
    """With land south of the edge the detour goes north, clear of land, and north too when the area
    ends south of the edge; the energy branch (an energy model, the speed a decision) detours too and
    gives the edge a finite time and energy."""
    land = shapely.Polygon([(1500, 1700), (4500, 1700), (4500, -1000), (1500, -1000)])
    terrain = Terrain.from_polygons([land], (-1000.0, 7000.0), (-1000.0, 6000.0), resolution_m=25.0,
                                    margin_m=500.0)
    est = estimate_edges(WAYPOINTS, 2.5, VORTEX, terrain)
    assert np.isfinite(est.times[0, 1])
    route = est.routes[(0, 1)]
    assert route[:, 1].max() > 2500.0 and route[:, 1].min() > 1700.0 + 30.0
    assert segments_clear(terrain, route[:-1], route[1:], 30.0).all()
    inside = estimate_edges(WAYPOINTS, 2.5, VORTEX, None, x_range=(-500.0, 6500.0), y_range=(1900.0, 6000.0))
    assert np.isfinite(inside.times[0, 1]) and inside.routes[(0, 1)][:, 1].min() >= 1900.0  # within the area
    v = VehicleLimits(speed_range=(1.0, 2.5), energy=EnergyModel())
    aware = estimate_edges(WAYPOINTS, 2.5, VORTEX, terrain, vehicle=v)
    assert np.isfinite(aware.times[0, 1]) and np.isfinite(aware.energy_wh[0, 1]) and aware.energy_wh[0, 1] > 0
    assert (0, 1) in aware.routes and aware.geometry is not None


def test_an_edge_no_detour_frees_stays_infinite():
    """A vortex far stronger than the vehicle round a waypoint: no push of the edge gets there, so its
    estimate stays infinite (never a made-up time)."""
    strong = LambVortexField(np.array([[6000.0, 2000.0]]), np.array([200000.0]), np.array([2500.0]))
    est = estimate_edges(WAYPOINTS, 2.5, strong, None)
    assert not np.isfinite(est.times[0, 1]) and (0, 1) not in est.routes


def test_the_mission_risk_model_follows_the_estimates_polylines_without_redrawing_its_members():
    """MissionRisk.leg_times in one belief: when TOM-P's estimates move onto detours (a new geometry),
    the edge statistics follow the new polylines and the members stay the ones drawn."""
    from mission.risk_policy import MissionRisk

    u = Uncertainty(members=8, forecast_gain_sigma=0.1, forecast_bias_sigma_m_s=0.02, evolve=False,
                    path_sigma=0.0, mode="forecast", seed=3)
    est = estimate_edges(WAYPOINTS, 2.5, VORTEX, None)
    current = {"geometry": edge_geometry(WAYPOINTS)}  # before the first estimate: the straight polylines
    risk = MissionRisk(u, 0.001, 2.5, lambda: current["geometry"])
    first = risk.leg_times(VORTEX, est.times, 0.0)
    current["geometry"] = est.geometry
    second = risk.leg_times(VORTEX, est.times, 0.0)
    assert second.geometry is est.geometry and second.ensemble is first.ensemble
    assert np.array_equal(second._paths, coarse_paths(est.geometry.paths))
    assert second.edge_moments()[1][0, 1] > 0.01 * est.times[0, 1]


def test_detours_do_not_depend_on_the_batch_they_are_searched_in(monkeypatch):
    """Each edge's detour is its own: searched one edge at a time, the same polylines and times."""
    import mission.detours as detours

    g = edge_geometry(WAYPOINTS)
    together = detours.detour_blocked(g.paths, VORTEX, 2.5, 0.0)
    monkeypatch.setattr(detours, "BATCH", 1)
    alone = detours.detour_blocked(g.paths, VORTEX, 2.5, 0.0)
    assert together[2].sum() == 2  # 0 -> 1 and 1 -> 0
    for a, b in zip(together, alone):
        assert np.array_equal(a, b)


def test_an_edge_through_slow_water_is_timed_on_a_faster_detour_near_lopps_time():
    """A vortex (peak about 2.3 m/s) the vehicle (2.5 m/s) crosses at a crawl in the belief: the edge is
    feasible but slow straight through (3225 s; LOP-P flies round it). Its estimate is a detour's (2013 s
    measured), at most LOPP_FACTOR from LOP-P's own plan of the leg; no estimate is slower than its
    straight polyline, and an edge clear of slow water keeps its straight polyline."""
    from mission.lopp import LOPP, Belief
    from planners.base import Termination

    vortex = LambVortexField(np.array([[3000.0, 2000.0]]), np.array([11500.0]), np.array([500.0]))
    g = edge_geometry(WAYPOINTS)
    straight = travel_time(g.paths, vortex, 2.5)
    assert straight.feasible.all()
    est = estimate_edges(WAYPOINTS, 2.5, vortex, None)
    e = list(zip(g.ii, g.jj)).index((0, 1))
    t = est.times[0, 1]
    assert t < 0.8 * straight.time_s[e] and (0, 1) in est.routes
    assert (est.times[g.ii, g.jj] <= straight.time_s + 1e-9).all()
    assert (0, 2) not in est.routes and est.times[0, 2] == straight.time_s[list(zip(g.ii, g.jj)).index((0, 2))]
    route = est.routes[(0, 1)]
    assert travel_time(route[None], vortex, 2.5).time_s[0] == pytest.approx(t)
    lopp = LOPP("firefly", budget=Termination(60.0, work=60))
    prob = lopp.problem(WAYPOINTS[0], WAYPOINTS[1], 0.0, Belief(vortex, None, None), VehicleLimits(),
                        ((-1000, 7000), (-2000, 6000), (0, 100)), route)
    res = lopp.plan(prob, seed=0, route=route)
    assert res.valid
    assert res.travel_time_s / LOPP_FACTOR <= t <= res.travel_time_s * LOPP_FACTOR


def test_a_member_that_blocks_an_edge_times_it_on_a_detour_not_a_crawl(monkeypatch):
    """A vortex (peak about 2.3 m/s) the vehicle (2.5 m/s) can still cross in the belief, but not in a
    truth about 10 % stronger (the gain 1 sigma up): the members and gain quantiles that block the edge
    time it on a detour in their own current, as LOP-P would fly it, not at the travel-time law's crawl
    (which took up to 26 000 s for the 3225-s edge and put P_home at 0.998 with three times the edge's
    time left). With the detours P_home is above 1 - 0.001, and every member's time of the edge is
    finite and below the crawl's."""
    import mission.detours as detours

    monkeypatch.setattr(detours, "SLOW_FRACTION", 0.0)  # the belief's edge kept straight through the slow water
    vortex = LambVortexField(np.array([[3000.0, 2000.0]]), np.array([11500.0]), np.array([500.0]))
    est = estimate_edges(WAYPOINTS, 2.5, vortex, None)
    t = est.times[0, 1]
    assert np.isfinite(t) and (0, 1) not in est.routes  # the belief flies the straight edge
    u = Uncertainty(members=32, forecast_gain_sigma=0.1, forecast_bias_sigma_m_s=0.02, evolve=False,
                    path_sigma=0.0, mode="forecast", seed=3)
    lt = EnsembleLegTimes(est.geometry, est.times, u.members_of(vortex, 0.0), 2.5, 0.0)
    gain_curve = lt.route_distribution([0, 1])["gain"][1]
    assert gain_curve.max() < 2.0 * t  # no crawl at any gain quantile (it reached 8 x t before)
    assert lt.home([0, 1], 3.0 * t, 0.001).p_home >= 0.999
    e = list(zip(est.geometry.ii, est.geometry.jj)).index((0, 1))
    crawl = np.array([travel_time(lt._paths[e][None], f, 2.5).time_s[0] for f in lt.ensemble.fields])
    member = lt.route_times([0, 1])[:, 0] * travel_time(lt._paths[e][None], vortex, 2.5).time_s[0] / t
    assert np.isfinite(member).all() and (member <= crawl + 1e-6).all()
