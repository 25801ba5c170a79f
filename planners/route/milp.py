"""``milp``: the exact route planner, an arc formulation solved with HiGHS through cvxpy.

Variables: x_a in {0, 1} for every directed arc a = (i, j) a route may use
(allowed, not in ``used_edges``, and not provably too long:
 S_i + T_ij + D_j > budget, with S / D the fastest times from the start / to
the end, removes it), y_i in {0, 1} for every node (visited).

    max   sum_a w_a x_a + sum_i p_i y_i
    s.t.  open path:  out(s) = 1, in(e) = 1, y_s = y_e = 1 (no arc into s, none out of e)
          closed tour: out(s) = in(s) <= 1, y_s = 1, y_i <= out(s)
          in(i) = out(i) = y_i                      (every other node)
          sum_a T_a x_a <= budget
          sum_{a into S} x_a >= y_k,  k in S, S not containing s     (subtour elimination)

Subtour elimination (``subtours="lazy"``, default): the connectivity cuts are
separated exactly on the LP relaxation (max-flow / min-cut from the start to
every fractional node, networkx) for up to ``lp_rounds`` rounds, then the MIP
is solved and every subtour of its solution is cut off, and the MIP is solved
again, until the solution has none. Every model solved along the way is a
relaxation of the true problem, so its optimum - or HiGHS's proven dual bound
``mip_dual_bound`` when the time limit stops it - is a valid upper bound on
the optimal score. ``subtours="mtz"`` uses the compact Miller-Tucker-Zemlin
constraints instead (one solve, weaker LP bound).

The incumbent: the route of the ``incumbent`` heuristic (``aco`` by default,
through the registry) or the warm start, whichever is better, polished by
the shared local search; every MIP solution's route is offered to it. The
result: status ``optimal`` when the proven bound meets the incumbent (within ``mip_rel_gap``; 0 by default: for integer
data a gap below 1 proves it), else ``valid``: the result carries the bound and the gap
(``stopped_by``: the node budget ``max_nodes``, or the wall-clock cap);
``infeasible`` when the end cannot be reached in time. cvxpy's HIGHS interface gives ``problem.value`` (the
incumbent), ``solver_stats.extra_stats`` (HiGHS's ``HighsInfo``: ``mip_dual_bound``,
``mip_gap``, ``primal_solution_status``) and status ``user_limit`` on the
time limit; the options ``time_limit``, ``mip_rel_gap``, ``mip_abs_gap`` are
passed to HiGHS as they are.
"""
from __future__ import annotations

import contextlib
import math
import warnings

import numpy as np

from planners.base import (
    Param,
    RoutePlannerBase,
    RouteProblem,
    RouteResult,
    Status,
    Termination,
)
from planners.route import data as route_data
from planners.route import moves
from planners.route.data import RouteData


class _LazySparse:
    """``scipy.sparse``, imported on first use (``synchron planners`` and the
    registry read this module's parameters without building a model)."""

    def __getattr__(self, name):
        import scipy.sparse

        return getattr(scipy.sparse, name)


sp = _LazySparse()


# =========================================================================== the model


