"""One contract, every implementation (issue 19): the ways of flying a mission give the
same flight.

Two families, each checked against its first member:

- **the compiled controller** flying a short mission through the pick-up (a take-off,
  the slack-to-taut jerk, the phase switch), on the design model (also with gusts and a
  rotor fault) and on OS4 with sensor noise and delay: the kernel (``fly``), a batch of
  one in the caller's thread, a batch in two threads, a Monte Carlo study's rows and
  ``fly_reference`` (DOP853: events to 1e-8 s and positions to 1e-6 m, the fast path's
  published agreement; the others bit for bit);
- **a held input** (an agent's or a Python controller's) through a crash, with sensor
  noise and delay: ``Flight.step`` period by period, ``Flight.fly`` a frame at a time,
  the Gymnasium environment, and the compiled vector environment on one and on two
  threads (every state, bit for bit, and the observations of the three environments).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.models import layout as ly

SHORT = default_mission().with_updates(
    {"pull.duration": 3.0, "transport.duration": 3.0, "transport.target": [0.3, -0.2, 1.4]}
)
NOISY_OS4 = default_mission("os4").with_updates(
    {
        "pull.duration": 3.0,
        "transport.duration": 3.0,
        "transport.target": [0.3, -0.2, 1.4],
        "sensors.noise_position": 0.001,
        "sensors.noise_rate": 0.005,
        "sensors.delay": 0.002,
        "sensors.seed": 5,
        # RK4 at one step per 1 ms period leaves OS4's fast motor modes a truncation
        # error of up to 5e-5 m over this mission against DOP853 (measured, and
        # bounded in test_the_default_step_on_os4_is_accurate_to_a_tenth_of_a_mm);
        # four steps per period bring it to 7e-11 m
        "integration.substeps": 4,
    }
)
#: wind with gusts on the airframe, and a rotor fault after the pick-up (no load drag: a
#: load blown about on the frictionless surface makes grazing taut/slack contacts whose
#: count is a matter of round-off)
WIND_FAULT = default_mission().with_updates(
    {
        "load.position": [0.0, 0.0, 0.0],
        "pull.duration": 4.0,
        "transport.duration": 4.0,
        "transport.target": [0.5, 0.0, 1.5],
        "quadrotor.drag_area": 0.05,
        "wind.steady": [1.0, -0.5, 0.0],
        "wind.gust_wind_speed": 2.0,
        "wind.seed": 2,
        "motor_fault.rotor": 2,
        "motor_fault.thrust_loss": 0.1,
        "motor_fault.time": 6.5,
    }
)
#: the two plug-in examples (docs/architecture.md): a registered plant with actuator
#: states, and a registered compiled controller (four RK4 steps per period for the
#: plant's motors, as for OS4's)
FIRST_ORDER_MOTORS = default_mission("first-order-motors").with_updates(
    {
        "pull.duration": 3.0,
        "transport.duration": 3.0,
        "transport.target": [0.3, -0.2, 1.4],
        "plant.settings": {"first-order-motors": {"time_constant": 0.03}},
        "integration.substeps": 4,
        # the set's command grid is OS4's motor byte: a command on a rounding boundary
        # rounds one way or the other on a 1e-12 difference of state, and the two
        # flights part by 5e-5 m (measured); these motors take continuous commands
        "gains.motor.command_step": 0.0,
    }
)
# with its own gains and states on (the integral, and half of the load's mass counted):
# every backend integrates the plug-in's states
HANGING_LOAD = SHORT.with_updates(
    {"controller.name": "hanging-load", "controller.options": {"load_share": 0.5, "k_i": 20.0}}
)
CASES = {
    "design": (SHORT, "design"),
    "design-wind-fault": (WIND_FAULT, "design"),
    "os4-noisy": (NOISY_OS4, "os4"),
    "plugin-plant-first-order-motors": (FIRST_ORDER_MOTORS, "first-order-motors"),
    "plugin-controller-hanging-load": (HANGING_LOAD, "design"),
}
#: the plug-in examples' cases are long flights (DOP853 among them): the slow part
SLOW_CASES = {"plugin-plant-first-order-motors", "plugin-controller-hanging-load"}


# --- family 1: the compiled controller -----------------------------------------------
def _kernel(m, model):
    return fly(m, model=model)


def _batch_caller(m, model):
    from slungload.simulation.batch import fly_batch

    return fly_batch([m], model=model, jobs=1)[0]


def _batch_threads(m, model):
    from slungload.simulation.batch import fly_batch

    other = m.with_updates({"load.mass": 0.2})
    return fly_batch([other, m, other], model=model, jobs=2)[1]


def _reference(m, model):
    from slungload.simulation.reference import fly_reference

    return fly_reference(m, model)


COMPILED: dict[str, Callable[[Any, str], Any]] = {
    "batch-in-the-callers-thread": _batch_caller,
    "batch-in-two-threads": _batch_threads,
    "reference-dop853": _reference,
}


@pytest.fixture(
    scope="module",
    params=[
        pytest.param(k, marks=pytest.mark.slow) if k in SLOW_CASES else k for k in sorted(CASES)
    ],
)
def case(request):
    m, model = CASES[request.param]
    r = _kernel(m, model)
    kinds = [e.kind for e in r.events]
    assert r.ok and {"takeoff", "taut", "phase"} <= set(kinds), kinds  # a real pick-up
    return m, model, r


@pytest.mark.parametrize("impl", sorted(COMPILED))
def test_every_integrator_and_driver_flies_the_kernels_flight(case, impl: str) -> None:
    m, model, want = case
    got = COMPILED[impl](m, model)
    assert got.status == want.status
    assert [e.kind for e in got.events] == [e.kind for e in want.events]
    if impl.startswith("reference"):
        for a, b in zip(got.events, want.events, strict=True):
            assert a.t == pytest.approx(b.t, abs=1e-8)
        assert got.log.shape == want.log.shape
        np.testing.assert_allclose(got.log[:, 0], want.log[:, 0], rtol=0, atol=1e-8)
        pos = np.r_[4 + ly.RQ : 4 + ly.RQ + 3, 4 + ly.RL : 4 + ly.RL + 3]
        np.testing.assert_allclose(got.log[:, pos], want.log[:, pos], rtol=0, atol=1e-6)
    else:
        assert [e.t for e in got.events] == [e.t for e in want.events]
        np.testing.assert_array_equal(got.log, want.log)
        assert got.mission == m


@pytest.mark.slow
def test_the_default_step_on_os4_is_accurate_to_a_tenth_of_a_mm() -> None:
    """With one RK4 step per control period (the default), OS4's flight stays within
    1e-4 m of DOP853's over the short mission, with the same events (measured 1e-8 m
    since MA6's gate is smooth, docs/state-feedback.md; 5e-5 m before, with the cascade)."""
    m = NOISY_OS4.with_updates({"integration.substeps": 1})
    fast, ref = _kernel(m, "os4"), _reference(m, "os4")
    assert [e.kind for e in fast.events] == [e.kind for e in ref.events]
    assert fast.log.shape == ref.log.shape
    pos = np.r_[4 + ly.RQ : 4 + ly.RQ + 3, 4 + ly.RL : 4 + ly.RL + 3]
    err = np.abs(fast.log[:, pos] - ref.log[:, pos]).max()
    assert 1e-10 < err < 1e-4  # (not round-off: the step's own error)


