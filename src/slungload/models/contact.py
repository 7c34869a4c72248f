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

from slungload._jit import njit_noalloc


@njit(cache=True)
def cable_geometry(rQ, vQ, rL, vL):
    """Cable direction and rates from the Cartesian state.

    Returns ``(d, q, ddot, qdot)``: distance ``|r_Q - r_L|`` (m), unit vector q_L
    (eq. 2, from load to quadrotor), separation rate (m/s) and ``q̇_L`` (1/s).
    """
    d, q, ddot, qdot = cable_geometry_t(rQ, vQ, rL, vL)
    return d, np.array(q), ddot, np.array(qdot)


@njit_noalloc
def cable_geometry_t(rQ, vQ, rL, vL):
    """:func:`cable_geometry` with ``q`` and ``q̇`` as 3-tuples (nothing allocated)."""
    r0 = rQ[0] - rL[0]
    r1 = rQ[1] - rL[1]
    r2 = rQ[2] - rL[2]
    d = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    q0 = r0 / d
    q1 = r1 / d
    q2 = r2 / d
    e0 = vQ[0] - vL[0]
    e1 = vQ[1] - vL[1]
    e2 = vQ[2] - vL[2]
    ddot = e0 * q0 + e1 * q1 + e2 * q2
    qdot = ((e0 - ddot * q0) / d, (e1 - ddot * q1) / d, (e2 - ddot * q2) / d)
    return d, (q0, q1, q2), ddot, qdot


@njit(cache=True)
def constrained_accelerations(
    FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground=0, DL=(0.0, 0.0, 0.0), mu=0.0
):
    """Accelerations of quadrotor and load with the active contact constraints.

    ``FQ``, ``FL`` (N) are all external forces but the cable, the surface and the
    wind's drag on the load ``DL`` (N). Taut cable: the relative acceleration along the
    cable keeps ``d̈ = 0`` (eq. 5 differentiated twice); load on the surface
    (``ground``): ``z̈_L = 0``; quadrotor on the surface (``qground``, its landing gear):
    ``z̈_Q = 0``. Solving them for the tension T and the normal forces N (on the load)
    and N_Q (on the quadrotor) gives, with ``w = (|ṙ|² - ḋ²)/d`` (which is ``L|q̇_L|²``,
    the centripetal term of the corrected eq. 6) and ``g_L``, ``g_Q`` 1 for a body on
    the surface, else 0::

        T   = [(F_Q·q - g_Q F_Qz q_z)/m_Q - (F_L·q - g_L F_Lz q_z)/m_L + w]
              / [(1 - g_Q q_z²)/m_Q + (1 - g_L q_z²)/m_L]
        N   = -F_Lz - T q_z                            (load on the surface)
        N_Q = -F_Qz + T q_z                            (quadrotor on the surface)

    With both bodies in the air, ``T = m_Q m_L/(m_Q+m_L) (F_Q/m_Q - F_L/m_L)·q + ...``,
    which for the design model is the paper-notes' ``T = m_L (U q_L·q_z + m_Q L|q̇_L|²)
    /(m_Q + m_L)``. The returned forces are what the constraints need; they may be
    negative, which is what the guards of the hybrid integrator watch. The surface is
    frictionless for the cable and pushes at the body's centre (docs/model-choices.md),
    so the quadrotor's rotation is not touched.

    **The drag on a resting load.** Its vertical part acts; friction holds its
    horizontal part ``D_h`` up to ``mu N`` (Coulomb). Beyond, the load is pushed by
    ``D_h - mu N u`` (``u = D_h/|D_h|``), and as that changes T, N is solved with it:
    ``N = N_D / (1 + k)``, ``k = mu q_z (u·q_h) / (m_L den)``, ``N_D`` the normal force
    under the whole drag, ``den`` the denominator of T. At ``N = 0`` the load feels the
    whole drag, as in the air: lift-off and landing see the same forces, so a load at
    zero normal force does not chatter between the two.

    Returns ``(aQ, aL, T, N, N_Q)``.
    """
    aQ, aL, T, N, NQ = constrained_accelerations_t(
        (FQ[0], FQ[1], FQ[2]), (FL[0], FL[1], FL[2]), mQ, mL, rQ, vQ, rL, vL, taut, ground,
        qground, (DL[0], DL[1], DL[2]), mu,
    )  # fmt: skip
    return np.array(aQ), np.array(aL), T, N, NQ


