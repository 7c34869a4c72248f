"""The team's hybrid flight, integrated by DOP853 with exact events (issue 20, docs/team.md).

The reference for a team of ``n`` point-mass vehicles (their force given, as in the
paper's slow model, Sec. 4.4) and one point-mass load on ``n`` cables, over the surface:

- each cable is slack or taut on its own: taut → slack when its tension reaches zero,
  slack → taut when it reaches its length (then the simultaneous inelastic impulse of
  :func:`slungload.models.team_contact.team_impulse`, with every cable at its length);
- the load rests on the surface until its normal force reaches zero, and lands
  inelastically (the same impulse, with the surface);
- between events, :func:`slungload.models.team_contact.team_accelerations`.

``scipy.integrate.solve_ivp`` finds each event (the guards are small event functions,
one per cable and one for the surface), and each period ends with the state put back on
its constraints (:func:`slungload.models.team_contact.project_constraints`, as the
single vehicle's ``integration.project_constraint``); the flight stops after ``max_events`` events
within ``chatter_window`` seconds (a Zeno train), and at ``t_end``. The vehicles' forces
come from a callable, held over each of its periods ``dt``, so a controller fits in.
The attitude and the rotors of a vehicle (design model, OS4) come with the compiled
topology; this module is its physics reference.

**Wind** (:class:`TeamWind`, optional): the single vehicle's wind series
(``simulation.packing.wind_array``: steady plus Dryden gusts, a time series the
single vehicle samples at the time, not at a place), read by the kernel's interpolation
(``disturbances.wind.wind_at``) at each stage's time and felt the same by every body:
by the vehicles through their model (``models.team_vehicles``: airframe drag, OS4's
air-relative rotors and body drag), by the load through its quadratic drag
(``disturbances.wind.drag_force``, ``load.drag_area``, applied whenever that is > 0, as
the single vehicle's ``models.plant.rhs_into`` does, so also to a load moving through
still air) and, at rest, the surface's friction against it
(:func:`~slungload.models.team_contact.team_accelerations`). Without one the team
flies in still air, with no drag on the load, exactly as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from slungload.disturbances.wind import drag_force, wind_at
from slungload.models.team_contact import (
    cable_directions,
    constrained_workspace,
    project_constraints,
    team_accelerations,
    team_impulse,
)
from slungload.models.team_vehicles import (
    _NO_DRAG,
    VEH_DESIGN,
    VEH_OS4,
    VEH_POINT,
    DesignQuadrotors,
    OS4Quadrotors,
    PointMasses,
)
from slungload.simulation.team_kernel import (
    ADV_BAD,
    contact_modes_core,
    rk4_advance,
    team_context,
    team_guards,
)


@dataclass(frozen=True)
class Team:
    """The bodies and cables of a team.

    Attributes
    ----------
    mQ : numpy.ndarray
        Vehicle masses (kg), shape (n,).
    mL : float
        Load mass (kg).
    L : numpy.ndarray
        Cable lengths (m), shape (n,).
    z_surface : float
        Height of the surface (m).
    g : float
        Gravity (m/s²).
    resting_speed : float
        A body a jerk would lift slower than this (m/s) stays on the surface.
    """

    mQ: np.ndarray
    mL: float
    L: np.ndarray
    z_surface: float = 0.0
    g: float = 9.81
    resting_speed: float = 0.05

    def __post_init__(self) -> None:
        mQ = np.asarray(self.mQ, dtype=float)
        L = np.asarray(self.L, dtype=float)
        if mQ.ndim != 1 or not 1 <= mQ.size <= 6:
            raise ValueError(f"mQ: must list 1 to 6 vehicle masses (got shape {mQ.shape})")
        if not (np.isfinite(mQ).all() and (mQ > 0).all()):
            raise ValueError(f"mQ: every mass must be finite and > 0 kg (got {mQ.tolist()})")
        if L.shape != mQ.shape or not (np.isfinite(L).all() and (L > 0).all()):
            raise ValueError(
                f"L: one cable length per vehicle, each finite and > 0 m (got {L.tolist()})"
            )
        if not (np.isfinite(self.mL) and self.mL > 0):
            raise ValueError(f"mL: must be finite and > 0 kg (got {self.mL!r})")
        for name in ("z_surface", "g", "resting_speed"):
            v = getattr(self, name)
            if not np.isfinite(v) or (name != "z_surface" and v < 0):
                rng = "" if name == "z_surface" else " and >= 0"
                raise ValueError(f"{name}: must be finite{rng} (got {v!r})")
        object.__setattr__(self, "mQ", mQ)
        object.__setattr__(self, "L", L)

    @property
    def n(self) -> int:
        return int(np.shape(self.mQ)[0])


@dataclass(frozen=True)
class TeamWind:
    """The air a team flies in: the wind and what it pushes on the load.

    Attributes
    ----------
    series : numpy.ndarray
        The wind velocity (m/s, world frame, z up), shape (k, 3), sampled every ``dt``
        from t = 0 (one row: a steady wind), as ``simulation.packing.wind_array``.
    dt : float
        Its sample period (s), ``wind.sample_period``.
    rho : float, optional
        Air density (kg/m³). Default: 1.293.
    load_drag_area : float, optional
        The load's C_d A (m²), ``load.drag_area``; 0: no drag on the load. Default: 0.
    friction : float, optional
        Coulomb coefficient of the resting load against the drag's horizontal part,
        ``surface.friction``. Default: 0.
    """

    series: np.ndarray
    dt: float
    rho: float = 1.293
    load_drag_area: float = 0.0
    friction: float = 0.0

    def __post_init__(self) -> None:
        w = np.ascontiguousarray(self.series, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 1 or not np.isfinite(w).all():
            raise ValueError(f"series: must be (k, 3) finite wind velocities (got {w.shape})")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt: must be finite and > 0 s (got {self.dt!r})")
        for name in ("rho", "load_drag_area", "friction"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be finite and >= 0 (got {v!r})")
        object.__setattr__(self, "series", w)

    def at(self, t: float) -> np.ndarray:
        """The wind (m/s, shape (3,)) at time ``t`` (s): the series interpolated as the
        single vehicle's kernel reads it (``disturbances.wind.wind_at``).

        Parameters
        ----------
        t : float
            Time (s).

        Returns
        -------
        numpy.ndarray
            The wind velocity (m/s).
        """
        return wind_at(float(t), self.series, float(self.dt))

    def load_drag(self, vL: np.ndarray, v_wind: np.ndarray) -> np.ndarray | None:
        """The wind's drag on the load (N, shape (3,)), ``-½ ρ C_dA |v_L - v_w| (v_L -
        v_w)`` (``disturbances.wind.drag_force``); None when its drag area is 0.

        Parameters
        ----------
        vL : numpy.ndarray
            The load's velocity (m/s).
        v_wind : numpy.ndarray
            The wind (m/s).

        Returns
        -------
        numpy.ndarray or None
            The drag (N), or None.
        """
        if self.load_drag_area <= 0.0:
            return None
        return drag_force(
            np.ascontiguousarray(vL, float), np.ascontiguousarray(v_wind, float),
            float(self.rho), float(self.load_drag_area),
        )  # fmt: skip


def team_forces(
    team: Team,
    vehicles: PointMasses | DesignQuadrotors | OS4Quadrotors,
    y: np.ndarray,
    u: np.ndarray,
    t: float,
    wind: TeamWind,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The external forces on a team in the wind at time ``t``, cables and surface aside:
    what the flight's right-hand side gives its constrained solve
    (:func:`~slungload.models.team_contact.team_accelerations`, with ``FL = -m_L g e_3``).

    Parameters
    ----------
    team : Team
        Bodies and cables.
    vehicles : PointMasses or DesignQuadrotors or OS4Quadrotors
        What an input does to a vehicle.
    y : numpy.ndarray
        The team's state.
    u : numpy.ndarray
        The vehicles' held input.
    t : float
        Time (s).
    wind : TeamWind
        The air.

    Returns
    -------
    FQ : numpy.ndarray
        The vehicles' forces (N), shape (n, 3), gravity and the wind's drag included.
    DL : numpy.ndarray or None
        The wind's drag on the load (N), shape (3,); None if its drag area is 0.
    v_wind : numpy.ndarray
        The wind at ``t`` (m/s), shape (3,).
    """
    n = team.n
    vw = wind.at(t)
    FQ = vehicles.forces(y, u, team.mQ, team.g, vw)
    return FQ, wind.load_drag(y[6 * n + 3 : 6 * n + 6], vw), vw