def test_a_monte_carlo_studys_rows_are_the_kernels_flights(tmp_path) -> None:
    """The rows a study writes from its worker threads are the metrics of the kernel's
    flight of each sampled mission on its sampled plant."""
    from slungload.study.montecarlo import Study, run_study, sampled_missions

    st = Study(mission=SHORT, model="design", seed=3)
    rows, _ = run_study(st, 4, tmp_path / "mc", jobs=2)
    flights = {i: fly(m, model="design", plant=p) for i, m, p in sampled_missions(SHORT, 3, 4)}
    assert sorted(flights) == [r["index"] for r in rows]
    for row in rows:
        r = flights[row["index"]]
        tr = r.metrics(conditions=False)["transport"]
        assert row["status"] == r.status
        assert row["transport_final_load_error_m"] == tr["final_load_error_m"]
        assert row["transport_max_load_error_m"] == tr["max_load_error_m"]


# --- family 2: a held input ------------------------------------------------------------
FRAME = 7  # control periods per frame


def _actions(n: int) -> np.ndarray:
    """Wrench actions: hovering about, then a hard roll that tips the quadrotor over."""
    rng = np.random.default_rng(5)
    a = rng.uniform(-0.2, 0.2, (n, 4))
    a[:, 0] += 0.05  # a little above the weight: it takes off
    a[60:] = [1.0, 1.0, 0.0, 0.0]
    return a


