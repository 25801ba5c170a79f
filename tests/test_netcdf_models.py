"""Real ocean-model conventions in the NetCDF reader (issue 13): the shipped
WCOFS (ROMS) and ACCESS-OM2 (MOM5) extracts read back against their own
values, and synthetic files written to tmp_path for what they lack (a rotated
curvilinear grid, ROMS s levels, a coarse grid, land at a level, broken
coordinates). Each test checks a value the reader must get right."""
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from models.geo import LocalFrame
from models.netcdf import load_current, load_water_map
from models.ocean import GriddedCurrent
from models.scenario import ScenarioError, load_scenario
from synchron.cli import main

DATA = Path(__file__).parent / "data" / "ocean"
WCOFS = DATA / "WCOFS_subset.nc"
ACCESS_U, ACCESS_V = DATA / "access-om2-01_u.nc", DATA / "access-om2-01_v.nc"


@pytest.fixture(scope="module")
def wcofs():
    with xr.open_dataset(WCOFS) as ds:
        yield ds.load()


def wcofs_rho_expected(ds, j, i, k):
    """East/north at rho point (j, i), time k, as ROMS defines them: the face
    velocities averaged to the cell centre, turned by the cell's angle."""
    u = 0.5 * (float(ds.u_sur[k, j, i - 1]) + float(ds.u_sur[k, j, i]))
    v = 0.5 * (float(ds.v_sur[k, j - 1, i]) + float(ds.v_sur[k, j, i]))
    a = float(ds.angle[j, i])
    return np.array([u * np.cos(a) - v * np.sin(a), u * np.sin(a) + v * np.cos(a)]), np.array([u, v])


WATER, LAND = (12, 14), (12, 24)  # WCOFS rho nodes: open water by the coast, and 10 cells east of it inland


def wcofs_scenario(tmp_path, origin, x=(0, 20000), y=(0, 20000), extra="",
                   leg="start = [1000, 1000, 0]\ngoal = [19000, 15000, 0]"):
    p = tmp_path / "wcofs.toml"
    p.write_text('base = "none"\n'
                 f'[area]\nx = [{x[0]}, {x[1]}]\ny = [{y[0]}, {y[1]}]\ndepth = [0, 10]\norigin_lat = {origin[0]!r}\n'
                 f'origin_lon = {origin[1]!r}\n[current]\nkind = "netcdf"\npath = "{WCOFS}"\n{extra}\n'
                 f'[leg]\n{leg}\n')
    return p


def node(ds, jk):
    return float(ds.lat_rho[jk]), float(ds.lon_rho[jk])


# --------------------------------------------------------------------------- rotation: WCOFS


@pytest.mark.parametrize("j, i", [(20, 5), (42, 6), (60, 12), WATER])
def test_wcofs_velocity_at_rho_nodes_is_the_files_rotated_by_angle(wcofs, j, i):
    g = load_current(WCOFS, frame=LocalFrame(*node(wcofs, (j, i))), x_range=(0, 2000), y_range=(0, 2000))
    assert g.t.size == 4 and np.allclose(np.diff(g.t), 3600)
    for k in range(4):
        c = g.velocity(np.array([[0.0, 0.0, 0.0]]), g.t[k])[0]
        expected, grid_relative = wcofs_rho_expected(wcofs, j, i, k)
        assert np.abs(c[:2] - expected).max() < 1e-6
        assert np.abs(c[:2] - grid_relative).max() > 0.005  # the 15-17 degree turn matters here


def test_wcofs_land_is_nan_and_the_mask_says_land(wcofs):
    mask = wcofs.mask_rho.values
    assert mask[LAND[0] - 2:LAND[0] + 3, LAND[1] - 2:LAND[1] + 3].max() == 0
    assert mask[WATER[0] - 1:WATER[0] + 2, WATER[1] - 1:WATER[1] + 2].min() == 1
    frame = LocalFrame(*node(wcofs, WATER))
    lx, ly = frame.to_local(*node(wcofs, LAND))
    g = load_current(WCOFS, frame=frame, x_range=(0, lx + 3000), y_range=(-3000, ly + 3000))
    c = g.velocity(np.array([[0.0, 0.0, 0.0], [lx, ly, 0.0]]))
    assert np.isfinite(c[0, :2]).all() and np.isnan(c[1, :2]).all()
    water = load_water_map(WCOFS, frame=frame, qx=np.array([0.0, lx]), qy=np.array([0.0, ly]), key="k")
    assert water[0] == 1.0 and water[1] == 0.0


