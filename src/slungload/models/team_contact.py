"""Cables and surface of a team: n quadrotors carrying one point-mass load (issue 20).

The first piece of the team topology: its constrained dynamics and its simultaneous
inelastic impulse, as plain numpy (the reference the compiled kernel will be checked
against). Derived in docs/team.md. Conventions as for one vehicle
(:mod:`slungload.models.contact`): ``q_i`` points from the load to quadrotor ``i``;
cable ``i`` pulls the load along ``+q_i`` and its quadrotor along ``-q_i`` with tension
``T_i >= 0``; the surface ``z = z_s`` pushes up with ``N >= 0`` on the load and
``N_Qi >= 0`` on a quadrotor resting on its gear. The surface is frictionless.

**Constraints.** Every active constraint ``k`` (a taut cable ``L_i - d_i >= 0``, the load
or a quadrotor on the surface, ``z - z_s >= 0``) has a gradient row ``J_k`` over the
velocities ``v = (v_Q1, ..., v_Qn, v_L)`` (3 (n + 1) values): for cable ``i``, ``-q_i``
on quadrotor ``i`` and ``+q_i`` on the load; for a body on the surface, ``e_3`` on it.
The constraint forces are ``J^T λ`` with ``λ = (T_i, N, N_Qi)``, and with the mass matrix
``M``, ``A = J M^-1 J^T`` (the Delassus matrix):

- **taut dynamics** (each active constraint held at the acceleration level,
  ``J a + J̇ v = 0``): ``A λ = c - J M^-1 F``, where ``c_k = w_i = (|ṙ_i|² - ḋ_i²)/d_i``
  for cable ``i`` (the centripetal term) and 0 for the surface;
- **impulse** (cables reaching their length, with the surface): ``v⁺ = v⁻ + M^-1 J^T Λ``
  with ``Λ >= 0``, ``J v⁺ >= 0`` and ``Λ·(J v⁺) = 0``: the linear complementarity
  problem of an inelastic impact. Its solution minimises the kinetic energy
  ``½ |M^½ v⁺|²`` over ``Λ >= 0`` (Gauss's principle), a non-negative least-squares
  problem, ``min |M^-½ J^T Λ + M^½ v⁻|``, solved as its complementarity conditions over
  the active sets (:func:`least_energy_impulse`). So it never adds energy
  (``Λ = 0`` is feasible), conserves the total momentum when only cables act (their rows
  sum to zero over the bodies), changes each body's velocity only along its
  constraints' directions, and leaves no cable stretching.

As for one vehicle, a body on the surface that the impulse would lift slower than
``resting_speed`` stays there (the surface then takes the impulse's vertical part: the
body's vertical velocity is held), so a gentle jerk does not start a train of hops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from slungload._jit import njit_noalloc
from slungload.models.layout import NX_OS4
from slungload.models.os4 import OS4_WORK


def _check(rQ: np.ndarray, vQ: np.ndarray, mQ: np.ndarray) -> int:
    rQ = np.asarray(rQ)
    n = rQ.shape[0]
    if rQ.shape != (n, 3) or np.shape(vQ) != (n, 3) or np.shape(mQ) != (n,) or n < 1:
        raise ValueError(
            "rQ, vQ: must have shape (n, 3) and mQ (n,), n >= 1 "
            f"(got {np.shape(rQ)}, {np.shape(vQ)}, {np.shape(mQ)})"
        )
    return n


def cable_directions(
    rQ: np.ndarray, vQ: np.ndarray, rL: np.ndarray, vL: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each cable's length, direction and rates.

    Parameters
    ----------
    rQ, vQ : numpy.ndarray
        Quadrotor positions (m) and velocities (m/s), shape (n, 3).
    rL, vL : numpy.ndarray
        Load position (m) and velocity (m/s), shape (3,).

    Returns
    -------
    d : numpy.ndarray
        Distances ``|r_Qi - r_L|`` (m), shape (n,).
    q : numpy.ndarray
        Unit vectors from the load to each quadrotor, shape (n, 3).
    ddot : numpy.ndarray
        Separation rates ``ḋ_i`` (m/s), shape (n,).
    w : numpy.ndarray
        Centripetal terms ``(|ṙ_i|² - ḋ_i²)/d_i`` (m/s²), shape (n,).
    """
    r = np.asarray(rQ, float) - np.asarray(rL, float)
    e = np.asarray(vQ, float) - np.asarray(vL, float)
    d = np.sqrt((r * r).sum(axis=1))
    q = r / d[:, None]
    ddot = (e * q).sum(axis=1)
    w = ((e * e).sum(axis=1) - ddot**2) / d
    return d, q, ddot, w