#: the most periods a flight may take (a work bound: about an hour of one core)
MAX_PERIODS = 2_000_000


def start_error(
    team: Team, y0: np.ndarray, taut0: np.ndarray, ground0: bool, n_own: int = 0
) -> str | None:
    """Why a team's start is refused, else None.

    Parameters
    ----------
    team : Team
        Bodies and cables.
    y0 : numpy.ndarray
        The start ``(r_Q1..n, v_Q1..n, r_L, v_L)`` and the vehicles' own states.
    taut0 : numpy.ndarray
        Which cables start taut.
    ground0 : bool
        The load starts on the surface.
    n_own : int, optional
        How many states the vehicles have of their own (after the load's). Default: 0.

    Returns
    -------
    str or None
        One line naming the field; None if the start is consistent.
    """
    n = team.n
    y0 = np.asarray(y0, dtype=float)
    if y0.shape != (6 * n + 6 + n_own,) or not np.isfinite(y0).all():
        return (
            f"y0: must be {6 * n + 6 + n_own} finite values (r_Q, v_Q of {n} vehicles, r_L,"
            f" v_L{', and the vehicles own ' + str(n_own) if n_own else ''})"
        )
    if np.shape(taut0) != (n,):
        return f"taut0: must have one flag per cable ({n}, got shape {np.shape(taut0)})"
    rQ, vQ, rL, vL = _split(y0, n)
    d = np.linalg.norm(rQ - rL, axis=1)
    for i in range(n):
        if taut0[i] and abs(d[i] - team.L[i]) > 1e-9:
            return (
                f"taut0[{i}]: a taut cable's vehicle must be L = {team.L[i]:g} m from the load"
                f" (got {d[i]:.9g} m)"
            )
        if not taut0[i] and d[i] > team.L[i] + 1e-9:
            return (
                f"y0: vehicle {i} is {d[i]:.6g} m from the load, beyond its slack cable's"
                f" {team.L[i]:g} m"
            )
    if ground0 and (abs(rL[2] - team.z_surface) > 1e-12 or vL[2] != 0.0):
        return "ground0: a resting load must be at the surface's height with no vertical speed"
    if not ground0 and rL[2] < team.z_surface:
        return f"y0: the load is under the surface (z = {rL[2]:g} < {team.z_surface:g} m)"
    return None


