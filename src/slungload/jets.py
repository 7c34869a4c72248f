"""Truncated Taylor arithmetic ("jets") for exact feedforward derivatives.

The paper does not say how ``Omega_d``, ``Omega_d_dot`` (eq. 36) and ``omega_L^d`` (eq. 24)
are obtained. Here they are computed exactly by propagating truncated Taylor series
through the same algebra that builds the commanded direction and attitude (eqs. 20,
31, 32, 34, 35), instead of finite-differencing logged signals.

Representation (all float64):

* scalar jet: 1-D array ``a`` of length ``K+1``, ``a[k] = a^(k)(t) / k!``;
* vector jet: array of shape ``(K+1, 3)``, row ``k`` holds the k-th normalised
  coefficient of the 3-vector;
* matrix jet: array of shape ``(K+1, 3, 3)``.

All operations truncate at order ``K`` (the length of their first argument). Units are
those of the underlying quantity divided by ``s^k`` for coefficient ``k``.
"""

from __future__ import annotations

import numba
import numpy as np

from slungload._jit import njit_noalloc
from slungload.geometry import tmul_entry

__all__ = [
    "jet_mul",
    "jet_div",
    "jet_sqrt",
    "jet_dot",
    "jet_cross",
    "jet_scale",
    "jet_normalize",
    "from_derivatives",
    "to_derivatives",
    "rotation_jet_omega",
    "desired_rotation_jet",
    "jet_mul_into",
    "jet_div_into",
    "jet_sqrt_into",
    "jet_dot_into",
    "jet_cross_into",
    "jet_scale_into",
    "jet_normalize_into",
    "omega_from_products",
    "rotation_jet_omega_cols_into",
    "desired_rotation_jet_cols_into",
]


@numba.njit(cache=True)
def jet_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of two scalar jets (truncated Cauchy product): ``c_k = sum_j a_j b_{k-j}``."""
    c = np.zeros(a.shape[0])
    jet_mul_into(a, b, c)
    return c


@njit_noalloc
def jet_mul_into(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> None:
    """:func:`jet_mul` written into ``c`` (same length as ``a``)."""
    n = a.shape[0]
    for k in range(n):
        s = 0.0
        for j in range(k + 1):
            s += a[j] * b[k - j]
        c[k] = s


@numba.njit(cache=True)
def jet_div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quotient ``a / b`` of scalar jets; requires ``b[0] != 0``.

    Solves ``b * c = a`` order by order: ``c_k = (a_k - sum_{j=1..k} b_j c_{k-j}) / b_0``.
    """
    c = np.zeros(a.shape[0])
    jet_div_into(a, b, c)
    return c


