"""Route planners: milp (exact) against brute force, aco / greedy validity,
determinism, time budgets, known optima, statuses, and the shared evaluation."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from planners import make
from planners.base import RouteProblem, RouteResult, Status, Termination
from planners.registry import SpecError
from planners.route import data as route_data
from planners.route import moves
from planners.route.instances import DATA_ROOT, known_value, load_instance

HAVE_DATA = DATA_ROOT.is_dir()
needs_data = pytest.mark.skipif(not HAVE_DATA, reason="benchmark data not available")


# ----------------------------------------------------------------------- helpers


def random_problem(seed: int, n: int, closed: bool) -> RouteProblem:
    """A small messy instance: asymmetric times, missing edges, two used edges,
    node prizes and edge weights."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, (n, 2))
    T = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) * rng.uniform(1.0, 1.3, (n, n))
    T[rng.random((n, n)) < 0.1] = np.inf
    W = np.where(rng.random((n, n)) < 0.3, rng.integers(1, 5, (n, n)), 0).astype(float)
    W = np.maximum(W, W.T)
    P = rng.integers(0, 10, n).astype(float)
    used = {tuple(int(v) for v in rng.choice(n, 2, replace=False)) for _ in range(2)}
    return RouteProblem(travel_time=T, time_budget_s=float(rng.uniform(0.8, 2.5) * 100), start=0,
                        end=0 if closed else n - 1, edge_weight=W, node_prize=P, used_edges=used,
                        name=f"random-{seed}")


def brute_force(p: RouteProblem) -> tuple[float, list | None]:
    """Best score over every elementary route (None if no route is valid)."""
    best, arg = -math.inf, None
    others = [v for v in range(p.n) if v not in (p.start, p.end)]
    for k in range(len(others) + 1):
        for sub in itertools.permutations(others, k):
            seq = [p.start] if (p.closed and k == 0) else [p.start, *sub, p.end]
            if p.check_route(seq) is None:
                s = p.route_score(seq)
                if s > best + 1e-9:
                    best, arg = s, seq
    return best, arg


def uses_used_edge(p: RouteProblem, seq) -> bool:
    return any(tuple(sorted((a, b))) in p.used_edges for a, b in zip(seq[:-1], seq[1:]))


CASES = [(seed, 6 + seed % 3, seed % 2 == 0) for seed in range(12)]


# ----------------------------------------------------------------------- milp


@pytest.mark.parametrize("seed,n,closed", CASES)
def test_milp_matches_brute_force(seed, n, closed):
    p = random_problem(seed, n, closed)
    best, _ = brute_force(p)
    r = make("route", "milp").plan(p, Termination(wall_s=30), seed=0)
    if best == -math.inf:
        assert r.status == Status.INFEASIBLE
        return
    assert r.status == Status.OPTIMAL and r.optimal, r.message  # proven: the bound meets the route
    assert r.feasible and p.check_route(r.sequence) is None
    assert r.score == pytest.approx(best)
    assert r.bound == pytest.approx(best) and r.gap == pytest.approx(0.0)


@pytest.mark.parametrize("seed,n,closed", CASES[:4])
def test_milp_mtz_matches_brute_force(seed, n, closed):
    p = random_problem(seed, n, closed)
    best, _ = brute_force(p)
    r = make("route", "milp:subtours=mtz").plan(p, Termination(wall_s=30), seed=0)
    assert r.status == Status.OPTIMAL and r.score == pytest.approx(best)


def test_milp_unreachable_end_is_infeasible():
    T = np.full((4, 4), 10.0)
    p = RouteProblem(travel_time=T, time_budget_s=5.0, start=0, end=3)
    r = make("route", "milp").plan(p, Termination(wall_s=10), seed=0)
    assert r.status == Status.INFEASIBLE and not r.sequence and "reached" in r.message
    # reachable only through an edge already travelled
    p2 = RouteProblem(travel_time=np.array([[0, 1, np.inf], [1, 0, 1], [np.inf, 1, 0]]), time_budget_s=10,
                      start=0, end=2, used_edges={(0, 1)})
    assert make("route", "milp").plan(p2, Termination(wall_s=10), seed=0).status == Status.INFEASIBLE


