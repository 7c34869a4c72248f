"""The command line (``slungload run``, ``slungload mission``) through typer's CliRunner.

Real flights are few and module-scoped: the paper's mission once with figures, the same
mission with one edited value once without figures, and one short diverging mission.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from slungload.analysis.figures import FIGURE_FILES
from slungload.analysis.io import TIMESERIES_COLUMNS, read_timeseries_csv
from slungload.cli import app
from slungload.config import default_mission, load_mission, mission_from_dict

STATE_COLUMNS = [f"{p}{a}_{b}" for b in "QL" for p in ("", "v") for a in "xyz"]
QUAD_DESIRED = ["x_Qd", "y_Qd", "z_Qd"]
LOAD_DESIRED = ["x_Ld", "y_Ld", "z_Ld"]


def invoke(*args: str):
    """Run the CLI in-process; stdout and stderr are captured separately."""
    return CliRunner().invoke(app, list(args))


def lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


# ------------------------------------------------------------------------ bad input

BAD_MISSIONS = {
    "negative load mass": ("[load]\nmass = -0.1\n", "load.mass"),
    "zero load mass": ("[load]\nmass = 0.0\n", "load.mass"),
    "zero cable length": ("[cable]\nlength = 0.0\n", "cable.length"),
    "negative cable length": ("[cable]\nlength = -1.0\n", "cable.length"),
    "target under the surface": ("[transport]\ntarget = [1.0, -2.0, -0.5]\n", "transport.target"),
    "zero pull duration": ("[pull]\nduration = 0.0\n", "pull.duration"),
    "zero transport duration": ("[transport]\nduration = 0\n", "transport.duration"),
    "mass is a string": ('[load]\nmass = "heavy"\n', "load.mass"),
    "unknown top-level key": ("colour = 1\n", "colour"),
    "unknown key in a table": ("[load]\nmass = 0.1\ncolour = 1\n", "load.colour"),
    "unknown table": ("[payload]\nmass = 0.1\n", "payload"),
    "target of two numbers": ("[transport]\ntarget = [1.0, 2.0]\n", "transport.target"),
    "infinite gain": ("[gains.pull]\nk_p = inf\n", "gains.pull.k_p"),
    "invalid TOML": ("[load\nmass = 0.1\n", "invalid TOML"),
}


@pytest.mark.parametrize(
    ("text", "needle"), list(BAD_MISSIONS.values()), ids=list(BAD_MISSIONS.keys())
)
def test_bad_mission_is_one_line_naming_the_field_and_writes_nothing(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    r = invoke("run", "--mission", str(f), "--out", str(out), "--no-figures", "--quiet")
    assert r.exit_code == 2, r.output
    assert r.stdout == ""
    err = lines(r.stderr)
    assert len(err) == 1, r.stderr
    assert needle in err[0]
    assert "Traceback" not in r.output
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_bad_field_message_is_exactly_the_field_path(tmp_path):
    # the dotted path is a whole field of the message, followed by the reason
    f = tmp_path / "bad.toml"
    f.write_text("[load]\nmass = -0.1\n", encoding="utf-8")
    r = invoke("run", "--mission", str(f), "--out", str(tmp_path / "out"))
    assert r.exit_code == 2
    line = lines(r.stderr)[0]
    assert ": load.mass: " in line
    assert line.startswith("error: ")
    assert "-0.1" in line


def test_missing_mission_file(tmp_path):
    out = tmp_path / "out"
    r = invoke("run", "--mission", str(tmp_path / "nope.toml"), "--out", str(out))
    assert r.exit_code == 2
    err = lines(r.stderr)
    assert len(err) == 1, r.stderr
    assert "not found" in err[0]
    assert "nope.toml" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("model", ["slow-ish", "Design", ""])
def test_unknown_model(tmp_path, model):
    out = tmp_path / "out"
    r = invoke("run", "--model", model, "--out", str(out))
    assert r.exit_code == 2
    err = lines(r.stderr)
    assert len(err) == 1, r.stderr
    assert "--model" in err[0]
    assert "design" in err[0]
    assert not out.exists()


def test_out_is_an_existing_file_which_stays_unchanged(tmp_path):
    f = tmp_path / "results"
    content = b"precious, do not touch\n"
    f.write_bytes(content)
    r = invoke("run", "--out", str(f), "--no-figures", "--quiet")
    assert r.exit_code == 2
    err = lines(r.stderr)
    assert len(err) == 1, r.stderr
    assert "--out" in err[0]
    assert f.read_bytes() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_out_under_an_existing_file(tmp_path):
    f = tmp_path / "results"
    f.write_bytes(b"x")
    r = invoke("run", "--out", str(f / "sub"), "--no-figures", "--quiet")
    assert r.exit_code == 2
    err = lines(r.stderr)
    assert len(err) == 1, r.stderr
    assert "--out" in err[0]
    assert f.read_bytes() == b"x"


# ------------------------------------------------------------------ mission command


@pytest.fixture(scope="module")
def mission_text() -> str:
    r = invoke("mission", "--model", "design")  # the paper's gains: the default mission
    assert r.exit_code == 0, r.output
    assert r.stderr == ""
    return r.stdout


def test_mission_prints_the_default_mission(mission_text, tmp_path):
    # with --model, the model it is to be flown on (so that the file flies as
    # `run --model design` does)
    expected = default_mission().with_updates({"flight.model": "design"})
    assert mission_from_dict(tomllib.loads(mission_text)) == expected
    f = tmp_path / "m.toml"
    f.write_text(mission_text, encoding="utf-8")
    assert load_mission(f) == expected


def test_the_printed_mission_flies_as_the_plain_run(tmp_path):
    """`slungload mission` writes the gains `run` flies on the model, so the file, run
    unedited, flies exactly as `slungload run` does (it had the paper's gains, which
    crash on OS4, the default model)."""
    from slungload.gainsets import load_gain_set

    r = invoke("mission")
    assert r.exit_code == 0, r.output
    assert r.stdout.startswith("# [gains]: os4-state-feedback, what `slungload run --model os4`")
    f = tmp_path / "my.toml"
    f.write_text(r.stdout, encoding="utf-8")
    assert load_mission(f).gains == load_gain_set("os4-state-feedback")
    # the set is the motor-aware controller's, and the file names it
    assert load_mission(f).controller.name == "motor-aware"
    # everything else is the default mission
    assert load_mission(f).model_dump(exclude={"gains", "controller"}) == (
        default_mission().model_dump(exclude={"gains", "controller"})
    )
    runs = {}
    for name, extra in (("file", ["--mission", str(f)]), ("plain", [])):
        d = tmp_path / name
        rr = invoke("run", *extra, "--out", str(d), "--no-figures", "--quiet")
        assert rr.exit_code == 0, rr.output
        runs[name] = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
    for phase in ("pull", "transport"):
        assert runs["file"][phase] == runs["plain"][phase]
    r = invoke("mission", "--gains", "paper")
    assert r.exit_code == 0 and mission_from_dict(tomllib.loads(r.stdout)) == default_mission()
    r = invoke("mission", "--model", "nosuch")
    assert r.exit_code == 2 and r.stderr.startswith("error: --model: ")


def test_mission_lists_every_section(mission_text):
    data = tomllib.loads(mission_text)
    expected = set(default_mission().model_dump())
    assert set(data) == expected


def _edit_load_mass(text: str, value: float) -> str:
    out, section, done = [], None, False
    for ln in text.splitlines():
        s = ln.strip()
        if s.startswith("["):
            section = s.strip("[]")
        if section == "load" and s.startswith("mass ="):
            ln, done = f"mass = {value!r}", True
        out.append(ln)
    assert done
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------- flights


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("default") / "run"
    r = invoke("run", "--model", "design", "--out", str(d), "--quiet")
    return r, d


@pytest.fixture(scope="module")
def edited_run(tmp_path_factory, mission_text):
    base = tmp_path_factory.mktemp("edited")
    f = base / "heavier.toml"
    f.write_text(_edit_load_mass(mission_text, 0.2), encoding="utf-8")
    d = base / "run"
    r = invoke(
        "run", "--model", "design", "--mission", str(f), "--out", str(d), "--no-figures", "--quiet"
    )
    return r, d


DIVERGING = """\
[gains.transport]
k_p = 1e6

