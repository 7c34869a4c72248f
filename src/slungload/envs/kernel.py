"""The environments' step, compiled: action to input, the held-action frame, the
observation, the reward and the termination, for one flight or for a range of them.

:class:`~slungload.envs.pickup.PickUpTransportEnv` calls :func:`step_env` on its
:class:`~slungload.simulation.stepper.Flight`'s arrays;
:class:`~slungload.envs.vector.PickUpTransportVectorEnv` calls :func:`step_envs` on the
same arrays stacked along a first axis of ``num_envs``, one range of environments per
thread (the functions release the GIL and allocate nothing). Both therefore compute
every number of a step the same way; the meaning of each (spaces, reward, termination)
is documented on :class:`~slungload.envs.pickup.PickUpTransportEnv`.

The frame is :func:`slungload.simulation.stepper.fly_periods`: the kernel's own control
period (:func:`slungload.simulation.kernel.fly_period`), ``frame_skip`` times, stopping
after the first that fails. The sensor noise of the observation is seeded per flight
and period (:func:`slungload.simulation.stepper.seed_noise`), so the threads'
interleaving does not change it.
"""

from __future__ import annotations

import numpy as np

from slungload._jit import njit_noalloc
from slungload.controllers.mission import pull_position_t
from slungload.models.design import allocate_into
from slungload.models.layout import (
    F_GROUND,
    F_PHASE,
    F_TAUT,
    NU,
    OMG,
    P_WMAX,
    P_WMIN,
    RL,
    ROT,
    RQ,
    ST_CRASHED,
    ST_OK,
    U_QZD,
    U_TAU,
    U_UD,
    U_W,
    VL,
    VQ,
)
from slungload.models.sensors import MEASURE_ROWS, measure_into
from slungload.simulation.kernel import (
    A_CPULL,
    A_GN,
    A_M,
    A_P,
    A_PC,
    A_S,
    A_TPULL,
    A_TTRANS,
    A_W,
    R_MEAS,
    RUN_STATUS,
    RUN_T,
    RUN_TICK,
    RUN_TSWITCH,
    V_XM,
    W_CTRANS,
    W_ROWS,
    W_RUN,
    W_VEC,
    flight_over,
)
from slungload.simulation.stepper import fly_periods, seed_noise
from slungload.trajectories import evaluate_position_t

# --- the environment's settings, one float array (E_*) ----------------------------
E_MODE = 0  # action mode: MODE_WRENCH or MODE_ROTORS
E_SKIP = 1  # frame_skip: control periods per step
E_TMAX = 2  # the flight's stop time (s): Flight.t_max
E_EPISODE = 3  # episode length (s)
E_HOVER = 4  # wrench mode: thrust of a[0] = 0, m_Q g (N)
E_TAU = 5  # wrench mode: torque limits (3, N m)
E_WMIN = 8  # rotor mode: the rotor-speed range a[i] = -1 .. 1 maps to (rad/s)
E_WMAX = 9
E_L = 10  # cable length (m)
E_EFFORT = 11  # reward weights
E_BONUS = 12
E_PENALTY = 13
NE_ENV = 14

MODE_WRENCH = 0
MODE_ROTORS = 1

# --- what a step returns besides the observation, one float array (I_*) -----------
I_T = 0  # time (s)
I_STATUS = 1  # the flight's status (ST_*)
I_FAIL = 2  # FAIL_*; it stays once set (stepping on after a failure flies nothing)
I_PHASE = 3  # 0 pull, 1 transport
I_TAUT = 4
I_GROUND = 5  # the load rests on the surface
I_QERR = 6  # |r_Q - target| (m, clipped)
I_LERR = 7  # transport: |r_L - r_L^d| (m, clipped); pull: NaN
I_TRACK = 8  # the active phase's tracking error (m, clipped)
I_REWARD = 9
I_TERM = 10  # 1: terminated
I_TRUNC = 11  # 1: truncated
NI = 12

FAIL_NONE = 0
FAIL_GROUND = 1
FAIL_STATUS = 2
FAIL_TILT = 3
FAILURE_NAMES = ("", "ground", "status", "tilt")

#: tracking errors entering the reward are clipped to this (m)
ERROR_CLIP_M = 10.0

# --- observation indices (float32 vector of length OBS_DIM) -----------------------
OBS_QUAD_ERROR = slice(0, 3)  # measured r_Q minus the quadrotor target (m)
OBS_V_Q = slice(3, 6)  # measured quadrotor velocity (m/s)
OBS_R = slice(6, 15)  # measured attitude R, body to world, row-major (no unit)
OBS_OMEGA = slice(15, 18)  # measured body angular velocity (rad/s)
OBS_LOAD_REL = slice(18, 21)  # measured r_L - r_Q (m)
OBS_V_L = slice(21, 24)  # measured load velocity (m/s)
OBS_LOAD_ERROR = slice(24, 27)  # transport: measured r_L - r_L^d (m); pull: zeros
OBS_TAUT = 27  # 1 while the cable is taut
OBS_GROUND = 28  # 1 while the load rests on the surface
OBS_PHASE = 29  # 0 pull, 1 transport
OBS_TIME = 30  # t / episode length (no unit, 0..1)
OBS_DIM = 31


