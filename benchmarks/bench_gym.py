"""Benchmark: Gymnasium environment steps per second (prints figures, asserts nothing).

    python benchmarks/bench_gym.py [--steps 3000] [--repeat 3] [--models design os4]
                                   [--frame-skip 10]

The default mission, ``--frame-skip`` control periods of 1 ms per step (10: 10 ms
steps), hover actions (zeros: thrust ``m_Q g``, no torque), episodes reset as they end;
best of ``--repeat``. Reports the single environment (and the time of a reset) and the
compiled vector environment with 2 sub-environments on 1 and on 2 threads and with 4 on 2
threads (steps counted over all sub-environments), and ``--envs`` sub-environments (1,000
by default) built through ``gymnasium.make_vec(..., vectorization_mode=
"vector_entry_point")`` on 1 and on 2 threads, in control periods per second (every
sub-environment's periods; the resets of the episodes that end are in the time). Needs
the ``gym`` extra.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def single(model: str, steps: int, frame_skip: int) -> tuple[float, float]:
    from slungload.envs import PickUpTransportEnv

    env = PickUpTransportEnv(model=model, frame_skip=frame_skip)
    t0 = time.perf_counter()
    env.reset(seed=0)
    t_reset = time.perf_counter() - t0
    a = np.zeros(4, np.float32)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0), t_reset


def vector(model: str, steps: int, n: int, threads: int, frame_skip: int) -> float:
    from slungload.envs import PickUpTransportVectorEnv

    venv = PickUpTransportVectorEnv(
        num_envs=n, num_threads=threads, model=model, frame_skip=frame_skip
    )
    venv.reset(seed=0)
    a = np.zeros((n, 4), np.float32)
    k = max(1, steps // n)
    t0 = time.perf_counter()
    for _ in range(k):
        venv.step(a)  # (next-step autoreset)
    rate = k * n / (time.perf_counter() - t0)
    venv.close()
    return rate


def make_vec(
    model: str, n: int, threads: int, frame_skip: int, seconds: float, climb: float
) -> float:
    """Control periods per second of ``n`` sub-environments built by ``gym.make_vec``,
    the thrust action ``climb`` (``a[0]``; 0 hovers, on the design model resting on the
    surface, where a period costs least)."""
    import gymnasium as gym

    venv = gym.make_vec(
        "slungload.envs:slungload/PickUpTransport-v0", num_envs=n,
        vectorization_mode="vector_entry_point", num_threads=threads, model=model,
        frame_skip=frame_skip,
    )  # fmt: skip
    venv.reset(seed=0)
    a = np.zeros((n, 4), np.float32)
    a[:, 0] = climb
    venv.step(a)
    k, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        venv.step(a)
        k += 1
    rate = k * n * frame_skip / (time.perf_counter() - t0)
    venv.close()
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="env steps per measurement")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--models", nargs="+", default=["design", "os4"])
    ap.add_argument("--frame-skip", type=int, default=10, help="control periods per step")
    ap.add_argument("--envs", type=int, default=1000, help="sub-environments of make_vec")
    ap.add_argument("--seconds", type=float, default=3.0, help="stepping time per make_vec run")
    ap.add_argument(
        "--climb", type=float, default=0.02,
        help="make_vec's thrust action a[0] (0.02: 2 %% above the weight, airborne)",
    )  # fmt: skip
    args = ap.parse_args()
    fs = args.frame_skip
    print(f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}; frame_skip {fs}")
    for model in args.models:
        single(model, 50, fs)  # compile / load, warm
        best = max(single(model, args.steps, fs) for _ in range(args.repeat))
        print(f"{model}: PickUpTransportEnv {best[0]:8,.0f} steps/s (reset {1e3 * best[1]:.1f} ms)")
        for n, threads in [(2, 1), (2, 2), (4, 2)]:
            rate = max(vector(model, args.steps, n, threads, fs) for _ in range(args.repeat))
            print(f"{model}: vector env, {n} envs, {threads} thread(s) {rate:8,.0f} steps/s")
        for threads in (1, 2):
            rate = max(
                make_vec(model, args.envs, threads, fs, args.seconds, args.climb)
                for _ in range(args.repeat)
            )
            print(
                f"{model}: make_vec, {args.envs} envs, {threads} thread(s), a[0] = {args.climb:g} "
                f"{rate:12,.0f} control periods/s"
            )


if __name__ == "__main__":
    main()
