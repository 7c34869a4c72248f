"""The motor-aware controller: the paper's laws (eqs. 17-42) with what the OS4 motors and
wind need (docs/motor-aware.md; ``[controller] name = "motor-aware"``).

1. **A lead on the rotor commands.** The allocation of eq. 1 gives the rotor speeds
   ``ω_d`` the laws ask for; the motors deliver them through a lag of about
   ``τ = 0.12 s`` ([S1]'s dominant pole), which the paper's design model does not have.
   The controller keeps a model ``ω̂`` of what the motors do with its commands,
   ``τ dω̂/dt = c - ω̂`` (state slots ``CM``), and commands

       c = sat(ω̂ + K (ω_d - ω̂)),                                       (MA1)

   (with the factor ``K_yaw`` instead of ``K`` on the yaw mode of ``ω_d - ω̂``, the
   speeds of rotors 1, 3 against 2, 4: the yaw torque comes mostly from the rotors'
   spin-up reaction at high frequency, which a lead would amplify), so that,
   unsaturated, ``ω̂`` follows ``ω_d`` with the time constant ``τ/K``, and
   ``c = K (τ s + 1)/(τ s + K) ω_d``: a lead whose zero cancels the motor's pole and
   whose pole sits ``K`` times further out (``[gains.motor] lead``, ``time_constant``).
   ``sat`` is the rotor speed range, so the model never winds up beyond what the motors
   can be asked, and rounds to the motor command's grid (``command_step``; [S1]'s byte):
   the model then integrates what the motors really get, and the lead's own loop
   (``c`` from ``ω̂``, ``ω̂`` from the rounded ``c``) carries each rounding error into the
   next command, so the mean command is the one asked for and the rounding noise is
   pushed to high frequency (first-order noise shaping).
2. **Integral action in both phases.** The pull adds ``-k_i ξ`` to the quadrotor's
   commanded acceleration (eq. 33, ``[gains.pull] k_i``; controllers/position.py), the
   transport to the load's (eq. 19, as before). The load's integral is held while the
   load rests on the surface (the load error is then the surface's doing, not a
   disturbance's), and at the switch to the transport the quadrotor's integral is
   carried over as the same force (:func:`carry_integral`), so a wind estimated in the
   pull is not learned again.
3. **The rotors' climb loss fed forward.** A rotor climbing along its axis at ``v``
   loses thrust (momentum inflow: about 0.89 N per m/s for the OS4's four rotors), which
   the design model's ``c_T ω²`` does not have; the controller adds it back to the
   thrust it allocates (:func:`climb_compensated_thrust`, MA2).
4. **A command filter on the transport's attitude command** (command-filtered
   backstepping, Farrell et al., IEEE TAC 2009). The paper's transport feeds the
   attitude law the angular velocity and acceleration of the flat reference, not of the
   commanded attitude, so the attitude law sees the feedback's share of ``q_zQ^d`` as an
   error to chase. The raw command ``q_zQ^d`` (eqs. 30-31) drives a second-order filter
   (state slots ``CF``, always running, so it is warm at the switch)

       z̈ = ω_f² (q_zQ^d - z) - 2 ζ_f ω_f ż,                              (MA3)

   and the attitude law tracks ``R_c = R_d(z/|z|, ψ_d)`` with its exact ``Ω_c``, ``Ω̇_c``
   from the jet of ``z`` (value, ``ż``, ``z̈``) through eqs. 34-36
   (:func:`filtered_attitude_into`).
5. **The pick-up.** The pull path ends ``take_up_gap`` short of the cable's length and
   its end then climbs at ``take_up_speed`` (controllers.mission.pull_reference_into),
   so that the cable tightens too slowly to throw the resting load; while it rests, the
   transport's thrust is blended in from ``m_Q g`` over ``lift_ramp``
   (:func:`lift_ramp_thrust`, MA4), and the transport path starts ``lift_offset`` above
   it.
6. **A torque disturbance observer** (MA5, off unless ``torque_observer`` > 0; 2 rad/s
   in the shipped ``os4-motor-aware``, 5 in ``os4-motor-aware-observer``):
   ``d̂ = ℓ (J Ω - z)``, ``ż = τ(ω̂) - Ω × JΩ + d̂`` (state slots ``XR``), subtracted from
   the attitude law's torque (:func:`torque_estimate`, :func:`torque_compensation_into`).
7. **A vertical force observer** (MA6, off unless ``force_observer`` > 0; on in the
   shipped ``os4-motor-aware``): the same momentum observer on the vertical momentum of
   quadrotor and load together, ``p = m_Q ż_Q + m_L ż_L``: ``f̂ = ℓ (p - z)``, ``ż = (U(ω̂)
   - c q_z·v_Q) R_33 - (m_Q + m_L) g + f̂`` (state slot ``XF``; ``c`` MA2's climb loss,
   which the allocation adds and the rotors lose); the cable is internal to the pair, so
   the estimate is the vertical force the model leaves out (the rotors' loss in a climb
   beyond MA2's, a vertical gust, a heavier load), taken off the thrust while the load
   hangs, from :data:`FOBS_GATE_S` into the transport (:func:`force_estimate`,
   :func:`force_compensated_thrust`). While it is blended in, the load's vertical
   integral hands over the force it carried (:func:`integral_handoff_rate`).
   **In the pull** (``force_observer_pull`` > 0, off unless set): the same observer on the
   quadrotor's vertical momentum while it flies with the cable slack (the load rests, so
   ``p = m_Q ż_Q``, ``W = m_Q g``), acting from :data:`FOBS_PULL_GATE_S` into the pull at
   its own bandwidth, blended in and handed over from the quadrotor's vertical integral
   as in the transport; at the switch its estimate joins what the transport's vertical
   integral is carried over with (:func:`carry_integral`), so the vertical force asked for
   does not jump. It takes up the rotors' loss in the pull's climb beyond MA2's
   feedforward ([S1]'s inflow loses about 3.4 N per m/s, MA2 feeds 0.89 forward).

The functions of MA6 take ``tau``, the time into the current phase (s): into the pull
while it flies (the pull starts at ``t = 0``), into the transport after the switch
(:func:`phase_time`).
"""

