"""The OS4 evaluation model (Bouabdallah 2007; EPFL OS4 simulator V1.1 [S1]).

Blade-element rotor aerodynamics with inflow and advance ratio (thrust, hub force,
drag moment, rolling moment), body drag, rotor-plane offset ``h`` above the centre
of mass, the rotors' gyroscopic torque and their inertia reaction in yaw, buoyancy,
and motor dynamics: the identified transfer function of [S1] with the byte
quantisation and saturation of the motor modules, or a first-order motor, or ideal
motors. Sources ([S1], [S3]) and the choices made are in docs/model-choices.md.

Two rotor inflows (``[os4] inflow``, slot ``P_INFLOW``):

- ``"momentum"`` (default, physical): each rotor's induced velocity solves Glauert's
  momentum equation ``v_i = T / (2ρA √(V² + (v_z + v_i)²))`` at that rotor's own speed
  and hub air velocity (``R^T(v_Q - v_wind) + Ω × r_i``), with the thrust, hub force,
  drag moment and rolling moment the exact blade-element integrals over radius and
  azimuth at that inflow (:func:`rotor_loads_t`, derived in docs/rotor-inflow.md);
  the axial motion of the discs is in the inflow, so no flat-plate drag of the discs
  is added;
- ``"s1"``: [S1]'s formulas as published (:func:`blade_element_coefficients`), with
  its rolling-moment sign and its flat-plate drag of the discs.

Rotor numbering, positions and spins are the paper's (eq. 1): rotor 1 on +y, 2 on -x,
3 on -y, 4 on +x, rotors 1 and 3 spinning about +z. [S1] numbers its rotors the other
way round (its 1, 2, 3, 4 are the paper's 4, 3, 2, 1 — same positions and spins), so
each of [S1]'s sums appears here as the same physical sum. Every moment is computed as
``r × F`` in the body frame rather than [S1]'s small-angle Euler-rate form.

The cable and the surface act through :mod:`slungload.models.contact`, exactly as on
the design model (the cable attaches at the centre of mass, assumption 4).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.geometry import rot_apply_t, rot_apply_transpose_t
from slungload.models import layout as ly
from slungload.models.design import physical_parameters, rigid_body_rates
from slungload.models.layout import (
    INFLOW_S1,
    MOT,
    MOTOR_FIRST_ORDER,
    MOTOR_IDEAL,
    OMG,
    P_AHUB,
    P_ARM,
    P_BINMAX,
    P_BINMIN,
    P_BUOY,
    P_CDBLADE,
    P_CX,
    P_CY,
    P_CZ,
    P_G,
    P_HROT,
    P_INFLOW,
    P_JROT,
    P_LIFTSLOPE,
    P_ML,
    P_MOTOR,
    P_MQ,
    P_OMH,
    P_QUANT,
    P_RHO,
    P_RROT,
    P_SHI,
    P_SIGMA,
    P_SLO,
    P_TAUM,
    P_TF,
    P_THETA0,
    P_THETATW,
    P_WINFLOW,
    ROT,
    VQ,
)
from slungload.models.spec import Plant

if TYPE_CHECKING:
    from slungload.config import Mission

# rotor positions (in units of the arm d) and spin directions (+1: about +z), eq. 1
ROTOR_XY = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])
ROTOR_SPIN = np.array([1.0, -1.0, 1.0, -1.0])


@njit(cache=True)
def motor_input(w_cmd, P):
    """What reaches each motor for commanded speeds ``w_cmd`` (rad/s).

    Transfer-function motor: the byte ``bin = (Ω_d + shi)/slo`` the motor module
    receives, rounded if quantised and saturated to ``[bin_min, bin_max]`` ([S1]).
    First-order and ideal motors: the speed command itself, saturated to the same range.
    """
    out = np.empty(4)
    motor_input_into(w_cmd, P, out)
    return out


@njit_noalloc
def motor_input_into(w_cmd, P, out):
    """:func:`motor_input` written into ``out`` (4,)."""
    slo = P[P_SLO]
    shi = P[P_SHI]
    for i in range(4):
        b = (w_cmd[i] + shi) / slo
        if P[P_QUANT] != 0.0:
            b = np.floor(b + 0.5)
        b = min(max(b, P[P_BINMIN]), P[P_BINMAX])
        out[i] = b if P[P_MOTOR] == 0.0 else slo * b - shi


@njit(cache=True)
def rotor_speeds(x, P):
    """Actual rotor speeds Ω_i (rad/s) from the motor states."""
    w = np.empty(4)
    rotor_speeds_into(x, P, w)
    return w


@njit_noalloc
def rotor_speeds_into(x, P, w):
    """:func:`rotor_speeds` written into ``w`` (4,)."""
    m = int(P[P_MOTOR])
    for i in range(4):
        k = MOT + 3 * i
        if m == 0:
            y = P[P_TF + 2] * x[k] + P[P_TF + 1] * x[k + 1] + P[P_TF] * x[k + 2]
            w[i] = P[P_SLO] * y - P[P_SHI]
        else:
            w[i] = x[k]


@njit(cache=True)
def motor_rates(x, w_cmd, P, dx):
    """Motor state derivatives (fills ``dx``); returns ``Ω̇_i`` (rad/s²).

    Transfer function ``G(s) = (b2 s² + b1 s + b0)/(s³ + a2 s² + a1 s + a0)`` from the
    byte command to the speed in byte units, in controllable canonical form
    ``ż1 = z2, ż2 = z3, ż3 = -a0 z1 - a1 z2 - a2 z3 + bin``, ``y = b0 z1 + b1 z2 + b2 z3``.
    """
    wdot = np.empty(4)
    motor_rates_into(x, w_cmd, P, dx, wdot, np.empty(4))
    return wdot


@njit_noalloc(forceinline=True)
def motor_rates_into(x, w_cmd, P, dx, wdot, u):
    """:func:`motor_rates` writing ``Ω̇_i`` into ``wdot`` (4,); ``u`` (4,) receives
    :func:`motor_input`."""
    motor_input_into(w_cmd, P, u)
    m = int(P[P_MOTOR])
    b2, b1, b0 = P[P_TF], P[P_TF + 1], P[P_TF + 2]
    a2, a1, a0 = P[P_TF + 3], P[P_TF + 4], P[P_TF + 5]
    for i in range(4):
        k = MOT + 3 * i
        if m == 0:
            z1, z2, z3 = x[k], x[k + 1], x[k + 2]
            z3dot = -a0 * z1 - a1 * z2 - a2 * z3 + u[i]
            dx[k] = z2
            dx[k + 1] = z3
            dx[k + 2] = z3dot
            wdot[i] = P[P_SLO] * (b0 * z2 + b1 * z3 + b2 * z3dot)
        else:
            if m == MOTOR_FIRST_ORDER:
                wdot[i] = (u[i] - x[k]) / P[P_TAUM]
            else:  # MOTOR_IDEAL: the state follows the command at once (no lag)
                wdot[i] = 0.0
            dx[k] = wdot[i]
            dx[k + 1] = 0.0
            dx[k + 2] = 0.0


@njit_noalloc
def blade_element_coefficients(vb, P):
    """``(Ct, Chx, Chy, Cq, Crx, Cry)`` of every rotor for body velocity ``vb`` (m/s).

    [S1]: ``V = |v_xy|``, inflow ``v1 = √(-V²/2 + √((V²/2)² + (w/(2ρA))²))``,
    ``λ = (v1 + v_z)/(Ω_H R)``, ``μ = V/(Ω_H R)``, ``μ_x = v_x/(Ω_H R)``, ...
    """
    R = P[P_RROT]
    A = np.pi * R * R
    rho = P[P_RHO]
    sa = P[P_SIGMA] * P[P_LIFTSLOPE]
    a = P[P_LIFTSLOPE]
    th0 = P[P_THETA0]
    thtw = P[P_THETATW]
    Cd = P[P_CDBLADE]
    tip = P[P_OMH] * R
    V2 = vb[0] * vb[0] + vb[1] * vb[1]
    wi = P[P_WINFLOW] / (2.0 * rho * A)
    v1 = np.sqrt(-0.5 * V2 + np.sqrt(0.25 * V2 * V2 + wi * wi))
    lam = (v1 + vb[2]) / tip
    mu2 = V2 / (tip * tip)
    mux = vb[0] / tip
    muy = vb[1] / tip
    Ct = sa * ((1.0 / 6.0 + 0.25 * mu2) * th0 - (1.0 + mu2) * thtw / 8.0 - 0.25 * lam)
    ch = Cd / (4.0 * a) + 0.25 * lam * (th0 - 0.5 * thtw)
    Chx = sa * mux * ch
    Chy = sa * muy * ch
    Cq = sa * ((1.0 + mu2) * Cd / (8.0 * a) + lam * (th0 / 6.0 - thtw / 8.0 - 0.25 * lam))
    cr = th0 / 6.0 - thtw / 8.0 - lam / 8.0
    Crx = -sa * mux * cr
    Cry = -sa * muy * cr
    return Ct, Chx, Chy, Cq, Crx, Cry


@njit(cache=True)
def os4_wrench(x, w, wdot, P, v_wind, health):
    """Forces on quadrotor and load (N, inertial) and body torque (N m), OS4 model.

    ``w``, ``wdot``: actual rotor speeds (rad/s) and their rates (rad/s²).
    ``v_wind`` (m/s, inertial): the rotors and the body see the air-relative velocity
    ``v_Q - v_wind``. ``health[i]``: fraction of rotor i's aerodynamic forces and
    moments that remain (1: intact; a damaged propeller at unchanged speed, so its
    gyroscopic effect stays). The load's weight only; its drag is added by the plant.
    Returns ``(FQ, FL, tau)``.
    """
    FQ, FL, tau = os4_wrench_t(x, w, wdot, P, v_wind, health)
    return np.array(FQ), np.array(FL), np.array(tau)


@njit_noalloc(forceinline=True)
def os4_wrench_t(x, w, wdot, P, v_wind, health):
    """:func:`os4_wrench` returning 3-tuples (nothing allocated); ``R`` is read from the
    row-major state directly. Dispatches on ``P[P_INFLOW]`` (module doc)."""
    if P[P_INFLOW] == INFLOW_S1:
        return os4_wrench_s1_t(x, w, wdot, P, v_wind, health)
    return os4_wrench_momentum_t(x, w, wdot, P, v_wind, health)


@njit_noalloc
def os4_wrench_s1_t(x, w, wdot, P, v_wind, health):
    """:func:`os4_wrench_t` with [S1]'s inflow, rolling-moment sign and disc drag."""
    v0 = x[VQ] - v_wind[0]
    v1 = x[VQ + 1] - v_wind[1]
    v2 = x[VQ + 2] - v_wind[2]
    vb = rot_apply_transpose_t(x, ROT, v0, v1, v2)  # body-frame air velocity
    Ct, Chx, Chy, Cq, Crx, Cry = blade_element_coefficients(vb, P)
    R = P[P_RROT]
    A = np.pi * R * R
    rho = P[P_RHO]
    kF = rho * A * R * R  # force per (rad/s)^2 per unit coefficient
    kM = kF * R  # moment
    d = P[P_ARM]
    h = P[P_HROT]
    Fb0 = 0.0
    Fb1 = 0.0
    Fb2 = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    hr = 0.0  # rotors' angular momentum about body z / J_r
    hr_dot = 0.0
    for i in range(4):
        w2 = health[i] * w[i] * abs(w[i])
        T = Ct * kF * w2
        Hx = Chx * kF * w2
        Hy = Chy * kF * w2
        s = ROTOR_SPIN[i]
        rx = d * ROTOR_XY[i, 0]
        ry = d * ROTOR_XY[i, 1]
        # force (-Hx, -Hy, T) at r = (rx, ry, h):  r × F
        Fb0 -= Hx
        Fb1 -= Hy
        Fb2 += T
        t0 += ry * T + h * Hy
        t1 += -h * Hx - rx * T
        t2 += -rx * Hy + ry * Hx
        # drag and rolling moments react against the spin
        t0 -= s * Crx * kM * w2
        t1 -= s * Cry * kM * w2
        t2 -= s * Cq * kM * w2
        hr += s * w[i]
        hr_dot += s * wdot[i]
    # rotor-disc friction against roll and pitch rates ([S1]), after the gyroscopic
    # torque; the discs also drag as flat plates along world z
    kf = 0.5 * P[P_CZ] * A * rho * d * d * 2.0
    return airframe_wrench_t(
        x, (Fb0, Fb1, Fb2), (t0, t1, t2), hr, hr_dot, (v0, v1, v2), P, kf, 4.0 * A + P[P_AHUB]
    )


