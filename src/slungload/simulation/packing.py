"""From validated mission objects to the flat arrays of the compiled core."""

from __future__ import annotations

import numpy as np

from slungload.config import Mission
from slungload.controllers.compiled import CONTROLLER_IDS, controller_spec
from slungload.models import layout as ly
from slungload.models.design import physical_parameters
from slungload.models.os4 import os4_parameters
from slungload.models.plant import MODEL_IDS, plant_spec

__all__ = [
    "MODEL_IDS",
    "gain_vector",
    "initial_state",
    "mission_vector",
    "os4_parameters",
    "physical_parameters",
    "plant_parameters",
    "settings_vector",
    "wind_array",
]


def plant_parameters(m: Mission, model: str) -> np.ndarray:
    """The plant's parameters for ``model`` (the controller always uses the design model's).

    Parameters
    ----------
    m : Mission
        The mission.
    model : str
        The plant model, a name of ``models.plant.PLANTS``.

    Returns
    -------
    numpy.ndarray
        The parameter vector (layout ``P_*``, SI units).

    Raises
    ------
    ValueError
        If ``model`` is not a registered plant.
    """
    return plant_spec(model).parameters(m)


def wind_array(m: Mission) -> np.ndarray:
    """The wind velocity series (n, 3) (m/s, world frame).

    It is sampled every ``wind.sample_period`` from t = 0 over the whole mission (one row if
    steady). Gusts: :func:`slungload.disturbances.wind.wind_series` (Dryden, seeded by
    ``wind.seed``) advected at ``wind.advection_speed``, or at the steady wind's speed (at
    least 1 m/s) when that is 0.

    Parameters
    ----------
    m : Mission
        The mission, with its ``wind`` settings.

    Returns
    -------
    numpy.ndarray
        The wind velocities, shape (n, 3) (m/s, world frame).
    """
    w = m.wind
    steady = np.asarray(w.steady, float)
    if w.gust_wind_speed == 0.0:
        return steady.reshape(1, 3).copy()
    from slungload.disturbances.wind import wind_series

    V = w.advection_speed or max(float(np.linalg.norm(steady)), 1.0)
    total = m.longest_flight_s + 1.0
    return np.ascontiguousarray(
        wind_series(total, w.sample_period, steady, w.altitude, w.gust_wind_speed, V, w.seed)
    )


def gain_vector(m: Mission) -> np.ndarray:
    """Effective gains (layout ``G_*``): the tables read as ``gains.table_values`` says.

    Parameters
    ----------
    m : Mission
        The mission, with its gains and controller.

    Returns
    -------
    numpy.ndarray
        The gain vector (layout ``G_*``).
    """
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
    G[ly.G_KI_L] = tg["k_i"]
    G[ly.G_XI_MAX] = tg["integral_limit"]
    if m.controller.name == "motor-aware":
        G[ly.G_MOTOR_AWARE] = 1.0
        G[ly.G_LEAD] = m.gains.motor.lead
        G[ly.G_LEAD_YAW] = m.gains.motor.lead_yaw
        G[ly.G_CMD_STEP] = m.gains.motor.command_step
        G[ly.G_CMD_OFFSET] = m.gains.motor.command_offset
        G[ly.G_LIFT_RAMP] = m.gains.motor.lift_ramp
        G[ly.G_TOBS] = m.gains.motor.torque_observer
        G[ly.G_TOBS_MAX] = m.gains.motor.torque_observer_limit
        G[ly.G_FOBS] = m.gains.motor.force_observer
        G[ly.G_FOBS_MAX] = m.gains.motor.force_observer_limit
        G[ly.G_FOBS_PULL] = m.gains.motor.force_observer_pull
        G[ly.G_TAU_M] = m.gains.motor.time_constant
        G[ly.G_KI_Q] = pg["k_i"]
        G[ly.G_XIQ_MAX] = pg["integral_limit"]
        G[ly.G_CLIMB_LOSS] = m.gains.motor.climb_thrust_loss
        G[ly.G_CF_W] = m.gains.motor.command_filter_frequency
        G[ly.G_CF_Z] = m.gains.motor.command_filter_damping
        if m.gains.motor.state_feedback is not None:  # MA7 (controllers/state_feedback.py)
            G[ly.G_SF] = 1.0
            G[ly.G_SF_K : ly.G_SF_K + ly.N_SF_K] = np.asarray(m.gains.motor.state_feedback).ravel()
    if m.controller.name in CONTROLLER_IDS:  # its own gains, from [controller] options
        own = controller_spec(m.controller.name).own_gains(m.controller.options)
        G[ly.G_OWN : ly.G_OWN + len(own)] = own
    return G


