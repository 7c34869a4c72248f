"""A team's mission and a controller for point-mass vehicles (issue 20, docs/team.md).

The mission: each vehicle flies a 7th-order (minimum-snap, eqs. 11-13) pull path from its
start to a point ``pull_gap`` short of its formation point above the load,
``r_L0 + L_i q_i^d``; then it climbs along its cable's direction at ``take_up_speed``
until every cable is taut (the single vehicle's take-up: the jerks are gentle, and the
load stays resting while the tensions build); from then on the load follows the
11th-order transport path (eqs. 14-16) to its target, the formation kept around it. The
formation directions ``q_i^d`` (from the load to vehicle ``i``) are spread evenly in
azimuth at ``formation_angle`` from the vertical.

The controller, for vehicles whose force is commanded (the slow model's team):

- pull: each vehicle's own position law, ``F_i = m_Qi (r̈_i^d + g e_3) - k_q e_i - k_v ė_i``;
- transport: the load's desired cable force ``F^d = m_L (r̈_L^d + g e_3) - k_L e_L -
  k_Lv ė_L`` is shared among the cables, ``F^d = Σ T_i^d q_i^d`` (least norm, tensions
  held at ``T_min`` or more), and each vehicle keeps its formation point around the
  actual load, ``r_Qi^d = r_L + L_i q_i^d``, with its share as feedforward:
  ``F_i = m_Qi (r̈_L^d + g e_3) - k_q (r_Qi - r_Qi^d) - k_v (v_Qi - v_L) + T_i^d q_i^d``.

With the vehicles on their formation points the cables are along ``q_i^d`` and their
tensions are the commanded shares, so the load's error obeys ``m_L ë_L = -k_L e_L - k_Lv
ė_L`` (the load law of Lee, Sreenath and Kumar, CDC 2013, with their tension
distribution reduced to fixed directions; their direction control on S² and the
vehicles' attitude come with the design-model and OS4 vehicles).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slungload.controllers import cooperative as co
from slungload.controllers.team_law import TRANSPORT_TERMS, attitude_layer, transport_law
from slungload.trajectories import MinDerivativePath, evaluate_into


def formation_directions(n: int, angle: float, heading: float = 0.0) -> np.ndarray:
    """Unit vectors from the load to each vehicle, evenly spread around the vertical.

    Parameters
    ----------
    n : int
        Vehicles, 1 to 6 (one vehicle: straight above the load).
    angle : float
        Angle from the vertical (rad), in [0, pi/2).
    heading : float, optional
        Azimuth of vehicle 0 (rad). Default: 0.

    Returns
    -------
    numpy.ndarray
        Shape (n, 3).

    Raises
    ------
    ValueError
        If ``n`` or ``angle`` is out of range.
    """
    if not (isinstance(n, int) and 1 <= n <= 6):
        raise ValueError(f"n: must be a whole number from 1 to 6 (got {n!r})")
    if not 0.0 <= angle < np.pi / 2:
        raise ValueError(f"formation_angle: must be in [0, pi/2) rad (got {angle!r})")
    if n == 1:
        angle = 0.0
    az = heading + np.arange(n) * 2.0 * np.pi / n
    s = np.sin(angle)
    return np.stack([s * np.cos(az), s * np.sin(az), np.full(n, np.cos(angle))], axis=1)


@dataclass(frozen=True)
class TeamMission:
    """Where the team starts, where the load goes, and when.

    Attributes
    ----------
    quad_start : numpy.ndarray
        Vehicle start positions (m), shape (n, 3).
    load_start : numpy.ndarray
        Load start (m), on the surface, shape (3,).
    target : numpy.ndarray
        The load's target (m), shape (3,).
    L : numpy.ndarray
        Cable lengths (m), shape (n,).
    formation_angle : float
        Cables' angle from the vertical in the formation (rad).
    t_pull : float
        Duration of the pull paths (s).
    t_transport : float
        Duration of the transport path (s).
    pull_gap : float
        The pull paths end this far short of each cable's length (m).
    take_up_speed : float
        Then the vehicles climb along their cables at this speed (m/s) until all are taut.
    taut_tolerance : float
        A cable within this of its length at a period's start counts as taut for the
        switch to the transport (m; the single vehicle's ``integration.taut_tolerance``):
        the vehicles' held inputs can slacken a cable for a moment after its jerk.
    """

    quad_start: np.ndarray
    load_start: np.ndarray
    target: np.ndarray
    L: np.ndarray
    formation_angle: float = 0.5
    t_pull: float = 6.0
    t_transport: float = 20.0
    pull_gap: float = 0.02
    take_up_speed: float = 0.02
    taut_tolerance: float = 1e-3


class TeamController:
    """The controller of the module doc, as ``forces(t, y)`` for
    :func:`slungload.simulation.team_reference.fly_team_reference`.

    Parameters
    ----------
    mission : TeamMission
        The mission.
    mQ : numpy.ndarray
        Vehicle masses (kg), shape (n,).
    mL : float
        Load mass (kg).
    g : float, optional
        Gravity (m/s²). Default: 9.81.
    w_vehicle, w_load : float, optional
        Natural frequencies (rad/s) of the vehicles' and the load's error dynamics
        (damping 1 for the vehicles, 0.9 for the load). Default: 6 and 1.5.
    t_min : float, optional
        Smallest tension a cable is asked for (N). Default: 0.05.
    """

    def __init__(
        self,
        mission: TeamMission,
        mQ: np.ndarray,
        mL: float,
        g: float = 9.81,
        w_vehicle: float = 6.0,
        w_load: float = 1.5,
        t_min: float = 0.05,
    ) -> None:
        self.m = mission
        self.mQ = np.asarray(mQ, float)
        self.mL = float(mL)
        self.g = g
        n = self.mQ.size
        self.n = n
        self.q = formation_directions(n, mission.formation_angle)
        self.kq, self.kv = self.mQ * w_vehicle**2, self.mQ * 2.0 * w_vehicle
        self.kL, self.kLv = mL * w_load**2, mL * 2.0 * 0.9 * w_load
        self.t_min = t_min
        self.replan(mission.load_start)
        #: when the transport began (s): the first period after the pull with every
        #: cable at its length (None before)
        self.t_switch: float | None = None
        self.transport = MinDerivativePath(
            mission.load_start, mission.target, 6, mission.t_transport
        )
        self.Q = self.q.T  # (3, n): F^d = Q T^d

    def replan(self, load_start: np.ndarray) -> None:
        """The pull paths (7th order, eqs. 11-13, from each vehicle's start) to the
        formation points ``pull_gap`` short of each cable's length above ``load_start``
        (m), the load's position as planned (the cooperative controller plans from where
        the load and the vehicles are at its first call, ``controllers.cooperative``).

        Parameters
        ----------
        load_start : numpy.ndarray
            Where the load rests (m), shape (3,).
        """
        ms = self.m
        start = ms.quad_start
        self.ends = np.asarray(load_start, float) + (ms.L - ms.pull_gap)[:, None] * self.q
        self.pull = [MinDerivativePath(start[i], self.ends[i], 4, ms.t_pull) for i in range(self.n)]

    def tensions(self, F: np.ndarray) -> np.ndarray:
        """The cables' shares ``T^d`` (N) of the load's desired cable force ``F`` (N):
        least norm with ``Σ T_i q_i^d = F``, then held at ``t_min`` or more."""
        T, *_ = np.linalg.lstsq(self.Q, F, rcond=None)
        return np.maximum(T, self.t_min)

    def pull_reference(self, t: float, t_hold: float | None = None) -> np.ndarray:
        """Each vehicle's reference (m, m/s, m/s², shape (n, 3, 3): position, velocity,
        acceleration) along its pull path, and from ``t_pull`` on along the take-up (along
        its formation direction at ``take_up_speed``); from ``t_hold`` (s) on the
        take-up's point is held still (the cooperative controller's references, with a
        clock of each vehicle's own, are ``controllers.cooperative.vehicle_reference``)."""
        held = t >= self.m.t_pull and t_hold is not None and t >= t_hold
        tau = t_hold if held else t
        out = np.zeros((self.n, 3, 3))
        for i in range(self.n):
            if tau < self.m.t_pull:
                if held:
                    out[i, 0] = self.pull[i](tau)[0]
                else:
                    out[i] = self.pull[i](tau, 2)
            else:
                v = self.m.take_up_speed * self.q[i]
                out[i, 0] = self.ends[i] + v * (tau - self.m.t_pull)
                if not held:
                    out[i, 1] = v
        return out

    def pull_forces(
        self,
        t: float,
        rQ: np.ndarray,
        vQ: np.ndarray,
        t_hold: float | None = None,
    ) -> np.ndarray:
        """Each vehicle's position law (N, shape (n, 3)) along :meth:`pull_reference`:
        ``F_i = m_Qi (r̈_i^d + g e_3) - k_q e_i - k_v ė_i``."""
        p = self.pull_reference(t, t_hold)
        e3 = np.array([0.0, 0.0, 1.0])
        return (
            self.mQ[:, None] * (p[:, 2] + self.g * e3)
            - self.kq[:, None] * (rQ - p[:, 0])
            - self.kv[:, None] * (vQ - p[:, 1])
        )

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        n = self.n
        rQ = y[: 3 * n].reshape(n, 3)
        vQ = y[3 * n : 6 * n].reshape(n, 3)
        rL, vL = y[6 * n : 6 * n + 3], y[6 * n + 3 : 6 * n + 6]
        e3 = np.array([0.0, 0.0, 1.0])
        if self.t_switch is None and t >= self.m.t_pull:
            d = np.linalg.norm(rQ - rL, axis=1)
            if (d >= self.m.L - self.m.taut_tolerance).all():
                self.t_switch = t
        if self.t_switch is None:
            return self.pull_forces(t, rQ, vQ)
        p = self.transport(t - self.t_switch, 2)
        Fd = self.mL * (p[2] + self.g * e3) - self.kL * (rL - p[0]) - self.kLv * (vL - p[1])
        T = self.tensions(Fd)
        ref = rL + self.m.L[:, None] * self.q
        return (
            self.mQ[:, None] * (p[2] + self.g * e3)
            - self.kq[:, None] * (rQ - ref)
            - self.kv[:, None] * (vQ - vL)
            + T[:, None] * self.q
        )


