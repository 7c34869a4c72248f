"""The uncertainties of a Monte Carlo study: one table, one entry per uncertainty.

Each :class:`Uncertainty` says which columns of a study's row it fills (and their
units), how run ``i`` draws them from its generator ``default_rng([seed, i])``, what
they change in the plant's mission (or, for the sensors, in the controller's), and which
distributions of the mission's ``[montecarlo]`` table (:class:`slungload.config.
MonteCarlo`) feed which columns. :func:`sample_inputs` draws the entries in table order,
each a fixed number of times (whether its distribution is fixed, random or unused), so
changing one distribution leaves the others' draws as they were, and an entry appended
at the end leaves every earlier study's draws unchanged. Adding an uncertainty is one
entry here, and its distribution in ``[montecarlo]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from slungload.config import Mission

Draws = tuple[float | int, ...]


@dataclass(frozen=True)
class Feed:
    """Distribution ``name`` of ``[montecarlo]`` sets ``columns``: a drawn ``v`` becomes
    ``value(m, v)`` (a factor multiplies the nominal mission's value), and ``neutral(m)``
    is the draw that leaves the nominal mission as it is."""

    name: str
    columns: tuple[str, ...]
    value: Callable[[Mission, float], float]
    neutral: Callable[[Mission], float]


@dataclass(frozen=True)
class Uncertainty:
    """One uncertainty: its row columns ``(name, unit)``, its draws, its updates (dotted
    mission fields) of the plant's mission, or of the controller's when ``sensed``, and
    the distributions that feed it."""

    columns: tuple[tuple[str, str], ...]
    draw: Callable[[Mission, np.random.Generator], Draws]
    updates: Callable[[Mission, dict[str, Any]], dict[str, Any]]
    sensed: bool = False
    feeds: tuple[Feed, ...] = ()


def _same(name: str, field: str, unit: str, dotted: str, cast: type = float) -> Uncertainty:
    """An uncertainty drawn from distribution ``field`` and set as it is on ``dotted``."""
    return Uncertainty(
        columns=((name, unit),),
        draw=lambda m, rng: (getattr(m.montecarlo, field).sample(rng),),
        updates=lambda m, v: {dotted: cast(v[name])},
        sensed=dotted.startswith("sensors."),
        feeds=(Feed(field, (name,), lambda m, v: v, _nominal(dotted)),),
    )


def _nominal(dotted: str) -> Callable[[Mission], float]:
    def get(m: Mission) -> float:
        obj: Any = m
        for part in dotted.split("."):
            obj = getattr(obj, part)
        return float(obj)

    return get


def _seed(name: str, dotted: str) -> Uncertainty:
    return Uncertainty(
        columns=((name, ""),),
        draw=lambda m, rng: (int(rng.integers(0, 2**31 - 1)),),
        updates=lambda m, v: {dotted: int(v[name])},
        sensed=dotted.startswith("sensors."),
    )


def _draw_fault(m: Mission, rng: np.random.Generator) -> Draws:
    mc = m.montecarlo
    has_fault = float(rng.random()) < mc.fault_probability
    rotor = int(rng.integers(1, 5))
    loss = mc.fault_thrust_loss.sample(rng)
    t_fault = mc.fault_time.sample(rng)
    return (rotor, loss, t_fault) if has_fault else (0, 0.0, 0.0)


def _wind(m: Mission, v: dict[str, Any]) -> dict[str, Any]:
    c, s = math.cos(v["wind_direction"]), math.sin(v["wind_direction"])
    speed = float(v["wind_speed"])
    return {
        "wind.steady": [speed * c, speed * s, 0.0],
        "wind.gust_wind_speed": float(v["gust_wind_speed"]),
        "wind.seed": int(v["wind_seed"]),
    }


#: the wind (the team's Monte Carlo draws it too, study.team)
WIND = Uncertainty(  # steady (its direction uniform over the horizon), gusts, their seed
    columns=(
        ("wind_speed", "m/s"),
        ("wind_direction", "rad"),
        ("gust_wind_speed", "m/s"),
        ("wind_seed", ""),
    ),
    draw=lambda m, rng: (
        m.montecarlo.wind_speed.sample(rng),
        2.0 * math.pi * float(rng.random()),
        m.montecarlo.gust_wind_speed.sample(rng),
        int(rng.integers(0, 2**31 - 1)),
    ),
    updates=_wind,
    feeds=(
        Feed("wind_speed", ("wind_speed",), lambda m, v: v, lambda m: 0.0),
        Feed(
            "gust_wind_speed",
            ("gust_wind_speed",),
            lambda m, v: v,
            lambda m: m.wind.gust_wind_speed,
        ),
    ),  # fmt: skip
)


#: The table, in draw order (and in the order of a row's columns).
UNCERTAINTIES: tuple[Uncertainty, ...] = (
    Uncertainty(
        columns=(("load_mass", "kg"),),
        draw=lambda m, rng: (m.load.mass * m.montecarlo.load_mass_factor.sample(rng),),
        updates=lambda m, v: {"load.mass": float(v["load_mass"])},
        feeds=(
            Feed("load_mass_factor", ("load_mass",), lambda m, v: m.load.mass * v, lambda m: 1.0),
        ),
    ),
    Uncertainty(
        columns=(("cable_length", "m"),),
        draw=lambda m, rng: (m.cable.length * m.montecarlo.cable_length_factor.sample(rng),),
        updates=lambda m, v: {"cable.length": float(v["cable_length"])},
        feeds=(
            Feed(
                "cable_length_factor",
                ("cable_length",),
                lambda m, v: m.cable.length * v,
                lambda m: 1.0,
            ),
        ),  # fmt: skip
    ),
    Uncertainty(
        columns=(("load_dx", "m"), ("load_dy", "m")),
        draw=lambda m, rng: (
            m.montecarlo.load_position_error.sample(rng),
            m.montecarlo.load_position_error.sample(rng),
        ),
        updates=lambda m, v: {
            "load.position": [
                m.load.position[0] + v["load_dx"],
                m.load.position[1] + v["load_dy"],
                m.load.position[2],
            ]
        },
        feeds=(Feed("load_position_error", ("load_dx", "load_dy"), lambda m, v: v, lambda m: 0.0),),
    ),
    WIND,
    _same("load_drag_area", "load_drag_area", "m^2", "load.drag_area"),
    _same("airframe_drag_area", "airframe_drag_area", "m^2", "quadrotor.drag_area"),
    _same("sensor_delay", "sensor_delay", "s", "sensors.delay"),
    _same("noise_position", "noise_position", "m", "sensors.noise_position"),
    _same("noise_velocity", "noise_velocity", "m/s", "sensors.noise_velocity"),
    _same("noise_attitude", "noise_attitude", "rad", "sensors.noise_attitude"),
    _same("noise_rate", "noise_rate", "rad/s", "sensors.noise_rate"),
    _seed("sensor_seed", "sensors.seed"),
    _same("motor_time_factor", "motor_time_factor", "", "os4.motor_time_scale"),
    Uncertainty(  # a degraded rotor (with fault_probability): which, how much, when
        columns=(("fault_rotor", ""), ("fault_thrust_loss", ""), ("fault_time", "s")),
        draw=_draw_fault,
        updates=lambda m, v: {
            "motor_fault.rotor": int(v["fault_rotor"]),
            "motor_fault.thrust_loss": float(v["fault_thrust_loss"]),
            "motor_fault.time": float(v["fault_time"]),
        },
        feeds=(
            Feed("fault_thrust_loss", ("fault_thrust_loss",), lambda m, v: v, lambda m: 0.0),
            Feed("fault_time", ("fault_time",), lambda m, v: v, lambda m: 0.0),
        ),
    ),
    Uncertainty(  # [S1]'s inflow instead of the mission's (with inflow_s1_probability)
        columns=(("inflow_s1", ""),),
        draw=lambda m, rng: (1 if float(rng.random()) < m.montecarlo.inflow_s1_probability else 0,),
        updates=lambda m, v: {"os4.inflow": "s1" if v.get("inflow_s1", 0) else m.os4.inflow},
    ),
)

#: Sampled inputs per row, in table order, and their units.
INPUT_KEYS: tuple[str, ...] = tuple(c for u in UNCERTAINTIES for c, _ in u.columns)
INPUT_UNITS: dict[str, str] = {c: unit for u in UNCERTAINTIES for c, unit in u.columns}

#: ``{distribution: (columns, value(m, v), neutral(m))}`` over the table's feeds; a test
#: checks it against :func:`sample_inputs` itself
FEEDS: dict[
    str, tuple[tuple[str, ...], Callable[[Mission, float], float], Callable[[Mission], float]]
] = {f.name: (f.columns, f.value, f.neutral) for u in UNCERTAINTIES for f in u.feeds}


def sample_inputs(m: Mission, seed: int, index: int) -> dict[str, float | int]:
    """The uncertainties of run ``index`` of a study seeded ``seed``.

    Each entry of :data:`UNCERTAINTIES` is drawn in order from
    ``default_rng([seed, index])``.

    Parameters
    ----------
    m : Mission
        The study's nominal mission (its ``[montecarlo]`` distributions).
    seed : int
        The study's seed (>= 0).
    index : int
        The run (>= 0).

    Returns
    -------
    dict of str to float or int
        The drawn inputs by column name (units in :data:`INPUT_UNITS`).
    """
    if seed < 0 or index < 0:
        raise ValueError(f"seed and index must be >= 0 (got {seed}, {index})")
    rng = np.random.default_rng([seed, index])
    out: dict[str, float | int] = {}
    for u in UNCERTAINTIES:
        values = u.draw(m, rng)
        for (name, _), v in zip(u.columns, values, strict=True):
            out[name] = v
    return out


def run_missions(m: Mission, inputs: dict[str, float | int]) -> tuple[Mission, Mission]:
    """``(flown, plant)``: the missions a run flies with sampled ``inputs``.

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    inputs : dict of str to float or int
        The run's sampled uncertainties (:func:`sample_inputs`; units in
        :data:`INPUT_UNITS`).

    Returns
    -------
    flown : Mission
        The controller's mission (with the sampled sensors).
    plant : Mission
        The plant's mission (everything else sampled).

    Raises
    ------
    ~slungload.config.MissionError
        If a sample is not a valid mission (for instance a cable too short for the
        start).
    """
    sensed: dict[str, Any] = {}
    plant: dict[str, Any] = {}
    for u in UNCERTAINTIES:
        (sensed if u.sensed else plant).update(u.updates(m, inputs))
    return m.with_updates(sensed), m.with_updates(plant)
