"""Gain tuning (slungload.tuning) on a short mission from a deliberately poor start.

One module-scoped search of ~40 flights (about 10 s warm) is shared by most tests; a
second identical search checks determinism. The command-line tests register
``tune_command`` on a throwaway typer app.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from slungload import default_mission, fly
from slungload.cli.tune import tune_command
from slungload.config import Gains, gains_to_toml, load_gains, load_mission
from slungload.gainsets import load_gain_set, with_gains
from slungload.tuning import (
    CONDITION_WEIGHT,
    PULL_KEYS,
    fail_penalty,
    objective,
    tune,
    write_gain_file,
)

EVALS = 40
SEED = 3


@pytest.fixture(scope="module")
def short_mission():
    """6 s instead of 28 s: a 3 s pull and a 3 s lift to 0.6 m above the load."""
    return default_mission().with_updates(
        {"pull.duration": 3.0, "transport.duration": 3.0, "transport.target": [-0.3, -0.2, 0.8]}
    )


@pytest.fixture(scope="module")
def poor_start(short_mission):
    """Sluggish pull gains (k_p = 4, k_d = 0.8 instead of 40, 4): a large pull error."""
    g = short_mission.gains.model_dump()
    g["pull"].update(k_p=4.0, k_d=0.8)
    return Gains.model_validate(g)


@pytest.fixture(scope="module")
def tuned(short_mission, poor_start):
    calls = []
    result = tune(
        short_mission,
        model="design",
        phase="pull",
        start=poor_start,
        max_evals=EVALS,
        seed=SEED,
        progress=lambda i, best, cur: calls.append((i, best, cur)),
    )
    return result, calls


@pytest.mark.slow
def test_tuning_improves_the_pull_objective_by_at_least_2x(tuned, poor_start):
    result, _ = tuned
    assert result.start_value > 0
    assert result.value * 2.0 <= result.start_value, (result.start_value, result.value)
    assert result.gains.pull != poor_start.pull
    # only the pull gains were tuned
    assert result.gains.transport == poor_start.transport
    assert result.gains.table_values == poor_start.table_values
    # the pull error itself dropped, and the flight is ok
    assert result.metrics["status"] == "ok"
    assert (
        result.metrics["pull"]["max_quad_error_m"]
        < 0.5 * result.start_metrics["pull"]["max_quad_error_m"]
    )


def test_result_records_the_run(tuned, poor_start):
    result, calls = tuned
    assert result.seed == SEED and result.model == "design" and result.phase == "pull"
    assert 1 < result.evaluations <= EVALS
    assert len(result.history) == result.evaluations
    assert min(result.history) == pytest.approx(result.value)
    assert result.history[0] == pytest.approx(result.start_value)
    assert result.start_gains == poor_start
    assert result.wall_time_s > 0
    assert [s.phase for s in result.stages] == ["pull"]
    # progress: once per flight, 1-based, best non-increasing and never above current
    assert [c[0] for c in calls] == list(range(1, result.evaluations + 1))
    bests = [c[1] for c in calls]
    assert all(b2 <= b1 for b1, b2 in zip(bests, bests[1:], strict=False))
    assert all(b <= c + 1e-15 for _, b, c in calls)
    assert bests[-1] == pytest.approx(result.value)


def test_gains_stay_within_bounds(tuned, poor_start):
    result, _ = tuned
    for k in PULL_KEYS:
        v, s = getattr(result.gains.pull, k), getattr(poor_start.pull, k)
        if k == "epsilon":
            assert 0.02 * (1 - 1e-6) <= v <= 1.0
        else:
            assert s / 20 * (1 - 1e-5) <= v <= s * 20 * (1 + 1e-5), k


def test_best_metrics_equal_a_fresh_flight(tuned, short_mission):
    result, _ = tuned
    fresh = fly(with_gains(short_mission, result.gains), model="design").metrics()
    assert fresh == result.metrics
    assert objective(fresh, "pull", short_mission) == result.value


@pytest.mark.slow
def test_same_seed_same_result(tuned, short_mission, poor_start):
    result, _ = tuned
    again = tune(
        short_mission, model="design", phase="pull", start=poor_start, max_evals=EVALS, seed=SEED
    )
    assert again.gains == result.gains
    assert again.value == result.value
    assert again.history == result.history


def test_written_file_loads_back_and_is_a_mission(tuned, tmp_path):
    result, _ = tuned
    path = write_gain_file(result, tmp_path / "tuned.toml")
    text = path.read_text()
    assert load_gains(path) == result.gains
    assert load_gain_set(str(path)) == result.gains
    m = load_mission(path)  # a [gains]-only file is a mission: other sections default
    assert m.gains == result.gains
    assert m.model_dump(exclude={"gains"}) == default_mission().model_dump(exclude={"gains"})
    header = [ln for ln in text.splitlines() if ln.startswith("#")]
    head = "\n".join(header)
    for needle in ("model: design", "phase: pull", f"seed: {SEED}", "evaluations:", "slungload "):
        assert needle in head, needle
    assert f"{result.start_value:.6g} -> {result.value:.6g}" in head
    assert set(tomllib.loads(text)) == {"gains"}
    # the body is exactly gains_to_toml of the gains
    assert text.endswith(gains_to_toml(result.gains))


def test_objective_penalties(short_mission):
    ok = {
        "status": "ok",
        "t_final_s": 6.0,
        "pull": {"max_quad_error_m": 0.01, "longest_time_at_rotor_limit_s": 0.0},
        "transport": {"max_load_error_m": 0.02, "longest_time_at_rotor_limit_s": 0.0},
        "conditions": {
            "eq41_pull": {"held": True, "lhs": 2.0, "rhs": 1.0},
            "eq28": {"held": True, "lhs": 2.0, "rhs": 1.0},
            "eq41_transport": {"held": True, "lhs": 2.0, "rhs": 1.0},
            "eq51": {"held": False, "lhs": -1.0, "rhs": 0.0},  # not penalised
        },
    }
    assert objective(ok, "pull", short_mission) == pytest.approx(0.01)
    assert objective(ok, "transport", short_mission) == pytest.approx(0.02)
    assert objective(ok, "both", short_mission) == pytest.approx(0.03)
    rotor = {**ok, "pull": {**ok["pull"], "longest_time_at_rotor_limit_s": 0.25}}
    assert objective(rotor, "pull", short_mission) == pytest.approx(0.01 + 0.2)
    cond = {
        **ok,
        "conditions": {**ok["conditions"], "eq41_pull": {"held": False, "lhs": 0.5, "rhs": 1.0}},
    }
    assert objective(cond, "pull", short_mission) == pytest.approx(0.01 + 0.5 * CONDITION_WEIGHT)
    failed = {**ok, "status": "diverged: ...", "t_final_s": 3.0}
    expected = 0.01 + 1.5 * fail_penalty(short_mission)  # half the mission not flown
    assert objective(failed, "pull", short_mission) == pytest.approx(expected)
    # a failed run costs more than any run that is ok, however large its error
    assert fail_penalty(short_mission) >= 2 * short_mission.integration.divergence_limit
    huge = {**ok, "transport": {**ok["transport"], "max_load_error_m": 50.0}}
    assert objective(huge, "transport", short_mission) == pytest.approx(50.0)
    crashed = objective({"status": "crashed", "t_final_s": 0.0}, "both", short_mission)
    assert math.isfinite(crashed) and crashed > objective(huge, "both", short_mission)


def test_both_tunes_pull_then_transport_and_keeps_other_fields(short_mission, poor_start):
    g = poor_start.model_dump()
    g["transport"].update(k_i=0.5, integral_limit=0.3)  # not searched: kept as given
    start = Gains.model_validate(g)
    r = tune(short_mission, model="design", phase="both", start=start, max_evals=4, seed=0)
    assert [s.phase for s in r.stages] == ["pull", "transport"]
    assert [s.evaluations for s in r.stages] == [4, 4] and r.evaluations == 8
    assert r.gains.transport.k_i == 0.5 and r.gains.transport.integral_limit == 0.3
    assert r.stages[1].gains.pull == r.stages[0].gains.pull == r.gains.pull
    assert r.start_value == objective(r.start_metrics, "both", short_mission)
    assert r.value == objective(r.metrics, "both", short_mission) <= r.start_value


def test_tune_rejects_bad_arguments(short_mission):
    with pytest.raises(ValueError, match="phase"):
        tune(short_mission, phase="lift")
    with pytest.raises(ValueError, match="max_evals"):
        tune(short_mission, phase="pull", max_evals=0)
    with pytest.raises(ValueError, match="robust: must be >= 0"):
        tune(short_mission, phase="pull", robust=-1)
    with pytest.raises(ValueError, match="robust_seed"):
        tune(short_mission, phase="pull", robust=2, robust_seed=-1)


# ------------------------------------------------------------------ robust tuning

ROBUST = 3
ROBUST_SEED = 5


@pytest.fixture(scope="module")
def robust_samples(short_mission):
    from slungload.study.montecarlo import sampled_missions

    return sampled_missions(short_mission, ROBUST_SEED, ROBUST)


def test_robust_objective_is_the_mean_over_the_studys_plants(short_mission, robust_samples):
    """The robust objective flies the gains on the plants of the Monte Carlo study's runs
    (each flown on its own here, as ``slungload montecarlo`` flies them) and averages
    their objectives; its success count is that of the study's rows."""
    from slungload.study.montecarlo import run_one
    from slungload.tuning import robust_objective

    g = short_mission.gains
    assert [i for i, _, _ in robust_samples] == list(range(ROBUST))
    value, summary = robust_objective(robust_samples, g, "design", "transport", jobs=2)
    one_by_one = [
        objective(fly(with_gains(f, g), model="design", plant=p).metrics(), "transport", f)
        for _, f, p in robust_samples
    ]
    assert value == pytest.approx(sum(one_by_one) / ROBUST, rel=1e-12)
    # the plants differ (else this is the nominal objective thrice)
    assert len(set(one_by_one)) == ROBUST
    rows = [run_one(short_mission, "design", ROBUST_SEED, i) for i in range(ROBUST)]
    assert summary["runs"] == ROBUST
    assert summary["success"] == sum(r["success"] for r in rows)
    assert sum(summary["statuses"].values()) == ROBUST