class ArcModel:
    """Index sets and constraint matrices of the arc formulation (z = [x, y])."""

    def __init__(self, data: RouteData):
        self.data = data
        n, s, e = data.n, data.start, data.end
        T = data.T.copy()
        np.fill_diagonal(T, math.inf)
        S, _ = route_data.dijkstra(T, s)
        D = data.D
        ok = np.isfinite(T)
        if not data.closed:
            ok[:, s] = False
            ok[e, :] = False
        with np.errstate(invalid="ignore"):
            ok &= (S[:, None] + T + D[None, :]) <= data.budget + data.tol
        if data.closed:  # arcs back into the start: S_i + T_is <= budget
            ok[:, s] = np.isfinite(T[:, s]) & (S + T[:, s] <= data.budget + data.tol)
        self.tail, self.head = np.nonzero(ok)
        self.m = self.tail.size
        self.n = n
        self.node_ok = (S + D <= data.budget + data.tol)
        self.node_ok[s] = self.node_ok[e] = True
        m = self.m
        self.N = m + n
        self.cost = np.concatenate([data.W[self.tail, self.head], data.P])
        self.time = data.T[self.tail, self.head]
        ar = np.arange(m)
        # in/out incidence (n x m)
        self.IN = sp.csr_matrix((np.ones(m), (self.head, ar)), shape=(n, m))
        self.OUT = sp.csr_matrix((np.ones(m), (self.tail, ar)), shape=(n, m))
        self.cuts: list[tuple[frozenset, int]] = []
        self._cut_keys: set = set()

    # ------------------------------------------------------------------ rows
    def base_rows(self):
        """(A_eq, b_eq, A_ub, b_ub) without subtour cuts."""
        d = self.data
        n, m, s, e = self.n, self.m, d.start, d.end
        I = sp.identity(n, format="csr")
        eq_rows, eq_b, ub_rows, ub_b = [], [], [], []
        others = np.array([v for v in range(n) if v != s and v != e], int)
        # in(v) - y_v = 0, out(v) - y_v = 0 for the other nodes
        if others.size:
            eq_rows.append(sp.hstack([self.IN[others], -I[others]]))
            eq_rows.append(sp.hstack([self.OUT[others], -I[others]]))
            eq_b += [np.zeros(others.size)] * 2
        ys = sp.csr_matrix(([1.0], ([0], [m + s])), shape=(1, m + n))
        eq_rows.append(ys)
        eq_b.append(np.ones(1))
        if d.closed:
            eq_rows.append(sp.hstack([self.OUT[[s]] - self.IN[[s]], sp.csr_matrix((1, n))]))
            eq_b.append(np.zeros(1))
            ub_rows.append(sp.hstack([self.OUT[[s]], sp.csr_matrix((1, n))]))
            ub_b.append(np.ones(1))
            if others.size:  # y_v <= out(s)
                ub_rows.append(sp.hstack([-sp.csr_matrix(np.ones((others.size, 1))) @ self.OUT[[s]], I[others]]))
                ub_b.append(np.zeros(others.size))
        else:
            eq_rows.append(sp.hstack([self.OUT[[s]], sp.csr_matrix((1, n))]))
            eq_rows.append(sp.hstack([self.IN[[e]], sp.csr_matrix((1, n))]))
            ye = sp.csr_matrix(([1.0], ([0], [m + e])), shape=(1, m + n))
            eq_rows.append(ye)
            eq_b += [np.ones(1)] * 3
        ub_rows.append(sp.csr_matrix(np.concatenate([self.time, np.zeros(n)])[None, :]))
        ub_b.append(np.array([d.budget]))
        A_eq = sp.vstack(eq_rows).tocsr()
        A_ub = sp.vstack(ub_rows).tocsr()
        return A_eq, np.concatenate(eq_b), A_ub, np.concatenate(ub_b)

    def add_cut(self, S, k: int) -> bool:
        """sum_{a into S} x_a >= y_k; returns False if already present."""
        key = (frozenset(int(v) for v in S), int(k))
        if key in self._cut_keys:
            return False
        self._cut_keys.add(key)
        self.cuts.append(key)
        return True

    def cut_rows(self):
        """Cut rows as  -sum_{a into S} x_a + y_k <= 0."""
        if not self.cuts:
            return None
        rows, cols, vals = [], [], []
        inside = np.zeros(self.n, bool)
        for r, (S, k) in enumerate(self.cuts):
            inside[:] = False
            inside[list(S)] = True
            arcs = np.flatnonzero(inside[self.head] & ~inside[self.tail])
            rows += [r] * (arcs.size + 1)
            cols += arcs.tolist() + [self.m + k]
            vals += [-1.0] * arcs.size + [1.0]
        return sp.csr_matrix((vals, (rows, cols)), shape=(len(self.cuts), self.N))

    def mtz_rows(self):
        """MTZ: u_j >= u_i + 1 - n (1 - x_ij) for arcs with j != s (u appended after z)."""
        n, s = self.n, self.data.start
        arcs = np.flatnonzero(self.head != s)
        k = arcs.size
        r = np.arange(k)
        # u_i - u_j + n x_ij <= n - 1
        X = sp.csr_matrix((np.full(k, float(n)), (r, arcs)), shape=(k, self.N))
        U = sp.csr_matrix((np.concatenate([np.ones(k), -np.ones(k)]),
                           (np.concatenate([r, r]), np.concatenate([self.tail[arcs], self.head[arcs]]))),
                          shape=(k, n))
        return sp.hstack([X, U]).tocsr(), np.full(k, n - 1.0)

    # ------------------------------------------------------------------ solutions
    def arcs_of(self, z, thr: float = 0.5):
        return [(int(self.tail[a]), int(self.head[a])) for a in np.flatnonzero(z[:self.m] > thr)]

    def start_path(self, z) -> list[int]:
        """The start's path in an integer solution (stops at the end or when it closes)."""
        d = self.data
        succ = dict(self.arcs_of(z))
        r = [d.start]
        seen = {d.start}
        while r[-1] in succ:
            v = succ[r[-1]]
            r.append(v)
            if v == d.end or v in seen:
                break
            seen.add(v)
        if d.closed and len(r) == 1:
            r = [d.start, d.start]
        return r

    def subtours(self, z) -> list[list[int]]:
        """Cycles of an integer solution that avoid the start."""
        succ = dict(self.arcs_of(z))
        on_path = set(self.start_path(z))
        out, seen = [], set(on_path)
        for v in list(succ):
            if v in seen:
                continue
            cyc = [v]
            seen.add(v)
            w = succ.get(v)
            while w is not None and w not in seen:
                cyc.append(w)
                seen.add(w)
                w = succ.get(w)
            out.append(cyc)
        return out

    def separate(self, z, eps: float = 1e-6, max_cuts: int = 200) -> int:
        """Add violated connectivity cuts of a fractional solution (min cut start -> k)."""
        import networkx as nx

        d = self.data
        x = z[:self.m]
        y = z[self.m:]
        sup = np.flatnonzero(x > eps)
        G = nx.DiGraph()
        G.add_nodes_from(range(self.n))
        for a in sup:
            G.add_edge(int(self.tail[a]), int(self.head[a]), capacity=float(x[a]))
        added = 0
        done = set()
        for k in np.argsort(-y, kind="stable"):  # (ties by index: an unstable sort orders them by the CPU)
            k = int(k)
            if y[k] <= eps or k == d.start or k in done:
                continue
            val, (reach, rest) = nx.minimum_cut(G, d.start, k)
            if val < y[k] - eps:
                S = frozenset(rest)
                inflow = val
                for j in S:
                    if y[j] > inflow + eps and j != d.start:
                        added += self.add_cut(S, j)
                        done.add(j)
                if added >= max_cuts:
                    break
        return added