@njit_noalloc(forceinline=True)
def airframe_wrench_t(x, Fb, t, hr, hr_dot, v_air, P, disc_friction, z_area):
    """What every inflow shares, added to the rotors' body-frame force ``Fb`` (N) and
    moment ``t`` (N m): the rotors' gyroscopic torque ``-Ω × (J_r Σ s_i Ω_i e3)`` and
    spin-up reaction ``-J_r Σ s_i Ω̇_i`` about z (``hr``, ``hr_dot``: ``Σ s_i Ω_i`` and
    its rate), [S1]'s disc friction ``-disc_friction Ω|Ω|`` on roll and pitch (0 for the
    momentum inflow), body drag ``-½ρ C_i A_i v_i|v_i|`` per world axis on the air
    velocity ``v_air`` (hub area sideways, ``z_area`` along z), buoyancy and weight.
    Returns ``(F_Q, F_L, τ)``."""
    Om0 = x[OMG]
    Om1 = x[OMG + 1]
    t0, t1, t2 = t
    Jr = P[P_JROT]
    t0 -= Jr * hr * Om1
    t1 += Jr * hr * Om0
    t2 -= Jr * hr_dot
    if disc_friction != 0.0:
        t0 -= disc_friction * Om0 * abs(Om0)
        t1 -= disc_friction * Om1 * abs(Om1)
    rho = P[P_RHO]
    Ac = P[P_AHUB]
    v0, v1, v2 = v_air
    FQ0, FQ1, FQ2 = rot_apply_t(x, ROT, Fb[0], Fb[1], Fb[2])
    FQ0 -= 0.5 * rho * P[P_CX] * Ac * v0 * abs(v0)
    FQ1 -= 0.5 * rho * P[P_CY] * Ac * v1 * abs(v1)
    FQ2 -= 0.5 * rho * P[P_CZ] * z_area * v2 * abs(v2)
    FQ2 += P[P_BUOY] - P[P_MQ] * P[P_G]
    FL = (0.0, 0.0, -P[P_ML] * P[P_G])
    return (FQ0, FQ1, FQ2), FL, (t0, t1, t2)


