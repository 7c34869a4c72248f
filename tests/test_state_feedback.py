"""The taut-phase state feedback (MA7) and its LQR design (issue 16).

- the LQR loop on the plant it was designed on has Kalman's margins (at least 60° of
  phase and a gain reduction to 1/2 tolerated per channel), read by the same sampled-loop
  tools as the shipped controller, and the sampled closed loop has the design's poles;
- the reduction that folds the motors into the lead's model refuses a plant whose motors
  are not that model;
- the compiled law linearises to exactly ``-K`` in the margins' chart;
- on the design model the law's reference state and wrench are the exact inverse
  dynamics of the load's path: the taut dynamics at that state and wrench give the path's
  acceleration and the reference's angular acceleration (constructed here independently,
  from an analytic path and finite differences);
- the mission file's gain is checked before any work.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.analysis import margins as mg
from slungload.analysis.state_feedback import (
    gain_on_chart,
    load_outputs,
    lqr_gain,
    motor_model_reduction,
)
from slungload.config import MissionError, mission_from_dict
from slungload.config.schema import STATE_FEEDBACK_COORDS
from slungload.controllers import state_feedback as sf
from slungload.controllers.state_feedback import (
    COORDS,
    N_COORDS,
    STATE_FEEDBACK_ROWS,
    state_feedback_into,
)
from slungload.gainsets import load_gain_set, with_gains
from slungload.geometry import desired_rotation
from slungload.models import layout as ly
from slungload.models.contact import constrained_accelerations
from slungload.simulation.mission import pack

#: Bryson scales of the shipped set's design (studies/taut_lqr.py START with its update)
SCALES = {
    "x_Q": 0.05, "y_Q": 0.05, "z_Q": 0.02, "vx_Q": 0.3, "vy_Q": 0.3, "vz_Q": 0.3,
    "eta": 0.05, "nu": 0.08, "delta": 0.1, "Omega": 1.0, "XI": 0.07, "lead": 30.0,
}  # fmt: skip
INPUTS = (0.5, 0.01, 0.01, 0.01)


def _mission_dict(time_constant: float | None = None) -> dict:
    """os4-motor-aware (the cascade) with the filter and the observers off, on first-order
    motors of the lead's time constant (or ``time_constant``, s)."""
    m = with_gains(default_mission(), load_gain_set("os4-motor-aware"))
    d = m.model_dump(mode="json")
    mot = d["gains"]["motor"]
    mot["command_filter_frequency"] = 0.0
    mot["torque_observer"] = 0.0
    mot["force_observer"] = 0.0
    tc = mot["time_constant"] if time_constant is None else time_constant
    d["plant"]["settings"] = {"first-order-motors": {"time_constant": tc}}
    return d


@pytest.fixture(scope="module")
def design():
    """The taut hover of first-order motors with the lead's time constant, and its LQR."""
    lin = mg.linearise(mission_from_dict(_mission_dict()), "first-order-motors", "taut-hover")
    return lin, lqr_gain(lin, SCALES, INPUTS)


def test_the_coordinates_are_the_charts_and_the_schemas():
    assert N_COORDS == STATE_FEEDBACK_COORDS == len(COORDS)
    assert ly.N_SF_K == 4 * N_COORDS  # the gain vector's slots for K
    starts = {
        "x_Q": sf.E_RQ, "vx_Q": sf.E_VQ, "eta_1": sf.E_ETA, "nu_1": sf.E_NU,
        "delta_x": sf.E_DELTA, "Omega_x": sf.E_OMEGA, "XI_x": sf.E_XI, "lead_0": sf.E_LEAD,
    }  # fmt: skip
    assert {n: COORDS.index(n) for n in starts} == starts


def test_lqr_on_its_design_plant_has_kalmans_margins(design):
    """Continuous LQR with a diagonal input weight: |1 + L_i(jω)| ≥ 1 on each channel, so
    phase margin ≥ 60° and the loop stays stable for gains down to 1/2 (-6 dB) and up to
    ∞. The 1 ms hold costs a fraction of a degree (its lag ω dt/2 at crossover)."""
    lin, fb = design
    a = mg.analyse_gain(lin, gain_on_chart(fb, lin.chart.names))
    assert a["stable"]
    for lp in a["loops"]:
        assert lp["phase_margin_deg"] > 59.0, lp
        gm = lp["gain_margin_db"]  # a negative margin: the gain reduction that destabilises
        assert gm is None or gm < -5.9 or gm > 20.0, lp


