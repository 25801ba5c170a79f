"""Every constant the compiled physics (models/_compiled_physics.py) copies equals its source.

The kernels cannot read the definitions' constants at run time (numba takes
module globals as compile-time constants, and the models floor cannot import
the planners'), so they hold copies; a change at the source that forgets its
copy fails here, not as a rare disagreement between the two backends.
"""
from __future__ import annotations

import inspect
import re
from pathlib import Path

import numpy as np
import pytest

from models import _compiled_physics as K
from models import obstacles, terrain, vehicle
from planners.path import verdict

#: kernel constant -> its source
COPIES = {
    "_CRAWL": vehicle.MIN_GROUND_SPEED_FRACTION,
    "_MIN_EXCESS": vehicle.MIN_INFEASIBLE_EXCESS,
    "_BIG": float(np.nan_to_num(np.inf)),
    "_NO_LAND": terrain.NO_LAND_DISTANCE,
    "_MIN_LENGTH2_M2": obstacles._MIN_LENGTH2_M2,
    "_CORNER_RAD": verdict._CORNER_RAD,
    "_HEADING_ULPS": verdict._HEADING_ULPS,
    "_NO_HEADING_M": verdict._NO_HEADING_M,
    "_AT_REST_M_S": verdict._AT_REST_M_S,
    "_MIN_DT_S": verdict._MIN_DT_S,
    "_MIN_HALF_RUN_M": verdict._MIN_HALF_RUN_M,
    "_MAX_TURN_RAD": verdict._MAX_TURN_RAD,
    "_AT_END_M": verdict._AT_END_M,
    "_EXACT_MARGIN_M": verdict._EXACT_MARGIN_M,
    "_INSIDE_LAND_M": verdict._INSIDE_LAND_M,
    "_LONE_PIECE_M": verdict._LONE_PIECE_M,
    "_CROSSING_M": verdict._CROSSING_M,
}


@pytest.mark.parametrize("name", sorted(COPIES))
def test_each_copied_constant_equals_its_source(name):
    assert getattr(K, name) == COPIES[name]  # exactly: the backends must agree to the last digit


def test_every_copy_is_listed_with_the_source_its_comment_names():
    """The block of copies in the kernel module names each source; this test knows them all."""
    text = Path(K.__file__).read_text(encoding="utf-8")
    block = text[text.index("# Copies of the definitions' constants."):text.index("# The kernels' own:")]
    named = dict(re.findall(r"^(_[A-Z0-9_]+) = .*# ([\w.]+)", block, flags=re.M))
    assert set(named) == set(COPIES)
    for name, source in named.items():
        if source.startswith(("models.", "planners.")):
            module, _, attr = source.rpartition(".")
            assert COPIES[name] == getattr(__import__(module, fromlist=[attr]), attr), name


def test_the_corner_test_band_brackets_the_corner_threshold():
    """Outside (_STRAIGHT_BELOW, _SHARP_ABOVE) the bound |cross| / dot of a turn decides the vertex without
    atan2; the band must hold _CORNER_RAD with room for the bound's rounding (some 1e-15 relative)."""
    assert 0.0 < K._STRAIGHT_BELOW <= 0.95  # factors of the vertex's tolerance (at least _CORNER_RAD)
    assert K._SHARP_ABOVE >= 1.05


def test_the_travel_time_defaults_are_the_definitions():
    """The compiled travel-time law's fixed-point settings default to the numpy definition's."""
    numpy_law = inspect.signature(vehicle.travel_time).parameters
    compiled = inspect.signature(K.travel_time_arrays).parameters
    for name in ("max_passes", "tol_s"):
        assert compiled[name].default == numpy_law[name].default, name
