"""Benchmark: everything docs/performance.md reports, in one command (prints figures,
asserts nothing).

    python benchmarks/bench_all.py [--repeat 5] [--sizes 1 100 10000] [--horizon 2.5]
                                   [--jobs 2] [--batch-models os4 design] [--skip-cold]
                                   [--skip-peers] [--json PATH]

1. The machine.
2. The paper's mission (28 s on the design model, 27.9 s on OS4 where the transport
   starts at the jerk, 1 kHz control), with the best gain set of each model (design:
   the published Tables 1-2; OS4: ``os4-tuned-integral``): a cold first run in a fresh
   process with an empty compile cache (compilation included), a first run with the
   cache present, and the warm kernel (median of ``--repeat``).
3. Batch throughput in rollout-steps per second: ``N`` rollouts of the paper's mission
   on each of ``--batch-models`` (default: OS4, then the design model, each with its
   best gain set), each with its own load mass (a different plant), flown to a horizon of
   ``--horizon`` seconds (a rollout-step is one control period, 1 ms), by
   :func:`slungload.simulation.batch.fly_batch` on ``--jobs`` threads, keeping only
   each run's status; and the kernel alone on the same pre-packed inputs.
4. The peers (benchmarks/peers.py: udaan and rotorpy, each in its own venv), and the
   ratio of simulated seconds per wall second.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

CHILD = """
import sys, time
t0 = time.perf_counter()
from slungload import default_mission, fly
from slungload.gainsets import DEFAULT_FOR_MODEL, load_gain_set, with_gains
model = sys.argv[1]
r = fly(with_gains(default_mission(), load_gain_set(DEFAULT_FOR_MODEL[model])), model=model)
assert r.status == "ok", r.status
print(time.perf_counter() - t0)
"""


def mission_for(model: str):
    """The paper's mission with the best gain set known for ``model`` (the published
    gains crash on OS4, which would time a 6 s flight instead of the mission)."""
    from slungload import default_mission
    from slungload.gainsets import DEFAULT_FOR_MODEL, load_gain_set, with_gains

    return with_gains(default_mission(), load_gain_set(DEFAULT_FOR_MODEL[model]))


def machine() -> dict[str, Any]:
    import numba
    import numpy as np

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_GiB": mem,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "load_average": os.getloadavg()[0],
    }


def first_run(model: str, cache_dir: str) -> float:
    """Wall time of a fresh process that imports slungload and flies the mission."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, SLUNGLOAD_CACHE_DIR=cache_dir)
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", CHILD, model], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return wall