@dataclass(frozen=True)
class Constraints:
    """The active constraints of a team: their rows ``J`` and what each one is.

    Attributes
    ----------
    J : numpy.ndarray
        Gradient rows (m, 3 (n + 1)) over ``(v_Q1, ..., v_Qn, v_L)``.
    kind : list of tuple of (str, int)
        ``("cable", i)``, ``("load", -1)`` or ``("gear", i)`` per row.
    """

    J: np.ndarray
    kind: list[tuple[str, int]]


def constraint_rows(
    q: np.ndarray, taut: np.ndarray, ground: bool, qground: np.ndarray
) -> Constraints:
    """The rows of the active constraints: the taut cables, then the load on the
    surface, then the quadrotors on theirs.

    Parameters
    ----------
    q : numpy.ndarray
        Cable directions, shape (n, 3).
    taut : numpy.ndarray
        Which cables are taut (or reaching their length), shape (n,), bool.
    ground : bool
        The load rests on the surface.
    qground : numpy.ndarray
        Which quadrotors rest on the surface, shape (n,), bool.

    Returns
    -------
    Constraints
        Their rows and kinds.
    """
    n = q.shape[0]
    rows: list[np.ndarray] = []
    kind: list[tuple[str, int]] = []
    for i in range(n):
        if taut[i]:
            r = np.zeros(3 * (n + 1))
            r[3 * i : 3 * i + 3] = -q[i]
            r[3 * n :] = q[i]
            rows.append(r)
            kind.append(("cable", i))
    if ground:
        r = np.zeros(3 * (n + 1))
        r[3 * n + 2] = 1.0
        rows.append(r)
        kind.append(("load", -1))
    for i in range(n):
        if qground[i]:
            r = np.zeros(3 * (n + 1))
            r[3 * i + 2] = 1.0
            rows.append(r)
            kind.append(("gear", i))
    J = np.array(rows) if rows else np.zeros((0, 3 * (n + 1)))
    return Constraints(J, kind)


