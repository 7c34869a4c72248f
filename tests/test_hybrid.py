"""The hybrid integrator: constraints, events, the surface, conservation."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import hanging_state

from slungload import fly
from slungload.models import layout as ly


def cable_length(ts):
    return np.sqrt(sum((ts[f"{a}_Q"] - ts[f"{a}_L"]) ** 2 for a in "xyz"))


def test_taut_constraint_drift_is_tiny_without_projection_and_nil_with_it(paper_mission):
    m_free = paper_mission.with_updates({"integration.project_constraint": False})
    drift, speed = {}, {}
    for name, m in (("free", m_free), ("projected", paper_mission)):
        r = fly(m)
        assert r.ok
        ts = r.timeseries()
        taut = ts["mode"] == 1
        assert taut.sum() > 10000
        drift[name] = np.max(np.abs(cable_length(ts)[taut] - m.cable.length))
        # the relative speed along the cable stays zero too (d' = 0)
        d = np.column_stack([ts[f"{a}_Q"] - ts[f"{a}_L"] for a in "xyz"])[taut]
        v = np.column_stack([ts[f"v{a}_Q"] - ts[f"v{a}_L"] for a in "xyz"])[taut]
        speed[name] = np.max(np.abs(np.sum(d * v, axis=1) / np.linalg.norm(d, axis=1)))
    assert drift["free"] < 1e-8, drift  # RK4 truncation alone, 20 s at 1 kHz
    assert drift["projected"] < 1e-13, drift
    assert speed["free"] < 1e-6 and speed["projected"] < 1e-12, speed
    assert drift["free"] > drift["projected"]


def free_fall_energy(ts, m):
    mQ, mL, g = m.quadrotor.mass, m.load.mass, m.environment.gravity
    ke = 0.5 * mQ * sum(ts[f"v{a}_Q"] ** 2 for a in "xyz") + 0.5 * mL * sum(
        ts[f"v{a}_L"] ** 2 for a in "xyz"
    )
    return ke + g * (mQ * ts["z_Q"] + mL * ts["z_L"])


def test_thrust_cut_in_taut_mode_leaves_a_free_falling_pair_that_conserves_energy(paper_mission):
    """No thrust: tension is internal, so energy and horizontal momentum are conserved,
    and the tension is only the centripetal part m_Q m_L/(m_Q+m_L) L|q̇|²."""
    m = paper_mission.with_updates(
        {"quadrotor.rotor_speed_min": 0.0, "transport.duration": 0.5, "surface.height": -50.0}
    )
    x0, f0 = hanging_state(
        rL=(0, 0, 10.0), q=(0.3, 0.0, 1.0), vL=(0.4, -0.2, 0.0), omega_L=(0.0, 1.5, 0.5)
    )
    r = fly(m, initial_state=(x0, f0), controller="cut")
    assert r.ok
    ts = r.timeseries()
    assert np.all(ts["mode"] == 1)  # centripetal tension keeps it taut
    E = free_fall_energy(ts, m)
    assert np.max(np.abs(E - E[0])) < 1e-9 * abs(E[0])
    mQ, mL = m.quadrotor.mass, m.load.mass
    for a in "xy":
        p = mQ * ts[f"v{a}_Q"] + mL * ts[f"v{a}_L"]
        assert np.max(np.abs(p - p[0])) < 1e-12
    L = m.cable.length
    rel2 = sum((ts[f"v{a}_Q"] - ts[f"v{a}_L"]) ** 2 for a in "xyz")
    np.testing.assert_allclose(ts["tension"], mQ * mL / (mQ + mL) * rel2 / L, rtol=1e-9)


def test_thrust_cut_makes_the_cable_go_slack(paper_mission):
    """Hanging at rest, rotors cut: the pair falls with zero tension; the load hits the
    surface, stops (inelastic), and the falling quadrotor leaves the cable slack."""
    m = paper_mission.with_updates({"quadrotor.rotor_speed_min": 0.0, "transport.duration": 0.6})
    x0, f0 = hanging_state(rL=(0, 0, 0.3))
    r = fly(m, initial_state=(x0, f0), controller="cut")
    ts = r.timeseries()
    kinds = [e.kind for e in r.events]
    assert "landing" in kinds
    assert ts["mode"][-1] == 0, kinds  # slack at the end
    assert np.max(np.abs(ts["tension"][ts["mode"] == 1])) < 1e-9  # free fall: no load on the cable
    assert cable_length(ts)[-1] < m.cable.length - 0.1
    # a landing slackens the cable without a tension event: still a slack episode
    assert "slack" not in kinds
    assert r.metrics()["transport"]["slack_episodes"] >= 1
    assert r.metrics()["transport"]["landings"] == kinds.count("landing")


def test_load_never_sinks_into_the_surface_and_lands_inelastically(paper_mission):
    # (the tumbling pair's quadrotor hits the surface too: no crash at any speed here,
    # the test is about the load's contact)
    m = paper_mission.with_updates(
        {
            "quadrotor.rotor_speed_min": 0.0,
            "transport.duration": 1.5,
            "integration.crash_speed": 100.0,
        }
    )
    x0, f0 = hanging_state(
        rL=(0, 0, 0.8), q=(0.5, 0.0, 1.0), vL=(1.0, 0.0, 1.0), omega_L=(0, 2.0, 0)
    )
    r = fly(m, initial_state=(x0, f0), controller="cut")
    ts = r.timeseries()
    assert np.min(ts["z_L"]) >= m.surface.height - 1e-12
    on = ts["load_on_ground"] == 1
    assert on.any()
    assert np.all(ts["vz_L"][on] == 0.0)
    landing = [e for e in r.events if e.kind == "landing"]
    assert landing and all(e.energy_lost >= 0.0 for e in landing)
    assert r.ok


def test_paper_mission_keeps_load_on_or_above_the_surface(paper_flight, paper_mission):
    ts = paper_flight.timeseries()
    assert np.min(ts["z_L"]) >= paper_mission.surface.height - 1e-12
    ground = ts["load_on_ground"] == 1
    assert np.all(ts["z_L"][ground] == paper_mission.surface.height)


def test_events_are_located_inside_steps_and_logged_twice(paper_flight, paper_mission):
    ts = paper_flight.timeseries()
    t = ts["t"]
    assert np.all(np.diff(t) >= 0)
    assert np.max(np.diff(t)) <= paper_mission.integration.control_period + 1e-9
    for e in paper_flight.events:
        assert np.sum(t == e.t) >= 2  # a row before and after each event
    assert abs(t[-1] - (paper_flight.t_switch + paper_mission.transport.duration)) < 1e-9


def test_slack_to_taut_guard_is_located_to_the_tolerance(paper_mission):
    """The load lies elsewhere than planned: the cable jerks taut mid-path, at |r_Q - r_L| = L."""
    m = paper_mission.with_updates({"pull.duration": 4.0})
    from slungload.simulation.packing import initial_state

    x0, f0 = initial_state(m)
    x0[ly.RL : ly.RL + 3] = [0.0, 0.3, 0.0]
    r = fly(m, initial_state=(x0, f0))
    taut = [e for e in r.events if e.kind == "taut"]
    assert len(taut) >= 1
    ts = r.timeseries()
    i = np.flatnonzero(ts["t"] == taut[0].t)
    d = cable_length(ts)[i]
    assert np.all(np.abs(d - m.cable.length) < 1e-9)
    assert taut[0].speed_along_cable > 0
    assert taut[0].t < 4.0  # overshoot: the quad would rise 1 m above the load
    # the jerk is perfectly inelastic along the cable (eqs. 9-10): the rows before and
    # after it keep the momentum, lose the relative speed along q and the energy
    # (1/2) mu v^2, mu = mQ mL / (mQ + mL), which the event records
    before, after = i[0], i[1]
    mQ, mL = m.quadrotor.mass, m.load.mass
    vQ = np.column_stack([ts[f"v{a}_Q"] for a in "xyz"])
    vL = np.column_stack([ts[f"v{a}_L"] for a in "xyz"])
    rQ = np.column_stack([ts[f"{a}_Q"] for a in "xyz"])
    rL = np.column_stack([ts[f"{a}_L"] for a in "xyz"])
    q = (rQ[after] - rL[after]) / np.linalg.norm(rQ[after] - rL[after])
    np.testing.assert_allclose(
        mQ * vQ[after] + mL * vL[after], mQ * vQ[before] + mL * vL[before], atol=1e-12
    )
    assert abs(np.dot(vQ[after] - vL[after], q)) < 1e-12
    v_rel = np.dot(vQ[before] - vL[before], q)
    assert v_rel == pytest.approx(taut[0].speed_along_cable, rel=1e-12)

    def ke(k):
        return 0.5 * mQ * vQ[k] @ vQ[k] + 0.5 * mL * vL[k] @ vL[k]

    assert taut[0].energy_lost == pytest.approx(ke(before) - ke(after), rel=1e-9)
    assert taut[0].energy_lost == pytest.approx(0.5 * mQ * mL / (mQ + mL) * v_rel**2, rel=1e-9)


def test_chattering_guard_stops_the_run_with_a_status(paper_mission):
    m = paper_mission.with_updates(
        {"integration.chatter_max_events": 2, "integration.chatter_window": 1.0}
    )
    r = fly(m)
    assert r.status == "chattering"
    assert "chattering at t = 8" in r.failure_report()


def test_divergence_stops_with_a_report_not_nans(paper_mission):
    # a far too stiff load loop held over 50 ms periods: the oscillation grows until a
    # position leaves the 5 m box (it does not crash first)
    m = paper_mission.with_updates(
        {
            "gains.transport.k_p": 1e6,
            "integration.control_period": 0.05,
            "integration.divergence_limit": 5.0,
        }
    )
    r = fly(m)
    assert r.status == "diverged"
    ts = r.timeseries()
    state = np.column_stack([ts[k] for k in ("x_Q", "y_Q", "z_Q", "x_L", "y_L", "z_L")])
    assert np.isfinite(state).all()
    assert np.max(np.abs(state[-1])) > 5.0 and np.max(np.abs(state[:-2])) <= 5.0
    rep = r.failure_report()
    assert f"diverged at t = {r.t_final:.6f} s in the transport phase" in rep
    assert "a position left integration.divergence_limit = 5 m" in rep and "nan" not in rep


def test_slow_model_flies_the_commanded_thrust_vector(paper_mission):
    r = fly(paper_mission, model="slow")
    assert r.ok
    ts = r.timeseries()
    # no attitude dynamics: R stays identity
    assert np.all(ts["R22"] == 1.0)
    tr = ts["phase"] == 1
    err = np.sqrt(sum((ts[f"{a}_L"] - ts[f"{a}_Ld"]) ** 2 for a in "xyz"))[tr]
    assert np.nanmax(err) < 1e-4  # held input over 1 ms periods: a few micrometres
