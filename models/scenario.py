"""The scenario file (TOML): load, validate, build the world and the mission.

Every key has a sane default, so an empty file is a valid scenario; the
embedded default (``models/data/default_scenario.toml``) is the paper's
setting: Gulf St Vincent coastline, 50 waypoints, 10 800 s, 3 to 6 evolving
Lamb vortices, static and moving obstacles.

Unknown keys, wrong types and out-of-range values raise :class:`ScenarioError`
naming the key (``current.u``); so do a start or goal on land, and sizes that
would not fit in memory (:mod:`models.limits`).

The schema below (:data:`_SCHEMA` and the tables next to it) is the one
source of truth: every key with its type, unit, default, range or choices and
meaning. ``docs/scenario.md`` is generated from it
(``python -m models.scenario --reference docs/scenario.md``); read that for
the complete reference.

Tables: top level ``seed``; ``[area]``, ``[vehicle]``, ``[current]`` (the
truth) and optional ``[forecast]`` (what planners believe), ``[[obstacles]]``,
``[random_obstacles]``, ``[coast]``, ``[bathymetry]``, ``[network]``,
``[mission]``, ``[planners]``, ``[leg]`` (what ``synchron path`` plans).
"""
from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import ScenarioError, shown

__all__ = ["Scenario", "ScenarioError", "load_scenario", "default_scenario", "DEFAULT_SCENARIO_NAME",
           "MAX_WAYPOINTS", "MAX_WORLD_UPDATES", "AREA_LIMIT_M", "reference_markdown"]

DEFAULT_SCENARIO_NAME = "default_scenario.toml"

#: the most waypoints a network may have: the edge estimates grow as n^2
#: (about 10 kB and 30 us of travel-time law per directed edge, plus water
#: routes around land), so 300 waypoints (89 700 edges) already take ~1 GB
MAX_WAYPOINTS = 300
#: the most world updates (current updates, sonar sweeps, each one a LOP-P
#: re-plan) a mission may have over its time budget
MAX_WORLD_UPDATES = 1000
#: |x|, |y| of the operating area (m): the transverse Mercator local frame is
#: true to about 1 % within 1000 km of its origin
AREA_LIMIT_M = 1e6
#: random obstacles: give up after this many draws in a row that do not fit
_MAX_PLACEMENT_MISSES = 20_000
def _short(value) -> str:
    """``repr(value)``, cut to about 80 characters."""
    try:
        text = repr(value)
    except RecursionError:
        text = f"<a {type(value).__name__} nested too deeply>"
    return shown(text)


# --------------------------------------------------------------------------- schema

@dataclass(frozen=True)
class _Key:
    """One scenario key: ``kind`` (``int`` ``float`` ``bool`` ``str`` ``range``
    (a [min, max] pair of numbers) ``irange`` (of integers) ``vec3`` ``list``
    ``ref`` (a waypoint number or name) ``paths`` (a file path or a list of
    them) ``spec:route`` / ``spec:path`` (a planner spec)), its default, the allowed range ``lo``..``hi`` or
    ``choices``, its ``unit`` and a one-line ``doc`` (for docs/scenario.md).
    ``strict``: a range's min must be below its max."""

    kind: str
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None
    unit: str = ""
    doc: str = ""
    strict: bool = False


def _num(default, lo=None, hi=None, unit="", doc=""):
    return _Key("float", default, lo, hi, unit=unit, doc=doc)


def _int(default, lo=None, hi=None, unit="", doc=""):
    return _Key("int", default, lo, hi, unit=unit, doc=doc)


def _rng(default, lo=None, hi=None, unit="", doc="", strict=False):
    return _Key("range", default, lo, hi, unit=unit, doc=doc, strict=strict)


def _str(default, choices=None, doc=""):
    return _Key("str", default, choices=choices, doc=doc)


_CURRENT_COMMON = {"kind": _str("none", ("none", "uniform", "shear", "lamb", "netcdf"),
                                "the current model; each kind has its own keys below")}
_CURRENT_KINDS = {
    "none": {},
    "uniform": {"u": _num(0.0, -20, 20, "m/s", "eastward current"),
                "v": _num(0.0, -20, 20, "m/s", "northward current"),
                "w": _num(0.0, -20, 20, "m/s", "vertical current (positive down)")},
    "shear": {"a": _num(5e-4, -1, 1, "1/s", "shear rate: u = a y, v = w = 0")},
    "lamb": {
        "vortices": _Key("list", None, doc="explicit Lamb-Oseen vortices, an array of tables {x, y, strength, "
                                           "radius} (see the vortex keys); without it vortices are drawn at random"),
        "n_vortices": _Key("irange", [3, 6], 1, 100, doc="random draw: how many vortices, [min, max]"),
        "radius_range": _rng([300.0, 1500.0], 1.0, 1e6, "m", "random draw: core radius range"),
        "max_speed": _num(1.2, 0.0, 20.0, "m/s", "random draw: the field's largest horizontal speed"),
        "gamma": _num(0.0, 0.0, 10.0, "", "scale of the vertical component w (0: horizontal flow)"),
        "update_rate": _num(3.0, 0.0, 3600.0, "1/h", "evolving field: random-walk steps per hour (eq. 7)"),
        "evolve": _Key("bool", False, doc="whether the field changes in time"),
        "depth_variation": _num(0.0, 0.0, 5.0, "", "how much the pattern changes from one depth layer to the next "
                                                   "(0: the same field at every depth)"),
        "n_layers": _int(5, 1, 100, "", "depth layers over area.depth (velocities blend linearly between them)"),
        "centre_step_m": _num(100.0, 0.0, 1e5, "m", "evolving field: standard deviation of a centre step per axis"),
        "radius_step_m": _num(20.0, 0.0, 1e5, "m", "evolving field: standard deviation of a radius step"),
        "strength_step": _num(0.05, 0.0, 10.0, "", "evolving field: standard deviation of a strength step, "
                                                   "as a fraction of the initial strength"),
        "seed": _int(-1, -1, None, "", "seed of the vortices and their evolution (-1: the scenario's seed)"),
    },
    "netcdf": {"path": _Key("paths", "", doc="the NetCDF file, or a list of files and glob patterns (relative to "
                                             "the scenario file's folder; one file per day is joined along time; an "
                                             "ensemble dimension gives the members' mean); required unless members "
                                             "is given"),
               "members": _Key("paths", "", doc="a forecast ensemble, one file per member: a list of files or glob "
                                                "patterns (member order: as listed, each pattern sorted by name); "
                                                "the field is the members' mean (docs/ocean-models.md)"),
               "grid": _str("", doc="a separate grid file (ROMS/CROCO croco_grd.nc-like: coordinates, angle, mask_*, "
                                    "h) used with the files' velocities; its dimensions must be theirs by name and "
                                    "size"),
               "u_var": _str("", doc="eastward velocity variable (default: found by CF standard name)"),
               "v_var": _str("", doc="northward velocity variable (default: found by CF standard name)"),
               "w_var": _str("", doc="vertical velocity variable (default: none, or found by CF standard name)"),
               "components": _str("auto", ("auto", "east-north", "grid"),
                                  "whether u, v are east/north or along the grid's axes (auto: judged from the "
                                  "names); see models.netcdf"),
               "start_time": _str("", doc="mission time 0: an ISO 8601 time of the file, or an offset from its "
                                          "first time such as \"6 h\" (default: its first time); for a file whose "
                                          "time has no reference date, a date is that of its time 0"),
               "margin_m": _num(2000.0, 0.0, 1e6, "m", "the file is read this far around the area"),
               "resolution_m": _num(0.0, 0.0, 1e5, "m", "regridding resolution (0: automatic, fine enough to keep "
                                                           "the file's values at its nodes within 1 % of its largest "
                                                           "speed)")},
}
_VORTEX_KEYS = {"x": _num(None, unit="m", doc="centre, east; required"),
                "y": _num(None, unit="m", doc="centre, north; required"),
                "strength": _num(None, -1e9, 1e9, "m^2/s", "circulation (positive: counter-clockwise); required"),
                "radius": _num(None, 1e-3, 1e7, "m", "core radius; required")}

