"""Tests for slungload.geometry (hat/vee, errors on S2 and SO(3), eqs. 22-24, 34-36)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from slungload import geometry as g

SETTINGS = settings(max_examples=60, deadline=None)

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
vec3 = st.lists(finite, min_size=3, max_size=3).map(np.array)
seeds = st.integers(0, 2**31 - 1)


def _rot(seed: int) -> np.ndarray:
    return Rotation.random(random_state=seed).as_matrix()


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


@SETTINGS
@given(vec3, vec3)
def test_hat_is_cross_product(x, y):
    np.testing.assert_allclose(g.hat(x) @ y, np.cross(x, y), atol=1e-12)
    np.testing.assert_allclose(g.cross(x, y), np.cross(x, y), atol=1e-12)
    assert g.dot3(x, y) == pytest.approx(float(np.dot(x, y)), abs=1e-12)
    assert g.norm3(x) == pytest.approx(float(np.linalg.norm(x)), abs=1e-12)


@SETTINGS
@given(vec3)
def test_vee_inverts_hat(x):
    np.testing.assert_array_equal(g.vee(g.hat(x)), x)
    H = g.hat(x)
    np.testing.assert_array_equal(H, -H.T)


def test_vee_reads_documented_entries():
    M = np.arange(9.0).reshape(3, 3)
    np.testing.assert_array_equal(g.vee(M), [M[2, 1], M[0, 2], M[1, 0]])


@SETTINGS
@given(seeds, seeds)
def test_psi_R_and_e_R_norm_identity(s1, s2):
    R, Rd = _rot(s1), _rot(s2)
    angle = np.linalg.norm(Rotation.from_matrix(Rd.T @ R).as_rotvec())
    psi = g.psi_R(R, Rd)
    assert psi == pytest.approx(1.0 - np.cos(angle), abs=1e-12)
    assert -1e-12 <= psi <= 2.0 + 1e-12
    eR = g.e_R(R, Rd)
    assert eR @ eR == pytest.approx(psi * (2.0 - psi), abs=1e-12)
    assert g.rotation_error_angle(R, Rd) == pytest.approx(angle, abs=1e-9)


@SETTINGS
@given(seeds, seeds)
def test_e_R_is_sin_theta_axis(s1, s2):
    Rd = _rot(s1)
    rv = Rotation.random(random_state=s2).as_rotvec()  # angle in [0, pi]
    R = Rd @ expm(g.hat(rv))
    theta = np.linalg.norm(rv)
    n = rv / theta
    np.testing.assert_allclose(g.e_R(R, Rd), np.sin(theta) * n, atol=1e-12)
    # and it agrees with scipy's log map of the relative rotation
    rel = Rotation.from_matrix(Rd.T @ R).as_rotvec()
    np.testing.assert_allclose(
        g.e_R(R, Rd), np.sin(np.linalg.norm(rel)) * rel / np.linalg.norm(rel), atol=1e-9
    )


def test_rotation_error_angle_small_angles_precise():
    Rd = _rot(3)
    R = Rd @ expm(g.hat(np.array([1e-9, 0.0, 0.0])))
    assert g.rotation_error_angle(R, Rd) == pytest.approx(1e-9, rel=1e-6)


def _rotation_paths(seed: int):
    """R(t) = A exp(t hat(w)), Rd(t) = B exp(t hat(nu)): body rates w, nu exactly.

    Any instantaneous (R, Rd, Omega, Omega_d) is reached by such a pair, so first-order
    identities checked along these paths hold in general.
    """
    rng = np.random.default_rng(seed)
    A, B = _rot(seed), _rot(seed + 1)
    w, nu = rng.normal(size=3), rng.normal(size=3)

    def R(t):
        return A @ expm(t * g.hat(w))

    def Rd(t):
        return B @ expm(t * g.hat(nu))

    return R, Rd, w, nu


@SETTINGS
@given(st.integers(0, 10_000), st.floats(-1.0, 1.0))
def test_psi_R_dot_and_e_R_dot_by_finite_differences(seed, t):
    R, Rd, w, nu = _rotation_paths(seed)
    h = 1e-5
    eO = g.e_Omega(R(t), Rd(t), w, nu)
    psi_dot_fd = (g.psi_R(R(t + h), Rd(t + h)) - g.psi_R(R(t - h), Rd(t - h))) / (2 * h)
    assert g.dot3(g.e_R(R(t), Rd(t)), eO) == pytest.approx(psi_dot_fd, abs=1e-7)
    eR_dot_fd = (g.e_R(R(t + h), Rd(t + h)) - g.e_R(R(t - h), Rd(t - h))) / (2 * h)
    np.testing.assert_allclose(g.e_R_dot(R(t), Rd(t), eO), eR_dot_fd, atol=1e-7)


def test_e_Omega_zero_when_tracking():
    R, _, w, _ = _rotation_paths(7)
    np.testing.assert_allclose(g.e_Omega(R(0.3), R(0.3), w, w), 0.0, atol=1e-14)


@SETTINGS
@given(seeds)
def test_e_q_norm_identity(seed):
    rng = np.random.default_rng(seed)
    q, qd = _unit(rng), _unit(rng)
    psi = g.psi_L(q, qd)
    eq = g.e_q(q, qd)
    assert eq @ eq == pytest.approx(psi * (2.0 - psi), abs=1e-12)
    # e_q is perpendicular to q (it lies in the tangent space of S2 at q)
    assert eq @ q == pytest.approx(0.0, abs=1e-12)


@SETTINGS
@given(st.integers(0, 10_000), st.floats(-1.0, 1.0))
def test_psi_L_dot_is_e_q_dot_e_omega(seed, t):
    rng = np.random.default_rng(seed)
    a, b, c = (rng.normal(size=(3, 3)) for _ in range(3))
    a[0] += 3.0  # keep the curves away from the origin so normalisation is smooth
    a[1] -= 3.0

    def q(t, i):
        v = a[i] + b[i] * t + c[i] * t**2
        return v / np.linalg.norm(v)

    h = 1e-5
    q0, qd0 = q(t, 0), q(t, 1)
    qdot = (q(t + h, 0) - q(t - h, 0)) / (2 * h)
    qd_dot = (q(t + h, 1) - q(t - h, 1)) / (2 * h)
    omega = np.cross(q0, qdot)
    omega_d = np.cross(qd0, qd_dot)
    psi_dot_fd = (g.psi_L(q(t + h, 0), q(t + h, 1)) - g.psi_L(q(t - h, 0), q(t - h, 1))) / (2 * h)
    lhs = g.dot3(g.e_q(q0, qd0), g.e_omega(q0, omega, omega_d))
    assert lhs == pytest.approx(psi_dot_fd, abs=1e-7)


@SETTINGS
@given(seeds, st.floats(-np.pi, np.pi))
def test_desired_rotation_is_proper_with_b3_column(seed, yaw):
    b3 = _unit(np.random.default_rng(seed))
    Rd = g.desired_rotation(b3, yaw)
    np.testing.assert_allclose(Rd.T @ Rd, np.eye(3), atol=1e-12)
    assert np.linalg.det(Rd) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(Rd[:, 2], b3, atol=1e-14)
    # b1 is perpendicular to q_c (eq. 34), which fixes the heading
    qc = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    assert Rd[:, 0] @ qc == pytest.approx(0.0, abs=1e-12)


def test_desired_rotation_identity_and_yaw():
    e3 = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(g.desired_rotation(e3, 0.0), np.eye(3), atol=1e-15)
    yaw = 0.7
    np.testing.assert_allclose(
        g.desired_rotation(e3, yaw),
        Rotation.from_euler("z", yaw).as_matrix(),
        atol=1e-14,
    )


def test_desired_rotation_singular_raises():
    with pytest.raises(ValueError):
        g.desired_rotation(np.array([0.0, 1.0, 0.0]), 0.0)
