"""The team's hybrid reference (simulation/team_reference.py): exact events, the
simultaneous jerk, conservation between and across events, constraint drift."""

from __future__ import annotations

import numpy as np
import pytest

from slungload.simulation.team_reference import Team, fly_team_reference

#: both integrators of the one hybrid loop: the DOP853 reference and the compiled RK4
METHODS = pytest.mark.parametrize("method", ["dop853", "rk4"])


def _fly(method, *args, **kw):
    """:func:`fly_team_reference` by ``method``, RK4 in steps of at most 1 ms."""
    dt = kw.get("dt", 1e-3)
    return fly_team_reference(
        *args, method=method, substeps=max(1, round(dt / 1e-3)), event_tol=1e-12, **kw
    )


def _state(rQ, vQ, rL, vL):
    return np.concatenate([np.ravel(rQ), np.ravel(vQ), rL, vL])


def _energy_momentum(team, y):
    n = team.n
    vQ = y[3 * n : 6 * n].reshape(n, 3)
    vL = y[6 * n + 3 :]
    e = 0.5 * (team.mQ * (vQ**2).sum(1)).sum() + 0.5 * team.mL * vL @ vL
    p = (team.mQ[:, None] * vQ).sum(0) + team.mL * vL
    return e, p


@METHODS
def test_in_free_space_momentum_is_kept_energy_only_falls_at_jerks_and_cables_keep_length(method):
    """No gravity, no thrust: three vehicles fly apart from a load at rest, their cables
    jerk taut one by one, then the team spins and drifts as one body."""
    team = Team(mQ=np.array([0.6, 0.8, 1.0]), mL=0.4, L=np.array([1.0, 1.2, 0.9]), g=0.0,
                z_surface=-100.0)  # fmt: skip
    rL = np.zeros(3)
    dirs = np.array([[1.0, 0.0, 0.2], [-0.5, 0.8, 0.1], [-0.4, -0.9, -0.3]])
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    rQ = 0.5 * dirs
    vQ = np.array([[1.0, 0.3, 0.0], [-0.2, 1.1, 0.4], [0.1, -0.8, -0.5]])
    y0 = _state(rQ, vQ, rL, np.zeros(3))
    f = _fly(method, team, y0, np.zeros(3, bool), False, lambda t, y: np.zeros((3, 3)),
                           t_end=3.0, dt=0.05)  # fmt: skip
    assert f.status == "ok"
    assert sorted(i for _, k, i in f.events if k == "taut") == [0, 1, 2]
    e0, p0 = _energy_momentum(team, y0)
    energies = []
    for y in f.y:
        e, p = _energy_momentum(team, y)
        np.testing.assert_allclose(p, p0, atol=1e-9)  # nothing outside acts
        energies.append(e)
    assert max(np.diff(energies)) < 1e-9  # falls only, at the jerks
    assert energies[-1] < e0 - 1e-3  # and it did fall
    # from the last jerk until a cable's tension falls to zero (the spinning team's
    # cable 0 does, at 2.07 s) the three keep their lengths and the energy stays
    t_taut = max(t for t, k, _ in f.events if k == "taut")
    t_slack = min([t for t, k, _ in f.events if k == "slack"] + [np.inf])
    rows = [i for i, t in enumerate(f.t) if t_taut + 1e-9 < t < t_slack - 1e-9]
    assert len(rows) > 10
    for i in rows:
        y = f.y[i]
        d = np.linalg.norm(y[:9].reshape(3, 3) - y[18:21], axis=1)
        np.testing.assert_allclose(d, team.L, atol=1e-12)  # (projected each period)
    assert abs(energies[rows[-1]] - energies[rows[0]]) < 1e-9


def _formation(n=3, angle=0.5, L=1.0):
    az = np.arange(n) * 2 * np.pi / n
    return np.stack(
        [np.sin(angle) * np.cos(az), np.sin(angle) * np.sin(az), np.full(n, np.cos(angle))], 1
    )


