"""Old / new timing of the path and mission figures of issue 16, measured in one run.

    python -m comparisons.perf [--baseline REV] [--repeats N] [--skip-mission] [--only NAME,...]

The baseline revision (default ``main``) is checked out into a temporary git
worktree; the same probe script (this module's ``_PROBE``, which uses only
interfaces both trees have) is then run in a subprocess with
``PYTHONPATH=<tree>``, alternately in the baseline and in this tree, so both
see the same machine load. Each figure is the least CPU time (and wall time)
over ``--repeats`` runs, compiled kernels warmed first (numba's on-disk cache:
the first use after an edit compiles). Every probe also prints what it
computed (a cost, a travel time, a mission's outcome) so that the table says
whether the two trees gave the same answers (``same``: identical to 1e-9
relative).

Figures (the issue's goal table, paths and the mission):

- ``firefly``: one firefly call, the paper's 80 fireflies x 100 iterations, on
  the vortex leg ``vortex_problem(0)`` (goal <= 0.3 s);
- ``firefly>casadi``: the refinement chain on the same leg, its NLP built
  (goal <= 0.8 s); ``firefly>casadi:cached``: the same call again, when the
  tree can reuse an NLP built for the same structure (a mission's later legs
  and re-plans of one structure);
- ``evaluation``: one shared evaluation of 80 paths x 200 samples in an
  evolving layered 6-vortex field with the leg's obstacles (goal <= 3 ms);
  ``evaluation:1thread`` the same with ``SYNCHRON_THREADS=1`` (the CPU of
  two threads includes their hand-offs);
- ``mission``: the default ``synchron run`` (``--quiet --no-plots``), wall
  clock of the whole command (goal <= 20 s), after one untimed run in each
  tree (a fresh worktree's numba kernels compile there, not in the timing);
- ``firefly:held-out``: firefly 80 x 100 on six held-out legs
  (:func:`held_out_legs`: steady 3-6 vortex fields, 1-4 obstacles, 3.5 km,
  seeds no suite uses), one kernel thread, CPU per call: the median over the
  legs of each leg's least (goal <= 0.12 s); the table adds the per-leg
  old/new ratios (median and least);
- ``firefly>casadi:held-out``: the refinement chain on the same legs, its NLP
  built every call (the cache emptied), one kernel thread, CPU per call as
  above (goal <= 0.8 s); ``python -m comparisons.chain_gap`` gives its travel
  times against the reference planner's;
- ``path:process``: the whole ``synchron path`` process on the first
  held-out leg (a scenario file written for it), wall, warm (after one
  untimed run), one kernel thread (goal <= 0.5 s).

The machine's load (1-minute average over its cores) is printed before and
after: the machine is shared, so the ratios (measured side by side) are the
figures to read, not the absolute times.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["main", "FIGURES"]

REPO = Path(__file__).resolve().parents[1]

#: name -> (what, goal in s)
FIGURES = {
    "firefly": ("firefly 80 x 100, one vortex leg", 0.3),
    "firefly>casadi": ("firefly>casadi chain, the same leg (NLP built)", 0.8),
    "firefly>casadi:cached": ("firefly>casadi, a leg of an NLP structure seen before", 0.8),
    "evaluation": ("one evaluation 80 x 200, evolving layered 6-vortex field", 0.003),
    "evaluation:1thread": ("the same evaluation on one thread (SYNCHRON_THREADS=1)", 0.003),
    "mission": ("default `synchron run`, wall", 20.0),
    "firefly:held-out": ("firefly 80 x 100, six held-out legs, 1 thread (median)", 0.12),
    "firefly>casadi:held-out": ("firefly>casadi, six held-out legs, NLP built, 1 thread (median)", 0.8),
    "path:process": ("`synchron path` on a held-out leg, whole process, wall", 0.5),
}

#: seeds of the held-out legs (comparisons/cases.py's suites use 0-19)
HELD_OUT_SEEDS = (7001, 7002, 7003, 7004, 7005, 7006)


def held_out_legs(seeds=HELD_OUT_SEEDS) -> list[dict]:
    """The held-out legs as plain numbers (so that any tree rebuilds the same
    problem): :func:`comparisons.cases.vortex_problem` with 1-4 obstacles
    (one on the straight line) over the 3.5 km area, steady fields."""
    from comparisons.cases import vortex_problem

    legs = []
    for seed in seeds:
        p = vortex_problem(seed, n_obstacles=(1, 4))
        f, o = p.current, p.obstacles
        legs.append({"seed": seed, "start": p.start.tolist(), "goal": p.goal.tolist(),
                     "centres": f.centres.tolist(), "strengths": f.strengths.tolist(), "radii": f.radii.tolist(),
                     "obstacles": {"centres": o.centres.tolist(), "radius": o.radius.tolist(),
                                   "sigma": o.sigma.tolist()}, "bounds": [list(b) for b in p.bounds]})
    return legs


def leg_scenario(leg: dict) -> str:
    """A scenario file (TOML) whose ``[leg]`` is ``leg`` (:func:`held_out_legs`), firefly by default, in an
    otherwise empty world (``base = "none"``: not the default scenario's Gulf, whose land the leg would cross)."""
    vort = ", ".join(f"{{ x = {c[0]!r}, y = {c[1]!r}, strength = {s!r}, radius = {r!r} }}"
                     for c, s, r in zip(leg["centres"], leg["strengths"], leg["radii"]))
    o = leg["obstacles"]
    obs = "".join(f"\n[[obstacles]]\nx = {c[0]!r}\ny = {c[1]!r}\nz = {c[2]!r}\nradius = {r!r}\nsigma = {g!r}\n"
                  for c, r, g in zip(o["centres"], o["radius"], o["sigma"]))
    (x0, x1), (y0, y1), (z0, z1) = leg["bounds"]
    return (f"base = \"none\"\nseed = 1\n"
            f"[area]\nx = [{x0!r}, {x1!r}]\ny = [{y0!r}, {y1!r}]\ndepth = [{z0!r}, {z1!r}]\n"
            f"[current]\nkind = \"lamb\"\nvortices = [{vort}]\n{obs}\n[planners]\npath = \"firefly\"\n"
            f"[leg]\nstart = {leg['start']!r}\ngoal = {leg['goal']!r}\n")

# The probe: runs in either tree (only interfaces the baseline has too). argv: figure, repeats.
_PROBE = r'''
import json, sys, time
import numpy as np
fig, repeats = sys.argv[1], int(sys.argv[2])

def timed(fn):
    fn()  # warm caches (and numba's compiled kernels)
    cpu = wall = float("inf")
    out = None
    for _ in range(repeats):
        c, w = time.process_time(), time.perf_counter()
        out = fn()
        cpu, wall = min(cpu, time.process_time() - c), min(wall, time.perf_counter() - w)
    return cpu, wall, out

import inspect, os

def planned(spec, problem, seed=0):  # a tree from before the work budgets takes a wall-clock budget: one that never binds
    from planners.registry import make
    planner = make("path", spec)
    extra = {"time_budget_s": 600.0} if "time_budget_s" in inspect.signature(planner.plan).parameters else {}
    return planner.plan(problem, seed=seed, **extra)

def held_out():
    from models.obstacles import Obstacles
    from models.ocean import LambVortexField
    from models.vehicle import VehicleLimits
    from planners.base import PathProblem
    out = []
    for leg in json.loads(os.environ["SYNCHRON_PERF_LEGS"]):
        o = leg["obstacles"]
        out.append(PathProblem(start=leg["start"], goal=leg["goal"],
                               current=LambVortexField(np.array(leg["centres"]), np.array(leg["strengths"]),
                                                       np.array(leg["radii"])),
                               vehicle=VehicleLimits(), obstacles=Obstacles(o["centres"], o["radius"], o["sigma"],
                                                                            [False] * len(o["radius"])),
                               bounds=tuple(tuple(b) for b in leg["bounds"])))
    return out

if fig in ("firefly:held-out", "firefly>casadi:held-out"):
    spec = fig.split(":")[0]
    try:  # a tree that caches built NLPs: the figure builds every time
        from planners.path.casadi_nlp import _SOLVERS as cache
    except ImportError:
        cache = {}
    legs = held_out()
    planned(spec, legs[-1])
    per_leg, costs = [], []
    for p in legs:
        cpu, wall, r = timed(lambda: (cache.clear(), planned(spec, p))[1])
        per_leg.append(cpu)
        costs.append(float(r.cost))
    cpu, wall = float(np.median(per_leg)), float("nan")
    answer = {"costs": costs}
elif fig == "path:process":
    import subprocess, tempfile
    entry = "synchron" if os.path.isfile(os.path.join("synchron", "__main__.py")) else "mission.cli"  # older trees
    with tempfile.TemporaryDirectory() as tmp:
        scen = os.path.join(tmp, "leg.toml")
        open(scen, "w").write(os.environ["SYNCHRON_PERF_LEG_TOML"])
        cmd = [sys.executable, "-m", entry, "path", scen, "--json"]
        subprocess.run(cmd, check=True, capture_output=True)  # warm
        cpu = wall = float("inf")
        for _ in range(repeats):
            c0, w0 = os.times(), time.perf_counter()
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            w = time.perf_counter() - w0
            c1 = os.times()
            cpu = min(cpu, (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system))
            wall = min(wall, w)
    answer = {"travel_time_s": json.loads(out)["travel_time_s"]}
elif fig in ("firefly", "firefly>casadi", "firefly>casadi:cached"):
    from comparisons.cases import vortex_problem
    from planners.registry import make
    spec = fig.split(":")[0]
    p = vortex_problem(0)
    import inspect

    def plan(problem):  # a tree from before the work budgets takes a wall-clock budget: one that never binds
        planner = make("path", spec)
        extra = {"time_budget_s": 600.0} if "time_budget_s" in inspect.signature(planner.plan).parameters else {}
        return planner.plan(problem, seed=0, **extra)

    plan(vortex_problem(1))
    try:  # a tree that caches built NLPs: the cold figure builds every time
        from planners.path.casadi_nlp import _SOLVERS as cache
    except ImportError:
        cache = {}

    def call():
        if fig == "firefly>casadi":
            cache.clear()
        return plan(p)

    cpu, wall, r = timed(call)
    answer = {"cost": float(r.cost), "valid": bool(r.valid), "evaluations": int(r.evaluations)}
elif fig in ("evaluation", "evaluation:1thread"):
    from comparisons.cases import vortex_problem
    from models.ocean import LambVortexField
    from models.spline import sample_spline
    from planners.base import PathProblem
    from planners.path.evaluation import evaluate_paths
    rng = np.random.default_rng(0)
    f0 = LambVortexField.random(rng, (0, 3500), (0, 3500), n_vortices=(6, 6), max_speed=2.0)
    field = LambVortexField(f0.centres, f0.strengths, f0.radii, gamma=0.1, depth_variation=0.2, evolve=True, seed=1)
    ctrl = rng.uniform(0, 3500, (80, 7, 3))
    ctrl[..., 2] = rng.uniform(5, 50, (80, 7))
    S = sample_spline(ctrl, 200)
    base = vortex_problem(0)
    p = PathProblem(start=S[0, 0], goal=S[0, -1], current=field, vehicle=base.vehicle, obstacles=base.obstacles,
                    bounds=base.bounds)
    evaluate_paths(p, S)
    cpu, wall, ev = timed(lambda: evaluate_paths(p, S))
    answer = {"cost": [float(c) for c in ev.cost], "time": [float(t) for t in ev.time_s]}
elif fig == "mission":
    import os, subprocess, tempfile
    with tempfile.TemporaryDirectory() as out:
        entry = "synchron" if os.path.isfile(os.path.join("synchron", "__main__.py")) else "mission.cli"  # older trees
        cmd = [sys.executable, "-m", entry, "run", "--quiet", "--no-plots", "--out", out]
        c0, w0 = os.times(), time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - w0
        c1 = os.times()
        cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
        rec = json.load(open(os.path.join(out, "record.json")))
    answer = {k: rec[k] for k in ("arrived", "remaining_time_s", "weight_collected", "n_tasks_done", "distance_m",
                                  "collisions", "n_route_plans", "n_replans")}
    answer["cpu_route_s"], answer["cpu_path_s"] = rec["cpu_route_s"], rec["cpu_path_s"]
else:
    raise SystemExit(f"unknown figure {fig}")
print(json.dumps({"cpu": cpu, "wall": wall, "answer": answer, "per_leg": globals().get("per_leg")}))
'''


def _same(a, b, rtol=1e-9) -> bool:
    """Whether two probes computed the same thing (numbers within rtol)."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = set(a) - {"cpu_route_s", "cpu_path_s"}
        return keys == set(b) - {"cpu_route_s", "cpu_path_s"} and all(_same(a[k], b[k], rtol) for k in keys)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y, rtol) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)
    return a == b


class ProbeError(RuntimeError):
    """A probe's subprocess failed; the message names the figure, the tree and its last error line."""


def _probe(tree: Path, figure: str, repeats: int, script: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    if figure.endswith(":1thread") or figure.endswith(":held-out") or figure == "path:process":
        env["SYNCHRON_THREADS"] = "1"
    if figure.endswith(":held-out") or figure == "path:process":
        legs = held_out_legs()
        env["SYNCHRON_PERF_LEGS"] = json.dumps(legs)
        env["SYNCHRON_PERF_LEG_TOML"] = leg_scenario(legs[0])
    res = subprocess.run([sys.executable, str(script), figure, str(repeats)], cwd=tree, env=env,
                         capture_output=True, text=True)
    if res.returncode != 0:
        last = (res.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise ProbeError(f"figure {figure} failed in {tree}: {last}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def _arguments(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="main", help="git revision to compare with (default: main)")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per figure and tree (least is kept)")
    ap.add_argument("--rounds", type=int, default=2, help="alternations old/new per figure")
    ap.add_argument("--only", default="", help="comma-separated figures (default: all)")
    ap.add_argument("--skip-mission", action="store_true", help="leave out the mission (two long runs)")
    return ap.parse_args(argv)


def _figures(args) -> list[str] | None:
    """The figures to measure, or None (after one line on stderr) when an option is bad."""
    names = [n for n in (args.only.split(",") if args.only else FIGURES) if n]
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        print(f"perf: unknown figure(s) {', '.join(unknown)}; known: {', '.join(FIGURES)}", file=sys.stderr)
        return None
    for opt in ("repeats", "rounds"):
        if getattr(args, opt) < 1:
            print(f"perf: --{opt} must be at least 1, got {getattr(args, opt)}", file=sys.stderr)
            return None
    return [n for n in names if n != "mission"] if args.skip_mission else names


def _git(*cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *cmd], cwd=REPO, capture_output=True, text=True)


def main(argv=None) -> int:
    args = _arguments(argv)
    names = _figures(args)
    if names is None:
        return 2
    rev = _git("rev-parse", "--verify", args.baseline + "^{commit}")
    if rev.returncode != 0:
        print(f"perf: --baseline {args.baseline!r} is not a revision of {REPO}", file=sys.stderr)
        return 2
    base_rev = rev.stdout.strip()
    head = _git("rev-parse", "--short", "HEAD").stdout.strip()
    dirty = _git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    tmp = Path(tempfile.mkdtemp(prefix="synchron-perf-"))
    old_tree = tmp / "baseline"
    try:
        subprocess.run(["git", "worktree", "add", "--detach", str(old_tree), base_rev], cwd=REPO, check=True,
                       capture_output=True)
        script = tmp / "probe.py"
        script.write_text(_PROBE)
        print(f"baseline {args.baseline} ({base_rev[:10]}) vs this tree ({head}"
              f"{', with its uncommitted changes' if dirty else ''})")
        print("before: " + _load())
        results = {name: _measure(name, args, old_tree, script) for name in names}
        print("after: " + _load())
        print()
        _print_results(names, results)
        return 0
    except ProbeError as exc:
        print(f"perf: {exc}", file=sys.stderr)
        return 1
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(old_tree)], cwd=REPO, capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)


