"""A first run's numba compilation on two cores: worker processes compile the
kernels into numba's on-disk cache while the command goes on.

numba compiles one kernel at a time in a process (its compiler holds a global
lock), about a minute of CPU for the kernels a mission needs. When the cache
lacks them (:func:`mission.compile_notice.uncached_kernels`), :func:`start`
launches one worker process per :data:`SHARES` entry (``python -m
mission.kernel_workers SHARE``), each running its share's warm-ups, which
compile its kernels and save them to the cache (``cache=True``). The command's
own process meanwhile reads its input and plans; when it reaches a kernel a
running worker has claimed, numba's cache load for it waits until the worker
has saved it (:class:`_AwaitedCache`) and then loads it instead of compiling it
a second time. A worker that dies or is still running when the command ends
only costs time: a load that finds nothing compiles the kernel in the process
(numba's own path), and the cache files are written atomically by numba.

The shares are balanced for the default mission (measured one after the
other on a loaded host: about 32 s of compile CPU for the first, 29 s for the
second): the evaluation's kernels (field, travel time, verdict stages), and
the route search's as the default mission's planner runs them (aco on a small
graph: the plain moves; the or-opt, granular and segment-exchange moves of
other settings compile at their first use, about 14 s of CPU a first run did
not need), firefly's and the layered field's (firefly's warm-up evaluates
paths, so that worker waits for the evaluation kernels it needs the same way).
``SYNCHRON_COMPILE_WORKERS=0`` compiles in the command's process instead.
"""
from __future__ import annotations

import atexit
import importlib
import os
import subprocess
import sys
import time

__all__ = ["SHARES", "start", "wait", "fill_cache", "workers_from_env", "warm_share"]

_PHYSICS = "models._compiled_physics"

#: name -> (the kernels it claims, by module: what its warm-ups compile), in launch order
SHARES = {
    "evaluation": {
        _PHYSICS: ("_field_eval", "_mid_times", "_piece_geometry", "_crab_pass", "_crab_pass_profile", "_arrivals",
                   "_refine_counts", "_refine_fill", "piece_lengths", "path_terms", "piece_sums", "bounding_box",
                   "land_stage", "static_obstacle_stage", "moving_obstacle_stage"),
    },
    "route+firefly": {
        "planners.route.data": ("route_score", "route_time"),
        "planners.route.moves": ("_two_opt", "_insert_nodes", "_replace_nodes", "_insert_pairs",
                                 "_drop_until_feasible", "_best_ratio_edges"),
        "planners.route.aco": ("_walk_ants",),
        "planners.path._compiled_firefly": ("firefly_iteration", "spline_samples"),
        "models._lamb_kernel": ("lamb_field", "lamb_steady"),
        "models.det_numpy": ("_exp_k", "_other_k"),
    },
}

_POLL_S = 0.05
_WORKERS: list = []


def workers_from_env(value: str | None) -> int:
    """``SYNCHRON_COMPILE_WORKERS`` read: 0 (compile in the process) or 1-2 worker processes (default 2,
    never more than the machine's cores); ValueError naming it otherwise."""
    if value is None or not value.strip():
        return min(len(SHARES), os.cpu_count() or 1) if (os.cpu_count() or 1) > 1 else 0
    if value.strip() not in ("0", "1", "2"):
        raise ValueError(f"SYNCHRON_COMPILE_WORKERS: expected 0, 1 or 2, got {value!r}")
    return int(value)


def _dispatchers(share: str) -> list:
    """The claimed kernels' numba dispatchers of ``share`` (a name no longer in its module is skipped: nothing
    then waits for it; tests/test_kernel_signatures.py fails on it)."""
    out = []
    for name, kernels in SHARES[share].items():
        module = importlib.import_module(name)
        out += [d for d in (getattr(module, k, None) for k in kernels) if d is not None]
    return out


class _AwaitedCache:
    """numba's cache of a kernel a running worker claimed: a load waits until the worker has saved the
    version asked for (polling the cache's index) or has ended; everything else goes to numba's cache."""

    def __init__(self, cache, running):
        self._inner = cache
        self._running = running

    def load_overload(self, sig, target_context):
        while True:
            alive = self._running()
            cres = self._inner.load_overload(sig, target_context)
            if cres is not None or not alive:
                return cres
            time.sleep(_POLL_S)

    def __getattr__(self, name):
        return getattr(self._inner, name)