def team_accelerations(
    FQ: np.ndarray,
    FL: np.ndarray,
    mQ: np.ndarray,
    mL: float,
    rQ: np.ndarray,
    vQ: np.ndarray,
    rL: np.ndarray,
    vL: np.ndarray,
    taut: np.ndarray,
    ground: bool = False,
    qground: np.ndarray | None = None,
    DL: np.ndarray | None = None,
    mu: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
    """Accelerations of the team with its active constraints held (``A λ = c - J M⁻¹ F``).

    The wind's drag on the load ``DL`` acts as on one vehicle
    (:func:`slungload.models.contact.constrained_accelerations`): in the air all of it;
    on a resting load its vertical part, while Coulomb friction holds its horizontal part
    ``D_h`` up to ``mu N``. Beyond, the load is pushed by ``D_h - mu N u``
    (``u = D_h/|D_h|``), and as that changes the tensions, ``N`` is solved with it: ``N``
    is affine in the load's force, ``N = N_D - mu N s``, so ``N = N_D / (1 + mu s)``, with
    ``N_D`` the normal force under the whole drag and ``s`` the normal force that a unit
    horizontal force ``u`` alone gives (the constrained solve's linear part: no other
    force, no velocity). For one cable this is the single vehicle's ``N_D / (1 + k)``,
    ``k = mu q_z (u·q_h) / (m_L den)``. The cables slide the load freely (the friction
    holds the drag only, as for one vehicle: docs/model-choices.md).

    Parameters
    ----------
    FQ : numpy.ndarray
        External forces on the quadrotors (N), cables and surface aside, shape (n, 3).
    FL : numpy.ndarray
        External force on the load (N), shape (3,).
    mQ : numpy.ndarray
        Quadrotor masses (kg), shape (n,).
    mL : float
        Load mass (kg).
    rQ, vQ : numpy.ndarray
        Quadrotor positions (m) and velocities (m/s), shape (n, 3).
    rL, vL : numpy.ndarray
        Load position (m) and velocity (m/s), shape (3,).
    taut : numpy.ndarray
        Which cables are taut, shape (n,), bool.
    ground : bool, optional
        The load rests on the surface. Default: False.
    qground : numpy.ndarray or None, optional
        Which quadrotors rest on the surface, shape (n,). Default: None (none).
    DL : numpy.ndarray or None, optional
        The wind's drag on the load (N), shape (3,), not in ``FL``
        (``disturbances.wind.drag_force``). Default: None (none).
    mu : float, optional
        Coulomb friction coefficient of the resting load against ``DL``'s horizontal
        part (``surface.friction``). Default: 0.

    Returns
    -------
    aQ : numpy.ndarray
        Quadrotor accelerations (m/s²), shape (n, 3).
    aL : numpy.ndarray
        Load acceleration (m/s²), shape (3,).
    T : numpy.ndarray
        Tensions (N), shape (n,), 0 for a slack cable. They may come out negative: the
        hybrid integrator's guard then lets that cable go slack.
    N : float
        Normal force on the load (N), 0 in the air.
    NQ : numpy.ndarray
        Normal forces on the quadrotors (N), shape (n,).
    """
    n = _check(rQ, vQ, mQ)
    qground = np.zeros(n, np.bool_) if qground is None else np.asarray(qground, np.bool_)
    aQ = np.empty((n, 3))
    aL = np.empty(3)
    T = np.zeros(n)
    NQ = np.zeros(n)
    N = drag_core(
        np.asarray(FQ, float).reshape(n, 3), np.asarray(FL, float), np.asarray(mQ, float),
        float(mL), np.asarray(rQ, float), np.asarray(vQ, float), np.asarray(rL, float),
        np.asarray(vL, float), np.asarray(taut, np.bool_), bool(ground), qground,
        np.zeros(3) if DL is None else np.asarray(DL, float), float(mu), aQ, aL, T, NQ,
    )  # fmt: skip
    return aQ, aL, T, N, NQ


@numba.njit(cache=True)
def drag_core(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, DL, mu, aQ, aL, T, NQ):
    """:func:`drag_ws` with a workspace of its own."""
    return drag_ws(
        FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, DL, mu, aQ, aL, T, NQ,
        constrained_workspace(mQ.shape[0]),
    )  # fmt: skip


@njit_noalloc(python=True)
def drag_ws(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, DL, mu, aQ, aL, T, NQ, ws):
    """:func:`team_accelerations` with the load's drag ``DL`` (N) and friction ``mu``,
    compiled (the fast integrator's and the reference's one solve): in the air the whole
    drag; at rest its vertical part while friction holds the horizontal one up to
    ``mu N``, else ``N = N_D/(1 + mu s)`` (:func:`team_accelerations`' doc). Writes
    ``aQ``, ``aL``, ``T``, ``NQ``; returns ``N``. ``ws``: :func:`constrained_workspace`."""
    F2 = ws[13]
    if DL[0] == 0.0 and DL[1] == 0.0 and DL[2] == 0.0:
        return constrained_ws(
            FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, aQ, aL, T, NQ, ws
        )
    if not ground:  # in the air the whole drag acts
        for k in range(3):
            F2[k] = FL[k] + DL[k]
        return constrained_ws(
            FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, False, qground, aQ, aL, T, NQ, ws
        )
    F2[0], F2[1], F2[2] = FL[0], FL[1], FL[2] + DL[2]
    # friction holds the horizontal drag, unless it cannot (below)
    N_h = constrained_ws(FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, True, qground, aQ, aL, T, NQ, ws)
    dh = np.hypot(DL[0], DL[1])
    if not (dh > mu * N_h and dh > 0.0):
        return N_h
    sQ, sL, sT, sN, z, u, z3 = ws[14], ws[15], ws[16], ws[17], ws[18], ws[19], ws[20]
    u[0], u[1], u[2] = DL[0] / dh, DL[1] / dh, 0.0
    for k in range(3):
        F2[k] = FL[k] + DL[k]
    N_D = constrained_ws(FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, True, qground, sQ, sL, sT, sN, ws)
    # the normal force that u alone gives: the solve's part linear in the load's force
    s = constrained_ws(z, u, mQ, mL, rQ, z, rL, z3, taut, True, qground, sQ, sL, sT, sN, ws)
    N = N_D / (1.0 + mu * s)
    f = mu * max(N, 0.0)
    for k in range(3):
        F2[k] = FL[k] + DL[k] - f * u[k]
    return constrained_ws(FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, True, qground, aQ, aL, T, NQ, ws)


@njit_noalloc(python=True)
def spd_solve(A, b, m=-1):
    """Solve ``A x = b`` for a symmetric positive definite ``A`` by Cholesky, in place on
    its leading ``m`` rows and columns (all if ``m < 0``): ``A`` is overwritten by its
    factor, ``b`` by ``x``. The Delassus matrices here are at most 2 n + 1 rows: a loop
    beats a LAPACK call and its copies."""
    if m < 0:
        m = A.shape[0]
    for j in range(m):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        d = np.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(m):  # L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(m - 1, -1, -1):  # Lᵀ x = y
        s = b[i]
        for k in range(i + 1, m):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]