@pytest.mark.slow
def test_robust_tuning_reports_what_it_flew(short_mission, poor_start, robust_samples):
    from slungload.tuning import gain_file_header, robust_objective

    r = tune(
        short_mission, model="design", phase="pull", start=poor_start, max_evals=8, seed=SEED,
        robust=ROBUST, robust_seed=ROBUST_SEED, jobs=2,
    )  # fmt: skip
    assert r.robust == ROBUST and r.robust_seed == ROBUST_SEED
    assert len(r.history) == r.evaluations <= 8
    assert r.value == min(r.history) <= r.start_value == r.history[0]
    # the values are the robust objective of the gains kept (not the nominal one)
    again, summary = robust_objective(robust_samples, r.gains, "design", "pull")
    assert again == r.value and summary == r.robust_best
    start, start_summary = robust_objective(robust_samples, poor_start, "design", "pull")
    assert start == r.start_value and start_summary == r.robust_start
    nominal = fly(with_gains(short_mission, r.gains), model="design").metrics()
    assert r.metrics == nominal and objective(nominal, "pull", short_mission) != r.value
    head = gain_file_header(r)
    assert f"{ROBUST} sampled plants" in head and f"seed {ROBUST_SEED}" in head


def test_bound_excess_measures_the_errors_against_the_papers_bounds():
    from slungload.tuning import bound_excess, paper_bounds

    assert paper_bounds() == {"pull": 0.04, "transport": 0.25}
    ok = {"status": "ok", "pull": {"max_quad_error_m": 0.05}, "transport": {}}
    assert bound_excess(ok, "pull") == pytest.approx(0.25)
    assert bound_excess({**ok, "pull": {"max_quad_error_m": 0.03}}, "pull") == 0.0
    # transport never reached: a whole bound; a flight that is not ok: one more
    assert bound_excess(ok, "both") == pytest.approx(1.25)
    assert bound_excess({**ok, "status": "crashed: ..."}, "pull") == pytest.approx(1.25)


