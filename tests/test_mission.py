"""The paper's mission end to end on the design model (Sec. 5), and the two integrators."""

from __future__ import annotations

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.analysis.metrics import tracking_errors
from slungload.controllers.conditions import (
    eq28_cable_direction,
    eq41_attitude,
    eq51_load,
    eq51_margin,
)
from slungload.simulation.reference import fly_reference

STATE = ("x_Q", "y_Q", "z_Q", "vx_Q", "vy_Q", "vz_Q", "x_L", "y_L", "z_L", "vx_L", "vy_L", "vz_L")


def test_paper_mission_cable_goes_taut_once_near_the_end_of_the_pull(paper_flight, paper_mission):
    assert paper_flight.ok
    taut = [e for e in paper_flight.events if e.kind == "taut"]
    assert len(taut) == 1
    assert abs(taut[0].t - paper_mission.pull.duration) < 0.5
    assert paper_flight.t_switch == pytest.approx(taut[0].t)
    # with (almost) perfect tracking the jerk is gentle
    assert taut[0].speed_along_cable < 1e-3
    assert not [e for e in paper_flight.events if e.kind == "slack"]


def test_paper_mission_reaches_the_target_on_time_without_nan(paper_flight, paper_mission):
    ts = paper_flight.timeseries()
    for k in STATE:
        assert np.isfinite(ts[k]).all(), k
    final = np.array([ts["x_L"][-1], ts["y_L"][-1], ts["z_L"][-1]])
    assert np.linalg.norm(final - paper_mission.transport.target) < 0.01
    assert ts["t"][-1] == pytest.approx(paper_flight.t_switch + paper_mission.transport.duration)
    m = paper_flight.metrics()
    assert m["transport"]["final_load_error_m"] < 0.01
    assert m["transport"]["arrived_on_time"]


def test_tracking_errors_stay_below_a_millimetre_started_on_the_reference(paper_flight):
    ts = paper_flight.timeseries()
    eq, el = tracking_errors(ts)
    pull = ts["phase"] == 0
    tr = ts["phase"] == 1
    assert np.nanmax(eq[pull]) < 1e-3
    assert np.nanmax(el[tr]) < 1e-3
    assert np.nanmax(ts["psi_R"]) < 1e-6
    assert np.nanmax(ts["psi_L"][tr]) < 1e-6


def test_published_gains_and_their_outcome_are_reported(paper_flight):
    m = paper_flight.metrics()
    assert m["gains"]["table_values"] == "K"
    assert m["gains"]["transport"]["k_psi_R"] == pytest.approx(281.0)
    assert m["gains"]["pull"]["k_E_psi_R"] == pytest.approx(4.1)
    for key in ("eq28", "eq41_pull", "eq41_transport", "eq51"):
        assert isinstance(m["conditions"][key]["held"], bool)
    # the paper's Table 2 does not satisfy its own eq. 51 (the report must say so)
    assert m["conditions"]["eq51"]["held"] is False


def test_other_table_reading_flies_too_and_is_recorded(paper_mission):
    r = fly(paper_mission.with_updates({"gains.table_values": "k"}))
    m = r.metrics()
    assert m["gains"]["transport"]["k_psi_R"] == pytest.approx(28.1)
    assert r.ok
    assert m["transport"]["final_load_error_m"] < 0.01


@pytest.mark.slow
def test_fast_and_reference_integrators_agree_over_the_whole_mission(paper_flight, paper_mission):
    ref = fly_reference(paper_mission)
    assert ref.ok
    a, b = paper_flight.timeseries(), ref.timeseries()
    assert len(a["t"]) == len(b["t"])
    assert np.max(np.abs(a["t"] - b["t"])) < 1e-8
    assert [e.kind for e in paper_flight.events] == [e.kind for e in ref.events]
    for ea, eb in zip(paper_flight.events, ref.events, strict=True):
        assert abs(ea.t - eb.t) < 1e-8
    for k in ("x_Q", "y_Q", "z_Q", "x_L", "y_L", "z_L"):
        assert np.max(np.abs(a[k] - b[k])) < 1e-6, k


def test_eq28_and_eq41_are_the_printed_inequalities():
    assert eq28_cable_direction(1.0, 1.0, 1.0).held  # 1 > 0.5
    assert not eq28_cable_direction(0.4, 1.0, 1.0).held  # 0.4 < 0.5
    r = eq41_attitude(2.6, 2.0, 0.5, "pull")
    assert r.rhs == pytest.approx(0.5 * 4 / 1.5) and r.held
    assert not eq41_attitude(1.0, 2.0, 1.9, "pull").held


