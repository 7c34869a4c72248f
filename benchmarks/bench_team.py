"""Benchmark: how long a team's mission takes to fly (prints figures, asserts nothing).

    python benchmarks/bench_team.py [--n 3] [--models slow design os4] [--horizon S]
                                    [--montecarlo RUNS [--jobs 2] [--room]]

Flies issue 20's mission (``slungload mission --team N [--model os4]``) by the hybrid DOP853
reference, warm (one short flight first, so that imports and compiled code are loaded),
and prints for each model the wall time, the simulated time over the wall time, and the
wall time per control period. ``--horizon`` stops each flight at that time (s), for a
quick look. Issue 20 asks for >= 200x real time at 1 kHz on three vehicles; that is
for the compiled team kernel, which is not built yet (docs/team.md). ``--montecarlo``
then flies that many runs of each model's team study (``study.team.team_study``, seed 1,
the default ``[montecarlo]``: wind drawn) in ``--jobs`` worker processes and prints the
study's throughput: runs per hour, and each run's mean time in its worker. ``--room``
flies the study with docs/team.md's room for the drawn cables and masses (``[team]
weigh_load``, ``pull_gap = 0.03``, ``take_up_limit = 150``, ``vehicle_integral_gain =
20``, ``vehicle_trim``): the file as written fails its runs early (the pick-up chatters),
which is quick and not representative.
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
    ap.add_argument("--montecarlo", type=int, default=0, help="runs of a team study (0: none)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes of the study")
    ap.add_argument("--room", action="store_true", help="the study with room for the draws")
    a = ap.parse_args()
    if a.montecarlo < 0 or a.jobs < 1:
        ap.error("--montecarlo: >= 0 runs; --jobs: >= 1")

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
        if a.montecarlo:
            from slungload.study.team import team_study

            study = m
            if a.room:
                study = m.with_updates({"team": {
                    "weigh_load": True, "pull_gap": 0.03, "take_up_limit": 150.0,
                    "vehicle_integral_gain": 20.0, "vehicle_trim": True,
                }})  # fmt: skip
            t0 = time.perf_counter()
            rows, summary = team_study(study, model, a.montecarlo, 1, jobs=a.jobs)
            wall = time.perf_counter() - t0
            flown = sum(r["wall_s"] for r in rows)
            print(
                f"{model}: team study{' with room' if a.room else ''}, {a.montecarlo} runs in"
                f" {a.jobs} processes:"
                f" {wall:.1f} s wall, {3600 * a.montecarlo / wall:.0f} runs/hour,"
                f" {summary['successes']}/{a.montecarlo} succeeded; per run"
                f" {flown / a.montecarlo:.1f} s in its worker"
            )


if __name__ == "__main__":
    main()
