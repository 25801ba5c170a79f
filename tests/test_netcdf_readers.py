"""Real ocean-model files the readers used to refuse (issue 24, items 1-4) and
forecast ensembles from files (issue 23, item 2).

Every file is written by the test, ROMS/CROCO-like with the attributes and
shapes of the files users bring: a Norwegian 4 km ROMS subset with zero
``lat_u``/``lon_u``/``lat_psi`` placeholders and u/v on the rho grid's shape
(21 x 31), a CROCO history file without coordinates beside its grid file,
time in "second" without a date, three daily files with a duplicate time and
a gap, a polar-stereographic 20 km grid, an ensemble dimension, one file per
member. The velocities are known functions of position, so each test checks
the values the reader gives, and each scenario carries a valid firefly leg."""
import json

import numpy as np
import pytest
import xarray as xr

from models.ensemble import CurrentEnsemble
from models.geo import LocalFrame
from models.netcdf import NODE_TOLERANCE, load_current, load_ensemble
from models.ocean import GriddedCurrent
from models.scenario import ScenarioError, load_scenario
from synchron.cli import main
from tests.test_netcdf_models import WCOFS, node, rotated_grid, wcofs_rho_expected

FRAME = LocalFrame(68.0, 13.0)  # off Lofoten, where the Norwegian 4 km model runs
THETA = 25.0  # degrees: the grid's x axis points this far north of east
BOX = dict(x_range=(0.0, 12000.0), y_range=(0.0, 12000.0))
FIREFLY = "firefly:fireflies=8,iterations=4"
DEG_N, DEG_E = {"units": "degree_north"}, {"units": "degree_east"}


def east_north(x, y, k=0):
    """The true current (m/s) at local x, y (m) in snapshot k: linear in
    position, so every interpolation the reader does reproduces it."""
    return 0.25 + 4e-6 * x - 2e-6 * y + 0.01 * k, -0.1 + 1e-6 * x + 3e-6 * y


def grid_relative(E, N, theta_deg=THETA):
    th = np.radians(theta_deg)
    return E * np.cos(th) + N * np.sin(th), -E * np.sin(th) + N * np.cos(th)


def nordic_grid(n=(21, 31)):
    """lat/lon (rows, cols) of a rotated 4 km grid around FRAME and the local x, y of its nodes."""
    lat, lon = rotated_grid(FRAME, THETA, n=n, d=4000.0, origin=(-30000.0, -40000.0))
    px, py = FRAME.to_local(lat, lon)
    return lat, lon, px, py


def s_terms(ns=6):
    s_rho = (np.arange(1, ns + 1) - ns - 0.5) / ns
    return {"Cs_r": ("s_rho", s_rho), "hc": ((), 20.0), "Vtransform": ((), 2)}, s_rho


