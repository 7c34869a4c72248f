"""From validated mission objects to the flat arrays of the compiled core."""

from __future__ import annotations

import numpy as np

from slungload.config import Mission
from slungload.models import layout as ly

MODEL_IDS = {"design": ly.MODEL_DESIGN, "slow": ly.MODEL_SLOW}


def physical_parameters(m: Mission) -> np.ndarray:
    """Plant parameters (layout ``P_*``) of the design model."""
    P = np.zeros(ly.NP)
    q = m.quadrotor
    P[ly.P_MQ] = q.mass
    P[ly.P_ML] = m.load.mass
    P[ly.P_LEN] = m.cable.length
    P[ly.P_G] = m.environment.gravity
    P[ly.P_JXX : ly.P_JXX + 3] = q.inertia
    P[ly.P_ARM] = q.arm_length
    P[ly.P_CT] = q.thrust_coefficient
    P[ly.P_CD] = q.drag_coefficient
    P[ly.P_WMIN] = q.rotor_speed_min
    P[ly.P_WMAX] = q.rotor_speed_max
    P[ly.P_ZSURF] = m.surface.height
    return P


def gain_vector(m: Mission) -> np.ndarray:
    """Effective gains (layout ``G_*``): the tables read as ``gains.table_values`` says."""
    pg = m.gains.pull_effective()
    tg = m.gains.transport_effective()
    G = np.zeros(ly.NG)
    G[ly.G_KP_Q] = pg["k_p"]
    G[ly.G_KD_Q] = pg["k_d"]
    G[ly.G_KR_1] = pg["k_psi_R"]
    G[ly.G_KER_1] = pg["k_E_psi_R"]
    G[ly.G_CR_1] = pg["C_psi_R"]
    G[ly.G_KP_L] = tg["k_p"]
    G[ly.G_KD_L] = tg["k_d"]
    G[ly.G_KL] = tg["k_psi_L"]
    G[ly.G_KEL] = tg["k_E_psi_L"]
    G[ly.G_CL] = tg["C_psi_L"]
    G[ly.G_KR_2] = tg["k_psi_R"]
    G[ly.G_KER_2] = tg["k_E_psi_R"]
    G[ly.G_CR_2] = tg["C_psi_R"]
    return G


def mission_vector(m: Mission) -> np.ndarray:
    """Mission geometry and timing (layout ``M_*``)."""
    M = np.zeros(ly.NM)
    M[ly.M_RQ0 : ly.M_RQ0 + 3] = m.quadrotor.position
    M[ly.M_RL0 : ly.M_RL0 + 3] = m.load.position
    M[ly.M_TPULL] = m.pull.duration
    M[ly.M_TARGET : ly.M_TARGET + 3] = m.transport.target
    M[ly.M_TTRANS] = m.transport.duration
    M[ly.M_HOLD] = m.transport.hold
    M[ly.M_YAW] = m.quadrotor.yaw
    return M


def settings_vector(m: Mission, model: str) -> np.ndarray:
    """Integration settings (layout ``S_*``)."""
    if model not in MODEL_IDS:
        raise ValueError(f"model: must be one of {sorted(MODEL_IDS)} (got {model!r})")
    i = m.integration
    S = np.zeros(ly.NS)
    S[ly.S_DT] = i.control_period
    S[ly.S_SUB] = i.substeps
    S[ly.S_EVTOL] = i.event_time_tolerance
    S[ly.S_CHAT_N] = i.chatter_max_events
    S[ly.S_CHAT_W] = i.chatter_window
    S[ly.S_PROJECT] = 1.0 if i.project_constraint else 0.0
    S[ly.S_DIVLIM] = i.divergence_limit
    S[ly.S_CONT] = 1.0 if i.continuous_control else 0.0
    S[ly.S_MODEL] = MODEL_IDS[model]
    S[ly.S_VREST] = i.resting_speed
    S[ly.S_TAUTTOL] = i.taut_tolerance
    return S


def initial_state(m: Mission) -> tuple[np.ndarray, np.ndarray]:
    """Hover at the start point (R = I, at rest), load at rest on the surface."""
    x = np.zeros(ly.NX)
    x[ly.RQ : ly.RQ + 3] = m.quadrotor.position
    yaw = m.quadrotor.yaw
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    x[ly.ROT : ly.ROT + 9] = R.ravel()
    x[ly.RL : ly.RL + 3] = m.load.position
    flags = np.zeros(ly.NF, dtype=np.int64)
    flags[ly.F_GROUND] = 1 if m.load.position[2] <= m.surface.height + 1e-12 else 0
    return x, flags
