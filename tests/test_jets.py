"""Tests for slungload.jets (truncated Taylor arithmetic).

Reference Taylor coefficients come from the Cauchy integral formula evaluated with the
FFT on a circle in the complex plane (``taylor_ref``): for analytic test functions this
is accurate to round-off, independent of the jet recurrences under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from slungload import geometry as g
from slungload import jets as j

SETTINGS = settings(max_examples=50, deadline=None)
K = 5


def taylor_ref(f, t0: float, K: int, r: float = 0.25, N: int = 64) -> np.ndarray:
    """Taylor coefficients a_k = f^(k)(t0)/k!, k=0..K, of an analytic f (complex-capable)."""
    theta = 2 * np.pi * np.arange(N) / N
    z = t0 + r * np.exp(1j * theta)
    vals = np.array([np.asarray(f(zi)) for zi in z])  # (N, ...)
    coef = np.fft.fft(vals, axis=0) / N  # coef[k] = a_k r^k
    out = coef[: K + 1].real
    scale = r ** np.arange(K + 1)
    return out / scale.reshape((-1,) + (1,) * (vals.ndim - 1))


def u_fun(t):
    return np.array([np.sin(t), t**2 + 1.0, np.exp(0.3 * t)])


def v_fun(t):
    return np.array([np.cos(2 * t) + 2.0, t - 0.5, 1.0 / (1.0 + t**2)])


def u_closed_form(t0: float, K: int) -> np.ndarray:
    """Derivatives of u(t) = [sin t, t^2+1, exp(0.3t)] in closed form, shape (K+1, 3)."""
    d = np.zeros((K + 1, 3))
    for k in range(K + 1):
        d[k, 0] = np.sin(t0 + k * np.pi / 2)
        d[k, 1] = [t0**2 + 1.0, 2 * t0, 2.0][k] if k < 3 else 0.0
        d[k, 2] = 0.3**k * np.exp(0.3 * t0)
    return d


def cnorm(w):
    # analytic continuation of u/|u| (no complex conjugate)
    return w / np.sqrt(np.sum(w * w))


times = st.floats(-1.5, 1.5, allow_nan=False)


@SETTINGS
@given(times)
def test_from_to_derivatives_roundtrip_and_reference(t0):
    d = u_closed_form(t0, K)
    c = j.from_derivatives(d)
    np.testing.assert_allclose(c, taylor_ref(u_fun, t0, K), atol=1e-10)
    np.testing.assert_allclose(j.to_derivatives(c), d, atol=1e-13)
    # 1-D and 3-D arrays work too
    fact = np.array([1.0, 1, 2, 6, 24, 120])
    np.testing.assert_allclose(j.from_derivatives(d[:, 0].copy()), d[:, 0] / fact, atol=1e-15)
    M = np.random.default_rng(0).normal(size=(K + 1, 3, 3))
    np.testing.assert_allclose(j.from_derivatives(M), M / fact[:, None, None], atol=1e-15)


@SETTINGS
@given(times)
def test_jet_mul_closed_form(t0):
    # sin(t) exp(0.3t) = Im exp((0.3+i)t): k-th derivative Im((0.3+i)^k exp((0.3+i)t))
    a = j.from_derivatives(u_closed_form(t0, K)[:, 0].copy())
    b = j.from_derivatives(u_closed_form(t0, K)[:, 2].copy())
    lam = 0.3 + 1j
    d = np.array([(lam**k * np.exp(lam * t0)).imag for k in range(K + 1)])
    np.testing.assert_allclose(j.to_derivatives(j.jet_mul(a, b)), d, atol=1e-12)


@SETTINGS
@given(times)
def test_jet_div_closed_form(t0):
    # sin(t) / exp(0.3t) = Im exp((i-0.3)t)
    a = j.from_derivatives(u_closed_form(t0, K)[:, 0].copy())
    b = j.from_derivatives(u_closed_form(t0, K)[:, 2].copy())
    lam = -0.3 + 1j
    d = np.array([(lam**k * np.exp(lam * t0)).imag for k in range(K + 1)])
    np.testing.assert_allclose(j.to_derivatives(j.jet_div(a, b)), d, atol=1e-12)
    # a rational one against the Cauchy reference
    u = taylor_ref(u_fun, t0, K)
    ref = taylor_ref(lambda t: np.exp(0.3 * t) / (t**2 + 1.0), t0, K)
    np.testing.assert_allclose(j.jet_div(u[:, 2].copy(), u[:, 1].copy()), ref, atol=1e-10)


@SETTINGS
@given(times)
def test_jet_sqrt(t0):
    u = taylor_ref(u_fun, t0, K)
    # sqrt(exp(0.3t)) = exp(0.15t)
    d = np.array([0.15**k * np.exp(0.15 * t0) for k in range(K + 1)])
    np.testing.assert_allclose(j.to_derivatives(j.jet_sqrt(u[:, 2].copy())), d, atol=1e-11)
    ref = taylor_ref(lambda t: np.sqrt(t**2 + 1.0), t0, K)
    np.testing.assert_allclose(j.jet_sqrt(u[:, 1].copy()), ref, atol=1e-10)


@SETTINGS
@given(st.lists(st.floats(-3, 3), min_size=K + 1, max_size=K + 1), st.floats(0.1, 5.0))
def test_jet_sqrt_squares_back(coefs, a0):
    a = np.array(coefs)
    a[0] = a0
    s = j.jet_sqrt(a)
    np.testing.assert_allclose(j.jet_mul(s, s), a, atol=1e-9 * (1 + np.abs(a).max()) * 1e3)


@SETTINGS
@given(times)
def test_jet_dot_cross_scale(t0):
    u = taylor_ref(u_fun, t0, K)
    v = taylor_ref(v_fun, t0, K)
    np.testing.assert_allclose(
        j.jet_dot(u, v), taylor_ref(lambda t: u_fun(t) @ v_fun(t), t0, K), atol=1e-10
    )
    np.testing.assert_allclose(
        j.jet_cross(u, v),
        taylor_ref(lambda t: np.cross(u_fun(t), v_fun(t)), t0, K),
        atol=1e-10,
    )
    s = taylor_ref(lambda t: np.exp(0.3 * t), t0, K)
    np.testing.assert_allclose(
        j.jet_scale(s, v), taylor_ref(lambda t: np.exp(0.3 * t) * v_fun(t), t0, K), atol=1e-10
    )


@SETTINGS
@given(times)
def test_jet_normalize(t0):
    u = taylor_ref(u_fun, t0, K)
    n = j.jet_normalize(u)
    np.testing.assert_allclose(n, taylor_ref(lambda t: cnorm(u_fun(t)), t0, K), atol=1e-10)
    assert np.linalg.norm(n[0]) == pytest.approx(1.0, abs=1e-14)
    assert n[0] @ n[1] == pytest.approx(0.0, abs=1e-13)  # derivative perpendicular
    unit = np.zeros(K + 1)
    unit[0] = 1.0
    np.testing.assert_allclose(j.jet_dot(n, n), unit, atol=1e-12)  # |n(t)| == 1 to all orders
    # first derivative against a finite difference of the real function
    h = 1e-5
    fd = (cnorm(u_fun(t0 + h)) - cnorm(u_fun(t0 - h))) / (2 * h)
    np.testing.assert_allclose(n[1], fd, atol=1e-8)


def rodrigues(v):
    """exp(hat(v)) written so it also evaluates for complex v (analytic in v)."""
    th2 = np.sum(v * v)
    th = np.sqrt(th2)
    Kx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + np.sin(th) / th * Kx + (1 - np.cos(th)) / th2 * (Kx @ Kx)


def _rot_path(seed):
    rng = np.random.default_rng(seed)
    a, b, c = rng.normal(size=(3, 3)) * [[1.0], [0.8], [0.5]]
    A = Rotation.random(random_state=seed).as_matrix()

    def rv(t):
        return a + b * t + c * t**2

    def R(t):
        return A @ rodrigues(rv(t))

    def R_scipy(t):
        return A @ Rotation.from_rotvec(rv(t)).as_matrix()

    return R, R_scipy


def _omega_fd(R_scipy, t, h=1e-4):
    # Omega = d/ds log(R(t)^T R(t+s)) at s=0, by central differences of scipy's log map
    Rt = R_scipy(t)
    fwd = Rotation.from_matrix(Rt.T @ R_scipy(t + h)).as_rotvec()
    bwd = Rotation.from_matrix(Rt.T @ R_scipy(t - h)).as_rotvec()
    return (fwd - bwd) / (2 * h)


@SETTINGS
@given(st.integers(0, 10_000), st.floats(-0.5, 0.5))
def test_rotation_jet_omega_against_finite_differences(seed, t0):
    R, R_scipy = _rot_path(seed)
    np.testing.assert_allclose(R(t0), R_scipy(t0), atol=1e-12)
    c = taylor_ref(R, t0, 2, r=0.1)
    Omega, Omega_dot = j.rotation_jet_omega(c[0].copy(), c[1].copy(), c[2].copy())
    np.testing.assert_allclose(Omega, _omega_fd(R_scipy, t0), atol=1e-6)
    h = 1e-3
    Omega_dot_fd = (_omega_fd(R_scipy, t0 + h) - _omega_fd(R_scipy, t0 - h)) / (2 * h)
    np.testing.assert_allclose(Omega_dot, Omega_dot_fd, atol=1e-4)


def test_rotation_jet_omega_fixed_axis_closed_form():
    # R(t) = A exp(hat(n phi(t))), phi = 0.4 t + 0.9 t^2: Omega = n phi', Omega_dot = n phi''
    A = Rotation.random(random_state=1).as_matrix()
    n = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    t0 = 0.3
    c = taylor_ref(lambda t: A @ rodrigues(n * (0.4 * t + 0.9 * t**2)), t0, 2, r=0.1)
    Omega, Omega_dot = j.rotation_jet_omega(c[0].copy(), c[1].copy(), c[2].copy())
    np.testing.assert_allclose(Omega, n * (0.4 + 1.8 * t0), atol=1e-12)
    np.testing.assert_allclose(Omega_dot, n * 1.8, atol=1e-11)


def b3_fun(t):
    return cnorm(np.array([0.3 * np.sin(t), 0.2 * t - 0.1, 1.0 + 0.1 * np.cos(t)]))


def desired_rotation_complex(b3, yaw):
    qc = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    b1 = cnorm(np.cross(qc, b3))
    return np.column_stack([b1, np.cross(b3, b1), b3])


@SETTINGS
@given(times, st.floats(-np.pi, np.pi))
def test_desired_rotation_jet(t0, yaw):
    b3 = taylor_ref(b3_fun, t0, K)
    Rj = j.desired_rotation_jet(b3, yaw)
    assert Rj.shape == (K + 1, 3, 3)
    np.testing.assert_allclose(Rj[0], g.desired_rotation(b3_fun(t0).real, yaw), atol=1e-12)
    np.testing.assert_allclose(
        Rj, taylor_ref(lambda t: desired_rotation_complex(b3_fun(t), yaw), t0, K), atol=1e-9
    )
    # finite differences of the compiled desired_rotation along the same b3(t)
    h = 1e-5
    fd = (g.desired_rotation(b3_fun(t0 + h), yaw) - g.desired_rotation(b3_fun(t0 - h), yaw)) / (
        2 * h
    )
    np.testing.assert_allclose(Rj[1], fd, atol=1e-8)
    # R^T Rdot is skew: the jet stays on SO(3) to first order
    S = Rj[0].T @ Rj[1]
    np.testing.assert_allclose(S, -S.T, atol=1e-12)
    Omega, _ = j.rotation_jet_omega(Rj[0].copy(), Rj[1].copy(), Rj[2].copy())
    assert np.all(np.isfinite(Omega))
