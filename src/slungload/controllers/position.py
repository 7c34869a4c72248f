"""Quadrotor position tracking with a slack cable (Sec. 4.2, eqs. 32-33).

``f = r̈_Q^s + g e3`` with ``r̈_Q^s = r̈_Q^d - k_d ė_rQ - k_p e_rQ`` (eq. 33) sets the
thrust ``U = m_Q |f|`` and its direction ``q_zQ^d = f/|f|`` (eq. 32). The attitude
feedforward ``Ω_d``, ``Ω̇_d`` is the exact time derivative of ``R_d(q_zQ^d, ψ_d)``
(eqs. 34-36), feedback terms included: ``ḟ`` and ``f̈`` need the quadrotor's
acceleration and jerk, which the design model gives from the state and the thrust
just computed (``a = U q_z/m_Q - g e3``, ``j = (U̇ q_z + U R(Ω × e3))/m_Q``), so no
finite differences enter. Derivation: docs/derivations.md.

Integral action (the motor-aware controller only, docs/motor-aware.md):
``r̈_Q^s = r̈_Q^d - k_d ė - k_p e - k_i ξ`` with ``ξ̇ = e`` (``xi_rate``, 0 where the
anti-windup holds it); its derivatives enter the feedforward as the other terms do. With
``k_i = 0`` the arithmetic is the paper's exactly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.jets import DESIRED_ROTATION_ROWS, attitude_from_thrust_jet_into

#: rows of 3 of scratch that :func:`thrust_direction_command_into` needs
POSITION_ROWS = 12 + max(3 * DESIRED_ROTATION_ROWS, 6)


@njit(cache=True)
def thrust_direction_command(
    rQ, vQ, R, Om, ref, yaw, mQ, g, kp, kd, ki=0.0, xi=(0.0, 0.0, 0.0), xi_rate=(0.0, 0.0, 0.0)
):
    """Thrust and desired attitude with its exact derivatives, slack cable.

    ``ref`` is (5, 3): reference position (m) and its derivatives 1..4 (m/s^k).
    ``ki`` (1/s³), ``xi`` (m s), ``xi_rate`` (m): integral action (module doc).
    Returns ``(U, R_d, Ω_d, Ω̇_d)``.
    """
    Rd = np.empty((3, 3))
    Omd = np.empty(3)
    Omd_dot = np.empty(3)
    U = thrust_direction_command_into(
        rQ, vQ, R, Om, ref, yaw, mQ, g, kp, kd, ki, xi, xi_rate, Rd, Omd, Omd_dot,
        np.empty((POSITION_ROWS, 3)),
    )  # fmt: skip
    return U, Rd, Omd, Omd_dot


@njit_noalloc(forceinline=True)
def thrust_direction_command_into(
    rQ, vQ, R, Om, ref, yaw, mQ, g, kp, kd, ki, xi, xi_rate, Rd, Omd, Omd_dot, work
):
    """:func:`thrust_direction_command` writing ``R_d`` (3, 3), ``Ω_d`` and ``Ω̇_d`` (3,)
    into the arrays given; ``work`` holds ``POSITION_ROWS`` rows of 3. Returns ``U`` (N)."""
    fj = work[0:3]  # Taylor coefficients of f (eq. 32)
    # rows 0 and 1 of fj are f and its first coefficient (indexed, not sliced)
    for i in range(3):
        e = rQ[i] - ref[0, i]
        ev = vQ[i] - ref[1, i]
        fj[0, i] = ref[2, i] - kd * ev - kp * e - ki * xi[i]
    fj[0, 2] += g
    nf = np.sqrt(fj[0, 0] ** 2 + fj[0, 1] ** 2 + fj[0, 2] ** 2)
    U = mQ * nf
    Um = U / mQ
    for i in range(3):
        a = Um * R[i, 2]
        if i == 2:
            a -= g
        fj[1, i] = ref[3, i] - kd * (a - ref[2, i]) - kp * (vQ[i] - ref[1, i]) - ki * xi_rate[i]
    Udot = mQ * (fj[0, 0] * fj[1, 0] + fj[0, 1] * fj[1, 1] + fj[0, 2] * fj[1, 2]) / nf
    for i in range(3):
        qz = R[i, 2]
        a = Um * qz
        if i == 2:
            a -= g
        # R (Ω × e3) = R [Ω_y, -Ω_x, 0]
        Rw = R[i, 0] * Om[1] - R[i, 1] * Om[0]
        jerk = (Udot * qz + U * Rw) / mQ
        # (d/dt of ξ̇ = e is ė, where the anti-windup lets ξ move)
        ki_dot = ki * (vQ[i] - ref[1, i]) if xi_rate[i] != 0.0 else 0.0
        f2 = ref[4, i] - kd * (jerk - ref[3, i]) - kp * (a - ref[2, i]) - ki_dot
        fj[2, i] = 0.5 * f2  # Taylor coefficient
    attitude_from_thrust_jet_into(fj, yaw, Rd, Omd, Omd_dot, work[3:])
    return U