_SCHEMA = {
    "area": {
        "x": _rng([0.0, 10000.0], -AREA_LIMIT_M, AREA_LIMIT_M, "m", "east extent of the operating area in the local "
                                                                    "frame (x east of the origin)", strict=True),
        "y": _rng([0.0, 10000.0], -AREA_LIMIT_M, AREA_LIMIT_M, "m", "north extent of the operating area (y north "
                                                                    "of the origin)", strict=True),
        "depth": _rng([0.0, 100.0], 0.0, 11000.0, "m", "depth band of the area, positive down (also the vehicle's "
                                                       "band unless vehicle.depth is given)"),
        "origin_lat": _num(-34.95, -89.0, 89.0, "deg", "latitude of the local frame's origin (x = y = 0)"),
        "origin_lon": _num(138.25, -180.0, 360.0, "deg", "longitude of the local frame's origin")},
    "vehicle": {
        "speed": _num(2.5, 0.1, 50.0, "m/s", "speed through the water V (the slowest AUVs and gliders make "
                                               "about 0.2 m/s)"),
        "max_yaw_rate_deg_s": _num(10.0, 1e-3, 360.0, "deg/s", "largest turn rate"),
        "max_pitch_deg": _num(20.0, 1e-3, 90.0, "deg", "largest pitch angle (climb or dive)"),
        "depth": _rng(None, 0.0, 11000.0, "m", "depth band the vehicle may use, positive down (default: area.depth)")},
    "random_obstacles": {
        "count": _int(0, 0, 1000, "", "obstacles scattered over the area, away from the waypoints and land"),
        "moving_fraction": _num(0.0, 0.0, 1.0, "", "share of them that drift with the current"),
        "radius_range": _rng([40.0, 150.0], 0.1, 1e5, "m", "radius range of the spheres"),
        "sigma_fraction": _num(0.1, 0.0, 10.0, "", "position uncertainty sigma as a fraction of the radius"),
        "keep_clear_m": _num(200.0, 0.0, 1e5, "m", "smallest gap between an obstacle and a waypoint")},
    "coast": {
        "source": _str("none", doc="land: none | gulf-st-vincent (the shipped GSHHG coastline, lon 137.5-138.7 E, "
                                   "lat 34.4-35.8 S) | image:PATH (an RGB map stretched over the area) | "
                                   "current-mask (the land/sea mask of the netcdf current's file)"),
        "resolution_m": _num(20.0, 1.0, 1000.0, "m", "cell size of the land raster (memory grows as 1/resolution^2)")},
    "bathymetry": {
        "source": _str("none", ("none", "netcdf", "geotiff", "synthetic", "current-file"),
                       "the sea floor (current-file: the netcdf current's own h / deptho ...)"),
        "path": _str("", doc="netcdf / geotiff: the file (relative to the scenario file's folder)"),
        "var": _str("", doc="netcdf, current-file: the elevation or depth variable (default: found by name)"),
        "band": _int(0, 0, 1000, "", "geotiff: the band to read"),
        "positive": _str("up", ("up", "down"), "geotiff: whether the values are elevations (up) or depths (down)"),
        "kind": _str("slope", ("slope", "seamount", "flat"), "synthetic: the shape of the floor"),
        "shallow_m": _num(20.0, -1e4, 1.1e4, "m", "synthetic slope: depth at the west edge (not deeper than deep_m)"),
        "deep_m": _num(200.0, -1e4, 1.1e4, "m", "synthetic: depth at the east edge (slope), of the floor (seamount, "
                                                "flat)"),
        "resolution_m": _num(0.0, 0.0, 1e5, "m", "grid spacing (0: automatic; otherwise at least 1 m)"),
        "clearance_m": _num(10.0, 0.0, 1e4, "m", "height kept above the sea floor")},
    "network": {
        "waypoints": _int(50, 2, MAX_WAYPOINTS, "", "random network: number of waypoints (eq. 1)"),
        "tasks": _int(30, 0, None, "", "random network: edges that carry a task (at most n (n - 1) / 2)"),
        "weight_range": _Key("irange", [2, 10], 0, 1000000, doc="random network: integer task weights, [min, max]"),
        "clearance_m": _num(100.0, 0.0, 1e5, "m", "random network: smallest distance from a waypoint to land"),
        "near_land_fraction": _num(0.0, 0.0, 1.0, "", "random network: share of the waypoints (rounded up) drawn "
                                                      "within near_land_m of land, still at least clearance_m "
                                                      "from it (ignored without land)"),
        "near_land_m": _num(1000.0, 1.0, 1e5, "m", "random network: what near_land_fraction counts as near land"),
        "waypoints_file": _str("", doc="survey: waypoints in lat/lon (CSV or GeoJSON), instead of a random network"),
        "tasks_file": _str("", doc="survey: tasks between the waypoints of waypoints_file (CSV)"),
        "positions": _Key("list", None, unit="m", doc="explicit waypoints [[x, y, z], ...] in the local frame, "
                                                      "instead of a random network"),
        "task_edges": _Key("list", None, doc="with positions: tasks [[from, to, weight], ...] (1-based waypoint "
                                             "numbers; weight in [0, 1e6])")},
    "mission": {
        "start": _Key("ref", 1, doc="start waypoint: a 1-based number, or a name from the survey file"),
        "end": _Key("ref", -1, doc="destination waypoint: a 1-based number or a survey name (default: the last)"),
        "time_budget_s": _num(10800.0, 0.0, 1e8, "s", "battery time of the mission"),
        "observation_noise": _num(0.1, 0.0, 10.0, "", "relative error of the current the vehicle measures "
                                                      "(without [forecast])"),
        "hold_s": _num(60.0, 1.0, 3600.0, "s", "safe fallback: when LOP-P finds no valid path the vehicle holds "
                                               "(or steps away from danger) this long, then re-plans"),
        "reserve_fraction": _num(0.03, 0.0, 0.9, "", "battery guard: the smallest share of the remaining time kept "
                                                    "in reserve; the guard learns a larger one from the legs' "
                                                    "overruns (T_path / T_eps)"),
        "reserve_quantile": _num(0.9, 0.5, 1.0, "", "battery guard: the quantile of the observed T_path / T_eps "
                                                   "ratios the reserve covers"),
        "overrun_tolerance_s": _num(0.0, 0.0, 1e6, "s", "a leg may overrun its expected time by this before "
                                                        "TOM-P re-plans")},
    "sonar": {
        "range_m": _num(450.0, 1.0, 1e5, "m", "range of the forward-looking sonar (Teledyne BlueView M450-130: "
                                              "450 m)"),
        "fov_deg": _num(130.0, 1.0, 360.0, "deg", "horizontal field of view, centred on the track (M450-130: "
                                                  "130 deg; 360: all round)"),
        "sweep_period_s": _num(10.0, 0.5, 3600.0, "s", "time between two simulated sweeps along a leg (the real "
                                                       "sonar pings at up to 15 Hz; 10 s is 25 m of travel at "
                                                       "2.5 m/s)"),
        "sigma_m": _num(5.0, 0.0, 1e4, "m", "position noise (standard deviation per horizontal axis) of a "
                                            "sonar contact")},
    "planners": {
        "route": _Key("spec:route", "aco", doc="route planner spec (TOM-P), e.g. aco, milp, greedy or aco>milp; "
                                               "see synchron planners"),
        "path": _Key("spec:path", "firefly", doc="path planner spec (LOP-P), e.g. firefly or firefly>casadi"),
        "budget": _str("work", ("work", "wall"), "work: planners run their work budgets (deterministic) under the "
                                                 "caps; wall: real time, the deadlines rule"),
        "route_budget_s": _num(5.0, 1e-3, 1e5, "s", "budget = wall: deadline of one route planner call"),
        "path_budget_s": _num(3.0, 1e-3, 1e5, "s", "budget = wall: deadline of one path planner call"),
        "route_cap_s": _num(60.0, 1e-3, 1e5, "s", "budget = work: wall-clock safety cap of one route planner call"),
        "path_cap_s": _num(30.0, 1e-3, 1e5, "s", "budget = work: wall-clock safety cap of one path planner call"),
        "replan_every_s": _num(0.0, 0.0, 1e6, "s", "period of the world updates (sonar sweep and LOP-P re-plan); "
                                                   "0: the current's update period, or 600 s when anything moves")},
    "leg": {
        "start": _Key("vec3", [0.0, 0.0, 10.0], unit="m", doc="synchron path: start (x, y, z)"),
        "goal": _Key("vec3", [3000.0, 0.0, 10.0], unit="m", doc="synchron path: goal (x, y, z)"),
        "start_time": _num(0.0, 0.0, 1e9, "s", "synchron path: mission time at the start"),
        "start_velocity": _Key("vec3", [0.0, 0.0, 0.0], unit="m/s",
                               doc="synchron path: the vehicle's ground velocity at the start when the leg is "
                                   "planned on the move (the turn from its heading is judged); [0, 0, 0]: at "
                                   "rest, any heading"),
        "start_run": _num(1e6, 1e-3, 1e9, "m", "synchron path: the straight run flown on that heading before "
                                              "the start")},
}
_OBSTACLE_KEYS = {"x": _num(None, unit="m", doc="centre, east; required"),
                  "y": _num(None, unit="m", doc="centre, north; required"),
                  "z": _num(10.0, 0.0, 11000.0, "m", "centre depth, positive down"),
                  "radius": _num(None, 0.0, 1e6, "m", "radius of the sphere; required"),
                  "sigma": _num(0.0, 0.0, 1e6, "m", "position uncertainty (standard deviation)"),
                  "moving": _Key("bool", False, doc="whether it drifts with the current")}
