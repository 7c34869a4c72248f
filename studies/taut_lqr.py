"""A taut-phase state feedback designed with the motors in it (issue 16, MA7): the gain
set and the linear study behind docs/state-feedback.md.

    python studies/taut_lqr.py gainset --scales JSON [--force-observer 5] --out FILE.toml
    python studies/taut_lqr.py report --scales JSON [--design-plant P] [--out FILE.json]
    python studies/taut_lqr.py robust --scales JSON [--force-observer 5]
        [--force-observer-pull 10] [--soft CASES] [--no-wind-step]
        [--motor-time-scale S] --out FILE.toml
    python studies/taut_lqr.py report --gains FILE.toml [--out FILE.json]

``gainset`` designs the gain of the scales ``JSON`` (``START`` updated by it) and writes
the shipped ``os4-motor-aware`` set with that gain as ``[gains.motor] state_feedback``
(MA7), the command filter and the torque observer off, the vertical force observer at
``--force-observer``; ``report`` writes every case's margins of that gain.

The gain is LQR on the taut hover of the ``first-order-motors`` plant whose motors have
the lead's time constant (slungload.analysis.state_feedback: the motors folded into the
lead's motor model, so the gain feeds back only what the controller has). It is then
carried to the linearised OS4 plant, both inflows, motor time constants x0.5, x1, x2, at
the taut hover and the transport path's peak speed, and read with the same margin tools
as the shipped controller (slungload.analysis.margins.analyse_gain). The command filter
and the observers are off in every case: the state feedback has no use for them.

The weights are Bryson's (``1/scale²``; ``START``, and the load's own position and
velocity through ``LOAD_KEYS``). They were chosen by hand, flight by flight and
linearisation by linearisation (docs/state-feedback.md has the steps); a Nelder-Mead
search over their logarithms on the margins alone moved nowhere in 65 evaluations (it
was dropped). ``report`` is the linear part only; the flights and the Monte Carlo of
the written set come from ``slungload`` itself (the commands in docs/state-feedback.md).
``report --design-plant os4-first-order`` designs on OS4's own rotors instead (the
variant docs/state-feedback.md tried and did not keep).

``robust`` starts from that LQR gain and refines it on OS4's loops of several plants at
once (slungload.analysis.robust_feedback): the nominal plant's taut hover and transport
peak must meet issue 16's targets (phase 45°, delay 20 ms, damping 0.4) with a wind-step
figure no worse than the LQR gain's (``HARD``), and the least requirement over [S1]'s
inflow and motor time constants x0.5 and x2 (``SOFT``) is maximised; the load's position
loop (positions, velocities, integral, cable angle) may change by ``OUTER_BOUNDS``, the
swing rate, attitude and lead entries by ``INNER_BOUNDS``. It writes the set as
``gainset`` does, and every requirement at the result to ``--report``
(docs/taut-lqr-robust.json). ``--soft momentum/x2/taut-hover`` (and ``--no-wind-step``,
the hard cases without their wind-step figure) asks how far one case can be pushed with
the nominal cases' targets held: docs/state-feedback.md's bound at motors x2.
``report --gains``
reports a written set's gain instead of designing one.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from slungload import default_mission
from slungload.analysis.io import atomic_write_text, write_json
from slungload.analysis.margins import analyse_gain, linearise, wind_input
from slungload.analysis.robust_feedback import LoopCase, refine_gain
from slungload.analysis.state_feedback import (
    gain_on_chart,
    load_outputs,
    lqr_gain,
    motor_model_reduction,
)
from slungload.config import Mission
from slungload.config.schema import mission_from_dict

# ``robust``: the range of θ (K = K₀ (1 + θ)) for the load's position loop's columns (the
# coordinates starting with OUTER) and for the others, as `slungload tune` refines a gain
from slungload.tuning.state_feedback import INNER_BOUNDS, OUTER, OUTER_BOUNDS

ROOT = Path(__file__).resolve().parent.parent

#: the state and input scales searched (chart-name prefixes; m, m/s, rad, 1/s, rad/s, m s;
#: N, N m), with the hand-picked start
START: dict[str, float] = {
    "x_Q": 0.15, "y_Q": 0.15, "z_Q": 0.05, "vx_Q": 0.3, "vy_Q": 0.3, "vz_Q": 0.3,
    "eta": 0.05, "nu": 0.5, "delta_x": 0.1, "delta_y": 0.1, "delta_z": 0.1,
    "Omega_x": 1.0, "Omega_y": 1.0, "Omega_z": 1.0, "XI": 0.3, "lead": 30.0,
    "U": 0.5, "tau_xy": 0.01, "tau_z": 0.01,
}  # fmt: skip
#: OS4 cases: (inflow, motor time scale)
CASES: tuple[tuple[str, float], ...] = (
    ("momentum", 1.0), ("s1", 1.0), ("momentum", 0.5), ("momentum", 2.0), ("s1", 0.5),
    ("s1", 2.0),
)  # fmt: skip
TRIMS = ("taut-hover", "transport-peak")
TARGET = {"pm": 45.0, "dm": 0.020, "zeta": 0.4}
#: ``robust``: the cases that must meet the targets (inflow, motor scale, trim), with a
#: wind input; and those whose least requirement is maximised
HARD: tuple[tuple[str, float, str], ...] = (
    ("momentum", 1.0, "taut-hover"), ("momentum", 1.0, "transport-peak"),
)  # fmt: skip
SOFT: tuple[tuple[str, float, str], ...] = (
    ("s1", 1.0, "taut-hover"), ("momentum", 0.5, "taut-hover"), ("momentum", 2.0, "taut-hover"),
    ("s1", 0.5, "taut-hover"),
)  # fmt: skip


#: ``--motor-time-scale``: the identified motors' time constants over OS4's, for a gain
#: designed on slower or faster motors that the controller knows (its lead's
#: ``time_constant`` and the plant's ``os4.motor_time_scale`` both scaled; the cases'
#: ``xSCALE`` are then relative to them)
MOTORS = 1.0


def base_dict() -> dict[str, Any]:
    """The default mission with the cascade's set (os4-motor-aware), filter and observers
    off, the motors :data:`MOTORS` times OS4's."""
    from slungload.gainsets import load_gain_set, with_gains

    m = with_gains(default_mission("os4"), load_gain_set("os4-motor-aware"))
    d = m.model_dump(mode="json")
    mot = d["gains"]["motor"]
    mot["command_filter_frequency"] = 0.0
    mot["torque_observer"] = 0.0
    mot["force_observer"] = 0.0
    mot["time_constant"] *= MOTORS
    d["os4"]["motor_time_scale"] = MOTORS
    return d


