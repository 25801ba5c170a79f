"""The error types of bad input, below every other module.

Everything a user can get wrong (a scenario key, an instance file, a planner
spec, an output folder, a value too big for the machine) raises a subclass of
:class:`InputError`; the command line answers each with one line naming what it
blames and exit code 2. Modules raise them without importing one another (the
scenario, the NetCDF reader, the bathymetry and survey readers all share
:class:`ScenarioError` from here).
"""
from __future__ import annotations

import difflib

__all__ = ["InputError", "ScenarioError", "MAX_SHOWN", "shown", "shown_value", "shown_number", "did_you_mean"]

#: the longest value or key (characters) an error message repeats
MAX_SHOWN = 80


def shown(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` cut to ``limit`` characters (with ``...``) for a message."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def shown_value(value) -> str:
    """``repr(value)`` cut to ``MAX_SHOWN`` characters, for a message about a bad value."""
    try:
        text = repr(value)
    except RecursionError:
        text = f"<a {type(value).__name__} nested too deeply>"
    return shown(text)


def shown_number(x) -> str:
    """A number for a message, as the user gave it: ``1000001`` (not rounded
    onto a bound of ``1e+06``), ``0.001``, ``1e+300`` (never hundreds of digits)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return shown_value(x)
    if isinstance(x, int):
        return str(x) if abs(x) < 10 ** 15 else f"{x:.6e}"
    if x == x and abs(x) < 1e15 and float(x).is_integer():
        return str(int(x))
    return repr(float(x))


def did_you_mean(word, known) -> str:
    """`` (did you mean 'x'?)`` naming the closest of ``known`` to ``word``, or ``""``."""
    near = difflib.get_close_matches(str(word), [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean '{near[0]}'?)" if near else ""


class InputError(ValueError):
    """Bad input from the user (a file, a key, a value, an option): the command
    line prints the message as one line and exits with 2. ``key`` names what is
    blamed when the subclass knows it."""

    key: str = ""


class ScenarioError(InputError):
    """A malformed scenario; ``key`` is the dotted name of the offending key."""

    def __init__(self, key: str, message: str):
        key = shown(key)
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key
        self.detail = message