@njit_noalloc(python=True)
def failure_of(run, x):
    """The failure (``FAIL_*``) of a flight's state: ``FAIL_GROUND`` if it crashed,
    ``FAIL_STATUS`` for any other status but ok (diverged, a NaN state too, chattering,
    log full), ``FAIL_TILT`` past 90° of tilt (``R[2, 2] < 0``), else ``FAIL_NONE``."""
    status = run[RUN_STATUS]
    if status == ST_CRASHED:
        return FAIL_GROUND
    if status != ST_OK:
        return FAIL_STATUS
    if not x[ROT + 8] >= 0.0:
        return FAIL_TILT
    return FAIL_NONE


@njit_noalloc(python=True)
def action_input_into(a, E, Pc, u):
    """The kernel input ``u`` (layout ``U_*``) of action ``a`` (4, clipped to [-1, 1]).

    Rotor mode: ``ω_i = ω_min + (a_i + 1)/2 (ω_max - ω_min)`` (rad/s), clipped to the
    controller model's range. Wrench mode: ``U = (a_0 + 1) m_Q g`` (N),
    ``τ = a_{1:4} τ_max`` (N m), the speeds from eq. 1 inverted, each ``ω_i²`` clipped to
    the rotor range (:func:`slungload.models.design.allocate_into`); the thrust and
    torque asked for are kept in ``U_UD``, ``U_TAU`` (NaN in rotor mode)."""
    for i in range(NU):
        u[i] = 0.0
    if E[E_MODE] == MODE_ROTORS:
        lo = Pc[P_WMIN]
        hi = Pc[P_WMAX]
        for i in range(4):
            w = E[E_WMIN] + 0.5 * (a[i] + 1.0) * (E[E_WMAX] - E[E_WMIN])
            u[U_W + i] = min(max(w, lo), hi)
        u[U_UD] = np.nan
        for i in range(3):
            u[U_TAU + i] = np.nan
    else:
        thrust = (a[0] + 1.0) * E[E_HOVER]
        for i in range(3):
            u[U_TAU + i] = a[1 + i] * E[E_TAU + i]
        allocate_into(thrust, u[U_TAU : U_TAU + 3], Pc, u[U_W : U_W + 4])
        u[U_UD] = thrust
    for i in range(3):
        u[U_QZD + i] = np.nan


@njit_noalloc
def clipped_error(r, i0, p0, p1, p2):
    """``|r[i0:i0+3] - p|`` (m), clipped to :data:`ERROR_CLIP_M` (and that when not
    finite)."""
    d0 = r[i0] - p0
    d1 = r[i0 + 1] - p1
    d2 = r[i0 + 2] - p2
    e = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if not np.isfinite(e):
        return ERROR_CLIP_M
    return min(e, ERROR_CLIP_M)


@njit_noalloc(python=True)
def observe_into(x, flags, stat, wk, buf, stream, E, low, high, obs, info):
    """The observation of the flight now into ``obs`` (float32, ``OBS_DIM``), its time,
    status, phase, flags and tracking errors into ``info`` (``I_*``); returns the
    active phase's tracking error (m).

    The observation is of the measured state (sensor delay and noise, as
    :meth:`Flight.measured <slungload.simulation.stepper.Flight.measured>`: the delay
    buffer records the state, the noise is seeded for the flight and period), the errors
    of the true state. Targets: pull, the pull reference ``r_Q^d``
    (:func:`slungload.controllers.mission.pull_position_t`); transport, ``r_L^d`` of the
    transport path (eqs. 15-16) and the quadrotor's ``r_L^d + L e3``. Non-finite values
    become 0, then the observation is clipped to the space's bounds ``low``, ``high``."""
    cpull, Tpull, Ttrans, P, Pc, Gn, M, S, W = stat
    run = wk[W_RUN]
    t = run[RUN_T]
    tick = np.int64(run[RUN_TICK])
    xm = wk[W_VEC][V_XM]
    seed_noise(S, tick, stream)
    measure_into(x, buf, tick, S, xm, wk[W_ROWS][R_MEAS : R_MEAS + MEASURE_ROWS])
    transport = flags[F_PHASE] == 1
    L = E[E_L]
    if transport:
        l0, l1, l2 = evaluate_position_t(wk[W_CTRANS], Ttrans, t - run[RUN_TSWITCH])
        q0, q1, q2 = l0, l1, l2 + L
    else:
        q0, q1, q2 = pull_position_t(cpull, Tpull, M, t)
        l0 = l1 = l2 = 0.0
    o = obs
    o[0] = xm[RQ] - q0
    o[1] = xm[RQ + 1] - q1
    o[2] = xm[RQ + 2] - q2
    for k in range(3):
        o[3 + k] = xm[VQ + k]
        o[15 + k] = xm[OMG + k]
        o[18 + k] = xm[RL + k] - xm[RQ + k]
        o[21 + k] = xm[VL + k]
    for k in range(9):
        o[6 + k] = xm[ROT + k]
    if transport:
        o[24] = xm[RL] - l0
        o[25] = xm[RL + 1] - l1
        o[26] = xm[RL + 2] - l2
    else:
        o[24] = 0.0
        o[25] = 0.0
        o[26] = 0.0
    o[OBS_TAUT] = flags[F_TAUT]
    o[OBS_GROUND] = flags[F_GROUND]
    o[OBS_PHASE] = flags[F_PHASE]
    o[OBS_TIME] = t / E[E_EPISODE]
    for k in range(OBS_DIM):
        v = o[k]  # (float32 already: a value beyond its range became inf)
        if not np.isfinite(v):
            v = 0.0
        o[k] = min(max(v, low[k]), high[k])
    eq = clipped_error(x, RQ, q0, q1, q2)
    info[I_T] = t
    info[I_STATUS] = run[RUN_STATUS]
    info[I_PHASE] = flags[F_PHASE]
    info[I_TAUT] = flags[F_TAUT]
    info[I_GROUND] = flags[F_GROUND]
    info[I_QERR] = eq
    if transport:
        el = clipped_error(x, RL, l0, l1, l2)
        info[I_LERR] = el
        info[I_TRACK] = el
        return el
    info[I_LERR] = np.nan
    info[I_TRACK] = eq
    return eq


