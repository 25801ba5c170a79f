"""Leg times as distributions and P_home (mission.risk), and the chance
constraint of TOM-P (mission.chance) on hand-built networks whose leg times
are Gaussian with known quantiles."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats
from scipy.optimize import brentq

from mission.chance import ChanceConstraint
from mission.estimates import edge_geometry, estimate_edges
from mission.risk import GAIN_NODES, EnsembleLegTimes, TabulatedLegTimes, home_estimate
from mission.tomp import TOMP
from models.network import OperationNetwork
from models.ocean import UniformCurrent
from models.uncertainty import Uncertainty
from models.vehicle import straight_uniform_time
from planners import make
from planners.base import RouteProblem, Termination

EPS = 0.001
Z = stats.norm.ppf(1 - EPS)


# ----------------------------------------------------------------------- P_home


def test_home_estimate_of_normal_sums_is_the_normal_probability_and_quantile():
    rng = np.random.default_rng(0)
    S = rng.normal(900.0, 50.0, 4000)
    h = home_estimate(S, 1000.0, EPS, dof=None)
    assert h.p_home == pytest.approx(stats.norm.cdf(2.0), abs=0.005)
    assert h.quantile_s == pytest.approx(900.0 + Z * 50.0, rel=0.01)
    assert not h.ok and home_estimate(S, 1100.0, EPS, dof=None).ok


def test_home_estimate_widens_a_small_ensemble_and_adds_the_path_errors():
    rng = np.random.default_rng(1)
    S = rng.normal(900.0, 20.0, 32)
    t = home_estimate(S, 1e6, EPS, dof=None)
    # the t predictive: centre mean(S), scale std(S) sqrt(1 + 1/K), 31 degrees of freedom
    assert t.quantile_s == pytest.approx(S.mean() + stats.t.ppf(1 - EPS, 31) * S.std(ddof=1) * math.sqrt(33 / 32),
                                         abs=0.6)
    wider = home_estimate(S, 1e6, EPS, extra_var_s2=30.0 ** 2, dof=None)
    assert wider.quantile_s > t.quantile_s + 30.0
    heavy = home_estimate(S, 1e6, EPS)  # the default tail: 6 degrees of freedom
    assert heavy.quantile_s > t.quantile_s


def test_home_estimate_integrates_the_gain_over_its_law():
    """S_k = rho(z_k) X_k with rho(z) = 1 + 0.04 z + 0.01 z^2 and X ~ N(900, 15^2): P(S <= R) is the
    integral of phi(z) Phi((R / rho(z) - 900) / 15)."""
    rng = np.random.default_rng(2)
    K = 4000
    z = rng.standard_normal(K)

    def rho(v):
        return 1.0 + 0.04 * v + 0.01 * v * v

    S = rho(z) * rng.normal(900.0, 15.0, K)
    curve = 900.0 * rho(GAIN_NODES)
    for R in (960.0, 1000.0, 1050.0):
        want = integrate.quad(lambda v: stats.norm.pdf(v) * stats.norm.cdf((R / rho(v) - 900.0) / 15.0), -8, 8)[0]
        got = home_estimate(S, R, EPS, gain=(z, curve), dof=None).p_home
        assert got == pytest.approx(want, abs=0.004)
    # the sums alone (no gain law) miss the skew: their fitted tail is too short
    q_gain = home_estimate(S, 1e6, EPS, gain=(z, curve), dof=None).quantile_s
    q_sums = home_estimate(S, 1e6, EPS, dof=None).quantile_s
    big = rho(rng.standard_normal(400000)) * rng.normal(900.0, 15.0, 400000)
    assert np.mean(big > q_gain) == pytest.approx(EPS, rel=0.35)
    assert np.mean(big > q_sums) > 2 * EPS


def test_members_that_cannot_fly_the_route_cap_p_home():
    S = np.r_[np.full(31, 800.0) + np.arange(31), np.inf]
    h = home_estimate(S, 5000.0, EPS, dof=None)
    assert h.p_home == pytest.approx(31 / 32, abs=1e-6) and math.isinf(h.quantile_s)


# ----------------------------------------------------------------------- leg times in a current


def _network(positions):
    P = np.asarray(positions, float)
    return P, edge_geometry(P, samples=40)


def test_ensemble_leg_times_in_a_uniform_current_are_the_closed_form_per_member():
    """A uniform current and gain errors only: each member's leg is the closed-form straight time in
    m_k times the current, whatever the coarse sampling; a route's legs add up."""
    P, geo = _network([[0, 0, 10], [3000, 500, 10], [4000, 4000, 10], [500, 3500, 10]])
    c = np.array([0.6, -0.3, 0.0])
    B = UniformCurrent(*c)
    est = estimate_edges(P, 2.5, B, geometry=geo)
    u = Uncertainty(members=12, gain_sigma=0.1, bias_sigma_m_s=0.0, forecast_gain_sigma=0.1,
                    forecast_bias_sigma_m_s=0.0, evolve=False, mode="forecast", seed=3)
    ens = u.members_of(B, 0.0)
    lt = EnsembleLegTimes(geo, est.times, ens, 2.5, 0.0)
    seq = [0, 1, 2, 3]
    R = lt.route_times(seq)
    for k in range(12):
        m = ens.multiplier(ens.gain_z[k])
        want = [straight_uniform_time(P[b] - P[a], m * c, 2.5) for a, b in zip(seq[:-1], seq[1:])]
        assert R[k] == pytest.approx(want, rel=1e-6)
    mean, std = lt.edge_moments()
    assert mean[0, 1] == pytest.approx(R[:, 0].mean(), rel=1e-6)
    assert std[0, 1] == pytest.approx(R[:, 0].std(ddof=1), rel=1e-6)


