"""Monte Carlo on a team's mission (study/team.py, ``slungload montecarlo`` with a
``[[quadrotors]]`` file; docs/team.md): its draws, its rows and summary, the command, and
the raise that weighs the load."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from slungload.cli import app
from slungload.config import mission_from_dict, mission_to_toml, team_mission
from slungload.study.team import TEAM_RUN_COLUMNS, TeamDraw, team_draw, team_plant, team_study


def _short(**team):
    """The short point-mass team mission (3 s pull, 5 s transport, 2 s hold, 10 ms)."""
    d = team_mission(3, "slow").model_dump(mode="json")
    d["pull"]["duration"] = 3.0
    d["transport"].update(target=[0.5, -0.5, 1.5], duration=5.0, hold=2.0)
    d["integration"]["control_period"] = 0.01
    d["team"].update(team)
    return mission_from_dict(d)


def test_a_runs_draws_come_from_its_own_stream_in_the_documented_order() -> None:
    m = team_mission(3, "os4").with_updates({"montecarlo": {"fault_probability": 0.5}})
    d = team_draw(m, 7, 4)
    rng = np.random.default_rng([7, 4])
    mc = m.montecarlo
    want = [mc.load_mass_factor.sample(rng), mc.load_position_error.sample(rng),
            mc.load_position_error.sample(rng), mc.motor_time_factor.sample(rng)]  # fmt: skip
    u, veh, rot = float(rng.random()), int(rng.integers(0, 3)), int(rng.integers(1, 5))
    loss, when = mc.fault_thrust_loss.sample(rng), mc.fault_time.sample(rng)
    assert (d.load_mass_factor, d.load_dx_m, d.load_dy_m, d.motor_time_factor) == tuple(want)
    assert (d.fault, d.fault_vehicle, d.fault_rotor) == (u < 0.5, veh, rot)
    assert (d.fault_thrust_loss, d.fault_time_s) == (loss, when)
    assert team_draw(m, 7, 4) == d and team_draw(m, 7, 5) != d
    # a fixed distribution leaves the others' draws where they were
    fixed = m.with_updates({"montecarlo": {"load_mass_factor": {"kind": "fixed", "value": 1.0}}})
    assert team_draw(fixed, 7, 4).load_dx_m == d.load_dx_m
    # the plant takes the draws, the controller's mission stays nominal
    f = TeamDraw(0, 7, 1.1, 0.01, -0.02, 1.5, True, 2, 3, 0.25, 12.0)
    p = team_plant(m, f, "os4")
    assert p.load.mass == pytest.approx(1.1 * m.load.mass)
    assert p.load.position == pytest.approx((0.01, -0.02, 0.0))
    assert p.os4.motor_time_scale == pytest.approx(1.5)
    assert (p.motor_fault.rotor, p.motor_fault.thrust_loss, p.motor_fault.time) == (3, 0.25, 12.0)
    assert p.team.fault_vehicle == 2
    assert team_plant(m, f, "slow").motor_fault.rotor == 0  # (point masses: no rotors)


def test_the_cables_and_each_vehicles_draws_come_after_the_others() -> None:
    """Draws 5-7 (session 18): each cable's length factor, each vehicle's mass factor,
    each vehicle's start error (x, y), drawn by hand after draws 1-4 of the same stream;
    draws 1-4 are what they were; a fixed one leaves the others in place; the plant
    takes them (not the vehicles' masses on OS4) and the controller keeps the nominal."""
    from slungload.simulation.team_mission import team_setup

    m = team_mission(3, "slow")
    mc = m.montecarlo
    d = team_draw(m, 7, 4)
    rng = np.random.default_rng([7, 4])
    old = [mc.load_mass_factor.sample(rng), mc.load_position_error.sample(rng),
           mc.load_position_error.sample(rng), mc.motor_time_factor.sample(rng),
           float(rng.random()), int(rng.integers(0, 3)), int(rng.integers(1, 5)),
           mc.fault_thrust_loss.sample(rng), mc.fault_time.sample(rng)]  # fmt: skip
    cables = tuple(mc.cable_length_factor.sample(rng) for _ in range(3))
    masses = tuple(mc.vehicle_mass_factor.sample(rng) for _ in range(3))
    starts = [(mc.vehicle_position_error.sample(rng), mc.vehicle_position_error.sample(rng))
              for _ in range(3)]  # fmt: skip
    assert (d.load_mass_factor, d.load_dx_m, d.load_dy_m, d.motor_time_factor) == tuple(old[:4])
    assert (d.fault_vehicle, d.fault_rotor, d.fault_thrust_loss, d.fault_time_s) == tuple(old[5:])
    assert d.cable_length_factor == cables and d.vehicle_mass_factor == masses
    assert d.vehicle_dx_m == tuple(x for x, _ in starts)
    assert d.vehicle_dy_m == tuple(y for _, y in starts)
    assert all(0.98 <= f <= 1.02 for f in cables) and all(0.95 <= f <= 1.05 for f in masses)
    one = {"kind": "fixed", "value": 1.0}
    fixed = team_draw(m.with_updates({"montecarlo": {"cable_length_factor": one}}), 7, 4)
    assert fixed.cable_length_factor == (1.0, 1.0, 1.0)
    assert (fixed.vehicle_mass_factor, fixed.vehicle_dx_m) == (masses, d.vehicle_dx_m)
    p = team_plant(m, d, "slow")
    for i, v in enumerate(p.quadrotors):
        nominal = m.quadrotors[i]
        assert v.cable_length == pytest.approx(nominal.cable_length * cables[i])
        assert v.mass == pytest.approx(m.quadrotor.mass * masses[i])
        want = np.add(nominal.position, [*starts[i], 0.0])
        np.testing.assert_allclose(v.position, want, rtol=0, atol=1e-15)
    setup = team_setup(m, "slow", plant=p)
    np.testing.assert_allclose(setup.team.L, cables)
    np.testing.assert_allclose(setup.team.mQ, 0.65 * np.array(masses))
    np.testing.assert_allclose(setup.plan.L, 1.0)  # the controller's, nominal
    np.testing.assert_allclose(setup.controller.mQ, 0.65)
    os4 = team_mission(3, "os4")
    po = team_plant(os4, team_draw(os4, 7, 4), "os4")
    assert all(v.mass is None for v in po.quadrotors)  # OS4: the airframe's mass
    assert po.quadrotors[0].cable_length != 1.0
    from slungload.config import MissionError

    with pytest.raises(MissionError, match=r"montecarlo\.vehicle_mass_factor\.low.*> 0"):
        m.with_updates({"montecarlo": {"vehicle_mass_factor": {"kind": "uniform", "low": 0.0,
                                                               "high": 1.0}}})  # fmt: skip


def test_the_wind_is_drawn_last_as_for_one_vehicle_and_blows_on_the_plant() -> None:
    """Draws 8-9 (session 20): the single vehicle's wind draw (study.uncertainties.WIND)
    and drag areas from the same stream after draws 1-7, which are what they were; the
    plant flies in them (its steady wind, gusts and seed, team_wind of the setup, and the
    drag the wind pushes on), the row records them, and the file's [wind] is what a draw
    without wind leaves."""
    from slungload.simulation.team_mission import team_setup
    from slungload.study.team import _wind_row
    from slungload.study.uncertainties import WIND

    m = team_mission(3, "slow")
    mc = m.montecarlo
    d = team_draw(m, 7, 4)
    rng = np.random.default_rng([7, 4])
    for _ in range(4 + 1):  # draws 1-3 (one number each: Distribution.sample) and u
        rng.random()
    rng.integers(0, 3)  # the fault's vehicle and rotor
    rng.integers(1, 5)
    for _ in range(2 + 3 * 4):  # its loss and time; the cables, masses, starts x and y
        mc.fault_time.sample(rng)
    assert d.wind == WIND.draw(m, rng)
    assert (d.load_drag_area, d.airframe_drag_area) == (
        mc.load_drag_area.sample(rng), mc.airframe_drag_area.sample(rng))  # fmt: skip
    assert (d.load_drag_area, d.airframe_drag_area) == (0.005, 0.05)  # the defaults, fixed
    speed, direction, gusts, seed = d.wind
    assert 0.0 <= speed <= 2.0 and 0.0 <= gusts <= 3.0  # the default distributions
    p = team_plant(m, d, "slow")
    np.testing.assert_allclose(
        p.wind.steady, [speed * np.cos(direction), speed * np.sin(direction), 0.0], atol=1e-15
    )
    assert (p.wind.gust_wind_speed, p.wind.seed) == (gusts, seed)
    from slungload.simulation.packing import wind_array

    w = team_setup(m, "slow", plant=p).wind  # what the plant flies in
    np.testing.assert_array_equal(w.series, wind_array(p))
    assert np.abs(w.series.mean(axis=0) - p.wind.steady).max() < 0.5 * gusts + 1e-12
    assert not np.any(team_setup(m, "slow").wind.series)  # the file's: still air
    assert (p.load.drag_area, p.quadrotor.drag_area) == (0.005, 0.05)  # what the wind pushes
    assert w.load_drag_area == 0.005
    row = _wind_row(m, d)
    assert (row["wind_speed_m_s"], row["wind_seed"]) == (speed, seed)
    from dataclasses import replace

    file_row = _wind_row(m, replace(d, wind=()))
    assert (file_row["wind_speed_m_s"], file_row["gust_wind_speed_m_s"]) == (0.0, 0.0)


def test_a_rows_vehicle_columns_are_the_plants_draws_in_si_units() -> None:
    """The row (here a draw the plant cannot start from, flown in no time) records each
    cable's length (m), each vehicle's mass (kg) and start error (m), NaN for the vehicles
    a team of three does not have."""
    from slungload.study.team import fly_team_run

    far = {"kind": "fixed", "value": 5.0}
    m = _short().with_updates({"montecarlo": {"load_position_error": far}})
    row = fly_team_run(m, "slow", 3, 2)
    d = team_draw(m, 3, 2)
    assert tuple(row) == TEAM_RUN_COLUMNS
    for i in range(3):
        assert row[f"cable_length_{i}_m"] == pytest.approx(1.0 * d.cable_length_factor[i])
        assert row[f"vehicle_mass_{i}_kg"] == pytest.approx(0.65 * d.vehicle_mass_factor[i])
        assert (row[f"vehicle_dx_{i}_m"], row[f"vehicle_dy_{i}_m"]) == (
            d.vehicle_dx_m[i], d.vehicle_dy_m[i])  # fmt: skip
    for i in range(3, 6):
        assert math.isnan(row[f"cable_length_{i}_m"]) and math.isnan(row[f"vehicle_mass_{i}_kg"])


@pytest.mark.slow
def test_a_team_study_is_repeatable_and_its_summary_counts_its_rows() -> None:
    """Three runs in two worker processes; run 1 flown again alone gives its row again
    (its draws come from [seed, 1] wherever it is flown)."""
    from slungload.study.team import fly_team_run

    m = _short(weigh_load=True)
    rows, s = team_study(m, "slow", 3, seed=2, jobs=2)
    again = fly_team_run(m, "slow", 2, 1)
    assert {k: v for k, v in rows[1].items() if k != "wall_s"} == pytest.approx(
        {k: v for k, v in again.items() if k != "wall_s"}, nan_ok=True
    )
    assert [r["run"] for r in rows] == [0, 1, 2] and set(rows[0]) == set(TEAM_RUN_COLUMNS)
    for r in rows:
        d = team_draw(m, 2, r["run"])
        assert r["load_mass_kg"] == pytest.approx(d.load_mass_factor * m.load.mass)
        ok = r["status"] == "ok" and r["final_load_error_m"] < m.montecarlo.success_final_error
        assert r["success"] == int(ok)
    k = sum(r["success"] for r in rows)
    assert s["successes"] == k and s["n"] == 3 and s["success_rate"] == k / 3
    from scipy.stats import binomtest

    ci = binomtest(k, 3).proportion_ci(0.95, method="wilson")
    assert s["wilson_95"] == pytest.approx([ci.low, ci.high])
    assert sum(s["statuses"].values()) == 3


@pytest.mark.slow
def test_the_raise_weighs_the_load_so_a_heavier_one_lifts_once_and_arrives() -> None:
    """A load 20 % heavier than the controller believes (point masses, the short mission):
    with ``weigh_load`` the raise's pull when it left the surface sets the transport's
    mass (measured 1.2025 of the nominal), and the load lifts once and arrives within
    1 cm; without it the transport law under-pulls and the load hops on the surface
    (measured by the compiled flight, what fly_team flies: 14 lift-offs and 13 landings,
    and it arrives 45.1 mm off; the DOP853 reference parts from it at the 22nd event, a
    tension that dips below zero inside one of its longer steps, and hops 10 times to
    arrive 45.1 mm off too; before session 21's solvers it stopped as chattering on a
    train of landings and lift-offs at one instant, a round-off's difference away)."""
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    heavy = TeamDraw(0, 0, 1.2, 0.0, 0.0, 1.0, False, 0, 1, 0.0, 0.0)
    out = {}
    for weigh in (True, False):
        m = _short(weigh_load=weigh)
        setup = team_setup(m, "slow", plant=team_plant(m, heavy, "slow"))
        f = fly_team(setup)
        out[weigh] = (setup, team_metrics(setup, f, team_timeseries(setup, f)))
    setup, met = out[True]
    assert met["status"] == "ok" and met["liftoffs"] == 1 and met["landings"] == 0
    assert met["transport"]["final_load_error_m"] < 0.01
    assert setup.controller.mL == pytest.approx(1.2 * 0.3, rel=0.02)
    light = out[False][1]
    assert light["liftoffs"] > 1 and light["landings"] >= 1  # it hops
    assert light["status"] == "chattering" or light["transport"]["final_load_error_m"] > 0.01
    assert out[False][0].controller.mL == 0.3


@pytest.mark.slow
def test_montecarlo_on_a_team_file_writes_its_rows_and_summary(tmp_path) -> None:
    f = tmp_path / "team.toml"
    f.write_text(mission_to_toml(_short(weigh_load=True)))
    out = tmp_path / "mc"
    r = CliRunner().invoke(app, ["montecarlo", "--mission", str(f), "--n", "2", "--seed", "3",
                                 "--jobs", "2", "--out", str(out), "--quiet"])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "a team of 3" in r.output
    s = json.loads((out / "summary.json").read_text())
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert s["kind"] == "team" and s["n"] == 2 and s["seed"] == 3 and len(rows) == 2
    assert tuple(rows[0]) == TEAM_RUN_COLUMNS
    assert s["successes"] == sum(int(x["success"]) for x in rows)
    assert all(math.isfinite(float(x["load_mass_kg"])) for x in rows)
    for args, msg in ((("--gains", "paper"), "--gains"), (("--backend", "dask", "--scheduler",
                      "tcp://127.0.0.1:1"), "--backend")):  # fmt: skip
        bad = tmp_path / "bad"
        r = CliRunner().invoke(app, ["montecarlo", "--mission", str(f), "--n", "2", "--out",
                                     str(bad), *args])  # fmt: skip
        assert r.exit_code == 2 and msg in r.output, r.output
        assert not bad.exists()


def test_a_draw_the_plant_cannot_start_from_is_a_row_not_a_crash() -> None:
    """A load drawn 5 m off its spot puts a vehicle's cable past its length at the start:
    the run's row says ``invalid sample`` with the reason, and the study goes on."""
    from slungload.study.team import fly_team_run

    far = {"kind": "fixed", "value": 5.0}
    m = _short().with_updates({"montecarlo": {"load_position_error": far}})
    row = fly_team_run(m, "slow", 0, 0)
    assert row["status"] == "invalid sample" and row["success"] == 0
    assert "taut" in row["message"] or "length" in row["message"], row["message"]
    assert math.isnan(row["final_load_error_m"])


@pytest.mark.slow
def test_a_run_with_drawn_cables_masses_and_starts_flies_again_alone_to_its_row() -> None:
    """The short mission with room for the drawn cables (pull_gap 30 mm, take_up_limit
    150 s) and the vehicles' weight errors (vehicle_integral_gain 20, vehicle_trim): two
    runs in two worker processes, run 1 flown again alone gives its row again, every draw
    in it; each run's cables and masses are the drawn ones."""
    from slungload.study.team import fly_team_run

    m = _short(weigh_load=True, pull_gap=0.03, take_up_limit=150.0,
               vehicle_integral_gain=20.0, vehicle_trim=True)  # fmt: skip
    rows, _ = team_study(m, "slow", 2, seed=5, jobs=2)
    again = fly_team_run(m, "slow", 5, 1)
    assert {k: v for k, v in rows[1].items() if k != "wall_s"} == pytest.approx(
        {k: v for k, v in again.items() if k != "wall_s"}, nan_ok=True
    )
    for r in rows:
        d = team_draw(m, 5, r["run"])
        got = [r[f"cable_length_{i}_m"] for i in range(3)]
        assert got == pytest.approx(d.cable_length_factor) and len(set(got)) == 3
        assert r["vehicle_mass_0_kg"] == pytest.approx(0.65 * d.vehicle_mass_factor[0])
