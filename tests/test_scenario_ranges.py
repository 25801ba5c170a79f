"""Every value inside its documented range gives bounded work: scenarios drawn
across the schema's ranges (tests/scenario_ranges.py: ends included, tiny and
huge values on a log scale) through ``synchron path`` and ``synchron route``
end with exit 0, 1 or 2 (one line naming the key), stay within the memory
limit (:mod:`models.limits`) and finish within the planner's wall-clock cap
plus the world's set-up.

Derandomised and short in the default suite (``SYNCHRON_RANGE_EXAMPLES``,
default 24); set it higher for a longer search, e.g. ``SYNCHRON_RANGE_EXAMPLES=400``.
Memory is the process's peak resident set above what it held before the
case (Linux's VmHWM, reset through /proc/self/clear_refs), so the cases run
in this process, one after the other.
"""
from __future__ import annotations

import contextlib
import io
import os
import re
import time

import pytest
from caps import cap_limit_s
from fuzz_cases import names_a_key, to_toml
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st
from scenario_ranges import NETCDF_BASE, ranged_texts

from models.limits import memory_limit_bytes
from synchron.cli import main

EXAMPLES = int(os.environ.get("SYNCHRON_RANGE_EXAMPLES", "24"))
#: the planners' wall-clock cap in these runs, s
CAP_S = 1.0
#: what building a world may take besides the planner's cap (reading the ROMS file, a coast raster,
#: the network's edge estimates), generous for a busy machine
SETUP_S = 45.0
#: the memory a case may take above what the process held before it: the guard's limit of one
#: structure plus the libraries' working space
MEMORY_SLACK_BYTES = 0.5e9


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as fh:
        return int(re.search(rf"^{field}:\s+(\d+) kB", fh.read(), re.M).group(1))


def _reset_peak() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _measured(argv) -> tuple[int, str, float, float]:
    """(exit code, stderr, time s, peak resident bytes above the start) of ``synchron ARGV`` in this process;
    the time is the lesser of wall and CPU time (tests/caps.py: a busy machine stretches only the wall)."""
    measurable = _reset_peak()
    before = _status_kb("VmRSS") if measurable else 0
    err = io.StringIO()
    t0, c0 = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(argv)
    wall = min(time.perf_counter() - t0, time.process_time() - c0)
    extra = (_status_kb("VmHWM") - before) * 1024.0 if measurable else 0.0
    return code, err.getvalue(), wall, extra


RANGES = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck), phases=(Phase.explicit, Phase.generate))


#: the issue's cases, at the ends of the documented ranges: a vortex with the smallest core radius and a
#: strong circulation (today: 4.4 GB for ``straight``, 353 GiB asked by firefly), a regrid at 1e-9 m
TINY_CORE = ('[current]\nkind = "lamb"\nevolve = true\n'
             'vortices = [{x = 1500, y = 0, strength = 1e6, radius = 0.001}]\n')
FINEST_REGRID = to_toml({**NETCDF_BASE, "current": {**NETCDF_BASE["current"], "resolution_m": 1e-9}})


@pytest.mark.capped
@RANGES
@example(text=TINY_CORE, how=("path", "straight"))
@example(text=TINY_CORE, how=("path", "firefly"))
@example(text=FINEST_REGRID, how=("path", "straight"))
@given(text=ranged_texts(), how=st.sampled_from([("path", "straight")] * 3 + [("path", "firefly"),
                                                                               ("route", "greedy")]))
def test_values_in_their_documented_ranges_give_bounded_work(tmp_path_factory, text, how):
    command, planner = how
    path = tmp_path_factory.mktemp("ranges") / "case.toml"
    path.write_text(text, encoding="utf-8")
    code, err, wall, extra = _measured([command, str(path), "--planner", planner, "--time-budget", str(CAP_S)])
    case = f"{command} --planner {planner} of\n{text}\n-> exit {code}, {wall:.1f} s, {extra / 1e9:.2f} GB: {err}"
    assert code in (0, 1, 2), case
    assert "Traceback" not in err, case
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and names_a_key(lines[0].removeprefix("synchron: error: "), str(path), text), case
    assert extra <= memory_limit_bytes() + MEMORY_SLACK_BYTES, case
    assert wall <= cap_limit_s(CAP_S) + SETUP_S, case
