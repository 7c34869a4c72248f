"""Lee, Sreenath and Kumar's cooperative controller, compiled: one period of its state
machine and laws (issue 20, docs/team.md).

:class:`slungload.controllers.team.CooperativeController` keeps its state in the arrays
below and calls :func:`cooperative_step` each period; the compiled team flight
(:mod:`slungload.simulation.team_flight`) calls the same function, so the law has one
implementation. The class doc gives the equations; the state machine, period by period:

1. the first call plans the pull paths (7th order, eqs. 11-13) from where the vehicles
   are to their formation points short of each cable's length above the load;
2. with load cells (``cells_on``), each vehicle's clock runs over the period that ended
   if its point moved, and before the raise a cable's reading above zero holds its
   vehicle's point;
3. after the pull, once every cable is taut (by the readings, or within
   ``taut_tolerance`` of its believed length without cells), the raise begins: each
   vehicle pulls along its cable up to ``(1 + lift_margin) T_0i`` over ``lift_ramp``;
4. once the load is ``lift_height`` above where it rested, the transport begins: the
   11th-order path (eqs. 14-16) from the load to the target, the raise's pull held and
   handed over to the transport law over ``switch_blend``;
5. the load's and the vehicles' error integrals, a rectangle per period.

Times not reached yet are NaN in the state.
"""

from __future__ import annotations

import numba
import numpy as np

from slungload._jit import njit_noalloc
from slungload.controllers.team_law import law_terms, law_workspace, transport_law_into
from slungload.models.team_contact import split_state_into
from slungload.trajectories import evaluate_into, min_derivative_coefficients_into

# --- the scalar state sc ------------------------------------------------------------
#: when the raise began, the transport began (s), the raise's fraction of T_0 when the
#: load was first seen off the surface, the last clock update, the last load and
#: vehicle integral steps (s): NaN until then
S_T_RAISE, S_T_SWITCH, S_F_LIFT, S_T_CLOCK, S_T_LAST, S_T_LAST_Q = 0, 1, 2, 3, 4, 5
#: 1 once the first call planned the pull paths; 1 once the raise's pull is held
S_SEEN, S_HELD = 6, 7
#: the load mass the transport flies (kg) and its gains k_x, k_v, k_i
S_ML, S_KX, S_KV, S_KI = 8, 9, 10, 11
#: where the load was at the first call (m, 3), its error integral ξ (m s, 3), where
#: the transport path starts (m, 3)
S_SEEN_AT, S_XI, S_TRANS_START = 12, 15, 18
NSC = 21

# --- each vehicle's state sv (n, NSV) -------------------------------------------------
#: its own clock along the pull and take-up (s); whether its point moves (0/1); when its
#: load cell first read a tension (s, NaN before); the raise's pull held at the switch
#: (N); its hanging tension T_0 (N); its error integral ξ_Q (m s, 3); its formation
#: point short of the cable (m, 3); where its pull path starts (m, 3)
V_CLOCK, V_MOVING, V_T_TAUT, V_HELD, V_T0, V_XIQ, V_END, V_START = 0, 1, 2, 3, 4, 5, 8, 11
NSV = 14

# --- the parameters par ---------------------------------------------------------------
(
    P_T_PULL, P_T_TRANS, P_TAKE_UP, P_LIFT_H, P_LIFT_RAMP, P_LIFT_MARGIN, P_BLEND,
    P_TAUT_TOL, P_XI_LIMIT, P_G, P_KQ, P_KW, P_WEIGH, P_TRIM, P_GAP, P_LIFT_DETECT,
    P_TARGET,
) = range(17)  # fmt: skip
NPAR = P_TARGET + 3

# --- each vehicle's parameters pv (n, NPV) --------------------------------------------
#: mass (kg), the pull law's k_q, k_v (N/m, N s/m), its cable's believed length (m),
#: its formation direction q^f (3), its integral gain m_Q k (N/(m s))
Q_MQ, Q_KQ, Q_KV, Q_L, Q_QF, Q_KIQ = 0, 1, 2, 3, 4, 7
NPV = 8


@njit_noalloc(python=True)
def fade(s):
    """``1 - σ(s)``, ``σ(s) = s³ (10 - 15 s + 6 s²)`` on [0, 1] (1 before, 0 after): what
    is left of a quintic hand-over at ``s``."""
    s = min(1.0, max(0.0, s))
    return 1.0 - s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


@njit_noalloc(python=True)
def raise_fraction(t, sc, par):
    """The raise's pull along each cable at ``t`` (s) as a fraction of ``T_0i``: from 0
    at the raise's start to ``1 + lift_margin`` over ``lift_ramp`` (a quintic), then on
    by ``lift_margin`` per ``lift_ramp`` while the load still rests."""
    tr = sc[S_T_RAISE]
    if np.isnan(tr) or t < tr:
        return 0.0
    s = (t - tr) / par[P_LIFT_RAMP]
    if s > 1.0:
        return 1.0 + par[P_LIFT_MARGIN] * s
    return (1.0 + par[P_LIFT_MARGIN]) * (1.0 - fade(s))


