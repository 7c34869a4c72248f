"""An example plug-in plant: the design model with first-order motors.

The paper's design model (eqs. 1-10) assumes that each rotor spins at the commanded
speed at once. Here each rotor speed ``Ω_i`` (rad/s) lags its command through a
first-order motor,

    τ dΩ_i/dt = sat(ω_i^cmd) - Ω_i,

with ``sat`` the rotor-speed limits ``[rotor_speed_min, rotor_speed_max]`` of
``[quadrotor]`` and ``τ`` (s) the plant's one setting, ``[plant.settings.first-order-motors]
time_constant``. Thrust and torques are eq. 1 at the actual speeds ``Ω_i``; the airframe
drag, the cable and the surface are the design model's. The rotors' own inertia (their
reaction torque in yaw and gyroscopic torque) is left out, as in eq. 1.

This module and its line in :data:`slungload.models.plant.PLANTS` (with a branch in each
of the two dispatchers there) are the whole of the plant: the mission schema, the
command line (``--model first-order-motors``), the environments, the margins, the tuning
and Monte Carlo studies take it from the registry (docs/architecture.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from slungload._jit import njit_noalloc
from slungload.models import layout as ly
from slungload.models.design import (
    airframe_drag_t,
    external_forces_t,
    healthy_speeds_t,
    physical_parameters,
    rigid_body_rates,
    rotor_wrench_t,
)
from slungload.models.spec import Plant

if TYPE_CHECKING:
    from slungload.config import Mission

#: the motor time constant τ (s), the first of the plant's own parameter slots
P_TAU_MOTOR = ly.P_PLANT
#: the actual rotor speeds Ω_i (rad/s), the plant's 4 actuator states
OMEGA = ly.NX


class FirstOrderMotorSettings(BaseModel):
    """The plant's settings (``[plant.settings.first-order-motors]``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    time_constant: float = Field(
        0.05, gt=0.0, le=1.0, description="motor time constant τ (s)", strict=True
    )


@njit_noalloc(forceinline=True)
def forces_into(x, w, u, P, dx, v_wind, health, work):
    """The motors (``dx`` of ``Ω``: ``(sat(ω^cmd) - Ω)/τ``), the rotor forces and torques
    of eq. 1 at the actual speeds ``Ω`` (rad/s), the airframe's drag and the attitude
    (eq. 3, Euler's equation). Returns ``(F_Q, F_L)`` (N, 3-tuples)."""
    lo = P[ly.P_WMIN]
    hi = P[ly.P_WMAX]
    tau_m = P[P_TAU_MOTOR]
    for i in range(4):
        c = min(max(w[i], lo), hi)
        dx[OMEGA + i] = (c - x[OMEGA + i]) / tau_m
    speeds = (x[OMEGA], x[OMEGA + 1], x[OMEGA + 2], x[OMEGA + 3])
    FQ, FL, tau = external_forces_t(x, healthy_speeds_t(speeds, health), u, P, ly.MODEL_DESIGN)
    rigid_body_rates(x, tau, P, dx)
    return airframe_drag_t(x, FQ, v_wind, P), FL


@njit_noalloc
def rotors_into(x, w_cmd, u, P, v_wind, health, w):
    """The actual rotor speeds ``Ω`` into ``w`` (4,) (rad/s); returns the thrust
    ``c_T Σ h_i Ω_i²`` (N), eq. 1."""
    for i in range(4):
        w[i] = x[OMEGA + i]
    U, _ = rotor_wrench_t(healthy_speeds_t(w, health), P)
    return U


def parameters(m: Mission) -> np.ndarray:
    """The design model's parameters and the motor time constant (slot ``P_TAU_MOTOR``).

    Parameters
    ----------
    m : Mission
        The mission.

    Returns
    -------
    numpy.ndarray
        The parameter vector (layout ``P_*``, SI units).
    """
    P = physical_parameters(m)
    P[P_TAU_MOTOR] = PLANT.settings_of(m).time_constant
    return P


def hover_speed(P: np.ndarray) -> float:
    """The rotor speed (rad/s) of a hover, ``sqrt(m_Q g / (4 c_T))`` (eq. 1).

    Parameters
    ----------
    P : numpy.ndarray
        The plant's parameters.

    Returns
    -------
    float
        The hover speed (rad/s).
    """
    return float(np.sqrt(P[ly.P_MQ] * P[ly.P_G] / (4.0 * P[ly.P_CT])))


def actuator_trim(w: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The motor states at rest at speeds ``w``: the speeds themselves.

    Parameters
    ----------
    w : numpy.ndarray
        Rotor speeds (4,) (rad/s).
    P : numpy.ndarray
        The plant's parameters.

    Returns
    -------
    numpy.ndarray
        The actuator states (4,) (rad/s).
    """
    return np.array(w, dtype=float)


PLANT = Plant(
    name="first-order-motors",
    summary="the design model with first-order motors (an example plug-in plant)",
    parameters=parameters,
    n_actuator=4,
    hover_speed=hover_speed,
    actuator_trim=actuator_trim,
    # the paper's gains crash on it from τ = 10 ms on (docs/architecture.md)
    default_gains="os4-motor-aware",
    in_reports=False,
    settings=FirstOrderMotorSettings,
)