def test_eq51_holds_for_strong_inner_gains_and_not_for_table2():
    assert not eq51_load(10, 6, 0.75, 1.0, 3.6, 9.9).held
    strong = eq51_load(10, 6, 200.0, 10.0, 2000.0, 9.9)
    assert strong.held
    # the margin is monotone in the inner-loop gains
    assert eq51_margin(0.5, 10, 6, 100, 10, 1000, 9.9) > eq51_margin(0.5, 10, 6, 1, 1, 1, 9.9)
    # a gain near the float range is an answer, not an OverflowError (k_d² would overflow)
    assert not eq51_load(10, 1e308, 0.75, 1.0, 3.6, 9.9).held


def test_pull_path_is_solved_once_per_start_end_and_duration_and_shared_read_only():
    # missions that differ elsewhere (a batch over load masses) share one solved path;
    # sharing is safe because its arrays are read-only, and pack hands the kernel a copy
    from slungload.simulation.mission import pack, pull_path
    from slungload.trajectories import MinDerivativePath

    m = default_mission()
    path = pull_path(m)
    assert pull_path(m.with_updates({"load.mass": 0.31})) is path
    with pytest.raises(ValueError):
        path.coefficients[0, 0] = 1.0
    end = np.asarray(m.load.position, float) + np.array([0.0, 0.0, m.cable.length])
    fresh = MinDerivativePath(
        start=np.asarray(m.quadrotor.position, float), end=end, order=4, duration=m.pull.duration
    )
    np.testing.assert_array_equal(path.coefficients, fresh.coefficients)
    longer = pull_path(m.with_updates({"cable.length": m.cable.length + 0.1}))
    assert longer is not path
    assert longer.end[2] == pytest.approx(path.end[2] + 0.1)
    a = pack(m, "os4")
    assert a["cpull"].flags.writeable and not np.shares_memory(a["cpull"], path.coefficients)
    np.testing.assert_array_equal(a["cpull"], path.coefficients)


def test_a_failure_report_gives_the_last_finite_state_not_nans():
    import dataclasses

    from slungload.models import layout as ly
    from slungload.simulation import kernel as kn

    r = fly(default_mission().with_updates({"integration.stop_time": 0.2}))
    log = r.log.copy()
    log[-1, kn.L_X : kn.L_X + ly.NX] = np.nan  # as a state that has blown up
    bad = dataclasses.replace(r, status="diverged", log=log)
    report = bad.failure_report()
    t_prev = log[-2, kn.L_T]
    assert f"the last finite one (t = {t_prev:.6f} s)" in report, report
    assert "nan" not in report
    rq = np.array2string(log[-2, kn.L_X + ly.RQ : kn.L_X + ly.RQ + 3], precision=4)
    assert f"r_Q = {rq}" in report
    # a finite last state is reported as it is
    assert "last finite" not in dataclasses.replace(r, status="crashed").failure_report()
    log[:, kn.L_X : kn.L_X + ly.NX] = np.nan
    assert "never finite" in dataclasses.replace(r, status="diverged", log=log).failure_report()


def test_a_divergence_report_names_the_limit_crossed():
    import dataclasses

    from slungload.models import layout as ly
    from slungload.simulation import kernel as kn

    r = fly(default_mission().with_updates({"integration.stop_time": 0.2}))
    lim = r.mission.integration.divergence_limit
    log = r.log.copy()
    log[-1, kn.L_X + ly.RL + 1] = -2.0 * lim
    report = dataclasses.replace(r, status="diverged", log=log).failure_report()
    assert f"a position left integration.divergence_limit = {lim:g} m" in report, report
    log = r.log.copy()
    log[-1, kn.L_X + ly.OMG + 2] = 2.0 * kn.OMEGA_LIMIT
    report = dataclasses.replace(r, status="diverged", log=log).failure_report()
    assert "a body rate passed 10000 rad/s" in report, report
    assert "passed" not in dataclasses.replace(r, status="crashed", log=log).failure_report()


def test_a_full_log_says_which_table_filled():
    """Issue 18: "log full" named neither the event table nor the log."""
    import dataclasses

    from slungload import default_mission, fly
    from slungload.simulation import kernel as kn

    r = fly(default_mission().with_updates({"integration.stop_time": 0.2}))
    ev = r.events[0]
    full = dataclasses.replace(r, status="log full", events=[ev] * kn.MAX_EVENTS)
    assert f"the event table is full ({kn.MAX_EVENTS} events" in full.failure_report()
    rows = dataclasses.replace(r, status="log full")
    assert f"the log is full ({len(r.log)} rows" in rows.failure_report()