def roms_subset(path, times_h=(0.0, 1.0), time_units="seconds since 2020-01-01", snapshot0=0, zeta=0.0):
    """A ROMS subset as a thredds subsetting service writes it: u, v on
    (ocean_time, s_rho, eta_u, xi_u) / (..., eta_v, xi_v) of the rho grid's
    shape 21 x 31, lat_u/lon_u/lat_v/lon_v/lat_psi/lon_psi all zero, lat_rho,
    lon_rho and angle valid. Snapshot k of the file is east_north(., ., snapshot0 + k)."""
    lat, lon, px, py = nordic_grid()
    nt, ns = len(times_h), 6
    ug, vg = np.empty((nt, ns) + lat.shape), np.empty((nt, ns) + lat.shape)
    for k in range(nt):
        ug[k], vg[k] = grid_relative(*east_north(px, py, snapshot0 + k))
    terms, s_rho = s_terms(ns)
    zero, rho = np.zeros(lat.shape), ("eta_rho", "xi_rho")
    coords = {"lat_rho": (rho, lat, DEG_N), "lon_rho": (rho, lon, DEG_E), "s_rho": ("s_rho", s_rho),
              "ocean_time": ("ocean_time", 3600.0 * np.asarray(times_h, float), {"units": time_units})}
    for g in ("u", "v", "psi"):
        coords[f"lat_{g}"] = ((f"eta_{g}", f"xi_{g}"), zero, DEG_N)
        coords[f"lon_{g}"] = ((f"eta_{g}", f"xi_{g}"), zero, DEG_E)
    speed = {"units": "meter second-1"}
    data = {"u": (("ocean_time", "s_rho", "eta_u", "xi_u"), ug, {**speed, "long_name": "u-momentum component"}),
            "v": (("ocean_time", "s_rho", "eta_v", "xi_v"), vg, {**speed, "long_name": "v-momentum component"}),
            "zeta": (("ocean_time",) + rho, np.full((nt,) + lat.shape, zeta), {"units": "meter"}),
            "angle": (rho, np.full(lat.shape, np.radians(THETA)), {"units": "radians"}),
            "mask_rho": (rho, np.ones(lat.shape)), "h": (rho, np.full(lat.shape, 200.0), {"units": "meter"}),
            **terms}
    ds = xr.Dataset(data, coords=coords)
    ds["u"].attrs["coordinates"] = "lon_u lat_u s_rho ocean_time"
    ds["v"].attrs["coordinates"] = "lon_v lat_v s_rho ocean_time"
    ds.to_netcdf(path)
    return path


def scenario(tmp_path, current, extra="", name="s.toml", leg="start = [2000, 2000, 5]\ngoal = [9000, 7000, 5]"):
    p = tmp_path / name
    p.write_text('base = "none"\n'
                 f'[area]\nx = [0, 12000]\ny = [0, 12000]\ndepth = [0, 20]\norigin_lat = {FRAME.origin_lat}\n'
                 f'origin_lon = {FRAME.origin_lon}\n[current]\nkind = "netcdf"\n{current}\n{extra}\n[leg]\n{leg}\n')
    return p


def assert_firefly_leg(capsys, toml):
    """The scenario loads and `synchron path` flies a valid firefly leg in its current."""
    assert main(["path", str(toml), "--planner", FIREFLY, "--time-budget", "60", "--seed", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["valid"] and out["violation"] == 0 and out["travel_time_s"] > 0


def field_reading(capsys, toml, at="6000,6000,5"):
    """The `synchron field` JSON's reading lines and the text summary."""
    assert main(["field", str(toml), "--at", at, "--json"]) == 0
    reading = json.loads(capsys.readouterr().out)["current"]["reading"]
    assert main(["field", str(toml), "--at", at]) == 0
    return reading, capsys.readouterr().out


def exit_2(capsys, argv, key):
    """The command refuses with exit 2 and one line naming ``key``; returns the line."""
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{key}:" in err, err
    return err


def points(n=60, seed=3, depth=(1.0, 20.0)):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 12000, n), rng.uniform(0, 12000, n), rng.uniform(*depth, n)])


def assert_field(g, k, t, tol=1e-6):
    pts = points()
    c = g.velocity(pts, t)
    E, N = east_north(pts[:, 0], pts[:, 1], k)
    assert np.abs(c[:, 0] - E).max() < tol and np.abs(c[:, 1] - N).max() < tol


# --------------------------------------------------------------------------- 1. placeholder and separate coordinates


