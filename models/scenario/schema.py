"""The scenario schema: every key with its type, unit, default, range or choices and meaning.

The one source of truth of the scenario format: the validator
(:mod:`models.scenario.validation`) reads these tables, and the reference
``docs/scenario.md`` is generated from them (:mod:`models.scenario.reference`).
A key is a :class:`Key`; a table is a dict of them (:data:`SCHEMA` holds the
plain tables; ``[current]`` / ``[forecast]`` have :data:`CURRENT_COMMON` plus
the keys of their kind in :data:`CURRENT_KINDS`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Key", "SCHEMA", "TOP", "CURRENT_COMMON", "CURRENT_KINDS", "VORTEX_KEYS", "OBSTACLE_KEYS",
           "SURVEY_AREA_KEYS", "SURVEY_AREA_VALUES", "TABLE_DOCS",
           "MAX_WAYPOINTS", "MAX_WORLD_UPDATES", "AREA_LIMIT_M", "schema_tables", "schema_keys"]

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


@dataclass(frozen=True)
class Key:
    """One scenario key: ``kind`` (``int`` ``float`` ``bool`` ``str`` ``range``
    (a [min, max] pair of numbers) ``irange`` (of integers) ``vec3`` ``list``
    ``ref`` (a waypoint number or name) ``paths`` (a file path or a list of
    them) ``angle`` (a number, or the text ``auto``) ``spec:route`` / ``spec:path`` (a planner spec)), its
    default, the allowed range ``lo``..``hi`` or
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
    return Key("float", default, lo, hi, unit=unit, doc=doc)


def _int(default, lo=None, hi=None, unit="", doc=""):
    return Key("int", default, lo, hi, unit=unit, doc=doc)


def _rng(default, lo=None, hi=None, unit="", doc="", strict=False):
    return Key("range", default, lo, hi, unit=unit, doc=doc, strict=strict)


def _str(default, choices=None, doc=""):
    return Key("str", default, choices=choices, doc=doc)


CURRENT_COMMON = {"kind": _str("none", ("none", "uniform", "shear", "tidal", "lamb", "netcdf"),
                                "the current model; each kind has its own keys below")}
