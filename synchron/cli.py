"""The ``synchron`` command line: the top floor, gathering every subcommand.

    synchron run [SCENARIO] [--route SPEC] [--path SPEC] [--seed N] [--out DIR] [--json]
    synchron route INSTANCE [--planner SPEC] [--time-budget S] [--seed N] [--json]
    synchron path SCENARIO [--planner SPEC] [--time-budget S] [--seed N] [--json] [--out DIR]
    synchron planners [--json]
    synchron compare SUITE [--planners A,B,...] [--runs N] [--seed N] [--executor local|dask://HOST:PORT] [--out DIR]
    synchron export RECORD --format FORMAT [--out FILE] [--waypoints-only] [--tolerance M] [--scenario FILE]
    synchron field SCENARIO --at X,Y,Z[,T] [--lat LAT --lon LON] [--json]
    synchron moos [SCENARIO] [--warp W] [--port P] [--attach [--host H]] [--out DIR] [--json]

Each subcommand lives with what it runs (:mod:`mission.run`,
:mod:`mission.plan_commands`, :mod:`comparisons.cli`,
:mod:`mission.export_command`, :mod:`mission.field_command`, :mod:`mission.moos.command`): its module's
``add_arguments`` defines the options and the handler; nothing below imports
this module. Building the parser imports no numerical library, so ``--help``
and bad options answer at once.

Exit codes: 0 success, 1 planned but the mission failed or aborted (or no
valid plan was found), 2 bad input or an output that cannot be written (one
line naming the problem, the option or the file, no traceback; an output
path is checked before any work, and a standard output that fails, such as
``/dev/full``, is exit 2 too), 3 an internal error (set SYNCHRON_DEBUG=1 for
the traceback), 130 interrupted.
"""
from __future__ import annotations

import argparse
import os
import sys

from mission.console import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    OneLineParser,
    StdoutError,
    checked_stdout,
    exit_process,
    guarded,
)

__all__ = ["build_parser", "main", "entry", "PLANNING_COMMANDS"]

#: the subcommands that plan in their own process: the garbage collector, paused while the process starts,
#: resumes at their first plan (:mod:`models._startup`); every other command resumes it before its work
PLANNING_COMMANDS = ("run", "route", "path")


def _add_compare(p) -> None:
    from comparisons.cli import add_arguments, compare_command

    add_arguments(p)
    p.set_defaults(func=compare_command)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand, each with its handler as ``func``."""
    from mission import export_command, field_command, plan_commands, run
    from mission.moos import command as moos_command

    ap = OneLineParser(
        prog="synchron",
        description="Plan and run AUV missions: TOM-P routes, LOP-P paths in currents, and their synchronisation.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    commands = (
        ("run", "run a mission in the simulated ocean (default: the embedded scenario)", run.add_arguments),
        ("route", "plan a route on a scenario's network or a benchmark instance", plan_commands.add_route_arguments),
        ("path", "plan the scenario's [leg]", plan_commands.add_path_arguments),
        ("planners", "list the registered planners, their parameters and defaults",
         plan_commands.add_planners_arguments),
        ("compare", "run a comparison suite and write a report folder", _add_compare),
        ("export", "export a mission record for a vehicle", export_command.add_arguments),
        ("field", "print what the scenario's world is at one point", field_command.add_arguments),
        ("moos", "run a mission on-line in MOOS-IvP: the real helm flies synchron's paths", moos_command.add_arguments),
    )
    for name, summary, add_arguments in commands:
        add_arguments(sub.add_parser(name, help=summary))
    return ap


def main(argv=None) -> int:
    """Parse ``argv`` (default: the process's) and run the subcommand; returns the exit code."""
    parser = build_parser()
    try:
        with checked_stdout():
            args = parser.parse_args(argv)  # --help: SystemExit(0)
            if not getattr(args, "func", None):
                parser.print_help()
                return EXIT_BAD_INPUT
            sys.stdout.flush()
    except StdoutError as exc:
        print(f"synchron: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from mission.compile_notice import notice_setting_from_env  # os and sys only
    from mission.kernel_workers import workers_from_env  # os, sys and subprocess only
    from models._memory import (
        keep_memory_from_env,  # ctypes and os only: the answer stays fast
    )
    from models._threads import threads_from_env  # os and threading only
    from models.limits import memory_limit_from_env  # os only

    try:
        threads_from_env(os.environ.get("SYNCHRON_THREADS"))
        keep_memory_from_env(os.environ.get("SYNCHRON_KEEP_MEMORY"))
        memory_limit_from_env(os.environ.get("SYNCHRON_MEMORY_LIMIT_GB"))
        notice_setting_from_env(os.environ.get("SYNCHRON_COMPILE_NOTICE"))
        workers_from_env(os.environ.get("SYNCHRON_COMPILE_WORKERS"))
    except ValueError as exc:
        print(f"synchron: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.command not in PLANNING_COMMANDS:
        from models._startup import resume_collection

        resume_collection()
    return guarded(args.func, args)


def entry() -> None:  # pragma: no cover - console script
    """The console script ``synchron`` (and ``python -m synchron``): no garbage collection while the process
    starts, no interpreter tear-down at its end (:mod:`models._startup`)."""
    from models._startup import pause_collection

    pause_collection()
    try:
        code = main()
    except KeyboardInterrupt:  # while starting, or while reporting the first interrupt
        code = EXIT_INTERRUPTED
    exit_process(code)
