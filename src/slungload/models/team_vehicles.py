"""The vehicles of a team (issue 20): what each one's input does to it.

A team's state is ``(r_Q1..n, v_Q1..n, r_L, v_L)`` followed by the vehicles' own states;
a vehicle model gives, from the state and its held input, each vehicle's external force
but its cable (gravity included) and the derivative of its own states. Two models:

- :class:`PointMasses`: the input is each vehicle's thrust vector (N), the slow model's
  (Sec. 4.4) for a team; no states of their own;
- :class:`DesignQuadrotors`: the input is each vehicle's four rotor speeds (rad/s), eq. 1
  gives its thrust along its body axis and its torque, and its attitude obeys eq. 3 and
  Euler's equation (the design model of one vehicle, :mod:`slungload.models.design`,
  for each): 12 states per vehicle, ``R`` (row-major) and ``Ω``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from slungload.models import layout as ly
from slungload.models.design import rotor_wrench

E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PointMasses:
    """Vehicles whose input is their thrust vector (N), shape (n, 3)."""

    n_inputs: int = 3

    def n_states(self, n: int) -> int:
        """Own states per team of ``n``: none."""
        return 0

    def forces(self, y: np.ndarray, u: np.ndarray, mQ: np.ndarray, g: float) -> np.ndarray:
        """External forces but the cables (N), shape (n, 3): thrust and gravity."""
        return u - (mQ * g)[:, None] * E3

    def rates(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Derivatives of the own states: none."""
        return np.zeros(0)


@dataclass(frozen=True)
class DesignQuadrotors:
    """Quadrotors of the design model (eqs. 1-3), their input the rotor speeds (rad/s).

    Attributes
    ----------
    P : numpy.ndarray
        The design model's parameters (layout ``P_*``: inertia, arm, c_T, c_D), shared by
        the vehicles (``models.design.physical_parameters``).
    """

    P: np.ndarray
    n_inputs: int = 4

    def n_states(self, n: int) -> int:
        """Own states per team of ``n``: ``R`` (9) and ``Ω`` (3) each."""
        return 12 * n

    def _attitude(self, y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        a = y[6 * n + 6 :]
        return a[: 9 * n].reshape(n, 3, 3), a[9 * n :].reshape(n, 3)

    def wrenches(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each vehicle's thrust (N, shape (n,)) and torque (N m, shape (n, 3)) from its
        rotor speeds (eq. 1). The input is held over a period, so the last one is kept:
        the right-hand side and the guards ask for it at every stage."""
        key = u.tobytes()
        if getattr(self, "_key", None) != key:
            w = [rotor_wrench(np.ascontiguousarray(u[i]), self.P) for i in range(u.shape[0])]
            U = np.array([x[0] for x in w])
            tau = np.array([x[1] for x in w])
            object.__setattr__(self, "_key", key)  # (a cache, not a field: frozen)
            object.__setattr__(self, "_val", (U, tau))
        return self._val

    def forces(self, y: np.ndarray, u: np.ndarray, mQ: np.ndarray, g: float) -> np.ndarray:
        """External forces but the cables (N), shape (n, 3): ``U R e_3 - m_Q g e_3``."""
        n = mQ.size
        R, _ = self._attitude(y, n)
        U, _ = self.wrenches(u)
        return U[:, None] * R[:, :, 2] - (mQ * g)[:, None] * E3

    def rates(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``Ṙ = R Ω̂`` (eq. 3) and ``J Ω̇ = τ - Ω × J Ω``, stacked as the states."""
        n = u.shape[0]
        _, tau = self.wrenches(u)
        out = np.empty(12 * n)
        _attitude_rates(y[6 * n + 6 :], self.P[ly.P_JXX : ly.P_JXX + 3], tau, out)
        return out


@numba.njit(cache=True)
def _attitude_rates(a, J, tau, out):
    """:meth:`DesignQuadrotors.rates` compiled: ``a`` holds every ``R`` (row-major) then
    every ``Ω``; writes ``Ṙ = R Ω̂`` and ``Ω̇ = J⁻¹ (τ - Ω × J Ω)`` in the same layout."""
    n = tau.shape[0]
    for i in range(n):
        r = 9 * i
        o = 9 * n + 3 * i
        w0, w1, w2 = a[o], a[o + 1], a[o + 2]
        for row in range(3):
            R0, R1, R2 = a[r + 3 * row], a[r + 3 * row + 1], a[r + 3 * row + 2]
            # (R Ω̂)[row] = [R1 w2 - R2 w1, R2 w0 - R0 w2, R0 w1 - R1 w0]
            out[r + 3 * row] = R1 * w2 - R2 * w1
            out[r + 3 * row + 1] = R2 * w0 - R0 * w2
            out[r + 3 * row + 2] = R0 * w1 - R1 * w0
        j0, j1, j2 = J[0] * w0, J[1] * w1, J[2] * w2
        out[o] = (tau[i, 0] - (w1 * j2 - w2 * j1)) / J[0]
        out[o + 1] = (tau[i, 1] - (w2 * j0 - w0 * j2)) / J[1]
        out[o + 2] = (tau[i, 2] - (w0 * j1 - w1 * j0)) / J[2]


def rotor_fault(
    commands: Callable[[float, np.ndarray], np.ndarray],
    vehicle: int,
    rotor: int,
    thrust_loss: float,
    time: float,
) -> Callable[[float, np.ndarray], np.ndarray]:
    """The rotor speeds that reach the vehicles when one rotor degrades at ``time`` (s).

    Rotor ``rotor`` (1..4, eq. 1's order) of vehicle ``vehicle`` (from 0) loses
    ``thrust_loss`` (0..1) of its thrust and of its drag torque, as the single vehicle's
    ``[fault]`` (``models.design``): both go as ``ω²`` in eq. 1, so the loss is the rotor
    turning at ``ω √(1 - thrust_loss)``. The controller is not told.

    Parameters
    ----------
    commands : callable
        The controller, ``commands(t, y) -> w`` (rad/s, shape (n, 4)).
    vehicle : int
        Which vehicle (0-based).
    rotor : int
        Which rotor, 1 to 4.
    thrust_loss : float
        Fraction lost, in [0, 1].
    time : float
        When the fault occurs (s), >= 0.

    Returns
    -------
    callable
        ``(t, y) -> w`` with the degraded rotor's speed scaled from ``time`` on.

    Raises
    ------
    ValueError
        If a field is out of its range.
    """
    if not (isinstance(rotor, int) and 1 <= rotor <= 4):
        raise ValueError(f"rotor: must be 1, 2, 3 or 4 (got {rotor!r})")
    if not (isinstance(vehicle, int) and vehicle >= 0):
        raise ValueError(f"vehicle: must be a vehicle's index, from 0 (got {vehicle!r})")
    if not 0.0 <= thrust_loss <= 1.0:
        raise ValueError(f"thrust_loss: must be in [0, 1] (got {thrust_loss!r})")
    if not (np.isfinite(time) and time >= 0.0):
        raise ValueError(f"time: must be finite and >= 0 s (got {time!r})")
    scale = float(np.sqrt(1.0 - thrust_loss))

    def degraded(t: float, y: np.ndarray) -> np.ndarray:
        w = np.array(commands(t, y), dtype=float)
        if vehicle >= w.shape[0]:
            raise ValueError(f"vehicle: the team has {w.shape[0]} vehicles (got {vehicle})")
        if t >= time:
            w[vehicle, rotor - 1] *= scale
        return w

    return degraded