@pytest.mark.slow
@needs_data
def test_milp_node_budget_reports_incumbent_and_valid_bound():
    path = DATA_ROOT / "classic/chao/set_64_1/set_64_1_50.txt"
    p = load_instance(path)
    # the node budget ends the search: the wall-clock cap is only a generous guard (a loaded machine stretches it)
    r = make("route", "milp:max_nodes=20,incumbent=greedy").plan(p, Termination(wall_s=600), seed=0)
    assert r.status == (Status.OPTIMAL if r.optimal else Status.VALID) and r.feasible
    assert r.bound is not None and r.bound >= known_value(path).value - 1e-9 >= r.score - 1e-9
    if not r.optimal:
        assert r.stopped_by == "work_budget" and r.gap == pytest.approx((r.bound - r.score) / r.bound)
    # with the default aco incumbent the MILP never returns less than aco on the same seed
    aco = make("route", "aco").plan(p, Termination(wall_s=600), seed=0)
    m = make("route", "milp:max_nodes=20").plan(p, Termination(wall_s=600), seed=0)
    assert aco.stopped_by != "wall_clock" and m.stopped_by != "wall_clock"
    assert m.score >= aco.score - 1e-9 and m.bound >= m.score


@needs_data
def test_milp_proves_a_tsiligirides_optimum():
    path = DATA_ROOT / "classic/tsiligirides/set1/tsiligirides_problem_1_budget_40.txt"
    r = make("route", "milp").plan(load_instance(path), Termination(wall_s=60), seed=0)
    assert r.status == Status.OPTIMAL and r.score == known_value(path).optimum == r.bound


# ----------------------------------------------------------------------- aco, greedy


@pytest.mark.parametrize("spec", ["aco:iterations=30", "aco:variant=paper,iterations=30", "greedy",
                                  "greedy:local_search=true"])
def test_heuristics_return_valid_routes(spec):
    for seed, n, closed in CASES:
        p = random_problem(seed, n, closed)
        r = make("route", spec).plan(p, Termination(wall_s=10), seed=seed)
        if route_data.unreachable_message(route_data.compile_problem(p)):
            assert r.status == Status.INFEASIBLE and not r.sequence
            continue
        assert r.status == Status.VALID, (spec, seed, r.message)
        assert r.feasible and p.check_route(r.sequence) is None, (spec, seed)
        assert not uses_used_edge(p, r.sequence)
        assert r.score == pytest.approx(p.route_score(r.sequence))
        assert r.time_s == pytest.approx(p.route_time(r.sequence))


def test_aco_finds_the_brute_force_optimum_on_small_instances():
    misses = []
    for seed, n, closed in CASES:
        p = random_problem(seed, n, closed)
        best, _ = brute_force(p)
        r = make("route", "aco").plan(p, Termination(wall_s=10), seed=1)
        if best > -math.inf and r.score < best - 1e-9:
            misses.append(seed)
    assert not misses


@pytest.mark.parametrize("spec", ["aco:iterations=40", "aco:variant=paper,iterations=20", "greedy"])
def test_deterministic_for_a_seed(spec):
    p = random_problem(3, 8, False)
    if HAVE_DATA:
        p = load_instance(DATA_ROOT / "classic/tsiligirides/set2/tsiligirides_problem_2_budget_30.txt")
    a = make("route", spec).plan(p, Termination(wall_s=30), seed=7)
    b = make("route", spec).plan(p, Termination(wall_s=30), seed=7)
    assert a.status == b.status == Status.VALID
    assert a.sequence == b.sequence and a.history == b.history



@needs_data
@pytest.mark.parametrize("rel", [
    "tsiligirides/set1/tsiligirides_problem_1_budget_40.txt",
    "tsiligirides/set1/tsiligirides_problem_1_budget_75.txt",
    "tsiligirides/set2/tsiligirides_problem_2_budget_30.txt",
    "chao/set_64_1/set_64_1_35.txt",
    "chao/set_64_1/set_64_1_55.txt",
])
def test_aco_reaches_known_optimum(rel):
    path = DATA_ROOT / "classic" / rel
    r = make("route", "aco").plan(load_instance(path), Termination(wall_s=20), seed=1)
    assert r.feasible and r.score >= known_value(path).value - 1e-9