def _env_kw(model: str) -> dict[str, Any]:
    m = CASES["os4-noisy" if model == "os4" else "design"][0]
    return dict(mission=m, model=model, frame_skip=FRAME, action_mode="wrench")


def _by_flight_step(model: str, seed: int, actions: np.ndarray, fly_frames: bool):
    from slungload.envs import PickUpTransportEnv

    env = PickUpTransportEnv(**_env_kw(model))
    env.reset(seed=seed)  # its flight: the same start and sensor seed as the env's
    f = env.flight
    states, failure = [], ""
    for a in actions:
        u = env.action_to_input(a)
        if not failure:
            if fly_frames:
                f.fly(u, FRAME, env.episode_s - 1e-9, upright=True)
            else:
                for _ in range(FRAME):
                    if f.done or f.t >= env.episode_s - 1e-9:
                        break
                    f.step(u)
                    if env._failure_of(f):
                        break
            failure = env._failure_of(f)
        states.append(f.x.copy())
        if failure or f.done:
            break
    return states, None


def _by_env(model: str, seed: int, actions: np.ndarray):
    from slungload.envs import PickUpTransportEnv

    env = PickUpTransportEnv(**_env_kw(model))
    env.reset(seed=seed)
    states, obs = [], []
    for a in actions:
        o, _, te, tr, _ = env.step(a)
        states.append(env.flight.x.copy())
        obs.append(o)
        if te or tr:
            break
    return states, obs


def _by_vector(model: str, seed: int, actions: np.ndarray, threads: int):
    from slungload.envs import PickUpTransportVectorEnv

    venv = PickUpTransportVectorEnv(num_envs=3, num_threads=threads, **_env_kw(model))
    venv.reset(seed=seed - 1)  # sub-environment 1 is seeded with `seed`
    rng = np.random.default_rng(0)
    states, obs = [], []
    for a in actions:
        acts = rng.uniform(-0.1, 0.1, (3, 4))
        acts[1] = a
        o, _, te, tr, _ = venv.step(acts)
        states.append(venv._X[1].copy())
        obs.append(o[1])
        if te[1] or tr[1]:
            break
    venv.close()
    return states, obs


HELD: dict[str, Callable[[str, int, np.ndarray], Any]] = {
    "flight-fly-frames": lambda model, s, a: _by_flight_step(model, s, a, True),
    "environment": _by_env,
    "vector-environment-1-thread": lambda model, s, a: _by_vector(model, s, a, 1),
    "vector-environment-2-threads": lambda model, s, a: _by_vector(model, s, a, 2),
}


@pytest.fixture(scope="module", params=["design", "os4"])
def held_case(request):
    model = request.param
    actions = _actions(200)
    states, _ = _by_flight_step(model, 11, actions, fly_frames=False)
    assert 60 < len(states) < 200  # flew until the roll tipped it over
    return model, actions, states


@pytest.mark.parametrize("impl", sorted(HELD))
def test_every_held_input_driver_flies_the_period_by_period_flight(held_case, impl) -> None:
    model, actions, want = held_case
    got, obs = HELD[impl](model, 11, actions)
    assert len(got) == len(want)
    for k, (a, b) in enumerate(zip(got, want, strict=True)):
        assert np.array_equal(a, b), (impl, k)
    if obs is not None:
        ref = _by_env(model, 11, actions)[1]
        for k, (a, b) in enumerate(zip(obs, ref, strict=True)):
            assert np.array_equal(a, b), (impl, k)
