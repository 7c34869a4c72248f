"""A team's mission file (``[[quadrotors]]``, ``[team]``), ``slungload mission --team`` and
``slungload run`` on a team (issue 20, docs/team.md)."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from slungload.analysis.io import read_timeseries_csv
from slungload.cli import app
from slungload.config import MissionError, mission_from_dict, mission_to_toml, team_mission


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def _short(**team) -> dict:
    """A short team mission on the slow model (point masses, 10 ms periods): 3 s pull, 5 s
    transport to [0.5, -0.5, 1.5], 2 s hold."""
    d = team_mission(3, "slow").model_dump(mode="json")
    d["pull"]["duration"] = 3.0
    d["transport"].update(target=[0.5, -0.5, 1.5], duration=5.0, hold=2.0)
    d["integration"]["control_period"] = 0.01
    d["team"].update(team)
    return d


def _write(tmp_path, d: dict):
    m = mission_from_dict(d)
    f = tmp_path / "team.toml"
    f.write_text(mission_to_toml(m))
    return f


def test_a_team_mission_file_reads_back_equal_and_names_each_bad_field() -> None:
    m = team_mission(4)
    assert len(m.quadrotors) == 4 and m.flight.model == "design"
    assert mission_from_dict(tomllib.loads(mission_to_toml(m))) == m
    # the vehicles evenly spread, at rest, the cables slack
    p = np.array([v.position for v in m.quadrotors])
    np.testing.assert_allclose(np.linalg.norm(p[:, :2], axis=1), 0.5)
    d = m.model_dump(mode="json")

    def refused(change, field: str) -> None:
        bad = json.loads(json.dumps(d))
        change(bad)
        with pytest.raises(MissionError, match=field.replace("[", r"\[").replace("]", r"\]")):
            mission_from_dict(bad)

    refused(lambda b: b["quadrotors"].extend(b["quadrotors"][:3]), "quadrotors")
    refused(
        lambda b: b["quadrotors"][2].update(position=[0.5, 0.0, -0.1]), "quadrotors[2].position"
    )
    refused(lambda b: b["quadrotors"][1].update(cable_length=0.5), "quadrotors[1].position")
    refused(
        lambda b: b["quadrotors"][3].update(position=b["quadrotors"][0]["position"]),
        "quadrotors[3]",
    )
    refused(lambda b: b["quadrotors"][0].update(colour="red"), "quadrotors")
    refused(lambda b: b["quadrotors"][0].update(mass=-1.0), "quadrotors")
    refused(lambda b: b["team"].update(integral_gain=7.0), "team.integral_gain")
    # 2 vehicle_frequency³ = 432 1/s³ at the default 6 rad/s: beyond it the loop is unstable
    refused(lambda b: b["team"].update(vehicle_integral_gain=500.0), "team.vehicle_integral_gain")
    refused(lambda b: b["team"].update(formation_angle=1.5), "team.formation_angle")
    # a take-up whose jerks would throw the resting load up (over the resting speed)
    refused(lambda b: b["team"].update(take_up_speed=0.001), "team.take_up_speed")
    with pytest.raises(MissionError, match="--team"):
        team_mission(7)


def test_mission_team_prints_the_team_mission_and_run_refuses_what_a_team_cannot_fly(
    tmp_path,
) -> None:
    r = invoke("mission", "--team", "3")
    assert r.exit_code == 0, r.output
    text = r.stdout.split("\n", 1)[1]  # (after its one comment line)
    assert mission_from_dict(tomllib.loads(text)) == team_mission(3)
    f = tmp_path / "t.toml"
    f.write_text(text)
    long = tmp_path / "long.toml"  # 2.6 million periods: refused before any work
    long.write_text(text.replace("control_period = 0.001", "control_period = 1e-05"))
    r = invoke("run", "--mission", str(long), "--out", str(tmp_path / "o"))
    assert r.exit_code != 0 and "integration.control_period" in r.output, r.output
    heavy = tmp_path / "heavy.toml"  # on OS4 the airframe is os4.parameter_set's
    heavy.write_text(text.replace("cable_length = 1.0", "cable_length = 1.0\nmass = 0.7", 1))
    for path, args, msg in (
        (f, ("--model", "os4"), "controller.name"),  # OS4 needs the motor-aware layer
        (f, ("--model", "fast"), "--model"),
        (f, ("--gains", "paper"), "--gains: a team mission"),
    ):
        r = invoke("run", "--mission", str(path), "--out", str(tmp_path / "o"), *args)
        assert r.exit_code != 0 and msg in r.output, r.output
        assert not (tmp_path / "o").exists()  # refused before anything is flown or written
    r = invoke("mission", "--team", "3", "--model", "os4")
    assert r.exit_code == 0, r.output
    os4 = mission_from_dict(tomllib.loads(r.stdout.split("\n", 1)[1]))
    assert os4 == team_mission(3, "os4") and os4.controller.name == "motor-aware"
    assert os4.flight.model == "os4" and os4.team.vehicle_integral_gain > 0.0
    f4 = tmp_path / "os4.toml"
    f4.write_text(r.stdout.split("\n", 1)[1])
    heavy.write_text(
        f4.read_text().replace("cable_length = 1.0", "cable_length = 1.0\nmass = 0.7", 1)
    )
    r = invoke("run", "--mission", str(heavy), "--out", str(tmp_path / "o"))
    assert r.exit_code != 0 and "quadrotors[0].mass" in r.output, r.output
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_run_flies_a_team_and_writes_its_run_with_tensions_that_hold_the_load(tmp_path) -> None:
    """A short point-mass team mission through ``slungload run``: one lift-off, no landing,
    no cable slack after it, and at the end of the hold (the load at rest) the cables'
    tensions in the CSV carry the load's weight: ``Σ T_i q_i = m_L g e_3`` to 1e-3 N."""
    f = _write(tmp_path, _short())
    out = tmp_path / "run"
    r = invoke("run", "--mission", str(f), "--out", str(out), "--quiet")
    assert r.exit_code == 0, r.output
    met = json.loads((out / "metrics.json").read_text())
    assert met["status"] == "ok" and met["n"] == 3 and met["model"] == "slow"
    assert met["liftoffs"] == 1 and met["landings"] == 0
    assert met["slack_after_liftoff"] == [0, 0, 0]
    assert met["t_first_taut_s"] < met["t_liftoff_s"] < met["t_switch_s"]
    assert met["transport"]["final_load_error_m"] < 0.01
    assert (out / "figures" / "team.png").stat().st_size > 10_000
    ts = read_timeseries_csv(out / "timeseries.csv")
    for i in range(3):
        for c in ("x_Q", "vz_Q", "tilt_Q"):
            assert (f"{c}{i}" in ts) == (c != "tilt_Q")  # no attitude on point masses
        assert f"T_{i}" in ts and f"taut_{i}" in ts
    last = -1
    rL = np.array([ts[f"{a}_L"][last] for a in "xyz"])
    F = np.zeros(3)
    for i in range(3):
        q = np.array([ts[f"{a}_Q{i}"][last] for a in "xyz"]) - rL
        F += ts[f"T_{i}"][last] * q / np.linalg.norm(q)
    np.testing.assert_allclose(F, [0.0, 0.0, 0.3 * 9.81], atol=1e-3)
    again = mission_from_dict(tomllib.loads((out / "mission.toml").read_text()))
    assert len(again.quadrotors) == 3 and again.flight.model == "slow"


