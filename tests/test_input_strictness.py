"""Options, records and environment variables checked as strictly as scenario
files: exit 2 with one line naming what is wrong (the option, the record's
field, the variable), before any work; messages print the value as given."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from test_export import make_record
from test_input_limits import REPO, run_cli

# ----------------------------------------------------------------------- synchron compare


@pytest.fixture
def never_sweeps(monkeypatch):
    import comparisons.runner

    def fail(*a, **k):
        raise AssertionError("a run started before the options were checked")

    monkeypatch.setattr(comparisons.runner, "sweep", fail)


@pytest.mark.parametrize("argv,message", [
    (["path-zermelo", "--budget", "inf"], "--budget: must be a positive finite number of seconds, at most 100000, "
                                          "got inf"),
    (["path-zermelo", "--budget", "nan"], "--budget: must be a positive finite number of seconds"),
    (["path-zermelo", "--budget", "0"], "--budget: must be a positive finite number of seconds, at most 100000, "
                                        "got 0"),
    (["path-zermelo", "--runs", "0"], "--runs: must be in [1, 10000], got 0"),
    (["path-zermelo", "--option", "bogus=1"], "path-zermelo: --option bogus: no such option; it takes none"),
    (["path-vortex", "--option", "cses=3"], "path-vortex: --option cses: no such option (did you mean 'cases'?)"),
    (["path-vortex", "--option", "cases=abc"], "path-vortex: --option cases: 'abc' is not valid"),
    (["mission-montecarlo", "--option", "waypoints=1000-2000"],
     "mission-montecarlo: --option waypoints: must be in [2, 300], got '1000-2000'"),
    (["mission-montecarlo", "--option", "budget=inf"], "mission-montecarlo: --option budget: must be in [0, "),
    (["mission-montecarlo", "--option", "missions=99999999"],
     "mission-montecarlo: --option missions: must be in [0, 10000]"),
    (["path-zermelo", "--runs", "abc"], "argument --runs: invalid int value: 'abc' (see synchron compare --help)"),
    (["path-zermelo", "--executor", "local:0"], "--executor: executor 'local:0'"),
])
def test_compare_options_are_checked_before_any_run(tmp_path, never_sweeps, argv, message):
    out = tmp_path / "report"
    code, err = run_cli("compare", *argv, "--quick", "--out", str(out))
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and err.startswith(f"synchron: error: {message}"), err
    assert not (out / "store.jsonl").exists()


def test_compare_with_the_suites_own_numbers_still_plans(tmp_path, monkeypatch):
    """The defaults apply when an option is not given (and only then: 0 is not "not given")."""
    from comparisons import cli

    seen = {}
    monkeypatch.setattr(cli, "_run_jobs", lambda args, req, jobs, store, meta: seen.update(req=req, jobs=jobs) or 0)
    code, err = run_cli("compare", "path-zermelo", "--quick", "--no-figures", "--out", str(tmp_path / "r"))
    assert code == 0, err
    assert seen["req"].runs >= 1 and seen["req"].budget > 0 and len(seen["jobs"]) >= 1


# ----------------------------------------------------------------------- records


@pytest.mark.parametrize("edit,field", [
    (lambda r: r.update(vehicle="fast"), "vehicle: must be a JSON object, got 'fast'"),
    (lambda r: r["vehicle"].update(speed="2.5"), "vehicle.speed: must be a positive speed in m/s, got '2.5'"),
    (lambda r: r["legs"][1].update(path=[p[:2] for p in r["legs"][1]["path"]]),
     "legs[1].path[0]: must be [x, y, z] (m, depth positive down), got [2500.0, 6000.0]"),
    (lambda r: r["network"].update(waypoints=[[0, 0], [1, 1], [2, 2]]), "network.waypoints[0]: must be [x, y, z]"),
    (lambda r: r.update(flown_sequence=[1, 2.5]), "flown_sequence[1]: waypoint number 2.5 is not in 1..5"),
    (lambda r: r.update(flown_sequence=[True, 2]), "flown_sequence[0]: waypoint number True is not in 1..5"),
    (lambda r: r["legs"][0].update(times="soon"), "legs[0].times: must be a JSON array, got 'soon'"),
    (lambda r: r.update(legs={"0": {}}), "legs: must be a JSON array"),
    (lambda r: r["network"]["tasks"][0].update(weight=None), "network.tasks[0].weight: must be a finite number"),
    (lambda r: r.update(frame=[1, 2]), "frame: must be a JSON object"),
])
def test_hand_edited_records_name_the_field(tmp_path, edit, field):
    rec = make_record()
    edit(rec)
    p = tmp_path / "record.json"
    p.write_text(json.dumps(rec))
    code, err = run_cli("export", str(p), "--format", "geojson", "--out", str(tmp_path / "m.geojson"))
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and err.startswith(f"synchron: error: {p}: {field}"), err
    assert not (tmp_path / "m.geojson").exists()


def test_a_deeply_nested_record_is_exit_2(tmp_path):
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    code, err = run_cli("export", str(p), "--format", "kml", "--out", str(tmp_path / "m.kml"))
    assert code == 2 and err.startswith(f"synchron: error: {p}: not a JSON mission record") and len(err) < 300, err


# ----------------------------------------------------------------------- environment


@pytest.mark.parametrize("value", ["abc", "0", "-1", "nan", "inf", "-inf", ""])
def test_a_bad_memory_limit_is_refused_before_any_work(monkeypatch, value):
    monkeypatch.setenv("SYNCHRON_MEMORY_LIMIT_GB", value)
    code, err = run_cli("planners")
    if not value:  # unset: the default
        assert code == 0
        return
    assert code == 2 and err.strip() == (f"synchron: error: SYNCHRON_MEMORY_LIMIT_GB must be a positive finite "
                                         f"number of gigabytes, got {value!r}"), err


def test_a_good_memory_limit_is_used(monkeypatch):
    from models.limits import memory_limit_bytes

    monkeypatch.setenv("SYNCHRON_MEMORY_LIMIT_GB", "0.25")
    assert run_cli("planners")[0] == 0 and memory_limit_bytes() == pytest.approx(2.5e8)


# ----------------------------------------------------------------------- messages


def test_a_value_past_its_bound_is_printed_as_given(tmp_path):
    f = tmp_path / "a.toml"
    f.write_text("[area]\nx = [0, 1000001]\n")
    code, err = run_cli("path", str(f), "--planner", "straight")
    assert code == 2 and err.strip() == "synchron: error: area.x: must be <= 1000000, got 1000001", err
    f.write_text("[vehicle]\nspeed = 50.000001\n")
    code, err = run_cli("path", str(f), "--planner", "straight")
    assert err.strip() == "synchron: error: vehicle.speed: must be <= 50, got 50.000001", err


@pytest.mark.parametrize("at,fragment", [
    ("100,100,10,1e300", "--at: the time must be in [0, 1000000000] s since the mission start (the range of "
                         "leg.start_time), got 1e+300"),
    ("100,100,10,-5", "--at: the time must be in [0, 1000000000] s"),
    ("100,100,-1e300,0", "--at: the depth must be >= 0 m (positive down), got -1e+300"),
])
def test_field_names_the_option_the_user_gave(tmp_path, at, fragment):
    f = tmp_path / "evolving.toml"
    f.write_text('[current]\nkind = "lamb"\nevolve = true\n')
    code, err = run_cli("field", str(f), "--at", at)
    assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith(f"synchron: error: {fragment}"), err
    assert "current.update_rate" not in err and len(err) < 200


def test_a_time_too_far_for_the_evolving_fields_memory_names_at(tmp_path, monkeypatch):
    f = tmp_path / "evolving.toml"
    f.write_text('[current]\nkind = "lamb"\nevolve = true\nupdate_rate = 3600\n[mission]\ntime_budget_s = 100\n')
    code, err = run_cli("field", str(f), "--at", "100,100,10,1e9")
    assert code == 2 and err.startswith("synchron: error: --at: at t = 1000000000 s, 1000000002 random-walk steps"), err


def test_warnings_are_one_line_without_the_source_line(tmp_path):
    script = ("import warnings, sys\nfrom mission.console import guarded\n"
              "def command(args):\n    warnings.warn('current.path: covers only part of the area')\n"
              "    warnings.warn('overflow', RuntimeWarning)\n    return 0\n"
              "sys.exit(guarded(command, None))\n")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(REPO)})
    assert r.returncode == 0
    assert r.stderr.splitlines() == ["synchron: warning: current.path: covers only part of the area",
                                     "synchron: warning: RuntimeWarning: overflow"], r.stderr
