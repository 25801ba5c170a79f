"""Energy, speed and timing (issue 28): the energy model, the speed as a decision of the path planners, held to
closed forms.

- still water: the energy-optimal constant speed minimises E/d = hotel/v + k v^2, v* = (hotel / (2k))^(1/3);
- a uniform head or following current c along the leg: the optimum solves d/dv[(hotel + k v^3) / (v + c)] = 0,
  i.e. 2k v^3 + 3k c v^2 - hotel = 0;
each planner's leg optimum within 0.5 % of the speed and of the energy.
"""
import math

import numpy as np
import pytest

from models.energy import (
    ENERGY,
    EnergyModel,
    Objective,
    best_constant_speed,
    drag_k,
    still_water_best_speed,
)
from models.ocean import LambVortexField, UniformCurrent
from models.vehicle import VehicleLimits
from planners.base import PathProblem, Termination
from planners.path.evaluation import best_speeds, evaluate_paths, path_result
from planners.path.speed_profile import knot_profile, piece_optimum, speed_rate
from planners.registry import make

MODEL = EnergyModel(hotel_w=40.0, propulsion_k=drag_k(0.2, 0.05, 0.4))
VEHICLE = VehicleLimits(speed=2.5, speed_range=(0.5, 3.0), energy=MODEL)
LEG_M = 2000.0


def leg(c: float, objective=ENERGY, vehicle=VEHICLE):
    return PathProblem(start=[0.0, 0.0, 10.0], goal=[LEG_M, 0.0, 10.0], current=UniformCurrent(c, 0.0),
                       vehicle=vehicle, objective=objective, n_samples=100)


def closed_form_speed(c: float) -> float:
    """The root of 2k v^3 + 3k c v^2 - hotel = 0 above max(0, -c) (c > 0: following)."""
    k, h = MODEL.propulsion_k, MODEL.hotel_w
    roots = np.roots([2 * k, 3 * k * c, 0.0, -h])
    real = [r.real for r in roots if abs(r.imag) < 1e-9 and r.real > max(0.0, -c)]
    return min(real)


def test_the_energy_model_law_table_and_casadi_agree():
    assert MODEL.propulsion_k == pytest.approx(0.5 * 1025 * 0.2 * 0.05 / 0.4)
    v = np.linspace(0.5, 3.0, 11)
    np.testing.assert_allclose(MODEL.power_w(v), 40.0 + MODEL.propulsion_k * v ** 3)
    table = EnergyModel(hotel_w=10.0, table=((0.5, 2.0), (1.0, 10.0), (2.0, 60.0), (3.0, 250.0)))
    p = table.propulsion_w(np.linspace(0.5, 3.0, 200))
    assert (np.diff(p) >= 0).all() and p[0] == pytest.approx(2.0) and p[-1] == pytest.approx(250.0)
    import casadi as ca

    x = ca.SX.sym("v")
    for model in (MODEL, table):
        f = ca.Function("p", [x], [model.casadi_power(x)])
        for s in (0.6, 1.0, 1.7, 2.9):
            assert float(f(s)) == pytest.approx(float(model.power_w(s)), rel=1e-12)
    with pytest.raises(ValueError):
        EnergyModel(table=((1.0, 10.0), (2.0, 5.0)))


def test_closed_forms_of_the_best_constant_speed():
    assert still_water_best_speed(40.0, MODEL.propulsion_k) == pytest.approx(closed_form_speed(0.0), rel=1e-9)
    for c in (-0.6, 0.0, 0.6):
        v = best_constant_speed(MODEL, ENERGY, VEHICLE.cruise_power_w, (0.5, 3.0), along_m_s=c)
        assert v == pytest.approx(closed_form_speed(c), rel=1e-7)


@pytest.mark.parametrize("planner", ["firefly", "reference:check=false,refine=false,h_m=50",
                                     "casadi:n_nlp=40"])
@pytest.mark.parametrize("c", [0.0, -0.6, 0.6])
def test_the_leg_optimum_is_the_closed_form(planner, c):
    """Still water, a head current and a following current: the planner's speeds and energy within 0.5 % of
    the closed form (E = P(v*) d / (v* + c))."""
    v_star = closed_form_speed(c)
    e_star = float(MODEL.power_w(v_star)) * LEG_M / (v_star + c) / 3600.0
    res = make("path", planner).plan(leg(c), Termination(120.0), seed=1)
    assert res.valid, res.message
    v = np.average(res.speeds, weights=np.linalg.norm(np.diff(res.samples, axis=0), axis=1))
    assert abs(v - v_star) / v_star < 0.005
    assert abs(res.energy_wh - e_star) / e_star < 0.005
    assert res.energy_wh >= e_star * (1 - 1e-9)  # nothing beats the optimum


