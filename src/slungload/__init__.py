"""slungload: pick up and carry a cable-suspended load with a quadrotor.

After "Trajectory Generation and Control in a Special Transport Mission of a
Cable-Suspended Point-Mass Load from a Quadrotor" (hybrid slack/taut model, minimum-
derivative paths, geometric controllers on S² and SO(3)).
"""

from slungload import _numba_cache  # noqa: F401  (before any compiled function)
from slungload.config import Mission, MissionError, default_mission, load_mission
from slungload.simulation.mission import FlightResult, fly

__all__ = ["FlightResult", "Mission", "MissionError", "default_mission", "fly", "load_mission"]
__version__ = "0.1.0"