def _await(share: str, running) -> None:
    """Make this process's loads of ``share``'s kernels wait for its worker (``running()`` while it works)."""
    for d in _dispatchers(share):
        cache = getattr(d, "_cache", None)
        if cache is not None and hasattr(cache, "load_overload") and not isinstance(cache, _AwaitedCache):
            d._cache = _AwaitedCache(cache, running)


def _pid_running(pid: int):
    def running() -> bool:
        try:
            os.kill(pid, 0)
        except OSError:
            return False
        return True
    return running


def start(n_workers: int | None = None) -> int:
    """When numba's cache lacks the mission's kernels, launch up to ``n_workers`` (None:
    ``SYNCHRON_COMPILE_WORKERS``) worker processes on :data:`SHARES` and make this process wait for
    their kernels instead of compiling them; returns how many started (0: warm cache, or none asked)."""
    from mission.compile_notice import uncached_kernels

    n = workers_from_env(os.environ.get("SYNCHRON_COMPILE_WORKERS")) if n_workers is None else n_workers
    if n <= 0 or _WORKERS or not uncached_kernels(("path", "route")):
        return 0
    shares = list(SHARES)[:n]
    procs = []
    for share in shares:
        others = [str(p.pid) for p in procs]
        procs.append(subprocess.Popen([sys.executable, "-m", "mission.kernel_workers", share, *others],
                                      stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, env=dict(os.environ, SYNCHRON_COMPILE_NOTICE="0")))
    for share, proc in zip(shares, procs):
        _await(share, lambda p=proc: p.poll() is None)
    _WORKERS.extend(procs)
    atexit.register(_stop_workers)
    return len(procs)


def wait() -> None:
    """Until every worker :func:`start` launched has ended (its kernels are then in the cache)."""
    for p in _WORKERS:
        p.wait()


def fill_cache(n_workers: int = 2) -> int:
    """Before other processes start that would each compile the same kernels into an empty cache at once
    (a test session's or a sweep's workers): compile them in ``n_workers`` compile workers and wait for
    them; how many ran (0: warm cache)."""
    started = start(n_workers)
    if started:
        wait()
    return started


def _stop_workers() -> None:
    """At exit: end the workers still compiling (kernels the command did not need; the cache keeps what they saved)."""
    for p in _WORKERS:
        if p.poll() is None:
            p.terminate()
    for p in _WORKERS:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()


def _warm_evaluation() -> None:
    """The evaluation's kernels: an open-water world first (what firefly's warm-up waits for), then every feature."""
    from planners.path._compiled_evaluation import warm_up

    warm_up(frozenset())
    warm_up()


def _warm_route_and_firefly() -> None:
    """The route search's kernels as the default mission runs them (the ants' walk and the plain local-search
    moves of aco on a small graph), then firefly's on an open-water leg, then the Lamb field's and the
    CPU-independent numpy functions'."""
    import numpy as np

    from models import det_numpy
    from models._lamb_kernel import warm_up as lamb_warm_up
    from models.ocean import LambVortexField
    from planners.problems import PathProblem
    from planners.registry import make
    from planners.route.aco import warm_up
    from planners.route.moves import local_search_kernels

    warm_up(local_search_kernels(use_or_opt=False))
    field = LambVortexField(np.array([[300.0, 700.0]]), np.array([500.0]), np.array([150.0]))
    leg = PathProblem(start=[50, 50, 10], goal=[950, 950, 10], current=field, bounds=((0, 1000), (0, 1000), (0, 100)))
    make("path", "firefly:fireflies=4,iterations=2").plan(leg, seed=0)
    lamb_warm_up()
    det_numpy.warm_up()


_WARM_UPS = {"evaluation": _warm_evaluation, "route+firefly": _warm_route_and_firefly}


def warm_share(share: str, other_pids=()) -> None:
    """A worker's work: ``share``'s warm-ups, waiting for the kernels the workers ``other_pids`` claimed."""
    for other, pid in zip((s for s in SHARES if s != share), other_pids):
        _await(other, _pid_running(int(pid)))
    _WARM_UPS[share]()


if __name__ == "__main__":  # python -m mission.kernel_workers SHARE [PID of the other worker]
    warm_share(sys.argv[1], sys.argv[2:])
