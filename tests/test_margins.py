"""Loop analysis (``slungload.analysis.margins`` and ``slungload margins``).

The margin machinery against the textbook PD-controlled double integrator with a
first-order actuator; the Jacobians against analytic ones; the design model's
closed-loop poles against the analytic cascade; the command line.
"""

from __future__ import annotations

import cmath
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

from slungload.analysis import margins as mg
from slungload.cli import app
from slungload.config import default_mission

KP, KD, TAU = 1.0, 2.0, 0.1  # 1/s², 1/s, s


def _double_integrator_loop(dt: float):
    """ẍ = u_a, τ u̇_a = u - u_a, u = -k_p x - k_d ẋ through the library's sampled loop."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / TAU]])
    B = np.array([[0.0], [0.0], [1.0 / TAU]])
    K = np.array([[-KP, -KD, 0.0]])
    Phi, Gam, Cout = mg.sampled_loop(A, B, K, dt)
    return mg.broken_loop(Phi, Gam, Cout, 0, dt)


def test_textbook_margins_of_pd_double_integrator_with_actuator():
    """L(s) = (k_d s + k_p) / (s² (τ s + 1)): the gain crossover solves
    ω⁴ (1 + τ² ω²) = k_p² + k_d² ω², PM = atan(k_d ω_c / k_p) - atan(τ ω_c), the delay
    margin is PM / ω_c. Sampled at 0.1 ms (the hold's phase lag ω_c dt / 2 is 1e-4 rad)."""
    dt = 1e-4
    wc = brentq(lambda w: w**4 * (1 + TAU**2 * w**2) - KP**2 - KD**2 * w**2, 1e-3, 1e3)
    pm = math.degrees(math.atan(KD * wc / KP) - math.atan(TAU * wc))
    got = mg.loop_margins(_double_integrator_loop(dt))
    assert got.closed_loop_stable
    assert got.gain_crossover_hz == pytest.approx(wc / (2 * math.pi), rel=1e-3)
    assert got.phase_margin_deg == pytest.approx(pm, rel=1e-3)
    assert got.delay_margin_s == pytest.approx(math.radians(pm) / wc, rel=1e-3)


def test_gain_margin_from_the_phase_crossover_of_the_sampled_loop():
    """In continuous time the phase stays above -180° (k_d/k_p > τ): no phase crossover;
    the hold makes one near the Nyquist frequency. The pulse transfer functions in
    closed form, Gx = (1 - 1/z) Z{1/(s³(τs+1))}, Gv = (1 - 1/z) Z{1/(s²(τs+1))} with
    1/(s³(τs+1)) = 1/s³ - τ/s² + τ²/s - τ²/(s + 1/τ) and
    1/(s²(τs+1)) = 1/s² - τ/s + τ/(s + 1/τ), give L = k_p Gx + k_d Gv; its phase
    crossover and gain margin are solved here and compared with the library's."""
    T = 1e-3
    a = math.exp(-T / TAU)

    def L(w: float) -> complex:
        z = cmath.exp(1j * w * T)
        Zs1, Zs2 = z / (z - 1), T * z / (z - 1) ** 2
        Zs3, Ze = T**2 * z * (z + 1) / (2 * (z - 1) ** 3), z / (z - a)
        Gx = (1 - 1 / z) * (Zs3 - TAU * Zs2 + TAU**2 * Zs1 - TAU**2 * Ze)
        Gv = (1 - 1 / z) * (Zs2 - TAU * Zs1 + TAU * Ze)
        return KP * Gx + KD * Gv

    ws = np.geomspace(1.0, math.pi / T * (1 - 1e-6), 20000)
    im = np.array([L(w).imag for w in ws])
    k = next(i for i in range(len(ws) - 1) if im[i] * im[i + 1] < 0 and L(ws[i]).real < 0)
    wpc = brentq(lambda w: L(w).imag, ws[k], ws[k + 1], xtol=1e-12)
    gm_db = -20 * math.log10(-L(wpc).real)
    got = mg.loop_margins(_double_integrator_loop(T))
    assert gm_db > 20.0  # sampling-limited: a large margin
    assert got.phase_crossover_hz == pytest.approx(wpc / (2 * math.pi), rel=1e-3)
    assert got.gain_margin_db == pytest.approx(gm_db, rel=1e-3)


def test_richardson_jacobian_of_an_analytic_function():
    def f(x):
        return np.array(
            [np.sin(x[0]) * np.exp(x[1]), x[0] ** 3 / (1 + x[1] ** 2), np.cos(x[0] * x[1])]
        )

    x0 = np.array([0.7, -0.4])
    exact = np.array(
        [
            [np.cos(0.7) * np.exp(-0.4), np.sin(0.7) * np.exp(-0.4)],
            [3 * 0.49 / 1.16, -(0.343) * 2 * -0.4 / 1.16**2],
            [0.4 * np.sin(-0.28), -0.7 * np.sin(-0.28)],
        ]
    )
    J, err = mg.jacobian(f, x0, 1e-2)
    assert np.max(np.abs(J - exact)) < 1e-10
    assert np.max(err) < 1e-9  # the estimate is of the right size, not zero
    J1, _ = mg.jacobian(f, x0, 1e-2, levels=1)  # a plain central difference: ~1e-5
    assert np.max(np.abs(J1 - exact)) > 1e-7


@pytest.fixture(scope="module")
def design_slack():
    return mg.linearise(default_mission(), "design", "slack-hover")


def test_design_plant_input_jacobian_is_exact(design_slack):
    """At hover, ∂v̇_z/∂U = 1/m_Q and ∂Ω̇/∂τ = J⁻¹ (R = I), through the rotor allocation."""
    lin, m = design_slack, default_mission()
    names = lin.chart.names
    q = m.quadrotor
    assert lin.B[names.index("vz_Q"), 0] == pytest.approx(1.0 / q.mass, rel=1e-9)
    for i, ax in enumerate("xyz"):
        assert lin.B[names.index(f"Omega_{ax}"), 1 + i] == pytest.approx(1 / q.inertia[i], rel=1e-9)
    assert np.max(np.abs(lin.B[: names.index("vz_Q")])) < 1e-9  # no thrust on x, y at R = I
    assert lin.trim_residual < 1e-9  # the reference state is the design model's trim


def _cascade_poles(m):
    """ë = -k_d ė - k_p e per axis and θ̈ = -(k/2 + k_E) θ̇ - (C + k k_E/2) θ per axis
    (paper-notes.md "Gains"; gains as the controller reads them)."""
    g = m.gains.pull_effective()
    k, kE, C = g["k_psi_R"], g["k_E_psi_R"], g["C_psi_R"]
    pos = np.roots([1.0, g["k_d"], g["k_p"]])
    att = np.roots([1.0, k / 2 + kE, C + k * kE / 2])
    return np.sort_complex(np.concatenate([pos] * 3 + [att] * 3))


def _match(got, expect) -> float:
    """The largest distance when each pole of ``got`` is paired with its own nearest
    pole of ``expect`` (each used once)."""
    left = list(expect)
    worst = 0.0
    assert len(got) == len(left)
    for s in sorted(got, key=lambda c: (c.real, c.imag)):
        i = int(np.argmin([abs(s - e) for e in left]))
        worst = max(worst, abs(s - left.pop(i)))
    return worst


@pytest.mark.slow
def test_design_slack_hover_poles_match_the_analytic_cascade(design_slack):
    m = default_mission()
    expect = _cascade_poles(m)
    lin = design_slack
    # continuous loop: only the Jacobians' error
    got = np.linalg.eigvals(lin.A + lin.B @ lin.K)
    assert _match(got, expect) < 1e-8 * np.max(np.abs(expect))
    # the sampled loop (1 ms hold): s = ln z / dt moves by O(|s| dt) ~ 1e-2 relative
    res = mg.analyse(lin)
    assert res["stable"]
    poles = res["poles"]
    upper = [p["s_re"] + 1j * p["s_im"] for p in poles]
    full = np.sort_complex(np.array(upper + [s.conjugate() for s in upper if s.imag > 0]))
    assert len(full) == len(expect)
    for s in full:
        d = np.min(np.abs(expect - s))
        assert d < 2e-2 * abs(s), (s, d)


def test_design_taut_hover_is_stable_and_its_load_coordinates_add_no_zero_pole():
    res = mg.analyse(mg.linearise(default_mission(), "design", "taut-hover"))
    assert res["states"] == 16  # 6 + 4 on S² + 6: no spurious constraint directions
    assert res["stable"]
    assert all(abs(p["s_re"]) > 0.1 for p in res["poles"])
    assert {lo["channel"] for lo in res["loops"]} == set(mg.CHANNELS)


# ---------------------------------------------------------------------------- CLI


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


@pytest.mark.slow
def test_cli_design_writes_json(tmp_path):
    out = tmp_path / "margins.json"
    r = invoke("margins", "--model", "design", "--json", str(out))
    assert r.exit_code == 0, r.output
    data = json.loads(out.read_text())
    assert data["model"] == "design" and data["gain_set"] == "paper"
    assert [t["trim"] for t in data["trims"]] == list(mg.TRIMS)
    for t in data["trims"]:
        assert [lo["channel"] for lo in t["loops"]] == list(mg.CHANNELS)
        assert t["poles"] and all(math.isfinite(p["damping_ratio"]) for p in t["poles"])
    assert all(t in r.output for t in mg.TRIMS) and "thrust" in r.output


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--model", "bogus"), "--model"),
        (("--model", "slow"), "--model"),
        (("--model", "design", "--gains", "no-such-set"), "--gains"),
    ],
)
def test_cli_refuses_bad_input(tmp_path, args, needle):
    out = tmp_path / "m.json"
    r = invoke("margins", *args, "--json", str(out))
    assert r.exit_code == 2
    assert needle in r.output
    assert len([ln for ln in r.output.splitlines() if ln.strip()]) == 1
    assert not out.exists()