def test_zero_staggered_coordinates_fall_back_to_rho_on_the_rho_shape(tmp_path, capsys):
    p = roms_subset(tmp_path / "nordic.nc")
    toml = scenario(tmp_path, 'path = "nordic.nc"')
    g = load_scenario(toml).current()
    assert_field(g, 0, 0.0)
    assert_field(g, 1, 3600.0)  # rotated by the rho grid's angle: east/north as the model meant
    raw = load_current(p, frame=FRAME, depth_range=(0, 20), components="east-north", **BOX)
    assert abs(raw.velocity(np.array([[6000.0, 6000.0, 5.0]]))[0, 1] - east_north(6000.0, 6000.0)[1]) > 0.05
    reading, text = field_reading(capsys, toml)
    fallback = [r for r in reading if r.startswith("coordinates:")]
    assert fallback == ["coordinates: 'lat_u' is constant (0), 'lat_v' is constant (0): u, v are on the rho grid's "
                        "shape (21 x 31), read at lat_rho/lon_rho"]
    assert "turned to east/north by 'angle'" in text and fallback[0] in text
    assert_firefly_leg(capsys, toml)


def test_zero_lat_u_on_a_c_grid_reads_at_the_rho_mid_points_and_zero_lat_rho_is_exit_2(tmp_path, capsys):
    with xr.open_dataset(WCOFS) as ds:
        good = ds.load()
    broken = good.copy()
    broken["lat_u"] = good.lat_u * 0.0
    broken.to_netcdf(tmp_path / "broken.nc")
    j, i = 42, 6
    g = load_current(tmp_path / "broken.nc", frame=LocalFrame(*node(good, (j, i))), x_range=(0, 2000),
                     y_range=(0, 2000))
    expected, _ = wcofs_rho_expected(good, j, i, 2)
    assert np.abs(g.velocity(np.array([[0.0, 0.0, 0.0]]), g.t[2])[0, :2] - expected).max() < 1e-6
    assert "coordinates: 'lat_u' is constant (0): u_sur is between the rho nodes, read at the mid-points of " \
        "lat_rho/lon_rho" in g.reading
    broken["lat_rho"] = good.lat_rho * 0.0  # nothing left to read the nodes' positions from
    broken.to_netcdf(tmp_path / "broken2.nc")
    toml = tmp_path / "s.toml"
    toml.write_text('base = "none"\n[area]\norigin_lat = 44.6\norigin_lon = -124.6\n[current]\nkind = "netcdf"\n'
                    'path = "broken2.nc"\n[leg]\nstart = [100, 100, 0]\ngoal = [900, 900, 0]\n')
    err = exit_2(capsys, ["path", toml, "--planner", "straight"], "current.path")
    assert "latitude 'lat_rho' has the same value (0)" in err


def croco_history(path, grid_path=None, n=(21, 31), times_s=(0.0, 3600.0, 7200.0), grid_dims=("eta_rho", "xi_rho")):
    """A CROCO history file (u on (time, eta_rho, xi_u), v on (time, eta_v,
    xi_rho), time in "second" since the run began, no coordinates at all) and,
    if asked, its grid file (lat_rho, lon_rho, angle, mask_rho, h on ``grid_dims``)."""
    lat, lon, px, py = nordic_grid(n)
    nt = len(times_s)
    ug, vg = np.empty((nt,) + lat.shape), np.empty((nt,) + lat.shape)
    for k in range(nt):
        ug[k], vg[k] = grid_relative(*east_north(px, py, k))
    u_face, v_face = 0.5 * (ug[:, :, 1:] + ug[:, :, :-1]), 0.5 * (vg[:, 1:] + vg[:, :-1])
    xr.Dataset({"u": (("time", "eta_rho", "xi_u"), u_face, {"units": "meter second-1"}),
                "v": (("time", "eta_v", "xi_rho"), v_face, {"units": "meter second-1"})},
               coords={"time": ("time", np.asarray(times_s), {"units": "second",
                                                              "long_name": "time since initialization"})}
               ).to_netcdf(path)
    if grid_path is not None:
        ny, nx = lat.shape
        xr.Dataset({"lat_rho": (grid_dims, lat, DEG_N), "lon_rho": (grid_dims, lon, DEG_E),
                    "angle": (grid_dims, np.full(lat.shape, np.radians(THETA))),
                    "mask_rho": (grid_dims, np.ones(lat.shape)), "h": (grid_dims, np.full(lat.shape, 150.0)),
                    "mask_u": (("eta_rho", "xi_u"), np.ones((ny, nx - 1)))}).to_netcdf(grid_path)
    return path


