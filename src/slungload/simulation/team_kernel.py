"""The team's compiled right-hand side and its fast integrator (issue 20, docs/team.md).

One evaluation of a team's flight between events, shared by both integrators of
:func:`slungload.simulation.team_reference.fly_team_reference`:

- :func:`team_deriv`: the vehicles (:func:`slungload.models.team_vehicles.vehicle_forces`),
  the wind read at the stage's time (``disturbances.wind.wind_at``), the load's drag and
  the resting load's friction, and the constrained solve of the taut cables and the
  surface (:func:`slungload.models.team_contact.drag_core`);
- :func:`team_guards`: one guard per cable (its tension while taut, ``L_i - d_i`` while
  slack) and one for the surface (the normal force while the load rests, its height
  above the surface in the air), each stopping the integration where it falls through
  zero;
- :func:`rk4_advance`: fixed RK4 steps of ``h`` to the period's end or to the first
  crossing of a guard, located inside the step by the Illinois method on the step
  length (as the single vehicle's kernel does, ``simulation.kernel.locate_ws``).

DOP853 (the reference) calls :func:`team_deriv` and :func:`team_guards` through scipy's
``solve_ivp``; the fast integrator calls :func:`rk4_advance`. Everything else, the
modes at a period's start, the impulse, the projection and the bookkeeping, is the
one loop both share.

The context ``c`` is a tuple built once per flight by :func:`team_context`: the vehicle
model, its parameters, the masses, cable lengths, gravity, the surface's height and the
wind (its series, sample period, air density, the load's drag area and friction).
"""

from __future__ import annotations

import numba
import numpy as np

from slungload._jit import njit_noalloc
from slungload.disturbances.wind import drag_force_t, wind_at_t
from slungload.models.team_contact import (
    cable_terms_into,
    constrained_workspace,
    drag_ws,
    split_state_into,
)
from slungload.models.team_vehicles import VEH_DESIGN, VEH_OS4, VEH_POINT, vehicle_forces

#: rk4_advance's outcomes: reached the stop time, stopped on a guard, not finite
ADV_END, ADV_EVENT, ADV_BAD = 0, 1, 2


def team_context(
    kind: int,
    P: np.ndarray,
    mQ: np.ndarray,
    mL: float,
    L: np.ndarray,
    g: float,
    z_surface: float,
    wind_on: bool,
    series: np.ndarray,
    wind_dt: float,
    rho: float,
    load_drag_area: float,
    friction: float,
    n_own: int = -1,
) -> tuple:
    """The compiled functions' context for one flight.

    Parameters
    ----------
    kind : int
        ``models.team_vehicles.VEH_POINT``, ``VEH_DESIGN`` or ``VEH_OS4``.
    P : numpy.ndarray
        The vehicles' parameters (their model's layout).
    mQ : numpy.ndarray
        Vehicle masses (kg), shape (n,).
    mL : float
        Load mass (kg).
    L : numpy.ndarray
        Cable lengths (m), shape (n,).
    g : float
        Gravity (m/s²).
    z_surface : float
        The surface's height (m).
    wind_on : bool
        A wind blows (then the airframes' and the load's drag and the friction act).
    series : numpy.ndarray
        The wind (m/s), shape (k, 3), sampled every ``wind_dt`` from t = 0.
    wind_dt : float
        Its sample period (s).
    rho : float
        Air density (kg/m³).
    load_drag_area : float
        The load's C_d A (m²); 0: none.
    friction : float
        The resting load's friction coefficient against the wind's drag.
    n_own : int, optional
        The vehicles' own states (-1: their model's, 0, 12 n or 24 n).

    Returns
    -------
    tuple
        The context, with a workspace of its own (one flight's: not shared across
        threads).
    """
    n = int(np.shape(mQ)[0])
    if n_own < 0:
        n_own = {VEH_POINT: 0, VEH_DESIGN: 12 * n, VEH_OS4: 24 * n}[int(kind)]
    return (
        int(kind), np.ascontiguousarray(P, float), np.ascontiguousarray(mQ, float), float(mL),
        np.ascontiguousarray(L, float), float(g), float(z_surface), bool(wind_on),
        np.ascontiguousarray(series, float).reshape(-1, 3), float(wind_dt), float(rho),
        float(load_drag_area), float(friction), constrained_workspace(n),
        advance_workspace(n, 6 * n + 6 + n_own),
    )  # fmt: skip


