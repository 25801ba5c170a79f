"""NetCDF currents: each product flavour written with xarray to tmp_path, read
back through models.netcdf.load_current and checked against the analytic field
used to write it (u linear in lon, v linear in lat, both changing with depth
and time), plus fill values, time and depth conventions and the errors."""
import warnings
from datetime import datetime

import numpy as np
import pytest
import xarray as xr

from models.geo import LocalFrame
from models.netcdf import load_current, local_grid, regrid_regular
from models.ocean import GriddedCurrent
from models.scenario import ScenarioError, load_scenario

LAT0, LON0 = -35.10, 138.42
FRAME = LocalFrame(LAT0, LON0)
BOX = dict(x_range=(0.0, 10000.0), y_range=(0.0, 8000.0))


def field_u(lon, lat, depth, hours, lon0=LON0):
    return 0.2 + 2.0 * (lon - lon0) + 0.002 * depth + 0.01 * hours


def field_v(lon, lat, depth, hours, lat0=LAT0):
    return -0.1 + 3.0 * (lat - lat0) - 0.001 * depth


def field_w(lon, lat, depth, hours):
    return 1e-3 * (1.0 + 0.01 * depth)  # upward, CF convention


def sample(frame=FRAME, n=60, depth=(0.0, 100.0), hours=(0.0, 12.0), seed=1):
    """Random points in the box (local m), their lat/lon, depths and times."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(*BOX["x_range"], n)
    y = rng.uniform(*BOX["y_range"], n)
    z = rng.uniform(*depth, n)
    h = rng.uniform(*hours, n)
    lat, lon = frame.to_geo(x, y)
    return np.column_stack([x, y, z]), lat, lon, z, h


def grid_arrays(lat, lon, depth, hours, lon_shift=0.0):
    T, Z, LA, LO = np.meshgrid(hours, depth, lat, lon, indexing="ij")
    return T, Z, LA, LO - lon_shift


def cf_dataset(lat, lon, depth, hours, names=("east", "north"), time_units="hours since 2024-03-01 00:00:00"):
    T, Z, LA, LO = grid_arrays(lat, lon, depth, hours)
    dims = ("time", "depth", "lat", "lon")
    return xr.Dataset(
        {names[0]: (dims, field_u(LO, LA, Z, T), {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
         names[1]: (dims, field_v(LO, LA, Z, T), {"standard_name": "northward_sea_water_velocity", "units": "m s-1"}),
         "temp": (dims, np.full(T.shape, 15.0), {"standard_name": "sea_water_temperature"})},
        coords={"time": ("time", np.asarray(hours, float), {"units": time_units, "standard_name": "time"}),
                "depth": ("depth", np.asarray(depth, float), {"positive": "down", "units": "m"}),
                "lat": ("lat", lat, {"units": "degrees_north", "standard_name": "latitude"}),
                "lon": ("lon", lon, {"units": "degrees_east", "standard_name": "longitude"})})


LAT = np.arange(-35.30, -34.85, 0.05)
LON = np.arange(138.20, 138.70, 0.05)
DEPTH = np.array([0.5, 10.0, 30.0, 60.0, 120.0])
HOURS = np.array([0.0, 6.0, 12.0])


def test_cf_standard_names_found_and_values_match_the_analytic_field(tmp_path):
    p = tmp_path / "cf.nc"
    cf_dataset(LAT, LON, DEPTH, HOURS).to_netcdf(p)
    g = load_current(p, frame=FRAME, **BOX)
    assert isinstance(g, GriddedCurrent) and g.source == "cf.nc:east,north"
    assert np.allclose(g.t, HOURS * 3600) and np.allclose(g.z, DEPTH)
    assert g.x[0] == 0 and g.x[-1] == 10000 and g.y[-1] == 8000
    pts, lat, lon, z, h = sample()
    c = g.velocity(pts, h * 3600)
    assert np.abs(c[:, 0] - field_u(lon, lat, z, h)).max() < 2e-4
    assert np.abs(c[:, 1] - field_v(lon, lat, z, h)).max() < 2e-4
    assert np.all(c[:, 2] == 0)  # no w in the file


def test_copernicus_packed_fill_values_become_nan_not_zero(tmp_path):
    lat, lon = LAT, LON
    T, Z, LA, LO = grid_arrays(lat, lon, DEPTH, HOURS[:1])
    u = field_u(LO, LA, Z, T)
    v = field_v(LO, LA, Z, T)
    # land in the north-east quarter of the box (a whole block of nodes), and an
    # out-of-range value that valid_max must mask
    land = (LA > -35.04) & (LO > 138.48)
    u[land] = np.nan
    v[land] = np.nan
    u[0, 0, np.argmin(abs(lat + 35.05)), np.argmin(abs(lon - 138.50))] = 1.5  # packed 28000 > valid_max
    dims = ("time", "depth", "latitude", "longitude")
    ds = xr.Dataset(
        {"uo": (dims, u, {"units": "m s-1", "valid_min": np.int16(-20000), "valid_max": np.int16(20000)}),
         "vo": (dims, v, {"units": "m s-1"})},
        coords={"time": ("time", [12.0], {"units": "hours since 1950-01-01", "calendar": "gregorian"}),
                "depth": ("depth", DEPTH, {"positive": "down", "units": "m", "standard_name": "depth"}),
                "latitude": ("latitude", lat, {"units": "degrees_north"}),
                "longitude": ("longitude", lon, {"units": "degrees_east"})})
    enc = {k: {"dtype": "int16", "scale_factor": 5e-5, "add_offset": 0.1, "_FillValue": np.int16(-32767)}
           for k in ("uo", "vo")}
    p = tmp_path / "cmems.nc"
    ds.to_netcdf(p, encoding=enc)
    raw = xr.open_dataset(p, mask_and_scale=False)
    assert raw.uo.dtype == np.int16 and (raw.uo.values == -32767).any()  # really packed, really filled
    raw.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g = load_current(p, frame=FRAME, **BOX)
    assert g.steady and g.source == "cmems.nc:uo,vo"
    # a point in the land block is NaN, one well away from it matches the field
    (xl, yl) = FRAME.to_local(-35.03, 138.51)
    (xw, yw) = FRAME.to_local(-35.08, 138.44)
    assert 0 < xl < 10000 and 0 < yl < 8000 and 0 < xw < 10000 and 0 < yw < 8000
    c = g.velocity(np.array([[xl, yl, 5.0], [xw, yw, 5.0]]))
    assert np.all(np.isnan(c[0, :2]))
    assert abs(c[1, 0] - field_u(138.44, -35.08, 5.0, 0)) < 2e-4  # packing: 5e-5 quantum
    assert abs(c[1, 1] - field_v(138.44, -35.08, 5.0, 0)) < 2e-4
    assert not np.any(g.u == 0.0)  # fill never turned into still water
    assert np.isnan(g.u).any() and np.isfinite(g.u).any()
    assert np.nanmax(np.abs(g.u)) < 1.1  # the 1.5 m/s node was masked by valid_max (1.1 m/s unpacked)


def test_hycom_0_360_longitudes_and_hours_since_2000(tmp_path):
    # a box west of Greenwich (lon -70.5), written HYCOM-style with 0..360 longitudes
    frame = LocalFrame(41.2, -70.5)
    lat = np.arange(41.0, 41.5, 0.08)
    lon360 = np.arange(289.2, 289.9, 0.08)
    hours_file = np.array([210384.0, 210387.0, 210390.0])  # 2024-01-01T00 + 0, 3, 6 h since 2000-01-01
    T, Z, LA, LO = grid_arrays(lat, lon360, DEPTH, hours_file)
    lon_east = LO - 360.0
    dims = ("time", "depth", "lat", "lon")
    ds = xr.Dataset(
        {"water_u": (dims, field_u(lon_east, LA, Z, T - 210384.0, lon0=-70.5), {"units": "m/s"}),
         "water_v": (dims, field_v(lon_east, LA, Z, T - 210384.0, lat0=41.2), {"units": "m/s"})},
        coords={"time": ("time", hours_file, {"units": "hours since 2000-01-01 00:00:00", "calendar": "gregorian"}),
                "depth": ("depth", DEPTH, {"positive": "down", "units": "m"}),
                "lat": ("lat", lat, {"units": "degrees_north"}),
                "lon": ("lon", lon360, {"units": "degrees_east"})})
    p = tmp_path / "hycom.nc"
    ds.to_netcdf(p)
    # t0 one hour after the first snapshot: times are seconds since t0
    g = load_current(p, frame=frame, t0="2024-01-01T01:00:00Z", **BOX)
    assert np.allclose(g.t, [-3600.0, 7200.0, 18000.0])
    g0 = load_current(p, frame=frame, t0=datetime(2024, 1, 1), **BOX)
    assert np.allclose(g0.t, [0.0, 10800.0, 21600.0])
    assert np.allclose(load_current(p, frame=frame, **BOX).t, g0.t)  # default t0: the first time
    pts, la, lo, z, h = sample(frame, hours=(0.0, 5.0))
    c = g.velocity(pts, h * 3600 - 3600)  # mission time t is t0 + t = file start + h hours
    assert np.abs(c[:, 0] - field_u(lo, la, z, h, lon0=-70.5)).max() < 2e-4
    assert np.abs(c[:, 1] - field_v(lo, la, z, h, lat0=41.2)).max() < 2e-4


def test_no_time_axis_gives_a_steady_field_and_positive_up_heights_flip(tmp_path):
    heights = np.array([-120.0, -60.0, -30.0, -10.0, -0.5])  # z axis, positive up, below the surface
    T, Z, LA, LO = grid_arrays(LAT, LON, -heights, [0.0])
    dims = ("z", "latitude", "longitude")
    ds = xr.Dataset(
        {"u": (dims, field_u(LO, LA, Z, 0.0)[0]), "v": (dims, field_v(LO, LA, Z, 0.0)[0])},
        coords={"z": ("z", heights, {"positive": "up", "units": "m", "axis": "Z"}),
                "latitude": ("latitude", LAT, {"units": "degrees_north"}),
                "longitude": ("longitude", LON, {"units": "degrees_east"})})
    p = tmp_path / "plain.nc"
    ds.to_netcdf(p)
    g = load_current(p, frame=FRAME, **BOX)
    assert g.steady and np.array_equal(g.t, [0.0])
    assert np.allclose(g.z, [0.5, 10, 30, 60, 120])  # depth, positive down, increasing
    pts, lat, lon, z, _ = sample()
    c = g.velocity(pts, 1e6)  # any time: the same field
    assert np.abs(c[:, 0] - field_u(lon, lat, z, 0.0)).max() < 2e-4


def test_lev_as_negative_heights_without_positive_attribute(tmp_path):
    ds = cf_dataset(LAT, LON, DEPTH, HOURS).rename({"depth": "lev"})
    ds = ds.assign_coords(lev=("lev", -DEPTH, {"units": "m"}))
    p = tmp_path / "lev.nc"
    ds.to_netcdf(p)
    g = load_current(p, frame=FRAME, **BOX)
    assert np.allclose(g.z, DEPTH)
    pts, lat, lon, z, h = sample()
    c = g.velocity(pts, h * 3600)
    # the file's level -z holds the field written for depth z; the order was flipped too
    assert np.abs(c[:, 0] - field_u(lon, lat, z, h)).max() < 2e-4


def test_w_upward_in_the_file_is_negated_to_positive_down(tmp_path):
    ds = cf_dataset(LAT, LON, DEPTH, HOURS)
    T, Z, LA, LO = grid_arrays(LAT, LON, DEPTH, HOURS)
    ds["wo"] = (("time", "depth", "lat", "lon"), field_w(LO, LA, Z, T),
                {"standard_name": "upward_sea_water_velocity", "units": "m s-1"})
    p = tmp_path / "w.nc"
    ds.to_netcdf(p)
    g = load_current(p, frame=FRAME, **BOX)
    pts, lat, lon, z, h = sample()
    c = g.velocity(pts, h * 3600)
    assert np.allclose(c[:, 2], -field_w(lon, lat, z, h), atol=1e-7)
    assert g.source.endswith(",wo")


def test_curvilinear_grid_and_units_in_cm_per_second(tmp_path):
    # a grid rotated 20 degrees in lon/lat with 2-D lat/lon (ROMS-like names), the components
    # east/north as their standard names say (plain ROMS u/v would be grid-relative and rotated)
    i, j = np.meshgrid(np.arange(14), np.arange(12))
    a = np.radians(20)
    lon = 138.15 + 0.045 * (i * np.cos(a) - j * np.sin(a)) + 0.0
    lat = -35.35 + 0.045 * (i * np.sin(a) + j * np.cos(a))
    lon = lon + 0.1  # shift so the box sits inside the rotated grid
    ds = xr.Dataset(
        {"u": (("eta_rho", "xi_rho"), 100 * field_u(lon, lat, 0.0, 0.0),
               {"units": "cm/s", "standard_name": "eastward_sea_water_velocity"}),
         "v": (("eta_rho", "xi_rho"), 100 * field_v(lon, lat, 0.0, 0.0),
               {"units": "cm s-1", "standard_name": "northward_sea_water_velocity"})},
        coords={"lat_rho": (("eta_rho", "xi_rho"), lat, {"units": "degrees_north"}),
                "lon_rho": (("eta_rho", "xi_rho"), lon, {"units": "degrees_east"})})
    p = tmp_path / "roms.nc"
    ds.to_netcdf(p)
    g = load_current(p, frame=FRAME, **BOX)
    pts, la, lo, _, _ = sample()
    pts[:, 2] = 0.0
    c = g.velocity(pts)
    assert np.abs(c[:, 0] - field_u(lo, la, 0.0, 0.0)).max() < 2e-4
    assert np.abs(c[:, 1] - field_v(lo, la, 0.0, 0.0)).max() < 2e-4


def test_explicit_names_depth_range_and_resolution(tmp_path):
    ds = cf_dataset(LAT, LON, DEPTH, HOURS, names=("ucomp", "vcomp"))
    for n in ("ucomp", "vcomp"):
        ds[n].attrs.pop("standard_name")
    p = tmp_path / "named.nc"
    ds.to_netcdf(p)
    with pytest.raises(ScenarioError) as e:
        load_current(p, frame=FRAME, **BOX)
    assert e.value.key == "current.path" and "ucomp" in str(e.value) and "temp" in str(e.value)
    g = load_current(p, frame=FRAME, u_var="ucomp", v_var="vcomp", depth_range=(12, 40), resolution_m=500, **BOX)
    assert np.allclose(g.z, [10, 30, 60])  # the band plus the levels just outside it
    assert np.allclose(np.diff(g.x), 500) and g.x.size == 21


def test_errors_name_the_key(tmp_path):
    with pytest.raises(ScenarioError) as e:
        load_current(tmp_path / "nope.nc", frame=FRAME, key="forecast.path", **BOX)
    assert e.value.key == "forecast.path" and "not found" in str(e.value)
    bad = tmp_path / "bad.nc"
    bad.write_text("not a netcdf file")
    with pytest.raises(ScenarioError, match="cannot read"):
        load_current(bad, frame=FRAME, **BOX)
    p = tmp_path / "cf.nc"
    cf_dataset(LAT, LON, DEPTH, HOURS).to_netcdf(p)
    with pytest.raises(ScenarioError, match="outside the file's coverage"):
        load_current(p, frame=LocalFrame(-20.0, 120.0), **BOX)
    with pytest.raises(ScenarioError, match="no variable 'uu'"):
        load_current(p, frame=FRAME, u_var="uu", **BOX)
    with pytest.raises(ScenarioError, match="ISO 8601"):
        load_current(p, frame=FRAME, t0="yesterday", **BOX)
    with pytest.warns(UserWarning, match="only part"):
        load_current(p, frame=FRAME, x_range=(0, 10000), y_range=(0, 40000))
    ds = cf_dataset(LAT, LON, DEPTH, HOURS)
    ds["east"].attrs["units"] = "degC"  # not a speed (UDUNITS knows furlongs per fortnight)
    p2 = tmp_path / "units.nc"
    ds.to_netcdf(p2)
    with pytest.raises(ScenarioError, match="units"):
        load_current(p2, frame=FRAME, **BOX)


def test_scenario_kind_netcdf_builds_through_the_reader(tmp_path):
    cf_dataset(LAT, LON, DEPTH, HOURS).to_netcdf(tmp_path / "forecast.nc")
    toml = tmp_path / "s.toml"
    toml.write_text(f'base = "none"\n[area]\nx = [0, 10000]\ny = [0, 8000]\norigin_lat = {LAT0}\norigin_lon = {LON0}\n'
                    '[current]\nkind = "netcdf"\npath = "forecast.nc"\n')
    g = load_scenario(toml).current()
    assert isinstance(g, GriddedCurrent) and g.t.size == 3


def test_helpers():
    x, y = local_grid((0, 1000), (0, 250), 300)
    assert np.allclose(x, [0, 250, 500, 750, 1000]) and np.allclose(y, [0, 250])
    a, b = np.array([0.0, 1.0, 3.0]), np.array([10.0, 20.0])
    vals = a[:, None] * 2 + b[None, :]
    out = regrid_regular(np.stack([vals, -vals]), a, b, np.array([0.5, 2.0, 5.0]), np.array([15.0, 10.0, 15.0]))
    assert np.allclose(out[0, :2], [16.0, 14.0]) and np.isnan(out[0, 2]) and np.allclose(out[1, :2], [-16, -14])
