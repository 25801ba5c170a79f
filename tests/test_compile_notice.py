"""The first run says that numba compiles (issue 26 item 3), and only then.

The decision is checked without compiling anything: an empty
``NUMBA_CACHE_DIR`` lacks every kernel; after the warm-ups this tree's cache
lacks none. The real first run (a cold cache: a minute of compilation) is
marked slow.
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mission import compile_notice

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data" / "orienteering"
LEG = '[current]\nkind = "uniform"\nu = 0.3\n[leg]\nstart = [0, 0, 10]\ngoal = [1500, 200, 10]\n'


def _python(code: str, cache_dir=None, **env) -> subprocess.CompletedProcess:
    e = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_NOTICE="1", **env)
    if cache_dir is not None:
        e["NUMBA_CACHE_DIR"] = str(cache_dir)
    return subprocess.run([sys.executable, "-c", code], cwd=REPO, env=e, capture_output=True, text=True,
                          timeout=600)


def _warm_every_kernel() -> None:
    from comparisons.cases import vortex_problem
    from models._lamb_kernel import warm_up as lamb_warm_up
    from planners.path._compiled_evaluation import warm_up_once
    from planners.registry import make
    from planners.route.aco import warm_up as aco_warm_up

    warm_up_once()
    lamb_warm_up()
    aco_warm_up()
    make("path", "firefly:fireflies=4,iterations=2").plan(vortex_problem(0), seed=0)


def test_after_the_warm_ups_no_kernel_is_missing_from_the_cache():
    _warm_every_kernel()
    assert compile_notice.uncached_kernels() == []


def test_an_empty_cache_is_announced_once_and_a_real_compilation_too(tmp_path):
    # no kernel compiles here: the look-up reads the (empty) cache's index; then one tiny function compiles
    r = _python("from mission import compile_notice as c\n"
                "missing = c.uncached_kernels()\n"
                "print(len(missing), sum(m.startswith('planners.route.') for m in missing))\n"
                "c.first_run_notice()\n"
                "c.first_run_notice()\n", cache_dir=tmp_path)
    assert r.returncode == 0, r.stderr
    n_missing, n_route = map(int, r.stdout.split())
    entry = compile_notice.ENTRY_KERNELS
    assert (n_missing, n_route) == (sum(len(v) for kind in entry.values() for v in kind.values()),
                                    sum(map(len, entry["route"].values())))
    assert r.stderr.splitlines() == [compile_notice.NOTICE]
    r = _python("from numba import njit\nfrom mission import compile_notice as c\nc.watch()\n"
                "f = njit(lambda x: x + 1)\nprint(f(1), f(2))\n", cache_dir=tmp_path)
    assert r.returncode == 0 and r.stdout.split() == ["2", "3"]
    assert r.stderr.splitlines() == [compile_notice.NOTICE]  # at the first compilation, once


def test_a_warm_cache_says_nothing_and_a_bad_setting_is_refused(tmp_path):
    _warm_every_kernel()
    leg = tmp_path / "leg.toml"
    leg.write_text(LEG)
    cmd = [sys.executable, "-m", "synchron", "path", str(leg), "--json"]
    e = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_NOTICE="1")
    r = subprocess.run(cmd, cwd=REPO, env=e, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and compile_notice.NOTICE not in r.stderr, r.stderr
    e = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_NOTICE="yes")
    r = subprocess.run(cmd, cwd=REPO, env=e, capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "synchron: error: SYNCHRON_COMPILE_NOTICE: expected 0 or 1, got 'yes'"]


@pytest.mark.slow
def test_the_first_run_from_a_cold_cache_says_so_first_and_the_second_does_not(tmp_path):
    """The cheapest command that compiles (a route on a 21-node benchmark by greedy insertion: the
    route kernels only, half the compilation of a path); ``synchron path``'s and ``synchron run``'s
    decision is the same function, checked without compiling above."""
    instance = DATA / "classic" / "tsiligirides" / "set2" / "tsiligirides_problem_2_budget_38.txt"
    e = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_NOTICE="1", NUMBA_CACHE_DIR=str(tmp_path / "nc"))
    runs = [subprocess.run([sys.executable, "-m", "synchron", "route", str(instance), "--planner", "greedy", "--json"],
                           cwd=REPO, env=e, capture_output=True, text=True, timeout=900) for _ in range(2)]
    assert all(r.returncode == 0 and '"status"' in r.stdout for r in runs), runs[-1].stderr
    assert runs[0].stderr.splitlines()[0] == compile_notice.NOTICE
    assert compile_notice.NOTICE not in runs[1].stderr  # the route's lazy kernels: all it needs


_LAZY_PROBE = r'''
import itertools, json
import numpy as np, shapely
from numba.core.registry import CPUDispatcher
from models import _compiled_physics as K
from models.bathymetry import Bathymetry
from models.obstacles import Obstacles
from models.ocean import LambVortexField, UniformCurrent
from models.terrain import Terrain
from planners.path import _compiled_evaluation as C
from planners.path.evaluation import evaluate_paths
from planners.problems import PathProblem
from planners.route import moves
from planners.route.data import compile_problem, initial_route
from planners.problems import RouteProblem

def signatures(module):
    return sum(len(f.signatures) for f in vars(module).values() if isinstance(f, CPUDispatcher))

out = []
field = LambVortexField(np.array([[300.0, 700.0]]), np.array([500.0]), np.array([150.0]))
land = Terrain.from_polygons([shapely.box(400, 400, 600, 600)], (0, 1000), (0, 1000), resolution_m=50)
static = Obstacles([[500.0, 200.0, 10.0]], [20.0], [1.0], [False])
moving = Obstacles([[200.0, 500.0, 10.0]], [20.0], [1.0], [True], drift=UniformCurrent(0.1, 0.0))
floor = Bathymetry.synthetic((0, 1000), (0, 1000), "slope", resolution_m=100.0)
for t, o, b in [(None, None, None), (None, static, None), (land, None, None), (None, moving, None),
                (None, None, floor), (land, static, floor)]:  # each adds kernels the ones before did not need
    p = PathProblem(start=[50, 50, 10], goal=[950, 950, 10], current=field, terrain=t, obstacles=o, bathymetry=b,
                    bounds=((0, 1000), (0, 1000), (0, 100)))
    C.warm_up_for(p)
    before = signatures(K)
    S = np.stack([np.linspace(p.start, p.goal, 12), np.linspace(p.start, [900, 100, 10], 12)])
    S[1, -1] = p.goal
    for exact in (False, True):
        evaluate_paths(p, S, exact=exact)
        evaluate_paths(p, S[:1], exact=exact)
    out.append([sorted(C.world_features(p)), before, signatures(K)])
rng = np.random.default_rng(1)
xy = rng.uniform(0.0, 100.0, (30, 2))
T = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + 1.0
d = compile_problem(RouteProblem(travel_time=T, time_budget_s=300.0, start=0, end=0, node_prize=np.ones(30)))
for settings in ({}, {"use_or_opt": False}, {"use_or_opt": "granular", "granular": True, "gap_pairs": 3}):
    moves.warm_up(moves.local_search_kernels(**settings))
    before = signatures(moves)
    moves.local_search(d, initial_route(d), **settings)
    out.append([sorted(moves.local_search_kernels(**settings)), before, signatures(moves)])
print(json.dumps(out))
'''


def test_the_lazy_warm_ups_compile_what_the_world_needs_and_nothing_is_left_for_the_clock():
    """Each world's (and local search's) warm-up leaves nothing to compile for its evaluations: a fresh
    process (kernels loaded from the cache, which the warm-ups fill when it is empty)."""
    import json

    r = _python(_LAZY_PROBE)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = json.loads(r.stdout.strip().splitlines()[-1])
    assert [row[0] for row in rows[:2]] == [[], ["obstacles"]]
    # static obstacles, land, moving obstacles and the granular moves each load kernels the worlds (settings)
    # before them had not: an open-water leg (a small graph) does not compile them
    assert rows[0][1] < rows[1][1] < rows[2][1] < rows[3][1] and rows[7][1] < rows[8][1]
    for features, before, after in rows:
        assert after == before, f"{features}: {after - before} kernel signatures compiled after the warm-up"