from __future__ import annotations

import numpy as np

from slungload._jit import njit_noalloc
from slungload.controllers.state_feedback import E_XI
from slungload.jets import ATTITUDE_JET_ROWS, attitude_from_thrust_jet_into
from slungload.models.design import rotor_wrench_t
from slungload.models.layout import (
    CF,
    CM,
    F_GROUND,
    F_PHASE,
    F_QGROUND,
    F_TAUT,
    G_CF_W,
    G_CF_Z,
    G_CLIMB_LOSS,
    G_CMD_OFFSET,
    G_CMD_STEP,
    G_FOBS,
    G_FOBS_MAX,
    G_FOBS_PULL,
    G_KI_L,
    G_KI_Q,
    G_LEAD,
    G_LEAD_YAW,
    G_LIFT_RAMP,
    G_MOTOR_AWARE,
    G_SF,
    G_SF_K,
    G_TAU_M,
    G_TOBS,
    G_TOBS_MAX,
    G_XI_MAX,
    OMG,
    P_G,
    P_JXX,
    P_ML,
    P_MQ,
    P_WMAX,
    P_WMIN,
    ROT,
    U_QZD,
    U_W,
    VL,
    VQ,
    XF,
    XI,
    XR,
)


@njit_noalloc(python=True)
def lead_commands_into(x, Pc, Gn, w):
    """Replace the rotor speeds ``w`` (4,) the laws ask for by the lead's commands
    (MA1), from the controller's motor model in ``x[CM : CM + 4]`` (rad/s). Returns True
    when a command was held at a speed limit."""
    K = Gn[G_LEAD]
    Ky = Gn[G_LEAD_YAW]
    step = Gn[G_CMD_STEP]
    off = Gn[G_CMD_OFFSET]
    lo = Pc[P_WMIN]
    hi = Pc[P_WMAX]
    # the yaw mode of the speed errors, ω_d - ω̂ along s = (1, -1, 1, -1)/2 (MA1)
    y = 0.25 * ((w[0] - x[CM]) - (w[1] - x[CM + 1]) + (w[2] - x[CM + 2]) - (w[3] - x[CM + 3]))
    sat = False
    for i in range(4):
        wh = x[CM + i]
        s = 1.0 if i % 2 == 0 else -1.0
        c = wh + K * (w[i] - wh - s * y) + Ky * s * y
        if step > 0.0:  # the command the motor module really gets (MA1, its grid)
            c = step * np.floor((c + off) / step + 0.5) - off
        if c < lo:
            c = lo
            sat = True
        elif c > hi:
            c = hi
            sat = True
        w[i] = c
    return sat