_TOP = {"seed": _int(7, 0, None, "", "root seed: the random network, obstacles, vortices and noise")}

#: what each table is, for the reference
_TABLE_DOCS = {
    "": "Top-level keys.",
    "area": "The operating area, a box in the local frame (transverse Mercator centred on the origin).",
    "vehicle": "The AUV.",
    "current": "The true current. `kind` selects the model; only that kind's keys are allowed.",
    "forecast": "Optional: the current the planners believe (same keys as `[current]`); without it they see the "
                "truth measured with `mission.observation_noise`.",
    "current.vortices[]": "`kind = \"lamb\"`: one explicit vortex (`[[current.vortices]]` or an inline table).",
    "obstacles[]": "One known spherical obstacle (an array of tables).",
    "random_obstacles": "Obstacles drawn at random (seeded).",
    "coast": "Land.",
    "bathymetry": "The sea floor.",
    "network": "The operation network: a random one (eq. 1), explicit `positions`, or a survey file.",
    "mission": "The mission TOM-P and LOP-P fly.",
    "sonar": "The simulated forward-looking sonar that sweeps along every leg: obstacles it sees are measured "
             "afresh; one newly seen, or found outside its believed uncertainty, that comes too close to the rest "
             "of the path triggers an immediate LOP-P re-plan.",
    "planners": "Which planners, and their budgets.",
    "leg": "The single leg `synchron path` plans.",
}


