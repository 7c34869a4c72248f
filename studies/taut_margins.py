"""A transport-phase gain set for the motor-aware controller with margins at the hanging
load (issue 16): the study behind docs/taut-margins.md.

    python studies/taut_margins.py search [--seed 1] [--budget-s 2100] [--out FILE]
    python studies/taut_margins.py check [--results FILE] [--names a,b] [--out FILE]

``search``: the transport gains k_p, k_d, k_i, k_psi_L, k_E_psi_L, C_psi_L, k_psi_R,
k_E_psi_R, C_psi_R and [gains.motor] command_filter_frequency, in log space around the
shipped ``os4-motor-aware`` (factors 1/10..10, the filter 10..200 rad/s, k_d k_p > k_i).
Each point is linearised at "taut-hover" and "transport-peak" (slungload.analysis.margins,
the same Jacobians, sampled loop and pole analysis) and scored on the roll-torque and
thrust loops (pitch equals roll by symmetry, yaw has ~90 deg; ``check`` recomputes all four
channels): phase margin >= 45 deg, delay margin >= 20 ms, damping >= 0.4 for every
closed-loop pole under 5 Hz; among the points that meet them, the faster load loop (the
slowest pole whose mode is "position" or "load", natural frequency) is better. The search:
random points around the shipped set and the brief's probes, then Nelder-Mead on a penalty
objective from the best few. Writes the best points and the Pareto front (min phase
margin, min damping, load-pole frequency; both trims) to ``--out`` (JSON, temp file +
rename), every ``--save-every`` evaluations and at the end.

``check``: for the named points of a search result (default: the best feasible, or
closest, ones) the full margins (all channels) at both trims on the momentum inflow, on
[S1]'s inflow and with motor time constants x0.5 and x2; the nominal flight and the same
flight in a 2 m/s steady wind (studies/motor_aware.py ``flight``); writes each candidate
as a gain-set TOML under studies/candidates/.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from slungload import default_mission
from slungload.analysis.margins import (
    broken_loop,
    closed_loop_poles,
    linearise,
    loop_margins,
    mission_margins,
)
from slungload.config import Mission

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SHIPPED_TOML = ROOT / "src" / "slungload" / "data" / "os4-motor-aware.toml"

#: (section, key) searched, in this order
PARAMS: tuple[tuple[str, str], ...] = (
    ("transport", "k_p"),
    ("transport", "k_d"),
    ("transport", "k_i"),
    ("transport", "k_psi_L"),
    ("transport", "k_E_psi_L"),
    ("transport", "C_psi_L"),
    ("transport", "k_psi_R"),
    ("transport", "k_E_psi_R"),
    ("transport", "C_psi_R"),
    ("motor", "command_filter_frequency"),
)
NAMES = tuple(k if s == "transport" else "filter" for s, k in PARAMS)
TRIMS = ("taut-hover", "transport-peak")
SEARCH_CHANNELS = (0, 1)  # thrust, roll torque (pitch = roll; yaw checked in `check`)
CHANNELS = ("thrust", "roll torque", "pitch torque", "yaw torque")
PM_MIN, DM_MIN, ZETA_MIN, DOMINANT_HZ = 45.0, 0.020, 0.4, 5.0
LOG_BOUND = math.log(10.0)
FILTER_RANGE = (10.0, 200.0)
LOAD_MODES = ("position", "load")


def base_mission() -> Mission:
    return default_mission("os4")


def shipped_values(m: Mission) -> np.ndarray:
    g = m.gains.model_dump()
    return np.array([float(g[s][k]) for s, k in PARAMS])


def mission_with(m: Mission, values: np.ndarray) -> Mission:
    d = m.model_dump()
    for (s, k), v in zip(PARAMS, values, strict=True):
        d["gains"][s][k] = float(v)
    return Mission.model_validate(d)


def admissible(values: np.ndarray, x0: np.ndarray) -> str | None:
    """Why ``values`` is outside the search space (None: inside)."""
    r = np.log(values / x0)
    if np.any(np.abs(r[:-1]) > LOG_BOUND + 1e-12):
        return "gain factor outside 1/10..10"
    if not FILTER_RANGE[0] <= values[-1] <= FILTER_RANGE[1]:
        return "filter outside 10..200 rad/s"
    kp, kd, ki = values[0], values[1], values[2]
    if kd * kp <= ki:
        return "k_d k_p <= k_i (load loop unstable by Routh)"
    return None


def trim_metrics(m: Mission, trim: str, channels: tuple[int, ...]) -> dict[str, Any]:
    """Margins of ``channels`` and the closed-loop poles at ``trim`` (as analysis.margins)."""
    lin = linearise(m, "os4", trim)
    Phi, Gam, Cout = lin.discrete()
    Acl = Phi + Gam @ Cout
    poles = closed_loop_poles(Acl, lin.dt, lin.groups())
    zs = np.linalg.eigvals(Acl)
    loops = {}
    for i in channels:
        lm = loop_margins(broken_loop(Phi, Gam, Cout, i, lin.dt))
        loops[CHANNELS[i]] = lm.as_dict()
    return summarise(trim, bool(np.all(np.abs(zs) < 1.0)), loops, poles)


def summarise(trim: str, stable: bool, loops: dict[str, Any], poles: list) -> dict[str, Any]:
    pms = [lp["phase_margin_deg"] for lp in loops.values()]
    dms = [lp["delay_margin_s"] for lp in loops.values()]
    pm = min((p for p in pms if p is not None), default=-180.0)
    dm = min((float(d) for d in dms if d is not None), default=0.0)
    dom = [p for p in poles if p["natural_frequency_hz"] < DOMINANT_HZ]
    worst = min(dom, key=lambda p: p["damping_ratio"]) if dom else None
    load = [p for p in poles if p["mode"] in LOAD_MODES]
    slow = min(load, key=lambda p: p["natural_frequency_hz"]) if load else None
    slow_osc = [p for p in load if p["damped_frequency_hz"] > 0]
    return {
        "trim": trim,
        "stable": stable,
        "min_phase_margin_deg": float(pm),
        "min_delay_margin_ms": 1e3 * dm,
        "gain_crossover_hz": {k: lp["gain_crossover_hz"] for k, lp in loops.items()},
        "phase_margin_deg": {k: lp["phase_margin_deg"] for k, lp in loops.items()},
        "min_damping": float(worst["damping_ratio"]) if worst else 1.0,
        "least_damped": (
            f"{worst['natural_frequency_hz']:.3f} Hz {worst['mode']}" if worst else "-"
        ),
        "load_pole_hz": float(slow["natural_frequency_hz"]) if slow else float("nan"),
        "load_pole_damping": float(slow["damping_ratio"]) if slow else float("nan"),
        "load_osc_pole_hz": (
            float(min(p["natural_frequency_hz"] for p in slow_osc)) if slow_osc else None
        ),
        "load_decay_1_s": float(min(-p["s_re"] for p in load)) if load else float("nan"),
    }


def combine(per_trim: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "stable": all(t["stable"] for t in per_trim),
        "min_phase_margin_deg": min(t["min_phase_margin_deg"] for t in per_trim),
        "min_delay_margin_ms": min(t["min_delay_margin_ms"] for t in per_trim),
        "min_damping": min(t["min_damping"] for t in per_trim),
        "load_pole_hz": min(t["load_pole_hz"] for t in per_trim),
        "trims": {t["trim"]: t for t in per_trim},
    }


def violation(s: dict[str, Any]) -> float:
    """Sum of the relative shortfalls against the three targets (0: all met)."""
    v = max(0.0, (PM_MIN - s["min_phase_margin_deg"]) / PM_MIN)
    v += max(0.0, (1e3 * DM_MIN - s["min_delay_margin_ms"]) / (1e3 * DM_MIN))
    v += max(0.0, (ZETA_MIN - s["min_damping"]) / ZETA_MIN)
    return v


def objective(s: dict[str, Any] | None, weight: float, bw_ref: float) -> float:
    if s is None:
        return 1e3
    if not s["stable"]:
        return 100.0 + 10.0 * violation(s)
    bw = s["load_pole_hz"]
    bw_term = -math.log(bw / bw_ref) if bw > 0 and math.isfinite(bw) else 10.0
    return weight * violation(s) + bw_term


def dominates(a: tuple, b: tuple) -> bool:
    return all(x >= y for x, y in zip(a, b, strict=True)) and any(
        x > y for x, y in zip(a, b, strict=True)
    )


def pareto(points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Non-dominated stable points on (min PM, min damping, load-pole frequency), DM >= 20 ms."""
    pts = [p for p in points if p["summary"]["stable"] and p["summary"]["min_delay_margin_ms"]
           >= 1e3 * DM_MIN]  # fmt: skip

    def key(p: dict[str, Any]) -> tuple:
        s = p["summary"]
        return (s["min_phase_margin_deg"], s["min_damping"], s["load_pole_hz"])

    front = [p for p in pts if not any(dominates(key(q), key(p)) for q in pts)]
    front.sort(key=lambda p: -p["summary"]["load_pole_hz"])
    return front


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