@njit_noalloc(python=True)
def raise_pull(t, sc, sv, par, out):
    """Each vehicle's pull along its cable in the raise (N) into ``out`` (n,): the
    fraction :func:`raise_fraction` of ``T_0i``, held from the switch on."""
    n = sv.shape[0]
    if np.isnan(sc[S_T_SWITCH]) or sc[S_HELD] == 0.0:
        f = raise_fraction(t, sc, par)
        for i in range(n):
            out[i] = f * sv[i, V_T0]
    else:
        for i in range(n):
            out[i] = sv[i, V_HELD]


@njit_noalloc(python=True)
def set_load_mass(mL, sc, sv, par, pv):
    """Fly the transport for a load of ``mL`` (kg): its hanging tensions and the load
    loop's gains, which go with its mass."""
    n = sv.shape[0]
    r = mL / sc[S_ML]
    sc[S_ML] = mL
    for i in range(n):  # formation_tensions: m_L g / (n q_z^f)
        sv[i, V_T0] = mL * par[P_G] / (n * pv[0, Q_QF + 2])
    sc[S_KX] *= r
    sc[S_KV] *= r
    sc[S_KI] *= r


@njit_noalloc(python=True)
def start_transport(t, rL, sc, sv, trans_c, par, pv, cw):
    """Begin the transport at ``t`` (s): the 11th-order path from ``rL`` (m) to the
    target in the mission's time, the raise's pull held, and (``weigh_load``) the mass
    the raise weighed. ``cw``: :func:`step_workspace`."""
    n = sv.shape[0]
    held, pw = cw[10], cw[12]
    raise_pull(t, sc, sv, par, held)
    for i in range(n):
        sv[i, V_HELD] = held[i]
    sc[S_HELD] = 1.0
    sc[S_T_SWITCH] = t
    for k in range(3):
        sc[S_TRANS_START + k] = rL[k]
    _path_coefficients(sc[S_TRANS_START : S_TRANS_START + 3], par[P_TARGET : P_TARGET + 3], 6,
                       par[P_T_TRANS], trans_c, pw)  # fmt: skip
    if par[P_WEIGH] != 0.0 and not np.isnan(sc[S_F_LIFT]):
        set_load_mass(sc[S_F_LIFT] * sc[S_ML], sc, sv, par, pv)


@njit_noalloc(python=True)
def plan_pull(rL, rQ, sv, pull_c, par, pv, cw):
    """The pull paths (7th order) from ``rQ`` (m, (n, 3)) to the formation points
    ``pull_gap`` short of each cable's length above ``rL`` (m)."""
    n = sv.shape[0]
    for i in range(n):
        for k in range(3):
            sv[i, V_END + k] = rL[k] + (pv[i, Q_L] - par[P_GAP]) * pv[i, Q_QF + k]
            sv[i, V_START + k] = rQ[i, k]
        _path_coefficients(sv[i, V_START : V_START + 3], sv[i, V_END : V_END + 3], 4,
                           par[P_T_PULL], pull_c[i], cw[12])  # fmt: skip


@njit_noalloc
def _path_coefficients(p0, pf, order, duration, coeffs, pw):
    """A rest-to-rest minimum-``order``-derivative path's coefficients into ``coeffs``
    (``trajectories.min_derivative_coefficients_into`` on the scratch ``pw``)."""
    z, A, rhs, start, end = pw
    for i in range(z.shape[0]):
        for k in range(3):
            z[i, k] = 0.0
    for i in range(coeffs.shape[0]):
        for j in range(coeffs.shape[1]):
            coeffs[i, j] = 0.0
    n = order
    min_derivative_coefficients_into(
        p0, pf, n, duration, z, z, coeffs, A[:n, :n], rhs[:n], start[:n], end[:n]
    )


