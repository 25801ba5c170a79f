"""The ``synchron`` command line.

    synchron run [SCENARIO] [--route SPEC] [--path SPEC] [--seed N] [--out DIR] [--json]
    synchron route INSTANCE [--planner SPEC] [--time-budget S] [--seed N] [--json]
    synchron path SCENARIO [--planner SPEC] [--time-budget S] [--seed N] [--json] [--out DIR]
    synchron planners [--json]
    synchron compare SUITE [--planners A,B,...] [--runs N] [--seed N] [--executor local|dask://HOST:PORT] [--out DIR]
    synchron export RECORD --format FORMAT [--out FILE] [--waypoints-only] [--tolerance M] [--scenario FILE]
    synchron field SCENARIO --at X,Y,Z[,T] [--lat LAT --lon LON] [--json]

Exit codes: 0 success, 1 planned but the mission failed or aborted (or no
valid plan was found), 2 bad input (one line naming the problem, no
traceback), 3 an internal error (set SYNCHRON_DEBUG=1 for the traceback).
"""
from __future__ import annotations

import argparse

from mission.console import (  # noqa: F401 (re-exported: the command-line vocabulary)
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    InputError,
    exit_process,
    guarded,
    print_json,
)


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got '{text}'") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number of seconds, got '{text}'")
    return v


def _count(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got '{text}'") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got '{text}'")
    return v


_seed = _count  # a seed is a non-negative integer too


# --------------------------------------------------------------------------- commands


def cmd_planners(args) -> int:
    from planners.registry import describe

    rows = describe()
    if args.json:
        print_json(rows)
        return EXIT_OK
    for kind in ("route", "path"):
        print(f"{kind} planners")
        for r in (r for r in rows if r["kind"] == kind):
            print(f"  {r['name']:<10} {r['summary']}")
            if r.get("work_param"):
                print(f"  {'':<10} work budget: {r['work_param']} ({r['work_unit']})")
            for k, v in r["params"].items():
                doc = r["docs"].get(k) or ""
                print(f"  {'':<12}{k}={v!r}  [{r['allowed'].get(k, '')}]" + (f"  {doc}" if doc else ""))
            if r["notes"]:
                print(f"  {'':<10} notes: {r['notes']}")
        print()
    print("spec syntax: NAME[:key=value,...]; chains A>B warm-start B from A (e.g. firefly>casadi)")
    return EXIT_OK


def cmd_path(args) -> int:
    from mission.io import check_output_dir
    from mission.leg_output import leg_samples, write_leg_outputs
    from models.scenario import load_scenario

    if args.out is not None:
        check_output_dir(args.out, "--out")  # before any planning
    scen = load_scenario(args.scenario)
    if args.seed is not None:
        scen = scen.with_seed(args.seed)
    spec = scen.config["planners"]["path"] if args.planner is None else args.planner
    planner = _make_planner("path", spec, "--planner" if args.planner is not None else "planners.path")
    budget = _budget(args, scen.config["planners"], "path")
    problem = scen.leg_problem()
    res = planner.plan(problem, budget=budget, seed=scen.seed)
    if res.status.value == "invalid_input":
        raise InputError(f"leg: {res.message}")
    files = write_leg_outputs(args.out, problem, res, scen.frame()) if args.out is not None else {}
    out = {
        "status": res.status.value,
        "message": res.message,
        "planner": res.planner,
        "travel_time_s": res.travel_time_s,
        "length_m": res.length_m,
        "violation": res.violation,
        "violations": res.violations,
        "cost": res.cost,
        "cpu_s": res.cpu_s,
        "wall_s": res.wall_s,
        "evaluations": res.evaluations,
        "stopped_by": res.stopped_by,
        "work_done": res.work_done,
        "work_unit": res.work_unit,
        "budget": res.budget,
        "valid": res.valid,
        "start": problem.start,
        "goal": problem.goal,
        "samples": leg_samples(res, scen.frame()),
        "files": files,
    }
    if args.json:
        print_json(out)
    else:
        fmt = lambda v: "(" + ", ".join(f"{c:g}" for c in v) + ")"  # noqa: E731
        print(f"leg {fmt(problem.start)} -> {fmt(problem.goal)} m with {res.planner}")
        print(f"  status       {res.status.value} ({res.message})")
        print(f"  travel time  {res.travel_time_s:.3f} s")
        print(f"  length       {res.length_m:.1f} m")
        print(f"  violation    {res.violation:.6g}")
        print(f"  stopped by   {res.stopped_by} after {res.work_done} {res.work_unit} ({res.budget.get('mode')} mode)")
        print(f"  cpu          {res.cpu_s:.3f} s")
        if files:
            print("wrote " + ", ".join(str(f) for f in files.values()))
    return EXIT_OK if res.valid else EXIT_FAILED


