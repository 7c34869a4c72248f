"""The multi-model refinement's measurements (issue 16, analysis/robust_feedback.py).

- its phase and delay margins are python-control's (``margins.analyse_gain``) and its
  damping ratios ``closed_loop_poles``', on OS4's taut hover closed by the shipped gain;
- every gradient it steers by (phase and delay margins, the damping of each isolated
  pole, the wind-step figure) equals central differences;
- the wind-step figure is the energy of the simulated step response (a Lyapunov sum);
- the wind input reaches only the chart's dynamic rows (a held state's kinematics do not
  see the wind);
- the shipped set meets issue 16's targets at the nominal plant's taut hover and transport
  peak, read by python-control (slow).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from slungload import default_mission
from slungload.analysis import margins as mg
from slungload.analysis.robust_feedback import TARGETS, LoopCase
from slungload.controllers.state_feedback import COORDS
from slungload.gainsets import load_gain_set, with_gains
from slungload.models import layout as ly


def _mission(force_observer: float | None = 0.0):
    """OS4 with the shipped os4-state-feedback set (its force observer off by default: the
    chart then has only the states the gain feeds back, and the motors'; None: as the set
    flies)."""
    m = with_gains(default_mission("os4"), load_gain_set("os4-state-feedback"))
    if force_observer is None:
        return m
    return m.with_updates({"gains.motor.force_observer": force_observer})


def m_yaw(c: LoopCase) -> float:
    """The mission's yaw (rad), from the packed mission arrays."""
    from slungload.simulation.mission import pack

    return float(pack(_mission(), "os4")["M"][ly.M_YAW])


@pytest.fixture(scope="module")
def case():
    m = _mission()
    lin = mg.linearise(m, "os4", "taut-hover")
    K = np.array(m.gains.motor.state_feedback)
    return LoopCase("taut-hover", lin, COORDS, mg.wind_input(m, "os4", lin)), K


def test_the_charts_gain_is_the_compiled_controllers(case):
    """The gain on the chart (``v = v* + K_c ξ``) is the Jacobian of the compiled law
    (``lin.K``, central differences through the kernel's controller) but for two terms the
    law adds around it: MA2's climb loss in the thrust, ``c R e_3·v_Q`` (``∂U/∂ż_Q = c`` at
    the hover), and the coupling of the trim's own yaw error ``ψ`` (OS4's rotors leave a
    yaw torque the law balances, about -0.07°): the law's attitude error ``vee(½(M -
    Mᵀ))`` about x and y mixes by ``ψ/2``, so the rest differs by at most ``|ψ| max|K|``.
    With ``flown`` the case keeps those terms and is ``lin.K`` itself."""
    c, K = case
    R = c.lin.chart.x[ly.ROT : ly.ROT + 9].reshape(3, 3)
    psi = abs(math.atan2(R[1, 0], R[0, 0]) - m_yaw(c))
    assert 0.0 < psi < 0.01
    D = c.lin.K - c.chart_gain(K)
    names = list(c.lin.chart.names)
    climb = _mission().gains.motor.climb_thrust_loss
    assert climb > 0.5
    assert D[0, names.index("vz_Q")] == pytest.approx(climb * R[2, 2], rel=1e-6)
    D[0, names.index("vz_Q")] = 0.0
    assert np.abs(D).max() < psi * np.abs(K).max()
    flown = LoopCase("flown", c.lin, COORDS, flown=K)
    assert np.abs(flown.chart_gain(K) - c.lin.K).max() < 1e-12


def test_margins_and_damping_are_python_controls(case):
    c, K = case
    a = mg.analyse_gain(c.lin, c.chart_gain(K))
    for i, lp in enumerate(a["loops"]):
        cr = c.crossovers(K, i)
        assert cr, lp
        assert abs(min(x.pm_deg for x in cr) - lp["phase_margin_deg"]) < 0.05, lp
        assert abs(min(x.dm_s for x in cr) - lp["delay_margin_s"]) < 0.01 * lp["delay_margin_s"]
    want = sorted(p["damping_ratio"] for p in a["poles"] if p["natural_frequency_hz"] < 5.0)
    got = sorted(z for f, z, _ in c.poles(K) if f < 5.0)
    assert len(got) == len(want)
    assert np.allclose(got, want, rtol=0, atol=1e-9)


def _perturbation(K, seed):
    return np.random.default_rng(seed).standard_normal(K.shape) * np.abs(K) * 1e-5


def test_margin_gradients_are_central_differences(case):
    c, K = case
    E = _perturbation(K, 1)
    for i in range(4):
        a = c.crossovers(K, i)
        p, n = c.crossovers(K + E, i), c.crossovers(K - E, i)
        assert len(a) == len(p) == len(n)
        for x, xp, xn in zip(a, p, n, strict=True):
            for val, grad in (("pm_deg", x.d_pm), ("dm_s", x.d_dm)):
                fd = (getattr(xp, val) - getattr(xn, val)) / 2
                assert abs(np.sum(grad * E) - fd) < 1e-6 * abs(fd) + 1e-12, (i, val)


def test_damping_gradients_are_central_differences(case):
    """For every pole isolated from the others (a pair the loop's near-symmetry makes
    nearly double has no derivative of its own): ``∂ζ/∂K`` against central differences."""
    c, K = case
    E = _perturbation(K, 2)
    P0 = c.poles(K)
    lam = np.linalg.eigvals(c.closed_loop(K))
    s = np.log(lam.astype(complex)) / c.dt
    checked = 0
    for f, z, g in P0:
        sk = s[np.argmin([abs(abs(x) / (2 * math.pi) - f) + abs(-x.real / abs(x) - z) for x in s])]
        gap = np.sort(np.abs(s - sk))[1:]
        gap = gap[gap > 1e-9 * abs(sk)]  # its conjugate aside
        if f > 5.0 or gap[0] < 0.05 * abs(sk):
            continue
        zp = [x for x in c.poles(K + E) if abs(x[0] - f) < 1e-3 * f + 1e-9]
        zn = [x for x in c.poles(K - E) if abs(x[0] - f) < 1e-3 * f + 1e-9]
        if len(zp) != 1 or len(zn) != 1:
            continue
        fd = (zp[0][1] - zn[0][1]) / 2
        assert abs(np.sum(g * E) - fd) < 1e-5 * abs(fd) + 1e-12, (f, z)
        checked += 1
    assert checked >= 3


