"""The compiled laws of a team (issue 20, docs/team.md): Lee, Sreenath and Kumar's
transport law (:func:`transport_law`, the equations of
:class:`slungload.controllers.team.CooperativeController`'s doc) and the design-model
vehicles' attitude layer (:func:`attitude_layer`), called by the controller classes and
by the compiled team flight alike."""

from __future__ import annotations

import numba
import numpy as np

from slungload._jit import njit_noalloc
from slungload.controllers.attitude import ATTITUDE_ROWS, attitude_control_into
from slungload.geometry import desired_rotation_into
from slungload.jets import jet_normalize_into
from slungload.models import layout as ly
from slungload.models.design import allocate_into

#: the names of :func:`transport_law`'s terms, in its order (the class doc's names)
TRANSPORT_TERMS = (
    "u", "mu", "T_d", "a", "q", "omega", "qdot", "q_d", "omega_d", "omega_d_dot", "eps",
    "e_omega", "omega_dot_c", "e_L", "edot_L",
)  # fmt: skip


@numba.njit(cache=True)
def transport_law(p, rQ, vQ, rL, vL, mQ, mL, g, kx, kv, ki, xi, T0, q_f, kq, kw):
    """:class:`CooperativeController`'s transport law (its doc's equations), compiled.

    ``p``: the load's path and its first four derivatives (m, m/s, ..., shape (5, 3));
    the state (m, m/s); the masses (kg), gravity (m/s²), the load's gains ``k_x``,
    ``k_v``, ``k_i`` (N/m, N s/m, N/(m s)) and its error integral ``ξ`` (m s), the
    formation's tensions ``T_0`` (N) and directions, the cables' ``k_q``, ``k_ω`` (1/s²,
    1/s). Returns the terms named by :data:`TRANSPORT_TERMS`, in that order
    (:func:`transport_law_into` on arrays of its own)."""
    n = mQ.shape[0]
    out = law_terms(n)
    transport_law_into(
        p, rQ, vQ, rL, vL, mQ, mL, g, kx, kv, ki, xi, T0, q_f, kq, kw, out, law_workspace(n)
    )
    return out


@numba.njit(cache=True)
def law_terms(n):
    """Arrays for :func:`transport_law_into`'s terms, in :data:`TRANSPORT_TERMS`' order."""
    return (
        np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(3), np.empty((n, 3)),
        np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
        np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(3),
        np.empty(3),
    )  # fmt: skip


@numba.njit(cache=True)
def law_workspace(n):
    """Scratch for :func:`transport_law_into`: the cables' lengths (n), the load's
    desired force and its two rates, the formation's sum, the acceleration's rates
    (3 each), a jet and its normalisation (3, 3 each)."""
    return (
        np.empty(n), np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
        np.empty(3), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)),
    )  # fmt: skip


@njit_noalloc
def _cross_into(a, b, out):
    """``out = a × b`` (np.cross's arithmetic), rows of 3."""
    x = a[1] * b[2] - a[2] * b[1]
    y = a[2] * b[0] - a[0] * b[2]
    z = a[0] * b[1] - a[1] * b[0]
    out[0], out[1], out[2] = x, y, z