@njit_noalloc(python=True)
def climb_loss(x, Gn):
    """MA2: the thrust (N) the rotors lose to the axial airflow of a climb in state
    ``x``, ``G_CLIMB_LOSS`` (N s/m) times the velocity along the thrust axis ``q_z · v_Q``
    (the ground velocity, the controller knows no wind). The rotor's own thrust slope in
    hover (docs/rotor-inflow.md), not a tuned gain."""
    vz = x[ROT + 2] * x[VQ] + x[ROT + 5] * x[VQ + 1] + x[ROT + 8] * x[VQ + 2]
    return Gn[G_CLIMB_LOSS] * vz


@njit_noalloc
def climb_compensated_thrust(U, x, Gn):
    """The thrust (N) to allocate for the laws' ``U``: plus :func:`climb_loss` (MA2)."""
    return U + climb_loss(x, Gn)


@njit_noalloc(python=True)
def smoothstep5(s):
    """The quintic smoothstep ``s³ (10 - 15 s + 6 s²)`` on ``0 <= s <= 1``: 0 to 1 with
    its first two derivatives zero at both ends (MA4's thrust ramp, MA6's blend)."""
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


@njit_noalloc(python=True)
def lift_ramp_thrust(U, t_taut, mQ, g, Gn):
    """The transport's thrust (N) ``t_taut`` (s) after the cable went taut (MA4): the load
    law's ``U`` blended in from the quadrotor's own weight ``m_Q g`` by the quintic
    smoothstep ``σ(s) = s³(10 - 15 s + 6 s²)``, ``s = t_taut / G_LIFT_RAMP``, so that the
    tension builds on the surface at a bounded rate (the thrust's first two derivatives
    stay continuous at both ends); ``U`` itself once the ramp is over or with it off."""
    T = Gn[G_LIFT_RAMP]
    if T <= 0.0 or t_taut >= T:
        return U
    sigma = smoothstep5(t_taut / T if t_taut > 0.0 else 0.0)
    U0 = mQ * g
    return U0 + (U - U0) * sigma


#: rows of 3 of scratch that :func:`filtered_attitude_into` needs
FILTER_ROWS = 3 + ATTITUDE_JET_ROWS


@njit_noalloc
def filter_ready(x, Gn):
    """True when the command filter is on and holds a direction (a state given by hand
    may leave it at zero: then the paper's feedforward flies)."""
    if Gn[G_MOTOR_AWARE] == 0.0 or Gn[G_CF_W] <= 0.0:
        return False
    n2 = x[CF] * x[CF] + x[CF + 1] * x[CF + 1] + x[CF + 2] * x[CF + 2]
    return n2 > 0.25


@njit_noalloc(python=True)
def filtered_attitude_into(x, qzd, yaw, Gn, Rd, Omd, Omd_dot, work):
    """The attitude command ``R_c`` (3, 3) and its exact ``Ω_c``, ``Ω̇_c`` (3,) from the
    command filter's state (MA3) driven by the raw direction ``qzd`` (3,); ``work`` holds
    :data:`FILTER_ROWS` rows of 3."""
    w = Gn[G_CF_W]
    z = Gn[G_CF_Z]
    zj = work[0:3]  # Taylor coefficients of the filter's output
    for i in range(3):
        p = x[CF + i]
        v = x[CF + 3 + i]
        zj[0, i] = p
        zj[1, i] = v
        zj[2, i] = 0.5 * (w * w * (qzd[i] - p) - 2.0 * z * w * v)
    attitude_from_thrust_jet_into(zj, yaw, Rd, Omd, Omd_dot, work[3:])