def test_nominal_bounds_add_the_nominal_flights_excess(short_mission, robust_samples):
    """With the nominal mission, the robust objective is the plants' mean plus
    fail_penalty x the excess of a fresh nominal flight over the paper's bounds."""
    from slungload.tuning import bound_excess, robust_objective

    g = short_mission.gains
    # a nominal mission that misses the bounds (50 ms of sensor delay: it crashes)
    late = short_mission.with_updates({"sensors.delay": 0.05})
    plain, _ = robust_objective(robust_samples, g, "design", "pull")
    bounded, summary = robust_objective(robust_samples, g, "design", "pull", nominal=late)
    nominal = fly(late, model="design").metrics()
    excess = bound_excess(nominal, "pull")
    assert excess >= 1.0
    assert summary["nominal_excess"] == excess
    assert summary["nominal_error_m"]["pull"] == nominal["pull"]["max_quad_error_m"]
    assert bounded == pytest.approx(plain + fail_penalty(late) * excess, rel=1e-12)
    # the short mission itself is within the bounds: nothing is added
    within, summary = robust_objective(robust_samples, g, "design", "pull", nominal=short_mission)
    assert summary["nominal_excess"] == 0.0 and within == plain
    with pytest.raises(ValueError, match="nominal_bounds"):
        tune(short_mission, phase="pull", nominal_bounds=True)