class DesignTeamController:
    """:class:`TeamController`'s thrust vectors flown by design-model quadrotors.

    Each vehicle turns its commanded thrust vector ``F_i`` into a desired attitude (eqs.
    34-35: ``q_z^d = F_i/|F_i|`` and the yaw), tracks it with the paper's attitude law
    (eqs. 37-42, no feedforward of ``Ω_d``), takes the thrust ``U_i = F_i · R_i e_3`` and
    allocates its rotors (eq. 1 inverted), as the paper's pull law does for one vehicle.

    Parameters
    ----------
    base : TeamController
        The team's thrust vectors.
    P : numpy.ndarray
        The design model's parameters (layout ``P_*``), shared by the vehicles.
    gains : tuple of float
        The attitude law's ``(k_ψR, k_EψR, C_ψR)`` (effective values, 1/s and 1/s²).
    yaw : float, optional
        Desired yaw of every vehicle (rad). Default: 0.
    """

    def __init__(
        self,
        base: TeamController,
        P: np.ndarray,
        gains: tuple[float, float, float],
        yaw: float = 0.0,
    ) -> None:
        self.base, self.P, self.gains, self.yaw = base, np.asarray(P, float), gains, yaw

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        n = self.base.n
        F = np.ascontiguousarray(self.base(t, y), float)
        w = np.empty((n, 4))
        k, kE, C = self.gains
        attitude_layer(F, np.ascontiguousarray(y, float), self.P, k, kE, C, float(self.yaw), w)
        return w

    def torque(self, F: np.ndarray, R: np.ndarray, Om: np.ndarray) -> np.ndarray:
        """One vehicle's attitude torque (N m) for its thrust vector ``F`` (N): eqs.
        34-35 for ``R_d``, eqs. 37-42 with no ``Ω_d`` feedforward.

        Parameters
        ----------
        F : numpy.ndarray
            Thrust vector (N), shape (3,).
        R : numpy.ndarray
            Its rotation body to inertial, shape (3, 3).
        Om : numpy.ndarray
            Its body angular velocity (rad/s), shape (3,).

        Returns
        -------
        numpy.ndarray
            The torque (N m), shape (3,).
        """
        from slungload.geometry import desired_rotation

        zero = np.zeros(3)
        return self._track(R, Om, desired_rotation(F / np.linalg.norm(F), self.yaw), zero, zero)

    def _track(self, R, Om, Rd, Omd, Omd_dot) -> np.ndarray:
        """The paper's attitude law (eqs. 37-42) toward ``R_d`` with feedforward ``Ω_d``,
        ``Ω̇_d`` (rad/s, rad/s²), this layer's gains and the model's inertia; the torque
        (N m)."""
        from slungload.controllers.attitude import attitude_control
        from slungload.models import layout as ly

        J = self.P[ly.P_JXX : ly.P_JXX + 3].copy()
        k, kE, C = self.gains
        return attitude_control(R.copy(), Om.copy(), Rd, Omd, Omd_dot, k, kE, C, J)[0]


