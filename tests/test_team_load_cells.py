"""The raise found by load cells (session 18; controllers/team.py, simulation/team_mission.py,
docs/team.md): each cable's reading is the plant's tension, the controller finds a cable
taut by it (not by the length it believes) and holds that vehicle's point while it reads a
tension, and the raise begins when every cable reads one; so a cable longer or shorter
than believed is found taut and lifts the load."""

from __future__ import annotations

import numpy as np
import pytest

from slungload.config import mission_from_dict, team_mission
from slungload.controllers.team import formation_directions, formation_tensions


def _short(factors=None, **team):
    """The short point-mass team mission (3 s pull, 5 s transport, 2 s hold, 10 ms), and
    its plant with each cable ``factors[i]`` times as long as the controller believes."""
    d = team_mission(3, "slow").model_dump(mode="json")
    d["pull"]["duration"] = 3.0
    d["transport"].update(target=[0.5, -0.5, 1.5], duration=5.0, hold=2.0)
    d["integration"]["control_period"] = 0.01
    d["team"].update(team)
    m = mission_from_dict(d)
    for i, f in enumerate(factors or ()):
        d["quadrotors"][i]["cable_length"] *= f
    return m, mission_from_dict(d)


def test_a_load_cell_reads_the_plants_tension_not_the_believed_length() -> None:
    """The load hanging still under the formation on cables 2 % longer than the
    controller believes, each vehicle's held force its weight plus its formation tension
    along its cable: every cell reads that tension (the constrained solve's static
    solution); a vehicle moved 1 cm towards the load reads 0, and so does every cable
    before the first period."""
    from slungload.simulation.team_mission import team_setup

    m, plant = _short([1.02, 1.02, 1.02])
    setup = team_setup(m, "slow", plant=plant)
    cells, team = setup.commands, setup.team
    n = 3
    q = formation_directions(n, m.team.formation_angle)
    T0 = formation_tensions(team.mL, team.g, q)
    rL = np.array([0.0, 0.0, 1.0])
    rQ = rL + team.L[:, None] * q
    y = np.concatenate([rQ.ravel(), np.zeros(3 * n), rL, np.zeros(3)])
    u = team.mQ[:, None] * team.g * np.array([0.0, 0.0, 1.0]) + T0[:, None] * q
    np.testing.assert_allclose(cells.read(y, u), T0, rtol=1e-9)
    assert not np.allclose(team.L, setup.plan.L)  # (the controller believes 1 m)
    y2 = y.copy()
    y2[:3] -= 0.01 * q[0]
    T = cells.read(y2, u)
    assert T[0] == 0.0 and (T[1:] > 0.0).all()
    assert (cells.read(y, None) == 0.0).all()


def test_the_raise_begins_when_every_cell_reads_a_tension_whatever_the_distances() -> None:
    """The controller's phases from its readings alone: after the pull, two cells reading a
    tension hold those vehicles' points (their clocks stop) and the third climbs on; the
    raise begins at the first period all three read one, with the vehicles 3 cm short of
    the length the controller believes (the old 1 µm rule would never have raised)."""
    from slungload.simulation.team_mission import team_setup

    m, _ = _short()
    c = team_setup(m, "slow").controller
    n, dt = 3, 0.01
    q = c.q_f
    rL = np.zeros(3)
    rQ = rL + 0.97 * q  # 3 cm short of the believed 1 m
    y = np.concatenate([rQ.ravel(), np.zeros(3 * n), rL, np.zeros(3)])
    t = 0.0
    c.sense(np.zeros(n))
    c(t, y)
    t = m.pull.duration + 1.0
    c.sense(np.array([0.2, 0.3, 0.0]))
    c(t, y)
    assert c.t_raise is None and c.moving.tolist() == [False, False, True]
    clock = c.clock.copy()
    c.sense(np.array([0.2, 0.3, 0.0]))
    c(t + dt, y)
    assert c.clock[:2] == pytest.approx(clock[:2]) and c.clock[2] == pytest.approx(clock[2] + dt)
    c.sense(np.array([0.2, 0.0, 0.1]))  # cable 1 slackened: its vehicle goes on
    c(t + 2 * dt, y)
    assert c.t_raise is None and c.moving.tolist() == [False, True, False]
    c.sense(np.array([0.2, 0.1, 0.1]))
    c(t + 3 * dt, y)
    assert c.t_raise == pytest.approx(t + 3 * dt) and not c.moving.any()
    np.testing.assert_allclose(c.t_taut, [t, t, t + 2 * dt])
    with pytest.raises(ValueError, match="tensions"):
        c.sense(np.zeros(2))


