"""Energy in TOM-P and Synchron, and the best departure time (issue 28), end to end on small missions."""
import json
import math

import numpy as np
import pytest

from mission.departure import best_leg_departure, departure_times
from mission.report import table2, table2_legend
from mission.synchron import run_mission
from models.energy import EnergyModel
from models.ocean import TidalCurrent
from models.scenario import load_scenario
from planners.base import PathProblem, Termination
from planners.registry import make
from synchron.cli import main
from tests.test_mission import SMALL

P_CRUISE = float(EnergyModel().power_w(2.5))  # the default vehicle's power at 2.5 m/s, W


def scenario(extra: str = "", budget: float = 4000.0, seed: int = 3, guard: str | None = None):
    text = SMALL.format(seed=seed, budget=budget, route="greedy", path="straight")
    if guard is not None:
        text = text.replace("observation_noise = 0.05", f'observation_noise = 0.05\nguard = "{guard}"')
    return load_scenario(text=text + extra)


def battery(budget_s: float = 4000.0, aware: bool = False) -> str:
    text = f"[vehicle]\nbattery_wh = {P_CRUISE * budget_s / 3600.0!r}\n"
    if aware:
        text += 'speed_range = [0.8, 2.5]\n'
    return text


def test_a_battery_at_the_fixed_speed_flies_the_time_budgets_mission():
    """The battery of the time budget's energy at the cruise speed, the speed fixed: the same mission, counted in
    Wh (the same route, legs and times; the energy left is the time left at the cruise speed's power), both with
    the learned reserve (a battery's guard); a mission on a time budget has no energy keys in its record."""
    extra = '[current]\nkind = "uniform"\nu = 0.3\nv = -0.2\n'
    timed = run_mission(scenario(extra, guard="reserve")).to_dict()
    on_battery = run_mission(scenario(extra + battery())).to_dict()
    assert "energy" not in timed and all("e_path_wh" not in leg for leg in timed["legs"])
    assert timed["arrived"] and on_battery["arrived"]
    assert on_battery["flown_sequence"] == timed["flown_sequence"]
    assert on_battery["weight_collected"] == timed["weight_collected"]
    np.testing.assert_allclose([leg["t_path_s"] for leg in on_battery["legs"]],
                               [leg["t_path_s"] for leg in timed["legs"]], rtol=1e-12)
    e = on_battery["energy"]
    assert on_battery["time_budget_s"] is None and on_battery["remaining_time_s"] is None
    assert e["remaining_wh"] == pytest.approx(timed["remaining_time_s"] * P_CRUISE / 3600.0, rel=1e-9)
    assert e["used_wh"] + e["remaining_wh"] == pytest.approx(e["budget_wh"])
    for leg in on_battery["legs"]:
        assert leg["e_path_wh"] == pytest.approx(leg["t_path_s"] * P_CRUISE / 3600.0, rel=1e-9)
        assert leg["mean_speed_m_s"] == pytest.approx(2.5)


def test_the_energy_aware_mission_goes_further_on_the_same_battery():
    fixed = run_mission(scenario(battery(2000.0), budget=2000.0, seed=4)).to_dict()
    text = SMALL.format(seed=4, budget=2000.0, route="greedy", path="straight").replace(
        'path = "straight"', 'path = "straight"\nobjective = "energy"')
    aware = run_mission(load_scenario(text=text + battery(2000.0, aware=True))).to_dict()
    assert fixed["arrived"] and aware["arrived"] and aware["collisions"] == 0
    assert aware["planners"]["objective"] == "energy"
    assert aware["distance_m"] > 1.3 * fixed["distance_m"]
    assert aware["weight_collected"] >= fixed["weight_collected"]
    assert 0 <= aware["energy"]["remaining_wh"] < aware["energy"]["budget_wh"]
    speeds = [leg["mean_speed_m_s"] for leg in aware["legs"]]
    assert all(0.8 - 1e-9 <= v <= 2.5 + 1e-9 for v in speeds) and np.mean(speeds) < 2.0
    plans = aware["route_plans"]
    assert all(p["t_total_s"] is None and p["e_total_wh"] > 0 for p in plans)
    assert plans[0]["e_m_wh"] <= plans[0]["e_total_wh"]
    text2 = table2(aware)
    assert "E_path" in text2 and "Wh left of" in text2 and "E_left" in table2_legend(aware)
    assert "E_path" not in table2(fixed).split("M_SEQ-1")[0]  # (the header line only in energy records)