@numba.njit(cache=True)
def constrained_workspace(n):
    """Scratch for :func:`constrained_ws` and the team's derivative
    (``simulation.team_kernel.team_deriv``) of ``n`` vehicles: ``q`` (n, 3), ``w`` (n),
    the rows' kinds and indices (2 n + 1), the Delassus matrix and its right side, the
    wind, the load's weight and drag (3 each), ``a_Q`` (n, 3), ``a_L``, ``N_Q`` (n), no
    quadrotor on its gear (n), a force (3), the friction's scratch and OS4's."""
    M = 2 * n + 1
    return (
        np.empty((n, 3)), np.empty(n), np.empty(M, np.int64), np.empty(M, np.int64),
        np.empty((M, M)), np.empty(M), np.zeros(3), np.zeros(3), np.zeros(3),
        np.empty((n, 3)), np.empty(3), np.zeros(n), np.zeros(n, np.bool_), np.zeros(3),
        # 14-20: the friction's solves (a_Q, a_L, T, N_Q, zero forces, u, a zero), and
        # 21-23: OS4's single-vehicle state, its derivative and its rotors' scratch
        np.empty((n, 3)), np.empty(3), np.empty(n), np.empty(n), np.zeros((n, 3)),
        np.zeros(3), np.zeros(3), np.zeros(NX_OS4), np.zeros(NX_OS4), np.empty(OS4_WORK),
        # 24-27: the bodies' positions and velocities, (n, 3) and 3 each; 28: tensions
        np.empty((n, 3)), np.empty((n, 3)), np.empty(3), np.empty(3), np.zeros(n),
        # 29-34: the modes' search (directions, centripetal terms, candidates, their
        # indices, a subset, a combination); 35-38: the projection's (M⁻¹, rows, lengths,
        # gaps)
        np.empty((n, 3)), np.empty(n), np.zeros(n, np.bool_), np.zeros(n, np.int64),
        np.zeros(n, np.bool_), np.zeros(n, np.int64), np.empty(3 * (n + 1)),
        np.empty((n + 1, 3 * (n + 1))), np.empty(n), np.empty(n + 1),
        # 39-40: the cables' lengths and their rates
        np.empty(n), np.empty(n),
    )  # fmt: skip


@njit_noalloc
def cable_terms_into(rQ, vQ, rL, vL, q, w, d, ddot):
    """:func:`cable_directions` compiled into ``q`` (n, 3), ``w`` (the centripetal terms,
    m/s²), ``d`` (m) and ``ddot`` (m/s)."""
    for i in range(rQ.shape[0]):
        d2 = 0.0
        for k in range(3):
            q[i, k] = rQ[i, k] - rL[k]
            d2 += q[i, k] * q[i, k]
        d[i] = np.sqrt(d2)
        ee = 0.0
        dd = 0.0
        for k in range(3):
            q[i, k] /= d[i]
            e = vQ[i, k] - vL[k]
            ee += e * e
            dd += e * q[i, k]
        ddot[i] = dd
        w[i] = (ee - dd * dd) / d[i]


@njit_noalloc
def split_state_into(y, rQ, vQ, rL, vL):
    """A team's state ``(r_Q1..n, v_Q1..n, r_L, v_L, ...)`` into ``rQ``, ``vQ`` (n, 3),
    ``rL`` and ``vL`` (3)."""
    n = rQ.shape[0]
    for k in range(3):
        for i in range(n):
            rQ[i, k] = y[3 * i + k]
            vQ[i, k] = y[3 * n + 3 * i + k]
        rL[k] = y[6 * n + k]
        vL[k] = y[6 * n + 3 + k]


