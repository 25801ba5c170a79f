"""``python -m mission.moos RECORD.json``: fly a record's export in MOOS-IvP and check it.

Exports the record as a ``moos-mission`` (``mission.moos`` + ``mission.bhv``)
into ``--out`` (default: ``moos/`` beside the record), flies it headless under
pAntler with the real pHelmIvP, pMarinePIDV22 and uSimMarineV22 at
``--warp`` (MOOSTimeWarp), reads pLogger's alog, prints the check
(:mod:`mission.moos.check`) and writes ``flight.png`` (the flown track against
the plan, depth against the planned profile) and ``check.json`` there.
``--alog FILE`` checks and draws a flight already flown instead.

Exit codes: 0 every goal kept, 1 a goal missed (listed), 2 bad input or no
MOOS-IvP binaries (one line saying why).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mission.moos", description=__doc__.splitlines()[0])
    ap.add_argument("record", help="mission record JSON written by synchron run")
    ap.add_argument("--out", help="folder for the mission, its log and the picture (default: moos/ beside the record)")
    ap.add_argument("--warp", type=float, default=20.0, help="MOOSTimeWarp (default 20)")
    ap.add_argument("--cap", type=float, default=None,
                    help="wall-clock cap on the flight, s (default: 3 x the record's mission time / warp + 120)")
    ap.add_argument("--scenario", help="the record's scenario file, for the path verdict (default: the record's)")
    ap.add_argument("--alog", help="check and draw this flight's pLogger log instead of flying")
    return ap


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from mission.exporters import ExportError, ExportOptions, export_files
    from mission.moos.binaries import MoosUnavailable, find_binaries
    from mission.moos.flight import FlightError, fly, free_port

    rec_path = Path(args.record)
    try:
        record = json.loads(rec_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        print(f"{rec_path}: not a readable mission record: {exc}", file=sys.stderr)
        return 2
    if not 0 < args.warp <= 400:
        print(f"--warp: must be in (0, 400], got {args.warp:g}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else rec_path.parent / "moos"
    out.mkdir(parents=True, exist_ok=True)
    if args.alog:
        return _report(record, Path(args.alog), out, None, args.warp)
    try:
        bins = find_binaries()
        scenario = "from-record"
        if args.scenario:
            from models.scenario import load_scenario

            scenario = load_scenario(args.scenario)
        options = ExportOptions(moos_time_warp=args.warp, moos_port=free_port())
        paths, route = export_files(record, "moos-mission", out / "mission.moos", scenario=scenario, options=options)
    except (MoosUnavailable, ExportError, FlightError, ValueError) as exc:
        print(f"{exc}", file=sys.stderr)
        return 2
    print(f"wrote {', '.join(str(p) for p in paths)}; route: {route.describe()}")
    mission_s = sum(float(leg.get("t_path_s") or 0.0) for leg in record.get("legs") or [])
    cap = args.cap if args.cap else 3.0 * max(mission_s, 600.0) / args.warp + 120.0
    try:
        flight = fly(paths[0], bins, cap_s=cap)
    except FlightError as exc:
        print(f"{exc}", file=sys.stderr)
        return 1
    return _report(record, flight.alog, out, flight.wall_s, args.warp)


def _report(record: dict, alog_path: Path, out: Path, wall_s, warp: float) -> int:
    """Check and draw the flight in ``alog_path``; print the summary; 0 / 1 as the goals are kept or not."""
    from mission.io import atomic_write_json
    from mission.moos.alog import read_alog
    from mission.moos.check import check_flight
    from mission.moos.figure import plot_flight

    alog = read_alog(alog_path)
    try:
        chk = check_flight(record, alog)
    except ValueError as exc:
        print(f"{alog_path}: {exc}", file=sys.stderr)
        return 2
    png = plot_flight(record, alog, out / "flight.png", chk)
    atomic_write_json(out / "check.json", {**chk.as_dict(), "wall_s": wall_s, "warp": warp})
    how = f"flown at MOOSTimeWarp {warp:g} in {wall_s:.0f} s wall" if wall_s is not None else f"{alog_path}"
    print(f"{how}: {chk.summary()}")
    print(f"wrote {png}, {out / 'check.json'}")
    missed = chk.failures()
    for line in missed:
        print(f"missed: {line}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
