"""The OS4 rotor with the momentum inflow (``[os4] inflow = "momentum"``) against an
independent blade-element integral over radius and azimuth (scipy), and momentum
theory in hover; [S1]'s option keeps its own formulas (docs/rotor-inflow.md)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import dblquad
from scipy.optimize import brentq

from slungload import default_mission
from slungload.models import layout as ly
from slungload.models.os4 import (
    AERO,
    ROTOR_SPIN,
    ROTOR_XY,
    blade_element_coefficients,
    bracketed_inflow_t,
    hover_thrust_factor,
    induced_flow_t,
    os4_wrench,
    rotor_loads_t,
)
from slungload.simulation.packing import initial_state, os4_parameters


@pytest.fixture(scope="module")
def P():
    return os4_parameters(default_mission())


def blade_integral(P, w, v, spin, U, health=1.0):
    """Loads of one rotor by quadrature of the blade-element forces (written from the
    element's geometry, not from the closed forms): rigid blades at azimuth ψ (from body
    x, about +z), element velocity ``v + Ω r e_t``, uniform axial flow ``U`` down
    through the disc. Returns (T, Hx, Hy, Q, Mx, My)."""
    R = P[ly.P_RROT]
    rho = P[ly.P_RHO]
    nb = AERO["blades"]
    c = AERO["chord"] * health  # lost blade area, as the model's health does
    a, cd = P[ly.P_LIFTSLOPE], P[ly.P_CDBLADE]
    th0, thtw = P[ly.P_THETA0], P[ly.P_THETATW]
    vx, vy, _ = v

    def element(r, psi):
        et = spin * np.array([-np.sin(psi), np.cos(psi), 0.0])
        er = np.array([np.cos(psi), np.sin(psi), 0.0])
        uT = abs(w) * r + vx * et[0] + vy * et[1]
        theta = th0 - thtw * r / R
        lift = 0.5 * rho * c * a * (theta * uT - U) * uT  # per unit span
        inplane = 0.5 * rho * c * cd * uT**2 + 0.5 * rho * c * a * (theta * uT - U) * U
        F = np.array([0.0, 0.0, lift]) - inplane * et
        M = np.cross(r * er, F)
        return np.concatenate([F, M]) * nb / (2.0 * np.pi)

    out = []
    for k in range(6):
        val, _ = dblquad(
            lambda r, psi, k=k: element(r, psi)[k],
            0.0,
            2.0 * np.pi,
            0.0,
            R,
            epsabs=1e-12,
            epsrel=1e-11,
        )
        out.append(val)
    Fx, Fy, Fz, Mx, My, Mz = out
    return Fz, Fx, Fy, -spin * Mz, Mx, My


def momentum_flow(P, w, v, spin, health=1.0):
    """Axial flow U solving Glauert's momentum equation with the quadrature thrust."""
    R = P[ly.P_RROT]
    rhoA = P[ly.P_RHO] * np.pi * R * R
    V = np.hypot(v[0], v[1])

    def g(U):
        T = blade_integral_thrust(P, w, v, spin, U, health)
        return 2.0 * rhoA * (U - v[2]) * np.hypot(V, U) - T

    return brentq(g, v[2] - 1e-9, v[2] + 20.0, xtol=1e-14, rtol=1e-14)


def blade_integral_thrust(P, w, v, spin, U, health):
    return blade_integral(P, w, v, spin, U, health)[0]


CASES = [
    # (rotor speed rad/s, hub air velocity in the body frame m/s, spin, health)
    (230.0, (0.0, 0.0, 0.0), 1.0, 1.0),  # hover
    (230.0, (0.0, 0.0, 1.0), -1.0, 1.0),  # climb
    (200.0, (0.0, 0.0, 3.0), 1.0, 1.0),
    (230.0, (0.0, 0.0, -1.0), 1.0, 1.0),  # descent
    (260.0, (0.0, 0.0, -5.0), -1.0, 1.0),
    (230.0, (1.0, 0.0, 0.0), 1.0, 1.0),  # edgewise, 1..5 m/s
    (230.0, (0.0, 2.0, 0.0), -1.0, 1.0),
    (230.0, (-2.4, 1.8, 0.0), 1.0, 1.0),
    (300.0, (5.0, 0.0, 0.3), -1.0, 1.0),
    (150.0, (3.0, -4.0, -0.5), 1.0, 0.7),  # a degraded rotor, edgewise and descending
]


