"""A team's mission from a mission file (``[[quadrotors]]`` and ``[team]``, issue 20):
its set-up, its flight by the hybrid reference, its time series and its metrics
(docs/team.md).

The vehicles share ``[quadrotor]``'s parameters (each may set its own mass, but not on
OS4, whose airframe is ``os4.parameter_set``'s), the load is ``[load]``, the surface
``[surface]``; each vehicle flies a 7th-order pull path of ``pull.duration`` to its
formation point short of its cable's length, the take-up, and the load the 11th-order
transport path of ``transport.duration`` to ``transport.target``, then
``transport.hold`` at it. Lee, Sreenath and Kumar's controller
(:class:`slungload.controllers.team.CooperativeController`) flies them:

- on the design model through each vehicle's attitude law (``[gains.transport]``'s
  attitude gains) and rotors;
- on OS4 through the same attitude law and the motor-aware layer of ``[gains.motor]``
  (:class:`slungload.controllers.team.MotorAwareTeamController`: lead, climb loss,
  command filter, torque observer), each vehicle the OS4 evaluation model
  (:class:`slungload.models.team_vehicles.OS4Quadrotors`);
- on the slow model as point masses whose thrust vector is commanded (Sec. 4.4).

``[motor_fault]`` degrades a rotor of vehicle ``team.fault_vehicle`` (design and OS4;
the controller is not told).

``[wind]`` (steady plus Dryden gusts) blows on every body as on one vehicle
(:func:`team_wind`): the single vehicle's series (``simulation.packing.wind_array``,
seeded by ``wind.seed``), a function of time that every body feels the same, into the
vehicles' airframe drag (``[quadrotor] drag_area``, point masses and the design model)
or OS4's air-relative rotors and body drag, the load's drag (``[load] drag_area``) and
the resting load's friction (``[surface] friction``). The controller is not told.

Each cable carries a load cell (:class:`LoadCells`): at each period's start the
controller reads every cable's tension, the plant's (the wind's forces included), and
finds a cable taut by its reading rather than by the length it believes the cable has,
so the plant's cables may be longer or shorter than the controller's mission says
(Monte Carlo draws).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from slungload.config import Mission
from slungload.controllers.team import (
    CooperativeController,
    DesignTeamController,
    MotorAwareTeamController,
    TeamMission,
)
from slungload.models import layout as ly
from slungload.models.team_contact import team_accelerations
from slungload.models.team_vehicles import (
    DesignQuadrotors,
    OS4Quadrotors,
    PointMasses,
    os4_inputs,
    rotor_fault,
)
from slungload.simulation.team_kernel import load_cells
from slungload.simulation.team_reference import (
    MAX_PERIODS,
    Team,
    TeamFlight,
    TeamWind,
    flight_context,
    fly_team_reference,
    team_forces,
)

#: the plant models a team can fly on
TEAM_MODELS = ("design", "slow", "os4")


@dataclass
class TeamSetup:
    """Everything a team's flight needs, built from a mission.

    Attributes
    ----------
    mission : Mission
        The mission file's data.
    model : str
        ``"design"``, ``"slow"`` or ``"os4"``.
    team : Team
        Bodies and cables.
    plan : TeamMission
        Paths and the take-up.
    controller : CooperativeController
        The team's law (its phases and its transport path live here).
    commands : object
        What the reference asks each period: the controller, or on rotor vehicles its
        attitude and rotor wrapper (on OS4 with the thrust fractions, ``os4_inputs``).
    vehicles : PointMasses or DesignQuadrotors or OS4Quadrotors
        What an input does to a vehicle.
    y0 : numpy.ndarray
        The initial state.
    layer : DesignTeamController or None
        On rotor vehicles, the layer that turns the team's thrust vectors into rotor
        commands (on OS4 a :class:`MotorAwareTeamController`, with its motor models,
        command filters and torque observers); None on point masses.
    wind : TeamWind or None
        The plant's wind, the load's drag and friction (:func:`team_wind`).
    fault : tuple or None
        ``(vehicle, rotor, thrust_loss, time)`` of the plant's ``[motor_fault]`` on a
        rotor vehicle; None without one.
    """

    mission: Mission
    model: str
    team: Team
    plan: TeamMission
    controller: CooperativeController
    commands: Any
    vehicles: PointMasses | DesignQuadrotors | OS4Quadrotors
    y0: np.ndarray
    layer: DesignTeamController | None = None
    wind: TeamWind | None = None
    fault: tuple[int, int, float, float] | None = None
    #: the commands team_setup built: the compiled flight flies them (and only them)
    built: Any = None

    @property
    def n(self) -> int:
        """Vehicles."""
        return self.team.n


class LoadCells:
    """A load cell on each cable: ``commands`` as the reference asks it each period, with
    the controller told each cable's tension first (:meth:`CooperativeController.sense`).

    The reading at a period's start is the tension the plant's cable carries just before
    it (the state there and the input held over the period that ends), from the team's
    constrained solve in the modes those forces keep (the reference's own rule,
    ``team_kernel.contact_modes_core``): 0 for a slack cable. What it stands for is a load
    cell between each cable and its vehicle, read once a period; the controller does not
    learn the cable's length from it. Read until the raise begins (the controller uses
    it no longer; it costs a constrained solve a period).

    Parameters
    ----------
    commands : callable
        What the reference asks: ``commands(t, y)``, the vehicles' inputs.
    controller : CooperativeController
        The law told the readings.
    team : Team
        The plant's bodies and cables.
    vehicles : PointMasses or DesignQuadrotors or OS4Quadrotors
        What an input does to a vehicle.
    wind : TeamWind
        The plant's air (its forces are the plant's, as the reference's right-hand side
        has them: :func:`~slungload.simulation.team_reference.team_forces`).
    """

    def __init__(self, commands: Any, controller: CooperativeController, team: Team,
                 vehicles: Any, wind: TeamWind) -> None:  # fmt: skip
        self.commands, self.controller, self.team, self.vehicles, self.wind = (
            commands, controller, team, vehicles, wind
        )  # fmt: skip
        self.held: np.ndarray | None = None  # the input held over the period that ends
        self._context = flight_context(team, vehicles, wind)  # (the compiled reading's)

    def read(self, y: np.ndarray, u: np.ndarray | None, t: float = 0.0) -> np.ndarray:
        """Each cable's tension (N, shape (n,)) at state ``y`` and time ``t`` with input
        ``u`` held (None: before the first period, every cable reads 0), as the compiled
        flight reads it (``simulation.team_kernel.load_cells``).

        Parameters
        ----------
        y : numpy.ndarray
            The plant's state.
        u : numpy.ndarray or None
            The input held (the vehicles' format).
        t : float, optional
            The time (s): the wind's. Default: 0.

        Returns
        -------
        numpy.ndarray
            The tensions (N), 0 for a slack cable.
        """
        n = self.team.n
        cells = np.zeros(n)
        if u is None:
            return cells
        y = np.ascontiguousarray(y, float)
        load_cells(
            float(t), y, np.ascontiguousarray(u, float).reshape(n, -1), self._context, cells,
            np.empty((n, 3)), np.empty(y.size - 6 * n - 6),
        )  # fmt: skip
        return cells

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        c = self.controller
        if c.t_raise is None:
            c.sense(self.read(y, self.held, t))
        u = np.array(self.commands(t, y), dtype=float)
        self.held = u.reshape(self.team.n, self.vehicles.n_inputs)
        return u


def team_error(m: Mission, model: str) -> str | None:
    """Why a team mission cannot fly on ``model``, else None (one line, naming the field).

    Parameters
    ----------
    m : Mission
        The mission.
    model : str
        The plant model asked for.

    Returns
    -------
    str or None
        The reason, or None.
    """
    if not m.quadrotors:
        return "quadrotors: a team mission lists its vehicles as [[quadrotors]] tables"
    f = m.motor_fault
    if model == "slow" and f.rotor > 0 and f.thrust_loss > 0.0:
        return "motor_fault: a team's rotor fault needs rotors: the design model"
    if model not in TEAM_MODELS:
        return (
            f"--model / flight.model: a team flies on the design, the slow or the OS4 model"
            f" (got {model!r})"
        )
    if model == "os4":
        if m.controller.name != "motor-aware":
            return (
                f"controller.name: a team on OS4 flies each vehicle by the motor-aware layer"
                f" ([gains.motor]: lead, climb loss, command filter, torque observer): set"
                f' "motor-aware" (`slungload mission --team N --model os4` writes it; got'
                f" {m.controller.name!r})"
            )
        for i, v in enumerate(m.quadrotors):
            if v.mass is not None:
                return (
                    f"quadrotors[{i}].mass: on OS4 every vehicle is os4.parameter_set's"
                    f" airframe ({m.os4.parameter_set!r}); leave the mass out"
                )
    periods = _longest_s(m) / m.integration.control_period
    if periods > MAX_PERIODS:
        return (
            f"integration.control_period: a team's flight (pull.duration, team.take_up_limit,"
            f" transport.duration and transport.hold) may have at most {MAX_PERIODS:,}"
            f" control periods, about an hour of the reference (got {periods:,.0f})"
        )
    return None


def _longest_s(m: Mission) -> float:
    """The longest a team's flight lasts (s)."""
    longest = m.pull.duration + m.team.take_up_limit + m.transport.duration + m.transport.hold
    stop = m.integration.stop_time
    return min(longest, stop) if stop > 0 else longest


def team_wind(m: Mission) -> TeamWind:
    """The air a team's plant flies in: the single vehicle's wind series
    (``simulation.packing.wind_array``: ``[wind] steady`` plus Dryden gusts of
    ``gust_wind_speed``, seeded by ``wind.seed``, sampled every ``wind.sample_period``;
    one row if steady), the air density, the load's drag area and the surface's
    friction.

    Parameters
    ----------
    m : Mission
        The plant's mission.

    Returns
    -------
    TeamWind
        Its wind.
    """
    from slungload.simulation.packing import wind_array

    return TeamWind(
        wind_array(m), m.wind.sample_period, rho=m.environment.air_density,
        load_drag_area=m.load.drag_area, friction=m.surface.friction,
    )  # fmt: skip


def team_setup(m: Mission, model: str = "design", plant: Mission | None = None) -> TeamSetup:
    """Build a team's flight from a mission.

    Parameters
    ----------
    m : Mission
        A mission with ``[[quadrotors]]``: the controller's (its paths, gains and model).
    model : str, optional
        ``"design"``, ``"slow"`` or ``"os4"``. Default: ``"design"``.
    plant : Mission or None, optional
        The mission whose plant flies (Monte Carlo draws): the vehicles' start positions,
        masses and cable lengths, the load's mass, start and drag area, the surface, the
        wind, the OS4 settings and ``[motor_fault]``; the same vehicles as ``m``.
        Default: None (``m``).

    Returns
    -------
    TeamSetup
        The flight's parts.

    Raises
    ------
    ValueError
        If :func:`team_error` refuses the mission (or the plant's), or the plant has
        other vehicles.
    """
    p = m if plant is None else plant
    for mm in (m, p):
        if msg := team_error(mm, model):
            raise ValueError(msg)
    if len(p.quadrotors) != len(m.quadrotors):
        raise ValueError(
            f"plant: quadrotors: the plant's team has {len(p.quadrotors)} vehicles, the"
            f" controller's {len(m.quadrotors)}"
        )
    from slungload.models.design import physical_parameters

    vs = m.quadrotors
    n = len(vs)
    mQ = np.array([m.quadrotor.mass if v.mass is None else v.mass for v in vs])
    L = np.array([v.cable_length for v in vs])
    start = np.array([v.position for v in vs], dtype=float)
    load0 = np.array(m.load.position, dtype=float)
    tm = m.team
    plan = TeamMission(
        start, load0, np.array(m.transport.target, dtype=float), L,
        formation_angle=tm.formation_angle, t_pull=m.pull.duration,
        t_transport=m.transport.duration, pull_gap=tm.pull_gap,
        take_up_speed=tm.take_up_speed,
    )  # fmt: skip
    P = physical_parameters(m)  # the design model: the controller's model of a vehicle
    P_plant = physical_parameters(p)
    mQ_plant = np.array([p.quadrotor.mass if v.mass is None else v.mass for v in p.quadrotors])
    if model == "os4":
        from slungload.models.os4 import os4_parameters

        P_os4 = os4_parameters(p)
        mQ_plant = np.full(n, P_os4[ly.P_MQ])  # the airframe's, [quadrotor] the model's
    team = Team(
        mQ=mQ_plant, mL=p.load.mass, L=np.array([v.cable_length for v in p.quadrotors]),
        z_surface=p.surface.height, g=p.environment.gravity,
        resting_speed=p.integration.resting_speed,
    )  # fmt: skip
    ctrl = CooperativeController(
        plan, mQ, m.load.mass, m.environment.gravity,
        w_vehicle=tm.vehicle_frequency, w_load=tm.load_frequency,
        zeta_load=tm.load_damping, w_cable=tm.cable_frequency,
        zeta_cable=tm.cable_damping, lift_height=tm.lift_height, lift_ramp=tm.lift_ramp,
        switch_blend=tm.switch_blend,
        lift_margin=tm.lift_margin, taut_tolerance=tm.taut_tolerance,
        integral_gain=tm.integral_gain, integral_limit=tm.integral_limit,
        vehicle_integral_gain=tm.vehicle_integral_gain, weigh_load=tm.weigh_load,
        vehicle_trim=tm.vehicle_trim,
    )  # fmt: skip
    start_p = np.array([v.position for v in p.quadrotors], dtype=float)
    y0 = np.concatenate([start_p.ravel(), np.zeros(3 * n), p.load.position, np.zeros(3)])
    f = p.motor_fault
    fault = (p.team.fault_vehicle, f.rotor, f.thrust_loss, f.time)
    faulty = f.rotor > 0 and f.thrust_loss > 0.0  # [motor_fault] on team.fault_vehicle
    vehicles: PointMasses | DesignQuadrotors | OS4Quadrotors
    commands: Any
    g = m.gains.transport_effective()
    gains = (g["k_psi_R"], g["k_E_psi_R"], g["C_psi_R"])
    layer: DesignTeamController | None = None
    if model == "slow":
        commands, vehicles = ctrl, PointMasses(P=P_plant)
    elif model == "design":
        commands = layer = DesignTeamController(ctrl, P, gains, yaw=m.quadrotor.yaw)
        if faulty:
            commands = rotor_fault(commands, *fault)
        vehicles = DesignQuadrotors(P_plant)
        y0 = np.concatenate([y0, np.tile(np.eye(3).ravel(), n), np.zeros(3 * n)])
    else:  # OS4: the motor-aware lead and climb loss of [gains.motor] on each vehicle
        from slungload.models.os4 import os4_hover_speed
        from slungload.simulation.packing import gain_vector

        w0 = os4_hover_speed(P_os4)
        layer = MotorAwareTeamController(ctrl, P, gains, gain_vector(m), w0, m.quadrotor.yaw)
        commands = os4_inputs(layer, fault if faulty else None)
        vehicles = OS4Quadrotors(P_os4)
        y0 = np.concatenate([y0, vehicles.initial_states(n, w0)])
    wind = team_wind(p)
    commands = LoadCells(commands, ctrl, team, vehicles, wind)
    fault_on = fault if faulty and model != "slow" else None
    return TeamSetup(
        m, model, team, plan, ctrl, commands, vehicles, y0, layer, wind, fault_on, commands
    )


def fly_team(setup: TeamSetup, method: str = "auto") -> TeamFlight:
    """Fly a team's mission to its end: ``transport.hold`` after the transport path,
    or ``integration.stop_time``.

    The flight stops as ``"no-liftoff"`` if the take-up has not lifted the load within
    ``team.take_up_limit``.

    Parameters
    ----------
    setup : TeamSetup
        From :func:`team_setup`.
    method : {"auto", "compiled", "rk4", "dop853"}, optional
        ``"compiled"``: the whole flight in one compiled call
        (:func:`slungload.simulation.team_flight.fly_team_compiled`; point masses and the
        design model). ``"rk4"`` and ``"dop853"``: the loop held from Python
        (:func:`~slungload.simulation.team_reference.fly_team_reference`), advancing by
        the compiled RK4 (``integration.substeps`` steps a control period, events located
        to ``integration.event_time_tolerance``) or by the DOP853 reference. They agree to
        1e-9 m on issue 20's mission (tests/test_team_kernel.py). ``"auto"``: compiled
        where it flies, else RK4 (OS4, or ``setup.commands`` replaced by the caller's).
        Default: "auto".

    Returns
    -------
    TeamFlight
        Rows, inputs, modes and events.
    """
    if method not in ("auto", "compiled", "rk4", "dop853"):
        raise ValueError(f"method: must be auto, compiled, rk4 or dop853 (got {method!r})")
    own = setup.commands is setup.built  # (not replaced by the caller's own)
    if method == "auto":
        method = "compiled" if setup.model in ("design", "slow") and own else "rk4"
    if method == "compiled":
        if not own:
            raise ValueError(
                "method: the compiled flight flies team_setup's own commands; commands"
                " replaced by the caller's fly method='rk4'"
            )
        from slungload.simulation.team_flight import fly_setup_compiled

        return fly_setup_compiled(setup, _longest_s(setup.mission))
    m, c = setup.mission, setup.controller
    t_end = _longest_s(m)

    def stop(t: float, _y: np.ndarray) -> tuple[str, str] | None:
        if c.t_switch is None:
            if t > m.pull.duration + m.team.take_up_limit:
                return (
                    "no-liftoff",
                    f"the take-up did not lift the load within team.take_up_limit ="
                    f" {m.team.take_up_limit:g} s (t = {t:.3f} s)",
                )
            return None
        if t >= c.t_switch + m.transport.duration + m.transport.hold - 1e-9:
            return ("ok", "")
        return None

    return fly_team_reference(
        setup.team, setup.y0, np.zeros(setup.n, bool), True, setup.commands, t_end=t_end,
        dt=m.integration.control_period, max_events=m.integration.chatter_max_events,
        chatter_window=m.integration.chatter_window, vehicles=setup.vehicles, stop=stop,
        wind=setup.wind, method=method, substeps=m.integration.substeps,
        event_tol=m.integration.event_time_tolerance,
    )  # fmt: skip


def team_timeseries(setup: TeamSetup, f: TeamFlight) -> dict[str, np.ndarray]:
    """The flight's columns, per vehicle and for the load (SI units; the names in
    docs/team.md): ``t``; ``x_Q{i}``.. ``vz_Q{i}``; ``x_L``.. ``vz_L``; the load's path
    ``x_L_ref``.. (NaN before the transport); each cable's ``taut_{i}`` (0/1) and tension
    ``T_{i}`` (N, from the constrained solve with the held input, in the wind);
    ``on_surface``; on
    the design model and OS4 each vehicle's tilt ``tilt_Q{i}`` (rad), rotor speeds
    ``w{k}_Q{i}`` (rad/s: the held command on the design model, what the motors turn
    at on OS4) and attitude ``R{jk}_Q{i}`` (body to world, row-major).

    Parameters
    ----------
    setup : TeamSetup
        The flight's set-up.
    f : TeamFlight
        The flight.

    Returns
    -------
    dict of str to numpy.ndarray
        One array per column, one value per row.
    """
    n = setup.n
    T = np.array(f.t)
    Y = np.array(f.y)
    out: dict[str, np.ndarray] = {"t": T}
    for i in range(n):
        for k, a in enumerate("xyz"):
            out[f"{a}_Q{i}"] = Y[:, 3 * i + k]
        for k, a in enumerate("xyz"):
            out[f"v{a}_Q{i}"] = Y[:, 3 * n + 3 * i + k]
    for k, a in enumerate("xyz"):
        out[f"{a}_L"] = Y[:, 6 * n + k]
    for k, a in enumerate("xyz"):
        out[f"v{a}_L"] = Y[:, 6 * n + 3 + k]
    c = setup.controller
    ref = np.full((T.size, 3), np.nan)
    if c.t_switch is not None:
        on = T >= c.t_switch
        ref[on] = c.transport(T[on] - c.t_switch)[:, 0] if on.any() else ref[on]
    for k, a in enumerate("xyz"):
        out[f"{a}_L_ref"] = ref[:, k]
    tens = np.zeros((T.size, n))
    taut = np.array([md[0] for md in f.modes], dtype=bool).reshape(T.size, n)
    ground = np.array([md[1] for md in f.modes], dtype=bool)
    team, veh, air = setup.team, setup.vehicles, setup.wind
    FL = np.array([0.0, 0.0, -team.mL * team.g])
    for r in range(T.size):
        y, u = Y[r], f.u[r]
        if taut[r].any():
            rQ, vQ = y[: 3 * n].reshape(n, 3), y[3 * n : 6 * n].reshape(n, 3)
            rL, vL = y[6 * n : 6 * n + 3], y[6 * n + 3 : 6 * n + 6]
            if air is None:
                FQ, DL, mu = veh.forces(y, u, team.mQ, team.g), None, 0.0
            else:
                FQ, DL, _ = team_forces(team, veh, y, u, T[r], air)
                mu = air.friction
            tens[r] = team_accelerations(
                FQ, FL, team.mQ, team.mL, rQ, vQ, rL, vL, taut[r], bool(ground[r]),
                DL=DL, mu=mu,
            )[2]  # fmt: skip
    for i in range(n):
        out[f"taut_{i}"] = taut[:, i].astype(float)
        out[f"T_{i}"] = tens[:, i]
    out["on_surface"] = ground.astype(float)
    if isinstance(veh, DesignQuadrotors | OS4Quadrotors):
        R = Y[:, 6 * n + 6 : 6 * n + 6 + 9 * n].reshape(T.size, n, 3, 3)
        W = np.array([veh.rotor_speeds(Y[r], f.u[r]) for r in range(T.size)])
        for i in range(n):
            out[f"tilt_Q{i}"] = np.arccos(np.clip(R[:, i, 2, 2], -1.0, 1.0))
            for k in range(4):
                out[f"w{k + 1}_Q{i}"] = W[:, i, k]
            for j in range(3):
                for k in range(3):
                    out[f"R{j}{k}_Q{i}"] = R[:, i, j, k]
    return out


def team_metrics(setup: TeamSetup, f: TeamFlight, ts: dict[str, np.ndarray]) -> dict[str, Any]:
    """What a team's flight did (issue 20's list): per vehicle, and for the team.

    Parameters
    ----------
    setup : TeamSetup
        The flight's set-up.
    f : TeamFlight
        The flight.
    ts : dict of str to numpy.ndarray
        Its :func:`team_timeseries`.

    Returns
    -------
    dict
        ``status``, ``message``, ``model``, ``n``, event times and counts, the load's
        errors (m), the closest two vehicles (m), the largest cable angle (rad) and the
        tension range (N) after the lift-off, slack episodes per cable, and per vehicle
        its pull error (m) and, on rotor vehicles, its largest tilt (rad) and rotor
        speed range (rad/s).
    """
    n, c, plan = setup.n, setup.controller, setup.plan
    T = ts["t"]
    rQ = np.stack([np.stack([ts[f"{a}_Q{i}"] for a in "xyz"], 1) for i in range(n)], 1)
    rL = np.stack([ts[f"{a}_L"] for a in "xyz"], 1)
    kinds = [k for _, k, _ in f.events]
    lifts = [t for t, k, _ in f.events if k == "liftoff"]
    t_lift = lifts[0] if lifts else None
    gaps = [
        float(np.linalg.norm(rQ[:, i] - rQ[:, j], axis=1).min()) for i in range(n) for j in range(i)
    ]
    res: dict[str, Any] = {
        "status": f.status,
        "message": f.message,
        "model": setup.model,
        "n": n,
        "t_end_s": float(T[-1]),
        "t_first_taut_s": next((t for t, k, _ in f.events if k == "taut"), None),
        "t_liftoff_s": t_lift,
        "t_switch_s": c.t_switch,
        "jerks": kinds.count("taut"),
        "liftoffs": kinds.count("liftoff"),
        "landings": kinds.count("landing"),
        "slack_episodes": [
            sum(1 for _, k, i in f.events if k == "slack" and i == j) for j in range(n)
        ],
        "slack_after_liftoff": [
            sum(1 for t, k, i in f.events if k == "slack" and i == j and t_lift and t > t_lift)
            for j in range(n)
        ],
        "min_vehicle_distance_m": min(gaps) if gaps else None,
    }
    if c.t_switch is not None:
        on = T >= c.t_switch
        err = np.linalg.norm(rL[on] - np.stack([ts[f"{a}_L_ref"][on] for a in "xyz"], 1), axis=1)
        end = c.t_switch + plan.t_transport
        k_end = int(np.searchsorted(T, end - 1e-9))
        res["transport"] = {
            "max_load_error_m": float(err.max()),
            "rms_load_error_m": float(np.sqrt(np.mean(err**2))),
            "final_load_error_m": (
                float(np.linalg.norm(rL[k_end] - plan.target)) if k_end < T.size else None
            ),
            "load_error_at_end_m": float(np.linalg.norm(rL[-1] - plan.target)),
        }
    if t_lift is not None:
        up = T >= t_lift
        q = rQ[up] - rL[up][:, None, :]
        q /= np.linalg.norm(q, axis=2)[..., None]
        tens = np.stack([ts[f"T_{i}"][up] for i in range(n)], 1)
        res["after_liftoff"] = {
            "max_cable_angle_rad": float(np.arccos(np.clip(q[..., 2], -1, 1)).max()),
            "min_tension_N": float(tens.min()),
            "max_tension_N": float(tens.max()),
        }
    veh = []
    for i in range(n):
        pre = T < plan.t_pull
        ref = c.pull[i](T[pre])[:, 0] if pre.any() else np.zeros((0, 3))
        d: dict[str, Any] = {
            "max_pull_error_m": float(np.linalg.norm(rQ[pre, i] - ref, axis=1).max())
            if pre.any()
            else None,
        }
        if f"tilt_Q{i}" in ts:
            w = np.stack([ts[f"w{k}_Q{i}"] for k in range(1, 5)], 1)
            d["max_tilt_rad"] = float(ts[f"tilt_Q{i}"].max())
            d["rotor_speed_range_rad_s"] = [float(w.min()), float(w.max())]
        veh.append(d)
    res["vehicles"] = veh
    return res


def formation_points(setup: TeamSetup) -> np.ndarray:
    """Where each vehicle's pull path ends: ``pull_gap`` short of its cable's length
    along the formation, above the resting load (as planned; once flown, above where the
    controller found it, ``controllers.cooperative.plan_pull``).

    Parameters
    ----------
    setup : TeamSetup
        The flight's set-up.

    Returns
    -------
    numpy.ndarray
        The points (m), shape (n, 3).
    """
    return setup.controller.ends.copy()