@pytest.mark.slow
def test_a_load_the_raise_does_not_lift_in_time_ends_the_flight_as_no_liftoff(tmp_path) -> None:
    """The take-up is bounded: with a raise of 60 s and ``take_up_limit`` 2 s the load is
    still down when the limit passes, and the run stops there, reported."""
    f = _write(tmp_path, _short(lift_ramp=60.0, take_up_limit=2.0))
    out = tmp_path / "run"
    r = invoke("run", "--mission", str(f), "--out", str(out), "--quiet", "--no-figures")
    assert r.exit_code != 0
    met = json.loads((out / "metrics.json").read_text())
    assert met["status"] == "no-liftoff" and "take_up_limit" in met["message"]
    assert met["t_liftoff_s"] is None and math.isclose(met["t_end_s"], 5.0, abs_tol=0.02)


@pytest.mark.slow
def test_run_animate_draws_every_vehicle_and_cable_of_a_team(tmp_path) -> None:
    """``slungload run --animate`` on a design-model team (0.3 s of its pull): the video
    and the HTML view are written, the run reads back as a team of three whose attitudes
    are rotations, and each video frame and each HTML frame draws every vehicle at its
    CSV position with its cable, slack here; ``slungload animate`` then writes a GIF."""
    pytest.importorskip("imageio_ffmpeg")
    pytest.importorskip("plotly")
    from test_animation import html_parts

    from slungload.analysis.animation import load_run
    from slungload.analysis.animation.render import _Scene

    d = team_mission(3).model_dump(mode="json")
    d["integration"]["stop_time"] = 0.3
    f = _write(tmp_path, d)
    out = tmp_path / "run"
    r = invoke("run", "--mission", str(f), "--out", str(out), "--no-figures", "--quiet",
               "--animate")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "not built" not in r.output
    assert (out / "flight.mp4").stat().st_size > 1000
    run = load_run(out)
    assert run.team is not None and run.team.n == 3 and run.has_attitude
    R = run.team.attitude
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-9)  # fmt: skip
    np.testing.assert_array_equal(run.team.cable_lengths, 1.0)
    ts = read_timeseries_csv(out / "timeseries.csv")
    k = run.t.size - 1
    vs = run.vehicles(k)
    assert len(vs) == 3
    for i, (r_q, _, length, taut) in enumerate(vs):
        np.testing.assert_allclose(r_q, [ts[f"{a}_Q{i}"][k] for a in "xyz"])
        assert length == 1.0 and not taut
    scene = _Scene(run, (160, 120), np.arange(run.t.size), 1.0, 0.04)
    scene.frame(k, float(run.t[k]))
    slack = np.array(scene.slack.get_data_3d()).T
    assert np.isnan(slack[:, 0]).sum() == 3  # three cables, each ended by a break
    scene.close()
    data, traces, frames = html_parts((out / "flight.html").read_text(encoding="utf-8"))
    names = [t["name"] for t in traces]
    assert all(names.count(f"{w} {i}") == 1 for w in ("quadrotor", "cable") for i in range(3))
    last = frames[-1]
    assert data["frame_t"][-1] == ts["t"][-1]
    q_l = [ts[f"{a}_L"][-1] for a in "xyz"]
    q_l[2] = max(q_l[2], run.surface_height)  # (a slack cable lies on the surface)
    for i in range(3):  # the last frame: the last row, every cable slack (dashed, sagging)
        c = last["data"][i]
        assert c["line"]["dash"] == "dash" and ts[f"taut_{i}"][-1] == 0.0 and len(c["x"]) > 2
        end = [ts[f"{a}_Q{i}"][-1] for a in "xyz"]
        np.testing.assert_allclose([c[a][-1] for a in "xyz"], end, atol=1e-12)
        np.testing.assert_allclose([c[a][0] for a in "xyz"], q_l, atol=1e-12)
    gif = tmp_path / "team.gif"
    r = invoke("animate", str(out), "--out", str(gif), "--fps", "10", "--size", "128x96",
               "--no-html", "--quiet")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert gif.stat().st_size > 1000


