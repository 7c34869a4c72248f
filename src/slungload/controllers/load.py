"""Load position tracking through the cable direction on S² (Sec. 4.1, eqs. 17-31).

Outer loop (eqs. 17-20, corrected eq. 18): with ``r̈_s = r̈_L^d - k_d ė_r - k_p e_r``
the load needs ``U(q_L·q_z) q_L = F``, ``F = G - m_Q L|q̇_L|² q_L``,
``G = (m_L + m_Q)(r̈_s + g e3)``. The desired cable direction is taken as
``q_L^d = G/|G|``: at ``q_L = q_L^d`` it is the paper's ``F/|F|`` (the two differ by a
vector along ``q_L``), and unlike ``F`` its derivatives need no cable acceleration,
which would make the exact feedforward an algebraic loop (docs/derivations.md).

Inner loop (eqs. 22-31): ``ψ_L = 1 - q_L^d·q_L``, ``e_q = q_L × (q_L × q_L^d)``,
``e_ω = (ω_L - ω_L^d) × q_L``, ``E = e_ω + k/(2-ψ_L) e_q``, ``V = C ψ_L + ½|E|²``.
The required ``ω̇_L × q_L`` (the right side of eq. 26, re-derived) is

    A = Π[ω̇_L^d × q_L - (ω_L - ω_L^d) × q̇_L - k/(2-ψ_L) ė_q - k ψ̇_L/(2-ψ_L)² e_q]
        - C e_q - k_E E

(Π removes the part along ``q_L``, which the cable cannot change and which ``V`` does
not see), and gives ``V̇ = -k C ψ_L - k_E|E|²`` exactly on the slow model (eq. 27).
The thrust vector is ``U_d q_zQ^d = m_Q L A + B q_L`` with ``B = F·q_L`` (eqs. 21, 30-31).

Feedforward: ``ω_L^d = q_L^d × q̇_L^d`` and ``ω̇_L^d = q_L^d × q̈_L^d`` are exact on the
slow model (``G``'s derivatives use ``r̈_L = (G·q_L/(m_L+m_Q)) q_L - g e3``, which holds
when the thrust along the cable is the commanded ``B``). The attitude feedforward
``Ω_d, Ω̇_d`` is taken from the flat reference (perfect tracking: ``q_L`` and the thrust
vector follow from ``r_L^d`` and its derivatives up to the sixth); this is the one
approximation of the controller, measured in docs/derivations.md.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.jets import (
    DESIRED_ROTATION_ROWS,
    desired_rotation_jet_cols_into,
    jet_normalize_into,
    rotation_jet_omega_cols_into,
)
from slungload.models.contact import cable_geometry_t

#: rows of 3 of scratch that :func:`reference_attitude_feedforward_into` needs
FEEDFORWARD_ROWS = 22 + max(3 * DESIRED_ROTATION_ROWS, 6, 5)
#: rows of that scratch which hold, after the call, the flat reference's cable direction
#: ``q`` and its Taylor coefficients (row ``FF_Q + k``: ``q^(k)/k!``, k = 0..4), its thrust
#: vector ``(m_Q + m_L) h + m_Q L q̈`` (N, ``FF_F``) and the columns ``b1, b2, b3`` of its
#: attitude ``R_d`` (``FF_B1``, ``FF_B2``, ``FF_B3``: the value rows of each column's jet)
FF_Q, FF_F, FF_B3, FF_B1, FF_B2 = 5, 10, 13, 16, 19
#: rows of 3 of scratch that :func:`load_thrust_command_into` needs
LOAD_ROWS = 33


@njit(cache=True)
def reference_attitude_feedforward(refL, yaw, mQ, mL, L, g):
    """``Ω_d``, ``Ω̇_d`` of the flat reference (taut cable, perfect tracking).

    Along the reference, ``q_L = h/|h|`` with ``h = r̈_L^d + g e3`` and the thrust vector
    is ``(m_Q + m_L) h + m_Q L q̈_L``; two more derivatives of that need ``r_L^d`` up to
    its sixth derivative. ``refL`` is (7, 3).
    """
    Omd = np.empty(3)
    Omd_dot = np.empty(3)
    reference_attitude_feedforward_into(
        refL, yaw, mQ, mL, L, g, Omd, Omd_dot, np.empty((FEEDFORWARD_ROWS, 3))
    )
    return Omd, Omd_dot


@njit_noalloc(forceinline=True)
def reference_attitude_feedforward_into(refL, yaw, mQ, mL, L, g, Omd, Omd_dot, work):
    """:func:`reference_attitude_feedforward` written into ``Omd``, ``Omd_dot`` (3,);
    ``work`` holds ``FEEDFORWARD_ROWS`` rows of 3."""
    K = 4
    hj = work[0 : K + 1]
    qj = work[FF_Q : FF_Q + K + 1]
    fj = work[FF_F : FF_F + 3]
    b3 = work[FF_B3 : FF_B3 + 3]
    b1 = work[FF_B1 : FF_B1 + 3]  # columns of the R_d jet: [b1, b2, b3]
    b2 = work[FF_B2 : FF_B2 + 3]
    jwork = work[22:]
    fact = 1.0
    for k in range(K + 1):
        if k > 0:
            fact *= k
        for i in range(3):
            hj[k, i] = refL[k + 2, i] / fact
    hj[0, 2] += g
    jet_normalize_into(hj, qj, jwork)
    mp = mQ + mL
    for k in range(3):
        # Taylor coefficients of q̈ are (k+1)(k+2) c_{k+2}
        c = mQ * L * (k + 1) * (k + 2)
        for i in range(3):
            fj[k, i] = mp * hj[k, i] + c * qj[k + 2, i]
    jet_normalize_into(fj, b3, jwork)
    desired_rotation_jet_cols_into(b3, yaw, b1, b2, jwork)
    rotation_jet_omega_cols_into(b1, b2, b3, Omd, Omd_dot, jwork)


@njit(cache=True)
def integral_rate(rL, refL0, xi, xi_max):
    """``ξ̇ = e_r = r_L - r_L^d`` (m), held at zero where ``|ξ_i|`` is at its bound and
    the error would push it further (anti-windup by clamping)."""
    rate = np.empty(3)
    integral_rate_into(rL, refL0, xi, xi_max, rate)
    return rate


@njit_noalloc
def integral_rate_into(rL, refL0, xi, xi_max, rate):
    """:func:`integral_rate` written into ``rate`` (3,)."""
    for i in range(3):
        r = rL[i] - refL0[i]
        if (xi[i] >= xi_max and r > 0.0) or (xi[i] <= -xi_max and r < 0.0):
            r = 0.0
        rate[i] = r


@njit_noalloc
def integral_rate_t(rL0, rL1, rL2, refL0, xi0, xi1, xi2, xi_max):
    """:func:`integral_rate` of scalars (``refL0`` a 3-tuple), as a 3-tuple: no views."""
    r0 = _clamped_rate(rL0 - refL0[0], xi0, xi_max)
    r1 = _clamped_rate(rL1 - refL0[1], xi1, xi_max)
    r2 = _clamped_rate(rL2 - refL0[2], xi2, xi_max)
    return r0, r1, r2


@njit_noalloc
def _clamped_rate(r, xi, xi_max):
    if (xi >= xi_max and r > 0.0) or (xi <= -xi_max and r < 0.0):
        return 0.0
    return r


@njit(cache=True)
def load_thrust_command(rQ, vQ, rL, vL, refL, mQ, mL, L, g, kp, kd, k, kE, C, ki, xi, xi_rate):
    """Thrust vector that steers the load along ``r_L^d``, taut cable.

    ``refL`` is (7, 3): load reference position (m) and derivatives 1..6. Gains:
    ``kp`` (1/s²), ``kd`` (1/s) of eq. 19; ``k = k_ψL`` (1/s), ``kE = k_EψL`` (1/s),
    ``C = C_ψL`` (1/s²). Integral action (beyond the paper): ``ki`` (1/s³) on
    ``ξ = ∫ e_r dt`` (m s), ``r̈_s = r̈_L^d - k_d ė_r - k_p e_r - k_i ξ``, with
    ``xi_rate`` its current rate (``e_r``, or 0 where anti-windup holds it).
    Returns ``(U_d, q_zd, psi_L, V_L, Vdot_rhs, |E|)``.
    """
    qzd = np.empty(3)
    Ud, psi, V, Vdot, En = load_thrust_command_into(
        rQ, vQ, rL, vL, refL, mQ, mL, L, g, kp, kd, k, kE, C, ki, xi, xi_rate, qzd,
        np.empty((LOAD_ROWS, 3)),
    )  # fmt: skip
    return Ud, qzd, psi, V, Vdot, En


@njit_noalloc
def _cross_t(a, b):
    """``a × b`` of two 3-tuples, as a 3-tuple."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit_noalloc(forceinline=True)