@needs_data
def test_aco_finds_the_proven_optimum_of_a_node_prize_graph_by_its_ruin_kicks():
    # brazil58-gen1: 58 nodes, every prize 1; milp proves 46 (about 11 s of CPU). The colony's 45-node
    # routes are good tours of their nodes (12346 of 12698 s; no node fits in at less than 479 s): a 46th
    # takes another choice of nodes, which the walk's ruin-and-recreate kicks on a node-prize graph find
    # within the 60 iterations (before them, with 2 scattered kicks, these seeds stopped at 45)
    p = load_instance(DATA_ROOT / "oplib/instances/gen1/brazil58-gen1-50.oplib")
    for seed in (1, 2, 3):
        r = make("route", "aco:iterations=60").plan(p, Termination(wall_s=60), seed=seed)
        assert r.feasible and r.score == 46.0 and r.info["settings"]["size_class"] == "small-nodes"


def grid_problem(seed: int, k: int = 10) -> RouteProblem:
    """A closed tour on a k x k grid of 10-s spacing (many equal-length tours, as in ts225), random
    prizes 1-99 (the start 0), a budget of half the grid's k^2 edges."""
    rng = np.random.default_rng(seed)
    xy = np.array([(i, j) for i in range(k) for j in range(k)], float) * 10.0
    prize = rng.integers(1, 100, k * k).astype(float)
    prize[0] = 0.0
    return RouteProblem(travel_time=np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)), time_budget_s=5.0 * k * k,
                        start=0, end=0, node_prize=prize, name=f"grid-{seed}")


def test_aco_walk_leaves_a_grid_plateau_once_the_search_stalls():
    # the large-graph settings (large_graph=30) on 100-node grids, 30 iterations: a walk that moves only to
    # routes at least as good stays on a plateau of equal routes (3318 and 3413 at seed 0); once the search has
    # stalled for stall_after iterations the walk also takes routes up to stall_accept worse and gets off it
    spec = "aco:iterations=30,large_graph=30"
    for grid_seed, strict, reached in ((0, 3318.0, 3354.0), (1, 3413.0, 3431.0)):
        p = grid_problem(grid_seed)
        r = make("route", spec).plan(p, Termination(wall_s=120), seed=0)
        assert r.feasible and r.info["settings"]["size_class"] == "large" and r.score >= reached
        assert r.info["settings"]["stall_accept"] > 0
        if grid_seed == 0:
            stuck = make("route", spec + ",stall_accept=0").plan(p, Termination(wall_s=120), seed=0)
            assert stuck.feasible and stuck.score == strict < reached


def test_unreachable_end_is_a_clear_status_for_heuristics():
    p = RouteProblem(travel_time=np.full((5, 5), 10.0), time_budget_s=5.0, start=0, end=4)
    for spec in ("aco", "aco:variant=paper", "greedy"):
        r = make("route", spec).plan(p, Termination(wall_s=5), seed=0)
        assert r.status == Status.INFEASIBLE and not r.sequence and not r.feasible
        assert "budget" in r.message


@pytest.mark.parametrize("spec", ["aco", "milp", "greedy"])
def test_malformed_problem_is_invalid_input(spec):
    bad = [
        RouteProblem(travel_time=np.full((3, 4), 1.0), time_budget_s=5.0),
        RouteProblem(travel_time=np.array([[0, np.nan], [1, 0]]), time_budget_s=5.0),
        RouteProblem(travel_time=np.ones((3, 3)), time_budget_s=5.0, start=7, end=0),
        RouteProblem(travel_time=np.ones((3, 3)), time_budget_s=-1.0),
    ]
    for p in bad:
        r = make("route", spec).plan(p, Termination(wall_s=5), seed=0)
        assert r.status == Status.INVALID_INPUT and r.message
    r = make("route", spec).plan(random_problem(0, 6, True), Termination(wall_s=-1), seed=0)
    assert r.status == Status.INVALID_INPUT and "termination.wall_s" in r.message


