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

from slungload._jit import njit_noalloc
from slungload.controllers.attitude import ATTITUDE_ROWS, attitude_control_into
from slungload.controllers.load import (
    FEEDFORWARD_ROWS,
    LOAD_ROWS,
    integral_rate_t,
    load_thrust_command_into,
    reference_attitude_feedforward_into,
)
from slungload.controllers.motor_aware import (
    FILTER_ROWS,
    allocated_thrust,
    filter_ready,
    filtered_attitude_into,
    integral_handoff_rate,
    lead_commands_into,
    lift_ramp_thrust,
    phase_time,
    torque_compensation_into,
)
from slungload.controllers.position import POSITION_ROWS, thrust_direction_command_into
from slungload.controllers.state_feedback import STATE_FEEDBACK_ROWS, state_feedback_into
from slungload.geometry import desired_rotation_into, psi_R
from slungload.models.design import allocate_into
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
    F_GROUND,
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
    G_KI_Q,
    G_KL,
    G_KP_L,
    G_KP_Q,
    G_KR_1,
    G_KR_2,
    G_MOTOR_AWARE,
    G_SF,
    G_XI_MAX,
    G_XIQ_MAX,
    M_TAKEUP_V,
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
from slungload.trajectories import evaluate_into, evaluate_position_t

#: rows of 3 of scratch that :func:`control_into` needs (its own 18 and its callees')
CONTROL_ROWS = 18 + max(
    POSITION_ROWS, LOAD_ROWS, FEEDFORWARD_ROWS, ATTITUDE_ROWS, FILTER_ROWS, STATE_FEEDBACK_ROWS
)


@njit(cache=True)
def control(t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag):
    """Evaluate the mission controller at time ``t`` (s) and state ``x``.

    Fills ``u`` (rotor commands and the commanded wrench, layout ``U_*``) and
    ``diag`` (references and Lyapunov values, layout ``D_*``). ``t_switch`` is the
    time the transport phase began; ``cpull``/``ctrans`` the path coefficients of
    :func:`slungload.trajectories.min_derivative_coefficients` with durations
    ``Tpull``/``Ttrans`` (s). Returns True if a rotor saturated.
    """
    return control_into(
        t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag,
        np.empty((CONTROL_ROWS, 3)),
    )  # fmt: skip


@njit_noalloc
def take_up_t(Tpull, M, t):
    """The take-up's climb of the pull path's end at ``t`` (s): height (m) and vertical
    speed (m/s) added to the path, zero before ``Tpull`` or without a take-up."""
    v = M[M_TAKEUP_V]
    if v > 0.0 and t > Tpull:
        return v * (t - Tpull), v
    return 0.0, 0.0


@njit_noalloc(python=True)
def pull_reference_into(cpull, Tpull, M, t, refQ):
    """The quadrotor's pull reference at ``t`` (s) and its derivatives, into ``refQ``
    (rows: position and as many derivatives as it has rows - 1).

    The 7th-order path (eqs. 11-13) until ``Tpull``; then at rest at its end, or, with
    the motor-aware controller's take-up (``M_TAKEUP_V`` > 0), climbing from that end at
    ``M_TAKEUP_V`` (m/s) until the cable is taut: the cable then tightens at that speed,
    slow enough that the jerk leaves the load resting and the tension builds on the
    surface (docs/motor-aware.md, the pick-up)."""
    evaluate_into(cpull, Tpull, t, refQ.shape[0] - 1, refQ)
    dz, vz = take_up_t(Tpull, M, t)
    if vz != 0.0:  # (untouched otherwise: the paper's path bit for bit, -0.0 included)
        refQ[0, 2] += dz
        refQ[1, 2] += vz


@njit_noalloc(python=True)
def pull_position_t(cpull, Tpull, M, t):
    """The position row of :func:`pull_reference_into` as a 3-tuple (m), nothing
    allocated (the pull's integrator, simulation.kernel)."""
    p0, p1, p2 = evaluate_position_t(cpull, Tpull, t)
    dz, vz = take_up_t(Tpull, M, t)
    if vz != 0.0:
        p2 += dz
    return p0, p1, p2