#: most iterations of the inflow solve (:func:`induced_flow_t`); it is bracketed, so a
#: finite input converges well within this (typically 4-7 Newton steps)
INFLOW_MAX_ITER = 60
#: the inflow solve stops when a step changes ``U`` by at most this (m/s) relative to
#: ``1 + |U|``
INFLOW_TOL = 1e-13
#: most Newton steps of the unbracketed first try (:func:`induced_flow_t`) before the
#: bracketed solve takes over
INFLOW_FAST_ITER = 12


@njit_noalloc(python=True)
def induced_flow_t(T0, kU, V2, vz, rhoA):
    """Axial flow ``U = v_z + v_i`` (m/s, down through the disc) solving Glauert's
    momentum equation ``2ρA (U - v_z) √(V² + U²) = T(U)`` with the blade-element
    thrust ``T(U) = T0 - kU U`` (N) linear in ``U`` (docs/rotor-inflow.md, eqs. R5-R7).

    ``V2``: squared edgewise air speed of the hub (m²/s²); ``vz``: its axial speed (m/s,
    positive climbing); ``rhoA = ρA`` (kg/m). Where the root is unique (R7: a thrusting
    rotor, ``T(v_z) > 0``, with ``kU > 2ρA max(-v_z, 0)``), plain Newton steps from the
    root without edgewise flow (the quadratic ``2ρA U² + (kU - 2ρA v_z) U - T0 = 0``)
    find it, at most :data:`INFLOW_FAST_ITER` of them; otherwise, or if they do not
    settle, the bracketed solve (:func:`bracketed_inflow_t`). Both stop when a step moves
    ``U`` by at most :data:`INFLOW_TOL` ``(1 + |U|)``. Returns ``(U, iterations)``, with
    ``U`` NaN (which the kernel's divergence check reports) if the solve did not
    converge.
    """
    Tz = T0 - kU * vz  # thrust with no induced velocity
    a = 2.0 * rhoA
    if Tz > 0.0 and kU > a * max(-vz, 0.0):
        b = kU - a * vz
        U = (-b + np.sqrt(b * b + 4.0 * a * T0)) / (2.0 * a)  # (T0 > kU vz >= 0 here)
        for it in range(INFLOW_FAST_ITER):
            r = np.sqrt(V2 + U * U)
            g = a * (U - vz) * r - (T0 - kU * U)
            dg = a * (r + (U - vz) * (U / r if r > 0.0 else 0.0)) + kU
            Un = U - g / dg
            if abs(Un - U) <= INFLOW_TOL * (1.0 + abs(Un)):
                return Un, it + 1
            U = Un
    return bracketed_inflow_t(T0, kU, V2, vz, rhoA)


