"""``synchron moos``: run a mission on-line against a MOOS-IvP community: the real helm flies synchron's paths.

    synchron moos [SCENARIO] [--warp W] [--port P] [--attach [--host H]] [--route SPEC] [--path SPEC]
                  [--seed N] [--realtime] [--out DIR] [--json] [--no-plots] [--quiet] [--no-drift]
    synchron moos [SCENARIO] --write-config DIR [--port P] [--warp W]

The bridge is a MOOS application written in Python (:mod:`mission.moos.client`):
it connects to the community's MOOSDB as ``synchron_bridge``, reads the
vehicle's navigation, deploys the helm and runs the mission loop of ``synchron
run`` in :class:`mission.moos.bridge.MoosWorld`, handing every path to pHelmIvP
and posting the true current as uSimMarineV22's drift. By default it starts
the community itself under pAntler from a generated mission (``DIR/moos/bridge.moos``
and ``bridge.bhv``: MOOSDB, pLogger, uSimMarineV22 at the start waypoint,
pMarinePIDV22, pHelmIvP) on a free port (or ``--port``) and ends it
afterwards; with ``--attach`` it joins a running community at
``--host``/``--port`` whose pHelmIvP runs the bridge's behaviour file
(``--write-config DIR`` writes both files without flying).

Writes ``DIR/record.json`` (the record of ``synchron run`` and its ``moos``
part: the navigation track, every hand-over to the helm with the mission
decision it carried, and the route and path re-plans the helm took, counted
in pLogger's log when the bridge launched the community, else in the helm's
replies to the bridge) and ``DIR/moos_track.png``. Exit codes as ``synchron
run``: 0 arrived without a collision in the truth, 1 not (or the community
stopped answering), 2 bad input (no MOOS-IvP binaries, a port in use, no
MOOSDB at the address, an unusable ``--out``, a vehicle far from the start
waypoint), each before any planning.
"""
from __future__ import annotations

import argparse
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from mission.console import EXIT_FAILED, EXIT_OK, InputError

__all__ = ["add_arguments", "moos_command", "output_names", "START_TOLERANCE_M", "TRACK_PNG", "CONFIG_FILES"]

#: the vehicle must be within this (m) of the mission's start waypoint when the bridge deploys it
START_TOLERANCE_M = 50.0
#: wall-clock seconds to reach the MOOSDB: one pAntler is starting, one already running
LAUNCH_WAIT_S, ATTACH_WAIT_S = 30.0, 5.0
#: wall-clock seconds the community runs on after the mission (the last replies, pLogger's last lines)
SETTLE_WALL_S = 2.0
#: the picture of the flown track against the plan
TRACK_PNG = "moos_track.png"
#: the community's files (in ``DIR/moos`` when launched, in ``--write-config DIR``)
CONFIG_FILES = ("bridge.moos", "bridge.bhv")
#: the port an attached bridge looks for the MOOSDB on by default (MOOS's own default)
ATTACH_PORT = 9000


def _within(cast, low: float, high: float, what: str, low_open: bool = False):
    """An argparse type: ``cast`` of the text, in [low, high] (or (low, high])."""
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}]"

    def parse(text: str):
        try:
            v = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got '{text}'") from None
        if not ((low < v) if low_open else (low <= v)) or not v <= high:
            raise argparse.ArgumentTypeError(f"must be in {interval}, got '{text}'")
        return v

    return parse


#: the option types: MOOSTimeWarp in (0, 400] (as the export's), a TCP port
time_warp = _within(float, 0, 400, "a number", low_open=True)
tcp_port = _within(int, 1, 65535, "an integer")


