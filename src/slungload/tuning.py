"""Gain tuning: a bounded, seeded, derivative-free search over the controller gains.

The paper (Sec. 5) tuned its gains with Simulink's "response optimization" so that the
pull-phase quadrotor error stays under 4 cm and the transport load error under 25 cm.
:func:`tune` does the same job with :mod:`scipy.optimize`: it flies the mission on a
plant model once per evaluation and minimises

    objective = max tracking error of the phase (m)
              + P (1 + the fraction of the mission not flown)
                        if the run is not ok (diverged, chattering, ...), where
                        P = FAIL_PENALTY_FACTOR x integration.divergence_limit exceeds
                        the error of any run that is ok
              + ROTOR_LIMIT_WEIGHT x (longest time a rotor sits at a speed limit
                                      in the phase - ROTOR_LIMIT_GRACE_S)+
              + CONDITION_WEIGHT x shortfall of each of the paper's sufficient
                                    conditions of the phase that does not hold

The "pull" objective uses the pull-phase maximum quadrotor error and eq. 41 (pull);
"transport" the transport-phase maximum load error and eqs. 28 and 41 (transport).
Eq. 51 is reported in the metrics but not penalised (it fails even for good gains).
A condition's shortfall is ``(rhs - lhs) / rhs`` clipped to [0, 1] (1 when the phase
never reached the state the condition is about).

The search works on the logarithm of the gains, each bounded to
``[start / BOUND_FACTOR, start * BOUND_FACTOR]`` and ``epsilon`` to (0.02, 1]. The
method is Nelder-Mead with a seeded initial simplex (every vertex moves every gain by a
random factor between 1.5 and 3 up or down), restarted from the best point while the
budget lasts. Gains are rounded to :data:`SIGNIFICANT_DIGITS` significant digits
before each flight, so the gains written are exactly the gains flown, and a repeated
point is looked up, not flown again. Flights are deterministic: the same mission,
start, seed and budget give the same result.

``phase="both"`` tunes the pull gains, then the transport gains with the tuned pull
gains (``max_evals`` flights each).

Robust tuning (``robust=K``, beyond the paper): each evaluation flies the gains on the
``K`` sampled plants of runs ``0 .. K-1`` of a Monte Carlo study of the mission
(:mod:`slungload.study.montecarlo`, the mission's ``[montecarlo]`` distributions,
study seed ``robust_seed``) instead of the nominal mission, and the objective is the
mean of the runs' objectives. Every evaluation sees the same plants (common random
numbers), so the search stays deterministic; a failed run costs the penalty above,
so the mean falls as runs stop failing. Check the result on runs the search did not
see (another study seed, ``slungload montecarlo``).

Margins as constraints (``margins=MarginConstraints(...)``, ``--min-phase-margin``,
``--min-delay-margin``, ``--min-damping``): each evaluation also linearises the loop at
the stage's trim (the pull: ``slack-hover``; the transport: ``taut-hover``,
:mod:`slungload.analysis.margins`) and adds ``MARGIN_WEIGHT`` times the relative
shortfall of every loop's phase and delay margin and of every dominant pole's damping
(natural frequency below ``max_frequency_hz``) under its bound, and the failure penalty
if that loop is unstable. A tuning objective on the error alone finds nearly undamped
optima; these keep the search out of them.
"""

from __future__ import annotations

import math
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from slungload._checks import is_int
from slungload.analysis.metrics import short_status
from slungload.config import Gains, Mission, PullGains, TransportGains

__all__ = [
    "MarginConstraints",
    "PHASES",
    "StageResult",
    "TuneResult",
    "fail_penalty",
    "millimetres",
    "objective",
    "repeat_command",
    "tune",
    "write_gain_file",
]

PHASES = ("pull", "transport", "both")

#: tuned gains of each phase (Tables 1 and 2); any other field (e.g. the transport
#: integral gain k_i, off by default) keeps its start value
PULL_KEYS: tuple[str, ...] = ("k_p", "k_d", "k_psi_R", "k_E_psi_R", "C_psi_R", "epsilon")
TRANSPORT_KEYS: tuple[str, ...] = (
    "k_p",
    "k_d",
    "k_psi_L",
    "k_E_psi_L",
    "C_psi_L",
    "k_psi_R",
    "k_E_psi_R",
    "C_psi_R",
    "epsilon",
)
assert set(PULL_KEYS) <= set(PullGains.model_fields)
assert set(TRANSPORT_KEYS) <= set(TransportGains.model_fields)

