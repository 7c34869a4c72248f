"""The summary's quantities (analysis/metrics.py) on signals and flights where they are
known: a hover with a known oscillation, an error with a known settling time, a
contact history with known hops."""

from __future__ import annotations

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.analysis.metrics import (
    OSCILLATION_LIMITS,
    pickup,
    residual_oscillation,
    settling_time,
    steady_window,
)

DT = 1e-3


def test_a_known_oscillation_is_measured_and_a_slow_drift_is_not():
    t = np.arange(0.0, 5.0, DT)
    win = (3.0, 5.0)
    drift = 0.004 * ((t - 3.0) / 2.0) ** 2  # a slow convergence: 4 mm over the window
    f = 1.6  # Hz
    s = np.sin(2 * np.pi * f * t)
    r = np.column_stack([drift + 0.009 * s, 0.009 * np.cos(2 * np.pi * f * t), drift])
    tilt = np.radians(4.5 + 0.4 * s)
    w = 235.0 + np.outer(s, [40.0, -40.0, 40.0, -40.0]) + 3.0 * ((t - 3.0) / 2.0)[:, None] ** 2
    got = residual_oscillation(t, r, tilt, w, win)
    # circling at 9 mm: the largest distance from the fit is the radius (the quadratic fit
    # over 3.2 cycles takes or adds up to about a tenth)
    assert got["quad_position_amplitude_m"] == pytest.approx(0.009, rel=0.15)
    assert got["tilt_amplitude_deg"] == pytest.approx(0.4, rel=0.15)
    assert got["rotor_speed_amplitude_rad_s"] == pytest.approx(40.0, rel=0.15)
    assert got["oscillating"] and got["window_s"] == [3.0, 5.0]
    calm = residual_oscillation(t, np.column_stack([drift] * 3), np.radians(4.5 + 0 * t),
                                235.0 + 0 * w + 3.0 * drift[:, None], win)  # fmt: skip
    assert calm["quad_position_amplitude_m"] < 1e-9 and calm["rotor_speed_amplitude_rad_s"] < 1e-9
    assert not calm["oscillating"]
    # just over the limit is oscillating, just under is not
    for k, flag in ((1.2, True), (0.8, False)):
        a = k * OSCILLATION_LIMITS["position_m"]
        rr = np.column_stack([a * np.sin(2 * np.pi * 2.0 * t), 0 * t, 0 * t])
        out = residual_oscillation(t, rr, 0 * t, 0 * w + 235.0, win)
        assert out["oscillating"] is flag


def test_the_settling_time_of_a_known_decay():
    t = np.arange(0.0, 30.0, DT)
    ta, tau = 20.0, 1.5
    err = np.where(t < ta, 0.03, 0.05 * np.exp(-(t - ta) / tau))
    exact = tau * np.log(0.05 / 0.01)  # when 0.05 e^(-s/tau) = 10 mm
    assert settling_time(t, err, ta) == pytest.approx(exact, abs=DT)
    assert settling_time(t, 0.005 + 0 * t, ta) == 0.0  # inside at arrival, and stays
    assert settling_time(t, err + 0.02, ta) is None  # never inside
    assert settling_time(t, err, 31.0) is None  # the flight ended before arriving


def test_hops_before_the_lift_off_are_counted():
    t = np.arange(10) * 0.1
    g = np.array([1, 1, 0, 1, 0, 0, 1, 1, 0, 0])  # two hops, then up for good at t = 0.8
    assert pickup(t, g) == {"liftoff_t_s": pytest.approx(0.8), "hops_before_liftoff": 2}
    z = np.array([0, 0, 3e-5, 0, 1e-5, 2e-5, 0, 0, 0.1, 0.2])  # the hops: 30 and 20 µm
    assert pickup(t, g, z)["highest_hop_m"] == pytest.approx(3e-5)
    assert pickup(t, np.array([1, 1, 0, 0, 0, 0, 0, 0, 0, 0]), z)["highest_hop_m"] == 0.0
    assert pickup(t, np.ones(10)) == {"liftoff_t_s": None, "hops_before_liftoff": 0}
    assert pickup(t, np.array([1, 0, 0, 1, 1, 1, 1, 1, 1, 1]))["liftoff_t_s"] is None


def test_the_window_after_the_transients():
    t = np.arange(0.0, 40.0, 0.5)
    assert steady_window(t, 29.5, 10.0) == (34.5, 39.5)  # the hold's second half
    assert steady_window(t, 37.5, 2.0) == (37.5, 39.5)  # a short hold: the last 2 s
    assert steady_window(t, None, 0.0) == (37.5, 39.5)


def test_on_the_papers_design_model_flight_nothing_is_left_over():
    """The paper's mission on its design model with a 6 s hold: the load lifts off once
    at the switch (the jerk itself throws it up), settles at arrival, and the vehicle
    hangs still (the design model has no disturbance left to react to)."""
    r = fly(default_mission().with_updates({"transport.hold": 6.0}))
    mt = r.metrics(conditions=False)
    assert mt["pickup"]["hops_before_liftoff"] == 0 and mt["pickup"]["jerks"] == 1
    assert mt["pickup"]["liftoff_t_s"] == pytest.approx(r.t_switch, abs=1e-9)
    assert mt["transport"]["settling_time_s"] == 0.0
    st = mt["steady"]
    assert st["window_s"][0] == pytest.approx(r.t_switch + 20.0 + 3.0)
    assert st["quad_position_amplitude_m"] < 1e-6 and not st["oscillating"]
    assert mt["warnings"] == []
