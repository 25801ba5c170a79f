"""The command line: exit codes, one-line errors without tracebacks, JSON output."""
import json
import subprocess
import sys

import pytest

from synchron.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def uniform_leg(tmp_path):
    p = tmp_path / "leg.toml"
    p.write_text('base = "none"\n[current]\nkind = "uniform"\nu = 0.8\nv = -0.5\n[leg]\nstart = [0, 0, 10]\n'
                 'goal = [3000, 1000, 10]\n')
    return p


def test_path_straight_json(capsys, uniform_leg):
    code, out, err = run(capsys, "path", str(uniform_leg), "--planner", "straight", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["status"] == "valid"
    assert d["travel_time_s"] == pytest.approx(1056.6659027873645, rel=1e-9)
    assert d["length_m"] == pytest.approx(3162.2776601683795)
    assert d["violation"] == 0.0 and d["cpu_s"] >= 0


@pytest.mark.parametrize("text,key", [
    ('[current]\nkind = "uniform"\nu = "x"\n', "current.u"),
    ('[vehicle]\nspeed = nan\n', "vehicle.speed"),
    ('[leg]\nstart = [99999, 0, 10]\n', "leg.start"),
    ('[leg]\nstart_velocity = [nan, 0, 0]\n', "leg.start_velocity"),
    ('[leg]\nstart_run = 0\n', "leg.start_run"),
    ('[bogus]\n', "bogus"),
])
def test_bad_scenarios_exit_2_with_one_line(capsys, tmp_path, text, key):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    code, out, err = run(capsys, "path", str(p), "--planner", "straight")
    assert code == 2
    assert key in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_leg_planned_on_the_move_is_judged_from_its_heading(capsys, tmp_path):
    # flying north at 2.5 m/s with 5 m of straight run behind it, the vehicle cannot swing onto the
    # straight line east; from rest (or with a long approach) it can
    text = 'base = "none"\n[current]\nkind = "uniform"\n[leg]\nstart = [0, 0, 10]\ngoal = [3000, 0, 10]\n'
    verdicts = {}
    for name, extra in (("rest", ""), ("north", "start_velocity = [0, 2.5, 0]\nstart_run = 5\n"),
                        ("long", "start_velocity = [0, 2.5, 0]\nstart_run = 5000\n")):
        p = tmp_path / f"{name}.toml"
        p.write_text(text + extra)
        code, out, err = run(capsys, "path", str(p), "--planner", "straight", "--json")
        verdicts[name] = (code, json.loads(out)["violations"]["yaw_rate"])
    assert verdicts["rest"] == (0, 0.0) and verdicts["long"] == (0, 0.0)
    assert verdicts["north"][0] == 1 and verdicts["north"][1] > 0


def test_unknown_planner_lists_known_ones(capsys, uniform_leg):
    code, out, err = run(capsys, "path", str(uniform_leg), "--planner", "teleport")
    assert code == 2 and "teleport" in err and "straight" in err
    code, out, err = run(capsys, "path", str(uniform_leg), "--planner", "straight:warp=9")
    assert code == 2 and "warp" in err and "n_samples" in err


def test_infeasible_leg_exits_1(capsys, tmp_path):
    p = tmp_path / "strong.toml"
    p.write_text('base = "none"\n'
                 '[current]\nkind = "uniform"\nv = 3.0\n[leg]\nstart = [0, 0, 10]\ngoal = [3000, 0, 10]\n')
    code, out, err = run(capsys, "path", str(p), "--planner", "straight", "--json")
    assert code == 1
    d = json.loads(out)
    assert d["status"] == "violating" and d["violations"]["current"] > 0


def test_planners_lists_the_registry(capsys):
    code, out, err = run(capsys, "planners", "--json")
    assert code == 0
    rows = json.loads(out)
    names = {(r["kind"], r["name"]) for r in rows}
    assert ("path", "straight") in names and ("route", "aco") in names
    straight = next(r for r in rows if r["name"] == "straight")
    assert straight["params"] == {"n_samples": None}


def test_console_script_exit_code(uniform_leg, tmp_path):
    bad = tmp_path / "b.toml"
    bad.write_text("[vehicle]\nspeed = -2\n")
    r = subprocess.run([sys.executable, "-m", "synchron", "path", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and "vehicle.speed" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("value", ["0", "two"])
def test_a_bad_thread_count_is_refused_before_any_work(capsys, monkeypatch, uniform_leg, value):
    monkeypatch.setenv("SYNCHRON_THREADS", value)
    code, out, err = run(capsys, "path", str(uniform_leg), "--planner", "straight")
    assert code == 2 and out == "" and err.strip().count("\n") == 0 and "SYNCHRON_THREADS" in err


@pytest.mark.parametrize("value", ["no", "2"])
def test_a_bad_keep_memory_setting_is_refused_before_any_work(capsys, monkeypatch, uniform_leg, value):
    monkeypatch.setenv("SYNCHRON_KEEP_MEMORY", value)
    code, out, err = run(capsys, "path", str(uniform_leg), "--planner", "straight")
    assert code == 2 and out == "" and err.strip().count("\n") == 0 and "SYNCHRON_KEEP_MEMORY" in err


def test_route_on_a_classic_instance_with_the_exact_planner(capsys):
    from planners.route.instances import DATA_ROOT

    inst = DATA_ROOT / "classic/tsiligirides/set1/tsiligirides_problem_1_budget_05.txt"
    code, out, err = run(capsys, "route", str(inst), "--planner", "milp", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["status"] == "optimal" and d["optimal"] and d["score"] == d["known_value"] == 10
    assert d["sequence"][0] == 1 and d["sequence"][-1] == 2 and d["time"] <= 5
    assert "HiGHS" not in out  # the solver's banner does not leak into the JSON


def test_route_on_a_scenario_network(capsys, tmp_path):
    p = tmp_path / "net.toml"
    p.write_text('base = "none"\n[network]\nwaypoints = 12\ntasks = 8\n[mission]\ntime_budget_s = 5000\n')
    code, out, err = run(capsys, "route", str(p), "--planner", "greedy", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["feasible"] and d["sequence"][0] == 1 and d["sequence"][-1] == 12 and d["time"] <= 5000