def write_atomic(obj: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", dir=path.parent)
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=1, default=_jsonable)
        f.write("\n")
    os.replace(tmp, path)


def flight_violation(f: dict[str, Any]) -> float:
    """Relative shortfall of the nominal flight (final <= 5 mm, transport max <= 30 mm,
    one jerk) plus 1 if the 2 m/s flight does not end ok."""
    st = f["still"]
    if st["status"] != "ok":
        return 2.0
    v = max(0.0, (st["final_mm"] - 5.0) / 5.0) + max(0.0, (st["transport_max_mm"] - 30.0) / 30.0)
    v += 0.2 * max(0, st["taut_jerks"] - 1)
    return v + (0.0 if f["wind2"]["status"] == "ok" else 1.0)


class Search:
    def __init__(self, a: argparse.Namespace) -> None:
        self.a = a
        self.m0 = base_mission()
        self.x0 = shipped_values(self.m0)
        self.rng = np.random.default_rng(a.seed)
        self.t0 = time.perf_counter()
        self.points: list[dict[str, Any]] = []
        self.cache: dict[tuple, dict[str, Any]] = {}
        self.bw_ref = 0.192  # the shipped set's slowest load pole, both trims (Hz)

    def time_left(self) -> float:
        return self.a.budget_s - (time.perf_counter() - self.t0)

    def values(self, r: np.ndarray) -> np.ndarray:
        return self.x0 * np.exp(r)

    def evaluate(self, r: np.ndarray, stage: str) -> dict[str, Any]:
        r = np.asarray(r, dtype=float)
        k = tuple(np.round(r, 10))
        if k in self.cache:
            return self.cache[k]
        vals = self.values(r)
        why = admissible(vals, self.x0)
        s = None
        err = why
        if why is None:
            try:
                m = mission_with(self.m0, vals)
                s = combine([trim_metrics(m, t, SEARCH_CHANNELS) for t in TRIMS])
            except Exception as e:  # noqa: BLE001 - an invalid point is scored, not fatal
                err = f"{type(e).__name__}: {e}"[:200]
        p = {
            "id": len(self.points),
            "stage": stage,
            "gains": dict(zip(NAMES, map(float, vals), strict=True)),
            "log_factors": [float(x) for x in r],
            "summary": s,
            "error": err,
            "objective": objective(s, self.a.weight, self.bw_ref),
            "violation": violation(s) if s else None,
        }
        if self.a.fly and s is not None and s["stable"]:
            m = mission_with(self.m0, vals)
            w = m.with_updates({"wind.steady": [2.0, 0.0, 0.0], "load.drag_area": 0.005})
            p["flights"] = {"still": quick_flight(m), "wind2": quick_flight(w)}
            p["flight_violation"] = flight_violation(p["flights"])
            p["objective"] += self.a.weight * p["flight_violation"]
        self.points.append(p)
        self.cache[k] = p
        if s is not None and len(self.points) % self.a.save_every == 0:
            self.save()
        if s is not None and self.a.verbose:
            print(
                f"{p['id']:4d} {stage:8s} obj {p['objective']:8.3f} PM"
                f" {s['min_phase_margin_deg']:5.1f} DM {s['min_delay_margin_ms']:5.1f}"
                f" z {s['min_damping']:.3f} bw {s['load_pole_hz']:.3f}"
                f" {'' if s['stable'] else 'UNSTABLE'} t {time.perf_counter() - self.t0:.0f}"
                + (
                    f" fly {p['flight_violation']:.2f} final"
                    f" {p['flights']['still']['final_mm']:.1f} tmax"
                    f" {p['flights']['still']['transport_max_mm']:.1f}"
                    f" wind {p['flights']['wind2']['status']}"
                    if "flights" in p
                    else ""
                ),
                flush=True,
            )
        return p

    def starts(self) -> list[tuple[str, np.ndarray]]:
        """The shipped set and the brief's probes (named), in log factors."""
        z = np.zeros(len(PARAMS))
        out = [("shipped", z.copy())]
        f60 = z.copy()
        f60[-1] = math.log(60.0 / self.x0[-1])
        out.append(("filter60", f60))
        for c in (0.3, 0.15):
            r = z.copy()
            r[3:6] = math.log(c)
            out.append((f"cable{c:g}", r))
            r2 = r.copy()
            r2[-1] = f60[-1]
            out.append((f"cable{c:g}-filter60", r2))
        return out

    def run(self) -> None:
        a = self.a
        for name, r in self.starts():
            self.evaluate(r, f"start:{name}")
        if a.starts_json:
            for row in json.loads(a.starts_json.read_text())["rows"]:
                g = np.array([row["gains"][n] for n in NAMES])
                self.evaluate(np.log(g / self.x0), f"start:{row['kind']}{row['fraction']:.2f}")
        # random points: log-normal around the shipped set and around the probes
        centres = [r for _, r in self.starts()]
        n_rand = a.n_random
        for i in range(n_rand):
            if self.time_left() < a.budget_s * 0.6:
                break
            c = centres[i % len(centres)]
            sig = a.sigma if i % 2 == 0 else a.sigma / 2
            r = c + self.rng.normal(0.0, sig, len(PARAMS))
            r[:-1] = np.clip(r[:-1], -LOG_BOUND, LOG_BOUND)
            self.evaluate(r, "random")
        # Nelder-Mead from the best few distinct points
        from scipy.optimize import minimize

        done: list[np.ndarray] = []
        while self.time_left() > 60.0:
            ranked = sorted(
                (p for p in self.points if p["summary"] is not None),
                key=lambda p: p["objective"],
            )
            start = next(
                (
                    np.array(p["log_factors"])
                    for p in ranked
                    if all(np.linalg.norm(np.array(p["log_factors"]) - d) > 0.3 for d in done)
                ),
                None,
            )
            if start is None:
                break
            done.append(start)
            stage = f"nm{len(done)}"
            budget = self.time_left()

            def f(r: np.ndarray, stage: str = stage, budget: float = budget) -> float:
                if self.time_left() < 30.0:
                    raise TimeoutError
                return self.evaluate(r, stage)["objective"]

            simplex = [start] + [start + 0.25 * e for e in np.eye(len(PARAMS))]
            try:
                minimize(
                    f,
                    start,
                    method="Nelder-Mead",
                    options={
                        "initial_simplex": np.array(simplex),
                        "maxfev": a.nm_maxfev,
                        "xatol": 0.01,
                        "fatol": 1e-3,
                    },
                )
            except TimeoutError:
                break
            done.append(
                np.array(min((p for p in self.points if p["stage"] == stage),
                             key=lambda p: p["objective"])["log_factors"])
            )  # fmt: skip
        self.save(final=True)

    def save(self, final: bool = False) -> None:
        ok = [p for p in self.points if p["summary"] is not None]
        feas = [p for p in ok if p["summary"]["stable"] and p["violation"] == 0.0]
        feas.sort(key=lambda p: -p["summary"]["load_pole_hz"])
        best = sorted(ok, key=lambda p: p["objective"])[: self.a.keep]
        closest = sorted(ok, key=lambda p: (p["violation"], -p["summary"]["load_pole_hz"]))
        shipped = next((p for p in ok if p["stage"] == "start:shipped"), None)
        out = {
            "study": "studies/taut_margins.py search",
            "command": " ".join(sys.argv),
            "seed": self.a.seed,
            "rng": "numpy.random.default_rng(seed): normal log-factor perturbations, sigma and"
            " sigma/2 alternately, around the starts in turn",
            "final": final,
            "wall_time_s": time.perf_counter() - self.t0,
            "evaluations": len(self.points),
            "errors": sum(1 for p in self.points if p["summary"] is None),
            "settings": {
                k: v for k, v in vars(self.a).items() if k not in ("func",) and not callable(v)
            },
            "search_space": {
                "params": [f"{s}.{k}" for s, k in PARAMS],
                "shipped": dict(zip(NAMES, map(float, self.x0), strict=True)),
                "gain_factor_range": [0.1, 10.0],
                "filter_range_rad_s": list(FILTER_RANGE),
                "constraint": "k_d k_p > k_i",
            },
            "targets": {
                "phase_margin_deg": PM_MIN,
                "delay_margin_ms": 1e3 * DM_MIN,
                "damping_under_5hz": ZETA_MIN,
                "trims": list(TRIMS),
                "channels_in_search": [CHANNELS[i] for i in SEARCH_CHANNELS],
            },
            "load_pole": "slowest closed-loop pole whose mode is position or load (natural"
            " frequency, Hz), min over both trims",
            "objective": f"{self.a.weight} * relative shortfall sum - ln(load_pole_hz / 0.192)",
            "shipped": shipped,
            "n_feasible": len(feas),
            "feasible_best": feas[: self.a.keep],
            "n_feasible_with_flights": sum(1 for p in feas if p.get("flight_violation") == 0.0),
            "feasible_with_flights": [p for p in feas if p.get("flight_violation") == 0.0][
                : self.a.keep
            ],
            "closest": closest[: self.a.keep],
            "best_objective": best,
            "pareto_front": pareto(ok),
        }
        write_atomic(out, self.a.out)


