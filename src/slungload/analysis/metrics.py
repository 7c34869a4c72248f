"""Figures of merit of a run (the ``metrics.json`` of ``slungload run``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from slungload.controllers.compiled import CONTROLLER_IDS, CONTROLLERS
from slungload.controllers.conditions import eq28_cable_direction, eq41_attitude, eq51_load
from slungload.models import layout as ly

if TYPE_CHECKING:
    from slungload.simulation.mission import FlightResult


def _nanmax(a: np.ndarray) -> float | None:
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else None


def _rms(a: np.ndarray) -> float | None:
    a = a[np.isfinite(a)]
    return float(np.sqrt(np.mean(a**2))) if a.size else None


def tracking_errors(ts: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Norms of the quadrotor and load tracking errors (m), NaN where no reference.

    Parameters
    ----------
    ts : dict of str to numpy.ndarray
        The time series of :meth:`FlightResult.timeseries` (positions and references, m).

    Returns
    -------
    quad_error : numpy.ndarray
        ``|r_Q - r_Q^d|`` at each time (m), NaN where there is no reference.
    load_error : numpy.ndarray
        ``|r_L - r_L^d|`` at each time (m), NaN where there is no reference.
    """
    eq = np.sqrt(sum((ts[f"{a}_Q"] - ts[f"{a}_Qd"]) ** 2 for a in "xyz"))
    el = np.sqrt(sum((ts[f"{a}_L"] - ts[f"{a}_Ld"]) ** 2 for a in "xyz"))
    return eq, el


def short_status(metrics: Mapping[str, Any]) -> str:
    """The status word of ``metrics["status"]`` (``"ok"``, ``"crashed"``, ...).

    The failure report that :func:`compute_metrics` appends after a colon is left out.

    Parameters
    ----------
    metrics : Mapping
        The metrics of :func:`compute_metrics`.

    Returns
    -------
    str
        The status word, ``"?"`` if there is none.
    """
    return str(metrics.get("status", "?")).partition(":")[0]


def time_at_limit(t: np.ndarray, w: np.ndarray, w_max: float, w_min: float) -> float:
    """Longest stretch (s) over which some rotor speed sits at a speed limit.

    A speed is at a limit within a relative 1e-9.

    Parameters
    ----------
    t : numpy.ndarray
        The times (s).
    w : numpy.ndarray
        Rotor speeds (rad/s), one row per time of ``t``.
    w_max : float
        The upper rotor speed limit (rad/s).
    w_min : float
        The lower rotor speed limit (rad/s).

    Returns
    -------
    float
        The longest time at a limit (s).
    """
    at = np.any((w >= w_max * (1 - 1e-9)) | (w <= w_min * (1 + 1e-9)), axis=1)
    longest = 0.0
    start = None
    for i, flag in enumerate(at):
        if flag and start is None:
            start = t[i]
        if start is not None and (not flag or i == len(at) - 1):
            longest = max(longest, t[i] - start)
            start = None
    return float(longest)


#: after the transients: the second half of a hold at the target of at least this (s)...
STEADY_MIN_HOLD_S = 4.0
#: ... else the flight's last this many seconds (the 11th-order path has all but stopped)
STEADY_TAIL_S = 2.0
#: a flight that ends ok still oscillates when, after the transients, the quadrotor moves
#: more than this (m) about its mean, its tilt swings more than this (deg), or a rotor's
#: speed swings more than this (rad/s) about its mean
OSCILLATION_LIMITS = {"position_m": 1e-3, "tilt_deg": 0.5, "rotor_rad_s": 2.0}
#: the load has settled at the target once its error stays within this (m)
SETTLE_TOLERANCE_M = 0.01


def steady_window(t: np.ndarray, t_arrive: float | None, hold: float) -> tuple[float, float]:
    """The time window (s) "after the transients" of a flight sampled at ``t``.

    It is the second half of the hold at the target if the flight held ``hold >=``
    :data:`STEADY_MIN_HOLD_S` after arriving at ``t_arrive``, else its last
    :data:`STEADY_TAIL_S`.

    Parameters
    ----------
    t : numpy.ndarray
        The flight's sample times (s).
    t_arrive : float or None
        When the flight arrived at the target (s), None if it did not.
    hold : float
        The hold at the target (s).

    Returns
    -------
    tuple of (float, float)
        The window's start and end (s).
    """
    t_end = float(t[-1])
    if t_arrive is not None and hold >= STEADY_MIN_HOLD_S and t_end >= t_arrive + hold - 1e-9:
        return t_arrive + 0.5 * hold, t_end
    return max(float(t[0]), t_end - STEADY_TAIL_S), t_end


