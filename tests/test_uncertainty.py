"""The belief's error model (models.uncertainty): exact affine members, the Lamb
law continued along another walk, the cap, the measurement the world draws,
and the K plausible truths."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from models.ocean import (
    LAMB_PEAK_FACTOR,
    FrozenField,
    GriddedCurrent,
    LambVortexField,
    ShearCurrent,
    SumField,
    UniformCurrent,
)
from models.uncertainty import Uncertainty, affine, continued
from models.vehicle import travel_time


def _lamb(evolve=True, layered=True, cap=math.inf, seed=3):
    return LambVortexField(np.array([[2000.0, 3000.0], [6000.0, 5000.0]]), np.array([9000.0, -12000.0]),
                           np.array([600.0, 900.0]), gamma=0.05, depth_range=(0.0, 100.0),
                           depth_variation=0.2 if layered else 0.0, evolve=evolve, update_rate=3.0,
                           peak_speed_cap=cap, seed=seed)


def _points(n=200, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, 8000, n), rng.uniform(0, 8000, n), rng.uniform(0, 100, n)])


def _gridded():
    t, z, y, x = np.array([0.0, 5000.0]), np.array([0.0, 100.0]), np.linspace(0, 8000, 5), np.linspace(0, 8000, 6)
    rng = np.random.default_rng(1)
    shape = (2, 2, 5, 6)
    return GriddedCurrent(t, z, y, x, rng.normal(0, 0.3, shape), rng.normal(0, 0.3, shape))


@pytest.mark.parametrize("field", [UniformCurrent(0.3, -0.2, 0.01), ShearCurrent(2e-4), _lamb(), _gridded(),
                                   SumField((UniformCurrent(0.1, 0.0), _lamb(layered=False))),
                                   FrozenField(_lamb(), 1200.0, 1.1, (0.02, -0.01, 0.0))],
                         ids=["uniform", "shear", "lamb", "gridded", "sum", "frozen"])
def test_affine_is_gain_times_the_field_plus_bias_everywhere_and_always(field):
    P = _points()
    for t in (0.0, 1000.0, 7300.0):
        got = affine(field, 1.3, (0.05, -0.04, 0.0)).velocity(P, t)
        want = 1.3 * field.velocity(P, t) + np.array([0.05, -0.04, 0.0])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_affine_fields_are_timed_by_the_compiled_law_as_by_numpy():
    poly = np.array([[500.0, 500.0, 10.0], [4000.0, 2500.0, 30.0], [7500.0, 7000.0, 20.0]])
    f = affine(_lamb(), 0.8, (0.03, 0.0, 0.0))
    a = travel_time(poly, f, 2.5, t0=600.0).time_s
    b = travel_time(poly, f, 2.5, t0=600.0, backend="numpy").time_s
    assert a == pytest.approx(b, rel=1e-9)


def test_continued_lamb_field_is_the_field_until_the_branch_and_walks_its_own_way_after():
    f = _lamb()
    P = _points(50)
    g = f.continued(2400.0, walk_seed=99)  # branches at step 2 (period 1200 s)
    for t in (0.0, 1000.0, 2400.0):
        np.testing.assert_allclose(g.velocity(P, t), f.velocity(P, t), rtol=1e-12)
    assert not np.allclose(g.velocity(P, 3600.0), f.velocity(P, 3600.0))
    assert f.continued(2400.0, 99).velocity(P, 6000.0) == pytest.approx(g.velocity(P, 6000.0))  # deterministic
    steady = _lamb(evolve=False)
    assert steady.continued(100.0, 5) is steady


def test_continued_walks_follow_the_law_step_sizes():
    """Over 400 branches the centres' spread after 4 steps is centre_step_m * sqrt(4) per axis."""
    f = _lamb(layered=False)
    k0 = 2
    ends = np.array([f.continued(k0 * 1200.0, w)._snapshot(k0 + 4)[0] for w in range(400)])  # (400, n, 2)
    spread = ends.std(axis=0)
    assert spread == pytest.approx(np.full_like(spread, f.centre_step_m * 2.0), rel=0.15)
    assert ends.mean(axis=0) == pytest.approx(f._snapshot(k0)[0], abs=4 * f.centre_step_m * 2.0 / math.sqrt(400))


def test_scaled_within_cap_never_exceeds_the_law_cap():
    f = _lamb(layered=False, cap=1.0)
    g = f.scaled(1.6, within_cap=True)
    for k in range(8):
        _, s, r = g._snapshot(k)
        assert np.all(LAMB_PEAK_FACTOR * np.abs(s) / (2 * math.pi * r) <= 1.0 + 1e-9)
    exact = f.scaled(1.6)
    P = _points(30)
    np.testing.assert_allclose(exact.velocity(P, 5000.0), 1.6 * f.velocity(P, 5000.0), rtol=1e-9)


def test_measure_draws_what_the_world_drew_before_it():
    """The world's measurement error, as mission.world drew it inline: the same numbers from the same rng."""
    truth = _lamb()
    noise = 0.1
    u = Uncertainty.for_measurement(noise)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    b = u.measure(truth, 1200.0, rng_a)
    scale = 1.0 + rng_b.normal(0.0, noise)
    bias = tuple(rng_b.normal(0.0, 0.2 * noise, 2)) + (0.0,)
    assert (b.t_freeze, b.scale, b.bias) == (1200.0, scale, bias)
    exact = Uncertainty.for_measurement(0.0).measure(truth, 3.0, rng_a)
    assert (exact.scale, exact.bias) == (1.0, (0.0, 0.0, 0.0))


