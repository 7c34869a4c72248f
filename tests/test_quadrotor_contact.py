"""The quadrotor on the surface (its landing gear, issue 17), tested as the load's
contact is: no penetration, take-off when the thrust exceeds the weight, inelastic
touchdown, and a crash only for a touchdown faster than ``integration.crash_speed``."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from slungload import fly
from slungload.config import MissionError, default_mission
from slungload.models import layout as ly
from slungload.simulation import kernel as kn
from slungload.simulation.packing import initial_state, physical_parameters
from slungload.simulation.stepper import Flight


@pytest.fixture(scope="module")
def short():
    return default_mission().with_updates(
        {"pull.duration": 3.0, "transport.duration": 3.0, "transport.target": [0.0, -0.5, 1.5]}
    )


def cut_acceleration(m) -> float:
    """Vertical acceleration (m/s², < 0) of the level design-model quadrotor with its
    rotors at the lower limit (the thrust cut): eq. 1 at ``rotor_speed_min``."""
    q = m.quadrotor
    U = 4.0 * q.thrust_coefficient * q.rotor_speed_min**2
    return U / q.mass - m.environment.gravity


def raised(m, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The mission's start with the quadrotor ``h`` metres above the surface, at rest,
    in the air (the load, 0.54 m away, rests with the cable slack)."""
    x, f = initial_state(m)
    x[ly.RQ + 2] = m.surface.height + h
    f[ly.F_QGROUND] = 0
    return x, f


def test_the_paper_start_rests_on_the_surface_and_takes_off_at_once(short):
    x, f = initial_state(short)
    assert f[ly.F_QGROUND] == 1 and x[ly.RQ + 2] == short.surface.height
    r = fly(short)
    assert r.ok
    takeoffs = [e for e in r.events if e.kind == "takeoff"]
    # the pull path starts at rest (thrust = weight, held over the first control
    # period) and its thrust exceeds the weight from the next
    dt = short.integration.control_period
    assert len(takeoffs) == 1 and takeoffs[0].t == pytest.approx(dt, abs=1e-12)
    assert not any(e.kind == "touchdown" for e in r.events)
    ts = r.timeseries()
    assert np.all(ts["z_Q"] >= short.surface.height)


def test_below_its_weight_the_quadrotor_rests_with_the_surface_carrying_the_rest(short):
    """Thrust cut from the start: no penetration, no crash, and the surface carries
    ``m_Q g - U`` (level, slack cable) exactly."""
    m = short.with_updates({"integration.stop_time": 0.5})
    r = fly(m, controller="cut")
    assert r.ok  # resting is not a crash
    ts = r.timeseries()
    assert np.all(ts["quadrotor_on_ground"] == 1)
    assert np.all(ts["z_Q"] == m.surface.height) and np.all(ts["vz_Q"] == 0.0)
    weight = m.quadrotor.mass * m.environment.gravity
    np.testing.assert_allclose(ts["quadrotor_normal_force"] + ts["U"], weight, rtol=1e-12)
    assert not [e for e in r.events if e.kind in ("takeoff", "touchdown")]


