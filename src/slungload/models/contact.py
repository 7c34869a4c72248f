"""Cable and surface: the hybrid part of every plant model (Sec. 2.1-2.3).

Whatever produces the external forces (the design model of eqs. 1-10 or a detailed
evaluation model), the cable and the surface act the same way, so every model calls
these functions. Conventions (paper-notes.md): ``q_L`` points from the load to the
quadrotor; tension ``T >= 0`` pulls the load along ``+q_L`` and the quadrotor along
``-q_L``; the surface is the plane ``z = z_s`` and pushes the load up with ``N >= 0``.
The surface is frictionless (a documented model choice, docs/model-choices.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def cable_geometry(rQ, vQ, rL, vL):
    """Cable direction and rates from the Cartesian state.

    Returns ``(d, q, ddot, qdot)``: distance ``|r_Q - r_L|`` (m), unit vector q_L
    (eq. 2, from load to quadrotor), separation rate (m/s) and ``q̇_L`` (1/s).
    """
    r = rQ - rL
    d = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    q = r / d
    rel = vQ - vL
    ddot = rel[0] * q[0] + rel[1] * q[1] + rel[2] * q[2]
    qdot = (rel - ddot * q) / d
    return d, q, ddot, qdot


@njit(cache=True)
def constrained_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground):
    """Accelerations of quadrotor and load with the active contact constraints.

    ``FQ``, ``FL`` (N) are all external forces but the cable and the surface.
    Taut cable: the relative acceleration along the cable keeps ``d̈ = 0`` (eq. 5
    differentiated twice); load on the surface: ``z̈_L = 0``. Solving both for the
    tension T and the normal force N gives, with ``w = (|ṙ|² - ḋ²)/d`` (which is
    ``L|q̇_L|²``, the centripetal term of the corrected eq. 6)::

        T = [F_Q·q/m_Q - (F_L·q - F_Lz q_z)/m_L + w] / [1/m_Q + (1 - q_z²)/m_L]
        N = -F_Lz - T q_z                                    (load on the surface)

    and, with the load in the air, ``T = m_Q m_L/(m_Q+m_L) (F_Q/m_Q - F_L/m_L)·q + ...``,
    which for the design model is the paper-notes' ``T = m_L (U q_L·q_z + m_Q L|q̇_L|²)
    /(m_Q + m_L)``. The returned T and N are what the constraints need; they may be
    negative, which is what the guards of the hybrid integrator watch.

    Returns ``(aQ, aL, T, N)``.
    """
    T = 0.0
    N = 0.0
    q = np.zeros(3)
    if taut:
        d, q, ddot, qdot = cable_geometry(rQ, vQ, rL, vL)
        rel = vQ - vL
        w = (rel[0] ** 2 + rel[1] ** 2 + rel[2] ** 2 - ddot * ddot) / d
        fq = (FQ[0] * q[0] + FQ[1] * q[1] + FQ[2] * q[2]) / mQ
        flq = FL[0] * q[0] + FL[1] * q[1] + FL[2] * q[2]
        if ground:
            T = (fq - (flq - FL[2] * q[2]) / mL + w) / (1.0 / mQ + (1.0 - q[2] * q[2]) / mL)
            N = -FL[2] - T * q[2]
        else:
            T = (fq - flq / mL + w) / (1.0 / mQ + 1.0 / mL)
    elif ground:
        N = -FL[2]
    aQ = (FQ - T * q) / mQ
    aL = (FL + T * q) / mL
    aL[2] += N / mL
    return aQ, aL, T, N


@njit(cache=True)
def cable_impulse(vQ, vL, q, mQ, mL, surface_holds):
    """Inelastic jerk of the cable going taut, eqs. 9-10 (with the surface).

    The impulse ``J`` along ``q_L`` removes the separation speed ``ḋ = (v_Q - v_L)·q_L``
    and leaves the components across the cable unchanged. In the air this is exactly
    eqs. 9-10: both bodies end with the common speed
    ``v' = (m_Q v_Q + m_L v_L)·q_L/(m_Q + m_L)`` along the cable. If the load rests on
    the surface and ``surface_holds`` (the impulse would push it into the surface,
    ``q_z < 0``, or lift it too gently to leave, see ``integration.resting_speed``),
    the surface takes the vertical part, so only the horizontal part of ``q_L`` moves
    the load. Returns ``(J, vQ', vL')``, J in N s (0 when the cable is not stretching).
    """
    ddot = (vQ[0] - vL[0]) * q[0] + (vQ[1] - vL[1]) * q[1] + (vQ[2] - vL[2]) * q[2]
    if ddot <= 0.0:
        return 0.0, vQ.copy(), vL.copy()
    pq = q.copy()
    if surface_holds:
        pq[2] = 0.0
    w = 1.0 / mQ + (pq[0] * q[0] + pq[1] * q[1] + pq[2] * q[2]) / mL
    J = ddot / w
    return J, vQ - (J / mQ) * q, vL + (J / mL) * pq


@njit(cache=True)
def kinetic_energy(vQ, vL, mQ, mL):
    """Translational kinetic energy of quadrotor and load (J)."""
    return 0.5 * mQ * (vQ[0] ** 2 + vQ[1] ** 2 + vQ[2] ** 2) + 0.5 * mL * (
        vL[0] ** 2 + vL[1] ** 2 + vL[2] ** 2
    )


@njit(cache=True)
def project_taut(rQ, vQ, rL, vL, mQ, mL, L, ground):
    """Put a taut state back on the constraint manifold of eq. 5.

    RK4 keeps ``|r_Q - r_L| = L`` only to its truncation error; this moves both bodies
    along the cable, mass-weighted so the centre of mass and the linear momentum are
    unchanged, until the length and the relative speed along the cable are exact. With
    the load on the surface only the quadrotor moves. Works in place.
    """
    d, q, ddot, _ = cable_geometry(rQ, vQ, rL, vL)
    delta = d - L
    if ground:
        aq = 1.0
        al = 0.0
    else:
        aq = mL / (mQ + mL)
        al = mQ / (mQ + mL)
    for i in range(3):
        rQ[i] -= aq * delta * q[i]
        rL[i] += al * delta * q[i]
        vQ[i] -= aq * ddot * q[i]
        vL[i] += al * ddot * q[i]