#: a run that is not ok costs at least FAIL_PENALTY_FACTOR x integration.divergence_limit
#: (m; more than the error of any run that stays within the limit), plus as much again
#: times the share of the mission it did not fly
FAIL_PENALTY_FACTOR = 2.0
#: a rotor may sit at a speed limit this long without a penalty (s)
ROTOR_LIMIT_GRACE_S = 0.05
#: penalty per second at a rotor limit beyond the grace time (m/s)
ROTOR_LIMIT_WEIGHT = 1.0
#: penalty of a condition that does not hold, times its relative shortfall in [0, 1] (m)
CONDITION_WEIGHT = 0.01
#: objective (m) per unit of relative shortfall of a margin or damping constraint
MARGIN_WEIGHT = 0.01


@dataclass(frozen=True)
class MarginConstraints:
    """Lower bounds on the loop of each tuned stage (0: not constrained)."""

    min_phase_margin_deg: float = 0.0
    min_delay_margin_s: float = 0.0
    min_damping: float = 0.0
    max_frequency_hz: float = 5.0  # poles below this are the dominant ones

    def __post_init__(self) -> None:
        for name in ("min_phase_margin_deg", "min_delay_margin_s", "min_damping"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 <= v < math.inf):
                raise ValueError(f"margins.{name}: must be a number >= 0 (got {v!r})")
        if not self.max_frequency_hz > 0.0:
            raise ValueError(f"margins.max_frequency_hz: must be > 0 (got {self.max_frequency_hz})")

    @property
    def active(self) -> bool:
        return (self.min_phase_margin_deg, self.min_delay_margin_s, self.min_damping) != (0, 0, 0)


#: the trim at which each stage's loop is constrained
MARGIN_TRIM = {"pull": "slack-hover", "transport": "taut-hover"}


def margin_cost(
    m: Mission, model: str, stages: Sequence[str], c: MarginConstraints | None
) -> float:
    """What the bounds ``c`` add to the objective (m) of ``m`` for ``stages``.

    Per stage ``MARGIN_WEIGHT`` times :func:`margin_shortfall`, or the failure penalty if
    that stage's loop is unstable; 0 without bounds.

    Parameters
    ----------
    m : Mission
        The mission with the gains under test.
    model : str
        The plant model (``"design"`` or ``"os4"``).
    stages : sequence of str
        The tuned stages, ``"pull"`` and/or ``"transport"``.
    c : MarginConstraints or None
        The bounds; None or inactive adds nothing.

    Returns
    -------
    float
        The added cost (m).
    """
    if c is None or not c.active:
        return 0.0
    total = 0.0
    for stage in stages:
        short = margin_shortfall(m, model, stage, c)
        total += fail_penalty(m) if math.isinf(short) else MARGIN_WEIGHT * short
    return total


def margin_shortfall(m: Mission, model: str, stage: str, c: MarginConstraints) -> float:
    """The summed relative shortfall of the loop of ``stage`` under the bounds ``c``.

    See the module doc.

    Parameters
    ----------
    m : Mission
        The mission with the gains under test.
    model : str
        The plant model (``"design"`` or ``"os4"``).
    stage : {"pull", "transport"}
        The stage, linearised at its trim (:data:`MARGIN_TRIM`).
    c : MarginConstraints
        The bounds: phase margin (deg), delay margin (s), damping of the poles below
        ``max_frequency_hz`` (Hz).

    Returns
    -------
    float
        The shortfall (dimensionless, 0 when every bound is met); inf if that loop is
        unstable.
    """
    from slungload.analysis.margins import mission_margins

    tr = mission_margins(m, model, (MARGIN_TRIM[stage],))["trims"][0]
    if not tr["stable"]:
        return math.inf
    short = 0.0
    for loop in tr["loops"]:
        for value, bound in (
            (loop["phase_margin_deg"], c.min_phase_margin_deg),
            (loop["delay_margin_s"], c.min_delay_margin_s),
        ):
            if bound > 0.0 and value is not None:
                short += max(0.0, (bound - value) / bound)
    if c.min_damping > 0.0:
        for p in tr["poles"]:
            if p["natural_frequency_hz"] < c.max_frequency_hz:
                short += max(0.0, (c.min_damping - p["damping_ratio"]) / c.min_damping)
    return short