@njit_noalloc(python=True)
def state_rates_into(x, u, Gn, Pc, dx):
    """The derivatives of the controller's own states but its integral: the motor model
    ``τ dω̂/dt = c - ω̂`` (MA1, ``dx[CM : CM + 4]``) driven by the held rotor commands
    ``u[U_W :]``, and the command filter (MA3, ``dx[CF : CF + 6]``) driven by the held
    raw direction ``u[U_QZD :]``; zero when the controller (or the filter) is off."""
    aware = Gn[G_MOTOR_AWARE] != 0.0
    for i in range(4):
        dx[CM + i] = (u[U_W + i] - x[CM + i]) / Gn[G_TAU_M] if aware else 0.0
    w = Gn[G_CF_W]
    on = aware and w > 0.0
    z = Gn[G_CF_Z]
    for i in range(3):
        if on:
            dx[CF + i] = x[CF + 3 + i]
            dx[CF + 3 + i] = w * w * (u[U_QZD + i] - x[CF + i]) - 2.0 * z * w * x[CF + 3 + i]
        else:
            dx[CF + i] = 0.0
            dx[CF + 3 + i] = 0.0
    # MA5: the torque observer, dz/dt = τ_m(ω̂) - Ω × JΩ + d̂ (torque_estimate)
    if aware and Gn[G_TOBS] > 0.0:
        tm = rotor_wrench_t(x[CM : CM + 4], Pc)[1]
        Om = (x[OMG], x[OMG + 1], x[OMG + 2])
        J = (Pc[P_JXX], Pc[P_JXX + 1], Pc[P_JXX + 2])
        d = torque_estimate(x, Om, J, Gn)
        g0 = Om[1] * J[2] * Om[2] - Om[2] * J[1] * Om[1]  # Ω × JΩ
        g1 = Om[2] * J[0] * Om[0] - Om[0] * J[2] * Om[2]
        g2 = Om[0] * J[1] * Om[1] - Om[1] * J[0] * Om[0]
        dx[XR] = tm[0] - g0 + d[0]
        dx[XR + 1] = tm[1] - g1 + d[1]
        dx[XR + 2] = tm[2] - g2 + d[2]
    else:
        for i in range(3):
            dx[XR + i] = 0.0


@njit_noalloc(python=True)
def torque_estimate(x, Om, J, Gn):
    """MA5: the observer's estimate (N m, body frame, a 3-tuple) of the torque ``d`` the
    body feels beyond the rotors' modelled torque, ``d̂ = ℓ (J Ω - z)`` with ``z =
    x[XR : XR + 3]`` and ``ℓ = G_TOBS`` (rad/s), from the body rate ``Om`` (rad/s) and
    inertia diagonal ``J`` (kg m²). With ``J Ω̇ = τ + d - Ω × JΩ``, the rotors' torque
    ``τ`` equal to eq. 1 at the model's speeds ``ω̂`` and ``ż`` of
    :func:`state_rates_into`, ``d/dt (d̂ - d) = -ℓ (d̂ - d)`` for a constant ``d``
    (docs/motor-aware.md, MA5): a first-order observer of the momentum (a momentum
    observer, not an integral of the tracking error). Zeros when off."""
    ell = Gn[G_TOBS]
    if Gn[G_MOTOR_AWARE] == 0.0 or ell <= 0.0:
        return (0.0, 0.0, 0.0)
    return (
        ell * (J[0] * Om[0] - x[XR]),
        ell * (J[1] * Om[1] - x[XR + 1]),
        ell * (J[2] * Om[2] - x[XR + 2]),
    )


@njit_noalloc(python=True)
def torque_compensation_into(x, Om, J, Gn, tau):
    """The attitude law's torque ``tau`` (N m, in place) less the observer's estimate
    :func:`torque_estimate`, each component bounded by ``G_TOBS_MAX``; unchanged when
    the observer is off."""
    if Gn[G_MOTOR_AWARE] == 0.0 or Gn[G_TOBS] <= 0.0:
        return
    d = torque_estimate(x, Om, J, Gn)
    lim = Gn[G_TOBS_MAX]
    for i in range(3):
        tau[i] -= min(max(d[i], -lim), lim)


#: the rate (1/s) at which the force observer's state follows the momentum while it
#: is idle (before the load hangs), so that its estimate starts near zero when it acts
FOBS_IDLE = 200.0
#: MA6 acts from this long into the transport (s), once the pick-up's hops are over: at
#: each of them the surface stops the load's momentum, which is no force to compensate
FOBS_GATE_S = 1.0
#: ... and its compensation is blended in over this time (s), a quintic smoothstep
FOBS_BLEND_S = 0.5
#: over this time (s) before the gate the observer's rate hands over from the idle one to
#: ``ℓ`` (a quintic smoothstep), so that its equation has no jump inside a control period:
#: a jump there costs RK4 its order (the kernel and DOP853 then parted by 4e-6 N s)
FOBS_SETTLE_S = 0.1
#: MA6 in the pull acts from this long into the pull (s): the quadrotor has left its
#: landing gear (at the start) and its climb has begun
FOBS_PULL_GATE_S = 1.0