@njit_noalloc(python=True)
def bracketed_inflow_t(T0, kU, V2, vz, rhoA):
    """The root of :func:`induced_flow_t`'s equation, bracketed first (R6), then found
    by Newton steps that fall back to bisection when they leave the bracket, at most
    :data:`INFLOW_MAX_ITER` of them; returns ``(U, iterations)`` (m/s), ``U`` NaN if the
    solve did not converge."""
    Tz = T0 - kU * vz  # thrust with no induced velocity
    if Tz == 0.0:
        return vz, 0
    if Tz > 0.0:  # a thrusting rotor: v_i > 0
        lo = vz
        hi = max(vz, 0.0) + 1.01 * np.sqrt(Tz / (2.0 * rhoA)) + 1e-9
    else:  # the flow alone pushes the disc (strong climb): v_i < 0
        hi = vz
        lo = vz - (1.01 * (-Tz) / kU + 1e-9)
    U = hi
    for it in range(INFLOW_MAX_ITER):
        r = np.sqrt(V2 + U * U)
        g = 2.0 * rhoA * (U - vz) * r - (T0 - kU * U)
        if g > 0.0:
            hi = U
        else:
            lo = U
        dr = U / r if r > 0.0 else 0.0
        dg = 2.0 * rhoA * (r + (U - vz) * dr) + kU
        Un = U - g / dg if dg > 0.0 else 0.5 * (lo + hi)
        if not (lo <= Un <= hi):
            Un = 0.5 * (lo + hi)
        if abs(Un - U) <= INFLOW_TOL * (1.0 + abs(Un)):
            return Un, it + 1
        U = Un
    return np.nan, INFLOW_MAX_ITER