@njit_noalloc(forceinline=True)
def constrained_ws(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, aQ, aL, T, NQ, ws):
    """:func:`team_accelerations` compiled: the Delassus matrix written out entry by
    entry (the rows of :func:`constraint_rows`, in their order), ``A = J M⁻¹ Jᵀ``:
    cable-cable ``q_i·q_j/m_L + δ_ij/m_Qi``, cable-load ``q_iz/m_L``, cable-gear
    ``-δ_ij q_iz/m_Qi``, load-load ``1/m_L``, gear-gear ``δ_ij/m_Qi``; the right side
    ``c - J M⁻¹ F``, solved in place. Writes ``aQ``, ``aL``, ``T``, ``NQ``; returns
    ``N``. ``ws``: :func:`constrained_workspace` (nothing allocated)."""
    n = mQ.shape[0]
    q, w = ws[0], ws[1]
    cable_terms_into(rQ, vQ, rL, vL, q, w, ws[39], ws[40])
    # the active rows: kind 0 cable i, 1 the load on the surface, 2 quadrotor i's gear
    kind, idx = ws[2], ws[3]
    m = 0
    for i in range(n):
        if taut[i]:
            kind[m] = 0
            idx[m] = i
            m += 1
    if ground:
        kind[m] = 1
        idx[m] = -1
        m += 1
    for i in range(n):
        if qground[i]:
            kind[m] = 2
            idx[m] = i
            m += 1
    A, lam = ws[4], ws[5]
    if m > 0:
        b = lam
        for r in range(m):
            kr, ir = kind[r], idx[r]
            if kr == 0:
                qf = 0.0
                ql = 0.0
                for k in range(3):
                    qf += q[ir, k] * FQ[ir, k]
                    ql += q[ir, k] * FL[k]
                b[r] = w[ir] + qf / mQ[ir] - ql / mL
            elif kr == 1:
                b[r] = -FL[2] / mL
            else:
                b[r] = -FQ[ir, 2] / mQ[ir]
            for c in range(m):
                kc, ic = kind[c], idx[c]
                v = 0.0
                if kr == 0 and kc == 0:
                    v = (q[ir, 0] * q[ic, 0] + q[ir, 1] * q[ic, 1] + q[ir, 2] * q[ic, 2]) / mL
                    if ir == ic:
                        v += 1.0 / mQ[ir]
                elif kr == 0 and kc == 1:
                    v = q[ir, 2] / mL
                elif kr == 1 and kc == 0:
                    v = q[ic, 2] / mL
                elif kr == 0 and kc == 2:
                    v = -q[ir, 2] / mQ[ir] if ir == ic else 0.0
                elif kr == 2 and kc == 0:
                    v = -q[ic, 2] / mQ[ic] if ir == ic else 0.0
                elif kr == 1 and kc == 1:
                    v = 1.0 / mL
                elif kr == 2 and kc == 2:
                    v = 1.0 / mQ[ir] if ir == ic else 0.0
                A[r, c] = v
        spd_solve(A, b, m)
    N = 0.0
    for k in range(3):
        aL[k] = FL[k]
    for i in range(n):
        T[i] = 0.0
        NQ[i] = 0.0
        for k in range(3):
            aQ[i, k] = FQ[i, k]
    for r in range(m):
        kr, ir = kind[r], idx[r]
        if kr == 0:
            T[ir] = lam[r]
            for k in range(3):
                aQ[ir, k] -= lam[r] * q[ir, k]
                aL[k] += lam[r] * q[ir, k]
        elif kr == 1:
            N = lam[r]
            aL[2] += lam[r]
        else:
            NQ[ir] = lam[r]
            aQ[ir, 2] += lam[r]
    for i in range(n):
        for k in range(3):
            aQ[i, k] /= mQ[i]
    for k in range(3):
        aL[k] /= mL
    return N


@njit_noalloc
def _zero_row(J, m):
    for c in range(J.shape[1]):
        J[m, c] = 0.0


@njit_noalloc
def _inverse_masses_into(mQ, mL, Minv):
    """``M⁻¹``'s diagonal over ``(v_Q1, ..., v_Qn, v_L)`` (1/kg) into ``Minv``."""
    n = mQ.shape[0]
    for i in range(n):
        for k in range(3):
            Minv[3 * i + k] = 1.0 / mQ[i]
    for k in range(3):
        Minv[3 * n + k] = 1.0 / mL


