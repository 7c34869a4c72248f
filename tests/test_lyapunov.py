"""Both backstepping identities hold along simulated closed-loop trajectories.

Attitude (eq. 40, corrected eq. 38): on the design model, pull phase, started off the
reference. Cable direction (eq. 27, re-derived eq. 26): on the paper's slow model
(ideal attitude, Sec. 4.4), transport phase, started with a cable-direction error.
The controller is evaluated at every RK stage (``continuous_control``) so the closed
loop is the smooth ODE the identities are about; dV/dt is taken by central
differences of the logged V and compared with the right-hand side the law promises
(with the printed sign of eq. 38's first term, or the printed eq. 26, the residual is
orders of magnitude above the tolerance).
"""

from __future__ import annotations

import numpy as np
from conftest import hanging_state, rotation

from slungload import fly
from slungload.models import layout as ly
from slungload.simulation.packing import initial_state


def fd_check(ts, phase, V_key, rhs_key, dt):
    t = ts["t"]
    keep = (ts["phase"] == phase) & np.isfinite(ts[V_key])
    # drop duplicated event rows so the grid is uniform
    uniq = np.concatenate([[True], np.diff(t) > 0]) & np.concatenate([np.diff(t) > 0, [True]])
    idx = np.flatnonzero(keep & uniq)
    idx = idx[(idx > 1) & (idx < len(t) - 2)]
    ok = np.ones(len(idx), bool)
    for j in (-2, -1, 1, 2):
        ok &= np.abs(t[idx + j] - t[idx] - j * dt) < 1e-12
    idx = idx[ok]
    V = ts[V_key]
    # fourth-order central difference: its O(dt^4) error is far below the tolerance
    dV = (-V[idx + 2] + 8 * V[idx + 1] - 8 * V[idx - 1] + V[idx - 2]) / (12 * dt)
    rhs = ts[rhs_key][idx]
    return dV, rhs, V[idx]


def test_attitude_identity_eq40_on_the_design_model(paper_mission):
    m = paper_mission.with_updates(
        {"pull.duration": 3.0, "transport.duration": 0.2, "integration.continuous_control": True}
    )
    x0, f0 = initial_state(m)
    x0[ly.ROT : ly.ROT + 9] = rotation([1.0, -0.5, 0.3], 0.5).ravel()
    x0[ly.OMG : ly.OMG + 3] = [0.6, -0.4, 0.3]
    x0[ly.VQ : ly.VQ + 3] = [0.2, 0.1, 0.1]  # (leaving the surface: in the air)
    f0[ly.F_QGROUND] = 0
    r = fly(m, initial_state=(x0, f0))
    assert r.ok
    ts = r.timeseries()
    dV, rhs, V = fd_check(ts, 0, "V_psi_R", "Vdot_psi_R_rhs", m.integration.control_period)
    assert len(dV) > 2500
    assert V[0] > 0.1  # a real error to converge from
    err = np.abs(dV - rhs)
    assert np.max(err) < 1e-6 * np.max(np.abs(rhs)), np.max(err)
    assert np.all(rhs <= 0) and V[-1] < 1e-3 * V[0]  # and so V decays


def test_cable_direction_identity_eq27_on_the_slow_model(paper_mission):
    m = paper_mission.with_updates(
        {"transport.duration": 4.0, "integration.continuous_control": True}
    )
    x0, f0 = hanging_state(
        rL=(0.0, 0.0, 0.5), q=(0.35, -0.2, 1.0), vL=(0.1, 0.0, 0.2), omega_L=(0.4, 0.3, 0.0)
    )
    r = fly(m, model="slow", initial_state=(x0, f0))
    assert r.ok
    ts = r.timeseries()
    assert np.all(ts["mode"] == 1)
    dV, rhs, V = fd_check(ts, 1, "V_psi_L", "Vdot_psi_L_rhs", m.integration.control_period)
    assert len(dV) > 3500
    assert V[0] > 0.05
    err = np.abs(dV - rhs)
    assert np.max(err) < 1e-6 * np.max(np.abs(rhs)), np.max(err)
    assert V[-1] < 0.05 * V[0]