@njit_noalloc(python=True)
def rotor_loads_t(w, vx, vy, vz, spin, health, P):
    """Loads on one rotor with the momentum inflow (docs/rotor-inflow.md, eqs. R1-R6).

    ``w``: rotor speed (rad/s, its magnitude is used); ``(vx, vy, vz)``: the hub's
    velocity relative to the air in the body frame (m/s); ``spin``: +1 about +z, -1
    about -z; ``health``: the fraction of the blade area that still works (the
    solidity is scaled by it, so the inflow follows). Rigid blades, uniform inflow,
    linear lift and constant profile drag, no reverse-flow correction.

    Returns ``(T, Hx, Hy, Q, Mx, My, U)``: thrust along body z (N), hub force in the
    body x and y (N, a vector: not negated by the caller), drag moment opposing the
    spin (N m, the body feels ``-spin Q`` about z), rolling moments about the body x
    and y (N m), and the axial flow ``U = v_z + v_i`` (m/s).
    """
    R = P[P_RROT]
    rhoA = P[P_RHO] * np.pi * R * R
    K = rhoA * P[P_SIGMA] * health
    a = P[P_LIFTSLOPE]
    th0 = P[P_THETA0]
    thtw = P[P_THETATW]
    Cd = P[P_CDBLADE]
    wr = abs(w) * R  # tip speed
    V2 = vx * vx + vy * vy
    c1 = 4.0 * th0 - 3.0 * thtw
    c2 = 2.0 * th0 - thtw
    T0 = K * a / 24.0 * (c1 * wr * wr + 3.0 * c2 * V2)
    kU = K * a / 4.0 * wr
    U, _ = induced_flow_t(T0, kU, V2, vz, rhoA)
    T = T0 - kU * U  # R1
    h = K / 8.0 * (-2.0 * Cd * wr - a * c2 * U)  # R2: H = h (vx, vy)
    Q = K * R / 24.0 * (3.0 * Cd * (wr * wr + V2) - 6.0 * a * U * U + a * c1 * U * wr)  # R3
    m = K * R * a * spin / 24.0 * (3.0 * U - c1 * wr)  # R4: M = m (vx, vy)
    return T, h * vx, h * vy, Q, m * vx, m * vy, U


@njit_noalloc(forceinline=True)
def hub_air_velocity_t(vb, x, rx, ry, h):
    """A rotor hub's velocity relative to the air in the body frame, ``v_b + Ω × r`` for
    the hub at ``r = (rx, ry, h)`` (m) and the body's air velocity ``vb`` (m/s)."""
    Om0 = x[OMG]
    Om1 = x[OMG + 1]
    Om2 = x[OMG + 2]
    return (vb[0] + Om1 * h - Om2 * ry, vb[1] + Om2 * rx - Om0 * h, vb[2] + Om0 * ry - Om1 * rx)


@njit_noalloc
def os4_wrench_momentum_t(x, w, wdot, P, v_wind, health):
    """:func:`os4_wrench_t` with the momentum inflow: every rotor's loads
    (:func:`rotor_loads_t`) at its own hub air velocity ``R^T(v_Q - v_wind) + Ω × r_i``,
    summed as ``r_i × F_i`` plus the drag and rolling moments; no disc drag (module doc)."""
    v0 = x[VQ] - v_wind[0]
    v1 = x[VQ + 1] - v_wind[1]
    v2 = x[VQ + 2] - v_wind[2]
    vb = rot_apply_transpose_t(x, ROT, v0, v1, v2)  # body-frame air velocity
    d = P[P_ARM]
    h = P[P_HROT]
    Fb0 = 0.0
    Fb1 = 0.0
    Fb2 = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    hr = 0.0  # rotors' angular momentum about body z / J_r
    hr_dot = 0.0
    for i in range(4):
        s = ROTOR_SPIN[i]
        rx = d * ROTOR_XY[i, 0]
        ry = d * ROTOR_XY[i, 1]
        hx, hy, hz = hub_air_velocity_t(vb, x, rx, ry, h)
        T, Hx, Hy, Q, Mx, My, _ = rotor_loads_t(w[i], hx, hy, hz, s, health[i], P)
        Fb0 += Hx
        Fb1 += Hy
        Fb2 += T
        # r × F for F = (Hx, Hy, T) at r = (rx, ry, h), then the rotor's own moments
        t0 += ry * T - h * Hy + Mx
        t1 += h * Hx - rx * T + My
        t2 += rx * Hy - ry * Hx - s * Q
        hr += s * w[i]
        hr_dot += s * wdot[i]
    # the discs' axial motion (climb, roll and pitch rates) is in each rotor's inflow:
    # no disc friction, and only the hub drags along z
    return airframe_wrench_t(
        x, (Fb0, Fb1, Fb2), (t0, t1, t2), hr, hr_dot, (v0, v1, v2), P, 0.0, P[P_AHUB]
    )