def load_thrust_command_into(
    rQ, vQ, rL, vL, refL, mQ, mL, L, g, kp, kd, k, kE, C, ki, xi, xi_rate, qzd, work
):
    """:func:`load_thrust_command` writing ``q_zd`` into ``qzd`` (3,); ``work`` holds
    ``LOAD_ROWS`` rows of 3. Returns ``(U_d, psi_L, V_L, Vdot_rhs, |E|)``."""
    Gj = work[0:3]  # Taylor coefficients of G
    qj = work[3:6]
    jwork = work[30:33]
    # 3-vectors as tuples, kept in registers (chosen when a sliced row still cost an
    # atomic reference count, see slungload._jit)
    _, q, _, qdot = cable_geometry_t(rQ, vQ, rL, vL)
    om = _cross_t(q, qdot)
    mp = mQ + mL
    e = (rL[0] - refL[0, 0], rL[1] - refL[0, 1], rL[2] - refL[0, 2])
    ev = (vL[0] - refL[1, 0], vL[1] - refL[1, 1], vL[2] - refL[1, 2])
    G00 = mp * (refL[2, 0] - kd * ev[0] - kp * e[0] - ki * xi[0])
    G01 = mp * (refL[2, 1] - kd * ev[1] - kp * e[1] - ki * xi[1])
    G02 = mp * (refL[2, 2] - kd * ev[2] - kp * e[2] - ki * xi[2])
    G02 += mp * g
    Gj[0, 0] = G00
    Gj[0, 1] = G01
    Gj[0, 2] = G02
    Gq = G00 * q[0] + G01 * q[1] + G02 * q[2]
    aL = ((Gq / mp) * q[0], (Gq / mp) * q[1], (Gq / mp) * q[2] - g)
    G10 = mp * (refL[3, 0] - kd * (aL[0] - refL[2, 0]) - kp * ev[0] - ki * xi_rate[0])
    G11 = mp * (refL[3, 1] - kd * (aL[1] - refL[2, 1]) - kp * ev[1] - ki * xi_rate[1])
    G12 = mp * (refL[3, 2] - kd * (aL[2] - refL[2, 2]) - kp * ev[2] - ki * xi_rate[2])
    Gj[1, 0] = G10
    Gj[1, 1] = G11
    Gj[1, 2] = G12
    G1q = G10 * q[0] + G11 * q[1] + G12 * q[2]
    G0qd = G00 * qdot[0] + G01 * qdot[1] + G02 * qdot[2]
    aLdot = (
        ((G1q + G0qd) * q[0] + Gq * qdot[0]) / mp,
        ((G1q + G0qd) * q[1] + Gq * qdot[1]) / mp,
        ((G1q + G0qd) * q[2] + Gq * qdot[2]) / mp,
    )
    # (ξ̈ = ė_r, except at the anti-windup bound, where the law is not differentiable)
    for i in range(3):
        G2 = mp * (
            refL[4, i] - kd * (aLdot[i] - refL[3, i]) - kp * (aL[i] - refL[2, i]) - ki * ev[i]
        )
        Gj[2, i] = 0.5 * G2
    jet_normalize_into(Gj, qj, jwork)
    qd = (qj[0, 0], qj[0, 1], qj[0, 2])
    qd_dot = (qj[1, 0], qj[1, 1], qj[1, 2])
    qd_ddot = (2.0 * qj[2, 0], 2.0 * qj[2, 1], 2.0 * qj[2, 2])
    omd = _cross_t(qd, qd_dot)
    omd_dot = _cross_t(qd, qd_ddot)

    c = q[0] * qd[0] + q[1] * qd[1] + q[2] * qd[2]
    psi = 1.0 - c
    eq = (c * q[0] - qd[0], c * q[1] - qd[1], c * q[2] - qd[2])  # q × (q × q_d)
    dom = (om[0] - omd[0], om[1] - omd[1], om[2] - omd[2])
    eom = _cross_t(dom, q)
    s = 2.0 - psi
    ks = k / s
    E = (eom[0] + ks * eq[0], eom[1] + ks * eq[1], eom[2] + ks * eq[2])
    psidot = eq[0] * eom[0] + eq[1] * eom[1] + eq[2] * eom[2]
    qdot_qd = qdot[0] * qd[0] + qdot[1] * qd[1] + qdot[2] * qd[2]
    q_qddot = q[0] * qd_dot[0] + q[1] * qd_dot[1] + q[2] * qd_dot[2]
    a2 = qdot_qd + q_qddot
    eq_dot = (
        a2 * q[0] + c * qdot[0] - qd_dot[0],
        a2 * q[1] + c * qdot[1] - qd_dot[1],
        a2 * q[2] + c * qdot[2] - qd_dot[2],
    )
    c1 = _cross_t(omd_dot, q)
    c2 = _cross_t(dom, qdot)
    kp2 = k * psidot / (s * s)
    H = (
        c1[0] - c2[0] - ks * eq_dot[0] - kp2 * eq[0],
        c1[1] - c2[1] - ks * eq_dot[1] - kp2 * eq[1],
        c1[2] - c2[2] - ks * eq_dot[2] - kp2 * eq[2],
    )
    Hq = H[0] * q[0] + H[1] * q[1] + H[2] * q[2]
    qd2 = qdot[0] ** 2 + qdot[1] ** 2 + qdot[2] ** 2
    B = Gq - mQ * L * qd2  # F·q_L, eq. 21 with the corrected eq. 18
    mQL = mQ * L
    f0 = mQL * (H[0] - Hq * q[0] - C * eq[0] - kE * E[0]) + B * q[0]
    f1 = mQL * (H[1] - Hq * q[1] - C * eq[1] - kE * E[1]) + B * q[1]
    f2 = mQL * (H[2] - Hq * q[2] - C * eq[2] - kE * E[2]) + B * q[2]
    Ud = np.sqrt(f0**2 + f1**2 + f2**2)
    qzd[0] = f0 / Ud
    qzd[1] = f1 / Ud
    qzd[2] = f2 / Ud
    E2 = E[0] ** 2 + E[1] ** 2 + E[2] ** 2
    V = C * psi + 0.5 * E2
    Vdot = -k * C * psi - kE * E2
    return Ud, psi, V, Vdot, np.sqrt(E2)