# =========================================================================== the planner


def _solve(model: ArcModel, A_eq, b_eq, A_ub, b_ub, integer: bool, time_limit: float, opts: dict,
           extra_cols: int = 0, extra_ub: float = 0.0, nodes=None):
    """One cvxpy / HiGHS solve. Returns (status, z or None, objective (score), dual bound (score) or None).
    ``nodes`` (a one-element list) gets the branch-and-bound nodes HiGHS used added to it; its
    ``mip_max_nodes`` option caps them."""
    import cvxpy as cp

    N = model.N
    lb = np.zeros(N + extra_cols)
    ub = np.ones(N + extra_cols)
    ub[model.m:N] = model.node_ok.astype(float)
    if extra_cols:
        ub[N:] = extra_ub
    ints = list(range(N)) if integer else []
    z = cp.Variable(N + extra_cols, bounds=[lb, ub], integer=bool(ints)) if not extra_cols else None
    if extra_cols:  # x, y integer; MTZ potentials continuous
        zi = cp.Variable(N, bounds=[lb[:N], ub[:N]], integer=integer)
        zu = cp.Variable(extra_cols, bounds=[lb[N:], ub[N:]])
        zz = cp.hstack([zi, zu])
    else:
        zz = z
    c = np.concatenate([model.cost, np.zeros(extra_cols)])
    cons = [A_eq @ zz == b_eq, A_ub @ zz <= b_ub]
    prob = cp.Problem(cp.Minimize(-(c @ zz)), cons)
    with warnings.catch_warnings(), _quiet_stdout(not opts.get("verbose")):
        warnings.simplefilter("ignore")
        try:
            prob.solve(solver="HIGHS", time_limit=max(time_limit, 0.01), **opts)
        except cp.error.SolverError as exc:
            return "error:" + str(exc), None, None, None
    info = prob.solver_stats.extra_stats if prob.solver_stats is not None else None
    if nodes is not None and integer and info is not None:
        nodes[0] += max(int(getattr(info, "mip_node_count", 0)), 0)
    zval = (zi.value if extra_cols else z.value)
    has_sol = zval is not None and (not integer or info is None or info.primal_solution_status == 2)
    obj = -float(prob.value) if has_sol and prob.value is not None and np.isfinite(prob.value) else None
    bound = None
    if prob.status == "optimal" and obj is not None:
        bound = obj if not integer else -float(info.mip_dual_bound)
    elif integer and info is not None and np.isfinite(info.mip_dual_bound):
        bound = -float(info.mip_dual_bound)
    return prob.status, (np.asarray(zval, float) if has_sol else None), obj, bound