def test_without_cells_the_raise_keeps_the_believed_length_rule() -> None:
    """Called without readings (the controller alone, as the identity tests fly it), the
    raise waits for every cable within taut_tolerance of its believed length."""
    from slungload.simulation.team_mission import team_setup

    m, _ = _short()
    c = team_setup(m, "slow").controller
    n = 3
    for d, raised in ((0.97, False), (1.0, True)):
        rQ = d * c.q_f
        y = np.concatenate([rQ.ravel(), np.zeros(3 * n), np.zeros(3), np.zeros(3)])
        c(m.pull.duration + 1.0, y)
        assert (c.t_raise is not None) == raised


@pytest.mark.slow
@pytest.mark.parametrize("factors", [(1.02, 1.0, 1.0), (0.98, 1.0, 1.0), (1.02, 0.98, 1.0)])
def test_a_cable_2_percent_off_is_found_taut_and_lifts_the_load_once(factors) -> None:
    """Point masses, the short mission, the plant's cables 2 % longer or shorter than the
    controller believes. The pull ends 25 mm short of the believed length (a cable 2 %
    short reaches its length 5 mm later, in the take-up, not in the pull), and the
    take-up may last 120 s (a cable 2 % long needs 45 mm at 0.5 mm/s). Each cable is found
    taut by its load cell, the load lifts off once, never lands, no cable goes slack
    after it, and it arrives within 1 cm (measured 2.1-4.3 mm, the nominal 1.7 mm)."""
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    m, plant = _short(factors, weigh_load=True, pull_gap=0.025, take_up_limit=120.0)
    setup = team_setup(m, "slow", plant=plant)
    f = fly_team(setup)
    met = team_metrics(setup, f, team_timeseries(setup, f))
    c = setup.controller
    assert met["status"] == "ok", met["message"]
    assert met["liftoffs"] == 1 and met["landings"] == 0
    assert sum(met["slack_after_liftoff"]) == 0
    assert np.isfinite(c.t_taut).all() and c.t_raise >= max(c.t_taut)
    assert met["transport"]["final_load_error_m"] < 0.01
    np.testing.assert_allclose(setup.plan.L, 1.0)  # the controller kept the nominal lengths
    np.testing.assert_allclose(setup.team.L, factors)


def test_a_cable_caught_with_no_net_force_is_a_grazing_contact_not_a_zeno_train() -> None:
    """Three vehicles climbing along their cables at 0.5 mm/s with forces that exactly
    carry their weight (a steady take-up: no net force) catch their cables together on a
    resting load. The jerk stops them; the held forces ask no tension (zero but for
    rounding), so the cables leave at once: the reference rests their guards until the
    period ends (before session 18 they flipped taut/slack at one instant until the
    flight stopped as chattering, 83 events). No cable stretches and the load stays down."""
    from slungload.simulation.team_reference import Team, fly_team_reference

    n = 3
    team = Team(mQ=np.full(n, 0.65), mL=0.3, L=np.ones(n), resting_speed=0.001)
    q = formation_directions(n, 0.5)
    for delta in (1e-7, 1e-6):
        y0 = np.concatenate([((1.0 - delta) * q).ravel(), (5e-4 * q).ravel(), np.zeros(6)])
        F = np.tile([0.0, 0.0, 0.65 * 9.81], (n, 1))
        f = fly_team_reference(
            team, y0, np.zeros(n, bool), True, lambda t, y, F=F: F, t_end=0.03, dt=0.01
        )
        assert f.status == "ok" and 3 <= len(f.events) < 20, (f.status, len(f.events))
        assert [k for _, k, _ in f.events[:3]] == ["taut"] * 3
        assert not any(k in ("liftoff", "landing") for _, k, _ in f.events)
        Y = np.array(f.y)
        d = np.linalg.norm(Y[:, : 3 * n].reshape(-1, n, 3) - Y[:, None, 18:21], axis=2)
        assert d.max() <= 1.0 + 1e-9
