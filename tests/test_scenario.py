"""Scenario files: the default, building the world, and every malformed case."""
import numpy as np
import pytest

from mission.problems import leg_problem
from models.ocean import LambVortexField, ShearCurrent, UniformCurrent
from models.scenario import ScenarioError, default_scenario, load_scenario


def test_default_scenario_builds_the_papers_setting():
    s = default_scenario()
    assert s.config["network"]["waypoints"] == 50
    assert s.config["mission"]["time_budget_s"] == 10800
    t = s.terrain()
    assert t.has_land and 0.05 < t.land_fraction < 0.4
    f = s.current()
    assert isinstance(f, LambVortexField) and 3 <= len(f.radii) <= 6 and f.evolve
    assert f.max_speed(s.x_range, s.y_range) < s.vehicle().speed
    net = s.network()
    assert net.n == 50 and not t.is_land(net.positions[:, :2]).any()
    obs = s.obstacles()
    assert len(obs) == 25 and obs.any_moving and not obs.moving.all()
    p = leg_problem(s)
    p.validate()


def test_scenario_building_is_seeded():
    a, b = default_scenario(), default_scenario()
    assert np.array_equal(a.network().positions, b.network().positions)
    c = a.with_seed(8)
    assert not np.array_equal(a.network().positions, c.network().positions)


def test_fields_from_keys():
    s = load_scenario(text='[current]\nkind = "uniform"\nu = 0.8\nv = -0.5\n')
    assert s.current() == UniformCurrent(0.8, -0.5, 0.0)
    s = load_scenario(text='[current]\nkind = "shear"\na = 5e-4\n')
    assert s.current() == ShearCurrent(5e-4)
    s = load_scenario(text='base = "none"\n[current]\nkind = "lamb"\n'
                           'vortices = [{x = 2000, y = 1500, strength = 15000, radius = 300}]\n')
    f = s.current()
    assert f.steady and np.allclose(f.centres, [[2000, 1500]])
    s = load_scenario(text='base = "none"\n[forecast]\nkind = "uniform"\nu = 0.1\n')
    assert s.forecast() == UniformCurrent(0.1, 0.0, 0.0) and s.current() == UniformCurrent(0, 0, 0)
    assert load_scenario(text="").forecast() is None


def test_a_file_changes_the_default_scenario_unless_its_base_is_none():
    default = default_scenario().config
    three = load_scenario(text="seed = 3\n[mission]\ntime_budget_s = 5000\n[current]\nmax_speed = 0.8\n").config
    tables = [t for t, v in default.items() if isinstance(v, dict)]
    changed = {(t, k) for t in tables for k in default[t] if default[t][k] != three[t][k]}
    assert changed == {("mission", "time_budget_s"), ("current", "max_speed")} and three["seed"] == 3
    assert three["coast"]["source"] == "gulf-st-vincent" and three["current"]["kind"] == "lamb"
    assert three["random_obstacles"]["count"] == 25
    # a table of another model replaces the default's whole; so do explicit waypoints and [[obstacles]]
    other = load_scenario(text='[current]\nkind = "uniform"\nu = 0.3\n[network]\npositions = [[6000, 1000, 10], '
                               '[6500, 1500, 10]]\n[[obstacles]]\nx = 6200\ny = 1200\nradius = 20\n').config
    assert other["current"] == {"kind": "uniform", "u": 0.3, "v": 0.0, "w": 0.0}
    assert other["network"]["waypoints"] == 2 and other["mission"]["end"] == 2 and len(other["obstacles"]) == 1
    assert other["coast"]["source"] == "gulf-st-vincent"
    # base = "none": an empty open-water world
    empty = load_scenario(text='base = "none"\n[mission]\ntime_budget_s = 5000\n')
    assert empty.config["current"]["kind"] == "none" and not empty.terrain().has_land
    assert empty.config["random_obstacles"]["count"] == 0 and len(empty.obstacles()) == 0
    # an inherited key that no longer fits says where it came from
    with pytest.raises(ScenarioError, match="the default scenario's 30 tasks"):
        load_scenario(text="[network]\nwaypoints = 5\n")
    with pytest.raises(ScenarioError, match="base: must be one of default, none"):
        load_scenario(text='base = "gulf"\n')


