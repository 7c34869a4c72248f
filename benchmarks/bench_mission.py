"""Benchmark: how long the paper's mission takes to fly (prints figures, asserts nothing).

    python benchmarks/bench_mission.py [--repeat N] [--skip-cold]

Reports, for the design and the OS4 model:
- cold first run: a fresh process with an empty numba cache (compilation included);
- cached first run: a fresh process with the cache already written;
- warm run: the compiled kernel alone, median of N runs in one process;
- the whole ``fly()`` call (kernel plus building the result) and its simulated/real
  time ratio.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

CHILD = """
import time
t0 = time.perf_counter()
from slungload import default_mission, fly
r = fly(default_mission(), model="design")
assert r.ok, r.status
print(time.perf_counter() - t0)
"""


def first_run(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--skip-cold", action="store_true", help="skip the cold-compile runs")
    args = ap.parse_args()

    import numpy as np

    from slungload import default_mission, fly
    from slungload.simulation import kernel as kn
    from slungload.simulation.mission import kernel_args, pack

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}"
    )
    if not args.skip_cold:
        with tempfile.TemporaryDirectory() as d:
            cold = first_run(d)
            cached = first_run(d)
        print(f"first run, cold (compiles):      {cold:8.2f} s")
        print(f"first run, compile cache present: {cached:8.2f} s")

    m = default_mission()
    for model in ("design", "os4"):
        fly(m, model=model)  # compile / load
        kargs = kernel_args(m, pack(m, model))
        kernel_times, fly_times = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            kn.simulate(*kargs)
            kernel_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            r = fly(m, model=model)
            fly_times.append(time.perf_counter() - t0)
        sim_s = r.t_final
        k = statistics.median(kernel_times)
        f = statistics.median(fly_times)
        steps = int(round(sim_s / m.integration.control_period))
        print(
            f"paper mission, {model} model, published gains: {sim_s:.1f} s simulated, "
            f"{steps} control periods at {1 / m.integration.control_period:.0f} Hz"
        )
        print(
            f"  warm kernel (median of {args.repeat}): {k * 1e3:8.1f} ms  "
            f"({sim_s / k:,.0f}x real time, {steps / k:,.0f} steps/s)"
        )
        print(f"  warm fly() call (median):       {f * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
