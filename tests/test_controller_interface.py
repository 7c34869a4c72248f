"""The controller interface, the period-by-period stepper and the baseline controller."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import hanging_state

from slungload import MissionError, default_mission, fly
from slungload.controllers.interface import Command
from slungload.controllers.sreenath import SreenathLeeKumar
from slungload.models import layout as ly
from slungload.simulation import kernel as kn
from slungload.simulation.stepper import Flight, fly_with


@pytest.fixture(autouse=True)
def _code_allowed(monkeypatch):
    """These tests fly controllers of their own by "module:Class": consent given (the
    refusal without it: tests/test_consent.py)."""
    monkeypatch.setenv("SLUNGLOAD_ALLOW_CODE", "1")


@pytest.fixture(scope="module")
def short():
    return default_mission().with_updates(
        {"pull.duration": 3.0, "transport.duration": 3.0, "transport.target": [0.0, -0.5, 1.5]}
    )


class Hover:
    """Does nothing: hover thrust, no torque."""

    def reset(self, mission):
        self.U = mission.quadrotor.mass * mission.environment.gravity

    def command(self, obs):
        return Command(thrust=self.U, torque=np.zeros(3))


def test_the_stepper_flies_the_papers_controller_exactly_as_the_kernel(short):
    f = Flight(short, "design")
    u, diag = np.zeros(ly.NU), np.empty(ly.ND)
    while True:
        kn.controller(f.t, f.measured(), f.flags, f.ctx(), u, diag)
        f.u = u.copy()
        f.log_row(diag.copy())
        if f.done:
            break
        f.step(f.u)
        if f.done:
            break
    stepped, ref = f.result(), fly(short)
    assert [e.kind for e in stepped.events] == [e.kind for e in ref.events]
    np.testing.assert_array_equal(stepped.log, ref.log)


def test_a_controller_that_does_nothing_leaves_the_load_on_the_ground(short):
    r = fly_with(short, Hover(), model="design")
    m = r.metrics(conditions=False)
    assert r.ok and m["load_left_surface"] is False
    assert m["pull"]["t_taut_s"] is None and m["impact"]["t_s"] is None
    ts = r.timeseries()
    np.testing.assert_allclose(ts["z_Q"], short.quadrotor.position[2], atol=1e-9)
    assert (ts["load_on_ground"] == 1).all()
    # the run says where it should have gone: the load stays ~1.6 m from its target
    assert m["transport"]["final_load_error_m"] == pytest.approx(
        np.linalg.norm(np.subtract(short.transport.target, short.load.position)), rel=1e-9
    )


def test_the_baseline_tracks_a_reference_it_starts_on(short):
    m = short.with_updates({"transport.target": [0.8, -0.6, 2.0]})
    x, flags = hanging_state(rL=(0.0, 0.0, 0.5))
    r = fly_with(m, SreenathLeeKumar(), model="design", initial_state=(x, flags))
    tr = r.metrics(conditions=False)["transport"]
    assert r.ok and tr["slack_episodes"] == 0
    assert tr["max_load_error_m"] < 1e-3  # m, along a 1.3 m transport in 3 s
    assert tr["final_load_error_m"] < 1e-4
    # and it really flew: the load went the whole way
    assert np.linalg.norm(r.log[-1, kn.L_X + ly.RL : kn.L_X + ly.RL + 3] - [0.8, -0.6, 2.0]) < 1e-3


@pytest.mark.slow
def test_the_baseline_flies_the_papers_mission_from_the_mission_file(short):
    m = short.with_updates({"controller.name": "sreenath-lee-kumar"})
    r = fly(m)
    assert r.metrics(conditions=False)["controller"] == "sreenath-lee-kumar"
    direct = fly_with(short, SreenathLeeKumar(), model="design")
    np.testing.assert_array_equal(r.log, direct.log)
    assert r.ok and r.metrics(conditions=False)["load_left_surface"]
    with_gain = fly(m.with_updates({"controller.options": {"k_x": 8.0}}))
    assert not np.array_equal(with_gain.log, r.log)


def test_a_controller_named_module_colon_class_is_imported_with_its_options(
    short, tmp_path, monkeypatch
):
    (tmp_path / "my_ctrl.py").write_text(
        "import numpy as np\n"
        "from slungload.controllers.interface import Command\n"
        "class Idle:\n"
        "    def __init__(self, thrust=0.0):\n"
        "        self.thrust = thrust\n"
        "    def command(self, obs):\n"
        "        return Command(thrust=self.thrust, torque=np.zeros(3))\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    m = short.with_updates(
        {"controller.name": "my_ctrl:Idle", "controller.options": {"thrust": 0.0}}
    )
    r = fly(m.with_updates({"integration.stop_time": 0.5}))
    # no thrust: the rotors sit at their lower limit and the quadrotor, which starts on
    # the surface, stays there on its landing gear (not a crash)
    assert r.ok
    ts = r.timeseries()
    assert np.all(ts["quadrotor_on_ground"] == 1) and np.all(ts["z_Q"] == short.surface.height)
    sys.modules.pop("my_ctrl", None)
    for bad, msg in (
        ({"controller.name": "nosuchmodule:X"}, "controller.name: cannot import"),
        (
            {"controller.name": "my_ctrl:Idle", "controller.options": {"nope": 1.0}},
            "controller.options",
        ),
        ({"controller.name": "sreenath-lee-kumar", "controller.options": {"k_zz": 1.0}}, "k_zz"),
        ({"controller.options": {"k_p": 1.0}}, "controller.options"),
    ):
        with pytest.raises(MissionError, match=msg):
            fly(short.with_updates(bad))
    with pytest.raises(MissionError, match="controller.name"):
        short.with_updates({"controller.name": "lqr"})


def test_commands_are_checked():
    with pytest.raises(ValueError, match="either rotor_speeds"):
        Command()
    with pytest.raises(ValueError, match="together"):
        Command(thrust=1.0)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        Command(rotor_speeds=np.ones(3))


def test_a_thrust_cut_crashes_the_quadrotor_the_same_way_on_every_integrator(short):
    from slungload.simulation.packing import initial_state
    from slungload.simulation.reference import fly_reference

    # cut 0.5 m above the surface: it touches down at ~3.1 m/s, over crash_speed
    x0, f0 = initial_state(short)
    h = 0.5
    x0[ly.RQ + 2] = short.surface.height + h
    f0[ly.F_QGROUND] = 0
    fast = fly(short, initial_state=(x0, f0), controller="cut")
    assert fast.status == "crashed"
    # nearly free fall from rest (the rotors' lower limit gives 1 % of the weight)
    t_fall = np.sqrt(2 * h / short.environment.gravity)
    assert t_fall <= fast.t_final <= 1.01 * t_fall
    ref = fly_reference(short.with_updates({"integration.stop_time": 0.2}))
    assert ref.status == "ok"  # (the reference flies the paper's controller: no crash)
    f = Flight(short, "design", initial_state=(x0, f0))
    u = np.zeros(ly.NU)
    u[ly.U_W : ly.U_W + 4] = short.quadrotor.rotor_speed_min
    while not f.done:
        f.step(u)
    assert f.result().status == "crashed" and f.t == pytest.approx(fast.t_final, abs=1e-12)


def test_commands_must_be_finite_numbers():
    for bad, field in (
        ({"rotor_speeds": np.full(4, np.nan)}, "rotor_speeds: must be finite"),
        ({"rotor_speeds": np.array(["a"] * 4)}, "rotor_speeds: must be 4 numbers"),
        ({"thrust": np.inf, "torque": np.zeros(3)}, "thrust: must be finite"),
        ({"thrust": np.ones(3), "torque": np.zeros(3)}, r"thrust: must have shape \(\)"),
        ({"thrust": "6", "torque": np.zeros(3)}, "thrust: must be a number"),
        ({"thrust": 6.0, "torque": [0.0, np.nan, 0.0]}, "torque: must be finite"),
    ):
        with pytest.raises(ValueError, match=f"Command.{field}"):
            Command(**bad)
    Command(thrust=6, torque=[0, 0, 0])  # plain ints and lists are numbers too


class _Blows:
    """Hovers, then returns NaN speeds (or, with ``none``, nothing) after 0.1 s."""

    def __init__(self, none=False):
        self.none = none

    def command(self, obs):
        if obs.t < 0.1:
            return Command(rotor_speeds=np.full(4, 300.0))
        return None if self.none else Command(rotor_speeds=np.full(4, np.nan))


def test_an_invalid_command_stops_the_flight_naming_the_time_and_what_was_wrong(short):
    from slungload.simulation.stepper import ControllerError

    with pytest.raises(
        ControllerError,
        match=r"_Blows.command at t = 0\.100000 s \(pull phase\): "
        r"Command.rotor_speeds: must be finite",
    ):
        fly_with(short, _Blows())
    with pytest.raises(ControllerError, match="returned NoneType, not a Command"):
        fly_with(short, _Blows(none=True))


def test_a_study_records_a_controller_error_as_its_runs_status(short, tmp_path, monkeypatch):
    from slungload.study.montecarlo import run_one

    (tmp_path / "blows_ctrl.py").write_text(
        "from test_controller_interface import _Blows as Blows\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    m = short.with_updates({"controller.name": "blows_ctrl:Blows"})
    row = run_one(m, "design", 0, 0)
    assert row["status"] == "controller error" and not row["success"]
    assert "must be finite" in row["failure"]


def test_initial_states_are_checked_on_both_paths(short):
    slk = short.with_updates({"controller.name": "sreenath-lee-kumar"})
    for m in (short, slk):
        for bad, msg in (
            ((np.zeros(26), np.zeros(4)), "shapes must be"),
            ((np.zeros(3), np.zeros(2)), "shapes must be"),
            ((np.full(ly.NX, np.nan), np.zeros(ly.NF)), "x0 must be finite"),
            ((np.zeros(ly.NX), np.array([0, 2, 0, 0, 0])), "flags0 must be 0 or 1"),
            (np.zeros(3), "must be a pair"),
        ):
            with pytest.raises(ValueError, match=f"initial_state: {msg}"):
                fly(m, initial_state=bad)
    with pytest.raises(ValueError, match="initial_state: shapes must be"):
        Flight(short, "design", initial_state=(np.zeros(26), np.zeros(4)))


def test_the_baselines_gains_and_controller_options_are_checked(short):
    for opts, msg in (
        ({"k_R": -6.0}, "controller.options.k_R: must be > 0"),
        ({"k_xQ": float("nan")}, "controller.options.k_xQ: must be finite"),
    ):
        with pytest.raises(MissionError, match=msg):
            fly(
                short.with_updates(
                    {"controller.name": "sreenath-lee-kumar", "controller.options": opts}
                )
            )
    with pytest.raises(MissionError, match='controller.name: must be "module:Class"'):
        fly(short.with_updates({"controller.name": ":Foo"}))
    with pytest.raises(MissionError, match="is not a class or a function"):
        fly(short.with_updates({"controller.name": "os:sep"}))


def test_fly_and_fly_with_refuse_what_is_not_a_mission(short):
    with pytest.raises(TypeError, match="m: must be a slungload Mission"):
        fly("mission.toml")
    with pytest.raises(TypeError, match="plant: must be a slungload Mission or None"):
        fly(short, plant={})
    with pytest.raises(TypeError, match="plant: must be a slungload Mission"):
        fly_with(short, _Blows(), plant={})


def test_a_directory_is_not_a_mission_or_gain_file(tmp_path):
    from slungload.config import load_gains, load_mission

    with pytest.raises(MissionError, match="is a directory, not a mission file"):
        load_mission(tmp_path)
    with pytest.raises(MissionError, match="is a directory, not a gain file"):
        load_gains(tmp_path)


def test_an_unreadable_gain_file_is_a_one_line_error(tmp_path, monkeypatch):

    from slungload.config import load_gains

    f = tmp_path / "g.toml"
    f.write_text("[gains.pull]\nk_p = 1.0\n")

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    # (chmod does not stop root) the reader opens the file with the built-in open
    import slungload.config.toml

    monkeypatch.setattr(slungload.config.toml, "open", denied, raising=False)
    with pytest.raises(MissionError, match="g.toml: cannot read: Permission denied"):
        load_gains(f)


class Climb:
    """Full thrust straight up: a command no paper law would give, so that a flight
    that secretly flew the paper's laws instead would show."""

    def reset(self, mission):
        self.U = 1.5 * mission.quadrotor.mass * mission.environment.gravity

    def command(self, obs):
        return Command(thrust=self.U, torque=np.zeros(3))


