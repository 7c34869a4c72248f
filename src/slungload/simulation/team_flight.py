"""A team's whole flight in one compiled call (issue 20, docs/team.md): the hybrid loop
of :func:`slungload.simulation.team_reference.fly_team_reference` with the cooperative
controller, its load cells and its vehicles' layer inside it.

It flies point-mass vehicles (the slow model) and design-model quadrotors (with a rotor
fault, in the wind); OS4's motor-aware layer is still Python, so an OS4 team flies the
loop held from Python (``method="rk4"``). Each period, as that loop:

1. the load cells read each cable's tension (the plant's, in the modes the forces held
   over the period that ended keep) until the raise begins;
2. the controller (:func:`slungload.controllers.cooperative.cooperative_step`) and, on
   quadrotors, the attitude layer (:func:`slungload.controllers.team_law.attitude_layer`)
   give the held input; a degraded rotor turns at ``ω √(1 - loss)`` from its fault on;
3. the mission stops as ``"ok"`` after the transport and its hold, or ``"no-liftoff"``
   when the take-up has not lifted the load within ``take_up_limit``;
4. the modes at the period's start (``team_kernel.contact_modes_core``), RK4 to the
   period's end or the first guard (``team_kernel.rk4_advance``), the projection onto
   the constraints, and at a guard the mode switch or the simultaneous impulse
   (:func:`slungload.models.team_contact.impulse_core`);
5. the stops: diverged, crashed, chattering, and a full log.

The same compiled functions serve both paths, so they differ only in who runs the loop;
tests/test_team_kernel.py checks that they fly the same flight.
"""

from __future__ import annotations

import numba
import numpy as np

from slungload._jit import njit_noalloc
from slungload.controllers.cooperative import S_SEEN, S_T_RAISE, S_T_SWITCH, cooperative_step
from slungload.controllers.team_law import attitude_layer
from slungload.models.team_contact import (
    cable_terms_into,
    impulse_core,
    project_core,
    split_state_into,
)
from slungload.models.team_vehicles import VEH_DESIGN
from slungload.simulation.team_kernel import (
    ADV_BAD,
    contact_modes_core,
    external_forces,
    load_cells,
    rk4_advance,
)

#: the flight's outcomes
(
    FL_RUNNING, FL_OK, FL_NO_LIFTOFF, FL_BAD_INPUT, FL_DIVERGED, FL_CRASHED, FL_CHATTER,
    FL_LOGFULL,
) = range(8)  # fmt: skip
#: event kinds
EV_TAUT, EV_SLACK, EV_LIFTOFF, EV_LANDING = 0, 1, 2, 3
EVENT_NAMES = ("taut", "slack", "liftoff", "landing")


@njit_noalloc
def _log_row(tlog, ylog, ulog, mlog, row, t, y, u, taut, ground):
    """Row ``row`` of the flight's log: the time, the state, the held input and the
    modes (each cable taut, then the load on the surface)."""
    n, ni = u.shape[0], u.shape[1]
    tlog[row] = t
    for j in range(y.shape[0]):
        ylog[row, j] = y[j]
    for i in range(n):
        for j in range(ni):
            ulog[row, i * ni + j] = u[i, j]
        mlog[row, i] = taut[i]
    mlog[row, n] = ground


