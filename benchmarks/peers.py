"""Benchmark: how fast two peer simulators run on this machine (prints figures, asserts nothing).

    python benchmarks/peers.py [--repeats N] [--sim-seconds S] [--json PATH]

A researcher who wants a quadrotor with a cable-suspended load could pick one of these instead
of slungload; this script measures what their simulation speed is here, so that slungload's own
figures (benchmarks/bench_mission.py) can be put beside them.

Peers, each installed with pip into its own virtual environment under
``~/.cache/slungload/peers/<name>-venv`` (created on first use, reused afterwards while it
imports the pinned version), so that their dependencies never touch slungload's environment:

- ``udaan`` (pinned 1.3.0): its quadrotor with a cable-suspended point-mass payload,
  ``QuadrotorCsPayloadBase`` (the dynamics behind ``udaan run quad-payload -m vfx``, without
  the VPython window), flown by its own controller ``QuadCSPayloadController`` (Sreenath, Lee
  and Kumar 2013: payload position PD -> cable attitude -> thrust vector, then the geometric
  SE(3) attitude controller) from the example's start to the controller's default setpoint,
  exactly as the shipped example does. Fixed step: the controller runs every 5 ms and the
  dynamics take 4 zero-order-hold substeps of 1.25 ms (explicit Euler for the translation,
  exponential map on SO(3)/S2 for the rotations). A second row runs the same controller on
  udaan's MuJoCo backend (``QuadrotorCsPayloadMujoco``, cable as a spatial tendon, no
  rendering), the default backend of that CLI example: MuJoCo's Euler integrator at 2 ms,
  two MuJoCo steps per control step, so its control period is in fact 4 ms (udaan computes
  ``int(5 ms / 2 ms)``); control steps are counted, not assumed.
- ``rotorpy`` (pinned 3.0.0): a Crazyflie (``crazyflie_params``) ``Multirotor`` with its default
  aerodynamics and motor dynamics, flown by ``SE3Control`` along a ``MinSnap`` trajectory
  through fixed waypoints, by ``Environment.run`` headless (no plot, no animation, default
  IMU/mocap/null-estimator). Its default ``sim_rate`` is 100 Hz: the controller runs every
  10 ms and each step is integrated by ``scipy.integrate.solve_ivp`` with RK45, an *adaptive*
  solver (default tolerances), so the number of internal solver steps is counted too (in the
  warm-up run only, so that counting costs nothing in the timed runs).

How: for each peer a small measurement script (embedded below) is written to a temporary file
and run with that peer's venv interpreter. It builds the model once, does one warm-up run
(imports, first-call caches), then times ``--repeats`` runs of ``--sim-seconds`` simulated
seconds with ``time.perf_counter`` around the peer's own simulate/run call only (model
construction excluded), and prints one JSON line per case. The figures are the median wall time
and, from it, simulated seconds per wall second and control steps per wall second. The median
CPU time of the process (``time.process_time``) and the load average are recorded beside them:
both peers are single-threaded pure-Python loops, so on a busy machine wall time grows while CPU
time shows what the simulation itself costs.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

# Where the peers' venvs live: outside the repo (they are large and machine-specific) and
# outside slungload's own venv (their pins, e.g. numpy or mujoco, must not leak into it).
CACHE_DIR = Path.home() / ".cache" / "slungload" / "peers"

# The script each peer's interpreter runs. It takes its parameters as one JSON argument so
# that the same calling convention serves both peers; it prints one JSON object per line.
UDAAN_SCRIPT = r"""
import json, statistics, sys, time, traceback
import numpy as np

args = json.loads(sys.argv[1])
repeats, sim_seconds = args["repeats"], args["sim_seconds"]

import udaan
from udaan.models.quadrotor_cspayload import QuadrotorCsPayloadBase

# The CLI example `udaan run quad-payload` starts the payload here and lets the payload
# controller's default setpoint (hover the payload at [0, 0, 1]) pull it there.
X0 = np.array([-1.0, 2.0, 0.5])
SETPOINT = "step from payload at (-1, 2, 0.5) to udaan's default payload setpoint (0, 0, 1)"


def time_runs(mdl):
    # Warm-up run (first-call costs that a long study would not see), with the model's
    # step() wrapped to count control steps: udaan's MuJoCo backend rounds its 5 ms control
    # period down to a whole number of MuJoCo steps, so the count is taken, not assumed.
    # simulate() resets the state from its keyword arguments: every run flies the same mission.
    calls = [0]
    step = mdl.step

    def counting_step(*a, **kw):
        calls[0] += 1
        return step(*a, **kw)

    mdl.step = counting_step
    try:
        mdl.simulate(tf=sim_seconds, payload_position=X0)
    finally:
        del mdl.step  # back to the class's method: the timed runs carry no wrapper
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        mdl.simulate(tf=sim_seconds, payload_position=X0)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return walls, cpus, calls[0]


