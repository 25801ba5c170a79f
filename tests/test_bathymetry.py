"""Bathymetry: synthetic floors, a GEBCO-style NetCDF and GeoTIFFs (EPSG:4326
and a projected UTM one) written to tmp_path and read back, checked at points
against the analytic floor used to write them."""
import numpy as np
import pytest
import tifffile
import xarray as xr

from models.bathymetry import Bathymetry
from models.geo import LocalFrame
from models.scenario import ScenarioError

LAT0, LON0 = -35.10, 138.42
FRAME = LocalFrame(LAT0, LON0)
BOX = dict(x_range=(0.0, 10000.0), y_range=(0.0, 8000.0))


def floor(lat, lon):
    """Analytic sea-floor depth (m, positive down): deeper to the east and south."""
    return 40.0 + 2000.0 * (lon - LON0) - 1500.0 * (lat - LAT0)


def points(n=80, seed=3):
    rng = np.random.default_rng(seed)
    xy = np.column_stack([rng.uniform(*BOX["x_range"], n), rng.uniform(*BOX["y_range"], n)])
    lat, lon = FRAME.to_geo(xy[:, 0], xy[:, 1])
    return xy, lat, lon


def test_synthetic_slope_seamount_and_queries():
    b = Bathymetry.synthetic((0, 1000), (0, 500), "slope", resolution_m=100, shallow_m=10, deep_m=110)
    assert b.x.size == 11 and b.y.size == 6
    assert np.isclose(b.seafloor_depth([0, 0]), 10) and np.isclose(b.seafloor_depth([1000, 250]), 110)
    q = np.array([[250.0, 100.0], [525.0, 480.0], [5000.0, 0.0]])
    assert np.allclose(b.seafloor_depth(q), [35.0, 62.5, 110.0])  # exact for a plane; clamped outside
    assert np.allclose(b.max_depth_at(q, clearance_m=5.0), [30.0, 57.5, 105.0])
    assert b.seafloor_depth(np.zeros((4, 3, 3))).shape == (4, 3)  # (..., 3) points: z ignored
    s = Bathymetry.synthetic((0, 6000), (0, 6000), "seamount", resolution_m=100, deep_m=100, height_m=150,
                             radius_m=500)
    assert np.isclose(s.seafloor_depth([3000, 3000]), -50) and s.is_land([3000, 3000])
    assert np.isclose(s.seafloor_depth([0, 0]), 100, atol=1e-6) and not s.is_land([0, 0])
    assert s.depth_range[0] == pytest.approx(-50)
    assert Bathymetry.synthetic((0, 100), (0, 100), "flat", deep_m=30).depth_range == (30.0, 30.0)
    with pytest.raises(ValueError, match="kind"):
        Bathymetry.synthetic((0, 1), (0, 1), "canyon")


def test_gebco_style_netcdf_elevation_negative_below_sea_level(tmp_path):
    lat = np.arange(-35.25, -34.90, 1 / 240)  # 15 arc-second grid, like GEBCO
    lon = np.arange(138.30, 138.65, 1 / 240)
    LA, LO = np.meshgrid(lat, lon, indexing="ij")
    elev = -floor(LA, LO)
    elev[(LA > -35.04) & (LO > 138.50)] = np.nan  # a hole (fill value)
    ds = xr.Dataset({"elevation": (("lat", "lon"), elev.astype(np.float32),
                                   {"units": "m", "standard_name": "height_above_mean_sea_level"})},
                    coords={"lat": ("lat", lat, {"units": "degrees_north"}),
                            "lon": ("lon", lon, {"units": "degrees_east"})})
    p = tmp_path / "gebco.nc"
    ds.to_netcdf(p, encoding={"elevation": {"_FillValue": np.float32(-32767)}})
    b = Bathymetry.from_netcdf(p, FRAME, **BOX)
    assert b.source == "gebco.nc:elevation"
    xy, la, lo = points()
    got = b.seafloor_depth(xy)
    ok = ~((la > -35.045) & (lo > 138.495))
    assert np.abs(got[ok] - floor(la[ok], lo[ok])).max() < 0.05  # m
    xh, yh = FRAME.to_local(-35.03, 138.52)
    assert np.isnan(b.seafloor_depth([xh, yh]))
    # a positive-down variable is not negated
    ds2 = xr.Dataset({"deptho": (("lat", "lon"), floor(LA, LO), {"units": "m"})},
                     coords={"lat": ("lat", lat, {"units": "degrees_north"}),
                             "lon": ("lon", lon, {"units": "degrees_east"})})
    ds2.to_netcdf(tmp_path / "deptho.nc")
    b2 = Bathymetry.from_netcdf(tmp_path / "deptho.nc", FRAME, **BOX)
    assert np.abs(b2.seafloor_depth(xy) - floor(la, lo)).max() < 0.05


