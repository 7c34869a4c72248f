"""The pick-up-and-transport mission as a Gymnasium environment.

:class:`PickUpTransportEnv` steps a :class:`~slungload.simulation.stepper.Flight` (the
hybrid slack/taut model, the same compiled integrator, events and reset maps as
:func:`slungload.fly`) with the agent's action held over ``frame_skip`` control periods.
The mission's phases and references stay the package's business, exactly as for a
Python controller (:mod:`slungload.controllers.interface`): the pull phase flies the
quadrotor along the 7th-order path to ``L`` above the load and ends at the slack→taut
jerk (or at the path's end); the transport phase carries the load along the 11th-order
path to the target.

The page ``docs/gym.md`` describes the spaces, reward, termination and seeding with an
example loop; the class docstring below is the reference.
"""

from __future__ import annotations

import math
from typing import Any, Literal, TypedDict

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from slungload._checks import is_int, is_real
from slungload.config import Mission, MissionError, default_mission, load_start_error
from slungload.envs import kernel as ek
from slungload.envs.kernel import (  # noqa: F401  (the observation's layout, re-exported)
    ERROR_CLIP_M,
    OBS_DIM,
    OBS_GROUND,
    OBS_LOAD_ERROR,
    OBS_LOAD_REL,
    OBS_OMEGA,
    OBS_PHASE,
    OBS_QUAD_ERROR,
    OBS_R,
    OBS_TAUT,
    OBS_TIME,
    OBS_V_L,
    OBS_V_Q,
)
from slungload.models import layout as ly
from slungload.models.plant import PLANTS
from slungload.simulation.packing import initial_state, physical_parameters
from slungload.simulation.stepper import Flight, held_input_error

ActionMode = Literal["wrench", "rotors"]
#: a registered plant with rotors and an attitude (models.plant.PLANTS): "design", "os4", ...
ModelName = str


class EnvOptions(TypedDict, total=False):
    """The keyword arguments of :class:`PickUpTransportEnv` (their defaults and meaning
    are its constructor's), as :class:`~slungload.envs.vector.PickUpTransportVectorEnv`
    takes them for every sub-environment."""

    mission: Mission | None
    model: ModelName
    action_mode: ActionMode
    frame_skip: int
    horizon_s: float | None
    init_noise_m: float
    effort_weight: float
    airborne_bonus: float
    failure_penalty: float
    render_mode: str | None


def _real(value: Any) -> float:
    """``value`` as a float if it is a real number (:func:`slungload._checks.is_real`), else
    NaN, which every range check refuses."""
    return float(value) if is_real(value) else math.nan


def _action(action: Any) -> np.ndarray:
    """An action as 4 floats clipped to [-1, 1]; anything else, or NaN, is refused."""
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"action: must be 4 numbers in [-1, 1] (got {action!r})") from None
    if a.shape != (4,):
        raise ValueError(f"action: must have shape (4,) (got {a.shape})")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action: must be finite (got {a})")
    return np.clip(a, -1.0, 1.0)