[integration]
control_period = 0.05
"""


@pytest.fixture(scope="module")
def diverged_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("diverged")
    f = base / "diverge.toml"
    f.write_text(DIVERGING, encoding="utf-8")
    d = base / "run"
    r = invoke(
        "run", "--model", "design", "--mission", str(f), "--out", str(d), "--no-figures", "--quiet"
    )
    return r, d


@pytest.fixture(scope="module")
def metrics(default_run):
    r, d = default_run
    assert r.exit_code == 0, r.output
    return json.loads((d / "metrics.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def ts(default_run):
    r, d = default_run
    assert r.exit_code == 0, r.output
    return read_timeseries_csv(d / "timeseries.csv")


def test_run_writes_all_outputs(default_run):
    r, d = default_run
    assert r.exit_code == 0, r.output
    assert {"metrics.json", "timeseries.csv", "mission.toml", "figures"} <= {
        p.name for p in d.iterdir()
    }
    assert not [p.name for p in d.iterdir() if p.name.endswith(".tmp")]
    figs = sorted(p.name for p in (d / "figures").iterdir())
    assert figs == sorted(FIGURE_FILES.values())
    assert len(figs) == 9
    for name in figs:
        data = (d / "figures" / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n"), name
        assert len(data) > 1000
    assert "ok" in r.stdout
    assert str(d) in r.stdout


def test_run_metrics(metrics):
    assert metrics["status"] == "ok"
    assert metrics["model"] == "design"
    for key in ("t_taut_s", "max_quad_error_m", "rms_quad_error_m", "max_rotor_speed_rad_s"):
        assert isinstance(metrics["pull"][key], float), key
    for key in ("t_s", "speed_along_cable_m_s", "energy_lost_J"):
        assert isinstance(metrics["impact"][key], float), key
    for key in (
        "max_load_error_m",
        "rms_load_error_m",
        "final_load_error_m",
        "max_psi_L",
        "max_psi_R",
        "max_rotor_speed_rad_s",
    ):
        assert isinstance(metrics["transport"][key], float), key
    assert isinstance(metrics["transport"]["slack_episodes"], int)
    for key in ("eq28", "eq41_pull", "eq41_transport", "eq51"):
        assert isinstance(metrics["conditions"][key]["held"], bool), key
    assert 0.0 <= metrics["transport"]["final_load_error_m"] < 0.01
    assert metrics["pull"]["t_taut_s"] <= default_mission().pull.duration + 1e-12


def test_run_csv_header_is_exact(default_run):
    _, d = default_run
    header = (d / "timeseries.csv").read_text(encoding="utf-8").partition("\n")[0]
    assert tuple(header.split(",")) == TIMESERIES_COLUMNS
    assert tuple(read_timeseries_csv(d / "timeseries.csv")) == TIMESERIES_COLUMNS


def test_run_time_axis(ts, metrics):
    m = default_mission()
    t = ts["t"]
    dt = np.diff(t)
    assert np.all(np.isfinite(t))
    assert t[0] == 0.0
    assert np.all(dt >= 0.0)
    assert dt.max() <= m.integration.control_period + 1e-9
    t_switch = metrics["t_switch_s"]
    assert 0.0 < t_switch <= m.pull.duration
    assert t[-1] == pytest.approx(t_switch + m.transport.duration + m.transport.hold, abs=1e-9)
    assert metrics["t_final_s"] == pytest.approx(t[-1], abs=1e-12)


def test_run_events_have_rows_before_and_after(ts, metrics):
    t = ts["t"]
    event_times = [
        metrics["t_switch_s"],
        metrics["pull"]["t_taut_s"],
        metrics["impact"]["t_s"],
    ]
    for te in event_times:
        i = np.flatnonzero(t == te)
        assert len(i) >= 2, te
        assert np.any(np.diff(i) == 1), te
    # any change of phase, cable mode or surface contact happens between two rows of
    # the same time (the before/after pair of an event), never across a step
    for col in ("phase", "mode", "load_on_ground"):
        ch = np.flatnonzero(np.diff(ts[col]) != 0) + 1
        assert np.all(t[ch] == t[ch - 1]), col
    # the phase switch: last pull row and first transport row at t_switch
    k = int(np.argmax(ts["phase"] == 1))
    assert t[k] == t[k - 1] == metrics["t_switch_s"]
    assert ts["phase"][k - 1] == 0


def test_run_phases_and_desired_columns(ts):
    phase = ts["phase"]
    assert set(np.unique(phase).tolist()) == {0, 1}
    # one pull segment followed by one transport segment
    assert np.all(np.diff(phase) >= 0)
    pull, tr = phase == 0, phase == 1
    for c in QUAD_DESIRED:
        assert np.all(np.isnan(ts[c][tr])), c
        assert np.all(np.isfinite(ts[c][pull])), c
    for c in LOAD_DESIRED:
        assert np.all(np.isnan(ts[c][pull])), c
        assert np.all(np.isfinite(ts[c][tr])), c
    for c in STATE_COLUMNS:
        assert np.all(np.isfinite(ts[c])), c
    assert set(np.unique(ts["mode"]).tolist()) <= {0, 1}
    assert set(np.unique(ts["load_on_ground"]).tolist()) <= {0, 1}


def test_run_csv_phase_labels(default_run):
    _, d = default_run
    body = (d / "timeseries.csv").read_text(encoding="utf-8").splitlines()[1:]
    i = TIMESERIES_COLUMNS.index("phase")
    j = TIMESERIES_COLUMNS.index("mode")
    assert {row.split(",")[i] for row in body} == {"pull", "transport"}
    assert {row.split(",")[j] for row in body} <= {"slack", "taut"}


def test_run_final_load_error_matches_csv(ts, metrics):
    target = np.array(default_mission().transport.target)
    last = np.array([ts["x_L"][-1], ts["y_L"][-1], ts["z_L"][-1]])
    assert np.linalg.norm(last - target) < 0.01
    assert metrics["transport"]["final_load_error_m"] == pytest.approx(
        float(np.linalg.norm(last - target)), abs=1e-6
    )


def recorded(m, model="design", gain_set="paper"):
    """``m`` with the record ``run`` writes into its mission.toml."""
    import slungload

    rec = {"model": model, "gain_set": gain_set, "slungload_version": slungload.__version__}
    return m.with_updates({"flight": rec})


def test_run_mission_toml_loads_back(default_run):
    _, d = default_run
    assert load_mission(d / "mission.toml") == recorded(default_mission())


def test_edited_mission_is_flown_and_recorded(edited_run):
    r, d = edited_run
    assert r.exit_code == 0, r.output
    written = load_mission(d / "mission.toml")
    assert written.load.mass == 0.2
    assert written.flight.gain_set.startswith("mission file")  # its own [gains]
    assert written == recorded(
        default_mission().with_updates({"load.mass": 0.2}), gain_set=written.flight.gain_set
    )
    metrics = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["status"] == "ok"


def test_no_figures_writes_no_figures(edited_run):
    r, d = edited_run
    assert r.exit_code == 0, r.output
    assert (d / "metrics.json").is_file()
    assert (d / "timeseries.csv").is_file()
    assert not (d / "figures").exists()  # not even an empty directory
    assert not list(d.rglob("*.png"))


def test_no_figures_removes_an_earlier_runs_figures(tmp_path):
    """--no-figures into an earlier run's directory: the run replaces the directory
    whole, so its figures, which would contradict the new run's data, go; a file no run
    writes (the user's) makes the run refuse, before flying, and stays."""
    from slungload.analysis.figures import FIGURE_FILES
    from slungload.analysis.rundir import FIGURE_NAME

    assert all(FIGURE_NAME.fullmatch(n) for n in FIGURE_FILES.values())
    out = tmp_path / "run"
    figs = out / "figures"
    figs.mkdir(parents=True)
    for name in FIGURE_FILES.values():
        (figs / name).write_bytes(b"old")
    (figs / "notes.txt").write_text("mine", encoding="utf-8")
    r = invoke("run", "--model", "design", "--out", str(out), "--no-figures", "--quiet")
    assert r.exit_code == 2 and "figures/notes.txt" in r.output, r.output
    assert (figs / "notes.txt").read_text(encoding="utf-8") == "mine"
    assert len(list(figs.iterdir())) == len(FIGURE_FILES) + 1  # nothing touched
    (figs / "notes.txt").unlink()
    r = invoke("run", "--model", "design", "--out", str(out), "--no-figures", "--quiet")
    assert r.exit_code == 0 and not figs.exists(), r.output
    assert (out / "metrics.json").is_file()


def test_heavier_load_changes_the_flight(edited_run, default_run):
    # the edited value reaches the simulation, not only mission.toml
    a = read_timeseries_csv(default_run[1] / "timeseries.csv")
    b = read_timeseries_csv(edited_run[1] / "timeseries.csv")
    n = min(len(a["t"]), len(b["t"]))
    assert not np.array_equal(a["tension"][:n], b["tension"][:n], equal_nan=True)
    # at the end the load hangs still under the quadrotor: the tension is its weight
    g = default_mission().environment.gravity
    for ts, mass in ((a, 0.1), (b, 0.2)):
        assert ts["tension"][-1] == pytest.approx(mass * g, rel=0.02)


def test_diverged_run_stops_with_status_and_keeps_outputs(diverged_run):
    r, d = diverged_run
    assert r.exit_code == 1, r.output
    metrics = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
    status = metrics["status"]
    assert status.startswith(("diverged", "chattering", "crashed")), status
    assert "t = " in status
    assert " phase" in status and ("pull" in status or "transport" in status)
    assert "r_Q" in status and "r_L" in status
    # the report is one line on stderr (not hard-wrapped when stderr is a log file)
    # and says the same as metrics.json
    err = lines(r.stderr)
    assert len(err) == 1, r.stderr
    assert err[0] == "run stopped: " + status.split(": ", 1)[1]
    assert status.split(":")[0] in r.stdout  # the summary table's title
    ts = read_timeseries_csv(d / "timeseries.csv")
    assert len(ts["t"]) > 2
    for c in STATE_COLUMNS:
        assert np.all(np.isfinite(ts[c])), c
    assert np.all(np.diff(ts["t"]) >= 0.0)
    assert metrics["t_final_s"] == pytest.approx(ts["t"][-1], abs=1e-9)
    t_stop = float(status.split("t = ")[1].split(" ")[0])
    assert math.isclose(t_stop, ts["t"][-1], abs_tol=1e-5)
    m = default_mission()
    assert ts["t"][-1] < m.pull.duration + m.transport.duration
    assert load_mission(d / "mission.toml") == recorded(
        default_mission().with_updates(
            {"gains.transport.k_p": 1e6, "integration.control_period": 0.05}
        ),
        gain_set=load_mission(d / "mission.toml").flight.gain_set,
    )


def test_default_model_is_os4_and_the_gain_set_is_recorded(tmp_path):
    d = tmp_path / "run"
    r = invoke("run", "--out", str(d), "--no-figures", "--quiet", "--gains", "paper")
    assert r.exit_code in (0, 1), r.output
    m = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
    assert m["model"] == "os4"
    assert m["gain_set"] == "paper"


def test_gains_from_a_file_are_flown_and_a_bad_gain_set_is_one_line(tmp_path):
    g = tmp_path / "g.toml"
    g.write_text("[gains.pull]\nk_p = 30.0\n", encoding="utf-8")
    d = tmp_path / "run"
    r = invoke(
        "run", "--model", "design", "--gains", str(g), "--out", str(d), "--no-figures", "--quiet"
    )
    assert r.exit_code == 0, r.output
    m = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
    assert m["gains"]["pull"]["k_p"] == 30.0 and m["gain_set"] == str(g)
    bad = tmp_path / "bad"
    r = invoke("run", "--gains", "no-such-set", "--out", str(bad))
    assert r.exit_code == 2 and len(lines(r.stderr)) == 1 and "--gains" in r.stderr
    assert not bad.exists()


def test_every_help_text_is_printed_whole():
    """No option's help loses words in ``--help`` (rich's markup used to drop "[gains]"
    and "[seed, i]", taking them for style tags)."""
    import typer

    group = typer.main.get_command(app)
    assert len(group.commands) >= 6
    for name, command in group.commands.items():
        result = CliRunner().invoke(app, [name, "--help"], env={"COLUMNS": "300"})
        assert result.exit_code == 0, result.output
        shown = " ".join(result.output.split())
        texts = [command.help or ""] + [getattr(p, "help", None) or "" for p in command.params]
        for text in texts:
            missing = [w for w in text.split() if w not in shown]
            assert not missing, f"{name} --help drops {missing}"


def test_run_montecarlo_and_tune_accept_the_models_of_the_core(tmp_path):
    """One list of models (``packing.MODEL_IDS``): each command's refusal names them all,
    and ``run`` flies the ideal-attitude model that ``montecarlo`` and ``tune`` take."""
    from slungload.simulation.packing import MODEL_IDS

    for command in ("run", "montecarlo", "tune"):
        r = invoke(command, "--model", "nope", "--out", str(tmp_path / command))
        assert r.exit_code == 2, (command, r.output)
        err = lines(r.stderr)
        assert len(err) == 1 and "--model" in err[0], (command, r.stderr)
        assert all(name in err[0] for name in MODEL_IDS), (command, err[0])
    f = tmp_path / "short.toml"
    f.write_text("[integration]\nstop_time = 0.3\n", encoding="utf-8")
    d = tmp_path / "slow"
    r = invoke("run", "--model", "slow", "--mission", str(f), "--out", str(d), "--no-figures")
    assert r.exit_code == 0, r.output
    assert json.loads((d / "metrics.json").read_text())["model"] == "slow"


# ------------------------------------------- outputs and controllers checked up front


def _unwritable_dir():
    # /proc takes no new entries, for root as for anyone (permission bits would not
    # stop root)
    import sys
    from pathlib import Path

    if not sys.platform.startswith("linux"):
        pytest.skip("needs Linux's /proc")
    return Path("/proc")


def test_an_unwritable_out_is_refused_before_the_flight():
    r = invoke("run", "--out", str(_unwritable_dir() / "slungload-run"), "--quiet")
    assert r.exit_code == 2, r.output
    err = lines(r.stderr)
    want = f"error: --out: cannot create {_unwritable_dir() / 'slungload-run'}: /proc takes no"
    assert len(err) == 1 and err[0].startswith(want), r.stderr
    assert "flying" not in r.output and "wrote" not in r.output


def test_an_airborne_load_start_is_refused_before_any_work(tmp_path):
    f = tmp_path / "air.toml"
    f.write_text("[load]\nposition = [-0.5, -0.2, 0.5]\n")
    for cmd in (["run"], ["tune", "--max-evals", "1"], ["reproduce"], ["montecarlo", "--n", "1"]):
        out = tmp_path / f"out-{cmd[0]}"
        r = invoke(*cmd, "--mission", str(f), "--out", str(out))
        assert r.exit_code == 2, (cmd, r.output)
        assert r.stderr.startswith(f"error: --mission: {f}: load.position: the load starts")
        assert not out.exists()


def test_a_mission_its_controller_cannot_fly_is_refused_before_any_work(tmp_path):
    """A controller of the interface holds its input over each period: continuous
    control, or the slow model, cannot fly it. run and montecarlo crashed with a
    traceback (exit 1, a study directory left behind); reproduce wrote an error run."""
    slk = tmp_path / "slk.toml"
    slk.write_text('[controller]\nname = "sreenath-lee-kumar"\n')
    cc = tmp_path / "slk_cc.toml"
    cc.write_text(slk.read_text() + "[integration]\ncontinuous_control = true\n")
    for f, model, want in (
        (cc, "design", "integration.continuous_control"),
        (slk, "slow", "model: 'slow' flies the paper's"),
    ):
        for cmd in (["run"], ["montecarlo", "--n", "1"], ["reproduce", "--run", f"{model}:paper"]):
            out = tmp_path / f"out-{cmd[0]}"
            extra = [] if cmd[0] == "reproduce" else ["--model", model, "--quiet"]
            r = invoke(*cmd, *extra, "--mission", str(f), "--out", str(out))
            assert r.exit_code == 2, (cmd, model, r.output)
            assert want in r.stderr and len(lines(r.stderr)) == 1, (cmd, r.stderr)
            assert not out.exists()


def test_no_html_without_animate_is_refused(tmp_path):
    r = invoke("run", "--no-html", "--out", str(tmp_path / "r"), "--quiet")
    assert r.exit_code == 2 and "--no-html: only with --animate" in r.stderr, r.output
    assert not (tmp_path / "r").exists()


def test_a_gain_file_without_gains_is_named_by_the_option(tmp_path):
    f = tmp_path / "min.toml"
    f.write_text("[load]\nmass = 0.1\n")
    r = invoke("run", "--gains", str(f), "--out", str(tmp_path / "r"), "--quiet")
    assert r.exit_code == 2, r.output
    assert r.stderr.startswith(f"error: --gains: {f}: gains: missing"), r.stderr
    assert not (tmp_path / "r").exists()


def test_a_file_named_figures_in_out_is_refused_before_the_flight(tmp_path):
    (tmp_path / "figures").write_bytes(b"x")
    r = invoke("run", "--out", str(tmp_path), "--quiet")
    assert r.exit_code == 2, r.output
    want = f"error: --out: {tmp_path / 'figures'} exists and is not a directory"
    assert lines(r.stderr) == [want]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures"]


def test_a_controller_that_cannot_be_built_is_refused_before_anything_is_written(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text('[controller]\nname = "no_such_module_here:Ctl"\n')
    for cmd in ("run", "montecarlo"):
        out = tmp_path / cmd
        r = invoke(cmd, "--mission", str(f), "--out", str(out), "--quiet")
        assert r.exit_code == 2, r.output
        err = lines(r.stderr)
        assert len(err) == 1 and err[0].startswith("error: --mission: controller.name"), r.stderr
        assert not out.exists()


def test_run_metrics_are_those_of_its_csv(ts, metrics):
    """The error, Lyapunov and impact metrics of metrics.json, recomputed independently
    from timeseries.csv (pull rows for the quadrotor, transport rows for the load)."""
    pull, tr = ts["phase"] == 0, ts["phase"] == 1
    eq = np.sqrt(sum((ts[f"{a}_Q"] - ts[f"{a}_Qd"]) ** 2 for a in "xyz"))[pull]
    el = np.sqrt(sum((ts[f"{a}_L"] - ts[f"{a}_Ld"]) ** 2 for a in "xyz"))[tr]
    p, t = metrics["pull"], metrics["transport"]
    assert p["max_quad_error_m"] == pytest.approx(eq.max(), rel=1e-9)
    assert p["rms_quad_error_m"] == pytest.approx(np.sqrt(np.mean(eq**2)), rel=1e-9)
    assert t["max_load_error_m"] == pytest.approx(el.max(), rel=1e-9)
    assert t["rms_load_error_m"] == pytest.approx(np.sqrt(np.mean(el**2)), rel=1e-9)
    assert p["rms_quad_error_m"] < p["max_quad_error_m"]  # a real error history, not a constant
    for key in ("psi_L", "psi_R"):
        v = ts[key][tr]
        assert t[f"max_{key}"] == pytest.approx(np.nanmax(v), rel=1e-9)
        assert 0.0 <= t[f"max_{key}"] < 2.0  # psi = 1 - q.q_d and tr(I - R_d^T R)/2 lie in [0, 2]
    # the cable's jerk taut: a row just before and just after, the energy lost between them
    m = default_mission()
    mQ, mL = m.quadrotor.mass, m.load.mass
    rows = np.flatnonzero(ts["t"] == metrics["impact"]["t_s"])
    assert rows.size >= 2
    before, after = rows[0], rows[-1]

    def ke(k):
        return 0.5 * mQ * sum(ts[f"v{a}_Q"][k] ** 2 for a in "xyz") + 0.5 * mL * sum(
            ts[f"v{a}_L"][k] ** 2 for a in "xyz"
        )

    # (the paper's pull path brings the cable taut at almost no relative speed, with the
    # load on the surface: the loss is ~1e-12 J, so it is checked against the CSV's
    # rounding only absolutely; test_hybrid checks a hard jerk of a free load to 1e-9)
    assert 0.0 <= metrics["impact"]["energy_lost_J"] < 1e-9
    assert metrics["impact"]["energy_lost_J"] == pytest.approx(ke(before) - ke(after), abs=1e-9)
    assert 0.0 <= metrics["impact"]["speed_along_cable_m_s"] < 1e-3


@pytest.mark.slow
def test_a_reader_that_closes_the_pipe_early_is_not_a_failure(tmp_path):
    """`slungload run | head`: the pipe closes before the summary is printed; the run
    still writes everything and exits 0 (click's default exited 1, the code of a
    diverged run), with nothing on stderr."""
    import subprocess
    import sys

    for args in (["mission"], ["run", "--model", "design", "--out", str(tmp_path / "r")]):
        p = subprocess.Popen(
            [sys.executable, "-c", "from slungload.cli import main; main()", *args, "--quiet"]
            if args[0] == "run"
            else [sys.executable, "-c", "from slungload.cli import main; main()", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        p.stdout.close()  # the reader is gone before the first line
        err = p.stderr.read().decode()
        assert p.wait(timeout=300) == 0, err
        assert err == ""
    assert (tmp_path / "r" / "metrics.json").is_file()
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["status"] == "ok"


def test_version_and_short_help():
    import slungload

    r = CliRunner().invoke(app, ["--version"])
    assert r.exit_code == 0 and r.output.strip() == f"slungload {slungload.__version__}"
    for args in (["-h"], ["run", "-h"], ["montecarlo", "-h"]):
        r = CliRunner().invoke(app, args, prog_name="slungload")
        assert r.exit_code == 0 and r.output.startswith("Usage: slungload"), args
    from importlib.metadata import version

    assert slungload.__version__ == version("slungload")  # the package's, one number


@pytest.mark.slow
@pytest.mark.parametrize("model", ["design", "os4"])
def test_a_run_directory_replays_itself_bit_for_bit(tmp_path, model):
    """`run --mission DIR/mission.toml` and `run --replay DIR`, with no --model and no
    --gains, fly the run again as it flew: the same model, gains and seeds, the same
    timeseries.csv byte for byte (with sensor noise and gusts on, so the seeds count)."""
    f = tmp_path / "noisy.toml"
    f.write_text(
        "[sensors]\nnoise_position = 0.001\nseed = 7\n[wind]\ngust_wind_speed = 1.5\nseed = 3\n",
        encoding="utf-8",
    )
    first = tmp_path / "first"
    r = invoke("run", "--model", model, "--mission", str(f), "--out", str(first), "--no-figures",
               "--quiet")  # fmt: skip
    assert r.exit_code in (0, 1), r.output
    rec = load_mission(first / "mission.toml").flight
    expected_set = "paper" if model == "design" else "os4-state-feedback"
    assert (rec.model, rec.gain_set) == (model, expected_set)
    for args in (["--mission", str(first / "mission.toml")], ["--replay", str(first)]):
        again = tmp_path / f"again{len(args[0])}"
        r2 = invoke("run", *args, "--out", str(again), "--no-figures", "--quiet")
        assert r2.exit_code == r.exit_code, r2.output
        assert (again / "timeseries.csv").read_bytes() == (first / "timeseries.csv").read_bytes()
        m2 = json.loads((again / "metrics.json").read_text(encoding="utf-8"))
        assert (m2["model"], m2["gain_set"]) == (model, expected_set)
        assert load_mission(again / "mission.toml") == load_mission(first / "mission.toml")


def test_replay_errors_and_an_explicit_model_wins(tmp_path):
    r = invoke("run", "--replay", str(tmp_path), "--quiet")
    assert r.exit_code == 2 and "--replay" in r.output and "no mission.toml" in r.output
    f = tmp_path / "m.toml"
    f.write_text('[flight]\nmodel = "design"\n', encoding="utf-8")
    r = invoke("run", "--replay", str(tmp_path), "--mission", str(f), "--quiet")
    assert r.exit_code == 2 and "not both" in r.output
    d = tmp_path / "slow"
    r = invoke("run", "--mission", str(f), "--model", "slow", "--out", str(d), "--no-figures",
               "--quiet")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert json.loads((d / "metrics.json").read_text(encoding="utf-8"))["model"] == "slow"
    d = tmp_path / "design"
    r = invoke("run", "--mission", str(f), "--out", str(d), "--no-figures", "--quiet")
    assert json.loads((d / "metrics.json").read_text(encoding="utf-8"))["model"] == "design"
    bad = tmp_path / "bad.toml"
    bad.write_text('[flight]\nmodel = "moon"\n', encoding="utf-8")
    r = invoke("run", "--mission", str(bad), "--quiet")
    assert r.exit_code == 2 and "flight.model" in r.output


def test_a_run_removes_an_earlier_runs_animation(tmp_path):
    """An earlier run's flight.mp4 / flight.html in --out would show another flight: a
    run that does not animate replaces the directory without them."""
    out = tmp_path / "run"
    out.mkdir()
    for name in ("flight.mp4", "flight.html", "flight.gif", "mission.toml"):
        (out / name).write_bytes(b"old")
    r = invoke("run", "--model", "design", "--out", str(out), "--no-figures", "--quiet")
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json",
        "mission.toml",
        "timeseries.csv",
    ]


def test_out_links_to_nothing_loops_and_overlong_names_are_refused_before_flying(tmp_path):
    """Issue 18: a dangling --out link or a link loop passed the check, flew, then raised;
    a 300-byte name raised OSError. Each is now one line, exit 2, nothing flown."""
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    loop_a, loop_b = tmp_path / "a", tmp_path / "b"
    loop_a.symlink_to(loop_b)
    loop_b.symlink_to(loop_a)
    for out, words in (
        (dangling, "is a link to nothing"),
        (loop_a, "cannot be resolved"),
        (tmp_path / ("x" * 300), "300 bytes, over the 255"),
    ):
        r = invoke("run", "--model", "design", "--out", str(out), "--no-figures", "--quiet")
        assert r.exit_code == 2 and words in r.stderr and len(lines(r.stderr)) == 1, r.output
    assert not (tmp_path / "nowhere").exists()


def test_a_singular_law_mid_flight_stops_the_run_cleanly(tmp_path):
    """Issue 18: `k_E_psi_L = 1e308` made eq. 34 singular at the switch and raised
    ValueError out of the compiled loop (exit 1, nothing kept). The run now stops as
    diverged with the periods flown kept and a one-line report."""
    f = tmp_path / "m.toml"
    f.write_text("[gains.transport]\nk_E_psi_L = 1e308\n", encoding="utf-8")
    d = tmp_path / "r"
    r = invoke("run", "--model", "design", "--mission", str(f), "--out", str(d), "--no-figures",
               "--quiet")  # fmt: skip
    assert r.exit_code == 1, r.output
    err = lines(r.stderr)
    assert len(err) == 1 and err[0].startswith("run stopped: diverged at t = "), r.stderr
    metrics = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["status"].startswith("diverged") and metrics["t_final_s"] > 7.0
    assert len(read_timeseries_csv(d / "timeseries.csv")["t"]) > 7000  # the pull, kept


def test_an_unexpected_exception_is_one_line_and_a_log(tmp_path, monkeypatch, capsys):
    """Issue 18: whatever escapes the commands' checks ends in one line naming the
    exception and the log with its traceback, exit status 3 (not a page of traceback)."""
    import sys

    import slungload.cli as cli
    import slungload.cli.mission

    def broken(m):
        raise ZeroDivisionError("a bug nobody checked for\nsecond line")

    monkeypatch.setattr(slungload.cli.mission, "mission_to_toml", broken)
    monkeypatch.setenv("SLUNGLOAD_LOG_DIR", str(tmp_path))
    monkeypatch.setattr(sys, "argv", ["slungload", "mission"])
    with pytest.raises(SystemExit) as e:
        cli.main()
    assert e.value.code == cli.EXIT_INTERNAL == 3
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1, err
    assert "unexpected ZeroDivisionError: a bug nobody checked for" in lines[0]
    (log,) = tmp_path.glob("slungload-error-*.log")
    assert str(log) in lines[0]
    text = log.read_text()
    assert "Traceback" in text and "broken" in text and "slungload mission" in text