def _geokeys(model, raster, code_key, code):
    return [1, 1, 0, 3, 1024, 0, 1, model, 1025, 0, 1, raster, code_key, 0, 1, code]


def test_geotiff_epsg4326_with_nodata(tmp_path):
    res = 1 / 240
    lon0, lat0 = 138.30, -34.90  # north-west corner of the image
    ncol, nrow = 90, 80
    lon_c = lon0 + (np.arange(ncol) + 0.5) * res  # pixel centres (PixelIsArea)
    lat_c = lat0 - (np.arange(nrow) + 0.5) * res
    LA, LO = np.meshgrid(lat_c, lon_c, indexing="ij")
    elev = (-floor(LA, LO)).astype(np.float32)
    elev[(LA > -35.04) & (LO > 138.50)] = -9999.0
    p = tmp_path / "dem.tif"
    tifffile.imwrite(p, elev, extratags=[
        (33550, "d", 3, (res, res, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, lon0, lat0, 0.0), False),
        (34735, "H", 16, _geokeys(2, 1, 2048, 4326), False),
        (42113, "s", 0, "-9999", False)])
    b = Bathymetry.from_geotiff(p, FRAME, **BOX)
    xy, la, lo = points()
    got = b.seafloor_depth(xy)
    ok = ~((la > -35.045) & (lo > 138.495))
    assert np.abs(got[ok] - floor(la[ok], lo[ok])).max() < 0.05
    xh, yh = FRAME.to_local(-35.03, 138.52)
    assert np.isnan(b.seafloor_depth([xh, yh]))  # nodata -> NaN, never a 9999 m hole
    assert np.nanmax(b.depth) < 1000
    # depths stored positive down
    p2 = tmp_path / "depth.tif"
    tifffile.imwrite(p2, -elev, extratags=[
        (33550, "d", 3, (res, res, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, lon0, lat0, 0.0), False),
        (34735, "H", 16, _geokeys(2, 1, 2048, 4326), False)])
    b2 = Bathymetry.from_geotiff(p2, FRAME, positive="down", **BOX)
    assert np.abs(b2.seafloor_depth(xy)[ok] - floor(la[ok], lo[ok])).max() < 0.05


def test_geotiff_projected_utm(tmp_path):
    import pyproj

    utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32754", always_xy=True)
    back = pyproj.Transformer.from_crs("EPSG:32754", "EPSG:4326", always_xy=True)
    e0, n0 = utm.transform(138.38, -34.98)
    e0, n0 = round(e0, -2), round(n0, -2)
    cell = 100.0
    E = e0 + (np.arange(150) + 0.5) * cell
    N = n0 - (np.arange(150) + 0.5) * cell
    EE, NN = np.meshgrid(E, N)
    lo, la = back.transform(EE, NN)
    elev = (-floor(la, lo)).astype(np.float32)
    p = tmp_path / "utm.tif"
    tifffile.imwrite(p, elev, extratags=[
        (33550, "d", 3, (cell, cell, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, e0, n0, 0.0), False),
        (34735, "H", 16, _geokeys(1, 1, 3072, 32754), False)])
    b = Bathymetry.from_geotiff(p, FRAME, **BOX)
    xy, la, lo = points()
    # the floor is linear in lon/lat, nearly linear in UTM metres: small error
    assert np.abs(b.seafloor_depth(xy) - floor(la, lo)).max() < 0.05


def test_errors(tmp_path):
    with pytest.raises(ScenarioError) as e:
        Bathymetry.from_netcdf(tmp_path / "none.nc", FRAME, key="bathymetry.path", **BOX)
    assert e.value.key == "bathymetry.path"
    with pytest.raises(ScenarioError, match="not found"):
        Bathymetry.from_geotiff(tmp_path / "none.tif", FRAME, **BOX)
    ds = xr.Dataset({"salt": (("lat", "lon"), np.zeros((3, 3)))},
                    coords={"lat": [-35.2, -35.1, -35.0], "lon": [138.3, 138.4, 138.5]})
    ds.to_netcdf(tmp_path / "salt.nc")
    with pytest.raises(ScenarioError, match="salt"):
        Bathymetry.from_netcdf(tmp_path / "salt.nc", FRAME, **BOX)
    plain = tmp_path / "plain.tif"
    tifffile.imwrite(plain, np.zeros((4, 4), np.float32))
    with pytest.raises(ScenarioError, match="georeferencing"):
        Bathymetry.from_geotiff(plain, FRAME, **BOX)
    far = tmp_path / "far.tif"
    tifffile.imwrite(far, np.zeros((10, 10), np.float32), extratags=[
        (33550, "d", 3, (0.01, 0.01, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, 10.0, 50.0, 0.0), False),
        (34735, "H", 16, _geokeys(2, 1, 2048, 4326), False)])
    with pytest.raises(ScenarioError, match="outside"):
        Bathymetry.from_geotiff(far, FRAME, **BOX)
