"""The planner contract itself: the termination condition, the one ranking rule, the parameter declarations."""
from __future__ import annotations

import inspect
import math
import re

import numpy as np
import pytest

import planners.registry as reg
from comparisons.cases import uniform_problem
from planners.base import PathResult, RouteResult, Status, Termination, better
from planners.registry import make


def path(valid: bool, cost: float) -> PathResult:
    return PathResult(status=Status.VALID, samples=np.zeros((2, 3)), violation=0.0 if valid else 1.0, cost=cost)


def route(feasible: bool, score: float) -> RouteResult:
    return RouteResult(status=Status.VALID, feasible=feasible, score=score)


def test_better_ranks_valid_first_then_cost_and_keeps_the_held_one_on_a_tie():
    assert better(path(True, 900.0), path(False, 100.0))  # valid beats any invalid
    assert better(path(True, 100.0), path(True, 200.0)) and not better(path(True, 200.0), path(True, 100.0))
    assert not better(path(True, 100.0), path(True, 100.0))  # a tie: the one held stays
    assert better(path(False, 100.0), path(False, math.nan))  # a cost that is not finite ranks last
    assert not better(path(False, math.inf), path(False, math.nan))
    assert not better(PathResult(status=Status.VALID, violation=0.0, cost=5.0), path(True, 900.0))  # no path: invalid
    assert better(route(True, 1.0), route(False, 50.0)) and better(route(True, 3.0), route(True, 2.0))
    assert not better(route(True, 2.0), route(True, 2.0))


def test_termination_or_is_the_tighter_of_each_limit():
    a = Termination(30.0, work=100, realtime=True)
    b = Termination(10.0, evaluations=500)
    c = a | b
    assert (c.wall_s, c.work, c.evaluations, c.realtime) == (10.0, 100, 500, True)
    assert (b | Termination(60.0, work=7)).work == 7 and (b | b).describe() == b.describe()
    with pytest.raises(TypeError):
        a | 5.0


def test_a_running_condition_combines_and_starts_with_what_is_left_of_it(monkeypatch):
    import planners.base

    now = [1000.0]  # a clock the test moves (s), not the machine's
    monkeypatch.setattr(planners.base.time, "perf_counter", lambda: now[0])
    clock = Termination(100.0, evaluations=50).start()
    clock.count(20)
    now[0] += 4.0
    cut = Termination(300.0, work=3) | clock
    assert cut.wall_s == 96.0 and cut.evaluations == 30 and cut.work == 3
    again = clock.start()  # a running condition passed to a planner keeps its clock
    assert again.wall_s == 96.0 and again.evaluations_left() == 30
    with pytest.raises(RuntimeError, match="not been started"):
        Termination(5.0).remaining()


def test_plan_accepts_only_a_termination_and_names_the_bad_limit():
    straight = make("path", "straight")
    for bad, field in ((5.0, "termination"), (Termination(0.0), "termination.wall_s"),
                       (Termination(5.0, work=-1), "termination.work"),
                       (Termination(5.0, evaluations=2.5), "termination.evaluations")):
        res = straight.plan(uniform_problem(), bad)
        assert res.status == Status.INVALID_INPUT and res.message.startswith(field + ":"), res.message
    ok = straight.plan(uniform_problem())  # None: the planner's own work under the default cap
    assert ok.valid and ok.budget == {"mode": "work", "wall_s": 60.0, "work": None, "evaluations": None}
    chain = make("path", "straight>straight").plan(uniform_problem(), Termination(5.0, work=3))
    assert chain.status == Status.INVALID_INPUT and chain.message.startswith("termination.work:")


def documented_parameters(cls) -> list[str]:
    """The names a planner's class docstring lists as ``name : ...`` (or ``a, b : ...``) at its first indentation."""
    names = []
    for line in inspect.cleandoc(cls.__doc__ or "").splitlines():
        m = re.match(r"([a-z_][a-z0-9_]*(?:, [a-z_][a-z0-9_]*)*) :(?: |$)", line)
        if m:
            names += m.group(1).split(", ")
    return names


@pytest.mark.parametrize("kind,name", sorted(reg._BUILTIN))
def test_the_constructor_signature_is_the_parameter_list(kind, name):
    """scikit-learn's rule: the constructor's keywords are the parameters; ``params`` declares exactly them
    (each with a doc line and a default it allows) and the class docstring documents each once."""
    cls = reg._resolve(kind, name)
    signature = list(cls.param_defaults())
    assert set(cls.params) == set(signature), (name, set(cls.params) ^ set(signature))
    documented = documented_parameters(cls)
    assert sorted(documented) == sorted(signature), (name, set(documented) ^ set(signature))
    for k, default in cls.param_defaults().items():
        assert cls.params[k].doc.strip(), (name, k)
        assert cls.params[k].check(k, default) == default, (name, k)  # the default is allowed
    assert cls.work_param is None or isinstance(cls.param_defaults()[cls.work_param], int), name
