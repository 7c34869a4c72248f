"""Geometry on S2 and SO(3): hat/vee maps and the configuration errors of the paper.

Conventions (paper, Sec. 2 and 4.3; see also ``shared/spec/paper-notes.md``):

* ``hat(x) @ y == cross(x, y)`` and ``vee`` is its inverse.
* ``R`` maps body to inertial coordinates; ``R e3`` is the thrust direction ``q_z``.
* Rotation errors use the attitude error function ``psi_R = 1/2 tr(I - R_d^T R)``
  (Sec. 4.3) with ``e_R`` and ``e_Omega`` of eq. (36).
* Cable-direction errors on S2 use ``psi_L = 1 - q_d . q`` (eq. 22) with ``e_q`` and
  ``e_omega`` of eq. (24).

Every function is ``numba.njit(cache=True)`` and takes/returns plain float64 arrays so
that other compiled code (controllers, models) can call it without Python objects.
All quantities are dimensionless except angular velocities (rad/s) and angles (rad).
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from slungload._jit import njit_noalloc

__all__ = [
    "hat",
    "vee",
    "cross",
    "dot3",
    "norm3",
    "psi_R",
    "e_R",
    "e_Omega",
    "e_R_dot",
    "psi_L",
    "e_q",
    "e_omega",
    "desired_rotation",
    "rotation_error_angle",
    "fma",
    "rot_apply_t",
    "rot_apply_transpose_t",
    "cross_into",
    "tmul_entry",
    "skew_vee_tmul_into",
    "e_R_into",
    "e_Omega_into",
    "e_R_dot_into",
    "desired_rotation_into",
]


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's fused multiply-add; no fast-math involved)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d, d, d])
        return builder.call(fn, args)

    return sig, codegen


@njit_noalloc(python=True)
def fma(a: float, b: float, c: float) -> float:
    """``a * b + c`` with a single rounding (exact, the same on every machine)."""
    return _fma(float(a), float(b), float(c))


@njit_noalloc(python=True)
def rot_apply_t(x: np.ndarray, k: int, v0: float, v1: float, v2: float):
    """``R v`` for ``R`` stored row-major in ``x[k : k + 9]``, as a 3-tuple.

    Summed as ``fma(R_i2, v2, fma(R_i0, v0, R_i1 v1))``: the order of the BLAS kernel
    (OpenBLAS dgemv, x86-64) that evaluated ``R @ v`` before, so the models' results are
    unchanged; with exactly rounded fused operations they no longer depend on the machine.
    """
    return (
        fma(x[k + 2], v2, fma(x[k], v0, x[k + 1] * v1)),
        fma(x[k + 5], v2, fma(x[k + 3], v0, x[k + 4] * v1)),
        fma(x[k + 8], v2, fma(x[k + 6], v0, x[k + 7] * v1)),
    )


@njit_noalloc(python=True)
def rot_apply_transpose_t(x: np.ndarray, k: int, v0: float, v1: float, v2: float):
    """``Rᵀ v`` for ``R`` stored row-major in ``x[k : k + 9]``, as a 3-tuple.

    Summed as ``fma(R_2i, v2, fma(R_1i, v1, R_0i v0))``, the order of the BLAS kernel
    that evaluated ``R.T @ v`` before (see :func:`rot_apply_t`).
    """
    return (
        fma(x[k + 6], v2, fma(x[k + 3], v1, x[k] * v0)),
        fma(x[k + 7], v2, fma(x[k + 4], v1, x[k + 1] * v0)),
        fma(x[k + 8], v2, fma(x[k + 5], v1, x[k + 2] * v0)),
    )


@numba.njit(cache=True)
def hat(x: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix of a 3-vector, so that ``hat(x) @ y == x x y``.

    Args:
        x: shape (3,), any units.

    Returns:
        shape (3, 3) skew-symmetric matrix.
    """
    M = np.zeros((3, 3))
    M[0, 1] = -x[2]
    M[0, 2] = x[1]
    M[1, 0] = x[2]
    M[1, 2] = -x[0]
    M[2, 0] = -x[1]
    M[2, 1] = x[0]
    return M


