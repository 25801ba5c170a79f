"""Survey waypoints and tasks from files, projected into an operation network.

Two formats, both in geographic coordinates (WGS84 degrees) with depths in
metres, positive down:

CSV (``.csv``)
    One waypoint per row with a header naming the columns (case-insensitive):
    ``lat``/``latitude``, ``lon``/``lng``/``long``/``longitude``,
    ``depth``/``depth_m`` and optionally ``name``/``id``/``label``. Lines
    starting with ``#`` are comments. Tasks come either from a separate CSV
    with columns ``from,to,weight`` (waypoint names or 1-based row numbers)
    or from an optional ``tasks`` column of the waypoint file holding
    ``to:weight`` pairs separated by ``;`` (e.g. ``B:5; 7:2``).

GeoJSON (``.geojson``/``.json``)
    A FeatureCollection: Point features are waypoints (properties ``depth`` or
    ``depth_m``, else the negated third coordinate, and ``name``); LineString
    features joining two waypoints are tasks with a ``weight`` property (the
    ends are given by ``from``/``to`` properties or matched to the waypoint
    within 1 m of each end). Features with ``"kind": "flown_path"`` or
    ``"survey"`` (written by :mod:`mission.exporters`) and other geometry
    types are ignored.

A waypoint reference (``from``/``to``, the mission's start and end) is a
waypoint name, or a 1-based number (an ``int`` or a string of digits that is
no waypoint's name).

:func:`load_network` gives the :class:`models.network.OperationNetwork`:
positions projected with :class:`models.geo.LocalFrame`, edges without a task
weigh 1. Bad input raises :class:`models.scenario.ScenarioError` naming the
scenario key passed as ``key`` (the waypoint file) or ``tasks_key``.
"""
from __future__ import annotations

import csv
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from models.errors import ScenarioError
from models.network import OperationNetwork

__all__ = ["Waypoint", "Task", "Survey", "read_survey", "load_network"]

_LAT = ("lat", "latitude")
_LON = ("lon", "lng", "long", "longitude")
_DEPTH = ("depth", "depth_m")
_NAME = ("name", "id", "label")
_FROM = ("from", "source", "a")
_TO = ("to", "target", "b")
_WEIGHT = ("weight", "w")
_MATCH_M = 1.0  # GeoJSON task ends must lie this close to a waypoint (m)


@dataclass(frozen=True)
class Waypoint:
    """A survey waypoint: ``lat``, ``lon`` in degrees, ``depth`` in m (positive down)."""

    name: str
    lat: float
    lon: float
    depth: float


@dataclass(frozen=True)
class Task:
    """A task on the edge between waypoints ``a`` and ``b`` (0-based) of weight ``weight``."""

    a: int
    b: int
    weight: float


@dataclass
class Survey:
    """Waypoints and tasks as read from a file (geographic, not yet projected)."""

    waypoints: list
    tasks: list = field(default_factory=list)
    source: str = ""

    @property
    def names(self) -> list[str]:
        return [w.name for w in self.waypoints]

    def index_of(self, ref, key: str) -> int:
        """0-based index of a waypoint given by name or 1-based number."""
        names = self.names
        if isinstance(ref, str):
            if ref in names:
                return names.index(ref)
            if ref.strip().isdigit():
                ref = int(ref.strip())
            else:
                raise ScenarioError(key, f"no waypoint named '{ref}'; names: {_short(names)}")
        if isinstance(ref, (bool, np.bool_)) or not isinstance(ref, (int, np.integer)):
            raise ScenarioError(key, f"a waypoint is given by name or 1-based number, got {ref!r}")
        if not 1 <= int(ref) <= len(names):
            raise ScenarioError(key, f"waypoint number {ref} is not in 1..{len(names)}")
        return int(ref) - 1

    def positions(self, frame) -> np.ndarray:
        """(N, 3) local positions (m): x east, y north, z depth positive down."""
        lat = np.array([w.lat for w in self.waypoints])
        lon = np.array([w.lon for w in self.waypoints])
        x, y = frame.to_local(lat, lon)
        return np.column_stack([x, y, [w.depth for w in self.waypoints]])

    def to_network(self, frame, start=None, end=None, key: str = "mission") -> OperationNetwork:
        """The operation network: edges without a task weigh 1. ``start``/``end``:
        waypoint name or 1-based number (default: the first and the last)."""
        n = len(self.waypoints)
        s = 0 if start is None else self.index_of(start, f"{key}.start")
        e = n - 1 if end is None else self.index_of(end, f"{key}.end")
        W = np.ones((n, n))
        np.fill_diagonal(W, 0.0)
        T = np.zeros((n, n), bool)
        for t in self.tasks:
            W[t.a, t.b] = W[t.b, t.a] = t.weight
            T[t.a, t.b] = T[t.b, t.a] = True
        return OperationNetwork(self.positions(frame), W, T, start=s, end=e)


