"""Fly a mission: the thin shell around the compiled core.

>>> from slungload import default_mission, fly
>>> result = fly(default_mission())          # doctest: +SKIP
>>> result.status, result.metrics()["transport"]["final_load_error_m"]  # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import functools
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slungload._checks import is_real
from slungload.config import (
    COMPILED_CONTROLLERS,
    STATE_TOLERANCE,
    Mission,
    MissionError,
    load_start_error,
)
from slungload.controllers.compiled import CONTROLLER_IDS
from slungload.models import layout as ly
from slungload.models.plant import plant_spec
from slungload.simulation import kernel as kn
from slungload.simulation.packing import (
    gain_vector,
    initial_state,
    mission_vector,
    physical_parameters,
    plant_parameters,
    settings_vector,
    wind_array,
)
from slungload.trajectories import MinDerivativePath


@dataclass(frozen=True)
class Event:
    """One discrete event of the hybrid run."""

    t: float  # s
    kind: str  # taut, slack, liftoff, landing, phase, motor fault, takeoff, touchdown
    #: separation speed before a jerk; for a touchdown, the quadrotor's speed into the
    #: surface (m/s)
    speed_along_cable: float
    energy_lost: float  # J
    impulse: float  # N s


@dataclass
class FlightResult:
    """Everything a run produced. ``log`` rows follow ``kernel.L_*``."""

    mission: Mission
    model: str
    status: str
    t_final: float
    t_switch: float
    log: np.ndarray
    events: list[Event]
    pull_path: MinDerivativePath
    transport_path: MinDerivativePath | None
    arrays: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    #: the controller that flew: "paper" (the compiled laws), "cut", or the
    #: ``module:Class`` of a controller of the interface (None: ``mission.controller``)
    controller: str | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def column(self, name: str) -> np.ndarray:
        return self.timeseries()[name]

    def timeseries(self) -> dict[str, np.ndarray]:
        """The time series with the CSV column names (analysis.io.TIMESERIES_COLUMNS)."""
        lg = self.log
        x = lg[:, kn.L_X : kn.L_X + ly.NX]
        d = lg[:, kn.L_DIAG : kn.L_DIAG + ly.ND]
        u = lg[:, kn.L_U : kn.L_U + ly.NU]
        ts: dict[str, np.ndarray] = {
            "t": lg[:, kn.L_T],
            "phase": lg[:, kn.L_PHASE].astype(int),
            "mode": lg[:, kn.L_TAUT].astype(int),
            "load_on_ground": lg[:, kn.L_GROUND].astype(int),
        }
        for body, r, v in (("Q", ly.RQ, ly.VQ), ("L", ly.RL, ly.VL)):
            for i, a in enumerate("xyz"):
                ts[f"{a}_{body}"] = x[:, r + i]
            for i, a in enumerate("xyz"):
                ts[f"v{a}_{body}"] = x[:, v + i]
        for i, a in enumerate("xyz"):
            ts[f"{a}_Qd"] = d[:, ly.D_RQD + i]
        for i, a in enumerate("xyz"):
            ts[f"{a}_Ld"] = d[:, ly.D_RLD + i]
        w = lg[:, kn.L_WACT : kn.L_WACT + 4]  # actual rotor speeds
        for i in range(4):
            ts[f"w{i + 1}"] = w[:, i]
            ts[f"w{i + 1}_cmd"] = u[:, ly.U_W + i]
        ts["U"] = lg[:, kn.L_THRUST]
        ts["tension"] = lg[:, kn.L_TEN]
        ts["psi_L"] = d[:, ly.D_PSIL]
        ts["psi_R"] = d[:, ly.D_PSIR]
        # extra columns (not in the CSV) for analysis and tests
        ts["normal_force"] = lg[:, kn.L_NRM]
        ts["quadrotor_on_ground"] = lg[:, kn.L_QGROUND].astype(int)
        ts["quadrotor_normal_force"] = lg[:, kn.L_QNRM]
        ts["V_psi_R"] = d[:, ly.D_VR]
        ts["Vdot_psi_R_rhs"] = d[:, ly.D_VRDOT]
        ts["V_psi_L"] = d[:, ly.D_VL]
        ts["Vdot_psi_L_rhs"] = d[:, ly.D_VLDOT]
        ts["E_psi_R"] = d[:, ly.D_ER]
        ts["E_psi_L"] = d[:, ly.D_EL]
        ts["U_d"] = u[:, ly.U_UD]
        for i in range(9):
            ts[f"R{i // 3}{i % 3}"] = x[:, ly.ROT + i]
        for i, a in enumerate("xyz"):
            ts[f"Omega_{a}"] = x[:, ly.OMG + i]
        return ts

    def failure_report(self) -> str:
        """One paragraph naming time, phase, mode and state where a run stopped."""
        if self.ok:
            return "ok"
        last = self.log[-1]
        phase = "pull" if last[kn.L_PHASE] == 0 else "transport"
        mode = "taut" if last[kn.L_TAUT] else "slack"
        # a state that has turned NaN says nothing: report the last one that was finite
        finite = np.flatnonzero(np.isfinite(self.log[:, kn.L_X : kn.L_X + ly.NX]).all(axis=1))
        row, where = last, ""
        if finite.size == 0:
            where = "; the state was never finite"
        elif finite[-1] != self.log.shape[0] - 1:
            row = self.log[finite[-1]]
            where = (
                f"; the state is no longer finite, the last finite one (t = {row[kn.L_T]:.6f} s)"
            )
        x = row[kn.L_X : kn.L_X + ly.NX]
        if self.status == "diverged":
            where += self._divergence_reason(last[kn.L_X : kn.L_X + ly.NX])
            where += self._singular_law(row)
        elif self.status == "crashed":
            where += self._touchdown()
        elif self.status == "log full":
            where += self._full_table()

        def v(a: int) -> str:
            return np.array2string(x[a : a + 3], precision=4, suppress_small=False)

        return (
            f"{self.status} at t = {self.t_final:.6f} s in the {phase} phase, cable {mode}, "
            f"load {'on the surface' if last[kn.L_GROUND] else 'in the air'}{where}: "
            f"r_Q = {v(ly.RQ)}, v_Q = {v(ly.VQ)}, r_L = {v(ly.RL)}, v_L = {v(ly.VL)}, "
            f"Omega = {v(ly.OMG)}"
        )

    def _full_table(self) -> str:
        """Which of the flight's tables filled up (status "log full")."""
        if len(self.events) >= kn.MAX_EVENTS:
            return (
                f"; the event table is full ({kn.MAX_EVENTS} events: slack/taut switches,"
                " lift-offs, landings; integration.chatter_max_events stops a faster train)"
            )
        return f"; the log is full ({len(self.log)} rows, one per control period and event)"

    def _touchdown(self) -> str:
        """The touchdown that ended the run (:func:`kernel.crashes`): its speed."""
        hits = [e for e in self.events if e.kind == "touchdown"]
        if not hits:
            return ""
        lim = self.mission.integration.crash_speed
        return (
            f"; the quadrotor hit the surface at {hits[-1].speed_along_cable:.3g} m/s, faster than"
            f" integration.crash_speed = {lim:g} m/s"
        )

    def _singular_law(self, row: np.ndarray) -> str:
        """The paper's attitude law has ``E = e_Ω + k/(2 - ψ_R) e_R`` (Sec. 4.3): at
        ``ψ_R = 2``, a desired attitude half a turn from the body's, it has no value."""
        psi = row[kn.L_DIAG + ly.D_PSIR]
        if psi >= 2.0 - 1e-9:
            return (
                f"; the attitude error psi_R reached {psi:.6g} at t = {row[kn.L_T]:.6f} s: the"
                " desired thrust direction pointed opposite to the body's, where the attitude"
                " law (E = e_Omega + k/(2 - psi_R) e_R, Sec. 4.3) has no value; a position"
                " law asking for a downward acceleration beyond g (a quadrotor more than"
                " about g/k_p above its reference) does that"
            )
        return ""

    def _divergence_reason(self, x: np.ndarray) -> str:
        """Which of :func:`kernel.is_bad`'s limits the state ``x`` crossed."""
        if not np.all(np.isfinite(x)):
            return ""  # said already
        lim = self.mission.integration.divergence_limit
        pos = np.abs(np.concatenate([x[ly.RQ : ly.RQ + 3], x[ly.RL : ly.RL + 3]]))
        if np.any(pos > lim):
            return f"; a position left integration.divergence_limit = {lim:g} m"
        if np.any(np.abs(x[ly.OMG : ly.OMG + 3]) > kn.OMEGA_LIMIT):
            return f"; a body rate passed {kn.OMEGA_LIMIT:g} rad/s"
        return ""

    def metrics(self, conditions: bool = True) -> dict[str, Any]:
        """:func:`slungload.analysis.metrics.compute_metrics` of this run."""
        from slungload.analysis.metrics import compute_metrics

        return compute_metrics(self, conditions=conditions)


