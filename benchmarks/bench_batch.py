"""Benchmark: batch throughput of the fast path (prints figures, asserts nothing).

python benchmarks/bench_batch.py [--n 16] [--jobs 1 2]
"""

from __future__ import annotations

import argparse
import time

from slungload import default_mission, fly
from slungload.simulation.batch import fly_batch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16, help="missions per batch")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--model", default="design")
    args = ap.parse_args()
    base = default_mission()
    missions = [base.with_updates({"load.mass": 0.05 + 0.01 * i}) for i in range(args.n)]
    fly(base, model=args.model)  # compile / load
    steps = (base.pull.duration + base.transport.duration) / base.integration.control_period
    for jobs in args.jobs:
        t0 = time.perf_counter()
        fly_batch(missions, model=args.model, jobs=jobs)
        dt = time.perf_counter() - t0
        print(
            f"{args.model}: {args.n} missions, {jobs} thread(s): {dt:6.2f} s, "
            f"{args.n * steps / dt:,.0f} control periods/s, {dt / args.n * 1e3:.0f} ms/mission"
        )


if __name__ == "__main__":
    main()