@numba.njit(cache=True)
def fly_team_compiled(
    y0, c, resting, ctl, layer, fault, timing, tlog, ylog, ulog, mlog, events, out_int
):
    """The flight (module doc). ``ctl = (sc, sv, pull_c, trans_c, par, pv)``: the
    controller's state (updated in place) and parameters; ``layer = (P, k, kE, C, yaw)``
    of the attitude layer (design model; ignored on point masses); ``fault = (vehicle,
    rotor index 0-3 or -1, speed scale, time)``; ``timing = (t_end, dt, h, event_tol,
    chatter_window, max_events, t_pull + take_up_limit, transport + hold)``. Writes the
    rows (``tlog``, ``ylog``, ``ulog``, ``mlog``: each cable taut, then the load on the
    surface) and the events (``events``: time, kind, index); ``out_int`` gets the number
    of rows, of events and the outcome. Returns the time the flight stopped."""
    sc, sv, pull_c, trans_c, par, pv, cw = ctl
    P_c, k_att, kE_att, C_att, yaw = layer
    f_veh, f_rot, f_scale, f_time = fault
    t_end, dt, h, ev_tol, window, max_events, t_lift_limit, t_after = timing
    kind, mQ, mL, L, z_s = c[0], c[2], c[3], c[4], c[6]
    ws, g_ = c[13], c[5]
    mu_w = c[12] if c[7] else 0.0
    n = mQ.shape[0]
    ni = 4 if kind == VEH_DESIGN else 3
    my = y0.shape[0]
    R = tlog.shape[0]
    E = events.shape[0]
    y = y0.copy()
    yn = np.empty(my)
    taut = np.zeros(n, np.bool_)
    tn = np.empty(n, np.bool_)
    ground = True
    u = np.zeros((n, ni))  # (held over the period, and read by the cells at the next)
    cells = np.zeros(n)
    Fq = np.empty((n, 3))
    FQ = np.empty((n, 3))
    DL = np.zeros(3)
    own = np.empty(my - 6 * n - 6)
    quiet = np.zeros(n + 1, np.bool_)
    jerked_t = -1.0
    jerked = np.zeros(n, np.bool_)
    recent = np.empty(int(max_events) + 2)
    n_recent = 0
    vp = np.empty(3 * (n + 1))
    Jc = np.zeros(n)
    hold = np.zeros(n + 1, np.bool_)
    lam0 = np.zeros(2 * n + 1)
    rQ, vQ = np.empty((n, 3)), np.empty((n, 3))
    rL, vL = np.empty(3), np.empty(3)
    q, w, d, ddot = np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n)
    at = np.empty(n, np.bool_)
    before = np.empty(n, np.bool_)
    vQ0 = np.empty((n, 3))
    pr, pv_ = np.empty(3 * (n + 1)), np.empty(3 * (n + 1))
    nrow, nev = 1, 0
    tlog[0] = 0.0
    ylog[0] = y
    status = FL_RUNNING
    t = 0.0
    t_next = 0.0
    first = True
    while t < t_end - 1e-12:
        if nrow + 3 > R or nev + 2 * n + 4 > E:
            status = FL_LOGFULL
            break
        if t >= t_next - 1e-12:  # a new period: sample the inputs and hold them over it
            t_next = min(t_end, (np.floor(t / dt + 1e-9) + 1.0) * dt)
            if np.isnan(sc[S_T_RAISE]) and not first:  # the load cells, until the raise
                load_cells(t, y, u, c, cells, FQ, own)
            cooperative_step(t, y, True, cells, sc, sv, pull_c, trans_c, par, pv, Fq, cw)
            if kind == VEH_DESIGN:
                attitude_layer(Fq, y, P_c, k_att, kE_att, C_att, yaw, u)
                if f_rot >= 0 and t >= f_time:
                    u[f_veh, f_rot] *= f_scale
            else:
                u[:] = Fq
            quiet[:] = False
            if first:  # (the first row's input and modes come with the first period)
                _log_row(tlog, ylog, ulog, mlog, 0, t, y, u, taut, ground)
                first = False
            ts = sc[S_T_SWITCH]
            if np.isnan(ts):
                if t > t_lift_limit:
                    status = FL_NO_LIFTOFF
                    break
            elif t >= ts + t_after - 1e-9:
                status = FL_OK
                break
        bad = False
        for i in range(n):
            for j in range(ni):
                bad = bad or not np.isfinite(u[i, j])
        if bad:
            status = FL_BAD_INPUT
            break
        # the modes the forces keep at the period's start (or after a stop)
        external_forces(t, y, u, c, FQ, DL, own)
        split_state_into(y, rQ, vQ, rL, vL)
        gn = contact_modes_core(FQ, DL, mu_w, mQ, mL, L, g_, z_s, rQ, vQ, rL, vL, taut, ground,
                                tn, ws)  # fmt: skip
        for i in range(n):
            if tn[i] != taut[i]:
                events[nev, 0], events[nev, 2] = t, i
                events[nev, 1] = EV_TAUT if tn[i] else EV_SLACK
                nev += 1
                if not tn[i] and jerked_t == t and jerked[i]:
                    quiet[i] = True  # jerked taut and left at once: a grazing contact
        if gn != ground:
            events[nev, 0], events[nev, 1], events[nev, 2] = t, EV_LANDING if gn else EV_LIFTOFF, -1
            nev += 1
        taut[:] = tn
        ground = gn
        te, outcome, k = rk4_advance(t, t_next, h, y, u, taut, ground, quiet, c, ev_tol, yn)
        if outcome == ADV_BAD:
            y[:] = yn
            t = te
            status = FL_DIVERGED
            break
        t = te
        y[:] = yn
        if taut.any() or ground:  # back on the constraints (the integrator's drift)
            for j in range(3 * n):
                pr[j], pv_[j] = y[j], y[3 * n + j]
            for kk in range(3):
                pr[3 * n + kk], pv_[3 * n + kk] = y[6 * n + kk], y[6 * n + 3 + kk]
            project_core(pr, pv_, mQ, mL, L, taut, ground, z_s, ws)
            for j in range(3 * n):
                y[j], y[3 * n + j] = pr[j], pv_[j]
            for kk in range(3):
                y[6 * n + kk], y[6 * n + 3 + kk] = pr[3 * n + kk], pv_[3 * n + kk]
        _log_row(tlog, ylog, ulog, mlog, nrow, t, y, u, taut, ground)
        nrow += 1
        crashed = False
        for i in range(n):
            crashed = crashed or y[3 * i + 2] < z_s
        if crashed:
            status = FL_CRASHED
            break
        if k < 0:
            continue
        if k < n and taut[k]:
            taut[k] = False
            events[nev, 0], events[nev, 1], events[nev, 2] = t, EV_SLACK, k
            nev += 1
        elif k == n and ground:
            ground = False
            events[nev, 0], events[nev, 1], events[nev, 2] = t, EV_LIFTOFF, -1
            nev += 1
        else:
            before[:] = taut
            if k < n:
                taut[k] = True
            else:
                events[nev, 0], events[nev, 1], events[nev, 2] = t, EV_LANDING, -1
                nev += 1
                y[6 * n + 2] = z_s
                ground = True
            split_state_into(y, rQ, vQ0, rL, vL)
            cable_terms_into(rQ, vQ0, rL, vL, q, w, d, ddot)
            for i in range(n):
                at[i] = taut[i] or d[i] >= L[i] - 1e-9
            impulse_core(vQ0, vL, q, at, mQ, mL, ground, np.zeros(n, np.bool_), resting, vp,
                         Jc, hold, lam0)  # fmt: skip
            scale = 1.0 + np.abs(vQ0).max() + np.abs(vL).max()
            # a cable at its length stays taut if it took an impulse or does not separate;
            # one the jerk leaves shortening goes slack at once
            for i in range(n):
                dd = 0.0
                for kk in range(3):
                    dd += (vp[3 * i + kk] - vp[3 * n + kk]) * q[i, kk]
                taut[i] = at[i] and (Jc[i] > 0.0 or dd >= -1e-9 * scale)
            for i in range(n):
                if taut[i] != before[i]:
                    events[nev, 0], events[nev, 1] = t, EV_TAUT if taut[i] else EV_SLACK
                    events[nev, 2] = i
                    nev += 1
            jerked_t = t
            for i in range(n):
                jerked[i] = taut[i] and not before[i]
            if k < n and not taut[k]:
                quiet[k] = True  # its length reached at a standstill and left at once
            y[3 * n : 6 * n] = vp[: 3 * n]
            y[6 * n + 3 : 6 * n + 6] = vp[3 * n :]
            if ground and not hold[0] and vp[3 * n + 2] > 0.0:
                ground = False  # the jerk threw the load up
                events[nev, 0], events[nev, 1], events[nev, 2] = t, EV_LIFTOFF, -1
                nev += 1
            _log_row(tlog, ylog, ulog, mlog, nrow, t, y, u, taut, ground)
            nrow += 1
        # the chatter window: more stops on a guard than max_events within it
        j = 0
        for i in range(n_recent):
            if recent[i] > t - window:
                recent[j] = recent[i]
                j += 1
        recent[j] = t
        n_recent = j + 1
        if n_recent > max_events:
            status = FL_CHATTER
            break
    if status == FL_RUNNING:
        status = FL_OK
    out_int[0], out_int[1], out_int[2], out_int[3] = nrow, nev, status, n_recent
    return t