#: the plants a gain may be designed on: the design model with first-order motors, or
#: OS4 (its rotor aerodynamics and drag) with first-order motors; both with the lead's
#: own time constant, so that the motors are the lead's model (state_feedback module doc)
DESIGN_PLANTS = ("first-order-motors", "os4-first-order")


def design_mission(plant: str = "first-order-motors") -> Mission:
    """The design plant's mission (:data:`DESIGN_PLANTS`)."""
    d = base_dict()
    tc = d["gains"]["motor"]["time_constant"]
    if plant == "first-order-motors":
        d["plant"]["settings"] = {"first-order-motors": {"time_constant": tc}}
    else:
        d["os4"]["motor"] = "first-order"
        d["os4"]["motor_time_constant"] = tc
    return mission_from_dict(d)


def design_linearisation(plant: str = "first-order-motors") -> Any:
    model = "first-order-motors" if plant == "first-order-motors" else "os4"
    return linearise(design_mission(plant), model, "taut-hover")


def os4_mission(inflow: str, scale: float) -> Mission:
    d = base_dict()
    d["os4"]["inflow"] = inflow
    d["os4"]["motor_time_scale"] = MOTORS * scale
    return mission_from_dict(d)


#: scales on the load's position and velocity (m, m/s), weighted through their rows on
#: the chart (state_feedback.load_outputs); absent = not weighted
LOAD_KEYS = ("rL_xy", "rL_z", "vL_xy", "vL_z")


