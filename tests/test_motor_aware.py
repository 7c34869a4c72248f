"""The motor-aware controller (controllers/motor_aware.py, docs/motor-aware.md): what it
claims, checked along simulated trajectories, and that the paper's controller is
untouched by it."""

from __future__ import annotations

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.config import MissionError
from slungload.controllers.motor_aware import carry_integral, lead_commands_into
from slungload.models import layout as ly
from slungload.simulation import kernel as kn
from slungload.simulation.packing import gain_vector, physical_parameters

AWARE = {"controller.name": "motor-aware", "gains.table_values": "k"}
# moderate gains that fly the design and slow models (the shipped OS4 set is tested in
# test_gainsets.py)
GAINS = {
    "gains.pull.k_p": 12.0,
    "gains.pull.k_d": 5.0,
    "gains.pull.k_i": 3.0,
    "gains.pull.k_psi_R": 4.0,
    "gains.pull.k_E_psi_R": 7.6,
    "gains.pull.C_psi_R": 11.8,
    "gains.transport.k_p": 6.0,
    "gains.transport.k_d": 5.0,
    "gains.transport.k_i": 2.0,
    "gains.transport.k_psi_L": 0.4,
    "gains.transport.k_E_psi_L": 1.2,
    "gains.transport.C_psi_L": 0.84,
    "gains.transport.k_psi_R": 4.0,
    "gains.transport.k_E_psi_R": 7.6,
    "gains.transport.C_psi_R": 11.8,
}


def aware(**extra):
    return default_mission().with_updates({**AWARE, **GAINS, **extra})


def xs(r):
    """The logged states (rows of the layout's ``x``)."""
    return r.log[:, kn.L_X : kn.L_X + ly.NX]


@pytest.mark.parametrize("key,value", [("gains.motor.lead", 3.0), ("gains.pull.k_i", 1.0)])
def test_the_papers_controller_refuses_the_motor_aware_gains(key, value):
    with pytest.raises(MissionError, match=f"{key}: only the motor-aware controller uses it"):
        default_mission().with_updates({key: value})
    aware(**{key.replace("gains.", "gains."): value})  # accepted under its name


def test_under_the_papers_name_the_kernel_sees_none_of_it():
    G = gain_vector(default_mission().with_updates({"gains.transport.k_i": 2.0}))
    assert G[ly.G_MOTOR_AWARE] == G[ly.G_LEAD] == G[ly.G_KI_Q] == G[ly.G_CLIMB_LOSS] == 0.0
    G = gain_vector(aware(**{"gains.motor.lead": 4.0, "gains.motor.climb_thrust_loss": 0.9}))
    assert (G[ly.G_MOTOR_AWARE], G[ly.G_LEAD], G[ly.G_KI_Q]) == (1.0, 4.0, 3.0)
    assert G[ly.G_CLIMB_LOSS] == 0.9 and G[ly.G_TAU_M] == 0.12


def test_lead_command_is_ma1_and_saturates_at_the_speed_limits():
    m = aware(**{"gains.motor.lead": 4.0, "gains.motor.lead_yaw": 4.0})
    Pc, G = physical_parameters(m), gain_vector(m)
    x = np.zeros(ly.NX)
    x[ly.CM : ly.CM + 4] = [200.0, 220.0, 30.0, 330.0]
    w = np.array([210.0, 215.0, 24.0, 340.0])
    sat = lead_commands_into(x, Pc, G, w)
    # c = ω̂ + K (ω_d - ω̂): 240, 200; 30 + 4 (24 - 30) = 6 -> the lower limit; 370 -> upper
    np.testing.assert_allclose(w, [240.0, 200.0, Pc[ly.P_WMIN], Pc[ly.P_WMAX]])
    assert sat


def test_with_the_motor_it_assumes_the_controllers_model_is_the_motor():
    """A first-order motor of the controller's own time constant, unquantised: the
    model ω̂ and the rotor speed obey the same ODE under the same held command, so their
    difference decays exactly as exp(-t/τ) from its start (the hover speeds of the
    controller's c_T and of the OS4 rotors differ by 0.4 %)."""
    tau = 0.12
    m = aware(
        **{
            "gains.motor.lead": 4.0,
            "gains.motor.time_constant": tau,
            "os4.motor": "first-order",
            "os4.motor_time_constant": tau,
            "os4.quantise": False,
            "integration.stop_time": 2.0,
        }
    )
    r = fly(m, model="os4")
    assert r.ok
    t = r.log[:, kn.L_T]
    w_hat = xs(r)[:, ly.CM : ly.CM + 4]
    w = r.log[:, kn.L_WACT : kn.L_WACT + 4]
    d0 = w_hat[0] - w[0]
    assert np.all(np.abs(d0) > 0.5)  # they start apart
    want = d0[None, :] * np.exp(-t / tau)[:, None]
    np.testing.assert_allclose(w_hat - w, want, rtol=0, atol=1e-8 * np.abs(d0).max())


