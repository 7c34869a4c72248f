"""The mission's hybrid controller: which law flies in which phase and cable mode.

=====================  ==========================================================
phase / cable          law
=====================  ==========================================================
pull, slack            quadrotor on the 7th-order pull path (eqs. 32-33), Table 1
transport, taut        load on the 11th-order path via S² (eqs. 17-31), Table 2
transport, slack       the cable went slack: the quadrotor flies ``r_L^d + L e3``
                       with the pull-phase laws until the cable is taut again
=====================  ==========================================================

Every branch ends in the SO(3) attitude law (eqs. 34-42) and the rotor allocation of
eq. 1. The controller sees the state through ``Pc``, its own model of the plant
(which may differ from the plant in robustness studies).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload.controllers.attitude import attitude_control
from slungload.controllers.load import (
    integral_rate,
    load_thrust_command,
    reference_attitude_feedforward,
)
from slungload.controllers.position import thrust_direction_command
from slungload.geometry import desired_rotation
from slungload.models.design import allocate
from slungload.models.layout import (
    D_EL,
    D_ER,
    D_PSIL,
    D_PSIR,
    D_RLD,
    D_RQD,
    D_VL,
    D_VLDOT,
    D_VR,
    D_VRDOT,
    F_PHASE,
    F_TAUT,
    G_CL,
    G_CR_1,
    G_CR_2,
    G_KD_L,
    G_KD_Q,
    G_KEL,
    G_KER_1,
    G_KER_2,
    G_KI_L,
    G_KL,
    G_KP_L,
    G_KP_Q,
    G_KR_1,
    G_KR_2,
    G_XI_MAX,
    M_YAW,
    OMG,
    P_G,
    P_JXX,
    P_LEN,
    P_ML,
    P_MQ,
    RL,
    ROT,
    RQ,
    U_QZD,
    U_TAU,
    U_UD,
    U_W,
    VL,
    VQ,
    XI,
)
from slungload.trajectories import evaluate


@njit(cache=True)
def control(t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag):
    """Evaluate the mission controller at time ``t`` (s) and state ``x``.

    Fills ``u`` (rotor commands and the commanded wrench, layout ``U_*``) and
    ``diag`` (references and Lyapunov values, layout ``D_*``). ``t_switch`` is the
    time the transport phase began; ``cpull``/``ctrans`` the path coefficients of
    :func:`slungload.trajectories.min_derivative_coefficients` with durations
    ``Tpull``/``Ttrans`` (s). Returns True if a rotor saturated.
    """
    mQ = Pc[P_MQ]
    mL = Pc[P_ML]
    L = Pc[P_LEN]
    g = Pc[P_G]
    J = Pc[P_JXX : P_JXX + 3]
    yaw = M[M_YAW]
    rQ = x[RQ : RQ + 3]
    vQ = x[VQ : VQ + 3]
    rL = x[RL : RL + 3]
    vL = x[VL : VL + 3]
    R = x[ROT : ROT + 9].copy().reshape((3, 3))
    Om = x[OMG : OMG + 3]
    for i in range(diag.shape[0]):
        diag[i] = np.nan

    if flags[F_PHASE] == 0 or flags[F_TAUT] == 0:
        if flags[F_PHASE] == 0:
            ref = evaluate(cpull, Tpull, t, 4)
        else:
            refL = evaluate(ctrans, Ttrans, t - t_switch, 4)
            ref = refL.copy()
            ref[0, 2] += L
            for i in range(3):
                diag[D_RLD + i] = refL[0, i]
        U, Rd, Omd, Omd_dot = thrust_direction_command(
            rQ, vQ, R, Om, ref, yaw, mQ, g, Gn[G_KP_Q], Gn[G_KD_Q]
        )
        kR = Gn[G_KR_1]
        kER = Gn[G_KER_1]
        CR = Gn[G_CR_1]
        for i in range(3):
            diag[D_RQD + i] = ref[0, i]
    else:
        refL = evaluate(ctrans, Ttrans, t - t_switch, 6)
        xi = x[XI : XI + 3]
        xi_rate = integral_rate(rL, refL[0], xi, Gn[G_XI_MAX])
        Ud, qzd, psiL, VL_, VLdot, EL = load_thrust_command(
            rQ,
            vQ,
            rL,
            vL,
            refL,
            mQ,
            mL,
            L,
            g,
            Gn[G_KP_L],
            Gn[G_KD_L],
            Gn[G_KL],
            Gn[G_KEL],
            Gn[G_CL],
            Gn[G_KI_L],
            xi,
            xi_rate,
        )
        Rd = desired_rotation(qzd, yaw)
        Omd, Omd_dot = reference_attitude_feedforward(refL, yaw, mQ, mL, L, g)
        U = Ud
        kR = Gn[G_KR_2]
        kER = Gn[G_KER_2]
        CR = Gn[G_CR_2]
        for i in range(3):
            diag[D_RLD + i] = refL[0, i]
        diag[D_PSIL] = psiL
        diag[D_VL] = VL_
        diag[D_VLDOT] = VLdot
        diag[D_EL] = EL

    # both laws end in a thrust U along the third column of R_d
    u[U_UD] = U
    for i in range(3):
        u[U_QZD + i] = Rd[i, 2]
    tau, psiR, VR, VRdot, ER = attitude_control(R, Om, Rd, Omd, Omd_dot, kR, kER, CR, J)
    diag[D_PSIR] = psiR
    diag[D_VR] = VR
    diag[D_VRDOT] = VRdot
    diag[D_ER] = ER
    for i in range(3):
        u[U_TAU + i] = tau[i]
    w, sat = allocate(U, tau, Pc)
    for i in range(4):
        u[U_W + i] = w[i]
    return sat