def test_p_home_in_a_uniform_current_with_a_gain_error_is_the_gains_probability():
    """Only a forecast gain error g = 1 + 0.2 z on a uniform head current: the route time is a known
    increasing function of z, so P_home = Phi(z*) with z* the gain quantile that takes exactly R."""
    P, geo = _network([[0, 0, 10], [6000, 0, 10]])
    c = np.array([-0.8, 0.0, 0.0])
    B = UniformCurrent(*c)
    est = estimate_edges(P, 2.5, B, geometry=geo)
    u = Uncertainty(members=32, forecast_gain_sigma=0.2, forecast_bias_sigma_m_s=0.0, evolve=False,
                    path_sigma=0.0, mode="forecast", seed=5)
    lt = EnsembleLegTimes(geo, est.times, u.members_of(B, 0.0), 2.5, 0.0)

    def T(v):
        return straight_uniform_time(P[1] - P[0], (1.0 + 0.2 * v) * c, 2.5)

    for R in (T(1.0), T(2.5), T(3.5)):
        zstar = brentq(lambda v: T(v) - R, -4, 4.5)
        assert lt.home([0, 1], R, EPS).p_home == pytest.approx(stats.norm.cdf(zstar), abs=0.003)


# ----------------------------------------------------------------------- the chance constraint


def _members(K, means, sigmas, rng, common=False):
    """(K, n, n) Gaussian member times: ``means``/``sigmas`` {(i, j): s} (the members' exact mean and
    standard deviation); independent edges, or one common standard normal for all (perfectly correlated)."""
    n = 1 + max(max(e) for e in means)
    M = np.full((K, n, n), np.inf)
    for k in range(K):
        np.fill_diagonal(M[k], 0.0)
    def draw():  # exactly mean 0 and standard deviation 1 over the K members
        x = rng.standard_normal(K)
        return (x - x.mean()) / x.std(ddof=1)

    shared = draw()
    for e, mu in means.items():
        M[:, e[0], e[1]] = mu + sigmas[e] * (shared if common else draw())
    return M


def _solver(spec, W, start=0, end=-1):
    planner = make("route", spec)

    def solve(times, budget):
        prob = RouteProblem(travel_time=times, time_budget_s=budget, start=start, end=end, edge_weight=W)
        return planner.plan(prob, Termination(30.0), seed=1)

    return solve


def _weights(n, w):
    W = np.zeros((n, n))
    for (i, j), v in w.items():
        W[i, j] = W[j, i] = v
    return W


#: route A 0-1-3 (weight 10, 900 +- 56.6 s), route B 0-2-3 (weight 8, 960 +- 7.1 s), direct 0-3 (700 +- 5 s)
_MEANS = {(0, 1): 450.0, (1, 3): 450.0, (0, 2): 480.0, (2, 3): 480.0, (0, 3): 700.0, (1, 2): 900.0, (2, 1): 900.0}
_SIGMAS = {(0, 1): 40.0, (1, 3): 40.0, (0, 2): 5.0, (2, 3): 5.0, (0, 3): 5.0, (1, 2): 5.0, (2, 1): 5.0}
_W = _weights(4, {(0, 1): 10.0, (0, 2): 8.0})