class MILPPlanner(RoutePlannerBase):
    """Exact arc-formulation MILP (cvxpy + HiGHS); see the module docstring.

    subtours : "lazy" (connectivity cuts: LP separation, then cuts on MIP
        subtours, re-solved) or "mtz" (compact MTZ constraints, one solve).
    mip_rel_gap : relative gap at which HiGHS stops (0: prove optimality).
    lp_rounds : maximum LP cutting-plane rounds before the MIP ("lazy").
    max_nodes : the work budget: branch-and-bound nodes over all MIP solves
        (HiGHS's ``mip_max_nodes``; HiGHS is deterministic for a node limit).
    incumbent : registry spec of the route planner whose answer is the
        starting incumbent (default ``aco``: the MILP never returns less than
        the heuristic; a warm start is used too); "" for greedy insertion +
        local search.
    threads : HiGHS threads (0: HiGHS's default).
    verbose : print HiGHS's log.
    """

    name = "milp"
    summary = "exact arc-formulation MILP with subtour cuts (cvxpy + HiGHS): optimum, or incumbent + bound"
    notes = ("exponential in the worst case: beyond ~60-100 nodes expect the heuristic's route with a proven "
             "bound and a gap (optimal=false); aco>milp and milp (incumbent=aco) are the certified choice")
    work_unit = "MIP nodes"
    work_param = "max_nodes"
    evaluation_unit = "LP and MIP solves"
    params = {
        "subtours": Param("str", choices=("lazy", "mtz"), doc="subtour elimination: lazy cuts or MTZ"),
        "mip_rel_gap": Param("float", 0.0, 1.0, doc="relative gap at which HiGHS stops (0: prove optimality)"),
        "lp_rounds": Param("int", 0, 100_000, doc="LP cutting-plane rounds before the MIP"),
        "max_nodes": Param("int", 0, 10**9, doc="branch-and-bound nodes over all MIP solves: the work budget"),
        "incumbent": Param("str", doc="route planner spec of the starting incumbent ('' : greedy + local search)"),
        "threads": Param("int", 0, 256, doc="HiGHS threads (0: its default)"),
        "verbose": Param("bool", doc="print HiGHS's log"),
    }

    def _check_param_rules(self):
        if self.incumbent:
            from planners.registry import SpecError, make

            try:
                make("route", self.incumbent)
            except SpecError as exc:
                return "incumbent", str(exc)
        return None

    def __init__(self, subtours: str = "lazy", mip_rel_gap: float = 0.0, lp_rounds: int = 30,
                 max_nodes: int = 20000, incumbent: str = "aco", threads: int = 0, verbose: bool = False):
        self.subtours = subtours
        self.mip_rel_gap = mip_rel_gap
        self.lp_rounds = lp_rounds
        self.max_nodes = max_nodes
        self.incumbent = incumbent
        self.threads = threads
        self.verbose = verbose

    def _start_route(self, problem: RouteProblem, data: RouteData, term, seed: int, warm_start):
        """The starting incumbent (internal sequence): the better of the warm
        start and the ``incumbent`` heuristic's route (or greedy + local search)."""
        cands = []
        warm = route_data.warm_sequence(problem, data, warm_start)
        if warm is not None:
            cands.append(warm)
        if self.incumbent:
            from planners.registry import make

            cap = 0.3 * term.remaining() if term.realtime else term.remaining()
            h = make("route", self.incumbent).plan(problem, term.stage(cap), seed=seed, warm_start=warm_start)
            if h.feasible and h.sequence:
                cands.append(route_data.to_internal(data, h.sequence))
        if not cands:
            sub = (term | Termination(0.1 * term.wall_s)).start() if term.realtime else term
            inc = route_data.initial_route(data)
            cands.append(moves.insert_nodes(data, inc, sub))
        sub = (term | Termination(0.1 * term.wall_s)).start() if term.realtime else term
        cands = [moves.local_search(data, c, sub) for c in cands]
        return max(cands, key=lambda c: (route_data.seq_score(data, c), -route_data.seq_time(data, c)))

    def _options(self, data: RouteData) -> dict:
        opts = {"mip_rel_gap": float(self.mip_rel_gap), "verbose": bool(self.verbose)}
        integral = all(np.allclose(v, np.round(v)) for v in (data.P, data.W))
        opts["mip_abs_gap"] = 1.0 - 1e-6 if integral else 1e-6
        if self.threads > 0:
            opts["threads"] = int(self.threads)
        return opts

    def _plan(self, problem: RouteProblem, term, rng, seed, warm_start) -> RouteResult:
        data = route_data.compile_problem(problem)
        why = route_data.unreachable_message(data)
        if why is not None:
            return RouteResult(status=Status.INFEASIBLE, message=why, bound=0.0)
        opts = self._options(data)
        inc = self._start_route(problem, data, term, seed, warm_start)  # the incumbent (and fallback)
        search = _Search(self, problem, data, term, inc, opts)
        # the model's size: building it takes some 3 us per candidate arc (it cannot be interrupted)
        n_arcs = int(np.isfinite(data.T).sum())
        if term.expired() or term.remaining() < 3e-6 * n_arcs + 0.05:
            return search.no_time_to_build(n_arcs)
        search.build()
        if self.subtours == "mtz":
            return search.mtz()
        return search.cutting_planes() or search.lazy_mip()