@njit_noalloc
def total_thrust_t(x, w, P, v_wind, health):
    """Sum of the rotors' thrusts along body z (N) at speeds ``w`` (rad/s), for the log:
    what :func:`os4_wrench_t` applies, for either inflow."""
    v0 = x[VQ] - v_wind[0]
    v1 = x[VQ + 1] - v_wind[1]
    v2 = x[VQ + 2] - v_wind[2]
    vb = rot_apply_transpose_t(x, ROT, v0, v1, v2)  # Rᵀ (v_Q - v_wind)
    U = 0.0
    if P[P_INFLOW] == INFLOW_S1:
        Ct, _, _, _, _, _ = blade_element_coefficients(vb, P)
        k = Ct * P[P_RHO] * np.pi * P[P_RROT] ** 4
        for i in range(4):
            U += k * health[i] * w[i] * abs(w[i])
        return U
    d = P[P_ARM]
    h = P[P_HROT]
    for i in range(4):
        hx, hy, hz = hub_air_velocity_t(vb, x, d * ROTOR_XY[i, 0], d * ROTOR_XY[i, 1], h)
        T, _, _, _, _, _, _ = rotor_loads_t(w[i], hx, hy, hz, ROTOR_SPIN[i], health[i], P)
        U += T
    return U


#: floats of scratch that :func:`os4_forces_into` needs
OS4_WORK = 12


@njit(cache=True)
def os4_forces(x, w_cmd, P, dx, v_wind, health):
    """Motor dynamics (fills the motor part of ``dx``) and the resulting wrench
    (:func:`os4_wrench`)."""
    FQ, FL, tau = os4_forces_into(x, w_cmd, P, dx, v_wind, health, np.empty(OS4_WORK))
    return np.array(FQ), np.array(FL), np.array(tau)


@njit_noalloc(forceinline=True)
def os4_forces_into(x, w_cmd, P, dx, v_wind, health, work):
    """:func:`os4_forces` with its scratch given (``OS4_WORK`` floats); returns the
    wrench as 3-tuples."""
    wdot = work[0:4]
    w = work[4:8]
    motor_rates_into(x, w_cmd, P, dx, wdot, work[8:12])
    if P[P_MOTOR] == MOTOR_IDEAL:
        motor_input_into(w_cmd, P, w)
    else:
        rotor_speeds_into(x, P, w)
    return os4_wrench_t(x, w, wdot, P, v_wind, health)


@njit_noalloc(forceinline=True)
def os4_plant_forces_into(x, w_cmd, u, P, dx, v_wind, health, work):
    """OS4 as a plant: the motors (their part of ``dx``), the rotors' and airframe's
    wrench (:func:`os4_forces_into`) and the attitude (eq. 3 and Euler's equation, into
    ``dx``). Returns ``(F_Q, F_L)`` (N, 3-tuples), the cable and the surface aside."""
    FQ, FL, tau = os4_forces_into(x, w_cmd, P, dx, v_wind, health, work)
    rigid_body_rates(x, tau, P, dx)
    return FQ, FL


@njit_noalloc
def os4_rotors_into(x, w_cmd, u, P, v_wind, health, w):
    """Actual rotor speeds into ``w`` (4,) (rad/s: the motor outputs, or what reaches
    ideal motors) and the blade-element thrust at the current air-relative inflow (N),
    for the log."""
    if P[P_MOTOR] == MOTOR_IDEAL:
        motor_input_into(w_cmd, P, w)
    else:
        rotor_speeds_into(x, P, w)
    return total_thrust_t(x, w, P, v_wind, health)


#: rotor speed (rad/s) at which the hover factors of the momentum inflow are evaluated;
#: in still air its thrust and drag moment go exactly with Ω² (λ is the same at any
#: speed), so any speed gives the same factors
_HOVER_PROBE_SPEED = 200.0


@njit(cache=True)
def hover_thrust_factor(P):
    """Blade-element thrust per (rad/s)² per rotor at hover, N s² (compare with c_T),
    for the inflow ``P[P_INFLOW]`` selects."""
    R = P[P_RROT]
    if P[P_INFLOW] == INFLOW_S1:
        Ct, _, _, _, _, _ = blade_element_coefficients((0.0, 0.0, 0.0), P)
        return Ct * P[P_RHO] * np.pi * R**4
    w = _HOVER_PROBE_SPEED
    T, _, _, _, _, _, _ = rotor_loads_t(w, 0.0, 0.0, 0.0, 1.0, 1.0, P)
    return T / (w * w)