def row(case, mdl, timing, **extra):
    walls, cpus, steps = timing
    wall = statistics.median(walls)
    sim = float(mdl.t)
    err = float(np.linalg.norm(mdl.state.payload_position - np.array([0.0, 0.0, 1.0])))
    out = dict(
        peer="udaan", version=udaan.__version__, case=case,
        controller="QuadCSPayloadController (payload PD + cable attitude, Sreenath 2013)"
        " + GeometricAttitudeController",
        trajectory=SETPOINT, sim_seconds=sim, control_step_s=sim / steps, steps=steps,
        wall_s=wall, wall_s_runs=walls, cpu_s=statistics.median(cpus),
        sim_s_per_wall_s=sim / wall, steps_per_wall_s=steps / wall,
        final_payload_error_m=err,
    )
    out.update(extra)
    print(json.dumps(out), flush=True)


try:
    mdl = QuadrotorCsPayloadBase()
    timing = time_runs(mdl)
    row(
        "point-mass payload, udaan's own ZOH integrator", mdl, timing,
        model="QuadrotorCsPayloadBase (rigid quadrotor + point-mass payload on a rigid cable)",
        integrator="fixed step: %d zero-order-hold substeps per control step (Euler translation,"
        " exponential map rotations)" % mdl._inner_loop_steps,
        integration_step_s=mdl.h, integration_steps=int(round(mdl.t / mdl.h)),
    )
except Exception:
    print(json.dumps(dict(peer="udaan", case="point-mass payload",
                          error=traceback.format_exc(limit=3))), flush=True)

try:
    import mujoco
    from udaan.models.quadrotor_cspayload import QuadrotorCsPayloadMujoco

    mdl = QuadrotorCsPayloadMujoco(render=False, cable_model="tendon")
    opt = mdl._mjMdl.model.opt
    timing = time_runs(mdl)
    row(
        "MuJoCo backend, tendon cable", mdl, timing,
        model="QuadrotorCsPayloadMujoco (MuJoCo %s, cable as a spatial tendon, no rendering)"
        % mujoco.__version__,
        integrator="fixed step: MuJoCo %s, %d MuJoCo steps per control step (attitude"
        " controller re-run before each)" % (mujoco.mjtIntegrator(opt.integrator).name,
                                        mdl._step_iter),
        integration_step_s=float(opt.timestep),
        integration_steps=int(round(mdl.t / float(opt.timestep))),
    )
except Exception:
    print(json.dumps(dict(peer="udaan", case="MuJoCo backend, tendon cable",
                          error=traceback.format_exc(limit=3))), flush=True)
"""

ROTORPY_SCRIPT = r"""
import json, statistics, sys, time
import numpy as np
import scipy.integrate

args = json.loads(sys.argv[1])
repeats, sim_seconds = args["repeats"], args["sim_seconds"]

from importlib.metadata import version
from rotorpy.controllers.quadrotor_control import SE3Control
from rotorpy.environments import Environment
from rotorpy.trajectories.minsnap import MinSnap
from rotorpy.vehicles.crazyflie_params import quad_params
from rotorpy.vehicles.multirotor import Multirotor

# A closed loop of waypoints at 0.5 m/s average speed: about 9 s of trajectory, so nearly all
# of a 10 s run tracks a moving reference rather than hovering at the end.
POINTS = np.array([[0, 0, 0], [1, 0, 1], [1, 1, 1.5], [0, 1, 1], [0, 0, 1]], dtype=float)
traj = MinSnap(points=POINTS, v_avg=0.5, verbose=False)
X0 = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
      "wind": np.zeros(3), "rotor_speeds": np.full(4, 1788.53)}

vehicle = Multirotor(quad_params, initial_state=X0)
env = Environment(vehicle=vehicle, controller=SE3Control(quad_params), trajectory=traj)


def run():
    # terminate=False: fly the full simulated duration instead of stopping once hovering at
    # the last waypoint, so every run simulates the same time. The seed keeps the default
    # mocap/IMU noise identical between runs.
    np.random.seed(0)
    vehicle.initial_state = {k: np.array(v) for k, v in X0.items()}
    return env.run(t_final=sim_seconds, terminate=False, plot=False, animate_bool=False,
                   verbose=False)


# Warm-up run, with solve_ivp wrapped to count the adaptive solver's internal steps and
# right-hand-side evaluations (sol.t holds every accepted step when no t_eval is given).
orig = scipy.integrate.solve_ivp
counts = {"calls": 0, "steps": 0, "nfev": 0}


