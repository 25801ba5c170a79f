"""The paper's path planner: the firefly algorithm over B-spline control points
(section 3.2, eq. 21-23, Fig. 6), with on-line re-planning from a warm start
(Fig. 3).

A firefly is one candidate path: a clamped cubic B-spline from the start to
the goal whose interior control points are the decision variables (start and
goal are fixed). Each firefly has its own number of control points, 5 to 8
(the paper's "set to alter between 5 to 8 points"). Its brightness is minus
the eq. 15 cost: travel time by the shared travel-time law plus the weighted
violations (kinodynamic limits, coast, obstacles with their uncertainty),
all from the one shared :func:`planners.path.evaluation.evaluate_paths`,
called once per iteration for the whole population.

Coordinates are normalised by the search box (``u = (x - lo) / (hi - lo)``,
each axis in [0, 1]); the distance ``L_ij`` of eq. 21 and the light
absorption ``exp(-epsilon L^2)`` of eq. 22 act on these normalised
coordinates, so ``epsilon = 1`` means the same on any box. Fireflies with
different control-point counts meet in the attracted firefly's space: firefly
j is re-fitted onto firefly i's basis by a fixed least-squares map before
``L_ij`` and the move are computed.

One iteration (all pairwise attractions as array operations):

    beta_ij = beta0 exp(-epsilon L_ij^2) [cost_j < cost_i]
    x_i <- x_i + sum_j beta_ij (x_j - x_i) / max(1, #brighter than i) + alpha_t (rand - 1/2)
    alpha_t = alpha0 kappa^t

i.e. eq. 22/23 with the moves towards every brighter firefly averaged
instead of applied one after the other (the sequential loop of Fig. 6 is not
vectorisable; summing them un-averaged would overshoot by up to 79 x beta0).
The brightest firefly has no brighter one; it takes the random step only if
that makes it brighter (a small elitist tweak, so the swarm's attractor
never gets worse). The best path ever seen is returned.

Initialisation: the fields have several local optima (vortices, obstacles,
the box's rim), so bending the straight line is not enough. Each count's
fireflies are chosen from ``init_pool`` times as many candidates, judged in
one call: the straight line, bows left and right at offsets up to the box's
reach with their peak anywhere along the leg, S-curves, paths through one or
two via points in the box or near its edges, and eq. 10's uniform control
points; half of the places go to the best candidates, half to random ones.

Warm start (on-line re-planning, Fig. 3): the old path's remainder from the
vehicle's position (``problem.start``) is re-fitted onto every control-point
count and seeds a share of the population; the result is never worse than
that remainder re-evaluated on the new problem (if the search does not beat
it, the remainder itself is returned and the message says so).

The through-water speed (issue 28): where the vehicle has a speed range,
each firefly also carries ``speed_knots`` speeds (box units over the range),
a piecewise-linear profile along the path, judged with its geometry by the
shared evaluation (the problem's objective: time, energy or a weighted sum).
The speed genes move by the same rules in their own space (eq. 22/23 with
their own distances and random step, drawn after the control points' moves,
so a fixed-speed search draws exactly the numbers it did before; fixed-order
products, :mod:`models.linalg`). The answer's speeds are then polished for
its geometry (:func:`planners.path.evaluation.best_speeds`, never worse than
the genes' profile).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from models import det_numpy, linalg
from models.spline import basis_matrix
from planners.base import (
    Param,
    PathPlannerBase,
    PathProblem,
    PathResult,
    Status,
    better,
)
from planners.path._compiled_firefly import (
    firefly_iteration,
    sampling_bands,
    sampling_windows,
    spline_samples,
)
from planners.path.candidates import (
    heading_pin,
    path_family,
    pin_start_heading,
    search_box,
)
from planners.path.evaluation import evaluate_paths, path_result
from planners.path.infeasibility import labelled_if_evidently_infeasible
from planners.path.kinematics_stats import kinematics_stats
from planners.path.speed_profile import knot_profile, knot_weights
from planners.path.warm_start import fit_control_points, warm_start_candidate
from planners.problems import path_rank

__all__ = ["FireflyPlanner"]


@lru_cache(maxsize=64)
def _refit_matrix(n_to: int, n_from: int, n_fit: int = 64) -> np.ndarray:
    """(n_to, n_from) linear map of control points: the n_to-point spline that
    best fits (least squares on n_fit common parameter values) the n_from-point
    spline, with the same first and last control points (a fixed-order least
    squares: the same bits on every CPU)."""
    if n_to == n_from:
        return np.eye(n_to)
    Bt = basis_matrix(n_to, n_fit)
    Bf = basis_matrix(n_from, n_fit)
    ends = np.zeros((n_fit, n_from))
    ends[:, 0] = Bt[:, 0]
    ends[:, -1] = Bt[:, -1]
    Q = np.zeros((n_to, n_from))
    Q[0, 0] = 1.0
    Q[-1, -1] = 1.0
    Q[1:-1] = linalg.lstsq(Bt[:, 1:-1], Bf - ends)
    return Q


@lru_cache(maxsize=16)
def _kernel_tables(n_lo: int, n_hi: int, m: int):
    """The compiled iteration's constant tables for counts n_lo..n_hi and m
    samples per path: the re-fit maps (N, N, n_hi, n_hi), the sampling bases
    (N, m, n_hi), their non-zero bands (N, m) and four-column windows
    (planners.path._compiled_firefly.sampling_windows)."""
    N = n_hi - n_lo + 1
    refit = np.zeros((N, N, n_hi, n_hi))
    basis = np.zeros((N, m, n_hi))
    for a, n_to in enumerate(range(n_lo, n_hi + 1)):
        basis[a, :, :n_to] = basis_matrix(n_to, m)
        for b, n_from in enumerate(range(n_lo, n_hi + 1)):
            refit[a, b, :n_to, :n_from] = _refit_matrix(n_to, n_from)
    first, last = sampling_bands(basis)
    window, weights, windowed = sampling_windows(basis, first, last)
    for arr in (refit, basis, first, last, window, weights, windowed):
        arr.setflags(write=False)
    return refit, basis, first, last, window, weights, windowed


def spline_points(ctrl: np.ndarray, m: int) -> np.ndarray:
    """Samples (M, m, 3) m of the splines ``ctrl`` (M, n, 3) m, by the compiled
    iteration's basis products (the same bits as its moves' samples)."""
    C = np.ascontiguousarray(ctrl, float)
    n = C.shape[1]
    _, basis, first, last, window, weights, windowed = _kernel_tables(n, n, m)
    out = np.empty((C.shape[0], m, 3))
    spline_samples(C, basis[0], first[0], last[0], window[0], weights[0], windowed[0], out)
    return out


@dataclass
class _Swarm:
    """The search's state between iterations: the population ``X`` (P, n_max, 3)
    in box units (``lo + X * span`` in m; firefly i uses its first
    ``counts[i]`` rows; the fireflies ordered by count), its costs (s) and
    validity, the best firefly ever seen (``{"cost", "valid", "ctrl"}``), the
    record (best cost per iteration, population statistics, paths evaluated,
    iterations done) and the frame (box corner ``lo`` and ``span`` m, samples
    per path ``m``; ``pin``: the start-heading pin's arguments of the
    compiled iteration, :func:`planners.path.candidates.heading_pin`)."""

    lo: np.ndarray
    span: np.ndarray
    m: int
    X: np.ndarray
    counts: np.ndarray
    pin: tuple
    cost: np.ndarray
    valid: np.ndarray
    best: dict
    history: list
    evaluations: int
    stats: dict = field(default_factory=dict)
    done: int = 0
    #: (P, speed_knots) the speed genes in box units over the speed range, global order; None: a fixed speed
    knots: np.ndarray | None = None


class FireflyPlanner(PathPlannerBase):
    """Firefly algorithm over B-spline control points (the paper's LOP-P).

    Parameters (the paper's section 4.1 values as defaults)
    ----------
    fireflies : population size (80).
    iterations : number of iterations (100).
    beta0 : attraction at distance 0 (2).
    epsilon : light absorption, applied to distances in box-normalised units (1).
    kappa : damping of the random step per iteration (0.96, the paper: 0.95-0.97).
    alpha : initial random step alpha_0, in box units (0.4).
    min_ctrl, max_ctrl : control points per path, start and goal included;
        each firefly draws its count in this range (5..8).
    warm_fraction : share of the population seeded from a warm start (0.25).
    uniform_fraction : share initialised as in eq. 10 (uniform in the box) (0.1).
    via_fraction : share initialised through one or two random via points in
        the box (0.35); the rest are the straight line and bowed / S-shaped
        paths at diverse offsets (see ``candidates.path_family``).
    init_pool : the initial population is chosen from this many times as many
        candidate paths, judged at once: half the best, half at random (16).
    penalty_s_per_m : eq. 15 weight of the violations, s per metre (1000).
    n_eval_samples : samples per path during the search (0: the problem's
        ``n_samples``); the returned path is always judged at the problem's.
    neighbours : if > 0, only the nearest ``neighbours`` brighter fireflies
        attract (niching); 0: all brighter fireflies (the paper).
    record_stats : record per-iteration kinematics statistics of the whole
        population in ``info["population_stats"]`` (Fig. 11; off by default:
        it adds some 20 % to a call, which a vehicle does not need).
    speed_knots : speeds per firefly where the speed is a decision (a
        piecewise-linear profile along the path through this many knots) (4).
    """

    name = "firefly"
    summary = "firefly algorithm over B-spline control points (the paper's LOP-P)"
    notes = ("moves towards all brighter fireflies are averaged (vectorised); "
             "epsilon acts on box-normalised distances; stochastic, deterministic per seed")
    #: share of a chain's budget in real-time mode (firefly>casadi: 60 % here, the rest to the refinement)
    budget_share = 0.6
    work_unit = "iterations"
    work_param = "iterations"
    evaluation_unit = "paths evaluated"
    params = {
        "fireflies": Param("int", 2, 100_000, doc="population size"),
        "iterations": Param("int", 0, 10_000_000, doc="iterations: the work budget"),
        "beta0": Param("float", 0.0, 1e6, doc="attraction at distance 0"),
        "epsilon": Param("float", 0.0, 1e6, doc="light absorption on box-normalised distances"),
        "kappa": Param("float", 0.0, 1.0, lo_open=True, doc="damping of the random step per iteration"),
        "alpha": Param("float", 0.0, 10.0, doc="initial random step, box units"),
        "min_ctrl": Param("int", 3, 100, doc="fewest control points per path (start and goal included)"),
        "max_ctrl": Param("int", 3, 100, doc="most control points per path"),
        "warm_fraction": Param("float", 0.0, 1.0, doc="share of the population seeded from a warm start"),
        "uniform_fraction": Param("float", 0.0, 1.0, doc="share initialised uniformly in the box (eq. 10)"),
        "via_fraction": Param("float", 0.0, 1.0, doc="share initialised through random via points"),
        "penalty_s_per_m": Param("float", 0.0, 1e12, lo_open=True, doc="eq. 15 weight of the violations, s/m"),
        "init_pool": Param("int", 1, 1000, doc="candidates judged per initial place"),
        "n_eval_samples": Param("int", 0, 1_000_000, doc="samples per path during the search (0: the problem's)"),
        "neighbours": Param("int", 0, 100_000, doc="nearest brighter fireflies that attract (0: all)"),
        "record_stats": Param("bool", doc="record the population's kinematics per iteration (Fig. 11)"),
        "speed_knots": Param("int", 1, 100, doc="speed genes per firefly where the speed is a decision"),
    }

    def _check_param_rules(self):
        if self.min_ctrl > self.max_ctrl:
            return "min_ctrl", f"must not exceed max_ctrl ({self.min_ctrl} > {self.max_ctrl})"
        if self.uniform_fraction + self.via_fraction > 1.0:
            return "via_fraction", "uniform_fraction + via_fraction must not exceed 1"
        if self.n_eval_samples == 1:
            return "n_eval_samples", "must be 0 (the problem's) or at least 2"
        return None

    def __init__(self, fireflies: int = 80, iterations: int = 100, beta0: float = 2.0,
                 epsilon: float = 1.0, kappa: float = 0.96, alpha: float = 0.4,
                 min_ctrl: int = 5, max_ctrl: int = 8, warm_fraction: float = 0.25,
                 uniform_fraction: float = 0.1, via_fraction: float = 0.35, penalty_s_per_m: float = 1000.0,
                 init_pool: int = 16, n_eval_samples: int = 0, neighbours: int = 0,
                 record_stats: bool = False, speed_knots: int = 4):
        self.fireflies = fireflies
        self.iterations = iterations
        self.beta0 = beta0
        self.epsilon = epsilon
        self.kappa = kappa
        self.alpha = alpha
        self.min_ctrl = min_ctrl
        self.max_ctrl = max_ctrl
        self.warm_fraction = warm_fraction
        self.uniform_fraction = uniform_fraction
        self.via_fraction = via_fraction
        self.penalty_s_per_m = penalty_s_per_m
        self.n_eval_samples = n_eval_samples
        self.init_pool = init_pool
        self.neighbours = neighbours
        self.record_stats = record_stats
        self.speed_knots = speed_knots

    # ------------------------------------------------------------------ setup
    def _initial(self, problem: PathProblem, rng, warm_samples, m: int, term=None) -> tuple[dict, int]:
        """Initial control points (m) per count: ({n: (M_n, n, 3)}, paths evaluated).

        Per count, ``init_pool`` times as many family paths as needed are
        drawn and judged at once; the better half of the places goes to the
        best of them, the other half to random others (diversity)."""
        P = self.fireflies
        counts = rng.integers(self.min_ctrl, self.max_ctrl + 1, P)
        n_warm = int(round(self.warm_fraction * P)) if warm_samples is not None else 0
        lo, hi = search_box(problem)
        need, pools = {}, {}
        for n in range(self.min_ctrl, self.max_ctrl + 1):
            k = int((counts == n).sum())
            if k:
                k_warm = int(round(n_warm * k / P))
                need[n] = (k_warm, k - k_warm)
                pools[n] = pin_start_heading(problem, path_family(
                    problem, n, max(k - k_warm, 1) * max(self.init_pool, 1), rng, self.uniform_fraction,
                    self.via_fraction))
        S = np.concatenate([spline_points(C, m) for C in pools.values()], axis=0)
        # judged in chunks so that the wall-clock cap also holds during the set-up (what the cap leaves
        # unjudged ranks last)
        cost = np.full(len(S), np.inf)
        chunk = 2 * P
        judged = 0
        for at in range(0, len(S), chunk):
            if term is not None and term.expired():
                break
            cost[at:at + chunk] = evaluate_paths(problem, S[at:at + chunk], self.penalty_s_per_m).cost
            judged = min(at + chunk, len(S))
        cost = np.where(np.isfinite(cost), cost, np.inf)
        groups, at = {}, 0
        for n, C in pools.items():
            c = cost[at:at + len(C)]
            at += len(C)
            k_warm, k_fam = need[n]
            order = np.argsort(c, kind="stable")
            n_best = (k_fam + 1) // 2
            rest = rng.permutation(order[n_best:])[: k_fam - n_best]
            parts = [C[np.concatenate([order[:n_best], rest])]]
            if k_warm:
                fit = fit_control_points(warm_samples, n, problem.start, problem.goal)
                scale = np.geomspace(1e-3, 0.05, k_warm)[:, None, None] * (hi - lo)
                noise = rng.normal(0.0, 1.0, (k_warm, n, 3)) * scale
                noise[0] = 0.0
                noise[:, [0, -1]] = 0.0
                parts.insert(0, pin_start_heading(problem, np.clip(fit[None] + noise, lo, hi)))
            groups[n] = np.concatenate(parts, axis=0)[: k_warm + k_fam]
        return groups, judged

    def _initial_knots(self, problem, rng, warm) -> np.ndarray | None:
        """The speed genes (P, speed_knots) in box units, or None where the
        speed is fixed: a quarter near the objective's best constant speed in
        still water, the warm start's share fitted to its speeds, the rest
        uniform over the range."""
        veh = problem.vehicle
        if not veh.decides_speed:
            return None
        from models.energy import best_constant_speed

        lo, hi = veh.speed_bounds
        P, K = self.fireflies, self.speed_knots
        knots = rng.random((P, K))
        obj = problem.objective
        v0 = hi if obj is None or not obj.uses_energy else best_constant_speed(veh.energy, obj, veh.cruise_power_w,
                                                                             (lo, hi))
        near = P // 4
        knots[:near] = np.clip((v0 - lo) / (hi - lo) + rng.normal(0.0, 0.05, (near, K)), 0.0, 1.0)
        if warm is not None and warm.speeds is not None:  # the warm start's profile, on the warm share
            W = knot_weights(K, len(warm.speeds))
            fit = np.clip(linalg.lstsq(W, (np.asarray(warm.speeds, float) - lo) / (hi - lo)), 0.0, 1.0)
            k_warm = max(int(round(self.warm_fraction * P)), 1)
            knots[near:near + k_warm] = np.clip(fit + rng.normal(0.0, 0.02, (k_warm, K)), 0.0, 1.0)
            knots[near] = fit
        return knots

    @staticmethod
    def _speeds(problem, knots, m: int):
        """The pieces' speeds (P, m - 1) m/s of the speed genes, or None (a fixed speed)."""
        if knots is None:
            return None
        lo, hi = problem.vehicle.speed_bounds
        return knot_profile(knots, m - 1, lo, hi)

    # ------------------------------------------------------------------ one step
    def _evaluate(self, problem, S: np.ndarray, knots=None):
        """Evaluate all fireflies' samples S (P, m, 3) with their speed genes
        (one evaluate_paths call): cost (P,), valid (P,), evaluation."""
        ev = evaluate_paths(problem, S, self.penalty_s_per_m, speeds=self._speeds(problem, knots, S.shape[1]))
        cost = np.where(np.isfinite(ev.cost), ev.cost, np.inf)
        return cost, ev.violation <= PathResult.VALID_TOL, ev

    def _move(self, swarm: "_Swarm", alpha_t: float, rng):
        """The eq. 22/23 moves of every firefly and their samples (the compiled
        iteration, planners.path._compiled_firefly): (X (P, n_max, 3) box
        units, samples (P, m, 3) m)."""
        X, counts = swarm.X, swarm.counts
        refit, basis, first, last, window, weights, windowed = _kernel_tables(self.min_ctrl, self.max_ctrl, swarm.m)
        noise = rng.random(int(((counts - 2) * 3).sum()))  # firefly by firefly, row by row
        X_new = np.empty_like(X)
        S = np.empty((len(X), swarm.m, 3))
        firefly_iteration(X, counts, self.min_ctrl, refit, swarm.cost, float(self.beta0), float(self.epsilon),
                          float(alpha_t), noise, int(self.neighbours), swarm.lo, swarm.span, *swarm.pin, basis,
                          first, last, window, weights, windowed, X_new, S)
        return X_new, S

    def _move_knots(self, knots: np.ndarray, cost: np.ndarray, alpha_t: float, rng) -> np.ndarray:
        """The eq. 22/23 moves of the speed genes (box units), in their own
        space: attraction to every brighter firefly by the distance between
        speed genes, averaged, plus the random step (fixed-order products)."""
        brighter = cost[None, :] < cost[:, None]
        diff = knots[:, None, :] - knots[None, :, :]
        D2 = linalg.dot(diff, diff)
        A = self.beta0 * det_numpy.exp_neg(-self.epsilon * D2) * brighter  # (numpy's exp rounds by the CPU)
        nb = np.maximum(brighter.sum(1), 1)[:, None]
        pull = linalg.matmul(A, knots) - A.sum(1)[:, None] * knots
        step = pull / nb + alpha_t * (rng.random(knots.shape) - 0.5)
        return np.clip(knots + step, 0.0, 1.0)

    # ------------------------------------------------------------------ the search
    def _plan(self, problem, term, rng, seed, warm_start):
        warm = warm_start_candidate(problem, warm_start)
        swarm = self._swarm(problem, term, rng, warm)
        n_iter = term.work_limit(self.iterations)
        stopped_by = self._fly(problem, swarm, term, rng, n_iter)
        res = self._answer(problem, swarm)
        if warm is not None:
            res = self._not_worse_than(warm, res, swarm)
        return self._finish(problem, res, stopped_by, swarm.done, n_iter)

    def _swarm(self, problem, term, rng, warm) -> "_Swarm":
        """The initial population (``warm``: the warm start's remainder seeds a
        share of it), judged once: the search's state before the first iteration."""
        lo, hi = search_box(problem)
        span = np.where(hi - lo > 0, hi - lo, 1.0)
        m = self.n_eval_samples or problem.n_samples
        warm_samples = warm.samples if warm is not None else None  # the warm start's remainder
        groups_m, n_init = self._initial(problem, rng, warm_samples, m, term)
        order = sorted(groups_m)
        counts = np.concatenate([np.full(len(groups_m[n]), n, np.int64) for n in order])
        X = np.zeros((len(counts), self.max_ctrl, 3))
        at = 0
        for n in order:
            X[at:at + len(groups_m[n]), :n] = (groups_m[n] - lo) / span
            at += len(groups_m[n])
        S = np.concatenate([spline_points(lo + X[counts == n, :n] * span, m) for n in order], axis=0)
        knots = self._initial_knots(problem, rng, warm)
        cost, valid, ev = self._evaluate(problem, S, knots)
        term.count(n_init + len(X))
        swarm = _Swarm(lo=lo, span=span, m=m, X=X, counts=counts,
                       pin=heading_pin(problem, self.min_ctrl, self.max_ctrl), cost=cost, valid=valid,
                       best={"cost": np.inf, "valid": False, "ctrl": None}, history=[],
                       evaluations=n_init + len(X), knots=knots)
        self._best_of(swarm)
        swarm.history.append(swarm.best["cost"])
        self._record(swarm.stats, problem, S, ev)
        return swarm

    def _fly(self, problem, swarm: "_Swarm", term, rng, n_iter: int) -> str:
        """Iterate until the work budget, the evaluation budget or the cap
        ends the search (real time: or the next iteration would not fit);
        returns what stopped it."""
        t_iter = 0.0
        P = len(swarm.X)
        for t in range(n_iter):
            if term.expired() or (term.realtime and term.remaining() < 1.5 * t_iter):
                return "wall_clock"
            if term.evaluations_left() < P:
                return "evaluation_budget"
            t0 = term.elapsed()
            self._iteration(problem, swarm, t, rng)
            term.count(P)
            t_iter = term.elapsed() - t0
        return "work_budget"

    def _iteration(self, problem, swarm: "_Swarm", t: int, rng) -> None:
        """Iteration ``t``: every firefly moves (eq. 22/23), the population is
        judged, the champion keeps its place unless its random step improved it."""
        champion = int(np.argmin(swarm.cost))
        alpha_t = self.alpha * self.kappa ** t
        X_new, S_new = self._move(swarm, alpha_t, rng)
        knots = None if swarm.knots is None else self._move_knots(swarm.knots, swarm.cost, alpha_t, rng)
        c_new, v_new, ev_new = self._evaluate(problem, S_new, knots)
        swarm.evaluations += len(X_new)
        # elitism: the champion keeps its place unless its random step improved it
        if c_new[champion] > swarm.cost[champion]:
            X_new[champion] = swarm.X[champion]
            c_new[champion] = swarm.cost[champion]
            v_new[champion] = swarm.valid[champion]
            if knots is not None:
                knots[champion] = swarm.knots[champion]
        swarm.X, swarm.cost, swarm.valid, swarm.knots = X_new, c_new, v_new, knots
        self._best_of(swarm)
        swarm.history.append(swarm.best["cost"])
        self._record(swarm.stats, problem, S_new, ev_new)
        swarm.done += 1

    def _answer(self, problem, swarm: "_Swarm"):
        """The best firefly ever seen, judged at the problem's own sampling."""
        ctrl = swarm.lo + swarm.best["ctrl"] * swarm.span
        samples = spline_points(ctrl[None], problem.n_samples)[0]
        order = sorted(set(swarm.counts.tolist()))
        info = {
            "iterations_done": swarm.done,
            "control_points": int(len(ctrl)),
            "counts": {int(n): int((swarm.counts == n).sum()) for n in order},
            "distance_units": "search-box normalised (epsilon applies to these)",
            "population_stats": swarm.stats,
            "source": "search",
        }
        hint = self._speeds(problem, swarm.best.get("knots"), problem.n_samples)
        return path_result(problem, samples, control_points=ctrl, evaluations=swarm.evaluations,
                           history=swarm.history, info=info, penalty_s_per_m=self.penalty_s_per_m,
                           speed_hint=None if hint is None else hint[0])

    @staticmethod
    def _not_worse_than(warm, res, swarm: "_Swarm"):
        """The search's answer, or the warm start's remainder when the search did not beat it."""
        res.info["warm_start_cost"] = warm.cost
        if better(res, warm):
            return res
        warm.control_points = None
        warm.evaluations, warm.history = swarm.evaluations, swarm.history
        warm.info = {**res.info, "source": "warm_start", "search_cost": res.cost, "warm_start_cost": warm.cost}
        warm.message = (f"kept the warm start's remainder (cost {warm.cost:.2f} s): the search's "
                        f"best ({res.cost:.2f} s) was not better")
        return warm

    @staticmethod
    def _finish(problem, res, stopped_by: str, done: int, n_iter: int):
        """What stopped the search, in the result and its message; an evidently
        infeasible problem's invalid answer says so."""
        res.stopped_by, res.work_done = stopped_by, done
        if stopped_by != "work_budget":
            why = "the wall-clock cap" if stopped_by == "wall_clock" else "the evaluation budget"
            res.message = f"{why} ended the search after {done} of {n_iter} iterations; " + res.message
            if not res.valid and stopped_by == "wall_clock":
                res.status = Status.TIMEOUT
        return labelled_if_evidently_infeasible(problem, res)

    @staticmethod
    def _best_of(swarm: "_Swarm") -> None:
        """Update the best firefly ever seen from the population (valid first, then lower cost)."""
        key = np.where(swarm.valid, 0.0, 1.0) * 1e18 + np.nan_to_num(swarm.cost, nan=np.inf, posinf=1e300)
        i = int(np.argmin(key))
        best = swarm.best
        if best["ctrl"] is not None and \
                not path_rank(bool(swarm.valid[i]), float(swarm.cost[i])) < path_rank(best["valid"], best["cost"]):
            return
        swarm.best = {"cost": float(swarm.cost[i]), "valid": bool(swarm.valid[i]),
                      "ctrl": swarm.X[i, :swarm.counts[i]].copy(),
                      "knots": None if swarm.knots is None else swarm.knots[i:i + 1].copy()}

    def _record(self, stats: dict, problem, S, ev):
        if not self.record_stats:
            return
        row = kinematics_stats(problem, S, ev.arrival_s)
        for k, v in row.items():
            stats.setdefault(k, []).append(v)
