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

from slungload.geometry import hat, skew_vee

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
]


@numba.njit(cache=True)
def jet_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of two scalar jets (truncated Cauchy product): ``c_k = sum_j a_j b_{k-j}``."""
    n = a.shape[0]
    c = np.zeros(n)
    for k in range(n):
        s = 0.0
        for j in range(k + 1):
            s += a[j] * b[k - j]
        c[k] = s
    return c


@numba.njit(cache=True)
def jet_div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quotient ``a / b`` of scalar jets; requires ``b[0] != 0``.

    Solves ``b * c = a`` order by order: ``c_k = (a_k - sum_{j=1..k} b_j c_{k-j}) / b_0``.
    """
    n = a.shape[0]
    c = np.zeros(n)
    for k in range(n):
        s = a[k]
        for j in range(1, k + 1):
            s -= b[j] * c[k - j]
        c[k] = s / b[0]
    return c


@numba.njit(cache=True)
def jet_sqrt(a: np.ndarray) -> np.ndarray:
    """Square root of a scalar jet; requires ``a[0] > 0``.

    Solves ``s * s = a`` order by order: ``s_k = (a_k - sum_{j=1..k-1} s_j s_{k-j}) / (2 s_0)``.
    """
    n = a.shape[0]
    s = np.zeros(n)
    s[0] = np.sqrt(a[0])
    for k in range(1, n):
        acc = a[k]
        for j in range(1, k):
            acc -= s[j] * s[k - j]
        s[k] = acc / (2.0 * s[0])
    return s


@numba.njit(cache=True)
def jet_dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot product of two vector jets (shape (K+1, 3)); returns a scalar jet (K+1,)."""
    n = u.shape[0]
    c = np.zeros(n)
    for k in range(n):
        s = 0.0
        for j in range(k + 1):
            for i in range(3):
                s += u[j, i] * v[k - j, i]
        c[k] = s
    return c


@numba.njit(cache=True)
def jet_cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product of two vector jets (shape (K+1, 3)); returns a vector jet."""
    n = u.shape[0]
    c = np.zeros((n, 3))
    for k in range(n):
        for j in range(k + 1):
            a = u[j]
            b = v[k - j]
            c[k, 0] += a[1] * b[2] - a[2] * b[1]
            c[k, 1] += a[2] * b[0] - a[0] * b[2]
            c[k, 2] += a[0] * b[1] - a[1] * b[0]
    return c


@numba.njit(cache=True)
def jet_scale(s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Scalar jet ``s`` (K+1,) times vector jet ``u`` (K+1, 3)."""
    n = u.shape[0]
    c = np.zeros((n, 3))
    for k in range(n):
        for j in range(k + 1):
            for i in range(3):
                c[k, i] += s[j] * u[k - j, i]
    return c


@numba.njit(cache=True)
def jet_normalize(u: np.ndarray) -> np.ndarray:
    """Unit vector jet ``u / |u|`` (eqs. 20, 31, 32, 34 all normalise); requires ``u[0] != 0``."""
    n = u.shape[0]
    nrm = jet_sqrt(jet_dot(u, u))
    one = np.zeros(n)
    one[0] = 1.0
    # 1/|u| as a jet, then one Cauchy product per component.
    return jet_scale(jet_div(one, nrm), u)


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
    Omega = skew_vee(R0.T @ R1)
    W = hat(Omega)
    # hat(Omega)^2 is symmetric, so after taking the skew part it only matters in exact
    # arithmetic; it is subtracted so the argument is skew as in the formula above.
    Omega_dot = skew_vee(2.0 * (R0.T @ R2) - W @ W)
    return Omega, Omega_dot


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
    qc = np.zeros((n, 3))
    qc[0, 0] = -np.sin(yaw)
    qc[0, 1] = np.cos(yaw)
    b1 = jet_normalize(jet_cross(qc, b3_jet))
    b2 = jet_cross(b3_jet, b1)
    out = np.empty((n, 3, 3))
    for k in range(n):
        for i in range(3):
            out[k, i, 0] = b1[k, i]
            out[k, i, 1] = b2[k, i]
            out[k, i, 2] = b3_jet[k, i]
    return out