class MotorAwareTeamController(DesignTeamController):
    """:class:`DesignTeamController` for vehicles whose motors lag (OS4): the
    motor-aware controller's lead (MA1), climb loss (MA2), command filter (MA3) and
    torque observer (MA5), vehicle by vehicle, by the single vehicle's functions.

    Each vehicle's rotor speeds ``ω_d`` (eq. 1 inverted for the thrust ``U_i`` plus the
    climb loss ``c q_z·v_Q``, MA2, :func:`slungload.controllers.motor_aware.climb_loss`)
    are replaced by the lead's commands ``c = sat(ω̂ + K (ω_d - ω̂))`` on the motor
    command's grid (MA1, :func:`slungload.controllers.motor_aware.lead_commands_into`,
    the single vehicle's functions). The model ``ω̂`` of each motor, ``τ dω̂/dt = c - ω̂``,
    is advanced exactly over the time since the last call with the command then held
    (``ω̂ ← c + (ω̂ - c) e^{-Δt/τ}``): a discrete state of the controller, not one of
    the plant's. With ``G_CF_W`` > 0 the attitude law tracks the command filter's
    attitude ``R_c`` with its exact rates (MA3, :meth:`filtered_torque`), the filter
    driven by the raw direction ``F_i/|F_i|`` and stepped exactly over each period (a
    matrix exponential; the direction is held). With ``G_TOBS`` > 0 the torque
    observer's estimate is taken off the torque (MA5,
    :func:`slungload.controllers.motor_aware.torque_compensation_into`), its state
    stepped by forward Euler at the rate of
    :func:`slungload.controllers.motor_aware.state_rates_into`. The gains are the
    mission's ``[gains.motor]`` (``simulation.packing.gain_vector``; ``[controller] name
    = "motor-aware"``).

    Parameters
    ----------
    base : CooperativeController or TeamController
        The team's thrust vectors.
    P : numpy.ndarray
        The controller's (design) model of a vehicle (layout ``P_*``).
    gains : tuple of float
        The attitude law's ``(k_ψR, k_EψR, C_ψR)`` (effective values).
    Gn : numpy.ndarray
        The gain vector (layout ``G_*``).
    w0 : float
        The rotor speed (rad/s) the motors and their model start at.
    yaw : float, optional
        Desired yaw (rad). Default: 0.
    """

    def __init__(
        self,
        base: TeamController,
        P: np.ndarray,
        gains: tuple[float, float, float],
        Gn: np.ndarray,
        w0: float,
        yaw: float = 0.0,
    ) -> None:
        from slungload.models import layout as ly

        super().__init__(base, P, gains, yaw)
        self.Gn = np.asarray(Gn, float)
        self.w_model = np.full((base.n, 4), float(w0))
        self.held = self.w_model.copy()
        self.t_last = 0.0
        self._x = np.zeros(ly.NX)
        #: the command filter's state (MA3) per vehicle: direction and rate, shape (n, 6)
        self.filt = np.zeros((base.n, 6))
        self.filt[:, 2] = 1.0
        self.raw = self.filt[:, :3].copy()  # the raw direction held since the last call
        self._step: dict[float, np.ndarray] = {}
        #: MA5's observer state per vehicle (N m s, body frame) and its last rate
        self.z_obs = np.zeros((base.n, 3))
        self.z_rate = np.zeros((base.n, 3))
        self._J = self.P[ly.P_JXX : ly.P_JXX + 3].copy()
        self._u = np.zeros(ly.NU)
        self._dx = np.zeros(ly.NX)

    def _filter_step(self, h: float) -> np.ndarray:
        """The exact step of MA3's filter over ``h`` (s) with its input held: the 3 × 3
        matrix exponential of ``[[A, B], [0, 0]] h`` per axis (``A = [[0, 1], [-w², -2ζw]]``,
        ``B = [0, w²]``)."""
        from scipy.linalg import expm

        from slungload.models import layout as ly

        key = round(h, 12)
        if key not in self._step:
            w, z = self.Gn[ly.G_CF_W], self.Gn[ly.G_CF_Z]
            M = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * z * w, w * w], [0.0, 0.0, 0.0]])
            self._step[key] = expm(M * h)
        return self._step[key]

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        from slungload.controllers.motor_aware import (
            climb_loss,
            lead_commands_into,
            state_rates_into,
            torque_compensation_into,
        )
        from slungload.models import layout as ly
        from slungload.models.design import allocate
        from slungload.models.team_vehicles import attitudes

        n = self.base.n
        h = t - self.t_last
        self.w_model = self.held + (self.w_model - self.held) * np.exp(-h / self.Gn[ly.G_TAU_M])
        filtered = self.Gn[ly.G_CF_W] > 0.0
        if filtered and h > 0.0:
            E = self._filter_step(h)
            p, v = self.filt[:, :3].copy(), self.filt[:, 3:].copy()
            self.filt[:, :3] = E[0, 0] * p + E[0, 1] * v + E[0, 2] * self.raw
            self.filt[:, 3:] = E[1, 0] * p + E[1, 1] * v + E[1, 2] * self.raw
        self.z_obs += h * self.z_rate
        F = self.base(t, y)
        R, Om = attitudes(y, n)
        x = self._x
        w = np.empty((n, 4))
        for i in range(n):
            if filtered:
                self.raw[i] = F[i] / np.linalg.norm(F[i])
                x[ly.CF : ly.CF + 6] = self.filt[i]
                tau = self.filtered_torque(x, self.raw[i], R[i], Om[i])
            else:
                tau = self.torque(F[i], R[i], Om[i])
            x[ly.ROT : ly.ROT + 9] = R[i].ravel()
            x[ly.VQ : ly.VQ + 3] = y[3 * n + 3 * i : 3 * n + 3 * i + 3]
            x[ly.OMG : ly.OMG + 3] = Om[i]
            x[ly.CM : ly.CM + 4] = self.w_model[i]
            x[ly.XR : ly.XR + 3] = self.z_obs[i]
            torque_compensation_into(x, Om[i], self._J, self.Gn, tau)  # MA5 (0: unchanged)
            U = float(F[i] @ R[i][:, 2]) + climb_loss(x, self.Gn)
            w[i], _ = allocate(U, tau, self.P)
            lead_commands_into(x, self.P, self.Gn, w[i])
            # MA5's state rate at this state (its motor model as it is now), taken over
            # the coming period by forward Euler at the next call
            self._u[ly.U_W : ly.U_W + 4] = w[i]
            state_rates_into(x, self._u, self.Gn, self.P, self._dx)
            self.z_rate[i] = self._dx[ly.XR : ly.XR + 3]
        self.held, self.t_last = w.copy(), t
        return w

    def filtered_torque(
        self, x: np.ndarray, b: np.ndarray, R: np.ndarray, Om: np.ndarray
    ) -> np.ndarray:
        """One vehicle's attitude torque (N m) tracking the command filter's attitude
        ``R_c`` with its exact ``Ω_c``, ``Ω̇_c`` (MA3,
        :func:`slungload.controllers.motor_aware.filtered_attitude_into`; the filter's
        state in ``x[CF : CF + 6]``, driven by the raw direction ``b``).

        Parameters
        ----------
        x : numpy.ndarray
            A single vehicle's state (layout ``NX``) holding the filter's state.
        b : numpy.ndarray
            The raw thrust direction, shape (3,).
        R : numpy.ndarray
            The vehicle's rotation, shape (3, 3).
        Om : numpy.ndarray
            Its body angular velocity (rad/s), shape (3,).

        Returns
        -------
        numpy.ndarray
            The torque (N m), shape (3,).
        """
        from slungload.controllers.motor_aware import FILTER_ROWS, filtered_attitude_into

        Rc, Omc, Omc_dot = np.empty((3, 3)), np.empty(3), np.empty(3)
        work = np.empty((FILTER_ROWS, 3))
        filtered_attitude_into(x, b, self.yaw, self.Gn, Rc, Omc, Omc_dot, work)
        return self._track(R, Om, Rc, Omc, Omc_dot)