def _measure(name: str, args, old_tree: Path, script: Path) -> dict:
    """One figure in both trees, alternating old/new ``--rounds`` times: {side: least CPU, wall, answer}."""
    reps = 1 if name == "mission" else args.repeats
    rounds = 1 if name == "mission" else args.rounds
    best = {"old": None, "new": None}
    if name == "mission":  # one untimed run in each tree first: numba compiles a fresh tree's kernels
        for tree in (old_tree, REPO):
            _probe(tree, name, 1, script)
    for _ in range(rounds):
        for side, tree in (("old", old_tree), ("new", REPO)):
            r = _probe(tree, name, reps, script)
            b = best[side]
            best[side] = r if b is None else {"cpu": min(b["cpu"], r["cpu"]), "wall": min(b["wall"], r["wall"]),
                                              "answer": r["answer"], "per_leg": _least(b.get("per_leg"),
                                                                                       r.get("per_leg"))}
    o, n = best["old"], best["new"]
    print(f"  {name}: old {o['cpu']:.4f} s / new {n['cpu']:.4f} s CPU", flush=True)
    return best


def _least(a, b):
    """Element-wise least of two per-leg lists (None: the other)."""
    if a is None or b is None:
        return a if b is None else b
    return [min(x, y) for x, y in zip(a, b)]