@njit(cache=True)
def hover_drag_factor(P):
    """Blade-element drag moment per (rad/s)² per rotor at hover, N m s² (vs c_D), for
    the inflow ``P[P_INFLOW]`` selects."""
    R = P[P_RROT]
    if P[P_INFLOW] == INFLOW_S1:
        _, _, _, Cq, _, _ = blade_element_coefficients((0.0, 0.0, 0.0), P)
        return Cq * P[P_RHO] * np.pi * R**5
    w = _HOVER_PROBE_SPEED
    _, _, _, Q, _, _, _ = rotor_loads_t(w, 0.0, 0.0, 0.0, 1.0, 1.0, P)
    return Q / (w * w)


@njit(cache=True)
def motor_state_for_speed(w, P):
    """Motor states at rest at speed ``w`` (rad/s): the steady state of the motor."""
    z = np.zeros(3)
    if P[P_MOTOR] == 0.0:
        y = (w + P[P_SHI]) / P[P_SLO]
        z[0] = y / P[P_TF + 2]
    else:
        z[0] = w
    return z


# --- named parameter sets ------------------------------------------------------
#: Mass, arm, inertia, rotor inertia and lumped factors. [S1]: EPFL OS4 simulator V1.1
#: constants (glob.m); [S3]: the set quoted from Bouabdallah's papers.
PARAMETER_SETS: dict[str, dict[str, object]] = {
    "papers": {
        "mass": 0.65,  # kg [S3]
        "arm": 0.23,  # m [S3]
        "inertia": (7.5e-3, 7.5e-3, 1.3e-2),  # kg m^2 [S3]
        "rotor_inertia": 6e-5,  # kg m^2 [S3]
        "thrust_factor": 3.13e-5,  # N s^2 [S1], [S3]
        "drag_factor": 7.5e-7,  # N m s^2 [S1], [S3]
        "source": "Bouabdallah's papers, as quoted in [S3]",
    },
    "simulator-v1.1": {
        "mass": 0.53,  # kg [S1]
        "arm": 0.232,  # m [S1]
        "inertia": (6.228e-3, 6.228e-3, 1.121e-2),  # kg m^2 [S1]
        "rotor_inertia": 6e-5 + 4e-7 / 4,  # propeller + motor / gear ratio^2? [S1]: jp + jm/r
        "thrust_factor": 3.13e-5,
        "drag_factor": 7.5e-7,
        "source": "EPFL OS4 simulator V1.1 (2006), glob.m [S1]",
    },
}

#: Rotor, air and body constants shared by both sets ([S1] glob.m).
AERO = {
    "rotor_radius": 0.15,  # m
    "blades": 2,
    "chord": 0.0394,  # m
    "theta0": 0.2618,  # rad
    "theta_tw": 0.045,  # rad
    "lift_slope": 5.7,  # 1/rad
    "blade_drag": 0.052,
    "air_density": 1.293,  # kg/m^3 (the default of environment.air_density)
    "hub_area": 0.005,  # m^2
    "body_drag": (1.32, 1.32, 1.32),  # Cx, Cy, Cz
    "volume": 3.04e-4,  # m^3 (buoyancy)
    "byte_slope": 2.7542,  # rad/s per byte
    "byte_shift": 3.627,  # rad/s
    "byte_range": (10.0, 125.0),
    # identified motor G(s) = (b2 s^2 + b1 s + b0)/(s^3 + a2 s^2 + a1 s + a0), [S1] systema.mdl
    "motor_tf": (3.3928, -340.09, 39451.0, 74.387, 5589.7, 42107.0),
}