def load_network(path, frame, *, tasks_path=None, start=None, end=None, key: str = "network.waypoints_file",
                 tasks_key: str = "network.tasks_file", mission_key: str = "mission") -> OperationNetwork:
    """Read a survey file (CSV or GeoJSON) and project it into an
    :class:`OperationNetwork` in ``frame``; see the module docstring."""
    survey = read_survey(path, tasks_path=tasks_path, key=key, tasks_key=tasks_key)
    return survey.to_network(frame, start=start, end=end, key=mission_key)


def read_survey(path, *, tasks_path=None, key: str = "network.waypoints_file",
                tasks_key: str = "network.tasks_file") -> Survey:
    """Waypoints (and tasks) from a CSV or GeoJSON file, plus tasks from an
    optional separate CSV ``tasks_path``."""
    p = _existing(path, key)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        survey = _read_csv(p, key)
    elif suffix in (".geojson", ".json"):
        survey = _read_geojson(p, key)
    else:
        raise ScenarioError(key, f"{p.name}: unknown survey format '{p.suffix}' (use .csv or .geojson)")
    if tasks_path is not None:
        survey.tasks.extend(_read_task_csv(_existing(tasks_path, tasks_key), survey, tasks_key))
    _check_tasks(survey, tasks_key if tasks_path is not None else key)
    return survey


# --------------------------------------------------------------------------- CSV


def _existing(path, key) -> Path:
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(key, f"file not found: {p}")
    return p


def _rows(p: Path, key):
    """(line number, {lower-case column: text}) of the data rows of a CSV."""
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(key, f"cannot read {p}: {exc}") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ScenarioError(key, f"{p.name} is empty")
    reader = csv.reader([ln for _, ln in lines], skipinitialspace=True)
    header = [h.strip().lower() for h in next(reader)]
    if len(set(header)) != len(header):
        raise ScenarioError(key, f"{p.name}: repeated column names in the header {header}")
    out = []
    for (lineno, _), row in zip(lines[1:], reader):
        if len(row) > len(header):
            raise ScenarioError(key, f"{p.name} line {lineno}: {len(row)} fields for {len(header)} columns")
        out.append((lineno, {h: (row[i].strip() if i < len(row) else "") for i, h in enumerate(header)}))
    return header, out


def _column(header, names, p, key, required=True):
    for n in names:
        if n in header:
            return n
    if required:
        raise ScenarioError(key, f"{p.name}: no '{names[0]}' column (accepted: {', '.join(names)}); "
                                 f"the header has: {', '.join(header)}")
    return None


def _number(text, what, p, lineno, key, lo=-math.inf, hi=math.inf) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ScenarioError(key, f"{p.name} line {lineno}: {what} '{text}' is not a number") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ScenarioError(key, f"{p.name} line {lineno}: {what} {v} is outside [{lo}, {hi}]")
    return v


