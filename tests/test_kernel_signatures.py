"""Each numba kernel compiles one specialisation (issue 26 item 3: a first run compiles each kernel once).

numba compiles a kernel again for every new combination of argument types: a read-only array (a
``np.broadcast_to`` view) is a type of its own, so is an int where a float came before. A short
workload that reaches the kernels the way the commands do (a leg planned through ``synchron path``
with static and moving obstacles, firefly on a coastal vortex leg, a route search, the field and the
travel-time law called with a scalar and with an array of times), then the warm-ups of a first run's
compile workers (mission.kernel_workers), must leave every dispatcher of synchron's modules with one
signature: the workers compile what the commands load, and every kernel a worker claims (a command
waits for it) is among them. It runs in a fresh process (other tests call kernels with types of their
own) on the tree's cache.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_WORKLOAD = r'''
import contextlib, io, json, sys
import numpy as np
from numba.core.registry import CPUDispatcher
from comparisons.cases import coast_terrain, mission_route_problem, vortex_problem
from models import _compiled_physics as K
from models.ocean import LambVortexField
from planners.registry import make
from mission.kernel_workers import SHARES, warm_share
from synchron.cli import main

with contextlib.redirect_stdout(io.StringIO()):
    assert main(["path", "examples/open_water_leg.toml", "--json"]) == 0
make("path", "firefly:fireflies=6,iterations=3").plan(vortex_problem(1, terrain=coast_terrain()), seed=0)
make("route", "aco").plan(mission_route_problem(0, n_waypoints=12, n_tasks=6, budget_s=3000.0), seed=0)
from planners.route.aco import warm_up as route_warm_up
route_warm_up()  # every local-search move, as a large graph's settings (granular, or-opt, exchange) load them
field = LambVortexField(np.array([[300.0, 700.0]]), np.array([500.0]), np.array([150.0]), gamma=0.1,
                        depth_variation=0.2, evolve=True, seed=0)
pts = np.array([[100.0, 200.0, 10.0], [400.0, 600.0, 30.0]])
for t in (5.0, np.array([5.0, 60.0])):  # a scalar time and one per point
    field.velocity(pts, t)
Q = np.stack([np.linspace([0, 0, 10], [900, 400, 10], 5)] * 2)
for t0 in (0.0, np.zeros(2)):
    K.travel_time_arrays(Q, field, 2.0, t0)
    K.travel_time_arrays(Q, field, np.full((2, 4), 2.0), t0)
for share in SHARES:  # the first-run workers' warm-ups: the very signatures the commands use
    warm_share(share)
claimed_unreached = [f"{m}.{k}" for share in SHARES.values() for m, ks in share.items() for k in ks
                     if not getattr(getattr(sys.modules[m], k, None), "signatures", None)]  # (or renamed)
counts = {}
for name, module in list(sys.modules.items()):
    if name.split(".")[0] in ("models", "planners", "mission", "comparisons"):
        for f in vars(module).values():
            if isinstance(f, CPUDispatcher) and f.py_func.__module__ == name and f.signatures:
                counts[f"{name}.{f.py_func.__name__}"] = [str(s) for s in f.signatures]
print(json.dumps([counts, claimed_unreached]))
'''


def test_each_kernel_the_commands_and_the_first_run_workers_reach_compiles_one_specialisation():
    env = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_NOTICE="0")
    r = subprocess.run([sys.executable, "-c", _WORKLOAD], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    counts, claimed_unreached = json.loads(r.stdout.strip().splitlines()[-1])
    assert claimed_unreached == []  # a first run's worker compiles every kernel it claims
    assert len(counts) >= 30  # the workload reached the field, travel-time, verdict, firefly and route kernels
    for kernel in ("models._compiled_physics._field_eval", "models._compiled_physics.moving_obstacle_stage",
                   "models._compiled_physics.land_stage", "models._lamb_kernel.lamb_field",
                   "planners.path._compiled_firefly.firefly_iteration", "planners.route.moves._two_opt"):
        assert kernel in counts
    twice = {k: v for k, v in counts.items() if len(v) > 1}
    assert not twice, f"kernels compiled more than once: {twice}"