@pytest.mark.parametrize("w,v,spin,health", CASES)
def test_rotor_loads_equal_the_blade_element_integral_at_the_momentum_inflow(P, w, v, spin, health):
    T, Hx, Hy, Q, Mx, My, U = rotor_loads_t(w, v[0], v[1], v[2], spin, health, P)
    U_ref = momentum_flow(P, w, v, spin, health)
    assert U == pytest.approx(U_ref, rel=1e-9, abs=1e-12)
    ref = blade_integral(P, w, v, spin, U_ref, health)
    scale = abs(ref[0])  # forces against the thrust, moments against the drag moment
    for got, want, s in zip((T, Hx, Hy), ref[:3], (scale,) * 3, strict=True):
        assert got == pytest.approx(want, rel=1e-6, abs=1e-9 * s)
    for got, want in zip((Q, Mx, My), ref[3:], strict=True):
        assert got == pytest.approx(want, rel=1e-6, abs=1e-9 * abs(ref[3]))


def test_rolling_moment_has_the_sign_of_the_blade_integral_and_s1_keeps_its_own():
    # rotor 1 (spin +1) alone, moving through still air at 2 m/s along +x at 230 rad/s:
    # the advancing blade is on -y, so the lift there rolls the rotor about -x
    m = default_mission()
    P = os4_parameters(m)
    _, _, _, _, Mx, My, _ = rotor_loads_t(230.0, 2.0, 0.0, 0.0, 1.0, 1.0, P)
    assert Mx < 0.0 and My == 0.0
    # [S1]: Rm_x = Cr_x ρA Ω² R³ applied against the spin: the opposite sign
    P1 = os4_parameters(m.with_updates({"os4.inflow": "s1"}))
    *_, Crx, _ = blade_element_coefficients.py_func((2.0, 0.0, 0.0), P1)
    R = P1[ly.P_RROT]
    s1_moment = -1.0 * Crx * P1[ly.P_RHO] * np.pi * R**5 * 230.0**2
    assert s1_moment > 0.0
    assert abs(s1_moment) == pytest.approx(abs(Mx), rel=0.15)


def test_hover_inflow_is_momentum_theorys_and_the_trim_speed_holds_the_weight(P):
    R = P[ly.P_RROT]
    rhoA = P[ly.P_RHO] * np.pi * R * R
    for w in (150.0, 225.0, 300.0):
        T, _, _, _, _, _, U = rotor_loads_t(w, 0.0, 0.0, 0.0, 1.0, 1.0, P)
        assert U == pytest.approx(np.sqrt(T / (2.0 * rhoA)), rel=1e-12)  # v_h = √(T/2ρA)
    # the plant's start: hovering at the trim speed, the rotors carry the weight
    m = default_mission()
    x, _ = initial_state(m, "os4", P)
    w_h = np.sqrt((P[ly.P_MQ] * P[ly.P_G] - P[ly.P_BUOY]) / (4 * hover_thrust_factor(P)))
    T, *_ = rotor_loads_t(w_h, 0.0, 0.0, 0.0, 1.0, 1.0, P)
    assert 4 * T == pytest.approx(P[ly.P_MQ] * P[ly.P_G] - P[ly.P_BUOY], rel=1e-12)
    FQ, _, tau = os4_wrench(x, np.full(4, w_h), np.zeros(4), P, np.zeros(3), np.ones(4))
    assert np.abs(FQ).max() < 1e-12 and np.abs(tau).max() < 1e-12


