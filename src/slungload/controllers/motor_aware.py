"""The motor-aware controller: the paper's laws (eqs. 17-42) with what the OS4 motors and
wind need (docs/motor-aware.md; ``[controller] name = "motor-aware"``).

1. **A lead on the rotor commands.** The allocation of eq. 1 gives the rotor speeds
   ``ω_d`` the laws ask for; the motors deliver them through a lag of about
   ``τ = 0.12 s`` ([S1]'s dominant pole), which the paper's design model does not have.
   The controller keeps a model ``ω̂`` of what the motors do with its commands,
   ``τ dω̂/dt = c - ω̂`` (state slots ``CM``), and commands

       c = sat(ω̂ + K (ω_d - ω̂)),                                       (MA1)

   so that, unsaturated, ``ω̂`` follows ``ω_d`` with the time constant ``τ/K``, and
   ``c = K (τ s + 1)/(τ s + K) ω_d``: a lead whose zero cancels the motor's pole and
   whose pole sits ``K`` times further out (``[gains.motor] lead``, ``time_constant``).
   ``sat`` is the rotor speed range, so the model never winds up beyond what the motors
   can be asked.
2. **Integral action in both phases.** The pull adds ``-k_i ξ`` to the quadrotor's
   commanded acceleration (eq. 33, ``[gains.pull] k_i``; controllers/position.py), the
   transport to the load's (eq. 19, as before). The load's integral is held while the
   load rests on the surface (the load error is then the surface's doing, not a
   disturbance's), and at the switch to the transport the quadrotor's integral is
   carried over as the same force (:func:`carry_integral`), so a wind estimated in the
   pull is not learned again.
"""

from __future__ import annotations

from slungload._jit import njit_noalloc
from slungload.models.layout import (
    CM,
    G_KI_L,
    G_KI_Q,
    G_LEAD,
    G_MOTOR_AWARE,
    G_XI_MAX,
    P_ML,
    P_MQ,
    P_WMAX,
    P_WMIN,
    XI,
)


@njit_noalloc(python=True)
def lead_commands_into(x, Pc, Gn, w):
    """Replace the rotor speeds ``w`` (4,) the laws ask for by the lead's commands
    (MA1), from the controller's motor model in ``x[CM : CM + 4]`` (rad/s). Returns True
    when a command was held at a speed limit."""
    K = Gn[G_LEAD]
    lo = Pc[P_WMIN]
    hi = Pc[P_WMAX]
    sat = False
    for i in range(4):
        wh = x[CM + i]
        c = wh + K * (w[i] - wh)
        if c < lo:
            c = lo
            sat = True
        elif c > hi:
            c = hi
            sat = True
        w[i] = c
    return sat


@njit_noalloc(python=True)
def carry_integral(x, Gn, Pc):
    """At the switch to the transport: the quadrotor's integral ``ξ_Q`` (m s) becomes the
    load's ``ξ_L`` that asks for the same force, ``(m_Q + m_L) k_iL ξ_L = m_Q k_iQ ξ_Q``
    (eqs. 19 and 33 with integral action), clipped to the transport's bound; zero if the
    transport has no integral action. Nothing changes under the paper's controller."""
    if Gn[G_MOTOR_AWARE] == 0.0:
        return
    ki_L = Gn[G_KI_L]
    f = 0.0
    if ki_L > 0.0:
        f = Pc[P_MQ] * Gn[G_KI_Q] / ((Pc[P_MQ] + Pc[P_ML]) * ki_L)
    lim = Gn[G_XI_MAX]
    for i in range(3):
        v = f * x[XI + i]
        x[XI + i] = min(max(v, -lim), lim)
