"""The motor-aware controller's taut-phase state feedback (MA7; docs/state-feedback.md).

With ``[gains.motor] state_feedback`` set, the transport with the cable taut flies

    v = v_ref(t) - K e,          v = (U, τ_x, τ_y, τ_z)  (N, N m),

in place of the cascade of eqs. 17-42 (load position → cable direction → attitude).
``K`` (4 × :data:`N_COORDS`) is a gain designed on the linearised plant with the motors
in it (LQR, :mod:`slungload.analysis.state_feedback`, studies/taut_lqr.py); ``e`` is
the state's deviation from the flat reference in the coordinates of the margins' chart
(:class:`slungload.analysis.margins.Chart`, in the order of :data:`COORDS`):

- ``r_Q - r_Q^ref``, ``v_Q - v_Q^ref`` (m, m/s; world frame);
- ``η = Bᵀ(q - q_ref)``, ``ν = Bᵀ(q̇ - q̇_ref)`` (cable direction ``q = (r_Q - r_L)/|r_Q -
  r_L|`` and its rate, 1/s), ``B`` the chart's basis of the plane normal to ``q_ref``;
- ``δ = vee(½(M - Mᵀ))``, ``M = R_refᵀ R`` (rad), and ``Ω - RᵀR_ref Ω_ref`` (rad/s);
- the load's error integral ``ξ`` (m s; as for the cascade: clamped, held while the
  load rests);
- the lead's motor model ``ω̂ - ω̂_ref`` (rad/s), ``ω̂_ref`` eq. 1 inverted at ``v_ref``.

The reference is the flat one of the taut slow model, the same function that gives the
cascade its attitude feedforward (``reference_attitude_feedforward_into``, from ``r_L^d``
and six derivatives): ``q_ref = h/|h|`` with ``h = r̈_L^d + g e3``, ``r_Q^ref = r_L^d + L
q_ref``, thrust vector ``f = (m_Q + m_L) h + m_Q L q̈_ref``, ``U_ref = |f|``, ``R_ref`` the
attitude with third column ``f/|f|`` and the mission's yaw (eqs. 34-35), its ``Ω_ref``,
``Ω̇_ref``, and ``τ_ref = J Ω̇_ref + Ω_ref × J Ω_ref`` (Euler's equation). On the design
model this state and wrench follow the path exactly (tests/test_state_feedback.py). The
controller's other additions act on this wrench as on the cascade's: MA2's climb loss
(``U + c q_z·v_Q``, which MA6's model of the thrust assumes), MA4's lift ramp while the
load rests, and the observers MA5 and MA6 when they are on.

At a hover the law's Jacobian is ``-K`` in the chart (tested), so ``slungload margins``
reads the loop the LQR designed.
"""

from __future__ import annotations

import numpy as np

from slungload._jit import njit_noalloc
from slungload.controllers.load import (
    FEEDFORWARD_ROWS,
    FF_B1,
    FF_B2,
    FF_B3,
    FF_F,
    FF_Q,
    reference_attitude_feedforward_into,
)
from slungload.geometry import skew_vee_tmul_into
from slungload.models.contact import cable_geometry_t
from slungload.models.design import allocate_into
from slungload.models.layout import (
    CM,
    G_SF_K,
    OMG,
    P_G,
    P_JXX,
    P_LEN,
    P_ML,
    P_MQ,
    RL,
    RQ,
    VL,
    VQ,
    XI,
)

#: the coordinates of ``e``, in the order of ``K``'s columns (the margins' chart names)
COORDS: tuple[str, ...] = (
    "x_Q", "y_Q", "z_Q", "vx_Q", "vy_Q", "vz_Q", "eta_1", "eta_2", "nu_1", "nu_2",
    "delta_x", "delta_y", "delta_z", "Omega_x", "Omega_y", "Omega_z", "XI_x", "XI_y",
    "XI_z", "lead_0", "lead_1", "lead_2", "lead_3",
)  # fmt: skip
#: number of coordinates (columns of ``K``)
N_COORDS = len(COORDS)
#: where each block of :data:`COORDS` starts (tested against the names)
E_RQ, E_VQ, E_ETA, E_NU, E_DELTA, E_OMEGA, E_XI, E_LEAD = 0, 3, 6, 8, 10, 13, 16, 19
#: rows of 3 of scratch that :func:`state_feedback_into` needs
STATE_FEEDBACK_ROWS = 15 + FEEDFORWARD_ROWS


@njit_noalloc(python=True)
def tangent_basis_into(q, B):
    """The chart's orthonormal basis (columns of ``B``, (3, 2)) of the plane normal to the
    unit vector ``q``: ``e1`` (or ``e2`` when ``|q_x| ≥ 0.9``) projected, then ``q × b1``."""
    a0, a1 = (1.0, 0.0) if abs(q[0]) < 0.9 else (0.0, 1.0)
    d = a0 * q[0] + a1 * q[1]
    b0 = a0 - d * q[0]
    b1 = a1 - d * q[1]
    b2 = -d * q[2]
    n = np.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    B[0, 0] = b0 / n
    B[1, 0] = b1 / n
    B[2, 0] = b2 / n
    B[0, 1] = q[1] * B[2, 0] - q[2] * B[1, 0]
    B[1, 1] = q[2] * B[0, 0] - q[0] * B[2, 0]
    B[2, 1] = q[0] * B[1, 0] - q[1] * B[0, 0]