def test_bad_aco_parameter_is_refused():
    with pytest.raises(SpecError, match="variant"):
        make("route", "aco:variant=nonsense")
    from planners.route.aco import ACOPlanner

    r = ACOPlanner(variant="nonsense").plan(random_problem(0, 6, True), Termination(wall_s=5), seed=0)
    assert r.status == Status.INVALID_INPUT and "variant" in r.message


# ----------------------------------------------------------------------- aco details


def test_aco_records_history_and_mission_cost():
    p = random_problem(5, 8, False)
    for spec in ("aco:iterations=15", "aco:variant=paper,iterations=15"):
        r = make("route", spec).plan(p, Termination(wall_s=10), seed=0)
        assert len(r.history) == 15 == len(r.info["mission_cost"]) == r.info["iterations_done"]
        assert all(b >= a - 1e-9 for a, b in zip(r.history, r.history[1:])) or "paper" in spec
        assert r.evaluations == 15 * 70
    paper = make("route", "aco:variant=paper,iterations=15").plan(p, Termination(wall_s=10), seed=0)
    mc = paper.info["mission_cost"]
    assert all(b <= a + 1e-12 for a, b in zip(mc, mc[1:]))  # eq. 17 is the paper variant's fitness


def test_aco_stops_a_converged_search_and_says_so():
    p = random_problem(5, 8, False)
    best, _ = brute_force(p)
    r = make("route", "aco:stop_after=10").plan(p, Termination(wall_s=10), seed=0)
    assert r.status is Status.VALID and r.info["converged"] and r.score == pytest.approx(best)
    # the best route last changed exactly stop_after iterations before the end
    h = r.history
    assert len(h) < 100 and all(x == h[-1] for x in h[-10:]) and "converged" in r.message
    full = make("route", "aco:stop_after=0").plan(p, Termination(wall_s=10), seed=0)
    assert full.info["iterations_done"] == 100 and not full.info["converged"] and full.score == r.score



def test_aco_size_scaled_budget_runs_fewer_iterations_on_larger_graphs_only():
    small, large = random_problem(3, 8, False), random_problem(4, 12, False)
    spec = "aco:iterations=40,stop_after=0,scale_nodes=8"
    runs = {p.n: make("route", spec).plan(p, Termination(wall_s=30), seed=0) for p in (small, large)}
    # 8 nodes: not above scale_nodes, every iteration; 12 nodes: 40 * (8/12)^2 = 17.8 -> 17
    assert runs[8].work_done == 40 and runs[12].work_done == 17
    assert all(r.stopped_by == "work_budget" for r in runs.values())
    # the scaled run is the unscaled one cut at its budget: same seed, same first 17 iterations
    plain = make("route", "aco:iterations=17,stop_after=0").plan(large, Termination(wall_s=30), seed=0)
    assert plain.sequence == runs[12].sequence and plain.history == runs[12].history
    # an explicit work budget is not scaled
    explicit = make("route", spec).plan(large, Termination(wall_s=30, work=25), seed=0)
    assert explicit.work_done == 25
    with pytest.raises(SpecError, match="scale_nodes"):
        make("route", "aco:scale_nodes=-1")
    # large_iterations: the budget of the graphs above large_graph (here 10 nodes), not scaled
    spec_l = spec + ",large_graph=10,large_iterations=5"
    runs_l = {p.n: make("route", spec_l).plan(p, Termination(wall_s=30), seed=0) for p in (small, large)}
    assert runs_l[8].work_done == 40 and runs_l[12].work_done == 5
    assert runs_l[12].info["settings"]["size_class"] == "large"

