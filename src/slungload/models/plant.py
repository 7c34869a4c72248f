"""The plant: one right-hand side for every model, and the registry of the models.

Each model (a *plant*) is one module under ``models/`` with a :class:`~slungload.models.spec.Plant`
record and two compiled functions of fixed signatures:

- ``forces_into(x, w, u, P, dx, v_wind, health, work) -> (F_Q, F_L)``: the external
  forces on quadrotor and load (N, 3-tuples), the cable and the surface aside, its
  attitude rates and actuator derivatives written into ``dx`` (design model: eqs. 1-3;
  slow model: ideal attitude; OS4: blade-element rotors, motors, drag);
- ``rotors_into(x, w_cmd, u, P, v_wind, health, w) -> U``: the actual rotor speeds
  into ``w`` (rad/s) and the total thrust (N), for the log.

Registering one is a line of :data:`PLANTS` (its id is its position) and a branch in
each of :func:`plant_forces_into` and :func:`plant_rotors_into`; numba compiles only
calls it can see, so the branches are written out, and a test checks them against
:data:`PLANTS`. The cable and the surface are always
:func:`slungload.models.contact.constrained_accelerations`.

Disturbances enter here and only here (the controller never sees them): the wind
``v_wind`` through quadratic drag on the load (``load.drag_area``) and on the airframe
(each plant's own: the design models' ``quadrotor.drag_area``; OS4's body drag and the
rotors' air-relative inflow), and a degraded rotor through ``health``
(:func:`rotor_health`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.disturbances.wind import drag_force_t
from slungload.models import design, first_order_motors, os4
from slungload.models.contact import constrained_accelerations_t
from slungload.models.layout import (
    NX,
    P_CDA_L,
    P_FAULT_LOSS,
    P_FAULT_ROTOR,
    P_ML,
    P_MQ,
    P_MU,
    P_RHO,
    RL,
    RQ,
    VL,
    VQ,
)
from slungload.models.spec import Plant

#: every plant the core can fly; a plant's id (``S_MODEL``) is its position here
PLANTS: tuple[Plant, ...] = (design.DESIGN, design.SLOW, os4.OS4, first_order_motors.PLANT)

#: model name -> id
MODEL_IDS: dict[str, int] = {p.name: i for i, p in enumerate(PLANTS)}

#: the longest state of any plant (the kernel's workspace vectors have this length)
NX_MAX = NX + max(p.n_actuator for p in PLANTS)

#: floats of scratch that :func:`rhs_into` needs (the most any plant takes)
PLANT_WORK = max(1, *(p.n_work for p in PLANTS))


def plant_spec(name: str) -> Plant:
    """The registered plant called ``name``.

    Parameters
    ----------
    name : str
        A model name (``"design"``, ``"slow"``, ``"os4"``, ...).

    Returns
    -------
    Plant
        Its record.

    Raises
    ------
    ValueError
        Naming the registered models, if ``name`` is none of them.
    """
    if name not in MODEL_IDS:
        raise ValueError(f"model: must be one of {', '.join(MODEL_IDS)} (got {name!r})")
    return PLANTS[MODEL_IDS[name]]


@njit_noalloc(forceinline=True)
def plant_forces_into(model, x, w, u, P, dx, v_wind, health, work):
    """The ``forces_into`` of plant ``model`` (its position in :data:`PLANTS`); NaN forces
    for an id that is none (the run then stops as diverged)."""
    if model == 0:
        return design.design_forces_into(x, w, u, P, dx, v_wind, health, work)
    if model == 1:
        return design.slow_forces_into(x, w, u, P, dx, v_wind, health, work)
    if model == 2:
        return os4.os4_plant_forces_into(x, w, u, P, dx, v_wind, health, work)
    if model == 3:
        return first_order_motors.forces_into(x, w, u, P, dx, v_wind, health, work)
    nan = np.nan
    return (nan, nan, nan), (nan, nan, nan)


@njit_noalloc
def plant_rotors_into(model, x, w_cmd, u, P, v_wind, health, w):
    """The ``rotors_into`` of plant ``model``: actual rotor speeds into ``w`` (4,)
    (rad/s), returns the total thrust (N); NaN for an id that is none."""
    if model == 0:
        return design.design_rotors_into(x, w_cmd, u, P, v_wind, health, w)
    if model == 1:
        return design.slow_rotors_into(x, w_cmd, u, P, v_wind, health, w)
    if model == 2:
        return os4.os4_rotors_into(x, w_cmd, u, P, v_wind, health, w)
    if model == 3:
        return first_order_motors.rotors_into(x, w_cmd, u, P, v_wind, health, w)
    for i in range(4):
        w[i] = np.nan
    return np.nan


@njit(cache=True)
def rotor_health(P, faulted):
    """Fraction of each rotor's thrust that remains (1: intact): the rotor named by
    ``P_FAULT_ROTOR`` keeps ``1 - P_FAULT_LOSS`` once ``faulted`` (flag ``F_FAULT``)."""
    return np.array(rotor_health_t(P, faulted))


@njit_noalloc
def rotor_health_t(P, faulted):
    """:func:`rotor_health` as a 4-tuple (nothing allocated)."""
    k = int(P[P_FAULT_ROTOR])
    if not (faulted and k > 0):
        return (1.0, 1.0, 1.0, 1.0)
    f = 1.0 - P[P_FAULT_LOSS]
    return (f if k == 1 else 1.0, f if k == 2 else 1.0, f if k == 3 else 1.0, f if k == 4 else 1.0)


@njit(cache=True)
def rhs(x, w, u, P, model, taut, ground, dx, v_wind, health, qground=0):
    """Time derivative of the state for rotor commands ``w`` (rad/s) and hybrid mode
    (``taut`` cable, load on the surface ``ground``, quadrotor on it ``qground``).

    ``v_wind`` (m/s, world frame) is the wind at this time, ``health`` the rotors'
    remaining thrust fractions (:func:`rotor_health`). Fills ``dx`` and returns
    ``(T, N, N_Q)``, the tension and the normal forces on the load and on the
    quadrotor (N) that the active constraints need.
    """
    return rhs_into(
        x, w, u, P, model, taut, ground, dx, v_wind, health, np.empty(PLANT_WORK), qground
    )


@njit_noalloc
def rhs_into(x, w, u, P, model, taut, ground, dx, v_wind, health, work, qground):
    """:func:`rhs` with its scratch given (``PLANT_WORK`` floats): forces, torques and
    accelerations travel as 3-tuples, so nothing is allocated."""
    rho = P[P_RHO]
    FQ, FL = plant_forces_into(model, x, w, u, P, dx, v_wind, health, work)
    DL = (0.0, 0.0, 0.0)
    if P[P_CDA_L] > 0.0:
        # on a resting load static friction holds the drag's horizontal part up to
        # mu N (contact.constrained_accelerations); the surface stays frictionless for
        # the cable, as in the paper (docs/model-choices.md)
        DL = drag_force_t(x[VL], x[VL + 1], x[VL + 2], v_wind, rho, P[P_CDA_L])
    # positions and velocities as tuples, kept in registers (chosen when each view
    # still cost an atomic reference count, see slungload._jit)
    aQ, aL, T, N, NQ = constrained_accelerations_t(
        FQ,
        FL,
        P[P_MQ],
        P[P_ML],
        (x[RQ], x[RQ + 1], x[RQ + 2]),
        (x[VQ], x[VQ + 1], x[VQ + 2]),
        (x[RL], x[RL + 1], x[RL + 2]),
        (x[VL], x[VL + 1], x[VL + 2]),
        taut,
        ground,
        qground,
        DL,
        P[P_MU],
    )
    for i in range(3):
        dx[RQ + i] = x[VQ + i]
        dx[VQ + i] = aQ[i]
        dx[RL + i] = x[VL + i]
        dx[VL + i] = aL[i]
    return T, N, NQ


@njit(cache=True)
def actual_rotors(x, w_cmd, u, P, model, v_wind, health):
    """Actual rotor speeds (rad/s) and total thrust (N) for the log.

    Design model: the commanded speeds (its rotors have no lag) and ``U = c_T Σ h_i ω_i²``;
    slow model: the commanded thrust; OS4: the motor outputs and the blade-element
    thrust at the current air-relative inflow.
    """
    w = np.empty(4)
    U = actual_rotors_into(x, w_cmd, u, P, model, v_wind, health, w)
    return w, U


@njit_noalloc
def actual_rotors_into(x, w_cmd, u, P, model, v_wind, health, w):
    """:func:`actual_rotors` writing the speeds into ``w`` (4,); returns ``U`` (N)."""
    return plant_rotors_into(model, x, w_cmd, u, P, v_wind, health, w)