def test_axial_thrust_slope_is_the_momentum_solutions_not_s1s():
    # issue 16: [S1]'s thrust falls by about 3.4 N per m/s of axial airflow (with the
    # load hanging; 2.9 N without), blade element + momentum by about 0.9 N
    def slope(inflow):
        m = default_mission().with_updates({"os4.inflow": inflow})
        P = os4_parameters(m)
        x, _ = initial_state(m, "os4", P)
        w_h = np.sqrt((P[ly.P_MQ] * P[ly.P_G] - P[ly.P_BUOY]) / (4 * hover_thrust_factor(P)))
        dv = 1e-6  # the discs' v|v| drag ([S1]) adds a slope of order dv
        Fz = []
        for vz in (-dv, dv):
            xx = x.copy()
            xx[ly.VQ + 2] = vz
            Fz.append(
                os4_wrench(xx, np.full(4, w_h), np.zeros(4), P, np.zeros(3), np.ones(4))[0][2]
            )
        return (Fz[1] - Fz[0]) / (2 * dv), P, w_h

    s_m, P, w_h = slope("momentum")
    # momentum theory at hover: g(U, v_z) = 2ρA(U - v_z)U - T0 + k_U U = 0, so
    # dT/dv_z = -k_U dU/dv_z = -k_U 2ρA U / (4ρA U + k_U), four rotors
    R = P[ly.P_RROT]
    rhoA = P[ly.P_RHO] * np.pi * R * R
    kU = rhoA * P[ly.P_SIGMA] * P[ly.P_LIFTSLOPE] / 4 * w_h * R
    *_, U = rotor_loads_t(w_h, 0.0, 0.0, 0.0, 1.0, 1.0, P)
    assert s_m == pytest.approx(-4 * kU * 2 * rhoA * U / (4 * rhoA * U + kU), rel=1e-5)
    s_1, P1, w1 = slope("s1")
    # [S1]: λ = (v1 + v_z)/(Ω_H R) with v1 fixed, so dT/dv_z = -4 ρA σa/4 Ω² R / Ω_H
    want = -P1[ly.P_RHO] * np.pi * R * R * P1[ly.P_SIGMA] * P1[ly.P_LIFTSLOPE] * w1**2 * R
    assert s_1 == pytest.approx(want / P1[ly.P_OMH], rel=1e-5)
    assert -1.0 < s_m < -0.8 and -3.0 < s_1 < -2.8


def test_momentum_wrench_is_the_sum_of_the_rotor_loads_at_each_hub(P):
    # a rolling, yawing quadrotor in a crosswind: each rotor sees v_b + Ω × r_i
    rng = np.random.default_rng(3)
    x, _ = initial_state(default_mission(), "os4", P)
    ang = rng.normal(size=3) * 0.3
    c, s = np.cos(ang[0]), np.sin(ang[0])
    Rm = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    x[ly.ROT : ly.ROT + 9] = Rm.ravel()
    x[ly.VQ : ly.VQ + 3] = [1.0, -0.5, 0.4]
    x[ly.OMG : ly.OMG + 3] = [0.8, -0.6, 1.1]
    w = np.array([210.0, 240.0, 225.0, 232.0])
    wind = np.array([2.0, 1.0, -0.3])
    health = np.array([1.0, 0.8, 1.0, 1.0])
    FQ, _, tau = os4_wrench(x, w, np.zeros(4), P, wind, health)
    vb = Rm.T @ (x[ly.VQ : ly.VQ + 3] - wind)
    Om = x[ly.OMG : ly.OMG + 3]
    F = np.zeros(3)
    M = np.zeros(3)
    for i in range(4):
        r = np.array([*(P[ly.P_ARM] * ROTOR_XY[i]), P[ly.P_HROT]])
        v = vb + np.cross(Om, r)
        T, Hx, Hy, Q, Mx, My, _ = rotor_loads_t(w[i], *v, ROTOR_SPIN[i], health[i], P)
        Fi = np.array([Hx, Hy, T])
        F += Fi
        M += np.cross(r, Fi) + np.array([Mx, My, -ROTOR_SPIN[i] * Q])
    Jr = P[ly.P_JROT]
    M += -np.cross(Om, [0.0, 0.0, Jr * ROTOR_SPIN @ w])
    v_air = x[ly.VQ : ly.VQ + 3] - wind
    drag = (
        -0.5
        * P[ly.P_RHO]
        * P[ly.P_AHUB]
        * np.array([P[ly.P_CX], P[ly.P_CY], P[ly.P_CZ]])
        * v_air
        * np.abs(v_air)
    )
    want_F = Rm @ F + drag + [0.0, 0.0, P[ly.P_BUOY] - P[ly.P_MQ] * P[ly.P_G]]
    np.testing.assert_allclose(FQ, want_F, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tau, M, rtol=1e-12, atol=1e-14)


