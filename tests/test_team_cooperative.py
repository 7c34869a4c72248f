"""The cooperative controller of Lee, Sreenath and Kumar (CDC 2013) for a team
(controllers/team.py, docs/team.md): its tension distribution, its exact identities on
point-mass vehicles (each cable's tension and angular acceleration as commanded), and its
Lyapunov identity and feedforward along a continuous trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from slungload.controllers.team import (
    CooperativeController,
    TeamMission,
    formation_directions,
    formation_tensions,
    tension_distribution,
)
from slungload.models.team_contact import team_accelerations

G = 9.81
MQ, ML = 0.65, 0.3


def _controller(n: int, target=(2.0, -2.0, 3.0)) -> CooperativeController:
    m = TeamMission(np.zeros((n, 3)), np.zeros(3), np.array(target), np.ones(n))
    c = CooperativeController(m, np.full(n, MQ), ML, G)
    c.start_transport(0.0, np.zeros(3))
    return c


def _taut_state(rng, n: int, spread: float = 0.15) -> np.ndarray:
    """Vehicles on their 1 m cables near the formation, everything moving."""
    q_f = formation_directions(n, 0.5)
    rL = rng.normal(size=3) * 0.2 + [0.0, 0.0, 1.0]
    q = q_f + rng.normal(size=(n, 3)) * spread
    q /= np.linalg.norm(q, axis=1)[:, None]
    vL = rng.normal(size=3) * 0.3
    om = rng.normal(size=(n, 3)) * 0.5
    om -= np.sum(om * q, axis=1)[:, None] * q  # ω ⊥ q
    rQ = rL + q
    vQ = vL + np.cross(om, q)
    return np.concatenate([rQ.ravel(), vQ.ravel(), rL, vL])


@pytest.mark.parametrize("n", range(1, 7))
def test_the_distribution_makes_the_desired_force_and_holds_the_formation(n) -> None:
    rng = np.random.default_rng(n)
    q_f = formation_directions(n, 0.5)
    T0 = formation_tensions(ML, G, q_f)
    np.testing.assert_allclose((T0[:, None] * q_f).sum(axis=0), [0, 0, ML * G], atol=1e-12)
    A = rng.normal(size=3) + [0, 0, ML * G]
    mu = tension_distribution(A, T0, q_f)
    np.testing.assert_allclose(mu.sum(axis=0), A, atol=1e-12)
    # the least change from the hover formation: any other split of A costs more
    cost = np.sum((mu - T0[:, None] * q_f) ** 2)
    for _ in range(20 if n > 1 else 0):  # (one cable: μ = A, nothing to choose)
        d = rng.normal(size=(n, 3))
        d -= d.mean(axis=0)  # keeps Σ μ = A
        assert np.sum((mu + 1e-3 * d - T0[:, None] * q_f) ** 2) > cost
    # hanging still, each cable carries its formation tension along its direction
    np.testing.assert_allclose(
        tension_distribution([0, 0, ML * G], T0, q_f), T0[:, None] * q_f, atol=1e-12
    )


@pytest.mark.parametrize("seed", range(30))
def test_on_point_mass_vehicles_each_cable_gets_its_tension_and_angular_acceleration(seed):
    """The law's two exact claims: with every cable taut the constrained solve gives
    each cable the tension ``T_i^d = μ_i^d · q_i`` and the angular acceleration
    ``ω̇_i^c`` the law asks for, and the load the acceleration ``a`` it assumed."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    c = _controller(n)
    y = _taut_state(rng, n)
    t = float(rng.uniform(0.0, 20.0))
    terms = c.transport_terms(t, y)
    rQ, vQ = y[: 3 * n].reshape(n, 3), y[3 * n : 6 * n].reshape(n, 3)
    rL, vL = y[6 * n : 6 * n + 3], y[6 * n + 3 :]
    FQ = terms["u"] - MQ * G * np.array([0, 0, 1.0])
    aQ, aL, T, _, _ = team_accelerations(
        FQ, np.array([0, 0, -ML * G]), np.full(n, MQ), ML, rQ, vQ, rL, vL, np.ones(n, bool)
    )
    np.testing.assert_allclose(T, terms["T_d"], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(aL, terms["a"], atol=1e-9)
    q = terms["q"]
    qdd = aQ - aL  # cables of 1 m: q̈ = (a_Q - a_L)/l
    np.testing.assert_allclose(np.cross(q, qdd), terms["omega_dot_c"], atol=1e-8)


def _rhs(c: CooperativeController, n: int):
    """The point-mass team under the law, evaluated continuously, every cable taut; the
    last ``n`` states integrate each cable's ``k_ω |e_ωi|²``."""
    e3 = np.array([0.0, 0.0, 1.0])

    def f(t, y):
        x = y[: 6 * n + 6]
        rQ, vQ = x[: 3 * n].reshape(n, 3), x[3 * n : 6 * n].reshape(n, 3)
        rL, vL = x[6 * n : 6 * n + 3], x[6 * n + 3 :]
        tr = c.transport_terms(t, x)
        aQ, aL, *_ = team_accelerations(
            tr["u"] - MQ * G * e3, -ML * G * e3, np.full(n, MQ), ML, rQ, vQ, rL, vL,
            np.ones(n, bool),
        )  # fmt: skip
        lost = c.kw * np.sum(tr["e_omega"] ** 2, axis=1)
        return np.concatenate([vQ.ravel(), aQ.ravel(), vL, aL, lost])

    return f


@pytest.mark.parametrize("n", [1, 3, pytest.param(4, marks=pytest.mark.slow)])
def test_each_cables_lyapunov_function_falls_as_the_law_says_along_a_trajectory(n) -> None:
    """``V_i = k_q (1 - q_i^d · q_i) + ½ |e_ωi|²`` (S², docs/team.md) along 2 s of the
    point-mass team flown with the law evaluated continuously, from a disturbed state
    early in the transport: ``V_i(t) - V_i(0) = -∫ k_ω |e_ωi|² dt`` (the integral a state
    of the same DOP853 solve) to 1e-7 of ``V_i(0)``.
    The feedforward ``ω_i^d``, ``ω̇_i^d`` must be the exact derivatives of ``q_i^d`` for
    this to hold; it also checks ``q̇_i^d`` against a central difference of ``q_i^d``."""
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(10 + n)
    c = _controller(n)
    y0 = np.concatenate([_taut_state(rng, n), np.zeros(n)])
    f = _rhs(c, n)
    ts = np.linspace(1.0, 3.0, 201)
    sol = solve_ivp(
        f, (ts[0], ts[-1]), y0, method="DOP853", t_eval=ts, rtol=1e-12, atol=1e-12,
        dense_output=True,
    )  # fmt: skip
    assert sol.success
    V = np.empty((ts.size, n))
    for k, t in enumerate(ts):
        tr = c.transport_terms(t, sol.y[: 6 * n + 6, k])
        V[k] = c.kq * (1.0 - np.sum(tr["q_d"] * tr["q"], axis=1)) + 0.5 * np.sum(
            tr["e_omega"] ** 2, axis=1
        )
    lost = sol.y[6 * n + 6 :].T
    assert (V[0] > 1e-3).all()
    np.testing.assert_allclose(V - V[0], -lost, atol=1e-7 * V[0].max())
    assert (np.diff(V, axis=0) <= 1e-12).all()  # never rises
    # the feedforward is the derivative of q_d: central differences of 0.1 ms on the
    # dense output, at 20 instants
    h = 1e-4
    for t in ts[5:-5:10]:
        qp = c.transport_terms(t + h, sol.sol(t + h)[: 6 * n + 6])["q_d"]
        qm = c.transport_terms(t - h, sol.sol(t - h)[: 6 * n + 6])["q_d"]
        tr = c.transport_terms(t, sol.sol(t)[: 6 * n + 6])
        np.testing.assert_allclose(
            (qp - qm) / (2 * h), np.cross(tr["omega_d"], tr["q_d"]), atol=1e-6
        )