def _print_results(names: list[str], results: dict) -> None:
    """The table of old/new figures, then the answers that differ and the mission's CPU split."""
    print(f"{'figure':<58} {'goal s':>7} {'old s':>9} {'new s':>9} {'old/new':>8} {'new wall':>9} "
          f"{'wall o/n':>9}  same")
    for name in names:
        what, goal = FIGURES[name]
        o, n = results[name]["old"], results[name]["new"]
        key = "wall" if name in ("mission", "path:process") else "cpu"
        same = "yes" if _same(o["answer"], n["answer"]) else "NO"
        print(f"{what:<58} {goal:>7.3g} {o[key]:>9.4f} {n[key]:>9.4f} {o[key] / n[key]:>7.2f}x "
              f"{n['wall']:>9.4f} {o['wall'] / n['wall']:>8.2f}x  {same}")
    print("(CPU seconds of the process, all its threads, least of the repeats; `new wall`: the wall clock; "
          "the mission and `synchron path`: wall seconds of the whole command)")
    for name in names:
        o, n = results[name]["old"].get("per_leg"), results[name]["new"].get("per_leg")
        if o and n:
            ratios = sorted(a / b for a, b in zip(o, n))
            print(f"{name}: per leg old/new {', '.join(f'{r:.2f}' for r in ratios)}x (median "
                  f"{statistics.median(ratios):.2f}x, least {ratios[0]:.2f}x); new CPU per leg "
                  f"{', '.join(f'{c:.3f}' for c in n)} s")
    for name in names:
        o, n = results[name]["old"], results[name]["new"]
        if not _same(o["answer"], n["answer"]):
            print(f"{name}: answers differ: old {json.dumps(o['answer'])[:300]}")
            print(f"{' ' * len(name)}                 new {json.dumps(n['answer'])[:300]}")
    if "mission" in results:
        o, n = results["mission"]["old"]["answer"], results["mission"]["new"]["answer"]
        print(f"mission CPU: TOM-P {o['cpu_route_s']:.1f} -> {n['cpu_route_s']:.1f} s, "
              f"LOP-P {o['cpu_path_s']:.1f} -> {n['cpu_path_s']:.1f} s")


if __name__ == "__main__":
    raise SystemExit(main())
