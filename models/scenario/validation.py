"""The scenario validator: raw TOML tables in, every key checked and defaulted out.

:func:`validate` reads the tables against the schema (:mod:`models.scenario.schema`),
then checks what one key cannot say alone, step by step: the area's size,
where the network comes from (random, explicit positions, a survey file) and
the mission's ends on it, the netcdf currents, the bathymetry, the coast, the
vehicle's depth band, explicit vortices, the obstacles' required keys, the
survey areas' tables (their files are read when the world is built), and
whether an evolving field's steps fit in memory. Each step raises
:class:`models.errors.ScenarioError` naming the key; the first one found wins.
A planner spec is only checked to be a non-empty string here: its planner
names are checked where the planners are known (``mission.problems``).
"""
from __future__ import annotations

import math

import numpy as np

from models.errors import ScenarioError, did_you_mean, shown_number, shown_value
from models.scenario.schema import (
    CURRENT_COMMON,
    CURRENT_KINDS,
    MAX_WAYPOINTS,
    OBSTACLE_KEYS,
    SCHEMA,
    SURVEY_AREA_KEYS,
    TOP,
    VORTEX_KEYS,
    Key,
)

__all__ = ["validate", "mission_horizon_s"]


def validate(raw: dict, own: dict | None = None) -> dict:
    """The validated configuration of a parsed scenario file: every table and
    key with its default filled in (ScenarioError naming the first bad key).
    ``own``: the file's own tables when ``raw`` is them put onto the default
    scenario (:func:`models.scenario.loader.on_base`), for the messages."""
    cfg = _read_tables(raw)
    _check_area(cfg)
    _check_network_source(cfg, raw, own)
    _check_explicit_positions(cfg["network"])
    _check_recovery(cfg)
    _check_mission_ends(cfg)
    _check_netcdf_currents(cfg)
    _check_bathymetry(cfg)
    _check_coast(cfg)
    if cfg["vehicle"]["depth"] is None:
        cfg["vehicle"]["depth"] = list(cfg["area"]["depth"])
    _check_vehicle_energy(cfg)
    _check_departure(cfg)
    _check_battery_guard(cfg, raw)
    _check_vortices(cfg)
    _check_obstacles(cfg)
    _check_survey_areas(cfg)
    _check_evolution_memory(cfg)
    return cfg


