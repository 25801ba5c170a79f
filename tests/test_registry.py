"""The planner contract and registry: specs, chains, plug-ins, statuses."""

import numpy as np
import pytest

import planners.registry as reg
from comparisons.cases import uniform_problem
from planners.base import (
    PathPlannerBase,
    PathResult,
    RoutePlannerBase,
    RouteProblem,
    RouteResult,
    Status,
    Termination,
)
from planners.path.evaluation import path_result
from planners.registry import Chain, SpecError, describe, make, parse_spec


def test_parse_spec():
    assert parse_spec("aco") == [("aco", {})]
    assert parse_spec("aco:ants=40,iterations=200") == [("aco", {"ants": "40", "iterations": "200"})]
    assert parse_spec("firefly:iterations=5>casadi") == [("firefly", {"iterations": "5"}), ("casadi", {})]
    for bad in ("aco:ants", "a>>b", "aco:=3"):
        with pytest.raises(SpecError):
            parse_spec(bad)


def test_make_types_parameters_and_names_what_is_wrong():
    p = make("route", "aco:ants=40,iterations=7,tau0=2,granular=true")
    assert (p.ants, p.iterations, p.tau0, p.granular) == (40, 7, 2.0, True)
    assert isinstance(p.ants, int) and isinstance(p.tau0, float)
    assert p.spec == "aco:iterations=7,ants=40,tau0=2.0,granular=True"
    with pytest.raises(SpecError, match="known: .*aco.*greedy.*milp"):
        make("route", "teleport")
    with pytest.raises(SpecError, match="no parameter 'antz'.*ants=70"):
        make("route", "aco:antz=3")
    with pytest.raises(SpecError, match="ants=many: must be an integer"):
        make("route", "aco:ants=many")
    with pytest.raises(SpecError, match="unknown planner kind"):
        make("mission", "aco")
    with pytest.raises(SpecError, match="mixes"):
        Chain([make("route", "greedy"), make("path", "straight")])


def test_every_builtin_planner_is_listed_with_typed_defaults_and_cheap_to_build():
    rows = describe()
    names = {(r["kind"], r["name"]) for r in rows}
    assert {("route", "aco"), ("route", "milp"), ("route", "greedy"), ("path", "straight"), ("path", "firefly"),
            ("path", "casadi"), ("path", "ompl"), ("path", "reference")} <= names
    for r in rows:
        assert r["summary"] != "unavailable", r
        planner = make(r["kind"], r["name"])
        public = {k for k in vars(planner) if not k.startswith("_")}
        assert public == set(r["params"])  # constructors store their parameters (and private caches), no work
        for k, v in r["params"].items():
            assert v is None or isinstance(v, (bool, int, float, str)), (r["name"], k)


class _Recorder(PathPlannerBase):
    name = "recorder"
    summary = "test planner: records its warm start and budget"
    budget_share = 1.0

    def __init__(self, offset: float = 0.0):
        self.offset = offset

    def _plan(self, problem, deadline, rng, seed, warm_start):
        self.seen = (warm_start, deadline.wall_s)
        pts = np.linspace(problem.start, problem.goal, 50)
        pts[1:-1, 1] += self.offset
        return path_result(problem, pts)


def test_chain_warm_starts_the_next_stage_shares_the_budget_and_keeps_the_best():
    a, b = _Recorder(offset=300.0), _Recorder(offset=0.0)
    chain = Chain([a, b])
    res = chain.plan(uniform_problem(), Termination(wall_s=200.0, realtime=True), seed=1)
    assert a.seen[0] is None and b.seen[0] is not None and b.seen[0].samples is not None
    assert a.seen[1] == pytest.approx(100.0, abs=5)  # real time: half, by budget_share
    assert 150 < b.seen[1] <= 200.0  # the time the first stage did not use passes on
    # deterministic mode: every stage runs its own work under the whole remaining cap
    a2, b2 = _Recorder(offset=300.0), _Recorder(offset=0.0)
    Chain([a2, b2]).plan(uniform_problem(), Termination(wall_s=200.0), seed=1)
    assert a2.seen[1] == pytest.approx(200.0, abs=5) and b2.seen[1] == pytest.approx(200.0, abs=5)
    assert res.stopped_by == "converged" and res.work_unit == "stages" and res.work_done == 2
    assert len(res.info["stages"]) == 2 and res.planner == "recorder:offset=300.0>recorder"
    # the straight second stage is faster in this uniform current: it wins
    assert res.travel_time_s == pytest.approx(res.info["stages"][1]["cost"])
    worse_last = Chain([_Recorder(0.0), _Recorder(300.0)]).plan(uniform_problem(), Termination(wall_s=2.0), seed=1)
    assert worse_last.travel_time_s == pytest.approx(worse_last.info["stages"][0]["cost"])