def scales_of(p: dict[str, float]) -> tuple[dict[str, float], list[float]]:
    st = {k: v for k, v in p.items() if k not in ("U", "tau_xy", "tau_z", *LOAD_KEYS)}
    return st, [p["U"], p["tau_xy"], p["tau_xy"], p["tau_z"]]


def design_gain(lin: Any, p: dict[str, float]) -> Any:
    """The LQR gain of scales ``p`` on the design linearisation ``lin``."""
    st, inp = scales_of(p)
    extra = None
    if any(k in p for k in LOAD_KEYS):
        _, _, names = motor_model_reduction(lin)
        Cr, Cv = load_outputs(lin, names)
        keys = ("rL_xy", "rL_xy", "rL_z", "vL_xy", "vL_xy", "vL_z")
        w = np.array([1.0 / p[k] ** 2 if k in p else 0.0 for k in keys])
        C = np.vstack([Cr, Cv])
        extra = C.T @ np.diag(w) @ C
    return lqr_gain(lin, st, inp, extra)


def summary(a: dict[str, Any]) -> dict[str, Any]:
    """Min phase margin (deg), min delay margin (s), min damping under 5 Hz, the slowest
    non-integral load pole (Hz), stability, of one :func:`analyse_gain` result."""
    pms = [lp["phase_margin_deg"] for lp in a["loops"] if lp["phase_margin_deg"] is not None]
    dms = [lp["delay_margin_s"] for lp in a["loops"] if lp["delay_margin_s"] is not None]
    poles = [p for p in a["poles"] if p["natural_frequency_hz"] < 5.0]
    load = [p["natural_frequency_hz"] for p in poles if p["mode"] in ("position", "load")]
    least = min(poles, key=lambda p: p["damping_ratio"]) if poles else None
    return {
        "stable": a["stable"],
        "pm_deg": min(pms) if pms else None,
        "dm_s": float(min(dms)) if dms else None,
        "zeta": least["damping_ratio"] if least else None,
        "least_damped": (
            f"{least['natural_frequency_hz']:.2f} Hz {least['mode']}" if least else None
        ),
        "load_pole_hz": float(min(load)) if load else None,
        "loops": {lp["channel"]: lp for lp in a["loops"]},
    }


class Study:
    """The design linearisation and OS4's at every case of :data:`CASES` and :data:`TRIMS`."""

    def __init__(self, plant: str = "first-order-motors") -> None:
        t0 = time.perf_counter()
        self.design = design_linearisation(plant)
        self.cases: dict[str, Any] = {}
        for inflow, sc in CASES:
            m = os4_mission(inflow, sc)
            for trim in TRIMS:
                self.cases[f"{inflow}/x{sc:g}/{trim}"] = linearise(m, "os4", trim)
        print(f"linearised {1 + len(self.cases)} loops in {time.perf_counter() - t0:.0f} s")

    def evaluate(self, p: dict[str, float], gains: Path | None = None) -> dict[str, Any]:
        """Every case's :func:`summary` with the gain of scales ``p`` (or, with ``gains``,
        the ``[gains.motor] state_feedback`` of that set, on the coordinates of ``p``'s)."""
        fb = design_gain(self.design, p)
        if gains is not None:
            from dataclasses import replace

            from slungload.gainsets import load_gain_set

            sf = load_gain_set(str(gains)).motor.state_feedback
            if sf is None:
                raise SystemExit(f"--gains: {gains} has no [gains.motor] state_feedback")
            fb = replace(fb, K=np.array(sf, dtype=float))
        out = {
            "design": summary(analyse_gain(self.design, gain_on_chart(fb, self.design.chart.names)))
        }
        for key, lin in self.cases.items():
            out[key] = summary(analyse_gain(lin, gain_on_chart(fb, lin.chart.names)))
        return {"scales": p, "gain": fb.K.tolist(), "names": list(fb.names), "cases": out}


