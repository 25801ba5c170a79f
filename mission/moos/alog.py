"""Reading pLogger's asynchronous log (``.alog``).

An alog is text: header lines starting with ``%%`` (one of them ``%% LOGSTART
<MOOS time>``), then one line per logged message::

    12.34500   NAV_X                uSimMarineV22   5500.3

time (s since LOGSTART, in MOOS time: with ``MOOSTimeWarp`` these are
simulated seconds), variable, source (``app`` or ``app:aux``) and the value:
the rest of the line, a number for a double, any text for a string.
:func:`read_alog` returns an :class:`Alog`; :meth:`Alog.series` gives a
variable's numeric samples as arrays, :meth:`Alog.strings` its text values.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Alog", "read_alog"]


@dataclass
class Alog:
    """A parsed alog. ``start``: MOOS time of LOGSTART (s); ``entries``:
    variable -> [(t s since start, source, value text)] in file order."""

    start: float | None
    entries: dict = field(default_factory=dict)

    def names(self) -> list[str]:
        return sorted(self.entries)

    def strings(self, name: str) -> list[tuple[float, str]]:
        """(t, value text) of every logged message of ``name``."""
        return [(t, v) for t, _, v in self.entries.get(name, [])]

    def series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(t s, value) arrays of the numeric messages of ``name`` (text values
        are left out), sorted by time."""
        pairs = []
        for t, _, v in self.entries.get(name, []):
            try:
                pairs.append((t, float(v)))
            except ValueError:
                continue
        if not pairs:
            return np.zeros(0), np.zeros(0)
        arr = np.array(pairs, float)
        order = np.argsort(arr[:, 0], kind="stable")
        return arr[order, 0], arr[order, 1]

    def first_time(self, name: str, value: str | None = None) -> float | None:
        """Time of the first message of ``name`` (with this value text, if
        given; compared case-insensitively), or None."""
        for t, v in self.strings(name):
            if value is None or v.strip().lower() == value.lower():
                return t
        return None


def read_alog(path) -> Alog:
    """Parse the alog at ``path`` (see the module docstring). Lines that are
    not ``time variable source [value]`` (a truncated last line) are skipped."""
    start = None
    entries: dict = {}
    with Path(path).open(encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith("%%"):
                parts = line.split()
                if len(parts) >= 3 and parts[1] == "LOGSTART":
                    try:
                        start = float(parts[2])
                    except ValueError:
                        pass
                continue
            parts = line.rstrip("\n").split(None, 3)
            if len(parts) < 3:
                continue
            try:
                t = float(parts[0])
            except ValueError:
                continue
            value = parts[3].strip() if len(parts) == 4 else ""
            entries.setdefault(parts[1], []).append((t, parts[2], value))
    return Alog(start, entries)
