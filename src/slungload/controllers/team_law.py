"""The compiled laws of a team (issue 20, docs/team.md): Lee, Sreenath and Kumar's
transport law (:func:`transport_law`, the equations of
:class:`slungload.controllers.team.CooperativeController`'s doc) and the design-model
vehicles' attitude layer (:func:`attitude_layer`), called by the controller classes and
by the compiled team flight alike."""

from __future__ import annotations

import numba
import numpy as np

from slungload.controllers.attitude import attitude_control
from slungload.geometry import desired_rotation
from slungload.jets import jet_normalize_into
from slungload.models import layout as ly
from slungload.models.design import allocate_into

#: the names of :func:`transport_law`'s terms, in its order (the class doc's names)
TRANSPORT_TERMS = (
    "u", "mu", "T_d", "a", "q", "omega", "qdot", "q_d", "omega_d", "omega_d_dot", "eps",
    "e_omega", "omega_dot_c", "e_L", "edot_L",
)  # fmt: skip


@numba.njit(cache=True)
def _cross(a, b):
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


@numba.njit(cache=True)
def transport_law(p, rQ, vQ, rL, vL, mQ, mL, g, kx, kv, ki, xi, T0, q_f, kq, kw):
    """:class:`CooperativeController`'s transport law (its doc's equations), compiled.

    ``p``: the load's path and its first four derivatives (m, m/s, ..., shape (5, 3));
    the state (m, m/s); the masses (kg), gravity (m/s²), the load's gains ``k_x``,
    ``k_v``, ``k_i`` (N/m, N s/m, N/(m s)) and its error integral ``ξ`` (m s), the
    formation's tensions ``T_0`` (N) and directions, the cables' ``k_q``, ``k_ω`` (1/s²,
    1/s). Returns the terms named by :data:`TRANSPORT_TERMS`, in that order."""
    n = mQ.shape[0]
    e3 = np.array([0.0, 0.0, 1.0])
    e = rL - p[0]
    ed = vL - p[1]
    q = np.empty((n, 3))
    qd = np.empty((n, 3))
    om = np.empty((n, 3))
    l = np.empty(n)
    for i in range(n):
        dr = rQ[i] - rL
        l[i] = np.sqrt(dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2])
        q[i] = dr / l[i]
        dv = (vQ[i] - vL) / l[i]
        qd[i] = dv - (dv[0] * q[i, 0] + dv[1] * q[i, 1] + dv[2] * q[i, 2]) * q[i]  # (I - q qᵀ)
        om[i] = _cross(q[i], qd[i])
    A = mL * (p[2] + g * e3) - kx * e - kv * ed - ki * xi
    base_sum = np.zeros(3)
    for i in range(n):
        base_sum += T0[i] * q_f[i]
    mu = np.empty((n, 3))
    Td = np.empty(n)
    a = np.zeros(3)
    for i in range(n):
        mu[i] = T0[i] * q_f[i] + (A - base_sum) / n  # tension_distribution
        Td[i] = mu[i, 0] * q[i, 0] + mu[i, 1] * q[i, 1] + mu[i, 2] * q[i, 2]
        a += Td[i] * q[i]
    a = a / mL - g * e3
    edd = a - p[2]
    Adot = mL * p[3] - kx * ed - kv * edd - ki * e
    mudot = Adot / n
    adot = np.zeros(3)
    for i in range(n):
        Tdot = (mudot[0] * q[i, 0] + mudot[1] * q[i, 1] + mudot[2] * q[i, 2]) + (
            mu[i, 0] * qd[i, 0] + mu[i, 1] * qd[i, 1] + mu[i, 2] * qd[i, 2]
        )
        adot += Tdot * q[i] + Td[i] * qd[i]
    adot = adot / mL
    Addot = mL * p[4] - kx * edd - kv * (adot - p[3]) - ki * ed
    qdes = np.empty((n, 3))
    omd = np.empty((n, 3))
    omd_dot = np.empty((n, 3))
    eps = np.empty((n, 3))
    e_om = np.empty((n, 3))
    wdc = np.empty((n, 3))
    u = np.empty((n, 3))
    jet = np.empty((3, 3))
    c = np.empty((3, 3))
    work = np.empty((3, 3))
    for i in range(n):
        jet[0] = mu[i]
        jet[1] = mudot
        jet[2] = 0.5 * Addot / n  # Taylor coefficients
        jet_normalize_into(jet, c, work)
        qdes[i] = c[0]
        omd[i] = _cross(c[0], c[1])  # ω_d = q_d × q̇_d
        omd_dot[i] = _cross(c[0], 2.0 * c[2])  # ω̇_d = q_d × q̈_d
        eps[i] = _cross(qdes[i], q[i])
        wq = omd[i, 0] * q[i, 0] + omd[i, 1] * q[i, 1] + omd[i, 2] * q[i, 2]
        e_om[i] = om[i] - (omd[i] - wq * q[i])
        wdq = q[i, 0] * omd_dot[i, 0] + q[i, 1] * omd_dot[i, 1] + q[i, 2] * omd_dot[i, 2]
        wdc[i] = -kq * eps[i] - kw * e_om[i] + omd_dot[i] - wdq * q[i] - wq * qd[i]
        oo = om[i, 0] * om[i, 0] + om[i, 1] * om[i, 1] + om[i, 2] * om[i, 2]
        u[i] = (
            mQ[i] * (a + g * e3)
            + (Td[i] - mQ[i] * l[i] * oo) * q[i]
            + mQ[i] * l[i] * _cross(wdc[i], q[i])
        )
    return u, mu, Td, a, q, om, qd, qdes, omd, omd_dot, eps, e_om, wdc, e, ed


@numba.njit(cache=True)
def attitude_layer(F, y, P, k, kE, C, yaw, w):
    """:class:`DesignTeamController`'s layer, compiled: for each vehicle of the team's
    state ``y`` its thrust ``U_i = F_i · R_i e_3`` (N) and the paper's attitude law
    (eqs. 34-35 for ``R_d`` from ``F_i/|F_i|`` and ``yaw``, rad; eqs. 37-42 with no
    ``Ω_d`` feedforward, gains ``k_ψR``, ``k_EψR`` in 1/s and ``C_ψR`` in 1/s²), allocated
    to its rotors (eq. 1 inverted) into ``w`` (rad/s, (n, 4))."""
    n = F.shape[0]
    b = 6 * n + 6
    J = P[ly.P_JXX : ly.P_JXX + 3].copy()
    zero = np.zeros(3)
    R = np.empty((3, 3))
    Om = np.empty(3)
    for i in range(n):
        for r in range(3):
            for cc in range(3):
                R[r, cc] = y[b + 9 * i + 3 * r + cc]
            Om[r] = y[b + 9 * n + 3 * i + r]
        U = F[i, 0] * R[0, 2] + F[i, 1] * R[1, 2] + F[i, 2] * R[2, 2]
        nf = np.sqrt(F[i, 0] ** 2 + F[i, 1] ** 2 + F[i, 2] ** 2)
        Rd = desired_rotation(F[i] / nf, yaw)
        tau = attitude_control(R, Om, Rd, zero, zero, k, kE, C, J)[0]
        allocate_into(U, tau, P, w[i])