def table(r: dict[str, Any]) -> str:
    head = "| case | stable | min PM (deg) | min DM (ms) | min ζ (< 5 Hz) | least damped |"
    rows = [head + " load pole (Hz) |", "|---|---|---|---|---|---|---|"]
    for k, s in r["cases"].items():
        pm = f"{s['pm_deg']:.1f}" if s["pm_deg"] is not None else "-"
        dm = f"{1e3 * s['dm_s']:.0f}" if s["dm_s"] is not None else "-"
        z = f"{s['zeta']:.2f}" if s["zeta"] is not None else "-"
        lp = f"{s['load_pole_hz']:.3f}" if s["load_pole_hz"] else "-"
        ok = "yes" if s["stable"] else "no"
        rows.append(f"| {k} | {ok} | {pm} | {dm} | {z} | {s['least_damped']} | {lp} |")
    return "\n".join(rows)


def case_arg(text: str) -> tuple[str, float, str]:
    """``inflow/xSCALE/trim`` (as the report's keys) -> ``(inflow, scale, trim)``."""
    try:
        inflow, sc, trim = text.strip().split("/")
        scale = float(sc.removeprefix("x"))
    except ValueError:
        raise SystemExit(f"--soft: {text!r} is not inflow/xSCALE/trim") from None
    if inflow not in ("momentum", "s1") or trim not in TRIMS or not 0.25 <= scale <= 4.0:
        raise SystemExit(
            f"--soft: {text!r}: inflow momentum or s1, scale 0.25-4, trim one of {TRIMS}"
        )
    return inflow, scale, trim


def scales_arg(text: str) -> dict[str, float]:
    p = dict(START)
    p.update({k: float(v) for k, v in json.loads(text).items()})
    return p


def write_set(a: argparse.Namespace, K: np.ndarray, how: str) -> None:
    """Write the set of gain ``K`` (``gainset``'s header, ``how`` the design's lines)."""
    from slungload.config.toml import gains_to_toml
    from slungload.gainsets import load_gain_set

    p = scales_arg(a.scales)
    g = load_gain_set("os4-motor-aware")
    motor = g.motor.model_copy(
        update={
            "command_filter_frequency": 0.0,
            "torque_observer": 0.0,
            "force_observer": a.force_observer,
            "force_observer_pull": a.force_observer_pull,
            "state_feedback": tuple(tuple(float(k) for k in row) for row in K),
        }
    )
    g = g.model_copy(update={"motor": motor})
    header = (
        f"{a.name}: os4-motor-aware with the taut transport flown by the state feedback"
        f" MA7\n(controllers/state_feedback.py, docs/state-feedback.md): {how}"
        " LQR on the taut hover of\nthe first-order-motors plant with the lead's time constant"
        " (analysis/state_feedback.py),\nBryson scales (m, m/s, rad, 1/s, rad/s, m s; N,"
        f" N m):\n{json.dumps(p)}\nwritten by: python studies/taut_lqr.py {a.cmd} --scales"
        f" '{a.scales}' --force-observer {a.force_observer:g} --force-observer-pull"
        f" {a.force_observer_pull:g}"
        + (f" --motor-time-scale {MOTORS:g}" if MOTORS != 1.0 else "")
        + "\nThe command filter (MA3) and"
        " the torque observer (MA5) are off: the gain has no use for\nthe first, and the"
        " second cost the slow-motor flights (docs/state-feedback.md)."
    )
    atomic_write_text(a.out, gains_to_toml(g, header))
    print(f"wrote {a.out}")


def gainset(a: argparse.Namespace) -> None:
    fb = design_gain(design_linearisation(), scales_arg(a.scales))
    write_set(a, fb.K, "K is")