def pull_path(m: Mission) -> MinDerivativePath:
    """The 7th-order minimum-snap path (eqs. 11-13) to ``L`` above the load.

    The path ends the cable length ``L`` above the load, the motor-aware controller's
    ``take_up_gap`` short of it (:func:`pull_end_height`). The same start, end and duration
    give the same (read-only) path object: a batch of missions that differ elsewhere solves
    it once, and a flight's result reuses it.

    Parameters
    ----------
    m : Mission
        The mission: the quadrotor's start position, the load position (m) and the pull's
        duration (s).

    Returns
    -------
    MinDerivativePath
        The pull path (positions in m, time in s), shared and read-only.
    """
    start = tuple(float(v) for v in m.quadrotor.position)
    load = m.load.position
    # (+ 0.0 as in the vector sum this replaced: -0.0 becomes 0.0)
    end = (float(load[0]) + 0.0, float(load[1]) + 0.0, float(load[2]) + pull_end_height(m))
    return _pull_path(start, end, float(m.pull.duration))


def pull_end_height(m: Mission) -> float:
    """How far above the load the pull path ends (m).

    It is the cable length ``L`` (eq. 11), less the motor-aware controller's take-up gap,
    which its end then climbs at ``take_up_speed`` (controllers.mission.pull_reference_into).

    Parameters
    ----------
    m : Mission
        The mission: its cable length (m), controller and take-up gap (m).

    Returns
    -------
    float
        The height of the pull path's end above the load (m).
    """
    L = float(m.cable.length)
    if m.controller.name == "motor-aware" and m.gains.motor.take_up_gap > 0.0:
        return L - float(m.gains.motor.take_up_gap)
    return L


