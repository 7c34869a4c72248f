"""Reference integrator: scipy ``solve_ivp`` (DOP853) with terminal, directed events.

It flies the same closed loop as :func:`slungload.simulation.kernel.simulate` through
the same compiled functions: the plant, the controller, the guards, and the hybrid
step's decisions (:func:`~slungload.simulation.kernel.fault_onset`,
:func:`~slungload.simulation.kernel.next_stop`,
:func:`~slungload.simulation.kernel.resolve_step`: reset maps, event records, chatter,
a full event buffer, the phase switch, the end and divergence), on the kernel's run
state, log and event buffers. Only the advance differs: DOP853 at tight tolerances to
the next stop, with the active guards as terminal events of direction -1 (positive
while a mode holds), where the kernel takes RK4 steps and locates crossings by the
Illinois method. It is slow and exists to validate the fast path. No constraint
projection is applied here, so any drift is the integrator's own.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from slungload._checks import is_real
from slungload.config import COMPILED_CONTROLLERS, Mission, MissionError, load_start_error
from slungload.models import layout as ly
from slungload.models.sensors import measure, start_sensors
from slungload.simulation import kernel as kn
from slungload.simulation.mission import (
    FlightResult,
    build_result,
    new_log,
    pack,
    require_mission,
)


class ReferenceSolverError(RuntimeError):
    """scipy's solver could not integrate a step of the reference flight."""


def fly_reference(
    m: Mission,
    model: str = "design",
    rtol: float = 1e-12,
    atol: float = 1e-13,
    plant: Mission | None = None,
) -> FlightResult:
    """Fly mission ``m`` with DOP853; same outputs as :func:`slungload.fly`.

    Parameters
    ----------
    m : Mission
        The mission to fly.
    model : {"design", "os4", "slow"}, optional
        Plant model (as in :func:`slungload.fly`). Default: ``"design"``.
    rtol : float, optional
        The solver's relative tolerance (dimensionless); must lie in (0, 1) and be finite
        (a NaN tolerance makes the solver's step control never converge). Default: 1e-12.
    atol : float, optional
        The solver's absolute tolerance (in the state's SI units); must be > 0 and finite.
        Default: 1e-13.
    plant : Mission or None, optional
        The plant's mission, as in :func:`slungload.fly`. Default: None (``m``).

    Returns
    -------
    FlightResult
        The same outputs as :func:`slungload.fly` (times in s, log in SI units).

    Raises
    ------
    ValueError
        If ``rtol`` or ``atol`` is out of its range.
    ReferenceSolverError
        Naming the time (s), if the solver fails.
    """
    for name, value, high in (("rtol", rtol, 1.0), ("atol", atol, math.inf)):
        if not is_real(value):
            raise TypeError(f"{name}: must be a number (got {value!r})")
        if not (0.0 < value < high and math.isfinite(value)):
            rng = "(0, 1)" if high == 1.0 else "> 0 and finite"
            raise ValueError(f"{name}: must be {rng} (got {value!r})")
    require_mission(m, "m")
    require_mission(plant, "plant", optional=True)
    if msg := load_start_error(plant or m):
        raise MissionError(msg)
    if m.controller.name not in COMPILED_CONTROLLERS:
        raise ValueError(
            f"controller.name: fly_reference integrates the compiled controllers only"
            f" (got {m.controller.name!r}; fly it with slungload.fly or fly_with)"
        )
    a = pack(m, model, plant)
    x = a["x0"].copy()
    flags = a["flags0"].copy()
    cpull, Tpull = a["cpull"], float(a["Tpull"])
    P, Pc, Gn, M, S, W = a["P"], a["Pc"], a["Gn"], a["M"], a["S"], a["W"]
    stat = kn.mission_arrays(cpull, Tpull, P, Pc, Gn, M, S, W)
    T_pull_end = kn.pull_phase_end(Tpull, M)
    t_fault = float(P[ly.P_FAULT_T])
    dt = S[ly.S_DT]
    u = np.zeros(ly.NU)
    diag = np.empty(ly.ND)
    log = new_log(m)
    events = np.zeros((kn.MAX_EVENTS, kn.NE))
    # the kernel's run state (transport start and end, the fault to come) and scratch
    wk = kn.workspace()
    kn.start_run(x, flags, P, M, wk)
    run = wk[kn.W_RUN]
    rec = wk[kn.W_REC]
    fault_pending = run[kn.RUN_FAULT] != 0.0

    def context() -> tuple:
        return kn.python_context(stat, wk)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        dx = np.empty_like(y)
        kn.deriv(t, y, flags, u, ctx, dx, diag)
        return dx

    def make_event(i: int):
        def ev(t: float, y: np.ndarray) -> float:
            return float(kn.guards(t, y, flags, u, ctx)[i])

        ev.terminal = True
        ev.direction = -1
        return ev

    t = 0.0
    tick = 0
    row = 0
    nev = 0
    status = ly.ST_OK
    ctx = context()
    sensor_buf = start_sensors(x, S)
    kn.controller(t, measure(x, sensor_buf, 0, S), flags, ctx, u, diag)
    row = kn.log_state(log, row, t, x, flags, u, ctx)
    done = False
    while not done:
        t_tick = (tick + 1) * dt
        while t < t_tick - 1e-13 and not done:
            if fault_pending and t >= t_fault - 1e-12:
                fault_pending = False
                nev = kn.fault_onset(t, flags, rec, events, nev)
            t_stop = kn.next_stop(
                t_tick, flags, T_pull_end, run[kn.RUN_TEND], S, fault_pending, t_fault
            )
            ctx = context()
            g0 = kn.guards(t, x, flags, u, ctx)
            kind = kn.immediate_event(x, flags, g0)
            if kind == 0:  # the advance: DOP853 to the stop or the first crossing
                active = [i for i in range(kn.N_GUARDS) if np.isfinite(g0[i])]
                sol = solve_ivp(
                    f,
                    (t, t_stop),
                    x,
                    method="DOP853",
                    rtol=rtol,
                    atol=atol,
                    events=[make_event(i) for i in active],
                )
                if sol.status == -1:  # the solver gave up: never report this flight ok
                    raise ReferenceSolverError(
                        f"fly_reference: DOP853 failed at t = {float(sol.t[-1]):.6f} s "
                        f"(step from t = {t:.6f} s): {sol.message}"
                    )
                hit = [(te[0], j) for j, te in enumerate(sol.t_events) if len(te)]
                if sol.status == 1 and hit:
                    te, j = min(hit)
                    x = np.array(sol.y_events[j][0])
                    t = float(te)
                    kind = kn.guard_kind(active[j])
                else:
                    x = np.array(sol.y[:, -1])
                    t = t_stop
            # (no projection: any drift is the integrator's own)
            row, nev, status, done = kn.resolve_step(
                kind, t, x, flags, u, stat, log, events, wk, T_pull_end, False, row, nev
            )
            ctx = context()
        if done:
            break
        tick += 1
        kn.controller(t, measure(x, sensor_buf, tick, S), flags, ctx, u, diag)
        if row >= log.shape[0]:  # as the kernel's loop: no room left for this period
            status = ly.ST_LOGFULL
            break
        row = kn.log_state(log, row, t, x, flags, u, ctx)
    if log[row - 1, kn.L_T] != t or status != ly.ST_OK:
        row = kn.log_state(log, row, t, x, flags, u, context())
    n = min(row, log.shape[0])
    ev = events[: min(nev, kn.MAX_EVENTS)]
    return build_result(
        m, model, a, status, log[:n], ev, t, wk[kn.W_CTRANS].copy(), run[kn.RUN_TSWITCH]
    )
