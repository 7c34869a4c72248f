"""What the controller measures: the true state, delayed and with white noise.

A ring buffer of the states at the last control periods gives the delay (a whole
number of periods); Gaussian noise of the set standard deviations is added to the
positions and velocities of both bodies, to the attitude (a random small rotation)
and to the body rates. The hybrid mode (taut, on the surface) is known exactly. The
noise comes from numba's generator, seeded at the start of every run
(``sensors.seed``), so a run repeats exactly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.models.layout import (
    OMG,
    RL,
    ROT,
    RQ,
    S_DELAY,
    S_NATT,
    S_NPOS,
    S_NRATE,
    S_NVEL,
    S_SEED,
    VL,
    VQ,
    XI,
    XR,
)


@njit_noalloc
def sensors_active(S):
    return S[S_DELAY] > 0 or S[S_NPOS] > 0 or S[S_NVEL] > 0 or S[S_NATT] > 0 or S[S_NRATE] > 0


@njit(cache=True)
def start_sensors(x0, S):
    """Seed the noise and return the delay buffer, filled with the initial state."""
    np.random.seed(int(S[S_SEED]))
    n = int(S[S_DELAY]) + 1
    buf = np.empty((n, x0.shape[0]))
    for k in range(n):
        for i in range(x0.shape[0]):
            buf[k, i] = x0[i]
    return buf


#: rows of 3 of scratch that :func:`measure_into` needs
MEASURE_ROWS = 9


@njit(cache=True)
def measure(x, buf, tick, S):
    """The state the controller sees at control period ``tick``."""
    xm = np.empty(x.shape[0])
    measure_into(x, buf, tick, S, xm, np.empty((MEASURE_ROWS, 3)))
    return xm


@njit_noalloc
def record_state(x, buf, tick):
    """Put the true state of control period ``tick`` into the delay buffer ``buf``
    (what the sensors see of it comes out ``S_DELAY`` periods later)."""
    k = tick % buf.shape[0]
    for i in range(x.shape[0]):
        buf[k, i] = x[i]


@njit_noalloc
def measure_into(x, buf, tick, S, xm, scratch):
    """:func:`measure` written into ``xm`` (the state's length); ``scratch`` has
    ``MEASURE_ROWS`` rows of 3."""
    record_state(x, buf, tick)
    k1 = (tick + 1) % buf.shape[0]
    for i in range(x.shape[0]):
        xm[i] = buf[k1, i]
    # the controller's own states (its integrator, the motor-aware controller's motor
    # model, command filter and torque estimate) are not measured: it reads them as
    # they are now
    for i in range(XI, XR + 3):
        xm[i] = x[i]
    sp = S[S_NPOS]
    sv = S[S_NVEL]
    if sp > 0.0 or sv > 0.0:
        for i in range(3):
            xm[RQ + i] += sp * np.random.standard_normal()
            xm[RL + i] += sp * np.random.standard_normal()
            xm[VQ + i] += sv * np.random.standard_normal()
            xm[VL + i] += sv * np.random.standard_normal()
    sa = S[S_NATT]
    if sa > 0.0:
        a0 = sa * np.random.standard_normal()
        a1 = sa * np.random.standard_normal()
        a2 = sa * np.random.standard_normal()
        th = np.sqrt(a0**2 + a1**2 + a2**2)
        K = scratch[0:3]  # hat(a)
        E = scratch[3:6]
        Rn = scratch[6:9]
        K[0, 0], K[0, 1], K[0, 2] = 0.0, -a2, a1
        K[1, 0], K[1, 1], K[1, 2] = a2, 0.0, -a0
        K[2, 0], K[2, 1], K[2, 2] = -a1, a0, 0.0
        for i in range(3):
            for j in range(3):
                E[i, j] = 1.0 if i == j else 0.0
        # E = exp(K) by Rodrigues' formula; R <- R E (a rotation about a random axis)
        if th > 0.0:
            s1 = np.sin(th) / th
            s2 = (1.0 - np.cos(th)) / (th * th)
            for i in range(3):
                for j in range(3):
                    KK = K[i, 0] * K[0, j] + K[i, 1] * K[1, j] + K[i, 2] * K[2, j]
                    E[i, j] = E[i, j] + s1 * K[i, j] + s2 * KK
        for i in range(3):
            for j in range(3):
                Rn[i, j] = (
                    xm[ROT + 3 * i] * E[0, j]
                    + xm[ROT + 3 * i + 1] * E[1, j]
                    + xm[ROT + 3 * i + 2] * E[2, j]
                )
        for i in range(3):
            for j in range(3):
                xm[ROT + 3 * i + j] = Rn[i, j]
    sr = S[S_NRATE]
    if sr > 0.0:
        for i in range(3):
            xm[OMG + i] += sr * np.random.standard_normal()