def os4_parameters(m: Mission) -> np.ndarray:
    """Plant parameters (layout ``P_*``) of the OS4 evaluation model.

    Parameters
    ----------
    m : Mission
        The mission, with its ``os4`` settings.

    Returns
    -------
    numpy.ndarray
        The parameter vector (layout ``P_*``, SI units).
    """
    o = m.os4
    ps = PARAMETER_SETS[o.parameter_set]
    ae = AERO
    P = physical_parameters(m)
    g = m.environment.gravity
    P[ly.P_MQ] = ps["mass"]
    P[ly.P_JXX : ly.P_JXX + 3] = ps["inertia"]
    P[ly.P_ARM] = ps["arm"]
    P[ly.P_CT] = ps["thrust_factor"]
    P[ly.P_CD] = ps["drag_factor"]
    R = ae["rotor_radius"]
    P[ly.P_RROT] = R
    P[ly.P_SIGMA] = ae["blades"] * ae["chord"] / (np.pi * R)
    P[ly.P_THETA0] = ae["theta0"]
    P[ly.P_THETATW] = ae["theta_tw"]
    P[ly.P_LIFTSLOPE] = ae["lift_slope"]
    P[ly.P_CDBLADE] = ae["blade_drag"]
    rho = m.environment.air_density
    P[ly.P_RHO] = rho
    P[ly.P_AHUB] = ae["hub_area"]
    P[ly.P_CX : ly.P_CZ + 1] = ae["body_drag"]
    P[ly.P_HROT] = o.rotor_plane_height
    P[ly.P_INFLOW] = {"momentum": ly.INFLOW_MOMENTUM, "s1": ly.INFLOW_S1}[o.inflow]
    P[ly.P_JROT] = ps["rotor_inertia"]
    P[ly.P_BUOY] = rho * g * ae["volume"]
    P[ly.P_WINFLOW] = ps["mass"] * g / 4.0
    P[ly.P_OMH] = np.sqrt(P[ly.P_WINFLOW] / ps["thrust_factor"])
    P[ly.P_MOTOR] = {
        "transfer-function": ly.MOTOR_TF,
        "first-order": ly.MOTOR_FIRST_ORDER,
        "ideal": ly.MOTOR_IDEAL,
    }[o.motor]
    P[ly.P_TAUM] = o.motor_time_constant * o.motor_time_scale
    P[ly.P_QUANT] = 1.0 if o.quantise else 0.0
    P[ly.P_SLO] = ae["byte_slope"]
    P[ly.P_SHI] = ae["byte_shift"]
    P[ly.P_BINMIN] = ae["byte_range"][0]
    # the highest whole byte not above rotor_speed_max (340.6 rad/s is byte 125 rounded)
    top = np.floor((o.rotor_speed_max + ae["byte_shift"]) / ae["byte_slope"] + 0.05)
    P[ly.P_BINMAX] = min(ae["byte_range"][1], top)
    P[ly.P_WMIN] = ae["byte_slope"] * P[ly.P_BINMIN] - ae["byte_shift"]
    P[ly.P_WMAX] = ae["byte_slope"] * P[ly.P_BINMAX] - ae["byte_shift"]
    tf = np.array(ae["motor_tf"], float)
    if o.motor_dc_gain == "unity":
        tf[:3] *= tf[5] / tf[2]  # numerator scaled so that G(0) = 1
    k = o.motor_time_scale
    if k != 1.0:
        # G(k s): every time constant times k, same DC gain. Monic again after dividing
        # by k^3: b2, b1, b0 -> b2/k, b1/k^2, b0/k^3 and a2, a1, a0 alike.
        tf = tf / np.array([k, k**2, k**3, k, k**2, k**3])
    P[ly.P_TF : ly.P_TF + 6] = tf
    return P


def os4_hover_speed(P: np.ndarray) -> float:
    """The rotor speed (rad/s) at which OS4 hovers in still air (buoyancy counted),
    for the inflow ``P[P_INFLOW]`` selects.

    Parameters
    ----------
    P : numpy.ndarray
        OS4's parameters (:func:`os4_parameters`).

    Returns
    -------
    float
        The hover speed (rad/s).
    """
    return float(np.sqrt((P[ly.P_MQ] * P[ly.P_G] - P[ly.P_BUOY]) / (4 * hover_thrust_factor(P))))


def os4_actuator_trim(w: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The 12 motor states at rest at rotor speeds ``w`` (rad/s), rotor by rotor.

    Parameters
    ----------
    w : numpy.ndarray
        Rotor speeds (4,) (rad/s).
    P : numpy.ndarray
        OS4's parameters.

    Returns
    -------
    numpy.ndarray
        The motor states (12,), 3 per rotor (:func:`motor_state_for_speed`).
    """
    return np.concatenate([motor_state_for_speed(float(w[i]), P) for i in range(4)])


def os4_linear_coordinates(P: np.ndarray) -> tuple[list[int], list[float]]:
    """The motor states that carry dynamics for the motor kind ``P[P_MOTOR]`` and their
    perturbation scales: 3 per rotor for the transfer function (1e-2 rad/s of speed
    each), 1 for a first-order motor, none for ideal motors.

    Parameters
    ----------
    P : numpy.ndarray
        OS4's parameters.

    Returns
    -------
    slots : list of int
        State slots (absolute).
    steps : list of float
        Their perturbation scales.
    """
    slots: list[int] = []
    steps: list[float] = []
    kind = int(P[ly.P_MOTOR])
    for i in range(4):
        k = ly.MOT + 3 * i
        if kind == ly.MOTOR_TF:
            for j, b in enumerate((P[ly.P_TF + 2], P[ly.P_TF + 1], P[ly.P_TF])):
                slots.append(k + j)
                steps.append(1e-2 / (P[ly.P_SLO] * abs(b)))
        elif kind == ly.MOTOR_FIRST_ORDER:
            slots.append(k)
            steps.append(1e-2)
    return slots, steps


OS4 = Plant(
    name="os4",
    summary="the OS4 evaluation model: blade-element rotors, motor dynamics, body drag",
    parameters=os4_parameters,
    n_actuator=ly.NX_OS4 - ly.NX,
    hover_speed=os4_hover_speed,
    actuator_trim=os4_actuator_trim,
    linear_coordinates=os4_linear_coordinates,
    default_gains="os4-state-feedback",
    n_work=OS4_WORK,
)