@functools.lru_cache(maxsize=256)
def _pull_path(start: tuple, end: tuple, duration: float) -> MinDerivativePath:
    path = MinDerivativePath(start=np.array(start), end=np.array(end), order=4, duration=duration)
    arrays = (path.start, path.end, path.start_derivatives, path.end_derivatives)
    for a in (*arrays, path.coefficients):
        a.flags.writeable = False
    return path


def pack(m: Mission, model: str = "design", plant: Mission | None = None) -> dict[str, np.ndarray]:
    """All arrays the compiled core needs for mission ``m`` on ``model``.

    ``plant`` (default ``m``) supplies what the controller does not know: the plant's
    parameters, the initial state (so a different ``load.position`` is an initial
    load position error), the wind and the motor fault.

    Parameters
    ----------
    m : Mission
        The mission, with the controller's gains and model of the plant.
    model : {"design", "slow", "os4"}, optional
        Plant model. Default: ``"design"``.
    plant : Mission or None, optional
        The mission whose plant flies (parameters, initial state, wind, motor fault).
        Default: None (``m``).

    Returns
    -------
    dict of str to numpy.ndarray
        The packed arrays (SI units): ``x0``, ``flags0``, ``cpull``, ``Tpull``, ``P``,
        ``Pc``, ``Gn``, ``M``, ``S`` and ``W``.
    """
    p = m if plant is None else plant
    P = plant_parameters(p, model)
    x0, flags0 = initial_state(p, model, P)
    path = pull_path(m)
    return {
        "x0": x0,
        "flags0": flags0,
        "cpull": np.array(path.coefficients, dtype=float),  # a copy: the path is shared
        "Tpull": np.array(m.pull.duration),
        "P": P,
        "Pc": physical_parameters(m),  # the controller's (design) model of the plant
        "Gn": gain_vector(m),
        "M": mission_vector(m),
        "S": settings_vector(m, model, wind_sample_period=p.wind.sample_period),
        "W": wind_array(p),
    }