def _analytic_p(seq, R, common=False):
    legs = list(zip(seq[:-1], seq[1:]))
    mu = sum(_MEANS[e] for e in legs)
    sd = sum(_SIGMAS[e] for e in legs) if common else math.sqrt(sum(_SIGMAS[e] ** 2 for e in legs))
    return stats.norm.cdf((R - mu) / sd)


@pytest.mark.parametrize("spec", ["aco", "milp", "greedy"])
def test_chance_constraint_takes_the_safe_route_the_point_estimate_misses(spec):
    """R = 1000 s: A fits its point estimate with a 3 % reserve (900 <= 970) but gets home only with
    P = 0.961; B gets home with P > 0.999999. Today's TOM-P takes A; the chance constraint takes B."""
    rng = np.random.default_rng(7)
    lt = TabulatedLegTimes(_members(4000, _MEANS, _SIGMAS, rng), dof=None)
    R = 1000.0
    chosen = ChanceConstraint(EPS).plan(_solver(spec, _W, end=3), lt, R)
    assert chosen.ok and chosen.result.sequence == [0, 2, 3] and chosen.result.score == 8.0
    assert chosen.home.p_home >= 1 - EPS and _analytic_p([0, 2, 3], R) >= 1 - EPS
    assert chosen.home.quantile_s == pytest.approx(960.0 + Z * math.sqrt(50.0), rel=0.01)
    # today's TOM-P: the point estimates with the 3 % reserve
    net = OperationNetwork(positions=np.zeros((4, 3)), weights=_W, task=_W > 0, start=0, end=3)
    today = TOMP(spec, budget=Termination(30.0)).plan(net, 0, R, (), _Estimates(lt.point), seed=1)
    assert today.sequence == [0, 1, 3] and _analytic_p(today.sequence, R) < 0.97


def test_chance_constraint_tightens_and_plans_again_when_the_check_fails():
    """Perfectly correlated legs: A's sum is 900 +- 30 s, normal quantile 992.7 s, which the equivalent
    (mean + z sigma per leg) finds within R = 1000 s; the exact check's heavier tail (the default t with
    6 degrees of freedom, K = 32) puts A's quantile above 1000 s, so the share is raised and B (weight 8,
    960 +- 4 s) is planned."""
    rng = np.random.default_rng(3)
    sig = {**_SIGMAS, (0, 1): 15.0, (1, 3): 15.0, (0, 2): 2.0, (2, 3): 2.0}
    lt = TabulatedLegTimes(_members(32, _MEANS, sig, rng, common=True))
    cc = ChanceConstraint(EPS, rounds=3)
    chosen = cc.plan(_solver("milp", _W, end=3), lt, 1000.0)
    assert chosen.tried[0][0] == 10.0 and chosen.tried[0][1] < 1 - EPS  # A first, and it failed the check
    assert chosen.rounds >= 2 and chosen.ok and chosen.result.sequence == [0, 2, 3]
    assert cc.share > 1.0  # the next plan starts from the share that worked


def test_chance_constraint_loosens_when_the_legs_errors_cancel():
    """Route C 0-1-2-4 has three independent legs of 300 +- 12 s (sum 900 +- 20.8 s: inside R = 1000 s
    with P > 0.999) and weight 12, but the equivalent with a share of 1 (mean + z sigma per leg) times
    it 1011 s: the share is lowered to what the chosen route needed and C is found."""
    means = {(0, 1): 300.0, (1, 2): 300.0, (2, 4): 300.0, (0, 3): 480.0, (3, 4): 480.0, (0, 4): 700.0,
             (1, 4): 650.0, (2, 3): 900.0, (3, 2): 900.0, (0, 2): 650.0, (1, 3): 900.0, (3, 1): 900.0}
    sig = {e: (12.0 if e in ((0, 1), (1, 2), (2, 4)) else 5.0) for e in means}
    rng = np.random.default_rng(11)
    lt = TabulatedLegTimes(_members(4000, means, sig, rng), dof=None)
    W = _weights(5, {(0, 1): 4.0, (1, 2): 4.0, (2, 4): 4.0, (0, 3): 8.0})
    chosen = ChanceConstraint(EPS, rounds=4).plan(_solver("milp", W, end=4), lt, 1000.0)
    assert chosen.tried[0][0] == 8.0  # B first: C does not fit the share-1 equivalent
    assert chosen.ok and chosen.result.sequence == [0, 1, 2, 4] and chosen.share < 1.0
    assert stats.norm.cdf((1000.0 - 900.0) / math.sqrt(3 * 144.0)) >= 1 - EPS


