"""Same seed, same bits on any CPU: planners and a short mission give identical
results whichever BLAS kernels OpenBLAS picks (``OPENBLAS_CORETYPE``: what
other machines' CPUs select), whichever variants of its maths functions the C
library picks (``GLIBC_TUNABLES`` turning off AVX2 and FMA, as on a CPU without
them: glibc's exp, expm1, atan2 and tan then round differently, so the kernels
use :mod:`models._det_math` instead), whichever SIMD kernels numpy dispatches
(``NPY_DISABLE_CPU_FEATURES``: without AVX-512 numpy's own exp, expm1, log,
power, arctan2, tan, arcsin... round differently in 0.5-10 % of values, so what
feeds a decision uses :mod:`models.det_numpy` instead; its partitions and
unstable sorts order ties differently, so those that choose are stable) and
with one or two kernel threads.

Each configuration runs in its own process (the BLAS kernel is chosen when the
library loads). Excepted, by design: the internals of IPOPT (casadi) and of
scipy's SLSQP (the reference's polish), which call the BLAS they ship with;
so neither ``casadi`` nor ``reference`` is run here. Firefly runs with the
speed fixed and with the speed a decision (its speed genes, issue 28).
"""
import json
import os
import subprocess
import sys
from pathlib import Path

from comparisons.cpu_bits import GLIBC_NO_FMA, NPY_NO_AVX2, NPY_NO_AVX512

REPO = Path(__file__).resolve().parents[1]

_PROBE = r'''
import json
import numpy as np
from comparisons.cases import mission_route_problem, vortex_problem
from models.scenario import load_scenario
from mission.synchron import run_mission
from planners.base import Termination
from planners.registry import make

from numpy._core import _multiarray_umath as _umath
out = {}
p = vortex_problem(11, n_obstacles=(4, 4))
ff = make("path", "firefly:fireflies=24,iterations=12")
r = ff.plan(p, seed=3)
out["firefly"] = [r.cost.hex(), r.samples.tobytes().hex()[:64], r.evaluations]
# the paper's 80 x 100: about 6e5 attractions exp(-epsilon r^2), where glibc's exp with and without FMA
# differ in about 1 in 1000 (on 56d5e04, which called it, this cost's last digit changed)
out["firefly-paper"] = make("path", "firefly").plan(p, seed=3).cost.hex()
# re-planned on the move from that path (a warm start: the fit, the heading pin)
q = vortex_problem(11, n_obstacles=(4, 4))
from dataclasses import replace
q = replace(q, start=r.samples[40], start_velocity=np.array([1.5, 0.8, 0.0]), start_run_m=30.0)
w = ff.plan(q, seed=4, warm_start=r)
out["firefly-warm"] = [w.cost.hex(), w.samples.tobytes().hex()[:64]]
# the speed a decision on the energy objective (issue 28): the speed genes move beside the compiled iteration
from models.energy import ENERGY, EnergyModel
from models.vehicle import VehicleLimits
e = replace(p, vehicle=VehicleLimits(speed=2.5, speed_range=(0.5, 3.0), energy=EnergyModel()), objective=ENERGY)
s = ff.plan(e, seed=3)
out["firefly-speeds"] = [s.cost.hex(), s.speeds.tobytes().hex()[:64], s.samples.tobytes().hex()[:64]]
# the shared evaluation and the field on many paths and points: a maths function that rounds one value in
# a thousand differently shows here (the current's vortices, the turn and pitch terms of the verdict)
import hashlib
from planners.path.evaluation import evaluate_paths
rng = np.random.default_rng(0)
line = p.start + (p.goal - p.start) * np.linspace(0.0, 1.0, 40)[:, None]
wiggle = rng.normal(0.0, 1.0, (300, 40, 3)) * np.array([300.0, 300.0, 4.0]) * np.sin(np.linspace(0, np.pi, 40))[:, None]
ev = evaluate_paths(p, line + wiggle)
out["evaluation"] = hashlib.sha256(np.concatenate([ev.cost, ev.time_s, ev.violation]).tobytes()).hexdigest()
pts = np.column_stack([rng.uniform(0, 3500, 50000), rng.uniform(0, 3500, 50000), np.full(50000, 10.0)])
out["field"] = hashlib.sha256(np.asarray(p.current.velocity(pts, 0.0)).tobytes()).hexdigest()
o = make("path", "ompl:planner=BITstar,iterations=300").plan(p, seed=1)
out["ompl"] = o.cost.hex()
a = make("route", "aco:iterations=40").plan(mission_route_problem(2, n_waypoints=50), seed=1)
out["aco"] = [list(map(int, a.sequence)), float(a.score).hex(), float(a.time_s).hex()]
# an OPLib-style graph (integer coordinates, rounded times): ties everywhere, which numpy's partition and
# unstable sorts order by the SIMD kernels the CPU has (on 458adcd this route changed without AVX2)
from planners.base import RouteProblem
xy = np.random.default_rng(2).integers(0, 60, (50, 2)).astype(float)
T = np.rint(np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)))
tied = RouteProblem(travel_time=T, time_budget_s=150.0, start=0, end=0, node_prize=np.r_[0.0, np.ones(49)])
a = make("route", "aco:iterations=60").plan(tied, seed=1)
out["aco-ties"] = [list(map(int, a.sequence)), float(a.score).hex()]
sc = load_scenario(text="""
base = "none"
seed = 5
[area]
x = [0, 4000]
y = [0, 4000]
depth = [0, 50]
[current]
kind = "lamb"
vortices = [{x = 1500, y = 2000, strength = 9000, radius = 500}, {x = 3000, y = 1000, strength = -7000, radius = 400}]
gamma = 0.1
evolve = true
[[obstacles]]
x = 2000
y = 2000
z = 20
radius = 60
sigma = 5
moving = true
[network]
waypoints = 8
tasks = 4
[mission]
time_budget_s = 5000
[planners]
path = "firefly:fireflies=16,iterations=8"
""")
rec = run_mission(sc).to_dict()
out["mission"] = [rec["flown_sequence"], float(rec["remaining_time_s"]).hex(),
                  [float(leg["t_path_s"]).hex() for leg in rec["legs"]]]
# numpy's SIMD targets, and those this process runs (not compared: the test checks that the settings took)
out["npy"] = [list(_umath.__cpu_dispatch__), [t for t in _umath.__cpu_dispatch__ if _umath.__cpu_features__.get(t)]]
print(json.dumps(out))
'''


