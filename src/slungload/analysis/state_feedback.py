"""A state feedback designed with the motors in it: LQR on the linearised loop's plant.

Issue 16 asks for phase margin ≥ 45° at the hanging load on OS4. The backstepping cascade
of eqs. 17-42 (load position → cable direction on S² → attitude) reaches 30° there with
the shipped ``os4-motor-aware`` gains, and a search over its ten gains found no set with
both the margins and the flights (docs/taut-margins.md). This module designs the other
structure that study pointed to: one state feedback over the whole taut plant, motors
included, by the linear-quadratic regulator, and reads its margins with the same tools
that read the shipped controller's (:mod:`slungload.analysis.margins`).

The design model is the plant side of a :class:`~slungload.analysis.margins.Linearisation`
(``ξ̇ = A ξ + B v``, ``v = (U, τ)`` in N, N m; the lead of the motor-aware controller
sits between ``v`` and the motors) on a plant whose motors are first-order with the
lead's own time constant (the ``first-order-motors`` plant with ``time_constant`` equal
to ``[gains.motor] time_constant``). There the motors and the lead's motor model ``ω̂``
obey the same equation under the same command, so on every state reachable from rest
``ω = ω̂``; :func:`motor_model_reduction` folds the motor states into ``ω̂`` and drops
them, which is exact on that subspace (and checked). The state feedback then uses only
what the controller has: the measured rigid-body and cable states, its integral and its
own motor model. By the Kalman return-difference identity of LQR with a diagonal input
weight, each channel of the loop broken at ``v`` (the others closed) then has at least
60° of phase margin and a gain margin of ``[1/2, ∞)`` on that model (continuous time;
the 1 ms hold costs a fraction of a degree): tested in tests/test_state_feedback.py.

On OS4 itself the motors are [S1]'s identified third-order transfer function, not the
lead's first-order model, and :func:`gain_on_chart` carries the gain to a linearisation
of OS4 (the motor states there get no feedback), where its margins are measured, not
guaranteed (studies/taut_lqr.py, docs/state-feedback.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from slungload.analysis.margins import Linearisation

__all__ = [
    "StateFeedback",
    "motor_model_reduction",
    "lqr_gain",
    "load_outputs",
    "gain_on_chart",
]

#: coordinates a state feedback may not use: the plant's own motor states (not measured)
_UNMEASURED = ("motor_",)
#: controller states that belong to the cascade's additions, not to this design
_CASCADE_ONLY = ("filter_", "observer_", "force_observer")


@dataclass(frozen=True)
class StateFeedback:
    """``v = v* - K ξ_r``: the gain ``K`` (nv, n) on the named coordinates ``names``.

    ``poles`` are the design model's closed-loop eigenvalues (1/s, continuous time),
    ``Q`` and ``R`` the diagonal weights (``1/scale²``) the gain minimises
    ``∫ ξᵀQξ + vᵀRv dt`` with."""

    K: np.ndarray
    names: tuple[str, ...]
    poles: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def motor_model_reduction(
    lin: Linearisation, tol: float = 1e-6
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The plant of ``lin`` with its motor states folded into the lead's motor model.

    Parameters
    ----------
    lin : Linearisation
        A linearisation of the motor-aware controller's loop on a plant with one
        first-order motor per rotor (chart coordinates ``motor_i``) of the lead's time
        constant (coordinates ``lead_i``), with the command filter and the observers off.
    tol : float, optional
        Relative tolerance of the check that ``ω = ω̂`` is invariant (the motors are the
        lead's model). Default: 1e-6.

    Returns
    -------
    A, B : numpy.ndarray
        ``ξ̇_r = A ξ_r + B v`` on the reduced coordinates (1/s; per N or N m).
    names : tuple of str
        The reduced coordinates' names (the chart's, without ``motor_i``).

    Raises
    ------
    ValueError
        If the chart has cascade-only states (filter, observers), if its motors do not
        pair with the lead's model, or if ``ω = ω̂`` is not invariant (different time
        constants, a higher-order motor).
    """
    names = list(lin.chart.names)
    extra = [n for n in names if n.startswith(_CASCADE_ONLY)]
    if extra:
        raise ValueError(
            "lin: the design model must have the command filter and the observers off"
            f" ([gains.motor] command_filter_frequency, torque_observer, force_observer = 0);"
            f" its chart has {', '.join(extra)}"
        )
    lead = [i for i, n in enumerate(names) if n.startswith("lead_")]
    mot = [i for i, n in enumerate(names) if n.startswith("motor_")]
    if len(lead) != 4 or len(mot) != 4:
        raise ValueError(
            "lin: needs the lead's motor model (4 states) and 4 first-order motors"
            f" (got {len(lead)} lead and {len(mot)} motor states)"
        )
    A, B = lin.A, lin.B
    # ω - ω̂ obeys d/dt(ω - ω̂) = (A[mot] - A[lead]) ξ + (B[mot] - B[lead]) v; on ω = ω̂ it
    # must vanish for every ξ and v: the same rows once the motor columns fold into ω̂
    D = A[mot] - A[lead]
    D[:, lead] += D[:, mot]
    D[:, mot] = 0.0
    scale = max(np.abs(A[mot]).max(), 1.0)
    dB = np.abs(B[mot] - B[lead]).max() / max(np.abs(B[mot]).max(), 1.0)
    if np.abs(D).max() > tol * scale or dB > tol:
        raise ValueError(
            "lin: the plant's motors are not the lead's model (ω = ω̂ is not invariant):"
            " use first-order motors with the lead's time constant"
        )
    Af = A.copy()
    Af[:, lead] += Af[:, mot]  # the rigid body feels ω, which equals ω̂ there
    keep = [i for i in range(len(names)) if i not in mot]
    return Af[np.ix_(keep, keep)], B[keep].copy(), tuple(names[i] for i in keep)


