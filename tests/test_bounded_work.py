"""Bounded work from any in-range value: every grid, refinement and sample
count that a scenario value sets has a stated cap, checked before anything is
allocated (exit 2 naming the key and the limit, or a coarser grid with a
warning that says so)."""
from __future__ import annotations

import tracemalloc

import pytest

from models.limits import MemoryLimitError
from models.scenario import load_scenario
from scenario_ranges import WCOFS

NETCDF = f"""
[area]
x = [0, 45000]
y = [0, 40000]
depth = [0, 10]
origin_lat = 44.2
origin_lon = -124.6
[current]
kind = "netcdf"
path = "{WCOFS}"
start_time = "2024-10-17T01:00"
"""


def _peak_while(build) -> tuple[Exception | None, float]:
    """(what ``build()`` raised, the peak of Python's allocations meanwhile, bytes)."""
    import models.netcdf  # noqa: F401 - imported before the tracing (xarray's first import is slow under it)
    import xarray  # noqa: F401

    tracemalloc.start()
    try:
        try:
            build()
            raised = None
        except Exception as exc:  # noqa: BLE001 - returned to the test
            raised = exc
        return raised, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("resolution", ["1e-9", "1e-5", "0.001", "5"])
def test_a_netcdf_resolution_too_fine_for_the_area_is_refused_before_allocating(resolution):
    scen = load_scenario(text=NETCDF + f"resolution_m = {resolution}\n")
    raised, peak = _peak_while(scen.current)
    assert isinstance(raised, MemoryLimitError), raised
    assert raised.key == "current.resolution_m"
    assert f"{resolution} m makes a" in str(raised) if "e" not in resolution else " m makes a" in str(raised)
    assert "over the limit of 15,625,000" in str(raised) and "the finest spacing this area allows is about" in str(raised)
    assert peak < 200e6  # the file's window, not the grid (72.8 TiB at 1e-9 m)


def test_the_finest_allowed_netcdf_resolution_is_used_as_given(monkeypatch):
    import re

    monkeypatch.setenv("SYNCHRON_MEMORY_LIMIT_GB", "0.02")  # a small grid: 208 333 values per component
    scen = load_scenario(text=NETCDF + "resolution_m = 0.001\n")
    with pytest.raises(MemoryLimitError) as e:
        scen.current()
    finest = float(re.search(r"allows is about ([0-9.]+) m", str(e.value)).group(1))
    g = load_scenario(text=NETCDF + f"resolution_m = {1.02 * finest}\n").current()
    assert max(g.x[1] - g.x[0], g.y[1] - g.y[0]) <= 1.02 * finest + 1e-9  # as given, not coarsened


def test_a_smaller_memory_limit_lowers_the_regrid_cap(monkeypatch):
    from models.ncregrid import FIELD_BYTES_PER_VALUE, MAX_VALUES, values_limit

    assert values_limit() == min(MAX_VALUES, int(1.5e9 / FIELD_BYTES_PER_VALUE))
    monkeypatch.setenv("SYNCHRON_MEMORY_LIMIT_GB", "0.1")
    assert values_limit() == int(1e8 / FIELD_BYTES_PER_VALUE)
    with pytest.raises(MemoryLimitError, match=r"^current\.resolution_m: 50 m makes a 901 x 801 node grid"):
        load_scenario(text=NETCDF + "resolution_m = 50\n").current()


def test_a_netcdf_bathymetry_resolution_too_fine_names_its_key(tmp_path):
    import numpy as np
    import xarray as xr

    lat, lon = np.arange(44.1, 44.7, 0.01), np.arange(-124.7, -124.0, 0.01)
    ds = xr.Dataset({"elevation": (("lat", "lon"), np.full((lat.size, lon.size), -80.0), {"units": "m"})},
                    coords={"lat": ("lat", lat, {"units": "degrees_north"}),
                            "lon": ("lon", lon, {"units": "degrees_east"})})
    ds.to_netcdf(tmp_path / "gebco.nc")
    text = NETCDF.split("[current]")[0] + f'[bathymetry]\nsource = "netcdf"\npath = "{tmp_path / "gebco.nc"}"\n'
    raised, peak = _peak_while(load_scenario(text=text + "resolution_m = 1\n").bathymetry)
    assert getattr(raised, "key", None) == "bathymetry.resolution_m", raised
    assert "1 m makes a 45001 x 40001 node grid" in str(raised) and peak < 200e6
    assert load_scenario(text=text + "resolution_m = 100\n").bathymetry() is not None
