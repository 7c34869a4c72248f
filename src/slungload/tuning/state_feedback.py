"""Refining the taut transport's state feedback (MA7) on a mission's own loops:
``slungload tune --phase transport`` for a gain set with ``[gains.motor] state_feedback``
(issue 16; docs/state-feedback.md).

The shipped gain was refined on the paper's mission (``studies/taut_lqr.py robust``); a
mission with other masses, another cable or other motors carries it unchanged unless it
is refined on its own plant. :func:`refine_state_feedback` does that with the same
tools (:func:`slungload.analysis.robust_feedback.refine_gain`): it starts from the set's
``K``, linearises OS4's closed loop of the mission (its inflow and motor time constants)
at the taut hover and the transport path's peak speed, which must meet the targets (the
"hard" cases, each with its wind-step figure no worse than the start gain's), and
maximises the least requirement over the "soft" cases: the other inflow option, and the
motor time constants ×0.5 and ×2 of the mission's, at the taut hover. Each entry of
``K`` may move within :data:`OUTER_BOUNDS` (the load's position loop: positions,
velocities, integral, cable angle) or :data:`INNER_BOUNDS` (swing rate, attitude, lead)
of its start, ``K = K₀ (1 + θ)``, so that its zeros stay zero.

The loops are linearised with the set's command filter and observers off (the gain has
no use for the first; the observers' states are not the gain's coordinates), as the
study does; the set written keeps the start set's observers.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slungload.config import Gains, Mission

__all__ = [
    "INNER_BOUNDS",
    "OUTER",
    "OUTER_BOUNDS",
    "StateFeedbackTuning",
    "loop_mission",
    "refine_state_feedback",
    "state_feedback_cases",
]

#: the gain's columns of the load's position loop (chart-name prefixes), and the range of
#: ``θ`` (``K = K₀ (1 + θ)``) for them and for the others
OUTER = ("x_Q", "y_Q", "z_Q", "vx_Q", "vy_Q", "vz_Q", "XI", "eta")
OUTER_BOUNDS = (-0.3, 1.5)
INNER_BOUNDS = (-0.9, 3.0)


@dataclass(frozen=True)
class StateFeedbackTuning:
    """What :func:`refine_state_feedback` gives.

    Attributes
    ----------
    gains : Gains
        The start set with the refined ``K``.
    K0, K : numpy.ndarray
        The start and refined gains (4 × 23, ``controllers.state_feedback.COORDS``).
    hard, soft : list of str
        The cases' keys (``inflow/xSCALE/trim``).
    start, result : dict of str to float
        Every requirement (measured over its target) at ``K0`` and at ``K``.
    t : float
        The soft cases' least requirement at ``K``.
    iterations : int
        SLSQP's iterations.
    kept : int
        The iteration ``K`` comes from (the best point seen; 0: the start).
    message : str
        SLSQP's message.
    targets : dict of str to float
        The targets (phase margin, deg; delay margin, s; damping under and above 5 Hz).
    wall_time_s : float
        Its wall time (s).
    """

    gains: Gains
    K0: np.ndarray
    K: np.ndarray
    hard: list[str]
    soft: list[str]
    start: dict[str, float] = field(default_factory=dict)
    result: dict[str, float] = field(default_factory=dict)
    t: float = float("nan")
    iterations: int = 0
    kept: int = 0
    message: str = ""
    targets: dict[str, float] = field(default_factory=dict)
    wall_time_s: float = 0.0


def loop_mission(m: Mission, g: Gains, inflow: str, scale: float) -> Mission:
    """The mission whose loops a state feedback is refined on: ``m`` flying ``g`` (the
    motor-aware controller), the command filter and the observers off, OS4's ``inflow``
    and its motor time constants ``scale`` times the mission's.

    Parameters
    ----------
    m : Mission
        The mission.
    g : Gains
        The gain set (with ``[gains.motor] state_feedback``).
    inflow : {"momentum", "s1"}
        OS4's rotor inflow.
    scale : float
        Factor on ``os4.motor_time_scale``.

    Returns
    -------
    Mission
        The mission, validated.
    """
    off = {
        "command_filter_frequency": 0.0, "torque_observer": 0.0, "force_observer": 0.0,
        "force_observer_pull": 0.0,
    }  # fmt: skip
    d = m.model_dump(mode="json")
    d["gains"] = g.model_copy(update={"motor": g.motor.model_copy(update=off)}).model_dump(
        mode="json"
    )
    d["controller"] = {"name": "motor-aware", "options": {}}
    d["os4"]["inflow"] = inflow
    d["os4"]["motor_time_scale"] = m.os4.motor_time_scale * scale
    from slungload.config import mission_from_dict

    return mission_from_dict(d)


def state_feedback_cases(m: Mission) -> tuple[list[tuple[str, float, str]], list[tuple]]:
    """The hard and soft cases ``(inflow, scale, trim)`` of mission ``m`` (module doc).

    Parameters
    ----------
    m : Mission
        The mission (its ``os4.inflow``).

    Returns
    -------
    tuple of (list, list)
        The hard cases and the soft ones; ``scale`` multiplies the mission's motor time
        constants.
    """
    own = m.os4.inflow
    other = "s1" if own == "momentum" else "momentum"
    hard = [(own, 1.0, "taut-hover"), (own, 1.0, "transport-peak")]
    soft = [(other, 1.0, "taut-hover"), (own, 0.5, "taut-hover"), (own, 2.0, "taut-hover"),
            (other, 0.5, "taut-hover")]  # fmt: skip
    return hard, soft


def refine_state_feedback(
    m: Mission,
    g: Gains,
    max_iter: int = 60,
    targets: dict[str, float] | None = None,
    callback: Callable[[int, float, str], Any] | None = None,
) -> StateFeedbackTuning:
    """Refine the state feedback of gain set ``g`` on mission ``m``'s OS4 loops (module
    doc).

    Parameters
    ----------
    m : Mission
        The mission (its masses, cable, motors and inflow; OS4 is the plant).
    g : Gains
        The start set, with ``[gains.motor] state_feedback``.
    max_iter : int, optional
        SLSQP's iteration limit. Default: 60.
    targets : dict, optional
        ``pm_deg``, ``dm_s``, ``zeta``, ``zeta_fast``. Default: issue 16's
        (:data:`slungload.analysis.robust_feedback.TARGETS`).
    callback : callable, optional
        Called each iteration with ``(iteration, t, least requirement's label)``.

    Returns
    -------
    StateFeedbackTuning
        The refined set and every requirement before and after.

    Raises
    ------
    ValueError
        If ``g`` has no state feedback.
    """
    from slungload.analysis.margins import linearise, wind_input
    from slungload.analysis.robust_feedback import TARGETS, LoopCase, refine_gain
    from slungload.controllers.state_feedback import COORDS

    if g.motor.state_feedback is None:
        raise ValueError("gains: no [gains.motor] state_feedback to refine")
    tg = dict(TARGETS if targets is None else targets)
    t0 = time.perf_counter()
    K0 = np.array(g.motor.state_feedback, dtype=float)
    hard_c, soft_c = state_feedback_cases(m)

    def case(inflow: str, sc: float, trim: str, wind: bool) -> LoopCase:
        mm = loop_mission(m, g, inflow, sc)
        lin = linearise(mm, "os4", trim)
        w = wind_input(mm, "os4", lin) if wind else None
        return LoopCase(f"{inflow}/x{sc:g}/{trim}", lin, COORDS, w)

    hard = [case(*c, wind=True) for c in hard_c]
    soft = [case(*c, wind=False) for c in soft_c]
    outer = [any(n.startswith(o) for o in OUTER) for n in COORDS]

    def bounds(row: int, col: int) -> tuple[float, float]:
        return OUTER_BOUNDS if outer[col] else INNER_BOUNDS

    r = refine_gain(K0, hard, soft, bounds, max_iter=max_iter, callback=callback, targets=tg)
    sf = tuple(tuple(float(k) for k in row) for row in r.K)
    out = g.model_copy(update={"motor": g.motor.model_copy(update={"state_feedback": sf})})
    return StateFeedbackTuning(
        gains=out, K0=K0, K=r.K, hard=[c.key for c in hard], soft=[c.key for c in soft],
        start=r.start, result=r.requirements, t=r.t, iterations=r.iterations, kept=r.kept,
        message=r.message,
        targets=tg, wall_time_s=time.perf_counter() - t0,
    )  # fmt: skip