def test_the_lead_speeds_the_rotors_up_k_times():
    """Unsaturated, ω̂ follows the allocation's ω_d with the time constant τ/K: over one
    control period with ω_d held, ω̂ - ω_d shrinks by exp(-K dt/τ)... measured through the
    rotor speeds of a first-order OS4 motor after a step in the pull reference."""
    tau, K = 0.12, 4.0
    m = aware(
        **{
            "gains.motor.lead": K,
            "os4.motor": "first-order",
            "os4.motor_time_constant": tau,
            "os4.quantise": False,
            "integration.stop_time": 0.5,
        }
    )
    r = fly(m, model="os4")
    dt = m.integration.control_period
    w_cmd = r.log[:, kn.L_U + ly.U_W : kn.L_U + ly.U_W + 4]
    w_hat = xs(r)[:, ly.CM : ly.CM + 4]
    # the command is ω̂ + K (ω_d - ω̂) at each period's start: ω_d = ω̂ + (c - ω̂)/K, and
    # τ dω̂/dt = c - ω̂ gives ω̂(t + dt) = c + (ω̂ - c) exp(-dt/τ) exactly
    t = r.log[:, kn.L_T]
    ticks = np.flatnonzero(np.isclose((t / dt) - np.round(t / dt), 0.0, atol=1e-9))
    ticks = ticks[np.diff(np.r_[ticks, len(t)]) > 0]
    a, b = ticks[10:200], ticks[11:201]
    ok = np.isclose(t[b] - t[a], dt)
    a, b = a[ok], b[ok]
    pred = w_cmd[a] + (w_hat[a] - w_cmd[a]) * np.exp(-dt / tau)
    np.testing.assert_allclose(w_hat[b], pred, rtol=1e-10)


def test_carry_integral_asks_the_transport_for_the_same_force():
    m = aware()
    Pc, G = physical_parameters(m), gain_vector(m)
    x = np.zeros(ly.NX)
    x[ly.XI : ly.XI + 3] = [0.01, -0.02, 0.03]
    force = Pc[ly.P_MQ] * G[ly.G_KI_Q] * x[ly.XI : ly.XI + 3]
    carry_integral(x, G, Pc, 0.0)
    np.testing.assert_allclose(
        (Pc[ly.P_MQ] + Pc[ly.P_ML]) * G[ly.G_KI_L] * x[ly.XI : ly.XI + 3], force, rtol=1e-14
    )
    G0 = gain_vector(default_mission())  # the paper's: nothing changes
    y = x.copy()
    carry_integral(y, G0, Pc, 0.0)
    np.testing.assert_array_equal(y, x)


WIND = {"wind.steady": [2.0, -1.0, 0.0], "quadrotor.drag_area": 0.05, "load.drag_area": 0.005}


def test_steady_wind_leaves_no_steady_quadrotor_error_in_the_pull():
    """A steady 2.2 m/s wind drags the quadrotor (drag area 0.05 m²) over a 30 s pull on
    the design model (no motor lag: no lead). Late in the pull, where the path has nearly
    stopped and the drag is nearly constant, the integral has taken it up: under 1 mm
    (measured 0.2-0.6 mm, the path still creeping), where the paper's laws keep 47 mm."""
    wind = {**WIND, "pull.duration": 30.0, "integration.stop_time": 26.0}
    err = {}
    for name, m in (("aware", aware(**wind)), ("paper", default_mission().with_updates(wind))):
        r = fly(m, model="design")
        assert r.ok and [e.kind for e in r.events] == ["takeoff"]  # pulling, cable slack
        ts = r.timeseries()
        late = ts["t"] > 20.0
        e = np.sqrt(sum((ts[f"{c}_Q"] - ts[f"{c}_Qd"]) ** 2 for c in "xyz"))
        err[name] = float(np.max(e[late]))
    assert err["aware"] < 1e-3 and err["paper"] > 2e-2, err


def shipped_on_the_design_model(**extra):
    """The shipped os4-motor-aware set without what only OS4 needs (its lead, its command
    grid, its climb loss): the design model's rotors follow their commands at once."""
    from slungload.gainsets import load_gain_set, with_gains

    off = {
        "gains.motor.lead": 1.0,
        "gains.motor.lead_yaw": 1.0,
        "gains.motor.command_step": 0.0,
        "gains.motor.command_offset": 0.0,
        "gains.motor.climb_thrust_loss": 0.0,
    }
    return with_gains(default_mission(), load_gain_set("os4-motor-aware")).with_updates(
        {**off, **extra}
    )


def test_steady_wind_leaves_no_steady_load_error_in_the_transport():
    """The same wind on the quadrotor and the load (0.005 m²), the load hanging from the
    start, the shipped transport gains: the integral brings the error after a 25 s hold
    under 0.1 mm; the paper's transport (no integral) keeps centimetres."""
    from conftest import hanging_state

    wind = {**WIND, "transport.hold": 25.0}
    x0, f0 = hanging_state(rL=(-0.5, -0.2, 1.0))
    x0[ly.CF : ly.CF + 3] = [0.0, 0.0, 1.0]
    r = fly(shipped_on_the_design_model(**wind), model="design", initial_state=(x0, f0))
    assert r.ok
    final = r.metrics(conditions=False)["transport"]["final_load_error_m"]
    paper = fly(
        default_mission().with_updates(wind),
        model="design",
        initial_state=hanging_state(rL=(-0.5, -0.2, 1.0)),
    )
    final_p = paper.metrics(conditions=False)["transport"]["final_load_error_m"]
    assert final < 1e-4 and final_p > 1e-2, (final, final_p)


