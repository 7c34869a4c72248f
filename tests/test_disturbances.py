"""Disturbances inside the plant: wind drag, a degraded rotor, motor time-constant
mismatch, and what the plant knows that the controller does not (``fly(plant=...)``)."""

from __future__ import annotations

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.models import layout as ly
from slungload.models.plant import rhs, rotor_health
from slungload.simulation.packing import os4_parameters, physical_parameters, wind_array


def _short(**updates):
    base = {"pull.duration": 2.0, "transport.duration": 3.0, "transport.target": [0.0, 0.0, 1.5]}
    base.update(updates)
    m = default_mission().with_updates({"load.position": [0.0, 0.0, 0.0]})
    return m.with_updates(base)


def test_load_drag_is_quadratic_in_the_air_relative_velocity():
    m = default_mission().with_updates({"load.drag_area": 0.01})
    P = physical_parameters(m)
    x = np.zeros(ly.NX)
    x[ly.ROT : ly.ROT + 9] = np.eye(3).ravel()
    x[ly.RQ + 2] = 2.0
    x[ly.RL + 2] = 1.5  # slack cable, load in the air
    x[ly.VL : ly.VL + 3] = [1.0, -0.5, 0.2]
    wind = np.array([3.0, 1.0, 0.0])
    dx = np.empty(ly.NX)
    rhs(x, np.full(4, 100.0), np.zeros(ly.NU), P, ly.MODEL_DESIGN, 0, 0, dx, wind, np.ones(4))
    rel = x[ly.VL : ly.VL + 3] - wind
    drag = -0.5 * m.environment.air_density * 0.01 * np.linalg.norm(rel) * rel
    expected = drag / m.load.mass - np.array([0.0, 0.0, m.environment.gravity])
    np.testing.assert_allclose(dx[ly.VL : ly.VL + 3], expected, rtol=1e-13, atol=1e-15)


def test_degraded_rotor_loses_exactly_its_fraction_of_thrust_on_the_design_model():
    m = default_mission().with_updates({"motor_fault.rotor": 3, "motor_fault.thrust_loss": 0.4})
    P = physical_parameters(m)
    h = rotor_health(P, 1)
    np.testing.assert_array_equal(h, [1.0, 1.0, 0.6, 1.0])
    np.testing.assert_array_equal(rotor_health(P, 0), np.ones(4))
    x = np.zeros(ly.NX)
    x[ly.ROT : ly.ROT + 9] = np.eye(3).ravel()
    x[ly.RQ + 2] = 2.0
    x[ly.RL + 2] = 1.5
    w = np.array([200.0, 210.0, 220.0, 230.0])
    dx = np.empty(ly.NX)
    rhs(x, w, np.zeros(ly.NU), P, ly.MODEL_DESIGN, 0, 0, dx, np.zeros(3), h)
    cT = m.quadrotor.thrust_coefficient
    thrust = cT * np.sum(h * w**2)
    az = thrust / m.quadrotor.mass - m.environment.gravity
    assert dx[ly.VQ + 2] == pytest.approx(az, rel=1e-13)
    # roll torque: rotor 1 (+y) against rotor 3 (-y), eq. 1
    tau_x = m.quadrotor.arm_length * cT * (w[0] ** 2 - h[2] * w[2] ** 2)
    assert dx[ly.OMG] == pytest.approx(tau_x / m.quadrotor.inertia[0], rel=1e-12)


def test_fault_is_an_exact_step_boundary_and_an_event():
    m = _short(
        **{"motor_fault.rotor": 1, "motor_fault.thrust_loss": 0.3, "motor_fault.time": 3.2345}
    )
    r = fly(m)
    faults = [e for e in r.events if e.kind == "motor fault"]
    assert len(faults) == 1 and faults[0].t == pytest.approx(3.2345, abs=1e-12)
    # the logged actual thrust: intact until the fault, then the same commands give less
    ts = r.timeseries()
    cT = m.quadrotor.thrust_coefficient
    w = np.stack([ts[f"w{i}_cmd"] for i in range(1, 5)], axis=1)
    h = np.where(ts["t"] >= 3.2345 + 1e-9, 0.7, 1.0)
    expected = cT * (h * w[:, 0] ** 2 + (w[:, 1:] ** 2).sum(axis=1))
    after = ts["t"] > 3.2345 + 1e-9
    np.testing.assert_allclose(ts["U"][after], expected[after], rtol=1e-12)
    # intact up to the fault's time itself (rows at 3.2345 s logged before the event too)
    intact = ts["t"] < 3.2345 - 1e-9
    assert np.sum(intact & (ts["t"] > 3.2)) >= 30  # the periods just before the fault
    np.testing.assert_allclose(ts["U"][intact], expected[intact], rtol=1e-12)