def _waypoint(name, lat, lon, depth, where, key) -> Waypoint:
    if not (math.isfinite(lat) and -90 <= lat <= 90):
        raise ScenarioError(key, f"{where}: latitude {lat} is outside [-90, 90]")
    if not (math.isfinite(lon) and -180 <= lon <= 360):
        raise ScenarioError(key, f"{where}: longitude {lon} is outside [-180, 360]")
    if not (math.isfinite(depth) and 0 <= depth <= 11000):
        raise ScenarioError(key, f"{where}: depth {depth} m must be in [0, 11000] (positive down)")
    return Waypoint(str(name), float(lat), float(lon), float(depth))


def _read_csv(p: Path, key) -> Survey:
    header, rows = _rows(p, key)
    c_lat, c_lon = _column(header, _LAT, p, key), _column(header, _LON, p, key)
    c_dep = _column(header, _DEPTH, p, key)
    c_name = _column(header, _NAME, p, key, required=False)
    c_tasks = "tasks" if "tasks" in header else None
    wps, pending = [], []
    for k, (lineno, r) in enumerate(rows):
        where = f"{p.name} line {lineno}"
        name = r[c_name] if c_name and r[c_name] else str(k + 1)
        wps.append(_waypoint(name, _number(r[c_lat], "latitude", p, lineno, key),
                             _number(r[c_lon], "longitude", p, lineno, key),
                             _number(r[c_dep], "depth", p, lineno, key), where, key))
        if c_tasks and r[c_tasks]:
            pending.append((k, r[c_tasks], where))
    if len(wps) < 2:
        raise ScenarioError(key, f"{p.name}: a survey needs at least 2 waypoints, found {len(wps)}")
    survey = Survey(wps, [], str(p))
    _check_names(survey, p, key)
    for k, text, where in pending:
        for item in (s.strip() for s in text.replace(",", ";").split(";")):
            if not item:
                continue
            to, sep, w = item.rpartition(":")
            if not sep or not to:
                raise ScenarioError(key, f"{where}: task '{item}' must be 'to:weight'")
            survey.tasks.append(Task(k, survey.index_of(to.strip(), key),
                                     _number(w, "task weight", p, where.split()[-1], key, 0, 1e9)))
    return survey


def _read_task_csv(p: Path, survey: Survey, key) -> list:
    header, rows = _rows(p, key)
    c_from, c_to = _column(header, _FROM, p, key), _column(header, _TO, p, key)
    c_w = _column(header, _WEIGHT, p, key)
    tasks = []
    for lineno, r in rows:
        try:
            a, b = survey.index_of(r[c_from], key), survey.index_of(r[c_to], key)
        except ScenarioError as exc:
            raise ScenarioError(key, f"{p.name} line {lineno}: {exc.detail}") from None
        tasks.append(Task(a, b, _number(r[c_w], "weight", p, lineno, key, 0, 1e9)))
    return tasks


def _check_names(survey: Survey, p: Path, key):
    seen = set()
    for n in survey.names:
        if n in seen:
            raise ScenarioError(key, f"{p.name}: waypoint name '{n}' is used twice")
        seen.add(n)


def _check_tasks(survey: Survey, key):
    seen = set()
    for t in survey.tasks:
        if t.a == t.b:
            raise ScenarioError(key, f"a task joins waypoint '{survey.names[t.a]}' to itself")
        e = (min(t.a, t.b), max(t.a, t.b))
        if e in seen:
            raise ScenarioError(key, f"two tasks on the edge {survey.names[e[0]]}-{survey.names[e[1]]}")
        if not t.weight > 0:
            raise ScenarioError(key, f"the task {survey.names[e[0]]}-{survey.names[e[1]]} needs a positive weight")
        seen.add(e)


# --------------------------------------------------------------------------- GeoJSON


