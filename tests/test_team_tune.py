"""Tuning a team's transport gains (tuning/team.py, ``slungload tune`` on a team file)."""

from __future__ import annotations

import math

import pytest

from slungload.config import mission_from_dict, team_mission
from slungload.tuning.team import BOUNDS, flight_score, tune_team


def _short():
    """The short point-mass team mission (3 s pull, 5 s transport, 2 s hold, 10 ms)."""
    d = team_mission(3, "slow").model_dump(mode="json")
    d["pull"]["duration"] = 3.0
    d["transport"].update(target=[0.5, -0.5, 1.5], duration=5.0, hold=2.0)
    d["integration"]["control_period"] = 0.01
    return mission_from_dict(d)


def test_a_flights_score_is_its_error_plus_a_metre_per_failed_requirement() -> None:
    ok = {"status": "ok", "max_load_error_m": 0.002, "slack_after_liftoff": 0,
          "liftoffs": 1, "landings": 0, "min_vehicle_distance_m": 0.8}  # fmt: skip
    assert flight_score(ok) == 0.002
    for change, extra in (
        ({"status": "chattering"}, 1.0), ({"slack_after_liftoff": 2}, 1.0),
        ({"liftoffs": 3, "landings": 2}, 2.0), ({"min_vehicle_distance_m": 0.4}, 1.0),
        ({"min_vehicle_distance_m": math.nan}, 1.0),
    ):  # fmt: skip
        assert flight_score({**ok, **change}) == pytest.approx(0.002 + extra)
    assert flight_score({**ok, "status": "no-liftoff", "max_load_error_m": math.nan}) == 11.0


def test_tuning_never_scores_worse_than_the_start_and_repeats() -> None:
    """Nelder-Mead from the file's gains on the nominal plant: the start is the first
    point, the best point seen is kept (measured 1.535 -> 1.515 mm in 20 points), the
    gains stay in their bounds, and the same call gives the same result."""
    m = _short()
    a = tune_team(m, "slow", max_evals=8, robust=0)
    assert a.evaluations == 8 == len(a.history) and a.flights == 8
    assert a.history[0] == a.start_score and a.best_score == min(a.history)
    assert a.best_score <= a.start_score < 0.01  # (the nominal flight delivers)
    assert a.start == {k: getattr(m.team, k) for k in BOUNDS}
    for k, (lo, hi) in BOUNDS.items():
        assert lo <= a.best[k] <= hi and getattr(a.mission.team, k) == a.best[k]
    b = tune_team(m, "slow", max_evals=8, robust=0)
    assert (b.best, b.best_score, b.history) == (a.best, a.best_score, a.history)


def test_bad_input_is_refused_naming_the_field() -> None:
    from slungload.config import default_mission

    with pytest.raises(ValueError, match="mission: tune_team needs a"):
        tune_team(default_mission(), "design")
    with pytest.raises(ValueError, match="max_evals: must be 1 .. 10,000"):
        tune_team(_short(), "slow", max_evals=0)
    with pytest.raises(ValueError, match="robust: must be 0 .. 100"):
        tune_team(_short(), "slow", robust=101)


def test_slungload_tune_on_a_team_file_writes_the_tuned_mission(tmp_path) -> None:
    from typer.testing import CliRunner

    from slungload.cli import app
    from slungload.config import load_mission
    from slungload.config.toml import mission_to_toml

    f = tmp_path / "team.toml"
    f.write_text(mission_to_toml(_short()))
    out = tmp_path / "tuned.toml"
    r = CliRunner().invoke(app, ["tune", "--mission", str(f), "--max-evals", "4", "--out",
                                 str(out), "--quiet"])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "team gains (slow" in r.output and "slungload run --mission" in r.output
    m = load_mission(out)
    assert m.quadrotors and all(BOUNDS[k][0] <= getattr(m.team, k) <= BOUNDS[k][1] for k in BOUNDS)
    r = CliRunner().invoke(app, ["tune", "--mission", str(f), "--min-damping", "0.4", "--out",
                                 str(tmp_path / "x.toml")])  # fmt: skip
    assert r.exit_code == 2 and "a team tunes its [team] gains" in r.output
    assert not (tmp_path / "x.toml").exists()