def test_it_takes_off_when_the_thrust_reaches_its_weight(short, tmp_path, monkeypatch):
    """A thrust ramp through the weight: resting (z, ż = 0, N_Q = m_Q g - U) until the
    held thrust first exceeds m_Q g, then the take-off event, then a climb."""
    (tmp_path / "ramp_ctrl.py").write_text(
        "import numpy as np\n"
        "from slungload.controllers.interface import Command\n"
        "class Ramp:\n"
        "    def reset(self, mission):\n"
        "        self.W = mission.quadrotor.mass * mission.environment.gravity\n"
        "    def command(self, obs):\n"
        "        return Command(thrust=self.W * (0.5 + obs.t), torque=np.zeros(3))\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        m = short.with_updates({"controller.name": "ramp_ctrl:Ramp", "integration.stop_time": 0.8})
        r = fly(m, allow_code=True)
    finally:
        sys.modules.pop("ramp_ctrl", None)
    assert r.ok
    up = [e for e in r.events if e.kind == "takeoff"]
    dt = m.integration.control_period
    # the thrust held over [k dt, (k+1) dt) is W (0.5 + k dt): above W from k dt > 0.5
    assert len(up) == 1 and up[0].t == pytest.approx(0.5 + dt, abs=1e-9)
    pk = r.metrics()["pickup"]
    assert pk["quadrotor_takeoff_t_s"] == up[0].t and pk["quadrotor_touchdowns"] == 0
    ts = r.timeseries()
    before = ts["t"] < up[0].t
    weight = m.quadrotor.mass * m.environment.gravity
    assert np.all(ts["z_Q"][before] == m.surface.height)
    np.testing.assert_allclose(
        ts["quadrotor_normal_force"][before] + ts["U"][before], weight, rtol=1e-12
    )
    assert np.all(ts["quadrotor_normal_force"][before] >= 0.0)
    after = ts["t"] > up[0].t + 0.05
    assert np.all(ts["quadrotor_on_ground"][after] == 0) and np.all(ts["vz_Q"][after] > 0.0)


def test_a_gentle_touchdown_is_inelastic_and_not_a_crash(short):
    """Dropped from 2 cm with the thrust cut: touchdown at sqrt(2 |a| h), kinetic energy
    of the fall lost, then at rest on the surface; not a crash."""
    h = 0.02
    m = short.with_updates({"integration.stop_time": 0.3})
    r = fly(m, initial_state=raised(m, h), controller="cut")
    assert r.ok
    a = cut_acceleration(m)
    down = [e for e in r.events if e.kind == "touchdown"]
    assert len(down) == 1
    v = np.sqrt(2.0 * -a * h)
    assert down[0].t == pytest.approx(np.sqrt(2.0 * h / -a), abs=1e-9)
    assert down[0].speed_along_cable == pytest.approx(v, rel=1e-9)
    assert down[0].energy_lost == pytest.approx(0.5 * m.quadrotor.mass * v * v, rel=1e-9)
    ts = r.timeseries()
    assert np.min(ts["z_Q"]) >= m.surface.height
    on = ts["t"] > down[0].t
    assert np.all(ts["quadrotor_on_ground"][on] == 1) and np.all(ts["vz_Q"][on] == 0.0)
    pk = r.metrics()["pickup"]
    assert pk["quadrotor_touchdowns"] == 1 and pk["quadrotor_takeoff_t_s"] is None


def test_a_touchdown_faster_than_crash_speed_is_a_crash_and_says_so(short):
    m = short.with_updates({"integration.crash_speed": 1.0})
    a = cut_acceleration(m)
    h = 1.5**2 / (2.0 * -a)  # reaches the surface at 1.5 m/s
    r = fly(m, initial_state=raised(m, h), controller="cut")
    assert r.status == "crashed"
    assert r.t_final == pytest.approx(np.sqrt(2.0 * h / -a), abs=1e-9)
    report = r.failure_report()
    assert "hit the surface at 1.5 m/s" in report and "crash_speed = 1 m/s" in report
    # the same flight with a gear rated for 2 m/s lands and rests
    soft = m.with_updates({"integration.crash_speed": 2.0, "integration.stop_time": 1.0})
    assert fly(soft, initial_state=raised(soft, h), controller="cut").ok


def test_the_stepper_and_the_kernel_crash_at_the_same_instant(short):
    a = cut_acceleration(short)
    h = 2.0**2 / (2.0 * -a)
    x0 = raised(short, h)
    fast = fly(short, initial_state=x0, controller="cut")
    f = Flight(short, "design", initial_state=x0)
    u = np.zeros(ly.NU)
    u[ly.U_W : ly.U_W + 4] = short.quadrotor.rotor_speed_min
    while not f.done:
        f.step(u)
    assert fast.status == "crashed" and f.result().status == "crashed"
    assert f.t == fast.t_final


def test_the_pull_integral_is_held_while_the_quadrotor_rests():
    """Motor-aware: the quadrotor's error integral (eq. 33's k_i) does not wind up while
    the surface holds the quadrotor below its path."""
    m = default_mission("os4")
    assert m.gains.pull.k_i > 0.0
    # the compiled controller's context (not a Flight's: a held input freezes the
    # controller's states)
    from slungload.simulation.mission import pack

    a = pack(m, "os4")
    stat = kn.mission_arrays(
        a["cpull"], a["Tpull"], a["P"], a["Pc"], a["Gn"], a["M"], a["S"], a["W"]
    )
    wk = kn.workspace()
    kn.start_run(a["x0"].copy(), a["flags0"].copy(), a["P"], a["M"], wk)
    ctx = kn.python_context(stat, wk)
    x = a["x0"].copy()
    x[ly.RQ + 2] = m.surface.height
    x[ly.RQ + 0] -= 0.01  # a position error the integral would see
    u = np.zeros(ly.NU)
    diag = np.empty(ly.ND)
    dx = np.empty_like(x)
    for resting, moves in ((1, False), (0, True)):
        flags = a["flags0"].copy()
        flags[ly.F_QGROUND] = resting
        kn.deriv(0.5, x, flags, u, ctx, dx, diag)
        assert np.any(dx[ly.XI : ly.XI + 3] != 0.0) == moves


def test_touchdown_energy_and_normal_force_on_os4(short):
    """On OS4 too the quadrotor cannot sink into the surface (its thrust, drag and
    motors are not the design model's)."""
    m = default_mission("os4").with_updates({"integration.stop_time": 0.4})
    r = fly(m, model="os4", controller="cut")
    assert r.ok
    ts = r.timeseries()
    assert np.all(ts["z_Q"] >= m.surface.height)
    on = ts["quadrotor_on_ground"] == 1
    assert on.all()  # the motors start at hover speed and spin down: it stays
    assert np.all(ts["quadrotor_normal_force"][on] >= -kn.CONTACT_FORCE_TOL)
    assert ts["quadrotor_normal_force"][-1] > 0.5 * m.quadrotor.mass * m.environment.gravity


def test_crash_depth_of_older_mission_files_is_accepted_with_a_warning(tmp_path):
    from slungload.config import load_mission, mission_to_toml, plausibility_warnings

    written = mission_to_toml(default_mission())
    assert "crash_depth" not in written and "crash_speed = 1.0" in written
    old = tmp_path / "old.toml"  # as every mission.toml written before issue 17
    old.write_text(written.replace("crash_speed = 1.0", "crash_depth = 0.05"))
    m = load_mission(old)
    assert any("crash_depth: no longer used" in w for w in plausibility_warnings(m))
    assert not plausibility_warnings(default_mission())
    with pytest.raises(MissionError, match="crash_speed"):
        default_mission().with_updates({"integration.crash_speed": 0.0})
    # the parameters reach the kernel
    P = physical_parameters(m)
    assert P[ly.P_ZSURF] == m.surface.height