# ------------------------------------------------------------------------------ CLI


def _app() -> typer.Typer:
    app = typer.Typer()
    app.command("tune")(tune_command)

    @app.command("other")
    def _other() -> None:  # a second command keeps "tune" a subcommand
        pass

    return app


def _invoke(*args: str):
    return CliRunner().invoke(_app(), ["tune", *args])


@pytest.fixture
def short_mission_file(tmp_path, short_mission):
    from slungload.config import mission_to_toml

    f = tmp_path / "short.toml"
    f.write_text(mission_to_toml(short_mission))
    return f


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--phase", "lift"], "--phase"),
        (["--model", "nosuchmodel"], "--model"),
        (["--max-evals", "0"], "--max-evals"),
        (["--robust", "-1"], "--robust"),
        (["--robust", "2", "--robust-seed", "-3"], "--robust-seed"),
        (["--robust", "2", "--jobs", "0"], "--jobs"),
        (["--nominal-bounds"], "--nominal-bounds"),
        (["--start", "missing-gains.toml"], "--start"),
        (["--start", "nosuchset"], "--start"),
        (["--mission", "missing-mission.toml"], "missing-mission.toml"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, needle, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "gains.toml"
    model = [] if "--model" in args else ["--model", "design"]
    r = _invoke(*model, *args, "--out", str(out))
    assert r.exit_code == 2, r.output
    text = r.stderr
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert lines[0].startswith("error: ") and needle in lines[0], lines[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_cli_bad_mission_field_names_it(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[load]\nmass = -1.0\n")
    out = tmp_path / "gains.toml"
    r = _invoke("--model", "design", "--mission", str(f), "--out", str(out))
    assert r.exit_code == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "load.mass" in lines[0]
    assert not out.exists()


def test_cli_tunes_and_writes_a_gain_file(tmp_path, short_mission_file):
    out = tmp_path / "tuned.toml"
    r = _invoke(
        "--mission",
        str(short_mission_file),
        "--model",
        "design",
        "--phase",
        "pull",
        "--max-evals",
        "4",
        "--seed",
        "1",
        "--start",
        "paper",
        "--out",
        str(out),
    )
    assert r.exit_code == 0, r.output
    g = load_gains(out)
    assert load_mission(out).gains == g
    # (the console wraps long paths: the file's name may be split across lines)
    assert "objective" in r.stdout and str(out.name) in r.stdout.replace("\n", "")
    head = out.read_text()
    assert "seed: 1" in head and "evaluations: 4" in head and "phase: pull" in head
    # the file says how to tune it again, and that command gives the same gains
    import shlex

    (line,) = [x for x in head.splitlines() if x.startswith("# repeat with: ")]
    cmd = shlex.split(line.removeprefix("# repeat with: "))
    assert cmd[:2] == ["slungload", "tune"] and "--start" in cmd and "--max-evals" in cmd
    again = tmp_path / "again.toml"
    r2 = _invoke(*cmd[2:], "--out", str(again), "--quiet")
    assert r2.exit_code == 0, r2.output
    assert load_gains(again) == g


def test_cli_robust_tuning_writes_how_it_was_tuned(tmp_path, short_mission_file):
    out = tmp_path / "robust.toml"
    r = _invoke(
        "--mission", str(short_mission_file), "--model", "design", "--phase", "pull",
        "--max-evals", "2", "--robust", "2", "--robust-seed", "4", "--nominal-bounds",
        "--jobs", "2", "--out", str(out), "--quiet",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "robust: success on 2 sampled plants" in " ".join(r.stdout.split())
    head = out.read_text()
    assert "flew 2 sampled plants" in head and "seed 4" in head and "nominal bounds" in head
    assert "--robust 2 --robust-seed 4 --nominal-bounds" in head
    assert load_mission(out).gains == load_gains(out)


def test_tune_refuses_a_negative_seed_and_an_unwritable_gain_file(tmp_path):
    import sys

    from typer.testing import CliRunner

    from slungload.cli import app

    r = CliRunner().invoke(app, ["tune", "--seed", "-1", "--out", str(tmp_path / "g.toml")])
    assert r.exit_code == 2 and r.stderr.strip() == (
        "error: --seed: must be 0 .. 9223372036854775807 (got -1)"
    )
    with pytest.raises(ValueError, match="seed: must be >= 0"):
        tune(default_mission(), "design", "pull", seed=-1)
    if sys.platform.startswith("linux"):
        r = CliRunner().invoke(app, ["tune", "--out", "/proc/slungload-gains.toml"])
        assert r.exit_code == 2 and r.stderr.startswith("error: --out: cannot write in /proc")
    assert not (tmp_path / "g.toml").exists()


def test_tune_checks_the_types_of_its_arguments_before_flying():
    m = default_mission()
    calls = []
    for kw, err, msg in (
        ({"max_evals": 2.9}, TypeError, "max_evals: must be an int"),
        ({"seed": 1.5}, TypeError, "seed: must be an int"),
        ({"robust": True}, TypeError, "robust: must be an int"),
        ({"start": "paper"}, TypeError, "start: must be a Gains or None"),
        ({"progress": 5}, TypeError, "progress: must be callable"),
        ({"nominal_bounds": "no"}, TypeError, "nominal_bounds: must be True or False"),
    ):
        with pytest.raises(err, match=msg):
            tune(m, "design", "pull", **kw)
    with pytest.raises(TypeError, match="mission: must be a slungload Mission"):
        tune({}, "design", "pull", progress=lambda *a: calls.append(a))
    with pytest.raises(TypeError, match="with_gains: needs a Mission and a Gains"):
        with_gains(m, {"pull": {}})
    assert calls == []


def test_tune_starts_from_the_mission_files_gains_unless_told_otherwise(tmp_path, monkeypatch):
    import slungload.cli.tune
    from slungload.config import mission_to_toml

    seen = []

    def capture(m, model, phase, start, *args, **kwargs):
        seen.append(start)
        raise SystemExit(0)  # stop before any flight

    monkeypatch.setattr(slungload.cli.tune, "tune", capture)  # (the command calls it)
    own = default_mission().with_updates({"gains.pull.k_p": 30.0})
    with_gains_file = tmp_path / "own.toml"
    with_gains_file.write_text(mission_to_toml(own))
    without = tmp_path / "bare.toml"
    without.write_text("[load]\nmass = 0.1\n")
    out = str(tmp_path / "g.toml")
    _invoke("--mission", str(with_gains_file), "--out", out, "--quiet")
    _invoke("--mission", str(with_gains_file), "--start", "paper", "--out", out, "--quiet")
    # (the default on OS4 flies its taut transport by MA7's gain: only its pull is tuned)
    _invoke("--mission", str(without), "--phase", "pull", "--out", out, "--quiet")
    _invoke("--mission", str(without), "--model", "design", "--out", out, "--quiet")
    paper = load_gain_set("paper").pull.k_p
    best = load_gain_set("os4-state-feedback").pull.k_p  # what run flies on OS4
    assert len({30.0, paper, best}) == 3
    assert [g.pull.k_p for g in seen] == [30.0, paper, best, paper]


def test_tune_says_when_the_tuned_gains_still_do_not_fly(tmp_path):
    """A lower objective is not a flight that works: the table shows each flight's
    status, and a warning says so when the tuned gains crash (the paper's gains on OS4,
    two evaluations of the pull gains, crash in the transport)."""
    out = tmp_path / "g.toml"
    r = _invoke(
        "--start", "paper", "--phase", "pull", "--max-evals", "2", "--out", str(out), "--quiet"
    )
    assert r.exit_code == 0, r.output
    row = [line for line in r.stdout.splitlines() if "status" in line]
    assert row and row[0].split().count("crashed") == 2, r.stdout
    assert "warning: the tuned gains do not fly the mission (crashed at t = " in r.stderr
    assert "r_Q" not in r.stderr  # the where, not the state vectors
    r = _invoke(
        "--start", "os4-motor-aware", "--phase", "pull", "--max-evals", "2",
        "--out", str(out), "--quiet",
    )  # fmt: skip
    assert r.exit_code == 0 and "warning" not in r.stderr, r.output


@pytest.mark.slow
def test_margin_constraints_enter_the_objective_as_their_shortfall():
    """tune(margins=...): each evaluation pays MARGIN_WEIGHT times the relative shortfall
    of the stage's loop under the bounds (slungload margins at the slack hover for the
    pull), on top of the flight's objective; the gain file's command repeats them."""
    from slungload.tuning import MARGIN_WEIGHT, MarginConstraints, margin_shortfall, repeat_command

    m = default_mission().with_updates({"pull.duration": 2.0, "transport.duration": 1.0})
    c = MarginConstraints(min_phase_margin_deg=80.0, min_damping=0.9)
    plain = tune(m, "design", "pull", max_evals=1)
    held = tune(m, "design", "pull", max_evals=1, margins=c)
    short = margin_shortfall(m, "design", "pull", c)
    assert short > 0.1  # the paper's pull gains: phase margins 35-75 deg, damping 0.32
    assert held.value == pytest.approx(plain.value + MARGIN_WEIGHT * short, rel=1e-9)
    cmd = repeat_command(held, None, None)
    assert "--min-phase-margin 80" in cmd and "--min-damping 0.9" in cmd
    with pytest.raises(ValueError, match="margins.min_damping: must be a number >= 0"):
        MarginConstraints(min_damping=-1.0)


def test_the_transport_table_of_a_state_feedback_set_is_not_searched(tmp_path, short_mission):
    """os4-state-feedback flies its taut transport by [gains.motor] state_feedback (MA7),
    not by the [gains.transport] table the search moves: tuning that table would spend
    its budget on gains nobody flies. ``--phase both`` is refused before any flight,
    naming the ways out (``--phase transport`` refines the gain itself); the library's
    table search raises. The refinement refuses what it cannot do, naming the option."""
    from slungload.tuning import tune

    out = tmp_path / "g.toml"
    r = _invoke("--model", "os4", "--phase", "both", "--out", str(out), "--quiet")
    assert r.exit_code == 2, r.output
    assert "--phase transport" in r.output and "state_feedback" in r.output
    assert "--start os4-motor-aware" in r.output
    for args, field in (
        (("--model", "design"), "--model"),
        (("--model", "os4", "--robust", "2"), "--robust"),
        (("--model", "os4", "--max-evals", "501"), "--max-evals"),
    ):
        r = _invoke(*args, "--start", "os4-state-feedback", "--phase", "transport", "--out",
                    str(out), "--quiet")  # fmt: skip
        assert r.exit_code == 2 and field in r.output, r.output
    from slungload.config import mission_to_toml

    delayed = tmp_path / "delayed.toml"
    delayed.write_text(
        mission_to_toml(default_mission("os4").with_updates({"sensors.delay": 0.002}))
    )
    r = _invoke("--mission", str(delayed), "--phase", "transport", "--out", str(out), "--quiet")
    assert r.exit_code == 2 and "sensors.delay" in r.output, r.output
    assert not out.exists()
    g = load_gain_set("os4-state-feedback")
    with pytest.raises(ValueError, match="phase: these gains fly the taut transport"):
        tune(short_mission, "os4", "both", g, max_evals=1)


@pytest.mark.slow
def test_tune_refines_a_state_feedback_gain_on_the_missions_loops(tmp_path) -> None:
    """``--phase transport`` on a set flying MA7 refines ``K`` (tuning.state_feedback): the
    set written keeps ``K``'s zeros and moves each entry within its bounds, its
    requirements are those the margins' own tools measure on the written gain, and both
    gains are flown and reported."""
    from slungload.analysis.robust_feedback import LoopCase
    from slungload.controllers.state_feedback import COORDS
    from slungload.tuning.state_feedback import (
        INNER_BOUNDS,
        OUTER_BOUNDS,
        loop_mission,
        refine_state_feedback,
    )

    out = tmp_path / "sf.toml"
    r = _invoke("--model", "os4", "--phase", "transport", "--max-evals", "2", "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "flown with the start gain: ok" in r.output and "flown with the refined gain" in r.output
    K0 = np.array(load_gain_set("os4-state-feedback").motor.state_feedback)
    K = np.array(load_gain_set(str(out)).motor.state_feedback)
    assert K.shape == K0.shape and not np.array_equal(K, K0)
    assert np.all(K[K0 == 0.0] == 0.0)
    theta = K[K0 != 0.0] / K0[K0 != 0.0] - 1.0
    assert theta.min() >= INNER_BOUNDS[0] - 1e-9 and theta.max() <= INNER_BOUNDS[1] + 1e-9
    assert OUTER_BOUNDS[0] >= INNER_BOUNDS[0]
    # the library's result, and its requirement measured again on the written gain
    m = default_mission("os4")
    res = refine_state_feedback(m, load_gain_set("os4-state-feedback"), max_iter=2)
    np.testing.assert_allclose(res.K, K, rtol=1e-12)
    from slungload.analysis.margins import linearise

    lin = linearise(loop_mission(m, res.gains, "momentum", 1.0), "os4", "taut-hover")
    labels, v, _ = LoopCase("momentum/x1/taut-hover", lin, COORDS).requirements(K)
    got = dict(zip(labels, v, strict=True))
    key = "momentum/x1/taut-hover pm thrust"
    assert got[key] == pytest.approx(res.result[key], rel=1e-9)