def test_a_held_input_is_refused_with_continuous_control(short):
    """integration.continuous_control evaluates the paper's compiled laws at every RK
    stage: with a controller of one's own it silently flew the paper's instead."""
    cont = short.with_updates({"integration.continuous_control": True})
    with pytest.raises(MissionError, match="integration.continuous_control: .* needs it false"):
        fly_with(cont, Climb())
    with pytest.raises(MissionError, match="integration.continuous_control"):
        Flight(cont, "design")
    own = cont.with_updates({"controller.name": "test_controller_interface:Climb"})
    with pytest.raises(MissionError, match="integration.continuous_control"):
        fly(own)
    assert fly(cont).ok  # the paper's laws themselves may be evaluated continuously


def test_an_interface_controller_is_reported_as_itself(short):
    """Its result names it, and carries none of the paper's laws' diagnostics or
    conditions (the kernel's event rows had the paper's psi_R; metrics said 'paper')."""
    r = fly_with(short, Climb(), model="design")
    m = r.metrics()
    assert m["controller"] == "test_controller_interface:Climb"
    ts = r.timeseries()
    for col in ("psi_R", "psi_L"):
        assert np.isnan(ts[col]).all(), col
    assert m["transport"]["max_psi_R"] is None and m["transport"]["max_psi_L"] is None
    assert m["conditions"]["all_held"] is None
    assert not any(isinstance(v, dict) for v in m["conditions"].values())
    # the paper's own flight keeps them
    p = fly(short).metrics()
    assert p["controller"] == "paper" and p["conditions"]["all_held"] is not None