@dataclass
class TeamFlight:
    """A team's flight: the state at each stop and the events.

    Attributes
    ----------
    t : list of float
        Times (s) of the rows.
    y : list of numpy.ndarray
        States ``(r_Q1..n, v_Q1..n, r_L, v_L)`` (6 n + 6) at those times; an event gives
        two rows, before and after.
    events : list of tuple
        ``(t, kind, index)``: ``"taut"``, ``"slack"`` (cable ``index``), ``"liftoff"``,
        ``"landing"`` (index -1).
    u : list of numpy.ndarray
        The input held when each row was recorded (thrust vectors (n, 3), rotor speeds
        (n, 4), or OS4's commands and thrust fractions (n, 8)).
    modes : list of tuple
        ``(taut, ground)`` after each row: which cables are taut (tuple of bool) and
        whether the load rests on the surface.
    status : str
        ``"ok"``, ``"chattering"`` when events came faster than the window allows,
        ``"diverged"`` (the integrator failed, or the state or the vehicles' forces are
        no longer finite), ``"crashed"`` (a vehicle below the surface), or the status a
        ``stop`` callable gave.
    message : str
        What stopped a flight that is not ok: the time, the mode and the load's position.
    """

    t: list[float] = field(default_factory=list)
    y: list[np.ndarray] = field(default_factory=list)
    events: list[tuple[float, str, int]] = field(default_factory=list)
    u: list[np.ndarray] = field(default_factory=list)
    modes: list[tuple[tuple[bool, ...], bool]] = field(default_factory=list)
    status: str = "ok"
    message: str = ""


