"""Termination: work budgets give the same answer for a seed, on an idle or a loaded machine; the wall-clock cap
stops every planner (set-up included) within the generous limit of tests/caps.py, whatever the input."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from comparisons.cases import uniform_problem, vortex_problem
from models.ocean import GriddedCurrent, UniformCurrent
from models.scenario import load_scenario
from planners.base import PathProblem, RouteProblem, Status, Termination
from planners.registry import make
from planners.route.instances import load_instance
from tests import caps

DATA = Path(__file__).parent / "data" / "orienteering" / "oplib" / "instances" / "gen2" / "rd400-gen2-50.oplib"


def within_cap(res, cap: float) -> bool:
    return caps.within_cap(res, cap)


def big_route_problem(n: int = 3000, seed: int = 0) -> RouteProblem:
    rng = np.random.default_rng(seed)
    P = rng.uniform(0, 10_000, (n, 2))
    T = np.linalg.norm(P[:, None] - P[None], axis=-1)
    return RouteProblem(travel_time=T, time_budget_s=40_000.0, start=0, end=n - 1,
                        node_prize=rng.integers(1, 10, n).astype(float), positions=P, name=f"random-{n}")


# --------------------------------------------------------------------------- the cap


PATH_RUNAWAYS = [
    "firefly:iterations=1000000",
    "casadi:max_iter=1000000,tol=1e-14",
    "ompl:iterations=100000000",
    "ompl:planner=BITstar,iterations=100000000",
    "reference:max_nodes=100000000,h_m=6",
    "firefly:iterations=100000>casadi:max_iter=100000",
]


@pytest.mark.capped
@pytest.mark.parametrize("spec", PATH_RUNAWAYS)
def test_a_huge_work_budget_is_stopped_by_the_cap(spec):
    res = make("path", spec).plan(vortex_problem(1), Termination(wall_s=2.0), seed=0)
    assert within_cap(res, 2.0), (spec, res.wall_s)
    assert res.stopped_by in ("wall_clock", "converged"), res.stopped_by
    assert res.samples is not None and res.status != Status.ERROR, res.message


@pytest.mark.parametrize("spec", ["aco:iterations=10000000,stop_after=0", "aco:variant=paper,iterations=10000000",
                                  "greedy:local_search=true", "milp:max_nodes=1000000000"])
@pytest.mark.capped
def test_route_planners_keep_the_cap_on_large_instances(spec):
    for problem in (load_instance(DATA), big_route_problem()):
        res = make("route", spec).plan(problem, Termination(wall_s=2.0), seed=0)
        assert within_cap(res, 2.0), (spec, problem.name, res.wall_s)
        assert res.feasible and problem.check_route(res.sequence) is None, (spec, res.message)


def awkward_path_problems():
    """Inputs that made planners overrun their budget before (issue 14)."""
    strong = PathProblem(start=[0, 0, 10], goal=[3000, 0, 10], current=UniformCurrent(-3.0, 0.0),
                         bounds=((-500, 3500), (-1500, 1500), (0, 100)))
    steady = uniform_problem(goal=(9000.0, 4000.0))  # a big steady lattice
    # a gridded current on a fine grid (its speed bound used to sample every lattice midpoint)
    x = np.linspace(-2000, 12000, 700)
    y = np.linspace(-2000, 8000, 500)
    u = 0.5 * np.sin(x[None, None, None, :] / 700.0) * np.ones((1, 1, y.size, 1))
    grid = PathProblem(start=[0, 0, 10], goal=[9000, 5000, 10],
                       current=GriddedCurrent(np.zeros(1), np.zeros(1), y, x, u, np.zeros_like(u)),
                       bounds=((-2000, 12000), (-2000, 8000), (0, 100)))
    same = PathProblem(start=[100, 100, 10], goal=[100, 100, 10], current=UniformCurrent(0.3, 0),
                       bounds=((0, 1000), (0, 1000), (0, 100)))
    return {"strong current": strong, "steady lattice": steady, "gridded current": grid, "start = goal": same}


@pytest.mark.capped
@pytest.mark.parametrize("name", list(awkward_path_problems()))
@pytest.mark.parametrize("spec", ["reference", "ompl", "casadi", "firefly"])
def test_awkward_inputs_keep_the_cap(name, spec):
    problem = awkward_path_problems()[name]
    res = make("path", spec).plan(problem, Termination(wall_s=2.0), seed=0)
    assert within_cap(res, 2.0), (spec, name, res.wall_s)
    assert res.status != Status.ERROR, res.message
    if name == "start = goal":
        assert res.valid and res.travel_time_s == 0.0
    if name == "strong current":
        assert not res.valid


# --------------------------------------------------------------------------- same seed, same work, same answer


PATH_SPECS = ["straight", "firefly:iterations=15,fireflies=30", "casadi:max_iter=30",
              "ompl:iterations=300", "reference:check=false,refine=false,h_m=60",
              "firefly:iterations=10,fireflies=20>casadi:max_iter=20"]


@pytest.mark.parametrize("spec", PATH_SPECS)
def test_path_planners_are_deterministic_for_a_seed_and_a_work_budget(spec):
    p = vortex_problem(3)
    a = make("path", spec).plan(p, Termination(wall_s=120.0), seed=4)
    b = make("path", spec).plan(p, Termination(wall_s=120.0), seed=4)
    assert a.stopped_by != "wall_clock" and a.work_done == b.work_done
    assert np.array_equal(a.samples, b.samples) and a.cost == b.cost and a.status == b.status


@pytest.mark.parametrize("spec", ["aco", "aco:variant=paper", "greedy:local_search=true", "milp:max_nodes=50"])
def test_route_planners_are_deterministic_for_a_seed_and_a_work_budget(spec):
    p = load_instance(DATA.parent.parent / "gen1" / "berlin52-gen1-50.oplib")
    a = make("route", spec).plan(p, Termination(wall_s=300.0), seed=2)
    b = make("route", spec).plan(p, Termination(wall_s=300.0), seed=2)
    assert a.stopped_by != "wall_clock" and a.sequence == b.sequence and a.score == b.score
    assert a.history == b.history and a.bound == b.bound


def test_the_work_budget_overrides_the_planners_parameter_and_counts_evaluations():
    p = vortex_problem(2)
    res = make("path", "firefly:fireflies=20").plan(p, Termination(wall_s=60.0, work=7), seed=0)
    assert res.work_done == 7 and res.stopped_by == "work_budget" and res.work_unit == "iterations"
    capped = make("path", "firefly:fireflies=20").plan(p, Termination(wall_s=60.0, evaluations=20 * 16 * 2 + 100),
                                                       seed=0)
    assert capped.stopped_by == "evaluation_budget" and capped.evaluations <= 20 * 16 * 2 + 100


# --------------------------------------------------------------------------- a loaded machine changes nothing


SMALL = textwrap.dedent("""
    base = "none"
    seed = 5
    [area]
    x = [0, 5000]
    y = [0, 5000]
    [current]
    kind = "lamb"
    n_vortices = [2, 3]
    evolve = true
    [random_obstacles]
    count = 4
    moving_fraction = 0.5
    [network]
    waypoints = 6
    tasks = 4
    [mission]
    time_budget_s = 5000
    [planners]
    route = "aco:iterations=30"
    path = "firefly:iterations=15,fireflies=30"
