"""Shared fixtures: one flight of the paper's mission per test session and state builders;
the property tests' Hypothesis profile."""

from __future__ import annotations

import os
import resource

import numpy as np
import pytest
from hypothesis import settings

from slungload import default_mission, fly
from slungload.models import layout as ly

# Property tests draw the same examples on every run, so a run (and CI) is repeatable;
# HYPOTHESIS_PROFILE=explore draws fresh ones, to look for new counterexamples.
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


# --- CPU time of the quick part and of the slow part (printed at the end) ------------
_CPU = {"quick": 0.0, "slow": 0.0}


def _cpu_s() -> float:
    """CPU seconds of this process and of the subprocesses it has waited for."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    t0 = _cpu_s()
    try:
        return (yield)
    finally:
        _CPU["slow" if item.get_closest_marker("slow") else "quick"] += _cpu_s() - t0


def pytest_sessionfinish(session, exitstatus):
    # an xdist worker hands its CPU times to the controller (pytest_testnodedown below)
    out = getattr(session.config, "workeroutput", None)
    if out is not None:
        out["slungload_cpu"] = (_CPU["quick"], _CPU["slow"], _cpu_s())


class _WorkersCPU:
    """Collects the CPU times of xdist's workers (registered only when xdist runs)."""

    def __init__(self) -> None:
        self.times: list[tuple[float, float, float]] = []

    def pytest_testnodedown(self, node, error):
        t = getattr(node, "workeroutput", {}).get("slungload_cpu")
        if t is not None:
            self.times.append(t)


_WORKERS = _WorkersCPU()


def pytest_configure(config):
    if config.pluginmanager.hasplugin("xdist"):
        config.pluginmanager.register(_WORKERS, "slungload-workers-cpu")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    q, s, total = _CPU["quick"], _CPU["slow"], _cpu_s()
    if _WORKERS.times:  # the workers are this process's children: count each once
        own = resource.getrusage(resource.RUSAGE_SELF)
        total = own.ru_utime + own.ru_stime
    for wq, ws, wt in _WORKERS.times:
        q, s, total = q + wq, s + ws, total + wt
    if q or s:
        workers = f", {len(_WORKERS.times)} workers" if _WORKERS.times else ""
        terminalreporter.write_line(
            f"CPU time: {q:.0f} s in the tests a default quick run takes "
            f"(pytest -m 'not slow'), {s:.0f} s in the slow ones, {total:.0f} s in all "
            f"(the test processes and their subprocesses, compilation included{workers})"
        )


@pytest.fixture(scope="session")
def paper_mission():
    return default_mission()


@pytest.fixture(scope="session")
def paper_flight(paper_mission):
    """The paper's mission on the design model, published gains (Tables 1-2)."""
    return fly(paper_mission)


def rotation(axis, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis (Rodrigues)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def hanging_state(
    rL=(0.0, 0.0, 0.5),
    q=(0.0, 0.0, 1.0),
    L: float = 1.0,
    vL=(0.0, 0.0, 0.0),
    omega_L=(0.0, 0.0, 0.0),
    R=None,
    Omega=(0.0, 0.0, 0.0),
    phase: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """A taut state: load at ``rL``, quadrotor at ``rL + L q`` moving rigidly with it."""
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q)
    x = np.zeros(ly.NX)
    x[ly.RL : ly.RL + 3] = rL
    x[ly.VL : ly.VL + 3] = vL
    x[ly.RQ : ly.RQ + 3] = np.asarray(rL) + L * q
    x[ly.VQ : ly.VQ + 3] = np.asarray(vL) + L * np.cross(omega_L, q)
    x[ly.ROT : ly.ROT + 9] = (np.eye(3) if R is None else np.asarray(R)).ravel()
    x[ly.OMG : ly.OMG + 3] = Omega
    flags = np.zeros(ly.NF, dtype=np.int64)
    flags[ly.F_PHASE] = phase
    flags[ly.F_TAUT] = 1
    return x, flags
