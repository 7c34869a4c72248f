"""The tuning objective: a phase's error, the failure and rotor-limit penalties, the
paper's conditions, the robust mean over sampled plants and the margin constraints
(the objective's formula is in :mod:`slungload.tuning`)."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from slungload.analysis.metrics import short_status
from slungload.config import Gains, Mission, PullGains, TransportGains

PHASES = ("pull", "transport", "both")
#: why the transport of a gain set with the state feedback MA7 is not tuned here: its
#: taut transport flies ``[gains.motor] state_feedback``, not the table tune searches
#: (``{phase}``, ``{pull}``, ``{start}``: the library's or the command line's spelling)
STATE_FEEDBACK_TRANSPORT = (
    "{phase}: these gains fly the taut transport by [gains.motor] state_feedback (MA7,"
    " docs/state-feedback.md), not by the [gains.transport] table the search moves: tune"
    " the pull ({pull}), refine the state feedback's gain on the mission ({refine}), or"
    " start from a set without it ({start})"
)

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


#: conditions of each phase that enter the objective (keys of metrics["conditions"])
PHASE_CONDITIONS = {"pull": ("eq41_pull",), "transport": ("eq28", "eq41_transport")}
#: the tracking error of each phase (metrics[phase][key])
PHASE_ERROR = {"pull": "max_quad_error_m", "transport": "max_load_error_m"}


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
