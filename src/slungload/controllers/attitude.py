"""Attitude tracking on SO(3) by backstepping (Sec. 4.3, eqs. 34-42, corrected).

With ``ψ_R = ½ tr(I - R_dᵀR)``, ``E = e_Ω + k/(2-ψ_R) e_R`` and
``V = C ψ_R + ½|E|²`` (eq. 37), the angular acceleration

    Ω̇ = B - k/(2-ψ_R) ė_R - k ψ̇_R/(2-ψ_R)² e_R - C e_R - k_E E,
    B = -Ω × (RᵀR_dΩ_d) + RᵀR_dΩ̇_d,

gives ``V̇ = -k C ψ_R - k_E|E|²`` exactly (eq. 40), using ``ψ̇_R = e_R·e_Ω``,
``ė_R = ½(tr(RᵀR_d)I - RᵀR_d)e_Ω`` and ``|e_R|² = ψ_R(2 - ψ_R)``. The printed eq. 38
has the sign of its first term reversed and eq. 42 a stray inverse; the torque is
``τ = J Ω̇ + Ω × JΩ``. Derivation: docs/derivations.md.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.geometry import e_R_dot_into, psi_R, skew_vee_tmul_into, tmul_entry

#: rows of 3 of scratch that :func:`attitude_control_into` needs
ATTITUDE_ROWS = 6


@njit(cache=True)
def attitude_control(R, Om, Rd, Omd, Omd_dot, k, kE, C, J):
    """Torque (N m) tracking ``R_d`` with feedforward ``Ω_d``, ``Ω̇_d`` (rad/s, rad/s²).

    ``k, kE, C`` are ``k_ψR``, ``k_EψR`` (1/s) and ``C_ψR`` (1/s²), already divided
    by ε where the gain reading says so; ``J`` the inertia diagonal (kg m²).
    Returns ``(tau, psi, V, Vdot_rhs, |E|)`` with ``V`` of eq. 37 and ``Vdot_rhs`` the
    right side of eq. 40.
    """
    tau = np.empty(3)
    psi, V, Vdot, En = attitude_control_into(
        R, Om, Rd, Omd, Omd_dot, k, kE, C, J, tau, np.empty((ATTITUDE_ROWS, 3))
    )
    return tau, psi, V, Vdot, En


@njit_noalloc(forceinline=True)
def attitude_control_into(R, Om, Rd, Omd, Omd_dot, k, kE, C, J, tau, work):
    """:func:`attitude_control` writing the torque into ``tau`` (3,); ``work`` holds
    ``ATTITUDE_ROWS`` rows of 3. Returns ``(psi, V, Vdot_rhs, |E|)``."""
    v = work  # rows of 3
    ER, WD, EOM, EE, ERDOT, RFF = 0, 1, 2, 3, 4, 5  # e_R, R^T R_d Ω_d, e_Ω, E, ė_R, R^T R_d Ω̇_d
    psi = psi_R(R, Rd)
    skew_vee_tmul_into(Rd, R, v[ER])  # e_R
    for i in range(3):
        v[WD, i] = 0.0
        v[RFF, i] = 0.0
        for j in range(3):
            Mij = tmul_entry(R, Rd, i, j)
            v[WD, i] += Mij * Omd[j]
            v[RFF, i] += Mij * Omd_dot[j]
    for i in range(3):
        v[EOM, i] = Om[i] - v[WD, i]
    s = 2.0 - psi
    for i in range(3):
        v[EE, i] = v[EOM, i] + (k / s) * v[ER, i]
    psidot = v[ER, 0] * v[EOM, 0] + v[ER, 1] * v[EOM, 1] + v[ER, 2] * v[EOM, 2]
    e_R_dot_into(R, Rd, v[EOM], v[ERDOT])
    # B = -Ω × (RᵀR_dΩ_d) + RᵀR_dΩ̇_d, then Ω̇ and τ = J Ω̇ + Ω × JΩ
    B0 = -(Om[1] * v[WD, 2] - Om[2] * v[WD, 1]) + v[RFF, 0]
    B1 = -(Om[2] * v[WD, 0] - Om[0] * v[WD, 2]) + v[RFF, 1]
    B2 = -(Om[0] * v[WD, 1] - Om[1] * v[WD, 0]) + v[RFF, 2]
    a = k / s
    b = k * psidot / (s * s)
    eR0 = v[ER, 0]
    eR1 = v[ER, 1]
    eR2 = v[ER, 2]
    Omd0 = B0 - a * v[ERDOT, 0] - b * eR0 - C * eR0 - kE * v[EE, 0]
    Omd1 = B1 - a * v[ERDOT, 1] - b * eR1 - C * eR1 - kE * v[EE, 1]
    Omd2 = B2 - a * v[ERDOT, 2] - b * eR2 - C * eR2 - kE * v[EE, 2]
    J0 = J[0] * Om[0]
    J1 = J[1] * Om[1]
    J2 = J[2] * Om[2]
    tau[0] = J[0] * Omd0 + (Om[1] * J2 - Om[2] * J1)
    tau[1] = J[1] * Omd1 + (Om[2] * J0 - Om[0] * J2)
    tau[2] = J[2] * Omd2 + (Om[0] * J1 - Om[1] * J0)
    E2 = v[EE, 0] * v[EE, 0] + v[EE, 1] * v[EE, 1] + v[EE, 2] * v[EE, 2]
    V = C * psi + 0.5 * E2
    Vdot = -k * C * psi - kE * E2
    return psi, V, Vdot, np.sqrt(E2)
