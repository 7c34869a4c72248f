"""The OS4 evaluation model: agreement with the design model where they should agree,
blade-element factors, motor dynamics, drag (spec: shared/spec/os4-model.md)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slungload import default_mission, fly
from slungload.models import layout as ly
from slungload.models.design import rotor_wrench
from slungload.models.os4 import (
    hover_drag_factor,
    hover_thrust_factor,
    motor_rates,
    motor_state_for_speed,
    os4_wrench,
    rotor_speeds,
)
from slungload.models.plant import rhs
from slungload.simulation.packing import initial_state, os4_parameters, physical_parameters


@pytest.fixture(
    scope="module",
    params=[(s, i) for s in ("papers", "simulator-v1.1") for i in ("momentum", "s1")],
    ids=str,
)
def P(request):
    pset, inflow = request.param
    return os4_parameters(
        default_mission().with_updates({"os4.parameter_set": pset, "os4.inflow": inflow})
    )


def hover_state(P, v=(0.0, 0.0, 0.0), Omega=(0.0, 0.0, 0.0)):
    x = np.zeros(ly.NX_OS4)
    x[ly.ROT : ly.ROT + 9] = np.eye(3).ravel()
    x[ly.VQ : ly.VQ + 3] = v
    x[ly.OMG : ly.OMG + 3] = Omega
    x[ly.RL : ly.RL + 3] = [0.5, 0.0, 0.0]  # far below: cable slack
    return x


def test_blade_element_factors_at_hover_match_the_lumped_ones(P):
    # [S1]: the blade-element form gives b ~ 3.18e-5, d ~ 7.51e-7 at hover
    assert hover_thrust_factor(P) == pytest.approx(P[ly.P_CT], rel=0.03)
    assert hover_drag_factor(P) == pytest.approx(P[ly.P_CD], rel=0.03)


def test_hover_rotor_speed_agrees_with_the_design_model(P):
    design = np.sqrt(P[ly.P_MQ] * P[ly.P_G] / (4 * P[ly.P_CT]))
    os4 = np.sqrt((P[ly.P_MQ] * P[ly.P_G] - P[ly.P_BUOY]) / (4 * hover_thrust_factor(P)))
    assert os4 == pytest.approx(design, rel=0.015)
    # and the OS4 plant really hovers there
    w = np.full(4, os4)
    FQ, _, tau = os4_wrench(hover_state(P), w, np.zeros(4), P, np.zeros(3), np.ones(4))
    assert abs(FQ[2]) < 1e-9 and np.abs(tau).max() < 1e-12


def test_thrust_and_torque_at_hover_within_three_percent_of_the_design_model(P):
    w0 = np.sqrt(P[ly.P_MQ] * P[ly.P_G] / (4 * P[ly.P_CT]))
    for dw in ([0, 0, 0, 0], [4, 0, -4, 0], [0, 4, 0, -4], [-4, 4, -4, 4]):
        w = w0 + np.array(dw, float)
        U, tau = rotor_wrench(w, P)
        FQ, _, tau4 = os4_wrench(hover_state(P), w, np.zeros(4), P, np.zeros(3), np.ones(4))
        U4 = FQ[2] + P[ly.P_MQ] * P[ly.P_G] - P[ly.P_BUOY]
        assert U4 == pytest.approx(U, rel=0.03)
        k = int(np.argmax(np.abs(tau)))
        if abs(tau[k]) > 0:
            assert tau4[k] == pytest.approx(tau[k], rel=0.03)


@pytest.mark.parametrize("axis,dw", [(0, [6, 0, -6, 0]), (1, [0, 6, 0, -6]), (2, [-6, 6, -6, 6])])
def test_roll_pitch_yaw_commands_turn_the_same_way_in_both_models(axis, dw):
    m = default_mission().with_updates({"os4.motor": "ideal", "os4.quantise": False})
    Pd = physical_parameters(m)
    Po = os4_parameters(m)
    w = 230.0 + np.array(dw, float)
    for P, model, n in ((Pd, ly.MODEL_DESIGN, ly.NX), (Po, ly.MODEL_OS4, ly.NX_OS4)):
        x = np.zeros(n)
        x[ly.ROT : ly.ROT + 9] = np.eye(3).ravel()
        x[ly.RL : ly.RL + 3] = [0.5, 0.0, 0.0]
        dx = np.zeros(n)
        rhs(x, w, np.zeros(ly.NU), P, model, 0, 0, dx, np.zeros(3), np.ones(4))
        acc = dx[ly.OMG : ly.OMG + 3]
        assert acc[axis] > 0, (model, acc)
        others = [i for i in range(3) if i != axis]
        # (a differential command also changes Σω² a little: second-order cross terms)
        assert np.all(np.abs(acc[others]) < 1e-2 * abs(acc[axis]))


def integrate_motor(P, w_from, w_to, t_end=1.5):
    x = np.zeros(ly.NX_OS4)
    for i in range(4):
        x[ly.MOT + 3 * i : ly.MOT + 3 * i + 3] = motor_state_for_speed(w_from, P)
    cmd = np.full(4, w_to)

    def f(t, z):
        xx = x.copy()
        xx[ly.MOT :] = z
        dx = np.zeros(ly.NX_OS4)
        motor_rates(xx, cmd, P, dx)
        return dx[ly.MOT :]

    t = np.linspace(0, t_end, 3001)
    sol = solve_ivp(f, (0, t_end), x[ly.MOT :], t_eval=t, rtol=1e-10, atol=1e-10)
    speeds = []
    for k in range(len(t)):
        xx = x.copy()
        xx[ly.MOT :] = sol.y[:, k]
        speeds.append(rotor_speeds(xx, P)[0])
    return t, np.array(speeds)


def test_identified_motor_step_has_its_steady_gain_and_time_constant():
    m = default_mission().with_updates({"os4.quantise": False, "os4.motor_dc_gain": "identified"})
    P = os4_parameters(m)
    t, w = integrate_motor(P, 200.0, 250.0)
    # the steady state is the DC gain 39451/42107 = 0.937 of the byte step
    slo, shi = P[ly.P_SLO], P[ly.P_SHI]
    bin_to = (250.0 + shi) / slo
    expected = slo * (39451 / 42107) * bin_to - shi
    assert w[-1] == pytest.approx(expected, abs=0.05)
    assert w[0] == pytest.approx(200.0, abs=1e-9)
    # dominant pole -8.36 rad/s: 63 % of the step within 0.05 .. 0.2 s
    frac = (w - w[0]) / (w[-1] - w[0])
    t63 = t[np.argmax(frac >= 0.632)]
    assert 0.05 < t63 < 0.2, t63
    # with the default unity steady gain the motor reaches the commanded speed
    Pu = os4_parameters(default_mission().with_updates({"os4.quantise": False}))
    _, wu = integrate_motor(Pu, 200.0, 250.0)
    assert wu[-1] == pytest.approx(250.0, abs=0.05)


def test_first_order_motor_has_the_stated_time_constant_and_unit_gain():
    m = default_mission().with_updates(
        {"os4.motor": "first-order", "os4.quantise": False, "os4.motor_time_constant": 0.05}
    )
    P = os4_parameters(m)
    t, w = integrate_motor(P, 200.0, 250.0, t_end=0.6)
    assert w[-1] == pytest.approx(250.0, abs=0.01)
    frac = (w - w[0]) / 50.0
    t63 = np.interp(1 - np.exp(-1), frac, t)
    assert t63 == pytest.approx(0.05, rel=0.01)


def test_quantised_commands_move_in_byte_steps():
    P = os4_parameters(default_mission())
    from slungload.models.os4 import motor_input

    slo, shi = P[ly.P_SLO], P[ly.P_SHI]
    # the byte nearest to (w + shi)/slo: just below and just above a half-byte boundary,
    # and one byte's worth of speed apart
    w_half = (85.5 * slo) - shi
    b = motor_input(np.array([w_half - 1e-6, w_half + 1e-6, w_half + slo, 400.0]), P)
    np.testing.assert_array_equal(b[:3], [85.0, 86.0, 87.0])
    assert b[3] == P[ly.P_BINMAX]  # saturated at the top byte
    lo = motor_input(np.array([0.0, 0.0, 0.0, 0.0]), P)
    assert np.all(lo == P[ly.P_BINMIN])


@pytest.mark.parametrize("v", [(2.0, 0, 0), (0, -1.5, 0), (0, 0, 1.0), (0, 0, -2.0), (1, 1, -1)])
def test_body_drag_and_hub_forces_oppose_motion(P, v):
    x = hover_state(P, v=v)
    w0 = np.sqrt(P[ly.P_MQ] * P[ly.P_G] / (4 * P[ly.P_CT]))
    still, _, _ = os4_wrench(
        hover_state(P), np.full(4, w0), np.zeros(4), P, np.zeros(3), np.ones(4)
    )
    FQ, _, _ = os4_wrench(x, np.full(4, w0), np.zeros(4), P, np.zeros(3), np.ones(4))
    dF = FQ - still
    assert dF @ np.asarray(v) < 0  # the aerodynamic force change resists the motion
    # without blades (health 0) only body drag acts: exactly opposite in each axis
    F0, _, _ = os4_wrench(x, np.full(4, w0), np.zeros(4), P, np.zeros(3), np.zeros(4))
    F0[2] -= P[ly.P_BUOY] - P[ly.P_MQ] * P[ly.P_G]
    # F_i = -1/2 rho C_i A_i |v_i| v_i: the hub area sideways; along z the hub, and with
    # [S1]'s inflow the rotor discs as flat plates too (the momentum inflow has their
    # axial motion in it already)
    A = np.pi * P[ly.P_RROT] ** 2
    discs = 4.0 * A if P[ly.P_INFLOW] == ly.INFLOW_S1 else 0.0
    areas = (P[ly.P_AHUB], P[ly.P_AHUB], discs + P[ly.P_AHUB])
    for i in range(3):
        c = P[ly.P_CX + i]
        expected = -0.5 * P[ly.P_RHO] * c * areas[i] * abs(v[i]) * v[i]
        assert F0[i] == pytest.approx(expected, rel=1e-12, abs=1e-15), i


def test_spinning_rotors_give_a_gyroscopic_torque_and_spin_up_reaction(P):
    w = np.array([230.0, 220.0, 230.0, 220.0])  # net spin about +z
    Om = np.array([0.5, 0.0, 0.0])
    x = hover_state(P, Omega=Om)
    # the same airframe without rotor inertia: what remains is the rotors' aerodynamics
    # at that roll rate (with the momentum inflow each hub moves through the air)
    P0 = P.copy()
    P0[ly.P_JROT] = 0.0
    _, _, tau = os4_wrench(x, w, np.zeros(4), P, np.zeros(3), np.ones(4))
    _, _, tau0 = os4_wrench(x, w, np.zeros(4), P0, np.zeros(3), np.ones(4))
    h = P[ly.P_JROT] * (230 + 230 - 220 - 220)
    # -Ω × (h e3) = h (−Ω_y, Ω_x, 0)
    np.testing.assert_allclose(tau - tau0, [0.0, h * Om[0], 0.0], rtol=1e-9, atol=1e-15)
    x = hover_state(P)
    _, _, tau0 = os4_wrench(x, w, np.zeros(4), P, np.zeros(3), np.ones(4))
    _, _, tau_up = os4_wrench(x, w, np.array([100.0, 0, 100.0, 0]), P, np.zeros(3), np.ones(4))
    assert tau_up[2] - tau0[2] == pytest.approx(-P[ly.P_JROT] * 200.0, rel=1e-9)


def test_os4_starts_in_hover_equilibrium():
    m = default_mission()
    x0, f0 = initial_state(m, "os4")
    P = os4_parameters(m)
    w = rotor_speeds(x0, P)
    assert np.ptp(w) == 0
    dx = np.zeros(ly.NX_OS4)
    FQ, _, tau = os4_wrench(x0, w, np.zeros(4), P, np.zeros(3), np.ones(4))
    assert abs(FQ[2]) < 1e-9 and np.abs(tau).max() < 1e-12
    # the motors start at rest at the hover speed: with the default unit DC gain G(0) = 1
    # commanding that speed (its exact byte, unquantised) holds them, another does not
    tf = P[ly.P_TF : ly.P_TF + 6]
    assert m.os4.motor_dc_gain == "unity" and tf[2] / tf[5] == pytest.approx(1.0, rel=1e-12)
    exact = P.copy()
    exact[ly.P_QUANT] = 0.0
    motor_rates(x0, w, exact, dx)
    scale = np.abs(x0[ly.MOT : ly.MOT + 12]).max()
    assert np.abs(dx[ly.MOT : ly.MOT + 12]).max() < 1e-9 * scale
    motor_rates(x0, w + 10.0, exact, dx)  # a faster command: the motors speed up
    assert np.all(dx[ly.MOT + 2 : ly.MOT + 12 : 3] > 0.0)


def test_paper_mission_on_os4_with_fast_motors_meets_the_papers_bounds():
    """With ideal motors, the published gains meet both bounds on OS4 aerodynamics."""
    m = default_mission().with_updates({"os4.motor": "ideal"})
    r = fly(m, model="os4")
    mt = r.metrics()
    assert r.ok
    assert mt["pull"]["max_quad_error_m"] < 0.04
    assert mt["transport"]["max_load_error_m"] < 0.25
    # and, as in the paper, tracking error pulls the cable taut before t = 8 s
    assert 6.5 < mt["pull"]["t_taut_s"] < 8.0


def test_time_at_the_rotor_limit_counts_the_saturated_commands():
    """The paper's gains on OS4 saturate the rotor commands for about half a second in
    each phase before the crash; the lagging motors never sit exactly at the limit, so
    the metric, computed from their speeds, said 0 on OS4 always. (On [S1]'s inflow, as
    docs/reproduction.md reports.)"""
    from slungload.analysis.metrics import time_at_limit

    r = fly(default_mission().with_updates({"os4.inflow": "s1"}), model="os4")
    m = r.metrics(conditions=False)
    ts = r.timeseries()
    q = r.mission.quadrotor
    tr = ts["phase"] == 1
    cmd = np.column_stack([ts[f"w{i}_cmd"] for i in range(1, 5)])
    act = np.column_stack([ts[f"w{i}"] for i in range(1, 5)])
    want = time_at_limit(ts["t"][tr], cmd[tr], q.rotor_speed_max, q.rotor_speed_min)
    assert m["transport"]["longest_time_at_rotor_limit_s"] == want > 0.1
    assert m["pull"]["longest_time_at_rotor_limit_s"] > 0.1
    assert time_at_limit(ts["t"], act, q.rotor_speed_max, q.rotor_speed_min) == 0.0