def test_a_grid_file_beside_a_history_file(tmp_path, capsys):
    croco_history(tmp_path / "croco_his.nc", tmp_path / "croco_grd.nc")
    extra = '[bathymetry]\nsource = "current-file"\n[coast]\nsource = "current-mask"\nresolution_m = 500\n'
    toml = scenario(tmp_path, 'path = "croco_his.nc"\ngrid = "croco_grd.nc"', extra)
    scen = load_scenario(toml)
    g = scen.current()
    assert np.allclose(g.t, [0.0, 3600.0, 7200.0])  # "second" without a date: relative model time
    for k in range(3):
        assert_field(g, k, 3600.0 * k, tol=1e-5)
    b = scen.bathymetry()  # the grid file's h, its mask the coast
    assert b.source.startswith("croco_grd.nc:h") and abs(b.seafloor_depth([6000.0, 6000.0]) - 150.0) < 1e-9
    assert not scen.terrain().has_land
    reading, text = field_reading(capsys, toml)
    assert any(r.startswith("grid: croco_grd.nc: lat_rho, lon_rho, angle, mask_rho, h") for r in reading)
    assert any("on a C grid: averaged to the rho points" in r for r in reading)
    assert "coordinates: u, v have none of their own: u, v are between the rho nodes, read at the mid-points of " \
        "lat_rho/lon_rho" in reading
    assert "time: relative (units 'second', no reference date)" in text
    assert_firefly_leg(capsys, toml)
    # without the grid file the history file has no coordinates: exit 2 naming the path
    err = exit_2(capsys, ["path", scenario(tmp_path, 'path = "croco_his.nc"', name="nogrid.toml"), "--planner",
                          "straight"], "current.path")
    assert "no latitude/longitude coordinates" in err


@pytest.mark.parametrize("case, words", [("size", "dimension 'eta_rho' has 22 nodes in the grid file and 21"),
                                         ("names", "none of its 2-D latitude/longitude arrays")])
def test_a_grid_file_that_does_not_fit_is_exit_2_naming_the_grid_key(tmp_path, capsys, case, words):
    croco_history(tmp_path / "his.nc")
    if case == "size":
        croco_history(tmp_path / "other.nc", tmp_path / "grd.nc", n=(22, 31))
    else:
        croco_history(tmp_path / "other.nc", tmp_path / "grd.nc", grid_dims=("y", "x"))
    toml = scenario(tmp_path, 'path = "his.nc"\ngrid = "grd.nc"')
    err = exit_2(capsys, ["path", toml, "--planner", "straight"], "current.grid")
    assert words in err and "grd.nc does not fit his.nc" in err
    exit_2(capsys, ["path", scenario(tmp_path, 'path = "his.nc"\ngrid = "none.nc"', name="t.toml"), "--planner",
                    "straight"], "current.grid")


# --------------------------------------------------------------------------- 2. relative model time


