"""docs/architecture.md's worked example is real code: the planner it adds
registers, plans under the contract and is never worse than the straight line
(its candidate family holds the straight line in every batch)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from models.ocean import UniformCurrent
from planners.base import PathProblem, Status, Termination
from planners.registry import _REGISTRY, SpecError, make

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


@pytest.fixture(scope="module")
def shooting():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    example = next(b for b in blocks if "class ShootingPlanner" in b)
    assert len(example.strip().splitlines()) < 50, "the worked example must stay under 50 lines"
    namespace: dict = {}
    exec(compile(example, str(DOC), "exec"), namespace)
    yield namespace["ShootingPlanner"]
    _REGISTRY.pop(("path", "shooting"), None)


def test_the_example_planner_plans_under_the_contract(shooting):
    problem = PathProblem(start=[0, 0, 10], goal=[2000, 0, 10], current=UniformCurrent(0.0, 0.6))
    res = make("path", "shooting:batches=3,batch=16").plan(problem, seed=4)
    straight = make("path", "straight").plan(problem)
    assert res.valid and res.evaluations == 48 and res.stopped_by == "work_budget"
    assert res.cost <= straight.cost + 1e-9
    again = make("path", "shooting:batches=3,batch=16").plan(problem, seed=4)
    assert np.array_equal(res.samples, again.samples)


def test_the_example_planner_answers_its_limits(shooting):
    problem = PathProblem(start=[0, 0, 10], goal=[2000, 0, 10], current=UniformCurrent(0.0, 0.0))
    few = make("path", "shooting:batches=50,batch=16").plan(problem, Termination(evaluations=20))
    assert few.evaluations == 16 and few.stopped_by == "evaluation_budget"
    with pytest.raises(SpecError, match="batch=0"):
        make("path", "shooting:batch=0")
    assert shooting(batch=0).plan(problem).status == Status.INVALID_INPUT