def _scales(names: Sequence[str], scale: Mapping[str, float]) -> np.ndarray:
    """Each name's scale: the longest key of ``scale`` it starts with."""
    out = np.empty(len(names))
    for i, n in enumerate(names):
        keys = [k for k in scale if n.startswith(k)]
        if not keys:
            raise ValueError(f"state_scale: no entry for coordinate {n!r} (keys: {sorted(scale)})")
        s = float(scale[max(keys, key=len)])
        if not (np.isfinite(s) and s > 0):
            raise ValueError(f"state_scale[{max(keys, key=len)!r}]: must be > 0 (got {s})")
        out[i] = s
    return out


def lqr_gain(
    lin: Linearisation,
    state_scale: Mapping[str, float],
    input_scale: Sequence[float],
    extra_q: np.ndarray | None = None,
) -> StateFeedback:
    """The LQR gain on :func:`motor_model_reduction` of ``lin``, Bryson's weights.

    Parameters
    ----------
    lin : Linearisation
        As :func:`motor_model_reduction`.
    state_scale : mapping of str to float
        The acceptable excursion of each coordinate, by name prefix (the longest match
        wins): e.g. ``{"x_Q": 0.1, "vx_Q": 0.3, "eta": 0.05, "lead": 30}`` in the chart's
        units (m, m/s, rad, rad/s, m s). ``Q = diag(1/scale²)``.
    input_scale : sequence of float
        The acceptable excursion of ``U`` (N) and of the three torques (N m):
        ``R = diag(1/scale²)``.
    extra_q : numpy.ndarray, optional
        A symmetric positive semi-definite weight added to ``Q`` on the reduced
        coordinates (e.g. ``Cᵀ C / s²`` for the load's position or velocity, which are
        combinations of the chart's: :func:`load_outputs`). Default: none.

    Returns
    -------
    StateFeedback
        The gain (python-control ``lqr``), its coordinates, the design model's
        closed-loop poles and the weights.
    """
    import control

    A, B, names = motor_model_reduction(lin)
    r = np.asarray(input_scale, dtype=float)
    if r.shape != (B.shape[1],) or not np.all(np.isfinite(r) & (r > 0)):
        raise ValueError(
            f"input_scale: must be {B.shape[1]} numbers > 0 (U in N, torques in N m),"
            f" got {list(input_scale)}"
        )
    Q = np.diag(1.0 / _scales(names, state_scale) ** 2)
    if extra_q is not None:
        Q = Q + np.asarray(extra_q, dtype=float)
    R = np.diag(1.0 / r**2)
    K, _, E = control.lqr(A, B, Q, R)
    return StateFeedback(np.asarray(K), names, np.asarray(E), Q, R)


def load_outputs(lin: Linearisation, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """The load's position and velocity deviations as rows on the coordinates ``names``.

    With ``q = normalize(q* + B η)`` and ``r_L = r_Q - L q``, to first order ``δr_L = δr_Q
    - L B η`` and ``δv_L = δv_Q - L (B ν + q̇*-terms)``; at a hover (``q̇* = 0``) ``δv_L =
    δv_Q - L B ν``. (At a moving trim the rate term of ``q̇*`` is left out.)

    Parameters
    ----------
    lin : Linearisation
        A taut linearisation (its chart's ``q*``, basis and cable length).
    names : sequence of str
        The coordinates the rows are on (:func:`motor_model_reduction`'s).

    Returns
    -------
    C_r, C_v : numpy.ndarray
        (3, len(names)) each: ``δr_L = C_r ξ`` (m), ``δv_L = C_v ξ`` (m/s).
    """
    ch = lin.chart
    if not ch.taut:
        raise ValueError("lin: the load's outputs need a taut linearisation")
    names = list(names)
    idx = {n: i for i, n in enumerate(names)}
    Cr = np.zeros((3, len(names)))
    Cv = np.zeros((3, len(names)))
    for i, ax in enumerate("xyz"):
        Cr[i, idx[f"{ax}_Q"]] = 1.0
        Cv[i, idx[f"v{ax}_Q"]] = 1.0
    for k in range(2):
        Cr[:, idx[f"eta_{k + 1}"]] = -ch.L * ch.B[:, k]
        Cv[:, idx[f"nu_{k + 1}"]] = -ch.L * ch.B[:, k]
    return Cr, Cv


def gain_on_chart(fb: StateFeedback, names: Sequence[str]) -> np.ndarray:
    """``fb``'s gain in the margins' convention (``v = v* + K ξ``) on the coordinates
    ``names`` of another chart (e.g. OS4's); coordinates ``fb`` does not have (the plant's
    motor states) get no feedback.

    Parameters
    ----------
    fb : StateFeedback
        The gain.
    names : sequence of str
        The target chart's coordinate names (``Linearisation.chart.names``).

    Returns
    -------
    numpy.ndarray
        ``K`` of shape (nv, len(names)), ``-fb.K`` on the shared names.

    Raises
    ------
    ValueError
        If a coordinate of ``fb`` is missing from ``names``, or ``names`` has a
        controller state ``fb`` does not (a filter or an observer left on).
    """
    names = list(names)
    missing = [n for n in fb.names if n not in names]
    if missing:
        raise ValueError(f"names: the chart lacks {', '.join(missing)}")
    foreign = [n for n in names if n not in fb.names and not n.startswith(_UNMEASURED)]
    if foreign:
        raise ValueError(f"names: states the gain does not know: {', '.join(foreign)}")
    K = np.zeros((fb.K.shape[0], len(names)))
    for j, n in enumerate(fb.names):
        K[:, names.index(n)] = -fb.K[:, j]
    return K
