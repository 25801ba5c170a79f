"""``synchron run``: one mission of a scenario, printed, recorded and plotted.

    synchron run [SCENARIO] [--route SPEC] [--path SPEC] [--seed N] [--realtime] [--out DIR] [--json]
                 [--export FORMAT ...] [--no-plots] [--animate] [--quiet]
"""
from __future__ import annotations

import sys

from mission.console import seed

__all__ = ["add_arguments", "add_mission_arguments", "prepare_run", "print_outcome", "run_command", "output_names",
           "PLOTS"]

#: the plots ``run`` writes into its output folder (unless --no-plots)
PLOTS = ("mission.png", "time_management.png", "leg_adaptation.png")
#: written too where the mission searched a departure window ([mission] depart, issue 28)
DEPARTURE_PLOT = "departure.png"


def add_mission_arguments(p, out_default: str = "synchron-out") -> None:
    """The arguments every mission command shares (``run``, ``moos``): the
    scenario, the planners, the seed, the planners' mode and the output."""
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: the embedded default scenario)")
    p.add_argument("--route", help="route planner spec (TOM-P), e.g. aco or milp")
    p.add_argument("--path", help="path planner spec (LOP-P), e.g. firefly or firefly>casadi")
    p.add_argument("--seed", type=seed, help="the scenario's seed (world, planners): same seed, same record")
    p.add_argument("--realtime", action="store_true",
                   help="real-time mode: the planners' deadlines (planners.route_budget_s / path_budget_s) rule; "
                        "default: deterministic work budgets under a wall-clock cap")
    p.add_argument("--out", default=out_default, help=f"output folder (record JSON and PNG plots; default {out_default})")
    p.add_argument("--json", action="store_true", help="print the whole record as one JSON object")
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress display and no legend under Table 2")


def add_arguments(p) -> None:
    """The ``run`` subcommand's arguments (and its handler)."""
    add_mission_arguments(p)
    p.add_argument("--export", metavar="FORMAT", action="append", default=[],
                   help="also export the plan: moos, qgc, geojson or kml (repeatable)")
    p.add_argument("--animate", action="store_true",
                   help="also write the mission as an animation: mission.mp4 where ffmpeg exists, else mission.gif")
    p.set_defaults(func=run_command)


def output_names(args) -> list[tuple[str, str]]:
    """(name, option) of every file ``run`` with ``args`` writes in its
    ``--out`` folder (checked before any planning); ``option`` is the one that
    asked for the file."""
    names = [(n, "--out") for n in ("record.json",) + (() if args.no_plots else PLOTS + (DEPARTURE_PLOT,))]
    if getattr(args, "animate", False):
        from mission.animation import animation_path

        names.append((animation_path("mission").name, "--animate"))
    if args.export:
        from mission.exporters import output_paths

        names += [(p.name, "--export") for fmt in args.export for p in output_paths(fmt, f"mission.{fmt}")]
    return names


def prepare_run(args, names):
    """What a mission command checks before any planning (bad input: an
    :class:`InputError`, exit 2): the output folder and the files ``names``
    ((name, option) in it, :func:`output_names`), the scenario (its seed and
    planners' mode from ``args``), the planner specs, then (a cold cache) the first run's compile
    notice and its compile workers (:mod:`mission.kernel_workers`), then the world's waypoints,
    obstacles and survey areas, whose building compiles the coast's kernels beside them. Returns
    (out folder, scenario, route spec, path spec)."""
    from mission.compile_notice import first_run_notice, start_watching
    from mission.console import InputError
    from mission.io import check_output_dir, check_output_file
    from mission.kernel_workers import start as start_compile_workers
    from mission.problems import check_planner_specs
    from models.scenario import load_scenario
    from planners.registry import SpecError, make

    start_watching()
    out = check_output_dir(args.out, "--out")  # before any planning
    for name, option in names:
        check_output_file(out / name, option)
    scen = load_scenario(args.scenario) if args.scenario else load_scenario()
    check_planner_specs(scen)
    if args.seed is not None:
        scen = scen.with_seed(args.seed)
    if getattr(args, "realtime", False):
        scen.config["planners"]["budget"] = "wall"
    route = scen.config["planners"]["route"] if args.route is None else args.route
    path = scen.config["planners"]["path"] if args.path is None else args.path
    for kind, spec, key in (("route", route, "--route" if args.route is not None else "planners.route"),
                            ("path", path, "--path" if args.path is not None else "planners.path")):
        try:
            make(kind, spec)  # fail fast on a bad spec (exit 2), naming where it came from
        except SpecError as exc:
            raise InputError(f"{key}: {exc}") from None
    # a cold cache: say so at once, and compile in worker processes while the world is built and the mission plans
    first_run_notice(("path", "route"))
    start_compile_workers()
    # building the world validates the scenario (waypoints, obstacles, survey areas' files) before any planning
    scen.network()
    scen.obstacles()
    scen.survey_areas()
    return out, scen, route, path


def run_command(args) -> int:
    """``synchron run``: fly the scenario's mission; 0 when it arrived, 1 when it failed or aborted."""
    from mission.console import InputError

    if args.export:
        from mission.exporters import (
            FORMATS,  # numpy and the exporters only when asked for
        )
    for fmt in args.export:
        if fmt not in FORMATS:
            raise InputError(f"--export: unknown format '{fmt}'; known: {', '.join(FORMATS)}")
    out, scen, route, path = prepare_run(args, output_names(args))

    from mission.departure import write_departure_figure
    from mission.io import atomic_write_json
    from mission.report import plot_leg_adaptation, plot_mission, plot_time_management
    from mission.synchron import run_mission

    rec = run_mission(scen, route, path, progress=not (args.quiet or args.json))
    d = rec.to_dict()
    files = {"record": atomic_write_json(out / "record.json", d)}
    if not args.no_plots:
        mission_png, time_png, adaptation_png = (out / name for name in PLOTS)
        files["mission_png"] = plot_mission(d, scen, mission_png)
        files["time_png"] = plot_time_management(d, time_png)
        adapted = plot_leg_adaptation(d, rec.adaptation, scen, adaptation_png)
        if adapted:
            files["adaptation_png"] = adapted
        if d.get("departure"):
            files["departure_png"] = write_departure_figure(d["departure"], out / DEPARTURE_PLOT)
    if getattr(args, "animate", False):
        from mission.animation import write_animation

        files["animation"] = write_animation(d, scen, out / "mission")
    if args.export:
        from mission.exporters import export_record

        for fmt in args.export:
            files[f"export_{fmt}"] = export_record(d, fmt, out / f"mission.{fmt}", scenario=scen)
    return print_outcome(args, d, files, rec.success)


def print_outcome(args, record: dict, files: dict, success: bool, lines=()) -> int:
    """What a mission command prints at its end: the whole record (``--json``),
    or Table 2 (its legend unless ``--quiet``), ``lines`` and the files
    written; the exit code (0 ``success``, else 1)."""
    from mission.console import EXIT_FAILED, EXIT_OK, print_json
    from mission.report import table2, table2_legend

    if args.json:
        print_json(record)
    else:
        print(table2(record))
        if not args.quiet:
            print()
            print(table2_legend(record))
        for line in lines:
            print(line)
        print("wrote " + ", ".join(str(p) for p in files.values()))
    sys.stdout.flush()
    return EXIT_OK if success else EXIT_FAILED
