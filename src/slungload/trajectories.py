"""Minimum-derivative polynomial paths (paper Sec. 3, eqs. 11-16).

Minimising ``int_0^T |d^n x / dt^n|^2 dt`` with ``x`` and its derivatives ``1..n-1``
fixed at both ends gives, by Euler-Lagrange, ``d^(2n) x / dt^(2n) = 0``: a polynomial of
degree ``2n - 1`` whose ``2n`` coefficients per axis are fixed by the ``2n`` boundary
conditions.

* ``n = 4``: 7th-order minimum-snap quadrotor path for the pull phase (eqs. 11-13).
* ``n = 6``: 11th-order minimum 6th-derivative load path for transport (eqs. 14-16).

Coefficients are stored in normalised time ``s = t / T`` in ``[0, 1]`` (shape (3, 2n),
column ``i`` multiplies ``s^i``) so that the boundary-value system and the evaluation
stay well conditioned for long durations. Positions are in m, time in s, the k-th
derivative in m/s^k.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.polynomial import polynomial as P

from slungload._jit import njit_noalloc

__all__ = [
    "min_derivative_coefficients",
    "evaluate",
    "evaluate_into",
    "derivative_cost",
    "MinDerivativePath",
]


@numba.njit(cache=True)
def min_derivative_coefficients(
    p0: np.ndarray,
    pf: np.ndarray,
    order: int,
    duration: float,
    d0: np.ndarray,
    df: np.ndarray,
) -> np.ndarray:
    """Coefficients of the minimum-``order``-derivative path (eqs. 11-16), normalised time.

    Args:
        p0: start position (m), shape (3,).
        pf: end position (m), shape (3,).
        order: derivative ``n`` whose squared norm is minimised (4: snap, 6: eq. 14).
        duration: ``T = t_f - t_0`` (s), > 0.
        d0: derivatives ``1..n-1`` at the start, shape (n-1, 3), m/s^k (zeros for the
            paper's rest-to-rest paths, eqs. 13 and 16).
        df: derivatives ``1..n-1`` at the end, shape (n-1, 3), m/s^k.

    Returns:
        shape (3, 2n); entry ``[a, i]`` is the coefficient of ``s^i`` for axis ``a``,
        ``s = t / T``.
    """
    n = order
    coeffs = np.zeros((3, 2 * n))
    min_derivative_coefficients_into(
        p0, pf, n, duration, d0, df, coeffs,
        np.zeros((n, n)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)),
    )  # fmt: skip
    return coeffs


@njit_noalloc
def min_derivative_coefficients_into(p0, pf, order, duration, d0, df, coeffs, A, rhs, start, end):
    """:func:`min_derivative_coefficients` written into ``coeffs`` (3, 2n), with its
    scratch given: ``A`` (n, n), ``rhs``, ``start`` and ``end`` (n, 3) each; ``d0`` and
    ``df`` need rows ``0..n-2`` only."""
    n = order
    m = 2 * n
    for a in range(3):
        for i in range(m):
            coeffs[a, i] = 0.0
    for k in range(n):
        for a in range(3):
            rhs[k, a] = 0.0
        for j in range(n):
            A[k, j] = 0.0
    # d^k x/ds^k = T^k d^k x/dt^k.
    Tk = 1.0
    # At s = 0 the system is diagonal: c_k = x^(k)(0) / k!  (solved directly, no
    # need to put these rows into the linear solve).
    for a in range(3):
        start[0, a] = p0[a]
        end[0, a] = pf[a]
    for k in range(1, n):
        Tk *= duration
        for a in range(3):
            start[k, a] = d0[k - 1, a] * Tk
            end[k, a] = df[k - 1, a] * Tk
    fact = 1.0
    for k in range(n):
        if k > 0:
            fact *= k
        for a in range(3):
            coeffs[a, k] = start[k, a] / fact
    # At s = 1: sum_i C(i, k) c_i = x^(k)(1) / k!  (rows divided by k! to keep the
    # entries binomial coefficients, which conditions the system better).
    fact = 1.0
    for k in range(n):
        if k > 0:
            fact *= k
        for a in range(3):
            rhs[k, a] = end[k, a] / fact
        for i in range(m):
            if i < k:
                continue
            b = _binom(i, k)
            if i < n:
                for a in range(3):
                    rhs[k, a] -= b * coeffs[a, i]
            else:
                A[k, i - n] = b
    _solve_in_place(A, rhs)
    for j in range(n):
        for a in range(3):
            coeffs[a, n + j] = rhs[j, a]


@njit_noalloc(python=True)
def _solve_in_place(A: np.ndarray, B: np.ndarray) -> None:
    """Solve ``A X = B`` (n x n, n x 3) by Gaussian elimination with partial pivoting;
    ``B`` receives ``X`` and ``A`` is overwritten.

    Written out rather than ``np.linalg.solve``: the systems are at most 6 x 6, and
    numba's LAPACK binding costs seconds of compilation for no speed here.
    """
    n = A.shape[0]
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0:
            raise ValueError("min_derivative_coefficients: singular boundary system")
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            for j in range(B.shape[1]):
                B[c, j], B[p, j] = B[p, j], B[c, j]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            if f != 0.0:
                for j in range(c, n):
                    A[r, j] -= f * A[c, j]
                for j in range(B.shape[1]):
                    B[r, j] -= f * B[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(B.shape[1]):
            acc = B[c, j]
            for k in range(c + 1, n):
                acc -= A[c, k] * B[k, j]
            B[c, j] = acc / A[c, c]


@njit_noalloc
def _binom(i: int, k: int) -> float:
    # Binomial coefficient as float (exact for the small sizes used here).
    r = 1.0
    for j in range(k):
        r = r * (i - j) / (j + 1)
    return r


@numba.njit(cache=True)
def evaluate(coeffs: np.ndarray, duration: float, t: float, n_derivatives: int) -> np.ndarray:
    """Position and derivatives ``1..n_derivatives`` of a path at time ``t``.

    Args:
        coeffs: normalised-time coefficients, shape (3, N) (from
            :func:`min_derivative_coefficients`, or any polynomial in ``s = t/T``).
        duration: ``T`` (s).
        t: time since the path start (s). Outside ``[0, T]`` the path holds its end
            point: the start (t < 0) or end (t > T) position with zero derivatives.
        n_derivatives: number of derivatives to return.

    Returns:
        shape (n_derivatives + 1, 3); row ``k`` is ``d^k x / dt^k`` in m/s^k.
    """
    out = np.zeros((n_derivatives + 1, 3))
    evaluate_into(coeffs, duration, t, n_derivatives, out)
    return out


@njit_noalloc(python=True)
def evaluate_into(
    coeffs: np.ndarray, duration: float, t: float, n_derivatives: int, out: np.ndarray
) -> None:
    """:func:`evaluate` written into ``out`` (at least ``n_derivatives + 1`` rows of 3).

    Differentiating ``k`` times maps coefficient ``m`` of ``s^m`` to
    ``m (m-1) ... (m-k+1) c_m`` at ``s^(m-k)``; these are built up one factor per order
    while Horner runs over ``m`` from the top, so all orders come out of one pass
    without a copy of the coefficients (the products are formed in the same order as
    by repeated differentiation in place). The three axes advance together: their
    chains of products and of Horner steps are independent, and interleaved the CPU
    overlaps them (about a third faster than axis by axis, with the same arithmetic).
    """
    nc = coeffs.shape[1]
    hold = False
    s = t / duration
    if s < 0.0:
        s = 0.0
        hold = True
    elif s > 1.0:
        s = 1.0
        hold = True
    nd = 0 if hold else n_derivatives  # outside [0, T] the path is at rest
    for k in range(n_derivatives + 1):
        out[k, 0] = 0.0
        out[k, 1] = 0.0
        out[k, 2] = 0.0
    for m in range(nc - 1, -1, -1):
        v0 = coeffs[0, m]
        v1 = coeffs[1, m]
        v2 = coeffs[2, m]
        out[0, 0] = out[0, 0] * s + v0
        out[0, 1] = out[0, 1] * s + v1
        out[0, 2] = out[0, 2] * s + v2
        for k in range(1, min(nd, m) + 1):
            f = m - k + 1  # (k-1)-th coefficient times f: the k-th one, at s^(m-k)
            v0 = f * v0
            v1 = f * v1
            v2 = f * v2
            out[k, 0] = out[k, 0] * s + v0
            out[k, 1] = out[k, 1] * s + v1
            out[k, 2] = out[k, 2] * s + v2
    scale = 1.0  # 1 / T^k: d/dt = (1/T) d/ds
    for k in range(1, nd + 1):
        scale /= duration
        for a in range(3):
            out[k, a] = out[k, a] * scale


@njit_noalloc
def evaluate_position_t(coeffs: np.ndarray, duration: float, t: float):
    """The position row of :func:`evaluate_into` (same arithmetic) as a 3-tuple."""
    nc = coeffs.shape[1]
    s = t / duration
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    p0 = 0.0
    p1 = 0.0
    p2 = 0.0
    for m in range(nc - 1, -1, -1):
        p0 = p0 * s + coeffs[0, m]
        p1 = p1 * s + coeffs[1, m]
        p2 = p2 * s + coeffs[2, m]
    return p0, p1, p2


def derivative_cost(coefficients: np.ndarray, order: int, duration: float) -> float:
    """Exact ``int_0^T |d^n x/dt^n|^2 dt`` (eqs. 11 and 14) for normalised-time coefficients.

    With ``s = t/T``: ``x^(n)(t) = p^(n)(s) / T^n`` and ``dt = T ds``, so the cost is
    ``T^(1-2n) int_0^1 |p^(n)(s)|^2 ds``, computed by polynomial algebra (no quadrature).

    Parameters
    ----------
    coefficients : numpy.ndarray
        Shape (3, N), coefficient (m) of ``s^i`` in column ``i``.
    order : int
        ``n``, the order of the derivative.
    duration : float
        ``T`` (s).

    Returns
    -------
    float
        The cost in m^2 / s^(2n-1).
    """
    coefficients = np.asarray(coefficients, dtype=float)
    total = 0.0
    for row in coefficients:
        d = P.polyder(row, order) if row.size > order else np.zeros(1)
        integral = P.polyint(P.polymul(d, d))
        total += float(P.polyval(1.0, integral) - P.polyval(0.0, integral))
    return total * duration ** (1 - 2 * order)


@dataclass(frozen=True)
class MinDerivativePath:
    """A minimum-``order``-derivative path between two points (paper Sec. 3).

    Attributes:
        start: start position (m), shape (3,).
        end: end position (m), shape (3,).
        order: minimised derivative ``n`` (>= 1); the polynomial has degree ``2n-1``.
            ``4`` gives the 7th-order pull path (eqs. 11-13), ``6`` the 11th-order
            transport path (eqs. 14-16).
        duration: ``T`` (s), > 0.
        start_derivatives: derivatives ``1..n-1`` at the start, shape (n-1, 3), m/s^k;
            ``None`` means zero (rest).
        end_derivatives: same at the end.
        coefficients: normalised-time coefficients, shape (3, 2n) (computed).
    """

    start: np.ndarray
    end: np.ndarray
    order: int
    duration: float
    start_derivatives: np.ndarray | None = None
    end_derivatives: np.ndarray | None = None
    coefficients: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if int(self.order) != self.order or self.order < 1:
            raise ValueError(f"order must be an integer >= 1, got {self.order!r}")
        if not np.isfinite(self.duration) or self.duration <= 0:
            raise ValueError(f"duration must be finite and > 0 (s), got {self.duration!r}")
        n = int(self.order)
        start = np.asarray(self.start, dtype=float).reshape(3)
        end = np.asarray(self.end, dtype=float).reshape(3)
        d0 = self._derivs(self.start_derivatives, n, "start_derivatives")
        df = self._derivs(self.end_derivatives, n, "end_derivatives")
        # Frozen dataclass: store normalised copies via object.__setattr__.
        object.__setattr__(self, "order", n)
        object.__setattr__(self, "duration", float(self.duration))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(self, "start_derivatives", d0)
        object.__setattr__(self, "end_derivatives", df)
        coeffs = min_derivative_coefficients(start, end, n, float(self.duration), d0, df)
        object.__setattr__(self, "coefficients", coeffs)

    @staticmethod
    def _derivs(d: np.ndarray | None, n: int, name: str) -> np.ndarray:
        if d is None:
            return np.zeros((n - 1, 3))
        arr = np.asarray(d, dtype=float)
        if arr.shape != (n - 1, 3):
            raise ValueError(f"{name} must have shape ({n - 1}, 3), got {arr.shape}")
        return np.ascontiguousarray(arr)

    def __call__(self, t: float | np.ndarray, n_derivatives: int = 0) -> np.ndarray:
        """Position and derivatives ``0..n_derivatives`` at time(s) ``t`` (s from start).

        Returns an array of shape ``np.shape(t) + (n_derivatives + 1, 3)``; row ``k``
        holds ``d^k x/dt^k`` in m/s^k. Outside ``[0, duration]`` the path holds its end
        point (zero derivatives).
        """
        if n_derivatives < 0:
            raise ValueError(f"n_derivatives must be >= 0, got {n_derivatives}")
        ts = np.asarray(t, dtype=float)
        flat = ts.reshape(-1)
        out = np.empty((flat.size, n_derivatives + 1, 3))
        for i, ti in enumerate(flat):
            out[i] = evaluate(self.coefficients, self.duration, float(ti), int(n_derivatives))
        return out.reshape(ts.shape + (n_derivatives + 1, 3))

    def cost(self) -> float:
        """Exact ``int_0^T |x^(order)|^2 dt`` (eq. 11 or 14), m^2/s^(2n-1)."""
        return derivative_cost(self.coefficients, self.order, self.duration)
