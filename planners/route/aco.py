"""``aco``: ant colony optimisation for TOM-P (the paper's section 3.1, eq. 19-20).

Each iteration, all ants build their routes together (compiled, one step of
every ant at a time). An ant at node i moves to an unvisited node j with
probability (eq. 19)

    p_ij = tau_ij^alpha * eta_ij^beta / sum_l tau_il^alpha * eta_il^beta,

over the *feasible* neighbours only: j must be adjacent (an allowed edge) and
the end must stay reachable in time (t + T_ij + D_j <= budget, D_j the fastest
time from j to the end). The ant stops when no neighbour is feasible and goes
to the end. eta_ij = (prize_j + w_ij) / T_ij (gain per second). alpha and
beta decay by ``decay`` per iteration (the paper: alpha_t = 0.99 alpha_{t-1}).

Two variants:

- ``variant="paper"``: the paper's ACO. 100 iterations, 70 ants, tau0 = 1.5,
  alpha = 1.5, beta = 0.9 (decaying by 0.99); the first population is built
  from random priority vectors over the adjacency (uniformly random feasible
  walks), later ones from eq. 19 over every feasible neighbour; the fitness
  is the mission cost of eq. 17 (:func:`route_data.mission_cost`, lower is
  better); eq. 20: every edge evaporates, tau <- (1 - rho) tau, and the
  iteration's best ant deposits Q / Omega on its edges (Omega its mission
  cost). No local search. (The paper's "evaporation rate 1.8" is not a
  fraction in (0, 1] as eq. 20 needs; ``rho`` is the fraction used.)
- ``variant="mmas"`` (default): the same colony with what makes ACO strong on
  orienteering problems: MAX-MIN pheromone bounds (tau in [tau_min, tau0],
  tau_min from ``p_best`` as in Stuetzle & Hoos) with a pheromone restart
  after ``restart_after`` iterations without improvement; local search on the
  best ``ls_ants`` ants of every iteration (2-opt, insertion, drop/replace and
  segment exchanges, task-edge insertion: :mod:`planners.route.moves`, whose
  exchange moves use nearest-neighbour candidate lists); an iterated local
  search walk (``kicks`` per iteration that did not improve: drop a segment or
  random nodes, or add nodes beyond the budget, shorten and drop the worst,
  then local search; the walk may move to routes up to ``accept_worse``
  worse); deposits of both the iteration-best and the best-so-far route. The
  fitness is the collected score (ties: the shorter route).

  On large graphs (more than ``large_graph`` = 150 nodes) the parameters left
  at their defaults take the values of :data:`DEFAULTS` ``("mmas", "large")``:
  the ants choose among candidate lists (each node's 15 most attractive
  neighbours, every feasible neighbour when none of them is feasible), the
  heuristic weighs more (beta 2.5) and does not decay, restarts wait 50
  iterations, and every local-search move works on candidate lists (granular
  2-opt and or-opt, insertion and exchanges next to each node's 16 fastest
  neighbours: O(L K) per pass instead of O(L^2)), with the segment exchange
  (the pure 3-opt move, :mod:`planners.route.three_opt`: a route that 2-opt
  and or-opt cannot shorten any more often still has one, and the time it frees
  takes more nodes), and the kicks' add-and-drop shortens by granular 2-opt.
  There the routes the tour moves leave are close to optimal tours of their
  nodes; what decides the score is which nodes they visit. So the large-graph
  colony is mostly an iterated local search: one ant improved per iteration, 20
  kicks of the walk in an iteration that did not improve (the walk moves to
  equal or better routes only, until the search has stalled for ``stall_after``
  iterations: then also to routes up to ``stall_accept`` worse), half of them
  ruin-and-recreate kicks on a
  spatial cluster (:mod:`planners.route.ruin`: trade part of the route for a
  cluster of unvisited nodes, or remove a cluster of visited nodes and refill
  the freed time with others); the colony's ants and its pheromone restarts
  keep bringing the walk new starting points (the best route so far).
  Smaller graphs (TOM-P's 50 waypoints, the classic sets) keep the
  full neighbourhoods: there they are cheap and find the optimum more often
  (on the default mission's TOM-P problem the large-graph settings reach the
  MILP optimum in 5 of 20 seeds, the small-graph ones in 15). On a small
  graph whose prizes are all on nodes (no edge weights: the orienteering
  benchmarks) the colony's routes are soon good tours of their nodes and the
  search is again about which nodes to visit: the walk gets 10 kicks in an
  iteration that did not improve, half of them ruin-and-recreate kicks of about
  a tenth of the route (a few nodes). TOM-P's problems (tasks on edges, a
  dozen calls per mission) keep 2 scattered kicks: there the extra kicks cost
  2.3 times the CPU for one more of 20 seeds at the MILP optimum.

The search depends only on the seed and the work (iterations, ants,
kicks): the termination's wall-clock cap is checked between iterations,
kicks and local-search rounds; a run cut by it says so (status timeout).

Units: times and the budget are the problem's (s); the termination's
``wall_s`` is wall-clock seconds. ``history`` holds the best score after each
iteration; ``info["mission_cost"]`` the eq.-17 cost of the best route so far
after each iteration (the paper's Fig. 12 curve), ``info["iteration_best"]``
and ``info["iteration_mean"]`` the ants' scores per iteration.
``evaluations`` counts constructed ants (local-search moves not counted).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from planners.base import Param, RoutePlannerBase, RouteProblem, RouteResult, Status
from planners.route import data as route_data
from planners.route import moves, ruin
from planners.route.data import EPS, RouteData, np_sum

VARIANTS = ("mmas", "paper")

#: the small graphs' values (see DEFAULTS)
_SMALL = {"beta": 0.9, "decay": 0.99, "candidates": 0, "restart_after": 25, "or_opt": "off", "granular": False,
          "stop_after": 50, "exchange": False, "ruin": 0.0, "ruin_strength": 0.03, "ls_ants": 3, "kicks": 2,
          "accept_worse": 0.02, "stall_accept": 0.0, "stall_after": 0}
#: values of the parameters left at None, per (variant, size class): "large" is
#: ``mmas`` on more than ``large_graph`` nodes (candidate lists in the colony, the
#: granular local search, a greedier heuristic without decay, longer restarts);
#: "small-nodes" is ``mmas`` up to ``large_graph`` nodes on a problem whose prizes are
#: all on nodes (no edge weights: the orienteering benchmarks), where what decides the
#: score is which nodes the route visits, so the walk gets more kicks and half of them
#: are ruin-and-recreate kicks of a few nodes; "small" (TOM-P's tasks on edges) keeps
#: 2 scattered kicks: the mission calls it a dozen times, and on the default mission's
#: TOM-P problem the "small-nodes" values cost 2.3 times the CPU for 18 instead of 17
#: of 20 seeds at the MILP optimum
DEFAULTS = {
    ("paper", "small"): dict(_SMALL),
    ("mmas", "small"): dict(_SMALL),
    ("mmas", "small-nodes"): {**_SMALL, "kicks": 10, "ruin": 0.5, "ruin_strength": 0.1},
    ("mmas", "large"): {"beta": 2.5, "decay": 1.0, "candidates": 15, "restart_after": 50, "or_opt": "granular",
                        "granular": True, "stop_after": 0, "exchange": True, "ruin": 0.5,
                        "ruin_strength": 0.03, "ls_ants": 1, "kicks": 20, "accept_worse": 0.0,
                        "stall_accept": 0.02, "stall_after": 5},
}


def heuristic_matrix(data: RouteData) -> np.ndarray:
    """eta_ij = (prize_j + w_ij + g0) / (T_ij + t0): gain per second of the edge i -> j
    (g0, t0 small positive offsets so that zero-prize nodes and zero-time edges are finite)."""
    gain = data.P[None, :] + data.W
    pos = gain[gain > 0]
    g0 = 1e-3 * (pos.mean() if pos.size else 1.0)
    fin = np.isfinite(data.T) & (data.T > 0)
    t0 = 1e-6 * (data.T[fin].mean() if fin.any() else 1.0)
    eta = np.where(np.isfinite(data.T), np.maximum(gain, 0.0) + g0, 0.0) / (np.where(np.isfinite(data.T), data.T, 1.0) + t0)
    np.fill_diagonal(eta, 0.0)
    return eta


def candidate_lists(eta: np.ndarray, k: int) -> np.ndarray:
    """(n, k) int: each node's k most attractive neighbours (largest eta first, ties by index;
    -1 pads where fewer than k have eta > 0)."""
    n = eta.shape[0]
    k = max(1, min(k, n - 1))
    order = route_data.smallest_per_row(-eta, k)
    return np.where(np.take_along_axis(eta, order, 1) > 0, order, -1).astype(np.int64)


@njit(cache=True)
def _walk_ants(T, D, attract, cand, s, e, n_ants, limit, rng):
    """The ants' walks (eq. 19), every ant one step at a time.

    cand : (n, K) candidate lists (-1 padded), or (0, 0) for none. With lists, an
    ant chooses among its node's candidates that are feasible, else among every
    feasible neighbour. Without, the sums and draws follow numpy's order, so the
    walks are those of the equivalent numpy code for the same rng state."""
    n = T.shape[0]
    A = n_ants
    L = n + 2
    K = cand.shape[1]
    use_cand = cand.shape[0] > 0
    routes = np.full((A, L), e, dtype=np.int64)
    routes[:, 0] = s
    lengths = np.ones(A, dtype=np.int64)
    cur = np.full(A, s, dtype=np.int64)
    t = np.zeros(A)
    avail = np.ones((A, n), np.bool_)
    avail[:, s] = False
    avail[:, e] = False  # the end only closes the route
    alive = np.ones(A, np.bool_)
    w = np.empty((A, n))
    tot = np.empty(A)
    sparse = np.zeros(A, np.bool_)  # this step's choice is among the candidate list (w[a, :K])
    for _ in range(n):
        for a in range(A):
            if not alive[a]:
                tot[a] = 0.0
                continue
            c = cur[a]
            room = limit - t[a]
            sparse[a] = False
            if use_cand:
                acc = 0.0
                for k in range(K):
                    j = cand[c, k]
                    f = j >= 0 and avail[a, j] and (T[c, j] + D[j] <= room)
                    w[a, k] = attract[c, j] if f else 0.0
                    acc += w[a, k]
                if acc > 0:
                    tot[a] = acc
                    sparse[a] = True
                    continue
            for j in range(n):
                f = avail[a, j] and (T[c, j] + D[j] <= room)
                w[a, j] = attract[c, j] * (1.0 if f else 0.0)
            tot[a] = np_sum(w[a])
        any_alive = False
        for a in range(A):
            alive[a] = alive[a] and tot[a] > 0
            any_alive = any_alive or alive[a]
        if not any_alive:
            break
        for a in range(A):
            if not alive[a]:
                continue
            u = rng.random() * tot[a]
            m = K if sparse[a] else n
            j, acc = 0, 0.0
            for k in range(m):
                acc += w[a, k]
                if acc > u:
                    j = k
                    break
            if sparse[a]:
                if acc <= u:  # rounding: the last candidate with a weight
                    for k in range(K - 1, -1, -1):
                        if w[a, k] > 0:
                            j = k
                            break
                j = cand[cur[a], j]
            t[a] += T[cur[a], j]
            cur[a] = j
            avail[a, j] = False
            routes[a, lengths[a]] = j
            lengths[a] += 1
    return routes, lengths, cur, t


_NO_CANDIDATES = np.zeros((0, 0), np.int64)


def construct_ants(data: RouteData, attract: np.ndarray, n_ants: int, rng: np.random.Generator,
                   cand: np.ndarray | None = None):
    """Build ``n_ants`` feasible routes at once.

    attract : (n, n) tau^alpha eta^beta (any non-negative weights).
    cand : optional (n, K) candidate lists (:func:`candidate_lists`); an ant chooses
        among them when one is feasible.
    Returns (routes (A, n + 2) int, lengths (A,), times (A,), ok (A,) bool).
    """
    n, s, e = data.n, data.start, data.end
    L = n + 2
    limit = data.budget + data.tol
    T = data.T
    # look-ahead: the direct edge to the end when it exists (the ant can always close directly),
    # else the fastest time to the end (closed by a shortest path at the end, if still possible)
    D = np.where(np.isfinite(T[:, e]), T[:, e], data.D)
    routes, lengths, cur, t = _walk_ants(T, D, attract, _NO_CANDIDATES if cand is None else cand, s, e,
                                         int(n_ants), limit, rng)
    A = n_ants
    # close every route at the end
    ok = np.ones(A, bool)
    direct = np.isfinite(T[cur, e]) & (t + T[cur, e] <= limit)  # a tour's ant that never left: [s, s]
    t[direct] += T[cur[direct], e]
    routes[direct, lengths[direct]] = e
    lengths[direct] += 1
    for a in np.flatnonzero(~direct):
        # the look-ahead ignores visited nodes: close through unvisited ones, else
        # drop the last nodes until the route can be closed
        part = [int(v) for v in routes[a, :lengths[a]]]
        full = None
        while part and full is None:
            full = route_data.complete_route(data, part, route_data.seq_time(data, part))
            if full is None:
                part.pop()
        if full is None or len(full) > L:
            ok[a] = False
            continue
        routes[a, :len(full)] = full
        lengths[a] = len(full)
        t[a] = route_data.seq_time(data, full)
    return routes, lengths, t, ok


def warm_up(kernels=moves.LOCAL_SEARCH_KERNELS) -> None:
    """Compile (or load from numba's cache) the colony's and the local search's ``kernels``
    (:func:`planners.route.moves.warm_up`) before a first call, so that its time budget is
    spent on the search. Idempotent."""
    moves.warm_up(kernels)
    if _WARM:
        return
    T = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 1.5], [2.0, 1.5, 0.0]])
    data = route_data.compile_problem(RouteProblem(travel_time=T, time_budget_s=5.0, start=0, end=0,
                                                   node_prize=np.array([0.0, 1.0, 2.0])))
    construct_ants(data, heuristic_matrix(data), 2, np.random.default_rng(0))
    _WARM.append(True)


_WARM = []


def mmas_tau_min(tau_max: float, n: int, p_best: float) -> float:
    """MAX-MIN lower pheromone bound (Stuetzle & Hoos 2000) for n decision points."""
    if not (0.0 < p_best < 1.0) or n < 3:
        return tau_max * 1e-3
    pn = p_best ** (1.0 / n)
    return tau_max * (1.0 - pn) / ((n / 2.0 - 1.0) * pn)


def deposit(tau: np.ndarray, route, amount: float, symmetric: bool) -> None:
    r = np.asarray(route, int)
    a, b = r[:-1], r[1:]
    tau[a, b] += amount
    if symmetric:
        tau[b, a] += amount


@dataclass
class _Colony:
    """The colony's state between iterations: the heuristic ``eta`` and its
    power ``eta_beta``, candidate lists, the pheromone ``tau`` and its bounds,
    the exponents, the incumbent (route, key, time s, score), the
    iterated-local-search walk, the stall counters, the local-search memo and
    the record (best score and mission cost after each iteration, the ants'
    best and mean score per iteration, ants constructed, iterations done)."""

    data: RouteData
    cfg: dict
    paper: bool
    eta: np.ndarray
    cand: np.ndarray | None
    tau: np.ndarray
    tau_max: float
    tau_min: float
    alpha: float
    beta: float
    eta_beta: tuple = (None, None)
    best: list = field(default_factory=list)
    best_key: object = None
    best_t: float = 0.0
    best_s: float = 0.0
    walk: list = field(default_factory=list)
    walk_s: float = 0.0
    stall: int = 0
    since_best: int = 0
    restarts: int = 0
    evaluations: int = 0
    completed: int = 0
    memo: dict = field(default_factory=dict)
    history: list = field(default_factory=list)
    mcost: list = field(default_factory=list)
    it_best: list = field(default_factory=list)
    it_mean: list = field(default_factory=list)

    def key(self, route, time_s: float | None = None, score: float | None = None):
        """How good a route is (larger is better): the paper's minus eq.-17
        mission cost, else (score, -time)."""
        if time_s is None:
            time_s, score = route_data.seq_time(self.data, route), route_data.seq_score(self.data, route)
        if self.paper:
            return -route_data.mission_cost(self.data, None, time_s=time_s, score=score)
        return (score, -time_s)

    def take(self, route, key=None) -> None:
        """Make ``route`` the incumbent."""
        self.best = route
        self.best_t, self.best_s = route_data.seq_time(self.data, route), route_data.seq_score(self.data, route)
        self.best_key = self.key(route, self.best_t, self.best_s) if key is None else key

    def record(self) -> None:
        """The end of an iteration: the incumbent's score and mission cost."""
        self.history.append(self.best_s)
        self.mcost.append(route_data.mission_cost(self.data, self.best, time_s=self.best_t, score=self.best_s))
        self.completed += 1


class ACOPlanner(RoutePlannerBase):
    """Ant colony optimisation (the paper's TOM-P method; see the module docstring).

    variant : "mmas" (default: MAX-MIN bounds, local search) or "paper"
        (eq. 19-20 with the eq.-17 mission cost, no local search).
    iterations, ants : colony size (the paper: 100 iterations, 70 ants).
    tau0 : initial pheromone (the paper: 1.5); the upper bound in "mmas".
    alpha, beta : pheromone and heuristic exponents (1.5; beta 0.9, on large
        graphs 2.5).
    decay : factor applied to alpha and beta after every iteration (0.99, on
        large graphs 1).
    rho : evaporation fraction per iteration (eq. 20's r, in (0, 1]).
    q : deposit Q of eq. 20 ("paper"); the best ant adds Q / Omega.
    candidates : candidate-list size of the ants' choice ("mmas"; 0: every
        feasible neighbour; default 0, on large graphs 15).
    p_best : MAX-MIN parameter setting tau_min ("mmas").
    ls_ants : ants improved by local search per iteration ("mmas"; 0: none;
        default 3, on large graphs 1).
    kicks : iterated-local-search kicks of the walk's route in an iteration
        that did not improve the best ("mmas"; default 2, on large graphs 20, on
        small graphs whose prizes are all on nodes 10).
    kick_strength : fraction of the route's nodes a kick drops (or adds).
    accept_worse : the kicks' walk continues from a route up to this fraction of
        the best score worse than its current one ("mmas"; default 0.02, on
        large graphs 0: equal or better).
    stall_accept, stall_after : once the best route has not improved for
        ``stall_after`` iterations, the walk accepts routes up to ``stall_accept``
        of the best score worse than its current one (the larger of this and
        ``accept_worse``), until a better route is found ("mmas"; default 0 and 0:
        off, on large graphs 0.02 after 5 iterations). A walk that only takes
        routes at least as good stays on a plateau of equal routes (ts225's
        regular grid), while one that always takes worse routes wastes the work
        of graphs that still improve.
    ruin : share of the kicks that are ruin-and-recreate cluster kicks
        (:func:`planners.route.ruin.ruin_kick`: trade part of the route for a
        cluster of unvisited nodes, or remove a cluster of visited nodes and
        refill the time with others), the rest the scattered kicks of
        :func:`planners.route.moves.perturb` ("mmas"; default 0, on large
        graphs and on small graphs whose prizes are all on nodes 0.5).
    ruin_strength : a cluster kick's size, as a fraction of the route's nodes
        (times a uniform draw in [0.5, 1.5], at least 2 nodes; default 0.03, on
        small graphs with node prizes only 0.1: a few nodes of a short route).
    large_iterations : the work budget (iterations) on graphs above
        ``large_graph`` nodes, not scaled (default: ``iterations``, scaled as
        ``scale_nodes`` says): a large graph's iteration costs more (about
        0.02-0.2 s of CPU on 150-724 nodes, most of it the kicks), so that one
        spec can give small and large graphs each a budget that fits a cap.
    restart_after : reset the pheromone to tau0 after this many iterations
        without improvement ("mmas"; 0: never; default 25, on large graphs 50).
    stop_after : end the search when the best route has not improved for this
        many iterations, restarts included ("mmas"; 0: always run every
        iteration; default 50, on large graphs 0: there a converged colony
        restarts, after ``restart_after`` iterations, and searches on until its
        work budget). The default ends converged re-plans early on board (the
        mission's graphs are small); the search still counts as complete
        (status valid).
    or_opt : or-opt segment moves in the local search: "off" (default),
        "full" (every move, O(L^2) per move; ``true`` is accepted) or
        "granular" (candidate lists; the default on large graphs).
    granular : every local-search move on candidate lists (default: on large
        graphs only).
    exchange : the segment exchange (pure 3-opt on candidate lists,
        :func:`planners.route.three_opt.segment_exchange`) in every local
        search (default: on large graphs only).
    large_graph : graphs with more nodes are "large" (see the module docstring;
        :meth:`settings` gives the values used for a size).
    gap_pairs : candidate-list length of the 1-2 / 2-2 exchanges (two unvisited
        nodes into a gap; 0, the default: off).
    scale_nodes : size-scaled work budget (0, the default: off). When > 0, a
        graph of n > scale_nodes nodes runs ``iterations * (scale_nodes / n)**2``
        iterations (at least 1): an iteration's construction and local search
        cost grows about as n**2, so one budget costs about the same CPU on any
        graph size and stays a work budget (same seed, same result, however busy
        the machine), where a wall-clock cap would decide how far a large graph
        gets. A call's explicit work budget (``Termination.work``) is not scaled.
    """

    name = "aco"
    summary = "ant colony optimisation (paper eq. 19-20); default MAX-MIN + local search"
    notes = ("variant=paper is the paper's method (eq.-17 fitness, no local search) and is much weaker on "
             "orienteering benchmarks; deterministic for a seed and work budget (iterations) unless the "
             "wall-clock cap cuts the run; "
             "parameters at None follow the graph's size (up to / above large_graph nodes): beta 0.9 / 2.5, "
             "decay 0.99 / 1, candidates 0 / 15, restart_after 25 / 50, stop_after 50 / 0, or_opt off / granular, "
             "granular false / true, exchange false / true, ls_ants 3 / 1, kicks 2 / 20, accept_worse 0.02 / 0, "
             "ruin 0 / 0.5, ruin_strength 0.03, stall_accept 0 / 0.02, stall_after 0 / 5 (the paper variant: "
             "the first values); on graphs up to "
             "large_graph nodes whose prizes are all on nodes (no edge weights) kicks 10, ruin 0.5, "
             "ruin_strength 0.1")

    def __init__(self, variant: str = "mmas", iterations: int = 100, ants: int = 70, tau0: float = 1.5,
                 alpha: float = 1.5, beta: float | None = None, decay: float | None = None, rho: float = 0.1,
                 q: float = 1.0, candidates: int | None = None, p_best: float = 0.05, ls_ants: int | None = None,
                 kicks: int | None = None, kick_strength: float = 0.4, accept_worse: float | None = None,
                 restart_after: int | None = None, stop_after: int | None = None, or_opt: str | None = None,
                 granular: bool | None = None, large_graph: int = 150, gap_pairs: int = 0,
                 scale_nodes: int = 0, exchange: bool | None = None, ruin: float | None = None,
                 ruin_strength: float | None = None, large_iterations: int | None = None,
                 stall_accept: float | None = None, stall_after: int | None = None):
        self.variant = variant
        self.iterations = iterations
        self.ants = ants
        self.tau0 = tau0
        self.alpha = alpha
        self.beta = beta
        self.decay = decay
        self.rho = rho
        self.q = q
        self.candidates = candidates
        self.p_best = p_best
        self.ls_ants = ls_ants
        self.kicks = kicks
        self.kick_strength = kick_strength
        self.accept_worse = accept_worse
        self.restart_after = restart_after
        self.stop_after = stop_after
        self.or_opt = or_opt
        self.granular = granular
        self.large_graph = large_graph
        self.gap_pairs = gap_pairs
        self.scale_nodes = scale_nodes
        self.exchange = exchange
        self.ruin = ruin
        self.ruin_strength = ruin_strength
        self.large_iterations = large_iterations
        self.stall_accept = stall_accept
        self.stall_after = stall_after

    work_unit = "iterations"
    work_param = "iterations"
    evaluation_unit = "constructed ants"
    params = {
        "variant": Param("str", choices=VARIANTS, doc="mmas (MAX-MIN + local search) or paper (eq. 19-20)"),
        "iterations": Param("int", 1, 10_000_000, doc="colony iterations: the work budget"),
        "ants": Param("int", 1, 100_000, doc="ants per iteration"),
        "tau0": Param("float", 0.0, 1e12, lo_open=True, doc="initial (and, mmas, maximum) pheromone"),
        "alpha": Param("float", 0.0, 100.0, doc="pheromone exponent"),
        "beta": Param("float", 0.0, 100.0, none_ok=True, doc="heuristic exponent (none: by graph size)"),
        "decay": Param("float", 0.0, 1.0, lo_open=True, none_ok=True,
                       doc="factor applied to alpha and beta per iteration (none: by graph size)"),
        "rho": Param("float", 0.0, 1.0, lo_open=True, doc="evaporation fraction per iteration (eq. 20)"),
        "q": Param("float", 0.0, 1e12, lo_open=True, doc="deposit Q of eq. 20 (paper)"),
        "candidates": Param("int", 0, 100_000, none_ok=True,
                            doc="candidate-list size of the ants' choice (0: all; none: by graph size)"),
        "p_best": Param("float", 0.0, 1.0, lo_open=True, hi_open=True, doc="MAX-MIN parameter setting tau_min"),
        "ls_ants": Param("int", 0, 100_000, none_ok=True,
                         doc="ants improved by local search per iteration (none: by graph size)"),
        "kicks": Param("int", 0, 10_000, none_ok=True,
                       doc="iterated-local-search kicks per non-improving iteration (none: by graph size and problem)"),
        "kick_strength": Param("float", 0.0, 1.0, lo_open=True, doc="fraction of the route a kick changes"),
        "accept_worse": Param("float", 0.0, 1.0, none_ok=True,
                              doc="how much worse (fraction) a kicked walk may move (none: by graph size)"),
        "restart_after": Param("int", 0, 10_000_000, none_ok=True,
                               doc="iterations without improvement before a pheromone reset (none: by size)"),
        "stop_after": Param("int", 0, 10_000_000, none_ok=True,
                            doc="iterations without improvement that end the search (0: never; none: by size)"),
        "or_opt": Param("str", choices=("off", "full", "granular", "true", "false"), none_ok=True,
                        doc="or-opt segment moves in the local search (none: by graph size)"),
        "granular": Param("bool", none_ok=True, doc="local-search moves on candidate lists (none: by graph size)"),
        "large_graph": Param("int", 1, 10**9, doc="graphs with more nodes take the large-graph settings"),
        "gap_pairs": Param("int", 0, 100_000, doc="candidate-list length of the 1-2 exchanges (0: off)"),
        "scale_nodes": Param("int", 0, 10**9, doc="iterations scale by (scale_nodes / n)^2 on larger graphs (0: off)"),
        "exchange": Param("bool", none_ok=True,
                          doc="segment exchanges (3-opt) in the local search (none: by graph size)"),
        "ruin": Param("float", 0.0, 1.0, none_ok=True,
                      doc="share of the kicks that are ruin-and-recreate cluster kicks "
                          "(none: by graph size and problem)"),
        "ruin_strength": Param("float", 0.0, 1.0, lo_open=True, none_ok=True,
                               doc="cluster size of a ruin-and-recreate kick, as a fraction of the route "
                                   "(none: by graph size and problem)"),
        "large_iterations": Param("int", 1, 10_000_000, none_ok=True,
                                  doc="the work budget on large graphs (none: iterations, scaled by scale_nodes)"),
        "stall_accept": Param("float", 0.0, 1.0, none_ok=True,
                              doc="how much worse (fraction of the best score) the walk may move once the search has stalled "
                                  "(none: by graph size)"),
        "stall_after": Param("int", 0, 10_000_000, none_ok=True,
                             doc="iterations without a better route after which stall_accept applies "
                                 "(0: never; none: by graph size)"),
    }

    @classmethod
    def _prepare(cls) -> None:
        warm_up()  # the moves and the ants' walk, compiled or loaded once, before the first call's clock

    def _prepare_for(self, problem) -> None:
        """The ants' walk and the local-search kernels this graph's settings run (a small graph:
        no granular moves)."""
        try:
            cfg = self.settings(int(problem.n), node_prizes=not np.any(problem.edge_weight))
        except (AttributeError, TypeError, ValueError, KeyError):  # a bad problem or parameter: plan() says so
            return
        if self.variant == "paper":
            warm_up(("plain",))
            return
        or_opt = {"off": False, "full": True}.get(cfg["or_opt"], cfg["or_opt"])
        kernels = moves.local_search_kernels(or_opt, self.gap_pairs, cfg["granular"], cfg["exchange"])
        warm_up(kernels | ruin.KERNELS if cfg["ruin"] > 0 else kernels)

    # ------------------------------------------------------------------ helpers
    def settings(self, n: int, node_prizes: bool = False) -> dict:
        """The values used on a graph of n nodes (``node_prizes``: a problem without edge
        weights): the parameters given, else :data:`DEFAULTS` of the variant and the
        problem's size class."""
        size = "large" if (self.variant == "mmas" and n > self.large_graph) else "small"
        if size == "small" and node_prizes and self.variant == "mmas":
            size = "small-nodes"
        cfg = dict(DEFAULTS[(self.variant, size)])
        for k in cfg:
            v = getattr(self, k)
            if v is not None:
                cfg[k] = v
        cfg["or_opt"] = {True: "full", False: "off", "true": "full", "false": "off"}.get(cfg["or_opt"], cfg["or_opt"])
        cfg["granular"] = bool(cfg["granular"])
        cfg["exchange"] = bool(cfg["exchange"])
        cfg["size_class"] = size
        return cfg

    def iteration_budget(self, n: int) -> int:
        """The iterations a graph of n nodes gets: ``large_iterations`` on a large graph when
        it is set, else ``iterations``, scaled by (scale_nodes / n)**2 on graphs above
        ``scale_nodes`` nodes when that is set."""
        if self.large_iterations is not None and self.settings(n)["size_class"] == "large":
            return int(self.large_iterations)
        if self.scale_nodes > 0 and n > self.scale_nodes:
            return max(1, int(self.iterations * (self.scale_nodes / n) ** 2))
        return int(self.iterations)

    def _local_search(self, data: RouteData, route, term, cfg: dict) -> list[int]:
        or_opt = {"off": False, "full": True}[cfg["or_opt"]] if cfg["or_opt"] != "granular" else "granular"
        return moves.local_search(data, route, term, use_or_opt=or_opt, gap_pairs=self.gap_pairs,
                                  granular=cfg["granular"], exchange=cfg["exchange"])

    def _plan(self, problem: RouteProblem, term, rng, seed, warm_start) -> RouteResult:
        data = route_data.compile_problem(problem)
        why = route_data.unreachable_message(data)
        if why is not None:
            return RouteResult(status=Status.INFEASIBLE, message=why)
        warm = route_data.warm_sequence(problem, data, warm_start)
        colony = self._colony(data, warm, term)
        n_iter = term.work_limit(self.iteration_budget(data.n))
        stopped_by = self._search(colony, term, rng, n_iter, random_start=warm is None)
        return self._result(problem, colony, stopped_by, n_iter, warm_used=warm is not None)

    def _colony(self, data: RouteData, warm, term) -> "_Colony":
        """The colony before the first iteration: the heuristic, the candidate
        lists, the pheromone (the warm start's trail laid on it), the incumbent
        (the smallest feasible route or the warm start, improved by local search)."""
        paper = self.variant == "paper"
        n = data.n
        eta = heuristic_matrix(data)
        cfg = self.settings(n, node_prizes=not data.has_weights)
        cand = None if (paper or cfg["candidates"] <= 0) else candidate_lists(eta, cfg["candidates"])
        tau_max = float(self.tau0)
        tau_min = 1e-12 if paper else mmas_tau_min(tau_max, n, self.p_best)
        tau = np.full((n, n), tau_max)
        best = route_data.initial_route(data)
        if warm is not None:
            best = warm
            deposit(tau, warm, self.q if paper else 0.0, data.symmetric)
            if not paper:
                tau *= 0.5
                deposit(tau, warm, tau_max * 0.5, data.symmetric)
        if not paper and cfg["ls_ants"] > 0:
            best = self._local_search(data, best, term, cfg)
        colony = _Colony(data=data, cfg=cfg, paper=paper, eta=eta, cand=cand, tau=tau, tau_max=tau_max,
                         tau_min=tau_min, alpha=float(self.alpha), beta=float(cfg["beta"]))
        colony.take(best)
        colony.walk, colony.walk_s = colony.best, colony.best_s  # the iterated-local-search walk
        return colony

    def _search(self, colony: "_Colony", term, rng, n_iter: int, random_start: bool) -> str:
        """Iterate until the work budget, the evaluation budget, the cap or
        convergence (``stop_after`` iterations without a better route) ends
        the search; returns what stopped it."""
        for it in range(n_iter):
            if term.expired():
                return "wall_clock"
            if term.evaluations_left() < self.ants:
                return "evaluation_budget"
            self._iteration(colony, term, rng, first_random=random_start and it == 0)
            stop_after = colony.cfg["stop_after"]
            if not colony.paper and stop_after > 0 and colony.since_best >= stop_after:
                return "converged"
        return "work_budget"

    def _iteration(self, colony: "_Colony", term, rng, first_random: bool) -> None:
        """One iteration: the ants build routes, the best distinct ones are
        improved, the best of them may replace the incumbent (else the walk is
        kicked), then the pheromone is updated (eq. 20) and the exponents decay."""
        routes, lengths, scores, ok, order = self._construct(colony, term, rng, first_random)
        if order is None:  # no ant built a feasible route
            colony.it_best.append(float("nan"))
            colony.it_mean.append(float("nan"))
            colony.record()
            return
        colony.it_best.append(float(scores[order[0]]))
        colony.it_mean.append(float(scores[ok].mean()))
        it_route, it_key = self._iteration_best(colony, routes, lengths, ok, order, term)
        improved = it_key > colony.best_key
        if improved:
            colony.take(it_route, it_key)
        elif not colony.paper:
            improved = self._kick(colony, term, rng)
        self._track_stall(colony, improved)
        self._update_pheromone(colony, it_route, it_key)
        colony.alpha *= colony.cfg["decay"]
        colony.beta *= colony.cfg["decay"]
        colony.record()

    def _construct(self, colony: "_Colony", term, rng, first_random: bool):
        """The ants' routes (``self.ants`` of them, booked as evaluations):
        ``(routes, lengths, scores, ok, order)``, ``order`` the ants by
        fitness, best first (None when no ant is feasible). The paper's
        variant starts without a warm start from random priorities over the
        adjacency."""
        data = colony.data
        if first_random and colony.paper:
            attract = np.isfinite(data.T).astype(float)  # random priority vectors over the adjacency
        else:
            if colony.eta_beta[0] != colony.beta:  # eta ** beta changes only when beta decays
                colony.eta_beta = (colony.beta, colony.eta ** colony.beta)
            attract = colony.tau ** colony.alpha * colony.eta_beta[1]
        routes, lengths, times, ok = construct_ants(data, attract, self.ants, rng, colony.cand)
        colony.evaluations += self.ants
        term.count(self.ants)
        times_b, scores = route_data.batch_time_score(data, routes, lengths)
        scores = np.where(ok, scores, -math.inf)
        if colony.paper:
            fit = np.where(ok, -route_data.mission_cost_batch(data, times_b, scores), -math.inf)
        else:
            fit = np.where(ok, scores - 1e-9 * times_b / max(data.budget, 1e-12), -math.inf)
        order = np.argsort(-fit, kind="stable")
        return routes, lengths, scores, ok, (order if np.isfinite(fit[order[0]]) else None)

    def _iteration_best(self, colony: "_Colony", routes, lengths, ok, order, term):
        """(route, key) of the iteration: the best of its best distinct ants
        (``ls_ants`` of them, improved by local search; the paper: the best ant)."""
        improved_routes = []
        seen = set()
        n_ls = 1 if colony.paper else max(1, colony.cfg["ls_ants"])
        for a in order:
            if len(improved_routes) >= n_ls or not ok[a]:
                break
            r = [int(v) for v in routes[a, :lengths[a]]]
            k = tuple(r)
            if k in seen:
                continue
            seen.add(k)
            if not colony.paper and colony.cfg["ls_ants"] > 0:
                r = self._improve(colony, r, term)
            improved_routes.append(r)
        it_route = it_key = None
        for r in improved_routes:
            kr = colony.key(r)
            if it_key is None or kr > it_key:
                it_key, it_route = kr, r
        return it_route, it_key

    def _improve(self, colony: "_Colony", r: list[int], term) -> list[int]:
        """Local search, memoised: converged colonies rebuild the same routes."""
        k = tuple(r)
        out = colony.memo.get(k)
        if out is None:
            out = self._local_search(colony.data, r, term, colony.cfg)
            if not term.expired():
                colony.memo[k] = out
        return out

    def _kick(self, colony: "_Colony", term, rng) -> bool:
        """Iterated local search: kick the walk's current route and re-optimise,
        up to ``kicks`` times; the walk moves on to equal or slightly worse
        routes (``accept_worse``) to leave a basin. Whether the incumbent improved."""
        for _ in range(colony.cfg["kicks"]):
            if term.expired():
                break
            if colony.cfg["ruin"] > 0 and rng.random() < colony.cfg["ruin"]:
                r = ruin.ruin_kick(colony.data, colony.walk, rng, colony.cfg["ruin_strength"])
            else:
                r = moves.perturb(colony.data, colony.walk, rng, self.kick_strength,
                                  granular=colony.cfg["granular"])
            r = self._local_search(colony.data, r, term, colony.cfg)
            rt, rs = route_data.seq_time(colony.data, r), route_data.seq_score(colony.data, r)
            kr = colony.key(r, rt, rs)
            if kr > colony.best_key:
                colony.best, colony.best_key, colony.best_t, colony.best_s = r, kr, rt, rs
                colony.walk, colony.walk_s = r, rs
                return True
            if self._walk_accepts(colony, r, rt, rs):
                colony.walk, colony.walk_s = r, rs
        return False

    @staticmethod
    def _walk_accepts(colony: "_Colony", r, rt: float, rs: float) -> bool:
        """Whether the walk moves on to the kicked route ``r`` (time rt s, score rs): a
        different route at most ``accept_worse`` of the best score worse; with
        ``accept_worse`` 0, a better one or one of the same score that is not longer (a
        walk over equal scores would otherwise drift to ever longer routes)."""
        if tuple(r) == tuple(colony.walk):
            return False
        frac = colony.cfg["accept_worse"]
        if 0 < colony.cfg["stall_after"] <= colony.since_best:
            frac = max(frac, colony.cfg["stall_accept"])
        tol = frac * abs(colony.best_s)
        if tol > 0:
            return rs >= colony.walk_s - tol - EPS
        return rs > colony.walk_s + EPS or (
            rs >= colony.walk_s - EPS and rt <= route_data.seq_time(colony.data, colony.walk) + EPS)

    def _track_stall(self, colony: "_Colony", improved: bool) -> None:
        """Iterations without a better route; a MAX-MIN restart after
        ``restart_after`` of them forgets the converged trail, keeps the best route."""
        if improved:
            colony.walk, colony.walk_s = colony.best, colony.best_s
            colony.stall = colony.since_best = 0
            return
        colony.stall += 1
        colony.since_best += 1
        if not colony.paper and colony.cfg["restart_after"] > 0 and colony.stall >= colony.cfg["restart_after"]:
            colony.tau.fill(colony.tau_max)
            colony.walk, colony.walk_s = colony.best, colony.best_s
            colony.stall = 0
            colony.restarts += 1

    def _update_pheromone(self, colony: "_Colony", it_route, it_key) -> None:
        """Eq. 20: evaporation, then the deposit of the iteration's route (the
        paper: Q / Omega) or, MAX-MIN, of the iteration's and the best route
        within [tau_min, tau_max]."""
        tau, sym = colony.tau, colony.data.symmetric
        tau *= (1.0 - self.rho)
        if colony.paper:
            omega = max(-it_key, 1e-12)
            deposit(tau, it_route, self.q / omega, sym)
            np.maximum(tau, colony.tau_min, out=tau)
        else:
            deposit(tau, it_route, 0.5 * self.rho * colony.tau_max, sym)
            deposit(tau, colony.best, 0.5 * self.rho * colony.tau_max, sym)
            np.clip(tau, colony.tau_min, colony.tau_max, out=tau)

    def _result(self, problem: RouteProblem, colony: "_Colony", stopped_by: str, n_iter: int,
                warm_used: bool) -> RouteResult:
        """The incumbent as the result, with what ended the search and the colony's record."""
        completed = colony.completed
        if stopped_by == "converged":
            msg = f"converged: no better route in the last {colony.cfg['stop_after']} of {completed} iterations"
        elif stopped_by == "work_budget":
            msg = f"{completed} iterations"
        else:
            why = "the wall-clock cap" if stopped_by == "wall_clock" else "the evaluation budget"
            msg = f"{why} ended the search after {completed} of {n_iter} iterations"
        res = route_data.make_result(problem, colony.data, colony.best, Status.VALID, msg,
                                     evaluations=colony.evaluations, history=colony.history,
                                     stopped_by=stopped_by, work_done=completed)
        res.info = {"variant": self.variant, "iterations_done": completed, "mission_cost": colony.mcost,
                    "iteration_best": colony.it_best, "iteration_mean": colony.it_mean,
                    "evaluations_unit": "constructed ants", "warm_start_used": warm_used,
                    "restarts": colony.restarts, "converged": stopped_by == "converged", "settings": colony.cfg}
        return res