def _make_planner(kind: str, spec: str, key: str):
    """The planner of a spec; a bad spec is an input error naming where it came from."""
    from planners.registry import SpecError, make

    try:
        return make(kind, spec)
    except SpecError as exc:
        raise InputError(f"{key}: {exc}") from None


def _budget(args, planners_cfg: dict, kind: str):
    """The planner budget of a ``path`` / ``route`` command: deterministic
    (work) by default with the scenario's cap, real time with ``--realtime``
    (the scenario's deadline); ``--time-budget`` sets the cap / deadline,
    ``--work`` and ``--evaluations`` the work and evaluation budgets."""
    from mission.budgets import planner_budgets
    from planners.base import Budget

    route_b, path_b = planner_budgets(planners_cfg, realtime=True if args.realtime else None)
    base = path_b if kind == "path" else route_b
    return Budget(wall_s=args.time_budget or base.wall_s, work=args.work, evaluations=args.evaluations,
                  realtime=base.realtime)


def _route_problem_from(path: str):
    from pathlib import Path

    p = Path(path)
    if not p.exists():
        raise InputError(f"instance file not found: {p}")
    if p.suffix == ".toml":
        from mission.tomp import route_problem_from_scenario
        from models.scenario import load_scenario

        scen = load_scenario(p)
        return route_problem_from_scenario(scen), None, scen.config["planners"]
    from models.scenario import load_scenario
    from planners.route.instances import known_value, load_instance

    try:
        problem = load_instance(p)
    except (ValueError, OSError) as exc:
        raise InputError(f"{p}: {exc}") from None
    return problem, known_value(p), load_scenario(text="").config["planners"]


def cmd_route(args) -> int:
    planner = _make_planner("route", args.planner, "--planner")
    problem, known, planners_cfg = _route_problem_from(args.instance)
    res = planner.plan(problem, budget=_budget(args, planners_cfg, "route"), seed=args.seed)
    if res.status.value == "invalid_input":
        raise InputError(f"instance: {res.message}")
    out = {
        "status": res.status.value,
        "message": res.message,
        "planner": res.planner,
        "instance": problem.name,
        "score": res.score,
        "sequence": res.labelled_sequence(problem),
        "time": res.time_s,
        "time_budget": problem.time_budget_s,
        "feasible": res.feasible,
        "bound": res.bound,
        "gap": res.gap,
        "known_value": None if known is None else known.value,
        "known_kind": None if known is None else known.kind,
        "known_optimum": None if known is None else known.optimum,
        "optimal": res.optimal,
        "stopped_by": res.stopped_by,
        "work_done": res.work_done,
        "work_unit": res.work_unit,
        "budget": res.budget,
        "evaluations": res.evaluations,
        "cpu_s": res.cpu_s,
        "wall_s": res.wall_s,
    }
    if args.json:
        print_json(out)
    else:
        print(f"{problem.name}: {problem.n} nodes, budget {problem.time_budget_s:g}, planner {res.planner}")
        print(f"  status    {res.status.value} ({res.message})")
        print(f"  score     {res.score:g}" + (f"  (known value {known.value:g}, {known.kind})" if known else ""))
        if res.bound is not None:
            proof = "proven optimal" if res.optimal else "not proven optimal"
            print(f"  bound     {res.bound:g}  gap {100 * (res.gap or 0):.3f}% ({proof})")
        print(f"  time      {res.time_s:.3f} / {problem.time_budget_s:g}")
        print(f"  sequence  {'-'.join(map(str, out['sequence']))}")
        print(f"  stopped   {res.stopped_by} after {res.work_done} {res.work_unit} ({res.budget.get('mode')} mode)")
        print(f"  cpu       {res.cpu_s:.3f} s")
    return EXIT_OK if res.success else EXIT_FAILED


def cmd_run(args) -> int:
    from mission.run import run_command

    return run_command(args)


def cmd_compare(args) -> int:
    from comparisons.cli import compare_command

    return compare_command(args)


def cmd_export(args) -> int:
    from mission.exporters import export_command

    return export_command(args)


# --------------------------------------------------------------------------- parser


