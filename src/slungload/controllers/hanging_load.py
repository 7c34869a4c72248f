"""An example plug-in compiled controller, ``hanging-load``: a baseline without the S² law.

The obvious controller for a slung load, and the one the paper's cable-direction law
(eqs. 17-31) improves on: the quadrotor flies the load's path lifted by the cable length,
``r_Q^d = r_L^d + L e_3``, with the paper's position law (eqs. 32-33) and attitude law
(eqs. 34-42), and once the cable is taut it counts the load's weight in its thrust
(the mass ``m_Q + m_L`` in eq. 32's ``f``). Nothing feeds back the load's swing, so a
swing the path excites decays only through the coupling to the quadrotor's position
loop. The pull phase is the paper's pull law, as is.

Gains: ``[gains.pull]`` in both phases (``k_p``, ``k_d`` of eq. 33 and the attitude
gains of eqs. 37-42); ``[gains.transport]`` is not read. ``[controller] name =
"hanging-load"`` flies it. This module and its line in
:data:`slungload.controllers.compiled.CONTROLLERS` (with its branch in the dispatcher
there) are the whole controller (docs/architecture.md).

Gains of its own (``[controller] options``, :class:`~slungload.controllers.spec.OwnGain`)
and states of its own (its record's ``states``), as a plug-in controller declares them:

- ``load_share = s`` (no unit, default 1), the share of the load's mass the thrust counts
  once the cable is taut, ``m = m_Q + s m_L`` in eq. 32's ``f``. ``s = 0`` is the
  quadrotor's own controller treating the load as a disturbance, the baseline of a
  controller that does not know its load. Without integral action the quadrotor then
  hangs below its reference by the static deflection of the position law (eq. 33), where
  ``(m_Q + s m_L)(k_p δ + g) = (m_Q + m_L) g``:

      ``δ = (1 - s) m_L g / ((m_Q + s m_L) k_p)``  (m).

- ``k_i`` (1/s³, default 0 = off) and ``integral_limit`` (m s): integral action on the
  quadrotor's position error while the load hangs (transport, cable taut, load off the
  surface), ``ξ̇ = r_Q - r_Q^d`` in the states ``xi_x, xi_y, xi_z`` (m s), each held at
  ``±integral_limit``, fed into eq. 32's ``f`` as ``-k_i ξ`` (the paper's position law
  with the pull integral's form, controllers/position.py). At rest it removes the
  deflection: ``k_i ξ = -k_p δ`` and the quadrotor sits on its reference.

tests/test_hanging_load.py checks both on flights.
"""

from __future__ import annotations

import numpy as np

from slungload._jit import njit_noalloc
from slungload.controllers.attitude import attitude_control_into
from slungload.controllers.load import integral_rate_t
from slungload.controllers.mission import pull_reference_into
from slungload.controllers.position import thrust_direction_command_into
from slungload.controllers.spec import CompiledController, OwnGain
from slungload.models import layout as ly
from slungload.models.design import allocate_into
from slungload.trajectories import evaluate_into, evaluate_position_t

HANGING_LOAD = CompiledController(
    "hanging-load",
    "the quadrotor flies the load's path lifted by the cable length, counting the load's"
    " weight once taut (a baseline without the S² law)",
    paper_conditions=False,
    gains=(
        OwnGain(
            "load_share", "no unit",
            "the share of the load's mass the thrust counts once the cable is taut"
            " (1: all of it; 0: the load is a disturbance to the quadrotor's own law)",
            1.0, 0.0, 2.0,
        ),
        OwnGain(
            "k_i", "1/s^3",
            "integral gain on the quadrotor's position error while the load hangs (0 = off)",
            0.0, 0.0, 500.0,
        ),
        OwnGain(
            "integral_limit", "m s", "bound on each component of that integral", 0.5, 0.0, 10.0,
        ),
    ),
    states=("xi_x (m s)", "xi_y (m s)", "xi_z (m s)"),
    states_gain="k_i",
)  # fmt: skip
#: its slots in the gain vector and in the state vector
G_SHARE = HANGING_LOAD.slot("load_share")
G_KI = HANGING_LOAD.slot("k_i")
G_XI_LIM = HANGING_LOAD.slot("integral_limit")
X_XI = HANGING_LOAD.state_slot("xi_x (m s)")


@njit_noalloc(forceinline=True)
def _integrating(flags, Gn):
    """Whether its integral runs: gain on, transport, cable taut, load off the surface."""
    return (
        Gn[G_KI] > 0.0 and flags[ly.F_PHASE] == 1 and flags[ly.F_TAUT] != 0
        and flags[ly.F_GROUND] == 0
    )  # fmt: skip