def test_the_best_departure_of_a_tidal_leg_is_the_exact_one_within_a_step():
    """A straight leg in the tide u(t) = U sin(2 pi t / T): the leg's time is exact by root finding
    (x(t0 + T) = d), its minimum over t0 on a 1-s grid is the exact optimum; the search's best departure lies
    within one of its steps of it."""
    from scipy.optimize import brentq

    U, period, V, d = 1.0, 3600.0, 2.5, 3000.0

    def exact_time(t0):
        x = lambda t: V * (t - t0) - U * period / (2 * math.pi) * (math.cos(2 * math.pi * t / period)  # noqa: E731
                                                                   - math.cos(2 * math.pi * t0 / period)) - d
        return brentq(x, t0, t0 + d / (V - U) + 10.0) - t0

    grid = np.arange(0.0, period, 1.0)
    t_star = grid[int(np.argmin([exact_time(t) for t in grid]))]
    problem = PathProblem(start=[0, 0, 10.0], goal=[d, 0, 10.0], current=TidalCurrent(amplitude_u=U, period_s=period))
    for spec, step in (("straight", 100.0), ("firefly:fireflies=12,iterations=8", 300.0)):
        res, chosen, curve = best_leg_departure(make("path", spec), problem, Termination(30.0), 1, (0.0, period), step)
        assert curve["step_s"] == step and len(curve["times_s"]) == period / step + 1
        assert abs(curve["depart_s"] - t_star) <= step, spec
        assert chosen.start_time_s == curve["depart_s"] and res.valid
        assert res.travel_time_s == pytest.approx(exact_time(curve["depart_s"]), rel=2e-3)


def test_departure_times_cover_the_window():
    np.testing.assert_allclose(departure_times((0, 100), 30), [0, 30, 60, 90, 100])
    assert len(departure_times((0, 100))) == 21 and departure_times((5, 5)).tolist() == [5.0]


def planned_leg(tmp_path, capsys, text: str):
    """``synchron path`` on a scenario ``text`` with the straight planner: (its JSON, the scenario file, --out)."""
    p, out = tmp_path / "leg.toml", tmp_path / "out"
    p.write_text(text)
    assert main(["path", str(p), "--planner", "straight", "--json", "--out", str(out)]) == 0
    return json.loads(capsys.readouterr().out), p, out


def test_synchron_path_searches_a_departure_window(tmp_path, capsys):
    d, p, out = planned_leg(tmp_path, capsys, '[current]\nkind = "tidal"\namplitude_u = 1.0\nperiod_s = 3600\n'
                            '[leg]\nstart = [0, 0, 10]\ngoal = [3000, 0, 10]\ndepart = [0, 3600]\ndepart_step_s = 600\n')
    dep = d["departure"]
    assert dep["times_s"] == [0, 600, 1200, 1800, 2400, 3000, 3600] and d["start_time_s"] == dep["depart_s"] == 600
    assert (out / "departure.png").stat().st_size > 10_000
    gj = json.loads((out / "leg.geojson").read_text())
    assert gj["features"][0]["properties"]["departure"]["depart_s"] == 600
    p.write_text(p.read_text() + "start_time = 10\n")
    assert main(["path", str(p)]) == 2 and "leg.depart" in capsys.readouterr().err


def test_synchron_path_reports_energy_speeds_and_the_pareto_figure(tmp_path, capsys):
    d, _, out = planned_leg(tmp_path, capsys, '[vehicle]\nspeed_range = [0.5, 2.5]\n[current]\nkind = "uniform"\n'
                            'u = -0.4\n[planners]\nobjective = "energy"\n[leg]\nstart = [0, 0, 10]\n'
                            'goal = [2000, 0, 10]\n')
    assert d["objective"] == "energy" and d["energy_wh"] > 0 and 0.5 <= d["speed_m_s"]["mean"] <= 2.5
    assert all("speed_m_s" in row for row in d["samples"])
    assert "speed_m_s" in (out / "leg.csv").read_text().splitlines()[0]
    assert (out / "pareto.png").stat().st_size > 10_000


