"""Benchmark: batch throughput of the fast path (prints figures, asserts nothing).

python benchmarks/bench_batch.py [--n 16] [--jobs 1 2]
"""

from __future__ import annotations

import argparse
import time

from slungload import default_mission, fly
from slungload.gainsets import DEFAULT_FOR_MODEL, load_gain_set, with_gains
from slungload.simulation.batch import fly_batch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16, help="missions per batch")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--model", default="design", choices=sorted(DEFAULT_FOR_MODEL))
    args = ap.parse_args()
    # the best gains known for the model (the published ones crash on OS4 at 5.7 s)
    base = with_gains(default_mission(), load_gain_set(DEFAULT_FOR_MODEL[args.model]))
    missions = [base.with_updates({"load.mass": 0.05 + 0.01 * i}) for i in range(args.n)]
    fly(base, model=args.model)  # compile / load
    dt_ctrl = base.integration.control_period
    for jobs in args.jobs:
        t0 = time.perf_counter()
        # the periods actually flown: a run that crashes early counts only its own
        flown = fly_batch(missions, model=args.model, jobs=jobs, reduce=lambda r: r.t_final)
        dt = time.perf_counter() - t0
        steps = sum(round(t / dt_ctrl) for t in flown)
        print(
            f"{args.model}: {args.n} missions, {jobs} thread(s): {dt:6.2f} s, "
            f"{steps / dt:,.0f} control periods/s, {dt / args.n * 1e3:.0f} ms/mission"
        )


if __name__ == "__main__":
    main()
