"""The team's cables and surface (models/team_contact.py, docs/team.md): against the
single-vehicle contact for n = 1, a direct KKT solve, statics, and the impulse's
properties (momentum, energy, no stretching) on random states."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slungload.models import contact
from slungload.models import team_contact as tc

G = 9.81


def _unit(rng):
    v = rng.normal(size=3)
    v /= np.linalg.norm(v)
    return v


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(
    "taut,ground,qground", [(1, 0, 0), (1, 1, 0), (1, 0, 1), (0, 1, 0), (1, 1, 1)]
)
def test_one_vehicle_is_the_single_vehicle_contact(seed, taut, ground, qground) -> None:
    rng = np.random.default_rng(seed)
    mQ, mL = 0.65, 0.2
    rL = rng.normal(size=3)
    q = _unit(rng)
    rQ = rL + 1.3 * q
    vQ, vL = rng.normal(size=3), rng.normal(size=3)
    FQ, FL = rng.normal(size=3) * 5, np.array([0.1, -0.2, -mL * G])
    want = contact.constrained_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground)
    aQ, aL, T, N, NQ = tc.team_accelerations(
        FQ[None], FL, np.array([mQ]), mL, rQ[None], vQ[None], rL, vL,
        np.array([bool(taut)]), bool(ground), np.array([bool(qground)]),
    )  # fmt: skip
    np.testing.assert_allclose(aQ[0], want[0], rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(aL, want[1], rtol=1e-11, atol=1e-11)
    assert T[0] == pytest.approx(want[2], rel=1e-11, abs=1e-11)
    assert N == pytest.approx(want[3], rel=1e-11, abs=1e-11)
    assert NQ[0] == pytest.approx(want[4], rel=1e-11, abs=1e-11)


def _kernel_jerk(vQ, vL, q, mQ, mL, ground, qground, vrest):
    """The single-vehicle kernel's decision (simulation.kernel, the taut event)."""
    holds = ground and q[2] < 0.0
    qholds = qground and q[2] > 0.0
    J, vQn, vLn = contact.cable_impulse(vQ, vL, q, mQ, mL, holds, qholds)
    if (ground and not holds and vLn[2] < vrest) or (qground and not qholds and vQn[2] < vrest):
        holds = ground and (holds or vLn[2] < vrest)
        qholds = qground and (qholds or vQn[2] < vrest)
        J, vQn, vLn = contact.cable_impulse(vQ, vL, q, mQ, mL, holds, qholds)
    return J, vQn, vLn


@pytest.mark.parametrize("seed", range(40))
def test_one_vehicles_jerk_is_the_single_vehicle_jerk(seed) -> None:
    rng = np.random.default_rng(100 + seed)
    mQ, mL, vrest = 0.65, 0.2, 0.05
    q = _unit(rng)
    ground, qground = bool(seed % 2), bool(seed % 3 == 0)
    vQ = rng.normal(size=3) + 2.0 * q  # separating: the cable jerks
    vL = rng.normal(size=3) * 0.3
    if ground:
        vL[2] = 0.0
    if qground:
        vQ[2] = 0.0
    if (vQ - vL) @ q <= 0:
        vQ += 3.0 * q
        if qground:
            vQ[2] = 0.0
    J, vQn, vLn = _kernel_jerk(vQ, vL, q, mQ, mL, ground, qground, vrest)
    vQa, vLa, Ja, _ = tc.team_impulse(
        vQ[None], vL, q[None], np.array([True]), np.array([mQ]), mL, ground,
        np.array([qground]), vrest,
    )  # fmt: skip
    np.testing.assert_allclose(vQa[0], vQn, atol=1e-9)
    np.testing.assert_allclose(vLa, vLn, atol=1e-9)
    assert Ja[0] == pytest.approx(J, rel=1e-8, abs=1e-9)


def test_tensions_match_a_direct_kkt_solve() -> None:
    """The Schur complement (A λ = c - J M⁻¹ F) against the augmented system
    [[M, -Jᵀ], [J, 0]] [a; λ] = [F; c] solved whole."""
    rng = np.random.default_rng(3)
    n = 4
    mQ, mL = rng.uniform(0.4, 1.0, n), 0.3
    rL, vL = rng.normal(size=3), rng.normal(size=3) * 0.2
    q = np.array([_unit(rng) for _ in range(n)])
    q[:, 2] = np.abs(q[:, 2]) + 0.3
    q /= np.linalg.norm(q, axis=1)[:, None]
    rQ = rL + 1.1 * q
    vQ = rng.normal(size=(n, 3)) * 0.3
    FQ, FL = rng.normal(size=(n, 3)) * 3 + [0, 0, 8], np.array([0.0, 0.0, -mL * G])
    taut = np.array([True, True, False, True])
    aQ, aL, T, N, _ = tc.team_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, True)
    _, qq, _, w = tc.cable_directions(rQ, vQ, rL, vL)
    con = tc.constraint_rows(qq, taut, True, np.zeros(n, bool))
    m = con.J.shape[0]
    M = np.diag(np.concatenate([np.repeat(mQ, 3), np.full(3, mL)]))
    K = np.block([[M, -con.J.T], [con.J, np.zeros((m, m))]])
    c = np.array([w[i] if k == "cable" else 0.0 for k, i in con.kind])
    sol = np.linalg.solve(K, np.concatenate([FQ.ravel(), FL, c]))
    np.testing.assert_allclose(np.concatenate([aQ.ravel(), aL]), sol[: 3 * (n + 1)], atol=1e-10)
    np.testing.assert_allclose([T[0], T[1], T[3], N], sol[3 * (n + 1) :], atol=1e-10)
    assert T[2] == 0.0


