"""Bounded work from any in-range value: every grid, refinement and sample
count that a scenario value sets has a stated cap, checked before anything is
allocated (exit 2 naming the key and the limit, or a coarser grid with a
warning that says so)."""
from __future__ import annotations

import tracemalloc

import pytest
from scenario_ranges import WCOFS

from models.limits import MemoryLimitError
from models.scenario import load_scenario

NETCDF = f"""
base = "none"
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
    raised, _, peak = _traced(build)
    return raised, peak


def _traced(build):
    """(what ``build()`` raised, what it returned, the peak of Python's allocations meanwhile, bytes)."""
    import xarray  # noqa: F401

    import models.netcdf  # noqa: F401 - imported before the tracing (xarray's first import is slow under it)

    tracemalloc.start()
    try:
        try:
            return None, build(), tracemalloc.get_traced_memory()[1]
        except Exception as exc:  # noqa: BLE001 - returned to the test
            return exc, None, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("resolution", ["1e-9", "1e-5", "0.001", "5"])
def test_a_netcdf_resolution_too_fine_for_the_area_is_refused_before_allocating(resolution):
    scen = load_scenario(text=NETCDF + f"resolution_m = {resolution}\n")
    raised, peak = _peak_while(scen.current)
    assert isinstance(raised, MemoryLimitError), raised
    assert raised.key == "current.resolution_m"
    assert f"{resolution} m makes a" in str(raised) if "e" not in resolution else " m makes a" in str(raised)
    assert "over the limit of 15,625,000" in str(raised)
    assert "the finest spacing this area allows is about" in str(raised)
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


# ----------------------------------------------------------------------- the path refinement

TINY_CORE = 'vortices = [{x = 1500, y = 0, strength = 1e6, radius = 0.001}]\n'


def _tiny_core_problem(evolve: bool):
    from mission.problems import leg_problem

    text = 'base = "none"\n[current]\nkind = "lamb"\n' + ("evolve = true\n" if evolve else "") + TINY_CORE
    return leg_problem(load_scenario(text=text))


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_the_refinement_cuts_a_path_into_at_most_the_cap(backend):
    """A 1 mm vortex core asks for pieces of 0.125 mm: 24 million on a 3 km leg (4.4 GB for ``straight``
    today); the evaluation keeps to MAX_REFINED_PIECES and says so."""
    import numpy as np

    from planners.path._compiled_evaluation import warm_up_once
    from planners.path.evaluation import evaluate_paths, max_piece_length
    from planners.path.verdict import MAX_REFINED_PIECES

    warm_up_once()  # the kernels compiled (or loaded) before the tracing
    prob = _tiny_core_problem(evolve=True)
    assert max_piece_length(prob) == pytest.approx(0.000125)
    S = np.linspace(prob.start, prob.goal, 30)[None].repeat(4, axis=0)
    with pytest.warns(UserWarning, match=r"at most 0\.000125 m .* at most 8192 pieces"):
        raised, ev, peak = _traced(lambda: evaluate_paths(prob, S, backend=backend))
    assert raised is None, raised
    assert ev.pieces <= MAX_REFINED_PIECES
    assert np.all(ev.violations["current"] > 0)  # the core's current cannot be beaten: judged, not skipped
    assert peak < 100e6


def test_the_two_evaluations_agree_under_the_cap():
    import numpy as np

    from planners.path.evaluation import evaluate_paths

    prob = _tiny_core_problem(evolve=False)
    rng = np.random.default_rng(3)
    S = np.linspace(prob.start, prob.goal, 12)[None].repeat(3, axis=0)
    S[:, 1:-1, :2] += rng.normal(0, 200, (3, 10, 2))
    with pytest.warns(UserWarning):
        a = evaluate_paths(prob, S, backend="compiled")
        b = evaluate_paths(prob, S, backend="numpy")
    assert a.pieces == b.pieces
    assert np.allclose(a.time_s, b.time_s, rtol=1e-9) and np.allclose(a.violation, b.violation, rtol=1e-9)


def test_worlds_without_a_fine_length_scale_are_refined_as_before():
    """The cap binds only where the world asks for more pieces than it allows: a 300 m vortex core
    on a 3 km leg still gets its pieces of a quarter core radius (the default run's fingerprint is kept)."""
    import warnings

    import numpy as np

    from mission.problems import leg_problem
    from planners.path.evaluation import evaluate_paths

    prob = leg_problem(load_scenario(text='base = "none"\n[current]\nkind = "lamb"\n'
                                          'vortices = [{x = 1500, y = 0, strength = 5e3, radius = 300}]\n'))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ev = evaluate_paths(prob, np.linspace(prob.start, prob.goal, 2)[None])
    assert ev.pieces == 40  # 3000 m / 75 m


@pytest.mark.capped
@pytest.mark.parametrize("spec,cap", [("reference", 3.0), ("ompl", 1.0), ("firefly", 1.0)])
def test_planners_keep_their_cap_on_a_tiny_core_field(spec, cap):
    """Today the reference takes 8.4 s at a 3 s cap, OMPL 6.4 s at 1 s, firefly asks for 353 GiB."""
    from caps import within_cap

    from planners.base import Termination
    from planners.registry import make

    prob = _tiny_core_problem(evolve=False)
    with pytest.warns(UserWarning, match="MAX_REFINED_PIECES"):
        res = make("path", spec).plan(prob, Termination(wall_s=cap), seed=0)
    assert within_cap(res, cap), res.wall_s
    assert res.status.value in ("timeout", "violating", "infeasible") and res.samples is not None


# ----------------------------------------------------------------------- planner messages


def test_the_references_straight_line_message_says_what_the_line_is():
    from planners.base import Termination
    from planners.registry import make

    prob = _tiny_core_problem(evolve=False)
    with pytest.warns(UserWarning):
        res = make("path", "reference").plan(prob, Termination(wall_s=1e-3), seed=0)
    head = res.message.split(" (")[0]
    assert res.message.count(head) == 1, res.message
    assert "straight line attached (path violates: current=" in res.message


@pytest.mark.parametrize("planner", ["RRTstar", "FMT"])
def test_ompl_on_a_1_m_area_gives_a_clear_answer(planner):
    from mission.problems import leg_problem
    from planners.base import Termination
    from planners.registry import make

    prob = leg_problem(load_scenario(text="base = 'none'\n[area]\nx = [0, 1]\ny = [0, 1]\n"
                                          "[leg]\nstart = [0.1, 0.1, 10]\ngoal = [0.9, 0.9, 10]\n"))
    res = make("path", f"ompl:planner={planner}").plan(prob, Termination(wall_s=1.0), seed=0)
    assert res.status.value == "valid" and res.valid, res.message
    assert res.travel_time_s == pytest.approx(0.8 * 2 ** 0.5 / 2.5, rel=1e-6)