def test_wcofs_path_plans_a_valid_leg_and_a_goal_on_the_files_land_is_exit_2(wcofs, tmp_path, capsys):
    toml = wcofs_scenario(tmp_path, (44.6, -124.6))
    assert main(["path", str(toml), "--planner", "straight", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["valid"] and out["violation"] == 0 and out["travel_time_s"] > 0
    assert main(["path", str(toml), "--planner", "firefly:fireflies=12,iterations=6", "--time-budget", "60",
                 "--seed", "3"]) == 0
    capsys.readouterr()
    # the goal on a cell the file masks as land: exit 2 naming the key (no coast map needed)
    frame = LocalFrame(*node(wcofs, WATER))
    gx, gy = frame.to_local(*node(wcofs, LAND))
    toml = wcofs_scenario(tmp_path, node(wcofs, WATER), x=(0, int(gx) + 3000), y=(-3000, int(gy) + 3000),
                          leg=f"start = [0, 0, 0]\ngoal = [{gx:.1f}, {gy:.1f}, 0]")
    assert main(["path", str(toml), "--planner", "straight"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "leg.goal" in err and "on land in current.path's file" in err


def test_current_mask_coast_and_the_field_command(wcofs, tmp_path, capsys):
    frame = LocalFrame(*node(wcofs, WATER))
    lx, ly = frame.to_local(*node(wcofs, LAND))
    toml = wcofs_scenario(tmp_path, node(wcofs, WATER), x=(0, int(lx) + 3000), y=(0, int(ly) + 3000),
                          extra='[coast]\nsource = "current-mask"\nresolution_m = 250\n',
                          leg=f"start = [0, 0, 0]\ngoal = [{lx:.1f}, {ly:.1f}, 0]")
    t = load_scenario(toml).terrain()
    assert not t.is_land(np.array([[0.0, 0.0]]))[0] and t.is_land(np.array([[lx, ly]]))[0]
    assert 0.1 < t.land_fraction < 0.9
    assert main(["path", str(toml), "--planner", "straight"]) == 2  # the coast map: the goal is on land
    err = capsys.readouterr().err
    assert "leg.goal" in err and "is on land" in err
    # synchron field: the believed current, water or not, the sea floor
    assert main(["field", str(toml), "--at", "0,0,0", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    expected, _ = wcofs_rho_expected(wcofs, *WATER, 0)
    assert abs(r["current"]["east_m_s"] - expected[0]) < 1e-6 and abs(r["current"]["north_m_s"] - expected[1]) < 1e-6
    assert r["water"] and r["current"]["which"] == "current" and r["seafloor_depth_m"] is None
    lat, lon = node(wcofs, LAND)
    assert main(["field", str(toml), "--lat", repr(lat), "--lon", repr(lon), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert not r["water"] and r["on_land"] and r["current"]["east_m_s"] is None
    assert abs(r["x_m"] - lx) < 1e-6 and abs(r["y_m"] - ly) < 1e-6
    assert main(["field", str(toml), "--at", "0,0,0"]) == 0
    text = capsys.readouterr().out
    assert f"east {expected[0]:+.4f}" in text and "water      yes" in text and "sea floor  unknown" in text
    assert main(["field", str(toml), "--at", "0,0"]) == 2
    assert "--at" in capsys.readouterr().err


# --------------------------------------------------------------------------- rotation: a synthetic 30 degree grid


def rotated_grid(frame, theta_deg, n=(16, 18), d=900.0, origin=(-3000.0, -8000.0)):
    """lat/lon of a grid whose x axis points theta degrees north of east,
    built in the local tangent plane (rows: y index, cols: x index)."""
    th = np.radians(theta_deg)
    j, i = np.meshgrid(np.arange(n[0]), np.arange(n[1]), indexing="ij")
    east = origin[0] + d * (i * np.cos(th) - j * np.sin(th))
    north = origin[1] + d * (i * np.sin(th) + j * np.cos(th))
    lat = frame.origin_lat + np.degrees(north / 6_371_000.0)
    lon = frame.origin_lon + np.degrees(east / (6_371_000.0 * np.cos(np.radians(lat))))
    return lat, lon


@pytest.mark.parametrize("layout", ["computed", "angle-degrees", "c-grid"])
def test_uniform_eastward_current_on_a_30_degree_grid_reads_east_everywhere(tmp_path, layout):
    frame = LocalFrame(44.0, -124.0)
    speed, th = 0.5, np.radians(30.0)
    lat, lon = rotated_grid(frame, 30.0)
    u_g, v_g = speed * np.cos(th), -speed * np.sin(th)  # the eastward current along the grid's axes
    rho = ("eta_rho", "xi_rho")
    coords = {"lat_rho": (rho, lat, {"units": "degree_north"}), "lon_rho": (rho, lon, {"units": "degree_east"})}
    if layout == "c-grid":
        lat_u, lon_u = 0.5 * (lat[:, 1:] + lat[:, :-1]), 0.5 * (lon[:, 1:] + lon[:, :-1])
        lat_v, lon_v = 0.5 * (lat[1:] + lat[:-1]), 0.5 * (lon[1:] + lon[:-1])
        coords.update(lat_u=(("eta_u", "xi_u"), lat_u, {"units": "degree_north"}),
                      lon_u=(("eta_u", "xi_u"), lon_u, {"units": "degree_east"}),
                      lat_v=(("eta_v", "xi_v"), lat_v, {"units": "degree_north"}),
                      lon_v=(("eta_v", "xi_v"), lon_v, {"units": "degree_east"}))
        data = {"u": (("eta_u", "xi_u"), np.full(lat_u.shape, u_g), {"units": "m s-1"}),
                "v": (("eta_v", "xi_v"), np.full(lat_v.shape, v_g), {"units": "m s-1"}),
                "angle": (rho, np.full(lat.shape, th), {"units": "radians"}),
                "mask_rho": (rho, np.ones(lat.shape))}
    else:
        data = {"u": (rho, np.full(lat.shape, u_g), {"units": "m/s"}),
                "v": (rho, np.full(lat.shape, v_g), {"units": "m/s"})}
        if layout == "angle-degrees":
            data["angle"] = (rho, np.full(lat.shape, 30.0), {"units": "degrees"})
    p = tmp_path / "rotated.nc"
    xr.Dataset(data, coords=coords).to_netcdf(p)
    g = load_current(p, frame=frame, x_range=(0, 6000), y_range=(0, 5000))
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(0, 6000, 200), rng.uniform(0, 5000, 200), np.zeros(200)])
    c = g.velocity(pts)
    assert np.abs(c[:, 0] - speed).max() < 2e-4 and np.abs(c[:, 1]).max() < 2e-4
    raw = load_current(p, frame=frame, x_range=(0, 6000), y_range=(0, 5000), components="east-north")
    assert np.abs(raw.velocity(pts)[:, 1] - v_g).max() < 1e-9  # unrotated, north would be v: 0.25 m/s off


# --------------------------------------------------------------------------- MOM5: ACCESS-OM2


def test_access_om2_two_files_m_per_sec_noleap_equals_the_file_at_nodes():
    with xr.open_dataset(ACCESS_U, decode_times=False) as du, xr.open_dataset(ACCESS_V, decode_times=False) as dv:
        u, v = du.u.values.astype(float), dv.v.values.astype(float)
        lat, lon = du.yu_ocean.values, du.xu_ocean.values
        levels = du.st_ocean.values
    assert lon.max() < -240  # MOM's -280..80 convention
    for j, i in ((2, 3), (5, 8)):
        frame = LocalFrame(float(lat[j]), float(lon[i]) + 360.0)
        g = load_current([ACCESS_U, ACCESS_V], frame=frame, x_range=(0, 1500), y_range=(0, 1500))
        assert np.allclose(g.t, [0.0, 86400.0, 172800.0]) and np.allclose(g.z, levels)
        for n in range(3):
            for k in range(4):
                c = g.velocity(np.array([[0.0, 0.0, levels[k]]]), g.t[n])[0]
                assert abs(c[0] - u[n, k, j, i]) < 1e-6 and abs(c[1] - v[n, k, j, i]) < 1e-6
    # a glob pattern for both files, and the NOLEAP calendar: the file's second time is 1950-01-02T12
    frame = LocalFrame(-64.1, 113.0)
    g = load_current(str(DATA / "access-om2-01_*.nc"), frame=frame, x_range=(0, 5000), y_range=(0, 5000),
                     t0="1950-01-02T12:00:00")
    assert np.allclose(g.t, [-86400.0, 0.0, 86400.0]) and g.source.endswith(":u,v")


# --------------------------------------------------------------------------- ROMS s levels


def cs_curve(s, theta_s=5.0, theta_b=0.4):
    """ROMS Vstretching 4 stretching curve C(s) for s in [-1, 0]."""
    c = (1 - np.cosh(theta_s * s)) / (np.cosh(theta_s) - 1)
    return (np.exp(theta_b * c) - 1) / (1 - np.exp(-theta_b))


def depth_closed_form(vt, s, C, hc, h, zeta):
    """Depth below the free surface (m) of s levels, the CF formulas written out."""
    if vt == 1:
        z0 = hc * s + (h - hc) * C
        z = z0 + zeta * (1 + z0 / h)
    else:
        z0 = (hc * s + h * C) / (hc + h)
        z = zeta + (zeta + h) * z0
    return zeta - z


def roms_s_file(path, frame, h, zeta, u_levels, vt=2, n=(8, 9), hc=10.0, w_levels=None):
    """A ROMS C grid aligned with east (angle 0) on N = len(u_levels) s levels:
    u uniform horizontally, u_levels[k] on s_rho[k]; v = 0; two times."""
    N = len(u_levels)
    s_rho = (np.arange(1, N + 1) - N - 0.5) / N
    s_w = (np.arange(0, N + 1) - N) / N
    lat, lon = rotated_grid(frame, 0.0, n=n, d=1000.0, origin=(-2000.0, -2000.0))
    ny, nx = lat.shape
    rho, t = ("eta_rho", "xi_rho"), "ocean_time"
    hh = np.broadcast_to(h, lat.shape).astype(float)
    data = {
        "u": ((t, "s_rho", "eta_u", "xi_u"), np.broadcast_to(np.asarray(u_levels, float)[None, :, None, None],
                                                             (2, N, ny, nx - 1)).copy(), {"units": "m s-1"}),
        "v": ((t, "s_rho", "eta_v", "xi_v"), np.zeros((2, N, ny - 1, nx)), {"units": "m s-1"}),
        "h": (rho, hh, {"units": "meter"}), "zeta": ((t,) + rho, np.full((2, ny, nx), zeta), {"units": "meter"}),
        "hc": ((), hc), "Vtransform": ((), vt), "Cs_r": (("s_rho",), cs_curve(s_rho)),
        "Cs_w": (("s_w",), cs_curve(s_w)), "angle": (rho, np.zeros(lat.shape)), "mask_rho": (rho, np.ones(lat.shape)),
    }
    if w_levels is not None:
        data["w"] = ((t, "s_w") + rho, np.broadcast_to(np.asarray(w_levels, float)[None, :, None, None],
                                                       (2, N + 1, ny, nx)).copy(), {"units": "m s-1"})
    coords = {"ocean_time": (t, [0.0, 3600.0], {"units": "seconds since 2020-01-01"}),
              "s_rho": (("s_rho",), s_rho), "s_w": (("s_w",), s_w),
              "lat_rho": (rho, lat, {"units": "degree_north"}), "lon_rho": (rho, lon, {"units": "degree_east"}),
              "lat_u": (("eta_u", "xi_u"), 0.5 * (lat[:, 1:] + lat[:, :-1]), {"units": "degree_north"}),
              "lon_u": (("eta_u", "xi_u"), 0.5 * (lon[:, 1:] + lon[:, :-1]), {"units": "degree_east"}),
              "lat_v": (("eta_v", "xi_v"), 0.5 * (lat[1:] + lat[:-1]), {"units": "degree_north"}),
              "lon_v": (("eta_v", "xi_v"), 0.5 * (lon[1:] + lon[:-1]), {"units": "degree_east"})}
    xr.Dataset(data, coords=coords).to_netcdf(path)
    return s_rho, s_w


@pytest.mark.parametrize("vt", [2, 1])
def test_roms_s_levels_between_two_levels_equal_the_closed_form(tmp_path, vt):
    frame = LocalFrame(44.0, -124.0)
    h, zeta, hc, N = 60.0, 0.4, 10.0, 12
    u_levels = 0.05 + 0.002 * np.arange(N) ** 2  # not linear in depth: interpolation must use the true depths
    s_rho, s_w = roms_s_file(tmp_path / "s.nc", frame, h, zeta, u_levels, vt=vt, hc=hc,
                             w_levels=1e-3 * np.arange(N + 1))
    g = load_current(tmp_path / "s.nc", frame=frame, x_range=(0, 3000), y_range=(0, 3000), depth_range=(0, 80))
    d = depth_closed_form(vt, s_rho, cs_curve(s_rho), hc, h, zeta)  # bottom level first
    order = np.argsort(d)
    d, uk = d[order], u_levels[order]
    for k in (2, 5, 9):  # a depth 30 % of the way from one level to the next
        z = d[k] + 0.3 * (d[k + 1] - d[k])
        c = g.velocity(np.array([[1200.0, 800.0, z]]), 1800.0)[0]
        assert abs(c[0] - (uk[k] + 0.3 * (uk[k + 1] - uk[k]))) < 1e-9 and abs(c[1]) < 1e-12
    # w on the s_w levels, upward in ROMS: negated (positive down)
    dw = np.sort(depth_closed_form(vt, s_w, cs_curve(s_w), hc, h, zeta))
    wk = (1e-3 * np.arange(N + 1))[::-1]  # s_w[-1] = 0 is the surface
    z = dw[4] + 0.5 * (dw[5] - dw[4])
    assert abs(g.velocity(np.array([[1200.0, 800.0, z]]))[0, 2] + 0.5 * (wk[4] + wk[5])) < 1e-6
    # below the sea floor (h + zeta) there is no current
    assert np.isnan(g.velocity(np.array([[1200.0, 800.0, h + zeta + 5.0]]))[0, 0])


def test_croco_conventions_rho_coordinates_only_global_s_terms_and_time_in_seconds(tmp_path):
    frame = LocalFrame(44.0, -124.0)
    h, zeta, hc, N = 60.0, 0.0, 10.0, 8
    u_levels = 0.05 + 0.01 * np.arange(N)
    s_rho, _ = roms_s_file(tmp_path / "roms.nc", frame, h, zeta, u_levels, vt=2, hc=hc)
    with xr.open_dataset(tmp_path / "roms.nc", decode_times=False) as ds:
        ds = ds.load()
    # CROCO: u on (eta_rho, xi_u), v on (eta_v, xi_rho), no lat_u..lon_v, s terms as global attributes,
    # VertCoordType for the transform, time in plain seconds since the run's start
    ds = ds.drop_vars(["lat_u", "lon_u", "lat_v", "lon_v", "Vtransform", "hc", "Cs_r", "Cs_w", "s_rho", "s_w"])
    ds = ds.rename({"eta_u": "eta_rho", "xi_v": "xi_rho", "ocean_time": "time"})
    ds.attrs.update(VertCoordType="NEW", hc=hc, sc_r=s_rho, Cs_r=cs_curve(s_rho), theta_s=5.0)
    ds["time"].attrs["units"] = "second"
    ds.to_netcdf(tmp_path / "croco.nc")
    relative = load_current(tmp_path / "croco.nc", frame=frame, x_range=(0, 3000), y_range=(0, 3000))
    assert np.allclose(relative.t, [0.0, 3600.0])  # seconds without a date: relative to the first time
    g = load_current(tmp_path / "croco.nc", frame=frame, x_range=(0, 3000), y_range=(0, 3000),
                     t0="2020-01-01T00:00", depth_range=(0, 80))
    assert np.allclose(g.t, [0.0, 3600.0])
    d = np.sort(depth_closed_form(2, s_rho, cs_curve(s_rho), hc, h, zeta))
    uk = u_levels[::-1]  # s_rho[-1] is the surface level
    z = d[3] + 0.25 * (d[4] - d[3])
    assert abs(g.velocity(np.array([[1500.0, 1500.0, z]]))[0, 0] - (uk[3] + 0.25 * (uk[4] - uk[3]))) < 1e-9


def test_roms_s_levels_follow_each_columns_depth(tmp_path):
    frame = LocalFrame(44.0, -124.0)
    N, hc = 10, 5.0
    lat, lon = rotated_grid(frame, 0.0, n=(8, 9), d=1000.0, origin=(-2000.0, -2000.0))
    north = np.radians(lat - frame.origin_lat) * 6_371_000.0
    h = 40.0 + 0.025 * (north + 2000.0)  # 40 m in the south to about 215 m in the north
    s_rho = (np.arange(1, N + 1) - N - 0.5) / N
    depth = depth_closed_form(2, s_rho[:, None, None], cs_curve(s_rho)[:, None, None], hc, h, 0.0)  # (N, ny, nx)
    a, b = 0.1, 0.004
    p = tmp_path / "slope.nc"
    roms_s_file(p, frame, h, 0.0, np.zeros(N), vt=2, hc=hc)
    with xr.open_dataset(p) as ds:
        ds = ds.load()
    # h changes only northward, so every u face of a row sees its row's depths: u = a + b d at the rho points
    ds["u"].values[:] = (a + b * depth[:, :, 1:])[None]
    ds.to_netcdf(tmp_path / "slope2.nc")
    g = load_current(tmp_path / "slope2.nc", frame=frame, x_range=(0, 3000), y_range=(0, 3000),
                     depth_range=(0, 30))
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(200, 2800, 50), rng.uniform(200, 2800, 50), rng.uniform(5, 30, 50)])
    c = g.velocity(pts)
    assert np.abs(c[:, 0] - (a + b * pts[:, 2])).max() < 1e-3
    # the same file read as if every column were the median one is wrong by more than that
    flat = depth_closed_form(2, s_rho, cs_curve(s_rho), hc, np.median(h), 0.0)
    assert np.abs(np.interp(20.0, np.sort(flat), np.sort(a + b * depth[:, 7, 4])) - (a + b * 20.0)) > 0.01


def test_bathymetry_and_land_from_the_current_file(tmp_path):
    frame = LocalFrame(44.0, -124.0)
    p = tmp_path / "s.nc"
    roms_s_file(p, frame, 60.0, 0.0, 0.1 + np.zeros(6))
    with xr.open_dataset(p) as ds:
        ds = ds.load()
    ds["mask_rho"].values[:, 6:] = 0.0  # land in the east (cols 6..8: east of x = 3500 m)
    ds["h"].values[:] = 60.0
    ds.to_netcdf(tmp_path / "land.nc")
    toml = tmp_path / "s.toml"
    toml.write_text('base = "none"\n'
                    '[area]\nx = [0, 5000]\ny = [0, 3000]\ndepth = [0, 50]\norigin_lat = 44.0\norigin_lon = -124.0\n'
                    '[current]\nkind = "netcdf"\npath = "land.nc"\n[coast]\nsource = "current-mask"\n'
                    'resolution_m = 50\n[bathymetry]\nsource = "current-file"\nclearance_m = 2\n'
                    '[leg]\nstart = [500, 1500, 5]\ngoal = [2500, 1500, 5]\n')
    scen = load_scenario(toml)
    b = scen.bathymetry()
    assert abs(b.seafloor_depth([1000.0, 1500.0]) - 60.0) < 1e-9 and b.seafloor_depth([4800.0, 1500.0]) == 0.0
    t = scen.terrain()
    # the mask's coast lies half-way between the last water node (x = 3000 m) and the first land node (4000 m)
    assert not t.is_land(np.array([[3400.0, 1500.0]]))[0] and t.is_land(np.array([[3600.0, 1500.0]]))[0]
    assert isinstance(scen.current(), GriddedCurrent)
    with pytest.raises(ScenarioError, match="needs \\[current\\] or \\[forecast\\]"):
        load_scenario(text='[coast]\nsource = "current-mask"\n')
    with pytest.raises(ScenarioError) as e:
        load_scenario(text='[bathymetry]\nsource = "current-file"\n')
    assert e.value.key == "bathymetry.source"


# --------------------------------------------------------------------------- interpolation edge cases


def test_a_depth_exactly_on_a_level_above_land_is_not_nan(tmp_path):
    lat = np.arange(-35.3, -34.85, 0.05)
    lon = np.arange(138.2, 138.7, 0.05)
    depth = np.array([0.0, 25.0, 50.0, 75.0])
    u = np.broadcast_to((0.03 + 0.0001 * depth)[:, None, None], (4, lat.size, lon.size)).copy()
    u[3] = np.nan  # the floor lies between 50 and 75 m: the 75 m level is land
    ds = xr.Dataset({"uo": (("depth", "lat", "lon"), u, {"units": "m s-1"}),
                     "vo": (("depth", "lat", "lon"), np.zeros_like(u), {"units": "m s-1"})},
                    coords={"depth": ("depth", depth, {"positive": "down", "units": "m"}),
                            "lat": ("lat", lat, {"units": "degrees_north"}),
                            "lon": ("lon", lon, {"units": "degrees_east"})})
    ds.to_netcdf(tmp_path / "levels.nc")
    g = load_current(tmp_path / "levels.nc", frame=LocalFrame(-35.1, 138.42), x_range=(0, 5000), y_range=(0, 5000))
    c = g.velocity(np.array([[2000.0, 2000.0, 49.999], [2000.0, 2000.0, 50.0], [2000.0, 2000.0, 50.001]]))
    assert abs(c[0, 0] - 0.035) < 1e-6 and abs(c[1, 0] - 0.035) < 1e-12 and np.isnan(c[2, 0])
    # the same on the gridded field directly, along every axis
    x = y = np.array([0.0, 100.0, 200.0])
    uu = np.ones((1, 2, 3, 3))
    uu[0, 1] = np.nan
    uu[0, 0, :, 2] = np.nan
    gc = GriddedCurrent([0.0], [0.0, 10.0], y, x, uu, np.zeros_like(uu))
    assert np.all(gc.velocity(np.array([[50.0, 50.0, 0.0], [100.0, 100.0, 0.0]]))[:, 0] == 1.0)
    assert np.isnan(gc.velocity(np.array([[150.0, 50.0, 0.0]]))[0, 0])


def test_a_box_inside_one_cell_of_a_coarse_curvilinear_grid_loads(tmp_path):
    frame = LocalFrame(78.0, 45.0)
    lat, lon = rotated_grid(frame, 25.0, n=(6, 6), d=20000.0, origin=(-40000.0, -50000.0))
    east = np.radians(lon - 45.0) * 6_371_000.0 * np.cos(np.radians(lat))
    north = np.radians(lat - 78.0) * 6_371_000.0
    ue = 0.2 + 1e-6 * east  # linear in position: the triangulation reproduces it
    ds = xr.Dataset({"uo": (("y", "x"), ue, {"units": "m s-1", "standard_name": "eastward_sea_water_velocity"}),
                     "vo": (("y", "x"), 0.1 + 0 * north, {"units": "m s-1",
                                                          "standard_name": "northward_sea_water_velocity"})},
                    coords={"nav_lat": (("y", "x"), lat, {"units": "degrees_north"}),
                            "nav_lon": (("y", "x"), lon, {"units": "degrees_east"})})
    ds.to_netcdf(tmp_path / "coarse.nc")
    g = load_current(tmp_path / "coarse.nc", frame=frame, x_range=(0, 5000), y_range=(0, 5000), margin_m=0.0)
    c = g.velocity(np.array([[0.0, 0.0, 0.0], [5000.0, 5000.0, 0.0]]))
    assert np.abs(c[:, 0] - (0.2 + 1e-6 * np.array([0.0, 5000.0]))).max() < 5e-5 and np.allclose(c[:, 1], 0.1)


# --------------------------------------------------------------------------- units, times, files


def small_cf(path, units="m s-1", value=1.0, time=None, time_attrs=None, lat=None, depth=None, extra_attrs=None):
    lat = np.arange(-35.3, -34.85, 0.05) if lat is None else lat
    lon = np.arange(138.2, 138.7, 0.05)
    dims, shape, coords = ("lat", "lon"), (lat.size, lon.size), {}
    if depth is not None:
        dims, shape = ("depth",) + dims, (len(depth),) + shape
        coords["depth"] = ("depth", np.asarray(depth, float), {"positive": "down", "units": "m"})
    if time is not None:
        dims, shape = ("time",) + dims, (len(time),) + shape
        coords["time"] = ("time", np.asarray(time, float), time_attrs or {})
    coords["lat"] = ("lat", lat, {"units": "degrees_north"})
    coords["lon"] = ("lon", lon, {"units": "degrees_east"})
    u = np.full(shape, float(value))
    ds = xr.Dataset({"uo": (dims, u, {"units": units, **(extra_attrs or {})}),
                     "vo": (dims, np.zeros(shape), {"units": units})}, coords=coords)
    ds.to_netcdf(path)
    return path


FRAME = LocalFrame(-35.1, 138.42)
BOX = dict(x_range=(0.0, 5000.0), y_range=(0.0, 5000.0))


@pytest.mark.parametrize("units, factor", [("m/s", 1.0), ("m s-1", 1.0), ("m/sec", 1.0), ("meter second-1", 1.0),
                                           ("cm/s", 0.01), ("knots", 1852.0 / 3600.0)])
def test_udunits_speed_spellings(tmp_path, units, factor):
    g = load_current(small_cf(tmp_path / "u.nc", units=units, value=2.0), frame=FRAME, **BOX)
    assert np.allclose(g.u, 2.0 * factor, rtol=1e-12)


def test_time_units_without_a_reference_date(tmp_path):
    hours = [0.0, 3600.0, 7200.0]
    p = small_cf(tmp_path / "croco.nc", time=hours, time_attrs={"units": "second", "long_name": "time since init"})
    assert np.allclose(load_current(p, frame=FRAME, **BOX).t, hours)  # relative: mission time 0 = its first time
    g = load_current(p, frame=FRAME, t0="2021-06-01T00:00", **BOX)  # the start time is the file's time 0
    assert np.allclose(g.t, hours)
    p2 = small_cf(tmp_path / "nemo.nc", time=hours, time_attrs={"units": "seconds",
                                                                   "time_origin": "2021-JUN-01 00:00:00"})
    g2 = load_current(p2, frame=FRAME, t0="2021-06-01T01:00", **BOX)
    assert np.allclose(g2.t, [-3600.0, 0.0, 3600.0])


def test_one_field_in_several_files_joined_along_time(tmp_path):
    a = small_cf(tmp_path / "day1.nc", time=[0.0, 12.0], value=0.1, time_attrs={"units": "hours since 2022-01-01"})
    small_cf(tmp_path / "day2.nc", time=[0.0, 12.0], value=0.3, time_attrs={"units": "hours since 2022-01-02"})
    g = load_current(str(tmp_path / "day*.nc"), frame=FRAME, **BOX)
    assert np.allclose(g.t, [0.0, 43200.0, 86400.0, 129600.0])
    assert np.allclose(g.u[:, 0, 0, 0], [0.1, 0.1, 0.3, 0.3])
    with pytest.raises(ScenarioError, match="no file matches"):
        load_current(str(tmp_path / "nothing*.nc"), frame=FRAME, **BOX)
    assert a.exists()


def test_malformed_files_are_refused_in_one_line(tmp_path, capsys):
    # a time axis of length 0
    with pytest.raises(ScenarioError, match="empty"):
        load_current(small_cf(tmp_path / "t0.nc", time=[], time_attrs={"units": "hours since 2000-01-01"}),
                     frame=FRAME, **BOX)
    # latitudes beyond 90
    with pytest.raises(ScenarioError, match="beyond"):
        load_current(small_cf(tmp_path / "lat.nc", lat=np.array([-35.2, -35.0, 95.0])), frame=FRAME, **BOX)
    # +-inf velocities are no data: missing, with a warning
    p = small_cf(tmp_path / "inf.nc", value=0.2)
    with xr.open_dataset(p) as ds:
        ds = ds.load()
    ds["uo"].values[4, 5] = np.inf
    ds["uo"].values[0, 0] = -np.inf
    ds.to_netcdf(tmp_path / "inf2.nc")
    with pytest.warns(UserWarning, match="infinite"):
        g = load_current(tmp_path / "inf2.nc", frame=FRAME, x_range=(0, 20000), y_range=(0, 20000))
    assert np.isnan(g.u).any() and np.isclose(np.nanmax(np.abs(g.u)), 0.2) and not np.isinf(g.u).any()
    # file depths of 5-7 km for a 0-100 m area
    with pytest.warns(UserWarning, match="lies below the area's depth band"):
        load_current(small_cf(tmp_path / "deep.nc", depth=[5000.0, 6000.0, 7000.0]), frame=FRAME,
                     depth_range=(0, 100), **BOX)
    # a start 36 years before the file's first time
    p = small_cf(tmp_path / "late.nc", time=[0.0, 6.0], time_attrs={"units": "hours since 2024-01-01"})
    with pytest.warns(UserWarning, match="36.0 years before the file's first time"):
        load_current(p, frame=FRAME, t0="1988-01-01T00:00", **BOX)
    # a file that is no NetCDF at all: one line through the CLI
    (tmp_path / "text.nc").write_text("hello\n")
    toml = tmp_path / "s.toml"
    toml.write_text('base = "none"\n[area]\nx = [0, 5000]\ny = [0, 5000]\norigin_lat = -35.1\norigin_lon = 138.42\n'
                    '[current]\nkind = "netcdf"\npath = "text.nc"\n[leg]\ngoal = [3000, 0, 10]\n')
    assert main(["path", str(toml), "--planner", "straight"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "current.path" in err and "not a NetCDF" in err


def test_scenario_path_lists_and_components_keys(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(f'base = "none"\n[area]\norigin_lat = -64.1\norigin_lon = 113.0\nx = [0, 5000]\ny = [0, 5000]\n'
                    f'[current]\nkind = "netcdf"\npath = ["{ACCESS_U}", "{ACCESS_V}"]\ncomponents = "grid"\n')
    g = load_scenario(toml).current()
    assert g.source.startswith("access-om2-01_u.nc (+1 more)")
    for bad, key in (('path = [1, 2]', "current.path"), ('path = "x.nc"\ncomponents = "sideways"', "current.components"),
                     ('path = []', "current.path")):
        with pytest.raises(ScenarioError) as e:
            load_scenario(text=f'[current]\nkind = "netcdf"\n{bad}\n')
        assert e.value.key == key


def test_moos_origin_longitude_is_normalised_to_180():
    from mission.exporters.common import Mission
    from mission.exporters.moos import origin_text as moos_origin_text

    def text(lon):
        m = Mission(LocalFrame(41.2, lon), 2.0, np.zeros((1, 3)), ["a"], [0], [], [])
        return moos_origin_text(m)

    assert "LongOrigin = -70.5\n" in text(289.5)  # HYCOM-style 0..360 origin
    assert "LongOrigin = 138.42\n" in text(138.42)  # already in range: written unchanged
    assert "LongOrigin = -180.0\n" in text(-180.0)
