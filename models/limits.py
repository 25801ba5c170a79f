"""Memory limits: estimate what a large array would take before allocating it.

Grids and tables whose size follows from user input (a coastline raster's
cells, the edge polylines of a waypoint network, an instance's distance
matrix, the pixels of a map image) are checked here *before* they are built,
so that a value such as ``coast.resolution_m = 1`` is refused at once with
the limit in the message instead of exhausting the machine.

The limit of one such structure (with the temporaries built alongside it) is
:data:`MEMORY_SHARE` of the machine's physical memory (``os.sysconf``), at
most :data:`MAX_BYTES` (1.5 GB, so that a run stays below 2 GB with the
libraries loaded). ``$SYNCHRON_MEMORY_LIMIT_GB`` (a positive number of
gigabytes, 1e9 bytes) replaces the limit (for a large machine that should
accept finer grids); the command line refuses any other value with exit 2
(:func:`memory_limit_from_env`).
"""
from __future__ import annotations

import os

from models.errors import InputError

__all__ = ["MEMORY_SHARE", "MAX_BYTES", "MemoryLimitError", "total_memory_bytes", "memory_limit_bytes",
           "memory_limit_from_env", "check_memory"]

#: share of the machine's physical memory one checked structure may take
MEMORY_SHARE = 0.25
#: absolute cap of one checked structure, bytes
MAX_BYTES = 1.5e9


class MemoryLimitError(InputError):
    """A structure that would not fit in the memory limit; ``key`` names the
    input that sets its size (a scenario key, an instance field) when known."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key
        self.detail = message


def total_memory_bytes() -> int | None:
    """The machine's physical memory, bytes (None where ``os.sysconf`` cannot tell)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def memory_limit_from_env(value: str | None) -> float | None:
    """The limit (bytes) a ``SYNCHRON_MEMORY_LIMIT_GB`` value asks for (None
    or empty: None, the default). Raises ValueError naming the variable for
    anything but a positive finite number of gigabytes."""
    if value is None or not value.strip():
        return None
    try:
        n_bytes = float(value) * 1e9
    except ValueError:
        n_bytes = float("nan")
    if not (n_bytes > 0 and n_bytes != float("inf")):
        raise ValueError(f"SYNCHRON_MEMORY_LIMIT_GB must be a positive finite number of gigabytes, got {value!r}")
    return n_bytes


def memory_limit_bytes() -> float:
    """The limit of one checked structure, bytes: ``$SYNCHRON_MEMORY_LIMIT_GB``
    if set (and valid: the command line refuses the rest first), else
    min(:data:`MAX_BYTES`, :data:`MEMORY_SHARE` x physical memory)."""
    try:
        given = memory_limit_from_env(os.environ.get("SYNCHRON_MEMORY_LIMIT_GB"))
    except ValueError:
        given = None
    if given is not None:
        return given
    total = total_memory_bytes()
    return MAX_BYTES if total is None else min(MAX_BYTES, MEMORY_SHARE * total)


def _gb(n_bytes: float) -> str:
    return f"{n_bytes / 1e9:.3g} GB"


def check_memory(key: str, what: str, n_bytes: float, hint: str = "") -> None:
    """Raise :class:`MemoryLimitError` (naming ``key``) when ``what`` would
    need more than :func:`memory_limit_bytes`; ``n_bytes`` is the estimate,
    ``hint`` says how to make it smaller."""
    limit = memory_limit_bytes()
    if not n_bytes <= limit:  # also refuses NaN estimates
        msg = f"{what} would need about {_gb(n_bytes)}, over the memory limit of {_gb(limit)} (models.limits)"
        raise MemoryLimitError(key, msg + (f": {hint}" if hint else ""))