def test_relative_time_starts_at_the_first_time_or_an_offset(tmp_path, capsys):
    croco_history(tmp_path / "his.nc", tmp_path / "grd.nc", times_s=(86400.0, 90000.0, 93600.0))
    common = 'path = "his.nc"\ngrid = "grd.nc"'
    g = load_scenario(scenario(tmp_path, common)).current()
    assert np.allclose(g.t, [0.0, 3600.0, 7200.0])  # mission time 0 = the file's first time (model 24 h)
    toml = scenario(tmp_path, common + '\nstart_time = "90 min"', name="offset.toml")
    g = load_scenario(toml).current()
    assert np.allclose(g.t, [-5400.0, -1800.0, 1800.0])
    assert_field(g, 1, -1800.0, tol=1e-5)
    reading, _ = field_reading(capsys, toml)
    assert any("mission time 0 = its first time + 1.50 h" in r for r in reading)
    assert_firefly_leg(capsys, toml)
    # a date puts the relative file on the calendar: the date of its time 0
    with pytest.warns(UserWarning, match="24.00 h before the file's first time"):
        g = load_scenario(scenario(tmp_path, common + '\nstart_time = "2021-05-01T00:00"', name="d.toml")).current()
    assert np.allclose(g.t, [86400.0, 90000.0, 93600.0])
    for bad, words in (('"6 parsecs"', "not a unit of time"), ('"3 months"', "not a unit of time"),
                       ('"3600"', "needs a unit for an offset"),
                       ('"yesterday"', "or an offset from the file's first time")):
        err = exit_2(capsys, ["path", scenario(tmp_path, common + f"\nstart_time = {bad}", name="b.toml")],
                     "current.start_time")
        assert words in err


def test_a_dated_and_a_relative_source_need_a_date(tmp_path, capsys):
    croco_history(tmp_path / "his.nc", tmp_path / "grd.nc")
    roms_subset(tmp_path / "dated.nc")
    forecast = '[forecast]\nkind = "netcdf"\npath = "his.nc"\ngrid = "grd.nc"\n'
    toml = scenario(tmp_path, 'path = "dated.nc"', forecast)
    err = exit_2(capsys, ["path", toml, "--planner", "straight"], "forecast.start_time")
    assert "his.nc's times are relative" in err and "current's file is dated" in err
    toml = scenario(tmp_path, 'path = "dated.nc"\nstart_time = "2020-01-01T00:00"',
                    forecast + 'start_time = "2020-01-01T00:00"\n', name="dates.toml")
    scen = load_scenario(toml)
    assert np.allclose(scen.forecast().t, [0.0, 3600.0, 7200.0]) and np.allclose(scen.current().t, [0.0, 3600.0])
    assert_firefly_leg(capsys, toml)


# --------------------------------------------------------------------------- 3. one file per day


def test_three_daily_files_with_a_duplicate_and_a_gap_are_one_field(tmp_path, capsys):
    # day 1: 0..24 h, day 2: 24..42 h (24 h twice), day 4: 72..90 h (day 3 missing: a 30 h gap)
    days = {"nordic_d1.nc": ((0.0, 6.0, 12.0, 18.0, 24.0), 0), "nordic_d2.nc": ((24.0, 30.0, 36.0, 42.0), 10),
            "nordic_d4.nc": ((72.0, 78.0, 84.0, 90.0), 20)}
    for name, (hours, k0) in days.items():
        roms_subset(tmp_path / name, times_h=hours, time_units="seconds since 2022-03-01", snapshot0=k0)
    toml = scenario(tmp_path, 'path = ["nordic_d4.nc", "nordic_d1.nc", "nordic_d2.nc"]', "")
    with pytest.warns(UserWarning, match=r"a gap longer than their step of 6.00 h: 30.00 h between "
                                         r"2022-03-02T18:00 \(nordic_d2.nc\) and 2022-03-04T00:00 \(nordic_d4.nc\)"):
        g = load_scenario(toml).current()
    hours = np.array([0, 6, 12, 18, 24, 30, 36, 42, 72, 78, 84, 90], float)
    assert np.allclose(g.t, hours * 3600.0)
    snapshots = [0, 1, 2, 3, 4, 11, 12, 13, 20, 21, 22, 23]  # 24 h is day 1's (listed before day 2)
    for k, t in zip(snapshots, g.t):
        assert_field(g, k, t)
    with pytest.warns(UserWarning, match="gap"):
        reading, _ = field_reading(capsys, toml)
    assert "series: 3 files ordered by their times (1 time two files held dropped, 1 gap longer than 1.5 steps)" \
        in reading
    with pytest.warns(UserWarning, match="gap"):
        assert_firefly_leg(capsys, toml)