def _suggest(word: str, known) -> str:
    near = difflib.get_close_matches(str(word), [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean '{near[0]}'?)" if near else ""


def _check(key: str, spec: _Key, v):
    """Validate one value against its spec; returns the normalised value."""
    def bad(msg):
        raise ScenarioError(key, msg)

    def number(x, what="a number"):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            bad(f"must be {what}, got {_short(x)}")
        x = float(x)
        if not math.isfinite(x):
            bad("must be finite (got NaN or infinity)")
        return x

    def integer(x):
        if isinstance(x, bool) or not isinstance(x, int):
            bad(f"must be integers, got {_short(x)}")
        return x

    def in_range(x):
        if spec.lo is not None and x < spec.lo:
            bad(f"must be >= {spec.lo:g}, got {x:g}")
        if spec.hi is not None and x > spec.hi:
            bad(f"must be <= {spec.hi:g}, got {x:g}")
        return x

    def pair(v, what):
        if not isinstance(v, list) or len(v) != 2:
            bad(f"must be a [min, max] pair of {what}, got {_short(v)}")

    k = spec.kind
    if k == "float":
        return in_range(number(v))
    if k == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            bad(f"must be an integer, got {_short(v)}")
        return int(in_range(v))
    if k == "bool":
        if not isinstance(v, bool):
            bad(f"must be true or false, got {_short(v)}")
        return v
    if k == "str":
        if not isinstance(v, str):
            bad(f"must be a string, got {_short(v)}")
        if spec.choices and v not in spec.choices:
            bad(f"must be one of {', '.join(spec.choices)}; got {_short(v)}{_suggest(v, spec.choices)}")
        return v
    if k in ("range", "irange"):
        pair(v, "numbers" if k == "range" else "integers")
        a, b = (in_range(number(integer(x) if k == "irange" else x)) for x in v)
        if a > b or (spec.strict and a == b):
            bad(f"min must be {'below' if spec.strict else 'at most'} max, got [{a:g}, {b:g}]")
        return [int(a), int(b)] if k == "irange" else [a, b]
    if k == "vec3":
        if not isinstance(v, list) or len(v) != 3:
            bad(f"must be [x, y, z] in m, got {_short(v)}")
        return [number(x) for x in v]
    if k == "ref":  # a waypoint number (1-based) or, with a survey file, a waypoint name
        if isinstance(v, bool) or not isinstance(v, (int, str)):
            bad(f"must be a waypoint number or name, got {_short(v)}")
        return v
    if k == "paths":  # a file path or a non-empty list of them (glob patterns allowed)
        if isinstance(v, list) and v and all(isinstance(x, str) and x for x in v):
            return v
        if not isinstance(v, str):
            bad(f"must be a file path or a list of them, got {_short(v)}")
        return v
    if k == "list":
        if not isinstance(v, list):
            bad(f"must be a list, got {_short(v)}")
        return v
    if k.startswith("spec:"):
        return _check_spec(key, k[len("spec:"):], v)
    raise AssertionError(k)


def _check_spec(key: str, kind: str, v) -> str:
    """A planner spec's syntax and planner names (their parameters are checked
    when the planner is built)."""
    from planners.registry import SpecError, available, parse_spec

    if not isinstance(v, str) or not v.strip():
        raise ScenarioError(key, f"must name a {kind} planner (e.g. {'aco' if kind == 'route' else 'firefly'}), "
                                 f"got {_short(v)}")
    try:
        stages = parse_spec(v)
    except SpecError as exc:
        raise ScenarioError(key, str(exc)) from None
    known = available(kind)
    for name, _ in stages:
        if name not in known:
            raise ScenarioError(key, f"unknown {kind} planner {_short(name)}{_suggest(name, known)}; "
                                     f"known: {', '.join(known)}")
    return v


def _unknown_key(name: str, key: str, known, extra: str = "") -> ScenarioError:
    dotted = f"{name}.{key}" if name else key
    return ScenarioError(dotted, f"unknown key{extra}{_suggest(key, known)}; known keys: {', '.join(known)}")


def _table(name: str, raw, schema: dict) -> dict:
    if not isinstance(raw, dict):
        raise ScenarioError(name, f"must be a table, got {_short(raw)}")
    unknown = sorted(set(raw) - set(schema))
    if unknown:
        raise _unknown_key(name, unknown[0], schema)
    out = {}
    for key, spec in schema.items():
        dotted = f"{name}.{key}" if name else key
        if key in raw:
            out[key] = _check(dotted, spec, raw[key])
        else:
            out[key] = spec.default
    return out


def _current_table(name: str, raw) -> dict:
    if not isinstance(raw, dict):
        raise ScenarioError(name, f"must be a table, got {_short(raw)}")
    kind = _check(f"{name}.kind", _CURRENT_COMMON["kind"], raw.get("kind", "none"))
    schema = {**_CURRENT_COMMON, **_CURRENT_KINDS[kind]}
    unknown = set(raw) - set(schema)
    if unknown:
        other_kinds = {k: kd for kd, keys in _CURRENT_KINDS.items() for k in keys if k in unknown}
        strange = sorted(unknown - set(other_kinds))
        if strange:  # known to no kind: most likely a typo (of 'kind' itself, too)
            raise _unknown_key(name, strange[0], schema, f" for kind = {kind}")
        key = sorted(other_kinds)[0]
        hint = "" if "kind" in raw else f" ({name}.kind is missing)"
        raise ScenarioError(f"{name}.{key}", f"is a key of kind = {other_kinds[key]}, but {name}.kind = "
                                             f"{kind}{hint}")
    return _table(name, raw, schema)


def _given(raw: dict, table: str, key: str) -> bool:
    t = raw.get(table)
    return isinstance(t, dict) and key in t


def _validate(raw: dict) -> dict:
    known = set(_SCHEMA) | set(_TOP) | {"current", "forecast", "obstacles"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ScenarioError(unknown[0], f"unknown key or table{_suggest(unknown[0], known)}; "
                                        f"known: {', '.join(sorted(known))}")
    cfg = _table("", {k: raw[k] for k in _TOP if k in raw}, _TOP)
    for name, schema in _SCHEMA.items():
        cfg[name] = _table(name, raw.get(name, {}), schema)
    cfg["current"] = _current_table("current", raw.get("current", {}))
    cfg["forecast"] = _current_table("forecast", raw["forecast"]) if "forecast" in raw else None
    obs = raw.get("obstacles", [])
    if not isinstance(obs, list):
        raise ScenarioError("obstacles", "must be an array of tables ([[obstacles]])")
    cfg["obstacles"] = [_table(f"obstacles[{i}]", o, _OBSTACLE_KEYS) for i, o in enumerate(obs)]

    # cross-field checks
    for k in ("x", "y"):
        lo, hi = cfg["area"][k]
        if hi - lo < 1.0:
            raise ScenarioError(f"area.{k}", f"the area must be at least 1 m wide, got [{lo:g}, {hi:g}]")
    m = cfg["mission"]
    net_cfg = cfg["network"]
    explicit = [k for k in ("positions", "waypoints_file") if net_cfg[k]]
    if len(explicit) > 1:
        raise ScenarioError("network.waypoints_file", "give either network.positions or network.waypoints_file, "
                                                      "not both")
    if net_cfg["task_edges"] is not None and net_cfg["positions"] is None:
        raise ScenarioError("network.task_edges", "needs network.positions (explicit waypoints); a random network "
                                                  "draws network.tasks tasks, a survey reads network.tasks_file")
    if net_cfg["tasks_file"] and not net_cfg["waypoints_file"]:
        raise ScenarioError("network.tasks_file", "needs network.waypoints_file (a survey)")
    if explicit:
        for k in ("waypoints", "tasks", "weight_range"):
            if _given(raw, "network", k):
                raise ScenarioError(f"network.{k}", f"is for a random network; with network.{explicit[0]} the "
                                                    f"waypoints {'and tasks ' if k != 'waypoints' else ''}come "
                                                    f"from {'the list' if explicit[0] == 'positions' else 'the file'}")
    n = net_cfg["waypoints"]
    n_edges = n * (n - 1) // 2
    if not explicit and net_cfg["tasks"] > n_edges:
        raise ScenarioError("network.tasks", f"must be at most the number of edges, {n_edges}")
    if net_cfg["positions"] is not None:  # explicit waypoints in the local frame
        pos = net_cfg["positions"]
        if not 2 <= len(pos) <= MAX_WAYPOINTS:
            raise ScenarioError("network.positions", f"needs 2 to {MAX_WAYPOINTS} waypoints [x, y, z] (m), "
                                                     f"got {len(pos)}")
        net_cfg["positions"] = [_check(f"network.positions[{i}]", _Key("vec3"), p) for i, p in enumerate(pos)]
        n = net_cfg["waypoints"] = len(pos)
        edges = []
        seen = set()
        for i, e in enumerate(net_cfg["task_edges"] or []):
            key = f"network.task_edges[{i}]"
            if not isinstance(e, list) or len(e) != 3 or any(isinstance(v, bool) for v in e):
                raise ScenarioError(key, f"must be [from, to, weight] (1-based waypoint numbers), got {_short(e)}")
            a, b, w = e
            if not (isinstance(a, int) and isinstance(b, int) and 1 <= a <= n and 1 <= b <= n and a != b):
                raise ScenarioError(key, f"must join two different waypoints in 1..{n}, got {_short(a)}, "
                                         f"{_short(b)}")
            if (min(a, b), max(a, b)) in seen:
                raise ScenarioError(key, f"a second task on the edge {min(a, b)}-{max(a, b)}")
            seen.add((min(a, b), max(a, b)))
            edges.append([a, b, _check(key, _num(None, 0.0, 1e6), w)])
        net_cfg["task_edges"] = edges
        net_cfg["tasks"] = len(edges)
    if not net_cfg["waypoints_file"]:  # a survey file checks its own references when it is read
        if m["end"] == -1:
            m["end"] = n
        for key in ("start", "end"):
            if not isinstance(m[key], int) or not 1 <= m[key] <= n:
                raise ScenarioError(f"mission.{key}", f"must be a waypoint number in 1..{n}, got {_short(m[key])}")
    for name in ("current", "forecast"):
        c = cfg[name]
        if c is not None and c["kind"] == "netcdf":
            if not c["path"] and not c["members"]:
                raise ScenarioError(f"{name}.path", "a netcdf current needs the file's path (or members)")
            if c["path"] and c["members"]:
                raise ScenarioError(f"{name}.members", f"give {name}.path or {name}.members, not both")
            from models.nctime import parse_start_time

            parse_start_time(c["start_time"], f"{name}.start_time")
    b = cfg["bathymetry"]
    if b["source"] in ("netcdf", "geotiff") and not b["path"]:
        raise ScenarioError("bathymetry.path", f"a {b['source']} bathymetry needs the file's path")
    if 0 < b["resolution_m"] < 1.0:
        raise ScenarioError("bathymetry.resolution_m", f"must be 0 (automatic) or at least 1 m, got "
                                                       f"{b['resolution_m']:g}")
    if b["source"] == "synthetic" and b["kind"] == "slope" and b["shallow_m"] > b["deep_m"]:
        raise ScenarioError("bathymetry.shallow_m", f"{b['shallow_m']:g} m is deeper than bathymetry.deep_m = "
                                                    f"{b['deep_m']:g} m (a slope goes from shallow_m to deep_m)")
    src = cfg["coast"]["source"]
    if src not in ("none", "gulf-st-vincent", "current-mask") and not src.startswith("image:"):
        raise ScenarioError("coast.source", f"must be none, gulf-st-vincent, image:PATH or current-mask; got "
                                            f"{_short(src)}{_suggest(src, ('none', 'gulf-st-vincent', 'current-mask'))}")
    if src == "image:":
        raise ScenarioError("coast.source", "image: needs the image file's path (image:PATH)")
    for key, wants in (("coast.source", src == "current-mask"), ("bathymetry.source", b["source"] == "current-file")):
        if wants and not any(cfg[n] is not None and cfg[n]["kind"] == "netcdf" for n in ("current", "forecast")):
            raise ScenarioError(key, "reads the current's file: needs [current] or [forecast] kind = \"netcdf\"")
    if cfg["vehicle"]["depth"] is None:
        cfg["vehicle"]["depth"] = list(cfg["area"]["depth"])
    for name in ("current", "forecast"):
        c = cfg[name]
        if c is None or c["kind"] != "lamb":
            continue
        if c["vortices"] is not None:
            if not c["vortices"]:
                raise ScenarioError(f"{name}.vortices", "is empty; leave it out for a random draw")
            c["vortices"] = [_table(f"{name}.vortices[{i}]", v, _VORTEX_KEYS) for i, v in enumerate(c["vortices"])]
            for i, v in enumerate(c["vortices"]):
                for k in ("x", "y", "strength", "radius"):
                    if v[k] is None:
                        raise ScenarioError(f"{name}.vortices[{i}].{k}", "is required")
    for i, o in enumerate(cfg["obstacles"]):
        for k in ("x", "y", "radius"):
            if o[k] is None:
                raise ScenarioError(f"obstacles[{i}].{k}", "is required")
    _check_evolution_memory(cfg)
    return cfg


def _check_evolution_memory(cfg: dict) -> None:
    """An evolving Lamb field keeps every random-walk step up to the last time
    it is evaluated (about the mission's time budget, or the leg's start):
    refuse an update rate whose steps would not fit in memory."""
    from models.limits import MemoryLimitError, check_memory
    from models.ocean import evolution_bytes

    horizon = cfg["mission"]["time_budget_s"] + cfg["leg"]["start_time"]
    for name in ("current", "forecast"):
        c = cfg[name]
        if c is None or c["kind"] != "lamb" or not c["evolve"] or c["update_rate"] <= 0:
            continue
        n = len(c["vortices"]) if c["vortices"] else c["n_vortices"][1]
        steps = int(horizon * c["update_rate"] / 3600.0) + 2
        try:
            check_memory("", f"{steps} random-walk steps of {n} vortices over mission.time_budget_s + leg.start_time "
                             f"= {horizon:g} s", evolution_bytes(n, steps), "use a lower update rate")
        except MemoryLimitError as exc:
            raise ScenarioError(f"{name}.update_rate", exc.detail) from None


# --------------------------------------------------------------------------- reference


def _schema_tables() -> list[tuple[str, list]]:
    """Every table of the schema as (name, [(key, _Key, note)]), in reference
    order; current-kind keys carry their kind as the note (``forecast`` has
    the same rows as ``current``: an empty list here)."""
    current = [("kind", _CURRENT_COMMON["kind"], "")]
    current += [(k, spec, kind) for kind, keys in _CURRENT_KINDS.items() for k, spec in keys.items()]

    def rows(schema):
        return [(k, spec, "") for k, spec in schema.items()]

    tables = [("", rows(_TOP))]
    for name, schema in _SCHEMA.items():
        tables.append((name, rows(schema)))
        if name == "vehicle":
            tables += [("current", current), ("forecast", []), ("current.vortices[]", rows(_VORTEX_KEYS)),
                       ("obstacles[]", rows(_OBSTACLE_KEYS))]
    return tables


def schema_keys() -> list[str]:
    """The dotted name of every key the validator knows (``forecast`` keys are
    the ``current`` ones; array tables carry ``[]``)."""
    return sorted({f"{t}.{k}" if t else k for t, rows in _schema_tables() for k, _, _ in rows})


def _fmt_num(x: float) -> str:
    """1e+06 -> 1e6, 10000.0 -> 10000."""
    if float(x).is_integer() and abs(x) < 1e5:
        return str(int(x))
    mant, _, exp = f"{x:g}".partition("e")
    return f"{mant}e{int(exp)}" if exp else mant


def _fmt_value(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (int, float)):
        return _fmt_num(v)
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_value(x) for x in v) + "]"
    return str(v)


def _fmt_allowed(spec: _Key) -> str:
    if spec.choices:
        return " \\| ".join(f"`{c}`" for c in spec.choices)
    kind = {"int": "integer", "float": "number", "bool": "true / false", "str": "text", "range": "[min, max]",
            "irange": "[min, max] integers", "vec3": "[x, y, z]", "list": "array", "ref": "number or name",
            "paths": "path or [paths]",
            "spec:route": "route planner spec", "spec:path": "path planner spec"}[spec.kind]
    if spec.lo is None and spec.hi is None:
        return kind
    lo = "" if spec.lo is None else _fmt_num(spec.lo)
    hi = "" if spec.hi is None else _fmt_num(spec.hi)
    bounds = f"{lo} .. {hi}".strip() if lo and hi else (f">= {lo}" if lo else f"<= {hi}")
    return f"{kind}, {bounds}" + (", min < max" if spec.strict else "")


def reference_markdown() -> str:
    """docs/scenario.md: every key of the scenario format, generated from the schema."""
    defaults_from = {"vehicle.depth": "area.depth", "mission.end": "the last waypoint"}
    lines = ["# The scenario file (reference)", "",
             "<!-- generated by `python -m models.scenario --reference docs/scenario.md`; do not edit -->", "",
             "A scenario is a TOML file; every key is optional (an empty file is the default open-water "
             "scenario). Lengths are in metres (depths positive down), times in seconds, angles in degrees; "
             "x is east and y north of the area's origin in the local frame. Unknown keys, wrong types and "
             "values outside the ranges below are refused (exit 2) with the key named. Paths are relative to "
             "the scenario file's folder.", "",
             f"Limits on sizes: at most {MAX_WAYPOINTS} waypoints, at most {MAX_WORLD_UPDATES} world updates "
             "(re-plans) per mission, and any grid or table that would need more memory than the limit of "
             "`models.limits` (min(1.5 GB, a quarter of the machine's memory); `$SYNCHRON_MEMORY_LIMIT_GB` "
             "changes it) is refused with the key that sets its size.", ""]
    for name, rows in _schema_tables():
        title = "Top level" if not name else (f"[[{name[:-2]}]]" if name.endswith("[]") else f"[{name}]")
        lines += [f"## {title}", "", _TABLE_DOCS[name], ""]
        if not rows:
            continue
        lines += ["| key | unit | default | allowed | meaning |", "|---|---|---|---|---|"]
        for k, spec, kind in rows:
            dotted = f"{name}.{k}" if name else k
            default = defaults_from.get(dotted, _fmt_value(spec.default))
            doc = (spec.doc + (f" (kind = {kind})" if kind else "")).replace("|", "\\|")
            lines.append(f"| `{k}` | {spec.unit} | {default} | {_fmt_allowed(spec)} | {doc} |")
        lines.append("")
    return "\n".join(lines)
# --------------------------------------------------------------------------- scenario


@dataclass
class Scenario:
    """A validated scenario; ``build_*`` methods make the world's objects.

    ``config`` holds every key with defaults filled in; ``source`` names the
    file (or ``<default>``). Building is deterministic in ``seed``.
    """

    config: dict
    source: str = "<default>"
    base_dir: Path = field(default_factory=Path.cwd)
    _cache: dict = field(default_factory=dict, repr=False)

    # -------------------------------------------------------------- basics
    @property
    def seed(self) -> int:
        return self.config["seed"]

    def with_seed(self, seed: int) -> "Scenario":
        cfg = {**self.config, "seed": int(seed)}
        return Scenario(cfg, self.source, self.base_dir)

    def _rng(self, stream: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence([self.seed, stream]))

    @property
    def x_range(self):
        return tuple(self.config["area"]["x"])

    @property
    def y_range(self):
        return tuple(self.config["area"]["y"])

    @property
    def depth_range(self):
        return tuple(self.config["area"]["depth"])

    @property
    def bounds(self):
        return (self.x_range, self.y_range, tuple(self.config["vehicle"]["depth"]))

    def frame(self):
        from models.geo import LocalFrame

        a = self.config["area"]
        return LocalFrame(a["origin_lat"], a["origin_lon"])

    def _path(self, text: str) -> Path:
        """A file path from the scenario, relative to the scenario file's folder."""
        p = Path(text)
        return p if p.is_absolute() else self.base_dir / p

    def bathymetry(self):
        """The sea floor (``models.bathymetry.Bathymetry``) or None."""
        if "bathymetry" in self._cache:
            return self._cache["bathymetry"]
        from models.bathymetry import Bathymetry
        from models.limits import MemoryLimitError

        b = self.config["bathymetry"]
        res = b["resolution_m"] or None
        src = b["source"]
        if src == "none":
            bathy = None
        else:
            try:
                if src == "synthetic":  # automatic: 50 m, coarser over areas wider than 25.6 km (512 nodes)
                    span = max(self.x_range[1] - self.x_range[0], self.y_range[1] - self.y_range[0])
                    bathy = Bathymetry.synthetic(self.x_range, self.y_range, b["kind"], shallow_m=b["shallow_m"],
                                                 deep_m=b["deep_m"], resolution_m=res or max(50.0, span / 512))
                elif src == "netcdf":
                    bathy = Bathymetry.from_netcdf(self._path(b["path"]), self.frame(), self.x_range,
                                                   self.y_range, var=b["var"] or None, resolution_m=res,
                                                   key="bathymetry.path")
                elif src == "current-file":
                    name, cur = self._netcdf_current()
                    bathy = Bathymetry.from_current_file(self._files(cur), self.frame(), self.x_range,
                                                         self.y_range, var=b["var"] or None, resolution_m=res,
                                                         key=f"{name}.path")
                else:
                    bathy = Bathymetry.from_geotiff(self._path(b["path"]), self.frame(), self.x_range,
                                                    self.y_range, band=b["band"], positive=b["positive"],
                                                    resolution_m=res, key="bathymetry.path")
            except MemoryLimitError as exc:
                raise ScenarioError("bathymetry.resolution_m" if res else "area", exc.detail) from None
        self._cache["bathymetry"] = bathy
        return bathy

    def vehicle(self):
        from models.vehicle import VehicleLimits

        v = self.config["vehicle"]
        return VehicleLimits(speed=v["speed"], max_yaw_rate=math.radians(v["max_yaw_rate_deg_s"]),
                             max_pitch=math.radians(v["max_pitch_deg"]), depth_range=tuple(v["depth"]))

    # -------------------------------------------------------------- world
    def _build_field(self, c: dict, name: str, stream: int):
        from models import ocean

        kind = c["kind"]
        if kind == "none":
            return ocean.UniformCurrent(0.0, 0.0, 0.0)
        if kind == "uniform":
            return ocean.UniformCurrent(c["u"], c["v"], c["w"])
        if kind == "shear":
            return ocean.ShearCurrent(c["a"])
        if kind == "lamb":
            seed = self.seed if c["seed"] < 0 else c["seed"]
            kw = dict(gamma=c["gamma"], depth_range=self.depth_range, n_layers=c["n_layers"],
                      depth_variation=c["depth_variation"], evolve=c["evolve"], update_rate=c["update_rate"],
                      centre_step_m=c["centre_step_m"], radius_step_m=c["radius_step_m"],
                      strength_step=c["strength_step"], seed=seed + stream)
            if c["vortices"]:
                vs = c["vortices"]
                return ocean.LambVortexField(
                    np.array([[v["x"], v["y"]] for v in vs]), np.array([v["strength"] for v in vs]),
                    np.array([v["radius"] for v in vs]), **kw)
            rng = np.random.default_rng(np.random.SeedSequence([seed, stream, 11]))
            lo, hi = (int(v) for v in c["n_vortices"])
            return ocean.LambVortexField.random(rng, self.x_range, self.y_range, n_vortices=(lo, hi),
                                                radius_range=tuple(c["radius_range"]), max_speed=c["max_speed"],
                                                **kw)
        if kind == "netcdf":
            from models import netcdf

            netcdf.check_time_bases({n: self.config[n] for n in ("current", "forecast")}, self.base_dir)
            return netcdf.load_table(c, name, base_dir=self.base_dir, frame=self.frame(), x_range=self.x_range,
                                     y_range=self.y_range, depth_range=self.depth_range)
        raise AssertionError(kind)

    def current(self):
        """The true current field."""
        if "current" not in self._cache:
            self._cache["current"] = self._build_field(self.config["current"], "current", 0)
        return self._cache["current"]

    def forecast(self):
        """The current the planners believe: the ``[forecast]`` table, or None
        (then the mission gives planners the truth plus observation noise)."""
        if self.config["forecast"] is None:
            return None
        if "forecast" not in self._cache:
            self._cache["forecast"] = self._build_field(self.config["forecast"], "forecast", 1)
        return self._cache["forecast"]

    def terrain(self):
        """The land map (open water for ``coast.source = none``)."""
        if "terrain" in self._cache:
            return self._cache["terrain"]
        from models.limits import MemoryLimitError
        from models.terrain import Terrain

        c = self.config["coast"]
        src = c["source"]
        try:
            if src == "none":
                t = Terrain.open_water(self.x_range, self.y_range)
            elif src == "gulf-st-vincent":
                try:
                    t = Terrain.gulf_st_vincent(self.frame(), self.x_range, self.y_range,
                                                resolution_m=c["resolution_m"])
                except MemoryLimitError as exc:
                    raise ScenarioError("coast.resolution_m", exc.detail) from None
                except ValueError as exc:  # the area is not covered by the shipped coastline
                    raise ScenarioError("area", f"with coast.source = gulf-st-vincent: {exc}") from None
            elif src == "current-mask":
                try:
                    t = Terrain.from_water_fraction(self._current_water, self.x_range, self.y_range,
                                                    resolution_m=c["resolution_m"])
                except MemoryLimitError as exc:
                    raise ScenarioError("coast.resolution_m", exc.detail) from None
            else:
                path = self._path(src[len("image:"):])
                if not path.exists():
                    raise ScenarioError("coast.source", f"image file not found: {path}")
                if not path.is_file():
                    raise ScenarioError("coast.source", f"not a file: {path}")
                try:
                    t = Terrain.from_image(path, self.x_range, self.y_range)
                except ValueError as exc:
                    raise ScenarioError("coast.source", str(exc)) from None
        except ScenarioError:
            raise
        except ValueError as exc:  # the area itself (the validator should have caught it)
            raise ScenarioError("area", str(exc)) from None
        self._cache["terrain"] = t
        return t

    def network(self):
        """The operation network (waypoints never on land)."""
        if "network" in self._cache:
            return self._cache["network"]
        from models.network import OperationNetwork

        n = self.config["network"]
        m = self.config["mission"]
        if n["positions"] is not None:
            P = np.asarray(n["positions"], float)
            k = len(P)
            W = np.ones((k, k)) - np.eye(k)
            T = np.zeros((k, k), bool)
            for a, b, w in n["task_edges"]:
                W[a - 1, b - 1] = W[b - 1, a - 1] = w
                T[a - 1, b - 1] = T[b - 1, a - 1] = True
            for i, p in enumerate(P):
                self.check_point(f"network.positions[{i}]", p)
            net = OperationNetwork(P, W, T, start=m["start"] - 1, end=m["end"] - 1)
            self._cache["network"] = net
            return net
        if n["waypoints_file"]:
            from models.survey import load_network

            net = load_network(self._path(n["waypoints_file"]), self.frame(),
                               tasks_path=self._path(n["tasks_file"]) if n["tasks_file"] else None,
                               start=m["start"], end=None if m["end"] == -1 else m["end"],
                               key="network.waypoints_file", tasks_key="network.tasks_file", mission_key="mission")
            if net.n > MAX_WAYPOINTS:
                raise ScenarioError("network.waypoints_file", f"{net.n} waypoints; at most {MAX_WAYPOINTS} are "
                                                              "allowed (the edge estimates grow as n^2)")
            for k, p in enumerate(net.positions):
                self.check_point(f"network.waypoints_file (waypoint {k + 1})", p)
            self._cache["network"] = net
            return net
        terrain = self.terrain()  # its own errors name its own keys
        try:
            net = OperationNetwork.random(
                self._rng(20), n_waypoints=n["waypoints"], n_tasks=n["tasks"],
                weight_range=tuple(n["weight_range"]), x_range=self.x_range,
                y_range=self.y_range, depth_range=tuple(self.config["vehicle"]["depth"]),
                terrain=terrain, clearance_m=n["clearance_m"], start=m["start"] - 1, end=m["end"] - 1,
                near_land_fraction=n["near_land_fraction"], near_land_m=n["near_land_m"],
                keep_out=[((o["x"], o["y"], o["z"]), o["radius"] + 3.0 * o["sigma"] + n["clearance_m"])
                          for o in self.config["obstacles"]])
        except ValueError as exc:
            raise ScenarioError("network", str(exc)) from None
        self._cache["network"] = net
        return net

    def obstacles(self):
        """The obstacle belief (nominal radii, sigma; moving ones drift in the
        forecast, or the truth when there is no forecast)."""
        if "obstacles" in self._cache:
            return self._cache["obstacles"]
        from models.obstacles import Obstacles

        listed = self.config["obstacles"]
        centres = [[o["x"], o["y"], o["z"]] for o in listed]
        radius = [o["radius"] for o in listed]
        sigma = [o["sigma"] for o in listed]
        moving = [o["moving"] for o in listed]
        r = self.config["random_obstacles"]
        if r["count"]:
            rng = self._rng(30)
            net = self.network()
            terrain = self.terrain()
            placed = 0
            misses = 0
            for _ in range(200 * r["count"]):
                if placed >= r["count"] or misses >= _MAX_PLACEMENT_MISSES:
                    break
                rad = rng.uniform(*r["radius_range"])
                c = np.array([rng.uniform(*self.x_range), rng.uniform(*self.y_range),
                              rng.uniform(*self.config["vehicle"]["depth"])])
                gap = np.linalg.norm(net.positions - c, axis=1).min()
                misses += 1
                if gap < rad + r["keep_clear_m"]:
                    continue
                if terrain.has_land and terrain.signed_distance(c[None, :2])[0] < rad:
                    continue
                misses = 0
                centres.append(list(c))
                radius.append(rad)
                sigma.append(r["sigma_fraction"] * rad)
                moving.append(bool(rng.uniform() < r["moving_fraction"]))
                placed += 1
            if placed < r["count"]:
                raise ScenarioError("random_obstacles.count", f"only {placed} of {r['count']} obstacles fit in the "
                                                              f"area away from the waypoints and land (radius_range "
                                                              f"{_short(r['radius_range'])} m, keep_clear_m "
                                                              f"{r['keep_clear_m']:g} m)")
        drift = self.forecast() or self.current()
        obs = Obstacles(np.array(centres, float).reshape(-1, 3), np.array(radius, float),
                        np.array(sigma, float), np.array(moving, bool), drift=drift if any(moving) else None,
                        seed=self.seed)
        self._cache["obstacles"] = obs
        return obs

    # -------------------------------------------------------------- checks and problems
    def check_point(self, key: str, p, t: float = 0.0) -> None:
        """Raise ScenarioError(key) when point p is on land (in the coast map, or where a netcdf
        current has no value at time t, s) or outside the area."""
        x, y = p[0], p[1]
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise ScenarioError(key, f"({x:g}, {y:g}) m lies outside the area x={[x0, x1]}, y={[y0, y1]}")
        z0, z1 = self.config["vehicle"]["depth"]
        if len(p) > 2 and not (z0 <= p[2] <= z1):
            raise ScenarioError(key, f"depth {p[2]:g} m lies outside the depth band [{z0:g}, {z1:g}]")
        if self.terrain().has_land and bool(self.terrain().is_land(np.asarray(p, float)[None, :2])[0]):
            raise ScenarioError(key, f"({x:g}, {y:g}) m is on land")
        self._check_current_known(key, p, t)

    # -------------------------------------------------------------- the current's file (NetCDF)
    def _files(self, c):
        """The files (``models.netcdf.NetcdfFiles``) of a netcdf current table, relative to the scenario."""
        from models.netcdf import table_files

        return table_files(c, self.base_dir)

    def _netcdf_current(self):
        """(table name, table) of the netcdf current whose file gives the mask and the sea floor."""
        for name in ("current", "forecast"):
            c = self.config[name]
            if c is not None and c["kind"] == "netcdf":
                return name, c
        raise AssertionError("validated: a netcdf current exists")

    def _current_water(self, X, Y):
        """Fraction of water (0..1, NaN unknown) at local points from the current file's mask, else
        where the current itself has a value at its shallowest level and first time."""
        from models.netcdf import load_water_map

        name, c = self._netcdf_current()
        water = load_water_map(self._files(c), frame=self.frame(), qx=X, qy=Y, key=f"{name}.path")
        if water is None:
            field = self.current() if name == "current" else self.forecast()
            pts = np.stack([X, Y, np.full(np.shape(X), field.z[0])], axis=-1)
            water = np.isfinite(field.velocity(pts, field.t[0])[..., 0]).astype(float)
        return water

    def _check_current_known(self, key, p, t) -> None:
        """Raise ScenarioError(key) where a netcdf current (truth or forecast) has no value at p."""
        for name in ("current", "forecast"):
            c = self.config[name]
            if c is None or c["kind"] != "netcdf":
                continue
            field = self.current() if name == "current" else self.forecast()
            z = float(p[2]) if len(p) > 2 else 0.0
            if np.isnan(field.velocity(np.array([[p[0], p[1], z]]), t)[0, :2]).any():
                raise ScenarioError(key, f"({p[0]:g}, {p[1]:g}) m at {z:g} m depth is on land in {name}.path's file "
                                         "(no current there: land, below the sea floor, or beside a land cell)")

    def leg_problem(self):
        """The PathProblem of ``[leg]`` (what ``synchron path`` plans), in the
        forecast current if there is one, else the truth."""
        from planners.base import PathProblem

        leg = self.config["leg"]
        self.check_point("leg.start", leg["start"], leg["start_time"])
        self.check_point("leg.goal", leg["goal"], leg["start_time"])
        return PathProblem(start=leg["start"], goal=leg["goal"], current=self.forecast() or self.current(),
                           vehicle=self.vehicle(), terrain=self.terrain(), obstacles=self.obstacles(),
                           bathymetry=self.bathymetry(), start_time_s=leg["start_time"], bounds=self.bounds,
                           name=f"{self.source}:leg",
                           start_velocity=leg["start_velocity"] if any(leg["start_velocity"]) else None,
                           start_run_m=leg["start_run"])


#: a scenario file larger than this is refused (a 300-waypoint list is a few kB)
MAX_SCENARIO_BYTES = 10_000_000


def _parse(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        detail = " ".join(str(exc).split())
        raise ScenarioError("", f"{source} is not valid TOML (a scenario file is TOML): {_cut(detail)}") from None
    except RecursionError:
        raise ScenarioError("", f"{source}: arrays or tables nested too deeply") from None


def _cut(text: str, n: int = 160) -> str:
    return text if len(text) <= n else text[:n - 3] + "..."


def load_scenario(path=None, text: str | None = None) -> Scenario:
    """Load and validate a scenario file (or TOML text); no argument gives the default."""
    if path is None and text is None:
        return default_scenario()
    if text is None:
        p = Path(path)
        if not p.exists():
            raise ScenarioError("", f"scenario file not found: {p}")
        if not p.is_file():
            raise ScenarioError("", f"not a scenario file (a folder or a device): {p}")
        try:
            if p.stat().st_size > MAX_SCENARIO_BYTES:
                raise ScenarioError("", f"{p} is larger than {MAX_SCENARIO_BYTES // 1_000_000} MB: not a scenario "
                                        "file")
            data = p.read_bytes()
        except OSError as exc:
            raise ScenarioError("", f"cannot read scenario file {p}: {exc.strerror or exc}") from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError("", f"{p} is not a text (UTF-8) file: byte {exc.start} cannot be decoded") from None
        return Scenario(_validate(_parse(text, str(p))), source=str(p), base_dir=p.resolve().parent)
    return Scenario(_validate(_parse(text, "<text>")), source="<text>")


def default_scenario() -> Scenario:
    """The embedded default: the paper's section 4.3 setting in Gulf St Vincent."""
    text = resources.files("models").joinpath("data", DEFAULT_SCENARIO_NAME).read_text(encoding="utf-8")
    return Scenario(_validate(_parse(text, "<default>")), source="<default>")


def _main(argv=None) -> int:
    """``python -m models.scenario --reference [PATH]``: write the reference
    (default: print it)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m models.scenario", description=__doc__.splitlines()[0])
    ap.add_argument("--reference", nargs="?", const="-", metavar="PATH",
                    help="write the scenario format reference (Markdown) to PATH, or print it")
    args = ap.parse_args(argv)
    if not args.reference:
        ap.print_help()
        return 2
    text = reference_markdown()
    if args.reference == "-":
        print(text, end="")
    else:
        Path(args.reference).write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main())
