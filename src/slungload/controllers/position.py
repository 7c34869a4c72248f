"""Quadrotor position tracking with a slack cable (Sec. 4.2, eqs. 32-33).

``f = r̈_Q^s + g e3`` with ``r̈_Q^s = r̈_Q^d - k_d ė_rQ - k_p e_rQ`` (eq. 33) sets the
thrust ``U = m_Q |f|`` and its direction ``q_zQ^d = f/|f|`` (eq. 32). The attitude
feedforward ``Ω_d``, ``Ω̇_d`` is the exact time derivative of ``R_d(q_zQ^d, ψ_d)``
(eqs. 34-36), feedback terms included: ``ḟ`` and ``f̈`` need the quadrotor's
acceleration and jerk, which the design model gives from the state and the thrust
just computed (``a = U q_z/m_Q - g e3``, ``j = (U̇ q_z + U R(Ω × e3))/m_Q``), so no
finite differences enter. Derivation: docs/derivations.md.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload.jets import desired_rotation_jet, jet_normalize, rotation_jet_omega


@njit(cache=True)
def thrust_direction_command(rQ, vQ, R, Om, ref, yaw, mQ, g, kp, kd):
    """Thrust and desired attitude with its exact derivatives, slack cable.

    ``ref`` is (5, 3): reference position (m) and its derivatives 1..4 (m/s^k).
    Returns ``(U, R_d, Ω_d, Ω̇_d)``.
    """
    e = rQ - ref[0]
    ev = vQ - ref[1]
    f0 = ref[2] - kd * ev - kp * e
    f0[2] += g
    nf = np.sqrt(f0[0] ** 2 + f0[1] ** 2 + f0[2] ** 2)
    U = mQ * nf
    qz = R[:, 2].copy()
    a = (U / mQ) * qz
    a[2] -= g
    f1 = ref[3] - kd * (a - ref[2]) - kp * ev
    Udot = mQ * (f0[0] * f1[0] + f0[1] * f1[1] + f0[2] * f1[2]) / nf
    # R (Ω × e3) = R [Ω_y, -Ω_x, 0]
    Rw = R[:, 0] * Om[1] - R[:, 1] * Om[0]
    jerk = (Udot * qz + U * Rw) / mQ
    f2 = ref[4] - kd * (jerk - ref[3]) - kp * (a - ref[2])
    fj = np.empty((3, 3))
    fj[0] = f0
    fj[1] = f1
    fj[2] = 0.5 * f2  # Taylor coefficient
    b3 = jet_normalize(fj)
    Rj = desired_rotation_jet(b3, yaw)
    Omd, Omd_dot = rotation_jet_omega(Rj[0], Rj[1], Rj[2])
    Rd = Rj[0].copy()
    return U, Rd, Omd, Omd_dot