def test_cli_refuses_unwritable_json(tmp_path):
    r = invoke("margins", "--model", "design", "--json", str(tmp_path / "no" / "m.json"))
    assert r.exit_code == 2 and "--json" in r.output


@pytest.mark.slow
def test_os4_linear_growth_rate_matches_a_nonlinear_flight():
    """os4-tuned-integral's taut hover on [S1]'s inflow (the default before issue 16) is
    predicted unstable; a flight from the trim with a 1e-3 rad/s roll-rate kick grows at
    the predicted rate (quantisation off)."""
    from slungload.gainsets import load_gain_set, with_gains
    from slungload.models import layout as ly
    from slungload.simulation.mission import fly

    s1 = default_mission().with_updates({"os4.inflow": "s1"})
    m = with_gains(s1, load_gain_set("os4-tuned-integral"))
    m = m.with_updates({"os4.quantise": False, "integration.stop_time": 8.0})
    lin = mg.linearise(m, "os4", "taut-hover")
    res = mg.analyse(lin)
    rate = res["poles"][0]["s_re"]
    x = lin.chart.x.copy()
    x[ly.OMG] += 1e-3
    r = fly(m, "os4", initial_state=(x, np.array([1, 1, 0, 0, 0], dtype=np.int64)))
    t, om = r.log[:, 0], np.abs(r.log[:, 4 + ly.OMG])
    a = om[(t >= 2) & (t < 3)].max()
    b = om[(t >= 6) & (t < 7)].max()
    assert math.log(b / a) / 4.0 == pytest.approx(rate, rel=0.1)


@pytest.mark.slow
def test_sensor_delay_takes_its_length_off_every_delay_margin(design_slack):
    """z^-n on the controller's outputs: a 5 ms sensor delay (5 periods) lowers each
    loop's delay margin by 5 ms (same crossover, phase lower by ω_c · 5 ms)."""
    m = default_mission().with_updates({"sensors.delay": 0.005})
    lin = mg.linearise(m, "design", "slack-hover")
    assert lin.delay == 5
    got = mg.analyse(lin)
    base = mg.analyse(design_slack)
    assert got["states"] == base["states"] + 20
    for a, b in zip(got["loops"], base["loops"], strict=True):
        assert a["delay_margin_s"] == pytest.approx(b["delay_margin_s"] - 0.005, abs=1e-6)