def log_capacity(m: Mission) -> int:
    """Rows of log a flight of ``m`` can need.

    One row per control period to the end of the mission or the stop time
    (``integration.stop_time``), whichever is first, plus rows around the events.

    Parameters
    ----------
    m : Mission
        The mission: its longest flight and control period (s).

    Returns
    -------
    int
        The number of log rows.
    """
    return int(np.ceil(m.longest_flight_s / m.integration.control_period)) + 8 + 3 * kn.MAX_EVENTS


CONTROLLERS = {"mission": ly.CTRL_MISSION, "cut": ly.CTRL_CUT}


def new_log(m: Mission) -> np.ndarray:
    """An uninitialised log for a flight of ``m``.

    The log has :func:`log_capacity` rows of ``kernel.NLOG``. The kernel writes each row whole
    (every column, tested) and only the rows it reports written are ever read, so the buffer
    is not filled first: filling the 31,000 rows of the paper's mission took 4.5-6 ms a
    flight, 5-10 % of a warm run and most of a Gymnasium reset, and touched the pages the
    flight never reaches (the capacity's room for events).

    Parameters
    ----------
    m : Mission
        The mission to be flown.

    Returns
    -------
    numpy.ndarray
        An uninitialised array of shape ``(log_capacity(m), kernel.NLOG)``.
    """
    return np.empty((log_capacity(m), kn.NLOG))


def kernel_args(m: Mission, a: dict[str, np.ndarray]) -> tuple:
    """The arguments of :func:`kernel.simulate` for the packed mission ``a``.

    The log, event and progress buffers (the last three entries) are fresh.

    Parameters
    ----------
    m : Mission
        The mission flown (it sizes the log).
    a : dict of str to numpy.ndarray
        The packed arrays of :func:`pack`.

    Returns
    -------
    tuple
        The positional arguments of :func:`kernel.simulate`, ending with the log, event and
        progress buffers.
    """
    log = new_log(m)
    events = np.zeros((kn.MAX_EVENTS, kn.NE))
    prog = np.zeros(3)  # time, end time, stop request (kernel.simulate)
    return (
        a["x0"],
        a["flags0"],
        a["cpull"],
        float(a["Tpull"]),
        a["P"],
        a["Pc"],
        a["Gn"],
        a["M"],
        a["S"],
        a["W"],
        log,
        events,
        prog,
    )


def require_mission(value: object, name: str, optional: bool = False) -> None:
    """Refuse an argument ``name`` that is not a :class:`Mission`.

    If ``optional``, None is accepted too. The check comes before anything is packed or
    flown.

    Parameters
    ----------
    value : object
        The argument to check.
    name : str
        The argument's name, for the error message.
    optional : bool, optional
        Whether None is accepted. Default: False.

    Raises
    ------
    TypeError
        If ``value`` is not a :class:`Mission` (or None, if ``optional``).
    """
    if isinstance(value, Mission) or (optional and value is None):
        return
    allowed = "a slungload Mission or None" if optional else "a slungload Mission"
    raise TypeError(f"{name}: must be {allowed} (got {type(value).__name__})")


