"""Wind on a team (docs/team.md, "Wind on a team"): the team's forces in the wind are the
single vehicle's, body by body; still air leaves a team's flight as it was; a team
delivers its load in a steady wind."""

from __future__ import annotations

import numpy as np
import pytest

from slungload.config import default_mission, team_mission
from slungload.models import layout as ly
from slungload.models import plant as pl
from slungload.models.design import physical_parameters
from slungload.models.os4 import os4_actuator_trim, os4_parameters
from slungload.models.team_contact import team_accelerations
from slungload.models.team_vehicles import DesignQuadrotors, OS4Quadrotors, PointMasses
from slungload.simulation.team_reference import Team, TeamWind, team_forces

STEADY = np.array([2.0, -1.0, 0.3])  # m/s


def _rotation(rng):
    a = rng.normal(size=3) * 0.3
    th = np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]) / th
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def _windy(model: str, mu: float):
    """The single vehicle's parameters for ``model`` with drag on the airframe (design
    models) and on the load, and friction ``mu``."""
    m = default_mission()
    m = m.model_copy(
        update={
            "quadrotor": m.quadrotor.model_copy(update={"drag_area": 0.05}),
            "load": m.load.model_copy(update={"drag_area": 0.05}),
            "surface": m.surface.model_copy(update={"friction": mu}),
        }
    )
    return m, (os4_parameters(m) if model == "os4" else physical_parameters(m))


def _case(rng, P, taut: bool, ground: bool, moving: bool):
    """A single vehicle's state: the load on the surface or in the air, the cable at its
    length or slack, the bodies at rest or moving (on the surface only across it)."""
    L = P[ly.P_LEN]
    rL = np.array([0.1, -0.2, P[ly.P_ZSURF] if ground else 1.5])
    q = np.array([0.3, -0.2, 1.0])
    q /= np.linalg.norm(q)
    rQ = rL + (L if taut else 0.8 * L) * q
    vQ = rng.normal(size=3) if moving else np.zeros(3)
    vL = rng.normal(size=3) if moving else np.zeros(3)
    if ground:
        vL[2] = 0.0
    if taut:  # no separation speed: a taut state
        vQ -= ((vQ - vL) @ q) * q
    return rQ, vQ, rL, vL