@njit_noalloc(forceinline=True)
def _put(ev, j, value):
    """Coordinate ``j`` of ``e``, held in rows of 3: ``ev[j // 3, j % 3] = value``."""
    ev[j // 3, j % 3] = value


@njit_noalloc(python=True)
def state_feedback_into(x, R, ref, yaw, Pc, Gn, tau, Rref, wref, work):
    """MA7 (module doc) at state ``x`` (its attitude also as the 3x3 ``R``) with the load's
    reference ``ref`` (7, 3: ``r_L^d`` and six derivatives, m/s^k).

    Returns the thrust ``U`` (N) and the cable direction's error against the reference,
    ``ψ_L = 1 - q·q_ref`` (eq. 22's function, for the log). Writes the torque into ``tau``
    (3,, N m), the reference attitude into ``Rref`` (3, 3) and the reference rotor speeds
    ``ω̂_ref`` into ``wref`` (4,, rad/s). ``work`` holds :data:`STATE_FEEDBACK_ROWS` rows
    of 3; its first 8 rows hold ``e`` (row-major, the order of :data:`COORDS`) on return.
    """
    mQ = Pc[P_MQ]
    mL = Pc[P_ML]
    L = Pc[P_LEN]
    g = Pc[P_G]
    ev = work[0:8]  # e: coordinate j at ev[j // 3, j % 3]
    Om_ref = work[8]
    Omd_ref = work[9]
    tau_ref = work[10]
    Bt = work[11:14]  # the basis in the first two columns
    delta = work[14]
    sub = work[15:]
    reference_attitude_feedforward_into(ref, yaw, mQ, mL, L, g, Om_ref, Omd_ref, sub)
    f = sub[FF_F]
    U_ref = np.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    for i in range(3):
        Rref[i, 0] = sub[FF_B1, i]
        Rref[i, 1] = sub[FF_B2, i]
        Rref[i, 2] = sub[FF_B3, i]
    q_ref = sub[FF_Q]
    qd_ref = sub[FF_Q + 1]  # the first Taylor coefficient is the derivative
    J0, J1, J2 = Pc[P_JXX], Pc[P_JXX + 1], Pc[P_JXX + 2]
    tau_ref[0] = J0 * Omd_ref[0] + (Om_ref[1] * J2 * Om_ref[2] - Om_ref[2] * J1 * Om_ref[1])
    tau_ref[1] = J1 * Omd_ref[1] + (Om_ref[2] * J0 * Om_ref[0] - Om_ref[0] * J2 * Om_ref[2])
    tau_ref[2] = J2 * Omd_ref[2] + (Om_ref[0] * J1 * Om_ref[1] - Om_ref[1] * J0 * Om_ref[0])
    allocate_into(U_ref, tau_ref, Pc, wref)
    # positions and velocities against r_Q^ref = r_L^d + L q_ref
    for i in range(3):
        _put(ev, E_RQ + i, x[RQ + i] - (ref[0, i] + L * q_ref[i]))
        _put(ev, E_VQ + i, x[VQ + i] - (ref[1, i] + L * qd_ref[i]))
    # the cable direction and its rate (the chart's: q̇ = Π_q (v_Q - v_L)/|r_Q - r_L|)
    _, q, _, qd = cable_geometry_t(
        (x[RQ], x[RQ + 1], x[RQ + 2]), (x[VQ], x[VQ + 1], x[VQ + 2]),
        (x[RL], x[RL + 1], x[RL + 2]), (x[VL], x[VL + 1], x[VL + 2]),
    )  # fmt: skip
    tangent_basis_into(q_ref, Bt)
    for k in range(2):
        _put(
            ev, E_ETA + k,
            Bt[0, k] * (q[0] - q_ref[0]) + Bt[1, k] * (q[1] - q_ref[1])
            + Bt[2, k] * (q[2] - q_ref[2]),
        )  # fmt: skip
        _put(
            ev, E_NU + k,
            Bt[0, k] * (qd[0] - qd_ref[0]) + Bt[1, k] * (qd[1] - qd_ref[1])
            + Bt[2, k] * (qd[2] - qd_ref[2]),
        )  # fmt: skip
    # attitude: δ = vee(½(M - Mᵀ)), M = R_refᵀ R (the attitude law's e_R, eq. 36)
    skew_vee_tmul_into(Rref, R, delta)
    # Ω - Rᵀ R_ref Ω_ref: (Rᵀ w)_i = Σ_k R_ki w_k with w = R_ref Ω_ref
    w_0 = Rref[0, 0] * Om_ref[0] + Rref[0, 1] * Om_ref[1] + Rref[0, 2] * Om_ref[2]
    w_1 = Rref[1, 0] * Om_ref[0] + Rref[1, 1] * Om_ref[1] + Rref[1, 2] * Om_ref[2]
    w_2 = Rref[2, 0] * Om_ref[0] + Rref[2, 1] * Om_ref[1] + Rref[2, 2] * Om_ref[2]
    for i in range(3):
        _put(ev, E_DELTA + i, delta[i])
        _put(ev, E_OMEGA + i, x[OMG + i] - (R[0, i] * w_0 + R[1, i] * w_1 + R[2, i] * w_2))
        _put(ev, E_XI + i, x[XI + i])
    for i in range(4):
        _put(ev, E_LEAD + i, x[CM + i] - wref[i])
    # v = v_ref - K e
    U = U_ref
    for r in range(4):
        acc = 0.0
        for j in range(N_COORDS):
            acc += Gn[G_SF_K + N_COORDS * r + j] * ev[j // 3, j % 3]
        if r == 0:
            U = U_ref - acc
        else:
            tau[r - 1] = tau_ref[r - 1] - acc
    return U, 1.0 - (q[0] * q_ref[0] + q[1] * q_ref[1] + q[2] * q_ref[2])
