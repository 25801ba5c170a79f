"""Fuzzing the command line's inputs: odd scenario files through ``synchron
path`` and ``synchron route``, odd instance files through ``synchron route``.

Every case must end with a result (exit 0 or 1) or with exit 2 and one line
naming the key or the file: never exit 3 (internal error), never a traceback.
Derandomised (the same cases every run) and bounded to well under a minute;
scripts/fuzz_inputs.py runs the same generators longer with new seeds.
"""
from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

from fuzz_cases import instance_files, names_a_key, planner_specs, scenario_texts
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from synchron.cli import main

FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck),
                phases=(Phase.explicit, Phase.generate))  # no shrinking: a failure reports its case at once


def run_cli(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def check_outcome(code: int, err: str, path: str, what: str, text: str = "") -> None:
    assert code in (0, 1, 2), f"{what}: exit {code}: {err}"
    assert "Traceback" not in err, f"{what}: {err}"
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, f"{what}: {len(lines)} lines: {err}"
        message = lines[0].removeprefix("synchron: error: ")
        assert names_a_key(message, path, text), f"{what}: no key or file named: {message}"
        assert len(message) < 700, f"{what}: a {len(message)}-character message"


@FUZZ
@given(text=scenario_texts(), command=st.sampled_from(["path", "route"]), spec=st.data())
def test_fuzzed_scenarios_exit_cleanly(text, command, spec):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "fuzz.toml"
        p.write_text(text, encoding="utf-8")
        planner = spec.draw(planner_specs("path" if command == "path" else "route"))
        code, _, err = run_cli([command, str(p), "--planner", planner, "--time-budget", "0.2"])
        check_outcome(code, err, str(p), f"{command} of\n{text}", text)


@settings(FUZZ, max_examples=300)
@given(case=instance_files(), spec=st.data())
def test_fuzzed_instances_exit_cleanly(case, spec):
    suffix, text = case
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"fuzz{suffix}"
        p.write_text(text, encoding="utf-8")
        code, out, err = run_cli(["route", str(p), "--planner", spec.draw(planner_specs("route")),
                                  "--time-budget", "0.2"])
        check_outcome(code, err, str(p), f"route of\n{text}")
        if code == 2:
            assert str(p) in err  # instance errors name the file, then the key or line