def counting_solve_ivp(*a, **kw):
    sol = orig(*a, **kw)
    counts["calls"] += 1
    counts["steps"] += len(sol.t) - 1
    counts["nfev"] += sol.nfev
    return sol


scipy.integrate.solve_ivp = counting_solve_ivp
try:
    res = run()
finally:
    scipy.integrate.solve_ivp = orig

walls, cpus = [], []
for _ in range(repeats):
    t0, c0 = time.perf_counter(), time.process_time()
    res = run()
    walls.append(time.perf_counter() - t0)
    cpus.append(time.process_time() - c0)

wall = statistics.median(walls)
sim = float(res["time"][-1])
steps = len(res["time"]) - 1
err = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)
print(json.dumps(dict(
    peer="rotorpy", version=version("rotorpy"), case="Crazyflie on a min-snap trajectory",
    model="Multirotor(crazyflie_params), cmd_motor_speeds, aero=%s, motor lag tau_m=%g s"
    % (vehicle.aero, vehicle.tau_m),
    controller="SE3Control (Lee 2010 geometric SE(3) tracking)",
    trajectory="MinSnap through %d waypoints, v_avg 0.5 m/s, %.2f s long, then hover"
    % (len(POINTS), float(traj.t_keyframes[-1])),
    sim_seconds=sim, control_step_s=1.0 / env.sim_rate, steps=steps,
    integrator="adaptive: scipy solve_ivp %s per control step (default rtol/atol)"
    % vehicle.integrator_kwargs.get("method"),
    integration_step_s=sim / counts["steps"], integration_steps=counts["steps"],
    rhs_evaluations=counts["nfev"],
    wall_s=wall, wall_s_runs=walls, cpu_s=statistics.median(cpus),
    sim_s_per_wall_s=sim / wall, steps_per_wall_s=steps / wall,
    max_tracking_error_m=float(err.max()), exit=str(res["exit"].value),
)), flush=True)
"""

# name -> what pip installs (pinned to the versions verified to work with the scripts above),
# the distribution whose version proves the venv works, and the measurement script.
PEERS: dict[str, dict[str, str]] = {
    "udaan": {"spec": "udaan==1.3.0", "dist": "udaan", "script": UDAAN_SCRIPT},
    "rotorpy": {"spec": "rotorpy==3.0.0", "dist": "rotorpy", "script": ROTORPY_SCRIPT},
}


def _venv_python(venv: Path) -> Path:
    return venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def _installed_version(python: Path, dist: str) -> str | None:
    """The version of ``dist`` importable by ``python``, or None if the venv does not work."""
    if not python.exists():
        return None
    code = f"import {dist}; from importlib.metadata import version; print(version({dist!r}))"
    try:
        out = subprocess.run([str(python), "-c", code], capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def ensure_venv(name: str) -> Path:
    """Return the interpreter of ``name``'s venv, creating and installing it when needed.

    Raises RuntimeError, with the tail of pip's output, when it cannot be made to work.
    """
    peer = PEERS[name]
    venv = CACHE_DIR / f"{name}-venv"
    python = _venv_python(venv)
    wanted = peer["spec"].split("==", 1)[1]
    if _installed_version(python, peer["dist"]) == wanted:
        return python
    # A venv that exists but does not import the pinned version (interrupted install, other
    # version, moved interpreter) is rebuilt from scratch rather than patched.
    if venv.exists():
        shutil.rmtree(venv)
    CACHE_DIR.mkdir(parents=True, exist_ok=True)
    steps = [
        [sys.executable, "-m", "venv", str(venv)],
        [str(python), "-m", "pip", "install", "--disable-pip-version-check", peer["spec"]],
    ]
    for cmd in steps:
        print(f"[{name}] {' '.join(cmd)}", file=sys.stderr, flush=True)
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
        except subprocess.TimeoutExpired as e:
            raise RuntimeError(f"{' '.join(cmd)} timed out after {e.timeout:.0f} s") from e
        if out.returncode != 0:
            tail = "\n".join((out.stdout + out.stderr).strip().splitlines()[-15:])
            raise RuntimeError(f"{' '.join(cmd)} failed (exit {out.returncode}):\n{tail}")
    got = _installed_version(python, peer["dist"])
    if got != wanted:
        raise RuntimeError(f"installed {peer['spec']} but the venv imports version {got}")
    return python


def _run_peer(name: str, python: Path, repeats: int, sim_seconds: float) -> list[dict[str, Any]]:
    """Run ``name``'s measurement script in its venv; one dict per case it printed."""
    params = json.dumps({"repeats": repeats, "sim_seconds": sim_seconds})
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / f"measure_{name}.py"
        script.write_text(textwrap.dedent(PEERS[name]["script"]))
        # A peer's run is some seconds per simulated 10 s here; the timeout only guards
        # against a hung child, so it is generous.
        timeout = 300 + 60 * (repeats + 1) * max(1.0, sim_seconds / 10.0)
        try:
            # cwd=tmp so that nothing from the slungload checkout can shadow the peer's imports.
            out = subprocess.run(
                [str(python), str(script), params],
                capture_output=True,
                text=True,
                timeout=timeout,
                cwd=tmp,
            )
        except subprocess.TimeoutExpired:
            return [{"peer": name, "error": f"measurement timed out after {timeout:.0f} s"}]
    rows = []
    for line in out.stdout.splitlines():
        if line.startswith("{"):
            rows.append(json.loads(line))
    if not rows:
        tail = "\n".join(out.stderr.strip().splitlines()[-15:])
        rows = [{"peer": name, "error": f"measurement exited {out.returncode}:\n{tail}"}]
    return rows


