"""Tests for slungload.trajectories (minimum-derivative polynomials, eqs. 11-16)."""

from __future__ import annotations

from math import factorial

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P

from slungload import trajectories as tr
from slungload.trajectories import MinDerivativePath

SETTINGS = settings(max_examples=50, deadline=None)


def _check_boundaries(
    path: MinDerivativePath, d0: np.ndarray, df: np.ndarray, rtol=1e-9, slack=0.0
) -> None:
    """Boundary values 0..n-1 at both ends, compared in normalised time.

    Derivative k is compared as ``T^k x^(k)`` (the quantity the solver works with),
    relative to the largest normalised boundary datum. ``slack`` adds ``slack * eps``
    times the evaluation condition number ``sum_i |c_i| i!/(i-k)!``: the error that
    merely storing the coefficients in float64 causes (it dominates for n >= 6, where the
    s^i monomials on [0, 1] need coefficients ~1e4-1e5 that cancel at s = 1).
    """
    n = path.order
    T = path.duration
    Tk = T ** np.arange(n)[:, None]
    want0 = np.vstack([path.start[None, :], d0]) * Tk
    wantf = np.vstack([path.end[None, :], df]) * Tk
    got0 = path(0.0, n - 1) * Tk
    gotf = path(T, n - 1) * Tk
    scale = max(1e-300, np.abs(want0).max(), np.abs(wantf).max())
    c = np.abs(path.coefficients)
    for k in range(n):
        falling = np.array([factorial(i) / factorial(i - k) for i in range(k, 2 * n)])
        cond = (c[:, k:] @ falling).max()
        atol = rtol * scale + slack * np.finfo(float).eps * cond
        np.testing.assert_allclose(got0[k], want0[k], rtol=0, atol=atol)
        np.testing.assert_allclose(gotf[k], wantf[k], rtol=0, atol=atol)


@SETTINGS
@given(st.integers(1, 5), st.floats(0.5, 20.0), st.integers(0, 2**31 - 1))
def test_boundary_conditions_random_derivatives_strict(order, duration, seed):
    rng = np.random.default_rng(seed)
    p0, pf = rng.uniform(-3, 3, size=3), rng.uniform(-3, 3, size=3)
    d0 = rng.uniform(-2, 2, size=(order - 1, 3))
    df = rng.uniform(-2, 2, size=(order - 1, 3))
    path = MinDerivativePath(p0, pf, order, duration, d0, df)
    _check_boundaries(path, d0, df, rtol=1e-9)


@SETTINGS
@given(
    st.integers(1, 7),
    st.floats(0.5, 20.0),
    st.integers(0, 2**31 - 1),
)
def test_boundary_conditions_random_derivatives(order, duration, seed):
    rng = np.random.default_rng(seed)
    p0, pf = rng.uniform(-3, 3, size=3), rng.uniform(-3, 3, size=3)
    d0 = rng.uniform(-2, 2, size=(order - 1, 3))
    df = rng.uniform(-2, 2, size=(order - 1, 3))
    path = MinDerivativePath(p0, pf, order, duration, d0, df)
    assert path.coefficients.shape == (3, 2 * order)
    # orders 6-7: representation-limited (see _check_boundaries), so allow 32 eps * cond
    _check_boundaries(path, d0, df, rtol=1e-9, slack=32.0)


@SETTINGS
@given(st.integers(1, 7), st.floats(0.5, 20.0), st.floats(0.0, 1.0), st.integers(0, 1000))
def test_derivative_2n_is_zero(order, duration, frac, seed):
    rng = np.random.default_rng(seed)
    d0 = rng.normal(size=(order - 1, 3))
    path = MinDerivativePath(rng.normal(size=3), rng.normal(size=3), order, duration, d0)
    out = path(frac * duration, 2 * order)
    # Euler-Lagrange: d^(2n) x/dt^(2n) = 0 ...
    np.testing.assert_array_equal(out[2 * order], 0.0)
    # ... while the (2n-1)-th derivative is the constant leading term
    c = path.coefficients[:, -1]
    lead = c * np.prod(np.arange(1, 2 * order)) / duration ** (2 * order - 1)
    np.testing.assert_allclose(out[2 * order - 1], lead, rtol=1e-12, atol=1e-300)