def test_warm_start_is_used_when_valid_and_ignored_otherwise():
    p = random_problem(11, 8, False)
    first = make("route", "greedy").plan(p, Termination(wall_s=5), seed=0)
    r = make("route", "aco:iterations=3").plan(p, Termination(wall_s=5), seed=0, warm_start=first)
    assert r.info["warm_start_used"] and r.score >= first.score - 1e-9
    junk = RouteResult(status=Status.VALID, sequence=[0, 3, 3, 7])
    r = make("route", "aco:iterations=3").plan(p, Termination(wall_s=5), seed=0, warm_start=junk)
    assert r.feasible and not r.info["warm_start_used"]
    # a re-plan from a later waypoint: the old route's suffix is the warm start
    seq = first.sequence
    if len(seq) >= 3:
        used = {tuple(sorted(e)) for e in zip(seq[:2], seq[1:3])} & {tuple(sorted((seq[0], seq[1])))}
        p2 = RouteProblem(travel_time=p.travel_time, time_budget_s=p.time_budget_s, start=seq[1], end=p.end,
                          edge_weight=p.edge_weight, node_prize=p.node_prize, used_edges=p.used_edges | used)
        r2 = make("route", "aco:iterations=3").plan(p2, Termination(wall_s=5), seed=0, warm_start=first)
        assert r2.feasible and r2.sequence[0] == seq[1]


def test_aco_on_a_paper_mission():
    from comparisons.cases import mission_route_problem

    p = mission_route_problem(0)
    r = make("route", "aco:iterations=10").plan(p, Termination(wall_s=20), seed=0)
    assert r.feasible and r.score > 10 and r.time_s <= 10800 + 1e-6


# ----------------------------------------------------------------------- shared evaluation


def test_shared_evaluation_agrees_with_the_problem():
    rng = np.random.default_rng(0)
    for seed, n, closed in CASES:
        p = random_problem(seed, n, closed)
        d = route_data.compile_problem(p)
        routes, seqs = [], []
        for _ in range(20):
            k = int(rng.integers(0, n - 1))
            inner = [int(v) for v in rng.permutation([v for v in range(n) if v not in (p.start, p.end)])[:k]]
            seq = [p.start, *inner, p.end]
            seqs.append(seq)
        L = max(len(s) for s in seqs)
        routes = np.array([s + [p.end] * (L - len(s)) for s in seqs])
        lengths = np.array([len(s) for s in seqs])
        t, sc = route_data.batch_time_score(d, routes, lengths)
        for i, seq in enumerate(seqs):
            ext = route_data.to_external(d, seq)
            assert route_data.seq_score(d, seq) == pytest.approx(sc[i])
            valid = p.check_route(ext) is None
            assert route_data.is_feasible(d, seq) == valid
            if valid:  # (invalid routes may use forbidden edges, which the compiled data zero)
                assert route_data.seq_score(d, seq) == pytest.approx(p.route_score(ext))
                assert route_data.seq_time(d, seq) == pytest.approx(p.route_time(ext)) == pytest.approx(t[i])



def test_local_search_keeps_routes_feasible_and_never_worse():
    rng = np.random.default_rng(1)
    for seed, n, closed in CASES:
        p = random_problem(seed, n, closed)
        d = route_data.compile_problem(p)
        r = route_data.initial_route(d)
        if r is None:
            continue
        r = moves.insert_nodes(d, r)
        for _ in range(5):
            s0 = route_data.seq_score(d, r)
            r = moves.local_search(d, moves.perturb(d, r, rng), None)
            assert route_data.is_feasible(d, r)
            r2 = moves.local_search(d, r)
            assert route_data.seq_score(d, r2) >= route_data.seq_score(d, r) - 1e-9
            del s0


def test_closed_tour_empty_route_is_exported_as_the_start():
    T = np.full((3, 3), 100.0)
    p = RouteProblem(travel_time=T, time_budget_s=50.0, start=1, end=1, node_prize=[5, 7, 9])
    for spec in ("aco", "greedy", "milp"):
        r = make("route", spec).plan(p, Termination(wall_s=10), seed=0)
        assert r.status == (Status.OPTIMAL if spec == "milp" else Status.VALID), spec
        assert r.sequence == [1] and r.score == 7 and r.feasible
