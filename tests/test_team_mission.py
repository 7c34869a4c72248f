"""A team's mission on point-mass vehicles (controllers/team.py with the hybrid
reference, docs/team.md): the formation, the tension shares, and issue 20's
three-vehicle pick-up and transport."""

from __future__ import annotations

import numpy as np
import pytest

from slungload.controllers.team import TeamController, TeamMission, formation_directions
from slungload.models import layout as ly
from slungload.simulation.team_reference import Team, fly_team_reference


@pytest.mark.parametrize("n", range(1, 7))
def test_the_formation_is_spread_evenly_at_its_angle(n) -> None:
    q = formation_directions(n, 0.4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=1e-15)
    want = 0.0 if n == 1 else 0.4
    np.testing.assert_allclose(np.arccos(q[:, 2]), want, atol=1e-12)
    np.testing.assert_allclose(q[:, :2].sum(axis=0), 0.0, atol=1e-12)  # no net sideways pull
    with pytest.raises(ValueError, match="formation_angle"):
        formation_directions(n, 1.6)
    with pytest.raises(ValueError, match="n: must be"):
        formation_directions(7, 0.4)


def test_the_shares_make_the_desired_force_and_hanging_they_are_equal() -> None:
    n = 3
    m = TeamMission(np.zeros((n, 3)), np.zeros(3), np.ones(3), np.ones(n), formation_angle=0.5)
    c = TeamController(m, np.full(n, 0.65), 0.3)
    F = np.array([0.4, -0.3, 3.5])
    T = c.tensions(F)
    np.testing.assert_allclose(c.q.T @ T, F, atol=1e-12)
    T0 = c.tensions(np.array([0.0, 0.0, 0.3 * 9.81]))
    np.testing.assert_allclose(T0, 0.3 * 9.81 / (3 * np.cos(0.5)), rtol=1e-12)


@pytest.mark.slow
def test_three_vehicles_pick_the_load_up_and_carry_it_to_the_target_on_time() -> None:
    """Issue 20's mission on point-mass vehicles: 0.3 kg from [0, 0, 0] to [2, -2, 3] in
    20 s. Measured: after the pull (6 s) the take-up brings the three cables to their
    length together at 6.983 s (one simultaneous jerk), the load lifts off once (7.04 s),
    no cable goes slack, the vehicles keep 0.81 m apart, the transport error stays under
    0.71 mm and the final error is 0.12 mm."""
    n = 3
    az = np.arange(n) * 2 * np.pi / n
    start = np.stack([0.5 * np.cos(az), 0.5 * np.sin(az), np.full(n, 0.6)], 1)
    target = np.array([2.0, -2.0, 3.0])
    mis = TeamMission(start, np.zeros(3), target, np.ones(n), t_pull=6.0, t_transport=20.0)
    team = Team(mQ=np.full(n, 0.65), mL=0.3, L=np.ones(n))
    ctrl = TeamController(mis, team.mQ, team.mL)
    y0 = np.concatenate([start.ravel(), np.zeros(9), np.zeros(3), np.zeros(3)])
    f = fly_team_reference(team, y0, np.zeros(n, bool), True, ctrl, t_end=28.0, dt=0.01)
    assert f.status == "ok"
    kinds = [k for _, k, _ in f.events]
    # the take-up brings the three cables to their length together: one simultaneous
    # jerk, then the load lifts off once; nothing else, before or after
    assert kinds == ["taut"] * 3 + ["liftoff"]
    assert len({t for t, k, _ in f.events if k == "taut"}) == 1
    t_lift = f.events[-1][0]
    T, Y = np.array(f.t), np.array(f.y)
    rQ, rL = Y[:, : 3 * n].reshape(-1, n, 3), Y[:, 6 * n : 6 * n + 3]
    after = T >= t_lift
    d = np.linalg.norm(rQ[after] - rL[after][:, None, :], axis=2)
    np.testing.assert_allclose(d, 1.0, atol=1e-9)  # taut from the lift-off to the end
    gaps = [np.linalg.norm(rQ[:, i] - rQ[:, j], axis=1).min() for i in range(n) for j in range(i)]
    assert min(gaps) > 0.5
    assert np.linalg.norm(rL[-1] - target) < 0.01  # issue 20's bound on the design model
    assert ctrl.t_switch is not None and mis.t_pull < ctrl.t_switch < t_lift
    tr = T >= ctrl.t_switch
    ref = np.array([ctrl.transport(t - ctrl.t_switch)[0] for t in T[tr]])
    assert np.linalg.norm(rL[tr] - ref, axis=1).max() < 0.01