class _Plugin(RoutePlannerBase):
    name = "plugin-route"
    summary = "a third-party route planner"

    def __init__(self, k: int = 3):
        self.k = k

    def _plan(self, problem, deadline, rng, seed, warm_start):
        return RouteResult(status=Status.VALID, sequence=[problem.start, problem.end], feasible=True)


class _EP:
    name = "plugin-route"

    @staticmethod
    def load():
        return _Plugin


def test_third_party_planner_through_an_entry_point(monkeypatch):
    monkeypatch.setattr(reg, "entry_points", lambda group: [_EP()] if group == "synchron.planners" else [])
    monkeypatch.setattr(reg, "_ENTRY_POINTS_LOADED", False)
    monkeypatch.setattr(reg, "_REGISTRY", dict(reg._REGISTRY))
    assert "plugin-route" in reg.available("route")
    p = make("route", "plugin-route:k=5")
    assert isinstance(p, _Plugin) and p.k == 5
    assert any(r["name"] == "plugin-route" and r["params"] == {"k": 3} for r in describe("route"))


class _Boom(PathPlannerBase):
    name = "boom"

    def __init__(self):
        pass

    def _plan(self, problem, deadline, rng, seed, warm_start):
        raise RuntimeError("solver exploded")


def test_planners_return_statuses_instead_of_raising():
    r = _Boom().plan(uniform_problem(), Termination(wall_s=1.0), seed=0)
    assert isinstance(r, PathResult) and r.status == Status.ERROR and "exploded" in r.message
    bad = uniform_problem()
    object.__setattr__(bad, "start", np.array([np.nan, 0, 10]))
    r = make("path", "straight").plan(bad, Termination(wall_s=1.0), seed=0)
    assert r.status == Status.INVALID_INPUT and "start" in r.message
    r = make("path", "straight").plan(uniform_problem(), Termination(wall_s=-1), seed=0)
    assert r.status == Status.INVALID_INPUT and "termination.wall_s" in r.message
    rp = RouteProblem(travel_time=np.array([[0, 1.0], [1.0, np.nan]]), time_budget_s=5)
    r = make("route", "greedy").plan(rp, Termination(wall_s=1.0), seed=0)
    assert r.status == Status.INVALID_INPUT and "travel_time" in r.message


# the issue-14 fuzz findings: values outside a parameter's range are refused, naming it
BAD_SPECS = [
    ("route", "aco:alpha=nan", "alpha"), ("route", "aco:alpha=-1", "alpha"), ("route", "aco:alpha=inf", "alpha"),
    ("route", "aco:decay=2", "decay"), ("route", "aco:p_best=2", "p_best"), ("route", "aco:q=0", "q"),
    ("route", "aco:stop_after=-1", "stop_after"), ("route", "aco:ants=" + "1" + "0" * 23, "ants"),
    ("route", "milp:threads=-1", "threads"), ("route", "milp:mip_rel_gap=nan", "mip_rel_gap"),
    ("route", "milp:mip_rel_gap=-1", "mip_rel_gap"), ("route", "milp:lp_rounds=-3", "lp_rounds"),
    ("route", "milp:incumbent=bogus", "incumbent"), ("path", "firefly:alpha=nan", "alpha"),
    ("path", "firefly:fireflies=0", "fireflies"), ("path", "firefly:min_ctrl=9,max_ctrl=8", "min_ctrl"),
    ("path", "casadi:n_ctrl=0", "n_ctrl"), ("path", "casadi:tol=-1", "tol"), ("path", "casadi:hessian=bogus", "hessian"),
    ("path", "straight:n_samples=abc", "n_samples"), ("path", "reference:refine_spec=bogus", "refine_spec"),
    ("path", "ompl:planner=PRMstar", "planner"), ("path", "firefly:iterations=2.5", "iterations"),
]


@pytest.mark.parametrize("kind,spec,param", BAD_SPECS)
def test_out_of_range_parameters_are_refused_naming_them(kind, spec, param):
    with pytest.raises(SpecError, match=param):
        make(kind, spec)


def test_a_planner_built_by_hand_with_a_bad_value_returns_invalid_input():
    from planners.path.firefly import FireflyPlanner

    res = FireflyPlanner(fireflies=0).plan(uniform_problem(), Termination(wall_s=5.0))
    assert res.status == Status.INVALID_INPUT and "fireflies" in res.message
