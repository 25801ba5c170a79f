"""Suite-wide set-up.

The suite runs in parallel (pytest-xdist, ``-n 2`` in pyproject's addopts). A test that asserts a
planner's cap is marked ``capped``: before its first such test a worker compiles (or loads) every
planner's numba kernels, as a long-running process would have, so that a cold cache's compilation
(tens of seconds) is not counted against a cap of two. It runs beside the other worker's tests: the cap
rule (tests/caps.py) holds on a busy machine (a run keeps its cap in wall time or, when the wall clock
ran away from the process, in CPU time), so no test needs the machine to itself.

Under xdist the evaluation kernels run on one thread (``SYNCHRON_THREADS=1``, also for the
commands the tests start): the workers already use the cores; the threaded kernels have their
own test (tests/test_eval_kernel.py), which sets the count itself.

Ctrl-C is restored if the suite was started with SIGINT ignored (``.ci/run &`` from a script: a
non-interactive shell starts background jobs so): the ignore would pass to every command a test starts,
and the tests of Ctrl-C's status 130 would wait for an interrupt that never comes.
"""
from __future__ import annotations

import os
import signal

import pytest

if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("SYNCHRON_THREADS", "1")

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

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


def pytest_configure(config):
    """In the xdist controller, before the workers start: on a cold numba cache (a fresh clone), compile the
    mission's kernels once in the two first-run compile workers (mission/kernel_workers.py) and wait for
    them, so that the test workers load the kernels instead of each compiling all of them at once."""
    if getattr(config, "workerinput", None) is not None or not config.getoption("numprocesses", None):
        return
    from mission import kernel_workers

    kernel_workers.fill_cache(2)


@pytest.fixture(autouse=True)
def _warm_before_a_cap(request):
    if request.node.get_closest_marker("capped") is not None:
        _warm_up_planners()
    yield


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