def fly_setup_compiled(setup, t_end: float):
    """Fly a team's mission (``simulation.team_mission.team_setup``) by
    :func:`fly_team_compiled` to ``t_end`` (s) at most, as a
    :class:`~slungload.simulation.team_reference.TeamFlight`; the setup's controller
    holds its final state afterwards, as after the loop held from Python.

    Parameters
    ----------
    setup : TeamSetup
        Point masses or design-model quadrotors.
    t_end : float
        The mission's longest time (s).

    Returns
    -------
    TeamFlight
        Its rows and events.

    Raises
    ------
    ValueError
        On OS4 (its motor-aware layer is Python: ``method="rk4"``), or with a controller
        already flown.
    """
    from slungload.models import layout as ly
    from slungload.models.team_vehicles import VEH_POINT
    from slungload.simulation.team_reference import (
        MAX_PERIODS,
        TeamFlight,
        flight_context,
        start_error,
    )

    if setup.model not in ("design", "slow"):
        raise ValueError(
            f"model: the compiled team flight flies 'design' and 'slow' (got {setup.model!r});"
            " OS4 flies method='rk4'"
        )
    ctrl, m, team, wind = setup.controller, setup.mission, setup.team, setup.wind
    if ctrl.sc[S_SEEN]:
        raise ValueError("controller: already flown (a fresh team_setup is needed)")
    n = team.n
    kind = VEH_DESIGN if setup.model == "design" else VEH_POINT
    n_own = setup.vehicles.n_states(n)
    if msg := start_error(team, setup.y0, np.zeros(n, bool), True, n_own):
        raise ValueError(msg)
    integ = m.integration
    dt = integ.control_period
    if t_end / dt > MAX_PERIODS:
        raise ValueError(f"t_end / dt: at most {MAX_PERIODS:,} periods (got {t_end / dt:,.0f})")
    c = flight_context(team, setup.vehicles, wind)
    if setup.layer is not None:
        k, kE, C = setup.layer.gains
        layer = (setup.layer.P, float(k), float(kE), float(C), float(setup.layer.yaw))
    else:
        layer = (np.zeros(ly.NP), 0.0, 0.0, 0.0, 0.0)
    if setup.fault is not None:
        veh, rotor, loss, when = setup.fault
        fault = (int(veh), int(rotor) - 1, float(np.sqrt(1.0 - loss)), float(when))
    else:
        fault = (0, -1, 1.0, np.inf)
    timing = (
        float(t_end), float(dt), float(dt / integ.substeps), float(integ.event_time_tolerance),
        float(integ.chatter_window), float(integ.chatter_max_events),
        float(m.pull.duration + m.team.take_up_limit),
        float(m.transport.duration + m.transport.hold),
    )  # fmt: skip
    periods = int(np.ceil(t_end / dt)) + 2
    ev_cap = 8192 + periods // 4
    rows = periods + 2 * ev_cap + 4
    ni = 4 if kind == VEH_DESIGN else 3
    tlog, ylog = np.empty(rows), np.empty((rows, setup.y0.size))
    ulog, mlog = np.empty((rows, n * ni)), np.zeros((rows, n + 1), np.bool_)
    events = np.empty((ev_cap, 3))
    out = np.zeros(4, np.int64)
    ctl = (ctrl.sc, ctrl.sv, ctrl.pull_c, ctrl.trans_c, ctrl.par, ctrl.pv, ctrl.cw)
    ctrl.tension_reading = np.zeros(n)  # (the load cells: read from the first period)
    t = fly_team_compiled(
        np.ascontiguousarray(setup.y0, float), c, float(team.resting_speed), ctl, layer,
        fault, timing, tlog, ylog, ulog, mlog, events, out,
    )  # fmt: skip
    nrow, nev, status, n_recent = (int(v) for v in out)
    codes = mlog[:nrow] @ (1 << np.arange(n + 1))  # (each row's modes as one number)
    kinds = {int(k): (tuple(bool(k >> i & 1) for i in range(n)), bool(k >> n & 1))
             for k in np.unique(codes)}  # fmt: skip
    f = TeamFlight(
        t=tlog[:nrow].tolist(), y=list(ylog[:nrow]),
        events=[(float(e[0]), EVENT_NAMES[int(e[1])], int(e[2])) for e in events[:nev]],
        u=list(ulog[:nrow].reshape(nrow, n, ni)), modes=[kinds[k] for k in codes.tolist()],
    )  # fmt: skip
    y = ylog[nrow - 1]
    taut = mlog[nrow - 1, :n].tolist()
    ground = bool(mlog[nrow - 1, n])
    rL = y[6 * n : 6 * n + 3]
    if status == FL_NO_LIFTOFF:
        f.status, f.message = (
            "no-liftoff",
            (
                f"the take-up did not lift the load within team.take_up_limit ="
                f" {m.team.take_up_limit:g} s (t = {t:.3f} s)"
            ),
        )
    elif status in (FL_BAD_INPUT, FL_DIVERGED):
        f.status, f.message = (
            "diverged",
            (
                f"the state or the vehicles' forces are not finite within the period from"
                f" t = {t:.6f} s; cables taut {taut}, load on the surface {ground};"
                f" r_L = {rL}, r_Q = {y[: 3 * n].tolist()}"
            ),
        )
    elif status == FL_CRASHED:
        low = int(np.flatnonzero(y[2 : 3 * n : 3] < team.z_surface)[0])
        f.status, f.message = (
            "crashed",
            (
                f"vehicle {low} went below the surface (z = {team.z_surface:g} m) at"
                f" t = {t:.6f} s: r_Q = {y[3 * low : 3 * low + 3]}; cables taut {taut}"
            ),
        )
    elif status == FL_CHATTER:
        f.status, f.message = (
            "chattering",
            (f"{n_recent} stops on a guard within {integ.chatter_window:g} s at t = {t:.6f} s"),
        )
    elif status == FL_LOGFULL:
        f.status, f.message = (
            "log-full",
            (
                f"the compiled flight's log ({rows} rows, {ev_cap} events) filled at t = {t:.6f} s;"
                " fly it with method='rk4'"
            ),
        )
    return f