@njit_noalloc
def _rows(q, at, ground, qground, J, kind, idx):
    """:func:`constraint_rows` compiled into ``J`` (rows), ``kind`` (0 cable, 1 the load
    on the surface, 2 a quadrotor's gear) and ``idx`` (the cable or quadrotor, -1 the
    load); returns the number of rows."""
    n = q.shape[0]
    m = 0
    for i in range(n):
        if at[i]:
            _zero_row(J, m)
            for k in range(3):
                J[m, 3 * i + k] = -q[i, k]
                J[m, 3 * n + k] = q[i, k]
            kind[m], idx[m] = 0, i
            m += 1
    if ground:
        _zero_row(J, m)
        J[m, 3 * n + 2] = 1.0
        kind[m], idx[m] = 1, -1
        m += 1
    for i in range(n):
        if qground[i]:
            _zero_row(J, m)
            J[m, 3 * i + 2] = 1.0
            kind[m], idx[m] = 2, i
            m += 1
    return m


@numba.njit(cache=True)
def least_energy_impulse(v, Minv, J, lam, vp):
    """``Λ >= 0`` minimising the kinetic energy ``½ Σ m_j (v⁺_j)²`` over the coordinates
    that can move (``M⁻¹_j > 0``; a held one keeps its velocity), ``v⁺ = v + M⁻¹ Jᵀ Λ``
    (Gauss's principle; the module doc), into ``lam`` and ``vp``.

    Its optimality conditions are the linear complementarity problem ``A Λ + c >= 0``,
    ``Λ >= 0``, ``Λ·(A Λ + c) = 0``, with ``A = J M⁻¹ Jᵀ`` (positive definite: the rows
    are independent) and ``c_k = Σ_j J_kj v_j`` over the coordinates that move: one
    solution, found among the ``2^m`` active sets (``m <= 2 n + 1`` rows) as the one that
    meets the conditions best (the least violation, zero but for round-off)."""
    m = J.shape[0]
    N = v.shape[0]
    A = np.zeros((m, m))
    _delassus(J, Minv, m, A)
    c = np.zeros(m)
    for r in range(m):
        for j in range(N):
            if Minv[j] > 0.0:
                c[r] += J[r, j] * v[j]
    best = np.inf
    lam[:] = 0.0
    trial = np.zeros(m)
    S = np.empty(m, np.int64)
    for mask in range(1 << m):
        k = 0
        for r in range(m):
            if mask >> r & 1:
                S[k] = r
                k += 1
        trial[:] = 0.0
        if k > 0:
            As = np.empty((k, k))
            bs = np.empty(k)
            for a in range(k):
                bs[a] = -c[S[a]]
                for b in range(k):
                    As[a, b] = A[S[a], S[b]]
            spd_solve(As, bs)
            for a in range(k):
                trial[S[a]] = bs[a]
        worst = 0.0
        for r in range(m):
            if mask >> r & 1:
                worst = max(worst, -trial[r])  # an impulse may only push
            else:
                g = c[r]
                for s in range(m):
                    g += A[r, s] * trial[s]
                worst = max(worst, -g)  # nor leave a constraint closing
        if worst < best:
            best = worst
            lam[:] = trial
    for r in range(m):
        lam[r] = max(lam[r], 0.0)
    for j in range(N):
        vp[j] = v[j]
    _apply(J, Minv, lam, m, vp, 1.0)


@numba.njit(cache=True)
def impulse_core(vQ, vL, q, at_length, mQ, mL, ground, qground, resting_speed, out, Jc, held, lam0):
    """:func:`team_impulse` compiled: the velocities after (``out``, ``(v_Q1..n, v_L)``),
    each cable's impulse (``Jc``, N s), which bodies the surface held (``held``: the
    load, then each quadrotor's gear) and every row's impulse before any hold
    (``lam0``, the rows of :func:`constraint_rows`); returns the number of rows."""
    n = mQ.shape[0]
    N = 3 * (n + 1)
    v = np.empty(N)
    Minv = np.empty(N)
    for i in range(n):
        for k in range(3):
            v[3 * i + k] = vQ[i, k]
    for k in range(3):
        v[3 * n + k] = vL[k]
    _inverse_masses_into(mQ, mL, Minv)
    J = np.zeros((2 * n + 1, N))
    kind = np.empty(2 * n + 1, np.int64)
    idx = np.empty(2 * n + 1, np.int64)
    m = _rows(q, at_length, ground, qground, J, kind, idx)
    lam = np.zeros(m)
    least_energy_impulse(v, Minv, J[:m], lam, out)
    lam0[:m] = lam
    # bodies lifted too gently stay: hold their vertical velocity, drop their surface row
    held[:] = False
    any_held = False
    if ground and 0.0 < out[3 * n + 2] < resting_speed:
        held[0] = True
        Minv[3 * n + 2] = 0.0
        any_held = True
    for i in range(n):
        if qground[i] and 0.0 < out[3 * i + 2] < resting_speed:
            held[1 + i] = True
            Minv[3 * i + 2] = 0.0
            any_held = True
    if any_held:  # the same rows but the held bodies' surface rows
        m = _rows(q, at_length, ground and not held[0], qground & ~held[1:], J, kind, idx)
        lam = np.zeros(m)
        least_energy_impulse(v, Minv, J[:m], lam, out)
    Jc[:] = 0.0
    for r in range(m):
        if kind[r] == 0:
            Jc[idx[r]] = lam[r]
    return m