@SETTINGS
@given(st.floats(0.1, 10.0), st.floats(0.05, 0.95))
def test_evaluate_derivative_units_match_finite_differences(duration, frac):
    path = MinDerivativePath(np.zeros(3), np.array([1.0, -2.0, 3.0]), 4, duration)
    t = frac * duration
    h = 1e-6 * duration
    out = path(t, 2)
    fd1 = (path(t + h)[0] - path(t - h)[0]) / (2 * h)
    fd2 = (path(t + h, 1)[1] - path(t - h, 1)[1]) / (2 * h)
    np.testing.assert_allclose(out[1], fd1, rtol=1e-6, atol=1e-8 / duration)
    np.testing.assert_allclose(out[2], fd2, rtol=1e-6, atol=1e-7 / duration**2)


@SETTINGS
@given(
    st.integers(1, 6),
    st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=4),
    st.integers(0, 2),
    st.floats(1.0, 10.0),
)
def test_minimality_against_admissible_perturbations(order, c_coefs, axis, duration):
    """x + s^n (1-s)^n c(s) keeps every boundary condition; the cost must strictly grow."""
    c = np.array(c_coefs)
    assume(np.abs(c).max() > 1e-3)
    rng = np.random.default_rng(order)
    d0 = rng.normal(size=(order - 1, 3))
    df = rng.normal(size=(order - 1, 3))
    path = MinDerivativePath(rng.normal(size=3), rng.normal(size=3), order, duration, d0, df)
    bump = P.polymul(P.polypow([0.0, 1.0], order), P.polypow([1.0, -1.0], order))
    pert = P.polymul(bump, c)
    coeffs = np.zeros((3, max(path.coefficients.shape[1], pert.size)))
    coeffs[:, : path.coefficients.shape[1]] = path.coefficients
    coeffs[axis, : pert.size] += pert
    # the perturbed polynomial still meets the boundary conditions ...
    for s in (0.0, 1.0):
        np.testing.assert_allclose(
            tr.evaluate(coeffs, duration, s * duration, order - 1),
            path(s * duration, order - 1),
            atol=1e-9,
        )
    # ... and costs more: cost(x+h) = cost(x) + cost(h) since the cross term vanishes
    base = path.cost()
    extra = tr.derivative_cost(np.vstack([pert, 0 * pert, 0 * pert]), order, duration)
    assert extra > 0
    perturbed = tr.derivative_cost(coeffs, order, duration)
    # strictly larger wherever the increase is above the float resolution of the cost
    # (a tiny bump on a long high-order path can cost 1e-13 of the path's own cost)
    if extra > 1e-9 * base:
        assert perturbed > base
    assert perturbed - base == pytest.approx(extra, rel=1e-6, abs=1e-9 * base)


def test_cost_closed_forms():
    delta = np.array([1.0, -2.0, 0.5])
    T = 3.0
    # order 1: straight line, cost = |delta|^2 / T
    line = MinDerivativePath(np.zeros(3), delta, 1, T)
    assert line.cost() == pytest.approx(delta @ delta / T, rel=1e-12)
    # order 2 rest-to-rest: cubic 3s^2 - 2s^3, cost = 12 |delta|^2 / T^3
    cubic = MinDerivativePath(np.zeros(3), delta, 2, T)
    assert cubic.cost() == pytest.approx(12 * (delta @ delta) / T**3, rel=1e-12)