@METHODS
def test_three_cables_jerk_taut_at_once_and_lift_the_load_once(method):
    """A symmetric team climbs above a resting load: its three cables reach their length
    at the same instant (one simultaneous impulse) and the load leaves the surface once,
    when the tensions outweigh it."""
    n, mL = 3, 0.3
    team = Team(mQ=np.full(n, 0.65), mL=mL, L=np.ones(n))
    q = _formation(n)
    rL = np.zeros(3)
    rQ = 0.9 * q  # slack
    y0 = _state(rQ, np.zeros((n, 3)), rL, np.zeros(3))
    lift = (team.mQ[0] + mL / n) * team.g * 1.05  # each carries its share, a little more

    def forces(t, y):
        return np.tile([0.0, 0.0, lift], (n, 1)) + 0.0 * q

    f = _fly(method, team, y0, np.zeros(n, bool), True, forces, t_end=1.5, dt=0.01)
    kinds = [k for _, k, _ in f.events]
    assert f.status == "ok"
    taut = [(t, i) for t, k, i in f.events if k == "taut"]
    assert sorted(i for _, i in taut) == [0, 1, 2] and len({t for t, _ in taut}) == 1  # at once
    assert kinds.count("liftoff") == 1 and "landing" not in kinds and "slack" not in kinds
    y = f.y[-1]
    assert y[6 * n + 2] > 0.05  # the load is up
    d = np.linalg.norm(y[: 3 * n].reshape(n, 3) - y[6 * n : 6 * n + 3], axis=1)
    np.testing.assert_allclose(d, team.L, atol=1e-8)  # all three taut to the end


@METHODS
def test_a_vehicle_diving_at_the_load_lets_its_cable_go_slack_and_the_others_carry_it(method):
    n, mL, angle = 3, 0.3, 0.5
    team = Team(mQ=np.full(n, 0.65), mL=mL, L=np.ones(n), z_surface=-10.0)
    q = _formation(n, angle)
    share = mL * team.g / (n * np.cos(angle))
    y0 = _state(q, np.zeros((n, 3)), np.zeros(3), np.zeros(3))

    def forces(t, y):
        F = team.mQ[:, None] * team.g * np.array([0.0, 0.0, 1.0]) + share * q
        if t >= 0.2:
            F[0] -= 20.0 * q[0]  # vehicle 0 dives at the load
        return F

    f = _fly(method, team, y0, np.ones(n, bool), False, forces, t_end=0.4, dt=0.01)
    slack = [(t, i) for t, k, i in f.events if k == "slack"]
    assert slack and slack[0][1] == 0 and slack[0][0] == pytest.approx(0.2, abs=1e-6)
    y = f.y[-1]
    d = np.linalg.norm(y[: 3 * n].reshape(n, 3) - y[6 * n : 6 * n + 3], axis=1)
    assert d[0] < team.L[0] - 1e-3  # slack
    np.testing.assert_allclose(d[1:], team.L[1:], atol=1e-8)  # the other two hold it


def test_bad_input_is_refused_naming_the_field_before_any_work():
    with pytest.raises(ValueError, match="mQ: every mass must be finite and > 0"):
        Team(mQ=np.array([0.6, -1.0]), mL=0.3, L=np.ones(2))
    with pytest.raises(ValueError, match="L: one cable length per vehicle"):
        Team(mQ=np.array([0.6, 0.6]), mL=0.3, L=np.ones(3))
    with pytest.raises(ValueError, match="mL: must be finite"):
        Team(mQ=np.array([0.6]), mL=0.0, L=np.ones(1))
    team = Team(mQ=np.full(2, 0.6), mL=0.3, L=np.ones(2))
    y0 = _state(
        np.array([[0.5, 0, 0.5], [-0.5, 0, 0.5]]), np.zeros((2, 3)), np.zeros(3), np.zeros(3)
    )
    hold = lambda t, y: np.zeros((2, 3))  # noqa: E731
    for kw, needle in (
        (dict(y0=y0[:-1]), "y0: must be 18 finite values"),
        (dict(taut0=np.array([True, False])), r"taut0\[0\]: a taut cable's vehicle must be"),
        (dict(y0=y0 * np.r_[np.full(6, 3.0), np.ones(12)]), "beyond its slack cable"),
        (dict(ground0=False, y0=y0 - np.r_[np.zeros(14), 0.01, np.zeros(3)]), "under the surface"),
        (dict(t_end=np.inf), "t_end, dt: must be finite"),
        (dict(t_end=1e5, dt=1e-3), "at most 2,000,000 periods"),
    ):
        args = dict(team=team, y0=y0, taut0=np.zeros(2, bool), ground0=True, forces=hold, t_end=1.0)
        args.update(kw)
        with pytest.raises(ValueError, match=needle):
            fly_team_reference(**args)


