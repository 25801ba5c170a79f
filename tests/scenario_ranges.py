"""Scenarios whose values lie inside their documented ranges, as hypothesis
strategies, for the property test (tests/test_scenario_ranges.py) and the
longer re-fuzz (scripts/fuzz_inputs.py ``--ranges``).

The ranges are read from the schema (:mod:`models.scenario.schema`), never
copied: every numeric key (``float``, ``int``, ``range``, ``irange``), the
keys with choices and the booleans, of every table, the current's kinds and
the explicit vortices and obstacles. A value is drawn at an end of its range
(the ends are allowed values), on a log scale across it (tiny core radii,
huge strengths) or anywhere in it; an unbounded end stands for any finite
64-bit value. A case is a small base world with one to three keys set so;
whatever the program does with it, it must answer within bounds: exit 0, 1
or 2 (one line naming the key), within the memory limit and the planner's
wall-clock cap plus its set-up.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from fuzz_cases import BASE_SCENARIO, to_toml
from hypothesis import strategies as st

from models.scenario.schema import OBSTACLE_KEYS, VORTEX_KEYS, Key, schema_tables

__all__ = ["RANGED_KEYS", "in_range", "ranged_docs", "ranged_texts", "WCOFS", "NETCDF_BASE"]

#: the ROMS file that ships with the tests (the netcdf kind's keys are drawn with it)
WCOFS = Path(__file__).resolve().parent / "data" / "ocean" / "WCOFS_subset.nc"

#: a small world inside the file's coverage (off Newport, Oregon)
NETCDF_BASE = {
    "seed": 3,
    "area": {"x": [0.0, 12000.0], "y": [0.0, 12000.0], "depth": [0.0, 10.0], "origin_lat": 44.2,
             "origin_lon": -124.6},
    "current": {"kind": "netcdf", "path": str(WCOFS), "start_time": "2024-10-17T01:00"},
    "network": {"waypoints": 5, "tasks": 3, "weight_range": [2, 5]},
    "mission": {"time_budget_s": 4000.0},
    "planners": {"route": "greedy", "path": "straight", "route_budget_s": 0.2, "path_budget_s": 0.2},
    "leg": {"start": [1000.0, 1000.0, 2.0], "goal": [9000.0, 8000.0, 2.0]},
}

_DRAWN_KINDS = ("float", "int", "range", "irange", "bool")
#: what an open end of a range stands for: any finite value TOML carries
_OPEN_FLOAT, _OPEN_INT = 1e300, 2 ** 63 - 1


def _ranged(spec: Key) -> bool:
    return spec.kind in _DRAWN_KINDS or (spec.kind == "str" and bool(spec.choices))


def _ranged_keys() -> list[tuple[str, str, Key, str]]:
    """(table, key, spec, current kind or "") of every key with a documented range or choices."""
    out = []
    for table, rows in schema_tables():
        for key, spec, kind in rows:
            if table in ("current.vortices[]", "obstacles[]"):
                continue  # drawn as whole entries
            if _ranged(spec) and not (table == "current" and key == "kind"):
                out.append((table, key, spec, kind))
    return out


RANGED_KEYS = _ranged_keys()


def _number(lo, hi, integer: bool):
    """A number in [lo, hi] (open ends: any finite value), biased to the ends and spread on a log scale."""
    if integer:
        lo = -_OPEN_INT if lo is None else int(lo)
        hi = _OPEN_INT if hi is None else int(hi)
        return st.one_of(st.sampled_from([lo, hi]), st.integers(lo, hi),
                         st.integers(0, 18).map(lambda e: min(max(lo, 10 ** e), hi)))
    lo = -_OPEN_FLOAT if lo is None else float(lo)
    hi = _OPEN_FLOAT if hi is None else float(hi)
    edges = st.sampled_from([lo, hi, min(max(0.0, lo), hi)])
    return st.one_of(edges, st.floats(lo, hi, allow_nan=False, allow_infinity=False), _log_spread(lo, hi))


def _log_spread(lo: float, hi: float):
    """Values spread over the decades between lo and hi (both signs where the range has them)."""
    top = max(abs(lo), abs(hi))
    if top == 0:
        return st.just(0.0)
    small = max(min((abs(v) for v in (lo, hi) if v != 0), default=top), 1e-12)
    if lo < 0 < hi:
        small = 1e-6 * top
    a, b = math.log10(small), math.log10(top)

    def place(args):
        e, negative = args
        v = 10.0 ** e * (-1.0 if negative else 1.0)
        return min(max(v, lo), hi)

    return st.tuples(st.floats(a, b), st.booleans() if lo < 0 else st.just(False)).map(place)


def in_range(spec: Key):
    """A value of ``spec``'s kind inside its documented range or choices."""
    if spec.choices:
        return st.sampled_from(list(spec.choices))
    if spec.kind == "bool":
        return st.booleans()
    if spec.kind in ("float", "int"):
        return _number(spec.lo, spec.hi, spec.kind == "int")
    pair = st.lists(_number(spec.lo, spec.hi, spec.kind == "irange"), min_size=2, max_size=2).map(sorted)
    return pair.filter(lambda p: p[0] < p[1]) if spec.strict else pair


@st.composite
def _entry(draw, keys: dict) -> dict:
    """One explicit vortex or obstacle, every numeric key drawn in its range."""
    return {k: draw(in_range(spec)) for k, spec in keys.items() if spec.kind in _DRAWN_KINDS}


@st.composite
def ranged_docs(draw) -> dict:
    """A scenario dict: a small world (open water, or the shipped ROMS file's)
    with one to three keys set to values inside their documented ranges."""
    keys = RANGED_KEYS
    table, key, spec, kind = draw(st.sampled_from(keys + [("current.vortices[]", "", None, "lamb"),
                                                          ("obstacles[]", "", None, "")] * 8))
    netcdf = kind == "netcdf" or draw(st.integers(0, 7)) == 0
    doc = json.loads(json.dumps(NETCDF_BASE if netcdf else BASE_SCENARIO))
    chosen = [(table, key, spec, kind)] + [draw(st.sampled_from(keys)) for _ in range(draw(st.integers(0, 2)))]
    for table, key, spec, kind in chosen:
        if kind and kind != doc["current"]["kind"]:
            if kind == "netcdf" or doc["current"]["kind"] == "netcdf":
                continue  # keep the world's file (or its absence)
            doc["current"] = {"kind": kind}
        if table == "current.vortices[]":
            doc["current"]["vortices"] = [draw(_entry(VORTEX_KEYS))]
        elif table == "obstacles[]":
            doc["obstacles"] = [draw(_entry(OBSTACLE_KEYS))]
        elif table == "":
            doc[key] = draw(in_range(spec))
        else:
            doc.setdefault(table, {})[key] = draw(in_range(spec))
    return doc


def ranged_texts():
    """TOML text of :func:`ranged_docs`."""
    return ranged_docs().map(to_toml)