#: glibc's CPU features turned off (its maths functions take their variants without FMA); numpy's dispatch
#: targets a Haswell lacks (AVX-512) and those a Nehalem lacks too (AVX2, FMA3), read when numpy is imported
NO_FMA = GLIBC_NO_FMA


def _run(coretype: str | None, threads: int, no_fma: bool = False) -> subprocess.Popen:
    """The probe in a process that sees the CPU as a ``coretype`` would (OpenBLAS's kernel, numpy's SIMD
    targets; ``no_fma``: glibc's variants without AVX2 and FMA, numpy's too); None: this host's own."""
    env = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_THREADS=str(threads))
    for name in ("OPENBLAS_CORETYPE", "GLIBC_TUNABLES", "NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES"):
        env.pop(name, None)
    if coretype:
        env["OPENBLAS_CORETYPE"] = coretype
        env["NPY_DISABLE_CPU_FEATURES"] = NPY_NO_AVX2 if no_fma else NPY_NO_AVX512
    if no_fma:
        env["GLIBC_TUNABLES"] = NO_FMA
    return subprocess.Popen([sys.executable, "-c", _PROBE], cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_planners_and_a_mission_do_not_depend_on_the_blas_kernel_the_maths_library_or_the_threads():
    # as on a Haswell (AVX2 and FMA, no AVX-512) and a Nehalem (neither: OpenBLAS's kernel, numpy's SIMD
    # targets and glibc's variants without FMA together); this host has AVX-512 (numpy's default kernels)
    configs = [(None, 1, False), ("Haswell", 2, False), ("Nehalem", 1, True), ("Nehalem", 2, True)]
    procs = [_run(*c) for c in configs]
    results = []
    for config, proc in zip(configs, procs):
        stdout, stderr = proc.communicate(timeout=900)
        assert proc.returncode == 0, f"{_say(config)}: {stderr[-2000:]}"
        results.append(json.loads(stdout.strip().splitlines()[-1]))
        off = set((NPY_NO_AVX2 if config[2] else NPY_NO_AVX512).split()) if config[0] else set()
        targets, running = results[-1].pop("npy")
        assert off <= set(targets) and not off & set(running), f"{_say(config)}: numpy does not take {off}"
    first = results[0]
    assert first["mission"][0] and len(first["mission"][2]) >= 3  # a real mission: legs were flown
    for config, res in zip(configs[1:], results[1:]):
        for key in first:
            assert res[key] == first[key], f"{key} differs with {_say(config)}"


def _say(config) -> str:
    core, threads, no_fma = config
    npy = "" if core is None else f", NPY_DISABLE_CPU_FEATURES={NPY_NO_AVX2 if no_fma else NPY_NO_AVX512}"
    return f"OPENBLAS_CORETYPE={core}, {threads} threads" + npy + (f", GLIBC_TUNABLES={NO_FMA}" if no_fma else "")