def add_arguments(p) -> None:
    """The ``moos`` subcommand's arguments (and its handler)."""
    from mission.run import add_mission_arguments

    add_mission_arguments(p, "synchron-moos")
    p.add_argument("--attach", action="store_true",
                   help="join a running community at --host/--port (its pHelmIvP running the bridge's behaviour "
                        "file, see --write-config); default: start MOOSDB, pLogger, uSimMarineV22, pMarinePIDV22 "
                        "and pHelmIvP under pAntler from a generated mission (DIR/moos/) and end them afterwards")
    p.add_argument("--host", default="localhost", help="with --attach: the MOOSDB's host (default localhost)")
    p.add_argument("--port", type=tcp_port,
                   help=f"the MOOSDB's port (with --attach default {ATTACH_PORT}; launched: the first free of "
                        "9301-9340)")
    p.add_argument("--warp", type=time_warp, default=20.0,
                   help="MOOSTimeWarp of the launched community (default 20; attached: the community's own)")
    p.add_argument("--no-drift", action="store_true",
                   help="do not post the true current as the simulator's drift (DRIFT_X/DRIFT_Y)")
    p.add_argument("--write-config", metavar="DIR",
                   help="only write the bridge's mission (bridge.moos) and behaviour file (bridge.bhv) into DIR")
    p.set_defaults(func=moos_command)


def output_names(args) -> list[tuple[str, str]]:
    """(name, option) of every file ``moos`` with ``args`` writes in its
    output folder (checked before any planning)."""
    if args.write_config:
        return [(n, "--write-config") for n in CONFIG_FILES]
    names = [("record.json", "--out")] + ([] if args.no_plots else [(TRACK_PNG, "--out")])
    if not args.attach:
        from mission.moos.bridge_files import LOG_NAME

        names += [(f"moos/{n}", "--out") for n in CONFIG_FILES + ("pAntler.log", f"{LOG_NAME}/{LOG_NAME}.alog")]
    return names


def _files(scen, folder: Path, warp: float, port: int):
    """Write the bridge's ``bridge.moos`` and ``bridge.bhv`` into ``folder``; their paths."""
    from mission.exporters.common import ExportError, ExportOptions
    from mission.exporters.moos_frame import MoosLocal
    from mission.io import atomic_write_text
    from mission.moos import bridge_files

    m = bridge_files.bridge_mission(scen)
    net = scen.network()
    start, end = net.positions[net.start], net.positions[net.end]
    frame = MoosLocal(m.frame)
    sx, sy = (float(v) for v in frame.to_moos(start[0], start[1]))
    ex, ey = (float(v) for v in frame.to_moos(end[0], end[1]))
    pose = (sx, sy, float(start[2]), bridge_files.start_heading_deg((sx, sy), (ex, ey)))
    options = ExportOptions(moos_time_warp=warp, moos_port=port)
    try:
        moos = bridge_files.mission_text(m, pose, options)
    except ExportError as exc:
        raise InputError(str(exc)) from None
    bhv = bridge_files.bhv_text(m.speed, (sx, sy), float(start[2]), options)
    folder.mkdir(parents=True, exist_ok=True)
    names = iter(CONFIG_FILES)
    return atomic_write_text(folder / next(names), moos), atomic_write_text(folder / next(names), bhv)


def _launch_port(args) -> int:
    """The port of the community to launch: ``--port`` when free (else bad input), or the first free one."""
    from mission.moos.flight import FlightError, free_port

    try:
        return free_port() if args.port is None else free_port((args.port,))
    except FlightError:
        if args.port is None:
            raise InputError("--port: none of the ports 9301-9340 is free for the community's MOOSDB; "
                             "give a free one with --port") from None
        raise InputError(f"--port: port {args.port} is in use: give a free one, or --attach to the MOOSDB "
                         "listening there") from None


def _binaries():
    """The MOOS-IvP binaries' folder, or bad input naming where they come from (nothing is built here)."""
    import os

    from mission.moos.binaries import MoosUnavailable, build_script, find_binaries

    try:
        return find_binaries(build=False)
    except MoosUnavailable:
        script = build_script() or "the shared tools/build-moos-ivp.sh"
        env = os.environ.get("SYNCHRON_MOOS_BIN")
        what = f"SYNCHRON_MOOS_BIN={env} does not hold them" if env else "no MOOS-IvP binaries"
        raise InputError(f"{what}: set SYNCHRON_MOOS_BIN to the folder holding MOOSDB, pAntler, pLogger, "
                         f"pHelmIvP, uSimMarineV22 and pMarinePIDV22, or build them once with {script} "
                         "(cmake, g++, make; 4-15 min)") from None