# --- check ---------------------------------------------------------------------------


def full_margins(m: Mission) -> dict[str, Any]:
    res = {}
    for tr in mission_margins(m, "os4", trims=TRIMS)["trims"]:
        loops = {lp["channel"]: lp for lp in tr["loops"]}
        res[tr["trim"]] = summarise(tr["trim"], tr["stable"], loops, tr["poles"])
    return res


def flights(m: Mission) -> dict[str, Any]:
    sys.path.insert(0, str(HERE))
    from motor_aware import flight  # the same reading as the motor-aware study

    out = {"still": flight(m)}
    wind = m.with_updates({"wind.steady": [2.0, 0.0, 0.0], "load.drag_area": 0.005})
    out["wind2"] = flight(wind)
    return out


def gain_toml(name: str, vals: dict[str, float], note: str) -> str:
    """The shipped set's TOML with the searched values replaced (comments: ``note``)."""
    lines = SHIPPED_TOML.read_text().splitlines()
    body = lines[next(i for i, ln in enumerate(lines) if ln.startswith("[gains]")) :]
    section = ""
    out = [f"# Candidate gain set {name!r} (studies/taut_margins.py, issue 16): the shipped"]
    out += ["# os4-motor-aware with these transport gains and command filter.", f"# {note}"]
    for ln in body:
        if ln.startswith("["):
            section = ln.strip("[]")
        key = ln.split("=")[0].strip() if "=" in ln else None
        for s, k in PARAMS:
            if section == f"gains.{s}" and key == k:
                ln = f"{k} = {vals['filter' if s == 'motor' else k]:.6g}"
        out.append(ln)
    return "\n".join(out) + "\n"