# --------------------------------------------------------------------------- 4. regridding keeps the file's values


def polar_stereographic(path, cell_m=20000.0, n=(30, 30)):
    """A curvilinear 20 km grid regular in a north polar stereographic
    projection (lon_0 -45, true at 70 N; so rotated against east by about 60
    degrees near 78 N, 15 E), east/north currents varying over ~100 km; returns
    the file's node values."""
    from pyproj import Transformer

    to_geo = Transformer.from_crs("+proj=stere +lat_0=90 +lat_ts=70 +lon_0=-45 +datum=WGS84", "EPSG:4326",
                                  always_xy=True)
    to_xy = Transformer.from_crs("EPSG:4326", "+proj=stere +lat_0=90 +lat_ts=70 +lon_0=-45 +datum=WGS84",
                                 always_xy=True)
    x0, y0 = to_xy.transform(15.0, 78.0)
    X, Y = np.meshgrid(x0 + cell_m * (np.arange(n[1]) - n[1] // 2), y0 + cell_m * (np.arange(n[0]) - n[0] // 2))
    lon, lat = to_geo.transform(X, Y)
    E = 0.2 * np.sin(2 * np.pi * X / 150e3) * np.cos(2 * np.pi * Y / 110e3)
    N = 0.15 * np.cos(2 * np.pi * X / 130e3) + 0.05
    xr.Dataset({"uo": (("y", "x"), E, {"units": "m s-1", "standard_name": "eastward_sea_water_velocity"}),
                "vo": (("y", "x"), N, {"units": "m s-1", "standard_name": "northward_sea_water_velocity"})},
               coords={"latitude": (("y", "x"), lat, {"units": "degrees_north"}),
                       "longitude": (("y", "x"), lon, {"units": "degrees_east"})}).to_netcdf(path)
    return lat, lon, E, N


def node_error(g, frame, lat, lon, E, N, box):
    px, py = frame.to_local(lat, lon)
    inside = (px >= box[0][0]) & (px <= box[0][1]) & (py >= box[1][0]) & (py <= box[1][1])
    c = g.velocity(np.column_stack([px[inside], py[inside], np.zeros(inside.sum())]))
    return np.hypot(c[:, 0] - E[inside], c[:, 1] - N[inside]).max(), np.hypot(E[inside], N[inside]).max(), inside.sum()


def test_default_regrid_reproduces_a_curvilinear_files_nodes_within_1_percent(tmp_path, monkeypatch):
    frame = LocalFrame(78.0, 15.0)
    box = ((-100e3, 100e3), (-100e3, 100e3))
    lat, lon, E, N = polar_stereographic(tmp_path / "arctic.nc")
    g = load_current(tmp_path / "arctic.nc", frame=frame, x_range=box[0], y_range=box[1])
    err, top, n = node_error(g, frame, lat, lon, E, N, box)
    assert n > 80 and err <= NODE_TOLERANCE * top  # within 1 % of the file's largest speed at its nodes
    line = [r for r in g.reading if r.startswith("regrid:")][0]
    assert f"at the file's {n} nodes in the area" in line and float(line.split("(")[2].split(" %")[0]) <= 1.0
    # half the file's spacing (the default before) misses the nodes by several per cent
    coarse = load_current(tmp_path / "arctic.nc", frame=frame, x_range=box[0], y_range=box[1], resolution_m=10000.0)
    err_coarse, _, _ = node_error(coarse, frame, lat, lon, E, N, box)
    assert err_coarse > 3 * NODE_TOLERANCE * top
    assert g.x[1] - g.x[0] < 10000.0
    # where the size bound stops the refinement first, a warning and the reading say so
    monkeypatch.setattr("models.ncregrid.AUTO_MAX_VALUES", 3000)
    with pytest.warns(UserWarning, match="the automatic regrid stops at .* not 1 %; set resolution_m"):
        small = load_current(tmp_path / "arctic.nc", frame=frame, x_range=box[0], y_range=box[1])
    assert small.x.size * small.y.size <= 3000 and "the size bound keeps the grid from being finer" in small.reading[-1]


# --------------------------------------------------------------------------- 5. forecast ensembles


def ensemble_file(path, k_members=4, dim="member", realization=False):
    """A CF file (uo/vo on lat/lon, hourly) whose member k is east_north + (0.02 k, -0.01 k)."""
    lat = np.linspace(67.9, 68.2, 12)
    lon = np.linspace(12.8, 13.5, 14)
    Lat, Lon = np.meshgrid(lat, lon, indexing="ij")
    px, py = FRAME.to_local(Lat, Lon)
    E, N = east_north(px, py)
    k = np.arange(k_members)[:, None, None, None]
    u = np.broadcast_to(E + 0.02 * k, (k_members, 2) + E.shape).copy()
    v = np.broadcast_to(N - 0.01 * k, (k_members, 2) + E.shape).copy()
    dims = (dim, "time", "lat", "lon")
    coords = {"time": ("time", [0.0, 1.0], {"units": "hours since 2024-06-01"}),
              "lat": ("lat", lat, {"units": "degrees_north"}), "lon": ("lon", lon, {"units": "degrees_east"})}
    if realization:
        coords[dim] = (dim, np.arange(1, k_members + 1), {"standard_name": "realization"})
    xr.Dataset({"uo": (dims, u, {"units": "m s-1"}), "vo": (dims, v, {"units": "m s-1"})},
               coords=coords).to_netcdf(path)
    return path


def assert_members(ens, K):
    pts = points(40)
    E, N = east_north(pts[:, 0], pts[:, 1])
    c = ens.velocities(pts, 1800.0)
    assert c.shape == (K, 40, 3)
    for k in range(K):
        assert np.abs(c[k, :, 0] - (E + 0.02 * k)).max() < 1e-6 and np.abs(c[k, :, 1] - (N - 0.01 * k)).max() < 1e-6
    m = ens.mean().velocity(pts, 1800.0)
    assert np.abs(m[:, 0] - (E + 0.01 * (K - 1))).max() < 1e-6 and np.abs(m[:, 1] - (N - 0.005 * (K - 1))).max() < 1e-6


@pytest.mark.parametrize("dim, realization", [("member", False), ("M", True)])
def test_an_ensemble_dimension_is_read_as_k_members(tmp_path, capsys, dim, realization):
    p = ensemble_file(tmp_path / "ens.nc", dim=dim, realization=realization)
    ens = load_ensemble(p, frame=FRAME, **BOX)
    assert isinstance(ens, CurrentEnsemble) and ens.K == 4 and all(isinstance(m, GriddedCurrent) for m in ens.members)
    assert ens.labels == (("1", "2", "3", "4") if realization else ("0", "1", "2", "3"))
    assert ens.stacked().shape == (4, 2, 1, ens.y.size, ens.x.size, 3) and np.allclose(ens.t, [0.0, 3600.0])
    assert_members(ens, 4)
    # the deterministic reader gives the mean; a scenario naming the file loads and flies on it
    g = load_current(p, frame=FRAME, **BOX)
    assert np.allclose(g.u, ens.mean().u, equal_nan=True)
    toml = scenario(tmp_path, 'path = "ens.nc"')
    assert np.allclose(load_scenario(toml).current().u, g.u)
    reading, _ = field_reading(capsys, toml)
    assert f"ensemble: 4 members along the dimension '{dim}'" in reading[-2]
    assert reading[-1].startswith("ensemble: the mean of the 4 members is the field")
    assert_firefly_leg(capsys, toml)
    with pytest.raises(ScenarioError, match="no ensemble dimension"):
        load_ensemble(roms_subset(tmp_path / "det.nc"), frame=FRAME, **BOX)


def test_a_forecast_ensemble_file_is_the_uncertainty_of_the_mission(tmp_path):
    """[forecast] naming an ensemble file: the planners fly on the members' mean and the risk
    estimates draw the file's K members (scenario.uncertainty(), mode ensemble), read once; a
    deterministic forecast file is a forecast wrong by [uncertainty]'s gain and bias."""
    ensemble_file(tmp_path / "ens.nc")
    roms_subset(tmp_path / "det.nc")
    head = (f'[area]\nx = [0, 12000]\ny = [0, 12000]\ndepth = [0, 20]\norigin_lat = {FRAME.origin_lat}\n'
            f'origin_lon = {FRAME.origin_lon}\n[current]\nkind = "uniform"\nu = 0.2\n[forecast]\nkind = "netcdf"\n')
    (tmp_path / "e.toml").write_text(head + 'path = "ens.nc"\n[uncertainty]\nmembers = 64\npath_sigma = 0.05\n')
    scen = load_scenario(tmp_path / "e.toml")
    model = scen.uncertainty()
    assert model.mode == "ensemble" and model.members == 4 and model.path_sigma == 0.05
    ens = model.members_of(scen.forecast(), 0.0)
    pts = points(20)
    E, N = east_north(pts[:, 0], pts[:, 1])
    for k, f in enumerate(ens.fields):
        assert np.abs(f.velocity(pts, 1800.0)[:, 0] - (E + 0.02 * k)).max() < 1e-6
    assert np.abs(scen.forecast().velocity(pts, 1800.0)[:, 0] - (E + 0.03)).max() < 1e-6  # the mean of 4
    assert scen.forecast() is scen._ensemble("forecast").mean()  # the file was read once
    (tmp_path / "d.toml").write_text(head + 'path = "det.nc"\n[uncertainty]\nforecast_gain = 0.3\n')
    model = load_scenario(tmp_path / "d.toml").uncertainty()
    assert model.mode == "forecast" and model.forecast_gain_sigma == 0.3 and model.members == 32


def test_one_file_per_member(tmp_path, capsys):
    for k in range(3):  # member k: zeta k * 0.5 m (other s-level depths), snapshot k's field
        roms_subset(tmp_path / f"fc_{k:02d}.nc", snapshot0=k, zeta=0.5 * k)
    ens = load_ensemble(members=str(tmp_path / "fc_*.nc"), frame=FRAME, depth_range=(0, 20), **BOX)
    assert ens.K == 3 and ens.labels == ("fc_00.nc", "fc_01.nc", "fc_02.nc")
    pts = points(30)
    E, N = east_north(pts[:, 0], pts[:, 1])
    c = ens.velocities(pts, 0.0)
    for k in range(3):
        assert np.abs(c[k, :, 0] - (E + 0.01 * k)).max() < 1e-6 and np.abs(c[k, :, 1] - N).max() < 1e-6
    toml = scenario(tmp_path, 'members = "fc_*.nc"')
    g = load_scenario(toml).current()
    assert np.abs(g.velocity(pts, 0.0)[:, 0] - (E + 0.01)).max() < 1e-6  # the mean of the three
    reading, _ = field_reading(capsys, toml)
    assert any(r.startswith("ensemble: 3 members, one per file (fc_00.nc, fc_01.nc, fc_02.nc)") for r in reading)
    assert_firefly_leg(capsys, toml)
    # members must share their times; path and members do not go together
    roms_subset(tmp_path / "fc_03.nc", times_h=(0.0, 2.0))
    err = exit_2(capsys, ["path", toml, "--planner", "straight"], "current.members")
    assert "member fc_03.nc has different times from member fc_00.nc" in err
    exit_2(capsys, ["path", scenario(tmp_path, 'path = "fc_00.nc"\nmembers = "fc_*.nc"', name="both.toml")],
           "current.members")