def test_the_closed_loop_has_the_designs_poles(design):
    """Every pole of the design (reduced model, ``A - B K``) is a pole of the full
    linearisation closed by the gain (motors and the lead's model apart, their difference
    an extra mode at ``-1/τ``), to round-off: the reduction is exact on ``ω = ω̂``. The
    sampled loop (1 ms hold) moves those under 5 Hz by at most 2 % (measured 1.4 %, the
    real pair at -4.5 1/s that involves the lead's fast model)."""
    lin, fb = design
    K = gain_on_chart(fb, lin.chart.names)
    full = np.linalg.eigvals(lin.A + lin.B @ K)
    for p in fb.poles:
        assert np.min(np.abs(full - p)) < 1e-9 * max(1.0, abs(p)), p
    a = mg.analyse_gain(lin, K)
    got = np.array([complex(p["s_re"], p["s_im"]) for p in a["poles"]])
    want = [p for p in fb.poles if abs(p) < 2 * math.pi * 5.0 and p.imag >= 0.0]
    assert len(want) >= 8
    for p in want:
        assert np.min(np.abs(got - p)) < 0.02 * abs(p), p


def test_the_reduction_refuses_motors_that_are_not_the_leads_model():
    lin = mg.linearise(
        mission_from_dict(_mission_dict(time_constant=0.2)), "first-order-motors", "taut-hover"
    )
    with pytest.raises(ValueError, match="not the lead's model"):
        motor_model_reduction(lin)
    d = _mission_dict()
    d["gains"]["motor"]["command_filter_frequency"] = 30.0
    lin = mg.linearise(mission_from_dict(d), "first-order-motors", "taut-hover")
    with pytest.raises(ValueError, match="command_filter_frequency"):
        motor_model_reduction(lin)


def test_load_outputs_are_the_loads_deviation(design):
    """``C_r ξ`` is the load's displacement of the state ``chart.state(ξ)``, to first order."""
    lin, fb = design
    Cr, Cv = load_outputs(lin, lin.chart.names)
    rng = np.random.default_rng(3)
    xi = 1e-6 * rng.standard_normal(lin.chart.n)
    x0, x1 = lin.chart.state(np.zeros(lin.chart.n)), lin.chart.state(xi)
    dr = x1[ly.RL : ly.RL + 3] - x0[ly.RL : ly.RL + 3]
    dv = x1[ly.VL : ly.VL + 3] - x0[ly.VL : ly.VL + 3]
    assert np.allclose(Cr @ xi, dr, rtol=0, atol=1e-11)
    assert np.allclose(Cv @ xi, dv, rtol=0, atol=1e-11)


def test_the_compiled_law_linearises_to_minus_K(design):
    """The margins' Jacobian of the law that flies (central differences through the
    compiled controller) equals the designed ``-K`` in the chart: the law's coordinates
    (positions, cable direction and rate on S², δ on SO(3), rates, integral, lead model)
    are the chart's. The thrust allocated also carries MA2's climb loss ``c R e_3·v_Q``
    (``∂U/∂ż_Q = c`` at the level hover), which the margins read with it."""
    lin, fb = design
    d = _mission_dict()
    d["gains"]["motor"]["state_feedback"] = fb.K.tolist()
    m = mission_from_dict(d)
    flown = mg.linearise(m, "first-order-motors", "taut-hover")
    assert flown.chart.names == lin.chart.names
    K = gain_on_chart(fb, flown.chart.names)
    D = flown.K - K
    iz = flown.chart.names.index("vz_Q")
    assert D[0, iz] == pytest.approx(m.gains.motor.climb_thrust_loss, rel=1e-8)
    D[0, iz] = 0.0
    assert np.abs(D).max() < 1e-8 * np.abs(K).max()