def test_the_wind_step_figure_is_the_step_responses_energy(case):
    """``sqrt(dt x_ssᵀ P x_ss)`` equals ``sqrt(dt Σ e_k²)`` of the simulated step (60 s:
    the slowest pole's time constant is under 4 s), and its gradient central differences."""
    c, K = case
    Phi = c.closed_loop(K)
    for axis in (0, 1):
        r, g = c.wind_step(K, axis)
        x = np.zeros(c.m)
        e2 = 0.0
        for _ in range(60000):
            x = Phi @ x + c.Bw[:, axis]
            e2 += float(c.Cr[axis] @ x) ** 2
        assert abs(math.sqrt(c.dt * e2) - r) < 1e-6 * r
        E = _perturbation(K, 3 + axis)
        fd = (c.wind_step(K + E, axis)[0] - c.wind_step(K - E, axis)[0]) / 2
        assert abs(np.sum(g * E) - fd) < 1e-6 * abs(fd)


def test_the_wind_step_of_an_unstable_loop_is_infinite_not_an_error(case):
    """A search may step to a gain that destabilises the loop, where the step response's
    energy diverges (and the Lyapunov equation's solution means nothing): the figure is
    inf with a zero gradient, and the requirement it gives is 0."""
    c, K = case
    bad = -20.0 * K  # the feedback's sign turned: unstable
    assert np.abs(np.linalg.eigvals(c.closed_loop(bad))).max() > 1.0
    r, g = c.wind_step(bad, 0)
    assert r == math.inf and not g.any()
    base = c.wind_step(K, 0)[0]
    labels, v, _ = c.requirements(bad, [base, base])
    assert v[labels.index(f"{c.key} wind x")] == 0.0


def test_the_wind_reaches_only_the_dynamics(case):
    """A wind at a held state changes the forces and moments, not the kinematics: the rows
    of positions, cable angle, attitude, the load's integral and the motors' models are
    zero; the quadrotor's and the swing's rates and the body rates are not."""
    c, _ = case
    names = list(c.lin.chart.names)
    Bw = mg.wind_input(_mission(), "os4", c.lin)
    kin = [n for n in names if n.split("_")[0] in ("x", "y", "z", "eta", "delta", "XI", "lead")]
    assert len(kin) == 15
    for n in kin:
        assert np.all(Bw[names.index(n)] == 0.0), n
    for n in ("vx_Q", "nu_1", "Omega_y"):
        assert abs(Bw[names.index(n), 0]) > 1e-3, n
    with pytest.raises(ValueError, match="speed_m_s"):
        mg.wind_input(_mission(), "os4", c.lin, speed_m_s=0.0)


def test_the_refinement_keeps_its_best_point_never_one_worse_than_the_start(case):
    """refine_gain returns the best point SLSQP visited (the start counts): here the case
    hard (its damping target raised out of reach, so no point meets it) and no soft case,
    a few iterations; the kept point's least requirement (the hard ones up to 1) is at
    least the start's, and its requirements are those measured at its gain."""
    from slungload.analysis.robust_feedback import refine_gain

    c, K = case
    tg = dict(TARGETS, zeta=0.9)
    start = min(1.0, float(c.requirements(K, targets=tg)[1].min()))
    r = refine_gain(K, [c], [], lambda i, j: (-0.5, 0.5), max_iter=4, targets=tg)
    assert 0 <= r.kept <= 4
    got = min(1.0, min(r.requirements.values()))
    assert got >= start - 1e-12
    labels, v, _ = c.requirements(r.K, [c.wind_step(K, a)[0] for a in (0, 1)], targets=tg)
    assert dict(zip(labels, v, strict=True)) == pytest.approx(r.requirements, rel=1e-9)


def test_a_delayed_loop_is_refused():
    m = _mission().with_updates({"sensors.delay": 0.002})
    lin = mg.linearise(m, "os4", "taut-hover")
    with pytest.raises(ValueError, match="sensor delay"):
        LoopCase("delayed", lin, COORDS)


@pytest.mark.slow
@pytest.mark.parametrize("trim", ["taut-hover", "transport-peak"])
def test_the_shipped_set_meets_issue_16s_targets_at_the_nominal_plant(trim):
    """The refinement's hard cases, read by python-control with the set as it flies (MA2,
    and MA6 in the pull and the transport, around the gain): phase ≥ 45°, delay ≥ 20 ms
    on every channel, every pole under 5 Hz damped ≥ 0.4."""
    m = _mission(force_observer=None)
    assert m.gains.motor.force_observer > 0.0 and m.gains.motor.force_observer_pull > 0.0
    a = mg.analyse(mg.linearise(m, "os4", trim))
    assert a["stable"]
    assert min(lp["phase_margin_deg"] for lp in a["loops"]) >= TARGETS["pm_deg"]
    assert min(lp["delay_margin_s"] for lp in a["loops"]) >= TARGETS["dm_s"]
    dominant = [p for p in a["poles"] if p["natural_frequency_hz"] < 5.0]
    assert min(p["damping_ratio"] for p in dominant) >= TARGETS["zeta"]
