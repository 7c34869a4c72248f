"""The search: a bounded, seeded Nelder-Mead over the log-gains, with restarts, a
budget and the stages of ``phase="both"`` (:func:`tune`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slungload._checks import is_int
from slungload.config import Gains, Mission
from slungload.tuning.objective import (
    PHASES,
    PULL_KEYS,
    STATE_FEEDBACK_TRANSPORT,
    TRANSPORT_KEYS,
    MarginConstraints,
    margin_cost,
    objective,
    robust_objective,
)

#: each gain is searched within [start / BOUND_FACTOR, start * BOUND_FACTOR]
BOUND_FACTOR = 20.0
#: epsilon is searched within [EPSILON_MIN, 1]
EPSILON_MIN = 0.02
#: gains are rounded to this many significant digits before each flight
SIGNIFICANT_DIGITS = 6


Progress = Callable[[int, float, float], None]


class _BudgetExhausted(Exception):
    pass


@dataclass(frozen=True)
class StageResult:
    """One phase's search (``phase="both"`` has two)."""

    phase: str  # pull | transport
    start_value: float  # objective of this phase at the stage's start gains
    value: float  # objective of this phase at the stage's best gains
    evaluations: int  # flights flown in this stage
    gains: Gains  # best gains after this stage


@dataclass(frozen=True)
class TuneResult:
    """The outcome of :func:`tune`.

    ``value`` and ``start_value`` are the objective of ``phase`` (for ``"both"`` the
    sum of the pull and transport objectives, the failure penalty counted once) at the
    best and at the start gains; ``metrics`` is ``fly(...).metrics()`` of the mission
    with ``gains``, ``start_metrics`` the same at the start gains.
    """

    gains: Gains
    value: float
    start_value: float
    metrics: dict[str, Any]
    start_metrics: dict[str, Any]
    evaluations: int
    seed: int
    model: str
    phase: str
    wall_time_s: float
    start_gains: Gains
    stages: list[StageResult] = field(default_factory=list)
    history: list[float] = field(default_factory=list, repr=False)  # objective per evaluation
    method: str = "Nelder-Mead (seeded simplex, restarts), log-gains, bounded"
    robust: int = 0  # sampled plants per evaluation (0: the nominal mission)
    robust_seed: int = 0  # study seed of those plants
    #: over the sampled plants, at the start and the best gains: ``runs``, ``success``
    #: (runs that meet the study's success rule), ``statuses`` (count per status)
    robust_start: dict[str, Any] | None = None
    robust_best: dict[str, Any] | None = None
    nominal_bounds: bool = False  # robust: the nominal mission's errors were bounded too
    max_evals: int = 0  # the evaluation budget per tuned phase that was asked for
    margins: MarginConstraints | None = None  # the bounds on each stage's loop, if any

    @property
    def improvement(self) -> float:
        """``start_value / value`` (> 1: better)."""
        return self.start_value / self.value if self.value > 0 else math.inf


def _round(x: float) -> float:
    return float(f"{x:.{SIGNIFICANT_DIGITS}g}")


def _bounds(keys: Sequence[str], start: dict[str, float]) -> list[tuple[float, float]]:
    out = []
    for k in keys:
        s = math.log(start[k])
        if k == "epsilon":
            lo = min(math.log(EPSILON_MIN), s)
            out.append((lo, 0.0))
        else:
            f = math.log(BOUND_FACTOR)
            out.append((s - f, s + f))
    return out


def _gains_with(g: Gains, phase: str, values: dict[str, float]) -> Gains:
    data = g.model_dump()
    data[phase] = {**data[phase], **values}
    return Gains.model_validate(data)