def test_members_are_the_measured_map_undone_by_each_members_error():
    """At the measurement time (a walk step) each member is m_k (B - b_k): B the map, m_k the member's
    gain multiplier, b_k its bias draw; the gain quantiles are stratified, one per 1/K slice."""
    truth = _lamb(layered=False)  # no vortex near the cap (inf)
    B = FrozenField(truth, 2400.0, 0.93, (0.01, -0.02, 0.0))
    u = Uncertainty.for_measurement(0.1, members=16, seed=4)
    ens = u.members_of(B, 2400.0, stream=3)
    z, biases, _ = u._draws(3, u.bias_sigma_m_s)
    P = _points(40)
    for k, f in enumerate(ens.fields):
        m = 1.0 / (1.0 - 0.1 * z[k])
        want = m * (B.velocity(P, 0.0) - np.r_[biases[k], 0.0])
        np.testing.assert_allclose(f.velocity(P, 2400.0), want, rtol=1e-9, atol=1e-12)
    slices = np.sort(np.floor(stats.norm.cdf(ens.gain_z) * 16))
    assert slices.tolist() == list(range(16))
    again = u.members_of(B, 2400.0, stream=3)
    assert np.array_equal(again.gain_z, ens.gain_z)
    assert not np.array_equal(u.members_of(B, 2400.0, stream=4).gain_z, ens.gain_z)


def test_a_measured_truth_without_a_law_of_evolution_is_not_known_after_its_measurement():
    """A gridded truth that changes at 1000 s, measured at 0 s: the members are the map as measured at 0 s
    at every later time (the vehicle knows the Lamb law, not a file's future), whatever the draw."""
    t = np.array([0.0, 999.0, 1000.0, 1e6])
    U = np.zeros((4, 1, 2, 2))
    U[2:] = 1.0
    truth = GriddedCurrent(t, np.array([0.0]), np.array([-1e5, 1e5]), np.array([-1e5, 1e5]), U, np.zeros_like(U))
    B = FrozenField(truth, 0.0)
    ens = Uncertainty.for_measurement(0.1, members=8, seed=2).members_of(B, 0.0)
    P = _points(10)
    for f in ens.fields:
        np.testing.assert_allclose(f.velocity(P, 5000.0), f.velocity(P, 0.0), atol=1e-12)
        assert np.abs(f.velocity(P, 5000.0)[:, 0]).max() < 0.2  # about 0 m/s, the measured map


def test_forecast_members_are_gain_times_the_forecast_plus_bias():
    F = UniformCurrent(0.4, 0.1)
    u = Uncertainty(members=8, forecast_gain_sigma=0.2, forecast_bias_sigma_m_s=0.05, mode="forecast", seed=1)
    ens = u.members_of(F, 0.0)
    z, biases, _ = u._draws(0, 0.05)
    for k, f in enumerate(ens.fields):
        g = 1.0 + 0.2 * z[k]
        assert f.velocity(np.zeros((1, 3)))[0] == pytest.approx([0.4 * g + biases[k, 0], 0.1 * g + biases[k, 1], 0])
    assert ens.at_gain(1.0).velocity(np.zeros((1, 3)))[0] == pytest.approx([0.48, 0.12, 0.0])


def test_a_file_ensemble_is_the_same_object_with_its_members():
    fields = [UniformCurrent(0.1 * k, 0.0) for k in range(5)]
    u = Uncertainty.for_ensemble(fields)
    assert u.members == 5
    ens = u.members_of(UniformCurrent(0.2, 0.0), 0.0)
    assert list(ens.fields) == fields and ens.gain_z is None and ens.gain_sigma == 0.0
    assert u.describe()["mode"] == "ensemble"


@pytest.mark.parametrize("kw, word", [({"mode": "guess"}, "mode"), ({"members": 1}, "2 members"),
                                      ({"gain_sigma": -0.1}, "gain_sigma"), ({"mode": "ensemble"}, "member fields")])
def test_bad_parameters_are_refused_by_name(kw, word):
    with pytest.raises(ValueError, match=word):
        Uncertainty(**kw)


def test_continued_recurses_into_sums_and_leaves_lawless_fields_alone():
    s = SumField((UniformCurrent(0.1, 0.0), _lamb()))
    c = continued(s, 1200.0, 7)
    assert c.fields[0] is s.fields[0] and c.fields[1].walk_seed is not None
    g = _gridded()
    assert continued(g, 0.0, 1) is g


def test_the_current_error_along_a_track_is_the_gain_on_the_strongest_current_and_the_bias():
    # LOP-P's corner margin is k_sigma of this: measurement and forecast by their own sigmas on the strongest
    # believed current in the box; a file ensemble by its members' spread about the belief, per axis
    box = ((0.0, 1000.0), (0.0, 1000.0), (0.0, 50.0))
    c = UniformCurrent(0.3, 0.4)  # 0.5 m/s
    measured = Uncertainty.for_measurement(0.1)
    assert measured.current_error_m_s(FrozenField(c, 0.0), *box) == pytest.approx(math.hypot(0.05, 0.02))
    forecast = Uncertainty(forecast_gain_sigma=0.2, forecast_bias_sigma_m_s=0.1, mode="forecast")
    assert forecast.current_error_m_s(c, *box, (0.0, 3600.0)) == pytest.approx(math.hypot(0.1, 0.1))
    ensemble = Uncertainty.for_ensemble([UniformCurrent(0.4, 0.4), UniformCurrent(0.2, 0.4)])
    assert ensemble.current_error_m_s(c, *box) == pytest.approx(0.1 / math.sqrt(2.0))
    assert Uncertainty.for_measurement(0.0).current_error_m_s(c, *box) == 0.0
