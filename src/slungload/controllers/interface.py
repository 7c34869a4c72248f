"""Your own controller: what it is given each control period and what it returns.

A controller is any object with a method ``command(obs: Observation) -> Command`` (and,
optionally, ``reset(mission) -> None``, called once before a flight). It is called
once per control period (``integration.control_period``, 1 ms by default); the plant
then flies with the command held over the period, on either model, through the same
hybrid integrator, events and log as the paper's controller
(:func:`slungload.simulation.stepper.fly_with`), so :meth:`FlightResult.metrics`, the
figures and the CSV are the same.

The mission's phases stay the package's business: the pull phase flies the 7th-order
path to ``L`` above the load (eqs. 11-13) and ends at the slack→taut jerk or at the
path's end; the transport phase flies the 11th-order load path (eqs. 14-16) from where
the load is at the switch. The observation carries the active reference with its
derivatives, so a controller needs no path planning of its own.

Units: SI throughout (m, m/s, rad, rad/s, N, N m, kg); world frame z up; ``R`` maps
body to world; the cable direction is ``q = (r_Q - r_L)/|r_Q - r_L|`` (from load to
quadrotor, as in the paper; ``(r_Q - r_L)/L`` while the cable is taut).

Example (hover thrust along the pull path's first point, no attitude control)::

    class Hover:
        def command(self, obs):
            m = obs.mission
            return Command(thrust=(m.quadrotor.mass) * m.environment.gravity,
                           torque=np.zeros(3))

    fly_with(default_mission(), Hover(), model="design")
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from slungload.config import Mission


@dataclass(frozen=True)
class Observation:
    """What a controller sees at the start of a control period (sensor delay and noise
    applied, as ``[sensors]`` says)."""

    t: float  #: time (s)
    phase: str  #: "pull" or "transport"
    taut: bool  #: the cable is taut (the hybrid model's mode)
    load_on_ground: bool  #: the load rests on the surface
    r_Q: np.ndarray  #: quadrotor position (m), (3,)
    v_Q: np.ndarray  #: quadrotor velocity (m/s), (3,)
    R: np.ndarray  #: attitude, body to world, (3, 3)
    Omega: np.ndarray  #: body angular velocity (rad/s), (3,)
    r_L: np.ndarray  #: load position (m), (3,)
    v_L: np.ndarray  #: load velocity (m/s), (3,)
    #: pull phase: quadrotor reference r_Q^d and derivatives 1..4, (5, 3) (m/s^k); else None
    ref_Q: np.ndarray | None
    #: transport phase: load reference r_L^d and derivatives 1..6, (7, 3) (m/s^k); else None
    ref_L: np.ndarray | None
    #: the nominal mission: the controller's model of the plant (masses, cable, inertia)
    mission: Mission = field(repr=False)

    @property
    def q(self) -> np.ndarray:
        """Cable direction ``(r_Q - r_L)/|r_Q - r_L|`` (unit, from load to quadrotor)."""
        d = self.r_Q - self.r_L
        return d / np.linalg.norm(d)


class InvalidCommand(ValueError):
    """A :class:`Command` built with fields that are not finite numbers of their shape."""


@dataclass(frozen=True)
class Command:
    """What a controller returns: either ``rotor_speeds`` (rad/s, 4, in the rotor order
    of eq. 1) or a total ``thrust`` (N) and body ``torque`` (N m, 3), which the package
    turns into rotor speeds by inverting eq. 1 (clipped to the rotor speed range)."""

    rotor_speeds: np.ndarray | None = None
    thrust: float | None = None
    torque: np.ndarray | None = None

    def __post_init__(self) -> None:
        has_w = self.rotor_speeds is not None
        has_wrench = self.thrust is not None or self.torque is not None
        if has_w == has_wrench:
            raise InvalidCommand("Command: give either rotor_speeds, or thrust and torque")
        if has_wrench and (self.thrust is None or self.torque is None):
            raise InvalidCommand("Command: thrust and torque go together")
        if has_w:
            _finite("rotor_speeds", self.rotor_speeds, (4,), "rad/s")
        if has_wrench:
            _finite("thrust", self.thrust, (), "N")
            _finite("torque", self.torque, (3,), "N m")


def _finite(name: str, value: Any, shape: tuple[int, ...], unit: str) -> None:
    """Refuse a command field that is not real numbers of ``shape``, all finite: a NaN
    command would fly on as a state of NaN."""
    what = "a number" if shape == () else f"{shape[0]} numbers"
    try:  # strings, None or mixed lists give a non-numeric dtype, ragged ones an error
        raw = np.asarray(value)
    except ValueError:
        raw = np.asarray(None)
    if raw.dtype.kind not in "iuf":
        raise InvalidCommand(f"Command.{name}: must be {what} ({unit}), got {value!r}")
    if raw.shape != shape:
        raise InvalidCommand(f"Command.{name}: must have shape {shape} (got {raw.shape})")
    if not np.all(np.isfinite(raw)):
        raise InvalidCommand(f"Command.{name}: must be finite ({unit}), got {raw}")


@runtime_checkable
class Controller(Protocol):
    """The interface: ``command(obs) -> Command`` once per control period."""

    def command(self, obs: Observation) -> Command: ...
