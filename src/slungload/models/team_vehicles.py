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

from dataclasses import dataclass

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

    def forces(self, y: np.ndarray, u: np.ndarray, mQ: np.ndarray, g: float) -> np.ndarray:
        """External forces but the cables (N), shape (n, 3): ``U R e_3 - m_Q g e_3``."""
        n = mQ.size
        R, _ = self._attitude(y, n)
        U = np.array([rotor_wrench(np.ascontiguousarray(u[i]), self.P)[0] for i in range(n)])
        return U[:, None] * R[:, :, 2] - (mQ * g)[:, None] * E3

    def rates(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``Ṙ = R Ω̂`` (eq. 3) and ``J Ω̇ = τ - Ω × J Ω``, stacked as the states."""
        n = u.shape[0]
        R, Om = self._attitude(y, n)
        J = self.P[ly.P_JXX : ly.P_JXX + 3]
        dR = np.empty((n, 3, 3))
        dOm = np.empty((n, 3))
        for i in range(n):
            w = Om[i]
            hat = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
            dR[i] = R[i] @ hat
            tau = rotor_wrench(np.ascontiguousarray(u[i]), self.P)[1]
            dOm[i] = (tau - np.cross(w, J * w)) / J
        return np.concatenate([dR.ravel(), dOm.ravel()])
