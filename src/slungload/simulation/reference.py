"""Reference integrator: scipy ``solve_ivp`` (DOP853) with terminal, directed events.

It flies the same closed loop as :func:`slungload.simulation.kernel.simulate` through
the same compiled functions (plant, controller, guards, reset maps, phase switch);
only the integration and the event location differ: DOP853 at tight tolerances over
each control period, with the active guards as terminal events of direction -1
(positive while a mode holds). It is slow and exists to validate the fast path. No
constraint projection is applied here, so any drift is the integrator's own.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from slungload._checks import is_real
from slungload.config import COMPILED_CONTROLLERS, Mission, MissionError, load_start_error
from slungload.controllers.motor_aware import carry_integral
from slungload.models import layout as ly
from slungload.models.sensors import measure, start_sensors
from slungload.simulation import kernel as kn
from slungload.simulation.mission import FlightResult, build_result, pack, require_mission


class ReferenceSolverError(RuntimeError):
    """scipy's solver could not integrate a step of the reference flight."""


def fly_reference(
    m: Mission,
    model: str = "design",
    rtol: float = 1e-12,
    atol: float = 1e-13,
    plant: Mission | None = None,
) -> FlightResult:
    """Fly mission ``m`` with DOP853; same outputs as :func:`slungload.fly` (``plant``
    as there). ``rtol`` must lie in (0, 1) and ``atol`` be > 0, both finite (a NaN
    tolerance makes the solver's step control never converge). Raises
    :class:`ReferenceSolverError` naming the time if the solver fails."""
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
    T_pull_end = kn.pull_phase_end(Tpull, M)
    fault_pending = P[ly.P_FAULT_ROTOR] > 0 and flags[ly.F_FAULT] == 0
    t_fault = float(P[ly.P_FAULT_T])
    Ttrans = float(M[ly.M_TTRANS])
    dt = S[ly.S_DT]
    ctrans = np.zeros((3, 12))
    t_switch = np.inf
    t_end = np.inf
    u = np.zeros(ly.NU)
    diag = np.empty(ly.ND)
    rec = np.zeros(kn.NE)
    rows: list[np.ndarray] = []
    events: list[np.ndarray] = []
    status = ly.ST_OK

    def context() -> tuple:
        return (t_switch, cpull, Tpull, ctrans, Ttrans, P, Pc, Gn, M, S, W)

    def log(t: float) -> None:
        row = np.full((1, kn.NLOG), np.nan)
        kn.log_state(row, 0, t, x, flags, u, ctx)
        rows.append(row[0])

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
    if flags[ly.F_PHASE] == 1:
        t_switch = 0.0
        ctrans, t_end = kn.begin_transport(t, t_switch, x, flags, M, rec)
    ctx = context()
    sensor_buf = start_sensors(x, S)
    kn.controller(t, measure(x, sensor_buf, 0, S), flags, ctx, u, diag)
    log(t)
    done = False
    while not done:
        t_tick = (tick + 1) * dt
        while t < t_tick - 1e-13 and not done:
            if fault_pending and t >= t_fault - 1e-12:
                fault_pending = False
                flags[ly.F_FAULT] = 1
                rec[:] = 0.0
                rec[kn.E_T] = t
                rec[kn.E_KIND] = ly.EV_FAULT
                events.append(rec.copy())
            t_stop = t_tick
            if flags[ly.F_PHASE] == 0 and T_pull_end < t_stop:
                t_stop = T_pull_end
            t_stop = min(t_stop, t_end, S[ly.S_TMAX])
            if fault_pending:
                t_stop = min(t_stop, t_fault)
            g0 = kn.guards(t, x, flags, u, ctx)
            kind = kn.immediate_event(x, flags, g0)
            if kind == 0:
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
            if kind == 0:
                kind = kn.switch_closes_cable(t, x, flags, T_pull_end, P, S)
            if kind != 0:
                log(t)
                kn.apply_event(kind, x, flags, P, S, rec)
                rec[kn.E_T] = t
                rec[kn.E_KIND] = kind
                events.append(rec.copy())
                n_chat = int(S[ly.S_CHAT_N])
                if kn.crashes(kind, rec, S):
                    status = ly.ST_CRASHED
                    done = True
                elif len(events) > n_chat and t - events[-1 - n_chat][kn.E_T] < S[ly.S_CHAT_W]:
                    status = ly.ST_CHATTER
                    done = True
                if kind == ly.EV_TAUT and flags[ly.F_PHASE] == 0:
                    t_switch = t
                    ctx = context()
                log(t)
            if flags[ly.F_PHASE] == 0 and (t_switch <= t or t >= T_pull_end - 1e-12):
                t_switch = min(t_switch, t)
                log(t)
                ctrans, t_end = kn.begin_transport(t, t_switch, x, flags, M, rec)
                carry_integral(x, Gn, Pc)
                ctx = context()
                events.append(rec.copy())
                log(t)
            if t >= t_end - 1e-12 or t >= S[ly.S_TMAX] - 1e-12:
                done = True
            if kn.is_bad(x, S[ly.S_DIVLIM]):
                status = ly.ST_DIVERGED
                done = True
        if done:
            break
        tick += 1
        kn.controller(t, measure(x, sensor_buf, tick, S), flags, ctx, u, diag)
        log(t)
    if rows[-1][kn.L_T] != t or status != ly.ST_OK:
        log(t)
    ev = np.array(events) if events else np.zeros((0, kn.NE))
    return build_result(m, model, a, status, np.array(rows), ev, t, ctrans, t_switch)
