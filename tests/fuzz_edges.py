"""Generators of odd inputs at the program's edges, for scripts/fuzz_inputs.py
(and the tests that pin what they found): where it writes (output paths that
are devices, FIFOs, sockets, folders, links, names too long, paths below
files or in /proc), mission records edited by hand, ``synchron compare``
options and the environment variables it reads.

What the command line must do with any of them: exit 0 or 1 with a result,
or exit 2 with one line naming the option, field or file — never 3, never a
traceback, never a special file replaced.
"""
from __future__ import annotations

import json
import os
import socket
import stat
from pathlib import Path

from fuzz_cases import _ODD_NUMBERS, odd_values
from hypothesis import strategies as st

__all__ = ["TARGET_KINDS", "make_target", "untouched", "record_edits", "edit_record", "compare_argv",
           "ENV_VARIABLES", "env_values", "OUTPUT_COMMANDS"]

#: what an output path can be
TARGET_KINDS = ("new", "regular", "folder", "fifo", "socket", "device", "link-to-device", "link-to-regular",
                "below-file", "name-300", "name-240", "proc", "sys", "empty", "dot", "read-only-folder")

#: the commands that write, each with the file (or folder) option they take
OUTPUT_COMMANDS = ("export", "export-default", "run-out", "run-inner", "run-animate", "run-export", "path-out",
                   "path-inner", "compare-out", "compare-store")


def make_target(kind: str, folder: Path, name: str = "target.out") -> tuple[str, dict]:
    """Make an output path of ``kind`` in ``folder``; returns (the path, the
    special files to find unchanged afterwards: path -> (mode, inode))."""
    p = folder / name
    keep: dict = {}
    if kind == "regular":
        p.write_text("previous version\n")
    elif kind == "folder":
        p.mkdir()
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(p))
        s.close()
    elif kind in ("device", "link-to-device"):
        dev = folder / f"{name}.null"
        if os.geteuid() == 0:
            os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        else:
            os.mkfifo(dev)  # no device without root: a FIFO stands in
        if kind == "device":
            p = dev
        else:
            p.symlink_to(dev)
        keep[str(dev)] = _snapshot(dev)
    elif kind == "link-to-regular":
        real = folder / f"{name}.real"
        real.write_text("previous version\n")
        p.symlink_to(real)
    elif kind == "below-file":
        (folder / "afile").write_text("x")
        p = folder / "afile" / name
    elif kind == "name-300":
        p = folder / ("n" * 300)
    elif kind == "name-240":
        p = folder / ("m" * 240)
    elif kind == "proc":
        p = Path("/proc/synchron-fuzz") / name
    elif kind == "sys":
        p = Path("/sys/synchron-fuzz")
    elif kind == "empty":
        return "", keep
    elif kind == "dot":
        return ".", keep
    elif kind == "read-only-folder":
        ro = folder / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        p = ro / name
    if kind in ("folder", "fifo", "socket"):
        keep[str(p)] = _snapshot(p)
    return str(p), keep


def _snapshot(p: Path) -> tuple[int, int]:
    st_ = os.lstat(p)
    return st_.st_mode, st_.st_ino


def untouched(keep: dict) -> list[str]:
    """The special files of :func:`make_target` that were replaced or removed."""
    bad = []
    for path, snap in keep.items():
        try:
            now = _snapshot(Path(path))
        except OSError:
            now = None
        if now != snap:
            bad.append(path)
    return bad


# --------------------------------------------------------------------------- records

_RECORD_PLACES = ("frame", "frame.origin_lat", "frame.origin_lon", "vehicle", "vehicle.speed", "network",
                  "network.waypoints", "network.waypoints[0]", "network.names", "network.tasks",
                  "network.tasks[0]", "network.tasks[0].edge", "network.tasks[0].weight", "flown_sequence",
                  "flown_sequence[0]", "route_plans", "route_plans[-1].sequence", "legs", "legs[0]",
                  "legs[0].edge", "legs[0].path", "legs[0].path[0]", "legs[0].times", "seed", "scenario", "")


@st.composite
def record_edits(draw) -> list[tuple[str, object]]:
    """One to three (place, value) edits of a record: odd values, 2-D points, keys removed (value ``...``)."""
    edits = []
    for _ in range(draw(st.integers(1, 3))):
        place = draw(st.sampled_from(_RECORD_PLACES))
        value = draw(st.one_of(odd_values(), st.just(...), st.just("fast"),
                               st.lists(st.lists(st.sampled_from(_ODD_NUMBERS), min_size=2, max_size=2),
                                        min_size=1, max_size=3)))
        edits.append((place, value))
    return edits


def _step(node, part: str):
    name, _, index = part.partition("[")
    if name:
        node = node[name]
    if index:
        node = node[int(index.rstrip("]"))]
    return node


def edit_record(record: dict, edits) -> object:
    """A deep copy of ``record`` with ``edits`` applied (a place that is not
    there any more is skipped; ``...`` removes the key; the place "" replaces the whole record)."""
    rec = json.loads(json.dumps(record))
    for place, value in edits:
        if not place:
            rec = value if value is not ... else {}
            continue
        *parents, last = place.split(".")
        try:
            node = rec
            for part in parents:
                node = _step(node, part)
            name, _, index = last.partition("[")
            if index:
                node, key = node[name], int(index.rstrip("]"))
            else:
                key = name
            if value is ...:
                del node[key]
            else:
                node[key] = value
        except (KeyError, IndexError, TypeError):
            continue
    return rec


# --------------------------------------------------------------------------- compare

_SUITES = ("path-zermelo", "route-orienteering", "mission-montecarlo", "path-vortex", "route-missions", "nonsense")
_OPTIONS = ("missions", "waypoints", "first_seed", "budget", "cases", "names", "max_nodes", "bogus", "")
_ODD_TEXT = ("0", "-1", "1", "2", "1e9", "inf", "-inf", "nan", "1.5", "abc", "", "20-50", "1000-2000", "5-3",
             "2-300", "2-301", "99999999999999999999", "1e308", "0.001", "1e-300")


@st.composite
def compare_argv(draw) -> list[str]:
    """``compare SUITE ...`` arguments with odd runs, budgets, seeds, executors
    and ``--option`` values (always ``--quick --report-only``: the options are
    checked, no run starts)."""
    argv = ["compare", draw(st.sampled_from(_SUITES)), "--quick", "--report-only", "--no-figures"]
    for flag in ("--runs", "--budget", "--seed"):
        if draw(st.booleans()):
            argv += [flag, draw(st.sampled_from(_ODD_TEXT))]
    for _ in range(draw(st.integers(0, 2))):
        argv += ["--option", f"{draw(st.sampled_from(_OPTIONS))}={draw(st.sampled_from(_ODD_TEXT))}"]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--executor", draw(st.sampled_from(["serial", "local:0", "local:-1", "local:abc", "dask://",
                                                     "nonsense", "local:100000"]))]
    return argv


# --------------------------------------------------------------------------- environment

ENV_VARIABLES = ("SYNCHRON_MEMORY_LIMIT_GB", "SYNCHRON_THREADS", "SYNCHRON_KEEP_MEMORY")


def env_values():
    """(variable, value) with odd values (and a few good ones)."""
    return st.tuples(st.sampled_from(ENV_VARIABLES),
                     st.sampled_from(["abc", "0", "-1", "nan", "inf", "-inf", "1e308", "1e-308", "", " ", "1",
                                      "2", "0.5", "1.5", "1e3", "0x10", "１", "\u00e9"]))