def _read_geojson(p: Path, key) -> Survey:
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(key, f"cannot read {p} as JSON: {exc}") from None
    except RecursionError:
        raise ScenarioError(key, f"{p.name}: arrays or objects nested too deeply") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise ScenarioError(key, f"{p.name}: expected a GeoJSON FeatureCollection")
    feats = doc.get("features")
    if not isinstance(feats, list):
        raise ScenarioError(key, f"{p.name}: the FeatureCollection has no 'features' list")
    wps, lines, ignored = [], [], set()
    for i, f in enumerate(feats):
        where = f"{p.name} feature {i}"
        geom = (f or {}).get("geometry") or {}
        props = (f or {}).get("properties") or {}
        gtype = geom.get("type")
        if props.get("kind") in ("flown_path", "survey"):
            continue
        coords = geom.get("coordinates")
        if gtype == "Point":
            lon, lat, alt = _position(coords, where, key)
            depth = _prop(props, _DEPTH)
            if depth is None:
                if alt is None:
                    raise ScenarioError(key, f"{where}: a waypoint needs a 'depth' property (m, positive down)")
                depth = -alt
            name = props.get("name", f.get("id", len(wps) + 1))
            wps.append(_waypoint(name, lat, lon, _as_float(depth, "depth", where, key), where, key))
        elif gtype == "LineString":
            lines.append((where, coords, props))
        else:
            ignored.add(str(gtype))
    if ignored:
        warnings.warn(f"{p.name}: ignored features of type {', '.join(sorted(ignored))}", stacklevel=3)
    if len(wps) < 2:
        raise ScenarioError(key, f"{p.name}: a survey needs at least 2 Point waypoints, found {len(wps)}")
    survey = Survey(wps, [], str(p))
    _check_names(survey, p, key)
    for where, coords, props in lines:
        if not isinstance(coords, list) or len(coords) != 2:
            raise ScenarioError(key, f"{where}: a task LineString must join exactly two waypoints")
        weight = _prop(props, _WEIGHT)
        if weight is None:
            raise ScenarioError(key, f"{where}: a task LineString needs a 'weight' property")
        ends = []
        for end, ref_key in zip(coords, ("from", "to")):
            if props.get(ref_key) is not None:
                try:
                    ends.append(survey.index_of(props[ref_key], key))
                except ScenarioError as exc:
                    raise ScenarioError(key, f"{where}: {exc.detail}") from None
            else:
                lon, lat, _ = _position(end, where, key)
                ends.append(_nearest(survey, lat, lon, where, key))
        survey.tasks.append(Task(ends[0], ends[1], _as_float(weight, "weight", where, key)))
    return survey


def _position(c, where, key):
    if not isinstance(c, (list, tuple)) or len(c) < 2:
        raise ScenarioError(key, f"{where}: a position must be [lon, lat] or [lon, lat, altitude]")
    vals = [_as_float(v, "coordinate", where, key) for v in c[:3]]
    return vals[0], vals[1], (vals[2] if len(vals) > 2 else None)


def _prop(props, names):
    for n in names:
        if props.get(n) is not None:
            return props[n]
    return None


def _as_float(v, what, where, key) -> float:
    try:
        out = float(v)
    except (TypeError, ValueError):
        raise ScenarioError(key, f"{where}: {what} {v!r} is not a number") from None
    if not math.isfinite(out):
        raise ScenarioError(key, f"{where}: {what} {v!r} is not finite")
    return out


def _nearest(survey: Survey, lat, lon, where, key) -> int:
    """Index of the waypoint within 1 m of (lat, lon) (local flat-earth distance)."""
    la = np.array([w.lat for w in survey.waypoints])
    lo = np.array([w.lon for w in survey.waypoints])
    dlon = (lo - lon + 180.0) % 360.0 - 180.0
    dx = np.radians(dlon) * 6_371_000.0 * math.cos(math.radians(lat))
    dy = np.radians(la - lat) * 6_371_000.0
    d = np.hypot(dx, dy)
    i = int(np.argmin(d))
    if d[i] > _MATCH_M:
        raise ScenarioError(key, f"{where}: the task end ({lat:.6f}, {lon:.6f}) is {d[i]:.1f} m from the nearest "
                                 "waypoint; task ends must be waypoints (or give 'from'/'to' properties)")
    return i


def _short(names, n=8) -> str:
    return ", ".join(names[:n]) + (", ..." if len(names) > n else "")