def check(a: argparse.Namespace) -> None:
    res = json.loads(a.results.read_text())
    pts = {}
    for lst in ("feasible_best", "closest", "pareto_front", "best_objective"):
        for p in res[lst]:
            pts[p["id"]] = p
    ids = [int(i) for i in a.ids.split(",")] if a.ids else []
    if not ids:
        pool = res["feasible_best"] or res["closest"]
        ids = [p["id"] for p in pool[: a.n]]
    m0 = base_mission()
    out: dict[str, Any] = {"command": " ".join(sys.argv), "candidates": {}}
    todo: list[tuple[str, dict[str, float] | None]] = [("shipped", None)] if a.shipped else []
    todo += [(f"{a.prefix}c{i}", pts[i]["gains"]) for i in ids]
    for name, g in todo:
        t = time.perf_counter()
        m = m0 if g is None else mission_with(m0, np.array([g[n] for n in NAMES]))
        c: dict[str, Any] = {"gains": g or dict(zip(NAMES, map(float, shipped_values(m0)),
                                                        strict=True))}  # fmt: skip
        c["margins"] = {"momentum/x1": full_margins(m)}
        for label, upd in (
            ("s1/x1", {"os4.inflow": "s1"}),
            ("momentum/x0.5", {"os4.motor_time_scale": 0.5}),
            ("momentum/x2", {"os4.motor_time_scale": 2.0}),
        ):
            c["margins"][label] = full_margins(m.with_updates(upd))
        c["flights"] = flights(m)
        if g is not None:
            path = HERE / "candidates" / f"taut-{name}.toml"
            path.parent.mkdir(exist_ok=True)
            note = f"point id {name.split('c')[-1]} of {a.results.name}, seed {res['seed']}"
            path.write_text(gain_toml(name, g, note))
            c["toml"] = str(path.relative_to(ROOT))
        c["wall_time_s"] = time.perf_counter() - t
        out["candidates"][name] = c
        print(name, json.dumps(c, default=float)[:3000], flush=True)
        write_atomic(out, a.out)


