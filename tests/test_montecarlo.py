"""Monte Carlo studies: sampling, reproducibility, resume, tables, the Dask backend."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from slungload import default_mission
from slungload.config import Distribution, MissionError
from slungload.study.montecarlo import (
    COLUMNS,
    Study,
    StudyMismatch,
    read_checkpoint,
    run_one,
    run_study,
    sample_inputs,
    summarise,
    write_tables,
)

N = 6


@pytest.fixture(scope="module")
def mission():
    """A short mission whose sampled winds range from calm to gales (loguniform), on an
    airframe with a large drag area: some runs succeed, some diverge (limit 5 m)."""
    return default_mission().with_updates(
        {
            "pull.duration": 2.0,
            "transport.duration": 3.0,
            "transport.target": [0.0, 0.0, 1.5],
            "load.position": [0.0, 0.0, 0.0],
            "integration.divergence_limit": 5.0,
            "montecarlo.wind_speed.kind": "loguniform",
            "montecarlo.wind_speed.low": 0.001,
            "montecarlo.wind_speed.high": 30.0,
            "montecarlo.gust_wind_speed.high": 0.5,
            "montecarlo.airframe_drag_area.value": 0.3,
            "montecarlo.sensor_delay.high": 0.0,
            "montecarlo.noise_position.value": 0.0,
            "montecarlo.noise_velocity.value": 0.0,
            "montecarlo.noise_attitude.value": 0.0,
            "montecarlo.noise_rate.value": 0.0,
            "montecarlo.load_position_error.std": 0.0,
        }
    )


@pytest.fixture(scope="module")
def study(mission):
    return Study(mission=mission, model="design", seed=11, gain_set="paper")


@pytest.fixture(scope="module")
def full(study, tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    rows, info = run_study(study, N, out, jobs=2)
    return rows, info, out


def _strip(rows):
    return [json.loads(json.dumps(r)) for r in rows]


def test_distributions_draw_what_they_say():
    rng = np.random.default_rng(0)
    u = [Distribution(kind="uniform", low=2.0, high=3.0).sample(rng) for _ in range(4000)]
    assert 2.0 <= min(u) and max(u) <= 3.0 and abs(np.mean(u) - 2.5) < 0.02
    lu = [Distribution(kind="loguniform", low=0.1, high=10.0).sample(rng) for _ in range(4000)]
    assert abs(np.mean(np.log10(lu))) < 0.05 and 0.1 <= min(lu) and max(lu) <= 10.0
    nm = [Distribution(kind="normal", mean=1.0, std=0.5).sample(rng) for _ in range(4000)]
    assert abs(np.mean(nm) - 1.0) < 0.03 and abs(np.std(nm) - 0.5) < 0.03
    assert Distribution(kind="fixed", value=4.0).sample(rng) == 4.0
    with pytest.raises(MissionError, match="montecarlo.wind_speed.high: must be >= low"):
        default_mission().with_updates({"montecarlo.wind_speed.high": -1.0})


def test_each_quantity_keeps_its_draws_when_another_distribution_changes(mission):
    a = sample_inputs(mission, 3, 5)
    b = sample_inputs(mission.with_updates({"montecarlo.load_mass_factor.kind": "fixed"}), 3, 5)
    assert b["load_mass"] == mission.load.mass * 0.0  # fixed at its value (0 here)
    for k in a:
        if k != "load_mass":
            assert a[k] == b[k], k
    assert sample_inputs(mission, 3, 6) != a


def test_the_study_has_successes_and_divergences_reported_per_row(full):
    rows, info, _ = full
    statuses = {r["status"] for r in rows}
    assert "diverged" in statuses and any(r["success"] for r in rows)
    for r in rows:
        assert r["status"] == "ok" or r["failure"].startswith(r["status"])
    assert [r["index"] for r in rows] == list(range(N))
    assert info["flown_now"] == N and info["resumed"] == 0


def test_rows_equal_single_runs_and_the_same_seed_gives_the_same_rows(full, study, tmp_path):
    rows, _, _ = full
    single = _strip([run_one(study.mission, "design", study.seed, i) for i in (0, 3)])
    assert single == [rows[0], rows[3]]
    again, _ = run_study(study, N, tmp_path / "again", jobs=1)
    assert again == rows
    other = Study(mission=study.mission, model="design", seed=12, gain_set="paper")
    assert run_one(other.mission, "design", 12, 0)["wind_speed"] != rows[0]["wind_speed"]


def test_resume_skips_finished_runs_and_gives_the_same_table(full, study, tmp_path):
    rows, _, _ = full
    out = tmp_path / "resumed"
    first, info1 = run_study(study, 2, out, jobs=2)
    assert info1["flown_now"] == 2
    # an interruption mid-write leaves a torn last line: that run is flown again
    with (out / "runs.jsonl").open("a") as f:
        f.write('{"index": 2, "seed": 1')
    flown = []
    rest, info2 = run_study(study, N, out, jobs=2, progress=lambda d, n: flown.append(d))
    assert info2 == {**info2, "flown_now": N - 2, "resumed": 2}
    assert rest == rows
    assert sorted(read_checkpoint(out / "runs.jsonl")) == list(range(N))
    again, info3 = run_study(study, N, out)
    assert info3["flown_now"] == 0 and again == rows


def test_a_different_study_in_the_same_directory_is_refused(full, study):
    _, _, out = full
    other = Study(mission=study.mission, model="design", seed=99, gain_set="paper")
    with pytest.raises(StudyMismatch, match="seed differs"):
        run_study(other, N, out)


def test_without_pyarrow_only_the_csv_is_written_and_an_old_parquet_goes(
    full, tmp_path, monkeypatch
):
    import slungload.study.summary as mc_summary

    rows, _, _ = full
    (tmp_path / "runs.parquet").write_bytes(b"an older study's")
    monkeypatch.setattr(mc_summary, "parquet_available", lambda: False)
    assert [p.name for p in write_tables(rows, tmp_path)] == ["runs.csv"]
    assert not (tmp_path / "runs.parquet").exists() and (tmp_path / "runs.csv").exists()
    monkeypatch.undo()
    assert mc_summary.parquet_available()  # the test extra installs it
    assert [p.name for p in write_tables(rows, tmp_path)] == ["runs.parquet", "runs.csv"]


def test_parquet_and_csv_hold_the_rows(full, tmp_path):
    import csv

    import pyarrow.parquet as pq

    rows, _, _ = full
    write_tables(rows, tmp_path)
    t = pq.read_table(tmp_path / "runs.parquet").to_pylist()
    assert t == [{c: r.get(c) for c in COLUMNS} for r in rows]
    with (tmp_path / "runs.csv").open() as f:
        csv_rows = list(csv.DictReader(f))
    assert [int(r["index"]) for r in csv_rows] == list(range(N))
    for a, b in zip(csv_rows, rows, strict=True):
        fe = b["transport_final_load_error_m"]
        assert (a["transport_final_load_error_m"] == "") == (fe is None)
        if fe is not None:
            assert float(a["transport_final_load_error_m"]) == fe


def test_summary_counts_and_interval(full, study):
    rows, _, _ = full
    s = summarise(rows, study)
    k = sum(r["success"] for r in rows)
    assert s["successes"] == k and s["runs"] == N
    lo, hi = s["success_rate_ci95"]
    assert lo <= k / N <= hi and 0.0 <= lo < hi <= 1.0
    assert sum(s["statuses"].values()) == N
    fe = [r["transport_final_load_error_m"] for r in rows if r["transport_final_load_error_m"]]
    assert s["errors_m"]["transport_final_load_error_m"]["max"] == max(fe)
    # the wind is what breaks this study: it ranks first, failures in the top quarter
    sens = s["sensitivity"]
    assert sens["wind_speed"]["spearman_vs_final_error"] > 0.5
    assert not rows[s["worst_runs"][0]]["success"]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_rows(full, study, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    rows, _, _ = full
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        drows, info = run_study(
            study, N, tmp_path / "dask", backend="dask", scheduler=cluster.scheduler_address
        )
    assert info["flown_now"] == N
    assert drows == rows


def test_cli_writes_everything_and_refuses_bad_input(tmp_path, mission):
    from slungload.cli import app
    from slungload.config import mission_to_toml

    f = tmp_path / "m.toml"
    f.write_text(mission_to_toml(mission))
    runner = CliRunner()
    out = tmp_path / "mc"
    args = ["montecarlo", "--mission", str(f), "--model", "design", "--n", "3", "--quiet"]
    r = runner.invoke(app, [*args, "--out", str(out), "--seed", "4"])
    assert r.exit_code == 0, r.output
    for name in ("runs.parquet", "runs.csv", "summary.json", "summary.md", "study.json"):
        assert (out / name).is_file(), name
    assert (out / "figures" / "error_histograms.png").stat().st_size > 0
    assert (out / "figures" / "worst_runs.png").stat().st_size > 0
    s = json.loads((out / "summary.json").read_text())
    assert s["runs"] == 3 and s["seed"] == 4
    # summary.md's table is in mm, its rows named as such (they were the JSON keys in m)
    md = (out / "summary.md").read_text()
    p50 = s["errors_m"]["transport_final_load_error_m"]["p50"]
    assert f"| transport: final load error | 3 | {1e3 * p50:.3g} |" in md
    assert "_m |" not in md
    for bad, msg in (
        (["--n", "0"], "--n: must be 1 .. 1,000,000 (got 0)"),
        (["--n", "10000000000"], "--n: must be 1 .. 1,000,000 (got 10000000000)"),
        (["--seed", "-1"], "--seed: must be 0 .. 9223372036854775807"),
        (["--seed", "12345678901234567890123"], "--seed: must be 0 .. 9223372036854775807"),
        (["--backend", "spark"], "--backend: must be local or dask"),
        (["--backend", "dask"], "--scheduler"),
        (["--seed", "5"], "holds another study"),
    ):
        before = sorted(p.name for p in out.iterdir())
        r = runner.invoke(app, [*args, "--out", str(out), *bad])
        assert r.exit_code == 2 and msg in r.output, (bad, r.output)
        assert sorted(p.name for p in out.iterdir()) == before
    fresh = tmp_path / "never"
    r = runner.invoke(app, [*args, "--out", str(fresh), "--n", "-3"])
    assert r.exit_code == 2 and not fresh.exists()


def test_feeds_say_which_inputs_each_distribution_sets(mission):
    from slungload.study.montecarlo import FEEDS, sample_inputs

    base = sample_inputs(mission, 7, 3)
    for name, (keys, value, _) in FEEDS.items():
        fixed = mission.with_updates({f"montecarlo.{name}": {"kind": "fixed", "value": 0.37}})
        got = sample_inputs(fixed, 7, 3)
        changed = {k for k in got if got[k] != base[k]}
        if name.startswith("fault_"):  # drawn always, used only when a fault occurs
            assert changed <= set(keys), (name, changed)
            continue
        assert changed == set(keys), (name, changed)
        assert all(got[k] == value(mission, 0.37) for k in keys), name
    # the neutral values leave the nominal mission as it is (the steady wind aside, which
    # the study always sets: its neutral speed is 0)
    from slungload.study.montecarlo import run_missions

    inputs = dict(base, fault_rotor=0)
    for keys, value, neutral in FEEDS.values():
        inputs.update({k: value(mission, neutral(mission)) for k in keys})
    flown, plant = run_missions(mission, inputs)
    assert flown.sensors.model_copy(update={"seed": 0}) == mission.sensors.model_copy(
        update={"seed": 0}
    )
    for a, b in ((plant, mission), (flown, mission)):
        assert a.load == b.load and a.cable == b.cable and a.os4 == b.os4
        assert a.quadrotor == b.quadrotor and a.motor_fault.rotor == 0
        assert a.wind.gust_wind_speed == b.wind.gust_wind_speed
    assert plant.wind.steady == (0.0, 0.0, 0.0)


def test_a_distribution_that_reaches_invalid_missions_is_refused_before_flying(tmp_path):
    from slungload.cli import app
    from slungload.config import mission_to_toml
    from slungload.study.montecarlo import support_error

    m = default_mission()
    assert support_error(m) is None  # the default uncertainties are all valid
    bad = {
        "cable_length_factor": {"kind": "fixed", "value": -1.0},
        "load_mass_factor": {"kind": "uniform", "low": -0.5, "high": 1.0},
        "sensor_delay": {"kind": "uniform", "low": -0.1, "high": 0.0},
    }
    for name, dist in bad.items():
        msg = support_error(m.with_updates({f"montecarlo.{name}": dist}))
        assert msg is not None and msg.startswith(f"montecarlo.{name}: "), msg
    # a fault's loss is checked only where faults can happen
    over = {"montecarlo.fault_thrust_loss": {"kind": "uniform", "low": 0.1, "high": 1.5}}
    assert support_error(m.with_updates(over)) is None
    over["montecarlo.fault_probability"] = 0.5
    assert support_error(m.with_updates(over)).startswith("montecarlo.fault_thrust_loss: ")
    f = tmp_path / "m.toml"
    bad_m = m.with_updates({"montecarlo.cable_length_factor": bad["cable_length_factor"]})
    f.write_text(mission_to_toml(bad_m))
    out = tmp_path / "mc"
    r = CliRunner().invoke(app, ["montecarlo", "--mission", str(f), "--n", "2", "--out", str(out)])
    assert r.exit_code == 2 and "montecarlo.cable_length_factor" in r.stderr, r.output
    assert not out.exists()


def test_a_bad_scheduler_or_study_record_is_refused_before_anything_is_written(tmp_path):
    pytest.importorskip("dask.distributed")
    from slungload.cli import app
    from slungload.study.montecarlo import SchedulerUnreachable, connect

    runner = CliRunner()
    out = tmp_path / "mc"
    args = ["montecarlo", "--n", "1", "--backend", "dask", "--out", str(out)]
    r = runner.invoke(app, [*args, "--scheduler", "not-an-address"])
    assert r.exit_code == 2 and r.stderr.startswith("error: --scheduler: "), r.output
    assert not out.exists()
    # nobody listens on port 1: refused after the timeout, still before any file
    with pytest.raises(SchedulerUnreachable, match="no Dask scheduler answers"):
        connect("tcp://127.0.0.1:1", timeout_s=0.5)
    out.mkdir()
    (out / "study.json").write_text("{ torn")
    r = runner.invoke(app, ["montecarlo", "--n", "1", "--out", str(out)])
    assert r.exit_code == 2 and "cannot be read as a study record" in r.stderr, r.output
    assert sorted(p.name for p in out.iterdir()) == ["study.json"]


def test_a_corrupt_line_in_the_checkpoint_loses_only_its_own_run(tmp_path):
    f = tmp_path / "runs.jsonl"
    rows = [json.dumps({"index": i, "status": "ok"}) for i in range(4)]
    rows[1] = '{"index": 1, "sta'  # a whole line, but not a row
    f.write_text("\n".join(rows) + "\n" + '{"index": 9')  # and a torn last line
    assert sorted(read_checkpoint(f)) == [0, 2, 3]


def test_run_study_refuses_zero_jobs_before_making_its_directory(study, tmp_path):
    out = tmp_path / "never"
    for jobs in (0, -2, 1.5):
        with pytest.raises(ValueError, match="jobs: must be an int >= 1 or None"):
            run_study(study, 1, out, jobs=jobs)
    assert not out.exists()


def test_error_histograms_use_a_log_axis_only_over_more_than_a_decade():
    import numpy as np

    from slungload.analysis.study_figures import histogram_bins

    bins, scale = histogram_bins(np.array([125.0, 125.3, 125.5]))  # the walkthrough's case
    assert scale == "linear" and bins[0] == 125.0 and bins[-1] == 125.5
    bins, scale = histogram_bins(np.array([1.0, 3.0, 40.0]))
    assert scale == "log" and np.allclose(np.diff(np.log(bins)), np.log(bins[1] / bins[0]))
    assert bins[0] == 1.0 and bins[-1] > 40.0  # the largest value falls in the last bin
    assert histogram_bins(np.array([2.0, 2.0])) == (10, "linear")


def test_a_study_from_python_is_checked_before_any_file(tmp_path):
    """From Python, bad arguments failed deep inside (str out: AttributeError), or after
    study.json was written (a bad model), or in a worker thread (a negative seed)."""
    from slungload import default_mission
    from slungload.study.montecarlo import Study, run_study

    m = default_mission().with_updates({"integration.stop_time": 0.05})
    for kw, err, msg in (
        ({"model": "bogus"}, ValueError, "model: must be one of"),
        ({"seed": -1}, ValueError, "seed: must be a whole number >= 0"),
        ({"seed": 1.5}, ValueError, "seed: must be a whole number >= 0"),
        ({"mission": {}}, TypeError, "mission: must be a slungload Mission"),
    ):
        args = {"mission": m, "model": "design", "seed": 0, **kw}
        with pytest.raises(err, match=msg):
            Study(**args)
    st = Study(mission=m, model="design", seed=0)
    with pytest.raises(ValueError, match="n: must be a whole number >= 1"):
        run_study(st, 2.0, tmp_path / "a")
    rows, info = run_study(st, 2, str(tmp_path / "s"), jobs=1)  # a str path works
    assert [r["index"] for r in rows] == [0, 1] and (tmp_path / "s" / "study.json").is_file()
    assert not (tmp_path / "a").exists()


def test_replay_flies_a_study_run_again_bit_for_bit(full, study):
    """montecarlo.replay(mission, model, seed, index) gives the run of the study's row:
    the same status, events and errors to the last bit (the study's threads and the
    replay's single flight draw the same plant)."""
    from slungload.study.montecarlo import replay

    rows, _, _ = full
    for r in rows[:3]:
        again = replay(study.mission, study.model, study.seed, r["index"])
        mt = again.metrics(conditions=False)
        assert again.status == r["status"]
        assert len(again.events) == r["events"]
        for key in ("max_load_error_m", "final_load_error_m"):
            assert mt["transport"][key] == r[f"transport_{key}"], key
        assert mt["pull"]["max_quad_error_m"] == r["pull_max_quad_error_m"]


def test_the_command_says_when_it_leaves_the_parquet_out(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    import slungload.study.summary as mc_summary
    from slungload.cli import app

    monkeypatch.setattr(mc_summary, "parquet_available", lambda: False)
    r = CliRunner().invoke(
        app, ["montecarlo", "--model", "design", "--n", "2", "--out", str(tmp_path / "s"),
              "--no-figures", "--quiet"],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert 'pyarrow is not installed (pip install "slungload[parquet]")' in r.stdout
    assert "(runs.csv, summary.json, summary.md)" in r.stdout
    assert not (tmp_path / "s" / "runs.parquet").exists()


def test_a_study_whose_threads_would_exceed_the_memory_budget_is_refused(tmp_path):
    """Each worker thread holds one flight: jobs x the flight's memory is checked."""
    from slungload.cli import app
    from slungload.config import default_mission, mission_to_toml

    m = default_mission().with_updates({"transport.hold": 2000.0})  # about 1.9 GB a flight
    f = tmp_path / "long.toml"
    f.write_text(mission_to_toml(m))
    out = tmp_path / "mc"
    args = ["montecarlo", "--mission", str(f), "--model", "design", "--n", "2", "--out"]
    r = CliRunner().invoke(app, [*args, str(out), "--jobs", "4"])
    assert r.exit_code == 2 and "--jobs: 4 flights at a time need about" in r.stderr, r.output
    assert "over integration.memory_budget = 4096 MB" in r.stderr
    assert not out.exists()


def test_every_distribution_of_montecarlo_feeds_one_entry_of_the_table():
    """Each sampled distribution of ``[montecarlo]`` feeds columns of exactly one
    uncertainty of the table (but a team's own, drawn per vehicle by study.team), and
    every column the table fills is a row column: a distribution added to the schema
    without its entry (or the reverse) fails here."""
    from slungload.config import Distribution, MonteCarlo
    from slungload.study.montecarlo import COLUMNS
    from slungload.study.team import TEAM_DISTRIBUTIONS
    from slungload.study.uncertainties import INPUT_KEYS, UNCERTAINTIES

    fed = [f.name for u in UNCERTAINTIES for f in u.feeds]
    assert len(fed) == len(set(fed))
    dists = {k for k, f in MonteCarlo.model_fields.items() if f.annotation is Distribution}
    assert not set(fed) & set(TEAM_DISTRIBUTIONS)  # (a team's own: drawn per vehicle)
    assert set(fed) | set(TEAM_DISTRIBUTIONS) == dists
    cols = [c for u in UNCERTAINTIES for c, _ in u.columns]
    assert len(cols) == len(set(cols)) and tuple(cols) == INPUT_KEYS
    assert set(INPUT_KEYS) <= set(COLUMNS)
    for u in UNCERTAINTIES:
        for f in u.feeds:
            assert set(f.columns) <= {c for c, _ in u.columns}
