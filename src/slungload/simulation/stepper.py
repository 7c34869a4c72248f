"""A flight advanced one control period at a time, for controllers written in Python.

:class:`Flight` holds the hybrid state and flies the plant over one control period
with a held input (:func:`slungload.simulation.kernel.fly_period`, the very period
:func:`slungload.simulation.kernel.simulate` flies); between periods, Python code
decides the input (:meth:`Flight.fly` flies several periods with the input held in one
compiled call, as the Gymnasium environment's frames do). :func:`fly_with` flies a
mission with any controller of the interface in :mod:`slungload.controllers.interface`
and returns the same :class:`~slungload.simulation.mission.FlightResult` as
:func:`slungload.fly` (so the metrics, figures and CSV are the same); the Gymnasium
environment (:mod:`slungload.envs`) steps a :class:`Flight` too.

The mission's phases are handled here as in the kernel: the pull ends at the
slack→taut jerk or at the end of the pull path, and the transport path starts from the
load's position at that moment.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from slungload._checks import is_int
from slungload._jit import njit_noalloc
from slungload.config import Mission, MissionError
from slungload.controllers.mission import pull_reference_into
from slungload.models import layout as ly
from slungload.models.design import allocate
from slungload.models.plant import PLANTS, plant_spec
from slungload.models.sensors import measure, start_sensors
from slungload.simulation import kernel as kn
from slungload.simulation.mission import (
    FlightResult,
    build_result,
    check_progress,
    new_log,
    pack,
    require_mission,
    set_initial_state,
)
from slungload.trajectories import evaluate

if TYPE_CHECKING:
    from slungload.controllers.interface import Controller, Observation


@njit_noalloc
def seed_noise(S, tick, stream):
    """Seed the sensor noise generator for this flight (``S_SEED``, ``stream``) and
    control period ``tick``, so that flights stepped in any interleaving (several
    environments on one thread, or on several: numba's generator is per thread) each
    get their own reproducible noise. Nothing happens without noise."""
    if S[ly.S_NPOS] > 0 or S[ly.S_NVEL] > 0 or S[ly.S_NATT] > 0 or S[ly.S_NRATE] > 0:
        # (numba's nopython generator is seeded through the legacy API)
        np.random.seed((int(S[ly.S_SEED]) * 1000003 + stream * 7919 + tick) % 4294967295)  # noqa: NPY002


@njit(cache=True)
def _seeded_measure(x, buf, tick, S, stream):
    """:func:`measure` with the noise generator seeded by :func:`seed_noise`."""
    seed_noise(S, tick, stream)
    return measure(x, buf, tick, S)


@njit_noalloc(nogil=True, python=True)
def fly_periods(x, flags, u, stat, log, events, wk, n, t_max, t_stop, z_floor, upright, buf):
    """Fly up to ``n`` control periods with the input ``u`` held, in one compiled call;
    returns the number flown: the kernel's loop over periods
    (:func:`slungload.simulation.kernel.period_loop`, each period the kernel's
    :func:`~slungload.simulation.kernel.fly_period`) with a held input.

    Before each period it stops at the flight's end
    (:func:`~slungload.simulation.kernel.flight_over`: status not ok, the mission's end
    or ``t_max``, s) or at ``t_stop`` (s); after each, when the
    status is not ok, the quadrotor is below ``z_floor`` (m) or, if ``upright``, tilted
    past 90° (``R[2, 2] < 0``). With a sensor delay the state of every period flown
    goes into the delay buffer ``buf`` (:func:`slungload.models.sensors.record_state`),
    as measuring it would.
    """
    flat = wk[kn.W_FLAT]
    return kn.period_loop(
        x, flags, u, flat[kn.F_LDIAG : kn.F_LDIAG + ly.ND], stat, log, events, wk, buf, n,
        t_max, t_stop, z_floor, upright, False, flat[0:0],
    )  # fmt: skip


class Flight:
    """The hybrid state of one flight and the means to advance it period by period.

    ``Flight(mission, model, plant)`` starts where :func:`slungload.fly` starts (or at
    ``initial_state``). :meth:`measured` is the state the controller sees (sensor
    delay and noise of ``[sensors]``); :meth:`step` flies one control period holding
    the input ``u`` (layout ``U_*``: rotor speeds in ``u[U_W:U_W+4]``) with the
    kernel's own period (:func:`slungload.simulation.kernel.fly_period`), :meth:`fly`
    several; the sensors' delay buffer sees every period flown; :meth:`result`
    builds the :class:`FlightResult`. The run's state (time, log rows, events, phase
    switch) lives in the kernel's workspace ``wk``. The mission's path, take-up and lift
    offset are flown as its controller settings say, but the compiled controller's own
    states do not move (it does not fly here): a mission of the motor-aware controller
    flies the plant under the held input exactly as the paper's does.
    """

    def __init__(
        self,
        mission: Mission,
        model: str = "design",
        plant: Mission | None = None,
        initial_state: tuple[np.ndarray, np.ndarray] | None = None,
        stream: int = 0,
    ) -> None:
        if msg := held_input_error(mission, model):
            raise MissionError(msg)
        self.mission = mission
        self.model = model
        a = pack(mission, model, plant)
        set_initial_state(a, initial_state, model, plant or mission)
        # the compiled controller does not fly a held input: the motor-aware controller's
        # own states (motor model, command filter, torque observer), driven by its
        # commands, stay where they start (driven by the held input's NaN command
        # fields they made the flight diverge at once)
        a["Gn"] = a["Gn"].copy()
        a["Gn"][ly.G_MOTOR_AWARE] = 0.0
        self.arrays = a
        self.x = a["x0"].copy()
        self.flags = a["flags0"].copy()
        self.dt = mission.integration.control_period
        self.log = new_log(mission)
        self.events = np.zeros((kn.MAX_EVENTS, kn.NE))
        self.u = np.zeros(ly.NU)
        self.stream = stream
        self.stat = kn.mission_arrays(
            a["cpull"], a["Tpull"], a["P"], a["Pc"], a["Gn"], a["M"], a["S"], a["W"]
        )
        self.wk = kn.workspace()
        self._run = self.wk[kn.W_RUN]
        self._sensor_buf = start_sensors(self.x, a["S"])
        kn.start_run(self.x, self.flags, a["P"], a["M"], self.wk)
        self.t_max = min(float(a["S"][ly.S_TMAX]), mission.longest_flight_s)

    # --- the run state, kept by the kernel --------------------------------------
    @property
    def t(self) -> float:
        """Simulated time (s)."""
        return float(self._run[kn.RUN_T])

    @property
    def tick(self) -> int:
        """Control periods flown."""
        return int(self._run[kn.RUN_TICK])

    @property
    def status(self) -> int:
        """``ST_*`` status of the flight."""
        return int(self._run[kn.RUN_STATUS])

    @property
    def row(self) -> int:
        return int(self._run[kn.RUN_ROW])

    @property
    def nev(self) -> int:
        return int(self._run[kn.RUN_NEV])

    @property
    def t_switch(self) -> float:
        """Start of the transport phase (s; inf before)."""
        return float(self._run[kn.RUN_TSWITCH])

    @property
    def t_end(self) -> float:
        """End of the mission (s; inf before the transport)."""
        return float(self._run[kn.RUN_TEND])

    @property
    def ctrans(self) -> np.ndarray:
        """The transport path's coefficients (eqs. 15-16; zeros before)."""
        return self.wk[kn.W_CTRANS]

    def ctx(self) -> tuple:
        """The context tuple of the kernel's functions (:func:`kernel.python_context`)."""
        return kn.python_context(self.stat, self.wk)

    @property
    def done(self) -> bool:
        """The flight has ended: its status is not ok, or the mission (or the stop
        time) is over."""
        return bool(kn.flight_over(self._run, float(self.t_max)))

    @property
    def phase(self) -> str:
        return "transport" if self.flags[ly.F_PHASE] == 1 else "pull"

    def measured(self) -> np.ndarray:
        """The state the controller sees now (sensor delay and noise)."""
        return _seeded_measure(self.x, self._sensor_buf, self.tick, self.arrays["S"], self.stream)

    def references(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(ref_Q (5, 3), None)`` in the pull, ``(None, ref_L (7, 3))`` in transport."""
        a = self.arrays
        if self.flags[ly.F_PHASE] == 0:
            refQ = np.empty((5, 3))
            pull_reference_into(a["cpull"], float(a["Tpull"]), a["M"], self.t, refQ)
            return refQ, None
        Ttrans = float(a["M"][ly.M_TTRANS])
        return None, evaluate(self.ctrans, Ttrans, self.t - self.t_switch, 6)

    def log_row(self, diag: np.ndarray | None = None) -> None:
        """Log the current state with the held input (``diag``: the controller's
        diagnostics, layout ``D_*``; by default the references, and NaN elsewhere)."""
        if diag is None:
            diag = np.full(ly.ND, np.nan)
            rq, rl = self.references()
            if rq is not None:
                diag[ly.D_RQD : ly.D_RQD + 3] = rq[0]
            if rl is not None:
                diag[ly.D_RLD : ly.D_RLD + 3] = rl[0]
                if not self.flags[ly.F_TAUT]:
                    diag[ly.D_RQD : ly.D_RQD + 3] = rl[0] + [0.0, 0.0, self.mission.cable.length]
        row = self.row
        if row < self.log.shape[0]:
            dx = np.empty(self.x.shape[0])
            d2 = np.empty(ly.ND)
            ctx = self.ctx()
            T, N, NQ = kn.deriv(self.t, self.x, self.flags, self.u, ctx, dx, d2)
            kn.write_row(self.log, row, self.t, self.x, self.flags, self.u, diag, T, N, NQ, ctx)
            self._run[kn.RUN_ROW] = row + 1

    def step(self, u: np.ndarray) -> None:
        """Fly one control period with the input ``u`` (layout ``U_*``) held."""
        if self.done:
            raise RuntimeError("Flight.step: the flight is over")
        self.fly(u, 1)

    def fly(
        self,
        u: np.ndarray,
        periods: int,
        t_stop: float = np.inf,
        z_floor: float = -np.inf,
        upright: bool = False,
    ) -> int:
        """Fly up to ``periods`` control periods with ``u`` held, in one compiled call
        (:func:`fly_periods`: the same periods as as many :meth:`step` calls, without
        Python between them); returns the number flown, 0 once the flight is over.

        Stops early at the flight's end, at ``t_stop`` (s; before a period starting
        there), or after a period that leaves the quadrotor below ``z_floor`` (m) or,
        with ``upright``, tilted past 90°."""
        if not is_int(periods) or periods < 0:
            raise ValueError(f"periods: must be a whole number >= 0 (got {periods!r})")
        u = np.ascontiguousarray(u, dtype=float)
        if u.shape != (ly.NU,):  # (the compiled period reads it unchecked)
            raise ValueError(f"u: must have shape ({ly.NU},), layout U_* (got {u.shape})")
        self.u = u
        return int(
            fly_periods(
                self.x, self.flags, self.u, self.stat, self.log, self.events, self.wk,
                int(periods), float(self.t_max), float(t_stop), float(z_floor), bool(upright),
                self._sensor_buf,
            )
        )  # fmt: skip

    def result(self) -> FlightResult:
        """The flight so far as a :class:`FlightResult`."""
        row = self.row
        if row > 0 and (self.log[row - 1, 0] != self.t or self.status != ly.ST_OK):
            row = kn.log_state(self.log, row, self.t, self.x, self.flags, self.u, self.ctx())
            self._run[kn.RUN_ROW] = row
        n = min(row, self.log.shape[0])
        return build_result(
            self.mission, self.model, self.arrays, self.status, self.log[:n],
            self.events[: min(self.nev, kn.MAX_EVENTS)], self.t, self.ctrans.copy(),
            self.t_switch,
        )  # fmt: skip


def observation(f: Flight, xm: np.ndarray) -> Observation:
    """The :class:`~slungload.controllers.interface.Observation` of measured state ``xm``.

    Parameters
    ----------
    f : Flight
        The flight: its time (s), phase, contact flags, references and mission.
    xm : numpy.ndarray
        The measured state (layout in :mod:`slungload.models.layout`, SI units), e.g.
        :meth:`Flight.measured`.

    Returns
    -------
    Observation
        Time (s), phase, ``taut``, ``load_on_ground``, the quadrotor's position (m),
        velocity (m/s), attitude ``R`` and body rate ``Omega`` (rad/s), the load's
        position (m) and velocity (m/s), the references and the mission (copies).
    """
    from slungload.controllers.interface import Observation

    rq, rl = f.references()
    return Observation(
        t=f.t,
        phase=f.phase,
        taut=bool(f.flags[ly.F_TAUT]),
        load_on_ground=bool(f.flags[ly.F_GROUND]),
        r_Q=xm[ly.RQ : ly.RQ + 3].copy(),
        v_Q=xm[ly.VQ : ly.VQ + 3].copy(),
        R=xm[ly.ROT : ly.ROT + 9].reshape(3, 3).copy(),
        Omega=xm[ly.OMG : ly.OMG + 3].copy(),
        r_L=xm[ly.RL : ly.RL + 3].copy(),
        v_L=xm[ly.VL : ly.VL + 3].copy(),
        ref_Q=rq,
        ref_L=rl,
        mission=f.mission,
    )


def command_to_input(cmd: Any, Pc: np.ndarray) -> np.ndarray:
    """The kernel input (layout ``U_*``) of a :class:`Command`.

    The input holds the command's rotor speeds, or the speeds that realise its thrust and
    torque (eq. 1 inverted, clipped to the limits).

    Parameters
    ----------
    cmd : Command
        The controller's command: rotor speeds (rad/s), or thrust (N) and torque (N m).
    Pc : numpy.ndarray
        The controller's physical parameters (layout ``P_*``, SI units): the rotor speed
        limits and the factors of eq. 1.

    Returns
    -------
    numpy.ndarray
        The input, length ``NU``: rotor speeds (rad/s) in ``U_W:U_W+4``, the thrust (N)
        and torque (N m) in ``U_UD`` and ``U_TAU:U_TAU+3`` (NaN when the command gives
        rotor speeds), NaN in ``U_QZD:U_QZD+3``.
    """
    u = np.zeros(ly.NU)
    if cmd.rotor_speeds is not None:
        w = np.clip(np.asarray(cmd.rotor_speeds, float), Pc[ly.P_WMIN], Pc[ly.P_WMAX])
        u[ly.U_UD] = np.nan
        u[ly.U_TAU : ly.U_TAU + 3] = np.nan
    else:
        w, _ = allocate(float(cmd.thrust), np.asarray(cmd.torque, float), Pc)
        u[ly.U_UD] = cmd.thrust
        u[ly.U_TAU : ly.U_TAU + 3] = cmd.torque
    u[ly.U_QZD : ly.U_QZD + 3] = np.nan
    u[ly.U_W : ly.U_W + 4] = w
    return u


class ControllerError(ValueError):
    """A controller returned something that is not a valid :class:`Command`."""


def _command(controller: Any, obs: Any) -> Any:
    """``controller.command(obs)``, checked: a :class:`ControllerError` names the time,
    the phase and what was wrong, instead of a state of NaN further on."""
    from slungload.controllers.interface import Command, InvalidCommand

    where = f"{type(controller).__name__}.command at t = {obs.t:.6f} s ({obs.phase} phase)"
    try:
        cmd = controller.command(obs)
    except InvalidCommand as e:  # built inside the controller; its own errors pass through
        raise ControllerError(f"{where}: {e}") from e
    if not isinstance(cmd, Command):
        raise ControllerError(f"{where}: returned {type(cmd).__name__}, not a Command")
    return cmd


def fly_with(
    mission: Mission,
    controller: Controller,
    model: str = "design",
    plant: Mission | None = None,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
    progress: Callable[[float, float], None] | None = None,
    poll_s: float = 0.1,
) -> FlightResult:
    """Fly ``mission`` with ``controller`` on ``model``.

    Parameters
    ----------
    mission : Mission
        The mission to fly; the controller's model when ``plant`` is given.
    controller : Controller
        A controller of the interface of :mod:`slungload.controllers.interface`:
        ``command(obs) -> Command``, optional ``reset(mission)``.
    model : {"design", "os4"}, optional
        Plant model (as in :func:`slungload.fly`). Default: ``"design"``.
    plant : Mission or None, optional
        The plant's mission, as in :func:`slungload.fly`. Default: None (``mission``).
    initial_state : tuple of (numpy.ndarray, numpy.ndarray) or None, optional
        ``(x0, flags0)``, as in :func:`slungload.fly`. Default: None, the mission's start.
    progress : callable or None, optional
        ``progress(t_s, t_end_s)`` (s), called about every ``poll_s`` s of wall time, as in
        :func:`slungload.fly`. Default: None.
    poll_s : float, optional
        Wall time (s) between calls of ``progress``. Default: 0.1.

    Returns
    -------
    FlightResult
        The same :class:`FlightResult` as :func:`slungload.fly` (times in s, log in SI
        units); the log's columns of the paper's laws (Lyapunov functions, their errors)
        are NaN, and its ``controller`` names ``controller``'s class.
    """
    if not callable(getattr(controller, "command", None)):
        raise TypeError("controller: needs a method command(obs) -> Command")
    require_mission(mission, "mission")
    require_mission(plant, "plant", optional=True)
    check_progress(progress, poll_s)
    f = Flight(mission, model, plant, initial_state)
    if callable(getattr(controller, "reset", None)):
        controller.reset(mission)
    Pc = f.arrays["Pc"]
    next_report = time.monotonic() + poll_s
    while True:
        if progress is not None and time.monotonic() >= next_report:
            progress(f.t, f.t_end if math.isfinite(f.t_end) else f.t_max)
            next_report = time.monotonic() + poll_s
        obs = observation(f, f.measured())
        f.u = command_to_input(_command(controller, obs), Pc)
        f.log_row()
        if f.done:
            break
        f.step(f.u)
        if f.done:
            break
    if progress is not None:
        progress(f.t, f.t)
    r = f.result()
    # the kernel's event rows carry the paper's laws' diagnostics (Lyapunov functions,
    # errors of its attitude and cable laws): they are not this controller's
    r.log[:, kn.L_DIAG + ly.D_PSIR : kn.L_DIAG + ly.ND] = np.nan
    r.controller = controller_label(controller)
    return r


def held_input_error(mission: Mission, model: str = "design") -> str | None:
    """Why ``mission`` cannot be flown on ``model`` with a held input, else None.

    The input is held over each control period by a controller of the interface, an
    agent, or :class:`Flight`.

    Parameters
    ----------
    mission : Mission
        The mission (``integration.continuous_control`` must be false).
    model : str, optional
        The plant model (one without an attitude of its own, ``"slow"``, cannot be
        flown so). Default: ``"design"``.

    Returns
    -------
    str or None
        The reason, one line; None if it can be flown.
    """
    if mission.integration.continuous_control:
        return (
            "integration.continuous_control: evaluates the paper's compiled controller at"
            " every Runge-Kutta stage, over the input given here; a held input (a"
            " controller of your own, an agent) needs it false"
        )
    spec = plant_spec(model)
    if not spec.attitude:
        ok = " or ".join(repr(p.name) for p in PLANTS if p.attitude)
        return (
            f"model: {model!r} flies the paper's thrust and thrust-direction commands"
            " (Sec. 4.4), which a held input does not give; fly a controller of the"
            f" interface on {ok}"
        )
    return None


def controller_label(controller: Any) -> str:
    """``module:Class`` of a controller object, as a mission's ``[controller]`` names it.

    Parameters
    ----------
    controller : object
        The controller object.

    Returns
    -------
    str
        ``module:Class`` of its type (qualified name).
    """
    cls = type(controller)
    return f"{cls.__module__}:{cls.__qualname__}"