def _path(t: float) -> np.ndarray:
    """An analytic load path and its six derivatives (7, 3): sines of 0.7 and 1.1 rad/s."""
    out = np.empty((7, 3))
    for k in range(7):
        c = [math.sin, math.cos, lambda s: -math.sin(s), lambda s: -math.cos(s)][k % 4]
        out[k, 0] = 0.3 * 0.7**k * c(0.7 * t)
        out[k, 1] = -0.2 * 1.1**k * c(1.1 * t + 0.4)
        out[k, 2] = 0.25 * 0.7**k * c(0.7 * t + 1.0) + (2.0 + 0.1 * t if k == 0 else 0.0)
    out[1, 2] += 0.1
    return out


def test_the_reference_is_the_inverse_dynamics_of_the_path_on_the_design_model():
    """Build the reference state from the flat outputs here (q = h/|h|, h = r̈_L + g e3;
    the thrust direction from m_Q r̈_Q + m_L r̈_L + (m_Q + m_L) g e3 with r_Q = r_L + L q;
    R from eqs. 34-35; Ω, Ω̇ and q̈ by central differences in t). There the law's
    coordinates are zero, and its wrench on the taut design model (eqs. 6-7 through the
    constrained solve) gives the path's load acceleration and the reference's Ω̇."""
    m = default_mission("design")
    a = pack(m, "design")
    Pc = a["Pc"]
    mQ, mL, L, g = Pc[ly.P_MQ], Pc[ly.P_ML], Pc[ly.P_LEN], Pc[ly.P_G]
    J = Pc[ly.P_JXX : ly.P_JXX + 3]
    yaw = 0.3
    e3 = np.array([0.0, 0.0, 1.0])

    def q_of(t: float) -> np.ndarray:
        h = _path(t)[2] + g * e3
        return h / np.linalg.norm(h)

    def R_of(t: float) -> np.ndarray:
        hh = 1e-3
        qdd = (q_of(t + hh) - 2 * q_of(t) + q_of(t - hh)) / hh**2
        f = (mQ + mL) * (_path(t)[2] + g * e3) + mQ * L * qdd
        return desired_rotation(f / np.linalg.norm(f), yaw)

    def Om_of(t: float) -> np.ndarray:
        hh = 1e-3
        Rdot = (R_of(t + hh) - R_of(t - hh)) / (2 * hh)
        W = R_of(t).T @ Rdot
        return np.array([W[2, 1], W[0, 2], W[1, 0]])

    t = 1.3
    ref = _path(t)
    q = q_of(t)
    qdot = (q_of(t + 1e-5) - q_of(t - 1e-5)) / 2e-5
    x = np.zeros(ly.NX)
    x[ly.RL : ly.RL + 3] = ref[0]
    x[ly.VL : ly.VL + 3] = ref[1]
    x[ly.RQ : ly.RQ + 3] = ref[0] + L * q
    x[ly.VQ : ly.VQ + 3] = ref[1] + L * qdot
    R = R_of(t)
    x[ly.ROT : ly.ROT + 9] = R.ravel()
    x[ly.OMG : ly.OMG + 3] = Om_of(t)
    Gn = np.zeros(ly.NG)
    Gn[ly.G_SF_K : ly.NG] = 1.0  # any gain: the coordinates are zero
    tau = np.zeros(3)
    Rref = np.zeros((3, 3))
    wref = np.zeros(4)
    work = np.zeros((STATE_FEEDBACK_ROWS, 3))
    state_feedback_into(x, R, ref, yaw, Pc, Gn, tau, Rref, wref, work)
    x[ly.CM : ly.CM + 4] = wref  # the lead's model at its reference speeds
    U, psi_L = state_feedback_into(x, R, ref, yaw, Pc, Gn, tau, Rref, wref, work)
    e = work[0:8].ravel()[:N_COORDS]
    assert abs(psi_L) < 1e-12  # (the cable along q_ref)
    assert np.abs(Rref - R).max() < 1e-7
    assert np.abs(e).max() < 1e-6, dict(zip(COORDS, e, strict=True))
    # the wrench on the taut design model: thrust along R e3, gravity, no drag
    FQ = U * R[:, 2] - mQ * g * e3
    FL = -mL * g * e3
    rQ, vQ = x[ly.RQ : ly.RQ + 3], x[ly.VQ : ly.VQ + 3]
    aQ, aL, T, _, _ = constrained_accelerations(FQ, FL, mQ, mL, rQ, vQ, ref[0], ref[1], True, False)
    assert T > 0
    assert np.abs(aL - ref[2]).max() < 1e-6 * np.linalg.norm(ref[2] + g * e3)
    Om = x[ly.OMG : ly.OMG + 3]
    Omdot = (tau - np.cross(Om, J * Om)) / J
    Omdot_ref = (Om_of(t + 1e-3) - Om_of(t - 1e-3)) / 2e-3
    assert np.abs(Omdot - Omdot_ref).max() < 1e-3 * max(1.0, np.abs(Omdot_ref).max())