def test_a_mission_departs_at_the_best_time_of_its_window(tmp_path, capsys):
    """synchron run: the departure of the window whose first route is best, its curve in the record and in
    departure.png."""
    extra = ('[current]\nkind = "tidal"\namplitude_u = 0.8\namplitude_v = 0.4\nperiod_s = 7200\n'
             '[forecast]\nkind = "tidal"\namplitude_u = 0.8\namplitude_v = 0.4\nperiod_s = 7200\n')
    text = SMALL.format(seed=5, budget=3000, route="greedy", path="straight").replace(
        "observation_noise = 0.05", "observation_noise = 0.05\ndepart = [0, 7200]\ndepart_step_s = 1200")
    p, out = tmp_path / "tide.toml", tmp_path / "out"
    p.write_text(text + extra)
    assert main(["run", str(p), "--quiet", "--out", str(out)]) in (0, 1)
    capsys.readouterr()
    rec = json.loads((out / "record.json").read_text())
    assert (out / "departure.png").stat().st_size > 10_000
    dep = rec["departure"]
    assert dep["times_s"] == [0, 1200, 2400, 3600, 4800, 6000, 7200] and dep["unit"] == "s"
    best = max(range(len(dep["times_s"])), key=lambda i: (dep["valid"][i], dep["weight"][i], -dep["expected"][i]))
    assert dep["depart_s"] == dep["times_s"][best]
    assert rec["legs"][0]["times"][0] == pytest.approx(dep["depart_s"])  # the mission began then
    # the time budget runs from the departure
    assert rec["remaining_time_s"] == pytest.approx(3000 - sum(leg["t_path_s"] for leg in rec["legs"]))
    assert f"departed at {dep['depart_s']:.0f} s" in table2(rec)


def test_exports_carry_the_legs_speeds_and_the_departure(tmp_path):
    """MOOS: each leg's BHV_Waypoint at the leg's speed; QGC: a speed-change item (178) where the speed
    changes; GeoJSON / KML: the speeds and the departure time in the properties."""
    from mission.exporters import export_record

    text = SMALL.format(seed=4, budget=2000.0, route="greedy", path="straight").replace(
        'path = "straight"', 'path = "straight"\nobjective = "energy"').replace(
        "observation_noise = 0.05", "observation_noise = 0.05\ndepart = [0, 600]\ndepart_step_s = 300")
    rec = run_mission(load_scenario(text=text + battery(2000.0, aware=True))).to_dict()
    speeds = [leg["mean_speed_m_s"] for leg in rec["legs"]]
    bhv = export_record(rec, "moos", tmp_path / "m.bhv", scenario=None).read_text()
    moos_speeds = [float(line.split("=")[1]) for line in bhv.splitlines() if line.strip().startswith("speed ")]
    assert moos_speeds[1:] == pytest.approx([round(v, 3) for v in speeds], abs=1e-3)  # (the first: to the start)
    assert f"SYNCHRON_DEPART_S = {rec['departure']['depart_s']:.1f}" in bhv
    plan = json.loads(export_record(rec, "qgc", tmp_path / "m.plan", scenario=None).read_text())
    changes = [it["params"][1] for it in plan["mission"]["items"] if it["command"] == 178]
    assert changes and all(0.8 <= v <= 2.5 for v in changes)
    assert [it["doJumpId"] for it in plan["mission"]["items"]] == list(range(1, len(plan["mission"]["items"]) + 1))
    gj = json.loads(export_record(rec, "geojson", tmp_path / "m.geojson", scenario=None).read_text())
    props = gj["features"][0]["properties"]
    assert props["departure_s"] == rec["departure"]["depart_s"]
    assert len(props["speeds_m_s"]) == len(gj["features"][0]["geometry"]["coordinates"])
    kml = export_record(rec, "kml", tmp_path / "m.kml", scenario=None).read_text()
    assert "leg_speeds_m_s" in kml and "departure_s" in kml
    # a mission on a time budget at the fixed speed exports as before: no speed changes, no new keys
    plain = run_mission(scenario()).to_dict()
    plan = json.loads(export_record(plain, "qgc", tmp_path / "p.plan", scenario=None).read_text())
    assert all(it["command"] == 16 for it in plan["mission"]["items"])
    gj = json.loads(export_record(plain, "geojson", tmp_path / "p.geojson", scenario=None).read_text())
    assert "speeds_m_s" not in gj["features"][0]["properties"]


