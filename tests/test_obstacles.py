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
