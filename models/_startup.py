"""A short command's process: no garbage collection while it starts, and no interpreter tear-down at its end.

What a ``synchron path`` process spends besides planning (issue 27), measured on this project's 2-core host
(CPU of the whole process, about 1.3-1.7 s before these two changes):

- Python's cyclic garbage collector runs about 290 times while numpy, numba and the compiled kernels load
  (each import allocates thousands of container objects), about 0.2 s of CPU, and finds almost nothing: what a
  start-up allocates lives until the end. :func:`pause_collection` (called first by the command line) turns the
  collector off; :func:`resume_collection` (called when a planner starts its first search, and by the command
  line before any command that plans nothing) moves everything allocated so far to the collector's permanent
  generation (:func:`gc.freeze`, so later full collections do not walk numba's millions of objects again) and
  turns it back on; so does numba's first real compilation in the process
  (:func:`mission.compile_notice.start_watching`: a first run's compilation makes much short-lived garbage).
  A long mission collects exactly as before from its first plan on.
- The interpreter's tear-down after the command (destroying every module, numba's compiled libraries, the
  collector's last passes) takes another 0.2-0.4 s. :func:`end_process` does what a normal exit does that
  matters to the user (it runs the ``atexit`` handlers, which also run ``weakref.finalize`` clean-ups such as
  temporary folders, and flushes the standard streams) and then ends the process with ``os._exit``. When a
  non-daemon thread is still running it exits the normal way instead (the interpreter would wait for it).

Neither changes a number computed (the collector only frees unreachable objects; nothing the commands compute
depends on when that happens).
"""
from __future__ import annotations

import atexit
import gc
import os
import sys
import threading

__all__ = ["pause_collection", "resume_collection", "collection_paused", "end_process"]

_state = {"paused": False}


def pause_collection() -> None:
    """Turn the cyclic garbage collector off while the process starts (imports, kernel loads)."""
    if gc.isenabled():
        gc.disable()
        _state["paused"] = True


def collection_paused() -> bool:
    """Whether :func:`pause_collection` turned the collector off and nothing has resumed it yet."""
    return _state["paused"]


def resume_collection() -> None:
    """After the start-up: freeze what it allocated (:func:`gc.freeze`) and turn the collector back on
    (only when :func:`pause_collection` turned it off; a second call does nothing)."""
    if _state["paused"]:
        _state["paused"] = False
        gc.freeze()
        gc.enable()


def _flush(stream) -> None:
    try:
        if stream is not None:
            stream.flush()
    except (OSError, ValueError):  # a closed or failed stream: its failure was reported, or cannot be
        pass


def end_process(code: int) -> None:  # pragma: no cover - ends the process
    """End the process with ``code``: the ``atexit`` handlers, the standard streams flushed, then
    ``os._exit`` (no module tear-down); ``sys.exit`` when a non-daemon thread still runs."""
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        sys.exit(code)
    atexit._run_exitfuncs()  # what the interpreter runs first at exit (logging's flush, finalizers, workers)
    _flush(sys.stdout)
    _flush(sys.stderr)
    os._exit(code)