def test_a_gain_of_the_wrong_shape_is_refused_with_its_field():
    d = default_mission("os4").model_dump(mode="json")
    d["gains"]["motor"]["state_feedback"] = [[0.0] * 22] * 4
    with pytest.raises(MissionError, match="gains.motor.state_feedback.*23"):
        mission_from_dict(d)
    d["gains"]["motor"]["state_feedback"] = [[0.0] * 23] * 3 + [[float("nan")] * 23]
    with pytest.raises(MissionError, match="gains.motor.state_feedback"):
        mission_from_dict(d)
    d = default_mission().model_dump(mode="json")  # the paper's controller
    d["gains"]["motor"]["state_feedback"] = [[0.0] * 23] * 4
    with pytest.raises(MissionError, match="motor-aware"):
        mission_from_dict(d)


@pytest.mark.slow
@pytest.mark.parametrize("inflow", ["momentum", "s1"])
def test_the_state_feedback_set_flies_the_papers_mission_on_os4_within_issue_16s_bounds(inflow):
    """os4-state-feedback on OS4, both inflows: pull <= 10 mm, transport <= 30 mm, final
    <= 5 mm, one jerk, one lift-off, no landing, no rotor at a limit, still once it
    hovers; and its taut hover's loop has phase >= 45° and delay >= 20 ms on every channel
    (the shipped os4-motor-aware: 30°). On [S1]'s inflow the pull needs MA6 in the pull
    (docs/motor-aware.md)."""
    m = with_gains(default_mission(), load_gain_set("os4-state-feedback"))
    m = m.with_updates({"os4.inflow": inflow})
    assert m.gains.motor.state_feedback is not None
    r = fly(m.with_updates({"transport.hold": 10.0}), model="os4")
    assert r.ok
    mt = fly(m, model="os4").metrics(conditions=False)
    assert mt["pull"]["max_quad_error_m"] < 0.010
    assert mt["pull"]["longest_time_at_rotor_limit_s"] == 0.0
    assert mt["transport"]["max_load_error_m"] < 0.030
    assert mt["transport"]["final_load_error_m"] < 0.005
    assert mt["transport"]["longest_time_at_rotor_limit_s"] == 0.0
    kinds = [e.kind for e in r.events]
    assert kinds.count("taut") == 1 and kinds.count("liftoff") == 1 and "landing" not in kinds
    ts = r.timeseries()
    late = ts["t"] > ts["t"][-1] - 5.0
    assert np.nanmax(ts["psi_R"][late]) < 1e-4
    a = mg.analyse(mg.linearise(m, "os4", "taut-hover"))
    assert a["stable"]
    assert min(lp["phase_margin_deg"] for lp in a["loops"]) >= 45.0
    assert min(lp["delay_margin_s"] for lp in a["loops"]) >= 0.020


def test_the_papers_transport_conditions_are_not_claimed_for_the_state_feedback():
    """Eqs. 28, 41 (transport) and 51 are conditions on the cascade's transport laws, which
    MA7 does not fly: the metrics leave them out (the pull's eq. 41 stays), and the log's
    ψ_L is the cable's direction error against the reference, finite once taut."""
    m = default_mission("os4").with_updates(
        {"pull.duration": 3.0, "transport.duration": 3.0, "transport.target": [0.3, -0.2, 1.4]}
    )
    assert m.gains.motor.state_feedback is not None
    r = fly(m)
    cond = r.metrics()["conditions"]
    assert "eq41_pull" in cond
    assert not {"eq28", "eq41_transport", "eq51"} & set(cond)
    ts = r.timeseries()
    taut = (ts["phase"] == 1) & (ts["mode"] == 1)
    assert taut.any() and np.all(np.isfinite(ts["psi_L"][taut]))
    assert np.nanmax(ts["psi_L"][taut]) < 0.05
