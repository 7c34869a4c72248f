"""Loop analysis of the sampled closed loop that flies: margins and closed-loop poles.

The closed loop is linearised at three trims of a mission (:data:`TRIMS`):

``slack-hover``
    the pull's end point with its reference at rest (just after the path ends), cable
    slack: the quadrotor ``L`` above the load, which rests
    on the surface; pull-phase controller (eqs. 32-33 and 34-42) and gains (Table 1).
    The resting load is decoupled from the quadrotor and from the pull controller
    (the cable is slack, the surface holds it), so its states are left out; they
    would only add eigenvalues at ``s = 0`` that no loop sees.
``taut-hover``
    the end of the transport path (the hold at the target, reference at rest), load
    hanging, cable taut;
    transport-phase controller (eqs. 17-31 and 34-42) and gains (Table 2).
``transport-peak``
    the transport path at its peak speed. The reference moves, so there is no trim:
    the loop is linearised about the reference state at that instant (the flat
    reference of the taut slow model: cable along ``r̈_L^d + g e3``, attitude from the
    thrust vector, ``Ω_d`` from :func:`reference_attitude_feedforward`), **with the
    reference frozen** at that time (the drift of the reference and the time
    variation of the linearisation are left out).

The two hovers are true equilibria of the closed loop: on the design model the
reference state is one; on OS4 (whose rotors, mass and drag the controller does not
know) the equilibrium is found by Newton's method on the closed-loop vector field,
starting from the reference state (the height and tilt offsets of a controller
without integral action show up there).

Plant and controller are the compiled functions that fly:
:func:`slungload.simulation.kernel.deriv` (the plant :func:`slungload.models.plant.rhs`
with the integral state ``XI`` of the controller, integrated with the plant as the
kernel does) and :func:`slungload.controllers.mission.control`, with the parameters of
:mod:`slungload.simulation.packing`. The plant input is the wrench ``v = (U, τ_x, τ_y,
τ_z)`` (N, N m) that the controller commands; the rotor commands are ``allocate(v)``
(eq. 1 inverted, :func:`slungload.models.design.allocate`), as in flight. On OS4 the
active motor states are part of the state (12 for the identified 3rd-order transfer
function, 4 for first-order motors, none for ideal ones) and the byte quantisation of
the motor command is **switched off** for the linearisation (it is a staircase whose
derivative is zero almost everywhere); the byte saturation is inactive at these trims.

Minimal coordinates ``ξ`` (:class:`Chart`): positions and velocities; the rotation as
``R = R* exp(hat(δ))`` (3 parameters, body frame); with a taut cable the load is
placed on the constraint through the cable direction ``q = (r_Q - r_L)/L ∈ S²``,
``q = normalize(q* + B η)``, ``q̇ = Π_q (q̇* + B ν)`` with ``B`` an orthonormal basis
of the tangent plane at ``q*`` (2 + 2 parameters), so the constraint adds no spurious
eigenvalues. The pushforward of the vector field into ``ξ`` is taken by complex step
through the chart's own (numpy) inverse map :meth:`Chart.coords`, exact to round-off.

The loop is sampled: the controller's output is held over each control period
``dt`` (``[integration] control_period``), so the plant ``ξ̇ = A ξ + B v`` is
discretised by zero-order hold at ``dt`` (python-control ``ss(...).sample(dt)``) and
the controller is the static map ``v_k = K ξ_{k-n}`` (``K = ∂v/∂ξ``), ``n`` the sensor
delay in control periods (``[sensors] delay``), realised as ``n`` unit delays
(``z^-n``) on the controller's four outputs (equivalent to delaying the measured state:
a delay commutes with a constant matrix). The integral action ``XI`` is a state of the
continuous plant, as in the kernel.

Jacobians: **central differences with Richardson extrapolation** (:func:`jacobian`).
Complex step cannot pass through the compiled functions: they are compiled for float64
and compare numbers (``min``, ``max``, ``<`` in the rotor allocation and the motor
saturation), which numba does not type for complex128 (``TypingError: lt(complex128,
float64)``), and there is no automatic differentiation of numba code. The extrapolated
central difference of steps ``h, h/2, h/4`` cancels the ``h²`` and ``h⁴`` error terms;
its own estimate (difference of the last two tableau entries) is returned, and its
accuracy is verified against analytic Jacobians in tests/test_margins.py (relative
error ~1e-10 on smooth functions and on the design model's ``∂v̇/∂U = 1/m_Q``,
``∂Ω̇/∂τ = J⁻¹``). The Jacobian of the model itself is never derived by hand.
Non-smooth points near the trims: ``v|v|`` drag terms of OS4 at zero airspeed (a
derivative error of order ``h`` times the drag coefficient, below 1e-8 here).

Margins: per channel of ``v`` the loop is broken at the plant input, the other three
closed (:func:`broken_loop`), and :func:`loop_margins` returns the gain margin (dB),
phase margin (deg), delay margin (s) and crossover frequencies from
``control.stability_margins`` on the exact frequency response of the discrete loop.
Closed-loop poles ``z`` are reported as continuous equivalents ``s = ln(z)/dt`` with
natural frequency and damping ratio, and labelled by their participation factors
(:func:`closed_loop_poles`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slungload.config import COMPILED_CONTROLLERS, Mission, MissionError
from slungload.controllers.motor_aware import lead_commands_into
from slungload.models import layout as ly
from slungload.models.plant import MODEL_IDS, PLANTS, plant_spec

__all__ = [
    "TRIMS",
    "CHANNELS",
    "Chart",
    "Linearisation",
    "LoopMargins",
    "jacobian",
    "linearise",
    "wind_input",
    "sampled_loop",
    "broken_loop",
    "loop_margins",
    "closed_loop_poles",
    "analyse",
    "analyse_gain",
    "mission_margins",
    "margins_error",
]

#: the trims analysed, in order
TRIMS: tuple[str, ...] = ("slack-hover", "taut-hover", "transport-peak")
#: the plant-input channels at which the loop is broken (the wrench of eq. 1)
CHANNELS: tuple[str, ...] = ("thrust", "roll torque", "pitch torque", "yaw torque")
#: mode labels of the pole table
GROUPS: tuple[str, ...] = ("position", "load", "attitude", "yaw", "integral", "motor", "delay")


# --- numerical derivatives ------------------------------------------------------
def jacobian(
    fun: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    steps: np.ndarray | float = 1e-2,
    levels: int = 3,
) -> tuple[np.ndarray, np.ndarray]:
    """Jacobian of ``fun`` at ``x0`` by central differences with Richardson extrapolation.

    Column ``j`` is ``D(h) = (f(x0 + h e_j) - f(x0 - h e_j)) / 2h`` at
    ``h = steps[j] / 2^k``, ``k = 0 .. levels-1``, extrapolated in the Richardson
    tableau ``T[k][l] = T[k][l-1] + (T[k][l-1] - T[k-1][l-1]) / (4^l - 1)``: the error
    terms in ``h², h⁴, ...`` cancel, leaving ``O(h^(2 levels))`` plus round-off of
    order ``eps |f| / h``.

    Parameters
    ----------
    fun : callable
        ``f(x) -> ndarray`` of shape (n,); ``x`` of shape (m,), same units as ``x0``.
    x0 : ndarray, shape (m,)
        Point of linearisation.
    steps : float or ndarray of shape (m,), optional
        First step per coordinate, in that coordinate's units. Default: 1e-2.
    levels : int, optional
        Number of step halvings (3: error ``O(h⁶)``). Default: 3.

    Returns
    -------
    J : ndarray, shape (n, m)
        ``∂f/∂x`` at ``x0``.
    err : ndarray, shape (n, m)
        Error estimate: the difference of the last two diagonal entries of the tableau.
    """
    x0 = np.asarray(x0, dtype=float)
    m = x0.shape[0]
    h0 = np.broadcast_to(np.asarray(steps, dtype=float), (m,))
    cols, errs = [], []
    for j in range(m):
        T: list[list[np.ndarray]] = []
        for k in range(levels):
            h = h0[j] / 2.0**k
            xp = x0.copy()
            xm = x0.copy()
            xp[j] += h
            xm[j] -= h
            row = [(np.asarray(fun(xp), float) - np.asarray(fun(xm), float)) / (2.0 * h)]
            for lev in range(1, k + 1):
                prev = T[k - 1][lev - 1]
                row.append(row[lev - 1] + (row[lev - 1] - prev) / (4.0**lev - 1.0))
            T.append(row)
        cols.append(T[-1][-1])
        errs.append(np.abs(T[-1][-1] - T[-1][-2]) if levels > 1 else np.full_like(T[0][0], np.nan))
    return np.column_stack(cols), np.column_stack(errs)


# --- minimal coordinates ----------------------------------------------------------
def _hat(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _expm_so3(a: np.ndarray) -> np.ndarray:
    th = math.sqrt(float(a @ a))
    K = _hat(a)
    if th < 1e-12:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + math.sin(th) / th * K + (1.0 - math.cos(th)) / th**2 * K @ K


def _tangent_basis(q: np.ndarray) -> np.ndarray:
    """An orthonormal basis (3, 2) of the plane orthogonal to the unit vector ``q``: the
    one the state feedback MA7 computes its cable coordinates in (the same function)."""
    from slungload.controllers.state_feedback import tangent_basis_into

    B = np.empty((3, 2))
    tangent_basis_into(np.ascontiguousarray(q, dtype=float), B)
    return B


def _slot_name(s: int) -> str:
    """A coordinate's name for a plain state slot: OS4's motors, the motor-aware
    controller's motor model (its lead) and command filter."""
    if s >= ly.NX:  # a plant's actuators (OS4: its motors)
        return f"motor_{s - ly.NX}"
    if s == ly.XF:
        return "force_observer"
    if s >= ly.XR:
        return f"observer_{s - ly.XR}"
    if s >= ly.CF:
        return f"filter_{s - ly.CF}"
    return f"lead_{s - ly.CM}"


