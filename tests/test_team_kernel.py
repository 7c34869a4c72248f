"""The team's compiled evaluation and its fast integrator (simulation/team_kernel.py):
the right-hand side against the equations written out here, the modes against a brute
force over every subset, and the fast RK4 against the DOP853 reference on the mission."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from slungload.models import layout as ly
from slungload.models.design import physical_parameters, rotor_wrench
from slungload.models.team_contact import constrained_workspace, team_accelerations
from slungload.models.team_vehicles import VEH_DESIGN, VEH_POINT
from slungload.simulation.team_kernel import contact_modes_core, team_context, team_deriv


def _random_team(rng, n):
    rL = rng.normal(0.0, 0.3, 3)
    q = rng.normal(0.0, 1.0, (n, 3))
    q[:, 2] = np.abs(q[:, 2]) + 0.5
    q /= np.linalg.norm(q, axis=1)[:, None]
    L = rng.uniform(0.8, 1.2, n)
    rQ = rL + L[:, None] * q
    vQ = rng.normal(0.0, 0.5, (n, 3))
    vL = rng.normal(0.0, 0.5, 3)
    return rQ, vQ, rL, vL, L


def _drag(v, w, rho, area):
    r = v - w
    return -0.5 * rho * area * np.linalg.norm(r) * r


@pytest.mark.parametrize("wind", [False, True])
@pytest.mark.parametrize("kind", [VEH_POINT, VEH_DESIGN])
def test_the_compiled_derivative_is_the_equations_written_out(kind, wind) -> None:
    """Point masses (thrust vector) and design-model vehicles (eq. 1, ``Ṙ = R Ω̂``,
    Euler's equation), the airframes' and the load's drag in a wind read from its
    series, through the constrained solve in every mode: the compiled derivative equals
    the equations evaluated here with numpy (to round-off)."""
    from slungload.config.schema import default_mission

    rng = np.random.default_rng(7)
    n, mL, g = 3, 0.3, 9.81
    mQ = np.array([0.6, 0.7, 0.8])
    P = physical_parameters(default_mission())
    P[ly.P_CDA_Q] = 0.02  # the airframes' drag area (m²)
    series = rng.normal(0.0, 1.0, (50, 3))
    wdt, rho, cdaL, mu = 0.1, 1.2, 0.01, 0.0
    c = team_context(kind, P, mQ, mL, np.ones(n), g, 0.0, wind, series, wdt, rho, cdaL, mu)
    for trial in range(6):
        rQ, vQ, rL, vL, L = _random_team(rng, n)
        c = team_context(kind, P, mQ, mL, L, g, 0.0, wind, series, wdt, rho, cdaL, mu)
        taut = rng.random(n) < 0.6
        t = 0.37 + 0.61 * trial
        k = np.floor(t / wdt).astype(int)
        a = t / wdt - k
        vw = (1 - a) * series[k] + a * series[k + 1] if wind else np.zeros(3)
        if kind == VEH_POINT:
            u = rng.normal(0.0, 3.0, (n, 3)) + np.array([0.0, 0.0, 8.0])
            own = np.zeros(0)
            FQ = u - mQ[:, None] * g * np.array([0.0, 0.0, 1.0])
            dOwn = np.zeros(0)
        else:
            u = rng.uniform(150.0, 300.0, (n, 4))
            Rs = []
            for _ in range(n):
                A = rng.normal(size=(3, 3))
                Qm, _r = np.linalg.qr(A)
                Rs.append(Qm * np.sign(np.linalg.det(Qm)))
            R = np.array(Rs)
            Om = rng.normal(0.0, 1.0, (n, 3))
            own = np.concatenate([R.ravel(), Om.ravel()])
            FQ = np.empty((n, 3))
            dR, dOm = np.empty((n, 3, 3)), np.empty((n, 3))
            Jd = P[ly.P_JXX : ly.P_JXX + 3]
            for i in range(n):
                U, tau = rotor_wrench(u[i], P)
                FQ[i] = U * R[i][:, 2] - mQ[i] * g * np.array([0.0, 0.0, 1.0])
                hat = np.array([[0, -Om[i, 2], Om[i, 1]], [Om[i, 2], 0, -Om[i, 0]],
                                [-Om[i, 1], Om[i, 0], 0]])  # fmt: skip
                dR[i] = R[i] @ hat
                dOm[i] = (tau - np.cross(Om[i], Jd * Om[i])) / Jd
            dOwn = np.concatenate([dR.ravel(), dOm.ravel()])
        if wind:
            # (the airframes by their model's air density, the load by the wind's)
            FQ = FQ + np.array([_drag(vQ[i], vw, P[ly.P_RHO], 0.02) for i in range(n)])
        DL = _drag(vL, vw, rho, cdaL) if wind else None
        aQ, aL, T, N, _ = team_accelerations(
            FQ, np.array([0.0, 0.0, -mL * g]), mQ, mL, rQ, vQ, rL, vL, taut, False, DL=DL
        )
        y = np.concatenate([rQ.ravel(), vQ.ravel(), rL, vL, own])
        dy, F, Tk = np.empty(y.size), np.empty((n, 3)), np.zeros(n)
        Nk = team_deriv(t, y, u, taut, False, c, dy, F, Tk)
        expect = np.concatenate([vQ.ravel(), aQ.ravel(), vL, aL, dOwn])
        np.testing.assert_allclose(dy, expect, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(F, FQ, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(Tk, T, rtol=1e-11, atol=1e-11)
        assert Nk == N == 0.0


def _modes_brute_force(FQ, DL, mu, mQ, mL, L, g, rQ, vQ, rL, vL, taut, ground):
    """The modes by the rule written out with team_accelerations and itertools."""
    n = mQ.size
    r, e = rQ - rL, vQ - vL
    d = np.linalg.norm(r, axis=1)
    q = r / d[:, None]
    ddot = (e * q).sum(1)
    w = ((e * e).sum(1) - ddot**2) / d
    y = np.concatenate([rQ.ravel(), vQ.ravel(), rL, vL])
    scale = 1e-9 * (1.0 + np.abs(y).max())
    cand = [i for i in range(n) if taut[i] or (d[i] >= L[i] - 1e-9 and ddot[i] >= -1e-6)]
    surf = ground or (rL[2] <= 1e-12 and vL[2] <= 1e-6)
    FL = np.array([0.0, 0.0, -mL * g])

    def holds(S, on_ground):
        tt = np.zeros(n, bool)
        tt[list(S)] = True
        aQ, aL, T, N, _ = team_accelerations(FQ, FL, mQ, mL, rQ, vQ, rL, vL, tt, on_ground,
                                             DL=DL, mu=mu)  # fmt: skip
        if any(T[i] < 0.0 for i in S) or (on_ground and N < 0.0):
            return False
        if any(q[i] @ (aQ[i] - aL) + w[i] > scale for i in cand if i not in S):
            return False
        return on_ground or not surf or aL[2] >= -scale

    if holds(tuple(np.flatnonzero(taut)), ground):
        return taut, ground
    for k in range(len(cand), -1, -1):
        for S in combinations(cand, k):
            for on_ground in (True, False) if surf else (False,):
                if holds(S, on_ground):
                    tt = np.zeros(n, bool)
                    tt[list(S)] = True
                    return tt, on_ground
    return taut, ground


def test_the_modes_at_rest_are_the_first_subset_that_holds() -> None:
    """Cables at their length and a load on the surface, pulled every way (and blown by a
    drag against friction): the compiled search gives the modes of the rule written out
    over every subset, in its order."""
    rng = np.random.default_rng(11)
    seen = set()
    for _ in range(300):
        n = int(rng.integers(1, 5))
        mQ, mL, g = rng.uniform(0.5, 1.0, n), 0.3, 9.81
        rQ, vQ, rL, vL, L = _random_team(rng, n)
        rL[2] = 0.0
        rQ = rL + (rQ - rL)  # cables at their length above the resting load
        L = np.linalg.norm(rQ - rL, axis=1) * np.where(rng.random(n) < 0.7, 1.0, 1.1)
        vQ *= rng.random() < 0.5
        vL = np.zeros(3)
        FQ = rng.normal(0.0, 4.0, (n, 3)) + np.array([0.0, 0.0, 2.0])
        DL = rng.normal(0.0, 0.5, 3) if rng.random() < 0.5 else np.zeros(3)
        mu = float(rng.uniform(0.0, 1.0))
        taut = (rng.random(n) < 0.5) & np.isclose(np.linalg.norm(rQ - rL, axis=1), L)
        ground = bool(rng.random() < 0.7)
        out = np.empty(n, np.bool_)
        ws = constrained_workspace(n)
        gk = contact_modes_core(
            FQ, DL, mu, mQ, mL, L, g, 0.0, rQ, vQ, rL, vL, taut, ground, out, ws
        )
        tb, gb = _modes_brute_force(FQ, DL, mu, mQ, mL, L, g, rQ, vQ, rL, vL, taut, ground)
        assert (out == tb).all() and gk == gb
        seen.add((int(out.sum()), bool(gk)))
    assert len(seen) >= 4  # (the draws reach several kinds of modes)


def _positions_agree(a, b, n):
    """Largest difference of the bodies' positions (m) at the times both flights have."""
    A = {round(t, 9): y for t, y in zip(a.t, a.y, strict=True)}
    B = {round(t, 9): y for t, y in zip(b.t, b.y, strict=True)}
    common = sorted(set(A) & set(B))
    pos = np.r_[0 : 3 * n, 6 * n : 6 * n + 3]
    return len(common), max(np.abs(A[t][pos] - B[t][pos]).max() for t in common)


def _fly(model, method, updates=None):
    from slungload.config import team_mission
    from slungload.simulation.team_mission import fly_team, team_setup

    m = team_mission(3, model)
    if model == "slow":
        m = m.with_updates({"integration": {"control_period": 0.01}})
    if updates:
        m = m.with_updates(updates)
    setup = team_setup(m, model)
    return fly_team(setup, method), setup


def _fly_both(model, updates=None):
    fast = "compiled" if model != "os4" else "rk4"
    return _fly(model, fast, updates)[0], _fly(model, "dop853", updates)[0]


def _same_flight(a, b, n=3):
    """Two flights with the same rows, modes, inputs and events, to round-off."""
    assert (a.status, a.message) == (b.status, b.message)
    assert a.events == b.events or (
        [e[1:] for e in a.events] == [e[1:] for e in b.events]
        and np.allclose([e[0] for e in a.events], [e[0] for e in b.events], atol=1e-12)
    )
    assert a.modes == b.modes and len(a.t) == len(b.t)
    np.testing.assert_allclose(a.t, b.t, atol=1e-12)
    np.testing.assert_allclose(np.array(a.y), np.array(b.y), atol=1e-11)
    np.testing.assert_allclose(np.array(a.u), np.array(b.u), rtol=1e-11, atol=1e-9)


def test_the_compiled_flight_is_the_loop_held_from_python_on_point_masses() -> None:
    """The whole point-mass team mission in one compiled call (the load cells, the
    controller's state machine, the modes, the impulses inside it) flies the flight that
    the loop held from Python flies with the same compiled pieces: the same rows, modes,
    inputs and events (measured: identical), and the controller ends in the same state."""
    (a, sa), (b, sb) = _fly("slow", "compiled"), _fly("slow", "rk4")
    _same_flight(a, b)
    assert a.status == "ok" and sum(k == "liftoff" for _, k, _ in a.events) == 1
    ca, cb = sa.controller, sb.controller
    assert (ca.t_raise, ca.t_switch, ca.f_lift) == (cb.t_raise, cb.t_switch, cb.f_lift)
    np.testing.assert_array_equal(ca.sv, cb.sv)
    np.testing.assert_array_equal(ca.trans_c, cb.trans_c)


@pytest.mark.slow
@pytest.mark.parametrize(
    "updates",
    [
        None,
        {"wind": {"steady": [1.5, 0.5, 0.0], "gust_wind_speed": 1.0, "seed": 3},
         "motor_fault": {"rotor": 2, "thrust_loss": 0.3, "time": 20.0}},
        {"team": {"weigh_load": True, "vehicle_integral_gain": 20.0, "vehicle_trim": True,
                  "integral_gain": 2.0}},
    ],
)  # fmt: skip
def test_the_compiled_flight_is_the_loop_held_from_python_on_quadrotors(updates) -> None:
    """The same on design-model quadrotors, in still air, in a gusty wind with a rotor
    losing 30 % at 20 s, and with the controller's integrals and its weighing on."""
    (a, _), (b, _) = _fly("design", "compiled", updates), _fly("design", "rk4", updates)
    _same_flight(a, b)
    assert a.status == "ok"


def test_the_compiled_flight_refuses_what_it_does_not_fly() -> None:
    from slungload.config import team_mission
    from slungload.simulation.team_mission import fly_team, team_setup

    setup = team_setup(team_mission(2, "os4"), "os4")
    with pytest.raises(ValueError, match="model: the compiled team flight flies"):
        fly_team(setup, "compiled")
    setup = team_setup(team_mission(2, "slow"), "slow")
    setup.commands = setup.controller
    with pytest.raises(ValueError, match="method: the compiled flight flies team_setup's"):
        fly_team(setup, "compiled")
    with pytest.raises(ValueError, match="method: must be auto, compiled, rk4 or dop853"):
        fly_team(setup, "euler")


def _check_agree(fast, ref):
    assert fast.status == ref.status == "ok", (fast.message, ref.message)
    assert [e[1:] for e in fast.events] == [e[1:] for e in ref.events]
    np.testing.assert_allclose([e[0] for e in fast.events], [e[0] for e in ref.events], atol=1e-8)
    rows, err = _positions_agree(fast, ref, 3)
    assert rows > 0.9 * len(ref.t)
    assert err < 1e-6, err
    return err


def test_the_fast_integrator_flies_the_point_mass_team_as_dop853() -> None:
    """Issue 20's mission on point masses (10 ms periods): the compiled flight (RK4 with
    the Illinois method) and the DOP853 reference give the same events, at the same
    times, and the bodies agree to 1e-6 m over the whole flight (measured: 8e-12 m)."""
    _check_agree(*_fly_both("slow"))


@pytest.mark.slow
@pytest.mark.parametrize(
    "model, updates",
    [
        ("design", None),
        ("design", {"wind": {"steady": [1.0, 0.5, 0.0], "gust_wind_speed": 1.0, "seed": 3}}),
        ("os4", None),
    ],
)
def test_the_fast_integrator_flies_the_team_as_dop853(model, updates) -> None:
    """The same on the design model (in still air, and in a steady wind with gusts) and
    on OS4: the same events, positions within 1e-6 m (measured in still air: 5e-12 m on
    the design model)."""
    _check_agree(*_fly_both(model, updates))