#: each gain is searched within [start / BOUND_FACTOR, start * BOUND_FACTOR]
BOUND_FACTOR = 20.0
#: epsilon is searched within [EPSILON_MIN, 1]
EPSILON_MIN = 0.02
#: gains are rounded to this many significant digits before each flight
SIGNIFICANT_DIGITS = 6

#: conditions of each phase that enter the objective (keys of metrics["conditions"])
PHASE_CONDITIONS = {"pull": ("eq41_pull",), "transport": ("eq28", "eq41_transport")}
#: the tracking error of each phase (metrics[phase][key])
PHASE_ERROR = {"pull": "max_quad_error_m", "transport": "max_load_error_m"}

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


# ------------------------------------------------------------------------ objective


def _shortfall(cond: dict[str, Any] | None) -> float:
    """Relative shortfall of a condition ``lhs > rhs`` in [0, 1]; 0 when it holds."""
    if not isinstance(cond, dict):
        return 1.0
    if cond.get("held"):
        return 0.0
    lhs, rhs = float(cond.get("lhs", 0.0)), float(cond.get("rhs", math.inf))
    if not math.isfinite(rhs) or rhs <= 0.0 or not math.isfinite(lhs):
        return 1.0
    return float(min(max((rhs - lhs) / rhs, 0.0), 1.0))


def _phase_terms(metrics: dict[str, Any], phase: str, worst: float) -> float:
    part = metrics.get(phase) or {}
    err = part.get(PHASE_ERROR[phase])
    err = worst if err is None or not math.isfinite(err) else min(float(err), worst)
    limit = float(part.get("longest_time_at_rotor_limit_s") or 0.0)
    rotor = ROTOR_LIMIT_WEIGHT * max(limit - ROTOR_LIMIT_GRACE_S, 0.0)
    conds = metrics.get("conditions") or {}
    cond = CONDITION_WEIGHT * sum(_shortfall(conds.get(k)) for k in PHASE_CONDITIONS[phase])
    return err + rotor + cond


def fail_penalty(mission: Mission) -> float:
    """The least extra cost (m) of a run that is not ok.

    Parameters
    ----------
    mission : Mission
        The mission, whose ``integration.divergence_limit`` (m) scales the penalty.

    Returns
    -------
    float
        ``FAIL_PENALTY_FACTOR`` times the divergence limit (m).
    """
    return FAIL_PENALTY_FACTOR * mission.integration.divergence_limit


def objective(metrics: dict[str, Any], phase: str, mission: Mission) -> float:
    """The objective (m) of a flight's ``metrics`` for ``phase`` (see the module doc).

    Parameters
    ----------
    metrics : dict of str to Any
        The flight's metrics (``FlightResult.metrics()``, SI units).
    phase : {"pull", "transport", "both"}
        The tuned phase.
    mission : Mission
        The mission flown (its divergence limit, m, and length, s).

    Returns
    -------
    float
        The objective (m).

    Raises
    ------
    ValueError
        If ``phase`` is not one of :data:`PHASES`.
    """
    if phase not in PHASES:
        raise ValueError(f"phase: must be one of {', '.join(PHASES)} (got {phase!r})")
    phases = ("pull", "transport") if phase == "both" else (phase,)
    worst = 2.0 * mission.integration.divergence_limit  # no error of a run within the limit
    value = sum(_phase_terms(metrics, p, worst) for p in phases)
    if not str(metrics.get("status", "")).startswith("ok"):
        total = mission.longest_flight_s
        flown = float(metrics.get("t_final_s") or 0.0)
        missed = min(max(1.0 - flown / total, 0.0), 1.0) if total > 0 else 1.0
        value += fail_penalty(mission) * (1.0 + missed)
    return float(value)


# --------------------------------------------------------------------------- search


def paper_bounds() -> dict[str, float]:
    """The paper's tracking bounds (m) per phase.

    Sec. 5.3-5.4: 4 cm pull, 25 cm transport; :data:`slungload.analysis.report.PAPER`.

    Returns
    -------
    dict of str to float
        ``{"pull": ..., "transport": ...}``, in m.
    """
    from slungload.analysis.report import PAPER

    return {"pull": PAPER["pull_quad_error_m"], "transport": PAPER["transport_load_error_m"]}


