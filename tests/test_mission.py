"""The Synchron architecture end to end in the simulated ocean (small, fast scenarios)."""
import json
from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import box

from mission.estimates import estimate_edges
from mission.synchron import run_mission
from models.ocean import UniformCurrent
from models.scenario import load_scenario
from models.terrain import Terrain
from synchron.cli import main

SMALL = """
base = "none"
seed = {seed}
[area]
x = [0, 4000]
y = [0, 4000]
depth = [0, 50]
[network]
waypoints = 10
tasks = 6
[mission]
time_budget_s = {budget}
observation_noise = 0.05
[planners]
route = "{route}"
path = "{path}"
route_budget_s = 1.0
path_budget_s = 0.5
"""


def small(seed=1, budget=4000, route="greedy", path="straight", extra=""):
    return load_scenario(text=SMALL.format(seed=seed, budget=budget, route=route, path=path) + extra)


def travelled_edges(rec, upto_leg):
    return {tuple(sorted(leg["edge"])) for leg in rec["legs"][:upto_leg]}


def test_edge_estimates_detour_around_land_and_follow_the_current():
    island = Terrain.from_polygons([box(1500, -500, 2500, 500)], (-1000, 5000), (-3000, 3000), resolution_m=25)
    P = np.array([[0.0, 0, 10], [4000, 0, 10], [0, 2000, 10]])
    still = estimate_edges(P, 2.5, None, island, "water-forecast", x_range=(-1000, 5000), y_range=(-3000, 3000))
    assert (0, 1) in still.routes and (1, 0) in still.routes
    exact = 2 * np.hypot(1500 - 30, 500 + 30) + 1000 + 60  # round the corners at the clearance
    assert exact - 1 < still.lengths[0, 1] < 1.03 * exact
    assert still.times[0, 1] == pytest.approx(still.lengths[0, 1] / 2.5, rel=1e-3)
    assert (0, 2) not in still.routes and still.times[0, 2] == pytest.approx(2000 / 2.5)
    flow = estimate_edges(P, 2.5, UniformCurrent(0.5, 0.0), island, "water-forecast",
                          x_range=(-1000, 5000), y_range=(-3000, 3000))
    assert flow.times[0, 1] < still.times[0, 1] < flow.times[1, 0]
    naive = estimate_edges(P, 2.5, None, island, "straight-still")
    assert naive.times[0, 1] == pytest.approx(4000 / 2.5)


def test_mission_arrives_and_records_table2():
    rec = run_mission(small()).to_dict()
    assert rec["arrived"] and not rec["route_cut"] and rec["failure"] is None and rec["success"]
    assert rec["remaining_time_s"] >= 0
    assert rec["flown_sequence"][0] == 1 and rec["flown_sequence"][-1] == 10
    plan = rec["route_plans"][0]
    for key in ("sequence", "n_tasks", "weight", "valid", "mission_cost", "cpu_s", "t_m_s", "t_total_s"):
        assert key in plan
    assert plan["t_m_s"] <= plan["t_total_s"]
    for leg in rec["legs"]:
        for key in ("edge", "violation", "path_cost", "cpu_s", "t_path_s", "t_eps_s", "remaining_s", "replan"):
            assert key in leg
        # every LOP-P plan of the leg says which planner made it and what stopped its search
        assert leg["plans"] and all(p["planner"] == "straight" and p["stopped_by"] and p["status"] == "valid"
                                    and p["valid"] for p in leg["plans"])
    # remaining time bookkeeping: budget minus the flown times
    assert rec["legs"][-1]["remaining_s"] == pytest.approx(4000 - sum(leg["t_path_s"] for leg in rec["legs"]))


def test_overrun_triggers_a_replan_without_the_travelled_edges():
    # the truth has a strong current from the east that the forecast (still water) does not know
    extra = '[current]\nkind = "uniform"\nu = -1.2\n[forecast]\nkind = "none"\n'
    rec = run_mission(small(seed=3, budget=6000, extra=extra)).to_dict()
    replans = [k for k, leg in enumerate(rec["legs"]) if leg["replan"]]
    assert replans, "an eastward leg against the unforecast current must overrun"
    k = replans[0]
    leg = rec["legs"][k]
    assert leg["t_path_s"] > leg["t_eps_s"]
    new = rec["route_plans"][leg["plan"] + 1]
    assert new["sequence"][0] == leg["edge"][1]  # re-planned from this waypoint
    new_edges = {tuple(sorted(e)) for e in zip(new["sequence"][:-1], new["sequence"][1:])}
    assert not (new_edges & travelled_edges(rec, k + 1))
    assert new["t_total_s"] == pytest.approx(leg["remaining_s"])


