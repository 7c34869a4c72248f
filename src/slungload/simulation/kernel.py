"""The compiled hybrid integrator (fast path).

Fixed-step RK4, the controller output held over each control period (or evaluated at
every stage, ``S_CONT``). Guards are watched on every step; a crossing is located
inside the step by the Illinois method on the step length (to ``S_EVTOL`` seconds),
the state is advanced to it, the reset map is applied and integration resumes with
the rest of the step, so no simulated time is dropped.

Guards (each positive while its mode holds):

=============  ==========================  ======================================
mode           guard                       event
=============  ==========================  ======================================
slack          ``L - |r_Q - r_L|``         taut: collision, eqs. 9-10
taut           tension ``T``               slack (no state change)
load on ground normal force ``N``          lift-off (no state change)
load in air    ``z_L - z_s``               landing: inelastic, ``ż_L = 0``
quad on ground normal force ``N_Q``        take-off (no state change)
quad in air    ``z_Q - z_s``               touchdown: inelastic, ``ż_Q = 0``; a crash
                                           faster than ``integration.crash_speed``
=============  ==========================  ======================================

The pull phase ends at the taut event or at the end of its path, whichever comes
first (docs/derivations.md, "the switch"). Everything here is plain functions on
arrays (layouts in :mod:`slungload.models.layout`) so the reference integrator and a
batch driver call the same code.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.controllers.compiled import compiled_control_into, compiled_state_rates_into
from slungload.controllers.load import integral_rate_t
from slungload.controllers.mission import CONTROL_ROWS, pull_position_t
from slungload.controllers.motor_aware import (
    carry_integral,
    force_observer_rate,
    integral_handoff_rate,
    phase_time,
    state_rates_into,
)
from slungload.disturbances.wind import wind_at_t
from slungload.models.contact import (
    cable_geometry_t,
    cable_impulse_t,
    kinetic_energy,
    project_taut,
)
from slungload.models.layout import (
    EV_FAULT,
    EV_LANDING,
    EV_LIFTOFF,
    EV_PHASE,
    EV_SLACK,
    EV_TAKEOFF,
    EV_TAUT,
    EV_TOUCHDOWN,
    F_FAULT,
    F_GROUND,
    F_PHASE,
    F_QGROUND,
    F_TAUT,
    G_KI_L,
    G_KI_Q,
    G_MOTOR_AWARE,
    G_XI_MAX,
    G_XIQ_MAX,
    M_HOLD,
    M_LIFT,
    M_TAKEUP_T,
    M_TARGET,
    M_TTRANS,
    ND,
    NU,
    NX,
    OMG,
    P_FAULT_ROTOR,
    P_FAULT_T,
    P_LEN,
    P_ML,
    P_MQ,
    P_ZSURF,
    RL,
    ROT,
    RQ,
    S_CHAT_N,
    S_CHAT_W,
    S_CONT,
    S_CRASH,
    S_CTRL,
    S_DIVLIM,
    S_DT,
    S_EVTOL,
    S_MODEL,
    S_PROJECT,
    S_SUB,
    S_TAUTTOL,
    S_TMAX,
    S_VREST,
    S_WDT,
    ST_CHATTER,
    ST_CRASHED,
    ST_DIVERGED,
    ST_INTERRUPTED,
    ST_LOGFULL,
    ST_OK,
    U_W,
    VL,
    VQ,
    XF,
    XI,
)
from slungload.models.plant import (
    NX_MAX,
    PLANT_WORK,
    actual_rotors_into,
    rhs_into,
    rotor_health_t,
)
from slungload.models.sensors import (
    MEASURE_ROWS,
    measure_into,
    record_state,
    sensors_active,
    start_sensors,
)
from slungload.trajectories import evaluate_position_t, min_derivative_coefficients_into

# --- log row layout ----------------------------------------------------------
L_T = 0
L_PHASE = 1
L_TAUT = 2
L_GROUND = 3
L_X = 4
L_U = L_X + NX
L_DIAG = L_U + NU
L_TEN = L_DIAG + ND
L_NRM = L_TEN + 1
L_WACT = L_NRM + 1  # actual rotor speeds (rad/s), 4
L_THRUST = L_WACT + 4  # actual total thrust (N)
L_QGROUND = L_THRUST + 1  # 1 while the quadrotor rests on the surface
L_QNRM = L_QGROUND + 1  # the surface's normal force on the quadrotor (N)
NLOG = L_QNRM + 1

# --- event record layout -------------------------------------------------------
E_T = 0
E_KIND = 1
E_SPEED = 2  # separation speed along the cable before the jerk; a touchdown's speed (m/s)
E_DENERGY = 3  # kinetic energy lost (J)
E_IMPULSE = 4  # impulse along the cable (N s)
NE = 5

N_GUARDS = 6
#: a normal force on the quadrotor smaller than this (N) is round-off: it still rests
CONTACT_FORCE_TOL = 1e-9
MAX_EVENTS = 1000
#: a body rate above this (rad/s) counts as divergence (:func:`is_bad`)
OMEGA_LIMIT = 1e4

# --- the mission's arrays and the context: tuples with named slots ---------------
# ``stat`` (:func:`mission_arrays`) holds what stays the same over a flight; the
# context ``ctx`` (:func:`run_context`), read by the plant, controller and guards, adds
# the run's transport start and path. Numba indexes a tuple of mixed types by constant
# only: these names are those constants.
A_CPULL = 0  # the pull path's coefficients (3, 8), eqs. 11-13
A_TPULL = 1  # its duration (s)
A_TTRANS = 2  # the transport path's duration (s)
A_P = 3  # the plant's parameters (layout P_*)
A_PC = 4  # the controller's model (layout P_*)
A_GN = 5  # the gains (layout G_*)
A_M = 6  # the mission (layout M_*)
A_S = 7  # the run's settings (layout S_*)
A_W = 8  # the wind series (n, 3), m/s
NA = 9
C_TSWITCH = 0  # start of the transport phase (s; inf before)
C_CPULL = 1
C_TPULL = 2
C_CTRANS = 3  # the transport path's coefficients (3, 12), eqs. 15-16
C_TTRANS = 4
C_P = 5
C_PC = 6
C_GN = 7
C_M = 8
C_S = 9
C_W = 10
NC = 11


# --- workspace -------------------------------------------------------------------
# Nothing on the fast path allocates: one workspace per run holds every scratch array,
# sliced (never reshaped: a reshape in compiled code costs more than the arithmetic),
# and the run's own state between control periods, so that a flight can be advanced
# one period at a time (:func:`fly_period`) by the kernel's loop or from Python. It is
# a tuple; its entries (``W_*``) and their layouts:
W_ROWS = 0  # rows of 3 (layout R_*)
W_FLAT = 1  # flat floats (layout F_*)
W_VEC = 2  # vectors of the longest state, NX_MAX (layout V_*; the first n are used)
W_STAGES = 3  # the RK4 stages, 4 such vectors
W_GUARDS = 4  # guard values, 3 rows of N_GUARDS: at the start, the end and a trial
W_REC = 5  # an event record, NE
W_RUN = 6  # the run's state between periods (layout RUN_*)
W_CTRANS = 7  # the transport path's coefficients (3, 12), eqs. 15-16
W_TRAJ = 8  # the path solve's scratch: start, end, rhs, zero derivatives, start point (5, 6, 3)
W_TRAJA = 9  # the path solve's matrix (6, 6)

R_CTRL = 0  # controller scratch, CONTROL_ROWS rows
R_WIND = R_CTRL + CONTROL_ROWS  # [time, -, -] and the wind at that time (2 rows)
R_MEAS = R_WIND + 2  # sensor scratch, MEASURE_ROWS rows
NR = R_MEAS + MEASURE_ROWS
F_PLANT = 0  # plant scratch, PLANT_WORK floats
F_DIAG = F_PLANT + PLANT_WORK  # diagnostics nobody reads (RK stages, guards), ND
F_LDIAG = F_DIAG + ND  # diagnostics of a logged row, ND
F_US = F_LDIAG + ND  # a copy of the input, NU
F_WACT = F_US + NU  # actual rotor speeds, 4
NFW = F_WACT + 4
V_K1 = 0  # derivative at (t, x): first RK stage, start guards, log row
V_XN = 1  # the state at the end of a step
V_XC = 2  # a trial state of the event location
V_XM = 3  # the measured state
V_DX = 4  # a derivative nobody reads
NV = 5
RUN_T = 0  # time (s)
RUN_TICK = 1  # control periods flown
RUN_ROW = 2  # log rows written
RUN_NEV = 3  # events recorded
RUN_TSWITCH = 4  # start of the transport phase (s; inf before)
RUN_TEND = 5  # end of the mission (s; inf before the transport)
RUN_FAULT = 6  # 1 while the motor fault is still to come
RUN_K1OK = 7  # 1 if V_K1 is the derivative at the current (t, x, flags, u)
RUN_T0 = 8  # tension and normal force of that derivative (N)
RUN_N0 = 9
RUN_STATUS = 10  # ST_*
RUN_NQ0 = 11  # the quadrotor's normal force of that derivative (N)
NRUN = 12


@njit(cache=True)
def workspace():
    """A fresh workspace for the ``*_ws`` functions and :func:`fly_period` (layout above;
    the run state as at the start of a flight, see :func:`start_run`)."""
    rows = np.zeros((NR, 3))
    rows[R_WIND, 0] = np.nan  # no wind cached yet
    run = np.zeros(NRUN)
    run[RUN_TSWITCH] = np.inf
    run[RUN_TEND] = np.inf
    return (
        rows,
        np.zeros(NFW),
        np.zeros((NV, NX_MAX)),
        np.zeros((4, NX_MAX)),
        np.zeros((3, N_GUARDS)),
        np.zeros(NE),
        run,
        np.zeros((3, 12)),
        np.zeros((5, 6, 3)),
        np.zeros((6, 6)),
    )


@njit_noalloc(forceinline=True)
def controller_ws(t, x, flags, ctx, u, diag, wk):
    """:func:`controller` with the scratch of workspace ``wk``."""
    t_switch, cpull, Tpull, ctrans, Ttrans, _, Pc, Gn, M, S, _ = ctx
    rows = wk[0]
    return compiled_control_into(
        int(S[S_CTRL]), t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag,
        rows[R_CTRL : R_CTRL + CONTROL_ROWS],
    )  # fmt: skip


@njit(cache=True)
def controller(t, x, flags, ctx, u, diag):
    """The compiled controller selected by ``S_CTRL`` (controllers.compiled: the
    paper's, the thrust cut, the motor-aware, ...)."""
    return controller_ws(t, x, flags, ctx, u, diag, workspace())


@njit_noalloc
def wind_ws(t, ctx, wk):
    """The wind at ``t`` (:func:`slungload.disturbances.wind.wind_at`) as a 3-tuple,
    remembered for the last time asked: the RK stages, guards and log rows of a step
    share their times. A series of one sample is the same wind at every time.

    (A tuple, not a view: a compiled function without reference counting must not
    hand an array back, see slungload._jit.)"""
    rows = wk[0]
    t_c = rows[R_WIND, 0]
    if t_c != t:
        if t_c != t_c or ctx[C_W].shape[0] > 1:
            _refresh_wind(t, ctx, rows)
    return rows[R_WIND + 1, 0], rows[R_WIND + 1, 1], rows[R_WIND + 1, 2]


@njit_noalloc
def _refresh_wind(t, ctx, rows):
    w0, w1, w2 = wind_at_t(t, ctx[C_W], ctx[C_S][S_WDT])
    rows[R_WIND, 0] = t
    rows[R_WIND + 1, 0] = w0
    rows[R_WIND + 1, 1] = w1
    rows[R_WIND + 1, 2] = w2


@njit_noalloc(forceinline=True)
def deriv_ws(t, x, flags, u, ctx, dx, diag, wk):
    """:func:`deriv` with the scratch of workspace ``wk``."""
    P = ctx[C_P]
    S = ctx[C_S]
    if S[S_CONT] != 0.0:
        controller_ws(t, x, flags, ctx, u, diag, wk)
    vw = wind_ws(t, ctx, wk)
    health = rotor_health_t(P, flags[F_FAULT])
    # the rotor commands as a tuple, not a view (see wind_ws)
    w_cmd = (u[U_W], u[U_W + 1], u[U_W + 2], u[U_W + 3])
    T, N, NQ = rhs_into(
        x,
        w_cmd,
        u,
        P,
        int(S[S_MODEL]),
        flags[F_TAUT],
        flags[F_GROUND],
        dx,
        vw,
        health,
        wk[1][F_PLANT : F_PLANT + PLANT_WORK],
        flags[F_QGROUND],
    )
    # the controller's integrator: the load error in the transport with a taut cable
    # (held while the load rests, under the motor-aware controller), the quadrotor's
    # error in the pull (motor-aware; held while the quadrotor rests on the surface,
    # whose error there is the surface's doing); and the motor-aware controller's
    # motor model
    Gn = ctx[C_GN]
    for i in range(3):
        dx[XI + i] = 0.0
    aware = Gn[G_MOTOR_AWARE] != 0.0
    state_rates_into(x, u, Gn, ctx[C_PC], dx)
    tau = phase_time(t, ctx[C_TSWITCH], flags)
    dx[XF] = force_observer_rate(x, flags, Gn, ctx[C_PC], tau)  # MA6 (off: 0)
    # a plug-in compiled controller's own states (in the slots the above leave at zero)
    compiled_state_rates_into(
        int(ctx[C_S][S_CTRL]), t, x, flags, ctx[C_TSWITCH], ctx[C_CPULL], ctx[C_TPULL],
        ctx[C_CTRANS], ctx[C_TTRANS], ctx[C_PC], Gn, ctx[C_M], u, dx,
    )  # fmt: skip
    if aware and Gn[G_KI_Q] > 0.0 and flags[F_PHASE] == 0 and flags[F_QGROUND] == 0:
        ref = pull_position_t(ctx[C_CPULL], ctx[C_TPULL], ctx[C_M], t)
        r0, r1, r2 = integral_rate_t(
            x[RQ], x[RQ + 1], x[RQ + 2], ref, x[XI], x[XI + 1], x[XI + 2], Gn[G_XIQ_MAX]
        )
        dx[XI] = r0
        dx[XI + 1] = r1
        dx[XI + 2] = r2 + integral_handoff_rate(x, flags, Gn, ctx[C_PC], tau)  # MA6, pull
    elif (
        Gn[G_KI_L] > 0.0
        and flags[F_PHASE] == 1
        and flags[F_TAUT] == 1
        and not (aware and flags[F_GROUND] != 0)
    ):
        # scalars and tuples (from before the reference counts were switched off)
        ref = evaluate_position_t(ctx[C_CTRANS], ctx[C_TTRANS], t - ctx[C_TSWITCH])
        r0, r1, r2 = integral_rate_t(
            x[RL], x[RL + 1], x[RL + 2], ref, x[XI], x[XI + 1], x[XI + 2], Gn[G_XI_MAX]
        )
        dx[XI] = r0
        dx[XI + 1] = r1
        dx[XI + 2] = r2 + integral_handoff_rate(x, flags, Gn, ctx[C_PC], t - ctx[C_TSWITCH])  # MA6
    return T, N, NQ


@njit(cache=True)
def deriv(t, x, flags, u, ctx, dx, diag):
    """State derivative of the closed loop; returns ``(T, N, N_Q)`` (N): tension and
    the normal forces on the load and on the quadrotor."""
    return deriv_ws(t, x, flags, u, ctx, dx, diag, workspace())


@njit_noalloc(forceinline=True)
def rk4_from(t, x, h, flags, u, ctx, k1, out, stages, wk):
    """One classical RK4 step of length ``h`` (s) into ``out``, given the first stage
    ``k1 = deriv(t, x)`` (the guards at the start of the step and the log row before it
    evaluate the same derivative); ``stages`` holds 4 rows of the state's length."""
    n = x.shape[0]
    k2 = stages[0]
    k3 = stages[1]
    k4 = stages[2]
    xs = stages[3]
    diag = wk[1][F_DIAG : F_DIAG + ND]
    a = 0.5 * h
    for i in range(n):
        xs[i] = x[i] + a * k1[i]
    deriv_ws(t + 0.5 * h, xs, flags, u, ctx, k2, diag, wk)
    for i in range(n):
        xs[i] = x[i] + a * k2[i]
    deriv_ws(t + 0.5 * h, xs, flags, u, ctx, k3, diag, wk)
    for i in range(n):
        xs[i] = x[i] + h * k3[i]
    deriv_ws(t + h, xs, flags, u, ctx, k4, diag, wk)
    b = h / 6.0
    for i in range(n):
        out[i] = x[i] + b * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit_noalloc
def rk4_outlined(t, x, h, flags, u, ctx, k1, out, stages, wk):
    """:func:`rk4_from`, not inlined: for call sites off the hot path (a step cut at
    an event), which would otherwise each carry a copy of the step and its four
    derivatives (see slungload._jit on ``forceinline``)."""
    rk4_from(t, x, h, flags, u, ctx, k1, out, stages, wk)


@njit_noalloc
def guard_values(x, flags, P, T, N, NQ, g):
    """Guard values (positive while the current mode holds; NaN when inactive) from
    the constraint forces ``T``, ``N``, ``N_Q`` of the derivative at this state."""
    for i in range(N_GUARDS):
        g[i] = np.nan
    if flags[F_TAUT]:
        g[1] = T
    else:
        d, _, _, _ = cable_geometry_t(
            x[RQ : RQ + 3], x[VQ : VQ + 3], x[RL : RL + 3], x[VL : VL + 3]
        )
        g[0] = P[P_LEN] - d
    if flags[F_GROUND]:
        g[2] = N
    else:
        g[3] = x[RL + 2] - P[P_ZSURF]
    if flags[F_QGROUND]:
        # round-off about a thrust that equals the weight (the OS4 motors start at
        # hover speed) reads as resting, strictly: no take-off at a zero that stays
        # zero (which an event finder counts as a crossing), no touchdown just after
        g[4] = NQ if abs(NQ) > CONTACT_FORCE_TOL else CONTACT_FORCE_TOL
    else:
        g[5] = x[RQ + 2] - P[P_ZSURF]


@njit_noalloc(forceinline=True, python=True)
def guards_ws(t, x, flags, u, ctx, g, dx, wk):
    """:func:`guards` into ``g``; ``dx`` receives the derivative when one is needed.

    Slack cable and both bodies in the air: the guards are geometric and no derivative
    is evaluated (unless the controller runs at every stage, ``S_CONT``, whose calls set
    the input as they always did)."""
    T = 0.0
    N = 0.0
    NQ = 0.0
    if flags[F_TAUT] or flags[F_GROUND] or flags[F_QGROUND] or ctx[C_S][S_CONT] != 0.0:
        T, N, NQ = deriv_ws(t, x, flags, u, ctx, dx, wk[1][F_DIAG : F_DIAG + ND], wk)
    guard_values(x, flags, ctx[C_P], T, N, NQ, g)


@njit(cache=True)
def guards(t, x, flags, u, ctx):
    """Guard values (positive while the current mode holds; NaN when inactive)."""
    g = np.empty(N_GUARDS)
    guards_ws(t, x, flags, u, ctx, g, np.empty(x.shape[0]), workspace())
    return g


@njit_noalloc(python=True)
def guard_kind(i):
    """Event raised by guard ``i``."""
    if i == 0:
        return EV_TAUT
    if i == 1:
        return EV_SLACK
    if i == 2:
        return EV_LIFTOFF
    if i == 3:
        return EV_LANDING
    if i == 4:
        return EV_TAKEOFF
    return EV_TOUCHDOWN


@njit_noalloc(python=True)
def immediate_event(x, flags, g):
    """An event due at the current state itself (after an input change or a reset).

    A guard already below zero fires at once, but only when the motion agrees: the
    cable must be stretching to jerk taut and a body descending to land (otherwise
    round-off at ``d = L`` or ``z = z_s`` would make events out of nothing).
    Returns the event kind or 0.
    """
    if flags[F_TAUT] == 0 and g[0] < 0.0:
        _, _, ddot, _ = cable_geometry_t(
            x[RQ : RQ + 3], x[VQ : VQ + 3], x[RL : RL + 3], x[VL : VL + 3]
        )
        if ddot > 0.0:
            return EV_TAUT
    if flags[F_TAUT] == 1 and g[1] < 0.0:
        return EV_SLACK
    if flags[F_GROUND] == 1 and g[2] < 0.0:
        return EV_LIFTOFF
    if flags[F_GROUND] == 0 and g[3] < 0.0 and x[VL + 2] <= 0.0:
        return EV_LANDING
    if flags[F_QGROUND] == 1 and g[4] < 0.0:
        return EV_TAKEOFF
    if flags[F_QGROUND] == 0 and g[5] < 0.0 and x[VQ + 2] <= 0.0:
        return EV_TOUCHDOWN
    return 0


@njit_noalloc(python=True)
def apply_event(kind, x, flags, P, S, rec):
    """Reset map of an event; updates ``x`` and ``flags`` in place, fills ``rec``.

    Taut: the inelastic jerk, eqs. 9-10 (:func:`slungload.models.contact.cable_impulse`).
    Landing (load) and touchdown (quadrotor): the body stops in the surface's normal,
    ``ż = 0`` (inelastic); with a taut cable the cable then slackens or jerks. A
    touchdown records its speed into the surface (m/s), which :func:`crashes` judges.
    """
    mQ = P[P_MQ]
    mL = P[P_ML]
    rec[E_SPEED] = 0.0
    rec[E_DENERGY] = 0.0
    rec[E_IMPULSE] = 0.0
    vQ = x[VQ : VQ + 3]
    vL = x[VL : VL + 3]
    if kind == EV_TAUT or kind == EV_LANDING or kind == EV_TOUCHDOWN:
        e0 = kinetic_energy(vQ, vL, mQ, mL)
        if kind == EV_LANDING:
            x[RL + 2] = P[P_ZSURF]
            x[VL + 2] = 0.0
            flags[F_GROUND] = 1
        elif kind == EV_TOUCHDOWN:
            rec[E_SPEED] = -x[VQ + 2]
            x[RQ + 2] = P[P_ZSURF]
            x[VQ + 2] = 0.0
            flags[F_QGROUND] = 1
        else:
            flags[F_TAUT] = 1
        if flags[F_TAUT]:
            _, q, ddot, _ = cable_geometry_t(x[RQ : RQ + 3], vQ, x[RL : RL + 3], vL)
            if kind != EV_TOUCHDOWN:
                rec[E_SPEED] = ddot
            if kind != EV_TAUT and ddot < 0.0:
                flags[F_TAUT] = 0  # the landing's stop slackens the cable
            else:
                # a body on the surface that the jerk would push into it stays there
                holds = flags[F_GROUND] == 1 and q[2] < 0.0
                qholds = flags[F_QGROUND] == 1 and q[2] > 0.0
                J, vQn, vLn = cable_impulse_t(vQ, vL, q, mQ, mL, holds, qholds)
                vrest = S[S_VREST]
                if (flags[F_GROUND] and not holds and vLn[2] < vrest) or (
                    flags[F_QGROUND] and not qholds and vQn[2] < vrest
                ):
                    # Too gentle to throw a body up: it stays in resting contact and
                    # lifts off when its normal force reaches zero (no Zeno train of
                    # micro-bounces). (Not literals: one compiled cable_impulse_t.)
                    holds = flags[F_GROUND] != 0 and (holds or vLn[2] < vrest)
                    qholds = flags[F_QGROUND] != 0 and (qholds or vQn[2] < vrest)
                    J, vQn, vLn = cable_impulse_t(vQ, vL, q, mQ, mL, holds, qholds)
                rec[E_IMPULSE] = J
                for i in range(3):
                    x[VQ + i] = vQn[i]
                    x[VL + i] = vLn[i]
                if flags[F_GROUND] and not holds:
                    flags[F_GROUND] = 0  # the jerk lifts the load off
                if flags[F_QGROUND] and not qholds:
                    flags[F_QGROUND] = 0  # ... or the quadrotor
                rQ = x[RQ : RQ + 3]
                rL = x[RL : RL + 3]
                project_taut(
                    rQ, x[VQ : VQ + 3], rL, x[VL : VL + 3], mQ, mL, P[P_LEN], flags[F_GROUND],
                    flags[F_QGROUND],
                )  # fmt: skip
        rec[E_DENERGY] = e0 - kinetic_energy(x[VQ : VQ + 3], x[VL : VL + 3], mQ, mL)
    elif kind == EV_SLACK:
        flags[F_TAUT] = 0
    elif kind == EV_LIFTOFF:
        flags[F_GROUND] = 0
    elif kind == EV_TAKEOFF:
        flags[F_QGROUND] = 0


@njit_noalloc(python=True)
def crashes(kind, rec, S):
    """The event just applied (record ``rec``) ends the flight as crashed: a touchdown
    faster than ``S_CRASH`` (m/s, ``integration.crash_speed``) into the surface."""
    return kind == EV_TOUCHDOWN and rec[E_SPEED] > S[S_CRASH]


@njit_noalloc
def locate_ws(t, x, h, i, g0, g1, flags, u, ctx, k1, xc, gc, stages, dx, wk):
    """Step length ``θ ∈ [0, h)`` at which guard ``i`` crosses zero (Illinois method).

    ``g0``, ``g1``: guard ``i`` at the start and at the end of the full step, ``k1`` the
    derivative at the start (shared by every trial step from ``x``); ``xc``, ``gc``,
    ``stages``, ``dx`` are scratch. The crossing is bracketed to ``S_EVTOL`` seconds;
    the left end is returned."""
    tol = ctx[C_S][S_EVTOL]
    a = 0.0
    fa = g0
    b = h
    fb = g1
    side = 0
    for _ in range(100):
        if b - a <= tol:
            break
        c = (a * fb - b * fa) / (fb - fa)
        if not (c > a and c < b):
            c = 0.5 * (a + b)
        rk4_from(t, x, c, flags, u, ctx, k1, xc, stages, wk)
        guards_ws(t + c, xc, flags, u, ctx, gc, dx, wk)
        fc = gc[i]
        if fc < 0.0:
            b = c
            fb = fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a = c
            fa = fc
            if side == 1:
                fb *= 0.5
            side = 1
    # The last point where the mode still held (guard >= 0): no penetration of the
    # surface, no stretched cable, no negative tension is ever handed to a reset map.
    return a


@njit_noalloc(python=True)
def pull_phase_end(Tpull, M):
    """When the pull phase ends if the cable has not gone taut before (s): at the end of
    the pull path, ``Tpull``, or after the motor-aware controller's take-up (``M_TAKEUP_T``
    more, controllers.mission.pull_reference_into)."""
    return Tpull + M[M_TAKEUP_T]


@njit_noalloc(python=True)
def switch_closes_cable(t, x, flags, Tpull, P, S):
    """The deterministic switch: at the end of the pull phase a nearly taut cable is taut.

    ``Tpull`` is the end of the pull phase (:func:`pull_phase_end`). With perfect
    tracking the cable reaches ``L`` exactly at ``t = T_pull`` with no
    relative speed, so whether the guard fires is a matter of round-off. At the end of
    the pull phase a cable within ``S_TAUTTOL`` metres of its length is therefore
    declared taut (eqs. 9-10 applied; the reset puts the bodies back on ``|r_Q - r_L| = L``).
    Returns ``EV_TAUT`` or 0.
    """
    if flags[F_PHASE] != 0 or flags[F_TAUT] != 0 or t < Tpull - 1e-12:
        return 0
    d, _, _, _ = cable_geometry_t(x[RQ : RQ + 3], x[VQ : VQ + 3], x[RL : RL + 3], x[VL : VL + 3])
    if P[P_LEN] - d <= S[S_TAUTTOL]:
        return EV_TAUT
    return 0


@njit(cache=True)
def begin_transport(t, t_switch, x, flags, M, rec):
    """Switch to the transport phase: the 11th-order load path from where the load is.

    Returns the path coefficients (eqs. 15-16) and the end time of the mission (s).
    """
    wk = workspace()
    t_end = begin_transport_ws(t, t_switch, x, flags, M, rec, wk)
    return wk[W_CTRANS], t_end


@njit_noalloc
def begin_transport_ws(t, t_switch, x, flags, M, rec, wk):
    """:func:`begin_transport` with the coefficients written into ``wk[W_CTRANS]``;
    returns the end time of the mission (s)."""
    flags[F_PHASE] = 1
    tj = wk[W_TRAJ]
    order = np.int64(6)  # not a literal: the kernel shares the compiled version with
    # the Python callers of min_derivative_coefficients
    p0 = tj[4][0]  # from the load, or M_LIFT above it (the motor-aware controller)
    for i in range(3):
        p0[i] = x[RL + i]
    p0[2] += M[M_LIFT]
    min_derivative_coefficients_into(
        p0, M[M_TARGET : M_TARGET + 3], order, M[M_TTRANS], tj[3], tj[3],
        wk[W_CTRANS], wk[W_TRAJA], tj[2], tj[0], tj[1],
    )  # fmt: skip
    for i in range(rec.shape[0]):
        rec[i] = 0.0
    rec[E_T] = t
    rec[E_KIND] = EV_PHASE
    return t_switch + M[M_TTRANS] + M[M_HOLD]


@njit_noalloc
def record_event(events, nev, rec):
    """Store an event record if there is room; returns the new event count."""
    if nev < events.shape[0]:
        for i in range(rec.shape[0]):
            events[nev, i] = rec[i]
    return nev + 1


@njit_noalloc(forceinline=True)
def write_row_ws(log, row, t, x, flags, u, diag, T, N, NQ, ctx, wk):
    """Write log row ``row``: state, input, diagnostics, constraint forces, and the
    actual rotor speeds and thrust (:func:`slungload.models.plant.actual_rotors`)."""
    log[row, L_T] = t
    log[row, L_PHASE] = flags[F_PHASE]
    log[row, L_TAUT] = flags[F_TAUT]
    log[row, L_GROUND] = flags[F_GROUND]
    for i in range(NX):
        log[row, L_X + i] = x[i]
    for i in range(NU):
        log[row, L_U + i] = u[i]
    for i in range(ND):
        log[row, L_DIAG + i] = diag[i]
    log[row, L_TEN] = T
    log[row, L_NRM] = N
    log[row, L_QGROUND] = flags[F_QGROUND]
    log[row, L_QNRM] = NQ
    S = ctx[C_S]
    vw = wind_ws(t, ctx, wk)
    health = rotor_health_t(ctx[C_P], flags[F_FAULT])
    w = wk[1][F_WACT : F_WACT + 4]
    # the commands as a tuple, as deriv_ws passes them: one compiled signature
    w_cmd = (u[U_W], u[U_W + 1], u[U_W + 2], u[U_W + 3])
    U = actual_rotors_into(x, w_cmd, u, ctx[C_P], int(S[S_MODEL]), vw, health, w)
    for i in range(4):
        log[row, L_WACT + i] = w[i]
    log[row, L_THRUST] = U


@njit(cache=True)
def write_row(log, row, t, x, flags, u, diag, T, N, NQ, ctx):
    write_row_ws(log, row, t, x, flags, u, diag, T, N, NQ, ctx, workspace())


@njit_noalloc
def log_state_ws(log, row, t, x, flags, u, ctx, dx, wk):
    """:func:`log_state`, the derivative at the logged state left in ``dx``.

    Returns ``(row, T, N, N_Q)``; the derivative is evaluated only if the row was
    written."""
    if row >= log.shape[0]:
        return row, 0.0, 0.0, 0.0
    flat = wk[1]
    diag = flat[F_LDIAG : F_LDIAG + ND]
    us = flat[F_US : F_US + NU]
    for i in range(NU):
        us[i] = u[i]
    controller_ws(t, x, flags, ctx, us, diag, wk)
    T, N, NQ = deriv_ws(t, x, flags, u, ctx, dx, diag, wk)
    write_row_ws(log, row, t, x, flags, u, diag, T, N, NQ, ctx, wk)
    return row + 1, T, N, NQ


@njit(cache=True)
def log_state(log, row, t, x, flags, u, ctx):
    """Log a row: the held input, fresh diagnostics, the constraint forces."""
    row, _, _, _ = log_state_ws(log, row, t, x, flags, u, ctx, np.empty(x.shape[0]), workspace())
    return row


@njit_noalloc(python=True)
def is_bad(x, limit):
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return True
    for i in range(3):
        if abs(x[RQ + i]) > limit or abs(x[RL + i]) > limit:
            return True
    for i in range(3):
        if abs(x[OMG + i]) > OMEGA_LIMIT:
            return True
    return False


@njit_noalloc(python=True)
def start_run(x, flags, P, M, wk):
    """Set the run state of ``wk`` for a flight starting at ``t = 0`` from ``(x, flags)``.

    A flight started in the transport phase (tests, studies) begins its load path here
    and now (no phase event is recorded)."""
    run = wk[W_RUN]
    for i in range(NRUN):
        run[i] = 0.0
    run[RUN_TSWITCH] = np.inf
    run[RUN_TEND] = np.inf
    run[RUN_FAULT] = 1.0 if P[P_FAULT_ROTOR] > 0.0 and flags[F_FAULT] == 0 else 0.0
    run[RUN_STATUS] = ST_OK
    wk[W_ROWS][R_WIND, 0] = np.nan
    if flags[F_PHASE] == 1:
        run[RUN_TSWITCH] = 0.0
        run[RUN_TEND] = begin_transport_ws(0.0, 0.0, x, flags, M, wk[W_REC], wk)


def python_context(stat: tuple, wk: tuple) -> tuple:
    """:func:`run_context` for Python callers.

    A compiled function without reference counting must not hand arrays back to Python,
    so this builds the same tuple in Python.

    Parameters
    ----------
    stat : tuple
        The mission's arrays ``(cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W)``
        (:func:`mission_arrays`).
    wk : tuple
        The workspace (:func:`workspace`), whose run state gives the switch time and the
        transport path.

    Returns
    -------
    tuple
        The context tuple of the ``*_ws`` functions, slots ``C_*``.
    """
    cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W = stat
    return (wk[W_RUN][RUN_TSWITCH], cpull, Tpull, wk[W_CTRANS], Ttrans, P, Pc, Gn, M, S, W)


@njit_noalloc
def run_context(stat, wk):
    """The context tuple of the ``*_ws`` functions from the mission's arrays
    ``stat = (cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W)`` and the run state."""
    cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W = stat
    return (wk[W_RUN][RUN_TSWITCH], cpull, Tpull, wk[W_CTRANS], Ttrans, P, Pc, Gn, M, S, W)


# --- the hybrid step's decisions, shared by both integrators -----------------------
# A control period is a loop of: the fault's onset (fault_onset), the next stop
# (next_stop), an advance to that stop or to the first guard crossing before it (RK4
# with Illinois here, fly_period; DOP853 with scipy's events in
# simulation.reference), and the resolution of what the advance ended on
# (resolve_step). Only the advance differs between the integrators.


@njit_noalloc(forceinline=True, python=True)
def fault_onset(t, flags, rec, events, nev):
    """The motor fault sets in at ``t`` (s): ``F_FAULT`` raised, the event recorded
    (``rec`` is scratch); returns the new event count."""
    flags[F_FAULT] = 1
    for i in range(NE):
        rec[i] = 0.0
    rec[E_T] = t
    rec[E_KIND] = EV_FAULT
    return record_event(events, nev, rec)


@njit_noalloc(forceinline=True, python=True)
def next_stop(t_tick, flags, T_pull_end, t_end, S, fault_pending, t_fault):
    """Where an advance must stop (s): the end of the control period ``t_tick``, the end
    of the pull phase ``T_pull_end``, the end of the mission ``t_end``, the stop time
    ``S_TMAX`` or a pending motor fault's time ``t_fault``, whichever comes first."""
    t_stop = t_tick
    if flags[F_PHASE] == 0 and T_pull_end < t_stop:
        t_stop = T_pull_end
    if t_end < t_stop:
        t_stop = t_end
    if S[S_TMAX] < t_stop:
        t_stop = S[S_TMAX]
    if fault_pending and t_fault < t_stop:
        t_stop = t_fault
    return t_stop


@njit_noalloc(forceinline=True, python=True)
def resolve_step(kind, t, x, flags, u, stat, log, events, wk, T_pull_end, project, row, nev):
    """Resolve what an advance ended on at ``t`` (s), ``kind`` the guard event it
    located (``EV_*``) or 0, in place on ``x``, ``flags``, ``log``, ``events`` and the run
    state of ``wk`` (``RUN_TSWITCH``, ``RUN_TEND``).

    In order: the deterministic switch at the pull's end (:func:`switch_closes_cable`);
    an event logged before, its reset map applied (:func:`apply_event`), recorded and
    logged after, ending the flight if the quadrotor crashed, the event buffer is full
    or the events chatter (``S_CHAT_N`` within ``S_CHAT_W`` s); a taut event in the pull
    starting the transport there; with no event and ``project``, the projection onto the
    taut cable; the switch to the transport phase (its path, the integral carried over,
    logged before and after); the end of the mission or the stop time; divergence.
    Returns ``(row, nev, status, done)``."""
    run = wk[W_RUN]
    rec = wk[W_REC]
    dxg = wk[W_VEC][V_DX]
    P = stat[A_P]
    S = stat[A_S]
    chat_n = int(S[S_CHAT_N])
    status = ST_OK
    done = False
    ctx = run_context(stat, wk)
    if kind == 0:
        kind = switch_closes_cable(t, x, flags, T_pull_end, P, S)
    if kind != 0:
        row, _, _, _ = log_state_ws(log, row, t, x, flags, u, ctx, dxg, wk)
        apply_event(kind, x, flags, P, S, rec)
        rec[E_T] = t
        rec[E_KIND] = kind
        nev = record_event(events, nev, rec)
        if crashes(kind, rec, S):
            status = ST_CRASHED  # the quadrotor hit the surface
            done = True
        elif nev >= events.shape[0]:
            status = ST_LOGFULL
            done = True
        elif nev > chat_n and t - events[nev - 1 - chat_n, E_T] < S[S_CHAT_W]:
            status = ST_CHATTER
            done = True
        if kind == EV_TAUT and flags[F_PHASE] == 0:
            run[RUN_TSWITCH] = t  # pull ends at the jerk: transport starts here
            ctx = run_context(stat, wk)
        row, _, _, _ = log_state_ws(log, row, t, x, flags, u, ctx, dxg, wk)
    elif flags[F_TAUT] and project:
        project_taut(
            x[RQ : RQ + 3],
            x[VQ : VQ + 3],
            x[RL : RL + 3],
            x[VL : VL + 3],
            P[P_MQ],
            P[P_ML],
            P[P_LEN],
            flags[F_GROUND],
        )
    if flags[F_PHASE] == 0 and (run[RUN_TSWITCH] <= t or t >= T_pull_end - 1e-12):
        run[RUN_TSWITCH] = min(run[RUN_TSWITCH], t)
        row, _, _, _ = log_state_ws(log, row, t, x, flags, u, ctx, dxg, wk)
        run[RUN_TEND] = begin_transport_ws(t, run[RUN_TSWITCH], x, flags, stat[A_M], rec, wk)
        carry_integral(x, stat[A_GN], stat[A_PC], t)
        ctx = run_context(stat, wk)
        nev = record_event(events, nev, rec)
        row, _, _, _ = log_state_ws(log, row, t, x, flags, u, ctx, dxg, wk)
    if t >= run[RUN_TEND] - 1e-12 or t >= S[S_TMAX] - 1e-12:
        done = True
    if is_bad(x, S[S_DIVLIM]):
        status = ST_DIVERGED
        done = True
    return row, nev, status, done


@njit_noalloc(nogil=True, forceinline=True)
def fly_period(x, flags, u, stat, log, events, wk):
    """Fly from the run's time to the end of its control period with the input ``u`` held.

    The step of the hybrid integrator (module doc): RK4 substeps, each ending at the
    stop of :func:`next_stop` (the period's end, the end of the pull path, the end of the
    mission, the stop time or the motor fault, whichever comes first); the guards at
    both ends; a crossing located inside the step by the Illinois method and the state
    advanced to it; then :func:`resolve_step` (the reset map, logged before and after;
    the deterministic switch; the projection onto the taut cable; the phase switch to
    the transport path; the checks for divergence and a crash), the part the reference
    integrator shares.

    ``x``, ``flags``, ``log``, ``events`` and the run state in ``wk`` are updated in
    place. Returns True when the flight is over (status ``wk[W_RUN][RUN_STATUS]``: not
    ok, or the mission or stop time is over); the period counter is not advanced.
    """
    cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W = stat
    T_pull_end = pull_phase_end(Tpull, M)
    run = wk[W_RUN]
    V = wk[W_VEC]
    k1 = V[V_K1]
    xn = V[V_XN]
    xc = V[V_XC]
    dxg = V[V_DX]
    stages = wk[W_STAGES]
    G = wk[W_GUARDS]
    g0 = G[0]
    g1 = G[1]
    gc = G[2]
    rec = wk[W_REC]
    diag_s = wk[W_FLAT][F_DIAG : F_DIAG + ND]
    n = x.shape[0]
    dt = S[S_DT]
    h_sub = dt / int(S[S_SUB])
    project = S[S_PROJECT] != 0.0
    t_fault = P[P_FAULT_T]
    t = run[RUN_T]
    row = np.int64(run[RUN_ROW])
    nev = np.int64(run[RUN_NEV])
    fault_pending = run[RUN_FAULT] != 0.0
    k1_ok = run[RUN_K1OK] != 0.0
    T0 = run[RUN_T0]
    N0 = run[RUN_N0]
    NQ0 = run[RUN_NQ0]
    status = ST_OK
    ctx = run_context(stat, wk)
    t_tick = (np.int64(run[RUN_TICK]) + 1) * dt
    done = False
    while t < t_tick - 1e-13 and not done:
        if fault_pending and t >= t_fault - 1e-12:
            fault_pending = False
            k1_ok = False
            nev = fault_onset(t, flags, rec, events, nev)
        t_stop = next_stop(t_tick, flags, T_pull_end, run[RUN_TEND], S, fault_pending, t_fault)
        h = min(h_sub, t_stop - t)
        if not k1_ok:
            T0, N0, NQ0 = deriv_ws(t, x, flags, u, ctx, k1, diag_s, wk)
        k1_ok = False
        guard_values(x, flags, P, T0, N0, NQ0, g0)
        kind = immediate_event(x, flags, g0)
        if kind == 0:
            rk4_from(t, x, h, flags, u, ctx, k1, xn, stages, wk)
            guards_ws(t + h, xn, flags, u, ctx, g1, dxg, wk)
            theta = h
            for i in range(N_GUARDS):
                if np.isfinite(g0[i]) and np.isfinite(g1[i]) and g0[i] >= 0.0 and g1[i] < 0.0:
                    th = locate_ws(
                        t, x, h, i, g0[i], g1[i], flags, u, ctx, k1, xc, gc, stages, dxg, wk
                    )
                    if kind == 0 or th < theta:
                        theta = th
                        kind = guard_kind(i)
            if kind != 0 and theta < h:
                rk4_outlined(t, x, theta, flags, u, ctx, k1, xn, stages, wk)
            for i in range(n):
                x[i] = xn[i]
            t = t + theta
            if kind == 0 and t_stop - t < 1e-12:
                t = t_stop  # land exactly on ticks and phase ends
        row, nev, status, done = resolve_step(
            kind, t, x, flags, u, stat, log, events, wk, T_pull_end, project, row, nev
        )
        ctx = run_context(stat, wk)
    run[RUN_T] = t
    run[RUN_ROW] = row
    run[RUN_NEV] = nev
    run[RUN_FAULT] = 1.0 if fault_pending else 0.0
    run[RUN_K1OK] = 0.0
    run[RUN_STATUS] = status
    return done


@njit_noalloc
def sensed_state(x, buf, tick, S, xm, scratch, sensed):
    """What the controller sees at period ``tick``: ``xm`` filled by
    :func:`slungload.models.sensors.measure_into`, or, with no delay and no noise
    (``sensed`` False), the true state ``x`` itself (no copy, no buffer). Returns one of
    the two arrays it is given (for other compiled code only, see slungload._jit)."""
    if not sensed:
        return x
    measure_into(x, buf, tick, S, xm, scratch)
    return xm


@njit_noalloc(python=True)
def flight_over(run, t_max):
    """The flight of run state ``run`` (``wk[W_RUN]``) has ended: its status is not ok,
    or its time has reached the mission's end or ``t_max`` (s)."""
    t = run[RUN_T]
    return run[RUN_STATUS] != ST_OK or t >= min(run[RUN_TEND], t_max) - 1e-12


@njit_noalloc(nogil=True, forceinline=True)
def period_loop(
    x, flags, u, diag, stat, log, events, wk, buf, n, t_max, t_stop, z_floor, upright,
    control, progress,
):  # fmt: skip
    """The loop over control periods, for every driver: up to ``n`` periods of
    :func:`fly_period`; returns the number flown.

    ``control`` True (the kernel, :func:`fly_loop`): before each period the compiled
    controller sees the measured state (delay buffer ``buf``, noise) and sets ``u``
    (diagnostics in ``diag``), and a log row is written (``ST_LOGFULL`` when there is no
    room); it stops when the flight is over, or when asked (``progress[2]`` set, if
    ``progress`` has three entries: ``ST_INTERRUPTED``), and reports the time in
    ``progress[0:2]``. The log row's derivative is the next step's first RK stage when
    nothing has changed since (not with the controller at every stage, ``S_CONT``: there
    the derivative sets the input).

    ``control`` False (a held input ``u``: :class:`slungload.simulation.stepper.Flight`,
    the environments, ``fly_with``): before each period it stops at the flight's end
    (:func:`flight_over`, with ``t_max``, s) or at ``t_stop`` (s); after each, when the
    status is not ok, the quadrotor is below ``z_floor`` (m) or, with ``upright``,
    tilted past 90° (``R[2, 2] < 0``). With a sensor delay each period's state goes
    into ``buf``, as measuring it would."""
    S = stat[A_S]
    run = wk[W_RUN]
    V = wk[W_VEC]
    k1 = V[V_K1]
    xm = V[V_XM]
    dxg = V[V_DX]
    diag_s = wk[W_FLAT][F_DIAG : F_DIAG + ND]
    meas = wk[W_ROWS][R_MEAS : R_MEAS + MEASURE_ROWS]
    reuse = S[S_CONT] == 0.0
    sensed = sensors_active(S)
    delayed = buf.shape[0] > 1
    stoppable = progress.shape[0] > 2
    first = True
    flown = 0
    while flown < n:
        if not control and (flight_over(run, t_max) or run[RUN_T] >= t_stop):
            break
        if control:
            tick = np.int64(run[RUN_TICK])
            t = run[RUN_T]
            ctx = run_context(stat, wk)
            xs = sensed_state(x, buf, tick, S, xm, meas, sensed)
            controller_ws(t, xs, flags, ctx, u, diag, wk)
            row = np.int64(run[RUN_ROW])
            if first:  # (a fresh derivative: the first period's k1 is computed there)
                row, _, _, _ = log_state_ws(log, row, t, x, flags, u, ctx, dxg, wk)
                run[RUN_ROW] = row
            elif row < log.shape[0]:
                if sensed:  # log the errors of the true state, not of the measured one
                    row, T0, N0, NQ0 = log_state_ws(log, row, t, x, flags, u, ctx, k1, wk)
                else:  # the controller has just filled diag for this very state
                    T0, N0, NQ0 = deriv_ws(t, x, flags, u, ctx, k1, diag_s, wk)
                    write_row_ws(log, row, t, x, flags, u, diag, T0, N0, NQ0, ctx, wk)
                    row += 1
                run[RUN_ROW] = row
                run[RUN_T0] = T0
                run[RUN_N0] = N0
                run[RUN_NQ0] = NQ0
                run[RUN_K1OK] = 1.0 if reuse else 0.0  # (t, x, flags, u) stay until the step
            else:
                run[RUN_STATUS] = ST_LOGFULL
                break
            first = False
        # one call site: fly_period is inlined, and a loop around it compiled to two
        # (loop rotation) would copy the whole period twice
        done = fly_period(x, flags, u, stat, log, events, wk)
        flown += 1
        if control:
            if done:
                break
            if stoppable and progress[2] != 0.0:  # asked to stop (SIGTERM, Ctrl-C)
                run[RUN_STATUS] = ST_INTERRUPTED
                break
            run[RUN_TICK] += 1
            progress[0] = run[RUN_T]
            progress[1] = run[RUN_TEND]
        else:
            run[RUN_TICK] += 1
            if delayed:
                record_state(x, buf, np.int64(run[RUN_TICK]))
            if run[RUN_STATUS] != ST_OK or not x[RQ + 2] >= z_floor:
                break
            if upright and not x[ROT + 8] >= 0.0:
                break
    return flown


@njit_noalloc(nogil=True, python=True)
def fly_loop(x, flags, u, diag, stat, log, events, progress, sensor_buf, wk):
    """The kernel's flight: :func:`period_loop` with the compiled controller until the
    flight is over, then the closing log row; returns the status."""
    period_loop(
        x, flags, u, diag, stat, log, events, wk, sensor_buf, np.int64(1) << 62, np.inf,
        np.inf, -np.inf, False, True, progress,
    )  # fmt: skip
    run = wk[W_RUN]
    status = np.int64(run[RUN_STATUS])
    row = np.int64(run[RUN_ROW])
    t = run[RUN_T]
    if status != ST_OK or (row > 0 and log[row - 1, L_T] != t):
        dxg = wk[W_VEC][V_DX]
        row, _, _, _ = log_state_ws(log, row, t, x, flags, u, run_context(stat, wk), dxg, wk)
        run[RUN_ROW] = row
    return status


def mission_arrays(cpull, Tpull, P, Pc, Gn, M, S, W) -> tuple:
    """The tuple ``stat`` that :func:`fly_period`, :func:`fly_loop` and :func:`run_context` take.

    ``stat = (cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W)``: the mission's arrays, which
    stay the same over a flight.

    Parameters
    ----------
    cpull : numpy.ndarray
        The pull path's coefficients (m), shape (3, N), in normalised time.
    Tpull : float or numpy.ndarray
        The pull path's duration (s).
    P : numpy.ndarray
        The plant's parameters (layout ``P_*``, SI units).
    Pc : numpy.ndarray
        The controller's (design) model of the plant (layout ``P_*``, SI units).
    Gn : numpy.ndarray
        The gains (layout ``G_*``).
    M : numpy.ndarray
        The mission vector (layout ``M_*``, SI units).
    S : numpy.ndarray
        The settings vector (layout ``S_*``, SI units).
    W : numpy.ndarray
        The wind series (n, 3) in m/s, sampled every ``S[S_WDT]`` seconds.

    Returns
    -------
    tuple
        ``(cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W)``, with ``Tpull`` and the transport
        duration ``Ttrans = M[M_TTRANS]`` (s) as floats.
    """
    return (cpull, float(Tpull), float(M[M_TTRANS]), P, Pc, Gn, M, S, W)


def simulate(x0, flags0, cpull, Tpull, P, Pc, Gn, M, S, W, log, events, progress):
    """Fly the whole mission from ``x0``.

    ``W`` is the wind series (n, 3) sampled every ``S[S_WDT]`` seconds
    (:func:`slungload.disturbances.wind.wind_at`). A motor fault (``P_FAULT_*``) is a
    step boundary: the flag ``F_FAULT`` is raised exactly at its time and recorded as
    an event.

    Everything is allocated here, once; the compiled loop (:func:`fly_loop`) allocates
    nothing and releases the GIL, so flights run in threads in parallel. (A plain
    function: compiled, it would re-optimise the whole loop it calls, seconds of the
    first run's compilation for nothing.)

    Parameters
    ----------
    x0 : numpy.ndarray
        The initial state (layout in :mod:`slungload.models.layout`, SI units).
    flags0 : numpy.ndarray
        The initial mode flags (layout ``F_*``).
    cpull : numpy.ndarray
        The pull path's coefficients (m), shape (3, N), in normalised time.
    Tpull : float or numpy.ndarray
        The pull path's duration (s).
    P : numpy.ndarray
        The plant's parameters (layout ``P_*``, SI units).
    Pc : numpy.ndarray
        The controller's (design) model of the plant (layout ``P_*``, SI units).
    Gn : numpy.ndarray
        The gains (layout ``G_*``).
    M : numpy.ndarray
        The mission vector (layout ``M_*``, SI units).
    S : numpy.ndarray
        The settings vector (layout ``S_*``, SI units).
    W : numpy.ndarray
        The wind series (n, 3) in m/s, sampled every ``S[S_WDT]`` seconds.
    log : numpy.ndarray
        The log (rows x ``NLOG``), filled in place: one row per control period plus a
        row just before and just after each event (columns ``L_*``, SI units).
    events : numpy.ndarray
        The events (rows x ``NE``), filled in place: one row per event.
    progress : numpy.ndarray
        ``progress[0]`` is set to the simulated time (s) at every control period, so a
        caller running this in a thread can show progress; ``progress[1]`` to the
        expected end time (s) once the transport phase has begun. Setting
        ``progress[2]`` (if it has three entries) from another thread stops the flight at
        the end of the current control period, status ``ST_INTERRUPTED`` (how SIGTERM
        and Ctrl-C stop a long flight).

    Returns
    -------
    tuple
        ``(status, n_rows, n_events, t_final, ctrans, t_switch)``: the status
        (``ST_*``), the rows of ``log`` and of ``events`` filled, the final time (s), the
        transport path's coefficients (m) and the switch time (s).
    """
    x = np.array(x0, dtype=np.float64)
    flags = np.array(flags0, dtype=np.int64)
    wk = workspace()
    u = np.zeros(NU)
    diag = np.empty(ND)
    sensor_buf = start_sensors(x, S)
    start_run(x, flags, P, M, wk)
    stat = mission_arrays(cpull, Tpull, P, Pc, Gn, M, S, W)
    try:
        status = fly_loop(x, flags, u, diag, stat, log, events, progress, sensor_buf, wk)
    except (ValueError, ZeroDivisionError):
        # a law's singularity raised inside the compiled loop (eq. 34 with the thrust
        # axis along q_c, ...): the run stops as diverged, keeping the periods flown whole
        status = ST_DIVERGED
    run = wk[W_RUN]
    row = int(run[RUN_ROW])
    nev = int(run[RUN_NEV])
    return (
        int(status),
        min(row, log.shape[0]),
        min(nev, events.shape[0]),
        float(run[RUN_T]),
        wk[W_CTRANS].copy(),
        float(run[RUN_TSWITCH]),
    )
