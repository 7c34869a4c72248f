"""A team's mission on point-mass vehicles (controllers/team.py with the hybrid
reference, docs/team.md): the formation, the tension shares, and issue 20's
three-vehicle pick-up and transport."""

from __future__ import annotations

import numpy as np
import pytest

from slungload.controllers.team import TeamController, TeamMission, formation_directions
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


def _issue20_mission(vehicles: str):
    """Issue 20's three-vehicle mission flown by the hybrid reference with Lee, Sreenath
    and Kumar's controller: the flight, the controller and its measures."""
    from slungload.config import default_mission
    from slungload.controllers.team import CooperativeController, DesignTeamController
    from slungload.models.design import physical_parameters
    from slungload.models.team_vehicles import DesignQuadrotors

    n = 3
    az = np.arange(n) * 2 * np.pi / n
    start = np.stack([0.5 * np.cos(az), 0.5 * np.sin(az), np.full(n, 0.6)], 1)
    target = np.array([2.0, -2.0, 3.0])
    mis = TeamMission(start, np.zeros(3), target, np.ones(n), t_pull=6.0, t_transport=20.0)
    m0 = default_mission()
    team = Team(mQ=np.full(n, m0.quadrotor.mass), mL=0.3, L=np.ones(n))
    coop = CooperativeController(mis, team.mQ, team.mL)
    y0 = np.concatenate([start.ravel(), np.zeros(9), np.zeros(3), np.zeros(3)])
    ctrl, veh, dt = coop, None, 0.01
    if vehicles == "design":
        P = physical_parameters(m0)
        tg = m0.gains.transport_effective()  # the paper's transport attitude gains
        ctrl = DesignTeamController(coop, P, (tg["k_psi_R"], tg["k_E_psi_R"], tg["C_psi_R"]))
        veh, dt = DesignQuadrotors(P), 1e-3
        y0 = np.concatenate([y0, np.tile(np.eye(3).ravel(), n), np.zeros(3 * n)])
    f = fly_team_reference(team, y0, np.zeros(n, bool), True, ctrl, t_end=32.0, dt=dt, vehicles=veh)
    T, Y = np.array(f.t), np.array(f.y)
    rQ, rL = Y[:, : 3 * n].reshape(-1, n, 3), Y[:, 6 * n : 6 * n + 3]
    lifts = [t for t, k, _ in f.events if k == "liftoff"]
    ts = coop.t_switch
    tr = T >= ts
    ref = np.array([coop.transport(t - ts)[0] for t in T[tr]])
    end = np.searchsorted(T, ts + mis.t_transport)
    return {
        "flight": f, "coop": coop, "T": T, "rQ": rQ, "rL": rL, "lifts": lifts,
        "after_lift": [(t, k) for t, k, _ in f.events if lifts and t > lifts[0]],
        "d_after": np.linalg.norm(rQ[T >= lifts[0]] - rL[T >= lifts[0]][:, None, :], axis=2),
        "gap": min(
            np.linalg.norm(rQ[:, i] - rQ[:, j], axis=1).min() for i in range(n) for j in range(i)
        ),
        "transport_error": np.linalg.norm(rL[tr] - ref, axis=1).max(),
        "final_error": np.linalg.norm(rL[end] - target),
    }  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("vehicles", ["point-mass", "design"])
def test_the_cooperative_controller_flies_issue_20s_mission(vehicles) -> None:
    """Lee, Sreenath and Kumar's controller (CDC 2013) on issue 20's mission: 0.3 kg from
    [0, 0, 0] to [2, -2, 3] in 20 s by three vehicles. Measured (docs/team.md): the
    take-up brings the cables taut at 7.00-7.01 s, the load lifts off once at 9.06 s
    and stays up, no cable goes slack from then on, the vehicles keep 0.81 m apart,
    the transport error stays under 2.6 mm (point masses) and 4.4 mm (design model),
    and the error at the path's end is 0.02 mm. Issue 20's bounds on the design model:
    final error under 1 cm, vehicles 0.5 m apart, cables taut from lift-off to the end.
    On point masses 10 ms control periods; on the design model 1 ms (its attitude law
    is the paper's transport one, hundreds of rad/s)."""
    r = _issue20_mission(vehicles)
    assert r["flight"].status == "ok"
    assert len(r["lifts"]) == 1 and r["after_lift"] == []  # no landing, no slack
    np.testing.assert_allclose(r["d_after"], 1.0, atol=1e-9)
    assert r["gap"] > 0.5
    assert r["final_error"] < 0.01
    assert r["transport_error"] < 0.01
    assert r["coop"].t_switch > r["lifts"][0]  # the transport began with the load up