def mission_vector(m: Mission) -> np.ndarray:
    """Mission geometry and timing (layout ``M_*``).

    Parameters
    ----------
    m : Mission
        The mission.

    Returns
    -------
    numpy.ndarray
        The mission vector (layout ``M_*``; positions in m, times in s, yaw in rad).
    """
    M = np.zeros(ly.NM)
    M[ly.M_RQ0 : ly.M_RQ0 + 3] = m.quadrotor.position
    M[ly.M_RL0 : ly.M_RL0 + 3] = m.load.position
    M[ly.M_TPULL] = m.pull.duration
    M[ly.M_TARGET : ly.M_TARGET + 3] = m.transport.target
    M[ly.M_TTRANS] = m.transport.duration
    M[ly.M_HOLD] = m.transport.hold
    M[ly.M_YAW] = m.quadrotor.yaw
    if m.controller.name == "motor-aware":
        mg = m.gains.motor
        M[ly.M_LIFT] = mg.lift_offset
        if mg.take_up_speed > 0.0:
            M[ly.M_TAKEUP_V] = mg.take_up_speed
            M[ly.M_TAKEUP_T] = m.take_up_s
    return M


def settings_vector(m: Mission, model: str, wind_sample_period: float | None = None) -> np.ndarray:
    """Integration settings (layout ``S_*``).

    Parameters
    ----------
    m : Mission
        The mission, with its integration and sensor settings.
    model : str
        Plant model, a name of ``models.plant.PLANTS``.
    wind_sample_period : float or None, optional
        The sample period (s) of the plant's wind series. Default: None
        (``m.wind.sample_period``).

    Returns
    -------
    numpy.ndarray
        The settings vector (layout ``S_*``, SI units).

    Raises
    ------
    ValueError
        If ``model`` is not one of the models.
    """
    plant_spec(model)  # a clear error for a model that is none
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
    sn = m.sensors
    S[ly.S_DELAY] = round(sn.delay / i.control_period)
    S[ly.S_NPOS] = sn.noise_position
    S[ly.S_NVEL] = sn.noise_velocity
    S[ly.S_NATT] = sn.noise_attitude
    S[ly.S_NRATE] = sn.noise_rate
    S[ly.S_SEED] = sn.seed
    S[ly.S_WDT] = m.wind.sample_period if wind_sample_period is None else wind_sample_period
    S[ly.S_TMAX] = i.stop_time if i.stop_time > 0.0 else np.inf
    S[ly.S_CRASH] = i.crash_speed
    # the mission's compiled controller (the paper's for one of the Python interface,
    # which the kernel does not fly; fly(controller="cut") sets the cut's)
    S[ly.S_CTRL] = CONTROLLER_IDS.get(m.controller.name, ly.CTRL_MISSION)
    return S


def initial_state(
    m: Mission, model: str = "design", P: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The initial state: hover at the start point, load at rest on the surface.

    Hover at the start point (R = I, at rest), load at rest on the surface; a quadrotor
    starting at the surface's height rests on it (``F_QGROUND``). On OS4 the motors start in
    their steady state at the plant's own hover speed.

    Parameters
    ----------
    m : Mission
        The mission.
    model : str, optional
        Plant model, ``"design"``, ``"slow"`` or ``"os4"``. Default: ``"design"``.
    P : numpy.ndarray or None, optional
        ``plant_parameters(m, model)`` if already computed. Default: None (computed).

    Returns
    -------
    x : numpy.ndarray
        The state (layout of :mod:`slungload.models.layout`, SI units).
    flags : numpy.ndarray
        The flags (``F_*``), of 0 and 1.
    """
    spec = plant_spec(model)
    x = np.zeros(ly.NX + spec.n_actuator)
    x[ly.RQ : ly.RQ + 3] = m.quadrotor.position
    yaw = m.quadrotor.yaw
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    x[ly.ROT : ly.ROT + 9] = R.ravel()
    x[ly.RL : ly.RL + 3] = m.load.position
    # the motor-aware controller's model of the rotors starts at its own hover speed
    q = m.quadrotor
    x[ly.CM : ly.CM + 4] = np.sqrt(q.mass * m.environment.gravity / (4.0 * q.thrust_coefficient))
    x[ly.CF : ly.CF + 3] = R[:, 2]  # its command filter at the thrust axis, at rest
    if m.controller.name in CONTROLLER_IDS and controller_spec(m.controller.name).states:
        x[ly.XC : ly.XC + ly.N_XC] = 0.0  # a plug-in's own states there instead, from zero
    if spec.n_actuator:
        # the actuators start at rest at the plant's own hover speed
        if P is None:
            P = spec.parameters(m)
        x[ly.NX :] = spec.actuator_trim(np.full(4, spec.hover_speed(P)), P)
    flags = np.zeros(ly.NF, dtype=np.int64)
    flags[ly.F_GROUND] = 1 if m.load.position[2] <= m.surface.height + 1e-12 else 0
    # the paper's mission starts the quadrotor at the surface's height: on its gear
    flags[ly.F_QGROUND] = 1 if m.quadrotor.position[2] <= m.surface.height + 1e-12 else 0
    return x, flags
