"""The refinement chain against the reference planner on legs no suite or test was tuned on.

    python -m comparisons.chain_gap [--spec SPEC] [--repeats N]

For each leg: the ``reference`` planner's travel time (lattice, polish and a
casadi refinement at its checked settings; about 20 s of CPU per leg), then
``SPEC`` (default ``firefly>casadi``) with its NLP built on every call (the
solver cache emptied), seed 0, on one kernel thread: its travel time over the
reference's, its first stage's, the least CPU seconds per call over
``--repeats`` runs (the whole chain, and its last stage), and what ended
IPOPT. Then the worst and median ratio and CPU. The legs: the six held-out
legs of :func:`comparisons.perf.held_out_legs` (seeds 7001-7006, 1-4
obstacles) and four of the ``path-vortex`` style (seeds 9001-9004, 2-5
obstacles; the suites use seeds 0-19). The machine's load is printed before
and after: CPU seconds on a shared machine run high.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

__all__ = ["LEGS", "main"]

#: (name, seed, obstacles range of :func:`comparisons.cases.vortex_problem`)
LEGS = tuple([(f"held-out {s}", s, (1, 4)) for s in (7001, 7002, 7003, 7004, 7005, 7006)]
             + [(f"path-vortex {s}", s, (2, 5)) for s in (9001, 9002, 9003, 9004)])


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def _leg_row(name: str, problem, spec: str, repeats: int) -> dict:
    """One leg: the reference's time, then the chain's (least CPU of the repeats, NLP built each time)."""
    from planners.base import Termination
    from planners.path import casadi_nlp
    from planners.registry import make

    ref = make("path", "reference").plan(problem, Termination(wall_s=600.0), seed=0)
    cpu, res = float("inf"), None
    for _ in range(repeats):
        casadi_nlp._SOLVERS.clear()
        c0 = time.process_time()
        res = make("path", spec).plan(problem, Termination(wall_s=60.0), seed=0)
        cpu = min(cpu, time.process_time() - c0)
    stages = res.info.get("stages", [])
    return {"leg": name, "reference_s": ref.travel_time_s, "ratio": res.travel_time_s / ref.travel_time_s,
            "first": stages[0]["cost"] / ref.travel_time_s if stages else float("nan"), "cpu": cpu,
            "last_cpu": stages[-1]["cpu_s"] if stages else cpu, "valid": res.valid, "status": str(res.status),
            "ipopt": f"{res.info.get('ipopt_status', '-')} ({res.info.get('ipopt_iterations', '-')} it.), "
                     f"{res.info.get('source', '-')}"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="firefly>casadi", help="the path planner spec to measure")
    ap.add_argument("--repeats", type=int, default=2, help="timed calls per leg (least CPU is kept)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        print(f"chain_gap: --repeats must be at least 1, got {args.repeats}", file=sys.stderr)
        return 2
    os.environ["SYNCHRON_THREADS"] = "1"
    from comparisons.cases import vortex_problem
    from planners.registry import SpecError, make

    try:
        make("path", args.spec)
    except SpecError as exc:
        print(f"chain_gap: --spec: {exc}", file=sys.stderr)
        return 2
    print("before: " + _load())
    print(f"{'leg':<18} {'reference s':>12} {'first/ref':>10} {'spec/ref':>10} {'CPU s':>7} {'last s':>7}  "
          f"status, IPOPT")
    rows = []
    for name, seed, obstacles in LEGS:
        r = _leg_row(name, vortex_problem(seed, n_obstacles=obstacles), args.spec, args.repeats)
        rows.append(r)
        print(f"{r['leg']:<18} {r['reference_s']:>12.3f} {r['first']:>10.5f} {r['ratio']:>10.5f} {r['cpu']:>7.3f} "
              f"{r['last_cpu']:>7.3f}  {r['status']}, {r['ipopt']}", flush=True)
    ratios, cpus = [r["ratio"] for r in rows], [r["cpu"] for r in rows]
    print(f"{args.spec}: travel time / reference worst {max(ratios):.5f}, median {statistics.median(ratios):.5f}; "
          f"CPU per call worst {max(cpus):.3f} s, median {statistics.median(cpus):.3f} s; "
          f"{sum(r['valid'] for r in rows)}/{len(rows)} valid")
    print("after: " + _load())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