def test_inflow_solve_is_bracketed_for_any_finite_flow():
    # thrusting, windmilling (the flow alone lifts the disc) and zero-thrust corners
    rhoA = 1.293 * np.pi * 0.15**2
    for T0, kU, V2, vz in [
        (2.0, 0.5, 0.0, 0.0),
        (2.0, 0.5, 25.0, -5.0),
        (0.1, 0.6, 0.0, 10.0),  # T(vz) < 0: v_i < 0
        (0.0, 0.0, 0.0, 0.0),
        (3.0, 1.0, 1e4, 40.0),
    ]:
        U, it = induced_flow_t(T0, kU, V2, vz, rhoA)
        assert np.isfinite(U) and it < 60
        g = 2 * rhoA * (U - vz) * np.sqrt(V2 + U * U) - (T0 - kU * U)
        assert abs(g) < 1e-10 * max(1.0, T0)


def test_the_unbracketed_newton_finds_the_bracketed_solves_root_where_it_is_unique():
    """R7 (docs/rotor-inflow.md): with ``T(v_z) > 0`` and ``k_U > 2ρA max(-v_z, 0)`` the
    root is unique, and Newton's steps from the quadratic's root (no edgewise flow) find
    the bracketed solve's, to round-off: over OS4's rotor at 0.3-1.5 times its hover speed,
    axial flow -3 to 5 m/s and edgewise 0 to 5 m/s. Outside R7 it is the bracketed solve."""
    from slungload import default_mission
    from slungload.models.os4 import os4_hover_speed, os4_parameters

    P = os4_parameters(default_mission("os4"))
    w_h = os4_hover_speed(P)
    R = P[ly.P_RROT]
    rhoA = P[ly.P_RHO] * np.pi * R * R
    K = rhoA * P[ly.P_SIGMA]
    a = P[ly.P_LIFTSLOPE]
    c1 = 4.0 * P[ly.P_THETA0] - 3.0 * P[ly.P_THETATW]
    c2 = 2.0 * P[ly.P_THETA0] - P[ly.P_THETATW]
    fast = 0
    for f in (0.3, 0.7, 1.0, 1.5):
        wr = f * w_h * R
        for vz in (-3.0, -1.0, -0.2, 0.0, 0.5, 2.0, 5.0):
            for V in (0.0, 0.3, 1.0, 2.5, 5.0):
                T0 = K * a / 24.0 * (c1 * wr * wr + 3.0 * c2 * V * V)
                kU = K * a / 4.0 * wr
                U, it = induced_flow_t(T0, kU, V * V, vz, rhoA)
                Ub, _ = bracketed_inflow_t(T0, kU, V * V, vz, rhoA)
                assert abs(U - Ub) <= 4e-15 * (1.0 + abs(Ub)), (f, vz, V)
                unique = T0 - kU * vz > 0.0 and kU > 2.0 * rhoA * max(-vz, 0.0)
                fast += unique and it <= 12
    assert fast > 100  # most of the grid takes the fast path
