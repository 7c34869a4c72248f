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

from slungload.geometry import e_R, e_R_dot, psi_R


@njit(cache=True)
def attitude_control(R, Om, Rd, Omd, Omd_dot, k, kE, C, J):
    """Torque (N m) tracking ``R_d`` with feedforward ``Ω_d``, ``Ω̇_d`` (rad/s, rad/s²).

    ``k, kE, C`` are ``k_ψR``, ``k_EψR`` (1/s) and ``C_ψR`` (1/s²), already divided
    by ε where the gain reading says so; ``J`` the inertia diagonal (kg m²).
    Returns ``(tau, psi, V, Vdot_rhs, |E|)`` with ``V`` of eq. 37 and ``Vdot_rhs`` the
    right side of eq. 40.
    """
    psi = psi_R(R, Rd)
    eR = e_R(R, Rd)
    RtRd = R.T @ Rd
    w_d = RtRd @ Omd
    eOm = Om - w_d
    s = 2.0 - psi
    E = eOm + (k / s) * eR
    psidot = eR[0] * eOm[0] + eR[1] * eOm[1] + eR[2] * eOm[2]
    eRdot = e_R_dot(R, Rd, eOm)
    B = -np.cross(Om, w_d) + RtRd @ Omd_dot
    Omdot = B - (k / s) * eRdot - (k * psidot / (s * s)) * eR - C * eR - kE * E
    JOm = J * Om
    tau = J * Omdot + np.cross(Om, JOm)
    E2 = E[0] * E[0] + E[1] * E[1] + E[2] * E[2]
    V = C * psi + 0.5 * E2
    Vdot = -k * C * psi - kE * E2
    return tau, psi, V, Vdot, np.sqrt(E2)
