"""The vehicles of a team (issue 20): what each one's input does to it.

A team's state is ``(r_Q1..n, v_Q1..n, r_L, v_L)`` followed by the vehicles' own states;
a vehicle model gives, from the state and its held input (and the wind), each
vehicle's external force but its cable (gravity included) and the derivative of its
own states. Three models:

- :class:`PointMasses`: the input is each vehicle's thrust vector (N), the slow model's
  (Sec. 4.4) for a team; no states of their own;
- :class:`DesignQuadrotors`: the input is each vehicle's four rotor speeds (rad/s), eq. 1
  gives its thrust along its body axis and its torque, and its attitude obeys eq. 3 and
  Euler's equation (the design model of one vehicle, :mod:`slungload.models.design`,
  for each): 12 states per vehicle, ``R`` (row-major) and ``Ω``;
- :class:`OS4Quadrotors`: the input is each vehicle's four commanded rotor speeds
  (rad/s) and the thrust fraction each rotor keeps; every vehicle is the OS4 evaluation
  model (:mod:`slungload.models.os4`: its motors, blade-element rotors, gyroscopic
  torques, body drag and buoyancy), evaluated by the same compiled function the single
  vehicle flies by: 24 states per vehicle, ``R``, ``Ω`` and its 12 motor states.

The vehicles' own states are stacked kind by kind: every ``R``, then every ``Ω``, then
(OS4) every vehicle's motor states.

**Wind** (``forces(..., wind=v_w)``, the wind velocity in m/s, world frame, the same at
every vehicle: the single vehicle's wind is a time series, not a field over space). It
enters as on one vehicle, by the single vehicle's own functions: on point masses and the
design model the airframe's quadratic drag ``-½ ρ C_dA |v_Q - v_w| (v_Q - v_w)``
(``[quadrotor] drag_area``, :func:`slungload.models.design.airframe_drag_t`, none if
0); on OS4 the air-relative velocity ``v_Q - v_w`` into the rotors' inflow and the body
drag, through :func:`~slungload.models.os4.os4_plant_forces_into`. Without ``wind`` a
vehicle flies in still air, as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from slungload._jit import njit_noalloc
from slungload.disturbances.wind import drag_force_t
from slungload.models import layout as ly
from slungload.models.design import rotor_wrench_t
from slungload.models.os4 import (
    OS4_WORK,
    os4_actuator_trim,
    os4_plant_forces_into,
    os4_rotors_into,
)
from slungload.models.team_contact import constrained_workspace

E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PointMasses:
    """Vehicles whose input is their thrust vector (N), shape (n, 3).

    Attributes
    ----------
    n_inputs : int
        Inputs per vehicle (3).
    P : numpy.ndarray or None
        The design model's parameters (``models.design.physical_parameters``) for the
        airframe's drag in wind (``P_RHO``, ``P_CDA_Q``), as the single vehicle's slow
        model; None: no drag.
    """

    n_inputs: int = 3
    P: np.ndarray | None = None

    def n_states(self, n: int) -> int:
        """Own states per team of ``n``: none."""
        return 0

    def forces(
        self,
        y: np.ndarray,
        u: np.ndarray,
        mQ: np.ndarray,
        g: float,
        wind: np.ndarray | None = None,
    ) -> np.ndarray:
        """External forces but the cables (N), shape (n, 3): thrust and gravity, and in
        ``wind`` (m/s) the airframe's drag (module doc)."""
        return _forces(VEH_POINT, self.P, y, u, mQ, g, wind)

    def rates(self, y: np.ndarray, u: np.ndarray, wind: np.ndarray | None = None) -> np.ndarray:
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

    def forces(
        self,
        y: np.ndarray,
        u: np.ndarray,
        mQ: np.ndarray,
        g: float,
        wind: np.ndarray | None = None,
    ) -> np.ndarray:
        """External forces but the cables (N), shape (n, 3): ``U R e_3 - m_Q g e_3``,
        and in ``wind`` (m/s) the airframe's drag (module doc)."""
        return _forces(VEH_DESIGN, self.P, y, u, mQ, g, wind)

    def rates(self, y: np.ndarray, u: np.ndarray, wind: np.ndarray | None = None) -> np.ndarray:
        """``Ṙ = R Ω̂`` (eq. 3) and ``J Ω̇ = τ - Ω × J Ω``, stacked as the states (the
        airframe's drag acts at the centre of mass: the wind does not enter)."""
        n = u.shape[0]
        F = np.empty((n, 3))
        out = np.empty(12 * n)
        vehicle_forces(
            VEH_DESIGN, np.ascontiguousarray(y, float), np.ascontiguousarray(u, float),
            np.full(n, 1.0), 0.0, _STILL, False, self.P, F, out, constrained_workspace(n),
        )  # fmt: skip
        return out

    def rotor_speeds(self, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The rotor speeds (rad/s, shape (n, 4)): the held input itself."""
        return np.asarray(u, float)


def attitudes(y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every vehicle's ``R`` (shape (n, 3, 3)) and ``Ω`` (rad/s, shape (n, 3)) from a
    team's state with rotor vehicles (views into ``y``).

    Parameters
    ----------
    y : numpy.ndarray
        The team's state, the vehicles' own states after the load's.
    n : int
        Vehicles.

    Returns
    -------
    R : numpy.ndarray
        Rotations body to inertial.
    Omega : numpy.ndarray
        Body angular velocities.
    """
    a = y[6 * n + 6 :]
    return a[: 9 * n].reshape(n, 3, 3), a[9 * n : 12 * n].reshape(n, 3)


@dataclass(frozen=True)
class OS4Quadrotors:
    """Quadrotors of the OS4 evaluation model, each one the single vehicle's plant.

    The input of a vehicle is 8 numbers: its four commanded rotor speeds (rad/s, what
    the motor modules are sent, quantised to bytes as on the single vehicle) and the
    fraction of its thrust and drag moment each rotor keeps (1 healthy, the single
    vehicle's ``health``). Its forces, its attitude's rates and its motors' rates come
    from :func:`slungload.models.os4.os4_plant_forces_into`, the function the single
    vehicle's kernel calls, fed the vehicle's own slots and the wind (still air
    without one); the load's entries of that call are not used (the team's constrained
    solve carries the load).

    Attributes
    ----------
    P : numpy.ndarray
        OS4's parameters (``models.os4.os4_parameters``), shared by the vehicles; its
        mass is each vehicle's.
    """

    P: np.ndarray
    n_inputs: int = 8

    def n_states(self, n: int) -> int:
        """Own states per team of ``n``: ``R`` (9), ``Ω`` (3) and the motors (12) each."""
        return 24 * n

    def _eval(
        self, y: np.ndarray, u: np.ndarray, wind: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        # forces and rates come from one call; the reference asks for both at each state
        w = _STILL if wind is None else np.ascontiguousarray(wind, float)
        key = y.tobytes() + u.tobytes() + w.tobytes()
        if getattr(self, "_key", None) != key:
            n = u.shape[0]
            F = np.empty((n, 3))
            rates = np.empty(24 * n)
            _os4_team(np.ascontiguousarray(y), np.ascontiguousarray(u, float), self.P, F, rates, w)
            object.__setattr__(self, "_key", key)  # (a cache, not a field: frozen)
            object.__setattr__(self, "_val", (F, rates))
        return self._val

    def forces(
        self,
        y: np.ndarray,
        u: np.ndarray,
        mQ: np.ndarray,
        g: float,
        wind: np.ndarray | None = None,
    ) -> np.ndarray:
        """External forces but the cables (N), shape (n, 3): the rotors, body drag,
        buoyancy and weight (``mQ`` and ``g`` are OS4's, in ``P``), in the wind
        ``wind`` (m/s; None: still air)."""
        return self._eval(y, u, wind)[0]

    def rates(self, y: np.ndarray, u: np.ndarray, wind: np.ndarray | None = None) -> np.ndarray:
        """``Ṙ``, ``Ω̇`` (the rotors' and airframe's torques, gyroscopic ones included)
        and the motors' rates, stacked as the states, in the wind ``wind`` (m/s; None:
        still air)."""
        return self._eval(y, u, wind)[1]

    def rotor_speeds(
        self, y: np.ndarray, u: np.ndarray, wind: np.ndarray | None = None
    ) -> np.ndarray:
        """The rotor speeds the motors turn at (rad/s, shape (n, 4)), from their states
        (ideal motors: the command as quantised, in the wind ``wind``, m/s)."""
        n = u.shape[0]
        w = np.empty((n, 4))
        v = _STILL if wind is None else np.ascontiguousarray(wind, float)
        _os4_team_speeds(np.ascontiguousarray(y), np.ascontiguousarray(u, float), self.P, w, v)
        return w

    def initial_states(self, n: int, w: float) -> np.ndarray:
        """Own states of ``n`` level vehicles at rest, their motors settled at ``w``
        (rad/s).

        Parameters
        ----------
        n : int
            Vehicles.
        w : float
            Rotor speed (rad/s).

        Returns
        -------
        numpy.ndarray
            The states, shape (24 n,).
        """
        mot = os4_actuator_trim(np.full(4, float(w)), self.P)
        return np.concatenate([np.tile(np.eye(3).ravel(), n), np.zeros(3 * n), np.tile(mot, n)])


@njit_noalloc
def _os4_slots(y, i, n, x):
    """Vehicle ``i``'s position, velocity, ``R``, ``Ω`` and motor states from the
    team's state ``y`` into the single vehicle's slots of ``x`` (``layout``)."""
    b = 6 * n + 6
    for k in range(3):
        x[ly.RQ + k] = y[3 * i + k]
        x[ly.VQ + k] = y[3 * n + 3 * i + k]
        x[ly.OMG + k] = y[b + 9 * n + 3 * i + k]
    for k in range(9):
        x[ly.ROT + k] = y[b + 9 * i + k]
    for k in range(12):
        x[ly.MOT + k] = y[b + 12 * n + 12 * i + k]


#: still air (m/s)
_STILL = np.zeros(3)

#: the vehicle models of :func:`vehicle_forces`
VEH_POINT, VEH_DESIGN, VEH_OS4 = 0, 1, 2
#: a parameter vector with no airframe drag (point masses given no ``P``)
_NO_DRAG = np.zeros(ly.NP)


def _forces(kind: int, P: np.ndarray | None, y, u, mQ, g, wind) -> np.ndarray:
    """:func:`vehicle_forces`' forces for the classes' ``forces`` (drag in ``wind``)."""
    n = np.shape(mQ)[0]
    F = np.empty((n, 3))
    own = np.empty(12 * n if kind == VEH_DESIGN else 0)
    vehicle_forces(
        kind, np.ascontiguousarray(y, float), np.ascontiguousarray(u, float).reshape(n, -1),
        np.asarray(mQ, float), float(g), _STILL if wind is None else np.asarray(wind, float),
        wind is not None, _NO_DRAG if P is None else P, F, own, constrained_workspace(n),
    )  # fmt: skip
    return F


@njit_noalloc(python=True)
def vehicle_forces(kind, y, u, mQ, g, wind, drag, P, F, own, ws):
    """Every vehicle's force but its cable (N) into ``F`` (n, 3), and its own states'
    rates into ``own``: the one evaluation of the vehicles that the fast integrator, the
    reference and the classes above share.

    ``kind`` :data:`VEH_POINT` (input: the thrust vector, N; ``own`` empty),
    :data:`VEH_DESIGN` (input: the rotor speeds, rad/s; eq. 1, ``U R e_3 - m_Q g e_3``,
    ``Ṙ = R Ω̂`` and Euler's equation into ``own``, 12 n) or :data:`VEH_OS4` (input:
    commands and thrust fractions; :func:`_os4_team`, ``own`` 24 n; ``mQ`` and ``g`` are
    OS4's in ``P``). ``drag``: the airframe's drag in the wind ``wind`` (m/s) on point
    masses and the design model (``P_CDA_Q``; none if 0); OS4 always feels ``wind``.
    ``ws``: ``models.team_contact.constrained_workspace`` (OS4's scratch)."""
    n = u.shape[0]
    if kind == VEH_OS4:
        _os4_team_ws(y, u, P, F, own, wind, ws[21], ws[22], ws[23])
        return
    if kind == VEH_POINT:
        for i in range(n):
            F[i, 0], F[i, 1], F[i, 2] = u[i, 0], u[i, 1], u[i, 2] - mQ[i] * g
    else:
        b = 6 * n + 6
        for i in range(n):
            U, t3 = rotor_wrench_t(u[i], P)
            r = b + 9 * i  # R row-major: its third column is R[0, 2], R[1, 2], R[2, 2]
            F[i, 0] = U * y[r + 2]
            F[i, 1] = U * y[r + 5]
            F[i, 2] = U * y[r + 8] - mQ[i] * g
            _attitude_rates_one(y, b, i, n, P[ly.P_JXX], P[ly.P_JXX + 1], P[ly.P_JXX + 2], t3, own)
    if drag:
        _airframe_drag(y, n, F, wind, P)


@njit_noalloc
def _airframe_drag(y, n, F, wind, P):
    """Add each vehicle's airframe drag in ``wind`` (m/s) to its force ``F[i]`` (N): the
    single vehicle's :func:`slungload.models.design.airframe_drag_t` at vehicle ``i``'s
    velocity (drag area ``P_CDA_Q``; nothing if 0)."""
    if P[ly.P_CDA_Q] <= 0.0:
        return
    for i in range(n):  # (airframe_drag_t's, at vehicle i's velocity)
        v = 3 * n + 3 * i
        D = drag_force_t(y[v], y[v + 1], y[v + 2], wind, P[ly.P_RHO], P[ly.P_CDA_Q])
        F[i, 0], F[i, 1], F[i, 2] = F[i, 0] + D[0], F[i, 1] + D[1], F[i, 2] + D[2]


@numba.njit(cache=True)
def _os4_team(y, u, P, F, rates, wind):
    """:class:`OS4Quadrotors`'s forces ``F`` (n, 3) and own-state rates (24 n) at the
    team's state ``y`` with inputs ``u`` (n, 8) in the wind ``wind`` (m/s): one OS4
    evaluation per vehicle (:func:`_os4_team_ws` with scratch of its own)."""
    _os4_team_ws(
        y, u, P, F, rates, wind, np.zeros(ly.NX_OS4), np.zeros(ly.NX_OS4), np.empty(OS4_WORK)
    )


@njit_noalloc
def _os4_team_ws(y, u, P, F, rates, wind, x, dx, work):
    """:func:`_os4_team` on the scratch ``x``, ``dx`` (``NX_OS4``) and ``work``."""
    n = u.shape[0]
    x[:] = 0.0
    for i in range(n):
        _os4_slots(y, i, n, x)
        dx[:] = 0.0
        FQ, _ = os4_plant_forces_into(x, u[i, :4], u[i, :4], P, dx, wind, u[i, 4:], work)
        F[i, 0], F[i, 1], F[i, 2] = FQ
        for k in range(9):
            rates[9 * i + k] = dx[ly.ROT + k]
        for k in range(3):
            rates[9 * n + 3 * i + k] = dx[ly.OMG + k]
        for k in range(12):
            rates[12 * n + 12 * i + k] = dx[ly.MOT + k]


@numba.njit(cache=True)
def _os4_team_speeds(y, u, P, w, wind):
    """Each vehicle's rotor speeds (rad/s) into ``w`` (n, 4): the motors' outputs, or
    the quantised command for ideal motors (``wind``, m/s, enters only the thrust the
    call returns, unused here)."""
    n = u.shape[0]
    x = np.zeros(ly.NX_OS4)
    for i in range(n):
        _os4_slots(y, i, n, x)
        os4_rotors_into(x, u[i, :4], u[i, :4], P, wind, u[i, 4:], w[i])


@njit_noalloc
def _attitude_rates_one(y, b, i, n, J0, J1, J2, tau, out):
    """Vehicle ``i``'s ``Ṙ = R Ω̂`` and ``Ω̇ = J⁻¹ (τ - Ω × J Ω)`` into ``out`` (every
    ``R`` row-major, then every ``Ω``), its ``R`` and ``Ω`` read from ``y`` at ``b``."""
    r = 9 * i
    o = 9 * n + 3 * i
    w0, w1, w2 = y[b + o], y[b + o + 1], y[b + o + 2]
    for row in range(3):
        R0, R1, R2 = y[b + r + 3 * row], y[b + r + 3 * row + 1], y[b + r + 3 * row + 2]
        # (R Ω̂)[row] = [R1 w2 - R2 w1, R2 w0 - R0 w2, R0 w1 - R1 w0]
        out[r + 3 * row] = R1 * w2 - R2 * w1
        out[r + 3 * row + 1] = R2 * w0 - R0 * w2
        out[r + 3 * row + 2] = R0 * w1 - R1 * w0
    j0, j1, j2 = J0 * w0, J1 * w1, J2 * w2
    out[o] = (tau[0] - (w1 * j2 - w2 * j1)) / J0
    out[o + 1] = (tau[1] - (w2 * j0 - w0 * j2)) / J1
    out[o + 2] = (tau[2] - (w0 * j1 - w1 * j0)) / J2


def _check_fault(vehicle: int, rotor: int, thrust_loss: float, time: float) -> None:
    """Refuse a rotor fault's field out of its range (ValueError naming it)."""
    if not (isinstance(rotor, int) and 1 <= rotor <= 4):
        raise ValueError(f"rotor: must be 1, 2, 3 or 4 (got {rotor!r})")
    if not (isinstance(vehicle, int) and vehicle >= 0):
        raise ValueError(f"vehicle: must be a vehicle's index, from 0 (got {vehicle!r})")
    if not 0.0 <= thrust_loss <= 1.0:
        raise ValueError(f"thrust_loss: must be in [0, 1] (got {thrust_loss!r})")
    if not (np.isfinite(time) and time >= 0.0):
        raise ValueError(f"time: must be finite and >= 0 s (got {time!r})")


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
    _check_fault(vehicle, rotor, thrust_loss, time)
    scale = float(np.sqrt(1.0 - thrust_loss))

    def degraded(t: float, y: np.ndarray) -> np.ndarray:
        w = np.array(commands(t, y), dtype=float)
        if vehicle >= w.shape[0]:
            raise ValueError(f"vehicle: the team has {w.shape[0]} vehicles (got {vehicle})")
        if t >= time:
            w[vehicle, rotor - 1] *= scale
        return w

    return degraded


def os4_inputs(
    commands: Callable[[float, np.ndarray], np.ndarray],
    fault: tuple[int, int, float, float] | None = None,
) -> Callable[[float, np.ndarray], np.ndarray]:
    """The inputs of :class:`OS4Quadrotors`: the controller's rotor speeds and each
    rotor's thrust fraction, with one rotor degraded from a time on.

    On OS4 a rotor that loses a fraction of its thrust is the single vehicle's
    ``health`` (the blade-element thrust and drag moment scaled, the motor unchanged),
    not a slower rotor as on the design model (:func:`rotor_fault`): the inflow and the
    motor's dynamics do not scale with ``ω²``.

    Parameters
    ----------
    commands : callable
        The controller, ``commands(t, y) -> w`` (rad/s, shape (n, 4)).
    fault : tuple or None, optional
        ``(vehicle, rotor, thrust_loss, time)``: vehicle from 0, rotor 1 to 4, the
        fraction lost in [0, 1], from ``time`` (s) on. Default: None (healthy).

    Returns
    -------
    callable
        ``(t, y) -> u``, shape (n, 8): the speeds, then the four thrust fractions.

    Raises
    ------
    ValueError
        If a field of ``fault`` is out of its range.
    """
    if fault is not None:
        _check_fault(*fault)

    def inputs(t: float, y: np.ndarray) -> np.ndarray:
        w = np.asarray(commands(t, y), dtype=float)
        u = np.ones((w.shape[0], 8))
        u[:, :4] = w
        if fault is not None and t >= fault[3]:
            if fault[0] >= w.shape[0]:
                raise ValueError(f"vehicle: the team has {w.shape[0]} vehicles (got {fault[0]})")
            u[fault[0], 3 + fault[1]] = 1.0 - fault[2]
        return u

    return inputs