@pytest.mark.parametrize("model", ["design", "os4", "slow"])
@pytest.mark.parametrize("mu", [0.5, 0.002])  # friction holds the resting load / cannot
@pytest.mark.parametrize("moving", [False, True])
def test_a_team_of_one_in_a_steady_wind_is_the_single_vehicles_plant(model, mu, moving):
    """n = 1 against the single vehicle's right-hand side (``models.plant.rhs``: its
    airframe drag or OS4's air-relative rotors and body drag, the load's drag, the
    resting load's friction), in every contact mode, to round-off. The wind must change
    the accelerations (else the comparison proves nothing)."""
    rng = np.random.default_rng(7)
    _, P = _windy(model, mu)
    mQ, mL, g = P[ly.P_MQ], P[ly.P_ML], P[ly.P_G]
    team = Team(mQ=np.array([mQ]), mL=mL, L=np.array([P[ly.P_LEN]]), g=g,
                z_surface=P[ly.P_ZSURF])  # fmt: skip
    air = TeamWind(STEADY[None], 0.01, rho=P[ly.P_RHO], load_drag_area=P[ly.P_CDA_L],
                   friction=P[ly.P_MU])  # fmt: skip
    still = TeamWind(np.zeros((1, 3)), 0.01, rho=P[ly.P_RHO], load_drag_area=P[ly.P_CDA_L],
                     friction=P[ly.P_MU])  # fmt: skip
    R, Om = _rotation(rng), rng.normal(size=3) * (0.5 if moving else 0.0)
    w = rng.uniform(180.0, 260.0, 4)
    health = np.array([1.0, 0.8, 1.0, 1.0])
    slid = 0
    for taut in (False, True):
        for ground in (False, True):
            rQ, vQ, rL, vL = _case(rng, P, taut, ground, moving)
            x = np.zeros(ly.NX_OS4)
            x[ly.RQ : ly.RQ + 3], x[ly.VQ : ly.VQ + 3] = rQ, vQ
            x[ly.RL : ly.RL + 3], x[ly.VL : ly.VL + 3] = rL, vL
            x[ly.ROT : ly.ROT + 9], x[ly.OMG : ly.OMG + 3] = R.ravel(), Om
            u1 = np.zeros(ly.NU)
            y = np.concatenate([rQ, vQ, rL, vL])
            if model == "slow":
                qd = R[:, 2]
                u1[ly.U_UD], u1[ly.U_QZD : ly.U_QZD + 3] = 9.0, qd
                veh, u = PointMasses(P=P), (9.0 * qd)[None]
            elif model == "design":
                veh, u = DesignQuadrotors(P), w[None]
                y = np.concatenate([y, R.ravel(), Om])
            else:
                mot = os4_actuator_trim(w * 0.97, P)  # the motors on their way to w
                x[ly.MOT : ly.MOT + 12] = mot
                veh, u = OS4Quadrotors(P), np.concatenate([w, health])[None]
                y = np.concatenate([y, R.ravel(), Om, mot])
            h = health if model == "os4" else np.ones(4)
            dx = np.zeros(ly.NX_OS4)
            T1, N1, _ = pl.rhs(x, w, u1, P, pl.MODEL_IDS[model], taut, ground, dx, STEADY, h)
            FL = np.array([0.0, 0.0, -mL * g])
            got = {}
            for name, a in (("wind", air), ("still", still)):
                FQ, DL, vw = team_forces(team, veh, y, u, 3.0, a)
                aQ, aL, T, N, _ = team_accelerations(
                    FQ, FL, team.mQ, mL, rQ[None], vQ[None], rL, vL, np.array([taut]), ground,
                    DL=DL, mu=a.friction,
                )  # fmt: skip
                got[name] = (aQ[0], aL, T[0], N, veh.rates(y, u, vw))
            aQ, aL, T, N, rates = got["wind"]
            tol = dict(rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(aQ, dx[ly.VQ : ly.VQ + 3], **tol)
            np.testing.assert_allclose(aL, dx[ly.VL : ly.VL + 3], **tol)
            np.testing.assert_allclose([T, N], [T1, N1], **tol)
            if model == "design":
                np.testing.assert_allclose(rates, dx[ly.ROT : ly.OMG + 3], **tol)
            elif model == "os4":
                np.testing.assert_allclose(rates[:12], dx[ly.ROT : ly.OMG + 3], **tol)
                np.testing.assert_allclose(rates[12:], dx[ly.MOT : ly.MOT + 12], **tol)
            # the wind did something: to the vehicle, and to the load in the air
            assert np.abs(aQ - got["still"][0]).max() > 1e-3
            if not ground:
                assert np.abs(aL - got["still"][1]).max() > 1e-2
            if ground and not taut and not moving:
                dh = np.hypot(*air.load_drag(vL, STEADY)[:2])
                slid += int(dh > mu * N)
                assert (np.abs(aL[:2]).max() > 0.0) == (dh > mu * N)
    # at rest, mu = 0.002 lets the drag (0.16 N) slide the slack resting load; 0.5 holds it
    assert slid == (0 if moving else 1 if mu < 0.01 else 0)


@pytest.mark.parametrize("model", ["design", "os4"])
def test_each_vehicle_of_a_team_in_the_wind_feels_the_single_vehicles_force(model) -> None:
    """Three vehicles, cables slack, the load in the air: each vehicle's acceleration
    equals the single vehicle's plant at that vehicle's slots in the same wind."""
    rng = np.random.default_rng(3)
    _, P = _windy(model, 0.5)
    n = 3
    rQ, vQ = rng.normal(size=(n, 3)) + [0.0, 0.0, 3.0], rng.normal(size=(n, 3))
    rL, vL = np.array([0.0, 0.0, 2.9]), rng.normal(size=3)
    R = [_rotation(rng) for _ in range(n)]
    Om = rng.normal(size=(n, 3))
    w = rng.uniform(180.0, 260.0, (n, 4))
    mot = [os4_actuator_trim(w[i] * 1.02, P) if model == "os4" else np.zeros(12) for i in range(n)]
    own = [np.concatenate([r.ravel() for r in R]), Om.ravel()]
    if model == "os4":
        veh, u = OS4Quadrotors(P), np.concatenate([w, np.ones((n, 4))], 1)
        own.append(np.concatenate(mot))
    else:
        veh, u = DesignQuadrotors(P), w
    y = np.concatenate([rQ.ravel(), vQ.ravel(), rL, vL, *own])
    team = Team(mQ=np.full(n, P[ly.P_MQ]), mL=P[ly.P_ML], L=np.full(n, 1.0), g=P[ly.P_G])
    air = TeamWind(STEADY[None], 0.01, rho=P[ly.P_RHO], load_drag_area=P[ly.P_CDA_L])
    FQ, DL, _ = team_forces(team, veh, y, u, 0.0, air)
    for i in range(n):
        x = np.zeros(ly.NX_OS4)
        x[ly.RQ : ly.RQ + 3], x[ly.VQ : ly.VQ + 3] = rQ[i], vQ[i]
        x[ly.RL : ly.RL + 3], x[ly.VL : ly.VL + 3] = rL, vL
        x[ly.ROT : ly.ROT + 9], x[ly.OMG : ly.OMG + 3] = R[i].ravel(), Om[i]
        x[ly.MOT : ly.MOT + 12] = mot[i]
        dx = np.zeros(ly.NX_OS4)
        pl.rhs(x, w[i], np.zeros(ly.NU), P, pl.MODEL_IDS[model], False, False, dx, STEADY,
               np.ones(4))  # fmt: skip
        np.testing.assert_allclose(FQ[i] / P[ly.P_MQ], dx[ly.VQ : ly.VQ + 3], rtol=1e-12,
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose((DL + [0, 0, -P[ly.P_ML] * P[ly.P_G]]) / P[ly.P_ML],
                                   dx[ly.VL : ly.VL + 3], rtol=1e-12, atol=1e-12)  # fmt: skip


def test_the_gusts_are_the_single_vehicles_series_seeded_and_reproducible() -> None:
    """A team's wind is ``packing.wind_array`` of its plant's mission: the same seed gives
    the same series, another seed another, and it is read as the kernel reads it."""
    from slungload.disturbances.wind import wind_at
    from slungload.simulation.packing import wind_array
    from slungload.simulation.team_mission import team_wind

    m = team_mission(3, "slow")
    m = m.model_copy(
        update={"wind": m.wind.model_copy(
            update={"steady": (1.0, 0.5, 0.0), "gust_wind_speed": 3.0, "seed": 11})}
    )  # fmt: skip
    a, b = team_wind(m), team_wind(m)
    other = team_wind(m.model_copy(update={"wind": m.wind.model_copy(update={"seed": 12})}))
    assert a.series.shape[0] > 1000 and np.array_equal(a.series, b.series)
    assert np.array_equal(a.series, wind_array(m))
    assert np.abs(a.series - other.series).max() > 0.1
    for t in (0.0, 0.0137, 5.5, 1e6):
        assert np.array_equal(a.at(t), wind_at(t, wind_array(m), m.wind.sample_period))
    assert a.dt == m.wind.sample_period and a.load_drag_area == m.load.drag_area


def _short(model: str, stop: float, **wind):
    m = team_mission(3, model)
    upd = {"stop_time": stop}
    if model == "slow":
        upd["control_period"] = 0.01
    m = m.model_copy(update={"integration": m.integration.model_copy(update=upd)})
    if wind:
        m = m.model_copy(update={"wind": m.wind.model_copy(update=wind)})
    return m


@pytest.mark.slow
@pytest.mark.parametrize(("model", "stop"), [("slow", 12.0), ("os4", 0.5)])
def test_still_air_through_the_wind_path_leaves_the_flight_bit_identical(model, stop) -> None:
    """A team's flight in still air with no drag areas, flown through the wind's code path
    (``[wind]`` zero: a series of one zero row) and without it (``wind=None``, the
    flight as it was before wind on a team): the same rows, inputs, modes and events, bit
    for bit. The point masses fly through the take-up, the jerks and the lift-off."""
    from dataclasses import replace

    from slungload.simulation.team_mission import fly_team, team_setup

    m = _short(model, stop)
    with_path = team_setup(m, model)
    assert with_path.wind is not None and not with_path.wind.series.any()
    a = fly_team(with_path)
    b = fly_team(replace(team_setup(m, model), wind=None))
    assert a.status == b.status == "ok"
    if model == "slow":
        assert "liftoff" in [k for _, k, _ in a.events]
    assert a.events == b.events and a.modes == b.modes
    assert np.array_equal(np.array(a.t), np.array(b.t))
    assert np.array_equal(np.array(a.y), np.array(b.y))
    assert np.array_equal(np.array(a.u), np.array(b.u))


def test_a_steady_wind_on_a_resting_load_held_by_friction_does_not_move_it() -> None:
    """Slack cables, the load on the surface: friction holds the drag's horizontal part
    (0.5 x its weight), and once the drag exceeds it the load slides, pushed by the drag
    less ``mu N``: at the single vehicle's ``constrained_accelerations``."""
    from slungload.models.contact import constrained_accelerations

    team = Team(mQ=np.full(2, 0.65), mL=0.3, L=np.ones(2))
    y = np.concatenate([[0.5, 0, 0.6, -0.5, 0, 0.6], np.zeros(6), np.zeros(3), np.zeros(3)])
    FQ = np.tile([0.0, 0.0, 0.0], (2, 1))
    FL = np.array([0.0, 0.0, -0.3 * 9.81])
    for v in (3.0, 40.0):  # m/s: the drag 0.58 N < 0.5 x 2.94 N; 103 N > it
        air = TeamWind(np.array([[v, 0.0, 0.0]]), 0.01, load_drag_area=0.1, friction=0.5)
        DL = air.load_drag(np.zeros(3), air.at(0.0))
        _, aL, _, N, _ = team_accelerations(
            FQ, FL, team.mQ, 0.3, y[:6].reshape(2, 3), np.zeros((2, 3)), np.zeros(3),
            np.zeros(3), np.zeros(2, bool), True, DL=DL, mu=0.5,
        )  # fmt: skip
        _, aL1, _, N1, _ = constrained_accelerations(
            np.zeros(3), FL, 0.65, 0.3, y[:3], np.zeros(3), np.zeros(3), np.zeros(3), False,
            True, 0, DL, 0.5,
        )  # fmt: skip
        np.testing.assert_allclose(aL, aL1, rtol=1e-14, atol=1e-15)
        assert N == pytest.approx(N1, rel=1e-14)
        assert (aL[0] == 0.0) == (v == 3.0)


@pytest.mark.slow
def test_a_point_mass_team_delivers_its_load_in_a_steady_wind() -> None:
    """Issue 20's mission on point masses (10 ms) in a steady 2 m/s wind along +x, the
    airframes' drag area 0.05 m² and the load's 0.005 m² (the Monte Carlo's fixed
    values, ``[montecarlo] airframe_drag_area``, ``load_drag_area``), with the vehicles'
    pull integral of the OS4 file (``[team] vehicle_integral_gain = 20`` 1/s³,
    ``OS4_TEAM``): it lifts the load once, keeps the cables taut after, and ends within
    issue 20's 1 cm of the target at the path's end (measured 3.5 mm; docs/team.md,
    "Wind on a team"), the vehicles kept 0.5 m apart. Without the integral the drag's
    0.13 N leaves each vehicle 5.6 mm off its pull path, the cables jerk taut in the
    pull and the flight chatters (docs/team.md)."""
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    m = team_mission(3, "slow")
    m = m.model_copy(
        update={
            "integration": m.integration.model_copy(update={"control_period": 0.01}),
            "wind": m.wind.model_copy(update={"steady": (2.0, 0.0, 0.0)}),
            "quadrotor": m.quadrotor.model_copy(update={"drag_area": 0.05}),
            "load": m.load.model_copy(update={"drag_area": 0.005}),
            "team": m.team.model_copy(update={"vehicle_integral_gain": 20.0}),
        }
    )
    setup = team_setup(m, "slow")
    f = fly_team(setup)
    met = team_metrics(setup, f, team_timeseries(setup, f))
    assert met["status"] == "ok", met["message"]
    assert met["liftoffs"] == 1 and met["landings"] == 0
    assert met["slack_after_liftoff"] == [0, 0, 0]
    assert met["min_vehicle_distance_m"] > 0.5
    assert met["transport"]["final_load_error_m"] < 0.01


@pytest.mark.slow
def test_a_team_in_gusts_flies_again_as_it_flew_and_another_seed_flies_otherwise() -> None:
    """Dryden gusts (W20 = 1 m/s) on point masses with airframe drag (12 s: the pull, the
    take-up and the lift-off, 10 ms): the same ``wind.seed`` gives the same flight bit
    for bit, another seed another one."""
    from slungload.simulation.team_mission import fly_team, team_setup

    def fly(seed: int):
        m = _short("slow", 12.0, steady=(1.0, 0.0, 0.0), gust_wind_speed=1.0, seed=seed)
        m = m.model_copy(update={
            "quadrotor": m.quadrotor.model_copy(update={"drag_area": 0.05}),
            "team": m.team.model_copy(update={"vehicle_integral_gain": 20.0}),
        })  # fmt: skip
        f = fly_team(team_setup(m, "slow"))
        assert f.status == "ok", f.message
        return np.array(f.y), f.events

    (a, ea), (b, eb), (c, _) = fly(5), fly(5), fly(6)
    assert np.array_equal(a, b) and ea == eb
    assert "liftoff" in [k for _, k, _ in ea]
    assert a.shape != c.shape or np.abs(a - c).max() > 1e-6