class _Search:
    """Evaluations of one stage: flights, the lookup of repeated points, the budget."""

    def __init__(
        self,
        mission: Mission,
        model: str,
        stage: str,
        objective_phase: str,
        base: Gains,
        budget: int,
        counter: list[int],
        progress: Progress | None,
        history: list[float],
        samples: Sequence[tuple[int, Mission, Mission]] | None = None,
        jobs: int | None = None,
        nominal: Mission | None = None,
        margins: MarginConstraints | None = None,
    ) -> None:
        from slungload.gainsets import with_gains
        from slungload.simulation.mission import fly

        self._fly = fly
        self._with_gains = with_gains
        self.mission, self.model, self.stage = mission, model, stage
        self.objective_phase = objective_phase
        self.base = base
        self.keys = PULL_KEYS if stage == "pull" else TRANSPORT_KEYS
        self.budget = budget
        self.flights = 0
        self.counter = counter  # flights over all stages (for progress)
        self.progress = progress
        self.history = history
        self.cache: dict[tuple[float, ...], float] = {}
        self.best: tuple[float, Gains, dict[str, Any]] | None = None
        self.first: tuple[float, dict[str, Any]] | None = None  # the stage's start flight
        self.samples = samples  # robust tuning: the sampled plants (None: nominal)
        self.jobs = jobs
        self.nominal = nominal  # robust tuning: also the paper's bounds on this mission
        self.margins = margins if margins is not None and margins.active else None

    def gains_at(self, y: np.ndarray) -> tuple[tuple[float, ...], Gains]:
        vals = tuple(_round(math.exp(float(v))) for v in y)
        if "epsilon" in self.keys:  # rounding must not leave (0, 1]
            i = self.keys.index("epsilon")
            vals = vals[:i] + (min(vals[i], 1.0),) + vals[i + 1 :]
        return vals, _gains_with(self.base, self.stage, dict(zip(self.keys, vals, strict=True)))

    def evaluate_gains(self, key: tuple[float, ...], g: Gains) -> float:
        if key in self.cache:
            return self.cache[key]
        if self.flights >= self.budget:
            raise _BudgetExhausted
        if self.samples is None:
            m = self._with_gains(self.mission, g)
            metrics = self._fly(m, model=self.model).metrics()
            value = objective(metrics, self.objective_phase, m)
        else:  # metrics: the summary over the sampled plants
            value, metrics = robust_objective(
                self.samples, g, self.model, self.objective_phase, self.jobs, self.nominal
            )
        if self.margins is not None:
            m = self._with_gains(self.mission, g)
            value += margin_cost(m, self.model, (self.stage,), self.margins)
        self.flights += 1
        self.counter[0] += 1
        self.cache[key] = value
        self.history.append(value)
        if self.first is None:
            self.first = (value, metrics)
        if self.best is None or value < self.best[0]:
            self.best = (value, g, metrics)
        if self.progress is not None:
            self.progress(self.counter[0], self.best[0], value)
        return value

    def __call__(self, y: np.ndarray) -> float:
        key, g = self.gains_at(y)
        return self.evaluate_gains(key, g)


def _simplex(y0: np.ndarray, bounds: list[tuple[float, float]], rng: np.random.Generator):
    """A seeded initial simplex: vertex i moves every gain by a factor 1.5..3 up or down."""
    n = len(y0)
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    steps = rng.uniform(math.log(1.5), math.log(3.0), size=(n, n))
    signs = rng.choice([-1.0, 1.0], size=(n, n))
    # vertex i moves gain i most (a well-spread simplex) and the others a third as far
    scale = np.full((n, n), 1.0 / 3.0)
    np.fill_diagonal(scale, 1.0)
    verts = [y0] + [np.clip(y0 + signs[i] * steps[i] * scale[i], lo, hi) for i in range(n)]
    return np.array(verts)