def _state_error(x: np.ndarray, flags: np.ndarray, m: Mission) -> str | None:
    """Why the state ``x`` with ``flags`` contradicts itself or mission ``m``, else None:
    R a rotation, a taut cable of length ``cable.length``, a load and a quadrotor on the
    surface (or not under it)."""
    R = x[ly.ROT : ly.ROT + 9].reshape(3, 3)
    if np.max(np.abs(R.T @ R - np.eye(3))) > STATE_TOLERANCE or np.linalg.det(R) <= 0.0:
        return "x0's attitude R must be a rotation matrix (R^T R = I, det R = +1)"
    d = float(np.linalg.norm(x[ly.RQ : ly.RQ + 3] - x[ly.RL : ly.RL + 3]))
    L = m.cable.length
    if flags[ly.F_TAUT] and abs(d - L) > STATE_TOLERANCE * max(1.0, L):
        return f"flags0 says taut, so |r_Q - r_L| must be cable.length = {L:g} m (got {d:.9g} m)"
    if not flags[ly.F_TAUT] and d > L + STATE_TOLERANCE * max(1.0, L):
        return f"|r_Q - r_L| = {d:.9g} m is longer than the cable ({L:g} m)"
    h, zl = m.surface.height, float(x[ly.RL + 2])
    if flags[ly.F_GROUND] and abs(zl - h) > STATE_TOLERANCE:
        return (
            f"flags0 says the load rests on the surface, so its z must be surface.height ="
            f" {h:g} m (got {zl:.9g} m)"
        )
    if zl < h - STATE_TOLERANCE:
        return f"the load is under the surface (z = {zl:.9g} m < surface.height = {h:g} m)"
    zq = float(x[ly.RQ + 2])
    if flags[ly.F_QGROUND] and abs(zq - h) > STATE_TOLERANCE:
        return (
            f"flags0 says the quadrotor rests on the surface, so its z must be surface.height"
            f" = {h:g} m (got {zq:.9g} m)"
        )
    if flags[ly.F_QGROUND] and abs(float(x[ly.VQ + 2])) > STATE_TOLERANCE:
        return (
            "flags0 says the quadrotor rests on the surface, so its vertical speed must be 0"
            f" (got {float(x[ly.VQ + 2]):.9g} m/s; in the air: flags0[F_QGROUND] = 0)"
        )
    if zq < h - STATE_TOLERANCE:
        return f"the quadrotor is under the surface (z = {zq:.9g} m < surface.height = {h:g} m)"
    return None


def set_initial_state(
    a: dict[str, np.ndarray] | None,
    initial_state: tuple[np.ndarray, np.ndarray] | None,
    model: str,
    start: Mission | None = None,
) -> None:
    """Check an initial state and, given packed arrays, start the flight from it.

    ``initial_state = (x0, flags0)`` is checked against the layouts of ``model`` (finite
    state, flags of 0 and 1) and, given the mission ``start`` whose plant flies, against
    itself and that mission (:func:`_state_error`); None: the mission's own start, which
    :func:`slungload.config.load_start_error` checks. With packed arrays ``a``, start the
    flight from it.

    Parameters
    ----------
    a : dict of str to numpy.ndarray or None
        The packed arrays of :func:`pack`, whose ``x0`` and ``flags0`` are replaced; None:
        check only.
    initial_state : tuple of (numpy.ndarray, numpy.ndarray) or None
        ``(x0, flags0)`` (layouts and SI units in :mod:`slungload.models.layout`); None: the
        mission's own start.
    model : str
        The plant model, a name of ``models.plant.PLANTS``.
    start : Mission or None, optional
        The mission whose plant flies, to check the state against. Default: None (not
        checked against a mission).

    Raises
    ------
    ValueError
        If ``initial_state`` is not a pair of the layouts' shapes, not finite, has flags
        other than 0 and 1, or contradicts itself or ``start``.
    MissionError
        If ``initial_state`` is None and ``start``'s own start is refused.
    """
    if initial_state is None:
        if start is not None and (msg := load_start_error(start)):
            raise MissionError(msg)
        return
    try:
        x0, flags0 = initial_state
    except (TypeError, ValueError):
        raise ValueError("initial_state: must be a pair (x0, flags0)") from None
    nx = ly.NX + plant_spec(model).n_actuator
    if np.shape(x0) != (nx,) or np.shape(flags0) != (ly.NF,):
        raise ValueError(
            f"initial_state: shapes must be ({nx},) and ({ly.NF},) on {model} "
            f"(got {np.shape(x0)} and {np.shape(flags0)})"
        )
    x = np.array(x0, dtype=float)
    flags = np.array(flags0)
    if not np.all(np.isfinite(x)):
        raise ValueError("initial_state: x0 must be finite")
    if not np.all((flags == 0) | (flags == 1)):
        raise ValueError(f"initial_state: flags0 must be 0 or 1 (got {flags})")
    if start is not None and (msg := _state_error(x, flags, start)):
        raise ValueError(f"initial_state: {msg}")
    if a is not None:
        a["x0"] = x
        a["flags0"] = flags.astype(np.int64)