def test_a_battery_takes_the_learned_reserve_and_refuses_the_risk_guard(tmp_path, capsys):
    """P_home is a probability on time: a battery in Wh flies the reserve learned on energy (chosen when
    mission.guard is left out, stated in the record), an explicit guard = "risk" is exit 2 naming the key, and
    the suites refuse --option guard=risk with a battery."""
    from comparisons.suites import SuiteInputError, SuiteOptions
    from comparisons.suites.mission_montecarlo import MissionMonteCarlo
    from models.scenario import ScenarioError

    rec = run_mission(scenario(battery(2000.0), budget=2000.0, seed=4)).to_dict()
    assert rec["guard"]["kind"] == "reserve" and "no P_home" in rec["guard"]["basis"]
    assert all(p.get("p_home") is None for p in rec["route_plans"]) and rec["arrived"]
    assert "basis" not in run_mission(scenario(budget=2000.0, seed=4)).to_dict()["guard"]
    with pytest.raises(ScenarioError, match="mission.guard"):
        scenario(battery(), guard="risk")
    p = tmp_path / "s.toml"
    p.write_text(SMALL.format(seed=1, budget=2000.0, route="greedy", path="straight").replace(
        "observation_noise = 0.05", 'observation_noise = 0.05\nguard = "risk"') + battery())
    assert main(["run", str(p), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "mission.guard" in err and "battery_wh" in err and len(err.splitlines()) == 1
    suite = MissionMonteCarlo(SuiteOptions(quick=True, extra={"energy": "aware", "guard": "risk"}))
    with pytest.raises(SuiteInputError, match="reserve guard"):
        suite.cases()


def test_the_risk_guard_times_its_members_at_the_objectives_speed():
    """On a time budget with the speed a decision and the energy as the objective, P_home's members are timed at
    the still-water speed of least energy (v* = (hotel / 2k)^(1/3)), not at the cruise speed."""
    from models.energy import still_water_best_speed

    text = SMALL.format(seed=4, budget=4000.0, route="greedy", path="straight").replace(
        'path = "straight"', 'path = "straight"\nobjective = "energy"')
    rec = run_mission(load_scenario(text=text + '[vehicle]\nspeed_range = [0.8, 2.5]\n')).to_dict()
    model = EnergyModel()
    assert rec["guard"]["kind"] == "risk"
    assert rec["guard"]["speed_m_s"] == pytest.approx(still_water_best_speed(model.hotel_w, model.propulsion_k),
                                                      rel=1e-6)
    assert rec["collisions"] == 0 and rec["route_plans"][0]["p_home"] is not None


def test_a_slow_flight_is_judged_at_the_speeds_it_flew():
    """The truth's verdict times a track as it was flown: a moving obstacle drifting east at 0.5 m/s crosses a
    northward leg where a vehicle at 1 m/s meets it (y = 0 at t = 1000 s) and a vehicle at the cruise speed
    does not; the slow flight is a collision, judged at its speeds (at 2.5 m/s the judge would miss it), and a
    leg's stretches are joined with their own speeds."""
    from mission.leg import _joined_speeds
    from mission.world import World

    text = ('base = "none"\nseed = 1\n[area]\nx = [-2000, 2000]\ny = [-2000, 2000]\ndepth = [0, 50]\n[vehicle]\n'
            'speed_range = [0.8, 2.5]\n[current]\nkind = "uniform"\nu = 0.5\n'
            '[[obstacles]]\nx = -500\ny = 0\nz = 10\nradius = 80\nsigma = 0\nmoving = true\n')
    world = World(load_scenario(text=text), 1)
    track = np.c_[np.zeros(41), np.linspace(-1000, 1000, 41), np.full(41, 10.0)]
    slow = world.fly(track, 0.0, np.full(40, float(np.hypot(1.0, 0.5))))  # 1 m/s over the ground, crabbing
    fast = world.fly(track, 0.0)
    assert slow.arrival_s[20] == pytest.approx(1000.0, rel=1e-3) and fast.arrival_s[20] < 500
    assert world.judge(slow)["obstacle_hits"] > 0 and world.judge(slow)["min_obstacle_clearance_m"] < 0
    assert world.judge(fast)["obstacle_hits"] == 0
    a, b = slow.until(600.0), slow.after(600.0)
    V = _joined_speeds([a, b], 2.5)
    assert len(V) == len(a.samples) + len(b.samples) - 2 and np.allclose(V, np.hypot(1.0, 0.5))
    assert _joined_speeds([fast.until(100.0), fast.after(100.0)], 2.5) is None


def test_the_documented_tidal_leg_prints_what_docs_energy_md_shows(tmp_path, capsys):
    """docs/energy.md's worked example: the best departure of the 6 km leg in the M2 tide, its energy and its
    speed (the following stream's optimum, slower than the still-water 1.16 m/s), and the worst departure."""
    from pathlib import Path

    toml = Path(__file__).resolve().parent.parent / "docs" / "energy_tidal_leg.toml"
    assert main(["path", str(toml), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["start_time_s"] == 8944.0 and d["energy_wh"] == pytest.approx(55.079, abs=1e-3)
    assert d["travel_time_s"] == pytest.approx(3948.328, abs=1e-3)
    assert 0.925 <= d["speed_m_s"]["min"] and d["speed_m_s"]["max"] <= 0.935
    dep = d["departure"]
    worst = int(np.argmax(dep["energy_wh"]))
    assert dep["times_s"][worst] == 31304.0 and dep["energy_wh"][worst] == pytest.approx(150.0, abs=0.05)