def mission_figures(repeat: int, skip_cold: bool) -> dict[str, Any]:
    from slungload import default_mission, fly

    res: dict[str, Any] = {}
    for model in ("design", "os4"):
        m = mission_for(model)
        row: dict[str, Any] = {"gains": m.gains == default_mission().gains and "paper" or "tuned"}
        if not skip_cold:
            with tempfile.TemporaryDirectory() as d:
                row["first_run_cold_s"] = first_run(model, d)
                row["first_run_cached_s"] = first_run(model, d)
        r = fly(m, model=model)
        k, _ = warm_kernel(model, repeat)
        fly_times = []
        for _ in range(max(3, repeat // 2)):
            t0 = time.perf_counter()
            fly(m, model=model)
            fly_times.append(time.perf_counter() - t0)
        steps = round(r.t_final / m.integration.control_period)
        row.update(
            simulated_s=r.t_final,
            control_periods=steps,
            warm_kernel_s=k,
            warm_fly_s=statistics.median(fly_times),
            real_time_factor=r.t_final / k,
            steps_per_s=steps / k,
        )
        res[model] = row
    return res


def warm_kernel(model: str, repeat: int) -> tuple[float, float]:
    """The compiled kernel alone flying the paper's mission on ``model`` (best gains),
    ``repeat`` times on freshly allocated buffers: the median wall time (s) and the
    simulated time (s)."""
    from slungload.simulation import kernel as kn
    from slungload.simulation.mission import kernel_args, pack

    m = mission_for(model)
    a = pack(m, model)
    times, t_final = [], 0.0
    for _ in range(repeat):
        args = kernel_args(m, a)
        t0 = time.perf_counter()
        t_final = kn.simulate(*args)[3]
        times.append(time.perf_counter() - t0)
    return statistics.median(times), t_final


def os4_real_time_factor(repeat: int = 5) -> float:
    """The paper's mission on OS4 (best gains), simulated seconds per wall second of the
    warm kernel, median of ``repeat``."""
    wall, simulated = warm_kernel("os4", repeat)
    return simulated / wall


def batch_figures(
    sizes: list[int], horizon: float, jobs: int, model: str = "os4"
) -> list[dict[str, Any]]:
    import numpy as np

    from slungload import fly
    from slungload.simulation import kernel as kn
    from slungload.simulation.batch import fly_batch
    from slungload.simulation.mission import kernel_args, pack

    base = mission_for(model).with_updates({"integration.stop_time": horizon})
    fly(base, model=model)  # compiled / loaded
    out = []
    rng = np.random.default_rng(0)
    for n in sizes:
        masses = rng.uniform(0.05, 0.2, n)
        missions = [base.with_updates({"load.mass": float(mass)}) for mass in masses]
        t0 = time.perf_counter()
        statuses = fly_batch(missions, model=model, jobs=jobs, reduce=lambda r: r.status)
        wall = time.perf_counter() - t0
        steps = n * round(horizon / base.integration.control_period)
        # the kernel alone: same inputs, packed beforehand, flown the way fly_batch flies them
        packed = [pack(mm, model) for mm in missions]

        def kernel_only(i: int, missions=missions, packed=packed) -> int:
            return int(kn.simulate(*kernel_args(missions[i], packed[i]))[0])

        t0 = time.perf_counter()
        if jobs == 1 or n == 1:  # as fly_batch does: no pool for one thread
            for i in range(n):
                kernel_only(i)
        else:
            with ThreadPoolExecutor(max_workers=jobs) as pool:
                list(pool.map(kernel_only, range(n)))
        kwall = time.perf_counter() - t0
        out.append(
            {
                "model": model,
                "rollouts": n,
                "horizon_s": horizon,
                "rollout_steps": steps,
                "threads": jobs,
                "fly_batch_s": wall,
                "fly_batch_steps_per_s": steps / wall,
                "kernel_only_s": kwall,
                "kernel_only_steps_per_s": steps / kwall,
                "ok": sum(s == "ok" for s in statuses),
            }
        )
        print(
            f"  {model:6s} batch of {n:6d} x {horizon:g} s: "
            f"fly_batch {steps / wall:12,.0f} steps/s, kernel alone {steps / kwall:12,.0f} steps/s",
            flush=True,
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 100, 10000])
    ap.add_argument("--horizon", type=float, default=2.5, help="rollout horizon (s)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument(
        "--batch-models", nargs="+", default=["os4", "design"], choices=["os4", "design"]
    )
    ap.add_argument("--skip-cold", action="store_true")
    ap.add_argument("--skip-peers", action="store_true")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    res: dict[str, Any] = {"machine": machine()}
    print("machine:", json.dumps(res["machine"]))
    print("paper's mission:", flush=True)
    res["mission"] = mission_figures(args.repeat, args.skip_cold)
    for model, r in res["mission"].items():
        cold = (
            f"cold first run {r['first_run_cold_s']:.1f} s, cached first run "
            f"{r['first_run_cached_s']:.2f} s, "
            if "first_run_cold_s" in r
            else ""
        )
        print(
            f"  {model:6s}: {cold}warm kernel {1e3 * r['warm_kernel_s']:.1f} ms for "
            f"{r['simulated_s']:.1f} s simulated ({r['real_time_factor']:,.0f}x real time, "
            f"{r['steps_per_s']:,.0f} steps/s); fly() {1e3 * r['warm_fly_s']:.1f} ms"
        )
    print("batches:", flush=True)
    res["batch"] = [
        row
        for model in args.batch_models
        for row in batch_figures(args.sizes, args.horizon, args.jobs, model)
    ]
    if not args.skip_peers:
        sys.path.insert(0, str(Path(__file__).parent))
        from peers import measure_peers

        print("peers:", flush=True)
        # slungload's OS4 mission timed again just before and after each peer: the
        # machine's speed drifts, and the ratio is only fair between neighbouring runs
        peers = measure_peers(repeats=3, reference=os4_real_time_factor)
        res["peers"] = peers
        for p in peers:
            if p.get("error"):
                print(f"  {p.get('peer')}: failed: {p['error'][:200]}")
                continue
            ours = p["reference"]
            print(
                f"  {p['peer']} {p['version']} ({p['case']}): {p['sim_s_per_wall_s']:.2f} "
                f"simulated s per wall s, {p['steps_per_wall_s']:,.0f} steps/s; slungload OS4 "
                f"{ours:.0f}x real time around it ({p['reference_before']:.0f}x before, "
                f"{p['reference_after']:.0f}x after), "
                f"{ours / p['sim_s_per_wall_s']:,.0f}x faster per simulated second"
            )
    if args.json:
        args.json.write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
