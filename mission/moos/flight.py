"""Fly a MOOS-IvP mission file headless under pAntler and return its log.

:func:`fly` starts ``pAntler mission.moos`` in the mission file's folder (the
MOOS-IvP binaries first on the PATH) in a process group of its own, follows
pLogger's alog until a variable reaches a value (``SYNCHRON_DONE = true`` by
default) or a wall-clock cap passes, lets pLogger write a few more ticks, and
then ends the whole group (SIGTERM, then SIGKILL): no MOOS process outlives
the call, whatever happens (:func:`running` does this for any MOOS command).
:func:`free_port` picks the first free TCP port of a fixed list, so that
flights on one machine do not meet.
"""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from mission.moos.mission_file import LOG_NAME

__all__ = ["Flight", "FlightError", "fly", "free_port", "running", "PORTS"]

#: the ports :func:`free_port` tries, in order
PORTS = tuple(range(9301, 9341))


class FlightError(RuntimeError):
    """The mission could not be flown (the message says why)."""


@dataclass
class Flight:
    """A finished flight: ``alog`` path, whether the awaited value came
    (``reached``), wall-clock seconds (``wall_s``), pAntler's output file."""

    alog: Path
    reached: bool
    wall_s: float
    antler_log: Path


def free_port(ports=PORTS) -> int:
    """The first of ``ports`` nothing listens on (FlightError when none is free), the scan
    starting at an offset set by the process id: two processes that launch a community at
    the same moment (the test workers) do not both find the same port free before either
    MOOSDB binds it (one bridge then joined the other's community and saw its vehicle)."""
    ports = tuple(ports)
    k = os.getpid() % len(ports)
    for p in ports[k:] + ports[:k]:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind(("127.0.0.1", p))
            except OSError:
                continue
            return p
    raise FlightError(f"no free port among {ports[0]}..{ports[-1]}")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _gone_within(proc: subprocess.Popen, pgid: int, seconds: float) -> bool:
    """Wait up to ``seconds`` for every process of the group to end (reaping the leader)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        proc.poll()
        if not _group_alive(pgid):
            return True
        time.sleep(0.1)
    return False


def _stop(proc: subprocess.Popen, grace_s: float = 5.0) -> None:
    """End the process group led by ``proc`` (a session leader): SIGTERM,
    then SIGKILL for what is left after ``grace_s``."""
    pgid = proc.pid
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            break
        if _gone_within(proc, pgid, grace_s):
            break
    proc.poll()


@contextmanager
def running(args, cwd, bin_dir, log_file):
    """Run ``args`` (e.g. ``["pAntler", "mission.moos"]`` or ``["MOOSDB",
    "db.moos"]``) in ``cwd`` with ``bin_dir`` first on the PATH, output to
    ``log_file``, in a new session; on leaving, end its whole process group.
    Yields the Popen."""
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    with open(log_file, "wb") as out:
        proc = subprocess.Popen(list(args), cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        yield proc
    finally:
        _stop(proc)


def _reached(alog: Path, offset: int, pattern: re.Pattern) -> tuple[bool, int]:
    """Whether the alog's lines from byte ``offset`` on match ``pattern``;
    returns (found, the offset of the first unread line)."""
    if not alog.is_file():
        return False, offset
    with alog.open("rb") as fh:
        fh.seek(offset)
        chunk = fh.read()
    end = chunk.rfind(b"\n") + 1
    return bool(pattern.search(chunk[:end].decode("utf-8", "replace"))), offset + end


def fly(mission_file, bin_dir, *, until=("SYNCHRON_DONE", "true"), cap_s: float = 600.0,
        settle_s: float = 2.0, poll_s: float = 0.5) -> Flight:
    """Fly ``mission_file`` (a ``.moos`` file) with the binaries of ``bin_dir``
    until the alog shows variable ``until[0]`` = ``until[1]`` or ``cap_s``
    wall-clock seconds pass; then ``settle_s`` more seconds (pLogger's last
    lines) and the process group is ended. Raises :class:`FlightError` when
    pAntler stops by itself before that or no alog appears."""
    mission_file = Path(mission_file).resolve()
    folder = mission_file.parent
    alog = folder / LOG_NAME / f"{LOG_NAME}.alog"
    if alog.exists():
        alog.unlink()
    pattern = re.compile(rf"^\S+\s+{re.escape(until[0])}\s+\S+\s+{re.escape(until[1])}\s*$", re.M | re.I)
    antler_log = folder / "pAntler.log"
    t0 = time.monotonic()
    reached, offset = False, 0
    with running(["pAntler", mission_file.name], folder, bin_dir, antler_log) as proc:
        while time.monotonic() - t0 < cap_s:
            time.sleep(poll_s)
            reached, offset = _reached(alog, offset, pattern)
            if reached:
                time.sleep(settle_s)
                break
            if proc.poll() is not None:
                tail = antler_log.read_text(errors="replace").strip().splitlines()[-3:]
                raise FlightError(f"pAntler stopped (exit {proc.returncode}) before {until[0]} = {until[1]}: "
                                  + " | ".join(tail))
    if not alog.is_file():
        raise FlightError(f"no log at {alog} (see {antler_log})")
    return Flight(alog, reached, time.monotonic() - t0, antler_log)