def land_point():
    t = default_scenario().terrain()
    iy, ix = np.argwhere(t.forbidden_grid)[len(np.argwhere(t.forbidden_grid)) // 2]
    return float(t.x_grid[ix]), float(t.y_grid[iy])


BAD = [
    ('[currnt]\nkind = "uniform"\n', "currnt"),
    ('[current]\nkind = "uniform"\nspeed = 1\n', "current.speed"),
    ('[current]\nkind = "whirlpool"\n', "current.kind"),
    ('[vehicle]\nspeed = "fast"\n', "vehicle.speed"),
    ('[vehicle]\nspeed = -1\n', "vehicle.speed"),
    ('[vehicle]\nspeed = nan\n', "vehicle.speed"),
    ('[mission]\nstart = 0\n', "mission.start"),
    ('[mission]\nend = 99\n', "mission.end"),
    ('[mission]\nrecovery = [3, 51]\n', "mission.recovery"),
    ('[mission]\nrecovery = ["A"]\n', "mission.recovery"),
    ('[mission]\nrecovery = 3\n', "mission.recovery"),
    ('[mission]\nguard = "hope"\n', "mission.guard"),
    ('[mission]\nrisk = 0\n', "mission.risk"),
    ('[uncertainty]\nmembers = 1\n', "uncertainty.members"),
    ('[uncertainty]\nk = 1\n', "uncertainty.k"),
    ('[mission]\ntime_budget_s = "long"\n', "mission.time_budget_s"),
    ('[network]\nwaypoints = 5\ntasks = 11\n', "network.tasks"),
    ('[area]\nx = [10, 0]\n', "area.x"),
    ('[coast]\nsource = "atlantis"\n', "coast.source"),
    ('[[obstacles]]\nx = 1\ny = 2\n', "obstacles[0].radius"),
    ('[current]\nkind = "lamb"\nvortices = [{x = 1, y = 2, strength = 3}]\n', "current.vortices[0].radius"),
    ('[leg]\nstart = [0, 0]\n', "leg.start"),
    ('seed = -3\n', "seed"),
    ('this is = not toml [\n', "not valid TOML"),
]


@pytest.mark.parametrize("text,key", BAD)
def test_malformed_scenarios_name_the_key(text, key):
    with pytest.raises(ScenarioError) as e:
        load_scenario(text=text)
    assert key in str(e.value)


def test_leg_on_land_or_outside_is_an_error():
    x, y = land_point()
    a = default_scenario().config["area"]
    s = load_scenario(text=f'[coast]\nsource = "gulf-st-vincent"\n[area]\norigin_lat = {a["origin_lat"]}\n'
                           f'origin_lon = {a["origin_lon"]}\n[leg]\nstart = [{x}, {y}, 10]\n')
    with pytest.raises(ScenarioError, match="leg.start.*on land"):
        leg_problem(s)
    s = load_scenario(text='[leg]\ngoal = [20000, 0, 10]\n')
    with pytest.raises(ScenarioError, match="leg.goal.*outside"):
        leg_problem(s)


def test_missing_file():
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario("/nonexistent/scenario.toml")


def test_bathymetry_limits_the_depth_of_a_leg():
    from models.spline import straight_control_points
    from planners.path.evaluation import evaluate_paths

    s = load_scenario(text='base = "none"\n'
                           '[bathymetry]\nsource = "synthetic"\nkind = "slope"\nshallow_m = 20\ndeep_m = 200\n'
                           'clearance_m = 5\n[leg]\nstart = [0, 5000, 30]\ngoal = [3000, 5000, 30]\n')
    p = leg_problem(s)
    assert p.bathymetry is not None
    shallow = evaluate_paths(p, straight_control_points(p.start, p.goal, 100)[None])
    assert shallow.violations["depth"][0] > 0  # 30 m is below the floor near x = 0 (20 m deep)
    deep_ok = straight_control_points([5000, 5000, 30], [8000, 5000, 30], 100)
    assert evaluate_paths(p, deep_ok[None]).violations["depth"][0] == 0


def test_survey_waypoints_file(tmp_path):
    csv = tmp_path / "wp.csv"
    csv.write_text("name,lat,lon,depth\nA,-35.10,137.72,10\nB,-35.09,137.73,20\nC,-35.08,137.74,15\n")
    s = load_scenario(text=f'base = "none"\n[network]\nwaypoints_file = "{csv}"\n[mission]\nstart = "A"\nend = "C"\n'
                           '[area]\norigin_lat = -35.15\norigin_lon = 137.70\n')
    net = s.network()
    assert net.n == 3 and net.start == 0 and net.end == 2
    again = load_scenario(text=f'[network]\nwaypoints_file = "{csv}"\n[mission]\nrecovery = ["B", 1]\n'
                               '[area]\norigin_lat = -35.15\norigin_lon = 137.70\n')
    assert again.recovery_nodes() == (1, 0)
    assert load_scenario(text="[mission]\nrecovery = [7, 3, 7]\n").recovery_nodes() == (6, 2)
    assert 1500 < net.positions[0, 0] < 2000 and 5000 < net.positions[0, 1] < 6000


def test_netcdf_current_needs_a_path_and_a_valid_start_time():
    with pytest.raises(ScenarioError, match="current.path"):
        load_scenario(text='[current]\nkind = "netcdf"\n')
    with pytest.raises(ScenarioError, match="current.start_time"):
        load_scenario(text='[current]\nkind = "netcdf"\npath = "x.nc"\nstart_time = "yesterday"\n')


def test_explicit_local_waypoints_and_tasks():
    s = load_scenario(text="base = \"none\"\n"
                           "[network]\npositions = [[100, 100, 10], [2000, 500, 20], [3000, 3000, 5]]\n"
                           "task_edges = [[1, 3, 7]]\n")
    net = s.network()
    assert net.n == 3 and net.end == 2 and net.weights[0, 2] == 7 and net.task[2, 0] and net.weights[0, 1] == 1
    with pytest.raises(ScenarioError, match=r"network.task_edges\[0\]"):
        load_scenario(text="[network]\npositions = [[0, 0, 10], [10, 0, 10]]\ntask_edges = [[1, 5, 2]]\n")
    with pytest.raises(ScenarioError, match=r"network.positions\[1\]"):
        load_scenario(text="[network]\npositions = [[0, 0, 10], [10, 0]]\n")
