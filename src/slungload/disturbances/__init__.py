"""Disturbances acting on the vehicle and the load: steady wind plus Dryden gusts."""

from slungload.disturbances.wind import (
    drag_force,
    dryden_gusts,
    dryden_parameters,
    wind_at,
    wind_series,
)

__all__ = [
    "drag_force",
    "dryden_gusts",
    "dryden_parameters",
    "wind_at",
    "wind_series",
]