class _Search:
    """One MILP search: the arc model, the incumbent route (internal
    sequence) and its score, the best proven bound, the solves and MIP nodes
    done; the phases are :meth:`mtz` (one compact solve) or
    :meth:`cutting_planes` on the LP relaxation then :meth:`lazy_mip`."""

    def __init__(self, planner: MILPPlanner, problem: RouteProblem, data: RouteData, term, inc, opts: dict):
        self.planner, self.problem, self.data, self.term, self.opts = planner, problem, data, term, opts
        self.integral = all(np.allclose(v, np.round(v)) for v in (data.P, data.W))
        self.inc, self.inc_s = inc, route_data.seq_score(data, inc)
        self.node_limit = term.work_limit(planner.max_nodes)
        self.nodes = [0]  # MIP nodes over all solves (``_solve`` adds to it)
        self.rounds = {"lp": 0, "mip": 0, "cuts": 0}
        self.model = None
        self.bound = math.inf

    def build(self) -> None:
        """The arc model, its base rows, and a trivial valid bound: every
        prize, and the best outgoing weight of every node."""
        data = self.data
        self.model = ArcModel(data)
        self.A_eq, self.b_eq, self.A_ub0, self.b_ub0 = self.model.base_rows()
        self.bound = float(np.maximum(data.P, 0).sum()
                           + np.maximum(np.where(np.isfinite(data.T), data.W, 0), 0).max(1).sum())

    # ------------------------------------------------------------------ budget
    def margin(self) -> float:
        """Seconds a solve may take: what is left of the cap, less a reserve."""
        return self.term.remaining() - 0.05 - 0.02 * self.term.wall_s

    def nodes_left(self) -> int:
        return max(self.node_limit - self.nodes[0], 0)

    def fits(self) -> bool:
        """Is there time for one more solve? (cvxpy's compilation cannot be interrupted:
        about 3 us per arc and cut, doubled for safety)."""
        return self.margin() > 6e-6 * (self.model.m + len(self.model.cuts) * 8) + 0.02

    def budget_stop(self):
        """Why the search must stop now (None: it may go on)."""
        if not self.fits():
            self.term.cap_hit = True
            return "wall_clock"
        if self.nodes_left() <= 0:
            return "work_budget"
        return None

    def ran_out(self) -> str:
        """What ended a solve that stopped early: the node budget or the cap."""
        return "work_budget" if self.nodes_left() <= 0 else "wall_clock"

    # ------------------------------------------------------------------ incumbent and bound
    def offer(self, route) -> None:
        """A MIP solution's route becomes the incumbent when feasible and better."""
        if route is None or not route_data.is_feasible(self.data, route):
            return
        route = moves.insert_nodes(self.data, route)
        s = route_data.seq_score(self.data, route)
        if s > self.inc_s + route_data.EPS:
            self.inc, self.inc_s = route, s

    def closed(self) -> bool:
        """Does the incumbent meet the bound (for integer data: within less than 1)?"""
        return self.bound <= self.inc_s + (1.0 - 1e-6 if self.integral else 1e-9)

    def rows_with_cuts(self):
        C = self.model.cut_rows()
        if C is None:
            return self.A_ub0, self.b_ub0
        return sp.vstack([self.A_ub0, C]).tocsr(), np.concatenate([self.b_ub0, np.zeros(C.shape[0])])

    def add_cuts(self, cycles) -> None:
        for S in cycles:
            for k in S:
                self.rounds["cuts"] += self.model.add_cut(S, k)

    # ------------------------------------------------------------------ results
    def finish(self, status, seq, msg, stopped_by="converged") -> RouteResult:
        b = self.bound
        if self.integral and math.isfinite(b):
            b = math.floor(b + 1e-6)
        if status == Status.TIMEOUT and seq is not None:
            status = Status.VALID  # the incumbent satisfies the constraints; the gap says how good it is
        if self.term.cap_hit:
            stopped_by = "wall_clock"
        rounds = self.rounds
        res = route_data.make_result(self.problem, self.data, seq, status, msg, bound=(b if math.isfinite(b) else None),
                                     evaluations=rounds["mip"] + rounds["lp"], stopped_by=stopped_by,
                                     work_done=self.nodes[0])
        res.history = [res.score]
        res.info = {"rounds": dict(rounds), "arcs": self.model.m, "subtours": self.planner.subtours,
                    "evaluations_unit": "LP and MIP solves", "mip_nodes": self.nodes[0],
                    "node_limit": self.node_limit}
        if res.optimal is False:
            res.message += f"; proven bound {res.bound:g}, gap {100 * (res.gap or 0):.2f} %"
        return res

    def no_time_to_build(self, n_arcs: int) -> RouteResult:
        """The cap leaves no time to build the model: the incumbent heuristic's route."""
        self.term.cap_hit = True
        res = route_data.make_result(self.problem, self.data, self.inc, Status.VALID,
                                     f"the wall-clock cap left no time to build the MILP ({n_arcs} arcs): "
                                     "the incumbent heuristic's route", stopped_by="wall_clock")
        res.info = {"rounds": self.rounds, "arcs": n_arcs, "subtours": self.planner.subtours}
        return res

    # ------------------------------------------------------------------ phases
    def mtz(self) -> RouteResult:
        """The compact Miller-Tucker-Zemlin model, solved once."""
        why = self.budget_stop()
        if why:
            return self.finish(Status.TIMEOUT, self.inc, "no budget left for the MTZ model", why)
        model = self.model
        M, bm = model.mtz_rows()
        A_eq2 = sp.hstack([self.A_eq, sp.csr_matrix((self.A_eq.shape[0], model.n))]).tocsr()
        A_ub2 = sp.vstack([sp.hstack([self.A_ub0, sp.csr_matrix((self.A_ub0.shape[0], model.n))]), M]).tocsr()
        st, z, obj, b = _solve(model, A_eq2, self.b_eq, A_ub2, np.concatenate([self.b_ub0, bm]), True, self.margin(),
                               {**self.opts, "mip_max_nodes": self.nodes_left()}, extra_cols=model.n,
                               extra_ub=float(model.n), nodes=self.nodes)
        self.rounds["mip"] += 1
        if b is not None:
            self.bound = min(self.bound, b)
        if st == "infeasible":
            return self.finish(Status.INFEASIBLE, None, "the MILP is infeasible")
        if z is not None:
            self.offer(model.start_path(z))
        if st == "optimal" and z is not None:
            seq = model.start_path(z)
            self.bound = min(self.bound, obj)
            return self.finish(Status.VALID, seq, "optimal (MTZ)")
        return self.finish(Status.TIMEOUT, self.inc, f"HiGHS stopped: {st}", self.ran_out())

    def cutting_planes(self) -> RouteResult | None:
        """LP cutting planes (up to ``lp_rounds``): the bound tightens; a result
        when the incumbent meets it, else None (the MIP follows)."""
        for _ in range(self.planner.lp_rounds):
            if not self.fits():
                self.term.cap_hit = True
                break
            A_ub, b_ub = self.rows_with_cuts()
            st, z, obj, b = _solve(self.model, self.A_eq, self.b_eq, A_ub, b_ub, False, self.margin(), self.opts)
            self.rounds["lp"] += 1
            if st == "infeasible":
                return self.finish(Status.INFEASIBLE, None, "the LP relaxation is infeasible")
            if st != "optimal" or z is None:
                break
            self.bound = min(self.bound, obj)
            added = self.model.separate(z)
            self.rounds["cuts"] += added
            if added == 0 or self.closed():
                break
        if self.closed():
            return self.finish(Status.VALID, self.inc, "optimal (the incumbent meets the LP bound)")
        return None

    def lazy_mip(self) -> RouteResult:
        """The MIP, re-solved with every subtour of its solution cut off, until
        its solution has none, the incumbent meets the bound, or a budget ends it."""
        model = self.model
        while True:
            why = self.budget_stop()
            if why:
                return self.finish(Status.TIMEOUT, self.inc, "the " + ("node budget" if why == "work_budget" else
                                                                       "wall-clock cap") + " ended the search", why)
            A_ub, b_ub = self.rows_with_cuts()
            st, z, obj, b = _solve(model, self.A_eq, self.b_eq, A_ub, b_ub, True, self.margin(),
                                   {**self.opts, "mip_max_nodes": self.nodes_left()}, nodes=self.nodes)
            self.rounds["mip"] += 1
            if b is not None:
                self.bound = min(self.bound, b)
            if st == "infeasible":
                return self.finish(Status.INFEASIBLE, None, "the MILP is infeasible")
            if z is None:
                return self.finish(Status.TIMEOUT, self.inc, f"HiGHS stopped without a solution ({st})",
                                   self.ran_out())
            cyc = model.subtours(z)
            self.offer(model.start_path(z))
            if not cyc and st == "optimal":
                seq = model.start_path(z)
                if route_data.seq_score(self.data, seq) + route_data.EPS < self.inc_s:  # cannot happen: the MIP is exact
                    seq = self.inc
                return self.finish(Status.VALID, seq, f"optimal after {self.rounds['mip']} MIP solves")
            if st != "optimal":
                self.add_cuts(cyc)
                return self.finish(Status.TIMEOUT, self.inc, f"the budget ended the search ({st})", self.ran_out())
            self.add_cuts(cyc)
            if self.closed():
                return self.finish(Status.VALID, self.inc, "optimal (the incumbent meets the bound)")


@contextlib.contextmanager
def _quiet_stdout(active: bool = True):
    """Send the C library's stdout (HiGHS prints a banner even when told to be
    quiet) to /dev/null for the duration of a solve."""
    if not active:
        yield
        return
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