def fly(
    m: Mission,
    model: str | None = None,
    progress: Callable[[float, float], None] | None = None,
    poll_s: float = 0.1,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
    controller: str = "mission",
    plant: Mission | None = None,
    allow_code: bool | None = None,
) -> FlightResult:
    """Fly mission ``m`` on the fast compiled path and return the result.

    The gains are the mission's own (``default_mission()``: the paper's;
    ``default_mission("os4")``: those ``slungload run`` takes on OS4, named in
    ``m.flight.gain_set``).

    Parameters
    ----------
    m : Mission
        The mission to fly, with its gains; the controller's model when ``plant`` is given.
    model : {"os4", "design", "slow"} or None, optional
        Plant model: ``"os4"`` (the evaluation model), ``"design"`` (eqs. 1-10) or
        ``"slow"`` (the design model with ideal attitude, Sec. 4.4). Default: the
        mission's ``[flight] model``, else ``"design"``.
    progress : callable or None, optional
        ``progress(t_s, t_end_s)`` (flight time reached and the flight's end, s): if
        given, called about every ``poll_s`` seconds of wall time while the compiled core
        runs in a worker thread (it releases the GIL). Default: None.
    poll_s : float, optional
        Wall time (s) between calls of ``progress``. Default: 0.1.
    initial_state : tuple of (numpy.ndarray, numpy.ndarray) or None, optional
        ``(x0, flags0)``: starts from any state (layouts and units, SI, in
        :mod:`slungload.models.layout`; with ``flags0[F_PHASE] == 1`` the transport path
        starts at t = 0 from the load's position). Default: None, the mission's start
        (``plant``'s if given).
    controller : {"mission", "cut"}, optional
        ``"mission"`` (the paper's laws, or the controller ``m.controller`` names) or
        ``"cut"`` (rotors held at their lower speed limit). Default: ``"mission"``.
    plant : Mission or None, optional
        A mission whose physical parameters (masses, cable, inertia, rotor factors, OS4
        settings), initial state, wind and motor fault the plant uses instead of ``m``'s,
        which the controller keeps as its model (mismatch studies). On OS4 the airframe
        (mass, inertia, arm, rotor factors and limits) is the plant's ``os4.parameter_set``
        and ``os4.*`` settings: its ``[quadrotor]`` section is the controller's model
        only, so change the OS4 airframe through ``os4``; the load, the cable, wind and
        fault are taken from ``plant`` as on the other models. Default: None (``m``).
    allow_code : bool or None, optional
        Whether ``m.controller`` may name an unregistered ``module:Class``, which imports
        and runs code (:mod:`slungload.controllers.registry`). Default: None, the
        environment variable ``SLUNGLOAD_ALLOW_CODE``.

    Returns
    -------
    FlightResult
        The flight: status, final time ``t_final`` and switch time ``t_switch`` (s), the
        log (rows follow ``kernel.L_*``, SI units), the events and the paths.
    """
    require_mission(m, "m")
    require_mission(plant, "plant", optional=True)
    if model is None:
        model = m.flight.model or "design"
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise ValueError(
            f"controller: must be one of {sorted(CONTROLLERS)} (got {controller!r}); a"
            " controller object flies with slungload.simulation.stepper.fly_with"
        )
    check_progress(progress, poll_s)
    # checked before either path flies; the plant's start is the one flown
    set_initial_state(None, initial_state, model, plant or m)
    if controller == "mission" and (msg := flight_error(m, model, plant, start=False)):
        raise MissionError(msg)
    if controller == "mission" and m.controller.name not in COMPILED_CONTROLLERS:
        # a controller of the interface (controllers.interface), flown period by period
        from slungload.controllers.registry import make_controller
        from slungload.simulation.stepper import fly_with

        ctrl = make_controller(m, allow_code)
        r = fly_with(m, ctrl, model, plant, initial_state, progress, poll_s)
        r.controller = m.controller.name  # as the mission names it
        return r
    a = pack(m, model, plant)
    set_initial_state(a, initial_state, model)
    if controller == "cut":
        a["S"][ly.S_CTRL] = CONTROLLER_IDS["cut"]  # else the mission's, set by pack
    args = kernel_args(m, a)
    log, events, prog = args[-3:]
    steps = m.longest_flight_s / m.integration.control_period * m.integration.substeps
    with _stoppable(prog):
        if progress is None and (
            steps < THREAD_MIN_STEPS or threading.current_thread() is not threading.main_thread()
        ):
            # a short flight (over before a signal would wait long; a thread's hand-off
            # would cost a 1 ms rollout a third more), or a study's worker thread, which
            # stop_flights() reaches
            out = kn.simulate(*args)
        else:
            # in a worker thread, so that the main thread takes SIGTERM and Ctrl-C at
            # once (Python runs signal handlers there only) and stops the flight
            out = _fly_in_thread(args, prog, progress, poll_s, m.longest_flight_s)
            if progress is not None:
                progress(float(out[3]), float(out[3]))
    status, nrow, nev, t, ctrans, t_switch = out
    r = build_result(m, model, a, status, log[:nrow], events[:nev], t, ctrans, t_switch)
    r.controller = m.controller.name if controller == "mission" else controller
    return r