CURRENT_KINDS = {
    "none": {},
    "uniform": {"u": _num(0.0, -20, 20, "m/s", "eastward current"),
                "v": _num(0.0, -20, 20, "m/s", "northward current"),
                "w": _num(0.0, -20, 20, "m/s", "vertical current (positive down)")},
    "shear": {"a": _num(5e-4, -1, 1, "1/s", "shear rate: u = a y, v = w = 0")},
    "tidal": {"u": _num(0.0, -20, 20, "m/s", "mean eastward current"),
              "v": _num(0.0, -20, 20, "m/s", "mean northward current"),
              "amplitude_u": _num(0.5, -20, 20, "m/s", "eastward tidal amplitude: u(t) = u + amplitude_u "
                                                       "sin(2 pi (t - phase_s) / period_s), the same everywhere"),
              "amplitude_v": _num(0.0, -20, 20, "m/s", "northward tidal amplitude (same phase)"),
              "period_s": _num(44714.0, 1.0, 1e8, "s", "tidal period (M2: 12.42 h = 44 714 s)"),
              "phase_s": _num(0.0, -1e8, 1e8, "s", "mission time of the flood's rising zero crossing")},
    "lamb": {
        "vortices": Key("list", None, doc="explicit Lamb-Oseen vortices, an array of tables {x, y, strength, "
                                           "radius} (see the vortex keys); without it vortices are drawn at random"),
        "n_vortices": Key("irange", [3, 6], 1, 100, doc="random draw: how many vortices, [min, max]"),
        "radius_range": _rng([300.0, 1500.0], 1.0, 1e6, "m", "random draw: core radius range"),
        "max_speed": _num(1.2, 0.0, 20.0, "m/s", "random draw: the field's largest horizontal speed"),
        "gamma": _num(0.0, 0.0, 10.0, "", "scale of the vertical component w (0: horizontal flow)"),
        "update_rate": _num(3.0, 0.0, 3600.0, "1/h", "evolving field: random-walk steps per hour (eq. 7)"),
        "evolve": Key("bool", False, doc="whether the field changes in time"),
        "depth_variation": _num(0.0, 0.0, 5.0, "", "how much the pattern changes from one depth layer to the next "
                                                   "(0: the same field at every depth)"),
        "n_layers": _int(5, 1, 100, "", "depth layers over area.depth (velocities blend linearly between them)"),
        "centre_step_m": _num(100.0, 0.0, 1e5, "m", "evolving field: standard deviation of a centre step per axis"),
        "radius_step_m": _num(20.0, 0.0, 1e5, "m", "evolving field: standard deviation of a radius step"),
        "strength_step": _num(0.05, 0.0, 10.0, "", "evolving field: standard deviation of a strength step, "
                                                   "as a fraction of the initial strength"),
        "seed": _int(-1, -1, None, "", "seed of the vortices and their evolution (-1: the scenario's seed)"),
    },
    "netcdf": {"path": Key("paths", "", doc="the NetCDF file, or a list of files and glob patterns (relative to "
                                             "the scenario file's folder; one file per day is joined along time; an "
                                             "ensemble dimension gives the members' mean); required unless members "
                                             "is given"),
               "members": Key("paths", "", doc="a forecast ensemble, one file per member: a list of files or glob "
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
VORTEX_KEYS = {"x": _num(None, unit="m", doc="centre, east; required"),
                "y": _num(None, unit="m", doc="centre, north; required"),
                "strength": _num(None, -1e9, 1e9, "m^2/s", "circulation (positive: counter-clockwise); required"),
                "radius": _num(None, 1e-3, 1e7, "m", "core radius; required")}

SCHEMA = {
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
        "depth": _rng(None, 0.0, 11000.0, "m", "depth band the vehicle may use, positive down (default: area.depth)"),
        "speed_range": _rng(None, 0.01, 50.0, "m/s", "through-water speeds the planners may choose along a path, "
                                                     "[v_min, v_max] around vehicle.speed (the speed is then a "
                                                     "decision; default: always vehicle.speed); docs/energy.md"),
        "battery_wh": _num(0.0, 0.0, 1e8, "Wh", "battery capacity: the mission's budget is this energy, not "
                                                "mission.time_budget_s (0: no battery, the budget is time)"),
        "hotel_w": _num(40.0, 0.0, 1e6, "W", "hotel load (sensors, computer), drawn at every speed and at rest"),
        "propulsion_k": _num(0.0, 0.0, 1e8, "W s^3/m^3", "propulsion power P = propulsion_k v^3 (0: from "
                                                         "drag_coefficient, frontal_area_m2 and propulsive_efficiency)"),
        "drag_coefficient": _num(0.2, 1e-4, 10.0, "", "drag coefficient Cd on the frontal area: k = 1025 Cd A / "
                                                      "(2 efficiency)"),
        "frontal_area_m2": _num(0.05, 1e-6, 1e3, "m^2", "frontal area A of the hull"),
        "propulsive_efficiency": _num(0.4, 1e-3, 1.0, "", "share of the electric propulsion power that becomes "
                                                          "thrust power"),
        "power_table": Key("list", None, doc="propulsion power as [[speed m/s, power W], ...] points (speeds "
                                             "increasing, powers not decreasing), interpolated monotonically "
                                             "(PCHIP) instead of the k v^3 law; must cover the speeds flown")},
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
        "weight_range": Key("irange", [2, 10], 0, 1000000, doc="random network: integer task weights, [min, max]"),
        "clearance_m": _num(100.0, 0.0, 1e5, "m", "random network: smallest distance from a waypoint to land"),
        "near_land_fraction": _num(0.0, 0.0, 1.0, "", "random network: share of the waypoints (rounded up) drawn "
                                                      "within near_land_m of land, still at least clearance_m "
                                                      "from it (ignored without land)"),
        "near_land_m": _num(1000.0, 1.0, 1e5, "m", "random network: what near_land_fraction counts as near land"),
        "waypoints_file": _str("", doc="survey: waypoints in lat/lon (CSV or GeoJSON), instead of a random network"),
        "tasks_file": _str("", doc="survey: tasks between the waypoints of waypoints_file (CSV)"),
        "positions": Key("list", None, unit="m", doc="explicit waypoints [[x, y, z], ...] in the local frame, "
                                                      "instead of a random network"),
        "task_edges": Key("list", None, doc="with positions: tasks [[from, to, weight], ...] (1-based waypoint "
                                             "numbers; weight in [0, 1e6])")},
    "mission": {
        "start": Key("ref", 1, doc="start waypoint: a 1-based number, or a name from the survey file"),
        "end": Key("ref", -1, doc="destination waypoint: a 1-based number or a survey name (default: the last)"),
        "time_budget_s": _num(10800.0, 0.0, 1e8, "s", "battery time of the mission"),
        "observation_noise": _num(0.1, 0.0, 10.0, "", "relative error of the current the vehicle measures "
                                                      "(without [forecast])"),
        "hold_s": _num(60.0, 1.0, 3600.0, "s", "safe fallback: when LOP-P finds no valid path the vehicle holds "
                                               "(or steps away from danger) this long, then re-plans"),
        "guard": _str("risk", ("risk", "reserve"), "the battery guard: risk (routes and checks keep P_home, the "
                                                    "probability of getting home, at least 1 - risk; docs/risk.md) "
                                                    "or reserve (a fixed reserve on the expected times, learned "
                                                    "from the legs' overruns); with vehicle.battery_wh: reserve "
                                                    "(on the expected energies; risk is refused: docs/energy.md)"),
        "risk": _num(0.001, 1e-6, 0.5, "", "guard = risk: eps, the largest accepted probability of not getting "
                                          "home; TOM-P's routes and the guard's checks keep P_home >= 1 - eps"),
        "recovery": Key("list", None, doc="waypoints where the vehicle may also be recovered (1-based numbers, or "
                                          "names with a survey file): when the battery guard cuts the route it "
                                          "goes to the nearest one it reaches with P_home >= 1 - risk (the "
                                          "destination counts as one); default: the destination only"),
        "reserve_fraction": _num(0.03, 0.0, 0.9, "", "guard = reserve: the smallest share of the remaining time "
                                                    "kept in reserve; the guard learns a larger one from the legs' "
                                                    "overruns (T_path / T_eps)"),
        "reserve_quantile": _num(0.9, 0.5, 1.0, "", "guard = reserve: the quantile of the observed T_path / T_eps "
                                                   "ratios the reserve covers"),
        "overrun_tolerance": _num(0.01, 0.0, 10.0, "", "the re-plan rule: TOM-P re-plans the route at a waypoint "
                                                      "when the leg took T_path > T_eps (1 + overrun_tolerance) + "
                                                      "overrun_tolerance_s (the paper's T_path > T_eps with a "
                                                      "tolerance); this is the share of T_eps (on a battery: "
                                                      "E_path > E_eps (1 + overrun_tolerance) + the energy of "
                                                      "overrun_tolerance_s at cruise power)"),
        "overrun_tolerance_s": _num(0.0, 0.0, 1e6, "s", "the re-plan rule's tolerance in seconds (see "
                                                        "overrun_tolerance)"),
        "depart": _rng(None, 0.0, 1e9, "s", "a departure window [t0, t1] of mission time: synchron run starts at "
                                            "the time in it whose planned route is best (most weight, then the "
                                            "least time or energy); default: at 0"),
        "depart_step_s": _num(0.0, 0.0, 1e9, "s", "the departure search's step (0: a 20th of the window)")},
    "uncertainty": {
        "members": _int(32, 2, 4096, "", "K: plausible truths of the current drawn for the risk estimates (a "
                                         "forecast ensemble file: its own members instead)"),
        "forecast_gain": _num(0.2, 0.0, 2.0, "", "with [forecast]: standard deviation of the forecast's relative "
                                                 "gain error (the truth is g times the forecast, g = 1 + N(0, s^2))"),
        "forecast_bias_m_s": _num(0.1, 0.0, 5.0, "m/s", "with [forecast]: standard deviation of the forecast's "
                                                        "bias per horizontal axis"),
        "path_sigma": _num(0.03, 0.0, 1.0, "", "a flown leg's relative time error against its estimate in the same "
                                               "current (LOP-P's path is not the edge's polyline), independent "
                                               "from leg to leg"),
        "evolve": Key("bool", True, doc="members continue the Lamb field's random walk after the measurement or "
                                        "forecast time (false: only its gain and bias are wrong)")},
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
        "route": Key("spec:route", "aco", doc="route planner spec (TOM-P), e.g. aco, milp, greedy or aco>milp; "
                                               "see synchron planners"),
        "path": Key("spec:path", "firefly", doc="path planner spec (LOP-P), e.g. firefly or firefly>casadi"),
        "budget": _str("work", ("work", "wall"), "work: planners run their work budgets (deterministic) under the "
                                                 "caps; wall: real time, the deadlines rule"),
        "route_budget_s": _num(5.0, 1e-3, 1e5, "s", "budget = wall: deadline of one route planner call"),
        "path_budget_s": _num(3.0, 1e-3, 1e5, "s", "budget = wall: deadline of one path planner call"),
        "route_cap_s": _num(60.0, 1e-3, 1e5, "s", "budget = work: wall-clock safety cap of one route planner call"),
        "path_cap_s": _num(30.0, 1e-3, 1e5, "s", "budget = work: wall-clock safety cap of one path planner call"),
        "replan_every_s": _num(0.0, 0.0, 1e6, "s", "period of the world updates (sonar sweep and LOP-P re-plan); "
                                                   "0: the current's update period, or 600 s when anything moves"),
        "objective": Key("objective", "time", doc="what the path planners minimise: \"time\", \"energy\", or a "
                                                  "weighted sum {time = a, energy = b} (energy counted in seconds "
                                                  "at the cruise speed's power; docs/energy.md)")},
    "leg": {
        "start": Key("vec3", [0.0, 0.0, 10.0], unit="m", doc="synchron path: start (x, y, z)"),
        "goal": Key("vec3", [3000.0, 0.0, 10.0], unit="m", doc="synchron path: goal (x, y, z)"),
        "start_time": _num(0.0, 0.0, 1e9, "s", "synchron path: mission time at the start"),
        "start_velocity": Key("vec3", [0.0, 0.0, 0.0], unit="m/s",
                               doc="synchron path: the vehicle's ground velocity at the start when the leg is "
                                   "planned on the move (the turn from its heading is judged); [0, 0, 0]: at "
                                   "rest, any heading"),
        "start_run": _num(1e6, 1e-3, 1e9, "m", "synchron path: the straight run flown on that heading before "
                                              "the start"),
        "depart": _rng(None, 0.0, 1e9, "s", "synchron path: a departure window [t0, t1] of mission time instead of "
                                            "start_time: the leg is planned for the start time in it with the best "
                                            "objective"),
        "depart_step_s": _num(0.0, 0.0, 1e9, "s", "synchron path: the departure search's step (0: a 20th of the "
                                                  "window)")},
}
OBSTACLE_KEYS = {"x": _num(None, unit="m", doc="centre, east; required"),
                  "y": _num(None, unit="m", doc="centre, north; required"),
                  "z": _num(10.0, 0.0, 11000.0, "m", "centre depth, positive down"),
                  "radius": _num(None, 0.0, 1e6, "m", "radius of the sphere; required"),
                  "sigma": _num(0.0, 0.0, 1e6, "m", "position uncertainty (standard deviation)"),
                  "moving": Key("bool", False, doc="whether it drifts with the current")}