def quick_flight(m: Mission) -> dict[str, Any]:
    """One flight of ``m`` on OS4 (no hold): status, errors (mm), events."""
    from slungload import fly

    r = fly(m, model="os4")
    mt = r.metrics(conditions=False)
    tr = mt["transport"] or {}
    kinds = [e.kind for e in r.events]
    return {
        "status": r.status.split(":")[0],
        "transport_max_mm": 1e3 * (tr.get("max_load_error_m") or np.nan),
        "final_mm": 1e3 * (tr.get("final_load_error_m") or np.nan),
        "taut_jerks": kinds.count("taut"),
        "landings": kinds.count("landing"),
    }


def screen(a: argparse.Namespace) -> None:
    """Fly every point of the search's Pareto front and best lists that meets the margin
    targets: the nominal flight and the same in a 2 m/s steady wind."""
    res = json.loads(a.results.read_text())
    pts: dict[int, dict[str, Any]] = {}
    for lst in ("feasible_best", "pareto_front"):
        for p in res[lst]:
            if p["violation"] == 0.0:
                pts[p["id"]] = p
    m0 = base_mission()
    rows = []
    t0 = time.perf_counter()
    for i, p in sorted(pts.items()):
        m = mission_with(m0, np.array([p["gains"][n] for n in NAMES]))
        w = m.with_updates({"wind.steady": [2.0, 0.0, 0.0], "load.drag_area": 0.005})
        row = {"id": i, "gains": p["gains"], "summary": p["summary"]}
        row["still"], row["wind2"] = quick_flight(m), quick_flight(w)
        rows.append(row)
        print(i, f"bw {p['summary']['load_pole_hz']:.3f}", row["still"], row["wind2"], flush=True)
        write_atomic(
            {"command": " ".join(sys.argv), "wall_time_s": time.perf_counter() - t0,
             "points": rows},
            a.out,
        )  # fmt: skip