def residual_oscillation(
    t: np.ndarray, r: np.ndarray, tilt: np.ndarray, w: np.ndarray, window: tuple[float, float]
) -> dict[str, Any]:
    """How much the vehicle still moves over ``window`` (s).

    Each signal is taken less its quadratic fit there: the largest distance (m) of the
    positions ``r``, the tilt's half range (deg), and the largest half range of one rotor's
    speed (rad/s), and whether any exceeds :data:`OSCILLATION_LIMITS`.

    Parameters
    ----------
    t : numpy.ndarray
        The sample times (s).
    r : numpy.ndarray
        Positions (m), shape (N, 3), relative to the reference, NaN where there is none.
    tilt : numpy.ndarray
        The tilt (rad), shape (N,).
    w : numpy.ndarray
        The rotor speeds (rad/s), shape (N, 4).
    window : tuple of (float, float)
        The window's start and end (s).

    Returns
    -------
    dict
        ``window_s`` (s), ``quad_position_amplitude_m`` (m), ``tilt_amplitude_deg`` (deg),
        ``rotor_speed_amplitude_rad_s`` (rad/s) and ``oscillating``; None each but the window
        with fewer than two samples in it.
    """
    sel = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12) & np.all(np.isfinite(r), axis=1)
    if sel.sum() < 2:
        return {"window_s": list(window), "quad_position_amplitude_m": None,
                "tilt_amplitude_deg": None, "rotor_speed_amplitude_rad_s": None,
                "oscillating": None}  # fmt: skip
    ts_ = t[sel]
    # each signal less its quadratic fit over the window: a slow convergence (the load
    # still closing the last millimetres) is no oscillation; a swing of 1 Hz or faster
    # over the window's 2 s or more is left whole
    s_ = (ts_ - ts_[0]) / max(ts_[-1] - ts_[0], 1e-12)
    basis = np.column_stack([np.ones_like(s_), s_, s_ * s_])

    def detrend(y: np.ndarray) -> np.ndarray:
        coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
        return y - basis @ coef

    pos = float(np.max(np.linalg.norm(detrend(r[sel]), axis=1)))
    tl = detrend(np.degrees(tilt[sel]))
    tilt_amp = float(0.5 * (tl.max() - tl.min()))
    ws = detrend(w[sel])
    rotor = float(np.max(0.5 * (ws.max(axis=0) - ws.min(axis=0))))
    lim = OSCILLATION_LIMITS
    osc = pos > lim["position_m"] or tilt_amp > lim["tilt_deg"] or rotor > lim["rotor_rad_s"]
    return {
        "window_s": [float(window[0]), float(window[1])],
        "quad_position_amplitude_m": pos,
        "tilt_amplitude_deg": tilt_amp,
        "rotor_speed_amplitude_rad_s": rotor,
        "oscillating": bool(osc),
    }


def settling_time(
    t: np.ndarray, err: np.ndarray, t_arrive: float | None, tol: float = SETTLE_TOLERANCE_M
) -> float | None:
    """Time (s) after ``t_arrive`` from which the load error stays within ``tol``.

    The error must stay within ``tol`` to the end of the flight: 0 if it already is at
    arrival, None if the flight ends before arriving or outside the band.

    Parameters
    ----------
    t : numpy.ndarray
        The sample times (s).
    err : numpy.ndarray
        The load error (m) at each time.
    t_arrive : float or None
        The path's end (s), None if the transport never began.
    tol : float, optional
        The band (m). Default: :data:`SETTLE_TOLERANCE_M` (0.01 m).

    Returns
    -------
    float or None
        The settling time (s) after ``t_arrive``, or None.
    """
    if t_arrive is None or t[-1] < t_arrive - 1e-9:
        return None
    after = t >= t_arrive - 1e-9
    e = err[after]
    ta = t[after]
    if not e.size or not np.isfinite(e[-1]) or e[-1] > tol:
        return None
    out = np.nonzero(~(e <= tol))[0]  # NaN counts as outside
    if not out.size:
        return 0.0
    return float(ta[out[-1] + 1] - t_arrive)