#: RK4 steps from which a flight on the main thread runs in a worker thread, so that
#: SIGTERM and Ctrl-C stop it at once (about 0.1-0.5 s of flight on this machine)
THREAD_MIN_STEPS = 20_000
#: how long an interrupted flight is waited for (s): it ends within a control period,
#: but a first call may be compiling, which no flag stops (a daemon thread: not waited
#: for at exit)
STOP_WAIT_S = 0.5


def _fly_in_thread(
    args: tuple,
    prog: np.ndarray,
    progress: Callable[[float, float], None] | None,
    poll_s: float,
    total: float,
) -> tuple:
    """:func:`kernel.simulate` in a daemon thread, the caller polling: progress is
    reported, and an exception in the caller (SIGTERM, Ctrl-C) stops the flight."""
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["out"] = kn.simulate(*args)
        except BaseException as e:  # handed to the caller
            box["error"] = e

    th = threading.Thread(target=target, name="slungload-flight", daemon=True)
    th.start()
    try:
        while True:
            th.join(timeout=poll_s)
            if not th.is_alive():
                break
            if progress is not None:
                end = prog[1] if np.isfinite(prog[1]) and prog[1] > 0 else total
                progress(float(prog[0]), float(end))
    except BaseException:
        prog[2] = 1.0  # the compiled loop ends within a control period
        th.join(timeout=STOP_WAIT_S)
        raise
    if "error" in box:
        raise box["error"]
    return box["out"]


_RUNNING: dict[int, np.ndarray] = {}
_RUNNING_LOCK = threading.Lock()


@contextlib.contextmanager
def _stoppable(prog: np.ndarray):
    """Register a running flight's progress array, so that :func:`stop_flights` can
    stop it."""
    with _RUNNING_LOCK:
        _RUNNING[id(prog)] = prog
    if _STOP_REQUESTED[0]:
        prog[2] = 1.0
    try:
        yield
    finally:
        with _RUNNING_LOCK:
            _RUNNING.pop(id(prog), None)


#: set by a command's signal handler: flights started after it stop at once too (a
#: signal whose exception was lost must not let the next flight run its course)
_STOP_REQUESTED = [False]


def stop_flights(lock: bool = True) -> int:
    """Ask every flight running in this process to stop.

    Each stops at the end of its current control period (status "interrupted"). A study's
    interrupt handler calls it, and the commands' signal handlers (``lock=False``: a handler
    must not wait for a lock the code it interrupted may hold), so that SIGTERM and Ctrl-C
    end a command within a second.

    Parameters
    ----------
    lock : bool, optional
        Whether to take the lock of the running flights' table; False also makes flights
        started later stop at once. Default: True.

    Returns
    -------
    int
        How many flights were asked to stop.
    """
    if not lock:
        _STOP_REQUESTED[0] = True
        progs = list(_RUNNING.values())
    else:
        with _RUNNING_LOCK:
            progs = list(_RUNNING.values())
    for prog in progs:
        prog[2] = 1.0
    return len(progs)


