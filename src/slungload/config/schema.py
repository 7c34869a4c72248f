"""The mission's schema: validated, immutable pydantic v2 sections, the
:class:`Mission` that holds them, and :func:`default_mission` (the package docstring,
:mod:`slungload.config`, gives the defaults' sources and the gain tables' reading)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from slungload.config.errors import (
    MissionError,
    fmt_num,
    fmt_value,
    format_validation_error,
    one_line,
)
from slungload.controllers.compiled import COMPILED_NAMES, controller_spec

# --------------------------------------------------------------------------- types

#: A finite float; strict (a string or a bool is an error), ints are accepted.
StrictFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
StrictInt = Annotated[int, Strict()]
StrictBool = Annotated[bool, Strict()]


def _check_vec3(value: Any) -> Any:
    if not isinstance(value, list | tuple):
        raise PydanticCustomError(
            "vector_type",
            "must be a list of 3 numbers",
        )
    if len(value) != 3:
        raise PydanticCustomError(
            "vector_length",
            "must be a list of 3 numbers, got {length}",
            {"length": len(value)},
        )
    return tuple(value)


#: A 3-vector of finite floats, given as a list (TOML array) of exactly 3 numbers.
Vec3 = Annotated[tuple[StrictFloat, StrictFloat, StrictFloat], BeforeValidator(_check_vec3)]
_PositiveFloat = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0)]
#: A 3-vector of finite floats > 0.
PositiveVec3 = Annotated[
    tuple[_PositiveFloat, _PositiveFloat, _PositiveFloat], BeforeValidator(_check_vec3)
]


def _field(default: Any, unit: str, description: str, **constraints: Any) -> Any:
    """A field whose description ends with its unit; the unit is also kept in metadata."""
    return Field(
        default,
        description=f"{description} [{unit}]",
        json_schema_extra={"unit": unit},
        **constraints,
    )


_CONFIG = ConfigDict(extra="forbid", frozen=True)

#: the most control periods a flight may have: its log (63 floats a period) is held in
#: memory, 2.5 GB at this bound (83 min of flight at 1 kHz)
MAX_CONTROL_PERIODS = 5_000_000
#: the most RK4 steps a flight may take (control periods x substeps): a work budget,
#: about half an hour of one core at the compiled core's rate (30,000 steps/s on OS4)
MAX_RK4_STEPS = 50_000_000
#: the most samples of a gust series (3 floats each, held in memory: 240 MB)
MAX_GUST_SAMPLES = 10_000_000
#: the entry-point group through which installed packages register controllers
#: (controllers.registry)
CONTROLLER_ENTRY_POINTS = "slungload.controllers"
#: floats in a row of the flight's log (simulation.kernel.NLOG; tested equal), one row
#: per control period
LOG_FLOATS_PER_PERIOD = 79
#: memory a control period of flight costs beyond its log row (bytes): the time series'
#: own columns and the metrics' error norms (measured: docs/reliability.md)
EXTRA_BYTES_PER_PERIOD = 200
#: what any run needs besides (MB): the interpreter, numpy, numba and the compiled core
BASE_MEMORY_MB = 300.0
#: seeds go to numpy's generators: below 2**63
MAX_SEED = 2**63 - 1
#: columns of ``[gains.motor] state_feedback`` (controllers.state_feedback.N_COORDS;
#: tested equal)
STATE_FEEDBACK_COORDS = 23


def _cross_error(field: str, message: str) -> PydanticCustomError:
    """A cross-field error; ``field`` is the dotted path relative to the model."""
    return PydanticCustomError(
        "mission_constraint", "{message}", {"field": field, "message": message}
    )


# ------------------------------------------------------------------------ sections


class Quadrotor(BaseModel):
    """Quadrotor design-model parameters (defaults: Bouabdallah's papers' set [S3])."""

    model_config = _CONFIG

    position: Vec3 = _field(
        (0.0, 0.0, 0.0), "m", "initial hover position r_Q(0) of the quadrotor, world frame, z up"
    )
    yaw: StrictFloat = _field(0.0, "rad", "desired yaw angle, held constant (eq. 34)")
    mass: StrictFloat = _field(0.65, "kg", "quadrotor mass m_Q", gt=0.0)
    inertia: PositiveVec3 = _field(
        (7.5e-3, 7.5e-3, 1.3e-2),
        "kg m^2",
        "diagonal (Ixx, Iyy, Izz) of the quadrotor inertia matrix J_Q, body frame",
    )
    arm_length: StrictFloat = _field(
        0.23, "m", "distance d from the centre of mass to each rotor axis (eq. 1)", gt=0.0
    )
    thrust_coefficient: StrictFloat = _field(
        3.13e-5, "N s^2", "rotor thrust factor c_T: thrust = c_T * omega^2", gt=0.0
    )
    drag_coefficient: StrictFloat = _field(
        7.5e-7, "N m s^2", "rotor drag factor c_D: reaction torque = c_D * omega^2", gt=0.0
    )
    # (bounded: no rotor spins at 10,000 rad/s, and eq. 1 squares the speed)
    rotor_speed_min: StrictFloat = _field(
        23.9, "rad/s", "lowest rotor speed (OS4 simulator V1.1 byte range [S1])", ge=0.0,
        le=1e4,
    )  # fmt: skip
    rotor_speed_max: StrictFloat = _field(
        340.6, "rad/s", "highest rotor speed (OS4 simulator V1.1 byte range [S1])", gt=0.0,
        le=1e4,
    )  # fmt: skip
    drag_area: StrictFloat = _field(
        0.0,
        "m^2",
        "airframe drag area C_d A in wind, design model (0: the paper's drag-free model;"
        " the OS4 model uses its own body drag)",
        ge=0.0,
        le=1.0,
    )

    @model_validator(mode="after")
    def _check(self) -> Quadrotor:
        if self.rotor_speed_min >= self.rotor_speed_max:
            raise _cross_error(
                "rotor_speed_min",
                f"must be < quadrotor.rotor_speed_max = {fmt_num(self.rotor_speed_max)} rad/s "
                f"(got {fmt_num(self.rotor_speed_min)})",
            )
        return self


class Load(BaseModel):
    """The cable-suspended point-mass load."""

    model_config = _CONFIG

    mass: StrictFloat = _field(0.1, "kg", "load mass m_L", gt=0.0)
    position: Vec3 = _field(
        (-0.5, -0.2, 0.0), "m", "initial load position r_L(0), resting on the surface"
    )
    drag_area: StrictFloat = _field(
        0.0,
        "m^2",
        "load drag area C_d A: quadratic drag in the air-relative velocity (0: the paper's"
        " drag-free point mass)",
        ge=0.0,
        le=1.0,
    )


class Cable(BaseModel):
    """The massless inextensible cable."""

    model_config = _CONFIG

    length: StrictFloat = _field(1.0, "m", "cable length L", gt=0.0)


class Surface(BaseModel):
    """The horizontal surface the load rests on before pick-up."""

    model_config = _CONFIG

    height: StrictFloat = _field(0.0, "m", "height z of the horizontal surface")
    friction: StrictFloat = _field(
        0.5,
        "no unit",
        "Coulomb friction coefficient holding the resting load against the wind's drag,"
        " up to friction x normal force (the cable slides it freely, as in the paper)",
        ge=0.0,
        le=10.0,
    )


class PullSection(BaseModel):
    """Cable-pulling phase: minimum-snap path from the start to L above the load."""

    model_config = _CONFIG

    duration: StrictFloat = _field(
        8.0,
        "s",
        "duration of the 7th-order minimum-snap path from the start to cable.length above the load",
        gt=0.0,
    )


class TransportSection(BaseModel):
    """Transport phase: the load is carried to the target."""

    model_config = _CONFIG

    target: Vec3 = _field((1.0, -2.0, 3.0), "m", "final desired load position r_L^d")
    duration: StrictFloat = _field(
        20.0,
        "s",
        "duration of the load's 11th-order minimum-6th-derivative path to the target",
        gt=0.0,
    )
    hold: StrictFloat = _field(
        0.0, "s", "extra time flown at the target after the path ends", ge=0.0
    )


_TableValues = Literal["K", "k"]


def _scaled(value: float, epsilon: float, table_values: str) -> float:
    return value / epsilon if table_values == "K" else value


class _PhaseGains(BaseModel):
    """Common part of the two gain tables: the reading of the attitude gains."""

    def effective(self, table_values: _TableValues = "K") -> dict[str, float]:
        """Gains the controller uses; k_psi_R, k_E_psi_R divided by epsilon under "K"."""
        gains = self.model_dump()
        for key in ("k_psi_R", "k_E_psi_R"):
            gains[key] = _scaled(gains[key], self.epsilon, table_values)
        return gains


class PullGains(_PhaseGains):
    """Quadrotor position and attitude gains of the cable-pulling phase (Table 1)."""

    model_config = _CONFIG

    k_p: StrictFloat = _field(40.0, "1/s^2", "quadrotor position gain k_p^Q", gt=0.0)
    k_d: StrictFloat = _field(4.0, "1/s", "quadrotor velocity gain k_d^Q", gt=0.0)
    k_psi_R: StrictFloat = _field(
        1.7, "1/s", "attitude gain k_psi_R (or K_psi_R, see gains.table_values)", gt=0.0
    )
    k_E_psi_R: StrictFloat = _field(
        2.05, "1/s", "attitude gain k_E_psi_R (or K_E_psi_R, see gains.table_values)", gt=0.0
    )
    C_psi_R: StrictFloat = _field(2.6, "1/s^2", "attitude Lyapunov weight C_psi_R", gt=0.0)
    k_i: StrictFloat = _field(
        0.0,
        "1/s^3",
        "integral gain on the quadrotor position error (motor-aware controller only;"
        " not in the paper); 0 = off",
        ge=0.0,
    )
    integral_limit: StrictFloat = _field(
        0.5, "m s", "anti-windup: bound on each component of the error integral", gt=0.0
    )
    epsilon: StrictFloat = _field(
        0.5,
        "dimensionless",
        "time-scale separation parameter epsilon, 0 < epsilon <= 1",
        gt=0.0,
        le=1.0,
    )


class TransportGains(_PhaseGains):
    """Load position, cable direction and attitude gains of the transport phase (Table 2)."""

    model_config = _CONFIG

    k_p: StrictFloat = _field(10.0, "1/s^2", "load position gain k_p^r", gt=0.0)
    k_d: StrictFloat = _field(6.0, "1/s", "load velocity gain k_d^r", gt=0.0)
    k_psi_L: StrictFloat = _field(0.75, "1/s", "cable-direction gain k_psi_L", gt=0.0)
    k_E_psi_L: StrictFloat = _field(3.6, "1/s", "cable-direction gain k_E_psi_L", gt=0.0)
    C_psi_L: StrictFloat = _field(1.0, "1/s^2", "cable-direction Lyapunov weight C_psi_L", gt=0.0)
    k_psi_R: StrictFloat = _field(
        28.1, "1/s", "attitude gain k_psi_R (or K_psi_R, see gains.table_values)", gt=0.0
    )
    k_E_psi_R: StrictFloat = _field(
        48.1, "1/s", "attitude gain k_E_psi_R (or K_E_psi_R, see gains.table_values)", gt=0.0
    )
    C_psi_R: StrictFloat = _field(0.07, "1/s^2", "attitude Lyapunov weight C_psi_R", gt=0.0)
    k_i: StrictFloat = _field(
        0.0,
        "1/s^3",
        "integral gain on the load position error (not in the paper; its conclusion"
        " suggests it for the steady z error); 0 = off",
        ge=0.0,
    )
    integral_limit: StrictFloat = _field(
        0.5, "m s", "anti-windup: bound on each component of the error integral", gt=0.0
    )
    epsilon: StrictFloat = _field(
        0.1,
        "dimensionless",
        "time-scale separation parameter epsilon, 0 < epsilon <= 1",
        gt=0.0,
        le=1.0,
    )


class MotorGains(BaseModel):
    """The motor-aware controller's lead on the rotor commands (controllers/motor_aware.py,
    docs/motor-aware.md): ``c = ω̂ + K (ω_d - ω̂)``, ``τ dω̂/dt = c - ω̂``, i.e. the lead
    ``K (τ s + 1)/(τ s + K)`` that cancels a first-order motor of time constant ``τ``."""

    model_config = _CONFIG

    lead: StrictFloat = _field(
        1.0,
        "no unit",
        "lead factor K: the motors' assumed time constant is shortened K times"
        " (1 = no lead, the paper's controller)",
        ge=1.0,
        le=20.0,
    )
    lead_yaw: StrictFloat = _field(
        1.0,
        "no unit",
        "lead factor on the rotors' yaw mode (speeds of rotors 1, 3 against 2, 4), whose"
        " torque comes mostly from the rotors' spin-up reaction at high frequency"
        " (1 = no lead)",
        ge=1.0,
        le=20.0,
    )
    command_step: StrictFloat = _field(
        0.0,
        "rad/s",
        "resolution of the motor command the controller sends (OS4: [S1]'s byte, 2.7542"
        " rad/s): its model then integrates what the motors really get, so the lead"
        " shapes the rounding error away from the loop's frequencies; 0 = continuous",
        ge=0.0,
        le=100.0,
    )
    command_offset: StrictFloat = _field(
        0.0,
        "rad/s",
        "offset of that grid: commands are whole steps minus it (OS4: 3.627 rad/s, [S1])",
        ge=0.0,
        le=100.0,
    )
    time_constant: StrictFloat = _field(
        0.12,
        "s",
        "the motor time constant the controller assumes (OS4: 1/8.36 s, [S1]'s dominant pole)",
        gt=0.0,
        le=2.0,
    )
    lift_offset: StrictFloat = _field(
        0.0,
        "m",
        "the transport path starts this far above the resting load, so that the load law"
        " lifts it off at once and decisively (one lift-off, no train of hops); 0 = from"
        " the load, as eq. 16",
        ge=0.0,
        le=0.5,
    )
    lift_ramp: StrictFloat = _field(
        0.0,
        "s",
        "the transport's thrust is blended in from the quadrotor's own weight m_Q g over this"
        " time after the cable goes taut (a quintic smoothstep), so that the tension builds"
        " on the surface without a thrust step that the lead would drive into the rotor"
        " limit; 0 = the load law's thrust at once",
        ge=0.0,
        le=5.0,
    )
    torque_observer: StrictFloat = _field(
        0.0,
        "rad/s",
        "bandwidth of the observer of the torque disturbance (MA5, both phases): the"
        " torque the rigid body feels beyond what the rotors' modelled speeds give (eq. 1),"
        " subtracted from the attitude law's, so that a weak rotor or the rotors'"
        " aerodynamic moments leave no attitude error; 0 = off",
        ge=0.0,
        le=500.0,
    )
    torque_observer_limit: StrictFloat = _field(
        0.3,
        "N m",
        "bound on each body-axis component of the torque it subtracts",
        gt=0.0,
        le=100.0,
    )
    force_observer: StrictFloat = _field(
        0.0,
        "rad/s",
        "bandwidth of the observer of the vertical force on quadrotor and load together"
        " (MA6, while the load hangs): what the thrust of the modelled rotor speeds and"
        " gravity leave out of the two bodies' vertical momentum (the rotors' loss in a"
        " climb or a vertical gust, a load heavier than the model), added to the thrust;"
        " 0 = off",
        ge=0.0,
        le=100.0,
    )
    force_observer_limit: StrictFloat = _field(
        2.0,
        "N",
        "bound on the vertical force the observer adds to the thrust",
        gt=0.0,
        le=1000.0,
    )
    force_observer_pull: StrictFloat = _field(
        0.0,
        "rad/s",
        "bandwidth of the same observer in the pull (MA6 in the pull), on the quadrotor's"
        " vertical momentum while it flies with the cable slack, from 1 s into the pull (the"
        " rotors' climb loss beyond the feedforward's, a vertical gust); its estimate at the"
        " switch is carried into the transport's vertical integral; 0 = off",
        ge=0.0,
        le=100.0,
    )
    state_feedback: tuple[tuple[StrictFloat, ...], ...] | None = _field(
        None,
        "N or N m per unit of each coordinate",
        "MA7: with the cable taut in the transport, fly the wrench v_ref - K e (thrust and"
        " torques) instead of eqs. 17-42; K as 4 rows (U, tau_x, tau_y, tau_z) of 23 gains"
        " on the coordinates of controllers.state_feedback.COORDS (docs/state-feedback.md;"
        " studies/taut_lqr.py designs it); unset = off (the cascade)",
    )
    take_up_gap: StrictFloat = _field(
        0.0,
        "m",
        "the pull path ends this far short of the cable's length above the load; from there"
        " its end climbs at take_up_speed until the cable is taut, for at most twice the"
        " gap (docs/motor-aware.md, the pick-up); 0 = the paper's path to L above the load",
        ge=0.0,
        le=0.1,
    )
    take_up_speed: StrictFloat = _field(
        0.0,
        "m/s",
        "speed of that climb: below integration.resting_speed (scaled by (m_Q+m_L)/m_Q) the"
        " jerk leaves the load resting and the tension builds up on the surface; 0 = no"
        " climb (with take_up_gap 0)",
        ge=0.0,
        le=0.1,
    )
    command_filter_frequency: StrictFloat = _field(
        0.0,
        "rad/s",
        "transport: natural frequency of the filter whose output is the attitude command,"
        " with its exact rates as feedforward (command-filtered backstepping); 0 = off (the"
        " flat reference's feedforward, as the paper)",
        ge=0.0,
        le=1000.0,
    )
    command_filter_damping: StrictFloat = _field(
        0.7071, "no unit", "damping ratio of that filter", gt=0.0, le=5.0
    )
    climb_thrust_loss: StrictFloat = _field(
        0.0,
        "N s/m",
        "thrust the rotors lose per m/s of climb along the body axis, fed forward (OS4 with"
        " the momentum inflow: 0.89 at hover, docs/rotor-inflow.md); 0 = none",
        ge=0.0,
        le=100.0,
    )

    @field_validator("state_feedback")
    @classmethod
    def _check_state_feedback(
        cls, K: tuple[tuple[float, ...], ...] | None
    ) -> tuple[tuple[float, ...], ...] | None:
        if K is None:
            return K
        if len(K) != 4 or any(len(row) != STATE_FEEDBACK_COORDS for row in K):
            shape = f"{len(K)} rows of {sorted({len(r) for r in K})} numbers"
            raise ValueError(
                f"must be 4 rows (U, tau_x, tau_y, tau_z) of {STATE_FEEDBACK_COORDS} numbers"
                f" (got {shape})"
            )
        for i, row in enumerate(K):
            for j, k in enumerate(row):
                if not (math.isfinite(k) and abs(k) <= 1e6):
                    raise ValueError(f"row {i}, column {j}: must be finite, |K| <= 1e6 (got {k})")
        return K

    @model_validator(mode="after")
    def _check(self) -> MotorGains:
        if (self.take_up_gap > 0.0) != (self.take_up_speed > 0.0):
            raise _cross_error(
                "take_up_speed",
                "must be > 0 when take_up_gap > 0 and 0 when it is 0 (got take_up_gap ="
                f" {fmt_num(self.take_up_gap)} m, take_up_speed ="
                f" {fmt_num(self.take_up_speed)} m/s)",
            )
        return self


def motor_aware_settings(g: Gains) -> list[tuple[str, float, float]]:
    """The motor-aware controller's own settings of ``g`` that differ from their defaults.

    These are the settings of ``g`` that only the motor-aware controller uses and that
    differ from their defaults (off).

    Parameters
    ----------
    g : Gains
        The gain set.

    Returns
    -------
    list of tuple of (str, float, float)
        ``(field, value, default)`` for each such setting, ``field`` its dotted path (units
        those of the field).
    """
    out = []
    if g.pull.k_i != 0.0:
        out.append(("gains.pull.k_i", g.pull.k_i, 0.0))
    off = MotorGains()
    for key in type(off).model_fields:
        if getattr(g.motor, key) != getattr(off, key):
            out.append((f"gains.motor.{key}", getattr(g.motor, key), getattr(off, key)))
    return out


class Gains(BaseModel):
    """Controller gains of both phases and how to read the tables."""

    model_config = _CONFIG

    table_values: _TableValues = _field(
        "K",
        "no unit",
        'how to read the tables\' k_psi_R, k_E_psi_R: "K" = they are K, the controller uses '
        'K/epsilon (text after eq. 42); "k" = used as they are',
    )
    pull: PullGains = Field(
        default_factory=PullGains, description="gains of the cable-pulling phase (Table 1)"
    )
    transport: TransportGains = Field(
        default_factory=TransportGains, description="gains of the transport phase (Table 2)"
    )
    motor: MotorGains = Field(
        default_factory=MotorGains,
        description="the motor-aware controller's lead on the rotor commands",
    )

    def pull_effective(self) -> dict[str, float]:
        """Pull-phase gains the controller uses, under ``table_values``."""
        return self.pull.effective(self.table_values)

    def transport_effective(self) -> dict[str, float]:
        """Transport-phase gains the controller uses, under ``table_values``."""
        return self.transport.effective(self.table_values)


class Integration(BaseModel):
    """Numerical integration and hybrid-event settings."""

    model_config = _CONFIG

    control_period: StrictFloat = _field(
        0.001,
        "s",
        "controller sample period; the controller output is held over each period",
        gt=0.0,
        le=0.1,
    )
    substeps: StrictInt = _field(1, "count", "RK4 steps per control period", ge=1, le=10_000)
    event_time_tolerance: StrictFloat = _field(
        1e-9, "s", "time tolerance of the slack/taut event location", gt=0.0, le=1e-3
    )
    chatter_max_events: StrictInt = _field(
        50,
        "count",
        "most slack/taut switches allowed within chatter_window before the run is stopped",
        ge=2,
    )
    chatter_window: StrictFloat = _field(
        0.1, "s", "time window over which chatter_max_events is counted", gt=0.0
    )
    project_constraint: StrictBool = _field(
        True, "bool", "project the taut state back onto |r_Q - r_L| = L after each step"
    )
    divergence_limit: StrictFloat = _field(
        1000.0, "m", "stop the run when any position leaves this distance from the origin", gt=0.0
    )
    continuous_control: StrictBool = _field(
        False,
        "bool",
        "evaluate the controller at every RK stage instead of holding it (for identity tests)",
    )
    taut_tolerance: StrictFloat = _field(
        1e-3,
        "m",
        "at the end of the pull path a cable this close to its length is declared taut"
        " (the deterministic switch, docs/derivations.md)",
        ge=0.0,
        le=0.1,
    )
    crash_speed: StrictFloat = _field(
        1.0,
        "m/s",
        "the quadrotor touching down on the surface faster than this ends the run as"
        " crashed; slower, it rests on its landing gear and takes off again when the"
        " thrust lifts it",
        gt=0.0,
        le=100.0,
    )
    crash_depth: StrictFloat | None = Field(
        None,
        exclude=True,
        description="no longer used (the quadrotor once had no contact with the"
        " surface and this depth under it was a crash): accepted so that older mission"
        " files still load, with a warning; see crash_speed [m]",
        json_schema_extra={"unit": "m"},
    )
    stop_time: StrictFloat = _field(
        0.0,
        "s",
        "stop the run at this time, a rollout horizon for batches and learning (0: fly"
        " the whole mission)",
        ge=0.0,
    )
    resting_speed: StrictFloat = _field(
        1e-3,
        "m/s",
        "a cable jerk that would throw the load off the surface slower than this leaves it"
        " resting; it then lifts off when the normal force reaches zero",
        ge=0.0,
        le=1.0,
    )
    memory_budget: StrictFloat = _field(
        4096.0,
        "MB",
        "the most memory a flight may need (its log, held whole, the time series made of"
        " it and the gust series; Mission.memory_estimate_mb): a longer flight is refused"
        " before it starts; raise it for long holds on a large machine",
        gt=0.0,
        le=1e7,
    )


class Sensors(BaseModel):
    """What the controller measures: the true state, delayed and with white noise."""

    model_config = _CONFIG

    delay: StrictFloat = _field(
        0.0,
        "s",
        "sensor delay, rounded to the nearest whole control period, a half to the even one"
        " ([S1]: 4.5-8 ms)",
        ge=0.0,
        le=0.2,
    )
    noise_position: StrictFloat = _field(
        0.0, "m", "standard deviation of the position noise (quadrotor and load)", ge=0.0
    )
    noise_velocity: StrictFloat = _field(
        0.0, "m/s", "standard deviation of the velocity noise (quadrotor and load)", ge=0.0
    )
    noise_attitude: StrictFloat = _field(
        0.0, "rad", "standard deviation of the attitude noise (small rotation)", ge=0.0
    )
    noise_rate: StrictFloat = _field(
        0.0, "rad/s", "standard deviation of the body-rate noise ([S1]: 1e-2)", ge=0.0
    )
    seed: StrictInt = _field(
        0, "no unit", "seed of the sensor noise (numba keeps 32 bits of it)", ge=0, lt=2**32
    )


class Environment(BaseModel):
    """The environment."""

    model_config = _CONFIG

    gravity: StrictFloat = _field(9.81, "m/s^2", "gravitational acceleration g", gt=0.0)
    air_density: StrictFloat = _field(
        1.293, "kg/m^3", "air density rho (drag, rotor aerodynamics, buoyancy)", gt=0.0, le=2.0
    )


class Wind(BaseModel):
    """Wind acting on quadrotor and load: steady plus Dryden gusts (disturbances.wind)."""

    model_config = _CONFIG

    steady: Vec3 = _field((0.0, 0.0, 0.0), "m/s", "steady wind velocity, world frame, z up")
    gust_wind_speed: StrictFloat = _field(
        0.0,
        "m/s",
        "Dryden turbulence: mean wind W20 at 6 m setting the gust intensity"
        " sigma_w = 0.1 W20 (MIL-F-8785C low altitude); 0: no gusts",
        ge=0.0,
        le=30.0,
    )
    altitude: StrictFloat = _field(
        3.0,
        "m",
        "altitude setting the Dryden length scales (clamped to 3 .. 304.8 m)",
        gt=0.0,
        le=304.8,
    )
    advection_speed: StrictFloat = _field(
        0.0,
        "m/s",
        "speed that turns the gust length scales into time constants (Taylor's frozen"
        " turbulence); 0: the steady wind's speed, at least 1 m/s",
        ge=0.0,
        le=50.0,
    )
    sample_period: StrictFloat = _field(
        0.01, "s", "sample period of the gust series (linear in between)", gt=0.0, le=1.0
    )
    seed: StrictInt = _field(0, "no unit", "seed of the gust series", ge=0, le=MAX_SEED)


class FlightRecord(BaseModel):
    """How the mission was or is to be flown: the plant model when the command line names
    none, and, for the record, where its gains came from and the version that flew it
    (``slungload run`` writes all three into the run's ``mission.toml``, so that
    ``run --mission DIR/mission.toml`` flies it again as it flew)."""

    model_config = _CONFIG

    model: str = _field(
        "",
        "no unit",
        'plant model when --model is not given: "os4", "design", "slow" or another'
        ' registered plant (models.plant.PLANTS); "" = the command\'s default (os4)',
    )
    gain_set: str = _field(
        "", "no unit", "where [gains] came from (a built-in set's name or a file), a record only"
    )
    slungload_version: str = _field("", "no unit", "the version that flew it, a record only")

    @field_validator("model")
    @classmethod
    def _known_model(cls, v: str) -> str:
        from slungload.models.plant import MODEL_IDS

        if v and v not in MODEL_IDS:
            names = ", ".join(f'"{k}"' for k in MODEL_IDS)
            raise ValueError(f'must be "" or one of {names} (got {v!r})')
        return v


class MotorFault(BaseModel):
    """A degraded rotor: from ``time`` on, it loses a fraction of its thrust."""

    model_config = _CONFIG

    rotor: StrictInt = _field(
        0, "no unit", "rotor that degrades, 1..4 in the order of eq. 1 (0: none)", ge=0, le=4
    )
    thrust_loss: StrictFloat = _field(
        0.0,
        "no unit",
        "fraction of the rotor's thrust (and of its drag torque) lost, 0..1",
        ge=0.0,
        le=1.0,
    )
    time: StrictFloat = _field(0.0, "s", "time the fault occurs", ge=0.0)


class OS4(BaseModel):
    """The OS4 evaluation model: parameter set and the uncertain values (docs/model-choices.md)."""

    model_config = _CONFIG

    parameter_set: Literal["papers", "simulator-v1.1"] = _field(
        "papers",
        "no unit",
        'mass, arm, inertia and rotor inertia: "papers" = Bouabdallah\'s papers [S3],'
        ' "simulator-v1.1" = the EPFL OS4 simulator V1.1 constants [S1]',
    )
    inflow: Literal["momentum", "s1"] = _field(
        "momentum",
        "no unit",
        'rotor inflow: "momentum" = blade element + momentum theory at each rotor\'s own'
        ' speed and air velocity (physical), "s1" = [S1]\'s formulas (induced velocity'
        " from the hover weight, its rolling-moment sign and disc drag; reproduces the"
        " paper's evaluation model), docs/model-choices.md",
    )
    rotor_plane_height: StrictFloat = _field(
        0.058,
        "m",
        "height h of the rotor plane above the centre of mass ([S1]; 0 also used)",
        ge=0.0,
        le=0.5,
    )
    motor: Literal["transfer-function", "first-order", "ideal"] = _field(
        "transfer-function",
        "no unit",
        "motor dynamics: [S1]'s identified transfer function, a first-order lag, or none",
    )
    motor_dc_gain: Literal["unity", "identified"] = _field(
        "unity",
        "no unit",
        'steady gain of the transfer-function motor: "unity" = the commanded speed is'
        ' reached ("achieved with a delay", paper Sec. 5), "identified" = [S1]\'s 0.937',
    )
    motor_time_constant: StrictFloat = _field(
        0.12,
        "s",
        "time constant of the first-order motor (the TF's dominant pole, 1/8.36)",
        gt=0.0,
        le=2.0,
    )
    quantise: StrictBool = _field(
        True, "bool", "quantise motor commands to the motor module's byte ([S1])"
    )
    motor_time_scale: StrictFloat = _field(
        1.0,
        "no unit",
        "factor on the motor's time constants (both motor types): > 1 slower motors,"
        " < 1 faster; the DC gain is kept",
        ge=0.1,
        le=10.0,
    )
    rotor_speed_max: StrictFloat = _field(
        340.6,
        "rad/s",
        "highest rotor speed: byte 125 of [S1] (its readme quotes 260)",
        gt=50.0,
        le=1000.0,
    )


#: the controllers the compiled kernel flies ([controller] name; their registry is
#: controllers.compiled); any other flies through the Python interface
#: (controllers.interface)
COMPILED_CONTROLLERS = COMPILED_NAMES


class PlantSettings(BaseModel):
    """Settings of plants that take their own (models.plant.PLANTS, ``Plant.settings``),
    one table per plant name: ``[plant.settings.first-order-motors]``."""

    model_config = _CONFIG

    settings: dict[str, dict[str, Any]] = _field(
        {}, "as the setting", "each plant's own settings, by plant name (its docs give units)"
    )

    @model_validator(mode="after")
    def _check(self) -> PlantSettings:
        from slungload.models.plant import MODEL_IDS, PLANTS

        for name, table in self.settings.items():
            if name not in MODEL_IDS:
                names = ", ".join(MODEL_IDS)
                raise _cross_error(
                    f"settings.{name}", f"is not a registered plant (one of {names})"
                )
            spec = PLANTS[MODEL_IDS[name]]
            if spec.settings is None:
                raise _cross_error(f"settings.{name}", f"the {name} plant takes no settings")
            try:
                spec.settings.model_validate(dict(table))
            except ValidationError as exc:
                e = exc.errors()[0]
                where = ".".join(str(p) for p in e["loc"])
                raise _cross_error(f"settings.{name}.{where}", e["msg"]) from None
        return self


class ControllerChoice(BaseModel):
    """Which controller flies the mission: the paper's (compiled), the Sreenath-Lee-Kumar
    baseline, or your own (``package.module:Class``, see controllers.interface)."""

    model_config = _CONFIG

    name: str = _field(
        "paper",
        "no unit",
        '"paper" (eqs. 17-42, compiled), "motor-aware" (the paper\'s laws with a lead on'
        " the motors and integral action, compiled; docs/motor-aware.md),"
        ' "sreenath-lee-kumar" (CDC 2013 baseline), a controller a package registers'
        ' (entry point "slungload.controllers") or "module:Class" (built with `options`;'
        " it runs code: only with --allow-code or SLUNGLOAD_ALLOW_CODE=1)",
        min_length=1,
        max_length=300,
    )
    options: dict[str, float] = _field(
        {},
        "as the option",
        "keyword arguments of the controller (e.g. the baseline's gains), or a compiled"
        " controller's own gains (hanging-load: load_share, k_i, integral_limit)",
    )

    @model_validator(mode="after")
    def _check(self) -> ControllerChoice:
        builtin = (*COMPILED_CONTROLLERS, "sreenath-lee-kumar")
        if self.name not in builtin and ":" not in self.name:
            from importlib.metadata import entry_points

            # a controller an installed package registers (nothing is imported here)
            registered = {ep.name for ep in entry_points(group=CONTROLLER_ENTRY_POINTS)}
            if self.name not in registered:
                names = ", ".join(f'"{n}"' for n in builtin)
                raise _cross_error(
                    "name",
                    f'must be {names}, a registered controller or "module:Class"'
                    f" (got {fmt_value(self.name)})",
                )
        for key, value in self.options.items():
            if not math.isfinite(value):
                raise _cross_error(f"options.{key}", f"must be finite (got {value})")
        if self.name in COMPILED_CONTROLLERS:
            # a compiled controller's own gains (controllers/spec.py OwnGain), or none
            if bad := controller_spec(self.name).options_error(self.options):
                key, msg = bad
                raise _cross_error(f"options.{key}" if key else "options", msg)
        return self


# ------------------------------------------------------------------- monte carlo


class Distribution(BaseModel):
    """One uncertain quantity of a Monte Carlo study: ``fixed`` (``value``), ``uniform``
    (``low`` .. ``high``), ``loguniform`` (``low`` .. ``high``, both > 0) or ``normal``
    (``mean``, ``std``)."""

    model_config = _CONFIG

    kind: Literal["fixed", "uniform", "loguniform", "normal"] = _field(
        "fixed", "no unit", "distribution: fixed, uniform, loguniform or normal"
    )
    value: StrictFloat = _field(0.0, "as the quantity", "the value of a fixed quantity")
    low: StrictFloat = _field(0.0, "as the quantity", "lower bound (uniform, loguniform)")
    high: StrictFloat = _field(0.0, "as the quantity", "upper bound (uniform, loguniform)")
    mean: StrictFloat = _field(0.0, "as the quantity", "mean (normal)")
    std: StrictFloat = _field(0.0, "as the quantity", "standard deviation (normal)", ge=0.0)

    @model_validator(mode="after")
    def _check(self) -> Distribution:
        if self.kind in ("uniform", "loguniform") and not self.low <= self.high:
            raise _cross_error(
                "high", f"must be >= low = {fmt_num(self.low)} (got {fmt_num(self.high)})"
            )
        if self.kind == "loguniform" and self.low <= 0.0:
            raise _cross_error(
                "low", f"must be > 0 for a loguniform distribution (got {fmt_num(self.low)})"
            )
        return self

    def sample(self, rng: Any) -> float:
        """One draw from ``rng`` (a ``numpy.random.Generator``); always one draw, even
        for a fixed value, so each quantity keeps its place in the random stream."""
        u = float(rng.random())
        if self.kind == "fixed":
            return self.value
        if self.kind == "uniform":
            return self.low + (self.high - self.low) * u
        if self.kind == "loguniform":
            return math.exp(math.log(self.low) + (math.log(self.high) - math.log(self.low)) * u)
        if self.std == 0.0:
            return self.mean
        from statistics import NormalDist

        return NormalDist(self.mean, self.std).inv_cdf(min(max(u, 1e-16), 1.0 - 1e-16))


def _dist(description: str, kind: str, **kw: float) -> Any:
    """A :class:`Distribution` field with its default and what it samples."""
    return Field(
        default_factory=lambda: Distribution(kind=kind, **kw),  # type: ignore[arg-type]
        description=description,
    )


class MonteCarlo(BaseModel):
    """Uncertainties of ``slungload montecarlo``: each a distribution, sampled per run.

    The controller keeps the nominal mission as its model; the plant takes the sampled
    values (factors multiply the nominal mission's value). A run succeeds when it ends
    ``ok``, arrives on time with the final load error below ``success_final_error``.
    """

    model_config = _CONFIG

    success_final_error: StrictFloat = _field(
        0.05, "m", "final load error below which a run counts as a success", gt=0.0
    )
    load_mass_factor: Distribution = _dist(
        "plant load mass / nominal [no unit]", "uniform", low=0.8, high=1.2
    )
    cable_length_factor: Distribution = _dist(
        "plant cable length / nominal [no unit]", "uniform", low=0.98, high=1.02
    )
    load_position_error: Distribution = _dist(
        "initial load position error, each horizontal axis [m]", "normal", mean=0.0, std=0.02
    )
    wind_speed: Distribution = _dist(
        "steady wind speed, direction uniform in the horizontal plane [m/s]",
        "uniform",
        low=0.0,
        high=2.0,
    )
    gust_wind_speed: Distribution = _dist(
        "Dryden gust setting W20 (wind.gust_wind_speed) [m/s]", "uniform", low=0.0, high=3.0
    )
    load_drag_area: Distribution = _dist("load drag area C_d A [m^2]", "fixed", value=0.005)
    airframe_drag_area: Distribution = _dist(
        "airframe drag area C_d A, design model [m^2]", "fixed", value=0.05
    )
    sensor_delay: Distribution = _dist(
        "sensor delay, rounded to control periods [s]", "uniform", low=0.0, high=0.002
    )
    noise_position: Distribution = _dist(
        "position noise standard deviation [m]", "fixed", value=0.001
    )
    noise_velocity: Distribution = _dist(
        "velocity noise standard deviation [m/s]", "fixed", value=0.005
    )
    noise_attitude: Distribution = _dist(
        "attitude noise standard deviation [rad]", "fixed", value=0.002
    )
    noise_rate: Distribution = _dist(
        "body-rate noise standard deviation [rad/s]", "fixed", value=0.005
    )
    motor_time_factor: Distribution = _dist(
        "plant motor time constants / nominal [no unit]", "loguniform", low=0.8, high=1.25
    )
    fault_probability: StrictFloat = _field(
        0.0, "no unit", "probability that a run has a degraded rotor", ge=0.0, le=1.0
    )
    fault_thrust_loss: Distribution = _dist(
        "thrust fraction a degraded rotor loses [no unit]", "uniform", low=0.1, high=0.3
    )
    fault_time: Distribution = _dist("time of the fault [s]", "uniform", low=10.0, high=25.0)
    inflow_s1_probability: StrictFloat = _field(
        0.0,
        "no unit",
        "probability that a run's OS4 rotors take [S1]'s inflow instead of the mission's"
        " os4.inflow (a model-form uncertainty)",
        ge=0.0,
        le=1.0,
    )
    vehicle_mass_factor: Distribution = _dist(
        "a team vehicle's plant mass / nominal, drawn for each vehicle on its own (design and"
        " slow models; OS4's airframe is os4.parameter_set's, not drawn); > 0 over its"
        " range [no unit]",
        "uniform",
        low=0.95,
        high=1.05,
    )
    vehicle_position_error: Distribution = _dist(
        "a team vehicle's initial position error, each horizontal axis, each vehicle on its"
        " own [m]",
        "normal",
        mean=0.0,
        std=0.02,
    )

    @model_validator(mode="after")
    def _check(self) -> MonteCarlo:
        d = self.vehicle_mass_factor
        lowest = {"fixed": d.value, "normal": d.mean}.get(d.kind, d.low)
        if lowest <= 0.0:
            where = {"fixed": "value", "normal": "mean"}.get(d.kind, "low")
            raise _cross_error(
                f"vehicle_mass_factor.{where}",
                f"a mass factor must be > 0 over its range (got {fmt_num(lowest)})",
            )
        return self


# ------------------------------------------------------------------------- mission


class TeamVehicle(BaseModel):
    """One vehicle of a team (``[[quadrotors]]``, issue 20, docs/team.md): where it starts
    and its cable; its other parameters are ``[quadrotor]``'s."""

    model_config = _CONFIG

    position: Vec3 = _field((0.5, 0.0, 0.6), "m", "the vehicle's initial position r_Q(0), at rest")
    cable_length: StrictFloat = _field(1.0, "m", "its cable's length L_i", gt=0.0, le=100.0)
    mass: StrictFloat | None = Field(
        None, gt=0.0, description="its mass m_Qi; unset: [quadrotor] mass [kg]"
    )


class TeamSection(BaseModel):
    """The team's formation and its controller (Lee, Sreenath and Kumar, CDC 2013;
    ``controllers.team.CooperativeController``, docs/team.md). Read only when
    ``[[quadrotors]]`` lists the vehicles."""

    model_config = _CONFIG

    formation_angle: StrictFloat = _field(
        0.5, "rad", "cables' angle from the vertical in the formation, spread evenly",
        ge=0.0, lt=1.4,
    )  # fmt: skip
    pull_gap: StrictFloat = _field(
        0.002, "m", "the pull paths end this far short of each cable's length", ge=0.0, le=1.0
    )
    take_up_speed: StrictFloat = _field(
        0.0005, "m/s", "then the vehicles climb along their cables at this speed; under"
        " integration.resting_speed x cos(formation_angle) the jerks leave the load"
        " resting", gt=0.0, le=1.0,
    )  # fmt: skip
    taut_tolerance: StrictFloat = _field(
        1e-6, "m", "only for a controller flown without load cells: a cable this close to"
        " the length it believes counts as taut, and with all taut the raise begins (a team"
        " mission's flight finds each cable taut by its load cell, docs/team.md)", gt=0.0,
        le=0.1,
    )  # fmt: skip
    lift_ramp: StrictFloat = _field(
        1.0, "s", "the raise: each vehicle's pull along its cable rises to its share of the"
        " load's weight over this time", gt=0.0, le=60.0,
    )  # fmt: skip
    lift_margin: StrictFloat = _field(
        0.05, "no unit", "... to (1 + lift_margin) times that share", ge=0.0, le=1.0
    )
    take_up_limit: StrictFloat = _field(
        20.0, "s", "the longest take-up: a load not lifted by then ends the flight", gt=0.0,
        le=600.0,
    )  # fmt: skip
    lift_height: StrictFloat = _field(
        1e-3, "m", "the transport begins once the raise has the load this far above its start",
        gt=0.0, le=0.5,
    )  # fmt: skip
    fault_vehicle: StrictInt = _field(
        0, "no unit", "the vehicle (0-based) whose rotor [motor_fault] degrades", ge=0, le=5
    )
    switch_blend: StrictFloat = _field(
        0.5, "s", "the raise's forces hand over to the transport law's over this time",
        ge=0.0, le=10.0,
    )  # fmt: skip
    vehicle_frequency: StrictFloat = _field(
        6.0, "rad/s", "each vehicle's position loop in the pull (damping 1)", gt=0.0, le=100.0
    )
    load_frequency: StrictFloat = _field(
        1.5, "rad/s", "the load's position loop in the transport", gt=0.0, le=100.0
    )
    load_damping: StrictFloat = _field(0.9, "no unit", "its damping ratio", gt=0.0, le=10.0)
    cable_frequency: StrictFloat = _field(
        6.0, "rad/s", "each cable direction's loop on S2", gt=0.0, le=100.0
    )
    cable_damping: StrictFloat = _field(1.0, "no unit", "its damping ratio", gt=0.0, le=10.0)
    integral_gain: StrictFloat = _field(
        1.0, "1/s^3", "integral action on the load's error, k_i / m_L (0: LSK's law alone)",
        ge=0.0, le=1000.0,
    )  # fmt: skip
    integral_limit: StrictFloat = _field(
        1.0, "m s", "each component of the load's (and each vehicle's) error integral stops"
        " here", gt=0.0,
    )  # fmt: skip
    weigh_load: StrictBool = _field(
        False, "no unit", "the raise weighs the load: the transport flies the mass the vehicles"
        " pulled when it left the surface (false: [load] mass, LSK's law)",
    )  # fmt: skip
    vehicle_integral_gain: StrictFloat = _field(
        0.0, "1/s^3", "integral action on each vehicle's error before the transport (0: none;"
        " OS4 needs it for its thrust the controller's model misjudges)", ge=0.0, le=1000.0,
    )  # fmt: skip
    vehicle_trim: StrictBool = _field(
        False, "no unit", "the transport keeps each vehicle's integral force as it was at the"
        " switch (its weight error learned before it; false: it fades out with the pull law)",
    )  # fmt: skip

    @model_validator(mode="after")
    def _check(self) -> TeamSection:
        wq = self.vehicle_frequency
        if self.vehicle_integral_gain >= 2.0 * wq**3:
            raise _cross_error(
                "team.vehicle_integral_gain",
                f"must be < 2 vehicle_frequency^3 = {fmt_num(2.0 * wq**3)} 1/s^3, else each"
                f" vehicle's error loop is unstable (got {fmt_num(self.vehicle_integral_gain)})",
            )
        w, z = self.load_frequency, self.load_damping
        if self.integral_gain >= 2.0 * z * w**3:
            raise _cross_error(
                "team.integral_gain",
                f"must be < 2 load_damping load_frequency^3 = {fmt_num(2.0 * z * w**3)} 1/s^3, "
                f"else the load's error loop is unstable (got {fmt_num(self.integral_gain)})",
            )
        return self


#: the most vehicles a team may have
MAX_TEAM = 6


class Mission(BaseModel):
    """The whole mission; each section is a TOML table."""

    model_config = _CONFIG

    quadrotor: Quadrotor = Field(
        default_factory=Quadrotor, description="quadrotor design-model parameters"
    )
    load: Load = Field(default_factory=Load, description="the point-mass load")
    cable: Cable = Field(default_factory=Cable, description="the cable")
    surface: Surface = Field(default_factory=Surface, description="the surface under the load")
    pull: PullSection = Field(default_factory=PullSection, description="cable-pulling phase")
    transport: TransportSection = Field(
        default_factory=TransportSection, description="transport phase"
    )
    gains: Gains = Field(default_factory=Gains, description="controller gains")
    integration: Integration = Field(
        default_factory=Integration, description="numerical integration settings"
    )
    environment: Environment = Field(default_factory=Environment, description="environment")
    os4: OS4 = Field(default_factory=OS4, description="the OS4 evaluation model")
    sensors: Sensors = Field(default_factory=Sensors, description="sensor delay and noise")
    wind: Wind = Field(default_factory=Wind, description="wind on quadrotor and load")
    motor_fault: MotorFault = Field(default_factory=MotorFault, description="a degraded rotor")
    flight: FlightRecord = Field(
        default_factory=FlightRecord, description="the model it is flown on, and its record"
    )
    montecarlo: MonteCarlo = Field(
        default_factory=MonteCarlo, description="uncertainties of a Monte Carlo study"
    )
    controller: ControllerChoice = Field(
        default_factory=ControllerChoice, description="the controller that flies"
    )
    plant: PlantSettings = Field(
        default_factory=PlantSettings, description="settings of plants that take their own"
    )
    quadrotors: tuple[TeamVehicle, ...] = Field(
        (),
        description="a team's vehicles, 1 to 6; none: the single vehicle [[[quadrotors]] tables]",
    )
    team: TeamSection = Field(
        default_factory=TeamSection, description="a team's formation and controller"
    )

    @model_validator(mode="after")
    def _check(self) -> Mission:
        h = self.surface.height
        for name, z in (
            ("load.position", self.load.position[2]),
            ("transport.target", self.transport.target[2]),
            ("quadrotor.position", self.quadrotor.position[2]),
        ):
            if z < h:
                raise _cross_error(
                    name,
                    f"must not be under the surface (z >= {fmt_num(h)} m), got z = {fmt_num(z)}",
                )
        dist = math.dist(self.quadrotor.position, self.load.position)
        if dist >= self.cable.length:
            raise _cross_error(
                "quadrotor.position",
                f"the cable must start slack: distance to load.position must be < cable.length "
                f"= {fmt_num(self.cable.length)} m (got {dist:.6g} m)",
            )
        if len(self.quadrotors) > MAX_TEAM:
            raise _cross_error(
                "quadrotors", f"a team has 1 to {MAX_TEAM} vehicles (got {len(self.quadrotors)})"
            )
        for i, v in enumerate(self.quadrotors):
            if v.position[2] < h:
                raise _cross_error(
                    f"quadrotors[{i}].position",
                    f"must not be under the surface (z >= {fmt_num(h)} m), got z = "
                    f"{fmt_num(v.position[2])}",
                )
            d = math.dist(v.position, self.load.position)
            if d >= v.cable_length:
                raise _cross_error(
                    f"quadrotors[{i}].position",
                    "the cable must start slack: distance to load.position must be < "
                    f"cable_length = {fmt_num(v.cable_length)} m (got {d:.6g} m)",
                )
            for j in range(i):
                if math.dist(v.position, self.quadrotors[j].position) < 0.1:
                    raise _cross_error(
                        f"quadrotors[{i}].position",
                        f"must be at least 0.1 m from quadrotors[{j}].position",
                    )
        top = self.integration.resting_speed * math.cos(self.team.formation_angle)
        if self.quadrotors and self.team.take_up_speed >= top:
            # the jerk then throws the resting load up at about take_up_speed / cos(angle),
            # above the resting speed: a train of hops the flight stops as chattering
            raise _cross_error(
                "team.take_up_speed",
                f"must be < integration.resting_speed x cos(team.formation_angle) ="
                f" {fmt_num(top)} m/s, else the jerks throw the resting load up (got"
                f" {fmt_num(self.team.take_up_speed)})",
            )
        if self.quadrotors and self.team.fault_vehicle >= len(self.quadrotors):
            raise _cross_error(
                "team.fault_vehicle",
                f"must name one of the {len(self.quadrotors)} vehicles, 0 to"
                f" {len(self.quadrotors) - 1} (got {self.team.fault_vehicle})",
            )
        lim = self.integration.divergence_limit
        for name, point, margin in (
            ("quadrotor.position", self.quadrotor.position, 0.0),
            ("load.position", self.load.position, 0.0),
            # the quadrotor flies cable.length above the load's target
            ("transport.target", self.transport.target, self.cable.length),
        ):
            far = max(abs(c) for c in point) + margin
            if not far < lim:
                raise _cross_error(
                    name,
                    f"must lie inside integration.divergence_limit = {fmt_num(lim)} m on every "
                    f"axis, where the run would be stopped as diverged (got {fmt_num(far)} m"
                    + (", cable.length above it included)" if margin else ")"),
                )
        flown = self.longest_flight_s
        periods = flown / self.integration.control_period
        if periods > MAX_CONTROL_PERIODS:
            raise _cross_error(
                "pull.duration",
                "the flight (pull.duration, the take-up, transport.duration and transport.hold)"
                f" must have "
                f"at most {MAX_CONTROL_PERIODS:,} control periods, whose log rows are held in "
                f"memory (got {periods:,.0f}: {fmt_num(flown)} s at "
                f"{fmt_num(self.integration.control_period)} s)",
            )
        steps = periods * self.integration.substeps
        if steps > MAX_RK4_STEPS:
            raise _cross_error(
                "integration.substeps",
                f"the flight may take at most {MAX_RK4_STEPS:,} RK4 steps, about half an hour"
                f" of one core (got {steps:,.0f}: {periods:,.0f} control periods x"
                f" {self.integration.substeps} substeps)",
            )
        if self.wind.gust_wind_speed > 0.0:
            samples = (flown + 1.0) / self.wind.sample_period
            if samples > MAX_GUST_SAMPLES:
                raise _cross_error(
                    "wind.sample_period",
                    f"the gust series may have at most {MAX_GUST_SAMPLES:,} samples, held in"
                    f" memory (got {samples:,.0f}: {fmt_num(flown)} s at"
                    f" {fmt_num(self.wind.sample_period)} s)",
                )
        need = self.memory_estimate_mb
        if need > self.integration.memory_budget:
            raise _cross_error(
                "integration.memory_budget",
                f"the flight needs about {need:,.0f} MB of memory ({periods:,.0f} control"
                f" periods of log, {8 * LOG_FLOATS_PER_PERIOD + EXTRA_BYTES_PER_PERIOD} bytes"
                f" each, and the gust series, held in memory), over the budget of"
                f" {self.integration.memory_budget:g} MB: shorten the flight or raise"
                " integration.memory_budget",
            )
        if self.controller.name != "motor-aware" and (used := motor_aware_settings(self.gains)):
            name, value, off = used[0]
            raise _cross_error(
                name,
                f"only the motor-aware controller uses it: must be {fmt_num(off)} with"
                f' [controller] name = "{self.controller.name}" (got {fmt_num(value)});'
                ' set name = "motor-aware"',
            )
        t_min = 10.0 * self.integration.control_period
        for name, duration in (
            ("pull.duration", self.pull.duration),
            ("transport.duration", self.transport.duration),
        ):
            if duration < t_min:
                raise _cross_error(
                    name,
                    f"must be at least 10 control periods (>= {fmt_num(t_min)} s) "
                    f"(got {fmt_num(duration)})",
                )
        return self

    @property
    def longest_flight_s(self) -> float:
        """The longest a flight of this mission lasts (s): pull, take-up
        (:attr:`take_up_s`), transport and hold, or ``integration.stop_time`` if that comes
        first."""
        total = self.pull.duration + self.take_up_s + self.transport.duration
        total += self.transport.hold
        if self.integration.stop_time > 0.0:
            total = min(total, self.integration.stop_time)
        return total

    @property
    def memory_estimate_mb(self) -> float:
        """The memory a flight of this mission needs (MB): its log (one row of
        :data:`LOG_FLOATS_PER_PERIOD` floats per control period, held whole), the time
        series and metrics made of it, the gust series (3 floats a sample) and the
        process itself; checked against ``integration.memory_budget`` before flying."""
        periods = self.longest_flight_s / self.integration.control_period
        log = periods * (8 * LOG_FLOATS_PER_PERIOD + EXTRA_BYTES_PER_PERIOD)
        gusts = 0.0
        if self.wind.gust_wind_speed > 0.0:
            gusts = 24.0 * (self.longest_flight_s + 1.0) / self.wind.sample_period
        return BASE_MEMORY_MB + (log + gusts) / 1e6

    @property
    def take_up_s(self) -> float:
        """The longest the motor-aware controller's take-up climb lasts after the pull path
        (s): until the path's end has climbed twice ``gains.motor.take_up_gap``; 0 without
        it."""
        mg = self.gains.motor
        if self.controller.name != "motor-aware" or mg.take_up_speed <= 0.0:
            return 0.0
        return 2.0 * mg.take_up_gap / mg.take_up_speed

    def with_updates(self, dotted: Mapping[str, object]) -> Mission:
        """A copy with the given dotted-path values replaced, validated again.

        Example: ``m.with_updates({"load.mass": 0.2, "gains.pull.k_p": 30.0})``. A
        section given as a mapping updates only the keys it names, at any depth:
        ``{"load": {"mass": 0.2}}`` keeps the load's other values (a free table such as
        ``controller.options`` is replaced whole). Raises :class:`MissionError` for an
        unknown path or an invalid value.
        """
        data = self.model_dump(mode="python")
        for path, value in dotted.items():
            parts = path.split(".")
            node: Any = data
            cls: Any = Mission
            for i, part in enumerate(parts[:-1]):
                child = node.get(part) if isinstance(node, dict) else None
                if not isinstance(child, dict):
                    raise MissionError(f"update: {'.'.join(parts[: i + 1])}: unknown section")
                node, cls = child, _section_class(cls, part)
            key = parts[-1]
            if key not in node:
                raise MissionError(f"update: {path}: unknown key")
            section = _section_class(cls, key)
            if section is not None and not isinstance(value, Mapping):
                raise MissionError(f"update: {path}: is a section; name a key inside it")
            node[key] = _merged(node[key], _plain(value), section)
        return mission_from_dict(data, source="update")


#: how far a start may be from the constraints it claims (m; for R^T R - I no unit):
#: rounding of a state built by hand, not a different state (a load on the surface here,
#: the initial states of :func:`slungload.simulation.mission.set_initial_state`)
STATE_TOLERANCE = 1e-9


def load_start_error(m: Mission) -> str | None:
    """Why the mission's own start cannot be flown, else None.

    The mission picks the load up, so it starts resting on the surface (a load above it
    fell and crashed without a word). Not a check of the mission itself: a flight from
    ``fly(..., initial_state=...)`` does not use this start.

    Parameters
    ----------
    m : Mission
        The mission: its load position and surface height (m).

    Returns
    -------
    str or None
        The one-line reason, or None if the load starts on the surface (within
        :data:`STATE_TOLERANCE`, m).
    """
    h, z = m.surface.height, m.load.position[2]
    if abs(z - h) <= STATE_TOLERANCE:
        return None
    return (
        f"load.position: the load starts resting on the surface: z must be surface.height = "
        f"{fmt_num(h)} m (got z = {fmt_num(z)}; any other start: fly(..., initial_state=...))"
    )


def _section_class(cls: Any, key: str) -> Any:
    """The model class of section ``key`` of model ``cls``, or None for a plain value
    (or inside a free table, ``cls`` None)."""
    if cls is None:
        return None
    field = cls.model_fields.get(key)
    ann = getattr(field, "annotation", None)
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as the Python numbers and lists a mission file gives
    (``np.int64(2)`` for an integer field, an array for a position), at any depth."""
    if hasattr(value, "dtype") and hasattr(value, "tolist"):  # numpy, without importing it
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _merged(current: Any, value: Any, section: Any) -> Any:
    """``value`` laid over ``current``: key by key for a section (model class
    ``section``), whole for anything else. Unknown keys are kept for validation to name."""
    if section is None or not isinstance(value, Mapping) or not isinstance(current, dict):
        return value
    out = dict(current)
    for k, v in value.items():
        out[k] = _merged(out[k], v, _section_class(section, k)) if k in out else v
    return out


def plausibility_warnings(m: Mission) -> list[str]:
    """Inputs that validate but that a quadrotor of this size can hardly carry or fly.

    Each is a line naming the field (warnings, not errors: a study may want them).

    Parameters
    ----------
    m : Mission
        The mission.

    Returns
    -------
    list of str
        The warnings, empty if there are none.
    """
    q = m.quadrotor
    g = m.environment.gravity
    thrust_max = 4.0 * q.thrust_coefficient * q.rotor_speed_max**2  # eq. 1, N
    weight = (q.mass + m.load.mass) * g
    out = []
    if m.integration.crash_depth is not None:
        out.append(
            "integration.crash_depth: no longer used, ignored: the quadrotor rests on the"
            " surface, and a touchdown faster than integration.crash_speed ="
            f" {fmt_num(m.integration.crash_speed)} m/s is a crash"
        )
    if weight > 0.8 * thrust_max:
        out.append(
            f"load.mass: {fmt_num(m.load.mass)} kg with the quadrotor's {fmt_num(q.mass)} kg"
            f" weighs {weight:.3g} N, over 80 % of the rotors' {thrust_max:.3g} N at full"
            " speed: little or nothing is left to control with"
        )
    L = m.cable.length
    if not 0.2 <= L <= 10.0:
        out.append(
            f"cable.length: {fmt_num(L)} m is far from the paper's 1 m (0.2 .. 10 m is"
            " plausible for a vehicle of this size)"
        )
    far = math.dist(m.transport.target, m.load.position)
    if far / m.transport.duration > 3.0:
        out.append(
            f"transport.duration: {fmt_num(m.transport.duration)} s for {far:.3g} m is an"
            f" average of {far / m.transport.duration:.3g} m/s, twice that at the path's"
            " peak: fast for a slung load (the paper: 0.19 m/s)"
        )
    return out


def default_mission(model: str | None = None) -> Mission:
    """The paper's mission (Section 5, Tables 1 and 2).

    Parameters
    ----------
    model : str or None, optional
        A registered plant (``"os4"``, ``"design"``, ``"slow"``, ...). With a model,
        the mission as ``slungload run --model MODEL`` flies it: the gains of the set
        the command line takes for that model (``gainsets.DEFAULT_FOR_MODEL``:
        ``os4-state-feedback`` and the motor-aware controller on OS4, the paper's
        elsewhere) and
        ``[flight] model`` set, so that ``fly(default_mission("os4"))`` flies what the
        command does. Default: None, the paper's mission as published.

    Returns
    -------
    Mission
        The mission; with ``model``, the gain set's name is in ``flight.gain_set``.
    """
    m = Mission()
    if model is None:
        return m
    from slungload.gainsets import DEFAULT_FOR_MODEL, load_gain_set, with_gains
    from slungload.models.plant import MODEL_IDS

    allowed = tuple(MODEL_IDS)
    if model not in allowed:
        raise ValueError(f"model: must be one of {', '.join(allowed)} or None (got {model!r})")
    name = DEFAULT_FOR_MODEL.get(model, "paper")
    return with_gains(m, load_gain_set(name)).with_updates(
        {"flight": {"model": model, "gain_set": name}}
    )


def mission_from_dict(d: Mapping[str, Any], source: str = "mission") -> Mission:
    """Validate a (TOML-like) nested dict; raise :class:`MissionError` on any problem.

    Parameters
    ----------
    d : Mapping of str to object
        The mission's sections, as a mission TOML file gives them.
    source : str, optional
        What the dict came from, the messages' first word. Default: ``"mission"``.

    Returns
    -------
    Mission
        The validated mission.

    Raises
    ------
    MissionError
        One line naming ``source`` and the field, if ``d`` is not a table or is invalid.
    """
    if not isinstance(d, Mapping):
        raise MissionError(one_line(f"{source}: must be a table, not {type(d).__name__}"))
    try:
        return Mission.model_validate(dict(d))
    except ValidationError as exc:
        raise MissionError(format_validation_error(exc, source)) from None


#: the largest mission or gain file read (bytes): the paper's mission is 7 kB


#: ``[team]``'s gains for OS4 vehicles (session 17, docs/team.md): the vehicles' loop at
#: 4 rad/s with integral action (the controller's model misjudges OS4's hover thrust by
#: about 1 %), the load's at 2 rad/s with its integral; with the design model's defaults
#: (6 rad/s, no vehicle integral) the pull's error exceeds the 2 mm gap and the cables
#: jerk taut early
OS4_TEAM = {
    "vehicle_frequency": 4.0,
    "vehicle_integral_gain": 20.0,
    "load_frequency": 2.0,
    "integral_gain": 2.0,
}


def team_mission(n: int = 3, model: str = "design") -> Mission:
    """Issue 20's team mission: ``n`` quadrotors lift 0.3 kg off the ground at the origin
    and carry it to [2, -2, 3] m in 20 s after a 6 s pull, then hold it 5 s
    (docs/team.md). The vehicles start at rest 0.6 m up, 0.5 m from the load's vertical,
    spread evenly (one vehicle: 0.6 m above the load); 1 m cables.

    Parameters
    ----------
    n : int, optional
        Vehicles, 1 to 6. Default: 3.
    model : str, optional
        ``"design"``, ``"slow"`` or ``"os4"``. Default: ``"design"``. On OS4 the
        vehicles fly the ``os4-motor-aware`` gain set's transport attitude gains and its
        ``[gains.motor]`` (the lead, the climb loss, the command filter), and ``[team]``
        the gains measured for OS4 (:data:`OS4_TEAM`, docs/team.md).

    Returns
    -------
    Mission
        The mission, with ``[[quadrotors]]`` and ``[flight] model`` set (on OS4 also
        ``[flight] gain_set``).

    Raises
    ------
    MissionError
        If ``n`` or ``model`` is out of range.
    """
    if not (isinstance(n, int) and 1 <= n <= MAX_TEAM):
        raise MissionError(f"--team: a team has 1 to {MAX_TEAM} vehicles (got {n!r})")
    if model not in ("design", "slow", "os4"):
        raise MissionError(f'--model: a team flies on "design", "slow" or "os4" (got {model!r})')
    r = 0.5 if n > 1 else 0.0
    vehicles: list[dict[str, Any]] = [
        {
            "position": [r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n), 0.6],
            "cable_length": 1.0,
        }
        for i in range(n)
    ]
    m = mission_from_dict(
        {
            "load": {"mass": 0.3, "position": [0.0, 0.0, 0.0]},
            "pull": {"duration": 6.0},
            "transport": {"target": [2.0, -2.0, 3.0], "duration": 20.0, "hold": 5.0},
            "flight": {"model": model},
            "quadrotors": vehicles,
            "team": {"formation_angle": 0.5, **(OS4_TEAM if model == "os4" else {})},
        },
        source="team mission",
    )
    if model != "os4":
        return m
    from slungload.gainsets import load_gain_set, with_gains

    name = "os4-motor-aware"
    return with_gains(m, load_gain_set(name)).with_updates({"flight": {"gain_set": name}})