def test_the_slow_model_is_refused_for_an_interface_controller(short):
    with pytest.raises(ValueError, match="model: 'slow' flies the paper's thrust"):
        fly_with(short, Climb(), model="slow")


def test_fly_reference_refuses_another_controller(short):
    from slungload.simulation.reference import fly_reference

    own = short.with_updates({"controller.name": "test_controller_interface:Climb"})
    with pytest.raises(
        ValueError, match="controller.name: fly_reference integrates the compiled controllers"
    ):
        fly_reference(own)


def test_an_initial_state_that_contradicts_its_flags_is_refused(short):
    """The state's flags claim constraints; a state that breaks them was flown: a taut
    cable 0.5 m short jumped back onto the cable, a 'resting' load 0.9 m up diverged, and
    R = 2 I flew. Refused before anything flies, by fly and fly_with alike."""
    x, f = hanging_state(rL=(0.0, 0.0, 0.5))
    assert fly(short, initial_state=(x, f)).status in ("ok", "crashed")  # consistent: flies
    bad = []
    y = x.copy()
    y[ly.RQ + 2] -= 0.5  # taut flag, 0.5 m of cable
    bad.append(((y, f), "flags0 says taut, so |r_Q - r_L| must be cable.length = 1 m"))
    g = f.copy()
    g[ly.F_GROUND] = 1  # resting, 0.5 m above the surface
    bad.append(((x, g), "flags0 says the load rests on the surface"))
    y = x.copy()
    y[ly.ROT : ly.ROT + 9] = (2.0 * np.eye(3)).ravel()
    bad.append(((y, f), "R must be a rotation matrix"))
    y = x.copy()
    y[ly.ROT : ly.ROT + 9] = np.diag([1.0, 1.0, -1.0]).ravel()  # a reflection
    bad.append(((y, f), "R must be a rotation matrix"))
    s = f.copy()
    s[ly.F_TAUT] = 0
    y = x.copy()
    y[ly.RQ + 2] += 0.5  # slack, but 1.5 m apart on a 1 m cable
    bad.append(((y, s), "longer than the cable"))
    y = x.copy()
    y[ly.RL + 2] = -0.2
    y[ly.RQ + 2] = 0.8
    bad.append(((y, f), "the load is under the surface"))
    for state, msg in bad:
        with pytest.raises(ValueError, match=msg.replace("|", r"\|")):
            fly(short, initial_state=state)
        with pytest.raises(ValueError, match=msg.replace("|", r"\|")):
            fly_with(short, Climb(), initial_state=state)


