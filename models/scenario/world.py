"""The world factory: a validated scenario's current, terrain, obstacles, bathymetry, network and vehicle.

:class:`Scenario` holds the validated configuration
(:func:`models.scenario.validation.validate`) and builds each object of the
world the first time it is asked for, deterministically in the seed
(one random stream per object). What can only be checked once the world
exists (a waypoint or a leg's end on land, a file's grid too fine for memory,
random obstacles that do not fit) raises :class:`models.errors.ScenarioError`
naming the key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from models.errors import ScenarioError, shown_value
from models.scenario.schema import MAX_WAYPOINTS

__all__ = ["Scenario"]

#: random obstacles: give up after this many draws in a row that do not fit
_MAX_PLACEMENT_MISSES = 20_000


@dataclass
class Scenario:
    """A validated scenario; its methods build the world's objects (each once, then cached).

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
        """The vehicle's limits, its speed range and its energy model (``[vehicle]``)."""
        from models.vehicle import VehicleLimits

        v = self.config["vehicle"]
        return VehicleLimits(speed=v["speed"], max_yaw_rate=math.radians(v["max_yaw_rate_deg_s"]),
                             max_pitch=math.radians(v["max_pitch_deg"]), depth_range=tuple(v["depth"]),
                             speed_range=tuple(v["speed_range"]) if v["speed_range"] is not None else None,
                             energy=self.energy_model())

    def energy_model(self):
        """The vehicle's power draw and battery (:class:`models.energy.EnergyModel`)."""
        from models.energy import EnergyModel, drag_k

        v = self.config["vehicle"]
        k = v["propulsion_k"] or drag_k(v["drag_coefficient"], v["frontal_area_m2"], v["propulsive_efficiency"])
        table = tuple(tuple(p) for p in v["power_table"]) if v["power_table"] is not None else None
        return EnergyModel(hotel_w=v["hotel_w"], propulsion_k=k, table=table, battery_wh=v["battery_wh"] or None)

    def objective(self):
        """What the path planners minimise (``planners.objective``, :class:`models.energy.Objective`)."""
        from models.energy import ENERGY, TIME, Objective

        o = self.config["planners"]["objective"]
        if isinstance(o, dict):
            return Objective(time=o["time"], energy=o["energy"])
        return ENERGY if o == "energy" else TIME

    @property
    def on_battery(self) -> bool:
        """The mission's budget is the battery's energy (``vehicle.battery_wh`` > 0), not time."""
        return bool(self.config["vehicle"]["battery_wh"])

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
        if kind == "tidal":
            return ocean.TidalCurrent(c["u"], c["v"], c["amplitude_u"], c["amplitude_v"], c["period_s"], c["phase_s"])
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

            ensemble = self._ensemble(name)
            if ensemble is not None:
                return ensemble.mean()
            return netcdf.load_table(c, name, base_dir=self.base_dir, frame=self.frame(), x_range=self.x_range,
                                     y_range=self.y_range, depth_range=self.depth_range)
        raise AssertionError(kind)

    def _ensemble(self, name: str):
        """The members (:class:`models.ensemble.CurrentEnsemble`) of the netcdf
        table ``name`` when it is a forecast ensemble, else None (read once)."""
        key = f"ensemble:{name}"
        if key not in self._cache:
            from models import netcdf

            netcdf.check_time_bases({n: self.config[n] for n in ("current", "forecast")}, self.base_dir)
            self._cache[key] = netcdf.load_table_ensemble(
                self.config[name], name, base_dir=self.base_dir, frame=self.frame(), x_range=self.x_range,
                y_range=self.y_range, depth_range=self.depth_range)
        return self._cache[key]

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

    def uncertainty(self):
        """How wrong the planners' current may be
        (:class:`models.uncertainty.Uncertainty`, ``[uncertainty]``): the
        members of a ``[forecast]`` ensemble file; a ``[forecast]`` wrong by
        ``forecast_gain`` and ``forecast_bias_m_s``; without ``[forecast]``,
        the measurement error of ``mission.observation_noise`` (the model the
        simulated world measures with)."""
        if "uncertainty" not in self._cache:
            from models.uncertainty import Uncertainty

            u = self.config["uncertainty"]
            kw = dict(path_sigma=u["path_sigma"], evolve=u["evolve"], seed=self.seed)
            f = self.config["forecast"]
            ensemble = self._ensemble("forecast") if f is not None and f["kind"] == "netcdf" else None
            if ensemble is not None:
                model = Uncertainty.for_ensemble(ensemble.members, **kw)
            elif f is not None:
                model = Uncertainty(members=u["members"], forecast_gain_sigma=u["forecast_gain"],
                                    forecast_bias_sigma_m_s=u["forecast_bias_m_s"], mode="forecast", **kw)
            else:
                model = Uncertainty.for_measurement(self.config["mission"]["observation_noise"],
                                                    members=u["members"], **kw)
            self._cache["uncertainty"] = model
        return self._cache["uncertainty"]

    def recovery_nodes(self) -> tuple:
        """The 0-based waypoints of ``mission.recovery`` (names looked up in the survey file)."""
        refs = self.config["mission"]["recovery"]
        if not refs:
            return ()
        n = self.config["network"]
        if n["waypoints_file"]:
            from models.survey import read_survey

            survey = read_survey(self._path(n["waypoints_file"]),
                                 tasks_path=self._path(n["tasks_file"]) if n["tasks_file"] else None)
            return tuple(dict.fromkeys(survey.index_of(r, "mission.recovery") for r in refs))
        return tuple(dict.fromkeys(int(r) - 1 for r in refs))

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
                    hint = (" (the default scenario's coast: set coast.source, or base = \"none\" for open water)"
                            if self.config["base"] == "default" else "")
                    raise ScenarioError("area", f"with coast.source = gulf-st-vincent: {exc}{hint}") from None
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
        forecast, or the truth when there is no forecast, and stay in water)."""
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
            for c, rad, moves in _random_obstacles(self._rng(30), r, self.bounds, self.network().positions,
                                                   self.terrain()):
                centres.append(c)
                radius.append(rad)
                sigma.append(r["sigma_fraction"] * rad)
                moving.append(moves)
        drift = self.forecast() or self.current()
        obs = Obstacles(np.array(centres, float).reshape(-1, 3), np.array(radius, float),
                        np.array(sigma, float), np.array(moving, bool), drift=drift if any(moving) else None,
                        seed=self.seed, land=self.terrain() if any(moving) else None)
        self._cache["obstacles"] = obs
        return obs

    def survey_areas(self) -> list:
        """The areas to survey (:class:`models.survey_areas.SurveyArea`, local
        frame), read from each ``[[survey_areas]]`` table's file with the
        table's values as defaults; ScenarioError naming the table's key
        (``survey_areas[0].path``, ``survey_areas[0].spacing_m``, ...)."""
        if "survey_areas" not in self._cache:
            from models.scenario.schema import SURVEY_AREA_VALUES

            areas = []
            for i, t in enumerate(self.config["survey_areas"]):
                from models.survey_areas import read_survey_areas  # (pyproj) only where there are areas

                defaults = {k: t[k] for k in SURVEY_AREA_VALUES if t[k] is not None and t[k] != ""}
                areas += read_survey_areas(self._path(t["path"]), self.frame(), key=f"survey_areas[{i}]",
                                           defaults=defaults, crs=t["crs"] or None, layer=t["layer"] or None)
            self._cache["survey_areas"] = areas
        return self._cache["survey_areas"]

    # -------------------------------------------------------------- checks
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


def _random_obstacles(rng: np.random.Generator, r: dict, bounds, waypoints: np.ndarray, terrain):
    """The ``[random_obstacles]`` draw: ``r["count"]`` spheres (centre [x, y, z] m, radius m,
    moving) in the box ``bounds`` (x, y, depth ranges, m), ``keep_clear_m`` from every waypoint
    and clear of land; ScenarioError naming random_obstacles.count when they do not fit."""
    (x_range, y_range, depth) = bounds
    out = []
    misses = 0
    for _ in range(200 * r["count"]):
        if len(out) >= r["count"] or misses >= _MAX_PLACEMENT_MISSES:
            break
        rad = rng.uniform(*r["radius_range"])
        c = np.array([rng.uniform(*x_range), rng.uniform(*y_range), rng.uniform(*depth)])
        gap = np.linalg.norm(waypoints - c, axis=1).min()
        misses += 1
        if gap < rad + r["keep_clear_m"]:
            continue
        if terrain.has_land and terrain.signed_distance(c[None, :2])[0] < rad:
            continue
        misses = 0
        out.append((list(c), rad, bool(rng.uniform() < r["moving_fraction"])))
    if len(out) < r["count"]:
        raise ScenarioError("random_obstacles.count", f"only {len(out)} of {r['count']} obstacles fit in the "
                                                      f"area away from the waypoints and land (radius_range "
                                                      f"{shown_value(r['radius_range'])} m, keep_clear_m "
                                                      f"{r['keep_clear_m']:g} m)")
    return out
