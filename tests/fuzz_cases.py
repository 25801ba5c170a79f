"""Generators of odd inputs for the fuzz tests (tests/test_input_fuzz.py) and
the longer re-fuzz (scripts/fuzz_inputs.py): scenario files and route
instance files, as hypothesis strategies.

A scenario case is a small valid scenario with a few keys replaced by odd
values (wrong types, NaN, huge and tiny numbers, long strings, deep nesting,
unknown and misspelled keys) or its text cut and garbled; an instance case is
a small valid OPLib or classic file with lines dropped, doubled or garbled.
What the command line must do with any of them: exit 0 or 1 with a result,
or exit 2 with one line naming the key (or the file) — never 3, never a
traceback.

``planner_specs(kind)`` is the hook for planner specs: today the cheap specs
the fuzz runs with; extend it with odd specs once the registry range-checks
parameters.
"""
from __future__ import annotations

import json
import math
import re

from hypothesis import strategies as st

from models.scenario.schema import CURRENT_KINDS, SCHEMA, schema_keys

# --------------------------------------------------------------------------- TOML text


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False).replace("\x7f", "\\u007f")


def to_toml(doc: dict) -> str:
    """TOML text of a scenario dict: scalars first, then one [table] per dict
    (values inline), arrays of tables as inline arrays."""
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{_toml_key(k)}]")
            lines += [f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- scenarios

#: a small, fast valid scenario the mutations start from (open water, 6 waypoints)
BASE_SCENARIO = {
    "base": "none",
    "seed": 3,
    "area": {"x": [0.0, 4000.0], "y": [0.0, 4000.0], "depth": [0.0, 50.0]},
    "current": {"kind": "uniform", "u": 0.3, "v": -0.2},
    "network": {"waypoints": 6, "tasks": 4, "weight_range": [2, 5]},
    "mission": {"time_budget_s": 4000.0},
    "planners": {"route": "greedy", "path": "straight", "route_budget_s": 0.2, "path_budget_s": 0.2},
    "leg": {"start": [100.0, 100.0, 10.0], "goal": [3000.0, 2500.0, 10.0]},
}

#: bases that reach the other builders: coast, obstacles, Lamb vortices, bathymetry, explicit waypoints
EXTRA_BASES = [
    {"area": {"origin_lat": -35.10, "origin_lon": 138.42, "x": [0.0, 6000.0], "y": [0.0, 6000.0]},
     "coast": {"source": "gulf-st-vincent", "resolution_m": 100.0},
     "network": {"waypoints": 5, "tasks": 3}, "planners": {"route": "greedy", "path": "straight"},
     "leg": {"start": [5000.0, 1000.0, 10.0], "goal": [5500.0, 5000.0, 10.0]}},
    {"current": {"kind": "lamb", "n_vortices": [2, 3], "evolve": True, "update_rate": 6.0},
     "random_obstacles": {"count": 3, "moving_fraction": 0.5},
     "obstacles": [{"x": 2000.0, "y": 5000.0, "radius": 100.0}],
     "network": {"waypoints": 5, "tasks": 3}, "planners": {"route": "greedy", "path": "straight"}},
    {"bathymetry": {"source": "synthetic", "kind": "seamount", "deep_m": 80.0, "resolution_m": 200.0},
     "network": {"positions": [[100.0, 100.0, 10.0], [3000.0, 200.0, 20.0], [1500.0, 2500.0, 15.0]],
                 "task_edges": [[1, 2, 4], [2, 3, 2]]},
     "planners": {"route": "greedy", "path": "straight"}},
]

_ODD_NUMBERS = [0, -1, 1, 2, 3, 7, 10 ** 6, 2 ** 62, -(2 ** 62), 0.0, -0.0, 0.5, -0.5, 1e-300, 1e-3, 1e300,
                1e308, -1e308, 1e12, float("nan"), float("inf"), float("-inf"), 299, 300, 301, 1.0, 2.5]


def _odd_strings():
    return st.one_of(st.sampled_from(["", " ", "none", "lamb", "gulf-st-vincent", "image:", "image:nothing.png",
                                      "image:/dev/null", "aco", "greedy", "straight", "firefly", "aco>", ">aco",
                                      "aco:ants=", "x" * 300, "nan", "2026-13-45", "2026-03-01T00:00",
                                      "../../../etc/passwd", "/proc/self/mem", "\u00e9\u00e8\u4e2d"]),
                     st.text(max_size=30))


def _leaf():
    return st.one_of(st.sampled_from(_ODD_NUMBERS), st.booleans(), _odd_strings(),
                     st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2 ** 63), 2 ** 63 - 1))