@METHODS
def test_a_flight_whose_forces_blow_up_stops_diverged_with_a_report(method):
    team = Team(mQ=np.full(1, 0.6), mL=0.3, L=np.ones(1), z_surface=-10.0)
    y0 = _state(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros(3), np.zeros(3))
    f = _fly(method, team, y0, np.ones(1, bool), False,
                           lambda t, y: np.array([[0.0, 0.0, np.nan if t > 0.05 else 10.0]]),
                           t_end=1.0, dt=0.01)  # fmt: skip
    assert f.status == "diverged" and "t = 0.06" in f.message and "r_L" in f.message


@METHODS
def test_a_vehicle_that_falls_to_the_ground_stops_the_flight_as_crashed(method):
    """Two vehicles 0.6 m up with no thrust fall freely (their cables slack, the load
    resting): the flight stops as crashed at the first period that finds one below the
    surface, ``sqrt(2 h / g)`` = 0.350 s after the start, naming it."""
    team = Team(mQ=np.full(2, 0.6), mL=0.3, L=np.ones(2))
    rQ = np.array([[0.5, 0.0, 0.6], [-0.5, 0.0, 0.7]])
    y0 = _state(rQ, np.zeros((2, 3)), np.zeros(3), np.zeros(3))
    f = _fly(method, team, y0, np.zeros(2, bool), True, lambda t, y: np.zeros((2, 3)),
                           t_end=2.0, dt=0.01)  # fmt: skip
    assert f.status == "crashed" and "vehicle 0" in f.message and "t = 0.350000 s" in f.message
    assert f.t[-1] == pytest.approx(np.ceil(np.sqrt(2 * 0.6 / 9.81) / 0.01) * 0.01)
    assert f.y[-1][2] < 0.0 < f.y[-2][2] and f.y[-1][5] > 0.0  # vehicle 1 is still up


def test_forces_that_blow_up_within_a_period_stop_the_flight_diverged_with_a_report():
    """A vehicle model whose force is no longer finite below 0.5 m: the flight stops at
    the period in which the integrator meets it, as diverged, with the time, the modes
    and the state, instead of raising from the linear algebra."""
    from slungload.models.team_vehicles import PointMasses

    class Broken(PointMasses):
        def forces(self, y, u, mQ, g):
            F = super().forces(y, u, mQ, g)
            return F * np.nan if y[2] < 0.5 else F

    team = Team(mQ=np.full(1, 0.6), mL=0.3, L=np.ones(1))
    y0 = _state(np.array([[0.0, 0.0, 0.6]]), np.zeros((1, 3)), np.zeros(3), np.zeros(3))
    f = fly_team_reference(team, y0, np.zeros(1, bool), True, lambda t, y: np.zeros((1, 3)),
                           t_end=2.0, dt=0.01, vehicles=Broken())  # fmt: skip
    t_cross = np.sqrt(2 * 0.1 / 9.81)  # 0.143 s
    assert f.status == "diverged" and "not finite" in f.message, f.message
    assert f.t[-1] < t_cross < f.t[-1] + 0.01
    assert f"t = {f.t[-1]:.6f} s" in f.message and "r_Q" in f.message