def test_on_the_slow_model_the_pull_error_obeys_the_pid_law_exactly():
    """Ideal attitude and thrust (Sec. 4.4): the quadrotor's acceleration is the law's,
    r̈ = r̈_d - k_d ė - k_p e - k_i ξ (eq. 33 with integral action), at every logged state,
    so e''' + k_d ë + k_p ė + k_i e = 0, Hurwitz when k_d k_p > k_i."""
    m = aware(**{"integration.stop_time": 7.0})
    r = fly(m, model="slow")
    assert r.ok
    g = m.gains.pull
    assert g.k_d * g.k_p > g.k_i
    from slungload.trajectories import evaluate

    X = xs(r)
    t = r.log[:, kn.L_T]
    cpull = r.pull_coefficients if hasattr(r, "pull_coefficients") else None
    from slungload.simulation.mission import pack

    a = pack(m, "slow")
    worst = 0.0
    Pc = a["Pc"]
    for k in range(0, len(t), 97):
        ref = evaluate(a["cpull"], float(a["Tpull"]), float(t[k]), 2)
        e = X[k, ly.RQ : ly.RQ + 3] - ref[0]
        ev = X[k, ly.VQ : ly.VQ + 3] - ref[1]
        want = ref[2] - g.k_d * ev - g.k_p * e - g.k_i * X[k, ly.XI : ly.XI + 3]
        U = r.log[k, kn.L_U + ly.U_UD]
        qz = r.log[k, kn.L_U + ly.U_QZD : kn.L_U + ly.U_QZD + 3]
        acc = U * qz / Pc[ly.P_MQ] - np.array([0.0, 0.0, Pc[ly.P_G]])
        worst = max(worst, float(np.abs(acc - want).max()))
    assert cpull is None or cpull is not None
    assert worst < 1e-9


def test_the_lead_leaves_the_yaw_mode_to_its_own_factor():
    m = aware(**{"gains.motor.lead": 4.0, "gains.motor.lead_yaw": 1.5})
    Pc, G = physical_parameters(m), gain_vector(m)
    x = np.zeros(ly.NX)
    x[ly.CM : ly.CM + 4] = 230.0
    s = np.array([1.0, -1.0, 1.0, -1.0])
    for mode, factor in ((np.ones(4), 4.0), (s, 1.5), (np.array([1.0, 0, -1.0, 0]), 4.0)):
        w = 230.0 + 2.0 * mode
        lead_commands_into(x, Pc, G, w)
        np.testing.assert_allclose(w - 230.0, 2.0 * factor * mode, rtol=1e-12, atol=1e-12)


def test_commands_on_the_byte_grid_reach_the_motors_unchanged():
    """With [S1]'s byte as the command's resolution, every command is a whole byte, so
    the plant's motor module (which rounds to the byte) gets exactly what the model
    integrates."""
    from slungload.models.os4 import motor_input
    from slungload.simulation.packing import os4_parameters

    m = aware(**{"gains.motor.lead": 6.0, "gains.motor.command_step": 2.7542,
                 "gains.motor.command_offset": 3.627, "integration.stop_time": 1.0})  # fmt: skip
    P = os4_parameters(m)
    r = fly(m, model="os4")
    assert r.ok
    c = r.log[:, kn.L_U + ly.U_W : kn.L_U + ly.U_W + 4]
    b = (c + P[ly.P_SHI]) / P[ly.P_SLO]
    np.testing.assert_allclose(b, np.round(b), atol=1e-9)
    for row in c[::97]:
        np.testing.assert_allclose(P[ly.P_SLO] * motor_input(row, P) - P[ly.P_SHI], row, atol=1e-9)


def test_the_attitude_identity_eq40_holds_for_the_filtered_command():
    """Transport on the design model with the shipped set's command filter (no lead: no
    motors), started with an attitude error, the controller evaluated at every RK stage:
    the attitude law's V̇ = -k C ψ_R - k_E |E|² holds along the flight for R_c, whose Ω_c
    and Ω̇_c are the filter's exact rates (MA3)."""
    from conftest import hanging_state, rotation
    from test_lyapunov import fd_check

    m = shipped_on_the_design_model(
        **{
            "transport.duration": 3.0,
            "integration.continuous_control": True,
            "gains.motor.torque_observer": 0.0,  # (its estimate is a torque eq. 40 omits)
        }
    )
    assert m.gains.motor.command_filter_frequency > 0.0
    x0, f0 = hanging_state(rL=(-0.5, -0.2, 1.0), R=rotation([1.0, -0.5, 0.3], 0.4))
    x0[ly.CF : ly.CF + 3] = [0.0, 0.0, 1.0]
    r = fly(m, model="design", initial_state=(x0, f0))
    assert r.ok
    ts = r.timeseries()
    dV, rhs, V = fd_check(ts, 1, "V_psi_R", "Vdot_psi_R_rhs", m.integration.control_period)
    assert len(dV) > 2500 and V[0] > 0.01
    assert np.max(np.abs(dV - rhs)) < 1e-6 * np.max(np.abs(rhs))
    assert np.all(rhs <= 0.0)