def _budget_arguments(p, kind: str) -> None:
    p.add_argument("--time-budget", type=_positive, metavar="S",
                   help=f"wall-clock cap of the planner, s (default: planners.{kind}_cap_s); with --realtime the "
                        f"deadline (default: planners.{kind}_budget_s)")
    p.add_argument("--work", type=_count, metavar="N",
                   help="work budget in the planner's own unit (iterations, IPOPT iterations, lattice nodes, "
                        "MIP nodes; default: the planner's parameter)")
    p.add_argument("--evaluations", type=_count, metavar="N",
                   help="stop after N shared evaluations (paths or routes judged), for equal-evaluation comparisons")
    p.add_argument("--realtime", action="store_true",
                   help="real-time mode: the deadline rules (default: deterministic work budget under the cap)")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="synchron",
        description="Plan and run AUV missions: TOM-P routes, LOP-P paths in currents, and their synchronisation.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("run", help="run a mission in the simulated ocean (default: the embedded scenario)")
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: the embedded default scenario)")
    p.add_argument("--route", help="route planner spec (TOM-P), e.g. aco or milp")
    p.add_argument("--path", help="path planner spec (LOP-P), e.g. firefly or firefly>casadi")
    p.add_argument("--seed", type=_seed, help="the scenario's seed (world, planners): same seed, same record")
    p.add_argument("--realtime", action="store_true",
                   help="real-time mode: the planners' deadlines (planners.route_budget_s / path_budget_s) rule; "
                        "default: deterministic work budgets under a wall-clock cap")
    p.add_argument("--out", default="synchron-out", help="output folder (record JSON and PNG plots)")
    p.add_argument("--json", action="store_true", help="print the whole record as one JSON object")
    p.add_argument("--export", metavar="FORMAT", action="append", default=[],
                   help="also export the plan: moos, qgc, geojson or kml (repeatable)")
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    p.add_argument("--animate", action="store_true",
                   help="also write the mission as an animation: mission.mp4 where ffmpeg exists, else mission.gif")
    p.add_argument("--quiet", action="store_true", help="no progress display and no legend under Table 2")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("route", help="plan a route on a scenario's network or a benchmark instance")
    p.add_argument("instance", help="scenario .toml, classic orienteering .txt or OPLib .oplib file")
    p.add_argument("--planner", default="aco", help="route planner spec NAME[:key=value,...] or a chain A>B "
                                                    "(default aco; see synchron planners)")
    _budget_arguments(p, "route")
    p.add_argument("--seed", type=_seed, default=0, help="planner seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=cmd_route)

    p = sub.add_parser("path", help="plan the scenario's [leg]")
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: the embedded default scenario)")
    p.add_argument("--planner", help="path planner spec (default: the scenario's planners.path)")
    _budget_arguments(p, "path")
    p.add_argument("--seed", type=_seed, help="the scenario's seed (default: its seed key)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", metavar="DIR",
                   help="also write the path as leg.csv and leg.geojson (local x/y/depth and lat/lon) and a "
                        "picture leg.png of it over the current, obstacles and coast into DIR")
    p.set_defaults(func=cmd_path)

    p = sub.add_parser("planners", help="list the registered planners, their parameters and defaults")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_planners)

    p = sub.add_parser("compare", help="run a comparison suite and write a report folder")
    from comparisons.cli import add_arguments

    add_arguments(p)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("export", help="export a mission record for a vehicle")
    p.add_argument("record", help="record JSON written by synchron run")
    p.add_argument("--format", required=True, help="moos, qgc, geojson or kml")
    p.add_argument("--out", help="output file (default: mission.<ext> next to the record, as run --export)")
    p.add_argument("--waypoints-only", action="store_true",
                   help="carry only the visited waypoints (straight lines between them), not the flown path")
    p.add_argument("--tolerance", type=float, metavar="M",
                   help="thinning tolerance of the flown path, m (default 5; 0 keeps every sample)")
    p.add_argument("--scenario", metavar="FILE",
                   help="the mission's scenario, for the path verdict on the thinned path (default: the one the "
                        "record names)")
    p.set_defaults(func=cmd_export)

    from mission import field_command  # synchron field: the current, water and sea floor at one point
    field_command.add_arguments(sub.add_parser("field", help="print what the scenario's world is at one point"))
    return ap


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    import os
    import sys

    from models._memory import keep_memory_from_env  # ctypes and os only: the answer stays fast
    from models._threads import threads_from_env  # os and threading only

    try:
        threads_from_env(os.environ.get("SYNCHRON_THREADS"))
        keep_memory_from_env(os.environ.get("SYNCHRON_KEEP_MEMORY"))
    except ValueError as exc:
        print(f"synchron: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return guarded(args.func, args)


def entry() -> None:  # pragma: no cover - console script
    try:
        code = main()
    except KeyboardInterrupt:  # while starting, or while reporting the first interrupt
        code = EXIT_INTERRUPTED
    exit_process(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
