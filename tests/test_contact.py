"""Cable and surface physics against first principles (eqs. 5, 6, 9, 10)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from slungload.config import default_mission
from slungload.models import layout as ly
from slungload.models.contact import (
    cable_impulse,
    constrained_accelerations,
    kinetic_energy,
    project_taut,
)
from slungload.models.design import allocate, rotor_wrench
from slungload.models.plant import rhs
from slungload.simulation.packing import physical_parameters

vec = st.lists(st.floats(-5, 5, allow_nan=False), min_size=3, max_size=3).map(np.array)
mass = st.floats(0.01, 5.0)


def unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 1e-6 else np.array([0.0, 0.0, 1.0])


@settings(max_examples=200, deadline=None)
@given(vQ=vec, vL=vec, qv=vec, mQ=mass, mL=mass)
# a cable at the boundary: d' is +2e-255 in the code's sums and -6e-17 in the test's
@example(
    vQ=np.array([0.875, 0.0, 1.0]),
    vL=np.array([0.0, 0.875, 0.0]),
    qv=np.array([1.0, 1.0, 5.5642614553166245e-255]),
    mQ=1.0,
    mL=1.0,
)
def test_collision_keeps_momentum_and_cross_components_and_never_adds_energy(vQ, vL, qv, mQ, mL):
    q = unit(qv)
    J, vQn, vLn = cable_impulse(vQ, vL, q, mQ, mL, False)
    ddot = (vQ - vL) @ q
    # total momentum kept (the jerk is internal), so in particular along the cable
    np.testing.assert_allclose(mQ * vQn + mL * vLn, mQ * vQ + mL * vL, atol=1e-12)
    # components across the cable unchanged (eq. 10)
    perp = np.eye(3) - np.outer(q, q)
    np.testing.assert_allclose(perp @ vQn, perp @ vQ, atol=1e-12)
    np.testing.assert_allclose(perp @ vLn, perp @ vL, atol=1e-12)
    e0 = kinetic_energy(vQ, vL, mQ, mL)
    e1 = kinetic_energy(vQn, vLn, mQ, mL)
    assert e1 <= e0 + 1e-12
    if abs(ddot) < 1e-12:
        # at the boundary the sign of d' is rounding: either branch, with no real impulse
        assert abs(J) < 1e-12
    elif ddot > 0:
        # eq. 9: both end with the common speed v' along the cable
        v_common = (mQ * vQ + mL * vL) @ q / (mQ + mL)
        assert abs(vQn @ q - v_common) < 1e-12
        assert abs(vLn @ q - v_common) < 1e-12
        # energy lost is exactly the relative kinetic energy along the cable
        mu = mQ * mL / (mQ + mL)
        assert abs((e0 - e1) - 0.5 * mu * ddot**2) < 1e-10 * max(1.0, e0)
    else:
        assert J == 0.0  # a cable closing up does not push
        np.testing.assert_array_equal(vQn, vQ)


@settings(max_examples=100, deadline=None)
@given(vQ=vec, vh=vec, qv=vec, mQ=mass, mL=mass)
def test_collision_with_surface_holding_load_keeps_it_on_the_surface(vQ, vh, qv, mQ, mL):
    q = unit(qv)
    vL = np.array([vh[0], vh[1], 0.0])
    J, vQn, vLn = cable_impulse(vQ, vL, q, mQ, mL, True)
    assert vLn[2] == 0.0
    assert kinetic_energy(vQn, vLn, mQ, mL) <= kinetic_energy(vQ, vL, mQ, mL) + 1e-12
    if J > 0:
        assert abs((vQn - vLn) @ q) < 1e-12  # the cable no longer stretches


@settings(max_examples=100, deadline=None)
@given(vQh=vec, vL=vec, qv=vec, mQ=mass, mL=mass)
def test_collision_with_the_quadrotor_held_by_the_surface_keeps_it_there(vQh, vL, qv, mQ, mL):
    q = unit(qv)
    vQ = np.array([vQh[0], vQh[1], 0.0])
    p0 = mQ * vQ + mL * vL
    J, vQn, vLn = cable_impulse(vQ, vL, q, mQ, mL, False, True)
    assert vQn[2] == 0.0
    assert kinetic_energy(vQn, vLn, mQ, mL) <= kinetic_energy(vQ, vL, mQ, mL) + 1e-12
    if J > 0:
        assert abs((vQn - vLn) @ q) < 1e-12  # the cable no longer stretches
        # the surface takes only a vertical impulse: the horizontal momentum is kept
        np.testing.assert_allclose((mQ * vQn + mL * vLn)[:2], p0[:2], atol=1e-12)


def newton_solve(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground=False, rub=None):
    """Accelerations and constraint forces from the full Newton-Euler/KKT system;
    ``rub``: a kinetic friction ``-rub N`` on the resting load (``rub = mu u``)."""
    r = rQ - rL
    d = np.linalg.norm(r)
    q = r / d
    rel = vQ - vL
    # unknowns: aQ (3), aL (3), T, N, N_Q
    A = np.zeros((9, 9))
    b = np.zeros(9)
    A[0:3, 0:3] = mQ * np.eye(3)
    A[0:3, 6] = q  # m_Q a_Q + T q - N_Q e3 = F_Q
    A[0:3, 8] = -np.array([0.0, 0.0, 1.0])
    b[0:3] = FQ
    A[3:6, 3:6] = mL * np.eye(3)
    A[3:6, 6] = -q  # m_L a_L - T q - N e3 = F_L
    A[3:6, 7] = -np.array([0.0, 0.0, 1.0]) + (0.0 if rub is None else rub)
    b[3:6] = FL
    if taut:  # d/dt² |r| = 0:  q·(a_Q - a_L) + (|ṙ|² - (ṙ·q)²)/d = 0
        A[6, 0:3] = q
        A[6, 3:6] = -q
        b[6] = -(rel @ rel - (rel @ q) ** 2) / d
    else:
        A[6, 6] = 1.0
    if ground:
        A[7, 5] = 1.0
    else:
        A[7, 7] = 1.0
    if qground:  # the quadrotor on its landing gear: z̈_Q = 0
        A[8, 2] = 1.0
    else:
        A[8, 8] = 1.0
    sol = np.linalg.solve(A, b)
    return sol[0:3], sol[3:6], sol[6], sol[7], sol[8]


@settings(max_examples=200, deadline=None)
@given(
    FQ=vec,
    FL=vec,
    mQ=mass,
    mL=mass,
    qv=vec,
    vQ=vec,
    vLh=vec,
    taut=st.booleans(),
    ground=st.booleans(),
    qground=st.booleans(),
    L=st.floats(0.2, 3.0),
)
def test_tension_and_normal_force_match_a_direct_newton_solve(
    FQ, FL, mQ, mL, qv, vQ, vLh, taut, ground, qground, L
):
    q = unit(qv)
    if ground and qground:  # both on the surface: the cable lies along it
        q = unit(np.array([q[0], q[1], 0.0]) if abs(q[2]) < 0.999 else np.array([1.0, 0, 0]))
    elif qground and q[2] > 0:  # the quadrotor on the surface, the load above it
        q = -q
    rL = np.array([0.3, -0.2, 0.0])
    rQ = rL + L * q
    vL = vLh.copy()
    if ground:
        vL[2] = 0.0
    if qground:
        vQ = vQ.copy()
        vQ[2] = 0.0
    if taut:  # consistent with the velocity constraint of eq. 5, keeping a resting
        # body's vertical speed at zero (with both at rest, q is horizontal)
        rel = (vQ - vL) @ q
        if qground and not ground:
            vL = vL + rel * q
        else:
            vQ = vQ - rel * q
    aQ, aL, T, N, NQ = constrained_accelerations(
        FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground
    )
    aQ2, aL2, T2, N2, NQ2 = newton_solve(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground)
    scale = 1.0 + np.abs(FQ).max() + np.abs(FL).max() + (vQ @ vQ + vL @ vL) * (mQ + mL)
    assert abs(T - T2) < 1e-9 * scale
    assert abs(N - N2) < 1e-9 * scale
    assert abs(NQ - NQ2) < 1e-9 * scale
    np.testing.assert_allclose(aQ, aQ2, atol=1e-9 * scale / mQ)
    np.testing.assert_allclose(aL, aL2, atol=1e-9 * scale / mL)


@pytest.mark.slow
@settings(max_examples=100, deadline=None)
@given(qv=vec, om=vec, w=st.lists(st.floats(50, 340), min_size=4, max_size=4))
def test_design_model_obeys_corrected_eq6_and_tension(qv, om, w):
    """(m_L+m_Q)(r̈_L + g e3) = (U q·q_z + m_Q L|q̇|²) q and T = m_L(...)/(m_Q+m_L)."""
    m = default_mission()
    P = physical_parameters(m)
    q = unit(qv)
    if q[2] < 0:
        q = -q
    L, mQ, mL, g = P[ly.P_LEN], P[ly.P_MQ], P[ly.P_ML], P[ly.P_G]
    x = np.zeros(ly.NX)
    x[ly.RL + 2] = 0.5
    x[ly.RQ : ly.RQ + 3] = x[ly.RL : ly.RL + 3] + L * q
    omp = om - (om @ q) * q
    qdot = np.cross(omp, q)
    x[ly.VQ : ly.VQ + 3] = L * qdot
    R = np.linalg.qr(np.array([[1, 0.1, 0.2], [0.0, 1, 0.3], [0.1, 0.0, 1]]))[0]
    R = R * np.sign(np.linalg.det(R))
    x[ly.ROT : ly.ROT + 9] = R.ravel()
    wv = np.array(w)
    dx = np.empty(ly.NX)
    T, N, NQ = rhs(x, wv, np.zeros(ly.NU), P, ly.MODEL_DESIGN, 1, 0, dx, np.zeros(3), np.ones(4))
    assert NQ == 0.0  # the quadrotor is in the air
    U, _ = rotor_wrench(wv, P)
    qz = R[:, 2]
    s = U * (q @ qz) + mQ * L * (qdot @ qdot)
    aL = dx[ly.VL : ly.VL + 3]
    np.testing.assert_allclose((mL + mQ) * (aL + [0, 0, g]), s * q, atol=1e-9)
    assert abs(T - mL * s / (mQ + mL)) < 1e-9
    # eq. 7: m_Q L ω̇_L = U q_L × q_z
    aQ = dx[ly.VQ : ly.VQ + 3]
    qddot = (aQ - aL) / L
    np.testing.assert_allclose(mQ * L * np.cross(q, qddot), U * np.cross(q, qz), atol=1e-9)


def test_allocation_inverts_eq1_and_roll_torque_has_the_paper_signs():
    P = physical_parameters(default_mission())
    U, tau = 7.0, np.array([0.05, -0.03, 0.004])
    w, sat = allocate(U, tau, P)
    assert not sat
    U2, tau2 = rotor_wrench(w, P)
    assert abs(U2 - U) < 1e-12
    np.testing.assert_allclose(tau2, tau, atol=1e-14)
    # eq. 1: rotor 1 faster than rotor 3 gives +x torque; 2 faster than 4 gives +y;
    # rotors 2 and 4 faster give +z (rotors 1, 3 spin about +z, their drag acts -z)
    base = np.full(4, 230.0)
    assert rotor_wrench(base + [5, 0, -5, 0], P)[1][0] > 0
    assert rotor_wrench(base + [0, 5, 0, -5], P)[1][1] > 0
    assert rotor_wrench(base + [-5, 5, -5, 5], P)[1][2] > 0


def test_allocation_clips_to_rotor_limits():
    P = physical_parameters(default_mission())
    w, sat = allocate(100.0, np.zeros(3), P)
    assert sat and np.all(w == P[ly.P_WMAX])
    w, sat = allocate(0.0, np.zeros(3), P)
    assert sat and np.all(w == P[ly.P_WMIN])


@settings(max_examples=100, deadline=None)
@given(
    qv=vec,
    vQ=vec,
    vL=vec,
    dL=st.floats(-0.01, 0.01),
    mQ=mass,
    mL=mass,
    ground=st.booleans(),
    qground=st.booleans(),
)
def test_projection_restores_the_constraint_and_keeps_momentum(
    qv, vQ, vL, dL, mQ, mL, ground, qground
):
    q = unit(qv)
    if ground and qground:
        q = unit(np.array([q[0], q[1], 0.0]) if abs(q[2]) < 0.999 else np.array([1.0, 0, 0]))
    elif qground and q[2] > 0:
        q = -q
    L = 1.0
    rL = np.array([0.0, 0.0, 0.0])
    rQ = rL + (L + dL) * q
    if ground:
        vL = vL.copy()
        vL[2] = 0.0
    if qground:
        vQ = vQ.copy()
        vQ[2] = 0.0
    if ground and qground:
        vL[:] = vQ  # (both resting and the cable along the surface: a horizontal state)
    p0 = mQ * vQ + mL * vL
    c0 = mQ * rQ + mL * rL
    zQ0 = rQ[2]
    rQ, vQ, rL, vL = rQ.copy(), vQ.copy(), rL.copy(), vL.copy()
    project_taut(rQ, vQ, rL, vL, mQ, mL, L, ground, qground)
    qn = (rQ - rL) / np.linalg.norm(rQ - rL)
    assert abs(np.linalg.norm(rQ - rL) - L) < 1e-12
    assert abs((vQ - vL) @ qn) < 1e-9 * (1 + np.abs(p0).max())
    if ground == qground:
        np.testing.assert_allclose(mQ * vQ + mL * vL, p0, atol=1e-12)
        np.testing.assert_allclose(mQ * rQ + mL * rL, c0, atol=1e-12)
    if ground:
        assert abs(vL[2]) < 1e-15 and abs(rL[2]) < 1e-15
    if qground:
        assert abs(vQ[2]) < 1e-15 and abs(rQ[2] - zQ0) < 1e-15


def newton_solve_friction(FQ, FL, DL, mu, mQ, mL, rQ, vQ, rL, vL, taut, qground=False):
    """The resting load under the wind's drag ``DL``: static friction holds its
    horizontal part if it can (``|D_h| <= mu N``), else kinetic friction ``mu N``
    opposes it; the constrained Newton-Euler system solved directly in each case."""
    Dz = np.array([0.0, 0.0, DL[2]])
    stuck = newton_solve(FQ, FL + Dz, mQ, mL, rQ, vQ, rL, vL, taut, True, qground)
    dh = np.hypot(DL[0], DL[1])
    if dh <= mu * stuck[3]:
        return stuck
    u = np.array([DL[0], DL[1], 0.0]) / dh
    # friction -mu N u is linear in the unknown N: a column of the system
    sol = newton_solve(FQ, FL + DL, mQ, mL, rQ, vQ, rL, vL, taut, True, qground, rub=mu * u)
    if sol[3] < 0.0:  # no normal force to rub with: the drag acts whole (lift-off guard)
        return newton_solve(FQ, FL + DL, mQ, mL, rQ, vQ, rL, vL, taut, True, qground)
    return sol


#: a resting load's state and forces, the wind's drag and the friction coefficient
RESTING_DRAG = {
    "FQ": vec,
    "DL": vec.map(lambda v: 0.2 * v),
    "mu": st.floats(0.0, 2.0),
    "mQ": mass,
    "mL": mass,
    "qv": vec,
    "vQ": vec,
}


@settings(max_examples=300, deadline=None)
@given(FL=vec, taut=st.booleans(), **RESTING_DRAG)
def test_resting_load_drag_against_a_direct_solve_with_coulomb_friction(
    FQ, FL, DL, mu, mQ, mL, qv, vQ, taut
):
    q = unit(qv)
    if q[2] < 0:
        q = -q
    rL = np.array([0.3, -0.2, 0.0])
    rQ = rL + 1.0 * q
    vL = np.zeros(3)
    if taut:
        vQ = vQ - (vQ @ q) * q
    aQ, aL, T, N, _ = constrained_accelerations(
        FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, True, False, DL, mu
    )
    aQ2, aL2, T2, N2, _ = newton_solve_friction(FQ, FL, DL, mu, mQ, mL, rQ, vQ, rL, vL, taut)
    scale = 1.0 + np.abs(FQ).max() + np.abs(FL).max() + (vQ @ vQ) * (mQ + mL)
    assert abs(T - T2) < 1e-9 * scale
    assert abs(N - N2) < 1e-9 * scale
    np.testing.assert_allclose(aL, aL2, atol=1e-9 * scale / mL)
    np.testing.assert_allclose(aQ, aQ2, atol=1e-9 * scale / mQ)


@settings(max_examples=200, deadline=None)
@given(FLh=vec, **RESTING_DRAG)
def test_at_zero_normal_force_the_resting_load_feels_what_a_flying_one_does(
    FQ, FLh, DL, mu, mQ, mL, qv, vQ
):
    """Lift-off (N reaches 0) and landing see the same forces: at the vertical load
    force where the resting load's N is zero, its accelerations, the tension and the
    quadrotor's equal those of the same state in the air (no chattering between them)."""
    q = unit(qv)
    if q[2] < 0.05:
        q = unit(np.array([q[0], q[1], 0.05 + abs(q[2])]))
    rL = np.array([0.0, 0.0, 0.0])
    rQ = rL + 1.0 * q
    vL = np.zeros(3)
    vQ = vQ - (vQ @ q) * q
    # N falls as F_Lz rises (piecewise affine: held, then sliding): find its zero
    from scipy.optimize import brentq

    def normal(fz):
        FL = np.array([FLh[0], FLh[1], fz])
        return constrained_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, 1, 1, 0, DL, mu)[3]

    fz = brentq(normal, -1e4, 1e4, xtol=1e-14, rtol=1e-15)
    FL = np.array([FLh[0], FLh[1], fz])
    g = constrained_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, 1, 1, 0, DL, mu)
    a = constrained_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, 1, 0, 0, DL, mu)
    scale = 1.0 + np.abs(FQ).max() + np.abs(FL).max() + (vQ @ vQ) * (mQ + mL)
    assert abs(g[3]) < 1e-9 * scale
    assert abs(g[2] - a[2]) < 1e-9 * scale
    np.testing.assert_allclose(g[1], a[1], atol=1e-9 * scale / mL)
    np.testing.assert_allclose(g[0], a[0], atol=1e-9 * scale / mQ)