def pickup(
    t: np.ndarray, on_ground: np.ndarray, height: np.ndarray | None = None
) -> dict[str, Any]:
    """The pick-up from the load's contact flag over time.

    The log has a row just before and just after each event. The result has
    ``liftoff_t_s``, when the load left the surface for the last time (None if it never
    left, or is on it at the end), ``hops_before_liftoff``, how often it left and came back
    down before that, and, given the load's ``height`` above the surface (m),
    ``highest_hop_m``, how high the highest of those hops went (the logged samples' maximum;
    0 without hops).

    Parameters
    ----------
    t : numpy.ndarray
        The sample times (s).
    on_ground : numpy.ndarray
        The load's contact flag at each time (nonzero: on the surface).
    height : numpy.ndarray or None, optional
        The load's height above the surface (m) at each time. Default: None (no
        ``highest_hop_m``).

    Returns
    -------
    dict
        ``liftoff_t_s`` (s or None), ``hops_before_liftoff`` and, given ``height``,
        ``highest_hop_m`` (m).
    """
    g = np.asarray(on_ground) != 0
    leaves = np.nonzero(g[:-1] & ~g[1:])[0] + 1
    final = not (not leaves.size or g[-1])
    out: dict[str, Any] = {
        "liftoff_t_s": float(t[leaves[-1]]) if final else None,
        "hops_before_liftoff": int(leaves.size - 1) if final else int(leaves.size),
    }
    if height is not None:
        end = leaves[-1] if final else len(g)
        hop = ~g[:end]
        out["highest_hop_m"] = float(np.max(height[:end][hop])) if hop.any() else 0.0
    return out


def figure_hover_speeds(mt: Mapping[str, Any]) -> dict[int, float]:
    """The hover lines of Figs. 6 and 10 (rad/s).

    The quadrotor alone in the pull, with the load hanging in the transport.

    Parameters
    ----------
    mt : Mapping
        The metrics of :func:`compute_metrics`.

    Returns
    -------
    dict of int to float
        Figure number (6, 10) to the hover rotor speed (rad/s).
    """
    return {
        6: mt["pull"]["hover_rotor_speed_rad_s"],
        10: mt["transport"]["hover_rotor_speed_rad_s"],
    }


def flight_warnings(mt: Mapping[str, Any]) -> list[str]:
    """What a flight that ends ``ok`` still gets wrong, in words.

    It keeps oscillating after the transients, a rotor command sat at a limit, the load
    hopped before it left the surface.

    Parameters
    ----------
    mt : Mapping
        The metrics of :func:`compute_metrics`.

    Returns
    -------
    list of str
        The warnings, empty for a flight that does not end ``ok``.
    """
    if short_status(mt) != "ok":
        return []
    out = []
    st = mt.get("steady") or {}
    if st.get("oscillating"):
        a, b = st["window_s"]
        out.append(
            f"the flight ends ok but still oscillates over t = {a:.1f}..{b:.1f} s: the"
            f" quadrotor moves {1e3 * st['quad_position_amplitude_m']:.2g} mm about its mean,"
            f" its tilt swings ±{st['tilt_amplitude_deg']:.2g} deg, a rotor's speed"
            f" ±{st['rotor_speed_amplitude_rad_s']:.2g} rad/s"
        )
    at = max(
        mt["pull"].get("longest_time_at_rotor_limit_s") or 0.0,
        mt["transport"].get("longest_time_at_rotor_limit_s") or 0.0,
    )
    if at > 0.0:
        out.append(f"a rotor command sat at a speed limit for up to {1e3 * at:.3g} ms")
    pk = mt.get("pickup") or {}
    hops = pk.get("hops_before_liftoff") or 0
    if hops:
        high = pk.get("highest_hop_m")
        out.append(
            f"the load hopped {hops} times on the surface before it stayed up"
            + ("" if high is None else f" (the highest {1e6 * high:.3g} µm)")
        )
    return out