@njit_noalloc
def control_into(t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag, work):
    """:func:`control` with its scratch given: ``work`` holds ``CONTROL_ROWS`` rows of 3
    (a caller evaluating the controller at every step keeps one buffer)."""
    mQ = Pc[P_MQ]
    mL = Pc[P_ML]
    L = Pc[P_LEN]
    g = Pc[P_G]
    # the state's 3-vectors and the inertia as tuples (kept in registers; chosen when
    # each view still cost an atomic reference count, see slungload._jit)
    J = (Pc[P_JXX], Pc[P_JXX + 1], Pc[P_JXX + 2])
    yaw = M[M_YAW]
    rQ = (x[RQ], x[RQ + 1], x[RQ + 2])
    vQ = (x[VQ], x[VQ + 1], x[VQ + 2])
    rL = (x[RL], x[RL + 1], x[RL + 2])
    vL = (x[VL], x[VL + 1], x[VL + 2])
    Om = (x[OMG], x[OMG + 1], x[OMG + 2])
    R = work[0:3]
    for i in range(3):
        for j in range(3):
            R[i, j] = x[ROT + 3 * i + j]
    Rd = work[3:6]
    ref = work[6:13]  # reference and its derivatives
    Omd = work[13]
    Omd_dot = work[14]
    xi_rate = work[15]
    qzd = work[16]
    tau = work[17]
    sub = work[18:]
    for i in range(diag.shape[0]):
        diag[i] = np.nan
    filtered = False
    feedback = False  # MA7 gave the torque (no attitude law)

    if flags[F_PHASE] == 0 or flags[F_TAUT] == 0:
        refQ = ref[:5]  # position and 4 derivatives (the row count is passed, not a
        # literal: numba would compile evaluate_into once per literal)
        if flags[F_PHASE] == 0:
            pull_reference_into(cpull, Tpull, M, t, refQ)
        else:
            evaluate_into(ctrans, Ttrans, t - t_switch, refQ.shape[0] - 1, refQ)
            for i in range(3):
                diag[D_RLD + i] = refQ[0, i]
            refQ[0, 2] += L  # the quadrotor flies L above the load's reference
        # integral action in the pull (motor-aware; G_KI_Q is 0 under the paper's)
        ki = Gn[G_KI_Q] if flags[F_PHASE] == 0 else 0.0
        xi = (x[XI], x[XI + 1], x[XI + 2])
        xi_rate[0], xi_rate[1], xi_rate[2] = integral_rate_t(
            rQ[0], rQ[1], rQ[2], (refQ[0, 0], refQ[0, 1], refQ[0, 2]), xi[0], xi[1], xi[2],
            Gn[G_XIQ_MAX],
        )  # fmt: skip
        if flags[F_PHASE] == 0:  # MA6 in the pull hands over from the integral (off: 0)
            xi_rate[2] += integral_handoff_rate(x, flags, Gn, Pc, t)
        U = thrust_direction_command_into(
            rQ, vQ, R, Om, refQ, yaw, mQ, g, Gn[G_KP_Q], Gn[G_KD_Q], ki,
            xi, (xi_rate[0], xi_rate[1], xi_rate[2]), Rd, Omd, Omd_dot, sub,
        )  # fmt: skip
        kR = Gn[G_KR_1]
        kER = Gn[G_KER_1]
        CR = Gn[G_CR_1]
        for i in range(3):
            diag[D_RQD + i] = refQ[0, i]
    else:
        evaluate_into(ctrans, Ttrans, t - t_switch, ref.shape[0] - 1, ref)
        if Gn[G_SF] != 0.0:  # MA7: the state feedback's wrench (controllers/state_feedback.py)
            U, psiL = state_feedback_into(x, R, ref, yaw, Pc, Gn, tau, Rd, u[U_W : U_W + 4], sub)
            feedback = True
            diag[D_PSIL] = psiL
        else:
            # the integral's rate, for eq. 19's feedforward (the kernel integrates it itself)
            xi = (x[XI], x[XI + 1], x[XI + 2])
            xi_rate[0], xi_rate[1], xi_rate[2] = integral_rate_t(
                rL[0], rL[1], rL[2], (ref[0, 0], ref[0, 1], ref[0, 2]), xi[0], xi[1], xi[2],
                Gn[G_XI_MAX],
            )  # fmt: skip
            if Gn[G_MOTOR_AWARE] != 0.0 and flags[F_GROUND] != 0:
                for i in range(3):  # held while the load rests (motor_aware module doc)
                    xi_rate[i] = 0.0
            xi_rate[2] += integral_handoff_rate(x, flags, Gn, Pc, t - t_switch)  # MA6 (off: 0)
            Ud, psiL, VL_, VLdot, EL = load_thrust_command_into(
                rQ,
                vQ,
                rL,
                vL,
                ref,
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
                qzd,
                sub,
            )
            if filter_ready(x, Gn):  # motor-aware: the filtered command (motor_aware MA3)
                filtered = True
                filtered_attitude_into(x, qzd, yaw, Gn, Rd, Omd, Omd_dot, sub)
            else:
                desired_rotation_into(qzd, yaw, Rd)
                reference_attitude_feedforward_into(ref, yaw, mQ, mL, L, g, Omd, Omd_dot, sub)
            U = Ud
            diag[D_PSIL] = psiL
            diag[D_VL] = VL_
            diag[D_VLDOT] = VLdot
            diag[D_EL] = EL
        if Gn[G_MOTOR_AWARE] != 0.0 and flags[F_GROUND] != 0:
            U = lift_ramp_thrust(U, t - t_switch, mQ, g, Gn)  # while the load rests
        kR = Gn[G_KR_2]
        kER = Gn[G_KER_2]
        CR = Gn[G_CR_2]
        for i in range(3):
            diag[D_RLD + i] = ref[0, i]

    # both laws end in a thrust U along the third column of R_d (the raw command, before
    # the motor-aware controller's filter: what drives the filter)
    u[U_UD] = U
    for i in range(3):
        u[U_QZD + i] = qzd[i] if filtered else Rd[i, 2]
    if feedback:
        diag[D_PSIR] = psi_R(R, Rd)  # against the reference attitude
    else:
        psiR, VR, VRdot, ER = attitude_control_into(
            R, Om, Rd, Omd, Omd_dot, kR, kER, CR, J, tau, sub
        )
        diag[D_PSIR] = psiR
        diag[D_VR] = VR
        diag[D_VRDOT] = VRdot
        diag[D_ER] = ER
    torque_compensation_into(x, Om, J, Gn, tau)  # MA5 (motor-aware; off: unchanged)
    for i in range(3):
        u[U_TAU + i] = tau[i]
    if Gn[G_MOTOR_AWARE] != 0.0:  # MA2 and MA6
        U = allocated_thrust(U, x, flags, Gn, Pc, phase_time(t, t_switch, flags))
    sat = allocate_into(U, tau, Pc, u[U_W : U_W + 4])
    if Gn[G_MOTOR_AWARE] != 0.0:
        sat = lead_commands_into(x, Pc, Gn, u[U_W : U_W + 4]) or sat
    return sat