@njit_noalloc
def control_into(t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag, work):
    """Rotor commands (rad/s) into ``u`` and the references into ``diag`` (the Lyapunov
    values of the attitude law; NaN for the S² law's, which it has not); ``work`` holds
    ``CONTROL_ROWS`` rows of 3. Returns whether a rotor saturated."""
    mQ = Pc[ly.P_MQ]
    L = Pc[ly.P_LEN]
    g = Pc[ly.P_G]
    J = (Pc[ly.P_JXX], Pc[ly.P_JXX + 1], Pc[ly.P_JXX + 2])
    rQ = (x[ly.RQ], x[ly.RQ + 1], x[ly.RQ + 2])
    vQ = (x[ly.VQ], x[ly.VQ + 1], x[ly.VQ + 2])
    Om = (x[ly.OMG], x[ly.OMG + 1], x[ly.OMG + 2])
    R = work[0:3]
    for i in range(3):
        for j in range(3):
            R[i, j] = x[ly.ROT + 3 * i + j]
    Rd = work[3:6]
    refQ = work[6:11]  # the quadrotor's reference and 4 derivatives (eq. 32 needs the snap)
    Omd = work[13]
    Omd_dot = work[14]
    tau = work[17]
    sub = work[18:]
    for i in range(diag.shape[0]):
        diag[i] = np.nan
    mass = mQ
    if flags[ly.F_PHASE] == 0:
        pull_reference_into(cpull, Tpull, M, t, refQ)
    else:
        evaluate_into(ctrans, Ttrans, t - t_switch, refQ.shape[0] - 1, refQ)
        for i in range(3):
            diag[ly.D_RLD + i] = refQ[0, i]
        refQ[0, 2] += L  # the cable's length above the load's reference
        if flags[ly.F_TAUT] != 0:
            mass = mQ + Gn[G_SHARE] * Pc[ly.P_ML]  # the load hangs from it
    zero = (0.0, 0.0, 0.0)
    ki = 0.0
    xi = zero
    xi_rate = zero
    if flags[ly.F_PHASE] == 1 and Gn[G_KI] > 0.0:
        ki = Gn[G_KI]
        xi = (x[X_XI], x[X_XI + 1], x[X_XI + 2])
        if _integrating(flags, Gn):
            xi_rate = _xi_rate(x, refQ[0, 0], refQ[0, 1], refQ[0, 2], Gn[G_XI_LIM])
    U = thrust_direction_command_into(
        rQ, vQ, R, Om, refQ, M[ly.M_YAW], mass, g, Gn[ly.G_KP_Q], Gn[ly.G_KD_Q], ki,
        xi, xi_rate, Rd, Omd, Omd_dot, sub,
    )  # fmt: skip
    for i in range(3):
        diag[ly.D_RQD + i] = refQ[0, i]
    u[ly.U_UD] = U
    for i in range(3):
        u[ly.U_QZD + i] = Rd[i, 2]
    psiR, VR, VRdot, ER = attitude_control_into(
        R, Om, Rd, Omd, Omd_dot, Gn[ly.G_KR_1], Gn[ly.G_KER_1], Gn[ly.G_CR_1], J, tau, sub
    )
    diag[ly.D_PSIR] = psiR
    diag[ly.D_VR] = VR
    diag[ly.D_VRDOT] = VRdot
    diag[ly.D_ER] = ER
    for i in range(3):
        u[ly.U_TAU + i] = tau[i]
    return allocate_into(U, tau, Pc, u[ly.U_W : ly.U_W + 4])


@njit_noalloc(forceinline=True)
def _xi_rate(x, d0, d1, d2, lim):
    """``ξ̇ = r_Q - r_Q^d`` (m) at the reference ``(d0, d1, d2)``, each component held
    at zero where ``ξ`` sits at ``±lim`` and would leave it."""
    return integral_rate_t(
        x[ly.RQ], x[ly.RQ + 1], x[ly.RQ + 2], (d0, d1, d2), x[X_XI], x[X_XI + 1], x[X_XI + 2], lim
    )


@njit_noalloc
def own_state_rates_into(t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, dx):
    """Its own states' rates into ``dx[XC : XC + 3]``: the integral ``ξ̇ = r_Q - r_Q^d``
    (m) while it runs (:func:`_integrating`; held at ``±integral_limit``), else zero;
    ``r_Q^d = r_L^d + L e_3`` (eq. 16's path lifted by the cable), the control law's."""
    for i in range(3):
        dx[X_XI + i] = 0.0
    if _integrating(flags, Gn):
        d0, d1, d2 = evaluate_position_t(ctrans, Ttrans, t - t_switch)
        r = _xi_rate(x, d0, d1, d2 + Pc[ly.P_LEN], Gn[G_XI_LIM])
        for i in range(3):
            dx[X_XI + i] = r[i]
