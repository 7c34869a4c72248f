"""Dryden gusts, steady wind and drag (slungload.disturbances.wind)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from slungload.disturbances import (
    drag_force,
    dryden_gusts,
    dryden_parameters,
    wind_at,
    wind_series,
)

ALT, W20, V = 5.0, 10.0, 30.0  # short time constants so 2000 s spans many of them
DT, T = 0.01, 2000.0


@pytest.fixture(scope="module")
def long_gusts():
    return dryden_gusts(T, DT, ALT, W20, V, seed=1234)


@pytest.fixture(scope="module")
def params():
    return dryden_parameters(ALT, W20, V)


def test_parameters_match_hand_values():
    # h = 100 ft: d = 0.177 + 0.0823 = 0.2593; L_u = 100 / d^1.2 ft; σ_u/σ_w = d^-0.4
    L_u, L_v, L_w, s_u, s_v, s_w = dryden_parameters(30.48, 20.0, 10.0)
    assert L_w == pytest.approx(30.48)
    assert L_u == pytest.approx(505.3 * 0.3048, rel=2e-3)
    assert L_v == L_u
    assert s_w == pytest.approx(2.0)
    assert s_u == pytest.approx(2.0 * 1.716, rel=2e-3)
    assert s_v == s_u
    # clamped below 3 m
    assert dryden_parameters(0.0, 20.0, 10.0) == dryden_parameters(3.0, 20.0, 10.0)
    assert dryden_parameters(-5.0, 20.0, 10.0)[2] == pytest.approx(3.0)


def test_seed_reproducible():
    a = dryden_gusts(20.0, 0.01, ALT, W20, V, seed=7)
    b = dryden_gusts(20.0, 0.01, ALT, W20, V, seed=7)
    c = dryden_gusts(20.0, 0.01, ALT, W20, V, seed=8)
    assert a.shape == (2001, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.all(np.std(a, axis=0) > 0)


def test_variance_matches_sigma(long_gusts, params):
    sig = np.array(params[3:])
    var = long_gusts.var(axis=0)
    np.testing.assert_allclose(var, sig**2, rtol=0.10)


def _psd_theory_hz(f, L, sigma, order):
    """One-sided PSD in Hz, S(f) = 2π Φ(2π f) with the MIL-F-8785C Φ(ω)."""
    x = L * 2 * np.pi * f / V
    if order == 1:
        phi = sigma**2 * 2 * L / (np.pi * V) / (1 + x**2)
    else:
        phi = sigma**2 * L / (np.pi * V) * (1 + 3 * x**2) / (1 + x**2) ** 2
    return 2 * np.pi * phi


@pytest.mark.parametrize(("i", "order"), [(0, 1), (1, 2), (2, 2)])
def test_psd_follows_dryden(long_gusts, params, i, order):
    f, p = welch(long_gusts[:, i], fs=1 / DT, nperseg=8192)
    L, sigma = params[i], params[3 + i]
    band = (f >= 0.03) & (f <= 5.0)
    ratio = p[band] / _psd_theory_hz(f[band], L, sigma, order)
    # level: median ratio ~ 1
    assert 0.85 < np.median(ratio) < 1.15
    # shape: no trend of the ratio in log-log over two decades (the PSD itself falls
    # by a factor of ~10-1000 over this band)
    slope = np.polyfit(np.log(f[band]), np.log(ratio), 1)[0]
    assert abs(slope) < 0.05
    # low- vs high-frequency level around the corner f_c = V / (2π L): this ratio
    # tells the first-order u shape from the second-order v/w shape (by a factor ~2.5)
    f, p = welch(long_gusts[:, i], fs=1 / DT, nperseg=16384)
    fc = V / (2 * np.pi * L)
    lo = (f >= 0.05 * fc) & (f <= 0.8 * fc)
    hi = (f >= 5 * fc) & (f <= 20 * fc)

    def lohi(q):
        return q[lo].mean() / q[hi].mean()

    measured = lohi(p)
    right = lohi(_psd_theory_hz(f, L, sigma, order))
    wrong = lohi(_psd_theory_hz(f, L, sigma, 3 - order))
    assert measured / right == pytest.approx(1.0, abs=0.25)
    assert max(measured / wrong, wrong / measured) > 1.6


def _autocorr(x, lag):
    x = x - x.mean()
    return float(np.mean(x[:-lag] * x[lag:]) / np.mean(x * x))


def test_autocorrelation(long_gusts, params):
    L_u, L_v = params[0], params[1]
    lag_u = round(L_u / V / DT)
    assert _autocorr(long_gusts[:, 0], lag_u) == pytest.approx(math.exp(-1), abs=0.04)
    # v: ρ(t) = (1 - t/(2τ)) e^{-t/τ}, so ρ(τ_v) = e^-1 / 2
    lag_v = round(L_v / V / DT)
    assert _autocorr(long_gusts[:, 1], lag_v) == pytest.approx(0.5 * math.exp(-1), abs=0.04)


def test_wind_series_mean_and_rotation(params):
    steady = np.array([3.0, 4.0, 0.5])
    w = wind_series(T, DT, steady, ALT, W20, V, seed=99)
    g = dryden_gusts(T, DT, ALT, W20, V, seed=99)
    # correlated samples: sd of the mean = σ sqrt(2 τ_int / T), τ_int ≤ τ_u for all
    tau_u = params[0] / V
    sd = max(params[3:]) * math.sqrt(2 * tau_u / T)
    assert np.all(np.abs(w.mean(axis=0) - steady) < 4 * sd)
    u_hat = np.array([0.6, 0.8, 0.0])
    v_hat = np.array([-0.8, 0.6, 0.0])
    d = w - steady
    np.testing.assert_allclose(d @ u_hat, g[:, 0], atol=1e-12)
    np.testing.assert_allclose(d @ v_hat, g[:, 1], atol=1e-12)
    np.testing.assert_allclose(d[:, 2], g[:, 2], atol=1e-12)
    # zero steady wind: u along x
    w0 = wind_series(T, DT, np.zeros(3), ALT, W20, V, seed=99)
    np.testing.assert_allclose(w0, g, atol=1e-12)


def test_drag_opposes_relative_motion_and_scales_quadratically():
    rho, cda = 1.225, 0.05
    v_air = np.array([2.0, -1.0, 0.0])
    rel = np.array([1.0, 2.0, -0.5])
    F1 = drag_force(v_air + rel, v_air, rho, cda)
    F2 = drag_force(v_air + 2 * rel, v_air, rho, cda)
    assert np.dot(F1, rel) < 0
    np.testing.assert_allclose(np.cross(F1, rel), 0.0, atol=1e-12)
    np.testing.assert_allclose(F2, 4 * F1, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(F1), 0.5 * rho * cda * np.dot(rel, rel), rtol=1e-12)
    np.testing.assert_array_equal(drag_force(v_air, v_air, rho, cda), 0.0)


def test_wind_at_interpolates_and_holds_ends():
    dt = 0.5
    s = np.array([[0.0, 1.0, 2.0], [1.0, 3.0, 2.0], [4.0, -1.0, 0.0]])
    np.testing.assert_allclose(wind_at(0.25, s, dt), [0.5, 2.0, 2.0])
    np.testing.assert_allclose(wind_at(0.5, s, dt), s[1])
    np.testing.assert_allclose(wind_at(0.875, s, dt), 0.25 * s[1] + 0.75 * s[2])
    np.testing.assert_allclose(wind_at(-1.0, s, dt), s[0])
    np.testing.assert_allclose(wind_at(1.0, s, dt), s[2])
    np.testing.assert_allclose(wind_at(7.0, s, dt), s[2])