def test_the_controller_reads_its_own_states_undelayed():
    """With a sensor delay, the measured position is the delayed one, but the controller's
    own states (the integral, the lead's motor model, the command filter) are read as
    they are now: they are its memory, not a measurement."""
    from slungload.models.sensors import measure, start_sensors
    from slungload.simulation.packing import settings_vector

    S = settings_vector(aware(**{"sensors.delay": 0.003}), "design")
    x = np.zeros(ly.NX)
    buf = start_sensors(x, S)
    for tick in range(3):
        x = x + 1.0  # every slot moves each period
        xm = measure(x, buf, tick, S)
    np.testing.assert_array_equal(xm[ly.XI : ly.CF + 6], x[ly.XI : ly.CF + 6])
    assert np.all(xm[ly.RQ : ly.RQ + 3] < x[ly.RQ : ly.RQ + 3])


TAKE_UP = {"gains.motor.take_up_gap": 0.003, "gains.motor.take_up_speed": 0.0005}


def test_a_take_up_gap_needs_its_speed_and_the_motor_aware_controller():
    with pytest.raises(MissionError, match="gains.motor.take_up_speed: must be > 0 when"):
        aware(**{"gains.motor.take_up_gap": 0.003})
    with pytest.raises(MissionError, match="take_up_speed: must be > 0 when take_up_gap > 0 and 0"):
        aware(**{"gains.motor.take_up_speed": 0.001})
    with pytest.raises(MissionError, match="gains.motor.take_up_gap: only the motor-aware"):
        default_mission().with_updates(TAKE_UP)
    m = aware(**TAKE_UP)
    assert m.take_up_s == pytest.approx(12.0)  # twice the gap at 0.5 mm/s
    assert m.longest_flight_s == pytest.approx(8.0 + 12.0 + 20.0)


def test_the_take_up_reference_climbs_from_the_shortened_path_end():
    """The pull path ends the gap short of L above the load and is at rest there; after
    T_pull the reference climbs at the take-up speed, and the integrator's reference (the
    tuple version) is the same point."""
    from slungload.controllers.mission import pull_position_t, pull_reference_into
    from slungload.simulation.mission import pack, pull_path

    m = aware(**TAKE_UP)
    path = pull_path(m)
    rL = np.array(m.load.position)
    assert np.allclose(path.end, rL + [0.0, 0.0, 1.0 - 0.003], atol=1e-15)
    a = pack(m, "design")
    Tp = float(a["Tpull"])
    for t, climbed in ((Tp - 1.0, None), (Tp, 0.0), (Tp + 4.0, 0.002)):
        ref = np.empty((5, 3))
        pull_reference_into(a["cpull"], Tp, a["M"], t, ref)
        assert np.allclose(pull_position_t(a["cpull"], Tp, a["M"], t), ref[0], rtol=0, atol=1e-15)
        if climbed is not None:
            assert np.allclose(ref[0], path.end + [0.0, 0.0, climbed], rtol=0, atol=1e-12)
            assert np.allclose(ref[1], [0.0, 0.0, 0.0005 if t > Tp else 0.0], rtol=0, atol=1e-12)
            # acceleration and jerk vanish at the end (round-off at T_pull); the snap of a
            # minimum-snap path need not
            assert np.allclose(ref[2:4], 0.0, rtol=0, atol=1e-10)
    # without the take-up the reference holds the path's end after T_pull
    a0 = pack(aware(), "design")
    ref = np.empty((5, 3))
    pull_reference_into(a0["cpull"], Tp, a0["M"], Tp + 4.0, ref)
    assert np.allclose(ref[0], pull_path(aware()).end, atol=1e-15) and np.all(ref[1:] == 0.0)


def test_with_the_take_up_the_load_leaves_the_surface_once():
    """The paper's path to L pulls the cable taut at the path's speed and the load hops;
    with the take-up the cable tightens at 0.5 mm/s: one jerk, too gentle to throw the
    load (the load's share of it under integration.resting_speed), then the tension
    takes the load's weight on the surface and the load lifts off once (the design
    model, the shipped gains as in shipped_on_the_design_model, the lift ramp off)."""
    m = shipped_on_the_design_model(**TAKE_UP, **{"gains.motor.lift_ramp": 0.0})
    r = fly(m, model="design")
    assert r.ok
    kinds = [e.kind for e in r.events]
    assert kinds.count("taut") == 1 and kinds.count("liftoff") == 1
    assert "landing" not in kinds and "slack" not in kinds
    jerk = next(e for e in r.events if e.kind == "taut")
    mQ, mL = m.quadrotor.mass, m.load.mass
    assert 0.0 < jerk.speed_along_cable * mQ / (mQ + mL) < m.integration.resting_speed
    assert m.pull.duration < jerk.t < m.pull.duration + m.take_up_s  # in the take-up
    ts = r.timeseries()
    lift = next(e for e in r.events if e.kind == "liftoff").t
    # taut on the surface: the tension carries part of the weight, the surface the rest
    on = (ts["t"] >= jerk.t) & (ts["t"] <= lift) & (ts["mode"] == 1) & (ts["load_on_ground"] == 1)
    T, N = ts["tension"][on], ts["normal_force"][on]
    assert on.sum() >= 2 and np.all(T > 0.0)
    assert np.allclose(T + N, mL * m.environment.gravity, rtol=1e-12)
    # and the load leaves when the tension passes its weight (design model: the next period)
    assert T[-1] > mL * m.environment.gravity and lift - jerk.t <= m.integration.control_period