def odd_values():
    """Any TOML value, biased to the edges: numbers at and beyond the limits,
    wrong types, pairs in the wrong order, nested arrays and tables."""
    nested = st.recursive(_leaf(), lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                          st.dictionaries(st.sampled_from(["x", "y", "z", "radius",
                                                                                           "strength", "a"]),
                                                                          inner, max_size=3)), max_leaves=8)
    pairs = st.lists(st.sampled_from(_ODD_NUMBERS), min_size=0, max_size=4)
    deep = st.integers(30, 600).map(lambda n: _deep(n))
    return st.one_of(_leaf(), pairs, nested, deep)


def _deep(n: int):
    v: object = 1
    for _ in range(n):
        v = [v]
    return v


def _all_key_paths() -> list[tuple[str, str]]:
    """(table, key) of every known key (current kinds included), and a few unknown ones."""
    paths = [(t, k) for t, keys in SCHEMA.items() for k in keys]
    paths += [("current", k) for kind in CURRENT_KINDS.values() for k in kind] + [("current", "kind")]
    paths += [("forecast", "kind"), ("", "seed"), ("", "bogus"), ("current", "knd"), ("area", "xx"),
              ("obstacles", ""), ("network", "way_points")]
    return paths


_KEY_PATHS = _all_key_paths()


def _spec_of(table: str, key: str):
    if table in ("current", "forecast"):
        for keys in ({"kind": None}, *CURRENT_KINDS.values()):
            if key in keys:
                return keys[key]
        return None
    return SCHEMA.get(table, {}).get(key)


def allowed_values(spec):
    """Values inside a key's own range, biased to its ends (allowed extremes)."""
    if spec is None:
        return odd_values()
    if spec.choices:
        return st.sampled_from(list(spec.choices))
    lo = -1e6 if spec.lo is None else spec.lo
    hi = 1e6 if spec.hi is None else spec.hi
    if spec.kind == "float":
        return st.one_of(st.sampled_from([lo, hi, (lo + hi) / 2, min(lo + 1e-6, hi)]), st.floats(lo, hi))
    if spec.kind == "int":
        return st.one_of(st.sampled_from([int(lo), int(hi)]), st.integers(int(lo), int(hi)))
    if spec.kind in ("range", "irange"):
        num = st.integers(int(lo), int(hi)) if spec.kind == "irange" else st.floats(lo, hi)
        return st.lists(num, min_size=2, max_size=2).map(sorted)
    if spec.kind == "bool":
        return st.booleans()
    return odd_values()


@st.composite
def scenario_docs(draw):
    """A scenario dict: a base with 1-4 keys replaced by odd values, or by
    allowed values at the ends of their ranges."""
    base = draw(st.sampled_from([BASE_SCENARIO] + EXTRA_BASES))
    doc = {"base": "none", **json.loads(json.dumps(base))}  # deep copy; every base is an open-water world
    for _ in range(draw(st.sampled_from([1, 1, 1, 2, 2, 3, 4]))):
        table, key = draw(st.sampled_from(_KEY_PATHS))
        odd = draw(st.integers(0, 2)) == 0  # a third odd values, two thirds allowed extremes
        value = draw(odd_values() if odd else allowed_values(_spec_of(table, key)))
        if table == "obstacles" or (table == "" and key == "bogus" and draw(st.booleans())):
            doc["obstacles"] = value
        elif not table:
            doc[key] = value
        else:
            t = doc.setdefault(table, {})
            if not isinstance(t, dict):
                continue
            if draw(st.integers(0, 9)) == 0:
                doc[table] = value  # the whole table replaced
            else:
                t[key] = value
    return doc


