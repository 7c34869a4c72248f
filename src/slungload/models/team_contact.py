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
  problem, ``min |M^-½ J^T Λ + M^½ v⁻|`` (scipy's ``nnls``). So it never adds energy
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


def _inverse_masses(mQ: np.ndarray, mL: float) -> np.ndarray:
    return np.concatenate([np.repeat(1.0 / np.asarray(mQ, float), 3), np.full(3, 1.0 / mL)])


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
    if DL is not None and np.any(np.asarray(DL, float) != 0.0):
        return _with_load_drag(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, DL, mu)
    qground = np.zeros(n, np.bool_) if qground is None else np.asarray(qground, np.bool_)
    aQ = np.empty((n, 3))
    aL = np.empty(3)
    T = np.zeros(n)
    NQ = np.zeros(n)
    N = _constrained_core(
        np.asarray(FQ, float).reshape(n, 3), np.asarray(FL, float), np.asarray(mQ, float),
        float(mL), np.asarray(rQ, float), np.asarray(vQ, float), np.asarray(rL, float),
        np.asarray(vL, float), np.asarray(taut, np.bool_), bool(ground), qground, aQ, aL, T, NQ,
    )  # fmt: skip
    return aQ, aL, T, N, NQ


def _with_load_drag(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, DL, mu):
    """:func:`team_accelerations` with the load's drag ``DL`` (N) and the resting load's
    friction ``mu`` (its doc), by the compiled :func:`drag_core`."""
    n = np.shape(rQ)[0]
    qground = np.zeros(n, np.bool_) if qground is None else np.asarray(qground, np.bool_)
    aQ = np.empty((n, 3))
    aL = np.empty(3)
    T = np.zeros(n)
    NQ = np.zeros(n)
    N = drag_core(
        np.asarray(FQ, float).reshape(n, 3), np.asarray(FL, float), np.asarray(mQ, float),
        float(mL), np.asarray(rQ, float), np.asarray(vQ, float), np.asarray(rL, float),
        np.asarray(vL, float), np.asarray(taut, np.bool_), bool(ground), qground,
        np.asarray(DL, float), float(mu), aQ, aL, T, NQ,
    )  # fmt: skip
    return aQ, aL, T, N, NQ


@numba.njit(cache=True)
def drag_core(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, DL, mu, aQ, aL, T, NQ):
    """:func:`team_accelerations` with the load's drag ``DL`` (N) and friction ``mu``,
    compiled (the fast integrator's and the reference's one solve): in the air the whole
    drag; at rest its vertical part while friction holds the horizontal one up to
    ``mu N``, else ``N = N_D/(1 + mu s)`` (:func:`team_accelerations`' doc). Writes
    ``aQ``, ``aL``, ``T``, ``NQ``; returns ``N``."""
    F2 = np.empty(3)
    if DL[0] == 0.0 and DL[1] == 0.0 and DL[2] == 0.0:
        return _constrained_core(
            FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, aQ, aL, T, NQ
        )
    if not ground:  # in the air the whole drag acts
        for k in range(3):
            F2[k] = FL[k] + DL[k]
        return _constrained_core(
            FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, False, qground, aQ, aL, T, NQ
        )
    F2[0], F2[1], F2[2] = FL[0], FL[1], FL[2] + DL[2]
    # friction holds the horizontal drag, unless it cannot (below)
    N_h = _constrained_core(FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, True, qground, aQ, aL, T, NQ)
    dh = np.hypot(DL[0], DL[1])
    if not (dh > mu * N_h and dh > 0.0):
        return N_h
    n = mQ.shape[0]
    u = np.array([DL[0] / dh, DL[1] / dh, 0.0])
    sQ = np.empty((n, 3))
    sL = np.empty(3)
    sT = np.empty(n)
    sN = np.empty(n)
    for k in range(3):
        F2[k] = FL[k] + DL[k]
    N_D = _constrained_core(FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, True, qground, sQ, sL, sT, sN)
    z = np.zeros((n, 3))
    # the normal force that u alone gives: the solve's part linear in the load's force
    s = _constrained_core(z, u, mQ, mL, rQ, z, rL, np.zeros(3), taut, True, qground, sQ, sL, sT, sN)
    N = N_D / (1.0 + mu * s)
    f = mu * max(N, 0.0)
    for k in range(3):
        F2[k] = FL[k] + DL[k] - f * u[k]
    return _constrained_core(FQ, F2, mQ, mL, rQ, vQ, rL, vL, taut, True, qground, aQ, aL, T, NQ)


@numba.njit(cache=True)
def _constrained_core(FQ, FL, mQ, mL, rQ, vQ, rL, vL, taut, ground, qground, aQ, aL, T, NQ):
    """:func:`team_accelerations` compiled: the Delassus matrix written out entry by
    entry (the rows of :func:`constraint_rows`, in their order), ``A = J M⁻¹ Jᵀ``:
    cable-cable ``q_i·q_j/m_L + δ_ij/m_Qi``, cable-load ``q_iz/m_L``, cable-gear
    ``-δ_ij q_iz/m_Qi``, load-load ``1/m_L``, gear-gear ``δ_ij/m_Qi``; the right side
    ``c - J M⁻¹ F``. Writes ``aQ``, ``aL``, ``T``, ``NQ``; returns ``N``."""
    n = mQ.shape[0]
    q = np.empty((n, 3))
    w = np.empty(n)
    for i in range(n):
        d2 = 0.0
        for k in range(3):
            q[i, k] = rQ[i, k] - rL[k]
            d2 += q[i, k] * q[i, k]
        d = np.sqrt(d2)
        ee = 0.0
        dd = 0.0
        for k in range(3):
            q[i, k] /= d
            e = vQ[i, k] - vL[k]
            ee += e * e
            dd += e * q[i, k]
        w[i] = (ee - dd * dd) / d
    # the active rows: kind 0 cable i, 1 the load on the surface, 2 quadrotor i's gear
    kind = np.empty(2 * n + 1, np.int64)
    idx = np.empty(2 * n + 1, np.int64)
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
    lam = np.zeros(m)
    if m > 0:
        A = np.zeros((m, m))
        b = np.empty(m)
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
        lam = np.linalg.solve(A, b)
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


def _least_energy_impulse(
    v: np.ndarray, Minv: np.ndarray, J: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Λ >= 0 minimising ½|M^½ v⁺|², v⁺ = v + M⁻¹ Jᵀ Λ, and v⁺ (NNLS, Lawson-Hanson)."""
    from scipy.optimize import nnls

    if J.shape[0] == 0:
        return np.zeros(0), v.copy()
    root = np.sqrt(Minv)  # M^-½ (zero for a held coordinate)
    C = (J * root).T  # M^-½ Jᵀ
    with np.errstate(divide="ignore", invalid="ignore"):
        b = -np.where(Minv > 0.0, v / root, 0.0)  # -M^½ v on the free coordinates
    lam, _ = nnls(C, b, maxiter=50 * max(1, J.shape[0]))
    return lam, v + Minv * (J.T @ lam)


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
    qground = np.zeros(n, bool) if qground is None else np.asarray(qground, bool)
    at_length = np.asarray(at_length, bool)
    v = np.concatenate([np.asarray(vQ, float).ravel(), np.asarray(vL, float)])
    Minv = _inverse_masses(mQ, mL)
    con = constraint_rows(np.asarray(q, float), at_length, ground, qground)
    lam, vp = _least_energy_impulse(v, Minv, con.J)
    surface = {
        f"{k} {i}" if k == "gear" else k: float(x)
        for (k, i), x in zip(con.kind, lam, strict=True)
        if k != "cable"
    }
    # bodies lifted too gently stay: hold their vertical velocity, drop their surface row
    held = []
    hold = Minv.copy()
    if ground and 0.0 < vp[3 * n + 2] < resting_speed:
        held.append("load")
        hold[3 * n + 2] = 0.0
    for i in range(n):
        if qground[i] and 0.0 < vp[3 * i + 2] < resting_speed:
            held.append(f"gear {i}")
            hold[3 * i + 2] = 0.0
    if held:
        keep = [
            r for r, (k, i) in enumerate(con.kind)
            if not (k == "load" and "load" in held) and not (k == "gear" and f"gear {i}" in held)
        ]  # fmt: skip
        J = con.J[keep]
        kind = [con.kind[r] for r in keep]
        lam, vp = _least_energy_impulse(v, hold, J)
    else:
        kind = con.kind
    Jc = np.zeros(n)
    for (k, i), x in zip(kind, lam, strict=True):
        if k == "cable":
            Jc[i] = x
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
        np.asarray(taut, np.bool_), bool(ground), float(z_surface),
    )  # fmt: skip
    return r[: 3 * n].reshape(n, 3), v[: 3 * n].reshape(n, 3), r[3 * n :], v[3 * n :]


@numba.njit(cache=True)
def _rows_into(r, taut, ground, n, J, d):
    """The active rows of :func:`constraint_rows` (the taut cables, then the resting
    load; no gear) at the positions ``r = (r_Q1..n, r_L)`` into ``J``; each cable's
    length into ``d``. Returns the number of rows."""
    m = 0
    for i in range(n):
        dd = 0.0
        for k in range(3):
            e = r[3 * i + k] - r[3 * n + k]
            dd += e * e
        d[i] = np.sqrt(dd)
        if taut[i]:
            for c in range(3 * (n + 1)):
                J[m, c] = 0.0
            for k in range(3):
                qk = (r[3 * i + k] - r[3 * n + k]) / d[i]
                J[m, 3 * i + k] = -qk
                J[m, 3 * n + k] = qk
            m += 1
    if ground:
        for c in range(3 * (n + 1)):
            J[m, c] = 0.0
        J[m, 3 * n + 2] = 1.0
        m += 1
    return m


@numba.njit(cache=True)
def project_core(r, v, mQ, mL, L, taut, ground, z_surface):
    """:func:`project_constraints` compiled, in place on ``r = (r_Q1..n, r_L)`` (m) and
    ``v`` (m/s): ``Δr = M⁻¹ Jᵀ A⁻¹ g``, then ``Δv = -M⁻¹ Jᵀ A⁻¹ J v`` at the projected
    positions."""
    n = mQ.shape[0]
    N = 3 * (n + 1)
    Minv = np.empty(N)
    for i in range(n):
        for k in range(3):
            Minv[3 * i + k] = 1.0 / mQ[i]
    for k in range(3):
        Minv[3 * n + k] = 1.0 / mL
    J = np.empty((n + 1, N))
    d = np.empty(n)
    m = _rows_into(r, taut, ground, n, J, d)
    if m == 0:
        return
    gap = np.empty(m)
    row = 0
    for i in range(n):
        if taut[i]:
            gap[row] = d[i] - L[i]
            row += 1
    if ground:
        gap[row] = z_surface - r[3 * n + 2]
    Jm = J[:m]
    A = (Jm * Minv) @ Jm.T
    lam = np.linalg.solve(A, gap)
    r += Minv * (Jm.T @ lam)
    m = _rows_into(r, taut, ground, n, J, d)
    Jm = J[:m]
    A = (Jm * Minv) @ Jm.T
    lam = np.linalg.solve(A, Jm @ v)
    v -= Minv * (Jm.T @ lam)