def _read_tables(raw: dict) -> dict:
    """Every table checked key by key against the schema (no unknown table)."""
    known = set(SCHEMA) | set(TOP) | {"current", "forecast", "obstacles", "survey_areas"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ScenarioError(unknown[0], f"unknown key or table{did_you_mean(unknown[0], known)}; "
                                        f"known: {', '.join(sorted(known))}")
    cfg = _table("", {k: raw[k] for k in TOP if k in raw}, TOP)
    for name, schema in SCHEMA.items():
        cfg[name] = _table(name, raw.get(name, {}), schema)
    cfg["current"] = _current_table("current", raw.get("current", {}))
    cfg["forecast"] = _current_table("forecast", raw["forecast"]) if "forecast" in raw else None
    obs = raw.get("obstacles", [])
    if not isinstance(obs, list):
        raise ScenarioError("obstacles", "must be an array of tables ([[obstacles]])")
    cfg["obstacles"] = [_table(f"obstacles[{i}]", o, OBSTACLE_KEYS) for i, o in enumerate(obs)]
    areas = raw.get("survey_areas", [])
    if not isinstance(areas, list):
        raise ScenarioError("survey_areas", "must be an array of tables ([[survey_areas]], one per file)")
    cfg["survey_areas"] = [_table(f"survey_areas[{i}]", a, SURVEY_AREA_KEYS) for i, a in enumerate(areas)]
    return cfg


def _check_area(cfg: dict) -> None:
    for k in ("x", "y"):
        lo, hi = cfg["area"][k]
        if hi - lo < 1.0:
            raise ScenarioError(f"area.{k}", f"the area must be at least 1 m wide, got [{shown_number(lo)}, "
                                             f"{shown_number(hi)}]")


def _check_network_source(cfg: dict, raw: dict, own: dict | None) -> None:
    """One source of waypoints (random, network.positions or a survey file), and only its keys
    (``own``: the file's own tables when ``raw`` holds them on the default scenario)."""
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
        inherited = own is not None and not _given(own, "network", "tasks")
        raise ScenarioError("network.tasks", f"must be at most the number of edges, {n_edges}" + (
            f" (the default scenario's {net_cfg['tasks']} tasks on network.waypoints = {n}: set network.tasks too)"
            if inherited else ""))


def _check_explicit_positions(net_cfg: dict) -> None:
    """network.positions and task_edges: 2..MAX_WAYPOINTS points, tasks on distinct edges
    (sets network.waypoints and network.tasks from them)."""
    if net_cfg["positions"] is None:
        return
    pos = net_cfg["positions"]
    if not 2 <= len(pos) <= MAX_WAYPOINTS:
        raise ScenarioError("network.positions", f"needs 2 to {MAX_WAYPOINTS} waypoints [x, y, z] (m), "
                                                 f"got {len(pos)}")
    net_cfg["positions"] = [_check(f"network.positions[{i}]", Key("vec3"), p) for i, p in enumerate(pos)]
    n = net_cfg["waypoints"] = len(pos)
    edges = []
    seen = set()
    for i, e in enumerate(net_cfg["task_edges"] or []):
        key = f"network.task_edges[{i}]"
        if not isinstance(e, list) or len(e) != 3 or any(isinstance(v, bool) for v in e):
            raise ScenarioError(key, f"must be [from, to, weight] (1-based waypoint numbers), got {shown_value(e)}")
        a, b, w = e
        if not (isinstance(a, int) and isinstance(b, int) and 1 <= a <= n and 1 <= b <= n and a != b):
            raise ScenarioError(key, f"must join two different waypoints in 1..{n}, got {shown_value(a)}, "
                                     f"{shown_value(b)}")
        if (min(a, b), max(a, b)) in seen:
            raise ScenarioError(key, f"a second task on the edge {min(a, b)}-{max(a, b)}")
        seen.add((min(a, b), max(a, b)))
        edges.append([a, b, _check(key, Key("float", None, 0.0, 1e6), w)])
    net_cfg["task_edges"] = edges
    net_cfg["tasks"] = len(edges)


def _check_mission_ends(cfg: dict) -> None:
    """mission.start and mission.end are waypoint numbers (a survey file checks its own names when read)."""
    m, net_cfg = cfg["mission"], cfg["network"]
    if net_cfg["waypoints_file"]:
        return
    n = net_cfg["waypoints"]
    if m["end"] == -1:
        m["end"] = n
    for key in ("start", "end"):
        if not isinstance(m[key], int) or not 1 <= m[key] <= n:
            raise ScenarioError(f"mission.{key}", f"must be a waypoint number in 1..{n}, got {shown_value(m[key])}")
    for v in m["recovery"]:
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= n:
            raise ScenarioError("mission.recovery", f"must list waypoint numbers in 1..{n}, got {shown_value(v)}")


def _check_recovery(cfg: dict) -> None:
    """mission.recovery is a list of waypoint references (numbers; names too with a survey file)."""
    m = cfg["mission"]
    rec = [] if m["recovery"] is None else m["recovery"]
    names = bool(cfg["network"]["waypoints_file"])
    for v in rec:
        if isinstance(v, bool) or not isinstance(v, (int, str)) or (isinstance(v, str) and not names):
            raise ScenarioError("mission.recovery", f"must list waypoint numbers{' or names' if names else ''}, "
                                                    f"got {shown_value(v)}")
    m["recovery"] = list(rec)


def _check_netcdf_currents(cfg: dict) -> None:
    for name in ("current", "forecast"):
        c = cfg[name]
        if c is not None and c["kind"] == "netcdf":
            if not c["path"] and not c["members"]:
                raise ScenarioError(f"{name}.path", "a netcdf current needs the file's path (or members)")
            if c["path"] and c["members"]:
                raise ScenarioError(f"{name}.members", f"give {name}.path or {name}.members, not both")
            from models.nctime import parse_start_time

            parse_start_time(c["start_time"], f"{name}.start_time")


def _check_bathymetry(cfg: dict) -> None:
    b = cfg["bathymetry"]
    if b["source"] in ("netcdf", "geotiff") and not b["path"]:
        raise ScenarioError("bathymetry.path", f"a {b['source']} bathymetry needs the file's path")
    if 0 < b["resolution_m"] < 1.0:
        raise ScenarioError("bathymetry.resolution_m", f"must be 0 (automatic) or at least 1 m, got "
                                                       f"{b['resolution_m']:g}")
    if b["source"] == "synthetic" and b["kind"] == "slope" and b["shallow_m"] > b["deep_m"]:
        raise ScenarioError("bathymetry.shallow_m", f"{b['shallow_m']:g} m is deeper than bathymetry.deep_m = "
                                                    f"{b['deep_m']:g} m (a slope goes from shallow_m to deep_m)")


def _check_coast(cfg: dict) -> None:
    """coast.source is a known source; sources that read the current's file need a netcdf current."""
    src = cfg["coast"]["source"]
    sources = ("none", "gulf-st-vincent", "current-mask")
    if src not in sources and not src.startswith("image:"):
        raise ScenarioError("coast.source", f"must be none, gulf-st-vincent, image:PATH or current-mask; got "
                                            f"{shown_value(src)}{did_you_mean(src, sources)}")
    if src == "image:":
        raise ScenarioError("coast.source", "image: needs the image file's path (image:PATH)")
    reads_file = (("coast.source", src == "current-mask"),
                  ("bathymetry.source", cfg["bathymetry"]["source"] == "current-file"))
    for key, wants in reads_file:
        if wants and not any(cfg[n] is not None and cfg[n]["kind"] == "netcdf" for n in ("current", "forecast")):
            raise ScenarioError(key, "reads the current's file: needs [current] or [forecast] kind = \"netcdf\"")


def _check_vortices(cfg: dict) -> None:
    """Explicit Lamb vortices: a non-empty list of complete vortex tables."""
    for name in ("current", "forecast"):
        c = cfg[name]
        if c is None or c["kind"] != "lamb" or c["vortices"] is None:
            continue
        if not c["vortices"]:
            raise ScenarioError(f"{name}.vortices", "is empty; leave it out for a random draw")
        c["vortices"] = [_table(f"{name}.vortices[{i}]", v, VORTEX_KEYS) for i, v in enumerate(c["vortices"])]
        for i, v in enumerate(c["vortices"]):
            for k in ("x", "y", "strength", "radius"):
                if v[k] is None:
                    raise ScenarioError(f"{name}.vortices[{i}].{k}", "is required")


def _check_vehicle_energy(cfg: dict) -> None:
    """The speed range holds the cruise speed; a power table is [[speed, power], ...] increasing in speed,
    not decreasing in power, and covers every speed flown; an energy objective has a power to weigh."""
    v = cfg["vehicle"]
    lo, hi = v["speed_range"] if v["speed_range"] is not None else (v["speed"], v["speed"])
    if not lo <= v["speed"] <= hi:
        raise ScenarioError("vehicle.speed_range", f"must contain vehicle.speed = {v['speed']:g} m/s (the cruise "
                                                   f"speed), got [{lo:g}, {hi:g}]")
    table = v["power_table"]
    if table is not None:
        rows = []
        for i, row in enumerate(table):
            if not isinstance(row, list) or len(row) != 2:
                raise ScenarioError(f"vehicle.power_table[{i}]", f"must be [speed m/s, power W], got "
                                                                 f"{shown_value(row)}")
            rows.append([_check(f"vehicle.power_table[{i}]", Key("float", None, 0.0, 1e8), x) for x in row])
        if len(rows) < 2:
            raise ScenarioError("vehicle.power_table", "needs at least two [speed, power] points")
        for i in range(1, len(rows)):
            if rows[i][0] <= rows[i - 1][0]:
                raise ScenarioError(f"vehicle.power_table[{i}]", "speeds must increase from point to point")
            if rows[i][1] < rows[i - 1][1]:
                raise ScenarioError(f"vehicle.power_table[{i}]", "power must not decrease as the speed grows")
        if not rows[0][0] <= lo or not hi <= rows[-1][0]:
            raise ScenarioError("vehicle.power_table", f"covers {rows[0][0]:g}-{rows[-1][0]:g} m/s, not every speed "
                                                       f"flown ({lo:g}-{hi:g} m/s: vehicle.speed / speed_range)")
        v["power_table"] = rows


def _check_departure(cfg: dict) -> None:
    """A departure window replaces leg.start_time (synchron path)."""
    if cfg["leg"]["depart"] is not None and cfg["leg"]["start_time"] != 0:
        raise ScenarioError("leg.depart", "replaces leg.start_time: give one of them")


def _check_battery_guard(cfg: dict, raw: dict) -> None:
    """A battery in Wh takes the learned reserve on energy: the risk guard's
    P_home is a probability on time (docs/energy.md). Without ``guard`` the
    choice is made here (the record says so); ``guard = "risk"`` is refused."""
    if not cfg["vehicle"]["battery_wh"]:
        return
    if (raw.get("mission") or {}).get("guard") == "risk":
        raise ScenarioError("mission.guard", "\"risk\" keeps P_home, a probability on time; a battery in Wh "
                                             "(vehicle.battery_wh) takes guard = \"reserve\" (the reserve learned "
                                             "on energy): set it, or leave mission.guard out")
    cfg["mission"]["guard"] = "reserve"


def mission_horizon_s(cfg: dict) -> float:
    """The latest mission time (s) a mission may last to: its departure (the
    window's end) plus its time budget, or, on a battery, the longest the
    battery lasts (at the hotel load and the slowest speed's propulsion)."""
    v = cfg["vehicle"]
    depart = cfg["mission"]["depart"][1] if cfg["mission"]["depart"] is not None else 0.0
    if not v["battery_wh"]:
        return depart + cfg["mission"]["time_budget_s"]
    v_min = v["speed_range"][0] if v["speed_range"] is not None else v["speed"]
    if v["power_table"] is not None:
        prop = float(np.interp(v_min, [p[0] for p in v["power_table"]], [p[1] for p in v["power_table"]]))
    else:
        from models.energy import drag_k

        k = v["propulsion_k"] or drag_k(v["drag_coefficient"], v["frontal_area_m2"], v["propulsive_efficiency"])
        prop = k * v_min ** 3
    return depart + v["battery_wh"] * 3600.0 / max(v["hotel_w"] + prop, 1e-3)


def _check_obstacles(cfg: dict) -> None:
    for i, o in enumerate(cfg["obstacles"]):
        for k in ("x", "y", "radius"):
            if o[k] is None:
                raise ScenarioError(f"obstacles[{i}].{k}", "is required")


def _check_survey_areas(cfg: dict) -> None:
    """Each [[survey_areas]] table names its file and at most one of depth_m and altitude_m; altitude_m needs
    a sea floor. (The file and the values its features carry are checked when it is read.)"""
    for i, a in enumerate(cfg["survey_areas"]):
        key = f"survey_areas[{i}]"
        if not a["path"].strip():
            raise ScenarioError(f"{key}.path", "required: the GIS file of the areas (GeoJSON, shapefile, ...)")
        if a["depth_m"] is not None and a["altitude_m"] is not None:
            raise ScenarioError(f"{key}.altitude_m", "give depth_m (m, positive down) or altitude_m (m above the "
                                                     "sea floor), not both")
        if a["altitude_m"] is not None and cfg["bathymetry"]["source"] == "none":
            raise ScenarioError(f"{key}.altitude_m", "needs a sea floor ([bathymetry] source); give depth_m "
                                                     "without one")


def _check(key: str, spec: Key, v):
    """Validate one value against its spec; returns the normalised value."""
    def bad(msg):
        raise ScenarioError(key, msg)

    def number(x, what="a number"):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            bad(f"must be {what}, got {shown_value(x)}")
        x = float(x)
        if not math.isfinite(x):
            bad("must be finite (got NaN or infinity)")
        return x

    def integer(x):
        if isinstance(x, bool) or not isinstance(x, int):
            bad(f"must be integers, got {shown_value(x)}")
        return x

    def in_range(x):
        if spec.lo is not None and x < spec.lo:
            bad(f"must be >= {shown_number(spec.lo)}, got {shown_number(x)}")
        if spec.hi is not None and x > spec.hi:
            bad(f"must be <= {shown_number(spec.hi)}, got {shown_number(x)}")
        return x

    def pair(v, what):
        if not isinstance(v, list) or len(v) != 2:
            bad(f"must be a [min, max] pair of {what}, got {shown_value(v)}")

    k = spec.kind
    if k == "float":
        return in_range(number(v))
    if k == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            bad(f"must be an integer, got {shown_value(v)}")
        return int(in_range(v))
    if k == "bool":
        if not isinstance(v, bool):
            bad(f"must be true or false, got {shown_value(v)}")
        return v
    if k == "str":
        if not isinstance(v, str):
            bad(f"must be a string, got {shown_value(v)}")
        if spec.choices and v not in spec.choices:
            bad(f"must be one of {', '.join(spec.choices)}; got {shown_value(v)}{did_you_mean(v, spec.choices)}")
        return v
    if k in ("range", "irange"):
        pair(v, "numbers" if k == "range" else "integers")
        a, b = (in_range(number(integer(x) if k == "irange" else x)) for x in v)
        if a > b or (spec.strict and a == b):
            bad(f"min must be {'below' if spec.strict else 'at most'} max, got [{shown_number(a)}, {shown_number(b)}]")
        return [int(a), int(b)] if k == "irange" else [a, b]
    if k == "angle":  # degrees, or "auto"
        if isinstance(v, str) and v.strip().lower() == "auto":
            return "auto"
        return in_range(number(v, 'a number of degrees or "auto"'))
    if k == "vec3":
        if not isinstance(v, list) or len(v) != 3:
            bad(f"must be [x, y, z] in m, got {shown_value(v)}")
        return [number(x) for x in v]
    if k == "ref":  # a waypoint number (1-based) or, with a survey file, a waypoint name
        if isinstance(v, bool) or not isinstance(v, (int, str)):
            bad(f"must be a waypoint number or name, got {shown_value(v)}")
        return v
    if k == "paths":  # a file path or a non-empty list of them (glob patterns allowed)
        if isinstance(v, list) and v and all(isinstance(x, str) and x for x in v):
            return v
        if not isinstance(v, str):
            bad(f"must be a file path or a list of them, got {shown_value(v)}")
        return v
    if k == "list":
        if not isinstance(v, list):
            bad(f"must be a list, got {shown_value(v)}")
        return v
    if k.startswith("spec:"):
        return _check_spec(key, k[len("spec:"):], v)
    if k == "objective":
        return _check_objective(key, v)
    raise AssertionError(k)


def _check_objective(key: str, v):
    """``"time"``, ``"energy"`` or a table {time = a, energy = b} of weights >= 0, not both 0."""
    if isinstance(v, str):
        if v not in ("time", "energy"):
            raise ScenarioError(key, f"must be \"time\", \"energy\" or {{time = a, energy = b}}; got "
                                     f"{shown_value(v)}{did_you_mean(v, ('time', 'energy'))}")
        return v
    if not isinstance(v, dict):
        raise ScenarioError(key, f"must be \"time\", \"energy\" or {{time = a, energy = b}}; got {shown_value(v)}")
    unknown = sorted(set(v) - {"time", "energy"})
    if unknown:
        raise ScenarioError(f"{key}.{unknown[0]}", "unknown weight; the objective weighs time and energy")
    out = {w: _check(f"{key}.{w}", Key("float", 0.0, 0.0, 1e6), v.get(w, 0.0)) for w in ("time", "energy")}
    if out["time"] == 0 and out["energy"] == 0:
        raise ScenarioError(key, "the weights time and energy must not both be 0")
    return out


def _check_spec(key: str, kind: str, v) -> str:
    """A planner spec is a non-empty string; its syntax and planner names are
    checked where the planners are known (:func:`mission.problems.check_planner_specs`)."""
    if not isinstance(v, str) or not v.strip():
        raise ScenarioError(key, f"must name a {kind} planner (e.g. {'aco' if kind == 'route' else 'firefly'}), "
                                 f"got {shown_value(v)}")
    return v


def _unknown_key(name: str, key: str, known, extra: str = "") -> ScenarioError:
    dotted = f"{name}.{key}" if name else key
    return ScenarioError(dotted, f"unknown key{extra}{did_you_mean(key, known)}; known keys: {', '.join(known)}")


def _table(name: str, raw, schema: dict) -> dict:
    if not isinstance(raw, dict):
        raise ScenarioError(name, f"must be a table, got {shown_value(raw)}")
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
        raise ScenarioError(name, f"must be a table, got {shown_value(raw)}")
    kind = _check(f"{name}.kind", CURRENT_COMMON["kind"], raw.get("kind", "none"))
    schema = {**CURRENT_COMMON, **CURRENT_KINDS[kind]}
    unknown = set(raw) - set(schema)
    if unknown:
        other_kinds = {k: kd for kd, keys in CURRENT_KINDS.items() for k in keys if k in unknown}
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


def _check_evolution_memory(cfg: dict) -> None:
    """An evolving Lamb field keeps every random-walk step up to the last time
    it is evaluated (about the mission's time budget, or the leg's start):
    refuse an update rate whose steps would not fit in memory."""
    from models.limits import MemoryLimitError, check_memory
    from models.ocean import evolution_bytes

    horizon = mission_horizon_s(cfg) + max(cfg["leg"]["start_time"], (cfg["leg"]["depart"] or [0, 0])[1])
    for name in ("current", "forecast"):
        c = cfg[name]
        if c is None or c["kind"] != "lamb" or not c["evolve"] or c["update_rate"] <= 0:
            continue
        n = len(c["vortices"]) if c["vortices"] else c["n_vortices"][1]
        steps = int(horizon * c["update_rate"] / 3600.0) + 2
        try:
            check_memory("", f"{steps} random-walk steps of {n} vortices over the mission (mission.time_budget_s, "
                             f"or the battery, after the departure) and the leg's start = {horizon:g} s",
                         evolution_bytes(n, steps), "use a lower update rate")
        except MemoryLimitError as exc:
            raise ScenarioError(f"{name}.update_rate", exc.detail) from None