def _issue20_mission(model: str):
    """Issue 20's three-vehicle mission as ``slungload mission --team 3`` writes it, flown
    by the hybrid reference with Lee, Sreenath and Kumar's controller: the flight, its
    set-up and its metrics (``simulation.team_mission``)."""
    from slungload.config import team_mission
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    m = team_mission(3, model)
    if model == "slow":  # point masses: 10 ms periods (the design model's attitude: 1 ms)
        m = m.model_copy(
            update={"integration": m.integration.model_copy(update={"control_period": 0.01})}
        )
    setup = team_setup(m, model)
    f = fly_team(setup)
    ts = team_timeseries(setup, f)
    return setup, f, ts, team_metrics(setup, f, ts)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["slow", "design"])
def test_the_cooperative_controller_flies_issue_20s_mission(model) -> None:
    """Lee, Sreenath and Kumar's controller (CDC 2013) on issue 20's mission: 0.3 kg from
    [0, 0, 0] to [2, -2, 3] in 20 s by three vehicles, point masses (the slow model) and
    design-model quadrotors. Issue 20's bounds on the design model: final error under
    1 cm, vehicles 0.5 m apart, cables taut from the lift-off to the end; measured in
    docs/team.md."""
    setup, f, ts, met = _issue20_mission(model)
    assert met["status"] == "ok", met["message"]
    assert met["liftoffs"] == 1 and met["landings"] == 0
    assert met["slack_after_liftoff"] == [0, 0, 0]  # taut from the lift-off to the end
    up = ts["t"] >= met["t_liftoff_s"]
    for i in range(3):
        assert (ts[f"taut_{i}"][up] == 1.0).all()
        d = np.linalg.norm(
            np.stack([ts[f"{a}_Q{i}"][up] - ts[f"{a}_L"][up] for a in "xyz"], 1), axis=1
        )
        np.testing.assert_allclose(d, 1.0, atol=1e-9)
    assert met["min_vehicle_distance_m"] > 0.5
    assert met["transport"]["final_load_error_m"] < 0.01
    assert met["transport"]["max_load_error_m"] < 0.01
    assert met["t_first_taut_s"] < met["t_liftoff_s"] < met["t_switch_s"]
    if model == "design":
        for v in met["vehicles"]:
            lo, hi = v["rotor_speed_range_rad_s"]
            assert 23.9 < lo and hi < 340.6  # no rotor at a limit


@pytest.mark.slow
@pytest.mark.parametrize("fault", [False, True])
def test_os4_vehicles_fly_issue_20s_mission(fault) -> None:
    """Issue 20's mission on OS4 vehicles, as ``slungload mission --team 3 --model os4``
    writes it (the motor-aware layer on each vehicle; docs/team.md). Issue 20's bounds on
    OS4: final load error under 5 cm, vehicles 0.5 m apart, cables taut from the lift-off
    to the end; and one lift-off, no rotor at a limit. With vehicle 0 losing 30 % of
    rotor 1's thrust at mid-transport (21.1 s, the controller not told) the team still
    delivers: measured 2.6 mm at the path's end (1.3 mm without the fault; session 18,
    the raise found by the load cells; 2.7 and 1.3 mm before)."""
    from slungload.config import team_mission
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    m = team_mission(3, "os4")
    if fault:
        m = m.with_updates({"motor_fault": {"rotor": 1, "thrust_loss": 0.3, "time": 21.1}})
    setup = team_setup(m, "os4")
    f = fly_team(setup)
    ts = team_timeseries(setup, f)
    met = team_metrics(setup, f, ts)
    assert met["status"] == "ok", met["message"]
    assert met["liftoffs"] == 1 and met["landings"] == 0
    assert met["slack_after_liftoff"] == [0, 0, 0]
    up = ts["t"] >= met["t_liftoff_s"]
    for i in range(3):
        assert (ts[f"taut_{i}"][up] == 1.0).all()
    assert met["min_vehicle_distance_m"] > 0.5
    assert met["transport"]["final_load_error_m"] < 0.05  # issue 20's bound on OS4
    assert met["transport"]["final_load_error_m"] < 0.01  # (and the design model's)
    P = setup.vehicles.P
    for v in met["vehicles"]:
        lo, hi = v["rotor_speed_range_rad_s"]
        assert P[ly.P_WMIN] < lo and hi < P[ly.P_WMAX]  # no rotor at a limit
    # the faulty rotor's thrust fraction reached the plant from the fault on, only there
    U = np.array(f.u)
    on = np.array(f.t) >= 21.1 + 1e-3
    want = 0.7 if fault else 1.0
    np.testing.assert_array_equal(U[on, 0, 4], want)
    np.testing.assert_array_equal(U[:, 1:, 4:], 1.0)