@njit_noalloc
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit_noalloc(python=True)
def transport_law_into(p, rQ, vQ, rL, vL, mQ, mL, g, kx, kv, ki, xi, T0, q_f, kq, kw, out, ws):
    """:func:`transport_law` into ``out`` (its terms' arrays, in
    :data:`TRANSPORT_TERMS`' order) on the scratch ``ws`` (:func:`law_workspace`):
    nothing allocated."""
    u, mu, Td, a, q, om, qd, qdes, omd, omd_dot, eps, e_om, wdc, e, ed = out
    l, A, Adot, Addot, base, adot, edd, jet, cj, work = ws
    n = mQ.shape[0]
    for k in range(3):
        e[k] = rL[k] - p[0, k]
        ed[k] = vL[k] - p[1, k]
    for i in range(n):
        l[i] = np.sqrt((rQ[i, 0] - rL[0]) ** 2 + (rQ[i, 1] - rL[1]) ** 2 + (rQ[i, 2] - rL[2]) ** 2)
        for k in range(3):
            q[i, k] = (rQ[i, k] - rL[k]) / l[i]
        dq = 0.0
        for k in range(3):
            dq += (vQ[i, k] - vL[k]) / l[i] * q[i, k]
        for k in range(3):  # q̇ = (I - q qᵀ) (v_Q - v_L)/l
            qd[i, k] = (vQ[i, k] - vL[k]) / l[i] - dq * q[i, k]
        _cross_into(q[i], qd[i], om[i])
    for k in range(3):
        A[k] = mL * (p[2, k] + (g if k == 2 else 0.0)) - kx * e[k] - kv * ed[k] - ki * xi[k]
        base[k] = 0.0
        a[k] = 0.0
    for i in range(n):
        for k in range(3):
            base[k] += T0[i] * q_f[i, k]
    for i in range(n):
        for k in range(3):
            mu[i, k] = T0[i] * q_f[i, k] + (A[k] - base[k]) / n  # tension_distribution
        Td[i] = _dot(mu[i], q[i])
        for k in range(3):
            a[k] += Td[i] * q[i, k]
    for k in range(3):
        a[k] = a[k] / mL - (g if k == 2 else 0.0)
        edd[k] = a[k] - p[2, k]
        Adot[k] = mL * p[3, k] - kx * ed[k] - kv * edd[k] - ki * e[k]
        adot[k] = 0.0
    for i in range(n):
        Tdot = (Adot[0] / n * q[i, 0] + Adot[1] / n * q[i, 1] + Adot[2] / n * q[i, 2]) + _dot(
            mu[i], qd[i]
        )
        for k in range(3):
            adot[k] += Tdot * q[i, k] + Td[i] * qd[i, k]
    for k in range(3):
        adot[k] = adot[k] / mL
        Addot[k] = mL * p[4, k] - kx * edd[k] - kv * (adot[k] - p[3, k]) - ki * ed[k]
    for i in range(n):
        for k in range(3):
            jet[0, k] = mu[i, k]
            jet[1, k] = Adot[k] / n
            jet[2, k] = 0.5 * Addot[k] / n  # Taylor coefficients
        jet_normalize_into(jet, cj, work)
        for k in range(3):
            qdes[i, k] = cj[0, k]
            jet[2, k] = 2.0 * cj[2, k]
        _cross_into(cj[0], cj[1], omd[i])  # ω_d = q_d × q̇_d
        _cross_into(cj[0], jet[2], omd_dot[i])  # ω̇_d = q_d × q̈_d
        _cross_into(qdes[i], q[i], eps[i])
        wq = _dot(omd[i], q[i])
        wdq = _dot(q[i], omd_dot[i])
        oo = _dot(om[i], om[i])
        for k in range(3):
            e_om[i, k] = om[i, k] - (omd[i, k] - wq * q[i, k])
            wdc[i, k] = (
                -kq * eps[i, k] - kw * e_om[i, k] + omd_dot[i, k] - wdq * q[i, k] - wq * qd[i, k]
            )
        _cross_into(wdc[i], q[i], jet[0])
        for k in range(3):
            u[i, k] = (
                mQ[i] * (a[k] + (g if k == 2 else 0.0))
                + (Td[i] - mQ[i] * l[i] * oo) * q[i, k]
                + mQ[i] * l[i] * jet[0, k]
            )


@numba.njit(cache=True)
def attitude_layer(F, y, P, k, kE, C, yaw, w):
    """:class:`DesignTeamController`'s layer, compiled: for each vehicle of the team's
    state ``y`` its thrust ``U_i = F_i · R_i e_3`` (N) and the paper's attitude law
    (eqs. 34-35 for ``R_d`` from ``F_i/|F_i|`` and ``yaw``, rad; eqs. 37-42 with no
    ``Ω_d`` feedforward, gains ``k_ψR``, ``k_EψR`` in 1/s and ``C_ψR`` in 1/s²), allocated
    to its rotors (eq. 1 inverted) into ``w`` (rad/s, (n, 4))."""
    n = F.shape[0]
    b = 6 * n + 6
    J = np.empty(3)
    for k3 in range(3):
        J[k3] = P[ly.P_JXX + k3]
    zero = np.zeros(3)
    R = np.empty((3, 3))
    Rd = np.empty((3, 3))
    Om = np.empty(3)
    b3 = np.empty(3)
    tau = np.empty(3)
    work = np.empty((ATTITUDE_ROWS, 3))
    for i in range(n):
        for r in range(3):
            for cc in range(3):
                R[r, cc] = y[b + 9 * i + 3 * r + cc]
            Om[r] = y[b + 9 * n + 3 * i + r]
        U = F[i, 0] * R[0, 2] + F[i, 1] * R[1, 2] + F[i, 2] * R[2, 2]
        nf = np.sqrt(F[i, 0] ** 2 + F[i, 1] ** 2 + F[i, 2] ** 2)
        for r in range(3):
            b3[r] = F[i, r] / nf
        desired_rotation_into(b3, yaw, Rd)
        attitude_control_into(R, Om, Rd, zero, zero, k, kE, C, J, tau, work)
        allocate_into(U, tau, P, w[i])
