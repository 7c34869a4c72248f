"""Built-in gain sets and what the shipped OS4 set achieves (measured, not promised)."""

from __future__ import annotations

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.config import MissionError
from slungload.gainsets import (
    BUILTIN,
    DEFAULT_FOR_MODEL,
    gain_set_names,
    load_gain_set,
    with_gains,
)


def test_every_builtin_set_loads_and_paper_is_tables_1_and_2():
    for name in BUILTIN:
        load_gain_set(name)
    g = load_gain_set("paper")
    assert g.pull.k_p == 40 and g.transport.k_psi_R == 28.1 and g.table_values == "K"
    assert DEFAULT_FOR_MODEL["os4"] == "os4-state-feedback"
    with pytest.raises(MissionError, match="gain set .nope.: neither a built-in set"):
        load_gain_set("nope")


def test_shipped_os4_set_beats_the_published_gains_on_os4():
    # os4-tuned was tuned on [S1]'s rotor inflow, and is measured there
    m = default_mission().with_updates({"os4.inflow": "s1"})
    tuned = fly(with_gains(m, load_gain_set("os4-tuned")), model="os4").metrics()
    paper_run = fly(with_gains(m, load_gain_set("paper")), model="os4")
    paper = paper_run.metrics()
    assert tuned["status"] == "ok"
    # both of the paper's bounds hold (measured 22.5 mm and 99 mm, docs/reproduction.md)
    assert tuned["transport"]["max_load_error_m"] < 0.25
    assert tuned["pull"]["max_quad_error_m"] < 0.04
    # the published gains lose the vehicle: 0.84 m pull error, then it hits the ground
    # (the transport begins early, at the jerk, and lasts less than a second)
    assert paper_run.status == "crashed" and paper_run.t_final < m.pull.duration
    assert tuned["pull"]["max_quad_error_m"] < 0.1 * paper["pull"]["max_quad_error_m"]
    # rotors never sit at their limits for more than a moment
    assert tuned["pull"]["longest_time_at_rotor_limit_s"] <= 0.05
    assert tuned["transport"]["longest_time_at_rotor_limit_s"] <= 0.05


def test_integral_action_on_the_shipped_set_brings_the_final_error_under_a_centimetre():
    m = default_mission().with_updates({"os4.inflow": "s1"})  # tuned on [S1]'s inflow
    r = fly(with_gains(m, load_gain_set("os4-tuned-integral")), model="os4")
    mt = r.metrics()
    assert mt["gains"]["transport"]["k_i"] == 15.0
    assert mt["transport"]["final_load_error_m"] < 0.01
    assert mt["transport"]["max_load_error_m"] < 0.05
    assert mt["transport"]["longest_time_at_rotor_limit_s"] <= 0.05


@pytest.mark.slow
def test_robust_set_survives_more_unseen_plants_and_meets_the_papers_bounds():
    """os4-robust was tuned on runs of the studies seeded 0, 1 and 2; on runs 0..19 of the
    study seeded 2026, which it never saw, it ends ok in 18 (os4-tuned-integral: 4) and
    meets the success rule in 13 (3), measured; on the nominal mission it meets both of
    the paper's bounds (its last round held them, tune --nominal-bounds). All on [S1]'s
    rotor inflow, which it was tuned on."""
    from slungload.study.montecarlo import run_one

    m = default_mission().with_updates({"os4.inflow": "s1"})
    ok, success = {}, {}
    for name in ("os4-tuned-integral", "os4-robust"):
        mg = with_gains(m, load_gain_set(name))
        rows = [run_one(mg, "os4", 2026, i) for i in range(20)]
        ok[name] = sum(r["status"] == "ok" for r in rows)
        success[name] = sum(r["success"] for r in rows)
    assert ok["os4-robust"] >= ok["os4-tuned-integral"] + 10, ok
    assert success["os4-robust"] >= success["os4-tuned-integral"] + 8, success
    nominal = fly(with_gains(m, load_gain_set("os4-robust")), model="os4").metrics()
    assert nominal["status"] == "ok"
    assert nominal["pull"]["max_quad_error_m"] < 0.04  # the paper's bounds
    assert nominal["transport"]["max_load_error_m"] < 0.25
    assert nominal["transport"]["final_load_error_m"] < 0.01


def test_an_unknown_gain_set_is_named_without_the_command_lines_wording():
    """From Python the error names the set and the choices; the commands add their own
    option (it said '--gains:' to a Python caller)."""
    import pytest

    from slungload.config import MissionError
    from slungload.gainsets import gain_set_names, load_gain_set

    with pytest.raises(MissionError) as e:
        load_gain_set("os4-tunedd")
    msg = str(e.value)
    assert msg.startswith("gain set 'os4-tunedd': neither a built-in set (") and "--" not in msg
    assert all(name in msg for name in gain_set_names())