@njit_noalloc(python=True)
def vehicle_reference(t, cells_on, rL, vL, sc, sv, pull_c, par, pv, ref, cw):
    """Each vehicle's reference before the transport into ``ref`` (m, m/s, m/s²,
    (n, 3, 3)): with load cells on its own clock, held still where it does not move, the
    take-up moved with the load's horizontal slide since the first call; without, along
    the pull and the take-up on the flight's clock, held from the raise on."""
    n = sv.shape[0]
    t_pull = par[P_T_PULL]
    shift, rate, row = cw[13], cw[14], cw[15]
    for k in range(3):
        shift[k] = rate[k] = 0.0
    if cells_on:
        for k in range(2):  # (horizontal: the lift itself is the raise's)
            shift[k] = rL[k] - sc[S_SEEN_AT + k]
            rate[k] = vL[k]
    tr = sc[S_T_RAISE]
    held = (not cells_on) and t >= t_pull and not np.isnan(tr) and t >= tr
    for i in range(n):
        if cells_on:
            tau, moving = sv[i, V_CLOCK], sv[i, V_MOVING] != 0.0
        else:
            tau, moving = (tr if held else t), not held
        for a in range(3):
            for k in range(3):
                ref[i, a, k] = 0.0
        if tau < t_pull:
            evaluate_into(pull_c[i], t_pull, tau, 2, row)
            for a in range(3 if moving else 1):
                for k in range(3):
                    ref[i, a, k] = row[a, k]
        else:
            for k in range(3):
                v = par[P_TAKE_UP] * pv[i, Q_QF + k]
                ref[i, 0, k] = sv[i, V_END + k] + v * (tau - t_pull)
                if moving:
                    ref[i, 1, k] = v
                if cells_on:
                    ref[i, 0, k] += shift[k]
                    ref[i, 1, k] += rate[k]