@njit_noalloc(python=True)
def phase_time(t, t_switch, flags):
    """The time into the current phase (s): ``t`` in the pull (it starts at 0), ``t -
    t_switch`` in the transport: the ``tau`` of MA6's functions."""
    return t if flags[F_PHASE] == 0 else t - t_switch


@njit_noalloc(python=True)
def force_observer_pull_active(flags, Gn, tau):
    """MA6 in the pull acts while the quadrotor flies with the cable slack, ``tau`` (s)
    into the pull from :data:`FOBS_PULL_GATE_S` on."""
    return (
        Gn[G_MOTOR_AWARE] != 0.0
        and Gn[G_FOBS_PULL] > 0.0
        and flags[F_PHASE] == 0
        and flags[F_TAUT] == 0
        and flags[F_QGROUND] == 0
        and tau >= FOBS_PULL_GATE_S
    )


@njit_noalloc(python=True)
def force_observer_active(flags, Gn, tau):
    """MA6 acts while the load hangs on a taut cable, ``tau`` (s) into the transport
    from :data:`FOBS_GATE_S` on."""
    return (
        Gn[G_MOTOR_AWARE] != 0.0
        and Gn[G_FOBS] > 0.0
        and flags[F_PHASE] == 1
        and flags[F_TAUT] == 1
        and flags[F_GROUND] == 0
        and tau >= FOBS_GATE_S
    )


@njit_noalloc(python=True)
def vertical_momentum(x, Pc):
    """The vertical momentum of quadrotor and load together, ``m_Q ż_Q + m_L ż_L`` (N s):
    what MA6 observes (the cable's pull is internal to the pair)."""
    return Pc[P_MQ] * x[VQ + 2] + Pc[P_ML] * x[VL + 2]


@njit_noalloc(python=True)
def force_observer_gain(flags, Gn, tau):
    """The rate (1/s) at which MA6's state follows the momentum: its bandwidth ``ℓ``
    while it acts (in the pull: ``force_observer_pull``), :data:`FOBS_IDLE` before, and
    between the two over the last :data:`FOBS_SETTLE_S` before either gate (continuous in
    ``tau``, the time into the phase)."""
    if force_observer_active(flags, Gn, tau):
        return Gn[G_FOBS]
    if force_observer_pull_active(flags, Gn, tau):
        return Gn[G_FOBS_PULL]
    s = (tau - (FOBS_GATE_S - FOBS_SETTLE_S)) / FOBS_SETTLE_S
    if s > 0.0 and force_observer_active(flags, Gn, FOBS_GATE_S):
        return FOBS_IDLE + (Gn[G_FOBS] - FOBS_IDLE) * smoothstep5(s)
    s = (tau - (FOBS_PULL_GATE_S - FOBS_SETTLE_S)) / FOBS_SETTLE_S
    if s > 0.0 and force_observer_pull_active(flags, Gn, FOBS_PULL_GATE_S):
        return FOBS_IDLE + (Gn[G_FOBS_PULL] - FOBS_IDLE) * smoothstep5(s)
    return FOBS_IDLE


@njit_noalloc(python=True)
def force_estimate(x, flags, Gn, Pc, tau):
    """MA6: the estimate (N, world z) of the vertical force on quadrotor and load that
    the model leaves out, ``f̂ = ℓ (p - z)`` with ``p = m_Q ż_Q + m_L ż_L`` (N s), ``z =
    x[XF]`` and ``ℓ = G_FOBS`` (rad/s), while :func:`force_observer_active`; else 0.
    With ``ṗ = U R_33 - (m_Q + m_L) g + f`` (the tension is internal to the pair) and
    ``ż`` of :func:`force_observer_rate`, ``d/dt (f̂ - f) = -ℓ (f̂ - f)`` for a constant
    ``f``, as for MA5's torque (docs/motor-aware.md)."""
    if force_observer_active(flags, Gn, tau):
        return Gn[G_FOBS] * (vertical_momentum(x, Pc) - x[XF])
    if force_observer_pull_active(flags, Gn, tau):  # (the load rests: p = m_Q ż_Q)
        return Gn[G_FOBS_PULL] * (vertical_momentum(x, Pc) - x[XF])
    return 0.0


