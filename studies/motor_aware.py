"""The shipped motor-aware set against the paper's controller: the study behind
docs/motor-aware.md (results).

    python studies/motor_aware.py [--gains os4-motor-aware] [--out DIR]

1. The paper's mission on OS4 with both rotor inflows ("momentum", the default, and
   [S1]'s "s1"), for the motor-aware set and, for comparison, the paper's gains and the
   sets tuned before: errors, events (jerks, lift-offs), rotor limits, and whether the
   vehicle still moves once it hovers (psi_R and the rotor-speed spread over the last
   5 s of a 10 s hold at the target).
2. Loop margins of the motor-aware set (slungload margins: the sampled loop linearised
   at the slack hover, the hanging-load hover and the transport's peak speed) for both
   inflows and for motor time constants x0.5, x1 and x2.
3. A steady wind of 0 to 5 m/s, nominal otherwise.

Writes ``DIR/results.json`` and prints the Markdown tables.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from slungload import default_mission, fly
from slungload.analysis.io import write_json
from slungload.analysis.margins import mission_margins
from slungload.gainsets import load_gain_set, with_gains

INFLOWS = ("momentum", "s1")
COMPARE = ("paper", "os4-tuned-integral", "os4-robust")
MOTOR_SCALES = (0.5, 1.0, 2.0)
WINDS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
DOMINANT_HZ = 5.0


def flight(m: Any) -> dict[str, Any]:
    """The nominal flight of ``m`` on OS4, with a 10 s hold to see it hover."""
    r = fly(m.with_updates({"transport.hold": 10.0}), model="os4")
    mt = r.metrics(conditions=False)
    ts = r.timeseries()
    kinds = [e.kind for e in r.events]
    late = ts["t"] > ts["t"][-1] - 5.0
    tr = mt["transport"] or {}
    w = np.column_stack([ts[f"w{i}"] for i in range(1, 5)])[late]
    # the final error at the end of the path (the metric), not after the hold
    r0 = fly(m, model="os4").metrics(conditions=False)
    return {
        "status": r.status,
        "pull_max_mm": 1e3 * mt["pull"]["max_quad_error_m"],
        "transport_max_mm": 1e3 * (r0["transport"] or {}).get("max_load_error_m", np.nan),
        "final_mm": 1e3 * (r0["transport"] or {}).get("final_load_error_m", np.nan),
        "taut_jerks": kinds.count("taut"),
        "liftoffs": kinds.count("liftoff"),
        "landings": kinds.count("landing"),
        "rotor_limit_s": max(
            mt["pull"]["longest_time_at_rotor_limit_s"],
            tr.get("longest_time_at_rotor_limit_s", 0.0),
        ),
        "hover_psi_R_max": float(np.nanmax(ts["psi_R"][late])) if r.ok else None,
        "hover_rotor_spread_rad_s": float(np.ptp(w, axis=0).max()) if r.ok else None,
    }


def margins_summary(m: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for tr in mission_margins(m, "os4")["trims"]:
        dom = [p for p in tr["poles"] if p["natural_frequency_hz"] < DOMINANT_HZ]
        pms = [lp["phase_margin_deg"] for lp in tr["loops"] if lp["phase_margin_deg"] is not None]
        dms = [lp["delay_margin_s"] for lp in tr["loops"] if lp["delay_margin_s"] is not None]
        worst = min(dom, key=lambda p: p["damping_ratio"])
        out[tr["trim"]] = {
            "stable": tr["stable"],
            "phase_margin_deg": {lp["channel"]: lp["phase_margin_deg"] for lp in tr["loops"]},
            "min_phase_margin_deg": min(pms),
            "min_delay_margin_ms": 1e3 * min(dms),
            "min_damping": worst["damping_ratio"],
            "least_damped": f"{worst['natural_frequency_hz']:.2f} Hz {worst['mode']}",
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", default="os4-motor-aware")
    ap.add_argument("--out", type=Path, default=Path("study-motor-aware"))
    a = ap.parse_args()
    t0 = time.perf_counter()
    base = default_mission()
    res: dict[str, Any] = {"gains": a.gains, "flights": {}, "margins": {}, "wind": {}}
    for inflow in INFLOWS:
        for name in (a.gains, *COMPARE):
            m = with_gains(base.with_updates({"os4.inflow": inflow}), load_gain_set(name))
            res["flights"][f"{inflow}/{name}"] = flight(m)
    aware = with_gains(base, load_gain_set(a.gains))
    for inflow in INFLOWS:
        for k in MOTOR_SCALES:
            m = aware.with_updates({"os4.inflow": inflow, "os4.motor_time_scale": k})
            res["margins"][f"{inflow}/x{k:g}"] = margins_summary(m)
    for v in WINDS:
        m = aware.with_updates({"wind.steady": [v, 0.0, 0.0], "load.drag_area": 0.005})
        r = fly(m, model="os4")
        tr = r.metrics(conditions=False)["transport"] or {}
        res["wind"][f"{v:g}"] = {
            "status": r.status,
            "transport_max_mm": 1e3 * (tr.get("max_load_error_m") or np.nan),
            "final_mm": 1e3 * (tr.get("final_load_error_m") or np.nan),
        }
    res["wall_time_s"] = time.perf_counter() - t0
    a.out.mkdir(parents=True, exist_ok=True)
    write_json(res, a.out / "results.json")
    print(
        "| inflow / gains | status | pull max (mm) | transport max (mm) | final (mm) |"
        " jerks | lift-offs | landings | at a rotor limit (s) | hover ψ_R max |"
        " hover rotor spread (rad/s) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for k, f in res["flights"].items():
        hp = f["hover_psi_R_max"]
        hs = f["hover_rotor_spread_rad_s"]
        print(
            f"| {k} | {f['status'].split(':')[0]} | {f['pull_max_mm']:.1f} |"
            f" {f['transport_max_mm']:.1f} | {f['final_mm']:.1f} | {f['taut_jerks']} |"
            f" {f['liftoffs']} | {f['landings']} | {f['rotor_limit_s']:.3f} |"
            f" {'-' if hp is None else f'{hp:.1e}'} | {'-' if hs is None else f'{hs:.1f}'} |"
        )
    print()
    print(
        "| inflow / motor time constants | trim | stable | min phase margin (deg) |"
        " min delay margin (ms) | min damping (< 5 Hz) | least damped |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for k, trims in res["margins"].items():
        for trim, s in trims.items():
            print(
                f"| {k} | {trim} | {'yes' if s['stable'] else 'no'} |"
                f" {s['min_phase_margin_deg']:.1f} | {s['min_delay_margin_ms']:.1f} |"
                f" {s['min_damping']:.2f} | {s['least_damped']} |"
            )
    print()
    print("| steady wind (m/s) | status | transport max (mm) | final (mm) |")
    print("| --- | --- | --- | --- |")
    for v, s in res["wind"].items():
        print(
            f"| {v} | {s['status'].split(':')[0]} | {s['transport_max_mm']:.1f} |"
            f" {s['final_mm']:.1f} |"
        )
    print(f"\nwall time {res['wall_time_s']:.0f} s")


if __name__ == "__main__":
    main()