def test_without_drag_area_the_design_model_ignores_the_wind():
    calm = fly(_short())
    windy = fly(_short(**{"wind.steady": [3.0, 0.0, 0.0], "wind.gust_wind_speed": 6.0}))
    np.testing.assert_array_equal(calm.log, windy.log)


def test_wind_leaves_the_resting_load_alone_blows_the_hanging_one_and_gusts_are_seeded():
    upd = {"load.drag_area": 0.02, "quadrotor.drag_area": 0.05, "wind.steady": [1.0, 0.0, 0.0]}
    windy = fly(_short(**upd))
    ts = windy.timeseries()
    # held by friction on the surface, the load does not move before the cable is taut
    resting = (ts["load_on_ground"] == 1) & (ts["mode"] == 0)
    assert resting.sum() > 100
    np.testing.assert_array_equal(ts["vx_L"][resting], 0.0)
    # a free load in the air: m_L dv/dt = ½ ρ C_dA |w - v| (w - v) - m_L g e3
    m = windy.mission
    P = physical_parameters(m.with_updates({"load.drag_area": 0.02}))
    x = np.zeros(ly.NX)
    x[ly.ROT : ly.ROT + 9] = np.eye(3).ravel()
    x[ly.RQ + 2], x[ly.RL + 2] = 2.0, 1.5
    dx = np.empty(ly.NX)
    wind = np.array([1.0, 0.0, 0.0])
    rhs(x, np.full(4, 100.0), np.zeros(ly.NU), P, ly.MODEL_DESIGN, 0, 1, dx, wind, np.ones(4))
    assert dx[ly.VL] == 0.0  # on the surface (ground flag set): no drag
    rhs(x, np.full(4, 100.0), np.zeros(ly.NU), P, ly.MODEL_DESIGN, 0, 0, dx, wind, np.ones(4))
    k = 0.5 * m.environment.air_density * 0.02 / m.load.mass
    assert dx[ly.VL] == pytest.approx(k, rel=1e-12)
    g1 = fly(_short(**upd, **{"wind.gust_wind_speed": 3.0, "wind.seed": 7}))
    g2 = fly(_short(**upd, **{"wind.gust_wind_speed": 3.0, "wind.seed": 7}))
    g3 = fly(_short(**upd, **{"wind.gust_wind_speed": 3.0, "wind.seed": 8}))
    np.testing.assert_array_equal(g1.log, g2.log)
    n = min(g1.log.shape[0], g3.log.shape[0])
    assert np.nanmax(np.abs(g1.log[:n, 1:] - g3.log[:n, 1:])) > 1e-5


def test_wind_series_covers_the_mission_and_is_steady_without_gusts():
    m = default_mission().with_updates({"wind.steady": [1.0, 2.0, 0.0]})
    W = wind_array(m)
    assert W.shape == (1, 3) and tuple(W[0]) == (1.0, 2.0, 0.0)
    g = wind_array(m.with_updates({"wind.gust_wind_speed": 4.0}))
    total = m.pull.duration + m.transport.duration + m.transport.hold
    assert (g.shape[0] - 1) * m.wind.sample_period >= total
    assert abs(g[:, 0].mean() - 1.0) < 1.0 and g[:, 0].std() > 0.05


def test_motor_time_scale_scales_the_poles_and_keeps_the_dc_gain():
    m = default_mission()
    k = 1.7
    P1 = os4_parameters(m)
    P2 = os4_parameters(m.with_updates({"os4.motor_time_scale": k}))
    tf1, tf2 = P1[ly.P_TF : ly.P_TF + 6], P2[ly.P_TF : ly.P_TF + 6]
    poles1 = np.sort_complex(np.roots(np.r_[1.0, tf1[3:]]))
    poles2 = np.sort_complex(np.roots(np.r_[1.0, tf2[3:]]))
    np.testing.assert_allclose(poles2, poles1 / k, rtol=1e-10)
    assert tf2[2] / tf2[5] == pytest.approx(tf1[2] / tf1[5], rel=1e-14)
    fo = m.with_updates({"os4.motor": "first-order", "os4.motor_time_scale": k})
    assert os4_parameters(fo)[ly.P_TAUM] == pytest.approx(k * m.os4.motor_time_constant)


def test_plant_load_position_is_an_initial_error_the_controller_does_not_know():
    m = _short()
    plant = m.with_updates({"load.position": [0.05, -0.03, 0.0]})
    r = fly(m, plant=plant)
    ts = r.timeseries()
    assert (ts["x_L"][0], ts["y_L"][0]) == (0.05, -0.03)
    # the pull path still ends L above where the controller believes the load is
    np.testing.assert_allclose(r.pull_path(m.pull.duration).ravel(), [0.0, 0.0, m.cable.length])