@njit_noalloc
def jet_div_into(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> None:
    """:func:`jet_div` written into ``c``; ``c`` may be ``a`` itself (order ``k`` of
    ``a`` is read before ``c_k`` is written and never again)."""
    n = a.shape[0]
    for k in range(n):
        s = a[k]
        for j in range(1, k + 1):
            s -= b[j] * c[k - j]
        c[k] = s / b[0]


@numba.njit(cache=True)
def jet_sqrt(a: np.ndarray) -> np.ndarray:
    """Square root of a scalar jet; requires ``a[0] > 0``.

    Solves ``s * s = a`` order by order: ``s_k = (a_k - sum_{j=1..k-1} s_j s_{k-j}) / (2 s_0)``.
    """
    s = np.zeros(a.shape[0])
    jet_sqrt_into(a, s)
    return s


@njit_noalloc
def jet_sqrt_into(a: np.ndarray, s: np.ndarray) -> None:
    """:func:`jet_sqrt` written into ``s``; ``s`` may be ``a`` itself."""
    n = a.shape[0]
    s[0] = np.sqrt(a[0])
    for k in range(1, n):
        acc = a[k]
        for j in range(1, k):
            acc -= s[j] * s[k - j]
        s[k] = acc / (2.0 * s[0])


@numba.njit(cache=True)
def jet_dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot product of two vector jets (shape (K+1, 3)); returns a scalar jet (K+1,)."""
    c = np.zeros(u.shape[0])
    jet_dot_into(u, v, c)
    return c


@njit_noalloc
def jet_dot_into(u: np.ndarray, v: np.ndarray, c: np.ndarray) -> None:
    """:func:`jet_dot` written into ``c`` (K+1,)."""
    n = u.shape[0]
    for k in range(n):
        s = 0.0
        for j in range(k + 1):
            for i in range(3):
                s += u[j, i] * v[k - j, i]
        c[k] = s


@numba.njit(cache=True)
def jet_cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product of two vector jets (shape (K+1, 3)); returns a vector jet."""
    c = np.zeros((u.shape[0], 3))
    jet_cross_into(u, v, c)
    return c


@njit_noalloc
def jet_cross_into(u: np.ndarray, v: np.ndarray, c: np.ndarray) -> None:
    """:func:`jet_cross` written into ``c`` (K+1, 3), which must not be ``u`` or ``v``."""
    n = u.shape[0]
    for k in range(n):
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for j in range(k + 1):
            a0 = u[j, 0]
            a1 = u[j, 1]
            a2 = u[j, 2]
            b0 = v[k - j, 0]
            b1 = v[k - j, 1]
            b2 = v[k - j, 2]
            c0 += a1 * b2 - a2 * b1
            c1 += a2 * b0 - a0 * b2
            c2 += a0 * b1 - a1 * b0
        c[k, 0] = c0
        c[k, 1] = c1
        c[k, 2] = c2


@numba.njit(cache=True)
def jet_scale(s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Scalar jet ``s`` (K+1,) times vector jet ``u`` (K+1, 3)."""
    c = np.zeros((u.shape[0], 3))
    jet_scale_into(s, u, c)
    return c


@njit_noalloc
def jet_scale_into(s: np.ndarray, u: np.ndarray, c: np.ndarray) -> None:
    """:func:`jet_scale` written into ``c`` (K+1, 3), which must not be ``u``."""
    n = u.shape[0]
    for k in range(n):
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for j in range(k + 1):
            c0 += s[j] * u[k - j, 0]
            c1 += s[j] * u[k - j, 1]
            c2 += s[j] * u[k - j, 2]
        c[k, 0] = c0
        c[k, 1] = c1
        c[k, 2] = c2


@numba.njit(cache=True)
def jet_normalize(u: np.ndarray) -> np.ndarray:
    """Unit vector jet ``u / |u|`` (eqs. 20, 31, 32, 34 all normalise); requires ``u[0] != 0``."""
    c = np.zeros((u.shape[0], 3))
    jet_normalize_into(u, c, np.empty((u.shape[0], 3)))
    return c


@njit_noalloc
def jet_normalize_into(u: np.ndarray, c: np.ndarray, work: np.ndarray) -> None:
    """:func:`jet_normalize` written into ``c`` (K+1, 3), not ``u``; ``work`` is a
    scratch of at least K+1 rows of 3 (its first two columns hold the scalar jets).

    Scratch arrays in this package are rows of 3 sliced from one buffer: slicing costs
    nothing, while a ``reshape`` in compiled code costs as much as the arithmetic here.
    """
    # |u| in column 0 of work and 1/|u| in column 1 (one scratch for both); the
    # arithmetic is that of jet_dot_into, jet_sqrt_into and jet_scale_into
    n = u.shape[0]
    for k in range(n):  # |u|² = u·u
        s = 0.0
        for j in range(k + 1):
            for i in range(3):
                s += u[j, i] * u[k - j, i]
        work[k, 0] = s
    work[0, 0] = np.sqrt(work[0, 0])  # its square root, in place
    for k in range(1, n):
        acc = work[k, 0]
        for j in range(1, k):
            acc -= work[j, 0] * work[k - j, 0]
        work[k, 0] = acc / (2.0 * work[0, 0])
    # 1/|u| as a jet (jet_div of the unit jet by |u|), then one Cauchy product per
    # component.
    for k in range(n):
        acc = 1.0 if k == 0 else 0.0
        for j in range(1, k + 1):
            acc -= work[j, 0] * work[k - j, 1]
        work[k, 1] = acc / work[0, 0]
    for k in range(n):
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for j in range(k + 1):
            c0 += work[j, 1] * u[k - j, 0]
            c1 += work[j, 1] * u[k - j, 1]
            c2 += work[j, 1] * u[k - j, 2]
        c[k, 0] = c0
        c[k, 1] = c1
        c[k, 2] = c2


@numba.njit(cache=True)
def from_derivatives(d: np.ndarray) -> np.ndarray:
    """Derivatives ``d[k] = x^(k)`` (shape (K+1, ...)) to Taylor coefficients ``x^(k)/k!``."""
    n = d.shape[0]
    flat = np.ascontiguousarray(d).reshape((n, d.size // n)).copy()
    f = 1.0
    for k in range(n):
        if k > 0:
            f *= k
        for i in range(flat.shape[1]):
            flat[k, i] /= f
    return flat.reshape(d.shape)


@numba.njit(cache=True)
def to_derivatives(c: np.ndarray) -> np.ndarray:
    """Taylor coefficients ``c[k] = x^(k)/k!`` (shape (K+1, ...)) to derivatives ``x^(k)``."""
    n = c.shape[0]
    flat = np.ascontiguousarray(c).reshape((n, c.size // n)).copy()
    f = 1.0
    for k in range(n):
        if k > 0:
            f *= k
        for i in range(flat.shape[1]):
            flat[k, i] *= f
    return flat.reshape(c.shape)


@numba.njit(cache=True)
def rotation_jet_omega(
    R0: np.ndarray, R1: np.ndarray, R2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Body angular velocity and acceleration from the Taylor coefficients of ``R(t)``.

    Eq. (36): ``Omega_d = (R_d^T Rdot_d)^vee``. Differentiating ``Rdot = R hat(Omega)``
    once more gives ``R^T Rddot = hat(Omega)^2 + hat(Omega_dot)``.

    Args:
        R0: ``R`` (3, 3).
        R1: ``Rdot`` (3, 3), 1/s.
        R2: ``Rddot / 2`` (3, 3), 1/s^2 (second normalised Taylor coefficient).

    Returns:
        ``(Omega, Omega_dot)``, shapes (3,), in rad/s and rad/s^2, body frame.
    """
    Omega = np.empty(3)
    Omega_dot = np.empty(3)
    M = np.empty((6, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = tmul_entry(R0, R1, i, j)
            M[3 + i, j] = tmul_entry(R0, R2, i, j)
    omega_from_products(M[0:3], M[3:6], Omega, Omega_dot)
    return Omega, Omega_dot


@njit_noalloc
def omega_from_products(M1: np.ndarray, M2: np.ndarray, Omega: np.ndarray, Omega_dot: np.ndarray):
    """The formulas of :func:`rotation_jet_omega` from ``M1 = R0ᵀ R1`` and ``M2 = R0ᵀ R2``
    (3, 3), written into ``Omega`` and ``Omega_dot`` (3,)."""
    for c in range(3):
        i = (c + 2) % 3  # vee reads (2, 1), (0, 2), (1, 0)
        j = (c + 1) % 3
        Omega[c] = 0.5 * (M1[i, j] - M1[j, i])
    # hat(Omega)^2 is symmetric, so after taking the skew part it only matters in exact
    # arithmetic; it is subtracted so the argument is skew as in the formula above.
    # Its off-diagonal entries are (hat(w)^2)_ij = w_i w_j.
    for c in range(3):
        i = (c + 2) % 3
        j = (c + 1) % 3
        a = 2.0 * M2[i, j] - Omega[i] * Omega[j]
        b = 2.0 * M2[j, i] - Omega[j] * Omega[i]
        Omega_dot[c] = 0.5 * (a - b)


@njit_noalloc
def _column(b1: np.ndarray, b2: np.ndarray, b3: np.ndarray, i: int) -> np.ndarray:
    """Column ``i`` of ``R_d = [b1, b2, b3]`` as a vector jet."""
    if i == 0:
        return b1
    if i == 1:
        return b2
    return b3


@njit_noalloc(python=True)
def rotation_jet_omega_cols_into(
    b1: np.ndarray,
    b2: np.ndarray,
    b3: np.ndarray,
    Omega: np.ndarray,
    Omega_dot: np.ndarray,
    work: np.ndarray,
) -> None:
    """:func:`rotation_jet_omega` of ``R_d = [b1, b2, b3]`` given by its column jets
    (each at least 3 orders, as from :func:`desired_rotation_jet_cols_into`), written
    into ``Omega`` and ``Omega_dot`` (3,); ``work`` holds 6 rows of 3."""
    M1 = work[0:3]
    M2 = work[3:6]
    for i in range(3):
        ci = _column(b1, b2, b3, i)
        for j in range(3):
            cj = _column(b1, b2, b3, j)
            # (R0ᵀ Rk)_ij = column i of R0 . column j of Rk
            M1[i, j] = ci[0, 0] * cj[1, 0] + ci[0, 1] * cj[1, 1] + ci[0, 2] * cj[1, 2]
            M2[i, j] = ci[0, 0] * cj[2, 0] + ci[0, 1] * cj[2, 1] + ci[0, 2] * cj[2, 2]
    omega_from_products(M1, M2, Omega, Omega_dot)


@numba.njit(cache=True)
def desired_rotation_jet(b3_jet: np.ndarray, yaw: float) -> np.ndarray:
    """Taylor coefficients of ``R_d`` built by eqs. (34)-(35) from a unit-vector jet ``b3``.

    Yaw is held constant (the paper uses yaw 0), so ``q_c`` is a constant jet.

    Args:
        b3_jet: shape (K+1, 3), Taylor coefficients of the unit thrust direction.
        yaw: desired yaw (rad), constant.

    Returns:
        shape (K+1, 3, 3); entry ``[k]`` is ``R_d^(k) / k!`` with columns
        ``[b1, b3 x b1, b3]``.
    """
    n = b3_jet.shape[0]
    b1 = np.empty((n, 3))
    b2 = np.empty((n, 3))
    desired_rotation_jet_cols_into(b3_jet, yaw, b1, b2, np.empty((DESIRED_ROTATION_ROWS * n, 3)))
    out = np.empty((n, 3, 3))
    for k in range(n):
        for i in range(3):
            out[k, i, 0] = b1[k, i]
            out[k, i, 1] = b2[k, i]
            out[k, i, 2] = b3_jet[k, i]
    return out


#: rows of 3 of ``work`` per order that :func:`desired_rotation_jet_cols_into` needs
DESIRED_ROTATION_ROWS = 3


@njit_noalloc(python=True)
def desired_rotation_jet_cols_into(
    b3_jet: np.ndarray, yaw: float, b1: np.ndarray, b2: np.ndarray, work: np.ndarray
) -> None:
    """:func:`desired_rotation_jet` as its columns: the jets of ``b1`` and ``b2 = b3 x b1``
    (K+1, 3) written into ``b1`` and ``b2``; ``work`` holds
    ``DESIRED_ROTATION_ROWS * (K+1)`` rows of 3."""
    n = b3_jet.shape[0]
    qc = work[0:n]
    c = work[n : 2 * n]
    for k in range(n):
        for i in range(3):
            qc[k, i] = 0.0
    qc[0, 0] = -np.sin(yaw)
    qc[0, 1] = np.cos(yaw)
    jet_cross_into(qc, b3_jet, c)
    jet_normalize_into(c, b1, work[2 * n : 3 * n])
    jet_cross_into(b3_jet, b1, b2)


#: rows of 3 of scratch that :func:`attitude_from_thrust_jet_into` needs beyond its
#: own 9: the jets' (``DESIRED_ROTATION_ROWS * (K+1)`` for ``K = 2``)
ATTITUDE_JET_ROWS = 9 + DESIRED_ROTATION_ROWS * 3


@njit_noalloc(forceinline=True)
def attitude_from_thrust_jet_into(fj, yaw, Rd, Omd, Omd_dot, work):
    """The desired attitude of a thrust-vector jet (eqs. 34-36): ``fj`` (3, 3) holds the
    Taylor coefficients of the commanded thrust direction's unnormalised vector (value,
    first derivative, half the second); writes ``R_d`` (3, 3) with ``b3`` its normalised
    value and the exact ``Ω_d``, ``Ω̇_d`` (3,). ``work``: :data:`ATTITUDE_JET_ROWS` rows of
    3. The one place for this chain: the pull's exact feedforward and the motor-aware
    controller's command filter."""
    b3 = work[0:3]
    b1 = work[3:6]  # columns of the R_d jet: [b1, b2, b3]
    b2 = work[6:9]
    jwork = work[9:]
    jet_normalize_into(fj, b3, jwork)
    desired_rotation_jet_cols_into(b3, yaw, b1, b2, jwork)
    rotation_jet_omega_cols_into(b1, b2, b3, Omd, Omd_dot, jwork)
    for i in range(3):
        Rd[i, 0] = b1[0, i]
        Rd[i, 1] = b2[0, i]
        Rd[i, 2] = b3[0, i]
