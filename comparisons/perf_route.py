"""Performance of the route search: a TOM-P call, old code against new, in one run.

    python -m comparisons.perf_route [--baseline REV] [--seeds 0,1,2] [--repeats N]
                                     [--spec SPEC] [--oplib NAME ...] [--data DIR]

Times ``plan`` of the scenario's route planner (``aco``) on the default
mission's first TOM-P problem (50 waypoints,
:func:`mission.problems.route_problem_from_scenario`), one call per seed, the
least over ``--repeats`` rounds of the process's CPU time per call (on a shared
machine the CPU time, not the wall time, is what the code costs; the least of
the rounds is the one the other processes disturbed least), after one warm-up
call (numba compilation and caches are not counted). ``--oplib NAME`` adds OPLib instances (the full
iteration budget, no wall-clock cut: 600 s).

``--baseline REV`` (a git revision of this repository; the branch point,
``$(git merge-base main HEAD)``, so that both sides build the same problem)
runs the same measurement on that revision's code too - extracted with ``git archive``
into a temporary folder and run in a separate process with the same
interpreter - alternating old and new rounds, so both see the same machine
load. It prints each side's CPU time per call, the ratio old / new, and
whether the routes (sequence, score) are identical for every seed; with
``--spec`` both sides run that spec instead (a spec the old code knows, e.g.
to compare the same algorithm). Without a baseline it prints the new figures
only.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _oplib_file(name: str, data: str | None) -> Path | None:
    """The OPLib instance file named ``name`` (file stem) under the data folder, or None."""
    root = Path(data) if data else REPO.parent / "shared" / "data" / "orienteering"
    files = sorted(root.glob(f"**/{name}.oplib"))
    return files[0] if files else None


def _problems(oplib: list[str], data: str | None):
    from mission.problems import route_problem_from_scenario
    from models.scenario import default_scenario

    sc = default_scenario()
    out = [("tomp-default", route_problem_from_scenario(sc), sc.config["planners"]["route"])]
    if oplib:
        from planners.route.instances import load_instance

        for name in oplib:  # main() has checked that every name is there
            out.append((name, load_instance(_oplib_file(name, data)), None))
    return out


def _capped_plan(planner, cap_s: float = 600.0):
    """``plan(problem, seed)`` of ``planner`` under a wall-clock cap that does
    not bind, in either contract: ``plan(problem, termination)`` or (code
    before issue 25) the ``time_budget_s`` keyword."""
    import inspect

    if "termination" in inspect.signature(planner.plan).parameters:
        from planners.base import Termination

        return lambda problem, seed: planner.plan(problem, Termination(cap_s), seed=seed)
    return lambda problem, seed: planner.plan(problem, time_budget_s=cap_s, seed=seed)


def measure(spec: str | None, seeds: list[int], rounds: int, oplib: list[str], data: str | None) -> dict:
    """One side's figures: per problem, the CPU time per call of each round (s) and each seed's route."""
    from planners.registry import make

    res = {}
    for name, problem, default_spec in _problems(oplib, data):
        planner = make("route", spec or default_spec or "aco")
        plan = _capped_plan(planner)
        plan(problem, seeds[0])  # warm-up: compilation, caches
        times, routes = [], {}
        for _ in range(rounds):
            t0 = time.process_time()
            for s in seeds:
                r = plan(problem, s)
                routes[str(s)] = [list(map(int, r.sequence)), float(r.score), r.message]
            times.append((time.process_time() - t0) / len(seeds))
        res[name] = {"times": times, "routes": routes, "planner": planner.spec}
    return res


def _side(code_root: Path, args, rounds: int) -> dict:
    cmd = [sys.executable, "-P", str(Path(__file__).resolve()), "--measure", "--rounds", str(rounds),
           "--seeds", args.seeds] + (["--spec", args.spec] if args.spec else [])
    for name in args.oplib:
        cmd += ["--oplib", name]
    if args.data:
        cmd += ["--data", args.data]
    env = dict(os.environ, PYTHONPATH=str(code_root), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=code_root)
    if out.returncode != 0:
        raise SystemExit(f"perf_route: the measurement failed in {code_root}:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _extract(rev: str, into: Path) -> Path:
    arch = into / "src.tar"
    done = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", "-o", str(arch), rev],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"perf_route: git archive {rev!r} failed: {done.stderr.strip()}")
    root = into / "baseline"
    with tarfile.open(arch) as tar:
        tar.extractall(root, filter="data")
    return root


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=None,
                    help="git revision to compare with (e.g. the branch point: $(git merge-base main HEAD))")
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated seeds, one call each per round")
    ap.add_argument("--repeats", type=int, default=3, help="rounds per side (alternating old and new)")
    ap.add_argument("--spec", default=None, help="route planner spec for both sides (default: the scenario's)")
    ap.add_argument("--oplib", action="append", default=[], help="also time this OPLib instance (repeatable)")
    ap.add_argument("--data", default=None, help="orienteering data folder (for --oplib)")
    ap.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--rounds", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        seeds = []
    missing = [name for name in args.oplib if _oplib_file(name, args.data) is None]
    problem = None
    if not seeds:
        problem = f"--seeds must be comma-separated integers, got {args.seeds!r}"
    elif args.repeats < 1 or args.rounds < 1:
        opt = "repeats" if args.repeats < 1 else "rounds"
        problem = f"--{opt} must be at least 1, got {getattr(args, opt)}"
    elif missing:
        problem = f"--oplib {missing[0]!r}: no such instance in the orienteering data (--data DIR)"
    elif args.baseline and subprocess.run(["git", "-C", str(REPO), "rev-parse", "--verify", "--quiet",
                                           args.baseline + "^{commit}"], capture_output=True).returncode != 0:
        problem = f"--baseline {args.baseline!r} is not a revision of {REPO}"
    if problem:
        print(f"perf_route: {problem}", file=sys.stderr)
        return 2
    if args.measure:
        print(json.dumps(measure(args.spec, seeds, args.rounds, args.oplib, args.data)))
        return 0
    sides = {"new": REPO}
    with tempfile.TemporaryDirectory(prefix="perf_route_") as tmp:
        if args.baseline:
            sides = {"old": _extract(args.baseline, Path(tmp)), "new": REPO}
        got: dict[str, dict] = {k: {} for k in sides}
        for _ in range(args.repeats):  # alternate, one round each, so that both see the same load
            for k, root in sides.items():
                for name, v in _side(root, args, 1).items():
                    g = got[k].setdefault(name, {"times": [], "routes": v["routes"], "planner": v["planner"]})
                    g["times"] += v["times"]
    for name in got["new"]:
        new = got["new"][name]
        t_new = min(new["times"])
        line = f"{name:22s} new {t_new:7.3f} s CPU/call ({new['planner']})"
        if "old" in got:
            old = got["old"][name]
            t_old = min(old["times"])
            same = old["routes"] == new["routes"]
            line += f"   old {t_old:7.3f} s CPU/call   old/new {t_old / t_new:5.2f}x   routes identical: {same}"
            if not same:
                for s in new["routes"]:
                    o, n = old["routes"][s], new["routes"][s]
                    if o != n:
                        line += f"\n    seed {s}: old score {o[1]:g} ({o[2]}), new score {n[1]:g} ({n[2]})"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
