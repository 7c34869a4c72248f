"""Robustness of the paper's mission on OS4: the study behind docs/robustness.md.

    python studies/robustness.py [--n 200] [--sweep-runs 10] [--jobs 1] [--out DIR]

Part A: Monte Carlo with the default uncertainties (``[montecarlo]`` defaults) for the
published gains and the tuned sets (``os4-robust`` itself tuned on sampled plants).
Part B, for each set of ``SWEEP_GAINS``: one uncertainty at a time, the others at their
nominal values, at growing sizes, to find where the controller breaks (the first size
at which fewer than half of the runs succeed). Every study is resumable (each is a
:func:`slungload.study.montecarlo.run_study` directory under ``--out``) and seeded.
Writes ``DIR/results.json`` and prints the Markdown tables of docs/robustness.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from slungload import default_mission
from slungload.analysis.io import write_json
from slungload.config import Mission
from slungload.gainsets import load_gain_set, with_gains
from slungload.study.montecarlo import Study, run_study, summarise

#: part A's sets, on the default OS4 model (the physical rotor inflow): the paper's, the
#: best set tuned on [S1]'s inflow before, and the motor-aware controller's
GAIN_SETS = (
    "paper", "os4-robust", "os4-motor-aware", "os4-motor-aware-observer", "os4-state-feedback"
)  # fmt: skip
#: the sets swept in part B (os4-robust was tuned on runs of study seed 0: keep the
#: study's seed different)
SWEEP_GAINS = ("os4-motor-aware", "os4-motor-aware-observer", "os4-state-feedback")
MODEL = "os4"

#: Everything fixed at its nominal value: no error, no wind, no noise, no delay.
NOMINAL: dict[str, Any] = {
    "load_mass_factor": ("fixed", 1.0),
    "cable_length_factor": ("fixed", 1.0),
    "load_position_error": ("fixed", 0.0),
    "wind_speed": ("fixed", 0.0),
    "gust_wind_speed": ("fixed", 0.0),
    "sensor_delay": ("fixed", 0.0),
    "noise_position": ("fixed", 0.0),
    "noise_velocity": ("fixed", 0.0),
    "noise_attitude": ("fixed", 0.0),
    "noise_rate": ("fixed", 0.0),
    "motor_time_factor": ("fixed", 1.0),
}

DEFAULT_NOISE = {
    "noise_position": 0.001,
    "noise_velocity": 0.005,
    "noise_attitude": 0.002,
    "noise_rate": 0.005,
}

#: (name, unit, levels, updates for a level). Random parts at each level: wind
#: direction and gust/sensor seeds, the sign of errors, the fault's rotor and time.
SWEEPS: list[tuple[str, str, list[float], Any]] = [
    ("steady wind", "m/s", [1, 2, 4, 5, 6, 8, 10], lambda v: {"wind_speed": ("fixed", v)}),
    ("gusts W20", "m/s", [2, 4, 6, 8, 12, 16], lambda v: {"gust_wind_speed": ("fixed", v)}),
    (
        "load mass factor",
        "",
        [0.5, 0.75, 1.25, 1.5, 2.0, 3.0],
        lambda v: {"load_mass_factor": ("fixed", v)},
    ),
    (
        "cable length factor",
        "",
        [0.9, 0.95, 0.98, 1.02, 1.05, 1.1],
        lambda v: {"cable_length_factor": ("fixed", v)},
    ),
    (
        "load position error (std per axis)",
        "m",
        [0.01, 0.02, 0.05, 0.1, 0.2],
        lambda v: {"load_position_error": ("normal", v)},
    ),
    (
        "sensor delay",
        "ms",
        [1, 2, 4, 6, 10, 15, 20],
        lambda v: {"sensor_delay": ("fixed", v / 1000.0)},
    ),
    (
        "sensor noise (x default levels)",
        "",
        [1, 2, 5, 10, 20],
        lambda v: {k: ("fixed", v * s) for k, s in DEFAULT_NOISE.items()},
    ),
    (
        "motor time-constant factor",
        "",
        [0.5, 1.5, 2.0, 2.5, 3.0, 4.0],
        lambda v: {"motor_time_factor": ("fixed", v)},
    ),
    ("rotor thrust loss", "", [0.1, 0.2, 0.3, 0.4, 0.5], lambda v: {"fault": v}),
]


def with_distributions(m: Mission, spec: dict[str, Any]) -> Mission:
    upd: dict[str, Any] = {}
    for name, val in spec.items():
        if name == "fault":
            upd.update(
                {
                    "montecarlo.fault_probability": 1.0,
                    "montecarlo.fault_thrust_loss.kind": "fixed",
                    "montecarlo.fault_thrust_loss.value": float(val),
                }
            )
            continue
        kind, v = val
        upd[f"montecarlo.{name}.kind"] = kind
        if kind == "normal":
            upd[f"montecarlo.{name}.mean"] = 0.0
            upd[f"montecarlo.{name}.std"] = float(v)
        else:
            upd[f"montecarlo.{name}.value"] = float(v)
    return m.with_updates(upd)


def compact(s: dict[str, Any]) -> dict[str, Any]:
    fe = s["errors_m"]["transport_final_load_error_m"]
    me = s["errors_m"]["transport_max_load_error_m"]
    return {
        "runs": s["runs"],
        "success_rate": s["success_rate"],
        "ci95": s["success_rate_ci95"],
        "statuses": s["statuses"],
        "final_error_m": fe,
        "max_error_m": me,
        "pull_error_m": s["errors_m"]["pull_max_quad_error_m"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="runs per gain set (part A)")
    ap.add_argument("--sweep-runs", type=int, default=10, help="runs per sweep level (part B)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out", type=Path, default=Path("studies/out/robustness"))
    ap.add_argument("--skip-sweeps", action="store_true")
    args = ap.parse_args()
    results: dict[str, Any] = {
        "model": MODEL, "seed": args.seed, "default": {}, "nominal": {}, "sweeps": {}
    }  # fmt: skip
    t0 = time.perf_counter()

    for gs in GAIN_SETS:
        m = with_gains(default_mission(), load_gain_set(gs))
        st = Study(mission=m, model=MODEL, seed=args.seed, gain_set=gs)
        rows, info = run_study(st, args.n, args.out / f"default-{gs}", jobs=args.jobs)
        s = summarise(rows, st)
        results["default"][gs] = {**compact(s), "sensitivity": s["sensitivity"]}
        print(
            f"[{time.perf_counter() - t0:7.0f} s] default uncertainties, {gs}: "
            f"{s['successes']}/{s['runs']}",
            flush=True,
        )

    if not args.skip_sweeps:
        for gs in SWEEP_GAINS:
            results["nominal"][gs], results["sweeps"][gs] = sweeps(gs, args, t0)
    results["wall_s"] = time.perf_counter() - t0
    write_json(results, args.out / "results.json")
    print(markdown(results))


def sweeps(gs: str, args: argparse.Namespace, t0: float) -> tuple[dict, dict]:
    """Part B for gain set ``gs``: the nominal run, and each uncertainty alone at its levels."""
    base = with_distributions(with_gains(default_mission(), load_gain_set(gs)), NOMINAL)
    # (the sets' directories: the first set swept keeps the layout of earlier studies)
    root = args.out if gs == SWEEP_GAINS[0] else args.out / gs
    st = Study(mission=base, model=MODEL, seed=args.seed, gain_set=gs)
    rows, _ = run_study(st, 1, root / "nominal", jobs=args.jobs)
    nominal = compact(summarise(rows, st))
    found: dict[str, Any] = {}
    for name, unit, levels, make in SWEEPS:
        out = []
        for v in levels:
            m = with_distributions(base, make(v))
            st = Study(mission=m, model=MODEL, seed=args.seed, gain_set=gs)
            tag = "".join(c if c.isalnum() else "-" for c in name)
            rows, _ = run_study(st, args.sweep_runs, root / f"sweep-{tag}-{v}", args.jobs)
            out.append({"level": v, **compact(summarise(rows, st))})
            print(
                f"[{time.perf_counter() - t0:7.0f} s] {gs}: {name} = {v} {unit}: "
                f"{out[-1]['success_rate']:.0%}",
                flush=True,
            )
        breaks = next((o["level"] for o in out if o["success_rate"] < 0.5), None)
        found[name] = {"unit": unit, "levels": out, "breaks_at": breaks}
    return nominal, found


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{1e3 * v:.3g}"


def markdown(r: dict[str, Any]) -> str:
    lines = [
        "| gain set | success | 95 % CI | final error p50 / p95 / max (mm) |"
        " max error p50 / p95 (mm) | statuses |",
        "|---|---|---|---|---|---|",
    ]
    for gs, s in r["default"].items():
        fe, me = s["final_error_m"], s["max_error_m"]
        lo, hi = s["ci95"]
        st = ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items()))
        lines.append(
            f"| {gs} | {100 * s['success_rate']:.1f} % | {100 * lo:.1f} .. {100 * hi:.1f} % | "
            f"{_mm(fe['p50'])} / {_mm(fe['p95'])} / {_mm(fe['max'])} | "
            f"{_mm(me['p50'])} / {_mm(me['p95'])} | {st} |"
        )
    for gs, found in r.get("sweeps", {}).items():
        lines += [
            "",
            f"{gs}:",
            "",
            "| uncertainty | level: success, final error p50 (mm) | breaks at |",
            "|---|---|---|",
        ]
        for name, sw in found.items():
            cells = "; ".join(
                f"{o['level']}{sw['unit']}: {100 * o['success_rate']:.0f} %, "
                f"{_mm(o['final_error_m']['p50'])}"
                for o in sw["levels"]
            )
            b = "-" if sw["breaks_at"] is None else f"{sw['breaks_at']} {sw['unit']}"
            lines.append(f"| {name} | {cells} | {b} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