def test_a_leg_one_plausible_truth_crawls_along_is_left_out_when_no_route_passes():
    """Route A's first leg (weight 10) takes 4050 s instead of about 450 s in one of 32 members (a current
    that nearly stops the vehicle in that truth). With 4000 s left and one search, the search takes A and
    the exact check fails it; before, no route passed and the mission went home with nothing done
    (stress-78008: weight 0 with 9414 s left, after its searches ran out). A last search leaves out the legs
    some member crawls along, and B (weight 8) passes."""
    rng = np.random.default_rng(3)
    members = _members(32, _MEANS, _SIGMAS, rng)
    members[5, 0, 1] = 9.0 * _MEANS[(0, 1)]
    lt = TabulatedLegTimes(members)
    chosen = ChanceConstraint(EPS, rounds=1).plan(_solver("milp", _W, end=3), lt, 4000.0)
    assert chosen.tried[0][0] == 10.0 and chosen.tried[0][1] < 1 - EPS  # A first, failed
    assert chosen.ok and chosen.result.sequence == [0, 2, 3] and chosen.home.p_home >= 1 - EPS
    assert chosen.rounds == 2


def test_a_search_that_finds_no_route_at_a_share_above_one_is_run_again_at_one():
    """A share of 3 passed on from the last plan times the direct way home (700 +- 5 s) at 746 s, over the
    740 s left: the search finds no route, and the mission was cut (stress-80005: 2450 s left at the
    destination). Its exact quantile is 715 s: searched again at a share of 1, it passes."""
    rng = np.random.default_rng(5)
    lt = TabulatedLegTimes(_members(4000, _MEANS, _SIGMAS, rng), dof=None)
    cc = ChanceConstraint(EPS, share=3.0)
    chosen = cc.plan(_solver("milp", _W, end=3), lt, 740.0)
    assert chosen.ok and chosen.result.sequence == [0, 3] and chosen.share == 1.0
    assert chosen.home.quantile_s == pytest.approx(700.0 + Z * 5.0, rel=0.005)


def test_no_route_passes_when_nothing_can_get_home():
    rng = np.random.default_rng(5)
    lt = TabulatedLegTimes(_members(64, _MEANS, _SIGMAS, rng), dof=None)
    chosen = ChanceConstraint(EPS).plan(_solver("greedy", _W, end=3), lt, 690.0)
    assert not chosen.ok and chosen.result is None


class _Estimates:
    """The EdgeEstimates TOMP.plan reads (times, estimator name, routes)."""

    def __init__(self, times):
        self.times = times
        self.estimator = "tabulated"
        self.routes = {}


def test_a_lead_stretch_is_timed_first_and_each_members_legs_start_when_its_previous_one_ends():
    """The rest of the leg in progress (a polyline with LOP-P's planned time) comes first, and each leg
    starts when the one before it ends: in a head current that builds up from 1000 s to 3000 s, each
    member's legs take what the shared law gives them flown one by one from those start times."""
    from models.ocean import GriddedCurrent
    from models.vehicle import travel_time

    P, geo = _network([[0, 0, 10], [3000, 0, 10], [6000, 0, 10]])
    u = np.zeros((3, 1, 2, 2))
    u[2] = -1.0
    fields = [GriddedCurrent(np.array([0.0, t_on, t_on + 2000.0]), np.array([0.0]), np.array([-1e4, 1e4]),
                             np.array([-1e4, 1e4]), u, np.zeros_like(u)) for t_on in (1000.0, 600.0)]
    ens = Uncertainty.for_ensemble(fields).members_of(UniformCurrent(), 0.0)
    est = estimate_edges(P, 2.5, UniformCurrent(), geometry=geo)
    lt = EnsembleLegTimes(geo, est.times, ens, 2.5, 0.0, path_sigma=0.0)
    lead = np.array([[-2000.0, 0.0, 10.0], [0.0, 0.0, 10.0]])
    R = lt.route_times([0, 1, 2], lead=(lead, 800.0))
    assert R.shape == (2, 3)
    for k, f in enumerate(fields):
        t = 0.0
        for col, poly in enumerate([lead] + [geo.paths[list(zip(geo.ii, geo.jj)).index(e)] for e in ((0, 1), (1, 2))]):
            leg = float(travel_time(coarse(poly), f, 2.5, t0=t).time_s)
            assert R[k, col] == pytest.approx(leg, rel=2e-3)
            t += leg
    assert R[1].sum() > R[0].sum() + 100.0  # the current that builds up earlier costs more
    h = lt.home([0, 1, 2], R.sum(axis=1).mean(), EPS, lead=(lead, 800.0))  # at the members' mean: 1 in 2
    assert h.p_home == pytest.approx(0.5, abs=1e-9) and h.mean_s == pytest.approx(R.sum(axis=1).mean(), rel=1e-9)