def team_impulse(
    vQ: np.ndarray,
    vL: np.ndarray,
    q: np.ndarray,
    at_length: np.ndarray,
    mQ: np.ndarray,
    mL: float,
    ground: bool = False,
    qground: np.ndarray | None = None,
    resting_speed: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, object]]:
    """The simultaneous inelastic impulse of the cables at their length and the surface.

    Parameters
    ----------
    vQ : numpy.ndarray
        Quadrotor velocities before (m/s), shape (n, 3).
    vL : numpy.ndarray
        Load velocity before (m/s), shape (3,).
    q : numpy.ndarray
        Cable directions (load to quadrotor), shape (n, 3).
    at_length : numpy.ndarray
        Which cables are at their length (taut, or reaching it now), shape (n,), bool.
    mQ : numpy.ndarray
        Quadrotor masses (kg), shape (n,).
    mL : float
        Load mass (kg).
    ground : bool, optional
        The load rests on the surface. Default: False.
    qground : numpy.ndarray or None, optional
        Which quadrotors rest on the surface, shape (n,). Default: None (none).
    resting_speed : float, optional
        A resting body the impulse would lift slower than this (m/s) stays on the
        surface (``integration.resting_speed``). Default: 0.

    Returns
    -------
    vQ_after : numpy.ndarray
        Quadrotor velocities after (m/s), shape (n, 3).
    vL_after : numpy.ndarray
        Load velocity after (m/s), shape (3,).
    J : numpy.ndarray
        Each cable's impulse (N s), shape (n,), >= 0.
    info : dict
        ``"held"``: the bodies the surface held (``"load"``, ``"gear i"``);
        ``"surface_impulse"``: the impulse the surface gave (N s, the load's, then each
        quadrotor's), before any hold.
    """
    n = _check(vQ, vQ, mQ)
    qground = np.zeros(n, np.bool_) if qground is None else np.asarray(qground, np.bool_)
    at_length = np.asarray(at_length, np.bool_)
    q = np.ascontiguousarray(q, float)
    vp = np.empty(3 * (n + 1))
    Jc = np.zeros(n)
    hold = np.zeros(n + 1, np.bool_)
    lam0 = np.zeros(2 * n + 1)
    impulse_core(
        np.ascontiguousarray(vQ, float), np.asarray(vL, float), q, at_length,
        np.asarray(mQ, float), float(mL), bool(ground), qground, float(resting_speed), vp, Jc,
        hold, lam0,
    )  # fmt: skip
    con = constraint_rows(q, at_length, ground, qground)
    surface = {
        f"{k} {i}" if k == "gear" else k: float(x)
        for (k, i), x in zip(con.kind, lam0[: len(con.kind)], strict=True)
        if k != "cable"
    }
    held = (["load"] if hold[0] else []) + [f"gear {i}" for i in range(n) if hold[1 + i]]
    return vp[: 3 * n].reshape(n, 3), vp[3 * n :], Jc, {"held": held, "surface_impulse": surface}


