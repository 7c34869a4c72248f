"""The example plug-in compiled controller ``hanging-load`` (controllers/hanging_load.py).

Checked against what it claims: its pull is the paper's pull law, bit for bit; at a
taut hover with the load hanging still its thrust carries both bodies exactly; and on
the design model it carries the load to the target, less closely than the paper's
cable-direction law. Its own gains (``[controller] options``, controllers/spec.py
``OwnGain``) and states are checked against the static deflection they must leave, and
remove."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slungload import fly
from slungload.config import default_mission
from slungload.controllers import compiled as cc
from slungload.models import layout as ly
from slungload.simulation import kernel as kn
from slungload.simulation.mission import pack

NAME = "hanging-load"


@pytest.fixture(scope="module")
def flights():
    m = default_mission()
    return fly(m, model="design"), fly(m.with_updates({"controller.name": NAME}), model="design")


def test_its_pull_is_the_papers_pull_law_bit_for_bit(flights) -> None:
    paper, hanging = flights
    assert paper.t_switch == hanging.t_switch
    n = int(np.searchsorted(paper.log[:, kn.L_T], paper.t_switch))
    assert n > 7000  # the pull: 8 s at 1 kHz
    # the bodies and the integral; from XC on the slots hold its own states (zero, as
    # its integral is off) where the paper's flight keeps the motor-aware model's idle ones
    np.testing.assert_array_equal(
        hanging.log[:n, kn.L_X : kn.L_X + ly.XC], paper.log[:n, kn.L_X : kn.L_X + ly.XC]
    )
    assert not hanging.log[:, kn.L_X + ly.XC : kn.L_X + ly.NX].any()


def test_at_a_taut_hover_its_thrust_carries_both_bodies() -> None:
    """The load hanging still under the quadrotor at the transport path's start point,
    the path at rest there: the thrust is (m_Q + m_L) g along e3, no torque."""
    m = default_mission().with_updates(
        {"controller.name": NAME, "transport.target": list(default_mission().load.position)}
    )
    a = pack(m)
    Pc, Gn, M = a["Pc"], a["Gn"], a["M"]
    L = Pc[ly.P_LEN]
    x = a["x0"].copy()
    rL = np.array(m.load.position) + np.array([0.0, 0.0, 0.3])
    x[ly.RL : ly.RL + 3] = rL
    x[ly.RQ : ly.RQ + 3] = rL + [0.0, 0.0, L]
    flags = a["flags0"].copy()
    flags[ly.F_PHASE], flags[ly.F_TAUT], flags[ly.F_GROUND], flags[ly.F_QGROUND] = 1, 1, 0, 0
    from slungload.trajectories import min_derivative_coefficients

    # a transport path at rest at rL (start = end): its reference is rL at every time
    T = 10.0
    z = np.zeros((5, 3))
    ctrans = np.array(min_derivative_coefficients(rL, rL, 6, T, z, z), dtype=float)
    u, diag = np.zeros(ly.NU), np.zeros(ly.ND)
    args = (x, flags, 0.0, a["cpull"], float(a["Tpull"]), ctrans, T, Pc, Gn, M, u, diag)
    cc.compiled_control(cc.CONTROLLER_IDS[NAME], 2.0, *args)
    want = (Pc[ly.P_MQ] + Pc[ly.P_ML]) * Pc[ly.P_G]
    assert u[ly.U_UD] == pytest.approx(want, rel=1e-12)
    np.testing.assert_allclose(u[ly.U_QZD : ly.U_QZD + 3], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(u[ly.U_TAU : ly.U_TAU + 3], 0.0, atol=1e-12)
    np.testing.assert_allclose(diag[ly.D_RLD : ly.D_RLD + 3], rL, atol=1e-12)
    assert np.isnan(diag[ly.D_PSIL])  # no S² law


def test_it_carries_the_load_on_the_design_model_less_closely_than_the_s2_law(flights) -> None:
    paper, hanging = flights
    assert hanging.ok and hanging.controller in (None, NAME)
    mh, mp = hanging.metrics(), paper.metrics()
    assert mh["controller"] == NAME
    assert mh["conditions"].get("eq28") is None  # the paper's conditions are not its
    eh = mh["transport"]["max_load_error_m"]
    ep = mp["transport"]["max_load_error_m"]
    assert eh < 0.25  # the paper's transport bound
    assert eh > 100 * ep  # what the cable-direction feedback buys (measured: 3500 x)


def test_a_gain_set_keeps_it_and_a_motor_aware_set_is_refused_naming_the_field() -> None:
    from slungload.config import MissionError
    from slungload.gainsets import load_gain_set, with_gains

    m = default_mission().with_updates({"controller.name": NAME})
    assert with_gains(m, load_gain_set("os4-tuned")).controller.name == NAME
    with pytest.raises(MissionError, match=r"gains\.\S+: only the motor-aware controller"):
        with_gains(m, load_gain_set("os4-motor-aware"))


@pytest.mark.slow
def test_its_taut_loop_leaves_the_pendulum_undamped_where_the_s2_law_damps_it() -> None:
    """Linearised at a taut hover (analysis.margins) on the design model, its slowest
    pair is the load's pendulum, at about sqrt(g / L), barely damped; the paper's loop
    has no such mode (every dominant pole damped above 0.9)."""
    from slungload.analysis.margins import analyse, linearise

    m = default_mission()
    g, L = m.environment.gravity, m.cable.length
    poles = analyse(linearise(m.with_updates({"controller.name": NAME}), "design", "taut-hover"))[
        "poles"
    ]
    swing = [p for p in poles if p["mode"] == "load"]
    assert swing, poles
    s = complex(swing[0]["s_re"], swing[0]["s_im"])
    assert abs(s) == pytest.approx(np.sqrt(g / L), rel=0.05)
    assert swing[0]["damping_ratio"] < 0.15
    paper = analyse(linearise(m, "design", "taut-hover"))["poles"]
    assert min(p["damping_ratio"] for p in paper[:6]) > 0.9


def _share_flight(options: dict[str, float]):
    m = default_mission().with_updates({"controller.name": NAME, "controller.options": options})
    return m, fly(m, model="design")


@pytest.mark.parametrize("share", [0.0, 0.5])
def test_its_own_gain_load_share_leaves_the_static_deflection_of_the_position_law(share) -> None:
    """With the thrust counting ``m_Q + s m_L`` and no integral, the hold ends with the
    load hanging ``δ = (1 - s) m_L g / ((m_Q + s m_L) k_p)`` below its target (module doc
    of controllers/hanging_load.py), to 1e-6 relative (measured 1e-9)."""
    m, r = _share_flight({"load_share": share})
    assert r.ok
    a = pack(m)
    P, G = a["Pc"], a["Gn"]
    assert G[ly.G_OWN] == share  # packed in the controller's own slot
    mQ, mL, g, kp = P[ly.P_MQ], P[ly.P_ML], P[ly.P_G], G[ly.G_KP_Q]
    delta = (1.0 - share) * mL * g / ((mQ + share * mL) * kp)
    x = r.log[-1, kn.L_X : kn.L_X + ly.NX]
    assert x[ly.RL + 2] - m.transport.target[2] == pytest.approx(-delta, rel=1e-6)
    # horizontally on target: the sag is vertical (what is left is the swing, 7 µm)
    np.testing.assert_allclose(x[ly.RL : ly.RL + 2], m.transport.target[:2], atol=1e-4)


def test_its_own_gain_at_its_default_flies_bit_for_bit_as_without_it(flights) -> None:
    _, hanging = flights
    m, r = _share_flight({"load_share": 1.0})
    assert pack(m)["Gn"][ly.G_OWN] == 1.0
    np.testing.assert_array_equal(r.log, hanging.log)


def test_own_gains_are_checked_naming_the_field_and_the_range() -> None:
    from slungload.config import MissionError

    base = default_mission()
    with pytest.raises(MissionError, match=r"controller\.options\.load_share: must be in \[0, 2\]"):
        base.with_updates({"controller.name": NAME, "controller.options": {"load_share": 2.5}})
    with pytest.raises(MissionError, match=r"controller\.options\.k_s: not a gain of hanging-load"
                       r" \(accepted: load_share, k_i, integral_limit\)"):  # fmt: skip
        base.with_updates({"controller.name": NAME, "controller.options": {"k_s": 0.1}})
    with pytest.raises(MissionError, match=r"controller\.options: the paper controller takes its"):
        base.with_updates({"controller.options": {"load_share": 0.5}})
    # every other controller's own slots stay zero
    assert not pack(base)["Gn"][ly.G_OWN :].any()


def test_an_own_gain_record_refuses_a_default_outside_its_range_and_too_many_gains() -> None:
    from slungload.controllers.spec import CompiledController, OwnGain

    with pytest.raises(ValueError, match="default outside"):
        OwnGain("g", "s", "a gain", 3.0, 0.0, 1.0)
    many = tuple(OwnGain(f"g{i}", "s", "a gain", 0.0, 0.0, 1.0) for i in range(ly.N_OWN + 1))
    with pytest.raises(ValueError, match=f"at most {ly.N_OWN}"):
        CompiledController("c", "a controller", gains=many)
    c = CompiledController("c", "a controller", gains=many[:2])
    assert (c.slot("g0"), c.slot("g1")) == (ly.G_OWN, ly.G_OWN + 1)
    with pytest.raises(KeyError):
        c.slot("g9")


def test_its_own_states_integrate_the_quadrotors_error_only_while_the_load_hangs() -> None:
    """The kernel's derivative of the plug-in's states (``XC ..``): ``r_Q - r_Q^d`` with
    the load hanging in the transport, zero in the pull and with the load resting."""
    from slungload.controllers import hanging_load as hl
    from slungload.trajectories import evaluate_position_t

    m = default_mission().with_updates(
        {"controller.name": NAME, "controller.options": {"k_i": 20.0}}
    )
    from slungload.trajectories import min_derivative_coefficients

    a = pack(m)
    assert not a["x0"][ly.XC : ly.XC + ly.N_XC].any()  # its states start at zero
    T = m.transport.duration
    z = np.zeros((5, 3))
    ctrans = np.array(
        min_derivative_coefficients(
            np.array(m.load.position), np.array(m.transport.target), 6, T, z, z
        ),
        dtype=float,
    )
    t_switch = float(a["Tpull"])
    ctx = (
        t_switch, a["cpull"], float(a["Tpull"]), ctrans, T, a["P"], a["Pc"], a["Gn"], a["M"],
        a["S"], a["W"],
    )  # fmt: skip
    x = a["x0"].copy()
    x[ly.RQ : ly.RQ + 3] += [0.01, -0.02, 0.03]
    flags = a["flags0"].copy()
    u, dx, diag = np.zeros(ly.NU), np.zeros(x.shape[0]), np.zeros(ly.ND)
    rates = {}
    for name, phase, taut, ground in [
        ("hanging", 1, 1, 0), ("pull", 0, 0, 1), ("resting", 1, 1, 1),
    ]:  # fmt: skip
        flags[ly.F_PHASE], flags[ly.F_TAUT], flags[ly.F_GROUND] = phase, taut, ground
        kn.deriv(t_switch + 1.5, x, flags, u, ctx, dx, diag)
        rates[name] = dx[hl.X_XI : hl.X_XI + 3].copy()
    ref = np.array(evaluate_position_t.py_func(ctrans, T, 1.5))
    ref[2] += m.cable.length
    np.testing.assert_allclose(rates["hanging"], x[ly.RQ : ly.RQ + 3] - ref, rtol=0, atol=1e-15)
    assert not rates["pull"].any() and not rates["resting"].any()


def test_its_own_integral_removes_the_deflection_and_holds_the_loads_weight() -> None:
    """``load_share = 0`` with ``k_i``: the hold ends with the load on its target within
    1 % of the deflection without the integral, and the integral at the value that holds
    the load's weight, ``k_i ξ_z = -(m_L g / m_Q + k_p e_z)`` (1 % relative; measured
    0.15 % and 0.007 %)."""
    m, r = _share_flight({"load_share": 0.0, "k_i": 20.0})
    assert r.ok
    a = pack(m)
    P, G = a["Pc"], a["Gn"]
    mQ, mL, g, kp = P[ly.P_MQ], P[ly.P_ML], P[ly.P_G], G[ly.G_KP_Q]
    delta = mL * g / (mQ * kp)  # the deflection at load_share = 0
    x = r.log[-1, kn.L_X : kn.L_X + ly.NX]
    ez = x[ly.RL + 2] - m.transport.target[2]
    assert abs(ez) < 0.01 * delta
    from slungload.controllers import hanging_load as hl

    xi_z = x[hl.X_XI + 2]
    assert 20.0 * xi_z == pytest.approx(-(mL * g / mQ + kp * ez), rel=0.01)


@pytest.mark.slow
def test_margins_linearise_its_states_at_the_trim_that_holds_the_loads_weight() -> None:
    """With its integral on, the loop analysis adds its three states to the chart
    (``own_xi_*``) and the trim's Newton solve finds the integral that holds the share of
    the load's weight the thrust does not count: ``ξ_z = -(1 - s) m_L g / ((m_Q + s m_L)
    k_i)`` (to 1e-9 relative), with three more closed-loop poles than without, stable."""
    from slungload.analysis.margins import analyse, linearise

    base = default_mission().with_updates({"controller.name": NAME})
    on = base.with_updates({"controller.options": {"load_share": 0.5, "k_i": 20.0}})
    lin = linearise(on, "design", "taut-hover")
    assert lin.chart.names[-3:] == ["own_xi_x", "own_xi_y", "own_xi_z"]
    P = pack(on)["Pc"]
    mQ, mL, g = P[ly.P_MQ], P[ly.P_ML], P[ly.P_G]
    want = -(1.0 - 0.5) * mL * g / ((mQ + 0.5 * mL) * 20.0)
    assert lin.chart.x[ly.XC + 2] == pytest.approx(want, rel=1e-9)
    a, off = analyse(lin), analyse(linearise(base, "design", "taut-hover"))
    assert a["stable"] and len(a["poles"]) == len(off["poles"]) + 3
    assert "own_xi_x" not in linearise(base, "design", "taut-hover").chart.names  # k_i = 0


@settings(max_examples=60, deadline=None)
@given(
    options=st.dictionaries(
        st.sampled_from(["load_share", "k_i", "integral_limit", "k_s", "gain"]),
        st.one_of(
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(min_value=-1.0, max_value=600.0),
        ),
        max_size=4,
    )
)
def test_any_options_are_accepted_within_their_ranges_or_refused_naming_the_field(options):
    """Whatever ``[controller] options`` a mission file gives hanging-load: either every
    key is its own gain with a value in its range, and the packed slots hold the values
    (the defaults for the others), or the mission is refused with a MissionError naming
    ``controller.options``; nothing else."""
    from slungload.config import MissionError
    from slungload.controllers import hanging_load as hl

    gains = {g.name: g for g in hl.HANGING_LOAD.gains}
    ok = all(k in gains and gains[k].low <= v <= gains[k].high for k, v in options.items())
    try:
        m = default_mission().with_updates({"controller.name": NAME, "controller.options": options})
    except MissionError as e:
        assert not ok and "controller.options" in str(e)
        return
    assert ok
    Gn = pack(m)["Gn"]
    for g in gains.values():
        assert Gn[hl.HANGING_LOAD.slot(g.name)] == options.get(g.name, g.default)