@njit_noalloc(forceinline=True)
def external_forces(t, y, u, c, F, DL, own):
    """The external forces at ``(t, y)`` under the input ``u``, cables and surface aside:
    the vehicles' (N, into ``F``, their own states' rates into ``own``) and the wind's drag
    on the load (N, into ``DL``), the wind read at ``t`` (the team reference's
    ``team_forces``)."""
    kind, P, mQ, g = c[0], c[1], c[2], c[5]
    wind_on, series, wdt, rho, cdaL = c[7], c[8], c[9], c[10], c[11]
    n = mQ.shape[0]
    vw = c[13][6]
    vw[0] = vw[1] = vw[2] = 0.0
    if wind_on:
        w0, w1, w2 = wind_at_t(t, series, wdt)
        vw[0], vw[1], vw[2] = w0, w1, w2
    vehicle_forces(kind, y, u, mQ, g, vw, wind_on, P, F, own, c[13])
    DL[0] = DL[1] = DL[2] = 0.0
    if wind_on and cdaL > 0.0:
        d0, d1, d2 = drag_force_t(y[6 * n + 3], y[6 * n + 4], y[6 * n + 5], vw, rho, cdaL)
        DL[0], DL[1], DL[2] = d0, d1, d2


@njit_noalloc(python=True, forceinline=True)
def team_deriv(t, y, u, taut, ground, c, dy, F, T):
    """The team's state derivative at ``(t, y)`` under the held input ``u`` with the
    modes ``taut`` (n,) and ``ground``: writes ``dy``, the vehicles' forces ``F`` (N,
    (n, 3)) and the tensions ``T`` (N, (n,)); returns the surface's normal force on the
    load (N). The state is ``(r_Q1..n, v_Q1..n, r_L, v_L, own)``."""
    mQ, mL, g, wind_on, mu = c[2], c[3], c[5], c[7], c[12]
    ws = c[13]
    n = mQ.shape[0]
    FL, DL, aQ, aL, NQ, qg = ws[7], ws[8], ws[9], ws[10], ws[11], ws[12]
    external_forces(t, y, u, c, F, DL, dy[6 * n + 6 :])
    rQ, vQ, rL, vL = ws[24], ws[25], ws[26], ws[27]
    split_state_into(y, rQ, vQ, rL, vL)
    FL[0], FL[1], FL[2] = 0.0, 0.0, -mL * g
    N = drag_ws(
        F, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qg, DL, mu if wind_on else 0.0, aQ, aL,
        T, NQ, ws,
    )  # fmt: skip
    for i in range(n):
        for k in range(3):
            dy[3 * i + k] = y[3 * n + 3 * i + k]
            dy[3 * n + 3 * i + k] = aQ[i, k]
    for k in range(3):
        dy[6 * n + k] = vL[k]
        dy[6 * n + 3 + k] = aL[k]
    return N


@njit_noalloc(python=True)
def team_guards(t, y, u, taut, ground, c, gv, dy, F, T):
    """Each guard at ``(t, y)`` into ``gv`` (n + 1): cable ``i``'s tension (N) while it
    is taut, else ``L_i - d_i`` (m); then the normal force on the load (N) while it
    rests, else its height above the surface (m). The flight stops where one falls
    through zero."""
    L, z_s = c[4], c[6]
    n = L.shape[0]
    N = team_deriv(t, y, u, taut, ground, c, dy, F, T)
    d = c[13][39]  # (each cable's length, from the derivative's constrained solve)
    for i in range(n):
        gv[i] = T[i] if taut[i] else L[i] - d[i]
    gv[n] = N if ground else y[6 * n + 2] - z_s


