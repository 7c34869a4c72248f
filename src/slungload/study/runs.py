"""A study's runs: the row layout (:data:`COLUMNS`), the study's identity (:class:`Study`),
the sampled missions of run ``i`` (``numpy.random.default_rng([seed, i])``), one run
flown and judged, and its replay."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from slungload._checks import is_int
from slungload.config import Mission, MissionError, mission_to_toml
from slungload.study.uncertainties import (
    FEEDS,
    INPUT_KEYS,
    run_missions,
    sample_inputs,
)

if TYPE_CHECKING:
    from slungload.simulation.mission import FlightResult


#: Version of the row layout written to the checkpoint and tables.
STUDY_FORMAT = 1

#: Run metrics kept per row (dotted paths into :func:`FlightResult.metrics`).
METRIC_KEYS: tuple[str, ...] = (
    "t_final_s",
    "t_switch_s",
    "events",
    "max_rotor_speed_rad_s",
    "pull.t_taut_s",
    "pull.max_quad_error_m",
    "pull.rms_quad_error_m",
    "pull.max_rotor_speed_rad_s",
    "pull.longest_time_at_rotor_limit_s",
    "impact.speed_along_cable_m_s",
    "impact.energy_lost_J",
    "transport.max_load_error_m",
    "transport.rms_load_error_m",
    "transport.final_load_error_m",
    "transport.max_psi_L",
    "transport.max_psi_R",
    "transport.slack_episodes",
    "transport.landings",
    "transport.max_rotor_speed_rad_s",
    "transport.longest_time_at_rotor_limit_s",
    "transport.arrived_on_time",
)

#: the error columns of the rows that the summary gives percentiles of (values in m),
#: with the names the summary and the figures show them under
ERROR_LABELS: dict[str, str] = {
    "transport_final_load_error_m": "transport: final load error",
    "transport_max_load_error_m": "transport: max load error",
    "transport_rms_load_error_m": "transport: rms load error",
    "pull_max_quad_error_m": "pull: max quadrotor error",
}


def _col(key: str) -> str:
    return key.replace(".", "_")


#: All columns of a row, in order.
COLUMNS: tuple[str, ...] = (
    ("index", "seed", "status", "success", "failure")
    + INPUT_KEYS
    + tuple(_col(k) for k in METRIC_KEYS)
)


@dataclass(frozen=True)
class Study:
    """What identifies a study (a resumed study must match it exactly, except ``n``)."""

    mission: Mission  # nominal mission, gains included: the controller's model
    model: str  # plant model: os4, design, slow
    seed: int
    gain_set: str = "mission"

    def __post_init__(self) -> None:
        # checked here, before a study directory is made for it
        from slungload.simulation.packing import MODEL_IDS

        if not isinstance(self.mission, Mission):
            raise TypeError(f"mission: must be a slungload Mission (got {type(self.mission)})")
        if self.model not in MODEL_IDS:
            raise ValueError(f"model: must be one of {', '.join(MODEL_IDS)} (got {self.model!r})")
        if not is_int(self.seed) or self.seed < 0:
            raise ValueError(f"seed: must be a whole number >= 0 (got {self.seed!r})")
        if not isinstance(self.gain_set, str):
            raise TypeError(f"gain_set: must be a str (got {self.gain_set!r})")
        from slungload.simulation.mission import flight_error

        if msg := flight_error(self.mission, self.model):
            raise MissionError(f"mission: {msg}")

    def identity(self) -> dict[str, Any]:
        from slungload import __version__

        return {
            "format": STUDY_FORMAT,
            "model": self.model,
            "seed": self.seed,
            "gain_set": self.gain_set,
            "mission_toml": mission_to_toml(self.mission),
            "slungload_version": __version__,
        }


class StudyInterrupted(RuntimeError):
    """A run stopped because the study was interrupted (its row is not recorded)."""


def _support(d: Any) -> tuple[float, ...]:
    """The values a distribution can take at its ends (its mean for a normal one)."""
    if d.kind == "fixed":
        return (d.value,)
    if d.kind in ("uniform", "loguniform"):
        return (d.low, d.high)
    return (d.mean,)


def support_error(m: Mission) -> str | None:
    """The message naming a distribution of ``m.montecarlo`` that makes no valid mission, else None.

    A distribution that reaches, at an end of its range, a value that makes no valid
    mission (every run there would be an invalid sample) is named in one line. Each is tried
    alone, the other quantities left as in the nominal mission; a normal distribution only
    at its mean; the fault's loss and time with a fault on rotor 1, if faults can happen.
    Checked before a study flies.

    Parameters
    ----------
    m : Mission
        The study's nominal mission, with its ``montecarlo`` distributions.

    Returns
    -------
    str or None
        The one-line message, or None if every distribution's ends make valid missions.
    """
    mc = m.montecarlo
    neutral = dict(sample_inputs(m, 0, 0))  # the raw draws: wind direction, seeds
    for keys, value, nominal in FEEDS.values():
        for k in keys:
            neutral[k] = value(m, nominal(m))
    neutral["fault_rotor"] = 0
    for name, (keys, value, _) in FEEDS.items():
        is_fault = name.startswith("fault_")
        if is_fault and mc.fault_probability == 0.0:
            continue
        d = getattr(mc, name)
        for v in _support(d):
            inputs = dict(neutral)
            if is_fault:
                # the other fault input at a value that is always valid, so that an error
                # is the distribution's under test (it named the other one)
                inputs.update(fault_rotor=1, fault_thrust_loss=0.5, fault_time=0.0)
            for k in keys:
                inputs[k] = value(m, v)
            try:
                run_missions(m, inputs)
            except MissionError as e:
                return (
                    f"montecarlo.{name}: its {d.kind} distribution reaches {v:g}, which makes "
                    f"no valid mission ({e})"
                )
    return None


def _get(d: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        d = d.get(part) if isinstance(d, dict) else None  # type: ignore[assignment]
    return d


def run_one(m: Mission, model: str, seed: int, index: int) -> dict[str, Any]:
    """Fly run ``index`` of the study and return its row (:data:`COLUMNS`).

    Never raises for a bad sample or a failed flight: the row says so in ``status``.

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    model : {"os4", "design", "slow"}
        Plant model.
    seed : int
        The study's seed.
    index : int
        The run to fly.

    Returns
    -------
    dict
        The run's row (columns :data:`COLUMNS`; units in the column names' suffixes, ``_m``,
        ``_s``, ``_rad_s``, ...).

    Raises
    ------
    StudyInterrupted
        If the flight was stopped with the study (no row to keep).
    """
    from slungload.simulation.mission import fly
    from slungload.simulation.stepper import ControllerError

    inputs = sample_inputs(m, seed, index)
    row: dict[str, Any] = {"index": index, "seed": seed}
    row.update(inputs)
    try:
        flown, plant = run_missions(m, inputs)
    except MissionError as e:
        row.update(status="invalid sample", success=False, failure=str(e))
        for k in METRIC_KEYS:
            row[_col(k)] = None
        return row
    try:
        result = fly(flown, model=model, plant=plant)
    except ControllerError as e:  # a user controller's invalid command, in this run only
        row.update(status="controller error", success=False, failure=str(e))
        for k in METRIC_KEYS:
            row[_col(k)] = None
        return row
    if result.status == "interrupted":  # stopped with the study: no row to keep
        raise StudyInterrupted(f"run {index} was stopped with the study")
    met = result.metrics(conditions=False)
    row["status"] = result.status
    row["failure"] = "" if result.ok else result.failure_report()
    for k in METRIC_KEYS:
        v = _get(met, k)
        row[_col(k)] = float(v) if isinstance(v, float | np.floating) else v
    row["success"] = succeeded(met, m)
    return row


def succeeded(metrics: dict[str, Any], m: Mission) -> bool:
    """The study's rule for a run's success, from its :func:`FlightResult.metrics`.

    Status ``ok``, arrived on time, final load error below
    ``m.montecarlo.success_final_error``.

    Parameters
    ----------
    metrics : dict
        The run's metrics (:func:`slungload.analysis.metrics.compute_metrics`).
    m : Mission
        The study's nominal mission, with ``montecarlo.success_final_error`` (m).

    Returns
    -------
    bool
        Whether the run succeeded.
    """
    transport = metrics.get("transport") or {}
    fe = transport.get("final_load_error_m")
    return bool(
        metrics.get("status") == "ok"
        and transport.get("arrived_on_time")
        and fe is not None
        and fe < m.montecarlo.success_final_error
    )


def sampled_missions(m: Mission, seed: int, n: int) -> list[tuple[int, Mission, Mission]]:
    """``(index, flown, plant)`` of runs ``0 .. n-1`` of the study seeded ``seed``.

    The missions come from :func:`sample_inputs` and :func:`run_missions`, leaving out the
    samples that are not valid missions: the same plants for every gain set flown on them.

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    seed : int
        The study's seed.
    n : int
        Number of runs: runs ``0 .. n-1``.

    Returns
    -------
    list of tuple of (int, Mission, Mission)
        ``(index, flown, plant)`` of each valid sample, by index.
    """
    out = []
    for i in range(n):
        try:
            flown, plant = run_missions(m, sample_inputs(m, seed, i))
        except MissionError:
            continue
        out.append((i, flown, plant))
    return out


def run_chunk(m: Mission, model: str, seed: int, indices: Sequence[int]) -> list[dict[str, Any]]:
    """Rows of ``indices``, in order (the unit of work sent to a Dask worker).

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    model : {"os4", "design", "slow"}
        Plant model.
    seed : int
        The study's seed.
    indices : sequence of int
        The runs to fly.

    Returns
    -------
    list of dict
        The runs' rows (:func:`run_one`), in the order of ``indices``.
    """
    return [run_one(m, model, seed, i) for i in indices]


def replay(m: Mission, model: str, seed: int, index: int) -> FlightResult:
    """Fly run ``index`` again and return its :class:`FlightResult` (for plots).

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    model : {"os4", "design", "slow"}
        Plant model.
    seed : int
        The study's seed.
    index : int
        The run to fly again.

    Returns
    -------
    FlightResult
        The run's flight (times in s, log in SI units).
    """
    from slungload.simulation.mission import fly

    flown, plant = run_missions(m, sample_inputs(m, seed, index))
    return fly(flown, model=model, plant=plant)