def line(a: argparse.Namespace) -> None:
    """The straight line in log space from the shipped set to point ``--id``: margins
    (search channels) and the two flights at each fraction; and the same with only the
    cable-direction gains (k_psi_L, k_E_psi_L, C_psi_L) moved, the rest at the point's."""
    res = json.loads(a.results.read_text())
    p = next(
        q
        for lst in ("feasible_best", "pareto_front", "closest")
        for q in res[lst]
        if q["id"] == a.id
    )
    m0 = base_mission()
    x0 = shipped_values(m0)
    r1 = np.log(np.array([p["gains"][n] for n in NAMES]) / x0)
    rows = []
    for kind in ("all", "cable"):
        for f in np.linspace(0.0, 1.0, a.steps):
            r = f * r1 if kind == "all" else r1.copy()
            if kind == "cable":
                r[3:6] = f * r1[3:6]
            vals = x0 * np.exp(r)
            m = mission_with(m0, vals)
            try:
                summ = combine([trim_metrics(m, t, SEARCH_CHANNELS) for t in TRIMS])
            except Exception as e:  # noqa: BLE001
                summ = {"error": str(e)[:200]}
            w = m.with_updates({"wind.steady": [2.0, 0.0, 0.0], "load.drag_area": 0.005})
            row = {
                "kind": kind,
                "fraction": float(f),
                "gains": dict(zip(NAMES, map(float, vals), strict=True)),
                "summary": summ,
                "still": quick_flight(m),
                "wind2": quick_flight(w),
            }
            rows.append(row)
            s = row["summary"]
            print(
                kind,
                f"{f:.2f}",
                {k: round(s[k], 3) for k in ("min_phase_margin_deg", "min_damping",
                                             "load_pole_hz") if k in s},
                row["still"],
                row["wind2"],
                flush=True,
            )  # fmt: skip
            write_atomic({"command": " ".join(sys.argv), "id": a.id, "rows": rows}, a.out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("search")
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--budget-s", type=float, default=2100.0)
    s.add_argument("--n-random", type=int, default=400)
    s.add_argument(
        "--sigma",
        type=float,
        default=0.4,
        help="log-factor spread of the random points (every other: half)",
    )
    s.add_argument("--weight", type=float, default=30.0, help="penalty weight on the shortfall")
    s.add_argument("--nm-maxfev", type=int, default=250)
    s.add_argument("--keep", type=int, default=15)
    s.add_argument("--save-every", type=int, default=20)
    s.add_argument("--verbose", action="store_true")
    s.add_argument(
        "--fly",
        action="store_true",
        help="add the nominal and 2 m/s flights to the objective (final <= 5 mm, transport"
        " max <= 30 mm, one jerk; wind flight ok)",
    )
    s.add_argument("--starts-json", type=Path, default=None, help="a `line` output: its points")
    s.add_argument("--out", type=Path, default=ROOT / "docs" / "taut-margins-results.json")
    c = sub.add_parser("check")
    c.add_argument("--results", type=Path, default=ROOT / "docs" / "taut-margins-results.json")
    c.add_argument("--ids", default="", help="point ids (comma-separated); default: the best")
    c.add_argument("--n", type=int, default=3)
    c.add_argument("--shipped", action="store_true", help="check the shipped set too")
    c.add_argument("--prefix", default="", help="prefix of the candidates' names")
    c.add_argument("--out", type=Path, default=ROOT / "docs" / "taut-margins-check.json")
    q = sub.add_parser("screen")
    q.add_argument("--results", type=Path, default=ROOT / "docs" / "taut-margins-results.json")
    q.add_argument("--out", type=Path, default=ROOT / "docs" / "taut-margins-screen.json")
    li = sub.add_parser("line")
    li.add_argument("--results", type=Path, default=ROOT / "docs" / "taut-margins-results.json")
    li.add_argument("--id", type=int, default=623)
    li.add_argument("--steps", type=int, default=9)
    li.add_argument("--out", type=Path, default=ROOT / "docs" / "taut-margins-line.json")
    a = ap.parse_args()
    if a.cmd == "line":
        line(a)
    elif a.cmd == "search":
        Search(a).run()
    elif a.cmd == "screen":
        screen(a)
    else:
        check(a)


if __name__ == "__main__":
    main()