@numba.njit(cache=True)
def vee(M: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat`: reads ``[M[2,1], M[0,2], M[1,0]]``.

    Only these three entries are read, so for a matrix that is not exactly skew the
    result is not its skew part; callers that need robustness should pass
    ``0.5 * (M - M.T)``.

    Args:
        M: shape (3, 3).

    Returns:
        shape (3,).
    """
    v = np.empty(3)
    v[0] = M[2, 1]
    v[1] = M[0, 2]
    v[2] = M[1, 0]
    return v


@numba.njit(cache=True)
def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (written out: np.cross is slow in numba)."""
    c = np.empty(3)
    cross_into(a, b, c)
    return c


@njit_noalloc
def cross_into(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> None:
    """:func:`cross` written into ``c`` (3,), which must not be ``a`` or ``b``."""
    c[0] = a[1] * b[2] - a[2] * b[1]
    c[1] = a[2] * b[0] - a[0] * b[2]
    c[2] = a[0] * b[1] - a[1] * b[0]


@njit_noalloc(python=True)
def dot3(a: np.ndarray, b: np.ndarray) -> float:
    """Dot product of two 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit_noalloc(python=True)
def norm3(a: np.ndarray) -> float:
    """Euclidean norm of a 3-vector."""
    return np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit_noalloc(python=True)
def psi_R(R: np.ndarray, Rd: np.ndarray) -> float:
    """Attitude error function ``psi_R = 1/2 tr(I - R_d^T R)`` (Sec. 4.3), in [0, 2].

    Equals ``1 - cos(theta)`` where theta (rad) is the angle of ``R_d^T R``.

    Args:
        R: current attitude, shape (3, 3), body to inertial.
        Rd: desired attitude, shape (3, 3).
    """
    # tr(Rd^T R) = sum_ij Rd_ij R_ij: avoids forming the product.
    tr = 0.0
    for i in range(3):
        for j in range(3):
            tr += Rd[i, j] * R[i, j]
    return 0.5 * (3.0 - tr)


@numba.njit(cache=True)
def e_R(R: np.ndarray, Rd: np.ndarray) -> np.ndarray:
    """Attitude error vector ``e_R = 1/2 (R_d^T R - R^T R_d)^vee`` (eq. 36).

    Equals ``sin(theta) n`` for ``R_d^T R = exp(hat(theta n))``; dimensionless.
    """
    out = np.empty(3)
    e_R_into(R, Rd, out)
    return out


@njit_noalloc
def e_R_into(R: np.ndarray, Rd: np.ndarray, out: np.ndarray) -> None:
    """:func:`e_R` written into ``out`` (3,), without temporaries: the entries of
    ``M = R_dᵀ R`` that the skew part needs are summed directly."""
    # (M - M^T)/2 is exactly skew, so its vee is well defined.
    skew_vee_tmul_into(Rd, R, out)


@njit_noalloc
def skew_vee_tmul_into(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """``skew_vee(Aᵀ B)`` written into ``out`` (3,), for 3x3 ``A``, ``B``."""
    for c in range(3):
        # vee reads (2, 1), (0, 2), (1, 0)
        i = (c + 2) % 3
        j = (c + 1) % 3
        out[c] = 0.5 * (tmul_entry(A, B, i, j) - tmul_entry(A, B, j, i))


@njit_noalloc
def tmul_entry(A: np.ndarray, B: np.ndarray, i: int, j: int) -> float:
    """Entry ``(i, j)`` of ``Aᵀ B`` for 3x3 ``A``, ``B`` (no product formed).

    Call it with loop indices: numba compiles a separate copy for every pair of
    literal constants."""
    return A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]


@numba.njit(cache=True)
def skew_vee(M: np.ndarray) -> np.ndarray:
    """``vee`` of the skew part ``(M - Mᵀ)/2``: robust against round-off in matrices that
    are skew in exact arithmetic."""
    v = np.empty(3)
    v[0] = 0.5 * (M[2, 1] - M[1, 2])
    v[1] = 0.5 * (M[0, 2] - M[2, 0])
    v[2] = 0.5 * (M[1, 0] - M[0, 1])
    return v


@numba.njit(cache=True)
def e_Omega(R: np.ndarray, Rd: np.ndarray, Omega: np.ndarray, Omega_d: np.ndarray) -> np.ndarray:
    """Angular-velocity error ``e_Omega = Omega - R^T R_d Omega_d`` (eq. 36), rad/s.

    Args:
        R, Rd: current and desired attitudes, shape (3, 3).
        Omega: body angular velocity of ``R`` (rad/s, body frame), shape (3,).
        Omega_d: body angular velocity of ``R_d`` (rad/s, desired body frame), shape (3,).
    """
    out = np.empty(3)
    e_Omega_into(R, Rd, Omega, Omega_d, out)
    return out


@njit_noalloc
def e_Omega_into(
    R: np.ndarray, Rd: np.ndarray, Omega: np.ndarray, Omega_d: np.ndarray, out: np.ndarray
) -> None:
    """:func:`e_Omega` written into ``out`` (3,), rad/s."""
    # Omega_d is expressed in the desired body frame; R^T Rd maps it into the body frame.
    w0 = Rd[0, 0] * Omega_d[0] + Rd[0, 1] * Omega_d[1] + Rd[0, 2] * Omega_d[2]
    w1 = Rd[1, 0] * Omega_d[0] + Rd[1, 1] * Omega_d[1] + Rd[1, 2] * Omega_d[2]
    w2 = Rd[2, 0] * Omega_d[0] + Rd[2, 1] * Omega_d[1] + Rd[2, 2] * Omega_d[2]
    for i in range(3):
        out[i] = Omega[i] - (R[0, i] * w0 + R[1, i] * w1 + R[2, i] * w2)


@numba.njit(cache=True)
def e_R_dot(R: np.ndarray, Rd: np.ndarray, eOmega: np.ndarray) -> np.ndarray:
    """Time derivative of :func:`e_R`: ``1/2 (tr(R^T R_d) I - R^T R_d) e_Omega`` (1/s).

    Used in the backstepping law (eq. 38, see paper-notes for the sign correction).
    """
    out = np.empty(3)
    e_R_dot_into(R, Rd, eOmega, out)
    return out


@njit_noalloc
def e_R_dot_into(R: np.ndarray, Rd: np.ndarray, eOmega: np.ndarray, out: np.ndarray) -> None:
    """:func:`e_R_dot` written into ``out`` (3,), 1/s; ``M = Rᵀ R_d`` entry by entry."""
    tr = 0.0
    for i in range(3):
        tr += tmul_entry(R, Rd, i, i)
    for i in range(3):
        Me = 0.0
        for j in range(3):
            Me += tmul_entry(R, Rd, i, j) * eOmega[j]
        out[i] = 0.5 * (tr * eOmega[i] - Me)


@njit_noalloc(python=True)
def psi_L(q: np.ndarray, qd: np.ndarray) -> float:
    """Cable-direction error function ``psi_L = 1 - q_d . q`` (eq. 22), in [0, 2].

    Args:
        q: current unit cable direction (load to quadrotor), shape (3,).
        qd: desired unit cable direction, shape (3,).
    """
    return 1.0 - dot3(qd, q)


@numba.njit(cache=True)
def e_q(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Direction error vector ``e_q = q x (q x q_d)`` (eq. 24); ``|e_q|^2 = psi_L(2-psi_L)``."""
    return cross(q, cross(q, qd))


@numba.njit(cache=True)
def e_omega(q: np.ndarray, omega: np.ndarray, omega_d: np.ndarray) -> np.ndarray:
    """Angular-velocity error on S2 ``e_omega = (omega - omega_d) x q`` (eq. 24), rad/s.

    With ``qdot = omega x q`` and ``qd_dot = omega_d x q_d`` this gives
    ``d/dt psi_L = e_q . e_omega`` (eq. 23).
    """
    return cross(omega - omega_d, q)


@numba.njit(cache=True)
def desired_rotation(b3: np.ndarray, yaw: float) -> np.ndarray:
    """Desired attitude from thrust direction and yaw, eqs. (34)-(35).

    ``q_c = [-sin(yaw), cos(yaw), 0]``, ``b1 = q_c x b3 / |q_c x b3|`` and
    ``R_d = [b1, b3 x b1, b3]`` (columns).

    Args:
        b3: desired unit thrust direction ``q_z^d``, shape (3,). Must not be parallel
            to ``q_c`` (a singularity of eq. 34).
        yaw: desired yaw angle (rad).

    Returns:
        shape (3, 3) proper rotation matrix.
    """
    Rd = np.empty((3, 3))
    desired_rotation_into(b3, yaw, Rd)
    return Rd


@njit_noalloc
def desired_rotation_into(b3: np.ndarray, yaw: float, Rd: np.ndarray) -> None:
    """:func:`desired_rotation` written into ``Rd`` (3, 3), eqs. (34)-(35)."""
    qc0 = -np.sin(yaw)
    qc1 = np.cos(yaw)
    # c = q_c x b3; q_c has no z component
    c0 = qc1 * b3[2]
    c1 = -(qc0 * b3[2])
    c2 = qc0 * b3[1] - qc1 * b3[0]
    n = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    if n < 1e-12:
        raise ValueError("desired_rotation: b3 is parallel to q_c (eq. 34 is singular)")
    b10 = c0 / n
    b11 = c1 / n
    b12 = c2 / n
    Rd[0, 0] = b10
    Rd[1, 0] = b11
    Rd[2, 0] = b12
    Rd[0, 1] = b3[1] * b12 - b3[2] * b11
    Rd[1, 1] = b3[2] * b10 - b3[0] * b12
    Rd[2, 1] = b3[0] * b11 - b3[1] * b10
    for i in range(3):
        Rd[i, 2] = b3[i]


@numba.njit(cache=True)
def rotation_error_angle(R: np.ndarray, Rd: np.ndarray) -> float:
    """Angle (rad, in [0, pi]) of the relative rotation ``R_d^T R``, for reports.

    Uses ``atan2(|e_R|, cos)`` instead of ``arccos`` so small angles keep full precision.
    """
    c = 1.0 - psi_R(R, Rd)  # cos(theta)
    s = norm3(e_R(R, Rd))  # sin(theta) >= 0
    return np.arctan2(s, c)