#: the load counts as off the surface once this far above where it rested (m)
LIFT_DETECT = 1e-6


def formation_tensions(mL: float, g: float, q_f: np.ndarray) -> np.ndarray:
    """Each cable's tension when the load hangs still under the formation ``q_f``.

    For an evenly spread formation ``Σ_i T_0i q_i^f = m_L g e_3`` with equal
    ``T_0i = m_L g / (n cos θ)`` (one vehicle: ``m_L g``).

    Parameters
    ----------
    mL : float
        Load mass (kg).
    g : float
        Gravity (m/s²).
    q_f : numpy.ndarray
        The formation's unit directions, shape (n, 3) (:func:`formation_directions`).

    Returns
    -------
    numpy.ndarray
        ``T_0`` (N), shape (n,).
    """
    n = q_f.shape[0]
    return np.full(n, mL * g / (n * q_f[0, 2]))


def tension_distribution(A: np.ndarray, T0: np.ndarray, q_f: np.ndarray) -> np.ndarray:
    """The cables' desired force vectors ``μ_i^d`` for the load's
    desired cable force ``A`` (N): ``Σ_i μ_i^d = A`` with the least change from the hover
    formation, ``μ_i^d = T_0i q_i^f + (A - Σ_j T_0j q_j^f)/n``.

    This is Lee, Sreenath and Kumar's distribution (CDC 2013, their eq. for ``μ_d``: the
    minimum-norm part ``Pᵀ(PPᵀ)⁻¹A`` plus a null-space part), with the null-space part
    chosen to hold the formation: the minimiser of ``Σ |μ_i - T_0i q_i^f|²`` under
    ``Σ μ_i = A``. Linear in ``A``, so its derivatives are ``Ȧ/n``, ``Ä/n``.

    Parameters
    ----------
    A : numpy.ndarray
        The load's desired cable force (N), shape (3,).
    T0 : numpy.ndarray
        The formation's hanging tensions (N), shape (n,) (:func:`formation_tensions`).
    q_f : numpy.ndarray
        The formation's unit directions, shape (n, 3).

    Returns
    -------
    numpy.ndarray
        ``μ^d`` (N), shape (n, 3).
    """
    n = q_f.shape[0]
    base = T0[:, None] * q_f
    return base + (np.asarray(A, float) - base.sum(axis=0)) / n