@njit_noalloc
def _rk4(t, y, h, u, taut, ground, c, k1, out, k, ys, F, T):
    """One RK4 step of length ``h`` from ``(t, y)`` into ``out`` (``k1``: the derivative
    at the start, given)."""
    m = y.shape[0]
    for j in range(m):
        ys[j] = y[j] + 0.5 * h * k1[j]
    team_deriv(t + 0.5 * h, ys, u, taut, ground, c, k[0], F, T)
    for j in range(m):
        ys[j] = y[j] + 0.5 * h * k[0, j]
    team_deriv(t + 0.5 * h, ys, u, taut, ground, c, k[1], F, T)
    for j in range(m):
        ys[j] = y[j] + h * k[1, j]
    team_deriv(t + h, ys, u, taut, ground, c, k[2], F, T)
    for j in range(m):
        out[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k[0, j] + 2.0 * k[1, j] + k[2, j])


@njit_noalloc
def _copy(dst, src):
    for j in range(src.shape[0]):
        dst[j] = src[j]


@njit_noalloc
def _all_finite(y):
    for v in y:
        if not np.isfinite(v):
            return False
    return True


@njit_noalloc
def _all_finite_2d(a):
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


@numba.njit(cache=True)
def advance_workspace(n, m):
    """Scratch for :func:`rk4_advance`: the stages (m each, three in one), the trial
    states and a derivative, the vehicles' forces (n, 3), the tensions (n) and the
    guards at three points (n + 1 each)."""
    return (
        np.empty(m), np.empty((3, m)), np.empty(m), np.empty(m), np.empty(m), np.empty(m),
        np.empty((n, 3)), np.zeros(n), np.empty(n + 1), np.empty(n + 1), np.empty(n + 1),
    )  # fmt: skip


@njit_noalloc(python=True)
def rk4_advance(t, t_stop, h, y, u, taut, ground, quiet, c, tol, out):
    """Integrate from ``(t, y)`` towards ``t_stop`` by RK4 steps of at most ``h`` (s),
    the state into ``out``, stopping at the first guard (:func:`team_guards`) that falls
    from ``>= 0`` to ``<= 0`` (``quiet`` (n + 1): guards left out), located to ``tol``
    seconds by the Illinois method on the step length, on the side past the crossing.

    Returns ``(t_end, outcome, guard)``: :data:`ADV_END` at ``t_stop`` (guard -1),
    :data:`ADV_EVENT` at guard ``guard``'s crossing, :data:`ADV_BAD` when the state or the
    vehicles' forces stop being finite (``out`` holds the last finite state, ``t_end``
    its time)."""
    aw = c[14]  # (advance_workspace)
    k1, k, ys, y1, yc, dy = aw[0], aw[1], aw[2], aw[3], aw[4], aw[5]
    F, T, g0, g1, gc = aw[6], aw[7], aw[8], aw[9], aw[10]
    n = F.shape[0]
    _copy(out, y)
    team_guards(t, out, u, taut, ground, c, g0, k1, F, T)
    if not (_all_finite(k1) and _all_finite_2d(F)):
        return t, ADV_BAD, -1
    while t < t_stop:
        hh = min(h, t_stop - t)
        if t + hh > t_stop or t_stop - (t + hh) < 1e-12 * max(1.0, abs(t_stop)):
            hh = t_stop - t
        _rk4(t, out, hh, u, taut, ground, c, k1, y1, k, ys, F, T)
        t1 = t_stop if hh == t_stop - t else t + hh
        team_guards(t1, y1, u, taut, ground, c, g1, dy, F, T)
        if not (_all_finite(y1) and _all_finite(dy) and _all_finite_2d(F)):
            return t, ADV_BAD, -1
        first = -1
        t_first = hh
        for i in range(n + 1):
            if quiet[i] or not (g0[i] >= 0.0 and g1[i] <= 0.0):
                continue
            # Illinois on the step length: a (g >= 0) .. b (g <= 0)
            a, b, ga, gb = 0.0, hh, g0[i], g1[i]
            side = 0
            for _ in range(200):
                if b - a <= tol:
                    break
                if gb != ga:
                    th = b - gb * (b - a) / (gb - ga)
                else:
                    th = 0.5 * (a + b)
                if not (a < th < b):
                    th = 0.5 * (a + b)
                _rk4(t, out, th, u, taut, ground, c, k1, yc, k, ys, F, T)
                team_guards(t + th, yc, u, taut, ground, c, gc, dy, F, T)
                if gc[i] <= 0.0:
                    b, gb = th, gc[i]
                    if side == -1:
                        ga *= 0.5
                    side = -1
                else:
                    a, ga = th, gc[i]
                    if side == 1:
                        gb *= 0.5
                    side = 1
            if b < t_first or first < 0:
                first, t_first = i, b
        if first >= 0:
            if t_first < hh:
                _rk4(t, out, t_first, u, taut, ground, c, k1, yc, k, ys, F, T)
                _copy(out, yc)
                return t + t_first, ADV_EVENT, first
            _copy(out, y1)
            return t1, ADV_EVENT, first
        _copy(out, y1)
        t = t1
        for i in range(n + 1):
            g0[i] = g1[i]
        _copy(k1, dy)  # (the guards' derivative at the step's end)
    return t, ADV_END, -1


