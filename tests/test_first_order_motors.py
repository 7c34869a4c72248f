"""The example plug-in plant ``first-order-motors`` (models/first_order_motors.py): the
design model whose rotors lag their commands through first-order motors.

Tested against first principles: the motor speeds follow the closed-form solution of
``τ dΩ/dt = ω_cmd - Ω`` (and RK4's own amplification factor to round-off); the forces
are the design model's at the actual speeds; the flight tends to the design model's as
τ → 0, linearly in τ; the loop analysis predicts which gain set it crashes."""

from __future__ import annotations

import numpy as np
import pytest

from slungload import fly
from slungload.config import MissionError, default_mission
from slungload.models import layout as ly
from slungload.models import plant as pl
from slungload.simulation.packing import initial_state, plant_parameters
from slungload.simulation.stepper import Flight

NAME = "first-order-motors"


def _with_tau(tau: float, m=None):
    m = default_mission() if m is None else m
    return m.with_updates({"plant": {"settings": {NAME: {"time_constant": tau}}}})


def test_its_settings_are_validated_naming_the_field() -> None:
    for bad in (0.0, -0.1, 2.0, "fast"):
        with pytest.raises(MissionError, match=rf"plant\.settings\.{NAME}\.time_constant"):
            _with_tau(bad)
    assert plant_parameters(_with_tau(0.02), NAME)[ly.P_PLANT] == 0.02


def test_motor_speeds_follow_the_first_order_solution() -> None:
    """Held commands below the hover speed keep the quadrotor on its gear, so only the
    motors move: Ω(t) = c + (Ω0 - c) e^(-t/τ), with c saturated at the speed limits."""
    tau = 0.03
    m = _with_tau(tau)
    f = Flight(m, NAME)
    w0 = f.x[ly.NX : ly.NX + 4].copy()  # the hover speed, at rest
    cmd = np.array([150.0, 200.0, 0.0, 1000.0])  # two beyond the limits
    c = np.clip(cmd, m.quadrotor.rotor_speed_min, m.quadrotor.rotor_speed_max)
    u = np.zeros(ly.NU)
    u[ly.U_W : ly.U_W + 4] = cmd
    assert c[3] > 225.7  # rotor 4 spins above hover, the others pull less: still grounded
    n = 150
    f.fly(u, n)
    t = f.t
    assert t == pytest.approx(n * m.integration.control_period)
    # RK4 on this linear equation multiplies Ω - c by R(z) = 1 + z + z²/2 + z³/6 + z⁴/24,
    # z = -h/τ, at each step: exactly that, and the exact solution to RK4's error
    z = -m.integration.control_period / m.integration.substeps / tau
    R = 1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0
    steps = n * m.integration.substeps
    np.testing.assert_allclose(f.x[ly.NX : ly.NX + 4], c + (w0 - c) * R**steps, rtol=1e-13)
    np.testing.assert_allclose(f.x[ly.NX : ly.NX + 4], c + (w0 - c) * np.exp(-t / tau), rtol=1e-8)
    assert f.flags[ly.F_QGROUND] == 1


def test_its_forces_are_the_design_models_at_the_actual_speeds() -> None:
    rng = np.random.default_rng(7)
    m = _with_tau(0.04)
    P = plant_parameters(m, NAME)
    x, _ = initial_state(m, NAME, P)
    x[ly.RQ + 2] = 1.0
    x[ly.VQ : ly.VQ + 3] = rng.normal(size=3)
    x[ly.OMG : ly.OMG + 3] = rng.normal(size=3)
    speeds = rng.uniform(150.0, 300.0, 4)
    x[ly.NX : ly.NX + 4] = speeds
    cmd = rng.uniform(150.0, 300.0, 4)
    u, h, wind = np.zeros(ly.NU), np.array([1.0, 0.7, 1.0, 1.0]), np.array([1.0, -2.0, 0.5])
    P[ly.P_CDA_Q] = 0.01  # the airframe's drag too
    dx = np.zeros(x.size)
    pl.rhs(x, cmd, u, P, pl.MODEL_IDS[NAME], False, True, dx, wind, h)
    dx_design = np.zeros(ly.NX)
    pl.rhs(x[: ly.NX], speeds, u, P, pl.MODEL_IDS["design"], False, True, dx_design, wind, h)
    np.testing.assert_array_equal(dx[: ly.NX], dx_design)
    np.testing.assert_allclose(dx[ly.NX :], (cmd - speeds) / 0.04, rtol=1e-14)
    w, U = pl.actual_rotors(x, cmd, u, P, pl.MODEL_IDS[NAME], wind, h)
    np.testing.assert_array_equal(w, speeds)
    assert U == pytest.approx(m.quadrotor.thrust_coefficient * (h * speeds**2).sum(), rel=1e-14)


def _load_path(r) -> np.ndarray:
    ts = r.timeseries()
    t, keep = np.unique(ts["t"], return_index=True)
    grid = np.arange(0.0, r.t_final, 0.01)
    return np.stack([np.interp(grid, t, ts[f"{a}_L"][keep]) for a in "xyz"], axis=1)


def test_the_flight_tends_to_the_design_models_as_the_time_constant_goes_to_zero() -> None:
    """The paper's mission with the paper's gains: the load's path departs from the
    design model's in proportion to τ (a first-order lag), and flies ok while τ is small
    (it crashes from 10 ms on, docs/architecture.md)."""
    m = default_mission().with_updates({"integration.substeps": 4})
    ref = _load_path(fly(m, model="design"))
    dev = {}
    for tau in (1e-3, 2e-3):
        r = fly(_with_tau(tau, m), model=NAME)
        assert r.ok, r.status
        p = _load_path(r)
        n = min(len(p), len(ref))
        dev[tau] = float(np.abs(p[:n] - ref[:n]).max())
    assert 0.0 < dev[1e-3] < 1e-4  # m
    assert 1.6 < dev[2e-3] / dev[1e-3] < 2.4  # linear in τ


@pytest.mark.slow
def test_the_loop_analysis_predicts_which_gains_crash_it() -> None:
    """At τ = 50 ms the paper's taut loop has unstable poles and its flight crashes in
    the transport; the motor-aware set's loop is stable and its flight ends ok."""
    from slungload.analysis.margins import mission_margins
    from slungload.gainsets import load_gain_set, with_gains

    for gains, stable in (("paper", False), ("os4-motor-aware", True)):
        m = with_gains(_with_tau(0.05), load_gain_set(gains))
        res = mission_margins(m, NAME)
        taut = next(t for t in res["trims"] if t["trim"] == "taut-hover")
        assert taut["stable"] is stable, gains
        r = fly(m, model=NAME)
        assert r.ok is stable, (gains, r.status)
        if not stable:
            assert r.t_final > r.t_switch  # it went wrong after the switch to the load's laws