class CooperativeController:
    """Lee, Sreenath and Kumar's controller for a point-mass load on ``n`` cables (CDC
    2013), as ``forces(t, y)`` for the hybrid reference: each vehicle's thrust vector
    (N, shape (n, 3)); derivation and notation in docs/team.md.

    Pull and take-up: each vehicle's position law along its own path, as
    :class:`TeamController`. Transport, with ``q_i`` from the load to vehicle ``i``,
    ``ω_i = q_i × q̇_i`` and ``l_i = |r_Qi - r_L|``:

    - the load's desired cable force ``A = m_L (r̈_L^d + g e_3) - k_x e_L - k_v ė_L``,
      shared by :func:`tension_distribution` into ``μ_i^d``, each cable's desired
      direction ``q_i^d = μ_i^d/|μ_i^d|`` and its tension ``T_i^d = μ_i^d · q_i``;
    - the load's acceleration those tensions give, ``a = Σ T_j^d q_j / m_L - g e_3``;
    - each cable's direction on S², ``ε_i = q_i^d × q_i``, ``e_ωi = ω_i + q̂_i² ω_i^d``,
      ``ω̇_i^c = -k_q ε_i - k_ω e_ωi + ω̇_i^d - (q_i·ω̇_i^d) q_i - (q_i·ω_i^d) q̇_i``;
    - ``u_i = m_Qi (a + g e_3) + (T_i^d - m_Qi l_i |ω_i|²) q_i + m_Qi l_i ω̇_i^c × q_i``.

    With point-mass vehicles and every cable taut this makes each tension ``T_i^d`` and
    each cable's angular acceleration ``ω̇_i^c`` exactly (the constrained solve has one
    solution), so ``V_i = k_q (1 - q_i^d·q_i) + ½|e_ωi|²`` obeys ``V̇_i = -k_ω |e_ωi|²``;
    with ``q_i = q_i^d`` the load's error obeys ``m_L ë_L = -k_x e_L - k_v ė_L``. The
    desired directions' ``ω_i^d = q_i^d × q̇_i^d`` and ``ω̇_i^d = q_i^d × q̈_i^d`` are exact:
    ``A``'s derivatives need the load's acceleration and its rate, which the law fixes
    (``a`` and its derivative along the constrained motion).

    Parameters
    ----------
    mission : TeamMission
        The mission.
    mQ : numpy.ndarray
        Vehicle masses (kg), shape (n,).
    mL : float
        Load mass (kg).
    g : float, optional
        Gravity (m/s²). Default: 9.81.
    w_vehicle : float, optional
        Natural frequency (rad/s) of each vehicle's position error in the pull (damping
        1). Default: 6.
    w_load, zeta_load : float, optional
        The load's error dynamics (rad/s, and damping). Default: 1.5, 0.9.
    w_cable, zeta_cable : float, optional
        Each cable direction's error dynamics (``k_q = w²``, ``k_ω = 2 ζ w``). Default: 6, 1.
    lift_height : float, optional
        The raise goes on until the load is this far above its start (m); then the
        transport begins, its path starting where the load is. Default: 1e-3.
    switch_blend : float, optional
        At the switch the raise's forces hand over to the transport law's over this
        time (s), along the same quintic. Default: 0.5.
    lift_ramp, lift_margin : float, optional
        The raise: once every cable has been found taut (below), the take-up's points
        are held and each vehicle adds a pull along its cable that rises to
        ``(1 + lift_margin) T_0i`` over ``lift_ramp`` s. Default: 1 s, 0.05.
    taut_tolerance : float, optional
        Without load cells (no :meth:`sense` call), a cable this close to the length the
        controller believes counts as taut for the raise (m), all of them at one
        period's start after the pull. Default: 1e-6. With load cells (session 18), a
        vehicle's pull or take-up point is held while its cable's reading is above zero
        at a period's start (within the pull too), and goes on when it falls back to
        zero; the raise begins after the pull at the first period's start at which every
        cable reads a tension, whatever its length.
    integral_gain : float, optional
        Integral action on the load's error, beyond LSK: ``A`` gets ``-k_i ξ``,
        ``ξ̇ = e_L`` (a rectangle per period, with the error at its start),
        ``k_i = m_L · integral_gain`` (1/s³); with the load's gains the error's loop
        ``s³ + 2ζw s² + w² s + k_i/m_L`` is Hurwitz for ``integral_gain < 2 ζ w³``.
        Default: 0 (LSK's law).
    integral_limit : float, optional
        Each component of ``ξ`` (and of ``ξ_Q``) stops at this (m s). Default: 1.
    vehicle_integral_gain : float, optional
        Integral action on each vehicle's error in the pull, the take-up and the raise,
        beyond LSK: ``F_i`` gets ``-m_Qi k ξ_Qi``, ``ξ̇_Qi = e_i`` (a rectangle per period),
        ``k`` in 1/s³; the vehicle's loop ``s³ + 2w s² + w² s + k`` is Hurwitz for
        ``k < 2 w³`` (``w = w_vehicle``). For vehicles whose thrust the controller's
        model misjudges (OS4: its blade-element hover thrust and buoyancy against
        ``c_T ω²``, a height offset of about 9 mm at ``w = 3``). Default: 0.
    weigh_load : bool, optional
        The transport flies the load mass the raise pulled when the load left the
        surface. Default: False.
    vehicle_trim : bool, optional
        The transport keeps each vehicle's integral force ``-m_Qi k ξ_Qi`` as it was at
        the switch (the vehicle's weight error, or thrust error, that the pull learned),
        instead of letting it fade out with the pull law's forces (session 18: vehicles
        whose mass differs from the controller's). Default: False.
    """

    def __init__(
        self,
        mission: TeamMission,
        mQ: np.ndarray,
        mL: float,
        g: float = 9.81,
        w_vehicle: float = 6.0,
        w_load: float = 1.5,
        zeta_load: float = 0.9,
        w_cable: float = 6.0,
        zeta_cable: float = 1.0,
        lift_height: float = 1e-3,
        switch_blend: float = 0.5,
        lift_ramp: float = 1.0,
        lift_margin: float = 0.05,
        taut_tolerance: float = 1e-6,
        integral_gain: float = 0.0,
        integral_limit: float = 1.0,
        vehicle_integral_gain: float = 0.0,
        weigh_load: bool = False,
        vehicle_trim: bool = False,
    ) -> None:
        self.pull_law = TeamController(mission, mQ, mL, g, w_vehicle, w_load)
        self.m, self.mQ, self.g = mission, self.pull_law.mQ, g
        n = self.n = self.pull_law.n
        self.q_f = self.pull_law.q
        self.lift_height = float(lift_height)
        self.lift_ramp, self.lift_margin = float(lift_ramp), float(lift_margin)
        self.blend = float(switch_blend)
        self.taut_tolerance = float(taut_tolerance)
        self.weigh = bool(weigh_load)
        if not (np.isfinite(integral_gain) and integral_gain >= 0.0):
            raise ValueError(f"integral_gain: must be finite and >= 0 1/s³ (got {integral_gain!r})")
        if not (np.isfinite(integral_limit) and integral_limit > 0.0):
            raise ValueError(f"integral_limit: must be finite and > 0 m s (got {integral_limit!r})")
        k_max = 2.0 * w_vehicle**3
        if not (np.isfinite(vehicle_integral_gain) and 0.0 <= vehicle_integral_gain < k_max):
            raise ValueError(
                f"vehicle_integral_gain: must be in [0, 2 w_vehicle³ = {k_max:g}) 1/s³"
                f" (got {vehicle_integral_gain!r})"
            )
        self.xi_limit = float(integral_limit)
        self.ki_Q = self.mQ * float(vehicle_integral_gain)
        #: the transport keeps each vehicle's integral force as it was at the switch
        self.vehicle_trim = bool(vehicle_trim)
        self.kq, self.kw = w_cable**2, 2.0 * zeta_cable * w_cable
        # the compiled state (controllers.cooperative): times not reached yet are NaN
        sc = np.zeros(co.NSC)
        sc[[co.S_T_RAISE, co.S_T_SWITCH, co.S_F_LIFT, co.S_T_CLOCK, co.S_T_LAST]] = np.nan
        sc[co.S_T_LAST_Q] = np.nan
        mL = float(mL)
        sc[co.S_ML] = mL
        sc[co.S_KX], sc[co.S_KV] = mL * w_load**2, mL * 2.0 * zeta_load * w_load
        sc[co.S_KI] = mL * float(integral_gain)
        sv = np.zeros((n, co.NSV))
        sv[:, co.V_MOVING] = 1.0
        sv[:, co.V_T_TAUT] = np.nan
        sv[:, co.V_T0] = formation_tensions(mL, g, self.q_f)
        par = np.zeros(co.NPAR)
        par[co.P_T_PULL], par[co.P_T_TRANS] = mission.t_pull, mission.t_transport
        par[co.P_TAKE_UP], par[co.P_GAP] = mission.take_up_speed, mission.pull_gap
        par[co.P_LIFT_H], par[co.P_LIFT_RAMP] = self.lift_height, self.lift_ramp
        par[co.P_LIFT_MARGIN], par[co.P_BLEND] = self.lift_margin, self.blend
        par[co.P_TAUT_TOL], par[co.P_XI_LIMIT], par[co.P_G] = self.taut_tolerance, self.xi_limit, g
        par[co.P_KQ], par[co.P_KW] = self.kq, self.kw
        par[co.P_WEIGH], par[co.P_TRIM] = float(self.weigh), float(self.vehicle_trim)
        par[co.P_LIFT_DETECT] = LIFT_DETECT
        par[co.P_TARGET : co.P_TARGET + 3] = mission.target
        pv = np.zeros((n, co.NPV))
        pv[:, co.Q_MQ], pv[:, co.Q_KQ], pv[:, co.Q_KV] = self.mQ, self.pull_law.kq, self.pull_law.kv
        pv[:, co.Q_L] = mission.L
        pv[:, co.Q_QF : co.Q_QF + 3] = self.q_f
        pv[:, co.Q_KIQ] = self.ki_Q
        #: the compiled state and parameters: scalars, per vehicle, the pull paths' and the
        #: transport path's coefficients (``controllers.cooperative``'s layout)
        self.sc, self.sv, self.par, self.pv = sc, sv, par, pv
        self.pull_c = np.zeros((n, 3, 8))
        self.trans_c = np.zeros((3, 12))
        #: the compiled step's scratch
        self.cw = co.step_workspace(n)
        #: each cable's latest load-cell reading (N, shape (n,); None: no load cells)
        self.tension_reading: np.ndarray | None = None

    # --- the state, read as the class has always given it ------------------------------
    def _time(self, slot: int) -> float | None:
        v = self.sc[slot]
        return None if np.isnan(v) else float(v)

    @property
    def t_raise(self) -> float | None:
        """When every cable was found taut and the raise began (s; None before)."""
        return self._time(co.S_T_RAISE)

    @property
    def t_switch(self) -> float | None:
        """When the transport began (s): the first period of the take-up that finds the
        load ``lift_height`` above its start (None before)."""
        return self._time(co.S_T_SWITCH)

    @property
    def f_lift(self) -> float | None:
        """The raise's fraction of ``T_0`` when the load was first seen off the surface."""
        return self._time(co.S_F_LIFT)

    @property
    def t_taut(self) -> np.ndarray:
        """When each cable's load cell first read a tension (s, shape (n,); NaN before)."""
        return self.sv[:, co.V_T_TAUT]

    @property
    def clock(self) -> np.ndarray:
        """With load cells, each vehicle's own time along its pull and take-up (s)."""
        return self.sv[:, co.V_CLOCK]

    @property
    def moving(self) -> np.ndarray:
        """Whether each vehicle's point moves over the period that begins (load cells)."""
        return self.sv[:, co.V_MOVING] != 0.0

    @property
    def load_seen(self) -> np.ndarray | None:
        """Where the load was at the first call (m): the pull paths go above it."""
        return self.sc[co.S_SEEN_AT : co.S_SEEN_AT + 3] if self.sc[co.S_SEEN] else None

    @property
    def xi(self) -> np.ndarray:
        """The load's error integral ξ (m s), shape (3,)."""
        return self.sc[co.S_XI : co.S_XI + 3]

    @property
    def xi_Q(self) -> np.ndarray:
        """Each vehicle's error integral in the pull, take-up and raise (m s), (n, 3)."""
        return self.sv[:, co.V_XIQ : co.V_XIQ + 3]

    @property
    def mL(self) -> float:
        """The load mass the transport flies (kg)."""
        return float(self.sc[co.S_ML])

    @property
    def T0(self) -> np.ndarray:
        """The formation's hanging tensions for that mass (N), shape (n,)."""
        return self.sv[:, co.V_T0]

    @property
    def kx(self) -> float:
        return float(self.sc[co.S_KX])

    @property
    def kv(self) -> float:
        return float(self.sc[co.S_KV])

    @property
    def ki(self) -> float:
        return float(self.sc[co.S_KI])

    @property
    def transport(self) -> MinDerivativePath:
        """The load's transport path (eqs. 14-16): from where the load was at the switch
        (before it: from its planned start) to the target."""
        start = self.sc[co.S_TRANS_START : co.S_TRANS_START + 3]
        if self.t_switch is None:
            return self.pull_law.transport
        return MinDerivativePath(start.copy(), self.m.target, 6, self.m.t_transport)

    @property
    def ends(self) -> np.ndarray:
        """Each vehicle's formation point short of its cable (m), shape (n, 3), as the
        first call planned it."""
        if not self.sc[co.S_SEEN]:
            return self.pull_law.ends
        return self.sv[:, co.V_END : co.V_END + 3]

    @property
    def pull(self) -> list[MinDerivativePath]:
        """Each vehicle's pull path (eqs. 11-13) as the first call planned it."""
        if not self.sc[co.S_SEEN]:
            return self.pull_law.pull
        m = self.m
        return [
            MinDerivativePath(self.sv[i, co.V_START : co.V_START + 3].copy(),
                              self.sv[i, co.V_END : co.V_END + 3].copy(), 4, m.t_pull)
            for i in range(self.n)
        ]  # fmt: skip

    def sense(self, tensions: np.ndarray) -> None:
        """Take each cable's load-cell reading (N, shape (n,)) for the coming call: a
        cable is found taut at the first call after a reading above zero.

        Parameters
        ----------
        tensions : numpy.ndarray
            The readings (N), shape (n,): 0 for a slack cable.
        """
        T = np.asarray(tensions, float)
        if T.shape != (self.n,):
            raise ValueError(f"tensions: must be one reading per cable ({self.n}, got {T.shape})")
        self.tension_reading = T

    def start_transport(self, t: float, r_L: np.ndarray) -> None:
        """Begin the transport at ``t`` (s): the load's 11th-order path (eqs. 14-16) from
        ``r_L`` (m, where the load is then) to the target, in the mission's time."""
        co.start_transport(
            float(t), np.asarray(r_L, float), self.sc, self.sv, self.trans_c, self.par, self.pv,
            self.cw,
        )  # fmt: skip

    def set_load_mass(self, mL: float) -> None:
        """Fly the transport for a load of ``mL`` (kg): its hanging tensions ``T_0i``, and
        the load loop's gains ``k_x``, ``k_v``, ``k_i``, which go with its mass (the same
        frequencies).

        Parameters
        ----------
        mL : float
            The load's mass (kg), > 0.
        """
        if not (np.isfinite(mL) and mL > 0.0):
            raise ValueError(f"mL: must be finite and > 0 kg (got {mL!r})")
        co.set_load_mass(float(mL), self.sc, self.sv, self.par, self.pv)

    def transport_terms(self, t: float, y: np.ndarray) -> dict[str, np.ndarray]:
        """Every term of the transport law at ``(t, y)`` (the class doc's names): ``u``,
        ``mu``, ``T_d``, ``a``, ``q``, ``omega``, ``qdot``, ``q_d``, ``omega_d``,
        ``omega_d_dot``, ``eps``, ``e_omega``, ``omega_dot_c``, ``e_L``, ``edot_L``."""
        n = self.n
        rQ = np.ascontiguousarray(y[: 3 * n]).reshape(n, 3)
        vQ = np.ascontiguousarray(y[3 * n : 6 * n]).reshape(n, 3)
        rL = np.ascontiguousarray(y[6 * n : 6 * n + 3])
        vL = np.ascontiguousarray(y[6 * n + 3 : 6 * n + 6])
        p = np.empty((5, 3))  # r, v, a, jerk, snap of the load's path
        evaluate_into(self.trans_c, self.m.t_transport, t - self.t_switch, 4, p)
        terms = transport_law(
            p, rQ, vQ, rL, vL, self.mQ, self.mL, self.g, self.kx, self.kv, self.ki,
            self.xi.copy(), self.T0.copy(), self.q_f, self.kq, self.kw,
        )  # fmt: skip
        return dict(zip(TRANSPORT_TERMS, terms, strict=True))

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        F = np.empty((self.n, 3))
        cells = self.tension_reading
        co.cooperative_step(
            float(t), np.ascontiguousarray(y, float), cells is not None,
            np.zeros(self.n) if cells is None else cells, self.sc, self.sv, self.pull_c,
            self.trans_c, self.par, self.pv, F, self.cw,
        )  # fmt: skip
        return F