def test_a_flight_that_turns_the_attitude_law_singular_says_so(short):
    """0.3 m above the start, the pull law asks for a downward acceleration beyond g: the
    desired attitude is half a turn away (psi_R = 2), where the attitude law has no value.
    The run said only 'diverged, the state is no longer finite'."""
    from slungload.simulation.packing import initial_state

    x, f = initial_state(short, "design")
    x[ly.RQ + 2] += 0.3
    f[ly.F_QGROUND] = 0  # (in the air)
    r = fly(short, initial_state=(x, f))
    assert r.status == "diverged"
    assert "the attitude error psi_R reached 2 at t = 0.000000 s" in r.failure_report()
    x[ly.RQ + 2] -= 0.1  # 0.2 m up: within g/k_p, it flies
    assert "psi_R reached" not in fly(short, initial_state=(x, f)).failure_report()


def test_fly_checks_its_options_and_reports_progress_for_any_controller(short):
    """progress was never called for a mission flown by its own [controller], and poll_s
    went unchecked (0 busy-polled); a controller object is pointed to fly_with."""
    calls = []
    own = short.with_updates({"controller.name": "test_controller_interface:Climb"})
    r = fly(own, progress=lambda t, end: calls.append((t, end)), poll_s=1e-4)
    assert calls and calls[-1] == (r.t_final, r.t_final)
    assert all(t0 <= t1 for (t0, _), (t1, _) in zip(calls, calls[1:], strict=False))
    for bad in (0, -1.0, "x", float("nan")):
        with pytest.raises(ValueError, match="poll_s: must be a number of seconds > 0"):
            fly(short, progress=print, poll_s=bad)
    with pytest.raises(ValueError, match="a controller object flies with .*fly_with"):
        fly(short, controller=Climb())


