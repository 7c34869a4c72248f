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
