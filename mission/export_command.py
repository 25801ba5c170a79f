"""``synchron export RECORD --format FORMAT``: a mission record exported for a vehicle.

    synchron export RECORD --format FORMAT [--out FILE] [--waypoints-only] [--tolerance M] [--scenario FILE]

The formats and what they carry: :mod:`mission.exporters`. The arguments are
defined here, apart from the exporters, so that ``synchron export --help``
imports none of them.
"""
from __future__ import annotations

import json
from pathlib import Path

from models.errors import InputError, shown

__all__ = ["add_arguments", "export_command"]


def add_arguments(p) -> None:
    """The ``export`` subcommand's arguments (and its handler)."""
    p.add_argument("record", help="record JSON written by synchron run")
    p.add_argument("--format", required=True, help="moos, moos-mission, qgc, geojson or kml")
    p.add_argument("--out", help="output file (default: mission.<ext> next to the record, as run --export)")
    p.add_argument("--waypoints-only", action="store_true",
                   help="carry only the visited waypoints (straight lines between them), not the flown path")
    p.add_argument("--tolerance", type=float, metavar="M",
                   help="thinning tolerance of the flown path, m (default 2; 0 keeps every sample)")
    p.add_argument("--scenario", metavar="FILE",
                   help="the mission's scenario, for the path verdict on the thinned path (default: the one the "
                        "record names)")
    p.set_defaults(func=export_command)


def export_command(args) -> int:
    """``synchron export RECORD --format FORMAT [--out FILE] [--waypoints-only]
    [--tolerance M] [--scenario FILE]``.

    ``args``: ``record`` (path to a record JSON), ``format``, and optionally
    ``out``, ``waypoints_only``, ``tolerance`` (m), ``scenario`` (a scenario
    file overriding the record's). Prints the files written and what the
    route carries; returns 0. Bad input raises :class:`models.errors.InputError`.
    """
    from mission.exporters import (
        FORMATS,
        FROM_RECORD,
        ExportError,
        ExportOptions,
        default_path,
        export_files,
        output_paths,
    )
    from mission.io import check_output_file

    fmt = str(getattr(args, "format", "") or "").strip().lower()
    if fmt not in FORMATS:
        raise InputError(f"--format: unknown export format '{getattr(args, 'format', '')}'; "
                         f"known: {', '.join(FORMATS)}")
    tol = getattr(args, "tolerance", None)
    if tol is not None and not (isinstance(tol, (int, float)) and tol >= 0 and tol == tol and tol != float("inf")):
        raise InputError(f"--tolerance: must be a non-negative finite number of metres, got {tol!r}")
    rec_path = Path(args.record)
    if not rec_path.is_file():
        raise InputError(f"record file not found: {rec_path}")
    given = getattr(args, "out", None)
    out = default_path(rec_path, fmt) if given is None else check_output_file(given, "--out")
    for path in output_paths(fmt, out):  # before any work
        check_output_file(path, "--out")
    from models.limits import MemoryLimitError, check_memory

    try:  # Python's objects take about ten times the JSON text
        check_memory("", f"reading the record ({rec_path.stat().st_size} bytes)", 10.0 * rec_path.stat().st_size)
        record = json.loads(rec_path.read_text(encoding="utf-8"))
    except MemoryLimitError as exc:
        raise InputError(f"{rec_path}: {exc}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise InputError(f"{rec_path}: not a JSON mission record: {shown(str(exc) or type(exc).__name__)}") from None
    scenario = FROM_RECORD
    if getattr(args, "scenario", None):
        from models.scenario import load_scenario

        scenario = load_scenario(args.scenario)
        seed = record.get("seed") if isinstance(record, dict) else None
        if isinstance(seed, int) and not isinstance(seed, bool):
            scenario = scenario.with_seed(seed)
    options = ExportOptions(waypoints_only=bool(getattr(args, "waypoints_only", False)),
                            **({} if tol is None else {"tolerance_m": float(tol)}))
    try:
        paths, route = export_files(record, fmt, out, scenario=scenario, options=options)
    except ExportError as exc:
        raise InputError(f"{rec_path}: {exc}") from None
    for p in paths:
        print(f"wrote {p}")
    print(f"route: {route.describe()}")
    return 0
