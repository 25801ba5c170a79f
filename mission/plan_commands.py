"""``synchron route``, ``synchron path`` and ``synchron planners``: one planner on one problem, and the planners' list.

    synchron route INSTANCE [--planner SPEC] [--time-budget S] [--work N] [--evaluations N] [--realtime]
                            [--seed N] [--json]
    synchron path [SCENARIO] [--planner SPEC] [--time-budget S] [--work N] [--evaluations N] [--realtime]
                             [--seed N] [--json] [--out DIR]
    synchron planners [--json]

``route`` plans a scenario's first route (a ``.toml`` file) or a benchmark
instance (classic ``.txt``, OPLib ``.oplib``); ``path`` plans the scenario's
``[leg]``. Each prints the result (or one JSON object with ``--json``) and
returns 0 for a valid plan, 1 otherwise; bad input raises
:class:`models.errors.InputError` (the command line's exit 2).
"""
from __future__ import annotations

from mission.compile_notice import first_run_notice, start_watching
from mission.console import (
    EXIT_FAILED,
    EXIT_OK,
    InputError,
    count,
    positive_seconds,
    print_json,
    seed,
)

__all__ = ["add_route_arguments", "add_path_arguments", "add_planners_arguments", "route_command", "path_command",
           "planners_command"]


# --------------------------------------------------------------------------- arguments


def _budget_arguments(p, kind: str) -> None:
    p.add_argument("--time-budget", type=positive_seconds, metavar="S",
                   help=f"wall-clock cap of the planner, s (default: planners.{kind}_cap_s); with --realtime the "
                        f"deadline (default: planners.{kind}_budget_s)")
    p.add_argument("--work", type=count, metavar="N",
                   help="work budget in the planner's own unit (iterations, IPOPT iterations, lattice nodes, "
                        "MIP nodes; default: the planner's parameter)")
    p.add_argument("--evaluations", type=count, metavar="N",
                   help="stop after N shared evaluations (paths or routes judged), for equal-evaluation comparisons")
    p.add_argument("--realtime", action="store_true",
                   help="real-time mode: the deadline rules (default: deterministic work budget under the cap)")


def add_route_arguments(p) -> None:
    """The ``route`` subcommand's arguments (and its handler)."""
    p.add_argument("instance", help="scenario .toml, classic orienteering .txt or OPLib .oplib file")
    p.add_argument("--planner", default="aco", help="route planner spec NAME[:key=value,...] or a chain A>B "
                                                    "(default aco; see synchron planners)")
    _budget_arguments(p, "route")
    p.add_argument("--seed", type=seed, default=0, help="planner seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=route_command)


def add_path_arguments(p) -> None:
    """The ``path`` subcommand's arguments (and its handler)."""
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: the embedded default scenario)")
    p.add_argument("--planner", help="path planner spec (default: the scenario's planners.path)")
    _budget_arguments(p, "path")
    p.add_argument("--seed", type=seed, help="the scenario's seed (default: its seed key)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", metavar="DIR",
                   help="also write the path as leg.csv and leg.geojson (local x/y/depth and lat/lon) and a "
                        "picture leg.png of it over the current, obstacles and coast into DIR; where the speed "
                        "is a decision or the objective weighs energy, pareto.png (energy against time across "
                        "speeds); with leg.depart, departure.png (the objective against the departure time)")
    p.set_defaults(func=path_command)


def add_planners_arguments(p) -> None:
    """The ``planners`` subcommand's arguments (and its handler)."""
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=planners_command)


# --------------------------------------------------------------------------- shared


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
    from planners.base import Termination

    route_b, path_b = planner_budgets(planners_cfg, realtime=True if args.realtime else None)
    base = path_b if kind == "path" else route_b
    return Termination(args.time_budget or base.wall_s, work=args.work, evaluations=args.evaluations,
                       realtime=base.realtime)


# --------------------------------------------------------------------------- planners


def planners_command(args) -> int:
    """``synchron planners``: every registered planner, its parameters and defaults."""
    from planners.registry import describe
    from planners.status_table import status_text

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
    print()
    print(status_text())
    return EXIT_OK


# --------------------------------------------------------------------------- path


def path_command(args) -> int:
    """``synchron path``: plan the scenario's ``[leg]``."""
    from mission.io import check_output_dir
    from mission.leg_output import (
        DEPARTURE_FILE,
        LEG_FILES,
        PARETO_FILE,
        leg_samples,
        write_leg_outputs,
    )
    from mission.problems import check_planner_specs, leg_problem
    from models.scenario import load_scenario

    start_watching()
    if args.out is not None:
        check_output_dir(args.out, "--out", LEG_FILES + (PARETO_FILE, DEPARTURE_FILE))  # before any planning
    scen = load_scenario(args.scenario)
    check_planner_specs(scen)
    if args.seed is not None:
        scen = scen.with_seed(args.seed)
    spec = scen.config["planners"]["path"] if args.planner is None else args.planner
    planner = _make_planner("path", spec, "--planner" if args.planner is not None else "planners.path")
    budget = _budget(args, scen.config["planners"], "path")
    problem = leg_problem(scen)
    first_run_notice(("path",))
    leg = scen.config["leg"]
    departure = None
    if leg["depart"] is not None:  # the best start time in the window (mission.departure)
        from mission.departure import best_leg_departure

        res, problem, departure = best_leg_departure(planner, problem, budget, scen.seed, leg["depart"],
                                                     leg["depart_step_s"])
    else:
        res = planner.plan(problem, budget, seed=scen.seed)
    if res.status.value == "invalid_input":
        raise InputError(f"leg: {res.message}")
    files = write_leg_outputs(args.out, problem, res, scen.frame(), departure=departure) \
        if args.out is not None else {}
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
        **_energy_output(problem, res, departure),
    }
    if args.json:
        print_json(out)
    else:
        _print_path(problem, res, files, departure)
    return EXIT_OK if res.valid else EXIT_FAILED


