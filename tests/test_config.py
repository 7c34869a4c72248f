"""Tests of slungload.config: defaults, TOML round trip, one-line error messages."""

from __future__ import annotations

import math
import tomllib
import typing
from pathlib import Path

import numpy as np
import pydantic
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slungload.config import (
    Gains,
    Mission,
    MissionError,
    PullGains,
    TransportGains,
    default_mission,
    load_mission,
    mission_from_dict,
    mission_to_toml,
)

ISSUE_EXAMPLE = """\
[quadrotor]
position = [0.0, 0.0, 0.0]
[load]
mass = 0.1
position = [-0.5, -0.2, 0.0]
[cable]
length = 1.0
[pull]
duration = 8.0
[transport]
target = [1.0, -2.0, 3.0]
duration = 20.0
"""


def _write(tmp_path: Path, text: str, name: str = "mission.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _error(tmp_path: Path, text: str) -> str:
    path = _write(tmp_path, text)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert msg.startswith(f"{path}: "), msg
    return msg[len(f"{path}: ") :]


# ----------------------------------------------------------------------- defaults


def test_defaults_are_the_papers_mission() -> None:
    m = default_mission()
    assert m == Mission()
    assert m.quadrotor.position == (0.0, 0.0, 0.0)
    assert m.quadrotor.yaw == 0.0
    assert m.quadrotor.mass == 0.65
    assert m.quadrotor.inertia == (7.5e-3, 7.5e-3, 1.3e-2)
    assert m.quadrotor.arm_length == 0.23
    assert m.quadrotor.thrust_coefficient == 3.13e-5
    assert m.quadrotor.drag_coefficient == 7.5e-7
    assert m.quadrotor.rotor_speed_min == 23.9
    assert m.quadrotor.rotor_speed_max == 340.6
    assert m.load.mass == 0.1
    assert m.load.position == (-0.5, -0.2, 0.0)
    assert m.cable.length == 1.0
    assert m.surface.height == 0.0
    assert m.pull.duration == 8.0
    assert m.transport.target == (1.0, -2.0, 3.0)
    assert m.transport.duration == 20.0
    assert m.transport.hold == 0.0
    assert m.environment.gravity == 9.81
    assert m.integration.control_period == 0.001
    assert m.integration.substeps == 1
    assert m.integration.event_time_tolerance == 1e-9
    assert m.integration.chatter_max_events == 50
    assert m.integration.chatter_window == 0.1
    assert m.integration.project_constraint is True
    assert m.integration.divergence_limit == 1000.0
    assert m.integration.continuous_control is False


def test_default_gains_are_tables_1_and_2() -> None:
    g = default_mission().gains
    assert g.table_values == "K"
    p = g.pull
    assert (p.k_p, p.k_d, p.k_psi_R, p.k_E_psi_R, p.C_psi_R, p.epsilon) == (
        40.0,
        4.0,
        1.7,
        2.05,
        2.6,
        0.5,
    )
    t = g.transport
    assert (t.k_p, t.k_d, t.k_psi_L, t.k_E_psi_L, t.C_psi_L) == (10.0, 6.0, 0.75, 3.6, 1.0)
    assert (t.k_psi_R, t.k_E_psi_R, t.C_psi_R, t.epsilon) == (28.1, 48.1, 0.07, 0.1)


def test_every_field_has_a_unit_in_its_description() -> None:
    def walk(model: type[pydantic.BaseModel]) -> None:
        for name, info in model.model_fields.items():
            assert info.description, f"{model.__name__}.{name}"
            ann = info.annotation
            if isinstance(ann, type) and issubclass(ann, pydantic.BaseModel):
                walk(ann)
            else:
                assert info.description.endswith("]"), f"{model.__name__}.{name}"
                assert model.model_config.get("extra") == "forbid"
                for item in typing.get_args(ann):  # an array of tables ([[quadrotors]])
                    if isinstance(item, type) and issubclass(item, pydantic.BaseModel):
                        walk(item)
        assert model.model_config.get("frozen") is True

    walk(Mission)


def test_mission_is_frozen() -> None:
    m = default_mission()
    with pytest.raises(pydantic.ValidationError):
        m.load.mass = 0.2  # type: ignore[misc]


# -------------------------------------------------------------------------- gains


def test_effective_gains_under_K_reading() -> None:
    g = default_mission().gains
    tr = g.transport_effective()
    assert tr["k_psi_R"] == pytest.approx(281.0)
    assert tr["k_E_psi_R"] == pytest.approx(481.0)
    # the other gains are used as listed
    assert tr["k_psi_L"] == 0.75
    assert tr["k_E_psi_L"] == 3.6
    assert tr["C_psi_R"] == 0.07
    assert tr["k_p"] == 10.0
    pu = g.pull_effective()
    assert pu["k_psi_R"] == pytest.approx(3.4)
    assert pu["k_E_psi_R"] == pytest.approx(4.1)
    assert pu["C_psi_R"] == 2.6
    assert pu["k_p"] == 40.0 and pu["k_d"] == 4.0


def test_effective_gains_under_k_reading() -> None:
    m = default_mission().with_updates({"gains.table_values": "k"})
    tr = m.gains.transport_effective()
    assert tr["k_psi_R"] == 28.1
    assert tr["k_E_psi_R"] == 48.1
    pu = m.gains.pull_effective()
    assert pu["k_psi_R"] == 1.7
    assert pu["k_E_psi_R"] == 2.05


def test_effective_methods_on_gain_objects() -> None:
    assert TransportGains().effective("K")["k_psi_R"] == pytest.approx(281.0)
    assert TransportGains().effective("k")["k_psi_R"] == 28.1
    assert PullGains(epsilon=0.25).effective("K")["k_E_psi_R"] == pytest.approx(8.2)
    assert Gains(table_values="k").pull_effective() == PullGains().effective("k")


# ----------------------------------------------------------------------- round trip


def test_toml_round_trip_of_default(tmp_path: Path) -> None:
    m = default_mission()
    text = mission_to_toml(m)
    assert load_mission(_write(tmp_path, text)) == m


def test_toml_lists_every_key_with_a_comment() -> None:
    m = default_mission()
    text = mission_to_toml(m)
    data = tomllib.loads(text)

    def keys(model: pydantic.BaseModel, node: dict, prefix: str) -> None:
        # every key but those only read from older files (integration.crash_depth) and
        # the unset optional ones (TOML has no null), which are named in a comment
        fields = type(model).model_fields
        unset = {k for k, i in fields.items() if getattr(model, k) is None and not i.exclude}
        written = {k for k, i in fields.items() if not i.exclude} - unset
        assert set(node) == written, prefix
        for k in unset:
            assert f"# {k} is unset" in text, f"{prefix}{k}"
        for name, info in fields.items():
            ann = info.annotation
            if isinstance(ann, type) and issubclass(ann, pydantic.BaseModel):
                keys(getattr(model, name), node[name], f"{prefix}{name}.")

    assert m.gains.motor.state_feedback is None  # (an unset optional key is covered)
    keys(m, data, "")
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if "=" in line and not line.startswith("#"):
            assert lines[i - 1].startswith("# "), line
            assert lines[i - 1].rstrip().endswith("]"), lines[i - 1]


def test_toml_round_trip_of_modified_mission(tmp_path: Path) -> None:
    m = default_mission().with_updates(
        {
            "load.mass": 0.2,
            "cable.length": 1.5,
            "transport.target": (0.1 + 0.2, -1.0 / 3.0, 2.0),
            "gains.table_values": "k",
            "gains.transport.k_psi_R": 12.345678901234567,
            "integration.substeps": 4,
            "integration.project_constraint": False,
            "quadrotor.yaw": math.pi / 7,
        }
    )
    assert m != default_mission()
    assert m.load.mass == 0.2
    assert m.gains.transport.k_psi_R == 12.345678901234567
    assert load_mission(_write(tmp_path, mission_to_toml(m))) == m


finite = st.floats(allow_nan=False, allow_infinity=False)
# valid missions only: the target within the divergence limit (1000 m) with the cable
# above it, and at most MAX_CONTROL_PERIODS (5,000 s at 1 kHz) of flight
inside = st.floats(min_value=-400.0, max_value=400.0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    quad_mass=st.floats(min_value=1e-6, max_value=1e3, allow_subnormal=False),
    load_mass=st.floats(min_value=1e-6, max_value=1e3, allow_subnormal=False),
    length=st.floats(min_value=0.54, max_value=500.0),
    pull=st.floats(min_value=0.01, max_value=1.5e3),
    transport=st.floats(min_value=0.01, max_value=1.5e3),
    hold=st.floats(min_value=0.0, max_value=1.5e3),
    target_xy=st.tuples(inside, inside),
    yaw=finite,
)
def test_toml_round_trip_property(
    quad_mass: float,
    load_mass: float,
    length: float,
    pull: float,
    transport: float,
    hold: float,
    target_xy: tuple[float, float],
    yaw: float,
) -> None:
    m = default_mission().with_updates(
        {
            "quadrotor.mass": quad_mass,
            "quadrotor.yaw": yaw,
            "load.mass": load_mass,
            "cable.length": length,
            "pull.duration": pull,
            "transport.duration": transport,
            "transport.hold": hold,
            "transport.target": (target_xy[0], target_xy[1], 3.0),
        }
    )
    text = mission_to_toml(m)
    back = mission_from_dict(tomllib.loads(text))
    assert back == m
    assert back.load.mass == load_mass  # exact, not approximate


def test_issue_example_file_parses(tmp_path: Path) -> None:
    m = load_mission(_write(tmp_path, ISSUE_EXAMPLE))
    assert m == default_mission()


def test_ints_are_accepted_for_floats() -> None:
    m = mission_from_dict({"cable": {"length": 2}, "transport": {"target": [1, -2, 3]}})
    assert m.cable.length == 2.0 and isinstance(m.cable.length, float)
    assert m.transport.target == (1.0, -2.0, 3.0)


def test_with_updates_validates_again() -> None:
    m = default_mission()
    assert m.with_updates({"load.mass": 0.2}).load.mass == 0.2
    assert m.load.mass == 0.1
    with pytest.raises(MissionError, match=r"load\.mass: must be > 0 kg"):
        m.with_updates({"load.mass": -0.2})
    with pytest.raises(MissionError, match=r"load\.foo: unknown key"):
        m.with_updates({"load.foo": 1.0})
    with pytest.raises(MissionError, match=r"nosuch"):
        m.with_updates({"nosuch.key": 1.0})


def test_with_updates_merges_a_partial_section() -> None:
    """A section given as a mapping changes only the keys it names, at any depth; the
    other keys keep this mission's values, not the defaults."""
    m = default_mission().with_updates(
        {"load.drag_area": 0.01, "montecarlo.wind_speed.high": 4.0, "controller.options": {}}
    )
    u = m.with_updates({"load": {"mass": 0.3}, "montecarlo": {"wind_speed": {"low": 1.0}}})
    assert u.load.mass == 0.3 and u.load.drag_area == 0.01
    ws = u.montecarlo.wind_speed
    assert (ws.kind, ws.low, ws.high) == ("uniform", 1.0, 4.0)
    assert u.cable == m.cable  # sections not named are untouched
    # a free table is a value, replaced whole
    b = m.with_updates({"controller.name": "sreenath-lee-kumar", "controller.options": {"a": 1.0}})
    assert b.with_updates({"controller.options": {"b": 2.0}}).controller.options == {"b": 2.0}
    assert b.with_updates({"controller.options.a": 3.0}).controller.options == {"a": 3.0}
    with pytest.raises(MissionError, match=r"load\.foo"):
        m.with_updates({"load": {"foo": 1.0}})
    with pytest.raises(MissionError, match=r"load: is a section"):
        m.with_updates({"load": 0.3})
    with pytest.raises(MissionError, match=r"update: load\.mass: unknown section"):
        m.with_updates({"load.mass.x": 1.0})


# ------------------------------------------------------------------------- errors


def test_negative_mass(tmp_path: Path) -> None:
    assert _error(tmp_path, "[load]\nmass = -1.0\n") == "load.mass: must be > 0 kg (got -1.0)"


def test_zero_mass(tmp_path: Path) -> None:
    assert _error(tmp_path, "[quadrotor]\nmass = 0.0\n") == (
        "quadrotor.mass: must be > 0 kg (got 0.0)"
    )


@pytest.mark.parametrize("length", ["0.0", "-1.0"])
def test_bad_cable_length(tmp_path: Path, length: str) -> None:
    msg = _error(tmp_path, f"[cable]\nlength = {length}\n")
    assert msg == f"cable.length: must be > 0 m (got {length})"


def test_target_under_the_surface(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[transport]\ntarget = [1.0, -2.0, -1.0]\n")
    assert msg == "transport.target: must not be under the surface (z >= 0.0 m), got z = -1.0"


def test_target_under_a_raised_surface(tmp_path: Path) -> None:
    text = "[surface]\nheight = 2.0\n[load]\nposition = [0.0, 0.0, 2.0]\n"
    text += "[quadrotor]\nposition = [0.0, 0.0, 2.5]\n[transport]\ntarget = [0.0, 0.0, 1.5]\n"
    msg = _error(tmp_path, text)
    assert msg.startswith("transport.target: must not be under the surface (z >= 2.0 m)")


def test_load_under_the_surface(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[load]\nposition = [-0.5, -0.2, -0.1]\n")
    assert msg.startswith("load.position: must not be under the surface")


def test_load_above_the_surface_is_no_start_to_fly(tmp_path: Path) -> None:
    """The mission picks the load up: its own start has the load on the surface (an
    airborne start fell and crashed with no word). The mission itself stays valid: a
    flight from fly(initial_state=...) does not use that start."""
    from slungload import fly
    from slungload.config import load_start_error

    f = tmp_path / "air.toml"
    f.write_text("[load]\nposition = [-0.5, -0.2, 0.5]\n")
    m = load_mission(f)
    msg = load_start_error(m)
    assert msg.startswith("load.position: the load starts resting on the surface: z must be")
    assert "surface.height = 0.0 m (got z = 0.5" in msg and "initial_state" in msg
    with pytest.raises(MissionError, match="the load starts resting on the surface"):
        fly(m, model="design")
    assert load_start_error(default_mission()) is None
    raised = "[surface]\nheight = 2.0\n[load]\nposition = [0.0, 0.0, 2.0]\n"
    raised += "[quadrotor]\nposition = [0.0, 0.0, 2.5]\n"
    f.write_text(raised)
    assert load_start_error(load_mission(f)) is None


def test_quadrotor_under_the_surface(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[quadrotor]\nposition = [0.0, 0.0, -0.2]\n")
    assert msg.startswith("quadrotor.position: must not be under the surface")


@pytest.mark.parametrize("section", ["pull", "transport"])
def test_zero_duration(tmp_path: Path, section: str) -> None:
    msg = _error(tmp_path, f"[{section}]\nduration = 0.0\n")
    assert msg == f"{section}.duration: must be > 0 s (got 0.0)"


def test_duration_shorter_than_ten_control_periods(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[pull]\nduration = 0.005\n")
    assert msg.startswith("pull.duration: must be at least 10 control periods")


def test_negative_hold(tmp_path: Path) -> None:
    assert _error(tmp_path, "[transport]\nhold = -1.0\n") == (
        "transport.hold: must be >= 0 s (got -1.0)"
    )


def test_string_for_mass(tmp_path: Path) -> None:
    msg = _error(tmp_path, '[load]\nmass = "0.1"\n')
    assert msg.startswith("load.mass: must be a number")
    assert "kg" in msg and "str" in msg


def test_bool_for_float_and_float_for_int(tmp_path: Path) -> None:
    assert _error(tmp_path, "[cable]\nlength = true\n").startswith("cable.length: must be a number")
    msg = _error(tmp_path, "[integration]\nsubsteps = 2.0\n")
    assert msg.startswith("integration.substeps: must be an integer")
    msg = _error(tmp_path, "[integration]\nproject_constraint = 1\n")
    assert msg.startswith("integration.project_constraint: must be true or false")


@pytest.mark.parametrize("vec", ["[1.0, -2.0]", "[1.0, -2.0, 3.0, 4.0]", "3.0"])
def test_vector_of_wrong_length(tmp_path: Path, vec: str) -> None:
    msg = _error(tmp_path, f"[transport]\ntarget = {vec}\n")
    assert msg.startswith("transport.target: must be a list of 3 numbers (in m)"), msg


def test_vector_with_a_string_entry(tmp_path: Path) -> None:
    msg = _error(tmp_path, '[load]\nposition = [0.0, "a", 0.0]\n')
    assert msg.startswith("load.position[1]: must be a number (in m)")


def test_non_finite_value(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[environment]\ngravity = inf\n")
    assert msg.startswith("environment.gravity: must be a finite number")


def test_unknown_top_level_key(tmp_path: Path) -> None:
    assert _error(tmp_path, "[loads]\nmass = 0.1\n") == "loads: unknown key"


def test_unknown_nested_key(tmp_path: Path) -> None:
    assert _error(tmp_path, "[transport]\nfoo = 1.0\n") == "transport.foo: unknown key"
    assert _error(tmp_path, "[gains.pull]\nk_q = 1.0\n") == "gains.pull.k_q: unknown key"


def test_section_given_as_value(tmp_path: Path) -> None:
    assert _error(tmp_path, "load = 3\n").startswith("load: must be a table")


def test_several_errors_reported_in_one_line(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[load]\nmass = -1.0\n[cable]\nlength = 0.0\nfoo = 2\n")
    assert msg == "load.mass: must be > 0 kg (got -1.0) (+2 more)"


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value) == f"{path}: file not found"
    assert isinstance(info.value, ValueError)


def test_invalid_toml(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[load\nmass = \n")
    assert msg.startswith("invalid TOML")
    assert "line" in msg


def test_rotor_speed_min_not_below_max(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[quadrotor]\nrotor_speed_min = 340.6\n")
    assert msg.startswith("quadrotor.rotor_speed_min: must be < quadrotor.rotor_speed_max")
    assert _error(tmp_path, "[quadrotor]\nrotor_speed_min = -1.0\n") == (
        "quadrotor.rotor_speed_min: must be >= 0 rad/s (got -1.0)"
    )


def test_nonpositive_inertia(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[quadrotor]\ninertia = [7.5e-3, 0.0, 1.3e-2]\n")
    assert msg == "quadrotor.inertia[1]: must be > 0 kg m^2 (got 0.0)"


def test_cable_starting_taut(tmp_path: Path) -> None:
    msg = _error(tmp_path, "[cable]\nlength = 0.5\n")
    assert msg.startswith("quadrotor.position: the cable must start slack")
    # exactly taut is not slack either
    text = "[quadrotor]\nposition = [0.0, 0.0, 1.0]\n[load]\nposition = [0.0, 0.0, 0.0]\n"
    assert "must start slack" in _error(tmp_path, text)


@pytest.mark.parametrize(
    ("text", "start"),
    [
        ('[gains]\ntable_values = "x"\n', "gains.table_values: must be one of"),
        ("[gains.transport]\nepsilon = 1.5\n", "gains.transport.epsilon: must be <= 1"),
        ("[gains.pull]\nepsilon = 0.0\n", "gains.pull.epsilon: must be > 0"),
        ("[gains.pull]\nk_p = -40.0\n", "gains.pull.k_p: must be > 0 1/s^2"),
        ("[integration]\ncontrol_period = 0.2\n", "integration.control_period: must be <= 0.1 s"),
        ("[integration]\nsubsteps = 0\n", "integration.substeps: must be >= 1"),
        ("[integration]\nchatter_max_events = 1\n", "integration.chatter_max_events: must be >= 2"),
        (
            "[integration]\nevent_time_tolerance = 0.01\n",
            "integration.event_time_tolerance: must be <= 0.001 s",
        ),
        ("[environment]\ngravity = 0.0\n", "environment.gravity: must be > 0 m/s^2"),
    ],
)
def test_range_errors(tmp_path: Path, text: str, start: str) -> None:
    assert _error(tmp_path, text).startswith(start)


def test_mission_from_dict_uses_source_and_same_errors() -> None:
    with pytest.raises(MissionError) as info:
        mission_from_dict({"load": {"mass": -1.0}})
    assert str(info.value) == "mission: load.mass: must be > 0 kg (got -1.0)"
    with pytest.raises(MissionError) as info:
        mission_from_dict({"cable": {"length": 0}}, source="cli")
    assert str(info.value) == "cli: cable.length: must be > 0 m (got 0)"


@pytest.mark.parametrize(
    ("update", "field", "needle"),
    [
        ({"transport.target": [1.0, -2.0, 1e300]}, "transport.target", "divergence_limit"),
        # the quadrotor flies cable.length above the target: 999.5 + 1 m is outside 1000 m
        ({"transport.target": [1.0, -2.0, 999.5]}, "transport.target", "cable.length above"),
        ({"integration.divergence_limit": 0.4}, "load.position", "divergence_limit = 0.4 m"),
        ({"pull.duration": 1e9}, "pull.duration", "control periods"),
        ({"sensors.seed": 2**32}, "sensors.seed", "4294967296"),
    ],
)
def test_missions_the_kernel_cannot_fly_are_refused_naming_the_field(update, field, needle):
    with pytest.raises(MissionError) as info:
        default_mission().with_updates(update)
    msg = str(info.value)
    assert msg.startswith(f"update: {field}: ") and needle in msg, msg


def test_the_bounds_leave_room_for_real_missions() -> None:
    m = default_mission()
    # an hour of flight at 1 kHz, a cut stop time on a longer one, the largest 32-bit seed
    m.with_updates({"transport.duration": 3600.0})
    m.with_updates({"transport.duration": 1e6, "integration.stop_time": 60.0})
    m.with_updates({"sensors.seed": 2**32 - 1, "transport.target": [1.0, -2.0, 990.0]})


def test_with_updates_takes_numpy_numbers_and_arrays() -> None:
    """Values computed with numpy (a seed from np.arange, a target array, an np.int64
    count) are the numbers a mission file gives; they were refused as not int / list."""
    m = default_mission().with_updates(
        {
            "integration.substeps": np.int64(2),
            "sensors.seed": np.arange(5)[3],
            "transport.target": np.array([1.0, -2.0, 3.5]),
            "load": {"position": np.array([-0.5, -0.2, 0.0])},
        }
    )
    assert m.integration.substeps == 2 and type(m.integration.substeps) is int
    assert m.sensors.seed == 3 and m.transport.target == (1.0, -2.0, 3.5)
    assert m.load.position == (-0.5, -0.2, 0.0)
    with pytest.raises(MissionError, match="integration.substeps"):
        default_mission().with_updates({"integration.substeps": np.float64(2.5)})


def test_plausibility_warnings_name_the_field_and_do_not_stop_the_run(tmp_path):
    """A 100 kg load, a 100 m cable, a 0.5 s transport validate (a study may want them)
    but each gets a one-line warning naming its field; the paper's mission gets none."""
    from typer.testing import CliRunner

    from slungload.cli import app
    from slungload.config import plausibility_warnings

    assert plausibility_warnings(default_mission()) == []
    odd = default_mission().with_updates(
        {"load.mass": 100.0, "cable.length": 100.0, "transport.duration": 0.5}
    )
    got = plausibility_warnings(odd)
    assert [w.split(":")[0] for w in got] == ["load.mass", "cable.length", "transport.duration"]
    assert "14.5 N" in got[0]  # 4 c_T w_max^2: what the rotors give at full speed
    f = _write(tmp_path, "[load]\nmass = 100.0\n[integration]\nstop_time = 0.05\n")
    r = CliRunner().invoke(
        app, ["run", "--model", "design", "--mission", str(f), "--out", str(tmp_path / "r"),
              "--no-figures", "--quiet"],
    )  # fmt: skip
    assert "warning: load.mass: 100.0 kg" in r.stderr
    assert (tmp_path / "r" / "metrics.json").is_file()  # it flew all the same


@pytest.mark.parametrize(
    "update,field,words",
    [
        ({"integration.substeps": 250_000}, "integration.substeps", "must be <= 10000"),
        ({"integration.substeps": 2000}, "integration.substeps", "at most 50,000,000 RK4 steps"),
        (
            {"wind.gust_wind_speed": 2.0, "wind.sample_period": 1e-9},
            "wind.sample_period",
            "at most 10,000,000 samples",
        ),
        ({"wind.seed": 10**30}, "wind.seed", "must be <= 9223372036854775807"),
    ],
)
def test_work_and_memory_budgets_refuse_in_one_line(update, field, words):
    """What would run for hours or fill the memory (issue 18) is refused before any work,
    in one line naming the field and the bound: substeps to 10,000 and 50 million RK4
    steps a flight, 10 million gust samples, seeds in numpy's range."""
    with pytest.raises(MissionError) as e:
        default_mission().with_updates(update)
    msg = str(e.value)
    assert field in msg and words in msg and "\n" not in msg
    default_mission().with_updates({"integration.substeps": 1000})  # 28 million: accepted


def test_input_files_are_checked_before_they_are_read_whole(tmp_path):
    """A device, a FIFO, a huge file or a deeply nested one is refused in one line before
    it is read whole (issue 18: /dev/zero read until memory ran out, a FIFO hung, 5,000
    nested arrays raised RecursionError); gain files go through the same reader."""
    import os

    from slungload.config import MAX_INPUT_BYTES, load_gains

    cases = []
    if os.path.exists("/dev/zero"):
        cases.append(("/dev/zero", "not a regular file"))
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    cases.append((str(fifo), "not a regular file"))
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_INPUT_BYTES + 1))
    cases.append((str(big), "over the 1,000,000 a mission file may have"))
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n", encoding="utf-8")
    cases.append((str(deep), "nested too deeply"))
    cases.append((str(tmp_path), "is a directory"))
    for path, words in cases:
        with pytest.raises(MissionError) as e:
            load_mission(path)
        assert words in str(e.value) and "\n" not in str(e.value), path
        with pytest.raises(MissionError):
            load_gains(path)


def test_a_huge_value_is_not_echoed_whole_in_an_error():
    from slungload.config import MAX_ERROR_CHARS

    for update in ({"controller.name": "x" * 100_000}, {"load": {"k" * 100_000: 1.0}}):
        with pytest.raises(MissionError) as e:
            default_mission().with_updates(update)
        assert len(str(e.value)) <= MAX_ERROR_CHARS


def test_a_fault_distribution_error_names_its_own_field():
    from slungload.study.montecarlo import support_error

    m = default_mission().with_updates(
        {
            "montecarlo.fault_probability": 0.5,
            "montecarlo.fault_time": {"kind": "uniform", "low": -5.0, "high": 10.0},
        }
    )
    assert support_error(m).startswith("montecarlo.fault_time: its uniform distribution")


def test_a_flight_over_the_memory_budget_is_refused_naming_both_numbers() -> None:
    """Issue 18: ``hold = 4900`` passed the period bound and went past 10 GB. The
    estimate (log rows held whole, the series made of them) is checked before flying."""
    from slungload.config import LOG_FLOATS_PER_PERIOD
    from slungload.simulation import kernel as kn

    assert LOG_FLOATS_PER_PERIOD == kn.NLOG  # the estimate counts the log's real row
    m = default_mission()
    assert m.memory_estimate_mb < 400.0  # the paper's mission: 28,000 periods
    about = r"integration.memory_budget: .*needs about 4,[34]\d\d MB"
    with pytest.raises(MissionError, match=about):
        m.with_updates({"transport.hold": 4900.0})
    with pytest.raises(MissionError, match="over the budget of 4096 MB"):
        m.with_updates({"transport.hold": 4900.0})
    big = m.with_updates({"transport.hold": 4900.0, "integration.memory_budget": 8000.0})
    assert 4000.0 < big.memory_estimate_mb < 8000.0