def test_the_lift_ramp_blends_the_thrust_in_from_the_quadrotors_weight():
    """MA4: at the jerk the thrust is m_Q g, it reaches the load law's after the ramp,
    and the quintic blend has no slope at either end."""
    from slungload.controllers.motor_aware import lift_ramp_thrust

    G = gain_vector(aware(**{"gains.motor.lift_ramp": 0.2}))
    mQ, g, U = 0.65, 9.81, 7.9
    f = [lift_ramp_thrust(U, t, mQ, g, G) for t in np.linspace(0.0, 0.25, 251)]
    assert f[0] == mQ * g and f[200] == U and f[-1] == U
    assert np.all(np.diff(f) >= 0.0)  # monotone from the one to the other
    h = 1e-6
    for t in (0.0, 0.2 - h):
        slope = (lift_ramp_thrust(U, t + h, mQ, g, G) - lift_ramp_thrust(U, t, mQ, g, G)) / h
        assert abs(slope) < 1e-3
    assert lift_ramp_thrust(U, 0.1, mQ, g, G) == pytest.approx(0.5 * (mQ * g + U), rel=1e-12)
    G0 = gain_vector(aware())
    assert lift_ramp_thrust(U, 0.0, mQ, g, G0) == U  # off


def test_with_the_lift_ramp_the_tension_builds_on_the_surface():
    """The take-up and a 0.2 s ramp on the design model: after the jerk the load rests
    while the tension rises, and it lifts off once the tension passes its weight, tens of
    milliseconds later instead of in the next period."""
    m = shipped_on_the_design_model(**TAKE_UP, **{"gains.motor.lift_ramp": 0.2})
    r = fly(m, model="design")
    assert r.ok
    kinds = [e.kind for e in r.events]
    assert kinds.count("taut") == 1 and kinds.count("liftoff") == 1 and "landing" not in kinds
    jerk = next(e for e in r.events if e.kind == "taut").t
    lift = next(e for e in r.events if e.kind == "liftoff").t
    assert 0.02 < lift - jerk < 0.2
    ts = r.timeseries()
    on = (ts["t"] > jerk) & (ts["t"] < lift) & (ts["load_on_ground"] == 1)
    T = ts["tension"][on]
    assert on.sum() > 10 and np.all(np.diff(T) > -1e-9) and T[-1] < m.load.mass * 9.81 + 1e-6


def _rates_under_varying_commands(x, t, G, Pc, base, amp):
    """The controller states' rates (``state_rates_into``) with the rotor commands
    ``base + amp sin(ω_i t)`` (rad/s): what drives the synthetic trajectories below."""
    from slungload.controllers.motor_aware import state_rates_into

    u = np.zeros(ly.NU)
    u[ly.U_W : ly.U_W + 4] = base + amp * np.sin(np.array([1.0, 2.3, 3.1, 0.7]) * t)
    dx = np.zeros(ly.NX)
    state_rates_into(x, u, G, Pc, dx)
    return dx