""")


def _strip_clock(obj):
    """The record without what a clock measures (CPU and wall seconds)."""
    if isinstance(obj, dict):
        return {k: _strip_clock(v) for k, v in obj.items()
                if not (k.startswith("cpu") or k.endswith("cpu_s") or "wall" in k
                        or k in ("seconds", "setup_s", "solve_s", "simplify_s", "lattice_seconds", "polish_seconds"))}
    if isinstance(obj, list):
        return [_strip_clock(v) for v in obj]
    return obj


def _hog():
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


@pytest.mark.slow
def test_the_same_mission_on_an_idle_and_a_loaded_machine_gives_the_same_record(tmp_path):
    from mission.synchron import run_mission

    scen = load_scenario(text=SMALL)
    idle = run_mission(scen).to_dict()
    hogs = [_hog(), _hog()]
    try:
        loaded = run_mission(load_scenario(text=SMALL)).to_dict()
    finally:
        for h in hogs:
            h.kill()
    assert idle["budgets"]["mode"] == "work" and len(idle["legs"]) >= 2
    assert json.dumps(_strip_clock(idle), sort_keys=True, default=str) == \
        json.dumps(_strip_clock(loaded), sort_keys=True, default=str)


# --------------------------------------------------------------------------- a fast command line


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["path", "--help"], ["route", "--help"],
                                  ["compare", "--help"], ["export", "--help"], ["path", "NOPE.toml"],
                                  ["run", "--route", "bogus"], ["route", "NOPE.oplib"]])
@pytest.mark.capped
def test_help_and_bad_input_answer_fast(argv):
    """Under 0.5 s each on an idle machine (measured in comparisons). Here the outcome that decides it: the
    answer does not import the heavy libraries; and a generous cap (2x) on the child's CPU time, which a busy
    machine does not stretch as it stretches the wall clock (the subprocess timeout only catches a hang)."""
    code = ("import time, sys; c0 = time.process_time(); from synchron.cli import main\n"
            "try:\n    c = main(sys.argv[1:])\nexcept SystemExit as e:\n    c = e.code\n"
            "mods = ','.join(sorted({m.split('.')[0] for m in sys.modules}))\n"
            "sys.stderr.write(f'\\nCPU {time.process_time() - c0} {mods}\\n'); sys.exit(c)")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent.parent)}
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode in (0, 2), out.stderr
    cpu, mods = out.stderr.rsplit("CPU", 1)[1].split()
    # what makes an answer slow is what it imports: none of the heavy libraries, numpy not even for help
    heavy = {"casadi", "ompl", "matplotlib", "xarray", "cvxpy", "netCDF4", "dask"}
    if argv[-1] == "--help":
        heavy |= {"numpy", "scipy", "numba", "shapely"}
    assert not heavy & set(mods.split(",")), (argv, sorted(heavy & set(mods.split(","))))
    assert float(cpu) < 2 * 0.5, (argv, cpu)  # a generous cap on the child's CPU time, not its wall clock
