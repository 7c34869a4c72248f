"""Benchmark: how long a team's mission takes to fly (prints figures, asserts nothing).

    python benchmarks/bench_team.py [--n 3] [--models slow design os4] [--horizon S]
                                    [--methods rk4 dop853]
                                    [--montecarlo RUNS [--jobs 2] [--room]]

Flies issue 20's mission (``slungload mission --team N [--model os4]``) by each of
``--methods``, side by side: the whole flight in one compiled call
(``simulation.team_flight``, what ``slungload run`` flies on point masses and the design
model; OS4 flies the loop held from Python, ``rk4``), the loop held from Python with the
compiled RK4, and the DOP853 reference; warm (one short flight first, so that imports and compiled
code are loaded), and prints for each model and method the wall time, the simulated time
over the wall time, the wall time per control period and, with both methods, the
largest difference of the bodies' positions between them. ``--horizon`` stops each
flight at that time (s), for a quick look. Issue 20 asks for >= 200x real time at 1 kHz
on three vehicles (docs/team.md). ``--montecarlo``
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
    ap.add_argument(
        "--methods", nargs="+", default=["compiled", "dop853"],
        choices=["compiled", "rk4", "dop853"],
    )  # fmt: skip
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
        flights = {}
        for method in a.methods:
            if method == "compiled" and model == "os4":
                method = "rk4"  # (OS4's motor-aware layer is Python: the loop held from it)
            fly_team(team_setup(warm, model), method)
            setup = team_setup(m, model)
            t0 = time.perf_counter()
            f = flights[method] = fly_team(setup, method)
            wall = time.perf_counter() - t0
            sim = f.t[-1]
            periods = sim / m.integration.control_period
            print(
                f"{model} ({method}): {a.n} vehicles, {sim:.2f} s flown at"
                f" {1e3 * m.integration.control_period:g} ms periods ({f.status},"
                f" {len(f.events)} events): {wall:.2f} s wall, {sim / wall:.2f}x real time,"
                f" {1e6 * wall / periods:.0f} us per control period"
            )
        if len(flights) == 2:
            d = _difference(*flights.values(), a.n)
            names = " against ".join(flights)
            print(f"{model}: {names}, the bodies' positions differ by {d:.2e} m")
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


def _difference(a, b, n: int) -> float:
    """Largest difference of the bodies' positions (m) at the times both flights have."""
    import numpy as np

    A = {round(t, 9): y for t, y in zip(a.t, a.y, strict=True)}
    B = {round(t, 9): y for t, y in zip(b.t, b.y, strict=True)}
    pos = np.r_[0 : 3 * n, 6 * n : 6 * n + 3]
    return max(np.abs(A[t][pos] - B[t][pos]).max() for t in sorted(set(A) & set(B)))


if __name__ == "__main__":
    main()