def test_the_torque_observer_converges_at_its_bandwidth_along_a_trajectory():
    """MA5 along a trajectory: a rigid body ``J Ω̇ = τ + d - Ω × JΩ`` whose rotors follow
    the controller's own motor model (``τ`` = eq. 1 at ``ω̂``), driven by varying rotor
    commands, with a constant body torque ``d``; integrated by DOP853 with the observer's
    rates from ``state_rates_into``: its estimate is exactly ``d + (d̂(0) - d) e^{-ℓt}``
    while the body tumbles."""
    from scipy.integrate import solve_ivp

    from slungload.controllers.motor_aware import torque_estimate
    from slungload.models.design import rotor_wrench

    ell = 5.0
    m = aware(**{"gains.motor.torque_observer": ell})
    G, Pc = gain_vector(m), physical_parameters(m)
    J = Pc[ly.P_JXX : ly.P_JXX + 3]
    d = np.array([-0.12, 0.05, 0.01])  # N m

    def state(y):
        x = np.zeros(ly.NX)
        x[ly.OMG : ly.OMG + 3] = y[0:3]
        x[ly.CM : ly.CM + 4] = y[3:7]
        x[ly.XR : ly.XR + 3] = y[7:10]
        return x

    def f(t, y):
        x = state(y)
        dx = _rates_under_varying_commands(x, t, G, Pc, 230.0, 30.0)
        Om = y[0:3]
        Omdot = (rotor_wrench(x[ly.CM : ly.CM + 4], Pc)[1] + d - np.cross(Om, J * Om)) / J
        return np.concatenate([Omdot, dx[ly.CM : ly.CM + 4], dx[ly.XR : ly.XR + 3]])

    Om0 = np.array([0.5, -0.2, 0.3])
    y0 = np.concatenate([Om0, [225.0, 235.0, 220.0, 240.0], J * Om0])  # d̂(0) = 0
    sol = solve_ivp(f, (0.0, 2.0), y0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    assert sol.success
    for t in (0.1, 0.5, 1.0, 2.0):
        y = sol.sol(t)
        est = np.array(torque_estimate(state(y), tuple(y[0:3]), tuple(J), G))
        assert np.allclose(est, d * (1.0 - np.exp(-ell * t)), rtol=1e-8, atol=1e-11), t
    assert abs(sol.y[2, -1] - Om0[2]) > 0.1  # the body did move
    assert torque_estimate(state(y0), tuple(Om0), tuple(J), gain_vector(aware())) == (0, 0, 0)


def test_the_torque_observer_finds_a_weak_rotors_torque():
    """A rotor losing 30 % of its thrust (and of its drag torque: the design model's
    rotor then acts as if at √0.7 of its speed) 5 s into the hold at the target: 5 s later
    the estimate equals the torque the fault takes away, eq. 1 at the effective speeds
    less eq. 1 at the commanded ones, and the tilt is under 0.3 deg; without the observer
    the same gains lose the vehicle. (The controller's motor model is made fast, 5 ms: the
    design model's rotors have no lag.)"""
    from slungload.controllers.motor_aware import torque_estimate
    from slungload.models.design import rotor_wrench

    fault = {
        "motor_fault.rotor": 1,
        "motor_fault.thrust_loss": 0.3,
        "motor_fault.time": 8.0 + 20.0 + 5.0,  # the pull's 8 s (no take-up: the paper's)
        "transport.hold": 10.0,
        "gains.motor.take_up_gap": 0.0,
        "gains.motor.take_up_speed": 0.0,
        "gains.motor.time_constant": 0.005,
        "gains.motor.torque_observer": 5.0,  # (os4-motor-aware-observer's)
    }
    r = fly(shipped_on_the_design_model(**fault), "design")
    off = fly(
        shipped_on_the_design_model(**{**fault, "gains.motor.torque_observer": 0.0}), "design"
    )
    assert r.mission.gains.motor.torque_observer > 0.0
    assert r.ok and not off.ok
    ts = r.timeseries()
    P = physical_parameters(r.mission)
    w = np.array([ts[f"w{i}_cmd"][-1] for i in range(1, 5)])
    h = np.array([0.7, 1.0, 1.0, 1.0])
    d = rotor_wrench(w * np.sqrt(h), P)[1] - rotor_wrench(w, P)[1]
    assert np.linalg.norm(d) > 0.05  # N m: a large torque
    x = xs(r)[-1]
    J = tuple(P[ly.P_JXX : ly.P_JXX + 3])
    d_hat = np.array(torque_estimate(x, tuple(x[ly.OMG : ly.OMG + 3]), J, gain_vector(r.mission)))
    assert np.allclose(d_hat, d, rtol=0, atol=1e-2 * np.linalg.norm(d))
    assert ts["psi_R"][-1] < 1e-5  # under 0.3 deg of tilt


def _pair_observer_ode(m, f_ext, tau0, handoff=False, pull=False):
    """Quadrotor and load climbing and sinking together, tilted, their rotors following
    the controller's motor model and losing MA2's climb loss ``c q_z·v_Q``: ``ṗ =
    (U(ω̂) - c q_z·v_Q) R_33 - (m_Q+m_L) g + f``, with MA6's state (and, with
    ``handoff``, the load's vertical integral driven by the hand-off alone); ``tau0`` s
    into the transport at t = 0. With ``pull``: the quadrotor alone in the pull (cable
    slack, the load resting, ``p = m_Q ż_Q``, weight ``m_Q g``; the integral the
    quadrotor's), ``tau0`` s into the pull. Returns the state map, the right-hand side
    and the parameters."""
    from slungload.controllers.motor_aware import (
        force_observer_rate,
        integral_handoff_rate,
    )
    from slungload.models.design import rotor_wrench

    G, Pc = gain_vector(m), physical_parameters(m)
    mQ, mL, g = Pc[ly.P_MQ], Pc[ly.P_ML], Pc[ly.P_G]
    c = G[ly.G_CLIMB_LOSS]
    if pull:  # the pull, slack, the load resting, airborne; a tilt about y
        flags, mass, th = np.array([0, 0, 1, 0, 0]), mQ, 0.15
        ct, st = np.cos(th), np.sin(th)
        R = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
        vQ, base, amp = (-0.2, 0.1), 225.0, 35.0
    else:  # transport, taut, load off the surface; a fixed tilt about x (rad)
        flags, mass, th = np.array([1, 1, 0, 0, 0]), mQ + mL, 0.2
        ct, st = np.cos(th), np.sin(th)
        R = np.array([[1.0, 0.0, 0.0], [0.0, ct, -st], [0.0, st, ct]])
        vQ, base, amp = (0.3, -0.1), 235.0, 40.0

    def state(y):
        x = np.zeros(ly.NX)
        x[ly.ROT : ly.ROT + 9] = R.ravel()
        x[ly.VQ : ly.VQ + 3] = (*vQ, y[0])
        if not pull:
            x[ly.VL + 2] = y[0]
        x[ly.CM : ly.CM + 4] = y[1:5]
        x[ly.XF] = y[5]
        x[ly.XI + 2] = y[6]
        return x

    def rhs(t, y):
        x = state(y)
        dx = _rates_under_varying_commands(x, t, G, Pc, base, amp)
        vz = R[:, 2] @ x[ly.VQ : ly.VQ + 3]
        U = rotor_wrench(x[ly.CM : ly.CM + 4], Pc)[0] - c * vz
        pdot = U * R[2, 2] - mass * g + f_ext
        tau = tau0 + t
        dxi = integral_handoff_rate(x, flags, G, Pc, tau) if handoff else 0.0
        return np.concatenate(
            [[pdot / mass], dx[ly.CM : ly.CM + 4],
             [force_observer_rate(x, flags, G, Pc, tau), dxi]]
        )  # fmt: skip

    return state, rhs, G, Pc, flags


def test_the_force_observer_converges_at_its_bandwidth_along_a_trajectory():
    """MA6 along a trajectory (:func:`_pair_observer_ode`), integrated by DOP853 with the
    observer's rate: its estimate is exactly ``f (1 - e^{-ℓt})`` while the pair climbs and
    sinks. The climb loss is in the observer's model, which MA2's allocation adds: without
    it the observer takes the feedforward for a force and it is counted twice."""
    from scipy.integrate import solve_ivp

    from slungload.controllers.motor_aware import force_estimate

    ell, f_ext = 4.0, -0.37
    m = default_mission("os4").with_updates(
        {"gains.motor.force_observer": ell, "gains.motor.climb_thrust_loss": 0.89}
    )
    state, rhs, G, Pc, flags = _pair_observer_ode(m, f_ext, tau0=5.0)
    y0 = np.array([0.0, 230.0, 240.0, 225.0, 235.0, 0.0, 0.0])  # z(0) = p(0): estimate 0
    sol = solve_ivp(rhs, (0.0, 2.0), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    for t in (0.1, 0.5, 1.0, 2.0):
        est = force_estimate(state(sol.sol(t)), flags, G, Pc, 5.0 + t)
        assert est == pytest.approx(f_ext * (1.0 - np.exp(-ell * t)), rel=1e-8), t
    assert np.ptp(sol.y[0]) > 0.1  # it did climb and sink (m/s)


@pytest.mark.parametrize("gain_set", ["os4-motor-aware", "os4-state-feedback"])
def test_the_load_integral_hands_the_vertical_force_over_to_the_observer(gain_set):
    """MA6's hand-off: from the gate, with the observer already at ``f̂ = f``, the load's
    vertical integral moves by exactly ``-f / k_z`` while the estimate is blended in, so
    the vertical force the two ask for together, ``-k_z ξ_z - σ f̂``, is the same after the
    blend as before it (the integral's own rate left out). ``k_z`` is the transport's
    vertical integral gain: ``(m_Q + m_L) k_iL`` for eq. 19, the state feedback's thrust
    row on ``ξ_z`` for MA7 (read here from the gain set's file)."""
    from scipy.integrate import solve_ivp

    from slungload.controllers.motor_aware import (
        FOBS_BLEND_S,
        FOBS_GATE_S,
        force_compensated_thrust,
        force_estimate,
    )
    from slungload.gainsets import load_gain_set, with_gains

    ell, f_ext, xi0 = 5.0, 0.42, -0.05
    m = with_gains(default_mission(), load_gain_set(gain_set))
    m = m.with_updates({"gains.motor.force_observer": ell})
    state, rhs, G, Pc, flags = _pair_observer_ode(m, f_ext, tau0=FOBS_GATE_S, handoff=True)
    w0 = [230.0, 240.0, 225.0, 235.0]
    x0 = state(np.concatenate([[0.0], w0, [0.0, xi0]]))
    x0[ly.XF] = -f_ext / ell  # z = p - f / ℓ: the estimate is f from the start
    y0 = np.concatenate([[0.0], w0, [x0[ly.XF], xi0]])
    T = FOBS_BLEND_S + 0.3
    sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    if m.gains.motor.state_feedback is None:
        mp_ki = (Pc[ly.P_MQ] + Pc[ly.P_ML]) * G[ly.G_KI_L]
    else:
        from slungload.controllers.state_feedback import COORDS

        mp_ki = m.gains.motor.state_feedback[0][COORDS.index("XI_z")]  # K's thrust row on ξ_z
        assert abs(mp_ki - (Pc[ly.P_MQ] + Pc[ly.P_ML]) * G[ly.G_KI_L]) > 0.5  # a different one
    for t in (0.0, 0.2, FOBS_BLEND_S, T):
        x = state(sol.sol(t))
        tau = FOBS_GATE_S + t
        assert force_estimate(x, flags, G, Pc, tau) == pytest.approx(f_ext, rel=1e-8)
        # what the thrust loses to the estimate, as a vertical force: σ f̂
        comp = (1.0 - force_compensated_thrust(1.0, x, flags, G, Pc, tau)) * x[ly.ROT + 8]
        total = -mp_ki * x[ly.XI + 2] - comp
        assert total == pytest.approx(-mp_ki * xi0, rel=1e-8), t
    assert sol.y[6, -1] - xi0 == pytest.approx(-f_ext / mp_ki, rel=1e-8)


def test_the_force_observer_finds_a_heavier_loads_weight():
    """MA6 on the design model: a load 20 % heavier than the controller's model, hanging
    after the transport. The pair's vertical momentum obeys ``ṗ = U R_33 - (m_Q+m_L) g
    + f`` with ``f = -0.2 m_L g``; the estimate converges to it (within 0.5 % after a
    10 s hold at 3 rad/s), and the compensated thrust leaves a smaller load error than
    the same gains without it."""
    from slungload.controllers.motor_aware import force_estimate, force_observer_active
    from slungload.gainsets import load_gain_set, with_gains
    from slungload.simulation.packing import physical_parameters

    # the cascade's transport (os4-motor-aware; the default's state feedback carries no
    # separate load law to compare with)
    m = with_gains(default_mission(), load_gain_set("os4-motor-aware")).with_updates(
        {"gains.motor.force_observer": 3.0, "transport.hold": 10.0}
    )
    plant = m.with_updates({"load.mass": 1.2 * m.load.mass})
    r = fly(m, model="design", plant=plant)
    assert r.ok
    x = r.log[-1, kn.L_X : kn.L_X + ly.NX]
    flags = np.array([1, 1, 0, 0, 0])
    Gn, Pc = gain_vector(m), physical_parameters(m)
    tau = r.t_final - r.t_switch
    assert force_observer_active(flags, Gn, tau)
    f = force_estimate(x, flags, Gn, Pc, tau)
    expected = -0.2 * m.load.mass * m.environment.gravity
    assert f == pytest.approx(expected, rel=5e-3)
    # idle (load resting, or the pull) it estimates nothing and changes no thrust
    assert force_estimate(x, np.array([0, 0, 1, 0, 0]), Gn, Pc, tau) == 0.0
    assert force_estimate(x, flags, Gn, Pc, 0.5) == 0.0  # the pick-up's first second
    off = fly(m.with_updates({"gains.motor.force_observer": 0.0}), model="design", plant=plant)
    e_on = r.metrics()["transport"]["max_load_error_m"]
    e_off = off.metrics()["transport"]["max_load_error_m"]
    assert e_on < e_off


def test_the_pull_force_observer_converges_at_its_bandwidth_along_a_trajectory():
    """MA6 in the pull, along a trajectory of the quadrotor alone (its climb loss beyond
    MA2's as a constant ``f``): the estimate is exactly ``f (1 - e^{-ℓ t})``, at the pull's
    own bandwidth (the transport's observer is off); before the gate, on the ground or
    with a taut cable it estimates nothing."""
    from scipy.integrate import solve_ivp

    from slungload.controllers.motor_aware import FOBS_PULL_GATE_S, force_estimate

    ell, f_ext = 8.0, -0.61
    m = default_mission("os4").with_updates(
        {"gains.motor.force_observer": 0.0, "gains.motor.force_observer_pull": ell}
    )
    state, rhs, G, Pc, flags = _pair_observer_ode(m, f_ext, FOBS_PULL_GATE_S + 1.0, pull=True)
    y0 = np.array([0.0, 220.0, 230.0, 215.0, 228.0, 0.0, 0.0])
    sol = solve_ivp(rhs, (0.0, 1.5), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    for t in (0.1, 0.5, 1.5):
        x = state(sol.sol(t))
        est = force_estimate(x, flags, G, Pc, FOBS_PULL_GATE_S + 1.0 + t)
        assert est == pytest.approx(f_ext * (1.0 - np.exp(-ell * t)), rel=1e-8), t
    assert np.ptp(sol.y[0]) > 0.05
    x = state(sol.sol(1.5))
    assert force_estimate(x, flags, G, Pc, 0.5 * FOBS_PULL_GATE_S) == 0.0
    for other in ([0, 0, 1, 0, 1], [0, 1, 1, 0, 0]):  # on its landing gear; taut
        assert force_estimate(x, np.array(other), G, Pc, 2.0) == 0.0


def test_the_pull_observer_hands_over_from_the_integral_and_into_the_transport():
    """In the pull, from the gate with the estimate already ``f``, the quadrotor's
    vertical integral moves by exactly ``-f / (m_Q k_iQ)`` while the estimate is blended
    in, the two together asking for the same vertical force; at the switch
    (:func:`carry_integral`) the transport's vertical integral asks for that same force:
    ``k_z ξ_z = m_Q k_iQ ξ_Qz + σ f̂``."""
    from scipy.integrate import solve_ivp

    from slungload.controllers.motor_aware import (
        FOBS_BLEND_S,
        FOBS_PULL_GATE_S,
        force_compensated_thrust,
        vertical_integral_gain,
    )

    ell, f_ext, xi0 = 6.0, 0.33, 0.02
    m = default_mission("os4").with_updates({"gains.motor.force_observer_pull": ell})
    state, rhs, G, Pc, flags = _pair_observer_ode(
        m, f_ext, FOBS_PULL_GATE_S, handoff=True, pull=True
    )
    mq_ki = Pc[ly.P_MQ] * G[ly.G_KI_Q]
    assert mq_ki > 0.0
    w0 = [230.0, 240.0, 225.0, 235.0]
    y0 = np.concatenate([[0.0], w0, [-f_ext / ell, xi0]])  # z = p - f / ℓ: f̂ = f
    T = FOBS_BLEND_S + 0.3
    sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    for t in (0.0, 0.2, FOBS_BLEND_S, T):
        x = state(sol.sol(t))
        comp = 1.0 - force_compensated_thrust(1.0, x, flags, G, Pc, FOBS_PULL_GATE_S + t)
        total = -mq_ki * x[ly.XI + 2] - comp * x[ly.ROT + 8]
        assert total == pytest.approx(-mq_ki * xi0, rel=1e-8), t
    x = state(sol.sol(T))
    assert x[ly.XI + 2] - xi0 == pytest.approx(-f_ext / mq_ki, rel=1e-8)
    before = -mq_ki * x[ly.XI + 2] - f_ext  # what the pull asks for at its end (σ = 1)
    carry_integral(x, G, Pc, FOBS_PULL_GATE_S + T)
    assert -vertical_integral_gain(G, Pc) * x[ly.XI + 2] == pytest.approx(before, rel=1e-8)