def _split(y: np.ndarray, n: int):
    rQ = y[: 3 * n].reshape(n, 3)
    vQ = y[3 * n : 6 * n].reshape(n, 3)
    return rQ, vQ, y[6 * n : 6 * n + 3], y[6 * n + 3 : 6 * n + 6]


def _contact_modes(
    team: Team,
    y: np.ndarray,
    FQ: np.ndarray,
    taut: np.ndarray,
    ground: bool,
    DL: np.ndarray | None = None,
    mu: float = 0.0,
) -> tuple[np.ndarray, bool]:
    """The modes at rest that the forces ``F`` keep: the acceleration-level
    complementarity of the cables at their length and the surface (tensions and normal
    force >= 0, a passive constraint not violated, one of the two zero), found among the
    candidates (the active constraints, and the cables at length and the load at the
    surface that do not separate) by trying the current modes first, then every subset."""
    n = team.n
    rQ, vQ, rL, vL = (np.ascontiguousarray(a, float) for a in _split(y, n))
    out = np.empty(n, np.bool_)
    g_new = contact_modes_core(
        np.ascontiguousarray(FQ, float).reshape(n, 3), np.zeros(3) if DL is None else
        np.asarray(DL, float), float(mu), np.asarray(team.mQ, float), float(team.mL),
        np.asarray(team.L, float), float(team.g), float(team.z_surface), rQ, vQ, rL, vL,
        np.ascontiguousarray(taut, np.bool_), bool(ground), out, constrained_workspace(n),
    )  # fmt: skip
    return out, bool(g_new)


def flight_context(
    team: Team,
    vehicles: PointMasses | DesignQuadrotors | OS4Quadrotors,
    wind: TeamWind | None,
) -> tuple:
    """The compiled functions' context (``simulation.team_kernel.team_context``) of a
    team flying ``vehicles`` in ``wind``, with a workspace of its own.

    Parameters
    ----------
    team : Team
        Bodies and cables.
    vehicles : PointMasses or DesignQuadrotors or OS4Quadrotors
        What an input does to a vehicle.
    wind : TeamWind or None
        The air (None: still air, no drag or friction).

    Returns
    -------
    tuple
        The context.
    """
    return team_context(
        _vehicle_kind(vehicles), _vehicle_parameters(vehicles), team.mQ, team.mL, team.L,
        team.g, team.z_surface, wind is not None,
        np.zeros((1, 3)) if wind is None else wind.series, 1.0 if wind is None else wind.dt,
        0.0 if wind is None else wind.rho, 0.0 if wind is None else wind.load_drag_area,
        0.0 if wind is None else wind.friction,
    )  # fmt: skip


def _vehicle_kind(vehicles: PointMasses | DesignQuadrotors | OS4Quadrotors) -> int:
    if isinstance(vehicles, OS4Quadrotors):
        return VEH_OS4
    return VEH_DESIGN if isinstance(vehicles, DesignQuadrotors) else VEH_POINT


def _vehicle_parameters(vehicles: PointMasses | DesignQuadrotors | OS4Quadrotors) -> np.ndarray:
    P = getattr(vehicles, "P", None)
    return _NO_DRAG if P is None else np.asarray(P, float)