def _run_stage(search: _Search, start: Gains, rng: np.random.Generator) -> None:
    from scipy.optimize import minimize

    start_vals = getattr(start, search.stage).model_dump()
    bounds = _bounds(search.keys, start_vals)
    y = np.array([math.log(start_vals[k]) for k in search.keys])
    y = np.clip(y, [b[0] for b in bounds], [b[1] for b in bounds])
    search.evaluate_gains(search.gains_at(y)[0], start)  # the start, as given
    try:
        while search.flights < search.budget:
            before = search.flights
            minimize(
                search,
                y,
                method="Nelder-Mead",
                bounds=bounds,
                options={
                    "initial_simplex": _simplex(y, bounds, rng),
                    "maxfev": search.budget,
                    "xatol": 1e-3,
                    "fatol": 0.0,
                    "adaptive": len(y) > 6,
                },
            )
            if search.flights == before:  # converged on known points only
                break
            assert search.best is not None
            best = getattr(search.best[1], search.stage).model_dump()
            y = np.array([math.log(best[k]) for k in search.keys])
    except _BudgetExhausted:
        pass


def tune(
    mission: Mission,
    model: str = "design",
    phase: str = "both",
    start: Gains | None = None,
    max_evals: int = 200,
    seed: int = 0,
    progress: Progress | None = None,
    robust: int = 0,
    robust_seed: int = 0,
    jobs: int | None = None,
    nominal_bounds: bool = False,
    margins: MarginConstraints | None = None,
) -> TuneResult:
    """Tune the gains of ``phase`` on ``mission`` flown on ``model`` (see the module doc).

    Parameters
    ----------
    mission : Mission
        The mission to tune on.
    model : str, optional
        The plant model. Default: ``"design"``.
    phase : {"pull", "transport", "both"}, optional
        The tuned phase. Default: ``"both"``.
    start : Gains or None, optional
        The gains to start from. Default: None, the mission's.
    max_evals : int, optional
        Evaluations per tuned phase (the start's included), > 0. Default: 200.
    seed : int, optional
        The seed of the initial simplex (Nelder-Mead), >= 0. Default: 0.
    progress : callable or None, optional
        ``progress(i, best, current)`` is called after each evaluation ``i`` (1-based,
        counted over all phases) with the best and the current objective value (m) of
        the phase being tuned. Default: None.
    robust : int, optional
        Sampled plants per evaluation (0: the nominal mission; see the module doc).
        Default: 0.
    robust_seed : int, optional
        The study seed the sampled plants are drawn with, >= 0. Default: 0.
    jobs : int or None, optional
        Threads the sampled plants are flown on. Default: None, the cores.
    nominal_bounds : bool, optional
        With ``robust``: each evaluation also flies the nominal mission and pays for the
        excess of its errors over the paper's bounds (:func:`robust_objective`).
        Default: False.
    margins : MarginConstraints or None, optional
        Bounds on each stage's loop (module doc). Default: None.

    Returns
    -------
    TuneResult
        The tuned gains, the objective values (m) at the start and the best, the metrics
        and the stages.

    Raises
    ------
    TypeError
        If an argument has the wrong type (the counts and seeds must be ints).
    ValueError
        If ``phase`` is unknown, or names the transport of gains whose taut transport
        the state feedback MA7 flies (``[gains.motor] state_feedback``: the table this
        searches is not flown), ``max_evals < 1``, ``robust``, ``robust_seed`` or ``seed``
        is negative, or ``nominal_bounds`` is given without ``robust``.
    """
    from slungload.simulation.mission import fly, require_mission

    require_mission(mission, "mission")
    if start is not None and not isinstance(start, Gains):
        raise TypeError(f"start: must be a Gains or None (got {type(start).__name__})")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress: must be callable or None (got {progress!r})")
    if not isinstance(nominal_bounds, bool):
        raise TypeError(f"nominal_bounds: must be True or False (got {nominal_bounds!r})")
    if margins is not None and not isinstance(margins, MarginConstraints):
        raise TypeError(f"margins: must be a MarginConstraints or None (got {margins!r})")
    for name, value in (
        ("max_evals", max_evals),
        ("robust", robust),
        ("robust_seed", robust_seed),
        ("seed", seed),
    ):  # whole numbers: 2.9 evaluations would be cut to 2 without a word
        if not is_int(value):
            raise TypeError(f"{name}: must be an int (got {value!r})")
    if phase not in PHASES:
        raise ValueError(f"phase: must be one of {', '.join(PHASES)} (got {phase!r})")
    if phase != "pull" and (start or mission.gains).motor.state_feedback is not None:
        raise ValueError(
            STATE_FEEDBACK_TRANSPORT.format(
                phase="phase",
                pull='phase="pull"',
                start='start=load_gain_set("os4-motor-aware")',
                refine="tuning.refine_state_feedback",
            )
        )
    if max_evals < 1:
        raise ValueError(f"max_evals: must be > 0 (got {max_evals!r})")
    if robust < 0:
        raise ValueError(f"robust: must be >= 0 sampled plants (got {robust!r})")
    if robust_seed < 0:
        raise ValueError(f"robust_seed: must be >= 0 (got {robust_seed!r})")
    if seed < 0:
        raise ValueError(f"seed: must be >= 0 (got {seed!r})")
    if nominal_bounds and not robust:
        raise ValueError("nominal_bounds: needs robust > 0 (nominal tuning has no bounds)")
    from slungload.gainsets import with_gains

    t0 = time.perf_counter()
    start_gains = start if start is not None else mission.gains
    base = with_gains(mission, start_gains)
    start_gains = base.gains
    samples = None
    if robust:
        from slungload.study.montecarlo import sampled_missions

        samples = sampled_missions(base, int(robust_seed), int(robust))
        if not samples:
            raise ValueError(f"robust: none of the {robust} sampled plants is a valid mission")
    rng = np.random.default_rng(seed)
    counter = [0]
    history: list[float] = []
    stages: list[StageResult] = []
    gains = start_gains
    start_metrics: dict[str, Any] | None = None
    for stage in ("pull", "transport") if phase == "both" else (phase,):
        search = _Search(
            base, model, stage, stage, gains, int(max_evals), counter, progress, history,
            samples, jobs, base if nominal_bounds else None, margins,
        )  # fmt: skip
        _run_stage(search, gains, rng)
        assert search.best is not None and search.first is not None
        first_value, first_metrics = search.first
        stages.append(
            StageResult(stage, first_value, search.best[0], search.flights, search.best[1])
        )
        if start_metrics is None:
            start_metrics = first_metrics
        gains, metrics = search.best[1], search.best[2]
    assert start_metrics is not None
    robust_start = robust_best = None
    if samples is None:
        value = objective(metrics, phase, with_gains(base, gains))
        start_value = objective(start_metrics, phase, base)
    else:
        if phase == "both":  # the two stages' objectives are not comparable: fly both again
            nominal = base if nominal_bounds else None
            value, robust_best = robust_objective(samples, gains, model, phase, jobs, nominal)
            start_value, robust_start = robust_objective(
                samples, start_gains, model, phase, jobs, nominal
            )
        else:
            value, robust_best = stages[0].value, metrics
            start_value, robust_start = stages[0].start_value, start_metrics
        # the nominal mission's metrics, as for nominal tuning
        metrics = fly(with_gains(base, gains), model=model).metrics()
        start_metrics = fly(base, model=model).metrics()
    if samples is None or phase == "both":  # recomputed above: with the bounds' cost too
        tuned = ("pull", "transport") if phase == "both" else (phase,)
        value += margin_cost(with_gains(base, gains), model, tuned, margins)
        start_value += margin_cost(base, model, tuned, margins)
    if value > start_value:  # only possible for "both": keep the start then
        gains, metrics, value, robust_best = start_gains, start_metrics, start_value, robust_start
    return TuneResult(
        gains=gains,
        value=value,
        start_value=start_value,
        metrics=metrics,
        start_metrics=start_metrics,
        evaluations=counter[0],
        seed=int(seed),
        model=model,
        phase=phase,
        wall_time_s=time.perf_counter() - t0,
        start_gains=start_gains,
        stages=stages,
        history=history,
        robust=int(robust),
        robust_seed=int(robust_seed),
        robust_start=robust_start,
        robust_best=robust_best,
        nominal_bounds=bool(nominal_bounds),
        max_evals=int(max_evals),
        margins=margins if margins is not None and margins.active else None,
    )