@numba.njit(cache=True)
def step_workspace(n):
    """Scratch for :func:`cooperative_step`: the load's path and four derivatives
    (5, 3), the pull's forces (n, 3), the vehicles' references (n, 3, 3), the raise's
    pulls (n), the transport law's terms (:data:`~slungload.controllers.team_law.TRANSPORT_TERMS`)
    and its own scratch, copies of the masses, tensions, directions and ξ, the held
    pulls (n), the vehicles' velocities (n, 3), a path's solve, the take-up's shift and
    its rate, a path row (3, 3), the vehicles' positions (n, 3) and the load's (3, 3)."""
    law = law_terms(n)
    paths = (np.zeros((5, 3)), np.zeros((6, 6)), np.zeros((6, 3)), np.zeros((6, 3)),
             np.zeros((6, 3)))  # fmt: skip
    return (
        np.empty((5, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty(n), law,
        law_workspace(n), np.empty(n), np.empty(n), np.empty((n, 3)), np.empty(3),
        np.empty(n), np.empty((n, 3)), paths, np.zeros(3), np.zeros(3), np.empty((3, 3)),
        np.empty((n, 3)), np.empty(3), np.empty(3),
    )  # fmt: skip


@njit_noalloc(python=True)
def cooperative_step(t, y, cells_on, cells, sc, sv, pull_c, trans_c, par, pv, F, cw):
    """One period of the cooperative controller at ``(t, y)`` (module doc): updates its
    state and writes each vehicle's thrust vector (N) into ``F`` (n, 3). ``cells``: each
    cable's load-cell reading (N) when ``cells_on``; ``cw``: :func:`step_workspace`."""
    path, Fp, ref, pull, law, lw, mQ, T0, q_f, xi = (
        cw[0],
        cw[1],
        cw[2],
        cw[3],
        cw[4],
        cw[5],
        cw[6],
        cw[7],
        cw[8],
        cw[9],
    )
    vQ, rQ, rL, vL = cw[11], cw[16], cw[17], cw[18]
    n = sv.shape[0]
    g = par[P_G]
    split_state_into(y, rQ, vQ, rL, vL)
    if sc[S_SEEN] == 0.0:  # the pull goes from the vehicles to the load where they are
        for k in range(3):
            sc[S_SEEN_AT + k] = rL[k]
        sc[S_SEEN] = 1.0
        plan_pull(rL, rQ, sv, pull_c, par, pv, cw)
    if cells_on:  # each vehicle's clock: on over the period that ended if it moved
        if not np.isnan(sc[S_T_CLOCK]):
            for i in range(n):
                sv[i, V_CLOCK] += (t - sc[S_T_CLOCK]) * sv[i, V_MOVING]
        sc[S_T_CLOCK] = t
        if np.isnan(sc[S_T_RAISE]):
            for i in range(n):
                found = cells[i] > 0.0  # a taut cable: its vehicle's point held while it is
                if found and np.isnan(sv[i, V_T_TAUT]):
                    sv[i, V_T_TAUT] = t
                sv[i, V_MOVING] = 0.0 if found else 1.0
    if np.isnan(sc[S_T_SWITCH]) and t >= par[P_T_PULL]:
        if np.isnan(sc[S_T_RAISE]):
            taut = True
            for i in range(n):
                if cells_on:  # every cable's load cell reads a tension, now
                    taut = taut and cells[i] > 0.0
                else:  # every cable within taut_tolerance of its believed length
                    d = np.sqrt(
                        (rQ[i, 0] - rL[0]) ** 2 + (rQ[i, 1] - rL[1]) ** 2 + (rQ[i, 2] - rL[2]) ** 2
                    )
                    taut = taut and d >= pv[i, Q_L] - par[P_TAUT_TOL]
            if taut:
                sc[S_T_RAISE] = t
                for i in range(n):
                    sv[i, V_MOVING] = 0.0
        else:
            up = rL[2] - sc[S_SEEN_AT + 2]
            if np.isnan(sc[S_F_LIFT]) and up > par[P_LIFT_DETECT]:  # it left: its weight
                sc[S_F_LIFT] = raise_fraction(t, sc, par)
            if up >= par[P_LIFT_H]:
                start_transport(t, rL, sc, sv, trans_c, par, pv, cw)
    ts = sc[S_T_SWITCH]
    if not np.isnan(ts) and sc[S_KI] > 0.0:  # ξ̇ = e_L, held per period
        if not np.isnan(sc[S_T_LAST]):  # (the error now, against the path now)
            evaluate_into(trans_c, par[P_T_TRANS], t - ts, 0, path)
            for k in range(3):
                x = sc[S_XI + k] + (t - sc[S_T_LAST]) * (rL[k] - path[0, k])
                sc[S_XI + k] = min(par[P_XI_LIMIT], max(-par[P_XI_LIMIT], x))
        sc[S_T_LAST] = t
    if np.isnan(ts):
        blend = 1.0
    else:
        blend = fade((t - ts) / par[P_BLEND]) if par[P_BLEND] > 0.0 else 0.0
    any_kiq = False
    for i in range(n):
        any_kiq = any_kiq or pv[i, Q_KIQ] > 0.0
    for i in range(n):
        for k in range(3):
            Fp[i, k] = 0.0
    if blend > 0.0:  # the pull, the take-up, the raise
        vehicle_reference(t, cells_on, rL, vL, sc, sv, pull_c, par, pv, ref, cw)
        for i in range(n):
            m = pv[i, Q_MQ]
            for k in range(3):
                Fp[i, k] = (
                    m * (ref[i, 2, k] + (g if k == 2 else 0.0))
                    - pv[i, Q_KQ] * (rQ[i, k] - ref[i, 0, k])
                    - pv[i, Q_KV] * (vQ[i, k] - ref[i, 1, k])
                )
        if any_kiq:
            if np.isnan(ts):  # ξ̇_Qi = e_i against the pull reference now; frozen from the switch
                if not np.isnan(sc[S_T_LAST_Q]):
                    dt = t - sc[S_T_LAST_Q]
                    for i in range(n):
                        for k in range(3):
                            x = sv[i, V_XIQ + k] + dt * (rQ[i, k] - ref[i, 0, k])
                            sv[i, V_XIQ + k] = min(par[P_XI_LIMIT], max(-par[P_XI_LIMIT], x))
                sc[S_T_LAST_Q] = t
            for i in range(n):
                for k in range(3):
                    Fp[i, k] -= pv[i, Q_KIQ] * sv[i, V_XIQ + k]
        if not np.isnan(sc[S_T_RAISE]):  # each vehicle pulls its cable up to the tension
            raise_pull(t, sc, sv, par, pull)
            for i in range(n):
                d = np.sqrt(
                    (rQ[i, 0] - rL[0]) ** 2 + (rQ[i, 1] - rL[1]) ** 2 + (rQ[i, 2] - rL[2]) ** 2
                )
                for k in range(3):
                    Fp[i, k] += pull[i] * ((rQ[i, k] - rL[k]) / d)
        if np.isnan(ts):
            for i in range(n):
                for k in range(3):
                    F[i, k] = Fp[i, k]
            return
    evaluate_into(trans_c, par[P_T_TRANS], t - ts, 4, path)
    for i in range(n):
        mQ[i], T0[i] = pv[i, Q_MQ], sv[i, V_T0]
        for k in range(3):
            q_f[i, k] = pv[i, Q_QF + k]
    for k in range(3):
        xi[k] = sc[S_XI + k]
    transport_law_into(
        path, rQ, vQ, rL, vL, mQ, sc[S_ML], g, sc[S_KX], sc[S_KV], sc[S_KI], xi, T0, q_f,
        par[P_KQ], par[P_KW], law, lw,
    )  # fmt: skip
    u = law[0]
    if par[P_TRIM] != 0.0 and any_kiq:  # the weight error the pull learned
        for i in range(n):
            for k in range(3):
                u[i, k] -= pv[i, Q_KIQ] * sv[i, V_XIQ + k]
    # handed over smoothly: a step of the thrust vectors would step the attitude commands
    if blend == 0.0:
        for i in range(n):
            for k in range(3):
                F[i, k] = u[i, k]
    else:
        for i in range(n):
            for k in range(3):
                F[i, k] = blend * Fp[i, k] + (1.0 - blend) * u[i, k]
