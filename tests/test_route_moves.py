"""The compiled route evaluation and local-search moves: numpy-exact sums,
candidate lists, each move against a brute-force check of its neighbourhood,
known improvements of known bad routes, and determinism."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from planners.base import RouteProblem, Termination
from planners.route import data as route_data
from planners.route import moves
from planners.route.data import EPS


def circle_problem(n: int = 12, closed: bool = True, budget: float = 1e9, prizes=None) -> RouteProblem:
    """n points on a circle of radius 100 (node 0 the depot): the optimal tour is the circle order."""
    ang = 2 * math.pi * np.arange(n) / n
    xy = 100.0 * np.column_stack([np.cos(ang), np.sin(ang)])
    T = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    P = np.ones(n) if prizes is None else np.asarray(prizes, float)
    return RouteProblem(travel_time=T, time_budget_s=budget, start=0, end=0 if closed else n - 1, node_prize=P)


def random_problem(seed: int, n: int, symmetric: bool, weights: bool, closed: bool = True) -> RouteProblem:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, (n, 2))
    T = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    if not symmetric:
        T = T * rng.uniform(1.0, 1.3, (n, n))
    W = np.zeros((n, n))
    if weights:
        W = np.where(rng.random((n, n)) < 0.3, rng.integers(1, 5, (n, n)), 1).astype(float)
        W = np.maximum(W, W.T)
    return RouteProblem(travel_time=T, time_budget_s=float(rng.uniform(1.5, 3.0) * 100), start=0,
                        end=0 if closed else n - 1, edge_weight=W, node_prize=rng.uniform(0, 10, n).round(2))


def circle_length(n: int) -> float:
    return n * 2 * 100.0 * math.sin(math.pi / n)


def key(d, r):
    return route_data.seq_score(d, r), -route_data.seq_time(d, r)


def improves(d, new, old) -> bool:
    (s1, t1), (s0, t0) = key(d, new), key(d, old)
    return s1 > s0 + EPS or (s1 >= s0 - EPS and t1 > t0 + EPS)


# ----------------------------------------------------------------------- sums and candidate lists


def test_compiled_sum_is_numpy_sum_bit_for_bit():
    rng = np.random.default_rng(0)
    for n in [0, 1, 7, 8, 9, 127, 128, 129, 255, 256, 257, 1000, 4099]:
        a = rng.uniform(0, 1e4, n) * 10.0 ** rng.integers(-6, 3, n)
        assert route_data.np_sum(a) == a.sum()  # exact: the same rounding, so the same decisions


def test_route_time_and_score_match_the_numpy_definitions():
    p = random_problem(3, 30, symmetric=False, weights=True)
    d = route_data.compile_problem(p)
    r = np.array([0, *np.random.default_rng(1).permutation(np.arange(1, 30))[:20], 0], np.int64)
    assert route_data.seq_time(d, r) == float(d.T[r[:-1], r[1:]].sum())
    assert route_data.seq_score(d, r) == float(d.P[np.unique(r)].sum()) + float(d.W[r[:-1], r[1:]].sum())


def test_candidate_lists_are_the_fastest_successors_and_predecessors():
    p = random_problem(5, 25, symmetric=False, weights=False)
    d = route_data.compile_problem(p)
    K = d.near.shape[1]
    for v in range(d.n):
        out = np.delete(d.T[v], v)
        inn = np.delete(d.T[:, v], v)
        assert sorted(d.T[v, d.near[v]]) == sorted(np.sort(out)[:K])
        assert sorted(d.T[d.near_in[v], v]) == sorted(np.sort(inn)[:K])
        assert v not in d.near[v] and v not in d.near_in[v]
        assert np.all(np.diff(d.T[v, d.near[v]]) >= 0)  # fastest first


# ----------------------------------------------------------------------- moves on known bad routes


def test_two_opt_uncrosses_a_tour_to_the_circle():
    n = 12
    d = route_data.compile_problem(circle_problem(n))
    bad = [0, 1, 2, 8, 7, 6, 5, 4, 3, 9, 10, 11, 0]  # one reversed stretch: two crossing edges
    assert route_data.seq_time(d, bad) > circle_length(n) + 1
    r = moves.two_opt(d, bad)
    assert route_data.seq_time(d, r) == pytest.approx(circle_length(n))
    assert sorted(r[1:-1]) == list(range(1, n))


@pytest.mark.parametrize("mode", ["full", "granular"])
def test_or_opt_moves_a_misplaced_node_back(mode):
    n = 16
    d = route_data.compile_problem(circle_problem(n))
    bad = [0, 1, 2, 3, 5, 6, 7, 8, 9, 10, 4, 11, 12, 13, 14, 15, 0]  # node 4 out of place
    r = moves.or_opt(d, bad) if mode == "full" else moves.or_opt_granular(d, bad)
    assert route_data.seq_time(d, r) == pytest.approx(circle_length(n))


def test_insertion_fills_the_budget_with_the_best_ratio_nodes():
    # open path 0 -> 5 along a line; node 2 is on the way (free time), node 4 is a detour
    xy = np.array([[0, 0], [50, 40], [20, 0], [80, 30], [60, 50], [100, 0]], float)
    T = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    p = RouteProblem(travel_time=T, time_budget_s=float(T[0, 5]) + 1.0, start=0, end=5,
                     node_prize=[0, 5, 3, 5, 5, 0])
    d = route_data.compile_problem(p)
    r = moves.insert_nodes(d, route_data.initial_route(d))
    assert r == [0, 2, 5]


def test_replace_swaps_a_poor_node_for_a_better_one():
    n = 12
    prizes = np.ones(n)
    prizes[6] = 10.0  # the opposite point is worth ten times more
    p = circle_problem(n, budget=2 * 100.0 * 2 + 1.0, prizes=prizes)  # a round trip across the circle
    d = route_data.compile_problem(p)
    r = moves.replace_nodes(d, [0, 5, 0])
    assert r == [0, 6, 0]


# ----------------------------------------------------------------------- local optimality (brute force)


def two_opt_neighbours(r):
    for i in range(len(r) - 3):
        for j in range(i + 2, len(r) - 1):
            yield r[:i + 1] + r[i + 1:j + 1][::-1] + r[j + 1:]


def or_opt_neighbours(r, seg_max=3, reverse=True):
    L = len(r)
    for k in range(1, seg_max + 1):
        for p in range(1, L - k):
            seg = r[p:p + k]
            rest = r[:p] + r[p + k:]
            for q in range(len(rest) - 1):
                for s in ([seg, seg[::-1]] if (reverse and k > 1) else [seg]):
                    yield rest[:q + 1] + s + rest[q + 1:]


@pytest.mark.parametrize("symmetric", [True, False])
def test_two_opt_and_or_opt_leave_no_improving_move(symmetric):
    for seed in range(4):
        p = random_problem(seed, 11, symmetric=symmetric, weights=seed % 2 == 1)
        d = route_data.compile_problem(p)
        r = list(range(11)) + [0]
        d.budget = route_data.seq_time(d, r) + 1.0
        r2 = moves.two_opt(d, r)
        assert route_data.is_feasible(d, r2) and (improves(d, r2, r) or r2 == r)
        assert not any(improves(d, x, r2) and route_data.is_feasible(d, x) for x in two_opt_neighbours(r2))
        r3 = moves.or_opt(d, r2)
        assert not any(improves(d, x, r3) and route_data.is_feasible(d, x)
                       for x in or_opt_neighbours(r3, reverse=d.symmetric))


def test_granular_or_opt_is_a_local_optimum_of_its_candidate_moves():
    p = random_problem(9, 60, symmetric=True, weights=False)
    d = route_data.compile_problem(p)
    order = np.random.default_rng(2).permutation(np.arange(1, 60)).tolist()
    r = [0, *order, 0]
    d.budget = route_data.seq_time(d, r) + 1.0
    g = moves.or_opt_granular(d, r)
    assert route_data.seq_time(d, g) < 0.6 * route_data.seq_time(d, r)
    assert sorted(g) == sorted(r)
    near_in = {v: set(d.near_in[v].tolist()) for v in range(d.n)}
    near_out = {v: set(d.near[v].tolist()) for v in range(d.n)}
    # no improving move of the granular neighbourhood remains
    L = len(g)
    for k in range(1, 4):
        for pp in range(1, L - k):
            seg = g[pp:pp + k]
            rest = g[:pp] + g[pp + k:]
            for q in range(len(rest) - 1):
                for s in ([seg, seg[::-1]] if k > 1 else [seg]):
                    u, v = rest[q], rest[q + 1]
                    if u not in near_in[s[0]] and v not in near_out[s[-1]]:
                        continue
                    x = rest[:q + 1] + s + rest[q + 1:]
                    assert not improves(d, x, g)


def test_moves_keep_routes_feasible_and_elementary():
    for seed, (sym, w, closed) in enumerate(itertools.product([True, False], [True, False], [True, False])):
        p = random_problem(seed, 30, symmetric=sym, weights=w, closed=closed)
        d = route_data.compile_problem(p)
        r = moves.insert_nodes(d, route_data.initial_route(d))
        rng = np.random.default_rng(seed)
        for _ in range(4):
            kicked = moves.perturb(d, r, rng, 0.4)
            assert route_data.is_feasible(d, kicked)
            r = moves.local_search(d, kicked, use_or_opt="granular")
            assert route_data.is_feasible(d, r) and p.check_route(route_data.to_external(d, r)) is None
            assert r == kicked or improves(d, r, kicked)  # local search never returns a worse route


def test_local_search_is_deterministic():
    p = random_problem(4, 80, symmetric=False, weights=True)
    d = route_data.compile_problem(p)
    outs = []
    for _ in range(2):
        rng = np.random.default_rng(11)
        r = moves.insert_nodes(d, route_data.initial_route(d))
        for _ in range(5):
            r = moves.local_search(d, moves.perturb(d, r, rng, 0.3), use_or_opt="granular")
        outs.append(r)
    assert outs[0] == outs[1]


def test_granular_two_opt_uncrosses_and_leaves_no_improving_candidate_move():
    n = 12
    d = route_data.compile_problem(circle_problem(n))
    bad = [0, 1, 2, 8, 7, 6, 5, 4, 3, 9, 10, 11, 0]
    assert route_data.seq_time(d, moves.two_opt_granular(d, bad)) == pytest.approx(circle_length(n))
    for sym in (True, False):
        p = random_problem(7, 70, symmetric=sym, weights=not sym)
        d = route_data.compile_problem(p)
        r = [0, *np.random.default_rng(3).permutation(np.arange(1, 70)).tolist(), 0]
        d.budget = route_data.seq_time(d, r) + 1.0
        g = moves.two_opt_granular(d, r)
        assert sorted(g) == sorted(r) and (improves(d, g, r) or g == r)
        if not d.has_weights:  # pure time: a random tour shrinks to a fraction
            assert route_data.seq_time(d, g) < 0.25 * route_data.seq_time(d, r)
        out = {v: set(d.near[v].tolist()) for v in range(d.n)}
        inn = {v: set(d.near_in[v].tolist()) for v in range(d.n)}
        for i in range(len(g) - 3):
            for j in range(i + 2, len(g) - 1):
                # a candidate move: a new edge g[i] -> g[j] with g[j] a fast successor, or g[j+1]'s
                # new predecessor g[i+1] among its fast predecessors
                if g[j] in out[g[i]] or g[i + 1] in inn[g[j + 1]]:
                    x = g[:i + 1] + g[i + 1:j + 1][::-1] + g[j + 1:]
                    assert not (improves(d, x, g) and route_data.is_feasible(d, x)), (sym, i, j)


def test_granular_insertion_reaches_a_full_insertion_optimum():
    # nothing insertable remains after the granular insertion (it checks every edge before it stops)
    for seed in range(3):
        p = random_problem(seed, 60, symmetric=seed != 1, weights=seed == 2, closed=seed != 0)
        d = route_data.compile_problem(p)
        r = moves.insert_nodes(d, route_data.initial_route(d), granular=True)
        assert route_data.is_feasible(d, r)
        assert moves.insert_nodes(d, r) == r


def test_aco_switches_to_the_large_graph_settings_above_the_threshold():
    from planners.route.aco import DEFAULTS, ACOPlanner

    a = ACOPlanner()
    small, large = a.settings(50), a.settings(151)
    assert small["size_class"] == "small" and not small["granular"] and small["candidates"] == 0
    assert large["size_class"] == "large" and large["granular"] and large["candidates"] == 15
    assert {k: large[k] for k in DEFAULTS[("mmas", "large")]} == {**DEFAULTS[("mmas", "large")]}
    assert ACOPlanner(large_graph=10).settings(50)["granular"]
    assert ACOPlanner(candidates=0, granular=False).settings(400)["candidates"] == 0
    assert not ACOPlanner(variant="paper").settings(400)["granular"]
    # prizes on nodes only (no edge weights): a small graph's walk gets more kicks, half of them cluster kicks
    nodes = a.settings(50, node_prizes=True)
    assert nodes["size_class"] == "small-nodes" and nodes["kicks"] == 10 and nodes["ruin"] == 0.5
    assert {k: nodes[k] for k in DEFAULTS[("mmas", "small")] if k not in ("kicks", "ruin", "ruin_strength")} == \
        {k: small[k] for k in DEFAULTS[("mmas", "small")] if k not in ("kicks", "ruin", "ruin_strength")}
    assert a.settings(151, node_prizes=True)["size_class"] == "large"
    assert ACOPlanner(variant="paper").settings(50, node_prizes=True)["size_class"] == "small"
    assert ACOPlanner(kicks=3, ruin_strength=0.2).settings(50, node_prizes=True)["kicks"] == 3


def test_candidate_lists_of_the_colony():
    from planners.route.aco import candidate_lists, heuristic_matrix

    d = route_data.compile_problem(random_problem(2, 30, symmetric=True, weights=False))
    eta = heuristic_matrix(d)
    C = candidate_lists(eta, 5)
    assert C.shape == (30, 5)
    for v in range(30):
        assert sorted(eta[v, C[v]].tolist(), reverse=True) == sorted(eta[v].tolist(), reverse=True)[:5]
        assert v not in C[v]


def test_large_graph_aco_is_deterministic_and_valid():
    from planners import make

    p = random_problem(21, 200, symmetric=True, weights=False)
    a = make("route", "aco:iterations=4").plan(p, Termination(wall_s=60), seed=3)
    b = make("route", "aco:iterations=4").plan(p, Termination(wall_s=60), seed=3)
    assert a.info["settings"]["size_class"] == "large"
    assert a.feasible and p.check_route(a.sequence) is None
    assert a.sequence == b.sequence and a.history == b.history


def held_karp_tour(T: np.ndarray) -> float:
    """The optimal closed tour from node 0 through every node (Held-Karp dynamic programme)."""
    n = len(T) - 1
    best = {(1 << j, j): T[0, j + 1] for j in range(n)}
    for size in range(2, n + 1):
        for subset in itertools.combinations(range(n), size):
            S = sum(1 << j for j in subset)
            for j in subset:
                rest = S & ~(1 << j)
                best[S, j] = min(best[rest, k] + T[k + 1, j + 1] for k in subset if k != j)
    full = (1 << n) - 1
    return min(best[full, j] + T[j + 1, 0] for j in range(n))


def test_segment_exchange_reaches_the_optimal_tour_the_two_and_or_opt_search_misses():
    # 12 random points, every node fits: the granular 2-opt / or-opt / insertion / exchange search stops
    # 15 s above the optimal tour; with the segment exchange (3-opt) it reaches the optimum
    rng = np.random.default_rng(313)
    xy = rng.uniform(0, 100, (12, 2))
    T = np.round(np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)))
    d = route_data.compile_problem(RouteProblem(travel_time=T, time_budget_s=1e6, start=0, end=0,
                                                node_prize=np.ones(12)))
    start = [0, *rng.permutation(np.arange(1, 12)).tolist(), 0]
    optimum = held_karp_tour(T)
    without = moves.local_search(d, start, use_or_opt="granular", granular=True)
    with_exchange = moves.local_search(d, start, use_or_opt="granular", granular=True, exchange=True)
    assert route_data.seq_time(d, without) > optimum + 10.0
    assert route_data.seq_time(d, with_exchange) == optimum
    assert sorted(with_exchange) == sorted(start)


@pytest.mark.parametrize("symmetric", [True, False])
def test_segment_exchange_keeps_the_nodes_and_never_lengthens(symmetric):
    from planners.route.three_opt import segment_exchange

    for seed in range(3):
        p = random_problem(seed, 40, symmetric=symmetric, weights=seed == 2, closed=seed != 1)
        d = route_data.compile_problem(p)
        r = moves.two_opt_granular(d, moves.insert_nodes(d, route_data.initial_route(d)))
        g = segment_exchange(d, r)
        assert sorted(g) == sorted(r) and g[0] == r[0] and g[-1] == r[-1]
        assert route_data.is_feasible(d, g) and (g == r or improves(d, g, r))
        assert segment_exchange(d, g) == g  # a local optimum of its moves


def two_cluster_problem() -> RouteProblem:
    """A depot between two tight clusters of 4 nodes: west at 10 (prizes 2.5), east at 12 (prizes 3), and a
    lone node north (0.5); the budget takes one cluster, not both: the optimum is the east cluster (12)."""
    ang = np.arange(4) * math.pi / 2
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    xy = np.vstack([[0.0, 0.0], ring + [-10.0, 0.0], ring + [12.0, 0.0], [[0.0, 30.0]]])
    T = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    P = np.array([0.0] + [2.5] * 4 + [3.0] * 4 + [0.5])
    return RouteProblem(travel_time=T, time_budget_s=22.0 + 4 * math.sqrt(2) + 0.5, start=0, end=0, node_prize=P)


def best_subset_score(p: RouteProblem) -> float:
    """The optimum by enumeration: the best prize sum of a node set whose optimal tour fits the budget."""
    n = len(p.node_prize)
    best = 0.0
    for mask in range(1 << (n - 1)):
        nodes = [0] + [i + 1 for i in range(n - 1) if mask >> i & 1]
        prize = float(np.sum(p.node_prize[nodes]))
        if prize > best and (len(nodes) == 1 or held_karp_tour(p.travel_time[np.ix_(nodes, nodes)])
                             <= p.time_budget_s):
            best = prize
    return best


def test_cluster_swap_trades_a_cluster_the_local_search_and_old_kicks_cannot_leave():
    from planners.route import ruin

    p = two_cluster_problem()
    d = route_data.compile_problem(p)
    west = moves.local_search(d, [0, 1, 2, 3, 4, 0], use_or_opt="granular", granular=True, exchange=True)
    assert route_data.seq_score(d, west) == 10.0  # a local optimum of every tour and exchange move
    rng = np.random.default_rng(0)
    kicked = [moves.local_search(d, moves.perturb(d, west, rng, 0.4, granular=True), granular=True)
              for _ in range(4)]
    assert max(route_data.seq_score(d, r) for r in kicked) == 10.0  # the scattered kicks stay in the west
    rng = np.random.default_rng(0)
    swaps = [ruin.cluster_swap(d, west, rng, 4) for _ in range(3)]  # a cluster around a random unvisited node
    assert all(route_data.is_feasible(d, r) for r in swaps)
    swapped = max(swaps, key=lambda r: route_data.seq_score(d, r))
    assert route_data.seq_score(d, swapped) == best_subset_score(p) == 12.0
    assert sorted(swapped[1:-1]) == [5, 6, 7, 8]


@pytest.mark.parametrize("kick", ["swap", "ruin"])
def test_cluster_kicks_keep_routes_feasible_and_elementary(kick):
    from planners.route import ruin

    fn = ruin.cluster_swap if kick == "swap" else ruin.cluster_ruin
    for seed in range(3):
        p = random_problem(seed, 40, symmetric=seed != 1, weights=seed == 2, closed=seed != 1)
        d = route_data.compile_problem(p)
        r = moves.insert_nodes(d, route_data.initial_route(d))
        rng = np.random.default_rng(seed)
        for size in (2, 5):
            g = fn(d, r, rng, size)
            assert route_data.is_feasible(d, g) and g[0] == r[0] and g[-1] == r[-1]
            assert len(set(g[1:-1])) == len(g) - 2 and d.start not in g[1:-1] and d.end not in g[1:-1]
            if kick == "ruin":
                assert not set(g) >= set(r) or g == r  # a cluster left (unless nothing could be removed)


def test_add_drop_screening_kernel_is_the_numpy_expression_bit_for_bit():
    # the kicks' add-and-drop screens every (unvisited node, route edge) pair: compiled, the same
    # ratios and the same first-best edge as the numpy expression it replaced (so the same routes)
    rng = np.random.default_rng(1)
    for trial in range(60):
        n = int(rng.integers(5, 40))
        T = rng.uniform(0, 10, (n, n))
        if trial % 3 == 0:
            T = (T + T.T) / 2
        T[rng.random((n, n)) < 0.1] = math.inf
        np.fill_diagonal(T, 0)
        W = np.zeros((n, n)) if trial % 2 else rng.uniform(0, 3, (n, n))
        P = rng.integers(0, 5, n).astype(float)
        r = rng.permutation(n)[:int(rng.integers(2, n))].astype(np.int64)
        U = np.setdiff1d(np.arange(n), r).astype(np.int64)
        a, b = r[:-1], r[1:]
        with np.errstate(invalid="ignore", over="ignore"):
            dt = T[a[None, :], U[:, None]] + T[U[:, None], b[None, :]] - T[a, b][None, :]
            ds = P[U][:, None] + W[a[None, :], U[:, None]] + W[U[:, None], b[None, :]] - W[a, b][None, :]
            ratio = np.where(np.isfinite(dt), (ds + 1e-9) / np.maximum(dt, 1e-10), -math.inf)
        q = np.argmax(ratio, axis=1)
        got_q, got_r = moves._best_ratio_edges(r, U, T, np.ascontiguousarray(T.T), W, P, 1e-10)
        assert np.array_equal(got_q, q) and np.array_equal(got_r, ratio[np.arange(U.size), q])
