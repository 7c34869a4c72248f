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