def test_too_small_a_budget_cuts_the_route_and_fails_honestly(tmp_path, capsys):
    p = tmp_path / "tiny.toml"
    p.write_text(SMALL.format(seed=1, budget=60, route="greedy", path="straight"))
    code = main(["run", str(p), "--out", str(tmp_path / "out"), "--json", "--no-plots"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1
    assert out["route_cut"] and "no route" in out["route_cut_reason"]
    assert not out["success"] and not out["arrived"] and out["battery_out"] and "battery" in out["failure"]
    assert out["route_plans"][0]["valid"] is False
    assert (tmp_path / "out" / "record.json").exists()


def test_unforeseen_current_never_runs_silently_past_the_budget():
    # a cross current of almost V that the planners do not know (24 times the forecast's bias sigma) slows
    # every leg several times over: the guard may cut the route or the battery may run out (on main before
    # the risk guard it did both), but the record says which and why, and no time is flown past the budget
    extra = '[current]\nkind = "uniform"\nv = 2.45\n[forecast]\nkind = "none"\n'
    rec = run_mission(small(seed=2, budget=2500, extra=extra)).to_dict()
    assert rec["route_cut"] or rec["battery_out"]
    assert (rec["route_cut_reason"] if rec["route_cut"] else "battery ran out" in rec["failure"])
    assert rec["success"] == (rec["arrived"] and rec["collisions"] == 0)
    assert rec["remaining_time_s"] >= -1e-6
    assert all(leg["remaining_s"] >= -1e-6 for leg in rec["legs"])


def test_mission_is_deterministic_for_a_seed():
    a = run_mission(small(seed=4)).to_dict()
    b = run_mission(small(seed=4)).to_dict()
    assert a["flown_sequence"] == b["flown_sequence"]
    assert a["remaining_time_s"] == pytest.approx(b["remaining_time_s"])


def test_run_writes_record_and_plots(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(SMALL.format(seed=1, budget=4000, route="greedy", path="straight"))
    code = main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "M_SEQ-1" in out and "T_eps" in out
    for f in ("record.json", "mission.png", "time_management.png"):
        assert (tmp_path / "o" / f).stat().st_size > 1000
    rec = json.loads((tmp_path / "o" / "record.json").read_text())
    assert rec["arrived"] is True


def test_unknown_planner_in_run_is_bad_input(tmp_path, capsys):
    code = main(["run", "--route", "telepathy", "--out", str(tmp_path)])
    assert code == 2 and "telepathy" in capsys.readouterr().err


def test_frequent_world_updates_never_make_the_vehicle_fly_a_leg_twice():
    # updates every 40 s: some fall within 50 m of a waypoint, where the vehicle finishes its path
    s = small(seed=5, budget=6000, extra="")
    s.config["planners"]["replan_every_s"] = 40.0
    rec = run_mission(s).to_dict()
    pos = np.asarray(rec["network"]["waypoints"])
    assert rec["legs"]
    for leg in rec["legs"]:
        a, b = leg["edge"]
        straight = float(np.linalg.norm(pos[a - 1] - pos[b - 1]))
        track = np.asarray(leg["path"])
        assert np.allclose(track[0], pos[a - 1]) and np.allclose(track[-1], pos[b - 1], atol=1e-6)
        assert leg["distance_m"] <= 1.2 * straight + 50.0  # open water: no detours, certainly no re-flying
        assert leg["path_replans"] >= 1 or leg["t_path_s"] < 40.0


COASTAL = """
base = "none"
seed = {seed}
[area]
origin_lat = -35.15
origin_lon = 137.70
[coast]
source = "gulf-st-vincent"
resolution_m = 25
[current]
kind = "lamb"
n_vortices = [3, 5]
radius_range = [400, 1200]
max_speed = 1.2
evolve = true
depth_variation = 0.2
[random_obstacles]
count = 12
moving_fraction = 0.3
[network]
waypoints = 10
tasks = 6
[mission]
time_budget_s = 5000
[planners]
route = "aco:iterations=30"
path = "firefly:fireflies=40,iterations=40"
route_budget_s = 1.0
path_budget_s = 1.0
"""


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_truth_never_sees_land_or_obstacle_hits_and_time_never_runs_negative(seed):
    rec = run_mission(load_scenario(text=COASTAL.format(seed=seed))).to_dict()
    assert rec["collisions"] == 0
    for leg in rec["legs"]:
        assert leg["violations"]["land_hits"] == 0 and leg["violations"]["obstacle_hits"] == 0
        assert leg["remaining_s"] >= -1e-6
    assert rec["arrived"] and rec["remaining_time_s"] >= 0


@pytest.mark.slow
@pytest.mark.parametrize("route,path", [("milp", "casadi"), ("aco", "ompl:planner=RRTstar,iterations=500"),
                                        ("greedy", "firefly>casadi"), ("aco:variant=paper", "reference")])
def test_planner_combinations_run_the_same_mission(tmp_path, capsys, route, path):
    p = tmp_path / "s.toml"
    text = SMALL.format(seed=2, budget=5000, route="greedy", path="straight").replace(
        "path_budget_s = 0.5", "path_budget_s = 3.0")  # budgets that let every planner finish its search
    p.write_text(text + "[[obstacles]]\nx = 2000\ny = 2000\nz = 25\nradius = 120\nsigma = 10\n")
    code = main(["run", str(p), "--route", route, "--path", path, "--out", str(tmp_path / "o"), "--json",
                 "--no-plots"])
    rec = json.loads(capsys.readouterr().out)
    assert rec["planners"] == {"route": route, "path": path}
    assert rec["route_plans"][0]["planner"].startswith(route.split(":")[0])
    assert rec["arrived"] and rec["collisions"] == 0 and code == 0
    assert rec["network"]["waypoints"] == json.loads((tmp_path / "o" / "record.json").read_text())[
        "network"]["waypoints"]


def test_lopp_rescues_a_leg_whose_planner_finds_no_valid_path():
    """The straight line of vortex_problem runs through an obstacle: with the straight planner LOP-P would
    have to follow an invalid path; the rescue planner (the lattice reference) finds a clear one, at the
    first plan and at a re-plan where the old path is invalid too. Without a rescue the leg stays invalid."""
    from comparisons.cases import vortex_problem
    from mission.lopp import LOPP

    prob = vortex_problem(1)
    bare = LOPP("straight", rescue="")
    first = bare.plan(prob, seed=0)
    assert not first.valid and first.violation > 0
    lopp = LOPP("straight")
    rescued = lopp.plan(prob, seed=0)
    assert rescued.valid and rescued.violation == 0.0 and "rescued" in rescued.info
    assert rescued.cpu_s >= first.cpu_s
    again = lopp.replan(prob, first, seed=0)
    assert again.kept_new and again.path.valid and again.planned.valid
    # a valid old path is kept as it is: no rescue when nothing is unsafe
    kept = lopp.replan(prob, rescued, seed=0)
    assert kept.path.valid and not kept.kept_new


def test_a_rescue_that_finds_nothing_better_still_counts_its_cpu():
    """The goal inside a ring of obstacles: the rescue's lattice finds no way in and its straight line is
    no better than the planner's. The planner's path is returned, with the rescue's CPU time in it (it was
    dropped: stress-78008's four rescues, 78 s of CPU, were missing from the record's 16 s of path CPU)."""
    from comparisons.cases import vortex_problem
    from mission.lopp import LOPP
    from tests.test_path_reference import _ring

    base = vortex_problem(1)
    prob = replace(base, obstacles=_ring(base.goal))
    lopp, spent = LOPP("straight"), []
    plan = lopp.rescue_planner.plan

    def rescue(*args, **kw):
        spent.append(plan(*args, **kw))
        return spent[-1]

    lopp.rescue_planner.plan = rescue
    res = lopp.plan(prob, seed=0)
    assert not res.valid and "rescued" not in (res.info or {}) and len(spent) == 1
    alone = LOPP("straight", rescue="").plan(prob, seed=0)
    assert res.cpu_s >= spent[0].cpu_s > 0.0 and res.cpu_s > alone.cpu_s
