"""Mission configuration: validated, immutable pydantic v2 data objects.

The defaults are the mission of the paper (Section 5): a quadrotor hovering at the
origin pulls the cable taut along a 7th-order minimum-snap path to ``cable.length``
above the load resting at ``[-0.5, -0.2, 0]`` m (8 s, gains of Table 1), then
transports the load to ``[1, -2, 3]`` m in 20 s (gains of Table 2).

The quadrotor design-model parameters default to the parameter set quoted from
Bouabdallah's papers ([S3] in docs/model-choices.md, Sources); the rotor speed range is the
byte range of the EPFL OS4 simulator V1.1 ([S1]): 23.9 .. 340.6 rad/s.

Gain tables: the paper's text after eq. (42) says ``k_psi_R = K_psi_R / epsilon`` and
``k_E_psi_R = K_E_psi_R / epsilon``; the tables do not say whether their entries are
``K`` or ``k``. ``gains.table_values`` selects the reading ("K": divide by epsilon,
the default; "k": use the entries as they are). The controller must take its gains
from :meth:`Gains.pull_effective` / :meth:`Gains.transport_effective`.

I/O: :func:`load_mission` (TOML file), :func:`mission_from_dict`,
:func:`mission_to_toml` (commented TOML that loads back to an equal mission) and
:func:`default_mission`. Every invalid input raises :class:`MissionError`, whose
message is one line naming the offending field by its dotted path.
"""

from __future__ import annotations

from slungload.config.errors import MAX_ERROR_CHARS, MissionError, one_line
from slungload.config.schema import (
    BASE_MEMORY_MB,
    COMPILED_CONTROLLERS,
    CONTROLLER_ENTRY_POINTS,
    LOG_FLOATS_PER_PERIOD,
    MAX_SEED,
    OS4,
    STATE_TOLERANCE,
    Cable,
    Distribution,
    Environment,
    FlightRecord,
    Gains,
    Integration,
    Load,
    Mission,
    MonteCarlo,
    MotorFault,
    PlantSettings,
    PullGains,
    PullSection,
    Quadrotor,
    Sensors,
    Surface,
    TeamSection,
    TeamVehicle,
    TransportGains,
    TransportSection,
    Wind,
    default_mission,
    load_start_error,
    motor_aware_settings,
    plausibility_warnings,
    team_mission,
)
from slungload.config.toml import (
    MAX_INPUT_BYTES,
    gains_to_toml,
    load_gains,
    load_mission,
    mission_from_dict,
    mission_to_toml,
    read_toml_file,
)

__all__ = [
    "team_mission",
    "Cable",
    "Environment",
    "Gains",
    "Integration",
    "Load",
    "Mission",
    "MissionError",
    "OS4",
    "PlantSettings",
    "PullGains",
    "PullSection",
    "Quadrotor",
    "Sensors",
    "Surface",
    "TeamSection",
    "TeamVehicle",
    "TransportGains",
    "TransportSection",
    "Wind",
    "FlightRecord",
    "MotorFault",
    "MonteCarlo",
    "Distribution",
    "default_mission",
    "load_mission",
    "mission_from_dict",
    "mission_to_toml",
    "BASE_MEMORY_MB",
    "COMPILED_CONTROLLERS",
    "CONTROLLER_ENTRY_POINTS",
    "LOG_FLOATS_PER_PERIOD",
    "MAX_ERROR_CHARS",
    "MAX_INPUT_BYTES",
    "MAX_SEED",
    "STATE_TOLERANCE",
    "gains_to_toml",
    "load_gains",
    "load_start_error",
    "motor_aware_settings",
    "one_line",
    "plausibility_warnings",
    "read_toml_file",
]