def robust(a: argparse.Namespace) -> None:
    soft_cases = SOFT if a.soft is None else tuple(case_arg(c) for c in a.soft.split(","))
    t0 = time.perf_counter()
    design = design_linearisation()
    fb = design_gain(design, scales_arg(a.scales))

    def case(inflow: str, sc: float, trim: str, wind: bool) -> LoopCase:
        m = os4_mission(inflow, sc)
        lin = linearise(m, "os4", trim)
        return LoopCase(
            f"{inflow}/x{sc:g}/{trim}", lin, fb.names, wind_input(m, "os4", lin) if wind else None
        )

    hard = [case(*c, wind=not a.no_wind_step) for c in HARD]
    soft = [case(*c, wind=False) for c in soft_cases]
    print(f"linearised {len(hard) + len(soft)} loops in {time.perf_counter() - t0:.0f} s")
    outer = [any(n.startswith(o) for o in OUTER) for n in fb.names]

    def bounds(row: int, col: int) -> tuple[float, float]:
        return OUTER_BOUNDS if outer[col] else INNER_BOUNDS

    def show(i: int, t: float, least: str) -> None:
        print(f"  iteration {i}: t = {t:.4f} ({least})", flush=True)

    r = refine_gain(fb.K, hard, soft, bounds, max_iter=a.max_iter, callback=show)
    print(f"{r.message}: t = {r.t:.4f} after {r.iterations} iterations,"
          f" {time.perf_counter() - t0:.0f} s")  # fmt: skip
    write_set(
        a, r.K, "K is refined on OS4's loops of several plants\n(analysis/robust_feedback.py) from"
    )
    write_json(
        {
            "command": "python " + " ".join(sys.argv), "targets": TARGET,
            "hard": [c.key for c in hard], "soft": [c.key for c in soft],
            "wind_step": not a.no_wind_step,
            "bounds": {"outer": OUTER_BOUNDS, "inner": INNER_BOUNDS, "outer_columns": OUTER},
            "t": r.t, "iterations": r.iterations, "kept": r.kept, "message": r.message,
            "requirements": r.requirements, "theta": r.theta.tolist(), "gain": r.K.tolist(),
            "start_gain": fb.K.tolist(), "names": list(fb.names),
        },
        a.report,
    )  # fmt: skip
    print(f"wrote {a.report}")


def report(a: argparse.Namespace) -> None:
    p = scales_arg(a.scales)
    r = Study(a.design_plant).evaluate(p, a.gains)
    print(table(r))
    write_json({"command": "python " + " ".join(sys.argv), "targets": TARGET, **r}, a.out)
    print(f"wrote {a.out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s2 = sub.add_parser("gainset")
    s2.add_argument("--scales", default="{}", help="JSON: updates of START")
    s2.add_argument("--force-observer", type=float, default=5.0)
    s2.add_argument("--force-observer-pull", type=float, default=0.0)
    s2.add_argument("--name", default="os4-state-feedback")
    s2.add_argument("--out", type=Path, required=True)
    s4 = sub.add_parser("robust")
    s4.add_argument("--scales", default="{}", help="JSON: updates of START (the LQR start)")
    s4.add_argument("--force-observer", type=float, default=5.0)
    s4.add_argument("--force-observer-pull", type=float, default=10.0)
    s4.add_argument("--name", default="os4-state-feedback")
    s4.add_argument("--max-iter", type=int, default=60)
    s4.add_argument(
        "--soft", default=None, help="comma-separated inflow/xSCALE/trim cases instead of SOFT"
    )
    s4.add_argument(
        "--no-wind-step", action="store_true", help="the hard cases without the wind-step figure"
    )
    s4.add_argument(
        "--motor-time-scale", type=float, default=1.0,
        help="the identified motors' time constants over OS4's (the controller knows them)",
    )  # fmt: skip
    s4.add_argument("--out", type=Path, required=True)
    s4.add_argument("--report", type=Path, default=ROOT / "docs" / "taut-lqr-robust.json")
    s3 = sub.add_parser("report")
    s3.add_argument("--scales", default="{}", help="JSON: updates of START")
    s3.add_argument("--design-plant", choices=DESIGN_PLANTS, default=DESIGN_PLANTS[0])
    s3.add_argument("--gains", type=Path, default=None, help="a set's gain instead of scales'")
    s3.add_argument("--out", type=Path, default=ROOT / "docs" / "taut-lqr-shipped.json")
    a = ap.parse_args()
    global MOTORS
    MOTORS = getattr(a, "motor_time_scale", 1.0)
    if not 0.25 <= MOTORS <= 4.0:
        raise SystemExit(f"--motor-time-scale: 0.25-4 (got {MOTORS})")
    {"gainset": gainset, "robust": robust, "report": report}[a.cmd](a)


if __name__ == "__main__":
    main()