class PickUpTransportEnv(gym.Env[np.ndarray, np.ndarray]):
    """Pick a cable-suspended load up off the ground and carry it to a target.

    Args:
        mission: the mission (default :func:`slungload.default_mission`): masses,
            cable, start, target, durations, sensors, wind, control period, ...
        model: plant model, ``"design"`` (the paper's eqs. 1-10), ``"os4"`` (the
            detailed OS4 evaluation model; its motors lag the commanded speeds) or
            another registered plant with rotors and an attitude.
        action_mode: ``"wrench"`` or ``"rotors"`` (below).
        frame_skip: control periods (``mission.integration.control_period``, 1 ms
            by default) per environment step, the action held over them (default 10:
            10 ms steps).
        horizon_s: episode length (s); default (``None``) the whole mission
            (``pull.duration + transport.duration + transport.hold``; it ends earlier
            when the jerk ends the pull early).
        init_noise_m: half-width (m) of the uniform perturbation of the initial
            quadrotor and load horizontal positions (x, y, each independently), drawn
            from ``self.np_random`` at reset. The heights are kept (the load rests on
            the surface) and a draw that would not leave the cable slack is redrawn.
        effort_weight: weight of the action-effort term of the reward (per step).
        airborne_bonus: reward per step while the load is in the air in transport.
        failure_penalty: subtracted from the reward of a step that terminates.
        render_mode: only ``None``: nothing is rendered here. ``slungload animate
            RUN_DIR`` renders the logs of ``slungload run``; the flight of an episode is
            ``env.unwrapped.flight``.

    **Actions** (``Box(-1, 1, (4,), float32)``, clipped to the box):

    - ``"rotors"``: ``a[i]`` maps linearly to rotor speed ``i`` (eq. 1 order) in
      ``[quadrotor.rotor_speed_min, quadrotor.rotor_speed_max]`` (rad/s), the range of
      the controller's model (the mission's ``[quadrotor]``): ``a = -1`` is the lower
      limit, ``a = 1`` the upper.
    - ``"wrench"``: ``a[0]`` maps to the total thrust ``U = (a[0] + 1) m_Q g`` in
      ``[0, 2 m_Q g]`` (N; ``a[0] = 0`` is the quadrotor's own weight, ``m_Q`` the
      mission's quadrotor mass), ``a[1:4]`` to the body torques ``τ = a[1:4] τ_max`` (N m)
      with ``τ_max = (d c_T Δ, d c_T Δ, 2 c_D Δ)``, ``Δ = ω_max² − ω_min²``: the largest
      roll/pitch torque one rotor pair gives and the largest yaw torque both pairs give
      (0.83, 0.83 and 0.17 N m for the default quadrotor). The wrench becomes rotor
      speeds through eq. 1 inverted, each ``ω_i²`` clipped to the rotor range
      (:func:`~slungload.envs.kernel.action_input_into`), so a wrench beyond
      the rotors' reach saturates.

    **Observation** (``Box`` of ``float32``, length 31; SI units; world frame z up;
    "measured" = through the mission's sensor delay and noise, ``Flight.measured()``):

    ======  =======================================================================
    index   meaning
    ======  =======================================================================
    0:3     quadrotor position error ``r_Q - target`` (m), measured ``r_Q``; target:
            pull ``r_Q^d`` (the pull path), transport ``r_L^d + L e3`` (above the load
            reference)
    3:6     quadrotor velocity ``v_Q`` (m/s), measured
    6:15    attitude ``R`` (body to world), row-major, measured, in [-1, 1]
    15:18   body angular velocity ``Ω`` (rad/s), measured
    18:21   load position relative to the quadrotor ``r_L - r_Q`` (m), measured
    21:24   load velocity ``v_L`` (m/s), measured
    24:27   transport: load position error ``r_L - r_L^d`` (m), measured; pull: zeros
    27      cable taut (1) or slack (0)
    28      load resting on the surface (1) or not (0)
    29      phase: pull (0) or transport (1)
    30      normalised time ``t / T`` in [0, 1], ``T`` the episode length (s)
    ======  =======================================================================

    Non-finite values (only after a divergence, which terminates) are replaced by 0.

    **Reward** per step, from the true state at the step's end:
    ``-e - effort_weight * mean(a²) + airborne_bonus * [transport and load in the air]``
    with ``e`` the tracking error of the active phase (pull: ``|r_Q - r_Q^d|``,
    transport: ``|r_L - r_L^d|``, m, clipped to 10 m) and ``a`` the action as given
    (clipped to the box); a step that terminates adds ``-failure_penalty``.

    **Termination** (a failure, ``info["failure"]``), checked after every control
    period on the true state: ``"ground"``, the quadrotor hits the surface faster than
    ``integration.crash_speed`` (default 1 m/s; the flight's status is then
    ``"crashed"``; slower, it rests on its landing gear, as it does at the start of the
    default mission, and may take off again); ``"status"``, the flight's status is
    otherwise not ok (diverged, chattering events, event log full); ``"tilt"``, it tilts
    past 90° (``R[2, 2] < 0``).
    **Truncation**: the mission's end, or ``horizon_s``.

    ``info``: ``status`` (the flight's, ``"ok"``, ``"diverged"``, ...), ``failure``
    (``""``, or ``"status"``, ``"ground"``, ``"tilt"``), ``t`` (s), ``phase``
    (``"pull"``/``"transport"``), ``taut``, ``load_on_ground``, ``tracking_error_m``
    (the active phase's ``e``), ``quad_error_m`` (``|r_Q - target|``) and, in
    transport, ``load_error_m`` (``|r_L - r_L^d|``), all from the true state.

    **Seeding**: ``reset(seed=s)`` seeds ``self.np_random``; each reset draws from it the
    mission's sensor noise seed (``sensors.seed``) and the initial perturbation, so the
    same seed gives the same episode for the same actions.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        mission: Mission | None = None,
        model: ModelName = "design",
        action_mode: ActionMode = "wrench",
        frame_skip: int = 10,
        horizon_s: float | None = None,
        init_noise_m: float = 0.02,
        effort_weight: float = 0.01,
        airborne_bonus: float = 0.5,
        failure_penalty: float = 100.0,
        render_mode: str | None = None,
    ) -> None:
        flown = [p.name for p in PLANTS if p.attitude]
        if model not in flown:
            raise ValueError(f"model: must be one of {', '.join(flown)} (got {model!r})")
        if action_mode not in ("wrench", "rotors"):
            raise ValueError(f"action_mode: must be 'wrench' or 'rotors' (got {action_mode!r})")
        if not is_int(frame_skip):
            raise TypeError(f"frame_skip: must be an int (got {frame_skip!r})")
        if frame_skip < 1:
            raise ValueError(f"frame_skip: must be >= 1 (got {frame_skip})")
        if horizon_s is not None and not _real(horizon_s) > 0.0:
            raise ValueError(f"horizon_s: must be > 0 s or None (got {horizon_s!r})")
        self.mission = default_mission() if mission is None else mission
        if not isinstance(self.mission, Mission):
            raise TypeError(f"mission: must be a slungload Mission (got {type(mission)})")
        # the agent's action is held over each period, and the episode starts from the
        # mission's own start (perturbed): both checked here, not at the first reset
        if self.mission.quadrotors:
            raise MissionError(
                "mission: quadrotors: a team mission ([[quadrotors]]) has no environment yet"
                " (this environment flies one vehicle; docs/team.md)"
            )
        for msg in (held_input_error(self.mission), load_start_error(self.mission)):
            if msg:
                raise MissionError(f"mission: {msg}")
        L = self.mission.cable.length
        if not 0.0 <= _real(init_noise_m) < L:
            raise ValueError(
                f"init_noise_m: must be >= 0 m and below cable.length = {L:g} m "
                f"(got {init_noise_m!r})"
            )
        for name, value in (
            ("effort_weight", effort_weight),
            ("airborne_bonus", airborne_bonus),
            ("failure_penalty", failure_penalty),
        ):
            if not math.isfinite(_real(value)):
                raise ValueError(f"{name}: must be a finite number (got {value!r})")
        if render_mode is not None:
            raise ValueError(
                f"render_mode: must be None (got {render_mode!r}); "
                "use `slungload animate RUN_DIR` to render a flight's log"
            )
        # the flight's own length (its hold and integration.stop_time included)
        periods = round(self.mission.longest_flight_s / self.mission.integration.control_period)
        if frame_skip > periods:
            raise ValueError(
                f"frame_skip: must be at most the mission's {periods} control periods "
                f"(got {frame_skip})"
            )
        self.model = model
        self.action_mode = action_mode
        self.frame_skip = int(frame_skip)
        self.init_noise_m = float(init_noise_m)
        self.effort_weight = float(effort_weight)
        self.airborne_bonus = float(airborne_bonus)
        self.failure_penalty = float(failure_penalty)
        self.render_mode = render_mode

        m = self.mission
        mission_s = m.longest_flight_s  # the mission's end, or integration.stop_time
        self.episode_s = mission_s if horizon_s is None else min(float(horizon_s), mission_s)
        self._Pc = physical_parameters(m)  # the controller's (design) model
        q = m.quadrotor
        self._w_min, self._w_max = q.rotor_speed_min, q.rotor_speed_max
        dw2 = q.rotor_speed_max**2 - q.rotor_speed_min**2
        #: torque limits of the wrench mode (N m)
        self.tau_max = np.array(
            [
                q.arm_length * q.thrust_coefficient * dw2,
                q.arm_length * q.thrust_coefficient * dw2,
                2.0 * q.drag_coefficient * dw2,
            ]
        )
        #: thrust of a[0] = 0 in the wrench mode: the quadrotor's weight m_Q g (N)
        self.hover_thrust = q.mass * m.environment.gravity
        self._L = m.cable.length

        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        low = np.full(OBS_DIM, -np.inf, dtype=np.float32)
        high = np.full(OBS_DIM, np.inf, dtype=np.float32)
        low[OBS_R], high[OBS_R] = -1.0, 1.0
        low[OBS_TAUT : OBS_TIME + 1] = 0.0
        high[OBS_TAUT : OBS_TIME + 1] = 1.0
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._obs_low, self._obs_high = low, high
        #: the settings of the compiled step (slungload.envs.kernel, layout E_*)
        self._E = np.zeros(ek.NE_ENV)
        E = self._E
        E[ek.E_MODE] = ek.MODE_ROTORS if action_mode == "rotors" else ek.MODE_WRENCH
        E[ek.E_SKIP] = self.frame_skip
        E[ek.E_TMAX] = mission_s  # (each reset sets the flight's own, Flight.t_max)
        E[ek.E_EPISODE] = self.episode_s
        E[ek.E_HOVER] = self.hover_thrust
        E[ek.E_TAU : ek.E_TAU + 3] = self.tau_max
        E[ek.E_WMIN], E[ek.E_WMAX] = self._w_min, self._w_max
        E[ek.E_L] = self._L
        E[ek.E_EFFORT] = self.effort_weight
        E[ek.E_BONUS] = self.airborne_bonus
        E[ek.E_PENALTY] = self.failure_penalty
        self._obs = np.zeros(OBS_DIM, dtype=np.float32)
        self._info_row = np.zeros(ek.NI)
        self.flight: Flight | None = None

    # --- actions ------------------------------------------------------------------
    def action_to_input(self, action: np.ndarray) -> np.ndarray:
        """The kernel input (layout ``U_*``; rotor speeds in rad/s) of an action."""
        u = np.zeros(ly.NU)
        ek.action_input_into(_action(action), self._E, self._Pc, u)
        return u

    # --- gymnasium API ------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode (``options`` is not used). Returns ``(obs, info)``."""
        super().reset(seed=seed)
        self.flight = self.new_flight(self.np_random)
        self._info_row[:] = 0.0
        f = self.flight
        self._E[ek.E_TMAX] = f.t_max
        ek.observe_into(
            f.x, f.flags, f.stat, f.wk, f._sensor_buf, f.stream, self._E, self._obs_low,
            self._obs_high, self._obs, self._info_row,
        )  # fmt: skip
        return self._obs.copy(), info_dict(self._info_row)

    def new_flight(self, rng: np.random.Generator) -> Flight:
        """The flight of a new episode: the mission with a sensor noise seed drawn from
        ``rng``, from its start perturbed by ``init_noise_m`` (drawn from ``rng`` too)."""
        m = self.mission
        sensor_seed = int(rng.integers(0, 2**31 - 1))
        mission = m.model_copy(
            update={"sensors": m.sensors.model_copy(update={"seed": sensor_seed})}
        )
        x0, flags0 = initial_state(mission, self.model)
        n = self.init_noise_m
        if n > 0.0:
            for _ in range(100):
                d = rng.uniform(-n, n, size=4)
                rq = x0[ly.RQ : ly.RQ + 3] + [d[0], d[1], 0.0]
                rl = x0[ly.RL : ly.RL + 3] + [d[2], d[3], 0.0]
                if np.linalg.norm(rq - rl) < self._L * (1.0 - 1e-9):
                    x0[ly.RQ : ly.RQ + 3] = rq
                    x0[ly.RL : ly.RL + 3] = rl
                    break
            else:  # never silently the unperturbed start
                raise ValueError(
                    f"init_noise_m: {n:g} m left the cable slack in none of 100 draws; "
                    "choose a smaller perturbation"
                )
        return Flight(mission, self.model, initial_state=(x0, flags0))

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Fly ``frame_skip`` control periods with the action held (in one compiled
        call, :func:`slungload.envs.kernel.step_env`, stopping after the first period
        that fails)."""
        f = self.flight
        if f is None:
            raise RuntimeError("PickUpTransportEnv.step: call reset() first")
        a = _action(action)
        row = self._info_row
        ek.step_env(
            a, f.x, f.flags, f.u, f.stat, f.log, f.events, f.wk, f._sensor_buf, f.stream,
            self._E, self._obs_low, self._obs_high, self._obs, row,
        )  # fmt: skip
        return (
            self._obs.copy(),
            float(row[ek.I_REWARD]),
            bool(row[ek.I_TERM]),
            bool(row[ek.I_TRUNC]),
            info_dict(row),
        )

    def close(self) -> None:
        """Drop the flight."""
        self.flight = None

    def _failure_of(self, f: Flight) -> str:
        """The failure (termination) of flight ``f``'s current state, or ``""``."""
        return ek.FAILURE_NAMES[ek.failure_of(f._run, f.x)]