@st.composite
def scenario_texts(draw):
    """Scenario file text: a mutated scenario, or a valid one cut or garbled."""
    doc = draw(scenario_docs())
    text = to_toml(doc)
    how = draw(st.integers(0, 9))
    if how == 0:  # cut anywhere
        text = text[:draw(st.integers(0, len(text)))]
    elif how == 1:  # a garbled character
        i = draw(st.integers(0, max(len(text) - 1, 0)))
        text = text[:i] + draw(st.sampled_from(["[", "]", "=", "\"", "{", "\n", "#", "\x00", "é"])) + text[i + 1:]
    return text


# --------------------------------------------------------------------------- instances

OPLIB_BASE = """NAME: fuzz5
TYPE: OP
COMMENT: a small instance for the fuzz tests
DIMENSION: 5
COST_LIMIT : 30
EDGE_WEIGHT_TYPE: EUC_2D
NODE_COORD_SECTION
1 0 0
2 10 0
3 10 10
4 0 10
5 5 5
NODE_SCORE_SECTION
1 0
2 3
3 5
4 2
5 4
DEPOT_SECTION
1
-1
EOF
"""

OPLIB_EXPLICIT = """NAME: fuzz4x
TYPE: OP
DIMENSION: 4
COST_LIMIT : 12
EDGE_WEIGHT_TYPE: EXPLICIT
EDGE_WEIGHT_FORMAT: UPPER_ROW
EDGE_WEIGHT_SECTION
3 4 5
2 6
3
NODE_SCORE_SECTION
1 0
2 1
3 2
4 3
DEPOT_SECTION
1
-1
EOF
"""

CLASSIC_BASE = "20 1\n0 0 0\n10 10 0\n3 4 5\n6 2 7\n8 8 3\n"

_ODD_TOKENS = ["0", "-1", "1", "2", "5", "99", "nan", "inf", "-inf", "1e400", "abc", "", "1.5", "-0",
               "2147483648", "10000", "EOF", "-1", ":", "DIMENSION", "COST_LIMIT :", "NODE_SCORE_SECTION",
               "DEPOT_SECTION", "EDGE_WEIGHT_TYPE: GEO", "EDGE_WEIGHT_TYPE: EUC_3D", "EDGE_WEIGHT_TYPE: XRAY",
               "EDGE_WEIGHT_FORMAT: FULL_MATRIX", "NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION"]


@st.composite
def instance_files(draw):
    """(suffix, text) of a route instance: a small valid file with lines
    dropped, doubled, cut or tokens replaced."""
    suffix, text = draw(st.sampled_from([(".oplib", OPLIB_BASE), (".oplib", OPLIB_EXPLICIT), (".txt", CLASSIC_BASE)]))
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        how = draw(st.integers(0, 4))
        if how == 0:
            del lines[i]
        elif how == 1:
            lines.insert(i, lines[i])
        elif how == 2:  # one token replaced
            toks = lines[i].split() or [""]
            toks[draw(st.integers(0, len(toks) - 1))] = draw(st.sampled_from(_ODD_TOKENS))
            lines[i] = " ".join(toks)
        elif how == 3:
            lines.insert(i, draw(st.sampled_from(_ODD_TOKENS)))
        else:
            lines = lines[:i]
    body = "\n".join(lines)
    if draw(st.integers(0, 7)) == 0:
        body = body[:draw(st.integers(0, len(body)))]
    return suffix, body + "\n"


# --------------------------------------------------------------------------- planners


def planner_specs(kind: str):
    """Planner specs the fuzz runs with (the hook for fuzzing specs: add odd
    ones here once the registry range-checks parameters)."""
    return st.sampled_from(["greedy"] if kind == "route" else ["straight"])


# --------------------------------------------------------------------------- the verdict

#: what may stand before the first ': ' of an exit-2 message
_KNOWN_HEADS = {k.split("[")[0] for k in schema_keys()} | set(SCHEMA) | {"current", "forecast", "obstacles", "seed",
                                                                         "leg", "instance", "--out"}


def names_a_key(message: str, path: str, text: str = "") -> bool:
    """Whether an exit-2 message names a scenario key (or table), an option,
    the input file, or a key of the input ``text`` (an unknown one)."""
    if path in message:
        return True
    head = message.split(": ", 1)[0]
    plain = re.sub(r"\[\d+\]", "", head)
    return (plain in _KNOWN_HEADS or plain.split(".")[0] in _KNOWN_HEADS
            or bool(text and head.split(".")[-1].strip("'\"") in text))