def bound_excess(metrics: dict[str, Any], phase: str) -> float:
    """How far a flight's errors exceed :func:`paper_bounds`.

    The sum over the phases of ``phase`` of ``max(error / bound - 1, 0)``, 1 for a phase
    with no error (not reached) and 1 more if the flight is not ok.

    Parameters
    ----------
    metrics : dict of str to Any
        The flight's metrics (errors in m).
    phase : {"pull", "transport", "both"}
        The phases counted.

    Returns
    -------
    float
        The excess (dimensionless).
    """
    bounds = paper_bounds()
    excess = 0.0 if str(metrics.get("status", "")).startswith("ok") else 1.0
    for p in ("pull", "transport") if phase == "both" else (phase,):
        err = (metrics.get(p) or {}).get(PHASE_ERROR[p])
        if err is None or not math.isfinite(err):
            excess += 1.0
        else:
            excess += max(float(err) / bounds[p] - 1.0, 0.0)
    return excess


def robust_objective(
    samples: Sequence[tuple[int, Mission, Mission]],
    g: Gains,
    model: str,
    phase: str,
    jobs: int | None = None,
    nominal: Mission | None = None,
) -> tuple[float, dict[str, Any]]:
    """The mean :func:`objective` of gains ``g`` over sampled runs, and a summary.

    The runs are the sampled ``(index, flown, plant)`` runs
    (:func:`slungload.study.montecarlo.sampled_missions`). With ``nominal`` (the nominal
    mission), the gains also fly it, and the objective adds :func:`fail_penalty` times
    its :func:`bound_excess`: exceeding a paper's bound by a tenth costs a tenth of a
    failed flight.

    Parameters
    ----------
    samples : sequence of tuple of (int, Mission, Mission)
        The sampled runs ``(index, flown, plant)``, not empty.
    g : Gains
        The gains under test.
    model : str
        The plant model.
    phase : {"pull", "transport", "both"}
        The tuned phase.
    jobs : int or None, optional
        Threads to fly on. Default: None, the cores.
    nominal : Mission or None, optional
        The nominal mission, also flown. Default: None.

    Returns
    -------
    value : float
        The objective (m).
    summary : dict of str to Any
        ``runs``, ``success`` (the study's rule) and ``statuses``; with ``nominal`` also
        its errors (``nominal_error_m``, m) and the excess (``nominal_excess``).

    Raises
    ------
    ValueError
        If ``samples`` is empty.
    """
    from slungload.gainsets import with_gains
    from slungload.simulation.batch import fly_batch
    from slungload.study.montecarlo import succeeded

    if not samples:
        raise ValueError("robust: no valid sampled plant to fly")
    flown = [with_gains(f, g) for _, f, _ in samples]
    plants: list[Mission | None] = [p for _, _, p in samples]
    if nominal is not None:
        flown.append(with_gains(nominal, g))
        plants.append(None)
    metrics = fly_batch(flown, model=model, jobs=jobs, plants=plants, reduce=lambda r: r.metrics())
    summary: dict[str, Any] = {"runs": len(samples)}
    penalty = 0.0
    if nominal is not None:
        nominal_metrics, metrics, flown = metrics[-1], metrics[:-1], flown[:-1]
        excess = bound_excess(nominal_metrics, phase)
        penalty = fail_penalty(nominal) * excess
        summary["nominal_error_m"] = {
            p: (nominal_metrics.get(p) or {}).get(PHASE_ERROR[p]) for p in PHASE_ERROR
        }
        summary["nominal_excess"] = excess
    values = [objective(mt, phase, f) for mt, f in zip(metrics, flown, strict=True)]
    summary["success"] = sum(succeeded(mt, f) for mt, f in zip(metrics, flown, strict=True))
    summary["statuses"] = dict(Counter(short_status(mt) for mt in metrics))
    return float(np.mean(values)) + penalty, summary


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
        If ``phase`` is unknown, ``max_evals < 1``, ``robust``, ``robust_seed`` or
        ``seed`` is negative, or ``nominal_bounds`` is given without ``robust``.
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


# ------------------------------------------------------------------------ gain file


def _version() -> str:
    try:
        from slungload import __version__

        return str(__version__)
    except ImportError:  # pragma: no cover
        return "unknown"


def millimetres(x: Any) -> str:  # (a metrics value in m, as mm text)
    """A metrics value in m as mm text.

    Parameters
    ----------
    x : float or None
        The value (m).

    Returns
    -------
    str
        ``"<value> mm"`` (4 significant digits), or ``"-"`` for None.
    """
    return "-" if x is None else f"{1e3 * float(x):.4g} mm"