def test_three_cables_hold_a_hanging_load_in_equal_shares_and_a_pushing_one_goes_slack() -> None:
    mQ, mL, L, angle = np.full(3, 0.65), 0.3, 1.0, 0.5
    rL, vL = np.zeros(3), np.zeros(3)
    az = np.arange(3) * 2 * np.pi / 3
    q = np.stack(
        [np.sin(angle) * np.cos(az), np.sin(angle) * np.sin(az), np.full(3, np.cos(angle))], 1
    )
    rQ, vQ = L * q, np.zeros((3, 3))
    # each quadrotor's thrust holds its own weight and pulls its share of the load along
    # its cable: with gravity, the external force left is that pull
    share = mL * G / (3 * np.cos(angle))
    FQ = share * q
    FL = np.array([0.0, 0.0, -mL * G])
    aQ, aL, T, _, _ = tc.team_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, np.ones(3, bool))
    np.testing.assert_allclose(T, share, rtol=1e-12)
    np.testing.assert_allclose(aL, 0.0, atol=1e-12)
    np.testing.assert_allclose(aQ, 0.0, atol=1e-12)
    # quadrotor 0 dives at the load: its cable would have to push (T < 0) ...
    FQd = FQ.copy()
    FQd[0] -= 30.0 * q[0]
    _, _, Td, _, _ = tc.team_accelerations(FQd, FL, mQ, mL, rQ, vQ, rL, vL, np.ones(3, bool))
    assert Td[0] < 0.0
    # ... so it goes slack, and the other two carry the load
    taut = np.array([False, True, True])
    _, aL2, T2, _, _ = tc.team_accelerations(FQd, FL, mQ, mL, rQ, vQ, rL, vL, taut)
    assert T2[0] == 0.0 and (T2[1:] > 0.0).all()
    np.testing.assert_allclose(mL * aL2, FL + (T2[:, None] * q).sum(axis=0), atol=1e-12)


@st.composite
def jerks(draw):
    n = draw(st.integers(1, 6))
    seed = draw(st.integers(0, 2**32 - 1))
    ground = draw(st.booleans())
    rng = np.random.default_rng(seed)
    q = np.array([_unit(rng) for _ in range(n)])
    if ground:
        q[:, 2] = np.abs(q[:, 2])  # quadrotors above a resting load
    at_length = rng.random(n) < 0.7
    at_length[rng.integers(n)] = True
    vQ = rng.normal(size=(n, 3)) * 2
    vL = rng.normal(size=3)
    if ground:
        vL[2] = 0.0
    mQ = rng.uniform(0.3, 2.0, n)
    mL = float(rng.uniform(0.05, 2.0))
    return vQ, vL, q, at_length, mQ, mL, ground


@settings(max_examples=300, deadline=None)
@given(jerks())
def test_the_simultaneous_impulse_is_inelastic_momentum_conserving_and_leaves_no_stretch(c):
    vQ, vL, q, at_length, mQ, mL, ground = c
    vQa, vLa, J, info = tc.team_impulse(vQ, vL, q, at_length, mQ, mL, ground)
    e0 = 0.5 * (mQ * (vQ**2).sum(1)).sum() + 0.5 * mL * vL @ vL
    e1 = 0.5 * (mQ * (vQa**2).sum(1)).sum() + 0.5 * mL * vLa @ vLa
    assert e1 <= e0 * (1 + 1e-12) + 1e-12  # never adds energy
    ddot = ((vQa - vLa) * q).sum(1)
    scale = 1.0 + np.abs(vQ).max() + np.abs(vL).max()
    assert (ddot[at_length] <= 1e-9 * scale).all()  # no cable stretching
    assert (J >= 0).all() and (J[~at_length] == 0).all()
    assert (np.abs(J * ddot) <= 1e-8 * scale * (1 + J)).all()  # complementarity
    # each quadrotor moves only along its cable (it is in the air)
    for i in range(len(mQ)):
        dv = vQa[i] - vQ[i]
        assert np.linalg.norm(np.cross(dv, q[i])) <= 1e-9 * scale
        np.testing.assert_allclose(mQ[i] * dv, -J[i] * q[i], atol=1e-9 * scale)
    p0 = (mQ[:, None] * vQ).sum(0) + mL * vL
    p1 = (mQ[:, None] * vQa).sum(0) + mL * vLa
    if ground:  # the surface acts only vertically: horizontal momentum is kept
        np.testing.assert_allclose(p1[:2], p0[:2], atol=1e-9 * scale)
        assert vLa[2] >= -1e-12
    else:
        np.testing.assert_allclose(p1, p0, atol=1e-9 * scale)


