"""The paper's design model (Sec. 2, assumptions 1-5, eqs. 1-10).

Rotor ``i`` makes thrust ``F_i = c_T ω_i²`` and drag torque ``Q_i = c_D ω_i²``
(assumption 1); with the numbering of eq. 1 (rotor 1 on +y, 2 on -x, 3 on -y, 4 on +x,
rotors 1 and 3 spinning about +z)::

    U = c_T Σ ω_i²,  τ_x = d(F_1 - F_3),  τ_y = d(F_2 - F_4),  τ_z = Σ (-1)^i Q_i

The translational dynamics are eqs. 2 and 8 with the cable and surface of
:mod:`slungload.models.contact`; the attitude obeys eq. 3 and ``J Ω̇ = -Ω × JΩ + τ``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.disturbances.wind import drag_force_t
from slungload.models import layout as ly
from slungload.models.layout import (
    MODEL_DESIGN,
    MODEL_SLOW,
    OMG,
    P_ARM,
    P_CD,
    P_CDA_Q,
    P_CT,
    P_G,
    P_JXX,
    P_JYY,
    P_JZZ,
    P_ML,
    P_MQ,
    P_RHO,
    P_WMAX,
    P_WMIN,
    ROT,
    U_QZD,
    U_UD,
    VQ,
)
from slungload.models.spec import Plant

if TYPE_CHECKING:
    from slungload.config import Mission


@njit(cache=True)
def rotor_wrench(w, P):
    """Total thrust U (N) and body torque τ (N m) from rotor speeds ω (rad/s), eq. 1."""
    U, tau = rotor_wrench_t(w, P)
    return U, np.array(tau)


@njit_noalloc
def rotor_wrench_t(w, P):
    """:func:`rotor_wrench` with τ as a 3-tuple (nothing allocated)."""
    cT = P[P_CT]
    cD = P[P_CD]
    d = P[P_ARM]
    f1 = cT * w[0] * w[0]
    f2 = cT * w[1] * w[1]
    f3 = cT * w[2] * w[2]
    f4 = cT * w[3] * w[3]
    U = f1 + f2 + f3 + f4
    k = cD / cT
    return U, (d * (f1 - f3), d * (f2 - f4), k * (-f1 + f2 - f3 + f4))


@njit(cache=True)
def allocate(U, tau, P):
    """Rotor speeds (rad/s) that realise thrust U and torque τ, eq. 1 inverted.

    Each ω_i² is clipped to the rotor-speed limits, so the wrench is met only while no
    rotor saturates. Returns ``(w, saturated)``.
    """
    w = np.empty(4)
    sat = allocate_into(U, tau, P, w)
    return w, sat


@njit_noalloc
def allocate_into(U, tau, P, w):
    """:func:`allocate` writing the speeds into ``w`` (4,); returns ``saturated``."""
    cT = P[P_CT]
    cD = P[P_CD]
    d = P[P_ARM]
    s13 = 0.5 * (U / cT - tau[2] / cD)
    s24 = 0.5 * (U / cT + tau[2] / cD)
    lo = P[P_WMIN] * P[P_WMIN]
    hi = P[P_WMAX] * P[P_WMAX]
    sat = False
    for i in range(4):
        if i == 0:
            v = 0.5 * (s13 + tau[0] / (d * cT))
        elif i == 1:
            v = 0.5 * (s24 + tau[1] / (d * cT))
        elif i == 2:
            v = 0.5 * (s13 - tau[0] / (d * cT))
        else:
            v = 0.5 * (s24 - tau[1] / (d * cT))
        if v < lo:
            v = lo
            sat = True
        elif v > hi:
            v = hi
            sat = True
        w[i] = np.sqrt(v)
    return sat


@njit(cache=True)
def external_forces(x, w, u, P, model):
    """Forces on quadrotor and load (N) and body torque (N m), cable and surface aside.

    ``model == MODEL_SLOW`` is the paper's slow model (Sec. 4.4): the attitude is
    ideal, so the thrust vector is the commanded ``U_d q_zQ^d`` (``u``) and no torque
    acts. Returns ``(FQ, FL, tau)``.
    """
    FQ, FL, tau = external_forces_t(x, w, u, P, model)
    return np.array(FQ), np.array(FL), np.array(tau)


@njit_noalloc
def external_forces_t(x, w, u, P, model):
    """:func:`external_forces` returning 3-tuples (nothing allocated)."""
    g = P[P_G]
    if model == MODEL_SLOW:
        Ud = u[U_UD]
        FQ = (Ud * u[U_QZD], Ud * u[U_QZD + 1], Ud * u[U_QZD + 2] - P[P_MQ] * g)
        tau = (0.0, 0.0, 0.0)
    else:
        U, tau = rotor_wrench_t(w, P)
        # q_zQ = R e3 is the third column of R (row-major storage).
        FQ = (U * x[ROT + 2], U * x[ROT + 5], U * x[ROT + 8] - P[P_MQ] * g)
    FL = (0.0, 0.0, -P[P_ML] * g)
    return FQ, FL, tau


@njit_noalloc(forceinline=True)
def rigid_body_rates(x, tau, P, dx):
    """Attitude kinematics and dynamics: Ṙ = R Ω̂ (eq. 3), J Ω̇ = τ - Ω × JΩ (eq. 2)."""
    Om = x[OMG : OMG + 3]
    for i in range(3):
        r0 = x[ROT + 3 * i]
        r1 = x[ROT + 3 * i + 1]
        r2 = x[ROT + 3 * i + 2]
        # row i of R times hat(Ω)
        dx[ROT + 3 * i] = r1 * Om[2] - r2 * Om[1]
        dx[ROT + 3 * i + 1] = r2 * Om[0] - r0 * Om[2]
        dx[ROT + 3 * i + 2] = r0 * Om[1] - r1 * Om[0]
    J0 = P[P_JXX]
    J1 = P[P_JYY]
    J2 = P[P_JZZ]
    dx[OMG] = (tau[0] - (J2 - J1) * Om[1] * Om[2]) / J0
    dx[OMG + 1] = (tau[1] - (J0 - J2) * Om[2] * Om[0]) / J1
    dx[OMG + 2] = (tau[2] - (J1 - J0) * Om[0] * Om[1]) / J2


# --- the two plants of this module (registered in models/plant.py) ---------------------
@njit_noalloc(forceinline=True)
def healthy_speeds_t(w, health):
    """The speeds (rad/s) at which rotors keeping thrust fractions ``health`` act: thrust
    and drag torque go with ω² (eq. 1), so a rotor keeping a fraction h of both acts as
    if it spun at √h ω."""
    return (
        w[0] * np.sqrt(health[0]),
        w[1] * np.sqrt(health[1]),
        w[2] * np.sqrt(health[2]),
        w[3] * np.sqrt(health[3]),
    )


@njit_noalloc(forceinline=True)
def airframe_drag_t(x, FQ, v_wind, P):
    """``FQ`` (N) plus the quadratic drag of the wind on the airframe (drag area
    ``P_CDA_Q``, m²; none if 0)."""
    if P[P_CDA_Q] > 0.0:
        D = drag_force_t(x[VQ], x[VQ + 1], x[VQ + 2], v_wind, P[P_RHO], P[P_CDA_Q])
        return (FQ[0] + D[0], FQ[1] + D[1], FQ[2] + D[2])
    return FQ


@njit_noalloc(forceinline=True)
def design_forces_into(x, w, u, P, dx, v_wind, health, work):
    """The design model as a plant: rotor forces at commanded speeds ``w`` (rad/s,
    eq. 1, its rotors have no lag), the airframe's drag, and the attitude (eq. 3 and
    Euler's equation, written into ``dx``). Returns ``(F_Q, F_L)`` (N, 3-tuples), the
    cable and the surface aside."""
    FQ, FL, tau = external_forces_t(x, healthy_speeds_t(w, health), u, P, MODEL_DESIGN)
    rigid_body_rates(x, tau, P, dx)
    return airframe_drag_t(x, FQ, v_wind, P), FL


@njit_noalloc(forceinline=True)
def slow_forces_into(x, w, u, P, dx, v_wind, health, work):
    """The paper's slow model (Sec. 4.4) as a plant: the commanded thrust vector
    ``U_d q_zQ^d`` of ``u`` acts at once, and the attitude stays put (its rates are 0
    in ``dx``). Returns ``(F_Q, F_L)`` (N)."""
    FQ, FL, _ = external_forces_t(x, healthy_speeds_t(w, health), u, P, MODEL_SLOW)
    for i in range(12):
        dx[ROT + i] = 0.0
    return airframe_drag_t(x, FQ, v_wind, P), FL


@njit_noalloc
def design_rotors_into(x, w_cmd, u, P, v_wind, health, w):
    """Actual rotor speeds into ``w`` (4,) (rad/s: the commanded ones, the rotors have
    no lag); returns the thrust ``U = c_T Σ h_i ω_i²`` (N), eq. 1."""
    U, _ = rotor_wrench_t(healthy_speeds_t(w_cmd, health), P)
    for i in range(4):
        w[i] = w_cmd[i]
    return U


@njit_noalloc
def slow_rotors_into(x, w_cmd, u, P, v_wind, health, w):
    """:func:`design_rotors_into` for the slow model: its thrust is the commanded
    ``U_d`` (N)."""
    design_rotors_into(x, w_cmd, u, P, v_wind, health, w)
    return u[U_UD]


def physical_parameters(m: Mission) -> np.ndarray:
    """Plant parameters (layout ``P_*``) of the design model.

    Parameters
    ----------
    m : Mission
        The mission.

    Returns
    -------
    numpy.ndarray
        The parameter vector (layout ``P_*``, SI units).
    """
    P = np.zeros(ly.NP)
    q = m.quadrotor
    P[ly.P_MQ] = q.mass
    P[ly.P_ML] = m.load.mass
    P[ly.P_LEN] = m.cable.length
    P[ly.P_G] = m.environment.gravity
    P[ly.P_JXX : ly.P_JXX + 3] = q.inertia
    P[ly.P_ARM] = q.arm_length
    P[ly.P_CT] = q.thrust_coefficient
    P[ly.P_CD] = q.drag_coefficient
    P[ly.P_WMIN] = q.rotor_speed_min
    P[ly.P_WMAX] = q.rotor_speed_max
    P[ly.P_ZSURF] = m.surface.height
    P[ly.P_RHO] = m.environment.air_density
    P[ly.P_CDA_Q] = q.drag_area
    P[ly.P_CDA_L] = m.load.drag_area
    P[ly.P_MU] = m.surface.friction
    f = m.motor_fault
    if f.rotor > 0 and f.thrust_loss > 0.0:
        P[ly.P_FAULT_ROTOR] = f.rotor
        P[ly.P_FAULT_LOSS] = f.thrust_loss
        P[ly.P_FAULT_T] = f.time
    return P


DESIGN = Plant(
    name="design",
    summary="the paper's design model, eqs. 1-10 (rotors without lag)",
    parameters=physical_parameters,
    default_gains="paper",
)
SLOW = Plant(
    name="slow",
    summary="the design model with ideal attitude (the paper's slow model, Sec. 4.4)",
    parameters=physical_parameters,
    attitude=False,
    in_reports=False,
)