@pytest.mark.slow
def test_the_html_view_of_a_flown_team_shows_each_cable_slack_then_taut_as_its_csv(
    tmp_path,
) -> None:
    """The short point-mass team flown, then ``slungload animate``: in every frame of
    flight.html each cable is dashed where the CSV's ``taut_i`` at the frame's row (the
    last at or before its time) is 0 and solid where it is 1, and ends at its vehicle;
    the frames see the cables slack before the pick-up and taut after it."""
    pytest.importorskip("plotly")
    from test_animation import html_parts

    f = _write(tmp_path, _short())
    out = tmp_path / "run"
    r = invoke("run", "--mission", str(f), "--out", str(out), "--quiet", "--no-figures")
    assert r.exit_code == 0, r.output
    r = invoke("animate", str(out), "--format", "gif", "--fps", "1", "--size", "64x64",
               "--quiet")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "drawn level" in r.output  # point masses: no attitude in the CSV
    data, _, frames = html_parts((out / "flight.html").read_text(encoding="utf-8"))
    ts = read_timeseries_csv(out / "timeseries.csv")
    seen = set()
    for fr, tf in zip(frames, data["frame_t"], strict=True):
        row = int(np.flatnonzero(ts["t"] <= tf)[-1])
        for i in range(3):
            taut = ts[f"taut_{i}"][row] == 1.0
            seen.add(taut)
            assert fr["data"][i]["line"]["dash"] == ("solid" if taut else "dash")
            end = [fr["data"][i][a][-1] for a in "xyz"]
            np.testing.assert_allclose(end, [ts[f"{a}_Q{i}"][row] for a in "xyz"], atol=1e-12)
    assert seen == {True, False}


@pytest.mark.parametrize(
    "command",
    [
        ("margins",),
        ("reproduce", "--out", "OUT"),
    ],  # fmt: skip
    ids=["margins", "reproduce"],
)
def test_commands_that_fly_one_vehicle_refuse_a_team_mission(tmp_path, command) -> None:
    """A team's file given to a command that flies one vehicle is refused in one line
    naming [[quadrotors]], before anything is flown or written (it used to fly the single
    vehicle of the file's [quadrotor], silently; `montecarlo` flies a team's study,
    tests/test_team_montecarlo.py, and `tune` tunes its [team] gains,
    tests/test_team_tune.py)."""
    f = _write(tmp_path, _short())
    args = [a.replace("OUT", str(tmp_path / "out")) for a in command]
    r = invoke(*args, "--mission", str(f))
    assert r.exit_code == 2 and "quadrotors: a team mission" in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["team.toml"]


def test_the_python_flights_and_the_environment_refuse_a_team_mission() -> None:
    from slungload import fly
    from slungload.simulation.batch import fly_batch

    m = team_mission(3)
    for call in (lambda: fly(m), lambda: fly_batch([m])):
        with pytest.raises(MissionError, match="quadrotors: a team mission"):
            call()
    pytest.importorskip("gymnasium")
    from slungload.envs.pickup import PickUpTransportEnv

    with pytest.raises(MissionError, match="quadrotors: a team mission"):
        PickUpTransportEnv(mission=m)
