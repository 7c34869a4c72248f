"""Tuning a team's cooperative controller (issue 20, docs/team.md): ``slungload tune`` with
a ``[[quadrotors]]`` file.

The search is over the transport law's four gains of ``[team]`` (Lee, Sreenath and
Kumar's load loop and cable-direction loop): ``load_frequency`` (rad/s),
``load_damping``, ``cable_frequency`` (rad/s) and ``cable_damping``, by Nelder-Mead on
their logarithms, each held to :data:`BOUNDS`. A point is scored by flying the nominal
mission and ``robust`` plants drawn as the team Monte Carlo draws them
(:func:`slungload.study.team.fly_team_run`, seed ``robust_seed``, runs 0 .. robust - 1),
each by the compiled flight; its score is the worst flight's

    transport max load error (m) + 1 m for each of: a status that is not ``"ok"``, a
    cable slack after the lift-off, a lift-off beyond the first, a landing, two vehicles
    closer than 0.5 m.

The same flights at the same gains give the same score, so the search is repeatable;
the start (the file's gains) is the simplex's first point, and the best point seen is
kept, so the tuned gains never score worse than the start. The result is the mission file
with the tuned ``[team]``: ``slungload run --mission OUT`` flies it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slungload.config import Mission, MissionError

#: the tuned ``[team]`` gains and their ranges (rad/s, or a damping ratio)
BOUNDS = {
    "load_frequency": (0.3, 6.0),
    "load_damping": (0.3, 2.0),
    "cable_frequency": (1.0, 20.0),
    "cable_damping": (0.3, 2.0),
}

#: the score's penalty per failed requirement (m)
PENALTY_M = 1.0


@dataclass
class TeamTuning:
    """A team tuning's outcome.

    Attributes
    ----------
    mission : Mission
        The mission with the tuned ``[team]`` gains.
    start, best : dict
        The gains at the start and tuned.
    start_score, best_score : float
        Their scores (m; the module doc).
    evaluations : int
        Points scored.
    flights : int
        Flights flown.
    wall_time_s : float
        Its wall time (s).
    history : list of float
        Each point's score, in order.
    """

    mission: Mission
    start: dict[str, float]
    best: dict[str, float]
    start_score: float
    best_score: float
    evaluations: int
    flights: int
    wall_time_s: float
    history: list[float] = field(default_factory=list)


def _with(m: Mission, gains: dict[str, float]) -> Mission:
    return m.with_updates({"team": dict(gains)})


def flight_score(row: dict[str, Any]) -> float:
    """The score of one team flight (m), from its Monte Carlo row (the module doc).

    Parameters
    ----------
    row : dict
        A row of :func:`slungload.study.team.fly_team_run`.

    Returns
    -------
    float
        The transport's max load error (m; 10 m if it has none) plus the penalties.
    """
    err = row.get("max_load_error_m", math.nan)
    s = 10.0 if not math.isfinite(err) else float(err)
    s += PENALTY_M * (row["status"] != "ok")
    s += PENALTY_M * (row["slack_after_liftoff"] > 0)
    s += PENALTY_M * (row["liftoffs"] > 1)
    s += PENALTY_M * (row["landings"] > 0)
    d = row.get("min_vehicle_distance_m", math.nan)
    s += PENALTY_M * (not (math.isfinite(d) and d >= 0.5))
    return s


def tune_team(
    m: Mission,
    model: str,
    max_evals: int = 40,
    robust: int = 2,
    robust_seed: int = 0,
    report: Callable[[int, float], None] | None = None,
) -> TeamTuning:
    """Tune a team mission's transport gains (the module doc).

    Parameters
    ----------
    m : Mission
        A mission with ``[[quadrotors]]``; its ``[team]`` gains are the start.
    model : str
        ``"design"``, ``"slow"`` or ``"os4"``.
    max_evals : int, optional
        Most points scored (1 to 10,000). Default: 40.
    robust : int, optional
        Plants drawn besides the nominal one (0 to 100). Default: 2.
    robust_seed : int, optional
        The draws' seed. Default: 0.
    report : callable or None, optional
        ``report(evaluations, best_score)`` after each point. Default: None.

    Returns
    -------
    TeamTuning
        The tuned mission and the scores.

    Raises
    ------
    ValueError
        If the mission has no team, or a count is out of range.
    """
    from scipy.optimize import minimize

    from slungload.simulation.team_mission import team_error
    from slungload.study.team import fly_team_run

    if not m.quadrotors:
        raise ValueError("mission: tune_team needs a [[quadrotors]] team")
    if msg := team_error(m, model):
        raise ValueError(msg)
    if not (isinstance(max_evals, int) and 1 <= max_evals <= 10_000):
        raise ValueError(f"max_evals: must be 1 .. 10,000 (got {max_evals!r})")
    if not (isinstance(robust, int) and 0 <= robust <= 100):
        raise ValueError(f"robust: must be 0 .. 100 sampled plants (got {robust!r})")
    names = list(BOUNDS)
    lo = np.log([BOUNDS[k][0] for k in names])
    hi = np.log([BOUNDS[k][1] for k in names])
    start = {k: float(getattr(m.team, k)) for k in names}
    x0 = np.clip(np.log([start[k] for k in names]), lo, hi)
    history: list[float] = []
    best: dict[str, Any] = {"score": math.inf, "x": x0}
    t0 = time.perf_counter()
    flights = 0

    def gains_of(x: np.ndarray) -> dict[str, float]:
        return {k: float(v) for k, v in zip(names, np.exp(np.clip(x, lo, hi)), strict=True)}

    def score(x: np.ndarray) -> float:
        nonlocal flights
        g = gains_of(x)
        try:
            mm = _with(m, g)
        except MissionError:  # (a point the schema refuses, e.g. the integral's bound)
            s = 100.0
        else:
            rows = [_nominal_row(mm, model)]
            rows += [fly_team_run(mm, model, robust_seed, i) for i in range(robust)]
            flights += len(rows)
            s = max(flight_score(r) for r in rows)
        if len(history) >= max_evals:  # (scipy may ask once more than maxfev)
            return s
        history.append(s)
        if s < best["score"]:
            best.update(score=s, x=np.array(x))
        if report is not None:
            report(len(history), best["score"])
        return s

    s0 = score(x0)
    if max_evals > 1:
        minimize(
            score, x0, method="Nelder-Mead",
            options={"maxfev": max_evals - 1, "xatol": 1e-3, "fatol": 1e-6},
        )  # fmt: skip
    g_best = gains_of(best["x"])
    return TeamTuning(
        mission=_with(m, g_best), start=start, best=g_best, start_score=s0,
        best_score=float(best["score"]), evaluations=len(history), flights=flights,
        wall_time_s=time.perf_counter() - t0, history=history,
    )  # fmt: skip


def _nominal_row(m: Mission, model: str) -> dict[str, Any]:
    """The nominal flight's metrics in a Monte Carlo row's keys (:func:`flight_score`)."""
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )
    from slungload.study.team import flight_columns

    setup = team_setup(m, model)
    f = fly_team(setup)
    return flight_columns(team_metrics(setup, f, team_timeseries(setup, f)))
