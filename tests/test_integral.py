"""Integral action on the load position error (beyond the paper, its Sec. 6 suggestion)."""

from __future__ import annotations

import numpy as np

from slungload import default_mission, fly
from slungload.controllers.load import integral_rate
from slungload.models import layout as ly


def test_integral_is_clamped_only_in_the_direction_that_winds_it_up():
    e = np.array([0.1, -0.2, 0.3])
    rL = np.zeros(3)
    ref = -e
    xi = np.array([0.5, -0.5, 0.0])
    rate = integral_rate(rL, ref, xi, 0.5)
    np.testing.assert_array_equal(rate, [0.0, 0.0, 0.3])  # held at its bounds
    rate = integral_rate(rL, -ref, xi, 0.5)  # error the other way: it unwinds
    np.testing.assert_array_equal(rate, [-0.1, 0.2, -0.3])


def test_off_by_default_and_then_the_integral_state_stays_zero(paper_flight):
    assert default_mission().gains.transport.k_i == 0.0
    m = paper_flight.mission
    assert m.gains.transport.k_i == 0.0
    # the log holds the state; the integral never moved
    from slungload.simulation import kernel as kn

    xi = paper_flight.log[:, kn.L_X + ly.XI : kn.L_X + ly.XI + 3]
    assert np.all(xi == 0.0)


def test_integral_action_removes_the_steady_error_a_thrust_deficit_causes():
    """The controller believes the quadrotor is 10 % lighter than it is: a steady
    vertical error without integral action, almost none with it."""
    base = default_mission().with_updates({"transport.hold": 4.0})
    plant = base
    out = {}
    for ki in (0.0, 8.0):
        m = base.with_updates({"quadrotor.mass": 0.65 * 0.9, "gains.transport.k_i": ki})
        r = fly(m, plant=plant)
        assert r.ok
        out[ki] = r.metrics()["transport"]["final_load_error_m"]
    assert out[0.0] > 0.02, out
    assert out[8.0] < 0.2 * out[0.0], out