def check_progress(progress: Callable[[float, float], None] | None, poll_s: float) -> None:
    """Check the progress callback and its period (s) of :func:`fly` and ``fly_with``.

    Parameters
    ----------
    progress : callable or None
        ``progress(t_s, t_end_s)``, or None.
    poll_s : float
        Wall time (s) between calls of ``progress``, > 0 and finite.

    Raises
    ------
    TypeError
        If ``progress`` is neither callable nor None.
    ValueError
        If ``poll_s`` is not a finite number of seconds > 0.
    """
    if progress is not None and not callable(progress):
        raise TypeError(f"progress: must be callable or None (got {progress!r})")
    if not (is_real(poll_s) and 0.0 < poll_s < math.inf):
        raise ValueError(f"poll_s: must be a number of seconds > 0 (got {poll_s!r})")


def flight_error(
    m: Mission, model: str, plant: Mission | None = None, start: bool = True
) -> str | None:
    """Why ``m`` cannot be flown on ``model`` as its own ``[controller]`` flies it, else None.

    It refuses a team's mission (``[[quadrotors]]``: :mod:`slungload.simulation.team_mission`
    flies it), checks the plant's start (``start``:
    :func:`slungload.config.load_start_error`), and for a controller of the interface,
    what a held input needs
    (:func:`slungload.simulation.stepper.held_input_error`). The one pre-flight check of
    :func:`fly`, ``fly_batch``, Monte Carlo studies and the commands.

    Parameters
    ----------
    m : Mission
        The mission, with its controller.
    model : str
        The plant model, ``"os4"``, ``"design"`` or ``"slow"``.
    plant : Mission or None, optional
        The mission whose plant flies, whose start is checked. Default: None (``m``).
    start : bool, optional
        Whether to check the plant's start. Default: True.

    Returns
    -------
    str or None
        The reason, or None if the mission can be flown.
    """
    if m.quadrotors or (plant is not None and plant.quadrotors):
        return (
            "quadrotors: a team mission ([[quadrotors]]) flies with `slungload run`"
            " (simulation.team_mission.fly_team); this flies one vehicle (Monte Carlo,"
            " tuning, margins, the reproduction and the environment on a team are not built"
            " yet, docs/team.md)"
        )
    if start and (msg := load_start_error(plant or m)):
        return msg
    if m.controller.name not in COMPILED_CONTROLLERS:
        from slungload.simulation.stepper import held_input_error

        return held_input_error(m, model)
    return None


def build_result(
    m: Mission,
    model: str,
    a: dict[str, np.ndarray],
    status: int,
    log: np.ndarray,
    events: np.ndarray,
    t: float,
    ctrans: np.ndarray,
    t_switch: float,
) -> FlightResult:
    """The :class:`FlightResult` of a flown mission.

    It is built from the log rows and event rows as the kernel left them.

    Parameters
    ----------
    m : Mission
        The mission flown.
    model : str
        The plant model flown.
    a : dict of str to numpy.ndarray
        The packed arrays of :func:`pack`.
    status : int
        The kernel's ``ST_*`` status code.
    log : numpy.ndarray
        The log rows written (columns ``kernel.L_*``, SI units).
    events : numpy.ndarray
        The event rows written (columns ``kernel.E_*``).
    t : float
        The final time (s).
    ctrans : numpy.ndarray
        The transport path's coefficients.
    t_switch : float
        The start of the transport (s), inf if it never began.

    Returns
    -------
    FlightResult
        The result of the flight.
    """
    evs = [
        Event(
            t=float(e[kn.E_T]),
            kind=ly.EVENT_NAMES[int(e[kn.E_KIND])],
            speed_along_cable=float(e[kn.E_SPEED]),
            energy_lost=float(e[kn.E_DENERGY]),
            impulse=float(e[kn.E_IMPULSE]),
        )
        for e in events
    ]
    tpath = None
    if np.isfinite(t_switch):
        i = int(np.searchsorted(log[:, kn.L_T], t_switch, side="right"))
        start = log[max(i - 1, 0), kn.L_X + ly.RL : kn.L_X + ly.RL + 3]
        tpath = MinDerivativePath(
            start=np.array(start),
            end=np.asarray(m.transport.target, float),
            order=6,
            duration=m.transport.duration,
        )
    return FlightResult(
        mission=m,
        model=model,
        status=ly.STATUS_NAMES[int(status)],
        t_final=float(t),
        t_switch=float(t_switch),
        log=log,
        events=evs,
        pull_path=pull_path(m),
        transport_path=tpath,
        arrays=a,
    )