@contextmanager
def _community(args, scen, out: Path, launch):
    """(host, port, warp or None, alog path or None): a community launched
    under pAntler for the block (``launch`` = (binaries' folder, port)), or
    the one to attach to (``launch`` None: ``--attach``)."""
    if launch is None:
        yield args.host, ATTACH_PORT if args.port is None else args.port, None, None
        return
    from mission.moos.bridge_files import LOG_NAME
    from mission.moos.flight import running

    bins, port = launch
    moos_file, _ = _files(scen, out / "moos", args.warp, port)
    alog = moos_file.parent / LOG_NAME / f"{LOG_NAME}.alog"
    if alog.exists():
        alog.unlink()  # our own log of an earlier run (checked writable with the outputs)
    with running(["pAntler", moos_file.name], moos_file.parent, bins, moos_file.parent / "pAntler.log"):
        yield "localhost", port, args.warp, alog


def moos_command(args) -> int:
    """``synchron moos``: fly the scenario's mission on-line in a MOOS community (see the module docstring)."""
    from mission.run import prepare_run

    if args.write_config:
        args.out = args.write_config
    launch = None if args.attach or args.write_config else (_binaries(), _launch_port(args))  # before any work
    out, scen, route, path = prepare_run(args, output_names(args))
    if args.write_config:
        files = _files(scen, out, args.warp, ATTACH_PORT if args.port is None else args.port)
        print("wrote " + ", ".join(str(f) for f in files))
        return EXIT_OK
    from mission.moos.client import MoosClient, MoosError
    from mission.moos.link import BridgeError

    progress = not (args.quiet or args.json)
    with _community(args, scen, out, launch) as (host, port, warp, alog):
        try:
            client = MoosClient("synchron_bridge", host, port, time_warp=warp,
                                timeout_s=LAUNCH_WAIT_S if alog is not None else ATTACH_WAIT_S).connect()
        except MoosError as exc:
            raise InputError(f"--host/--port: {exc}") from None
        try:
            with client:
                rec, link = _fly(scen, route, path, client, drift=not args.no_drift, progress=progress)
        except BridgeError as exc:
            print(f"synchron: moos: {exc}", file=sys.stderr)
            return EXIT_FAILED
    return _report(args, scen, out, rec, link, alog, host, port)


def _fly(scen, route: str, path: str, client, *, drift: bool, progress: bool):
    """Run the mission loop in the MOOS world (its first path deploys the vehicle); (record, link)."""
    import numpy as np

    from mission.exporters.common import ExportOptions
    from mission.exporters.moos_frame import MoosLocal
    from mission.lopp import LOPP
    from mission.moos.bridge import MoosWorld
    from mission.moos.bridge_files import bridge_mission
    from mission.moos.link import VehicleLink
    from mission.synchron import _Mission
    from mission.world import World

    truth = World(scen, scen.seed, k_sigma=LOPP(path).k_sigma)
    frame = MoosLocal(bridge_mission(scen).frame)
    link = VehicleLink(client, frame, truth.truth_current if drift else None, ExportOptions()).start()
    try:
        net = scen.network()
        start = np.asarray(net.positions[net.start], float)
        here = link.first_fix()
        gap = float(np.hypot(*(here[:2] - start[:2])))
        if gap > START_TOLERANCE_M:
            raise InputError(f"the vehicle is {gap:.0f} m from the start waypoint {net.start + 1} (more than "
                             f"{START_TOLERANCE_M:g} m): start it there (x={start[0]:.1f}, y={start[1]:.1f} m local)")
        rec = _Mission(scen, route, path, scen.seed, progress, world=MoosWorld(truth, link)).run()
        link.finish()
        time.sleep(SETTLE_WALL_S)  # the helm acknowledges the last hold, pLogger writes its last lines
    finally:
        link.close()
    return rec, link


def _report(args, scen, out: Path, rec, link, alog, host: str, port: int) -> int:
    """Write the record (with its ``moos`` part) and the picture; print; the exit code."""
    from mission.io import atomic_write_json
    from mission.moos.helm_log import moos_summary, summary_line
    from mission.run import print_outcome

    d = rec.to_dict()
    d["moos"] = moos_summary(d, link, alog, host, port, warp=link.client.time_warp)
    files = {"record": atomic_write_json(out / "record.json", d)}
    if not args.no_plots:
        from mission.moos.bridge_figure import plot_bridge

        files["track_png"] = plot_bridge(d, scen, out / TRACK_PNG)
    return print_outcome(args, d, files, rec.success, [summary_line(d)])