@njit_noalloc(python=True)
def force_observer_rate(x, flags, Gn, Pc, tau):
    """``dz/dt`` of MA6's state (N): ``U(ω̂) R_33 - W + k (p - z)``, the thrust of eq. 1
    at the model's rotor speeds, ``W`` the weight the rotors carry (both bodies with a
    taut cable, the quadrotor's alone with a slack one), ``k = ℓ`` while the observer
    acts (then ``k (p - z)`` is :func:`force_estimate`), :data:`FOBS_IDLE` before; 0 when
    it is off."""
    if Gn[G_MOTOR_AWARE] == 0.0 or (Gn[G_FOBS] <= 0.0 and Gn[G_FOBS_PULL] <= 0.0):
        return 0.0
    # the thrust the rotors are expected to give: eq. 1 at the model's speeds less MA2's
    # climb loss, which the allocation already adds (else the observer would add it twice)
    U = rotor_wrench_t(x[CM : CM + 4], Pc)[0] - climb_loss(x, Gn)
    W = (Pc[P_MQ] + Pc[P_ML]) * Pc[P_G] if flags[F_TAUT] else Pc[P_MQ] * Pc[P_G]
    return (
        U * x[ROT + 8]
        - W
        + force_observer_gain(flags, Gn, tau) * (vertical_momentum(x, Pc) - x[XF])
    )


@njit_noalloc(python=True)
def bounded_force(f, Gn):
    """``sat(f)``: a force estimate (N) bounded by ``G_FOBS_MAX``, what MA6 compensates."""
    lim = Gn[G_FOBS_MAX]
    return min(max(f, -lim), lim)


@njit_noalloc(python=True)
def bounded_force_estimate(x, flags, Gn, Pc, tau):
    """``sat(f̂)``: :func:`force_estimate` bounded (:func:`bounded_force`)."""
    return bounded_force(force_estimate(x, flags, Gn, Pc, tau), Gn)


@njit_noalloc(python=True)
def force_blend(tau, gate=FOBS_GATE_S):
    """MA6's share ``σ`` of its estimate and ``dσ/dτ`` (1/s), ``tau`` (s) into the phase
    from its gate on (the transport's by default, :data:`FOBS_PULL_GATE_S` in the pull):
    the quintic smoothstep over :data:`FOBS_BLEND_S`, then 1."""
    s = (tau - gate) / FOBS_BLEND_S
    if s >= 1.0:
        return 1.0, 0.0
    return smoothstep5(s), 30.0 * s * s * (1.0 - s) * (1.0 - s) / FOBS_BLEND_S


@njit_noalloc(python=True)
def force_compensated_thrust(U, x, flags, Gn, Pc, tau):
    """The thrust (N) with MA6's estimate taken off, ``tau`` (s) into the transport:
    ``U - σ sat(f̂) / R_33`` (:func:`bounded_force_estimate`, :func:`force_blend`);
    ``U`` when the observer is off or idle."""
    f = bounded_force_estimate(x, flags, Gn, Pc, tau)
    if f == 0.0:
        return U
    sigma, _ = force_blend(tau, FOBS_GATE_S if flags[F_PHASE] == 1 else FOBS_PULL_GATE_S)
    return U - sigma * f / max(x[ROT + 8], 0.5)


@njit_noalloc(python=True)
def allocated_thrust(U, x, flags, Gn, Pc, tau):
    """The thrust (N) the motor-aware controller allocates for the laws' ``U``, ``tau``
    (s) into the phase: MA2's climb loss added (:func:`climb_compensated_thrust`), then
    MA6's estimate taken off (:func:`force_compensated_thrust`). What
    ``controllers.mission.control_into`` allocates, and what ``slungload margins`` breaks
    the loop at."""
    return force_compensated_thrust(climb_compensated_thrust(U, x, Gn), x, flags, Gn, Pc, tau)