def measure_peers(
    repeats: int = 3,
    sim_seconds: float = 10.0,
    reference: Callable[[], float] | None = None,
) -> list[dict[str, Any]]:
    """Install (if needed) and time every peer; one dict per measured case.

    A peer that cannot be installed or run yields a dict with ``peer`` and ``error`` instead,
    and the others are still measured. ``reference()``, if given, is timed just before
    and just after each peer (slungload's simulated seconds per wall second, say): this
    machine's speed drifts, and a ratio is only fair between runs minutes apart. Each row
    then holds ``reference_before``, ``reference_after`` and their mean ``reference``.
    """
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    results: list[dict[str, Any]] = []
    for name in PEERS:
        try:
            python = ensure_venv(name)
        except Exception as e:  # any install failure is reported, not raised
            results.append({"peer": name, "error": f"install failed: {e}"})
            continue
        before = reference() if reference is not None else None
        rows = _run_peer(name, python, repeats, sim_seconds)
        after = reference() if reference is not None else None
        for row in rows:
            row.setdefault("repeats", repeats)
            row["load_average_1min_before"] = load
            if before is not None and after is not None:
                row.update(
                    reference_before=before, reference_after=after, reference=(before + after) / 2
                )
            results.append(row)
    return results


def print_table(results: list[dict[str, Any]]) -> None:
    head = f"{'peer':<8} {'case':<48} {'sim s':>6} {'dt ctrl':>8} {'steps':>6} "
    head += f"{'wall s':>7} {'cpu s':>7} {'sim s/s':>8} {'steps/s':>8}"
    print(head)
    print("-" * len(head))
    for r in results:
        if "error" in r:
            print(f"{r['peer']:<8} ERROR: {r['error'].splitlines()[0]}")
            continue
        print(
            f"{r['peer']:<8} {r['case'][:48]:<48} {r['sim_seconds']:>6.2f} "
            f"{r['control_step_s'] * 1e3:>6.2f}ms {r['steps']:>6d} {r['wall_s']:>7.3f} "
            f"{r['cpu_s']:>7.3f} "
            f"{r['sim_s_per_wall_s']:>8.2f} {r['steps_per_wall_s']:>8.0f}"
        )
    print()
    for r in results:
        if "error" in r:
            print(f"{r['peer']} error:\n{textwrap.indent(r['error'], '    ')}")
            continue
        print(f"{r['peer']} {r['version']} - {r['case']}")
        print(f"    model:      {r['model']}")
        print(f"    controller: {r['controller']}")
        print(f"    reference:  {r['trajectory']}")
        print(
            f"    integrator: {r['integrator']}; {r['integration_steps']} integration steps, "
            f"mean {r['integration_step_s'] * 1e3:.3g} ms"
            + (f", {r['rhs_evaluations']} RHS evaluations" if "rhs_evaluations" in r else "")
        )
        runs = ", ".join(f"{w:.3f}" for w in r["wall_s_runs"])
        print(f"    wall s of the {len(r['wall_s_runs'])} timed runs: {runs}")
        # A sanity figure: the flight was flown, not diverged, so the timing is of real work.
        if "final_payload_error_m" in r:
            print(
                f"    payload distance from setpoint at the end: {r['final_payload_error_m']:.3f} m"
            )
        if "max_tracking_error_m" in r:
            print(f"    max position tracking error: {r['max_tracking_error_m']:.3f} m")
    load = next((r["load_average_1min_before"] for r in results if "error" not in r), None)
    if load is not None:
        print(f"\n1-min load average before measuring: {load:.2f} on {os.cpu_count()} cores")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per case (median kept)")
    ap.add_argument("--sim-seconds", type=float, default=10.0, help="simulated s per run")
    ap.add_argument("--json", metavar="PATH", help="also write the results as JSON to PATH")
    args = ap.parse_args()
    results = measure_peers(repeats=args.repeats, sim_seconds=args.sim_seconds)
    print_table(results)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