@njit_noalloc
def _holds(FQ, FL, DL, mu, mQ, mL, rQ, vQ, rL, vL, S, on_ground, cand, q, w, surf, scale, ws):
    """Whether the modes ``S`` (taut cables) and ``on_ground`` hold under the forces:
    every active constraint's force >= 0, no candidate left out stretching, the load not
    pushed through the surface (:func:`contact_modes_core`)."""
    n = mQ.shape[0]
    aQ, aL, NQ, qg = ws[9], ws[10], ws[11], ws[12]
    T = ws[28]
    N = drag_ws(FQ, FL, mQ, mL, rQ, vQ, rL, vL, S, on_ground, qg, DL, mu, aQ, aL, T, NQ, ws)
    for i in range(n):
        if S[i] and T[i] < 0.0:
            return False
    if on_ground and N < 0.0:
        return False
    for i in range(n):
        if cand[i] and not S[i]:
            s = w[i]
            for k in range(3):
                s += q[i, k] * (aQ[i, k] - aL[k])
            if s > scale:
                return False  # it would stretch
    return on_ground or not surf or aL[2] >= -scale  # nor go through the surface


@njit_noalloc(python=True)
def contact_modes_core(FQ, DL, mu, mQ, mL, L, g, z_s, rQ, vQ, rL, vL, taut, ground, out, ws):
    """The modes at rest that the forces keep: the acceleration-level complementarity of
    the cables at their length and the surface (tensions and normal force >= 0, a
    passive constraint not violated, one of the two zero), among the candidates (the
    active constraints, and the cables at length and the load at the surface that do not
    separate), trying the current modes first, then every subset from the largest, each
    size in lexicographic order, on the surface before off it. ``FQ``: the vehicles'
    forces but the cables (N); ``DL``: the load's drag (N); writes the cables' modes into
    ``out`` and returns the surface's. ``ws``: ``models.team_contact.constrained_workspace``
    (its solves' scratch; the load's weight in slot 7)."""
    n = mQ.shape[0]
    FL = ws[7]
    FL[0], FL[1], FL[2] = 0.0, 0.0, -mL * g
    q, w, cand, idx, S, comb = ws[29], ws[30], ws[31], ws[32], ws[33], ws[34]
    mx = 0.0
    for i in range(n):
        for k in range(3):
            mx = max(mx, abs(rQ[i, k]), abs(vQ[i, k]))
    for k in range(3):
        mx = max(mx, abs(rL[k]), abs(vL[k]))
    scale = 1e-9 * (1.0 + mx)
    # a cable at its length closing slower than this (m/s) is at rest on its length for
    # the modes: otherwise a contact that the forces hold closed would re-trigger its
    # guard at every restart, microseconds apart (Zeno; the projection at the period's
    # end then zeroes that speed)
    v_rest = 1e-6
    nc = 0
    d, dr = ws[39], ws[40]
    cable_terms_into(rQ, vQ, rL, vL, q, w, d, dr)
    for i in range(n):
        cand[i] = False
        if taut[i] or (d[i] >= L[i] - 1e-9 and dr[i] >= -v_rest):
            cand[i] = True
            idx[nc] = i
            nc += 1
    surf = ground or (rL[2] <= z_s + 1e-12 and vL[2] <= v_rest)
    if _holds(FQ, FL, DL, mu, mQ, mL, rQ, vQ, rL, vL, taut, ground, cand, q, w, surf, scale, ws):
        _copy(out, taut)
        return ground
    for size in range(nc, -1, -1):
        for j in range(size):
            comb[j] = j
        while True:
            for i in range(n):
                S[i] = False
            for j in range(size):
                S[idx[comb[j]]] = True
            for pass_ in range(2 if surf else 1):
                on_ground = surf and pass_ == 0
                if _holds(
                    FQ,
                    FL,
                    DL,
                    mu,
                    mQ,
                    mL,
                    rQ,
                    vQ,
                    rL,
                    vL,
                    S,
                    on_ground,
                    cand,
                    q,
                    w,
                    surf,
                    scale,
                    ws,
                ):
                    _copy(out, S)
                    return on_ground
            # the next combination of `size` of the nc candidates, lexicographic
            j = size - 1
            while j >= 0 and comb[j] == nc - size + j:
                j -= 1
            if j < 0:
                break
            comb[j] += 1
            for r in range(j + 1, size):
                comb[r] = comb[r - 1] + 1
    _copy(out, taut)
    return ground  # (none holds: cannot happen with A positive definite)


