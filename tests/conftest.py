"""Suite-wide set-up.

The suite runs in parallel (pytest-xdist, ``-n 2`` in pyproject's addopts). A test that asserts a
wall-clock cap or starts CPU hogs is marked ``exclusive``: while it runs, no test runs in another
worker of the same session, so that it sees the machine as a serial run would (the other worker
finishes its current test and waits). Done with two ``flock`` locks in the temporary folder, named
by the session's xdist run id: every test holds ``main`` shared, an exclusive test holds it alone;
``gate`` is a turnstile that keeps exclusive tests from waiting forever behind a stream of shared
holders. Before its first exclusive test, a worker compiles (or loads) every planner's numba kernels
outside the lock, so that a cold cache's compilation (tens of seconds) does not hold the other worker up.
Without xdist (``-p no:xdist`` or ``-n 0``) the locks are not taken.

Under xdist the evaluation kernels run on one thread (``SYNCHRON_THREADS=1``, also for the
commands the tests start): the workers already use the cores; the threaded kernels have their
own test (tests/test_eval_kernel.py), which sets the count itself.
"""
from __future__ import annotations

import fcntl
import os
import tempfile

import pytest


def _lock_dir(config) -> str | None:
    workerinput = getattr(config, "workerinput", None)
    if workerinput is None:  # not an xdist worker: a serial run
        return None
    return os.path.join(tempfile.gettempdir(), f"synchron-pytest-{workerinput['testrunuid']}")


if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("SYNCHRON_THREADS", "1")

_warmed = False


def _warm_up_planners() -> None:
    """Each planner's once-per-process preparation (what ``plan`` does before its clock starts)."""
    global _warmed
    if _warmed:
        return
    _warmed = True
    from planners.registry import available, make

    for kind in ("route", "path"):
        for name in available(kind):
            type(make(kind, name))._prepare()


@pytest.fixture(autouse=True)
def _exclusive_while_timing(request):
    where = _lock_dir(request.config)
    if where is None:
        yield
        return
    os.makedirs(where, exist_ok=True)
    exclusive = request.node.get_closest_marker("exclusive") is not None
    if exclusive:
        _warm_up_planners()
    with open(os.path.join(where, "gate"), "a+") as gate, open(os.path.join(where, "main"), "a+") as main:
        fcntl.flock(gate, fcntl.LOCK_EX)
        if exclusive:
            fcntl.flock(main, fcntl.LOCK_EX)  # waits for the other worker's current test
        else:
            fcntl.flock(gate, fcntl.LOCK_UN)
            fcntl.flock(main, fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(main, fcntl.LOCK_UN)
            if exclusive:
                fcntl.flock(gate, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def moos_bin():
    """The MOOS-IvP binaries' folder for the tests marked ``moos`` (built once
    per machine by the shared script when needed); the test is skipped, saying
    why, only where cmake, g++ or make are missing to build them."""
    from mission.moos.binaries import MoosUnavailable, find_binaries, missing_tools

    try:
        return find_binaries(build=True)
    except MoosUnavailable as exc:
        missing = missing_tools()
        if missing:
            pytest.skip(f"the MOOS-IvP binaries cannot be built here: {', '.join(missing)} missing ({exc})")
        raise
