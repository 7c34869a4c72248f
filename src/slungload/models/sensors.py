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

from slungload.geometry import hat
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
)


@njit(cache=True)
def sensors_active(S):
    return S[S_DELAY] > 0 or S[S_NPOS] > 0 or S[S_NVEL] > 0 or S[S_NATT] > 0 or S[S_NRATE] > 0


@njit(cache=True)
def start_sensors(x0, S):
    """Seed the noise and return the delay buffer, filled with the initial state."""
    np.random.seed(int(S[S_SEED]))
    n = int(S[S_DELAY]) + 1
    buf = np.empty((n, x0.shape[0]))
    for k in range(n):
        buf[k] = x0
    return buf


@njit(cache=True)
def measure(x, buf, tick, S):
    """The state the controller sees at control period ``tick``."""
    n = buf.shape[0]
    buf[tick % n] = x
    xm = buf[(tick + 1) % n].copy()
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
        a = np.empty(3)
        for i in range(3):
            a[i] = sa * np.random.standard_normal()
        th = np.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
        K = hat(a)
        E = np.eye(3)
        if th > 0.0:
            E = E + (np.sin(th) / th) * K + ((1.0 - np.cos(th)) / (th * th)) * (K @ K)
        R = xm[ROT : ROT + 9].copy().reshape((3, 3)) @ E
        for i in range(9):
            xm[ROT + i] = R.ravel()[i]
    sr = S[S_NRATE]
    if sr > 0.0:
        for i in range(3):
            xm[OMG + i] += sr * np.random.standard_normal()
    return xm
