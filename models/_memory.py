"""Keep freed memory in the process instead of handing it back to the kernel at every call.

The evaluation's kernels and their numpy callers allocate a few arrays of
0.1-1 MB per call (the points of 80 paths, their times, currents). glibc's
malloc serves blocks above its mmap threshold (128 kB at start) by mmap and
gives the top of its heap back to the system once more than its trim
threshold (256 kB at start) is free there; either way the next call's arrays
come back as fresh pages, and the first touch of each page is a page fault.
On the 2-core virtual machines this runs on a fault costs about 1.6 us: one
pass of an 80 x 200 evaluation in an evolving field touched about 870 fresh
pages (1.4 ms of a 1.6 ms call). :func:`retain_freed_memory` raises both
thresholds once (``mallopt``), so freed blocks are reused from the heap:
the numbers computed do not change, only where their memory comes from.

It does nothing where the C library has no ``mallopt`` (macOS, musl) and when
the user set glibc's own ``MALLOC_MMAP_THRESHOLD_`` or
``MALLOC_TRIM_THRESHOLD_`` (their choice wins); ``SYNCHRON_KEEP_MEMORY=0``
turns it off. The memory held beyond what is in use is at most
:data:`TRIM_THRESHOLD_BYTES` at the heap's top.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os

__all__ = ["retain_freed_memory", "keep_memory_from_env", "MMAP_THRESHOLD_BYTES", "TRIM_THRESHOLD_BYTES"]

#: blocks up to this size come from the heap (glibc's own ceiling for its dynamic threshold)
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
#: free memory at the heap's top kept for reuse before any is given back
TRIM_THRESHOLD_BYTES = 64 * 1024 * 1024

_M_TRIM_THRESHOLD = -1  # glibc malloc.h
_M_MMAP_THRESHOLD = -3

_state = {"done": False, "applied": False}


def keep_memory_from_env(value: str | None) -> bool:
    """Whether a ``SYNCHRON_KEEP_MEMORY`` value asks for the thresholds (None or
    empty: yes). Raises ValueError naming the variable for anything but 0 or 1."""
    if value is None or not value.strip():
        return True
    if value.strip() not in ("0", "1"):
        raise ValueError(f"SYNCHRON_KEEP_MEMORY must be 0 or 1, got {value!r}")
    return value.strip() == "1"


def retain_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds once per process; returns whether they are set."""
    if _state["done"]:
        return _state["applied"]
    _state["done"] = True
    env = os.environ
    try:
        keep = keep_memory_from_env(env.get("SYNCHRON_KEEP_MEMORY"))
    except ValueError:
        keep = True  # the command line refuses the value first (synchron.cli)
    if not keep:
        return False
    if "MALLOC_MMAP_THRESHOLD_" in env or "MALLOC_TRIM_THRESHOLD_" in env:
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
    ok = (mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1) and ok
    _state["applied"] = ok
    return ok