@numba.njit(cache=True)
def load_cells(t, y, u, c, cells, FQ, own):
    """Each cable's load-cell reading (N) into ``cells``: its tension at ``y`` under the
    input ``u`` held over the period that ended, in the modes those forces keep
    (:func:`contact_modes_core`, from the cables at their length and the load at rest on
    the surface); 0 for a slack cable (``simulation.team_mission.LoadCells``). ``FQ``
    (n, 3) and ``own`` are scratch."""
    mQ, mL, L, g, z_s = c[2], c[3], c[4], c[5], c[6]
    mu = c[12] if c[7] else 0.0
    ws = c[13]
    n = mQ.shape[0]
    DL = ws[8]
    external_forces(t, y, u, c, FQ, DL, own)
    rQ, vQ, rL, vL = ws[24], ws[25], ws[26], ws[27]
    split_state_into(y, rQ, vQ, rL, vL)
    at = np.empty(n, np.bool_)
    for i in range(n):  # (a taut cable's, projected)
        at[i] = np.sqrt(np.sum((rQ[i] - rL) ** 2)) >= L[i] - 1e-9
    ground = rL[2] <= z_s + 1e-12 and vL[2] <= 1e-6
    taut = np.empty(n, np.bool_)
    gr = contact_modes_core(FQ, DL, mu, mQ, mL, L, g, z_s, rQ, vQ, rL, vL, at, ground, taut, ws)
    cells[:] = 0.0
    if not taut.any():
        return
    FL, T = ws[7], ws[28]
    FL[0], FL[1], FL[2] = 0.0, 0.0, -mL * g
    drag_ws(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, gr, ws[12], DL, mu, ws[9], ws[10], T, ws[11],
            ws)  # fmt: skip
    for i in range(n):
        cells[i] = max(T[i], 0.0) if taut[i] else 0.0