#: the values of one survey area: the keys of a [[survey_areas]] table that a feature's properties of the same
#: names override (models.survey_areas reads both with these ranges)
SURVEY_AREA_VALUES = {
    "name": _str("", doc="the area's name in records and exports (default: the feature's name property, else "
                         "FILE-k, the file's stem and the feature's number)"),
    "weight": _num(1.0, 0.0, 1e6, "", "what surveying the whole area is worth to the route, like a task weight; "
                                      "its patterns share it by the water each covers"),
    "spacing_m": _num(None, 0.5, 1e5, "m", "distance between neighbouring survey lines (e.g. the sonar's swath): "
                                           "every surveyed point lies within half of it of a line; required, here "
                                           "or in every feature"),
    "depth_m": _num(None, 0.0, 11000.0, "m", "depth of the survey lines, positive down; give this or altitude_m"),
    "altitude_m": _num(None, 0.1, 11000.0, "m", "height of the survey lines above the sea floor (needs "
                                                "[bathymetry]); give this or depth_m"),
    "orientation_deg": Key("angle", "auto", -360.0, 360.0, unit="deg",
                           doc="the lines' compass direction (0 = north, 90 = east; 10 and 190 are the same "
                               "lines), or \"auto\": along the polygon's longest axis"),
}
SURVEY_AREA_KEYS = {
    "path": _str("", doc="the GIS vector file of the areas (GeoJSON, ESRI shapefile with its .prj, GeoPackage, "
                         "KML ...), relative to the scenario file's folder; required. Each Polygon or MultiPolygon "
                         "feature is one area; its properties named like the keys below override them"),
    "crs": _str("", doc="the file's coordinate reference system where it has none, or to override it, e.g. "
                        "\"EPSG:32754\" (default: the file's own; a GeoJSON file without one is WGS84)"),
    "layer": _str("", doc="the layer to read from a multi-layer file (default: the first)"),
    **SURVEY_AREA_VALUES,
}
TOP = {"base": _str("default", ("default", "none"),
                   "what the file's keys change: default, the default scenario (Gulf St Vincent, evolving Lamb "
                   "vortices, obstacles; `synchron run` with no file); none, an empty open-water world (every other "
                   "key at its default in docs/scenario.md)"),
       "seed": _int(7, 0, None, "", "root seed: the random network, obstacles, vortices and noise")}