@njit_noalloc(nogil=True, python=True)
def step_env(a, x, flags, u, stat, log, events, wk, buf, stream, E, low, high, obs, info):
    """One environment step: action ``a`` (4 floats, clipped to [-1, 1]) held over
    ``frame_skip`` control periods (none once the episode has failed), then the
    observation into ``obs`` and the rest into ``info`` (``I_*``: the failure, reward,
    termination and truncation too).

    Reward ``-e - effort_weight mean(a²) + airborne_bonus [transport, load in the air]
    - failure_penalty [terminated]``, ``e`` the active phase's clipped tracking error
    (m). Terminated: a failure (``info[I_FAIL]``); truncated: not terminated and the
    flight is over (its end or stop time) or the episode's length is reached."""
    run = wk[W_RUN]
    action_input_into(a, E, stat[A_PC], u)
    failure = np.int64(info[I_FAIL])
    t_episode = E[E_EPISODE] - 1e-9  # (a period starting there is not flown)
    if failure == FAIL_NONE:
        fly_periods(
            x, flags, u, stat, log, events, wk, np.int64(E[E_SKIP]), E[E_TMAX], t_episode,
            -np.inf, True, buf,
        )  # fmt: skip
        failure = failure_of(run, x)
    terminated = failure != FAIL_NONE
    truncated = not terminated and (flight_over(run, E[E_TMAX]) or run[RUN_T] >= t_episode)
    e = observe_into(x, flags, stat, wk, buf, stream, E, low, high, obs, info)
    s = 0.0
    for i in range(4):
        s += a[i] * a[i]
    reward = -e - E[E_EFFORT] * (s / 4.0)
    if flags[F_PHASE] == 1 and flags[F_GROUND] == 0:
        reward += E[E_BONUS]
    if terminated:
        reward -= E[E_PENALTY]
    info[I_FAIL] = failure
    info[I_REWARD] = reward
    info[I_TERM] = 1.0 if terminated else 0.0
    info[I_TRUNC] = 1.0 if truncated else 0.0


@njit_noalloc(nogil=True, python=True)
def step_envs(i0, i1, A, X, FLAGS, U, stat, log, EVENTS, wk, BUF, E, low, high, skip, OBS, INFO):
    """:func:`step_env` for environments ``i0 .. i1 - 1`` of a stack (every array with a
    first axis of ``num_envs``; the wind series ``stat[A_W]`` and the log, which the
    environments do not keep, are shared), skipping those with ``skip[i]`` (the ones
    the vector environment resets this step). ``stream`` is 0, as for one environment."""
    for i in range(i0, i1):
        if skip[i]:
            continue
        st = (
            stat[A_CPULL][i], stat[A_TPULL][i], stat[A_TTRANS][i], stat[A_P][i],
            stat[A_PC][i], stat[A_GN][i], stat[A_M][i], stat[A_S][i], stat[A_W],
        )  # fmt: skip
        w = (
            wk[0][i], wk[1][i], wk[2][i], wk[3][i], wk[4][i], wk[5][i], wk[6][i], wk[7][i],
            wk[8][i], wk[9][i],
        )  # fmt: skip
        step_env(
            A[i], X[i], FLAGS[i], U[i], st, log, EVENTS[i], w, BUF[i], 0, E, low, high,
            OBS[i], INFO[i],
        )  # fmt: skip