@pytest.mark.slow
def test_the_motor_aware_set_flies_the_papers_mission_on_the_physical_os4():
    """The default on OS4 (os4-motor-aware, the motor-aware controller, the momentum
    inflow): issue 16's bounds on the nominal mission, pull <= 10 mm, transport <= 30 mm,
    final <= 5 mm; one slack->taut jerk and one lift-off (no landing); no rotor command at
    a limit; and once it hovers at the target it holds still (psi_R < 1e-4 over the last
    5 s of a 10 s hold; the sets tuned before circled at 4.5 deg of tilt). It also flies
    [S1]'s inflow, which it was not tuned on."""
    m = with_gains(default_mission(), load_gain_set("os4-motor-aware"))
    assert m.controller.name == "motor-aware" and m.os4.inflow == "momentum"
    r = fly(m, model="os4")
    mt = r.metrics(conditions=False)
    assert r.ok
    assert mt["pull"]["max_quad_error_m"] < 0.010
    assert mt["transport"]["max_load_error_m"] < 0.030
    assert mt["transport"]["final_load_error_m"] < 0.005
    assert mt["pull"]["longest_time_at_rotor_limit_s"] == 0.0
    assert mt["transport"]["longest_time_at_rotor_limit_s"] == 0.0
    kinds = [e.kind for e in r.events]
    assert kinds.count("taut") == 1 and kinds.count("liftoff") == 1
    assert "landing" not in kinds and "slack" not in kinds
    held = fly(m.with_updates({"transport.hold": 10.0}), model="os4")
    ts = held.timeseries()
    late = ts["t"] > ts["t"][-1] - 5.0
    assert held.ok and np.nanmax(ts["psi_R"][late]) < 1e-4
    assert fly(m.with_updates({"os4.inflow": "s1"}), model="os4").ok


def test_default_mission_for_a_model_is_what_run_flies():
    """`default_mission("os4")` carries the gains `slungload run` takes on OS4 and the
    model, so `fly()` with no model flies OS4 as the command does (it used to fly the
    paper's gains, which crash there); without a model it is the paper's mission."""
    m = default_mission("os4")
    assert (m.flight.model, m.flight.gain_set) == ("os4", DEFAULT_FOR_MODEL["os4"])
    assert m.controller.name == "motor-aware"
    ref = with_gains(default_mission(), load_gain_set(DEFAULT_FOR_MODEL["os4"]))
    assert m.gains == ref.gains and m.controller == ref.controller
    stop = {"integration.stop_time": 3.0}
    a = fly(m.with_updates(stop))
    b = fly(ref.with_updates(stop), model="os4")
    assert a.model == "os4" and np.array_equal(a.log, b.log, equal_nan=True)
    d = default_mission("design")
    assert d.gains == default_mission().gains and fly(d.with_updates(stop)).model == "design"
    assert fly(default_mission().with_updates(stop)).model == "design"
    with pytest.raises(ValueError, match="model: must be one of design, slow, os4"):
        default_mission("moon")


def test_the_force_observer_holds_s1s_rotors_better():
    """The default set with its vertical force observer (MA6) against the same set
    without it, on [S1]'s rotor inflow, which loses three times the thrust in a climb:
    both fly, the observer's load errors are the smaller (measured transport 33 against
    52 mm, final 5.0 against 11.2 mm)."""
    m = with_gains(default_mission().with_updates({"os4.inflow": "s1"}),
                   load_gain_set("os4-motor-aware"))  # fmt: skip
    assert m.gains.motor.force_observer > 0.0
    on = fly(m, model="os4").metrics()
    off = fly(m.with_updates({"gains.motor.force_observer": 0.0}), model="os4").metrics()
    assert on["status"] == off["status"] == "ok"
    assert on["transport"]["max_load_error_m"] < 0.85 * off["transport"]["max_load_error_m"]
    assert on["transport"]["final_load_error_m"] < 0.6 * off["transport"]["final_load_error_m"]


def test_a_renamed_set_loads_what_it_became_with_a_warning():
    """``os4-motor-aware-inflow`` (MA6 on) became part of ``os4-motor-aware``: the old
    name still loads, the new set, and says so."""
    with pytest.warns(FutureWarning, match="'os4-motor-aware-inflow' is now 'os4-motor-aware'"):
        g = load_gain_set("os4-motor-aware-inflow")
    assert g == load_gain_set("os4-motor-aware")
    assert "os4-motor-aware-inflow" not in gain_set_names()