#: what each table is, for the reference
TABLE_DOCS = {
    "": "Top-level keys.",
    "area": "The operating area, a box in the local frame (transverse Mercator centred on the origin).",
    "vehicle": "The AUV.",
    "current": "The true current. `kind` selects the model; only that kind's keys are allowed.",
    "forecast": "Optional: the current the planners believe (same keys as `[current]`); without it they see the "
                "truth measured with `mission.observation_noise`.",
    "current.vortices[]": "`kind = \"lamb\"`: one explicit vortex (`[[current.vortices]]` or an inline table).",
    "obstacles[]": "One known spherical obstacle (an array of tables).",
    "survey_areas[]": "Areas to survey, read from a GIS file (an array of tables, one per file). Each area becomes "
                      "lawnmower patterns clipped to the navigable water (docs/survey-areas.md); each pattern is a "
                      "task of the route between its entry and exit, with the pattern's travel time as its "
                      "duration, so TOM-P chooses which areas fit the battery. The keys after `layer` are the "
                      "areas' values; a feature's properties of the same names override them.",
    "random_obstacles": "Obstacles drawn at random (seeded).",
    "coast": "Land.",
    "bathymetry": "The sea floor.",
    "network": "The operation network: a random one (eq. 1), explicit `positions`, or a survey file.",
    "mission": "The mission TOM-P and LOP-P fly.",
    "uncertainty": "How wrong the planners' current may be, for the risk of not getting home (docs/risk.md) "
                   "and for the corners' margin (each corner judged at its ground speed plus k_sigma times this "
                   "error, docs/energy.md). "
                   "Without [forecast] the planners see the truth measured with a gain error of "
                   "`mission.observation_noise` and a bias of 0.2 times it (m/s per axis), the model the simulated "
                   "world draws its measurements from; with [forecast], the forecast is wrong by the gain and bias "
                   "below; a forecast ensemble file's members are the plausible truths.",
    "sonar": "The simulated forward-looking sonar that sweeps along every leg: obstacles it sees are measured "
             "afresh; one newly seen, or found outside its believed uncertainty, that comes too close to the rest "
             "of the path triggers an immediate LOP-P re-plan.",
    "planners": "Which planners, and their budgets.",
    "leg": "The single leg `synchron path` plans.",
}



def schema_tables() -> list[tuple[str, list]]:
    """Every table of the schema as (name, [(key, Key, note)]), in reference
    order; current-kind keys carry their kind as the note (``forecast`` has
    the same rows as ``current``: an empty list here)."""
    current = [("kind", CURRENT_COMMON["kind"], "")]
    current += [(k, spec, kind) for kind, keys in CURRENT_KINDS.items() for k, spec in keys.items()]

    def rows(schema):
        return [(k, spec, "") for k, spec in schema.items()]

    tables = [("", rows(TOP))]
    for name, schema in SCHEMA.items():
        tables.append((name, rows(schema)))
        if name == "vehicle":
            tables += [("current", current), ("forecast", []), ("current.vortices[]", rows(VORTEX_KEYS)),
                       ("obstacles[]", rows(OBSTACLE_KEYS)), ("survey_areas[]", rows(SURVEY_AREA_KEYS))]
    return tables


def schema_keys() -> list[str]:
    """The dotted name of every key the validator knows (``forecast`` keys are
    the ``current`` ones; array tables carry ``[]``)."""
    return sorted({f"{t}.{k}" if t else k for t, rows in schema_tables() for k, _, _ in rows})
