"""The operation network of eq. 1."""
import numpy as np
import pytest
from shapely.geometry import box

from models.network import OperationNetwork
from models.terrain import Terrain


def test_random_network_tasks_weights_and_land():
    terrain = Terrain.from_polygons([box(3000, 3000, 7000, 7000)], (0, 10000), (0, 10000), resolution_m=50)
    net = OperationNetwork.random(np.random.default_rng(2), n_waypoints=50, n_tasks=30, terrain=terrain,
                                  clearance_m=100.0)
    assert net.n == 50 and net.end == 49
    assert not terrain.is_land(net.positions[:, :2]).any()
    assert (terrain.signed_distance(net.positions[:, :2]) > 100.0).all()
    assert ((0 <= net.positions[:, 2]) & (net.positions[:, 2] <= 100)).all()
    assert np.array_equal(net.weights, net.weights.T)
    assert np.triu(net.task).sum() == 30
    w = net.weights[net.task]
    assert ((w >= 2) & (w <= 10)).all() and (w == np.round(w)).all()
    off = ~np.eye(50, dtype=bool)
    assert (net.weights[off & ~net.task] == 1).all()
    g = net.to_networkx()
    assert g.number_of_edges() == 50 * 49 // 2
    assert g.edges[0, 1]["distance_m"] == pytest.approx(np.linalg.norm(net.positions[0] - net.positions[1]))
    assert np.allclose(net.straight_times(2.5), net.distances / 2.5)


def test_network_is_seeded():
    a = OperationNetwork.random(np.random.default_rng(5), n_waypoints=20, n_tasks=10)
    b = OperationNetwork.random(np.random.default_rng(5), n_waypoints=20, n_tasks=10)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.weights, b.weights)


def test_too_many_tasks_is_an_error():
    with pytest.raises(ValueError, match="tasks"):
        OperationNetwork.random(np.random.default_rng(0), n_waypoints=5, n_tasks=11)


def test_waypoints_keep_out_of_known_obstacles():
    net = OperationNetwork.random(np.random.default_rng(1), n_waypoints=60, n_tasks=5, x_range=(0, 2000),
                                  y_range=(0, 2000), depth_range=(0, 50), keep_out=[((1000, 1000, 25), 400.0)])
    assert (np.linalg.norm(net.positions - [1000, 1000, 25], axis=1) > 400.0).all()