def test_paper_pull_path():
    start, end = np.zeros(3), np.array([-0.5, -0.2, 1.0])
    path = MinDerivativePath(start, end, 4, 8.0)
    assert path.coefficients.shape == (3, 8)  # 7th-order polynomial, eq. (12)
    _check_boundaries(path, np.zeros((3, 3)), np.zeros((3, 3)), rtol=1e-9, slack=32.0)
    # symmetric rest-to-rest: halfway at mid-time
    np.testing.assert_allclose(path(4.0)[0], 0.5 * end, atol=1e-12)


def test_paper_transport_path():
    start, end = np.array([-0.5, -0.2, 0.0]), np.array([1.0, -2.0, 3.0])
    path = MinDerivativePath(start, end, 6, 20.0)
    assert path.coefficients.shape == (3, 12)  # 11th-order polynomial, eq. (15)
    _check_boundaries(path, np.zeros((5, 3)), np.zeros((5, 3)), rtol=1e-9, slack=32.0)
    # in physical units the end derivatives are negligible
    np.testing.assert_allclose(path(20.0, 5)[1:], 0.0, atol=1e-10)
    np.testing.assert_allclose(path(10.0)[0], 0.5 * (start + end), atol=1e-12)


def test_evaluate_outside_interval_holds_end_points():
    start, end = np.array([-0.5, -0.2, 0.0]), np.array([1.0, -2.0, 3.0])
    path = MinDerivativePath(start, end, 6, 20.0)
    after = path(25.0, 5)
    np.testing.assert_array_equal(after[0], path(20.0)[0])
    np.testing.assert_allclose(after[0], end, atol=1e-12)
    np.testing.assert_array_equal(after[1:], 0.0)
    before = path(-1.0, 3)
    np.testing.assert_allclose(before[0], start, atol=1e-15)
    np.testing.assert_array_equal(before[1:], 0.0)


def test_array_time_shapes():
    path = MinDerivativePath(np.zeros(3), np.ones(3), 4, 2.0)
    ts = np.linspace(-1, 3, 7)
    out = path(ts, 2)
    assert out.shape == (7, 3, 3)
    for i, t in enumerate(ts):
        np.testing.assert_array_equal(out[i], path(float(t), 2))
    assert path(np.zeros((2, 5))).shape == (2, 5, 1, 3)
    assert path(1.0).shape == (1, 3)


@pytest.mark.parametrize("order", [4, 6])
def test_long_duration_conditioning(order):
    T = 1000.0
    start, end = np.array([-0.5, -0.2, 0.0]), np.array([1.0, -2.0, 3.0])
    path = MinDerivativePath(start, end, order, T)
    _check_boundaries(path, np.zeros((order - 1, 3)), np.zeros((order - 1, 3)), slack=32.0)
    # a small non-zero start velocity (m/s) and end acceleration (m/s^2) too
    d0 = np.zeros((order - 1, 3))
    df = np.zeros((order - 1, 3))
    d0[0] = [0.01, -0.02, 0.005]
    df[1] = [1e-5, 0.0, -2e-5]
    path = MinDerivativePath(start, end, order, T, d0, df)
    _check_boundaries(path, d0, df, slack=32.0)
    # the raw physical-time monomial system would have entries spanning T^(2n-1)
    # (~1e21 for n=6); in normalised time the coefficients stay moderate
    assert np.abs(path.coefficients).max() < 1e5


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"order": 0, "duration": 1.0}, "order"),
        ({"order": -2, "duration": 1.0}, "order"),
        ({"order": 2.5, "duration": 1.0}, "order"),
        ({"order": 3, "duration": 0.0}, "duration"),
        ({"order": 3, "duration": -1.0}, "duration"),
        ({"order": 3, "duration": float("nan")}, "duration"),
    ],
)
def test_invalid_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        MinDerivativePath(np.zeros(3), np.ones(3), **kwargs)


def test_wrong_derivative_shape():
    with pytest.raises(ValueError, match="start_derivatives"):
        MinDerivativePath(np.zeros(3), np.ones(3), 4, 1.0, np.zeros((2, 3)))
