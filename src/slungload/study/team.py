"""Monte Carlo on a team's mission (issue 20, docs/team.md): ``slungload montecarlo`` with
a ``[[quadrotors]]`` file.

Run ``i`` of a study with seed ``s`` draws from ``numpy.random.default_rng([s, i])``,
always in this order and always every draw (so a distribution made fixed leaves the
others' draws as they were), from the mission's ``[montecarlo]`` distributions:

1. ``load_mass_factor``: the plant's load mass over the nominal;
2. ``load_position_error``, twice: the load's start, x then y (m);
3. ``motor_time_factor``: OS4's motor time constants over the nominal (OS4 only);
4. the rotor fault: a uniform ``u`` (a fault when ``u < fault_probability``), the
   vehicle (uniform over the team), the rotor (1 to 4), ``fault_thrust_loss`` and
   ``fault_time`` (on rotor vehicles only: point masses have no rotor to lose);
5. ``cable_length_factor``, once per cable, vehicle 0 first: the plant's cable length
   over the nominal (session 18);
6. ``vehicle_mass_factor``, once per vehicle: the plant vehicle's mass over the nominal
   (applied on the design and slow models; drawn but not applied on OS4, whose airframe
   is ``os4.parameter_set``'s and may not take a mass of its own);
7. ``vehicle_position_error``, twice per vehicle (x then y), vehicle by vehicle: each
   vehicle's start (m);
8. the wind, as for one vehicle (``study.uncertainties.WIND``): ``wind_speed`` (the
   steady wind, m/s), its direction (uniform over the horizon, rad), ``gust_wind_speed``
   (Dryden's W20, m/s) and the gusts' seed; they replace the file's ``[wind]`` steady
   wind, gusts and seed (session 20);
9. ``load_drag_area`` and ``airframe_drag_area`` (m², as for one vehicle): the plant's
   ``[load] drag_area`` and every vehicle's ``[quadrotor] drag_area`` (point masses and
   the design model; OS4 has its own drag), through which the wind pushes (session 20).

Draws 5-7 come after the others, so a study's draws 1-4 are what they were before
session 18, and draws 8-9 after those, so draws 1-7 are what they were before session 20.
The controller keeps the nominal mission as its model; the plant takes the
draws (:func:`slungload.simulation.team_mission.team_setup`'s ``plant``). The cable
lengths can be drawn because the raise begins when each cable's load cell has read a
tension (the plant's, :class:`slungload.simulation.team_mission.LoadCells`), not when
the cable is at the length the controller believes (docs/team.md). Not drawn for a
team: the sensors (a team's controller reads the state), the [S1] inflow. For still
air in every run, fix ``wind_speed`` and ``gust_wind_speed`` at 0 (the direction is
still drawn, and does nothing at no speed). A run succeeds when it ends ``ok`` with the
load within ``success_final_error`` of its target at the path's end, as for one vehicle.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from slungload.config import Mission
from slungload.config.schema import MAX_TEAM
from slungload.study.uncertainties import WIND

#: the wind draw's names, as the single vehicle's row columns
WIND_NAMES = tuple(name for name, _ in WIND.columns)

#: each vehicle's draws in a row (SI units), vehicle ``i`` of 0 .. MAX_TEAM - 1 (NaN for
#: the vehicles a team does not have)
VEHICLE_COLUMNS = tuple(
    f"{name}_{i}_{unit}"
    for name, unit in (
        ("cable_length", "m"), ("vehicle_mass", "kg"), ("vehicle_dx", "m"), ("vehicle_dy", "m")
    )
    for i in range(MAX_TEAM)
)  # fmt: skip

#: the ``[montecarlo]`` distributions only a team's study draws (per vehicle); the others
#: are the single vehicle's table's (study.uncertainties) too
TEAM_DISTRIBUTIONS = ("vehicle_mass_factor", "vehicle_position_error")

#: the columns of a team study's ``runs.csv`` (SI units), in order
TEAM_RUN_COLUMNS = (
    "run", "seed", "load_mass_kg", "load_dx_m", "load_dy_m", "motor_time_factor",
    "fault", "fault_vehicle", "fault_rotor", "fault_thrust_loss", "fault_time_s",
    "wind_speed_m_s", "wind_direction_rad", "gust_wind_speed_m_s", "wind_seed",
    "load_drag_area_m2", "airframe_drag_area_m2", *VEHICLE_COLUMNS, "status", "success",
    "final_load_error_m", "max_load_error_m",
    "min_vehicle_distance_m", "slack_after_liftoff", "liftoffs", "landings", "wall_s", "message",
)  # fmt: skip


@dataclass(frozen=True)
class TeamDraw:
    """What run ``run`` of a team study draws (the module doc's order)."""

    run: int
    seed: int
    load_mass_factor: float
    load_dx_m: float
    load_dy_m: float
    motor_time_factor: float
    fault: bool
    fault_vehicle: int
    fault_rotor: int
    fault_thrust_loss: float
    fault_time_s: float
    #: each cable's plant length over the nominal (empty: the nominal lengths)
    cable_length_factor: tuple[float, ...] = ()
    #: each vehicle's plant mass over the nominal (empty: the nominal masses)
    vehicle_mass_factor: tuple[float, ...] = ()
    #: each vehicle's start error, x and y (m; empty: the nominal starts)
    vehicle_dx_m: tuple[float, ...] = ()
    vehicle_dy_m: tuple[float, ...] = ()
    #: the wind: steady speed (m/s), its direction (rad), W20 (m/s), the gusts' seed
    #: (empty: the file's [wind])
    wind: tuple[float, float, float, int] | tuple[()] = ()
    #: the load's and the airframes' drag areas C_d A (m²; NaN: the file's)
    load_drag_area: float = math.nan
    airframe_drag_area: float = math.nan


def team_draw(m: Mission, seed: int, run: int) -> TeamDraw:
    """Run ``run``'s draws for a study of seed ``seed`` (module doc).

    Parameters
    ----------
    m : Mission
        The team's mission, with its ``[montecarlo]`` distributions.
    seed : int
        The study's seed, >= 0.
    run : int
        The run's index, >= 0.

    Returns
    -------
    TeamDraw
        The draws.
    """
    mc = m.montecarlo
    rng = np.random.default_rng([seed, run])
    mass = mc.load_mass_factor.sample(rng)
    dx = mc.load_position_error.sample(rng)
    dy = mc.load_position_error.sample(rng)
    motor = mc.motor_time_factor.sample(rng)
    u = float(rng.random())
    vehicle = int(rng.integers(0, len(m.quadrotors)))
    rotor = int(rng.integers(1, 5))
    loss = mc.fault_thrust_loss.sample(rng)
    when = mc.fault_time.sample(rng)
    n = len(m.quadrotors)
    cables = tuple(mc.cable_length_factor.sample(rng) for _ in range(n))
    masses = tuple(mc.vehicle_mass_factor.sample(rng) for _ in range(n))
    starts = [(mc.vehicle_position_error.sample(rng), mc.vehicle_position_error.sample(rng))
              for _ in range(n)]  # fmt: skip
    speed, direction, gusts, wind_seed = WIND.draw(m, rng)
    load_drag = mc.load_drag_area.sample(rng)
    airframe_drag = mc.airframe_drag_area.sample(rng)
    return TeamDraw(
        run, seed, mass, dx, dy, motor, u < mc.fault_probability, vehicle, rotor, loss, when,
        cables, masses, tuple(x for x, _ in starts), tuple(y for _, y in starts),
        (float(speed), float(direction), float(gusts), int(wind_seed)), load_drag,
        airframe_drag,
    )  # fmt: skip


def team_plant(m: Mission, d: TeamDraw, model: str) -> Mission:
    """The plant's mission of draw ``d``: ``m`` with the draws applied.

    Parameters
    ----------
    m : Mission
        The nominal team mission.
    d : TeamDraw
        The run's draws.
    model : str
        The plant model (the motor time factor applies on OS4 only, the vehicles' mass
        factors on the design and slow models only).

    Returns
    -------
    Mission
        The plant's mission (validated).
    """
    x, y, z = m.load.position
    upd: dict[str, Any] = {
        "load": {"mass": m.load.mass * d.load_mass_factor, "position": [x + d.load_dx_m,
                                                                        y + d.load_dy_m, z]},
        "motor_fault": {"rotor": 0, "thrust_loss": 0.0},
    }  # fmt: skip
    if d.cable_length_factor or d.vehicle_mass_factor or d.vehicle_dx_m:
        upd["quadrotors"] = [_plant_vehicle(m, d, i, model) for i in range(len(m.quadrotors))]
    if model == "os4":
        upd["os4"] = {"motor_time_scale": m.os4.motor_time_scale * d.motor_time_factor}
    if d.wind:
        upd.update(WIND.updates(m, dict(zip(WIND_NAMES, d.wind, strict=True))))
    if not math.isnan(d.load_drag_area):
        upd["load"]["drag_area"] = d.load_drag_area
    if not math.isnan(d.airframe_drag_area):  # (OS4's vehicles have their own drag)
        upd["quadrotor"] = {"drag_area": d.airframe_drag_area}
    if d.fault and model != "slow":  # (point masses have no rotors)
        upd["motor_fault"] = {
            "rotor": d.fault_rotor, "thrust_loss": d.fault_thrust_loss, "time": d.fault_time_s
        }  # fmt: skip
        upd["team"] = {"fault_vehicle": d.fault_vehicle}
    return m.with_updates(upd)


def _plant_vehicle(m: Mission, d: TeamDraw, i: int, model: str) -> dict[str, Any]:
    """Vehicle ``i``'s ``[[quadrotors]]`` table in the plant of draw ``d``."""
    v = m.quadrotors[i]
    out: dict[str, Any] = {"position": list(v.position), "cable_length": v.cable_length,
                           "mass": v.mass}  # fmt: skip
    if d.cable_length_factor:
        out["cable_length"] = v.cable_length * d.cable_length_factor[i]
    if d.vehicle_mass_factor and model != "os4":  # (OS4: the airframe's mass)
        out["mass"] = (m.quadrotor.mass if v.mass is None else v.mass) * d.vehicle_mass_factor[i]
    if d.vehicle_dx_m:
        out["position"][0] += d.vehicle_dx_m[i]
        out["position"][1] += d.vehicle_dy_m[i]
    return out


def _wind_row(m: Mission, d: TeamDraw) -> dict[str, float]:
    """A row's wind and drag columns: the draw's, else the file's."""
    if d.wind:
        speed, direction, gusts, seed = d.wind
    else:
        w = m.wind.steady
        speed, direction = math.hypot(w[0], w[1]), math.atan2(w[1], w[0])
        gusts, seed = m.wind.gust_wind_speed, m.wind.seed
    ld, ad = d.load_drag_area, d.airframe_drag_area
    return {
        "wind_speed_m_s": speed, "wind_direction_rad": direction, "gust_wind_speed_m_s": gusts,
        "wind_seed": seed,
        "load_drag_area_m2": m.load.drag_area if math.isnan(ld) else ld,
        "airframe_drag_area_m2": m.quadrotor.drag_area if math.isnan(ad) else ad,
    }  # fmt: skip


def _vehicle_row(m: Mission, d: TeamDraw, model: str) -> dict[str, float]:
    """A row's per-vehicle columns (:data:`VEHICLE_COLUMNS`): the plant's cable lengths
    (m), vehicle masses (kg; on OS4 the airframe's) and start errors (m)."""
    row = dict.fromkeys(VEHICLE_COLUMNS, math.nan)
    if model == "os4":
        from slungload.models import layout as ly
        from slungload.models.os4 import os4_parameters

        airframe = float(os4_parameters(m)[ly.P_MQ])
    for i in range(len(m.quadrotors)):
        v = _plant_vehicle(m, d, i, model)
        row[f"cable_length_{i}_m"] = v["cable_length"]
        mass = m.quadrotor.mass if v["mass"] is None else v["mass"]
        row[f"vehicle_mass_{i}_kg"] = airframe if model == "os4" else mass
        row[f"vehicle_dx_{i}_m"] = d.vehicle_dx_m[i] if d.vehicle_dx_m else 0.0
        row[f"vehicle_dy_{i}_m"] = d.vehicle_dy_m[i] if d.vehicle_dy_m else 0.0
    return row


def fly_team_run(m: Mission, model: str, seed: int, run: int) -> dict[str, Any]:
    """Fly run ``run`` of a team study: its draws, its flight and its row.

    Parameters
    ----------
    m : Mission
        The nominal team mission.
    model : str
        ``"design"``, ``"slow"`` or ``"os4"``.
    seed : int
        The study's seed.
    run : int
        The run's index.

    Returns
    -------
    dict
        The row, keyed by :data:`TEAM_RUN_COLUMNS`.
    """
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    d = team_draw(m, seed, run)
    if model == "slow":  # point masses have no rotor to lose (the draws stay in place)
        d = replace(d, fault=False)
    t0 = time.perf_counter()
    from slungload.simulation.team_reference import start_error

    try:  # a draw the plant cannot start from (a refused mission) is a row, not a crash
        setup = team_setup(m, model, plant=team_plant(m, d, model))
        n = setup.n
        own = setup.y0.size - 6 * n - 6
        if msg := start_error(setup.team, setup.y0, np.zeros(n, bool), True, own):
            raise ValueError(msg)
    except ValueError as e:
        met: dict[str, Any] = {
            "status": "invalid sample", "message": str(e), "min_vehicle_distance_m": None,
            "slack_after_liftoff": [], "liftoffs": 0, "landings": 0,
        }  # fmt: skip
    else:
        f = fly_team(setup)
        met = team_metrics(setup, f, team_timeseries(setup, f))
    tr = met.get("transport", {})
    final = tr.get("final_load_error_m")
    ok = met["status"] == "ok" and final is not None
    row: dict[str, Any] = {
        "run": run, "seed": seed, "load_mass_kg": m.load.mass * d.load_mass_factor,
        "load_dx_m": d.load_dx_m, "load_dy_m": d.load_dy_m,
        "motor_time_factor": d.motor_time_factor if model == "os4" else 1.0,
        "fault": int(d.fault), "fault_vehicle": d.fault_vehicle if d.fault else -1,
        "fault_rotor": d.fault_rotor if d.fault else 0,
        "fault_thrust_loss": d.fault_thrust_loss if d.fault else 0.0,
        "fault_time_s": d.fault_time_s if d.fault else math.nan,
        **_wind_row(m, d),
        **_vehicle_row(m, d, model),
        **flight_columns(met),
        "success": int(ok and final < m.montecarlo.success_final_error),
        "final_load_error_m": math.nan if final is None else final,
        "wall_s": time.perf_counter() - t0, "message": met.get("message", ""),
    }  # fmt: skip
    return {k: row[k] for k in TEAM_RUN_COLUMNS}


def flight_columns(met: dict[str, Any]) -> dict[str, Any]:
    """A team flight's outcome as a run's columns: its status, the transport's max load
    error (m; NaN without a transport), the closest two vehicles (m; NaN if none), the
    cables' slack episodes after the lift-off, the lift-offs and the landings.

    Parameters
    ----------
    met : dict
        ``simulation.team_mission.team_metrics`` of the flight (or a refused sample's).

    Returns
    -------
    dict
        The columns, keyed as :data:`TEAM_RUN_COLUMNS`.
    """
    return {
        "status": met["status"],
        "max_load_error_m": met.get("transport", {}).get("max_load_error_m", math.nan),
        "min_vehicle_distance_m": met["min_vehicle_distance_m"] or math.nan,
        "slack_after_liftoff": int(sum(met["slack_after_liftoff"])),
        "liftoffs": met["liftoffs"], "landings": met["landings"],
    }  # fmt: skip


def _fly_one(args: tuple[Mission, str, int, int]) -> dict[str, Any]:
    return fly_team_run(*args)


def team_study(
    m: Mission, model: str, n: int, seed: int, jobs: int = 1, progress: Any = None
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Fly ``n`` runs of a team study and summarise them.

    Parameters
    ----------
    m : Mission
        The nominal team mission (its ``[montecarlo]`` distributions).
    model : str
        ``"design"``, ``"slow"`` or ``"os4"``.
    n : int
        Runs, >= 1.
    seed : int
        The study's seed, >= 0: run ``i`` draws from ``default_rng([seed, i])``.
    jobs : int, optional
        Worker processes (1: in this process). Default: 1.
    progress : callable or None, optional
        Called as ``progress(done, n)`` after each run. Default: None.

    Returns
    -------
    rows : list of dict
        One row per run, in run order (:data:`TEAM_RUN_COLUMNS`).
    summary : dict
        ``n``, ``successes``, ``success_rate`` with its Wilson 95 % interval, the status
        counts, the final load error's percentiles (m) over the runs that ended ok, the
        seed, the model and the rule.
    """
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"n: must be an int >= 1 (got {n!r})")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs: must be an int >= 1 (got {jobs!r})")
    from slungload.simulation.team_mission import team_error

    if msg := team_error(m, model):
        raise ValueError(msg)
    args = [(m, model, seed, i) for i in range(n)]
    rows: list[dict[str, Any]] = []
    if jobs == 1:
        for a in args:
            rows.append(_fly_one(a))
            if progress is not None:
                progress(len(rows), n)
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for row in pool.map(_fly_one, args):
                rows.append(row)
                if progress is not None:
                    progress(len(rows), n)
    return rows, team_summary(rows, m, model, seed)


def team_summary(rows: list[dict[str, Any]], m: Mission, model: str, seed: int) -> dict[str, Any]:
    """A team study's summary (:func:`team_study`'s second result).

    Parameters
    ----------
    rows : list of dict
        The runs' rows.
    m : Mission
        The nominal mission.
    model : str
        The plant model.
    seed : int
        The study's seed.

    Returns
    -------
    dict
        The summary.
    """
    from slungload.study.summary import wilson_interval

    k, n = sum(r["success"] for r in rows), len(rows)
    lo, hi = wilson_interval(k, n)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    fin = np.array([r["final_load_error_m"] for r in rows if r["status"] == "ok"], float)
    fin = fin[np.isfinite(fin)]
    pct = {f"p{q}": float(np.percentile(fin, q)) for q in (50, 95, 100)} if fin.size else {}
    faults = [r for r in rows if r["fault"]]
    return {
        "kind": "team", "n": n, "vehicles": len(m.quadrotors), "model": model, "seed": seed,
        "successes": k, "success_rate": k / n, "wilson_95": [lo, hi], "statuses": statuses,
        "final_load_error_m": pct,
        "faulted_runs": len(faults), "faulted_successes": sum(r["success"] for r in faults),
        "success_rule": (
            f"status ok and the load within {m.montecarlo.success_final_error:g} m of its"
            " target at the path's end"
        ),
    }  # fmt: skip