def repeat_command(
    result: TuneResult, mission: str | os.PathLike[str] | None, start: str | None
) -> str:
    """The ``slungload tune`` command line that repeats ``result``.

    The wall time aside, the same command gives the same gains.

    Parameters
    ----------
    result : TuneResult
        The tuning's outcome.
    mission : str or os.PathLike or None
        The mission file (None: the paper's).
    start : str or None
        The ``--start`` given (None: the default).

    Returns
    -------
    str
        The command line, shell-quoted.
    """
    import shlex

    cmd = ["slungload", "tune", "--model", result.model, "--phase", result.phase]
    if mission is not None:
        cmd += ["--mission", os.fspath(mission)]
    if start is not None:
        cmd += ["--start", start]
    cmd += ["--max-evals", str(result.max_evals), "--seed", str(result.seed)]
    if result.robust:
        cmd += ["--robust", str(result.robust), "--robust-seed", str(result.robust_seed)]
        if result.nominal_bounds:
            cmd.append("--nominal-bounds")
    c = result.margins
    if c is not None:
        for opt, v in (
            ("--min-phase-margin", c.min_phase_margin_deg),
            ("--min-delay-margin", c.min_delay_margin_s),
            ("--min-damping", c.min_damping),
        ):
            if v:
                cmd += [opt, f"{v:g}"]
    return shlex.join(cmd)


def gain_file_header(
    result: TuneResult, mission_source: str | None = None, command: str | None = None
) -> str:
    """The comment block of a tuned gain file.

    It says how the gains were obtained, and ``command`` (:func:`repeat_command`) to
    obtain them again.

    Parameters
    ----------
    result : TuneResult
        The tuning's outcome.
    mission_source : str or None, optional
        The mission's source, shown if given. Default: None.
    command : str or None, optional
        The command that repeats the tuning (:func:`repeat_command`). Default: None.

    Returns
    -------
    str
        The lines of the block, joined by newlines (without comment marks).
    """
    date = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    lines = [
        f"slungload {_version()} tuned gain set ({date})",
        f"model: {result.model}; phase: {result.phase}; seed: {result.seed}; "
        f"evaluations: {result.evaluations}; wall time: {result.wall_time_s:.1f} s",
        f"method: {result.method}",
        f"objective ({result.phase}): {result.start_value:.6g} -> {result.value:.6g}"
        f" (start/best = {result.improvement:.3g})",
    ]
    for s in result.stages:
        lines.append(
            f"  {s.phase}: {s.start_value:.6g} -> {s.value:.6g} in {s.evaluations} evaluations"
        )
    for label, m in (("start", result.start_metrics), ("tuned", result.metrics)):
        lines.append(
            f"{label}: status {short_status(m)}, pull max quadrotor "
            f"error {millimetres(m['pull']['max_quad_error_m'])}, transport max load error "
            f"{millimetres(m['transport']['max_load_error_m'])}"
        )
    if result.robust and result.robust_start and result.robust_best:
        a, b = result.robust_start, result.robust_best
        lines.append(
            f"robust: each evaluation flew {b['runs']} sampled plants (runs 0..{result.robust - 1}"
            f" of the mission's [montecarlo] study, seed {result.robust_seed}; objective: their"
            f" mean); success {a['success']}/{a['runs']} -> {b['success']}/{b['runs']}"
        )
        if result.nominal_bounds:
            lines.append(
                "nominal bounds: each evaluation also flew the nominal mission and paid"
                " fail_penalty x its excess over the paper's bounds (40 mm pull, 250 mm"
                " transport)"
            )
    if mission_source:
        lines.append(f"mission: {mission_source}")
    if command:
        lines.append(f"repeat with: {command}")
    lines.append(
        "Use with: slungload run --gains FILE (or --mission FILE: the other sections default)"
    )
    return "\n".join(lines)


def write_gain_file(
    result: TuneResult,
    path: str | Path,
    mission_source: str | None = None,
    command: str | None = None,
) -> Path:
    """Write ``result.gains`` as a commented ``[gains]`` TOML file, atomically.

    :func:`gain_file_header` says how they were obtained.

    Parameters
    ----------
    result : TuneResult
        The tuning's outcome.
    path : str or pathlib.Path
        The TOML file to write.
    mission_source : str or None, optional
        The mission's source, shown in the header. Default: None.
    command : str or None, optional
        The command that repeats the tuning (:func:`repeat_command`). Default: None.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    from slungload.analysis.io import atomic_write_text
    from slungload.config import gains_to_toml

    return atomic_write_text(
        path,
        gains_to_toml(result.gains, header=gain_file_header(result, mission_source, command)),
    )


# ---------------------------------------------------------------------------- CLI