@METHODS
def test_a_cable_at_its_length_at_rest_goes_taut_when_pulled_without_a_crossing(method):
    """Slack mode, the vehicle exactly a cable's length above the resting load, nothing
    moving: pulled up, the cable must go taut at once (no guard sees a crossing there),
    and the load lifts when the pull outweighs it."""
    team = Team(mQ=np.full(1, 0.6), mL=0.3, L=np.ones(1))
    y0 = _state(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.zeros(3), np.zeros(3))
    up = (0.6 + 0.3) * team.g * 1.1
    f = _fly(method, team, y0, np.zeros(1, bool), True,
                           lambda t, y: np.array([[0.0, 0.0, up]]), t_end=0.2, dt=0.01)  # fmt: skip
    assert f.events[0][:2] == (0.0, "taut")
    assert [k for _, k, _ in f.events] == ["taut", "liftoff"]
    y = f.y[-1]
    assert np.linalg.norm(y[:3] - y[6:9]) == pytest.approx(1.0, abs=1e-12)
    # the pair rises together at (up - (m_Q + m_L) g) / (m_Q + m_L) once the load is up
    assert y[8] > 0.0


@pytest.mark.slow
def test_one_vehicle_reproduces_the_single_vehicle_reference_with_its_inputs():
    """n = 1 against the single-vehicle topology: the slow model's DOP853 flight
    (``fly_reference(m, "slow")``), from a taut state in its transport, with the thrust
    vectors its controller commanded (``U_d q_zd``, held per period) as the vehicle's
    force. Measured: the same trajectory to 1.2e-14 m over 3 s. (The pick-up itself is
    not compared: the single vehicle's mission counts a cable within
    ``integration.taut_tolerance`` of its length at the pull's end as taut, a mission
    rule, not physics; its jerk is compared in test_team_contact.py.)"""
    from slungload.config import default_mission
    from slungload.models import layout as ly
    from slungload.simulation import kernel as kn
    from slungload.simulation.reference import fly_reference

    m = default_mission().with_updates(
        {"quadrotor.position": [-0.5, -0.2, 0.3], "pull.duration": 3.0,
         "transport.duration": 3.0, "transport.target": [0.3, -0.2, 1.4]}
    )  # fmt: skip
    r = fly_reference(m, "slow")
    lg, t = r.log, r.log[:, kn.L_T]
    t0 = 3.5  # taut and in the air (the jerk at 3.0 s, the lift-off at 3.001 s)
    assert r.events[-1].kind == "liftoff" and r.events[-1].t < t0

    def forces(tt, y):
        u = lg[int(np.searchsorted(t, t0 + tt - 1e-12)), kn.L_U : kn.L_U + ly.NU]
        return (u[ly.U_UD] * u[ly.U_QZD : ly.U_QZD + 3])[None, :]

    team = Team(mQ=np.array([m.quadrotor.mass]), mL=m.load.mass, L=np.array([m.cable.length]),
                z_surface=m.surface.height, g=m.environment.gravity,
                resting_speed=m.integration.resting_speed)  # fmt: skip
    x0 = lg[int(np.searchsorted(t, t0 - 1e-12)), kn.L_X : kn.L_X + ly.NX]
    y0 = np.r_[
        x0[ly.RQ : ly.RQ + 3], x0[ly.VQ : ly.VQ + 3], x0[ly.RL : ly.RL + 3], x0[ly.VL : ly.VL + 3]
    ]
    f = fly_team_reference(team, y0, np.ones(1, bool), False, forces, t_end=r.t_final - t0,
                           dt=m.integration.control_period)  # fmt: skip
    assert f.status == "ok" and not f.events
    T, Y = np.array(f.t) + t0, np.array(f.y)
    worst = 0.0
    for tt in np.arange(t0, r.t_final, 0.05):
        i, j = np.searchsorted(T, tt - 1e-9), np.searchsorted(t, tt - 1e-9)
        assert abs(T[i] - tt) < 1e-9 and abs(t[j] - tt) < 1e-9
        xs = lg[j, kn.L_X : kn.L_X + ly.NX]
        a = np.r_[xs[ly.RQ : ly.RQ + 3], xs[ly.RL : ly.RL + 3]]
        worst = max(worst, np.abs(a - np.r_[Y[i, 0:3], Y[i, 6:9]]).max())
    assert worst < 1e-9