class Chart:
    """Minimal coordinates ``ξ`` around a full state ``x*`` (layout ``ly``).

    Coordinates, in order: ``r_Q`` (3, m), ``v_Q`` (3, m/s); taut only: ``η`` (2) and
    ``ν`` (2), the cable direction and its rate on S² (dimensionless, 1/s); ``δ`` (3,
    rad), ``R = R* exp(hat(δ))``; ``Ω`` (3, rad/s); taut with integral action only:
    ``XI`` (3, m s); the active motor states (OS4) and other plain slots (the
    motor-aware controller's states, a plug-in controller's own: ``slot_names``, group
    ``own``). :meth:`state` maps ``ξ`` to a full
    state on the constraint, :meth:`coords` back (its derivative at ``x*`` is a left
    inverse of that of :meth:`state`); ``group`` labels each coordinate.
    """

    def __init__(
        self,
        x_star: np.ndarray,
        taut: bool,
        length: float,
        integral: bool,
        motor_slots: Sequence[int] = (),
        motor_steps: Sequence[float] = (),
        slot_names: Mapping[int, str] | None = None,
    ) -> None:
        self.x = np.array(x_star, dtype=float)
        self.taut = bool(taut)
        self.L = float(length)
        self.integral = bool(integral)
        self.motor_slots = list(motor_slots)
        self.R = self.x[ly.ROT : ly.ROT + 9].reshape(3, 3).copy()
        names: list[str] = ["x_Q", "y_Q", "z_Q", "vx_Q", "vy_Q", "vz_Q"]
        groups: list[str] = ["position"] * 6
        steps: list[float] = [1e-2] * 6
        if self.taut:
            r = self.x[ly.RQ : ly.RQ + 3] - self.x[ly.RL : ly.RL + 3]
            self.q = r / np.linalg.norm(r)
            e = self.x[ly.VQ : ly.VQ + 3] - self.x[ly.VL : ly.VL + 3]
            self.qdot = (e - (e @ self.q) * self.q) / self.L
            self.B = _tangent_basis(self.q)
            names += ["eta_1", "eta_2", "nu_1", "nu_2"]
            groups += ["load"] * 4
            steps += [1e-2] * 4
        names += ["delta_x", "delta_y", "delta_z", "Omega_x", "Omega_y", "Omega_z"]
        groups += ["attitude", "attitude", "yaw", "attitude", "attitude", "yaw"]
        steps += [1e-2] * 6
        if self.integral:
            names += ["XI_x", "XI_y", "XI_z"]
            groups += ["integral"] * 3
            steps += [1e-2] * 3
        # the motor-aware controller's motor model (CM) is a state of its lead; a plug-in
        # controller's own states are named by its record (slot_names)
        own = dict(slot_names or {})
        slot_name = [own.get(s) or _slot_name(s) for s in self.motor_slots]
        names += slot_name
        groups += [n.split("_")[0] for n in slot_name]
        steps += list(motor_steps)
        self.names = names
        self.group = groups
        self.steps = np.array(steps, dtype=float)
        self.n = len(names)

    def _split(self, xi: np.ndarray) -> dict[str, Any]:
        i = 6
        d: dict[str, Any] = {"rQ": xi[0:3], "vQ": xi[3:6]}
        if self.taut:
            d["eta"], d["nu"] = xi[i : i + 2], xi[i + 2 : i + 4]
            i += 4
        d["delta"], d["Om"] = xi[i : i + 3], xi[i + 3 : i + 6]
        i += 6
        if self.integral:
            d["XI"] = xi[i : i + 3]
            i += 3
        d["mot"] = xi[i:]
        return d

    def state(self, xi: np.ndarray) -> np.ndarray:
        """The full state of coordinates ``xi`` (on the cable constraint when taut)."""
        d = self._split(np.asarray(xi, dtype=float))
        x = self.x.copy()
        x[ly.RQ : ly.RQ + 3] += d["rQ"]
        x[ly.VQ : ly.VQ + 3] += d["vQ"]
        x[ly.ROT : ly.ROT + 9] = (self.R @ _expm_so3(d["delta"])).ravel()
        x[ly.OMG : ly.OMG + 3] += d["Om"]
        if self.taut:
            q = self.q + self.B @ d["eta"]
            q /= np.linalg.norm(q)
            w = self.qdot + self.B @ d["nu"]
            w = w - (w @ q) * q
            x[ly.RL : ly.RL + 3] = x[ly.RQ : ly.RQ + 3] - self.L * q
            x[ly.VL : ly.VL + 3] = x[ly.VQ : ly.VQ + 3] - self.L * w
        if self.integral:
            x[ly.XI : ly.XI + 3] += d["XI"]
        for s, v in zip(self.motor_slots, d["mot"], strict=True):
            x[s] += v
        return x

    def coords(self, x: np.ndarray) -> np.ndarray:
        """Coordinates of the full state ``x`` (real or complex: written for complex
        step, no ``abs`` and no comparisons)."""
        xs = self.x
        parts = [
            x[ly.RQ : ly.RQ + 3] - xs[ly.RQ : ly.RQ + 3],
            x[ly.VQ : ly.VQ + 3] - xs[ly.VQ : ly.VQ + 3],
        ]
        if self.taut:
            r = x[ly.RQ : ly.RQ + 3] - x[ly.RL : ly.RL + 3]
            dist = np.sqrt(r @ r)
            q = r / dist
            e = x[ly.VQ : ly.VQ + 3] - x[ly.VL : ly.VL + 3]
            qdot = (e - (e @ q) * q) / dist
            parts += [self.B.T @ (q - self.q), self.B.T @ (qdot - self.qdot)]
        M = self.R.T @ x[ly.ROT : ly.ROT + 9].reshape(3, 3)
        parts.append(0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]))
        parts.append(x[ly.OMG : ly.OMG + 3] - xs[ly.OMG : ly.OMG + 3])
        if self.integral:
            parts.append(x[ly.XI : ly.XI + 3] - xs[ly.XI : ly.XI + 3])
        parts.append(np.array([x[s] - xs[s] for s in self.motor_slots]))
        return np.concatenate(parts)

    def pushforward(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """``D coords(x) · dx`` by complex step (exact to round-off)."""
        h = 1e-30
        return np.imag(self.coords(np.asarray(x, complex) + 1j * h * np.asarray(dx))) / h


# --- the loop's pieces --------------------------------------------------------------
@dataclass
class Linearisation:
    """The closed loop linearised at one trim.

    Continuous plant ``ξ̇ = A ξ + B v`` (``v = (U, τ)`` in N, N m), controller
    ``v = v* + K ξ`` (held over each control period ``dt``, s, and seen ``delay``
    periods late), in the coordinates of ``chart``. ``err_*`` are the Jacobians'
    Richardson error estimates (same shapes)."""

    trim: str
    description: str
    model: str
    t: float
    frozen: bool
    chart: Chart
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    v_star: np.ndarray
    dt: float
    delay: int
    err_A: np.ndarray
    err_B: np.ndarray
    err_K: np.ndarray
    trim_residual: float
    info: dict[str, Any] = field(default_factory=dict)

    def discrete(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sampled loop :func:`sampled_loop` of this linearisation."""
        return sampled_loop(self.A, self.B, self.K, self.dt, self.delay)

    def groups(self) -> list[str]:
        """The label of each state of :meth:`discrete`."""
        return list(self.chart.group) + ["delay"] * (self.B.shape[1] * self.delay)


def sampled_loop(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, dt: float, delay: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled loop of plant ``ξ̇ = A ξ + B v`` and controller ``v_k = K ξ_{k-n}``.

    The plant is discretised by zero-order hold at ``dt`` (s) with python-control
    (``ss(A, B, I, 0).sample(dt)``); ``n = delay`` unit delays hold the controller's
    output.

    Parameters
    ----------
    A : numpy.ndarray
        The plant's continuous-time state matrix, shape (m, m) (time in s).
    B : numpy.ndarray
        The plant's continuous-time input matrix, shape (m, nv).
    K : numpy.ndarray
        The controller's gain, shape (nv, m): ``v = K ξ``.
    dt : float
        The control period (s).
    delay : int, optional
        ``n``, the number of unit delays (control periods) of the controller's output.
        Default: 0.

    Returns
    -------
    Phi : numpy.ndarray
        ``Φ``, with state ``[ξ, delay line]`` (the delay line is ``n`` blocks of ``v``'s
        size): ``x_{k+1} = Φ x_k + Γ v_k``.
    Gam : numpy.ndarray
        ``Γ``, the input matrix of ``v_k``.
    Cout : numpy.ndarray
        ``C_out``: the controller's delayed output ``C_out x_k`` (all channels open;
        closing them is ``v = C_out x``).
    """
    import control

    m = A.shape[0]
    nv = B.shape[1]
    sysd = control.ss(A, B, np.eye(m), np.zeros((m, nv))).sample(dt, method="zoh")
    Ad, Bd = np.asarray(sysd.A), np.asarray(sysd.B)
    n = int(delay)
    N = m + nv * n
    Phi = np.zeros((N, N))
    Gam = np.zeros((N, nv))
    Cout = np.zeros((nv, N))
    Phi[:m, :m] = Ad
    Gam[:m] = Bd
    if n == 0:
        Cout[:, :m] = K
    else:
        Phi[m : m + nv, :m] = K  # the first delay stage holds K ξ_k
        for j in range(1, n):
            Phi[m + nv * j : m + nv * (j + 1), m + nv * (j - 1) : m + nv * j] = np.eye(nv)
        Cout[:, m + nv * (n - 1) :] = np.eye(nv)
    return Phi, Gam, Cout


def broken_loop(Phi: np.ndarray, Gam: np.ndarray, Cout: np.ndarray, channel: int, dt: float):
    """The loop broken at plant input ``channel``, the other channels closed.

    The loop is ``v = C_out x`` (positive feedback: the controller's output is the plant's
    input).

    Parameters
    ----------
    Phi : numpy.ndarray
        ``Φ`` of :func:`sampled_loop`.
    Gam : numpy.ndarray
        ``Γ`` of :func:`sampled_loop`.
    Cout : numpy.ndarray
        ``C_out`` of :func:`sampled_loop`.
    channel : int
        The plant input ``i`` at which the loop is broken.
    dt : float
        The sample time (s).

    Returns
    -------
    control.StateSpace
        The SISO discrete system ``L`` (sample time ``dt``) with the negative-feedback
        convention of ``control.stability_margins``: ``L = -(C_out x)_i / v_i``.
    """
    import control

    others = [j for j in range(Gam.shape[1]) if j != channel]
    Acl = Phi + Gam[:, others] @ Cout[others]
    return control.ss(Acl, Gam[:, [channel]], -Cout[[channel]], np.zeros((1, 1)), dt)


@dataclass
class LoopMargins:
    """Margins of one broken loop (``None``: no such crossover)."""

    gain_margin_db: float | None
    phase_crossover_hz: float | None
    phase_margin_deg: float | None
    gain_crossover_hz: float | None
    delay_margin_s: float | None
    closed_loop_stable: bool

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def _finite(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def _frequency_grid(L: Any, n: int = 4000) -> np.ndarray:
    dt = float(L.dt) if L.isdtime() else 0.0
    poles = np.asarray(L.poles())
    if dt:
        s = np.log(np.where(np.abs(poles) > 1e-300, poles, 1e-300).astype(complex)) / dt
        w_hi = math.pi / dt
    else:
        s = poles
        w_hi = max(1e3, 10.0 * float(np.max(np.abs(s), initial=1.0)))
    mags = np.abs(s[np.isfinite(s)])
    mags = mags[mags > 0]
    w_lo = min(1e-3, 0.1 * float(mags.min())) if mags.size else 1e-3
    w = np.geomspace(w_lo, w_hi * (1 - 1e-9), n)
    return w


def loop_margins(L: Any, omega: np.ndarray | None = None) -> LoopMargins:
    """Gain, phase and delay margins of the SISO loop ``L`` (negative feedback).

    ``control.stability_margins`` with its ``frd`` method on the exact frequency
    response of ``L`` on a dense logarithmic grid (``omega``, rad/s; default 4000
    points from below the slowest pole to the Nyquist frequency of a discrete ``L``):
    the polynomial method is ill-conditioned for discrete loops of 20-40 states with
    poles clustered near ``z = 1``. Gain margin in dB (``20 log10`` of the factor that
    brings ``L`` to -1 at the phase crossover of least margin), phase margin in degrees,
    delay margin ``min_k PM_k / ω_k`` over all gain crossovers (s), frequencies in Hz.

    Parameters
    ----------
    L : control.LTI
        SISO open loop, continuous or discrete (sample time ``L.dt``, s).
    omega : ndarray, optional
        Frequencies (rad/s) at which the response is evaluated. Default: None, the
        4000-point grid above.

    Returns
    -------
    LoopMargins
        Gain margin (dB), phase margin (deg), delay margin (s), their crossover
        frequencies (Hz), and whether the closed loop is stable.
    """
    import control

    if omega is None:
        omega = _frequency_grid(L)
    resp = control.frequency_response(L, omega)
    frd = control.frd(np.asarray(resp.complex).reshape(-1), omega, smooth=True)
    _gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(frd, method="frd")
    gms, pms, _, wpcs, wgcs, _ = control.stability_margins(frd, returnall=True, method="frd")
    # Phase crossovers where |L| > 1e5 are the phase of an integrator pair creeping
    # along -180 deg at the bottom of the grid (round-off decides their sign): dropped.
    cands = [
        (float(g), float(w))
        for g, w in zip(np.atleast_1d(gms), np.atleast_1d(wpcs), strict=False)
        if np.isfinite(g) and g > 1e-5 and w > omega[0] * 1.01
    ]
    gm, wpc = min(cands, key=lambda c: abs(math.log(c[0]))) if cands else (np.inf, np.nan)
    dms = []
    for p, w in zip(np.atleast_1d(pms), np.atleast_1d(wgcs), strict=False):
        if np.isfinite(p) and w > 0:
            dms.append(math.radians(p % 360.0) / w)
    cl = control.feedback(L, 1)
    poles = np.asarray(cl.poles())
    stable = bool(np.all(np.abs(poles) < 1.0)) if L.isdtime() else bool(np.all(poles.real < 0))
    gm_db = 20.0 * math.log10(gm) if gm is not None and np.isfinite(gm) and gm > 0 else None
    return LoopMargins(
        gain_margin_db=gm_db,
        phase_crossover_hz=_finite(wpc / (2 * math.pi)) if gm_db is not None else None,
        phase_margin_deg=_finite(pm),
        gain_crossover_hz=_finite(wgc / (2 * math.pi)) if np.isfinite(pm) else None,
        delay_margin_s=min(dms) if dms else None,
        closed_loop_stable=stable,
    )


def closed_loop_poles(Phi: np.ndarray, dt: float, groups: Sequence[str]) -> list[dict[str, Any]]:
    """Poles of the sampled closed loop ``x_{k+1} = Φ x_k``, one per conjugate pair.

    Parameters
    ----------
    Phi : numpy.ndarray
        ``Φ``, the closed loop's transition matrix.
    dt : float
        The sample time (s).
    groups : sequence of str
        The state group of each state (row of ``Φ``).

    Returns
    -------
    list of dict of str to Any
        Each: ``z`` (``z_re``, ``z_im``); ``s = ln(z)/dt`` (``s_re``, ``s_im``, 1/s),
        natural frequency ``|s|/2π`` and damped frequency ``|Im s|/2π`` (Hz), damping
        ratio ``ζ = -Re s/|s|``, and ``mode``: the state group (``groups``) with the
        largest share (``mode_share``) of the pole's participation factors ``|v_k w_k|``
        (right and left eigenvectors; independent of the states' units). Poles at
        ``z = 0`` (pure delay) are left out. Sorted by decay rate ``-Re s``, the slowest
        (dominant) first.
    """
    import scipy.linalg

    # left and right eigenvectors directly: the delay line's poles at z = 0 can be
    # defective (a Jordan chain), where inverting the right eigenvectors fails
    z, VL, V = scipy.linalg.eig(Phi, left=True, right=True)
    W = (VL / np.sum(VL.conj() * V, axis=0)).conj().T
    out = []
    labels = list(dict.fromkeys(groups))
    g = np.array(groups)
    for i, zi in enumerate(z):
        if abs(zi) < 1e-12 or zi.imag < -1e-12 * max(1.0, abs(zi)):
            continue
        s = np.log(complex(zi)) / dt
        p = np.abs(V[:, i] * W[i, :])
        share = {lab: float(p[g == lab].sum()) for lab in labels}
        tot = sum(share.values()) or 1.0
        mode = max(share, key=share.get)
        wn = abs(s)
        out.append(
            {
                "z_re": float(zi.real),
                "z_im": float(zi.imag),
                "s_re": float(s.real),
                "s_im": float(s.imag),
                "natural_frequency_hz": wn / (2 * math.pi),
                "damped_frequency_hz": abs(s.imag) / (2 * math.pi),
                "damping_ratio": float(-s.real / wn) if wn > 0 else 1.0,
                "mode": mode,
                "mode_share": share[mode] / tot,
            }
        )
    out.sort(key=lambda d: -d["s_re"])
    return out


# --- trims and the linearisation of the mission's loop ------------------------------
def margins_error(m: Mission, model: str) -> str | None:
    """Why the loop of ``m`` on ``model`` cannot be analysed here, else None.

    Parameters
    ----------
    m : Mission
        The mission (a compiled controller, ``integration.continuous_control`` false).
    model : str
        The plant model: a registered one with rotors and an attitude (``"design"``,
        ``"os4"``, ...).

    Returns
    -------
    str or None
        The reason, one line naming the option or field; None if it can be analysed.
    """
    if model not in MODEL_IDS or not plant_spec(model).attitude:
        ok = ", ".join(p.name for p in PLANTS if p.attitude)
        return f"--model: margins needs rotors and an attitude: one of {ok} (got {model!r})"
    if m.controller.name not in COMPILED_CONTROLLERS:
        return (
            "--mission: controller.name: margins linearises the compiled controllers only"
            f" (got {m.controller.name!r})"
        )
    if m.integration.continuous_control:
        return (
            "--mission: integration.continuous_control: margins analyses the sampled loop"
            " (the controller held over each control period); set it false"
        )
    return None


class _Loop:
    """The mission's arrays and the compiled functions, at one trim's mode and time."""

    def __init__(self, m: Mission, model: str, trim: str) -> None:
        from slungload.simulation import kernel as kn
        from slungload.simulation.mission import pack

        a = pack(m, model)
        self.m, self.model, self.trim = m, model, trim
        self.P = a["P"].copy()
        self.P[ly.P_QUANT] = 0.0  # the byte staircase is left out (module doc)
        self.Pc, self.Gn, self.M = a["Pc"], a["Gn"].copy(), a["M"].copy()
        # the pull's take-up climb (0.5 mm/s) is no trim; the slack hover is at its start
        self.M[ly.M_TAKEUP_V] = 0.0
        self.Gn[ly.G_CMD_STEP] = 0.0  # and the motor-aware controller's own rounding
        #: the motor-aware controller's command filter is on: its input q_zQ^d (3) is
        #: then an output of the controller besides (U, τ), held and delayed with them
        self.filtered = bool(self.Gn[ly.G_MOTOR_AWARE] != 0.0 and self.Gn[ly.G_CF_W] > 0.0)
        self.S = a["S"].copy()
        self.S[ly.S_CONT] = 0.0
        self.W = a["W"]
        self.cpull, self.Tpull = a["cpull"], float(a["Tpull"])
        self.Ttrans = float(self.M[ly.M_TTRANS])
        self.dt = float(self.S[ly.S_DT])
        self.delay = int(self.S[ly.S_DELAY])
        x0, flags0 = a["x0"], a["flags0"]
        self.t_switch = self.Tpull  # nominally the pull ends at the jerk at T_pull
        fl = flags0.copy()
        self.ctrans, _ = kn.begin_transport(
            self.t_switch, self.t_switch, x0.copy(), fl, self.M, np.zeros(kn.NE)
        )
        self.ctrans = np.array(self.ctrans)
        self.flags = np.zeros(ly.NF, dtype=np.int64)
        self.x0 = x0
        self.kn = kn

    def ctx(self) -> tuple:
        return (
            self.t_switch, self.cpull, self.Tpull, self.ctrans, self.Ttrans, self.P, self.Pc,
            self.Gn, self.M, self.S, self.W,
        )  # fmt: skip

    def control(self, t: float, x: np.ndarray) -> np.ndarray:
        from slungload.controllers.compiled import compiled_control

        u = np.zeros(ly.NU)
        diag = np.empty(ly.ND)
        compiled_control(
            int(self.S[ly.S_CTRL]), t, x, self.flags, self.t_switch, self.cpull, self.Tpull,
            self.ctrans, self.Ttrans, self.Pc, self.Gn, self.M, u, diag,
        )  # fmt: skip
        U = u[ly.U_UD]
        if self.Gn[ly.G_MOTOR_AWARE] != 0.0:
            # the thrust allocated (MA2 and MA6), as control_into allocates it; the torques
            # in u already carry MA5's compensation
            from slungload.controllers.motor_aware import allocated_thrust, phase_time

            tau = phase_time(t, self.t_switch, self.flags)
            U = allocated_thrust(U, x, self.flags, self.Gn, self.Pc, tau)
        v = [U, *u[ly.U_TAU : ly.U_TAU + 3]]
        if self.filtered:  # the command filter's input is an output of the controller too
            v += list(u[ly.U_QZD : ly.U_QZD + 3])
        return np.array(v)

    def deriv(self, t: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        from slungload.models.design import allocate

        u = np.zeros(ly.NU)
        w, _ = allocate(float(v[0]), np.ascontiguousarray(v[1:4], dtype=float), self.Pc)
        if self.Gn[ly.G_MOTOR_AWARE] != 0.0:  # the lead between allocation and motors
            lead_commands_into(np.ascontiguousarray(x), self.Pc, self.Gn, w)
        u[ly.U_W : ly.U_W + 4] = w
        u[ly.U_UD] = v[0]
        u[ly.U_TAU : ly.U_TAU + 3] = v[1:4]
        if self.filtered:
            # the command filter is driven by the raw thrust direction the laws asked for
            # at the last control period (held and delayed as (U, τ) are)
            u[ly.U_QZD : ly.U_QZD + 3] = v[4:7]
        dx = np.zeros(x.shape[0])
        self.kn.deriv(t, np.ascontiguousarray(x), self.flags, u, self.ctx(), dx, np.empty(ly.ND))
        return dx


def _motor_slots(
    P: np.ndarray, model: str, Gn: np.ndarray | None = None
) -> tuple[list[int], list[float]]:
    """The motor-aware controller's motor model (``CM``, if it flies: ``Gn``) and the
    active motor states of OS4, and a step for each (one that moves the rotor speed by
    about 1e-2 rad/s)."""
    slots: list[int] = []
    steps: list[float] = []
    if Gn is not None and Gn[ly.G_MOTOR_AWARE] != 0.0:
        slots += list(range(ly.CM, ly.CM + 4))
        steps += [1e-2] * 4
        if Gn[ly.G_CF_W] > 0.0:  # the command filter's direction and rate
            slots += list(range(ly.CF, ly.CF + 6))
            steps += [1e-3] * 6
        if Gn[ly.G_TOBS] > 0.0:  # the torque observer's state (N m s)
            slots += list(range(ly.XR, ly.XR + 3))
            steps += [1e-6] * 3
        if Gn[ly.G_FOBS] > 0.0:  # the vertical force observer's state (N s)
            slots.append(ly.XF)
            steps.append(1e-5)
    spec = plant_spec(model)
    if spec.n_actuator:
        if spec.linear_coordinates is None:
            act = list(range(ly.NX, ly.NX + spec.n_actuator)), [1e-2] * spec.n_actuator
        else:
            act = spec.linear_coordinates(P)
        slots += act[0]
        steps += act[1]
    return slots, steps


def _reference_state(lp: _Loop, trim: str) -> tuple[np.ndarray, float, str]:
    """The trim's full state (the reference's), time (s) and description."""
    from slungload.controllers.load import reference_attitude_feedforward
    from slungload.geometry import desired_rotation
    from slungload.jets import jet_normalize
    from slungload.trajectories import evaluate

    m, Pc = lp.m, lp.Pc
    mQ, mL, L, g = Pc[ly.P_MQ], Pc[ly.P_ML], Pc[ly.P_LEN], Pc[ly.P_G]
    yaw = float(lp.M[ly.M_YAW])
    x = lp.x0.copy()
    x[ly.XI : ly.XI + 3] = 0.0
    if trim == "slack-hover":
        t = lp.Tpull + lp.dt  # the path has ended: its reference at rest
        lp.flags[:] = 0
        lp.flags[ly.F_GROUND] = 1
        ref = evaluate(lp.cpull, lp.Tpull, t, 4)
        x[ly.RQ : ly.RQ + 3] = ref[0]
        x[ly.VQ : ly.VQ + 3] = 0.0
        x[ly.ROT : ly.ROT + 9] = desired_rotation(np.array([0.0, 0.0, 1.0]), yaw).ravel()
        x[ly.OMG : ly.OMG + 3] = 0.0
        x[ly.RL : ly.RL + 3] = m.load.position
        x[ly.VL : ly.VL + 3] = 0.0
        desc = (
            f"slack cable, hover at the pull's end point (t = {t:.6g} s, the reference at"
            f" rest): quadrotor {ref[0][2] - m.load.position[2]:g} m above the load resting"
            " on the surface; pull-phase"
            " controller and gains"
        )
    else:
        lp.flags[:] = 0
        lp.flags[ly.F_PHASE] = 1
        lp.flags[ly.F_TAUT] = 1
        if trim == "taut-hover":
            tau = lp.Ttrans + lp.dt  # the hold at the target: the reference at rest
            desc = (
                f"taut cable, load hanging at the end of the transport path (t = {tau:.6g} s"
                " into it, the reference at rest); transport-phase controller and gains"
            )
        else:
            from scipy.optimize import minimize_scalar

            ts = np.linspace(0.0, lp.Ttrans, 2001)
            sp = [np.linalg.norm(evaluate(lp.ctrans, lp.Ttrans, float(s), 1)[1]) for s in ts]
            k = int(np.argmax(sp))
            lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, len(ts) - 1)]
            r = minimize_scalar(
                lambda s: -np.linalg.norm(evaluate(lp.ctrans, lp.Ttrans, float(s), 1)[1]),
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-9},
            )
            tau = float(r.x)
            desc = (
                f"transport path at its peak speed (t = {tau:.6g} s into it,"
                f" {-r.fun:.4g} m/s): linearised about the reference state at that instant,"
                " the reference frozen"
            )
        t = lp.t_switch + tau
        ref = evaluate(lp.ctrans, lp.Ttrans, tau, 6)
        h = np.array([ref[k + 2] / math.factorial(k) for k in range(5)])
        h[0, 2] += g
        qj = jet_normalize(h)
        q, qdot, qddot = qj[0], qj[1], 2.0 * qj[2]
        f = (mQ + mL) * h[0] + mQ * L * qddot
        Om, _ = reference_attitude_feedforward(ref, yaw, mQ, mL, L, g)
        x[ly.RL : ly.RL + 3] = ref[0]
        x[ly.VL : ly.VL + 3] = ref[1]
        x[ly.RQ : ly.RQ + 3] = ref[0] + L * q
        x[ly.VQ : ly.VQ + 3] = ref[1] + L * qdot
        x[ly.ROT : ly.ROT + 9] = desired_rotation(f / np.linalg.norm(f), yaw).ravel()
        x[ly.OMG : ly.OMG + 3] = Om
    spec = plant_spec(lp.model)
    if spec.n_actuator or lp.Gn[ly.G_MOTOR_AWARE] != 0.0:
        from slungload.models.design import allocate

        v = lp.control(t, x)
        w, _ = allocate(float(v[0]), v[1:4].copy(), lp.Pc)
        x[ly.CM : ly.CM + 4] = w  # the lead at rest: its model at the speeds asked
        x[ly.CF : ly.CF + 3] = v[4:7] if lp.filtered else 0.0  # the filter at rest on it
        x[ly.CF + 3 : ly.CF + 6] = 0.0
        if lp.Gn[ly.G_TOBS] > 0.0:  # the torque observer at rest (its z where dz/dt = 0)
            from slungload.models.design import rotor_wrench

            J = lp.Pc[ly.P_JXX : ly.P_JXX + 3]
            Om = x[ly.OMG : ly.OMG + 3]
            tm = rotor_wrench(w, lp.Pc)[1] - np.cross(Om, J * Om)
            x[ly.XR : ly.XR + 3] = J * Om + tm / lp.Gn[ly.G_TOBS]
        if lp.Gn[ly.G_FOBS] > 0.0:  # the force observer at rest (dz/dt = 0, MA6)
            from slungload.controllers.motor_aware import (
                force_observer_gain,
                force_observer_rate,
                phase_time,
            )

            tau = phase_time(t, lp.t_switch, lp.flags)
            x[ly.XF] = 0.0  # then the rate is k p + the rest, zero at z = rate / k
            k = force_observer_gain(lp.flags, lp.Gn, tau)
            x[ly.XF] = force_observer_rate(x, lp.flags, lp.Gn, lp.Pc, tau) / k
        if spec.n_actuator:  # the actuators at rest at the speeds asked
            x[ly.NX :] = spec.actuator_trim(w, lp.P)
    return x, t, desc


def linearise(m: Mission, model: str, trim: str, newton_tol: float = 1e-10) -> Linearisation:
    """Linearise the sampled closed loop of mission ``m`` on ``model`` at ``trim``.

    Parameters
    ----------
    m : Mission
        The mission, with the gains to analyse.
    model : str
        Plant model.
    trim : {"slack-hover", "taut-hover", "transport-peak"}
        Where (module doc).
    newton_tol : float, optional
        Hovers: the closed-loop vector field's norm (in the chart's units) at which the
        equilibrium counts as found. Default: 1e-10.

    Returns
    -------
    Linearisation
        ``A``, ``B`` (continuous plant), ``K`` (controller), the chart, ``dt`` (s) and the
        delay (periods), and the Jacobians' error estimates.
    """
    if trim not in TRIMS:
        raise ValueError(f"trim: must be one of {', '.join(TRIMS)} (got {trim!r})")
    if msg := margins_error(m, model):
        raise MissionError(msg)
    lp = _Loop(m, model, trim)
    x, t, desc = _reference_state(lp, trim)
    taut = trim != "slack-hover"
    aware = lp.Gn[ly.G_MOTOR_AWARE] != 0.0
    integral = lp.Gn[ly.G_KI_L] > 0.0 if taut else aware and lp.Gn[ly.G_KI_Q] > 0.0
    slots, mot_steps = _motor_slots(lp.P, model, lp.Gn)
    # a plug-in controller's own states, while they are on (the trim's Newton finds theirs)
    from slungload.controllers.compiled import controller_spec

    spec = controller_spec(m.controller.name)
    own: dict[int, str] = {}
    if spec.states_on(m.controller.options):
        own = {ly.XC + i: "own_" + n.split(" ")[0] for i, n in enumerate(spec.states)}
        slots, mot_steps = [*slots, *own], [*mot_steps, *[1e-3] * len(own)]
    L = float(lp.Pc[ly.P_LEN])

    def make_chart(xs: np.ndarray) -> Chart:
        return Chart(xs, taut, L, integral, slots, mot_steps, own)

    chart = make_chart(x)
    frozen = trim == "transport-peak"
    residual = 0.0
    if not frozen:  # Newton's method on the closed-loop vector field (continuous)
        for _ in range(30):

            def g_cl(xi: np.ndarray, c: Chart = chart) -> np.ndarray:
                xx = c.state(xi)
                return c.pushforward(xx, lp.deriv(t, xx, lp.control(t, xx)))

            r0 = g_cl(np.zeros(chart.n))
            residual = float(np.linalg.norm(r0))
            if residual < newton_tol:
                break
            J, _ = jacobian(g_cl, np.zeros(chart.n), chart.steps * 0.1, levels=1)
            step = np.linalg.solve(J, -r0)
            chart = make_chart(chart.state(step))
        x = chart.x
    v_star = lp.control(t, x)

    def g_x(xi: np.ndarray) -> np.ndarray:
        xx = chart.state(xi)
        return chart.pushforward(xx, lp.deriv(t, xx, v_star))

    def g_v(v: np.ndarray) -> np.ndarray:
        return chart.pushforward(x, lp.deriv(t, x, v))

    def c_x(xi: np.ndarray) -> np.ndarray:
        return lp.control(t, chart.state(xi))

    z = np.zeros(chart.n)
    A, eA = jacobian(g_x, z, chart.steps)
    vs = np.array([max(abs(v_star[0]), 1.0)] + [0.1] * (len(v_star) - 1)) * 1e-2
    B, eB = jacobian(lambda dv: g_v(v_star + dv), np.zeros(len(v_star)), vs)
    K, eK = jacobian(c_x, z, chart.steps)
    info = {
        "rotor_speeds_rad_s": _rotor_speeds(lp, x, v_star),
        "quadrotor_position_m": x[ly.RQ : ly.RQ + 3].tolist(),
        "load_position_m": x[ly.RL : ly.RL + 3].tolist(),
        "tilt_deg": math.degrees(math.acos(max(-1.0, min(1.0, x[ly.ROT + 8])))),
        "wrench": v_star[:4].tolist(),
    }
    return Linearisation(
        trim=trim, description=desc, model=model, t=float(t), frozen=frozen, chart=chart,
        A=A, B=B, K=K, v_star=v_star, dt=lp.dt, delay=lp.delay, err_A=eA, err_B=eB, err_K=eK,
        trim_residual=residual, info=info,
    )  # fmt: skip


def wind_input(m: Mission, model: str, lin: Linearisation, speed_m_s: float = 2.0) -> np.ndarray:
    """The plant's response to a steady horizontal wind at ``lin``'s trim, on its chart.

    The secant ``(f(W + s e_a) - f(W)) / s`` of the chart's derivative (the plant's vector
    field, :meth:`Chart.pushforward`) at the trim's state and wrench, for a wind of speed
    ``s`` along ``e_x`` and ``e_y`` added to the mission's own: the input of a wind switched
    on (the plant's aerodynamics are not linear in the wind: [S1]'s rotor forces and the
    load's drag). The state and the wrench are held, so the controller's reaction is the
    loop's, not this input's.

    Parameters
    ----------
    m : Mission
        The mission ``lin`` was made from.
    model : str
        Its plant model.
    lin : Linearisation
        The loop (:func:`linearise`).
    speed_m_s : float, optional
        The wind's speed ``s`` (m/s), > 0. Default: 2.

    Returns
    -------
    numpy.ndarray
        Shape (chart size, 2): the chart's derivative per m/s of wind along x, then y.
    """
    if not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise ValueError(f"speed_m_s: must be > 0 m/s (got {speed_m_s})")
    lp = _Loop(m, model, lin.trim)
    x, ch = lin.chart.x, lin.chart
    W0 = np.array(lp.W, dtype=float)
    f0 = ch.pushforward(x, lp.deriv(lin.t, x, lin.v_star))
    cols = []
    for a in range(2):
        lp.W = W0.copy()
        lp.W[:, a] += speed_m_s
        cols.append((ch.pushforward(x, lp.deriv(lin.t, x, lin.v_star)) - f0) / speed_m_s)
    lp.W = W0
    return np.array(cols).T


def _rotor_speeds(lp: _Loop, x: np.ndarray, v: np.ndarray) -> list[float]:
    from slungload.models.design import allocate

    w, _ = allocate(float(v[0]), v[1:4].copy(), lp.Pc)
    return [float(s) for s in w]


def _relative_error(J: np.ndarray, E: np.ndarray) -> float:
    scale = np.max(np.abs(J)) or 1.0
    return float(np.max(E) / scale)


def analyse(lin: Linearisation) -> dict[str, Any]:
    """Margins per channel and closed-loop poles of one :class:`Linearisation`.

    Parameters
    ----------
    lin : Linearisation
        The linearised sampled loop.

    Returns
    -------
    dict of str to Any
        JSON-ready: ``trim``, ``description``, ``t_s`` (s), ``frozen_reference``,
        ``loops`` (one :class:`LoopMargins` per channel of :data:`CHANNELS`), ``poles``
        (:func:`closed_loop_poles`), ``stable`` (every closed-loop ``|z| < 1``), the
        Jacobians' relative error estimates and the trim's state summary.
    """
    return analyse_gain(lin, lin.K)


def analyse_gain(lin: Linearisation, K: np.ndarray) -> dict[str, Any]:
    """:func:`analyse` of ``lin``'s plant closed by another controller gain ``K``.

    Parameters
    ----------
    lin : Linearisation
        The linearised plant (``A``, ``B``, chart, control period and delay).
    K : numpy.ndarray
        The controller ``v = v* + K ξ`` on ``lin``'s chart, shape ``lin.K.shape``
        (e.g. a state feedback, :mod:`slungload.analysis.state_feedback`).

    Returns
    -------
    dict of str to Any
        As :func:`analyse`; its ``jacobian_relative_error`` of ``K`` is ``lin``'s.
    """
    K = np.asarray(K, dtype=float)
    if K.shape != lin.K.shape:
        raise ValueError(f"K: must have shape {lin.K.shape} (got {K.shape})")
    Phi, Gam, Cout = sampled_loop(lin.A, lin.B, K, lin.dt, lin.delay)
    loops = []
    for i, name in enumerate(CHANNELS):
        Lm = loop_margins(broken_loop(Phi, Gam, Cout, i, lin.dt))
        loops.append({"channel": name, **Lm.as_dict()})
    Acl = Phi + Gam @ Cout
    poles = closed_loop_poles(Acl, lin.dt, lin.groups())
    zs = np.linalg.eigvals(Acl)
    return {
        "trim": lin.trim,
        "description": lin.description,
        "t_s": lin.t,
        "frozen_reference": lin.frozen,
        "states": lin.chart.n + lin.B.shape[1] * lin.delay,
        "stable": bool(np.all(np.abs(zs) < 1.0)),
        "spectral_radius": float(np.max(np.abs(zs))),
        "trim_residual": lin.trim_residual,
        "jacobian_relative_error": {
            "A": _relative_error(lin.A, lin.err_A),
            "B": _relative_error(lin.B, lin.err_B),
            "K": _relative_error(lin.K, lin.err_K),
        },
        "trim_state": lin.info,
        "loops": loops,
        "poles": poles,
    }


def mission_margins(m: Mission, model: str, trims: Sequence[str] = TRIMS) -> dict[str, Any]:
    """Loop analysis of mission ``m`` (its gains) on ``model`` at each of ``trims``.

    Parameters
    ----------
    m : Mission
        The mission, with the gains to analyse.
    model : str
        Plant model.
    trims : sequence of str, optional
        The trims to analyse (as in :func:`linearise`). Default: :data:`TRIMS`,
        ``("slack-hover", "taut-hover", "transport-peak")``.

    Returns
    -------
    dict
        A JSON-ready dict with the model, the control period (s), the sensor delay
        (periods), the method, and one :func:`analyse` entry per trim under ``"trims"``.
    """
    if msg := margins_error(m, model):
        raise MissionError(msg)
    out = []
    for trim in trims:
        out.append(analyse(linearise(m, model, trim)))
    return {
        "model": model,
        "control_period_s": m.integration.control_period,
        "sensor_delay_periods": int(round(m.sensors.delay / m.integration.control_period)),
        "method": (
            "sampled loop: plant Jacobians (central differences, Richardson) ZOH-discretised"
            " at the control period, controller static, sensor delay as z^-n on its outputs;"
            " loop broken at the plant input (U, tau) one channel at a time, the others"
            " closed; OS4 byte quantisation (and the motor-aware controller's rounding to it) off;"
            " transport-peak about the frozen reference"
        ),
        "trims": out,
    }