@njit_noalloc(forceinline=True)
def constrained_accelerations_t(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, DL, mu):
    """:func:`constrained_accelerations` on 3-tuples: ``FQ``, ``FL``, ``DL`` in,
    ``aQ``, ``aL`` out (m/s²), so the right-hand side allocates nothing."""
    if ground:  # friction holds the horizontal drag (unless it cannot, below)
        FL = (FL[0], FL[1], FL[2] + DL[2])
    else:
        FL = (FL[0] + DL[0], FL[1] + DL[1], FL[2] + DL[2])
    T = 0.0
    q0 = 0.0
    q1 = 0.0
    q2 = 0.0
    den = 1.0
    if taut:
        d, q, ddot, _ = cable_geometry_t(rQ, vQ, rL, vL)
        q0, q1, q2 = q
        e0 = vQ[0] - vL[0]
        e1 = vQ[1] - vL[1]
        e2 = vQ[2] - vL[2]
        w = (e0**2 + e1**2 + e2**2 - ddot * ddot) / d
        fq = FQ[0] * q0 + FQ[1] * q1 + FQ[2] * q2
        fl = FL[0] * q0 + FL[1] * q1 + FL[2] * q2
        den_q = 1.0 / mQ
        den_l = 1.0 / mL
        # a body on the surface moves only across it: its vertical share drops out
        if qground:
            fq -= FQ[2] * q2
            den_q *= 1.0 - q2 * q2
        if ground:
            fl -= FL[2] * q2
            den_l *= 1.0 - q2 * q2
        den = den_q + den_l
        T = (fq / mQ - fl / mL + w) / den
    N = -FL[2] - T * q2 if ground else 0.0
    if ground:
        dh = np.sqrt(DL[0] * DL[0] + DL[1] * DL[1])
        if dh > mu * N and dh > 0.0:
            # friction cannot hold the drag: it slides the load, friction mu N against it
            u0 = DL[0] / dh
            u1 = DL[1] / dh
            if taut:
                uq = u0 * q0 + u1 * q1
                T_D = T - (DL[0] * q0 + DL[1] * q1) / (mL * den)
                N_D = -FL[2] - T_D * q2
                N = N_D / (1.0 + mu * q2 * uq / (mL * den))
                T = T_D + mu * max(N, 0.0) * uq / (mL * den)
                N = -FL[2] - T * q2
            f = mu * max(N, 0.0)
            FL = (FL[0] + DL[0] - f * u0, FL[1] + DL[1] - f * u1, FL[2])
    NQ = -FQ[2] + T * q2 if qground else 0.0
    aQ = ((FQ[0] - T * q0) / mQ, (FQ[1] - T * q1) / mQ, (FQ[2] - T * q2 + NQ) / mQ)
    aL = ((FL[0] + T * q0) / mL, (FL[1] + T * q1) / mL, (FL[2] + T * q2 + N) / mL)
    return aQ, aL, T, N, NQ


@njit(cache=True)
def cable_impulse(vQ, vL, q, mQ, mL, surface_holds, quad_holds=False):
    """Inelastic jerk of the cable going taut, eqs. 9-10 (with the surface).

    The impulse ``J`` along ``q_L`` removes the separation speed ``ḋ = (v_Q - v_L)·q_L``
    and leaves the components across the cable unchanged. In the air this is exactly
    eqs. 9-10: both bodies end with the common speed
    ``v' = (m_Q v_Q + m_L v_L)·q_L/(m_Q + m_L)`` along the cable. If the load rests on
    the surface and ``surface_holds`` (the impulse would push it into the surface,
    ``q_z < 0``, or lift it too gently to leave, see ``integration.resting_speed``),
    the surface takes the vertical part, so only the horizontal part of ``q_L`` moves
    the load; ``quad_holds`` says the same of the quadrotor resting on the surface.
    With ``p_Q``, ``p_L`` the parts of ``q_L`` that move each body::

        J = ḋ / (q_L·p_Q/m_Q + q_L·p_L/m_L),   v_Q' = v_Q - J p_Q/m_Q,   v_L' = v_L + J p_L/m_L

    Returns ``(J, vQ', vL')``, J in N s (0 when the cable is not stretching).
    """
    J, vQn, vLn = cable_impulse_t(vQ, vL, (q[0], q[1], q[2]), mQ, mL, surface_holds, quad_holds)
    return J, np.array(vQn), np.array(vLn)


@njit_noalloc
def cable_impulse_t(vQ, vL, q, mQ, mL, surface_holds, quad_holds):
    """:func:`cable_impulse` with ``q`` and the new velocities as 3-tuples."""
    ddot = (vQ[0] - vL[0]) * q[0] + (vQ[1] - vL[1]) * q[1] + (vQ[2] - vL[2]) * q[2]
    if ddot <= 0.0:
        return 0.0, (vQ[0], vQ[1], vQ[2]), (vL[0], vL[1], vL[2])
    pz = 0.0 if surface_holds else q[2]
    qz = 0.0 if quad_holds else q[2]
    h = q[0] * q[0] + q[1] * q[1]
    # q_L·p_Q is 1 for a quadrotor in the air (|q_L| = 1; written so, not recomputed)
    w = (h if quad_holds else 1.0) / mQ + (h + pz * q[2]) / mL
    J = ddot / w
    a = J / mQ
    b = J / mL
    vQn = (vQ[0] - a * q[0], vQ[1] - a * q[1], vQ[2] - a * qz)
    return J, vQn, (vL[0] + b * q[0], vL[1] + b * q[1], vL[2] + b * pz)


@njit_noalloc(python=True)
def kinetic_energy(vQ, vL, mQ, mL):
    """Translational kinetic energy of quadrotor and load (J)."""
    return 0.5 * mQ * (vQ[0] ** 2 + vQ[1] ** 2 + vQ[2] ** 2) + 0.5 * mL * (
        vL[0] ** 2 + vL[1] ** 2 + vL[2] ** 2
    )


@njit_noalloc(python=True)
def project_taut(rQ, vQ, rL, vL, mQ, mL, L, ground, qground=0):
    """Put a taut state back on the constraint manifold of eq. 5.

    RK4 keeps ``|r_Q - r_L| = L`` only to its truncation error; this moves both bodies
    along the cable, mass-weighted so the centre of mass and the linear momentum are
    unchanged, until the length and the relative speed along the cable are exact. With
    one body on the surface (``ground``: the load, ``qground``: the quadrotor) only the
    other moves; with both there the cable lies along the surface and both move,
    mass-weighted, along it. Works in place.
    """
    d, q, ddot, _ = cable_geometry_t(rQ, vQ, rL, vL)
    delta = d - L
    if ground and not qground:
        aq = 1.0
        al = 0.0
    elif qground and not ground:
        aq = 0.0
        al = 1.0
    else:
        aq = mL / (mQ + mL)
        al = mQ / (mQ + mL)
    for i in range(3):
        rQ[i] -= aq * delta * q[i]
        rL[i] += al * delta * q[i]
        vQ[i] -= aq * ddot * q[i]
        vL[i] += al * ddot * q[i]