def _python_guards(team, vehicles, t, y, F, taut, ground, wind):
    """:func:`~slungload.simulation.team_kernel.team_guards` and the derivative for a
    vehicle model written in Python (its ``forces`` and ``rates``)."""
    n = team.n
    rQ, vQ, rL, vL = _split(y, n)
    FL = np.array([0.0, 0.0, -team.mL * team.g])
    if wind is None:
        FQ = vehicles.forces(y, F, team.mQ, team.g)
        aQ, aL, T, N, _ = team_accelerations(FQ, FL, team.mQ, team.mL, rQ, vQ, rL, vL, taut, ground)
        own = vehicles.rates(y, F)
    else:
        FQ, DL, vw = team_forces(team, vehicles, y, F, t, wind)
        aQ, aL, T, N, _ = team_accelerations(
            FQ, FL, team.mQ, team.mL, rQ, vQ, rL, vL, taut, ground, DL=DL, mu=wind.friction
        )
        own = vehicles.rates(y, F, vw)
    d = np.linalg.norm(rQ - rL, axis=1)
    gv = np.append(np.where(taut, T, team.L - d), N if ground else rL[2] - team.z_surface)
    return gv, np.concatenate([vQ.ravel(), aQ.ravel(), vL, aL, own]), FQ


class _NotFinite(Exception):
    """A right-hand side met a state or forces that are not finite."""

    def __init__(self, y: np.ndarray, forces: np.ndarray) -> None:
        super().__init__("not finite")
        self.y, self.forces = y, forces


