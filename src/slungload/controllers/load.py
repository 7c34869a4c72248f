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

from slungload.jets import desired_rotation_jet, jet_normalize, rotation_jet_omega
from slungload.models.contact import cable_geometry


@njit(cache=True)
def reference_attitude_feedforward(refL, yaw, mQ, mL, L, g):
    """``Ω_d``, ``Ω̇_d`` of the flat reference (taut cable, perfect tracking).

    Along the reference, ``q_L = h/|h|`` with ``h = r̈_L^d + g e3`` and the thrust vector
    is ``(m_Q + m_L) h + m_Q L q̈_L``; two more derivatives of that need ``r_L^d`` up to
    its sixth derivative. ``refL`` is (7, 3).
    """
    K = 4
    hj = np.zeros((K + 1, 3))
    fact = 1.0
    for k in range(K + 1):
        if k > 0:
            fact *= k
        hj[k] = refL[k + 2] / fact
    hj[0, 2] += g
    qj = jet_normalize(hj)
    fj = np.zeros((3, 3))
    mp = mQ + mL
    for k in range(3):
        # Taylor coefficients of q̈ are (k+1)(k+2) c_{k+2}
        fj[k] = mp * hj[k] + mQ * L * (k + 1) * (k + 2) * qj[k + 2]
    b3 = jet_normalize(fj)
    Rj = desired_rotation_jet(b3, yaw)
    Omd, Omd_dot = rotation_jet_omega(Rj[0], Rj[1], Rj[2])
    return Omd, Omd_dot


@njit(cache=True)
def integral_rate(rL, refL0, xi, xi_max):
    """``ξ̇ = e_r = r_L - r_L^d`` (m), held at zero where ``|ξ_i|`` is at its bound and
    the error would push it further (anti-windup by clamping)."""
    rate = rL - refL0
    for i in range(3):
        if (xi[i] >= xi_max and rate[i] > 0.0) or (xi[i] <= -xi_max and rate[i] < 0.0):
            rate[i] = 0.0
    return rate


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
    _, q, _, qdot = cable_geometry(rQ, vQ, rL, vL)
    om = np.cross(q, qdot)
    mp = mQ + mL
    e = rL - refL[0]
    ev = vL - refL[1]
    G0 = mp * (refL[2] - kd * ev - kp * e - ki * xi)
    G0[2] += mp * g
    Gq = G0[0] * q[0] + G0[1] * q[1] + G0[2] * q[2]
    aL = (Gq / mp) * q
    aL[2] -= g
    G1 = mp * (refL[3] - kd * (aL - refL[2]) - kp * ev - ki * xi_rate)
    G1q = G1[0] * q[0] + G1[1] * q[1] + G1[2] * q[2]
    G0qd = G0[0] * qdot[0] + G0[1] * qdot[1] + G0[2] * qdot[2]
    aLdot = ((G1q + G0qd) * q + Gq * qdot) / mp
    # (ξ̈ = ė_r, except at the anti-windup bound, where the law is not differentiable)
    G2 = mp * (refL[4] - kd * (aLdot - refL[3]) - kp * (aL - refL[2]) - ki * ev)
    Gj = np.empty((3, 3))
    Gj[0] = G0
    Gj[1] = G1
    Gj[2] = 0.5 * G2
    qj = jet_normalize(Gj)
    qd = qj[0]
    qd_dot = qj[1]
    qd_ddot = 2.0 * qj[2]
    omd = np.cross(qd, qd_dot)
    omd_dot = np.cross(qd, qd_ddot)

    c = q[0] * qd[0] + q[1] * qd[1] + q[2] * qd[2]
    psi = 1.0 - c
    eq = c * q - qd  # q × (q × q_d)
    dom = om - omd
    eom = np.cross(dom, q)
    s = 2.0 - psi
    E = eom + (k / s) * eq
    psidot = eq[0] * eom[0] + eq[1] * eom[1] + eq[2] * eom[2]
    qdot_qd = qdot[0] * qd[0] + qdot[1] * qd[1] + qdot[2] * qd[2]
    q_qddot = q[0] * qd_dot[0] + q[1] * qd_dot[1] + q[2] * qd_dot[2]
    eq_dot = (qdot_qd + q_qddot) * q + c * qdot - qd_dot
    H = np.cross(omd_dot, q) - np.cross(dom, qdot) - (k / s) * eq_dot - (k * psidot / (s * s)) * eq
    Hq = H[0] * q[0] + H[1] * q[1] + H[2] * q[2]
    A = H - Hq * q - C * eq - kE * E
    qd2 = qdot[0] ** 2 + qdot[1] ** 2 + qdot[2] ** 2
    B = Gq - mQ * L * qd2  # F·q_L, eq. 21 with the corrected eq. 18
    f = mQ * L * A + B * q
    Ud = np.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
    qzd = f / Ud
    E2 = E[0] ** 2 + E[1] ** 2 + E[2] ** 2
    V = C * psi + 0.5 * E2
    Vdot = -k * C * psi - kE * E2
    return Ud, qzd, psi, V, Vdot, np.sqrt(E2)
