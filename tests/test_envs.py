"""Gymnasium environment: API checks, seeding, the vector env against single envs, and a
physics check of the action mapping."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from slungload import default_mission  # noqa: E402
from slungload.envs import ENV_ID, PickUpTransportEnv, PickUpTransportVectorEnv  # noqa: E402
from slungload.envs import pickup as pk  # noqa: E402
from slungload.models import layout as ly  # noqa: E402

SHORT = default_mission().with_updates(
    {"pull.duration": 2.0, "transport.duration": 2.0, "transport.target": [0.0, 0.0, 1.5]}
)
NOISY = SHORT.with_updates(
    {
        "sensors.noise_position": 0.01,
        "sensors.noise_rate": 0.01,
        "sensors.noise_attitude": 0.005,
        "sensors.delay": 0.005,
    }
)


@pytest.mark.filterwarnings("ignore:.*infinity")
@pytest.mark.filterwarnings("ignore:.*render modes")
@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
@pytest.mark.parametrize("mode", ["wrench", "rotors"])
def test_check_env(mode: str) -> None:
    check_env(PickUpTransportEnv(mission=SHORT, action_mode=mode).unwrapped)
    env = gym.make(ENV_ID, mission=SHORT, action_mode=mode)
    assert isinstance(env.unwrapped, PickUpTransportEnv)
    assert env.unwrapped.action_mode == mode
    check_env(env.unwrapped)
    check_env(env)
    env.close()


def test_vector_entry_point() -> None:
    venv = gym.make_vec(ENV_ID, num_envs=2, mission=SHORT)
    assert isinstance(venv.unwrapped, PickUpTransportVectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=3)
    assert obs.shape == (2, pk.OBS_DIM) and obs.dtype == np.float32
    assert venv.action_space.shape == (2, 4)
    venv.close()


@pytest.mark.parametrize("mode", ["wrench", "rotors"])
def test_random_policy_whole_episode(mode: str) -> None:
    env = PickUpTransportEnv(mission=NOISY, action_mode=mode)
    env.action_space.seed(0)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    n = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        n += 1
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert np.isfinite(reward)
        if terminated or truncated:
            break
    assert n <= 400  # 4 s mission in 10 ms steps
    assert info["failure"] if terminated else info["t"] == pytest.approx(4.0)
    if terminated:
        assert reward < -50.0  # the failure penalty
    if truncated:
        assert env.flight.done


def test_horizon_truncates() -> None:
    env = PickUpTransportEnv(mission=SHORT, horizon_s=0.25, frame_skip=5)
    obs, _ = env.reset(seed=1)
    n, truncated, terminated = 0, False, False
    while not (truncated or terminated):
        obs, _, terminated, truncated, info = env.step(np.zeros(4, np.float32))
        n += 1
    assert truncated and not terminated and n == 50
    assert info["t"] == pytest.approx(0.25) and obs[pk.OBS_TIME] == pytest.approx(1.0)


def test_free_fall_terminates_with_penalty() -> None:
    env = PickUpTransportEnv(mission=SHORT, init_noise_m=0.0)
    env.reset(seed=0)
    cut = np.array([-1.0, 0.0, 0.0, 0.0], np.float32)  # zero thrust
    # on the surface (the default start) the quadrotor rests on its landing gear
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(cut)
        assert not terminated and not truncated and info["failure"] == ""
    f = env.unwrapped.flight
    assert f.x[ly.RQ + 2] == SHORT.surface.height and f.flags[ly.F_QGROUND] == 1
    climb = np.array([0.5, 0.0, 0.0, 0.0], np.float32)  # 1.5 times the weight
    while f.x[ly.RQ + 2] < 0.3:
        _, _, terminated, _, _ = env.step(climb)
        assert not terminated
    n = 0
    while n < 200:
        _, reward, terminated, truncated, info = env.step(cut)
        n += 1
        if terminated:
            break
    assert terminated and not truncated and info["failure"] == "ground"
    assert info["status"] == "crashed"
    assert reward < -env.unwrapped.failure_penalty + 1.0
    # it hit the surface faster than integration.crash_speed, and did not sink into it
    hit = [e for e in f.result().events if e.kind == "touchdown"]
    assert hit and hit[-1].speed_along_cable > SHORT.integration.crash_speed
    assert f.x[ly.RQ + 2] == SHORT.surface.height


def _rollout(env: PickUpTransportEnv, seed: int, actions: np.ndarray) -> list[tuple]:
    out = [(env.reset(seed=seed)[0], 0.0, False, False)]
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        out.append((obs, r, te, tr))
        if te or tr:
            break
    return out


def test_seeding() -> None:
    rng = np.random.default_rng(7)
    actions = (0.2 * rng.uniform(-1, 1, (30, 4))).astype(np.float32)
    env = PickUpTransportEnv(mission=NOISY)
    a, b = _rollout(env, 11, actions), _rollout(PickUpTransportEnv(mission=NOISY), 11, actions)
    assert len(a) == len(b)
    for (o1, r1, te1, tr1), (o2, r2, te2, tr2) in zip(a, b, strict=True):
        assert np.array_equal(o1, o2) and r1 == r2 and te1 == te2 and tr1 == tr2
    c = _rollout(env, 12, actions)
    assert not np.array_equal(a[0][0], c[0][0])  # initial perturbation differs
    assert not np.array_equal(a[5][0], c[5][0])
    # the sensor seed is drawn from np_random: different seeds, different noise
    env.reset(seed=11)
    s11 = env.flight.mission.sensors.seed
    env.reset(seed=12)
    assert env.flight.mission.sensors.seed != s11


def test_vector_matches_single_envs_across_autoreset() -> None:
    n, seed, steps = 3, 100, 26
    kw = dict(mission=NOISY, horizon_s=0.1, frame_skip=10)  # 10-step episodes
    rng = np.random.default_rng(5)
    actions = (0.3 * rng.uniform(-1, 1, (steps, n, 4))).astype(np.float32)
    actions[:, 2, 0] = -1.0  # sub-env 2 falls: terminations, then autoreset
    venv = PickUpTransportVectorEnv(num_envs=n, num_threads=2, **kw)
    assert venv.observation_space.shape == (n, pk.OBS_DIM)
    singles = [PickUpTransportEnv(**kw) for _ in range(n)]
    obs_v, _ = venv.reset(seed=seed)
    obs_s = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    assert np.array_equal(obs_v, np.stack(obs_s))
    done = np.zeros(n, bool)
    n_resets = np.zeros(n, int)
    for k in range(steps):
        obs_v, rew_v, term_v, trunc_v, info_v = venv.step(actions[k])
        assert venv.observation_space.contains(obs_v)
        for i, env in enumerate(singles):
            if done[i]:  # next-step autoreset
                o, info = env.reset()
                r, te, tr = 0.0, False, False
                n_resets[i] += 1
            else:
                o, r, te, tr, info = env.step(actions[k, i])
            for key, value in info.items():  # every key, as SyncVectorEnv gathers them
                assert info_v["_" + key][i] and info_v[key][i] == value, (k, i, key)
            if "load_error_m" not in info and "_load_error_m" in info_v:
                assert not info_v["_load_error_m"][i]
            assert np.array_equal(obs_v[i], o), (k, i)
            assert rew_v[i] == r and term_v[i] == te and trunc_v[i] == tr, (k, i)
            done[i] = te or tr
    assert n_resets[0] >= 2 and n_resets[2] >= 2
    venv.close()


@pytest.mark.parametrize("threads", [1, 2])
def test_make_vec_builds_the_compiled_vector_env_with_no_other_import(threads: int) -> None:
    """``gym.make_vec("slungload.envs:...", vectorization_mode="vector_entry_point")``
    in a fresh interpreter builds the compiled vector env, whose steps equal single
    environments' on OS4 with sensor noise and delay (threads stepping ranges of them)."""
    code = f"""
import gymnasium as gym, numpy as np, sys
assert "slungload" not in sys.modules
m = dict(model="os4", horizon_s=0.3, frame_skip=20)
v = gym.make_vec("slungload.envs:slungload/PickUpTransport-v0", num_envs=5,
                 vectorization_mode="vector_entry_point", num_threads={threads}, **m)
print(type(v.unwrapped).__name__, v.unwrapped.num_threads)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["PickUpTransportVectorEnv", str(threads)]
    kw = dict(mission=NOISY, model="os4", horizon_s=0.3, frame_skip=20)
    venv = gym.make_vec(
        ENV_ID, num_envs=5, vectorization_mode="vector_entry_point", num_threads=threads, **kw
    )
    singles = [PickUpTransportEnv(**kw) for _ in range(5)]
    obs_v, _ = venv.reset(seed=9)
    rng = np.random.default_rng(1)
    for k in range(20):  # 15-step episodes: every env resets once
        a = rng.uniform(-0.3, 0.3, (5, 4)).astype(np.float32)
        obs_v, rew_v, term_v, trunc_v, _ = venv.step(a)
        for i, env in enumerate(singles):
            if k == 0:
                env.reset(seed=9 + i)
            if k == 15:
                o, r = env.reset()[0], 0.0
            else:
                o, r, *_ = env.step(a[i])
            assert np.array_equal(obs_v[i], o) and rew_v[i] == r, (k, i)
    venv.close()


def _observation_reference(env: PickUpTransportEnv) -> tuple[np.ndarray, float]:
    """The observation and tracking error written out in numpy from the flight's
    measured state and references (the env computes them in compiled code)."""
    f = env.flight
    xm = f.measured()
    rq, rl = f.references()
    L = env.mission.cable.length
    target = rq[0] if rq is not None else rl[0] + [0.0, 0.0, L]
    o = np.zeros(pk.OBS_DIM)
    o[pk.OBS_QUAD_ERROR] = xm[ly.RQ : ly.RQ + 3] - target
    o[pk.OBS_V_Q] = xm[ly.VQ : ly.VQ + 3]
    o[pk.OBS_R] = xm[ly.ROT : ly.ROT + 9]
    o[pk.OBS_OMEGA] = xm[ly.OMG : ly.OMG + 3]
    o[pk.OBS_LOAD_REL] = xm[ly.RL : ly.RL + 3] - xm[ly.RQ : ly.RQ + 3]
    o[pk.OBS_V_L] = xm[ly.VL : ly.VL + 3]
    if rl is not None:
        o[pk.OBS_LOAD_ERROR] = xm[ly.RL : ly.RL + 3] - rl[0]
    o[pk.OBS_TAUT] = f.flags[ly.F_TAUT]
    o[pk.OBS_GROUND] = f.flags[ly.F_GROUND]
    o[pk.OBS_PHASE] = f.flags[ly.F_PHASE]
    o[pk.OBS_TIME] = f.t / env.episode_s
    x = f.x
    e = np.linalg.norm(
        x[ly.RQ : ly.RQ + 3] - target if rl is None else x[ly.RL : ly.RL + 3] - rl[0]
    )
    return np.clip(o.astype(np.float32), env._obs_low, env._obs_high), min(e, pk.ERROR_CLIP_M)


def test_compiled_observation_and_reward_against_numpy() -> None:
    """Through the pull, the jerk and the transport, with sensor noise and delay: the
    compiled observation equals the numpy one of the flight's measured state and
    references (float32 rounding of the same numbers), and the reward is minus the
    tracking error, the effort and the bonus as documented."""
    m = NOISY.with_updates({"pull.duration": 1.0, "transport.duration": 1.0})
    env = PickUpTransportEnv(mission=m, model="design", frame_skip=5, init_noise_m=0.0)
    env.reset(seed=4)
    seen = set()
    a = np.array([0.5, 0.0, 0.0, 0.0], np.float32)  # climb: the cable goes taut, lifts
    for _ in range(300):
        obs, reward, terminated, truncated, info = env.step(a)
        # (measuring again is idempotent: same period, same buffer, same seeded noise)
        ref, e = _observation_reference(env)
        assert np.allclose(obs, ref, rtol=1e-6, atol=1e-6), info["t"]
        assert info["tracking_error_m"] == pytest.approx(e, rel=1e-12, abs=1e-15)
        f = env.flight
        bonus = env.airborne_bonus if f.phase == "transport" and not f.flags[ly.F_GROUND] else 0.0
        expect = -e - env.effort_weight * float(np.mean(a.astype(float) ** 2)) + bonus
        assert reward == pytest.approx(expect - (env.failure_penalty if terminated else 0.0))
        seen.add((info["phase"], info["taut"], info["load_on_ground"]))
        if terminated or truncated:
            break
    assert {("pull", False, True), ("transport", True, False)} <= seen, seen


def test_hover_action_keeps_quadrotor_still() -> None:
    env = PickUpTransportEnv(mission=SHORT, model="design", action_mode="wrench")
    obs0, _ = env.reset(seed=2)
    f = env.unwrapped.flight
    r0 = f.x[ly.RQ : ly.RQ + 3].copy()
    rl0 = f.x[ly.RL : ly.RL + 3].copy()
    hover = np.zeros(4, np.float32)  # thrust m_Q g exactly, zero torque
    u = env.action_to_input(hover)
    assert np.sum(f.arrays["P"][ly.P_CT] * u[ly.U_W : ly.U_W + 4] ** 2) == pytest.approx(
        SHORT.quadrotor.mass * SHORT.environment.gravity, rel=1e-12
    )
    for _ in range(100):  # 1 s
        obs, reward, terminated, truncated, info = env.step(hover)
        assert not (terminated or truncated)
        assert info["load_on_ground"] and obs[pk.OBS_GROUND] == 1.0 and obs[pk.OBS_TAUT] == 0.0
        assert reward < 0.0  # pull: minus the tracking error
    assert info["t"] == pytest.approx(1.0)
    assert np.linalg.norm(f.x[ly.RQ : ly.RQ + 3] - r0) < 1e-6
    assert np.linalg.norm(f.x[ly.OMG : ly.OMG + 3]) < 1e-6
    assert np.array_equal(f.x[ly.RL : ly.RL + 3], rl0)
    # pull observation: error to r_Q^d, no load error
    rqd = f.references()[0][0]
    assert np.allclose(obs[pk.OBS_QUAD_ERROR], f.x[ly.RQ : ly.RQ + 3] - rqd, atol=1e-6)
    assert np.all(obs[pk.OBS_LOAD_ERROR] == 0.0) and obs[pk.OBS_PHASE] == 0.0
    assert info["tracking_error_m"] == pytest.approx(np.linalg.norm(f.x[:3] - rqd))
    # the pull path ends at 2 s (no jerk): transport, the quadrotor target above r_L^d
    for _ in range(150):
        obs, reward, terminated, truncated, info = env.step(hover)
    assert obs[pk.OBS_PHASE] == 1.0 and info["phase"] == "transport"
    assert info["load_on_ground"] and not terminated and not truncated
    L = SHORT.cable.length
    expect = -obs[pk.OBS_LOAD_REL] + obs[pk.OBS_LOAD_ERROR] - np.array([0.0, 0.0, L])
    assert np.allclose(obs[pk.OBS_QUAD_ERROR], expect, atol=1e-5)
    assert np.abs(obs[pk.OBS_LOAD_ERROR]).max() > 0.01  # the load path has moved on
    assert info["tracking_error_m"] == pytest.approx(info["load_error_m"])
    # thrust up: climbs; roll torque: positive roll rate
    env.reset(seed=2)
    obs, *_ = env.step(np.array([0.2, 0.0, 0.0, 0.0], np.float32))
    assert obs[pk.OBS_V_Q][2] > 0.01
    obs, *_ = env.step(np.array([0.0, 0.1, 0.0, 0.0], np.float32))
    assert obs[pk.OBS_OMEGA][0] > 0.01 and abs(obs[pk.OBS_OMEGA][1]) < 1e-6


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="action_mode"):
        PickUpTransportEnv(action_mode="thrust")
    with pytest.raises(ValueError, match="model"):
        PickUpTransportEnv(model="slow")
    with pytest.raises(ValueError, match="frame_skip"):
        PickUpTransportEnv(frame_skip=0)
    with pytest.raises(ValueError, match="render_mode"):
        PickUpTransportEnv(render_mode="human")
    # the agent's held action would be overwritten by the paper's laws at every RK stage
    cont = default_mission().with_updates({"integration.continuous_control": True})
    with pytest.raises(ValueError, match="mission: integration.continuous_control"):
        PickUpTransportEnv(mission=cont)
    air = default_mission().with_updates({"load.position": [-0.5, -0.2, 0.5]})
    with pytest.raises(ValueError, match="mission: load.position: the load starts resting"):
        PickUpTransportEnv(mission=air)
    # the vector env's sub-environment options are the single env's, checked by it
    with pytest.raises(ValueError, match="frame_skip"):
        PickUpTransportVectorEnv(num_envs=2, frame_skip=0)
    with pytest.raises(TypeError, match="frame_skips"):
        PickUpTransportVectorEnv(num_envs=2, frame_skips=5)
    with pytest.raises(ValueError, match="num_envs"):
        PickUpTransportVectorEnv(num_envs=0)


def test_import_without_gymnasium_names_the_extra() -> None:
    code = (
        "import sys\n"
        "sys.modules['gymnasium'] = None\n"
        "try:\n"
        "    import slungload.envs\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    from slungload._checks import editable_install

    flag = "-e " if editable_install() else ""  # the test venv's install is editable
    assert f'pip install {flag}".[gym]" in the slungload source directory' in out.stdout


def test_bad_numbers_actions_and_thread_counts_are_refused_before_flying() -> None:
    for kw, msg in (
        ({"init_noise_m": 50.0}, "init_noise_m: must be >= 0 m and below cable.length"),
        ({"init_noise_m": float("inf")}, "init_noise_m"),
        ({"init_noise_m": "0.1"}, "init_noise_m"),
        ({"horizon_s": "2"}, "horizon_s"),
        ({"effort_weight": float("nan")}, "effort_weight: must be a finite number"),
        ({"frame_skip": 10**9}, "frame_skip: must be at most the mission's 4000 control"),
    ):
        with pytest.raises(ValueError, match=msg):
            PickUpTransportEnv(mission=SHORT, **kw)
    # the bound is the flight's own length: a stop time shortens it
    stopped = SHORT.with_updates({"integration.stop_time": 0.2})
    with pytest.raises(ValueError, match="at most the mission's 200 control periods"):
        PickUpTransportEnv(mission=stopped, frame_skip=500)
    assert PickUpTransportEnv(mission=stopped, frame_skip=200).frame_skip == 200
    env = PickUpTransportEnv(mission=SHORT)
    env.reset(seed=0)
    t0 = env.flight.t
    for bad, msg in (
        (np.full(4, np.nan), "action: must be finite"),
        (np.zeros((2, 2)), r"action: must have shape \(4,\)"),
        (["a", "b", "c", "d"], "action: must be 4 numbers"),
    ):
        with pytest.raises(ValueError, match=msg):
            env.step(bad)
    assert env.flight.t == t0  # nothing was flown
    v = PickUpTransportVectorEnv(num_envs=2, mission=SHORT)
    v.reset(seed=0)
    times = v.times
    for bad in (np.zeros((3, 4)), np.zeros(8)):
        with pytest.raises(ValueError, match=r"actions: must have shape \(2, 4\)"):
            v.step(bad)
    with pytest.raises(
        ValueError, match=r"actions: must be finite \(not in sub-environments \[1\]\)"
    ):
        v.step(np.array([[0.0] * 4, [0.0, np.nan, 0.0, 0.0]]))
    assert np.array_equal(v.times, times)  # nothing was flown
    with pytest.raises(TypeError, match="num_threads: must be an int"):
        PickUpTransportVectorEnv(num_envs=2, num_threads=1.5)


def test_a_nan_state_ends_the_episode_as_a_divergence_not_a_ground_hit() -> None:
    env = PickUpTransportEnv(mission=SHORT)
    env.reset(seed=0)
    f = env.flight
    f.x[ly.RQ + 2] = np.nan
    from slungload.simulation import kernel as kn

    f._run[kn.RUN_STATUS] = ly.ST_DIVERGED  # as the kernel marks a NaN state
    assert env._failure_of(f) == "status"


def test_the_time_observation_reaches_one_at_a_stop_time() -> None:
    """obs[30] is t / episode length: with integration.stop_time the episode ends there,
    and the observation reached only 0.02 at its end (it divided by the whole mission)."""
    m = default_mission().with_updates({"integration.stop_time": 0.2})
    env = PickUpTransportEnv(mission=m, init_noise_m=0.0, frame_skip=10)
    obs, _ = env.reset(seed=0)
    truncated = terminated = False
    while not (truncated or terminated):
        obs, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
    assert truncated and not terminated
    assert obs[pk.OBS_TIME] == pytest.approx(1.0, abs=0.06)


def test_a_motor_aware_mission_flies_an_agents_held_input() -> None:
    """The default OS4 mission names the motor-aware controller, whose own states (motor
    model, command filter) its commands drive; under an agent's held input they stay put
    (they took the held input's NaN command fields and diverged in the first step)."""
    m = default_mission("os4").with_updates({"pull.duration": 2.0, "transport.duration": 2.0})
    assert m.controller.name == "motor-aware"
    env = PickUpTransportEnv(mission=m, model="os4", frame_skip=10)
    env.reset(seed=0)
    x0 = env.flight.x.copy()
    for _ in range(30):
        _, _, terminated, _, info = env.step(np.array([0.05, 0.0, 0.0, 0.0], np.float32))
        assert not terminated and info["status"] == "ok"
    f = env.flight
    assert f.x[ly.RQ + 2] > 0.005  # it took off
    for lo, n in ((ly.CM, 4), (ly.CF, 6), (ly.XR, 3)):
        assert np.array_equal(f.x[lo : lo + n], x0[lo : lo + n])
