"""The paper's sufficient conditions for convergence (eqs. 28, 41, 51).

Each function says whether its inequality holds for a gain set and the state it is
about (the start of a phase for eqs. 28 and 41). They are sufficient, not necessary:
a run can succeed with a condition violated, and the report says which held.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class ConditionResult:
    """Outcome of one inequality: ``held``, its two sides, and a note."""

    equation: str
    held: bool
    lhs: float
    rhs: float
    note: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def eq28_cable_direction(C_psi_L: float, E0: float, psi0: float) -> ConditionResult:
    """Eq. 28: ``C_ψL > ½|E_ψL(0)|²/(2 - ψ_L(0))`` keeps ``ψ_L`` away from 2.

    Parameters
    ----------
    C_psi_L : float
        The gain ``C_ψL`` (the left-hand side).
    E0 : float
        ``|E_ψL(0)|``, the cable direction's rate error (rad/s) at the start of the phase.
    psi0 : float
        ``ψ_L(0)``, the cable direction's error function (dimensionless, in [0, 2]) there.

    Returns
    -------
    ConditionResult
        Equation ``"28"``, whether it held, ``lhs = C_ψL`` and the right-hand side
        (infinite if ``ψ_L(0) >= 2``).
    """
    rhs = 0.5 * E0**2 / (2.0 - psi0) if psi0 < 2.0 else np.inf
    return ConditionResult("28", bool(C_psi_L > rhs), float(C_psi_L), float(rhs))


def eq41_attitude(C_psi_R: float, E0: float, psi0: float, phase: str) -> ConditionResult:
    """Eq. 41: ``C_ψR > ½|E_ψR(0)|²/(2 - ψ_R(0))`` keeps ``ψ_R`` away from 2.

    Parameters
    ----------
    C_psi_R : float
        The gain ``C_ψR`` (the left-hand side).
    E0 : float
        ``|E_ψR(0)|``, the attitude's rate error (rad/s) at the start of the phase.
    psi0 : float
        ``ψ_R(0)``, the attitude's error function (dimensionless, in [0, 2]) there.
    phase : str
        The phase's name, shown in the equation's label.

    Returns
    -------
    ConditionResult
        Equation ``"41 (phase)"``, whether it held, ``lhs = C_ψR`` and the right-hand
        side (infinite if ``ψ_R(0) >= 2``).
    """
    rhs = 0.5 * E0**2 / (2.0 - psi0) if psi0 < 2.0 else np.inf
    return ConditionResult(f"41 ({phase})", bool(C_psi_R > rhs), float(C_psi_R), float(rhs))


def _lambda_min(M: np.ndarray) -> float:
    S = 0.5 * (M + M.T)
    if not np.all(np.isfinite(S)):  # gains beyond float range (1e308): no bound to give
        return -np.inf
    return float(np.linalg.eigvalsh(S)[0])


def eq51_margin(
    C_rL: float,
    kp: float,
    kd: float,
    k_psi_L: float,
    C_psi_L: float,
    k_E_psi_L: float,
    alpha: float,
) -> float:
    """``λ_min(M_ψL) - ‖M_rL,ψL‖²/(4 λ_min(M_rL))`` of eq. 51 for one ``C_rL`` (eq. 50).

    Parameters
    ----------
    C_rL : float
        The coupling constant ``C_rL`` of eq. 50.
    kp : float
        The load position gain ``k_p``.
    kd : float
        The load velocity gain ``k_d``.
    k_psi_L : float
        The gain ``k_ψL``.
    C_psi_L : float
        The gain ``C_ψL``.
    k_E_psi_L : float
        The gain ``k_EψL``.
    alpha : float
        ``α`` (m/s^2), the bound of ``|F|/(m_Q + m_L)`` over the phase.

    Returns
    -------
    float
        The margin; positive where eq. 51 holds, ``-inf`` if ``λ_min(M_rL) <= 0``.
    """
    M_r = np.array([[kp * C_rL, -0.5 * C_rL * kd], [-0.5 * C_rL * kd, kd - C_rL]])
    M_psi = np.diag([k_psi_L * C_psi_L, k_E_psi_L])
    M_x = np.diag([C_rL * alpha, alpha])
    lam_r = _lambda_min(M_r)
    if lam_r <= 0.0:
        return -np.inf
    return _lambda_min(M_psi) - np.linalg.norm(M_x, 2) ** 2 / (4.0 * lam_r)


def eq51_load(
    kp: float, kd: float, k_psi_L: float, C_psi_L: float, k_E_psi_L: float, alpha: float
) -> ConditionResult:
    """Eq. 51: is there a ``C_rL`` meeting both inequalities?

    ``α`` bounds ``|F|/(m_Q + m_L)`` over the phase (eq. 48 divides ``|F|`` by the
    total mass; eq. 50 prints ``α = max|F|`` without it, a unit slip). ``C_rL`` is
    searched on a fine grid of its admissible interval
    ``0 < C_rL < min{√k_p, k_d, 4 k_p k_d/(k_d² + k_p)}``; the best margin is reported.

    Parameters
    ----------
    kp : float
        The load position gain ``k_p``.
    kd : float
        The load velocity gain ``k_d``.
    k_psi_L : float
        The gain ``k_ψL``.
    C_psi_L : float
        The gain ``C_ψL``.
    k_E_psi_L : float
        The gain ``k_EψL``.
    alpha : float
        ``α`` (m/s^2), the bound of ``|F|/(m_Q + m_L)`` over the phase.

    Returns
    -------
    ConditionResult
        Equation ``"51"``, whether the best margin is positive, ``lhs = λ_min(M_ψL)``,
        ``rhs = lhs - best margin``, and a note with the best ``C_rL``, its interval and
        ``α`` (m/s^2).
    """
    # 4 k_p k_d / (k_d² + k_p), written so that k_d near the float range cannot overflow
    c_max = min(np.sqrt(kp), kd, 4 * kp / (kd + kp / kd))
    grid = np.linspace(0.0, c_max, 2002)[1:-1]
    with np.errstate(over="ignore", invalid="ignore"):  # gains near the float range
        margins = [eq51_margin(c, kp, kd, k_psi_L, C_psi_L, k_E_psi_L, alpha) for c in grid]
    margins = [m if np.isfinite(m) else -np.inf for m in margins]
    i = int(np.argmax(margins))
    best = float(margins[i])
    lam_psi = min(k_psi_L * C_psi_L, k_E_psi_L)
    return ConditionResult(
        "51",
        bool(best > 0.0),
        float(lam_psi),
        float(lam_psi - best),
        note=f"best C_rL = {grid[i]:.4g} of (0, {c_max:.4g}), alpha = {alpha:.4g} m/s^2",
    )