def info_dict(row: np.ndarray) -> dict[str, Any]:
    """The ``info`` of a step from its row ``I_*`` (:mod:`slungload.envs.kernel`).

    Parameters
    ----------
    row : numpy.ndarray
        The step's info row, indexed by ``I_*`` (:mod:`slungload.envs.kernel`), SI units.

    Returns
    -------
    dict of str to Any
        ``status``, ``failure``, ``t`` (s), ``phase`` (``"pull"`` or ``"transport"``),
        ``taut``, ``load_on_ground``, ``quad_error_m`` and ``tracking_error_m`` (m); in
        the transport phase also ``load_error_m`` (m).
    """
    info: dict[str, Any] = {
        "status": ly.STATUS_NAMES.get(int(row[ek.I_STATUS]), str(row[ek.I_STATUS])),
        "failure": ek.FAILURE_NAMES[int(row[ek.I_FAIL])],
        "t": float(row[ek.I_T]),
        "phase": "transport" if row[ek.I_PHASE] == 1.0 else "pull",
        "taut": bool(row[ek.I_TAUT]),
        "load_on_ground": bool(row[ek.I_GROUND]),
        "quad_error_m": float(row[ek.I_QERR]),
        "tracking_error_m": float(row[ek.I_TRACK]),
    }
    if row[ek.I_PHASE] == 1.0:
        info["load_error_m"] = float(row[ek.I_LERR])
    return info