def coarse(poly):
    from mission.risk import coarse_paths

    return coarse_paths(np.asarray(poly, float)[None])[0]


@pytest.mark.parametrize("args", [["--seeds", "x"], ["--big", "10"], ["--times", "20000"], ["--risk", "0"]])
def test_the_tail_check_refuses_bad_options_before_any_work(args, capsys):
    from comparisons.risk_tail import main

    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("risk_tail:") and err.count("\n") == 1


@pytest.mark.parametrize("spec", ["aco", "milp", "greedy"])
def test_tomp_plans_the_chance_constrained_route_and_states_it(spec):
    """Through TOM-P: the route planner searches the deterministic equivalent, the plan is the safe route B
    with its P_home, the quantile used and K in the record, T_eps the point estimates; without the
    constraint the same planner takes A, and the plan states A's P_home (< 0.97)."""
    rng = np.random.default_rng(7)
    lt = TabulatedLegTimes(_members(4000, _MEANS, _SIGMAS, rng), dof=None)
    net = OperationNetwork(positions=np.zeros((4, 3)), weights=_W, task=_W > 0, start=0, end=3)
    tomp = TOMP(spec, budget=Termination(30.0))
    plan = tomp.plan(net, 0, 1000.0, (), _Estimates(lt.point), seed=1, leg_times=lt, chance=ChanceConstraint(EPS))
    rec = plan.to_record()
    assert plan.valid and plan.sequence == [0, 2, 3] and rec["p_home"] >= 1 - EPS
    assert rec["quantile"] == 1 - EPS and rec["members"] == 4000 and rec["quantile_s"] <= 1000.0
    assert rec["equivalent"].startswith("edge time = mean + ") and rec["search_rounds"] >= 1
    assert plan.t_eps_s == pytest.approx([lt.point[0, 2], lt.point[2, 3]])
    plain = tomp.plan(net, 0, 1000.0, (), _Estimates(lt.point), seed=1, leg_times=lt, risk=EPS)
    assert plain.sequence == [0, 1, 3] and plain.to_record()["p_home"] < 0.97 and plain.search_rounds == 0
    hopeless = tomp.plan(net, 0, 690.0, (), _Estimates(lt.point), seed=1, leg_times=lt, chance=ChanceConstraint(EPS))
    assert not hopeless.valid and "P_home >= 0.999" in hopeless.message


def test_a_route_that_fails_the_check_by_a_hair_still_tightens_the_search():
    """mc-7001 (development seed) at waypoint 20: the route found failed its check with P_home 0.99899, its
    needed share within 0.05 of the share it was found with, and the search stopped: no route, the mission
    cut with 10 207 s left. A failed check now raises the share by at least a step, and B is found."""
    from mission.risk import HomeEstimate

    rng = np.random.default_rng(7)
    lt = TabulatedLegTimes(_members(4000, _MEANS, _SIGMAS, rng), dof=None)
    cc = ChanceConstraint(EPS)
    mean, spread = cc.spreads(lt)

    def check(seq):  # A misses by one second whatever the share; B passes
        a, b = np.asarray(seq[:-1]), np.asarray(seq[1:])
        q = mean[a, b].sum() + cc.share * cc.z * spread[a, b].sum() + (1.0 if seq == [0, 1, 3] else -50.0)
        return HomeEstimate(0.9989 if seq == [0, 1, 3] else 0.99999, q, 0.0, 0.0, 32, EPS, 1000.0)

    cc.share = (1000.0 - 900.0) / (Z * 80.0) * 0.999  # A just fits the first equivalent
    chosen = cc.plan(_solver("milp", _W, end=3), lt, 1000.0, home=check)
    assert chosen.tried[0][0] == 10.0 and chosen.tried[0][1] < 1 - EPS
    assert chosen.ok and chosen.result.sequence == [0, 2, 3] and chosen.tried[1][2] > chosen.tried[0][2] * 1.1


