"""A team's vehicle models (models/team_vehicles.py) against the single vehicle's design
model, and the design-model team controller's rotor commands."""

from __future__ import annotations

import numpy as np
import pytest

from slungload.config import default_mission
from slungload.models import layout as ly
from slungload.models import plant as pl
from slungload.models.design import physical_parameters, rotor_wrench
from slungload.models.team_vehicles import DesignQuadrotors, PointMasses


def _rotation(rng):
    a = rng.normal(size=3)
    th = np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]) / th
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


@pytest.mark.parametrize("seed", range(5))
def test_a_design_quadrotor_of_the_team_is_the_single_vehicles_design_model(seed) -> None:
    rng = np.random.default_rng(seed)
    m = default_mission()
    P = physical_parameters(m)
    R, Om = _rotation(rng), rng.normal(size=3)
    w = rng.uniform(150.0, 300.0, 4)
    # the single vehicle, cable slack, load far below and resting
    x = np.zeros(ly.NX)
    x[ly.RQ : ly.RQ + 3] = [0.0, 0.0, 5.0]
    x[ly.ROT : ly.ROT + 9] = R.ravel()
    x[ly.OMG : ly.OMG + 3] = Om
    dx = np.zeros(ly.NX)
    pl.rhs(
        x, w, np.zeros(ly.NU), P, pl.MODEL_IDS["design"], False, True, dx, np.zeros(3), np.ones(4)
    )
    v = DesignQuadrotors(P)
    y = np.concatenate([x[ly.RQ : ly.RQ + 3], np.zeros(3), np.zeros(3), np.zeros(3), R.ravel(), Om])
    mQ = np.array([P[ly.P_MQ]])
    F = v.forces(y, w[None], mQ, P[ly.P_G])
    np.testing.assert_allclose(F[0] / mQ[0], dx[ly.VQ : ly.VQ + 3], rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(v.rates(y, w[None]), dx[ly.ROT : ly.OMG + 3], rtol=1e-13, atol=1e-12)
    assert v.n_states(3) == 36 and PointMasses().n_states(3) == 0


def test_the_design_team_controller_commands_the_thrust_along_its_axis_and_the_attitude_torque():
    from slungload.controllers.attitude import attitude_control
    from slungload.controllers.team import DesignTeamController, TeamController, TeamMission
    from slungload.geometry import desired_rotation

    m = default_mission()
    P = physical_parameters(m)
    n = 3
    base = TeamController(
        TeamMission(np.array([[0.4, 0, 0.6], [-0.2, 0.35, 0.6], [-0.2, -0.35, 0.6]]),
                    np.zeros(3), np.ones(3), np.ones(n)), np.full(n, P[ly.P_MQ]), 0.3,
    )  # fmt: skip
    gains = (281.0, 481.0, 0.07)
    c = DesignTeamController(base, P, gains)
    y = np.concatenate([base.m.quad_start.ravel(), np.zeros(9), np.zeros(6), np.zeros(36)])
    F = base(0.5, y)  # (the thrust vectors read positions and velocities only)
    # each vehicle at its desired attitude, rolling and pitching slowly (a yaw rate would
    # saturate the rotors: the drag torque is 2.4 % of the thrust's lever)
    Rs = [desired_rotation(F[i] / np.linalg.norm(F[i]), 0.0) for i in range(n)]
    Oms = np.array([[0.002, -0.001, 0.0], [0.0, 0.001, 0.0], [-0.001, 0.0, 0.0]])
    y[6 * n + 6 :] = np.concatenate([np.ravel(Rs), Oms.ravel()])
    w = c(0.5, y)
    J = P[ly.P_JXX : ly.P_JXX + 3].copy()
    for i in range(n):
        U, tau = rotor_wrench(w[i], P)
        assert U == pytest.approx(F[i] @ Rs[i][:, 2], rel=1e-9)
        Rd = desired_rotation(F[i] / np.linalg.norm(F[i]), 0.0)
        want, *_ = attitude_control(
            Rs[i].copy(), Oms[i].copy(), Rd, np.zeros(3), np.zeros(3), *gains, J
        )
        np.testing.assert_allclose(tau, want, rtol=1e-9, atol=1e-12)


def test_a_rotor_fault_takes_its_share_of_thrust_and_drag_torque_from_its_time_on() -> None:
    """Rotor 2 of vehicle 1 loses 30 %: from the fault's time its thrust and drag torque
    in eq. 1 are 0.7 of the commanded speed's, the other rotors and vehicles untouched."""
    from slungload.models.team_vehicles import rotor_fault

    m = default_mission()
    P = physical_parameters(m)
    w = np.array([[250.0, 260.0, 255.0, 245.0], [240.0, 250.0, 260.0, 270.0]])
    f = rotor_fault(lambda t, y: w, vehicle=1, rotor=2, thrust_loss=0.3, time=5.0)
    np.testing.assert_array_equal(f(4.999, None), w)
    out = f(5.0, None)
    np.testing.assert_array_equal(np.delete(out.ravel(), 5), np.delete(w.ravel(), 5))
    cT, cD = P[ly.P_CT], P[ly.P_CD]
    assert cT * out[1, 1] ** 2 == pytest.approx(0.7 * cT * w[1, 1] ** 2, rel=1e-14)
    U, tau = rotor_wrench(out[1], P)
    U0, tau0 = rotor_wrench(w[1], P)
    assert U0 - U == pytest.approx(0.3 * cT * w[1, 1] ** 2, rel=1e-12)
    assert tau0[2] - tau[2] == pytest.approx(0.3 * cD * w[1, 1] ** 2, rel=1e-12)  # rotor 2: +yaw
    for bad, field in (({"rotor": 5}, "rotor"), ({"thrust_loss": 1.2}, "thrust_loss"),
                       ({"time": -1.0}, "time"), ({"vehicle": -1}, "vehicle")):  # fmt: skip
        kw = {"vehicle": 0, "rotor": 1, "thrust_loss": 0.3, "time": 0.0} | bad
        with pytest.raises(ValueError, match=field):
            rotor_fault(lambda t, y: w, **kw)


def _os4(quantise: bool = True, motor: str = "transfer-function"):
    from slungload.models.os4 import os4_parameters

    m = default_mission("os4").with_updates({"os4": {"quantise": quantise, "motor": motor}})
    return os4_parameters(m)


@pytest.mark.parametrize("motor", ["transfer-function", "first-order", "ideal"])
def test_an_os4_quadrotor_of_the_team_is_the_single_vehicles_os4_plant(motor) -> None:
    """Each vehicle's forces, attitude rates and motor rates are the single vehicle's OS4
    wrench (``os4_forces``) at that vehicle's slots, with Euler's equation and ``Ṙ = R Ω̂``
    written here, three vehicles at random states, speeds and thrust fractions."""
    from slungload.models.os4 import os4_forces, rotor_speeds
    from slungload.models.team_vehicles import OS4Quadrotors

    rng = np.random.default_rng(7)
    P = _os4(motor=motor)
    n = 3
    v = OS4Quadrotors(P)
    own = v.initial_states(n, 230.0)
    own[: 9 * n] = np.concatenate([_rotation(rng).ravel() for _ in range(n)])
    own[9 * n : 12 * n] = rng.normal(size=3 * n)
    own[12 * n :] *= rng.uniform(0.8, 1.2, 12 * n)  # motors off their trim
    rQ, vQ = rng.normal(size=(n, 3)) + [0, 0, 3], rng.normal(size=(n, 3))
    y = np.concatenate([rQ.ravel(), vQ.ravel(), np.zeros(6), own])
    u = np.hstack([rng.uniform(150.0, 300.0, (n, 4)), rng.uniform(0.6, 1.0, (n, 4))])
    F, rates = v.forces(y, u, np.zeros(n), 0.0), v.rates(y, u)
    J = P[ly.P_JXX : ly.P_JXX + 3]
    for i in range(n):
        R = own[9 * i : 9 * i + 9].reshape(3, 3)
        Om = own[9 * n + 3 * i : 9 * n + 3 * i + 3]
        x = np.zeros(ly.NX_OS4)
        x[ly.RQ : ly.RQ + 3], x[ly.VQ : ly.VQ + 3] = rQ[i], vQ[i]
        x[ly.ROT : ly.ROT + 9], x[ly.OMG : ly.OMG + 3] = R.ravel(), Om
        x[ly.MOT :] = own[12 * n + 12 * i : 12 * n + 12 * i + 12]
        dx = np.zeros(ly.NX_OS4)
        FQ, _, tau = os4_forces(x, u[i, :4], P, dx, np.zeros(3), u[i, 4:].copy())
        np.testing.assert_allclose(F[i], FQ, rtol=1e-13, atol=1e-13)
        Omdot = (tau - np.cross(Om, J * Om)) / J
        hat = np.array([[0, -Om[2], Om[1]], [Om[2], 0, -Om[0]], [-Om[1], Om[0], 0]])
        np.testing.assert_allclose(rates[9 * i : 9 * i + 9], (R @ hat).ravel(), atol=1e-14)
        np.testing.assert_allclose(rates[9 * n + 3 * i : 9 * n + 3 * i + 3], Omdot, rtol=1e-12)
        np.testing.assert_allclose(
            rates[12 * n + 12 * i : 12 * n + 12 * i + 12], dx[ly.MOT :], rtol=1e-13, atol=1e-12
        )
        if motor != "ideal":
            np.testing.assert_allclose(v.rotor_speeds(y, u)[i], rotor_speeds(x, P), rtol=1e-14)
    assert v.n_states(n) == 24 * n


def test_os4_vehicles_at_their_hover_speed_in_still_air_hover() -> None:
    """Level, at rest, the motors settled at ``os4_hover_speed`` and commanded it (no
    byte grid): thrust, buoyancy and weight cancel and nothing moves, for every motor
    kind, each vehicle from its own slots."""
    from slungload.models.os4 import os4_hover_speed
    from slungload.models.team_vehicles import OS4Quadrotors

    for motor in ("transfer-function", "first-order", "ideal"):
        P = _os4(quantise=False, motor=motor)
        w = os4_hover_speed(P)
        v = OS4Quadrotors(P)
        n = 2
        y = np.concatenate([[0.0, 0.0, 2.0, 1.0, 0.0, 2.0], np.zeros(12), v.initial_states(n, w)])
        u = np.hstack([np.full((n, 4), w), np.ones((n, 4))])
        np.testing.assert_allclose(v.forces(y, u, np.zeros(n), 0.0), 0.0, atol=1e-12)
        np.testing.assert_allclose(v.rates(y, u), 0.0, atol=1e-9)
        np.testing.assert_allclose(v.rotor_speeds(y, u), w, rtol=1e-12)


def test_os4_inputs_carry_the_thrust_fractions_and_degrade_one_rotor_from_its_time_on() -> None:
    from slungload.models.team_vehicles import os4_inputs

    w = np.arange(12.0).reshape(3, 4) + 200.0
    u = os4_inputs(lambda t, y: w, (1, 3, 0.3, 2.0))
    np.testing.assert_array_equal(u(1.9, None), np.hstack([w, np.ones((3, 4))]))
    after = u(2.0, None)
    np.testing.assert_array_equal(after[:, :4], w)  # the commands are not touched
    want = np.ones((3, 4))
    want[1, 2] = 0.7
    np.testing.assert_allclose(after[:, 4:], want, rtol=1e-15)
    np.testing.assert_array_equal(os4_inputs(lambda t, y: w)(9.0, None)[:, 4:], 1.0)
    for fault, field in (((0, 5, 0.3, 1.0), "rotor"), ((0, 1, 1.5, 1.0), "thrust_loss"),
                         ((-1, 1, 0.3, 1.0), "vehicle"), ((0, 1, 0.3, -1.0), "time")):  # fmt: skip
        with pytest.raises(ValueError, match=field):
            os4_inputs(lambda t, y: w, fault)
    with pytest.raises(ValueError, match="vehicle"):
        os4_inputs(lambda t, y: w, (5, 1, 0.3, 0.0))(1.0, None)


def test_the_command_filter_of_the_os4_team_layer_steps_its_ode_exactly() -> None:
    """MA3's filter, ``z̈ = w² (b - z) - 2ζw ż`` with ``b`` held, stepped by the layer's
    matrix exponential, against DOP853 over one and over several periods."""
    from scipy.integrate import solve_ivp

    from slungload.config.schema import team_mission
    from slungload.simulation.team_mission import team_setup

    setup = team_setup(team_mission(2, "os4"), "os4")
    layer = setup.layer
    w, z = layer.Gn[ly.G_CF_W], layer.Gn[ly.G_CF_Z]
    assert w > 0.0
    b, p0, v0 = np.array([0.1, -0.2, 0.97]), np.array([0.0, 0.05, 1.0]), np.array([0.3, 0.0, -0.1])
    for h in (1e-3, 0.037):
        E = layer._filter_step(h)
        sol = solve_ivp(
            lambda _t, s: np.concatenate([s[3:], w * w * (b - s[:3]) - 2 * z * w * s[3:]]),
            (0, h), np.concatenate([p0, v0]), method="DOP853", rtol=1e-13, atol=1e-15,
        )  # fmt: skip
        np.testing.assert_allclose(
            E[0, 0] * p0 + E[0, 1] * v0 + E[0, 2] * b, sol.y[:3, -1], atol=1e-12
        )
        np.testing.assert_allclose(
            E[1, 0] * p0 + E[1, 1] * v0 + E[1, 2] * b, sol.y[3:, -1], atol=1e-11
        )