@pytest.mark.slow
def test_the_os4_layers_torque_observer_finds_the_torque_a_weak_rotor_leaves_out() -> None:
    """MA5 on a team's OS4 vehicle: one vehicle in its pull (the path climbs 0.4 m in
    6 s), rotor 1 (on +y) keeping 80 % of its thrust from the start. After 5 s the
    observer's estimate ``ℓ (J Ω - z)`` is the torque the OS4 rotors give beyond the
    controller's model of them (the plant's wrench, ``os4_forces``, less eq. 1 at the
    model's speeds ω̂), to 5 % of its size; it rolls the vehicle to -x (the weak rotor
    sits on +y) and the vehicle flies level to 0.5°. (The loss is not 20 % of eq. 1's
    torque: a weaker rotor draws less inflow, the blade-element model's physics.)"""
    from slungload.config import team_mission
    from slungload.models.design import rotor_wrench
    from slungload.models.os4 import os4_forces
    from slungload.simulation.team_mission import fly_team, team_setup

    m = team_mission(1, "os4").with_updates(
        {"motor_fault": {"rotor": 1, "thrust_loss": 0.2, "time": 0.0},
         "integration": {"stop_time": 5.0}}
    )  # fmt: skip
    setup = team_setup(m, "os4")
    f = fly_team(setup)
    assert f.status == "ok", f.message
    lay, P = setup.layer, setup.vehicles.P
    y, u = f.y[-1], f.u[-1]
    R, Om, mot = y[12:21].reshape(3, 3), y[21:24], y[24:36]
    J = P[ly.P_JXX : ly.P_JXX + 3]
    d_hat = lay.Gn[ly.G_TOBS] * (J * Om - lay.z_obs[0])
    x = np.zeros(ly.NX_OS4)
    x[ly.RQ : ly.RQ + 3], x[ly.VQ : ly.VQ + 3] = y[0:3], y[3:6]
    x[ly.ROT : ly.ROT + 9], x[ly.OMG : ly.OMG + 3], x[ly.MOT :] = R.ravel(), Om, mot
    _, _, tau = os4_forces(x, u[0, :4].copy(), P, np.zeros(ly.NX_OS4), np.zeros(3), u[0, 4:].copy())
    d = tau - rotor_wrench(lay.w_model[0].copy(), lay.P)[1]
    assert lay.Gn[ly.G_TOBS] > 0.0 and d_hat[0] < -0.02
    np.testing.assert_allclose(d_hat, d, atol=0.05 * np.linalg.norm(d))
    assert np.degrees(np.arccos(R[2, 2])) < 0.5


def test_a_vehicle_integral_removes_a_steady_force_from_the_pull() -> None:
    """Point-mass vehicles in the pull (6 s), vehicle 0 pushed down by a steady 0.1 N the
    controller does not know. Without integral action its error at the pull's end is the
    PD law's static one, ``F/(m_Q w²)`` (9.6 mm), to 0.5 % (the forces are held over
    10 ms periods; measured 0.13 %); with ``vehicle_integral_gain = 20`` 1/s³ (poles
    -5.8, -1.1 ± 1.5j at w = 4) it is under 2 % of that."""
    from slungload.config import team_mission
    from slungload.simulation.team_mission import fly_team, team_setup

    bias = np.array([0.0, 0.0, -0.1])
    errors = []
    for k in (0.0, 20.0):
        m = team_mission(3, "slow").with_updates(
            {"team": {"vehicle_frequency": 4.0, "vehicle_integral_gain": k},
             "integration": {"control_period": 0.01, "stop_time": 5.99}}
        )  # fmt: skip
        setup = team_setup(m, "slow")
        ctrl = setup.controller

        def pushed(t, y, ctrl=ctrl):
            F = ctrl(t, y)
            F[0] += bias
            return F

        setup.commands = pushed
        f = fly_team(setup)
        assert f.status == "ok" and not f.events  # the cables stay slack
        t, y = f.t[-1], f.y[-1]
        errors.append(y[:3] - ctrl.pull_law.pull_reference(t)[0, 0])
    static = bias / (0.65 * 4.0**2)
    np.testing.assert_allclose(errors[0], static, rtol=5e-3, atol=1e-5)
    assert np.linalg.norm(errors[1]) < 0.02 * np.linalg.norm(static)


@pytest.mark.slow
@pytest.mark.parametrize("n", range(1, 7))
def test_every_team_size_picks_the_load_up_once_and_delivers_it(n) -> None:
    """1 to 6 point-mass vehicles on a short mission (3 s pull, 5 s transport to
    [0.5, -0.5, 1.5], 2 s hold; 10 ms periods): one lift-off, no landing, no cable slack
    after it, the load within 1 cm of its target at the path's end (measured 5.3-6.8 mm)."""
    from slungload.config import mission_from_dict, team_mission
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    d = team_mission(n, "slow").model_dump(mode="json")
    d["pull"]["duration"] = 3.0
    d["transport"].update(target=[0.5, -0.5, 1.5], duration=5.0, hold=2.0)
    d["integration"]["control_period"] = 0.01
    setup = team_setup(mission_from_dict(d), "slow")
    f = fly_team(setup)
    met = team_metrics(setup, f, team_timeseries(setup, f))
    assert met["status"] == "ok", met["message"]
    assert met["liftoffs"] == 1 and met["landings"] == 0
    assert met["slack_after_liftoff"] == [0] * n
    assert met["transport"]["final_load_error_m"] < 0.01