def test_the_leg_in_progress_is_timed_in_every_member_on_lopps_own_samples_wherever_the_vehicle_is():
    """The rest of a detour (LOP-P's 200 samples: 2 km north, 3 km east into a 1.5 m/s head current,
    2 km south), from wherever the vehicle is on it, is timed in each member exactly as the shared law
    times that rest of the path: a rest resampled to 9 points from the vehicle's position moved its
    chords with the vehicle (off by up to 0.8 % here; on a stress world's detour the 0.999 quantile of
    the same rest jumped by hundreds of seconds between checks 10 s apart)."""
    from models.polyline import rest_along
    from models.spline import resample_polyline
    from models.vehicle import travel_time

    P, geo = _network([[0, 0, 10], [3000, 0, 10]])
    B = UniformCurrent(-1.5, 0.0, 0.0)
    est = estimate_edges(P, 2.5, B, geometry=geo)
    u = Uncertainty(members=8, forecast_gain_sigma=0.2, forecast_bias_sigma_m_s=0.0, evolve=False,
                    path_sigma=0.0, mode="forecast", seed=2)
    ens = u.members_of(B, 0.0)
    lt = EnsembleLegTimes(geo, est.times, ens, 2.5, 0.0)
    path = resample_polyline(np.array([[0, 0, 10], [0, 2000, 10], [3000, 2000, 10], [3000, 0, 10.0]]), 200)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    for s in (0.0, 37.0, 62.0, 1111.0, 4000.0):  # m flown along the path
        rest = rest_along(path, s, np.array([np.interp(s, arc, path[:, i]) for i in range(3)]))
        planned = float(travel_time(rest[None], B, 2.5).time_s[0])
        R = lt.route_times([1], lead=(rest, planned))[:, 0]
        assert R == pytest.approx([float(travel_time(rest[None], f, 2.5).time_s[0]) for f in ens.fields], rel=1e-6)


def test_a_measured_vortex_bounds_the_shared_gain_error_and_p_home_integrates_it_below_the_bound():
    """The world measures the whole field with one gain s, and no vortex is ever faster than its field's
    cap: a map whose vortex peaks at 0.8 x the cap, measured with s = 1, means s >= 0.8 (z <= 2), so no
    truth is stronger than 1.25 x the map. The members' gains are stratified and none is above the bound
    (a draw above it is the strongest truth, at it), and on a route into the vortex's head current P_home
    is the normal law's below the bound, Phi(1) with the time at z = 1, and above 0.999 with 1 % more
    than the time of the strongest possible truth (its 0.999 quantile below that; without the bound about
    0.98: the truths beyond it, the vortex held at the cap and the rest of the field stronger still)."""
    from models.ocean import LAMB_PEAK_FACTOR, FrozenField, LambVortexField
    from models.vehicle import travel_time

    r, cap = 800.0, 1.25
    truth = LambVortexField(np.array([[0.0, 900.0]]), np.array([1.0 * 2 * math.pi * r / LAMB_PEAK_FACTOR]),
                            np.array([r]), peak_speed_cap=cap)
    B = FrozenField(truth, 0.0, 1.0, (0.0, 0.0, 0.0))
    u = Uncertainty(members=16, gain_sigma=0.1, bias_sigma_m_s=0.0, evolve=False, path_sigma=0.0, seed=4)
    assert u.gain_z_max(B) == pytest.approx(2.0, abs=1e-9)
    ens = u.members_of(B, 0.0)
    assert ens.gain_z.max() <= 2.0 and np.array_equal(np.sort(np.floor(stats.norm.cdf(ens.gain_z) * 16)),
                                                      np.arange(16))
    P, geo = _network([[1500, 0, 10], [-1500, 0, 10]])  # westward, south of a counter-clockwise vortex
    est = estimate_edges(P, 2.5, B, geometry=geo)
    lt = EnsembleLegTimes(geo, est.times, ens, 2.5, 0.0)
    poly = coarse(geo.paths[list(zip(geo.ii, geo.jj)).index((0, 1))])

    def T(z):  # the route's time in the truth at gain quantile z
        return est.times[0, 1] * float(travel_time(poly[None], ens.at_gain(z), 2.5).time_s[0]
                                       / travel_time(poly[None], B, 2.5).time_s[0])

    assert T(2.0) > T(1.0) + 50.0
    h = lt.home([0, 1], T(2.0) * 1.01, EPS)
    assert h.p_home > 1.0 - EPS and h.quantile_s < T(2.0) * 1.01
    assert lt.home([0, 1], T(1.0), EPS).p_home == pytest.approx(stats.norm.cdf(1.0), abs=0.003)