def test_a_weighted_objective_lies_between_time_and_energy():
    speeds = {}
    for name, obj in (("time", Objective()), ("mix", Objective(time=1.0, energy=1.0)), ("energy", ENERGY)):
        res = path_result(leg(0.0, obj), np.linspace([0, 0, 10.0], [LEG_M, 0, 10.0], 100))
        speeds[name] = float(res.speeds.mean())
    assert speeds["time"] == pytest.approx(3.0)  # time alone: as fast as the range allows
    assert speeds["energy"] < speeds["mix"] < speeds["time"]
    # the weighted optimum: d/dv[(1 + P(v) / P_ref) / v] = 0
    v_mix = best_constant_speed(MODEL, Objective(time=1.0, energy=1.0), VEHICLE.cruise_power_w, (0.5, 3.0))
    assert speeds["mix"] == pytest.approx(v_mix, rel=1e-6)


def test_the_speed_polish_keeps_a_corner_within_the_yaw_rate():
    """A right-angle corner that the top speed would round too fast: the polish slows the pieces beside it
    (the yaw rate is the ground speed over the arc's radius) and the path stays valid."""
    veh = VehicleLimits(speed=1.0, speed_range=(0.5, 3.0), energy=MODEL)
    p = PathProblem(start=[0, 0, 10.0], goal=[60, 30, 10.0], current=UniformCurrent(0, 0), vehicle=veh,
                    objective=Objective(), bounds=((-100, 400), (-100, 400), (0, 100)))
    S = np.array([[0, 0, 10.0], [15, 0, 10], [30, 0, 10], [30, 30, 10], [60, 30, 10]])  # 15 m arcs at the corners
    fast = evaluate_paths(p, S[None], speeds=np.full((1, len(S) - 1), 3.0))
    assert fast.violations["yaw_rate"][0] > 0  # too fast at the corner
    V = best_speeds(p, S)
    res = path_result(p, S, speeds=V)
    assert res.valid
    assert (V[1:] < 3.0 - 1e-6).all() and V[0] == pytest.approx(3.0)  # slow only where it must


def test_piece_optimum_is_the_bounded_minimum():
    rng = np.random.default_rng(3)
    ds = rng.uniform(1, 50, 40)
    c_par, c_perp = rng.uniform(-1.2, 1.2, 40), rng.uniform(0, 1.0, 40)
    rate = speed_rate(VEHICLE, ENERGY)
    v = piece_optimum(ds, c_par, c_perp, rate, 0.5, 3.0)
    grid = np.linspace(0.5, 3.0, 20001)
    for k in range(40):
        g = c_par[k] + np.sqrt(np.maximum(grid ** 2 - c_perp[k] ** 2, 0))
        f = np.where((grid > c_perp[k]) & (g > 0.05 * grid), rate(grid) / np.where(g > 0, g, 1), np.inf)
        if np.isfinite(f).any():
            gk = c_par[k] + math.sqrt(max(v[k] ** 2 - c_perp[k] ** 2, 0))
            assert float(rate(v[k])) / gk <= f.min() * (1 + 1e-9)


def test_firefly_carries_speed_genes_and_saves_energy_in_a_vortex_field():
    field = LambVortexField(np.array([[1500.0, 600.0], [800.0, -400.0]]), np.array([3000.0, -2500.0]),
                            np.array([400.0, 500.0]))
    fixed = VehicleLimits(speed=2.5, energy=MODEL)
    p_fixed = PathProblem(start=[0, 0, 10.0], goal=[3000, 0, 10.0], current=field, vehicle=fixed, objective=ENERGY)
    p_free = PathProblem(start=[0, 0, 10.0], goal=[3000, 0, 10.0], current=field, vehicle=VEHICLE, objective=ENERGY)
    planner = make("path", "firefly:fireflies=30,iterations=40")
    a = planner.plan(p_fixed, seed=2)
    b = planner.plan(p_free, seed=2)
    assert a.valid and b.valid and a.speeds is None
    assert b.speeds.shape == (len(b.samples) - 1,) and (b.speeds >= 0.5 - 1e-12).all() and (b.speeds <= 3.0).all()
    assert b.energy_wh < 0.7 * a.energy_wh  # the speed decision pays off
    assert len(np.unique(np.round(b.speeds, 3))) > 1  # a profile, not one speed


def test_knot_profiles_interpolate_between_knots():
    V = knot_profile(np.array([[0.0, 1.0]]), 4, 1.0, 2.0)
    np.testing.assert_allclose(V, [[1.125, 1.375, 1.625, 1.875]])


def test_an_energy_objective_needs_an_energy_model():
    p = PathProblem(start=[0, 0, 10.0], goal=[100, 0, 10.0], current=UniformCurrent(), objective=ENERGY)
    res = make("path", "straight").plan(p)
    assert res.status.value == "invalid_input" and "objective" in res.message