def project_constraints(
    rQ: np.ndarray,
    vQ: np.ndarray,
    rL: np.ndarray,
    vL: np.ndarray,
    mQ: np.ndarray,
    mL: float,
    L: np.ndarray,
    taut: np.ndarray,
    ground: bool = False,
    z_surface: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Put a team's state back on its constraints (the team's :func:`contact.project_taut`).

    The integrator keeps the taut cables' lengths and the resting load's height only to
    its error; the smallest mass-weighted move (``Δr = M⁻¹ Jᵀ A⁻¹ g``, one Gauss-Newton
    step of the length constraints, and ``Δv = -M⁻¹ Jᵀ A⁻¹ J v``) puts them back. The
    rows of the cables sum to zero over the bodies, so the centre of mass and the
    momentum do not move (with the surface: their horizontal parts); the velocity's
    projection only removes energy.

    Parameters
    ----------
    rQ, vQ : numpy.ndarray
        Vehicle positions (m) and velocities (m/s), shape (n, 3).
    rL, vL : numpy.ndarray
        Load position (m) and velocity (m/s), shape (3,).
    mQ : numpy.ndarray
        Vehicle masses (kg), shape (n,).
    mL : float
        Load mass (kg).
    L : numpy.ndarray
        Cable lengths (m), shape (n,).
    taut : numpy.ndarray
        Which cables are taut, shape (n,), bool.
    ground : bool, optional
        The load rests on the surface. Default: False.
    z_surface : float, optional
        The surface's height (m). Default: 0.

    Returns
    -------
    rQ, vQ, rL, vL : numpy.ndarray
        The projected state (new arrays).
    """
    n = _check(rQ, vQ, mQ)
    r = np.concatenate([np.asarray(rQ, float).ravel(), np.asarray(rL, float)])
    v = np.concatenate([np.asarray(vQ, float).ravel(), np.asarray(vL, float)])
    project_core(
        r, v, np.asarray(mQ, float), float(mL), np.asarray(L, float),
        np.asarray(taut, np.bool_), bool(ground), float(z_surface), constrained_workspace(n),
    )  # fmt: skip
    return r[: 3 * n].reshape(n, 3), v[: 3 * n].reshape(n, 3), r[3 * n :], v[3 * n :]


@njit_noalloc
def _rows_into(r, taut, ground, J, d, ws):
    """The active rows (:func:`_rows`: the taut cables, then the resting load; no gear)
    at the positions ``r = (r_Q1..n, r_L)`` into ``J``, each cable's length into ``d``;
    returns the number of rows."""
    q, kind, idx, no_gear = ws[29], ws[2], ws[3], ws[12]
    n = q.shape[0]
    for i in range(n):
        dd = 0.0
        for k in range(3):
            q[i, k] = r[3 * i + k] - r[3 * n + k]
            dd += q[i, k] * q[i, k]
        d[i] = np.sqrt(dd)
        for k in range(3):
            q[i, k] /= d[i]
    return _rows(q, taut, ground, no_gear, J, kind, idx)


@njit_noalloc
def _delassus(J, Minv, m, A):
    """``A = J M⁻¹ Jᵀ`` of the first ``m`` rows of ``J`` into ``A``'s leading block."""
    for a in range(m):
        for b in range(m):
            acc = 0.0
            for j in range(J.shape[1]):
                acc += J[a, j] * Minv[j] * J[b, j]
            A[a, b] = acc


@njit_noalloc
def _apply(J, Minv, lam, m, x, sign):
    """``x += sign M⁻¹ Jᵀ λ`` over the first ``m`` rows of ``J``."""
    for j in range(J.shape[1]):
        acc = 0.0
        for a in range(m):
            acc += J[a, j] * lam[a]
        x[j] += sign * Minv[j] * acc


@njit_noalloc(python=True)
def project_core(r, v, mQ, mL, L, taut, ground, z_surface, ws):
    """:func:`project_constraints` compiled, in place on ``r = (r_Q1..n, r_L)`` (m) and
    ``v`` (m/s): ``Δr = M⁻¹ Jᵀ A⁻¹ g``, then ``Δv = -M⁻¹ Jᵀ A⁻¹ J v`` at the projected
    positions. ``ws``: :func:`constrained_workspace`."""
    n = mQ.shape[0]
    N = 3 * (n + 1)
    Minv, J, d, gap, A, lam = ws[35], ws[36], ws[37], ws[38], ws[4], ws[5]
    _inverse_masses_into(mQ, mL, Minv)
    m = _rows_into(r, taut, ground, J, d, ws)
    if m == 0:
        return
    row = 0
    for i in range(n):
        if taut[i]:
            gap[row] = d[i] - L[i]
            row += 1
    if ground:
        gap[row] = z_surface - r[3 * n + 2]
    _delassus(J, Minv, m, A)
    spd_solve(A, gap, m)
    _apply(J, Minv, gap, m, r, 1.0)  # r += M⁻¹ Jᵀ λ
    m = _rows_into(r, taut, ground, J, d, ws)
    _delassus(J, Minv, m, A)
    for a in range(m):
        acc = 0.0
        for j in range(N):
            acc += J[a, j] * v[j]
        lam[a] = acc
    spd_solve(A, lam, m)
    _apply(J, Minv, lam, m, v, -1.0)  # v -= M⁻¹ Jᵀ λ