def fly_team_reference(
    team: Team,
    y0: np.ndarray,
    taut0: np.ndarray,
    ground0: bool,
    forces: Callable[[float, np.ndarray], np.ndarray],
    t_end: float,
    dt: float = 1e-3,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_events: int = 20,
    chatter_window: float = 0.1,
    vehicles: PointMasses | DesignQuadrotors | OS4Quadrotors | None = None,
    stop: Callable[[float, np.ndarray], tuple[str, str] | None] | None = None,
    wind: TeamWind | None = None,
    method: str = "dop853",
    substeps: int = 1,
    event_tol: float = 1e-9,
) -> TeamFlight:
    """Fly a team from ``y0`` to ``t_end`` with exact events.

    Parameters
    ----------
    team : Team
        Bodies and cables.
    y0 : numpy.ndarray
        Initial state ``(r_Q1..n, v_Q1..n, r_L, v_L)`` (m, m/s), shape (6 n + 6,).
    taut0 : numpy.ndarray
        Which cables start taut, shape (n,), bool.
    ground0 : bool
        The load starts on the surface.
    forces : callable
        ``forces(t, y) -> F``: each vehicle's force but gravity and its cable (N), shape
        (n, 3), sampled at the start of each period ``dt`` and held over it (its thrust
        vector; the load feels only gravity, its cables and the surface).
    t_end : float
        When to stop (s).
    dt : float, optional
        The period over which ``forces`` is held (s). Default: 1e-3.
    rtol, atol : float, optional
        DOP853's tolerances. Default: 1e-11, 1e-12.
    max_events : int, optional
        More events than this within ``chatter_window`` stop the flight as chattering.
        Default: 20.
    chatter_window : float, optional
        Default: 0.1 s.
    vehicles : PointMasses or DesignQuadrotors or OS4Quadrotors or None, optional
        What a vehicle's input does (``models.team_vehicles``); then ``forces`` returns
        that input (thrust vectors (n, 3), rotor speeds (n, 4), or OS4's commands and
        thrust fractions (n, 8)) and ``y0`` carries the vehicles' own states after the
        load's. Default: None (point masses).
    stop : callable or None, optional
        ``stop(t, y)``, asked at each period's start after the forces: ``(status,
        message)`` ends the flight there with that status (``"ok"`` for a mission that is
        done). Default: None (fly to ``t_end``).
    wind : TeamWind or None, optional
        The wind on every body, read at each stage's time, and the load's drag and
        friction (module doc). Default: None (still air, no drag on the load).
    method : {"dop853", "rk4"}, optional
        How to advance between stops: scipy's DOP853 at ``rtol``, ``atol`` with its event
        location (the reference), or the compiled fixed-step RK4 with the Illinois method
        (``simulation.team_kernel.rk4_advance``, the fast path). Everything else is the
        same loop. Default: "dop853".
    substeps : int, optional
        RK4 steps per period ``dt`` (``integration.substeps``). Default: 1.
    event_tol : float, optional
        RK4: how closely a guard's crossing is located (s,
        ``integration.event_time_tolerance``). Default: 1e-9.

    Returns
    -------
    TeamFlight
        Its rows and events.
    """
    from scipy.integrate import solve_ivp

    if method not in ("dop853", "rk4"):
        raise ValueError(f"method: must be 'dop853' or 'rk4' (got {method!r})")
    if not (isinstance(substeps, int) and 1 <= substeps <= 10_000):
        raise ValueError(f"substeps: must be an integer from 1 to 10000 (got {substeps!r})")
    if not (np.isfinite(event_tol) and 0.0 < event_tol <= 1e-3):
        raise ValueError(f"event_tol: must be in (0, 1e-3] s (got {event_tol!r})")

    vehicles = PointMasses() if vehicles is None else vehicles
    n_own = vehicles.n_states(team.n)
    if msg := start_error(team, y0, taut0, ground0, n_own):
        raise ValueError(msg)
    if not (np.isfinite(t_end) and t_end > 0 and np.isfinite(dt) and dt > 0):
        raise ValueError(f"t_end, dt: must be finite and > 0 s (got {t_end!r}, {dt!r})")
    if t_end / dt > MAX_PERIODS:
        raise ValueError(f"t_end / dt: at most {MAX_PERIODS:,} periods (got {t_end / dt:,.0f})")
    if not (isinstance(max_events, int) and max_events >= 1 and chatter_window > 0):
        raise ValueError("max_events, chatter_window: must be >= 1 and > 0 s")
    n = team.n
    mQ, mL, L = np.asarray(team.mQ, float), float(team.mL), np.asarray(team.L, float)
    g = team.g
    y = np.array(y0, dtype=float)
    taut = np.array(taut0, dtype=bool)
    ground = bool(ground0)
    out = TeamFlight(t=[0.0], y=[y.copy()])
    first = True  # the first row's input and modes come with the first period
    t = 0.0
    recent: list[float] = []

    # the one evaluation both integrators share (simulation.team_kernel), and the
    # guards at the last state asked for: DOP853's right-hand side and every guard read
    # them at the same points; the forces and the modes are fixed within one advance
    c = flight_context(team, vehicles, wind)
    m_y = y.size
    last: dict[str, object] = {}

    # a vehicle model of the user's own (a subclass of one of models.team_vehicles'):
    # its Python forces and rates, through the same constrained solve (DOP853 only)
    builtin = type(vehicles) in (PointMasses, DesignQuadrotors, OS4Quadrotors)
    if not builtin and method == "rk4":
        raise ValueError(
            "vehicles: the rk4 method flies the built-in models only"
            f" (got {type(vehicles).__name__})"
        )

    def evaluate(tt, yy, F):
        key = yy.tobytes() + np.float64(tt).tobytes()
        if last.get("key") != key:
            yy = np.ascontiguousarray(yy, float)
            gv, dy = np.empty(n + 1), np.empty(m_y)
            if builtin:
                Fv, T = np.empty((n, 3)), np.zeros(n)
                team_guards(tt, yy, F, taut, ground, c, gv, dy, Fv, T)
            else:
                gv, dy, Fv = _python_guards(team, vehicles, tt, yy, F, taut, ground, wind)
            if not (np.isfinite(Fv).all() and np.isfinite(yy).all()):
                raise _NotFinite(yy, Fv)
            last["key"] = key
            last["val"] = (gv, dy)
        return last["val"]

    def rhs(_t, yy, F):
        return evaluate(_t, yy, F)[1]

    quiet: set[int] = set()  # guards that just stopped without a change: off until the period ends

    def guards(F):
        """One event function per cable (its tension, or its length) and the surface."""

        def make(j):  # (solve_ivp passes the rhs's args to the events too)
            def guard(_t, yy, *_args):
                return evaluate(_t, yy, F)[0][j]

            guard.terminal = True
            guard.direction = -1.0
            return guard

        def off(_t, yy, *_args):
            return 1.0

        off.terminal = True
        return [off if j in quiet else make(j) for j in range(n + 1)]

    h_rk4 = dt / substeps

    def advance(t0: float, t1: float, y0: np.ndarray, F: np.ndarray):
        """To ``t1`` or the first guard: ``(t, y, guard or -1, failure message or None)``."""
        if method == "rk4":
            q = np.zeros(n + 1, np.bool_)
            q[list(quiet)] = True
            yo = np.empty(m_y)
            te, outcome, k = rk4_advance(
                t0, t1, h_rk4, np.ascontiguousarray(y0), np.ascontiguousarray(F, float),
                taut, ground, q, c, event_tol, yo,
            )  # fmt: skip
            if outcome == ADV_BAD:
                return te, yo, -1, "the state or the vehicles' forces are not finite"
            return te, yo, k, None
        sol = solve_ivp(
            rhs, (t0, t1), y0, method="DOP853", args=(F,), events=guards(F),
            rtol=rtol, atol=atol,
        )  # fmt: skip
        yo = sol.y[:, -1].copy()
        if sol.status < 0:
            return float(sol.t[-1]), yo, -1, sol.message
        k = next((j for j, te in enumerate(sol.t_events) if len(te)), -1) if sol.status == 1 else -1
        return float(sol.t[-1]), yo, k, None

    F = np.zeros((n, 3))
    t_next = 0.0
    jerked: tuple[float, set[int]] = (-1.0, set())  # the cables the last jerk made taut, when
    while t < t_end - 1e-12:
        if t >= t_next - 1e-12:  # a new period: sample the forces and hold them over it
            # (an event inside a period restarts the integration, not the period)
            t_next = min(t_end, (np.floor(t / dt + 1e-9) + 1.0) * dt)
            F = np.array(forces(t, y), dtype=float).reshape(n, vehicles.n_inputs)
            quiet.clear()
            if first:
                out.u.append(F.copy())
                out.modes.append((tuple(bool(x) for x in taut), ground))
                first = False
            if stop is not None and (why := stop(t, y)) is not None:
                out.status, out.message = why
                break
        if not np.isfinite(F).all():
            out.status = "diverged"
            out.message = (
                f"the vehicles' forces at t = {t:.6f} s are not finite ({F.tolist()}); cables"
                f" taut {taut.tolist()}, load on the surface {ground}; r_L = {y[6 * n : 6 * n + 3]}"
            )
            break
        # the forces may already pull an active constraint's force below zero, or a cable
        # at its length (or the load at the surface) at rest may be pulled to stretch it
        # (pass it), with no crossing for the guards to find: the modes that hold
        if wind is None:
            taut_new, ground_new = _contact_modes(
                team, y, vehicles.forces(y, F, mQ, g), taut, ground
            )
        else:
            FQ, DL, _ = team_forces(team, vehicles, y, F, t, wind)
            taut_new, ground_new = _contact_modes(team, y, FQ, taut, ground, DL, wind.friction)
        for i in range(n):
            if taut_new[i] != taut[i]:
                out.events.append((t, "taut" if taut_new[i] else "slack", i))
                if not taut_new[i] and jerked[0] == t and i in jerked[1]:
                    # jerked taut and left at once by the forces (its tension zero but for
                    # rounding: the held forces ask none of it): a grazing contact, as below
                    quiet.add(i)
        if ground_new != ground:
            out.events.append((t, "landing" if ground_new else "liftoff", -1))
        taut, ground = taut_new, ground_new
        last.clear()  # (new forces or modes)
        taut = np.ascontiguousarray(taut, np.bool_)
        try:
            t, y, k, failed = advance(t, t_next, y, F)
        except _NotFinite as bad:  # (within the period from t: the integrator's trial state)
            out.status = "diverged"
            out.message = (
                f"the state or the vehicles' forces are not finite within the period from"
                f" t = {t:.6f} s; cables taut {taut.tolist()}, load on the surface {ground};"
                f" at its start r_L = {y[6 * n : 6 * n + 3]}, r_Q = {y[: 3 * n].tolist()},"
                f" forces there {bad.forces.tolist()}"
            )
            break
        if failed is not None or not np.isfinite(y).all():
            out.status = "diverged"
            out.message = (
                f"diverged at t = {t:.6f} s ({failed}); cables taut {taut.tolist()},"
                f" load on the surface {ground}; r_L = {y[6 * n : 6 * n + 3]}"
            )
            break
        if taut.any() or ground:  # back on the constraints (the integrator's drift)
            rQ, vQ, rL, vL = project_constraints(
                *_split(y, n), mQ, mL, L, taut, ground, team.z_surface
            )
            y = np.concatenate([rQ.ravel(), vQ.ravel(), rL, vL, y[6 * n + 6 :]])
        out.t.append(t)
        out.y.append(y.copy())
        out.u.append(F.copy())
        out.modes.append((tuple(bool(x) for x in taut), ground))
        low = np.flatnonzero(y[2 : 3 * n : 3] < team.z_surface)
        if low.size:
            out.status = "crashed"
            out.message = (
                f"vehicle {int(low[0])} went below the surface (z = {team.z_surface:g} m) at"
                f" t = {t:.6f} s: r_Q = {y[3 * low[0] : 3 * low[0] + 3]}; cables taut"
                f" {taut.tolist()}"
            )
            break
        if k < 0:
            continue
        rQ, vQ, rL, vL = _split(y, n)
        if k < n and taut[k]:
            taut[k] = False
            out.events.append((t, "slack", k))
        elif k == n and ground:
            ground = False
            out.events.append((t, "liftoff", -1))
        else:
            before = taut.copy()
            if k < n:
                taut[k] = True
            else:
                out.events.append((t, "landing", -1))
                rL[2] = team.z_surface
                ground = True
            d, q, _, _ = cable_directions(rQ, vQ, rL, vL)
            at = taut | (d >= L - 1e-9)
            vQn, vLn, J, info = team_impulse(
                vQ, vL, q, at, mQ, mL, ground, resting_speed=team.resting_speed
            )
            # a cable at its length stays taut if it took an impulse or does not
            # separate; one the jerk leaves shortening goes slack at once
            ddot = ((vQn - vLn) * q).sum(axis=1)
            scale = 1.0 + np.abs(vQ).max() + np.abs(vL).max()
            taut = at & ((J > 0.0) | (ddot >= -1e-9 * scale))
            # one event per cable the jerk makes taut (several reach their length at once)
            # or leaves shortening (a taut one the others' jerk slackens)
            for i in range(n):
                if taut[i] != before[i]:
                    out.events.append((t, "taut" if taut[i] else "slack", i))
            jerked = (t, {i for i in range(n) if taut[i] and not before[i]})
            if k < n and not taut[k]:
                # its length reached at a standstill and left at once: a grazing contact
                # whose guard would stop the integration again at once (Zeno); the modes
                # at the next period's start take it up if the forces pull it taut
                quiet.add(k)
            y = np.concatenate([rQ.ravel(), vQn.ravel(), rL, vLn, y[6 * n + 6 :]])
            if ground and "load" not in info["held"] and vLn[2] > 0.0:
                ground = False  # the jerk threw the load up
                out.events.append((t, "liftoff", -1))
            out.t.append(t)
            out.y.append(y.copy())
            out.u.append(F.copy())
            out.modes.append((tuple(bool(x) for x in taut), ground))
        recent = [s for s in recent if s > t - chatter_window] + [t]
        if len(recent) > max_events:
            out.status = "chattering"
            out.message = (
                f"{len(recent)} stops on a guard within {chatter_window:g} s at t = {t:.6f} s"
            )
            break
    return out
