"""Benchmark: how long a team's mission takes to fly (prints figures, asserts nothing).

    python benchmarks/bench_team.py [--n 3] [--models slow design os4] [--horizon S]

Flies issue 20's mission (``slungload mission --team N [--model os4]``) by the hybrid DOP853
reference, warm (one short flight first, so that imports and compiled code are loaded),
and prints for each model the wall time, the simulated time over the wall time, and the
wall time per control period. ``--horizon`` stops each flight at that time (s), for a
quick look. Issue 20 asks for >= 200x real time at 1 kHz on three vehicles; that is
for the compiled team kernel, which is not built yet (docs/team.md).
"""

from __future__ import annotations

import argparse
import platform
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=3, help="vehicles (1-6)")
    ap.add_argument(
        "--models", nargs="+", default=["slow", "design"], choices=["slow", "design", "os4"]
    )
    ap.add_argument("--horizon", type=float, default=0.0, help="stop at this time (s); 0: all")
    a = ap.parse_args()

    from slungload.config import team_mission
    from slungload.simulation.team_mission import fly_team, team_setup

    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    for model in a.models:
        m = team_mission(a.n, model)
        integ = {"control_period": 0.01} if model == "slow" else {}
        if a.horizon > 0:
            integ["stop_time"] = a.horizon
        m = m.model_copy(update={"integration": m.integration.model_copy(update=integ)})
        warm = m.model_copy(
            update={"integration": m.integration.model_copy(update={"stop_time": 0.05})}
        )
        fly_team(team_setup(warm, model))
        setup = team_setup(m, model)
        t0 = time.perf_counter()
        f = fly_team(setup)
        wall = time.perf_counter() - t0
        sim = f.t[-1]
        periods = sim / m.integration.control_period
        print(
            f"{model}: {a.n} vehicles, {sim:.2f} s flown at"
            f" {1e3 * m.integration.control_period:g} ms periods ({f.status}):"
            f" {wall:.2f} s wall, {sim / wall:.2f}x real time,"
            f" {1e6 * wall / periods:.0f} us per control period"
        )


if __name__ == "__main__":
    main()
