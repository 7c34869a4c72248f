"""Baseline: the geometric controller of Sreenath, Lee and Kumar (CDC 2013).

K. Sreenath, T. Lee, V. Kumar, "Geometric control and differential flatness of a
quadrotor UAV with a cable-suspended load", 52nd IEEE CDC, 2013, pp. 2269-2274. Their
load-position controller (taut cable) is a cascade on R³ → S² → SO(3):

* load position (R³): ``A = -k_x e_x - k_v e_v + (m_Q + m_L)(ẍ_L^d + g e3)
  - m_Q L (q̇·q̇) q``, desired cable direction ``q_c = A/|A|``;
* cable direction (S²): ``e_q = q × (q × q_c)``, ``e_ω = q̇ - (q_c × q̇_c) × q``, thrust
  vector ``F = F_n + F_pd + F_ff`` with ``F_n = (A·q) q``, ``F_pd = -k_q e_q - k_ω e_ω``,
  ``F_ff = m_Q L ⟨q, q_c × q̇_c⟩ (q × q̇) + m_Q L (q_c × q̈_c) × q``;
* attitude (SO(3), Lee et al. 2010): ``f = F·R e3``, ``R_c`` from ``b3c = F/|F|`` and the
  yaw (eqs. 34-35 here), ``e_R = ½ (R_cᵀR - RᵀR_c)^∨``, ``e_Ω = Ω - RᵀR_c Ω_c``,
  ``M = -k_R e_R - k_Ω e_Ω + Ω × JΩ - J(Ω̂ RᵀR_c Ω_c - RᵀR_c Ω̇_c)``.

Conventions: the paper writes the cable direction from quadrotor to load with e3
pointing down; here ``q = (r_Q - r_L)/L`` (load to quadrotor) with z up, as in the rest
of slungload, which flips the signs of ``e_q``, ``e_ω``, ``F_pd``, ``F_ff`` and of the
``m_Q L (q̇·q̇) q`` term together, so ``F = F_n - F_pd - F_ff`` of the paper reads
``F_n + F_pd + F_ff`` here (along the cable, ``F·q = (m_Q + m_L)|ẍ_L + g e3| - m_Q L|q̇|²``,
since ``q·q̈ = -|q̇|²``). ``q̇_c``, ``q̈_c``,
``Ω_c`` and ``Ω̇_c`` are those of the flat reference, as the paper's flatness section
suggests (``q = (ẍ_L + g e3)/|ẍ_L + g e3|`` along it). Outside the taut transport
(the pull, and a slack cable in transport) the same attitude law flies Lee's geometric
quadrotor position controller on the package's quadrotor reference.

It flies through the controller interface (:mod:`slungload.controllers.interface`), so
it is at once an example of that interface.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from slungload.controllers.interface import Command, Observation
from slungload.geometry import desired_rotation
from slungload.jets import desired_rotation_jet, jet_normalize, rotation_jet_omega

if TYPE_CHECKING:
    from slungload.config import Mission


@dataclass(frozen=True)
class SLKGains:
    """Gains of the baseline (defaults chosen for the paper's 0.65 kg quadrotor and
    0.1 kg load: load loop ~2.5 rad/s, cable loop ~8 rad/s, attitude ~30 rad/s)."""

    k_x: float = 4.0  #: load position (N/m)
    k_v: float = 3.0  #: load velocity (N s/m)
    k_q: float = 40.0  #: cable direction (N)
    k_w: float = 9.0  #: cable rate (N s)
    k_xQ: float = 5.0  #: quadrotor position, slack cable (N/m)
    k_vQ: float = 3.0  #: quadrotor velocity, slack cable (N s/m)
    k_R: float = 6.0  #: attitude (N m)
    k_W: float = 0.4  #: body rate (N m s)


def _vee(M: np.ndarray) -> np.ndarray:
    return np.array([M[2, 1], M[0, 2], M[1, 0]])


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _taylor(ref: np.ndarray, first: int, order: int) -> np.ndarray:
    """Taylor coefficients ``ref[first + k]/k!``, k = 0..order."""
    out = np.empty((order + 1, 3))
    f = 1.0
    for k in range(order + 1):
        if k > 0:
            f *= k
        out[k] = ref[first + k] / f
    return out


class SreenathLeeKumar:
    """The baseline controller (see the module docstring); ``command(obs)`` per period."""

    def __init__(self, gains: SLKGains | None = None) -> None:
        self.gains = gains or SLKGains()

    def reset(self, mission: Mission) -> None:
        self._yaw = mission.quadrotor.yaw

    # --- attitude (Lee et al. 2010) -----------------------------------------------
    def _attitude(self, obs: Observation, F: np.ndarray, Rc, Oc, Oc_dot) -> Command:
        g = self.gains
        J = np.asarray(obs.mission.quadrotor.inertia)
        R, Om = obs.R, obs.Omega
        RtRc = R.T @ Rc
        eR = 0.5 * _vee(Rc.T @ R - R.T @ Rc)
        eW = Om - RtRc @ Oc
        M = (
            -g.k_R * eR
            - g.k_W * eW
            + np.cross(Om, J * Om)
            - J * (_hat(Om) @ RtRc @ Oc - RtRc @ Oc_dot)
        )
        f = float(F @ R[:, 2])
        return Command(thrust=max(f, 0.0), torque=M)

    def _flat_attitude(self, b3_jet: np.ndarray, yaw: float):
        Rj = desired_rotation_jet(b3_jet, yaw)
        Oc, Oc_dot = rotation_jet_omega(Rj[0], Rj[1], Rj[2])
        return Oc, Oc_dot

    # --- quadrotor position, slack cable (Lee et al. 2010) --------------------------
    def _quadrotor(self, obs: Observation, ref: np.ndarray) -> Command:
        g = self.gains
        m = obs.mission
        mQ, grav = m.quadrotor.mass, m.environment.gravity
        ex = obs.r_Q - ref[0]
        ev = obs.v_Q - ref[1]
        F = -g.k_xQ * ex - g.k_vQ * ev + mQ * (ref[2] + np.array([0.0, 0.0, grav]))
        hj = _taylor(ref, 2, 2)
        hj[0, 2] += grav
        Oc, Oc_dot = self._flat_attitude(jet_normalize(hj), m.quadrotor.yaw)
        Rc = desired_rotation(F / np.linalg.norm(F), m.quadrotor.yaw)
        return self._attitude(obs, F, Rc, Oc, Oc_dot)

    # --- load position, taut cable (Sreenath et al. 2013) ---------------------------
    def _load(self, obs: Observation, ref: np.ndarray) -> Command:
        g = self.gains
        m = obs.mission
        mQ, mL, L = m.quadrotor.mass, m.load.mass, m.cable.length
        grav = m.environment.gravity
        e3 = np.array([0.0, 0.0, grav])
        q = obs.q
        qdot = (obs.v_Q - obs.v_L) / L
        qdot = qdot - (qdot @ q) * q  # the cable is inextensible
        ex = obs.r_L - ref[0]
        ev = obs.v_L - ref[1]
        A = -g.k_x * ex - g.k_v * ev + (mQ + mL) * (ref[2] + e3) - mQ * L * (qdot @ qdot) * q
        qc = A / np.linalg.norm(A)
        # q_c's rates from the flat reference: q = (ẍ_L + g e3)/|...| along it
        hj = _taylor(ref, 2, 4)
        hj[0, 2] += grav
        qj = jet_normalize(hj)
        qc_dot, qc_ddot = qj[1], 2.0 * qj[2]
        wc = np.cross(qc, qc_dot)
        eq = np.cross(q, np.cross(q, qc))
        ew = qdot - np.cross(wc, q)
        F_n = (A @ q) * q
        F_pd = -g.k_q * eq - g.k_w * ew
        F_ff = mQ * L * (q @ wc) * np.cross(q, qdot) + mQ * L * np.cross(np.cross(qc, qc_ddot), q)
        F = F_n + F_pd + F_ff
        # Ω_c, Ω̇_c of the flat reference: the thrust vector along it is
        # (m_Q + m_L) h + m_Q L q̈ (h = ẍ_L^d + g e3), two derivatives from x_L^(6)
        fj = np.empty((3, 3))
        for k in range(3):
            fj[k] = (mQ + mL) * hj[k] + mQ * L * (k + 1) * (k + 2) * qj[k + 2]
        Oc, Oc_dot = self._flat_attitude(jet_normalize(fj), m.quadrotor.yaw)
        Rc = desired_rotation(F / np.linalg.norm(F), m.quadrotor.yaw)
        return self._attitude(obs, F, Rc, Oc, Oc_dot)

    def command(self, obs: Observation) -> Command:
        if obs.phase == "transport" and obs.taut and obs.ref_L is not None:
            return self._load(obs, obs.ref_L)
        if obs.ref_Q is not None:
            return self._quadrotor(obs, obs.ref_Q)
        # transport with a slack cable: the quadrotor flies L above the load reference
        ref = obs.ref_L[:5].copy()
        ref[0, 2] += obs.mission.cable.length
        return self._quadrotor(obs, ref)