def test_every_entry_point_checks_what_a_held_input_needs(short, tmp_path):
    """The same pre-flight check (mission.flight_error) in fly, fly_batch, Study and
    Flight; fly_with checks progress and poll_s as fly does; a thrust cut is labelled
    as such; fly_reference refuses a start fly refuses."""
    from slungload.simulation.batch import fly_batch
    from slungload.simulation.reference import fly_reference
    from slungload.study.montecarlo import Study

    own = short.with_updates({"controller.name": "test_controller_interface:Climb"})
    cc = own.with_updates({"integration.continuous_control": True})
    flown = []
    with pytest.raises(MissionError, match=r"missions\[2\]: integration.continuous_control"):
        fly_batch([short, short, cc], jobs=1, reduce=flown.append)
    with pytest.raises(MissionError, match=r"missions\[1\]: model: 'slow'"):
        fly_batch([short, own], model="slow", jobs=1, reduce=flown.append)
    assert flown == []
    with pytest.raises(MissionError, match="mission: model: 'slow'"):
        Study(mission=own, model="slow", seed=0)
    with pytest.raises(MissionError, match="model: 'slow'"):
        Flight(short, "slow")
    for bad in (0.0, -1.0, "x"):
        with pytest.raises(ValueError, match="poll_s"):
            fly_with(short, Climb(), poll_s=bad)
    with pytest.raises(TypeError, match="progress: must be callable"):
        fly_with(short, Climb(), progress="no")
    cut = fly(short, controller="cut")
    assert cut.controller == "cut" and cut.metrics()["controller"] == "cut"
    assert cut.metrics()["conditions"]["all_held"] is None
    air = short.with_updates({"load.position": [-0.5, -0.2, 0.5]})
    with pytest.raises(MissionError, match="the load starts resting on the surface"):
        fly_reference(air)