@njit_noalloc(python=True)
def vertical_integral_gain(Gn, Pc):
    """The vertical force (N) the transport asks for per m s of the load's vertical
    integral ``ξ_z``, with the opposite sign: ``(m_Q + m_L) k_iL`` for eq. 19, and the
    thrust row's gain on ``ξ_z`` for the state feedback MA7 (``U = U_ref - K e``;
    controllers/state_feedback.py, coordinate ``XI_z``). 0 without integral action."""
    if Gn[G_SF] != 0.0:
        return Gn[G_SF_K + E_XI + 2]
    return (Pc[P_MQ] + Pc[P_ML]) * Gn[G_KI_L]


@njit_noalloc(python=True)
def integral_handoff_rate(x, flags, Gn, Pc, tau):
    """The rate (m) added to the load's vertical integral ``ξ_z`` while MA6's
    compensation is blended in, ``tau`` (s) into the transport: ``-σ'(τ) sat(f̂) /
    ((m_Q + m_L) k_iL)`` (under MA7 its own vertical gain); in the pull, with MA6 in the
    pull, to the quadrotor's ``ξ_Qz``: ``-σ'(τ) sat(f̂) / (m_Q k_iQ)``. By the gate the
    integral already carries the steady vertical force that the observer then estimates
    too; this hands it over, so that the vertical force both ask for, ``-(m_Q + m_L) k_iL
    ξ_z - σ sat(f̂)``, changes only by the integral's own rate and the estimate's ``σ d
    sat(f̂)/dt`` (docs/motor-aware.md, MA6). 0 outside the blend, and without integral
    action."""
    if force_observer_pull_active(flags, Gn, tau):  # the pull: the quadrotor's integral
        kz = Pc[P_MQ] * Gn[G_KI_Q]
        gate = FOBS_PULL_GATE_S
    elif Gn[G_KI_L] > 0.0 and force_observer_active(flags, Gn, tau):
        kz = vertical_integral_gain(Gn, Pc)
        gate = FOBS_GATE_S
    else:
        return 0.0
    if kz <= 0.0:
        return 0.0
    _, dsigma = force_blend(tau, gate)
    if dsigma == 0.0:
        return 0.0
    f = bounded_force_estimate(x, flags, Gn, Pc, tau)
    return -dsigma * f / kz


@njit_noalloc(python=True)
def carry_integral(x, Gn, Pc, t_switch):
    """At the switch to the transport (``t_switch``, s into the pull): the quadrotor's
    integral ``ξ_Q`` (m s) becomes the load's ``ξ_L`` that asks for the same force,
    ``(m_Q + m_L) k_iL ξ_L = m_Q k_iQ ξ_Q`` (eqs. 19 and 33 with integral action), clipped
    to the transport's bound; zero if the transport has no integral action. With MA6 in
    the pull, its compensation ``σ sat(f̂)`` (the pull's estimate ``ℓ_p (p - z)``, the
    momentum unchanged by the jerk's internal impulse) joins the vertical force carried:
    ``k_z ξ_z = m_Q k_iQ ξ_Qz + σ sat(f̂)``. Nothing changes under the paper's controller."""
    if Gn[G_MOTOR_AWARE] == 0.0:
        return
    ki_L = Gn[G_KI_L]
    f = 0.0
    fz = 0.0
    kz = 0.0
    if ki_L > 0.0:
        f = Pc[P_MQ] * Gn[G_KI_Q] / ((Pc[P_MQ] + Pc[P_ML]) * ki_L)
        kz = vertical_integral_gain(Gn, Pc)  # (MA7's own vertical gain, else the same)
        fz = Pc[P_MQ] * Gn[G_KI_Q] / kz if kz > 0.0 else 0.0
    pulled = 0.0
    if kz > 0.0 and Gn[G_FOBS_PULL] > 0.0 and t_switch >= FOBS_PULL_GATE_S:
        # (the pull's estimate, read here without the pull's flags: the jerk made it taut)
        est = Gn[G_FOBS_PULL] * (vertical_momentum(x, Pc) - x[XF])
        sigma, _ = force_blend(t_switch, FOBS_PULL_GATE_S)
        pulled = sigma * bounded_force(est, Gn) / kz
    lim = Gn[G_XI_MAX]
    for i in range(3):
        v = (fz if i == 2 else f) * x[XI + i] + (pulled if i == 2 else 0.0)
        x[XI + i] = min(max(v, -lim), lim)
