"""Row-split calls of the compiled evaluation kernels across threads.

Every kernel of the shared path evaluation (:mod:`models._compiled_physics`) works
path by path (or point by point): path b's outputs depend on path b's inputs
only. :func:`split_rows` cuts such a call into contiguous row ranges and runs
them at once on a small thread pool (the kernels release the GIL), so that the
numbers are the serial call's, bit for bit, whatever the thread count. A call
too small to gain from it runs in the calling thread.

The thread count is ``SYNCHRON_THREADS`` (an integer >= 1) when set, else the
cores this process may run on (its CPU affinity: ``taskset -c 0`` means one; at most 4); :func:`set_threads` changes it at run time. Run
several processes side by side (the comparisons' process pool does) with one
thread each: the processes already use the cores.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

__all__ = ["threads", "set_threads", "split_rows", "threads_from_env", "MIN_ITEMS"]

#: below this many items (rows x work per row) a call stays in the calling thread
MIN_ITEMS = 2048
_MAX_DEFAULT = 4

_lock = threading.Lock()
_state: dict = {"threads": None, "pool": None, "size": 0}


def threads_from_env(value: str | None) -> int:
    """The thread count a ``SYNCHRON_THREADS`` value asks for (None or empty:
    the cores this process may run on, at most 4). Raises ValueError naming the
    variable for anything but an integer >= 1."""
    if value is None or not value.strip():
        usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        return max(1, min(usable, _MAX_DEFAULT))
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"SYNCHRON_THREADS must be an integer >= 1, got {value!r}")
    return n


def threads() -> int:
    """Threads the kernels split their calls across."""
    if _state["threads"] is None:
        try:
            _state["threads"] = threads_from_env(os.environ.get("SYNCHRON_THREADS"))
        except ValueError:
            _state["threads"] = 1  # the command line refuses the value first (synchron.cli)
    return _state["threads"]


def set_threads(n: int) -> int:
    """Use n threads from now on (n >= 1); returns the previous count."""
    if int(n) < 1:
        raise ValueError(f"threads must be >= 1, got {n!r}")
    old = threads()
    _state["threads"] = int(n)
    return old


def _pool(workers: int) -> ThreadPoolExecutor:
    with _lock:
        if _state["pool"] is None or _state["size"] < workers:
            if _state["pool"] is not None:
                _state["pool"].shutdown(wait=True)
            _state["pool"] = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="synchron-kernel")
            _state["size"] = workers
        return _state["pool"]


def split_rows(n_rows: int, work_per_row: int, call) -> list:
    """``call(a, b)`` on row ranges [a, b) that cover [0, n_rows) in order,
    at once on the thread pool when there are threads and work enough;
    returns the calls' results in row order. The first range runs in the
    calling thread; an exception in any range is raised here."""
    t = threads()
    if t <= 1 or n_rows < 2 or n_rows * max(int(work_per_row), 1) < MIN_ITEMS:
        return [call(0, n_rows)]
    k = min(t, n_rows)
    cut = [n_rows * i // k for i in range(k + 1)]
    futures = [_pool(k - 1).submit(call, cut[i], cut[i + 1]) for i in range(1, k)]
    try:
        first = call(cut[0], cut[1])
    finally:
        rest = [f.result() for f in futures]  # wait for every range, also when the first failed
    return [first, *rest]