def reference_alpha(result: FlightResult) -> float:
    """``max |r̈_L^d + g e3|`` over the transport path (m/s²), for eq. 51.

    Parameters
    ----------
    result : FlightResult
        The flight, with its transport path.

    Returns
    -------
    float
        The maximum (m/s²); ``g`` if there is no transport path.
    """
    path = result.transport_path
    g = result.mission.environment.gravity
    if path is None:
        return g
    t = np.linspace(0.0, path.duration, 801)
    acc = path(t, 2)[:, 2, :]
    acc[:, 2] += g
    return float(np.max(np.linalg.norm(acc, axis=1)))


def compute_metrics(result: FlightResult, conditions: bool = True) -> dict[str, Any]:
    """The run's metrics (the ``metrics.json`` of ``slungload run``).

    ``conditions=False`` skips the sufficient conditions (eqs. 28, 41, 51), which depend on
    the gains only and on the initial errors (Monte Carlo rows leave them out).

    Parameters
    ----------
    result : FlightResult
        The flight.
    conditions : bool, optional
        Whether to evaluate the sufficient conditions (eqs. 28, 41, 51). Default: True.

    Returns
    -------
    dict
        The metrics (SI units, each key's unit in its name: ``_m``, ``_s``, ``_rad_s``,
        ``_J``).
    """
    ts = result.timeseries()
    m = result.mission
    t = ts["t"]
    phase = ts["phase"]
    w = np.column_stack([ts[f"w{i}"] for i in range(1, 5)])
    # the commanded speeds saturate at the controller's limits; on OS4 the motors lag
    # behind them and never sit exactly at a limit, so the time at a limit is the
    # commands'
    w_cmd = np.column_stack([ts[f"w{i}_cmd"] for i in range(1, 5)])
    eq, el = tracking_errors(ts)
    pull = phase == 0
    tr = phase == 1
    taut_events = [e for e in result.events if e.kind == "taut"]
    first_taut = taut_events[0] if taut_events else None
    # every taut -> slack change in transport counts, whatever caused it (tension reaching
    # zero, or a landing that slackens the cable)
    mode_tr = ts["mode"][phase == 1]
    slack_episodes = int(np.sum((mode_tr[:-1] == 1) & (mode_tr[1:] == 0)))
    landings = [e for e in result.events if e.kind == "landing" and e.t >= result.t_switch]
    gains_p = m.gains.pull_effective()
    gains_t = m.gains.transport_effective()
    wmax, wmin = m.quadrotor.rotor_speed_max, m.quadrotor.rotor_speed_min

    def hover_speed(mass: float) -> float:
        """The rotor speed (rad/s) at which eq. 1's four rotors carry ``mass`` (kg)."""
        return float(np.sqrt(mass * m.environment.gravity / (4 * m.quadrotor.thrust_coefficient)))

    flown_by = result.controller or m.controller.name
    # eqs. 28, 41 and 51 are conditions on the paper's laws and gains: they say nothing
    # of another controller
    want_conditions = (
        conditions
        and flown_by in CONTROLLER_IDS
        and CONTROLLERS[CONTROLLER_IDS[flown_by]].paper_conditions
    )
    conditions: dict[str, Any] = {}
    if want_conditions and pull.any():
        i0 = int(np.argmax(pull))
        conditions["eq41_pull"] = eq41_attitude(
            gains_p["C_psi_R"], ts["E_psi_R"][i0], ts["psi_R"][i0], "pull"
        ).as_dict()
    taut_tr = tr & (ts["mode"] == 1) & np.isfinite(ts["psi_L"])
    # the state feedback MA7 flies the taut transport instead of eqs. 17-42: their
    # transport conditions are not about it (the pull's still are)
    cascade_transport = not (flown_by == "motor-aware" and m.gains.motor.state_feedback)
    want_transport = want_conditions and cascade_transport
    if want_transport and taut_tr.any():
        i1 = int(np.argmax(taut_tr))
        conditions["eq28"] = eq28_cable_direction(
            gains_t["C_psi_L"], ts["E_psi_L"][i1], ts["psi_L"][i1]
        ).as_dict()
        conditions["eq41_transport"] = eq41_attitude(
            gains_t["C_psi_R"], ts["E_psi_R"][i1], ts["psi_R"][i1], "transport"
        ).as_dict()
    if want_transport:
        conditions["eq51"] = eq51_load(
            gains_t["k_p"],
            gains_t["k_d"],
            gains_t["k_psi_L"],
            gains_t["C_psi_L"],
            gains_t["k_E_psi_L"],
            reference_alpha(result),
        ).as_dict()
    # None when no condition was evaluated: "all held" of nothing would claim too much
    checked = [v["held"] for v in conditions.values() if isinstance(v, dict)]
    conditions["all_held"] = all(checked) if checked else None

    out: dict[str, Any] = {
        "status": result.status if result.ok else f"{result.status}: {result.failure_report()}",
        "model": result.model,
        "gains": {"table_values": m.gains.table_values, "pull": gains_p, "transport": gains_t},
        "t_final_s": result.t_final,
        "t_switch_s": result.t_switch if np.isfinite(result.t_switch) else None,
        "events": len(result.events),
        "controller": flown_by,
        "load_left_surface": bool(np.any(ts["load_on_ground"] == 0)),
        "pull": {
            "t_taut_s": first_taut.t if first_taut and first_taut.t <= result.t_switch else None,
            "max_quad_error_m": _nanmax(eq[pull]),
            "rms_quad_error_m": _rms(eq[pull]),
            "max_rotor_speed_rad_s": _nanmax(w[pull].ravel()),
            "hover_rotor_speed_rad_s": hover_speed(m.quadrotor.mass),
        },
        "impact": {
            "t_s": first_taut.t if first_taut else None,
            "speed_along_cable_m_s": first_taut.speed_along_cable if first_taut else None,
            "energy_lost_J": first_taut.energy_lost if first_taut else None,
        },
        "transport": {
            "max_load_error_m": _nanmax(el[tr]),
            "rms_load_error_m": _rms(el[tr]),
            "final_load_error_m": float(el[tr][-1])
            if tr.any() and np.isfinite(el[tr][-1])
            else None,
            "max_psi_L": _nanmax(ts["psi_L"][tr]),
            "max_psi_R": _nanmax(ts["psi_R"][tr]),
            "slack_episodes": slack_episodes,
            "landings": len(landings),
            "max_rotor_speed_rad_s": _nanmax(w[tr].ravel()),
            "longest_time_at_rotor_limit_s": time_at_limit(t[tr], w_cmd[tr], wmax, wmin)
            if tr.any()
            else 0.0,
            "hover_rotor_speed_rad_s": hover_speed(m.quadrotor.mass + m.load.mass),
            "arrived_on_time": bool(
                tr.any() and t[-1] >= result.t_switch + m.transport.duration - 1e-9
            ),
        },
        "conditions": conditions,
    }
    out["pull"]["longest_time_at_rotor_limit_s"] = (
        time_at_limit(t[pull], w_cmd[pull], wmax, wmin) if pull.any() else 0.0
    )
    z_rel = ts["z_L"] - m.surface.height
    out["pickup"] = {"jerks": len(taut_events), **pickup(t, ts["load_on_ground"], z_rel)}
    # the quadrotor's own contact with the surface (its landing gear): when it left it
    # first, and how often it came back down (each touchdown's speed is in the events)
    takeoffs = [e.t for e in result.events if e.kind == "takeoff"]
    out["pickup"]["quadrotor_takeoff_t_s"] = takeoffs[0] if takeoffs else None
    out["pickup"]["quadrotor_touchdowns"] = sum(e.kind == "touchdown" for e in result.events)
    t_arrive = result.t_switch + m.transport.duration if np.isfinite(result.t_switch) else None
    out["transport"]["settling_time_s"] = settling_time(t, el, t_arrive)
    out["transport"]["settle_tolerance_m"] = SETTLE_TOLERANCE_M
    # the quadrotor against where the load's reference puts it (L above), so that the
    # path's own last motion is not taken for an oscillation
    r_q = np.column_stack([ts[f"{a}_Q"] - ts[f"{a}_Ld"] for a in "xyz"])
    tilt = np.arccos(np.clip(ts["R22"], -1.0, 1.0))
    out["steady"] = residual_oscillation(
        t, r_q, tilt, w, steady_window(t, t_arrive, m.transport.hold)
    )
    out["warnings"] = flight_warnings(out)
    out["max_rotor_speed_rad_s"] = _nanmax(w.ravel())
    _ = ly  # layout kept imported for readers following the column names
    return out