@settings(max_examples=100, deadline=None)
@given(jerks())
def test_the_projection_restores_the_constraints_and_keeps_the_momentum(c):
    vQ, vL, q, taut, mQ, mL, ground = c
    rng = np.random.default_rng(int(vQ.size))
    L = rng.uniform(0.5, 1.5, len(mQ))
    rL = np.array([0.1, -0.2, 1e-7 if ground else 0.5])
    rQ = rL + (L * (1.0 + rng.uniform(-1e-6, 1e-6, len(mQ))))[:, None] * q  # a small drift
    rQ2, vQ2, rL2, vL2 = tc.project_constraints(rQ, vQ, rL, vL, mQ, mL, L, taut, ground, 0.0)
    d, qq, ddot, _ = tc.cable_directions(rQ2, vQ2, rL2, vL2)
    np.testing.assert_allclose(d[taut], L[taut], atol=1e-11)
    np.testing.assert_allclose(ddot[taut], 0.0, atol=1e-9 * (1 + np.abs(vQ).max()))
    if ground:
        assert abs(rL2[2]) < 1e-12 and abs(vL2[2]) < 1e-12
    p0 = (mQ[:, None] * vQ).sum(0) + mL * vL
    p1 = (mQ[:, None] * vQ2).sum(0) + mL * vL2
    k = 2 if ground else 3  # the surface acts vertically
    np.testing.assert_allclose(p1[:k], p0[:k], atol=1e-9 * (1 + np.abs(p0).max()))
    e0 = 0.5 * (mQ * (vQ**2).sum(1)).sum() + 0.5 * mL * vL @ vL
    e1 = 0.5 * (mQ * (vQ2**2).sum(1)).sum() + 0.5 * mL * vL2 @ vL2
    assert e1 <= e0 * (1 + 1e-12) + 1e-12


def _nnls_impulse(v, Minv, J):
    """The least-energy impulse as the non-negative least-squares problem
    ``min |M^-½ Jᵀ Λ + M^½ v|`` over the coordinates that move (scipy's nnls), the
    independent check of the compiled active-set solution."""
    from scipy.optimize import nnls

    if J.shape[0] == 0:
        return np.zeros(0), v.copy()
    root = np.sqrt(Minv)
    C = (J * root).T
    with np.errstate(divide="ignore", invalid="ignore"):
        b = -np.where(Minv > 0.0, v / root, 0.0)
    lam, _ = nnls(C, b, maxiter=50 * max(1, J.shape[0]))
    return lam, v + Minv * (J.T @ lam)


@settings(max_examples=300, deadline=None)
@given(jerks(), st.floats(0.0, 0.5))
def test_the_compiled_impulse_is_the_least_squares_one(c, resting_speed):
    """The compiled active-set solution of the impulse (and of its second solve, with a
    body held on the surface) gives scipy's non-negative least squares' velocities."""
    vQ, vL, q, at_length, mQ, mL, ground = c
    vQa, vLa, J, info = tc.team_impulse(
        vQ, vL, q, at_length, mQ, mL, ground, resting_speed=resting_speed
    )
    n = len(mQ)
    v = np.concatenate([vQ.ravel(), vL])
    Minv = np.concatenate([np.repeat(1.0 / mQ, 3), np.full(3, 1.0 / mL)])
    con = tc.constraint_rows(q, at_length, ground, np.zeros(n, bool))
    lam, vp = _nnls_impulse(v, Minv, con.J)
    if ground and 0.0 < vp[3 * n + 2] < resting_speed:  # held: its row out, its speed kept
        assert info["held"] == ["load"]
        Minv[3 * n + 2] = 0.0
        lam, vp = _nnls_impulse(v, Minv, con.J[[k != "load" for k, _ in con.kind]])
    else:
        assert info["held"] == []
    scale = 1.0 + np.abs(v).max()
    np.testing.assert_allclose(np.r_[vQa.ravel(), vLa], vp, atol=1e-9 * scale)
