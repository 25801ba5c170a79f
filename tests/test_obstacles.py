"""Static uncertain and moving obstacles (eq. 4-5)."""
import numpy as np
import pytest

from models.obstacles import Obstacles
from models.ocean import UniformCurrent


def test_static_clearance_includes_uncertainty():
    obs = Obstacles([[100.0, 0, 10]], [50.0], [5.0], [False])
    c = obs.clearance(np.array([[0.0, 0, 10], [100, 0, 10]]), np.zeros(2), k_sigma=3.0)
    assert c[:, 0] == pytest.approx([100 - 65.0, -65.0])


def test_moving_obstacle_drifts_with_the_current_and_grows_uncertain():
    cur = UniformCurrent(0.5, -0.2)
    obs = Obstacles([[0.0, 0, 10]], [40.0], [2.0], [True], drift=cur, uncertainty_rate=0.05)
    st = obs.at(600.0)
    assert st.centres[0] == pytest.approx([300.0, -120.0, 10.0])
    assert st.sigma[0] == pytest.approx(2.0 + 0.05 * np.hypot(0.5, 0.2) * 600.0)
    many = obs.at(np.array([0.0, 300.0, 600.0]))
    assert many.centres.shape == (3, 1, 3)
    assert many.centres[1, 0] == pytest.approx([150.0, -60.0, 10.0])


def test_truth_is_a_seeded_draw_around_the_belief():
    belief = Obstacles([[0.0, 0, 10], [500, 0, 10]], [50.0, 80.0], [5.0, 8.0], [False, True],
                       drift=UniformCurrent(0.3, 0.0))
    t1, t2 = belief.realise(seed=1), belief.realise(seed=1)
    assert np.array_equal(t1.radius, t2.radius)
    assert not np.allclose(t1.radius, belief.radius)
    assert (t1.sigma == 0).all()
    assert np.allclose(t1.at(100.0).centres, t2.at(100.0).centres)
    assert not np.allclose(belief.realise(seed=2).radius, t1.radius)


def test_observation_resets_the_belief():
    belief = Obstacles([[0.0, 0, 10]], [50.0], [5.0], [True], drift=UniformCurrent(0.3, 0.0))
    obs = belief.observed(1000.0, [[310.0, 5.0, 10.0]], 3.0)
    st = obs.at(1100.0)
    assert st.centres[0, :2] == pytest.approx([340.0, 5.0])
    assert st.sigma[0] > 3.0


def test_random_along_keeps_ends_clear():
    rng = np.random.default_rng(0)
    a, b = np.array([0.0, 0, 10]), np.array([3000.0, 0, 10])
    obs = Obstacles.random_along(a, b, 6, rng)
    assert len(obs) == 6
    for c, r in zip(obs.centres, obs.radius):
        assert min(np.linalg.norm(c - a), np.linalg.norm(c - b)) > r + 150.0


def test_a_drifting_obstacle_reflects_off_the_coast():
    from shapely.geometry import box

    from models.obstacles import step_in_water
    from models.terrain import Terrain

    # land east of x = 1000: a step east from x = 930 m (radius 50) would end 30 m from the coast
    land = Terrain.from_polygons([box(1000, -5000, 6000, 5000)], (0.0, 2000.0), (-1000.0, 1000.0), resolution_m=10)
    new, clear = step_in_water(land, np.array([[930.0, 0.0]]), np.array([[970.0, 30.0]]), np.array([70.0]),
                               np.array([50.0]))
    assert new[0] == pytest.approx([890.0, 30.0], abs=1e-6)  # reflected: the eastward part reversed
    assert clear[0] == pytest.approx(110.0, abs=1e-6)
    # into a corner (land 60 m east and 60 m north): the normal is the diagonal, the step bounces back
    corner = Terrain.from_polygons([box(1000, -5000, 6000, 5000), box(-5000, 100, 6000, 5000)], (0.0, 2000.0),
                                   (-1000.0, 1000.0), resolution_m=10)
    new, clear = step_in_water(corner, np.array([[940.0, 40.0]]), np.array([[980.0, 80.0]]), np.array([60.0]),
                               np.array([50.0]))
    assert new[0] == pytest.approx([900.0, 0.0], abs=1e-6) and clear[0] == pytest.approx(100.0, abs=1e-6)
    # a step that keeps the margin is taken as it is
    new, _ = step_in_water(land, np.array([[800.0, 0.0]]), np.array([[840.0, 30.0]]), np.array([200.0]),
                           np.array([50.0]))
    assert new[0] == pytest.approx([840.0, 30.0])


@pytest.mark.parametrize("seed", range(8))
def test_moving_obstacles_never_drift_onto_land_truth_or_belief(seed):
    """Drawn worlds of the default scenario with every obstacle drifting (the Gulf's coast, evolving
    vortices up to 1.2 m/s): at every tabulated time of three hours, no moving obstacle's centre is on
    land, in the truth, in the prior belief or in a belief after a sonar sweep; without the coast rule
    some would be (the test can fail)."""
    import dataclasses

    from mission.world import World
    from models.scenario import load_scenario

    scen = load_scenario(text=f"seed = {seed}\n[random_obstacles]\nmoving_fraction = 1.0\n")
    world = World(scen, seed)
    start = scen.network().positions[scen.network().start]
    seen, _ = world.observe_obstacles(600.0, start, None, world.current_belief(600.0))
    crossing = 0
    for obs in (world.truth_obstacles, world._belief_obstacles, seen):
        assert obs.land is world.terrain and obs.moving.all()
        times, centres, _ = obs._trajectory(obs.t_ref + 10800.0)
        assert times[-1] >= obs.t_ref + 10800.0
        assert not world.terrain.is_land(centres[..., :2]).any()
        free = dataclasses.replace(obs, land=None, _track={})  # the same drift without the coast rule
        crossing += int(world.terrain.is_land(free._trajectory(obs.t_ref + 10800.0)[1][..., :2]).any())
    if seed in (0, 1):  # two of the drawn worlds checked to be ones where the rule matters
        assert crossing >= 1
