"""The plant: one right-hand side for every model, dispatching on the model id.

Each model supplies the external forces and torque (design model: eqs. 1-2; slow model:
ideal attitude; OS4: blade-element rotors, motors, drag); the cable and the surface
are always :func:`slungload.models.contact.constrained_accelerations`, and the
attitude always eq. 3 with Euler's equation.

Disturbances enter here and only here (the controller never sees them): the wind
``v_wind`` through quadratic drag on the load (``load.drag_area``) and on the airframe
(design models: ``quadrotor.drag_area``; OS4: its own body drag and the rotors'
air-relative inflow), and a degraded rotor through ``health``
(:func:`rotor_health`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.disturbances.wind import drag_force_t
from slungload.models.contact import constrained_accelerations_t
from slungload.models.design import external_forces_t, rigid_body_rates, rotor_wrench_t
from slungload.models.layout import (
    MODEL_OS4,
    MODEL_SLOW,
    MOTOR_IDEAL,
    P_CDA_L,
    P_CDA_Q,
    P_FAULT_LOSS,
    P_FAULT_ROTOR,
    P_ML,
    P_MOTOR,
    P_MQ,
    P_MU,
    P_RHO,
    RL,
    ROT,
    RQ,
    U_UD,
    VL,
    VQ,
)
from slungload.models.os4 import (
    OS4_WORK,
    motor_input_into,
    os4_forces_into,
    rotor_speeds_into,
    total_thrust_t,
)

#: floats of scratch that :func:`rhs_into` and :func:`actual_rotors_into` need
PLANT_WORK = OS4_WORK


@njit(cache=True)
def rotor_health(P, faulted):
    """Fraction of each rotor's thrust that remains (1: intact): the rotor named by
    ``P_FAULT_ROTOR`` keeps ``1 - P_FAULT_LOSS`` once ``faulted`` (flag ``F_FAULT``)."""
    return np.array(rotor_health_t(P, faulted))


@njit_noalloc
def rotor_health_t(P, faulted):
    """:func:`rotor_health` as a 4-tuple (nothing allocated)."""
    k = int(P[P_FAULT_ROTOR])
    if not (faulted and k > 0):
        return (1.0, 1.0, 1.0, 1.0)
    f = 1.0 - P[P_FAULT_LOSS]
    return (f if k == 1 else 1.0, f if k == 2 else 1.0, f if k == 3 else 1.0, f if k == 4 else 1.0)


@njit(cache=True)
def rhs(x, w, u, P, model, taut, ground, dx, v_wind, health, qground=0):
    """Time derivative of the state for rotor commands ``w`` (rad/s) and hybrid mode
    (``taut`` cable, load on the surface ``ground``, quadrotor on it ``qground``).

    ``v_wind`` (m/s, world frame) is the wind at this time, ``health`` the rotors'
    remaining thrust fractions (:func:`rotor_health`). Fills ``dx`` and returns
    ``(T, N, N_Q)``, the tension and the normal forces on the load and on the
    quadrotor (N) that the active constraints need.
    """
    return rhs_into(
        x, w, u, P, model, taut, ground, dx, v_wind, health, np.empty(PLANT_WORK), qground
    )


@njit_noalloc
def rhs_into(x, w, u, P, model, taut, ground, dx, v_wind, health, work, qground):
    """:func:`rhs` with its scratch given (``PLANT_WORK`` floats): forces, torques and
    accelerations travel as 3-tuples, so nothing is allocated."""
    rho = P[P_RHO]
    if model == MODEL_OS4:
        FQ, FL, tau = os4_forces_into(x, w, P, dx, v_wind, health, work)
    else:
        # thrust and drag torque go with ω² (eq. 1): a rotor keeping a fraction h of
        # both acts as if it spun at √h ω
        we = (
            w[0] * np.sqrt(health[0]),
            w[1] * np.sqrt(health[1]),
            w[2] * np.sqrt(health[2]),
            w[3] * np.sqrt(health[3]),
        )
        FQ, FL, tau = external_forces_t(x, we, u, P, model)
        if P[P_CDA_Q] > 0.0:
            D = drag_force_t(x[VQ], x[VQ + 1], x[VQ + 2], v_wind, rho, P[P_CDA_Q])
            FQ = (FQ[0] + D[0], FQ[1] + D[1], FQ[2] + D[2])
    DL = (0.0, 0.0, 0.0)
    if P[P_CDA_L] > 0.0:
        # on a resting load static friction holds the drag's horizontal part up to
        # mu N (contact.constrained_accelerations); the surface stays frictionless for
        # the cable, as in the paper (docs/model-choices.md)
        DL = drag_force_t(x[VL], x[VL + 1], x[VL + 2], v_wind, rho, P[P_CDA_L])
    # positions and velocities as tuples, kept in registers (chosen when each view
    # still cost an atomic reference count, see slungload._jit)
    aQ, aL, T, N, NQ = constrained_accelerations_t(
        FQ,
        FL,
        P[P_MQ],
        P[P_ML],
        (x[RQ], x[RQ + 1], x[RQ + 2]),
        (x[VQ], x[VQ + 1], x[VQ + 2]),
        (x[RL], x[RL + 1], x[RL + 2]),
        (x[VL], x[VL + 1], x[VL + 2]),
        taut,
        ground,
        qground,
        DL,
        P[P_MU],
    )
    for i in range(3):
        dx[RQ + i] = x[VQ + i]
        dx[VQ + i] = aQ[i]
        dx[RL + i] = x[VL + i]
        dx[VL + i] = aL[i]
    if model == MODEL_SLOW:
        for i in range(12):
            dx[ROT + i] = 0.0
    else:
        rigid_body_rates(x, tau, P, dx)
    return T, N, NQ


@njit(cache=True)
def actual_rotors(x, w_cmd, u, P, model, v_wind, health):
    """Actual rotor speeds (rad/s) and total thrust (N) for the log.

    Design model: the commanded speeds (its rotors have no lag) and ``U = c_T Σ h_i ω_i²``;
    slow model: the commanded thrust; OS4: the motor outputs and the blade-element
    thrust at the current air-relative inflow.
    """
    w = np.empty(4)
    U = actual_rotors_into(x, w_cmd, u, P, model, v_wind, health, w)
    return w, U


@njit_noalloc
def actual_rotors_into(x, w_cmd, u, P, model, v_wind, health, w):
    """:func:`actual_rotors` writing the speeds into ``w`` (4,); returns ``U`` (N)."""
    if model == MODEL_OS4:
        if P[P_MOTOR] == MOTOR_IDEAL:
            motor_input_into(w_cmd, P, w)
        else:
            rotor_speeds_into(x, P, w)
        return total_thrust_t(x, w, P, v_wind, health)
    we = (
        w_cmd[0] * np.sqrt(health[0]),
        w_cmd[1] * np.sqrt(health[1]),
        w_cmd[2] * np.sqrt(health[2]),
        w_cmd[3] * np.sqrt(health[3]),
    )
    U, _ = rotor_wrench_t(we, P)
    if model == MODEL_SLOW:
        U = u[U_UD]
    for i in range(4):
        w[i] = w_cmd[i]
    return U