def _energy_output(problem, res, departure) -> dict:
    """The JSON's energy keys (issue 28): the path's energy (Wh), the objective,
    its speeds (mean, min, max m/s) where the planner chose them, the start
    time and the departure search; {} for a time-only leg at a fixed speed."""
    import numpy as np

    obj = problem.objective
    out = {}
    if res.energy_wh is not None:
        out["energy_wh"] = res.energy_wh
    if obj is not None and not obj.is_time:
        out["objective"] = obj.describe()
    if res.speeds is not None and len(res.speeds):
        w = np.linalg.norm(np.diff(res.samples, axis=0), axis=1)
        out["speed_m_s"] = {"mean": float(np.average(res.speeds, weights=w) if w.sum() > 0 else res.speeds.mean()),
                            "min": float(res.speeds.min()), "max": float(res.speeds.max())}
    if departure is not None:
        out["start_time_s"] = problem.start_time_s
        out["departure"] = departure
    return out


def _print_path(problem, res, files: dict, departure=None) -> None:
    fmt = lambda v: "(" + ", ".join(f"{c:g}" for c in v) + ")"  # noqa: E731
    print(f"leg {fmt(problem.start)} -> {fmt(problem.goal)} m with {res.planner}")
    print(f"  status       {res.status.value} ({res.message})")
    if departure is not None:
        print(f"  departure    {problem.start_time_s:.1f} s, the best of {len(departure['times_s'])} in "
              f"[{departure['window_s'][0]:g}, {departure['window_s'][1]:g}] s (step {departure['step_s']:g} s)")
    print(f"  travel time  {res.travel_time_s:.3f} s")
    if res.energy_wh is not None and (res.speeds is not None or not (problem.objective is None
                                                                      or problem.objective.is_time)):
        from planners.path.verdict import DEFAULT_PENALTY_S_PER_M

        print(f"  energy       {res.energy_wh:.3f} Wh (objective {problem.objective.describe()}: "
              f"{res.cost - DEFAULT_PENALTY_S_PER_M * res.violation:.3f} s)")
    if res.speeds is not None and len(res.speeds):
        print(f"  speed        {res.speeds.min():.3f}-{res.speeds.max():.3f} m/s through the water")
    print(f"  length       {res.length_m:.1f} m")
    print(f"  violation    {res.violation:.6g}")
    print(f"  stopped by   {res.stopped_by} after {res.work_done} {res.work_unit} ({res.budget.get('mode')} mode)")
    print(f"  cpu          {res.cpu_s:.3f} s")
    if files:
        print("wrote " + ", ".join(str(f) for f in files.values()))


# --------------------------------------------------------------------------- route


def _route_problem_from(path: str):
    """(problem, known value or None, the scenario's [planners] table) of a route instance file."""
    from pathlib import Path

    from models.scenario import load_scenario

    p = Path(path)
    if not p.exists():
        raise InputError(f"instance file not found: {p}")
    if p.suffix == ".toml":
        from mission.problems import route_problem_from_scenario

        scen = load_scenario(p)
        return route_problem_from_scenario(scen), None, scen.config["planners"]
    from planners.route.instances import known_value, load_instance

    try:
        problem = load_instance(p)
    except (ValueError, OSError) as exc:
        raise InputError(f"{p}: {exc}") from None
    return problem, known_value(p), load_scenario(text="").config["planners"]


def route_command(args) -> int:
    """``synchron route``: plan a route on a scenario's network or a benchmark instance."""
    start_watching()
    planner = _make_planner("route", args.planner, "--planner")
    problem, known, planners_cfg = _route_problem_from(args.instance)
    first_run_notice(("route",))
    res = planner.plan(problem, _budget(args, planners_cfg, "route"), seed=args.seed)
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
        _print_route(problem, res, known, out["sequence"])
    return EXIT_OK if res.success else EXIT_FAILED


def _print_route(problem, res, known, sequence) -> None:
    print(f"{problem.name}: {problem.n} nodes, budget {problem.time_budget_s:g}, planner {res.planner}")
    print(f"  status    {res.status.value} ({res.message})")
    print(f"  score     {res.score:g}" + (f"  (known value {known.value:g}, {known.kind})" if known else ""))
    if res.bound is not None:
        proof = "proven optimal" if res.optimal else "not proven optimal"
        print(f"  bound     {res.bound:g}  gap {100 * (res.gap or 0):.3f}% ({proof})")
    print(f"  time      {res.time_s:.3f} / {problem.time_budget_s:g}")
    print(f"  sequence  {'-'.join(map(str, sequence))}")
    print(f"  stopped   {res.stopped_by} after {res.work_done} {res.work_unit} ({res.budget.get('mode')} mode)")
    print(f"  cpu       {res.cpu_s:.3f} s")
