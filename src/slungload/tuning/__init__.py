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

The taut transport of a set with ``[gains.motor] state_feedback`` (MA7) is flown by its
gain ``K``, not by the ``[gains.transport]`` table: :func:`tune` refuses to search that
table, and :func:`refine_state_feedback` (``slungload tune --phase transport``) refines
``K`` itself on the mission's linearised OS4 loops, the margins and the damping as
constraints (:mod:`slungload.tuning.state_feedback`).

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

from slungload.tuning.gainfile import (
    gain_file_header,
    millimetres,
    repeat_command,
    write_gain_file,
)
from slungload.tuning.objective import (
    CONDITION_WEIGHT,
    FAIL_PENALTY_FACTOR,
    MARGIN_TRIM,
    MARGIN_WEIGHT,
    PHASE_CONDITIONS,
    PHASE_ERROR,
    PHASES,
    PULL_KEYS,
    ROTOR_LIMIT_GRACE_S,
    ROTOR_LIMIT_WEIGHT,
    STATE_FEEDBACK_TRANSPORT,
    TRANSPORT_KEYS,
    MarginConstraints,
    bound_excess,
    fail_penalty,
    margin_cost,
    margin_shortfall,
    objective,
    paper_bounds,
    robust_objective,
)
from slungload.tuning.search import (
    BOUND_FACTOR,
    EPSILON_MIN,
    SIGNIFICANT_DIGITS,
    Progress,
    StageResult,
    TuneResult,
    tune,
)
from slungload.tuning.state_feedback import (
    StateFeedbackTuning,
    refine_state_feedback,
)

__all__ = [
    "BOUND_FACTOR",
    "CONDITION_WEIGHT",
    "EPSILON_MIN",
    "FAIL_PENALTY_FACTOR",
    "MARGIN_TRIM",
    "MARGIN_WEIGHT",
    "MarginConstraints",
    "PHASES",
    "PHASE_CONDITIONS",
    "PHASE_ERROR",
    "PULL_KEYS",
    "Progress",
    "ROTOR_LIMIT_GRACE_S",
    "ROTOR_LIMIT_WEIGHT",
    "SIGNIFICANT_DIGITS",
    "STATE_FEEDBACK_TRANSPORT",
    "StageResult",
    "StateFeedbackTuning",
    "TRANSPORT_KEYS",
    "TuneResult",
    "bound_excess",
    "fail_penalty",
    "gain_file_header",
    "margin_cost",
    "margin_shortfall",
    "millimetres",
    "objective",
    "paper_bounds",
    "refine_state_feedback",
    "repeat_command",
    "robust_objective",
    "tune",
    "write_gain_file",
]
